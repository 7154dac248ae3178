"""Vision processing for the deliberative layer: stereo frames into the boulders the robot
believes are there (Gat 1991, 5.4.3.2: noisy stereo, myopia, phantom boulders).

A :class:`BoulderMapper` takes frames one at a time, each with the robot's *estimated* pose when
it was grabbed (odometry, never ground truth), moves the points into the world frame and keeps
them. :meth:`BoulderMapper.boulders` groups the points by grid connectivity, drops groups too
small or seen in too few frames (a phantom is one point of one frame), and fits a circle to each
of the others. Names are kept from call to call, so the same boulder keeps its name.

>>> import numpy as np
>>> mapper = BoulderMapper(min_points=4, min_frames=2)
>>> a = np.linspace(-1.2, 1.2, 9)  # the near side of a 0.5 m boulder 5 m ahead
>>> arc = np.column_stack([5.0 - 0.5 * np.cos(a), 0.5 * np.sin(a), np.full(9, 0.5)])
>>> mapper.add_frame(arc, (0.0, 0.0, 0.0)), mapper.add_frame(arc, (0.0, 0.0, 0.0))
(9, 9)
>>> [(b.name, round(b.x, 2), round(b.y, 2), round(b.radius, 2)) for b in mapper.boulders()]
[('b1', 5.0, 0.0, 0.5)]

:func:`vision_process` runs a mapper as a deliberative process (a generator in a
:class:`~atlantis.deliberative.process.GeneratorComputation`, unit "points") that reads frames
from a source it is given and posts ``(boulder ?name ?x ?y ?radius)`` facts. See the section
"Vision processing" of ``docs/deliberative.md``.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from atlantis.deliberative.corridors import Boulder
from atlantis.deliberative.process import Found, GeneratorComputation
from atlantis.vocabulary import Value

__all__ = [
    "BOULDER_PATTERN",
    "BoulderMapper",
    "Frame",
    "FrameQueue",
    "FrameSource",
    "RobotFrameSource",
    "boulder_facts",
    "fit_circle",
    "vision_process",
]

Pose = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]

#: The retract pattern of the facts the vision process posts: it owns every boulder fact.
BOULDER_PATTERN = "(boulder ?_ ?_ ?_ ?_)"


@dataclass(frozen=True)
class Frame:
    """One stereo frame: points (n, 3) in the robot frame (x forward, y left, z up), the robot's
    estimated pose ``(x, y, heading)`` when it was grabbed, and that (simulated) time."""

    points: FloatArray
    pose: Pose
    time: float = 0.0


FrameSource = Callable[[], Frame | None]
"""Called by the vision process for its next frame; None when there is none yet."""


def fit_circle(
    xy: FloatArray,
    weights: FloatArray | None = None,
    viewpoints: FloatArray | None = None,
    *,
    min_radius: float = 0.05,
    max_radius: float = 5.0,
    iterations: int = 40,
) -> tuple[float, float, float]:
    """The circle ``(x, y, radius)`` that the points ``xy`` (n, 2) lie on; ``weights`` are
    1/sigma^2 (m^-2) of each point's error, 1 each when not given.

    With ``viewpoints`` (n, 2: where the cameras were when each point was seen) the points are
    taken to be what stereo sees: the side of the boulder facing the cameras, each point on the
    line of sight from its viewpoint, with the noise along that line. Then:

    1. The *silhouette estimate*: the radius is sqrt(3) times the points' spread across the
       mean line of sight (a frame's columns spread the points evenly over the silhouette's
       width 2R), and the centre lies pi*R/4 beyond their centroid along that line (the mean
       depth of a half circle seen from afar). Range noise moves points along the lines of
       sight only, so it leaves the width alone and averages out of the depth. When the
       viewpoints surround the boulder (no gap of half a turn in their bearings from it) the
       start is the least-squares circle instead (below).
    2. The *ray fit*: the circle whose near surface best explains each point's range along its
       own line of sight (a point's range is the distance to where its ray meets the circle),
       with every ray made to meet the circle and the circle no wider than the rays that met
       it. Points whose rays pass far outside the start (phantoms) are left out. Its result is
       kept when it stays within half the start's radius of the start, in centre and radius,
       and within ``[min_radius, max_radius]``; otherwise the start is returned.

    Without viewpoints it is the least-squares circle (Gauss-Newton on the distance from the
    circle, from the algebraic Kasa fit), for points all round or on a long arc. Fewer than
    three points give their centroid and ``min_radius``. The radius is clamped to
    ``[min_radius, max_radius]``.

    Bias, honestly: the cameras see at most the half of a boulder that faces them. On such a
    view the plain least-squares circle is useless at Robbie's noise (5 cm per metre, as much as
    a boulder's radius at 15 m): points pushed behind the surface pull it to a small circle too
    near the robot, so it is not used there. The ray fit is the right model but ill-conditioned
    on one-sided views (a larger circle farther away fits the same arc nearly as well); the gate
    keeps it from running off, and then the silhouette estimate stands, which assumes an even
    spread over the visible width: a boulder cut by the edge of the field of view, or thinned by
    myopia on one side, comes out too small and shifted, and views from several directions
    (more than a half circle in view) put the centre a little too far from the robot.
    """
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    if n == 0:
        raise ValueError("fit_circle needs at least one point")
    raw = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64).reshape(n)
    w = raw / raw.sum() if raw.sum() > 0 else np.full(n, 1.0 / n)
    centroid = w @ pts

    def clamp(c: tuple[float, float, float]) -> tuple[float, float, float]:
        return c[0], c[1], float(min(max(c[2], min_radius), max_radius))

    if n < 3:
        return float(centroid[0]), float(centroid[1]), float(min_radius)
    algebraic = _kasa(pts, w, centroid, min_radius)
    least = _geometric(pts, w, algebraic, iterations)
    if viewpoints is None:
        return clamp(least if least is not None else algebraic)
    views = np.asarray(viewpoints, dtype=np.float64).reshape(n, 2)
    start = _silhouette(pts, w, centroid, views, min_radius, max_radius)
    if start is None:
        return clamp(least if least is not None else algebraic)
    if _surrounds(views, start) and least is not None and min_radius <= least[2] <= max_radius:
        start = least
    ray = _ray_fit(pts, views, raw, start, iterations)
    if ray is not None:
        moved = math.hypot(ray[0] - start[0], ray[1] - start[1])
        if (
            moved <= start[2] / 2
            and abs(ray[2] - start[2]) <= start[2] / 2
            and min_radius <= ray[2] <= max_radius
        ):
            return ray
    return clamp(start)


def _surrounds(viewpoints: FloatArray, circle: tuple[float, float, float]) -> bool:
    # Bearings of the viewpoints from the centre (the points themselves scatter all round it
    # with the noise): no gap of half a turn between neighbours means it was seen all round.
    bearings = np.sort(np.arctan2(viewpoints[:, 1] - circle[1], viewpoints[:, 0] - circle[0]))
    gaps = np.diff(np.concatenate([bearings, bearings[:1] + 2 * math.pi]))
    return float(gaps.max()) < math.pi


# How far (m) a ray may pass outside the circle, as a residual's scale: rays are exact in
# direction, so a miss is nearly a hard constraint.
_RAY_MISS = 0.02
# How much wider (m) than the widest ray that met it the circle may be: about a column's
# spacing at 10 m on Robbie (30 degrees over 48 columns).
_RAY_SLACK = 0.1


def _ray_fit(
    pts: FloatArray,
    views: FloatArray,
    weights: FloatArray,
    start: tuple[float, float, float],
    iterations: int,
) -> tuple[float, float, float] | None:
    sight = pts - views
    rho = np.hypot(sight[:, 0], sight[:, 1])
    if np.any(rho < 1e-9):
        return None
    u = sight / rho[:, None]
    # Rays that pass far outside the start are phantoms or strays: they would only widen it.
    d0 = np.array(start[:2]) - views
    off0 = np.abs(d0[:, 0] * u[:, 1] - d0[:, 1] * u[:, 0])
    keep = off0 <= 1.5 * start[2] + 0.2
    if int(keep.sum()) < 3:
        return None
    # Work relative to the start's centre: the finite differences then do not depend on where
    # in the world the boulder is.
    origin = np.array(start[:2], dtype=np.float64)
    v, u, rho, sw = views[keep] - origin, u[keep], rho[keep], np.sqrt(weights[keep])

    def residuals(p: FloatArray) -> FloatArray:
        d = p[:2] - v
        along = d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1]
        off = d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0]
        depth = along - np.sqrt(np.maximum(p[2] * p[2] - off * off, 0.0))
        miss = np.maximum(np.abs(off) - p[2], 0.0) / _RAY_MISS
        wide = max(p[2] - float(np.abs(off).max()) - _RAY_SLACK, 0.0) / _RAY_MISS
        return np.concatenate([(rho - depth) * sw, miss, [wide]])

    # Levenberg-Marquardt with a forward-difference Jacobian (three unknowns).
    p = np.array([0.0, 0.0, start[2]], dtype=np.float64)
    r = residuals(p)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(iterations):
        jac = np.empty((len(r), 3))
        for k in range(3):
            q = p.copy()
            q[k] += 1e-6
            jac[:, k] = (residuals(q) - r) / 1e-6
        a, g = jac.T @ jac, jac.T @ r
        while True:
            step = np.linalg.solve(a + lam * np.diag(np.diag(a) + 1e-9), -g)
            q = p + step
            rq = residuals(q)
            cq = float(rq @ rq)
            if cq < cost:
                p, r, cost, lam = q, rq, cq, max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
            if lam > 1e9:
                break
        if lam > 1e9 or float(np.abs(step).max()) < 1e-9:
            break
    if not np.all(np.isfinite(p)):
        return None
    return float(p[0] + origin[0]), float(p[1] + origin[1]), float(p[2])


def _silhouette(
    pts: FloatArray,
    w: FloatArray,
    centroid: FloatArray,
    viewpoints: FloatArray | None,
    min_radius: float,
    max_radius: float,
) -> tuple[float, float, float] | None:
    if viewpoints is None:
        return None
    sight = centroid - w @ np.asarray(viewpoints, dtype=np.float64).reshape(-1, 2)
    length = math.hypot(float(sight[0]), float(sight[1]))
    if length < 1e-9:
        return None
    u = sight / length
    across = (pts - centroid) @ np.array([-u[1], u[0]])
    r = math.sqrt(3.0 * float(w @ across**2))
    r = min(max(r, min_radius), max_radius)
    c = centroid + (math.pi / 4.0) * r * u
    return float(c[0]), float(c[1]), r


def _kasa(
    pts: FloatArray, w: FloatArray, centroid: FloatArray, min_radius: float
) -> tuple[float, float, float]:
    # x^2 + y^2 + D x + E y + F = 0 is linear in D, E, F: weighted least squares, shifted to the
    # centroid for conditioning.
    q = pts - centroid
    a = np.column_stack([q[:, 0], q[:, 1], np.ones(len(q))])
    b = -(q[:, 0] ** 2 + q[:, 1] ** 2)
    sw = np.sqrt(w)
    sol, *_ = np.linalg.lstsq(a * sw[:, None], b * sw, rcond=None)
    cx, cy = -sol[0] / 2.0, -sol[1] / 2.0
    r2 = cx * cx + cy * cy - sol[2]
    if not np.isfinite(r2) or r2 <= 0:
        return float(centroid[0]), float(centroid[1]), min_radius
    return float(cx + centroid[0]), float(cy + centroid[1]), math.sqrt(float(r2))


def _geometric(
    pts: FloatArray, w: FloatArray, start: tuple[float, float, float], iterations: int
) -> tuple[float, float, float] | None:
    c = np.array(start[:2], dtype=np.float64)
    r = float(start[2])
    for _ in range(iterations):
        d = pts - c
        dist = np.hypot(d[:, 0], d[:, 1])
        if np.any(dist < 1e-12):
            return None
        res = dist - r
        # Jacobian of (|p - c| - r) in (cx, cy, r).
        jac = np.column_stack([-d[:, 0] / dist, -d[:, 1] / dist, -np.ones(len(pts))])
        jtw = jac.T * w
        # A little damping keeps short, noisy arcs from sending the centre to infinity.
        normal = jtw @ jac + 1e-6 * np.eye(3)
        step = np.linalg.solve(normal, -(jtw @ res))
        c = c + step[:2]
        r = r + float(step[2])
        if not np.all(np.isfinite(c)) or not math.isfinite(r):
            return None
        if float(np.abs(step).max()) < 1e-7:
            break
    return float(c[0]), float(c[1]), abs(r)


@dataclass
class BoulderMapper:
    """Accumulates stereo frames in the world frame and reports the boulders they show.

    Parameters (metres unless said):

    - ``cell``: the grid cell points are grouped by; points in cells that touch (8-connected)
      belong to one boulder, so boulders closer than about a cell merge.
    - ``min_points``: a boulder needs at least this many points (after ``max_range``).
    - ``min_frames``: and points from at least this many distinct frames. A phantom is a single
      point of a single frame, so 2 already refuses phantoms; more refuses noise clumps too.
    - ``min_range``, ``max_range``: points nearer or farther from the robot are not kept. Range
      noise grows with distance (5 cm per metre on Robbie) and myopia thins far points, so far
      points blur boulders more than they help.
    - ``noise``: the range noise per metre of range; points are weighted by 1/(noise*range)^2
      and points farther than ``outlier`` such sigmas from a first fit are dropped before the
      second.
    - ``min_radius``, ``max_radius``: the radii a fit may give; a cluster wider than
      ``max_radius`` (a wall, several boulders in one clump) is still reported, with the radius
      clamped and its centre from the silhouette.
    - ``match``: a cluster whose centre is within ``match`` plus the old radius of a boulder
      named at the previous call keeps that name; otherwise it gets the next fresh name
      (``prefix`` and a number, in the order first reported).

    Every point is kept (the thesis's robot could keep about thirty frames; here memory grows
    with the frames and :meth:`boulders` costs time in proportion to the points kept).
    """

    cell: float = 0.4
    min_points: int = 10
    min_frames: int = 2
    min_range: float = 0.0
    max_range: float = 15.0
    noise: float = 0.05
    outlier: float = 3.0
    min_radius: float = 0.1
    max_radius: float = 3.0
    match: float = 1.0
    prefix: str = "b"
    _xy: list[FloatArray] = field(default_factory=list, repr=False)
    _view: list[FloatArray] = field(default_factory=list, repr=False)
    _sigma: list[FloatArray] = field(default_factory=list, repr=False)
    _frame: list[npt.NDArray[np.int64]] = field(default_factory=list, repr=False)
    _frames: int = field(default=0, repr=False)
    _named: dict[str, Boulder] = field(default_factory=dict, repr=False)
    _next: int = field(default=1, repr=False)
    # Fits by the exact set of points a cluster holds: points are only ever added, so a boulder
    # out of view keeps its cluster, and its fit (a pure function of those points) is reused
    # instead of refitted at every frame. Only the clusters of the last call are kept.
    _fits: dict[bytes, tuple[float, float, float] | None] = field(
        default_factory=dict, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        if self.cell <= 0 or self.min_points < 1 or self.min_frames < 1:
            raise ValueError("cell must be positive, min_points and min_frames at least 1")
        if not 0 < self.min_radius <= self.max_radius:
            raise ValueError("need 0 < min_radius <= max_radius")

    @property
    def frames(self) -> int:
        """Frames added so far."""
        return self._frames

    @property
    def points(self) -> int:
        """Points kept so far."""
        return sum(len(a) for a in self._xy)

    def add_frame(self, points: npt.ArrayLike, pose: Sequence[float]) -> int:
        """Add one frame: ``points`` (n, 3) in the robot frame, seen from the estimated
        ``pose`` (x, y, heading in rad). Returns the work done, the points processed (all of
        them, kept or not), the vision process's cost unit."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.size == 0:
            pts = pts.reshape(0, 3)
        if pts.ndim != 2 or pts.shape[1] < 2:
            raise ValueError(f"a frame's points must be (n, 3), not {pts.shape}")
        x, y, heading = (float(v) for v in pose)
        frame_id = self._frames
        self._frames += 1
        rng = np.hypot(pts[:, 0], pts[:, 1])
        keep = np.isfinite(rng) & (rng >= self.min_range) & (rng <= self.max_range)
        local = pts[keep, :2]
        c, s = math.cos(heading), math.sin(heading)
        world = np.column_stack(
            [x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]]
        )
        if len(world):
            self._xy.append(world)
            self._view.append(np.tile([x, y], (len(world), 1)))
            # A floor on sigma keeps a point right at the cameras from taking all the weight.
            self._sigma.append(np.maximum(self.noise * rng[keep], 0.01))
            self._frame.append(np.full(len(world), frame_id, dtype=np.int64))
        return len(pts)

    def boulders(self) -> list[Boulder]:
        """The boulders the frames so far show, in the order of their names' numbers."""
        if not self._xy:
            return []
        xy = np.concatenate(self._xy)
        view = np.concatenate(self._view)
        sigma = np.concatenate(self._sigma)
        frame = np.concatenate(self._frame)
        found: list[tuple[int, float, float, float]] = []
        fits: dict[bytes, tuple[float, float, float] | None] = {}
        for members in _clusters(xy, self.cell):
            if len(members) < self.min_points:
                continue
            if len(np.unique(frame[members])) < self.min_frames:
                continue
            key = members.tobytes()
            fit = (
                self._fits[key]
                if key in self._fits
                else self._fit(xy[members], view[members], sigma[members])
            )
            fits[key] = fit
            if fit is not None:
                found.append((int(members.min()), *fit))
        self._fits = fits
        # Earliest point first: the order of first sighting, which fixes the fresh names.
        found.sort()
        return self._name(found)

    def _fit(
        self, xy: FloatArray, view: FloatArray, sigma: FloatArray
    ) -> tuple[float, float, float] | None:
        w = 1.0 / sigma**2

        def fit(mask: npt.NDArray[np.bool_]) -> tuple[float, float, float]:
            return fit_circle(
                xy[mask],
                w[mask],
                view[mask],
                min_radius=self.min_radius,
                max_radius=self.max_radius,
            )

        everything = np.ones(len(xy), dtype=bool)
        cx, cy, r = fit(everything)
        residual = np.abs(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) - r)
        inliers = residual <= self.outlier * sigma
        if int(inliers.sum()) < self.min_points:
            return cx, cy, r
        return fit(inliers)

    def _name(self, found: list[tuple[int, float, float, float]]) -> list[Boulder]:
        taken: set[str] = set()
        named: dict[str, Boulder] = {}
        for _, x, y, r in found:
            best: tuple[float, str] | None = None
            for old in self._named.values():
                if old.name in taken:
                    continue
                d = math.hypot(x - old.x, y - old.y)
                if d <= self.match + old.radius and (best is None or (d, old.name) < best):
                    best = (d, old.name)
            if best is None:
                name = f"{self.prefix}{self._next}"
                self._next += 1
            else:
                name = best[1]
            taken.add(name)
            named[name] = Boulder(name, x, y, r)
        # Boulders not seen this time are forgotten for naming only after a call without them.
        self._named = named
        return sorted(named.values(), key=lambda b: int(b.name[len(self.prefix) :]))


