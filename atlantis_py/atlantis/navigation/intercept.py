"""Chasing a martian for a photograph (Gat 1991, 5.4.3: "computing martian intercept
trajectories"; "the opportunity to photograph one must be seized when it arises").

The robot knows the martians only through the orbiter's feed (``face.martians()``, declared in
its robot file: each report is ``delay`` seconds old and noisy). :class:`Interceptor` keeps the
last two reports of its target, estimates its velocity from them, predicts where it is now and
where the robot, at its top speed, can meet it; it writes that point to the goal channels the
navigator steers to (``goal-x``, ``goal-y``), turns the camera toward the predicted martian once
it is near, and takes the photograph (``face.photograph()``) when the prediction is within the
camera's reach and the head has had a cycle to turn. After the photograph it holds the goal
where the robot stands, so the navigation primitive that drives it succeeds. It never reads
the world face.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol

from atlantis.engines import Post, UpdateComputation
from atlantis.martian_tracks import MartianTrack
from atlantis.navigation.beliefs import FactsLike
from atlantis.navigation.errors import finite_numbers, refusal, refuse_bad_settings, shown

__all__ = [
    "CAMERA_PATTERN",
    "InterceptConfig",
    "Interceptor",
    "InterceptorComputation",
    "InterceptorFactory",
    "intercept_builder",
    "intercept_point",
]

Point = tuple[float, float]


def _refuse_unknown_uncatchable(uncatchable: object) -> None:
    """Refuse an ``uncatchable`` that names no way of meeting a martian the robot cannot
    catch, with a code, as every other refused setting of the chase is."""
    if uncatchable not in ("horizon", "closest"):
        raise refusal(
            f"the interceptor's uncatchable must be 'horizon' or 'closest', got {uncatchable!r}",
            "unknown_choice",
        )


def intercept_point(
    robot: Point,
    martian: Point,
    velocity: Point,
    speed: float,
    horizon: float = 3600.0,
    uncatchable: str = "horizon",
) -> tuple[Point, float]:
    """Where and in how many seconds a robot at ``robot`` moving at ``speed`` meets a martian
    at ``martian`` moving at ``velocity``: the earliest t with |m + v t - r| = speed t (the
    quadratic's smallest positive root). When it cannot catch it by ``horizon``:
    ``uncatchable = "horizon"``, where the martian will be then; ``"closest"``, where the
    martian will be when the gap the robot cannot close, |m + v t - r| - speed t, is least
    over [0, horizon] (a faster martian crossing ahead is met on its path, one fleeing is
    followed where it is now), so the goal stays near the martian's path, not an hour along it.
    """
    _refuse_unknown_uncatchable(uncatchable)
    dx, dy = martian[0] - robot[0], martian[1] - robot[1]
    vx, vy = velocity
    a = vx * vx + vy * vy - speed * speed
    b = 2.0 * (dx * vx + dy * vy)
    c = dx * dx + dy * dy
    roots: list[float] = []
    if abs(a) < 1e-12:
        if abs(b) > 1e-12:
            roots = [-c / b]
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            s = math.sqrt(disc)
            roots = [(-b - s) / (2.0 * a), (-b + s) / (2.0 * a)]
    times = sorted(t for t in roots if t >= 0.0)
    if times and times[0] <= horizon:
        t = times[0]
    elif uncatchable == "horizon":
        t = horizon
    else:
        t = _least_gap(dx, dy, vx, vy, speed, horizon)
    return (martian[0] + vx * t, martian[1] + vy * t), t


def _least_gap(dx: float, dy: float, vx: float, vy: float, speed: float, horizon: float) -> float:
    """The t in [0, horizon] where |d + v t| - speed t is least: the function is convex (a
    norm of an affine map less a linear one), so a golden-section search finds it."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0

    def gap(t: float) -> float:
        return math.hypot(dx + vx * t, dy + vy * t) - speed * t

    lo, hi = 0.0, max(horizon, 0.0)
    for _ in range(80):
        m1, m2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if gap(m1) <= gap(m2):
            hi = m2
        else:
            lo = m1
    return (lo + hi) / 2.0


class InterceptFace(Protocol):
    """What the interceptor uses of the robot face."""

    @property
    def time(self) -> float: ...

    def sensor(self, interface: str) -> float: ...

    def set_parameter(self, name: str, value: float) -> None: ...

    def martians(self) -> list[tuple[str, float, float, float]]: ...

    def photograph(self) -> list[str] | None: ...


@dataclass(frozen=True)
class InterceptConfig:
    """Robbie's defaults: 2 m a minute, a photograph reaching 10 m (robot.toml's photo_range);
    the shot is taken within ``reach_margin`` of that reach, for the feed's noise and delay;
    another martian is chased instead only when it is ``switch_margin`` metres nearer; the
    head is turned to the martian (taken from the camera aimer) within ``aim_range``.

    ``horizon`` and ``uncatchable``: how far ahead a meeting is sought and where the robot
    heads when there is none (:func:`intercept_point`). ``track_window``: the velocity is
    fitted by least squares to the reports of the last so many seconds (0: from the last two,
    whose 0.5 m noise over 30 s gives a velocity as uncertain as Robbie's speed); a report
    more than ``turn_tolerance`` m off the fitted line is a turn, and the fit starts afresh.
    """

    target: str | None = None
    speed: float = 0.0333
    photo_range: float = 10.0
    reach_margin: float = 0.7
    pose_sensors: tuple[str, str, str] = ("_odo_x", "_odo_y", "_odo_heading")
    goal_channels: tuple[str, str] = ("goal-x", "goal-y")
    pan_parameter: str = "camera-pan"
    pan_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    switch_margin: float = 3.0
    aim_range: float = 20.0
    horizon: float = 3600.0
    uncatchable: str = "horizon"
    track_window: float = 0.0
    turn_tolerance: float = 2.0

    def __post_init__(self) -> None:
        """Refuse settings no chase could have: an unknown ``uncatchable``, a number that is
        not finite or is negative, a zero speed, reach or horizon, pan limits out of order."""
        _refuse_unknown_uncatchable(self.uncatchable)
        refuse_bad_settings(self, "interceptor", _POSITIVE_SETTINGS)
        limits = self.pan_limits
        if not finite_numbers(limits, 2) or not limits[0] < limits[1]:
            raise refusal(
                f"the interceptor's pan_limits must be two finite angles, the lower first, "
                f"got {shown(limits)!r}",
                "bad_limits",
            )


#: The interceptor's settings that must be above 0.
_POSITIVE_SETTINGS = frozenset(
    {"speed", "photo_range", "reach_margin", "aim_range", "horizon", "turn_tolerance"}
)


@dataclass
class Interceptor:
    """One chase; ``photographed`` names what the camera caught, ``attempts`` counts shots."""

    face: InterceptFace
    config: InterceptConfig = InterceptConfig()
    tracks: dict[str, MartianTrack] = field(default_factory=dict)
    photographed: list[str] = field(default_factory=list)
    attempts: int = 0
    # The martian the head is turned to, None while the camera aimer may have it.
    aiming_at: str | None = None
    _aimed: bool = False
    _chasing: str | None = None
    _stay: Point | None = None
    # Each martian's reports since its last turn (x, y, seen), when ``track_window`` is set.
    _reports: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)

    def _observe(self) -> None:
        window = self.config.track_window
        for name, x, y, seen in self.face.martians():
            old = self.tracks.get(name)
            if window <= 0.0:
                self.tracks[name] = (
                    MartianTrack(x, y, seen) if old is None else old.then(x, y, seen)
                )
                continue
            reports = self._reports.setdefault(name, [])
            if reports and seen <= reports[-1][2]:
                continue
            if len(reports) >= 2:
                line = _fitted(reports)
                px, py = line.at(seen)
                if math.hypot(x - px, y - py) > self.config.turn_tolerance:
                    reports.clear()  # a turn: the reports before it follow the old line
            reports.append((x, y, seen))
            while len(reports) > 2 and seen - reports[0][2] > window:
                reports.pop(0)
            self.tracks[name] = _fitted(reports)

    def target(self, here: Point, now: float) -> str | None:
        """The martian chased: the configured one, else the one predicted nearest; the one
        chased last is kept unless another is nearer by more than ``switch_margin``, so that
        two martians at about the same distance do not swing the goal between them."""
        if self.config.target is not None:
            wanted = self.config.target
            # A planner names a martian in its own alphabet (martian_1 for martian-1).
            found = [n for n in sorted(self.tracks) if wanted in (n, n.replace("-", "_"))]
            return found[0] if found else None
        best: tuple[float, str] | None = None
        for name, t in sorted(self.tracks.items()):
            d = math.dist(here, self.predict(t, now))
            if best is None or d < best[0]:
                best = (d, name)
        if best is None:
            return None
        kept = self.tracks.get(self._chasing) if self._chasing is not None else None
        if kept is not None:
            if math.dist(here, self.predict(kept, now)) <= best[0] + self.config.switch_margin:
                return self._chasing
        self._chasing = best[1]
        return best[1]

    @staticmethod
    def predict(track: MartianTrack, now: float) -> Point:
        """Where the track says the martian is now (the report is late)."""
        return track.at(now)

    def update(self, now: float) -> list[str]:
        """One period: read the feed, steer, aim, shoot. Returns the facts to post."""
        c = self.config
        px, py, ph = c.pose_sensors
        here = (self.face.sensor(px), self.face.sensor(py))
        heading = self.face.sensor(ph)
        gx, gy = c.goal_channels
        if self.photographed:
            # Where it stood at the photograph, held: a goal following the robot inches away
            # every update, and the navigator kept replanning to it.
            if self._stay is None:
                self._stay = here
            self.face.set_parameter(gx, self._stay[0])
            self.face.set_parameter(gy, self._stay[1])
            self.aiming_at = None
            return []
        self._observe()
        name = self.target(here, now)
        if name is None:
            return []
        track = self.tracks[name]
        now_at = self.predict(track, now)
        meet, _ = intercept_point(
            here, now_at, (track.vx, track.vy), c.speed, c.horizon, c.uncatchable
        )
        self.face.set_parameter(gx, meet[0])
        self.face.set_parameter(gy, meet[1])
        distance = math.dist(here, now_at)
        bearing = math.atan2(now_at[1] - here[1], now_at[0] - here[0]) - heading
        pan = math.atan2(math.sin(bearing), math.cos(bearing))
        lo, hi = c.pan_limits
        if distance > c.aim_range:
            self._aimed = False
            self.aiming_at = None
            return []
        self.aiming_at = name
        self.face.set_parameter(c.pan_parameter, min(max(pan, lo), hi))
        out: list[str] = []
        if self._aimed and distance <= c.photo_range * c.reach_margin:
            self.attempts += 1
            pictured = self.face.photograph() or []
            out.append(f"(photo-attempt {name} {now:.1f})")
            if pictured:
                self.photographed.extend(pictured)
                out += [f"(photographed {m} {now:.1f})" for m in pictured]
        # A shot waits an update after the head is turned (the pan reaches the actuator at the
        # next control cycle), and a martian beyond the head's limits cannot be aimed at.
        self._aimed = lo <= pan <= hi
        return out


