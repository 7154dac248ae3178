"""Vision processing (atlantis.deliberative.vision) on its own and end to end: Robbie drives
through the gap between two boulders, its stereo frames become perceived boulders, the corridor
recorder records the passage and the corridor planner sends it home back through it.

Only the test reads ground truth (the world file, ``run.world``), to judge: the mapper and the
recorder get the robot's frames and its own dead reckoning, nothing else.
"""

from __future__ import annotations

import doctest
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import atlantis.deliberative.vision as vision
from atlantis import alfa, facts, sim
from atlantis.deliberative import DeliberativeLayer, ProcessSpec, ProcessStats
from atlantis.deliberative.corridor_planner import plan_corridors
from atlantis.deliberative.corridors import Boulder, CorridorInstance, CorridorRecorder
from atlantis.deliberative.planner_processes import corridor_instance_from_facts
from atlantis.deliberative.vision import (
    BoulderMapper,
    FrameQueue,
    RobotFrameSource,
    boulder_facts,
    fit_circle,
    vision_process,
)

ROOT = Path(__file__).resolve().parents[1]
WORLD = ROOT / "tests" / "vision" / "two_boulders.toml"

# drive.alfa's AIM-CAMERA turns the head to its CAMERA-PAN parameter (rad): the test sets it,
# as the camera aiming would.
PANS_DEG = (15.0, -15.0, 35.0, -35.0)  # scan left and right, near and wide, frame by frame
STEP = 0.5  # s: Robbie's control period
FRAME_PERIOD = 20.0  # s: Robbie's frame_cost
DURATION = 480.0  # s: 16 m at 2 m a minute, from 10 m before the gap to 6 m beyond it
ROBBIE_MAX_GAP = 6.0  # m: a passage up to four of Robbie's widths counts as a corridor


def test_the_module_examples_run() -> None:
    result = doctest.testmod(vision)
    assert result.attempted > 0 and result.failed == 0


# ---- end to end on the simulator -----------------------------------------------------------


@dataclass
class DriveThrough:
    mapper: BoulderMapper
    recorder: CorridorRecorder
    frames: list[tuple[np.ndarray, tuple[float, float, float]]]
    boulders_each_frame: list[list[Boulder]]
    estimate: tuple[float, float, float]
    truth: np.ndarray  # (n, 4): t, x, y, heading
    wall_seconds: float


def true_boulders() -> list[tuple[float, float, float]]:
    table = tomllib.loads(WORLD.read_text())
    return [(c["center"][0], c["center"][1], c["radius"]) for c in table["circle"]]


