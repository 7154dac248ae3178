"""Finding what a mission names: the mission itself (a path, else a shipped name such as
``toto/follow_wall``), its robot, world, program and schema folders.

The one place that maps names to files, so that it can move to ``atlantis.resources.resolve``
(path first, shipped name second) without touching the rest of the layer.
"""

from __future__ import annotations

import difflib
from pathlib import Path

from atlantis.missions.errors import MissionError
from atlantis.resources import NotFoundError, data_root, resolve

__all__ = [
    "mission_path",
    "program_path",
    "robot_file",
    "schema_paths",
    "shipped_missions",
    "world_file",
]


def shipped_missions() -> list[str]:
    """Every shipped mission, as ``robot/name``."""
    robots = data_root() / "robots"
    return sorted(
        f"{m.parent.parent.name}/{m.stem}" for m in robots.glob("*/missions/*.toml") if m.is_file()
    )


def _near(name: str, known: list[str], what: str) -> MissionError:
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    listed = ", ".join(known[:12]) + (" ..." if len(known) > 12 else "")
    return MissionError(f"no {what} {name!r}{hint} (known: {listed or 'none'})")


def _resolve(kind: str, name: str) -> Path:
    """``atlantis.resources.resolve``: the path, else the shipped file of that kind, else a
    MissionError listing the nearest shipped names."""
    try:
        return resolve(kind, name)
    except NotFoundError as err:
        raise MissionError(str(err)) from None


def mission_path(mission: str | Path) -> Path:
    """A mission file: ``mission`` as a path if anything is there (the loader says what is
    wrong with a folder or a device), else a shipped ``robot/name``."""
    path = Path(mission)
    if path.exists() or path.is_symlink() or isinstance(mission, Path):
        return path
    return _resolve("mission", str(mission))


def robot_file(robot: str) -> Path:
    """``robots/<robot>/robot.toml`` of the data root (or a robot folder's path)."""
    return _resolve("robot", robot)


def world_file(world: str, base: Path) -> Path:
    """A world: a ``.toml`` path relative to the mission, else a path or a shipped name."""
    local = base / world
    if world.endswith(".toml") and local.is_file():
        return local
    return _resolve("world", world)


def program_path(program: str, robot: str, base: Path) -> Path:
    """An ALFA program: the robot's ``alfa/<program>``, else a path relative to the mission."""
    shipped = data_root() / "robots" / robot / "alfa" / program
    if shipped.is_file():
        return shipped
    local = base / program
    if local.is_file():
        return local
    known = sorted(p.name for p in (data_root() / "robots" / robot / "alfa").glob("*.alfa"))
    raise _near(program, known, f"ALFA program of {robot}")


def schema_paths(schemas: list[str] | None, robot: str, base: Path) -> list[Path]:
    """The schema files and folders: the mission's (relative to it), else the shared ones and
    the robot's."""
    if schemas is None:
        own = robot_file(robot).parent / "schemas"
        return [data_root() / "schemas", *([own] if own.is_dir() else [])]
    paths = [base / s for s in schemas]
    for p in paths:
        if not p.exists():
            raise MissionError(f"no schema file or folder {p}")
    return paths
