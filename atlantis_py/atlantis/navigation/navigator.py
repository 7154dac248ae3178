"""The navigator (Gat 1991, 5.3.1, 5.3.3 and 5.4.3.2): the periodic process that turns the
robot's goal, its pose estimate and the boulders it believes in into a heading for the control
layer, with the tactical planner's manoeuvres, the strategic planner's spin changes, collisions
sensed by the bumpers, the drive current and the inclinometers, and grid recovery paths.

Every contact is reported: the navigator watches its contact sensors every update, and the
moment one of them comes on that was off (a new contact, whatever the robot was doing:
driving, backing up, skid-turning, escaping the last contact) it marks the place impassable,
stops any manoeuvre and sets ``nav-status`` to 3 (collision) or 4 (tilted), which fails the
navigation primitive. A contact that goes on is not reported twice: after the restart the
navigator backs away from it (or drives on, if it is behind).

It reads only the robot face (sensors, and the parameter channels the sequencer writes: the
goal) and the fact database; it writes parameter channels and enables the control layer's
manoeuvre modules (``back-up``, ``skid-turn`` in ``robots/robbie/alfa/drive.alfa``), and posts
what it decided as facts.
"""

from __future__ import annotations

import bisect
import itertools
import logging
import math
import operator
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from atlantis._core import NatField, NavigationError, TacticalPlanner, grid_path, suggest_spins
from atlantis.facts import generation_of
from atlantis.martian_tracks import MARTIAN_RADIUS, MartianFeed
from atlantis.navigation.beliefs import (
    BeliefReader,
    Boulder,
    FactsLike,
    Spin,
    spin_name,
    spin_sign,
)
from atlantis.navigation.errors import finite_numbers, refusal, refuse_bad_settings, shown
from atlantis.navigation.fcl_map import BoulderMap, Pose

__all__ = ["Navigator", "NavigatorConfig", "RobotControl", "Update"]

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())


class RobotControl(Protocol):
    """What the navigator uses of the robot face: sensors, channels, modules, parameters."""

    def sensor(self, interface: str) -> float:
        """The held reading of a sensor interface."""

    def read(self, name: str) -> Any:
        """The value of a channel (the goal's parameter channels)."""

    def set_parameter(self, name: str, value: float) -> None:
        """Set a parameter channel of the control layer."""

    def enable(self, module: str) -> None:
        """Enable an ALFA module."""

    def disable(self, module: str) -> None:
        """Disable an ALFA module."""


@dataclass(frozen=True)
class NavigatorConfig:
    """The robot, the channels it is driven through, and the planners' settings. The defaults
    are Robbie's (robots/robbie/robot.toml and alfa/drive.alfa).

    No progress: when the distance to the goal has not fallen by ``progress_distance`` in
    ``progress_time`` seconds of navigating, the navigator plans a grid recovery path; after
    twice that it forgets its older marks; after three times it reports the goal blocked.
    Vision's ``(boulder-margin b m)`` grows a boulder by m, at most ``max_margin`` in the
    gradient and the grid planner and at most ``check_margin`` in the tactical planner's
    check.
    A contact within ``known_touch`` of a believed boulder grows that belief by ``touch_growth``
    (up to ``max_growth``), and after a contact ahead the robot first backs ``retreat`` metres
    the way it came. A contact that lasts is reported again every ``contact_repeat`` seconds
    after each restart (0, the default: once; the missions on the Mars world and the Arroyo set
    4 s, but where a schema waits long before it restarts the primitive, as rocks and martians
    does, reporting again kept the robot from backing free), and ``away_quiet`` seconds after it
    while the robot moves away from it: the restart's first move breaks and remakes the touch
    within a second (a new contact to the world the bumpers, read twice a second, never see
    end). With ``away_repeat`` a lasting contact is reported again ``away_quiet`` seconds
    after each restart while the robot moves away from it even where ``contact_repeat`` is 0
    (and never while it does not); with ``away_once`` as well, only once until the bumpers let
    go (what they read on after that report is the same collision, which the world breaks and
    remakes for a tenth of a second at a time, and each report cut the retreat that would end
    it 2.5 s in). With ``martian_clearance`` above 0, each martian the
    orbiter's feed reports (where its last two reports put it now) is kept out of as a circle
    of the martian's radius and that much more: the martians move faster than Robbie, and
    stereo sees one as an obstacle in the way (they pass through the robot in the simulator,
    so they no longer shove it; off by default: a chase must come near). With
    ``blocked_retreat`` (off by default: on ``robbie/navigate`` it made the dithering worse),
    when no motion the tactical planner tries is clear, the robot backs along the way it came
    instead of following the gradient unchecked.
    A retreat, or the drive on after a touch behind, goes no further than the believed map
    leaves clear. With ``plan_ahead`` (off by default; on in the Arroyo) a new goal gets a grid
    path at once (5.3.3: the planner's path is the substrate NaT), and the path is planned again
    whenever what vision reports blocks it.
    Replanning where it cannot help (both 0, off, by default; on in rocks and martians): with
    ``goal_slack`` a goal that has moved less than that from where the recovery path was
    planned for (a chased martian, a few centimetres an update) keeps the path, its end moved
    to the goal, rather than a grid search every update; with ``blocked_replan_move`` a
    tactical check that finds nothing clear asks for a new path only once the robot has moved
    that far from where the last one was planned, or what it believes has changed since (the
    same map from nearly the same place gives nearly the same path).
    With ``world_bounds`` (x0, y0, x1, y1; none by default) the grid planner's box stays inside
    the world the robot is told of, its centre kept the planner's clearance from the edge:
    beyond the walls nothing is believed, and a way round the clutter planned out there can
    never be driven; when a process posts ``(world-bounds x0 y0 x1 y1)`` (the situation: the
    same walls where the odometry will find them, its frame turned and moved by the drift),
    those are the bounds instead. With ``mark_ahead_of_rock`` off (on by default; off in rocks
    and martians) a process stopped on a rock alone (tilted, no bumper on, the wheels not
    held) marks only the rock its contact marked under the body, not the way ahead, where
    nothing was felt. With ``blocked_widen`` above 0 (off by default and in every mission:
    tried in rocks and martians, not kept), after a goal is reported blocked the grid planner
    first seeks a way to it whose gaps are that much wider each time (up to three), in the
    near box, and only then the narrow way as before: a gap that fits the grid's clearance
    but not the gradient's was planned again after every report. With ``pinned_arc`` (off by
    default) a robot tilted on a rock with its rear bumper on backs at full lock, a metre at
    most and a minute at most, each time to the other side: HALT holds a tilted robot against
    every drive but BACK-UP, so driving on from the touch behind (the rule otherwise) stood
    still. With ``overlap_deeper`` (off by default; on in rocks and martians) a motion from
    inside a believed circle meets that circle too wherever it reaches deeper in than it has
    been since (once clear of it, anywhere it overlaps again): left out of the check, the
    circle let a checked back-up or a retrace push into the boulder just touched. With
    ``retrace_arcs`` (off by default) a retrace backs along the arc (straight, half or full
    lock) the map leaves clear furthest, and at full lock to each side in turn when none is
    clear for ``MIN_RETREAT``. With ``blocked_near`` above 0 (off by default), when no motion
    the tactical planner tries is clear and a believed boulder lies nearer than that ahead, the
    robot backs along the clearest arc as far as the map leaves clear (a retrace, at most its
    1.5 m), and drives on as before only when nothing behind is clear for ``MIN_RETREAT``.
    With ``contacts_blocked`` above 0 (off by default; 6 in rocks and martians) that many
    contacts with no progress to the goal between them report the goal blocked at once, as
    the progress watch's third stage does; with ``jam_mark`` above 0 as well, the verdict also
    marks a circle of that radius at the mean of the touching ends' places (the clutter met
    again and again, so that the grid plans the next way round it). With ``forward_shuffles``
    (off by default; on in rocks and martians and in ``mars_goals``), where the thesis's skid
    turn (a metre back first) is not clear, the tactical planner tries one that starts
    forwards, then both with half legs, none reaching deeper into a circle the robot
    overlaps. With ``commit_reach`` above 0 (off by default), a commitment (the way on after
    a checked manoeuvre, or the drive away from a touch behind, followed unchecked) ends as
    soon as the first that many metres of the way on meet a believed boulder, and the
    tactical planner chooses: the way on was checked where the commitment began, along the
    field of then."""

    length: float = 3.0
    width: float = 1.5
    min_turn_radius: float = 3.0
    cruise: float = 0.0333
    steer_gain: float = 1.0
    pose_sensors: tuple[str, str, str] = ("_odo_x", "_odo_y", "_odo_heading")
    current_sensor: str = "_drive_current"
    tilt_sensors: tuple[str, ...] = ("_pitch", "_roll")
    front_bumper: str | None = "_bump_front"
    rear_bumper: str | None = "_bump_rear"
    max_tilt: float = 0.1
    goal_channels: tuple[str, str] = ("goal-x", "goal-y")
    heading_parameter: str = "goal-heading"
    status_parameter: str = "nav-status"
    clearance: float = 1.75
    influence: float = 4.0
    lookahead: float = 2.0
    step: float = 0.5
    horizon: float = 5.0
    margin: float = 0.1
    max_backup: float = 4.0
    skid_leg: float = 1.0
    stall_current: float = 0.1
    mark_radius: float = 0.8
    rock_reach: float = 0.8
    corner_marks: bool = False
    mark_on_stop: bool = True
    mark_ahead_of_rock: bool = True
    strategic_period: float = 20.0
    grid_cell: float = 0.25
    grid_border: float = 12.0
    forced_spins: bool = False
    progress_distance: float = 1.0
    progress_time: float = 300.0
    max_margin: float = 0.0
    check_margin: float = 0.0
    known_touch: float = 0.5
    touch_growth: float = 0.3
    max_growth: float = 0.9
    retreat: float = 1.5
    contact_repeat: float = 0.0
    away_quiet: float = 2.5
    away_repeat: bool = False
    away_once: bool = False
    blocked_retreat: bool = False
    martian_clearance: float = 0.0
    plan_ahead: bool = False
    goal_slack: float = 0.0
    blocked_replan_move: float = 0.0
    world_bounds: tuple[float, float, float, float] | None = None
    pinned_arc: bool = False
    blocked_widen: float = 0.0
    retrace_arcs: bool = False
    blocked_near: float = 0.0
    overlap_deeper: bool = False
    contacts_blocked: int = 0
    jam_mark: float = 0.0
    forward_shuffles: bool = False
    commit_reach: float = 0.0

    def __post_init__(self) -> None:
        """Refuse what no robot could be set to (a mission's options come here unchecked): a
        switch that is not true or false, a number that is not finite or is negative, a size,
        speed or step of zero, bounds that enclose nothing."""
        refuse_bad_settings(self, "navigator", _POSITIVE_SETTINGS)
        if self.world_bounds is not None:
            bounds = self.world_bounds
            if not finite_numbers(bounds, 4) or not (
                bounds[0] < bounds[2] and bounds[1] < bounds[3]
            ):
                raise refusal(
                    "the navigator's world_bounds must be four finite numbers x0 y0 x1 y1 with "
                    f"x0 < x1 and y0 < y1, got {shown(bounds)!r}",
                    "bad_bounds",
                )