@pytest.fixture(scope="module")
def drive() -> DriveThrough:
    began = time.perf_counter()
    robot = sim.load_robot(ROOT / "robots" / "robbie" / "robot.toml")  # odometry: its pose
    program = alfa.compile_file(ROOT / "robots" / "robbie" / "alfa" / "drive.alfa")
    run = sim.Simulation(sim.load_world(WORLD), robot, program, seed=7)
    face = run.robot  # everything below the judging reads only this face
    face.set_parameter("goal-heading", 0.0)  # east, through the gap
    mapper = BoulderMapper()
    recorder = CorridorRecorder(max_gap=ROBBIE_MAX_GAP)
    frames: list[tuple[np.ndarray, tuple[float, float, float]]] = []
    each: list[list[Boulder]] = []
    perceived: list[Boulder] = []
    steps = round(DURATION / STEP)
    per_frame = round(FRAME_PERIOD / STEP)
    estimate = (0.0, 0.0, 0.0)
    for k in range(1, steps + 1):
        if (k + 2) % per_frame == 0:  # aim a second ahead: the pan takes two cycles to arrive
            face.set_parameter("camera-pan", math.radians(PANS_DEG[len(frames) % len(PANS_DEG)]))
        run.advance(k * STEP)
        estimate = (face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading"))
        if k % per_frame == 0:
            grabbed = face.frame()
            assert grabbed is not None
            points, cost = grabbed
            assert cost == FRAME_PERIOD
            frames.append((points, estimate))
            assert mapper.add_frame(points, estimate) == len(points)
            perceived = mapper.boulders()
            each.append(perceived)
        recorder.observe(estimate[0], estimate[1], perceived)
    return DriveThrough(
        mapper,
        recorder,
        frames,
        each,
        estimate,
        run.world.poses(),
        time.perf_counter() - began,
    )


def test_the_run_is_short_and_sees_something(drive: DriveThrough) -> None:
    counts = [len(p) for p, _ in drive.frames]
    assert len(counts) == DURATION / FRAME_PERIOD
    assert sum(counts) > 500
    assert drive.wall_seconds < 30.0
    x, y = drive.truth[-1, 1], drive.truth[-1, 2]
    assert x > 15.0 and abs(y) < 0.3  # it drove straight through
    # The odometry estimate is the robot's own, not the truth, but close on this short drive.
    assert math.dist((x, y), drive.estimate[:2]) < 0.2


def test_the_mapper_finds_the_two_boulders(drive: DriveThrough) -> None:
    found = drive.mapper.boulders()
    assert len(found) == 2
    for cx, cy, r in true_boulders():
        nearest = min(found, key=lambda b: math.dist((b.x, b.y), (cx, cy)))
        assert math.dist((nearest.x, nearest.y), (cx, cy)) < 0.4
        assert abs(nearest.radius - r) < 0.25


def test_names_are_stable_and_phantoms_never_become_boulders(drive: DriveThrough) -> None:
    truth = true_boulders()
    names: dict[str, int] = {}
    for perceived in drive.boulders_each_frame:
        for b in perceived:
            # Every boulder ever reported is one of the two real ones, under one name for good.
            k = min(range(len(truth)), key=lambda i: math.dist((b.x, b.y), truth[i][:2]))
            assert math.dist((b.x, b.y), truth[k][:2]) < 1.0
            assert names.setdefault(b.name, k) == k
    assert sorted(names) == ["b1", "b2"]
    # The frames did have phantoms: points far from both boulders' surfaces (and the walls are
    # out of range). With no filter they would have been boulders.
    phantoms = 0
    for points, (x, y, h) in drive.frames:
        wx = x + math.cos(h) * points[:, 0] - math.sin(h) * points[:, 1]
        wy = y + math.sin(h) * points[:, 0] + math.cos(h) * points[:, 1]
        far = np.ones(len(points), dtype=bool)
        for cx, cy, r in truth:
            far &= np.abs(np.hypot(wx - cx, wy - cy) - r) > 2.0
        phantoms += int(far.sum())
    assert phantoms >= 10
    credulous = BoulderMapper(min_points=1, min_frames=1)
    for points, pose in drive.frames:
        credulous.add_frame(points, pose)
    assert len(credulous.boulders()) > 2


def test_one_corridor_is_recorded_between_the_perceived_boulders(drive: DriveThrough) -> None:
    recorded = drive.recorder.map
    assert {b.name for b in recorded.boulders} == {"b1", "b2"}
    assert len(recorded.corridors) == 1 and not recorded.transitions
    corridor = recorded.corridors[0]
    north = max(recorded.boulders, key=lambda b: b.y)
    south = min(recorded.boulders, key=lambda b: b.y)
    # Driving east, the north boulder is on the left.
    assert (corridor.left, corridor.right) == (north.name, south.name)
    assert corridor.name == "c_b1_b2"
    # Entry and exit lie near where the robot really crossed the line between the boulders.
    t = drive.truth
    k = int(np.argmax(t[:, 1] >= 10.0))
    crossed = (10.0, float(t[k, 2]))
    assert corridor.entry[0] < 10.0 < corridor.exit[0]
    for end in (corridor.entry, corridor.exit):
        assert math.dist(end, crossed) < 0.8


def test_the_way_home_goes_back_through_the_corridor(drive: DriveThrough) -> None:
    recorded = drive.recorder.map
    corridor = recorded.corridors[0]
    instance = CorridorInstance(recorded, start=drive.estimate[:2], goal=(0.0, 0.0))
    plan = plan_corridors(instance)
    assert plan.corridors == [(corridor.name, "backward")]
    # Backward, the corridor's left boulder is passed on the robot's right: clockwise; its right
    # boulder on the left: counterclockwise (docs/planners.md, "Spins").
    assert plan.spins == {corridor.left: "clockwise", corridor.right: "counterclockwise"}
    # The recorded corridor saves the unknown-ground penalty over its length.
    straight = math.dist(instance.start, instance.goal) * instance.unknown_penalty * 100
    assert plan.cost < straight


# ---- the mapper on synthetic points --------------------------------------------------------


def stereo_frame(
    boulders: list[tuple[float, float, float]],
    pose: tuple[float, float, float],
    rng: np.random.Generator,
    noise: float = 0.05,
    columns: int = 48,
    rows: int = 4,
    fov: float = math.radians(30.0),
    pan: float = 0.0,
) -> np.ndarray:
    """Points of a frame as the simulator's stereo model makes them: one ray a column, the
    nearest boulder it meets, ``rows`` points along it with range noise ``noise`` per metre."""
    x, y, h = pose
    out: list[list[float]] = []
    for c in range(columns):
        a = pan - fov / 2 + fov * (c + 0.5) / columns
        ux, uy = math.cos(h + a), math.sin(h + a)
        best = math.inf
        for cx, cy, r in boulders:
            dx, dy = cx - x, cy - y
            along = dx * ux + dy * uy
            off2 = (dx * dx + dy * dy) - along * along
            if along > 0 and off2 < r * r:
                best = min(best, along - math.sqrt(r * r - off2))
        if math.isfinite(best):
            for _ in range(rows):
                rho = best + rng.normal(0.0, noise * best)
                out.append([rho * math.cos(a), rho * math.sin(a), 0.5])
    return np.array(out, dtype=np.float64).reshape(-1, 3)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    cx=st.floats(-20.0, 20.0),
    cy=st.floats(-20.0, 20.0),
    r=st.floats(0.3, 3.0),
    start=st.floats(0.0, 2 * math.pi),
    span=st.floats(math.pi, 2 * math.pi),
    sigma=st.floats(0.0, 0.02),
    seed=st.integers(0, 2**31),
)
def test_fit_circle_recovers_circles_from_noisy_arcs(
    cx: float, cy: float, r: float, start: float, span: float, sigma: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    a = start + span * rng.random(60)
    xy = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
    xy += rng.normal(0.0, sigma * r, xy.shape)
    fx, fy, fr = fit_circle(xy)
    assert math.dist((fx, fy), (cx, cy)) < 0.05 * r + 1e-6
    assert abs(fr - r) < 0.05 * r + 1e-6


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    distance=st.floats(5.0, 12.0),
    bearing=st.floats(-0.15, 0.15),
    r=st.floats(0.4, 1.2),
    seed=st.integers(0, 2**31),
)
def test_the_mapper_fits_boulders_seen_by_noisy_stereo(
    distance: float, bearing: float, r: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    boulder = (distance * math.cos(bearing), distance * math.sin(bearing), r)
    mapper = BoulderMapper()
    # The robot drives towards it, a frame every 0.7 m, while it is farther than 3 m.
    for k in range(8):
        pose = (0.7 * k, 0.0, 0.0)
        if math.dist(pose[:2], boulder[:2]) - r < 3.0:
            break
        mapper.add_frame(stereo_frame([boulder], pose, rng), pose)
    found = mapper.boulders()
    assert len(found) == 1
    b = found[0]
    assert math.dist((b.x, b.y), boulder[:2]) < 0.35 * r + 0.15
    assert abs(b.radius - r) < 0.35 * r + 0.1


SCENE = [(8.0, 2.5, 0.8), (9.0, -1.0, 0.5), (14.0, 0.5, 1.2)]
RUN = [(0.5 * k, 0.1 * k, 0.02 * k) for k in range(10)]


def mapped(rigid: tuple[float, float, float]) -> list[Boulder]:
    """The boulders of one fixed set of frames, their poses moved by ``rigid`` (x, y, angle)."""
    rng = np.random.default_rng(3)
    tx, ty, ta = rigid
    mapper = BoulderMapper(min_points=5)
    for x, y, h in RUN:
        points = stereo_frame(SCENE, (x, y, h), rng, noise=0.01, columns=96, pan=0.1)
        moved = (
            tx + math.cos(ta) * x - math.sin(ta) * y,
            ty + math.sin(ta) * x + math.cos(ta) * y,
            h + ta,
        )
        mapper.add_frame(points, moved)
    return mapper.boulders()


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    tx=st.floats(-50.0, 50.0),
    ty=st.floats(-50.0, 50.0),
    ta=st.floats(-math.pi, math.pi),
)
def test_the_boulders_move_with_the_poses(tx: float, ty: float, ta: float) -> None:
    base = mapped((0.0, 0.0, 0.0))
    assert len(base) == len(SCENE)
    moved = mapped((tx, ty, ta))
    assert [b.name for b in moved] == [b.name for b in base]
    for b, m in zip(base, moved, strict=True):
        x = tx + math.cos(ta) * b.x - math.sin(ta) * b.y
        y = ty + math.sin(ta) * b.x + math.cos(ta) * b.y
        # To a millimetre: the fits stop iterating within that, not at the last bit.
        assert math.dist((x, y), (m.x, m.y)) < 1e-3
        assert abs(b.radius - m.radius) < 1e-3


