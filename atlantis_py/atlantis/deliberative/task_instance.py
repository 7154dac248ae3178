"""A task-planning problem of Experiment 3 (thesis 5.4.3): where the robot is, its fuel and storage,
the quarries, the sample orders, the martians, and the travel times between places.

Instances are TOML files (``planners/asp/instances/task_*.toml``; the format is in
``docs/planners.md``) or are read off the fact database by the planning process. Travel times
come from the navigation layer's estimates where the instance gives them (``[[travel]]``) and
otherwise from straight-line distance, speed and a detour factor. Times and fuel are whole
seconds: fuel burns with time, one second of fuel a second, moving or not.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from atlantis.deliberative.asp import PlannerError, located_failure
from atlantis.deliberative.sources import is_table, read_source, reject_unknown, toml_table

__all__ = [
    "HOME",
    "MAX_COORDINATE",
    "MAX_ROCKS",
    "MAX_SECONDS",
    "TASK_FACT_PATTERNS",
    "TOML_SCHEMA",
    "Durations",
    "InstanceError",
    "Martian",
    "Order",
    "Quarry",
    "Site",
    "TaskInstance",
    "intercept",
    "load_task_instance",
    "task_instance_toml",
]

HOME = "home"
"""The name of the home base, where the robot refuels and unloads."""

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class InstanceError(PlannerError):
    """A task instance that is malformed: names the file, the line and what was expected."""


@dataclass(frozen=True)
class Quarry:
    """A rock quarry: the colour it yields and how many rocks it has now."""

    name: str
    colour: str
    rocks: int
    position: tuple[float, float]


@dataclass(frozen=True)
class Site:
    """A delivery site other than the home base."""

    name: str
    position: tuple[float, float]


@dataclass(frozen=True)
class Order:
    """A sample order: ``count`` rocks of ``colour`` to ``destination`` (a site or ``home``)."""

    name: str
    colour: str
    count: int
    destination: str


@dataclass(frozen=True)
class Martian:
    """A martian as the orbiter reports it: where, how fast, and what a photograph is worth
    (in seconds of the robot's time, the currency of the planner's objective)."""

    name: str
    position: tuple[float, float]
    velocity: tuple[float, float]
    value: int


@dataclass(frozen=True)
class Durations:
    """Seconds each action takes: collecting at a quarry, delivering at a site, unloading and
    refuelling at the home base, photographing a martian."""

    collect: int = 30
    deliver: int = 20
    refuel: int = 60
    photograph: int = 10


@dataclass(frozen=True)
class TaskInstance:
    """One planning problem. ``aboard`` maps orders to rocks already carried for them."""

    position: tuple[float, float]
    fuel: int
    fuel_capacity: int
    storage: int
    home: tuple[float, float]
    quarries: tuple[Quarry, ...]
    orders: tuple[Order, ...]
    sites: tuple[Site, ...] = ()
    martians: tuple[Martian, ...] = ()
    aboard: Mapping[str, int] = field(default_factory=dict)
    speed: float = 0.1
    detour: float = 1.3
    durations: Durations = Durations()
    travel: Mapping[tuple[str, str], int] = field(default_factory=dict)
    name: str = "instance"

    # ------------------------------------------------------------------------------ places

    @property
    def places(self) -> dict[str, tuple[float, float]]:
        """Every named place and its position: the start, home, quarries and sites."""
        out = {"start": self.position, HOME: self.home}
        out.update({q.name: q.position for q in self.quarries})
        out.update({s.name: s.position for s in self.sites})
        return out

    def seconds_between(self, a: tuple[float, float], b: tuple[float, float]) -> int:
        """Travel time over unknown ground: straight-line distance, detour factor, speed."""
        return math.ceil(math.dist(a, b) * self.detour / self.speed - 1e-9)

    def travel_time(self, a: str, b: str) -> int:
        """Seconds from place a to place b: the navigation layer's estimate when the instance
        gives one, else :meth:`seconds_between` their positions."""
        if a == b:
            return 0
        given = self.travel.get((a, b), self.travel.get((b, a)))
        if given is not None:
            return given
        places = self.places
        return self.seconds_between(places[a], places[b])

    def quarry(self, name: str) -> Quarry:
        """The quarry of that name."""
        return next(q for q in self.quarries if q.name == name)

    def order(self, name: str) -> Order:
        """The order of that name."""
        return next(o for o in self.orders if o.name == name)

    def still_needed(self, order: Order) -> int:
        """Rocks of an order still to be collected (those aboard are on their way)."""
        return max(0, order.count - self.aboard.get(order.name, 0))

    def meeting(self, martian: str) -> tuple[int, tuple[float, float]] | None:
        """When (whole seconds from now) and where the robot, setting off now, can meet a
        martian; None if it cannot catch it."""
        m = next(m for m in self.martians if m.name == martian)
        meet = intercept(self.position, self.speed / self.detour, m.position, m.velocity)
        if meet is None:
            return None
        return round(meet[0]), meet[1]


def intercept(
    start: tuple[float, float],
    speed: float,
    position: tuple[float, float],
    velocity: tuple[float, float],
) -> tuple[float, tuple[float, float]] | None:
    """The earliest time and place a robot at ``start`` moving at ``speed`` meets a martian
    moving in a straight line; None if it is too fast to catch. (Martians bounce and turn now
    and then, so an intercept is only worth planning as the next thing to do.)"""
    dx, dy = position[0] - start[0], position[1] - start[1]
    vx, vy = velocity
    # |d + v t| = speed t  =>  (v.v - s^2) t^2 + 2 (d.v) t + d.d = 0
    a = vx * vx + vy * vy - speed * speed
    b = 2.0 * (dx * vx + dy * vy)
    c = dx * dx + dy * dy
    if abs(a) < 1e-12:
        if b >= 0.0:
            return None if c > 0.0 else (0.0, position)
        t = -c / b
    else:
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return None
        roots = sorted(((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)))
        ahead = [t for t in roots if t >= 0.0]
        if not ahead:
            return None
        t = ahead[0]
    return t, (position[0] + vx * t, position[1] + vy * t)


# ----------------------------------------------------------------------------- TOML files


class _Locator:
    """Finds the line of a table or key in a TOML text, so errors can point at it."""

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()

    def table(self, header: str, index: int = 0) -> int:
        seen = -1
        pattern = re.compile(r"^\s*\[\[?\s*" + re.escape(header) + r"\s*\]\]?\s*(#.*)?$")
        for n, line in enumerate(self.lines, 1):
            if pattern.match(line):
                seen += 1
                if seen == index:
                    return n
        return 1

    def key(self, header: str | None, index: int, key: str) -> int:
        start = self.table(header, index) if header else 1
        pattern = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for n in range(start, len(self.lines) + 1):
            line = self.lines[n - 1]
            if n > start and header and line.lstrip().startswith("["):
                break
            if pattern.match(line):
                return n
        return start


TOML_SCHEMA: dict[str, tuple[str, dict[str, str]]] = {
    "robot": (
        "TaskInstance",
        {
            "position": "position",
            "fuel": "fuel",
            "fuel_capacity": "fuel_capacity",
            "storage": "storage",
            "speed": "speed",
            "detour": "detour",
        },
    ),
    "durations": (
        "Durations",
        {k: k for k in ("collect", "deliver", "refuel", "photograph")},
    ),
    "quarry": ("Quarry", {k: k for k in ("name", "colour", "rocks", "position")}),
    "site": ("Site", {k: k for k in ("name", "position")}),
    "order": ("Order", {k: k for k in ("name", "colour", "count", "destination")}),
    "martian": ("Martian", {k: k for k in ("name", "position", "velocity", "value")}),
    "aboard": ("aboard", {"order": "key", "count": "value"}),
    "travel": ("travel", {"from": "key[0]", "to": "key[1]", "seconds": "value"}),
}
"""The one definition of the instance format: every TOML table, the record it fills and, for
each of its keys, the record's field (``aboard`` and ``travel`` fill mappings of the instance).
The reader's accepted keys are made from it; ``tests/test_task_planner.py`` checks it against
the dataclasses, the writer, the fact-database reader and writer and the encodings' facts."""

