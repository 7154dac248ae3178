"""Running a mission: the loop of sequencer cycles on the simulated clock, and the run as an
object a script can drive (a callback each cycle, tasks and facts added while it runs) and read
back (transcript, events, metrics, figure).

A run stops for one of these reasons (``MissionRun.stopped_by``): ``done`` (every top-level
task has ended), ``until`` (the time limit), ``cycle-cap`` (``[mission] max_cycles``, stated in
the transcript), ``interrupted`` (Ctrl-C; what was done is kept), ``crashed`` (an error inside a
layer; what was done is kept, then the error is raised), or ``stopped`` (a script called
:meth:`MissionRun.stop`).
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from atlantis.missions.build import Assembly, assemble
from atlantis.missions.mission import Mission
from atlantis.missions.record import EventSink, end_line
from atlantis.missions.timing import LayerTimes
from atlantis.sequencer import transcript
from atlantis.sequencer.taskbin import Event, FactsLike, Failure, Sequencer, Task
from atlantis.vocabulary import Value

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from atlantis.missions.metrics import Metrics

__all__ = ["MissionRun", "interrupt_running", "run_mission"]

#: The runs under way in the main thread, the innermost last (see :func:`interrupt_running`).
_RUNNING: list[MissionRun] = []


def interrupt_running() -> bool:
    """Ask the run under way in the main thread to stop when its cycle ends, as Ctrl-C does
    (asked twice, at once): True if one was under way. The command line's SIGTERM handler
    calls it, so a ``kill`` stops a run at a cycle's end even where Ctrl-C is ignored."""
    if not _RUNNING:
        return False
    _RUNNING[-1]._interrupt()
    return True


#: Simulated seconds between two samples of the believed path (the robot's odometry).
BELIEF_PERIOD = 1.0

Callback = Callable[["MissionRun"], object]


