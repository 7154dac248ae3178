"""The navigator never boxes itself in and keeps clear of boulders it has touched
(atlantis/navigation/navigator.py, goals.py): no progress to the goal escalates to a recovery
path, then forgetting the older marks, then the goal reported blocked, which the goal choice
sets aside; a contact with a believed boulder grows that belief; after a contact ahead the
robot backs away the way it came before it turns. Small scenes on a face of dicts."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from test_navigation import Face

from atlantis.facts import FactBase
from atlantis.navigation import Navigator, NavigatorConfig
from atlantis.navigation.beliefs import Boulder
from atlantis.navigation.goals import GoalProcess, GoalSelector
from atlantis.navigation.navigator import RETRACE, Update


def drive_in_place(nav: Navigator, db: FactBase, start: float, end: float) -> list[str]:
    """Update every half second from ``start`` to ``end`` with the robot not moving; every
    fact the navigator posted."""
    posted: list[str] = []
    t = start
    while t <= end + 1e-9:
        posted += nav.update(t, db).asserts
        t += 0.5
    return posted


def test_no_progress_escalates_to_a_recovery_path_then_forgetting_then_blocked() -> None:
    face = Face()
    nav = Navigator(face)
    nav.marks = [Boulder("bump1", -5.0, 5.0, 0.8, True), Boulder("bump2", -5.0, -5.0, 0.8, True)]
    nav.newest_marks = 1
    db = FactBase()
    nav.start(0.0)
    posted = drive_in_place(nav, db, 0.5, 299.0)
    assert not any(f.startswith("(nav-no-progress") for f in posted)
    posted = drive_in_place(nav, db, 299.5, 301.0)
    assert any(f.startswith("(nav-no-progress 1 ") for f in posted)
    assert any(f.startswith("(recovery-path ") for f in posted)
    posted = drive_in_place(nav, db, 301.5, 601.0)
    assert any(f.startswith("(nav-no-progress 2 ") for f in posted)
    assert "(nav-forgot-marks 1)" in posted and [m.name for m in nav.marks] == ["bump2"]
    assert face.channels.get("nav-status", 0.0) != Navigator.STATUS_BLOCKED
    posted = drive_in_place(nav, db, 601.5, 901.0)
    assert "(nav-goal-blocked 20.000 0.000 900.500)" in posted
    assert face.channels["nav-status"] == Navigator.STATUS_BLOCKED
    # The verdict stands until the primitive restarts; then as long again before the next.
    assert nav.update(901.5, db).manoeuvre == "held"
    face.channels["nav-status"] = 0.0
    nav.start(902.0)
    posted = drive_in_place(nav, db, 902.0, 1700.0)
    assert not any(f.startswith("(nav-goal-blocked") for f in posted)


def test_progress_to_the_goal_or_a_new_goal_is_not_blocked() -> None:
    face = Face()
    nav = Navigator(face, NavigatorConfig(progress_time=60.0))
    db = FactBase()
    nav.start(0.0)
    posted: list[str] = []
    # A metre nearer every 50 s: slow, but progress.
    for k in range(1, 600):
        face.sensors["_odo_x"] = k * 0.02
        posted += nav.update(k * 0.5, db).asserts
    assert not any(f.startswith("(nav-no-progress") for f in posted)
    # Standing still, but the goal changes before the time is up: a new goal, a new count.
    for k in range(600, 1200):
        if k % 100 == 0:
            face.channels["goal-y"] = float(k)
        posted += nav.update(k * 0.5, db).asserts
    assert not any(f.startswith("(nav-no-progress") for f in posted)


def test_time_with_the_process_stopped_is_not_counted() -> None:
    nav = Navigator(Face(), NavigatorConfig(progress_time=60.0))
    db = FactBase()
    nav.start(0.0)
    posted = drive_in_place(nav, db, 0.5, 50.0)
    # An hour with the navigator stopped (the robot at a quarry, say), then ten seconds more.
    nav.stop()
    nav.start(3650.0)
    posted += drive_in_place(nav, db, 3650.0, 3659.0)
    assert not any(f.startswith("(nav-no-progress") for f in posted)
    assert any(f.startswith("(nav-no-progress 1 ") for f in drive_in_place(nav, db, 3659.5, 3662))


def test_a_blocked_goal_is_set_aside_for_another_and_tried_again_later() -> None:
    goals = {"A": (20.0, 0.0), "B": (0.0, 10.0), "C": (-20.0, 0.0)}
    selector = GoalSelector(goals)
    assert selector.update((0.0, 0.0), []).goal == "B"
    assert selector.update((0.0, 9.0), []).kind == "reached"
    first = selector.update((0.0, 9.0), [])
    assert first.kind == "chosen"
    other = "C" if first.goal == "A" else "A"
    decision = selector.block(str(first.goal), (0.0, 9.0), [])
    assert (decision.kind, decision.goal, decision.other) == ("blocked", first.goal, other)
    # Kept aside however easy it looks, until another goal is reached.
    assert selector.update((0.0, 9.0), []).goal == other
    target = goals[other]
    assert selector.update(target, []).kind == "reached"
    assert selector.update(target, []).goal == first.goal
    # Every goal left blocked: nothing else to try, so it tries the blocked one again.
    selector.block(str(first.goal), target, [])
    assert selector.current == first.goal


class GoalFace:
    def __init__(self) -> None:
        self.sensors = {"_odo_x": 0.0, "_odo_y": 0.0}
        self.channels: dict[str, float] = {}

    def sensor(self, interface: str) -> float:
        return self.sensors[interface]

    def set_parameter(self, name: str, value: float) -> None:
        self.channels[name] = value


def test_the_goal_process_reads_the_navigators_report() -> None:
    face = GoalFace()
    db = FactBase()
    process = GoalProcess(GoalSelector({"A": (20.0, 0.0), "C": (-25.0, 0.0)}), face, db)
    posts, _ = process.update()
    assert "(goal-chosen A)" in posts[0].asserts and face.channels["goal-x"] == 20.0
    # A report for a place that is not the current goal changes nothing.
    db.assert_fact("(nav-goal-blocked -25.000 0.000 10.000)", time=10.0, lifetime=None)
    posts, _ = process.update()
    assert not posts and process.selector.current == "A"
    db.assert_fact("(nav-goal-blocked 20.000 0.000 900.500)", time=900.5, lifetime=None)
    posts, _ = process.update()
    assert posts[0].asserts == ("(goal-blocked A)", "(goal-chosen C)")
    assert face.channels["goal-x"] == -25.0
    # The same report is acted on once.
    posts, _ = process.update()
    assert not posts and process.selector.current == "C"


def test_touching_a_believed_boulder_grows_it_and_the_robot_backs_the_way_it_came() -> None:
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    db.assert_fact("(boulder b2 -6.0 4.0 0.5)", time=0.0, lifetime=None)
    nav.start(0.0)
    # It came along an arc to the left, of 6 m radius, to the origin, heading east.
    k = 1.0 / 6.0
    t = 0.0
    for s in [x * 0.25 for x in range(-12, 1)]:
        heading = s * k
        face.sensors.update(
            {
                "_odo_x": math.sin(heading) / k,
                "_odo_y": (1.0 - math.cos(heading)) / k,
                "_odo_heading": heading,
            }
        )
        t += 0.5
        nav.update(t, db)
    face.sensors.update({"_odo_x": 0.0, "_odo_y": 0.0, "_odo_heading": 0.0})
    # Vision has just reported a boulder ahead, its circle fitted too small: 0.4 m short of
    # the footprint, which touches it.
    db.assert_fact("(boulder b1 2.2 -0.3 0.3)", time=t, lifetime=None)
    face.sensors["_bump_front"] = 1.0
    out = nav.update(t + 0.5, db)
    assert "(nav-grown b1 0.300)" in out.asserts
    assert not any("b2" in f for f in out.asserts)
    grown = {b.name: b.radius for b in nav.obstacles(db)}
    assert grown["b1"] == pytest.approx(0.6) and grown["b2"] == pytest.approx(0.5)
    # The restart: it backs away along the arc it drove, not at full lock toward the
    # gradient, and plans again before it goes forward (no unchecked commitment).
    face.channels["nav-status"] = 0.0
    face.sensors["_bump_front"] = 0.0
    nav.start(t + 1.0)
    out = nav.update(t + 1.5, db)
    assert out.manoeuvre == "retreat" and "back-up" in face.enabled
    assert face.channels["back-curvature"] == pytest.approx(k, rel=0.05)
    face.sensors["_odo_x"] = -1.6
    out = nav.update(t + 60.0, db)
    assert "back-up" not in face.enabled and nav.commit is None
    # Touched again there, the belief grows again, but never past the footprint: the robot
    # is where it is, so the boulder reaches it and no further.
    posted = []
    for k in range(5):
        face.sensors.update({"_odo_x": 0.0, "_bump_front": 1.0})
        posted += nav.update(t + 61.0 + 10 * k, db).asserts
        face.sensors["_bump_front"] = 0.0
        nav.start(t + 62.0 + 10 * k)
        nav.update(t + 62.5 + 10 * k, db)
    assert nav.growth["b1"] == pytest.approx(0.4)
    assert [f for f in posted if f.startswith("(nav-grown")] == ["(nav-grown b1 0.400)"]


def test_vision_margin_for_a_boulder_is_kept_out_of_up_to_its_cap() -> None:
    db = FactBase()
    db.assert_fact("(boulder b1 5.0 0.0 0.4)", time=0.0, lifetime=None)
    db.assert_fact("(boulder-margin b1 0.25)", time=0.0, lifetime=None)
    db.assert_fact("(boulder b2 9.0 0.0 1.0)", time=0.0, lifetime=None)
    db.assert_fact("(boulder-margin b2 2.0)", time=0.0, lifetime=None)
    radii = {b.name: b.radius for b in Navigator(Face()).obstacles(db)}
    # By default the margin is not used (measured: it closes the gaps Robbie drives through).
    assert radii == {"b1": pytest.approx(0.4), "b2": pytest.approx(1.0)}
    nav = Navigator(Face(), NavigatorConfig(max_margin=0.5, check_margin=0.3))
    radii = {b.name: b.radius for b in nav.obstacles(db)}
    assert radii == {"b1": pytest.approx(0.65), "b2": pytest.approx(1.5)}
    nav.start(0.0)
    nav.update(0.5, db)
    # The tactical planner's map holds them grown by the check's own cap.
    assert sorted(r for _, _, r in nav.last_map) == [pytest.approx(0.65), pytest.approx(1.3)]


def test_touching_the_same_place_again_marks_the_corners() -> None:
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    nav.start(0.0)
    nav.update(0.5, db)
    face.sensors["_bump_front"] = 1.0
    first = nav.update(1.0, db)
    assert len([f for f in first.asserts if f.startswith("(impassable")]) == 1
    face.sensors["_bump_front"] = 0.0
    nav.start(2.0)
    nav.update(2.5, db)
    face.sensors["_bump_front"] = 1.0
    again = nav.update(3.0, db)
    marks = [f.strip("()").split() for f in again.asserts if f.startswith("(impassable")]
    # The middle is marked already: what it meets is off to a corner.
    assert sorted(round(float(m[3]), 3) for m in marks) == [-0.75, 0.75]


def test_a_contact_that_lasts_is_reported_again() -> None:
    face = Face()
    nav = Navigator(face, NavigatorConfig(contact_repeat=4.0))
    db = FactBase()
    nav.start(0.0)
    nav.update(0.5, db)
    face.sensors["_bump_rear"] = 1.0
    assert any(f.startswith("(nav-contact 1 rear") for f in nav.update(1.0, db).asserts)
    face.channels["nav-status"] = 0.0
    # The restart takes seconds; the robot then drives on, away from it, still touching. The
    # restart's first move breaks and remakes such a touch within a second (a new contact to
    # the world, never seen to end between two readings), so the touch is reported again
    # ``away_quiet`` seconds after the restart, not 4 s and 45 s more...
    nav.start(6.0)
    quiet = nav.config.away_quiet
    posted = drive_in_place(nav, db, 6.5, 6.0 + quiet - 0.5)
    assert not any(f.startswith("(nav-contact") for f in posted)
    # ...on robbie/navigate seed 8 the touch behind broke and came back 0.4 s after the
    # restart and went on for 13 s: 45 s of quiet left that contact unreported.
    posted = drive_in_place(nav, db, 6.0 + quiet, 6.0 + quiet + 0.5)
    assert any(f.startswith("(nav-contact 2 rear") for f in posted)
    assert face.channels["nav-status"] == Navigator.STATUS_COLLISION
    # Reported as lasting: the next start drives on again, and reports it again as soon.
    face.channels["nav-status"] = 0.0
    nav.start(12.0)
    assert nav.commit is None and nav.forward_first
    posted = drive_in_place(nav, db, 12.5, 12.0 + quiet)
    assert any(f.startswith("(nav-contact 3 rear") for f in posted)
    # Touching both ends, it is not moving away from either: reported again 4 s after the
    # restart.
    face.channels["nav-status"] = 0.0
    face.sensors["_bump_front"] = 1.0
    nav.update(60.0, db)
    nav.start(62.0)
    posted = drive_in_place(nav, db, 62.5, 65.5)
    assert not any(f.startswith("(nav-contact") for f in posted)
    assert any(f.startswith("(nav-contact") for f in nav.update(66.0, db).asserts)
    once = Navigator(Face(_bump_rear=1.0))
    once.start(0.0)
    posted = drive_in_place(once, db, 0.5, 30.0)
    assert len([f for f in posted if f.startswith("(nav-contact")]) == 1


def test_no_way_round_what_it_believes_does_not_fail_every_start() -> None:
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    # A wall of believed boulders across the way, beyond the wider grid's box both ways.
    for k in range(-75, 76):
        db.assert_fact(f"(boulder w{k + 75} 10.0 {k * 0.8:.1f} 0.6)", time=0.0, lifetime=None)
    nav.marks = [Boulder("bump1", 2.0, 0.0, 0.8, True)]
    posted: list[str] = []
    for start in (0.0, 10.0, 20.0):
        nav.start(start)
        posted += drive_in_place(nav, db, start + 0.5, start + 5.0)
        assert face.channels.get("nav-status", 0.0) != Navigator.STATUS_BLOCKED
    # Said once; the robot follows the gradient, and the progress watch has the last word.
    assert len([f for f in posted if f.startswith("(nav-no-path")]) == 1


def test_touched_behind_it_drives_on_before_it_may_back_up() -> None:
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    # A boulder ahead that the tactical planner would back away from.
    db.assert_fact("(boulder b1 3.2 0.0 0.5)", time=0.0, lifetime=None)
    nav.start(0.0)
    face.sensors["_bump_rear"] = 1.0
    assert any(f.startswith("(nav-contact 1 rear") for f in nav.update(0.5, db).asserts)
    face.channels["nav-status"] = 0.0
    face.sensors["_bump_rear"] = 0.0
    nav.start(1.0)
    kinds = []
    for k in range(1, 20):
        face.sensors["_odo_x"] = 0.05 * k
        kinds.append(nav.update(1.0 + 0.5 * k, db).manoeuvre)
    # Forward first, along the gradient (round b1), never straight back into what it touched.
    assert kinds[0] == "forward" and "back-up" not in kinds[:10]


def test_the_way_round_a_long_wall_is_found_on_a_wider_grid() -> None:
    nav = Navigator(Face())
    db = FactBase()
    # A wall from y = -30 to y = 14 across the way to (20, 0): its end lies outside the box
    # round the robot and the goal grown by the grid border (12 m), but the way round it is
    # there. Followed, the way left is measured along the path, not straight to the goal.
    for k in range(56):
        db.assert_fact(f"(boulder w{k} 10.0 {-30.0 + k * 0.8:.1f} 0.6)", time=0.0, lifetime=None)
    path = nav.plan_recovery((0.0, 0.0, 0.0), (20.0, 0.0), nav.obstacles(db))
    assert max(y for _, y in path) > 14.0 and math.dist(path[-1], (20.0, 0.0)) < 0.5
    nav.recovery, nav.recovery_goal = path, (20.0, 0.0)
    along = nav._distance_to_go((0.0, 0.0, 0.0), (20.0, 0.0))
    assert along > 2 * 16.0 and along == pytest.approx(
        sum(math.dist(a, b) for a, b in zip([(0.0, 0.0), *path], path, strict=False)), abs=0.5
    )


def test_following_a_detour_it_is_given_as_much_longer_before_no_progress() -> None:
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    for k in range(56):
        db.assert_fact(f"(boulder w{k} 10.0 {-30.0 + k * 0.8:.1f} 0.6)", time=0.0, lifetime=None)
    nav.start(0.0)
    nav.replan = True
    posted = drive_in_place(nav, db, 0.5, 299.0 * 2)
    assert nav.recovery is not None and nav.detour > 2.0
    # The way round the wall is more than twice the straight line: no stage before 600 s.
    assert not any(f.startswith("(nav-no-progress") for f in posted)
    later = drive_in_place(nav, db, 598.5, 300.0 * nav.detour + 1.0)
    assert any(f.startswith("(nav-no-progress 1 ") for f in later)


def test_with_no_checked_motion_it_backs_the_way_it_came_instead_of_driving_on() -> None:
    face = Face()
    nav = Navigator(face, NavigatorConfig(blocked_retreat=True))
    db = FactBase()
    nav.start(0.0)
    # It drove 2 m east along y = 0 with nothing in sight...
    for k in range(9):
        face.sensors["_odo_x"] = -2.0 + 0.25 * k
        nav.update(0.5 * (k + 1), db)
    # ...and now vision shows boulders ahead and close on both sides: no checked motion.
    for name, x, y in (("f", 2.4, 0.0), ("l", 0.6, 1.55), ("r", 0.6, -1.55)):
        db.assert_fact(f"(boulder {name} {x} {y} 0.6)", time=5.0, lifetime=None)
    db.assert_fact("(boulder l2 -0.6 1.55 0.6)", time=5.0, lifetime=None)
    db.assert_fact("(boulder r2 -0.6 -1.55 0.6)", time=5.0, lifetime=None)
    out = nav.update(5.0, db)
    assert any(f.startswith("(nav-blocked ") for f in out.asserts)
    assert out.manoeuvre == "retreat" and "back-up" in face.enabled
    assert face.channels["back-curvature"] == pytest.approx(0.0)
    off = Navigator(Face())
    off.start(0.0)
    for k in range(9):
        off.face.sensors["_odo_x"] = -2.0 + 0.25 * k  # type: ignore[attr-defined]
        off.update(0.5 * (k + 1), db if k == 8 else FactBase())
    assert "back-up" not in off.face.enabled  # type: ignore[attr-defined]


def _touched_beside_a_mark(mark_x: float, bumper: str) -> tuple[Navigator, Update, Update]:
    """A navigator with a place it touched before marked ``mark_x`` m ahead of it (behind when
    negative), touched now at the ``bumper`` and restarted: it, the touch's update and the
    first update after the restart."""
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    nav.marks = [Boulder("bump1", mark_x, 0.0, 0.8, True)]
    nav.posted_marks = 1
    nav.start(0.0)
    face.sensors[f"_bump_{bumper}"] = 1.0
    touch = nav.update(0.5, db)
    face.channels["nav-status"] = 0.0
    face.sensors[f"_bump_{bumper}"] = 0.0
    nav.start(1.0)
    return nav, touch, nav.update(1.5, db)


def test_it_backs_away_no_further_than_it_knows_is_clear_behind() -> None:
    # A place it touched behind before, marked 3.5 m behind; now a touch ahead.
    _nav, touch, out = _touched_beside_a_mark(-3.5, "front")
    assert any(f.startswith("(nav-contact 1 front") for f in touch.asserts)
    # The rear end meets the mark's edge (2.7 m behind the centre, less the 0.1 m margin)
    # after 1.1 m: it backs 1 m, not the 1.5 m it would on open ground.
    assert out.manoeuvre == "retreat" and "(nav-manoeuvre retreat 1.000 1.500)" in out.asserts
    # With the mark 0.3 m behind it, there is nothing to back into: no retreat at all, and
    # the tactical planner chooses at once.
    _nav, _touch, out = _touched_beside_a_mark(-2.6, "front")
    assert out.manoeuvre != "retreat"
    assert any(f.startswith("(nav-no-retreat ") for f in out.asserts)


def test_touched_behind_in_a_pocket_it_does_not_drive_on_into_what_is_ahead() -> None:
    # A place it touched ahead before, marked just beyond the front; now a touch behind.
    nav, touch, out = _touched_beside_a_mark(2.6, "rear")
    assert any(f.startswith("(nav-contact 1 rear") for f in touch.asserts)
    # No unchecked drive forward: the tactical planner looks at once (and finds the mark).
    assert nav.commit is None or nav.commit[2] < 0.5
    assert out.manoeuvre != "forward"


def test_a_touch_ahead_that_goes_on_while_it_backs_away_is_reported_again_soon() -> None:
    face = Face()
    nav = Navigator(face, NavigatorConfig(contact_repeat=4.0))
    db = FactBase()
    nav.start(0.0)
    face.sensors["_bump_front"] = 1.0
    nav.update(0.5, db)
    face.channels["nav-status"] = 0.0
    nav.start(2.0)
    assert nav.update(2.5, db).manoeuvre == "retreat"
    # Still touching ahead as it backs: the back-up goes on for ``away_quiet`` seconds after
    # the restart (a touch ahead does not end it)...
    posted = []
    k = 1
    while 2.5 + 0.5 * k < 2.0 + nav.config.away_quiet:
        face.sensors["_odo_x"] = -0.03 * k
        posted += nav.update(2.5 + 0.5 * k, db).asserts
        assert nav.manoeuvre is not None and nav.manoeuvre.kind == "back-up", k
        k += 1
    assert not any(f.startswith("(nav-contact") for f in posted)
    # ...and then the touch is reported again: on robbie/navigate seed 4 the back-up's first
    # second broke and remade the touch (a new contact to the world) three times, and the
    # bumper read on throughout, so without it they went unreported.
    face.sensors["_odo_x"] = -0.03 * k
    again = nav.update(2.5 + 0.5 * k, db)
    assert any(f.startswith("(nav-contact 2 front") for f in again.asserts)
    assert nav.manoeuvre is None and face.channels["nav-status"] == Navigator.STATUS_COLLISION
    # The next start backs away again, from where it is now.
    face.channels["nav-status"] = 0.0
    nav.start(10.0)
    assert nav.update(10.5, db).manoeuvre == "retreat"
    # A touch behind ends it (after 0.3 m).
    face = Face()
    nav = Navigator(face, NavigatorConfig(contact_repeat=4.0))
    nav.start(0.0)
    face.sensors["_bump_front"] = 1.0
    nav.update(0.5, db)
    face.channels["nav-status"] = 0.0
    face.sensors["_bump_front"] = 0.0
    nav.start(2.0)
    assert nav.update(2.5, db).manoeuvre == "retreat"
    face.sensors["_odo_x"] = -0.5
    face.sensors["_bump_rear"] = 1.0
    out = nav.update(3.0, db)
    assert any(f.startswith("(nav-contact 2 rear") for f in out.asserts) and nav.manoeuvre is None


def _backing_from_a_lasting_touch(config: NavigatorConfig) -> tuple[Navigator, list[str]]:
    """A touch ahead reported, the primitive restarted 20 s later (rocks and martians looks
    again that long) with the bumper still on, and the retreat's first 4 s: what it posted."""
    face = Face()
    nav = Navigator(face, config)
    db = FactBase()
    nav.start(0.0)
    face.sensors["_bump_front"] = 1.0
    nav.update(0.5, db)
    face.channels["nav-status"] = 0.0
    nav.start(21.0)
    assert nav.update(21.5, db).manoeuvre == "retreat"
    posted: list[str] = []
    for k in range(1, 9):
        face.sensors["_odo_x"] = -0.03 * k
        posted += nav.update(21.5 + 0.5 * k, db).asserts
    return nav, posted


