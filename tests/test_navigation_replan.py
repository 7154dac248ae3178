"""The navigator does not search the grid again where the answer cannot change
(atlantis/navigation/navigator.py, ``goal_slack`` and ``blocked_replan_move``): a goal that
creeps (a chased martian) keeps its recovery path, and a tactical check that finds nothing
clear replans only once the robot has moved or the map has changed. Rocks and martians seed 2
searched the grid every update for minutes at a time. Small scenes on a face of dicts."""

from __future__ import annotations

import itertools
import math

import pytest
from test_navigation import Face

from atlantis.facts import FactBase
from atlantis.navigation import Navigator, NavigatorConfig


def _wall(db: FactBase) -> None:
    """A wall across the way east, from y = -6 to 6 at x = 8: the way round is a path."""
    for k in range(16):
        db.assert_fact(f"(boulder w{k} 8.0 {-6.0 + k * 0.8:.1f} 0.6)", time=0.0, lifetime=None)


def _paths(posted: list[str]) -> int:
    return sum(f.startswith("(recovery-path ") for f in posted)


def _chase(config: NavigatorConfig, steps: int, creep: float) -> tuple[Navigator, list[str]]:
    """A robot with a recovery path round the wall whose goal moves ``creep`` m north an
    update for ``steps`` updates: the navigator and what it posted meanwhile."""
    face = Face()
    nav = Navigator(face, config)
    db = FactBase()
    _wall(db)
    nav.start(0.0)
    nav.replan = True
    nav.update(0.5, db)
    assert nav.recovery is not None
    posted: list[str] = []
    for k in range(1, steps + 1):
        face.channels["goal-y"] = k * creep
        posted += nav.update(0.5 + 0.5 * k, db).asserts
    return nav, posted


def test_a_goal_that_creeps_keeps_its_path_with_the_end_moved_to_it() -> None:
    nav, posted = _chase(NavigatorConfig(goal_slack=1.0), 30, 0.03)
    assert _paths(posted) == 0
    assert nav.recovery is not None and nav.recovery[-1] == nav.recovery_goal
    assert nav.recovery_goal == pytest.approx((20.0, 0.9))
    # Beyond the slack from where the path was planned for: planned again, once.
    nav.face.channels["goal-y"] = 1.2  # type: ignore[attr-defined]
    assert _paths(nav.update(20.0, FactBase()).asserts + nav.update(20.5, FactBase()).asserts)
    # Without the slack, every update searches again.
    _off, every = _chase(NavigatorConfig(), 30, 0.03)
    assert _paths(every) == 30


def _hemmed_in(config: NavigatorConfig) -> tuple[Face, Navigator, FactBase]:
    """A robot with boulders ahead and close on both sides: no checked motion."""
    face = Face()
    nav = Navigator(face, config)
    db = FactBase()
    for name, x, y in (("f", 2.4, 0.0), ("l", 0.6, 1.55), ("r", 0.6, -1.55)):
        db.assert_fact(f"(boulder {name} {x} {y} 0.6)", time=0.0, lifetime=None)
    db.assert_fact("(boulder l2 -0.6 1.55 0.6)", time=0.0, lifetime=None)
    db.assert_fact("(boulder r2 -0.6 -1.55 0.6)", time=0.0, lifetime=None)
    nav.start(0.0)
    return face, nav, db


def test_with_nothing_clear_it_replans_only_once_it_has_moved_or_the_map_changed() -> None:
    face, nav, db = _hemmed_in(NavigatorConfig(blocked_replan_move=0.5))
    posted: list[str] = []
    t = 0.5
    for _ in range(20):
        posted += nav.update(t, db).asserts
        t += 0.5
    assert sum(f.startswith("(nav-blocked ") for f in posted) == 20
    assert _paths(posted) == 1
    # Crept 0.3 m: the same path still.
    face.sensors["_odo_x"] = 0.3
    posted = nav.update(t, db).asserts + nav.update(t + 0.5, db).asserts
    assert _paths(posted) == 0
    # 0.5 m from where it was planned: planned again.
    face.sensors["_odo_x"] = 0.5
    posted = nav.update(t + 1.0, db).asserts + nav.update(t + 1.5, db).asserts
    assert _paths(posted) == 1
    # A boulder vision reports changes the map: planned again where it stands.
    db.assert_fact("(boulder n -3.0 3.0 0.5)", time=t, lifetime=None)
    posted = nav.update(t + 2.0, db).asserts + nav.update(t + 2.5, db).asserts
    assert _paths(posted) == 1
    # Without the rule, every update that finds nothing clear searches again.
    _face, off, db_off = _hemmed_in(NavigatorConfig())
    every: list[str] = []
    for k in range(20):
        every += off.update(0.5 + 0.5 * k, db_off).asserts
    assert _paths(every) >= 19
    assert math.isfinite(nav.progress_best)


