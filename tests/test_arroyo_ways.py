"""The ways the Arroyo's robot takes when a goal lies beyond what it has seen (Gat 1991, 5.3.3
and 5.3.6): the grid planner's unscanned ground may cost more, so that a gap in a line of
shrubs nobody has looked at is not taken for a way; a goal blocked with every other goal
blocked too is tried again in turn. Small scenes."""

from __future__ import annotations

import itertools
import math

import pytest

from atlantis._core import NavigationError, grid_path


def test_with_every_goal_left_blocked_the_one_blocked_longest_ago_is_tried_again() -> None:
    from atlantis.navigation.goals import GoalSelector

    # C is the nearer: before, blocking both sent the robot back to C every time.
    selector = GoalSelector({"A": (20.0, 0.0), "C": (-10.0, 0.0)})
    assert selector.update((0.0, 0.0), []).goal == "C"
    assert selector.block("C", (0.0, 0.0), []).other == "A"
    assert selector.block("A", (0.0, 0.0), []).other == "C"
    assert selector.block("C", (0.0, 0.0), []).other == "A"
    assert selector.update((0.0, 0.0), []).goal == "A"
    assert selector.block("A", (0.0, 0.0), []).other == "C"
    # Reaching a goal clears the record; the other is chosen, blocked or not.
    assert selector.update((-10.0, 0.0), []).kind == "reached"
    assert selector.update((-10.0, 0.0), []).goal == "A"


def test_the_grid_planner_keeps_to_scanned_ground_when_unscanned_ground_costs_more() -> None:
    # A line of shrubs across x = 0 with a gap at y = 0..2 in ground nobody has scanned.
    shrubs = [(0.0, float(k), 0.5) for k in range(-8, 9) if k not in (0, 1)]
    bounds = (-12.0, -12.0, 12.0, 12.0)
    known = [(i, j) for i in range(-12, 12) for j in range(-12, 12)]
    known = [(i, j) for i, j in known if not (-3 <= i < 3 and -2 <= j < 4)]

    def crosses_gap(path: list[tuple[float, float]]) -> bool:
        for (ax, ay), (bx, by) in itertools.pairwise(path):
            if (ax < 0.0) != (bx < 0.0):
                t = -ax / (bx - ax)
                if abs(ay + t * (by - ay)) < 3.0:
                    return True
        return False

    kw = {"clearance": 0.5, "margin": 0.2}
    through = grid_path((-5.0, 1.0), (5.0, 1.0), shrubs, bounds, **kw)
    assert crosses_gap(through)
    assert grid_path((-5.0, 1.0), (5.0, 1.0), shrubs, bounds, known=known, **kw) == through
    round_ = grid_path((-5.0, 1.0), (5.0, 1.0), shrubs, bounds, known=known, unknown_cost=4.0, **kw)
    assert not crosses_gap(round_) and max(abs(y) for _, y in round_) > 8.0
    assert math.dist(round_[0], (-5.0, 1.0)) == 0.0 and round_[-1] == (5.0, 1.0)
    with pytest.raises(NavigationError) as err:
        grid_path((-5.0, 1.0), (5.0, 1.0), shrubs, bounds, known=known, unknown_cost=0.5)
    assert err.value.code == "not_positive" and "unknown ground" in str(err.value)
