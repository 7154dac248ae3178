"""Finding what a mission names: the mission itself (a path, else a shipped name such as
``toto/follow_wall``), its robot, world, program and schema folders.

The one place that maps names to files, so that it can move to ``atlantis.resources.resolve``
(path first, shipped name second) without touching the rest of the layer.
"""

from __future__ import annotations

import difflib
from pathlib import Path

from atlantis.missions.errors import MissionError
from atlantis.resources import data_root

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


def mission_path(mission: str | Path) -> Path:
    """A mission file: ``mission`` as a path if it is one, else a shipped ``robot/name``."""
    path = Path(mission)
    if path.exists() or isinstance(mission, Path) or path.suffix == ".toml":
        return path
    robot, _, name = str(mission).partition("/")
    shipped = data_root() / "robots" / robot / "missions" / f"{name}.toml"
    if name and shipped.is_file():
        return shipped
    raise _near(str(mission), shipped_missions(), "mission file or shipped mission")


def robot_file(robot: str) -> Path:
    """``robots/<robot>/robot.toml`` of the data root."""
    path = data_root() / "robots" / robot / "robot.toml"
    if not path.is_file():
        known = sorted(p.parent.name for p in (data_root() / "robots").glob("*/robot.toml"))
        raise _near(robot, known, "robot")
    return path


def world_file(world: str, base: Path) -> Path:
    """A world: a ``.toml`` path (relative to the mission), else a shipped ``sim/worlds`` name."""
    if world.endswith(".toml"):
        path = base / world
        if not path.is_file():
            raise MissionError(f"no world file {path}")
        return path
    path = data_root() / "sim" / "worlds" / f"{world}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in (data_root() / "sim" / "worlds").glob("*.toml"))
        raise _near(world, known, "world")
    return path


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
        folder = data_root() / "robots" / robot
        if not folder.is_dir():
            known = sorted(p.name for p in (data_root() / "robots").iterdir() if p.is_dir())
            raise _near(robot, known, "robot")
        own = folder / "schemas"
        return [data_root() / "schemas", *([own] if own.is_dir() else [])]
    paths = [base / s for s in schemas]
    for p in paths:
        if not p.exists():
            raise MissionError(f"no schema file or folder {p}")
    return paths
