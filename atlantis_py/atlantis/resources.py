"""Where the data ATLANTIS ships lives, and how a name on the command line finds a file in it.

The data (robots/, sim/worlds/, schemas/, planners/asp/, examples/) is part of the package
(``atlantis/data/``, which the checkout's top-level folders point into), so an installed wheel
runs a mission or a planner from any folder. ``$ATLANTIS_DATA`` names another folder of the same
shape to use instead: a researcher's own robots and worlds.

Every command that takes a file takes a shipped name too: :func:`resolve` tries the argument as a
path first and as a name second (``toto/follow_wall`` is Toto's mission, ``office_floor`` a
world), so the README's commands work from an empty folder.

>>> resolve("world", "office_floor").name
'office_floor.toml'
>>> resolve("mission", "toto/follow_wall").relative_to(data_root()).as_posix()
'robots/toto/missions/follow_wall.toml'
>>> resolve("program", "wander", robot=resolve("robot", "toto")).name
'wander.alfa'
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from atlantis.errors import AtlantisError

_PACKAGED = Path(__file__).resolve().parent / "data"


def _holds_data(folder: Path) -> bool:
    return (folder / "robots").is_dir() and (folder / "sim" / "worlds").is_dir()


def find_data_root() -> Path | None:
    """The folder holding robots/ and sim/worlds/, or None when there is none to be found."""
    configured = os.environ.get("ATLANTIS_DATA")
    if configured:
        return Path(configured).resolve()
    return _PACKAGED if _holds_data(_PACKAGED) else None


def data_root() -> Path:
    """The folder holding robots/ and sim/worlds/; an error that says how to point at it."""
    root = find_data_root()
    if root is None:
        raise AtlantisError(
            f"cannot find ATLANTIS's robots/ and sim/worlds/ in {_PACKAGED} (a broken "
            "install?): reinstall the package, or set ATLANTIS_DATA to a folder that holds them"
        )
    return root


class NotFoundError(AtlantisError):
    """A file argument is neither an existing path nor the name of something ATLANTIS ships."""


@dataclass(frozen=True)
class Kind:
    """One kind of shipped file: where its files live and how a name maps to one.

    ``pattern`` is a glob under the data root; its one ``*`` (or ``*/…/*`` pair, for files that
    live inside a robot's folder) is what a name stands for.
    """

    name: str
    what: str
    pattern: str
    suffix: str

    def entries(self, root: Path) -> Iterator[tuple[str, Path]]:
        """Every (name, path) of this kind under ``root``, sorted by name."""
        found: list[tuple[str, Path]] = []
        for path in root.glob(self.pattern):
            # Only files: a run of the examples leaves a __pycache__ folder beside them.
            if path.is_file():
                found.append((self.name_of(path.relative_to(root)), path))
        yield from sorted(found)

    def name_of(self, relative: Path) -> str:
        """The name a file is known by: the parts the pattern's stars matched."""
        stars = [
            part if star == "*" else part.removesuffix(self.suffix)
            for part, star in zip(relative.parts, Path(self.pattern).parts, strict=True)
            if "*" in star
        ]
        return "/".join(stars)


#: The kinds of shipped files, in the order ``atlantis data list`` shows them.
KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind("mission", "missions (ROBOT/NAME)", "robots/*/missions/*.toml", ".toml"),
        Kind("world", "worlds", "sim/worlds/*.toml", ".toml"),
        Kind("robot", "robots", "robots/*/robot.toml", ".toml"),
        Kind("program", "ALFA programs (ROBOT/NAME)", "robots/*/alfa/*.alfa", ".alfa"),
        Kind("schema", "task schemas (ROBOT/NAME)", "robots/*/schemas/*.schema", ".schema"),
        Kind("instance", "planner instances", "planners/asp/instances/*.toml", ".toml"),
        Kind("encoding", "answer-set programs", "planners/asp/*.lp", ".lp"),
        Kind("example", "examples", "examples/*", ""),
    )
}


def catalogue(kind: str | None = None) -> dict[str, list[tuple[str, Path]]]:
    """What ships, by kind: ``{kind: [(name, path), …]}`` (one kind, or all of them)."""
    root = data_root()
    kinds = [_kind(kind)] if kind is not None else list(KINDS.values())
    return {k.name: list(k.entries(root)) for k in kinds}


def _kind(kind: str) -> Kind:
    try:
        return KINDS[kind]
    except KeyError:
        raise AtlantisError(
            f"no kind of shipped file named {kind!r}; expected one of {', '.join(KINDS)}"
        ) from None


def _candidates(kind: Kind, name: str, root: Path, robot: Path | None) -> Iterator[Path]:
    """The shipped paths a name may mean, best first."""
    plain = name.removesuffix(kind.suffix) if kind.suffix else name
    if kind.name == "mission" and "/" not in plain:
        # A mission name alone is fine where only one robot has a mission of that name.
        yield from sorted(root.glob(f"robots/*/missions/{plain}.toml"))
        return
    if kind.name == "program" and "/" not in plain:
        if robot is not None:
            folder = robot if robot.is_dir() else robot.parent
            yield folder / "alfa" / f"{plain}.alfa"
        yield from sorted(root.glob(f"robots/*/alfa/{plain}.alfa"))
        yield from sorted(root.glob(f"examples/{plain}.alfa"))
        return
    if kind.name == "example":
        yield root / "examples" / plain
        yield from sorted(root.glob(f"examples/{plain}.*"))
        return
    stars = kind.pattern.count("*")
    parts = plain.split("/")
    if len(parts) != stars:
        return
    filled = kind.pattern
    for part in parts:
        filled = filled.replace("*", part, 1)
    yield root / (filled if filled.endswith(kind.suffix) else filled + kind.suffix)


def resolve(kind: str, name: str | os.PathLike[str], *, robot: Path | None = None) -> Path:
    """The file ``name`` stands for: the path itself when it exists, else the shipped file of
    that kind and name (a robot's program is looked up beside ``robot`` first).

    A robot may also be named by its folder. An unknown name is a :class:`NotFoundError` that
    lists the nearest shipped names.
    """
    spec = _kind(kind)
    path = Path(name)
    if path.is_file():
        return path
    if spec.name == "robot" and (path / "robot.toml").is_file():
        return path / "robot.toml"
    text = os.fspath(name)
    root = find_data_root()
    if root is not None and not path.is_absolute():
        for candidate in _candidates(spec, text, root, robot):
            if candidate.is_file():
                return candidate
    raise NotFoundError(_not_found(spec, text, root))


def _not_found(kind: Kind, text: str, root: Path | None) -> str:
    if root is None or Path(text).is_absolute():
        return f"{text}: no such file"
    message = f"{text}: no such file, and no shipped {kind.name} of that name"
    names = [n for n, _ in kind.entries(root)]
    near = difflib.get_close_matches(text.removesuffix(kind.suffix), names, n=3, cutoff=0.5)
    if near:
        return f"{message}; did you mean {', '.join(near)}?"
    if names:
        shown = ", ".join(names[:8]) + (", …" if len(names) > 8 else "")
        return f"{message} (shipped: {shown}; `atlantis data list {kind.name}` shows them all)"
    return message
