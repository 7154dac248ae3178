#!/usr/bin/env python3
"""How fast is perception: a stereo frame into boulders, and how far does scan matching drift?

Two measurements, each beside a plain baseline in the same run:

(1) A 2,000-point stereo frame (250 columns x 8 rows over Robbie's 30 degrees, eight boulders
    in view, two phantoms), and one of Robbie's own 192-point frames, into boulders:
    ``BoulderMapper.add_frame`` and ``boulders()`` on a mapper that has seen forty frames of
    the scene (its state at its bound), with its clustering, wall cutting and circle fits in
    core_rs/nav (the default), against the same mapper on its NumPy reference kernels (the
    plain implementation: vectorised NumPy fits, a grid-cell flood fill), whose boulders must
    agree to 1e-6 m. For scale, a plain numpy pass over the frame alone is printed too: grid
    clusters and an algebraic (Kasa) circle per cluster, no belief, no rescans, no ray fit
    (less work, so not a baseline). Goal: <= 5 ms a frame.
(2) kiss-icp drift against dead reckoning: robbie_scanner with a misaligned wheel (10 degrees
    per metre at most) drives 20 m through a yard of boulders and walls; the distance of each
    estimate from the true pose at the end (the simulator's world face, read by the benchmark
    alone), and kiss-icp's time per scan.

(3) Fitted boulders against the truth (the world face, read by the benchmark alone): the
    radius error, and how far the true boulder's side facing the robot reaches beyond the fitted
    circle, alone and grown by its margin (``BoulderMapper.margins``): over random boulders
    seen by Robbie's stereo model (always), and over every boulder vision posts in
    robbie/navigate runs (``--truth 1-4``, the seeds; ``--until`` seconds each), the true
    obstacle put into the robot's believed frame through its odometry error.

Printed: ms per frame (the median of repeated batches; for the mapper also its CPU time, which
other processes on a shared machine stretch less than the wall time), metres of drift.
``--quick`` runs fewer repetitions (for CI).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from atlantis import alfa, sim
from atlantis.deliberative.vision import BoulderMapper, grid_clusters
from atlantis.navigation.odometry import SCAN_POSE, ScanMatchedFace, ScanOdometryConfig
from atlantis.resources import data_root

FOV = math.radians(30.0)
SCENE = [
    (8.0, -1.5, 0.6),
    (9.5, 1.2, 0.5),
    (11.0, -0.2, 0.8),
    (12.5, 2.6, 0.7),
    (13.0, -2.8, 0.9),
    (15.0, 0.9, 0.6),
    (16.5, -1.3, 1.0),
    (18.0, 3.5, 0.8),
]


def stereo_frame(
    pose: tuple[float, float, float], rng: np.random.Generator, columns: int, rows: int
) -> np.ndarray:
    """A frame as the simulator's stereo model makes one: a ray a column, ``rows`` points up
    the nearest boulder it meets, 5 % range noise per metre, and two phantoms."""
    x, y, h = pose
    a = -FOV / 2 + FOV * (np.arange(columns) + 0.5) / columns
    ux, uy = np.cos(h + a), np.sin(h + a)
    best = np.full(columns, np.inf)
    for cx, cy, r in SCENE:
        dx, dy = cx - x, cy - y
        along = dx * ux + dy * uy
        off2 = dx * dx + dy * dy - along * along
        hit = (along > 0) & (off2 < r * r)
        best = np.where(hit, np.minimum(best, along - np.sqrt(np.maximum(r * r - off2, 0))), best)
    seen = np.isfinite(best)
    rho = np.repeat(best[seen], rows)
    ang = np.repeat(a[seen], rows)
    rho = rho + rng.normal(0.0, 0.05 * rho)
    pts = np.column_stack([rho * np.cos(ang), rho * np.sin(ang), np.full(len(rho), 0.5)])
    ghosts = np.column_stack(
        [rng.uniform(2.0, 20.0, 2), rng.uniform(-2.0, 2.0, 2), np.full(2, 0.5)]
    )
    return np.vstack([pts, ghosts])


def plain_numpy(points: np.ndarray, pose: tuple[float, float, float]) -> list[tuple[float, ...]]:
    """The baseline: the frame's points alone, grid clusters, a Kasa circle each."""
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    xy = np.column_stack(
        [x + c * points[:, 0] - s * points[:, 1], y + s * points[:, 0] + c * points[:, 1]]
    )
    out: list[tuple[float, ...]] = []
    for members in grid_clusters(xy, 0.4):
        if len(members) < 10:
            continue
        p = xy[members]
        m = p.mean(axis=0)
        q = p - m
        a = np.column_stack([q[:, 0], q[:, 1], np.ones(len(q))])
        sol, *_ = np.linalg.lstsq(a, -(q[:, 0] ** 2 + q[:, 1] ** 2), rcond=None)
        cx, cy = -sol[0] / 2, -sol[1] / 2
        out.append((cx + m[0], cy + m[1], math.sqrt(max(cx * cx + cy * cy - sol[2], 0.0))))
    return out


