"""The navigation kernels and the robot's FCL map (atlantis.navigation, core_rs/nav): the laws
the thesis's navigation relies on, checked on random scenes with exact geometry."""

from __future__ import annotations

import itertools
import math
import re

import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from atlantis.facts import FactBase
from atlantis.navigation import (
    BoulderMap,
    NatField,
    NavigationError,
    TacticalPlanner,
    assign_spins,
    believed_boulders,
    given_spins,
    grid_path,
    project_to_goal,
    suggest_spins,
)
from atlantis.navigation.navigator import side_of_path

LENGTH, WIDTH, RADIUS = 3.0, 1.5, 3.0  # Robbie's footprint and minimum turning radius
LOOKAHEAD = 2.0


def ray_hits(
    px: float, py: float, dx: float, dy: float, b: tuple[float, ...], reach: float
) -> bool:
    """Exact: the ray from (px, py) along the unit (dx, dy) meets circle b within reach."""
    cx, cy, r = b[0] - px, b[1] - py, b[2]
    if cx * cx + cy * cy <= r * r:
        return True
    along = cx * dx + cy * dy
    if along <= 0.0:
        return False
    off2 = cx * cx + cy * cy - along * along
    if off2 >= r * r:
        return False
    return along - math.sqrt(r * r - off2) <= reach


def box_distance(pose: tuple[float, float, float], cx: float, cy: float) -> float:
    """Exact: the distance from Robbie's box at pose to the point (cx, cy)."""
    x, y, h = pose
    lx = math.cos(h) * (cx - x) + math.sin(h) * (cy - y)
    ly = -math.sin(h) * (cx - x) + math.cos(h) * (cy - y)
    ex = max(abs(lx) - LENGTH / 2, 0.0)
    ey = max(abs(ly) - WIDTH / 2, 0.0)
    return math.hypot(ex, ey)


coordinate = st.floats(-15.0, 15.0, allow_nan=False)
boulder = st.tuples(coordinate, coordinate, st.floats(0.2, 1.5), st.sampled_from([-1, 1]))
scene = st.lists(boulder, min_size=0, max_size=25)


@settings(max_examples=300, deadline=None)
@given(scene, coordinate, coordinate, st.floats(-math.pi, math.pi), coordinate, coordinate)
def test_the_gradient_never_points_into_a_known_boulder(
    boulders: list[tuple[float, float, float, int]],
    x: float,
    y: float,
    heading: float,
    gx: float,
    gy: float,
) -> None:
    # The robot stands outside every boulder, and some direction is free: otherwise no
    # direction could keep the law (a robot walled in all round).
    assume(all(math.hypot(x - b[0], y - b[1]) > b[2] + 0.05 for b in boulders))
    free = [
        (math.cos(a), math.sin(a))
        for a in (k * math.tau / 360 for k in range(360))
        if not any(ray_hits(x, y, math.cos(a), math.sin(a), b, LOOKAHEAD) for b in boulders)
    ]
    assume(free)
    field = NatField(boulders, goal=(gx, gy), clearance=1.5, influence=4.0, lookahead=LOOKAHEAD)
    dx, dy, hemmed = field.gradient(x, y, heading)
    assert not hemmed
    assert math.isclose(math.hypot(dx, dy), 1.0, rel_tol=1e-9)
    assert not any(ray_hits(x, y, dx, dy, b, LOOKAHEAD) for b in boulders)
    assert not field.points_into(x, y, dx, dy)


