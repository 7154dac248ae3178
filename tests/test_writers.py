"""The run's writers, held to the plain way of writing the same bytes: the replay's sensor
columns, its thinned true path (an array, as the simulator gives it) and the events' JSON
lines. The writers were made cheap for long runs; these laws say nothing else changed."""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from atlantis.missions.record import JsonLines
from atlantis.missions.replay import (
    MAX_CHANNELS,
    MAX_POINTS,
    SENSOR_POINTS,
    SensorSamples,
    martian_tracks,
    thin,
)
from atlantis.sequencer.records import Event

# ---------------------------------------------------------------- sensor samples


@dataclass
class _Face:
    """A robot face whose readings are set per sample; a channel absent from ``actuators``
    cannot be read (as a channel the simulated robot does not have)."""

    readings: dict[str, Any] = field(default_factory=dict)
    actuators: dict[str, Any] = field(default_factory=dict)

    def sensors(self) -> dict[str, Any]:
        return dict(self.readings)

    def read(self, channel: str) -> Any:
        if channel not in self.actuators:
            raise KeyError(channel)
        return self.actuators[channel]


@dataclass
class _Simulation:
    robot: _Face
    time: float = 0.0


@dataclass
class _Assembly:
    simulation: _Simulation
    channels: list[str]


def _plain_samples(
    samples: list[tuple[float, dict[str, Any], dict[str, Any]]], channels: list[str]
) -> tuple[list[float], dict[str, list[float]]]:
    """The samples taken the plain way: every sample, every kept channel padded with NaN up
    to the samples before it, then its value (NaN when unreadable or not a number)."""
    times: list[float] = []
    values: dict[str, list[float]] = {}
    next_at = -math.inf
    for now, sensors, actuators in samples:
        if now + 1e-9 < next_at:
            continue
        next_at = now + 1.0
        readings = dict(sensors)
        readings.update({c: actuators[c] for c in channels if c in actuators})
        if values:
            names = list(values)
        else:
            chosen = [c for c in channels if c in readings]
            chosen += sorted(n for n in readings if n not in chosen)
            names = chosen[:MAX_CHANNELS]
        for name in names:
            if name not in values:
                values[name] = [math.nan] * len(times)
            value = readings.get(name)
            ok = isinstance(value, bool | int | float)
            values[name].append(float(value) if ok else math.nan)
        times.append(now)
    return times, values


_NAMES = [f"_sonar_{k}" for k in range(20)] + ["speed", "turn"]
_VALUE = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=32),
    st.integers(-5, 5),
    st.booleans(),
    st.just("stuck"),
    st.none(),
)
_READINGS = st.dictionaries(st.sampled_from(_NAMES), _VALUE, max_size=24)
_SAMPLES = st.lists(
    st.tuples(st.floats(0.0, 1.5), _READINGS, _READINGS), min_size=0, max_size=40
).map(
    # Times as the run has them: from the clock, never backwards.
    lambda rows: [(sum(r[0] for r in rows[: k + 1]), r[1], r[2]) for k, r in enumerate(rows)]
)


@given(_SAMPLES, st.lists(st.sampled_from(_NAMES), unique=True, max_size=4))
def test_the_sensor_columns_are_the_plain_ways(
    samples: list[tuple[float, dict[str, Any], dict[str, Any]]], channels: list[str]
) -> None:
    face = _Face()
    simulation = _Simulation(face)
    sampler = SensorSamples(_Assembly(simulation, channels))
    for now, sensors, actuators in samples:
        face.readings, face.actuators, simulation.time = sensors, actuators, now
        sampler.write([])
    times, values = _plain_samples(samples, channels)
    assert sampler.times == times
    assert list(sampler.values) == list(values)
    # NaN is not equal to itself: compared as the JSON the page gets (NaN as null).
    assert json.dumps(sampler.values).replace("NaN", "null") == json.dumps(values).replace(
        "NaN", "null"
    )
    assert all(len(column) == len(times) for column in sampler.values.values())


_COLUMN = st.lists(st.one_of(st.floats(-1e3, 1e3), st.just(math.nan)), max_size=40)


