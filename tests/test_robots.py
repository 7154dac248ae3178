"""The robots (robots/<robot>/robot.toml) and their ALFA programs (robots/<robot>/alfa/*.alfa).

- every robot file parses and has the fields docs/sim.md documents, and each robot is the one its
  section of the thesis describes;
- every program compiles, reads only sensors its robot has and drives only its robot's actuators,
  and drives every actuator its robot's drive reads;
- the programs behave as the thesis says, over synthetic sensor traces (no simulator): Toto's
  safety modules (5.2.2), Toto's wall following (5.2.3.1), Tooth's obstacle avoidance (5.1.3),
  Robbie's heading control (5.3), the Lineland robot of example 2-4 (2.1.1).
"""

from __future__ import annotations

import itertools
import math
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from atlantis import alfa
from atlantis.cli import main
from atlantis.testing import sensor_traces

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
ROBOT_FILES = sorted(ROBOTS.glob("*/robot.toml"))
PROGRAMS = sorted(ROBOTS.glob("*/alfa/*.alfa"))

EXAMPLES = int(os.environ.get("ATLANTIS_EXAMPLES", "60"))
FAST = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])

Config = dict[str, Any]

# --------------------------------------------------------------------------------------------
# what docs/sim.md documents
# --------------------------------------------------------------------------------------------

ROBOT_FIELDS = {"name", "shape", "mass", "control_rate"}
OPTIONAL_ROBOT_FIELDS = {"physics_rate"}  # 60 Hz when a file states none
DRIVE_FIELDS = {
    "kind",
    "speed",
    "turn_rate",
    "left",
    "right",
    "track",
    "steer",
    "curvature",
    "wheelbase",
    "max_steer_deg",
    "min_turn_radius",
    "max_speed",
    "max_turn_rate",
    "acceleration",
    "misalignment_deg_per_m",
}
# Each kind's fields besides `kind` and `interface`: a mounting point and direction where the
# model uses one (bump arcs and photocell fields are bearings from the robot's origin).
SENSOR_FIELDS: dict[str, set[str]] = {
    "sonar": {
        "x",
        "y",
        "angle_deg",
        "beam_width_deg",
        "min_range",
        "max_range",
        "resolution",
        "accurate_range",
        "error_growth",
        "pair",
        "period",
    },
    "bump": {"angle_deg", "width_deg"},
    "infrared": {"x", "y", "angle_deg", "range"},
    "photocell": {"angle_deg", "width_deg", "dead"},
    "compass": {"noise_deg"},
    "odometry": {"interfaces", "heading_from"},
    "drive_current": {"gain"},
    "tachometer": {"wheel"},
    "gyro": {"drift_deg_per_hour", "noise_deg"},
    "inclinometer": {"axis"},
    "fuel": {"burn_per_hour", "refuel_per_minute"},
    "storage": {"capacity", "collect", "unload"},
    "grasp": set(),
    "break_beam": set(),
    "stereo": {
        "fov_deg",
        "pan_deg",
        "min_range",
        "max_range",
        "noise",
        "myopia",
        "phantoms",
        "frame_cost",
        "columns",
        "rows",
        "photo_range",
        "pan",
        "tilt",
    },
    "scanner": {"x", "y", "fov_deg", "beams", "max_range", "noise"},
    "orbiter": {"period", "delay", "noise"},
}
# Actuator interfaces a sensor table names (the pan-tilt head, the storage bin).
SENSOR_ACTUATORS = {"stereo": ("pan", "tilt"), "storage": ("collect", "unload")}
# Sensors that bind no single channel: frames, scans, and odometry's three channels.
NO_INTERFACE = {"stereo", "scanner", "odometry", "orbiter"}


def load(path: Path) -> Config:
    with path.open("rb") as f:
        return tomllib.load(f)


def robot(name: str) -> Config:
    return load(ROBOTS / name / "robot.toml")


def sensors_of(config: Config, kind: str) -> list[Config]:
    return [s for s in config.get("sensor", []) if s["kind"] == kind]


def sensor_interfaces(config: Config) -> set[str]:
    """Every sensor interface string a robot offers its programs."""
    names: set[str] = set()
    for sensor in config.get("sensor", []):
        if "interface" in sensor:
            names.add(sensor["interface"])
        if sensor["kind"] == "odometry":
            names.update(sensor["interfaces"].values())
    return names


def drive_interfaces(config: Config) -> set[str]:
    """The actuator interfaces the robot's drive reads."""
    drive = config["drive"]
    keys = {
        "synchro": ("speed", "turn_rate"),
        "differential": ("left", "right"),
        "steered": ("speed", "left", "right", "steer", "curvature"),
    }[drive["kind"]]
    return {drive[key] for key in keys if key in drive}


def actuator_interfaces(config: Config) -> set[str]:
    """Every actuator interface: the drive's, the pan-tilt head's, the storage bin's, the
    gripper's."""
    names = drive_interfaces(config)
    for sensor in config.get("sensor", []):
        names.update(
            sensor[key] for key in SENSOR_ACTUATORS.get(sensor["kind"], ()) if key in sensor
        )
    if "gripper" in config:
        names.update((config["gripper"]["close"], config["gripper"]["raise"]))
    return names


