"""Random Mars worlds for the simulated Robbie (thesis 5.4.2-5.4.3, figures 5.4-2, 5.4-4 and A-1).

The thesis ran its rock-and-martian experiments on "a cluttered artificial world full of
obstacles [...] randomly generated", about 50 m wide by 40 m high, with a home base for refuelling
in the upper-left corner, rock quarries ("sources") of several colours, and martians that move in
straight lines, bounce off the world's boundaries and now and then change speed and direction.
:func:`generate_mars` writes such a world as the TOML text of ``docs/sim.md``; the same arguments
give the same text, byte for byte.

Coordinates follow the appendix's transcript: the cluttered area is centred on the origin, the
robot starts at the home base at ``(-width/2, height/2)`` (``x=-25 y=20`` for the default size),
heading east (``h=0``), and a clear apron of :data:`APRON` metres runs between the clutter and the
world's walls, so the home base in the corner is not pressed against them.

Guarantees, for every seed: no boulder or low rock lies on the home base or a quarry (nor within
:data:`SITE_CLEARANCE` of their edges), none within :data:`START_CLEARANCE` of the start or in the
strip ahead of it that the robot is told is clear (the thesis's "light polygon", 5.3.6), every
obstacle lies inside the cluttered area, and every quarry can be reached from the home base by a
body :data:`ROBOT_CLEARANCE` metres wide on each side (checked on a grid; boulders that would shut
a quarry in are drawn again).
"""

from __future__ import annotations

import heapq
import math
import os
import random
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "APRON",
    "COLOURS",
    "HOME_RADIUS",
    "ROBOT_CLEARANCE",
    "SITE_CLEARANCE",
    "START_CLEARANCE",
    "generate_mars",
    "generate_mars_file",
    "mars_bounds",
    "mars_start",
]

APRON = 3.0
"""Metres of open ground between the cluttered area and the world's walls."""

HOME_RADIUS = 2.5
"""Radius of the home base (m): Robbie is 3 m long, so it fits inside while it refuels."""

START_CLEARANCE = 3.0
"""No obstacle comes nearer than this (m) to the start, the centre of the home base."""

SITE_CLEARANCE = 1.0
"""Metres kept free of obstacles around the edge of the home base and of every quarry."""

CLEAR_AHEAD = (8.0, 2.0)
"""Length and half-width (m) of the strip east of the start that is kept clear: the thesis's robot
cannot see the ground just in front of it and is told a priori that it is clear (5.3.6)."""

ROBOT_CLEARANCE = 0.9
"""Half the narrowest gap (m) the reachability check lets through: Robbie is 1.5 m wide (5.3)."""

COLOURS = ("blue", "green", "red", "yellow", "white", "orange")
"""Rock colours, in the order quarries take them: the appendix's run orders blue, red and green."""

_GRID = 0.5
_MAX_TRIES = 2000
_MAX_REPAIRS = 200

Point = tuple[float, float]


@dataclass(frozen=True)
class _Boulder:
    """A tall obstacle: a circle (``points`` empty) or a polygon around ``center``."""

    center: Point
    radius: float  # the circle's radius, or the polygon's bounding radius about center
    points: tuple[Point, ...] = ()


@dataclass(frozen=True)
class _Quarry:
    name: str
    center: Point
    radius: float
    colours: tuple[str, ...]
    mean_interval: float
    capacity: int
    initial: int


@dataclass(frozen=True)
class _Rock:
    center: Point
    radius: float
    height: float


@dataclass(frozen=True)
class _Martian:
    position: Point
    velocity: Point
    turn_interval: float


def mars_bounds(width: float = 50.0, height: float = 40.0) -> tuple[float, float, float, float]:
    """The world's bounds (xmin, ymin, xmax, ymax): the cluttered area plus the apron."""
    return (-width / 2 - APRON, -height / 2 - APRON, width / 2 + APRON, height / 2 + APRON)


def mars_start(width: float = 50.0, height: float = 40.0) -> tuple[float, float, float]:
    """The start pose (x, y, heading in radians): the home base's centre, heading east."""
    return (-width / 2, height / 2, 0.0)


