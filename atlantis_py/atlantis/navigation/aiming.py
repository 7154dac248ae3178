"""Camera aiming (Gat 1991, 5.3.2): where Robbie has looked, and where to look next.

"If there were any unscanned areas between the robot's current heading and the current
gradient direction it would look there first, preferring to look closer to its own heading
than towards the gradient. If there were no unscanned areas, then the robot would scan the
area into which it was currently heading -- straight ahead if it was moving straight,
slightly to one side if it was turning."

:class:`ScannedAreas` is the record of what the cameras have taken in: a grid of cells, each
marked when a view's sector (between the cameras' near limit and the range out to which an
empty view counts as empty) covers its centre. The vision process posts each view as
``(scanned x y direction time)``; :meth:`ScannedAreas.record` reads it from the fact
database. :func:`aim` is the rule; :class:`CameraAimer` applies it each update and writes the
head's pan to the control layer's ``camera-pan`` parameter (Robbie's AIM-CAMERA drives the
pan actuator from it). It reads the robot's pose estimate and the navigator's heading (the
``goal-heading`` channel, the gradient's direction) from the robot face, never the world face.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

from atlantis.engines import Post, UpdateComputation
from atlantis.navigation.beliefs import FactsLike

__all__ = [
    "SCANNED_QUERY",
    "Aim",
    "AimerConfig",
    "AimerFactory",
    "CameraAimer",
    "ScannedAreas",
    "aim",
    "aimer_builder",
]

SCANNED_QUERY = "(scanned ?x ?y ?direction ?time)"

Pose = tuple[float, float, float]


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


@dataclass
class ScannedAreas:
    """The cells (``cell`` metres square) the cameras have taken in. A view from (x, y) in a
    direction covers the cells whose centres lie within ``fov``/2 of it, between ``near``
    (the cameras see nothing nearer) and ``far`` (the range out to which the vision mapper
    counts an empty view as empty: its ``clear_range``). The grid grows with the ground
    covered, a cell at most once."""

    cell: float = 1.0
    fov: float = math.radians(30.0)
    near: float = 2.0
    far: float = 10.0
    _cells: set[tuple[int, int]] = field(default_factory=set, repr=False)
    _seen: set[float] = field(default_factory=set, repr=False)
    #: Every view recorded from the facts, ``(x, y, direction)``, in order.
    views: list[Pose] = field(default_factory=list, repr=False)

    def __len__(self) -> int:
        return len(self._cells)

    def _sector(
        self, x: float, y: float, direction: float, near: float, far: float, half: float
    ) -> list[tuple[int, int]]:
        out = []
        lo_i, hi_i = math.floor((x - far) / self.cell), math.floor((x + far) / self.cell)
        lo_j, hi_j = math.floor((y - far) / self.cell), math.floor((y + far) / self.cell)
        for i in range(lo_i, hi_i + 1):
            for j in range(lo_j, hi_j + 1):
                cx, cy = (i + 0.5) * self.cell - x, (j + 0.5) * self.cell - y
                rho = math.hypot(cx, cy)
                if near <= rho <= far and abs(_wrap(math.atan2(cy, cx) - direction)) <= half:
                    out.append((i, j))
        return out

    def mark(self, x: float, y: float, direction: float) -> int:
        """Record one view; returns how many cells it newly covered."""
        before = len(self._cells)
        self._cells.update(self._sector(x, y, direction, self.near, self.far, self.fov / 2))
        return len(self._cells) - before

    def assume_clear(self, x: float, y: float, heading: float, length: float = 6.0) -> None:
        """Mark the ground just ahead as scanned: the robot cannot see nearer than ``near``,
        so it must be told the area in front of it is clear before it can move (5.3.6)."""
        self._cells.update(self._sector(x, y, heading, 0.0, length, math.radians(45.0)))

    def is_scanned(self, x: float, y: float) -> bool:
        """Whether the cell holding (x, y) has been taken in."""
        return (math.floor(x / self.cell), math.floor(y / self.cell)) in self._cells

    def unscanned(self, x: float, y: float, direction: float) -> int:
        """How many cells of the view from (x, y) in ``direction`` are not yet scanned."""
        sector = self._sector(x, y, direction, self.near, self.far, self.fov / 2)
        return sum(1 for c in sector if c not in self._cells)

    def record(self, facts: FactsLike) -> int:
        """Mark every ``(scanned x y direction time)`` view not recorded yet; returns how
        many were new."""
        new = 0
        for row in facts.query(SCANNED_QUERY):
            s = {str(k).lstrip("?"): v for k, v in dict(row).items()}
            t = float(s["time"])
            if t in self._seen:
                continue
            self._seen.add(t)
            view = (float(s["x"]), float(s["y"]), float(s["direction"]))
            self.views.append(view)
            self.mark(*view)
            new += 1
        return new


def aim(
    pose: Pose,
    gradient: float,
    areas: ScannedAreas,
    *,
    pan_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2),
    min_unscanned: int = 3,
    straight: float = math.radians(5.0),
) -> float:
    """The head's pan (rad from the heading, left > 0) by the rule of 5.3.2: the first view,
    from the heading toward the gradient direction a half field of view at a time, with at
    least ``min_unscanned`` unscanned cells; failing that straight ahead when the gradient is
    within ``straight`` of the heading, else half a field of view toward the turn."""
    x, y, heading = pose
    lo, hi = pan_limits
    delta = _wrap(gradient - heading)
    step = areas.fov / 2
    count = math.floor(abs(delta) / step)
    pans = [math.copysign(k * step, delta) for k in range(count + 1)]
    if abs(delta) - count * step > 1e-9:
        pans.append(delta)
    for pan in pans:
        pan = min(max(pan, lo), hi)
        if areas.unscanned(x, y, heading + pan) >= min_unscanned:
            return pan
    if abs(delta) <= straight:
        return min(max(0.0, lo), hi)
    return min(max(math.copysign(min(abs(delta), step), delta), lo), hi)


class AimingFace(Protocol):
    """What the aimer uses of the robot face."""

    def sensor(self, interface: str) -> float:
        """The held reading of a sensor interface."""

    def read(self, name: str) -> Any:
        """The value of a channel (the navigator's goal-heading)."""

    def set_parameter(self, name: str, value: float) -> None:
        """Set a parameter channel (camera-pan)."""


@dataclass(frozen=True)
class AimerConfig:
    """Where the aimer reads and writes (Robbie's drive.alfa and robot.toml by default)."""

    pose_sensors: tuple[str, str, str] = ("_odo_x", "_odo_y", "_odo_heading")
    gradient_channel: str = "goal-heading"
    pan_parameter: str = "camera-pan"
    pan_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    fov: float = math.radians(30.0)
    near: float = 2.0
    far: float = 10.0
    cell: float = 1.0
    min_unscanned: int = 3
    assume_clear: bool = True
    # A query: while it has a solution, another activity holds the head (the interceptor's
    # ``(camera-on ?martian)`` while it aims at a martian) and the aimer leaves the pan alone.
    yield_to: str | None = None


@dataclass(frozen=True)
class Aim:
    """One update of the aimer: when, where the robot believed it was, the gradient's
    direction, how many views its record held (``ScannedAreas.views``), the pan the rule chose,
    and whether it was set (False: the head was held by another)."""

    time: float
    pose: Pose
    gradient: float
    views: int
    pan: float
    set: bool


class CameraAimer:
    """The camera-aiming activity: each update records the views vision posted, applies
    :func:`aim` and sets the head's pan parameter. One per robot, across starts."""

    def __init__(self, face: AimingFace, config: AimerConfig | None = None) -> None:
        self.face = face
        self.config = c = config or AimerConfig()
        self.areas = ScannedAreas(cell=c.cell, fov=c.fov, near=c.near, far=c.far)
        self.started = False
        self.pans: list[float] = []
        self.log: list[Aim] = []

    def pose(self) -> Pose:
        """The robot's own pose estimate."""
        px, py, ph = self.config.pose_sensors
        return (self.face.sensor(px), self.face.sensor(py), self.face.sensor(ph))

    def update(self, facts: FactsLike) -> float:
        """One update: record new views, choose the pan and set it, unless ``yield_to``
        holds; returns the pan chosen."""
        c = self.config
        pose = self.pose()
        if not self.started:
            self.started = True
            if c.assume_clear:
                self.areas.assume_clear(*pose)
        self.areas.record(facts)
        gradient = float(self.face.read(c.gradient_channel))
        pan = aim(
            pose, gradient, self.areas, pan_limits=c.pan_limits, min_unscanned=c.min_unscanned
        )
        held = c.yield_to is not None and bool(list(facts.query(c.yield_to)))
        if not held:
            self.face.set_parameter(c.pan_parameter, pan)
            self.pans.append(pan)
        now = float(getattr(self.face, "time", math.nan))
        self.log.append(Aim(now, pose, gradient, len(self.areas.views), pan, not held))
        return pan


class AimerComputation(UpdateComputation):
    """The aimer as a deliberative process (an engine of atlantis.engines): an update
    per granted unit, never done; the sequencer stops it."""

    def __init__(self, aimer: CameraAimer, facts: FactsLike) -> None:
        self.aimer = aimer
        self.facts = facts
        super().__init__()

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        self.aimer.update(self.facts)
        return (), False

    def cancel(self) -> None:
        """Stop aiming (the head stays where it was last put)."""
        self.cancelled = True


class AimerFactory:
    """The process factory an aimer builder returns, ``factory(args, facts, now)``; every
    start of the process drives the one :attr:`aimer`, which a caller may inspect (its
    :attr:`CameraAimer.log`)."""

    def __init__(self, aimer: CameraAimer) -> None:
        self.aimer = aimer

    def __call__(self, args: tuple[Any, ...], facts: FactsLike, now: float) -> AimerComputation:
        return AimerComputation(self.aimer, facts)


def aimer_builder(context: Any) -> AimerFactory:
    """The builder a mission names, ``builder = "atlantis.navigation.aiming:aimer_builder"``:
    a camera aimer on the robot face; ``options`` are :class:`AimerConfig` fields."""
    face = context.robot
    if face is None:
        raise ValueError("camera aiming needs the robot: run the mission on the simulator")
    if context.mode != "deterministic":
        raise ValueError("the aimer builder needs mode = deterministic")
    known = {f.name for f in fields(AimerConfig)}
    options: Mapping[str, Any] = context.options
    unknown = sorted(set(options) - known)
    if unknown:
        raise ValueError(f"unknown aimer options: {', '.join(unknown)}")
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    return AimerFactory(CameraAimer(face, AimerConfig(**values)))
