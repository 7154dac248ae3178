"""Back ends: what a primitive activity or a deliberative process does outside the sequencer.

A primitive back end runs the initiator, polls the monitor (never blocking) and runs the
terminator. :class:`AlfaBackend` does so through a robot face (ALFA modules and channels, the
simulator's ``run.robot`` or anything with ``read``/``enable``/``disable``/``set_parameter``);
:class:`ScriptedBackend` plays outcomes and durations from a table, so schemas can be tested
without a simulator. A process back end runs deliberative processes; :class:`ScriptedProcesses`
plays them from a table too. Time is always passed in; no back end looks at a wall clock.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from atlantis.sequencer.errors import MissionError
from atlantis.sequencer.model import PrimitiveDef
from atlantis.vocabulary import Outcome as Outcome
from atlantis.vocabulary import Value, render_value


class RobotLike(Protocol):
    """The robot face the ALFA back end needs (``atlantis.sim.RobotFace`` satisfies it)."""

    def read(self, name: str) -> Any:
        """The value of a channel."""

    def enable(self, module: str) -> None:
        """Enable an ALFA module."""

    def disable(self, module: str) -> None:
        """Disable an ALFA module."""

    def set_parameter(self, name: str, value: float) -> None:
        """Set a parameter channel."""


class PrimitiveBackend(Protocol):
    """Initiator, monitor and terminator of primitive activities."""

    def start(self, prim: PrimitiveDef, args: Mapping[str, Value], now: float) -> object:
        """Run the initiator; return a handle for the monitor and the terminator."""

    def poll(self, handle: object, now: float) -> Outcome | None:
        """The monitor: an outcome, or None while the activity goes on. Never blocks."""

    def terminate(self, handle: object, now: float) -> None:
        """Run the terminator (also after the monitor reported an outcome)."""

    # Optional: ``quiet_until(handle) -> float``, the earliest time ``poll`` may return an
    # outcome (a promise: before it, poll returns None and does nothing). A back end that has
    # it is polled from then on only; one without it is polled every cycle.


class ProcessBackend(Protocol):
    """Deliberative processes: asynchronous computations that post results as facts."""

    def start(self, name: str, args: tuple[Value, ...], now: float) -> object:
        """Start a process; return its handle."""

    def poll(self, handle: object, now: float) -> Outcome | None:
        """An outcome once the process has ended (its results in ``asserts``), else None; or a
        result that is not ``final`` while it runs on (the sequencer then polls again at once)."""

    def stop(self, handle: object, now: float) -> None:
        """Interrupt the process (a computation that never ends can be stopped)."""


# ---------------------------------------------------------------------------------------------
# ALFA


@dataclass
class _AlfaActivity:
    prim: PrimitiveDef
    args: Mapping[str, Value]
    start: dict[str, Value]


class AlfaBackend:
    """Primitives on an ALFA program through a robot face: enable, set parameters, read
    channels. Monitors read the channels named in the conditions, once per poll."""

    def __init__(self, robot: RobotLike) -> None:
        self.robot = robot

    def _read(self, name: str) -> Value:
        v = self.robot.read(name)
        if isinstance(v, (bool, int, float)):
            return v
        return float(v)

    def start(self, prim: PrimitiveDef, args: Mapping[str, Value], now: float) -> object:
        """Initiator: remember the channels' values, set parameters, enable modules."""
        channels: set[str] = set()
        for expr in [prim.succeed, *(c for _, c in prim.failures)]:
            if expr is not None:
                channels |= expr.channels
        start = {c: self._read(c) for c in sorted(channels)}
        for channel, expr in prim.parameters:
            self.robot.set_parameter(channel, float(expr.fn(self._read, args, start)))
        for module in prim.enable:
            self.robot.enable(module)
        return _AlfaActivity(prim, args, start)

    def poll(self, handle: object, now: float) -> Outcome | None:
        """Monitor: the first named failure whose condition holds, else success if it holds."""
        assert isinstance(handle, _AlfaActivity)
        for name, expr in handle.prim.failures:
            if expr.fn(self._read, handle.args, handle.start):
                return Outcome(False, name)
        if handle.prim.succeed is not None and handle.prim.succeed.fn(
            self._read, handle.args, handle.start
        ):
            return Outcome(True)
        return None

    def set_parameter(self, handle: object, channel: str, value: float, now: float) -> None:
        """A ``(set label channel value)`` step: write the parameter channel while it runs."""
        assert isinstance(handle, _AlfaActivity)
        self.robot.set_parameter(channel, value)

    def terminate(self, handle: object, now: float) -> None:
        """Terminator: disable the modules."""
        assert isinstance(handle, _AlfaActivity)
        for module in handle.prim.disable:
            self.robot.disable(module)


