"""Scan-matching odometry (kiss-icp, atlantis.navigation.odometry) on robbie_scanner's simulated
scans: over the same drive it stays nearer the truth than dead reckoning with a misaligned
wheel. The odometry reads only the robot face; the test alone reads the world face, to judge.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from atlantis import alfa, sim
from atlantis.navigation.errors import NavigationError
from atlantis.navigation.odometry import (
    SCAN_POSE,
    ScanMatchedFace,
    ScanOdometry,
    ScanOdometryConfig,
    scan_points,
)
from atlantis.resources import data_root

DATA = Path(data_root())

# A yard with things to match against (boulders, a wall, a polygon, the bounds' walls): the
# one benchmarks/perception.py drives through, so the test and the benchmark judge one drive.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from perception import YARD  # noqa: E402


def misaligned_scanner(degrees_per_metre: float = 10.0) -> sim.RobotSpec:
    """robbie_scanner with a misaligned wheel (Toto's 10 degrees per metre at most, 5.2)."""
    text = (DATA / "robots/robbie_scanner/robot.toml").read_text()
    anchor = "acceleration = 0.02 "
    assert anchor in text
    text = text.replace(anchor, f"misalignment_deg_per_m = {degrees_per_metre}\n{anchor}", 1)
    return sim.robot_from_toml(text, "robbie_scanner+misaligned.toml")


def drive(seconds: float, seed: int = 1) -> tuple[float, float, tuple[float, float, float]]:
    """Drive a gentle S through the yard, a scan every 2 s; the errors (m) of dead reckoning
    and of the scan-matched pose at the end, and the scan-matched pose."""
    run = sim.Simulation(
        sim.world_from_toml(YARD),
        misaligned_scanner(),
        alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa"),
        seed=seed,
        start=(0.0, 0.0, 0.0),
    )
    face = ScanMatchedFace(run.robot, (0.0, 0.0, 0.0), ScanOdometryConfig(scan_period=2.0))
    for k in range(1, round(seconds / 2.0) + 1):
        face.set_parameter("goal-heading", 0.3 * math.sin(k / 40))
        run.advance(2.0 * k)
        estimate = tuple(face.sensor(n) for n in SCAN_POSE)
    tx, ty, _ = run.world.pose()  # the judge's eye only
    wheels = math.dist((tx, ty), (face.sensor("_odo_x"), face.sensor("_odo_y")))
    scanned = math.dist((tx, ty), estimate[:2])
    x, y, h = estimate
    return wheels, scanned, (x, y, h)


def test_scan_matching_stays_nearer_the_truth_than_dead_reckoning() -> None:
    wheels, scanned, pose = drive(600.0)  # 20 m at 2 m a minute
    assert pose[0] > 15.0, "it went somewhere"
    assert wheels > 0.3, "the misaligned wheel bends dead reckoning"
    assert scanned < wheels / 2
    assert scanned < 0.3


def test_the_same_scans_give_the_same_pose_bit_for_bit() -> None:
    assert drive(60.0) == drive(60.0)


def test_a_scan_is_lifted_to_the_plane_in_the_robot_frame() -> None:
    config = ScanOdometryConfig(mount_x=1.4, max_range=30.0, min_range=0.5)
    ranges = np.array([2.0, 30.0, 0.2, 5.0, np.nan])
    angles = np.array([0.0, 0.5, 1.0, math.pi / 2, 0.0])
    pts = scan_points(ranges, angles, config)
    # No echo (the scanner's range), too near, and not a number are left out.
    assert pts.shape == (2, 3)
    assert np.allclose(pts[0], [3.4, 0.0, 0.0])
    assert np.allclose(pts[1], [1.4, 5.0, 0.0])
    with pytest.raises(NavigationError) as err:
        scan_points(ranges, angles[:2], config)
    assert err.value.code == "bad_scan"


def test_a_start_pose_is_where_the_estimate_begins() -> None:
    odometry = ScanOdometry((3.0, -2.0, math.pi / 2))
    ring = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    square = np.minimum(
        8.0 / np.maximum(np.abs(np.cos(ring)), 1e-9), 8.0 / np.maximum(np.abs(np.sin(ring)), 1e-9)
    )
    # The same scan twice: the robot has not moved, so the pose is the start's.
    for _ in range(2):
        x, y, h = odometry.update(square, ring)
    assert math.dist((x, y), (3.0, -2.0)) < 1e-6 and abs(h - math.pi / 2) < 1e-6


def test_a_robot_without_a_scanner_is_refused() -> None:
    run = sim.Simulation(
        sim.world_from_toml(YARD),
        sim.load_robot(DATA / "robots/robbie/robot.toml"),
        alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa"),
    )
    with pytest.raises(NavigationError) as err:
        ScanMatchedFace(run.robot, (0.0, 0.0, 0.0))
    assert err.value.code == "no_scanner"
