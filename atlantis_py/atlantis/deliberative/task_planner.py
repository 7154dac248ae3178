"""The task planner of Experiment 3: an answer-set program (``planners/asp/task.lp``) run with
clingo that says where the robot should go next and what to do there, and the rest of the plan.

>>> from atlantis.deliberative.task_generator import generate_task_instance
>>> plan = plan_tasks(generate_task_instance(orders=4, seed=1))
>>> plan.optimal, plan.delivered, plan.wanted
(True, 11, 11)
>>> plan.next.action in ("collect", "deliver", "photograph", "unload")
True

The planner is anytime: every better plan clingo finds is decoded and handed to ``on_plan`` as
it is found (the deliberative process posts each as facts), and the last is optimal once clingo
has proven it. Rocks, trips and times in a plan are the planner's own claims; the independent
checker (:mod:`atlantis.deliberative.plan_checker`) recomputes them from the instance.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import clingo

from atlantis.deliberative.asp import (
    AspModel,
    Deadline,
    PlannerError,
    SolveResult,
    SolveStatistics,
    encoding_path,
    load_control,
    solve,
)
from atlantis.deliberative.task_instance import HOME, Order, TaskInstance
from atlantis.deliberative.trip_candidates import (
    MAX_LOADS,
    Part,
    PartClass,
    Trip,
    TripSet,
    candidate_trips,
    grown_loads,
    grown_trips,
    order_parts,
)
from atlantis.deliberative.trip_routes import (
    FIRST,
    TripRoute,
    at_home_full,
    leg_times,
    relevant_places,
    trip_routes,
    world_legs,
)

__all__ = [
    "DEFAULT_ARGUMENTS",
    "DEFAULT_PROOF_NODES",
    "HOOKS",
    "ORDER_SLOTS",
    "REPLAN_ARGUMENTS",
    "SLOT_LOADS",
    "SPARE_PARTS",
    "IncrementalTaskPlanner",
    "PlanStop",
    "PlannedTrip",
    "TaskPlan",
    "TaskProblem",
    "decode_steps",
    "encoding_vocabulary",
    "parse_rocks",
    "plan_from_stops",
    "plan_tasks",
    "prove_optimal",
    "rocks_term",
    "situation_facts",
    "solve_task",
    "task_facts",
]


DEFAULT_PROOF_NODES = 50_000
"""Steps the exact search (:mod:`atlantis.deliberative.task_search`) may expand to prove a plan
optimal for the problem (about 10 s here, at some 5,000 steps a second): a count, not seconds,
so that the same instance gets the same answer however loaded the machine is."""

REPLAN_ARGUMENTS = ("--configuration=frumpy",)
"""clingo's options for replanning: after a changed fact, clingo's "frumpy" configuration
reached its first model in 11 ms where "crafty" took 19 (medians over nine replans at 10
orders, same run), and a replan is judged by its first plan."""

DEFAULT_ARGUMENTS = ("--configuration=crafty",)
"""clingo's options for the task planner: its "crafty" configuration proved optimality at 12
orders about three times faster than the default in our measurements."""


@dataclass(frozen=True)
class PlanStop:
    """One stop of a trip: the place, the action there and the rocks it concerns
    ((order, count) pairs), with the planner's times, fuel and load after the action."""

    place: str
    action: str  # "collect", "deliver", "photograph", "unload" or "pass"
    rocks: tuple[tuple[str, int], ...]
    arrive: int
    depart: int
    fuel: int
    load: int


@dataclass(frozen=True)
class PlannedTrip:
    """A trip from its origin (``start``, ``home`` or a martian) back to the home base."""

    origin: str
    departs: int
    stops: tuple[PlanStop, ...]

    @property
    def duration(self) -> int:
        """Seconds from departure to the end of unloading and refuelling at home."""
        return self.stops[-1].depart - self.departs


@dataclass(frozen=True)
class TaskPlan:
    """A plan: its trips, what it delivers, how long it takes (seconds, from now until the
    robot is home and refuelled after the last trip), the photograph it takes, clingo's cost
    vector (highest priority first) and whether it is proven optimal **for the problem**
    (``optimal``: by the exact search, :mod:`atlantis.deliberative.task_search`) or only for
    the encoding's model (``model_optimal``: clingo's proof, which for ``task.lp`` is a
    proof within the trip model and its restrictions)."""

    trips: tuple[PlannedTrip, ...]
    delivered: int
    wanted: int
    duration: int
    photo_value: int
    cost: tuple[int, ...]
    optimal: bool
    seconds: float
    kept: tuple[str, ...] = ()
    statistics: SolveStatistics | None = None
    improvements: tuple[tuple[tuple[int, ...], float], ...] = field(default=())
    model_optimal: bool = False

    @property
    def next(self) -> PlanStop:
        """Where to go next and what to do there: the first stop of the first trip."""
        return self.trips[0].stops[0]

    def lines(self) -> list[str]:
        """The plan as text: one line a stop."""
        out = [
            f"plan: {self.delivered} of {self.wanted} rocks delivered in {self.duration} s"
            + (f", a photograph worth {self.photo_value} s" if self.photo_value else "")
            + (
                " (optimal)"
                if self.optimal
                else " (optimal within the trip model, not proven for the problem)"
                if self.model_optimal
                else " (best so far)"
            )
        ]
        stops = [s for trip in self.trips for s in trip.stops]
        place = max(len(s.place) for s in stops)
        rocks = [" ".join(f"{o}:{n}" for o, n in s.rocks) for s in stops]
        width = max(len(r) for r in rocks)
        k = 0
        for i, trip in enumerate(self.trips, 1):
            out.append(f"trip {i} from {trip.origin} at {trip.departs} s:")
            for s in trip.stops:
                out.append(
                    f"  {s.arrive:6d} s  {s.action:<10} {s.place:<{place}}  {rocks[k]:<{width}}"
                    f"  load {s.load}  fuel {s.fuel}"
                )
                k += 1
        if self.kept:
            out.append(f"kept aboard, not delivered by this plan: {' '.join(self.kept)}")
        return out

    def facts(self) -> list[str]:
        """The plan as facts for the sequencer's database: ``(plan-next place action rocks)``,
        ``(plan-cost delivered seconds photo-value)``, one ``(plan-step trip stop place action
        rocks arrival)`` a stop, ``(plan-optimal)`` once proven for the problem and
        ``(plan-model-optimal)`` once proven within the trip model; rocks as :func:`rocks_term`
        writes them."""
        nxt = self.next
        out = [
            f"(plan-next {nxt.place} {nxt.action} {rocks_term(nxt.rocks)})",
            f"(plan-cost {self.delivered} {self.duration} {self.photo_value})",
        ]
        for t, trip in enumerate(self.trips, 1):
            for i, s in enumerate(trip.stops, 1):
                out.append(
                    f"(plan-step {t} {i} {s.place} {s.action} {rocks_term(s.rocks)} {s.arrive})"
                )
        if self.optimal:
            out.append("(plan-optimal)")
        if self.model_optimal:
            out.append("(plan-model-optimal)")
        return out


@dataclass(frozen=True)
class TaskProblem:
    """An instance made ready for the encoding: the candidate trips and their facts."""

    instance: TaskInstance
    trips: TripSet
    facts: str

    def trip(self, name: str) -> Trip:
        """The trip named ``t<k>`` in the facts."""
        return self.trips.trips[int(name[1:]) - 1]


def task_facts(instance: TaskInstance, deadline: Deadline | None = None) -> TaskProblem:
    """The ASP facts of an instance (see the head of ``planners/asp/task.lp``); ``deadline``
    bounds the generation of the candidate trips."""
    trips = candidate_trips(instance, deadline)
    _check_sums_fit(instance, trips)
    aboard = sum(instance.aboard.values())
    kept = _kept_load(instance)
    size = {k.name: len(k.parts) for k in trips.classes}
    lines = situation_facts(instance)
    lines += ["% the candidate trips", f"aboard_total({aboard}).", f"kept_aboard({kept})."]
    lines += [f"class({k.name},{len(k.parts)},{k.count})." for k in trips.classes]
    for i, t in enumerate(trips.trips, 1):
        lines.append(f"trip(t{i},{t.kind},{t.route.duration},{t.load}).")
        uses = t.class_use()
        lines += [f"carries(t{i},{k},{n})." for k, n in sorted(uses.items())]
        lines += [f"takes(t{i},{q},{n})." for q, n in sorted(t.quarry_use().items())]
        if t.kind == "home":
            lines.append(f"most(t{i},{min(size[k] // n for k, n in uses.items())}).")
        if t.route.photo_value:
            lines.append(f"photo(t{i},{t.route.origin},{t.route.photo_value}).")
        if t.kind == "first" and aboard:
            if _keeps_aboard(instance, t):
                lines.append(f"keeps(t{i}).")
                if aboard - kept:  # rocks aboard for home are unloaded all the same
                    lines.append(f"delivers_aboard(t{i},{aboard - kept}).")
            else:
                lines.append(f"delivers_aboard(t{i},{aboard}).")
    return TaskProblem(instance, trips, "\n".join(lines) + "\n")