def test_with_away_repeat_a_touch_it_backs_from_is_reported_again_after_a_restart() -> None:
    # Rocks and martians seeds 7 and 13: the retreat's first move broke and remade the touch
    # 0.5-0.9 s after the restart, a new contact to the world, the bumper on throughout; with
    # contact_repeat 0 it was never reported.
    _nav, posted = _backing_from_a_lasting_touch(NavigatorConfig(away_repeat=True))
    contacts = [f for f in posted if f.startswith("(nav-contact")]
    assert len(contacts) == 1 and contacts[0].startswith("(nav-contact 2 front")
    assert contacts[0].endswith(" 23.500)")  # away_quiet (2.5 s) after the restart
    # Without it, once only (the default, kept where a mission does not ask).
    _nav, posted = _backing_from_a_lasting_touch(NavigatorConfig())
    assert not any(f.startswith("(nav-contact") for f in posted)
    # Standing against it (not moving away), away_repeat never reports it again.
    face = Face(_bump_rear=1.0, _bump_front=1.0)
    nav = Navigator(face, NavigatorConfig(away_repeat=True))
    nav.start(0.0)
    posted = drive_in_place(nav, FactBase(), 0.5, 60.0)
    assert len([f for f in posted if f.startswith("(nav-contact")]) == 1


