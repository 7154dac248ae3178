"""``atlantis mission run``, ``atlantis sweep`` and ``atlantis replay``: the missions layer from
the command line.

``mission run MISSION`` prints the transcript as the thesis prints it and writes, into
``--out`` (default ``runs/<mission>-seed<N>``), ``transcript.txt`` and ``events.jsonl``
(streamed as the run goes, so Ctrl-C or a crash keeps everything up to it), ``metrics.json``,
``run.png`` and ``replay.html``. ``sweep MISSION --seeds 1-20`` runs many seeds, locally or on
Dask, and writes ``summary.csv`` beside each run's folder. ``replay DIR`` opens a run's page.

Exit status: 0 the mission (every run of a sweep) succeeded, 1 it failed or could not be run
(one ``atlantis: error:`` line says why), 2 a usage error, 130 interrupted by Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from atlantis.cli import _seed, terminate_as_interrupt
from atlantis.errors import AtlantisError

__all__ = [
    "EXIT_INTERRUPTED",
    "add_mission_commands",
    "add_replay_command",
    "add_sweep_command",
    "cmd_mission_run",
    "cmd_replay",
    "cmd_sweep",
    "main",
    "mission_main",
    "parse_seeds",
]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

TRANSCRIPT = "transcript.txt"
EVENTS = "events.jsonl"
METRICS = "metrics.json"
FIGURE = "run.png"


def _error(message: object) -> int:
    print(f"atlantis: error: {' '.join(str(message).split())}", file=sys.stderr)
    return EXIT_FAILED


def _time(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a finite time >= 0, got {text!r}")
    return value


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of workers, got {text!r}") from None
    if not 1 <= value <= 1024:
        raise argparse.ArgumentTypeError(f"expected 1 .. 1024 workers, got {text!r}")
    return value


def parse_seeds(text: str) -> list[int]:
    """``1-20``, ``3``, ``1,4,9`` or ``1-5,10``: the seeds, in order, each once."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        try:
            first = int(lo)
            last = int(hi) if dash else first
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected seeds such as 1-20 or 1,4,9, got {text!r}"
            ) from None
        if first < 0 or last < first or last - first >= 100_000 or last >= 2**64:
            raise argparse.ArgumentTypeError(
                f"expected a range low-high of seeds >= 0, got {part!r}"
            )
        seeds.extend(s for s in range(first, last + 1) if s not in seeds)
    return seeds


def _seeds(text: str) -> list[int]:
    return parse_seeds(text)


# --------------------------------------------------------------------------- mission run


def _progress(enabled: bool, total: float) -> Any:
    """A rich progress bar of simulated time on stderr, or None (not a terminal, or -q)."""
    if not enabled or not sys.stderr.isatty():
        return None
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("t = {task.completed:.1f} s"),
        TimeElapsedColumn(),
        console=Console(file=sys.stderr),
        transient=True,
    )


