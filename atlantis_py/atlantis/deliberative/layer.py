"""The deliberative layer as the sequencer's process back end (Gat 1991, 2.3).

The sequencer starts, polls and stops deliberative processes as it does primitive activities;
each process is a :class:`~atlantis.deliberative.process.Computation` made by a factory from the
step's arguments and the fact database (which sits beneath both layers: processes read their
inputs from it and post their results into it, as facts).

Two modes:

- ``deterministic`` (the default): a process's cost model, ``seconds_per_unit`` and
  ``startup``, turns simulated time into work. At a poll at ``now`` the process has been granted
  ``floor((now - started - startup) / seconds_per_unit)`` units in all, and a result found after
  ``w`` units is visible from ``started + startup + w * seconds_per_unit``: it reaches the
  sequencer at the first poll at or after that time, whatever the poll period. No wall clock is
  read, so two runs give the same transcript, byte for byte.
- ``realtime``: each process runs on a worker thread, in slices of ``slice_units``, and a poll
  reports whatever it has found so far. Results then depend on the machine and its load: not
  deterministic.

Results found while a process runs are returned as outcomes that are not ``final``: the
sequencer posts their facts and the process goes on (anytime planning: the best plan so far is
always in the database). The final outcome ends it; a failure (an exception in the computation,
or a failure it reports) ends it as a failed outcome with the reason.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from atlantis.deliberative.process import Computation, Post, Progress, describe
from atlantis.vocabulary import Outcome, Value, render_value

Factory = Callable[[tuple[Value, ...], Any, float], Computation]
"""``factory(args, facts, now)``: the computation of one invocation of a process."""

MODES = ("deterministic", "realtime")

# Simulated times are sums of floats: a poll meant to fall on a unit boundary may land a hair
# before it, and must still see that unit.
_EPS = 1e-9


@dataclass(frozen=True)
class ProcessSpec:
    """A process's factory and cost model: simulated seconds per unit of work, and a fixed
    start-up delay before the first unit."""

    factory: Factory
    seconds_per_unit: float
    startup: float = 0.0

    def __post_init__(self) -> None:
        if not (self.seconds_per_unit > 0.0 and math.isfinite(self.seconds_per_unit)):
            raise ValueError(f"seconds_per_unit must be positive, not {self.seconds_per_unit}")
        if not (self.startup >= 0.0 and math.isfinite(self.startup)):
            raise ValueError(f"startup must not be negative, not {self.startup}")


@dataclass(frozen=True)
class ProcessStats:
    """What a process has done: work granted and used, results with the simulated time each
    became visible (None in real-time mode), whether it has ended and why it failed."""

    name: str
    args: tuple[Value, ...]
    unit: str
    granted: int
    work: int
    posts: tuple[tuple[float | None, Post], ...]
    done: bool
    failure: str | None
    stopped: bool
    finished_at: float | None


@dataclass(eq=False)
class _Process:
    id: int
    name: str
    args: tuple[Value, ...]
    spec: ProcessSpec | None
    started: float
    comp: Computation | None
    unit: str = "units"
    granted: int = 0
    work: int = 0
    advanced: bool = False
    queue: deque[tuple[float | None, Post]] = field(default_factory=deque)
    history: list[tuple[float | None, Post]] = field(default_factory=list)
    done: bool = False
    failure: str | None = None
    finished_at: float | None = None
    delivered: bool = False
    stopped: bool = False
    # real-time mode
    thread: threading.Thread | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)
    halt: threading.Event = field(default_factory=threading.Event)

    @property
    def origin(self) -> float:
        """When the first unit of work begins."""
        return self.started + (self.spec.startup if self.spec is not None else 0.0)

    def visible(self, work: int) -> float:
        """The simulated time a result found after ``work`` units becomes visible."""
        assert self.spec is not None
        return self.origin + work * self.spec.seconds_per_unit


class DeliberativeLayer:
    """Deliberative processes by name (``registry``), run as engines over the fact database.

    Implements the sequencer's ``ProcessBackend``. A name that is not registered, or a factory
    that raises, gives a process that fails at its first poll, with the reason. :meth:`close`
    stops every process still running (the layer is also a context manager).
    """

    def __init__(
        self,
        registry: Mapping[str, ProcessSpec],
        facts: Any,
        *,
        mode: str = "deterministic",
        slice_units: int = 1000,
        post: bool = False,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be deterministic or realtime, not {mode!r}")
        if slice_units < 1:
            raise ValueError(f"slice_units must be at least 1, not {slice_units}")
        self.registry = dict(registry)
        self.facts = facts
        self.mode = mode
        self.slice_units = slice_units
        #: Post each result's facts into ``facts`` at the poll that delivers it (processes post
        #: their own facts, ARCHITECTURE.md); otherwise the caller applies the outcome's facts.
        self.post = post
        self._next_id = 1
        self._processes: list[_Process] = []  # those not yet delivered or stopped

    @property
    def names(self) -> tuple[str, ...]:
        """The registered process names."""
        return tuple(self.registry)

    def running(self) -> list[object]:
        """The handles of processes not yet ended or stopped."""
        return [p for p in self._processes if not p.delivered and not p.stopped]

    # -------------------------------------------------------------------- ProcessBackend

    def start(self, name: str, args: tuple[Value, ...], now: float) -> object:
        """Make the computation (the factory reads the fact database now) and start it."""
        spec = self.registry.get(name)
        p = _Process(self._next_id, name, tuple(args), spec, now, None)
        self._next_id += 1
        self._processes.append(p)
        if spec is None:
            p.done, p.failure, p.finished_at = True, f"no deliberative process named {name}", now
            return p
        try:
            p.comp = spec.factory(p.args, self.facts, now)
            p.unit = str(getattr(p.comp, "unit", "units"))
        except Exception as err:
            p.done, p.failure, p.finished_at = True, f"could not start: {describe(err)}", now
            return p
        if self.mode == "realtime":
            p.thread = threading.Thread(
                target=self._work, args=(p,), name=f"atlantis-process-{name}-{p.id}", daemon=True
            )
            p.thread.start()
        return p

    def poll(self, handle: object, now: float) -> Outcome | None:
        """The next result found by ``now`` (not final), else the final outcome once the
        process has ended, else None."""
        p = _process(handle)
        if p.delivered or p.stopped:
            return None
        if self.mode == "deterministic":
            self._catch_up(p, now)
            entry = p.queue.popleft() if p.queue else None
        else:
            with p.lock:
                entry = p.queue.popleft() if p.queue else None
        if entry is not None:
            at, post = entry
            if self.post:
                refused = self._post_facts(post, now)
                if refused is not None:
                    # A malformed fact fails the process that posted it, not the mission.
                    p.delivered = True
                    self._release(p)
                    return Outcome(False, refused, final=True, time=at)
            result = Outcome(True, "", post.asserts, post.retracts, final=False, time=at)
            return replace(result, posted=self.post)
        with p.lock:
            done = p.done
        if not done:
            return None
        p.delivered = True
        self._release(p)
        ok = p.failure is None
        return Outcome(ok, "" if ok else str(p.failure), final=True, time=p.finished_at)

    def _post_facts(self, post: Post, now: float) -> str | None:
        """Put a result's facts into the database; why not, if one is malformed."""
        for pattern in post.retracts:
            try:
                self.facts.retract(pattern)
            except Exception as err:
                return f"retracted a malformed pattern {pattern!r}: {err}"
        for fact in post.asserts:
            try:
                self.facts.assert_fact(fact, time=now, lifetime=None)
            except Exception as err:
                return f"posted a malformed fact {fact!r}: {err}"
        return None

    def stop(self, handle: object, now: float) -> None:
        """Cancel the computation (one that never ends too) and join its thread."""
        p = _process(handle)
        if p.delivered or p.stopped:
            return
        p.stopped = True
        self._release(p)

    def close(self) -> None:
        """Stop every process still running."""
        for p in list(self._processes):
            if not p.delivered:
                p.stopped = True
            self._release(p)

    def __enter__(self) -> DeliberativeLayer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stats(self, handle: object) -> ProcessStats:
        """What the process has done so far."""
        p = _process(handle)
        with p.lock:
            return ProcessStats(
                p.name,
                p.args,
                p.unit,
                p.granted,
                p.work,
                tuple(p.history),
                p.done,
                p.failure,
                p.stopped,
                p.finished_at,
            )

    def label(self, handle: object) -> str:
        """``name(args)`` for messages."""
        p = _process(handle)
        args = " ".join(render_value(a) for a in p.args)
        return f"{p.name}({args})"

    # -------------------------------------------------------------------- deterministic

    def _catch_up(self, p: _Process, now: float) -> None:
        """Advance p by the work its cost model grants by ``now``."""
        if p.done or p.comp is None or p.spec is None:
            return
        if now + _EPS < p.origin:
            return
        target = math.floor((now - p.origin) / p.spec.seconds_per_unit + _EPS)
        grant = target - p.granted
        # The first advance may be of 0 units: a result that needs no work is visible at once.
        if grant <= 0 and p.advanced:
            return
        grant = max(grant, 0)
        p.granted += grant
        p.advanced = True
        progress = _advance(p.comp, grant)
        self._absorb(p, progress, grant)
        if p.done:
            p.finished_at = p.visible(p.work)
            self._release(p)

    def _absorb(self, p: _Process, progress: Progress, grant: int | None) -> None:
        """Record what one advance did (under p.lock: a real-time worker calls it too)."""
        with p.lock:
            if grant is not None and progress.work > grant:
                p.done = True
                p.failure = f"used {progress.work} {p.unit} of a budget of {grant}"
            p.work += progress.work
            for post in progress.posts:
                at = p.visible(post.work) if self.mode == "deterministic" else None
                p.queue.append((at, post))
                p.history.append((at, post))
            if progress.done and not p.done:
                p.done = True
                p.failure = progress.failure

    # -------------------------------------------------------------------- real time

    def _work(self, p: _Process) -> None:
        comp = p.comp
        assert comp is not None
        while not p.halt.is_set():
            progress = _advance(comp, self.slice_units)
            self._absorb(p, progress, self.slice_units)
            with p.lock:
                if p.done:
                    return

    def _release(self, p: _Process) -> None:
        """Cancel the computation and join the worker (done or stopped processes); forget
        both, so that a long mission does not keep every solver it ever ran."""
        p.halt.set()
        if p.comp is not None:
            try:
                p.comp.cancel()
            except Exception:  # the process is over either way; its outcome is already known
                pass
        t = p.thread
        if t is not None and t is not threading.current_thread():
            t.join()
            p.thread = None
        if p.thread is None:
            p.comp = None
        if (p.delivered or p.stopped) and p in self._processes:
            self._processes.remove(p)


def _advance(comp: Computation, budget: int | None) -> Progress:
    """Advance, turning an exception into a failure (never lost, never raised into the bin)."""
    try:
        return comp.advance(budget)
    except Exception as err:
        return Progress(0, (), True, describe(err))


def _process(handle: object) -> _Process:
    if not isinstance(handle, _Process):
        raise TypeError(f"not a deliberative process handle: {handle!r}")
    return handle
