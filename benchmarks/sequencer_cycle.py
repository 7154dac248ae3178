#!/usr/bin/env python3
"""How long does one task-bin cycle take?

A bin of 100 running tasks, each waiting on a scripted primitive that does not end during the
measurement, each with a constraint evaluated every cycle against a fact base of 10,000 facts:
``(and (rock-count ?src ?n) (> ?n 0) (not (blocked ?src)))`` with ``?src`` bound to the task's
argument. One cycle polls 100 monitors and runs 100 queries, which is what a mission pays per
sequencer step. The cost of one condition query (compiled, cached, run once) is reported apart.

The reference is py_trees, measured in the same run: a tree of 100 leaves under a parallel root,
ticked once a cycle, (p1) with leaves that only answer RUNNING (the cost of the ticking itself),
and (p2) with leaves that each check the same condition as the tasks, in plain Python over a dict
of rock counts and a set of blocked sources, before answering RUNNING (the same decision work).
Goals: a cycle under 1 ms, so that the sequencer never slows a mission run 1,000x faster than
real time, and a cycle at least 5x faster than py_trees' tick in both bins (issue 15). A blocked
task's constraints are asked again only when the fact base's generation changes or a fact
expires; a third bin, ``blocked, a fact changes every cycle``, asserts one unrelated fact before
each cycle so that every constraint is asked again: the cost of a cycle when the facts change.
Each figure is the median of ``--rounds`` interleaved rounds (sequencer and py_trees one after
the other), so that a loaded machine slows both alike; the ratios are of those medians, with the
worst round's beside them. Uses the real fact base, ``atlantis.facts``. The clock is the
benchmark's own simulated time (0.01 s a cycle); wall time is measured only around the calls.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from typing import Any

from atlantis.sequencer import ScriptedBackend, ScriptTable, Sequencer, parse

SCHEMA = """
(define-primitive watch (?src) (:timeout 1000000.0))
(define-task gather (?src)
  (:constraints (and (rock-count ?src ?n) (> ?n 0) (not (blocked ?src))))
  (:method wait-for-rocks (:steps (primitive watch ?src))))
"""


def build(tasks: int, facts: int, blocked: bool = False) -> tuple[Sequencer, Any]:
    """A sequencer with ``tasks`` tasks over a base of ``facts`` facts: running (each waiting
    on its primitive), or with ``blocked`` kept from starting by their constraints, which are
    then tested every cycle (a ``(blocked src)`` fact each)."""
    module = importlib.import_module("atlantis.facts")
    db = module.FactBase()
    own = tasks * (2 if blocked else 1)
    for i in range(max(0, facts - own)):
        db.assert_fact(f"(sample s{i} {i % 7} {i % 13})")
    for k in range(tasks):
        db.assert_fact(f"(rock-count src{k} {k + 1})")
        if blocked:
            db.assert_fact(f"(blocked src{k})")
    lib = parse.parse(SCHEMA, "bench.schema")
    table = ScriptTable.from_mapping(
        {"primitive": [{"name": "watch", "outcomes": [{"after": 1e9}]}]}, "primitive", "<bench>"
    )
    seq = Sequencer(lib, db, ScriptedBackend(table))
    for k in range(tasks):
        seq.add_task("gather", [f"src{k}"])
    return seq, db


def py_trees_tick_seconds(tasks: int, cycles: int, with_condition: bool) -> float | None:
    """Seconds per tick of a py_trees tree of ``tasks`` leaves under a parallel root (None when
    py_trees is not installed: ``pip install py_trees``)."""
    try:
        import py_trees
    except ImportError:
        return None
    running = py_trees.common.Status.RUNNING
    counts = {f"src{k}": k + 1 for k in range(tasks)}
    blocked: set[str] = set()

    class Watch(py_trees.behaviour.Behaviour):
        """A leaf that watches one source, as a task's constraint and monitor do."""

        def __init__(self, source: str) -> None:
            super().__init__(source)
            self.source = source

        def update(self) -> Any:
            if with_condition:
                n = counts.get(self.source, 0)
                if not (n > 0 and self.source not in blocked):
                    return py_trees.common.Status.FAILURE
            return running

    root = py_trees.composites.Parallel(
        "bin",
        policy=py_trees.common.ParallelPolicy.SuccessOnAll(),
        children=[Watch(f"src{k}") for k in range(tasks)],
    )
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    for _ in range(5):
        tree.tick()
    t0 = time.perf_counter()
    for _ in range(cycles):
        tree.tick()
    return (time.perf_counter() - t0) / cycles


def cycle_seconds(
    tasks: int, facts: int, cycles: int, blocked: bool = False, churn: bool = False
) -> float:
    """Seconds per cycle of a bin built by :func:`build`, after five cycles of warming up; with
    ``churn``, one fact outside every constraint is asserted anew before each cycle."""
    seq, db = build(tasks, facts, blocked)
    now = 0.0
    for _ in range(5):  # start every task and its primitive; warm the query cache
        seq.step(now)
        now += 0.01
    running = sum(1 for a in seq.activities if a.active)
    assert running == (0 if blocked else tasks), f"{running} activities running"
    noise = [f"(tick {k})" for k in range(cycles)]
    t0 = time.perf_counter()
    if churn:
        for fact in noise:
            db.assert_fact(fact, time=now, lifetime=None)
            seq.step(now)
            now += 0.01
    else:
        for _ in range(cycles):
            seq.step(now)
            now += 0.01
    elapsed = (time.perf_counter() - t0) / cycles
    seq.events.clear()
    return elapsed


