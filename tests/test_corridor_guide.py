"""The corridor guide (Experiment 4, thesis 5.4.4): the corridor planner's route carried to the
spins of the boulders along it (``corridor_planner.route_spins``), and the process that posts
them while the robot drives the route (``corridor_process.corridor_guide_factory``)."""

from __future__ import annotations

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from atlantis.deliberative.corridor_planner import route_polyline, route_spins
from atlantis.deliberative.corridor_process import corridor_guide_factory
from atlantis.deliberative.corridors import Boulder, Corridor
from atlantis.facts import FactBase

coordinate = st.floats(-20.0, 20.0, allow_nan=False).map(lambda v: round(v, 2))
points = st.tuples(coordinate, coordinate)
polylines = st.lists(points, min_size=2, max_size=6)
boulder_lists = st.lists(
    st.tuples(coordinate, coordinate, st.floats(0.1, 2.0).map(lambda v: round(v, 2))),
    max_size=12,
).map(lambda rows: [Boulder(f"b{i}", x, y, r) for i, (x, y, r) in enumerate(rows)])
FLIP = {"clockwise": "counterclockwise", "counterclockwise": "clockwise"}


@settings(max_examples=150, deadline=None)
@given(polylines, boulder_lists, st.floats(0.5, 10.0))
def test_a_mirrored_world_gets_the_opposite_spins(
    polyline: list[tuple[float, float]], boulders: list[Boulder], reach: float
) -> None:
    spins = route_spins(polyline, boulders, reach)
    mirrored = route_spins(
        [(x, -y) for x, y in polyline],
        [Boulder(b.name, b.x, -b.y, b.radius) for b in boulders],
        reach,
    )
    assert mirrored == {name: FLIP[s] for name, s in spins.items()}


@settings(max_examples=150, deadline=None)
@given(points, points, boulder_lists, st.floats(0.5, 10.0))
# A boulder touching the leg's end (found by hypothesis in a CI dry run).
@example((6.0, 0.0), (1.56, 1.0), [Boulder("b0", 0.0, 1.0, 1.56)], 1.0)
def test_one_leg_passes_each_boulder_on_its_side_and_back_the_other_way(
    a: tuple[float, float], b: tuple[float, float], boulders: list[Boulder], reach: float
) -> None:
    spins = route_spins([a, b], boulders, reach)
    back = route_spins([b, a], boulders, reach)
    assert back == {name: FLIP[s] for name, s in spins.items()}
    for boulder in boulders:
        if boulder.name in spins:
            left = (b[0] - a[0]) * (boulder.y - a[1]) - (b[1] - a[1]) * (boulder.x - a[0]) > 0
            assert spins[boulder.name] == ("counterclockwise" if left else "clockwise")


@settings(max_examples=100, deadline=None)
@given(polylines, boulder_lists, st.floats(0.5, 5.0), st.floats(0.0, 5.0))
def test_a_longer_reach_only_adds_boulders(
    polyline: list[tuple[float, float]], boulders: list[Boulder], reach: float, more: float
) -> None:
    near = route_spins(polyline, boulders, reach)
    far = route_spins(polyline, boulders, reach + more)
    assert far.items() >= near.items()


def test_boulders_out_of_reach_or_on_the_route_get_no_spin() -> None:
    boulders = [
        Boulder("north", 0.0, 3.0, 1.0),
        Boulder("far", 0.0, 12.0, 1.0),
        Boulder("across", 0.0, 0.5, 1.0),
        Boulder("south", 0.0, -3.0, 1.0),
    ]
    spins = route_spins([(10.0, 0.0), (-10.0, 0.0)], boulders, 8.0)
    # Driving west, the boulder to the north is on the right: clockwise keeps it there.
    assert spins == {"north": "clockwise", "south": "counterclockwise"}


def test_the_polyline_runs_through_each_corridor_the_way_it_is_driven() -> None:
    c = Corridor("c1", "a", "b", (0.0, 0.0), (1.0, 0.0))
    assert route_polyline((5.0, 5.0), [(c, "backward")], (-5.0, 0.0)) == [
        (5.0, 5.0),
        (1.0, 0.0),
        (0.0, 0.0),
        (-5.0, 0.0),
    ]