class MissionRun:
    """A mission being run, or run: its sequencer, its sinks, how it stopped.

    Make one with :func:`start_run`, drive it with :meth:`run` (or :meth:`step`), read it back
    with :meth:`transcript`, :attr:`events`, :meth:`metrics` and :meth:`figure`.
    """

    def __init__(
        self, assembly: Assembly, sinks: Sequence[EventSink] = (), until: float | None = None
    ) -> None:
        self.assembly = assembly
        self.mission = assembly.mission
        self.sinks = list(sinks)
        spec = self.mission.spec.mission
        limit = until if until is not None else spec.until
        #: The simulated time after which no cycle starts.
        self.horizon = math.inf if limit is None else float(limit)
        self.max_cycles = spec.max_cycles
        self.period = spec.cycle
        self.now = assembly.first_cycle
        self.cycles = 0
        #: Why the run stopped, or None while it may go on.
        self.stopped_by: str | None = None
        self.error: str | None = None
        self.wall_seconds = 0.0
        #: The believed path: (t, x, y, heading) of the robot's odometry, every BELIEF_PERIOD
        #: (the heading NaN for a robot whose odometry has none).
        self.believed: list[tuple[float, float, float, float]] = []
        #: The martians' true positions (world face), every BELIEF_PERIOD: (t, [(x, y), ...]).
        self.martians: list[tuple[float, list[tuple[float, float]]]] = []
        self._next_belief = 0.0
        self._sent = 0
        self._interrupted = False
        self._pace: Callable[[float], None] | None = _pacer() if assembly.realtime else None
        self._flush()

    # ---------------------------------------------------------------- reading

    @property
    def name(self) -> str:
        """The mission's name."""
        return self.mission.name

    @property
    def sequencer(self) -> Sequencer:
        """The sequencer (its task bin, facts, events and report)."""
        return self.assembly.sequencer

    @property
    def times(self) -> LayerTimes:
        """Wall seconds by layer."""
        return self.assembly.times

    @property
    def finished(self) -> bool:
        """Every top-level task has ended."""
        return self.sequencer.idle

    @property
    def succeeded(self) -> bool:
        """Every top-level task ended and none failed."""
        return self.finished and not self.sequencer.report

    @property
    def report(self) -> list[Failure]:
        """The top-level failures (and failed clean-ups), each with its chain."""
        return self.sequencer.report

    @property
    def events(self) -> list[dict[str, Any]]:
        """The events as JSON-ready mappings, and the ``mission-end`` record once stopped."""
        out = [e.as_json() for e in self.sequencer.events]
        if self.stopped_by is not None:
            out.append(self.end_record())
        return out

    def transcript(self, cycles: bool = True) -> str:
        """The thesis-style transcript (with its closing line if the run did not end itself)."""
        text = transcript.text(self.sequencer.events, cycles)
        line = end_line(self.end_record()) if self.stopped_by is not None else None
        return text + (line + "\n" if line else "")

    def jsonl(self) -> str:
        """The events as JSON lines with simulated time stamps, as ``events.jsonl`` holds them."""
        return "".join(json.dumps(e, sort_keys=True) + "\n" for e in self.events)

    def end_record(self) -> dict[str, Any]:
        """How the run stopped, as the last line of ``events.jsonl``."""
        record: dict[str, Any] = {
            "event": "mission-end",
            "mission": self.name,
            "stopped_by": self.stopped_by or "running",
            "time": self.sequencer.now,
            "cycle": self.sequencer.cycle,
            "cycles": self.cycles,
            "succeeded": self.succeeded,
            "depth": 0,
        }
        if self.error is not None:
            record["error"] = self.error
        return record

    def query(self, text: str) -> list[dict[str, Any]]:
        """The solutions of a fact-database query now (``(plan-cost ?rocks ?s ?photos)``)."""
        facts = self.sequencer.facts
        solutions: list[dict[str, Any]] = facts.compile(text).solutions(facts, self.sequencer.now)
        return solutions

    def metrics(self) -> Metrics:
        """What the run did, measured (``metrics.json``)."""
        from atlantis.missions.metrics import measure

        return measure(self)

    def figure(self) -> Figure:
        """The run drawn like the thesis's figures (``run.png``)."""
        from atlantis.missions.figure import draw_run

        return draw_run(self)

    # ---------------------------------------------------------------- driving

    def add_task(
        self, name: str, args: Sequence[Value] = (), priority: float | None = None
    ) -> Task:
        """Put another top-level task in the bin; it runs from the next cycle."""
        return self.sequencer.add_task(name, args, priority)

    def assert_fact(self, fact: str, lifetime: float | None = None) -> None:
        """Tell the robot something (an order, a report), at the current simulated time."""
        self.sequencer.facts.assert_fact(fact, time=self.sequencer.now, lifetime=lifetime)

    def retract(self, pattern: str) -> int:
        """Forget the facts matching ``pattern``; how many there were."""
        return self.sequencer.facts.retract(pattern)

    def stop(self) -> None:
        """End the run after this cycle (from a callback)."""
        if self.stopped_by is None:
            self._finish("stopped")

    def step(self) -> bool:
        """One sequencer cycle, unless the run must stop; whether it may go on."""
        if self.stopped_by is not None:
            return False
        why = self._why_stop()
        if why is not None:
            self._finish(why)
            return False
        began = time.perf_counter()
        try:
            if self._pace is not None:
                self._pace(self.now)
            sim_began = time.perf_counter()
            reached = self.assembly.advance(self.now)
            seq_began = time.perf_counter()
            self.times.add("simulator", seq_began - sim_began)
            self.sequencer.step(reached)
            self.times.add("sequencer", time.perf_counter() - seq_began)
        finally:
            self.wall_seconds += time.perf_counter() - began
        self.cycles += 1
        self._sample_belief(reached)
        self._flush()
        self.now = reached + self.period
        return True

    def run(
        self, on_cycle: Callback | None = None, progress: Callable[[float], None] | None = None
    ) -> MissionRun:
        """Cycle until the run stops; ``on_cycle(run)`` after each cycle, ``progress(t)`` too.

        Ctrl-C (KeyboardInterrupt) and errors inside a layer stop the run with what was done
        kept (``stopped_by`` says so) and are then raised again.
        """
        try:
            with self._interrupts_at_cycle_ends():
                while self.step():
                    if progress is not None:
                        progress(self.sequencer.now)
                    if on_cycle is not None:
                        on_cycle(self)
                    if self._interrupted:
                        raise KeyboardInterrupt
        except KeyboardInterrupt:
            self._finish("interrupted")
            raise
        except BaseException as err:
            self.error = f"{type(err).__name__}: {err}"
            self._finish("crashed")
            raise
        return self

    # ---------------------------------------------------------------- inside

    @contextlib.contextmanager
    def _interrupts_at_cycle_ends(self) -> Iterator[None]:
        """Ctrl-C takes effect when the cycle under way ends, so every sink holds the same
        whole cycles; a second Ctrl-C stops at once. Only where Python's own handler is in
        place (the main thread, no handler of the caller's); in the main thread the run is
        also the one :func:`interrupt_running` asks."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        _RUNNING.append(self)
        try:
            if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
                # Ctrl-C is the caller's (or ignored: a shell's background job); a SIGTERM
                # the command line turns into an interrupt still stops at the cycle's end.
                yield
                return
            with self._sigint_at_cycle_ends():
                yield
        finally:
            _RUNNING.remove(self)

    @contextlib.contextmanager
    def _sigint_at_cycle_ends(self) -> Iterator[None]:
        """Python's Ctrl-C handler replaced by one that waits for the cycle's end."""

        def handler(signum: int, frame: object) -> None:
            self._interrupt()

        signal.signal(signal.SIGINT, handler)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, signal.default_int_handler)

    def _interrupt(self) -> None:
        """Stop when the cycle under way ends; asked again, stop at once."""
        if self._interrupted:
            raise KeyboardInterrupt
        self._interrupted = True

    def _why_stop(self) -> str | None:
        if self.sequencer.idle:
            return "done"
        if self.now > self.horizon + 1e-9:
            return "until"
        if self.cycles >= self.max_cycles:
            return "cycle-cap"
        return None

    def _sample_belief(self, t: float) -> None:
        if t + 1e-9 < self._next_belief:
            return
        pose = self.assembly.believed_pose()
        if pose is not None:
            self.believed.append((t, *pose))
        simulation = self.assembly.simulation
        if simulation is not None:
            # Ground truth, for the figure only: the missions layer may read the world face.
            where = [(float(x), float(y)) for x, y in simulation.world.martians()]
            if where:
                self.martians.append((t, where))
        self._next_belief = t + BELIEF_PERIOD

    def _flush(self) -> None:
        """Hand the events since the last flush to every sink."""
        events: list[Event] = self.sequencer.events[self._sent :]
        self._sent = len(self.sequencer.events)
        for sink in self.sinks:
            sink.write(events)

    def _finish(self, why: str) -> None:
        if self.stopped_by is not None:
            return
        self.stopped_by = why
        try:
            self.assembly.close()
        finally:
            self._flush()
            end = self.end_record()
            for sink in self.sinks:
                sink.finish(end)


def _pacer() -> Callable[[float], None]:
    """Sleep until the wall clock has caught up with simulated time (real-time mode only)."""
    origin = time.monotonic()

    def pace(now: float) -> None:
        delay = origin + now - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)

    return pace


def start_run(
    mission: Mission,
    *,
    facts: FactsLike | None = None,
    sinks: Sequence[EventSink] = (),
    until: float | None = None,
) -> MissionRun:
    """Build the mission's layers and make a run ready for its first cycle."""
    return MissionRun(assemble(mission, facts=facts), sinks, until)


def run_mission(
    mission: Mission | str | Path,
    *,
    backend: str | None = None,
    seed: int | None = None,
    facts: FactsLike | None = None,
    until: float | None = None,
    on_cycle: Callback | None = None,
    sinks: Sequence[EventSink] = (),
) -> MissionRun:
    """Run a mission (a :class:`Mission`, a file or a shipped name) until it stops.

    ``backend`` and ``seed`` override the mission's; ``facts`` gives the fact database (by
    default a new ``atlantis.facts.FactBase``); ``until`` the time limit.
    """
    m = mission if isinstance(mission, Mission) else Mission.from_file(mission)
    if backend is not None:
        m = m.with_backend(backend)
    if seed is not None:
        m = m.with_seed(seed)
    return start_run(m, facts=facts, sinks=sinks, until=until).run(on_cycle)
