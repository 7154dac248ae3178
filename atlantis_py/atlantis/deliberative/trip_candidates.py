"""The trips a plan can be made of: which rocks a trip carries, from which quarries, and what
its route costs. The task planner's encoding chooses among them; the baseline builds its plans
from the same routes, so the two are compared on one model.

Rocks of an order travel together: an order is one *part* unless it is larger than the
storage, when it is split into full loads and a remainder. A trip carries parts whose rocks fit
the storage (less the rocks already aboard, on the first trip), each part from one quarry of its
colour, to their destinations. Rocks already aboard are delivered by the first trip, unless the
first trip only goes home; then they stay aboard and every later trip has less room.

Parts of one colour, size and destination are interchangeable (which order they belong to does
not change any route), so a trip is described by how many parts of each such *class* it carries,
and a home trip may be made several times. Two reductions keep the choice small without losing
the optimum: where every quarry of a colour holds enough rocks for all that colour's orders, a
trip keeps only its best choice of quarries; and a trip that costs at least as much as two trips
carrying the same parts between them is dropped.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass

from atlantis.deliberative.asp import Deadline, PlannerError
from atlantis.deliberative.task_instance import HOME, TaskInstance
from atlantis.deliberative.trip_routes import FIRST, TripRoute, at_home_full, trip_routes

__all__ = [
    "MAX_LOADS",
    "MAX_PARTS",
    "Part",
    "PartClass",
    "Trip",
    "TripSet",
    "candidate_trips",
    "first_loads",
    "grown_loads",
    "grown_trips",
    "order_parts",
]

MAX_PARTS = 20_000
"""The most parts (full loads and remainders) the orders may be split into."""

MAX_LOADS = 1_000_000
"""The most ways of loading a trip that are tried; beyond it an instance is refused as too
large (its candidates would not fit in memory or be grounded in reasonable time)."""


@dataclass(frozen=True)
class Part:
    """Rocks of one order that travel together."""

    name: str
    order: str
    colour: str
    count: int
    destination: str


@dataclass(frozen=True)
class PartClass:
    """Interchangeable parts: one colour, size and destination."""

    name: str
    colour: str
    count: int
    destination: str
    parts: tuple[Part, ...]


@dataclass(frozen=True)
class Trip:
    """A trip along ``route`` carrying, for each (class, quarry, n) of ``loads``, n parts of the
    class collected at the quarry."""

    kind: str  # "first" or "home"
    loads: tuple[tuple[PartClass, str, int], ...]
    route: TripRoute

    @property
    def load(self) -> int:
        """Rocks collected on the trip."""
        return sum(k.count * n for k, _, n in self.loads)

    @property
    def cost(self) -> int:
        """The route's duration less what its photograph is worth."""
        return self.route.duration - self.route.photo_value

    def quarry_use(self) -> dict[str, int]:
        """Rocks taken from each quarry."""
        use: dict[str, int] = {}
        for k, q, n in self.loads:
            use[q] = use.get(q, 0) + k.count * n
        return use

    def class_use(self) -> dict[str, int]:
        """Parts carried of each class."""
        use: dict[str, int] = {}
        for k, _, n in self.loads:
            use[k.name] = use.get(k.name, 0) + n
        return use


@dataclass(frozen=True)
class TripSet:
    """The classes of an instance's parts and the trips worth choosing among."""

    classes: tuple[PartClass, ...]
    trips: tuple[Trip, ...]