TASK_FACT_PATTERNS: dict[str, str] = {
    "position": "(robot-at ?x ?y)",
    "fuel": "(fuel ?seconds)",
    "fuel_capacity": "(fuel-capacity ?seconds)",
    "storage": "(storage-capacity ?rocks)",
    "home": "(home ?x ?y)",
    "speed": "(robot-speed ?mps)",
    "detour": "(detour-factor ?f)",
    "durations": "(duration ?action ?seconds)",
    "quarries": "(quarry ?name ?colour ?rocks ?x ?y)",
    "sites": "(site ?name ?x ?y)",
    "orders": "(order ?name ?colour ?count ?destination)",
    "martians": "(martian ?name ?x ?y ?vx ?vy ?value)",
    "aboard": "(aboard ?order ?count)",
    "travel": "(travel ?from ?to ?seconds)",
}
"""The fact-database form of each field of :class:`TaskInstance` (all but its name), as the
task-planner process reads it and ``task_instance_facts`` writes it."""

_TABLES: dict[str, frozenset[str]] = {t: frozenset(keys) for t, (_, keys) in TOML_SCHEMA.items()}
"""Every table of the format and its keys; anything else is a typo and refused."""

Bounds = tuple[float, float]

_ARRAYS = frozenset({"quarry", "site", "order", "martian", "aboard", "travel"})

