"""Closed-loop runs: the robots' ALFA programs driving them in the simulator (docs/sim.md).

- the Lineland robot of example 2-4 (2.1.1) drives down a corridor at a wall, stops short of it,
  and never moves backwards;
- Tooth running avoid.alfa (5.1.3) on its test course for a simulated hour never stays against
  a wall or an obstacle for more than a few seconds, and keeps moving;
- Toto follows a wall (5.2.3) and stops at a door, reporting it (5.2.3.3);
- Toto's safety modules (5.2.2) alone stop it short of a wall whatever the angle it comes in at,
  and with wander.alfa it roams a walled room for ten simulated minutes without a collision; on
  the office floor too (expected to fail until the simulator's sonars see round obstacles and
  convex corners: see the test).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from atlantis import alfa

sim = pytest.importorskip("atlantis.sim")
if not hasattr(sim, "Simulation"):
    pytest.skip("the simulator core is not built", allow_module_level=True)

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
WORLDS = ROOT / "sim" / "worlds"


def simulation(
    world: str, robot: str, program: str, start: tuple[float, float, float], seed: int = 1
) -> Any:
    return sim.Simulation(
        sim.load_world(WORLDS / f"{world}.toml"),
        sim.load_robot(ROBOTS / robot / "robot.toml"),
        alfa.compile_file(ROBOTS / robot / "alfa" / program),
        seed=seed,
        start=start,
    )


def path_length(poses: npt.NDArray[np.float64]) -> float:
    return float(np.sum(np.hypot(np.diff(poses[:, 1]), np.diff(poses[:, 2]))))


# --------------------------------------------------------------------------------------------
# every program binds to its robot
# --------------------------------------------------------------------------------------------

PROGRAMS = sorted(ROBOTS.glob("*/alfa/*.alfa"))
EMPTY = """
[world]
name = "empty"
bounds = [0.0, 0.0, 10.0, 10.0]
"""


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: f"{p.parent.parent.name}/{p.stem}")
def test_every_program_runs_on_its_robot(path: Path) -> None:
    robot = sim.load_robot(path.parent.parent / "robot.toml")
    program = alfa.compile_file(path)
    run = sim.Simulation(sim.world_from_toml(EMPTY, "empty"), robot, program, start=(5.0, 5.0, 0.0))
    run.advance(until=2.0)
    assert math.isclose(run.time, 2.0)
    interfaces = {c["interface"] for c in program.report()["channels"]} - {None}
    actuators = {c["actuator"] for c in program.report()["channels"]} - {None}
    assert interfaces <= set(robot.sensor_interfaces)
    assert actuators <= set(robot.actuator_interfaces)


# --------------------------------------------------------------------------------------------
# Lineland
# --------------------------------------------------------------------------------------------

LINELAND_STANDOFF = 0.25  # child.alfa: the range it stops at
LINELAND_RADIUS = 0.15  # the range sensor is on the front of the 0.15 m body
WALL_X = 20.0


def test_lineland_robot_stops_short_of_the_wall_and_never_backs_up() -> None:
    run = simulation("lineland", "lineland", "child.alfa", (1.0, 1.0, 0.0))
    speeds = []
    ranges = []
    for k in range(1, 601):
        run.advance(until=0.1 * k)
        speeds.append(run.robot.read("speed"))
        ranges.append(run.robot.sensor("_range"))
    assert math.isclose(run.time, 60.0)
    speed = np.asarray(speeds)
    assert np.all(speed >= 0.0)
    assert speed.max() > 0.9  # it drove down the corridor briskly...
    assert speed[-1] < 0.01  # ... and has all but stopped
    poses = run.world.poses()
    x = poses[:, 1]
    assert np.all(np.diff(x) >= -1e-3), "the robot moved backwards"
    assert np.all(np.abs(poses[:, 2] - 1.0) < 0.01) and np.all(np.abs(poses[:, 3]) < 0.01)
    front = x[-1] + LINELAND_RADIUS
    assert front < WALL_X, "the robot reached the wall"
    assert math.isclose(WALL_X - front, LINELAND_STANDOFF, abs_tol=0.03)
    assert math.isclose(ranges[-1], LINELAND_STANDOFF, abs_tol=0.03)
    assert len(run.world.contacts()) == 0


# --------------------------------------------------------------------------------------------
# Tooth
# --------------------------------------------------------------------------------------------

TOOTH_BUMPS = (
    "_bump_front",
    "_bump_front_left",
    "_bump_front_right",
    "_bump_rear_left",
    "_bump_rear_right",
)
TOOTH_HOUR = 3600.0
TOOTH_SAMPLE = 0.25  # s between two looks at the bump sensors
MAX_CONTACT = 5.0  # s: "never stays in contact for more than a few seconds at a time"


# A small walled course of our own, for when sim/worlds/tooth_course.toml is not there.
TOOTH_BOX = """
[world]
name = "tooth-box"
bounds = [0.0, 0.0, 4.0, 3.0]
[[polygon]]
points = [[1.6, 0.0], [2.2, 0.0], [2.2, 0.35], [1.6, 0.35]]
[[polygon]]
points = [[0.0, 2.2], [1.2, 2.2], [1.2, 3.0], [0.0, 3.0]]
[[circle]]
center = [2.55, 2.7]
radius = 0.15
"""


def tooth_world() -> Any:
    course = WORLDS / "tooth_course.toml"
    if course.exists():
        return sim.load_world(course)
    return sim.world_from_toml(TOOTH_BOX, "tooth-box")


def test_tooth_avoids_obstacles_for_an_hour() -> None:
    run = sim.Simulation(
        tooth_world(),
        sim.load_robot(ROBOTS / "tooth" / "robot.toml"),
        alfa.compile_file(ROBOTS / "tooth" / "alfa" / "avoid.alfa"),
        seed=1,
        start=(0.5, 1.5, -math.pi / 2),
    )
    touching = []
    for k in range(1, round(TOOTH_HOUR / TOOTH_SAMPLE) + 1):
        run.advance(until=TOOTH_SAMPLE * k)
        touching.append(any(run.robot.sensor(name) for name in TOOTH_BUMPS))
    assert math.isclose(run.time, TOOTH_HOUR)
    contact = np.asarray(touching)
    longest = 0
    current = 0
    for flag in contact:
        current = current + 1 if flag else 0
        longest = max(longest, current)
    assert longest * TOOTH_SAMPLE <= MAX_CONTACT
    # It bumps into things now and then (it has to: that is how it finds some of them) but
    # spends little of the hour touching anything.
    assert contact.mean() < 0.1
    # It keeps moving: in every minute it covers some ground, and it gets round the course.
    poses = run.world.poses()
    for start in np.arange(0.0, TOOTH_HOUR, 60.0):
        minute = poses[(poses[:, 0] >= start) & (poses[:, 0] <= start + 60.0)]
        assert path_length(minute) > 1.0, f"stuck in the minute from {start} s"
    cells = {(int(x // 0.5), int(y // 0.5)) for x, y in poses[:, 1:3]}
    assert len(cells) >= 24  # of the 4 m x 3 m course's 48


# --------------------------------------------------------------------------------------------
# Toto
# --------------------------------------------------------------------------------------------

TOTO_MINUTES = 10
ROOM = """
[world]
name = "room"
bounds = [0.0, 0.0, 8.0, 5.0]
"""


def toto_in_a_room(program: str, start: tuple[float, float, float]) -> Any:
    return sim.Simulation(
        sim.world_from_toml(ROOM, "room"),
        sim.load_robot(ROBOTS / "toto" / "robot.toml"),
        alfa.compile_file(ROBOTS / "toto" / "alfa" / program),
        seed=1,
        start=start,
    )


@pytest.mark.parametrize("heading_deg", [0.0, 30.0, 60.0, 80.0])
def test_toto_safety_stops_short_of_a_wall_at_any_angle(heading_deg: float) -> None:
    # Driving straight at 0.3 m/s; the misaligned wheel curls the path, so the robot meets the
    # wall at some angle, often an oblique one that the front sonars cannot see (5.2.2).
    run = toto_in_a_room("safety.alfa", (3.0, 2.5, math.radians(heading_deg)))
    run.robot.set_parameter("cruise-speed", 0.3)
    run.advance(until=120.0)
    assert len(run.world.contacts()) == 0
    x, y, _ = run.world.pose()
    assert min(x, y, 8.0 - x, 5.0 - y) - 0.15 > 0.1  # the rim is more than 10 cm from any wall
    assert run.robot.read("speed") == 0.0 and run.robot.read("blocked")
    assert path_length(run.world.poses()) > 1.0


def test_toto_wanders_a_walled_room_without_a_collision() -> None:
    run = toto_in_a_room("wander.alfa", (1.0, 2.5, 0.3))
    run.advance(until=60.0 * TOTO_MINUTES)
    assert len(run.world.contacts()) == 0
    assert path_length(run.world.poses()) > 30.0


HALL_WITH_DOOR = """
[world]
name = "hall"
bounds = [0.0, 0.0, 20.0, 8.0]
[[wall]]                 # the wall to follow, on Toto's left, with a door from x = 6 to 6.9
from = [0.0, 4.0]
to = [6.0, 4.0]
[[wall]]
from = [6.9, 4.0]
to = [20.0, 4.0]
"""
WALL_FACE = 3.95  # the wall is 0.1 m thick


def toto_along_a_wall(start_x: float, distance: float) -> Any:
    run = sim.Simulation(
        sim.world_from_toml(HALL_WITH_DOOR, "hall"),
        sim.load_robot(ROBOTS / "toto" / "robot.toml"),
        alfa.compile_file(ROBOTS / "toto" / "alfa" / "wall_follow.alfa"),
        seed=1,
        start=(start_x, WALL_FACE - distance, 0.0),
    )
    run.robot.enable("wall-follow")
    return run


def test_toto_follows_a_wall_despite_its_misaligned_wheel() -> None:
    run = toto_along_a_wall(7.5, 0.8)
    distances = []
    for k in range(1, 121):
        run.advance(until=float(k))
        distances.append(WALL_FACE - run.world.pose()[1])
        assert run.robot.read("wall-follow-failure") == 0
    # The misaligned wheel turns it 10 degrees a metre; dead reckoning alone would have put it
    # into the wall within two minutes. Following the wall, it keeps a safe distance.
    assert 0.5 < min(distances) and max(distances) < 1.0
    assert run.world.pose()[0] > 7.5 + 10.0
    assert len(run.world.contacts()) == 0


def test_toto_stops_at_a_door_and_says_so() -> None:
    run = toto_along_a_wall(1.0, 0.8)
    run.advance(until=120.0)
    assert run.robot.read("wall-follow-failure") == 1  # a door
    assert run.robot.read("speed") == 0.0
    x = run.world.pose()[0]
    assert 5.8 < x < 6.9  # by the door
    assert len(run.world.contacts()) == 0


def test_toto_wanders_the_office_without_a_collision() -> None:
    run = simulation("office_floor", "toto", "wander.alfa", (0.8, 2.0, 0.0))
    run.advance(until=60.0 * TOTO_MINUTES)
    assert len(run.world.contacts()) == 0
    assert path_length(run.world.poses()) > 10.0


# --------------------------------------------------------------------------------------------
# Robbie
# --------------------------------------------------------------------------------------------

PLAIN = """
[world]
name = "plain"
bounds = [0.0, 0.0, 40.0, 40.0]
"""
ROBBIE_SPEED = 2.0 / 60.0  # m/s: 2 m per minute
ROBBIE_RADIUS = 3.0  # m: the minimum turning radius


def robbie_on(world: str, start: tuple[float, float, float]) -> Any:
    return sim.Simulation(
        sim.world_from_toml(world, "robbie-world"),
        sim.load_robot(ROBOTS / "robbie" / "robot.toml"),
        alfa.compile_file(ROBOTS / "robbie" / "alfa" / "drive.alfa"),
        seed=1,
        start=start,
    )


def test_robbie_turns_to_the_commanded_heading_no_tighter_than_its_turning_radius() -> None:
    run = robbie_on(PLAIN, (10.0, 10.0, 0.0))
    run.robot.set_parameter("goal-heading", math.pi / 2)
    run.advance(until=600.0)
    poses = run.world.poses()
    heading = np.unwrap(poses[:, 3])
    dt = np.diff(poses[:, 0])
    assert abs(heading[-1] - math.pi / 2) < math.radians(2.0)
    assert np.all(np.abs(np.diff(heading)) / dt <= ROBBIE_SPEED / ROBBIE_RADIUS * 1.01)
    assert np.all(np.hypot(np.diff(poses[:, 1]), np.diff(poses[:, 2])) / dt <= ROBBIE_SPEED * 1.01)
    assert run.robot.read("halted") == 0


@pytest.mark.parametrize("legs_before", [0, 1])
def test_robbie_s_skid_turn_starts_with_the_leg_its_start_time_gives(legs_before: int) -> None:
    # The navigator starts a shuffle forwards by dating skid-start one leg back: the module's
    # legs alternate from skid-start, backwards first, and both kinds turn the body the same way.
    run = robbie_on(PLAIN, (10.0, 10.0, 0.0))
    run.advance(until=1.0)
    leg_time = 1.0 / ROBBIE_SPEED + 2.0 * ROBBIE_SPEED / 0.02
    run.robot.set_parameter("skid-start", 1.0 - legs_before * leg_time)
    run.robot.set_parameter("skid-direction", 1.0)
    run.robot.set_parameter("skid-leg-time", leg_time)
    run.robot.enable("skid-turn")
    run.advance(until=21.0)
    x, _, heading = run.world.pose()
    assert (x > 10.3) if legs_before else (x < 9.7)
    assert 0.1 < heading < 0.4


def test_robbie_stops_on_a_large_rock() -> None:
    rock = PLAIN + "[[rock]]\ncenter = [8.0, 10.6]\nradius = 0.3\nheight = 0.3\n"
    run = robbie_on(rock, (2.0, 10.0, 0.0))
    run.advance(until=400.0)
    assert run.robot.read("halted") == 2  # tilted
    assert run.robot.read("speed") == 0.0
    x, _, _ = run.world.pose()
    assert 6.5 < x < 8.5  # stopped on the rock, not past it
