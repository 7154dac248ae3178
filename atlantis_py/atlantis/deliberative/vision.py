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
>>> [(b.name, round(b.x, 2), round(b.y, 2) + 0.0, round(b.radius, 2)) for b in mapper.boulders()]
[('b1', 5.0, 0.0, 0.5)]

:func:`vision_process` runs a mapper as a deliberative process (a generator in a
:class:`~atlantis.deliberative.process.GeneratorComputation`, unit "points") that reads frames
from a source it is given and posts ``(boulder ?name ?x ?y ?radius)`` facts, each with its
``(boulder-margin ?name ?metres)``: the fit sees only the near side, so it may be too small,
and the margin says by how much at most (95 % of frames in the tests). See the section
"Vision processing" of ``docs/deliberative.md``.
"""

from __future__ import annotations

import heapq
import math
import operator
import threading
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import chain, compress, repeat
from typing import Any, Literal, Protocol, cast

import numpy as np
import numpy.typing as npt

from atlantis import _core
from atlantis.deliberative.corridors import Boulder
from atlantis.deliberative.process import Found, GeneratorComputation
from atlantis.vocabulary import Value

__all__ = [
    "BOULDER_PATTERN",
    "MARGIN_PATTERN",
    "SCANNED_PATTERN",
    "BoulderMapper",
    "ChangePoster",
    "Frame",
    "FrameQueue",
    "FrameSource",
    "Kernel",
    "RobotFrameSource",
    "boulder_facts",
    "boulder_margin",
    "boulder_retracts",
    "fit_circle",
    "grid_clusters",
    "vision_process",
]

Pose = tuple[float, float, float]
# A boulder's fit: its circle (x, y, radius) and its margin, metres.
_Fitted = tuple[float, float, float, float]
# A boulder found, to be named: its first point's arrival, its fit and its belief.
_Found = tuple[int, float, float, float, float, int]
FloatArray = npt.NDArray[np.float64]

Kernel = Literal["rust", "numpy"]
"""Who does a mapper's clustering and fitting: core_rs/nav's vision kernels, or the plain
NumPy functions of this module (:func:`fit_circle`, :func:`grid_clusters`), which are the
reference the kernels are tested against and the baseline they are measured beside."""

#: The retract pattern of the facts the vision process posts: it owns every boulder fact.
BOULDER_PATTERN = "(boulder ?_ ?_ ?_ ?_)"

#: The last view the cameras took in, ``(scanned x y direction time)``: where the robot
#: believed it was, the direction the head looked (world frame, rad) and when. Only the latest
#: is kept; the navigator's camera aiming (``atlantis.navigation.aiming``) records each one.
SCANNED_PATTERN = "(scanned ?_ ?_ ?_ ?_)"

#: The retract pattern of the margins the vision process posts beside its boulders,
#: ``(boulder-margin name m)``: how far (m) beyond its circle the boulder may reach
#: (:func:`boulder_margin`; docs/deliberative.md, "The margin").
MARGIN_PATTERN = "(boulder-margin ?_ ?_)"


@dataclass(frozen=True)
class Frame:
    """One stereo frame: points (n, 3) in the robot frame (x forward, y left, z up), the robot's
    estimated pose ``(x, y, heading)`` when it was grabbed, that (simulated) time, the
    head's pan (rad, None when unknown: the frame then rescans nothing), and the circles
    ``(x, y, radius)`` in the world frame where something that moves was then (``movers``:
    the martians the orbiter reports), whose points are not boulders."""

    points: FloatArray
    pose: Pose
    time: float = 0.0
    pan: float | None = None
    movers: tuple[tuple[float, float, float], ...] = ()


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

    def least_squares() -> tuple[float, float, float]:
        least = _geometric(pts, w, algebraic, iterations)
        return least if least is not None else algebraic

    if viewpoints is None:
        return clamp(least_squares())
    views = np.asarray(viewpoints, dtype=np.float64).reshape(n, 2)
    start = _silhouette(pts, w, centroid, views, min_radius, max_radius)
    if start is None:
        return clamp(least_squares())
    # The least-squares circle is wanted only for a boulder seen all round (it costs as much
    # as the ray fit, so it is not computed otherwise).
    if _surrounds(views, start):
        least = _geometric(pts, w, algebraic, iterations)
        if least is not None and min_radius <= least[2] <= max_radius:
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

    n = len(v)

    def jacobian(p: FloatArray) -> FloatArray:
        # The residuals' derivatives in (cx, cy, r), by hand: along = d.u, off = d x u, the
        # near surface's depth along - sqrt(r^2 - off^2). Near a tangent the square root's
        # slope is held to that of a tenth of the radius, as a difference quotient would be.
        d = p[:2] - v
        off = d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0]
        inside = p[2] * p[2] - off * off
        live = inside > 0.0
        root = np.sqrt(np.maximum(inside, (0.1 * p[2]) ** 2))
        ds_dx = np.where(live, -off * u[:, 1] / root, 0.0)
        ds_dy = np.where(live, off * u[:, 0] / root, 0.0)
        ds_dr = np.where(live, p[2] / root, 0.0)
        jac = np.zeros((2 * n + 1, 3))
        jac[:n, 0] = -(u[:, 0] - ds_dx) * sw
        jac[:n, 1] = -(u[:, 1] - ds_dy) * sw
        jac[:n, 2] = ds_dr * sw
        missing = np.abs(off) > p[2]
        sign = np.sign(off)
        jac[n : 2 * n, 0] = np.where(missing, sign * u[:, 1] / _RAY_MISS, 0.0)
        jac[n : 2 * n, 1] = np.where(missing, -sign * u[:, 0] / _RAY_MISS, 0.0)
        jac[n : 2 * n, 2] = np.where(missing, -1.0 / _RAY_MISS, 0.0)
        k = int(np.argmax(np.abs(off)))
        if p[2] - abs(float(off[k])) - _RAY_SLACK > 0.0:
            jac[2 * n] = [
                -sign[k] * u[k, 1] / _RAY_MISS,
                sign[k] * u[k, 0] / _RAY_MISS,
                1.0 / _RAY_MISS,
            ]
        return jac

    # Levenberg-Marquardt (three unknowns).
    p = np.array([0.0, 0.0, start[2]], dtype=np.float64)
    r = residuals(p)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(iterations):
        jac = jacobian(p)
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
        # A step under a micrometre: converged for every use (facts are posted in mm).
        if lam > 1e9 or float(np.abs(step).max()) < 1e-6:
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


@dataclass(frozen=True)
class _Cut:
    """A cluster as :meth:`BoulderMapper.boulders` keeps it while its points are the same: its
    pieces and each one's reach across the cut (places among the cluster's members, None for a
    whole boulder), and each piece's size, sum of points, first and last arrival, and the
    arrivals of all pieces, piece after piece (each ascending)."""

    parts: list[npt.NDArray[np.int64]]
    mates: list[npt.NDArray[np.int64] | None]
    sizes: npt.NDArray[np.int64]
    totals: FloatArray
    firsts: npt.NDArray[np.int64]
    lasts: npt.NDArray[np.int64]
    arrivals: npt.NDArray[np.int64]


@dataclass(frozen=True)
class _Shelved:
    """A cluster :meth:`BoulderMapper.add_frame` has taken out of the mapper's arrays because
    no frame can reach it from where the robot is (it is believed in and at most
    ``cluster_points`` strong, so the bound leaves it alone too): its points (the mapper's
    per-point arrays, in order of arrival), its first cell's key (the groups' order), its
    belief and newest frame, its cut (None when it is too small or too little believed to be
    reported), and the box ``lo``-``hi`` its points lie in."""

    _xy: FloatArray
    _view: FloatArray
    _sigma: FloatArray
    _frame: npt.NDArray[np.int64]
    _seq: npt.NDArray[np.int64]
    _edge: npt.NDArray[np.bool_]
    _cell: npt.NDArray[np.int64]
    _key: npt.NDArray[np.int64]
    key: int
    belief: int
    newest: int
    cut: _Cut | None
    lo: tuple[float, float]
    hi: tuple[float, float]


class _Settled:
    """The pieces of shelved clusters that :meth:`BoulderMapper.boulders` need not match again,
    each with the fit it took at the last call. Each piece in turn takes the first unused fit
    (in the last call's order, which is its pieces' order) that it still fits; the fits a call
    leaves are one for each of its pieces, the one it took; so pieces the same as at the last
    call, matched among their own fits alone, each take their own again (the first piece's is
    its first candidate, and so on). Turns reach only pieces and fits within reach of one
    another, so while no other piece comes within reach of their fits and no other fit within
    reach of them, they take them whatever the rest does. Per piece: its cluster (by ``id``;
    ``owners`` holds them, and the shelved clusters that report nothing), its centroid, its
    fit (:class:`_Fits`' fields: its turn is its piece's, its cluster's first cell's key and its
    number in the cut), and what it was found as."""

    def __init__(self) -> None:
        self.owners: dict[int, _Shelved] = {}
        self.owner = np.empty(0, dtype=np.int64)
        self.centre: FloatArray = np.empty((0, 2))
        self.fits = _Fits.empty()
        self.found_at: list[_Found | None] = []
        self.found: list[_Found] = []

    @property
    def place(self) -> FloatArray:
        """Where each settled piece's fit was made (the fit's centroid then)."""
        return self.fits.place

    def release(self, owners: Sequence[int]) -> _Fits:
        """Take the pieces of the clusters ``owners`` out (their fits are open to every piece
        again: returned), and the clusters out of ``owners``."""
        for i in owners:
            self.owners.pop(i, None)
        out = np.isin(self.owner, np.asarray(owners, dtype=np.int64))
        if not out.any():
            return _Fits.empty()
        released = self.fits.take(out)
        self._keep(~out)
        return released

    def _keep(self, mask: npt.NDArray[np.bool_]) -> None:
        self.owner, self.centre = self.owner[mask], self.centre[mask]
        self.fits = self.fits.take(mask)
        self.found_at = list(compress(self.found_at, mask.tolist()))
        self.found = [f for f in self.found_at if f is not None]

    def add(
        self,
        owner: npt.NDArray[np.int64],
        centre: FloatArray,
        fits: _Fits,
        found_at: list[_Found | None],
    ) -> None:
        """Settle more pieces: their clusters' ids, centroids, fits and what each was found as."""
        self.owner = np.concatenate([self.owner, owner])
        self.centre = np.concatenate([self.centre, centre])
        self.fits = self.fits + fits
        self.found_at += found_at
        self.found += [f for f in found_at if f is not None]


@dataclass(frozen=True)
class _Fits:
    """Fits a call of :meth:`BoulderMapper.boulders` made or took again, one for each of its
    pieces: the place (centroid) each was made for, its points and newest arrival then, its
    piece's place in that call's turns (cluster's first cell's key, number in the cut), and
    the fit (None where it failed)."""

    place: FloatArray
    count: npt.NDArray[np.int64]
    newest: npt.NDArray[np.int64]
    key: npt.NDArray[np.int64]
    part: npt.NDArray[np.int64]
    fitted: list[_Fitted | None]

    @staticmethod
    def empty() -> _Fits:
        none = np.empty(0, dtype=np.int64)
        return _Fits(np.empty((0, 2)), none, none, none, none, [])

    def __add__(self, other: _Fits) -> _Fits:
        if not len(other.count):
            return self
        if not len(self.count):
            return other
        return _Fits(
            np.concatenate([self.place, other.place]),
            np.concatenate([self.count, other.count]),
            np.concatenate([self.newest, other.newest]),
            np.concatenate([self.key, other.key]),
            np.concatenate([self.part, other.part]),
            self.fitted + other.fitted,
        )

    def take(self, mask: npt.NDArray[np.bool_]) -> _Fits:
        return _Fits(
            self.place[mask],
            self.count[mask],
            self.newest[mask],
            self.key[mask],
            self.part[mask],
            list(compress(self.fitted, mask.tolist())),
        )


class _Points(Protocol):
    """Whose points a fit reads: the mapper's arrays, or a shelved cluster's."""

    @property
    def _xy(self) -> FloatArray: ...
    @property
    def _view(self) -> FloatArray: ...
    @property
    def _sigma(self) -> FloatArray: ...
    @property
    def _frame(self) -> npt.NDArray[np.int64]: ...
    @property
    def _seq(self) -> npt.NDArray[np.int64]: ...
    @property
    def _edge(self) -> npt.NDArray[np.bool_]: ...


