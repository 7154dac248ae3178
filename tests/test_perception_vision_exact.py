"""The vision mapper's Rust path against its NumPy reference with the same circle fit: every
step but the fit (grouping, the bound, rescans, silhouette cuts, wall pieces, margins) is done
in core_rs/nav on the Rust path, and each must give what the NumPy code gives to the last bit,
so that the facts vision posts are the same byte for byte (the fits alone differ between the
two kernels, to about 1e-6 m: tests/test_perception_vision_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_perception_vision_kernels import stereo

from atlantis import _core
from atlantis.deliberative.vision import BoulderMapper, boulder_facts


class ReferenceWithRustFit(BoulderMapper):
    """The NumPy reference mapper, but fitting its circles with the Rust fit: what the Rust
    path must match exactly."""

    def _fit(
        self, xy: np.ndarray, view: np.ndarray, sigma: np.ndarray
    ) -> tuple[float, float, float] | None:
        return self._rust_fit(xy, view, sigma)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(st.floats(5.0, 16.0), st.floats(-5.0, 5.0), st.floats(0.2, 1.2)),
        min_size=1,
        max_size=7,
    ),
    st.integers(0, 2**32 - 1),
    st.sampled_from([(48, 4), (250, 8)]),
    st.booleans(),
    st.sampled_from([64, 1024]),
)
def test_the_rust_path_posts_the_references_facts_byte_for_byte(
    circles: list[tuple[float, float, float]],
    seed: int,
    shape: tuple[int, int],
    wall: bool,
    cluster_points: int,
) -> None:
    if wall:  # a row of touching boulders, cut into wall pieces, one in front of another
        circles = [*circles, *[(12.0, -4.0 + 0.6 * k, 0.35) for k in range(12)]]
    rng = np.random.default_rng(seed)
    settings_ = {"cluster_points": cluster_points, "fit_points": min(cluster_points, 1024)}
    fast = BoulderMapper(kernel="rust", **settings_)  # type: ignore[arg-type]
    reference = ReferenceWithRustFit(kernel="numpy", **settings_)  # type: ignore[arg-type]
    for k in range(16):
        # Out and back, turning, the head panning: rescans, cuts by the view and occlusions.
        forth = k if k < 9 else 17 - k
        pose = (0.4 * forth, 0.3 * math.sin(k / 3), 0.15 * math.sin(k / 4))
        pan = float(rng.uniform(-0.4, 0.4))
        points = stereo(circles, pose, pan, rng, *shape)
        assert fast.add_frame(points, pose, pan) == reference.add_frame(points, pose, pan)
        assert fast.forgotten == reference.forgotten, k
        for name in ("_xy", "_view", "_sigma", "_frame", "_seq", "_edge"):
            assert np.array_equal(getattr(fast, name), getattr(reference, name)), (k, name)
        got, want = fast.boulders(), reference.boulders()
        assert got == want, k
        assert fast.margins() == reference.margins(), k
        assert boulder_facts(got, margins=fast.margins()) == boulder_facts(
            want, margins=reference.margins()
        )


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(3, 300),
    st.booleans(),
    st.floats(0.0, 2.0),
    st.sampled_from([1.0, 1.5, 2.0]),
)
def test_the_rust_margin_is_the_numpy_margin_to_the_last_bit(
    seed: int, n: int, piece: bool, cut_reach: float, depth_ratio: float
) -> None:
    from atlantis.deliberative.vision import boulder_margin

    rng = np.random.default_rng(seed)
    xy = rng.normal(5.0, 1.0, (n, 2))
    view = rng.normal(0.0, 0.5, (n, 2))
    sigma = rng.uniform(0.01, 0.5, n)
    edge = rng.random(n) < 0.3
    frame = rng.integers(0, 6, n).astype(np.int64)
    part = np.sort(rng.choice(n, size=max(1, n // 2), replace=False)).astype(np.int64)
    circle = (float(rng.normal(5.0, 0.3)), float(rng.normal(5.0, 0.3)), float(rng.uniform(0.1, 2)))
    wall_length = 2.0 * cut_reach if cut_reach > 0 else 3.0
    cluster = np.arange(n, dtype=np.int64) if piece else None
    mates = None
    if cluster is not None:
        off = np.hypot(xy[:, 0] - circle[0], xy[:, 1] - circle[1])
        mates = xy[off <= wall_length]
    want = boulder_margin(
        xy[part],
        view[part],
        sigma[part],
        edge[part],
        frame[part],
        circle,
        column=math.radians(30.0 / 48),
        cut_reach=cut_reach,
        mates=mates,
        depth_ratio=depth_ratio,
    )
    got = _core.vision_margin(
        xy,
        view,
        sigma,
        edge,
        frame,
        part,
        circle,
        cluster,
        column=math.radians(30.0 / 48),
        cut_reach=cut_reach,
        wall_length=wall_length,
        depth_ratio=depth_ratio,
    )
    assert got == want
