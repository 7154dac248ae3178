#!/usr/bin/env python3
"""How fast is the answer-set task planner next to the thesis's own method?

Generated instances of Experiment 3 (``atlantis plan generate task``: the Mars world, five
quarries of four colours, two delivery sites, storage for four rocks, 40 minutes of fuel, orders
of one to five rocks) with 5, 8, 10, 12 and 15 orders are planned three ways in one run:

- the answer-set planner (``planners/asp/task.lp`` with clingo): the time to its first plan and
  to the proven optimum, each counted from the call, so building the facts and grounding are in;
- the baseline, the thesis's linear planner over total orderings as a planner engineer would
  write it: a depth-first walk over the orderings, simulating fuel and storage, with the best
  plan so far as a bound (branch and bound; ``plan_by_orderings(..., bound=True)``). It runs
  while it finishes within --baseline-limit seconds (three minutes by default);
- the same walk without the bound, every ordering simulated, for scale. Where it would take
  longer than --exhaustive-limit, its time is *estimated* from the number of orderings and the
  rate measured at the largest size it finished, and printed in a column of its own.

Goal: the proven optimum at 10 orders at least 10x faster than the baseline, and a first plan
within 100 ms at 15 orders. The baseline's and the planner's best costs are printed side by
side: the planner's is never worse.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

from atlantis.deliberative.asp import PlannerError
from atlantis.deliberative.baseline import plan_by_orderings
from atlantis.deliberative.plan_checker import check_plan
from atlantis.deliberative.reference import ReferenceTooLarge, reference_optimum
from atlantis.deliberative.task_generator import generate_small_instance, generate_task_instance
from atlantis.deliberative.task_instance import TaskInstance
from atlantis.deliberative.task_planner import TaskPlan, plan_tasks
from atlantis.deliberative.task_search import SearchResult, _Search, exact_search


def time_asp(
    instance: TaskInstance, limit: float
) -> tuple[float, float | None, float | None, TaskPlan]:
    """Seconds to the first plan, to clingo's optimum within the trip model, and to the
    optimum proven for the problem (the exact search after clingo, ``plan_tasks``' default);
    None where not proven within ``limit``."""
    first: list[float] = []
    began = time.perf_counter()

    def found(plan: TaskPlan) -> None:
        if not first:
            first.append(time.perf_counter() - began)

    plan = plan_tasks(instance, time_limit=limit, on_plan=found, proof_nodes=0)
    trip_model = time.perf_counter() - began
    began = time.perf_counter()
    proven = plan_tasks(instance, time_limit=limit, proof_nodes=None)
    total = time.perf_counter() - began
    return (
        first[0],
        (trip_model if plan.model_optimal else None),
        (total if proven.optimal else None),
        proven,
    )


def check(count: int, max_counts: list[int]) -> int:
    """Plan ``count`` random small instances per size of order and compare with the reference:
    every plan called optimal must cost the reference's optimum. Exit status 1 if one does not."""
    wrong = 0
    for max_count in max_counts:
        equal = proven = unproven = too_large = no_plan = 0
        planner_seconds = reference_seconds = 0.0
        seed = 0
        while proven + unproven < count:
            instance = generate_small_instance(seed, max_count)
            seed += 1
            began = time.perf_counter()
            try:
                best = reference_optimum(instance, node_limit=2_000_000)
            except ReferenceTooLarge:
                too_large += 1  # drawn again, as for the trip model's measurement
                continue
            except PlannerError:
                no_plan += 1
                continue
            reference_seconds += time.perf_counter() - began
            began = time.perf_counter()
            plan = plan_tasks(instance)
            planner_seconds += time.perf_counter() - began
            if check_plan(instance, plan):
                print(f"  seed {seed - 1}: the plan breaks the problem's rules!")
                wrong += 1
            if plan.optimal:
                proven += 1
                if plan.cost == best.cost:
                    equal += 1
                else:
                    wrong += 1
                    print(f"  seed {seed - 1}: optimal {plan.cost} claimed, optimum {best.cost}!")
            else:
                unproven += 1
                print(
                    f"  seed {seed - 1}: not proven within the node limit, {plan.cost} "
                    f"against {best.cost}"
                )
        print(
            f"orders of 1-{max_count} rocks: {equal} of {proven + unproven} proven optimal and "
            f"equal to the reference optimum, {proven - equal} wrong claims, {unproven} not "
            f"proven; {too_large} drawn again (too large for the reference), {no_plan} without "
            f"any plan (both agree); planner {planner_seconds:.1f} s, reference "
            f"{reference_seconds:.1f} s",
            flush=True,
        )
    return 1 if wrong else 0


def proof(
    sizes: list[int],
    seeds: int,
    limit: float,
    pair: bool = False,
    plain_limit: float | None = None,
    plain_factor: float | None = None,
) -> int:
    """Print, per instance, how long the exact search takes to a proof with every bound (the
    fuel-free relaxation, the whole-trip count, the walk relaxation and the radial bound),
    without the fuel-free relaxation, without the trip count too, with the radial bound
    alone, and with none (the plain depth-first branch and bound), all the same search from
    the same plan, each within ``limit`` seconds (``pair``: every bound and none only); the
    root's bounds; and the plain search's time over the full one's, where the plain one did
    not finish a lower bound on it ("> x (plain cut at the limit)"). The plain search may have
    a limit of its own: ``plain_limit`` seconds, or ``plain_factor`` times the full search's
    time where that proved (so a cut plain search still shows that ratio); the load average
    is printed with each row, as the two cores are shared."""
    configs = [
        ("fuel-free + trip + walk + radial", (True, True, True, True)),
        ("trip + walk + radial", (True, True, True, False)),
        ("walk + radial", (True, True, False, False)),
        ("radial", (True, False, False, False)),
        ("plain", (False, False, False, False)),
    ]
    if pair:
        configs = [configs[0], configs[-1]]
    names = tuple(n for n, _ in configs)
    print(f"{'orders':>6} {'seed':>4} " + " ".join(f"{n:>24}" for n in names) + "    ratio  cost")
    ratios: dict[int, list[tuple[float, bool]]] = {}
    for n in sizes:
        for seed in range(1, seeds + 1):
            instance = generate_task_instance(orders=n, seed=seed)
            known = plan_tasks(instance, time_limit=limit, proof_nodes=0)
            runs: list[SearchResult] = []
            loads = [os.getloadavg()[0]]
            for name, (radial, walk, trip, fuel_free) in configs:
                own = limit
                if name == "plain" and plain_limit is not None:
                    own = plain_limit
                elif name == "plain" and plain_factor is not None and runs[0].complete:
                    own = plain_factor * runs[0].seconds
                runs.append(
                    exact_search(
                        instance,
                        known=known,
                        time_limit=own,
                        radial_bound=radial,
                        walk_bound=walk,
                        trip_bound=trip,
                        fuel_free_bound=fuel_free,
                    )
                )
                loads.append(os.getloadavg()[0])
            cells = []
            for found in runs:
                state = f"{found.seconds:7.2f} s" if found.complete else f"> {found.seconds:.0f} s"
                cells.append(f"{state} {found.nodes:>9} st.")
            fast, plain = runs[0], runs[-1]
            ratio = "-"
            if fast.complete:
                # a cut plain search ran its whole limit: its seconds are that limit's
                value = plain.seconds / max(fast.seconds, 1e-9)
                ratios.setdefault(n, []).append((value, plain.complete))
                ratio = f"{value:6.1f}x" if plain.complete else f"> {value:.1f}x (plain cut)"
            costs = [r.cost for r in runs if r.cost is not None]
            # Where no search beat the known plan, its cost in the search's own form (minus the
            # rocks delivered, then the seconds less the photographs' value), not clingo's.
            cost = min(costs) if costs else (-known.delivered, known.duration - known.photo_value)
            roots = root_bounds(instance, cost)
            print(
                f"{n:>6} {seed:>4} " + " ".join(f"{c:>24}" for c in cells) + f" {ratio:>8}  {cost}"
                f"  root: radial {roots[0]:.0f} walk {roots[1]:.0f} trip {roots[2]:.0f} "
                f"fuel-free {roots[3]:.0f} s; load {min(loads):.1f}-{max(loads):.1f}",
                flush=True,
            )
    print(
        "all are task_search.exact_search (fuel_free_bound, trip_bound, walk_bound, "
        f"radial_bound on or off), each given {limit:g} s"
        + (f" (the plain search {plain_limit:g} s)" if plain_limit is not None else "")
        + (
            f" (the plain search {plain_factor:g}x the full search's time)"
            if plain_factor is not None
            else ""
        )
        + "; ratio = plain / every bound, "
        "'> x (plain cut)' where the plain search did not finish: a lower bound, its limit over "
        "the full search's time; root: each time bound at the root (the larger is used)"
    )
    for n in sizes:
        values = ratios.get(n, [])
        unproven = seeds - len(values)
        if values:
            median = statistics.median(v for v, _ in values)
            bound = "" if all(done for _, done in values) else " (> : plain cut at the limit)"
            print(
                f"{n:>2} orders: plain / full median {median:.1f}x{bound}, over the {len(values)} "
                f"seeds the full search proved; {unproven} not proven within {limit:g} s"
            )
        else:
            print(f"{n:>2} orders: no proof within {limit:g} s on any of {seeds} seeds")
    return 0


def root_bounds(instance: TaskInstance, cost: tuple[int, int]) -> tuple[float, float, float, float]:
    """The search's time bounds at the root, towards the best plan's ``cost``: the larger of
    the per-visit and radial bounds, the walk relaxation's (tuned as the search tunes it),
    the whole-trip count's and the fuel-free relaxation's (``-inf`` where no time bound
    applies: that plan leaves rocks undelivered, or the relaxation outgrows its limit)."""
    search = _Search(instance, cost, None, None, time.perf_counter)
    most, work, radial = search.outlook(search.need0, search.load0, search.stock0)
    if most > -cost[0]:
        return (-math.inf, -math.inf, -math.inf, -math.inf)
    search.start_walk_bound()
    walk = -math.inf
    if search.relaxation is not None:
        walk = search.walk_more("start", None, search.need0, search.load0)
    trip = search.trip_more("start", None, search.need0, search.load0, search.stock0)
    search.start_fuel_free_bound()
    fuel_free = -math.inf if search.fuel_free_root is None else search.fuel_free_root
    return (float(search.least_more("start", work, radial)), walk, trip, fuel_free)


def first_plans(sizes: list[int], seeds: int) -> int:
    """Print the median time to the first plan per instance (five runs each), in wall-clock
    time and in this process's CPU time (clingo's threads included), which a loaded machine
    disturbs less."""
    for n in sizes:
        for seed in range(1, seeds + 1):
            instance = generate_task_instance(orders=n, seed=seed)
            times: list[float] = []
            cpu: list[float] = []
            for _ in range(5):
                seen: list[tuple[float, float]] = []
                began, cpu_began = time.perf_counter(), time.process_time()

                def found(
                    _: TaskPlan,
                    seen: list[tuple[float, float]] = seen,
                    began: float = began,
                    cpu_began: float = cpu_began,
                ) -> None:
                    if not seen:
                        seen.append((time.perf_counter() - began, time.process_time() - cpu_began))

                plan_tasks(instance, time_limit=10, on_plan=found, proof_nodes=0)
                times.append(seen[0][0])
                cpu.append(seen[0][1])
            median = statistics.median(times) * 1000
            print(
                f"{n:>2} orders, seed {seed}: first plan median {median:.1f} ms "
                f"(least {min(times) * 1000:.1f} ms), CPU median "
                f"{statistics.median(cpu) * 1000:.1f} ms",
                flush=True,
            )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Measure and print the table; exit status 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 8, 10, 12, 15])
    ap.add_argument("--seeds", type=int, default=3, help="instances per size (3)")
    ap.add_argument(
        "--limit", type=float, default=60.0, help="the ASP planner's time limit, seconds (60)"
    )
    ap.add_argument(
        "--baseline-limit",
        type=float,
        default=180.0,
        help="the branch-and-bound baseline's time limit, seconds (180)",
    )
    ap.add_argument(
        "--exhaustive-limit",
        type=float,
        default=60.0,
        help="run the exhaustive walk only where it should finish within this, seconds (60)",
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="sizes 5 and 8, one seed, every limit 10 s: the proof column then reads '> 10 s'",
    )
    ap.add_argument(
        "--check",
        type=int,
        metavar="N",
        help="instead: plan N random small instances (generate_small_instance) per size of "
        "order, 1-2 and 1-3 rocks, and count how many proven optima equal the reference's",
    )
    ap.add_argument(
        "--proof",
        action="store_true",
        help="instead: for each size and seed, the seconds and steps the exact search takes to "
        "prove the optimum from the trip model's plan, with every bound, with the radial bound "
        "alone and with neither (the plain depth-first branch and bound), all in Python, "
        "within --limit each",
    )
    ap.add_argument(
        "--pair",
        action="store_true",
        help="with --proof: only every bound against the plain search",
    )
    ap.add_argument(
        "--plain-limit",
        type=float,
        metavar="S",
        help="with --proof: the plain search's own time limit, seconds (else --limit)",
    )
    ap.add_argument(
        "--plain-factor",
        type=float,
        metavar="F",
        help="with --proof: the plain search's limit is F times the full search's time where "
        "that proved (so a plain search cut at its limit shows a ratio of > F)",
    )
    ap.add_argument(
        "--first",
        action="store_true",
        help="instead: only the time to the first plan, for each size and seed (five repeats, "
        "the median)",
    )
    args = ap.parse_args(argv)
    if args.check:
        return check(args.check, [2, 3])
    if args.proof:
        return proof(
            args.sizes, args.seeds, args.limit, args.pair, args.plain_limit, args.plain_factor
        )
    if args.first:
        return first_plans(args.sizes, args.seeds)
    sizes = [5, 8] if args.quick else args.sizes
    seeds = 1 if args.quick else args.seeds
    if args.quick:
        args.limit = args.baseline_limit = args.exhaustive_limit = 10.0

    print(
        f"{'orders':>6} {'seed':>4} {'ASP first':>10} {'trip opt.':>10} {'ASP optimum':>12} "
        f"{'baseline':>11} "
        f"{'ratio':>8} {'exhaustive':>11} {'estimated':>11}  {'ASP cost':>12} {'baseline cost':>13}"
    )
    rate: float | None = None  # exhaustive orderings a second at the largest size it finished
    ratios: dict[int, list[float]] = {}
    firsts: dict[int, list[float]] = {}
    for n in sizes:
        for seed in range(1, seeds + 1):
            instance = generate_task_instance(orders=n, seed=seed)
            first, trip_optimum, optimum, plan = time_asp(instance, args.limit)
            firsts.setdefault(n, []).append(first)
            bounded = plan_by_orderings(instance, time_limit=args.baseline_limit, bound=True)
            base_text, base_cost, ratio_text = f"> {args.baseline_limit:.0f} s", "-", "-"
            if bounded.complete and bounded.plan is not None:
                base_text = f"{bounded.seconds:9.3f} s"
                base_cost = " ".join(str(c) for c in bounded.plan.cost)
                if optimum is not None:
                    ratios.setdefault(n, []).append(bounded.seconds / optimum)
                    ratio_text = f"{bounded.seconds / optimum:7.1f}x"
                if tuple(plan.cost) > tuple(bounded.plan.cost):
                    print(f"  the ASP plan is worse than the baseline's at {n}/{seed}!")
            orderings = math.factorial(n) * (1 + len(instance.martians))
            expected = None if rate is None else orderings / rate
            exhaustive_text, estimate_text = "-", "-"
            if expected is None or expected <= args.exhaustive_limit:
                every = plan_by_orderings(instance, time_limit=args.exhaustive_limit * 1.5)
                if every.complete:
                    rate = every.orderings / max(every.seconds, 1e-9)
                    exhaustive_text = f"{every.seconds:9.3f} s"
                else:
                    exhaustive_text = f"> {args.exhaustive_limit * 1.5:.0f} s"
            else:
                estimate_text = f"~{expected:9.0f} s"
            opt_text = f"{optimum:10.3f} s" if optimum is not None else f"> {args.limit:.0f} s"
            trip_text = f"{trip_optimum:.3f} s" if trip_optimum is not None else "-"
            print(
                f"{n:>6} {seed:>4} {first * 1000:7.1f} ms {trip_text:>10} {opt_text:>12} "
                f"{base_text:>11} "
                f"{ratio_text:>8} {exhaustive_text:>11} {estimate_text:>11}  "
                f"{' '.join(str(c) for c in plan.cost):>12} {base_cost:>13}",
                flush=True,
            )
    print()
    print("trip opt.: clingo's optimum within the trip model; ASP optimum: proven for the problem")
    print("baseline: branch and bound over orderings (measured); ratio = baseline / ASP optimum")
    print("estimated: orderings / the exhaustive walk's measured rate at the largest size it ran")
    for n in sizes:
        line = f"{n:>2} orders: first plan median {statistics.median(firsts[n]) * 1000:.1f} ms"
        if n in ratios:
            line += f", baseline / proven optimum median {statistics.median(ratios[n]):.1f}x"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
