"""An exact reference for the task planner of Experiment 3 (thesis 5.4.3), written apart from
the encodings and their candidate trips, to say what the true optimum of an instance is.

It searches over action sequences with only the rules of the problem as ``docs/planners.md``
states them: the robot collects rocks at quarries (of the quarry's colour, within its stock and
the orders' counts), delivers them at their sites, and unloads and refuels at the home base;
fuel burns one second a second and after every action must still cover the way straight home;
the load never exceeds the storage; a photograph of a martian is only the first thing done;
the objective is the most rocks delivered, then the least time (less the photograph's worth),
counted until the robot is home and refuelled after its last trip. Nothing of the fast model's
restrictions is assumed: a trip may collect after delivering, rocks for sites may ride past
home and be delivered on a later trip, an order's rocks may travel on any trips.

The search is exponential and meant for small instances (a handful of orders): it is a dynamic
programme over the situations at home (rocks still wanted, rocks aboard for sites, stock left),
each trip out of home enumerated stop by stop with a dominance check (the same place, rocks and
stock reached sooner). Two choices are pruned, both dominated: a delivery hands over every rock
aboard bound for that site, and an unload at home every rock bound there. Orders of one colour
and destination are interchangeable for the objective and are searched as one group.

>>> from atlantis.deliberative.task_generator import generate_task_instance
>>> best = reference_optimum(generate_task_instance(orders=2, seed=3))
>>> best.delivered, best.cost == (-best.delivered, best.plan.duration - best.plan.photo_value)
(10, True)
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from atlantis.deliberative.asp import PlannerError
from atlantis.deliberative.task_instance import HOME, TaskInstance
from atlantis.deliberative.task_planner import TaskPlan, plan_from_stops

__all__ = ["DEFAULT_NODE_LIMIT", "ReferenceOptimum", "ReferenceTooLarge", "reference_optimum"]

DEFAULT_NODE_LIMIT = 2_000_000
"""Stops the search may expand before it gives up (:class:`ReferenceTooLarge`)."""

Vector = tuple[int, ...]
Action = tuple[str, str, Vector]  # (place, "collect" | "deliver" | "photograph", per group)


class ReferenceTooLarge(PlannerError):
    """The instance is too large for the exhaustive search within its node limit."""


@dataclass(frozen=True)
class ReferenceOptimum:
    """The true optimum of an instance: its cost (rocks delivered negated, then seconds less
    the photograph's worth), the rocks delivered, one plan reaching it, and the stops expanded."""

    cost: tuple[int, int]
    delivered: int
    plan: TaskPlan
    nodes: int


@dataclass(frozen=True)
class _Group:
    """Orders of one colour and destination: interchangeable for the objective."""

    colour: str
    destination: str
    orders: tuple[str, ...]


class _Search:
    """One exhaustive search over an instance."""

    def __init__(self, instance: TaskInstance, node_limit: int) -> None:
        self.inst = instance
        self.node_limit = node_limit
        self.nodes = 0
        keys: dict[tuple[str, str], list[str]] = {}
        for o in instance.orders:
            keys.setdefault((o.colour, o.destination), []).append(o.name)
        self.groups = tuple(_Group(c, d, tuple(names)) for (c, d), names in keys.items())
        self.quarries = instance.quarries
        self.sites = tuple(
            s.name for s in instance.sites if any(g.destination == s.name for g in self.groups)
        )
        self.colour_groups = {
            q.name: tuple(i for i, g in enumerate(self.groups) if g.colour == q.colour)
            for q in self.quarries
        }
        self.bounded: tuple[bool, ...] = ()
        self.home_memo: dict[
            tuple[Vector, Vector, Vector], tuple[tuple[int, int], list[list[Action]]]
        ] = {}

    # ------------------------------------------------------------------------------ travel

    def leg(self, here: str, point: tuple[float, float] | None, place: str) -> int:
        """Seconds from where the robot is (a place, or a martian's meeting point) to a place."""
        if point is not None:
            return self.inst.seconds_between(point, self.inst.places[place])
        return self.inst.travel_time(here, place)

    def tick(self) -> None:
        self.nodes += 1
        if self.nodes > self.node_limit:
            raise ReferenceTooLarge(
                f"{self.inst.name}: the exhaustive search expanded more than "
                f"{self.node_limit} stops",
                code="instance_too_large",
            )

    # ------------------------------------------------------------------------------ trips

    def trips(
        self,
        here: str,
        point: tuple[float, float] | None,
        fuel: int,
        elapsed: int,
        need: Vector,
        carried: Vector,
        stock: Vector,
        prefix: list[Action],
    ) -> dict[tuple[Vector, Vector, Vector], tuple[int, int, list[Action]]]:
        """Every way to finish a trip from here: for each situation at home it can end in, the
        least seconds (from the trip's start) and the rocks it delivers, with its stops."""
        inst = self.inst
        d = inst.durations
        best: dict[tuple[Vector, Vector, Vector], tuple[int, int, list[Action]]] = {}
        seen: dict[tuple[str, Vector, Vector, Vector], int] = {}
        start_rocks = sum(need) + sum(carried)

        def finish(
            at: str,
            at_point: tuple[float, float] | None,
            t: int,
            acts: list[Action],
            nd: Vector,
            cr: Vector,
            sk: Vector,
        ) -> None:
            arrive = t + self.leg(at, at_point, HOME)
            if fuel - arrive < 0:
                return
            home_bound = [i for i, g in enumerate(self.groups) if g.destination == HOME]
            unloaded = sum(cr[i] for i in home_bound)
            left = tuple(0 if i in home_bound else n for i, n in enumerate(cr))
            full = arrive == 0 and fuel >= inst.fuel_capacity and not unloaded
            end = arrive + (0 if full else d.refuel)
            key = (nd, left, sk)
            delivered = start_rocks - sum(nd) - sum(left)
            if key not in best or end < best[key][0]:
                best[key] = (end, delivered, list(acts))

        def expand(
            at: str,
            at_point: tuple[float, float] | None,
            t: int,
            acts: list[Action],
            nd: Vector,
            cr: Vector,
            sk: Vector,
        ) -> None:
            self.tick()
            key = (at, nd, cr, sk)
            if seen.get(key, t + 1) <= t:
                return  # reached sooner already, with the same rocks and stock
            seen[key] = t
            finish(at, at_point, t, acts, nd, cr, sk)
            room = inst.storage - sum(cr)
            for qi, q in enumerate(self.quarries):
                have = sk[qi] if self.bounded[qi] else room
                if q.name == at or have == 0 or room == 0:
                    continue
                wanted = [i for i in self.colour_groups[q.name] if nd[i] > 0]
                if not wanted:
                    continue
                done = t + self.leg(at, at_point, q.name) + d.collect
                if fuel - done < inst.travel_time(q.name, HOME):
                    continue
                for amounts in _splits([nd[i] for i in wanted], min(room, have)):
                    take = [0] * len(nd)
                    for i, n in zip(wanted, amounts, strict=True):
                        take[i] = n
                    nd2 = tuple(a - b for a, b in zip(nd, take, strict=True))
                    cr2 = tuple(a + b for a, b in zip(cr, take, strict=True))
                    sk2 = sk
                    if self.bounded[qi]:
                        sk2 = tuple(s - sum(amounts) if k == qi else s for k, s in enumerate(sk))
                    expand(
                        q.name, None, done, [*acts, (q.name, "collect", tuple(take))], nd2, cr2, sk2
                    )
            for site in self.sites:
                drop = tuple(
                    n if self.groups[i].destination == site else 0 for i, n in enumerate(cr)
                )
                if site == at or not any(drop):
                    continue
                done = t + self.leg(at, at_point, site) + d.deliver
                if fuel - done < inst.travel_time(site, HOME):
                    continue
                cr2 = tuple(a - b for a, b in zip(cr, drop, strict=True))
                expand(site, None, done, [*acts, (site, "deliver", drop)], nd, cr2, sk)

        expand(here, point, elapsed, prefix, need, carried, stock)
        return best

    # ------------------------------------------------------------------------------ plans

    def from_home(
        self, need: Vector, carried: Vector, stock: Vector
    ) -> tuple[tuple[int, int], list[list[Action]]]:
        """The best rest of a plan from home with a full tank: (rocks delivered negated,
        seconds) and its trips, each a list of actions; no trip at all is a plan too."""
        key = (need, carried, stock)
        if key in self.home_memo:
            return self.home_memo[key]
        best: tuple[tuple[int, int], list[list[Action]]] = ((0, 0), [])
        outcomes = self.trips(HOME, None, self.inst.fuel_capacity, 0, need, carried, stock, [])
        for (nd, cr, sk), (seconds, delivered, acts) in outcomes.items():
            if not acts:
                continue  # a trip that does nothing
            rest, trips = self.from_home(nd, cr, sk)
            cost = (rest[0] - delivered, rest[1] + seconds)
            if cost < best[0]:
                best = (cost, [acts, *trips])
        self.home_memo[key] = best
        return best

    def solve(self) -> tuple[tuple[int, int], list[list[Action]]]:
        """The optimum over every first trip (straight away, or by way of a martian met first)
        followed by the best rest from home."""
        inst = self.inst
        need = tuple(sum(inst.still_needed(inst.order(o)) for o in g.orders) for g in self.groups)
        carried = tuple(sum(inst.aboard.get(o, 0) for o in g.orders) for g in self.groups)
        # A quarry holding all that is wanted of its colour never runs short: its stock is
        # left out of the situations searched (kept at 0 and never checked).
        wanted = {
            c: sum(n for g, n in zip(self.groups, need, strict=True) if g.colour == c)
            for c in {g.colour for g in self.groups}
        }
        self.bounded = tuple(q.rocks < wanted.get(q.colour, 0) for q in self.quarries)
        stock = tuple(q.rocks if b else 0 for q, b in zip(self.quarries, self.bounded, strict=True))
        starts: list[tuple[str, tuple[float, float] | None, int, int, list[Action]]] = [
            ("start", None, 0, 0, [])
        ]
        for m in inst.martians:
            meet = inst.meeting(m.name)
            if meet is None:
                continue
            done = meet[0] + inst.durations.photograph
            if inst.fuel - done >= inst.seconds_between(meet[1], inst.home):
                starts.append((m.name, meet[1], done, m.value, [(m.name, "photograph", ())]))
        # At home with a full tank, going "home" first takes no time, so starting from home
        # is among these first trips.
        best: tuple[tuple[int, int], list[list[Action]]] | None = None
        for here, point, elapsed, value, prefix in starts:
            outcomes = self.trips(here, point, inst.fuel, elapsed, need, carried, stock, prefix)
            for (nd, cr, sk), (seconds, delivered, acts) in outcomes.items():
                rest, trips = self.from_home(nd, cr, sk)
                cost = (rest[0] - delivered, rest[1] + seconds - value)
                if best is None or cost < best[0]:
                    best = (cost, [acts, *trips])
        if best is None:
            raise PlannerError(
                f"{inst.name}: no plan: the robot cannot reach the home base with the "
                f"{inst.fuel} s of fuel it has",
                code="no_fuel",
            )
        return best

    # ------------------------------------------------------------------------------ output

    def stops(self, trips: list[list[Action]]) -> list[list[tuple[str, str, Mapping[str, int]]]]:
        """The trips' actions with each group's rocks handed to its orders, first order first."""
        inst = self.inst
        room = {o.name: inst.still_needed(o) for o in inst.orders}
        out: list[list[tuple[str, str, Mapping[str, int]]]] = []
        for acts in trips:
            stops: list[tuple[str, str, Mapping[str, int]]] = []
            for place, action, amounts in acts:
                rocks: dict[str, int] = {}
                if action == "collect":
                    for g, n in zip(self.groups, amounts, strict=True):
                        for o in g.orders:
                            k = min(n, room[o])
                            if k:
                                rocks[o] = k
                                room[o] -= k
                                n -= k
                stops.append((place, action, rocks))
            out.append(stops)
        return out


def _splits(limits: list[int], most: int) -> Iterator[tuple[int, ...]]:
    """Every way to take 1 to ``most`` rocks in all, at most ``limits[i]`` for group i."""
    ranges = [range(min(n, most) + 1) for n in limits]
    for amounts in itertools.product(*ranges):
        if 0 < sum(amounts) <= most:
            yield amounts


def reference_optimum(
    instance: TaskInstance, node_limit: int = DEFAULT_NODE_LIMIT
) -> ReferenceOptimum:
    """The true optimum of a small instance by exhaustive search, with a plan reaching it;
    :class:`ReferenceTooLarge` when the search would expand more than ``node_limit`` stops."""
    search = _Search(instance, node_limit)
    cost, trips = search.solve()
    plan = plan_from_stops(instance, search.stops(trips))
    return ReferenceOptimum(cost, -cost[0], plan, search.nodes)
