"""Tooth collects its toys (Gat 1991, 5.1; issue 13).

The mission ``tooth/collect_toys`` reaches its goal on its default seed, checked here through the
world face (ground truth, which tests may read and the robot's program may not); no failure of a
run is swallowed; the left photocell is dead in the run; and Layer 3's modules of
``robots/tooth/alfa/collect.alfa`` keep their laws in isolation (hypothesis, with
``atlantis.testing``'s sensor traces and sequencer schedules): SEEK-BEACON turns toward the
brighter side, GRASP-TOY gives up after MAX-GRASPS failed grasps and never starts a grasp by the
beacon, DROP-TOY counts only toys it held.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atlantis import alfa, sim
from atlantis.missions import Mission, MissionRun, run_mission, start_run
from atlantis.missions.errors import MissionError, MissionFileError
from atlantis.sequencer.parse import parse
from atlantis.testing import sensor_traces
from atlantis.testing.schedules import Command, Schedule, run_schedule, sequencer_schedules

ROOT = Path(__file__).resolve().parent.parent
TOOTH = ROOT / "robots" / "tooth"
COURSE = ROOT / "sim" / "worlds" / "tooth_course.toml"
MISSION = "tooth/collect_toys"
PROGRAM = alfa.compile_file(TOOTH / "alfa" / "collect.alfa")
LAYER_3 = ("wander", "seek-beacon", "grasp-toy", "drop-toy")

#: The radius of "by the beacon": the simulator counts a toy as delivered when let go this near.
BY_THE_BEACON = 1.0
#: Tooth's control rate, 20 cycles a second.
CYCLE = 0.05
#: Layer 3's settings, as collect.alfa defines them.
CONSTANTS = {
    name: float(value)
    for program in ("collect.alfa", "layers/motion.alfa")
    for name, value in re.findall(
        r"\(define-constant ([a-z-]+) (-?[0-9.e]+)\)",
        (TOOTH / "alfa" / program).read_text(encoding="utf-8"),
    )
}
PHOTOCELLS = [f"photo-{i}" for i in range(8)]
#: Each left cell (1, 2, 3: 45, 90, 135 degrees) and its mirror on the right (7, 6, 5).
MIRRORS = {"photo-1": "photo-7", "photo-2": "photo-6", "photo-3": "photo-5"}

EXAMPLES = int(os.environ.get("ATLANTIS_EXAMPLES", "60"))
FAST = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def course() -> dict[str, Any]:
    with COURSE.open("rb") as f:
        return tomllib.load(f)


@pytest.fixture(scope="module")
def collected() -> MissionRun:
    """The mission on its default seed, run once for the tests of this module."""
    return run_mission(MISSION)


# --------------------------------------------------------------------------------------------
# The mission on the simulator
# --------------------------------------------------------------------------------------------


def test_every_toy_ends_by_the_beacon_on_the_default_seed(collected: MissionRun) -> None:
    assert collected.succeeded
    assert collected.end_record()["stopped_by"] == "done"
    table = course()
    beacon = np.asarray(table["beacon"]["position"])
    world = collected.assembly.simulation.world
    toys = world.toys()
    assert len(toys) == len(table["toy"]) == 8
    # Every toy starts away from the beacon and ends by it (ground truth).
    start = np.asarray([toy["position"] for toy in table["toy"]])
    assert np.all(np.hypot(*(start - beacon).T) > BY_THE_BEACON)
    assert np.all(np.hypot(*(toys - beacon).T) <= BY_THE_BEACON)
    # The robot's count (what the sequencer's success test read) agrees with the world: each
    # toy was delivered once, none counted twice.
    delivered = [e["detail"] for e in world.events() if e["kind"] == "toy_delivered"]
    assert sorted(delivered) == sorted(str(i) for i in range(8))
    assert collected.assembly.simulation.robot.read("toys-delivered") == 8
    assert collected.query("(toys-delivered ?n)") == [{"n": 8}]


def test_the_mission_says_how_long_it_took(collected: MissionRun) -> None:
    metrics = collected.metrics().as_json()
    assert metrics["simulated_seconds"] == collected.sequencer.now > 0.0
    assert f"Time is {collected.sequencer.now:.2f}" in collected.transcript(cycles=True)
    transcript = collected.transcript(cycles=False)
    assert transcript.rstrip().endswith(
        "Toy 8 of 8 is by the beacon.\nProcedure TOOTH-COLLECT-TOYS completed."
    )


def test_no_failure_of_the_run_is_swallowed(collected: MissionRun) -> None:
    failed = [
        e for e in collected.events if e["event"] == "primitive-end" and e["outcome"] == "failed"
    ]
    # The default seed has grasps that slip and spells of ten minutes without a delivery.
    assert failed
    transcript = collected.transcript(cycles=False)
    assert transcript.count("Invoking primitive TOOTH-DELIVER-TOY...FAILED!") == len(failed)
    assert transcript.count("Tooth recovered and goes on collecting.") == len(failed)
    reported = collected.metrics().as_json()["failures"]
    assert [(f["time"], f["reason"]) for f in reported] == [
        (e["time"], e["reason"]) for e in failed
    ]
    assert collected.query("(setbacks ?k)") == [{"k": len(failed)}]
    # Every grasp that slipped (ground truth: the world's toy_missed) is a failure Layer 3
    # counted and the sequencer reported: a failed grasp, or the one that made Tooth give up.
    missed = sum(e["kind"] == "toy_missed" for e in collected.assembly.simulation.world.events())
    face = collected.assembly.simulation.robot
    assert missed > 0 and face.read("grasps-failed") == missed
    reasons = [e["reason"] for e in failed]
    assert reasons.count("grasp-failed") + reasons.count("gave-up") == missed
    assert reasons.count("gave-up") == face.read("grasps-abandoned")


def test_a_failure_with_no_recovery_left_reaches_the_top() -> None:
    # With no setback left to spend, the first failure (a grasp that slipped, or ten minutes
    # without a delivery) fails the task to the top, where it is reported with its cause.
    mission = Mission.from_file(MISSION).replace(facts=["(toys-delivered 0)", "(setbacks 50)"])
    run = run_mission(mission)
    assert not run.succeeded and run.end_record()["stopped_by"] == "done"
    assert len(run.report) == 1
    chain = run.report[0].chain()
    first = next(
        e for e in run.events if e["event"] == "primitive-end" and e["outcome"] == "failed"
    )
    assert chain[-1] == f"primitive tooth-deliver-toy: {first['reason']}"
    assert chain[0].startswith("(tooth-collect-toys 8)")
    assert "Procedure TOOTH-COLLECT-TOYS FAILED!" in run.transcript(cycles=False)
    assert run.metrics().as_json()["tasks_failed"] == 1


def test_the_left_photocell_is_dead_in_the_run() -> None:
    readings: dict[str, list[float]] = {cell: [] for cell in PHOTOCELLS}

    def sample(run: MissionRun) -> None:
        face = run.assembly.simulation.robot
        for cell in PHOTOCELLS:
            readings[cell].append(float(face.read(cell)))

    run_mission(Mission.from_file(MISSION).replace(until=300.0), on_cycle=sample)
    assert readings["photo-2"] and max(readings["photo-2"]) == 0.0
    # The beacon was on the left often enough: the cells either side of the dead one saw it.
    assert max(readings["photo-1"]) > 0.0 and max(readings["photo-3"]) > 0.0
    assert all(max(readings[cell]) > 0.0 for cell in PHOTOCELLS if cell != "photo-2")


def left_photocells(robot_text: str) -> tuple[float, float]:
    """Photocells 2 (left) and 3 (rear-left) of a Tooth with the beacon 1.2 m away, 10 degrees
    behind its left."""
    world = sim.load_world(COURSE)
    robot = sim.robot_from_toml(robot_text, "tooth.toml")
    beacon = course()["beacon"]["position"]
    # South of the beacon, heading 10 degrees south of east: the beacon bears +100 degrees.
    start = (beacon[0], beacon[1] - 1.2, math.radians(-10.0))
    run = sim.Simulation(world, robot, PROGRAM, start=start)
    run.advance(until=0.1)
    return (run.robot.sensor("_photo_2"), run.robot.sensor("_photo_3"))


def test_photocell_2_is_dead_and_only_because_the_robot_file_says_so() -> None:
    text = (TOOTH / "robot.toml").read_text(encoding="utf-8")
    left, rear_left = left_photocells(text)
    assert left == 0.0
    assert rear_left == pytest.approx(150.0 * math.cos(math.radians(35.0)) / 1.2**2)
    alive = re.sub(r'(interface = "_photo_2"\n(?:.*\n){2})dead = true', r"\1dead = false", text)
    assert alive != text
    assert left_photocells(alive)[0] == pytest.approx(150.0 * math.cos(math.radians(10.0)) / 1.44)


def test_the_primitives_name_only_modules_and_channels_the_program_has() -> None:
    library = parse((TOOTH / "schemas" / "primitives.schema").read_text(encoding="utf-8"))
    report = PROGRAM.report()
    modules = {m["name"] for m in report["modules"]}
    channels = {c["name"] for c in report["channels"]}
    (prim,) = library.primitives.values()
    assert set(prim.enable) == set(LAYER_3) <= modules
    schema_text = (TOOTH / "schemas" / "primitives.schema").read_text(encoding="utf-8")
    for name in ("toys-delivered", "grasps-abandoned", "grasps-failed"):
        assert name in schema_text and name in channels


# --------------------------------------------------------------------------------------------
# Layer 3's modules in isolation
# --------------------------------------------------------------------------------------------

QUIET = {
    "bump-front": False,
    "bump-front-left": False,
    "bump-front-right": False,
    "bump-rear-left": False,
    "bump-rear-right": False,
    "ir-left": False,
    "ir-right": False,
    "tach-left": 0.0,
    "tach-right": 0.0,
    "grasp-left": False,
    "grasp-right": False,
    "break-beam": False,
    **dict.fromkeys(PHOTOCELLS, 0.0),
}


def alone(module: str, cycles: int) -> Schedule:
    """A schedule that leaves only ``module`` of Layer 3 enabled, from the first cycle on."""
    others = tuple(m for m in LAYER_3 if m != module)
    return Schedule((Command(disable=others), *[Command()] * (cycles - 1)))


def inputs(cycles: int, **given: npt.ArrayLike) -> dict[str, npt.NDArray[Any]]:
    """Every sensor of the program for ``cycles`` cycles: ``given`` ones, the rest quiet."""
    out: dict[str, npt.NDArray[Any]] = {}
    for name, value in QUIET.items():
        column = np.asarray(given.get(name, value))
        out[name] = column if column.ndim else np.full(cycles, column)
    return out


@st.composite
def left_brighter(draw: st.DrawFn) -> tuple[dict[str, float], dict[str, float]]:
    """Photocell readings whose left cells each read at least their mirror on the right, one of
    them more; and the same readings mirrored."""
    right = draw(sensor_traces(dict.fromkeys(PHOTOCELLS, "analog"), length=1, analog_min=0.0))
    cells = {cell: float(values[0]) for cell, values in right[1].items()}
    for left, mirror in MIRRORS.items():
        cells[left] = cells[mirror] + draw(st.sampled_from([0.0, 0.0, 1.0, 50.0, 400.0]))
    if all(cells[left] == cells[mirror] for left, mirror in MIRRORS.items()):
        cells[draw(st.sampled_from(sorted(MIRRORS)))] += draw(st.floats(1.0, 500.0))
    mirrored = dict(cells)
    for left, mirror in MIRRORS.items():
        mirrored[left], mirrored[mirror] = cells[mirror], cells[left]
    return cells, mirrored


def steering(cells: dict[str, float], cycles: int = 3) -> float:
    """SEEK-BEACON's direction, carrying a toy, after ``cycles`` cycles of these readings."""
    times = np.arange(cycles) * CYCLE
    sensors = inputs(cycles, **{"grasp-left": True, **cells})
    out = run_schedule(
        PROGRAM, times, sensors, alone("seek-beacon", cycles), read=["nominal-direction"]
    )
    return float(out["nominal-direction"][-1])


