"""Running answer-set programs with clingo: loading with errors by file and line, solving with
every improving model kept, and clingo's statistics as a plain object.

The planners of the deliberative layer (``planners/asp/*.lp``) go through here, so an encoding
with a mistake is reported the same way everywhere: clingo's own message, with the file, line
and column it names (a :class:`PlannerError`), never a bare ``RuntimeError``.
"""

from __future__ import annotations

import contextlib
import os
import re
import select
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import clingo

from atlantis.deliberative.sources import read_source
from atlantis.errors import AtlantisError
from atlantis.resources import data_root

__all__ = [
    "GROUND_BYTES_PER_SECOND",
    "PLANNER_ERROR_CODES",
    "AspModel",
    "Deadline",
    "PlannerError",
    "SolveResult",
    "SolveStatistics",
    "encoding_path",
    "load_control",
    "located_failure",
    "solve",
]

_LOCATION = re.compile(r"^(?P<file>.*?):(?P<line>\d+):(?P<col>\d+)(?:-[\d:]+)?: (?P<kind>\w+): ")


PLANNER_ERROR_CODES: dict[str, str] = {
    "planner_error": "a planner was asked something it cannot do",
    "missing_file": "an encoding or instance file cannot be read",
    "file_too_large": "a file is larger than the planners read (16 MiB)",
    "not_utf8": "a file holds a byte that is not UTF-8 (the line and column of the byte)",
    "toml_syntax": "an instance is not TOML (tomllib's line and column)",
    "not_finite": "an instance holds NaN or an infinite number",
    "unknown_key": "an instance has a key or table the format does not know",
    "bad_value": "an instance's field has the wrong type or lies outside its range",
    "encoding_error": "clingo refused an encoding or the facts (its file, line and column)",
    "instance_too_large": "the candidate trips or places exceed what the planner enumerates",
    "unsatisfiable": "the encoding has no answer set for the instance",
    "no_fuel": "the robot cannot reach the home base with the fuel it has",
    "time_limit": "the time limit ran out before any plan was found",
    "interrupted": "the run was interrupted (Ctrl-C) before any plan was found",
}
"""The stable codes of :class:`PlannerError` and what each means (docs/planners.md)."""


class PlannerError(AtlantisError):
    """An encoding or instance clingo refused, or a planner asked something impossible.

    ``code`` is one of :data:`PLANNER_ERROR_CODES`; ``file``, ``line`` and ``column`` locate
    the mistake (None when there is no place to name); ``messages`` holds everything clingo
    said.
    """

    def __init__(
        self,
        message: str,
        file: str | None = None,
        line: int | None = None,
        column: int | None = None,
        messages: Sequence[str] = (),
        code: str = "planner_error",
    ) -> None:
        super().__init__(message)
        self.code = code
        self.file = file
        self.line = line
        self.column = column
        self.messages = tuple(messages)


def located_failure(
    filename: str, error: type[PlannerError] | None = None
) -> Callable[[str, int, int, str], PlannerError]:
    """An error maker for :mod:`atlantis.deliberative.sources`: ``file:line:column: message``."""
    cls = error or PlannerError

    def fail(code: str, line: int, column: int, message: str) -> PlannerError:
        return cls(f"{filename}:{line}:{column}: {message}", filename, line, column, code=code)

    return fail


def encoding_path(name: str) -> Path:
    """An encoding by name (``task`` finds ``planners/asp/task.lp``) or by path: anything with
    a suffix or a folder is a path, so that a missing ``enc.lp`` is reported as ``enc.lp``."""
    p = Path(name)
    if p.suffix or len(p.parts) > 1:
        return p
    return data_root() / "planners" / "asp" / f"{name}.lp"


def _planner_error(
    what: str, messages: list[str], block_name: str, renamed: Mapping[str, str] | None = None
) -> PlannerError:
    text = [m.replace("<block>", block_name) for m in messages]
    for copy, original in (renamed or {}).items():
        text = [m.replace(copy, original) for m in text]
    for m in text:
        found = _LOCATION.match(m)
        if found and found["kind"] == "error":
            return PlannerError(
                f"{what}: {m.strip()}",
                found["file"],
                int(found["line"]),
                int(found["col"]),
                text,
                code="encoding_error",
            )
    detail = text[0].strip() if text else "clingo gave no message"
    return PlannerError(f"{what}: {detail}", messages=text, code="encoding_error")


