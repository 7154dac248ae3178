"""Experiment 2's door map (Gat 1991, 5.2.7): Toto maps the doors it finds along a wall and
matches that internal map against an a priori map of every door, open or closed.

The deliberative process ``door-map`` (built by :func:`builder`, given the robot face) has two
commands. ``(start-process door-map odometer)`` runs until stopped, adding up the path the
odometry shows, a look each unit of work: the distance travelled along the wall, which the
misaligned wheel's curl does not bend as it bends the odometry's x and y. ``(start-process
door-map note-door)``, started when wall following has reported a door, notes the door at that
distance and matches the doors noted so far against the map: the first door seen may be any
door of the map, and a match puts every door seen within a tolerance of a map door, in order.
Closed doors are simply never seen. It posts ``(doors-seen n)``, ``(hall-match unique |
ambiguous | none)`` and, once unique, ``(last-door NAME)`` and, when the last door seen is the
target or lies beyond it, ``(target-found NAME open | closed)``.

The robot never learns where it started: only differences of distance travelled are used.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from atlantis.deliberative.builders import ProcessContext, RobotFaceLike
from atlantis.deliberative.process import Computation, Found, GeneratorComputation
from atlantis.missions.errors import MissionFileError

__all__ = ["MapDoor", "builder", "load_door_map", "match_doors"]

#: Toto's map, beside its robot file.
DEFAULT_MAP = Path(__file__).resolve().parent.parent / "door_map.toml"
#: How far (m) a door seen may lie from where the map puts it, plus TOLERANCE_PER_M for every
#: metre from the first door seen (odometry slips, and detours round door jambs add path).
TOLERANCE = 0.4
TOLERANCE_PER_M = 0.03


@dataclass(frozen=True)
class MapDoor:
    """A door of the a priori map: its name and where its near jamb lies along the wall (m)."""

    name: str
    at: float


def _line_of(text: str, needle: str, nth: int) -> int:
    """The line of the ``nth`` (0-based) occurrence of a line starting with ``needle``."""
    seen = 0
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip().startswith(needle):
            if seen == nth:
                return number
            seen += 1
    return 0


def load_door_map(path: Path) -> list[MapDoor]:
    """Read a door map file; every mistake is a MissionFileError with the file and line."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise MissionFileError(str(path), f"cannot read the door map: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise MissionFileError(str(path), f"not TOML: {err}") from None
    unknown = sorted(set(data) - {"hall", "door"})
    if unknown:
        raise MissionFileError(
            str(path),
            f"unknown table [{unknown[0]}]; expected [hall] and [[door]]",
            line=_line_of(text, f"[{unknown[0]}", 0),
        )
    doors: list[MapDoor] = []
    entries = data.get("door", [])
    if not isinstance(entries, list) or not entries:
        raise MissionFileError(str(path), "expected at least one [[door]] with name and at")
    for i, entry in enumerate(entries):
        line = _line_of(text, "[[door]]", i)
        where = f"[[door]] #{i + 1}"
        if not isinstance(entry, dict) or set(entry) != {"name", "at"}:
            keys = sorted(entry) if isinstance(entry, dict) else []
            raise MissionFileError(
                str(path), f"expected the keys at and name, got {keys}", line=line, table=where
            )
        name, at = entry["name"], entry["at"]
        if not isinstance(name, str) or not name:
            raise MissionFileError(
                str(path), "expected a door's name", line=line, table=where, key="name"
            )
        if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at):
            raise MissionFileError(
                str(path), f"expected metres along the wall, got {at!r}", line=line, table=where
            )
        if doors and at <= doors[-1].at:
            raise MissionFileError(
                str(path),
                f"doors must be listed in order along the wall: {at} is not past "
                f"{doors[-1].name} at {doors[-1].at}",
                line=line,
                table=where,
                key="at",
            )
        if any(d.name == name for d in doors):
            raise MissionFileError(
                str(path), f"a second door named {name!r}", line=line, table=where, key="name"
            )
        doors.append(MapDoor(name, float(at)))
    return doors


