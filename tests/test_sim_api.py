"""The simulator's Python API (docs/sim.md): determinism, the robot's face (no ground truth),
the clock, errors that name the file and line, binding a program to a robot, the robot's face in
a closed loop, and real-time pacing."""

from __future__ import annotations

import gc
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from atlantis import alfa
from atlantis.errors import AtlantisError

sim = pytest.importorskip("atlantis.sim")
if not hasattr(sim, "Simulation"):
    pytest.skip("the simulator core is not built", allow_module_level=True)

ROOT = Path(__file__).resolve().parent.parent

# A 10 m x 4 m corridor closed by a wall at x = 8.
CORRIDOR = """\
[world]
name = "corridor"
bounds = [0.0, 0.0, 10.0, 4.0]

[[wall]]
from = [8.0, 0.0]
to = [8.0, 4.0]
"""

# A cart with a noisy compass and one clean sonar looking straight ahead from its front.
CART = """\
[robot]
name = "cart"
shape = { circle = 0.2 }
control_rate = 10.0

[drive]
kind = "synchro"
speed = "_speed"
turn_rate = "_turn"
max_speed = 0.5
max_turn_rate = 1.0
acceleration = 1.0

[[sensor]]
kind = "compass"
interface = "_compass"
noise_deg = 5.0

[[sensor]]
kind = "sonar"
interface = "_range"
x = 0.2
angle_deg = 0.0
min_range = 0.05
resolution = 0.01
error_growth = 0.0
period = 0.1
"""

# Steers by the noisy compass towards heading 0.3 rad: the path depends on the noise.
STEER = """\
(define-channel compass :sensor :analog "_compass")
(define-channel speed :maximum 0.3 :actuator "_speed")
(define-channel turn :average :actuator "_turn")
(define-module steer (drive turn (* 2.0 (- 0.3 compass))))
"""

# Closes on the wall to STANDOFF by the sonar; HOLD, off at first, stops the cart.
APPROACH = """\
(define-channel range :sensor :analog "_range")
(define-channel standoff :parameter 1.0)
(define-channel speed :priority 0.0 approach hold :actuator "_speed")
(define-module approach
  (drive speed (max 0.0 (min 0.4 (* 0.8 (- range standoff))))))
(define-module hold :disabled
  (drive speed 0.0))
"""

START = (1.0, 2.0, 0.0)


def simulation(program: str | None, seed: int = 0, **options: Any) -> Any:
    return sim.Simulation(
        sim.world_from_toml(CORRIDOR, "corridor.toml"),
        sim.robot_from_toml(CART, "cart.toml"),
        None if program is None else alfa.compile(program),
        seed=seed,
        start=options.pop("start", START),
        **options,
    )


# --------------------------------------------------------------------------- determinism


def test_same_seed_gives_bit_identical_poses() -> None:
    runs = [simulation(STEER, seed=11) for _ in range(2)]
    for run in runs:
        run.advance(until=20.0)
    a, b = (run.world.poses() for run in runs)
    assert a.shape == (201, 4)
    assert a.tobytes() == b.tobytes()
    assert runs[0].robot.sensors() == runs[1].robot.sensors()


def test_a_different_seed_with_noisy_sensors_gives_a_different_path() -> None:
    runs = [simulation(STEER, seed=seed) for seed in (1, 2)]
    for run in runs:
        run.advance(until=20.0)
    a, b = (run.world.poses() for run in runs)
    assert a.shape == b.shape
    assert not np.array_equal(a[:, 1:], b[:, 1:])
    # Both still head for 0.3 rad: the noise changes the details, not the behaviour.
    assert np.all(np.abs(np.array([a[-1, 3], b[-1, 3]]) - 0.3) < 0.2)


def test_chunked_advance_gives_the_same_path_as_one_advance() -> None:
    whole, pieces = simulation(STEER, seed=5), simulation(STEER, seed=5)
    whole.advance(until=10.0)
    for k in range(1, 11):
        pieces.advance(until=float(k))
    assert whole.world.poses().tobytes() == pieces.world.poses().tobytes()