def _clusters(xy: FloatArray, cell: float) -> list[npt.NDArray[np.int64]]:
    """Indices of the points of each 8-connected group of occupied grid cells, in the order of
    the groups' first cells (sorted), each index array ascending."""
    cells = np.floor(xy / cell).astype(np.int64)
    keys, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    index = {(int(i), int(j)): k for k, (i, j) in enumerate(keys)}
    label = np.full(len(keys), -1, dtype=np.int64)
    groups = 0
    for k in range(len(keys)):
        if label[k] >= 0:
            continue
        label[k] = groups
        todo = [k]
        while todo:
            m = todo.pop()
            i, j = int(keys[m, 0]), int(keys[m, 1])
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    nb = index.get((i + di, j + dj))
                    if nb is not None and label[nb] < 0:
                        label[nb] = groups
                        todo.append(nb)
        groups += 1
    point_label = label[inverse]
    order = np.argsort(point_label, kind="stable")
    bounds = np.searchsorted(point_label[order], np.arange(groups + 1))
    return [np.sort(order[bounds[g] : bounds[g + 1]]) for g in range(groups)]


def boulder_facts(boulders: Sequence[Boulder], digits: int = 3) -> list[str]:
    """``(boulder ?name ?x ?y ?radius)`` facts, metres rounded to ``digits`` decimals."""

    def num(v: float) -> str:
        text = f"{round(v, digits):.{digits}f}".rstrip("0").rstrip(".")
        return "0" if text in ("-0", "") else text

    return [f"(boulder {b.name} {num(b.x)} {num(b.y)} {num(b.radius)})" for b in boulders]


