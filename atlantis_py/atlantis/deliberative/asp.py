"""Running answer-set programs with clingo: loading with errors by file and line, solving with
every improving model kept, and clingo's statistics as a plain object.

The planners of the deliberative layer (``planners/asp/*.lp``) go through here, so an encoding
with a mistake is reported the same way everywhere: clingo's own message, with the file, line
and column it names (a :class:`PlannerError`), never a bare ``RuntimeError``.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import clingo

from atlantis.errors import AtlantisError
from atlantis.resources import data_root

__all__ = [
    "AspModel",
    "PlannerError",
    "SolveResult",
    "SolveStatistics",
    "encoding_path",
    "load_control",
    "solve",
]

_LOCATION = re.compile(r"^(?P<file>.*?):(?P<line>\d+):(?P<col>\d+)(?:-[\d:]+)?: (?P<kind>\w+): ")


class PlannerError(AtlantisError):
    """An encoding or instance clingo refused, or a planner asked something impossible.

    ``file``, ``line`` and ``column`` locate the first error clingo named (None when it named
    none); ``messages`` holds everything clingo said.
    """

    def __init__(
        self,
        message: str,
        file: str | None = None,
        line: int | None = None,
        column: int | None = None,
        messages: Sequence[str] = (),
    ) -> None:
        super().__init__(message)
        self.file = file
        self.line = line
        self.column = column
        self.messages = tuple(messages)


def encoding_path(name: str) -> Path:
    """An encoding by name (``task`` finds ``planners/asp/task.lp``) or by path."""
    p = Path(name)
    if p.suffix == ".lp" and (p.is_file() or p.is_absolute() or len(p.parts) > 1):
        return p
    return data_root() / "planners" / "asp" / f"{name.removesuffix('.lp')}.lp"


def _planner_error(what: str, messages: list[str], block_name: str) -> PlannerError:
    text = [m.replace("<block>", block_name) for m in messages]
    for m in text:
        found = _LOCATION.match(m)
        if found and found["kind"] == "error":
            return PlannerError(
                f"{what}: {m.strip()}",
                found["file"],
                int(found["line"]),
                int(found["col"]),
                text,
            )
    detail = text[0].strip() if text else "clingo gave no message"
    return PlannerError(f"{what}: {detail}", messages=text)


def load_control(
    encodings: Sequence[str | Path],
    facts: str = "",
    facts_name: str = "<instance>",
    arguments: Sequence[str] = (),
) -> clingo.Control:
    """A grounded clingo control: the encoding files, then the instance's facts.

    clingo runs on one thread (``-t1``) unless ``arguments`` say otherwise, so a search is the
    same from run to run. Errors in an encoding or in the facts raise :class:`PlannerError`
    naming the file (``facts_name`` for the facts), line and column.
    """
    messages: list[str] = []

    def logger(code: clingo.MessageCode, message: str) -> None:
        messages.append(message)

    args = list(arguments)
    if not any(a.startswith(("-t", "--parallel-mode")) for a in args):
        args.insert(0, "-t1")
    ctl = clingo.Control(args, logger=logger, message_limit=20)
    for enc in encodings:
        path = Path(enc)
        if not path.is_file():
            raise PlannerError(f"no encoding {path}", str(path))
        try:
            ctl.load(str(path))
        except RuntimeError as err:
            raise _planner_error(f"cannot load {path}", messages, facts_name) from err
    try:
        ctl.add("base", [], facts)
        ctl.ground([("base", [])])
    except RuntimeError as err:
        raise _planner_error("cannot ground the program", messages, facts_name) from err
    return ctl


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
            f"result        {self.result}",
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


def solve(
    ctl: clingo.Control,
    time_limit: float | None = None,
    on_model: Callable[[AspModel], None] | None = None,
) -> SolveResult:
    """Solve, keeping every model clingo reports (each better than the last when optimising).

    ``time_limit`` (wall-clock seconds, for experiments) stops the search; the best model so far
    is kept and the result says ``unknown`` or ``satisfiable`` rather than ``optimum``.
    ``on_model`` sees each model as it is found, on clingo's thread.
    """
    found: list[AspModel] = []
    raised: list[BaseException] = []
    began = time.perf_counter()

    def model_found(m: clingo.Model) -> bool:
        model = AspModel(
            m.number,
            tuple(m.symbols(shown=True)),
            tuple(m.cost),
            time.perf_counter() - began,
            m.optimality_proven,
        )
        found.append(model)
        if on_model is not None:
            try:
                on_model(model)
            except Exception as err:  # clingo would hide it behind a bare RuntimeError
                raised.append(err)
                return False
        return True

    with ctl.solve(on_model=model_found, async_=True) as handle:
        finished = handle.wait(time_limit) if time_limit is not None else handle.wait()
        if not finished:
            handle.cancel()
        outcome = handle.get()
    if raised:
        raise raised[0]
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
