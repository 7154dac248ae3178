"""Scan-matching odometry (kiss-icp) on a 2-D range scanner: the pose estimate the navigator
can use instead of dead reckoning, which a misaligned wheel bends (5.2's Toto; our
``robbie_scanner``).

kiss-icp registers 3-D point clouds against a local voxel map. A scan is lifted to points in
the robot frame with z = 0 (the scanner's mounting offset applied, so the estimated pose is the
robot's, not the scanner's), the pose is read back as x, y and yaw, and it starts from the
pose the robot is told it starts at. The registration runs on one thread, so the same scans
give the same poses, bit for bit.

:class:`ScanMatchedFace` puts the estimate where the navigator reads poses, as three sensor
interfaces of a robot face (``_scan_x``, ``_scan_y``, ``_scan_heading``) that scan when asked
and the robot's clock has moved on by a scan period; :func:`scan_navigator_builder` is the
navigator's builder on such a face. Nothing here reads the world face.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from atlantis.navigation.errors import refusal

__all__ = [
    "ScanMatchedFace",
    "ScanOdometry",
    "ScanOdometryConfig",
    "scan_navigator_builder",
    "scan_points",
]

Pose = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]

#: The sensor interfaces :class:`ScanMatchedFace` adds: the scan-matched x, y and heading.
SCAN_POSE = ("_scan_x", "_scan_y", "_scan_heading")


@dataclass(frozen=True)
class ScanOdometryConfig:
    """The scanner and kiss-icp's settings for it. The defaults are ``robbie_scanner``'s
    (robots/robbie_scanner/robot.toml: mounted 1.4 m ahead of the centre, 30 m range)."""

    mount_x: float = 1.4
    mount_y: float = 0.0
    max_range: float = 30.0
    min_range: float = 0.5
    # A tenth of kiss-icp's default of max_range / 100: a 2-D scan has one ring of points, so
    # the map needs finer voxels than a 3-D lidar's to hold enough of them.
    voxel_size: float = 0.15
    max_points_per_voxel: int = 20
    initial_threshold: float = 0.5
    min_motion: float = 0.01
    iterations: int = 500
    convergence: float = 1e-4
    scan_period: float = 2.0
    # Dead reckoning's pose, the registration's starting guess (None: constant velocity).
    guess_sensors: tuple[str, str, str] | None = ("_odo_x", "_odo_y", "_odo_heading")


def scan_points(
    ranges: npt.ArrayLike, angles: npt.ArrayLike, config: ScanOdometryConfig
) -> FloatArray:
    """A scan as kiss-icp's points: (n, 3) in the robot frame with z = 0, returns at or past
    the scanner's range (no echo) and nearer than ``min_range`` left out."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    if r.shape != a.shape:
        raise refusal(
            f"a scan needs as many angles as ranges, not {a.shape} and {r.shape}", "bad_scan"
        )
    keep = np.isfinite(r) & (r >= config.min_range) & (r < config.max_range - 1e-6)
    r, a = r[keep], a[keep]
    return np.column_stack(
        [config.mount_x + r * np.cos(a), config.mount_y + r * np.sin(a), np.zeros(len(r))]
    )


class ScanOdometry:
    """kiss-icp on a 2-D scanner: :meth:`update` with each scan returns the robot's pose."""

    def __init__(self, start: Pose, config: ScanOdometryConfig | None = None) -> None:
        # kiss-icp ships no stubs.
        from kiss_icp.config import KISSConfig  # type: ignore[import-untyped]
        from kiss_icp.kiss_icp import KissICP  # type: ignore[import-untyped]

        self.config = c = config or ScanOdometryConfig()
        settings = KISSConfig()
        settings.data.max_range = c.max_range
        settings.data.min_range = c.min_range
        settings.data.deskew = False  # a scan is one instant here; there are no timestamps
        settings.mapping.voxel_size = c.voxel_size
        settings.mapping.max_points_per_voxel = c.max_points_per_voxel
        settings.adaptive_threshold.initial_threshold = c.initial_threshold
        settings.adaptive_threshold.min_motion_th = c.min_motion
        settings.registration.max_num_iterations = c.iterations
        settings.registration.convergence_criterion = c.convergence
        settings.registration.max_num_threads = 1  # one thread: the same sums, the same pose
        self._icp = KissICP(settings)
        self._start = start
        x, y, h = start
        self._origin = np.array(
            [[math.cos(h), -math.sin(h), x], [math.sin(h), math.cos(h), y], [0.0, 0.0, 1.0]]
        )
        self.scans = 0
        self.pose: Pose = start
        self._guess: Pose | None = None

    def update(
        self, ranges: npt.ArrayLike, angles: npt.ArrayLike, guess: Pose | None = None
    ) -> Pose:
        """Register one scan (ranges and beam angles in the robot frame, as ``face.scan()``
        gives them) and return the new pose estimate (x, y, heading) in the world frame.

        ``guess``, when given, is dead reckoning's pose now: its motion since the last scan is
        the registration's starting guess instead of kiss-icp's constant velocity. Along a
        corridor or a wall the scan alone cannot tell how far the robot went (every point
        matches as well one step on); the wheels can, and the scan then corrects what the
        wheels get wrong (the misaligned wheel's turn, the drift across)."""
        points = scan_points(ranges, angles, self.config)
        if len(points) < 10:
            # Too little to match (open ground beyond the range): the estimate stays.
            self._guess = guess
            return self.pose
        if guess is not None and self._guess is not None:
            # kiss-icp predicts the pose as last_pose @ last_delta: the wheels' motion since
            # the last scan, in the robot's frame then, is the delta to predict with.
            self._icp.last_delta = _matrix(_relative(self._guess, guess))
        self._guess = guess
        self._icp.register_frame(points, np.zeros(len(points)))
        t = self._icp.last_pose
        # kiss-icp's frame is the first scan's: compose with where the robot started.
        local = np.array([[t[0, 0], t[0, 1], t[0, 3]], [t[1, 0], t[1, 1], t[1, 3]], [0, 0, 1.0]])
        world = self._origin @ local
        heading = math.atan2(world[1, 0], world[0, 0])
        self.pose = (float(world[0, 2]), float(world[1, 2]), heading)
        self.scans += 1
        return self.pose


