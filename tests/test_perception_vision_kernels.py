"""The vision mapper's Rust kernels (core_rs/nav/src/vision.rs) against the plain NumPy
reference of atlantis.deliberative.vision: the same clusters and wall pieces exactly, the same
circles to rounding, and so the same boulders, names and beliefs frame after frame, on random
scenes seen from random drives with noise and phantoms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis import _core
from atlantis.deliberative.corridors import Boulder
from atlantis.deliberative.vision import (
    BoulderMapper,
    _FactWriter,
    boulder_facts,
    fit_circle,
    grid_clusters,
)

FOV = math.radians(30.0)


def stereo(
    circles: list[tuple[float, float, float]],
    pose: tuple[float, float, float],
    pan: float,
    rng: np.random.Generator,
    columns: int,
    rows: int,
) -> np.ndarray:
    """A frame as the simulator's stereo model makes one: a ray a column meets the nearest
    circle, ``rows`` points up it, 5 % range noise per metre, and a phantom or two."""
    x, y, h = pose
    a = pan - FOV / 2 + FOV * (np.arange(columns) + 0.5) / columns
    ux, uy = np.cos(h + a), np.sin(h + a)
    best = np.full(columns, np.inf)
    for cx, cy, r in circles:
        dx, dy = cx - x, cy - y
        along = dx * ux + dy * uy
        off2 = dx * dx + dy * dy - along * along
        hit = (along > 0) & (off2 < r * r)
        near = along - np.sqrt(np.maximum(r * r - off2, 0.0))
        best = np.where(hit, np.minimum(best, near), best)
    seen = np.isfinite(best) & (best <= 20.0)
    rho = np.repeat(best[seen], rows)
    ang = np.repeat(a[seen], rows)
    rho = rho + rng.normal(0.0, 0.05 * rho)
    ghosts = int(rng.integers(0, 3))
    g_rho, g_ang = rng.uniform(2.0, 15.0, ghosts), rng.uniform(-FOV / 2, FOV / 2, ghosts) + pan
    rho, ang = np.concatenate([rho, g_rho]), np.concatenate([ang, g_ang])
    return np.column_stack([rho * np.cos(ang), rho * np.sin(ang), np.full(len(rho), 0.5)])


scenes = st.lists(
    st.tuples(
        st.floats(6.0, 16.0), st.floats(-5.0, 5.0), st.floats(0.2, 1.2)
    ),  # boulders ahead of the drive
    min_size=1,
    max_size=6,
)


def agree(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-6 * max(1.0, abs(a), abs(b))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    scenes,
    st.integers(0, 2**32 - 1),
    st.sampled_from([(48, 4), (250, 8)]),
    st.booleans(),
)
def test_the_fast_mapper_reports_what_the_plain_one_does(
    circles: list[tuple[float, float, float]],
    seed: int,
    shape: tuple[int, int],
    wall: bool,
) -> None:
    if wall:  # a row of touching boulders: a wall to cut into pieces
        circles = [*circles, *[(12.0, -4.0 + 0.6 * k, 0.35) for k in range(12)]]
    rng = np.random.default_rng(seed)
    fast, plain = BoulderMapper(kernel="rust"), BoulderMapper(kernel="numpy")
    for k in range(14):
        pose = (0.2 * k, 0.15 * math.sin(k / 3), 0.1 * math.sin(k / 4))
        pan = float(rng.uniform(-0.4, 0.4))
        points = stereo(circles, pose, pan, rng, *shape)
        assert fast.add_frame(points, pose, pan) == plain.add_frame(points, pose, pan)
        assert fast.points == plain.points and fast.forgotten == plain.forgotten
        got, want = fast.boulders(), plain.boulders()
        assert [b.name for b in got] == [b.name for b in want], k
        for g, w in zip(got, want, strict=True):
            assert agree(g.x, w.x) and agree(g.y, w.y) and agree(g.radius, w.radius), (g, w)
        assert fast.belief() == plain.belief()
        margins, expected = fast.margins(), plain.margins()
        assert margins.keys() == expected.keys()
        assert all(abs(margins[n] - expected[n]) <= 1e-5 for n in margins), (margins, expected)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.floats(-20.0, 20.0),
    st.floats(-20.0, 20.0),
    st.floats(0.1, 3.0),
    st.floats(0.2, math.pi),  # how much of the circle the points cover
    st.integers(3, 400),
    st.floats(0.0, 0.1),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_a_circle_fit_agrees_with_the_reference(
    cx: float,
    cy: float,
    r: float,
    half_arc: float,
    n: int,
    noise: float,
    with_views: bool,
    seed: int,
) -> None:
    rng = np.random.default_rng(seed)
    facing = rng.uniform(-math.pi, math.pi)
    a = facing + rng.uniform(-half_arc, half_arc, n)
    radial = r + rng.normal(0.0, noise, n)
    xy = np.column_stack([cx + radial * np.cos(a), cy + radial * np.sin(a)])
    weights = rng.uniform(0.5, 2.0, n)
    views = None
    if with_views:
        distance = rng.uniform(3.0, 12.0)
        eye = (cx + distance * math.cos(facing), cy + distance * math.sin(facing))
        views = np.tile(eye, (n, 1)) + rng.normal(0.0, 0.3, (n, 2))
    want = fit_circle(xy, weights, views, min_radius=0.05, max_radius=5.0)
    got = _core.vision_fit_circle(xy, weights, views, min_radius=0.05, max_radius=5.0)
    assert all(agree(g, w) for g, w in zip(got, want, strict=True)), (got, want)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 300), st.floats(0.1, 2.0), st.integers(0, 2**32 - 1))
def test_clusters_are_the_reference_clusters_exactly(n: int, cell: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-8.0, 8.0, (n, 2))
    want = grid_clusters(xy, cell)
    got = _core.vision_clusters(xy, cell)
    assert [list(g) for g in got] == [list(w) for w in want]


def test_bad_kernel_input_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="no_points"):
        _core.vision_fit_circle(np.empty((0, 2)))
    with pytest.raises(ValueError, match="weights has 1 entries for 2 points"):
        _core.vision_fit_circle(np.zeros((2, 2)), np.ones(1))
    with pytest.raises(ValueError, match=r"xy must be \(n, 2\)"):
        _core.vision_clusters(np.zeros((4, 3)), 0.4)
    with pytest.raises(ValueError, match="kernel must be"):
        BoulderMapper(kernel="fortran")  # type: ignore[arg-type]


@settings(max_examples=20, deadline=None, derandomize=True)
@given(scenes, st.integers(0, 2**32 - 1), st.sampled_from(["rust", "numpy"]))
def test_regrouping_only_what_a_frame_reaches_gives_the_whole_grouping(
    circles: list[tuple[float, float, float]], seed: int, kernel: str
) -> None:
    # A drive out and back past the boulders, a small bound and a short patience, so that
    # frames add to clusters, rescans and the bound take points from them and drop them.
    rng = np.random.default_rng(seed)
    mapper = BoulderMapper(kernel=kernel, cluster_points=40, patience=3, regroup_below=0)  # type: ignore[arg-type]
    for k in range(24):
        forth = k if k < 12 else 23 - k
        pose = (0.25 * forth, 0.3 * math.sin(k / 3), 0.2 * math.sin(k / 4))  # short of any boulder
        pan = float(rng.uniform(-0.5, 0.5))
        mapper.add_frame(stereo(circles, pose, pan, rng, 48, 4), pose, pan)
        mapper.boulders()
        got = mapper._groups()
        want = grid_clusters(mapper._xy, mapper.cell)
        assert [g.tolist() for g, _, _ in got] == [w.tolist() for w in want], k
        for (_, seen, newest), members in zip(got, want, strict=True):
            frames = mapper._frame[members]
            assert seen == len(np.unique(frames)) and newest == int(frames.max())


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(st.integers(1, 6), st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 3)),
        max_size=8,
    ),
    st.floats(0, 2),
)
def test_the_kept_fact_texts_are_the_facts_boulder_facts_writes(
    rows: list[tuple[int, float, float, float]], margin: float
) -> None:
    write = _FactWriter()
    for turn in range(3):  # the same boulders again, and moved: kept texts must not go stale
        boulders = list({f"b{n}": Boulder(f"b{n}", x + turn, y, r) for n, x, y, r in rows}.values())
        margins = {b.name: margin * turn for b in boulders[::2]}
        assert write(boulders, margins) == tuple(boulder_facts(boulders, margins=margins))
