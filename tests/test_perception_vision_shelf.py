"""The vision mapper's incremental path against a computation from scratch: shelved clusters
(``BoulderMapper(shelve=True)``, out of the arrays frames work on), each cluster's cut and
sums kept while its points are, the fits matched to pieces all at once, and the names given
anew only to what changed, must report what the plain path reports after any sequence of
frames: every cluster in the arrays, every piece against every fit, every boulder named in
turn (``_boulders_plain`` with ``_name_loop``), the same boulders, margins and beliefs, and
so the same posts, byte for byte.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_perception_vision_kernels import stereo

from atlantis.deliberative.corridors import Boulder
from atlantis.deliberative.vision import BoulderMapper, ChangePoster


class FromScratch(BoulderMapper):
    """The plain path: nothing shelved, nothing kept from call to call but what the plain
    definitions keep."""

    def boulders(self) -> list[Boulder]:
        return self._boulders_plain()

    def _name(self, found: list[tuple[int, float, float, float, float, int]]) -> list[Boulder]:
        return self._name_loop(found)


def scene(rng: np.random.Generator, boulders: int, wall: bool) -> list[tuple[float, float, float]]:
    """Boulders over a 50 m square, and a row of touching ones (a wall, cut into pieces)."""
    circles = [
        (float(rng.uniform(-25, 25)), float(rng.uniform(-25, 25)), float(rng.uniform(0.2, 1.2)))
        for _ in range(boulders)
    ]
    if wall:
        circles += [(4.0, -6.0 + 0.6 * k, 0.35) for k in range(14)]
    return circles


@settings(max_examples=10, deadline=None, derandomize=True)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(4, 40),
    st.booleans(),
    st.sampled_from([(48, 4), (120, 6)]),
    st.sampled_from([64, 1024]),
    st.sampled_from([64, 8192]),
    st.floats(0.0, 0.6),
)
def test_the_incremental_path_reports_what_a_computation_from_scratch_does(
    seed: int,
    boulders: int,
    wall: bool,
    shape: tuple[int, int],
    cluster_points: int,
    regroup_below: int,
    unknown_pan: float,
) -> None:
    rng = np.random.default_rng(seed)
    circles = scene(rng, boulders, wall)
    options = {
        "cluster_points": cluster_points,
        "fit_points": min(cluster_points, 1024),
        "regroup_below": regroup_below,
    }
    fast = BoulderMapper(shelve=True, shelve_from=0, **options)  # type: ignore[arg-type]
    plain = FromScratch(shelve=False, **options)  # type: ignore[arg-type]
    fast_post, plain_post = ChangePoster(), ChangePoster()
    x, y, heading = 0.0, 0.0, 0.0
    for k in range(30):
        # A wander that comes back past what it saw (the shelved clusters are put back), the
        # head panning, and now and then a frame whose pan is unknown (it rescans nothing).
        heading += float(rng.normal(0.0, 0.6))
        step = float(rng.uniform(0.0, 4.0))
        x = float(np.clip(x + step * math.cos(heading), -22.0, 22.0))
        y = float(np.clip(y + step * math.sin(heading), -22.0, 22.0))
        pan = float(rng.uniform(-0.5, 0.5))
        # The robot never stands in a boulder (the stereo model would look out of it).
        around = [c for c in circles if math.hypot(c[0] - x, c[1] - y) > c[2] + 0.3]
        points = stereo(around, (x, y, heading), pan, rng, *shape)
        known = None if rng.random() < unknown_pan else pan
        assert fast.add_frame(points, (x, y, heading), known) == plain.add_frame(
            points, (x, y, heading), known
        )
        got, want = fast.boulders(), plain.boulders()
        assert got == want, k
        assert fast.margins() == plain.margins(), k
        assert fast.belief() == plain.belief(), k
        assert fast.points == plain.points and fast.forgotten == plain.forgotten, k
        assert fast_post(got, fast.margins()) == plain_post(want, plain.margins()), k


def test_a_map_left_behind_is_shelved_and_put_back_when_seen_again() -> None:
    rng = np.random.default_rng(5)
    circles = [(8.0, -1.0, 0.6), (9.0, 1.5, 0.5), (11.0, 0.0, 0.8)]
    frames = [stereo(circles, (0.0, 0.0, 0.0), 0.0, rng, 48, 4) for _ in range(7)]
    mapper, plain = BoulderMapper(shelve_from=0), FromScratch(shelve=False)
    for m in (mapper, plain):
        for points in frames[:6]:
            m.add_frame(points, (0.0, 0.0, 0.0), 0.0)
    before = mapper.boulders()
    assert before and before == plain.boulders()
    # Looking the other way: the boulders behind are out of the arrays, and still reported.
    for m in (mapper, plain):
        for _ in range(6):
            m.add_frame(np.empty((0, 3)), (0.0, 0.0, math.pi), 0.0)
    assert mapper.shelved == mapper.points > 0 and plain.shelved == 0
    assert mapper.boulders() == before == plain.boulders()
    # Turning back, the next frame rescans them: they are put back where a frame works.
    for m in (mapper, plain):
        m.add_frame(frames[6], (0.0, 0.0, 0.0), 0.0)
    assert mapper.shelved < mapper.points
    assert mapper.boulders() == plain.boulders()


# Places on a coarse lattice, so that boulders come back to the very same place, share one,
# and tie in distance to an old boulder: where a changed boulder may take an unchanged one's
# name.
_coord = st.integers(-8, 8).map(lambda k: k * 0.25)
_circle = st.tuples(_coord, _coord, st.sampled_from([0.1, 0.3, 0.5, 1.0]))


@settings(max_examples=120, deadline=None, derandomize=True)
@given(st.data(), st.lists(_circle, min_size=1, max_size=20))
def test_naming_only_what_changed_names_as_the_loop_does(
    data: st.DataObject, first: list[tuple[float, float, float]]
) -> None:
    fast, loop = BoulderMapper(), BoulderMapper()
    found = [(10 * k, x, y, r, 0.1, 2) for k, (x, y, r) in enumerate(first)]
    for _ in range(6):
        assert fast._name(list(found)) == loop._name_loop(list(found))
        assert (fast._named, fast._numbers, fast._belief, fast._margins, fast._next) == (
            loop._named,
            loop._numbers,
            loop._belief,
            loop._margins,
            loop._next,
        )
        used = {f[0] for f in found}
        after = []
        for f in found:
            fate = data.draw(st.sampled_from(["same"] * 6 + ["moved", "gone", "belief"]))
            if fate == "same":
                after.append(f)
            elif fate == "moved":
                step = data.draw(st.sampled_from([0.25, 0.5, 1.0]))
                after.append((f[0], f[1] + step, f[2] - step, *f[3:]))
            elif fate == "belief":
                after.append((*f[:5], f[5] + 1))
        for x, y, r in data.draw(st.lists(_circle, max_size=3)):
            # A new piece may come first in the turns (a wall cut anew keeps old points).
            k = data.draw(st.integers(0, 250).filter(lambda k, used=used: k not in used))
            used.add(k)
            after.append((k, x, y, r, 0.2, 2))
        found = sorted(after)