class FrameQueue:
    """A thread-safe queue of frames: whoever holds the robot's face (the mission runner) puts
    frames in as they are grabbed, the vision process takes them out. Calling the queue takes
    the oldest frame, or None when it is empty, so it is a :data:`FrameSource`."""

    def __init__(self) -> None:
        self._frames: deque[Frame] = deque()
        self._lock = threading.Lock()

    def put(self, points: npt.ArrayLike, pose: Sequence[float], time: float = 0.0) -> None:
        """Queue a frame: points in the robot frame, the estimated pose, the time grabbed."""
        x, y, h = (float(v) for v in pose)
        frame = Frame(np.asarray(points, dtype=np.float64), (x, y, h), float(time))
        with self._lock:
            self._frames.append(frame)

    def __call__(self) -> Frame | None:
        with self._lock:
            return self._frames.popleft() if self._frames else None

    def __len__(self) -> int:
        with self._lock:
            return len(self._frames)


class _Face(Protocol):
    @property
    def time(self) -> float: ...

    def frame(self) -> tuple[Any, float] | None: ...


class RobotFrameSource:
    """A :data:`FrameSource` on the robot's face: a new frame once every frame's cost (the
    ``frame_cost`` the simulator reports, 20 s on Robbie) has passed on the robot's clock, with
    the pose estimate ``pose()`` gives at that moment (from the robot's own sensors).

    It calls the face from whatever thread runs the process, so use it in deterministic mode;
    in real-time mode fill a :class:`FrameQueue` from the runner's thread instead.
    """

    def __init__(self, face: _Face, pose: Callable[[], Sequence[float]]) -> None:
        self._face = face
        self._pose = pose
        self._next: float | None = None

    def __call__(self) -> Frame | None:
        now = float(self._face.time)
        if self._next is not None and now < self._next - 1e-9:
            return None
        grabbed = self._face.frame()
        if grabbed is None:
            return None
        points, cost = grabbed
        self._next = now + float(cost)
        x, y, h = (float(v) for v in self._pose())
        return Frame(np.asarray(points, dtype=np.float64).reshape(-1, 3), (x, y, h), now)