MAX_COORDINATE = 100_000.0
"""The largest magnitude of a position or velocity component (m, m/s)."""

MAX_SECONDS = 10_000_000
"""The largest number of seconds (fuel, durations, travel, a martian's value): the planner's
sums of them must fit clingo's 32-bit integers."""

MAX_ROCKS = 10_000
"""The most rocks an order, a quarry or the storage may hold."""


class _Reader:
    def __init__(self, path: str, text: str) -> None:
        self.path = path
        self.text = text
        self.where = _Locator(text)

    def fail(self, line: int, message: str, code: str = "bad_value") -> InstanceError:
        return InstanceError(f"{self.path}:{line}: {message}", self.path, line, 1, code=code)

    def failure(self, code: str, line: int, column: int, message: str) -> InstanceError:
        return InstanceError(
            f"{self.path}:{line}:{column}: {message}", self.path, line, column, code=code
        )

    def table_of(self, data: Mapping[str, Any], header: str) -> list[dict[str, Any]]:
        """The entries of a table (one for [header], each for [[header]]), checked for type
        and for unknown keys."""
        value = data.get(header, [] if header in _ARRAYS else {})
        entries = value if header in _ARRAYS else [value]
        if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
            shape = f"[[{header}]] tables" if header in _ARRAYS else f"a [{header}] table"
            raise self.fail(self.where.key(None, 0, header), f"{header}: expected {shape}")
        for i, entry in enumerate(entries):
            reject_unknown(
                entry,
                _TABLES[header],
                f"[{header}]" if header not in _ARRAYS else f"[[{header}]]",
                functools.partial(self.where.key, header, i),
                self.failure,
            )
        return entries

    def get(
        self, table: Mapping[str, Any], header: str | None, index: int, key: str, kind: str
    ) -> Any:
        what = (f"[[{header}]] " if header in _ARRAYS else f"[{header}] ") if header else ""
        if key not in table:
            line = self.where.table(header, index) if header else 1
            raise self.fail(line, f"{what}{key} is missing; expected {kind}")
        value = table[key]
        line = self.where.key(header, index, key)
        if kind == "a name":
            if not isinstance(value, str) or not _NAME.match(value):
                raise self.fail(line, f"{what}{key} = {value!r}: expected {kind} (a-z, 0-9, _)")
            return value
        if kind.startswith("a whole number"):
            most = MAX_ROCKS if "rocks" in kind else MAX_SECONDS
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= most:
                raise self.fail(line, f"{what}{key} = {value!r}: expected {kind} from 0 to {most}")
            return value
        if kind == "a positive number":
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
                raise self.fail(line, f"{what}{key} = {value!r}: expected {kind}")
            return float(value)
        if kind == "a point [x, y]":
            ok = (
                isinstance(value, list)
                and len(value) == 2
                and all(
                    isinstance(v, (int, float))
                    and not isinstance(v, bool)
                    and abs(v) <= MAX_COORDINATE
                    for v in value
                )
            )
            if not ok:
                raise self.fail(
                    line, f"{what}{key} = {value!r}: expected {kind} within ±{MAX_COORDINATE:g}"
                )
            return (float(value[0]), float(value[1]))
        raise AssertionError(kind)

    def number(
        self, table: Mapping[str, Any], header: str, key: str, default: float, bounds: Bounds
    ) -> float:
        """An optional real field within bounds (low, high)."""
        low, high = bounds
        value = table.get(key, default)
        real = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not real or not low <= value <= high:
            raise self.fail(
                self.where.key(header, 0, key),
                f"[{header}] {key} = {value!r}: expected a number from {low:g} to {high:g}",
            )
        return float(value)


