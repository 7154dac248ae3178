"""``atlantis plan``: the deliberative layer's planners from the command line, for experiments.

``plan task`` and ``plan corridor`` solve an instance file with clingo and print the plan and,
with ``--stats``, clingo's statistics; ``plan generate`` writes new instances. Every improving
model is reported on stderr as it is found, so a long search shows its progress.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from atlantis.cli import _positive
from atlantis.resources import resolve

__all__ = ["add_plan_commands"]

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _fail(err: Exception) -> int:
    print(f"atlantis: error: {err}", file=sys.stderr)
    if getattr(err, "code", None) == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_FAILED


def _interrupted_early() -> int:
    print("atlantis: error: interrupted before any plan was found", file=sys.stderr)
    return EXIT_INTERRUPTED


def _stop_note(stopped: str | None) -> list[str]:
    """What cut the search short, for the lines after a plan."""
    if stopped == "time limit":
        return ["stopped by --time-limit: this is the best plan found so far"]
    if stopped == "interrupted":
        return ["interrupted (Ctrl-C): this is the best plan found so far"]
    return []


def _progress(enabled: bool) -> Any:
    def report(cost: tuple[int, ...], seconds: float, note: str = "") -> None:
        if enabled:
            shown = " ".join(str(c) for c in cost)
            print(f"  model: cost {shown} at {seconds:.3f} s{note}", file=sys.stderr, flush=True)

    return report


def cmd_plan_task(args: argparse.Namespace) -> int:
    """Plan an instance of Experiment 3 with the answer-set task planner (or the baseline).
    Ctrl-C stops clingo and prints the best plan so far, with exit status 130."""
    try:
        return _plan_task(args)
    except KeyboardInterrupt:
        return _interrupted_early()


def _resolve_files(args: argparse.Namespace) -> None:
    """The instance and encoding arguments as files: a path, else a shipped name
    (``task_10_orders``, ``task_steps``)."""
    args.instance = str(resolve("instance", args.instance))
    if args.encoding:
        args.encoding = str(resolve("encoding", args.encoding))


def _plan_task(args: argparse.Namespace) -> int:
    from atlantis.deliberative.asp import PlannerError
    from atlantis.deliberative.baseline import plan_by_orderings
    from atlantis.deliberative.plan_checker import check_plan
    from atlantis.deliberative.task_instance import load_task_instance
    from atlantis.deliberative.task_planner import (
        DEFAULT_PROOF_NODES,
        TaskPlan,
        encoding_vocabulary,
        plan_tasks,
        task_facts,
    )

    _resolve_files(args)
    try:
        instance = load_task_instance(args.instance)
        if args.facts:
            sys.stdout.write(task_facts(instance).facts)
            return EXIT_OK
        report = _progress(not args.quiet)
        if args.baseline:
            result = plan_by_orderings(instance, time_limit=args.time_limit)
            if result.plan is None:
                return _fail(PlannerError(f"{instance.name}: the baseline found no plan"))
            plan = result.plan
            state = "every ordering" if result.complete else "cut short by --time-limit"
            summary = [
                f"baseline: {result.orderings} orderings simulated in {result.seconds:.3f} s "
                f"({state})"
            ]
        elif args.encoding and encoding_vocabulary(args.encoding) is None:
            return _foreign_answer(instance, args, report)
        else:

            def found(p: TaskPlan) -> None:
                report(p.cost, p.seconds, " (optimal)" if p.optimal else "")

            plan = plan_tasks(
                instance,
                encoding=args.encoding,
                time_limit=args.time_limit,
                on_plan=found,
                proof_nodes=DEFAULT_PROOF_NODES if args.proof_nodes is None else args.proof_nodes,
            )
            summary = _stop_note(plan.statistics.stopped if plan.statistics else None)
    except PlannerError as err:
        return _fail(err)
    problems = check_plan(instance, plan)
    if args.json:
        print(json.dumps(_plan_json(plan, problems), indent=2))
    else:
        print("\n".join(plan.lines()))
        nxt = plan.next
        rocks = " ".join(f"{o}:{n}" for o, n in nxt.rocks)
        print(f"next: go to {nxt.place} and {nxt.action} {rocks}".rstrip())
        for line in summary:
            print(line)
        if args.stats and plan.statistics is not None:
            print("statistics:")
            print("\n".join(f"  {line}" for line in plan.statistics.lines()))
    if args.plot:
        from atlantis.deliberative.plan_plot import plot_task_plan

        try:
            plot_task_plan(instance, plan, Path(args.plot))
        except OSError as err:
            return _fail(OSError(f"{args.plot}: cannot write the figure: {err.strerror or err}"))
    if problems:
        print("the plan breaks the problem's rules:", file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        return EXIT_FAILED
    if plan.statistics is not None and plan.statistics.stopped == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK


def _foreign_answer(instance: Any, args: argparse.Namespace, report: Any) -> int:
    """Run an encoding with a vocabulary of its own and print its best answer as atoms."""
    from atlantis.deliberative.asp import AspModel, Deadline, PlannerError
    from atlantis.deliberative.task_planner import solve_task, task_facts

    def found(m: AspModel) -> None:
        report(m.cost, m.seconds)

    deadline = Deadline(args.time_limit)
    try:
        result = solve_task(
            task_facts(instance, deadline), args.encoding, None, found, deadline=deadline
        )
    except PlannerError as err:
        return _fail(err)
    best = result.best
    for line in _stop_note(result.statistics.stopped):
        print(line)
    if best is None:
        print(f"no answer ({result.statistics.result})")
    else:
        cost = " ".join(map(str, best.cost))
        print(f"answer {best.number} (cost {cost}, {result.statistics.result}):")
        for sym in sorted(best.symbols, key=str):
            print(f"  {sym}")
    if args.stats:
        print("statistics:")
        print("\n".join(f"  {line}" for line in result.statistics.lines()))
    if result.statistics.stopped == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK if best is not None else EXIT_FAILED


def _plan_json(plan: Any, problems: list[str]) -> dict[str, Any]:
    stats = plan.statistics
    return {
        "delivered": plan.delivered,
        "wanted": plan.wanted,
        "duration": plan.duration,
        "photo_value": plan.photo_value,
        "cost": list(plan.cost),
        "optimal": plan.optimal,
        "next": {"place": plan.next.place, "action": plan.next.action},
        "trips": [
            {
                "origin": t.origin,
                "stops": [
                    {
                        "place": s.place,
                        "action": s.action,
                        "rocks": dict(s.rocks),
                        "arrive": s.arrive,
                        "depart": s.depart,
                        "fuel": s.fuel,
                        "load": s.load,
                    }
                    for s in t.stops
                ],
            }
            for t in plan.trips
        ],
        "statistics": None
        if stats is None
        else {k: v for k, v in stats.__dict__.items() if k != "raw"},
        "violations": problems,
    }


def cmd_plan_corridor(args: argparse.Namespace) -> int:
    """Plan a way home over recorded corridors (Experiment 4). Ctrl-C stops clingo and prints
    the best route so far, with exit status 130."""
    try:
        return _plan_corridor(args)
    except KeyboardInterrupt:
        return _interrupted_early()


def _plan_corridor(args: argparse.Namespace) -> int:
    from atlantis.deliberative.asp import PlannerError
    from atlantis.deliberative.corridor_planner import corridor_facts, plan_corridors, plan_facts
    from atlantis.deliberative.corridors import load_corridor_instance

    _resolve_files(args)
    try:
        instance = load_corridor_instance(args.instance)
        if args.facts:
            sys.stdout.write(corridor_facts(instance))
            return EXIT_OK
        plan = plan_corridors(instance, encoding=args.encoding, time_limit=args.time_limit)
    except PlannerError as err:
        return _fail(err)
    print("\n".join(plan.lines()))
    for line in _stop_note(plan.statistics.stopped):
        print(line)
    if args.as_facts:
        print("\n".join(plan_facts(plan)))
    if args.stats:
        print("statistics:")
        print("\n".join(f"  {line}" for line in plan.statistics.lines()))
    if plan.statistics.stopped == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK


def cmd_plan_generate(args: argparse.Namespace) -> int:
    """Write a generated instance (to --out or stdout)."""
    if args.kind == "task":
        from atlantis.deliberative.task_generator import generate_task_instance
        from atlantis.deliberative.task_instance import task_instance_toml

        try:
            instance = generate_task_instance(
                orders=args.orders,
                seed=args.seed,
                quarries=args.quarries,
                sites=args.sites,
                martians=args.martians,
                storage=args.storage,
                fuel_capacity=args.fuel,
                max_count=args.max_count,
            )
        except ValueError as err:
            return _fail(err)
        header = (
            f"A task-planning instance of Experiment 3: atlantis plan generate task "
            f"--orders {args.orders} --seed {args.seed} --quarries {args.quarries} "
            f"--sites {args.sites} --martians {args.martians} --storage {args.storage} "
            f"--fuel {args.fuel} --max-count {args.max_count}"
        )
        text = task_instance_toml(instance, header)
    else:
        from atlantis.deliberative.corridor_planner import generate_corridor_instance
        from atlantis.deliberative.corridors import corridor_instance_toml

        try:
            inst = generate_corridor_instance(
                args.seed, boulders=args.boulders, corridors=args.corridors
            )
        except ValueError as err:
            return _fail(err)
        header = (
            f"A corridor-planning instance of Experiment 4: atlantis plan generate corridor "
            f"--seed {args.seed} --boulders {args.boulders} --corridors {args.corridors}"
        )
        text = corridor_instance_toml(inst, header)
    if args.out:
        try:
            Path(args.out).write_text(text, encoding="utf-8")
        except OSError as err:
            return _fail(OSError(f"{args.out}: cannot write: {err.strerror or err}"))
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def add_plan_commands(commands: Any) -> None:
    """Add ``plan task``, ``plan corridor`` and ``plan generate`` to the top-level parser."""
    plan = commands.add_parser(
        "plan",
        help="run the deliberative layer's answer-set planners (docs/planners.md)",
        description=(
            "Run the answer-set planners of the deliberative layer on instance files "
            "(planners/asp/instances/), print the plan and clingo's statistics, and generate "
            "new instances."
        ),
    )
    sub = plan.add_subparsers(dest="plan_command", metavar="COMMAND", required=True)

    task = sub.add_parser(
        "task",
        help="plan rock deliveries, refuelling and martian photographs (Experiment 3)",
        description=(
            "Plan INSTANCE (a task instance, .toml) with clingo: the trips to make, what to "
            "collect and deliver on each, and whether to photograph a martian first; the most "
            "rocks delivered, then the least time. Print the plan stop by stop and the next "
            "place to go. Each better model clingo finds is reported on stderr. The plan is "
            "checked by the independent checker; a broken rule is reported, with status 1."
        ),
    )
    task.add_argument(
        "instance",
        metavar="INSTANCE",
        help="the task instance (.toml), or a shipped one's name (task_10_orders)",
    )
    task.add_argument(
        "--encoding",
        metavar="FILE",
        help="an answer-set program to use instead of planners/asp/task.lp",
    )
    task.add_argument(
        "--time-limit",
        type=_positive,
        metavar="S",
        help=(
            "stop after S wall-clock seconds (candidate trips, grounding and search together) "
            "and print the best plan so far"
        ),
    )
    task.add_argument(
        "--proof-nodes",
        type=_count,
        metavar="N",
        help=(
            "steps the exact search may take to prove the plan optimal for the problem "
            "(default 50000, about ten seconds; 0: no proof, the trip model's plan only)"
        ),
    )
    task.add_argument("--stats", action="store_true", help="print clingo's statistics")
    task.add_argument(
        "--baseline",
        action="store_true",
        help="plan with the thesis's linear planner over every total ordering instead",
    )
    task.add_argument("--json", action="store_true", help="print the plan as JSON")
    task.add_argument(
        "--facts", action="store_true", help="print the ASP facts of the instance and stop"
    )
    task.add_argument("--plot", metavar="PNG", help="draw the plan's trips into PNG")
    task.add_argument(
        "-q", "--quiet", action="store_true", help="do not report each model on stderr"
    )
    task.set_defaults(handler=cmd_plan_task)

    corridor = sub.add_parser(
        "corridor",
        help="plan a way over recorded corridors, as spins of the NaTs (Experiment 4)",
        description=(
            "Plan INSTANCE (a corridor instance, .toml) with clingo: the route from start to "
            "goal over recorded corridors and unknown ground, and the spin each boulder beside "
            "a corridor on the route must have."
        ),
    )
    corridor.add_argument(
        "instance",
        metavar="INSTANCE",
        help="the corridor instance (.toml), or a shipped one's name (corridor_detour)",
    )
    corridor.add_argument(
        "--encoding",
        metavar="FILE",
        help="an answer-set program to use instead of planners/asp/corridor.lp",
    )
    corridor.add_argument(
        "--time-limit",
        type=_positive,
        metavar="S",
        help="stop after S wall-clock seconds (grounding and search) and print the best route",
    )
    corridor.add_argument("--stats", action="store_true", help="print clingo's statistics")
    corridor.add_argument(
        "--facts", action="store_true", help="print the ASP facts of the instance and stop"
    )
    corridor.add_argument(
        "--as-facts",
        action="store_true",
        help="also print the plan as the facts the sequencer's database would get",
    )
    corridor.set_defaults(handler=cmd_plan_corridor)

    gen = sub.add_parser(
        "generate",
        help="write a generated instance",
        description=(
            "Write a generated instance: KIND task (Experiment 3's rocks, fuel and martians on "
            "the Mars world) or corridor (Experiment 4's boulders and recorded corridors). The "
            "same options give the same file, byte for byte; the file's header says how it "
            "was made."
        ),
    )
    gen.add_argument("kind", choices=["task", "corridor"], metavar="KIND", help="task or corridor")
    gen.add_argument("--seed", type=_count, default=0, metavar="N", help="the seed (default 0)")
    gen.add_argument("--out", metavar="FILE", help="write here instead of stdout")
    g = gen.add_argument_group("task instances")
    g.add_argument("--orders", type=_count, default=10, metavar="N", help="orders (default 10)")
    g.add_argument("--quarries", type=_count, default=5, metavar="N", help="quarries (default 5)")
    g.add_argument("--sites", type=_count, default=2, metavar="N", help="delivery sites (2)")
    g.add_argument("--martians", type=_count, default=0, metavar="N", help="martians (0)")
    g.add_argument(
        "--storage", type=_count, default=4, metavar="N", help="rocks the robot holds (4)"
    )
    g.add_argument(
        "--fuel", type=_count, default=2400, metavar="S", help="fuel capacity, seconds (2400)"
    )
    g.add_argument(
        "--max-count", type=_count, default=5, metavar="N", help="most rocks an order asks (5)"
    )
    c = gen.add_argument_group("corridor instances")
    c.add_argument("--boulders", type=_count, default=12, metavar="N", help="boulders (12)")
    c.add_argument("--corridors", type=_count, default=4, metavar="N", help="corridors (4)")
    gen.set_defaults(handler=cmd_plan_generate)