_INT32 = 2**31 - 1


def _check_sums_fit(instance: TaskInstance, trips: TripSet) -> None:
    """Refuse an instance whose plans could sum past clingo's 32-bit integers: a plan makes at
    most one trip a part (and the first), each at most the longest candidate's duration."""
    longest = max((t.route.duration for t in trips.trips), default=0)
    parts = sum(len(k.parts) for k in trips.classes)
    if longest * (parts + 1) > _INT32:
        raise PlannerError(
            f"{instance.name}: a plan of {parts + 1} trips of up to {longest} s could last "
            f"longer than the planner's 32-bit integers hold ({_INT32}); fewer or smaller "
            "orders, or places nearer together",
            code="instance_too_large",
        )


def situation_facts(instance: TaskInstance) -> list[str]:
    """The problem itself as facts, for encodings that plan from scratch rather than choose
    among the candidate trips: places, travel times, stock, orders, fuel, storage, durations."""
    places = ["start", HOME, *(q.name for q in instance.quarries)]
    places += [s.name for s in instance.sites]
    d = instance.durations
    lines = ["% the situation", "start(start).", f"home({HOME})."]
    lines += [f"location({p})." for p in places]
    lines += [
        f"travel({a},{b},{instance.travel_time(a, b)})." for a in places for b in places if a != b
    ]
    lines += [f"quarry({q.name},{q.colour},{q.rocks})." for q in instance.quarries]
    lines += [f"site({s.name})." for s in instance.sites]
    lines += [
        f"order({o.name},{o.colour},{instance.still_needed(o)},{o.destination})."
        for o in instance.orders
    ]
    lines += [f"aboard({o},{n})." for o, n in sorted(instance.aboard.items()) if n > 0]
    lines += [
        f"fuel({instance.fuel}).",
        f"capacity({instance.fuel_capacity}).",
        f"storage({instance.storage}).",
        f"duration(collect,{d.collect}).",
        f"duration(deliver,{d.deliver}).",
        f"duration(refuel,{d.refuel}).",
        f"duration(photograph,{d.photograph}).",
    ]
    for m in instance.martians:
        meet = instance.meeting(m.name)
        if meet is not None:
            lines.append(f"martian({m.name},{meet[0]},{m.value}).")
    return lines


def _kept_load(instance: TaskInstance) -> int:
    """Rocks a first trip that only goes home leaves aboard: those bound for sites."""
    return sum(n for o, n in instance.aboard.items() if instance.order(o).destination != HOME)


def _keeps_aboard(instance: TaskInstance, trip: Trip) -> bool:
    """A first trip that does not go to where the rocks aboard are bound."""
    return any(
        n > 0
        and instance.order(o).destination != HOME
        and instance.order(o).destination not in trip.route.sites
        for o, n in instance.aboard.items()
    )


# ------------------------------------------------------------------------------- decoding


def _stops(
    instance: TaskInstance,
    trip: Trip,
    parts: Sequence[tuple[Part, str]],
    start: int,
    fuel: int,
    load: int,
    travel: Callable[[str, str], int],
) -> PlannedTrip:
    """The stops of a trip carrying (part, quarry) pairs, with the planner's times, fuel and
    load after each action; ``travel`` gives the seconds between places (:func:`leg_times`)."""
    d = instance.durations
    collect: dict[str, dict[str, int]] = {}
    deliver: dict[str, dict[str, int]] = {}
    for p, q in parts:
        collect.setdefault(q, {}).setdefault(p.order, 0)
        collect[q][p.order] += p.count
        deliver.setdefault(p.destination, {}).setdefault(p.order, 0)
        deliver[p.destination][p.order] += p.count
    if trip.kind == "first":
        keeps = _keeps_aboard(instance, trip)
        for o, n in instance.aboard.items():
            # A trip that keeps the rocks for sites aboard still unloads those for home.
            if n > 0 and (not keeps or instance.order(o).destination == HOME):
                deliver.setdefault(instance.order(o).destination, {}).setdefault(o, 0)
                deliver[instance.order(o).destination][o] += n
    here = "start" if trip.kind == "first" else HOME
    t = start
    stops = []
    for place in trip.route.stops:
        if place == trip.route.origin and place not in (FIRST, HOME):  # a martian, met first
            arrive = start + _intercept_time(instance, place)
            t = arrive + d.photograph
            stops.append(PlanStop(place, "photograph", (), arrive, t, fuel - (t - start), load))
            here = place
            continue
        arrive = t + travel(here, place)
        if place == HOME:
            rocks = tuple(sorted(deliver.get(HOME, {}).items()))
            load -= sum(n for _, n in rocks)
            fuel_left = fuel - (arrive - start)
            t = arrive + (d.refuel if trip.route.duration else 0)  # 0: home and full already
            stops.append(PlanStop(HOME, "unload", rocks, arrive, t, fuel_left, load))
        elif place in collect:
            rocks = tuple(sorted(collect[place].items()))
            load += sum(n for _, n in rocks)
            t = arrive + d.collect
            stops.append(PlanStop(place, "collect", rocks, arrive, t, fuel - (t - start), load))
        else:
            rocks = tuple(sorted(deliver.get(place, {}).items()))
            load -= sum(n for _, n in rocks)
            t = arrive + d.deliver
            stops.append(PlanStop(place, "deliver", rocks, arrive, t, fuel - (t - start), load))
        here = place
    return PlannedTrip(trip.route.origin, start, tuple(stops))


def _intercept_time(instance: TaskInstance, martian: str) -> int:
    meet = instance.meeting(martian)
    assert meet is not None
    return meet[0]


def decode(problem: TaskProblem, symbols: Sequence[clingo.Symbol]) -> TaskPlan:
    """A plan from the symbols of an answer set: first/1 and times/2. The parts of each class
    are handed out to the trips that carry the class, in order."""
    inst = problem.instance
    first = [problem.trip(s.arguments[0].name) for s in symbols if s.name == "first"]
    if len(first) != 1:
        raise PlannerError("the encoding's answer must name exactly one first trip (first/1)")
    homes: list[Trip] = []
    for s in symbols:
        if s.name == "times":
            homes += [problem.trip(s.arguments[0].name)] * s.arguments[1].number
    return _plan_of_choice(inst, problem.trips.classes, first[0], homes)


def _plan_of_choice(
    instance: TaskInstance,
    classes: Sequence[PartClass],
    first: Trip,
    homes: list[Trip],
    travel: Callable[[str, str], int] | None = None,
) -> TaskPlan:
    """The plan of a first trip and home trips chosen: the home trips in a fixed order, and
    the parts of each class handed out to the trips that carry the class, in order
    (``travel``: :func:`leg_times` of the instance, if known)."""
    homes = sorted(homes, key=lambda t: (-t.cost, t.route.stops, sorted(t.class_use().items())))
    left = {k.name: list(k.parts) for k in classes}

    def hand_out(trip: Trip) -> list[tuple[Part, str]]:
        return [(left[k.name].pop(0), q) for k, q, n in trip.loads for _ in range(n)]

    return plan_from_trips(instance, [(t, hand_out(t)) for t in [first, *homes]], travel)


def plan_from_trips(
    instance: TaskInstance,
    trips: Sequence[tuple[Trip, Sequence[tuple[Part, str]]]],
    travel: Callable[[str, str], int] | None = None,
) -> TaskPlan:
    """A plan from its trips in order (the first one first), each with the (part, quarry)
    pairs it carries (``travel``: :func:`leg_times` of the instance, if known)."""
    aboard = sum(instance.aboard.values())
    kept = _keeps_aboard(instance, trips[0][0])
    kept_load = _kept_load(instance) if kept else 0
    planned: list[PlannedTrip] = []
    travel = travel or leg_times(instance)
    photo_value = trips[0][0].route.photo_value
    if len(trips) > 1 and not trips[0][1] and trips[0][0].route.duration == 0:
        trips = trips[1:]  # at home with a full tank: the first trip is the first home trip
    for i, (trip, parts) in enumerate(trips):
        start = planned[-1].stops[-1].depart if planned else 0
        fuel = instance.fuel if i == 0 else instance.fuel_capacity
        load = aboard if i == 0 else kept_load
        planned.append(_stops(instance, trip, parts, start, fuel, load, travel))
    delivered = sum(
        n
        for trip in planned
        for s in trip.stops
        if s.action in ("deliver", "unload")
        for _, n in s.rocks
    )
    return TaskPlan(
        trips=tuple(planned),
        delivered=delivered,
        wanted=sum(o.count for o in instance.orders),
        duration=planned[-1].stops[-1].depart,
        photo_value=photo_value,
        cost=(),
        optimal=False,
        seconds=0.0,
        kept=tuple(
            sorted(
                o
                for o, n in instance.aboard.items()
                if n > 0 and instance.order(o).destination != HOME
            )
        )
        if kept
        else (),
    )


