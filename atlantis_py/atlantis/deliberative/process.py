"""Deliberative computations as engines (Gat 1991, 5.3.5; Dybvig's engines).

A :class:`Computation` is run for a bounded amount of *work* and then returns, to be resumed
later from where it stopped. Work is counted in the computation's own units (clingo's choices,
points of a vision frame, steps of a generator), never in seconds of the wall clock, so a
computation given the same total budget in any number of slices reaches the same state and finds
the same results: that is what makes a run deterministic. The deliberative layer
(:mod:`atlantis.deliberative.layer`) turns work into simulated time with a cost model.

A process can be written as a plain generator: it yields an ``int`` (units of work just done) or
a :class:`Found` (facts to post), and returns (optionally a last :class:`Found`) when it is done:

>>> def count_to(n):
...     for i in range(1, n + 1):
...         yield 1
...         yield Found([f"(counted {i})"])
>>> c = GeneratorComputation(count_to(3))
>>> p = c.advance(2)
>>> p.work, [post.asserts for post in p.posts], p.done
(2, [('(counted 1)',), ('(counted 2)',)], False)
>>> p = c.advance(None)
>>> p.work, p.posts[0].work, p.done
(1, 3, True)
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

# The engine protocol lives beneath the deciding layers; it is re-exported here, where the
# deliberative layer's users have always found it.
from atlantis.engines import Computation as Computation
from atlantis.engines import Post as Post
from atlantis.engines import Progress as Progress
from atlantis.vocabulary import Value


@dataclass(frozen=True, init=False)
class Found:
    """What a generator process yields to post facts (a :class:`Post` without its work count,
    which the engine supplies)."""

    asserts: tuple[str, ...]
    retracts: tuple[str, ...]

    def __init__(self, asserts: Iterable[str] = (), retracts: Iterable[str] = ()) -> None:
        # A lone string is one fact, not a sequence of one-character facts.
        a = (asserts,) if isinstance(asserts, str) else tuple(str(f) for f in asserts)
        r = (retracts,) if isinstance(retracts, str) else tuple(str(f) for f in retracts)
        object.__setattr__(self, "asserts", a)
        object.__setattr__(self, "retracts", r)


def describe(err: BaseException) -> str:
    """A failure reason from an exception: its type and message."""
    text = str(err)
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


class GeneratorComputation:
    """A generator as an engine: it yields ``int`` units of work done or :class:`Found` results,
    and may return a last :class:`Found`. An exception inside it is a failure with its reason.

    A yield of ``n`` units when fewer remain in the budget is charged over the following
    advances (the generator is not resumed until it is paid), so budgets are met exactly.
    ``max_idle`` bounds the yields in a row that do no work: beyond it the generator fails
    rather than spin forever inside one advance.
    """

    def __init__(
        self,
        gen: Iterator[int | Found],
        *,
        unit: str = "steps",
        max_idle: int = 100_000,
    ) -> None:
        self.unit = unit
        self._gen = gen
        self._max_idle = max_idle
        self._total = 0
        self._debt = 0  # units the generator has declared but the budget has not paid yet
        self._done = False
        self._failure: str | None = None
        self._final: list[Post] = []
        self._cancelled = threading.Event()
        self._running = threading.Lock()

    @property
    def total(self) -> int:
        """Units of work done so far."""
        return self._total

    def advance(self, budget: int | None) -> Progress:
        """Run the generator until it has used ``budget`` units (or ends)."""
        if budget is not None and budget < 0:
            raise ValueError(f"a budget must not be negative, not {budget}")
        with self._running:
            if self._cancelled.is_set():
                self._close()
            if self._done:
                posts, self._final = tuple(self._final), []
                return Progress(0, posts, True, self._failure)
            return self._advance(budget)

    def _advance(self, budget: int | None) -> Progress:
        start = self._total
        posts: list[Post] = []

        def room() -> int | None:
            return None if budget is None else budget - (self._total - start)

        idle = 0
        while True:
            left = room()
            if self._debt:
                pay = self._debt if left is None else min(self._debt, left)
                self._total += pay
                self._debt -= pay
                if self._debt:
                    break  # the budget is used up in the middle of the generator's step
                continue
            if self._cancelled.is_set():
                self._close()
                break
            try:
                item = next(self._gen)
            except StopIteration as stop:
                self._done = True
                if isinstance(stop.value, Found):
                    posts.append(Post(self._total, stop.value.asserts, stop.value.retracts))
                elif stop.value is not None:
                    self._failure = f"returned {stop.value!r}, not a Found or None"
                break
            except Exception as err:  # the process's own failure: report it, never swallow it
                self._done = True
                self._failure = describe(err)
                break
            if isinstance(item, Found):
                posts.append(Post(self._total, item.asserts, item.retracts))
                idle += 1
            elif isinstance(item, int) and not isinstance(item, bool) and item >= 0:
                if item == 0:
                    idle += 1
                else:
                    idle = 0
                    self._debt = item
            else:
                self._done = True
                self._failure = f"yielded {item!r}: a process yields work units or a Found"
                self._close()
                break
            if idle > self._max_idle:
                self._done = True
                self._failure = f"{idle} yields in a row did no work"
                self._close()
                break
        return Progress(self._total - start, tuple(posts), self._done, self._failure)

    def _close(self) -> None:
        if not self._done:
            self._done = True
            self._failure = "cancelled"
        close = getattr(self._gen, "close", None)
        if close is not None:
            try:
                close()
            except Exception:  # a generator that refuses to close is closed anyway by the GC
                pass

    def cancel(self) -> None:
        """Stop the generator (at its next yield, if it is running in another thread)."""
        self._cancelled.set()
        if self._running.acquire(blocking=False):
            try:
                if not self._done:
                    self._close()
            finally:
                self._running.release()


GeneratorFunction = Callable[[tuple[Value, ...], Any, float], Iterator[int | Found]]
"""``fn(args, facts, now)`` returning the generator of one invocation of a process."""


def generator_process(
    unit: str = "steps",
) -> Callable[[GeneratorFunction], Callable[[tuple[Value, ...], Any, float], GeneratorComputation]]:
    """Make a generator function ``fn(args, facts, now)`` a process factory:

    >>> @generator_process(unit="digits")
    ... def twice(args, facts, now):
    ...     for _ in range(2):
    ...         yield int(args[0])
    >>> twice((3,), None, 0.0).advance(None).work
    6
    """

    def wrap(
        fn: GeneratorFunction,
    ) -> Callable[[tuple[Value, ...], Any, float], GeneratorComputation]:
        def factory(args: tuple[Value, ...], facts: Any, now: float) -> GeneratorComputation:
            return GeneratorComputation(fn(args, facts, now), unit=unit)

        factory.__name__ = getattr(fn, "__name__", "factory")
        factory.__doc__ = fn.__doc__
        return factory

    return wrap