@settings(max_examples=150, deadline=None)
@given(scene, st.floats(-math.pi, math.pi), coordinate, coordinate, st.booleans())
def test_the_tactical_planner_never_commits_to_a_turn_its_radius_cannot_make(
    boulders: list[tuple[float, float, float, int]],
    heading: float,
    gx: float,
    gy: float,
    forward_shuffles: bool,
) -> None:
    planner = TacticalPlanner(
        length=LENGTH,
        width=WIDTH,
        min_turn_radius=RADIUS,
        step=0.25,
        forward_shuffles=forward_shuffles,
    )
    field = NatField(boulders, goal=(gx, gy), clearance=1.75, influence=4.0)
    start = (0.0, 0.0, heading)
    kind, _value, poses = planner.plan(field, start)
    assert kind in ("forward", "back-up", "skid-turn", "blocked")
    if kind == "blocked":
        # Only when the forward path itself meets a boulder.
        assert planner.first_hit(field, poses) is not None
        return
    last = start
    for pose in poses:
        # Each step of 0.25 m turns the body by at most 0.25 / 3 rad: the radius is kept ...
        turn = abs(math.remainder(pose[2] - last[2], math.tau))
        assert turn <= 0.25 / RADIUS + 1e-9
        assert math.hypot(pose[0] - last[0], pose[1] - last[1]) <= 0.25 + 1e-9
        # ... and the footprint there is clear of every known boulder (exact geometry).
        for b in boulders:
            assert box_distance(pose, b[0], b[1]) >= b[2] + 0.1 - 1e-9
        last = pose


def test_the_planner_tries_the_thesis_s_shuffle_first_then_forwards_then_half_legs() -> None:
    # Forwards first and half legs only with forward_shuffles; the thesis's alone by default.
    thesis = TacticalPlanner(length=LENGTH, width=WIDTH, min_turn_radius=RADIUS, skid_leg=1.0)
    assert thesis.shuffles == [(False, 1.0)]
    planner = TacticalPlanner(
        length=LENGTH, width=WIDTH, min_turn_radius=RADIUS, skid_leg=1.0, forward_shuffles=True
    )
    assert planner.shuffles == [(False, 1.0), (True, 1.0), (False, 0.5), (True, 0.5)]
    field = NatField([], goal=(0.0, -20.0))
    start = (0.0, 0.0, 0.0)
    turn, legs, back_first = planner.shuffle(field, start, 16)
    assert (turn, legs, back_first) == planner.shuffle(field, start, 16, 1.0, False)
    _turn, short_legs, ahead_first = planner.shuffle(field, start, 16, 0.5, True)
    # The same turn, in twice the legs; the first leg goes forwards, not back.
    assert short_legs == 2 * legs
    assert back_first[0][0] < 0.0 < ahead_first[0][0]
    assert math.isclose(ahead_first[-1][2], -short_legs * 0.5 / RADIUS)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(NavigationError, match="leg"):
            planner.shuffle(field, start, 16, bad)


@settings(max_examples=150, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    coordinate,
    coordinate,
    st.floats(0.25, 2.0),
    st.booleans(),
)
@example(0.0, 0.0, 2.0, 0.25000000000000006, False)
def test_every_shuffle_turns_the_body_toward_the_gradient_leg_by_leg(
    heading: float, gx: float, gy: float, leg: float, forward_first: bool
) -> None:
    # Whichever way it starts and however long its legs: each leg turns the body the same
    # way by leg / radius, the legs alternate backwards and forwards from the first, and
    # together they turn it at least as far as the gradient asks (at most 16 legs).
    assume(math.hypot(gx, gy) > 1.0)
    planner = TacticalPlanner(length=LENGTH, width=WIDTH, min_turn_radius=RADIUS, step=0.25)
    field = NatField([], goal=(gx, gy))
    start = (0.0, 0.0, heading)
    turn, legs, poses = planner.shuffle(field, start, 16, leg, forward_first)
    # Each leg in steps of at most 0.25 m (a leg a hair over 0.25 m is two steps).
    steps = max(math.ceil(leg / 0.25), 1)
    assert len(poses) == legs * steps
    assert legs == 16 or legs * leg / RADIUS >= abs(turn) - 1e-9
    last = start
    for n in range(legs):
        backwards = (n % 2 == 0) != forward_first
        for p in poses[n * steps : (n + 1) * steps]:
            dx, dy = p[0] - last[0], p[1] - last[1]
            along = dx * math.cos(last[2]) + dy * math.sin(last[2])
            assert (along < 0.0) == backwards
            assert math.isclose(math.hypot(dx, dy), leg / steps, rel_tol=1e-3)
            dtheta = math.remainder(p[2] - last[2], math.tau)
            assert math.isclose(dtheta, math.copysign(leg / steps / RADIUS, turn), abs_tol=1e-9)
            last = p