def program_interfaces(program: alfa.Program) -> tuple[set[str], set[str]]:
    """The sensor and the actuator interfaces a compiled program uses."""
    sensors: set[str] = set()
    actuators: set[str] = set()
    for channel in program.report()["channels"]:
        if channel["interface"] is not None:
            sensors.add(channel["interface"])
        if channel["actuator"] is not None:
            actuators.add(channel["actuator"])
    return sensors, actuators


# --------------------------------------------------------------------------------------------
# every robot file
# --------------------------------------------------------------------------------------------


def test_the_robots_are_there() -> None:
    names = {path.parent.name for path in ROBOT_FILES}
    assert {"tooth", "toto", "robbie", "robbie_scanner", "lineland"} <= names


@pytest.mark.parametrize("path", ROBOT_FILES, ids=lambda p: p.parent.name)
def test_robot_file_has_the_documented_fields(path: Path) -> None:
    config = load(path)
    assert set(config) <= {"robot", "drive", "sensor", "gripper"}
    body = config["robot"]
    assert ROBOT_FIELDS <= set(body) <= ROBOT_FIELDS | OPTIONAL_ROBOT_FIELDS
    assert body["name"] == path.parent.name
    shape = body["shape"]
    assert len(shape) == 1
    if "circle" in shape:
        assert shape["circle"] > 0.0
    else:
        length, width = shape["box"]
        assert length > 0.0 and width > 0.0
    assert body["mass"] > 0.0
    assert body["control_rate"] > 0.0

    drive = config["drive"]
    assert set(drive) <= DRIVE_FIELDS
    assert drive["max_speed"] > 0.0 and drive["acceleration"] > 0.0
    if drive["kind"] == "synchro":
        assert {"speed", "turn_rate", "max_turn_rate"} <= set(drive)
    elif drive["kind"] == "differential":
        assert {"left", "right", "track"} <= set(drive)
    else:
        assert drive["kind"] == "steered"
        assert ("speed" in drive) != ("left" in drive and "right" in drive)
        assert ("steer" in drive) != ("curvature" in drive)
        assert "max_steer_deg" in drive or "min_turn_radius" in drive
    for key in ("speed", "turn_rate", "left", "right", "steer", "curvature"):
        if key in drive:
            assert drive[key].startswith("_")

    seen: list[str] = []
    for sensor in config["sensor"]:
        kind = sensor["kind"]
        assert kind in SENSOR_FIELDS, kind
        assert set(sensor) <= {"kind", "interface"} | SENSOR_FIELDS[kind], sensor
        for key in ("x", "y", "angle_deg"):
            assert isinstance(sensor.get(key, 0.0), float)
        for key in SENSOR_ACTUATORS.get(kind, ()):
            if key in sensor:
                assert sensor[key].startswith("_")
        if kind in NO_INTERFACE:
            assert "interface" not in sensor
        else:
            assert sensor["interface"].startswith("_")
            seen.append(sensor["interface"])
        if kind == "odometry":
            assert set(sensor["interfaces"]) == {"x", "y", "heading"}
            seen.extend(sensor["interfaces"].values())
        if kind == "sonar":
            assert sensor["pair"] in range(6)
            assert 0.0 < sensor["min_range"] < sensor["max_range"]
    assert len(seen) == len(set(seen)), "an interface is bound twice"
    assert not set(seen) & actuator_interfaces(config), "an interface is sensor and actuator"
    if "gripper" in config:
        assert set(config["gripper"]) <= {"close", "raise", "reach", "miss"}


def test_tooth_is_the_robot_of_section_5_1_1() -> None:
    tooth = robot("tooth")
    assert tooth["robot"]["shape"] == {"box": [0.30, 0.20]}
    assert tooth["robot"]["control_rate"] == 20.0
    drive = tooth["drive"]
    assert drive["kind"] == "steered"
    assert {drive["left"], drive["right"], drive["steer"]} == {
        "_motor_left",
        "_motor_right",
        "_steer",
    }
    bumps = {s["interface"] for s in sensors_of(tooth, "bump")}
    assert bumps == {
        "_bump_front_left",
        "_bump_front",
        "_bump_front_right",
        "_bump_rear_left",
        "_bump_rear_right",
    }
    assert {s["interface"] for s in sensors_of(tooth, "infrared")} == {
        "_ir_front_left",
        "_ir_front_right",
    }
    assert len(sensors_of(tooth, "photocell")) == 8
    photo_angles = sorted(s["angle_deg"] % 360.0 for s in sensors_of(tooth, "photocell"))
    assert photo_angles == [45.0 * k for k in range(8)]
    assert {s["wheel"] for s in sensors_of(tooth, "tachometer")} == {"left", "right"}
    assert sensors_of(tooth, "grasp") and len(sensors_of(tooth, "break_beam")) == 1
    assert (tooth["gripper"]["close"], tooth["gripper"]["raise"]) == (
        "_gripper_close",
        "_gripper_raise",
    )
    # Ten one-bit sensors and ten analog ones (5.1.1).
    one_bit = ("bump", "grasp", "infrared", "break_beam")
    assert sum(len(sensors_of(tooth, kind)) for kind in one_bit) == 10
    assert sum(len(sensors_of(tooth, kind)) for kind in ("photocell", "tachometer")) == 10