# ---------------------------------------------------------------------------------------------
# Scripted


@dataclass(frozen=True)
class ScriptedOutcome:
    """One line of a script: after ``after`` seconds the activity ends so, posting facts."""

    after: float
    outcome: Outcome


@dataclass
class _Script:
    name: str
    args: tuple[str, ...] | None
    outcomes: list[ScriptedOutcome]
    used: int = 0


@dataclass
class _ScriptedActivity:
    ends_at: float
    outcome: Outcome
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass
class ScriptTable:
    """Scripts by name: each invocation of a name (and arguments, when given) takes the next
    outcome; the last one repeats. Names not listed take the default."""

    scripts: list[_Script] = field(default_factory=list)
    default: ScriptedOutcome | None = ScriptedOutcome(1.0, Outcome(True))

    def add(
        self, name: str, args: Sequence[Value] | None, outcomes: Sequence[ScriptedOutcome]
    ) -> None:
        """Script the invocations of ``name`` (with ``args``, or any when None)."""
        if not outcomes:
            raise MissionError(f"the script of {name} has no outcomes")
        rendered = None if args is None else tuple(render_value(a) for a in args)
        self.scripts.append(_Script(name, rendered, list(outcomes)))

    def next(self, name: str, args: Sequence[Value]) -> ScriptedOutcome:
        """The outcome of the next invocation of name with args."""
        rendered = tuple(render_value(a) for a in args)
        for s in self.scripts:
            if s.name == name and (s.args is None or s.args == rendered):
                out = s.outcomes[min(s.used, len(s.outcomes) - 1)]
                s.used += 1
                return out
        if self.default is None:
            return ScriptedOutcome(0.0, Outcome(False, "unscripted"))
        return self.default

    @staticmethod
    def from_mapping(data: Mapping[str, Any], key: str, filename: str) -> ScriptTable:
        """Read ``[[key]]`` tables: name, optional args, outcomes = [{result, after, reason,
        assert, retract}]; and an optional ``[default]``."""
        table = ScriptTable()
        for i, entry in enumerate(data.get(key, [])):
            try:
                name = str(entry["name"])
                args = entry.get("args")
                outs = [_outcome(o) for o in entry["outcomes"]]
            except (KeyError, TypeError, ValueError) as err:
                raise MissionError(f"{filename}: [[{key}]] #{i + 1}: {err}") from err
            if not outs:
                raise MissionError(f"{filename}: [[{key}]] {name} has no outcomes")
            table.scripts.append(
                _Script(name, None if args is None else tuple(render_value(a) for a in args), outs)
            )
        if "default" in data:
            d = data["default"]
            table.default = None if d.get("result") == "none" else _outcome(d)
        return table


def _outcome(o: Mapping[str, Any]) -> ScriptedOutcome:
    """One ``{result, after, reason, assert, retract}`` table."""
    result = str(o.get("result", "succeeded"))
    if result not in ("succeeded", "failed"):
        raise ValueError(f"result must be succeeded or failed, not {result!r}")
    ok = result == "succeeded"
    after = float(o.get("after", 1.0))
    if after < 0.0:
        raise ValueError(f"after must not be negative, not {after}")
    reason = str(o.get("reason", "" if ok else "failed"))
    asserts = tuple(str(f) for f in o.get("assert", ()))
    retracts = tuple(str(f) for f in o.get("retract", ()))
    return ScriptedOutcome(after, Outcome(ok, reason, asserts, retracts))


