"""The vision mapper's settled pieces (:class:`atlantis.deliberative.vision._Settled`): pieces
the same as at the last call, each with the fit it took then, take those fits again in the full
matching whenever the rest (the other pieces, and the other fits) comes within reach of none
of them, as :func:`_near_rest` asks, again after each release. So :meth:`BoulderMapper.boulders`
may leave them out of the matching, and the posts stay byte for byte those of matching all.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.deliberative.vision import BoulderMapper, _Fits, _near_rest

REACH = 0.8

# Places on a coarse lattice over a few metres: pieces and fits come within reach of one
# another, tie in distance, and share places.
_place = st.tuples(st.integers(0, 24), st.integers(0, 24)).map(lambda p: (p[0] * 0.2, p[1] * 0.2))


def _pieces(
    data: st.DataObject, count: int, start: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """``count`` pieces: centroids, sizes, and arrivals (each piece's a run, ascending), from
    arrival ``start``; and the next arrival."""
    centres = np.array([data.draw(_place) for _ in range(count)], dtype=np.float64).reshape(-1, 2)
    sizes = np.array([data.draw(st.integers(3, 12)) for _ in range(count)], dtype=np.int64)
    # The runs handed out in any order of the pieces: a kept piece's may come after a changed
    # one's, so a piece of the rest may still fit a settled piece's fit.
    arrivals: list[np.ndarray] = [np.empty(0, dtype=np.int64)] * count
    for p in data.draw(st.permutations(range(count))):
        gap = data.draw(st.integers(0, 3))
        arrivals[p] = np.arange(start + gap, start + gap + int(sizes[p]), dtype=np.int64)
        start += gap + int(sizes[p])
    flat = np.concatenate(arrivals) if arrivals else np.empty(0, dtype=np.int64)
    return centres, sizes, flat, start


def _match(
    mapper: BoulderMapper,
    centres: np.ndarray,
    sizes: np.ndarray,
    arrivals: np.ndarray,
    fits: _Fits,
    key: np.ndarray,
) -> np.ndarray:
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    firsts = arrivals[starts] if len(sizes) else np.empty(0, dtype=np.int64)
    lasts = arrivals[starts + sizes - 1] if len(sizes) else np.empty(0, dtype=np.int64)
    part = np.zeros(len(sizes), dtype=np.int64)
    return mapper._matched_fits(
        centres, sizes, starts, arrivals, firsts, lasts, REACH, fits, key, part
    )


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.data(), st.integers(2, 14), st.integers(0, 6), st.integers(0, 6))
def test_pieces_the_rest_does_not_reach_take_their_own_fits_again(
    data: st.DataObject, kept: int, changed: int, old: int
) -> None:
    mapper = BoulderMapper()
    # The call before the last: its fits, in its turns.
    places = np.array([data.draw(_place) for _ in range(old)], dtype=np.float64).reshape(-1, 2)
    counts = np.array([data.draw(st.integers(3, 14)) for _ in range(old)], dtype=np.int64)
    newest = np.array([data.draw(st.integers(0, 80)) for _ in range(old)], dtype=np.int64)
    turns = np.array(data.draw(st.permutations(range(old))), dtype=np.int64)
    zeros = np.zeros(old, dtype=np.int64)
    before = _Fits(places, counts, newest, turns, zeros, [(k, 0.0, 0.0, 0.0) for k in range(old)])
    # The last call: its pieces, matched; the fits it leaves, one for each piece.
    total = kept + changed
    centres, sizes, arrivals, arrived = _pieces(data, total, 0)
    key = np.array(data.draw(st.permutations(range(total))), dtype=np.int64)
    choice = _match(mapper, centres, sizes, arrivals, before, key)
    took = choice >= 0
    k = np.maximum(choice, 0)
    last = _Fits(
        np.where(took[:, None], before.place[k], centres) if old else centres,
        np.where(took, before.count[k], sizes) if old else sizes,
        np.where(took, before.newest[k], arrivals[np.cumsum(sizes) - 1])
        if old
        else arrivals[np.cumsum(sizes) - 1],
        key,
        np.zeros(total, dtype=np.int64),
        [(p, 1.0, 1.0, 1.0) for p in range(total)],
    )
    # This call: the first ``kept`` pieces as they were, the others moved and grown, and new
    # ones; the turns of the pieces as they come (the same for the kept ones).
    fresh, fresh_sizes, fresh_arrivals, _ = _pieces(data, data.draw(st.integers(0, 4)), arrived)
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    moved = centres[kept:] + np.array(
        [
            data.draw(st.sampled_from([(0.0, 0.0), (0.2, 0.0), (0.0, -0.4), (0.6, 0.6)]))
            for _ in range(changed)
        ],
        dtype=np.float64,
    ).reshape(-1, 2)
    grown = [
        np.concatenate(
            [
                arrivals[bounds[p] : bounds[p + 1]],
                np.arange(arrived + 10 * p, arrived + 10 * p + data.draw(st.integers(0, 9))),
            ]
        )
        for p in range(kept, total)
    ]
    now_centres = np.concatenate([centres[:kept], moved, fresh])
    now_sizes = np.concatenate(
        [sizes[:kept], np.array([len(g) for g in grown], dtype=np.int64), fresh_sizes]
    )
    now_arrivals = np.concatenate([arrivals[: bounds[kept]], *grown, fresh_arrivals]).astype(
        np.int64
    )
    now_key = np.concatenate([key, np.arange(total, total + len(fresh), dtype=np.int64)])
    full = _match(mapper, now_centres, now_sizes, now_arrivals, last, now_key)
    # The kept ones the rest reaches go to the rest, their fits with them, until none is.
    settled = np.arange(kept)
    rest_pieces = np.concatenate([moved, fresh])
    rest_fits = last.place[kept:]
    while len(settled):
        rows = _near_rest(
            last.place[settled], centres[settled], rest_pieces, rest_fits, REACH + 1e-6
        )
        if not len(rows):
            break
        rest_pieces, rest_fits = centres[settled[rows]], last.place[settled[rows]]
        settled = np.delete(settled, rows)
    # Each settled piece takes its own fit (the one the last call left for it: its index).
    assert full[settled].tolist() == settled.tolist()


def test_a_piece_beside_a_settled_fit_is_caught() -> None:
    """The law above can fail: a piece of the rest within reach of a settled piece's fit, and
    a fit of the rest within reach of a settled piece, are both near; one beyond is not."""
    place = np.array([[0.0, 0.0], [10.0, 0.0]])
    centre = np.array([[0.1, 0.0], [10.1, 0.0]])
    near_fit = _near_rest(place, centre, np.array([[0.5, 0.5]]), np.empty((0, 2)), REACH)
    near_piece = _near_rest(place, centre, np.empty((0, 2)), np.array([[10.8, 0.0]]), REACH)
    far = _near_rest(place, centre, np.array([[5.0, 0.0]]), np.array([[5.0, 1.0]]), REACH)
    assert near_fit.tolist() == [0] and near_piece.tolist() == [1] and far.tolist() == []