def _driving_on_from_a_lasting_touch(config: NavigatorConfig) -> list[str]:
    """A touch behind reported, the primitive restarted 20 s later with the bumper still on,
    a boulder so near ahead that the drive on is not committed to, and the first 4 s of
    driving on: what it posted (rocks and martians seed 16 at 17,761.5 s)."""
    face = Face()
    nav = Navigator(face, config)
    db = FactBase()
    db.assert_fact("(boulder near 2.2 0.0 0.3)", time=0.0, lifetime=None)
    nav.start(0.0)
    face.sensors["_bump_rear"] = 1.0
    nav.update(0.5, db)
    face.channels["nav-status"] = 0.0
    nav.start(21.0)
    posted = nav.update(21.5, db).asserts
    assert nav.commit is None and nav.manoeuvre is None
    for k in range(1, 9):
        face.sensors["_odo_x"] = 0.015 * k
        posted += nav.update(21.5 + 0.5 * k, db).asserts
    return posted


def test_with_away_repeat_a_touch_behind_it_drives_on_from_is_reported_again() -> None:
    posted = _driving_on_from_a_lasting_touch(NavigatorConfig(away_repeat=True))
    contacts = [f for f in posted if f.startswith("(nav-contact")]
    assert len(contacts) == 1 and contacts[0].startswith("(nav-contact 2 rear")
    assert contacts[0].endswith(" 23.500)")  # away_quiet (2.5 s) after the restart
    # Without away_repeat, once only.
    posted = _driving_on_from_a_lasting_touch(NavigatorConfig())
    assert not any(f.startswith("(nav-contact") for f in posted)


def test_grid_paths_stay_inside_the_world_it_is_told_of() -> None:
    # Rocks and martians seed 20: the way home was planned outside the world's corner, where
    # nothing is believed, and the robot followed it until the tank ran dry.
    from atlantis._core import NavigationError

    db = FactBase()
    _wall(db)
    free = Navigator(Face())
    wall = free.obstacles(db)
    around = free.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), wall)
    assert max(abs(y) for _x, y in around) > 6.0
    # The world 9 m either side of the way: round the wall's end, 1 m (the planner's
    # clearance) inside the edge.
    told = Navigator(Face(), NavigatorConfig(world_bounds=(-5.0, -9.0, 30.0, 9.0)))
    inside = told.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), wall)
    assert all(abs(y) <= 8.0 + 1e-9 and -4.0 - 1e-9 <= x <= 29.0 + 1e-9 for x, y in inside)
    # The wall from edge to edge: no way at all, rather than one outside the world.
    shut = Navigator(Face(), NavigatorConfig(world_bounds=(-5.0, -5.0, 30.0, 5.0)))
    with pytest.raises(NavigationError):
        shut.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), wall)


def test_grid_paths_stay_inside_the_world_where_the_odometry_finds_it() -> None:
    # Rocks and martians seed 2: the told bounds, in a frame the odometry had drifted from,
    # shut the apron between the clutter and the wall; the situation posts them moved.
    db = FactBase()
    _wall(db)
    nav = Navigator(Face(), NavigatorConfig(world_bounds=(-5.0, -5.0, 30.0, 5.0)))
    nav.update(0.5, db)
    from atlantis._core import NavigationError

    with pytest.raises(NavigationError):
        nav.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), nav.obstacles(db))
    db.assert_fact("(world-bounds -5.0 -9.0 30.0 9.0)", time=1.0, lifetime=None)
    nav.update(1.0, db)
    inside = nav.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), nav.obstacles(db))
    assert max(abs(y) for _x, y in inside) > 6.0
    assert all(abs(y) <= 8.0 + 1e-9 for _x, y in inside)
    # Without world_bounds the fact is not read: the navigator's box is its own.
    free = Navigator(Face())
    free.update(1.0, db)
    assert free.world_seen is None


