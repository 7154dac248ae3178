"""The fact database: the shared "blackboard" beneath the sequencer and the deliberative layer.

The sequencer's conditions query it; deliberative processes post into it. Facts are ground
terms with the simulated time they were asserted and an optional lifetime, after which they are
stale and never match (sensory state goes stale). Queries are logic patterns with variables,
conjunction, negation as failure, disjunction, comparisons and arithmetic, compiled once into a
plan in the Rust core and evaluated many times.

>>> from atlantis.facts import FactBase
>>> db = FactBase()
>>> db.assert_fact("(at robot home-base) (rock-count blue 5) (rock-count red 2)")
3
>>> db.assert_fact(("at", "box", "hall"), time=1.0, lifetime=10.0)
1
>>> db.query("(and (rock-count ?color ?n) (> ?n 3))")
[{'color': 'blue', 'n': 5}]
>>> db.holds("(at box hall)", now=12.0)
False
>>> q = db.compile("(and (at ?who ?where) (not (at ?who home-base)))")
>>> q.solutions(db, now=5.0)
[{'who': 'box', 'where': 'hall'}]
>>> db.retract("(rock-count ?_ ?_)")
2
>>> db.facts()
['(at robot home-base)', '(at box hall)']

The query language (``?x`` a variable, ``?_`` or ``_`` an anonymous one):

- a pattern ``(at robot ?place)``; ``(and q ...)``; ``(or q ...)``; ``(not q ...)``;
- ``(< a b)`` ``(<= a b)`` ``(> a b)`` ``(>= a b)`` on numbers, ``(= a b)`` ``(/= a b)`` on any
  terms, with arithmetic ``(+ a ...)`` ``(- a b)`` ``(* a ...)`` ``(/ a b)`` inside;
- ``(bind ?x expr)``, ``(count ?n q ...)``, ``(true)``, ``(false)``.

Conjuncts run in the order written (the author controls the join order); comparisons and
``bind`` run as soon as the variables they read are bound. Solutions come in a deterministic
order, that of the facts' insertion. Every solution binds every variable outside ``not`` and
``count``; a query where that could fail is refused. Symbols and strings both come back as
``str``. In a fact tuple a ``str`` is a symbol, folded to lower case as the reader folds symbols.
A malformed fact or query raises :class:`atlantis.errors.QueryError` with its line and column.
"""

from typing import Any

from atlantis._core import FactBase, Query, QueryError, compile_query

compile = compile_query

__all__ = ["FactBase", "Query", "QueryError", "compile", "generation_of"]


def generation_of(facts: Any, *predicates: str) -> int | None:
    """What changes when the facts of ``predicates`` do: the base's ``generation_of``, else
    its ``generation`` (which changes with every fact); None for a base (a test's stand-in)
    that does not count its changes. What is read from a few predicates is kept until then."""
    of = getattr(facts, "generation_of", None)
    if of is not None:
        return int(of(*predicates))
    generation = getattr(facts, "generation", None)
    return None if generation is None else int(generation)