def generate_mars(
    seed: int,
    obstacles: int = 150,
    width: float = 50.0,
    height: float = 40.0,
    quarries: int = 4,
    martians: int = 3,
    rocks: int = 60,
) -> str:
    """The TOML text of a random cluttered Mars world, the same for the same arguments.

    ``obstacles`` boulders (polygons and circles, the first of them a large central one, as in
    the corridor experiment's figures 5.4-9 and 5.4-10), ``rocks`` low rocks the robot drives over,
    ``quarries`` rock sources and ``martians`` wanderers, in a ``width`` x ``height`` cluttered
    area. Raises ``ValueError`` for negative counts, a world too small for its quarries, or clutter
    so dense that no placement keeps the quarries reachable.
    """
    if min(obstacles, quarries, martians, rocks) < 0:
        raise ValueError("obstacles, quarries, martians and rocks must not be negative")
    if width < 20.0 or height < 20.0:
        raise ValueError(f"the cluttered area must be at least 20 m x 20 m, not {width} x {height}")
    gen = _Generator(random.Random(seed), width, height)
    for index in range(quarries):
        gen.quarry(index)
    boulders = [gen.central_boulder()] if obstacles > 0 else []
    boulders += [gen.boulder() for _ in range(obstacles - len(boulders))]
    boulders = gen.keep_reachable(boulders)
    low = [gen.rock(boulders) for _ in range(rocks)]
    wanderers = [gen.martian(boulders) for _ in range(martians)]
    return _to_toml(seed, width, height, gen.quarries, boulders, low, wanderers, obstacles)


def generate_mars_file(
    path: str | os.PathLike[str],
    seed: int,
    *,
    obstacles: int = 150,
    width: float = 50.0,
    height: float = 40.0,
    quarries: int = 4,
    martians: int = 3,
    rocks: int = 60,
) -> str:
    """Write :func:`generate_mars` with these arguments to ``path`` and return the text."""
    text = generate_mars(seed, obstacles, width, height, quarries, martians, rocks)
    with open(path, "w", encoding="utf-8") as out:
        out.write(text)
    return text