def match_doors(seen: Sequence[float], doors: Sequence[MapDoor]) -> list[list[int]]:
    """Every way the doors seen (distances along the wall) fit the map: for each possible first
    door, the map index of each door seen, increasing, each within the tolerance."""
    matches: list[list[int]] = []
    if not seen:
        return matches
    for first, door in enumerate(doors):
        offset = door.at - seen[0]
        chosen = [first]
        for s in seen[1:]:
            expected = s + offset
            slack = TOLERANCE + TOLERANCE_PER_M * (s - seen[0])
            later = [
                k for k in range(chosen[-1] + 1, len(doors)) if abs(doors[k].at - expected) <= slack
            ]
            if not later:
                break
            chosen.append(min(later, key=lambda k: abs(doors[k].at - expected)))
        if len(chosen) == len(seen):
            matches.append(chosen)
    return matches


@dataclass
class _Hall:
    """What the robot has measured along the wall: its path length, the doors noted."""

    face: RobotFaceLike
    doors: list[MapDoor]
    target: str
    path: float = 0.0
    last: tuple[float, float] | None = None
    seen: list[float] = field(default_factory=list)

    def look(self) -> None:
        x, y = float(self.face.sensor("_odo_x")), float(self.face.sensor("_odo_y"))
        if self.last is not None:
            self.path += math.hypot(x - self.last[0], y - self.last[1])
        self.last = (x, y)

    def note(self) -> Found:
        self.look()
        self.seen.append(self.path)
        matches = match_doors(self.seen, self.doors)
        retracts = ["(doors-seen ?n)", "(hall-match ?m)", "(last-door ?d)"]
        facts = [
            f"(doors-seen {len(self.seen)})",
            f"(door-seen-at {len(self.seen)} {round(self.path - self.seen[0], 2)})",
        ]
        if len(matches) == 1:
            last = self.doors[matches[0][-1]]
            facts += ["(hall-match unique)", f"(last-door {last.name})"]
            target = next(d for d in self.doors if d.name == self.target)
            if last.name == target.name:
                facts.append(f"(target-found {target.name} open)")
            elif last.at > target.at:
                facts.append(f"(target-found {target.name} closed)")
        else:
            facts.append("(hall-match ambiguous)" if matches else "(hall-match none)")
        return Found(facts, retracts)


def builder(context: ProcessContext) -> Any:
    """The ``door-map`` process's factory, over the robot face. Options: ``target`` (a door of
    the map, required) and ``map`` (a door map file, default Toto's ``door_map.toml``)."""
    face = context.require_robot("the door map")
    if context.mode != "deterministic":
        raise ValueError("the door map reads the robot face: it needs mode = deterministic")
    options: Mapping[str, Any] = context.options
    unknown = sorted(set(options) - {"target", "map"})
    if unknown:
        raise ValueError(f"unknown door-map options: {', '.join(unknown)} (expected target, map)")
    path = DEFAULT_MAP if "map" not in options else DEFAULT_MAP.parent / str(options["map"])
    doors = load_door_map(path)
    target = options.get("target")
    names = [d.name for d in doors]
    if target not in names:
        raise ValueError(
            f"target {target!r} is not a door of the map {path.name} (expected one of "
            f"{', '.join(names)})"
        )
    hall = _Hall(face, doors, str(target))

    def odometer() -> Generator[int | Found, None, None]:
        while True:
            hall.look()
            yield 1

    def note_door() -> Generator[int | Found, None, Found]:
        yield 1
        return hall.note()

    def factory(args: tuple[Any, ...], facts: Any, now: float) -> Computation:
        command = str(args[0]) if args else ""
        if command == "odometer":
            return GeneratorComputation(odometer())
        if command == "note-door":
            return GeneratorComputation(note_door())
        raise ValueError(f"door-map takes odometer or note-door, not {command!r}")

    return factory
