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

from collections.abc import Callable, Iterable
from dataclasses import dataclass

__all__ = ["MARTIAN_RADIUS", "MartianFeed", "MartianTrack"]

#: A martian's radius, m (the simulator's 0.5 m ball).
MARTIAN_RADIUS = 0.5

Point = tuple[float, float]
#: One report of the orbiter's feed, as a robot face gives it: name, x, y, the time it was seen.
Report = tuple[str, float, float, float]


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


class MartianFeed:
    """The orbiter's feed followed: each martian's track from the reports ``feed()`` gives
    (the face's ``martians``, its latest report of each), read again at every :meth:`at`."""

    def __init__(self, feed: Callable[[], Iterable[Report] | None]) -> None:
        self._feed = feed
        self.tracks: dict[str, MartianTrack] = {}

    def at(self, t: float) -> list[tuple[str, float, float]]:
        """Every martian reported so far, by name, where its track puts it at ``t`` (never
        before its last report)."""
        for name, x, y, seen in self._feed() or ():
            track = self.tracks.get(name)
            self.tracks[name] = (
                MartianTrack(float(x), float(y), float(seen))
                if track is None
                else track.then(float(x), float(y), float(seen))
            )
        return [
            (name, *track.at(max(t, track.seen))) for name, track in sorted(self.tracks.items())
        ]
