"""The boulder margin (atlantis.deliberative.vision.boulder_margin): a fitted circle grown by its
margin holds the true boulder's near side in at least 95 % of frames, over random boulders and
viewpoints seen as Robbie's stereo model sees them (48 columns of 4 points over 30 degrees, 5 cm
per metre of range noise, myopia, cut by the field of view's edges); the test alone knows the
true circle. A boulder cut by the edge of the view keeps a margin of its radius again until a
frame takes it in whole."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.deliberative.vision import BoulderMapper

FOV, COLUMNS, ROWS = math.radians(30.0), 48, 4


def stereo(
    pose: tuple[float, float, float], boulder: tuple[float, float, float], rng: np.random.Generator
) -> np.ndarray:
    """A frame of one boulder as core_rs/sim's stereo model makes it (no phantoms)."""
    return scene_frame(pose, [boulder], [], rng)


def near_side_outside(
    boulder: tuple[float, float, float], robot: tuple[float, float], circle: tuple[float, ...]
) -> float:
    """How far (m) the true boulder's side facing the robot reaches beyond ``circle``."""
    cx, cy, r = boulder
    a = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    ox, oy = cx + r * np.cos(a), cy + r * np.sin(a)
    facing = np.cos(a) * (robot[0] - ox) + np.sin(a) * (robot[1] - oy) > 0
    return float((np.hypot(ox[facing] - circle[0], oy[facing] - circle[1]) - circle[2]).max())


def scenes(seed: int, n: int) -> list[tuple[float, float, float, float, float, int]]:
    """``n`` random scenes: radius, range, bearing from the start, the robot's step between
    frames (x, y) and the noise's seed. Drawn from one seed so that the 95 % is over the
    distribution, not over a list a search picked to be hard."""
    rng = np.random.default_rng(seed)
    return [
        (
            float(rng.uniform(0.2, 1.5)),
            float(rng.uniform(4.0, 14.0)),
            float(rng.uniform(-math.pi, math.pi)),
            float(rng.uniform(-0.6, 0.6)),
            float(rng.uniform(-0.6, 0.6)),
            int(rng.integers(2**31)),
        )
        for _ in range(n)
    ]


@settings(max_examples=4, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1))
def test_a_circle_and_its_margin_hold_the_near_side_in_95_percent_of_frames(seed: int) -> None:
    held = bare = frames = 0
    for radius, distance, bearing, sx, sy, noise in scenes(seed, 60):
        rng = np.random.default_rng(noise)
        boulder = (distance * math.cos(bearing), distance * math.sin(bearing), radius)
        mapper = BoulderMapper()
        for k in range(4):
            x, y = k * sx, k * sy
            # The head looks about at the boulder, up to 12.6 degrees off: often cut by an edge.
            h = math.atan2(boulder[1] - y, boulder[0] - x) + float(rng.uniform(-0.22, 0.22))
            mapper.add_frame(stereo((x, y, h), boulder, rng), (x, y, h), 0.0)
            found = mapper.boulders()
            if not found:
                continue
            b = min(found, key=lambda b: math.hypot(b.x - boulder[0], b.y - boulder[1]))
            margin = mapper.margins()[b.name]
            assert margin >= 0.0
            outside = near_side_outside(boulder, (x, y), (b.x, b.y, b.radius))
            frames += 1
            held += outside <= margin
            bare += outside <= 0.0
    assert frames >= 120
    assert held >= 0.95 * frames, (held, frames)
    # The margin is needed: the bare circles hold the near side far less often.
    assert bare < 0.5 * frames


def test_a_boulder_cut_by_the_view_keeps_its_radius_as_margin_until_seen_whole() -> None:
    rng = np.random.default_rng(3)
    boulder = (6.0, 0.0, 1.0)
    mapper = BoulderMapper(depth_ratio=1.0)  # the view's cut alone, without the unseen depth
    # Heading 13 degrees off: the boulder (9.6 degrees half-width) runs past the view's edge.
    for _ in range(2):
        pose = (0.0, 0.0, math.radians(13.0))
        mapper.add_frame(stereo(pose, boulder, rng), pose, 0.0)
    (b,) = mapper.boulders()
    assert mapper.margins()[b.name] >= b.radius
    pose = (0.0, 0.0, 0.0)
    mapper.add_frame(stereo(pose, boulder, rng), pose, 0.0)
    (b,) = mapper.boulders()
    assert mapper.margins()[b.name] < b.radius


