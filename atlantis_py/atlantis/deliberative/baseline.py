"""The thesis's own task planner, kept as the baseline: a linear planner over total orderings of
the orders (5.4.3, after [Miller85]).

Every ordering of the orders is simulated the plain way: take the orders in turn; put each part
on the current trip if it fits the storage and the trip's route still keeps home within reach
of the fuel, collecting it at whichever quarry of its colour makes that route quickest; else
close the trip (back home to unload and refuel) and start the next from home. The same is done
starting by way of each martian the robot can catch. The best plan over all orderings is kept:
the most rocks delivered, then the least time. Routes and their costs are those of
:mod:`atlantis.deliberative.trip_routes`, the same the answer-set planner chooses among.

Orderings sharing a prefix share its simulation (a depth-first walk over the orderings). With
``bound=True`` the walk is a branch and bound, as a planner engineer would write the thesis's
method: a prefix is abandoned when even delivering every rock still to come could not beat the
best plan so far (fewer rocks; or as many, at no less time than the trips so far must cost).
It finds a plan of the same cost as the exhaustive walk, and the same plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from atlantis.deliberative.task_instance import HOME, TaskInstance
from atlantis.deliberative.task_planner import TaskPlan, plan_from_trips
from atlantis.deliberative.trip_candidates import Part, Trip, order_parts
from atlantis.deliberative.trip_routes import FIRST, TripRoute, relevant_places, trip_routes

__all__ = ["BaselineResult", "plan_by_orderings"]


@dataclass(frozen=True)
class BaselineResult:
    """The best plan over the orderings walked, how many were, and whether that was all."""

    plan: TaskPlan | None
    orderings: int
    complete: bool
    seconds: float


class _Timeout(Exception):
    pass


def plan_by_orderings(
    instance: TaskInstance,
    time_limit: float | None = None,
    clock: Callable[[], float] = time.perf_counter,
    *,
    bound: bool = False,
) -> BaselineResult:
    """The best plan over every total ordering of the orders (and every way to start), or the
    best over those walked before ``time_limit`` wall-clock seconds ran out. ``bound`` prunes
    orderings that cannot beat the best so far (branch and bound); ``orderings`` then counts
    those walked to the end."""
    began = clock()
    quarries, sites = relevant_places(instance)
    qbit = {q: 1 << i for i, q in enumerate(quarries)}
    sbit = {s: 1 << i for i, s in enumerate(sites)}
    table: dict[tuple[str, int, int], TripRoute] = {}
    for r in trip_routes(instance):
        qmask = sum(qbit[q] for q in r.quarries)
        smask = sum(sbit[s] for s in r.sites)
        table[(r.origin, qmask, smask)] = r
    parts = order_parts(instance)
    by_order: dict[str, list[Part]] = {}
    for p in parts:
        by_order.setdefault(p.order, []).append(p)
    orders = [o.name for o in instance.orders if o.name in by_order]
    index = {q: i for i, q in enumerate(quarries)}
    options = {
        p.name: [
            index[q.name] for q in instance.quarries if q.colour == p.colour and q.name in index
        ]
        for p in parts
    }
    aboard = sum(instance.aboard.values())
    # A set of sites, so two orders aboard for one site count its bit once.
    aboard_smask = sum(
        sbit[d]
        for d in {
            instance.order(o).destination
            for o, n in instance.aboard.items()
            if n > 0 and instance.order(o).destination != HOME
        }
    )
    best: list[tuple[tuple[int, int], str, int, _Trail] | None] = [None]
    walked = [0]
    rooms = {HOME: instance.storage}

    # A state: (cost of closed trips, rocks delivered, origin, quarry mask, site mask, load,
    # stock, trail). The trail is a linked list of what happened, to rebuild the best plan.
    State = tuple[int, int, str, int, int, int, tuple[int, ...], "_Trail"]

    def add(state: State, part: Part) -> State:
        cost, delivered, origin, qmask, smask, load, stock, trail = state
        for attempt in (0, 1):
            home = origin == HOME
            room = rooms[HOME if home else "first"] - load
            fuel = instance.fuel_capacity if home else instance.fuel
            chosen: tuple[int, TripRoute] | None = None
            if part.count <= room:
                smask2 = smask | sbit.get(part.destination, 0)
                for qi in options[part.name]:
                    if stock[qi] < part.count:
                        continue
                    route = table.get((origin, qmask | (1 << qi), smask2))
                    if route is None or route.fuel_needed > fuel:
                        continue
                    if chosen is None or route.duration < chosen[1].duration:
                        chosen = (qi, route)
            if chosen is not None:
                qi, _ = chosen
                left = (*stock[:qi], stock[qi] - part.count, *stock[qi + 1 :])
                return (
                    cost,
                    delivered + part.count,
                    origin,
                    qmask | (1 << qi),
                    smask | sbit.get(part.destination, 0),
                    load + part.count,
                    left,
                    (trail, (part, quarries[qi])),
                )
            if attempt == 0 and (load or not home):
                cost += _trip_cost(table[(origin, qmask, smask)])
                origin, qmask, smask, load = HOME, 0, 0, 0
                trail = (trail, None)  # back home: the next trip starts
                continue
            break
        return (cost, delivered, origin, qmask, smask, load, stock, trail)

    rocks_of = {name: sum(p.count for p in by_order[name]) for name in orders}
    # Closed trips only ever add to a plan's cost when no trip costs less than nothing (a
    # photograph worth more than its trip's time would); only then does it bound the cost.
    costs_grow = all(_trip_cost(r) >= 0 for r in table.values())
    # Each trip from home that collects anything costs at least this much.
    cheapest_trip = min(
        (_trip_cost(r) for (o, q, _), r in table.items() if o == HOME and q), default=0
    )

    def hopeless(state: State, remaining: list[str]) -> bool:
        if best[0] is None:
            return False
        (best_rocks, best_cost) = best[0][0]
        cost, delivered, origin, qmask, smask, load, _, _ = state
        to_come = sum(rocks_of[name] for name in remaining)
        most = delivered + to_come
        if -most != best_rocks:
            return -most > best_rocks
        if not costs_grow:
            return False
        room = rooms[HOME if origin == HOME else "first"] - load
        if load or origin != HOME:
            # The open trip ends at home; the quickest tour of a superset of its places is no
            # quicker than the tour of its places now.
            cost += _trip_cost(table[(origin, qmask, smask)])
        else:
            room = 0  # at home with nothing aboard: every rock to come needs a trip of its own
        # Delivering every rock to come (the only way to match the best) takes at least this
        # many more trips from home, each full.
        more_trips = -(-max(to_come - room, 0) // instance.storage)
        return cost + more_trips * cheapest_trip >= best_cost

    def walk(state: State, remaining: list[str]) -> None:
        if time_limit is not None and clock() - began > time_limit:
            raise _Timeout
        if bound and hopeless(state, remaining):
            return
        if not remaining:
            walked[0] += 1
            cost, delivered, origin, qmask, smask, load, _, trail = state
            if load or origin != HOME:
                cost += _trip_cost(table[(origin, qmask, smask)])
            key = (-delivered, cost)
            if best[0] is None or key < best[0][0]:
                best[0] = (key, first_origin[0], first_smask[0], trail)
            return
        for i, name in enumerate(remaining):
            nxt = state
            for part in by_order[name]:
                nxt = add(nxt, part)
            walk(nxt, remaining[:i] + remaining[i + 1 :])

    stock0 = tuple(instance.quarry(q).rocks for q in quarries)
    first_origin = [FIRST]
    # Sites the first trip visits before any part is added: those of the rocks aboard, or none
    # when it only goes home and keeps them.
    first_smask = [aboard_smask]
    complete = True
    try:
        for origin in sorted({o for o, _, _ in table} - {HOME}):
            first_origin[0] = origin
            first_smask[0] = aboard_smask
            if (origin, 0, aboard_smask) not in table:
                continue
            route = table[(origin, 0, aboard_smask)]
            if route.fuel_needed <= instance.fuel:
                rooms["first"] = instance.storage - aboard
                rooms[HOME] = instance.storage
                walk((0, aboard, origin, 0, aboard_smask, 0, stock0, None), orders)
            elif origin == FIRST and aboard_smask:
                # Too little fuel to deliver what is aboard: home first, the rocks kept.
                home_only = table[(FIRST, 0, 0)]
                if home_only.fuel_needed > instance.fuel:
                    continue
                for_home = sum(
                    n for o, n in instance.aboard.items() if instance.order(o).destination == HOME
                )
                rooms[HOME] = instance.storage - (aboard - for_home)
                first_smask[0] = 0
                state = (_trip_cost(home_only), for_home, HOME, 0, 0, 0, stock0, (None, None))
                walk(state, orders)
    except _Timeout:
        complete = False
    plan = None
    if best[0] is not None:
        (_, cost), origin, smask0, trail = best[0]
        plan = _rebuild(instance, table, origin, smask0, trail, qbit, sbit)
        plan = replace(plan, cost=(-plan.delivered, cost), optimal=complete)
    return BaselineResult(plan, walked[0], complete, clock() - began)


_Trail = tuple[object, object] | None


def _trip_cost(route: TripRoute) -> int:
    return route.duration - route.photo_value


def _rebuild(
    instance: TaskInstance,
    table: dict[tuple[str, int, int], TripRoute],
    origin: str,
    aboard_smask: int,
    trail: _Trail,
    qbit: dict[str, int],
    sbit: dict[str, int],
) -> TaskPlan:
    """The plan an ordering's trail describes."""
    events: list[object] = []
    link: object = trail
    while link is not None:
        assert isinstance(link, tuple)
        link, event = link
        events.append(event)
    events.reverse()
    trips: list[tuple[str, list[tuple[Part, str]]]] = [(origin, [])]
    for event in events:
        if event is None:
            trips.append((HOME, []))
        else:
            assert isinstance(event, tuple)
            trips[-1][1].append(event)
    if trips[-1][0] == HOME and not trips[-1][1]:
        trips.pop()
    built = []
    for i, (start, carried) in enumerate(trips):
        qmask = smask = 0
        for p, q in carried:
            qmask |= qbit[q]
            smask |= sbit.get(p.destination, 0)
        if i == 0 and start != HOME:
            smask |= aboard_smask
        route = table[(start, qmask, smask)]
        built.append((Trip("first" if i == 0 else "home", (), route), carried))
    return plan_from_trips(instance, built)
