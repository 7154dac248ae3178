#!/usr/bin/env python3
"""How fast are the sequencer's conditions: logic queries over the fact database?

A database of 10,000 facts over 20 predicates, ``(pK eI eJ n)`` with 100 entities and n in
0..99, and 100 different conjunctive queries of one to three patterns plus a comparison or a
negation (deterministic from ``--seed``), the load of conditions one sequencer cycle evaluates.
They are evaluated, in this one run:

(a) by ``atlantis.facts``: each query compiled once into a plan, then ``Query.solutions`` (every
    solution, as dicts) and ``Query.holds`` (stop at the first; what a condition needs);
(b) by the baseline: a plain Python matcher with the same index the Rust store keeps, a dict
    from (predicate, first argument) to facts beside one from predicate to facts, used whenever
    a pattern's first argument is a constant or already bound; comparisons and negations are
    checked on each complete binding. This is the matcher a competent engineer would write;
(c) the same matcher with the per-predicate dict only, for scale.

The solution counts of (a), (b) and (c) must agree. Printed: the cost of one query (µs, the
mean over the 100), the cost of all 100, and each baseline's cost against (a), all measured.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from atlantis.facts import FactBase, compile

Atom = str | int
Fact = tuple[Atom, ...]
Binding = dict[str, Atom]

OPS: dict[str, Callable[[int, int], bool]] = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
}


@dataclass(frozen=True)
class Comparison:
    """``(op (+ vars...) const)``; one variable is written bare."""

    op: str
    variables: tuple[str, ...]
    const: int

    def holds(self, b: Binding) -> bool:
        total = 0
        for v in self.variables:
            value = b[v]
            assert isinstance(value, int)
            total += value
        return OPS[self.op](total, self.const)

    def render(self) -> str:
        lhs = self.variables[0] if len(self.variables) == 1 else f"(+ {' '.join(self.variables)})"
        return f"({self.op} {lhs} {self.const})"


@dataclass(frozen=True)
class Condition:
    """Patterns (tuples whose ``?`` strings are variables), then a comparison or a negation."""

    patterns: tuple[Fact, ...]
    comparison: Comparison | None = None
    negation: Fact | None = None

    def render(self) -> str:
        parts = ["(" + " ".join(str(t) for t in p) + ")" for p in self.patterns]
        if self.comparison is not None:
            parts.append(self.comparison.render())
        if self.negation is not None:
            parts.append("(not (" + " ".join(str(t) for t in self.negation) + "))")
        return "(and " + " ".join(parts) + ")"


# --------------------------------------------------------------------------- the workload


def make_facts(n: int, predicates: int, entities: int, rng: random.Random) -> list[Fact]:
    seen: set[Fact] = set()
    facts: list[Fact] = []
    while len(facts) < n:
        f: Fact = (
            f"p{rng.randrange(predicates)}",
            f"e{rng.randrange(entities)}",
            f"e{rng.randrange(entities)}",
            rng.randrange(100),
        )
        if f not in seen:
            seen.add(f)
            facts.append(f)
    return facts


def make_conditions(n: int, predicates: int, entities: int, rng: random.Random) -> list[Condition]:
    def p() -> str:
        return f"p{rng.randrange(predicates)}"

    def e() -> str:
        return f"e{rng.randrange(entities)}"

    out: list[Condition] = []
    for i in range(n):
        kind = i % 6
        t = rng.randrange(100)
        if kind == 0:  # one indexed pattern and a comparison
            c = Condition(((p(), e(), "?y", "?n"),), Comparison(">", ("?n",), t))
        elif kind == 1:  # a join on the first argument and a comparison
            c = Condition(
                ((p(), e(), "?y", "?n"), (p(), "?y", "?z", "?m")), Comparison("<", ("?m",), t)
            )
        elif kind == 2:  # a join and a negation
            c = Condition(
                ((p(), e(), "?y", "?n"), (p(), "?y", "?z", "?m")),
                negation=(p(), "?z", "?_", "?_"),
            )
        elif kind == 3:  # a chain of three and arithmetic
            c = Condition(
                ((p(), e(), "?y", "?n"), (p(), "?y", "?z", "?m"), (p(), "?z", "?w", "?k")),
                Comparison(">", ("?n", "?k"), 100 + t),
            )
        elif kind == 4:  # a scan on the second argument and a negation
            j = e()
            c = Condition(((p(), "?x", j, "?n"),), negation=(p(), "?x", j, "?_"))
        else:  # a scan of one predicate with a selective comparison
            c = Condition(((p(), "?x", "?y", "?n"),), Comparison(">=", ("?n",), 97))
        out.append(c)
    return out


# --------------------------------------------------------------------------- the baseline


def unify(pattern: Fact, fact: Fact, b: Binding) -> Binding | None:
    if len(pattern) != len(fact):
        return None
    out = b
    for term, value in zip(pattern, fact, strict=True):
        if isinstance(term, str) and term.startswith("?"):
            if term == "?_":
                continue
            if term in out:
                if out[term] != value:
                    return None
            else:
                if out is b:
                    out = dict(b)
                out[term] = value
        elif term != value:
            return None
    return out


Candidates = Callable[[Fact, Binding], Sequence[Fact]]


def solve_plain(c: Condition, candidates: Candidates) -> list[Binding]:
    """Every binding of ``c``'s patterns, depth first, then its comparison and negation."""

    def go(i: int, b: Binding) -> Iterator[Binding]:
        if i == len(c.patterns):
            yield b
            return
        for f in candidates(c.patterns[i], b):
            m = unify(c.patterns[i], f, b)
            if m is not None:
                yield from go(i + 1, m)

    out = []
    for b in go(0, {}):
        if c.comparison is not None and not c.comparison.holds(b):
            continue
        if c.negation is not None:
            neg = c.negation
            if any(unify(neg, f, b) is not None for f in candidates(neg, b)):
                continue
        out.append(b)
    return out