def test_tilted_alone_on_a_rock_it_marks_the_rock_not_the_way_ahead() -> None:
    # Rocks and martians seeds 3 and 6: each tilt on the rock at the west apron's mouth left
    # a mark under the body and, when the primitive stopped, one 2.35 m ahead where nothing
    # was felt; the two shut the gap and the way home went round the clutter, past the tank.
    for rule, marks in ((False, 1), (True, 2)):
        face = Face(_pitch=0.2)
        nav = Navigator(face, NavigatorConfig(mark_ahead_of_rock=rule))
        db = FactBase()
        nav.start(0.0)
        nav.update(0.5, db)  # the tilt, reported: the rock marked under the body
        assert len(nav.marks) == 1 and math.hypot(nav.marks[0].x, nav.marks[0].y) < 1.0
        nav.stop()
        assert len(nav.marks) == marks
        if rule:
            # The old way: the second mark lies ahead, beyond the footprint's front.
            assert nav.marks[1].x == pytest.approx(3.0 / 2 + 0.8 + 0.05) and nav.marks[1].y == 0.0


def test_tilted_on_a_rock_with_a_touch_behind_it_backs_at_full_lock_each_side_in_turn() -> None:
    # Rocks and martians seed 2 (10,637.5 s): a retrace off a rock met what was behind it;
    # restarted, the robot drove on from the touch behind, which HALT holds while it is
    # tilted, and it stood so 3,800 s.
    face = Face(_pitch=0.2, _bump_rear=1.0)
    nav = Navigator(face, NavigatorConfig(pinned_arc=True))
    db = FactBase()
    nav.start(0.0)
    nav.update(0.5, db)  # the touch and the tilt, reported
    face.channels["nav-status"] = 0.0
    nav.start(21.0)
    arcs = []
    for k in range(1, 260):
        for f in nav.update(21.0 + 0.5 * k, db).asserts:
            if f.startswith("(nav-manoeuvre pinned-arc "):
                _, _, curvature, at = f.strip("()").split()
                arcs.append((float(curvature), float(at)))
        assert "back-up" in face.enabled or nav.manoeuvre is None
    # Pressed against what is behind it, it does not move: a minute each, side after side.
    assert [k for k, _ in arcs] == [0.333, -0.333, 0.333]
    assert [b - a for (_, a), (_, b) in itertools.pairwise(arcs)] == [60.5, 60.5]
    # Without the rule it drives on, which HALT holds.
    face = Face(_pitch=0.2, _bump_rear=1.0)
    off = Navigator(face)
    off.start(0.0)
    off.update(0.5, db)
    face.channels["nav-status"] = 0.0
    off.start(21.0)
    assert off.update(21.5, db).manoeuvre == "forward" and "back-up" not in face.enabled


def _gapped_wall(db: FactBase) -> None:
    """A wall across the way east, from y = -9.7 to 9.7 at x = 8, with a 2.6 m gap at its
    middle: wide enough for the grid planner's clearance (1 m either side), not for 1.5 m."""
    for k in range(10):
        for side in (-1, 1):
            y = side * (1.9 + 0.8 * k)
            db.assert_fact(f"(boulder w{side}{k} 8.0 {y:.1f} 0.6)", time=0.0, lifetime=None)


def test_a_goal_reported_blocked_is_sought_next_by_a_way_with_wider_gaps() -> None:
    # Rocks and martians (d4139c9's tree) seeds 6 and 7: the way home from the green quarry
    # went through a gap that fits the grid's clearance but not the gradient's, and after each
    # report of home blocked (900 s without progress) the same path was planned again.
    for widen in (0.5, 0.0):
        db = FactBase()
        _gapped_wall(db)
        nav = Navigator(Face(), NavigatorConfig(blocked_widen=widen))
        through = nav.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), nav.obstacles(db))
        assert max(abs(y) for _x, y in through) < 2.0  # the gap
        nav.start(0.0)
        reported = [
            f
            for k in range(1, 1900)
            for f in nav.update(0.5 * k, db).asserts
            if f.startswith("(nav-goal-blocked")
        ]
        assert len(reported) == 1  # the robot stood still (the face does not move)
        again = nav.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), nav.obstacles(db))
        assert (max(abs(y) for _x, y in again) > 9.0) == (widen > 0.0)
        # Another goal is sought as before.
        other = nav.plan_recovery((0.0, 0.0, 0.0), (20.0, 1.5), nav.obstacles(db))
        assert max(abs(y) for _x, y in other) < 2.0
