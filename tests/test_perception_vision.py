"""Vision's beliefs (thesis 5.3.2-5.3.4): a boulder believed in more as it is seen again,
forgotten when its place is rescanned empty (phantoms fade and their facts are retracted); a
long wall as a chain of boulders, never one huge one; the mapper's state bounded over a long
run; frames of a configurable number of points from the robot file.

Frames are made here from known geometry (a ray a column, as the simulator's stereo model
does), or grabbed from the simulator's robot face; only the test knows the truth.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis import alfa, sim
from atlantis.deliberative.vision import (
    BOULDER_PATTERN,
    MARGIN_PATTERN,
    SCANNED_PATTERN,
    BoulderMapper,
    Frame,
    RobotFrameSource,
    vision_process,
)
from atlantis.resources import data_root

DATA = Path(data_root())

FOV = math.radians(30.0)


def circles_frame(
    circles: list[tuple[float, float, float]],
    pose: tuple[float, float, float],
    rng: np.random.Generator,
    *,
    pan: float = 0.0,
    noise: float = 0.05,
    columns: int = 48,
    rows: int = 4,
) -> np.ndarray:
    """Points (n, 3) in the robot frame: each column's ray meets the nearest circle."""
    x, y, h = pose
    out: list[list[float]] = []
    for c in range(columns):
        a = pan - FOV / 2 + FOV * (c + 0.5) / columns
        ux, uy = math.cos(h + a), math.sin(h + a)
        best = math.inf
        for cx, cy, r in circles:
            dx, dy = cx - x, cy - y
            along = dx * ux + dy * uy
            off2 = dx * dx + dy * dy - along * along
            if along > 0 and off2 < r * r:
                best = min(best, along - math.sqrt(r * r - off2))
        if math.isfinite(best) and best <= 20.0:
            for _ in range(rows):
                rho = best + rng.normal(0.0, noise * best)
                out.append([rho * math.cos(a), rho * math.sin(a), 0.5])
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def to_robot(world_xy: list[tuple[float, float]], pose: tuple[float, float, float]) -> np.ndarray:
    """World points as a frame's points (robot frame, z = 0.5)."""
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    return np.array(
        [[c * (px - x) + s * (py - y), -s * (px - x) + c * (py - y), 0.5] for px, py in world_xy]
    )


BOULDER = (9.0, 0.0, 0.6)
HOME = (0.0, 0.0, 0.0)


# ---- belief: phantoms fade -------------------------------------------------------------------


def test_a_phantom_seen_once_is_gone_after_a_rescan() -> None:
    rng = np.random.default_rng(1)
    credulous = BoulderMapper(min_points=1, min_frames=1)
    phantom = to_robot([(5.0, 0.8)], HOME)
    credulous.add_frame(np.vstack([circles_frame([BOULDER], HOME, rng), phantom]), HOME, 0.0)
    first = credulous.boulders()
    assert len(first) == 2, "with no filter the phantom is a boulder"
    ghost = min(first, key=lambda b: math.dist((b.x, b.y), (5.0, 0.8)))
    assert math.dist((ghost.x, ghost.y), (5.0, 0.8)) < 0.2
    # The same view again: the phantom's place is seen empty (the ray goes on to the boulder).
    credulous.add_frame(circles_frame([BOULDER], HOME, rng), HOME, 0.0)
    second = credulous.boulders()
    assert [b.name for b in second] == [b.name for b in first if b.name != ghost.name]
    assert credulous.forgotten >= 1
    # Without the pan the mapper cannot know what a frame took in, so it forgets nothing.
    blind = BoulderMapper(min_points=1, min_frames=1)
    blind.add_frame(np.vstack([circles_frame([BOULDER], HOME, rng), phantom]), HOME)
    blind.add_frame(circles_frame([BOULDER], HOME, rng), HOME)
    assert len(blind.boulders()) == 2


def test_belief_rises_with_sightings_and_falls_to_nothing_when_rescanned_empty() -> None:
    rng = np.random.default_rng(2)
    mapper = BoulderMapper()  # two frames make a belief
    ghost = (6.0, -0.5, 0.4)  # a boulder that is there for two frames, then is not
    beliefs = []
    for k in range(6):
        scene = [BOULDER, ghost] if k < 2 else [BOULDER]
        mapper.add_frame(circles_frame(scene, HOME, rng), HOME, 0.0)
        found = mapper.boulders()
        near = [b for b in found if math.dist((b.x, b.y), ghost[:2]) < 1.0]
        beliefs.append(mapper.belief()[near[0].name] if near else 0)
    assert beliefs[0] == 0, "one sighting is not yet a belief"
    assert beliefs[1] == 2, "a second sighting makes it one"
    assert beliefs[2:] == [0, 0, 0, 0], "one empty rescan and it is gone for good"
    # The real boulder, behind it, is believed in all along, more with every frame.
    (real,) = [b for b in mapper.boulders() if math.dist((b.x, b.y), BOULDER[:2]) < 1.0]
    assert mapper.belief()[real.name] >= 5


