"""Hypothesis strategies for driving an ALFA program the way the sequencer drives it.

Between two control cycles the sequencer does three things to a running program, and nothing
else (ARCHITECTURE.md, "the ALFA environment"): it enables modules, disables modules and sets
parameter channels. A :class:`Schedule` is one such set of commands per cycle;
:func:`sequencer_schedules` draws schedules that fit a program, :func:`parameter_settings` draws
values for its parameter channels, and :func:`run_schedule` runs the program over a sensor trace
under a schedule, so a property can be stated about a program *as the sequencer uses it*:

>>> from hypothesis import given, strategies as st
>>> from atlantis import alfa
>>> from atlantis.testing import run_schedule, sensor_traces, sequencer_schedules
>>> program = alfa.compile('''
... (define-channel limit :parameter 1.0)
... (define-channel speed :maximum 0.0 :actuator "_speed")
... (define-module cruise (drive speed limit))''')
>>> @given(st.data())
... def test_speed_follows_the_limit_only_while_cruising(data):
...     times, sensors = data.draw(sensor_traces(program, length=8))
...     schedule = data.draw(sequencer_schedules(program, length=8))
...     out = run_schedule(program, times, sensors, schedule, read=["speed", "limit"])
...     for cycle, cruising in enumerate(schedule.enabled_before(program, "cruise")):
...         expected = max(0.0, out["limit"][cycle]) if cruising else 0.0
...         assert out["speed"][cycle] == expected
>>> test_speed_follows_the_limit_only_while_cruising()

A parameter set before a cycle is latched by that cycle, like a sensor; a disabled module's
drives are gone from its channels in the same cycle (the maximum channel falls to its floor).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

try:
    from hypothesis import strategies as st
    from hypothesis.strategies import DrawFn, SearchStrategy
except ImportError as _exc:  # pragma: no cover - exercised only without hypothesis
    raise ImportError(
        "atlantis.testing needs the hypothesis package; install it with `pip install hypothesis`"
        " (or `pip install atlantis-robotics[test]`)"
    ) from _exc

import numpy as np
import numpy.typing as npt

__all__ = [
    "Command",
    "Schedule",
    "parameter_settings",
    "run_schedule",
    "sequencer_schedules",
]

Scalar = bool | int | float


class _Program(Protocol):
    """What is needed of a compiled program (``atlantis.alfa.Program``)."""

    def report(self) -> dict[str, Any]:
        """The compile report."""
        ...

    def instantiate(self) -> Any:
        """A fresh runtime."""
        ...


@dataclass(frozen=True)
class Command:
    """What the sequencer does to a program between two cycles: the modules it enables and
    disables and the parameter channels it sets, applied in that order before the cycle runs."""

    enable: tuple[str, ...] = ()
    disable: tuple[str, ...] = ()
    parameters: tuple[tuple[str, Scalar], ...] = ()

    @property
    def empty(self) -> bool:
        """True when the command changes nothing."""
        return not (self.enable or self.disable or self.parameters)

    def apply(self, runtime: Any) -> None:
        """Apply the command to a runtime (or anything with enable/disable/set_parameter)."""
        for module in self.enable:
            runtime.enable(module)
        for module in self.disable:
            runtime.disable(module)
        for name, value in self.parameters:
            runtime.set_parameter(name, value)


@dataclass(frozen=True)
class Schedule:
    """One :class:`Command` per cycle: ``commands[i]`` is applied just before cycle ``i``."""

    commands: tuple[Command, ...]

    def __len__(self) -> int:
        return len(self.commands)

    def enabled_before(self, program: _Program, module: str) -> list[bool]:
        """Whether ``module`` is enabled while each cycle runs (its initial state first, then
        every enable and disable of the schedule)."""
        state = _modules(program)[module]
        out = []
        for command in self.commands:
            if module in command.enable:
                state = True
            if module in command.disable:
                state = False
            out.append(state)
        return out


def _modules(program: _Program) -> dict[str, bool]:
    """Module name -> enabled at the start."""
    return {str(m["name"]): bool(m["enabled"]) for m in program.report()["modules"]}


def _parameters(program: _Program) -> dict[str, str]:
    """Parameter channel name -> its type (``bit``, ``digital`` or ``analog``)."""
    return {
        str(c["name"]): str(c["type"]).lower()
        for c in program.report()["channels"]
        if c.get("kind") == "parameter"
    }


def parameter_settings(
    program: _Program,
    *,
    names: Sequence[str] | None = None,
    analog_min: float = -1e3,
    analog_max: float = 1e3,
    digital_min: int = -1000,
    digital_max: int = 1000,
) -> SearchStrategy[dict[str, Scalar]]:
    """A strategy of values for a program's parameter channels (all of them, or ``names``):
    a dict from channel name to a value of the channel's type, with at least one entry where
    the program has a parameter. Values shrink towards zero (false for a BIT)."""
    declared = _parameters(program)
    chosen = list(declared) if names is None else list(names)
    unknown = [n for n in chosen if n not in declared]
    if unknown:
        raise ValueError(f"not parameter channels of the program: {', '.join(unknown)}")
    if not (math.isfinite(analog_min) and math.isfinite(analog_max) and analog_min <= analog_max):
        raise ValueError("need finite analog_min <= analog_max")
    if digital_min > digital_max:
        raise ValueError("need digital_min <= digital_max")
    values: dict[str, SearchStrategy[Scalar]] = {
        "bit": st.booleans(),
        "digital": st.integers(digital_min, digital_max),
        "analog": st.floats(analog_min, analog_max, allow_nan=False, allow_infinity=False),
    }
    if not chosen:
        return st.just({})
    return _settings(chosen, {name: values[declared[name]] for name in chosen})


def _settings(
    names: Sequence[str], values: Mapping[str, SearchStrategy[Scalar]]
) -> SearchStrategy[dict[str, Scalar]]:
    """At least one of ``names``, each with a value of its own strategy."""

    @st.composite
    def draw_settings(draw: DrawFn) -> dict[str, Scalar]:
        picked = draw(st.lists(st.sampled_from(list(names)), min_size=1, unique=True))
        return {name: draw(values[name]) for name in sorted(picked)}

    return draw_settings()


def sequencer_schedules(
    program: _Program,
    *,
    length: int | None = None,
    min_length: int = 1,
    max_length: int = 30,
    modules: Sequence[str] | None = None,
    parameters: Sequence[str] | None = None,
    change_chance: float = 0.3,
    **value_bounds: Any,
) -> SearchStrategy[Schedule]:
    """A strategy of schedules for ``program``: per cycle, which modules the sequencer enables
    or disables and which parameter channels it sets (by default every module and every
    parameter may be touched; ``modules=[]`` or ``parameters=[]`` keeps them still).

    About ``change_chance`` of the cycles carry a command; the rest leave the program alone, so
    a schedule looks like a sequencer's, mostly quiet. Schedules shrink towards doing nothing.
    ``value_bounds`` go to :func:`parameter_settings` (``analog_min`` …).
    """
    known = _modules(program)
    movable = list(known) if modules is None else list(modules)
    unknown = [m for m in movable if m not in known]
    if unknown:
        raise ValueError(f"not modules of the program: {', '.join(unknown)}")
    settable = list(_parameters(program)) if parameters is None else list(parameters)
    if length is not None:
        min_length = max_length = length
    if not 0 <= min_length <= max_length:
        raise ValueError("need 0 <= min_length <= max_length")
    if not 0.0 <= change_chance <= 1.0:
        raise ValueError("need 0 <= change_chance <= 1")
    settings = (
        parameter_settings(program, names=settable, **value_bounds) if settable else st.just({})
    )

    @st.composite
    def command(draw: DrawFn) -> Command:
        if change_chance == 0.0 or draw(st.floats(0.0, 1.0)) >= change_chance:
            return Command()
        toggled: list[str] = (
            draw(st.lists(st.sampled_from(movable), unique=True)) if movable else []
        )
        switched_on = [draw(st.booleans()) for _ in toggled]
        enable = tuple(sorted(m for m, on in zip(toggled, switched_on, strict=True) if on))
        disable = tuple(sorted(m for m in toggled if m not in enable))
        sets_parameters: bool = bool(settable) and draw(st.booleans())
        values: dict[str, Scalar] = draw(settings) if sets_parameters else {}
        return Command(enable, disable, tuple(values.items()))

    return st.lists(command(), min_size=min_length, max_size=max_length).map(
        lambda commands: Schedule(tuple(commands))
    )


def run_schedule(
    program: _Program,
    times: npt.ArrayLike,
    sensors: Mapping[str, npt.ArrayLike],
    schedule: Schedule,
    *,
    read: Sequence[str] | None = None,
) -> dict[str, npt.NDArray[Any]]:
    """Run a fresh instance of ``program`` one cycle per time, applying the schedule's command
    before each cycle, and return each channel in ``read`` (default: the actuators) after every
    cycle, as ``Runtime.run`` does. The schedule may be shorter than the trace (the rest of the
    cycles run with no command), never longer."""
    clock = np.asarray(times, dtype=np.float64)
    if len(schedule) > len(clock):
        raise ValueError(f"a schedule of {len(schedule)} cycles for a trace of {len(clock)}")
    columns = {name: np.asarray(values) for name, values in sensors.items()}
    for name, values in columns.items():
        if len(values) != len(clock):
            raise ValueError(f"sensor {name} has {len(values)} values for {len(clock)} cycles")
    if read is None:
        read = [str(c["name"]) for c in program.report()["channels"] if c.get("actuator")]
    runtime = program.instantiate()
    samples: dict[str, list[Any]] = {name: [] for name in read}
    for cycle, now in enumerate(clock.tolist()):
        for name, values in columns.items():
            value = values[cycle]
            runtime.set_sensor(name, value.item() if np.ndim(value) == 0 else value)
        if cycle < len(schedule):
            schedule.commands[cycle].apply(runtime)
        runtime.step(now)
        for name in read:
            samples[name].append(runtime.read(name))
    return {name: np.asarray(values) for name, values in samples.items()}