def test_with_away_once_a_lasting_touch_cuts_only_the_first_retreat() -> None:
    # Rocks and martians seed 2 (ee68b44): a touch ahead that never let go was reported again
    # 2.5 s into every retreat, then 20 s of looking again, 29 times at 4 cm a cycle.
    config = NavigatorConfig(away_repeat=True, away_once=True)
    nav, posted = _backing_from_a_lasting_touch(config)
    assert next(f for f in posted if f.startswith("(nav-contact")).startswith("(nav-contact 2")
    face = nav.face
    assert isinstance(face, Face)
    face.channels["nav-status"] = 0.0
    db = FactBase()
    nav.start(46.0)
    assert nav.update(46.5, db).manoeuvre == "retreat"
    later: list[str] = []
    for k in range(1, 41):
        face.sensors["_odo_x"] = -0.3 - 0.03 * k
        later += nav.update(46.5 + 0.5 * k, db).asserts
    assert not any(f.startswith("(nav-contact") for f in later)
    # Once the bumper lets go, a touch is new again, and is reported.
    face.sensors["_bump_front"] = 0.0
    nav.update(67.0, db)
    face.sensors["_bump_front"] = 1.0
    assert any(f.startswith("(nav-contact 3") for f in nav.update(67.5, db).asserts)