def test_bump_sensors_cover_tooths_whole_perimeter() -> None:
    bumps = sensors_of(robot("tooth"), "bump")
    for bearing in range(-180, 180):
        assert any(
            abs((bearing - b["angle_deg"] + 180.0) % 360.0 - 180.0) <= b["width_deg"] / 2.0
            for b in bumps
        ), bearing


def test_toto_is_the_robot_of_section_5_2_1() -> None:
    toto = robot("toto")
    assert toto["robot"]["shape"] == {"circle": 0.15}
    assert toto["robot"]["control_rate"] == 10.0
    drive = toto["drive"]
    assert drive["kind"] == "synchro"
    assert (drive["speed"], drive["turn_rate"]) == ("_speed", "_turn")
    assert drive["misalignment_deg_per_m"] == 10.0
    sonars = {s["interface"]: s for s in sensors_of(toto, "sonar")}
    assert set(sonars) == {f"_sonar_{k}" for k in range(12)}
    for k in range(12):
        sonar = sonars[f"_sonar_{k}"]
        # Sonar k at 15 + 30k degrees: equiangular, none straight ahead, +-15 degrees from the
        # perpendicular on either side (5.2.3).
        assert math.isclose((sonar["angle_deg"] - 15.0 - 30.0 * k) % 360.0, 0.0, abs_tol=1e-9)
        assert sonar["beam_width_deg"] == 30.0
        assert sonar["period"] == 2.0 and sonar["min_range"] == 0.3
        assert sonar["resolution"] == 0.15 and sonar["accurate_range"] == 4.0
        # Pairs: k and k + 6, which face opposite ways.
        opposite = sonars[f"_sonar_{(k + 6) % 12}"]
        assert sonar["pair"] == opposite["pair"] == k % 6
        assert math.isclose(
            (sonar["angle_deg"] - opposite["angle_deg"]) % 360.0, 180.0, abs_tol=1e-9
        )
        # Mounted on the rim of the body, facing out.
        angle = math.radians(sonar["angle_deg"])
        assert math.isclose(sonar["x"], 0.15 * math.cos(angle), abs_tol=1e-3)
        assert math.isclose(sonar["y"], 0.15 * math.sin(angle), abs_tol=1e-3)
    assert [s["interface"] for s in sensors_of(toto, "compass")] == ["_compass"]
    assert len(sensors_of(toto, "odometry")) == 1
    assert [s["interface"] for s in sensors_of(toto, "drive_current")] == ["_drive_current"]


def test_robbie_is_the_robot_of_section_5_3() -> None:
    robbie = robot("robbie")
    assert robbie["robot"]["shape"] == {"box": [3.0, 1.5]}
    assert robbie["robot"]["control_rate"] == 2.0
    assert robbie["robot"]["mass"] > 1000.0
    drive = robbie["drive"]
    assert drive["kind"] == "steered"
    assert (drive["speed"], drive["curvature"]) == ("_speed", "_curvature")
    assert drive["min_turn_radius"] == 3.0
    assert math.isclose(drive["max_speed"], 2.0 / 60.0, rel_tol=0.01)
    (stereo,) = sensors_of(robbie, "stereo")
    assert stereo["fov_deg"] == [30.0, 23.0] and stereo["pan_deg"] == [-90.0, 90.0]
    assert stereo["min_range"] == 2.0 and stereo["frame_cost"] == 20.0
    assert [s["interface"] for s in sensors_of(robbie, "gyro")] == ["_gyro"]
    assert {s["axis"]: s["interface"] for s in sensors_of(robbie, "inclinometer")} == {
        "pitch": "_pitch",
        "roll": "_roll",
    }
    assert [s["interface"] for s in sensors_of(robbie, "fuel")] == ["_fuel"]
    assert [s["interface"] for s in sensors_of(robbie, "storage")] == ["_storage"]
    assert not sensors_of(robbie, "scanner")


def test_robbie_scanner_is_robbie_with_a_scanner() -> None:
    robbie, scanner = robot("robbie"), robot("robbie_scanner")
    assert scanner["drive"] == robbie["drive"]
    assert {k: v for k, v in scanner["robot"].items() if k != "name"} == {
        k: v for k, v in robbie["robot"].items() if k != "name"
    }

    # Its odometry keeps the wheels' heading (scan matching is measured against plain dead
    # reckoning), where Robbie's turns with the gyro; every other sensor is Robbie's.
    def wheel_heading(sensor: dict[str, object]) -> dict[str, object]:
        return {k: v for k, v in sensor.items() if k != "heading_from"}

    ours = [wheel_heading(s) for s in robbie["sensor"]]
    extra = [s for s in scanner["sensor"] if s not in ours]
    assert [s["kind"] for s in extra] == ["scanner"]
    assert len(scanner["sensor"]) == len(robbie["sensor"]) + 1
    assert [s.get("heading_from") for s in sensors_of(robbie, "odometry")] == ["gyro"]
    assert [s.get("heading_from") for s in sensors_of(scanner, "odometry")] == [None]


def test_lineland_has_one_forward_range_sensor() -> None:
    lineland = robot("lineland")
    assert lineland["drive"]["kind"] == "synchro"
    (sensor,) = lineland["sensor"]
    assert sensor["kind"] == "sonar" and sensor["interface"] == "_range"
    assert sensor["angle_deg"] == 0.0 and sensor["beam_width_deg"] == 5.0