def load_task_instance(path: str | Path) -> TaskInstance:
    """Read a task instance file; :class:`InstanceError` names the file and line of a mistake
    (a missing or unreadable file, a byte that is not UTF-8, one larger than 16 MiB)."""
    p = Path(path)
    text = read_source(p, located_failure(str(p), InstanceError))
    return parse_task_instance(text, str(p), p.stem)


def parse_task_instance(text: str, filename: str = "<instance>", name: str = "") -> TaskInstance:
    """Parse the TOML text of a task instance; every mistake is an :class:`InstanceError`
    naming the file, the line and what was expected."""
    r = _Reader(filename, text)
    data = toml_table(text, r.failure)
    reject_unknown(
        data,
        frozenset(_TABLES) | {"home"},
        "the instance",
        lambda k: r.where.table(k) if is_table(data[k]) else r.where.key(None, 0, k),
        r.failure,
    )
    if not isinstance(data.get("robot"), dict):
        raise r.fail(1, "no [robot] table; expected position, fuel, fuel_capacity and storage")
    (robot,) = r.table_of(data, "robot")
    position = r.get(robot, "robot", 0, "position", "a point [x, y]")
    capacity = r.get(robot, "robot", 0, "fuel_capacity", "a whole number of seconds")
    fuel = robot.get("fuel", capacity)
    if isinstance(fuel, bool) or not isinstance(fuel, int) or not 0 <= fuel <= capacity:
        raise r.fail(
            r.where.key("robot", 0, "fuel"),
            f"[robot] fuel = {fuel!r}: expected a whole number of seconds up to fuel_capacity",
        )
    storage = r.get(robot, "robot", 0, "storage", "a whole number of rocks")
    if storage < 1:
        raise r.fail(
            r.where.key("robot", 0, "storage"),
            "[robot] storage = 0: expected at least 1 rock (a robot that holds none delivers none)",
        )
    speed = r.number(robot, "robot", "speed", 0.1, (0.01, 100.0))
    detour = r.number(robot, "robot", "detour", 1.3, (1.0, 10.0))
    home = r.get(data, None, 0, "home", "a point [x, y]")

    names: set[str] = {HOME, "start"}

    def fresh(n: str, header: str, i: int) -> str:
        if n in names:
            raise r.fail(r.where.key(header, i, "name"), f"[[{header}]] name {n!r} is taken")
        names.add(n)
        return n

    quarries = []
    for i, q in enumerate(r.table_of(data, "quarry")):
        quarries.append(
            Quarry(
                fresh(r.get(q, "quarry", i, "name", "a name"), "quarry", i),
                r.get(q, "quarry", i, "colour", "a name"),
                r.get(q, "quarry", i, "rocks", "a whole number of rocks"),
                r.get(q, "quarry", i, "position", "a point [x, y]"),
            )
        )
    sites = []
    for i, s in enumerate(r.table_of(data, "site")):
        sites.append(
            Site(
                fresh(r.get(s, "site", i, "name", "a name"), "site", i),
                r.get(s, "site", i, "position", "a point [x, y]"),
            )
        )
    destinations = {HOME} | {s.name for s in sites}
    orders = []
    for i, o in enumerate(r.table_of(data, "order")):
        order = Order(
            fresh(r.get(o, "order", i, "name", "a name"), "order", i),
            r.get(o, "order", i, "colour", "a name"),
            r.get(o, "order", i, "count", "a whole number of rocks"),
            str(o.get("destination", HOME)),
        )
        if order.destination not in destinations:
            raise r.fail(
                r.where.key("order", i, "destination"),
                f"[[order]] destination {order.destination!r}: expected home or one of the "
                f"[[site]] names {sorted(destinations - {HOME})}",
            )
        if order.count < 1:
            raise r.fail(r.where.key("order", i, "count"), "[[order]] count must be at least 1")
        orders.append(order)
    martians = []
    for i, m in enumerate(r.table_of(data, "martian")):
        martians.append(
            Martian(
                fresh(r.get(m, "martian", i, "name", "a name"), "martian", i),
                r.get(m, "martian", i, "position", "a point [x, y]"),
                r.get(m, "martian", i, "velocity", "a point [x, y]"),
                r.get(m, "martian", i, "value", "a whole number of seconds"),
            )
        )
    order_names = {o.name: o for o in orders}
    aboard: dict[str, int] = {}
    for i, a in enumerate(r.table_of(data, "aboard")):
        oname = r.get(a, "aboard", i, "order", "a name")
        count = r.get(a, "aboard", i, "count", "a whole number of rocks")
        if oname not in order_names:
            raise r.fail(r.where.key("aboard", i, "order"), f"[[aboard]] names no order {oname!r}")
        if count > order_names[oname].count:
            raise r.fail(r.where.key("aboard", i, "count"), "[[aboard]] more rocks than ordered")
        aboard[oname] = aboard.get(oname, 0) + count
    if sum(aboard.values()) > storage:
        raise r.fail(r.where.table("aboard"), "[[aboard]] more rocks than the storage holds")
    travel: dict[tuple[str, str], int] = {}
    for i, t in enumerate(r.table_of(data, "travel")):
        a = r.get(t, "travel", i, "from", "a name")
        b = r.get(t, "travel", i, "to", "a name")
        if a not in names or b not in names:
            raise r.fail(r.where.table("travel", i), f"[[travel]] {a} -> {b}: unknown place")
        travel[(a, b)] = r.get(t, "travel", i, "seconds", "a whole number of seconds")
    (dur,) = r.table_of(data, "durations")
    durations = Durations(
        **{
            k: r.get(dur, "durations", 0, k, "a whole number of seconds")
            for k in ("collect", "deliver", "refuel", "photograph")
            if k in dur
        }
    )
    instance = TaskInstance(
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
        name=name or "instance",
    )
    _check_travel_fits(instance, r)
    return instance