def test_a_boulder_across_the_turn_makes_the_planner_back_up() -> None:
    # Heading east, the goal due north, a boulder in the left turn with a clockwise spin (pass
    # it on its left): turning left at full lock would still sweep the box through it.
    planner = TacticalPlanner(length=LENGTH, width=WIDTH, min_turn_radius=RADIUS)
    field = NatField([(2.0, 3.0, 1.0, -1)], goal=(0.0, 12.0), clearance=1.75)
    forward = planner.project(field, (0.0, 0.0, 0.0), 6.0)
    assert planner.first_hit(field, forward) is not None
    kind, value, poses = planner.plan(field, (0.0, 0.0, 0.0))
    assert kind in ("back-up", "skid-turn")
    assert value > 0
    assert planner.first_hit(field, poses) is None


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(coordinate, coordinate, st.floats(0.1, 2.0)), max_size=40),
    st.lists(
        st.tuples(coordinate, coordinate, st.floats(-math.pi, math.pi)), min_size=1, max_size=10
    ),
)
def test_fcl_agrees_with_exact_geometry(
    boulders: list[tuple[float, float, float]], poses: list[tuple[float, float, float]]
) -> None:
    margin = 0.1
    gaps = [box_distance(p, b[0], b[1]) - (b[2] + margin) for p in poses for b in boulders]
    # Touching within a micrometre is a tie either way: FCL's tolerances decide it.
    assume(all(abs(g) > 1e-6 for g in gaps))
    fmap = BoulderMap(LENGTH, WIDTH, margin=margin)
    fmap.replace(boulders)
    exact = next(
        (
            i
            for i, p in enumerate(poses)
            if any(box_distance(p, b[0], b[1]) < b[2] + margin for b in boulders)
        ),
        None,
    )
    assert fmap.first_hit(poses) == exact
    assert fmap.collides(poses) == (exact is not None)
    planner = TacticalPlanner(length=LENGTH, width=WIDTH, min_turn_radius=RADIUS, margin=margin)
    field = NatField([(x, y, r, 1) for x, y, r in boulders], goal=(0.0, 0.0))
    assert planner.first_hit(field, poses) == exact


def test_spins_forced_by_the_turning_radius_and_nominal_otherwise() -> None:
    # A boulder in the left turn's band can only be passed keeping it on the left.
    kw = dict(length=LENGTH, width=WIDTH, min_turn_radius=RADIUS)
    [(sign, why)] = assign_spins((0.0, 0.0, 0.0), (0.0, 20.0), [(3.0, 3.0, 0.5)], forced=True, **kw)
    assert (sign, why) == (1, "forced")
    [(_, why)] = assign_spins((0.0, 0.0, 0.0), (0.0, 20.0), [(3.0, 3.0, 0.5)], forced=False, **kw)
    assert why == "nominal"
    # Far boulders go by the goal's side: right of the line to the goal -> clockwise.
    [(sign, why)] = assign_spins(
        (0.0, 0.0, 0.0), (30.0, 0.0), [(20.0, -2.0, 0.5)], forced=True, **kw
    )
    assert (sign, why) == (-1, "nominal")


def test_the_strategic_planner_proposes_the_spin_that_shortens_the_path() -> None:
    # A long wall north of the start line, its spins sending the robot round its far end.
    wall = [(5.0, 0.3 + 1.8 * k, 1.0, -1) for k in range(8)]
    field = NatField(wall, goal=(15.0, 0.0), clearance=1.0, influence=3.0)
    _, before, _ = project_to_goal(field, (0.0, 0.0, 0.0), step=0.25, max_length=200.0)
    changes = suggest_spins(field, (0.0, 0.0, 0.0), step=0.25, band=2.0, min_gain=0.5)
    assert changes and changes[0][1] == 1
    assert changes[-1][2] < before