def encoding_vocabulary(encoding: str | Path | None) -> str | None:
    """How an encoding answers, from its ``#show`` lines: ``"trips"`` (first/1 and times/2,
    as ``task.lp``), ``"steps"`` (visit/3, take/4, drop/3, as ``task_steps.lp``) or None (a
    vocabulary of its own, whose atoms are not a plan). Shipped encodings resolve by name."""
    path = encoding_path(str(encoding)) if encoding is not None else encoding_path("task")
    try:
        text = path.read_text("utf-8")
    except (OSError, UnicodeDecodeError):
        return "trips"  # let the solve report the missing or malformed file
    shown = set(re.findall(r"#show\s+([a-z_][A-Za-z0-9_]*)\s*/\s*(\d+)", text))
    if not shown or ("first", "1") in shown:
        return "trips"  # without #show every atom is shown, first/1 and times/2 among them
    if ("visit", "3") in shown and ("take", "4") in shown:
        return "steps"
    return None


def decode_steps(instance: TaskInstance, symbols: Sequence[clingo.Symbol]) -> TaskPlan:
    """A plan from a stop-by-stop answer (``task_steps.lp``'s visit/3, take/4, drop/3): tour K
    is trip K, its stops in slot order, each a collect where rocks are taken and a deliver
    where they are dropped, and every trip ends by unloading at home."""
    visits: dict[int, dict[int, str]] = {}
    takes: dict[tuple[int, int], dict[str, int]] = {}
    for s in symbols:
        args = s.arguments
        if s.name == "visit" and len(args) == 3:
            visits.setdefault(args[0].number, {})[args[1].number] = str(args[2])
        elif s.name == "take" and len(args) == 4:
            slot = takes.setdefault((args[0].number, args[1].number), {})
            slot[str(args[2])] = slot.get(str(args[2]), 0) + args[3].number
    quarries = {q.name for q in instance.quarries}
    tours = sorted(k for k in visits if k > 1)
    trips: list[list[tuple[str, str, dict[str, int]]]] = []
    for k in [1, *tours]:
        stops = []
        for i, place in sorted(visits.get(k, {}).items()):
            action = "collect" if place in quarries else "deliver"
            stops.append((place, action, takes.get((k, i), {})))
        trips.append(stops)
    return plan_from_stops(instance, trips)


def plan_from_stops(
    instance: TaskInstance, trips: Sequence[Sequence[tuple[str, str, Mapping[str, int]]]]
) -> TaskPlan:
    """A plan from its trips as (place, action, rocks) stops, simulated with the instance's
    travel times and durations: a collect takes the rocks named, a deliver hands over every
    rock aboard bound for that site, and each trip then unloads at home what is bound there
    (rocks for sites stay aboard). The first trip leaves the robot's position with its fuel,
    or meets a martian first when its first stop photographs one."""
    d = instance.durations
    carried = {o: n for o, n in instance.aboard.items() if n > 0}
    bound = {o.name: o.destination for o in instance.orders}
    planned: list[PlannedTrip] = []
    t = 0
    photo_value = 0
    for index, stops in enumerate(trips):
        fuel = instance.fuel if index == 0 else instance.fuel_capacity
        here = "start" if index == 0 else HOME
        point: tuple[float, float] | None = None  # off the map, at a martian's meeting point
        departs = t
        origin = here
        out: list[PlanStop] = []
        for place, action, rocks in stops:
            if action == "photograph":
                meet = instance.meeting(place)
                if meet is None:
                    raise PlannerError(f"{instance.name}: the robot cannot catch {place}")
                arrive, point = t + meet[0], meet[1]
                t = arrive + d.photograph
                origin = place
                photo_value = next(m.value for m in instance.martians if m.name == place)
                load = sum(carried.values())
                out.append(PlanStop(place, action, (), arrive, t, fuel - (t - departs), load))
                continue
            leg = (
                instance.seconds_between(point, instance.places[place])
                if point is not None
                else instance.travel_time(here, place)
            )
            arrive = t + leg
            if action == "collect":
                moved = tuple(sorted((o, n) for o, n in rocks.items() if n > 0))
                for o, n in moved:
                    carried[o] = carried.get(o, 0) + n
                t = arrive + d.collect
            else:
                moved = tuple(sorted((o, n) for o, n in carried.items() if bound[o] == place))
                for o, _ in moved:
                    del carried[o]
                t = arrive + d.deliver
            load = sum(carried.values())
            out.append(PlanStop(place, action, moved, arrive, t, fuel - (t - departs), load))
            here, point = place, None
        leg = (
            instance.seconds_between(point, instance.home)
            if point is not None
            else instance.travel_time(here, HOME)
        )
        arrive = t + leg
        unloaded = tuple(sorted((o, n) for o, n in carried.items() if bound[o] == HOME))
        for o, _ in unloaded:
            del carried[o]
        full = arrive == departs and fuel >= instance.fuel_capacity and not unloaded
        t = arrive + (0 if full else d.refuel)
        fuel_left = fuel - (arrive - departs)
        out.append(PlanStop(HOME, "unload", unloaded, arrive, t, fuel_left, sum(carried.values())))
        planned.append(PlannedTrip(origin, departs, tuple(out)))
    delivered = sum(
        n for trip in planned for s in trip.stops if s.action != "collect" for _, n in s.rocks
    )
    return TaskPlan(
        trips=tuple(planned),
        delivered=delivered,
        wanted=sum(o.count for o in instance.orders),
        duration=t,
        photo_value=photo_value,
        cost=(),
        optimal=False,
        seconds=0.0,
        kept=tuple(sorted(carried)),
    )


def solve_task(
    problem: TaskProblem,
    encoding: str | Path | None = None,
    time_limit: float | None = None,
    on_model: Callable[[AspModel], None] | None = None,
    arguments: Sequence[str] | None = None,
    deadline: Deadline | None = None,
) -> SolveResult:
    """Run an encoding (``planners/asp/task.lp`` by default) on a problem's facts and keep
    clingo's answer as it is; encodings with a vocabulary of their own
    (``planners/asp/task_steps.lp``) are run so. ``deadline`` (else ``time_limit``, from now)
    covers grounding and solving."""
    deadline = deadline or Deadline(time_limit)
    path = encoding_path(str(encoding)) if encoding is not None else encoding_path("task")
    args = DEFAULT_ARGUMENTS if arguments is None else tuple(arguments)
    ctl = load_control([path], problem.facts, f"<{problem.instance.name}>", args, deadline)
    return solve(ctl, time_limit=deadline.remaining(), on_model=on_model)


def plan_tasks(
    instance: TaskInstance,
    encoding: str | Path | None = None,
    time_limit: float | None = None,
    on_plan: Callable[[TaskPlan], None] | None = None,
    arguments: Sequence[str] | None = None,
    proof_nodes: int | None = DEFAULT_PROOF_NODES,
) -> TaskPlan:
    """Plan with clingo, then prove the plan optimal for the problem (or find a better one)
    with the exact search, within ``proof_nodes`` steps (None: as many as it takes; 0: no
    proof, so ``optimal`` stays False). ``time_limit`` covers generating the candidate trips,
    grounding, solving and the proof. ``on_plan`` sees every improving plan
    as soon as it is found. The encoding (a path or a shipped name) must answer with first/1
    and times/2, as ``planners/asp/task.lp`` does, or stop by stop, as ``task_steps.lp`` does
    (:func:`decode_steps`); either answer becomes a :class:`TaskPlan`."""
    deadline = Deadline(time_limit)
    problem = task_facts(instance, deadline)
    vocabulary = encoding_vocabulary(encoding)
    if vocabulary is None:
        raise PlannerError(
            f"{encoding}: the encoding shows neither first/1 and times/2 (as task.lp) nor "
            "visit/3 and take/4 (as task_steps.lp), so its answer is no plan; run it with "
            "solve_task to see its atoms",
            code="planner_error",
        )

    def decoded(symbols: Sequence[clingo.Symbol]) -> TaskPlan:
        if vocabulary == "steps":
            return decode_steps(instance, symbols)
        return decode(problem, symbols)

    def improved(model: AspModel) -> None:
        if on_plan is not None:
            on_plan(_with_model(decoded(model.symbols), model))

    result = solve_task(
        problem, encoding, None, improved if on_plan else None, arguments, deadline=deadline
    )
    best = result.best
    if best is None:
        raise _no_plan(problem, result.statistics, time_limit)
    plan = _with_model(decoded(best.symbols), best, result.statistics)
    plan = replace(plan, improvements=tuple((m.cost, m.seconds) for m in result.models))
    return prove_optimal(instance, plan, deadline, proof_nodes, on_plan)