class MartianFace(Face):
    """A face whose orbiter reports one martian, as set."""

    def __init__(self) -> None:
        super().__init__()
        self.reports: list[tuple[str, float, float, float]] = []

    def martians(self) -> list[tuple[str, float, float, float]]:
        return list(self.reports)


def test_a_martian_the_orbiter_reports_is_kept_clear_of_where_it_is_now() -> None:
    face = MartianFace()
    db = FactBase()
    # Off by default: a chase must be able to come near.
    assert Navigator(face).martians() == []
    nav = Navigator(face, NavigatorConfig(martian_clearance=1.0))
    nav.start(0.0)
    face.reports = [("fred", 10.0, -4.0, 0.0)]
    nav.update(10.0, db)
    (m,) = [b for b in nav.obstacles(db) if b.name.startswith("martian")]
    assert (m.x, m.y, m.radius) == (10.0, -4.0, 1.5)
    # Walking north at 0.1 m/s, reported 20 s late: 3 m on by now, across the way east.
    face.reports = [("fred", 10.0, -2.0, 20.0)]
    nav.update(40.0, db)
    (m,) = [b for b in nav.obstacles(db) if b.name.startswith("martian")]
    assert (m.x, m.y) == pytest.approx((10.0, 0.0))
    # The gradient from 6 m short of it does not lead into it.
    face.sensors["_odo_x"] = 4.0
    nav.update(40.5, db)
    heading = face.channels["goal-heading"]
    assert abs(heading) > 0.2


