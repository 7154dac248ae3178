#!/usr/bin/env python3
"""How fast is navigation: the NaT gradient, and python-fcl checks of projected motions?

Three measurements, each beside a plain baseline in the same run:

(1) The gradient (``NatField.gradient``, core_rs/nav) at a point among 200 boulders in a 50 m x
    40 m world, the robot's goal across it: against a numpy version of the same algorithm (the
    boulders' distances and in-the-way tests vectorised, the few bends in a Python loop, the
    free-direction check vectorised), whose answers must agree to 1e-9. Goal: <= 50 µs.
(2) One check of a 10-pose swept path (Robbie's 3 m x 1.5 m footprint along a 4.5 m arc)
    against a map of 500 boulders: ``BoulderMap.collides`` (two python-fcl broad-phase
    managers, one call; boulders as spheres, which FCL meets a box with in closed form; each
    box moved in place) against (a) the per-object loop, each pose's box given a fresh
    transform and checked against the same map (spheres too) in its own call, and (b) numpy,
    the exact box-to-circle distance of all 10 x 500 pairs at once. The answers must agree.
    Goal: <= 50 µs.
(3) The grid planner's recovery path (``grid_path``, core_rs/nav/src/grid.rs) for a robot stuck
    against a boulder among 170 others, as the navigator asks it (a box 12 m round robot and
    goal, then one 36 m round if nothing connects them): to a goal 200 m away (a path), and to
    one shut in by a ring of boulders (no path in either box). Against ``grid_path_plain``, the
    same search without the flood from the goal that proves "no path" early; the answers must
    be the same.

Printed: µs per call (the median of repeated batches) and each baseline's time against the
kernel's. ``--quick`` runs fewer repetitions (for CI).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial

import fcl  # type: ignore[import-untyped]
import numpy as np

from atlantis._core import grid_path_plain
from atlantis.navigation import BoulderMap, NatField, NavigationError, grid_path

CLEARANCE, INFLUENCE, LOOKAHEAD = 1.75, 4.0, 2.0
LENGTH, WIDTH, MARGIN = 3.0, 1.5, 0.1


def per_call(fn: Callable[[], object], calls: int, batches: int) -> float:
    """Median µs of one call over `batches` batches of `calls` calls."""
    times = []
    for _ in range(batches):
        began = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - began) / calls * 1e6)
    return statistics.median(times)


def scene(rng: np.random.Generator, n: int, width: float, height: float) -> np.ndarray:
    """n boulders (x, y, radius, spin) scattered over the world."""
    xy = rng.uniform([-width / 2, -height / 2], [width / 2, height / 2], size=(n, 2))
    r = rng.uniform(0.2, 1.0, size=n)
    spin = rng.choice([-1.0, 1.0], size=n)
    return np.column_stack([xy, r, spin])


def ray_hits(
    p: np.ndarray, d: np.ndarray, c: np.ndarray, r: np.ndarray, reach: np.ndarray
) -> np.ndarray:
    """Exact ray-circle tests, one per circle (vectorised)."""
    to_c = c - p
    dist2 = np.einsum("ij,ij->i", to_c, to_c)
    along = to_c @ d
    off2 = dist2 - along * along
    inside = dist2 <= r * r
    ahead = (along > 0) & (off2 < r * r)
    first = along - np.sqrt(np.maximum(r * r - off2, 0.0))
    return np.asarray(inside | (ahead & (first <= reach)), dtype=bool)


def numpy_gradient(
    b: np.ndarray, goal: tuple[float, float], x: float, y: float, heading: float
) -> tuple[float, float]:
    """The same algorithm as core_rs/nav's NatField::gradient, written with numpy."""
    p = np.array([x, y])
    g = np.array(goal) - p
    n = np.hypot(*g)
    g = g / n if n > 1e-9 else np.array([math.cos(heading), math.sin(heading)])
    c, r, s = b[:, :2], b[:, 2], b[:, 3]
    dist = np.hypot(c[:, 0] - x, c[:, 1] - y)
    near = np.nonzero(dist - r - CLEARANCE <= INFLUENCE)[0]
    order = near[np.lexsort((near, -(dist[near] - r[near])))]
    # The bends: few boulders are near, so plain floats beat numpy's per-call overhead here.
    gx, gy = float(g[0]), float(g[1])
    near_rows = [
        (float(c[i, 0]), float(c[i, 1]), float(r[i]), float(s[i]), float(dist[i])) for i in order
    ]
    for _ in range(2):
        for cx, cy, ri, si, di in near_rows:
            cleared = ri + CLEARANCE
            tx, ty = cx - x, cy - y
            along = tx * gx + ty * gy
            off2 = di * di - along * along
            if di > cleared and (
                along <= 0.0
                or off2 >= cleared * cleared
                or along - math.sqrt(cleared * cleared - off2) > di + cleared
            ):
                continue
            if di <= cleared:
                ox, oy = -tx / max(di, 1e-9), -ty / max(di, 1e-9)
                depth = (cleared - di) / cleared
                vx, vy = -oy * si + ox * 2.0 * depth, ox * si + oy * 2.0 * depth
                norm = math.hypot(vx, vy)
                gx, gy = vx / norm, vy / norm
            else:
                off = -si * math.asin(cleared / di)
                ux, uy = tx / di, ty / di
                gx, gy = (
                    math.cos(off) * ux - math.sin(off) * uy,
                    math.sin(off) * ux + math.cos(off) * uy,
                )
    g = np.array([gx, gy])
    reach = np.full(len(b), LOOKAHEAD)
    if not ray_hits(p, g, c, r, reach).any():
        return (float(g[0]), float(g[1]))
    # Every candidate direction at once, nearest first: 0, +½°, -½°, +1°, ...
    base = math.atan2(g[1], g[0])
    k = np.arange(1, 720)
    angles = base + np.where(k % 2 == 1, 1.0, -1.0) * ((k + 1) // 2) * (math.tau / 720)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    to_c = c - p
    dist2 = np.einsum("ij,ij->i", to_c, to_c)
    along = dirs @ to_c.T
    off2 = dist2[None, :] - along * along
    r2 = (r * r)[None, :]
    first = along - np.sqrt(np.maximum(r2 - off2, 0.0))
    hits = (dist2[None, :] <= r2) | ((along > 0) & (off2 < r2) & (first <= LOOKAHEAD))
    free = np.nonzero(~hits.any(axis=1))[0]
    if len(free):
        d = dirs[free[0]]
        return (float(d[0]), float(d[1]))
    return (float(g[0]), float(g[1]))


def gradient_benchmark(rng: np.random.Generator, calls: int, batches: int) -> None:
    b = scene(rng, 200, 50.0, 40.0)
    goal = (24.0, 18.0)
    field = NatField(
        [(float(row[0]), float(row[1]), float(row[2]), int(row[3])) for row in b],
        goal=goal,
        clearance=CLEARANCE,
        influence=INFLUENCE,
        lookahead=LOOKAHEAD,
    )
    points: list[tuple[float, float, float]] = []
    while len(points) < 64:
        x, y = rng.uniform(-25, 25), rng.uniform(-20, 20)
        if np.all(np.hypot(b[:, 0] - x, b[:, 1] - y) > b[:, 2] + 0.1):
            points.append((x, y, rng.uniform(-math.pi, math.pi)))
    for x, y, h in points:
        dx, dy, _ = field.gradient(x, y, h)
        ex, ey = numpy_gradient(b, goal, x, y, h)
        assert abs(dx - ex) < 1e-9 and abs(dy - ey) < 1e-9, ((x, y, h), (dx, dy), (ex, ey))
    it = iter(range(10**12))

    def rust() -> object:
        x, y, h = points[next(it) % len(points)]
        return field.gradient(x, y, h)

    def plain() -> object:
        x, y, h = points[next(it) % len(points)]
        return numpy_gradient(b, goal, x, y, h)

    t_rust = per_call(rust, calls, batches)
    t_numpy = per_call(plain, max(calls // 20, 10), batches)
    print("gradient, 200 boulders (64 points, answers agree to 1e-9)")
    print(f"  core_rs/nav NatField.gradient   {t_rust:9.2f} µs   (goal <= 50 µs)")
    print(
        f"  numpy, the same algorithm       {t_numpy:9.2f} µs   {t_numpy / t_rust:6.1f}x the kernel"
    )


def box_distances(poses: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact distance from each pose's box to each boulder centre, (poses, boulders)."""
    dx = b[None, :, 0] - poses[:, None, 0]
    dy = b[None, :, 1] - poses[:, None, 1]
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    lx = np.abs(c * dx + s * dy) - LENGTH / 2
    ly = np.abs(-s * dx + c * dy) - WIDTH / 2
    return np.asarray(np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0)), dtype=float)


def sweep_benchmark(rng: np.random.Generator, calls: int, batches: int) -> None:
    b = scene(rng, 500, 50.0, 40.0)[:, :3]
    fmap = BoulderMap(LENGTH, WIDTH, margin=MARGIN)
    fmap.replace([tuple(row) for row in b])
    # Paths: 10 poses 0.5 m apart on an arc at 1/6 m^-1, from random starts; half clear.
    paths: list[list[tuple[float, float, float]]] = []
    while len(paths) < 32:
        x, y, h = rng.uniform(-25, 25), rng.uniform(-20, 20), rng.uniform(-math.pi, math.pi)
        poses = []
        for _ in range(10):
            x, y, h = x + 0.5 * math.cos(h), y + 0.5 * math.sin(h), h + 0.5 / 6.0
            poses.append((x, y, h))
        clear = bool((box_distances(np.array(poses), b) >= b[:, 2] + MARGIN).all())
        if clear == (len(paths) % 2 == 0):
            paths.append(poses)
    arrays = [np.array(p) for p in paths]
    objects = [
        fcl.CollisionObject(fcl.Sphere(r + MARGIN), fcl.Transform(np.array([x, y, 0.0])))
        for x, y, r in b
    ]
    manager = fcl.DynamicAABBTreeCollisionManager()
    manager.registerObjects(objects)
    manager.setup()
    boxes = [fcl.CollisionObject(fcl.Box(LENGTH, WIDTH, 1.0)) for _ in range(10)]
    request = fcl.CollisionRequest()

    def per_object(poses: list[tuple[float, float, float]]) -> bool:
        hit = False
        for box, (x, y, h) in zip(boxes, poses, strict=True):
            box.setTransform(
                fcl.Transform(
                    np.array([math.cos(h / 2), 0.0, 0.0, math.sin(h / 2)]), np.array([x, y, 0.0])
                )
            )
            data = fcl.CollisionData(request=request)
            manager.collide(box, data, fcl.defaultCollisionCallback)
            hit = hit or data.result.is_collision
        return hit

    def numpy_check(poses: np.ndarray) -> bool:
        return bool((box_distances(poses, b) < b[:, 2] + MARGIN).any())

    for p, a in zip(paths, arrays, strict=True):
        expected = numpy_check(a)
        assert fmap.collides(p) == expected == per_object(p)
    it = iter(range(10**12))
    cpu_began = time.process_time()
    t_fcl = per_call(lambda: fmap.collides(paths[next(it) % 32]), calls, batches)
    cpu_fcl = (time.process_time() - cpu_began) / (calls * batches) * 1e6
    t_loop = per_call(lambda: per_object(paths[next(it) % 32]), calls, batches)
    t_np = per_call(lambda: numpy_check(arrays[next(it) % 32]), calls, batches)
    print("swept path, 10 poses against 500 boulders (32 paths, half clear, answers agree)")
    print(
        f"  BoulderMap.collides (python-fcl) {t_fcl:8.2f} µs   (goal <= 50 µs; CPU time"
        f" {cpu_fcl:.2f} µs, which a load on the machine stretches less)"
    )
    print(
        f"  per-object loop (python-fcl)     {t_loop:8.2f} µs   {t_loop / t_fcl:6.1f}x the manager"
    )
    print(f"  numpy, exact, all pairs          {t_np:8.2f} µs   {t_np / t_fcl:6.1f}x the manager")


GRID = {"cell": 0.25, "clearance": 1.0, "margin": 0.8, "start_escape": 2.8}


def navigator_boxes(
    planner: Callable[..., list[tuple[float, float]]],
    start: tuple[float, float],
    goal: tuple[float, float],
    obstacles: list[tuple[float, float, float]],
) -> object:
    """The navigator's two tries (``Navigator.plan_recovery``): the box 12 m round start and
    goal, then 36 m round if nothing connects them; the path, or the last error's text."""
    for border in (12.0, 36.0):
        bounds = (
            min(start[0], goal[0]) - border,
            min(start[1], goal[1]) - border,
            max(start[0], goal[0]) + border,
            max(start[1], goal[1]) + border,
        )
        try:
            return planner(start, goal, obstacles, bounds, **GRID)
        except NavigationError as e:
            failure = str(e)
    return failure


def grid_benchmark(rng: np.random.Generator, batches: int) -> None:
    start, goal = (-3.0, 6.0), (66.0, -225.0)
    xy = rng.uniform([-15.0, -235.0], [75.0, 15.0], size=(170, 2))
    radii = rng.uniform(0.3, 1.2, size=170)
    boulders = [(float(x), float(y), float(r)) for (x, y), r in zip(xy, radii, strict=True)]
    boulders = [b for b in boulders if math.dist(b[:2], goal) > 6.0]
    # The boulder the robot is stuck against (the start's escape lets it out).
    boulders.append((start[0] + 1.6, start[1], 0.8))
    ring = [
        (goal[0] + 4.0 * math.cos(a), goal[1] + 4.0 * math.sin(a), 0.6)
        for a in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ]
    print("grid recovery path, 171 boulders, the navigator's boxes (answers the same)")
    for what, obstacles in (("a goal 230 m away", boulders), ("the goal shut in", boulders + ring)):
        fast = navigator_boxes(grid_path, start, goal, obstacles)
        plain = navigator_boxes(grid_path_plain, start, goal, obstacles)
        assert fast == plain, what
        t_fast = per_call(partial(navigator_boxes, grid_path, start, goal, obstacles), 1, batches)
        t_plain = per_call(
            partial(navigator_boxes, grid_path_plain, start, goal, obstacles), 1, batches
        )
        answer = f"{len(fast)} points" if isinstance(fast, list) else "no path"
        print(f"  {what} ({answer})")
        print(f"    grid_path                     {t_fast / 1e3:9.2f} ms")
        print(
            f"    grid_path_plain, no flood     {t_plain / 1e3:9.2f} ms   "
            f"{t_plain / t_fast:6.2f}x the kernel"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (CI)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    calls, batches = (200, 3) if args.quick else (2000, 7)
    gradient_benchmark(rng, calls, batches)
    sweep_benchmark(rng, calls, batches)
    grid_benchmark(rng, 3 if args.quick else 7)
    # The perception half of issue 12 (benchmarks/perception.py, beside this file): a
    # 2,000-point frame into boulders, and kiss-icp's drift against dead reckoning.
    import perception

    perception.frame_benchmark(rng, 5 if args.quick else 30)
    perception.drift_benchmark(600.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