def first_argument_index(facts: Sequence[Fact]) -> Candidates:
    """Candidates by (predicate, first argument) when the first argument is known, else by
    predicate: the index the Rust store keeps."""
    by_pred: dict[Atom, list[Fact]] = {}
    by_first: dict[tuple[Atom, Atom], list[Fact]] = {}
    for f in facts:
        by_pred.setdefault(f[0], []).append(f)
        by_first.setdefault((f[0], f[1]), []).append(f)
    none: list[Fact] = []

    def candidates(pattern: Fact, b: Binding) -> Sequence[Fact]:
        first = pattern[1]
        if isinstance(first, str) and first.startswith("?"):
            if first == "?_" or first not in b:
                return by_pred.get(pattern[0], none)
            first = b[first]
        return by_first.get((pattern[0], first), none)

    return candidates


def predicate_index(facts: Sequence[Fact]) -> Candidates:
    """Candidates by predicate alone."""
    by_pred: dict[Atom, list[Fact]] = {}
    for f in facts:
        by_pred.setdefault(f[0], []).append(f)
    none: list[Fact] = []
    return lambda pattern, _b: by_pred.get(pattern[0], none)


# --------------------------------------------------------------------------- timing


def best_of(rounds: int, f: Callable[[], object]) -> float:
    """The fastest of `rounds` runs of f, in seconds."""
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--facts", type=int, default=10_000, help="facts in the database")
    parser.add_argument("--predicates", type=int, default=20, help="distinct predicates")
    parser.add_argument("--entities", type=int, default=100, help="distinct entity symbols")
    parser.add_argument("--queries", type=int, default=100, help="conditions in one cycle")
    parser.add_argument("--rounds", type=int, default=200, help="timed rounds of (a)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the workload")
    parser.add_argument(
        "--quick", action="store_true", help="fewer timed rounds (the same work, measured)"
    )
    args = parser.parse_args(argv)
    rounds = 20 if args.quick else args.rounds
    rng = random.Random(args.seed)
    facts = make_facts(args.facts, args.predicates, args.entities, rng)
    conditions = make_conditions(args.queries, args.predicates, args.entities, rng)

    db = FactBase()
    t0 = time.perf_counter()
    db.assert_fact(list(facts))
    load_s = time.perf_counter() - t0
    compiled = [compile(c.render()) for c in conditions]
    t0 = time.perf_counter()
    for c in conditions:
        compile(c.render())
    compile_s = time.perf_counter() - t0

    counts = [len(q.solutions(db)) for q in compiled]
    solutions_s = best_of(rounds, lambda: [q.solutions(db) for q in compiled])
    holds_s = best_of(rounds, lambda: [q.holds(db) for q in compiled])
    per_query = [
        best_of(max(3, rounds // 4), lambda q=q: q.solutions(db))  # type: ignore[misc]
        for q in compiled
    ]

    indexed = first_argument_index(facts)
    by_predicate = predicate_index(facts)
    baseline_rounds = 3 if args.quick else 5
    indexed_s = best_of(baseline_rounds, lambda: [solve_plain(c, indexed) for c in conditions])
    scan_s = best_of(baseline_rounds, lambda: [solve_plain(c, by_predicate) for c in conditions])
    indexed_counts = [len(solve_plain(c, indexed)) for c in conditions]
    scan_counts = [len(solve_plain(c, by_predicate)) for c in conditions]
    if indexed_counts != counts or scan_counts != counts:
        print("MISMATCH: the solution counts of the database and the baselines differ")
        return 1

    n = len(conditions)
    print(f"fact database: {len(db)} facts over {args.predicates} predicates")
    print(f"  loaded in {load_s * 1e3:.1f} ms; {n} queries compiled in {compile_s * 1e3:.2f} ms")
    print(f"  solutions per query: median {statistics.median(counts)}, total {sum(counts)}")
    print("(a) atlantis.facts, compiled plans")
    print(f"  one query, every solution:    {solutions_s / n * 1e6:8.2f} µs (mean of {n})")
    print(
        f"                               {statistics.median(per_query) * 1e6:8.2f} µs median, "
        f"{max(per_query) * 1e6:.2f} µs slowest"
    )
    print(f"  one query, holds:             {holds_s / n * 1e6:8.2f} µs (mean of {n})")
    print(f"  all {n}, every solution:       {solutions_s * 1e3:8.3f} ms")
    print(f"  all {n}, holds (cycle load):   {holds_s * 1e3:8.3f} ms")
    print("(b) baseline: Python matcher, (predicate, first argument) index as the store's")
    print(f"  all {n}:                       {indexed_s * 1e3:8.1f} ms")
    print("(c) Python matcher over per-predicate lists")
    print(f"  all {n}:                       {scan_s * 1e3:8.1f} ms")
    print(f"ratio (b)/(a), every solution:  {indexed_s / solutions_s:10.1f}x  (the baseline)")
    print(f"ratio (c)/(a), every solution:  {scan_s / solutions_s:10.1f}x")
    verdict = "met" if holds_s < 1e-3 and solutions_s < 1e-3 else "NOT met"
    print(f"goal (the {n} conditions under 1 ms): {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