class ScriptedBackend:
    """Primitives played from a table: ``[[primitive]]`` entries of a TOML file or mapping."""

    def __init__(self, table: ScriptTable) -> None:
        self.table = table

    @classmethod
    def from_toml(cls, path: str | Path) -> ScriptedBackend:
        """Read a script file."""
        p = Path(path)
        return cls(
            ScriptTable.from_mapping(tomllib.loads(p.read_text("utf-8")), "primitive", str(p))
        )

    def start(self, prim: PrimitiveDef, args: Mapping[str, Value], now: float) -> object:
        """Take the next scripted outcome for this name and these arguments."""
        s = self.table.next(prim.name, [args[p] for p in prim.params])
        return _ScriptedActivity(now + s.after, s.outcome)

    def poll(self, handle: object, now: float) -> Outcome | None:
        """The outcome once its time has come."""
        assert isinstance(handle, _ScriptedActivity)
        return handle.outcome if now >= handle.ends_at - 1e-9 else None

    def quiet_until(self, handle: object) -> float:
        """The earliest time ``poll`` may answer: the sequencer polls it from then on only."""
        assert isinstance(handle, _ScriptedActivity)
        return handle.ends_at - 1e-9

    def terminate(self, handle: object, now: float) -> None:
        """Nothing to undo."""

    def set_parameter(self, handle: object, channel: str, value: float, now: float) -> None:
        """A ``(set ...)`` step: the script has no channels, so the value is only recorded."""
        assert isinstance(handle, _ScriptedActivity)
        handle.parameters[channel] = value


class ScriptedProcesses:
    """Deliberative processes played from a table: ``[[process]]`` entries (name, args,
    outcomes with ``after`` the simulated cost and ``assert`` the facts posted at the end)."""

    def __init__(self, table: ScriptTable) -> None:
        self.table = table
        self.stopped: list[str] = []

    def start(self, name: str, args: tuple[Value, ...], now: float) -> object:
        """Take the next scripted outcome."""
        s = self.table.next(name, args)
        return _ScriptedActivity(now + s.after, s.outcome)

    def poll(self, handle: object, now: float) -> Outcome | None:
        """The outcome once the process's cost has elapsed."""
        assert isinstance(handle, _ScriptedActivity)
        return handle.outcome if now >= handle.ends_at - 1e-9 else None

    def quiet_until(self, handle: object) -> float:
        """The earliest time ``poll`` may answer: the sequencer polls it from then on only."""
        assert isinstance(handle, _ScriptedActivity)
        return handle.ends_at - 1e-9

    def stop(self, handle: object, now: float) -> None:
        """Forget the process."""
        assert isinstance(handle, _ScriptedActivity)


@dataclass(frozen=True)
class _Routed:
    backend: ProcessBackend
    handle: object


class RoutedProcesses:
    """Processes sent by name to different back ends (the deliberative layer for the processes
    it has, the script for the rest); ``close`` closes each back end that can be closed."""

    def __init__(self, routes: Mapping[str, ProcessBackend], default: ProcessBackend) -> None:
        self.routes = dict(routes)
        self.default = default

    def start(self, name: str, args: tuple[Value, ...], now: float) -> object:
        """Start the process on its back end."""
        backend = self.routes.get(name, self.default)
        return _Routed(backend, backend.start(name, args, now))

    def poll(self, handle: object, now: float) -> Outcome | None:
        """Poll it on its back end."""
        assert isinstance(handle, _Routed)
        return handle.backend.poll(handle.handle, now)

    def stop(self, handle: object, now: float) -> None:
        """Stop it on its back end."""
        assert isinstance(handle, _Routed)
        handle.backend.stop(handle.handle, now)

    def close(self) -> None:
        """Close the back ends (stopping what still runs on them)."""
        seen: list[ProcessBackend] = []
        for b in [*self.routes.values(), self.default]:
            if any(b is s for s in seen):
                continue
            seen.append(b)
            close = getattr(b, "close", None)
            if callable(close):
                close()
