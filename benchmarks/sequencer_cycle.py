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
Goal: a cycle under 1 ms, so that the sequencer never slows a mission run 1,000x faster than real
time. Uses the real fact base, ``atlantis.facts``. The clock is the benchmark's own simulated
time (0.01 s a cycle); wall time is measured only around the calls.
"""

from __future__ import annotations

import argparse
import importlib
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

    class Watch(py_trees.behaviour.Behaviour):  # type: ignore[misc]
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


def cycle_seconds(tasks: int, facts: int, cycles: int, blocked: bool = False) -> float:
    """Seconds per cycle of a bin built by :func:`build`, after five cycles of warming up."""
    seq, _db = build(tasks, facts, blocked)
    now = 0.0
    for _ in range(5):  # start every task and its primitive; warm the query cache
        seq.step(now)
        now += 0.01
    running = sum(1 for a in seq.activities if a.active)
    assert running == (0 if blocked else tasks), f"{running} activities running"
    t0 = time.perf_counter()
    for _ in range(cycles):
        seq.step(now)
        now += 0.01
    elapsed = (time.perf_counter() - t0) / cycles
    seq.events.clear()
    return elapsed


def curve(cycles: int) -> None:
    """The cost of a cycle for 10, 100, 1,000 tasks over 1k, 10k, 100k facts, both bins."""
    print("the curve: us a cycle (us a task), waiting bin | blocked bin (constraints tested)")
    print(f"{'tasks':>6} {'facts':>8} {'waiting':>18} {'blocked':>18}")
    for tasks in (10, 100, 1_000):
        for facts in (1_000, 10_000, 100_000):
            n = max(20, cycles * 100 // tasks)
            wait = cycle_seconds(tasks, facts, n)
            block = cycle_seconds(tasks, facts, n, blocked=True)
            print(
                f"{tasks:>6} {facts:>8} {wait * 1e6:>9.1f} ({wait * 1e6 / tasks:5.2f})"
                f" {block * 1e6:>9.1f} ({block * 1e6 / tasks:5.2f})"
            )
    for tasks in (10, 100, 1_000):
        tick = py_trees_tick_seconds(tasks, max(20, cycles * 100 // tasks), False)
        if tick is not None:
            print(f"py_trees, {tasks} trivial leaves: {tick * 1e6:.1f} us a tick")


def main(argv: list[str] | None = None) -> int:
    """Measure and print; exit status 0, or 1 when the fact base is missing."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=100, help="tasks in the bin (100)")
    ap.add_argument("--facts", type=int, default=10_000, help="facts in the base (10,000)")
    ap.add_argument("--cycles", type=int, default=2_000, help="cycles to time (2,000)")
    ap.add_argument("--quick", action="store_true", help="a short run, for CI (200 cycles)")
    ap.add_argument(
        "--curve", action="store_true", help="also the curve over 10-1,000 tasks, 1k-100k facts"
    )
    args = ap.parse_args(argv)
    cycles = 200 if args.quick else args.cycles
    try:
        cycle = cycle_seconds(args.tasks, args.facts, cycles)
        blocked = cycle_seconds(args.tasks, args.facts, cycles, blocked=True)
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
    print(f"tasks {args.tasks}, facts {args.facts}, cycles {cycles}")
    print(
        f"one cycle, tasks waiting on their primitives: {cycle * 1e6:.1f} us ({1.0 / cycle:,.0f}/s)"
    )
    print(f"one cycle, tasks blocked by their constraints (tested): {blocked * 1e6:.1f} us")
    print(f"one condition query: {per_query * 1e6:.2f} us")
    print(f"goal: under 1000 us a cycle ({'met' if cycle < 1e-3 else 'NOT met'})")
    for label, with_condition in (("(p1) trivial leaves", False), ("(p2) condition leaves", True)):
        tick = py_trees_tick_seconds(args.tasks, cycles, with_condition)
        if tick is None:
            print("py_trees is not installed (pip install py_trees): no reference measured")
            break
        print(
            f"py_trees {label}, {args.tasks} leaves: {tick * 1e6:.1f} us a tick; the sequencer's "
            f"cycle is {tick / cycle:.2f}x as fast (blocked bin: {tick / blocked:.2f}x)"
        )
    if args.curve:
        curve(cycles)
    return 0


if __name__ == "__main__":
    sys.exit(main())
