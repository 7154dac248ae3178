"""``atlantis data``: what ships with ATLANTIS (missions, worlds, robots, programs, instances,
examples) and where it lives, so a user can find a name to run or a file to copy and change."""

from __future__ import annotations

import argparse
import sys

from atlantis.errors import AtlantisError
from atlantis.resources import KINDS, catalogue, data_root, resolve

__all__ = ["add_data_commands"]


def cmd_data_list(args: argparse.Namespace) -> int:
    """Print every shipped name, by kind, with its path under the data folder."""
    root = data_root()
    shipped = catalogue(args.kind)
    if args.names:
        for entries in shipped.values():
            for name, _ in entries:
                print(name)
        return 0
    print(f"data folder: {root}")
    for kind, entries in shipped.items():
        print(f"\n{KINDS[kind].what} ({len(entries)}):")
        width = max((len(name) for name, _ in entries), default=0)
        for name, path in entries:
            print(f"  {name:<{width}}  {path.relative_to(root).as_posix()}")
    return 0


def cmd_data_path(args: argparse.Namespace) -> int:
    """Print the path a name stands for (or the data folder itself)."""
    if args.name is None:
        print(data_root())
        return 0
    kinds = [args.kind] if args.kind else list(KINDS)
    found: dict[str, str] = {}
    for kind in kinds:
        try:
            found[kind] = str(resolve(kind, args.name))
        except AtlantisError:
            continue
    if not found:
        # The one kind's own error names near names; across every kind, say how to look.
        if args.kind:
            resolve(args.kind, args.name)
        raise AtlantisError(
            f"{args.name}: nothing ships by that name (`atlantis data list` shows what does)"
        )
    if len(set(found.values())) > 1:
        choices = "; ".join(f"{kind}: {path}" for kind, path in found.items())
        raise AtlantisError(f"{args.name} names more than one thing ({choices}); give --kind")
    sys.stdout.write(next(iter(found.values())) + "\n")
    return 0


def add_data_commands(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``atlantis data list`` and ``atlantis data path`` to the top-level parser."""
    data = commands.add_parser(
        "data",
        help="list what ships (missions, worlds, robots, programs, instances, examples)",
        description=(
            "What ships with ATLANTIS. Every command that takes a file also takes one of these "
            "names: the argument is tried as a path first, then as a shipped name "
            "(`atlantis mission run toto/follow_wall`, `atlantis sim run office_floor toto "
            "wander`). Set ATLANTIS_DATA to a folder of the same shape to use your own."
        ),
    )
    data_commands = data.add_subparsers(dest="data_command", metavar="COMMAND", required=True)
    listing = data_commands.add_parser(
        "list",
        help="list the shipped names of every kind (or of one)",
        description="List the shipped names by kind, each with its path in the data folder.",
    )
    listing.add_argument("kind", nargs="?", choices=list(KINDS), help="only this kind")
    listing.add_argument("--names", action="store_true", help="print the bare names only")
    listing.set_defaults(handler=cmd_data_list)
    path = data_commands.add_parser(
        "path",
        help="print the file a name stands for",
        description=(
            "Print the file NAME stands for (a path that exists, else a shipped name), or the "
            "data folder when no NAME is given. Copy a shipped file from there to change it."
        ),
    )
    path.add_argument("name", metavar="NAME", nargs="?", help="e.g. toto/follow_wall, arroyo")
    path.add_argument("--kind", choices=list(KINDS), help="the kind of file NAME is")
    path.set_defaults(handler=cmd_data_path)
