"""The robot's own map of the boulders it believes in, in a python-fcl broad-phase manager, and
the check of a projected motion against it: the robot's footprint at each pose of the motion
(a box in a second manager) against the map, before the tactical planner commits to it.

The world is flat, so boulders are upright cylinders and the footprint a box of the same
height, all at z = 0: a 3-D collision between them is exactly the 2-D collision of a circle and
a rectangle. A boulder's cylinder is grown by the planner's margin, which is exactly the
footprint grown by it with rounded corners.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import fcl  # type: ignore[import-untyped]  # python-fcl ships no stubs
import numpy as np

__all__ = ["BoulderMap", "Pose"]

Pose = tuple[float, float, float]
"""``(x, y, heading)``: metres and radians."""

_HEIGHT = 1.0


class BoulderMap:
    """Believed boulders in an FCL dynamic AABB tree, and a reusable set of footprint boxes
    for the poses of a motion (at most ``max_poses`` a check)."""

    def __init__(
        self,
        length: float,
        width: float,
        *,
        margin: float = 0.0,
        max_poses: int = 64,
    ) -> None:
        self.length = length
        self.width = width
        self.margin = margin
        self._boulders: list[tuple[float, float, float]] = []
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.setup()
        self._request = fcl.CollisionRequest()
        # One box per pose, made once: a check only moves them, and a manager of its own lets
        # FCL's broad phase pair them with the map in one call.
        self._boxes = [
            fcl.CollisionObject(fcl.Box(length, width, _HEIGHT)) for _ in range(max_poses)
        ]
        self._translations = np.zeros((max_poses, 3))
        self._rotations = np.zeros((max_poses, 4))
        self._rows = list(
            zip(self._boxes, list(self._translations), list(self._rotations), strict=True)
        )
        self._sweeps: dict[int, fcl.DynamicAABBTreeCollisionManager] = {}

    @property
    def boulders(self) -> list[tuple[float, float, float]]:
        """``(x, y, radius)`` of every boulder in the map."""
        return list(self._boulders)

    def replace(self, boulders: Sequence[tuple[float, float, float]]) -> None:
        """Make the map hold exactly these boulders (a fresh tree: vision reposts them all)."""
        self._boulders = [(float(x), float(y), float(r)) for x, y, r in boulders]
        manager = fcl.DynamicAABBTreeCollisionManager()
        objects = [
            fcl.CollisionObject(
                fcl.Cylinder(r + self.margin, _HEIGHT), fcl.Transform(np.array([x, y, 0.0]))
            )
            for x, y, r in self._boulders
        ]
        if objects:
            manager.registerObjects(objects)
        manager.setup()
        self._manager = manager

    def _sweep(self, n: int) -> fcl.DynamicAABBTreeCollisionManager:
        manager = self._sweeps.get(n)
        if manager is None:
            manager = fcl.DynamicAABBTreeCollisionManager()
            manager.registerObjects(self._boxes[:n])
            manager.setup()
            self._sweeps[n] = manager
        return manager

    def _place(self, poses: Sequence[Pose]) -> int:
        n = len(poses)
        if n > len(self._boxes):
            raise ValueError(f"{n} poses, more than the map's {len(self._boxes)} a check")
        # Element by element into rows kept for each box: for ten poses this beats building
        # arrays, and python-fcl copies each row anyway.
        for (box, t, q), (x, y, h) in zip(self._rows, poses, strict=False):
            t[0] = x
            t[1] = y
            q[0] = math.cos(h * 0.5)
            q[3] = math.sin(h * 0.5)
            box.setTranslation(t)
            box.setQuatRotation(q)
        return n

    def collides(self, poses: Sequence[Pose]) -> bool:
        """Whether the footprint at any of ``poses`` meets a boulder of the map."""
        if not poses or not self._boulders:
            return False
        n = self._place(poses)
        sweep = self._sweep(n)
        sweep.update()
        data = fcl.CollisionData(request=self._request)
        self._manager.collide(sweep, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def first_hit(self, poses: Sequence[Pose]) -> int | None:
        """The index of the first pose whose footprint meets a boulder, or None: one
        broad-phase check of the whole motion, then pose by pose only if it collides."""
        if not self.collides(poses):
            return None
        for i, pose in enumerate(poses):
            box = self._boxes[0]
            box.setTranslation(np.array([pose[0], pose[1], 0.0]))
            box.setQuatRotation(np.array([math.cos(pose[2] / 2), 0.0, 0.0, math.sin(pose[2] / 2)]))
            data = fcl.CollisionData(request=self._request)
            self._manager.collide(box, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return i
        return None  # pragma: no cover - the broad phase and the single checks agree
