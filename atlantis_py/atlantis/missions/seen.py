"""How near each collision lay to the boulders vision had reported before it began: the
measure of "no collision with a boulder the robot had seen" (issue 14).

Two frames. In the world's, the contact point (ground truth) is set against the circles as
vision posted them; but vision places them from the odometry, which is off by up to metres by
the time of a contact, so a touch of a boulder the robot had mapped can fall far from its circle
and a touch of one it had not can fall inside another's. In the robot's own, the contact is
first moved to where the robot believed it was: taken relative to the true pose, then placed
relative to the believed one (the odometry's x, y and heading). That frame says whether the
robot drove into what it believed; the world's, whether what it believed was where it is.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from atlantis.facts import FactBase

__all__ = ["SEEN_FIT", "in_believed_frame", "outside", "pose_at", "reported_before", "seen_gaps"]

Circle = tuple[float, float, float]
#: A track of ``(t, x, y, heading)`` rows, time ascending: a list, or the world's array.
Track = Sequence[Sequence[float]] | npt.NDArray[np.float64]

#: A contact within this many metres of a reported circle counts as with that boulder: vision
#: fits a circle to the side it sees, and its fits are often this much too small.
SEEN_FIT = 0.5


#: Every boulder vision has posted, by name.
BOULDERS = "(boulder ?name ?x ?y ?r)"


def _is_boulder(fact: object) -> bool:
    """Whether a fact or pattern is of vision's ``(boulder name x y r)``."""
    words = str(fact).strip("()").split()
    return words[:1] == ["boulder"] and len(words) == 5


def reported_before(events: Iterable[dict[str, Any]], times: Sequence[float]) -> list[list[Circle]]:
    """The ``(boulder name x y r)`` facts the processes had posted by each of ``times``, in
    name order, read in one pass over ``events`` (time ascending): their boulder asserts and
    retractions replayed into a fact base, so a retraction matches as the sequencer's does
    (by name, or every boulder where vision replaces its whole map)."""
    db = FactBase()
    order = sorted(range(len(times)), key=lambda i: times[i])
    out: list[list[Circle]] = [[] for _ in times]
    k = 0

    def circles() -> list[Circle]:
        rows: list[dict[str, Any]] = db.query(BOULDERS)
        rows.sort(key=lambda r: str(r["name"]))
        return [(float(r["x"]), float(r["y"]), float(r["r"])) for r in rows]

    for e in events:
        while k < len(order) and float(e["time"]) > times[order[k]]:
            out[order[k]] = circles()
            k += 1
        if k == len(order):
            break
        if e.get("event") != "process-result":
            continue
        for pattern in e.get("retracts", []):
            if _is_boulder(pattern):
                db.retract(str(pattern))
        for fact in e.get("asserts", []):
            if _is_boulder(fact):
                db.assert_fact(str(fact))
    for i in order[k:]:
        out[i] = circles()
    return out


def outside(point: tuple[float, float], circles: Iterable[Circle]) -> float | None:
    """How far ``point`` lies outside the nearest of ``circles`` (negative: inside it), or
    None when there are none."""
    x, y = point
    gaps = [math.hypot(x - cx, y - cy) - r for cx, cy, r in circles]
    return min(gaps) if gaps else None


def pose_at(
    track: Track, t: float, times: Sequence[float] | None = None
) -> tuple[float, float, float] | None:
    """The pose ``(x, y, heading)`` at ``t`` on a track of ``(t, x, y, heading)`` rows (time
    ascending; ``times``, its first column, when the caller has it), interpolated between the
    two rows about it (the heading the short way round); None for an empty track."""
    if len(track) == 0:
        return None
    if times is None:
        times = [float(row[0]) for row in track]
    i = bisect.bisect_left(times, t)
    if i <= 0:
        return (float(track[0][1]), float(track[0][2]), float(track[0][3]))
    if i >= len(track):
        return (float(track[-1][1]), float(track[-1][2]), float(track[-1][3]))
    a, b = [float(v) for v in track[i - 1]], [float(v) for v in track[i]]
    f = (t - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 1.0
    turn = math.atan2(math.sin(b[3] - a[3]), math.cos(b[3] - a[3]))
    return (a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * turn)


def in_believed_frame(
    point: tuple[float, float],
    true_pose: tuple[float, float, float],
    believed_pose: tuple[float, float, float],
) -> tuple[float, float]:
    """``point`` (world frame) where the robot would place it: the same offset from the
    believed pose as it has from the true one, in the robot's own axes."""
    tx, ty, th = true_pose
    bx, by, bh = believed_pose
    dx, dy = point[0] - tx, point[1] - ty
    ahead = math.cos(th) * dx + math.sin(th) * dy
    left = -math.sin(th) * dx + math.cos(th) * dy
    return (
        bx + math.cos(bh) * ahead - math.sin(bh) * left,
        by + math.sin(bh) * ahead + math.cos(bh) * left,
    )


def seen_gaps(
    contacts: Sequence[tuple[float, float, float]],
    events: Iterable[dict[str, Any]],
    poses: Track,
    believed: Track,
) -> list[tuple[float | None, float | None]]:
    """For each contact ``(t, x, y)``: how far outside the nearest boulder
    reported before it the contact lay in the world's frame, and in the robot's (None where
    nothing was reported, or, for the robot's, where the run has no believed pose with a
    heading: ``poses`` and ``believed`` are tracks of ``(t, x, y, heading)``)."""
    circles = reported_before(events, [t for t, _, _ in contacts])
    pose_times = [float(row[0]) for row in poses]
    believed_times = [float(row[0]) for row in believed]
    out: list[tuple[float | None, float | None]] = []
    for (t, x, y), seen in zip(contacts, circles, strict=True):
        world = outside((x, y), seen)
        true_pose = pose_at(poses, t, pose_times)
        believed_pose = pose_at(believed, t, believed_times)
        own = None
        if true_pose is not None and believed_pose is not None and not math.isnan(believed_pose[2]):
            own = outside(in_believed_frame((x, y), true_pose, believed_pose), seen)
        out.append((world, own))
    return out
