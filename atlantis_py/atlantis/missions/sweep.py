"""Sweeps: one mission over many seeds, each run in its own folder, one summary row a run.

Two engines run the same job, :func:`run_one`: ``local``, a pool of processes on this machine,
and ``dask``, a ``dask.distributed`` cluster (a ``LocalCluster`` when no scheduler address is
given; install the ``sweep`` extra). A run that fails, raises or takes its worker down with it
is a row with its error; the sweep goes on. ``summary.csv`` has a row a seed, in seed order.
"""

from __future__ import annotations

import concurrent.futures
import csv
import json
import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from atlantis.missions.errors import MissionError

__all__ = ["SweepRow", "format_table", "run_one", "sweep", "write_summary"]

SUMMARY = "summary.csv"


@dataclass(frozen=True)
class SweepRow:
    """One run of a sweep: its seed, how it ended and its main figures (``error`` when it could
    not be run or crashed; its folder holds what was done)."""

    seed: int
    succeeded: bool
    stopped_by: str
    simulated_seconds: float = 0.0
    distance_m: float | None = None
    tasks_done: int = 0
    tasks_failed: int = 0
    failures: int = 0
    collisions: int = 0
    undetected_collisions: int = 0
    seen_collisions: int = 0
    believed_collisions: int = 0
    fuel_outages: int = 0
    photographs: int = 0
    wall_seconds: float = 0.0
    folder: str = ""
    error: str = ""


def run_one(
    mission: str,
    seed: int,
    folder: str,
    until: float | None = None,
    plot: bool = True,
    backend: str | None = None,
) -> SweepRow:
    """Run ``mission`` under ``seed`` (on ``backend``, when given) into ``folder`` (its
    transcript, events, metrics and figure, as ``atlantis mission run`` writes them); its row.
    Never raises for a bad run."""
    from atlantis.errors import AtlantisError
    from atlantis.missions.build import assemble
    from atlantis.missions.mission import Mission
    from atlantis.missions.record import EventSink, JsonLines, Transcript, open_for_writing
    from atlantis.missions.replay import SensorSamples, write_replay
    from atlantis.missions.run import MissionRun

    out = Path(folder)
    run: MissionRun | None = None
    try:
        m = Mission.from_file(mission).with_seed(seed)
        if backend is not None:
            m = m.with_backend(backend)
        assembly = assemble(m)
        sinks: list[EventSink] = [
            Transcript(open_for_writing(out / "transcript.txt")),
            JsonLines(open_for_writing(out / "events.jsonl")),
            SensorSamples(assembly),
        ]
        run = MissionRun(assembly, sinks, until)
        run.run()
        metrics = run.metrics()
        with open_for_writing(out / "metrics.json") as stream:
            json.dump(metrics.as_json(), stream, indent=2, sort_keys=True)
            stream.write("\n")
        write_replay(run, out)
        if plot and run.assembly.simulation is not None:
            run.figure().savefig(out / "run.png", dpi=90)
    except (AtlantisError, Exception) as err:
        stopped = run.stopped_by if run is not None and run.stopped_by else "error"
        return SweepRow(seed, False, stopped, folder=str(out), error=_one_line(err))
    return SweepRow(
        seed,
        run.succeeded,
        run.stopped_by or "running",
        metrics.simulated_seconds,
        metrics.distance_m,
        metrics.tasks_done,
        metrics.tasks_failed,
        len(metrics.failures),
        len(metrics.collisions),
        metrics.undetected_collisions,
        metrics.seen_collisions,
        metrics.believed_collisions,
        len(metrics.fuel_outages),
        metrics.photographs,
        metrics.wall_seconds,
        str(out),
    )


def _one_line(err: BaseException) -> str:
    return " ".join(f"{type(err).__name__}: {err}".split())


def sweep(
    mission: str | Path,
    seeds: Sequence[int],
    out: Path,
    *,
    workers: int | None = None,
    engine: str = "local",
    scheduler: str | None = None,
    until: float | None = None,
    plot: bool = True,
    progress: Callable[[SweepRow], object] | None = None,
    processes: bool = True,
    backend: str | None = None,
) -> list[SweepRow]:
    """Run ``mission`` once a seed into ``out/seed<N>``; the rows in seed order, also written
    to ``out/summary.csv``. ``processes=False`` runs a Dask LocalCluster's workers as threads."""
    from atlantis.missions.names import mission_path

    source = str(mission_path(mission).resolve())
    if not seeds:
        raise MissionError("a sweep needs at least one seed")
    if engine not in ("local", "dask"):
        raise MissionError(f"unknown sweep engine {engine!r}; expected local or dask")
    jobs = [(source, s, str(out / f"seed{s}"), until, plot, backend) for s in seeds]
    n = workers or min(len(jobs), os.cpu_count() or 1)
    rows: list[SweepRow] = []
    try:
        if engine == "local":
            _local(jobs, n, progress, rows)
        else:
            _dask(jobs, n, scheduler, progress, processes, rows)
    except KeyboardInterrupt:
        # Keep what was done: the rows so far, and a row for each run that did not end.
        done = {r.seed for r in rows}
        rows += [
            SweepRow(j[1], False, "interrupted", folder=j[2]) for j in jobs if j[1] not in done
        ]
        rows.sort(key=lambda r: seeds.index(r.seed))
        write_summary(out / SUMMARY, rows)
        raise
    rows.sort(key=lambda r: seeds.index(r.seed))
    write_summary(out / SUMMARY, rows)
    return rows


