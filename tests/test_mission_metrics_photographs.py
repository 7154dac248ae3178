"""The photographs a run counts (atlantis.missions.metrics.martians_pictured): the martians
the world pictured, each once."""

from __future__ import annotations

from typing import Any

from hypothesis import given
from hypothesis import strategies as st

from atlantis.missions.metrics import martians_pictured


def _shot(t: float, name: str) -> dict[str, Any]:
    return {"time": t, "kind": "photograph", "detail": name, "position": (0.0, 0.0)}


def test_a_martian_pictured_again_while_aiming_at_another_counts_once() -> None:
    # Rocks and martians seed 7: aimed at martian-2, out of view, the head pictured martian-5,
    # already photographed, every cycle for 16 s.
    events = [_shot(7609.5, "martian-5")]
    events += [_shot(9594.5 + 0.5 * i, "martian-5") for i in range(33)]
    events += [_shot(9627.0, "martian-2"), {"time": 9700.0, "kind": "fuel_out", "detail": ""}]
    assert martians_pictured(events) == 2


@given(st.lists(st.sampled_from([f"martian-{i}" for i in range(1, 6)]), max_size=40))
def test_the_count_is_the_martians_named_whatever_the_order_and_repeats(names: list[str]) -> None:
    events = [_shot(float(t), n) for t, n in enumerate(names)]
    assert martians_pictured(events) == len(set(names))
    assert martians_pictured(list(reversed(events))) == martians_pictured(events + events)