def test_the_shipped_toto_is_deterministic() -> None:
    paths = [
        ROOT / "sim" / "worlds" / "office_floor.toml",
        ROOT / "robots" / "toto" / "robot.toml",
        ROOT / "robots" / "toto" / "alfa" / "wander.alfa",
    ]
    if not all(p.is_file() for p in paths):
        pytest.skip("the office floor or Toto is not there yet")
    world, robot = sim.load_world(paths[0]), sim.load_robot(paths[1])
    program = alfa.compile_file(paths[2])
    poses = []
    for _ in range(2):
        run = sim.Simulation(world, robot, program, seed=3, start=(0.8, 2.0, 0.0))
        run.advance(until=60.0)
        poses.append(run.world.poses().tobytes())
    assert poses[0] == poses[1]


# --------------------------------------------------------------------------- the robot's face

#: The documented face (atlantis/_core.pyi, docs/sim.md): what the robot may know.
ROBOT_FACE = {
    "time",
    "read",
    "enable",
    "disable",
    "is_enabled",
    "set_parameter",
    "sensor",
    "sensors",
    "frame",
    "scan",
    "martians",  # the orbiter's feed the robot file declares (5.4.3): delayed, noisy
    "photograph",  # the stereo head's camera: the martians in the picture
}

TRUTH_WORDS = ("pose", "position", "world", "truth", "contact", "event", "toy", "true", "sim")


def public(obj: Any) -> set[str]:
    return {name for name in dir(obj) if not name.startswith("_")}


def test_robot_face_is_exactly_the_documented_one() -> None:
    face = simulation(APPROACH).robot
    assert public(face) == ROBOT_FACE
    for name in public(face):
        assert not any(word in name.lower() for word in TRUTH_WORDS), name


def ground_truth_types() -> tuple[type, ...]:
    return (sim.World, sim.WorldFace, sim.Simulation, sim.RobotSpec)


def assert_no_truth(value: Any, where: str) -> None:
    assert not isinstance(value, ground_truth_types()), where
    if isinstance(value, dict):
        for k, v in value.items():
            assert_no_truth(k, where)
            assert_no_truth(v, f"{where}[{k!r}]")
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            assert_no_truth(v, f"{where}[{i}]")


def test_no_attribute_of_the_robot_face_leads_to_the_world() -> None:
    run = simulation(APPROACH)
    run.advance(until=1.0)
    face = run.robot
    results = {
        "time": face.time,
        "read": face.read("speed"),
        "enable": face.enable("hold"),
        "disable": face.disable("hold"),
        "is_enabled": face.is_enabled("approach"),
        "set_parameter": face.set_parameter("standoff", 1.0),
        "sensor": face.sensor("_range"),
        "sensors": face.sensors(),
        "frame": face.frame(),
        "scan": face.scan(),
        "martians": face.martians(),
        "photograph": face.photograph(),
    }
    assert set(results) == ROBOT_FACE
    for name, value in results.items():
        assert_no_truth(value, name)
        assert_no_truth(getattr(face, name), name)
    for referent in gc.get_referents(face):
        assert_no_truth(referent, "a referent of the face")
    # The face's readings are the robot's: what its sensors report, not where it is.
    assert set(face.sensors()) == {"_compass", "_range"}
    assert isinstance(face.time, float) and face.time == run.time


def test_robot_face_cannot_be_pickled_into_the_truth() -> None:
    import pickle

    with pytest.raises(TypeError):
        pickle.dumps(simulation(APPROACH).robot)


def test_robot_face_without_a_program() -> None:
    face = simulation(None).robot
    with pytest.raises(RuntimeError, match="no ALFA program"):
        face.read("speed")
    assert face.sensor("_range") == pytest.approx(6.0)  # max range until the first ping
    with pytest.raises(KeyError, match="_nope"):
        face.sensor("_nope")


# --------------------------------------------------------------------------- the clock


def test_advance_is_monotone_and_time_follows() -> None:
    run = simulation(STEER, seed=1)
    dt = 1.0 / 60.0
    assert run.time == 0.0 and run.robot.time == 0.0
    seen = [0.0]
    for until in (0.5, 2.0, 2.0, 1.0, 3.33, 0.0, 7.25):
        count = len(run.world.poses())
        run.advance(until=until)
        if until >= seen[-1]:
            assert abs(run.time - until) <= dt / 2 + 1e-9
        else:  # the past: nothing happens
            assert run.time == seen[-1]
            assert len(run.world.poses()) == count
        assert run.time >= seen[-1]
        assert run.robot.time == run.time
        seen.append(run.time)
    times = run.world.poses()[:, 0]
    assert np.all(np.diff(times) > 0)
    assert times[-1] <= run.time + 1e-9
    assert len(times) == 73  # one pose every 0.1 s from 0 to 7.2


