"""The robot's memory of corridors (Experiment 4, thesis 5.4.4): the map and its recorder.

A *corridor* is a narrow passage between two boulders the robot has driven through; a
*transition* is the leg it drove from one corridor to the next. The corridor planner
(:mod:`atlantis.deliberative.corridor_planner`) plans over them. Units are metres, the world
frame has x east and y north. Everything here comes from the robot's own pose estimate and the
boulders it perceived, never from ground truth.

>>> from atlantis.deliberative.corridors import Boulder, CorridorRecorder
>>> rocks = [Boulder("b1", 0.0, 1.0, 0.4), Boulder("b2", 0.0, -1.0, 0.4)]
>>> recorder = CorridorRecorder()
>>> for i in range(41):
...     left = recorder.observe(i / 10 - 2.0, 0.0, rocks)
>>> [(c.name, c.left, c.right, c.entry, c.exit) for c in recorder.map.corridors]
[('c_b1_b2', 'b1', 'b2', (-0.5, 0.0), (0.5, 0.0))]
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from atlantis.deliberative.asp import PlannerError, located_failure
from atlantis.deliberative.sources import is_table, read_source, toml_table

__all__ = [
    "Boulder",
    "Corridor",
    "CorridorInstance",
    "CorridorInstanceError",
    "CorridorMap",
    "CorridorRecorder",
    "Transition",
    "corridor_instance_toml",
    "corridor_map_toml",
    "load_corridor_instance",
    "load_corridor_map",
    "side_of",
    "write_corridor_instance",
    "write_corridor_map",
]

End = Literal["entry", "exit"]
Point = tuple[float, float]

# Names become ASP constants and fact-database symbols (which fold to lower case).
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Boulder:
    """A boulder as the robot knows it: its name, centre and radius (metres)."""

    name: str
    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Corridor:
    """A passage between two boulders, recorded where the robot entered and left it.

    ``left`` and ``right`` are the boulders on the robot's left and right driving from ``entry``
    to ``exit``; it may be driven the other way too.
    """

    name: str
    left: str
    right: str
    entry: Point
    exit: Point

    @property
    def length(self) -> float:
        """The distance from entry to exit."""
        return math.dist(self.entry, self.exit)

    def end(self, which: End) -> Point:
        """The entry or the exit point."""
        return self.entry if which == "entry" else self.exit


@dataclass(frozen=True)
class Transition:
    """The robot drove ``distance`` from end ``origin_end`` of corridor ``origin`` to end
    ``target_end`` of corridor ``target`` (usually one's exit to the other's entry)."""

    origin: str
    target: str
    distance: float
    origin_end: End = "exit"
    target_end: End = "entry"


@dataclass(frozen=True)
class CorridorMap:
    """What the robot remembers: the boulders it knows, its corridors and its transitions."""

    boulders: tuple[Boulder, ...] = ()
    corridors: tuple[Corridor, ...] = ()
    transitions: tuple[Transition, ...] = ()

    def boulder(self, name: str) -> Boulder:
        """The boulder of that name (KeyError when there is none)."""
        for b in self.boulders:
            if b.name == name:
                return b
        raise KeyError(name)

    def corridor(self, name: str) -> Corridor:
        """The corridor of that name (KeyError when there is none)."""
        for c in self.corridors:
            if c.name == name:
                return c
        raise KeyError(name)


@dataclass(frozen=True)
class CorridorInstance:
    """A planning problem: the map, where the robot is, the goal and the price of the unknown.

    A leg over unknown ground costs its length times ``unknown_penalty``; such legs keep
    ``clearance`` metres from every known boulder.
    """

    map: CorridorMap
    start: Point
    goal: Point
    unknown_penalty: float = 1.5
    clearance: float = 0.0


class CorridorInstanceError(PlannerError):
    """A corridor map or instance file that is malformed: ``file`` and ``line`` say where."""


def side_of(corridor: Corridor, boulder: Boulder) -> Literal["left", "right", "on"]:
    """Which side of the corridor's entry->exit direction the boulder's centre lies on.

    The sign of the cross product (exit - entry) x (centre - entry): positive is left.
    """
    (x0, y0), (x1, y1) = corridor.entry, corridor.exit
    z = (x1 - x0) * (boulder.y - y0) - (y1 - y0) * (boulder.x - x0)
    return "left" if z > 0 else "right" if z < 0 else "on"


# ---- TOML ----------------------------------------------------------------------------------


class _Source:
    """Line numbers for a TOML file's tables and keys (tomllib gives values without them)."""

    _HEADER = re.compile(r"^\s*\[\[\s*([A-Za-z0-9_-]+)\s*\]\]")
    _ANY_HEADER = re.compile(r"^\s*\[")

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.splitlines()
        self.headers: list[tuple[int, str | None]] = []
        for number, line in enumerate(self.lines, start=1):
            found = self._HEADER.match(line)
            if found:
                self.headers.append((number, found[1]))
            elif self._ANY_HEADER.match(line):
                self.headers.append((number, None))

    def _span(self, table: str | None, index: int) -> tuple[int, int]:
        if table is None:
            end = self.headers[0][0] if self.headers else len(self.lines) + 1
            return 1, end
        seen = -1
        for k, (number, name) in enumerate(self.headers):
            if name == table:
                seen += 1
                if seen == index:
                    end = self.headers[k + 1][0] if k + 1 < len(self.headers) else len(self.lines)
                    return number, end + 1
        return 1, len(self.lines) + 1

    def line(self, table: str | None, index: int = 0, key: str | None = None) -> int:
        """The line of ``key`` in the ``index``-th ``[[table]]`` (top level when None), or of
        the table's header when the key is absent."""
        first, end = self._span(table, index)
        if key is not None:
            pattern = re.compile(rf"^\s*{re.escape(key)}\s*=")
            for number in range(first, min(end, len(self.lines) + 1)):
                if pattern.match(self.lines[number - 1]):
                    return number
        return first

    def error(
        self,
        message: str,
        table: str | None,
        index: int = 0,
        key: str | None = None,
        code: str = "bad_value",
    ) -> CorridorInstanceError:
        """An error naming this file and the line of ``key`` in that table."""
        line = self.line(table, index, key)
        return CorridorInstanceError(
            f"{self.path}:{line}: {message}", str(self.path), line, 1, code=code
        )


