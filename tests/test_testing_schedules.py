"""The strategies that drive a program as the sequencer does (atlantis.testing.schedules), and
the laws of the ALFA environment they let a user check."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from atlantis import alfa
from atlantis.testing import (
    Command,
    Schedule,
    alfa_program_specs,
    parameter_settings,
    run_schedule,
    sensor_traces,
    sequencer_schedules,
)

PROGRAMS = alfa_program_specs(max_modules=3, channel_kinds=("maximum", "minimum", "parameter"))


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return bool(np.array_equal(a, b, equal_nan=True))


@settings(max_examples=40, deadline=None)
@given(PROGRAMS, st.data())
def test_a_quiet_schedule_is_a_plain_run(spec: Any, data: st.DataObject) -> None:
    program = alfa.compile(spec.source)
    times, sensors = data.draw(sensor_traces(program, max_length=12))
    schedule = data.draw(sequencer_schedules(program, length=len(times), change_chance=0.0))
    assert all(command.empty for command in schedule.commands)
    ran = program.instantiate().run(sensors, times)
    driven = run_schedule(program, times, sensors, schedule)
    assert set(driven) == set(ran)
    for name in ran:
        assert _same(driven[name], ran[name]), name


@settings(max_examples=40, deadline=None)
@given(PROGRAMS, st.data())
def test_the_order_of_a_cycles_commands_does_not_matter(spec: Any, data: st.DataObject) -> None:
    # Enabling one module and disabling another, or setting two parameters, between two cycles
    # is one act: the sequencer may issue them in any order.
    program = alfa.compile(spec.source)
    times, sensors = data.draw(sensor_traces(program, max_length=12))
    schedule = data.draw(sequencer_schedules(program, length=len(times), change_chance=0.6))
    reversed_schedule = Schedule(
        tuple(
            Command(c.enable[::-1], c.disable[::-1], c.parameters[::-1]) for c in schedule.commands
        )
    )
    names = spec.all_channels
    first = run_schedule(program, times, sensors, schedule, read=names)
    second = run_schedule(program, times, sensors, reversed_schedule, read=names)
    for name in names:
        assert _same(first[name], second[name]), name


@settings(max_examples=40, deadline=None)
@given(PROGRAMS, st.data())
def test_with_every_module_disabled_every_channel_holds_its_default(
    spec: Any, data: st.DataObject
) -> None:
    program = alfa.compile(spec.source)
    report = program.report()
    modules = [m["name"] for m in report["modules"]]
    times, sensors = data.draw(sensor_traces(program, max_length=8))
    schedule = Schedule((Command(disable=tuple(modules)),))
    merged = [c for c in report["channels"] if c["kind"] in ("maximum", "minimum")]
    out = run_schedule(program, times, sensors, schedule, read=[c["name"] for c in merged])
    for channel in merged:
        # A maximum channel's default is its floor, a minimum channel's its ceiling.
        assert np.all(out[channel["name"]] == channel["default"]), channel


@settings(max_examples=40, deadline=None)
@given(PROGRAMS, st.data())
def test_a_parameter_reads_back_what_the_sequencer_set(spec: Any, data: st.DataObject) -> None:
    program = alfa.compile(spec.source)
    params = [c for c in program.report()["channels"] if c["kind"] == "parameter"]
    assume(params)
    times, sensors = data.draw(sensor_traces(program, max_length=10))
    schedule = data.draw(sequencer_schedules(program, length=len(times), modules=[]))
    out = run_schedule(program, times, sensors, schedule, read=[c["name"] for c in params])
    for channel in params:
        held = channel["default"]
        for cycle, command in enumerate(schedule.commands):
            held = dict(command.parameters).get(channel["name"], held)
            assert out[channel["name"]][cycle] == held


def test_enabled_before_follows_the_schedule() -> None:
    program = alfa.compile(
        "(define-channel speed :maximum 0.0)\n"
        "(define-module a (drive speed 1.0))\n"
        "(define-module b :disabled (drive speed 2.0))"
    )
    schedule = Schedule((Command(), Command(disable=("a",), enable=("b",)), Command(enable=("a",))))
    assert schedule.enabled_before(program, "a") == [True, False, True]
    assert schedule.enabled_before(program, "b") == [False, True, True]
    times = np.arange(3, dtype=np.float64)
    out = run_schedule(program, times, {}, schedule, read=["speed"])
    assert out["speed"].tolist() == [1.0, 2.0, 2.0]


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_parameter_settings_fit_the_parameters_types(data: st.DataObject) -> None:
    program = alfa.compile(
        "(define-channel gain :parameter 1.0)\n"
        "(define-channel count :parameter 3)\n"
        "(define-channel armed :parameter :false)"
    )
    values = data.draw(parameter_settings(program, analog_min=-2.0, analog_max=2.0))
    assert values and set(values) <= {"gain", "count", "armed"}
    if "gain" in values:
        assert isinstance(values["gain"], float) and -2.0 <= values["gain"] <= 2.0
        assert math.isfinite(values["gain"])
    if "count" in values:
        assert isinstance(values["count"], int) and not isinstance(values["count"], bool)
    if "armed" in values:
        assert isinstance(values["armed"], bool)


def test_bad_arguments_are_refused() -> None:
    program = alfa.compile(
        "(define-channel g :parameter 1.0)\n(define-channel s :maximum 0.0)\n"
        "(define-module m (drive s g))"
    )
    with pytest.raises(ValueError, match="not modules of the program: n"):
        sequencer_schedules(program, modules=["n"])
    with pytest.raises(ValueError, match="not parameter channels"):
        parameter_settings(program, names=["speed"])
    with pytest.raises(ValueError, match="change_chance"):
        sequencer_schedules(program, change_chance=2.0)
    with pytest.raises(ValueError, match="a schedule of 2 cycles for a trace of 1"):
        run_schedule(program, [0.0], {}, Schedule((Command(), Command())))