@FAST
@given(left_brighter())
def test_seek_beacon_turns_toward_the_brighter_side(
    readings: tuple[dict[str, float], dict[str, float]],
) -> None:
    cells, mirrored = readings
    left = steering(cells)
    assert 0.0 < left <= CONSTANTS["max-steer"]
    right = steering(mirrored)
    assert right == pytest.approx(-left, abs=1e-9)


@FAST
@given(st.floats(0.0, 2000.0), st.floats(0.0, 2000.0))
def test_seek_beacon_with_the_dead_cell_still_turns_left_toward_a_beacon_on_the_left(
    near: float, far: float
) -> None:
    # The beacon on the left is seen by photocells 1 and 3 (photocell 2 reads nothing): the
    # sum still points left, only less far, which is why Tooth turned "slightly" late (5.1.4).
    assert steering({"photo-1": near + 1.0, "photo-3": far + 1.0}) > 0.0


def grasping(break_beam: npt.NDArray[np.bool_], **given: npt.ArrayLike) -> dict[str, Any]:
    """GRASP-TOY alone, at Tooth's rate, over a break-beam trace; the grasp sensors never feel
    a toy unless ``given`` says so."""
    cycles = len(break_beam)
    times = np.arange(cycles) * CYCLE
    sensors = inputs(cycles, **{"break-beam": break_beam, **given})
    read = ["grasps-failed", "grasps-abandoned", "gripper-close", "nominal-speed"]
    return run_schedule(PROGRAM, times, sensors, alone("grasp-toy", cycles), read=read)


