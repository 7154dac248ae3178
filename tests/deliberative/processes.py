"""Deliberative processes for the tests and the test missions: digits of pi (never ends), the
pigeonhole problem (never ends in practice), a small tour optimisation (several improving
models) and processes that fail."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import clingo

from atlantis.deliberative import ClingoComputation, Found, GeneratorComputation

closed: list[str] = []
"""Names of generator processes whose generator has been closed (the engine is gone)."""


def pi_digits() -> Iterator[int]:
    """The decimal digits of pi, for ever (Gibbons's unbounded spigot)."""
    q, r, t, k, n, m = 1, 0, 1, 1, 3, 3
    while True:
        if 4 * q + r - t < n * t:
            yield n
            q, r, n = 10 * q, 10 * (r - n * t), (10 * (3 * q + r)) // t - 10 * n
        else:
            q, r, t, k, n, m = (
                q * k,
                (2 * q + r) * m,
                t * m,
                k + 1,
                (q * (7 * k + 2) + r * m) // (t * m),
                m + 2,
            )


def pi_steps(every: int) -> Iterator[int | Found]:
    """One unit a digit; every ``every`` digits the count so far is posted."""
    try:
        for i, _ in enumerate(pi_digits(), start=1):
            yield 1
            if i % every == 0:
                yield Found([f"(pi-digits {i})"], ["(pi-digits ?_)"])
    finally:
        closed.append("pi")


def pi(args: tuple[Any, ...], facts: Any, now: float) -> GeneratorComputation:
    """``(start-process pi [every])``: digits of pi until stopped."""
    every = int(args[0]) if args else 10
    return GeneratorComputation(pi_steps(every), unit="digits")


def broken_steps(after: int) -> Iterator[int | Found]:
    yield Found(["(broken-started)"])
    yield after
    raise ValueError("the map is inconsistent")


def broken(args: tuple[Any, ...], facts: Any, now: float) -> GeneratorComputation:
    """``(start-process broken [after])``: fails with a ValueError after ``after`` units."""
    return GeneratorComputation(broken_steps(int(args[0]) if args else 5))


def cannot_start(args: tuple[Any, ...], facts: Any, now: float) -> GeneratorComputation:
    """A factory that raises."""
    raise RuntimeError("no camera")


PIGEONHOLE = """
pigeon(1..p). hole(1..h).
1 { at(P, H) : hole(H) } 1 :- pigeon(P).
:- at(P1, H), at(P2, H), P1 < P2.
"""


def pigeonhole(args: tuple[Any, ...], facts: Any, now: float) -> ClingoComputation:
    """``(start-process pigeonhole [pigeons holes])``: unsatisfiable, and hard (13 in 12)."""
    p, h = (int(args[0]), int(args[1])) if args else (13, 12)
    ctl = clingo.Control(["-t1", "-c", f"p={p}", "-c", f"h={h}"])
    ctl.add("base", [], PIGEONHOLE)
    ctl.ground([("base", [])])
    return ClingoComputation(ctl, lambda m: (["(pigeons-placed)"], []))


TOUR = """
d(X, Y, (X * 7 + Y * 13) \\ 17 + 1) :- city(X), city(Y), X != Y.
1 { next(X, Y) : city(Y), X != Y } 1 :- city(X).
1 { next(X, Y) : city(X), X != Y } 1 :- city(Y).
reach(S) :- start(S).
reach(Y) :- reach(X), next(X, Y).
:- city(X), not reach(X).
#minimize { C, X, Y : next(X, Y), d(X, Y, C) }.
"""


def tour_control(cities: list[int]) -> clingo.Control:
    """The grounded tour program over the given cities (the first is the start)."""
    ctl = clingo.Control(["-t1"])
    facts = " ".join(f"city({c})." for c in cities) + f" start({cities[0]})."
    ctl.add("base", [], TOUR + facts)
    ctl.ground([("base", [])])
    return ctl


def tour_model(model: clingo.Model) -> tuple[list[str], list[str]]:
    """A better tour: its cost replaces the previous best."""
    return [f"(tour-cost {model.cost[0]})"], ["(tour-cost ?_)"]


def tour(args: tuple[Any, ...], facts: Any, now: float) -> ClingoComputation:
    """``(start-process tour)``: the cheapest tour of the ``(city ?c)`` facts; posts each better
    ``(tour-cost c)`` as it is found and ``(tour-optimal c)`` at the end."""
    cities = sorted(int(s["c"]) for s in facts.query("(city ?c)"))
    if len(cities) < 2:
        raise ValueError("a tour needs two cities")
    best: list[int] = []

    def on_model(model: clingo.Model) -> tuple[list[str], list[str]]:
        best.append(model.cost[0])
        return tour_model(model)

    def final(optimal: bool, models: int) -> tuple[list[str], list[str]]:
        if optimal and best:
            return [f"(tour-optimal {best[-1]})"], []
        return [], []

    return ClingoComputation(tour_control(cities), on_model, final)


def bad_model(args: tuple[Any, ...], facts: Any, now: float) -> ClingoComputation:
    """A clingo process whose model callback raises."""

    def on_model(model: clingo.Model) -> tuple[list[str], list[str]]:
        raise KeyError("cost")

    return ClingoComputation(tour_control([1, 2, 3, 4]), on_model)
