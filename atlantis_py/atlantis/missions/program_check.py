"""The load-time check that a mission's primitives fit its ALFA program.

A primitive names ALFA modules (``:enable``, ``:disable``), parameter channels (``:parameters``)
and channels its monitor reads (``:succeed``, ``:fail``). On the simulator a name the program
lacks would otherwise surface mid-run, as a failure or a crash inside the robot face; here it is
a :class:`MissionFileError` when the mission is built, naming the schema file, the primitive's
line and what the program has. Only primitives the mission can reach from its top-level tasks
are checked, so one robot's schema library can serve programs that implement part of it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from atlantis.missions.errors import MissionFileError
from atlantis.sequencer.errors import ErrorCode
from atlantis.sequencer.model import (
    Library,
    PrimitiveDef,
    PrimitiveStep,
    Step,
    SubtaskStep,
    WhenStep,
    Where,
)

__all__ = ["ProgramMismatch", "check_program", "reachable_primitives", "require_program"]


class ProgramMismatch(MissionFileError):
    """A primitive names what the program lacks: a :class:`MissionFileError` that also carries
    the schema's ``column`` and a ``code`` of the sequencer's error table, rendered as schema
    errors are (``file:line:column: ... [code]``)."""

    def __init__(
        self,
        filename: str,
        message: str,
        *,
        line: int,
        column: int,
        code: ErrorCode,
        key: str,
        table: str,
    ) -> None:
        super().__init__(filename, message, line=line, table=table, key=key)
        self.column = column
        self.code = code
        self.args = (f"{filename}:{line}:{column}: {table} {key}: {message} [{code}]",)

    def __str__(self) -> str:
        return str(self.args[0])


def reachable_primitives(library: Library, tasks: Iterable[str] | None = None) -> list[str]:
    """The primitives the tasks named (every task when None) can start, through their methods,
    clean-ups, subtasks and ``when`` branches; in the order first met."""
    pending = list(library.tasks if tasks is None else tasks)
    seen_tasks: set[str] = set()
    found: dict[str, None] = {}

    def visit(steps: Sequence[Step]) -> None:
        for step in steps:
            if isinstance(step, PrimitiveStep):
                found.setdefault(step.name, None)
            elif isinstance(step, SubtaskStep):
                pending.append(step.name)
            elif isinstance(step, WhenStep):
                visit(step.then)
                visit(step.otherwise)

    while pending:
        name = pending.pop(0)
        if name in seen_tasks or name not in library.tasks:
            continue
        seen_tasks.add(name)
        for method in library.tasks[name].methods:
            visit(method.steps)
            visit(method.cleanup)
    return [name for name in found if name in library.primitives]


def _expected(name: str, known: Sequence[str], what: str) -> str:
    close = difflib.get_close_matches(name, known, n=1)
    hint = f"; did you mean {close[0]}?" if close else ""
    listed = ", ".join(sorted(known)) or "none"
    return f"{name!r} is not {what} of the program{hint} (it has {listed})"


def _check_one(
    prim: PrimitiveDef,
    modules: Sequence[str],
    channels: Sequence[str],
    parameters: Sequence[str],
    program: str,
) -> list[ProgramMismatch]:
    errors: list[ProgramMismatch] = []
    table = f"(define-primitive {prim.name})"

    def error(where: Where, key: str, message: str, code: ErrorCode) -> None:
        errors.append(
            ProgramMismatch(
                prim.where.filename,
                f"{message} [{program}]",
                line=where.line,
                column=where.column,
                code=code,
                table=table,
                key=key,
            )
        )

    missing: set[str] = set()
    for key, names in ((":enable", prim.enable), (":disable", prim.disable)):
        for module in names:
            # :disable defaults to the :enable list: one missing module is one mistake
            if module not in modules and module not in missing:
                missing.add(module)
                error(
                    prim.where,
                    key,
                    _expected(module, modules, "a module"),
                    ErrorCode.UNKNOWN_MODULE,
                )
    for channel, expr in prim.parameters:
        if channel not in parameters:
            message = _expected(channel, parameters, "a parameter")
            error(expr.where, ":parameters", message, ErrorCode.UNKNOWN_PARAMETER)
    exprs = [(":parameters", e) for _, e in prim.parameters]
    exprs += [(":succeed", prim.succeed)] if prim.succeed is not None else []
    exprs += [(":fail", e) for _, e in prim.failures]
    for key, expr in exprs:
        for channel in sorted(expr.channels):
            if channel not in channels:
                message = _expected(channel, channels, "a channel")
                error(expr.where, key, message, ErrorCode.UNKNOWN_CHANNEL)
    return errors


def check_program(
    library: Library, report: Mapping[str, Any], tasks: Iterable[str] | None = None
) -> list[ProgramMismatch]:
    """Every mismatch between the primitives ``tasks`` can reach and a compiled program's
    ``report()`` (its modules and channels), one error each, in schema order."""
    modules = [str(m["name"]) for m in report.get("modules", [])]
    channels = [str(c["name"]) for c in report.get("channels", [])]
    parameters = [str(c["name"]) for c in report.get("channels", []) if c["kind"] == "parameter"]
    program = str(report.get("filename", "the program"))
    errors: list[ProgramMismatch] = []
    for name in reachable_primitives(library, tasks):
        errors += _check_one(library.primitives[name], modules, channels, parameters, program)
    return errors


def require_program(
    library: Library, report: Mapping[str, Any], tasks: Iterable[str] | None = None
) -> None:
    """Raise the first error :func:`check_program` finds (its message says how many more)."""
    errors = check_program(library, report, tasks)
    if errors:
        first = errors[0]
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ProgramMismatch(
            first.filename,
            first.message + more,
            line=first.line,
            column=first.column,
            code=first.code,
            table=first.table,
            key=first.key,
        )
