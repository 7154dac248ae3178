"""An exact branch and bound for the task planner's problem as documented (5.4.3 and
``docs/planners.md``), without the trip model's restrictions: it is what lets the planner say
``optimal`` only of a plan that is optimal for the problem, not for a narrower model.

The search walks the robot's steps one at a time (collect at a quarry, deliver at a site,
unload and refuel at home, a photograph only first), depth first, from the best plan known (the
trip model's): a branch is cut when it cannot beat that plan, by rocks (the rocks aboard plus
what the quarries and orders still allow) or, when it must deliver all of those to draw level,
by time (every remaining collect, delivery and the way home costs at least its action and the
quickest way into its place; or, by the radial bound, every trip home brings a storage of rocks
for home at most, and a trip that collects a rock travels at least the round trip to its
colour's nearest quarry; the larger of the two; and the fuel-free relaxation, the least
time to finish from the situation with every rule but fuel, by a dynamic programme in Rust).
A situation reached no sooner and with no more fuel than before, with the same rocks and
stock, is cut too. Only dominated choices are never tried: a delivery hands over every rock
aboard for its site and an unload at home every rock for home.

It is written apart from :mod:`atlantis.deliberative.reference` (a dynamic programme over the
situations at home), which the tests compare it with.

>>> from atlantis.deliberative.task_generator import generate_task_instance
>>> best = exact_search(generate_task_instance(orders=2, seed=0, max_count=3))
>>> best.complete, best.cost
(True, (-5, 1355))
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from atlantis._core import FuelFreeRelaxation
from atlantis.deliberative.task_bound import TripCount, WalkRelaxation
from atlantis.deliberative.task_instance import HOME, TaskInstance
from atlantis.deliberative.task_planner import TaskPlan, plan_from_stops

__all__ = ["FUEL_FREE_STATES", "SearchResult", "exact_search"]

FUEL_FREE_STATES = 40_000_000
"""The most situations the fuel-free relaxation remembers (16 bytes a slot, at most 70% full:
about 1 GB, 1.5 GB while its table grows; 4.4-28.4 million at 10 orders); past it the search
goes on without that bound."""

FUEL_FREE_PER_NODE = 20
"""With a node limit, the relaxation's situations are limited to this many per node too, so
that a short proof (``plan_tasks``' 50,000 steps) does not wait for a large programme."""

Step = tuple[
    str, str, tuple[int, ...]
]  # (place, "collect" | "deliver" | "home" | "photo", per group)


@dataclass(frozen=True)
class SearchResult:
    """The best plan found (None if none beat ``known``), its cost, whether the search ran to
    the end (then that cost is the optimum, or ``known``'s is), the steps it expanded, and
    whether Ctrl-C stopped it."""

    plan: TaskPlan | None
    cost: tuple[int, int] | None
    complete: bool
    nodes: int
    seconds: float
    interrupted: bool = False


@dataclass(frozen=True)
class _Supply:
    """Of each colour the rocks still wanted (``left``) and those the quarries still hold
    (``have``), what each quarry can still give (``avail``: an unbounded quarry holds all that
    is wanted), and of each colour the rocks collectable at most (``collectable``: those wanted
    or those held, whichever is less)."""

    left: dict[str, int]
    have: dict[str, int]
    avail: list[int]
    collectable: dict[str, int]


class _Stop(Exception):
    """The time or node limit ran out."""


class _Search:
    def __init__(
        self,
        inst: TaskInstance,
        bound: tuple[int, int] | None,
        deadline: float | None,
        node_limit: int | None,
        clock: Callable[[], float],
    ) -> None:
        self.inst = inst
        self.radial_bound = True
        self.deadline = deadline
        self.node_limit = node_limit
        self.clock = clock
        self.nodes = 0
        keys: dict[tuple[str, str], list[str]] = {}
        for o in inst.orders:
            keys.setdefault((o.colour, o.destination), []).append(o.name)
        self.group_orders = [names for names in keys.values()]
        self.colour = [c for c, _ in keys]
        self.dest = [d for _, d in keys]
        self.n = len(self.colour)
        self.need0 = tuple(
            sum(inst.still_needed(inst.order(o)) for o in names) for names in self.group_orders
        )
        self.load0 = tuple(sum(inst.aboard.get(o, 0) for o in names) for names in self.group_orders)
        wanted: dict[str, int] = {}
        for c, n in zip(self.colour, self.need0, strict=True):
            wanted[c] = wanted.get(c, 0) + n
        self.quarries = [q for q in inst.quarries if wanted.get(q.colour, 0) > 0]
        self.bounded = [q.rocks < wanted[q.colour] for q in self.quarries]
        self.stock0 = tuple(
            q.rocks if b else 0 for q, b in zip(self.quarries, self.bounded, strict=True)
        )
        self.qgroups = [
            [g for g in range(self.n) if self.colour[g] == q.colour] for q in self.quarries
        ]
        self.sites = [s.name for s in inst.sites if s.name in self.dest]
        self.sgroups = {s: [g for g in range(self.n) if self.dest[g] == s] for s in self.sites}
        self.home_groups = [g for g in range(self.n) if self.dest[g] == HOME]
        d = inst.durations
        places = ["start", HOME, *(q.name for q in self.quarries), *self.sites]
        self.travel = {(a, b): inst.travel_time(a, b) for a in places for b in places}
        self.to_home = {a: inst.travel_time(a, HOME) for a in places}
        # the cheapest way into each place from anywhere else: the bound's price of a visit
        meetings = [m[1] for m in (inst.meeting(m.name) for m in inst.martians) if m is not None]
        self.into = {
            b: min(
                [self.travel[a, b] for a in places if a != b]
                + [inst.seconds_between(p, inst.places[b]) for p in meetings],
                default=0,
            )
            for b in places
        }
        self.collect_price = {
            q.colour: d.collect
            + min(self.into[p.name] for p in self.quarries if p.colour == q.colour)
            for q in self.quarries
        }
        self.site_price = {s: d.deliver + self.into[s] for s in self.sites}
        self.home_price = d.refuel + self.into[HOME]
        # The radial bound's prices: seconds of travel at least of a trip from home that
        # collects a rock of a colour, over the shortest ways between places (the travel
        # times given need not obey the triangle inequality).
        ways = dict(self.travel)
        for k in places:
            for a in places:
                for b in places:
                    if ways[a, k] + ways[k, b] < ways[a, b]:
                        ways[a, b] = ways[a, k] + ways[k, b]
        self.round_trip = {
            c: min(ways[HOME, q.name] + ways[q.name, HOME] for q in self.quarries if q.colour == c)
            for c in {q.colour for q in self.quarries}
        }
        self.way_home = {a: ways[a, HOME] for a in places}
        # The walk relaxation (task_bound): its destinations, each group's, and the groups
        # priced (colours in full supply, whose rocks must all be collected to draw level).
        self.walk_dests = [*self.sites, HOME]
        self.group_dest = [self.walk_dests.index(self.dest[g]) for g in range(self.n)]
        supply: dict[str, int] = {}
        for q in inst.quarries:
            supply[q.colour] = supply.get(q.colour, 0) + q.rocks
        self.priced = [
            wanted[self.colour[g]] <= supply.get(self.colour[g], 0) for g in range(self.n)
        ]
        self.walk_places = places
        self.walk_ways = ways
        self.relaxation: WalkRelaxation | None = None
        self.walk_bound = True
        self.walk_root = 0.0
        self.walk_prices: dict[tuple[int, ...], float] = {}  # by rocks still wanted
        self.walk_values: dict[tuple[str, tuple[int, ...]], float] = {}  # by place and load
        # The whole-trip count (task_bound.TripCount): the colours, each site's shuttle to
        # its nearest quarry of a colour ordered for it (any quarry if none), the states
        self.trip_colours = sorted({q.colour for q in self.quarries})
        shuttle = {}
        for s in self.sites:
            ordered = {self.colour[g] for g in self.sgroups[s]}
            near = [ways[s, q.name] + ways[q.name, s] for q in self.quarries if q.colour in ordered]
            near = near or [ways[s, q.name] + ways[q.name, s] for q in self.quarries]
            shuttle[s] = min(near, default=0)
        d = inst.durations
        self.trips = TripCount(
            ways,
            HOME,
            [(q.name, q.colour) for q in self.quarries],
            self.sites,
            shuttle,
            self.trip_colours,
            (d.collect, d.deliver, d.refuel),
            inst.storage,
            inst.fuel_capacity,
        )
        self.trip_bound = True
        self.trip_states: dict[
            tuple[tuple[int, ...], ...],
            tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...], int],
        ] = {}
        self.trip_values: dict[tuple[object, ...], float] = {}
        self.trip_reach: dict[str, list[int]] = {}
        # The fuel-free relaxation (atlantis-plan, in Rust): the least time to finish from a
        # situation with every rule but fuel, by dynamic programming over the situations.
        self.fuel_free_bound = True
        self.fuel_free: FuelFreeRelaxation | None = None
        self.fuel_free_index = {p: i for i, p in enumerate(places)}
        self.fuel_free_root: float | None = None
        self.fuel_free_guided = False  # the projections' guidance: slower here (measured)
        self.total0 = sum(self.need0) + sum(self.load0)
        self.best_cost = bound
        self.best_steps: list[Step] | None = None
        self.seen: dict[tuple[object, ...], list[tuple[int, int]]] = {}
        self.outlooks: dict[
            tuple[tuple[int, ...], ...], tuple[int, int, tuple[tuple[int, ...], int, int]]
        ] = {}

    # ---------------------------------------------------------------------------- bounds

    def tick(self) -> None:
        self.nodes += 1
        if self.node_limit is not None and self.nodes > self.node_limit:
            raise _Stop
        if self.deadline is not None and self.nodes % 512 == 0 and self.clock() > self.deadline:
            raise _Stop

    def supply(self, need: tuple[int, ...], stock: tuple[int, ...]) -> _Supply:
        """What the quarries can give toward the rocks still wanted, by colour and by quarry
        (:class:`_Supply`)."""
        left: dict[str, int] = {}
        for c, n in zip(self.colour, need, strict=True):
            left[c] = left.get(c, 0) + n
        have: dict[str, int] = {}
        avail = []
        for q, b, k in zip(self.quarries, self.bounded, stock, strict=True):
            a = k if b else left[q.colour]
            avail.append(a)
            have[q.colour] = have.get(q.colour, 0) + a
        collectable = {c: min(n, have.get(c, 0)) for c, n in left.items()}
        return _Supply(left, have, avail, collectable)

    def outlook(
        self, need: tuple[int, ...], load: tuple[int, ...], stock: tuple[int, ...]
    ) -> tuple[int, int, tuple[tuple[int, ...], int, int]]:
        """What is still to come at best, cached by rocks and stock: the rocks still
        deliverable at most (those aboard, and of each colour the rocks still wanted or the
        stock left, whichever is less), and the least seconds the collects, deliveries and
        unloads at home of all of them cost (each home visit unloads a storage at most), and
        the radial bound's parts (:meth:`radial`).
        Where stock is short, which order gets the rocks is open, so only rocks of colours in
        full supply count towards their destinations."""
        key = (need, load, stock)
        known = self.outlooks.get(key)
        if known is not None:
            return known
        supply = self.supply(need, stock)
        left, collectable = supply.left, supply.collectable
        storage = self.inst.storage
        work = 0
        for c, n in collectable.items():
            if n:
                work += -(-n // storage) * self.collect_price[c]
        per_site: dict[str, int] = {}
        for g in range(self.n):
            full = collectable[self.colour[g]] == left[self.colour[g]]
            n = load[g] + (need[g] if full else 0)
            if n:
                per_site[self.dest[g]] = per_site.get(self.dest[g], 0) + n
        for site, n in per_site.items():
            if site != HOME:
                work += -(-n // storage) * self.site_price[site]
        if work:
            # the unloads at home, the last of them the end of the plan
            work += max(1, -(-per_site.get(HOME, 0) // storage)) * self.home_price
        radial = self.radial(need, load, collectable, left, per_site)
        result = (sum(load) + sum(collectable.values()), work, radial)
        self.outlooks[key] = result
        return result

    def radial(
        self,
        need: tuple[int, ...],
        load: tuple[int, ...],
        collectable: Mapping[str, int],
        left: Mapping[str, int],
        per_site: Mapping[str, int],
    ) -> tuple[tuple[int, ...], int, int]:
        """The radial bound's parts for rocks still to collect for home (of colours in full
        supply, which must all come home to draw level): every trip home unloads a storage
        at most, and a trip from home that collects a rock of a colour travels at least that
        colour's round trip. So the rocks' round trips, largest first, cut into storages,
        cost at least the first of each storage (the trip under way, if any, takes the first
        ones for the way home it drives anyway). Returns the round trips sorted, the room the
        trip under way has for them, and the seconds of actions still to come at least
        (collects and deliveries, a storage each)."""
        d = self.inst.durations
        storage = self.inst.storage
        trips: list[int] = []
        for g in self.home_groups:
            c = self.colour[g]
            if need[g] and collectable[c] == left[c]:
                trips += [self.round_trip[c]] * need[g]
        trips.sort(reverse=True)
        aboard_home = sum(load[g] for g in self.home_groups)
        actions = sum(-(-n // storage) for n in collectable.values() if n) * d.collect
        actions += sum(-(-n // storage) for s, n in per_site.items() if s != HOME) * d.deliver
        return tuple(trips), storage - aboard_home, actions

    def least_more(
        self,
        at: str,
        work: int,
        radial: tuple[tuple[int, ...], int, int] = ((), 0, 0),
        point: tuple[float, float] | None = None,
    ) -> int:
        """Seconds still to spend at least, given the work still to do (:meth:`outlook`),
        which ends at home; with none, the way home from here. The larger of two bounds: the
        work's prices, and the radial bound (:meth:`radial`)."""
        trips, room, actions = radial
        if trips and self.radial_bound:
            d = self.inst.durations
            if point is not None:  # met a martian: straight lines from there
                places = self.inst.places
                home_leg = min(
                    self.inst.seconds_between(point, places[a]) + self.way_home[a]
                    for a in self.way_home
                )
                under_way = True
            elif at == HOME or (at == "start" and self.to_home[at] == 0):
                under_way, home_leg = False, 0  # no trip under way: every rock starts one
            else:
                under_way, home_leg = True, self.way_home[at]
            rest = trips[max(0, room) :] if under_way else trips
            storage = self.inst.storage
            starts = rest[::storage]
            bound = home_leg + sum(starts) + actions
            bound += (len(starts) + under_way) * d.refuel
            if under_way and at == "start" and home_leg == 0:
                bound -= d.refuel  # at home already: its refuel may be free
            return max(work, bound)
        if work:
            return work
        if at == "start":
            return self.to_home[at]  # at home already, full, the refuel may be free
        if at != HOME:
            return self.to_home.get(at, 0) + self.inst.durations.refuel  # 0: from a martian
        return 0

    def start_walk_bound(self) -> None:
        """Tune the walk relaxation's prices at the root, towards the best plan known."""
        if not self.walk_bound or self.best_cost is None:
            return
        d = self.inst.durations
        action = {"start": 0, HOME: d.refuel}
        action.update({q.name: d.collect for q in self.quarries})
        action.update({s: d.deliver for s in self.sites})
        quarry_groups = {
            q.name: [(g, self.group_dest[g]) for g in qg]
            for q, qg in zip(self.quarries, self.qgroups, strict=True)
        }
        relaxation = WalkRelaxation(
            self.walk_places,
            self.walk_ways,
            action,
            self.walk_dests,
            HOME,
            quarry_groups,
            self.n,
            self.inst.storage,
        )
        need = self.priced_need(self.need0)
        self.walk_root = relaxation.tune(
            need, "start", self.dest_load(self.load0), float(self.best_cost[1])
        )
        if self.walk_root > -float("inf"):
            self.relaxation = relaxation

    def start_fuel_free_bound(self, limit: int = FUEL_FREE_STATES) -> None:
        """Solve the fuel-free relaxation from the root (every situation it leads to is
        remembered, so a node's bound is then a look-up). Past ``limit`` situations it is left
        out: the search goes on with the other bounds."""
        if not self.fuel_free_bound:
            return
        d = self.inst.durations
        places = self.walk_places
        index = self.fuel_free_index
        colours = {c: i for i, c in enumerate(sorted(set(self.colour)))}
        try:
            relaxation = FuelFreeRelaxation(
                # the shortest ways: the projections it is guided by skip stops
                [[self.walk_ways[a, b] for b in places] for a in places],
                index["start"],
                index[HOME],
                [
                    (index[q.name], gs, q.rocks if b else None)
                    for q, gs, b in zip(self.quarries, self.qgroups, self.bounded, strict=True)
                ],
                [(index[s], self.walk_dests.index(s)) for s in self.sites],
                self.group_dest,
                [colours[c] for c in self.colour],
                self.walk_dests.index(HOME),
                len(self.walk_dests),
                self.inst.storage,
                (d.collect, d.deliver, d.refuel),
                list(self.need0),
                limit,
                self.fuel_free_guided,
            )
            if self.deadline is not None:
                # at most half the time left: where it cannot finish, the search still runs
                relaxation.give_up_after((self.deadline - self.clock()) / 2)
            root = relaxation.value(
                index["start"], list(self.need0), self.dest_load(self.load0), list(self.stock0)
            )
        except (MemoryError, ValueError, OverflowError):
            return  # too many situations (or counts beyond 32 bits): not this bound
        self.fuel_free = relaxation
        self.fuel_free_root = float("inf") if root is None else float(root)

    def fuel_free_more(
        self,
        at: str,
        need: tuple[int, ...],
        load: tuple[int, ...],
        stock: tuple[int, ...],
        budget: int | None = None,
    ) -> float:
        """Seconds still to spend at least, by the fuel-free relaxation (infinite where no
        plan can deliver what is left): exact below ``budget``, else at least ``budget``."""
        assert self.fuel_free is not None
        value = self.fuel_free.value(
            self.fuel_free_index[at],
            list(need),
            self.dest_load(load),
            list(stock),
            None if budget is None else max(0, budget),
        )
        return float("inf") if value is None else float(value)

    def priced_need(self, need: tuple[int, ...]) -> list[int]:
        """The rocks still wanted of the groups the relaxation prices (0 for the others)."""
        return [n if p else 0 for n, p in zip(need, self.priced, strict=True)]

    def dest_load(self, load: tuple[int, ...]) -> list[int]:
        """The rocks aboard per destination of the relaxation."""
        per = [0] * len(self.walk_dests)
        for g, n in enumerate(load):
            per[self.group_dest[g]] += n
        return per

    def walk_more(
        self,
        at: str,
        point: tuple[float, float] | None,
        need: tuple[int, ...],
        load: tuple[int, ...],
    ) -> float:
        """Seconds still to spend at least, by the walk relaxation (:mod:`task_bound`)."""
        assert self.relaxation is not None
        if point is None:
            # a sum of two look-ups, each remembered: the nodes share their needs and loads
            price = self.walk_prices.get(need)
            if price is None:
                price = self.walk_prices[need] = self.relaxation.bound(
                    self.priced_need(need), HOME, [0] * len(self.walk_dests)
                )
            value = self.walk_values.get((at, load))
            if value is None:
                zero = [0] * self.n
                value = self.relaxation.bound(zero, at, self.dest_load(load))
                self.walk_values[at, load] = value
            return price + value
        places = self.inst.places
        d = self.inst.durations
        action = {HOME: d.refuel, **{s: d.deliver for s in self.sites}}
        action.update({q.name: d.collect for q in self.quarries})
        entering = {p: self.inst.seconds_between(point, places[p]) + a for p, a in action.items()}
        return self.relaxation.bound_from(self.priced_need(need), entering, self.dest_load(load))

    def trip_state(
        self, need: tuple[int, ...], load: tuple[int, ...], stock: tuple[int, ...]
    ) -> tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...], int]:
        """What the whole-trip count reads of a situation, cached by rocks and stock: the
        rocks for home still to collect per colour (of colours in full supply), the
        deliveries still to make per site (a storage each), the quarries to visit (masks of
        which any one will do: a quarry the others' stock cannot stand in for, and some
        quarry of each colour still to collect) and the room aboard for rocks for home."""
        key = (need, load, stock)
        known = self.trip_states.get(key)
        if known is not None:
            return known
        supply = self.supply(need, stock)
        left, have, avail, collectable = supply.left, supply.have, supply.avail, supply.collectable
        home = [0] * len(self.trip_colours)
        per_site = dict.fromkeys(self.sites, 0)
        for g in range(self.n):
            c = self.colour[g]
            full = collectable[c] == left[c]
            if self.dest[g] == HOME:
                if full and need[g]:
                    home[self.trip_colours.index(c)] += need[g]
            else:
                per_site[self.dest[g]] += load[g] + (need[g] if full else 0)
        storage = self.inst.storage
        visits = tuple(-(-per_site[s] // storage) for s in self.sites)
        masks: set[int] = set()
        for c, n in collectable.items():
            if n == 0:
                continue
            mine = [i for i, q in enumerate(self.quarries) if q.colour == c and avail[i] > 0]
            masks.add(sum(1 << i for i in mine))
            for i in mine:
                if have[c] - avail[i] < n:
                    masks.add(1 << i)
        owed = tuple(sorted(m for m in masks if not any(o != m and o & m == o for o in masks)))
        aboard_home = sum(load[g] for g in self.home_groups)
        result = (tuple(home), visits, owed, storage - aboard_home)
        self.trip_states[key] = result
        return result

    def trip_more(
        self,
        at: str,
        point: tuple[float, float] | None,
        need: tuple[int, ...],
        load: tuple[int, ...],
        stock: tuple[int, ...],
    ) -> float:
        """Seconds still to spend at least, by the whole-trip count (:class:`TripCount`)."""
        home, visits, owed, room = self.trip_state(need, load, stock)
        if point is None and (at == HOME or (at == "start" and self.to_home[at] == 0)):
            return self.trips.bound(None, room, home, visits, owed)
        key = (at, home, visits, owed, room)
        known = self.trip_values.get(key)
        if known is not None:
            return known
        reach: list[float] | list[int]
        if point is None:
            reach = self.trip_reach.setdefault(at, self.trips.reach_from(at))
        else:
            places = self.inst.places
            first = {p: self.inst.seconds_between(point, places[p]) for p in self.walk_places}
            reach = [
                min(first[p] + self.walk_ways[p, x] for p in first)
                for x in [*self.trips.places, HOME]
            ]
        value = self.trips.bound(reach, room, home, visits, owed)
        self.trip_values[key] = value
        return value

    # ---------------------------------------------------------------------------- search

    def offer(self, cost: tuple[int, int], steps: list[Step]) -> None:
        if self.best_cost is None or cost < self.best_cost:
            self.best_cost = cost
            self.best_steps = list(steps)

    def walk(
        self,
        at: str,
        point: tuple[float, float] | None,
        t: int,
        fuel: int,
        need: tuple[int, ...],
        load: tuple[int, ...],
        stock: tuple[int, ...],
        photo: int,
        steps: list[Step],
    ) -> None:
        """Every continuation from here: ``fuel`` is what is left now, ``t`` seconds gone."""
        self.tick()
        inst = self.inst
        d = inst.durations
        delivered = self.total0 - sum(need) - sum(load)
        if self.best_cost is not None:
            most_more, work, radial = self.outlook(need, load, stock)
            most = delivered + most_more
            if -most > self.best_cost[0]:
                return
            # to draw level it must deliver all it can: then the time can be bounded too
            if -most == self.best_cost[0]:
                if self.fuel_free is not None and point is None:
                    more = self.fuel_free_more(at, need, load, stock)
                    if t - photo + more >= self.best_cost[1]:
                        return
                if t - photo + self.least_more(at, work, radial, point) >= self.best_cost[1]:
                    return
                if self.relaxation is not None:
                    if t - photo + self.walk_more(at, point, need, load) >= self.best_cost[1]:
                        return
                if self.trip_bound:
                    more = self.trip_more(at, point, need, load, stock)
                    if t - photo + more >= self.best_cost[1]:
                        return
        key = (at, need, load, stock)
        if point is None and at != "start":
            frontier = self.seen.setdefault(key, [])
            te = t - photo  # what counts from here on: seconds less the photograph's worth
            for t0, f0 in frontier:
                if t0 <= te and f0 >= fuel:
                    return
            frontier[:] = [(t0, f0) for t0, f0 in frontier if not (te <= t0 and fuel >= f0)]
            frontier.append((te, fuel))
        leg = self.leg_from(at, point)
        room = inst.storage - sum(load)
        for qi, q in enumerate(self.quarries):
            if q.name == at or room == 0:
                continue
            have = stock[qi] if self.bounded[qi] else room
            wanted = [g for g in self.qgroups[qi] if need[g] > 0]
            if have == 0 or not wanted:
                continue
            spent = leg(q.name) + d.collect
            if fuel - spent < self.to_home[q.name]:
                continue
            for amounts in _splits([need[g] for g in wanted], min(room, have)):
                take = [0] * self.n
                for g, k in zip(wanted, amounts, strict=True):
                    take[g] = k
                need2 = tuple(a - b for a, b in zip(need, take, strict=True))
                load2 = tuple(a + b for a, b in zip(load, take, strict=True))
                stock2 = stock
                if self.bounded[qi]:
                    stock2 = tuple(s - sum(amounts) if i == qi else s for i, s in enumerate(stock))
                steps.append((q.name, "collect", tuple(take)))
                self.walk(q.name, None, t + spent, fuel - spent, need2, load2, stock2, photo, steps)
                steps.pop()
        for s in self.sites:
            if s == at:
                continue
            drop = tuple(load[g] if self.dest[g] == s else 0 for g in range(self.n))
            if not any(drop):
                continue
            spent = leg(s) + d.deliver
            if fuel - spent < self.to_home[s]:
                continue
            load2 = tuple(a - b for a, b in zip(load, drop, strict=True))
            steps.append((s, "deliver", drop))
            self.walk(s, None, t + spent, fuel - spent, need, load2, stock, photo, steps)
            steps.pop()
        # home last: unload what is for home, refuel; a plan may end here (tried after the
        # collects and deliveries, whose longer plans set tighter bounds sooner: 13-25% fewer
        # steps to a proof at 4-5 orders)
        if at != HOME:
            arrive = leg(HOME)
            if arrive <= fuel:
                unloaded = tuple(load[g] if self.dest[g] == HOME else 0 for g in range(self.n))
                free = at == "start" and arrive == 0 and fuel >= inst.fuel_capacity
                free = free and not any(unloaded)
                t2 = t + arrive + (0 if free else d.refuel)
                load2 = tuple(a - b for a, b in zip(load, unloaded, strict=True))
                steps.append((HOME, "home", unloaded))
                self.offer((-(delivered + sum(unloaded)), t2 - photo), steps)
                if any(need) or any(load2):
                    self.walk(HOME, None, t2, inst.fuel_capacity, need, load2, stock, photo, steps)
                steps.pop()

    def leg_from(self, at: str, point: tuple[float, float] | None) -> Callable[[str], int]:
        if point is None:
            return lambda place: self.travel[at, place]
        places = self.inst.places
        return lambda place: self.inst.seconds_between(point, places[place])

    def run(self) -> None:
        inst = self.inst
        roots: list[tuple[str, tuple[float, float] | None, int, int]] = []
        for m in inst.martians:
            meet = inst.meeting(m.name)
            if meet is None:
                continue
            done = meet[0] + inst.durations.photograph
            if inst.fuel - done >= inst.seconds_between(meet[1], inst.home):
                roots.append((m.name, meet[1], done, m.value))
        roots.append(("start", None, 0, 0))
        # a count, like the node limit, so that a loaded machine gives the same answer
        states = FUEL_FREE_STATES
        if self.node_limit is not None:
            states = min(states, FUEL_FREE_PER_NODE * self.node_limit)
        self.start_fuel_free_bound(states)
        if self.fuel_free is not None and len(roots) == 1:
            # The walk relaxation and the trip count are for where the fuel-free relaxation
            # is left out: beside it they cut some 5% of the steps at 10 orders and doubled
            # the time (the trip count's programme at the nodes it does not cut). Where a
            # plan may start at a martian, whose step the fuel-free bound does not price,
            # they stay.
            self.walk_bound = self.trip_bound = False
        self.start_walk_bound()
        # the photographs first: a valuable one gives a good bound early
        for name, point, done, value in sorted(roots, key=lambda r: -r[3]):
            steps: list[Step] = [] if point is None else [(name, "photo", ())]
            self.walk(
                name,
                point,
                done,
                inst.fuel - done,
                self.need0,
                self.load0,
                self.stock0,
                value,
                steps,
            )

    def plan(self) -> TaskPlan | None:
        """The best steps as a plan: cut into trips at home, rocks handed to orders."""
        if self.best_steps is None:
            return None
        inst = self.inst
        room = {o.name: inst.still_needed(o) for o in inst.orders}
        trips: list[list[tuple[str, str, Mapping[str, int]]]] = [[]]
        for place, action, amounts in self.best_steps:
            if action == "home":
                trips.append([])
            elif action == "photo":
                trips[-1].append((place, "photograph", {}))
            elif action == "deliver":
                trips[-1].append((place, "deliver", {}))
            else:
                rocks: dict[str, int] = {}
                for g, n in enumerate(amounts):
                    for o in self.group_orders[g]:
                        k = min(n, room[o])
                        if k:
                            rocks[o] = k
                            room[o] -= k
                            n -= k
                trips[-1].append((place, "collect", rocks))
        trips.pop()  # the steps end at home: nothing after the last home step
        return plan_from_stops(inst, trips)


def _splits(limits: list[int], most: int) -> Iterator[tuple[int, ...]]:
    """Ways to take 1 to ``most`` rocks in all, at most ``limits[i]`` of group i, the
    largest loads first (they give good plans, and so bounds, early)."""
    ranges = [range(min(n, most), -1, -1) for n in limits]
    for amounts in itertools.product(*ranges):
        if 0 < sum(amounts) <= most:
            yield amounts


def exact_search(
    instance: TaskInstance,
    known: TaskPlan | None = None,
    time_limit: float | None = None,
    node_limit: int | None = None,
    clock: Callable[[], float] = time.perf_counter,
    radial_bound: bool = True,
    walk_bound: bool = True,
    trip_bound: bool = True,
    fuel_free_bound: bool = True,
) -> SearchResult:
    """The optimal plan for the problem as documented, by branch and bound from ``known`` (a
    valid plan, whose cost is the first bound). ``plan`` is None when nothing beats ``known``:
    then, if ``complete``, ``known`` is optimal. Stopped by ``time_limit`` or ``node_limit``,
    the result is the best found, with ``complete`` False. ``radial_bound=False`` leaves the
    radial bound out, ``walk_bound=False`` the walk relaxation (:class:`WalkRelaxation`) and
    ``trip_bound=False`` the whole-trip count (:class:`TripCount`), ``fuel_free_bound=False``
    the fuel-free relaxation (``atlantis._core.FuelFreeRelaxation``): all four off is the
    plain search the benchmarks compare with. Where the fuel-free relaxation is built and no
    martian can be photographed first, the walk relaxation and the trip count are not used
    (beside it they cost more than they cut)."""
    began = clock()
    bound = None
    if known is not None:
        bound = (-known.delivered, known.duration - known.photo_value)
    deadline = None if time_limit is None else began + time_limit
    search = _Search(instance, bound, deadline, node_limit, clock)
    search.radial_bound = radial_bound
    search.walk_bound = walk_bound
    search.trip_bound = trip_bound
    search.fuel_free_bound = fuel_free_bound
    complete = True
    interrupted = False
    try:
        search.run()
    except _Stop:
        complete = False
    except KeyboardInterrupt:
        # Ctrl-C: the best plan so far is kept, as clingo's search keeps its own
        complete = False
        interrupted = True
    return SearchResult(
        search.plan(),
        search.best_cost if search.best_steps is not None else None,
        complete,
        search.nodes,
        clock() - began,
        interrupted,
    )