def frame_benchmark(
    rng: np.random.Generator, batches: int, columns: int = 250, rows: int = 8
) -> tuple[float, float]:
    """(1): ms per frame of columns x rows points: the mapper on core_rs/nav's kernels against
    the same mapper on its NumPy reference kernels (the same answers, checked), and the plain
    pass over the frame alone."""
    warm = 40
    poses = [(0.05 * k, 0.0, 0.0) for k in range(warm + batches)]
    fast, reference = BoulderMapper(kernel="rust"), BoulderMapper(kernel="numpy")
    for pose in poses[:warm]:
        frame = stereo_frame(pose, rng, columns, rows)
        for m in (fast, reference):
            m.add_frame(frame, pose, 0.0)
            m.boulders()
    frames = [(stereo_frame(p, rng, columns, rows), p) for p in poses[warm:]]
    points = len(frames[0][0])
    mapped, numpy_mapped, plain, cpu = [], [], [], []
    found: list[tuple[str, float, float, float]] = []
    for frame, pose in frames:
        # In turns, so that a passing load weighs on all three alike.
        began, cpu_began = time.perf_counter(), time.process_time()
        fast.add_frame(frame, pose, 0.0)
        found = [(b.name, b.x, b.y, b.radius) for b in fast.boulders()]
        mapped.append((time.perf_counter() - began) * 1e3)
        cpu.append((time.process_time() - cpu_began) * 1e3)
        began = time.perf_counter()
        reference.add_frame(frame, pose, 0.0)
        expected = [(b.name, b.x, b.y, b.radius) for b in reference.boulders()]
        numpy_mapped.append((time.perf_counter() - began) * 1e3)
        began = time.perf_counter()
        plain_numpy(frame, pose)
        plain.append((time.perf_counter() - began) * 1e3)
        assert [f[0] for f in found] == [e[0] for e in expected]
        assert np.allclose([f[1:] for f in found], [e[1:] for e in expected], rtol=0, atol=1e-6)
    t_map, t_ref = statistics.median(mapped), statistics.median(numpy_mapped)
    t_plain = statistics.median(plain)
    print(
        f"a {points}-point frame into boulders ({len(found)} found, {fast.points} points kept;"
        " the two mappers agree to 1e-6 m)"
    )
    print(
        f"  BoulderMapper, core_rs/nav kernels {t_map:8.2f} ms   (goal <= 5 ms; CPU time"
        f" {statistics.median(cpu):.2f} ms, which a load on the machine stretches less)"
    )
    print(
        f"  BoulderMapper, NumPy kernels       {t_ref:8.2f} ms   {t_ref / t_map:6.1f}x the kernels"
    )
    print(
        f"  plain numpy, the frame alone       {t_plain:8.2f} ms   (less work: no belief,"
        " rescans or ray fit)"
    )
    return t_map, t_ref


YARD = """[world]
name = "yard"
bounds = [-20.0, -20.0, 40.0, 20.0]
[[circle]]
center = [5.0, 6.0]
radius = 1.0
[[circle]]
center = [12.0, -5.0]
radius = 0.8
[[circle]]
center = [20.0, 4.0]
radius = 1.2
[[wall]]
from = [-5.0, 10.0]
to = [30.0, 12.0]
[[polygon]]
points = [[25.0, -10.0], [28.0, -10.0], [28.0, -6.0]]
"""