@given(
    st.dictionaries(st.sampled_from(_NAMES), _COLUMN, max_size=3),
    st.sampled_from([0, SENSOR_POINTS - 10, SENSOR_POINTS + 7, 3 * SENSOR_POINTS]),
)
def test_the_thinned_channels_are_the_readable_samples_thinned(
    columns: dict[str, list[float]], pad: int
) -> None:
    # Long enough, at times, that the channels are thinned: ``pad`` samples more, every
    # third unreadable.
    length = min((len(c) for c in columns.values()), default=0)
    sampler = SensorSamples(None)
    sampler.times = [0.5 * k for k in range(length + pad)]
    sampler.values = {
        name: column[:length] + [math.nan if k % 3 == 0 else 0.25 * k for k in range(pad)]
        for name, column in columns.items()
    }
    plain = {
        name: thin(
            [(t, v) for t, v in zip(sampler.times, values, strict=True) if math.isfinite(v)],
            SENSOR_POINTS,
        )
        for name, values in sampler.values.items()
    }
    assert sampler.channels() == plain


_WHERE = st.tuples(st.floats(-50, 50), st.floats(-50, 50))


@given(
    st.lists(st.lists(_WHERE, max_size=3), max_size=60),
    st.sampled_from([0, MAX_POINTS - 10, MAX_POINTS + 7, 3 * MAX_POINTS]),
)
def test_the_martian_tracks_are_each_martians_samples_thinned(
    wheres: list[list[tuple[float, float]]], pad: int
) -> None:
    # Long enough, at times, that the tracks are thinned: ``pad`` samples of two martians.
    samples = [(0.5 * k, where) for k, where in enumerate(wheres)]
    samples += [(1e3 + k, [(1.0 * k, 2.0), (3.0, -1.0 * k)]) for k in range(pad)]
    count = max((len(where) for _, where in samples), default=0)
    plain = [thin([(t, *where[k]) for t, where in samples if len(where) > k]) for k in range(count)]
    assert martian_tracks(samples) == plain


# ---------------------------------------------------------------- the true path

_POSES = st.lists(
    st.tuples(
        st.floats(0, 1e5),
        st.floats(-1e3, 1e3),
        st.one_of(st.floats(-1e3, 1e3), st.just(math.inf), st.just(math.nan)),
        st.floats(-4, 4),
    ),
    max_size=120,
)


@given(_POSES, st.integers(2, 60))
def test_the_path_thinned_as_an_array_is_the_path_thinned_as_rows(
    rows: list[tuple[float, float, float, float]], limit: int
) -> None:
    array = np.array(rows, dtype=float).reshape(-1, 4)
    as_rows = thin([tuple(p) for p in array], limit)
    assert thin(array, limit) == as_rows
    assert json.dumps(thin(array, limit)) == json.dumps(as_rows)


# ---------------------------------------------------------------- events.jsonl

_JSON_VALUE = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(10**6), 10**6),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=8),
    ),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner),
    max_leaves=8,
)
_EVENTS = st.lists(
    st.builds(
        Event,
        time=st.floats(0, 1e5),
        cycle=st.integers(0, 10**5),
        kind=st.sampled_from(["say", "task-start", "process-result"]),
        data=st.dictionaries(st.text(min_size=1, max_size=6), _JSON_VALUE, max_size=4),
        depth=st.integers(0, 5),
    ),
    max_size=6,
)


@given(st.lists(_EVENTS, max_size=4))
def test_the_json_lines_are_json_dumps_with_sorted_keys(cycles: list[list[Event]]) -> None:
    stream = io.StringIO()
    sink = JsonLines(stream, close=False)
    for events in cycles:
        sink.write(events)
    end = {"event": "mission-end", "stopped_by": "done", "cycles": len(cycles)}
    sink.finish(end)
    plain = "".join(
        json.dumps(e.as_json(), sort_keys=True) + "\n" for events in cycles for e in events
    )
    assert stream.getvalue() == plain + json.dumps(end, sort_keys=True) + "\n"