def _stray_character(text: str) -> tuple[int, int, str] | None:
    """The first character beyond ASCII outside a comment, with its line and column.

    clingo reports a token byte by byte and cuts long terms short in its messages: a message
    about a character beyond ASCII can then end inside it, clingo's logger callback cannot
    decode it and the process aborts (``exception in nothrow scope``). So such characters are
    allowed in comments only, where clingo never quotes them, and are refused elsewhere.
    """
    i, line, start, n = 0, 1, 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line, start = line + 1, i + 1
        elif text.startswith("%*", i):
            end = text.find("*%", i + 2)
            end = n if end < 0 else end + 2
            newlines = text.count("\n", i, end)
            if newlines:
                line, start = line + newlines, text.rfind("\n", i, end) + 1
            i = end
            continue
        elif c == "%":
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        elif not c.isascii():
            return line, i - start + 1, c
        i += 1
    return None


def _ascii_copy(text: str, path: Path, folder: Path) -> Path:
    """A copy of an encoding whose characters beyond ASCII (all in comments, as
    :func:`_stray_character` has checked) are replaced by ``?``, one for one, so that lines
    and columns stay the same and clingo never sees a byte it cannot quote."""
    stray = _stray_character(text)
    if stray is not None:
        line, column, char = stray
        raise PlannerError(
            f"{path}:{line}:{column}: the character {char!r} is outside a comment; clingo "
            "encodings may use characters beyond ASCII in comments only",
            str(path),
            line,
            column,
            code="encoding_error",
        )
    copy = folder / path.name
    copy.write_text("".join(c if c.isascii() else "?" for c in text), encoding="ascii")
    return copy


def load_control(
    encodings: Sequence[str | Path],
    facts: str = "",
    facts_name: str = "<instance>",
    arguments: Sequence[str] = (),
    deadline: Deadline | None = None,
) -> clingo.Control:
    """A grounded clingo control: the encoding files, then the instance's facts.

    clingo runs on one thread (``-t1``) unless ``arguments`` say otherwise, so a search is the
    same from run to run. Errors in an encoding or in the facts raise :class:`PlannerError`
    naming the file (``facts_name`` for the facts), line and column; ``deadline`` bounds the
    grounding (a ``time_limit`` error when it runs out).
    """
    messages: list[str] = []

    def logger(code: clingo.MessageCode, message: str) -> None:
        # clingo calls this where an exception would abort the process: it must not raise.
        try:
            messages.append(str(message))
        except BaseException:  # nothing may escape into clingo
            pass

    renamed: dict[str, str] = {}  # ASCII copies loaded in place of encodings, and the originals
    args = list(arguments)
    if not any(a.startswith(("-t", "--parallel-mode")) for a in args):
        args.insert(0, "-t1")
    ctl = clingo.Control(args, logger=logger, message_limit=20)
    for enc in encodings:
        path = Path(enc)
        # Read first: a byte clingo's logger cannot decode would abort the process.
        text = read_source(path, located_failure(str(path)))
        loaded = path
        with tempfile.TemporaryDirectory(prefix="atlantis-lp-") as folder:
            if not text.isascii():
                loaded = _ascii_copy(text, path, Path(folder))
                renamed[str(loaded)] = str(path)
            try:
                ctl.load(str(loaded))
            except RuntimeError as err:
                raise _planner_error(f"cannot load {path}", messages, facts_name, renamed) from err
    if not facts.isascii():
        # As in an encoding: clingo could quote such a character cut in half and abort.
        stray = next(c for c in facts if not c.isascii())
        raise PlannerError(
            f"{facts_name}: the facts hold the character {stray!r}; names and strings given "
            "to clingo must be ASCII",
            facts_name,
            code="encoding_error",
        )
    _check_grounding_fits(facts, deadline)
    try:
        ctl.add("base", [], facts)
        ctl.ground([("base", [])])
    except RuntimeError as err:
        raise _planner_error("cannot ground the program", messages, facts_name, renamed) from err
    if deadline is not None:
        deadline.check("grounding")
    return ctl


