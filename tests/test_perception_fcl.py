"""The python-fcl map (atlantis.navigation.fcl_map) over many checks on one map: its boxes and
sweep managers are reused from check to check, so a check must never see where an earlier,
longer or shorter, path left them; and boulders are spheres standing for circles, which must
give the answers of exact 2-D geometry, touching or inside the footprint alike.
"""

from __future__ import annotations

import math

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from atlantis.navigation import BoulderMap

LENGTH, WIDTH, MARGIN = 3.0, 1.5, 0.1

Pose = tuple[float, float, float]


def box_distance(pose: Pose, cx: float, cy: float) -> float:
    """Exact: the distance from the footprint's box at ``pose`` to the point (cx, cy)."""
    x, y, h = pose
    lx = math.cos(h) * (cx - x) + math.sin(h) * (cy - y)
    ly = -math.sin(h) * (cx - x) + math.cos(h) * (cy - y)
    return math.hypot(max(abs(lx) - LENGTH / 2, 0.0), max(abs(ly) - WIDTH / 2, 0.0))


def exact_first_hit(poses: list[Pose], boulders: list[tuple[float, float, float]]) -> int | None:
    for i, p in enumerate(poses):
        if any(box_distance(p, x, y) < r + MARGIN for x, y, r in boulders):
            return i
    return None


coordinate = st.floats(-12.0, 12.0, allow_nan=False)
poses = st.lists(
    st.tuples(coordinate, coordinate, st.floats(-math.pi, math.pi)), min_size=1, max_size=12
)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.lists(st.tuples(coordinate, coordinate, st.floats(0.05, 2.0)), min_size=1, max_size=40),
    st.lists(poses, min_size=2, max_size=6),
)
def test_checks_in_a_row_on_one_map_answer_as_exact_geometry(
    boulders: list[tuple[float, float, float]], paths: list[list[Pose]]
) -> None:
    for path in paths:
        gaps = [box_distance(p, x, y) - (r + MARGIN) for p in path for x, y, r in boulders]
        assume(all(abs(g) > 1e-6 for g in gaps))  # a micrometre's touch is FCL's tolerance
    fmap = BoulderMap(LENGTH, WIDTH, margin=MARGIN, max_poses=12)
    fmap.replace(boulders)
    for path in paths:
        want = exact_first_hit(path, boulders)
        assert fmap.collides(path) == (want is not None)
        assert fmap.first_hit(path) == want


def test_a_boulder_wholly_under_the_footprint_is_a_collision() -> None:
    fmap = BoulderMap(LENGTH, WIDTH, margin=0.0)
    fmap.replace([(10.0, 5.0, 0.05)])
    assert fmap.first_hit([(0.0, 0.0, 0.0), (10.2, 5.1, 0.7)]) == 1
    assert not fmap.collides([(0.0, 0.0, 0.0), (10.0, 7.0, 0.0)])
