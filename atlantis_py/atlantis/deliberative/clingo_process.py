"""A clingo solve as an engine: its work unit is clingo's *choices* (decisions).

A propagator's ``decide`` callback runs once per decision (its count equals clingo's
``statistics['solving']['solvers']['choices']``), so it is where a budget is enforced: when the
granted choices are used up it blocks the solver's thread until :meth:`ClingoComputation.advance`
grants more or :meth:`ClingoComputation.cancel` ends the search. The solver therefore always
stops at the same point of its search for the same total budget, and each model is tagged with
the number of choices made when it was found: results are bit-identical from run to run, however
the budget is sliced and whatever the wall clock does.

The caller builds and grounds the ``clingo.Control`` (the program, ``-n``/``--opt-mode`` and so
on are its business); it must be single-threaded (``-t1``), since parallel solvers interleave by
the wall clock. The computation forces ``solve.parallel_mode`` to one thread.

>>> import clingo
>>> ctl = clingo.Control(["-t1"])
>>> ctl.add("base", [], "{a; b; c}. :- not a. #minimize { 1,b : b; 1,c : c }.")
>>> ctl.ground([("base", [])])
>>> def facts(model):
...     return [f"(holds {s})" for s in model.symbols(atoms=True)], ["(holds ?_)"]
>>> c = ClingoComputation(ctl, facts)
>>> p = c.advance(None)
>>> p.done, p.failure, p.posts[-1].asserts
(True, None, ('(holds a)',))
"""

from __future__ import annotations

import atexit
import itertools
import threading
import weakref
from collections.abc import Callable, Iterable
from typing import cast

import clingo
from clingo.propagator import Propagator

from atlantis.deliberative.process import Post, Progress, describe

Facts = tuple[Iterable[str], Iterable[str]]
"""Facts to assert and retract patterns, as ``on_model`` and ``final`` return them."""

_live: weakref.WeakSet[ClingoComputation] = weakref.WeakSet()
_ids = itertools.count(1)


@atexit.register
def _cancel_all() -> None:
    # A solver blocked in decide would otherwise keep the interpreter from exiting cleanly.
    for c in list(_live):
        c.cancel()


class _Decider:
    """The propagator: counts decisions and blocks the solver when its budget is used up."""

    def __init__(self, owner: ClingoComputation) -> None:
        self._owner = weakref.ref(owner)

    def decide(self, thread_id: int, assignment: clingo.Assignment, fallback: int) -> int:
        owner = self._owner()
        if owner is not None:
            owner._decision()
        return fallback