def _check_grounding_fits(facts: str, deadline: Deadline | None) -> None:
    """Refuse to begin a grounding that would not finish in the time left.

    clingo cannot stop reading and grounding facts once begun (and holds the interpreter while
    it works, so a worker thread would not help), so under a deadline a grounding that would
    outlast it, at :data:`GROUND_BYTES_PER_SECOND`, is not begun: the limit is then kept to
    within that estimate instead of being overrun by the whole grounding.
    """
    if deadline is None:
        return
    deadline.check("grounding")
    left = deadline.remaining()
    expected = len(facts) / GROUND_BYTES_PER_SECOND
    if left is not None and expected > left:
        raise PlannerError(
            f"the time limit of {deadline.seconds} s would run out while grounding: "
            f"{len(facts)} bytes of facts take about {expected:.0f} s to ground and "
            f"{left:.1f} s are left; no plan was found",
            code="time_limit",
        )


GROUND_BYTES_PER_SECOND = 4_000_000
"""How fast clingo reads and grounds the task planner's facts, bytes a second (2.8 MB/s
measured on the development machine for 84,000 candidate trips, rounded up so that a grounding
is begun whenever it might fit)."""

_WAIT_SLICE = 0.05
"""Seconds the solver is waited on at a time, so that Ctrl-C is noticed this quickly."""


class Deadline:
    """A wall-clock budget shared by every stage of a plan (candidates, grounding, solving), so
    that ``--time-limit`` bounds the whole run and not the search alone."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self._began = time.perf_counter()

    def remaining(self) -> float | None:
        """Seconds left (never below 0), or None without a limit."""
        if self.seconds is None:
            return None
        return max(0.0, self.seconds - (time.perf_counter() - self._began))

    def check(self, stage: str) -> None:
        """Raise a ``time_limit`` :class:`PlannerError` naming ``stage`` once time is up."""
        left = self.remaining()
        if left is not None and left <= 0.0:
            raise PlannerError(
                f"the time limit of {self.seconds} s ran out while {stage}; no plan was found",
                code="time_limit",
            )


@dataclass(frozen=True)
class AspModel:
    """One answer set: its symbols (those shown), its cost (priorities highest first), when it
    was found (wall-clock seconds since solving began) and whether it is proven optimal."""

    number: int
    symbols: tuple[clingo.Symbol, ...]
    cost: tuple[int, ...]
    seconds: float
    optimality_proven: bool


@dataclass(frozen=True)
class SolveStatistics:
    """The figures a researcher compares encodings by, from clingo's statistics."""

    result: str  # "optimum", "satisfiable", "unsatisfiable" or "unknown"
    stopped: str | None  # why the search ended early: "time limit", "interrupted", or None
    models: int
    cost: tuple[int, ...]
    choices: int
    conflicts: int
    restarts: int
    atoms: int
    rules: int
    seconds_total: float
    seconds_first_model: float | None
    seconds_last_model: float | None
    raw: dict[str, Any] = field(repr=False, compare=False, default_factory=dict)

    @property
    def optimal(self) -> bool:
        """The last model was proven optimal."""
        return self.result == "optimum"

    def lines(self) -> list[str]:
        """Aligned text lines for a terminal (``--stats``)."""
        first = "-" if self.seconds_first_model is None else f"{self.seconds_first_model:.3f} s"
        last = "-" if self.seconds_last_model is None else f"{self.seconds_last_model:.3f} s"
        return [
            f"result        {self.result}"
            + (f" (stopped: {self.stopped})" if self.stopped else ""),
            f"models        {self.models}",
            f"cost          {' '.join(str(c) for c in self.cost) or '-'}",
            f"time          {self.seconds_total:.3f} s (first model {first}, last {last})",
            f"choices       {self.choices}",
            f"conflicts     {self.conflicts}",
            f"restarts      {self.restarts}",
            f"atoms         {self.atoms}",
            f"rules         {self.rules}",
        ]


