"""How near a collision lay to what vision had reported (atlantis.missions.seen): the boulders
reported by a time, the contact moved into the robot's own frame, and the run's metrics."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from atlantis.missions.seen import (
    in_believed_frame,
    outside,
    pose_at,
    reported_before,
    seen_gaps,
)


def _posted(t: float, asserts: list[str], retracts: tuple[str, ...] = ()) -> dict[str, Any]:
    return {
        "event": "process-result",
        "process": "vision",
        "time": t,
        "asserts": asserts,
        "retracts": list(retracts),
    }


def test_a_first_post_replaces_every_boulder_and_later_ones_change_them_by_name() -> None:
    events = [
        _posted(1.0, ["(boulder b1 0 0 1)", "(boulder b2 5 0 0.5)"], ("(boulder ?_ ?_ ?_ ?_)",)),
        {"event": "cycle", "time": 2.0},
        _posted(
            3.0, ["(boulder b2 5 1 0.7)", "(boulder-margin b2 0.3)"], ("(boulder b2 ?_ ?_ ?_)",)
        ),
        _posted(5.0, ["(boulder b9 9 9 1)"], ("(boulder ?_ ?_ ?_ ?_)",)),
    ]
    early, middle, late, last = reported_before(events, [0.5, 2.0, 4.0, 9.0])
    assert early == []
    assert middle == [(0.0, 0.0, 1.0), (5.0, 0.0, 0.5)]
    # b2 moved (its margin is not a boulder); the post at 5 s replaced them all.
    assert late == [(0.0, 0.0, 1.0), (5.0, 1.0, 0.7)]
    assert last == [(9.0, 9.0, 1.0)]


@given(
    st.lists(
        st.tuples(st.sampled_from(["b1", "b2", "b3"]), st.integers(-5, 5), st.booleans()),
        max_size=12,
    ),
    st.lists(st.floats(0.0, 14.0), min_size=1, max_size=5),
)
def test_the_boulders_at_several_times_are_those_at_each_alone(
    posts: list[tuple[str, int, bool]], times: list[float]
) -> None:
    # Law: asking for several times at once gives what asking for each alone gives.
    events = []
    for i, (name, x, retract) in enumerate(posts):
        if retract:
            events.append(_posted(float(i), [], (f"(boulder {name} ?_ ?_ ?_)",)))
        else:
            events.append(_posted(float(i), [f"(boulder {name} {x} 0 1)"]))
    # In any order.
    assert reported_before(events, times) == [reported_before(events, [t])[0] for t in times]


def test_outside_is_the_gap_to_the_nearest_circle() -> None:
    assert outside((0.0, 0.0), []) is None
    assert outside((3.0, 0.0), [(0.0, 0.0, 1.0), (10.0, 0.0, 1.0)]) == pytest.approx(2.0)
    assert outside((0.5, 0.0), [(0.0, 0.0, 1.0)]) == pytest.approx(-0.5)


def test_a_pose_between_two_rows_turns_the_short_way_round() -> None:
    track = [(0.0, 0.0, 0.0, math.pi - 0.1), (2.0, 2.0, 0.0, -math.pi + 0.1)]
    x, y, h = pose_at(track, 1.0) or (0, 0, 0)
    assert (x, y) == pytest.approx((1.0, 0.0))
    assert math.cos(h) == pytest.approx(-1.0)
    assert pose_at([], 1.0) is None
    assert pose_at(track, -5.0) == (0.0, 0.0, math.pi - 0.1)


coordinate = st.floats(-50.0, 50.0)
angle = st.floats(-math.pi, math.pi)


@given(coordinate, coordinate, coordinate, coordinate, angle, coordinate, coordinate, angle)
def test_the_contact_keeps_its_place_relative_to_the_robot(
    px: float, py: float, tx: float, ty: float, th: float, bx: float, by: float, bh: float
) -> None:
    # Law: moved into the believed frame, the contact is as far from the believed pose, and
    # at the same bearing from its heading, as it was from the true pose and heading.
    qx, qy = in_believed_frame((px, py), (tx, ty, th), (bx, by, bh))
    assert math.hypot(qx - bx, qy - by) == pytest.approx(math.hypot(px - tx, py - ty), abs=1e-6)
    if math.hypot(px - tx, py - ty) > 1e-3:
        before = math.atan2(py - ty, px - tx) - th
        after = math.atan2(qy - by, qx - bx) - bh
        assert math.cos(before - after) == pytest.approx(1.0, abs=1e-6)
    # Where the robot is where it believes it is, nothing moves.
    assert in_believed_frame((px, py), (tx, ty, th), (tx, ty, th)) == pytest.approx((px, py))


def test_a_contact_the_odometry_misplaces_is_near_in_the_robots_frame_only() -> None:
    # The robot believes itself 1 m west of where it is; vision placed the boulder it then
    # touched (2 m ahead, east) from that belief: 1 m west of the boulder itself.
    events = [_posted(0.0, ["(boulder b1 1.5 0 0.4)"])]
    poses = [(0.0, 1.0, 0.0, 0.0), (10.0, 1.0, 0.0, 0.0)]
    believed = [(0.0, 0.0, 0.0, 0.0), (10.0, 0.0, 0.0, 0.0)]
    ((world, own),) = seen_gaps([(5.0, 2.6, 0.0)], events, poses, believed)
    assert world == pytest.approx(0.7)
    assert own == pytest.approx(-0.3)
    # Without a heading in the believed track, the robot's frame is not known.
    ((_, unknown),) = seen_gaps([(5.0, 2.6, 0.0)], events, poses, [(0.0, 0.0, 0.0, math.nan)])
    assert unknown is None