def _facts(*texts: str) -> FactBase:
    db = FactBase()
    for text in texts:
        db.assert_fact(text)
    return db


def test_the_guide_posts_the_route_sides_but_leaves_the_corridor_boulders_to_the_planner() -> None:
    db = _facts(
        "(robot-at 15.0 -4.0)",
        "(route-goal -15.0 -4.0)",
        "(corridor c_s s1 s2 -1.0 -12.0 1.0 -12.0)",
        "(corridor-route 1 c_s backward)",
        "(boulder s1 0.0 -9.0 0.9)",
        "(boulder s2 0.0 -15.0 0.7)",
        "(boulder obstacle 3.0 -4.0 1.0)",
        "(boulder wall -7.0 8.0 1.0)",
    )
    factory = corridor_guide_factory(lambda: 0.0, {"reach": 8.0})
    guide = factory((), db, 0.0)
    progress = guide.advance(1)
    posted = [f for post in progress.posts for f in post.asserts]
    # The route runs from the robot down to the southern corridor and up to the goal: the
    # obstacle above it is passed on the right going west; the wall, far north, is no concern
    # of the route, and the corridor's boulders keep the planner's spins.
    assert posted == ["(spin obstacle clockwise)"]
    assert not progress.done
    # Nothing changed, nothing posted again; a boulder seen later is given its side.
    assert not guide.advance(1).posts
    db.assert_fact("(boulder later -6.0 -7.0 0.5)")
    again = [f for post in guide.advance(1).posts for f in post.asserts]
    assert again == ["(spin later clockwise)"]


def test_without_a_route_the_guide_posts_nothing() -> None:
    db = _facts("(robot-at 15.0 -4.0)", "(boulder obstacle 3.0 -4.0 1.0)")
    guide = corridor_guide_factory(lambda: 0.0, {})((), db, 0.0)
    assert not guide.advance(1).posts


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"radius": 3.0}, "unknown corridor guide options: radius"),
        ({"reach": 0.0}, "reach = a positive number of metres, got 0.0"),
        ({"reach": "far"}, "reach = a positive number of metres, got 'far'"),
        ({"reach": float("inf")}, "reach = a positive number of metres, got inf"),
    ],
)
def test_bad_guide_options_are_refused_by_name(options: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        corridor_guide_factory(lambda: 0.0, options)


class _Odometry:
    """The robot face the recorder reads: its odometry's x and y."""

    def __init__(self) -> None:
        self.values = {"_odo_x": 0.0, "_odo_y": 0.0}

    def sensor(self, interface: str) -> float:
        return self.values[interface]


def _apply(db: FactBase, progress: object) -> list[str]:
    posted: list[str] = []
    for post in getattr(progress, "posts", ()):
        for pattern in post.retracts:
            db.retract(pattern)
        for fact in post.asserts:
            db.assert_fact(fact)
        posted += post.asserts
    return posted


def test_the_recorder_takes_back_a_corridor_whose_boulder_vision_dropped() -> None:
    """Vision drops and renames boulders as its frames regroup them; a corridor naming one it
    no longer posts would make the corridor planner refuse the whole map."""
    from atlantis.deliberative.corridor_process import corridor_recorder_factory

    face, db = _Odometry(), _facts("(boulder b1 0.0 2.0 1.0)", "(boulder b2 0.0 -2.0 1.0)")
    recorder = corridor_recorder_factory(face, lambda: 0.0, {"max_gap": 3.0, "band": 1.0})(
        (), db, 0.0
    )
    for i in range(81):  # west to east between the two
        face.values["_odo_x"] = -4.0 + i / 10
        _apply(db, recorder.advance(1))
    assert [r["c"] for r in db.query("(corridor ?c ?l ?r ?ex ?ey ?xx ?xy)")] == ["c_b1_b2"]
    db.retract("(boulder b2 ?_ ?_ ?_)")
    db.assert_fact("(boulder b7 0.0 -2.1 1.0)")
    _apply(db, recorder.advance(1))
    assert db.query("(corridor ?c ?l ?r ?ex ?ey ?xx ?xy)") == []
