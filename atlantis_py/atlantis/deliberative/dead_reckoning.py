"""Where the robot truly is, from its odometry and the landmarks that show its error, and where
the odometry will put a place the robot is told of (Gat 1991, 5.3: "an inertial gyro fixes the
heading"; a real gyro drifts, a few degrees an hour).

Robbie's odometry turns its heading as the gyro does, so its error is a heading that drifts at
a steady rate: each metre driven at time t is counted turned by ``bias * t``. Over an eight-hour
run that is tens of degrees, and a quarry 30 m away is found metres from where it was told. A
shift of the whole frame (what one landmark shows) does not keep up with it. So the situation
keeps a second reckoning: the odometry's steps turned back by the estimated bias, reset at each
landmark (a rock aboard at a quarry, the tank filling in the home base), and the bias is the one
that best turns the steps between landmarks into the way the landmarks say was truly driven (a
least-squares fit over a grid of rates, once a landmark).
"""

from __future__ import annotations

import cmath
import math

import numpy as np

__all__ = ["DeadReckoning"]

Point = tuple[float, float]

#: The rates tried, rad/s: +-20 degrees an hour by 0.05 (the declared gyro drifts 1).
_RATES = np.radians(np.arange(-20.0, 20.0001, 0.05)) / 3600.0
_ONE_DEGREE_AN_HOUR = math.radians(1.0) / 3600.0


class DeadReckoning:
    """The odometry corrected for a steadily drifting heading, fixed at landmarks.

    ``move`` each reading; ``fix`` when a landmark says the robot is truly within ``radius``
    of a place; ``odometry_at`` where the odometry will read when the robot stands at a true
    place. The bias is fitted to every landmark since the start (where the odometry is
    exact), so that one landmark's slack does not turn it: the odometry's steps, turned back
    by a rate, must bring the robot within each landmark's radius when it met it."""

    def __init__(self, start: Point, *, chunk: float = 0.5, drift_scale: float = 10.0) -> None:
        self.origin = complex(*start)
        # The prior's scale, degrees an hour: a rate this fast costs 0.1 m² of misfit. Near
        # the gyro's declared drift it is a prior the robot knows: the odometry's other errors
        # (slip, a pinned wheel) met at two or three landmarks must not pass for a fast drift.
        self.drift_scale = drift_scale
        self.truth = self.origin
        self.odo = self.origin
        self.bias = 0.0
        self.chunk = chunk
        self.times: list[float] = []
        self.steps: list[complex] = []
        self.fixes: list[tuple[int, complex, float, bool]] = []
        self._pending = 0j
        self._pending_since: float | None = None

    @property
    def here(self) -> Point:
        """The estimated true position."""
        return (self.truth.real, self.truth.imag)

    def move(self, now: float, odo: Point) -> None:
        """One odometry reading: its step since the last, turned back by the bias."""
        o = complex(*odo)
        step = o - self.odo
        self.odo = o
        if step == 0:
            return
        self.truth += step * cmath.exp(-1j * self.bias * now)
        if self._pending_since is None:
            self._pending_since = now
        self._pending += step
        if abs(self._pending) >= self.chunk:
            self._flush(now)

    def _flush(self, now: float) -> None:
        if self._pending_since is None:
            return
        self.times.append((self._pending_since + now) / 2.0)
        self.steps.append(self._pending)
        self._pending = 0j
        self._pending_since = None

    def fix(self, now: float, centre: Point, radius: float, rim: bool = False) -> None:
        """A landmark: the robot is truly within ``radius`` of ``centre`` (on that circle, with
        ``rim``: it has just crossed it, as a tank starts filling on entering the home base).
        The bias is fitted again over every landmark, and the estimate moved the least way
        that puts it there."""
        self._flush(now)
        c = complex(*centre)
        self.fixes.append((len(self.steps), c, radius, rim))
        self._fit()
        off = self.truth - c
        if abs(off) > radius:
            self.truth = c + off / abs(off) * radius

    def _fit(self) -> None:
        if not self.steps:
            return
        times = np.asarray(self.times)
        steps = np.asarray(self.steps)
        turned = np.exp(-1j * np.outer(_RATES, times)) * steps
        path = self.origin + np.cumsum(turned, axis=1)
        # A prior toward no drift (0.1 m² at ``drift_scale``, by default a weak 10 degrees an
        # hour): landmarks met within moments of each other say next to nothing of a rate,
        # and must not turn it.
        cost = 0.1 * (_RATES / (_ONE_DEGREE_AN_HOUR * self.drift_scale)) ** 2
        for index, centre, radius, rim in self.fixes:
            at = path[:, index - 1] if index > 0 else np.full(len(_RATES), self.origin)
            off = np.abs(at - centre) - radius
            cost = cost + (off if rim else np.maximum(off, 0.0)) ** 2
        best = float(_RATES[int(np.argmin(cost))])
        if best != self.bias:
            # Said again with the new rate: the way since the last landmark turned afresh.
            index = self.fixes[-1][0]
            self.truth = complex(path[int(np.argmin(cost)), index - 1]) if index > 0 else self.truth
        self.bias = best

    def odometry_at(self, place: Point, now: float, seconds: float) -> Point:
        """Where the odometry will read with the robot at ``place`` (true frame), reached in
        about ``seconds``: the way there is counted turned by the bias at the trip's middle."""
        way = complex(*place) - self.truth
        seen = self.odo + way * cmath.exp(1j * self.bias * (now + seconds / 2.0))
        return (seen.real, seen.imag)

    def degrees_per_hour(self) -> float:
        """The bias, in the gyro's units."""
        return math.degrees(self.bias) * 3600.0