@dataclass(frozen=True)
class SolveResult:
    """Every improving model in the order found (the best last) and the statistics."""

    models: tuple[AspModel, ...]
    statistics: SolveStatistics

    @property
    def best(self) -> AspModel | None:
        """The last (best) model, or None when there was none."""
        return self.models[-1] if self.models else None


def _number(tree: Any, *path: str) -> float:
    for key in path:
        try:
            tree = tree[key]
        except (KeyError, TypeError):
            return 0.0
    return float(tree) if isinstance(tree, (int, float)) else 0.0


@contextlib.contextmanager
def _ctrl_c_as_a_flag() -> Iterator[threading.Event]:
    """While clingo solves, Ctrl-C sets a flag instead of raising KeyboardInterrupt: raised at
    an arbitrary point (entering the solve, cancelling it) it would leave clingo's search
    unfinished. The signal also wakes the watchdog (:class:`_Watchdog`), through the
    interpreter's wakeup descriptor, since the Python handler runs only once clingo returns.
    Only the main thread receives signals, so elsewhere the flag is never set and nothing
    changes."""
    pressed = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield pressed
        return
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda signum, frame: pressed.set())
    wakeup = signal.set_wakeup_fd(_watchdog().signals, warn_on_full_buffer=False)
    try:
        yield pressed
    finally:
        signal.set_wakeup_fd(wakeup)
        signal.signal(signal.SIGINT, previous)


@dataclass
class _Watch:
    """One solve the watchdog may stop: at its deadline (perf_counter seconds) or at Ctrl-C,
    and why it did."""

    ctl: clingo.Control
    deadline: float | None
    reason: str | None = None


class _Watchdog:
    """A thread, one a process, that stops a solve running on the caller's thread at its time
    limit or at Ctrl-C (``Control.interrupt`` is thread-safe). Solving on the caller's thread
    (clingo's yield mode) rather than clingo's own saves a thread's start and a hand-over of
    every model; on a loaded machine those cost 1-4 ms where a replan's first plan takes 1-3.
    It looks every :data:`_WAIT_SLICE` seconds, or at once at a signal, whether a solve is
    armed and due to stop: arming it does not wake it (waking a thread at every solve cost
    a quick replan some 0.5 ms on the loaded machine), so a time limit is kept to within a
    slice, as before."""

    def __init__(self) -> None:
        self._read, self._write = socket.socketpair()
        self._read.setblocking(False)
        self._write.setblocking(False)
        self.signals = self._write.fileno()
        self._lock = threading.Lock()
        self._armed: _Watch | None = None
        self._thread: threading.Thread | None = None

    def arm(self, watch: _Watch) -> None:
        """Watch this solve (started at the first use, so that importing starts nothing); a
        signal left from an earlier solve is dropped, so that it stops nothing of this one."""
        with self._lock:
            self._signalled()
            self._armed = watch
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="clingo-watchdog")
                self._thread.daemon = True
                self._thread.start()

    def disarm(self, watch: _Watch) -> None:
        """Stop watching: from now on it interrupts nothing of this solve."""
        with self._lock:
            if self._armed is watch:
                self._armed = None

    def _signalled(self) -> bool:
        """Whether Ctrl-C came since the last look (the signals waiting are read)."""
        pressed = False
        with contextlib.suppress(BlockingIOError):
            while data := self._read.recv(256):
                pressed = pressed or signal.SIGINT in data
        return pressed

    def _run(self) -> None:
        while True:
            select.select([self._read], [], [], _WAIT_SLICE)
            with self._lock:  # read under the lock: a signal belongs to the solve armed now
                pressed = self._signalled()
                watch = self._armed
                if watch is None:
                    continue
                if pressed:
                    watch.reason = "interrupted"
                elif watch.deadline is not None and time.perf_counter() >= watch.deadline:
                    watch.reason = "time limit"
                else:
                    continue
                watch.ctl.interrupt()
                self._armed = None


