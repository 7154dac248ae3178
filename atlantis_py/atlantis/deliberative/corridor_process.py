"""The corridor recorder as a deliberative process (Gat 1991, 5.4.4): "a computational process
was installed which checked to see when the robot was between two boulders. When it was, the
area was marked as a corridor. The points at which the robot entered and exited the corridor
were recorded."

Each update (one unit of work) reads the robot's pose estimate from its odometry sensors and
the boulders vision has posted (``(boulder ?name ?x ?y ?radius)``), feeds them to a
:class:`~atlantis.deliberative.corridors.CorridorRecorder`, and posts what it has recorded in
the corridor planner's vocabulary (``planner_processes``), each new or changed fact once:
``(corridor ?name ?left ?right ?entry-x ?entry-y ?exit-x ?exit-y)`` and
``(transition ?from ?from-end ?to ?to-end ?metres)``.

Vision often sees a boulder only after the robot has passed it (the cameras look ahead), so the
process keeps the robot's trail (a pose every ``trail_step`` metres, kept across the process's
starts: the robot remembers where it has been) and, when the boulders have changed, replays it
through a fresh recorder with what it now knows, at most once every ``replay_period`` seconds.
The corridor planner, started for a return trip, reads the corridors with the boulders and
posts ``(spin ?boulder ?direction)`` facts, which the navigator consumes.

Those spins are only for the boulders round the route's corridors, which the navigator's
gradient meets only once it is near them: from the far side of a large obstacle it would still
go round whichever way looks shorter over unknown ground. The corridor guide
(:func:`corridor_guide_factory`), run while the robot drives the route, carries the route to
the other boulders along it: each boulder vision has posted within ``reach`` of the route gets
the spin of the side the route passes it on (``corridor_planner.route_spins``), as
``(spin ?boulder ?direction)`` beside the planner's, and again for boulders seen later.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from atlantis.deliberative.corridor_planner import route_polyline, route_spins
from atlantis.deliberative.corridors import Boulder, Corridor, CorridorRecorder
from atlantis.deliberative.process import Post
from atlantis.engines import UpdateComputation

__all__ = [
    "CorridorGuideComputation",
    "CorridorRecorderComputation",
    "corridor_guide_factory",
    "corridor_recorder_factory",
]


def _n(x: float) -> str:
    return repr(round(float(x), 3))


class _Memory:
    """What the recorder keeps across starts: the trail, the last replay, what it posted."""

    def __init__(self, max_gap: float, band: float, trail_step: float, period: float) -> None:
        self.max_gap = max_gap
        self.band = band
        self.trail_step = trail_step
        self.period = period
        self.trail: list[tuple[float, float]] = []
        self.recorder = self.fresh()
        self.boulders: tuple[Boulder, ...] = ()
        self.replayed: tuple[Boulder, ...] = ()
        self.replayed_at = -math.inf
        self.posted: dict[str, str] = {}
        self.generation: int | None = None
        self.read: tuple[Boulder, ...] = ()

    def fresh(self) -> CorridorRecorder:
        recorder = CorridorRecorder()
        recorder.max_gap = self.max_gap
        recorder.band = self.band
        return recorder

    def observe(self, now: float, here: tuple[float, float], boulders: tuple[Boulder, ...]) -> None:
        """One pose and the boulders believed now."""
        if not self.trail or math.dist(self.trail[-1], here) >= self.trail_step:
            self.trail.append(here)
            self.recorder.observe(here[0], here[1], boulders)
        self.boulders = boulders
        if boulders != self.replayed and now - self.replayed_at >= self.period:
            self.recorder = self.fresh()
            for i, (x, y) in enumerate(self.trail):
                self.recorder.observe(x, y, boulders if i == 0 else ())
            self.replayed, self.replayed_at = boulders, now


class CorridorRecorderComputation(UpdateComputation):
    """One start of the recorder: an update per granted unit, never done."""

    def __init__(
        self,
        memory: _Memory,
        face: Any,
        pose: tuple[str, str],
        facts: Any,
        clock: Callable[[], float],
    ) -> None:
        self.memory = memory
        self.face = face
        self.pose = pose
        self.facts = facts
        self.clock = clock
        super().__init__()

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        now = self.clock()
        # Vision posts its boulders a frame at a time (every 20 s of Robbie's): they are read
        # again only when the fact base has changed.
        generation = getattr(self.facts, "generation", None)
        if generation is None or generation != self.memory.generation:
            self.memory.generation = generation
            self.memory.read = tuple(
                Boulder(str(r["b"]), float(str(r["x"])), float(str(r["y"])), float(str(r["r"])))
                for r in self.facts.query("(boulder ?b ?x ?y ?r)", now)
            )
        boulders = self.memory.read
        x, y = (float(self.face.sensor(s)) for s in self.pose)
        self.memory.observe(now, (x, y), boulders)
        asserts: list[str] = []
        retracts: list[str] = []
        found = self.memory.recorder.map
        # Only corridors between boulders vision still posts: it drops and renames boulders as
        # its frames regroup them, and the corridor planner refuses a corridor whose boulder it
        # cannot find. What no longer holds is retracted.
        believed = {b.name for b in boulders}
        current: set[str] = set()
        posted: set[str] = set()
        for c in found.corridors:
            if c.left not in believed or c.right not in believed:
                continue
            fact = (
                f"(corridor {c.name} {c.left} {c.right} {_n(c.entry[0])} {_n(c.entry[1])} "
                f"{_n(c.exit[0])} {_n(c.exit[1])})"
            )
            pattern = f"(corridor {c.name} ?_ ?_ ?_ ?_ ?_ ?_)"
            self._post(pattern, fact, asserts, retracts)
            current.add(pattern)
            posted.add(c.name)
        for t in found.transitions:
            if t.origin not in posted or t.target not in posted:
                continue
            fact = (
                f"(transition {t.origin} {t.origin_end} {t.target} {t.target_end} {_n(t.distance)})"
            )
            pattern = f"(transition {t.origin} {t.origin_end} {t.target} {t.target_end} ?_)"
            self._post(pattern, fact, asserts, retracts)
            current.add(pattern)
        for pattern in sorted(set(self.memory.posted) - current):
            del self.memory.posted[pattern]
            retracts.append(pattern)
        posts: tuple[Post, ...] = ()
        if asserts or retracts:
            posts = (Post(self.work, tuple(asserts), tuple(retracts)),)
        return posts, False

    def _post(self, pattern: str, fact: str, asserts: list[str], retracts: list[str]) -> None:
        if self.memory.posted.get(pattern) != fact:
            self.memory.posted[pattern] = fact
            retracts.append(pattern)
            asserts.append(fact)

    def cancel(self) -> None:
        """Stop (the trail and the corridors stay for the next start)."""
        self.cancelled = True


OPTIONS = ("pose", "max_gap", "band", "trail_step", "replay_period")


def corridor_recorder_factory(
    face: Any, clock: Callable[[], float], options: Mapping[str, Any]
) -> Callable[[tuple[Any, ...], Any, float], CorridorRecorderComputation]:
    """A process factory over one recorder's memory. Options: ``pose`` (the x and y sensors,
    default the odometry's), ``max_gap`` and ``band`` (:class:`CorridorRecorder`'s: metres
    between the boulders' surfaces, and off their centre line; Robbie, 1.5 m wide, needs a wider
    gap than the recorder's default), ``trail_step`` (0.25 m) and ``replay_period`` (30 s).
    Raises ValueError naming an unknown option or a missing sensor."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(f"unknown corridor recorder options: {', '.join(unknown)}")
    pose_names = options.get("pose", ("_odo_x", "_odo_y"))
    if isinstance(pose_names, str) or len(pose_names) != 2:
        raise ValueError("pose = [x, y] sensor interfaces")
    pose = (str(pose_names[0]), str(pose_names[1]))
    for sensor in pose:
        try:
            face.sensor(sensor)
        except Exception as err:
            raise ValueError(
                f"the corridor recorder reads sensor {sensor!r}, which the robot does not "
                f"have: {err}"
            ) from err
    defaults = CorridorRecorder()
    memory = _Memory(
        float(options.get("max_gap", defaults.max_gap)),
        float(options.get("band", defaults.band)),
        float(options.get("trail_step", 0.25)),
        float(options.get("replay_period", 30.0)),
    )

    def factory(args: tuple[Any, ...], facts: Any, now: float) -> CorridorRecorderComputation:
        return CorridorRecorderComputation(memory, face, pose, facts, clock)

    return factory


