"""A run's replay (``replay.html``): one self-contained page a person opens in a browser.

The page holds its data as JSON inside a ``<script type="application/json">`` and its code
and style inline; it loads nothing from the network. It shows the world drawn to scale (pan
by dragging, zoom with the wheel), the true path (world face) and the believed one
(odometry), the boulders believed against the true obstacles, the martians, a time slider
with play/pause at chosen speeds, the transcript scrolled to the cycle under the slider (a
click on a line moves the slider there), failures and collisions on the timeline, the task
bin at that moment and plots of a few channels over time with a cursor.

Size bound: the pose tracks are thinned to at most :data:`MAX_POINTS` points each (every
event is kept; the cycle banners, which are most of a long run's events, are stored as
columns), and the sensors are sampled every simulated second, at most 16 channels thinned to
1,000 samples each: a page is about 18 KB of code, 20 bytes a cycle, 30 a track point, up to
250 KB of sensors and the other events as JSON (an eight-hour run of 0.5 s cycles: 2 MB).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from atlantis.missions.errors import MissionError
from atlantis.missions.record import end_line
from atlantis.sequencer import transcript

if TYPE_CHECKING:
    from atlantis.missions.run import MissionRun

__all__ = [
    "MAX_CHANNELS",
    "MAX_POINTS",
    "REPLAY",
    "SENSOR_POINTS",
    "SensorSamples",
    "martian_tracks",
    "render",
    "replay_data",
    "thin",
    "write_replay",
]

#: The file a run's replay is written to, beside ``metrics.json``.
REPLAY = "replay.html"

#: At most this many points a track (true path, believed path, each martian): more than a
#: screen's width of pixels shows, few enough that an eight-hour run opens in seconds.
MAX_POINTS = 4000

#: At most this many sensor channels are kept (in their names' order), each thinned to
#: SENSOR_POINTS samples (a plot is narrower than that): at most about 250 KB of a page.
MAX_CHANNELS = 16
SENSOR_POINTS = 1000

#: Simulated seconds between two sensor samples.
SENSOR_PERIOD = 1.0

#: The world file's tables the page draws.
_WORLD_KEYS = (
    "world",
    "wall",
    "door",
    "polygon",
    "circle",
    "rock",
    "home_base",
    "quarry",
    "martian",
    "beacon",
    "toy",
    "landmark",
    "compass_anomaly",
)


def thin(rows: Sequence[Sequence[float]], limit: int = MAX_POINTS) -> list[list[float]]:
    """At most ``limit`` of ``rows``, evenly spaced, the first and the last always kept;
    each value rounded to the millimetre (the millisecond), so equal runs give equal bytes."""
    return [_rounded(rows[k]) for k in _picks(len(rows), limit)]


def _picks(count: int, limit: int) -> Sequence[int]:
    """The indices :func:`thin` keeps of ``count`` rows: chosen before any row is built, so
    a long run's track costs the rows kept, not the rows it had."""
    if limit < 2:
        raise MissionError(f"a track needs at least 2 points, not {limit}")
    if count <= limit:
        return range(count)
    step = (count - 1) / (limit - 1)
    return [round(k * step) for k in range(limit)]


def martian_tracks(
    martians: Sequence[tuple[float, Sequence[tuple[float, float]]]],
) -> list[list[list[float]]]:
    """The k-th martian's thinned ``[t, x, y]`` track for each k, from ``(t, where)`` samples
    (``where``: each martian's ``(x, y)``; a sample that has no k-th martian is left out)."""
    count = max((len(where) for _, where in martians), default=0)
    tracks: list[list[list[float]]] = []
    for k in range(count):
        seen = [i for i, (_, where) in enumerate(martians) if len(where) > k]
        kept = (seen[j] for j in _picks(len(seen), MAX_POINTS))
        tracks.append([_rounded((martians[i][0], *martians[i][1][k])) for i in kept])
    return tracks


def _rounded(row: Sequence[float]) -> list[float]:
    return [round(float(v), 3) if math.isfinite(float(v)) else 0.0 for v in row]


