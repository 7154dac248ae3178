"""Trips and their best routes: the geometry the task planner and its baseline share.

Fuel burns with time and the home base refills it, so a plan is a sequence of *trips*, each
ending at home. The first starts where the robot is (with the fuel it has, perhaps by way of a
martian to photograph); the others start at home with a full tank. A trip collects rocks at some
quarries and then delivers them at some sites (rocks for the home base are unloaded when it gets
back). For every set of quarries and sites a trip might visit, :func:`trip_routes` finds the
quickest route, its duration and the fuel it needs at departure so that at every stop the robot
can still reach home. Where travel times obey the triangle inequality that fuel is the duration;
with the navigation layer's estimates it may be more.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

from atlantis.deliberative.asp import Deadline, PlannerError
from atlantis.deliberative.task_instance import HOME, TaskInstance

__all__ = [
    "FIRST",
    "MAX_QUARRIES",
    "MAX_SITES",
    "TripRoute",
    "at_home_full",
    "leg_times",
    "relevant_places",
    "trip_routes",
    "world_legs",
]

MAX_QUARRIES = 14
"""The most quarries a route search visits: the search is exponential in them (Held-Karp)."""

MAX_SITES = 6
"""The most delivery sites a route search orders: it tries every ordering of them."""

FIRST = "start"
"""The origin of the first trip: the robot's position."""


@dataclass(frozen=True)
class TripRoute:
    """The quickest route of a trip that visits exactly ``quarries`` then ``sites``.

    ``origin`` is ``start``, ``home`` or the name of the martian photographed first; ``stops``
    are the places in the order visited after the origin (a martian's name for its intercept),
    ending at home; ``duration`` counts travel, the actions, and unloading and refuelling at
    the end; ``fuel_needed`` is the fuel at departure that keeps home within reach throughout.
    """

    origin: str
    quarries: frozenset[str]
    sites: frozenset[str]
    stops: tuple[str, ...]
    duration: int
    fuel_needed: int
    photo_value: int = 0

    @property
    def places(self) -> frozenset[str]:
        """The quarries and sites visited."""
        return self.quarries | self.sites


def relevant_places(instance: TaskInstance) -> tuple[list[str], list[str]]:
    """Quarries with rocks of a colour still wanted, and sites some order goes to."""
    colours = {o.colour for o in instance.orders if instance.still_needed(o) > 0}
    quarries = [q.name for q in instance.quarries if q.colour in colours and q.rocks > 0]
    wanted = {o.destination for o in instance.orders} - {HOME}
    sites = [s.name for s in instance.sites if s.name in wanted]
    return quarries, sites


def _origins(instance: TaskInstance) -> list[tuple[str, int, str, int]]:
    """(origin name, seconds already spent, place the route goes on from, photo value)."""
    out = [(FIRST, 0, "start", 0), (HOME, 0, HOME, 0)]
    for m in instance.martians:
        meet = instance.meeting(m.name)
        if meet is not None:
            out.append((m.name, meet[0] + instance.durations.photograph, m.name, m.value))
    return out


def trip_routes(
    instance: TaskInstance,
    deadline: Deadline | None = None,
    origins: frozenset[str] | None = None,
    world: dict[tuple[str, str], int] | None = None,
) -> list[TripRoute]:
    """Every trip worth considering, with its quickest route: from the start, from each martian
    intercept and from home, over every subset of the relevant quarries and sites (``origins``:
    from those origins only). More than :data:`MAX_QUARRIES` quarries or :data:`MAX_SITES`
    sites is refused; ``deadline`` stops the search when its time is up; ``world``: the legs
    between the world's places, as :func:`leg_times` takes them."""
    quarries, sites = relevant_places(instance)
    if len(quarries) > MAX_QUARRIES or len(sites) > MAX_SITES:
        raise PlannerError(
            f"{instance.name}: {len(quarries)} quarries and {len(sites)} sites are in use; the "
            f"route search handles at most {MAX_QUARRIES} quarries and {MAX_SITES} sites",
            code="instance_too_large",
        )
    deadline = deadline or Deadline(None)
    d = instance.durations
    travel = leg_times(instance, world)

    # Orderings of every subset of sites, visited after the quarries (few sites: enumerate).
    site_orders: dict[frozenset[str], list[tuple[str, ...]]] = {}
    for k in range(len(sites) + 1):
        for subset in itertools.combinations(sites, k):
            site_orders[frozenset(subset)] = list(itertools.permutations(subset))
    routes: list[TripRoute] = []
    for origin, spent, place, value in _origins(instance):
        if origins is not None and origin not in origins:
            continue
        # Held-Karp over the quarries: best[(mask, last)] = (elapsed, path).
        best: dict[tuple[int, int], tuple[int, tuple[str, ...]]] = {}
        for i, q in enumerate(quarries):
            best[(1 << i, i)] = (spent + travel(place, q) + d.collect, (q,))
        for mask in range(1, 1 << len(quarries)):
            if mask % 256 == 0:
                deadline.check("searching the routes of the candidate trips")
            for i in _bits(mask):
                here = best.get((mask, i))
                if here is None:
                    continue
                for j in range(len(quarries)):
                    if mask & (1 << j):
                        continue
                    key = (mask | (1 << j), j)
                    t = here[0] + travel(quarries[i], quarries[j]) + d.collect
                    if key not in best or t < best[key][0]:
                        best[key] = (t, (*here[1], quarries[j]))
        by_mask: dict[int, list[tuple[int, tuple[str, ...]]]] = {0: [(spent, ())]}
        for (mask, _), entry in best.items():
            by_mask.setdefault(mask, []).append(entry)
        for mask, entries in sorted(by_mask.items()):
            deadline.check("searching the routes of the candidate trips")
            chosen = frozenset(quarries[i] for i in _bits(mask))
            for site_set, orderings in site_orders.items():
                route = _best_route(entries, orderings, place, spent, travel, instance)
                if route is None:
                    continue
                stops, duration, fuel = route
                if origin != FIRST and origin != HOME:
                    stops = (origin, *stops)
                if origin == FIRST and not chosen and not site_set and at_home_full(instance):
                    duration = 0  # already home with a full tank: the first trip is no trip
                routes.append(TripRoute(origin, chosen, site_set, stops, duration, fuel, value))
    return routes