# --------------------------------------------------------------------------------------------
# every program
# --------------------------------------------------------------------------------------------


def test_there_are_programs() -> None:
    names = {f"{p.parent.parent.name}/{p.stem}" for p in PROGRAMS}
    assert {
        "toto/safety",
        "toto/wall_follow",
        "toto/wander",
        "tooth/avoid",
        "robbie/drive",
        "lineland/child",
    } <= names


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: f"{p.parent.parent.name}/{p.stem}")
def test_program_checks(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["alfa", "check", str(path)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert out.startswith(f"{path}: ok")
    # Every channel a module drives feeds something: no module drives nothing.
    for module in alfa.compile_file(path).report()["modules"]:
        assert module["drives"], module["name"]


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: f"{p.parent.parent.name}/{p.stem}")
def test_program_fits_its_robot(path: Path) -> None:
    config = load(path.parent.parent / "robot.toml")
    sensors, actuators = program_interfaces(alfa.compile_file(path))
    assert sensors <= sensor_interfaces(config)
    assert actuators <= actuator_interfaces(config)
    assert drive_interfaces(config) <= actuators, "the program leaves a drive actuator unbound"


# --------------------------------------------------------------------------------------------
# running a program over a trace
# --------------------------------------------------------------------------------------------


def compiled(relative: str) -> alfa.Program:
    return alfa.compile_file(ROBOTS / relative)


def step_through(
    runtime: alfa.Runtime,
    times: npt.ArrayLike,
    sensors: Mapping[str, npt.ArrayLike],
    channels: Iterable[str],
) -> dict[str, npt.NDArray[Any]]:
    """Steps ``runtime`` once per time and reads ``channels`` after every cycle."""
    names = list(channels)
    columns = {sensor: np.asarray(values) for sensor, values in sensors.items()}
    rows: dict[str, list[Any]] = {name: [] for name in names}
    for i, now in enumerate(np.asarray(times, dtype=np.float64)):
        for sensor, values in columns.items():
            runtime.set_sensor(sensor, values[i].item())
        runtime.step(float(now))
        for name in names:
            rows[name].append(runtime.read(name))
    return {name: np.asarray(values) for name, values in rows.items()}


def spans(flags: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """The ``[start, end)`` index ranges where ``flags`` holds."""
    out: list[tuple[int, int]] = []
    start: int | None = None
    for i, flag in enumerate(flags):
        if flag and start is None:
            start = i
        if not flag and start is not None:
            out.append((start, i))
            start = None
    if start is not None:
        out.append((start, len(flags)))
    return out


# --------------------------------------------------------------------------------------------
# Toto: the safety modules (5.2.2)
# --------------------------------------------------------------------------------------------

FORWARD_SONARS = (0, 1, 2, 9, 10, 11)
REAR_SONARS = (3, 4, 5, 6, 7, 8)
MINIMAL = 0.3  # what a sonar reads for anything nearer than its 0.3 m minimum range
TOTO_DT = 0.1  # Toto runs 10 cycles a second


def sonar_inputs(readings: npt.NDArray[np.float64]) -> dict[str, npt.ArrayLike]:
    """``readings`` (cycles x 12) as the twelve sonar interfaces."""
    return {f"_sonar_{k}": readings[:, k] for k in range(12)}


sonar_reading = st.one_of(
    st.just(MINIMAL),
    st.sampled_from([0.45, 0.6, 0.75, 1.5, 6.0]),
    st.floats(0.3, 6.0, allow_nan=False),
)


@FAST
@given(
    readings=st.integers(2, 40).flatmap(
        lambda n: hnp.arrays(np.float64, (n, 12), elements=sonar_reading)
    ),
    cruise=st.floats(0.0, 1.0, allow_nan=False),
)
def test_safety_stops_at_a_minimal_reading_and_holds_speed_to_d_over_4(
    readings: npt.NDArray[np.float64], cruise: float
) -> None:
    runtime = compiled("toto/alfa/safety.alfa").instantiate()
    runtime.set_parameter("cruise-speed", cruise)
    cycles = len(readings)
    sensors = {**sonar_inputs(readings), "_drive_current": np.zeros(cycles)}
    speed = runtime.run(sensors, np.arange(cycles) * TOTO_DT)["speed"]
    nearest = readings[:, FORWARD_SONARS].min(axis=1)
    assert np.all(speed >= 0.0)
    assert np.all(speed <= nearest / 4.0 + 1e-12)
    assert np.all(speed[nearest <= MINIMAL] == 0.0)
    # It does not stop for nothing: from the second cycle on (the wish takes one cycle to reach
    # DESIRED-SPEED) the speed is the cruise speed or d / 4, whichever is lower.
    expected = np.where(nearest <= 0.35, 0.0, np.minimum(cruise, nearest / 4.0))
    np.testing.assert_allclose(speed[1:], expected[1:])


@pytest.mark.parametrize("sonar", FORWARD_SONARS)
def test_safety_watches_all_six_forward_sonars(sonar: int) -> None:
    runtime = compiled("toto/alfa/safety.alfa").instantiate()
    runtime.set_parameter("cruise-speed", 0.3)
    readings = np.full((30, 12), 6.0)
    readings[10:20, sonar] = MINIMAL
    out = step_through(
        runtime,
        np.arange(30) * TOTO_DT,
        {**sonar_inputs(readings), "_drive_current": np.zeros(30)},
        ["speed", "blocked"],
    )
    assert np.all(out["speed"][10:20] == 0.0) and np.all(out["blocked"][10:20])
    assert np.all(out["speed"][2:10] == 0.3) and np.all(out["speed"][20:] == 0.3)
    assert not np.any(out["blocked"][:10]) and not np.any(out["blocked"][20:])


@pytest.mark.parametrize("sonar", REAR_SONARS)
def test_safety_ignores_the_rear_sonars(sonar: int) -> None:
    runtime = compiled("toto/alfa/safety.alfa").instantiate()
    runtime.set_parameter("cruise-speed", 0.3)
    readings = np.full((20, 12), 6.0)
    readings[5:, sonar] = MINIMAL
    speed = runtime.run(
        {**sonar_inputs(readings), "_drive_current": np.zeros(20)}, np.arange(20) * TOTO_DT
    )["speed"]
    assert np.all(speed[1:] == 0.3)


def test_safety_stops_on_a_high_drive_current_and_tries_again() -> None:
    # From t = 2 s an obstacle below the sonars blocks the wheels: the drive current is high
    # whenever the robot is told to move.
    runtime = compiled("toto/alfa/safety.alfa").instantiate()
    runtime.set_parameter("cruise-speed", 0.2)
    for k in range(12):
        runtime.set_sensor(f"_sonar_{k}", 6.0)
    times = np.arange(120) * TOTO_DT
    speed, stalled = [], []
    for now in times:
        pushing = now >= 2.0 and runtime.read("speed") > 0.0
        runtime.set_sensor("_drive_current", 2.5 if pushing else 0.1)
        runtime.step(float(now))
        speed.append(runtime.read("speed"))
        stalled.append(runtime.read("stalled"))
    moving = np.asarray(speed) > 0.0
    assert np.array_equal(np.asarray(stalled), ~moving & (times > 1.0))
    assert np.all(moving[1:30])  # free until t = 2 s, and for the stall time after
    stops = [(start + 1, end + 1) for start, end in spans(~moving[1:]) if end < len(times) - 1]
    assert len(stops) >= 2
    for start, end in stops:
        # Each stop comes once the current has stayed high for a second, and lasts 3 s...
        assert math.isclose(times[end] - times[start], 3.0, abs_tol=0.15)
    for (_, end), (start, _) in itertools.pairwise(stops):
        # ... and then it tries again, for a second.
        assert math.isclose(times[start] - times[end], 1.1, abs_tol=0.15)
    assert math.isclose(times[stops[0][0]], 3.0, abs_tol=0.15)


@pytest.mark.parametrize("program", ["toto/alfa/wander.alfa", "toto/alfa/wall_follow.alfa"])
@FAST
@given(data=st.data())
def test_safety_wins_in_every_toto_program(program: str, data: st.DataObject) -> None:
    compiled_program = compiled(program)
    runtime = compiled_program.instantiate()
    for module in compiled_program.modules:
        runtime.enable(module)
    sonars = {f"sonar-{k}": "analog" for k in range(12)}
    times, sensors = data.draw(
        sensor_traces(sonars, min_length=2, max_length=40, analog_min=0.3, analog_max=6.0)
    )
    cycles = len(times)
    inputs: dict[str, npt.ArrayLike] = {
        **sensors,
        "drive-current": np.zeros(cycles),
        "_odo_x": np.linspace(0.0, 5.0, cycles),
        "_odo_y": np.zeros(cycles),
    }
    if program.endswith("wander.alfa"):
        del inputs["_odo_x"], inputs["_odo_y"]
    speed = runtime.run(inputs, times)["speed"]
    nearest = np.min([sensors[f"sonar-{k}"] for k in FORWARD_SONARS], axis=0)
    assert np.all(speed >= 0.0)
    assert np.all(speed <= nearest / 4.0 + 1e-12)
    assert np.all(speed[nearest <= 0.35] == 0.0)


# --------------------------------------------------------------------------------------------
# Toto: wall following (5.2.3.1)
# --------------------------------------------------------------------------------------------

SHORT, NOMINAL, LONG = 0.4, 0.75, 3.0
CLOCKWISE, COUNTER_CLOCKWISE, STRAIGHT = -1, 1, 0

# Figure 5.2-6, for a wall on the left: (front reading, rear reading) -> the way Toto turns.
ALIGNMENT_TABLE = {
    (LONG, SHORT): COUNTER_CLOCKWISE,
    (LONG, NOMINAL): COUNTER_CLOCKWISE,
    (LONG, LONG): COUNTER_CLOCKWISE,
    (NOMINAL, SHORT): CLOCKWISE,
    (NOMINAL, NOMINAL): STRAIGHT,
    (NOMINAL, LONG): CLOCKWISE,
    (SHORT, SHORT): CLOCKWISE,
    (SHORT, NOMINAL): CLOCKWISE,
    (SHORT, LONG): CLOCKWISE,
}


def wall_follow(
    front: Sequence[float], rear: Sequence[float], odo_x: Sequence[float] | None = None
) -> dict[str, npt.NDArray[Any]]:
    """Runs WALL-FOLLOW over left-side readings (sonar 2 in front, sonar 3 behind)."""
    runtime = compiled("toto/alfa/wall_follow.alfa").instantiate()
    assert not runtime.is_enabled("wall-follow")
    runtime.enable("wall-follow")
    cycles = len(front)
    readings = np.full((cycles, 12), 6.0)
    readings[:, 2] = front
    readings[:, 3] = rear
    sensors: dict[str, npt.ArrayLike] = {
        **sonar_inputs(readings),
        "_drive_current": [0.0] * cycles,
        "_odo_x": odo_x if odo_x is not None else [0.0] * cycles,
        "_odo_y": [0.0] * cycles,
    }
    return step_through(
        runtime,
        np.arange(cycles) * TOTO_DT,
        sensors,
        ["turn", "speed", "wall-follow-failure", "aligned"],
    )


@pytest.mark.parametrize(("front", "rear"), list(ALIGNMENT_TABLE))
def test_wall_following_turns_as_figure_5_2_6_says(front: float, rear: float) -> None:
    out = wall_follow([front] * 5, [rear] * 5)
    expected = ALIGNMENT_TABLE[(front, rear)]
    turn = out["turn"]
    assert np.all(np.sign(turn) == expected)
    # Slowly: about two degrees a second (5.2.3.2).
    assert np.all(np.abs(turn) <= math.radians(2.5))
    # Aligned: both readings true (not long, so not specular) and agreeing, however near.
    assert np.all(out["aligned"] == (front == rear != LONG))


def test_wall_following_moves_along_an_aligned_wall() -> None:
    out = wall_follow([NOMINAL] * 20, [NOMINAL] * 20, odo_x=list(np.linspace(0.0, 0.5, 20)))
    assert np.all(out["speed"][2:] > 0.05)
    assert np.all(out["wall-follow-failure"] == 0)


def test_wall_following_stops_for_a_door_and_reports_it() -> None:
    # Both readings long for good: stop, wait a sonar cycle while turning a little, then fail.
    cycles = 60
    out = wall_follow([NOMINAL] * 10 + [LONG] * 50, [NOMINAL] * 10 + [LONG] * 50)
    assert np.all(out["speed"][11:] == 0.0)
    failure = out["wall-follow-failure"]
    first = int(np.argmax(failure == 1))
    assert failure[first] == 1 and math.isclose(first * TOTO_DT - 1.0, 2.5, abs_tol=0.25)
    assert np.all(failure[first:] == 1) and np.all(failure[:first] == 0)
    assert len(failure) == cycles


def test_wall_following_goes_on_after_a_double_specular_reflection() -> None:
    # Both long for a second only (turning brought the front sonar back): no door.
    front = [NOMINAL] * 10 + [LONG] * 10 + [NOMINAL] * 40
    rear = [NOMINAL] * 10 + [LONG] * 10 + [NOMINAL] * 40
    out = wall_follow(front, rear)
    assert np.all(out["wall-follow-failure"] == 0)
    assert np.all(out["speed"][11:21] == 0.0) and np.all(out["speed"][23:] > 0.05)


def test_wall_following_gives_up_after_two_metres_without_alignment() -> None:
    cycles = 40
    odo_x = list(np.linspace(0.0, 3.0, cycles))  # moving, but never aligned
    out = wall_follow([NOMINAL] * cycles, [SHORT] * cycles, odo_x=odo_x)
    failure = out["wall-follow-failure"]
    lost = np.flatnonzero(failure == 2)
    assert lost.size and np.all(failure[lost[0] :] == 2)
    assert math.isclose(odo_x[lost[0]], 2.0, abs_tol=0.1)
    assert np.all(out["speed"][lost[0] + 1 :] == 0.0)


# --------------------------------------------------------------------------------------------
# Tooth: obstacle avoidance (5.1.3)
# --------------------------------------------------------------------------------------------

TOOTH_DT = 0.05  # Tooth runs 20 cycles a second
TOOTH_CHANNELS = ["speed", "direction", "motor-left", "motor-right", "steer-motor"]


def tooth(
    seconds: float,
    events: Mapping[str, Sequence[tuple[float, float]]] | None = None,
    tach: float | None = None,
) -> tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[Any]]]:
    """Runs avoid.alfa for ``seconds``; ``events`` maps a BIT sensor to the ``(from, to)``
    intervals when it is on. The tachometers follow the motors (no stall) unless ``tach``
    pins them to a value."""
    runtime = compiled("tooth/alfa/avoid.alfa").instantiate()
    times = np.arange(round(seconds / TOOTH_DT), dtype=np.float64) * TOOTH_DT
    bits = {
        name: [any(lo <= t < hi for lo, hi in intervals) for t in times]
        for name, intervals in (events or {}).items()
    }
    rows: dict[str, list[Any]] = {name: [] for name in TOOTH_CHANNELS}
    for i, now in enumerate(times):
        for name, values in bits.items():
            runtime.set_sensor(name, values[i])
        for side in ("left", "right"):
            wheel = runtime.read(f"motor-{side}") if tach is None else tach
            runtime.set_sensor(f"_tach_{side}", wheel)
        runtime.step(float(now))
        for name in TOOTH_CHANNELS:
            rows[name].append(runtime.read(name))
    return times, {name: np.asarray(values) for name, values in rows.items()}


