"""Simulator models beyond the ALFA channels: stereo frames, scans, fuel, the gripper, quarries,
storage and martians, each against its definition in docs/sim.md."""

import math

import numpy as np
import pytest

from atlantis import alfa, sim

WALLED = """
[world]
name = "box"
bounds = [0.0, 0.0, 40.0, 40.0]
"""


def robot(sensors: str = "", extra: str = "", drive: str = "") -> sim.RobotSpec:
    return sim.robot_from_toml(
        '[robot]\nname = "r"\nshape = { circle = 0.3 }\ncontrol_rate = 10.0\n'
        '[drive]\nkind = "synchro"\nspeed = "_speed"\nturn_rate = "_turn"\nmax_speed = 1.0\n'
        f"{drive}\n{sensors}\n{extra}"
    )


def program(text: str = "") -> alfa.Program:
    return alfa.compile('(define-channel speed :maximum 0.0 :actuator "_speed")\n' + text)


STEREO = '[[sensor]]\nkind = "stereo"\npan = "_pan"\nphantoms = 0.0\nmyopia = 0.0\nnoise = 0.0\n'


def test_stereo_points_lie_on_what_the_cameras_face_and_no_nearer_than_two_metres() -> None:
    world = sim.world_from_toml(WALLED + "[[wall]]\nfrom = [30.0, 5.0]\nto = [30.0, 35.0]\n")
    run = sim.Simulation(world, robot(STEREO), program(), start=(20.0, 20.0, 0.0))
    run.advance(0.2)
    frame = run.robot.frame()
    assert frame is not None
    points, cost = frame
    assert cost == 20.0
    assert points.shape[1] == 3 and len(points) > 50
    # The wall's face is at x = 29.95, 9.95 m ahead: every point lies on it, in the 30-degree view.
    np.testing.assert_allclose(points[:, 0], 9.95, atol=0.05)
    assert np.all(np.abs(np.degrees(np.arctan2(points[:, 1], points[:, 0]))) <= 15.0 + 1e-9)
    assert np.all((points[:, 2] >= 0.0) & (points[:, 2] <= 1.0))
    # A wall nearer than 2 m is not seen at all.
    near = sim.world_from_toml(WALLED + "[[wall]]\nfrom = [21.5, 5.0]\nto = [21.5, 35.0]\n")
    run = sim.Simulation(near, robot(STEREO), program(), start=(20.0, 20.0, 0.0))
    run.advance(0.2)
    frame = run.robot.frame()
    assert frame is not None and len(frame[0]) == 0


def test_the_pan_actuator_turns_the_view() -> None:
    world = sim.world_from_toml(WALLED + "[[wall]]\nfrom = [5.0, 30.0]\nto = [35.0, 30.0]\n")
    panned = program('(define-channel pan :maximum 1.5707963 :actuator "_pan")')
    for prog, sees in [(program(), False), (panned, True)]:
        run = sim.Simulation(world, robot(STEREO), prog, start=(20.0, 20.0, 0.0))
        run.advance(0.2)
        frame = run.robot.frame()
        assert frame is not None
        assert (len(frame[0]) > 0) == sees


def test_myopia_drops_far_points_more_often_and_phantoms_appear() -> None:
    noisy = STEREO.replace("phantoms = 0.0", "phantoms = 5.0").replace(
        "myopia = 0.0", "myopia = 0.05"
    )
    counts = {}
    for distance in (4.0, 15.0):
        world = sim.world_from_toml(
            WALLED + f"[[wall]]\nfrom = [{20 + distance}, 1.0]\nto = [{20 + distance}, 39.0]\n"
        )
        run = sim.Simulation(world, robot(noisy), program(), start=(20.0, 20.0, 0.0), seed=4)
        run.advance(0.2)
        on_wall = 0
        phantoms = 0
        for _ in range(20):
            frame = run.robot.frame()
            assert frame is not None
            x = frame[0][:, 0]
            on_wall += int(np.sum(np.abs(x - (distance - 0.05)) < 0.5))
            phantoms += int(np.sum(np.abs(x - (distance - 0.05)) >= 0.5))
        counts[distance] = on_wall
        assert phantoms > 0
    assert counts[15.0] < counts[4.0] * 0.6