def test_a_phantom_point_alone_is_never_a_boulder() -> None:
    mapper = BoulderMapper()
    rng = np.random.default_rng(5)
    for k in range(6):
        pose = (0.5 * k, 0.0, 0.0)
        phantom = np.array([[rng.uniform(2, 20), rng.uniform(-3, 3), 1.0]])
        mapper.add_frame(np.vstack([stereo_frame([(10.0, 0.0, 0.6)], pose, rng), phantom]), pose)
    assert [b.name for b in mapper.boulders()] == ["b1"]
    assert mapper.frames == 6


# ---- the process ---------------------------------------------------------------------------


@dataclass
class ProcessRun:
    posted: list[tuple[float | None, tuple[str, ...]]]  # as the sequencer received them
    stats: ProcessStats
    boulders: tuple[Boulder, ...]  # what the corridor planner reads from the fact database


SECONDS_PER_POINT = 0.1


def run_process(frames: list[tuple[np.ndarray, tuple[float, float, float]]]) -> ProcessRun:
    """The vision process under a deterministic layer, polled each simulated second as a
    sequencer would, with a frame put into its queue every 20 s (as a mission runner holding
    the robot's face would), its posts applied to a fact database."""
    queue = FrameQueue()
    db = facts.FactBase()
    spec = ProcessSpec(vision_process(queue), seconds_per_unit=SECONDS_PER_POINT)
    posted: list[tuple[float | None, tuple[str, ...]]] = []
    with DeliberativeLayer({"vision": spec}, db) as layer:
        handle = layer.start("vision", (), 0.0)
        for k in range(120):
            now = float(k)
            if k % 20 == 0 and k // 20 < len(frames):
                points, pose = frames[k // 20]
                queue.put(points, pose, now)
            while (out := layer.poll(handle, now)) is not None:
                assert not out.final, out.reason
                for pattern in out.retracts:
                    db.retract(pattern)
                for fact in out.asserts:
                    db.assert_fact(fact, now)
                posted.append((out.time, out.asserts))
        stats = layer.stats(handle)
    db.assert_fact("(robot-at 16 0)")
    db.assert_fact("(route-goal 0 0)")
    return ProcessRun(posted, stats, corridor_instance_from_facts(db).map.boulders)


def test_the_process_posts_boulders_at_times_given_by_its_work() -> None:
    rng = np.random.default_rng(11)
    scene = [(10.0, 2.75, 0.75), (10.0, -2.75, 0.75)]
    frames = []
    for k in range(5):
        pose = (0.7 * k, 0.0, 0.0)
        pan = 0.25 if k % 2 == 0 else -0.25
        frames.append((stereo_frame(scene, pose, rng, pan=pan), pose))
    first = run_process(frames)
    assert repr(first) == repr(run_process(frames))  # deterministic, times included
    stats = first.stats
    assert stats.unit == "points" and not stats.done and stats.failure is None
    # Work: every point of every frame, one unit a frame, one a look at an empty queue; a
    # result is visible once its work is paid for at the robot computer's speed.
    assert stats.work >= sum(len(p) + 1 for p, _ in frames)
    assert stats.posts
    for at, post in stats.posts:
        assert at == pytest.approx(post.work * SECONDS_PER_POINT)
    # The first post replaces whatever boulders the fact base held; later ones post only what
    # changed: a new boulder, or one posted again (its own facts retracted first) when its fit
    # moved; here b1, b2, and b1 refitted.
    assert stats.posts[0][1].retracts == (vision.BOULDER_PATTERN, vision.MARGIN_PATTERN)
    later = [p for _, p in stats.posts[1:]]
    assert [[f.split()[0:2] for f in p.asserts] for p in later] == [
        [["(boulder", "b1"], ["(boulder-margin", "b1"]],
        [["(boulder", "b2"], ["(boulder-margin", "b2"]],
        [["(boulder", "b1"], ["(boulder-margin", "b1"]],
    ]
    assert [p.retracts for p in later] == [(), (), vision.boulder_retracts("b1")]
    assert [facts_ for _, facts_ in first.posted] == [p.asserts for _, p in stats.posts]
    # The fact database holds one set of boulders, the last, as the corridor planner reads it
    # (b1 posted again after b2: the fact base's order is the posts').
    assert sorted(b.name for b in first.boulders) == ["b1", "b2"]
    for b, (cx, cy, r) in zip(sorted(first.boulders, key=lambda b: -b.y), scene, strict=True):
        assert math.dist((b.x, b.y), (cx, cy)) < 0.4 and abs(b.radius - r) < 0.3


def test_boulder_facts_are_flat_and_round_trip() -> None:
    text = boulder_facts([Boulder("b1", 10.0, -2.5, 0.7504), Boulder("b2", -0.0001, 3.14159, 1)])
    assert text == ["(boulder b1 10 -2.5 0.75)", "(boulder b2 0 3.142 1)"]


def test_a_robot_frame_source_grabs_a_frame_once_per_frame_cost() -> None:
    robot = sim.load_robot(ROOT / "robots" / "robbie" / "robot.toml")  # odometry: its pose
    run = sim.Simulation(sim.load_world(WORLD), robot, None, seed=1)
    face = run.robot
    source = RobotFrameSource(
        face, lambda: (face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading"))
    )
    run.advance(1.0)
    first = source()
    assert first is not None and first.time == 1.0 and first.pose[:2] == (0.0, 0.0)
    # Standing still, the heading moves only by the gyro's drift (5 degrees an hour).
    assert abs(first.pose[2]) <= math.radians(5.0) / 3600 * 1.0 + 1e-9
    assert first.points.shape[1] == 3 and len(first.points) > 0  # both boulders ahead
    run.advance(20.0)
    assert source() is None  # 19 s after the first: the cameras' computer is still busy
    run.advance(21.0)
    later = source()
    assert later is not None and later.time == 21.0