class _Generator:
    """Draws the parts of one world from one random stream, in a fixed order."""

    def __init__(self, rng: random.Random, width: float, height: float) -> None:
        self.rng = rng
        self.xmin, self.xmax = -width / 2, width / 2
        self.ymin, self.ymax = -height / 2, height / 2
        self.home: Point = (self.xmin, self.ymax)
        self.quarries: list[_Quarry] = []
        self.bounds = mars_bounds(width, height)

    # -- sites -----------------------------------------------------------------------------

    def quarry(self, index: int) -> _Quarry:
        """Add a quarry well inside the clutter, far from the home base and from the others."""
        rng = self.rng
        others = self.quarries
        span = min(self.xmax - self.xmin, self.ymax - self.ymin)
        for tries in range(_MAX_TRIES):
            spacing = max(2.0, span * 0.2 * (1.0 - tries / _MAX_TRIES))
            radius = round(rng.uniform(1.0, 1.5), 2)
            center = (
                rng.uniform(self.xmin + 2.0 + radius, self.xmax - 2.0 - radius),
                rng.uniform(self.ymin + 2.0 + radius, self.ymax - 2.0 - radius),
            )
            if math.dist(center, self.home) < max(spacing * 1.5, HOME_RADIUS + radius + 4.0):
                continue
            if any(math.dist(center, q.center) < spacing + radius + q.radius for q in others):
                continue
            break
        else:
            raise ValueError(f"no room for {index + 1} quarries in this world")
        colours = [COLOURS[index % len(COLOURS)]]
        if rng.random() < 0.3:
            colours.append(rng.choice([c for c in COLOURS if c != colours[0]]))
        name = f"{colours[0]}-source"
        if any(q.name == name for q in others):
            name = f"{name}-{index + 1}"
        capacity = rng.randint(15, 30)
        quarry = _Quarry(
            name=name,
            center=center,
            radius=radius,
            colours=tuple(colours),
            mean_interval=round(rng.uniform(300.0, 900.0), 1),
            capacity=capacity,
            initial=rng.randint(capacity // 2, capacity),
        )
        others.append(quarry)
        return quarry

    # -- obstacles -------------------------------------------------------------------------

    def allowed(self, center: Point, radius: float) -> bool:
        """Whether a disc lies inside the clutter, off the sites, the start and the strip ahead."""
        x, y = center
        if not (
            self.xmin + radius <= x <= self.xmax - radius
            and self.ymin + radius <= y <= self.ymax - radius
        ):
            return False
        if math.dist(center, self.home) < max(HOME_RADIUS + SITE_CLEARANCE, START_CLEARANCE) + (
            radius
        ):
            return False
        if any(
            math.dist(center, q.center) < q.radius + SITE_CLEARANCE + radius for q in self.quarries
        ):
            return False
        length, half = CLEAR_AHEAD
        hx, hy = self.home
        nearest = (min(max(x, hx), hx + length), min(max(y, hy - half), hy + half))
        return math.dist(center, nearest) >= radius

    def polygon(self, center: Point, size: float, corners: int) -> _Boulder:
        """A star-shaped polygon about ``center``: corners at jittered angles and radii."""
        rng = self.rng
        turn = rng.uniform(0.0, 2 * math.pi)
        step = 2 * math.pi / corners
        points: list[Point] = []
        for k in range(corners):
            angle = turn + k * step + rng.uniform(-0.35, 0.35) * step
            reach = size * rng.uniform(0.55, 1.0)
            points.append(
                (
                    round(center[0] + reach * math.cos(angle), 3),
                    round(center[1] + reach * math.sin(angle), 3),
                )
            )
        bound = max(math.dist(center, p) for p in points)
        return _Boulder(center=center, radius=bound, points=tuple(points))

    def central_boulder(self) -> _Boulder:
        """The large obstacle near the middle that the corridor experiment goes around."""
        rng = self.rng
        cx, cy = (self.xmin + self.xmax) / 2, (self.ymin + self.ymax) / 2
        for tries in range(_MAX_TRIES):
            size = max(2.0, rng.uniform(4.0, 6.0) * (1.0 - tries / _MAX_TRIES))
            center = (cx + rng.uniform(-4.0, 4.0), cy + rng.uniform(-3.0, 3.0))
            if self.allowed(center, size):
                return self.polygon(center, size, rng.randint(10, 14))
        return self.boulder()

    def boulder(self) -> _Boulder:
        """A polygon (three times in five) or a circle, somewhere allowed."""
        rng = self.rng
        for _ in range(_MAX_TRIES):
            is_polygon = rng.random() < 0.6
            size = rng.uniform(0.5, 2.0) if is_polygon else rng.uniform(0.25, 1.0)
            center = (rng.uniform(self.xmin, self.xmax), rng.uniform(self.ymin, self.ymax))
            if not self.allowed(center, size):
                continue
            if is_polygon:
                return self.polygon(center, size, rng.randint(5, 8))
            return _Boulder(center=center, radius=round(size, 3))
        raise ValueError("no room left for another boulder")

    def rock(self, boulders: list[_Boulder]) -> _Rock:
        """A low rock on open ground (not inside a boulder's bounding circle)."""
        rng = self.rng
        for _ in range(_MAX_TRIES):
            radius = round(rng.uniform(0.1, 0.35), 3)
            center = (rng.uniform(self.xmin, self.xmax), rng.uniform(self.ymin, self.ymax))
            if not self.allowed(center, radius):
                continue
            if any(math.dist(center, b.center) < b.radius + radius for b in boulders):
                continue
            return _Rock(center=center, radius=radius, height=round(rng.uniform(0.05, 0.3), 3))
        raise ValueError("no room left for another rock")

    def martian(self, boulders: list[_Boulder]) -> _Martian:
        """A martian on open ground away from the start, moving slower than the robot's 0.1 m/s."""
        rng = self.rng
        for _ in range(_MAX_TRIES):
            position = (rng.uniform(self.xmin, self.xmax), rng.uniform(self.ymin, self.ymax))
            if math.dist(position, self.home) < 8.0:
                continue
            if any(math.dist(position, b.center) < b.radius + 0.5 for b in boulders):
                continue
            speed = rng.uniform(0.02, 0.08)
            heading = rng.uniform(0.0, 2 * math.pi)
            return _Martian(
                position=position,
                velocity=(speed * math.cos(heading), speed * math.sin(heading)),
                turn_interval=round(rng.uniform(200.0, 600.0), 1),
            )
        raise ValueError("no room left for another martian")

    # -- reachability ----------------------------------------------------------------------

    def keep_reachable(self, boulders: list[_Boulder]) -> list[_Boulder]:
        """Redraw the first boulder that shuts a quarry off from the home base, until none does.

        The first such boulder is the one that ends the longest prefix of the boulders leaving
        every quarry reachable; one widest-path search a repair finds it (see _Grid.cut)."""
        grid = _Grid(self.bounds, _GRID)
        goals = [grid.cell(q.center) for q in self.quarries]
        start = grid.cell(self.home)
        footprints = [grid.footprint(b, ROBOT_CLEARANCE) for b in boulders]
        for _ in range(_MAX_REPAIRS):
            culprit = grid.cut(footprints, start, goals)
            if culprit is None:
                return boulders
            boulders[culprit] = self.boulder()
            footprints[culprit] = grid.footprint(boulders[culprit], ROBOT_CLEARANCE)
        raise ValueError("the clutter is too dense to keep every quarry reachable")


Footprint = tuple[slice, slice, npt.NDArray[np.bool_]]


class _Grid:
    """Cells of the world, for the reachability check of a body with a given clearance."""

    def __init__(self, bounds: tuple[float, float, float, float], cell: float) -> None:
        self.xmin, self.ymin, xmax, ymax = bounds
        self.size = cell
        self.nx = math.ceil((xmax - self.xmin) / cell)
        self.ny = math.ceil((ymax - self.ymin) / cell)
        self.xs = self.xmin + (np.arange(self.nx) + 0.5) * cell
        self.ys = self.ymin + (np.arange(self.ny) + 0.5) * cell
        edge = math.ceil(ROBOT_CLEARANCE / cell)
        self.walls = np.zeros((self.ny, self.nx), dtype=bool)
        self.walls[:edge, :] = self.walls[-edge:, :] = True
        self.walls[:, :edge] = self.walls[:, -edge:] = True

    def cell(self, point: Point) -> tuple[int, int]:
        """The (row, column) holding a point."""
        col = min(self.nx - 1, max(0, int((point[0] - self.xmin) / self.size)))
        row = min(self.ny - 1, max(0, int((point[1] - self.ymin) / self.size)))
        return row, col

    def footprint(self, boulder: _Boulder, clearance: float) -> Footprint:
        """The cells whose centres lie within ``clearance`` of the boulder, as a window and mask."""
        reach = boulder.radius + clearance
        cx, cy = boulder.center
        c0 = max(0, int((cx - reach - self.xmin) / self.size))
        c1 = min(self.nx, int((cx + reach - self.xmin) / self.size) + 1)
        r0 = max(0, int((cy - reach - self.ymin) / self.size))
        r1 = min(self.ny, int((cy + reach - self.ymin) / self.size) + 1)
        x, y = np.meshgrid(self.xs[c0:c1], self.ys[r0:r1])
        if not boulder.points:
            mask = (x - cx) ** 2 + (y - cy) ** 2 < reach**2
        else:
            mask = _near_polygon(x, y, boulder.points, clearance)
        return slice(r0, r1), slice(c0, c1), mask

    def connected(
        self, footprints: list[Footprint], start: tuple[int, int], goals: list[tuple[int, int]]
    ) -> bool:
        """Whether every goal cell is reachable from the start cell through free cells."""
        return self.cut(footprints, start, goals) is None

    def cut(
        self, footprints: list[Footprint], start: tuple[int, int], goals: list[tuple[int, int]]
    ) -> int | None:
        """The index of the first footprint whose prefix shuts a goal off, or None if none does.

        A cell is free for the prefix of ``j`` footprints when the first footprint covering it
        comes at ``j`` or later, so the longest connected prefix is the smallest, over the goals,
        of the widest path's bottleneck from the start: one search instead of a binary search of
        flood fills (adding footprints only blocks cells, so the prefixes' reachability is
        monotone and both give the same index)."""
        count = len(footprints)
        first = np.full((self.ny, self.nx), count, dtype=np.int64)
        # Painted last to first, so each cell keeps the earliest footprint that covers it.
        for index in range(count - 1, -1, -1):
            rows, cols, mask = footprints[index]
            first[rows, cols][mask] = index
        first[self.walls] = -1
        first[start] = count
        longest = _widest_bottleneck(
            first.ravel().tolist(),
            self.nx,
            start[0] * self.nx + start[1],
            {row * self.nx + col for row, col in goals},
        )
        return None if longest >= count else max(longest, 0)


def _widest_bottleneck(values: list[int], width: int, start: int, goals: set[int]) -> int:
    """The smallest over ``goals`` of the largest, over 4-connected paths from ``start``, of the
    least value on the path (cells of negative value are never entered); -1 if a goal is cut off.

    A maximin Dijkstra: levels are settled from the highest down, and a flood through cells of at
    least the current level settles them at that level with no heap traffic."""
    size = len(values)
    best = [-1] * size
    best[start] = values[start]
    heap = [(-values[start], start)]
    waiting = set(goals)
    answer = values[start]
    while heap and waiting:
        level, cell = heapq.heappop(heap)
        level = -level
        if level < best[cell]:
            continue
        stack = [cell]
        while stack:
            here = stack.pop()
            if here in waiting:
                waiting.discard(here)
                answer = min(answer, level)
            row, col = divmod(here, width)
            for there in (
                here - width if row > 0 else -1,
                here + width if here + width < size else -1,
                here - 1 if col > 0 else -1,
                here + 1 if col + 1 < width else -1,
            ):
                if there < 0:
                    continue
                value = values[there]
                reach = level if value >= level else value
                if reach < 0 or reach <= best[there]:
                    continue
                best[there] = reach
                if reach == level:
                    stack.append(there)
                else:
                    heapq.heappush(heap, (-reach, there))
    return -1 if waiting else answer


def _near_polygon(
    x: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
    points: tuple[Point, ...],
    clearance: float,
) -> npt.NDArray[np.bool_]:
    """Points inside the polygon (even-odd rule) or within ``clearance`` of one of its edges."""
    inside = np.zeros(x.shape, dtype=bool)
    near = np.zeros(x.shape, dtype=bool)
    for (ax, ay), (bx, by) in zip(points, points[1:] + points[:1], strict=True):
        crosses = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = ax + (y - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (x < at)
        dx, dy = bx - ax, by - ay
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        near |= (x - ax - t * dx) ** 2 + (y - ay - t * dy) ** 2 < clearance**2
    return inside | near


# -- TOML ------------------------------------------------------------------------------------


def _num(value: float, digits: int = 3) -> str:
    """A float as TOML, rounded to ``digits`` decimals (millimetres) and never ``-0.0``."""
    rounded = round(float(value), digits)
    return repr(rounded + 0.0)


def _pair(point: Point, digits: int = 3) -> str:
    return f"[{_num(point[0], digits)}, {_num(point[1], digits)}]"


def _to_toml(
    seed: int,
    width: float,
    height: float,
    quarries: list[_Quarry],
    boulders: list[_Boulder],
    rocks: list[_Rock],
    martians: list[_Martian],
    obstacles: int,
) -> str:
    """The world as TOML text, with a header saying where it comes from and what it assumes."""
    x0, y0, _ = mars_start(width, height)
    lines = [
        "# A Mars world for the simulated Robbie, written by atlantis.sim.mars.generate_mars(",
        f"#     seed={seed}, obstacles={obstacles}, width={width}, height={height},",
        f"#     quarries={len(quarries)}, martians={len(martians)}, rocks={len(rocks)})",
        "# Thesis 5.4.2 (figure 5.4-2: a randomly generated cluttered world, about 50 m wide by",
        "# 40 high), 5.4.3 (rock quarries of several colours, a home base for refuelling,",
        "# martians that move in straight lines and bounce off the world's boundaries) and the",
        "# appendix (figure A-1; the run starts at the home base, x=-25 y=20, heading east).",
        "# Guessed: the 3 m apron between the clutter and the walls, the sizes and shapes of the",
        "# boulders and rocks, the quarries' colours, rates and capacities, the martians' speeds.",
        f"# Start the robot at ({_num(x0)}, {_num(y0)}, 0.0), the centre of the home base.",
        "",
        "[world]",
        f'name = "mars-{seed}"',
        "bounds = [" + ", ".join(_num(b) for b in mars_bounds(width, height)) + "]",
        "",
        "[home_base]",
        f"center = {_pair((x0, y0))}",
        f"radius = {_num(HOME_RADIUS)}",
    ]
    for q in quarries:
        colours = ", ".join(f'"{c}"' for c in q.colours)
        lines += [
            "",
            "[[quarry]]",
            f'name = "{q.name}"',
            f"center = {_pair(q.center)}",
            f"radius = {_num(q.radius)}",
            f"colours = [{colours}]",
            f"mean_interval = {_num(q.mean_interval)}",
            f"capacity = {q.capacity}",
            f"initial = {q.initial}",
        ]
    for m in martians:
        lines += [
            "",
            "[[martian]]",
            f"position = {_pair(m.position)}",
            f"velocity = {_pair(m.velocity, 4)}",
            f"turn_interval = {_num(m.turn_interval)}",
        ]
    for b in boulders:
        if b.points:
            points = ", ".join(_pair(p) for p in b.points)
            lines += ["", "[[polygon]]", f"points = [{points}]"]
        else:
            lines += ["", "[[circle]]", f"center = {_pair(b.center)}", f"radius = {_num(b.radius)}"]
    for r in rocks:
        lines += [
            "",
            "[[rock]]",
            f"center = {_pair(r.center)}",
            f"radius = {_num(r.radius)}",
            f"height = {_num(r.height)}",
        ]
    return "\n".join(lines) + "\n"