Job = tuple[str, int, str, float | None, bool, str | None]


def _quiet_worker() -> None:
    """Workers leave Ctrl-C to the sweep, which stops them and keeps the rows done."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local(
    jobs: list[Job],
    workers: int,
    progress: Callable[[SweepRow], object] | None,
    rows: list[SweepRow],
) -> None:
    """A process pool, its rows added to ``rows``; a worker that dies loses only its run: the
    others are run again, and a run that takes its worker down twice is a row with that error."""
    pending = list(jobs)
    broken: set[int] = set()
    # Spawned workers start clean: no thread of this process (clingo's, a progress bar's)
    # is copied half-way through what it was doing, as fork would.
    context = multiprocessing.get_context("spawn")
    while pending:
        again: list[Job] = []
        pool = concurrent.futures.ProcessPoolExecutor(
            workers, mp_context=context, initializer=_quiet_worker
        )
        try:
            futures = {pool.submit(run_one, *job): job for job in pending}
            for future in concurrent.futures.as_completed(futures):
                job = futures[future]
                try:
                    row = future.result()
                except concurrent.futures.process.BrokenProcessPool as err:
                    if job[1] not in broken:
                        broken.add(job[1])
                        again.append(job)
                        continue
                    row = SweepRow(job[1], False, "crashed", folder=job[2], error=_one_line(err))
                except Exception as err:
                    row = SweepRow(job[1], False, "crashed", folder=job[2], error=_one_line(err))
                rows.append(row)
                if progress is not None:
                    progress(row)
        except KeyboardInterrupt:
            # The workers ignore SIGINT: stop the runs still going, then let the sweep keep
            # the rows done.
            workers_now = getattr(pool, "_processes", None) or {}
            for process in list(workers_now.values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        # After a crash, run the others one at a time, so the culprit is the only one lost.
        pending, workers = again, 1


def _dask(
    jobs: list[Job],
    workers: int,
    scheduler: str | None,
    progress: Callable[[SweepRow], object] | None,
    processes: bool,
    rows: list[SweepRow],
) -> None:
    """A Dask cluster (the scheduler's, or a LocalCluster of ``workers`` workers), its rows
    added to ``rows``."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise MissionError(
            "the dask engine needs dask.distributed: pip install 'atlantis-robotics[sweep]'"
        ) from None
    cluster: Any = None
    try:
        if scheduler is None:
            cluster = LocalCluster(  # type: ignore[no-untyped-call]
                n_workers=workers,
                threads_per_worker=1,
                processes=processes,
                dashboard_address=":0",  # any free port: never a clash with another cluster
            )
            client = Client(cluster)  # type: ignore[no-untyped-call]
        else:
            client = Client(scheduler, timeout=10)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError, ValueError) as err:
        raise MissionError(f"cannot reach the Dask scheduler {scheduler}: {err}") from None
    try:
        futures = {client.submit(run_one, *job, pure=False): job for job in jobs}
        for future in as_completed(list(futures)):  # type: ignore[no-untyped-call]
            job = futures[future]
            try:
                row = future.result()
            except Exception as err:
                row = SweepRow(job[1], False, "crashed", folder=job[2], error=_one_line(err))
            rows.append(row)
            if progress is not None:
                progress(row)
    finally:
        client.close()  # type: ignore[no-untyped-call]
        if cluster is not None:
            cluster.close()


def write_summary(path: Path, rows: Sequence[SweepRow]) -> None:
    """``summary.csv``: a header, then a row a run."""
    from atlantis.missions.record import open_for_writing

    names = [f.name for f in fields(SweepRow)]
    with open_for_writing(path) as stream:
        writer = csv.DictWriter(stream, names, lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow(asdict(row))


def format_table(rows: Sequence[SweepRow]) -> str:
    """The summary as a plain text table, and a line of totals."""
    headers = [
        "seed",
        "ok",
        "stopped",
        "sim s",
        "dist m",
        "done",
        "failed",
        "failures",
        "collisions",
        "undetected",
        "seen",
        "believed",
        "fuel outs",
        "wall s",
        "error",
    ]
    body = [
        [
            str(r.seed),
            "yes" if r.succeeded else "NO",
            r.stopped_by,
            f"{r.simulated_seconds:.1f}",
            "-" if r.distance_m is None else f"{r.distance_m:.1f}",
            str(r.tasks_done),
            str(r.tasks_failed),
            str(r.failures),
            str(r.collisions),
            str(r.undetected_collisions),
            str(r.seen_collisions),
            str(r.believed_collisions),
            str(r.fuel_outages),
            f"{r.wall_seconds:.2f}",
            r.error[:60],
        ]
        for r in rows
    ]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(headers)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(b, widths, strict=True)).rstrip() for b in body]
    ok = sum(r.succeeded for r in rows)
    lines.append(f"{ok} of {len(rows)} runs succeeded")
    return "\n".join(lines) + "\n"
