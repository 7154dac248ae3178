"""A martian followed on the orbiter's feed (Gat 1991, 5.4.3.1: "The locations of all the
martians in the world are known to the rover. (Perhaps there is an imaging orbiter tracking the
elusive creatures.)"): its last report, and the velocity the last two give.

The situation process of the deliberative layer (what the task planner sees) and the interceptor
of the navigation layer (a chase) both follow martians, and neither may import the other
(ARCHITECTURE.md, "Three structural rules"), so the track sits beneath both, beside
:mod:`atlantis.engines`. Martians move in straight lines at constant velocities between their
turns, so a track extrapolates linearly from its last report.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MartianTrack"]

Point = tuple[float, float]


@dataclass(frozen=True)
class MartianTrack:
    """The last report of a martian (``x``, ``y`` when ``seen``), its velocity from the report
    before (zero after the first), and how many reports it has had."""

    x: float
    y: float
    seen: float
    vx: float = 0.0
    vy: float = 0.0
    reports: int = 1

    def at(self, t: float) -> Point:
        """Where the track puts the martian at time ``t`` (reports are late: ``t`` is later)."""
        return (self.x + self.vx * (t - self.seen), self.y + self.vy * (t - self.seen))

    def then(self, x: float, y: float, seen: float) -> MartianTrack:
        """The track after a later report, its velocity from this one to that; an earlier or
        repeated report leaves it as it is."""
        if seen <= self.seen:
            return self
        dt = seen - self.seen
        return MartianTrack(x, y, seen, (x - self.x) / dt, (y - self.y) / dt, self.reports + 1)
