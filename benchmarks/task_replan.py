#!/usr/bin/env python3
"""Replanning as multi-shot solving: how much sooner is the first plan after one changed fact?

The rocks-and-martians mission replans whenever an order arrives, a quarry runs dry, a martian
moves or the fuel is lower than expected. ``IncrementalTaskPlanner``
(``planners/asp/task_replan.lp``) grounds the home trips once; after a change it grounds only
the new situation's first trips (fuel, position, martians) or reassigns external atoms (a
quarry's stock). This benchmark generates instances with 10 orders (the Mars world, as
``benchmarks/task_planner.py``), plans each once incrementally, then, for each kind of change,
measures in one run the time to the first plan and to clingo's optimum within the trip model
of

- a solve from scratch of the changed instance (``plan_tasks`` without the exact search's
  proof, as a replan runs: candidate trips, facts, grounding, solving), and
- a replan of the changed instance by the incremental planner that planned the original,

and checks that, where both prove an optimum within --limit, it is the same. Goal: the replan's
first plan at least 5x sooner for every kind. An arriving order changes the world the home
trips are made of, so it is replanned by building anew (a full grounding) and is shown for that.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from collections.abc import Callable

from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_instance import HOME, Martian, Order, TaskInstance
from atlantis.deliberative.task_planner import IncrementalTaskPlanner, TaskPlan, plan_tasks


def changes(inst: TaskInstance) -> dict[str, TaskInstance]:
    """One changed fact of each kind the mission replans on."""
    q = inst.quarries[0]
    m = Martian("m9", (inst.home[0] + 12.0, inst.home[1] - 9.0), (0.02, -0.01), 300)
    return {
        "fuel lower": dataclasses.replace(inst, fuel=inst.fuel - 300),
        "quarry runs dry": dataclasses.replace(
            inst, quarries=(dataclasses.replace(q, rocks=0), *inst.quarries[1:])
        ),
        "martian moves": dataclasses.replace(inst, martians=(m,)),
        "order arrives": dataclasses.replace(
            inst, orders=(*inst.orders, Order("o99", q.colour, 2, HOME))
        ),
    }


def timed(run: Callable[[Callable[[TaskPlan], None]], TaskPlan]) -> tuple[float, float, TaskPlan]:
    """Seconds to the first plan and to the end of the search, counted from the call."""
    first: list[float] = []
    began = time.perf_counter()

    def found(_: TaskPlan) -> None:
        if not first:
            first.append(time.perf_counter() - began)

    plan = run(found)
    return first[0], time.perf_counter() - began, plan


def main(argv: list[str] | None = None) -> int:
    """Measure and print the table; exit status 1 if an optimum differs."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--orders", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=3, help="instances (3)")
    ap.add_argument("--repeats", type=int, default=2, help="replans of each change (2)")
    ap.add_argument("--limit", type=float, default=5.0, help="seconds for a proof (5)")
    args = ap.parse_args(argv)
    rows: dict[str, list[tuple[float, float, float, float]]] = {}
    limit = args.limit
    for seed in range(1, args.seeds + 1):
        inst = generate_task_instance(orders=args.orders, seed=seed)
        for change, changed in changes(inst).items():
            for _ in range(args.repeats):
                planner = IncrementalTaskPlanner(inst)
                planner.replan(time_limit=limit)
                # like with like: the trip model from scratch, as the replan runs it (neither
                # runs the exact search's proof for the problem)
                s_first, s_total, fresh = timed(
                    lambda f, c=changed: plan_tasks(c, time_limit=limit, on_plan=f, proof_nodes=0)
                )
                r_first, r_total, plan = timed(
                    lambda f, c=changed, p=planner: p.replan(c, time_limit=limit, on_plan=f)
                )
                both = plan.model_optimal and fresh.model_optimal
                if both and plan.cost != fresh.cost:
                    print(f"seed {seed}, {change}: replan {plan.cost} != scratch {fresh.cost}")
                    return 1
                nan = float("nan")
                rows.setdefault(change, []).append(
                    (
                        s_first,
                        r_first,
                        s_total if fresh.model_optimal else nan,
                        r_total if plan.model_optimal else nan,
                    )
                )
    print(
        f"{args.orders} orders, seeds 1-{args.seeds}, {args.repeats} repeats; medians, ms "
        f"(nan: an optimum not proven within {args.limit:g} s)"
    )
    print(
        "| change | scratch first | replan first | speed-up (goal 5x) | scratch optimum | "
        "replan optimum |"
    )
    print("|---|---|---|---|---|---|")
    for change, values in rows.items():
        sf, rf, so, ro = (statistics.median(v[i] for v in values) * 1000 for i in range(4))
        # the ratio of medians, and the least of the runs' own ratios (each measured side by
        # side, so under the same load)
        least = min(v[0] / v[1] for v in values)
        met = "met" if sf / rf >= 5 else "not met"
        print(
            f"| {change} | {sf:.1f} | {rf:.1f} | {sf / rf:.1f}x (least {least:.1f}x), {met} | "
            f"{so:.1f} | {ro:.1f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
