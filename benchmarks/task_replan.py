#!/usr/bin/env python3
"""Replanning as multi-shot solving: how much sooner is the first plan after one changed fact?

The rocks-and-martians mission replans whenever an order arrives, a quarry runs dry, a martian
moves or the fuel is lower than expected. ``IncrementalTaskPlanner``
(``planners/asp/task_replan.lp``) grounds the home trips once; after a change it grounds only
the new situation's first trips (position) or reassigns external atoms (fuel, a quarry's
stock, a martian's routes and their costs); an arriving order is first planned in a
pre-ground order slot (externals only) and then grounds a world generation of the trips that
carry its parts. This
benchmark generates instances with 10 orders (the Mars world, as ``benchmarks/task_planner.py``),
plans each once incrementally, then, for each kind of change, measures in one run the time to
the first plan and to clingo's optimum within the trip model of

- a solve from scratch of the changed instance (``plan_tasks`` without the exact search's
  proof, as a replan runs: candidate trips, facts, grounding, solving), and
- a replan of the changed instance by the incremental planner that planned the original,

and checks that, where both prove an optimum within --limit, it is the same. Goal: the replan's
first plan at least 5x sooner for every kind. Two orders arrive: one of a colour, size and
destination some order has already (its parts join a class), and one larger than the storage for
a site, whose two parts are of classes not seen before.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from collections.abc import Callable

from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_instance import HOME, Martian, Order, TaskInstance
from atlantis.deliberative.task_planner import IncrementalTaskPlanner, TaskPlan, plan_tasks


def changes(inst: TaskInstance) -> dict[str, TaskInstance]:
    """One changed fact of each kind the mission replans on."""
    q, last = inst.quarries[0], inst.quarries[-1]
    site = inst.sites[-1].name if inst.sites else HOME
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
        "order of new classes arrives": dataclasses.replace(
            inst, orders=(*inst.orders, Order("o98", last.colour, inst.storage + 3, site))
        ),
    }


def timed(
    run: Callable[[Callable[[TaskPlan], None]], TaskPlan],
) -> tuple[float, float, float, TaskPlan]:
    """Seconds to the first plan (wall clock and this process's CPU, which a loaded machine
    disturbs less) and to the end of the search (wall clock), counted from the call."""
    first: list[tuple[float, float]] = []
    began, cpu = time.perf_counter(), time.process_time()

    def found(_: TaskPlan) -> None:
        if not first:
            first.append((time.perf_counter() - began, time.process_time() - cpu))

    plan = run(found)
    return first[0][0], first[0][1], time.perf_counter() - began, plan


def main(argv: list[str] | None = None) -> int:
    """Measure and print the table; exit status 1 if an optimum differs."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--orders", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=3, help="instances (3)")
    ap.add_argument("--repeats", type=int, default=3, help="replans of each change (3)")
    ap.add_argument("--limit", type=float, default=5.0, help="seconds for a proof (5)")
    ap.add_argument(
        "--only", default="", help="the changes whose name holds this text (default: all)"
    )
    args = ap.parse_args(argv)
    rows: dict[str, list[tuple[float, ...]]] = {}
    loads: list[float] = [os.getloadavg()[0]]
    limit = args.limit
    for seed in range(1, args.seeds + 1):
        inst = generate_task_instance(orders=args.orders, seed=seed)
        for change, changed in changes(inst).items():
            if args.only not in change:
                continue
            for _ in range(args.repeats):
                planner = IncrementalTaskPlanner(inst)
                planner.replan(time_limit=limit)

                # like with like: the trip model from scratch, as the replan runs it (neither
                # runs the exact search's proof for the problem)
                def scratch(f: Callable[[TaskPlan], None], c: TaskInstance = changed) -> TaskPlan:
                    return plan_tasks(c, time_limit=limit, on_plan=f, proof_nodes=0)

                def again(
                    f: Callable[[TaskPlan], None],
                    c: TaskInstance = changed,
                    p: IncrementalTaskPlanner = planner,
                ) -> TaskPlan:
                    return p.replan(c, time_limit=limit, on_plan=f)

                s_first, s_cpu, s_total, fresh = timed(scratch)
                r_first, r_cpu, r_total, plan = timed(again)
                both = plan.model_optimal and fresh.model_optimal
                if both and plan.cost != fresh.cost:
                    print(f"seed {seed}, {change}: replan {plan.cost} != scratch {fresh.cost}")
                    return 1
                nan = float("nan")
                loads.append(os.getloadavg()[0])
                rows.setdefault(change, []).append(
                    (
                        s_first,
                        r_first,
                        s_total if fresh.model_optimal else nan,
                        r_total if plan.model_optimal else nan,
                        s_cpu,
                        r_cpu,
                    )
                )
    print("Each replan's first plan against the solve from scratch (seed, repeat: wall ratio):")
    for change, values in rows.items():
        each = ", ".join(
            f"{1 + i // args.repeats}.{1 + i % args.repeats}: {v[0] / v[1]:.1f}x"
            for i, v in enumerate(values)
        )
        ratios = [v[0] / v[1] for v in values]
        print(
            f"  {change}: {each}; median {statistics.median(ratios):.1f}x, worst {min(ratios):.1f}x"
        )
    print(f"load average {min(loads):.1f}-{max(loads):.1f} over the run")
    print(
        f"{args.orders} orders, seeds 1-{args.seeds}, {args.repeats} repeats; medians, ms "
        f"(nan: an optimum not proven within {args.limit:g} s); speed-ups as the ratio of "
        "medians and, in brackets, the least of the runs' own ratios (each pair measured side "
        "by side, so under the same load)"
    )
    print(
        "| change | scratch first | replan first | speed-up, wall (goal 5x) | speed-up, CPU | "
        "scratch optimum | replan optimum |"
    )
    print("|---|---|---|---|---|---|---|")
    for change, values in rows.items():
        sf, rf, so, ro, sc, rc = (statistics.median(v[i] for v in values) * 1000 for i in range(6))
        least = min(v[0] / v[1] for v in values)
        least_cpu = min(v[4] / v[5] for v in values)
        met = "met" if sf / rf >= 5 else "not met"
        print(
            f"| {change} | {sf:.1f} | {rf:.1f} | {sf / rf:.1f}x ({least:.1f}x), {met} | "
            f"{sc / rc:.1f}x ({least_cpu:.1f}x) | {so:.1f} | {ro:.1f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