def order_parts(instance: TaskInstance) -> list[Part]:
    """Every order's rocks still to collect, in parts that fit the storage (at least one rock:
    an instance with no storage is refused when it is read)."""
    if instance.storage < 1:
        raise PlannerError(
            f"{instance.name}: the robot's storage is {instance.storage}; it must hold at "
            "least one rock",
            code="bad_value",
        )
    room = instance.storage
    loads = sum((instance.still_needed(o) + room - 1) // room for o in instance.orders)
    if loads > MAX_PARTS:
        # An instance built in code (or from facts) skips the file's limits: a trillion rocks
        # would otherwise be split into parts until memory ran out.
        raise PlannerError(
            f"{instance.name}: the orders need {loads} loads of at most {instance.storage} "
            f"rocks; the planner handles at most {MAX_PARTS}",
            code="instance_too_large",
        )
    parts = []
    for o in instance.orders:
        left = instance.still_needed(o)
        k = 0
        while left > 0:
            n = min(left, instance.storage)
            k += 1
            parts.append(Part(f"{o.name}_{k}", o.name, o.colour, n, o.destination))
            left -= n
    return parts


def part_classes(parts: list[Part]) -> list[PartClass]:
    """The parts grouped by colour, size and destination, in a fixed order."""
    groups: dict[tuple[str, int, str], list[Part]] = {}
    for p in parts:
        groups.setdefault((p.colour, p.count, p.destination), []).append(p)
    return [
        PartClass(f"k{i}", colour, count, dest, tuple(members))
        for i, ((colour, count, dest), members) in enumerate(sorted(groups.items()), 1)
    ]


def binding_colours(instance: TaskInstance, parts: list[Part]) -> frozenset[str]:
    """Colours where some quarry could run short: there the choice of quarry matters."""
    need: dict[str, int] = {}
    for p in parts:
        need[p.colour] = need.get(p.colour, 0) + p.count
    return frozenset(
        c
        for c in need
        if any(q.rocks < need[c] for q in instance.quarries if q.colour == c)
        or not any(q.colour == c for q in instance.quarries)
    )


Item = tuple[PartClass, str]  # a class collected at a quarry


def _loads(items: list[Item], room: int) -> Iterator[tuple[tuple[Item, int], ...]]:
    """Ways to fill ``room`` with items (each as many times as its class has parts), the
    empty way first; a class collected at two quarries never takes more parts than it has."""
    left = {id(k): len(k.parts) for k, _ in items}
    return _fill(items, room, 0, left)


def _fill(
    items: list[Item], room: int, start: int, left: dict[int, int]
) -> Iterator[tuple[tuple[Item, int], ...]]:
    """:func:`_loads` from item ``start`` on, with ``left`` parts of each class (by id) not
    yet taken: the parts a class has are shared out as the loads are built, rather than
    counted again in every load (the same loads, in the same order)."""
    yield ()
    for i in range(start, len(items)):
        k = items[i][0]
        key = id(k)
        most = min(left[key], room // k.count)
        for n in range(1, most + 1):
            left[key] -= n
            for rest in _fill(items, room - n * k.count, i + 1, left):
                yield ((items[i], n), *rest)
            left[key] += n


def first_loads(instance: TaskInstance) -> list[tuple[tuple[PartClass, str, int], ...]]:
    """Every way to load a first trip (the room left by the rocks aboard), as ``Trip.loads``,
    the empty way first, whatever the route: the loads a trip by way of a martian may carry
    wherever the martian is (replanning grounds them once). Stock is left to the planner;
    more than :data:`MAX_LOADS` is refused."""
    classes = part_classes(order_parts(instance))
    items = [
        (k, q.name)
        for k in classes
        for q in instance.quarries
        if q.colour == k.colour and q.rocks >= k.count
    ]
    out: list[tuple[tuple[PartClass, str, int], ...]] = []
    for loads in _loads(items, instance.storage - sum(instance.aboard.values())):
        if len(out) >= MAX_LOADS:
            raise PlannerError(
                f"{instance.name}: more than {MAX_LOADS} ways to load a trip; the instance is "
                "too large for the candidate trips",
                code="instance_too_large",
            )
        out.append(tuple((k, q, n) for (k, q), n in loads))
    return out


def grown_loads(
    items: list[Item], room: int, before: dict[str, int], with_empty: bool = False
) -> Iterator[tuple[tuple[PartClass, str, int], ...]]:
    """The ways to fill ``room`` with items that carry more parts of some class than
    ``before`` counts for it (none for a class not in it), as ``Trip.loads``: what an arriving
    order adds to the loads enumerated when the classes had ``before`` parts (``before`` empty:
    every load; ``with_empty``: the empty one too)."""
    if with_empty:
        yield ()
    # A load is its grown classes' items and the others': only the first need enumerating
    # with a test, and the others' loads for each room left are listed once.
    grown = [(k, q) for k, q in items if len(k.parts) > before.get(k.name, 0)]
    others = [(k, q) for k, q in items if len(k.parts) <= before.get(k.name, 0)]
    rest: dict[int, list[tuple[tuple[Item, int], ...]]] = {}
    for head in _loads(grown, room):
        use: dict[str, int] = {}
        for (k, _), n in head:
            use[k.name] = use.get(k.name, 0) + n
        if not any(n > before.get(c, 0) for c, n in use.items()):
            continue
        left = room - sum(k.count * n for (k, _), n in head)
        if left not in rest:
            rest[left] = list(_loads(others, left))
        for tail in rest[left]:
            yield tuple((k, q, n) for (k, q), n in (*head, *tail))


def grown_trips(
    instance: TaskInstance,
    classes: list[PartClass],
    before: dict[str, int],
    routes: dict[tuple[str, frozenset[str], frozenset[str]], TripRoute],
    kind: str,
    origin: str,
    room: int,
    fuel: int,
    also_sites: frozenset[str] = frozenset(),
    with_empty: bool = False,
) -> list[Trip]:
    """The trips from ``origin`` whose loads :func:`grown_loads` gives, along the routes given
    (keyed by origin, quarries and sites; ``also_sites`` are visited too: where rocks aboard
    go), within ``fuel`` and the quarries' stock, every choice of quarries kept: replanning
    grounds what an arriving order adds to the trips, not the trips again."""
    stock = {q.name: q.rocks for q in instance.quarries}
    items = [
        (k, q.name)
        for k in classes
        for q in instance.quarries
        if q.colour == k.colour and q.rocks >= k.count
    ]
    out: list[Trip] = []
    for loads in grown_loads(items, room, before, with_empty):
        quarries = frozenset(q for _, q, _ in loads)
        sites = frozenset(k.destination for k, _, _ in loads if k.destination != HOME)
        route = routes.get((origin, quarries, sites | also_sites))
        if route is None or route.fuel_needed > fuel:
            continue
        trip = Trip(kind, loads, route)
        if any(stock[q] < n for q, n in trip.quarry_use().items()):
            continue
        out.append(trip)
    return out


def candidate_trips(
    instance: TaskInstance,
    deadline: Deadline | None = None,
    kinds: tuple[str, ...] = ("first", "home"),
    every_colour_binding: bool = False,
    first_fuel: int | None = None,
) -> TripSet:
    """Every trip a plan may use: first trips from the start (and by way of each martian it can
    catch), home trips from the base, within fuel, storage and quarry stock. ``deadline`` stops
    the enumeration when its time is up; more than :data:`MAX_LOADS` loads is refused.
    ``kinds`` limits the trips to first or home ones; ``every_colour_binding`` keeps every
    choice of quarries, as if any could run short (for replanning after stock drops);
    ``first_fuel`` is the fuel first trips must fit (the instance's by default; replanning
    keeps every first trip a full tank allows, and the fuel there is switches them on)."""
    deadline = deadline or Deadline(None)
    parts = order_parts(instance)
    classes = part_classes(parts)
    binding = binding_colours(instance, parts)
    if every_colour_binding:
        binding = frozenset(k.colour for k in classes)
    routes = {(r.origin, r.quarries, r.sites): r for r in trip_routes(instance, deadline)}
    items = [
        (k, q.name)
        for k in classes
        for q in instance.quarries
        if q.colour == k.colour and q.rocks >= k.count
    ]
    aboard = sum(instance.aboard.values())
    aboard_sites = frozenset(
        instance.order(o).destination
        for o, n in instance.aboard.items()
        if n > 0 and instance.order(o).destination != HOME
    )
    first_origins = sorted({origin for origin, _, _ in routes} - {HOME})
    stock = {q.name: q.rocks for q in instance.quarries}
    fuel_first = instance.fuel if first_fuel is None else first_fuel
    trips: list[Trip] = []
    tried = 0
    for kind, origins, room, fuel in (
        ("first", first_origins, instance.storage - aboard, fuel_first),
        ("home", [HOME], instance.storage, instance.fuel_capacity),
    ):
        if kind not in kinds:
            continue
        for origin in origins:
            # At home with a full tank the first trip is just a home trip: it is left empty.
            only_empty = kind == "first" and origin == FIRST and at_home_full(instance)
            best: dict[tuple[object, ...], Trip] = {}
            for loads in _loads(items, room):
                tried += 1
                if tried % 4096 == 0:
                    deadline.check("generating the candidate trips")
                if tried > MAX_LOADS:
                    raise PlannerError(
                        f"{instance.name}: more than {MAX_LOADS} ways to load a trip; the "
                        "instance is too large for the candidate trips (fewer orders or "
                        "colours, or a smaller storage)",
                        code="instance_too_large",
                    )
                if (kind == "home" and not loads) or (only_empty and loads):
                    continue
                quarries = frozenset(q for (_, q), _ in loads)
                sites = frozenset(k.destination for (k, _), _ in loads if k.destination != HOME)
                if kind == "first":
                    sites |= aboard_sites
                route = routes.get((origin, quarries, sites))
                if route is None or route.fuel_needed > fuel:
                    continue
                trip = Trip(kind, tuple((k, q, n) for (k, q), n in loads), route)
                if any(stock[q] < n for q, n in trip.quarry_use().items()):
                    continue
                key = _variant_key(trip, binding)
                if key not in best or trip.cost < best[key].cost:
                    best[key] = trip
            trips.extend(best.values())
    if aboard and aboard_sites and "first" in kinds:
        # The first trip that only goes home keeps the rocks aboard for sites.
        home_only = routes.get((FIRST, frozenset(), frozenset()))
        if home_only is not None and home_only.fuel_needed <= fuel_first:
            trips.append(Trip("first", (), home_only))
    kept = _undominated(trips, binding)
    return TripSet(tuple(classes), tuple(kept))


def _variant_key(trip: Trip, binding: frozenset[str]) -> tuple[object, ...]:
    """Trips with one key differ only in quarries that cannot run short: keep the cheapest."""
    classes = tuple(sorted(trip.class_use().items()))
    use = tuple(sorted((k.name, q, n) for k, q, n in trip.loads if k.colour in binding))
    return (trip.route.origin, classes, use, trip.route.sites)


def _undominated(trips: list[Trip], binding: frozenset[str]) -> list[Trip]:
    """Drop trips that two trips carrying the same parts between them do as cheaply."""
    cheapest: dict[tuple[str, tuple[tuple[str, int], ...]], int] = {}
    for t in trips:
        key = (t.route.origin, tuple(sorted(t.class_use().items())))
        cheapest[key] = min(cheapest.get(key, t.cost), t.cost)
    kept = []
    for t in trips:
        use = sorted(t.class_use().items())
        if sum(n for _, n in use) < 2 or any(k.colour in binding for k, _, _ in t.loads):
            kept.append(t)
            continue
        dominated = False
        for split in itertools.product(*(range(n + 1) for _, n in use)):
            ours = tuple((c, m) for (c, _), m in zip(use, split, strict=True) if m)
            rest = tuple((c, n - m) for (c, n), m in zip(use, split, strict=True) if n - m)
            if not ours or not rest:
                continue
            a = cheapest.get((t.route.origin, ours))
            b = cheapest.get((HOME, rest))
            if a is not None and b is not None and a + b <= t.cost:
                dominated = True
                break
        if not dominated:
            kept.append(t)
    return kept
