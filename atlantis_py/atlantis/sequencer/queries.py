"""Fact-database queries of the schemas: templates compiled once per binding and asked at a time.

A schema's query is a :class:`~.model.Template` whose bound variables are substituted before the
fact base compiles it; the compiled query is kept per template and binding, so a constraint
tested every cycle is compiled once. A query the fact base refuses is a ``bad_query``
:class:`~.errors.SchemaError` at the schema form that wrote it, with the fact base's message
alone (no second position inside the rendered text).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

from atlantis.sequencer.errors import ErrorCode, SchemaError
from atlantis.sequencer.model import Template, Value, Where

__all__ = ["FactsLike", "Queries", "QueryLike", "Solutions", "as_value", "refusal"]


class QueryLike(Protocol):
    """A compiled fact-database query (``atlantis.facts.Query``)."""

    def first(self, db: Any, now: float) -> Mapping[str, object] | None:
        """The first solution, or None."""

    def holds(self, db: Any, now: float) -> bool:
        """Whether it has a solution."""

    def solutions(self, db: Any, now: float) -> list[Mapping[str, object]]:
        """Every solution."""


class FactsLike(Protocol):
    """The fact database the sequencer needs (``atlantis.facts.FactBase``)."""

    def assert_fact(self, fact: Any, time: float = 0.0, lifetime: float | None = None) -> Any:
        """Add a ground fact."""

    def retract(self, pattern: str) -> int:
        """Remove the facts matching a pattern; their number."""

    def compile(self, text: str, filename: str = "<query>") -> Any:
        """A compiled query."""


#: Every solution of a query as a comparable value: a set of (variable, value) tuples, so two
#: askings compare equal exactly when they found the same answers, in whatever order.
Solutions = frozenset[tuple[tuple[str, Value], ...]]


def as_value(v: object) -> Value:
    """A solution's value as the schema language's value (anything else as its text)."""
    if isinstance(v, (bool, int, float, str)):
        return v
    return str(v)


def refusal(err: Exception) -> str:
    """The fact base's message without its own position (it would point into rendered text)."""
    message = getattr(err, "message", None)
    return str(message) if isinstance(message, str) and message else str(err)


class Queries:
    """The compiled queries of one sequencer over one fact base."""

    #: Compiled queries kept at most; past it the store starts afresh (bindings that differ
    #: every cycle, such as a time in a query, would otherwise grow it without end).
    LIMIT = 4096

    def __init__(self, facts: FactsLike) -> None:
        self.facts = facts
        self._compiled: dict[tuple[int, tuple[tuple[Value | None, type], ...]], Any] = {}
        self._keep: dict[int, Template] = {}

    def compile(self, template: Template, bindings: Mapping[str, Value]) -> Any:
        """The template compiled with ``bindings`` substituted (cached)."""
        key = (id(template), tuple((v, type(v)) for v in map(bindings.get, template.names)))
        q = self._compiled.get(key)
        if q is not None:
            return q
        text = template.render(bindings)
        try:
            q = self.facts.compile(text, template.where.filename)
        except SchemaError:
            raise
        except Exception as err:  # the fact base is a protocol: whatever it raises, say where
            raise _at(template.where, f"the fact base refuses {text}: {refusal(err)}") from None
        if len(self._compiled) > self.LIMIT:
            self._compiled.clear()
        self._compiled[key] = q
        self._keep[id(template)] = template  # ids stay unique while the template lives
        return q

    def first(
        self, template: Template, bindings: Mapping[str, Value], now: float
    ) -> dict[str, Value] | None:
        """The first solution, its values as schema values; None when there is none."""
        sol = self.compile(template, bindings).first(self.facts, now)
        if sol is None:
            return None
        return {k: as_value(v) for k, v in sol.items()}

    def holds(self, template: Template, bindings: Mapping[str, Value], now: float) -> bool:
        """Whether the query has a solution at ``now``."""
        return bool(self.compile(template, bindings).holds(self.facts, now))

    def solutions(self, template: Template, bindings: Mapping[str, Value], now: float) -> Solutions:
        """Every solution at ``now``, as a set (the value ``(changed? query)`` compares)."""
        found = self.compile(template, bindings).solutions(self.facts, now)
        return frozenset(tuple(sorted((k, as_value(v)) for k, v in sol.items())) for sol in found)


def _at(w: Where, message: str) -> SchemaError:
    return SchemaError(ErrorCode.BAD_QUERY, message, w.filename, w.line, w.column)