def _fitted(reports: list[tuple[float, float, float]]) -> MartianTrack:
    """A track through ``reports`` (x, y, seen; oldest first): the least-squares line's place
    at the newest report's time and its velocity."""
    x, y, seen = reports[-1]
    if len(reports) == 1:
        return MartianTrack(x, y, seen)
    ts = [r[2] for r in reports]
    tm = sum(ts) / len(ts)
    xm = sum(r[0] for r in reports) / len(reports)
    ym = sum(r[1] for r in reports) / len(reports)
    spread = sum((t - tm) ** 2 for t in ts)
    vx = sum((r[2] - tm) * (r[0] - xm) for r in reports) / spread
    vy = sum((r[2] - tm) * (r[1] - ym) for r in reports) / spread
    return MartianTrack(xm + vx * (seen - tm), ym + vy * (seen - tm), seen, vx, vy, len(reports))


#: The fact the interceptor holds while it has the head turned to a martian, so that the
#: camera aimer (``AimerConfig.yield_to``) leaves the pan alone.
CAMERA_PATTERN = "(camera-on ?_)"


class InterceptorComputation(UpdateComputation):
    """The interceptor as a deliberative process (an engine of atlantis.engines): an update
    per granted unit; done once a photograph is taken. It posts ``(camera-on ?martian)``
    while it aims the head at a martian and retracts it when it stops."""

    def __init__(self, interceptor: Interceptor, clock: Callable[[], float]) -> None:
        self.interceptor = interceptor
        self.clock = clock
        super().__init__()
        self._holding: str | None = None

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        facts = self.interceptor.update(self.clock())
        retracts: tuple[str, ...] = ()
        holding = self.interceptor.aiming_at
        if holding != self._holding:
            retracts = (CAMERA_PATTERN,)
            if holding is not None:
                facts = [f"(camera-on {holding})", *facts]
            self._holding = holding
        posts = (Post(self.work, tuple(facts), retracts),) if facts or retracts else ()
        return posts, False

    def cancel(self) -> None:
        """Stop chasing."""
        self.cancelled = True


