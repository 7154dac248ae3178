"""What moves is not a boulder: a martian the orbiter reports, walking across the cameras' view,
leaves none of its points in the boulder map, though it still hides what is behind it and shows
what is in front of it empty (atlantis/deliberative/vision.py, ``movers``; the vision builder's
``martian_clearance``).

Frames are made from known geometry, as in tests/test_perception_vision.py; only the test knows
where the martian is, and tells the mapper as the orbiter's feed would.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_perception_vision import BOULDER, HOME, circles_frame

from atlantis import alfa, sim
from atlantis.deliberative.builders import ProcessContext, vision_builder
from atlantis.deliberative.vision import BoulderMapper
from atlantis.martian_tracks import MARTIAN_RADIUS, MartianFeed
from atlantis.resources import data_root

DATA = Path(data_root())


def walk(k: int) -> tuple[float, float, float]:
    """The martian's circle at frame ``k``: 6 m ahead, walking right to left across the view."""
    return (6.0, -1.5 + 0.25 * k, MARTIAN_RADIUS)


def near(mapper: BoulderMapper, x: float, y: float, within: float) -> list[str]:
    return [b.name for b in mapper.boulders() if math.dist((b.x, b.y), (x, y)) < within]


def test_a_martian_walking_across_the_view_leaves_no_boulder_on_its_way() -> None:
    told, blind = BoulderMapper(), BoulderMapper()
    rng_told, rng_blind = np.random.default_rng(5), np.random.default_rng(5)
    for k in range(12):
        martian = walk(k)
        grown = (martian[0], martian[1], MARTIAN_RADIUS + 1.0)
        told.add_frame(circles_frame([BOULDER, martian], HOME, rng_told), HOME, 0.0, [grown])
        blind.add_frame(circles_frame([BOULDER, martian], HOME, rng_blind), HOME, 0.0)
    assert near(blind, 6.0, 0.0, 2.5), "untold, the martian's trail is believed a boulder"
    assert not near(told, 6.0, 0.0, 2.5), "told where it walks, nothing is believed there"
    (real,) = near(told, *BOULDER[:2], 1.0)
    assert told.belief()[real] >= 8, "the boulder behind it is still seen, frame after frame"


def test_a_martian_in_front_of_a_believed_boulder_hides_it_and_does_not_erase_it() -> None:
    # The martian's points are not kept, but they are what its columns saw: what is behind
    # them was hidden, not seen empty (dropped from the frame before the rescan, its columns
    # show nothing, and 91 of the boulder's points, 9 m away, inside the 10 m such a column
    # clears, are forgotten).
    rng = np.random.default_rng(6)
    mapper = BoulderMapper()
    for _ in range(3):
        mapper.add_frame(circles_frame([BOULDER], HOME, rng), HOME, 0.0)
    (name,) = near(mapper, *BOULDER[:2], 1.0)
    martian = (5.0, 0.0, MARTIAN_RADIUS)  # straight in front of it, hiding it whole
    told = (5.0, 0.0, MARTIAN_RADIUS + 1.0)
    for _ in range(3):
        mapper.add_frame(circles_frame([BOULDER, martian], HOME, rng), HOME, 0.0, [told])
    assert near(mapper, *BOULDER[:2], 1.0) == [name]
    assert not near(mapper, 5.0, 0.0, 1.5)
    assert mapper.forgotten == 0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(0.1, 2.0)),
        max_size=4,
    ),
    st.integers(0, 2**16),
)
def test_movers_away_from_every_point_change_nothing(
    movers: list[tuple[float, float, float]], seed: int
) -> None:
    frames = [
        circles_frame([BOULDER, (7.0, 2.0, 0.4)], HOME, np.random.default_rng(seed + k))
        for k in range(4)
    ]
    # Keep only the circles that reach no point of any frame (they are the law's premise).
    points = np.vstack([f[:, :2] for f in frames])
    apart = [m for m in movers if np.hypot(points[:, 0] - m[0], points[:, 1] - m[1]).min() > m[2]]
    plain, told = BoulderMapper(), BoulderMapper()
    for f in frames:
        plain.add_frame(f, HOME, 0.0)
        told.add_frame(f, HOME, 0.0, apart)
    assert told.boulders() == plain.boulders()
    assert told.margins() == plain.margins()
    assert told.belief() == plain.belief()


def test_the_feed_is_followed_on_each_martians_track() -> None:
    reports = [[("fred", 0.0, 0.0, 0.0)], [("fred", 3.0, 0.0, 30.0), ("dick", 1.0, 1.0, 30.0)]]
    feed = MartianFeed(lambda: reports[0])
    assert feed.at(10.0) == [("fred", 0.0, 0.0)], "one report: where it was seen"
    reports.pop(0)
    # Two reports of fred make its velocity (0.1 m/s east); dick is new, and sorted first.
    assert feed.at(40.0) == [("dick", 1.0, 1.0), ("fred", pytest.approx(4.0), 0.0)]
    assert feed.at(20.0)[1] == ("fred", 3.0, 0.0), "never before its last report"
    assert MartianFeed(lambda: None).at(5.0) == []


def mars_face() -> sim.RobotFace:
    run = sim.Simulation(
        sim.world_from_toml('[world]\nname = "w"\nbounds = [-20.0, -20.0, 20.0, 20.0]\n'),
        sim.load_robot(DATA / "robots/robbie/robot.toml"),
        alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa"),
    )
    return run.robot


@pytest.mark.parametrize("bad", [-1.0, math.inf, math.nan])
def test_a_bad_martian_clearance_is_refused(bad: float) -> None:
    context = ProcessContext(mars_face(), lambda: 0.0, options={"martian_clearance": bad})
    with pytest.raises(ValueError, match="martian_clearance must be a finite number >= 0"):
        vision_builder(context)
