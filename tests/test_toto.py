"""Toto's experiments on the simulator (Gat 1991, 5.2): its ALFA modules, cognizant doors, the
door-jamb recovery, the position fix of Experiment 3, and the load-time check that every
primitive names what the program has. Ground truth (contacts, poses) is read through the world
face here, in the test, never by the robot."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import pytest

from atlantis.missions import Mission, MissionRun, TaskOrder, start_run
from atlantis.missions.errors import MissionFileError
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
        assert "*** Task" in text and "FAILED" in text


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
            seed=seed, start=list(start)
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
