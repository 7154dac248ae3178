"""Property-based testing helpers for ALFA control programs.

``atlantis.testing`` offers hypothesis strategies (see :mod:`atlantis.testing.strategies`):

- :func:`alfa_programs` / :func:`alfa_program_specs`: well-typed ALFA programs that compile;
- :func:`sensor_traces`: cycle times and sensor values that fit a program's sensors;
- :func:`alfa_mutations`: mutated, mostly broken, program texts for fuzzing;
- :func:`sequencer_schedules` / :func:`parameter_settings` / :func:`run_schedule` (in
  :mod:`atlantis.testing.schedules`): enable/disable schedules and parameter values, to test a
  program the way the sequencer drives it.

The strategies need the ``hypothesis`` package (``pip install hypothesis``). Importing
``atlantis.testing`` works without it; using one of the strategies raises an ``ImportError``
that says how to install it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from atlantis.testing.schedules import (
        Command,
        Schedule,
        parameter_settings,
        run_schedule,
        sequencer_schedules,
    )
    from atlantis.testing.strategies import (
        ALL_CHANNEL_KINDS,
        ALL_SENSOR_TYPES,
        GeneratedProgram,
        SensorTrace,
        alfa_mutations,
        alfa_program_specs,
        alfa_programs,
        sensor_traces,
    )

__all__ = [
    "ALL_CHANNEL_KINDS",
    "ALL_SENSOR_TYPES",
    "Command",
    "GeneratedProgram",
    "Schedule",
    "SensorTrace",
    "alfa_mutations",
    "alfa_program_specs",
    "alfa_programs",
    "parameter_settings",
    "run_schedule",
    "sensor_traces",
    "sequencer_schedules",
]
#: The names :mod:`atlantis.testing.schedules` defines; the rest come from ``strategies``.
_SCHEDULES = frozenset(
    {"Command", "Schedule", "parameter_settings", "run_schedule", "sequencer_schedules"}
)


def __getattr__(name: str) -> Any:
    """Loads :mod:`atlantis.testing.strategies` or :mod:`atlantis.testing.schedules` (and so
    hypothesis) on first use."""
    if name in _SCHEDULES:
        return getattr(importlib.import_module("atlantis.testing.schedules"), name)
    if name in __all__:
        return getattr(importlib.import_module("atlantis.testing.strategies"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names, for ``dir()`` and tab completion."""
    return sorted(__all__)
