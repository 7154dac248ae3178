"""The corridor planner's ways over unknown ground (angular shadows, Dijkstra from the route
points) are the plain way's (every pair against every boulder, Floyd-Warshall)."""

from __future__ import annotations

import sys
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

from corridor_distances import plain_unknown_ground_distances

from atlantis.deliberative.corridor_planner import (
    generate_corridor_instance,
    unknown_ground_distances,
)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 100_000),
    boulders=st.integers(0, 30),
    corridors=st.integers(1, 4),
    size=st.sampled_from([12.0, 20.0, 30.0]),
)
def test_the_fast_ways_are_the_plain_ways(
    seed: int, boulders: int, corridors: int, size: float
) -> None:
    instance = generate_corridor_instance(
        seed=seed, boulders=boulders, corridors=corridors, size=size
    )
    fast = unknown_ground_distances(instance)
    plain = plain_unknown_ground_distances(instance)
    assert fast.keys() == plain.keys()
    for pair, length in plain.items():
        assert abs(fast[pair] - length) <= 1e-9, pair


def test_a_dense_field_still_agrees() -> None:
    instance = generate_corridor_instance(seed=7, boulders=60, corridors=4)
    fast = unknown_ground_distances(instance)
    plain = plain_unknown_ground_distances(instance)
    assert fast.keys() == plain.keys() and len(fast) > 0
    assert max(abs(fast[k] - plain[k]) for k in fast) <= 1e-9
