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


def build(tasks: int, facts: int) -> tuple[Sequencer, Any]:
    """A sequencer with ``tasks`` running tasks over a base of ``facts`` facts."""
    module = importlib.import_module("atlantis.facts")
    db = module.FactBase()
    for i in range(facts - tasks):
        db.assert_fact(f"(sample s{i} {i % 7} {i % 13})")
    for k in range(tasks):
        db.assert_fact(f"(rock-count src{k} {k + 1})")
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


def main(argv: list[str] | None = None) -> int:
    """Measure and print; exit status 0, or 1 when the fact base is missing."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=100, help="tasks in the bin (100)")
    ap.add_argument("--facts", type=int, default=10_000, help="facts in the base (10,000)")
    ap.add_argument("--cycles", type=int, default=2_000, help="cycles to time (2,000)")
    ap.add_argument("--quick", action="store_true", help="a short run, for CI (200 cycles)")
    args = ap.parse_args(argv)
    cycles = 200 if args.quick else args.cycles
    try:
        seq, db = build(args.tasks, args.facts)
    except ModuleNotFoundError as err:
        print(f"needs the fact base (atlantis.facts): {err}", file=sys.stderr)
        return 1
    now = 0.0
    for _ in range(5):  # start every task and its primitive; warm the query cache
        seq.step(now)
        now += 0.01
    running = sum(1 for a in seq.activities if a.active)
    assert running == args.tasks, f"only {running} activities running"
    t0 = time.perf_counter()
    for _ in range(cycles):
        seq.step(now)
        now += 0.01
    cycle = (time.perf_counter() - t0) / cycles
    seq.events.clear()
    query = db.compile("(and (rock-count src7 ?n) (> ?n 0) (not (blocked src7)))", "<bench>")
    reps = 2_000 if args.quick else 20_000
    t1 = time.perf_counter()
    for _ in range(reps):
        query.first(db, now)
    per_query = (time.perf_counter() - t1) / reps
    print(f"tasks {args.tasks}, facts {args.facts}, cycles {cycles}")
    print(f"one cycle: {cycle * 1e6:.1f} us  ({1.0 / cycle:,.0f} cycles/s)")
    print(f"one condition query: {per_query * 1e6:.2f} us")
    print(f"goal: under 1000 us a cycle ({'met' if cycle < 1e-3 else 'NOT met'})")
    for label, with_condition in (("(p1) trivial leaves", False), ("(p2) condition leaves", True)):
        tick = py_trees_tick_seconds(args.tasks, cycles, with_condition)
        if tick is None:
            print("py_trees is not installed (pip install py_trees): no reference measured")
            break
        print(
            f"py_trees {label}, {args.tasks} leaves: {tick * 1e6:.1f} us a tick; "
            f"the sequencer's cycle is {tick / cycle:.2f}x as fast"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
