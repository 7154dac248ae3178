"""Where a mission's wall time goes: timers around each layer's calls.

:class:`LayerTimes` adds up wall seconds by layer (``simulator``, which includes the ALFA
cycles it runs; ``sequencer``; ``facts``; ``vision``; ``planners``; other processes under
``deliberative``). The wrappers time a back end's calls and pass them on unchanged, so that a
run with timers gives the same transcript as one without. Wall time is for the benchmark and
the metrics' speed; nothing that decides ever reads it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from atlantis.sequencer.backends import PrimitiveBackend, ProcessBackend
from atlantis.sequencer.model import PrimitiveDef
from atlantis.vocabulary import Outcome, Value

__all__ = ["LayerTimes", "TimedPrimitives", "TimedProcesses", "layer_of_process"]


def layer_of_process(name: str) -> str:
    """The layer a process's time is counted under: vision, planners or deliberative."""
    if "vision" in name:
        return "vision"
    if "plan" in name:
        return "planners"
    return "deliberative"


@dataclass
class LayerTimes:
    """Wall seconds spent in each layer, and the number of calls; and each process's wall
    seconds by name (a layer holds several: the navigator and the situation are both counted
    under ``deliberative``)."""

    seconds: dict[str, float] = field(default_factory=dict)
    calls: dict[str, int] = field(default_factory=dict)
    processes: dict[str, float] = field(default_factory=dict)

    def add(self, layer: str, seconds: float, process: str | None = None) -> None:
        """Count ``seconds`` of one call to ``layer`` (and to ``process``, if a process's)."""
        self.seconds[layer] = self.seconds.get(layer, 0.0) + seconds
        self.calls[layer] = self.calls.get(layer, 0) + 1
        if process is not None:
            self.processes[process] = self.processes.get(process, 0.0) + seconds

    def as_json(self) -> dict[str, Any]:
        """The seconds by layer, rounded to microseconds, and the calls."""
        return {
            layer: {"seconds": round(s, 6), "calls": self.calls[layer]}
            for layer, s in sorted(self.seconds.items())
        }


@dataclass(frozen=True)
class _Handle:
    layer: str
    inner: object
    name: str


class TimedPrimitives:
    """A primitive back end whose calls are timed under ``control`` (the monitor reads ALFA
    channels through the robot face; the initiator enables modules)."""

    def __init__(self, inner: PrimitiveBackend, times: LayerTimes) -> None:
        self.inner = inner
        self.times = times

    def start(self, prim: PrimitiveDef, args: Mapping[str, Value], now: float) -> object:
        """Start it, timed."""
        began = time.perf_counter()
        try:
            return self.inner.start(prim, args, now)
        finally:
            self.times.add("control", time.perf_counter() - began)

    def poll(self, handle: object, now: float) -> Outcome | None:
        """Poll it, timed."""
        began = time.perf_counter()
        try:
            return self.inner.poll(handle, now)
        finally:
            self.times.add("control", time.perf_counter() - began)

    def set_parameter(self, handle: object, channel: str, value: float, now: float) -> None:
        """A ``(set ...)`` step, timed: passed on when the inner back end can set parameters."""
        began = time.perf_counter()
        try:
            setter = getattr(self.inner, "set_parameter", None)
            if setter is None:
                raise AttributeError("the primitive back end cannot set parameters")
            setter(handle, channel, value, now)
        finally:
            self.times.add("control", time.perf_counter() - began)

    def terminate(self, handle: object, now: float) -> None:
        """Terminate it, timed."""
        began = time.perf_counter()
        try:
            self.inner.terminate(handle, now)
        finally:
            self.times.add("control", time.perf_counter() - began)


class TimedProcesses:
    """A process back end whose calls are timed under the process's layer; it also keeps each
    process's wall seconds (start to end) for the metrics' planner latencies."""

    def __init__(self, inner: ProcessBackend, times: LayerTimes) -> None:
        self.inner = inner
        self.times = times
        #: (process name, wall seconds spent in its calls) of every process that ended.
        self.finished: list[tuple[str, float]] = []
        self._spent: dict[int, float] = {}
        # Handles by id, kept so that an id is not reused while its process runs.
        self._running: dict[int, _Handle] = {}

    def start(self, name: str, args: tuple[Value, ...], now: float) -> object:
        """Start it, timed."""
        layer = layer_of_process(name)
        began = time.perf_counter()
        try:
            handle = _Handle(layer, self.inner.start(name, args, now), name)
        finally:
            spent = time.perf_counter() - began
            self.times.add(layer, spent, name)
        self._spent[id(handle)] = spent
        self._running[id(handle)] = handle
        return handle

    def poll(self, handle: object, now: float) -> Outcome | None:
        """Poll it, timed."""
        assert isinstance(handle, _Handle)
        began = time.perf_counter()
        try:
            out = self.inner.poll(handle.inner, now)
        finally:
            spent = time.perf_counter() - began
            self.times.add(handle.layer, spent, handle.name)
            self._spent[id(handle)] = self._spent.get(id(handle), 0.0) + spent
        if out is not None and out.final:
            self._end(handle)
        return out

    def stop(self, handle: object, now: float) -> None:
        """Stop it, timed."""
        assert isinstance(handle, _Handle)
        began = time.perf_counter()
        try:
            self.inner.stop(handle.inner, now)
        finally:
            self.times.add(handle.layer, time.perf_counter() - began, handle.name)
        self._end(handle)

    def _end(self, handle: _Handle) -> None:
        running = self._running.pop(id(handle), None)
        spent = self._spent.pop(id(handle), 0.0)
        if running is not None:
            self.finished.append((running.name, spent))

    def close(self) -> None:
        """Close the back end."""
        close = getattr(self.inner, "close", None)
        if callable(close):
            close()