def drift_benchmark(seconds: float) -> None:
    """(2): the distance from the truth at the end, scan matching against dead reckoning."""
    data = Path(data_root())
    text = (data / "robots/robbie_scanner/robot.toml").read_text()
    text = text.replace(
        "acceleration = 0.02 ", "misalignment_deg_per_m = 10.0\nacceleration = 0.02 "
    )
    run = sim.Simulation(
        sim.world_from_toml(YARD),
        sim.robot_from_toml(text, "robbie_scanner+misaligned.toml"),
        alfa.compile_file(data / "robots/robbie/alfa/drive.alfa"),
        seed=1,
        start=(0.0, 0.0, 0.0),
    )
    face = ScanMatchedFace(run.robot, (0.0, 0.0, 0.0), ScanOdometryConfig(scan_period=2.0))
    spent = 0.0
    steps = round(seconds / 2.0)
    for k in range(1, steps + 1):
        face.set_parameter("goal-heading", 0.3 * math.sin(k / 40))
        run.advance(2.0 * k)
        began = time.perf_counter()
        estimate = [face.sensor(n) for n in SCAN_POSE]
        spent += time.perf_counter() - began
    tx, ty, _ = run.world.pose()
    wheels = math.dist((tx, ty), (face.sensor("_odo_x"), face.sensor("_odo_y")))
    scanned = math.dist((tx, ty), estimate[:2])
    travelled = math.hypot(tx, ty)
    print(f"drift over {travelled:.1f} m, misaligned wheel (10 deg/m at most)")
    print(f"  kiss-icp scan matching   {scanned:6.3f} m   ({spent / steps * 1e3:.1f} ms a scan)")
    print(f"  dead reckoning           {wheels:6.3f} m   {wheels / scanned:6.1f}x the drift")