def test_tooth_drives_forward_by_default() -> None:
    _, out = tooth(3.0)
    assert np.all(out["speed"] == 0.15) and np.all(out["direction"] == 0.0)
    assert np.all(out["motor-left"][1:] == 0.15) and np.all(out["motor-right"][1:] == 0.15)


@pytest.mark.parametrize(
    ("sensors", "steer"),
    [
        (["_bump_front"], None),
        (["_bump_front_left"], 1),
        (["_bump_front_right"], -1),
        (["_ir_front_left", "_ir_front_right"], 1),
    ],
)
def test_tooth_backs_up_after_a_front_bump_for_the_timers_duration(
    sensors: list[str], steer: int | None
) -> None:
    times, out = tooth(6.0, {name: [(2.0, 2.1)] for name in sensors})
    backing = spans(out["speed"] < 0.0)
    assert len(backing) == 1
    start, end = backing[0]
    # Starts the cycle after the bump, lasts the backup time (1 s), then forward again.
    assert math.isclose(times[start], 2.05, abs_tol=1e-9)
    assert math.isclose(times[end] - times[start], 1.0, abs_tol=TOOTH_DT + 1e-9)
    assert np.all(out["speed"][start:end] == -0.12)
    assert np.all(out["speed"][end:] == 0.15) and np.all(out["speed"][:start] == 0.15)
    # The wheels follow one cycle behind; backing, the nose swings away from the side touched.
    assert np.all(out["motor-left"][start + 1 : end + 1] < 0.0)
    assert np.all(out["motor-right"][start + 1 : end + 1] < 0.0)
    direction = out["direction"][start:end]
    if steer is None:
        assert np.all(direction != 0.0)
    else:
        assert np.all(np.sign(direction) == steer)
        # With the wheel turned left the robot turns about a centre on its left, whichever way it
        # goes: the left wheel, the inner one, runs slower.
        left, right = (np.abs(out[f"motor-{side}"][start + 2 : end]) for side in ("left", "right"))
        assert np.all(left < right) if steer > 0 else np.all(left > right)


