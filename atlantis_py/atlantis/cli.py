"""The ``atlantis`` command.

``atlantis alfa check FILE`` compiles an ALFA program and prints its report (or its errors);
``atlantis alfa run FILE --trace sensors.csv`` runs it over a trace of sensor readings and prints
the actuator outputs as CSV; ``atlantis alfa format FILE`` prints it in canonical form.
``atlantis sim run WORLD ROBOT PROGRAM --until T`` runs a robot under an ALFA program in a
simulated world (docs/sim.md) and writes its trajectory, its events and a figure of the run.

Exit status: 0 when the job succeeded, 1 when it failed (a compile error, a bad trace, a file
that cannot be read), 2 for a usage error.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from atlantis import cli_alfa_c
from atlantis.errors import AlfaError, AtlantisError
from atlantis.resources import resolve

logger = logging.getLogger(__name__)

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
#: A run stopped by Ctrl-C, as shells report a process ended by SIGINT.
EXIT_INTERRUPTED = 130

DUMP_STAGES = ("read", "expand", "lower")

_TRUE = frozenset({"true", ":true", "#t", "t", "on", ":on", "yes"})
_FALSE = frozenset({"false", ":false", "#f", "nil", "off", ":off", "no"})


class JobFailed(AtlantisError):
    """A job that cannot be done; the message says why, and the command exits with status 1."""


# --------------------------------------------------------------------------- errors


def _diagnostics(error: Exception) -> list[Any]:
    """Every diagnostic an ``AlfaError`` carries (at least the error itself)."""
    items = getattr(error, "diagnostics", None)
    if isinstance(items, list | tuple) and items:
        return list(items)
    return [error]


def _rendered(diagnostic: Any) -> str:
    """A diagnostic as the Rust core renders it: the location, the code and the message, then
    the source line with a caret (one renderer for the library and the command line)."""
    if isinstance(diagnostic, dict):
        return str(diagnostic.get("rendered") or diagnostic.get("message"))
    return str(getattr(diagnostic, "rendered", None) or diagnostic)


def error_lines(error: BaseException) -> list[str]:
    """What the command line prints for an error: an ALFA compile error's diagnostics, each
    rendered with its caret, then one ``atlantis: error: …`` line that every error ends with
    (``file:line:column: message`` where the error has a location)."""
    if isinstance(error, AlfaError):
        diagnostics = _diagnostics(error)
        count = len(diagnostics)
        filename = getattr(error, "filename", None) or "the program"
        return [
            *(_rendered(d) for d in diagnostics),
            f"atlantis: error: {count} error{'s' if count != 1 else ''} in {filename}",
        ]
    filename = getattr(error, "filename", None)
    line = getattr(error, "line", None)
    message = getattr(error, "message", None)
    if filename and line and message:
        column = getattr(error, "column", None) or 1
        return [f"atlantis: error: {filename}:{line}:{column}: {message}"]
    return [f"atlantis: error: {error}"]


def _compile(path: Path) -> Any:
    """The compiled program of ``path``; raises the ``AlfaError`` of a failed compilation."""
    from atlantis import alfa

    logger.info("compiling %s", path)
    return _load(alfa.compile_file, path)


# --------------------------------------------------------------------------- the report


def _text(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple):
        return ",".join(_text(v) for v in value) if value else "-"
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=True, default=str)
    return str(value)


def _table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    cells = [[_text(c) for c in row] for row in rows]
    widths = [len(h) for h in headers]
    for row in cells:
        for i, cell in enumerate(row):
            widths[i] = max(widths[i], len(cell))
    lines = ["  " + "  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)).rstrip()]
    lines.append("  " + "  ".join("-" * w for w in widths))
    for row in cells:
        lines.append(
            "  " + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        )
    return lines


def _records(items: Any) -> list[dict[str, Any]]:
    """A list of names, of dicts, or a dict of name -> info, as a list of dicts with a name."""
    if isinstance(items, dict):
        return [
            {"name": k, **v} if isinstance(v, dict) else {"name": k, "value": v}
            for k, v in items.items()
        ]
    out = []
    for item in items or []:
        out.append(item if isinstance(item, dict) else {"name": item})
    return out


def _record_table(records: list[dict[str, Any]], preferred: Sequence[str]) -> list[str]:
    keys = [k for k in preferred if any(k in r for r in records)]
    keys += sorted({k for r in records for k in r} - set(keys))
    return _table(keys, ([r.get(k) for k in keys] for r in records))


def _drive_graph(graph: Any) -> dict[str, list[str]]:
    """The drive graph as channel -> the modules that can drive it."""
    if isinstance(graph, dict):
        return {
            str(k): [_text(m) for m in v] if isinstance(v, list | tuple) else [_text(v)]
            for k, v in graph.items()
        }
    return {}


def format_report(report: dict[str, Any], name: str) -> str:
    """The program report as human-readable tables."""
    lines = [f"{name}: ok"]
    modules = _records(report.get("modules"))
    lines += ["", f"modules ({len(modules)}):"]
    if modules:
        lines += _record_table(
            modules, ("name", "enabled", "drives", "reads", "state", "operations")
        )
    channels = _records(report.get("channels"))
    lines += ["", f"channels ({len(channels)}):"]
    if channels:
        preferred = ("name", "kind", "type", "default", "interface", "actuator", "drivers")
        lines += _record_table(channels, (*preferred, "priority"))
    graph = _drive_graph(report.get("drive_graph"))
    edges = sum(len(modules) for modules in graph.values())
    lines += ["", f"drive graph (channel <- the modules that drive it; {edges} edges):"]
    width = max((len(c) for c in graph), default=0)
    lines += [
        f"  {c.ljust(width)} <- {', '.join(ms) if ms else '(nobody: it outputs its default)'}"
        for c, ms in graph.items()
    ]
    state = _records(report.get("state_variables"))
    lines += ["", f"state variables ({len(state)}):"]
    if state:
        lines += _record_table(state, ("name", "type", "initial"))
    lines += [
        "",
        f"operations per cycle: {_text(report.get('operations_per_cycle'))}",
        f"bytes of state: {_text(report.get('state_bytes'))}",
    ]
    shown = {"modules", "channels", "drive_graph", "state_variables", "filename"}
    shown |= {"operations_per_cycle", "state_bytes"}
    for key in sorted(set(report) - shown):
        lines.append(f"{key.replace('_', ' ')}: {_text(report[key])}")
    return "\n".join(lines)


def cmd_check(args: argparse.Namespace) -> int:
    path = resolve("program", args.file)
    program = _compile(path)
    if args.target:
        return cli_alfa_c.check_target(program, path, args.target)
    if args.dump:
        text = str(program.dump(args.dump))
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    elif args.json:
        print(json.dumps(program.report(), indent=2, default=str))
    else:
        print(format_report(program.report(), str(path)))
    return EXIT_OK


def cmd_format(args: argparse.Namespace) -> int:
    from atlantis import alfa

    path = resolve("program", args.file)
    source = _read(path)
    text = str(alfa.format(source))
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return EXIT_OK


# --------------------------------------------------------------------------- run


def _number(value: Any) -> str:
    """A value of an output column: integers without a point, reals in up to 10 digits."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    x = float(value)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = f"{x:.10g}"
    return "0" if text == "-0" else text


