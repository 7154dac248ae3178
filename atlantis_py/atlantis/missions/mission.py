"""A mission as an object: loaded from a file or built in Python, validated the same way.

>>> from atlantis.missions import Mission
>>> m = Mission.from_file("toto/door_jamb")
>>> m.name, m.spec.mission.backend, [t.name for t in m.spec.task]
('toto-door-jamb', 'scripted', ['toto-count-doors'])
>>> m.with_seed(7).spec.mission.seed
7
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from atlantis.missions import names
from atlantis.missions.load import load_mission_file, validate
from atlantis.missions.spec import MissionFile
from atlantis.vocabulary import Value

__all__ = ["Mission", "TaskOrder"]


@dataclass(frozen=True)
class TaskOrder:
    """A top-level task to put in the bin: its schema's name, arguments and priority."""

    name: str
    args: tuple[Value, ...] = ()
    priority: float | None = None


@dataclass(frozen=True)
class Mission:
    """A validated mission: ``spec`` (the file's tables as typed models), the folder its
    relative paths start from, the file it came from (``<python>`` when built in code) and
    ``processes``, deliberative processes given in code (name to a ``ProcessSpec``)."""

    spec: MissionFile
    base: Path
    source: str = "<python>"
    processes: Mapping[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The mission's name: ``[mission] name``, else the file's stem."""
        if self.spec.mission.name:
            return self.spec.mission.name
        return Path(self.source).stem if self.source != "<python>" else "mission"

    @staticmethod
    def from_file(mission: str | Path) -> Mission:
        """Load a mission file (a path, else a shipped name such as ``toto/follow_wall``)."""
        path = names.mission_path(mission)
        spec, _ = load_mission_file(path)
        return Mission(spec, path.parent, str(path))

    @staticmethod
    def build(
        *,
        robot: str,
        tasks: Sequence[TaskOrder | str],
        world: str | None = None,
        program: str | None = None,
        schemas: Sequence[str | Path] | None = None,
        facts: Sequence[str] = (),
        backend: str | None = None,
        seed: int = 0,
        start: tuple[float, float, float] | None = None,
        cycle: float = 0.5,
        until: float | None = None,
        name: str | None = None,
        scripts: Mapping[str, Any] | None = None,
        deliberative: Mapping[str, Any] | None = None,
        processes: Mapping[str, Any] | None = None,
        base: Path | None = None,
    ) -> Mission:
        """A mission built in code, checked exactly as a file is.

        ``scripts`` holds the scripted tables (``primitive``, ``process``, ``default``) as a file
        would; ``deliberative`` the ``[deliberative]`` table; ``processes`` real processes by
        name (a ``ProcessSpec`` each), beside or instead of the table's. ``backend`` defaults to
        the simulator when a world is given.
        """
        orders = [TaskOrder(t) if isinstance(t, str) else t for t in tasks]
        table: dict[str, Any] = {
            "robot": robot,
            "backend": backend or ("simulator" if world is not None else "scripted"),
            "seed": seed,
            "cycle": cycle,
            "facts": list(facts),
        }
        for key, value in (
            ("world", world),
            ("program", program),
            ("until", until),
            ("name", name),
            ("start", None if start is None else list(start)),
            ("schemas", None if schemas is None else [str(s) for s in schemas]),
        ):
            if value is not None:
                table[key] = value
        data: dict[str, Any] = {
            "mission": table,
            "task": [
                {"name": o.name, "args": list(o.args)}
                | ({} if o.priority is None else {"priority": o.priority})
                for o in orders
            ],
            **dict(scripts or {}),
        }
        if deliberative is not None:
            data["deliberative"] = dict(deliberative)
        spec = validate(MissionFile, Path("<python>"), "", data)
        return Mission(spec, base or Path.cwd(), "<python>", dict(processes or {}))

    def with_seed(self, seed: int) -> Mission:
        """The same mission under another seed."""
        return self.replace(seed=seed)

    def with_backend(self, backend: str) -> Mission:
        """The same mission on another back end (``scripted`` or ``simulator``)."""
        return self.replace(backend=backend)

    def replace(self, **changes: Any) -> Mission:
        """The same mission with some ``[mission]`` keys changed (``facts=[...]``,
        ``until=60.0``, ...), checked again."""
        table = self.spec.mission.model_dump(by_alias=True, exclude_unset=True) | changes
        data = self.spec.model_dump(by_alias=True, exclude_unset=True) | {"mission": table}
        spec = validate(MissionFile, Path(self.source), "", data)
        return Mission(spec, self.base, self.source, self.processes)

    def with_orders(self, orders: Sequence[Mapping[str, Any]]) -> Mission:
        """The same mission with these ``[[order]]`` tables (``{name, colour, count,
        destination, arrives}``, orders that reach the robot during the run) added to its own,
        checked again."""
        data = self.spec.model_dump(by_alias=True, exclude_unset=True)
        data["order"] = [*data.get("order", []), *(dict(o) for o in orders)]
        spec = validate(MissionFile, Path(self.source), "", data)
        return Mission(spec, self.base, self.source, self.processes)