def test_tooth_backs_up_longer_when_forced_back_again_early() -> None:
    # A dead end: bumped again 0.5 s after backing up for 1 s, then again.
    times, out = tooth(12.0, {"_bump_front": [(1.0, 1.05), (2.55, 2.6), (5.0, 5.05)]})
    durations = [times[end] - times[start] for start, end in spans(out["speed"] < 0.0)]
    assert len(durations) == 3
    assert math.isclose(durations[0], 1.0, abs_tol=TOOTH_DT + 1e-9)
    assert math.isclose(durations[1], 1.5, abs_tol=TOOTH_DT + 1e-9)
    assert math.isclose(durations[2], 2.25, abs_tol=TOOTH_DT + 1e-9)


def test_tooth_backs_up_for_the_base_time_after_getting_somewhere() -> None:
    times, out = tooth(12.0, {"_bump_front": [(1.0, 1.05), (8.0, 8.05)]})
    durations = [times[end] - times[start] for start, end in spans(out["speed"] < 0.0)]
    assert len(durations) == 2
    assert all(math.isclose(d, 1.0, abs_tol=TOOTH_DT + 1e-9) for d in durations)


def test_tooth_stops_backing_at_a_rear_bump() -> None:
    times, out = tooth(6.0, {"_bump_front": [(1.0, 1.05)], "_bump_rear_left": [(1.5, 1.55)]})
    speed = out["speed"]
    backing = spans(speed < 0.0)
    assert len(backing) == 1 and times[backing[0][1]] <= 1.6
    stopped = spans(speed == 0.0)
    assert len(stopped) == 1
    start, end = stopped[0]
    assert math.isclose(times[end] - times[start], 1.0, abs_tol=TOOTH_DT + 1e-9)
    assert np.all(speed[end:] == 0.15)


