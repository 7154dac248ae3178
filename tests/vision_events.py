"""What vision had told the robot by a given time, read back from a run's events: the tests of
Robbie's missions check contacts against it (never against a boulder the robot had not seen)."""

from __future__ import annotations

from typing import Any

__all__ = ["believed_before"]


def believed_before(events: list[dict[str, Any]], t: float) -> list[tuple[float, float, float]]:
    """The boulders vision had posted by time t, by name: its first post replaces every
    boulder, later ones retract a boulder by name (``(boulder b7 ?_ ?_ ?_)``) and assert the
    new or moved ones (atlantis.deliberative.vision.ChangePoster)."""
    latest: dict[str, tuple[float, float, float]] = {}
    for e in events:
        if float(e["time"]) > t:
            break
        if e["event"] == "process-result" and e.get("process") == "vision":
            for pattern in e.get("retracts", []):
                words = str(pattern).strip("()").split()
                if words[:1] == ["boulder"]:
                    if words[1].startswith("?"):
                        latest.clear()
                    else:
                        latest.pop(words[1], None)
            for fact in e.get("asserts", []):
                if str(fact).startswith("(boulder "):
                    _, name, x, y, r = str(fact).strip("()").split()
                    latest[name] = (float(x), float(y), float(r))
    return [latest[k] for k in sorted(latest)]