def test_grid_recovery_paths_go_round_and_errors_have_codes() -> None:
    path = grid_path((-6.0, 0.0), (6.0, 0.0), [(0.0, 0.0, 2.0)], (-10.0, -10.0, 10.0, 10.0))
    assert path[0] == (-6.0, 0.0) and path[-1] == (6.0, 0.0)
    for (ax, ay), (bx, by) in itertools.pairwise(path):
        for k in range(21):
            t = k / 20
            assert math.hypot(ax + t * (bx - ax), ay + t * (by - ay)) > 2.0 + 0.8 - 0.4
    with pytest.raises(NavigationError) as err:
        grid_path((0.0, 0.0), (5.0, 0.0), [(5.0, 0.0, 1.0)], (-10.0, -10.0, 10.0, 10.0))
    assert err.value.code == "no_path"
    with pytest.raises(NavigationError) as err:
        NatField([(0.0, 0.0, -1.0, 1)], goal=(1.0, 1.0))
    assert err.value.code == "not_positive"
    with pytest.raises(NavigationError) as err:
        NatField([], trajectory=[(0.0, 0.0)])
    assert err.value.code == "short_trajectory"


def test_beliefs_come_from_facts_and_corridor_spins_are_consumed() -> None:
    db = FactBase()
    for fact in (
        "(boulder b2 4.0 1.0 0.5)",
        "(boulder b1 1.0 2.0 0.7)",
        "(impassable bump1 3.0 3.0 0.8)",
        "(spin b1 clockwise)",
        "(spin b2 counterclockwise)",
    ):
        db.assert_fact(fact, time=0.0, lifetime=None)
    names = [b.name for b in believed_boulders(db)]
    assert names == ["b1", "b2", "bump1"]
    assert [b.sensed for b in believed_boulders(db)] == [False, False, True]
    assert given_spins(db) == {"b1": "clockwise", "b2": "counterclockwise"}


def test_the_side_of_a_recovery_path_gives_the_spin() -> None:
    path = [(0.0, 0.0), (10.0, 0.0)]
    assert side_of_path(path, (5.0, 1.0)) == "counterclockwise"
    assert side_of_path(path, (5.0, -1.0)) == "clockwise"


class Face:
    """A robot face for the navigator: sensors and channels in dicts, calls recorded."""

    def __init__(self, **sensors: float) -> None:
        self.sensors = {
            "_odo_x": 0.0,
            "_odo_y": 0.0,
            "_odo_heading": 0.0,
            "_drive_current": 0.0,
            "_pitch": 0.0,
            "_roll": 0.0,
            "_bump_front": 0.0,
            "_bump_rear": 0.0,
        } | sensors
        self.channels: dict[str, float] = {"goal-x": 20.0, "goal-y": 0.0}
        self.enabled: set[str] = set()

    def sensor(self, interface: str) -> float:
        return self.sensors[interface]

    def read(self, name: str) -> float:
        return self.channels[name]

    def set_parameter(self, name: str, value: float) -> None:
        self.channels[name] = value

    def enable(self, module: str) -> None:
        self.enabled.add(module)

    def disable(self, module: str) -> None:
        self.enabled.discard(module)


def test_the_navigator_takes_the_corridor_planners_spins_and_steers_round() -> None:
    from atlantis.navigation import Navigator

    db = FactBase()
    db.assert_fact("(boulder b1 6.0 0.3 0.8)", time=0.0, lifetime=None)
    face = Face()
    nav = Navigator(face)
    nav.start(0.0)
    nav.update(0.5, db)
    # The heuristic keeps a boulder left of the line on the left: the robot bears right.
    assert nav.spins["b1"] == "counterclockwise" and face.channels["goal-heading"] < 0.0
    db.assert_fact("(spin b1 clockwise)", time=1.0, lifetime=None)
    nav.update(1.0, db)
    # The corridor planner says keep it on the right: the robot bears left, round its north.
    assert face.channels["goal-heading"] > 0.0


@pytest.mark.parametrize(
    ("sensor", "value", "ahead"),
    [("_drive_current", 0.8, True), ("_bump_front", 1.0, True), ("_bump_rear", 1.0, False)],
)
@pytest.mark.parametrize("corners", [False, True])
def test_a_touch_marks_the_place_on_its_side(
    sensor: str, value: float, ahead: bool, corners: bool
) -> None:
    from atlantis.navigation import Navigator, NavigatorConfig

    face = Face()
    nav = Navigator(face, NavigatorConfig(corner_marks=corners))
    nav.start(0.0)
    nav.update(10.0, FactBase())
    face.sensors[sensor] = value
    out = nav.update(10.5, FactBase())
    assert out.manoeuvre == "held"
    marks = [f.strip("()").split() for f in out.asserts if f.startswith("(impassable")]
    # Beyond the end that touched: the middle, and with corner marks both corners too (a
    # bumper's arc does not say where along the end).
    for _, _name, x, y, _r in marks:
        assert (float(x) > 1.5) if ahead else (float(x) < -1.5)
        assert abs(float(y)) <= 0.75 + 1e-9
    spots = [-0.75, 0.0, 0.75] if corners else [0.0]
    assert sorted(round(float(m[3]), 3) for m in marks) == spots


