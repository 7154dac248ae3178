"""Robbie's Experiment 4, corridors (Gat 1991, 5.4.4), as two missions on the simulator, the
same run with and without the corridor memory. On the way out to the blue rocks the corridor
recorder marks the passages Robbie drives through between two boulders, the southern one below
the central obstacle among them. Coming back, without the memory (figure 5.4-9) the navigator
goes round the north, which looks shorter over unknown ground and is not; with it (figure
5.4-10: "on the return trip, the robot has a record of the corridor it went through on the way
out, and so it prefers this route") the corridor planner's route takes Robbie home through the
southern passage, sooner and by a shorter way."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from atlantis.missions import MissionRun, run_mission

WITH_MEMORY = "robbie/corridors"
WITHOUT_MEMORY = "robbie/corridors_without_memory"

# sim/worlds/corridors.toml: the southern passage, at x = 0 between the surfaces of the
# boulders at (0, -10.6) and (0, -16.7), of radii 0.9 and 0.7; the central obstacle spans
# y = -6 to 0 at x = 0.
PASSAGE = (-16.0, -11.5)
OBSTACLE_TOP = 0.0


@pytest.fixture(scope="module")
def remembering() -> MissionRun:
    return run_mission(WITH_MEMORY)


@pytest.fixture(scope="module")
def forgetting() -> MissionRun:
    return run_mission(WITHOUT_MEMORY)


def _collected(run: MissionRun) -> float:
    """When Robbie had its rock: the end of the completed collect."""
    return next(
        e["time"]
        for e in run.events
        if e["event"] == "primitive-end"
        and e["primitive"] == "robbie-collect"
        and e["outcome"] == "completed"
    )


def _poses(run: MissionRun, after: float, before: float) -> list[tuple[float, float, float]]:
    """The true poses (world face) between two times: (t, x, y)."""
    poses: Any = run.assembly.simulation.world.poses()
    rows = [(float(t), float(x), float(y)) for t, x, y, *_ in np.asarray(poses)]
    return [r for r in rows if after <= r[0] <= before]


def _crossings(rows: list[tuple[float, float, float]]) -> list[float]:
    """Where a path crosses x = 0 (the central obstacle's meridian): the y of each crossing."""
    out = []
    for (_, x0, y0), (_, x1, y1) in itertools.pairwise(rows):
        if (x0 < 0.0) != (x1 < 0.0):
            out.append(y0 + (y1 - y0) * (0.0 - x0) / (x1 - x0))
    return out


def _length(rows: list[tuple[float, float, float]]) -> float:
    return sum(math.dist(a[1:], b[1:]) for a, b in itertools.pairwise(rows))


def _process_asserts(run: MissionRun, process: str, before: float = math.inf) -> list[str]:
    return [
        fact
        for e in run.events
        if e["event"] == "process-result" and e.get("process") == process and e["time"] < before
        for fact in e["asserts"]
    ]


def _return_trip(run: MissionRun) -> tuple[list[tuple[float, float, float]], float]:
    """The true path from the rock to the end of the run, and its simulated seconds."""
    collected = _collected(run)
    rows = _poses(run, collected, run.sequencer.now)
    return rows, run.sequencer.now - collected


def test_the_return_trip_takes_the_corridor_recorded_on_the_way_out(
    remembering: MissionRun,
) -> None:
    run = remembering
    assert run.succeeded, run.report()
    collected = _collected(run)
    # On the way out the recorder marks a corridor in the southern passage (odometry, drifting
    # little over the twenty-six minutes out).
    recorded = [
        fact.split()
        for fact in _process_asserts(run, "corridor-recorder", collected)
        if fact.startswith("(corridor ")
    ]
    southern = [
        c
        for c in recorded
        if all(abs(float(c[i])) < 3.0 for i in (4, 6))
        and all(PASSAGE[0] < float(c[i].rstrip(")")) < PASSAGE[1] for i in (5, 7))
    ]
    assert southern, recorded
    # The corridor planner, run for the return trip, routes through recorded corridors, the
    # southern one among them, and posts the spins of the boulders round them; the guide
    # carries the route's sides to the boulders along the rest of the way.
    route = _process_asserts(run, "corridor-planner")
    chosen = [f.split()[2] for f in route if f.startswith("(corridor-route ")]
    assert chosen and any(f.startswith("(spin ") for f in route), route
    assert set(chosen) <= {c[1] for c in recorded}, (chosen, recorded)
    assert set(chosen) & {c[1] for c in southern}, (chosen, southern)
    assert any(f.startswith("(spin ") for f in _process_asserts(run, "corridor-guide"))
    assert "Robbie's way home goes through corridor " in run.transcript(cycles=False)
    # Out and back, the true path crosses below the central obstacle through the passage only.
    out = _crossings(_poses(run, 0.0, collected))
    back = _crossings(_return_trip(run)[0])
    assert out and back, (out, back)
    for y in out + back:
        assert PASSAGE[0] < y < PASSAGE[1], (out, back)


def test_without_the_memory_the_way_home_goes_round_the_north(forgetting: MissionRun) -> None:
    run = forgetting
    assert run.succeeded, run.report()
    assert "Robbie remembers no corridors" in run.transcript(cycles=False)
    assert not _process_asserts(run, "corridor-planner")
    assert not _process_asserts(run, "corridor-guide")
    out = _crossings(_poses(run, 0.0, _collected(run)))
    back = _crossings(_return_trip(run)[0])
    assert out and all(PASSAGE[0] < y < PASSAGE[1] for y in out), out
    # Back over the obstacle's north, where the unknown looked clear.
    assert back and all(y > OBSTACLE_TOP for y in back), back


def test_remembering_the_corridor_makes_the_way_home_shorter(
    remembering: MissionRun, forgetting: MissionRun
) -> None:
    # The two runs are one up to the rock: the memory is used only on the way back.
    collected = _collected(remembering)
    assert _collected(forgetting) == collected
    assert _poses(remembering, 0.0, collected) == _poses(forgetting, 0.0, collected)
    with_path, with_time = _return_trip(remembering)
    without_path, without_time = _return_trip(forgetting)
    # Shorter by a fifth at least, in simulated time and in distance (on this seed 1,462 s and
    # 48 m through the southern passage against 2,200 s and 72 m round the north).
    assert with_time < 0.8 * without_time, (with_time, without_time)
    assert _length(with_path) < 0.8 * _length(without_path)
    for run in (remembering, forgetting):
        assert run.metrics().undetected_collisions == 0


def test_the_corridor_run_is_deterministic(remembering: MissionRun) -> None:
    again = run_mission(WITH_MEMORY, until=600.0)
    first = remembering.transcript(cycles=True)
    second = again.transcript(cycles=True)
    cut = second.rfind("Beginning cycle ")
    assert cut > 0 and first[:cut] == second[:cut]