def _check_travel_fits(instance: TaskInstance, r: _Reader) -> None:
    """Refuse distances so long, at the speed given, that travel times would overflow the
    planner's integers."""
    places = instance.places
    names = list(places)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            seconds = instance.travel_time(a, b)
            if seconds > MAX_SECONDS:
                raise r.fail(
                    r.where.table("robot"),
                    f"travel from {a} to {b} takes {seconds} s at [robot] speed "
                    f"{instance.speed} m/s; expected at most {MAX_SECONDS} s (places nearer "
                    "together, or a higher speed)",
                )


def _point(p: tuple[float, float]) -> str:
    return f"[{p[0]:.2f}, {p[1]:.2f}]"


def task_instance_toml(instance: TaskInstance, comment: str = "") -> str:
    """The TOML text of an instance (what :func:`load_task_instance` reads back)."""
    out = [f"# {line}".rstrip() for line in comment.splitlines()]
    out += [
        f"home = {_point(instance.home)}",
        "",
        "[robot]",
        f"position = {_point(instance.position)}",
        f"fuel = {instance.fuel}",
        f"fuel_capacity = {instance.fuel_capacity}",
        f"storage = {instance.storage}",
        f"speed = {instance.speed}",
        f"detour = {instance.detour}",
        "",
        "[durations]",
        f"collect = {instance.durations.collect}",
        f"deliver = {instance.durations.deliver}",
        f"refuel = {instance.durations.refuel}",
        f"photograph = {instance.durations.photograph}",
    ]
    for q in instance.quarries:
        out += ["", "[[quarry]]", f'name = "{q.name}"', f'colour = "{q.colour}"']
        out += [f"rocks = {q.rocks}", f"position = {_point(q.position)}"]
    for s in instance.sites:
        out += ["", "[[site]]", f'name = "{s.name}"', f"position = {_point(s.position)}"]
    for o in instance.orders:
        out += ["", "[[order]]", f'name = "{o.name}"', f'colour = "{o.colour}"']
        out += [f"count = {o.count}", f'destination = "{o.destination}"']
    for name, count in instance.aboard.items():
        out += ["", "[[aboard]]", f'order = "{name}"', f"count = {count}"]
    for m in instance.martians:
        out += ["", "[[martian]]", f'name = "{m.name}"', f"position = {_point(m.position)}"]
        out += [f"velocity = [{m.velocity[0]:.4f}, {m.velocity[1]:.4f}]", f"value = {m.value}"]
    for (a, b), secs in instance.travel.items():
        out += ["", "[[travel]]", f'from = "{a}"', f'to = "{b}"', f"seconds = {secs}"]
    return "\n".join(out) + "\n"