@pytest.mark.parametrize(("sensor", "steer"), [("_ir_front_left", -1), ("_ir_front_right", 1)])
def test_tooth_veers_away_from_one_infrared_reading(sensor: str, steer: int) -> None:
    times, out = tooth(4.0, {sensor: [(1.0, 1.5)]})
    veering = spans(out["direction"] != 0.0)
    assert len(veering) == 1
    start, end = veering[0]
    assert np.all(np.sign(out["direction"][start:end]) == steer)
    # The turn outlasts the reading by the veer timer (0.8 s), and Tooth keeps going forward.
    assert math.isclose(times[end], 1.5 + 0.8, abs_tol=2 * TOOTH_DT)
    assert np.all(out["speed"] == 0.15)
    assert np.all(np.sign(out["steer-motor"][start + 1 : end + 1]) == steer)


def test_tooth_backs_up_on_a_stall_and_stops_on_a_stall_backing_up() -> None:
    # The wheels never turn: stalled going forward, Tooth backs up; stalled backing, it stops
    # for a few seconds; then it tries again.
    times, out = tooth(12.0, tach=0.0)
    speed = out["speed"]
    backing = spans(speed < 0.0)
    stopped = spans(speed == 0.0)
    assert backing and stopped
    first_back, first_stop = backing[0], stopped[0]
    assert 0.4 <= times[first_back[0]] <= 0.7  # the stall time is 0.5 s
    assert first_stop[0] == first_back[1]  # stalled again while backing
    assert math.isclose(times[first_stop[1]] - times[first_stop[0]], 3.0, abs_tol=0.1)
    assert speed[first_stop[1]] == 0.15  # and then it tries again


