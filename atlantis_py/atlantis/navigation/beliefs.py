"""What the navigator believes, read from the fact database: boulders that vision posts,
areas the robot marked impassable after bumping into them, and spin constraints (the corridor
planner's ``(spin b dir)``), and how much larger than its circle vision says a boulder may be
(``(boulder-margin b metres)``, when vision posts it). Nothing here reads the world face."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from atlantis.facts import generation_of

__all__ = [
    "BELIEF_PREDICATES",
    "BOULDER_QUERY",
    "IMPASSABLE_QUERY",
    "MARGIN_QUERY",
    "SPIN_QUERY",
    "BeliefReader",
    "Boulder",
    "FactsLike",
    "Spin",
    "believed_boulders",
    "boulder_margins",
    "given_spins",
    "spin_name",
    "spin_sign",
]

Spin = Literal["clockwise", "counterclockwise"]
"""Which way round a boulder: clockwise keeps it on the robot's right (5.3.1)."""

BOULDER_QUERY = "(boulder ?name ?x ?y ?radius)"
IMPASSABLE_QUERY = "(impassable ?name ?x ?y ?radius)"
SPIN_QUERY = "(spin ?name ?direction)"
MARGIN_QUERY = "(boulder-margin ?name ?metres)"


class FactsLike(Protocol):
    """The fact database as the navigator uses it (``atlantis.facts.FactBase``)."""

    def query(self, query: str) -> Any:
        """Every solution of a query, as mappings from variable names to values."""


@dataclass(frozen=True)
class Boulder:
    """A circle the robot keeps out of: seen (``boulder``) or bumped into (``impassable``)."""

    name: str
    x: float
    y: float
    radius: float
    sensed: bool = False


def _solutions(facts: FactsLike, query: str) -> Iterable[dict[str, Any]]:
    for row in facts.query(query):
        yield {str(k).lstrip("?"): v for k, v in dict(row).items()}


def believed_boulders(facts: FactsLike) -> list[Boulder]:
    """Every boulder vision posted and every impassable mark, by name (so the order, and so
    the field, is the same from run to run)."""
    out: dict[str, Boulder] = {}
    for query, sensed in ((BOULDER_QUERY, False), (IMPASSABLE_QUERY, True)):
        for s in _solutions(facts, query):
            r = float(s["radius"])
            if r > 0.0:
                name = str(s["name"])
                out[name] = Boulder(name, float(s["x"]), float(s["y"]), r, sensed)
    return [out[k] for k in sorted(out)]


def boulder_margins(facts: FactsLike) -> dict[str, float]:
    """How much larger than its fitted circle each boulder may be, by name, from vision's
    ``(boulder-margin b metres)`` (a fit to the side the cameras saw is biased small); a
    boulder without one has none."""
    margins: dict[str, float] = {}
    for s in _solutions(facts, MARGIN_QUERY):
        metres = float(s["metres"])
        if metres > 0.0:
            margins[str(s["name"])] = metres
    return margins


def given_spins(facts: FactsLike) -> dict[str, Spin]:
    """The spins the corridor planner constrains, ``(spin b clockwise|counterclockwise)``."""
    spins: dict[str, Spin] = {}
    for s in _solutions(facts, SPIN_QUERY):
        d = str(s["direction"])
        if d in ("clockwise", "counterclockwise"):
            spins[str(s["name"])] = "clockwise" if d == "clockwise" else "counterclockwise"
    return spins


#: The predicates the beliefs are read from: a change of any other fact leaves them.
BELIEF_PREDICATES = ("boulder", "impassable", "spin", "boulder-margin")


class BeliefReader:
    """The beliefs above, read again only when their facts have changed (the fact base's
    ``generation_of`` their predicates, else its ``generation``): the navigator asks for them
    twice a second and they change only when vision posts, a mark is made or the corridor
    planner spins a boulder, while the robot's position changes the base every few cycles; a
    rebuild of every boulder believed costs more as the map grows. A fact base that does not
    count its changes is read every time."""

    def __init__(self) -> None:
        self._source: FactsLike | None = None
        self._generation: int | None = None
        self._boulders: list[Boulder] | None = None
        self._margins: dict[str, float] | None = None
        self._spins: dict[str, Spin] | None = None

    def _current(self, facts: FactsLike) -> None:
        generation = generation_of(facts, *BELIEF_PREDICATES)
        if generation is None or facts is not self._source or generation != self._generation:
            self._source, self._generation = facts, generation
            self._boulders = self._margins = self._spins = None

    def version(self, facts: FactsLike) -> int | None:
        """What changes whenever the beliefs' facts do; None for a base that does not say."""
        self._current(facts)
        return self._generation

    def boulders(self, facts: FactsLike) -> list[Boulder]:
        """``believed_boulders(facts)``."""
        self._current(facts)
        if self._boulders is None:
            self._boulders = believed_boulders(facts)
        return list(self._boulders)

    def margins(self, facts: FactsLike) -> dict[str, float]:
        """``boulder_margins(facts)``."""
        self._current(facts)
        if self._margins is None:
            self._margins = boulder_margins(facts)
        return dict(self._margins)

    def spins(self, facts: FactsLike) -> dict[str, Spin]:
        """``given_spins(facts)``."""
        self._current(facts)
        if self._spins is None:
            self._spins = given_spins(facts)
        return dict(self._spins)


def spin_sign(spin: Spin) -> int:
    """+1 counter-clockwise, -1 clockwise (the kernels' convention)."""
    return 1 if spin == "counterclockwise" else -1


def spin_name(sign: int) -> Spin:
    """The spin of a kernel's sign."""
    return "counterclockwise" if sign >= 0 else "clockwise"