def test_goals_whose_paths_the_grid_cannot_tell_apart_are_a_tie_broken_by_name() -> None:
    from atlantis.navigation.goals import PlannerSettings, easiest_goal

    # Mirror images but for a hundredth of a cell: a tie, so the first by name.
    best, costs = easiest_goal((0.0, 0.0), {"A": (15.0, 15.0), "C": (-15.005, 15.0)}, [])
    assert best == "A" and costs["A"] < costs["C"] + 0.5
    best, _ = easiest_goal((0.0, 0.0), {"A": (15.0, 15.0), "C": (-14.99, 15.0)}, [])
    assert best == "A"
    # A cell or more shorter is shorter.
    best, _ = easiest_goal((0.0, 0.0), {"A": (15.0, 15.0), "C": (-14.0, 14.0)}, [])
    assert best == "C"
    assert PlannerSettings().cell == 0.5


def test_a_goal_behind_a_long_wall_is_chosen_on_a_wider_box() -> None:
    from atlantis.navigation.goals import PlannerSettings, easiest_goal

    # A wall between the robot and the goal, from y = -25 to y = 28: beyond the box round
    # the two 10 m wider, but a way round its north end in one three times as wide.
    wall = [(10.0, y * 0.8, 0.6) for y in range(-31, 36)]
    best, costs = easiest_goal((0.0, 10.0), {"A": (20.0, 10.0)}, wall, PlannerSettings())
    assert best == "A" and 40.0 < costs["A"] < 60.0


def _wall_with_a_gap(db: FactBase) -> None:
    """A wall across the way to (20, 0) at x = 10, from y = -6 to 6, open for 4 m round y = 0."""
    for k in range(16):
        y = -6.0 + k * 0.8
        if abs(y) > 2.0:
            db.assert_fact(f"(boulder w{k} 10.0 {y:.1f} 0.6)", time=0.0, lifetime=None)


@pytest.mark.parametrize("plan_ahead", [False, True])
def test_with_plan_ahead_a_new_goal_is_planned_for_and_replanned_when_vision_blocks_it(
    plan_ahead: bool,
) -> None:
    face = Face()
    nav = Navigator(face, NavigatorConfig(plan_ahead=plan_ahead))
    db = FactBase()
    _wall_with_a_gap(db)
    nav.start(0.0)
    first = nav.update(0.5, db)
    if not plan_ahead:
        # The straight gradient until something goes wrong (300 s without progress, a contact).
        assert nav.recovery is None
    else:
        # 5.3.3: the planner's path is the substrate NaT from the start, through the gap.
        assert nav.recovery is not None and any(
            a.startswith("(recovery-path") for a in first.asserts
        )
        assert all(abs(y) < 2.0 for x, y in nav.recovery if 9.0 < x < 11.0)
    # Vision finds the gap closed (the Arroyo's gully had such a gap in what had been seen).
    for k, y in enumerate((-1.6, -0.8, 0.0, 0.8, 1.6)):
        db.assert_fact(f"(boulder g{k} 10.0 {y:.1f} 0.6)", time=1.0, lifetime=None)
    second = nav.update(1.0, db)
    blocked = [a for a in second.asserts if a.startswith("(nav-path-blocked")]
    if not plan_ahead:
        assert not blocked and nav.recovery is None
        return
    assert blocked == ["(nav-path-blocked 1.000)"]
    # The new way goes round an end of the wall.
    assert nav.recovery is not None
    assert max(abs(y) for _, y in nav.recovery) > 6.0
    # A path still clear is not planned again when vision reposts.
    db.assert_fact("(boulder far 0.0 -15.0 0.5)", time=1.5, lifetime=None)
    assert not any(a.startswith("(nav-path-blocked") for a in nav.update(1.5, db).asserts)


def test_with_plan_ahead_a_goal_where_the_robot_stands_is_a_path_it_can_follow() -> None:
    # The grid's path to a goal in the robot's own cell is one point; as a trajectory it
    # failed ("a trajectory needs at least two points") when a goal stayed where Robbie stood.
    face = Face()
    face.channels.update({"goal-x": 0.05, "goal-y": 0.05})
    nav = Navigator(face, NavigatorConfig(plan_ahead=True))
    db = FactBase()
    nav.start(0.0)
    nav.update(0.5, db)
    assert nav.recovery is not None and len(nav.recovery) >= 2
    assert nav.recovery[0] == (0.0, 0.0) and nav.recovery[-1] == pytest.approx((0.05, 0.05))


