"""Robbie's Experiment 3, rocks and martians (Gat 1991, 5.4.3 and the appendix), as a mission:
the situation process (what the task planner sees, from the robot's sensors and declared feeds)
on a fake robot, and the mission on the simulator: the same seed gives the same transcript,
every contact is a reported failure and none is with a boulder the robot had seen, and the
planner is rerun, with the reason in the transcript, when the situation changes. The whole
eight-hour run and its orders are checked in tests/test_mission_results.py."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from vision_events import believed_before

from atlantis import alfa
from atlantis.deliberative.situation import SituationComputation, situation_factory
from atlantis.facts import FactBase
from atlantis.missions import Mission, MissionFileError, MissionRun, run_mission
from atlantis.resources import data_root
from atlantis.sequencer import AlfaBackend, parse

MISSION = "robbie/rocks_and_martians"


class FakeFace:
    """The robot face the situation reads: sensors, channels, the orbiter, the camera."""

    def __init__(self) -> None:
        self.values: dict[str, float] = {
            "_odo_x": 0.0,
            "_odo_y": 0.0,
            "_odo_heading": 0.0,
            "_fuel": 1.0,
            "_storage": 0.0,
        }
        self.channels: dict[str, float] = {"nav-status": 0.0, "camera-pan": 0.0}
        self.reports: list[tuple[str, float, float, float]] = []
        self.in_view: list[str] = []
        self.shots = 0

    def sensor(self, interface: str) -> float:
        return self.values[interface]

    def read(self, name: str) -> float:
        return self.channels[name]

    def set_parameter(self, name: str, value: float) -> None:
        self.channels[name] = value

    def martians(self) -> list[tuple[str, float, float, float]]:
        return list(self.reports)

    def photograph(self) -> list[str]:
        self.shots += 1
        return list(self.in_view)


class FakeQuarries:
    def __init__(self) -> None:
        self.rocks = {"blue-source": 6}

    def report(self, now: float) -> tuple[float, list[tuple[str, str, int, float, float]]]:
        return (now, [("blue-source", "blue", self.rocks["blue-source"], 10.0, 0.0)])


def situation(
    options: dict[str, Any] | None = None,
) -> tuple[FakeFace, FakeQuarries, FactBase, Any]:
    face, feed, db = FakeFace(), FakeQuarries(), FactBase()
    factory = situation_factory(face, lambda: 0.0, options or {}, {"quarries": feed})
    return face, feed, db, factory


def step(process: SituationComputation, db: FactBase, now: float) -> list[str]:
    """One update, posted into the fact base as the layer posts it; the facts asserted."""
    process.clock = lambda: now
    (post,) = process.advance(1).posts or (None,)
    if post is None:
        return []
    for pattern in post.retracts:
        db.retract(pattern)
    for fact in post.asserts:
        db.assert_fact(fact, time=now)
    return list(post.asserts)


def facts(db: FactBase, pattern: str) -> list[dict[str, object]]:
    return db.query(pattern)


def test_fuel_is_what_is_left_above_the_reserve_in_whole_steps() -> None:
    face, _feed, db, factory = situation({"tank_seconds": 9000.0, "reserve": 0.1})
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    assert facts(db, "(fuel-capacity ?s)") == [{"s": 8100}]
    assert facts(db, "(fuel ?s)") == [{"s": 8100}]
    face.values["_fuel"] = 0.5 + 0.0004  # 3,603.6 s above the reserve: posted as 3,600
    step(process, db, 1.0)
    assert facts(db, "(fuel ?s)") == [{"s": 3600}]
    face.values["_fuel"] = 0.05  # below the reserve: nothing the planner may count on
    step(process, db, 2.0)
    assert facts(db, "(fuel ?s)") == [{"s": 0}]


def test_the_bin_credits_the_planned_orders_and_delivers_them_at_home() -> None:
    face, _feed, db, factory = situation()
    for fact in (
        "(order blue_rocks blue 5 home)",
        "(order more_blue blue 2 home)",
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*5+more_blue*1)",
        "(plan-next-part blue_rocks 5)",
        "(plan-next-part more_blue 1)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    face.values["_storage"] = 4.0
    step(process, db, 1.0)
    face.values["_storage"] = 6.0
    step(process, db, 2.0)
    aboard = {str(r["o"]): r["n"] for r in facts(db, "(aboard ?o ?n)")}
    # Credited in the order of the parts' names: more_blue first, then blue_rocks.
    assert aboard == {"blue_rocks": 5, "more_blue": 1}
    face.values["_storage"] = 0.0
    posted = step(process, db, 3.0)
    assert facts(db, "(aboard ?o ?n)") == []
    assert facts(db, "(order-done blue_rocks)") == [{}]
    assert facts(db, "(order more_blue ?c ?n ?d)") == [{"c": "blue", "n": 1, "d": "home"}]
    assert "(delivered blue_rocks 5 3.0)" in posted
    assert any(f.startswith("(replan-wanted delivered ") for f in posted)


def test_a_quarry_shorter_than_the_stop_wants_asks_for_a_replan_once() -> None:
    _face, feed, db, factory = situation()
    for fact in (
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*5)",
        "(plan-next-part blue_rocks 5)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    assert not any("replan-wanted" in f for f in step(process, db, 0.0))
    assert facts(db, "(quarry blue_source blue 6 10.0 0.0)") == [{}]
    feed.rocks["blue-source"] = 3
    assert "(replan-wanted quarry-short blue_source)" in step(process, db, 60.0)
    feed.rocks["blue-source"] = 2
    assert not any("replan-wanted" in f for f in step(process, db, 120.0))


def test_being_late_for_the_next_stop_is_fuel_lower_than_planned() -> None:
    _face, _feed, db, factory = situation({"speed": 0.1, "detour": 1.0, "late_margin": 100.0})
    for fact in (
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*1)",
        "(plan-next-at 10.0 0.0)",
        "(plan-next-eta 150.0)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    # 10 m at 0.1 m/s: 100 s to go, due at 150 s: on time at 0 s, 150 s late at 200 s.
    assert not any("replan-wanted" in f for f in step(process, db, 0.0))
    assert "(replan-wanted fuel-low 150)" in step(process, db, 200.0)


def test_late_but_with_fuel_to_spare_at_home_carries_on() -> None:
    """Lateness is fuel lower than planned: the plan is redone only when what it leaves in the
    tank back home, less the lateness, falls under the margin."""
    _face, _feed, db, factory = situation(
        {"speed": 0.1, "detour": 1.0, "fuel_margin": 300.0, "stall_after": 1e6}
    )
    for fact in (
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*1)",
        "(plan-next-at 10.0 0.0)",
        "(plan-next-eta 150.0)",
        "(plan-step 1 1 blue_source collect blue_rocks*1 150)",
        "(plan-step 1 2 home unload blue_rocks*1 7000)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    step(process, db, 0.0)  # 8,100 s of fuel; 1,100 s left at home as planned
    assert not any("replan-wanted" in f for f in step(process, db, 800.0))  # 750 s late
    posted = step(process, db, 900.0)
    assert "(replan-wanted fuel-low 850)" in posted  # 250 s to spare
    # The replan gets the travel the robot measured: it has come no nearer in 900 s, so the
    # stop is out of reach by any tank.
    assert facts(db, "(travel start blue_source ?s)") == [{"s": 90000}]
    assert not any("replan-wanted" in f for f in step(process, db, 950.0))  # once a plan
    # On the way home, however late, there is nothing better to do; the estimate the last plan
    # was made with is dropped.
    db.retract("(plan-next ?_ ?_ ?_)")
    db.assert_fact("(plan-next home unload blue_rocks*1)")
    db.retract("(plan-made ?_)")
    db.assert_fact("(plan-made 1.0)")
    assert not any("replan-wanted" in f for f in step(process, db, 2000.0))
    assert facts(db, "(travel start blue_source ?s)") == []


def test_a_late_robot_replans_with_the_speed_it_has_made_good() -> None:
    face, _feed, db, factory = situation({"speed": 0.1, "detour": 1.0, "fuel_margin": 300.0})
    for fact in (
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*1)",
        "(plan-next-at 10.0 0.0)",
        "(plan-next-eta 100.0)",
        "(plan-step 1 2 home unload blue_rocks*1 7600)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    step(process, db, 0.0)  # 500 s to spare at home
    face.values["_odo_x"] = 5.0  # 5 m in 400 s: 0.0125 m/s made good, 5 m to go
    assert "(replan-wanted fuel-low 350)" in step(process, db, 400.0)
    assert facts(db, "(travel start blue_source ?s)") == [{"s": 400}]


def test_no_progress_toward_a_quarry_for_long_takes_it_out_of_the_plan() -> None:
    face, _feed, db, factory = situation({"stall_after": 100.0, "tank_seconds": 9000.0})
    for fact in (
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*1)",
        "(plan-next-at 10.0 0.0)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    face.values["_odo_x"] = 3.0  # 3 m nearer: progress
    assert not any("detour" in f for f in step(process, db, 90.0))
    face.values["_odo_x"] = 2.0  # boxed in, going round: no nearer for 100 s
    assert not any("detour" in f for f in step(process, db, 150.0))
    posted = step(process, db, 191.0)
    assert "(replan-wanted detour blue_source)" in posted
    assert facts(db, "(travel start blue_source ?s)") == [{"s": 90000}]


def collecting_blue(
    options: dict[str, Any] | None = None, *known: str
) -> tuple[FakeFace, FactBase, SituationComputation]:
    """A situation (with ``known`` facts) whose plan collects a blue rock for the order
    bound home next, one update in."""
    face, _feed, db, factory = situation(options)
    for fact in (
        *known,
        "(plan-made 0.0)",
        "(plan-next blue_source collect blue_rocks*1)",
        "(plan-next-part blue_rocks 1)",
        "(order blue_rocks blue 1 home)",
    ):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    return face, db, process


def test_a_rock_aboard_shows_the_odometry_drift_and_the_places_move_with_it() -> None:
    face, db, process = collecting_blue(None, "(home -25.0 20.0)")
    assert facts(db, "(quarry blue_source blue 6 ?x ?y)") == [{"x": 10.0, "y": 0.0}]
    # The bin takes a rock where the odometry says (12.0, 1.0): the quarry is truly at (10, 0),
    # and the bin works within a metre of it, so the robot is within a metre of (10, 0).
    face.values["_odo_x"], face.values["_odo_y"], face.values["_storage"] = 12.0, 1.0, 1.0
    posted = step(process, db, 1.0)
    drift = [f for f in posted if f.startswith("(odometry-drift ")]
    assert len(drift) == 1
    dx, dy = (float(v) for v in drift[0][1:-1].split()[1:])
    assert math.hypot(dx - 2.0, dy - 1.0) <= 1.0 + 1e-2
    # The places are posted where the odometry will find them: moved by that drift.
    ((q,),) = [
        [(float(str(r["x"])), float(str(r["y"])))] for r in facts(db, "(quarry ?n ?c ?k ?x ?y)")
    ]
    assert q == pytest.approx((10.0 + dx, dy), abs=0.05)
    ((h,),) = [[(float(str(r["x"])), float(str(r["y"])))] for r in facts(db, "(home ?x ?y)")]
    assert h == pytest.approx((-25.0 + dx, 20.0 + dy), abs=0.05)


def test_the_world_s_bounds_are_posted_where_the_odometry_will_find_them() -> None:
    # Rocks and martians seed 2: the odometry's frame had turned and moved with the drift, so
    # the west wall the robot believed lay 1.5-2.5 m beyond the told bounds, and the grid
    # ways, cut to those, found the apron beside it shut.
    face, db, process = collecting_blue({"bounds": (-28.0, -23.0, 28.0, 23.0)})
    assert facts(db, "(world-bounds ?a ?b ?c ?d)") == [
        {"a": -28.0, "b": -23.0, "c": 28.0, "d": 23.0}
    ]
    face.values["_odo_x"], face.values["_odo_y"], face.values["_storage"] = 12.0, 1.0, 1.0
    posted = step(process, db, 1.0)
    (drift,) = [f for f in posted if f.startswith("(odometry-drift ")]
    dx, dy = (float(v) for v in drift[1:-1].split()[1:])
    ((box,),) = [
        [tuple(float(str(r[k])) for k in "abcd")] for r in facts(db, "(world-bounds ?a ?b ?c ?d)")
    ]
    assert box == pytest.approx((-28.0 + dx, -23.0 + dy, 28.0 + dx, 23.0 + dy), abs=0.05)


def test_the_tank_filling_says_the_robot_is_in_the_home_base() -> None:
    face, _feed, db, factory = situation()
    db.assert_fact("(home -25.0 20.0)")
    face.values["_odo_x"], face.values["_odo_y"], face.values["_fuel"] = -25.0, 20.0, 1.0
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    step(process, db, 0.5)
    assert facts(db, "(in-home-base)") == [{}]  # full, and the gauge holds
    face.values["_odo_x"], face.values["_fuel"] = 0.0, 0.9
    step(process, db, 1.0)
    assert facts(db, "(in-home-base)") == []  # out, burning
    # Back where the odometry says home is 6 m away: the tank starts filling, so the robot is
    # on the base's rim (2.5 m from its centre), and home is posted where the odometry is.
    face.values["_odo_x"], face.values["_odo_y"] = -19.0, 20.0
    step(process, db, 1.5)
    face.values["_fuel"] = 0.95
    posted = step(process, db, 2.0)
    assert "(in-home-base)" in posted
    ((h,),) = [[(float(str(r["x"])), float(str(r["y"])))] for r in facts(db, "(home ?x ?y)")]
    assert math.dist(h, (-19.0, 20.0)) == pytest.approx(2.5, abs=0.05)


@pytest.mark.parametrize(
    ("rate", "scale"), [(5.0, 10.0), (-5.0, 10.0), (1.0, 1.0), (-1.0, 1.0), (2.0, 1.0)]
)
def test_the_reckoning_learns_the_gyros_drift_from_landmarks(rate: float, scale: float) -> None:
    """Odometry whose heading drifts at ``rate`` degrees an hour (the simulator's gyro), out to
    a quarry and back home twice: after the landmarks the fitted drift is near the true one,
    and the places are where the odometry finds them (with the weak prior, and with one at
    the gyro's declared 1 degree an hour)."""
    from atlantis.deliberative.dead_reckoning import DeadReckoning

    bias = math.radians(rate) / 3600.0
    home, quarry = complex(-25.0, 20.0), complex(15.0, 9.0)
    reckoning = DeadReckoning((home.real, home.imag), drift_scale=scale)
    t, true, odo = 0.0, home, home
    misses = []
    for stop, radius, rim in [(quarry, 1.0, False), (home, 2.5, True)] * 3:
        goal = complex(*reckoning.odometry_at((stop.real, stop.imag), t, abs(stop - true) / 0.0333))
        while abs(goal - odo) > 0.05 and abs(stop - true) > radius - 0.05:
            d_odo = (goal - odo) / abs(goal - odo) * 0.0333 * 0.5
            true += d_odo * complex(math.cos(-bias * t), math.sin(-bias * t))
            odo += d_odo
            t += 0.5
            reckoning.move(t, (odo.real, odo.imag))
        misses.append(abs(stop - true) - radius)
        while abs(stop - true) > radius - 0.05:  # the seek's ring, in the true frame
            d = (stop - true) / abs(stop - true) * 0.0333 * 0.5
            true += d
            odo += d * complex(math.cos(bias * t), math.sin(bias * t))
            t += 0.5
            reckoning.move(t, (odo.real, odo.imag))
        reckoning.fix(t, (stop.real, stop.imag), radius, rim=rim)
    assert reckoning.degrees_per_hour() == pytest.approx(rate, abs=1.5)
    # An out-and-back along one line leaves the drift's sign open (the rim is met either
    # way); the next trip settles it, and then the places are met without a seek.
    assert max(misses[-3:]) < 1.0, misses


def test_martians_are_posted_as_the_orbiter_reports_and_the_chase_has_the_camera() -> None:
    face, _feed, db, factory = situation({"plan_martians": True, "photo_range": 8.0})
    process = factory((), db, 0.0)
    face.reports = [("martian-1", 20.0, 0.0, 0.0)]
    step(process, db, 0.0)
    face.reports = [("martian-1", 21.0, 0.0, 10.0)]
    assert any(f.startswith("(martian martian_1 ") for f in step(process, db, 10.0))
    assert not any(f.startswith("(martian ") for f in step(process, db, 11.0))  # no new report
    # The interceptor has the head and takes the photograph: the situation leaves the pan alone
    # and forgets the martian, saying so in the planner's names.
    db.assert_fact("(camera-on martian-1)")
    face.reports = [("martian-1", 5.0, 5.0, 20.0)]
    face.channels["camera-pan"] = 0.3
    step(process, db, 20.0)
    assert face.channels["camera-pan"] == 0.3 and face.shots == 0
    db.assert_fact("(photographed martian-1 21.0)")
    posted = step(process, db, 21.0)
    assert "(photographed martian_1 21.0)" in posted
    assert facts(db, "(martian martian_1 ?x ?y ?vx ?vy ?v)") == []


def test_a_failed_chase_leaves_that_martian_out_of_the_plan_for_a_while() -> None:
    face, _feed, db, factory = situation({"plan_martians": True, "blocked_for": 100.0})
    process = factory((), db, 0.0)
    face.reports = [("martian-1", 20.0, 0.0, 0.0)]
    step(process, db, 0.0)
    face.reports = [("martian-1", 21.0, 0.0, 10.0)]
    step(process, db, 10.0)
    assert facts(db, "(martian martian_1 ?x ?y ?vx ?vy ?v)") != []
    db.assert_fact("(chase-failed martian_1)")  # the sequencer gave the chase up
    step(process, db, 11.0)
    assert facts(db, "(martian martian_1 ?x ?y ?vx ?vy ?v)") == []
    assert facts(db, "(chase-failed ?m)") == []
    face.reports = [("martian-1", 22.0, 0.0, 40.0)]
    step(process, db, 40.0)
    assert facts(db, "(martian martian_1 ?x ?y ?vx ?vy ?v)") == []  # still out
    step(process, db, 111.0)
    assert facts(db, "(martian martian_1 ?x ?y ?vx ?vy ?v)") != []  # back after blocked_for


def _plan_away(db: FactBase, x: float, y: float) -> None:
    db.assert_fact("(plan-made 0.0)")
    db.assert_fact("(plan-next blue_source collect blue_rocks*1)")
    db.assert_fact(f"(plan-next-at {x} {y})")


def test_a_robot_that_has_not_moved_for_long_away_from_home_is_stuck() -> None:
    face, _feed, db, factory = situation({"stuck_after": 100.0})
    process = factory((), db, 0.0)
    face.values["_fuel"] = 0.8
    step(process, db, 0.0)
    _plan_away(db, 10.0, 0.0)
    face.values["_fuel"] = 0.79
    assert not any(f.startswith("(stuck") for f in step(process, db, 50.0))
    face.values["_fuel"] = 0.78
    posted = step(process, db, 101.0)
    assert [f for f in posted if f.startswith("(stuck")] == ["(stuck 0.0)"]
    face.values["_fuel"] = 0.77
    assert not any(f.startswith("(stuck") for f in step(process, db, 150.0))  # once a spell
    # Moving resets it; so does standing at the next stop.
    face.values["_odo_x"] = 9.0
    face.values["_fuel"] = 0.76
    step(process, db, 160.0)
    face.values["_fuel"] = 0.75
    assert not any(f.startswith("(stuck") for f in step(process, db, 400.0))


def pursuing_blue(blocked_for: float) -> tuple[FakeFace, FactBase, SituationComputation]:
    """A situation whose plan's next stop is the blue quarry, one update in."""
    face, _feed, db, factory = situation({"blocked_for": blocked_for, "tank_seconds": 9000.0})
    for fact in ("(plan-made 0.0)", "(plan-next blue_source collect blue_rocks*1)"):
        db.assert_fact(fact)
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    return face, db, process


def test_a_blocked_way_takes_the_place_out_of_the_plan_for_a_while() -> None:
    face, db, process = pursuing_blue(100.0)
    face.channels["nav-status"] = 1.0
    posted = step(process, db, 1.0)
    assert "(replan-wanted blocked blue_source)" in posted
    assert facts(db, "(travel start blue_source ?s)") == [{"s": 90000}]
    face.channels["nav-status"] = 0.0
    step(process, db, 50.0)
    assert facts(db, "(travel start blue_source ?s)") == [{"s": 90000}]
    assert "(way-open-again blue_source 101.0)" in step(process, db, 101.0)
    assert facts(db, "(travel start blue_source ?s)") == []


def test_a_blocked_report_is_held_against_the_stop_it_came_for_only() -> None:
    # Rocks seeds 2, 7, 8 and 13: the navigator's 1 stays on the channel until the next leg
    # starts, and the stop planned after a blocked one was reported blocked at once.
    face, db, process = pursuing_blue(1000.0)
    face.channels["nav-status"] = 1.0
    assert "(way-blocked blue_source 1.0)" in step(process, db, 1.0)
    db.retract("(plan-made ?_)")
    db.retract("(plan-next ?_ ?_ ?_)")
    for fact in ("(plan-made 20.0)", "(plan-next red_source collect red_rocks*1)"):
        db.assert_fact(fact)
    posted = step(process, db, 20.5)  # the blue leg's 1 still on the channel
    assert not any(f.startswith("(way-blocked red_source") for f in posted)
    assert facts(db, "(travel start red_source ?s)") == []
    face.channels["nav-status"] = 0.0  # the red leg starts
    step(process, db, 21.0)
    face.channels["nav-status"] = 1.0  # and its own way is blocked
    assert "(replan-wanted blocked red_source)" in step(process, db, 400.0)


def test_a_martian_within_reach_is_aimed_at_then_photographed() -> None:
    face, _feed, db, factory = situation({"photo_range": 8.0})
    process = factory((), db, 0.0)
    face.reports = [("martian-1", 5.0, 5.0, 0.0)]
    step(process, db, 0.0)
    assert face.channels["camera-pan"] == pytest.approx(math.pi / 4)
    assert face.shots == 0  # the head turns first
    face.in_view = ["martian-1"]
    posted = step(process, db, 1.0)
    assert face.shots == 1 and "(photographed martian_1 1.0)" in posted
    step(process, db, 2.0)
    assert face.shots == 1 and face.channels["camera-pan"] == 0.0  # done with it


def test_an_order_from_the_feed_arrives_at_its_time_and_asks_for_a_replan() -> None:
    order = {"at": 100.0, "name": "rush", "colour": "blue", "count": 1}
    _face, _feed, db, factory = situation({"orders": [order]})
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    assert facts(db, "(order rush ?c ?n ?d)") == []
    posted = step(process, db, 100.0)
    assert facts(db, "(order rush ?c ?n ?d)") == [{"c": "blue", "n": 1, "d": "home"}]
    assert "(replan-wanted order-arrived rush)" in posted


class FakeOrders:
    """The mission's order feed (atlantis.missions.feeds.OrderFeed), as the situation reads it."""

    def __init__(self, orders: list[tuple[float, str, str, int, str]]) -> None:
        self.orders = orders

    def report(self, now: float) -> list[tuple[float, str, str, int, str]]:
        return [o for o in self.orders if o[0] <= now]


def test_the_missions_order_feed_posts_each_order_once_as_it_arrives() -> None:
    face, db = FakeFace(), FactBase()
    orders = FakeOrders([(0.0, "first", "blue", 2, "home"), (50.0, "late", "red", 1, "home")])
    factory = situation_factory(
        face, lambda: 0.0, {}, {"quarries": FakeQuarries(), "orders": orders}
    )
    process = factory((), db, 0.0)
    posted = step(process, db, 0.0)
    # An order there from the start is the situation's first reading: no replan for it.
    assert "(order first blue 2 home)" in posted
    assert not any(f.startswith(("(replan-wanted", "(order-arrived")) for f in posted)
    assert facts(db, "(order late ?c ?n ?d)") == []
    posted = step(process, db, 50.0)
    assert "(order late red 1 home)" in posted
    assert "(order-arrived late 50.0)" in posted
    assert "(replan-wanted order-arrived late)" in posted
    assert not any("first" in f for f in step(process, db, 60.0))  # each once


def _mission_text(tmp_path: Path, order: str) -> Path:
    path = tmp_path / "late.toml"
    path.write_text(
        '[mission]\nrobot = "robbie"\n\n[[task]]\nname = "x"\n\n[[order]]\n' + order,
        encoding="utf-8",
    )
    return path


@pytest.mark.parametrize(
    ("order", "where", "expected"),
    [
        (
            'name = "late"\ncolour = "red"\ncount = 2\narrives = -5.0\n',
            ":11: [[order]] #1 (late) arrives",
            "greater than or equal to 0",
        ),
        (
            'name = "late"\ncolour = "red"\ncount = 2\narrives = nan\n',
            ":11: [[order]] #1 (late) arrives",
            "got nan",
        ),
        (
            'name = "late"\ncolour = "red"\ncount = 2\narrives = 5.0\nwhen = 1\n',
            ":12: [[order]] #1 (late) when",
            "unknown key",
        ),
        (
            'name = "Late-1"\ncolour = "red"\ncount = 2\narrives = 5.0\n',
            ":8: [[order]] #1 (Late-1) name",
            "a planner name",
        ),
        (
            'name = "late"\ncolour = "red"\ncount = 0\narrives = 5.0\n',
            ":10: [[order]] #1 (late) count",
            "greater than or equal to 1",
        ),
        (
            'name = "late"\ncolour = "red"\ncount = 2\narrives = "soon"\n',
            ":11: [[order]] #1 (late) arrives",
            "a number",
        ),
    ],
)
def test_a_malformed_order_is_refused_naming_the_file_line_and_field(
    tmp_path: Path, order: str, where: str, expected: str
) -> None:
    path = _mission_text(tmp_path, order)
    with pytest.raises(MissionFileError) as err:
        Mission.from_file(path)
    text = str(err.value)
    assert text.startswith(str(path) + where) and expected in text, text


def test_two_orders_of_one_name_are_refused(tmp_path: Path) -> None:
    order = 'name = "late"\ncolour = "red"\ncount = 2\narrives = 5.0\n'
    path = _mission_text(tmp_path, order + "\n[[order]]\n" + order)
    with pytest.raises(MissionFileError, match="late given twice"):
        Mission.from_file(path)


def test_unknown_options_and_missing_sensors_are_refused() -> None:
    with pytest.raises(ValueError, match="unknown situation options: tank"):
        situation_factory(FakeFace(), lambda: 0.0, {"tank": 1.0}, {})
    with pytest.raises(ValueError, match="sensor '_petrol'"):
        situation_factory(FakeFace(), lambda: 0.0, {"fuel_sensor": "_petrol"}, {})


def _drive(fuel: float, pitch: float = 0.0, **parameters: float) -> dict[str, float]:
    """One control cycle of Robbie's drive.alfa with these readings and parameters."""
    runtime = alfa.compile_file(data_root() / "robots/robbie/alfa/drive.alfa").instantiate()
    runtime.enable("heading-control")
    for name, value in parameters.items():
        if name == "back_up":
            runtime.enable("back-up")
        else:
            runtime.set_parameter(name.replace("_", "-"), value)
    for name, value in (("_gyro", 0.0), ("_fuel", fuel), ("_pitch", pitch), ("_roll", 0.0)):
        runtime.set_sensor(name, value)
    runtime.step(0.0)
    return {name: runtime.read(name) for name in ("speed", "halted")}


def test_the_way_home_may_spend_the_reserve_and_backing_off_outranks_a_tilt() -> None:
    # At the reserve a leg away from home halts for fuel; the leg home (fuel-floor 0.005,
    # rocks_and_martians.schema) drives on, and halts only when the tank is all but empty.
    assert _drive(0.05)["halted"] == 1 and _drive(0.05)["speed"] == 0.0
    assert _drive(0.05, fuel_floor=0.005)["halted"] == 0
    assert _drive(0.05, fuel_floor=0.005)["speed"] > 0.0
    assert _drive(0.004, fuel_floor=0.005)["halted"] == 1
    # Tilted on a rock the robot is halted, and robbie-back-off's BACK-UP still reverses it.
    assert _drive(0.5, pitch=0.3)["speed"] == 0.0
    assert _drive(0.5, pitch=0.3, back_up=1.0)["speed"] < 0.0


def _look_again(front: list[int]) -> str | None:
    """robbie-look-again for 5 s on drive.alfa, the front bumper reading ``front`` cycle by
    cycle (twice a second, as on Robbie, from its start): how it ended, None if it had not."""
    root = data_root() / "robots/robbie"
    runtime = alfa.compile_file(root / "alfa/drive.alfa").instantiate()
    schema = root / "schemas/rocks_and_martians.schema"
    prim = parse.parse(schema.read_text(), str(schema)).primitives["robbie-look-again"]
    backend = AlfaBackend(runtime)
    handle = None
    for cycle, on in enumerate(front):
        now = 0.5 * cycle
        runtime.set_sensor("_bump_front", float(on))
        runtime.step(now)
        if handle is None:
            handle = backend.start(prim, {"seconds": 5.0}, now)
            continue
        outcome = backend.poll(handle, now)
        if outcome is not None:
            return "succeeded" if outcome.succeeded else outcome.reason
    return None


def test_standing_still_a_touch_remade_fails_the_look_again_and_a_lasting_one_does_not() -> None:
    # Rocks and martians seed 82: the touch it stood against broke and was remade while it
    # looked again, and the bumper, on at the start, was on again.
    assert _look_again([1, 1, 0, 1, 1]) == "touched"
    assert _look_again([0, 0, 1]) == "touched"
    assert _look_again([1] * 12) == "succeeded"
    assert _look_again([0] * 12) == "succeeded"


# ------------------------------------------------------------------ the mission on the simulator


@pytest.fixture(scope="module")
def first_hour() -> tuple[MissionRun, MissionRun]:
    return run_mission(MISSION, until=2500.0), run_mission(MISSION, until=2500.0)


def test_the_same_seed_gives_the_same_transcript(
    first_hour: tuple[MissionRun, MissionRun],
) -> None:
    first, again = first_hour
    assert first.transcript(cycles=True) == again.transcript(cycles=True)


def test_the_plan_comes_from_the_sensed_situation_and_is_redone_when_it_changes(
    first_hour: tuple[MissionRun, MissionRun],
) -> None:
    run, _ = first_hour
    text = run.transcript(cycles=False)
    # The situation process posts what the planner reads, from the sensors and feeds.
    assert "-Process SITUATION posted (robot-at " in text
    assert "(fuel 8100) (fuel-capacity 8100)" in text
    assert "(quarry blue_source blue " in text
    assert "Robbie's plan 1 (0 regrounds): next collect " in text
    # Every replan says why, and is a multi-shot solve of the same planner (what makes one is
    # checked above on a fake robot: the first hour's depends on how the navigator fares).
    replans = text.count("Robbie replans: ")
    assert text.count("Robbie's plan ") >= replans + 1


def test_every_contact_is_reported_as_a_failure(
    first_hour: tuple[MissionRun, MissionRun],
) -> None:
    run, _ = first_hour
    metrics = run.metrics()
    # (Whether the first 2,500 s touch an unseen boulder at all depends on how the navigator
    # fares; tests/test_mission_results.py checks seeds 1 and 2, which do.)
    assert metrics.undetected_collisions == 0, [c for c in metrics.collisions if not c.detected]
    failed_legs = run.transcript(cycles=False).count("Invoking primitive ROBBIE-LEG...FAILED!")
    assert failed_legs >= len(metrics.collisions)


def test_no_contact_is_with_a_boulder_it_had_seen(
    first_hour: tuple[MissionRun, MissionRun],
) -> None:
    # Held since 9c74cbe's run (the planner's simulated latency moved the first plan): before,
    # at 1,541 s the front grazed b21 0.47 m outside the circle vision fitted to it. The fits
    # of polygons are still often too small (issue 12); this is one run's first 2,500 s.
    run, _ = first_hour
    events = list(run.events)
    for t, x, y in run.assembly.simulation.world.contacts():
        for bx, by, r in believed_before(events, float(t)):
            assert math.hypot(x - bx, y - by) > r + 0.5, (t, x, y, bx, by, r)
    # The metrics say the same, and in the robot's own frame too (vision places its circles
    # from the odometry): at 2,495.7 s the rear touched a boulder 0.546 m outside the circle
    # the world's frame sets it against, 0.365 m outside it in the robot's.
    metrics = run.metrics()
    assert metrics.seen_collisions == 0
    assert all(c.outside_believed is not None for c in metrics.collisions)
    assert metrics.as_json()["believed_collisions"] == metrics.believed_collisions


# ------------------------------------------------------------------ Experiment 4's corridors


def test_the_recorded_corridor_gives_the_corridor_planner_its_spins() -> None:
    """The recorder, fed the robot's odometry and vision's boulders, posts the corridor it
    drove through; the corridor planner, started for the way back, plans through it and posts
    the spins of the boulders on either hand, which the navigator consumes."""
    from atlantis.deliberative.corridor_process import corridor_recorder_factory
    from atlantis.deliberative.planner_processes import corridor_planner

    face, db = FakeFace(), FactBase()
    for fact in ("(boulder b1 0.0 2.0 1.0)", "(boulder b2 0.0 -2.0 1.0)"):
        db.assert_fact(fact)
    factory = corridor_recorder_factory(face, lambda: 0.0, {"max_gap": 3.0, "band": 1.0})
    process = factory((), db, 0.0)
    posted: list[str] = []
    for i in range(81):  # west to east between the two, at 0.1 m a step
        face.values["_odo_x"] = -4.0 + i / 10
        posted += step(process, db, float(i))
    corridors = facts(db, "(corridor ?c ?l ?r ?ex ?ey ?xx ?xy)")
    assert len(corridors) == 1 and posted.count(next(f for f in posted if "(corridor" in f)) == 1
    (c,) = corridors
    assert (c["l"], c["r"]) == ("b1", "b2")  # driving east, b1 (north) is on the left
    # The way back: from the east to the west; the planner takes the corridor it knows.
    db.assert_fact("(robot-at 6.0 0.0)")
    db.assert_fact("(route-goal -6.0 0.0)")
    result = corridor_planner((), db, 0.0).advance(None)
    assert result.done and result.failure is None
    final = [f for p in result.posts for f in p.asserts]
    assert any(f.startswith(f"(corridor-route 1 {c['c']} ") for f in final), final
    spins = {f.split()[1]: f.split()[2].rstrip(")") for f in final if f.startswith("(spin ")}
    assert set(spins) == {"b1", "b2"} and spins["b1"] != spins["b2"], spins


def test_the_corridor_recorder_refuses_unknown_options_and_missing_sensors() -> None:
    from atlantis.deliberative.corridor_process import corridor_recorder_factory

    with pytest.raises(ValueError, match="unknown corridor recorder options: gap"):
        corridor_recorder_factory(FakeFace(), lambda: 0.0, {"gap": 1.0})
    with pytest.raises(ValueError, match="sensor '_gps_x'"):
        corridor_recorder_factory(FakeFace(), lambda: 0.0, {"pose": ["_gps_x", "_gps_y"]})


def test_a_photograph_stop_starts_a_chase_of_the_planned_martian() -> None:
    """``(start-process interceptor ?martian)``, the planner's name for it: the interceptor
    steers to that martian, not the nearest, and a new start is a new chase."""
    from atlantis.navigation.intercept import Interceptor, InterceptorFactory

    face = FakeFace()
    factory = InterceptorFactory(Interceptor(face), lambda: 10.0)
    face.reports = [("martian-1", 5.0, 0.0, 0.0), ("martian-2", -20.0, 0.0, 0.0)]
    factory((), None, 0.0).advance(1)  # the first reports
    face.reports = [("martian-1", 5.0, 0.0, 10.0), ("martian-2", -20.0, 0.0, 10.0)]
    chase = factory(("martian_2",), None, 10.0)
    chase.advance(1)
    assert face.channels["goal-x"] == pytest.approx(-20.0)  # the planned one, standing still
    factory.interceptor.photographed.append("martian-1")
    factory(("martian_1",), None, 10.0).advance(1)
    assert factory.interceptor.photographed == [] and face.channels["goal-x"] == pytest.approx(5.0)


def test_the_martians_are_looked_at_at_their_own_rate() -> None:
    """``martian_period``: the orbiter reports every 30 s, so the situation need not look at
    the martians every update; the pose, fuel and bin it still reads every time."""
    face, _feed, db, factory = situation({"plan_martians": True, "martian_period": 2.0})
    process = factory((), db, 0.0)
    face.reports = [("martian-1", 20.0, 0.0, 0.0)]
    step(process, db, 0.0)
    face.reports = [("martian-1", 21.0, 0.0, 1.0)]
    face.values["_storage"] = 1.0
    posted = step(process, db, 1.0)
    assert "(rocks-held 1)" in posted and not any(f.startswith("(martian ") for f in posted)
    assert any(f.startswith("(martian martian_1 ") for f in step(process, db, 2.0))


def test_a_martian_by_the_world_edge_is_not_planned_for() -> None:
    """It would bounce off the edge before a chase could meet it, where a robot 1.5 m wide
    cannot reach: only martians well inside the bounds the robot is told are posted."""
    options = {"plan_martians": True, "bounds": [-28.0, -23.0, 28.0, 23.0], "speed": 0.1}
    face, _feed, db, factory = situation(options)
    process = factory((), db, 0.0)
    face.reports = [("martian-1", 0.0, 5.0, 0.0), ("martian-2", -26.0, -10.0, 0.0)]
    step(process, db, 0.0)
    face.reports = [("martian-1", 0.0, 5.0, 10.0), ("martian-2", -26.5, -10.0, 10.0)]
    step(process, db, 10.0)
    assert [str(r["m"]) for r in facts(db, "(martian ?m ?x ?y ?vx ?vy ?v)")] == ["martian_1"]


def test_the_fuel_reserve_is_the_way_home_over_the_believed_boulders() -> None:
    options = {"bounds": [-28.0, -23.0, 28.0, 23.0], "reserve_from_map": True, "detour": 2.0}
    face, _feed, db, factory = situation(options)
    db.assert_fact("(home -25.0 0.0)")
    # A wall of believed boulders straight between the robot and home.
    for i, y in enumerate((-3.0, -1.5, 0.0, 1.5, 3.0)):
        db.assert_fact(f"(boulder b{i} -10.0 {y} 0.8)")
    face.values["_odo_x"], face.values["_fuel"] = 0.0, 0.5
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    ((row,),) = [facts(db, "(travel start home ?s)")]
    straight = 25.0 * 2.0 / 0.0333
    assert straight * 1.01 < float(str(row["s"])) < straight * 1.5  # round the wall, not through
    situation_ = process.situation
    assert situation_.way_home(0.5, (0.0, 0.0), db) == situation_.way_metres  # kept, not redone
    # On a plan to a quarry, fuel under the way home and the margin asks for a replan, once.
    face.values["_fuel"] = 0.1 + (float(str(row["s"])) + 300.0) / 9000.0
    for fact in ("(plan-made 1.0)", "(plan-next blue_source collect blue_rocks*1)"):
        db.assert_fact(fact)
    posted = step(process, db, 1.0) + step(process, db, 2.0)
    assert [f for f in posted if f.startswith("(replan-wanted fuel-reserve")] != []
    assert sum(f.startswith("(replan-wanted fuel-reserve") for f in posted) == 1
    assert facts(db, "(travel start blue_source ?s)") == []  # without reserve_home


def test_a_stop_chosen_under_the_fuel_reserve_is_out_of_reach_until_home() -> None:
    # Rocks seeds 7 and 10: under the reserve the replan chose the same quarry again, every
    # 27 s for minutes (the planner's way home from it is its straight line).
    options = {"bounds": [-28.0, -23.0, 28.0, 23.0], "reserve_from_map": True}
    face, _feed, db, factory = situation({**options, "reserve_home": True, "detour": 2.0})
    db.assert_fact("(home -25.0 0.0)")
    face.values["_odo_x"], face.values["_fuel"] = 0.0, 0.5
    process = factory((), db, 0.0)
    step(process, db, 0.0)
    ((row,),) = [facts(db, "(travel start home ?s)")]
    face.values["_fuel"] = 0.1 + (float(str(row["s"])) + 300.0) / 9000.0
    for fact in ("(plan-made 1.0)", "(plan-next blue_source collect blue_rocks*1)"):
        db.assert_fact(fact)
    posted = step(process, db, 1.0)
    assert "(beyond-reserve blue_source 1.0)" in posted
    assert facts(db, "(travel start blue_source ?s)") == [{"s": 90000}]
    # Home again (the tank filling): the stop is back in reach.
    face.values["_odo_x"], face.values["_fuel"] = -25.0, 0.4
    step(process, db, 2.0)
    face.values["_fuel"] = 0.45
    step(process, db, 3.0)
    assert facts(db, "(in-home-base)") == [{}]
    assert facts(db, "(travel start blue_source ?s)") == []
    assert facts(db, "(beyond-reserve ?p ?t)") == []


# ------------------------------------------------------------------ orders that arrive in the run


def test_an_order_that_arrives_during_the_run_is_planned_for_and_delivered() -> None:
    # The appendix's red order at the start, one more red rock ordered 300 s into the run: the
    # order feed's arrival is posted by the situation process, the planner replans with it,
    # and both orders are delivered on one trip. (By 10,277 s: the way to red_source crosses
    # small rocks that tilt Robbie, and it backs off them and goes round; 12,000 s leaves room.)
    mission = Mission.from_file(MISSION)
    facts = [f for f in mission.spec.mission.facts if not f.startswith("(order ")]
    mission = mission.replace(facts=[*facts, "(order red_rocks red 3 home)"], until=12000.0)
    late = {"name": "red_extra", "colour": "red", "count": 1, "arrives": 300.0}
    run = run_mission(mission.with_orders([late]))
    text = run.transcript(cycles=False)
    assert (
        "Process SITUATION posted (order red_extra red 1 home) (order-arrived red_extra 300.0)"
        in text
    )
    arrived = text.index("(order-arrived red_extra 300.0)")
    replan = text.index("Robbie replans: order-arrived red_extra", arrived)
    plan = text.index("Robbie's plan 2 ", replan)
    assert "red_extra*1" in text[plan : text.index("\n", plan)]
    assert "(delivered red_extra 1 " in text and "(order-done red_extra)" in text
    assert "Robbie has delivered every order" in text
    metrics = run.metrics()
    assert metrics.succeeded and metrics.fuel_outages == []