def _read(path: str | Path) -> tuple[_Source, dict[str, Any]]:
    p = Path(path)
    fail = located_failure(str(p), CorridorInstanceError)
    text = read_source(p, fail)
    return _Source(p, text), toml_table(text, fail)


MAX_METRES = 100_000.0
"""The largest magnitude of a coordinate, radius or distance (m): in centimetres, and times the
penalty, the planner's costs must fit clingo's 32-bit integers."""

MAX_PENALTY = 10.0
"""The largest ``unknown_penalty``."""


def _number(src: _Source, value: Any, what: str, table: str | None, index: int, key: str) -> float:
    real = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not real or not math.isfinite(value) or abs(value) > MAX_METRES:
        raise src.error(
            f"{what}: expected a finite number within ±{MAX_METRES:g} m, got {value!r}",
            table,
            index,
            key,
        )
    return float(value)


def _point(src: _Source, value: Any, what: str, table: str | None, index: int, key: str) -> Point:
    if not isinstance(value, list) or len(value) != 2:
        raise src.error(f"{what}: expected a point [x, y], got {value!r}", table, index, key)
    return (
        _number(src, value[0], what, table, index, key),
        _number(src, value[1], what, table, index, key),
    )


def _name(src: _Source, value: Any, what: str, table: str, index: int, key: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise src.error(
            f"{what}: expected a name of lower-case letters, digits and _ starting with a "
            f"letter, got {value!r}",
            table,
            index,
            key,
        )
    return value


MAX_ENTRIES = {"boulder": 200, "corridor": 500, "transition": 5_000}
"""The most entries of each table: the ways over unknown ground are found in time cubic in the
boulders (200 take about a minute), so a larger map is refused rather than left to run."""


def _entries(src: _Source, data: Mapping[str, Any], table: str) -> list[dict[str, Any]]:
    items = data.get(table, [])
    if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
        raise src.error(f"'{table}' must be an array of tables, [[{table}]]", None, 0, table)
    most = MAX_ENTRIES[table]
    if len(items) > most:
        raise src.error(
            f"{len(items)} [[{table}]] tables; the planner handles at most {most}",
            table,
            most,
            code="instance_too_large",
        )
    return items


def _require(
    src: _Source, item: Mapping[str, Any], keys: Sequence[str], table: str, i: int
) -> None:
    for key in item:
        if key not in keys:
            raise src.error(
                f"{table} {i + 1}: unknown key '{key}' (expected one of {', '.join(keys)})",
                table,
                i,
                key,
                code="unknown_key",
            )


def _parse_map(src: _Source, data: Mapping[str, Any]) -> CorridorMap:
    boulders: list[Boulder] = []
    for i, item in enumerate(_entries(src, data, "boulder")):
        _require(src, item, ("name", "at", "radius"), "boulder", i)
        for key in ("name", "at", "radius"):
            if key not in item:
                raise src.error(f"boulder {i + 1}: missing '{key}'", "boulder", i)
        name = _name(src, item["name"], f"boulder {i + 1}", "boulder", i, "name")
        x, y = _point(src, item["at"], f"boulder {name}", "boulder", i, "at")
        radius = _number(src, item["radius"], f"boulder {name}", "boulder", i, "radius")
        if radius <= 0:
            raise src.error(
                f"boulder {name}: expected a positive radius, got {radius}", "boulder", i, "radius"
            )
        if any(b.name == name for b in boulders):
            raise src.error(f"boulder {name} is defined twice", "boulder", i, "name")
        boulders.append(Boulder(name, x, y, radius))
    known = {b.name: b for b in boulders}

    corridors: list[Corridor] = []
    keys = ("name", "left", "right", "entry", "exit")
    for i, item in enumerate(_entries(src, data, "corridor")):
        _require(src, item, keys, "corridor", i)
        for key in keys:
            if key not in item:
                raise src.error(f"corridor {i + 1}: missing '{key}'", "corridor", i)
        name = _name(src, item["name"], f"corridor {i + 1}", "corridor", i, "name")
        sides: dict[str, str] = {}
        for key in ("left", "right"):
            sides[key] = _name(src, item[key], f"corridor {name}", "corridor", i, key)
            if sides[key] not in known:
                raise src.error(
                    f"corridor {name}: expected a known boulder as '{key}', got {sides[key]!r}",
                    "corridor",
                    i,
                    key,
                )
        if sides["left"] == sides["right"]:
            raise src.error(f"corridor {name}: left and right are one boulder", "corridor", i)
        entry = _point(src, item["entry"], f"corridor {name}", "corridor", i, "entry")
        exit_ = _point(src, item["exit"], f"corridor {name}", "corridor", i, "exit")
        corridor = Corridor(name, sides["left"], sides["right"], entry, exit_)
        if corridor.length == 0:
            raise src.error(f"corridor {name}: entry and exit are one point", "corridor", i)
        for key in ("left", "right"):
            actual = side_of(corridor, known[sides[key]])
            if actual != key:
                raise src.error(
                    f"corridor {name}: boulder {sides[key]} lies {actual} of entry->exit, "
                    f"expected {key}",
                    "corridor",
                    i,
                    key,
                )
        if any(c.name == name for c in corridors):
            raise src.error(f"corridor {name} is defined twice", "corridor", i, "name")
        corridors.append(corridor)
    names = {c.name for c in corridors}

    transitions: list[Transition] = []
    keys = ("from", "to", "distance", "from_end", "to_end")
    for i, item in enumerate(_entries(src, data, "transition")):
        _require(src, item, keys, "transition", i)
        for key in ("from", "to", "distance"):
            if key not in item:
                raise src.error(f"transition {i + 1}: missing '{key}'", "transition", i)
        ends: dict[str, str] = {}
        for key in ("from", "to"):
            ends[key] = _name(src, item[key], f"transition {i + 1}", "transition", i, key)
            if ends[key] not in names:
                raise src.error(
                    f"transition {i + 1}: expected a known corridor as '{key}', got {ends[key]!r}",
                    "transition",
                    i,
                    key,
                )
        which: dict[str, End] = {}
        for key, default in (("from_end", "exit"), ("to_end", "entry")):
            value = item.get(key, default)
            if value not in ("entry", "exit"):
                raise src.error(
                    f"transition {i + 1}: expected 'entry' or 'exit' as '{key}', got {value!r}",
                    "transition",
                    i,
                    key,
                )
            which[key] = "entry" if value == "entry" else "exit"
        distance = _number(
            src, item["distance"], f"transition {i + 1}", "transition", i, "distance"
        )
        if distance < 0:
            raise src.error(
                f"transition {i + 1}: expected a distance >= 0, got {distance}",
                "transition",
                i,
                "distance",
            )
        transitions.append(
            Transition(ends["from"], ends["to"], distance, which["from_end"], which["to_end"])
        )
    return CorridorMap(tuple(boulders), tuple(corridors), tuple(transitions))


_MAP_KEYS = ("boulder", "corridor", "transition")
_INSTANCE_KEYS = ("start", "goal", "unknown_penalty", "clearance", *_MAP_KEYS)


def _top_keys(src: _Source, data: Mapping[str, Any], allowed: Sequence[str]) -> None:
    for key in data:
        if key not in allowed:
            table = is_table(data[key])
            line = _table_line(src, key) if table else src.line(None, 0, key)
            raise CorridorInstanceError(
                f"{src.path}:{line}: unknown {'table' if table else 'key'} '{key}' "
                f"(expected one of {', '.join(allowed)})",
                str(src.path),
                line,
                1,
                code="unknown_key",
            )


def _table_line(src: _Source, name: str) -> int:
    """The line of a ``[name]`` or ``[[name]]`` header."""
    pattern = re.compile(r"^\s*\[\[?\s*" + re.escape(name) + r"\s*\]\]?")
    for number, line in enumerate(src.lines, start=1):
        if pattern.match(line):
            return number
    return 1


def load_corridor_map(path: str | Path) -> CorridorMap:
    """A corridor map from TOML (``[[boulder]]``, ``[[corridor]]``, ``[[transition]]``).

    A malformed file raises :class:`CorridorInstanceError` naming the file, the line and what
    was expected.
    """
    src, data = _read(path)
    _top_keys(src, data, _MAP_KEYS)
    return _parse_map(src, data)


def load_corridor_instance(path: str | Path) -> CorridorInstance:
    """A planning instance from TOML: a map plus ``start``, ``goal``, ``unknown_penalty``
    (default 1.5) and ``clearance`` (default 0). Errors as :func:`load_corridor_map`."""
    src, data = _read(path)
    _top_keys(src, data, _INSTANCE_KEYS)
    for key in ("start", "goal"):
        if key not in data:
            raise src.error(f"missing '{key}' (expected {key} = [x, y])", None, 0)
    start = _point(src, data["start"], "start", None, 0, "start")
    goal = _point(src, data["goal"], "goal", None, 0, "goal")
    penalty = _number(
        src, data.get("unknown_penalty", 1.5), "unknown_penalty", None, 0, "unknown_penalty"
    )
    if not 1.0 <= penalty <= MAX_PENALTY:
        raise src.error(
            f"unknown_penalty: expected a number from 1 to {MAX_PENALTY:g} (unknown ground is "
            f"never cheaper than known), got {penalty}",
            None,
            0,
            "unknown_penalty",
        )
    clearance = _number(src, data.get("clearance", 0.0), "clearance", None, 0, "clearance")
    if clearance < 0:
        raise src.error(f"clearance: expected a number >= 0, got {clearance}", None, 0, "clearance")
    return CorridorInstance(_parse_map(src, data), start, goal, penalty, clearance)


def _f(value: float) -> str:
    return repr(float(value))


def _p(point: Point) -> str:
    return f"[{_f(point[0])}, {_f(point[1])}]"


def corridor_map_toml(corridor_map: CorridorMap) -> str:
    """The map as TOML text, as :func:`load_corridor_map` reads it."""
    out: list[str] = []
    for b in corridor_map.boulders:
        out += ["[[boulder]]", f'name = "{b.name}"', f"at = {_p((b.x, b.y))}"]
        out += [f"radius = {_f(b.radius)}", ""]
    for c in corridor_map.corridors:
        out += ["[[corridor]]", f'name = "{c.name}"', f'left = "{c.left}"', f'right = "{c.right}"']
        out += [f"entry = {_p(c.entry)}", f"exit = {_p(c.exit)}", ""]
    for t in corridor_map.transitions:
        out += ["[[transition]]", f'from = "{t.origin}"', f'to = "{t.target}"']
        out += [f"distance = {_f(t.distance)}"]
        if t.origin_end != "exit":
            out.append(f'from_end = "{t.origin_end}"')
        if t.target_end != "entry":
            out.append(f'to_end = "{t.target_end}"')
        out.append("")
    return "\n".join(out)


def corridor_instance_toml(instance: CorridorInstance, comment: str = "") -> str:
    """The instance as TOML text, as :func:`load_corridor_instance` reads it."""
    head = [f"# {line}".rstrip() for line in comment.splitlines()]
    head += [
        f"start = {_p(instance.start)}",
        f"goal = {_p(instance.goal)}",
        f"unknown_penalty = {_f(instance.unknown_penalty)}",
        f"clearance = {_f(instance.clearance)}",
        "",
    ]
    return "\n".join(head) + "\n" + corridor_map_toml(instance.map)


def write_corridor_map(corridor_map: CorridorMap, path: str | Path) -> None:
    """Write the map as TOML."""
    Path(path).write_text(corridor_map_toml(corridor_map), encoding="utf-8")


def write_corridor_instance(
    instance: CorridorInstance, path: str | Path, comment: str = ""
) -> None:
    """Write the instance as TOML (with ``comment`` as # lines at the top)."""
    Path(path).write_text(corridor_instance_toml(instance, comment), encoding="utf-8")


# ---- the recorder --------------------------------------------------------------------------


@dataclass
class _Passage:
    pair: tuple[str, str]
    entry: Point
    exit: Point
    before: Point | None
    odometer_in: float
    odometer_out: float


@dataclass
class _Left:
    corridor: str
    end: End
    odometer: float


@dataclass
class CorridorRecorder:
    """Notices when the robot drives between two boulders and records corridors and transitions.

    Feed it one pose estimate at a time with the boulders the robot has perceived (it remembers
    every boulder it was ever shown, by name, at the latest position given). The robot is
    *between* boulders a and b when the gap between their surfaces is under ``max_gap`` and its
    position projects onto the centre line between the two surfaces, within ``band`` of that
    line. The first and last poses so placed are the entry and exit; the passage counts only if
    the robot came out on the other side of the line it went in by. The same pair again is the
    same corridor. Leaving a corridor and entering the next records a transition with the
    distance driven (the sum of the steps between poses).
    """

    max_gap: float = 1.5
    band: float = 0.5
    _boulders: dict[str, Boulder] = field(default_factory=dict, repr=False)
    _corridors: dict[tuple[str, str], Corridor] = field(default_factory=dict, repr=False)
    _transitions: dict[tuple[str, str, str, str], Transition] = field(
        default_factory=dict, repr=False
    )
    _odometer: float = field(default=0.0, repr=False)
    _last: Point | None = field(default=None, repr=False)
    _inside: _Passage | None = field(default=None, repr=False)
    _left: _Left | None = field(default=None, repr=False)

    @property
    def map(self) -> CorridorMap:
        """The corridors and transitions recorded so far, with every boulder perceived."""
        return CorridorMap(
            tuple(self._boulders.values()),
            tuple(self._corridors.values()),
            tuple(self._transitions.values()),
        )

    @property
    def distance_driven(self) -> float:
        """The sum of the steps between the poses observed."""
        return self._odometer

    def observe(self, x: float, y: float, boulders: Sequence[Boulder] = ()) -> Corridor | None:
        """One pose estimate and the boulders perceived; the corridor just left, if any."""
        here = (float(x), float(y))
        if self._last is not None:
            self._odometer += math.dist(self._last, here)
        for b in boulders:
            self._boulders[b.name] = b
        pair = self._between(here)
        done: Corridor | None = None
        if self._inside is not None:
            if pair == self._inside.pair:
                self._inside.exit = here
                self._inside.odometer_out = self._odometer
            else:
                done = self._leave(self._inside, here)
                self._inside = None
        if self._inside is None and pair is not None:
            self._inside = _Passage(pair, here, here, self._last, self._odometer, self._odometer)
        self._last = here
        return done

    def _between(self, p: Point) -> tuple[str, str] | None:
        if not self._boulders:
            return None
        largest = max(b.radius for b in self._boulders.values())
        reach = self.max_gap + self.band + 2 * largest
        near = sorted(
            (b for b in self._boulders.values() if math.dist(p, (b.x, b.y)) - b.radius <= reach),
            key=lambda b: b.name,
        )
        best: tuple[float, float, tuple[str, str]] | None = None
        for i, a in enumerate(near):
            for b in near[i + 1 :]:
                length = math.dist((a.x, a.y), (b.x, b.y))
                gap = length - a.radius - b.radius
                if not 0 < gap < self.max_gap:
                    continue
                ux, uy = (b.x - a.x) / length, (b.y - a.y) / length
                along = (p[0] - a.x) * ux + (p[1] - a.y) * uy
                off = abs((p[0] - a.x) * uy - (p[1] - a.y) * ux)
                if a.radius <= along <= length - b.radius and off <= self.band:
                    key = (off, gap, (a.name, b.name))
                    if best is None or key < best:
                        best = key
        return None if best is None else best[2]

    def _leave(self, passage: _Passage, after: Point) -> Corridor | None:
        a, b = self._boulders[passage.pair[0]], self._boulders[passage.pair[1]]
        if passage.before is None:
            return None

        def line_side(q: Point) -> float:
            return (b.x - a.x) * (q[1] - a.y) - (b.y - a.y) * (q[0] - a.x)

        # Went in on one side of the line between the boulders and came out on the other.
        if line_side(passage.before) * line_side(after) >= 0:
            return None
        probe = Corridor("probe", a.name, b.name, passage.entry, passage.exit)
        sa, sb = side_of(probe, a), side_of(probe, b)
        if {sa, sb} != {"left", "right"}:
            return None
        key = passage.pair
        corridor = self._corridors.get(key)
        if corridor is None:
            left, right = (a.name, b.name) if sa == "left" else (b.name, a.name)
            name = self._fresh_name(f"c_{key[0]}_{key[1]}")
            corridor = Corridor(name, left, right, passage.entry, passage.exit)
            self._corridors[key] = corridor
        (x0, y0), (x1, y1) = corridor.entry, corridor.exit
        dx, dy = passage.exit[0] - passage.entry[0], passage.exit[1] - passage.entry[1]
        forward = (x1 - x0) * dx + (y1 - y0) * dy >= 0
        came_in: End = "entry" if forward else "exit"
        went_out: End = "exit" if forward else "entry"
        if self._left is not None:
            distance = passage.odometer_in - self._left.odometer
            self._record(
                Transition(self._left.corridor, corridor.name, distance, self._left.end, came_in)
            )
        self._left = _Left(corridor.name, went_out, passage.odometer_out)
        return corridor

    def _fresh_name(self, base: str) -> str:
        taken = {c.name for c in self._corridors.values()}
        name, k = base, 2
        while name in taken:
            name, k = f"{base}_{k}", k + 1
        return name

    def _record(self, t: Transition) -> None:
        # Recorded ground can be driven either way: A->B and B->A are one leg; keep the shortest.
        ends = sorted([(t.origin, t.origin_end), (t.target, t.target_end)])
        key = (ends[0][0], ends[0][1], ends[1][0], ends[1][1])
        old = self._transitions.get(key)
        if old is None or t.distance < old.distance:
            self._transitions[key] = t
