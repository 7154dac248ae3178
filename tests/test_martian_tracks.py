"""The one martian track beneath the deciding layers (atlantis/martian_tracks.py): the laws of a
straight-line track, and both its users (the situation process, the interceptor) keeping it."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from atlantis.facts import FactBase
from atlantis.martian_tracks import MartianTrack

coord = st.floats(-50.0, 50.0)
times = st.floats(0.0, 1e4)


@given(coord, coord, times, coord, coord, st.floats(0.5, 600.0))
def test_a_later_report_passes_through_both_reports(
    x: float, y: float, seen: float, x2: float, y2: float, dt: float
) -> None:
    first = MartianTrack(x, y, seen)
    track = first.then(x2, y2, seen + dt)
    assert track.reports == 2
    assert track.at(seen + dt) == pytest.approx((x2, y2), abs=1e-9)
    assert track.at(seen) == pytest.approx((x, y), abs=1e-6)
    # An earlier or repeated report changes nothing.
    assert track.then(0.0, 0.0, seen) is track and track.then(1.0, 1.0, seen + dt) is track


def test_both_layers_follow_martians_on_the_one_track() -> None:
    from atlantis.deliberative import situation
    from atlantis.navigation import intercept

    class Face:
        def martians(self) -> list[tuple[str, float, float, float]]:
            return [("martian-1", 40.0, 30.0, 0.0)]  # far: nothing to aim at

    chase = intercept.Interceptor(Face())  # type: ignore[arg-type]
    chase._observe()
    assert isinstance(chase.tracks["martian-1"], MartianTrack)
    seen = situation.Situation(Face(), situation.SituationConfig(), {})
    seen.values = {"_odo_heading": 0.0}
    seen._martians(1.0, (0.0, 0.0), None, FactBase(), [], [])
    assert isinstance(seen.tracks["martian_1"], MartianTrack)
    # Neither keeps a track of its own any more.
    assert not hasattr(situation, "_Track") and not hasattr(intercept, "_Track")