@pytest.mark.parametrize("until", [math.nan, math.inf, -math.inf])
def test_advance_refuses_a_time_that_is_not_finite(until: float) -> None:
    with pytest.raises(ValueError, match="finite"):
        simulation(STEER).advance(until=until)


# --------------------------------------------------------------------------- errors


WORLD_HEAD = '[world]\nname = "w"\nbounds = [0.0, 0.0, 4.0, 4.0]\n'
ROBOT_HEAD = (
    '[robot]\nname = "r"\nshape = { circle = 0.1 }\n\n'
    '[drive]\nkind = "synchro"\nspeed = "_s"\nturn_rate = "_t"\n'
)


def world_error(text: str, filename: str = "w.toml") -> Any:
    with pytest.raises(sim.WorldError) as caught:
        sim.world_from_toml(text, filename)
    return caught.value


def robot_error(text: str, filename: str = "r.toml") -> Any:
    with pytest.raises(sim.RobotError) as caught:
        sim.robot_from_toml(text, filename)
    return caught.value


def test_world_error_for_a_polygon_with_two_points() -> None:
    error = world_error(WORLD_HEAD + "\n[[polygon]]\npoints = [[0.0, 0.0], [1.0, 1.0]]\n")
    assert error.filename == "w.toml"
    assert error.line in (5, 6)  # the polygon's table or its points
    assert error.column >= 1
    assert "3 points" in error.message
    assert str(error).startswith(f"w.toml:{error.line}:{error.column}: ")
    assert isinstance(error, sim.SimulationError) and isinstance(error, AtlantisError)


def test_world_error_for_an_unknown_field() -> None:
    error = world_error(WORLD_HEAD + "\n[[circle]]\ncenter = [1.0, 1.0]\nradius = 0.2\nhue = 1\n")
    assert (error.filename, error.line) == ("w.toml", 8)
    assert "hue" in error.message


def test_world_error_for_bad_toml() -> None:
    error = world_error('[world]\nname = "w"\nbounds = [0.0, 0.0, 4.0\n')
    assert error.filename == "w.toml" and error.line in (3, 4) and error.column >= 1


def test_world_error_from_a_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text(WORLD_HEAD + "gravity = 9.8\n", encoding="utf-8")
    with pytest.raises(sim.WorldError) as caught:
        sim.load_world(path)
    assert (caught.value.filename, caught.value.line) == (str(path), 4)


def test_robot_error_for_an_unknown_field() -> None:
    error = robot_error(ROBOT_HEAD + "wheels = 3\n")
    assert (error.filename, error.line) == ("r.toml", 9)
    assert error.column >= 1 and "wheels" in error.message


def test_robot_error_for_an_unknown_sensor_kind() -> None:
    error = robot_error(ROBOT_HEAD + '\n[[sensor]]\nkind = "laser"\ninterface = "_a"\n')
    assert (error.filename, error.line) == ("r.toml", 11)
    assert "laser" in error.message


def test_robot_error_for_an_unknown_sensor_field_names_its_line() -> None:
    error = robot_error(ROBOT_HEAD + '\n[[sensor]]\nkind = "sonar"\ninterface = "_a"\nrange = 3\n')
    assert (error.filename, error.line) == ("r.toml", 13)


def test_robot_error_from_a_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text(ROBOT_HEAD.replace('name = "r"\n', ""), encoding="utf-8")
    with pytest.raises(sim.RobotError) as caught:
        sim.load_robot(path)
    assert caught.value.filename == str(path) and caught.value.line >= 1
    assert "name" in caught.value.message


def test_a_program_reading_an_interface_the_robot_lacks() -> None:
    program = '(define-channel bump :sensor :bit "_bumper")\n' + STEER
    with pytest.raises(sim.SimulationError, match='"_bumper"') as caught:
        simulation(program)
    assert not isinstance(caught.value, sim.WorldError | sim.RobotError)
    assert "bump" in str(caught.value)