def test_a_scan_measures_the_walls_around_the_robot() -> None:
    scanner = '[[sensor]]\nkind = "scanner"\nfov_deg = 180.0\nbeams = 181\nnoise = 0.0\n'
    run = sim.Simulation(
        sim.world_from_toml(WALLED), robot(scanner), program(), start=(10.0, 30.0, 0.0)
    )
    run.advance(0.1)
    scan = run.robot.scan()
    assert scan is not None
    ranges, angles = scan
    assert len(ranges) == 181 and angles[0] == pytest.approx(-math.pi / 2)
    straight = ranges[90]
    left = ranges[180]
    assert straight == pytest.approx(30.0, abs=0.05)  # the east wall, 30 m ahead
    assert left == pytest.approx(10.0, abs=0.05)  # the north wall, 10 m to the left
    assert sim.Simulation(sim.world_from_toml(WALLED), robot(), program()).robot.scan() is None


FUEL = (
    '[[sensor]]\nkind = "fuel"\ninterface = "_fuel"\nburn_per_hour = 0.5\nrefuel_per_minute = 0.5\n'
)


def test_fuel_burns_with_time_not_distance_and_refills_at_home() -> None:
    world = sim.world_from_toml(WALLED + "[home_base]\ncenter = [5.0, 5.0]\nradius = 1.0\n")
    idle = sim.Simulation(world, robot(FUEL), program(), start=(20.0, 20.0, 0.0))
    go = alfa.compile('(define-channel speed :maximum 0.05 :actuator "_speed")')
    moving = sim.Simulation(world, robot(FUEL), go, start=(10.0, 20.0, 0.0))
    for run in (idle, moving):
        run.advance(360.0)
    assert idle.robot.sensor("_fuel") == pytest.approx(1.0 - 0.05, abs=1e-3)
    assert moving.robot.sensor("_fuel") == pytest.approx(idle.robot.sensor("_fuel"), abs=1e-9)
    home = sim.Simulation(world, robot(FUEL), program(), start=(5.0, 5.0, 0.0))
    home.advance(60.0)
    assert home.robot.sensor("_fuel") == 1.0


def test_an_empty_tank_stops_the_robot_and_is_an_event() -> None:
    empty = FUEL.replace("burn_per_hour = 0.5", "burn_per_hour = 360.0")
    go = alfa.compile('(define-channel speed :maximum 0.5 :actuator "_speed")')
    run = sim.Simulation(sim.world_from_toml(WALLED), robot(empty), go, start=(5.0, 20.0, 0.0))
    run.advance(30.0)
    x = run.world.pose()[0]
    run.advance(60.0)
    assert run.world.pose()[0] == pytest.approx(x, abs=0.05)
    assert [e["kind"] for e in run.world.events()].count("fuel_out") == 1


GRIPPER = """
[[sensor]]
kind = "break_beam"
interface = "_beam"
[[sensor]]
kind = "grasp"
interface = "_grasp"
[gripper]
close = "_close"
raise = "_raise"
"""

# Drive forward until a toy breaks the beam, then close the jaws, turn back and open them.
FETCH = """
(define-channel beam :sensor :bit "_beam")
(define-channel grasp :sensor :bit "_grasp")
(define-channel speed :priority 0.3 fetch :actuator "_speed")
(define-channel turn :priority 0.0 fetch :actuator "_turn")
(define-channel close :priority :false fetch :actuator "_close")
(define-module fetch
  (slet ((held :false) (home :assertion))
    (if (or beam held) (block (drive close :true) (set held :true)))
    (if held (drive speed 0.0))
    (if (and held (> current-real-time 20.0)) (drive close :false))))
"""


def test_the_gripper_picks_up_a_toy_carries_it_and_delivers_it_by_the_beacon() -> None:
    world = sim.world_from_toml(
        WALLED + "[beacon]\nposition = [12.0, 20.0]\n[[toy]]\nposition = [11.0, 20.0]\n"
    )
    run = sim.Simulation(world, robot(GRIPPER), alfa.compile(FETCH), start=(5.0, 20.0, 0.0))
    run.advance(19.5)
    kinds = [e["kind"] for e in run.world.events()]
    assert "toy_grasped" in kinds
    assert run.robot.sensor("_grasp") == 1.0  # sampled the cycle after the jaws closed
    toy = run.world.toys()[0]
    x, y, _ = run.world.pose()
    assert math.hypot(toy[0] - x, toy[1] - y) < 0.45, "the toy rides in the jaws"
    run.advance(25.0)
    kinds = [e["kind"] for e in run.world.events()]
    assert kinds.count("toy_released") == 1 and "toy_delivered" in kinds
    assert run.robot.sensor("_grasp") == 0.0