def _boulders(facts: Any, now: float) -> tuple[Boulder, ...]:
    return tuple(
        Boulder(str(r["b"]), float(str(r["x"])), float(str(r["y"])), float(str(r["r"])))
        for r in facts.query("(boulder ?b ?x ?y ?r)", now)
    )


class CorridorGuideComputation(UpdateComputation):
    """One start of the corridor guide: an update per granted unit, never done. The route is
    read at the first update that finds one (from where the robot is then, through the
    corridor planner's ``(corridor-route ...)`` to its ``(route-goal ...)``); afterwards only
    the boulders are read again, when the fact base has changed."""

    def __init__(self, facts: Any, clock: Callable[[], float], reach: float) -> None:
        self.facts = facts
        self.clock = clock
        self.reach = reach
        self.polyline: list[tuple[float, float]] | None = None
        self.kept: set[str] = set()
        self.posted: dict[str, str] = {}
        self.generation: int | None = None
        super().__init__()

    def _route(self, now: float) -> list[tuple[float, float]] | None:
        steps = sorted(
            (int(str(r["i"])), str(r["c"]), str(r["d"]))
            for r in self.facts.query("(corridor-route ?i ?c ?d)", now)
        )
        here = self.facts.query("(robot-at ?x ?y)", now)
        goal = self.facts.query("(route-goal ?x ?y)", now)
        if not steps or not here or not goal:
            return None
        known: dict[str, Corridor] = {}
        for r in self.facts.query("(corridor ?c ?l ?r ?ex ?ey ?xx ?xy)", now):
            entry = (float(str(r["ex"])), float(str(r["ey"])))
            exit_ = (float(str(r["xx"])), float(str(r["xy"])))
            known[str(r["c"])] = Corridor(str(r["c"]), str(r["l"]), str(r["r"]), entry, exit_)
        driven = [(known[c], d) for _, c, d in steps if c in known]
        for c, _ in driven:
            # The planner's spins for its corridors' boulders stand as they are.
            self.kept |= {c.left, c.right}
        start = (float(str(here[0]["x"])), float(str(here[0]["y"])))
        end = (float(str(goal[0]["x"])), float(str(goal[0]["y"])))
        return route_polyline(start, driven, end)

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        now = self.clock()
        generation = getattr(self.facts, "generation", None)
        if generation is not None and generation == self.generation:
            return (), False
        self.generation = generation
        if self.polyline is None:
            self.polyline = self._route(now)
            if self.polyline is None:
                return (), False
        boulders = [b for b in _boulders(self.facts, now) if b.name not in self.kept]
        asserts: list[str] = []
        retracts: list[str] = []
        for name, spin in route_spins(self.polyline, boulders, self.reach).items():
            if self.posted.get(name) != spin:
                self.posted[name] = spin
                retracts.append(f"(spin {name} ?_)")
                asserts.append(f"(spin {name} {spin})")
        if not asserts:
            return (), False
        return (Post(self.work, tuple(asserts), tuple(retracts)),), False


