#!/usr/bin/env python3
"""How fast does the corridor planner find its ways over unknown ground?

Before clingo plans the way home (Experiment 4, docs/planners.md), the corridor planner needs the
shortest way between every two route points (start, goal, each corridor's entry and exit) round
the boulders the robot knows, keeping its clearance: a visibility graph over the route points
and a ring of eight waypoints round every boulder, and shortest paths over it. That was 99% of
corridor planning. Measured in one run, on generated instances of 25 to 200 boulders
(``atlantis plan generate corridor``):

(a) ``unknown_ground_distances``: the Rust kernel ``core_rs/nav/src/corridor_graph.rs``; each
    vertex's visibility from the boulders' angular shadows (binary search over the vertices
    sorted by direction, the exact test only where a shadow falls) and Dijkstra from the route
    points only, on the dense graph;
(b) the baseline, the plain way with NumPy: every vertex pair tested against every boulder,
    then Floyd-Warshall over the whole graph (cubic in the boulders).

Both give the same distances (checked here, and by tests/test_corridor_distances.py). Goal: 100
boulders in under 0.5 s, growth no worse than boulders^2 log boulders.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections.abc import Sequence

import numpy as np

from atlantis.deliberative.corridor_planner import (
    _MARGIN,
    _SIDES,
    generate_corridor_instance,
    route_points,
    unknown_ground_distances,
)
from atlantis.deliberative.corridors import CorridorInstance


def plain_unknown_ground_distances(instance: CorridorInstance) -> dict[tuple[str, str], float]:
    """The same ways, computed the plain way: all pairs against all boulders, Floyd-Warshall."""
    points = route_points(instance)
    boulders = instance.map.boulders
    n = len(points)
    vertices = np.array([p for _, p in points], dtype=np.float64).reshape(-1, 2)
    centres = np.array([(b.x, b.y) for b in boulders], dtype=np.float64).reshape(-1, 2)
    radii = np.array([b.radius for b in boulders], dtype=np.float64)
    needed = radii + instance.clearance
    if len(boulders):
        angles = 2.0 * math.pi * np.arange(_SIDES) / _SIDES
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        scale = (needed + _MARGIN) / math.cos(math.pi / _SIDES)
        rings = (centres[:, None, :] + scale[:, None, None] * ring[None, :, :]).reshape(-1, 2)
        gaps = np.linalg.norm(rings[:, None, :] - centres[None, :, :], axis=2)
        vertices = np.vstack([vertices, rings[(gaps >= needed[None, :]).all(axis=1)]])
    inside = np.linalg.norm(vertices[:, None, :] - centres[None, :, :], axis=2) < needed[None, :]
    count = len(vertices)
    weights = np.full((count, count), np.inf)
    for u in range(count):
        d = vertices - vertices[u]
        w = centres[None, :, :] - vertices[u]
        dd = np.einsum("qi,qi->q", d, d)[:, None]
        t = np.clip(np.einsum("qi,qbi->qb", d, w) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        gap = np.linalg.norm(w - t[:, :, None] * d[:, None, :], axis=2)
        required = np.where(inside[u][None, :] | inside, radii[None, :], needed[None, :])
        clear = (gap >= required).all(axis=1)
        weights[u] = np.where(clear, np.linalg.norm(d, axis=1), np.inf)
    np.fill_diagonal(weights, 0.0)
    weights = np.minimum(weights, weights.T)
    for k in range(count):
        weights = np.minimum(weights, weights[:, k, None] + weights[None, k, :])
    return {
        (points[i][0], points[j][0]): float(weights[i, j])
        for i in range(n)
        for j in range(n)
        if i != j and math.isfinite(weights[i, j])
    }


def best_of(repeat: int, run: object) -> float:
    """The fastest of ``repeat`` calls of ``run``, in seconds."""
    return timed(repeat, run)[0]


def timed(repeat: int, run: object) -> tuple[float, float]:
    """The fastest of ``repeat`` calls of ``run``: its wall seconds and the CPU seconds this
    process spent in it (on a machine others load, the wall time also counts their turns)."""
    assert callable(run)
    best = (math.inf, math.inf)
    for _ in range(repeat):
        began, cpu = time.perf_counter(), time.process_time()
        run()
        took = (time.perf_counter() - began, time.process_time() - cpu)
        best = min(best, took)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Measure and print the table; exit status 1 when the two ways disagree."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--corridors", type=int, default=6, help="corridors an instance (6)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N (3)")
    ap.add_argument(
        "--baseline-up-to", type=int, default=100, help="run (b) up to this many boulders (100)"
    )
    ap.add_argument("--quick", action="store_true", help="25 and 50 boulders, one repeat")
    args = ap.parse_args(argv)
    sizes, repeat = ([25, 50], 1) if args.quick else (args.sizes, args.repeat)
    print(
        f"{'boulders':>8} {'vertices':>8} {'(a) s':>9} {'(a) cpu s':>9} {'(b) s':>9} {'b/a':>7}"
        "  agree"
    )
    times: list[tuple[int, float]] = []
    ok = True
    for boulders in sizes:
        instance = generate_corridor_instance(seed=1, boulders=boulders, corridors=args.corridors)
        fast = unknown_ground_distances(instance)
        seconds, cpu = timed(repeat, lambda: unknown_ground_distances(instance))  # noqa: B023
        times.append((boulders, seconds))
        base, ratio, agree = "-", "-", "-"
        if boulders <= args.baseline_up_to:
            plain = plain_unknown_ground_distances(instance)
            base_s = best_of(1, lambda: plain_unknown_ground_distances(instance))  # noqa: B023
            base, ratio = f"{base_s:9.3f}", f"{base_s / seconds:6.1f}x"
            same = fast.keys() == plain.keys() and all(
                abs(fast[k] - plain[k]) <= 1e-9 for k in fast
            )
            agree = "yes" if same else "NO"
            ok &= same
        vertices = len(route_points(instance)) + _SIDES * boulders
        print(
            f"{boulders:>8} {vertices:>7}* {seconds:9.3f} {cpu:9.3f} {base:>9} {ratio:>7}  {agree}"
        )
    print("* before waypoints inside another boulder's clearance are dropped")
    for (b0, t0), (b1, t1) in itertools.pairwise(times):
        power = math.log(t1 / t0) / math.log(b1 / b0)
        print(f"growth {b0} -> {b1} boulders: x{t1 / t0:.2f} (as boulders^{power:.2f})")
    at_100 = dict(times).get(100)
    if at_100 is not None:
        verdict = "met" if at_100 < 0.5 else "NOT met"
        print(f"goal: 100 boulders under 0.5 s: {verdict} ({at_100:.3f} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
