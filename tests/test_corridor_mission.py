"""Robbie's Experiment 4, corridors (Gat 1991, 5.4.4), as a mission on the simulator: on the way
out to the blue rocks the corridor recorder marks the passage Robbie drives through between two
boulders; for the return trip the corridor planner plans over what was recorded and its spins
take Robbie home through the same passage (figure 5.4-10: "on the return trip, the robot has a
record of the corridor it went through on the way out, and so it prefers this route")."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from atlantis.missions import MissionRun, run_mission

MISSION = "robbie/corridors"

# The passage of sim/worlds/corridors.toml: at x = 0, between the surfaces of the boulders at
# (0, -7.3) and (0, -13.1), of radii 0.9 and 0.7; the central obstacle's south face is y = -6.
PASSAGE = (-12.4, -8.2)


@pytest.fixture(scope="module")
def corridors_run() -> MissionRun:
    return run_mission(MISSION)


def _crossings(poses: Any, after: float, before: float) -> list[float]:
    """Where the true path (world face) crosses x = 0 between two times: the y of each."""
    rows = [(float(t), float(x), float(y)) for t, x, y, *_ in np.asarray(poses)]
    rows = [r for r in rows if after <= r[0] <= before]
    out = []
    for (_, x0, y0), (_, x1, y1) in itertools.pairwise(rows):
        if (x0 < 0.0) != (x1 < 0.0):
            out.append(y0 + (y1 - y0) * (0.0 - x0) / (x1 - x0))
    return out


def test_the_return_trip_takes_the_corridor_recorded_on_the_way_out(
    corridors_run: MissionRun,
) -> None:
    run = corridors_run
    assert run.succeeded, run.report()
    events = list(run.events)
    collected = next(
        e["time"]
        for e in events
        if e["event"] == "primitive-end"
        and e["primitive"] == "robbie-collect"
        and e["outcome"] == "completed"
    )
    # On the way out the recorder marks a corridor in the passage (odometry, drifting little
    # over the half hour out).
    recorded = [
        fact.split()
        for e in events
        if e["event"] == "process-result"
        and e.get("process") == "corridor-recorder"
        and e["time"] < collected
        for fact in e["asserts"]
        if fact.startswith("(corridor ")
    ]
    assert recorded, "no corridor recorded on the way out"
    inside = [
        c
        for c in recorded
        if all(abs(float(c[i])) < 3.0 for i in (4, 6))
        and all(PASSAGE[0] < float(c[i].rstrip(")")) < PASSAGE[1] for i in (5, 7))
    ]
    assert inside, recorded
    # The corridor planner, run for the return trip, routes through recorded corridors and
    # posts the spins of the boulders round them.
    route = [
        fact
        for e in events
        if e["event"] == "process-result" and e.get("process") == "corridor-planner"
        for fact in e["asserts"]
    ]
    chosen = [f.split()[2] for f in route if f.startswith("(corridor-route ")]
    spins = [f for f in route if f.startswith("(spin ")]
    assert chosen and spins, route
    assert set(chosen) <= {c[1] for c in recorded}, (chosen, recorded)
    assert "Robbie's way home goes through corridor " in run.transcript(cycles=False)
    # Out and back, the true path crosses the row of boulders through the passage only.
    poses = run.assembly.simulation.world.poses()
    out = _crossings(poses, 0.0, collected)
    back = _crossings(poses, collected, run.sequencer.now)
    assert out and back, (out, back)
    for y in out + back:
        assert PASSAGE[0] < y < PASSAGE[1], (out, back)


def test_the_corridor_run_is_deterministic(corridors_run: MissionRun) -> None:
    again = run_mission(MISSION, until=600.0)
    first = corridors_run.transcript(cycles=True)
    second = again.transcript(cycles=True)
    cut = second.rfind("Beginning cycle ")
    assert cut > 0 and first[:cut] == second[:cut]
