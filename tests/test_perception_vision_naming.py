"""The vision mapper's naming at the cost of what moved (:meth:`BoulderMapper._name`) against
its plain definition (:meth:`BoulderMapper._name_plain`): over random maps and the frames
after them (boulders back at their very places, moved a little or far, new, two at one place)
the names, circles, beliefs, margins and fresh-name counter must be the same, call after call.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_perception_vision_kernels import stereo

from atlantis.deliberative.corridors import Boulder
from atlantis.deliberative.vision import BoulderMapper

Found = list[tuple[int, float, float, float, float, int]]

# Places on a coarse lattice so that boulders come back to the very same place, share one,
# and tie in distance to an old boulder; radii up to the largest a fit may give.
_coord = st.integers(-12, 12).map(lambda k: k * 0.25)
_circle = st.tuples(_coord, _coord, st.sampled_from([0.1, 0.3, 0.5, 1.0, 3.0]))


def _frame(
    data: st.DataObject, before: list[tuple[float, float, float]]
) -> list[tuple[float, float, float]]:
    """A next frame's circles: some of ``before`` again exactly, some moved, some new."""
    out = []
    for x, y, r in before:
        fate = data.draw(st.sampled_from(["same", "same", "moved", "gone", "twice"]))
        if fate in ("same", "twice"):
            out.append((x, y, r))
        if fate == "twice":
            out.append((x, y, data.draw(st.sampled_from([r, 0.2]))))
        if fate == "moved":
            step = data.draw(st.sampled_from([0.01, 0.25, 0.7, 1.5, 4.0]))
            out.append((x + step, y - step / 2, r))
    return out + data.draw(st.lists(_circle, max_size=4))


def _found(data: st.DataObject, circles: list[tuple[float, float, float]]) -> Found:
    order = data.draw(st.permutations(range(len(circles))))
    return [(k, *circles[i], 0.1 * (i % 3), 2 + i % 4) for k, i in enumerate(order)]


def _state(m: BoulderMapper) -> tuple[object, ...]:
    return (m._named, m._belief, m._margins, m._next)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.data(), st.lists(_circle, max_size=12), st.sampled_from([1.0, 0.3]))
def test_the_fast_naming_names_as_the_plain_one(
    data: st.DataObject, first: list[tuple[float, float, float]], match: float
) -> None:
    fast, plain = BoulderMapper(match=match), BoulderMapper(match=match)
    circles = first
    for _ in range(4):
        found = _found(data, circles)
        got, want = fast._name(list(found)), plain._name_plain(list(found))
        assert got == want
        assert _state(fast) == _state(plain)
        circles = _frame(data, circles)


def test_a_naming_that_forgot_claimed_names_is_caught() -> None:
    """The law above can fail: two boulders at one old boulder's place must not both take
    its name, and the fast path must not reuse the index of a call before the last."""
    m = BoulderMapper()
    m._name([(0, 1.0, 1.0, 0.5, 0.0, 2)])
    named = m._name([(0, 1.0, 1.0, 0.5, 0.0, 2), (1, 1.0, 1.0, 0.2, 0.0, 2)])
    assert [b.name for b in named] == ["b1", "b2"]
    m._name([(0, 5.0, 5.0, 0.5, 0.0, 2)])  # b1, b2 out of the last call: forgotten
    assert [b.name for b in m._name([(0, 1.0, 1.0, 0.5, 0.0, 2)])] == ["b4"]
    # An unmoved boulder keeps its very Boulder.
    again = m._name([(0, 1.0, 1.0, 0.5, 0.0, 2)])
    assert again == [Boulder("b4", 1.0, 1.0, 0.5)]


class PlainNaming(BoulderMapper):
    """The mapper naming by the plain definition (which turns in the order given: the mapper
    hands its boulders over in any order, so they are put in order of first arrival)."""

    def _name(self, found: Found) -> list[Boulder]:
        return self._name_plain(sorted(found))


@settings(max_examples=6, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(st.floats(5.0, 14.0), st.floats(-4.0, 4.0), st.floats(0.2, 1.0)),
        min_size=1,
        max_size=6,
    ),
    st.integers(0, 2**32 - 1),
)
def test_the_mapper_reports_the_same_boulders_with_either_naming(
    circles: list[tuple[float, float, float]], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    fast, plain = BoulderMapper(), PlainNaming()
    for k in range(14):
        forth = k if k < 8 else 15 - k
        pose = (0.5 * forth, 0.2 * math.sin(k / 3), 0.1 * math.sin(k / 4))
        pan = float(rng.uniform(-0.4, 0.4))
        points = stereo(circles, pose, pan, rng, 48, 4)
        fast.add_frame(points, pose, pan)
        plain.add_frame(points, pose, pan)
        assert fast.boulders() == plain.boulders(), k
        assert fast.margins() == plain.margins() and fast.belief() == plain.belief(), k