def synthetic_truth(trials: int, seed: int) -> None:
    """(3), random boulders: four frames each from moving viewpoints, the head up to 12.6
    degrees off the boulder (so often cut by the view's edge), 48 columns of 4 points."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(trials):
        r = rng.uniform(0.2, 1.5)
        distance, bearing = rng.uniform(4.0, 14.0), rng.uniform(-math.pi, math.pi)
        truth = (distance * math.cos(bearing), distance * math.sin(bearing), r)
        step = rng.uniform(-0.6, 0.6, 2)
        mapper = BoulderMapper()
        for k in range(4):
            x, y = k * step[0], k * step[1]
            h = math.atan2(truth[1] - y, truth[0] - x) + rng.uniform(-0.22, 0.22)
            frame = one_boulder_frame((x, y, h), truth, rng)
            mapper.add_frame(frame, (x, y, h), 0.0)
            found = mapper.boulders()
            if found:
                b = min(found, key=lambda b: math.hypot(b.x - truth[0], b.y - truth[1]))
                outside = _near_side_outside(_circle_outline(truth), (x, y), (b.x, b.y, b.radius))
                rows.append((b.radius - r, outside, mapper.margins()[b.name]))
    _truth_report(f"{len(rows)} frames of {trials} random boulders", np.array(rows))


def one_boulder_frame(
    pose: tuple[float, float, float], boulder: tuple[float, float, float], rng: np.random.Generator
) -> np.ndarray:
    """One boulder as core_rs/sim's stereo model sees it: 48 columns, 4 points up each, 5 %
    range noise per metre, myopia 4 % per metre, 2-20 m."""
    x, y, h = pose
    cx, cy, r = boulder
    a = -FOV / 2 + FOV * (np.arange(48) + 0.5) / 48
    ux, uy = np.cos(h + a), np.sin(h + a)
    along = (cx - x) * ux + (cy - y) * uy
    off2 = (cx - x) ** 2 + (cy - y) ** 2 - along**2
    best = np.where(
        (along > 0) & (off2 < r * r), along - np.sqrt(np.maximum(r * r - off2, 0)), np.inf
    )
    seen = np.isfinite(best) & (best >= 2.0) & (best <= 20.0)
    true = np.repeat(best[seen], 4)
    angle = np.repeat(a[seen], 4)
    rho = true + rng.normal(0.0, 0.05 * true)
    kept = rng.random(len(rho)) >= np.minimum(0.04 * true, 1.0)
    rho, angle = rho[kept], angle[kept]
    return np.column_stack([rho * np.cos(angle), rho * np.sin(angle), np.full(len(rho), 0.5)])


def _circle_outline(c: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    normals = np.column_stack([np.cos(a), np.sin(a)])
    return np.asarray(c[:2]) + c[2] * normals, normals


def _polygon_outline(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    area = np.sum(
        vertices[:, 0] * np.roll(vertices[:, 1], -1) - np.roll(vertices[:, 0], -1) * vertices[:, 1]
    )
    points, normals = [], []
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        k = max(int(math.dist(a, b) / 0.02), 1)
        t = (np.arange(k) + 0.5) / k
        points.append(a + t[:, None] * (b - a))
        e = b - a
        normals.append(np.tile(np.array([e[1], -e[0]]) * (1.0 if area > 0 else -1.0), (k, 1)))
    return np.vstack(points), np.vstack(normals)


def _near_side_outside(
    outline: tuple[np.ndarray, np.ndarray],
    robot: tuple[float, float],
    circle: tuple[float, float, float],
) -> float:
    """How far (m) the part of ``outline`` facing ``robot`` reaches beyond ``circle``."""
    points, normals = outline
    facing = np.einsum("ij,ij->i", normals, np.asarray(robot) - points) > 0
    near = points[facing] if facing.any() else points
    return float((np.hypot(near[:, 0] - circle[0], near[:, 1] - circle[1]) - circle[2]).max())


def _near_side_held(
    outline: tuple[np.ndarray, np.ndarray],
    robot: tuple[float, float],
    circles: list[tuple[float, float, float]],
) -> bool:
    """Whether every point of the part of ``outline`` facing ``robot`` lies in some circle."""
    points, normals = outline
    facing = np.einsum("ij,ij->i", normals, np.asarray(robot) - points) > 0
    near = points[facing] if facing.any() else points
    inside = np.zeros(len(near), dtype=bool)
    for cx, cy, r in circles:
        inside |= np.hypot(near[:, 0] - cx, near[:, 1] - cy) <= r
    return bool(inside.all())


def _truth_report(what: str, rows: np.ndarray) -> None:
    def pct(a: np.ndarray) -> str:
        return " ".join(f"{v:+.2f}" for v in np.percentile(a, [5, 25, 50, 75, 95]))

    radius, outside, margin = rows[:, 0], rows[:, 1], rows[:, 2]
    print(what)
    if np.isfinite(radius).any():
        r = radius[np.isfinite(radius)]
        print(f"  radius - true radius (m): mean {r.mean():+.3f}; 5/25/50/75/95 %: {pct(r)}")
    print(f"  true near side beyond the circle (m): 5/25/50/75/95 %: {pct(outside)}")
    print(
        f"  near side inside: the circle alone {np.mean(outside <= 0):6.1%}, grown by its"
        f" margin {np.mean(outside <= margin):6.1%} (margin mean {margin.mean():.2f} m, median"
        f" {np.median(margin):.2f} m)"
    )
    if rows.shape[1] < 6:
        return
    polygon, together, several = rows[:, 3] > 0, rows[:, 4] > 0, rows[:, 5] > 0
    held = outside <= margin
    for kind, of in (("round boulders", ~polygon), ("polygons", polygon)):
        if of.any():
            print(
                f"  {kind}: {int(of.sum())} posts, held {np.mean(held[of]):6.1%} by the"
                f" boulder's own circle and margin, {np.mean(together[of]):6.1%} by all the"
                f" boulders on the obstacle together ({np.mean(several[of]):.0%} of posts had"
                f" several); margin mean {margin[of].mean():.2f} m"
            )
            alone = of & ~several
            if alone.any():
                print(
                    f"    alone on their obstacle: {int(alone.sum())} posts, held"
                    f" {np.mean(held[alone]):6.1%}, margin mean {margin[alone].mean():.2f} m,"
                    f" median {np.median(margin[alone]):.2f} m"
                )


def mission_truth(seeds: range, until: float) -> None:
    """(3), in robbie/navigate: every boulder post against the true circle or small polygon
    (at most 3 m across: larger ones are cut into wall pieces) nearest its centre. A post
    nearest a larger polygon or a martian (a 0.5 m ball the cameras see too, moving) is not
    judged: against the small obstacle beside it, it would count as a miss that is not one."""
    from atlantis.missions import run_mission

    rows = []
    for seed in seeds:
        track: list[tuple[float, ...]] = []
        martians: list[np.ndarray] = []

        def record(
            run: object,
            track: list[tuple[float, ...]] = track,
            martians: list[np.ndarray] = martians,
        ) -> None:
            sim = run.assembly.simulation  # type: ignore[attr-defined]
            face = sim.robot
            believed = (face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading"))
            track.append((sim.time, *sim.world.pose(), *believed))
            martians.append(np.asarray(sim.world.martians(), dtype=float)[:, :2].copy())

        run = run_mission("robbie/navigate", seed=seed, until=until, on_cycle=record)
        spec = tomllib.loads(
            (
                Path(data_root()) / "sim/worlds" / f"{run.mission.spec.mission.world}.toml"
            ).read_text()
        )
        obstacles: list[
            tuple[tuple[float, float, float] | None, tuple[np.ndarray, np.ndarray]]
        ] = []
        for c in spec.get("circle", []):
            circle = (*c["center"], c["radius"])
            obstacles.append((circle, _circle_outline(circle)))
        # The larger polygons' outlines: matched, never judged.
        large: list[np.ndarray] = []
        for p in spec.get("polygon", []):
            v = np.asarray(p["points"], dtype=float)
            if np.ptp(v, axis=0).max() <= 3.0:
                obstacles.append((None, _polygon_outline(v)))
            else:
                large.append(_polygon_outline(v)[0])
        poses = np.array(track)
        # What the fact base holds after each of vision's posts: the first replaces every
        # boulder, later ones retract some by name and post the new or moved ones.
        believed: dict[str, tuple[float, float, float]] = {}
        margins: dict[str, float] = {}
        for e in run.events:
            if e["event"] != "process-result" or e.get("process") != "vision":
                continue
            asserts = [str(f) for f in e.get("asserts", [])]
            touched = False
            for pattern in (str(r).strip("()").split() for r in e.get("retracts", [])):
                stores: dict[str, dict[str, Any]] = {"boulder": believed, "boulder-margin": margins}
                store = stores.get(pattern[0])
                if store is None:
                    continue
                touched = True
                if pattern[1].startswith("?"):
                    store.clear()
                else:
                    store.pop(pattern[1], None)
            for f in asserts:
                words = f.strip("()").split()
                if words[0] == "boulder":
                    believed[words[1]] = (float(words[2]), float(words[3]), float(words[4]))
                    touched = True
                elif words[0] == "boulder-margin":
                    margins[words[1]] = float(words[2])
            if not touched:
                continue  # a post of where the cameras looked
            k = min(int(np.searchsorted(poses[:, 0], e["time"])), len(poses) - 1)
            tx, ty, th, bx, by, bh = poses[k, 1:]
            posted = []
            for name in sorted(believed):
                x, y, r = believed[name]
                # From the believed frame into the world through the odometry's error.
                lx = math.cos(bh) * (x - bx) + math.sin(bh) * (y - by)
                ly = -math.sin(bh) * (x - bx) + math.cos(bh) * (y - by)
                x = tx + math.cos(th) * lx - math.sin(th) * ly
                y = ty + math.sin(th) * lx + math.cos(th) * ly
                gaps = [float(np.hypot(*(o[1][0] - (x, y)).T).min()) for o in obstacles]
                j = int(np.argmin(gaps))
                if gaps[j] > r + 1.0:
                    continue  # a phantom or a piece of a wall
                others = [float(np.hypot(*(o - (x, y)).T).min()) for o in large]
                others += (np.hypot(*(martians[k] - (x, y)).T) - 0.5).tolist()
                if others and min(others) < gaps[j]:
                    continue  # a larger polygon's or a martian's
                posted.append((j, x, y, r, margins.get(name, 0.0)))
            for j, x, y, r, margin in posted:
                fitted, outline = obstacles[j]
                error = r - fitted[2] if fitted is not None else math.nan
                outside = _near_side_outside(outline, (tx, ty), (x, y, r))
                # A wall's pieces, or boulders merged and cut, stand together for one obstacle:
                # whether the circles grown by their margins hold its near side between them.
                mates = [(mx, my, mr + mm) for mj, mx, my, mr, mm in posted if mj == j]
                together = _near_side_held(outline, (tx, ty), mates)
                rows.append((error, outside, margin, fitted is None, together, len(mates) > 1))
    _truth_report(
        f"{len(rows)} boulder posts in robbie/navigate,"
        f" seeds {seeds.start}-{seeds.stop - 1}, to {until:.0f} s",
        np.array(rows),
    )


def record_frames(mission: str, seed: int, until: float, path: Path) -> None:
    """Run ``mission`` to ``until`` and keep every frame its vision process took (points,
    pose, time, pan) in ``path`` (.npz), with the vision mapper's parameters, for ``--long``
    to replay: the mission takes minutes, its replay a fraction of that."""
    import dataclasses
    import json

    from atlantis.deliberative import vision
    from atlantis.missions import run_mission

    frames: list[vision.Frame] = []
    params: dict[str, object] = {}
    plain = vision.vision_process

    def recording(source: vision.FrameSource, **kwargs: object) -> object:
        mapper = kwargs.get("mapper")
        if isinstance(mapper, BoulderMapper):
            params.update(
                (f.name, getattr(mapper, f.name))
                for f in dataclasses.fields(mapper)
                if not f.name.startswith("_")
            )

        def tap() -> vision.Frame | None:
            frame = source()
            if frame is not None:
                frames.append(frame)
            return frame

        return plain(tap, **kwargs)  # type: ignore[arg-type]

    vision.vision_process = recording  # type: ignore[assignment]
    try:
        run_mission(mission, seed=seed, until=until)
    finally:
        vision.vision_process = plain
    sizes = np.array([len(f.points) for f in frames], dtype=np.int64)
    np.savez_compressed(
        path,
        points=np.concatenate([f.points.reshape(-1, 3) for f in frames]),
        sizes=sizes,
        poses=np.array([f.pose for f in frames], dtype=np.float64).reshape(-1, 3),
        times=np.array([f.time for f in frames], dtype=np.float64),
        pans=np.array([np.nan if f.pan is None else f.pan for f in frames], dtype=np.float64),
        params=np.array(json.dumps(params)),
    )
    print(f"recorded {len(frames)} frames ({int(sizes.sum())} points) of {mission} seed {seed}")


def _vision_of(tree: Path) -> object:
    """Another checkout's vision module (``tree``: its ``atlantis_py``), loaded beside this
    one's on the same Rust core, for a before/after measured in one process."""
    import importlib.util

    source = tree / "atlantis" / "deliberative" / "vision.py"
    if not source.is_file():
        raise SystemExit(f"--baseline {tree}: no {source} (give a checkout's atlantis_py)")
    spec = importlib.util.spec_from_file_location("atlantis.deliberative._baseline_vision", source)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def long_benchmark(
    path: Path, repeats: int = 3, hour: float = 3600.0, baseline: Path | None = None
) -> None:
    """(4) A long run's frames replayed through the vision process's steps (``add_frame``,
    ``boulders``, ``margins`` and the :class:`ChangePoster`): CPU ms a frame by hour of
    simulated time (each frame's least over ``repeats`` replays, which a shared machine's load
    stretches least), with the map's size, on the mapper as the run had it and, beside it,
    with nothing shelved (``shelve=False``: every frame works on the whole map). Bounded
    means the last hour costs about what the first does, though the map has grown. The two
    must post the same facts, and do (checked). With ``baseline`` (another checkout's
    ``atlantis_py``), its mapper too, replayed in turn with this one's, its posts checked the
    same."""
    import json

    from atlantis.deliberative import vision

    data = np.load(path)
    params = json.loads(str(data["params"]))
    bounds = np.concatenate([[0], np.cumsum(data["sizes"])])
    points, poses, times, pans = data["points"], data["poses"], data["times"], data["pans"]
    hours = (times // hour).astype(int)

    Posted = tuple[tuple[str, ...], tuple[str, ...]]
    Run = tuple[np.ndarray, list[tuple[int, int, int]], list[Posted]]

    def replay(ways: list[tuple[object, bool, Any]]) -> dict[object, Run]:
        """Every way (its key, whether it shelves, its vision module) through the frames in
        step, frame by frame, in a turn that rotates: a change of the machine's load falls
        on all of them alike."""
        steps = [
            (way, module.BoulderMapper(**{**params, "shelve": shelve}), module.ChangePoster())
            for way, shelve, module in ways
        ]
        out: dict[object, Run] = {way: (np.empty(len(times)), [], []) for way, _, _ in ways}
        for k in range(len(times)):
            pts = points[bounds[k] : bounds[k + 1]]
            pan = None if math.isnan(pans[k]) else float(pans[k])
            turn = k % len(steps)
            for way, mapper, post in steps[turn:] + steps[:turn]:
                spent, sizes, posts = out[way]
                began = time.process_time()
                mapper.add_frame(pts, tuple(poses[k]), pan)
                posted = post(mapper.boulders(), mapper.margins())
                spent[k] = (time.process_time() - began) * 1e3
                posts.append(posted)
                sizes.append((len(mapper.margins()), mapper.points, mapper.points - mapper.shelved))
        return out

    ways: list[tuple[object, bool, Any]] = [(True, True, vision), (False, False, vision)]
    if baseline is not None:
        ways.append(("baseline", True, _vision_of(baseline)))
    runs: dict[object, Run] = {}
    for _ in range(repeats):
        for way, (spent, sizes, posts) in replay(ways).items():
            if way in runs:
                spent = np.minimum(runs[way][0], spent)
            runs[way] = (spent, sizes, posts)
    assert runs[True][2] == runs[False][2], "shelving changed what vision posts"
    if baseline is not None:
        assert runs["baseline"][2] == runs[True][2], "the baseline posts otherwise"
    print(
        f"a long run's {len(times)} frames replayed ({path.name}; the same"
        f" {sum(len(a) + len(r) for a, r in runs[True][2])} facts and retracts posted"
        f" either way): CPU ms a frame by hour, each frame's least of {repeats} replays"
    )
    print(
        "  hour  frames  shelved: mean  median   whole map: mean  median"
        "   boulders  points kept  in the arrays (hour's end)"
    )
    ratio: dict[object, list[np.ndarray]] = {}
    for shelve in (True, False):
        per = [runs[shelve][0][hours == h] for h in range(hours.max() + 1)]
        ratio[shelve] = per
    for h in range(hours.max() + 1):
        a, b = ratio[True][h], ratio[False][h]
        if not len(a):
            continue
        last = int(np.flatnonzero(hours == h)[-1])
        n_boulders, kept, active = runs[True][1][last]
        print(
            f"  {h:4d}  {len(a):6d}  {a.mean():13.2f}  {np.median(a):6.2f}"
            f"  {b.mean():16.2f}  {np.median(b):6.2f}   {n_boulders:8d}  {kept:11d}  {active:13d}"
        )
    if baseline is not None:
        ratio["baseline"] = [runs["baseline"][0][hours == h] for h in range(hours.max() + 1)]
        print(f"  the baseline ({baseline}), shelved, mean by hour:")
        print("  " + "  ".join(f"{p.mean():.2f}" for p in ratio["baseline"] if len(p)))
    whats: list[tuple[object, str]] = [(True, "shelved"), (False, "whole map")]
    if baseline is not None:
        whats.append(("baseline", "baseline"))
    for way, what in whats:
        per = [p for p in ratio[way] if len(p)]
        print(
            f"  {what:9s}: last hour / first hour {per[-1].mean() / per[0].mean():.2f}x mean,"
            f" {np.median(per[-1]) / np.median(per[0]):.2f}x median;"
            f" all frames {runs[way][0].sum() / 1e3:.2f} s CPU"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (CI)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--truth", metavar="A-B", help="also compare with the truth over robbie/navigate seeds A-B"
    )
    parser.add_argument("--until", type=float, default=1500.0, help="seconds of each --truth run")
    parser.add_argument(
        "--long",
        metavar="FRAMES.npz",
        type=Path,
        help="only replay a long run's recorded frames (recorded first when the file is missing)",
    )
    parser.add_argument(
        "--record",
        metavar="MISSION:SEED:UNTIL",
        default="robbie/rocks_and_martians:2:28800",
        help="what --long records when its file is missing (default %(default)s)",
    )
    parser.add_argument(
        "--baseline",
        metavar="ATLANTIS_PY",
        type=Path,
        help="with --long, also replay another checkout's mapper (its atlantis_py directory)",
    )
    args = parser.parse_args(argv)
    if args.long is not None:
        if not args.long.exists():
            mission, seed, until = args.record.rsplit(":", 2)
            record_frames(mission, int(seed), float(until), args.long)
        long_benchmark(args.long, baseline=args.baseline)
        return 0
    rng = np.random.default_rng(args.seed)
    synthetic_truth(60 if args.quick else 300, args.seed)
    if args.truth:
        first, _, last = args.truth.partition("-")
        mission_truth(range(int(first), int(last or first) + 1), args.until)
    frame_benchmark(rng, 5 if args.quick else 30)
    frame_benchmark(rng, 5 if args.quick else 30, columns=48, rows=4)  # Robbie's own frames
    drift_benchmark(600.0)  # a shorter drive shows kiss-icp's start-up error, not its drift
    return 0


if __name__ == "__main__":
    sys.exit(main())
