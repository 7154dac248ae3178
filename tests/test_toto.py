"""Toto's experiments on the simulator (Gat 1991, 5.2): its ALFA modules, cognizant doors, the
door-jamb recovery, the position fix of Experiment 3, and the load-time check that every
primitive names what the program has. Ground truth (contacts, poses) is read through the world
face here, in the test, never by the robot."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from atlantis.missions import Mission, MissionRun, TaskOrder, start_run
from atlantis.missions.errors import MissionFileError
from atlantis.missions.metrics import DETECTION_WINDOW
from atlantis.missions.program_check import check_program, reachable_primitives
from atlantis.sequencer import parse

ROOT = Path(__file__).resolve().parent.parent
TOTO = ROOT / "robots" / "toto"
MISSIONS = TOTO / "missions"

# How near (m) a contact may lie to something the sonars can see. The only things they cannot
# see on the office floor are the low rocks (wires, papers, the ramp), which have no collider.
CONTACT_FREE = 0.0


def _run(mission: Mission) -> MissionRun:
    run = start_run(mission)
    run.run()
    return run


@cache
def _shipped(name: str, seed: int | None = None) -> MissionRun:
    mission = Mission.from_file(MISSIONS / f"{name}.toml")
    if seed is not None:
        mission = mission.with_seed(seed)
    if mission.spec.mission.backend != "simulator":
        mission = mission.with_backend("simulator")
    return _run(mission)


def _contacts(run: MissionRun) -> int:
    return len(run.assembly.simulation.world.contacts())


def _failures_in_transcript(run: MissionRun) -> None:
    """Every primitive failure the run had is printed in its transcript, none swallowed."""
    text = run.transcript(cycles=False)
    failures = run.metrics().as_json()["failures"]
    printed = text.count("...FAILED!")
    assert printed == len(failures), (printed, failures)
    if not run.succeeded:
        # A failed task says so; a run still trying when the mission's time ran out says that.
        ran_out = run.stopped_by == "until" and "stopped by its time limit" in text
        assert ran_out or ("*** Task" in text and "FAILED" in text)


def test_every_toto_primitive_names_what_the_program_has() -> None:
    from atlantis import alfa

    library = parse.load([TOTO / "schemas"])
    report = alfa.compile_file(str(TOTO / "alfa" / "toto.alfa")).report()
    assert len(reachable_primitives(library)) == len(library.primitives)
    assert check_program(library, report) == []


def test_a_primitive_naming_a_missing_module_is_refused_at_load(tmp_path: Path) -> None:
    schema = tmp_path / "extra.schema"
    schema.write_text(
        "(define-task spin () (:method m (:steps (primitive spin-around))))\n"
        "\n"
        "(define-primitive spin-around ()\n"
        "  (:enable spinner)\n"
        "  (:succeed (> heading-eror 1.0))\n"
        "  (:timeout 5.0))\n"
    )
    mission = Mission.build(
        robot="toto",
        world="office_floor",
        program="toto.alfa",
        schemas=[TOTO / "schemas", tmp_path],
        tasks=[TaskOrder("spin")],
    )
    with pytest.raises(MissionFileError) as err:
        start_run(mission)
    message = str(err.value)
    assert err.value.filename == str(schema) and err.value.line == 3
    assert "'spinner' is not a module of the program" in message
    assert "(and 1 more)" in message
    library = parse.load([TOTO / "schemas", tmp_path])
    from atlantis import alfa

    report = alfa.compile_file(str(TOTO / "alfa" / "toto.alfa")).report()
    errors = check_program(library, report, ["spin"])
    assert [e.key for e in errors] == [":enable", ":succeed"]
    assert "did you mean heading-error?" in str(errors[1])
    assert errors[1].line == 5


def test_a_program_without_the_turning_module_is_refused_with_the_schema_line() -> None:
    mission = Mission.from_file(MISSIONS / "door_jamb.toml").replace(
        backend="simulator", program="wall_follow.alfa"
    )
    with pytest.raises(MissionFileError) as err:
        start_run(mission)
    assert err.value.filename.endswith("primitives.schema")
    assert "'turn-to-heading' is not a module of the program" in str(err.value)
    text = Path(err.value.filename).read_text().splitlines()
    assert text[err.value.line - 1].startswith("(define-primitive toto-turn ")


def test_primitives_the_tasks_cannot_reach_are_not_checked() -> None:
    # wall following alone needs only WALL-FOLLOW: a smaller program serves that mission
    mission = Mission.from_file(MISSIONS / "follow_wall.toml").replace(program="wall_follow.alfa")
    run = _run(mission)
    assert run.succeeded


def test_open_floor_is_not_a_door() -> None:
    """Started in office A, away from any wall, the wall follower must not report a door (the
    old one "found" two there): it reports the wall lost, cognizantly."""
    mission = Mission.from_file(MISSIONS / "follow_wall.toml").replace(start=[2.6, 2.6, 0.0])
    run = _run(mission)
    assert not run.succeeded
    assert [f["reason"] for f in run.metrics().as_json()["failures"]] == ["lost-wall"]
    _failures_in_transcript(run)


def test_wall_following_reports_a_door_where_the_wall_opens() -> None:
    run = _shipped("follow_wall")
    assert run.succeeded
    x, y = run.assembly.simulation.world.poses()[-1][1:3]
    # office-201's gap is x 15.2 .. 16.1 in the north wall (y 9.5)
    assert 15.2 <= x <= 16.1 and y < 9.5
    assert _contacts(run) == 0


def test_the_door_jamb_recovery_runs_on_the_simulator() -> None:
    run = _shipped("door_jamb")
    assert run.succeeded, run.report
    text = run.transcript(cycles=False)
    assert "Invoking procedure TOTO-GO-THROUGH-DOOR." in text
    assert "Invoking primitive TOTO-WOBBLE-AHEAD...completed." in text
    assert _contacts(run) == 0
    _failures_in_transcript(run)


def _pose_when(run: MissionRun, said: str) -> tuple[float, float]:
    """The true position (world face) when the robot said ``said`` in its transcript."""
    times = [e["time"] for e in run.events if said in str(e.get("text", ""))]
    assert times, f"the robot never said {said!r}"
    poses = run.assembly.simulation.world.poses()
    at = min(range(len(poses)), key=lambda i: abs(poses[i][0] - times[0]))
    return float(poses[at][1]), float(poses[at][2])


def test_the_position_fix_reaches_its_goal() -> None:
    run = _shipped("position_fix")
    assert run.succeeded, run.report
    assert _contacts(run) == 0
    _failures_in_transcript(run)
    x, y = run.assembly.simulation.world.poses()[-1][1:3]
    # 2 m east of the west wall's face (x 5.05), about a metre off the south wall
    assert abs(x - 7.05) < 0.1 and 0.7 < y < 1.3


# Starts in the playroom's south-west corner (x, y, heading): the heading unknown to the robot.
FIX_STARTS = [(6.1, 0.8, 2.0), (6.3, 1.0, 4.5), (5.9, 1.1, 0.5), (6.5, 0.9, 3.3)]
# Each wall fix puts the robot at the same distance from its wall to within this (m): the
# front sonars' reading turns minimal at one distance, and the creep covers 2 cm a second.
FIX_SPREAD = 0.05
# The last dead-reckoned 1.45 m, and the legs between the walls, drift with the misaligned wheel
# (up to 10 degrees a metre, drawn afresh for each seed): the final position spreads more.
FINAL_SPREAD = 0.25


def test_the_position_fix_is_reproducible_across_seeds_and_starts() -> None:
    west, south, final = [], [], []
    for seed, start in enumerate(FIX_STARTS, start=1):
        mission = Mission.from_file(MISSIONS / "position_fix.toml").replace(
            seed=seed,
            start=[start[0], start[1], math.degrees(start[2])],  # a mission's: degrees
        )
        run = _run(mission)
        assert run.succeeded, (seed, start, run.report)
        assert _contacts(run) == 0
        west.append(_pose_when(run, "Aligned to the west wall")[0])
        south.append(_pose_when(run, "Aligned to the south wall")[1])
        final.append(tuple(float(v) for v in run.assembly.simulation.world.poses()[-1][1:3]))
    assert max(west) - min(west) < FIX_SPREAD, west
    assert max(south) - min(south) < FIX_SPREAD, south
    for axis in (0, 1):
        values = [p[axis] for p in final]
        assert max(values) - min(values) < FINAL_SPREAD, final
    assert all(math.isfinite(v) for v in west + south)


# ---------------------------------------------------------------------------------------------
# Experiment 2: the door map

WORLD = ROOT / "sim" / "worlds" / "office_floor.toml"


def _world_variant(tmp: Path, doors: dict[str, bool], events: str = "") -> Path:
    """The office floor with some doors opened or closed, and door events appended."""
    text = WORLD.read_text()
    for name, is_open in doors.items():
        head = f'name = "{name}"\n'
        at = text.index(head)
        end = text.index("open = ", at)
        stop = text.index("\n", end)
        text = text[:end] + f"open = {'true' if is_open else 'false'}" + text[stop:]
    path = tmp / "office_floor_variant.toml"
    path.write_text(text + events)
    return path


def _door_map(world: Path | None = None, seed: int = 1) -> MissionRun:
    mission = Mission.from_file(MISSIONS / "door_map.toml").replace(seed=seed)
    if world is not None:
        mission = mission.replace(world=str(world))
    return _run(mission)


def _found(run: MissionRun) -> str:
    lines = [ln for ln in run.transcript(cycles=False).splitlines() if "The target door" in ln]
    assert len(lines) == 1, run.transcript(cycles=False)
    return lines[0]


def test_the_door_map_finds_the_target_door_on_the_shipped_floor() -> None:
    run = _shipped("door_map")
    assert run.succeeded, run.report
    assert _found(run) == "The target door office-204 is open."
    x, y = run.assembly.simulation.world.poses()[-1][1:3]
    assert 25.4 <= x <= 26.6 and 8.5 < y < 9.5  # by office-204's gap in the north wall
    assert _contacts(run) == 0
    _failures_in_transcript(run)


@pytest.mark.parametrize(
    ("doors", "found"),
    [
        # 201 and 202 open, 203 closed: the third door seen settles it (the shipped floor)
        ({}, "The target door office-204 is open."),
        # 202 closed, 203 open: a different pair of gaps, still unique at the third door
        ({"office-202": False, "office-203": True}, "The target door office-204 is open."),
        # the target closed: never seen, known closed once a door beyond it is matched
        (
            {"office-203": True, "office-204": False, "office-205": True},
            "The target door office-204 is closed.",
        ),
    ],
)
def test_the_door_map_is_matched_whichever_doors_are_open(
    tmp_path: Path, doors: dict[str, bool], found: str
) -> None:
    run = _door_map(_world_variant(tmp_path, doors))
    assert run.succeeded, run.report
    assert _found(run) == found
    assert _contacts(run) == 0
    _failures_in_transcript(run)


def test_doors_opened_and_closed_during_the_run(tmp_path: Path) -> None:
    events = (
        '\n[[door_event]]\ndoor = "office-203"\nat = 20.0\nopen = true\n'
        '\n[[door_event]]\ndoor = "office-201"\nat = 120.0\nopen = false\n'
    )
    run = _door_map(_world_variant(tmp_path, {}, events))
    assert run.succeeded, run.report
    assert _found(run) == "The target door office-204 is open."
    kinds = [(e["kind"], e["detail"]) for e in run.assembly.simulation.world.events()]
    assert ("door_opened", "office-203") in kinds and ("door_closed", "office-201") in kinds
    # office-203 was open when the robot passed: four doors seen, not three
    assert "Door 4 seen" in run.transcript(cycles=False)


def test_a_door_event_naming_no_door_is_refused_at_load(tmp_path: Path) -> None:
    from atlantis.errors import AtlantisError

    events = '\n[[door_event]]\ndoor = "office-209"\nat = 5.0\nopen = true\n'
    world = _world_variant(tmp_path, {}, events)
    line = len(world.read_text().splitlines()) - 3
    with pytest.raises(AtlantisError) as err:
        _door_map(world)
    assert f"{world}:{line}" in str(err.value)
    assert 'no door "office-209"' in str(err.value) and "office-204" in str(err.value)


def test_a_target_door_not_on_the_map_is_refused_at_load() -> None:
    from atlantis.missions.errors import MissionError

    text = (MISSIONS / "door_map.toml").read_text().replace('"office-204"', '"office-209"')
    path = MISSIONS / "door_map.toml"
    mission = Mission.from_file(path)
    spec = mission.spec.model_copy(deep=True)
    spec.deliberative.process[0].options["target"] = "office-209"  # type: ignore[union-attr]
    with pytest.raises(MissionError) as err:
        start_run(Mission(spec, mission.base, mission.source))
    assert "target 'office-209' is not a door of the map door_map.toml" in str(err.value)
    assert "expected one of conference, office-201" in str(err.value)
    # At the line of the entry's options in the mission file.
    options_line = 1 + text.splitlines().index('options = { target = "office-209" }')
    assert getattr(err.value, "line", None) == options_line
    assert str(err.value).startswith(f"{path}:{options_line}: [[deliberative.process]] #1")


def test_a_bad_door_map_names_its_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("toto_door_map", MISSIONS / "door_map.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "toto_door_map", module)  # dataclasses look it up there
    spec.loader.exec_module(module)
    bad = tmp_path / "map.toml"
    bad.write_text(
        '[hall]\nname = "h"\n\n[[door]]\nname = "a"\nat = 3.0\n\n[[door]]\nname = "b"\nat = 1.0\n'
    )
    with pytest.raises(MissionFileError) as err:
        module.load_door_map(bad)
    assert err.value.line == 8 and "in order along the wall" in str(err.value)
    doors = module.load_door_map(TOTO / "door_map.toml")
    # two doors 3.6 m apart fit 201-202, 202-203 and 203-204; a third 10.4 m on only from 201
    assert module.match_doors([0.0, 3.6], doors) == [[1, 2], [2, 3], [3, 4]]
    assert module.match_doors([0.0, 3.6, 10.4], doors) == [[1, 2, 4]]


# ---------------------------------------------------------------------------------------------
# Experiment 1: office to office


def _in_office_202(run: MissionRun) -> bool:
    x, y = run.assembly.simulation.world.poses()[-1][1:3]
    return bool(17.5 < x < 21.0 and 9.6 < y < 13.0)


def test_office_to_office_reaches_the_target_office_on_its_default_seed() -> None:
    run = _shipped("office_to_office")
    assert run.succeeded, run.report
    assert _in_office_202(run)
    assert _contacts(run) == 0
    assert run.metrics().as_json()["distance_m"] > 25.0  # the thesis's "about 30 meters"
    text = run.transcript(cycles=False)
    assert "That was no wall: going round it." in text  # the experimenter, told from a wall
    assert text.rstrip().endswith("Procedure TOTO-OFFICE-TO-OFFICE completed.")
    _failures_in_transcript(run)


def _convex_corners() -> list[tuple[float, float]]:
    """The office floor's convex corners: polygon vertices and the corners of wall and door
    slabs. A sonar cannot see a convex corner (5.2.2: "the information to distinguish corners
    from open space is simply not available"); every flat face and every pillar it can."""
    import tomllib

    world = tomllib.loads(WORLD.read_text())
    corners = [(float(x), float(y)) for poly in world["polygon"] for x, y in poly["points"]]
    for slab in world["wall"] + world["door"]:
        (x0, y0), (x1, y1) = slab["from"], slab["to"]
        half = slab.get("thickness", 0.1) / 2.0
        length = math.hypot(x1 - x0, y1 - y0)
        nx, ny = -(y1 - y0) / length * half, (x1 - x0) / length * half
        corners += [(x + sx * nx, y + sx * ny) for x, y in ((x0, y0), (x1, y1)) for sx in (-1, 1)]
    return corners


def _touched_only_corners(run: MissionRun) -> bool:
    corners = _convex_corners()
    return all(
        min(math.hypot(cx - float(x), cy - float(y)) for cx, cy in corners) < 0.15
        for _, x, y in run.assembly.simulation.world.contacts()
    )


# The thesis's claims for Experiment 1, checked over seeds: a failure never goes undetected, the
# robot never thinks it has arrived when it has not, every failure is in the transcript, and it
# touches nothing its sonars can see (the clutter's convex corners it cannot). Over the 20 seeds
# docs/results.md reports.
EXPERIMENT_1_SEEDS = range(1, 21)


def test_office_to_office_fails_only_cognizantly_across_seeds() -> None:
    completed = 0
    for seed in EXPERIMENT_1_SEEDS:
        run = _shipped("office_to_office", seed)
        metrics = run.metrics().as_json()
        assert metrics["undetected_collisions"] == 0, (seed, metrics["collisions"])
        assert _touched_only_corners(run), (seed, metrics["collisions"])
        assert run.succeeded == _in_office_202(run), seed
        _failures_in_transcript(run)
        completed += run.succeeded
    assert completed >= 2


def test_a_wobble_dragged_along_a_jamb_is_reported_as_a_stall() -> None:
    # Seed 19: wobbling through office A's door, the robot runs into the jamb its side sonars do
    # not watch while it squeezes through, and is dragged along it at a fifth of its speed. The
    # drive current then says so (CURRENT-SAFETY) within the detection window, and the
    # sequencer backs away and tries again.
    run = _shipped("office_to_office", 19)
    metrics = run.metrics()
    assert metrics.collisions, "seed 19 no longer touches the jamb: pick another seed"
    first = metrics.collisions[0]
    stalls = [f for f in metrics.failures if f.reason == "stalled" and "wobble" in f.what]
    assert stalls and first.time <= stalls[0].time <= first.time + DETECTION_WINDOW
    assert stalls[0].layer == "control"
    assert metrics.undetected_collisions == 0


def _door_map_module(monkeypatch: pytest.MonkeyPatch) -> object:
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("toto_door_map", MISSIONS / "door_map.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "toto_door_map", module)
    spec.loader.exec_module(module)
    return module


@given(
    gaps=st.lists(st.floats(0.95, 6.0), min_size=2, max_size=8),
    picks=st.lists(st.booleans(), min_size=9, max_size=9),
    start=st.floats(-50.0, 50.0),
    noise=st.lists(st.floats(-0.35, 0.35), min_size=9, max_size=9),
)
def test_the_true_place_is_always_among_the_matches(
    gaps: list[float], picks: list[bool], start: float, noise: list[float]
) -> None:
    """Whichever doors are open and wherever the robot starts, the doors it sees always fit the
    map the way they truly lie, when each is measured from the first within 0.35 m (under the
    0.4 m tolerance) and doors stand more than twice that apart: ambiguous maybe, never wrong."""
    with pytest.MonkeyPatch.context() as mp:
        module: Any = _door_map_module(mp)
        at = [10.0]
        for gap in gaps:
            at.append(at[-1] + gap)
        doors = [module.MapDoor(f"d{i}", a) for i, a in enumerate(at)]
        seen_idx = [i for i in range(len(doors)) if picks[i]]
        if not seen_idx:
            return
        # distances along the wall from where the robot started, the first door's exact
        seen = [doors[i].at - start + (noise[k] if k else 0.0) for k, i in enumerate(seen_idx)]
        assert seen_idx in module.match_doors(seen, doors)
