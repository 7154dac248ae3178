"""Feeds a mission declares: reports the robot receives from outside its own sensors.

Gat 1991, 5.4.3.1: "The rover is informed of how many rocks are available at any given time."
The simulator's robot face has no such sensor, so the missions layer, which alone sees the
world face, relays it as a declared feed (``[[feed]] kind = "quarries"``, every ``period``
seconds) that a builder reads through its ``report(now)``; the deciding layers never see the
world face itself. The quarries' names, colours and places are the world file's (the
appendix's robot "knows ... the location of the rock sources"); a quarry of several colours is
reported by its first.

Orders (5.4.3.1: "Orders for rock samples could be received at any time") are a feed too: the
mission's ``[[order]]`` tables, each told to the robot at its ``arrives`` time
(:class:`OrderFeed`); the situation process posts an order when it arrives, so the planner sees
it as it sees the robot's sensors, not as a fact the mission file put in the database.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["ArrivingOrder", "OrderFeed", "QuarryFeed", "QuarryReport"]

ArrivingOrder = tuple[float, str, str, int, str]
"""One order of the order feed: when it arrives, name, colour, count, destination."""

QuarryReport = tuple[str, str, int, float, float]
"""One quarry in a report: name, colour, rocks waiting, x, y."""


class QuarryFeed:
    """The quarries' stock as reported every ``period`` seconds: ``report(now)`` is the last
    report made at or before ``now`` (its time, and one :data:`QuarryReport` a quarry)."""

    def __init__(self, world: Any, world_file: Path, period: float) -> None:
        table = tomllib.loads(world_file.read_text(encoding="utf-8"))
        self.quarries = [
            (str(q["name"]), str(q["colours"][0]), float(q["center"][0]), float(q["center"][1]))
            for q in table.get("quarry", [])
        ]
        self.world = world
        self.period = period
        self.last: tuple[float, list[QuarryReport]] | None = None

    def report(self, now: float) -> tuple[float, list[QuarryReport]] | None:
        """The latest report by ``now`` (taken when first asked for after its time)."""
        made = math.floor(now / self.period + 1e-9) * self.period
        if self.last is None or made > self.last[0]:
            rocks = list(self.world.quarry_rocks())
            self.last = (
                made,
                [
                    (n, c, int(r), x, y)
                    for (n, c, x, y), r in zip(self.quarries, rocks, strict=True)
                ],
            )
        return self.last


class OrderFeed:
    """Orders that reach the robot during the run: ``report(now)`` is every order arrived by
    ``now``, in the order they arrive (ties by name), so a reader posts each once."""

    def __init__(self, orders: Sequence[ArrivingOrder]) -> None:
        self.orders = sorted(orders, key=lambda o: (o[0], o[1]))

    def report(self, now: float) -> list[ArrivingOrder]:
        """The orders arrived at or before ``now``."""
        return [o for o in self.orders if o[0] <= now + 1e-9]
