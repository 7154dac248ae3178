"""The Mars generator's one-search reachability check against the binary search of flood fills
it replaced (issue 17): same culprit for every set of boulders, so the same worlds."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.sim import mars


def _flood_connected(
    grid: mars._Grid,
    footprints: list[mars.Footprint],
    start: tuple[int, int],
    goals: list[tuple[int, int]],
) -> bool:
    """The flood fill the generator used before: dilate from the start until nothing grows."""
    blocked = grid.walls.copy()
    for rows, cols, mask in footprints:
        blocked[rows, cols] |= mask
    free = ~blocked
    free[start] = True
    reach = np.zeros_like(free)
    reach[start] = True
    while True:
        grown = reach.copy()
        grown[1:, :] |= reach[:-1, :]
        grown[:-1, :] |= reach[1:, :]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if all(grown[g] for g in goals):
            return True
        if np.array_equal(grown, reach):
            return False
        reach = grown


def _binary_search_culprit(
    grid: mars._Grid,
    footprints: list[mars.Footprint],
    start: tuple[int, int],
    goals: list[tuple[int, int]],
) -> int | None:
    if _flood_connected(grid, footprints, start, goals):
        return None
    low, high = 0, len(footprints)
    while high - low > 1:
        middle = (low + high) // 2
        if _flood_connected(grid, footprints[:middle], start, goals):
            low = middle
        else:
            high = middle
    return high - 1


discs = st.lists(
    st.tuples(st.floats(-9.0, 9.0), st.floats(-9.0, 9.0), st.floats(0.2, 3.0), st.booleans()),
    max_size=25,
)


# Goals off the wall band (the outer metre), as the generator's quarries always are: a goal in it
# is cut off by no boulder at all, which the old search could not name either.
goals = st.lists(st.tuples(st.floats(-8.5, 8.5), st.floats(-8.5, 8.5)), min_size=1, max_size=4)


@settings(max_examples=100, deadline=None)
@given(discs, goals)
def test_the_widest_path_cut_names_the_binary_searchs_culprit(
    shapes: list[tuple[float, float, float, bool]], goal_points: list[tuple[float, float]]
) -> None:
    grid = mars._Grid((-10.0, -10.0, 10.0, 10.0), 0.5)
    boulders = []
    for x, y, r, square in shapes:
        if square:
            corners = ((x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r))
            boulders.append(mars._Boulder(center=(x, y), radius=r * 1.5, points=corners))
        else:
            boulders.append(mars._Boulder(center=(x, y), radius=r))
    footprints = [grid.footprint(b, mars.ROBOT_CLEARANCE) for b in boulders]
    start = grid.cell((-8.5, 8.5))
    goals = [grid.cell(p) for p in goal_points]
    expected = _binary_search_culprit(grid, footprints, start, goals)
    assert grid.cut(footprints, start, goals) == expected
    assert grid.connected(footprints, start, goals) == (expected is None)


def test_a_wall_of_boulders_is_cut_at_the_boulder_that_closes_it() -> None:
    grid = mars._Grid((-10.0, -10.0, 10.0, 10.0), 0.5)
    # A column of discs across the world at x = 0 leaves a 2 m gap at the top; the last closes it.
    wall = [mars._Boulder(center=(0.0, y), radius=1.0) for y in range(-9, 7, 2)]
    wall.append(mars._Boulder(center=(0.0, 8.0), radius=1.0))
    footprints = [grid.footprint(b, mars.ROBOT_CLEARANCE) for b in wall]
    start, goal = grid.cell((-8.0, 0.0)), grid.cell((8.0, 0.0))
    assert grid.cut(footprints[:-1], start, [goal]) is None
    assert grid.cut(footprints, start, [goal]) == len(wall) - 1


def test_the_generator_gives_the_same_text_for_the_same_seed() -> None:
    assert mars.generate_mars(5, obstacles=300) == mars.generate_mars(5, obstacles=300)