def _world(run: MissionRun) -> dict[str, Any]:
    """The drawn parts of the run's world file (empty on the scripted back end)."""
    if run.assembly.world_path is None:
        return {}
    from atlantis.sim.plot import load_world_table

    try:
        table = load_world_table(run.assembly.world_path)
    except (OSError, ValueError) as err:
        raise MissionError(f"cannot read the world {run.assembly.world_path}: {err}") from None
    return {key: table[key] for key in _WORLD_KEYS if key in table}


def _transcript(
    events: Sequence[Any],
) -> tuple[list[list[Any]], list[dict[str, Any]], list[str]]:
    """The cycles as columns ``[cycle, time, start status, end status]`` (status as indices
    into a table), and every other event with its transcript lines (``_lines``)."""
    statuses: list[str] = []
    index: dict[str, int] = {}

    def status(name: object) -> int:
        key = str(name)
        if key not in index:
            index[key] = len(statuses)
            statuses.append(key)
        return index[key]

    cycles: list[list[Any]] = []
    others: list[dict[str, Any]] = []
    for event in events:
        if event.kind == "cycle":
            cycles.append([event.cycle, round(event.time, 3), status(event.data["status"]), -1])
        elif event.kind == "cycle-end":
            if cycles and cycles[-1][0] == event.cycle:
                cycles[-1][3] = status(event.data["status"])
        else:
            record = event.as_json()
            record["_lines"] = transcript.lines([event])
            others.append(record)
    return cycles, others, statuses


class SensorSamples:
    """An event sink that reads the program's actuator channels and the simulated robot's
    sensors at the end of a cycle, every SENSOR_PERIOD simulated seconds, for the replay's
    plots (nothing on the scripted back end)."""

    def __init__(self, assembly: Any) -> None:
        self.assembly = assembly
        self.times: list[float] = []
        self.values: dict[str, list[float]] = {}
        self._next = -math.inf

    def write(self, events: Sequence[Any]) -> None:
        """Sample the sensors if a period has gone by since the last sample."""
        simulation = self.assembly.simulation
        if simulation is None:
            return
        now = float(simulation.time)
        if now + 1e-9 < self._next:
            return
        self._next = now + SENSOR_PERIOD
        face = simulation.robot
        readings: dict[str, Any] = dict(face.sensors())
        # The program's actuator channels first (what the control layer decided), then the
        # sensors (what it saw), within the page's budget of plots.
        for channel in self.assembly.channels:
            try:
                readings[channel] = face.read(channel)
            except (KeyError, TypeError, ValueError):
                continue
        if not self.values:
            chosen = [c for c in self.assembly.channels if c in readings]
            chosen += sorted(n for n in readings if n not in chosen)
            names = chosen[:MAX_CHANNELS]
            # Made once, at the first sample: a list built per sample as setdefault's
            # argument made every sample cost the run's length (an eight-hour run: 12 s).
            for name in names:
                self.values[name] = [math.nan] * len(self.times)
        for name, column in self.values.items():
            value = readings.get(name)
            column.append(float(value) if isinstance(value, bool | int | float) else math.nan)
        self.times.append(now)

    def finish(self, end: dict[str, Any]) -> None:
        """Nothing to close."""

    def channels(self) -> dict[str, list[list[float]]]:
        """Each channel as thinned ``[t, value]`` rows (unreadable samples left out)."""
        out: dict[str, list[list[float]]] = {}
        times = self.times
        for name, values in self.values.items():
            readable = [i for i, v in enumerate(values) if math.isfinite(v)]
            kept = (readable[j] for j in _picks(len(readable), SENSOR_POINTS))
            out[name] = [_rounded((times[i], values[i])) for i in kept]
        return out