def _parse_value(text: str, kind: str, where: str) -> float | int | bool:
    """One cell of a trace, checked against the type of its sensor."""
    cell = text.strip()
    lowered = cell.lower()
    if kind == "bit":
        if lowered in _TRUE or lowered == "1":
            return True
        if lowered in _FALSE or lowered == "0":
            return False
        raise JobFailed(f"{where}: expected a BIT (1, 0, true or false), got {cell!r}")
    if lowered in _TRUE:
        return 1.0 if kind != "digital" else 1
    if lowered in _FALSE:
        return 0.0 if kind != "digital" else 0
    try:
        number = float(cell)
    except ValueError:
        what = "an integer" if kind == "digital" else "a number"
        raise JobFailed(f"{where}: expected {what}, got {cell!r}") from None
    if kind == "digital":
        if not number.is_integer():
            raise JobFailed(f"{where}: expected an integer (a DIGITAL sensor), got {cell!r}")
        return int(number)
    return number


def _sensor_table(report: dict[str, Any]) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """Sensor channels by name, and interface string -> channel name."""
    sensors: dict[str, dict[str, Any]] = {}
    interfaces: dict[str, str] = {}
    for channel in _records(report.get("channels")):
        if str(channel.get("kind", "")).lower() != "sensor":
            continue
        name = str(channel["name"])
        sensors[name] = channel
        if channel.get("interface"):
            interfaces[str(channel["interface"])] = name
    return sensors, interfaces