def test_a_boulder_seen_from_one_side_allows_for_its_unseen_depth_until_seen_from_aside() -> None:
    # The same frames into two mappers, one allowing a rock 1.25 times as deep as wide, one
    # none: seen from one side the first margin is larger by 0.25 diameters of the fit (the
    # fits are the same); once the robot has driven round to see it from 0.6 rad aside, more
    # than spread_seen, its depth has been seen and the margins are the same again.
    boulder = (8.0, 0.0, 0.6)
    deep, flat = BoulderMapper(depth_ratio=1.25), BoulderMapper(depth_ratio=1.0)
    rng = np.random.default_rng(9)
    for _ in range(3):
        pose = (0.0, 0.0, 0.0)
        frame = stereo(pose, boulder, rng)
        deep.add_frame(frame, pose, 0.0)
        flat.add_frame(frame, pose, 0.0)
    (b,) = deep.boulders()
    assert flat.boulders() == [b]
    extra = deep.margins()[b.name] - flat.margins()[b.name]
    assert math.isclose(extra, 0.25 * 2.0 * b.radius, rel_tol=1e-9)
    aside = 0.6
    for _ in range(2):
        x, y = 8.0 - 8.0 * math.cos(aside), -8.0 * math.sin(aside)
        pose = (x, y, math.atan2(-y, 8.0 - x))
        frame = stereo(pose, boulder, rng)
        deep.add_frame(frame, pose, 0.0)
        flat.add_frame(frame, pose, 0.0)
    (b,) = deep.boulders()
    assert flat.boulders() == [b]
    assert deep.margins() == flat.margins()


def scene_frame(
    pose: tuple[float, float, float],
    circles: list[tuple[float, float, float]],
    walls: list[tuple[tuple[float, float], tuple[float, float]]],
    rng: np.random.Generator,
) -> np.ndarray:
    """A frame of several boulders and straight walls (segments), each column's ray stopped
    by the nearest, with :func:`stereo`'s noise and myopia."""
    x, y, h = pose
    a = -FOV / 2 + FOV * (np.arange(COLUMNS) + 0.5) / COLUMNS
    ux, uy = np.cos(h + a), np.sin(h + a)
    best = np.full(COLUMNS, np.inf)
    for cx, cy, r in circles:
        dx, dy = cx - x, cy - y
        along = dx * ux + dy * uy
        off2 = dx * dx + dy * dy - along * along
        hit = (along > 0) & (off2 < r * r)
        best = np.minimum(best, np.where(hit, along - np.sqrt(np.maximum(r * r - off2, 0)), np.inf))
    for (ax, ay), (bx, by) in walls:
        ex, ey = bx - ax, by - ay
        den = ux * ey - uy * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((ax - x) * ey - (ay - y) * ex) / den
            s = ((ax - x) * uy - (ay - y) * ux) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        best = np.minimum(best, np.where(hit, t, np.inf))
    seen = np.isfinite(best) & (best >= 2.0) & (best <= 20.0)
    true = np.repeat(best[seen], ROWS)
    angle = np.repeat(a[seen], ROWS)
    rho = true + rng.normal(0.0, 0.05 * true)
    kept = rng.random(len(rho)) >= np.minimum(0.04 * true, 1.0)
    rho, angle = rho[kept], angle[kept]
    return np.column_stack([rho * np.cos(angle), rho * np.sin(angle), np.full(len(rho), 0.5)])