class ClingoComputation:
    """A clingo search run by budgets of choices; each model becomes a :class:`Post`.

    ``on_model(model)`` turns a model into (asserts, retracts); it runs on the solver's thread
    while the model is valid. ``final(optimal, models)`` gives the facts posted at the end of a
    search that was not cancelled (``optimal``: the search was exhausted with a model, so the
    last model is optimal or all models were enumerated). ``limit`` caps the choices: the search
    then ends, not optimal. With ``require_model`` a search that ends without a model fails
    (``unsatisfiable``, or ``no model within N choices``). An exception in a callback or in the
    solver ends the search with a failure naming it. An unfinished search keeps its solver
    thread (blocked, waiting for budget) until :meth:`cancel`: cancel what you abandon (the
    deliberative layer does; at exit the rest are cancelled).
    """

    unit = "choices"

    def __init__(
        self,
        control: clingo.Control,
        on_model: Callable[[clingo.Model], Facts],
        final: Callable[[bool, int], Facts] | None = None,
        *,
        limit: int | None = None,
        require_model: bool = True,
    ) -> None:
        if limit is not None and limit < 0:
            raise ValueError(f"a choice limit must not be negative, not {limit}")
        self._ctl = control
        # Parallel solvers race each other by the wall clock: never deterministic.
        solve = control.configuration.solve
        assert isinstance(solve, clingo.Configuration)
        solve.parallel_mode = "1"
        self._on_model = on_model
        self._final = final
        self._limit = limit
        self._require_model = require_model
        self._cond = threading.Condition()
        self._granted: int | None = 0  # total choices the solver may make; None: no bound
        self._used = 0
        self._blocked = False
        self._posts: list[Post] = []
        self._models = 0
        self._started = False
        self._done = False
        self._cancelled = False
        self._limited = False  # the search was cut at the choice limit
        self._failure: str | None = None
        self._thread: threading.Thread | None = None
        # Not a subclass of clingo's Propagator: clingo would then call all its (empty)
        # callbacks, not only decide.
        control.register_propagator(cast(Propagator, _Decider(self)))

    @property
    def choices(self) -> int:
        """Choices made so far."""
        return self._used

    @property
    def models(self) -> int:
        """Models found so far."""
        return self._models

    @property
    def alive(self) -> bool:
        """Whether the solver's thread is still there (blocked or searching)."""
        return self._thread is not None and self._thread.is_alive()

    # -------------------------------------------------------------------- solver's thread

    def _decision(self) -> None:
        with self._cond:
            while True:
                if self._cancelled or (self._limit is not None and self._used >= self._limit):
                    # interrupt() is safe here; the solver stops at its next check.
                    self._limited = not self._cancelled
                    self._ctl.interrupt()
                    return
                if self._granted is None or self._used < self._granted:
                    self._used += 1
                    return
                self._blocked = True
                self._cond.notify_all()
                self._cond.wait()
                self._blocked = False

    def _model(self, model: clingo.Model) -> bool:
        if self._cancelled:
            return False
        try:
            asserts, retracts = self._on_model(model)
            post = Post(self._used, _strings(asserts), _strings(retracts))
        except Exception as err:  # a failure of the process: it ends the search, reported
            with self._cond:
                self._failure = f"on_model: {describe(err)}"
            return False
        with self._cond:
            self._posts.append(post)
            self._models += 1
        return True

    def _solve(self) -> None:
        result: clingo.SolveResult | None = None
        try:
            result = self._ctl.solve(on_model=self._model)
        except Exception as err:
            with self._cond:
                if self._failure is None:
                    self._failure = f"solve: {describe(err)}"
        try:
            self._conclude(result)
        finally:
            with self._cond:
                self._done = True
                self._blocked = False
                self._cond.notify_all()

    def _conclude(self, result: clingo.SolveResult | None) -> None:
        with self._cond:
            if self._cancelled:
                if self._failure is None:
                    self._failure = "cancelled"
                return
            if self._failure is not None or result is None:
                return
            models = self._models
            limited = self._limited
        exhausted = bool(result.exhausted) and not limited
        optimal = exhausted and models > 0
        if self._final is not None:
            try:
                asserts, retracts = self._final(optimal, models)
                post = Post(self._used, _strings(asserts), _strings(retracts))
            except Exception as err:
                with self._cond:
                    self._failure = f"final: {describe(err)}"
                return
            with self._cond:
                if post.asserts or post.retracts:
                    self._posts.append(post)
        if self._require_model and models == 0:
            with self._cond:
                if exhausted:
                    self._failure = "unsatisfiable"
                else:
                    self._failure = f"no model within {self._used} choices"

    # -------------------------------------------------------------------- caller's thread

    def advance(self, budget: int | None) -> Progress:
        """Grant ``budget`` more choices (None: no bound) and wait until the solver has used
        them or the search has ended; the models found meanwhile come back as posts."""
        if budget is not None and budget < 0:
            raise ValueError(f"a budget must not be negative, not {budget}")
        with self._cond:
            before = self._used
            if not self._done and not self._cancelled:
                self._granted = None if budget is None else self._used + budget
                if not self._started:
                    self._started = True
                    self._thread = threading.Thread(
                        target=self._solve, name=f"atlantis-clingo-{next(_ids)}", daemon=True
                    )
                    _live.add(self)
                    self._thread.start()
                self._cond.notify_all()
                while not self._done and not self._cancelled:
                    if self._blocked and self._granted is not None and self._used >= self._granted:
                        break
                    self._cond.wait()
            posts, self._posts = tuple(self._posts), []
            done = self._done or self._cancelled
            work = self._used - before
            failure = self._failure if self._done else ("cancelled" if done else None)
        if self._done:
            self._join()
        return Progress(work, posts, done, failure)

    def cancel(self) -> None:
        """Interrupt the search (also while it is blocked or searching on its own) and join
        the solver's thread; nothing happens after the end."""
        with self._cond:
            if self._done and (self._thread is None or not self._thread.is_alive()):
                return
            self._cancelled = True
            self._cond.notify_all()
            started = self._started
        if started:
            self._ctl.interrupt()  # a search that is not in decide (propagating) stops too
            self._join()
        else:
            with self._cond:
                self._done = True
                self._failure = "cancelled"

    def _join(self) -> None:
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join()
        _live.discard(self)


def _strings(facts: Iterable[str]) -> tuple[str, ...]:
    if isinstance(facts, str):
        return (facts,)
    return tuple(str(f) for f in facts)
