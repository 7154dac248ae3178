"""What vision had told the robot by a given time, read back from a run's events: the tests of
Robbie's missions check contacts against it (never against a boulder the robot had not seen)."""

from __future__ import annotations

from typing import Any

from atlantis.missions.seen import reported_before

__all__ = ["believed_before"]


def believed_before(events: list[dict[str, Any]], t: float) -> list[tuple[float, float, float]]:
    """The boulders vision had posted by time t, by name: its first post replaces every
    boulder, later ones retract a boulder by name (``(boulder b7 ?_ ?_ ?_)``) and assert the
    new or moved ones (atlantis.deliberative.vision.ChangePoster)."""
    return reported_before(events, [t])[0]