class InterceptorFactory:
    """The process factory an intercept builder returns, ``factory(args, facts, now)``; every
    start of the process continues the one :attr:`interceptor` (its tracks and photographs),
    which a caller may inspect."""

    def __init__(self, interceptor: Interceptor, clock: Callable[[], float]) -> None:
        self.interceptor = interceptor
        self.clock = clock

    def __call__(
        self, args: tuple[Any, ...], facts: FactsLike, now: float
    ) -> InterceptorComputation:
        if args:
            # ``(start-process interceptor ?martian)``: a new chase of that martian (a task
            # planner's photograph stop), keeping the tracks.
            it = self.interceptor
            it.config = replace(it.config, target=str(args[0]))
            it.photographed = []
            it._stay = None
            it._aimed = False
            it._chasing = None
        return InterceptorComputation(self.interceptor, self.clock)


def intercept_builder(context: Any) -> InterceptorFactory:
    """The builder a mission names, ``builder = "atlantis.navigation.intercept:intercept_builder"``;
    ``options`` are :class:`InterceptConfig` fields (``target``: a martian's name)."""
    face = context.robot
    if face is None:
        raise ValueError("the interceptor needs the robot: run the mission on the simulator")
    if context.mode != "deterministic":
        raise ValueError("the intercept builder needs mode = deterministic")
    known = {f.name for f in fields(InterceptConfig)}
    unknown = sorted(set(context.options) - known)
    if unknown:
        raise ValueError(f"unknown intercept options: {', '.join(unknown)}")
    values: dict[str, Any] = {
        k: tuple(v) if isinstance(v, list) else v for k, v in context.options.items()
    }
    return InterceptorFactory(Interceptor(face, InterceptConfig(**values)), context.clock)