def prove_optimal(
    instance: TaskInstance,
    plan: TaskPlan,
    deadline: Deadline | None = None,
    proof_nodes: int | None = DEFAULT_PROOF_NODES,
    on_plan: Callable[[TaskPlan], None] | None = None,
) -> TaskPlan:
    """``plan`` marked optimal if the exact search proves nothing beats it within
    ``proof_nodes`` steps and the deadline's time, or the better plan the search finds
    (optimal when the search finished); never a claim the search did not prove. A plan the
    checker refuses is not a bound, so the search then starts from nothing."""
    # The search builds plans with this module's plan_from_stops, so it is imported here.
    from atlantis.deliberative.plan_checker import check_plan
    from atlantis.deliberative.task_search import exact_search

    plan = replace(plan, optimal=False)
    remaining = deadline.remaining() if deadline is not None else None
    stopped = plan.statistics.stopped if plan.statistics is not None else None
    if stopped is not None or proof_nodes == 0 or (remaining is not None and remaining <= 0):
        return plan
    known = plan if not check_plan(instance, plan) else None
    found = exact_search(instance, known=known, time_limit=remaining, node_limit=proof_nodes)
    if found.interrupted and plan.statistics is not None:
        plan = replace(plan, statistics=replace(plan.statistics, stopped="interrupted"))
    if found.plan is None:
        return replace(plan, optimal=found.complete)
    assert found.cost is not None
    better = replace(
        found.plan,
        cost=found.cost,
        optimal=found.complete,
        seconds=plan.seconds + found.seconds,
        statistics=plan.statistics,
        improvements=(*plan.improvements, (found.cost, plan.seconds + found.seconds)),
    )
    if on_plan is not None:
        on_plan(better)
    return better


def _no_plan(
    problem: TaskProblem, statistics: SolveStatistics, time_limit: float | None
) -> PlannerError:
    """Why there is no plan, in the words that fit: the fuel only where it is the reason."""
    instance = problem.instance
    if statistics.stopped == "interrupted":
        return PlannerError(f"{instance.name}: interrupted before any plan", code="interrupted")
    if statistics.result != "unsatisfiable":
        return PlannerError(
            f"{instance.name}: no plan found within the time limit of {time_limit} s",
            code="time_limit",
        )
    if not any(t.kind == "first" for t in problem.trips.trips):
        return PlannerError(
            f"{instance.name}: no plan: the robot cannot reach the home base with the "
            f"{instance.fuel} s of fuel it has",
            code="no_fuel",
        )
    return PlannerError(
        f"{instance.name}: no plan: the encoding has no answer set for this instance "
        "(unsatisfiable)",
        code="unsatisfiable",
    )


def rocks_term(rocks: Sequence[tuple[str, int]]) -> str:
    """The rocks of a stop as one symbol (facts are flat): ``none`` or ``o1*2+o3*1``.

    >>> rocks_term([("o1", 2), ("o3", 1)]), rocks_term([])
    ('o1*2+o3*1', 'none')
    """
    return "+".join(f"{o}*{n}" for o, n in rocks) if rocks else "none"


def parse_rocks(term: str) -> tuple[tuple[str, int], ...]:
    """The (order, count) pairs of a :func:`rocks_term` symbol.

    >>> parse_rocks("o1*2+o3*1")
    (('o1', 2), ('o3', 1))
    """
    if term == "none":
        return ()
    out = []
    for part in term.split("+"):
        order, _, count = part.rpartition("*")
        out.append((order, int(count)))
    return tuple(out)


def _with_model(
    plan: TaskPlan, model: AspModel, statistics: SolveStatistics | None = None
) -> TaskPlan:
    return replace(
        plan,
        cost=model.cost,
        optimal=False,  # a proof for the problem comes from prove_optimal alone
        model_optimal=model.optimality_proven,
        seconds=model.seconds,
        statistics=statistics,
    )


# ------------------------------------------------------------------------ multi-shot replanning


_RouteKey = tuple[str, frozenset[str], frozenset[str]]

HOOKS = 3
"""World generations (orders arriving) a situation's sums are ground ready for: beyond them the
situation is ground afresh (the world is not)."""

ORDER_SLOTS = 1
"""Order slots ground with the world: trips that carry an arriving order's rocks alone, from
any quarry to any destination, switched on for the order's colour and destination, so that
its first plan needs no grounding (the generation of its own trips follows)."""

SLOT_LOADS = 3
"""An order slot holds an order of at most this many storages of rocks (a larger one gets no
quick first plan, only its generation)."""

SLOT_CONFLICTS = 100
"""How long an arriving order's plans in its order slot may improve on the first one (clingo
optimising in the slot's pre-ground trips, for this many conflicts) before its own trips are
ground."""

SPARE_PARTS = 3
"""Parts an order may add to a class (of one colour, size and destination) before replanning
grounds the world afresh: a class's count of parts is an external up to this many more."""

_SPARE = Part("spare", "spare", "spare", 0, HOME)
"""A stand-in for a part a class has had and has no longer: trips are made for it all the
same, so that the class growing again grounds nothing twice."""

_NO_ROUTE = TripRoute(FIRST, frozenset(), frozenset(), (), 0, 0)
"""A stand-in route for loads whose route is not known yet (by way of a martian)."""


def _world_key(instance: TaskInstance) -> tuple[object, ...]:
    """What the ground trips depend on: everything but where the robot is, its fuel, the
    martians, how many rocks the quarries have left and the orders (an order's change grounds
    a world generation of the trips it adds, :meth:`IncrementalTaskPlanner._grow`)."""
    return (
        instance.storage,
        instance.fuel_capacity,
        instance.home,
        tuple((q.name, q.colour, q.position) for q in instance.quarries),
        instance.sites,
        tuple(sorted(instance.aboard.items())),
        instance.speed,
        instance.detour,
        instance.durations,
        tuple(sorted(t for t in instance.travel.items() if FIRST not in t[0])),
    )


def _situation_key(instance: TaskInstance) -> tuple[object, ...]:
    """What the first trips straight from the robot depend on besides the world and the fuel
    (a trip's route and the fuel it needs do not depend on the fuel there is, so lower fuel
    only rules trips out); trips by way of a martian are parts of their own. Travel estimates
    from where the robot is belong here, not to the world: only first trips leave from there,
    and a mission's situation revises them every few metres (its way home over the boulders)."""
    start = tuple(sorted(t for t in instance.travel.items() if FIRST in t[0]))
    return (instance.position, at_home_full(instance), start)