def _near_pairs(
    here: FloatArray, there: FloatArray, within: float
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The pairs ``(i, k)`` of places ``here[i]`` and ``there[k]`` whose squared distance is
    at most ``within`` squared, ordered by ``i`` then ``k``: each place looks only at the grid
    cells round it (cells a hair wider than ``within``, so rounding loses no pair)."""
    if len(here) * len(there) <= 4096:
        # Few enough for all pairs at once (the grid's own steps would cost more).
        dx = here[:, 0:1] - there[None, :, 0]
        dy = here[:, 1:2] - there[None, :, 1]
        i, k = np.nonzero(dx * dx + dy * dy <= within**2)
        return i.astype(np.int64), k.astype(np.int64)
    side = within * (1.0 + 1e-9)
    keys = _cell_key(np.floor(there / side).astype(np.int64))
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    asked = (_cell_key(np.floor(here / side).astype(np.int64))[:, None] + _NEIGHBOUR_KEYS).ravel()
    lo = np.searchsorted(sorted_keys, asked, side="left")
    hits = np.searchsorted(sorted_keys, asked, side="right") - lo
    first = np.repeat(lo, hits)
    step = np.arange(len(first)) - np.repeat(np.cumsum(hits) - hits, hits)
    i = np.repeat(np.repeat(np.arange(len(here), dtype=np.int64), len(_NEIGHBOUR_KEYS)), hits)
    k = order[first + step]
    dx = here[i, 0] - there[k, 0]
    dy = here[i, 1] - there[k, 1]
    close = dx * dx + dy * dy <= within**2
    i, k = i[close], k[close]
    ranked = np.lexsort((k, i))
    return i[ranked], k[ranked]


def _near_rest(
    place: FloatArray, centre: FloatArray, pieces: FloatArray, fits: FloatArray, within: float
) -> npt.NDArray[np.int64]:
    """Which settled pieces (their centroids ``centre``, their fits' places ``place``) the rest
    comes near: one of its ``pieces`` within ``within`` of the piece's fit, or one of its
    ``fits`` within ``within`` of the piece (ascending, each once). The others take their own
    fits again whatever the rest takes (:class:`_Settled`)."""
    n = len(centre)
    if not n or not (len(pieces) or len(fits)):
        return _NO_POINTS
    here = np.concatenate([place, centre])
    there = np.concatenate([pieces, fits])
    # Only those within the box of the rest can be near it: most are far off.
    lo, hi = there.min(axis=0) - within - 1e-5, there.max(axis=0) + within + 1e-5
    inside = np.flatnonzero(
        (here[:, 0] >= lo[0])
        & (here[:, 0] <= hi[0])
        & (here[:, 1] >= lo[1])
        & (here[:, 1] <= hi[1])
    )
    if not len(inside):
        return _NO_POINTS
    i, k = _near_pairs(np.take(here, inside, axis=0), there, within)
    i = inside[i]
    # A fit's place against the rest's pieces, a piece against the rest's fits.
    near = (i < n) == (k < len(pieces))
    return np.unique(i[near] % n)


class _LastBoulders:
    """The last call's boulders, for those found that moved: as arrays, made at the first
    question and only then (a few boulders move in a frame; each is matched against all of
    them at once, in NumPy)."""

    def __init__(self, last: Mapping[str, Boulder], match: float) -> None:
        self._last = last
        self._match = match
        self._olds: list[Boulder] | None = None
        self._places = np.empty((0, 3))

    def nearest(self, x: float, y: float, taken: Callable[[str], bool]) -> str | None:
        """The name of the nearest of them whose edge is within ``match`` of (x, y) and that
        is not ``taken`` (a tie to the lesser name), or None."""
        if self._olds is None:
            self._olds = list(self._last.values())
            places = np.fromiter(
                chain.from_iterable(map(_CIRCLE, self._olds)),
                dtype=np.float64,
                count=3 * len(self._olds),
            )
            self._places = places.reshape(-1, 3)
        olds, places, match = self._olds, self._places, self._match
        best: tuple[float, str] | None = None
        dx, dy = places[:, 0] - x, places[:, 1] - y
        # A hair wider than the reach: the exact test (math.hypot) is the one below.
        reach = match + places[:, 2] + 1e-6
        for k in np.flatnonzero(dx * dx + dy * dy <= reach * reach).tolist():
            old = olds[k]
            if taken(old.name):
                continue
            d = math.hypot(x - old.x, y - old.y)
            if d > match + old.radius:
                continue
            if best is None or (d, old.name) < best:
                best = (d, old.name)
        return None if best is None else best[1]


@dataclass
class BoulderMapper:
    """Keeps a bounded summary of the stereo frames in the world frame and reports the boulders
    they show, believing in a boulder as it is seen again and forgetting it when its place is
    seen empty (5.3.4; the thesis's robot kept about thirty frames).

    Parameters (metres unless said):

    - ``cell``: the grid cell points are grouped by; points in cells that touch (8-connected)
      belong to one boulder, so boulders closer than about a cell merge.
    - ``min_points``: a boulder needs at least this many points (after ``max_range``).
    - ``min_frames``: and points from at least this many distinct frames: its *belief*, which
      rises with each frame that sees it. A phantom is a single point of a single frame, so 2
      already refuses phantoms; more refuses noise clumps too.
    - ``min_range``, ``max_range``: points nearer or farther from the robot are not kept. Range
      noise grows with distance (5 cm per metre on Robbie) and myopia thins far points, so far
      points blur boulders more than they help.
    - ``noise``: the range noise per metre of range; points are weighted by 1/(noise*range)^2
      and points farther than ``outlier`` such sigmas from a first fit are dropped before the
      second.
    - ``min_radius``, ``max_radius``: the radii a fit may give.
    - ``match``: a cluster whose centre is within ``match`` plus the old radius of a boulder
      named at the previous call keeps that name; otherwise it gets the next fresh name
      (``prefix`` and a number, in the order first reported).
    - ``fov``: the frames' horizontal field of view (rad), and ``clear_range``: how far a
      column that shows nothing counts as seen empty (myopia loses far boulders, so not to
      ``max_range``). A frame whose pan is known *rescans* what it takes in: every kept point
      that lies, by more than its own error and the new frame's, in front of what the frame
      sees along the same bearing (or within ``clear_range`` where it sees nothing) is
      forgotten. So a phantom, or a boulder that was never there, fades once its place is
      looked at again, and its ``(boulder ...)`` fact is retracted.
    - ``patience``: a cluster seen by fewer than ``min_frames`` frames is forgotten when no
      frame has added to it for this many frames (a phantom off to the side, never rescanned).
    - ``cluster_points``: the most points a cluster keeps: half of them the ones with the
      smallest error (seen from nearest), the rest spread evenly over the cluster's history
      (:meth:`_choose`). This bounds the state: at most
      ``cluster_points`` per boulder believed in, plus the unconfirmed points of the last
      ``patience`` frames, however long the run.
    - ``refit``: a boulder is fitted again once this fraction of its points is new or gone
      since its last fit (0: whenever anything changed), and ``fit_points``: the most points a
      fit takes (chosen as ``cluster_points`` are). Together they bound a frame's time.
    - ``wall_length``: a cluster longer than this along its main axis (a wall, a ridge, a row
      of boulders) is not one boulder: it is cut into pieces at ``piece`` grid lines fixed in
      the world, and each piece becomes a boulder of its own, so a wall is a chain of boulders
      along it and the navigator keeps out of all of it.
    - ``column``: the angle (rad) between two of a frame's columns (Robbie: 30 degrees over 48).
      A point within a column of its frame's edge (when the pan is known) may belong to a
      boulder that goes on out of view; with the spacing it sets each boulder's *margin*
      (:meth:`margins`, :func:`boulder_margin`): how far beyond its circle it may reach.
    - ``occlusion_step``: a point beside a column where the frame saw something nearer by
      more than this (m) and three of its sigmas lies where its silhouette may be hidden, not
      ended, as at the view's edge (negative: only the view's edges count).
    - ``neck``: a cluster to be cut as a wall is first cut apart where it is thin (where
      boulders merged by the noise touch): where its points are at most this fraction as
      dense as on either side (:meth:`_necks`); each part that is one boulder's size is then a
      whole boulder with its own margin. 0 (the default): no such cuts. At 0.05 the margins
      in robbie/navigate shrink (median 2.40 -> 1.01 m) but polygons' near sides are held in
      84 % of posts, not 95 % (docs/deliberative.md, "Necks"), so it is not the default.
    - ``depth_ratio``, ``spread_seen``: a boulder seen from one side may be this many times
      as deep along the line of sight as it is wide across it, so its margin allows for the
      depth behind its face until its views' bearings spread by ``spread_seen`` rad
      (:func:`boulder_margin`, "the unseen depth"); 1 allows none.
    - ``shelve``: after each frame, every cluster the bound will leave alone (believed in,
      at most ``cluster_points`` strong) is *shelved*: taken out of the arrays frames work on,
      with its cut, and put back, each point in its place in order of arrival, when a frame
      may change it (its box meets the box of what the frame can rescan, or lies within two
      cells of the frame's new points). So a frame costs what it touches, not what the whole
      map holds, and the boulders are the same as without shelving (False: the reference of
      the tests). ``shelve_from``: the points in the arrays below which nothing is shelved
      (a small map costs less whole than shelving and putting back would).
    - ``kernel``: ``"rust"`` (core_rs/nav's vision kernels) or ``"numpy"`` (the reference
      functions of this module): the same clusters and, to rounding, the same fits.
    - ``regroup_below``: with fewer points kept than this, every point is grouped again each
      time; with more, only the clusters a change can reach (:meth:`_groups`). The same groups
      either way: the partial regroup pays off only on a long run's large state (grouping
      4,000 points whole in Rust takes 0.15 ms, about a sixth of the partial regroup's
      bookkeeping for them).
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
    fov: float = math.radians(30.0)
    clear_range: float = 10.0
    patience: int = 10
    cluster_points: int = 1024
    wall_length: float = 3.0
    piece: float = 1.5
    refit: float = 0.5
    fit_points: int = 1024
    column: float = math.radians(30.0 / 48)
    kernel: Kernel = "rust"
    regroup_below: int = 8192
    occlusion_step: float = 0.5
    neck: float = 0.0
    depth_ratio: float = 1.25
    spread_seen: float = 0.5
    shelve: bool = True
    shelve_from: int = 8192
    _xy: FloatArray = field(default_factory=lambda: np.empty((0, 2)), repr=False)
    _view: FloatArray = field(default_factory=lambda: np.empty((0, 2)), repr=False)
    _sigma: FloatArray = field(default_factory=lambda: np.empty(0), repr=False)
    _frame: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False
    )
    # Every point's arrival number: what a fit's cache key and the naming order are made of,
    # the same wherever in the world the frames were taken.
    _seq: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False
    )
    # Whether each point came from a column at the edge of its frame's view: the boulder may
    # go on beyond it, so its silhouette there is not its edge.
    _edge: npt.NDArray[np.bool_] = field(
        default_factory=lambda: np.empty(0, dtype=bool), repr=False
    )
    _arrived: int = field(default=0, repr=False)
    _frames: int = field(default=0, repr=False)
    _forgotten: int = field(default=0, repr=False)
    _named: dict[str, Boulder] = field(default_factory=dict, repr=False)
    # The last call's boulders by their place, (x, y) -> names, and each one's name's number:
    # the naming's index of what has not moved (:meth:`_name`).
    _at: dict[tuple[float, float], list[str]] = field(
        default_factory=dict, repr=False, compare=False
    )
    _numbers: dict[str, int] = field(default_factory=dict, repr=False, compare=False)
    # The names of ``_named`` (the very dict) in the order reported: kept while they are.
    _order_of: tuple[dict[str, Boulder] | None, list[str]] = field(
        default_factory=lambda: (None, []), repr=False, compare=False
    )
    # The places more than one boulder was named at, and what the last call found (first
    # arrival, circle, margin, belief) with the name each took (:meth:`_name_changes`).
    _shared: set[tuple[float, float]] = field(default_factory=set, repr=False, compare=False)
    _found_names: dict[_Found, str] = field(default_factory=dict, repr=False, compare=False)
    _name_found: dict[str, _Found] = field(default_factory=dict, repr=False, compare=False)
    _belief: dict[str, int] = field(default_factory=dict, repr=False)
    _margins: dict[str, float] = field(default_factory=dict, repr=False)
    # The clusters of the points as they are now, or None once they have changed.
    _grouped: list[tuple[npt.NDArray[np.int64], int, int]] | None = field(
        default=None, repr=False, compare=False
    )
    # Each point's grid cell (n, 2) and its cell as one ordered key (:func:`_cell_key`); its
    # cluster's number in ``_grouped`` (-1 for a point not grouped yet); each cluster's first
    # cell's key, distinct frames and newest frame; and the clusters that lost points since.
    _cell: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty((0, 2), dtype=np.int64), repr=False, compare=False
    )
    _key: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False, compare=False
    )
    _label: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False, compare=False
    )
    _group_key: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False, compare=False
    )
    _group_seen: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False, compare=False
    )
    _group_newest: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.empty(0, dtype=np.int64), repr=False, compare=False
    )
    _dirty: set[int] = field(default_factory=set, repr=False, compare=False)
    _next: int = field(default=1, repr=False)
    # The last call's fits: (the cluster's centroid, its points then, its newest point then,
    # the fit). A boulder out of view keeps its points, and one in view changes by a frame's
    # worth at a time, so the fit of the cluster at (about) the same place is reused until
    # ``refit`` of its points are new or gone.
    _fits: list[tuple[float, float, int, int, _Fitted | None]] = field(
        default_factory=list, repr=False, compare=False
    )

    # The new path's (:meth:`boulders`) fits of the last call, one for each of its pieces but
    # the settled ones (which hold their own), and the settled pieces.
    _last_fits: _Fits = field(default_factory=lambda: _Fits.empty(), repr=False, compare=False)
    _settled: _Settled = field(default_factory=_Settled, repr=False, compare=False)
    # The ids of the shelved clusters put back since the last call (their settled pieces go).
    _unshelved: set[int] = field(default_factory=set, repr=False, compare=False)
    # The last call's clusters by the arrivals of their points (bytes of ``_seq``): each one's
    # cut into pieces and its pieces' sums (:class:`_Cut`), the same while its points are.
    _memo: dict[bytes, _Cut] = field(default_factory=dict, repr=False, compare=False)
    # The shelved clusters, by their first cell's key.
    _shelf: list[_Shelved] = field(default_factory=list, repr=False, compare=False)
    # Their boxes (x0, y0, x1, y1), made again when the shelf changes.
    _shelf_box: FloatArray = field(
        default_factory=lambda: np.empty((0, 4)), repr=False, compare=False
    )
    # The last call's wall cuts by the arrivals of the cluster's points (bytes of ``_seq``),
    # each piece as places among the cluster's members, with the places of the points it may
    # reach across its cut (None for a whole boulder).
    _cuts: dict[bytes, list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64] | None]]] = field(
        default_factory=dict, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        if self.cell <= 0 or self.min_points < 1 or self.min_frames < 1:
            raise ValueError("cell must be positive, min_points and min_frames at least 1")
        if not 0 < self.min_radius <= self.max_radius:
            raise ValueError("need 0 < min_radius <= max_radius")
        if not 0 < self.fov < 2 * math.pi or self.clear_range < 0 or self.patience < 1:
            raise ValueError("need 0 < fov < 2 pi, clear_range >= 0 and patience >= 1")
        if self.cluster_points < self.min_points or self.wall_length <= 0 or self.piece <= 0:
            raise ValueError("need cluster_points >= min_points, wall_length and piece > 0")
        if not 0 <= self.refit < 1 or self.fit_points < 3:
            raise ValueError("need 0 <= refit < 1 and fit_points >= 3")
        if self.depth_ratio < 1.0 or not self.spread_seen > 0.0:
            raise ValueError("need depth_ratio >= 1 and spread_seen > 0")
        if self.kernel not in ("rust", "numpy"):
            raise ValueError(f"kernel must be 'rust' or 'numpy', not {self.kernel!r}")

    def _groups(self) -> list[tuple[npt.NDArray[np.int64], int, int]]:
        """The kept points' clusters, each with its distinct frames and its newest frame (kept
        until the points change: the bound and the boulders of one frame share them).

        Only the clusters a change can reach are grouped again: those that lost points and
        those with a cell beside a new point's, together with the new points. Every other
        cluster is still a whole connected group of cells (nothing was taken from it and
        nothing new touches it), so the result is the grouping of all the points, in the
        same order (of each group's first cell), at the cost of the few clusters in view."""
        if self._grouped is not None:
            return self._grouped
        if len(self._xy) < self.regroup_below:
            # A small state is grouped again whole: the partial regroup's bookkeeping would
            # cost more than it saves. Every point then counts as new for the next partial one.
            self._label = np.full(len(self._xy), -1, dtype=np.int64)
            self._group_key = self._group_seen = self._group_newest = np.empty(0, np.int64)
            self._dirty = set()
            if self.kernel == "rust":
                groups, seen, newest = _core.vision_clusters_seen(self._xy, self._frame, self.cell)
                self._grouped = list(zip(groups, seen, newest, strict=True))
                return self._grouped
            out = []
            for members in grid_clusters(self._xy, self.cell):
                frames = self._frame[members]
                out.append((members, len(np.unique(frames)), int(frames.max())))
            self._grouped = out
            return out
        label, key = self._label, self._key
        old = len(self._group_key)
        # touched[label + 1]: whether a point is grouped again (label -1: a new point).
        touched = np.zeros(old + 1, dtype=bool)
        touched[0] = True
        if self._dirty:
            touched[np.fromiter(self._dirty, dtype=np.int64) + 1] = True
        fresh = np.flatnonzero(label < 0)
        if len(fresh) and old and not touched.all():
            cells = np.take(self._cell, fresh, axis=0)
            lo, hi = cells.min(axis=0) - 1, cells.max(axis=0) + 1
            cell = self._cell
            boxed = np.flatnonzero(
                (cell[:, 0] >= lo[0])
                & (cell[:, 0] <= hi[0])
                & (cell[:, 1] >= lo[1])
                & (cell[:, 1] <= hi[1])
                & (label >= 0)
            )
            # The new points' cells and their eight neighbours, as keys (a row's step is 1,
            # a column's 2^32: see _cell_key).
            around = (np.unique(key[fresh])[:, None] + _NEIGHBOUR_KEYS[None, :]).reshape(-1)
            beside = boxed[np.isin(key[boxed], around)]
            touched[label[beside] + 1] = True
        again = np.flatnonzero(touched[label + 1])
        if self.kernel == "rust":
            parts, seen, newest = _core.vision_clusters_seen(
                np.take(self._xy, again, axis=0), self._frame[again], self.cell
            )
        else:
            parts = grid_clusters(self._xy[again], self.cell)
            seen = [len(np.unique(self._frame[again[g]])) for g in parts]
            newest = [int(self._frame[again[g]].max()) for g in parts]
        kept = np.flatnonzero(~touched[1:])
        firsts = np.array([int(key[again[g]].min()) for g in parts], dtype=np.int64)
        order = np.argsort(np.concatenate([self._group_key[kept], firsts]), kind="stable")
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        relabel = np.full(old + 1, -1, dtype=np.int64)
        relabel[kept + 1] = rank[: len(kept)]
        label = relabel[label + 1]
        for g, part in enumerate(parts):
            label[again[part]] = rank[len(kept) + g]
        group_seen = np.concatenate([self._group_seen[kept], np.asarray(seen, dtype=np.int64)])[
            order
        ]
        group_newest = np.concatenate(
            [self._group_newest[kept], np.asarray(newest, dtype=np.int64)]
        )[order]
        self._group_key = np.concatenate([self._group_key[kept], firsts])[order]
        self._group_seen, self._group_newest = group_seen, group_newest
        self._label, self._dirty = label, set()
        # Each group's points, ascending: a stable sort of the points by their group.
        by_group = np.argsort(label, kind="stable")
        bounds = np.searchsorted(label[by_group], np.arange(len(order) + 1))
        self._grouped = [
            (by_group[bounds[g] : bounds[g + 1]], int(group_seen[g]), int(group_newest[g]))
            for g in range(len(order))
        ]
        return self._grouped

    @property
    def frames(self) -> int:
        """Frames added so far."""
        return self._frames

    @property
    def points(self) -> int:
        """Points kept now (bounded: see ``cluster_points`` and ``patience``), shelved or not."""
        return len(self._xy) + sum(len(c._seq) for c in self._shelf)

    @property
    def shelved(self) -> int:
        """Of the points kept, those shelved (``shelve``): out of the arrays frames work on."""
        return sum(len(c._seq) for c in self._shelf)

    @property
    def forgotten(self) -> int:
        """Points forgotten so far because a later frame saw their place empty."""
        return self._forgotten

    def margins(self) -> dict[str, float]:
        """Each boulder of the last :meth:`boulders` call with its margin (m): how far beyond
        its circle it may reach (:func:`boulder_margin`)."""
        return dict(self._margins)

    def belief(self) -> dict[str, int]:
        """Each boulder of the last :meth:`boulders` call with its belief: the distinct frames
        among its points."""
        return dict(self._belief)

    def add_frame(
        self,
        points: npt.ArrayLike,
        pose: Sequence[float],
        pan: float | None = None,
        movers: Sequence[tuple[float, float, float]] = (),
    ) -> int:
        """Add one frame: ``points`` (n, 3) in the robot frame, seen from the estimated
        ``pose`` (x, y, heading in rad) with the head at ``pan`` (rad, None when unknown: the
        frame then adds points but rescans nothing). A point inside one of the ``movers``
        circles (x, y, radius, world frame) is something that moves: it still shows what
        is in front of it empty, but is not kept. Returns the work done, the points
        processed (all of them, kept or not), the vision process's cost unit."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.size == 0:
            pts = pts.reshape(0, 3)
        if pts.ndim != 2 or pts.shape[1] < 2:
            raise ValueError(f"a frame's points must be (n, 3), not {pts.shape}")
        x, y, heading = (float(v) for v in pose)
        frame_id = self._frames
        self._frames += 1
        rng = np.hypot(pts[:, 0], pts[:, 1])
        finite = np.isfinite(rng)
        keep = finite & (rng >= self.min_range) & (rng <= self.max_range)
        local = pts[keep, :2]
        c, s = math.cos(heading), math.sin(heading)
        world = np.column_stack(
            [x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]]
        )
        if movers and len(world):
            # A martian walking across the view leaves a trail of points that clusters into
            # boulders where none is (mars_rocks seed 4: 54 of the 80 boulders posted away
            # from every obstacle were on a martian's track).
            still = np.ones(len(world), dtype=bool)
            for mx, my, mr in movers:
                still &= np.hypot(world[:, 0] - mx, world[:, 1] - my) > mr
            keep[np.flatnonzero(keep)[~still]] = False
            local, world = local[still], world[still]
        if self._shelf:
            self._unshelve(world, pts[finite, :2], rng[finite], (x, y, heading), pan)
        if pan is not None and len(self._xy):
            self._rescan(pts[finite, :2], rng[finite], (x, y, heading), float(pan))
        n = len(world)
        if n:
            self._grouped = None
            self._xy = np.concatenate([self._xy, world])
            self._view = np.concatenate([self._view, np.tile([x, y], (n, 1))])
            # A floor on sigma keeps a point right at the cameras from taking all the weight.
            sigma = np.maximum(self.noise * rng[keep], 0.01)
            self._sigma = np.concatenate([self._sigma, sigma])
            self._frame = np.concatenate([self._frame, np.full(n, frame_id, dtype=np.int64)])
            if pan is None:
                edge = np.zeros(n, dtype=bool)
            else:
                edge = self._silhouette_cut(pts[finite, :2], rng[finite], local, rng[keep], pan)
            self._edge = np.concatenate([self._edge, edge])
            seq = np.arange(self._arrived, self._arrived + n, dtype=np.int64)
            self._seq = np.concatenate([self._seq, seq])
            cells = np.floor(world / self.cell).astype(np.int64)
            self._cell = np.concatenate([self._cell, cells])
            self._key = np.concatenate([self._key, _cell_key(cells)])
            self._label = np.concatenate([self._label, np.full(n, -1, dtype=np.int64)])
            self._arrived += n
        self._bound()
        if self.shelve and len(self._xy) >= self.shelve_from:
            self._shelve()
        return len(pts)

    def _reaches(
        self, world: FloatArray, ranges: FloatArray, pose: Pose, pan: float | None
    ) -> list[tuple[float, float, float, float]]:
        """Boxes ``(x0, y0, x1, y1)`` outside which a frame changes nothing: round its new
        points (``world``), two cells wide (a point groups with the cells beside its own),
        and, with a known pan, round the sector it can rescan (its field of view, out to its
        farthest point or the clear range; ``ranges`` are its points' ranges)."""
        boxes = []
        if len(world):
            pad = 2.0 * self.cell + 1e-6
            lo, hi = world.min(axis=0), world.max(axis=0)
            boxes.append(
                (float(lo[0]) - pad, float(lo[1]) - pad, float(hi[0]) + pad, float(hi[1]) + pad)
            )
        if pan is not None:
            x, y, heading = pose
            reach = max(self.clear_range, float(ranges.max()) if len(ranges) else 0.0)
            a0, a1 = heading + pan - self.fov / 2, heading + pan + self.fov / 2
            turns = range(math.ceil(a0 / (math.pi / 2)), math.floor(a1 / (math.pi / 2)) + 1)
            angles = [a0, a1, *(k * math.pi / 2 for k in turns)]
            xs = [x, *(x + reach * math.cos(a) for a in angles)]
            ys = [y, *(y + reach * math.sin(a) for a in angles)]
            # A centimetre over: the rescan's own rounding never reaches past it.
            boxes.append((min(xs) - 0.01, min(ys) - 0.01, max(xs) + 0.01, max(ys) + 0.01))
        return boxes

    def _shelve(self) -> None:
        """Shelve every cluster the bound will leave alone: believed in and within
        ``cluster_points`` (nothing but a frame that reaches it can change it)."""
        groups = self._groups()
        if not groups:
            return
        sizes = np.array([len(m) for m, _, _ in groups], dtype=np.int64)
        seen = np.array([b for _, b, _ in groups], dtype=np.int64)
        newest = np.array([n for _, _, n in groups], dtype=np.int64)
        # A cluster in view is likely to be reached by the next frame too: it is shelved once
        # no frame has added to it for a few frames, which spares putting it back at once.
        idle = newest <= self._frames - 1 - _SHELVE_IDLE
        stable = (seen >= self.min_frames) & (sizes <= self.cluster_points)
        pick = np.flatnonzero(stable & idle).tolist()
        if not pick:
            return
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        flat = np.concatenate([m for m, _, _ in groups])
        at = np.take(self._xy, flat, axis=0)
        lo = np.minimum.reduceat(at, starts, axis=0)
        hi = np.maximum.reduceat(at, starts, axis=0)
        if not pick:
            return
        mask = np.ones(len(self._xy), dtype=bool)
        keys = np.minimum.reduceat(self._key[flat], starts)
        for g in pick:
            members, belief, last_frame = groups[g]
            cut = None
            if len(members) >= self.min_points and belief >= self.min_frames:
                cut = self._memo.get(self._seq[members].tobytes()) or self._cut(members)
            self._shelf.append(
                _Shelved(
                    np.take(self._xy, members, axis=0),
                    np.take(self._view, members, axis=0),
                    self._sigma[members],
                    self._frame[members],
                    self._seq[members],
                    self._edge[members],
                    np.take(self._cell, members, axis=0),
                    self._key[members],
                    int(keys[g]),
                    belief,
                    last_frame,
                    cut,
                    (float(lo[g, 0]), float(lo[g, 1])),
                    (float(hi[g, 0]), float(hi[g, 1])),
                )
            )
            mask[members] = False
        self._shelf.sort(key=lambda c: c.key)
        self._shelf_box = np.empty((0, 4))
        self._keep(mask)

    def _unshelve(
        self,
        world: FloatArray,
        local: FloatArray,
        rng: FloatArray,
        pose: Pose,
        pan: float | None,
    ) -> None:
        """Put back, each point in its place in order of arrival, the shelved clusters the
        frame changes: those with a cell beside one of its new points (``world``), and those
        with a point its rescan forgets (its points ``local`` in the robot frame, ranges
        ``rng``, seen from ``pose`` with the head at ``pan``). Only the clusters whose box
        meets the frame's reach (:meth:`_reaches`) are asked."""
        boxes = self._reaches(world, rng, pose, pan)
        if len(self._shelf_box) != len(self._shelf):
            self._shelf_box = np.array(
                [(*c.lo, *c.hi) for c in self._shelf], dtype=np.float64
            ).reshape(-1, 4)
        box = self._shelf_box
        meets = np.zeros(len(self._shelf), dtype=bool)
        for x0, y0, x1, y1 in boxes:
            meets |= (box[:, 0] <= x1) & (box[:, 2] >= x0) & (box[:, 1] <= y1) & (box[:, 3] >= y0)
        asked = [self._shelf[i] for i in np.flatnonzero(meets).tolist()]
        if not asked:
            return
        sizes = [len(c._seq) for c in asked]
        owner = np.repeat(np.arange(len(asked)), sizes)
        changed = np.zeros(len(asked), dtype=bool)
        if len(world):
            new_keys = _cell_key(np.floor(world / self.cell).astype(np.int64))
            around = (np.unique(new_keys)[:, None] + _NEIGHBOUR_KEYS[None, :]).reshape(-1)
            keys = np.concatenate([c._key for c in asked])
            changed[owner[np.isin(keys, around)]] = True
        if pan is not None:
            xy = np.concatenate([c._xy for c in asked])
            sigma = np.concatenate([c._sigma for c in asked])
            changed[owner[self._empty(xy, sigma, local, rng, pose, float(pan))]] = True
        back = [c for c, yes in zip(asked, changed.tolist(), strict=True) if yes]
        if not back:
            return
        going = {id(c) for c in back}
        self._unshelved |= going
        self._shelf = [c for c in self._shelf if id(c) not in going]
        self._shelf_box = np.empty((0, 4))
        seq = np.concatenate([c._seq for c in back])
        order = np.argsort(seq, kind="stable")
        at = np.searchsorted(self._seq, seq[order])

        def put(mine: npt.NDArray[Any], theirs: list[npt.NDArray[Any]]) -> npt.NDArray[Any]:
            return np.insert(mine, at, np.concatenate(theirs)[order], axis=0)

        self._xy = put(self._xy, [c._xy for c in back])
        self._view = put(self._view, [c._view for c in back])
        self._sigma = put(self._sigma, [c._sigma for c in back])
        self._frame = put(self._frame, [c._frame for c in back])
        self._edge = put(self._edge, [c._edge for c in back])
        self._cell = put(self._cell, [c._cell for c in back])
        self._key = put(self._key, [c._key for c in back])
        self._label = np.insert(self._label, at, np.full(len(seq), -1, dtype=np.int64))
        self._seq = np.insert(self._seq, at, seq[order])
        for c in back:
            if c.cut is not None:
                self._memo[c._seq.tobytes()] = c.cut
        self._grouped = None

    def _silhouette_cut(
        self,
        every: FloatArray,
        ranges: FloatArray,
        kept: FloatArray,
        kept_ranges: FloatArray,
        pan: float,
    ) -> npt.NDArray[np.bool_]:
        """Which of the ``kept`` points (robot frame, ranges ``kept_ranges``) may lie where
        their boulder's silhouette is cut rather than ended: in a column at the edge of the
        view, or beside a column where the frame (``every`` point, ``ranges``) saw something
        nearer by more than ``occlusion_step`` and three of the point's sigmas, a boulder in
        front that may hide the rest of this one."""
        columns = max(round(self.fov / self.column), 1)
        if self.kernel == "rust":
            return _core.vision_silhouette_cut(
                np.ascontiguousarray(every),
                ranges,
                np.ascontiguousarray(kept),
                kept_ranges,
                pan=pan,
                fov=self.fov,
                column=self.column,
                columns=columns,
                occlusion_step=self.occlusion_step,
                noise=self.noise,
            )
        bearing = np.arctan2(kept[:, 1], kept[:, 0]) - pan
        bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
        edge = np.abs(bearing) >= self.fov / 2 - self.column
        if self.occlusion_step < 0.0 or not len(kept):
            return np.asarray(edge, dtype=bool)
        nearest = np.full(columns + 2, np.inf)
        all_bearing = np.arctan2(every[:, 1], every[:, 0]) - pan
        all_bearing = (all_bearing + math.pi) % (2 * math.pi) - math.pi
        k = np.floor((all_bearing + self.fov / 2) / self.column).astype(np.int64) + 1
        inside = (k >= 1) & (k <= columns)
        np.minimum.at(nearest, k[inside], ranges[inside])
        own = np.clip(
            np.floor((bearing + self.fov / 2) / self.column).astype(np.int64) + 1, 1, columns
        )
        beside = np.minimum(nearest[own - 1], nearest[own + 1])
        sigma = np.maximum(self.noise * kept_ranges, 0.01)
        hidden = beside < kept_ranges - self.occlusion_step - 3.0 * sigma
        return np.asarray(edge | hidden, dtype=bool)

    def _rescan(self, local: FloatArray, rng: FloatArray, pose: Pose, pan: float) -> None:
        """Forget the kept points that this frame (its points ``local`` in the robot frame,
        ranges ``rng``) shows to be empty space."""
        gone_at = self._empty(self._xy, self._sigma, local, rng, pose, pan)
        if len(gone_at):
            gone = np.zeros(len(self._xy), dtype=bool)
            gone[gone_at] = True
            self._forgotten += len(gone_at)
            self._keep(~gone)

    def _empty(
        self,
        xy: FloatArray,
        own_sigma: FloatArray,
        local: FloatArray,
        rng: FloatArray,
        pose: Pose,
        pan: float,
    ) -> npt.NDArray[np.int64]:
        """Which of the points ``xy`` (errors ``own_sigma``) the frame (its points ``local``
        in the robot frame, ranges ``rng``, seen from ``pose`` with the head at ``pan``)
        shows to be empty space, ascending: each point is judged by itself and the frame."""
        x, y, heading = pose
        direction = heading + pan
        bins = max(math.ceil(math.degrees(self.fov)), 1)
        width = self.fov / bins
        if self.kernel == "rust":
            return _core.vision_rescan(
                np.ascontiguousarray(local),
                rng,
                xy,
                own_sigma,
                pose,
                pan=pan,
                fov=self.fov,
                width=width,
                bins=bins,
                clear_range=self.clear_range,
                min_range=self.min_range,
                noise=self.noise,
            )
        # The nearest range the frame saw in each bearing bin, inf where it saw nothing.
        nearest = np.full(bins + 2, np.inf)
        if len(local):
            bearing = np.arctan2(local[:, 1], local[:, 0]) - pan
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            k = np.floor((bearing + self.fov / 2) / width).astype(np.int64) + 1
            inside = (k >= 1) & (k <= bins)
            np.minimum.at(nearest, k[inside], rng[inside])
        # A bin is judged by itself and its neighbours: a column lost to myopia at a boulder's
        # edge must not make the boulder's edge look empty.
        guard = np.minimum(np.minimum(nearest[:-2], nearest[1:-1]), nearest[2:])
        # Only points nearer than the farthest a frame can clear (an empty column's clear range,
        # or its farthest hit) can be forgotten: a long run keeps thousands of points out of
        # that reach, and they are left alone without the trigonometry.
        finite = nearest[np.isfinite(nearest)]
        reach = max(self.clear_range, float(finite.max()) if len(finite) else 0.0)
        dx, dy = xy[:, 0] - x, xy[:, 1] - y
        near = np.flatnonzero((np.abs(dx) <= reach) & (np.abs(dy) <= reach))
        dx, dy, own = dx[near], dy[near], own_sigma[near]
        rho = np.hypot(dx, dy)
        rel = (np.arctan2(dy, dx) - direction + math.pi) % (2 * math.pi) - math.pi
        half = self.fov / 2 - width / 2
        in_view = (np.abs(rel) <= half) & (rho >= self.min_range)
        kb = np.clip(np.floor((rel + self.fov / 2) / width).astype(np.int64), 0, bins - 1)
        hit = guard[kb]
        # Three sigmas of the two errors together (the point's own and the new hit's).
        seen = np.where(np.isfinite(hit), hit, 0.0)
        both = 3.0 * np.hypot(own, self.noise * seen)
        empty_column = ~np.isfinite(hit) & (rho + 3.0 * own <= self.clear_range)
        in_front = np.isfinite(hit) & (rho + both < hit)
        return np.asarray(near[in_view & (empty_column | in_front)], dtype=np.int64)

    def _keep(self, mask: npt.NDArray[np.bool_]) -> None:
        self._grouped = None
        if len(self._group_key):
            # Only a partial regroup's clusters have labels (without them, every label is -1).
            lost = self._label[~mask]
            self._dirty.update(int(g) for g in np.unique(lost[lost >= 0]))
        # The kept indices once, not the mask's nonzero entries again for each array; and
        # np.take for the (n, 2) arrays, which NumPy's fancy indexing copies about ten times
        # slower.
        kept = np.flatnonzero(mask)
        self._xy, self._view = np.take(self._xy, kept, axis=0), np.take(self._view, kept, axis=0)
        self._sigma, self._frame, self._seq = self._sigma[kept], self._frame[kept], self._seq[kept]
        self._edge = self._edge[kept]
        self._cell = np.take(self._cell, kept, axis=0)
        self._key, self._label = self._key[kept], self._label[kept]

    def _bound(self) -> None:
        """Hold the state to its bound: the best ``cluster_points`` points of each cluster, and
        no unconfirmed cluster older than ``patience`` frames."""
        if not len(self._xy):
            return
        if self.kernel == "rust" and self._grouped is None and len(self._xy) < self.regroup_below:
            # One kernel call groups the points, cuts them to the bound and groups what is
            # left, as the loop below and the next _groups() would (the same points kept, the
            # same groups), without a Python step a cluster.
            kept, groups, frames_seen, newest_frames = _core.vision_bound(
                self._xy,
                self._frame,
                self._sigma,
                self._seq,
                cell=self.cell,
                cluster_points=self.cluster_points,
                min_frames=self.min_frames,
                patience=self.patience,
                newest_frame=self._frames - 1,
            )
            self._label = np.full(len(self._xy), -1, dtype=np.int64)
            self._group_key = self._group_seen = self._group_newest = np.empty(0, np.int64)
            self._dirty = set()
            if kept is not None:
                mask = np.zeros(len(self._xy), dtype=bool)
                mask[kept] = True
                self._keep(mask)
                self._dirty = set()
            self._grouped = list(zip(groups, frames_seen, newest_frames, strict=True))
            return
        mask = np.ones(len(self._xy), dtype=bool)
        for members, seen, newest in self._groups():
            if seen < self.min_frames and self._frames - 1 - newest >= self.patience:
                mask[members] = False
            elif len(members) > self.cluster_points:
                mask[members] = False
                mask[self._choose(members, self.cluster_points)] = True
        if not mask.all():
            self._keep(mask)

    def _still_fits(self, ids: npt.NDArray[np.int64], count: int, newest: int) -> bool:
        """Whether a cluster whose fit saw ``count`` points up to arrival ``newest`` has
        changed by less than ``refit`` since: new points and points gone together."""
        # The arrivals ascend: those after ``newest`` are the tail past its sorted place.
        new = len(ids) - int(np.searchsorted(ids, newest, side="right"))
        gone = count - (len(ids) - new)
        return new + max(gone, 0) <= self.refit * max(count, 1)

    def _choose(
        self, members: npt.NDArray[np.int64], limit: int, store: _Points | None = None
    ) -> npt.NDArray[np.int64]:
        """At most ``limit`` of a cluster's points: half of them the ones with the smallest
        error (seen from nearest; ties to the latest), and of the rest an even spread in order
        of arrival, so that the views from every side stay represented (the silhouette fit
        needs the spread of a view, not only its nearest frame)."""
        if len(members) <= limit:
            return members
        best = limit // 2
        points = self if store is None else store
        # Smallest error first, then the latest: lexsort's last key is the primary.
        order = np.lexsort((-points._seq[members], points._sigma[members]))
        rest = np.sort(order[best:])  # members are ascending, and so in order of arrival
        spread = rest[np.linspace(0, len(rest) - 1, limit - best).astype(np.int64)]
        keep = np.zeros(len(members), dtype=bool)
        keep[order[:best]] = True
        keep[spread] = True
        return members[keep]

    def boulders(self) -> list[Boulder]:
        """The boulders the frames so far show, in the order of their names' numbers.

        What :meth:`_boulders_plain` computes, at the cost of what changed: a long run keeps
        hundreds of boulders, nearly all out of view and the same from frame to frame. A
        cluster whose points are the same as at the last call keeps its cut and its pieces'
        sums (:class:`_Cut`), and the last call's fits are matched to the pieces by place all
        at once (:meth:`_matched_fits`), so only the few clusters a frame changed are cut and
        fitted in Python. A cluster still shelved since the last call is *settled*
        (:class:`_Settled`): its pieces take the fits they took then, without being matched,
        while no piece or fit of the rest comes within reach of theirs (one that does is
        matched with the rest, its cluster's pieces and fits with it)."""
        if not len(self._xy) and not self._shelf:
            self._named, self._belief = {}, {}
            self._at, self._numbers = {}, {}
            self._found_names, self._shared, self._name_found = {}, set(), {}
            self._last_fits, self._settled, self._unshelved = _Fits.empty(), _Settled(), set()
            return []
        seq = self._seq
        reach = 2 * self.cell
        memo: dict[bytes, _Cut] = {}
        settled = self._settled
        owners = settled.owners
        open_fits = self._last_fits
        if self._unshelved:
            gone = [i for i in self._unshelved if i in owners]
            self._unshelved = set()
            if gone:
                open_fits = open_fits + settled.release(gone)
        # Each cluster matched: its points (indices into the mapper's arrays; a shelved one's
        # are its own, made into indices only for a refit), its belief, its cut, and whose
        # points they are (None: the mapper's); and its first cell's key (its turn).
        clusters: list[tuple[npt.NDArray[np.int64], int, _Cut, _Shelved | None]] = []
        keys: list[int] = []
        groups = self._groups() if len(self._xy) else []
        reported: list[int] = []
        for g, (members, belief, _) in enumerate(groups):
            if len(members) < self.min_points or belief < self.min_frames:
                continue
            key = seq[members].tobytes()
            cut = self._memo.get(key)
            if cut is None:
                cut = self._cut(members)
            memo[key] = cut
            if len(cut.sizes):
                clusters.append((members, belief, cut, None))
                reported.append(g)
        self._memo = memo
        if reported and not self._shelf and not len(settled.owner):
            # Nothing shelved: the turns are the groups' order (and so were the last call's,
            # as no settled piece's fit can be among this call's: see _Settled).
            keys = reported
        elif reported:
            # A partial regroup keeps each group's first cell (_group_key, in the groups'
            # order); after a whole one it is empty and the firsts are taken here.
            if len(self._group_key) == len(groups):
                keys = self._group_key[reported].tolist()
            else:
                mine = [groups[g][0] for g in reported]
                starts = np.concatenate([[0], np.cumsum([len(m) for m in mine])[:-1]])
                keys = np.minimum.reduceat(self._key[np.concatenate(mine)], starts).tolist()
        for c in self._shelf:
            if id(c) in owners:
                continue
            if c.cut is not None and len(c.cut.sizes):
                clusters.append((_NO_POINTS, c.belief, c.cut, c))
                keys.append(c.key)
            else:
                owners[id(c)] = c  # it reports nothing while it is shelved

        def pieces_of(
            some: list[tuple[npt.NDArray[np.int64], int, _Cut, _Shelved | None]],
        ) -> tuple[npt.NDArray[np.int64], FloatArray]:
            if not some:
                return _NO_POINTS, np.empty((0, 2))
            sizes = np.concatenate([c.sizes for _, _, c, _ in some])
            return sizes, np.concatenate([c.totals for _, _, c, _ in some]) / sizes[:, None]

        sizes, centres = pieces_of(clusters)
        pieces_near = centres
        fits_near = open_fits.place
        # A settled piece stays alone with its own while no other piece comes within reach of
        # its fit and no other fit within reach of it (the settled ones are apart already):
        # asked of the rest, then of what each settled cluster released so joins the rest.
        while len(settled.owner):
            rows = _near_rest(settled.place, settled.centre, pieces_near, fits_near, reach + 1e-6)
            if not len(rows):
                break
            failed = np.unique(settled.owner[rows]).tolist()
            joining: list[tuple[npt.NDArray[np.int64], int, _Cut, _Shelved | None]] = []
            for o in failed:
                c = owners[o]
                assert c.cut is not None
                joining.append((_NO_POINTS, c.belief, c.cut, c))
                keys.append(c.key)
            clusters += joining
            released = settled.release(failed)
            open_fits = open_fits + released
            pieces_near, fits_near = pieces_of(joining)[1], released.place
        if pieces_near is not centres:  # clusters joined the rest
            sizes, centres = pieces_of(clusters)
        counts = [len(c.sizes) for _, _, c, _ in clusters]
        if not clusters:
            self._last_fits = _Fits.empty()
            return self._name(list(settled.found))
        cut_of = [c for _, _, c, _ in clusters]
        firsts = np.concatenate([c.firsts for c in cut_of])
        lasts = np.concatenate([c.lasts for c in cut_of])
        arrivals = np.concatenate([c.arrivals for c in cut_of])
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        counted = np.asarray(counts, dtype=np.int64)
        before = np.cumsum(counted) - counted
        piece_key = np.repeat(np.asarray(keys, dtype=np.int64), counted)
        local = np.arange(len(sizes)) - np.repeat(before, counted)
        choice = self._matched_fits(
            centres, sizes, starts, arrivals, firsts, lasts, reach, open_fits, piece_key, local
        )
        reused = choice >= 0
        fitted: list[_Fitted | None] = [
            open_fits.fitted[k] if k >= 0 else None for k in choice.tolist()
        ]
        beliefs = np.repeat(np.array([b for _, b, _, _ in clusters], dtype=np.int64), counted)
        if not reused.all():
            owner = np.repeat(np.arange(len(clusters)), counted)
            for p in np.flatnonzero(~reused).tolist():
                members, _, cut, store = clusters[int(owner[p])]
                points: _Points = self if store is None else store
                if store is not None:
                    members = np.arange(len(store._seq), dtype=np.int64)
                j = int(local[p])
                part = members[cut.parts[j]]
                mates = cut.mates[j]
                cluster = None if mates is None else members[mates]
                chosen = self._choose(part, self.fit_points, points)
                circle = self._fit(
                    np.take(points._xy, chosen, axis=0),
                    np.take(points._view, chosen, axis=0),
                    points._sigma[chosen],
                )
                fitted[p] = (
                    None
                    if circle is None
                    else (*circle, self._margin(part, circle, cluster, points))
                )
        if len(open_fits.count):
            k = np.maximum(choice, 0)
            place = np.where(reused[:, None], open_fits.place[k], centres)
            count = np.where(reused, open_fits.count[k], sizes)
            newest = np.where(reused, open_fits.newest[k], lasts)
        else:
            place, count, newest = centres, sizes, lasts
        made = _Fits(place, count, newest, piece_key, local, fitted)
        first_list, belief_list = firsts.tolist(), beliefs.tolist()
        found_at: list[_Found | None] = [
            None if (fit := fitted[p]) is None else (first_list[p], *fit, belief_list[p])
            for p in range(len(fitted))
        ]
        # The naming takes them in any order (it turns by first arrival itself).
        found = settled.found + [f for f in found_at if f is not None]
        # A shelved cluster's pieces and the fits they take now are settled for the next call.
        settles = np.array([s is not None for _, _, _, s in clusters])
        if settles.any():
            join = np.repeat(settles, counted)
            ids = np.repeat(np.array([id(s) for _, _, _, s in clusters], dtype=np.int64), counted)
            settled.add(
                ids[join], centres[join], made.take(join), list(compress(found_at, join.tolist()))
            )
            for ci in np.flatnonzero(settles).tolist():
                store = clusters[ci][3]
                assert store is not None
                owners[id(store)] = store
            made = made.take(~join)
        self._last_fits = made
        return self._name(found)

    def _cut(self, members: npt.NDArray[np.int64]) -> _Cut:
        """A cluster (its points ``members``) cut into the boulders it stands for
        (:meth:`_split`), with its pieces' sizes, sums and arrivals."""
        xy, seq = self._xy, self._seq
        split = self._split(xy, self._view, self._sigma, members)
        parts = [np.searchsorted(members, part) for part, _ in split]
        # A wall's pieces each reach the whole cluster: one set of places for all of them
        # (a search of every member for each piece was most of a large wall's cut).
        every = np.arange(len(members), dtype=np.int64)
        mates = [
            None if m is None else every if m is members else np.searchsorted(members, m)
            for _, m in split
        ]
        if not parts:
            empty = np.empty(0, dtype=np.int64)
            return _Cut(parts, mates, empty, np.empty((0, 2)), empty, empty, empty)
        sizes = np.array([len(part) for part in parts], dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        flat = members[np.concatenate(parts)]
        arrivals = seq[flat]
        totals = np.add.reduceat(np.take(xy, flat, axis=0), starts, axis=0)
        return _Cut(
            parts,
            mates,
            sizes,
            totals,
            np.minimum.reduceat(arrivals, starts),
            np.maximum.reduceat(arrivals, starts),
            arrivals,
        )

    def _matched_fits(
        self,
        centres: FloatArray,
        sizes: npt.NDArray[np.int64],
        starts: npt.NDArray[np.int64],
        arrivals: npt.NDArray[np.int64],
        firsts: npt.NDArray[np.int64],
        lasts: npt.NDArray[np.int64],
        reach: float,
        fits: _Fits,
        key: npt.NDArray[np.int64],
        part: npt.NDArray[np.int64],
    ) -> npt.NDArray[np.int64]:
        """For each piece (its centroid, size, arrivals ``arrivals[start:start + size]``,
        ascending, the first and the last of them; its turn ``(key, part)``: its cluster's
        first cell's key, its number in the cut), the one of the last call's ``fits`` it
        takes again, -1 for none: as :meth:`_boulders_plain` chooses, each piece in turn the
        first unused fit, in the last call's order (its pieces' turns), within ``reach`` of
        its centroid that it still fits. The pairs near
        one another come from a grid of the fits' places, so the cost follows the pieces, not
        their square; when no two pieces' first candidates are the same fit, the turns change
        nothing and are not taken one by one."""
        choice = np.full(len(sizes), -1, dtype=np.int64)
        if not len(fits.count):
            return choice
        old, count, newest = fits.place, fits.count, fits.newest
        piece, fit = _near_pairs(centres, old, reach + 1e-6)
        # How many of the piece's arrivals come up to the fit's newest: all when its last
        # came no later (a piece out of view and its own fit), none when its first came
        # after; for the others, a binary search of each one's own (ascending) arrivals,
        # all of them in step.
        then = newest[fit]
        upto = np.where(lasts[piece] <= then, sizes[piece], 0)
        split = np.flatnonzero((lasts[piece] > then) & (firsts[piece] <= then))
        if 0 < len(split) <= 16:
            for i in split.tolist():
                p = int(piece[i])
                own = arrivals[int(starts[p]) : int(starts[p] + sizes[p])]
                upto[i] = int(np.searchsorted(own, then[i], side="right"))
        elif len(split):
            low = starts[piece[split]]
            high = low + sizes[piece[split]]
            begin, bound = low.copy(), then[split]
            while True:
                open_ = low < high
                if not open_.any():
                    break
                mid = (low + high) // 2
                up = open_ & (arrivals[np.minimum(mid, len(arrivals) - 1)] <= bound)
                low = np.where(up, mid + 1, low)
                high = np.where(open_ & ~up, mid, high)
            upto[split] = low - begin
        new = sizes[piece] - upto
        gone = count[fit] - (sizes[piece] - new)
        still = new + np.maximum(gone, 0) <= self.refit * np.maximum(count[fit], 1)
        piece, fit = piece[still], fit[still]
        dx, dy = old[fit, 0] - centres[piece, 0], old[fit, 1] - centres[piece, 1]
        distance = np.hypot(dx, dy)
        # math.hypot is the plain path's test: asked again where the two might differ.
        near = distance <= reach
        for i in np.flatnonzero(np.abs(distance - reach) <= 1e-9).tolist():
            near[i] = math.hypot(float(dx[i]), float(dy[i])) <= reach
        piece, fit = piece[near], fit[near]
        if not len(piece):
            return choice
        # Each piece's candidates in the last call's order of the fits.
        ranked = np.lexsort((fits.part[fit], fits.key[fit], piece))
        piece, fit = piece[ranked], fit[ranked]
        heads = np.flatnonzero(np.concatenate([[True], piece[1:] != piece[:-1]]))
        if len(np.unique(fit[heads])) == len(heads):
            choice[piece[heads]] = fit[heads]
        else:
            turns = np.lexsort((fits.part[fit], fits.key[fit], part[piece], key[piece]))
            taken: set[int] = set()
            chosen: dict[int, int] = {}
            for p, k in zip(piece[turns].tolist(), fit[turns].tolist(), strict=True):
                if p not in chosen and k not in taken:
                    chosen[p] = k
                    taken.add(k)
            choice[list(chosen)] = list(chosen.values())
        return choice

    def _boulders_plain(self) -> list[Boulder]:
        """The boulders :meth:`boulders` reports, computed with every cluster's pieces and all
        fits against all pieces each call (the reference for its tests)."""
        if not len(self._xy):
            self._named, self._belief = {}, {}
            self._at, self._numbers = {}, {}
            self._found_names, self._shared, self._name_found = {}, set(), {}
            return []
        xy, view, sigma, seq = self._xy, self._view, self._sigma, self._seq
        found: list[tuple[int, float, float, float, float, int]] = []
        fits: list[tuple[float, float, int, int, _Fitted | None]] = []
        reach = 2 * self.cell
        # Each piece, its belief, and the cluster it was cut from (None when it is one whole).
        pieces: list[tuple[npt.NDArray[np.int64], int, npt.NDArray[np.int64] | None]] = []
        # A cluster whose points are the very same as at the last call is cut the same way:
        # only the few a frame changed are cut again (a point's arrival names it for good).
        cuts: dict[bytes, list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64] | None]]] = {}
        for members, belief, _ in self._groups():
            if len(members) < self.min_points:
                continue
            if belief < self.min_frames:
                continue
            key = seq[members].tobytes()
            cut = self._cuts.get(key)
            if cut is None:
                split = self._split(xy, view, sigma, members)
                cut = [
                    (
                        np.searchsorted(members, part),
                        None if mates is None else np.searchsorted(members, mates),
                    )
                    for part, mates in split
                ]
            else:
                split = [
                    (members[at], None if mates is None else members[mates]) for at, mates in cut
                ]
            cuts[key] = cut
            pieces += [(part, belief, mates) for part, mates in split]
        self._cuts = cuts
        if pieces:
            # Each piece's centroid and its first and last arrival, all pieces at once (a long
            # run has hundreds): the arrivals of a piece ascend, as its indices do.
            sizes = np.array([len(part) for part, _, _ in pieces], dtype=np.int64)
            starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
            flat = np.concatenate([part for part, _, _ in pieces])
            arrivals = seq[flat]
            totals = np.add.reduceat(np.take(xy, flat, axis=0), starts, axis=0)
            firsts = np.minimum.reduceat(arrivals, starts)
            lasts = np.maximum.reduceat(arrivals, starts)
            centres = totals / sizes[:, None]
            candidates = self._candidates(centres, sizes, starts, arrivals, reach)
        unused = set(range(len(self._fits)))
        for p, (part, belief, cluster) in enumerate(pieces):
            size = int(sizes[p])
            cx, cy = float(totals[p, 0]) / size, float(totals[p, 1]) / size
            entry = None
            # The first unused fit, in the last call's order, that is near and still fits
            # (near: within ``reach`` of the centroid it was made for).
            for k in candidates[p]:
                if k not in unused:
                    continue
                old = self._fits[k]
                if math.hypot(old[0] - cx, old[1] - cy) <= reach:
                    entry = old
                    unused.discard(k)
                    break
            if entry is None:
                chosen = self._choose(part, self.fit_points)
                circle = self._fit(
                    np.take(xy, chosen, axis=0), np.take(view, chosen, axis=0), sigma[chosen]
                )
                fitted = None if circle is None else (*circle, self._margin(part, circle, cluster))
                entry = (cx, cy, size, int(lasts[p]), fitted)
            fits.append(entry)
            fit = entry[4]
            if fit is not None:
                found.append((int(firsts[p]), *fit, belief))
        self._fits = fits
        # Earliest point first: the order of first sighting, which fixes the fresh names.
        found.sort()
        return self._name(found)

    def _candidates(
        self,
        centres: FloatArray,
        sizes: npt.NDArray[np.int64],
        starts: npt.NDArray[np.int64],
        arrivals: npt.NDArray[np.int64],
        reach: float,
    ) -> list[list[int]]:
        """For each piece (its centroid, size, and arrivals ``arrivals[start:start + size]``,
        ascending), the last call's fits, in their order, that were made within about
        ``reach`` of it (the caller decides the exact distance) and that it still fits
        (:meth:`_still_fits`): all pieces against all fits at once, a few hundred of each."""
        if not self._fits:
            return [[] for _ in range(len(sizes))]
        old = np.array([(f[0], f[1]) for f in self._fits], dtype=np.float64)
        count = np.array([f[2] for f in self._fits], dtype=np.int64)
        newest = np.array([f[3] for f in self._fits], dtype=np.int64)
        # A hair wider than ``reach``: the exact test (math.hypot) is the caller's.
        dx = centres[:, 0:1] - old[None, :, 0]
        dy = centres[:, 1:2] - old[None, :, 1]
        piece, fit = np.nonzero(dx * dx + dy * dy <= (reach + 1e-6) ** 2)
        # How many of the piece's arrivals come after the fit's newest: the arrivals sorted
        # piece by piece, with the piece's number above them, take one search for every pair.
        owner = np.repeat(np.arange(len(sizes), dtype=np.int64), sizes)
        ordered = (owner << 40) | arrivals
        upto = np.searchsorted(ordered, (piece << 40) | newest[fit], side="right") - starts[piece]
        new = sizes[piece] - upto
        gone = count[fit] - (sizes[piece] - new)
        still = new + np.maximum(gone, 0) <= self.refit * np.maximum(count[fit], 1)
        out: list[list[int]] = [[] for _ in range(len(sizes))]
        for p, k in zip(piece[still].tolist(), fit[still].tolist(), strict=True):
            out[p].append(k)
        return out

    def _margin(
        self,
        part: npt.NDArray[np.int64],
        circle: tuple[float, float, float],
        cluster: npt.NDArray[np.int64] | None = None,
        store: _Points | None = None,
    ) -> float:
        """How far (m) beyond ``circle`` the boulder of the points ``part`` (of ``store``, the
        mapper's own by default) may reach, as :func:`boulder_margin` reckons it from them. A
        piece of a ``cluster`` cut as a wall may be part of a boulder that goes on across the
        cut: it may reach the cluster's points within ``wall_length`` of its centre (a boulder
        reported as one is at most that long)."""
        points = self if store is None else store
        if self.kernel == "rust":
            return _core.vision_margin(
                points._xy,
                points._view,
                points._sigma,
                points._edge,
                points._frame,
                part,
                circle,
                cluster,
                column=self.column,
                cut_reach=self.wall_length / 2,
                wall_length=self.wall_length,
                depth_ratio=self.depth_ratio,
                spread_seen=self.spread_seen,
            )
        mates = None
        if cluster is not None:
            near = np.take(points._xy, cluster, axis=0)
            off = np.hypot(near[:, 0] - circle[0], near[:, 1] - circle[1])
            mates = near[off <= self.wall_length]
        return boulder_margin(
            np.take(points._xy, part, axis=0),
            np.take(points._view, part, axis=0),
            points._sigma[part],
            points._edge[part],
            points._frame[part],
            circle,
            column=self.column,
            cut_reach=self.wall_length / 2,
            mates=mates,
            depth_ratio=self.depth_ratio,
            spread_seen=self.spread_seen,
        )

    def _split(
        self, xy: FloatArray, view: FloatArray, sigma: FloatArray, members: npt.NDArray[np.int64]
    ) -> list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64] | None]]:
        """A cluster as boulders, each with the points it may reach across a cut (None when it
        is a whole boulder): first cut apart at its necks (:meth:`_necks`, where boulders the
        noise merged touch), then each part that is still a wall into its grid pieces
        (:meth:`_pieces`), whose margins reach only their own part's points."""
        parts = self._pieces(xy, view, sigma, members)
        if len(parts) == 1:
            return [(parts[0], None)]
        groups = self._necks(xy, view, members) if self.neck > 0.0 else [members]
        if len(groups) == 1:
            return [(part, members) for part in parts]
        out: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64] | None]] = []
        for group in groups:
            sub = self._pieces(xy, view, sigma, group)
            if len(sub) == 1:
                out.append((sub[0], None))
            else:
                out += [(part, group) for part in sub]
        return out

    def _necks(
        self, xy: FloatArray, view: FloatArray, members: npt.NDArray[np.int64]
    ) -> list[npt.NDArray[np.int64]]:
        """A cluster cut where it is thin: across the mean line of sight (rays are exact in
        direction, so two boulders side by side leave a gap in bearing that range noise does
        not fill) or along its main axis, at the place where the points are sparsest, when
        there they are at most ``neck`` times as dense as on either side and each side has
        ``min_points``; each side is cut again the same way. Members stay ascending."""
        pts = xy[members]
        n = len(pts)
        if n < 2 * self.min_points:
            return [members]
        centre = pts.mean(axis=0)
        views = view[members]
        sight = pts - views
        rho = np.maximum(np.hypot(sight[:, 0], sight[:, 1]), 1e-9)
        to_centre = centre - views
        # Where each ray passes the cluster's centre, across it: exact, as the rays are, and
        # the same for a place on the boulder from viewpoints near one another.
        across = (to_centre[:, 0] * sight[:, 1] - to_centre[:, 1] * sight[:, 0]) / rho
        centred = pts - centre
        _, _, main = np.linalg.svd(centred, full_matrices=False)
        # Half the window a neck is looked for in: a quarter cell (narrower ones, about a
        # column at the range seen, cut single polygons apart in robbie/navigate).
        half = self.cell / 4.0
        best: tuple[float, npt.NDArray[np.bool_]] | None = None
        for along in (across, centred @ main[0]):
            s = np.sort(along)
            lo, hi = s[self.min_points - 1], s[n - self.min_points]
            if hi - lo <= 2.0 * half:
                continue
            at = np.arange(lo + half, hi - half + 1e-12, half / 2.0)
            inside = np.searchsorted(s, at + half) - np.searchsorted(s, at - half)
            left = np.searchsorted(s, at)
            p5, p95 = np.percentile(s, [5.0, 95.0])
            # Each side's density over its own extent (a few strays past 5 and 95 % aside).
            side = np.minimum(
                left / np.maximum(at - p5, half), (n - left) / np.maximum(p95 - at, half)
            )
            ratio = (inside / (2.0 * half)) / np.maximum(side, 1e-9)
            k = int(np.argmin(ratio))
            if ratio[k] <= self.neck and (best is None or ratio[k] < best[0]):
                best = (float(ratio[k]), along < at[k])
        if best is None:
            return [members]
        below = best[1]
        return self._necks(xy, view, members[below]) + self._necks(xy, view, members[~below])

    def _pieces(
        self, xy: FloatArray, view: FloatArray, sigma: FloatArray, members: npt.NDArray[np.int64]
    ) -> list[npt.NDArray[np.int64]]:
        """A cluster as the boulders it stands for: itself, or, when it is a wall (wider than
        ``wall_length`` across the mean line of sight, or longer than that along its main axis
        by more than the range noise can smear a boulder), its pieces on a world grid of
        ``piece`` metres (fixed in the world, so the pieces keep their places, and names, as
        the wall is seen further)."""
        if self.kernel == "rust":
            return _core.vision_pieces(
                xy, view, sigma, members, wall_length=self.wall_length, piece=self.piece
            )
        pts = xy[members]
        if len(pts) < 3:
            return [members]
        centred = pts - pts.mean(axis=0)
        sight = pts.mean(axis=0) - view[members].mean(axis=0)
        norm = math.hypot(float(sight[0]), float(sight[1]))
        across = 0.0
        if norm > 1e-9:
            side = centred @ np.array([-sight[1], sight[0]]) / norm
            across = _span(side)
        _, _, axes = np.linalg.svd(centred, full_matrices=False)
        along = centred @ axes[0]
        length = _span(along)
        smear = 4.0 * float(np.median(sigma[members]))
        if across <= self.wall_length and length <= self.wall_length + smear:
            return [members]
        cells = np.floor(pts / self.piece).astype(np.int64)
        _, inverse = np.unique(cells, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        parts = [members[inverse == k] for k in range(int(inverse.max()) + 1)]
        return [p for p in parts if len(p) >= 3]

    def _rust_fit(
        self, xy: FloatArray, view: FloatArray, sigma: FloatArray
    ) -> tuple[float, float, float] | None:
        """The circle fit in Rust (core_rs/nav), with this mapper's limits."""
        return _core.vision_fit_boulder(
            np.ascontiguousarray(xy),
            np.ascontiguousarray(view),
            np.ascontiguousarray(sigma),
            outlier=self.outlier,
            min_points=self.min_points,
            min_radius=self.min_radius,
            max_radius=self.max_radius,
        )

    def _fit(
        self, xy: FloatArray, view: FloatArray, sigma: FloatArray
    ) -> tuple[float, float, float] | None:
        if self.kernel == "rust":
            return self._rust_fit(xy, view, sigma)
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
        if int(inliers.sum()) < min(self.min_points, len(xy)) or inliers.all():
            return cx, cy, r
        return fit(inliers)

    def _name(self, found: list[_Found]) -> list[Boulder]:
        """Name the boulders ``found`` (in any order) as :meth:`_name_loop` does, at the cost of
        what changed since the last call (:meth:`_name_changes`) when it can tell that the rest
        keep their names."""
        named = self._name_changes(found)
        # The loop turns by first arrival (the first of each tuple, no two alike).
        return named if named is not None else self._name_loop(sorted(found))

    def _name_changes(self, found: list[_Found]) -> list[Boulder] | None:
        """:meth:`_name_loop`'s names, or None when most boulders changed (the loop is then as
        cheap). A boulder found exactly as at the last call (first arrival, circle, margin,
        belief), alone at its place, takes its last name again in the loop unless one before
        it took that name first: so only the others are named, in their turns (by first
        arrival, from a heap), each against what the loop would have taken by then (the
        unchanged boulders before it and those named before it), and an unchanged boulder
        whose name one of them takes joins them in its own turn."""
        last_found = self._found_names
        if not last_found:
            return None
        kept_found: dict[str, _Found] = {}
        fresh: list[_Found] = []
        shared = self._shared
        if self.match < 0.0:
            # A boulder may then be left out of the index by place: each one asked in turn.
            for f in found:
                n = last_found.get(f)
                if n is None or (shared and (f[1], f[2]) in shared):
                    fresh.append(f)
                else:
                    kept_found[n] = f
        else:
            # The split by lookups at C speed (a long run finds a few hundred boulders a
            # frame, nearly all as they were); then a boulder found as it was at a place
            # that more than one holds is named again: its name is in the index there.
            names = list(map(last_found.get, found))
            fresh = list(compress(found, map(operator.is_, names, repeat(None))))
            by_name: dict[str | None, _Found] = dict(zip(names, found, strict=True))
            by_name.pop(None, None)
            for place in shared:
                for n in self._at.get(place, ()):
                    if n in by_name:
                        fresh.append(by_name.pop(n))
            kept_found = cast("dict[str, _Found]", by_name)  # None's entry popped
        if len(fresh) * 4 > len(found):
            return None
        last, last_numbers, at = self._named, self._numbers, self._at
        claimed: dict[str, _Found] = {}
        next_number = self._next
        numbers_new: dict[str, int] = {}
        olds = _LastBoulders(last, self.match)
        turns = list(fresh)
        heapq.heapify(turns)  # by first arrival (no two the same)
        while turns:
            f = heapq.heappop(turns)
            first, x, y, r, _, _ = f

            def taken(n: str, first: int = first) -> bool:
                return n in claimed or kept_found.get(n, (first,))[0] < first

            name: str | None = None
            here = at.get((x, y))
            if here is not None:
                free = [n for n in here if not taken(n)]
                if free:
                    name = min(free)
            if name is None:
                name = olds.nearest(x, y, taken)
                if name is None:
                    name = f"{self.prefix}{next_number}"
                    numbers_new[name] = next_number
                    next_number += 1
            if name in kept_found:
                # An unchanged boulder after this one loses its name to it: it is named in
                # its own turn, as the loop would.
                heapq.heappush(turns, kept_found.pop(name))
            claimed[name] = f
        # The last call's books, less the names not kept and with those named now: the
        # unchanged boulders are not touched one by one.
        named, numbers = last.copy(), last_numbers.copy()
        belief, margins = self._belief.copy(), self._margins.copy()
        found_names, name_found = last_found.copy(), self._name_found.copy()
        index, shared = at.copy(), set(self._shared)
        moved: set[tuple[float, float]] = set()
        for name in last.keys() - kept_found.keys():
            b = named.pop(name)
            del numbers[name], belief[name], margins[name]
            del found_names[name_found.pop(name)]
            place = (b.x, b.y)
            here = [n for n in index.get(place, ()) if n != name]
            if here:
                index[place] = here
            else:
                index.pop(place, None)
            moved.add(place)
        for name, f in claimed.items():
            _, x, y, r, margin, frames = f
            was = last.get(name)
            if was is not None and was.x == x and was.y == y and was.radius == r:
                b = was
            else:
                b = Boulder(name, x, y, r)
            named[name] = b
            number = numbers_new.get(name)
            if number is None:
                number = last_numbers.get(name)
            numbers[name] = int(name[len(self.prefix) :]) if number is None else number
            belief[name] = frames
            margins[name] = margin
            found_names[f] = name
            name_found[name] = f
            if self.match + b.radius >= 0.0:
                index[(x, y)] = [*index.get((x, y), ()), name]
                moved.add((x, y))
        for place in moved:
            if len(index.get(place, ())) > 1:
                shared.add(place)
            else:
                shared.discard(place)
        self._next = next_number
        self._named, self._numbers, self._at, self._shared = named, numbers, index, shared
        self._belief, self._margins = belief, margins
        self._found_names, self._name_found = found_names, name_found
        # The same names as the last call's have the same numbers, so the same order.
        held, order = self._order_of
        if held is not last or named.keys() != last.keys():
            order = sorted(named, key=numbers.__getitem__)
        self._order_of = (named, order)
        return list(map(named.__getitem__, order))

    def _keep_names(
        self,
        named: dict[str, Boulder],
        numbers: dict[str, int],
        belief: dict[str, int],
        margins: dict[str, float],
    ) -> None:
        """Keep a call's names for the next: the boulders by name and by place (the places
        that more than one holds apart), their names' numbers, beliefs and margins."""
        index: dict[tuple[float, float], list[str]] = {}
        for b in named.values():
            if self.match + b.radius >= 0.0:
                index.setdefault((b.x, b.y), []).append(b.name)
        # Boulders not seen this time are forgotten for naming only after a call without them.
        self._named, self._numbers, self._at = named, numbers, index
        self._shared = {place for place, names in index.items() if len(names) > 1}
        self._belief = belief
        self._margins = margins

    def _name_loop(self, found: list[_Found]) -> list[Boulder]:
        """Name the boulders ``found`` (first arrival, circle, margin, belief; in order of first
        arrival) after the last call's, as :meth:`_name_plain` does, at the cost of what
        changed: a long run reports hundreds of boulders a frame, nearly all of them at the
        very place they were named at, which an index by place finds; only the few that moved
        are matched against all the last call's boulders (at once, in NumPy), and an unmoved
        boulder keeps its ``Boulder`` and its name's number."""
        taken: set[str] = set()
        named: dict[str, Boulder] = {}
        belief: dict[str, int] = {}
        margins: dict[str, float] = {}
        numbers: dict[str, int] = {}
        last, last_numbers, at = self._named, self._numbers, self._at
        olds = _LastBoulders(last, self.match)
        given: dict[_Found, str] = {}
        for f in found:
            _, x, y, r, margin, frames = f
            name: str | None = None
            here = at.get((x, y))
            if here is not None:
                if len(here) == 1:  # nearly always: one boulder named at a place
                    if here[0] not in taken:
                        name = here[0]
                else:
                    free = [n for n in here if n not in taken]
                    if free:
                        name = min(free)
            if name is None:
                name = olds.nearest(x, y, taken.__contains__)
                if name is None:
                    name = f"{self.prefix}{self._next}"
                    numbers[name] = self._next
                    self._next += 1
            taken.add(name)
            was = last.get(name)
            if was is not None and was.x == x and was.y == y and was.radius == r:
                named[name] = was
            else:
                named[name] = Boulder(name, x, y, r)
            if name not in numbers:
                number = last_numbers.get(name)
                numbers[name] = int(name[len(self.prefix) :]) if number is None else number
            belief[name] = frames
            margins[name] = margin
            given[f] = name
        self._found_names = given
        self._name_found = {n: f for f, n in given.items()}
        self._keep_names(named, numbers, belief, margins)
        return [named[n] for n in sorted(named, key=numbers.__getitem__)]

    def _name_plain(
        self, found: list[tuple[int, float, float, float, float, int]]
    ) -> list[Boulder]:
        """The naming :meth:`_name` does, by its definition: each boulder found takes the name
        of the nearest unclaimed boulder of the last call within ``match`` plus its radius (an
        old boulder at the very same place first), else a fresh name (the reference for the
        fast path's tests)."""
        taken: set[str] = set()
        named: dict[str, Boulder] = {}
        belief: dict[str, int] = {}
        margins: dict[str, float] = {}
        # The last call's boulders on a grid as wide as the farthest a match reaches, so that
        # each boulder looks only at the old ones round it.
        span = self.match + max((b.radius for b in self._named.values()), default=0.0) + 1e-9
        grid: dict[tuple[int, int], list[Boulder]] = {}
        for old in self._named.values():
            grid.setdefault((math.floor(old.x / span), math.floor(old.y / span)), []).append(old)
        # Most boulders of a long run are out of view and come back exactly where they were:
        # an old boulder at the very same place is the nearest there can be (ties to the
        # smallest name, as the search below breaks them).
        same: dict[tuple[float, float], list[Boulder]] = {}
        for old in self._named.values():
            if self.match + old.radius >= 0.0:
                same.setdefault((old.x, old.y), []).append(old)
        for _, x, y, r, margin, frames in found:
            best: tuple[float, str] | None = None
            here = [b.name for b in same.get((x, y), ()) if b.name not in taken]
            if here:
                best = (0.0, min(here))
            ci, cj = math.floor(x / span), math.floor(y / span)
            around = (
                []
                if here
                else [grid.get((ci + di, cj + dj), []) for di in (-1, 0, 1) for dj in (-1, 0, 1)]
            )
            for old in (b for cell in around for b in cell):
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
            belief[name] = frames
            margins[name] = margin
        # Boulders not seen this time are forgotten for naming only after a call without them.
        self._named = named
        self._belief = belief
        self._margins = margins
        self._numbers = {n: int(n[len(self.prefix) :]) for n in named}
        self._found_names, self._name_found = {}, {}
        self._at = {}
        for b in named.values():
            if self.match + b.radius >= 0.0:
                self._at.setdefault((b.x, b.y), []).append(b.name)
        return sorted(named.values(), key=lambda b: int(b.name[len(self.prefix) :]))


def boulder_margin(
    xy: FloatArray,
    view: FloatArray,
    sigma: FloatArray,
    edge: npt.NDArray[np.bool_],
    frame: npt.NDArray[np.int64],
    circle: tuple[float, float, float],
    *,
    column: float,
    sigmas: float = 2.0,
    share: float = 99.0,
    cut_reach: float = 0.0,
    mates: FloatArray | None = None,
    depth_ratio: float = 1.0,
    spread_seen: float = 0.5,
) -> float:
    """How far (m) beyond the fitted ``circle`` the boulder its points show may reach: what
    the fit leaves out, so that the circle grown by it holds the boulder's near side.

    Three parts, each from what the cameras saw (never the world):

    - *evidence outside*: each point's ray is exact in direction and its range good to
      ``sigmas`` times its ``sigma``, so the boulder holds a point at least
      ``hypot(offset of the ray from the centre, |range - centre's depth on it| - sigmas*sigma)``
      from the centre; the ``share`` percentile of those distances beyond the radius;
    - *the column's gap*: the silhouette ends somewhere between the last ray that met the
      boulder and the next, which missed: one ``column`` (rad) at the nearest range it was
      seen, and one more for each 5 m of that range (myopia loses whole far columns);
    - *cut by the field of view*: when no frame saw at least three of the points with none of
      them in a column at the edge of its view (``edge``), the boulder may go on out of view,
      and the silhouette, hence the radius, is a lower bound only: the margin is then the radius
      again, or ``cut_reach`` if that is more (the mapper gives half its ``wall_length``: a
      boulder reported as one is at most that long, so the rest of a cut one may go on that far
      beyond the view, as a long stone or polygon seen by its end does). Once a frame has taken
      in the whole silhouette, this part is gone. A point beside a column where something
      nearer stood (a boulder in front) counts as at an edge too: the silhouette is hidden
      there, not ended (:meth:`BoulderMapper._silhouette_cut`);
    - *a piece of a wall* (``mates``: the points of the cluster it was cut from within
      ``2 * cut_reach`` of its centre): the boulder may go on across the cut, so the margin
      reaches those points too, but never farther than ``2 * cut_reach`` from the centre,
      the most a boulder reported as one can reach (unless the piece's own points say more);
    - *the unseen depth* (``depth_ratio`` above 1): the cameras see a face, never what lies
      behind it, and a rock may be deeper along the line of sight than it is wide across it
      (up to ``depth_ratio`` times: 90 % of the Mars worlds' rocks are at most 1.46 times as
      deep as wide in their deepest direction), so a boulder seen from one side may reach
      ``(depth_ratio - 1) * 2 * radius`` behind the circle; the term fades as the views'
      bearings from the centre spread, gone at ``spread_seen`` (rad), where its depth has
      been seen from the side. It stands with the view's cut, the larger of the two counting
      (a boulder cut by the view is allowed the radius again already).
    """
    cx, cy, r = circle
    sx, sy = xy[:, 0] - view[:, 0], xy[:, 1] - view[:, 1]
    rho = np.sqrt(sx * sx + sy * sy)
    inv = 1.0 / np.maximum(rho, 1e-9)
    dx, dy = cx - view[:, 0], cy - view[:, 1]
    depth = (dx * sx + dy * sy) * inv
    off = (dx * sy - dy * sx) * inv
    gap = np.maximum(np.abs(rho - depth) - sigmas * sigma, 0.0)
    reach = np.sqrt(off * off + gap * gap)
    # The percentile as NumPy's default (linear) computes it, from a partial sort.
    h = (len(reach) - 1) * share / 100.0
    low = math.floor(h)
    high = min(low + 1, len(reach) - 1)
    part = np.partition(reach, (low, high))
    at = float(part[low] + (part[high] - part[low]) * (h - low))
    own = max(at - r, 0.0)
    outside = own
    if mates is not None and len(mates):
        outside = max(own, float(np.hypot(mates[:, 0] - cx, mates[:, 1] - cy).max()) - r)
    # Myopia thins the far columns (a whole column is lost more often the farther it is), so
    # the silhouette may end a few columns past the last that met it: one more each 5 m.
    columns = column * float(rho.min()) * (1.0 + float(rho.min()) / 5.0)
    # A frame saw it whole when it gave three points or more, none at an edge of its view.
    base = int(frame.min())
    seen = np.bincount(frame - base)
    cut = np.bincount(frame - base, weights=edge)
    whole = bool(np.any((seen >= 3) & (cut == 0)))
    # The near side's depth is about the mean of the ranges: its error, the nearest sigma over
    # the square root of the points.
    depth_error = sigmas * float(sigma.min()) / math.sqrt(len(sigma))
    unseen = 0.0
    if depth_ratio > 1.0:
        # The views' bearings from the centre, from the first point's view (a spread needs no
        # mean, and stays the same in the Rust kernel to the last bit).
        ux, uy = float(view[0, 0]) - cx, float(view[0, 1]) - cy
        vx, vy = view[:, 0] - cx, view[:, 1] - cy
        turn = np.arctan2(ux * vy - uy * vx, ux * vx + uy * vy)
        spread = float(turn.max()) - float(turn.min())
        unseen = (depth_ratio - 1.0) * 2.0 * r * max(0.0, 1.0 - spread / spread_seen)
    view_cut = 0.0 if whole else max(r, cut_reach)
    margin = outside + columns + depth_error + max(view_cut, unseen)
    if mates is not None and cut_reach > 0.0:
        # A boulder reported as one is at most twice ``cut_reach`` long: one that holds the
        # piece's centre reaches at most that far from it, cut by the view or not (unless the
        # piece's own points say more).
        margin = min(margin, max(2.0 * cut_reach - r, own + columns + depth_error))
    return margin


_NO_POINTS = np.empty(0, dtype=np.int64)
# Frames without new points after which a cluster is shelved (the cost alone: any number
# gives the same boulders).
_SHELVE_IDLE = 3

#: What a cell's key (:func:`_cell_key`) changes by to each of its eight neighbours, and itself.
_NEIGHBOUR_KEYS = np.array(
    [(di << 32) + dj for di in (-1, 0, 1) for dj in (-1, 0, 1)], dtype=np.int64
)


def _cell_key(cells: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Grid cells (n, 2) as one int64 each, ordered as the cells are (by column, then row):
    what orders the clusters, each by its first cell."""
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    return ((c[:, 0] + (1 << 31)) << 32) | (c[:, 1] + (1 << 31))


def _span(values: FloatArray) -> float:
    """How far the middle 90 % of ``values`` spread: a few stray points (a far frame's noise)
    do not make a boulder look like a wall."""
    low, high = np.percentile(values, [5.0, 95.0])
    return float(high - low)


def grid_clusters(xy: FloatArray, cell: float) -> list[npt.NDArray[np.int64]]:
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


def _num(v: float, digits: int = 3) -> str:
    text = f"{round(v, digits):.{digits}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def boulder_facts(
    boulders: Sequence[Boulder], digits: int = 3, margins: dict[str, float] | None = None
) -> list[str]:
    """``(boulder ?name ?x ?y ?radius)`` facts, metres rounded to ``digits`` decimals, and
    after them, when ``margins`` are given, ``(boulder-margin ?name ?m)`` for each boulder."""
    out = [
        f"(boulder {b.name} {_num(b.x, digits)} {_num(b.y, digits)} {_num(b.radius, digits)})"
        for b in boulders
    ]
    if margins is not None:
        out += [
            f"(boulder-margin {b.name} {_num(margins[b.name], digits)})"
            for b in boulders
            if b.name in margins
        ]
    return out


class _FactWriter:
    """:func:`boulder_facts` with each boulder's and margin's text kept from post to post: a
    long run posts a few hundred boulders a frame, nearly all of them unchanged, and formatting
    their numbers again was a fifth of the vision process's time."""

    #: Texts kept at most; past it the store starts afresh (a boulder's fit changes as it is seen).
    LIMIT = 8192

    def __init__(self, digits: int = 3) -> None:
        self.digits = digits
        self._boulders: dict[Boulder, str] = {}
        self._margins: dict[tuple[str, float], str] = {}

    def __call__(self, boulders: Sequence[Boulder], margins: dict[str, float]) -> tuple[str, ...]:
        """The facts :func:`boulder_facts` gives for ``boulders`` and ``margins``."""
        if len(self._boulders) > self.LIMIT or len(self._margins) > self.LIMIT:
            self._boulders.clear()
            self._margins.clear()
        d = self.digits
        out = []
        for b in boulders:
            text = self._boulders.get(b)
            if text is None:
                text = boulder_facts([b], d)[0]
                self._boulders[b] = text
            out.append(text)
        for b in boulders:
            if b.name not in margins:
                continue
            key = (b.name, margins[b.name])
            text = self._margins.get(key)
            if text is None:
                text = f"(boulder-margin {b.name} {_num(key[1], d)})"
                self._margins[key] = text
            out.append(text)
        return tuple(out)


def boulder_retracts(name: str) -> tuple[str, str]:
    """The retract patterns of one boulder's facts, ``(boulder name ...)`` and its margin."""
    return (f"(boulder {name} ?_ ?_ ?_)", f"(boulder-margin {name} ?_)")


# A posted boulder: its circle and margin as posted, its facts' texts, the Boulder itself.
_Posted = tuple[float, float, float, float | None, tuple[str, ...], Boulder]
# What stands for a boulder never posted: its Boulder is no one's and its margin no margin.
_UNPOSTED: _Posted = (math.nan, math.nan, math.nan, math.nan, (), Boulder("", 0.0, 0.0, 0.0))
_NAME = operator.attrgetter("name")
_CIRCLE = operator.attrgetter("x", "y", "radius")
_POSTED_MARGIN = operator.itemgetter(3)
_POSTED_BOULDER = operator.itemgetter(5)


class ChangePoster:
    """What the vision process posts after a frame: the first time, every boulder and margin,
    retracting all earlier ones (:data:`BOULDER_PATTERN`, :data:`MARGIN_PATTERN`: a fact base
    left from an earlier start is replaced whole); after that only what changed: a new
    boulder's facts, a boulder's facts again (its own retracted) when its facts' text changed
    and its circle or margin moved by more than ``tolerance`` metres from what was posted (at
    the default 0, whenever the text changed: the fact base then holds exactly what a full
    post would leave, and the navigator reads the very same map), and the retraction of a
    boulder no longer reported (faded or renamed). The fact base then holds every boulder the
    mapper reports, each within ``tolerance`` of its fit, as a full post every frame would
    leave it, for a few facts a frame instead of a few hundred. Belief is not in the facts, so
    it changes nothing posted. :meth:`__call__` returns ``(asserts, retracts)``, both empty
    when nothing changed."""

    def __init__(self, tolerance: float = 0.0, digits: int = 3) -> None:
        if not tolerance >= 0.0:
            raise ValueError(f"the posting tolerance must be >= 0 m, not {tolerance}")
        self.tolerance = tolerance
        self._write = _FactWriter(digits)
        # Each posted boulder: its circle and margin as posted, its facts' texts, and the
        # mapper's Boulder it was posted for (the mapper keeps an unmoved boulder's).
        self._posted: dict[str, _Posted] | None = None

    def _read(self, margin: float) -> bool:
        """Whether a margin, as written, is one to the reader: more than 0 at its decimals."""
        return float(_num(margin, self._write.digits)) > 0.0

    def __call__(
        self, boulders: Sequence[Boulder], margins: dict[str, float]
    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The facts to assert and the patterns to retract for the mapper's ``boulders`` and
        ``margins`` now."""
        first = self._posted is None
        old = self._posted or {}
        changed: list[Boulder] = []
        retracts: list[str] = []
        tol = self.tolerance
        names = list(map(_NAME, boulders))
        # What was posted for each (a stand-in that matches no boulder when nothing was), and
        # whether it is the very boulder with its very margin: all at C speed, since a long
        # run reports a few hundred boulders a frame and nearly all are the ones posted.
        entries: list[_Posted] = list(map(old.get, names, repeat(_UNPOSTED)))
        wanted = list(map(margins.get, names))
        as_posted = map(operator.is_, map(_POSTED_BOULDER, entries), boulders)
        same_margin = map(operator.eq, map(_POSTED_MARGIN, entries), wanted)
        quick = map(operator.and_, as_posted, same_margin)
        asked = range(len(names))
        for i in asked if first else compress(asked, map(operator.not_, quick)):
            b, margin = boulders[i], wanted[i]
            was = entries[i]
            if was is not _UNPOSTED and not first:
                x, y, r, m, texts, _ = was
                # A margin written as 0 is none to the navigator's reader
                # (navigation.beliefs), so one that comes or goes is a change, however small.
                close_margin = (m is None) == (margin is None) and (
                    m is None
                    or margin is None
                    or (abs(m - margin) <= tol and self._read(m) == self._read(margin))
                )
                if (
                    abs(x - b.x) <= tol
                    and abs(y - b.y) <= tol
                    and abs(r - b.radius) <= tol
                    and close_margin
                ) or self._write([b], margins) == texts:
                    # Within the tolerance, or the same text (three decimals) all the same.
                    continue
                retracts += boulder_retracts(b.name)
            changed.append(b)
        if first:
            retracts = [BOULDER_PATTERN, MARGIN_PATTERN]
        else:
            reported = set(names)
            gone = compress(old, map(operator.not_, map(reported.__contains__, old)))
            retracts += chain.from_iterable(map(boulder_retracts, gone))
        facts = self._write(changed, margins)
        boulder_text = {f.split(maxsplit=2)[1]: f for f in facts if f.startswith("(boulder ")}
        margin_text = {f.split(maxsplit=2)[1]: f for f in facts if f.startswith("(boulder-m")}
        # The boulders kept as posted in their order, then those posted now (the next
        # post's retractions follow this order).
        posted = dict(zip(names, entries, strict=True))
        for b in changed:
            texts = (boulder_text[b.name],) + (
                (margin_text[b.name],) if b.name in margin_text else ()
            )
            del posted[b.name]
            posted[b.name] = (b.x, b.y, b.radius, margins.get(b.name), texts, b)
        self._posted = posted
        return facts, tuple(retracts)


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

    ``pan``, when given, reads the head's pan as the control program commands it (the robot
    knows where it aimed its cameras), so that each frame rescans what it takes in.
    ``movers``, when given, says at a time where the things that move are then, as circles
    (x, y, radius): each frame carries them (:attr:`Frame.movers`).

    It calls the face from whatever thread runs the process, so use it in deterministic mode;
    in real-time mode fill a :class:`FrameQueue` from the runner's thread instead.
    """

    def __init__(
        self,
        face: _Face,
        pose: Callable[[], Sequence[float]],
        pan: Callable[[], float] | None = None,
        movers: Callable[[float], Sequence[tuple[float, float, float]]] | None = None,
    ) -> None:
        self._face = face
        self._pose = pose
        self._pan = pan
        self._movers = movers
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
        pan = None if self._pan is None else float(self._pan())
        movers = () if self._movers is None else tuple(self._movers(now))
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return Frame(points, (x, y, h), now, pan, movers)


def vision_process(
    source: FrameSource,
    *,
    mapper: BoulderMapper | Callable[[], BoulderMapper] = BoulderMapper,
    frame_units: int = 1,
    wait_units: int = 1,
    tolerance: float = 0.0,
) -> Callable[[tuple[Value, ...], Any, float], GeneratorComputation]:
    """A factory ``fn(args, facts, now)`` for the vision process (register it with a
    ``ProcessSpec``; the builder of the registry, which holds the robot's face, gives the
    ``source``).

    The process never ends (the sequencer stops it). It takes frames from ``source`` and adds
    each to its mapper: the work is the frame's points plus ``frame_units`` (a frame with no
    points still takes time); it then posts the boulders, ``(boulder ?name ?x ?y ?radius)``
    and ``(boulder-margin ?name ?metres)``, through a :class:`ChangePoster`: after the first
    post (every boulder, every earlier boulder and margin fact retracted) only the boulders
    that are new, moved or changed their margin by more than ``tolerance`` metres, and the
    retraction of those no longer reported (a boulder whose place was rescanned empty). A
    frame with a known pan also posts where it looked, ``(scanned x y direction time)``,
    replacing the last (:data:`SCANNED_PATTERN`). When the source has no frame it waits
    ``wait_units`` units and asks again, so waiting costs simulated time but never blocks.
    ``mapper`` is one :class:`BoulderMapper`, shared by every start of the process (the robot
    keeps what it has seen), or a callable making a fresh one for each start.
    """
    if frame_units < 0 or wait_units < 1:
        raise ValueError("frame_units must be >= 0 and wait_units >= 1")
    ChangePoster(tolerance)  # a bad tolerance is refused now, not at the first frame

    def run(m: BoulderMapper) -> Iterator[int | Found]:
        post = ChangePoster(tolerance)
        while True:
            frame = source()
            if frame is None:
                yield wait_units
                continue
            work = m.add_frame(frame.points, frame.pose, frame.pan, frame.movers) + frame_units
            if work:
                yield work
            if frame.pan is not None:
                x, y, h = frame.pose
                view = f"(scanned {_num(x)} {_num(y)} {_num(h + frame.pan)} {_num(frame.time)})"
                yield Found([view], [SCANNED_PATTERN])
            facts, retracts = post(m.boulders(), m.margins())
            if facts or retracts:
                yield Found(facts, retracts)

    def factory(args: tuple[Value, ...], facts: Any, now: float) -> GeneratorComputation:
        m = mapper if isinstance(mapper, BoulderMapper) else mapper()
        return GeneratorComputation(run(m), unit="points")

    factory.__name__ = "vision_process"
    return factory