def _actuators(report: dict[str, Any]) -> list[str]:
    return [str(c["name"]) for c in _records(report.get("channels")) if c.get("actuator")]


def _type_of(channel: dict[str, Any]) -> str:
    kind = channel.get("type", "analog")
    text = kind if isinstance(kind, str) else json.dumps(kind)
    return text.lower().lstrip(":")


def read_trace(
    path: Path, report: dict[str, Any], dt: float | None
) -> tuple[dict[str, Any], Any, list[str]]:
    """The sensor columns (channel name -> array) and the times of a trace CSV, and the names of
    the sensors it leaves out."""
    import numpy as np

    sensors, interfaces = _sensor_table(report)
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            rows = [(n, row) for n, row in enumerate(csv.reader(stream), start=1)]
    except FileNotFoundError:
        raise JobFailed(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise JobFailed(f"{path}: cannot read the trace: {err}") from None
    rows = [(n, row) for n, row in rows if any(cell.strip() for cell in row)]
    if not rows:
        raise JobFailed(f"{path}: the trace is empty; expected a header row of sensor names")
    header_line, header = rows[0]
    names = [cell.strip() for cell in header]
    columns: list[str | None] = []  # channel name per column; None for the time column
    seen: dict[str, int] = {}
    for i, name in enumerate(names, start=1):
        where = f"{path}:{header_line}: column {i}"
        if name.lower() == "time":
            columns.append(None)
            channel = "time"
        elif name in sensors:
            channel = name
        elif name.lower() in sensors:
            channel = name.lower()
        elif name in interfaces:
            channel = interfaces[name]
        else:
            known = ", ".join(sorted(sensors)) or "none: the program has no sensor channels"
            raise JobFailed(
                f"{where}: {name!r} is not a sensor channel or interface of the program; "
                f"expected `time` or one of: {known}"
            )
        if channel in seen:
            raise JobFailed(
                f"{where}: {name!r} names the same column as column {seen[channel]} ({channel})"
            )
        seen[channel] = i
        if channel != "time":
            if "bundle" in _type_of(sensors[channel]):
                raise JobFailed(
                    f"{where}: {channel} is a BUNDLE sensor; a trace can only supply "
                    "BIT, DIGITAL and ANALOG sensors"
                )
            columns.append(channel)
    data = rows[1:]
    if not data:
        raise JobFailed(f"{path}: the trace has a header but no rows; expected one row a cycle")
    values: dict[str, list[Any]] = {c: [] for c in columns if c is not None}
    times: list[float] = []
    for line, row in data:
        if len(row) != len(names):
            raise JobFailed(
                f"{path}:{line}: row has {len(row)} fields; expected {len(names)} "
                f"({', '.join(names)})"
            )
        for cell, column, name in zip(row, columns, names, strict=True):
            where = f"{path}:{line}: column {name!r}"
            if column is None:
                try:
                    t = float(cell)
                except ValueError:
                    raise JobFailed(f"{where}: expected a time in seconds, got {cell!r}") from None
                if not math.isfinite(t):
                    raise JobFailed(f"{where}: expected a finite time in seconds, got {cell!r}")
                if times and t < times[-1]:
                    raise JobFailed(
                        f"{where}: time {cell.strip()} is earlier than the previous row's "
                        f"{_number(times[-1])}; expected times that never decrease"
                    )
                times.append(t)
            else:
                values[column].append(_parse_value(cell, _type_of(sensors[column]), where))
    if None in columns:
        time_array = np.asarray(times, dtype=np.float64)
    elif dt is None:
        raise JobFailed(f"{path}: the trace has no `time` column; give the cycle period with --dt")
    else:
        time_array = np.arange(len(data), dtype=np.float64) * dt
    arrays: dict[str, Any] = {}
    for channel, cells in values.items():
        kind = _type_of(sensors[channel])
        dtype = {"bit": np.bool_, "digital": np.int64}.get(kind, np.float64)
        arrays[channel] = np.asarray(cells, dtype=dtype)
    missing = sorted(set(sensors) - set(arrays))
    return arrays, time_array, missing


def write_outputs(stream: TextIO, times: Any, outputs: dict[str, Any], names: list[str]) -> None:
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(["time", *names])
    columns = [list(outputs[name].tolist()) for name in names]
    for i, t in enumerate(times.tolist()):
        writer.writerow([_number(t), *(_number(col[i]) for col in columns)])


def cmd_run(args: argparse.Namespace) -> int:
    path = resolve("program", args.file)
    program = _compile(path)
    report = program.report()
    sensors, times, missing = read_trace(resolve("example", args.trace), report, args.dt)
    for name in missing:
        logger.warning("sensor %s is not in the trace; it reads its default every cycle", name)
    actuators = _actuators(report)
    if not actuators:
        logger.warning("%s has no actuator channels; the output has only the time column", path)
    logger.info("running %d cycles of %s", len(times), path)
    outputs = program.instantiate().run(sensors, times)
    if args.out:
        try:
            with Path(args.out).open("w", newline="", encoding="utf-8") as stream:
                write_outputs(stream, times, outputs, actuators)
        except OSError as err:
            raise JobFailed(f"{args.out}: cannot write the output: {err}") from None
        logger.info("wrote %d rows to %s", len(times), args.out)
    else:
        write_outputs(sys.stdout, times, outputs, actuators)
    return EXIT_OK


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise JobFailed(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise JobFailed(f"{path}: cannot read: {err}") from None


# --------------------------------------------------------------------------- sim run

#: Wall seconds a run must have taken before its progress line appears ("long runs" only).
PROGRESS_AFTER = 1.0
#: Wall seconds between two progress lines when stderr is not a terminal.
PROGRESS_PLAIN_EVERY = 5.0
#: Wall seconds one chunk of simulation aims at, so that progress and Ctrl-C stay responsive.
CHUNK_WALL = 0.1
#: Simulated seconds per chunk in real-time mode.
CHUNK_REALTIME = 0.25

TRAJECTORY = "trajectory.csv"
EVENTS = "events.jsonl"
FIGURE = "run.png"


class _Progress:
    """A one-line progress report on stderr: redrawn in place on a terminal, else a plain line
    every few seconds. Nothing at all for runs shorter than :data:`PROGRESS_AFTER`."""

    def __init__(self, until: float, stream: TextIO, enabled: bool) -> None:
        self.until = until
        self.stream = stream
        self.enabled = enabled
        self.tty = enabled and stream.isatty()
        self.begin = time.perf_counter()
        self.last = -math.inf
        self.width = 0

    def line(self, t: float, elapsed: float) -> str:
        fraction = min(max(t / self.until, 0.0), 1.0) if self.until > 0 else 1.0
        filled = round(fraction * 24)
        bar = "=" * filled + (">" if filled < 24 else "") + " " * max(23 - filled, 0)
        speed = t / elapsed if elapsed > 0 else math.inf
        eta = (self.until - t) / speed if speed > 0 and math.isfinite(speed) else math.inf
        return (
            f"[{bar}] {100 * fraction:3.0f}%  t = {t:.1f} / {self.until:g} s  "
            f"{speed:.0f}x real time  eta {eta:.1f} s"
        )

    def update(self, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        elapsed = now - self.begin
        if elapsed < PROGRESS_AFTER or now - self.last < (
            0.1 if self.tty else PROGRESS_PLAIN_EVERY
        ):
            return
        self.last = now
        text = self.line(t, elapsed)
        if self.tty:
            self.stream.write("\r" + text.ljust(self.width))
            self.width = max(self.width, len(text))
        else:
            self.stream.write(f"atlantis: {text}\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.tty and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()


def _simulate(run: Any, until: float, realtime: bool, progress: _Progress) -> bool:
    """Advances ``run`` to ``until`` in chunks (so that progress shows and Ctrl-C is heard);
    returns whether the run was interrupted."""
    chunk = CHUNK_REALTIME if realtime else min(until, 1.0)
    target = float(run.time)
    try:
        while target < until:
            target = min(until, target + chunk)
            start = time.perf_counter()
            run.advance(target)
            spent = time.perf_counter() - start
            progress.update(float(run.time))
            if not realtime:
                if spent < CHUNK_WALL / 2:
                    chunk *= 2.0
                elif spent > 2 * CHUNK_WALL:
                    chunk = max(chunk / 2.0, 0.1)
    except KeyboardInterrupt:
        return True
    finally:
        progress.finish()
    return False


def _load(loader: Any, path: Path) -> Any:
    """``loader(path)``, with an I/O error naming the file."""
    try:
        return loader(str(path))
    except (OSError, UnicodeDecodeError) as err:
        raise JobFailed(f"{path}: cannot read: {err}") from None


def _default_start(world: Any) -> tuple[float, float, float]:
    """The world's own start, else its home base, else the middle of its bounds."""
    x, y, heading = world.default_start()
    return (float(x), float(y), float(heading))


def _path_length(poses: Any) -> float:
    import numpy as np

    if len(poses) < 2:
        return 0.0
    return float(np.sum(np.hypot(np.diff(poses[:, 1]), np.diff(poses[:, 2]))))


def write_trajectory(path: Path, poses: Any) -> None:
    """``t,x,y,heading`` (heading in radians), every number in full precision."""
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(["t", "x", "y", "heading"])
        for row in poses.tolist():
            writer.writerow([repr(float(v)) for v in row])


def write_events(path: Path, events: list[dict[str, Any]]) -> None:
    """One JSON object a line: time, kind, detail, position [x, y]."""
    with path.open("w", encoding="utf-8") as stream:
        for event in events:
            record = {k: list(v) if isinstance(v, tuple) else v for k, v in event.items()}
            stream.write(json.dumps(record, sort_keys=True, default=str) + "\n")


def write_figure(path: Path, world_file: Path, poses: Any) -> bool:
    """The world and the path as a PNG, drawn off-screen by Agg; False when matplotlib is not
    installed."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        from atlantis.sim.plot import plot_run
    except ImportError as err:
        logger.warning("no %s: matplotlib is needed for the figure (%s)", path.name, err)
        return False
    ax = plot_run(world_file, poses)
    figure = ax.get_figure(root=True)
    if figure is None:  # pragma: no cover - plot_run always draws on a figure
        return False
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=120)
    return True


def _unread_actuators(program: Any, robot: Any) -> list[tuple[str, str]]:
    """(channel, interface) of the program's actuators that the robot does not read."""
    read = set(robot.actuator_interfaces)
    return [
        (str(c["name"]), str(c["actuator"]))
        for c in _records(program.report().get("channels"))
        if c.get("actuator") and str(c["actuator"]) not in read
    ]


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def cmd_sim_run(args: argparse.Namespace) -> int:
    from atlantis import alfa, sim
    from atlantis.errors import SimulationError

    world_file = resolve("world", args.world)
    robot_file = resolve("robot", args.robot)
    program_file = resolve("program", args.program, robot=robot_file)
    world = _load(sim.load_world, world_file)
    robot = _load(sim.load_robot, robot_file)
    program = _load(alfa.compile_file, program_file)

    if args.start is not None:
        x, y, heading_deg = args.start
        start = (x, y, math.radians(heading_deg))
    else:
        start = _default_start(world)
    xmin, ymin, xmax, ymax = world.bounds
    if not (xmin < start[0] < xmax and ymin < start[1] < ymax):
        raise JobFailed(
            f"the start ({start[0]:g}, {start[1]:g}) lies outside the bounds of world "
            f"{world.name!r}, [{xmin:g}, {ymin:g}, {xmax:g}, {ymax:g}]"
        )
    for channel, interface in _unread_actuators(program, robot):
        logger.warning(
            "%s: actuator channel %s drives interface %r, which robot %r does not read",
            program_file,
            channel,
            interface,
            robot.name,
        )
    try:
        run = sim.Simulation(
            world,
            robot,
            program,
            seed=args.seed,
            start=start,
            physics_rate=args.physics_rate,
            log_period=args.log_period,
            realtime=args.realtime,
        )
    except SimulationError as err:
        raise JobFailed(f"{program_file} does not fit {robot_file}: {err}") from None

    out = Path(args.out) if args.out else _default_out(world_file, robot.name, program_file, args)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise JobFailed(f"{out}: cannot make the output directory: {err}") from None

    logger.info(
        "running %s in %s under %s until t = %g s", robot.name, world.name, program_file, args.until
    )
    progress = _Progress(args.until, sys.stderr, enabled=not (args.quiet or args.no_progress))
    begin = time.perf_counter()
    interrupted = _simulate(run, args.until, args.realtime, progress)
    wall = time.perf_counter() - begin

    truth = run.world
    poses = truth.poses()
    events = truth.events()
    contacts = len(truth.contacts())
    try:
        write_trajectory(out / TRAJECTORY, poses)
        write_events(out / EVENTS, events)
        drew = False if args.no_plot else write_figure(out / FIGURE, world_file, poses)
        if not drew:  # a figure left by an earlier run would not show this one
            (out / FIGURE).unlink(missing_ok=True)
    except OSError as err:
        raise JobFailed(f"{out}: cannot write the results: {err}") from None

    simulated = float(run.time)
    kinds: dict[str, int] = {}
    for event in events:
        kinds[str(event["kind"])] = kinds.get(str(event["kind"]), 0) + 1
    by_kind = ", ".join(f"{kind} {n}" for kind, n in sorted(kinds.items()))
    speed = f"{simulated / wall:.0f}x real time" if wall > 0 else "instantly"
    written = [TRAJECTORY, EVENTS] + ([FIGURE] if drew else [])
    heading = math.degrees(start[2])
    lines = [
        f"{world.name}: {robot.name} under {program_file.name}, seed {args.seed}, "
        f"from ({start[0]:g}, {start[1]:g}) heading {heading:g} deg"
        + (" (interrupted)" if interrupted else ""),
        f"  simulated time  {simulated:.1f} s",
        f"  distance        {_path_length(poses):.2f} m",
        f"  contacts        {contacts}",
        f"  events          {len(events)}" + (f": {by_kind}" if by_kind else ""),
        f"  wall time       {wall:.3f} s, {speed}",
        f"  written         {out}{os.sep}: {', '.join(written)} ({_count(len(poses), 'pose')})",
    ]
    print("\n".join(lines))
    if interrupted:
        print("atlantis: interrupted; the results so far are written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK


def _default_out(world: Path, robot: str, program: Path, args: argparse.Namespace) -> Path:
    return Path("runs") / f"{world.stem}-{robot}-{program.stem}-seed{args.seed}"


# --------------------------------------------------------------------------- the parser


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed, got {text!r}") from None
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"expected a seed in 0 .. 2**64 - 1, got {text!r}")
    return value


PROGRAM_HELP = "the ALFA program (.alfa), or a shipped one's name (toto/wander, child_chaser)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atlantis",
        description=(
            "ATLANTIS: Erann Gat's three-layer robot control architecture. The control layer is "
            "written in ALFA (docs/alfa.md); these commands compile, inspect and run ALFA "
            "programs, run robots under them in the simulator (docs/sim.md), run missions "
            "through the sequencer (docs/sequencer.md) and run the deliberative layer's "
            "planners (docs/planners.md)."
        ),
        epilog="Exit status: 0 ok, 1 the job failed, 2 usage error.",
    )
    parser.add_argument(
        "--version", action="version", version=f"atlantis {_version()}", help="print the version"
    )
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="say more on stderr (-vv: debug)"
    )
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="print only errors on stderr, no warnings"
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    alfa = commands.add_parser(
        "alfa",
        help="compile, inspect and run ALFA programs",
        description="Compile, inspect and run ALFA programs.",
    )
    alfa_commands = alfa.add_subparsers(dest="alfa_command", metavar="COMMAND", required=True)

    check = alfa_commands.add_parser(
        "check",
        help="compile a program and print its report or its errors",
        description=(
            "Compile FILE. On success print its report: the modules, the channels (kind, type, "
            "default, interface, actuator, drivers), the drive graph, the operations per cycle "
            "and the bytes of state. On failure print every error to stderr as "
            "`file:line:column: error[code]: message` with the source line and a caret, and "
            "exit with status 1."
        ),
    )
    check.add_argument("file", metavar="FILE", help=PROGRAM_HELP)
    shape = check.add_mutually_exclusive_group()
    shape.add_argument("--json", action="store_true", help="print the report as JSON")
    shape.add_argument(
        "--dump",
        choices=DUMP_STAGES,
        help="print the program after a pass instead: read, expand (macros) or lower",
    )
    cli_alfa_c.add_target_option(check)
    check.set_defaults(handler=cmd_check)

    run = alfa_commands.add_parser(
        "run",
        help="run a program over a trace of sensor readings",
        description=(
            "Compile FILE and run it, one control cycle per row of the trace, through the "
            "batch call Runtime.run. Print CSV: a `time` column and one column per actuator "
            "channel, with the channel's output after each cycle."
        ),
        epilog=(
            "The trace is CSV with a header row. Each column is named by a sensor channel or "
            'its interface string ("_child_range"); an optional `time` column gives each '
            "cycle's clock time in seconds, else cycle i runs at i * DT. A BIT sensor takes 1, "
            "0, true or false; a DIGITAL sensor an integer. Sensors the trace leaves out read "
            "their default."
        ),
    )
    run.add_argument("file", metavar="FILE", help=PROGRAM_HELP)
    run.add_argument(
        "--trace",
        required=True,
        metavar="CSV",
        help="the sensor readings, one row a cycle (a path, or a shipped example's name)",
    )
    run.add_argument(
        "--dt",
        type=_positive,
        metavar="SECONDS",
        help="the cycle period when the trace has no time column (e.g. 0.1)",
    )
    run.add_argument("--out", metavar="CSV", help="write the outputs here instead of stdout")
    run.set_defaults(handler=cmd_run)

    fmt = alfa_commands.add_parser(
        "format",
        help="print a program in canonical form",
        description="Print FILE in canonical form (alfa.format).",
    )
    fmt.add_argument("file", metavar="FILE", help=PROGRAM_HELP)
    fmt.set_defaults(handler=cmd_format)

    cli_alfa_c.add_compile_command(alfa_commands)

    simulator = commands.add_parser(
        "sim",
        help="run robots in the simulator",
        description="Run robots under their ALFA programs in simulated worlds (docs/sim.md).",
    )
    sim_commands = simulator.add_subparsers(dest="sim_command", metavar="COMMAND", required=True)
    sim_run = sim_commands.add_parser(
        "run",
        help="run a robot under an ALFA program in a world",
        description=(
            "Load WORLD (sim/worlds/*.toml) and ROBOT (robots/*/robot.toml), compile PROGRAM, "
            "each a path or a shipped name (`atlantis sim run office_floor toto wander`), "
            "and run the robot under it from simulated time 0 to --until. Write into --out: "
            f"{TRAJECTORY} (t,x,y,heading: the robot's true pose, heading in radians), {EVENTS} "
            f"(one JSON object per event: time, kind, detail, position) and {FIGURE} (the world "
            "and the path). Print a summary: the simulated time, the distance travelled, the "
            "contacts, the events by kind, and the wall time with the speed-up over real time. "
            "A bad file is reported as `file:line:column: message`, with status 1."
        ),
        epilog=(
            "The same world, robot, program and seed give the same trajectory bit for bit. "
            "Long runs show a progress line on stderr (--quiet hides it); Ctrl-C stops a run "
            "and writes what has been simulated so far (status 1)."
        ),
    )
    sim_run.add_argument(
        "world", metavar="WORLD", help="the world file (.toml), or a shipped world's name"
    )
    sim_run.add_argument(
        "robot", metavar="ROBOT", help="the robot file (robot.toml) or folder, or a robot's name"
    )
    sim_run.add_argument(
        "program",
        metavar="PROGRAM",
        help="the ALFA program (.alfa), or the name of one in the robot's alfa/ folder",
    )
    sim_run.add_argument(
        "--until",
        type=_positive,
        required=True,
        metavar="T",
        help="simulated seconds to run for",
    )
    sim_run.add_argument(
        "--seed",
        type=_seed,
        default=0,
        metavar="N",
        help="seeds every random choice: sensor noise, quarries, martians (default 0)",
    )
    sim_run.add_argument(
        "--out",
        metavar="DIR",
        help="where to write the results (default runs/WORLD-ROBOT-PROGRAM-seedN)",
    )
    sim_run.add_argument(
        "--start",
        nargs=3,
        type=_finite,
        metavar=("X", "Y", "HEADING_DEG"),
        help=(
            "the robot's start: metres east and north, heading in degrees counter-clockwise "
            "from east (default: the world's own start, else its home base, else the middle "
            "of its bounds, heading east)"
        ),
    )
    sim_run.add_argument(
        "--realtime",
        action="store_true",
        help="pace the run to the wall clock: one simulated second a second",
    )
    sim_run.add_argument(
        "--physics-rate",
        type=_positive,
        default=None,
        metavar="HZ",
        help="physics steps per simulated second (default: the robot file's physics_rate, or 60)",
    )
    sim_run.add_argument(
        "--log-period",
        type=_positive,
        default=0.1,
        metavar="SECONDS",
        help="simulated seconds between two poses of the trajectory (default 0.1)",
    )
    sim_run.add_argument("--no-plot", action="store_true", help=f"do not draw {FIGURE}")
    sim_run.add_argument(
        "-q", "--quiet", dest="no_progress", action="store_true", help="no progress line"
    )
    sim_run.set_defaults(handler=cmd_sim_run)

    from atlantis.cli_data import add_data_commands
    from atlantis.cli_mission import add_mission_commands, add_replay_command, add_sweep_command
    from atlantis.cli_plan import add_plan_commands

    add_mission_commands(commands)
    add_sweep_command(commands)
    add_replay_command(commands)
    add_plan_commands(commands)
    add_data_commands(commands)
    return parser


def _version() -> str:
    from atlantis import __version__

    return str(__version__)


class _StderrHandler(logging.Handler):
    """Writes to whatever ``sys.stderr`` is at the time (so captured streams work)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
        except Exception:
            self.handleError(record)


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO)[min(verbose, 1)]
    if verbose >= 2:
        level = logging.DEBUG
    package = logging.getLogger("atlantis")
    package.setLevel(level)
    if not any(isinstance(h, _StderrHandler) for h in package.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("atlantis: %(levelname)s: %(message)s"))
        package.addHandler(handler)


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """While a command runs, SIGTERM (a ``kill``, a batch scheduler's time limit) stops it as
    Ctrl-C does: a run writes what it did, a sweep stops its workers and keeps the rows done.
    Python's default would end the process at once, its sweep workers left running."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from atlantis.missions.run import interrupt_running

    def interrupt(signum: int, frame: Any) -> None:
        # A mission run under way stops at the cycle's end, even where Ctrl-C is ignored (a
        # shell's background job); else whatever handles Ctrl-C handles it.
        if interrupt_running():
            return
        handler = signal.getsignal(signal.SIGINT)
        if not callable(handler):
            raise KeyboardInterrupt
        handler(signal.SIGINT, frame)

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line ``argv`` (default ``sys.argv[1:]``) and returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help (0) or a usage error (2)
        return int(stop.code) if isinstance(stop.code, int) else EXIT_USAGE
    _configure_logging(args.verbose, args.quiet)
    try:
        with terminate_as_interrupt():
            status: int = args.handler(args)
        return status
    except AtlantisError as err:
        print("\n".join(error_lines(err)), file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("atlantis: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # Whoever read our output stopped early (`| head`): end quietly, as Unix tools do, and
        # point stdout at /dev/null so the interpreter's final flush cannot fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILED
    except Exception as err:
        # A bug of ours, not the user's mistake: say so in one line and keep the traceback for -vv.
        logger.debug("internal error", exc_info=True)
        print(
            f"atlantis: error: internal error ({type(err).__name__}: {err}); this is a bug in "
            "atlantis, please report it with the output of the same command run with -vv",
            file=sys.stderr,
        )
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