def replay_data(run: MissionRun) -> dict[str, Any]:
    """Everything the page shows, JSON-ready: the world, the tracks (thinned), every event,
    failures and collisions, the beliefs at the end."""
    from atlantis.missions.figure import beliefs

    metrics = run.metrics()
    cycles, others, statuses = _transcript(run.sequencer.events)
    simulation = run.assembly.simulation
    poses: list[list[float]] = []
    if simulation is not None:
        # Thinned as the array it is: its rows as tuples first cost a second a long run
        # (the true path is kept at 50 Hz), for the 4,000 of them the page keeps.
        poses = thin(simulation.world.poses())
    boulders, goals = beliefs(run.sequencer.facts, run.sequencer.now)
    martians = martian_tracks(run.martians)
    end = run.end_record()
    samplers = [sink for sink in run.sinks if isinstance(sink, SensorSamples)]
    return {
        "mission": run.name,
        "seed": run.mission.spec.mission.seed,
        "period": run.period,
        "end": end,
        "end_line": end_line(end) if run.stopped_by is not None else None,
        "world": _world(run),
        "poses": poses,
        "believed": thin([row[:3] for row in run.believed]),
        "martians": martians,
        "boulders": [_rounded(b) for b in boulders],
        "goals": [[label, round(x, 3), round(y, 3)] for label, x, y in goals],
        "cycles": cycles,
        "statuses": statuses,
        "events": others,
        "failures": [
            {"time": f.time, "what": f.what, "reason": f.reason, "layer": f.layer}
            for f in metrics.failures
        ],
        "collisions": [asdict(c) for c in metrics.collisions],
        "max_points": MAX_POINTS,
        "scan": _scan(others),
        "sensors": samplers[0].channels() if samplers else {},
    }


def _scan(events: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """The cameras' field of view (rad) and the range a view clears, as the vision process's
    defaults have them: how a ``(scanned x y direction time)`` view is drawn. Empty for a run
    that asserted no view, which has none to draw, so that it never imports vision and NumPy."""
    if not any(_asserts_a_view(e) for e in events):
        return {}
    from atlantis.deliberative.vision import BoulderMapper

    defaults = BoulderMapper()
    return {"fov": round(defaults.fov, 6), "range": defaults.clear_range}


def _asserts_a_view(event: Mapping[str, Any]) -> bool:
    facts = list(event.get("asserts", ()))
    if event.get("event") == "assert":
        facts.append(event.get("fact", ""))
    return any(str(f).lstrip("( ").startswith("scanned") for f in facts)


def render(data: dict[str, Any]) -> str:
    """The page for ``data`` (from :func:`replay_data`): one HTML document, nothing external."""
    # Every "<" inside the JSON is escaped, so no string in it can close the script element.
    payload = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    payload = payload.replace("<", "\\u003c")
    title = f"{data['mission']} (seed {data['seed']})"
    return (
        _PAGE.replace("@@TITLE@@", _escape(title))
        .replace("@@STYLE@@", _asset("replay.css"))
        .replace("@@SCRIPT@@", _asset("replay.js"))
        .replace("@@DATA@@", payload)
    )


def _asset(name: str) -> str:
    """The page's style or code, shipped beside this module (inlined: the page loads nothing)."""
    try:
        return (resources.files("atlantis.missions") / name).read_text(encoding="utf-8")
    except OSError as err:
        raise MissionError(f"the replay's {name} is missing from the package: {err}") from None


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write_replay(run: MissionRun, out: Path) -> Path:
    """Write ``out/replay.html`` for ``run`` (finished or interrupted); its path."""
    path = Path(out) / REPLAY
    text = render(replay_data(run))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise MissionError(f"cannot write {path}: {err.strerror or err}") from None
    return path


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@@TITLE@@ replay</title>
<style>@@STYLE@@</style>
</head>
<body>
<header><b id="title">@@TITLE@@</b> <span id="outcome"></span></header>
<main>
<section id="left">
<svg id="map" xmlns="http://www.w3.org/2000/svg"><g id="world"></g></svg>
<div id="controls">
<button id="play" type="button">play</button>
<select id="speed" title="simulated seconds a second">
<option value="1">1x</option><option value="5">5x</option>
<option value="20" selected>20x</option><option value="100">100x</option>
<option value="1000">1000x</option>
</select>
<input id="slider" type="range" min="0" max="0" value="0" step="1">
<span id="clock"></span>
</div>
<svg id="timeline" xmlns="http://www.w3.org/2000/svg" height="14"></svg>
<div id="plots"></div>
</section>
<section id="right">
<h3>Task bin</h3><div id="bin"></div>
<h3>Transcript</h3><div id="transcript"></div>
</section>
</main>
<script type="application/json" id="replay-data">@@DATA@@</script>
<script>@@SCRIPT@@</script>
</body>
</html>
"""