@dataclass
class IncrementalTaskPlanner:
    """The task planner for replanning as multi-shot solving (``planners/asp/task_replan.lp``):
    the home trips are generated and grounded once; a replan after the robot moved or a martian
    moved grounds only the new situation's first trips (every one a full tank allows, so that
    fuel only switches them on and off), and one after a quarry ran short or the fuel fell only
    reassigns external atoms; a situation seen before is switched back on, and at home with a
    full tank the situation of a lower tank is ground with the world. An arriving order is
    first planned in a pre-ground order slot (externals only; that plan goes to ``on_plan``),
    then grounds a *world generation*: only the trips that carry more parts of some class than
    were ground before (``generations`` counts them); the situation's sums over every trip are
    hooked for the generations to come, so they are not ground again. A class beyond its spare
    parts, a change to the rocks aboard, the places or the storage (or a quarry gaining rocks)
    builds the planner afresh (``regrounds`` counts it). Its optimum is :func:`plan_tasks`'s on
    the same instance."""

    instance: TaskInstance
    arguments: Sequence[str] = REPLAN_ARGUMENTS
    regrounds: int = 0
    situations: int = 0
    generations: int = 0

    def __post_init__(self) -> None:
        self._build(self.instance)

    def _build(self, instance: TaskInstance) -> None:
        self._world = _world_key(instance)
        self._world_legs = world_legs(instance)
        self._stock = {q.name: q.rocks for q in instance.quarries}
        self._names: dict[tuple[str, int, str], str] = {}
        self._classes: list[PartClass] = []
        self._ground_parts: dict[str, int] = {}  # parts per class the trips were made for
        self._home: list[Trip] = []
        self._uses: list[tuple[dict[str, int], dict[str, int]]] = []  # classes, quarries
        self._most: list[int] = []  # how often each home trip's chain lets it be made
        self._home_routes: tuple[object, dict[_RouteKey, TripRoute]] = (None, {})
        self._first_routes: dict[tuple[object, ...], dict[_RouteKey, TripRoute]] = {}
        self._gen = -1
        self._limits: dict[str, int] = {}  # a class's limit: it has fewer parts
        self._horizon: dict[int, int] = {}  # the last generation a situation's sums hook
        self._born: dict[int, int] = {}  # the generation a situation was ground in
        self._unhooked: dict[int, set[str]] = {}  # its quarries with no hooks (plentiful)
        # every situation ground in this generation (its part's number and first trips)
        self._parts: dict[tuple[object, ...], tuple[int, list[Trip]]] = {}
        self._next_part = 0
        self._part = 0
        self._first: list[Trip] = []
        self._firsts: dict[int, list[Trip]] = {}
        self._situation: tuple[object, ...] | None = None
        # the assumed externals (by literal: hashing a clingo symbol calls into clingo) as
        # signed literals, and the freed ones
        self._assigned: dict[int, int] = {}
        self._freed: set[int] = set()
        self._bit_literals: dict[tuple[int, int], tuple[int, list[int]]] = {}
        self._counted_literals: dict[tuple[str, str], list[int]] = {}
        self._literals: dict[clingo.Symbol, int] = {}
        self._usable: dict[int, list[int]] = {}
        self._aboard = sum(instance.aboard.values())
        self._kept = _kept_load(instance)
        self._aboard_sites = frozenset(
            instance.order(o).destination
            for o, n in instance.aboard.items()
            if n > 0 and instance.order(o).destination != HOME
        )
        # the loads of first trips by way of a martian, whatever the martian; a route set's
        # number names its quarries and sites
        self._via: list[tuple[tuple[PartClass, str, int], ...]] = []
        self._via_route: list[int] = []
        self._route_sets: dict[tuple[frozenset[str], frozenset[str]], int] = {}
        self._slots = max(1, len(instance.martians))
        # the routes by way of each martian where it is (by what they depend on), and those
        # each slot's externals spell now
        self._martian_routes: dict[tuple[object, ...], dict[int, TripRoute]] = {}
        self._routes_now: dict[int, dict[int, TripRoute]] = {}
        self._spelled: dict[int, tuple[int, dict[int, TripRoute]]] = {}
        self._cost_bits = _cost_bits(instance)
        lines = [f"storage({instance.storage})."]
        lines += [f"quarry({q.name},{q.colour},{q.rocks})." for q in instance.quarries]
        lines.append(f"vslot(1..{self._slots}).")
        top = self._cost_bits - 1
        lines += [f"mbw({b},{1 << b if b < top else -(1 << b)})." for b in range(top + 1)]
        if self._aboard:
            lines.append(f"vdelivers_aboard({self._aboard}).")
        self._ctl = clingo.Control([*self.arguments], logger=lambda _code, _message: None)
        self._ctl.load(str(encoding_path("task_replan")))
        self._ctl.add("base", [], "\n".join(lines))
        self._ctl.ground([("base", [])])
        self.instance = instance
        self._slot_trips: list[tuple[int, str, str, Trip]] = []  # slot, quarry, site, trip
        self._slot_order: dict[int, PartClass] = {}  # the order each slot carries now
        self._sopen: dict[tuple[int, str, str], int] = {}  # sopen/3's literals
        self._grow(instance)

    def _slot_facts(self, instance: TaskInstance) -> list[str]:
        """The order slots' trips: for each slot, quarry, destination and load, the trip from
        home carrying that many of the slot's rocks alone (the slot's class, its rocks parts
        of one), usable while the slot is open for the quarry and destination (sopen/3)."""
        wide = replace(
            instance,
            orders=tuple(
                Order(f"slot_{q.name}_{d}", q.colour, 1, d)
                for q in instance.quarries
                for d in (HOME, *(x.name for x in instance.sites))
            ),
            martians=(),
        )
        try:
            routes = {
                (r.quarries, r.sites): r
                for r in trip_routes(wide, origins=frozenset({HOME}))
                if len(r.quarries) == 1 and len(r.sites) <= 1
            }
        except PlannerError:
            return []  # too many places for the route search: no slots, generations only
        most = instance.storage * SLOT_LOADS
        lines = []
        for slot in range(1, ORDER_SLOTS + 1):
            name = f"slot{slot}"
            self._limits[name] = most + 1
            lines.append(f"klim(0,{name},{most + 1}).")
            empty = PartClass(name, "", 1, HOME, ())
            for q in instance.quarries:
                for d in (HOME, *(x.name for x in instance.sites)):
                    route = routes.get((frozenset({q.name}), frozenset({d}) - {HOME}))
                    if route is None or route.fuel_needed > instance.fuel_capacity:
                        continue
                    for c in range(1, instance.storage + 1):
                        t = Trip("home", ((empty, q.name, c),), route)
                        i = len(self._slot_trips) + 1
                        self._slot_trips.append((slot, q.name, d, t))
                        lines += [
                            f"trip(s{i},home,{route.duration},{c}).",
                            f"carries(s{i},{name},{c}).",
                            f"takes(s{i},{q.name},{c}).",
                            f"strip(s{i},{slot},{q.name},{d}).",
                            f"hmore(0,s{i},1,{SLOT_LOADS if c == instance.storage else 1}).",
                        ]
        return lines

    def _classes_of(self, instance: TaskInstance) -> list[PartClass]:
        """The instance's part classes under names that stay while the world does (a class
        new to it is named after the last), every class ever seen listed, perhaps empty."""
        groups: dict[tuple[str, int, str], list[Part]] = {}
        for p in order_parts(instance):
            groups.setdefault((p.colour, p.count, p.destination), []).append(p)
        for key in sorted(groups):
            self._names.setdefault(key, f"k{len(self._names) + 1}")
        return [
            PartClass(name, colour, count, dest, tuple(groups.get((colour, count, dest), ())))
            for (colour, count, dest), name in self._names.items()
        ]

    def _routes_of(self, instance: TaskInstance) -> dict[_RouteKey, TripRoute]:
        """The home trips' routes over the places in use (found again only when those change:
        an order of a colour or for a site not wanted before)."""
        quarries, sites = relevant_places(instance)
        places = (tuple(quarries), tuple(sites))
        if self._home_routes[0] != places:
            routes = trip_routes(instance, origins=frozenset({HOME}))
            self._home_routes = (places, {(r.origin, r.quarries, r.sites): r for r in routes})
        return self._home_routes[1]

    def _grow(self, instance: TaskInstance) -> None:
        """Ground world generation g: the home trips and loads by way of a martian that carry
        more parts of some class than the trips so far were made for (every one in the
        first generation), the longer chains of trips that may now be made more often, and
        every class's parts now; then switch generation g on and the last one off."""
        classes = self._classes_of(instance)
        before = dict(self._ground_parts)
        grown = dict(before)
        for k in classes:
            grown[k.name] = max(grown.get(k.name, 0), len(k.parts))
        g = self._gen + 1
        # Trips are made for the most parts a class has had: a class that shrank keeps its
        # trips, and one that grows again beyond that gets only the trips it had not.
        widest = [replace(k, parts=tuple(_SPARE for _ in range(grown[k.name]))) for k in classes]
        first_home = len(self._home)
        self._home += grown_trips(
            instance,
            widest,
            before,
            self._routes_of(instance),
            "home",
            HOME,
            instance.storage,
            instance.fuel_capacity,
        )
        lines = []
        known = set(self._limits)  # the classes the hooks of this generation speak of
        for k in classes:
            if k.name not in self._limits:
                # parts(K,N) for N below the limit: an order may add SPARE_PARTS parts to the
                # class before the world is ground again
                self._limits[k.name] = len(k.parts) + SPARE_PARTS + 1
                lines.append(f"klim({g},{k.name},{self._limits[k.name]}).")
        adds: dict[str, int] = {}  # what the new chain links carry, at most, of each class
        takes: dict[str, int] = {}  # and take from each quarry
        for i, t in enumerate(self._home, 1):
            if i > first_home:
                self._uses.append((t.class_use(), t.quarry_use()))
            uses, quarry_use = self._uses[i - 1]
            most = min(grown[k] // n for k, n in uses.items())
            if i > first_home:
                lines.append(f"trip(h{i},home,{t.route.duration},{t.load}).")
                lines += [f"carries(h{i},{k},{n})." for k, n in sorted(uses.items())]
                lines += [f"takes(h{i},{q},{n})." for q, n in sorted(quarry_use.items())]
                self._most.append(0)
            if most > self._most[i - 1]:
                lines.append(f"hmore({g},h{i},{self._most[i - 1] + 1},{most}).")
                links = most - self._most[i - 1]
                for c, n in uses.items():
                    adds[c] = adds.get(c, 0) + n * links
                for q, n in quarry_use.items():
                    takes[q] = takes.get(q, 0) + n * links
                self._most[i - 1] = most
        if g:
            lines += [
                f"hkc({g},{k},{min(n, self._limits[k])})."
                for k, n in sorted(adds.items())
                if k in known
            ]
            lines += [
                f"htc({g},{q},{min(n, self._stock[q] + 1)})." for q, n in sorted(takes.items())
            ]
        items = [
            (k, q.name)
            for k in widest
            for q in instance.quarries
            if q.colour == k.colour and q.rocks >= k.count
        ]
        room = instance.storage - self._aboard
        self._via_from = len(self._via)
        sets_before = len(self._route_sets)
        for loads in grown_loads(items, room, before, with_empty=g == 0):
            if len(self._via) >= MAX_LOADS:
                raise PlannerError(
                    f"{instance.name}: more than {MAX_LOADS} ways to load a trip; the instance "
                    "is too large for the candidate trips",
                    code="instance_too_large",
                )
            i = len(self._via) + 1
            self._via.append(loads)
            quarries = frozenset(q for _, q, _ in loads)
            sites = self._aboard_sites | {k.destination for k, _, _ in loads}
            sites -= {HOME}
            r = self._route_sets.get((quarries, frozenset(sites)))
            if r is None:
                r = self._route_sets[(quarries, frozenset(sites))] = len(self._route_sets)
                lines.append(f"rset({g},r{r}).")
            self._via_route.append(r)
            trip = Trip("first", loads, _NO_ROUTE)
            lines.append(f"vtrip(v{i},{trip.load}).")
            lines.append(f"vroute(v{i},r{r}).")
            if g:
                lines.append(f"vbatch({g},v{i}).")
            lines += [f"vcarries(v{i},{c},{n})." for c, n in sorted(trip.class_use().items())]
            lines += [f"vtakes(v{i},{q},{n})." for q, n in sorted(trip.quarry_use().items())]
        parts = [(f"world_{g}", []), ("homes", [clingo.Number(g)])]
        if g == 0:
            lines += self._slot_facts(instance)
            parts.append(("slots", []))
        self._ctl.add(f"world_{g}", [], "\n".join(lines))
        self._ctl.ground(parts)
        for slot, q, d, _ in self._slot_trips if g == 0 else ():
            # looked up once, here: an arriving order sets them before its first plan
            literal = self._literal(_sopen(slot, q, d))
            self._sopen[(slot, q, d)] = literal
            self._set(literal, False)
        for slot in range(1, self._slots + 1):
            # freed now, while the world is ground, so that a martian's first sight only
            # assumes them; nothing is assumed of them while no martian is in the slot
            for r in range(sets_before, len(self._route_sets)):
                ok, bits = self._route_set_literals(slot, r)
                for literal in (ok, *bits):
                    self._free(literal)
        if g:
            self.generations += 1
        self._gen = g
        self._classes = classes
        self._widest = widest
        self._ground_parts = grown
        self._grown_from = before

    def _first_trips(
        self, instance: TaskInstance, before: dict[str, int], with_empty: bool
    ) -> list[Trip]:
        """The situation's first trips that a full tank allows and that carry more parts of
        some class than ``before`` counts (with the trip that goes straight home, and the one
        that keeps the rocks aboard, when ``with_empty``); at home with a full tank the first
        trip is no trip."""
        if at_home_full(instance) and not with_empty:
            return []  # the first trip is no trip, whatever the orders
        quarries, sites = relevant_places(instance)
        key = (_situation_key(instance), tuple(quarries), tuple(sites))
        routes = self._first_routes.get(key)
        if routes is None:
            plain = replace(instance, martians=())  # trips by way of martians: part martian
            routes = self._first_routes[key] = {
                (r.origin, r.quarries, r.sites): r
                for r in trip_routes(plain, origins=frozenset({FIRST}))
            }
        trips = grown_trips(
            instance,
            self._widest,
            before,
            routes,
            "first",
            FIRST,
            instance.storage - self._aboard,
            instance.fuel_capacity,
            also_sites=self._aboard_sites,
            with_empty=with_empty,
        )
        if at_home_full(instance):
            return [t for t in trips if not t.loads]
        if with_empty and self._aboard and self._aboard_sites:
            home_only = routes.get((FIRST, frozenset(), frozenset()))
            if home_only is not None and home_only.fuel_needed <= instance.fuel_capacity:
                trips.append(Trip("first", (), home_only))
        return trips

    def _first_facts(self, k: int, trips: list[Trip], start: int, fresh: int) -> list[str]:
        """Situation k's first trips as facts, named f<k>_<start + 1>...; ``fresh``: the
        world generation that adds them (fnew/3), or -1 for the situation's own."""
        lines = []
        for i, t in enumerate(trips, start + 1):
            name = f"f{k}_{i}"
            if fresh >= 0:
                lines.append(f"fnew({k},{fresh},{name}).")
            lines.append(f"ftrip({k},{name},first,{t.route.duration},{t.load}).")
            lines += [f"fcarries({k},{name},{c},{n})." for c, n in sorted(t.class_use().items())]
            lines += [f"ftakes({k},{name},{q},{n})." for q, n in sorted(t.quarry_use().items())]
            if t.route.photo_value:
                lines.append(f"fphoto({k},{name},{t.route.origin},{t.route.photo_value}).")
            if self._aboard:
                if _keeps_aboard(self.instance, t):
                    lines.append(f"fkeeps({k},{name}).")
                    if self._aboard - self._kept:
                        lines.append(f"fdelivers_aboard({k},{name},{self._aboard - self._kept}).")
                else:
                    lines.append(f"fdelivers_aboard({k},{name},{self._aboard}).")
        return lines

    def _usable_atoms(self, k: int, start: int, end: int) -> list[int]:
        literals = [
            self._literal(
                clingo.Function("usable", [clingo.Number(k), clingo.Function(f"f{k}_{i}")])
            )
            for i in range(start + 1, end + 1)
        ]
        for literal in literals:
            # as a full tank finds them, so that a replan assigns only what its fuel changes
            self._set(literal, True)
        return literals

    def _set_martians(self, instance: TaskInstance) -> None:
        """Put each martian where it is now into its slot of the current situation: for every
        route set, whether the fuel covers the route by way of it (mok/2) and that route's cost
        in bits (mbit/3), externals only; the slots with no martian off."""
        now: dict[int, dict[int, TripRoute]] = {}
        for j, m in enumerate(instance.martians[: self._slots], 1):
            key = (self._gen, self._part, m, instance.fuel, instance.position)
            routes = self._martian_routes.get(key)
            if routes is None:
                routes = self._martian_routes[key] = self._routes_by_way_of(instance, m.name)
            if routes:
                now[j] = routes
        for j in range(1, self._slots + 1):
            slot = clingo.Function("slot", [clingo.Number(self._part), clingo.Number(j)])
            self._assign(slot, j in now)
            spelled = (len(self._route_sets), now.get(j, {}))
            if self._spelled.get(j) != spelled:  # the martian moved, or route sets were added
                self._spell_costs(j, spelled[1])
                self._spelled[j] = spelled
        self._routes_now = now

    def _routes_by_way_of(self, instance: TaskInstance, martian: str) -> dict[int, TripRoute]:
        """The quickest route over each route set by way of the martian, where the fuel
        there is covers it (by the route set's number)."""
        routes: dict[int, TripRoute] = {}
        if instance.meeting(martian) is not None:
            by_way_of = frozenset({martian})
            for route in trip_routes(instance, origins=by_way_of, world=self._world_legs):
                r = self._route_sets.get((route.quarries, route.sites))
                if r is not None and route.fuel_needed <= instance.fuel:
                    routes[r] = route
        return routes

    def _spell_costs(self, slot: int, routes: dict[int, TripRoute]) -> None:
        """Slot ``slot``'s externals for ``routes``: a route set is usable (mok) if it has a
        route there, at the cost its bits (mbit) spell in two's complement. What nothing
        depends on is not assumed (a slot with no martian, an unusable set's bits), so the
        assumptions of a replan with no martian stay as they were."""
        for r in range(len(self._route_sets)):
            ok, bits = self._route_set_literals(slot, r)
            route = routes.get(r)
            if not routes:
                self._assigned.pop(ok, None)  # no martian in the slot: no trip by way of it
            else:
                self._set(ok, route is not None)
            if route is None:
                for bit in bits:
                    self._assigned.pop(bit, None)  # no route: its bits say nothing
                continue
            cost = route.duration - route.photo_value
            for b, bit in enumerate(bits):
                self._set(bit, bool(cost >> b & 1))  # a negative shifts in two's complement

    def _route_set_literals(self, slot: int, r: int) -> tuple[int, list[int]]:
        """The literals of the externals mok(slot,r) and mbit(slot,r,B), looked up once."""
        found = self._bit_literals.get((slot, r))
        if found is None:
            j, name = clingo.Number(slot), clingo.Function(f"r{r}")
            bits = [
                clingo.Function("mbit", [j, name, clingo.Number(b)]) for b in range(self._cost_bits)
            ]
            ok = self._literal(clingo.Function("mok", [j, name]))
            found = self._bit_literals[(slot, r)] = (ok, [self._literal(b) for b in bits])
        return found

    def _ground_situation(self, instance: TaskInstance) -> tuple[int, list[Trip]]:
        """Ground a situation's first trips as part ``situation(k)``, every first trip a full
        tank allows (the fuel there is switches them on, :meth:`_set_fuel`), with the sums
        over every trip, hooked for the next :data:`HOOKS` world generations, switched off."""
        firsts = self._first_trips(instance, {}, with_empty=True)
        self._next_part += 1
        k = self._next_part
        lines = [f"fkept_aboard({k},{self._kept}).", *self._first_facts(k, firsts, 0, -1)]
        self._horizon[k] = self._gen + HOOKS
        self._born[k] = self._gen
        lines += [f"hook({k},{b})." for b in range(self._gen + 1, self._horizon[k] + 1)]
        short = [q.name for q in instance.quarries if not _plentiful(instance, q.name)]
        self._unhooked[k] = {q.name for q in instance.quarries} - set(short)
        lines += [f"shook({k},{q})." for q in short]
        self._ctl.add(f"facts_{k}", [], "\n".join(lines))
        number = clingo.Number(k)
        self._ctl.ground([(f"facts_{k}", []), ("situation", [number])])
        self._assign(clingo.Function("now", [number]), False)
        for j in range(1, self._slots + 1):
            # freed with the grounding: freeing one later costs clingo a step's update
            self._assign(clingo.Function("slot", [number, clingo.Number(j)]), False)
        self._usable[k] = self._usable_atoms(k, 0, len(firsts))
        self._firsts[k] = firsts
        self._parts[_situation_key(instance)] = (k, firsts)
        return k, firsts

    def _extend_situation(self, instance: TaskInstance) -> None:
        """After a world generation grew, add to the current situation the first trips that
        carry the new parts and what they add to its sums (``firsts(k,g)``); the other
        situations ground so far are forgotten (their sums miss the new trips)."""
        k, g = self._part, self._gen
        old = self._firsts[k]
        new = self._first_trips(instance, self._grown_from, with_empty=False)
        lines = self._first_facts(k, new, len(old), g)
        # the most that one of the new first trips or loads carries of a class known before
        # (a plan has one first trip), for the hooks: fkc/4, ftc/4
        carry: dict[str, int] = {}
        take: dict[str, int] = {}
        loads = [t.loads for t in new] + self._via[self._via_from :]
        for load in loads:
            trip = Trip("first", load, _NO_ROUTE)
            for c, n in trip.class_use().items():
                carry[c] = max(carry.get(c, 0), n)
            for q, n in trip.quarry_use().items():
                take[q] = max(take.get(q, 0), n)
        lines += [
            f"fkc({k},{g},{c},{min(n, self._limits[c])})."
            for c, n in sorted(carry.items())
            if c in self._grown_from
        ]
        lines += [
            f"ftc({k},{g},{q},{min(n, self._stock[q] + 1)})." for q, n in sorted(take.items())
        ]
        self._ctl.add(f"facts_{k}_{g}", [], "\n".join(lines))
        number = [clingo.Number(k), clingo.Number(g)]
        self._ctl.ground([(f"facts_{k}_{g}", []), ("firsts", number)])
        firsts = old + new
        self._usable[k] += self._usable_atoms(k, len(old), len(firsts))
        self._firsts[k] = firsts
        self._first = firsts
        assert self._situation is not None
        self._parts = {self._situation: (k, firsts)}

    def _situate(self, instance: TaskInstance) -> None:
        """Switch to the situation's part, grounding it first if it is new, and the
        previous one off."""
        key = _situation_key(instance)
        found = self._parts.get(key)
        if found is not None and self._stale(found[0], instance):
            found = None
        k, firsts = found if found is not None else self._ground_situation(instance)
        if self._part:
            self._assign(clingo.Function("now", [clingo.Number(self._part)]), False)
        self._assign(clingo.Function("now", [clingo.Number(k)]), True)
        self.situations += 1
        self._part = k
        self._first = firsts
        self._situation = key

    def _assign(self, atom: clingo.Symbol, value: bool) -> None:
        """Set an external atom for the next solve. It is freed once and then given as an
        assumption of every solve: assigning an external makes clingo prepare the program
        again at the next solve (some 10 ms at 10 orders), an assumption does not."""
        self._set(self._literal(atom), value)

    def _set(self, literal: int, value: bool) -> None:
        """:meth:`_assign` by the external's literal (0: not ground, nothing to set)."""
        if literal:
            self._free(literal)
            self._assigned[literal] = literal if value else -literal

    def _free(self, literal: int) -> None:
        """Free an external once: its value is then the solver's choice unless assumed, so
        only an external that nothing depends on may be left unassumed."""
        if literal and literal not in self._freed:
            self._ctl.assign_external(literal, None)
            self._freed.add(literal)

    def _prepare(self) -> None:
        """Have clingo prepare the program after a grounding, ahead of the next replan: a
        solve under contradictory assumptions (an external true and false) does only that."""
        literal = self._literal(clingo.Function("now", [clingo.Number(self._part)]))
        if literal:
            self._ctl.solve(assumptions=[literal, -literal])

    def _assumptions(self) -> list[int]:
        """Every assumed external as its literal, negated where false."""
        return list(self._assigned.values())

    def _literal(self, atom: clingo.Symbol) -> int:
        """The external's program literal, looked up once: clingo's look-up by symbol costs
        more than the assignment itself."""
        literal = self._literals.get(atom)
        if literal is None:
            found = self._ctl.symbolic_atoms[atom]
            literal = self._literals[atom] = found.literal if found is not None else 0
        return literal

    def _set_fuel(self, instance: TaskInstance) -> None:
        """Switch on the current situation's first trips that the fuel there is covers."""
        for literal, t in zip(self._usable[self._part], self._first, strict=True):
            self._set(literal, t.route.fuel_needed <= instance.fuel)

    def _counted(self, name: str, key: str, most: int) -> list[int]:
        """The literals of the externals ``name(key, 0..most-1)``, looked up once: building
        clingo symbols anew on every replan was a third of a quick replan's setup."""
        literals = self._counted_literals.get((name, key))
        if literals is None or len(literals) != most:
            literals = [
                self._literal(clingo.Function(name, [clingo.Function(key), clingo.Number(n)]))
                for n in range(most)
            ]
            self._counted_literals[(name, key)] = literals
        return literals

    def _set_parts(self) -> None:
        """Every class's count of parts now (parts(K,N)), as externals."""
        counts = {k.name: len(k.parts) for k in self._classes}
        counts.update({k.name: len(k.parts) for k in self._slot_order.values()})
        for name, limit in self._limits.items():
            now = counts.get(name, 0)
            for n, literal in enumerate(self._counted("parts", name, limit)):
                self._set(literal, n == now)

    def _set_stock(self, instance: TaskInstance) -> None:
        """Every quarry's stock now (stock(Q,R)), as externals."""
        for q in instance.quarries:
            for r, literal in enumerate(self._counted("stock", q.name, self._stock[q.name] + 1)):
                self._set(literal, r == q.rocks)

    def _open_slots(self, instance: TaskInstance) -> bool:
        """Put the orders new in ``instance`` (beside the last instance's, which are all
        still there and unchanged) into order slots, opened for their colour's quarries and
        their destination; False (nothing opened) if they do not fit the slots."""
        old = set(self.instance.orders)
        new = [o for o in instance.orders if o not in old]
        kept = [o for o in instance.orders if o in old]
        fits = (
            bool(self._slot_trips)
            and 0 < len(new) <= ORDER_SLOTS
            and len(kept) == len(self.instance.orders)
            and all(o.count <= instance.storage * SLOT_LOADS for o in new)
        )
        if not fits:
            return False
        for slot, o in enumerate(new, 1):
            rocks = tuple(
                Part(f"{o.name}_r{i}", o.name, o.colour, 1, o.destination)
                for i in range(1, o.count + 1)
            )
            self._slot_order[slot] = PartClass(f"slot{slot}", o.colour, 1, o.destination, rocks)
        for slot, q, d, _ in self._slot_trips:
            order = self._slot_order.get(slot)
            colour = instance.quarry(q).colour
            wanted = order is not None and order.colour == colour and order.destination == d
            self._set(self._sopen[(slot, q, d)], wanted)
        return True

    def _close_slots(self) -> None:
        for slot, q, d, _ in self._slot_trips:
            if slot in self._slot_order:
                self._set(self._sopen[(slot, q, d)], False)
        self._slot_order = {}

    def _stale(self, k: int, instance: TaskInstance) -> bool:
        """Situation k's stock sums miss a later generation's takes from a quarry that was
        plentiful when it was ground (so it has no hooks) and is no longer."""
        return self._gen > self._born[k] and any(
            not _plentiful(instance, q) for q in self._unhooked[k]
        )

    def _set_externals(self, instance: TaskInstance) -> None:
        if self._part and self._stale(self._part, instance):
            self._parts = {}  # ground afresh, every trip in its sums
            self._situation = None
        if _situation_key(instance) != self._situation:
            self._situate(instance)
        self._set_stock(instance)
        self._set_parts()
        self._set_fuel(instance)
        self._set_martians(instance)

    def _decode(self, instance: TaskInstance, symbols: Sequence[clingo.Symbol]) -> TaskPlan:
        """The plan of an answer: its first trip, by way of a martian or not, and how often
        each home trip (an order slot's among them) is made."""
        # One pass over the atoms' text: each name or argument asked of a clingo symbol is a
        # call into clingo, and asking them came to half the decoding.
        k = self._part
        first: list[Trip] = []
        made: dict[str, int] = {}
        for s in symbols:
            name, _, rest = str(s).partition("(")
            args = rest[:-1].split(",")
            if name == "more":
                made[args[0]] = max(made.get(args[0], 0), int(args[1]))
            elif name == "first" and int(args[0]) == k:
                first.append(self._first[int(args[1].split("_")[1]) - 1])
            elif name == "via" and int(args[0]) == k:
                i = int(args[2][1:]) - 1
                route = self._routes_now[int(args[1])][self._via_route[i]]
                first.append(Trip("first", self._via[i], route))
        if len(first) != 1:
            raise PlannerError("the replanning answer names no single first trip")
        homes: list[Trip] = []
        for name, n in sorted(made.items()):
            if name[0] == "h":
                homes += [self._home[int(name[1:]) - 1]] * n
            else:
                slot, _, _, t = self._slot_trips[int(name[1:]) - 1]
                order = self._slot_order[slot]
                homes += [Trip("home", ((order, k_q, c),), t.route) for _, k_q, c in t.loads] * n
        classes = [*self._classes, *self._slot_order.values()]
        travel = leg_times(instance, self._world_legs)  # only the start's legs and martians'
        return _plan_of_choice(instance, classes, first[0], homes, travel)

    def _first_plan(
        self, instance: TaskInstance, on_plan: Callable[[TaskPlan], None] | None
    ) -> TaskPlan | None:
        """The plans with the order slots open: the first model at once, then each better
        one clingo finds within :data:`SLOT_CONFLICTS` (the first model alone often left the
        new order's rocks, and others, undelivered until the world generation was ground);
        all go to ``on_plan``. Returns the best."""
        best: list[TaskPlan] = []

        def improved(model: AspModel) -> None:
            plan = _with_model(self._decode(instance, model.symbols), model)
            best.append(plan)
            if on_plan is not None:
                on_plan(plan)

        # a count of conflicts rather than seconds, so that the same replan hands on the
        # same plans on a loaded machine
        solving = self._ctl.configuration.solve
        assert isinstance(solving, clingo.Configuration)
        solving.solve_limit = str(SLOT_CONFLICTS)
        try:
            solve(self._ctl, on_model=improved, assumptions=self._assumptions())
        finally:
            solving.solve_limit = "umax,umax"
        return best[-1] if best else None

    def replan(
        self,
        instance: TaskInstance | None = None,
        time_limit: float | None = None,
        on_plan: Callable[[TaskPlan], None] | None = None,
        proof_nodes: int | None = 0,
    ) -> TaskPlan:
        """Plan for ``instance`` (the last one if None), reusing what is ground; as
        :func:`plan_tasks`, the best plan found. ``model_optimal`` says clingo proved it
        optimal within the trip model; ``optimal`` (for the problem) only after the exact
        search, which a replan runs for ``proof_nodes`` steps (none by default, so that a
        replan stays quick). An arriving order is first planned in an order slot (its rocks
        on trips of their own, nothing ground: that plan goes to ``on_plan`` at once), then
        its own trips are ground and the search goes on to the optimum."""
        instance = instance or self.instance
        gains = any(q.rocks > self._stock.get(q.name, -1) for q in instance.quarries)
        # more martians than slots ground, or a martian worth more than the cost bits spell
        crowded = len(instance.martians) > self._slots or _cost_bits(instance) > self._cost_bits
        quick: TaskPlan | None = None
        if _world_key(instance) != self._world or gains or crowded:
            self._build(instance)
            self.regrounds += 1
        elif instance.orders != self.instance.orders:
            counts = {k.name: len(k.parts) for k in self._classes}
            if (
                on_plan is not None
                and _situation_key(instance) == self._situation
                and self._open_slots(instance)
            ):
                self._set_externals(instance)
                quick = self._first_plan(instance, on_plan)
                self._close_slots()
            classes = self._classes_of(instance)
            if any(len(k.parts) >= self._limits.get(k.name, 1 << 30) for k in classes):
                self._build(instance)  # a class beyond its limit: the world afresh
                self.regrounds += 1
            elif {k.name: len(k.parts) for k in classes} != counts:
                self.instance = instance
                self._grow(instance)
                here = _situation_key(instance) == self._situation
                if self._part and here and self._horizon[self._part] >= self._gen:
                    self._extend_situation(instance)
                else:
                    self._parts = {}  # ground afresh, with hooks for the generations to come
                    self._situation = None
            else:
                self._classes = classes  # the same parts, perhaps of orders named anew
        self.instance = instance
        self._set_externals(instance)

        def improved(model: AspModel) -> None:
            # after a quick plan from the slots, only what beats it
            if on_plan is not None and (quick is None or model.cost < quick.cost):
                on_plan(_with_model(self._decode(instance, model.symbols), model))

        result = solve(
            self._ctl,
            time_limit=time_limit,
            on_model=improved if on_plan else None,
            assumptions=self._assumptions(),
        )
        best = result.best
        if best is None:
            raise PlannerError(
                f"{instance.name}: no plan (replanning: {result.statistics.result})",
                code="unsatisfiable"
                if result.statistics.result == "unsatisfiable"
                else "time_limit",
            )
        plan = _with_model(self._decode(instance, best.symbols), best, result.statistics)
        plan = replace(plan, improvements=tuple((m.cost, m.seconds) for m in result.models))
        if quick is not None and quick.cost < plan.cost:
            # cut short before it beat the slot's plan, already handed on: keep that one
            plan = replace(quick, statistics=result.statistics, model_optimal=False)
        lower = replace(instance, fuel=instance.fuel_capacity - 1)
        if at_home_full(instance) and _situation_key(lower) not in self._parts:
            # A tank found lower than full at home is the replan to expect there: its first
            # trips are ground now, after this plan, so that replan grounds nothing.
            self._ground_situation(lower)
            self._prepare()
        return prove_optimal(instance, plan, None, proof_nodes, on_plan)


def _cost_bits(instance: TaskInstance) -> int:
    """Bits that spell, in two's complement, the cost of any trip by way of a martian: its
    seconds (at most a full tank and the refuelling) less the photograph's worth."""
    most = max(
        max(instance.fuel_capacity, instance.fuel) + instance.durations.refuel,
        *(m.value for m in instance.martians),
        1,
    )
    return most.bit_length() + 1


def _plentiful(instance: TaskInstance, quarry: str) -> bool:
    """The quarry has rocks enough for every rock of its colour still wanted: no plan can take
    it below zero."""
    q = instance.quarry(quarry)
    wanted = sum(instance.still_needed(o) for o in instance.orders if o.colour == q.colour)
    return q.rocks >= wanted


def _sopen(slot: int, quarry: str, destination: str) -> clingo.Symbol:
    """Order slot ``slot`` open for rocks from ``quarry`` to ``destination``."""
    return clingo.Function(
        "sopen", [clingo.Number(slot), clingo.Function(quarry), clingo.Function(destination)]
    )
