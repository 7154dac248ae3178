"""The deliberative layer: time-consuming computations (planning, vision) run as engines,
started and stopped by the sequencer like any activity, posting results into the fact database
(Gat 1991, 2.3 and 5.3.5). See ``docs/deliberative.md``.

The names below are imported on first use (PEP 562), so that a mission with no planner or
vision process, which imports only ``atlantis.deliberative.layer``, never loads clingo."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from atlantis.deliberative.clingo_process import ClingoComputation
    from atlantis.deliberative.layer import DeliberativeLayer, ProcessSpec, ProcessStats
    from atlantis.deliberative.process import (
        Computation,
        Found,
        GeneratorComputation,
        Post,
        Progress,
        generator_process,
    )

__all__ = [
    "ClingoComputation",
    "Computation",
    "DeliberativeLayer",
    "Found",
    "GeneratorComputation",
    "Post",
    "ProcessSpec",
    "ProcessStats",
    "Progress",
    "generator_process",
]

_HOMES = {
    "ClingoComputation": "clingo_process",
    "DeliberativeLayer": "layer",
    "ProcessSpec": "layer",
    "ProcessStats": "layer",
    "Computation": "process",
    "Found": "process",
    "GeneratorComputation": "process",
    "Post": "process",
    "Progress": "process",
    "generator_process": "process",
}


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