def test_two_goals_that_each_lose_their_path_now_and_then_do_not_make_it_flip() -> None:
    goals = {"A": (20.0, 0.0), "C": (-20.0, 0.0)}
    # A closed ring of boulders round either goal: no path to it while the ring is believed.
    rings = {
        name: [(gx + 3.0 * math.cos(a / 10), gy + 3.0 * math.sin(a / 10), 0.6) for a in range(63)]
        for name, (gx, gy) in goals.items()
    }
    selector = GoalSelector(goals)
    assert selector.update((0.0, 0.0), []).goal == "A"
    # A goal with no path is dropped at once for one with a path (5.3.6: A for C)...
    first = selector.update((0.0, 0.0), rings["A"])
    assert (first.kind, first.goal, first.other) == ("abandoned", "A", "C")
    # ...but the goal taken is then kept for ``patience`` judgements though it loses its path:
    # each goal losing its path in turn for 4 s (8 judgements at 0.5 s) flipped the choice
    # every 4 s.
    kinds = []
    for turn in range((selector.patience - 1) // 8):
        ring = rings["C" if turn % 2 == 0 else "A"]
        kinds += [selector.update((0.0, 0.0), ring).kind for _ in range(8)]
    assert set(kinds) == {"kept"} and selector.current == "C"
    while selector.held > 0:
        assert selector.update((0.0, 0.0), rings["C"]).kind == "kept"
    # After that, a goal without a path is dropped again.
    later = selector.update((0.0, 0.0), rings["C"])
    assert (later.kind, later.goal, later.other) == ("abandoned", "C", "A")
    # A goal clearly easier (a path shorter than 0.8 times less 2 m) is taken at once, held
    # or not.
    assert selector.held == selector.patience
    selector.goals["B"] = (0.0, 5.0)
    assert selector.update((0.0, 0.0), []).kind == "abandoned" and selector.current == "B"


def test_a_tilted_robot_backs_off_the_rock_rather_than_skid_turning_on_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # HALT holds a tilted robot against every drive but BACK-UP, so a skid turn on the rock
    # stands still for its whole length, then the next: rocks and martians seed 12 stood
    # 1,000 s on a rock that way, skid turn after skid turn, and ran dry on its way home.
    face = Face()
    nav = Navigator(face)
    db = FactBase()
    nav.start(0.0)
    face.sensors["_roll"] = 0.12
    first = nav.update(0.5, db)
    assert face.channels["nav-status"] == Navigator.STATUS_TILTED, first.asserts
    face.channels["nav-status"] = 0.0
    nav.start(21.0)
    monkeypatch.setattr(nav, "_tactical", lambda nat, pose: ("skid-turn", 0.0, True))
    out = nav.update(21.5, db)
    assert out.manoeuvre == "retrace" and "skid-turn" not in face.enabled
    assert "back-up" in face.enabled
    # Off the rock, the skid turn the tactical planner chose is taken.
    face.sensors["_roll"] = 0.0
    face.enabled.clear()
    nav.manoeuvre = None
    assert nav.update(40.0, db).manoeuvre == "skid-turn" and "skid-turn" in face.enabled


@pytest.mark.parametrize(
    ("ahead", "said", "leg"),
    [
        ((3.5, 0.0, 0.5), "skid-turn-ahead 6", 1.0),
        ((3.0, 0.0, 0.5), "skid-turn-ahead-short 12", 0.5),
    ],
)
def test_a_boulder_just_behind_turns_the_robot_by_a_shuffle_that_starts_forwards(
    ahead: tuple[float, float, float], said: str, leg: float
) -> None:
    # The goal behind, a boulder 0.4 m behind the rear bumper and one ahead: the forward path,
    # every back-up and the thesis's shuffle (a metre back first) meet one of them. Rocks and
    # martians seed 72 stood so 6,000 s, retracing half a metre and driving it again, and ran
    # dry; a shuffle that starts forwards (with half legs, if full ones are not clear) turns it.
    db = FactBase()
    db.assert_fact("(boulder b1 -2.4 0.0 0.5)", time=0.0, lifetime=None)
    db.assert_fact(f"(boulder b2 {ahead[0]} {ahead[1]} {ahead[2]})", time=0.0, lifetime=None)
    faces = [Face(), Face()]
    for face in faces:
        face.channels.update({"goal-x": -20.0, "goal-y": 0.5})
    # The thesis's tactical planner (the default) is blocked there.
    thesis = Navigator(faces[0])
    thesis.start(0.0)
    assert thesis.update(0.5, db).manoeuvre == "blocked"
    face = faces[1]
    nav = Navigator(face, NavigatorConfig(forward_shuffles=True))
    nav.start(0.0)
    out = nav.update(0.5, db)
    assert out.manoeuvre == "skid-turn" and "skid-turn" in face.enabled
    assert f"(nav-manoeuvre {said} 0.500)" in out.asserts
    leg_time = leg / nav.config.cruise + 2.0 * nav.config.cruise / 0.02
    assert face.channels["skid-leg-time"] == pytest.approx(leg_time)
    # Dated one leg back, so that SKID-TURN's first leg is its forward one.
    assert face.channels["skid-start"] == pytest.approx(0.5 - leg_time)
    assert nav.manoeuvre is not None
    assert nav.manoeuvre.until_time == pytest.approx(0.5 + int(said.split()[1]) * leg_time)
    # The thesis's shuffle from there meets the boulder behind.
    nat = nav.field(nav.pose(), nav.goal(), nav.obstacles(db), db)
    _turn, _legs, backwards = nav.tactical.shuffle(nat, nav.pose(), 16)
    assert nav.map.first_hit(backwards) is not None


def test_a_shuffle_that_starts_forwards_never_pushes_into_what_the_robot_overlaps() -> None:
    # The same pocket, with the robot's front inside a circle it believes in (a boulder just
    # touched, a mark): the first leg forwards would push deeper into it. The check leaves
    # out what the footprint overlaps (it is only approximate), so that moving away from it is
    # judged without it, but the other shuffles may not reach deeper into it: on the Arroyo's
    # seed 15, started right after touches ahead, they made 60 collisions where there were 2.
    face = Face()
    face.channels.update({"goal-x": -20.0, "goal-y": 0.5})
    nav = Navigator(face, NavigatorConfig(forward_shuffles=True))
    db = FactBase()
    for fact in ("(boulder b1 -2.4 0.0 0.5)", "(boulder b2 3.5 0.0 0.5)"):
        db.assert_fact(fact, time=0.0, lifetime=None)
    db.assert_fact("(boulder b3 1.9 0.0 0.5)", time=0.0, lifetime=None)
    nav.start(0.0)
    out = nav.update(0.5, db)
    assert nav._overlapping(nav.pose()) == [(1.9, 0.0, 0.5)]
    assert out.manoeuvre == "blocked" and "skid-turn" not in face.enabled, out.asserts


def _beside(circle: tuple[float, float, float], **options: object) -> Navigator:
    """A navigator at the origin heading east that believes in ``circle`` alone."""
    nav = Navigator(Face(), NavigatorConfig(**options))  # type: ignore[arg-type]
    nav.last_map = [circle]
    nav.map.replace([circle])
    return nav


def test_with_overlap_deeper_backing_into_what_it_overlaps_is_not_clear() -> None:
    # A fitted circle reaching 0.3 m into the rear of the 3 m body (its rear end at x = -1.5).
    behind = (-1.7, 0.0, 0.5)
    loose = _beside(behind)
    strict = _beside(behind, overlap_deeper=True)
    # Without it, the circle the footprint overlaps is left out of every check: straight
    # back is clear (rocks and martians seed 5 backed so into one boulder 15 times).
    assert loose._free_run((0.0, 0.0, 0.0), 0.0, True, 1.5) == 1.5
    assert strict._free_run((0.0, 0.0, 0.0), 0.0, True, 1.5) == 0.0
    # Away from it is clear either way.
    assert strict._free_run((0.0, 0.0, 0.0), 0.0, False, 1.5) == 1.5


def test_with_overlap_deeper_the_way_on_after_backing_off_meets_what_was_touched() -> None:
    ahead = (1.7, 0.0, 0.5)
    nav = _beside(ahead, overlap_deeper=True)
    back = [(-0.25 * i, 0.0, 0.0) for i in range(1, 5)]
    on = [(-1.0 + 0.25 * i, 0.0, 0.0) for i in range(1, 9)]
    check, overlapped = nav._check_without_overlapped((0.0, 0.0, 0.0))
    assert check.boulders == []
    # Backing off is clear; driving on again meets the circle as soon as it reaches into it.
    assert nav._first_hit((0.0, 0.0, 0.0), back, check, overlapped) is None
    hit = nav._first_hit((0.0, 0.0, 0.0), [*back, *on], check, overlapped)
    assert hit is not None
    assert nav._depth([*back, *on][hit], ahead) > 0.0
    assert all(nav._depth(p, ahead) <= 0.0 for p in [*back, *on][4:hit])
    # Without overlap_deeper the whole motion passes.
    loose = _beside(ahead)
    assert loose._first_hit((0.0, 0.0, 0.0), [*back, *on], check, overlapped) is None


@settings(max_examples=200, deadline=None)
@given(
    cx=st.floats(-3.0, 3.0),
    cy=st.floats(-2.0, 2.0),
    r=st.floats(0.2, 1.5),
    steps=st.lists(
        st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
        min_size=1,
        max_size=20,
    ),
)
def test_overlap_deeper_meets_only_a_motion_that_reaches_further_in(
    cx: float, cy: float, r: float, steps: list[tuple[float, float, float]]
) -> None:
    # Law: the first hit is the first pose reaching deeper into a circle the start overlaps
    # than the motion has been since (and any overlap once clear of it); before it, none.
    nav = _beside((cx, cy, r), overlap_deeper=True)
    start = (0.0, 0.0, 0.0)
    poses = []
    x = y = h = 0.0
    for dx, dy, dh in steps:
        x, y, h = x + dx, y + dy, h + dh
        poses.append((x, y, h))
    check, overlapped = nav._check_without_overlapped(start)
    hit = nav._first_hit(start, poses, check, overlapped)
    depth = nav._depth(start, (cx, cy, r))
    allowed = max(depth, 0.0)
    expected = None
    for i, p in enumerate(poses):
        d = nav._depth(p, (cx, cy, r))
        if depth > 0.0 and d > allowed + 1e-3:
            expected = i
            break
        allowed = max(min(allowed, d), 0.0)
    if depth > 0.0:
        assert hit == expected
    else:
        # Not overlapped: the map's own check, python-fcl's, decides.
        assert hit == check.first_hit(poses)


def _boxed_in(db: FactBase, behind: bool) -> None:
    """Boulders close ahead and on both sides of a robot at the origin heading east (no
    checked motion), and with ``behind`` one straight behind as well."""
    for name, x, y in (("f", 2.0, 0.0), ("l", 0.6, 1.55), ("r", 0.6, -1.55)):
        db.assert_fact(f"(boulder {name} {x} {y} 0.6)", time=0.0, lifetime=None)
    if behind:
        db.assert_fact("(boulder b -2.6 0.0 0.6)", time=0.0, lifetime=None)


@pytest.mark.parametrize("behind", [False, True])
def test_with_blocked_near_it_backs_rather_than_drive_on_into_what_it_sees(
    behind: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Nothing the tactical planner tries is clear, and the boulder ahead is 0.3 m from the
    # front (its circle 1.4 m from the centre less 1.5 m of half body, less the 0.1 margin).
    face = Face()
    nav = Navigator(face, NavigatorConfig(blocked_near=0.5, overlap_deeper=True))
    db = FactBase()
    _boxed_in(db, behind)
    nav.start(0.0)
    monkeypatch.setattr(nav, "_tactical", lambda nat, pose: ("blocked", 0.0, []))
    out = nav.update(0.5, db)
    assert any(f.startswith("(nav-blocked ") for f in out.asserts)
    if behind:
        # Nothing is clear behind either (the rear end 0.4 m from that circle): it drives
        # on, as without the option, rather than back into the boulder behind.
        assert out.manoeuvre == "blocked" and "back-up" not in face.enabled
    else:
        # Straight back, the whole retrace, as the map leaves it clear.
        assert out.manoeuvre == "retrace" and "back-up" in face.enabled
        assert "(nav-manoeuvre retrace 1.500 0.500)" in out.asserts
        assert face.channels["back-curvature"] == 0.0
    # Without the option it drives on along the gradient.
    off = Navigator(Face())
    off.start(0.0)
    monkeypatch.setattr(off, "_tactical", lambda nat, pose: ("blocked", 0.0, []))
    assert off.update(0.5, db).manoeuvre == "blocked"


def test_with_retrace_arcs_a_retrace_takes_the_way_back_clear_furthest() -> None:
    # A boulder behind and to the left: straight back meets it within the retrace's 1.5 m.
    nav = _beside((-2.8, 0.9, 0.5), retrace_arcs=True, overlap_deeper=True)
    pose = (0.0, 0.0, 0.0)
    straight = nav._free_run(pose, 0.0, True, RETRACE)
    assert straight < RETRACE
    curvature = nav._retrace_curvature(pose)
    assert curvature != 0.0
    assert nav._free_run(pose, curvature, True, RETRACE) > straight
    # Boxed in behind (a wall of circles): full lock, to the other side each time.
    wall = [(-1.9, y, 0.5) for y in (-2.0, -1.0, 0.0, 1.0, 2.0)]
    nav.last_map = wall
    nav.map.replace(wall)
    sides = [nav._retrace_curvature(pose) for _ in range(3)]
    lock = 1.0 / nav.config.min_turn_radius
    assert [abs(k) for k in sides] == [pytest.approx(lock)] * 3
    assert sides[0] == -sides[1] == sides[2]


@settings(max_examples=200, deadline=None)
@given(
    circles=st.lists(
        st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(0.1, 2.0)), max_size=12
    ),
    heading=st.floats(-math.pi, math.pi),
)
def test_the_circles_the_footprint_overlaps_are_those_it_reaches_into(
    circles: list[tuple[float, float, float]], heading: float
) -> None:
    # The quick test by distance along each axis leaves out only circles the body cannot meet.
    nav = Navigator(Face())
    nav.last_map = circles
    pose = (0.3, -0.2, heading)
    assert nav._overlapping(pose) == [b for b in circles if nav._depth(pose, b) > 0.0]


def _started(config: NavigatorConfig) -> tuple[Navigator, Face, FactBase]:
    """A navigator with ``config`` on a robot at the origin, heading east to (20, 0)."""
    face = Face()
    nav = Navigator(face, config)
    db = FactBase()
    nav.start(0.0)
    nav.update(0.5, db)
    return nav, face, db


def _touch_and_restart(nav: Navigator, face: Face, db: FactBase, t: float) -> list[str]:
    """A front touch, the primitive failed by it, and the restart a few seconds later."""
    face.sensors["_bump_front"] = 1.0
    posted = nav.update(t, db).asserts
    face.sensors["_bump_front"] = 0.0
    face.channels["nav-status"] = 0.0
    nav.start(t + 1.0)
    posted += nav.update(t + 1.5, db).asserts
    return posted


def test_with_contacts_blocked_touching_again_and_again_reports_the_goal_blocked() -> None:
    nav, face, db = _started(NavigatorConfig(contacts_blocked=3))
    posted: list[str] = []
    for k in range(2):
        posted += _touch_and_restart(nav, face, db, 10.0 + 10 * k)
    # Two touches with no progress between: not yet, and long before the watch's 900 s.
    assert not any(f.startswith("(nav-goal-blocked") for f in posted)
    posted = _touch_and_restart(nav, face, db, 30.0)
    assert [f for f in posted if f.startswith("(nav-goal-blocked")] == [
        "(nav-goal-blocked 20.000 0.000 31.500)"
    ]
    assert face.channels["nav-status"] == Navigator.STATUS_BLOCKED
    assert not any(f.startswith("(impassable jam") for f in posted)
    # The count starts again: the next start has as many touches again before the next verdict.
    face.channels["nav-status"] = 0.0
    nav.start(32.0)
    posted = []
    for k in range(2):
        posted += _touch_and_restart(nav, face, db, 40.0 + 10 * k)
    assert not any(f.startswith("(nav-goal-blocked") for f in posted)


def test_with_a_jam_mark_the_place_touched_again_and_again_is_marked_at_the_verdict() -> None:
    nav, face, db = _started(NavigatorConfig(contacts_blocked=3, jam_mark=1.5))
    posted: list[str] = []
    for k in range(3):
        # Edging sideways, no nearer the goal ahead: the bumper meets the same clutter.
        face.sensors["_odo_y"] = 0.3 * k
        posted += _touch_and_restart(nav, face, db, 10.0 + 10 * k)
    jams = [f for f in posted if f.startswith("(impassable jam")]
    # One mark, where the front bumper was at the three touches on average.
    assert len(jams) == 1 and jams[0].endswith(" 1.500 0.300 1.500)"), jams
    assert "(nav-goal-blocked 20.000 0.000 31.500)" in posted
    assert any(b.name.startswith("jam") and b.radius == 1.5 for b in nav.obstacles(db))


def test_touches_with_progress_between_them_are_not_a_blocked_goal() -> None:
    nav, face, db = _started(NavigatorConfig(contacts_blocked=3))
    posted: list[str] = []
    for k in range(6):
        # Each touch a metre and a half nearer the goal than the last.
        face.sensors["_odo_x"] = 1.5 * (k + 1)
        posted += _touch_and_restart(nav, face, db, 10.0 + 10 * k)
    assert not any(f.startswith("(nav-goal-blocked") for f in posted)
    # Off by default: the time watch alone decides.
    plain, face, db = _started(NavigatorConfig())
    posted = []
    for k in range(6):
        posted += _touch_and_restart(plain, face, db, 10.0 + 10 * k)
    assert not any(f.startswith("(nav-goal-blocked") for f in posted)


def _committed_then_seeing(reach: float, boulder: str) -> tuple[Navigator, FactBase, Update]:
    """A navigator at the origin committed to 2.5 m of the way on (checked clear where it
    began), then the update after vision has fitted ``boulder`` since."""
    nav = Navigator(Face(), NavigatorConfig(commit_reach=reach))
    db = FactBase()
    nav.start(0.0)
    nav.update(0.5, db)
    nav.commit = (0.0, 0.0, 2.5)
    db.assert_fact(boulder, time=0.5, lifetime=None)
    return nav, db, nav.update(1.0, db)


@pytest.mark.parametrize(
    ("reach", "ahead", "holds"), [(0.0, 2.5, True), (1.0, 2.5, False), (1.0, 6.0, True)]
)
def test_a_commitment_ends_where_a_believed_boulder_lies_within_its_reach(
    reach: float, ahead: float, holds: bool
) -> None:
    # A circle straight ahead.
    nav, _db, out = _committed_then_seeing(reach, f"(boulder b1 {ahead} 0.0 0.3)")
    if holds:
        # Off, or the circle beyond the reach (its edge 2.7 m past the front bumper): the
        # commitment is driven unchecked.
        assert nav.commit == (0.0, 0.0, 2.5) and out.manoeuvre == "forward"
    else:
        # Its edge 0.7 m past the front bumper: the tactical planner chooses, and not forward.
        assert nav.commit is None and out.manoeuvre != "forward"


@settings(max_examples=60, deadline=None)
@given(
    gap=st.floats(0.15, 3.0),
    y=st.floats(-2.5, 2.5),
    radius=st.floats(0.1, 1.0),
    reach=st.floats(0.5, 2.5),
)
@example(gap=0.3, y=0.0, radius=0.5, reach=1.0)  # met within the reach: given up
@example(gap=4.0, y=0.0, radius=0.5, reach=1.0)  # beyond it: kept
def test_a_commitment_kept_has_its_reach_clear(
    gap: float, y: float, radius: float, reach: float
) -> None:
    # Whatever vision fits ahead since a commitment began, the commitment is kept exactly
    # when the first ``reach`` metres of the way on, projected along the field, are clear of
    # the believed boulders. The circle begins ``gap`` beyond the front bumper, so the robot
    # at the origin overlaps none of them.
    x = 1.5 + gap + radius
    nav, db, out = _committed_then_seeing(reach, f"(boulder b1 {x:.3f} {y:.3f} {radius:.3f})")
    pose = nav.pose()
    boulders = nav.obstacles(db)
    way_on = nav.tactical.project(nav.field(pose, nav.goal(), boulders, db), pose, reach)
    clear = nav.map.first_hit(way_on) is None
    assert (nav.commit is not None) == clear
    assert clear or out.manoeuvre != "forward"
