"""Navigation (Gat 1991, 5.3 and 5.4.3.2): Navigation Templates and their gradient, spin
assignment, the tactical and strategic planners, collisions sensed by the drive current and
grid recovery paths, and python-fcl checks of projected motions against the robot's own map.

The kernels are Rust (``core_rs/nav``, bound in ``atlantis._core``); this package reads the
robot face and the fact database only (never the world face) and is wired into a mission by
the missions layer through :func:`atlantis.navigation.builders.navigator_builder`.
See ``docs/navigation.md``.
"""

from atlantis._core import (
    NatField,
    TacticalPlanner,
    assign_spins,
    grid_path,
    project_to_goal,
    suggest_spins,
)
from atlantis.navigation.beliefs import Boulder, Spin, believed_boulders, given_spins
from atlantis.navigation.errors import NavigationError
from atlantis.navigation.fcl_map import BoulderMap
from atlantis.navigation.navigator import Navigator, NavigatorConfig

__all__ = [
    "Boulder",
    "BoulderMap",
    "NatField",
    "NavigationError",
    "Navigator",
    "NavigatorConfig",
    "Spin",
    "TacticalPlanner",
    "assign_spins",
    "believed_boulders",
    "given_spins",
    "grid_path",
    "project_to_goal",
    "suggest_spins",
]