BINS: tuple[tuple[str, dict[str, bool]], ...] = (
    ("waiting", {}),
    ("blocked", {"blocked": True}),
    ("blocked, a fact changes every cycle", {"blocked": True, "churn": True}),
)


def rounds_of(
    tasks: int, facts: int, cycles: int, rounds: int
) -> tuple[dict[str, list[float]], list[float] | None]:
    """``rounds`` interleaved measurements of every bin and of py_trees' trivial tick."""
    bins: dict[str, list[float]] = {name: [] for name, _ in BINS}
    ticks: list[float] | None = []
    for _ in range(rounds):
        for name, options in BINS:
            bins[name].append(cycle_seconds(tasks, facts, cycles, **options))
        tick = py_trees_tick_seconds(tasks, cycles, False)
        ticks = None if tick is None or ticks is None else [*ticks, tick]
    return bins, ticks


def ratios(bin_rounds: list[float], ticks: list[float]) -> str:
    """The median tick over the median cycle, and the worst round's ratio."""
    median = statistics.median(ticks) / statistics.median(bin_rounds)
    worst = min(t / c for t, c in zip(ticks, bin_rounds, strict=True))
    return f"{median:6.1f}x (worst round {worst:5.1f}x)"


def curve(cycles: int, rounds: int) -> None:
    """The cost of a cycle for 10, 100, 1,000 tasks over 1k, 10k, 100k facts, both bins, and
    each bin's ratio to py_trees' tick of as many trivial leaves, in the same run."""
    print("the curve: us a cycle (us a task); ratio: py_trees' tick of as many trivial leaves")
    print(
        f"{'tasks':>6} {'facts':>8} {'waiting':>16} {'blocked':>16} {'py_trees':>9}"
        f" {'waiting ratio':>14} {'blocked ratio':>14}"
    )
    for tasks in (10, 100, 1_000):
        for facts in (1_000, 10_000, 100_000):
            n = max(20, cycles * 100 // tasks)
            bins, ticks = rounds_of(tasks, facts, n, rounds)
            wait = statistics.median(bins["waiting"])
            block = statistics.median(bins["blocked"])
            tick = statistics.median(ticks) if ticks else float("nan")
            print(
                f"{tasks:>6} {facts:>8} {wait * 1e6:>8.1f} ({wait * 1e6 / tasks:5.2f})"
                f" {block * 1e6:>8.1f} ({block * 1e6 / tasks:5.2f}) {tick * 1e6:>9.1f}"
                f" {tick / wait:>13.1f}x {tick / block:>13.1f}x"
            )


def main(argv: list[str] | None = None) -> int:
    """Measure and print; exit status 0, or 1 when the fact base is missing."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=100, help="tasks in the bin (100)")
    ap.add_argument("--facts", type=int, default=10_000, help="facts in the base (10,000)")
    ap.add_argument("--cycles", type=int, default=2_000, help="cycles to time (2,000)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds, medians (5)")
    ap.add_argument("--quick", action="store_true", help="a short run, for CI (200 cycles)")
    ap.add_argument(
        "--curve", action="store_true", help="also the curve over 10-1,000 tasks, 1k-100k facts"
    )
    args = ap.parse_args(argv)
    cycles = 200 if args.quick else args.cycles
    rounds = 3 if args.quick else args.rounds
    try:
        bins, ticks = rounds_of(args.tasks, args.facts, cycles, rounds)
        _seq, db = build(args.tasks, args.facts)
    except ModuleNotFoundError as err:
        print(f"needs the fact base (atlantis.facts): {err}", file=sys.stderr)
        return 1
    query = db.compile("(and (rock-count src7 ?n) (> ?n 0) (not (blocked src7)))", "<bench>")
    reps = 2_000 if args.quick else 20_000
    t1 = time.perf_counter()
    for _ in range(reps):
        query.first(db, 0.0)
    per_query = (time.perf_counter() - t1) / reps
    print(f"tasks {args.tasks}, facts {args.facts}, cycles {cycles}, medians of {rounds} rounds")
    condition = py_trees_tick_seconds(args.tasks, cycles, True)
    for name, _ in BINS:
        cycle = statistics.median(bins[name])
        line = f"one cycle, tasks {name}: {cycle * 1e6:8.1f} us ({1.0 / cycle:,.0f}/s)"
        if ticks:
            line += f"; py_trees' tick / cycle: {ratios(bins[name], ticks)}"
        print(line)
    print(f"one condition query: {per_query * 1e6:.2f} us")
    worst_cycle = max(statistics.median(v) for v in bins.values())
    print(f"goal: under 1000 us a cycle ({'met' if worst_cycle < 1e-3 else 'NOT met'})")
    if ticks is None or condition is None:
        print("py_trees is not installed (pip install py_trees): no reference measured")
    else:
        tick = statistics.median(ticks)
        print(
            f"py_trees, {args.tasks} leaves: {tick * 1e6:.1f} us a tick (p1, trivial leaves), "
            f"{condition * 1e6:.1f} us (p2, condition leaves)"
        )
        for name in ("waiting", "blocked"):
            ratio = tick / statistics.median(bins[name])
            verdict = "met" if ratio >= 5.0 else "NOT met"
            print(f"goal: >= 5x py_trees' tick, {name} bin: {ratio:.1f}x ({verdict})")
    if args.curve:
        curve(cycles, max(1, rounds // 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