def leg_times(
    instance: TaskInstance, world: dict[tuple[str, str], int] | None = None
) -> Callable[[str, str], int]:
    """Travel seconds between named places, a martian's name standing for where the robot meets
    it (over unknown ground: the navigation layer has no estimate for a moving target).
    ``world``: the legs between places other than the start, from :func:`world_legs` of an
    instance with the same places, speed and travel estimates, taken as they are."""
    places = instance.places
    named = list(places)
    # Computed once: the route search asks for these legs hundreds of thousands of times.
    # (as instance.travel_time, with the places looked up once rather than on every leg)
    given = instance.travel
    table = dict(world) if world is not None else {}
    for a in named:
        for b in named:
            if world is not None and a != FIRST and b != FIRST:
                continue
            if a == b:
                table[a, b] = 0
                continue
            known = given.get((a, b), given.get((b, a)))
            table[a, b] = (
                known if known is not None else instance.seconds_between(places[a], places[b])
            )
    for m in instance.martians:
        meet = instance.meeting(m.name)
        if meet is not None:
            for b in named:
                seconds = instance.seconds_between(meet[1], places[b])
                table[m.name, b] = table[b, m.name] = seconds
            table[m.name, m.name] = 0

    def travel(a: str, b: str) -> int:
        return table[a, b]

    return travel


def world_legs(instance: TaskInstance) -> dict[tuple[str, str], int]:
    """The legs of :func:`leg_times` between places other than the start (home, quarries,
    sites): they stay while the robot and the martians move."""
    table = {}
    travel = leg_times(replace(instance, martians=()))
    for a in instance.places:
        for b in instance.places:
            if a != FIRST and b != FIRST:
                table[a, b] = travel(a, b)
    return table


def at_home_full(instance: TaskInstance) -> bool:
    """The robot is at the home base with a full tank and nothing aboard: its first trip is
    then just another home trip."""
    return (
        instance.travel_time("start", HOME) == 0
        and instance.fuel >= instance.fuel_capacity
        and not any(instance.aboard.values())
    )


def _best_route(
    entries: Iterable[tuple[int, tuple[str, ...]]],
    orderings: list[tuple[str, ...]],
    origin_place: str,
    spent: int,
    travel: Callable[[str, str], int],
    instance: TaskInstance,
) -> tuple[tuple[str, ...], int, int] | None:
    """The quickest completion (sites, then home) over the quarry paths given."""
    d = instance.durations
    choice: tuple[int, tuple[str, ...]] | None = None
    for elapsed, path in entries:
        last = path[-1] if path else origin_place
        for sites in orderings:
            t, here = elapsed, last
            for s in sites:
                t += travel(here, s) + d.deliver
                here = s
            t += travel(here, HOME)
            if choice is None or t < choice[0]:
                choice = (t, (*path, *sites, HOME))
    if choice is None:
        return None
    total, stops = choice
    return stops, total + d.refuel, _fuel_needed(stops, spent, origin_place, travel, instance)


def _fuel_needed(
    stops: tuple[str, ...],
    spent: int,
    origin_place: str,
    travel: Callable[[str, str], int],
    instance: TaskInstance,
) -> int:
    """Fuel at departure that leaves, after every action, enough to drive straight home;
    ``spent`` is the time already taken at ``origin_place`` (meeting a martian)."""
    d = instance.durations
    elapsed, need = spent, spent + travel(origin_place, HOME)
    here = origin_place
    quarries = {q.name for q in instance.quarries}
    for s in stops:
        elapsed += travel(here, s)
        if s in quarries:
            elapsed += d.collect
        elif s != HOME:
            elapsed += d.deliver
        need = max(need, elapsed + travel(s, HOME))
        here = s
    return need


def _bits(mask: int) -> list[int]:
    return [i for i in range(mask.bit_length()) if mask >> i & 1]