def beam_traces(max_length: int) -> st.SearchStrategy[npt.NDArray[np.bool_]]:
    """Break-beam traces at Tooth's rate, from sensor_traces: long runs of on and off."""
    return sensor_traces(
        {"on": "bit", "keep": "digital"},
        min_length=1,
        max_length=max_length // 20,
        digital_min=1,
        digital_max=40,
    ).map(lambda trace: np.repeat(trace[1]["on"], trace[1]["keep"])[:max_length])


@FAST
@given(beam_traces(max_length=380))
def test_grasp_toy_gives_up_after_max_grasps_failed_grasps(beam: npt.NDArray[np.bool_]) -> None:
    # Less than FORGET-TIME (20 s) of trace: every failure counts toward the same object.
    out = grasping(beam)
    failed, abandoned = out["grasps-failed"], out["grasps-abandoned"]
    assert np.all(abandoned == failed // int(CONSTANTS["max-grasps"]))
    assert np.all(np.diff(failed) >= 0) and np.all(np.diff(failed) <= 1)
    # Having given up it backs away: the cycle after, Layer 3 asks for BACK-SPEED.
    for cycle in np.flatnonzero(np.diff(abandoned) > 0) + 1:
        if cycle + 1 < len(beam):
            assert out["nominal-speed"][cycle + 1] == CONSTANTS["back-speed"]
    # A grasp starts only with something between the jaws.
    close = out["gripper-close"].astype(bool)
    starts = np.flatnonzero(close[1:] & ~close[:-1]) + 1
    assert np.all(beam[starts])


def test_grasp_toy_backs_away_from_an_object_it_cannot_pick_up() -> None:
    out = grasping(np.ones(200, dtype=bool))  # a toy in the jaws that never comes: 10 s
    assert out["grasps-failed"][-1] >= CONSTANTS["max-grasps"]
    assert out["grasps-abandoned"][-1] >= 1
    first = int(np.argmax(out["grasps-abandoned"] > 0))
    give_up = int(CONSTANTS["give-up-time"] / CYCLE)
    assert np.all(out["nominal-speed"][first + 1 : first + give_up - 1] < 0.0)


def test_grasp_toy_holds_what_it_feels() -> None:
    beam = np.ones(60, dtype=bool)
    grasp = np.zeros(60, dtype=bool)
    grasp[3:] = True  # the jaws close on the toy
    out = grasping(beam, **{"grasp-left": grasp})
    assert out["grasps-failed"][-1] == 0
    assert np.all(out["gripper-close"][3:])


@FAST
@given(
    beam_traces(max_length=200),
    st.floats(CONSTANTS["near-light"] + 1.0, 5000.0),
    st.sampled_from(PHOTOCELLS),
)
def test_grasp_toy_never_starts_a_grasp_by_the_beacon(
    beam: npt.NDArray[np.bool_], light: float, cell: str
) -> None:
    out = grasping(beam, **{cell: light})
    close = out["gripper-close"].astype(bool)
    # The computed brightness is seen from the second cycle on.
    assert not np.any(close[2:] & ~close[1:-1])


@FAST
@given(
    sensor_traces(
        {"grasp-left": "bit", "bump-front": "bit", "photo-0": "analog"},
        min_length=20,
        max_length=200,
        min_step=CYCLE,
        max_step=CYCLE,
        analog_min=0.0,
        analog_max=3000.0,
    )
)
def test_drop_toy_counts_only_toys_it_held(trace: Any) -> None:
    times, given_sensors = trace
    sensors = inputs(len(times), **given_sensors)
    out = run_schedule(
        PROGRAM, times, sensors, alone("drop-toy", len(times)), read=["toys-delivered"]
    )
    counted = np.flatnonzero(np.diff(out["toys-delivered"]) > 0) + 1
    assert np.all(np.diff(out["toys-delivered"]) >= 0)
    # A count shows the cycle after the release began, with a toy held then.
    assert np.all(given_sensors["grasp-left"][counted - 1])


@settings(FAST, max_examples=min(EXAMPLES, 25))
@given(st.data())
def test_whatever_the_sequencer_switches_layer_3_alone_moves_tooth(data: st.DataObject) -> None:
    # The sequencer may enable and disable Layer 3's modules between any two cycles: on a cycle
    # with all four off, nothing asks Tooth to move and the gripper's motors are off; with
    # WANDER alone on, it asks for CRUISE.
    times, given_sensors = data.draw(
        sensor_traces(
            {"grasp-left": "bit", "break-beam": "bit", "ir-right": "bit", "photo-0": "analog"},
            min_length=5,
            max_length=40,
            min_step=CYCLE,
            max_step=CYCLE,
            analog_min=0.0,
            analog_max=3000.0,
        )
    )
    schedule = data.draw(
        sequencer_schedules(PROGRAM, length=len(times), modules=LAYER_3, parameters=[])
    )
    read = ["nominal-speed", "gripper-close", "gripper-raise"]
    out = run_schedule(PROGRAM, times, inputs(len(times), **given_sensors), schedule, read=read)
    on = {m: schedule.enabled_before(PROGRAM, m) for m in LAYER_3}
    for cycle in range(len(times)):
        enabled = {m for m in LAYER_3 if on[m][cycle]}
        if not enabled:
            assert out["nominal-speed"][cycle] == 0.0, cycle
            assert not out["gripper-close"][cycle] and not out["gripper-raise"][cycle], cycle
        elif enabled == {"wander"}:
            assert out["nominal-speed"][cycle] == CONSTANTS["cruise"], cycle


def test_the_program_is_small_like_the_thesis() -> None:
    # "the thesis's whole program was about 5 kB": ours, state and code, is of that order.
    report = PROGRAM.report()
    assert report["state_bytes"] < 512
    assert math.isfinite(report["operations_per_cycle"]) and report["operations_per_cycle"] < 1000


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


def variant(tmp_path: Path, old: str, new: str) -> Path:
    """The collecting mission with one line changed, beside its schemas."""
    text = (TOOTH / "missions" / "collect_toys.toml").read_text(encoding="utf-8")
    assert old in text
    schemas = (TOOTH / "schemas").as_posix()
    text = text.replace(old, new).replace('schemas = ["../schemas"]', f'schemas = ["{schemas}"]')
    path = tmp_path / "collect.toml"
    path.write_text(text, encoding="utf-8")
    return path


def line_of(path: Path, start: str) -> int:
    lines = path.read_text(encoding="utf-8").splitlines()
    return next(i for i, line in enumerate(lines, 1) if line.startswith(start))


def test_a_mission_whose_program_lacks_layer_3_is_refused_at_the_primitive(
    tmp_path: Path,
) -> None:
    path = variant(tmp_path, 'program = "collect.alfa"', 'program = "avoid.alfa"')
    with pytest.raises(MissionError) as caught:
        start_run(Mission.from_file(path))
    message = str(caught.value)
    schema = TOOTH / "schemas" / "primitives.schema"
    assert message.startswith(f"{schema.as_posix()}:{line_of(schema, '(define-primitive')}:")
    assert "'wander' is not a module of the program" in message


def test_a_mission_in_a_world_with_no_beacon_is_refused_at_its_world_line(
    tmp_path: Path,
) -> None:
    path = variant(tmp_path, 'world = "tooth_course"', 'world = "office_floor"')
    with pytest.raises(MissionFileError) as caught:
        start_run(Mission.from_file(path))
    err = caught.value
    assert (err.filename, err.line, err.key) == (str(path), line_of(path, "world ="), "world")
    assert "has no [beacon]" in err.message and "expected a world with a beacon" in err.message


def test_a_world_with_its_beacon_inside_an_obstacle_is_refused_at_the_beacon() -> None:
    text = COURSE.read_text(encoding="utf-8").replace(
        "position = [3.3, 2.5]",
        "position = [3.8, 1.5]",  # inside the cabinet
    )
    with pytest.raises(sim.WorldError) as caught:
        sim.world_from_toml(text, "course.toml")
    err = caught.value
    assert err.filename == "course.toml"
    assert err.line == text.splitlines().index("[beacon]") + 1
    assert "the beacon [3.8, 1.5] lies inside polygon 3" in str(err)