def cmd_mission_run(args: argparse.Namespace) -> int:
    """Run a mission: the transcript on stdout, the run's files in ``--out``; Ctrl-C at any
    point (loading, building, running, drawing) exits 130 with what was done kept."""
    try:
        return _mission_run(args)
    except KeyboardInterrupt:
        print("atlantis: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _mission_run(args: argparse.Namespace) -> int:
    from atlantis.missions import Mission
    from atlantis.missions.build import assemble
    from atlantis.missions.record import JsonLines, Transcript, open_for_writing
    from atlantis.missions.replay import SensorSamples
    from atlantis.missions.run import MissionRun

    try:
        mission = Mission.from_file(args.mission)
        if args.backend:
            mission = mission.with_backend(args.backend)
        if args.seed is not None:
            mission = mission.with_seed(args.seed)
        seed = mission.spec.mission.seed
        out = Path(args.out) if args.out else Path("runs") / f"{mission.name}-seed{seed}"
        cycles = not args.no_cycles
        assembly = assemble(mission)
    except AtlantisError as err:
        return _error(err)
    streams: list[Transcript | JsonLines] = []
    try:
        streams.append(Transcript(open_for_writing(out / TRANSCRIPT), cycles))
        streams.append(JsonLines(open_for_writing(out / EVENTS)))
        if args.jsonl:
            streams.append(JsonLines(open_for_writing(Path(args.jsonl))))
    except AtlantisError as err:
        assembly.close()
        for s in streams:
            s.stream.close()
        return _error(err)
    sinks = [Transcript(None, cycles), *streams, SensorSamples(assembly)]
    run = MissionRun(assembly, sinks, args.until)
    status = _drive(run, args)
    try:
        _write_results(run, out, plot=not args.no_plot and status != EXIT_INTERRUPTED)
    except AtlantisError as err:
        return _error(err)
    if status != EXIT_OK:
        return status
    print(f"atlantis: {run.name}: {run.stopped_by}; wrote {out}", file=sys.stderr)
    return EXIT_OK if run.succeeded else EXIT_FAILED


def _drive(run: Any, args: argparse.Namespace) -> int:
    """Run to the end with a progress bar; 130 on Ctrl-C, 1 when a layer crashed, else 0."""
    total = run.horizon if math.isfinite(run.horizon) else None
    bar = _progress(not args.quiet, total or 0.0)
    update: Callable[[float], None] | None = None
    if bar is not None:
        task = bar.add_task(run.name, total=total)

        def update(t: float) -> None:
            bar.update(task, completed=t)

        bar.start()
    try:
        run.run(progress=update)
    except KeyboardInterrupt:
        print(f"atlantis: interrupted at t = {run.sequencer.now:.2f} s", file=sys.stderr)
        return EXIT_INTERRUPTED
    except AtlantisError as err:
        return _error(err)
    except Exception as err:
        # A bug in a layer: what was done is kept; say where it stopped, in one line.
        return _error(
            f"the run crashed at t = {run.sequencer.now:.2f} s: {type(err).__name__}: {err}"
        )
    finally:
        if bar is not None:
            bar.stop()
    return EXIT_OK


def _write_results(run: Any, out: Path, plot: bool) -> None:
    """``metrics.json``, ``replay.html`` and (on the simulator) ``run.png``."""
    from atlantis.missions.record import open_for_writing
    from atlantis.missions.replay import write_replay

    with open_for_writing(out / METRICS) as stream:
        json.dump(run.metrics().as_json(), stream, indent=2, sort_keys=True)
        stream.write("\n")
    write_replay(run, out)
    if plot and run.assembly.simulation is not None:
        figure = run.figure()
        try:
            figure.savefig(out / FIGURE, dpi=110)
        except OSError as err:
            raise AtlantisError(f"cannot write {out / FIGURE}: {err.strerror or err}") from None


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "mission",
        metavar="MISSION",
        help="a mission file, or a shipped mission as ROBOT/NAME (e.g. toto/follow_wall)",
    )
    parser.add_argument("--seed", type=_seed, metavar="N", help="override the mission's seed")
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="where to write the run's files (default runs/<mission>-seed<N>)",
    )
    parser.add_argument("--until", type=_time, metavar="T", help="stop at simulated time T (s)")
    parser.add_argument(
        "--backend", choices=["scripted", "simulator"], help="override the mission's back end"
    )
    parser.add_argument(
        "--jsonl", metavar="FILE", help="also stream the events as JSON lines to FILE"
    )
    parser.add_argument(
        "--no-cycles", action="store_true", help="leave the cycle banners out of the transcript"
    )
    parser.add_argument("--no-plot", action="store_true", help=f"do not draw {FIGURE}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def add_mission_commands(commands: Any) -> None:
    """Add ``mission run`` to the sub-commands ``commands`` of the ``atlantis`` parser."""
    mission = commands.add_parser(
        "mission",
        help="run missions: a robot, its world and its tasks, every layer (docs/missions.md)",
        description="Run missions: the sequencer's task bin over a simulated or scripted robot, "
        "with the deliberative layer's processes.",
    )
    sub = mission.add_subparsers(dest="mission_command", metavar="COMMAND", required=True)
    run = sub.add_parser(
        "run",
        help="run a mission and print its transcript",
        description=(
            "Run MISSION: load its robot, world, program and schemas, put its top-level tasks in "
            "the task bin and cycle until they are done, --until, or the mission's max_cycles; "
            "print the transcript as the thesis prints it, and write transcript.txt, "
            "events.jsonl, metrics.json and run.png into --out. Exit status 0 when every "
            "top-level task succeeded, 1 otherwise, 130 when interrupted (the files then hold "
            "everything up to the interruption)."
        ),
    )
    _add_run_arguments(run)
    run.set_defaults(handler=cmd_mission_run)


def mission_main(argv: list[str] | None = None) -> int:
    """``atlantis mission run``'s arguments (``argv`` without ``mission run``): run it."""
    parser = argparse.ArgumentParser(prog="atlantis mission run")
    _add_run_arguments(parser)
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:
        return int(stop.code) if isinstance(stop.code, int) else EXIT_USAGE
    return cmd_mission_run(args)


# --------------------------------------------------------------------------- sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a mission over many seeds; print one summary table, write ``summary.csv``."""
    from atlantis.missions import Mission
    from atlantis.missions.sweep import SweepRow, format_table, sweep

    try:
        mission = Mission.from_file(args.mission)
        out = Path(args.out) if args.out else Path("runs") / f"{mission.name}-sweep"
        progress = _sweep_progress(not args.quiet, len(args.seeds))
        try:
            rows: list[SweepRow] = sweep(
                args.mission,
                args.seeds,
                out,
                workers=args.workers,
                engine=args.engine,
                scheduler=args.scheduler,
                until=args.until,
                plot=not args.no_plot,
                progress=progress,
                backend=args.backend,
            )
        finally:
            if progress is not None:
                progress.close()
    except KeyboardInterrupt:
        print("atlantis: sweep interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except AtlantisError as err:
        return _error(err)
    sys.stdout.write(format_table(rows))
    print(f"atlantis: wrote {out / 'summary.csv'}", file=sys.stderr)
    return EXIT_OK if all(r.succeeded for r in rows) else EXIT_FAILED


class _SweepBar:
    """A rich bar of finished runs on stderr."""

    def __init__(self, total: int) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        self.bar = Progress(
            BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=Console(file=sys.stderr)
        )
        self.task = self.bar.add_task("runs", total=total)
        self.bar.start()

    def __call__(self, row: Any) -> None:
        self.bar.advance(self.task)

    def close(self) -> None:
        self.bar.stop()


def _sweep_progress(enabled: bool, total: int) -> _SweepBar | None:
    if not enabled or not sys.stderr.isatty():
        return None
    return _SweepBar(total)


def add_sweep_command(commands: Any) -> None:
    """Add ``sweep`` to the sub-commands ``commands`` of the ``atlantis`` parser."""
    sweep = commands.add_parser(
        "sweep",
        help="run a mission over many seeds, locally or on Dask (docs/missions.md)",
        description=(
            "Run MISSION once a seed, each run in its own folder under --out (default "
            "runs/<mission>-sweep), then print one summary table and write summary.csv beside "
            "the folders. A run that fails or crashes is a row with its error. Exit status 0 "
            "when every run succeeded, 1 otherwise."
        ),
    )
    sweep.add_argument("mission", metavar="MISSION", help="a mission file or ROBOT/NAME")
    sweep.add_argument(
        "--seeds", type=_seeds, required=True, metavar="SEEDS", help="e.g. 1-20, or 1,4,9"
    )
    sweep.add_argument("--workers", type=_workers, default=None, metavar="N", help="parallel runs")
    sweep.add_argument(
        "--engine", choices=["local", "dask"], default="local", help="a process pool, or Dask"
    )
    sweep.add_argument(
        "--scheduler", metavar="ADDRESS", help="a Dask scheduler (default: a LocalCluster)"
    )
    sweep.add_argument("--out", metavar="DIR", help="the sweep's folder")
    sweep.add_argument("--until", type=_time, metavar="T", help="stop each run at time T (s)")
    sweep.add_argument(
        "--backend", choices=["scripted", "simulator"], help="override the mission's back end"
    )
    sweep.add_argument("--no-plot", action="store_true", help=f"no {FIGURE} a run")
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=cmd_sweep)


# --------------------------------------------------------------------------- replay


def _has_display() -> bool:
    """Whether a browser could show a window here (a desktop session, or not Linux)."""
    import os

    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def cmd_replay(args: argparse.Namespace) -> int:
    """Open ``DIR/replay.html`` in a browser, or print its path where none is available."""
    import webbrowser

    from atlantis.missions.replay import REPLAY

    folder = Path(args.dir)
    page = folder / REPLAY if folder.is_dir() else folder
    if not page.is_file():
        return _error(f"no {REPLAY} in {folder} (write one with: atlantis mission run --out DIR)")
    page = page.resolve()
    opened = False
    if _has_display() and not args.print_path:
        try:
            opened = webbrowser.open(page.as_uri())
        except webbrowser.Error:
            opened = False
    if opened:
        print(f"atlantis: opened {page}", file=sys.stderr)
    else:
        print(page)
    return EXIT_OK


def add_replay_command(commands: Any) -> None:
    """Add ``replay`` to the sub-commands ``commands`` of the ``atlantis`` parser."""
    replay = commands.add_parser(
        "replay",
        help="open a run's replay.html in a browser (docs/missions.md)",
        description=(
            "Open DIR/replay.html (written by mission run and by every sweep run) in a web "
            "browser; where no browser is available (no display), print its path instead."
        ),
    )
    replay.add_argument("dir", metavar="DIR", help="a run's folder (or its replay.html)")
    replay.add_argument(
        "--print-path", action="store_true", help="print the page's path, open nothing"
    )
    replay.set_defaults(handler=cmd_replay)


def main(argv: list[str] | None = None) -> int:
    """``mission run``, ``sweep`` and ``replay`` on their own (as ``atlantis`` adds them)."""
    parser = argparse.ArgumentParser(prog="atlantis")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    add_mission_commands(commands)
    add_sweep_command(commands)
    add_replay_command(commands)
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:
        return int(stop.code) if isinstance(stop.code, int) else EXIT_USAGE
    with terminate_as_interrupt():
        status: int = args.handler(args)
    return status


if __name__ == "__main__":
    sys.exit(main())
