"""A planner experiment in the style of a notebook: how does the size of Robbie's storage bin
change the plan the task planner finds (Experiment 3, thesis 5.4.3)? Each cell (``# %%``) runs
as it stands in Jupyter or VS Code; run as a script it does them all.

    python examples/planner_experiment.py
"""

# %% The mission: Robbie at home with five sample orders; the planner is a real process.
from __future__ import annotations

from atlantis.missions import Mission, run_mission

base = Mission.from_file("robbie/plan_rocks")
facts = [f for f in base.spec.mission.facts if not f.startswith("(storage-capacity")]

# %% One run a bin size: the plan's cost, and how long the planner thought (simulated time).
rows = []
for storage in (2, 4, 8):
    mission = base.replace(facts=[*facts, f"(storage-capacity {storage})"])
    run = run_mission(mission)
    [cost] = run.query("(plan-cost ?rocks ?seconds ?photos)")
    [call] = [c for c in run.metrics().planner_calls if c.process == "task-planner"]
    rows.append((storage, cost["rocks"], cost["seconds"], call.latency))

# %% The table: a bigger bin means fewer trips home, so a shorter plan.
print("storage  rocks  plan seconds  planner latency (simulated s)")
for storage, rocks, seconds, latency in rows:
    print(f"{storage:7d}  {rocks:5d}  {seconds:12d}  {latency:29.1f}")
best = min(rows, key=lambda r: r[2])
print(f"shortest plan: storage {best[0]}, {best[2]} s")
