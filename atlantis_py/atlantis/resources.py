"""Where the data ATLANTIS ships lives: robots/, sim/worlds/, schemas/ and planners/asp/.

They are part of the package (``atlantis/data/``, which the checkout's top-level ``robots``,
``sim``, ``schemas`` and ``planners`` point into), so an installed wheel runs a mission or a
planner from any folder. ``$ATLANTIS_DATA`` names another folder of the same shape to use
instead: a researcher's own robots and worlds.
"""

from __future__ import annotations

import os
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
