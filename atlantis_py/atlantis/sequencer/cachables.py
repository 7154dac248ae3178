"""Cachable computations (Gat 1991, 2.2.7): a value kept until its recompute test says otherwise.

A cachable is one permanent state variable, as in the thesis: the first call computes the value
(the first solution of its query) and keeps it; a later call evaluates the recompute test and
returns the kept value unless the test holds. ``(changed? expression)`` holds when the
expression's value differs from what it was when the value was last computed; the expression is
a term (a value or one of the cachable's ``?parameters``, so a call with other arguments
recomputes) or a fact-database query (its value is the set of its solutions, so a new fact the
query finds, or a count that moved, recomputes). ``(elapsed-time)`` is the time since then.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from atlantis.sequencer.errors import SequencerError
from atlantis.sequencer.model import Cachable, RecomputeTest, Value, Var
from atlantis.sequencer.queries import Queries, Solutions

__all__ = ["CachableStore", "changed_expressions"]

#: What ``(changed? expression)`` compares: a term's value or a query's solutions.
Observed = Value | Solutions | None

_ELAPSED: dict[str, Callable[[float, float], bool]] = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "=": lambda a, b: a == b,
    "/=": lambda a, b: a != b,
}


@dataclass(frozen=True)
class _Kept:
    """A cachable's state: its value, when it was computed, what its changed? forms saw then."""

    value: Value
    time: float
    observed: tuple[Observed, ...]


def changed_expressions(test: RecomputeTest) -> Iterator[RecomputeTest]:
    """The ``changed?`` nodes of a recompute test, in reading order."""
    if test.op == "changed":
        yield test
    for k in test.children:
        yield from changed_expressions(k)


class CachableStore:
    """The kept values of a library's cachables, over the sequencer's queries.

    ``emit(kind, depth, **data)`` records a ``cachable`` event each time a value is computed.
    """

    def __init__(
        self,
        cachables: Mapping[str, Cachable],
        queries: Queries,
        externals: Mapping[str, Callable[[], bool]],
        emit: Callable[..., None],
    ) -> None:
        self.cachables = cachables
        self.queries = queries
        self.externals = externals
        self.emit = emit
        self._kept: dict[str, _Kept] = {}

    def value(self, c: Cachable, args: tuple[Value, ...], now: float) -> Value | None:
        """The cachable's value at ``now``, recomputed when its test says so; None when its
        query has no solution and it has no default."""
        if len(args) != len(c.params):
            raise SequencerError(
                f"cachable {c.name} takes {len(c.params)} arguments, given {len(args)}"
            )
        bindings = dict(zip(c.params, args, strict=True))
        nodes = list(changed_expressions(c.recompute))
        observed = tuple(self._observe(n, bindings, now) for n in nodes)
        kept = self._kept.get(c.name)
        if kept is not None:
            seen = {
                id(n): (old, new)
                for n, old, new in zip(nodes, kept.observed, observed, strict=True)
            }
            if not self._test(c.recompute, bindings, kept, seen, now):
                return kept.value
        sol = self.queries.first(c.query, bindings, now)
        value = sol[c.result] if sol is not None and c.result in sol else c.default
        if value is None:
            return None
        self._kept[c.name] = _Kept(value, now, observed)
        self.emit("cachable", 0, cachable=c.name, args=list(args), value=value)
        return value

    def reset(self, name: str) -> None:
        """Forget a cachable's value, so its next call recomputes."""
        self._kept.pop(name, None)

    def _observe(self, node: RecomputeTest, bindings: Mapping[str, Value], now: float) -> Observed:
        if node.query is not None:
            return self.queries.solutions(node.query, bindings, now)
        t = node.term
        return bindings.get(t.name) if isinstance(t, Var) else t

    def _test(
        self,
        test: RecomputeTest,
        b: Mapping[str, Value],
        kept: _Kept,
        seen: Mapping[int, tuple[Observed, Observed]],
        now: float,
    ) -> bool:
        op = test.op
        if op == "and":
            return all(self._test(k, b, kept, seen, now) for k in test.children)
        if op == "or":
            return any(self._test(k, b, kept, seen, now) for k in test.children)
        if op == "not":
            return not self._test(test.children[0], b, kept, seen, now)
        if op == "const":
            return test.const
        if op == "changed":
            old, new = seen[id(test)]
            return _differ(old, new)
        if op == "elapsed":
            return _ELAPSED[test.compare](now - kept.time, test.number)
        if op == "holds":
            assert test.query is not None
            return self.queries.holds(test.query, b, now)
        if op == "external":
            f = self.externals.get(test.name)
            if f is None:
                raise SequencerError(
                    f"the recompute test calls {test.name}, which is not registered in externals"
                )
            return bool(f())
        raise AssertionError(op)


def _differ(old: Any, new: Any) -> bool:
    """Whether a changed? form saw another value; 1 and 1.0 are one value, True and 1 are not."""
    return bool(old != new or isinstance(old, bool) != isinstance(new, bool))
