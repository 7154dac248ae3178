"""The task and corridor planners as deliberative processes (Gat 1991, 2.3 and 5.4).

The fact database sits beneath the sequencer and the deliberative layer: a planner process reads
the situation from it when it starts and posts every better plan into it as it finds one, so the
best plan so far is always there for the sequencer's conditions. Both factories here ground
their encoding and return a :class:`~atlantis.deliberative.clingo_process.ClingoComputation`
(its work unit is clingo's choices, hence deterministic). A mission registers one with::

    [[deliberative.process]]
    name = "task-planner"
    factory = "atlantis.deliberative.planner_processes:task_planner"
    seconds_per_unit = 0.01
    startup = 0.5

and a schema starts it with ``(start-process task-planner [limit])``, ``limit`` an optional
cap on the choices (the search then ends with its best plan, unproven).

The task planner (``task_planner``) reads (positions in metres, times and fuel in whole
seconds; names are planner names, ``a-z``, ``0-9`` and ``_``):

- required, exactly one each: ``(robot-at ?x ?y)``, ``(fuel ?seconds)``,
  ``(fuel-capacity ?seconds)``, ``(storage-capacity ?rocks)``, ``(home ?x ?y)``;
- any number: ``(quarry ?name ?colour ?rocks ?x ?y)``, ``(site ?name ?x ?y)``,
  ``(order ?name ?colour ?count ?destination)`` (``home`` or a site), ``(aboard ?order ?count)``
  (rocks already carried for an order), ``(martian ?name ?x ?y ?vx ?vy ?value)``,
  ``(travel ?from ?to ?seconds)`` (the navigation layer's estimate; places are ``start``,
  ``home``, quarries and sites; either direction);
- optional, at most one each: ``(robot-speed ?metres-per-second)`` (default 0.1),
  ``(detour-factor ?f)`` (1.3), ``(duration ?action ?seconds)`` for ``collect`` (30),
  ``deliver`` (20), ``refuel`` (60) and ``photograph`` (10).

It posts, for every improving model, after retracting the previous plan's facts:

- ``(plan-next ?place ?action ?rocks)``: where to go next and what to do there;
- ``(plan-cost ?delivered ?seconds ?photo-value)``;
- ``(plan-step ?trip ?stop ?place ?action ?rocks ?arrive)`` for every stop of the plan;

and at the end of a search that was not stopped ``(plan-done)``, with ``(plan-model-optimal)``
when clingo proved the last plan optimal within the trip model: a proof for ``task.lp``'s
narrower model, not for the problem, so this process never posts ``(plan-optimal)``, which
:func:`~atlantis.deliberative.task_planner.plan_tasks` keeps for the exact search's proof.
``?rocks`` is one symbol, since facts are flat: ``none``,
or ``order*count`` terms joined by ``+`` (``o1*2+o3*1``: two rocks of o1 and one of o3);
:func:`atlantis.deliberative.task_planner.parse_rocks` reads it back.

The replanning task planner (``replanning_task_planner()``, a mission's ``task-planner``
builder with ``incremental = true``) reads the same facts at each start and replans with one
:class:`~atlantis.deliberative.task_planner.IncrementalTaskPlanner` kept across starts
(multi-shot solving: the world is ground once, a new situation adds a ``#program`` part,
stock and fuel are ``#external`` atoms). When an order has arrived since the last start, the
first plan of its pre-ground order slot (``on_plan``) is posted at once; the proven optimum is
posted after as many units as clingo made choices, with what a sequencer needs to carry out
the next stop:
``(plan-made ?time)`` (the situation's time), ``(plan-next-at ?x ?y)`` (where the next stop
is; for a martian, where the plan meets it), ``(plan-next-eta ?time)`` (when the plan arrives
there), ``(plan-next-part ?order ?rocks)`` for each order the stop serves,
``(plan-next-load ?rocks)`` (their sum), and
``(plan-replan ?k ?regrounds)`` (its count of replans, and how many of them grounded the world
afresh).

The corridor planner (``corridor_planner``) reads (metres):

- required: ``(robot-at ?x ?y)`` (the start), ``(route-goal ?x ?y)``;
- any number: ``(boulder ?name ?x ?y ?radius)``,
  ``(corridor ?name ?left ?right ?entry-x ?entry-y ?exit-x ?exit-y)`` (``?left``/``?right``
  the boulders on either hand driving from entry to exit), ``(transition ?from ?from-end ?to
  ?to-end ?metres)`` (ends ``entry`` or ``exit``);
- optional, at most one each: ``(unknown-penalty ?f)`` (1.5), ``(clearance ?metres)`` (0.0);

and posts for every improving route, after retracting the previous one's,
``(corridor-route ?i ?corridor ?direction)``, ``(spin ?boulder ?direction)`` and
``(corridor-route-cost ?centimetres)`` (the facts of ``corridor_planner.plan_facts``), then
``(corridor-route-done)`` and, when proven, ``(corridor-route-optimal)``.

A missing or malformed input fact makes the factory raise a :class:`PlannerError` naming it, so
the process fails at once with that reason (``could not start: PlannerError: no (fuel
?seconds) fact ...``), in the transcript like any failure.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Protocol

import clingo

from atlantis.deliberative.asp import PlannerError, encoding_path, load_control
from atlantis.deliberative.clingo_process import ClingoComputation, Facts
from atlantis.deliberative.corridor_planner import corridor_facts, decode_route, route_facts
from atlantis.deliberative.corridors import (
    Boulder,
    Corridor,
    CorridorInstance,
    CorridorMap,
    End,
    Transition,
    side_of,
)
from atlantis.deliberative.layer import ProcessSpec
from atlantis.deliberative.process import Post, Progress, describe
from atlantis.deliberative.task_instance import (
    HOME,
    Durations,
    Martian,
    Order,
    Quarry,
    Site,
    TaskInstance,
)
from atlantis.deliberative.task_instance import TASK_FACT_PATTERNS as _TASK_FACTS
from atlantis.deliberative.task_planner import (
    DEFAULT_ARGUMENTS,
    IncrementalTaskPlanner,
    TaskPlan,
    decode,
    task_facts,
)
from atlantis.vocabulary import Value

__all__ = [
    "CORRIDOR_OUTPUT",
    "REPLAN_OUTPUT",
    "TASK_OUTPUT",
    "FactSource",
    "corridor_instance_facts",
    "corridor_instance_from_facts",
    "corridor_planner",
    "planner_registry",
    "replanning_task_planner",
    "task_instance_facts",
    "task_instance_from_facts",
    "task_planner",
]

TASK_OUTPUT = (
    "(plan-next ?_ ?_ ?_)",
    "(plan-cost ?_ ?_ ?_)",
    "(plan-step ?_ ?_ ?_ ?_ ?_ ?_)",
    "(plan-optimal)",
    "(plan-model-optimal)",
    "(plan-done)",
)
"""Retract patterns of everything the task planner posts: each new plan replaces the last."""

REPLAN_OUTPUT = (
    *TASK_OUTPUT,
    "(plan-made ?_)",
    "(plan-next-at ?_ ?_)",
    "(plan-next-eta ?_)",
    "(plan-next-part ?_ ?_)",
    "(plan-next-load ?_)",
    "(plan-replan ?_ ?_)",
)
"""Retract patterns of everything the replanning task planner posts."""

CORRIDOR_OUTPUT = (
    "(corridor-route ?_ ?_ ?_)",
    "(spin ?_ ?_)",
    "(corridor-route-cost ?_)",
    "(corridor-route-optimal)",
    "(corridor-route-done)",
)
"""Retract patterns of everything the corridor planner posts."""

# Names go into the ASP program as constants: anything else would be a syntax error there.
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class FactSource(Protocol):
    """What a factory needs of the fact database: ``atlantis.facts.FactBase.query``."""

    def query(self, query: str, now: float = 0.0) -> list[dict[str, object]]: ...


# ------------------------------------------------------------------------------ reading facts


class _Reader:
    """Reads input facts at ``now`` (stale facts do not count), with errors naming the fact."""

    def __init__(self, facts: FactSource, now: float, process: str) -> None:
        self.facts = facts
        self.now = now
        self.process = process

    def fail(self, message: str) -> PlannerError:
        return PlannerError(f"{self.process}: {message}")

    def all(self, pattern: str) -> list[dict[str, object]]:
        return self.facts.query(pattern, self.now)

    def optional(self, pattern: str) -> dict[str, object] | None:
        found = self.all(pattern)
        if len(found) > 1:
            raise self.fail(f"{len(found)} {pattern} facts; expected at most one")
        return found[0] if found else None

    def one(self, pattern: str, meaning: str) -> dict[str, object]:
        found = self.optional(pattern)
        if found is None:
            raise self.fail(f"no {pattern} fact ({meaning})")
        return found

    def number(self, value: object, pattern: str, var: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"{pattern}: ?{var} = {value!r} is not a number")
        if not math.isfinite(value):
            raise self.fail(f"{pattern}: ?{var} = {value!r} is not finite")
        return float(value)

    def whole(self, value: object, pattern: str, var: str) -> int:
        x = self.number(value, pattern, var)
        if x < 0 or x != math.floor(x):
            raise self.fail(f"{pattern}: ?{var} = {value!r} is not a whole number")
        return int(x)

    def name(self, value: object, pattern: str, var: str) -> str:
        if not isinstance(value, str) or not _NAME.match(value):
            raise self.fail(f"{pattern}: ?{var} = {value!r} is not a name (a-z, 0-9, _)")
        return value

    def point(self, row: dict[str, object], pattern: str, x: str, y: str) -> tuple[float, float]:
        return (self.number(row[x], pattern, x), self.number(row[y], pattern, y))


def task_instance_from_facts(
    facts: FactSource, now: float = 0.0, name: str = "facts"
) -> TaskInstance:
    """The task-planning problem the fact database describes (the vocabulary is in the module
    docstring). Raises :class:`PlannerError` naming a missing, duplicated or malformed fact."""
    r = _Reader(facts, now, "task planner")
    at = _TASK_FACTS["position"]
    position = r.point(r.one(at, "where the robot is"), at, "x", "y")
    pat = _TASK_FACTS["fuel"]
    # Fuel is whole seconds to the planner; a fractional reading is rounded down (safe side).
    fuel = math.floor(r.number(r.one(pat, "seconds of fuel left")["seconds"], pat, "seconds"))
    pat = _TASK_FACTS["fuel_capacity"]
    capacity = r.whole(r.one(pat, "a full tank, in seconds")["seconds"], pat, "seconds")
    if not 0 <= fuel <= capacity:
        raise r.fail(f"(fuel {fuel}) must be between 0 and (fuel-capacity {capacity})")
    pat = _TASK_FACTS["storage"]
    storage = r.whole(r.one(pat, "rocks the robot can carry")["rocks"], pat, "rocks")
    pat = _TASK_FACTS["home"]
    home = r.point(r.one(pat, "where the home base is"), pat, "x", "y")

    taken = {HOME, "start"}

    def fresh(value: object, pattern: str) -> str:
        n = r.name(value, pattern, "name")
        if n in taken:
            raise r.fail(f"{pattern}: the name {n} is taken")
        taken.add(n)
        return n

    quarries = []
    pat = _TASK_FACTS["quarries"]
    for row in r.all(pat):
        quarries.append(
            Quarry(
                fresh(row["name"], pat),
                r.name(row["colour"], pat, "colour"),
                r.whole(row["rocks"], pat, "rocks"),
                r.point(row, pat, "x", "y"),
            )
        )
    sites = []
    pat = _TASK_FACTS["sites"]
    for row in r.all(pat):
        sites.append(Site(fresh(row["name"], pat), r.point(row, pat, "x", "y")))
    destinations = {HOME} | {s.name for s in sites}
    orders = []
    pat = _TASK_FACTS["orders"]
    for row in r.all(pat):
        order = Order(
            fresh(row["name"], pat),
            r.name(row["colour"], pat, "colour"),
            r.whole(row["count"], pat, "count"),
            r.name(row["destination"], pat, "destination"),
        )
        if order.destination not in destinations:
            raise r.fail(
                f"(order {order.name} ...): destination {order.destination} is neither home "
                f"nor a (site ?name ?x ?y)"
            )
        if order.count < 1:
            raise r.fail(f"(order {order.name} ...): ?count must be at least 1")
        orders.append(order)
    martians = []
    pat = _TASK_FACTS["martians"]
    for row in r.all(pat):
        martians.append(
            Martian(
                fresh(row["name"], pat),
                r.point(row, pat, "x", "y"),
                r.point(row, pat, "vx", "vy"),
                r.whole(row["value"], pat, "value"),
            )
        )
    if not orders and not martians:
        raise r.fail("nothing to plan: no (order ?name ?colour ?count ?destination) fact")
    by_name = {o.name: o for o in orders}
    aboard: dict[str, int] = {}
    pat = _TASK_FACTS["aboard"]
    for row in r.all(pat):
        o = r.name(row["order"], pat, "order")
        if o not in by_name:
            raise r.fail(f"(aboard {o} ...) names no (order {o} ...)")
        aboard[o] = aboard.get(o, 0) + r.whole(row["count"], pat, "count")
        if aboard[o] > by_name[o].count:
            raise r.fail(f"(aboard {o} ...): more rocks aboard than the order wants")
    if sum(aboard.values()) > storage:
        raise r.fail("(aboard ...): more rocks aboard than the (storage-capacity ...)")
    travel: dict[tuple[str, str], int] = {}
    pat = _TASK_FACTS["travel"]
    for row in r.all(pat):
        a, b = r.name(row["from"], pat, "from"), r.name(row["to"], pat, "to")
        if a not in taken or b not in taken or a in {m.name for m in martians}:
            raise r.fail(f"(travel {a} {b} ...): no place named {a if a not in taken else b}")
        # A travel estimate may be fractional; the planner's seconds are whole, rounded up.
        travel[(a, b)] = math.ceil(r.number(row["seconds"], pat, "seconds") - 1e-9)
    pat = _TASK_FACTS["speed"]
    row_or_none = r.optional(pat)
    speed = 0.1 if row_or_none is None else r.number(row_or_none["mps"], pat, "mps")
    pat = _TASK_FACTS["detour"]
    row_or_none = r.optional(pat)
    detour = 1.3 if row_or_none is None else r.number(row_or_none["f"], pat, "f")
    if speed <= 0.0 or detour < 1.0:
        raise r.fail("(robot-speed ?mps) must be above 0 and (detour-factor ?f) at least 1")
    given: dict[str, int] = {}
    pat = _TASK_FACTS["durations"]
    for row in r.all(pat):
        action = r.name(row["action"], pat, "action")
        if action not in ("collect", "deliver", "refuel", "photograph"):
            raise r.fail(f"(duration {action} ...): not collect, deliver, refuel or photograph")
        if action in given:
            raise r.fail(f"two (duration {action} ?seconds) facts; expected at most one")
        given[action] = r.whole(row["seconds"], pat, "seconds")
    durations = Durations(**given)
    return TaskInstance(
        position=position,
        fuel=fuel,
        fuel_capacity=capacity,
        storage=storage,
        home=home,
        quarries=tuple(quarries),
        orders=tuple(orders),
        sites=tuple(sites),
        martians=tuple(martians),
        aboard=aboard,
        speed=speed,
        detour=detour,
        durations=durations,
        travel=travel,
        name=name,
    )


def corridor_instance_from_facts(facts: FactSource, now: float = 0.0) -> CorridorInstance:
    """The corridor-planning problem the fact database describes (the vocabulary is in the
    module docstring). Raises :class:`PlannerError` naming a missing or malformed fact."""
    r = _Reader(facts, now, "corridor planner")
    pat = "(robot-at ?x ?y)"
    start = r.point(r.one(pat, "where the route starts"), pat, "x", "y")
    pat = "(route-goal ?x ?y)"
    goal = r.point(r.one(pat, "where the route ends"), pat, "x", "y")
    boulders: dict[str, Boulder] = {}
    pat = "(boulder ?name ?x ?y ?radius)"
    for row in r.all(pat):
        b = r.name(row["name"], pat, "name")
        if b in boulders:
            raise r.fail(f"two (boulder {b} ...) facts")
        x, y = r.point(row, pat, "x", "y")
        radius = r.number(row["radius"], pat, "radius")
        if radius <= 0.0:
            raise r.fail(f"(boulder {b} ...): ?radius must be positive")
        boulders[b] = Boulder(b, x, y, radius)
    corridors: dict[str, Corridor] = {}
    pat = "(corridor ?name ?left ?right ?ex ?ey ?xx ?xy)"
    for row in r.all(pat):
        c = r.name(row["name"], pat, "name")
        if c in corridors:
            raise r.fail(f"two (corridor {c} ...) facts")
        left, right = r.name(row["left"], pat, "left"), r.name(row["right"], pat, "right")
        for b in (left, right):
            if b not in boulders:
                raise r.fail(f"(corridor {c} ...) names {b}, but there is no (boulder {b} ...)")
        corridor = Corridor(
            c, left, right, r.point(row, pat, "ex", "ey"), r.point(row, pat, "xx", "xy")
        )
        if corridor.length <= 0.0:
            raise r.fail(f"(corridor {c} ...): its entry and exit are the same point")
        if (
            side_of(corridor, boulders[left]) != "left"
            or side_of(corridor, boulders[right]) != "right"
        ):
            raise r.fail(
                f"(corridor {c} {left} {right} ...): {left} must be on the left of the way "
                f"from entry to exit and {right} on the right"
            )
        corridors[c] = corridor
    transitions = []
    pat = "(transition ?from ?from-end ?to ?to-end ?metres)"
    for row in r.all(pat):
        a, b = r.name(row["from"], pat, "from"), r.name(row["to"], pat, "to")
        for c in (a, b):
            if c not in corridors:
                raise r.fail(f"(transition {a} ... {b} ...) names no (corridor {c} ...)")
        ends: list[End] = []
        for var in ("from-end", "to-end"):
            end = row[var]
            if end not in ("entry", "exit"):
                raise r.fail(f"{pat}: ?{var} = {end!r} is neither entry nor exit")
            ends.append("entry" if end == "entry" else "exit")
        distance = r.number(row["metres"], pat, "metres")
        if distance < 0.0:
            raise r.fail(f"(transition {a} ... {b} ...): ?metres must not be negative")
        transitions.append(Transition(a, b, distance, ends[0], ends[1]))
    pat = "(unknown-penalty ?f)"
    row_or_none = r.optional(pat)
    penalty = 1.5 if row_or_none is None else r.number(row_or_none["f"], pat, "f")
    pat = "(clearance ?metres)"
    row_or_none = r.optional(pat)
    clearance = 0.0 if row_or_none is None else r.number(row_or_none["metres"], pat, "metres")
    if penalty < 1.0 or clearance < 0.0:
        raise r.fail("(unknown-penalty ?f) must be at least 1 and (clearance ?metres) not negative")
    return CorridorInstance(
        CorridorMap(tuple(boulders.values()), tuple(corridors.values()), tuple(transitions)),
        start,
        goal,
        penalty,
        clearance,
    )


def _n(x: float) -> str:
    # repr keeps every digit, so a fact read back gives the same float.
    return repr(float(x))


def task_instance_facts(instance: TaskInstance) -> list[str]:
    """An instance as the input facts :func:`task_instance_from_facts` reads back (for missions
    and tests; a robot's own layers assert them as they learn the situation)."""
    i = instance
    out = [
        f"(robot-at {_n(i.position[0])} {_n(i.position[1])})",
        f"(fuel {i.fuel})",
        f"(fuel-capacity {i.fuel_capacity})",
        f"(storage-capacity {i.storage})",
        f"(home {_n(i.home[0])} {_n(i.home[1])})",
        f"(robot-speed {_n(i.speed)})",
        f"(detour-factor {_n(i.detour)})",
    ]
    d = i.durations
    out += [
        f"(duration {a} {getattr(d, a)})" for a in ("collect", "deliver", "refuel", "photograph")
    ]
    out += [
        f"(quarry {q.name} {q.colour} {q.rocks} {_n(q.position[0])} {_n(q.position[1])})"
        for q in i.quarries
    ]
    out += [f"(site {s.name} {_n(s.position[0])} {_n(s.position[1])})" for s in i.sites]
    out += [f"(order {o.name} {o.colour} {o.count} {o.destination})" for o in i.orders]
    out += [f"(aboard {o} {n})" for o, n in i.aboard.items()]
    out += [
        f"(martian {m.name} {_n(m.position[0])} {_n(m.position[1])} "
        f"{_n(m.velocity[0])} {_n(m.velocity[1])} {m.value})"
        for m in i.martians
    ]
    out += [f"(travel {a} {b} {t})" for (a, b), t in i.travel.items()]
    return out


def corridor_instance_facts(instance: CorridorInstance) -> list[str]:
    """An instance as the input facts :func:`corridor_instance_from_facts` reads back."""
    m = instance.map
    out = [
        f"(robot-at {_n(instance.start[0])} {_n(instance.start[1])})",
        f"(route-goal {_n(instance.goal[0])} {_n(instance.goal[1])})",
        f"(unknown-penalty {_n(instance.unknown_penalty)})",
        f"(clearance {_n(instance.clearance)})",
    ]
    out += [f"(boulder {b.name} {_n(b.x)} {_n(b.y)} {_n(b.radius)})" for b in m.boulders]
    out += [
        f"(corridor {c.name} {c.left} {c.right} {_n(c.entry[0])} {_n(c.entry[1])} "
        f"{_n(c.exit[0])} {_n(c.exit[1])})"
        for c in m.corridors
    ]
    out += [
        f"(transition {t.origin} {t.origin_end} {t.target} {t.target_end} {_n(t.distance)})"
        for t in m.transitions
    ]
    return out


# ------------------------------------------------------------------------------ plan facts


# ------------------------------------------------------------------------------ factories


def _limit(args: tuple[Value, ...], process: str) -> int | None:
    """The optional first argument: a cap on the choices."""
    if not args:
        return None
    if len(args) > 1:
        raise PlannerError(
            f"{process}: expected at most one argument (a choice limit), got {len(args)}"
        )
    limit = args[0]
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 0:
        raise PlannerError(f"{process}: the choice limit must be a whole number, not {limit!r}")
    return limit


def _final(done: str, optimal_fact: str) -> Callable[[bool, int], Facts]:
    def final(optimal: bool, models: int) -> Facts:
        if models == 0:
            return [], []
        return ([done, optimal_fact] if optimal else [done]), []

    return final


def task_planner(args: tuple[Value, ...], facts: FactSource, now: float) -> ClingoComputation:
    """``(start-process task-planner [limit])``: plan the rock collection the fact database
    describes, posting every better plan (see the module docstring for the facts in and out)."""
    limit = _limit(args, "task planner")
    instance = task_instance_from_facts(facts, now)
    problem = task_facts(instance)
    ctl = load_control([encoding_path("task")], problem.facts, "<task facts>", DEFAULT_ARGUMENTS)

    def on_model(model: clingo.Model) -> Facts:
        plan = decode(problem, model.symbols(shown=True))
        return plan.facts(), TASK_OUTPUT

    final = _final("(plan-done)", "(plan-model-optimal)")
    return ClingoComputation(ctl, on_model, final, limit=limit)


def next_stop_facts(instance: TaskInstance, plan: TaskPlan, now: float) -> list[str]:
    """What a sequencer needs to carry out ``plan``'s next stop, made at ``now``: where it is,
    when the plan arrives, the orders it serves (see the module docstring)."""
    nxt = plan.next
    places = {q.name: q.position for q in instance.quarries}
    places.update({s.name: s.position for s in instance.sites})
    places[HOME] = instance.home
    martians = {m.name: m for m in instance.martians}
    if nxt.place in martians:
        m = martians[nxt.place]
        at = (
            m.position[0] + m.velocity[0] * nxt.arrive,
            m.position[1] + m.velocity[1] * nxt.arrive,
        )
    else:
        at = places[nxt.place]
    out = [
        f"(plan-made {_n(now)})",
        f"(plan-next-at {_n(at[0])} {_n(at[1])})",
        f"(plan-next-eta {_n(now + nxt.arrive)})",
    ]
    out += [f"(plan-next-part {o} {n})" for o, n in nxt.rocks]
    out.append(f"(plan-next-load {sum(n for _, n in nxt.rocks)})")
    return out


class ReplanComputation:
    """One replan as an engine: the solve runs at the first advance (clingo's multi-shot
    solving cannot be stepped), and its plan is posted once the budget has paid for the choices
    clingo made, so the simulated latency follows the search's size, deterministically. A
    first plan the planner found with nothing to ground (an arriving order's, from the order
    slot) is posted at once, for one unit, so the sequencer has it while the search goes on."""

    unit = "choices"

    def __init__(
        self,
        planner: Callable[[], tuple[TaskPlan, list[str]]]
        | Callable[[], tuple[TaskPlan, list[str], list[str] | None]],
        limit: int | None,
    ) -> None:
        self._planner = planner
        self._limit = limit
        self._facts: list[str] | None = None
        self._cost = 0
        self._work = 0
        self._done = False

    def advance(self, budget: int | None) -> Progress:
        """Solve (the first time), then pay the choices; post the plan when they are paid."""
        if self._done:
            return Progress(0, (), True)
        if self._facts is None:
            try:
                plan, facts, *rest = self._planner()
            except Exception as err:
                self._done = True
                return Progress(0, (), True, describe(err))
            self._facts = facts
            choices = plan.statistics.choices if plan.statistics is not None else 0
            self._cost = max(1, choices if self._limit is None else min(choices, self._limit))
            first = rest[0] if rest else None
            if first is not None and self._cost > 1 and budget != 0:
                self._work = 1
                return Progress(1, (Post(1, tuple(first), REPLAN_OUTPUT),), False)
        need = self._cost - self._work
        units = need if budget is None else min(need, budget)
        self._work += units
        if self._work < self._cost:
            return Progress(units, (), False)
        self._done = True
        return Progress(units, (Post(self._work, tuple(self._facts), REPLAN_OUTPUT),), True)

    def cancel(self) -> None:
        """Stop: nothing is posted."""
        self._done = True


def replanning_task_planner() -> Callable[
    [tuple[Value, ...], FactSource, float], ReplanComputation
]:
    """A ``task-planner`` factory that replans by multi-shot solving: one
    :class:`IncrementalTaskPlanner` for every start, built at the first and given each later
    start's situation (the facts it reads and posts are in the module docstring)."""
    state: dict[str, IncrementalTaskPlanner] = {}

    def factory(args: tuple[Value, ...], facts: FactSource, now: float) -> ReplanComputation:
        limit = _limit(args, "task planner")
        instance = task_instance_from_facts(facts, now)

        def plan() -> tuple[TaskPlan, list[str], list[str] | None]:
            planner = state.get("planner")
            firsts: list[TaskPlan] = []
            if planner is None:
                planner = state["planner"] = IncrementalTaskPlanner(instance)
                arrived = False
            else:
                # An order new to the planner: its first plan comes from the pre-ground order
                # slot (``on_plan``), before the search grounds the order's own trips.
                known = {o.name for o in planner.instance.orders}
                arrived = any(o.name not in known for o in instance.orders)
            result = planner.replan(instance, on_plan=firsts.append if arrived else None)

            def plan_facts(p: TaskPlan) -> list[str]:
                out = p.facts() + next_stop_facts(instance, p, now)
                out.append(f"(plan-replan {planner.situations} {planner.regrounds})")
                return out

            # Posted only when it does something and is not the optimum itself.
            useful = firsts and (firsts[0].delivered or firsts[0].photo_value)
            first = plan_facts(firsts[0]) if useful and firsts[0].cost != result.cost else None
            return result, [*plan_facts(result), "(plan-done)"], first

        return ReplanComputation(plan, limit)

    return factory


def corridor_planner(args: tuple[Value, ...], facts: FactSource, now: float) -> ClingoComputation:
    """``(start-process corridor-planner [limit])``: the cheapest route from the robot to the
    goal over the corridors it knows, posting every better route and its spins."""
    limit = _limit(args, "corridor planner")
    instance = corridor_instance_from_facts(facts, now)
    ctl = load_control([encoding_path("corridor")], corridor_facts(instance), "<corridor facts>")

    def on_model(model: clingo.Model) -> Facts:
        route, spins = decode_route(instance, model.symbols(shown=True))
        return route_facts(route, spins, sum(model.cost)), CORRIDOR_OUTPUT

    return ClingoComputation(
        ctl, on_model, _final("(corridor-route-done)", "(corridor-route-optimal)"), limit=limit
    )


def planner_registry(
    seconds_per_choice: float = 0.01, startup: float = 0.5
) -> dict[str, ProcessSpec]:
    """Both planners by their usual names, with one cost model: by default 10 ms of simulated
    time a choice (the robot's own computer is slow) after half a second of grounding."""
    return {
        "task-planner": ProcessSpec(task_planner, seconds_per_choice, startup),
        "corridor-planner": ProcessSpec(corridor_planner, seconds_per_choice, startup),
    }