STORAGE = """
[[sensor]]
kind = "storage"
interface = "_rocks"
capacity = 3
collect = "_collect"
unload = "_unload"
"""


def test_storage_takes_rocks_at_a_quarry_up_to_capacity_and_unloads_at_home() -> None:
    world = sim.world_from_toml(
        WALLED
        + '[[quarry]]\nname = "q"\ncenter = [10.0, 10.0]\ncolours = ["blue"]\n'
        + "mean_interval = 1e9\ncapacity = 10\ninitial = 5\n"
        + "[home_base]\ncenter = [30.0, 30.0]\nradius = 2.0\n"
    )
    collect = alfa.compile(
        '(define-channel collect :maximum :true :actuator "_collect")\n'
        '(define-channel rocks :sensor :digital "_rocks")'
    )
    run = sim.Simulation(world, robot(STORAGE), collect, start=(10.0, 10.0, 0.0))
    run.advance(10.0)
    assert run.robot.sensor("_rocks") == 3
    assert run.world.quarry_rocks() == [2]
    # A home base beside the quarry: collect for five seconds, then unload.
    beside = sim.world_from_toml(
        WALLED
        + '[[quarry]]\nname = "q"\ncenter = [10.0, 10.0]\ncolours = ["blue"]\n'
        + "mean_interval = 1e9\ncapacity = 10\ninitial = 5\n"
        + "[home_base]\ncenter = [10.5, 10.0]\nradius = 2.0\n"
    )
    both = alfa.compile(
        '(define-channel collect :computed (< current-real-time 2.5) :actuator "_collect")\n'
        '(define-channel unload :computed (> current-real-time 6.0) :actuator "_unload")'
    )
    run = sim.Simulation(beside, robot(STORAGE), both, start=(10.0, 10.0, 0.0))
    run.advance(5.0)
    held = run.robot.sensor("_rocks")
    assert held == 2
    run.advance(8.0)
    assert run.robot.sensor("_rocks") == 0
    delivered = [e for e in run.world.events() if e["kind"] == "rocks_delivered"]
    assert [e["detail"] for e in delivered] == ["2"]


def test_quarries_produce_rocks_of_their_colours_and_martians_stay_in_bounds() -> None:
    world = sim.world_from_toml(
        WALLED
        + '[[quarry]]\nname = "q"\ncenter = [10.0, 10.0]\ncolours = ["blue", "red"]\n'
        + "mean_interval = 30.0\ncapacity = 100\n"
        + "[[martian]]\nposition = [20.0, 20.0]\nvelocity = [0.5, 0.3]\nturn_interval = 60.0\n"
    )
    run = sim.Simulation(world, robot(), program(), seed=2)
    positions = []
    for k in range(1, 121):
        run.advance(k * 10.0)
        positions.append(run.world.martians()[0].copy())
    produced = [e for e in run.world.events() if e["kind"] == "rock_produced"]
    assert 20 <= len(produced) <= 70  # about 1200 / 30 = 40
    assert {e["detail"] for e in produced} == {"blue", "red"}
    p = np.array(positions)
    assert p.min() >= 0.0 and p.max() <= 40.0
    assert np.ptp(p[:, 0]) > 20.0, "the martian roams"


def test_tilting_the_head_up_loses_the_obstacles_below_the_view() -> None:
    world = sim.world_from_toml(WALLED + "[[wall]]\nfrom = [23.0, 5.0]\nto = [23.0, 35.0]\n")
    up = program('(define-channel tilt :maximum 0.5 :actuator "_tilt")')
    seen = {}
    for name, prog in [("level", program()), ("up", up)]:
        head = STEREO.replace('pan = "_pan"', 'pan = "_pan"\ntilt = "_tilt"')
        run = sim.Simulation(world, robot(head), prog, start=(20.0, 20.0, 0.0))
        run.advance(0.2)
        frame = run.robot.frame()
        assert frame is not None
        seen[name] = len(frame[0])
    # Cameras 1.5 m up see the 1 m wall 2.95 m away when level, not when tilted 0.5 rad up.
    assert seen["level"] > 0 and seen["up"] == 0
