"""What vision had told the robot by a given time, read back from a run's events: the tests of
Robbie's missions check contacts against it (never against a boulder the robot had not seen)."""

from __future__ import annotations

from typing import Any

__all__ = ["believed_before"]


def believed_before(events: list[dict[str, Any]], t: float) -> list[tuple[float, float, float]]:
    """The boulders vision had posted by time t (the last post before it: it reposts all)."""
    latest: list[tuple[float, float, float]] = []
    for e in events:
        if float(e["time"]) > t:
            break
        if e["event"] == "process-result" and e.get("process") == "vision":
            # Vision posts its views, (scanned ...), apart from its boulders.
            boulders = [str(f) for f in e.get("asserts", []) if str(f).startswith("(boulder ")]
            if boulders or any(str(r).startswith("(boulder") for r in e.get("retracts", [])):
                latest = []
                for fact in boulders:
                    _, _name, x, y, r = fact.strip("()").split()
                    latest.append((float(x), float(y), float(r)))
    return latest
