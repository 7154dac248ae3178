"""The shipped intercept mission (robots/robbie/missions/intercept.toml, Gat 1991 5.3.2 and
5.4.3): the camera aimer drives the head's pan by the rule of 5.3.2 until the interceptor,
which knows the martians only from the orbiter's late and noisy feed, takes the head to turn it
to a martian in reach; Robbie photographs it. The test is the judge: it alone reads the world
face, to check the photograph against where the martian truly was.
"""

from __future__ import annotations

import ast
import itertools
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import pytest

from atlantis.deliberative.builders import ProcessContext
from atlantis.missions import run_mission
from atlantis.missions.run import MissionRun
from atlantis.navigation.aiming import AimerFactory, ScannedAreas, aim
from atlantis.navigation.intercept import InterceptorFactory

PACKAGE = Path(__file__).resolve().parents[1] / "atlantis_py" / "atlantis"


@dataclass(frozen=True)
class Cycle:
    """What the test saw at the end of one cycle."""

    time: float
    aims: int  # entries in the aimer's log
    camera_pan: float  # the parameter the aimer (or the interceptor) wrote
    pan: float  # the program's PAN channel, which drives the head's actuator
    held: bool  # (camera-on ?m) in the fact base
    truth: tuple[tuple[float, float, float], list[tuple[float, float]]]  # robot, martians


@dataclass
class Watched:
    run: MissionRun
    cycles: list[Cycle]
    aimer: Any
    interceptor: Any


def factory_of(run: MissionRun, process: str) -> object:
    """The factory the mission's builder made for ``process``: through the timing wrapper and
    the routing of processes to their layers, to the deliberative layer's registry."""
    backend: Any = getattr(run.assembly.processes, "inner", run.assembly.processes)
    backend = getattr(backend, "routes", {}).get(process, getattr(backend, "default", backend))
    return backend.registry[process].factory


@pytest.fixture(scope="module")
def watched() -> Watched:
    cycles: list[Cycle] = []
    found: dict[str, Any] = {}

    def on_cycle(run: MissionRun) -> None:
        if not found:
            aim_factory = factory_of(run, "aimer")
            chase_factory = factory_of(run, "interceptor")
            assert isinstance(aim_factory, AimerFactory)
            assert isinstance(chase_factory, InterceptorFactory)
            found["aimer"], found["interceptor"] = aim_factory.aimer, chase_factory.interceptor
        simulation = run.assembly.simulation
        face, world = simulation.robot, simulation.world  # the world face: the judge's eye
        x, y, h = (float(v) for v in world.pose())
        cycles.append(
            Cycle(
                time=float(simulation.time),
                aims=len(found["aimer"].log),
                camera_pan=float(face.read("camera-pan")),
                pan=float(face.read("pan")),
                held=bool(list(facts_of(run).query("(camera-on ?m)"))),
                truth=((x, y, h), [(float(a), float(b)) for a, b in world.martians()]),
            )
        )

    run = run_mission("robbie/intercept", on_cycle=on_cycle)
    return Watched(run, cycles, found["aimer"], found["interceptor"])


def facts_of(run: MissionRun) -> Any:
    """The run's fact database (an ``atlantis.facts.FactBase``)."""
    return run.sequencer.facts


def photographs(run: MissionRun) -> list[tuple[str, float]]:
    """The ``(photographed ?m ?t)`` facts: which martian, and when."""
    rows = [
        {str(k).lstrip("?"): v for k, v in dict(r).items()}
        for r in facts_of(run).query("(photographed ?m ?t)")
    ]
    return [(str(r["m"]), float(r["t"])) for r in rows]


def test_robbie_photographs_a_martian_on_its_default_seed(watched: Watched) -> None:
    run = watched.run
    assert run.succeeded, [f.chain() for f in run.report]
    [(name, _)] = photographs(run)
    assert watched.interceptor.photographed == [name]
    assert run.metrics().photographs == 1
    assert f"Robbie photographed {name}" in run.transcript(cycles=False)