#: The settings that must be above 0: the body, the turns it can make, its speed, the steps
#: the tactical planner looks ahead in and the grid planner's cells.
_POSITIVE_SETTINGS = frozenset(
    {"length", "width", "min_turn_radius", "cruise", "step", "horizon", "skid_leg", "grid_cell"}
)


WORLD_BOUNDS_QUERY = "(world-bounds ?x0 ?y0 ?x1 ?y1)"


@dataclass
class Update:
    """What one update decided: facts to post (retracts first) and the manoeuvre."""

    asserts: list[str] = field(default_factory=list)
    retracts: list[str] = field(default_factory=list)
    manoeuvre: str = "forward"


@dataclass
class _Manoeuvre:
    kind: str
    began: float = 0.0
    until_distance: float = 0.0
    until_time: float = 0.0
    start: tuple[float, float] = (0.0, 0.0)
    # Checked by the tactical planner together with the forward path after it.
    checked: bool = False


@dataclass(frozen=True)
class _Shuffle:
    """The skid turn the tactical planner found clear: the turn it makes (rad, left
    positive), its legs, each ``leg`` metres, and whether the first goes forwards."""

    turn: float
    legs: int
    leg: float
    forward_first: bool

    def name(self, skid_leg: float) -> str:
        """``skid-turn`` for the thesis's shuffle (a full leg back first); ``-ahead`` when
        the first leg goes forwards, ``-short`` when the legs are shorter than ``skid_leg``."""
        ahead = "-ahead" if self.forward_first else ""
        short = "-short" if self.leg < skid_leg else ""
        return f"skid-turn{ahead}{short}"


#: How many poses of the way it came the navigator keeps (a quarter metre apart).
TRAIL_POINTS = 12

#: How far (m) a retrace backs up: held or tilted with no checked motion.
RETRACE = 1.5

#: How far (m) a robot tilted on a rock with a touch behind backs at full lock.
PINNED_ARC = 1.0

#: The least clear run (m) worth a retreat or a forward commitment after a contact; less, and
#: the tactical planner chooses at once.
MIN_RETREAT = 0.5


def _fmt(x: float) -> str:
    return f"{x:.3f}"


def _covers(b: Boulder, point: tuple[float, float], clearance: float) -> bool:
    """Whether a boulder, grown by ``clearance``, covers ``point``: a goal under a mark or a
    fitted circle (both approximate) is still a place to go, so the planner leaves it out."""
    return math.hypot(b.x - point[0], b.y - point[1]) < b.radius + clearance