def vision_process(
    source: FrameSource,
    *,
    mapper: BoulderMapper | Callable[[], BoulderMapper] = BoulderMapper,
    frame_units: int = 1,
    wait_units: int = 1,
) -> Callable[[tuple[Value, ...], Any, float], GeneratorComputation]:
    """A factory ``fn(args, facts, now)`` for the vision process (register it with a
    ``ProcessSpec``; the builder of the registry, which holds the robot's face, gives the
    ``source``).

    The process never ends (the sequencer stops it). It takes frames from ``source`` and adds
    each to its mapper: the work is the frame's points plus ``frame_units`` (a frame with no
    points still takes time); when the boulders then differ from the ones last posted, it posts
    them all, ``(boulder ?name ?x ?y ?radius)``, retracting every earlier boulder fact
    (:data:`BOULDER_PATTERN`). When the source has no frame it waits ``wait_units`` units and
    asks again, so waiting costs simulated time but never blocks. ``mapper`` is one
    :class:`BoulderMapper`, shared by every start of the process (the robot keeps what it has
    seen), or a callable making a fresh one for each start.
    """
    if frame_units < 0 or wait_units < 1:
        raise ValueError("frame_units must be >= 0 and wait_units >= 1")

    def run(m: BoulderMapper) -> Iterator[int | Found]:
        posted: tuple[str, ...] | None = None
        while True:
            frame = source()
            if frame is None:
                yield wait_units
                continue
            work = m.add_frame(frame.points, frame.pose) + frame_units
            if work:
                yield work
            facts = tuple(boulder_facts(m.boulders()))
            if facts != posted:
                yield Found(facts, [BOULDER_PATTERN])
                posted = facts

    def factory(args: tuple[Value, ...], facts: Any, now: float) -> GeneratorComputation:
        m = mapper if isinstance(mapper, BoulderMapper) else mapper()
        return GeneratorComputation(run(m), unit="points")

    factory.__name__ = "vision_process"
    return factory
