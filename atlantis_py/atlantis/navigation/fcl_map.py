"""The robot's own map of the boulders it believes in, in a python-fcl broad-phase manager, and
the check of a projected motion against it: the robot's footprint at each pose of the motion
(a box in a second manager) against the map, before the tactical planner commits to it.

The world is flat, so the footprint is a box standing on z = 0 (its middle at z = 0) and a
boulder a sphere centred at z = 0: the point of the box nearest the sphere's centre is then at
z = 0 too, so the two meet in 3-D exactly when the circle and the rectangle meet in 2-D. (A
sphere rather than an upright cylinder because FCL meets a sphere and a box in closed form,
and a cylinder only by GJK.) A boulder's sphere is grown by the planner's margin, which is
exactly the footprint grown by it with rounded corners.

A check costs what python-fcl's calls cost, so it makes as few as it can: one broad-phase
collide of the path's boxes (a manager of their own, made once for each path length) against
the map's manager, and for each pose only a translation and a rotation set in place. The
broad phase's callback stops at the first pair in contact (python-fcl's default one checks
every candidate pair when no contacts are gathered): about a fifth off a check.
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence

import fcl  # type: ignore[import-untyped]  # python-fcl ships no stubs
import numpy as np

__all__ = ["BoulderMap", "Pose"]

Pose = tuple[float, float, float]
"""``(x, y, heading)``: metres and radians."""

_HEIGHT = 1.0


class _Vector(array.array):  # type: ignore[type-arg]
    """Three doubles that python-fcl takes as a translation without a copy.

    python-fcl converts a translation with ``vector.astype(numpy.float64)`` into a typed
    memoryview, which copies a NumPy array each time (most of a pose's cost); a buffer whose
    ``astype`` is itself is read in place. The random-scene tests would fail if a translation
    were not applied.
    """

    def astype(self, _dtype: object) -> _Vector:
        """This vector itself: it already holds doubles."""
        return self


def _until_first_contact(o1: object, o2: object, data: fcl.CollisionData) -> bool:
    """A broad-phase callback that stops at the first pair in contact: the check wants a yes
    or no, and python-fcl's default callback goes on through every candidate pair unless
    contacts are being gathered."""
    if not data.done:
        fcl.collide(o1, o2, data.request, data.result)
        data.done = data.result.is_collision
    return bool(data.done)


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
        self._translations = [_Vector("d", (0.0, 0.0, 0.0)) for _ in range(max_poses)]
        self._rows = list(zip(self._boxes, self._translations, strict=True))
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
            fcl.CollisionObject(fcl.Sphere(r + self.margin), fcl.Transform(np.array([x, y, 0.0])))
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
        for (box, t), (x, y, h) in zip(self._rows, poses, strict=False):
            t[0] = x
            t[1] = y
            box.setTranslation(t)
            half = h * 0.5
            box.setQuatRotation((math.cos(half), 0.0, 0.0, math.sin(half)))
        return n

    def collides(self, poses: Sequence[Pose]) -> bool:
        """Whether the footprint at any of ``poses`` meets a boulder of the map."""
        if not poses or not self._boulders:
            return False
        n = self._place(poses)
        sweep = self._sweep(n)
        sweep.update()
        data = fcl.CollisionData(request=self._request)
        self._manager.collide(sweep, data, _until_first_contact)
        return bool(data.result.is_collision)

    def first_hit(self, poses: Sequence[Pose]) -> int | None:
        """The index of the first pose whose footprint meets a boulder, or None: one
        broad-phase check of the whole motion, then pose by pose only if it collides."""
        if not self.collides(poses):
            return None
        # The boxes stand where collides() put them: each alone against the map.
        for i, box in enumerate(self._boxes[: len(poses)]):
            data = fcl.CollisionData(request=self._request)
            self._manager.collide(box, data, _until_first_contact)
            if data.result.is_collision:
                return i
        return None  # pragma: no cover - the broad phase and the single checks agree