def _segment_distance(
    point: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    """The distance from ``point`` to the segment from ``a`` to ``b``."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = 0.0
    if length2 > 0.0:
        t = max(0.0, min(1.0, ((point[0] - a[0]) * dx + (point[1] - a[1]) * dy) / length2))
    return math.hypot(point[0] - (a[0] + t * dx), point[1] - (a[1] + t * dy))


def _name_of(b: Boulder) -> str:
    return b.name


def side_of_path(path: list[tuple[float, float]], point: tuple[float, float]) -> Spin:
    """The spin that passes ``point`` the way ``path`` does: counter-clockwise (keep it on the
    left) when it lies left of the path's nearest segment."""
    return sides_of_path(path, [point])[0]


def sides_of_path(path: list[tuple[float, float]], points: list[tuple[float, float]]) -> list[Spin]:
    """``side_of_path`` for each of ``points``, the path's segments taken apart once (a
    recovery path is laid past every believed boulder, ~170 on rocks and martians)."""
    segments = [
        (ax, ay, bx - ax, by - ay, (bx - ax) * (bx - ax) + (by - ay) * (by - ay))
        for (ax, ay), (bx, by) in itertools.pairwise(path)
    ]
    hypot = math.hypot
    sides: list[Spin] = []
    for px, py in points:
        best_d, best_cross = math.inf, 1.0
        for ax, ay, dx, dy, length2 in segments:
            if length2 == 0.0:
                t = 0.0
            else:
                # max(0, min(1, u)) as the builtins give it (a NaN is 1, -0.0 is 0.0).
                u = ((px - ax) * dx + (py - ay) * dy) / length2
                u = u if u < 1.0 else 1.0
                t = u if u > 0.0 else 0.0
            d = hypot(px - (ax + t * dx), py - (ay + t * dy))
            if d < best_d:
                best_d, best_cross = d, dx * (py - ay) - dy * (px - ax)
        sides.append("counterclockwise" if best_cross >= 0.0 else "clockwise")
    return sides


class Navigator:
    """The navigation activity's mind: one per robot, kept across the process's starts (the
    spins it chose, the areas it bumped into, the contacts it has reported and its recovery
    path persist)."""

    STATUS_OK = 0.0
    STATUS_BLOCKED = 1.0
    STATUS_MANOEUVRING = 2.0
    STATUS_COLLISION = 3.0
    STATUS_TILTED = 4.0

    def __init__(self, face: RobotControl, config: NavigatorConfig | None = None) -> None:
        self.face = face
        self.config = c = config or NavigatorConfig()
        self.tactical = TacticalPlanner(
            length=c.length,
            width=c.width,
            min_turn_radius=c.min_turn_radius,
            step=c.step,
            horizon=c.horizon,
            steer_gain=c.steer_gain,
            margin=c.margin,
            max_backup=c.max_backup,
            skid_leg=c.skid_leg,
            forward_shuffles=c.forward_shuffles,
        )
        self.map = BoulderMap(c.length, c.width, margin=c.margin)
        # The skid turn the last tactical check chose, for the manoeuvre that carries it out.
        self.shuffle = _Shuffle(0.0, 1, c.skid_leg, False)
        self.spins: dict[str, Spin] = {}
        self.marks: list[Boulder] = []
        self.posted_marks = 0
        self.beliefs = BeliefReader()
        # ``world_bounds`` as last posted where the odometry finds them (``(world-bounds
        # x0 y0 x1 y1)``), and the generation of that predicate they were read at.
        self.world_seen: tuple[float, float, float, float] | None = None
        self.world_read: object = ()
        # The goal last reported blocked, and how many times running (``blocked_widen``).
        self.blocked_goal: tuple[tuple[float, float], int] | None = None
        self.recovery: list[tuple[float, float]] | None = None
        self.recovery_goal: tuple[float, float] | None = None
        # Where the recovery path was planned from and for, over which map (``goal_slack``,
        # ``blocked_replan_move``).
        self.planned_for: tuple[float, float] | None = None
        self.planned_from: tuple[float, float] | None = None
        self.planned_over: object = None
        self.said_no_path = False
        self.manoeuvre: _Manoeuvre | None = None
        self.last_strategic = -math.inf
        self.last_map: list[tuple[float, float, float]] = []
        self.replan = False
        self.started_at = 0.0
        # After a manoeuvre the robot follows the path that was checked with it for this far
        # before the tactical planner looks again (otherwise it dithers: back up a metre,
        # forward a metre, and the same projection is refused again).
        self.commit: tuple[float, float, float] | None = None
        # The contact sensors that were on at the last update: a sensor that comes on is a new
        # contact, reported once; one that stays on is the contact already reported.
        self.contacts: frozenset[str] = frozenset()
        # A contact has been reported and the primitive has not been restarted yet: nothing
        # may overwrite the verdict before the primitive reads it.
        self.reported = False
        self.contact_count = 0
        # When the last contact was reported: one that lasts is reported again.
        self.reported_at = -math.inf
        # Reports of a lasting touch while moving away from it since the bumpers were last
        # all off (``away_once``: one such report a touch).
        self.away_reports = 0
        # Both bumpers touch and it has been said (until neither does).
        self.pinned = False
        # The side the last full-lock back-up off a rock, with a touch behind, turned to.
        self.pinned_side = -1.0
        self.mark_serial = 0
        # Where the newest contact's marks begin in ``marks``.
        self.newest_marks = 0
        # Progress toward the goal: the distance to it when it last fell by
        # ``progress_distance``, the seconds navigated since, and how far it has escalated.
        self.progress_goal: tuple[float, float] | None = None
        self.progress_best = math.inf
        self.progress_seconds = 0.0
        # Where the touching end was at each contact since the distance to the goal last fell
        # (``contacts_blocked`` counts them, ``jam_mark`` marks their mean).
        self.progress_touches: list[tuple[float, float]] = []
        self.progress_stage = 0
        self.last_update: float | None = None
        # Each recovery path planned (or dropped) changes how the way left is measured.
        self.path_serial = 0
        self.progress_path = 0
        self.detour = 1.0
        # Believed boulders the robot touched anyway: vision's circle was too small (it sees
        # one side of a boulder), so each is kept out of by this much more, by name.
        self.growth: dict[str, float] = {}
        # Poses driven forward since the last manoeuvre (newest last): the way it came.
        self.trail: list[Pose] = []
        # After a contact ahead, the first move of the next start is to back away along it.
        self.retreat_curvature: float | None = None
        self.forward_first = False
        # The martians the orbiter has reported, each on its track (with ``martian_clearance``).
        self.martian_feed = MartianFeed(getattr(face, "martians", None) or (lambda: None))
        # The goal the last update drove to (with ``plan_ahead``, a new one is planned for).
        self.last_goal: tuple[float, float] | None = None
        # ``obstacles`` but the martians, by margin cap: (what they were built from, by name,
        # in name order).
        self._still: dict[float, tuple[object, dict[str, Boulder], list[Boulder]]] = {}
        # The last field ``field`` made, with its substrate (goal or path) and parameters.
        self._field_made: tuple[object, NatField] | None = None
        # The boulders the tactical map was last checked against (``update``).
        self._checked: tuple[Boulder, ...] | None = None
        # The last map without what the footprint overlapped: (the map it was made from, the
        # circles left out, the map).
        self._without_overlapped: (
            tuple[list[tuple[float, float, float]], list[tuple[float, float, float]], BoulderMap]
            | None
        ) = None
        # ``field``'s last boulders, the spins then (its own and the given) and their modifiers.
        self._field_memo: (
            tuple[
                tuple[Boulder, ...],
                dict[str, Spin],
                dict[str, Spin],
                list[tuple[float, float, float, int]],
            ]
            | None
        ) = None

    # ------------------------------------------------------------------ what the robot knows

    def pose(self) -> Pose:
        """The robot's own pose estimate."""
        px, py, ph = self.config.pose_sensors
        return (self.face.sensor(px), self.face.sensor(py), self.face.sensor(ph))

    def goal(self) -> tuple[float, float]:
        """The goal, from the parameter channels the sequencer writes."""
        gx, gy = self.config.goal_channels
        return (float(self.face.read(gx)), float(self.face.read(gy)))

    def sensed(self) -> frozenset[str]:
        """The contact sensors that are on: ``held`` (the drive current says the wheels are
        held), ``front`` and ``rear`` (a bumper touches), ``tilted`` (the inclinometers say
        it is riding up a rock)."""
        c = self.config
        on = set()
        if float(self.face.sensor(c.current_sensor)) > c.stall_current:
            on.add("held")
        if self._bumped(c.front_bumper):
            on.add("front")
        if self._bumped(c.rear_bumper):
            on.add("rear")
        if any(abs(float(self.face.sensor(s))) > c.max_tilt for s in c.tilt_sensors):
            on.add("tilted")
        return frozenset(on)

    def stalled(self) -> bool:
        """Whether the robot is against something: any contact sensor is on."""
        return bool(self.sensed())

    def _bumped(self, bumper: str | None) -> bool:
        return bumper is not None and float(self.face.sensor(bumper)) > 0.5

    # ------------------------------------------------------------------ the lifecycle

    def start(self, now: float = 0.0) -> None:
        """A new start of the navigation process: replan a recovery path if the robot has
        bumped into something (5.3.3: the recovery planner is invoked whenever navigation
        failed)."""
        self.manoeuvre = None
        self.started_at = now
        # A contact that lasts is reported again only after the robot has had as long to
        # move away from it (the restart itself takes seconds).
        self.reported_at = max(self.reported_at, now)
        self.replan = bool(self.marks)
        self.reported = False
        self.commit = None

    def stop(self) -> None:
        """The process is stopped: end any manoeuvre, and if it was stopped against something
        or on a rock, mark what is ahead of it too (the way it was going is not clear)."""
        self._end_manoeuvre()
        on = self.sensed()
        if not self.config.mark_ahead_of_rock and on == {"tilted"}:
            # Tilted alone, the robot felt a rock under its body, which its contact already
            # marked there; ahead of it nothing was felt.
            return
        if self.config.mark_on_stop and on:
            # Just beyond the end it was going toward (a rock's own mark is under the body).
            self._mark_collision(self.pose())

    def _mark_collision(self, pose: Pose, tilt_only: bool = False, contact: bool = False) -> None:
        c = self.config
        x, y, h = pose
        bearing = self._rock_bearing() if tilt_only else None
        if bearing is not None:
            # A rock under the body lifts the side it is on (the inclinometers say which):
            # it lies that way, under the footprint.
            mx = x + c.rock_reach * math.cos(h + bearing)
            my = y + c.rock_reach * math.sin(h + bearing)
        else:
            backwards = self._touching_backwards()
            # A boulder that holds the wheels is just beyond the footprint (so backing away
            # from it is a clear motion). A bumper's arc does not say where along the end it
            # touched: with ``corner_marks`` the places beyond the corners are marked too.
            sign = -1.0 if backwards else 1.0
            cos_h, sin_h = math.cos(h), math.sin(h)
            end = c.length / 2 + c.mark_radius + 0.05
            spots = [(end, 0.0)]
            centre = (x + sign * end * cos_h, y + sign * end * sin_h)
            again = contact and any(
                math.hypot(m.x - centre[0], m.y - centre[1]) < c.mark_radius for m in self.marks
            )
            if c.corner_marks or again:
                # A new contact where it touched before: the mark ahead did not cover what it
                # meets, which is off to a corner (a bumper does not say where along the end).
                spots += [(end, c.width / 2), (end, -c.width / 2)]
            for along, across in spots:
                mx = x + sign * along * cos_h - across * sin_h
                my = y + sign * along * sin_h + across * cos_h
                self._add_mark(mx, my, c.mark_radius / 2 if len(spots) > 1 else c.mark_radius)
            return
        self._add_mark(mx, my, c.mark_radius / 2 if c.corner_marks else c.mark_radius)

    def _add_mark(self, mx: float, my: float, near: float) -> None:
        c = self.config
        # A place already marked (``near``: a mark's radius away, half of it where the
        # corners are marked) is not marked again.
        if any(math.hypot(m.x - mx, m.y - my) < near for m in self.marks):
            return
        self.mark_serial += 1
        name = f"bump{self.mark_serial}"
        self.marks.append(Boulder(name, mx, my, c.mark_radius, sensed=True))
        logger.info("collision sensed: %s at (%.2f, %.2f)", name, mx, my)

    def _touching_backwards(self) -> bool:
        """Whether the contact is at the rear: the rear bumper alone, or the wheels held while
        backing up."""
        c = self.config
        if self._bumped(c.rear_bumper) != self._bumped(c.front_bumper):
            return self._bumped(c.rear_bumper)
        return self.manoeuvre is not None and self.manoeuvre.kind == "back-up"

    def _touched_beliefs(
        self, pose: Pose, facts: FactsLike, backwards: bool
    ) -> list[tuple[Boulder, float]]:
        """The boulders vision reported (marks aside) that lie within ``known_touch`` of the
        end of the footprint that touched, each with its centre's distance from the
        footprint: a contact there says the circle is too small."""
        c = self.config
        x, y, h = pose
        cos_h, sin_h = math.cos(h), math.sin(h)
        out = []
        for b in self.beliefs.boulders(facts):
            if b.sensed:
                continue
            along = cos_h * (b.x - x) + sin_h * (b.y - y)
            across = -sin_h * (b.x - x) + cos_h * (b.y - y)
            if backwards:
                along = -along
            if along < 0.0:
                continue
            ex = max(along - c.length / 2, 0.0)
            ey = max(abs(across) - c.width / 2, 0.0)
            radius = b.radius + self.growth.get(b.name, 0.0)
            reach = math.hypot(ex, ey)
            if reach - radius < c.known_touch:
                out.append((b, reach))
        return out

    def _trail_curvature(self, pose: Pose) -> float:
        """The curvature of the last ``retreat`` metres driven forward, so that backing along
        it retraces the way the robot came (straight when it has no trail)."""
        c = self.config
        points = [*self.trail, pose]
        travelled = 0.0
        first = len(points) - 1
        while first > 0 and travelled < c.retreat:
            a, b = points[first - 1], points[first]
            travelled += math.hypot(b[0] - a[0], b[1] - a[1])
            first -= 1
        if travelled < 0.25:
            return 0.0
        turned = math.atan2(
            math.sin(pose[2] - points[first][2]), math.cos(pose[2] - points[first][2])
        )
        limit = 1.0 / c.min_turn_radius
        return max(-limit, min(limit, turned / travelled))

    def _rock_bearing(self) -> float | None:
        """Which way (from the heading) the rock under the robot lies, from pitch and roll
        (the first two tilt sensors): a rock lifts the body on its own side."""
        c = self.config
        if len(c.tilt_sensors) < 2:
            return None
        pitch, roll = (float(self.face.sensor(s)) for s in c.tilt_sensors[:2])
        if max(abs(pitch), abs(roll)) <= c.max_tilt:
            return None
        return math.atan2(math.tan(roll) * c.width, math.tan(pitch) * c.length)

    def _report_contact(
        self,
        now: float,
        pose: Pose,
        fresh: frozenset[str],
        facts: FactsLike,
        out: Update,
        lasting: bool = False,
    ) -> None:
        """A contact sensor has come on: mark the place, grow a believed boulder it touched,
        stop, and fail the primitive (the next start backs away the way it came)."""
        c = self.config
        tilt_only = fresh == {"tilted"}
        backwards = self._touching_backwards()
        if not tilt_only and not lasting:
            for b, reach in self._touched_beliefs(pose, facts, backwards):
                # The touch says the boulder reaches the footprint, and no further (the robot
                # is where it is): grown past that, the robot would be inside its own belief.
                before = self.growth.get(b.name, 0.0)
                grown = min(before + c.touch_growth, c.max_growth, reach - b.radius)
                if grown <= before:
                    continue
                self.growth[b.name] = grown
                out.asserts.append(f"(nav-grown {b.name} {_fmt(grown)})")
        self.retreat_curvature = None if tilt_only or backwards else self._trail_curvature(pose)
        # Touched behind: away from it is forward, and the next start does not back up
        # before it has driven on a little.
        self.forward_first = backwards and not tilt_only
        self.newest_marks = len(self.marks)
        self._mark_collision(pose, tilt_only=tilt_only, contact=True)
        self._end_manoeuvre()
        self.commit = None
        self.reported = True
        self.replan = True
        self.contact_count += 1
        end = (-1.0 if backwards else 1.0) * c.length / 2
        self.progress_touches.append(
            (pose[0] + end * math.cos(pose[2]), pose[1] + end * math.sin(pose[2]))
        )
        self.reported_at = now
        status = self.STATUS_TILTED if fresh == {"tilted"} else self.STATUS_COLLISION
        self.face.set_parameter(c.status_parameter, status)
        self._post_marks(out)
        sensors = "-".join(sorted(fresh))
        out.asserts.append(
            f"(nav-contact {self.contact_count} {sensors} {_fmt(pose[0])} {_fmt(pose[1])} "
            f"{_fmt(now)})"
        )
        out.manoeuvre = "held"

    def _post_marks(self, out: Update) -> None:
        """Post the marks made since the last were posted, as ``(impassable name x y r)``."""
        for m in self.marks[self.posted_marks :]:
            out.asserts.append(f"(impassable {m.name} {_fmt(m.x)} {_fmt(m.y)} {_fmt(m.radius)})")
        self.posted_marks = len(self.marks)

    def _end_manoeuvre(self) -> None:
        for module in ("back-up", "skid-turn"):
            self.face.disable(module)
        if self.manoeuvre is not None:
            self.face.set_parameter(self.config.status_parameter, self.STATUS_OK)
        self.manoeuvre = None

    # ------------------------------------------------------------------ one update

    def obstacles(self, facts: FactsLike, max_margin: float | None = None) -> list[Boulder]:
        """What the robot keeps out of: believed boulders (each grown by vision's margin for
        it, if vision gives one, at most ``max_margin``, and by what touching it showed) and
        its own impassable marks."""
        c = self.config
        cap = c.max_margin if max_margin is None else max_margin
        # All but the martians change only when the beliefs, the growth or the marks do, and
        # they are the whole map, which grows with the run: kept until then.
        version = self.beliefs.version(facts)
        key = (version, tuple(self.growth.items()), tuple(self.marks))
        kept = self._still.get(cap)
        if version is None or kept is None or kept[0] != key:
            margins = self.beliefs.margins(facts) if cap > 0.0 else {}
            seen = {}
            for b in self.beliefs.boulders(facts):
                # Vision's margin is an upper bound (as large as the radius again while a
                # boulder runs out of the view): kept out of up to the cap, or no gap stays
                # open.
                margin = min(margins.get(b.name, 0.0), cap)
                extra = 0.0 if b.sensed else margin + self.growth.get(b.name, 0.0)
                seen[b.name] = b if extra <= 0.0 else replace(b, radius=b.radius + extra)
            for m in self.marks:
                seen.setdefault(m.name, m)
            kept = (key, seen, [seen[k] for k in sorted(seen)])
            self._still[cap] = kept
        _, still, ordered = kept
        moving: dict[str, Boulder] = {}
        for m in self.martians():
            if m.name not in still:
                moving.setdefault(m.name, m)
        out = list(ordered)
        for name in sorted(moving):
            bisect.insort(out, moving[name], key=_name_of)
        return out

    def martians(self) -> list[Boulder]:
        """The martians to keep out of (with ``martian_clearance``): where the orbiter's last
        two reports of each put it now, as circles grown by the clearance. The feed is late
        and noisy, and a martian walks on regardless, so it is kept clear of rather than
        met and marked."""
        c = self.config
        if c.martian_clearance <= 0.0:
            return []
        reach = MARTIAN_RADIUS + c.martian_clearance
        return [
            Boulder(f"martian-{name}", x, y, reach, True)
            for name, x, y in self.martian_feed.at(self.last_update or 0.0)
        ]

    def field(
        self, pose: Pose, goal: tuple[float, float], boulders: list[Boulder], facts: FactsLike
    ) -> NatField:
        """The NaT field: the goal (or the recovery path) with every boulder and its spin."""
        c = self.config
        given = self.beliefs.spins(facts)
        # The map but the martians is the same objects from one update to the next (see
        # ``obstacles``), and with the same spins it gives the same modifiers: only the
        # boulders that are new objects (the martians, each update) are looked at again.
        memo = self._field_memo
        same = (
            memo is not None
            and len(memo[0]) == len(boulders)
            and memo[2] == given
            and memo[1] == self.spins
        )
        changed = (
            list(itertools.compress(range(len(boulders)), map(operator.is_not, boulders, memo[0])))
            if same and memo is not None
            else []
        )
        candidates = [boulders[i] for i in changed] if same else boulders
        fresh = [b for b in candidates if b.name not in self.spins and b.name not in given]
        if fresh:
            from atlantis._core import assign_spins

            chosen = assign_spins(
                pose,
                goal,
                [(b.x, b.y, b.radius) for b in fresh],
                forced=c.forced_spins,
                length=c.length,
                width=c.width,
                min_turn_radius=c.min_turn_radius,
            )
            for b, (sign, _reason) in zip(fresh, chosen, strict=True):
                self.spins[b.name] = spin_name(sign)
        if same and not fresh and memo is not None:
            modifiers = list(memo[3]) if changed else memo[3]
            for i in changed:
                b = boulders[i]
                s = given.get(b.name, self.spins.get(b.name, "clockwise"))
                modifiers[i] = (b.x, b.y, b.radius, spin_sign(s))
        else:
            spins = [given.get(b.name, self.spins.get(b.name, "clockwise")) for b in boulders]
            modifiers = [
                (b.x, b.y, b.radius, spin_sign(s)) for b, s in zip(boulders, spins, strict=True)
            ]
        if not (same and not fresh and not changed):
            # Unchanged, the memo already holds these boulders, equal spins and modifiers
            # (copying ~200 of each every update was most of this method's own time).
            self._field_memo = (tuple(boulders), dict(self.spins), given, modifiers)
        along = self.recovery is not None and self.recovery_goal == goal
        substrate = (
            tuple(self.recovery) if along and self.recovery is not None else goal,
            along,
            (c.clearance, c.influence, c.lookahead),
        )
        made = self._field_made
        if same and not fresh and not changed and made is not None and made[0] == substrate:
            # The same modifiers and substrate: the same field (NatField is immutable).
            return made[1]
        if along:
            nat = NatField(
                modifiers,
                trajectory=self.recovery,
                trajectory_lookahead=2.0,
                clearance=c.clearance,
                influence=c.influence,
                lookahead=c.lookahead,
            )
        else:
            nat = NatField(
                modifiers,
                goal=goal,
                clearance=c.clearance,
                influence=c.influence,
                lookahead=c.lookahead,
            )
        self._field_made = (substrate, nat)
        return nat

    def plan_recovery(
        self,
        pose: Pose,
        goal: tuple[float, float],
        boulders: list[Boulder],
        wide: bool = True,
    ) -> list[tuple[float, float]]:
        """A grid path from the robot to the goal around everything it knows (5.3.3): on the
        box round the two ``grid_border`` wider, and if nothing connects them there (and
        ``wide``), on one three times as wide (the way round a long wall, the Arroyo's gully,
        may lie outside the first box)."""
        c = self.config
        clearance = c.width / 2 + 0.25
        obstacles = [(b.x, b.y, b.radius) for b in boulders if not _covers(b, goal, clearance)]
        borders = (c.grid_border, 3.0 * c.grid_border) if wide else (c.grid_border,)
        wider = self._widened(goal)
        if wider > 0.0:
            # The goal was reported blocked along the way this clearance gives (900 s without
            # progress, the same path again after each report): first a way with gaps as wide
            # as the gradient needs, else the narrow one as before.
            try:
                return self._grid_way(pose, goal, obstacles, (c.grid_border,), clearance + wider)
            except NavigationError:
                pass
        return self._grid_way(pose, goal, obstacles, borders, clearance)

    def _widened(self, goal: tuple[float, float]) -> float:
        """How much wider than the planner's clearance a way to ``goal`` is first sought:
        ``blocked_widen`` for each time it was reported blocked (at most three), 0 for a goal
        never reported blocked (or another than the last one reported)."""
        c = self.config
        if c.blocked_widen <= 0.0:
            return 0.0
        return c.blocked_widen * min(self._times_blocked(goal), 3)

    def _times_blocked(self, goal: tuple[float, float]) -> int:
        """How many times running ``goal`` (to within a metre) was reported blocked, 0 when
        the goal last reported blocked is another."""
        last = self.blocked_goal
        return last[1] if last is not None and math.dist(last[0], goal) <= 1.0 else 0

    def _grid_way(
        self,
        pose: Pose,
        goal: tuple[float, float],
        obstacles: list[tuple[float, float, float]],
        borders: tuple[float, ...],
        clearance: float,
    ) -> list[tuple[float, float]]:
        """The grid path on each box in turn, ``borders`` wider than the robot and the goal,
        the first that connects them; NavigationError when none does."""
        c = self.config
        xs = (pose[0], goal[0])
        ys = (pose[1], goal[1])
        for border in borders:
            bounds = self._inside_world(
                (min(xs) - border, min(ys) - border, max(xs) + border, max(ys) + border),
                xs,
                ys,
                clearance,
            )
            try:
                return grid_path(
                    (pose[0], pose[1]),
                    goal,
                    obstacles,
                    bounds,
                    cell=c.grid_cell,
                    clearance=clearance,
                    margin=0.8,
                    start_escape=c.length / 2 + c.mark_radius + 0.5,
                )
            except NavigationError:
                if border == borders[-1]:
                    raise
        raise AssertionError("unreachable")  # pragma: no cover

    def _inside_world(
        self,
        box: tuple[float, float, float, float],
        xs: tuple[float, float],
        ys: tuple[float, float],
        clearance: float,
    ) -> tuple[float, float, float, float]:
        """``box`` cut to ``world_bounds`` less ``clearance`` (the robot's centre no nearer a
        wall than the planner keeps it from a boulder), never so far that the robot or the
        goal falls outside it. Rocks and martians seed 20's way home from the green quarry
        was planned round the clutter outside the world's south-west corner, (-30.6, -3.5)
        among its points, and the robot followed it east until the tank ran dry."""
        world = self.config.world_bounds
        if world is None:
            return box
        if self.world_seen is not None:
            world = self.world_seen
        wx0, wy0, wx1, wy1 = world
        return (
            min(max(box[0], wx0 + clearance), min(xs)),
            min(max(box[1], wy0 + clearance), min(ys)),
            max(min(box[2], wx1 - clearance), max(xs)),
            max(min(box[3], wy1 - clearance), max(ys)),
        )

    def _read_world(self, facts: FactsLike) -> None:
        """The world's bounds where the odometry will find them, when a process posts them
        (the situation, from its reckoning): the odometry's frame turns and moves with the
        drift, and the told bounds, cut short of the walls, closed the apron between the
        clutter and a wall the robot believes metres further out."""
        generation = generation_of(facts, "world-bounds")
        if generation is not None and generation == self.world_read:
            return
        self.world_read = generation
        rows = list(facts.query(WORLD_BOUNDS_QUERY))
        if rows:
            row = rows[0]
            self.world_seen = (
                float(str(row["x0"])),
                float(str(row["y0"])),
                float(str(row["x1"])),
                float(str(row["y1"])),
            )

    def update(self, now: float, facts: FactsLike) -> Update:
        """One period of the navigation activity: the gradient, the tactical check, the
        strategic spin changes, and the parameters that carry them to the control layer."""
        c = self.config
        out = Update()
        pose = self.pose()
        goal = self.goal()
        # Seconds navigated since the last update (a gap while the process was stopped, say
        # between two goals, is not navigating).
        elapsed = 0.0 if self.last_update is None else min(max(now - self.last_update, 0.0), 1.0)
        self.last_update = now
        if c.world_bounds is not None:
            self._read_world(facts)
        sensed = self.sensed()
        fresh = sensed - self.contacts
        if fresh == {"held"} and sensed & {"front", "rear"}:
            # The wheels held against what a bumper already touches: the same contact.
            fresh = frozenset()
        self.contacts = sensed
        if not sensed & {"front", "rear"}:
            self.pinned = False
            self.away_reports = 0
        if self.reported:
            # The contact is reported; the primitive ends at its next poll.
            out.manoeuvre = "held"
            return out
        if fresh:
            self._report_contact(now, pose, fresh, facts, out)
            return out
        touching = sensed - {"tilted"}
        if touching and now - self.reported_at >= self._quiet_time(touching, sensed):
            # Still touching: the bumpers and the drive current are read twice a second, and
            # a touch that breaks and comes back between two readings is a new contact to
            # the world; a contact that lasts is reported again, so none goes unreported.
            if self._moving_away(touching, sensed):
                self.away_reports += 1
            self._report_contact(now, pose, touching, facts, out, lasting=True)
            return out
        if self._no_progress(now, elapsed, pose, goal, out):
            return out
        self._post_marks(out)
        boulders = self.obstacles(facts)
        in_check = (
            boulders if c.check_margin == c.max_margin else self.obstacles(facts, c.check_margin)
        )
        # The same boulder objects as at the last update (the kept map) are the same circles.
        checked = self._checked
        changed = (
            checked is None
            or len(checked) != len(in_check)
            or not all(map(operator.is_, in_check, checked))
        )
        if changed:
            self._checked = tuple(in_check)
            circles = [(b.x, b.y, b.radius) for b in in_check]
            changed = circles != self.last_map
            if changed:
                self.map.replace(circles)
                self.last_map = circles
        if c.plan_ahead and goal != self.last_goal:
            # 5.3.3: the path planner's output is the substrate NaT. A goal chosen among
            # several lies anywhere, often beyond what the robot has seen blocks (the Arroyo's
            # gully between C and A): the way is planned at once, not after 300 s without
            # progress along the straight gradient.
            self.replan = True
        elif (
            c.plan_ahead
            and changed
            and not self.replan
            and self._path_blocked(pose, goal, boulders)
        ):
            # What vision has found since blocks the path being followed (on the Arroyo, the
            # gully's shrubs in the gap the way from C to A was planned through): plan again
            # now, as the thesis's planner did, running beside the robot, rather than follow
            # the path into them until the progress watch gives up.
            out.asserts.append(f"(nav-path-blocked {_fmt(now)})")
            self.replan = True
        self.last_goal = goal
        if self.recovery is not None and self.recovery_goal != goal and self._slack_holds(goal):
            # The goal has crept (a chased martian): the path still leads there; its end
            # follows the goal.
            self.recovery = [*self.recovery[:-1], goal]
            self.recovery_goal = goal
        if self.replan or (self.recovery is not None and self.recovery_goal != goal):
            self.replan = False
            self._replan(pose, goal, boulders, out)
        nat = self.field(pose, goal, boulders, facts)
        if now - self.last_strategic >= c.strategic_period and self.recovery is None:
            self.last_strategic = now
            self._strategic(nat, pose, boulders, facts, out)
            nat = self.field(pose, goal, boulders, facts)
        # A manoeuvre under way runs to its end before the next plan.
        if self.manoeuvre is not None:
            if self._manoeuvre_done(now, pose):
                was_checked = self.manoeuvre.checked
                self._end_manoeuvre()
                # Only a motion the tactical planner checked with the path after it may be
                # followed unchecked; after a retreat or a retrace it plans again from here.
                self.commit = (pose[0], pose[1], c.horizon / 2) if was_checked else None
                self.replan = self.replan or not was_checked
            else:
                out.manoeuvre = self.manoeuvre.kind
                return out
        if self.retreat_curvature is not None:
            if "rear" not in sensed and self._retreat(now, pose, out):
                return out
            self.retreat_curvature = None
        if self.forward_first:
            # Along the gradient for ``retreat`` metres before the tactical planner may choose
            # to back up (it would back into what it has just touched), but not into what it
            # knows is ahead: there the tactical planner chooses at once.
            self.forward_first = False
            ahead = self._free_run(pose, 0.0, False, c.retreat)
            if ahead >= MIN_RETREAT:
                self.commit = (pose[0], pose[1], ahead)
        if (
            not self.trail
            or math.hypot(pose[0] - self.trail[-1][0], pose[1] - self.trail[-1][1]) >= 0.25
        ):
            self.trail = [*self.trail[-(TRAIL_POINTS - 1) :], pose]
        dx, dy, _hemmed = nat.gradient(pose[0], pose[1], pose[2])
        heading = math.atan2(dy, dx)
        self.face.set_parameter(c.heading_parameter, heading)
        if self.commit is not None:
            cx, cy, distance = self.commit
            # Driving on is away from what touches behind; anything else ends the commitment,
            # and so does a believed boulder within ``commit_reach`` of the way on.
            if (
                math.hypot(pose[0] - cx, pose[1] - cy) < distance
                and not sensed - {"rear"}
                and not self._commitment_meets(nat, pose)
            ):
                return out
            self.commit = None
        kind, value, _checked = self._tactical(nat, pose)
        if "rear" in sensed and "front" in sensed:
            # Touching ahead and behind: no move that does not push into one of them. Said once
            # (the primitive fails with blocked); then it drives on along the gradient, the
            # way it was going (the rear bumper is mostly the later touch, backing away).
            kind = "forward" if self.pinned else "pinned"
        elif "rear" in sensed and "tilted" in sensed and c.pinned_arc:
            # On a rock with a touch behind: HALT holds every drive but BACK-UP, so driving on
            # stands still (rocks and martians seed 2 stood so 3,800 s at (-5.0, 16.9)); a
            # back-up at full lock swings the rear along what it touches, off the rock.
            kind = "pinned-arc"
        elif "rear" in sensed:
            # Against something behind: never push into it (a contact that goes on cannot be
            # told from a new one); away from it is forward.
            kind = "forward"
        elif sensed and kind in ("forward", "blocked"):
            # Still against what it met (or on the rock): the way ahead is not open whatever
            # the map says, and HALT holds a tilted robot; back away first.
            kind = "retrace"
        elif "tilted" in sensed and kind == "skid-turn":
            # HALT holds a tilted robot against every drive but BACK-UP: a skid turn on the
            # rock stands still to its end, then the next (rocks and martians seed 12 stood
            # 1,000 s so on its way home, and ran dry).
            kind = "retrace"
        out.manoeuvre = kind
        if kind == "forward":
            self.face.set_parameter(c.status_parameter, self.STATUS_OK)
        elif kind == "back-up":
            k, _ = self.tactical.backing_arc(nat, pose, value)
            self._back_up(now, pose, out, "back-up", k, value, checked=True)
        elif kind == "skid-turn":
            shuffle = self.shuffle
            leg_time = shuffle.leg / c.cruise + 2.0 * c.cruise / 0.02
            # SKID-TURN's legs alternate from skid-start, backwards first: a start one leg
            # earlier makes the first leg the forward one.
            start = now - leg_time if shuffle.forward_first else now
            self.face.set_parameter("skid-start", start)
            self.face.set_parameter("skid-direction", 1.0 if shuffle.turn >= 0 else -1.0)
            self.face.set_parameter("skid-leg-time", leg_time)
            self.face.enable("skid-turn")
            self.face.set_parameter(c.status_parameter, self.STATUS_MANOEUVRING)
            self.manoeuvre = _Manoeuvre(
                "skid-turn", began=now, until_time=now + shuffle.legs * leg_time, checked=True
            )
            self.trail = []
            out.asserts.append(
                f"(nav-manoeuvre {shuffle.name(c.skid_leg)} {shuffle.legs} {_fmt(now)})"
            )
        elif kind == "retrace":
            self._retrace(now, pose, out)
        elif kind == "pinned-arc":
            self.pinned_side = -self.pinned_side
            curvature = self.pinned_side / c.min_turn_radius
            # A minute at most: pressed against what is behind it may not move at all. The
            # transcript gives the side it swings to, not the distance.
            self._back_up(
                now,
                pose,
                out,
                "pinned-arc",
                curvature,
                PINNED_ARC,
                until_time=now + 2.0 * PINNED_ARC / c.cruise,
                said=curvature,
            )
            self.replan = True
        elif kind == "pinned":
            self.pinned = True
            out.asserts.append(f"(nav-pinned {_fmt(now)})")
            self.face.set_parameter(c.status_parameter, self.STATUS_BLOCKED)
        else:
            # Nothing the tactical planner tried is clear: ask the grid planner for a way, and
            # meanwhile back along the way it came (clear: the robot has just been there)
            # rather than drive on into what the check found (once it has come a metre).
            out.asserts.append(f"(nav-blocked {_fmt(now)})")
            self.replan = self.replan or self._plan_stale(pose)
            back = self._blocked_back(pose) if c.blocked_near > 0.0 else None
            if back is not None:
                self._retrace(now, pose, out, *back)
            elif c.blocked_retreat and self._trail_length() >= 1.0:
                self.retreat_curvature = self._trail_curvature(pose)
                if not self._retreat(now, pose, out):
                    out.manoeuvre = "blocked"
        return out

    def _slack_holds(self, goal: tuple[float, float]) -> bool:
        """Whether ``goal`` is within ``goal_slack`` of the goal the recovery path was planned
        for (a martian chased walks a few centimetres an update; each grid search cost 14 ms,
        every update, on rocks and martians seed 2)."""
        slack = self.config.goal_slack
        return (
            slack > 0.0
            and self.planned_for is not None
            and math.dist(goal, self.planned_for) <= slack
        )

    def _plan_stale(self, pose: Pose) -> bool:
        """Whether a new grid path could differ from the one followed: the robot has moved
        ``blocked_replan_move`` from where it was planned, or the map has changed since (with
        ``blocked_replan_move`` 0, always)."""
        move = self.config.blocked_replan_move
        return (
            move <= 0.0
            or self.planned_from is None
            or self.planned_over is not self.last_map
            or math.dist(pose[:2], self.planned_from) >= move
        )

    def _quiet_time(self, touching: frozenset[str], sensed: frozenset[str]) -> float:
        """The seconds after a restart before a lasting contact is reported again:
        ``away_quiet`` while the robot moves away from it (on robbie/navigate seeds 4 and 8
        the touch broke and came back within a second of the move away beginning, and went
        on for 3 to 15 s; 45 s of quiet hid those new contacts), else ``contact_repeat``
        (never, with ``contact_repeat`` 0; with ``away_repeat`` still ``away_quiet`` while it
        moves away)."""
        c = self.config
        away = self._moving_away(touching, sensed)
        if c.contact_repeat > 0.0:
            return min(c.away_quiet, c.contact_repeat) if away else c.contact_repeat
        # Reported once, unless ``away_repeat``: then again while it moves away (rocks and
        # martians seeds 7 and 13, 0.5 to 0.9 s into the first move after a restart). With
        # ``away_once`` only the first move away is cut so: a bumper still on after that
        # report has not let go, and cutting every retreat 2.5 s in (then 20 s looking
        # again) moved rocks and martians seed 2 4 cm a cycle for 1,400 s.
        if c.away_once and self.away_reports >= 1:
            return math.inf
        return c.away_quiet if c.away_repeat and away else math.inf

    def _moving_away(self, touching: frozenset[str], sensed: frozenset[str]) -> bool:
        """Whether the robot is moving away from what touches it: backing up from a touch
        ahead, or driving on from one behind (committed to a clear run; with ``away_repeat``
        also uncommitted, since with no manoeuvre a touch behind always drives on, unless
        HALT holds a tilted robot). Reporting that lasting
        contact again would stop the move that ends it (on robbie/mars_goals seed 1 a touch
        ahead was reported every 6 s for 80 s, each report cutting the retreat short, while
        the body slid 2.5 m sideways along the boulder, a slide the wheels do not count).
        (Driving on from a touch behind counted only when committed to a clear run ahead:
        rocks and martians seed 16 drove on uncommitted, what it knew ahead too near for a
        commitment, with the rear bumper on for 10 s, and the world's touch, broken and remade
        1.75 s after the restart, went unreported, three times.)"""
        m = self.manoeuvre
        if "front" in touching and "rear" not in touching:
            return m is not None and m.kind == "back-up"
        if "rear" in touching and "front" not in touching:
            uncommitted = self.config.away_repeat and "tilted" not in sensed
            return m is None and (self.commit is not None or uncommitted)
        return False

    def _free_run(self, pose: Pose, curvature: float, backwards: bool, distance: float) -> float:
        """How far the footprint can move from ``pose`` along an arc of ``curvature``
        (forwards, or backwards) before it meets a believed boulder or mark, up to
        ``distance``, in quarter metres; what the footprint already overlaps is left out
        (it is what was touched, and moving away from it is judged without it)."""
        check, overlapped = self._check_without_overlapped(pose)
        step = 0.25
        sign = -1.0 if backwards else 1.0
        poses: list[Pose] = []
        x, y, h = pose
        travelled = 0.0
        while travelled < distance - 1e-9:
            ds = min(step, distance - travelled)
            # Backwards the body turns the other way for the same wheels (dθ = -ds·κ).
            h += sign * ds * curvature
            x += sign * ds * math.cos(h)
            y += sign * ds * math.sin(h)
            travelled += ds
            poses.append((x, y, h))
        hit = self._first_hit(pose, poses, check, overlapped)
        if hit is None:
            return distance
        return hit * step

    def _blocked_back(self, pose: Pose) -> tuple[float, float] | None:
        """With ``blocked_near``: when nothing the tactical planner tries is clear and what it
        believes ahead is nearer than that, the arc and the distance to back instead of
        driving on into it, as far as the map leaves clear behind (at most the retrace's
        length, at least ``MIN_RETREAT``); None when it is further, or nothing is clear
        behind either (then it drives on, as without the option: backing into what is behind
        met it again and again, seeds 14 and 15)."""
        near = self.config.blocked_near
        if self._free_run(pose, 0.0, False, near) >= near:
            return None
        curvature, run = self._clearest_back(pose)
        if run < MIN_RETREAT:
            return None
        return curvature, run

    def _retrace(
        self,
        now: float,
        pose: Pose,
        out: Update,
        curvature: float | None = None,
        distance: float = RETRACE,
    ) -> None:
        """Held or tilted with no checked way out: back up along the way it came, the one
        thing the robot can always do (5.3), and look again from there. (Backing no further
        than the believed map leaves clear was tried: navigate 1-20 went from 44 to 42
        contacts, but mars_goals seed 1 was led into a pocket, 2 -> 13 contacts.) From a block
        with ``blocked_near``, ``curvature`` and ``distance`` are ``_blocked_back``'s."""
        if curvature is None:
            curvature = self._retrace_curvature(pose) if self.config.retrace_arcs else 0.0
        self._back_up(now, pose, out, "retrace", curvature, distance)
        self.replan = True

    def _back_up(
        self,
        now: float,
        pose: Pose,
        out: Update,
        kind: str,
        curvature: float,
        distance: float,
        checked: bool = False,
        until_time: float = 0.0,
        said: float | None = None,
    ) -> None:
        """Start backing ``distance`` metres along an arc of ``curvature``: the tactical
        planner's back-up (``checked``: checked with the path after it, which the robot then
        follows), the retreat, the retrace or the pinned arc (``kind``, as the transcript names
        it; unchecked, so the tactical planner looks again at its end). ``until_time`` ends it
        by then however far it got (0: no limit); the transcript line gives ``said`` (the
        distance by default)."""
        c = self.config
        self.face.set_parameter("back-curvature", curvature)
        self.face.enable("back-up")
        self.face.set_parameter(c.status_parameter, self.STATUS_MANOEUVRING)
        self.manoeuvre = _Manoeuvre(
            "back-up",
            began=now,
            until_distance=distance,
            until_time=until_time,
            start=(pose[0], pose[1]),
            checked=checked,
        )
        self.trail = []
        out.manoeuvre = kind
        shown = distance if said is None else said
        out.asserts.append(f"(nav-manoeuvre {kind} {_fmt(shown)} {_fmt(now)})")

    def _clearest_back(self, pose: Pose) -> tuple[float, float]:
        """The backing arc (straight, or full or half lock either side) that the believed
        map leaves clear furthest, up to the retrace's length, and how far: straight on a
        tie."""
        lock = 1.0 / self.config.min_turn_radius
        best, best_run = 0.0, self._free_run(pose, 0.0, True, RETRACE)
        if best_run >= RETRACE:
            return best, best_run
        for k in (lock, -lock, lock / 2, -lock / 2):
            run = self._free_run(pose, k, True, RETRACE)
            if run > best_run + 1e-9:
                best, best_run = k, run
        return best, best_run

    def _retrace_curvature(self, pose: Pose) -> float:
        """The wheels for a retrace: the clearest way back (the retrace backs its full
        length whatever the map says: backing less led into pockets)."""
        lock = 1.0 / self.config.min_turn_radius
        best, best_run = self._clearest_back(pose)
        if best_run < MIN_RETREAT:
            # Every way back meets what it believes behind: full lock, each time to the other
            # side, swings the rear along it (straight back met it again and again: seed 5
            # stood on a rock with a boulder behind for 700 s, 15 touches).
            self.pinned_side = -self.pinned_side
            return self.pinned_side * lock
        return best

    def _trail_length(self) -> float:
        """How far the robot has driven forward since the last manoeuvre (as kept)."""
        return sum(math.dist(a[:2], b[:2]) for a, b in itertools.pairwise(self.trail))

    def _retreat(self, now: float, pose: Pose, out: Update) -> bool:
        """Back away from the contact along the way it came (5.3: "the only thing the robot
        can do is to back up along its previous path"): the arc it drove forward, reversed,
        before any turn (an arc at full lock swings the front corner into what it touched)."""
        c = self.config
        curvature = self.retreat_curvature or 0.0
        self.retreat_curvature = None
        # No further than what it knows behind allows: in a pocket, backing the whole way
        # met what was behind, and driving on again what was ahead, for hours (mars_goals
        # seed 1, with the gyro's heading).
        distance = self._free_run(pose, curvature, True, c.retreat)
        if distance < MIN_RETREAT:
            out.asserts.append(f"(nav-no-retreat {_fmt(distance)} {_fmt(now)})")
            return False
        self._back_up(now, pose, out, "retreat", curvature, distance)
        return True

    def _no_progress(
        self, now: float, elapsed: float, pose: Pose, goal: tuple[float, float], out: Update
    ) -> bool:
        """Watch the progress to the goal, and escalate when there is none: after
        ``progress_time`` seconds without the distance falling by ``progress_distance``, a
        grid recovery path over everything known; after twice that, the older marks are
        forgotten and the path planned again; after three times, the goal is reported
        blocked (``nav-status`` 1, ``(nav-goal-blocked x y t)``), which fails the primitive
        so that the mission can choose another goal or plan again. True when it reported."""
        c = self.config
        distance = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if self.progress_path != self.path_serial:
            # Round a wall the straight distance grows before it falls: while the robot
            # follows a recovery path, each stage allows as much longer as the path is than
            # the straight line (up to three times) when it was planned. (Measuring the way
            # left along the paths instead let every replan, a metre shorter or longer, pass
            # for progress.)
            self.progress_path = self.path_serial
            along = self._distance_to_go(pose, goal)
            self.detour = min(max(along / max(distance, 1e-6), 1.0), 3.0)
        if self.progress_goal != goal or distance <= self.progress_best - c.progress_distance:
            self.progress_goal = goal
            self.progress_best = distance
            self.progress_seconds = 0.0
            self.progress_stage = 0
            self.progress_touches = []
            return False
        self.progress_seconds += elapsed
        detour = self.detour if self.recovery is not None and self.recovery_goal == goal else 1.0
        stage = int(self.progress_seconds // (c.progress_time * detour))
        jammed = 0 < c.contacts_blocked <= len(self.progress_touches)
        if jammed:
            # Touching again and again with no progress between: the way is blocked, as far
            # as the robot can tell, however little time the watch has counted.
            stage = max(stage, 3)
        if stage <= self.progress_stage:
            return False
        self.progress_stage = stage
        if jammed and c.jam_mark > 0.0 and self.progress_touches:
            # The clutter met again and again, marked so that the next way goes round it.
            jx = sum(p[0] for p in self.progress_touches) / len(self.progress_touches)
            jy = sum(p[1] for p in self.progress_touches) / len(self.progress_touches)
            self.mark_serial += 1
            self.marks.append(Boulder(f"jam{self.mark_serial}", jx, jy, c.jam_mark, sensed=True))
            self._post_marks(out)
        out.asserts.append(
            f"(nav-no-progress {stage} {_fmt(self.progress_best)} {_fmt(distance)} {_fmt(now)})"
        )
        if stage == 1:
            self.replan = True
            return False
        if stage == 2:
            self._forget_older_marks(out)
            self.replan = True
            return False
        # The goal is blocked, as far as the robot can tell: say so once, and give the next
        # start as long again before saying it again.
        self.progress_seconds = 0.0
        self.progress_stage = 0
        self.progress_touches = []
        self._end_manoeuvre()
        self.commit = None
        self.reported = True
        self.replan = True
        self.face.set_parameter(c.status_parameter, self.STATUS_BLOCKED)
        out.asserts.append(f"(nav-goal-blocked {_fmt(goal[0])} {_fmt(goal[1])} {_fmt(now)})")
        self.blocked_goal = (goal, self._times_blocked(goal) + 1)
        out.manoeuvre = "held"
        return True

    def _rest_of_path(self, pose: Pose, goal: tuple[float, float]) -> list[tuple[float, float]]:
        """The way left to the goal: from the recovery path's point nearest the robot along
        the rest of it to the goal, when the robot follows one; else the goal alone."""
        path = self.recovery if self.recovery_goal == goal else None
        if not path:
            return [goal]
        points = [*path, goal] if math.dist(path[-1], goal) > 1e-6 else list(path)
        best = (math.inf, 0, (pose[0], pose[1]))
        for i, ((ax, ay), (bx, by)) in enumerate(itertools.pairwise(points)):
            dx, dy = bx - ax, by - ay
            length2 = dx * dx + dy * dy
            t = 0.0
            if length2 > 0.0:
                t = max(0.0, min(1.0, ((pose[0] - ax) * dx + (pose[1] - ay) * dy) / length2))
            near = (ax + t * dx, ay + t * dy)
            d = math.hypot(pose[0] - near[0], pose[1] - near[1])
            if d < best[0]:
                best = (d, i, near)
        if not math.isfinite(best[0]):
            return [goal]
        _d, i, near = best
        return [near, *points[i + 1 :]]

    def _distance_to_go(self, pose: Pose, goal: tuple[float, float]) -> float:
        """How far the robot has left to go: along the recovery path from its nearest point
        when it follows one (round a wall the straight distance grows before it falls), else
        straight to the goal."""
        rest = self._rest_of_path(pose, goal)
        return math.dist(pose[:2], rest[0]) + sum(
            math.dist(a, b) for a, b in itertools.pairwise(rest)
        )

    def _path_blocked(self, pose: Pose, goal: tuple[float, float], boulders: list[Boulder]) -> bool:
        """Whether a believed boulder or mark lies on the rest of the recovery path being
        followed, closer to it than half the robot's width (what the footprint already
        overlaps, and what covers the goal, left out, as in the planner)."""
        if self.recovery is None or self.recovery_goal != goal:
            return False
        rest = self._rest_of_path(pose, goal)
        half = self.config.width / 2
        overlapped = set(self._overlapping(pose))
        for b in boulders:
            if _covers(b, goal, half + 0.25) or (b.x, b.y, b.radius) in overlapped:
                continue
            for a, e in itertools.pairwise(rest):
                if _segment_distance((b.x, b.y), a, e) < b.radius + half:
                    return True
        return False

    def _forget_older_marks(self, out: Update) -> None:
        """Forget every mark but the newest contact's (they are approximate, and enough of
        them wall the robot in where the boulders leave a way), retracting their facts."""
        older = self.marks[: self.newest_marks]
        if not older:
            return
        for m in older:
            out.retracts.append(f"(impassable {m.name} ?x ?y ?r)")
        out.asserts.append(f"(nav-forgot-marks {len(older)})")
        self.marks = self.marks[self.newest_marks :]
        self.posted_marks = max(0, self.posted_marks - len(older))
        self.newest_marks = 0

    def _tactical(self, nat: NatField, pose: Pose) -> tuple[str, float, list[Pose]]:
        """The tactical planner's choice, each candidate checked against the FCL map before it
        is committed to: forward, the shortest clear back-up, a skid turn, or blocked."""
        c = self.config
        forward = self.tactical.project(nat, pose, c.horizon)
        hit = self.map.first_hit(forward)
        if hit is None:
            return ("forward", 0.0, forward)
        check, overlapped = self._check_without_overlapped(pose)
        distance = 1.0
        while distance <= c.max_backup + 1e-9:
            _k, arc = self.tactical.backing_arc(nat, pose, distance)
            after = self.tactical.project(nat, arc[-1] if arc else pose, c.horizon)
            if self._first_hit(pose, [*arc, *after], check, overlapped) is None:
                return ("back-up", distance, [*arc, *after])
            distance += 1.0
        # The thesis's shuffle first (a metre back, then forwards); with ``forward_shuffles``
        # the others only where it is not clear: starting forwards, then with half legs
        # (TacticalPlanner.shuffles). Those may never reach deeper into a circle the robot
        # overlaps: right after a touch ahead, a first leg forwards drove into the boulder just
        # touched, again and again (the Arroyo's seed 15: 60 collisions against 2).
        for n, (forward_first, leg) in enumerate(self.tactical.shuffles):
            turn, legs, shuffle = self.tactical.shuffle(nat, pose, 16, leg, forward_first)
            after = self.tactical.project(nat, shuffle[-1] if shuffle else pose, c.horizon)
            deeper = None if n == 0 else True
            if self._first_hit(pose, [*shuffle, *after], check, overlapped, deeper) is None:
                self.shuffle = _Shuffle(turn, legs, leg, forward_first)
                return ("skid-turn", float(legs), [*shuffle, *after])
        return ("blocked", 0.0, forward)

    def _commitment_meets(self, nat: NatField, pose: Pose) -> bool:
        """Whether the way on from ``pose`` meets a believed boulder within ``commit_reach``
        (never, with it 0). A commitment was checked from where it began, along the field of
        then: the path planned again since, a circle vision has fitted since, or the drive's
        own curve may lead it into one (rocks and martians seeds 6, 11, 12 and 18 met the
        boulder at (-22.9, 13.6), which they had seen, committed to a way on)."""
        reach = self.config.commit_reach
        if reach <= 0.0:
            return False
        ahead = self.tactical.project(nat, pose, reach)
        # Clear of the whole map is clear of the checked part and of every circle overlapped
        # (reaching deeper into one overlaps it): the common case, without finding which
        # circles the footprint overlaps (a pass over the map, most of the check's time).
        if self.map.first_hit(ahead) is None:
            return False
        check, overlapped = self._check_without_overlapped(pose)
        if not overlapped:
            # The check is the whole map, which the way on has just been found to meet.
            return True
        return self._first_hit(pose, ahead, check, overlapped) is not None

    def _check_without_overlapped(
        self, pose: Pose
    ) -> tuple[BoulderMap, list[tuple[float, float, float]]]:
        """The map a motion from ``pose`` is checked against, and the believed circles the
        footprint at ``pose`` overlaps, which it leaves out. The robot cannot be inside a
        boulder: a belief it overlaps (a mark, a fitted circle) is approximate, so moving away
        from it is judged without it."""
        c = self.config
        overlapping = self._overlapping(pose)
        if not overlapping:
            return self.map, overlapping
        # Pressed against a boulder, the robot asks for the same map update after update
        # (rocks and martians seed 7 built 5,500 maps in 10,000 s, a sixth of the navigator's
        # time).
        kept = self._without_overlapped
        if kept is not None and kept[0] is self.last_map and kept[1] == overlapping:
            return kept[2], overlapping
        check = BoulderMap(c.length, c.width, margin=c.margin)
        check.replace([b for b in self.last_map if b not in overlapping])
        self._without_overlapped = (self.last_map, overlapping, check)
        return check, overlapping

    def _overlapping(self, pose: Pose) -> list[tuple[float, float, float]]:
        """The believed circles the footprint at ``pose`` already meets (exact geometry)."""
        c = self.config
        x, y, _ = pose
        # No circle further than this from the centre along either axis can meet the body.
        reach = math.hypot(c.length / 2, c.width / 2) + c.margin
        return [
            b
            for b in self.last_map
            if abs(b[0] - x) <= b[2] + reach
            and abs(b[1] - y) <= b[2] + reach
            and self._depth(pose, b) > 0.0
        ]

    def _depth(self, pose: Pose, circle: tuple[float, float, float]) -> float:
        """How far the footprint at ``pose`` reaches into ``circle`` grown by the margin
        (negative: how far it stays clear of it)."""
        c = self.config
        x, y, h = pose
        bx, by, r = circle
        cos_h, sin_h = math.cos(h), math.sin(h)
        lx = cos_h * (bx - x) + sin_h * (by - y)
        ly = -sin_h * (bx - x) + cos_h * (by - y)
        ex = max(abs(lx) - c.length / 2, 0.0)
        ey = max(abs(ly) - c.width / 2, 0.0)
        return r + c.margin - math.hypot(ex, ey)

    def _first_hit(
        self,
        pose: Pose,
        poses: list[Pose],
        check: BoulderMap,
        overlapped: list[tuple[float, float, float]],
        deeper: bool | None = None,
    ) -> int | None:
        """The first of ``poses`` (a motion from ``pose``) that meets ``check``, the map
        without ``overlapped``, what the footprint at ``pose`` overlaps (both as
        ``_check_without_overlapped`` gives them); with ``deeper`` (by default
        ``overlap_deeper``), also the first that reaches deeper into one of those than the
        motion has been so far (moving away from a belief it overlaps is clear, backing or
        driving on into it is not: the retrace and the checked back-up met, from inside its
        circle, the boulder they had just touched, and the way on after a back-up the one
        touched ahead)."""
        if not poses:
            return None
        hit = check.first_hit(poses)
        if not (self.config.overlap_deeper if deeper is None else deeper):
            return hit
        for circle in overlapped:
            # Once clear of it, the circle is like any other: any overlap again meets it.
            allowed = max(self._depth(pose, circle), 0.0)
            for i, p in enumerate(poses if hit is None else poses[:hit]):
                depth = self._depth(p, circle)
                if depth > allowed + 1e-3:
                    hit = i
                    break
                allowed = max(min(allowed, depth), 0.0)
        return hit

    def _manoeuvre_done(self, now: float, pose: Pose) -> bool:
        m = self.manoeuvre
        assert m is not None
        if m.kind == "back-up":
            travelled = math.hypot(pose[0] - m.start[0], pose[1] - m.start[1])
            # Only a touch behind (or the wheels held) ends it early: a touch ahead that goes
            # on while it backs away is what it is backing away from.
            behind = self.sensed() & {"rear", "held"}
            # A back-up with a time limit (off a rock, pressed against what is behind) ends
            # then however far it came.
            timed_out = m.until_time > 0.0 and now >= m.until_time
            return travelled >= m.until_distance or (travelled > 0.3 and bool(behind)) or timed_out
        return now >= m.until_time

    def _replan(
        self, pose: Pose, goal: tuple[float, float], boulders: list[Boulder], out: Update
    ) -> None:
        older = self.marks[: self.newest_marks]
        # A search that found no way is as stale as one that found a way.
        self.planned_from = (pose[0], pose[1])
        self.planned_over = self.last_map
        try:
            # The wider grid only once no older mark is left to forget: forgetting opens the
            # near way more often than a long way round does.
            path = self.plan_recovery(pose, goal, boulders, wide=not older)
        except NavigationError as err:
            if not older:
                # No way round what it believes: it follows the goal's gradient, and the
                # progress watch reports the goal blocked if that leads nowhere (failing at
                # once made every restart fail again, a failure every few seconds for hours).
                if self.recovery is not None or not self.said_no_path:
                    out.asserts.append(f'(nav-no-path "{err}")')
                self.said_no_path = True
                if self.recovery is not None:
                    self.path_serial += 1
                self.recovery = None
                return
            # The marks are approximate (a circle where a bumper or the inclinometers said),
            # and enough of them wall the robot in where the boulders leave a way: the older
            # ones are forgotten, the newest contact's kept, and the planner asked again.
            forgotten = {m.name for m in older}
            self._forget_older_marks(out)
            kept = [b for b in boulders if b.name not in forgotten]
            self._replan(pose, goal, kept, out)
            return
        if len(path) < 2:
            # A goal in the robot's own cell (a goal kept where Robbie stood) is a path of
            # one point, and a trajectory needs two: it starts where the robot is.
            path = [(pose[0], pose[1]), *path]
        self.recovery = path
        self.recovery_goal = goal
        self.planned_for = goal
        self.said_no_path = False
        self.path_serial += 1
        # The path says which way round each boulder it passes: the spins follow it, so that
        # the gradient does not lead round the other side (the corridor planner's are kept).
        sides = sides_of_path(path, [(b.x, b.y) for b in boulders])
        for b, side in zip(boulders, sides, strict=True):
            self.spins[b.name] = side
        out.retracts.append("(recovery-path ?n)")
        out.asserts.append(f"(recovery-path {len(path)})")

    def _strategic(
        self, nat: NatField, pose: Pose, boulders: list[Boulder], facts: FactsLike, out: Update
    ) -> None:
        """The strategic planner's spin changes, applied to the spins the navigator chose
        (the corridor planner's constraints are kept)."""
        given = self.beliefs.spins(facts)
        for index, sign, length in suggest_spins(nat, pose):
            b = boulders[index]
            if b.name in given:
                continue
            self.spins[b.name] = spin_name(sign)
            out.asserts.append(f"(spin-proposal {b.name} {spin_name(sign)} {_fmt(length)})")