def test_a_boulder_half_hidden_behind_a_nearer_one_keeps_a_cut_margin() -> None:
    # A small boulder at 4 m hides the left part of one at 9 m: the far one's silhouette ends
    # at the near one, not at its own edge, so it may go on behind it (the margin of a cut
    # boulder); the same frames with the occlusion rule off give the far one a small margin.
    near, far = (4.0, 0.45, 0.35), (9.0, 0.0, 1.0)
    margins = {}
    for step in (0.5, -1.0):
        rng = np.random.default_rng(5)
        mapper = BoulderMapper(occlusion_step=step, depth_ratio=1.0)
        for _ in range(3):
            pose = (0.0, 0.0, 0.0)
            mapper.add_frame(scene_frame(pose, [near, far], [], rng), pose, 0.0)
        found = mapper.boulders()
        b = min(found, key=lambda b: math.hypot(b.x - far[0], b.y - far[1]))
        assert math.hypot(b.x - far[0], b.y - far[1]) < 1.0
        margins[step] = (mapper.margins()[b.name], b.radius)
    (cut, radius), (bare, _) = margins[0.5], margins[-1.0]
    assert cut >= radius and cut >= BoulderMapper().wall_length / 2
    assert bare < radius


def test_a_piece_of_a_wall_may_reach_the_wall_round_it_but_no_further_than_a_boulder_can() -> None:
    # A 7 m wall 6 m ahead is cut into pieces; each piece may be part of a boulder that goes on
    # across the cut, so its circle grown by its margin reaches every point of the wall within
    # wall_length of its centre, and no piece's margin passes what a boulder reported as one
    # (at most wall_length long) can reach from its centre.
    rng = np.random.default_rng(11)
    mapper = BoulderMapper()
    wall = ((6.0, -3.5), (6.0, 3.5))
    for heading in (-0.26, 0.0, 0.26, -0.26, 0.0, 0.26):  # the head swept across it, twice
        pose = (0.0, 0.0, heading)
        mapper.add_frame(scene_frame(pose, [], [wall], rng), pose, 0.0)
    found = mapper.boulders()
    assert len(found) >= 3, "the wall is cut into pieces"
    points = mapper._xy
    margins = mapper.margins()
    for b in found:
        reach = np.hypot(points[:, 0] - b.x, points[:, 1] - b.y)
        within = reach <= mapper.wall_length
        assert np.all(reach[within] <= b.radius + margins[b.name] + 1e-9), b
        assert margins[b.name] <= mapper.wall_length - b.radius + 1e-9, b


def test_boulders_merged_by_the_noise_are_cut_apart_where_they_touch() -> None:
    # Three boulders close enough that range noise joins their points into one cluster longer
    # than a wall. Cut at the necks between them (where the rays leave a gap in bearing),
    # the parts are boulders with margins of their own, far smaller than those of the grid
    # pieces the same frames give without necks (each "perhaps part of something wall_length
    # long"), and the circles grown by their margins still hold every boulder's near side.
    circles = [(9.0, -1.0, 0.6), (9.4, 0.45, 0.7), (9.3, 1.85, 0.5)]
    a = np.linspace(0.0, 2.0 * math.pi, 180, endpoint=False)
    medians: dict[float, list[float]] = {0.05: [], 0.0: []}
    for seed in range(4):
        for neck in medians:
            rng = np.random.default_rng(seed)
            mapper = BoulderMapper(neck=neck)
            for k in range(6):
                pose = (0.5 * k, 0.0, 0.0)
                mapper.add_frame(scene_frame(pose, circles, [], rng), pose, 0.0)
            found, margins = mapper.boulders(), mapper.margins()
            medians[neck].append(float(np.median(list(margins.values()))))
            for cx, cy, r in circles:
                side = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
                near = side[(side[:, 0] - cx) < 0.0]  # the side facing the robot, west
                inside = np.zeros(len(near), dtype=bool)
                for b in found:
                    inside |= np.hypot(near[:, 0] - b.x, near[:, 1] - b.y) <= (
                        b.radius + margins[b.name] + 1e-9
                    )
                assert inside.all(), (seed, neck, (cx, cy, r), found, margins)
    cut, grid = medians[0.05], medians[0.0]
    assert sum(c < 0.5 * g for c, g in zip(cut, grid, strict=True)) >= 2, (cut, grid)
    assert all(c <= g + 1e-9 for c, g in zip(cut, grid, strict=True)), (cut, grid)