def test_a_held_robot_marks_the_place_and_reports_it() -> None:
    from atlantis.navigation import Navigator

    face = Face()
    nav = Navigator(face)
    nav.start(0.0)
    assert nav.update(10.0, FactBase()).manoeuvre == "forward"
    face.sensors["_drive_current"] = 0.8
    out = nav.update(10.5, FactBase())
    assert out.manoeuvre == "held"
    assert face.channels["nav-status"] == Navigator.STATUS_COLLISION
    marks = [f for f in out.asserts if f.startswith("(impassable")]
    # Just beyond the front of the 3 m footprint, heading east.
    _, name, x, y, r = marks[0].strip("()").split()
    assert name == "bump1" and float(x) > 1.5 + float(r) and abs(float(y)) < 1e-9
    assert any(f.startswith("(nav-contact 1 held ") for f in out.asserts)


def test_every_contact_is_reported_once_whatever_the_robot_is_doing() -> None:
    from atlantis.navigation import Navigator

    face = Face()
    nav = Navigator(face)
    nav.start(0.0)
    nav.update(10.0, FactBase())
    face.sensors["_bump_front"] = 1.0
    assert nav.update(10.5, FactBase()).manoeuvre == "held"
    # Until the primitive restarts, the verdict stands.
    assert nav.update(11.0, FactBase()).manoeuvre == "held"
    assert face.channels["nav-status"] == Navigator.STATUS_COLLISION
    # The restart: the bumper still touches (the contact already reported), and the wheels
    # held against it are the same contact. The navigator backs away instead of failing.
    face.channels["nav-status"] = 0.0
    nav.start(11.5)
    face.sensors["_drive_current"] = 0.8
    out = nav.update(12.0, FactBase())
    assert out.manoeuvre in ("back-up", "retrace", "retreat") and "back-up" in face.enabled
    assert face.channels["nav-status"] == Navigator.STATUS_MANOEUVRING
    assert not any(f.startswith("(nav-contact") for f in out.asserts)
    # Backing away, the rear bumper touches: a new contact, reported in the manoeuvre.
    face.sensors.update({"_bump_front": 0.0, "_drive_current": 0.0, "_bump_rear": 1.0})
    out = nav.update(12.5, FactBase())
    assert out.manoeuvre == "held" and "back-up" not in face.enabled
    assert face.channels["nav-status"] == Navigator.STATUS_COLLISION
    assert any(f.startswith("(nav-contact 2 rear ") for f in out.asserts)
    # Restarted against what is behind, it never reverses into it.
    face.channels["nav-status"] = 0.0
    nav.start(13.0)
    out = nav.update(13.5, FactBase())
    assert out.manoeuvre == "forward" and "back-up" not in face.enabled


@pytest.mark.parametrize(("pitch", "roll", "bearing"), [(0.0, 0.12, 90.0), (0.0, -0.12, -90.0)])
def test_a_rock_is_marked_on_the_side_the_inclinometers_say(
    pitch: float, roll: float, bearing: float
) -> None:
    from atlantis.navigation import Navigator

    face = Face()
    nav = Navigator(face)
    nav.start(0.0)
    nav.update(10.0, FactBase())
    face.sensors.update({"_pitch": pitch, "_roll": roll})
    out = nav.update(10.5, FactBase())
    assert face.channels["nav-status"] == Navigator.STATUS_TILTED
    [mark] = [f.strip("()").split() for f in out.asserts if f.startswith("(impassable")]
    x, y = float(mark[2]), float(mark[3])
    assert abs(math.degrees(math.atan2(y, x)) - bearing) < 1.0
    assert abs(math.hypot(x, y) - nav.config.rock_reach) < 1e-6


