"""A mission scripted in Python: Toto on the simulated office floor, built in code rather than
from a file, run with a callback each sequencer cycle that gives it a second errand once the
first is done; then its metrics and figure are read back as objects.

    python examples/scripted_mission.py
"""

from __future__ import annotations

from atlantis.missions import Mission, MissionRun, TaskOrder, run_mission
from atlantis.sequencer import Task

mission = Mission.build(
    robot="toto",
    world="office_floor",
    program="toto.alfa",  # Toto's full program: safety, wall following, turning, doors
    seed=1,  # no start given: the world's own
    until=120.0,
    tasks=[TaskOrder("toto-go-forward-at-least", (0.5,))],
)
errands: list[Task] = []


def second_errand(run: MissionRun) -> None:
    """Once the first errand has ended, ask for another metre (tasks can be added any time)."""
    if not errands and run.sequencer.idle:
        errands.append(run.add_task("toto-go-forward-at-least", [1.0]))


run = run_mission(mission, on_cycle=second_errand)
metrics = run.metrics()
figure = run.figure()  # a matplotlib Figure: figure.savefig("toto.png") keeps it
print(run.transcript(cycles=False), end="")
print(
    f"Toto drove {metrics.distance_m:.2f} m in {metrics.simulated_seconds:.1f} s: "
    f"{metrics.tasks_done} tasks done, {metrics.tasks_failed} failed, "
    f"{len(metrics.collisions)} collisions"
)