GUIDE_OPTIONS = ("reach",)


def corridor_guide_factory(
    clock: Callable[[], float], options: Mapping[str, Any]
) -> Callable[[tuple[Any, ...], Any, float], CorridorGuideComputation]:
    """A process factory for the corridor guide. Option ``reach`` (metres from the route to a
    boulder's surface, default 8: twice the navigator's NaT influence, so that the gradient has
    turned the right way before it meets the boulder). Raises ValueError naming an unknown
    option or a reach that is not a positive number."""
    unknown = sorted(set(options) - set(GUIDE_OPTIONS))
    if unknown:
        raise ValueError(f"unknown corridor guide options: {', '.join(unknown)}")
    reach = options.get("reach", 8.0)
    real = isinstance(reach, (int, float)) and not isinstance(reach, bool)
    if not real or not math.isfinite(reach) or reach <= 0:
        raise ValueError(f"corridor guide: reach = a positive number of metres, got {reach!r}")

    def factory(args: tuple[Any, ...], facts: Any, now: float) -> CorridorGuideComputation:
        return CorridorGuideComputation(facts, clock, float(reach))

    return factory


def corridor_guide_builder(context: Any) -> Callable[..., CorridorGuideComputation]:
    """The corridor guide as a mission's process (``builder =
    "atlantis.deliberative.corridor_process:corridor_guide_builder"``), with the entry's
    options."""
    return corridor_guide_factory(context.clock, context.options)