def test_the_builder_refuses_what_it_cannot_use() -> None:
    from atlantis.navigation.builders import navigator_builder

    class Context:
        def __init__(self, robot: object, mode: str = "deterministic", **options: object) -> None:
            self.robot, self.mode, self.options = robot, mode, options
            self.clock = lambda: 0.0

    with pytest.raises(ValueError, match="needs the robot"):
        navigator_builder(Context(None))
    with pytest.raises(ValueError, match="deterministic"):
        navigator_builder(Context(Face(), mode="realtime"))
    with pytest.raises(ValueError, match="unknown navigator options: clearence"):
        navigator_builder(Context(Face(), clearence=1.0))
    assert callable(navigator_builder(Context(Face(), clearance=2.0)))
    assert callable(navigator_builder(Context(Face(), world_bounds=[-28, -23.0, 28, 23])))


@pytest.mark.parametrize(
    ("options", "code", "message"),
    [
        ({"commit_reach": -1.0}, "negative", "commit_reach must be 0 or more, got -1.0"),
        ({"horizon": 0.0}, "not_positive", "horizon must be positive, got 0.0"),
        ({"clearance": math.inf}, "non_finite", "clearance must be a finite number"),
        ({"jam_mark": "wide"}, "not_number", "jam_mark must be a number, got 'wide'"),
        ({"contacts_blocked": 2.5}, "not_number", "contacts_blocked must be a whole number"),
        ({"contacts_blocked": True}, "not_number", "contacts_blocked must be a whole number"),
        ({"forward_shuffles": 1}, "not_boolean", "forward_shuffles must be true or false, got 1"),
        ({"world_bounds": (5.0, 0.0, -5.0, 10.0)}, "bad_bounds", "x0 < x1 and y0 < y1"),
        ({"world_bounds": (0.0, 0.0, math.nan, 10.0)}, "bad_bounds", "four finite numbers"),
        ({"world_bounds": (0.0, 0.0, 10.0)}, "bad_bounds", "four finite numbers"),
        ({"world_bounds": 5}, "bad_bounds", "four finite numbers x0 y0 x1 y1 with x0 < x1"),
    ],
)
def test_the_navigator_refuses_settings_no_robot_could_have(
    options: dict[str, object], code: str, message: str
) -> None:
    from atlantis.navigation import NavigationError, NavigatorConfig

    with pytest.raises(NavigationError, match=re.escape(message)) as refused:
        NavigatorConfig(**options)  # type: ignore[arg-type]
    assert refused.value.code == code
    # The defaults pass, and so does a whole number where a number is asked for.
    NavigatorConfig()
    NavigatorConfig(contacts_blocked=6, jam_mark=1.5, commit_reach=1.0, horizon=5)


def test_a_goal_under_a_mark_is_still_a_place_to_go() -> None:
    from atlantis.navigation import Navigator
    from atlantis.navigation.beliefs import Boulder

    nav = Navigator(Face())
    marks = [Boulder("bump1", 10.0, 0.3, 0.8, sensed=True)]
    path = nav.plan_recovery((0.0, 0.0, 0.0), (10.0, 0.0), marks)
    assert math.dist(path[-1], (10.0, 0.0)) < 0.5


def test_marks_that_wall_the_robot_in_are_forgotten_but_the_newest() -> None:
    from atlantis.navigation import Navigator
    from atlantis.navigation.beliefs import Boulder
    from atlantis.navigation.navigator import Update

    nav = Navigator(Face())
    # A ring of marks round the robot (the places it bumped into, approximately), the
    # newest one ahead of it.
    ring = [
        Boulder(f"bump{k + 1}", 3.5 * math.cos(k * 0.35), 3.5 * math.sin(k * 0.35), 0.8, True)
        for k in range(18)
    ]
    nav.marks = list(ring)
    nav.mark_serial = nav.newest_marks = len(ring) - 1
    out = Update()
    nav._replan((0.0, 0.0, 0.0), (20.0, 0.0), nav.obstacles(FactBase()), out)
    assert "(nav-forgot-marks 17)" in out.asserts
    assert [m.name for m in nav.marks] == ["bump18"]
    assert "(impassable bump1 ?x ?y ?r)" in out.retracts
    assert nav.recovery is not None and any(a.startswith("(recovery-path") for a in out.asserts)