def test_a_boulder_out_of_view_is_not_forgotten() -> None:
    rng = np.random.default_rng(3)
    mapper = BoulderMapper()
    for _ in range(3):
        mapper.add_frame(circles_frame([BOULDER], HOME, rng), HOME, 0.0)
    names = [b.name for b in mapper.boulders()]
    # Looking 60 degrees to the left, at nothing, takes none of the boulder in.
    for _ in range(3):
        mapper.add_frame(circles_frame([BOULDER], HOME, rng, pan=1.05), HOME, 1.05)
    assert [b.name for b in mapper.boulders()] == names
    assert mapper.forgotten == 0


def test_the_process_retracts_a_phantom_boulder_fact_after_a_rescan() -> None:
    rng = np.random.default_rng(4)
    phantom = to_robot([(5.0, 0.8)], HOME)
    frames = [
        Frame(np.vstack([circles_frame([BOULDER], HOME, rng), phantom]), HOME, 0.0, 0.0),
        Frame(circles_frame([BOULDER], HOME, rng), HOME, 20.0, 0.0),
    ]
    source = iter(frames)
    factory = vision_process(
        lambda: next(source, None), mapper=lambda: BoulderMapper(min_points=1, min_frames=1)
    )
    posted = [(p.asserts, p.retracts) for p in factory((), None, 0.0).advance(100_000).posts]
    boulder_posts = [
        tuple(f for f in a if f.startswith("(boulder ")) for a, r in posted if BOULDER_PATTERN in r
    ]
    assert len(boulder_posts) == 2
    assert len(boulder_posts[0]) == 2 and len(boulder_posts[1]) == 1
    # Each boulder's margin is posted beside it, and retracted with it.
    margins = [a for a, r in posted if MARGIN_PATTERN in r]
    assert [[f.split()[1] for f in m if f.startswith("(boulder-margin ")] for m in margins] == [
        [f.split()[1] for f in b] for b in boulder_posts
    ]
    names = [{fact.split()[1] for fact in facts} for facts in boulder_posts]
    assert names[1] < names[0], "the phantom's fact is retracted, the boulder's stays"
    # Each frame with a pan says where the cameras looked, replacing the last.
    views = [a for a, r in posted if SCANNED_PATTERN in r]
    assert views == [("(scanned 0 0 0 0)",), ("(scanned 0 0 0 20)",)]


# ---- walls ------------------------------------------------------------------------------------


def wall_frame(
    y_wall: float, pose: tuple[float, float, float], pan: float, rng: np.random.Generator
) -> np.ndarray:
    """A frame of an endless wall along y = ``y_wall`` (seen from below it)."""
    _, y, h = pose
    out = []
    for c in range(48):
        a = pan - FOV / 2 + FOV * (c + 0.5) / 48
        uy = math.sin(h + a)
        if uy <= 1e-6:
            continue
        rho = (y_wall - y) / uy
        if rho > 20.0:
            continue
        for _ in range(4):
            r = rho + rng.normal(0.0, 0.05 * rho)
            out.append([r * math.cos(a), r * math.sin(a), 0.5])
    return np.array(out).reshape(-1, 3)


def test_a_wall_is_a_chain_of_boulders_not_one_huge_one() -> None:
    rng = np.random.default_rng(5)
    mapper = BoulderMapper()
    # Driving east 5 m south of a wall, looking at it 60 degrees to the left, a frame a metre.
    for k in range(12):
        pose = (float(k), 0.0, 0.0)
        mapper.add_frame(wall_frame(5.0, pose, 1.05, rng), pose, 1.05)
    found = mapper.boulders()
    assert len(found) >= 4, found
    assert max(b.radius for b in found) <= 1.2
    for b in found:
        assert abs(b.y - 5.0) < 1.5, b  # on the wall, or just behind its face
    xs = sorted(b.x for b in found)
    assert xs[-1] - xs[0] > 6.0, "the chain runs along the wall"
    # The one-cluster mapper of before (no wall length) would have made one clamped circle.
    lumped = BoulderMapper(wall_length=1000.0)
    rng = np.random.default_rng(5)
    for k in range(12):
        pose = (float(k), 0.0, 0.0)
        lumped.add_frame(wall_frame(5.0, pose, 1.05, rng), pose, 1.05)
    assert max(b.radius for b in lumped.boulders()) >= 2.0