def test_a_program_reading_an_interface_of_the_wrong_type() -> None:
    program = '(define-channel range :sensor :bit "_range")\n' + STEER
    with pytest.raises(sim.SimulationError, match='"_range"'):
        simulation(program)


# --------------------------------------------------------------------------- closed loop


def x_of(run: Any) -> float:
    return float(run.world.pose()[0])


def test_parameters_steer_the_closed_loop() -> None:
    run = simulation(APPROACH)
    run.advance(until=30.0)
    front = x_of(run) + 0.2
    assert 8.0 - 0.05 - front == pytest.approx(1.0, abs=0.05)  # it stopped 1 m short
    assert run.robot.sensor("_range") == pytest.approx(1.0, abs=0.05)
    assert run.robot.read("speed") == pytest.approx(0.0, abs=0.02)
    run.robot.set_parameter("standoff", 0.4)
    assert run.robot.read("standoff") == 0.4
    run.advance(until=50.0)
    front = x_of(run) + 0.2
    assert 8.0 - 0.05 - front == pytest.approx(0.4, abs=0.05)  # and closed in to 0.4 m
    assert len(run.world.contacts()) == 0


# Drives at PUSH (a parameter) whatever it meets.
PUSH = """\
(define-channel push :parameter 0.3)
(define-channel speed :average :actuator "_speed")
(define-module go (drive speed push))
"""


def test_a_touch_is_logged_when_it_begins_and_when_it_breaks() -> None:
    run = simulation(PUSH)
    run.advance(until=30.0)  # pressed against the wall at x = 8
    assert len(run.world.contacts()) >= 1
    run.robot.set_parameter("push", -0.3)
    run.advance(until=35.0)
    touches = [e for e in run.world.events() if e["kind"] in ("contact", "contact_end")]
    kinds = [e["kind"] for e in touches]
    # Each touch begins, then breaks: the log alternates, one end for each contact.
    assert kinds == ["contact", "contact_end"] * (len(kinds) // 2) and kinds
    assert len(run.world.contacts()) == len(kinds) // 2
    for began, broke in zip(touches[::2], touches[1::2], strict=True):
        assert began["time"] < broke["time"]
    # It broke at the cart's front, by the wall, as the cart backed away from it.
    assert 7.8 < touches[-1]["position"][0] <= 8.0
    assert 30.0 < touches[-1]["time"] < 31.0


def test_enable_and_disable_switch_modules_in_the_loop() -> None:
    run = simulation(APPROACH)
    face = run.robot
    assert face.is_enabled("approach") and not face.is_enabled("hold")
    run.advance(until=3.0)
    moving = x_of(run)
    assert moving > START[0] + 0.3

    face.enable("hold")  # HOLD comes after APPROACH in SPEED's priority list: it wins
    assert face.is_enabled("hold")
    run.advance(until=5.0)  # time to brake
    held = x_of(run)
    run.advance(until=10.0)
    assert x_of(run) == pytest.approx(held, abs=1e-3)
    assert face.read("speed") == 0.0

    face.disable("hold")
    run.advance(until=13.0)
    assert x_of(run) > held + 0.3

    face.disable("approach")  # nobody drives SPEED: it outputs its default, 0
    run.advance(until=15.0)
    stopped = x_of(run)
    run.advance(until=20.0)
    assert x_of(run) == pytest.approx(stopped, abs=1e-3)
    assert not face.is_enabled("approach")


def test_the_robot_face_refuses_unknown_names() -> None:
    face = simulation(APPROACH).robot
    with pytest.raises(KeyError):
        face.enable("no-such-module")
    with pytest.raises(KeyError):
        face.set_parameter("no-such-parameter", 1.0)
    with pytest.raises(KeyError):
        face.read("no-such-channel")


# --------------------------------------------------------------------------- real time


def test_realtime_paces_the_clock() -> None:
    fast = simulation(STEER)
    begin = time.perf_counter()
    fast.advance(until=0.5)
    assert time.perf_counter() - begin < 0.2

    paced = simulation(STEER, realtime=True)
    begin = time.perf_counter()
    paced.advance(until=0.5)
    wall = time.perf_counter() - begin
    assert wall >= 0.4
    assert paced.time == pytest.approx(0.5, abs=1.0 / 120.0)
    assert fast.world.poses().tobytes() == paced.world.poses().tobytes()