def test_the_photograph_shows_a_martian_truly_in_reach(watched: Watched) -> None:
    # The interceptor shot on its prediction from the late, noisy feed; the judge checks the
    # truth at that moment: Robbie within the photo range of a martian, the head turned to it.
    [(_, when)] = photographs(watched.run)
    at = next(c for c in watched.cycles if abs(c.time - when) < 1e-6)
    assert at.held, "the interceptor had the head"
    (x, y, heading), martians = at.truth
    nearest = min(martians, key=lambda m: math.dist((x, y), m))
    assert math.dist((x, y), nearest) <= 10.0
    bearing = math.atan2(nearest[1] - y, nearest[0] - x) - heading - at.pan
    assert abs(math.atan2(math.sin(bearing), math.cos(bearing))) <= math.radians(15.0)


def test_the_aimer_drives_the_pan_by_the_rule_until_the_interceptor_takes_it(
    watched: Watched,
) -> None:
    aimer, cycles = watched.aimer, watched.cycles
    log = aimer.log
    assert len(log) > 100, "the aimer ran all along"
    set_entries = [a for a in log if a.set]
    assert len(set_entries) > 50, "and drove the pan for a good part of the run"
    # The rule, replayed on the record of views the aimer had at each update, gives every pan
    # it chose (the record starts with the ground ahead assumed clear, as the aimer's does).
    c = aimer.config
    areas = ScannedAreas(cell=c.cell, fov=c.fov, near=c.near, far=c.far)
    areas.assume_clear(*log[0].pose)
    marked = 0
    for entry in log:
        while marked < entry.views:
            areas.mark(*aimer.areas.views[marked])
            marked += 1
        want = aim(
            entry.pose,
            entry.gradient,
            areas,
            pan_limits=c.pan_limits,
            min_unscanned=c.min_unscanned,
        )
        assert entry.pan == want
    # The head turned, and toward the gradient, never away from it.
    assert len({round(a.pan, 3) for a in set_entries}) >= 3
    for a in set_entries:
        delta = math.atan2(math.sin(a.gradient - a.pose[2]), math.cos(a.gradient - a.pose[2]))
        assert a.pan * delta >= -1e-12
    # What the aimer set is what the program drives the head with: the parameter at the end of
    # the cycle, and the PAN channel a control cycle later, whenever the head was the aimer's.
    for before, after in itertools.pairwise(cycles):
        if after.aims == before.aims + 1 and not after.held and not before.held:
            entry = log[after.aims - 1]
            assert entry.set
            assert after.camera_pan == pytest.approx(entry.pan, abs=1e-12)
    for before, after in itertools.pairwise(cycles):
        if not before.held and not after.held:
            assert after.pan == pytest.approx(before.camera_pan, abs=1e-9)
    # While the interceptor holds the head, the aimer leaves it alone.
    held_times = {c.time for c in cycles if c.held}
    assert held_times, "the interceptor took the head"
    assert all(not a.set for a in log if a.time in held_times and a.time - 0.5 in held_times)


def test_nothing_above_the_missions_layer_reads_the_world_face() -> None:
    # A process is given a ProcessContext: the robot face, the clock, options, feeds; no world.
    assert {f.name for f in fields(ProcessContext)} == {
        "robot",
        "clock",
        "mode",
        "options",
        "feeds",
    }
    # And no module of the deciding layers or of navigation names the world face.
    for folder in ("navigation", "deliberative", "sequencer"):
        for path in sorted((PACKAGE / folder).rglob("*.py")):
            tree = ast.parse(path.read_text(), str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Attribute):
                    assert node.attr not in {"world", "world_face"}, f"{path}:{node.lineno}"
                if isinstance(node, ast.Name):
                    assert node.id != "WorldFace", f"{path}:{node.lineno}"


def test_the_run_is_deterministic(watched: Watched) -> None:
    # The first 150 s again, byte for byte (all of it would double the test's time).
    again = run_mission("robbie/intercept", until=150.0).transcript()
    kept, stop = again.rsplit("*** Mission", 1)
    assert "stopped by its time limit" in stop
    assert watched.run.transcript().startswith(kept)