def test_tooth_scrambles_its_steering_in_a_futile_loop() -> None:
    # Bumped every 2 s: forward, back, forward, back... the futile-loop breaker takes the steering.
    bumps = [(t, t + 0.05) for t in np.arange(1.0, 30.0, 2.0)]
    times, out = tooth(30.0, {"_bump_front": bumps})
    changes = np.count_nonzero(np.diff(np.sign(out["speed"])) != 0)
    assert changes >= 6
    # Once six changes of direction have happened, the steering is something neither COMMAND
    # (0.0) nor AVOID (+-30 degrees) asks for.
    strange = (np.abs(out["direction"]) > 1e-9) & (np.abs(np.abs(out["direction"]) - 0.5236) > 1e-6)
    assert np.any(strange)
    assert times[int(np.argmax(strange))] < 15.0


# --------------------------------------------------------------------------------------------
# Robbie: heading control (5.3)
# --------------------------------------------------------------------------------------------


def robbie_drive(
    goal: float, gyro: float, fuel: float = 1.0, pitch: float = 0.0, roll: float = 0.0
) -> dict[str, Any]:
    runtime = compiled("robbie/alfa/drive.alfa").instantiate()
    runtime.set_parameter("goal-heading", goal)
    for name, value in (("_gyro", gyro), ("_fuel", fuel), ("_pitch", pitch), ("_roll", roll)):
        runtime.set_sensor(name, value)
    runtime.step(0.0)
    return {name: runtime.read(name) for name in ("speed", "curvature", "halted")}


@pytest.mark.parametrize(
    ("goal", "gyro", "curvature"),
    [
        (0.0, 0.0, 0.0),
        (0.2, 0.0, 0.1),
        (-0.2, 0.0, -0.1),
        (2.0, 0.0, 1.0 / 3.0),  # at most the 3 m minimum turning radius
        (-2.0, 0.0, -1.0 / 3.0),
        (3.0, -3.0, 0.5 * (6.0 - 2.0 * math.pi)),  # the short way round, across +-pi
        (-3.0, 3.0, -0.5 * (6.0 - 2.0 * math.pi)),
    ],
)
def test_robbie_steers_towards_the_goal_heading(goal: float, gyro: float, curvature: float) -> None:
    out = robbie_drive(goal, gyro)
    assert math.isclose(out["curvature"], curvature, rel_tol=1e-3, abs_tol=1e-9)
    assert math.isclose(out["speed"], 2.0 / 60.0, rel_tol=0.01)
    assert out["halted"] == 0


@pytest.mark.parametrize(
    ("fuel", "pitch", "roll", "halted"),
    [(0.05, 0.0, 0.0, 1), (1.0, 0.3, 0.0, 2), (1.0, 0.0, -0.3, 2), (1.0, -0.3, 0.0, 2)],
)
def test_robbie_stops_on_low_fuel_or_a_large_tilt(
    fuel: float, pitch: float, roll: float, halted: int
) -> None:
    out = robbie_drive(1.0, 0.0, fuel=fuel, pitch=pitch, roll=roll)
    assert out["speed"] == 0.0 and out["curvature"] == 0.0
    assert out["halted"] == halted


def test_robbie_drives_over_small_bumps() -> None:
    out = robbie_drive(0.0, 0.0, fuel=0.5, pitch=0.05, roll=-0.05)
    assert out["speed"] > 0.0 and out["halted"] == 0


@FAST
@given(readings=st.lists(st.tuples(st.booleans(), st.booleans()), min_size=1, max_size=40))
def test_robbie_counts_each_touch_its_bumpers_feel_begin(
    readings: list[tuple[bool, bool]],
) -> None:
    """The standing primitives fail on a touch begun, which a bumper already on at their start
    and on again after letting go would hide: each bumper's count grows at each rising edge."""
    runtime = compiled("robbie/alfa/drive.alfa").instantiate()
    before = (False, False)
    expected = [0, 0]
    for cycle, (front, rear) in enumerate(readings):
        runtime.set_sensor("_bump_front", float(front))
        runtime.set_sensor("_bump_rear", float(rear))
        runtime.step(0.5 * cycle)
        expected[0] += front and not before[0]
        expected[1] += rear and not before[1]
        before = (front, rear)
        assert [runtime.read("front-touches"), runtime.read("rear-touches")] == expected


# --------------------------------------------------------------------------------------------
# Lineland: example 2-4 (2.1.1)
# --------------------------------------------------------------------------------------------


@FAST
@given(ranges=hnp.arrays(np.float64, st.integers(1, 50), elements=st.floats(0.0, 10.0)))
def test_the_lineland_robot_never_backs_up(ranges: npt.NDArray[np.float64]) -> None:
    program = compiled("lineland/alfa/child.alfa")
    out = program.instantiate().run({"_range": ranges}, np.arange(len(ranges)) * 0.1)
    speed, turn = out["speed"], out["turn"]
    assert np.all(speed >= 0.0)
    assert np.all(turn == 0.0)
    np.testing.assert_allclose(speed, np.where(ranges > 0.25, 0.5 * (ranges - 0.25), 0.0))