_WATCHDOGS: dict[int, _Watchdog] = {}


def _watchdog() -> _Watchdog:
    """This process's watchdog (a forked child has none of its parent's threads)."""
    pid = os.getpid()
    dog = _WATCHDOGS.get(pid)
    if dog is None:
        _WATCHDOGS.clear()
        dog = _WATCHDOGS[pid] = _Watchdog()
    return dog


def solve(
    ctl: clingo.Control,
    time_limit: float | None = None,
    on_model: Callable[[AspModel], None] | None = None,
    assumptions: Sequence[int] = (),
) -> SolveResult:
    """Solve, keeping every model clingo reports (each better than the last when optimising),
    under ``assumptions`` (program literals, negative for false) if any.

    ``time_limit`` (wall-clock seconds, for experiments) stops the search; the best model so far
    is kept and the result says ``unknown`` or ``satisfiable`` rather than ``optimum``. Ctrl-C
    (KeyboardInterrupt) stops it the same way; the statistics' ``stopped`` says which.
    ``on_model`` sees each model as it is found, on the calling thread.
    """
    began = time.perf_counter()
    deadline = None if time_limit is None else began + time_limit
    for _ in range(2):
        found, outcome, watch, pressed = _solve_here(ctl, deadline, on_model, assumptions, began)
        # An interrupt that reached clingo as a search ended on its own waits for the next
        # solve, which it stops at once: that solve is run again.
        if not (outcome.interrupted and watch.reason is None and not pressed and not found):
            break
    stopped = "interrupted" if pressed else watch.reason if outcome.interrupted else None
    elapsed = time.perf_counter() - began
    stats = ctl.statistics
    optimising = bool(found and found[-1].cost)
    if outcome.unsatisfiable:
        result = "unsatisfiable"
    elif outcome.exhausted and optimising:
        result = "optimum"
    elif found:
        result = "satisfiable"
    else:
        result = "unknown"
    if result == "optimum":
        last = found[-1]
        found[-1] = AspModel(last.number, last.symbols, last.cost, last.seconds, True)
    statistics = SolveStatistics(
        result=result,
        stopped=stopped,
        models=len(found),
        cost=found[-1].cost if found else (),
        choices=int(_number(stats, "solving", "solvers", "choices")),
        conflicts=int(_number(stats, "solving", "solvers", "conflicts")),
        restarts=int(_number(stats, "solving", "solvers", "restarts")),
        atoms=int(_number(stats, "problem", "lp", "atoms")),
        rules=int(_number(stats, "problem", "lp", "rules")),
        seconds_total=elapsed,
        seconds_first_model=found[0].seconds if found else None,
        seconds_last_model=found[-1].seconds if found else None,
        raw=dict(stats),
    )
    return SolveResult(tuple(found), statistics)


def _solve_here(
    ctl: clingo.Control,
    deadline: float | None,
    on_model: Callable[[AspModel], None] | None,
    assumptions: Sequence[int],
    began: float,
) -> tuple[list[AspModel], clingo.SolveResult, _Watch, bool]:
    """One solve on the calling thread, watched: its models, clingo's outcome, the watch and
    whether Ctrl-C was pressed."""
    found: list[AspModel] = []
    watch = _Watch(ctl, deadline)
    with _ctrl_c_as_a_flag() as pressed:
        dog = _watchdog()
        dog.arm(watch)
        try:
            with ctl.solve(yield_=True, assumptions=list(assumptions)) as handle:
                for m in handle:
                    model = AspModel(
                        m.number,
                        tuple(m.symbols(shown=True)),
                        tuple(m.cost),
                        time.perf_counter() - began,
                        m.optimality_proven,
                    )
                    found.append(model)
                    if on_model is not None:
                        on_model(model)
                    if pressed.is_set():
                        handle.cancel()
                        break
                outcome = handle.get()
        finally:
            dog.disarm(watch)
    return found, outcome, watch, pressed.is_set()