def _relative(a: Pose, b: Pose) -> Pose:
    """Pose ``b`` in the frame of pose ``a``."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    turn = math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2]))
    return (c * dx + s * dy, -s * dx + c * dy, turn)


def _matrix(p: Pose) -> FloatArray:
    """A planar pose as kiss-icp's 4 x 4 transform."""
    c, s = math.cos(p[2]), math.sin(p[2])
    m = np.eye(4)
    m[0, 0], m[0, 1], m[1, 0], m[1, 1] = c, -s, s, c
    m[0, 3], m[1, 3] = p[0], p[1]
    return m


class ScannerFace(Protocol):
    """What :class:`ScanMatchedFace` needs of the robot face beyond what it passes on."""

    @property
    def time(self) -> float: ...

    def sensor(self, interface: str) -> float: ...

    def scan(self) -> tuple[Any, Any] | None: ...


class ScanMatchedFace:
    """A robot face whose sensors include the scan-matched pose (:data:`SCAN_POSE`): reading
    one of them scans first when the robot's clock has moved on by the scan period since the
    last scan. Everything else goes to the face it wraps."""

    def __init__(
        self,
        face: ScannerFace,
        start: Pose,
        config: ScanOdometryConfig | None = None,
    ) -> None:
        self._face = face
        self.odometry = ScanOdometry(start, config)
        self._last: float | None = None
        if face.scan() is None:
            raise refusal(
                "scan-matching odometry needs a robot with a range scanner (robbie_scanner)",
                "no_scanner",
            )

    def _refresh(self) -> None:
        now = float(self._face.time)
        period = self.odometry.config.scan_period
        if self._last is not None and now < self._last + period - 1e-9:
            return
        self._last = now
        grabbed = self._face.scan()
        if grabbed is not None:
            names = self.odometry.config.guess_sensors
            guess = None
            if names is not None:
                gx, gy, gh = (float(self._face.sensor(n)) for n in names)
                guess = (gx, gy, gh)
            self.odometry.update(grabbed[0], grabbed[1], guess)

    def sensor(self, interface: str) -> float:
        """A sensor reading; the scan-matched pose for :data:`SCAN_POSE`."""
        if interface in SCAN_POSE:
            self._refresh()
            return float(self.odometry.pose[SCAN_POSE.index(interface)])
        return float(self._face.sensor(interface))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._face, name)


@dataclass(frozen=True)
class _Context:
    robot: Any
    clock: Callable[[], float]
    mode: str
    options: Mapping[str, Any]


def scan_navigator_builder(context: Any) -> Any:
    """The navigator (``atlantis.navigation.builders.navigator_builder``) reading its pose
    from scan matching: ``builder = "atlantis.navigation.odometry:scan_navigator_builder"``.
    Option ``start`` ([x, y, heading], default the robot's odometry at start-up) and
    ``scan_period`` (s); every other option is the navigator's."""
    from atlantis.navigation.builders import navigator_builder

    face = context.robot
    if face is None:
        raise ValueError("the scan navigator needs the robot: run the mission on the simulator")
    options = dict(context.options)
    start = options.pop("start", None)
    period = float(options.pop("scan_period", ScanOdometryConfig.scan_period))
    if start is None:
        start = [face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading")]
    sx, sy, sh = (float(v) for v in start)
    wrapped = ScanMatchedFace(face, (sx, sy, sh), ScanOdometryConfig(scan_period=period))
    options.setdefault("pose_sensors", list(SCAN_POSE))
    return navigator_builder(_Context(wrapped, context.clock, context.mode, options))