def test_a_wall_in_the_simulator_gives_no_huge_boulder() -> None:
    world = sim.world_from_toml(
        '[world]\nname = "wall"\nbounds = [-30.0, -30.0, 30.0, 30.0]\n'
        "[[wall]]\nfrom = [-10.0, 8.0]\nto = [10.0, 8.0]\nthickness = 0.3\n"
    )
    robot = sim.load_robot(DATA / "robots/robbie/robot.toml")
    program = alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa")
    run = sim.Simulation(world, robot, program, seed=3, start=(-4.0, 0.0, 0.0))
    face = run.robot
    mapper = BoulderMapper()
    pans = [0.6, 0.9, 1.2]
    for k in range(9):
        face.set_parameter("camera-pan", pans[k % 3])
        run.advance(20.0 * (k + 1))
        grabbed = face.frame()
        assert grabbed is not None
        pose = (face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading"))
        mapper.add_frame(grabbed[0], pose, float(face.read("pan")))
    found = mapper.boulders()
    assert len(found) >= 3
    assert max(b.radius for b in found) <= 1.2
    assert all(abs(b.y - 8.0) < 1.6 for b in found)


# ---- bounded cost ----------------------------------------------------------------------------


SCENE = [(10.0, 3.0, 0.8), (14.0, -2.0, 0.5), (20.0, 1.0, 1.0), (6.0, -4.0, 0.6)]


def test_the_mappers_state_stays_bounded_over_a_long_drive() -> None:
    rng = np.random.default_rng(6)
    mapper = BoulderMapper()
    sizes = []
    received = 0
    # 400 frames (more than two hours of Robbie's frames): back and forth along the same 8 m,
    # scanning left, ahead and right, with two phantom points a frame.
    for k in range(400):
        leg = (k // 20) % 2
        x = 0.4 * (k % 20) if leg == 0 else 8.0 - 0.4 * (k % 20)
        pose = (x, 0.0, 0.0)
        pan = (-0.4, 0.0, 0.4)[k % 3]
        pts = circles_frame(SCENE, pose, rng, pan=pan)
        ghosts = np.column_stack(
            [rng.uniform(2.0, 15.0, 2), rng.uniform(-1.0, 1.0, 2), np.full(2, 0.5)]
        )
        frame = np.vstack([pts, ghosts])
        received += len(frame)
        mapper.add_frame(frame, pose, pan)
        if k % 50 == 49:
            mapper.boulders()
            sizes.append(mapper.points)
    # The stated bound: cluster_points per boulder believed in, plus the unconfirmed points of
    # the last `patience` frames (each frame here has at most 48 x 4 + 2 points).
    bound = mapper.cluster_points * len(SCENE) + mapper.patience * (48 * 4 + 2)
    assert max(sizes) <= bound
    assert received > 4 * max(sizes), "everything received would be far beyond it"
    found = mapper.boulders()
    assert len(found) == len(SCENE)
    for cx, cy, r in SCENE:
        b = min(found, key=lambda b: math.dist((b.x, b.y), (cx, cy)))
        assert math.dist((b.x, b.y), (cx, cy)) < 0.5 and abs(b.radius - r) < 0.4


@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    frames=st.integers(1, 40),
    cap=st.integers(20, 200),
    seed=st.integers(0, 2**31),
)
def test_no_cluster_ever_holds_more_than_its_cap(frames: int, cap: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    mapper = BoulderMapper(cluster_points=cap)
    for k in range(frames):
        pose = (0.2 * k, 0.0, 0.0)
        mapper.add_frame(circles_frame(SCENE, pose, rng), pose, 0.0)
        assert mapper.points <= cap * len(SCENE) + mapper.patience * 48 * 4


# ---- frames of a configurable size ------------------------------------------------------------


@pytest.mark.parametrize(("columns", "rows"), [(48, 4), (75, 4), (100, 10)])
def test_the_robot_file_sets_how_many_points_a_frame_carries(columns: int, rows: int) -> None:
    world = sim.world_from_toml(
        '[world]\nname = "w"\nbounds = [-30.0, -30.0, 30.0, 30.0]\n'
        "[[wall]]\nfrom = [8.0, -10.0]\nto = [8.0, 10.0]\n"
    )
    text = (DATA / "robots/robbie/robot.toml").read_text()
    text = text.replace("columns = 48 ", f"columns = {columns} ").replace(
        "rows = 4 ", f"rows = {rows} "
    )
    text = text.replace("phantoms = 2.0", "phantoms = 0.0").replace("myopia = 0.04", "myopia = 0.0")
    robot = sim.robot_from_toml(text, "robbie.toml")
    run = sim.Simulation(world, robot, None, seed=1)
    run.advance(0.5)
    source = RobotFrameSource(run.robot, lambda: (0.0, 0.0, 0.0), lambda: 0.0)
    frame = source()
    assert frame is not None and frame.pan == 0.0
    # The wall fills the whole view: every column, every row.
    assert len(frame.points) == columns * rows
