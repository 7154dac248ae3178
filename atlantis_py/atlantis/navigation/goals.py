"""Several goals (Gat 1991, 5.3.3 and the Arroyo run of 5.3.6): go to the one easiest to reach
given what the robot knows, and drop the one it is going to for another when what it finds on
the way makes the other easier, coming back to it later.

"The planner handled multiple goals by choosing the goal which was easiest to achieve" (5.3.3):
easiest is the length of the grid planner's path (``grid_path``, the recovery planner's A*)
from the robot to the goal round every boulder it believes in, infinite where there is none.
On the Arroyo "the robot began by moving towards goal B because it was the closest. Once goal B
was reached, the robot chose to go to goal A because the obstacles which it discovered to its
left blocked the direct route to goal C ... On the way to goal A many obstacles were discovered
which caused the path planner ... to conclude that goal C would actually be easier to achieve
than goal A. Goal A was therefore temporarily abandoned in favor of goal C" (5.3.6).

:class:`GoalSelector` keeps the goals still to visit and the one being pursued; each
:meth:`GoalSelector.update` judges them again and says what it decided. A goal once chosen
is kept unless another is clearly easier: its path shorter than ``switch_ratio`` times the
current one's less ``switch_margin`` metres (0.8 and 2 m), so that two nearly equal goals do
not make it dither; or the current goal has no path at all (in the box round the robot and
the goals: 5.3.6, "goal C would actually be easier to achieve than goal A"). A goal taken in a
switch is then kept for ``patience`` judgements (60, 30 s at the Arroyo's half-second period)
unless another is clearly easier by the margin, not dropped for having no path: two goals that
each lose their path now and then (the robot inside a fresh mark, a boulder reposted across a
gap) flipped it between them every few seconds. :class:`GoalProcess`
runs it as a process that writes the goal the navigator reads (``goal-x``, ``goal-y``) and
posts ``(goal-chosen g)``, ``(goal-reached g)`` and ``(goal-abandoned g for h)``, keeps
``(current-goal g x y)`` for the goal being pursued (none between reaching one and choosing
the next), and posts ``(all-goals-reached)`` when it is done. When the navigator reports the
goal it is driving to blocked (``(nav-goal-blocked x y t)``: no progress toward it for a long
while), the goal is set aside (``(goal-blocked g)``) for the easiest of the others, and
becomes a candidate again once another goal is reached; with every goal left blocked, the one
blocked longest ago is tried again, so that blocked goals are tried in turn from wherever the
last attempt left the robot.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from atlantis._core import NavigationError, grid_path
from atlantis.engines import Post, UpdateComputation
from atlantis.navigation.beliefs import BeliefReader, Boulder, FactsLike

__all__ = [
    "Decision",
    "GoalProcess",
    "GoalSelector",
    "PlannerSettings",
    "easiest_goal",
    "goal_builder",
    "path_length",
]

Point = tuple[float, float]

#: How much wider the second box the goal choice plans in is, when the first holds no way.
WIDER = 3.0

CURRENT_GOAL_QUERY = "(current-goal ?g ?x ?y)"
BLOCKED_QUERY = "(nav-goal-blocked ?x ?y ?t)"


@dataclass(frozen=True)
class PlannerSettings:
    """The grid planner as the goal choice uses it (Robbie's width by default): the grid is
    the box round the robot and every goal, ``border`` metres wider."""

    cell: float = 0.5
    clearance: float = 1.0
    margin: float = 0.6
    border: float = 10.0


def path_length(
    start: Point,
    goal: Point,
    boulders: Sequence[tuple[float, float, float]],
    bounds: tuple[float, float, float, float],
    settings: PlannerSettings = PlannerSettings(),
) -> float:
    """The length of the grid planner's path from ``start`` to ``goal`` round the boulders
    (x, y, radius), or infinity when it finds none. A boulder whose grown circle covers the
    goal is left out: a goal under an approximate belief or mark is still a place to go."""
    around = [
        b
        for b in boulders
        if math.hypot(b[0] - goal[0], b[1] - goal[1]) >= b[2] + settings.clearance
    ]
    try:
        path = grid_path(
            start,
            goal,
            around,
            bounds,
            cell=settings.cell,
            clearance=settings.clearance,
            margin=settings.margin,
        )
    except NavigationError:
        return math.inf
    points = [start, *path]
    return sum(math.dist(a, b) for a, b in itertools.pairwise(points))


def _bounds(
    start: Point, goals: Sequence[Point], border: float
) -> tuple[float, float, float, float]:
    xs = [start[0], *(g[0] for g in goals)]
    ys = [start[1], *(g[1] for g in goals)]
    return (min(xs) - border, min(ys) - border, max(xs) + border, max(ys) + border)


def easiest_goal(
    start: Point,
    goals: Mapping[str, Point],
    boulders: Sequence[tuple[float, float, float]],
    settings: PlannerSettings = PlannerSettings(),
) -> tuple[str | None, dict[str, float]]:
    """The goal with the shortest planned path from ``start``, and every goal's path length
    (in a box three times as wide when the first holds no way to any); None when no goal can
    be reached. Paths within one grid cell of the shortest are a tie,
    broken by name: the grid cannot tell them apart (in the Arroyo, with little seen yet, the
    ways from B to A and to C came out 22.564 and 22.562 m, and which one the robot took
    turned on that 2 mm)."""
    for border in (settings.border, WIDER * settings.border):
        # If no goal has a way in the box, one three times as wide, as the navigator's
        # recovery does: in the Arroyo the way from C to A goes round the gully's south end,
        # outside the first box, and Robbie stood at C for the rest of the run.
        bounds = _bounds(start, list(goals.values()), border)
        costs = {
            name: path_length(start, goals[name], boulders, bounds, settings)
            for name in sorted(goals)
        }
        if any(math.isfinite(c) for c in costs.values()):
            break
    reachable = [(c, n) for n, c in costs.items() if math.isfinite(c)]
    if not reachable:
        return None, costs
    shortest = min(c for c, _ in reachable)
    return min(n for c, n in reachable if c <= shortest + settings.cell), costs


@dataclass(frozen=True)
class Decision:
    """What one update decided: ``kind`` is ``chosen``, ``reached``, ``abandoned`` (for
    ``other``), ``blocked`` (set aside for ``other``), ``kept`` or ``none`` (no goal
    reachable, or none left)."""

    kind: str
    goal: str | None
    other: str | None = None
    costs: Mapping[str, float] = field(default_factory=dict)


@dataclass
class GoalSelector:
    """The goals still to visit and the one being pursued (see the module's text)."""

    goals: dict[str, Point]
    reach: float = 1.5
    switch_ratio: float = 0.8
    switch_margin: float = 2.0
    patience: int = 60
    settings: PlannerSettings = PlannerSettings()
    current: str | None = None
    # Judgements left in which the goal taken in the last switch is kept though it has no path.
    held: int = 0
    visited: list[str] = field(default_factory=list)
    abandoned: list[tuple[str, str]] = field(default_factory=list)
    blocked: list[str] = field(default_factory=list)

    def pending(self) -> dict[str, Point]:
        """The goals not visited yet."""
        return {n: p for n, p in self.goals.items() if n not in self.visited}

    def candidates(self) -> dict[str, Point]:
        """The goals not visited yet and not set aside as blocked; when every one left is
        blocked, the one blocked longest ago (tried again in turn: on the Arroyo, with A and C
        both blocked, the easier C was chosen again and again where A had a way round)."""
        pending = self.pending()
        open_goals = {n: p for n, p in pending.items() if n not in self.blocked}
        if open_goals or not pending:
            return open_goals
        oldest = next(n for n in self.blocked if n in pending)
        return {oldest: pending[oldest]}

    def block(
        self, name: str, position: Point, boulders: Sequence[tuple[float, float, float]]
    ) -> Decision:
        """The navigator found no way to goal ``name``: set it aside and choose the easiest
        of the others (it comes back to ``name`` once another goal is reached)."""
        # In the order they were blocked, the newest last.
        if name in self.blocked:
            self.blocked.remove(name)
        self.blocked.append(name)
        if self.current == name:
            self.current = None
        best, costs = easiest_goal(position, self.candidates(), boulders, self.settings)
        self.current = best
        return Decision("blocked", name, best, costs)

    def update(self, position: Point, boulders: Sequence[tuple[float, float, float]]) -> Decision:
        """Judge the goals again from ``position`` with what the robot now believes."""
        if self.current is not None and math.dist(position, self.goals[self.current]) <= self.reach:
            reached = self.current
            self.visited.append(reached)
            self.current = None
            # From here the goals set aside may be reachable again.
            self.blocked.clear()
            return Decision("reached", reached)
        pending = self.candidates()
        if not pending:
            return Decision("none", None)
        best, costs = easiest_goal(position, pending, boulders, self.settings)
        if best is None:
            return Decision("none", self.current, costs=costs)
        if self.current is None:
            self.current = best
            return Decision("chosen", best, costs=costs)
        mine = costs[self.current]
        # Against no path at all every path is shorter, so a goal without one is dropped at
        # once, unless it was itself taken in a switch less than ``patience`` judgements ago.
        easier = (
            self.held <= 0
            if not math.isfinite(mine)
            else costs[best] < self.switch_ratio * mine - self.switch_margin
        )
        self.held = max(self.held - 1, 0)
        if best != self.current and easier:
            dropped, self.current = self.current, best
            self.held = self.patience
            self.abandoned.append((dropped, best))
            return Decision("abandoned", dropped, best, costs)
        return Decision("kept", self.current, costs=costs)


class GoalFace(Protocol):
    """What the goal process uses of the robot face: the pose sensors and the goal channels."""

    def sensor(self, interface: str) -> float:
        """The held reading of a sensor interface."""

    def set_parameter(self, name: str, value: float) -> None:
        """Set a parameter channel (the goal the navigator reads)."""


class GoalProcess(UpdateComputation):
    """The goal choice as a deliberative process (an engine of atlantis.engines): each unit of
    work granted judges the goals once with the boulders believed now, and writes the chosen
    goal to the goal channels. It is done when every goal is visited."""

    def __init__(
        self,
        selector: GoalSelector,
        face: GoalFace,
        facts: FactsLike,
        pose_sensors: tuple[str, str] = ("_odo_x", "_odo_y"),
        goal_channels: tuple[str, str] = ("goal-x", "goal-y"),
    ) -> None:
        self.selector = selector
        self.face = face
        self.facts = facts
        self.beliefs = BeliefReader()
        self.pose_sensors = pose_sensors
        self.goal_channels = goal_channels
        # The time of the navigator's last goal-blocked report acted on.
        self.blocked_at = -math.inf
        super().__init__()

    def _blocked_report(self) -> bool:
        """Whether the navigator has newly reported the current goal blocked."""
        name = self.selector.current
        if name is None:
            return False
        gx, gy = self.selector.goals[name]
        newest = -math.inf
        for row in self.facts.query(BLOCKED_QUERY):
            s = {str(k).lstrip("?"): v for k, v in dict(row).items()}
            x, y, t = float(s["x"]), float(s["y"]), float(s["t"])
            if abs(x - gx) < 1e-3 and abs(y - gy) < 1e-3:
                newest = max(newest, t)
        if newest > self.blocked_at:
            self.blocked_at = newest
            return True
        return False

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        position = (
            float(self.face.sensor(self.pose_sensors[0])),
            float(self.face.sensor(self.pose_sensors[1])),
        )
        boulders: list[Boulder] = self.beliefs.boulders(self.facts)
        circles = [(b.x, b.y, b.radius) for b in boulders]
        pursued = self.selector.current
        if pursued is not None and self._blocked_report():
            decision = self.selector.block(pursued, position, circles)
        else:
            decision = self.selector.update(position, circles)
        asserts: list[str] = []
        # The current goal is its own post, after the decision's, so that a reader of the
        # decisions sees them alone.
        current: list[str] = []
        if decision.kind == "reached":
            asserts.append(f"(goal-reached {decision.goal})")
        elif decision.kind == "abandoned":
            asserts.append(f"(goal-abandoned {decision.goal} for {decision.other})")
        elif decision.kind == "blocked":
            asserts.append(f"(goal-blocked {decision.goal})")
        if decision.kind in ("chosen", "abandoned") or (
            decision.kind == "blocked" and self.selector.current is not None
        ):
            name = self.selector.current
            assert name is not None
            asserts.append(f"(goal-chosen {name})")
            gx, gy = self.selector.goals[name]
            current.append(f"(current-goal {name} {gx:.3f} {gy:.3f})")
            self.face.set_parameter(self.goal_channels[0], gx)
            self.face.set_parameter(self.goal_channels[1], gy)
        done = not self.selector.pending()
        if done:
            current.append("(all-goals-reached)")
        posts: tuple[Post, ...] = ()
        if asserts:
            posts = (Post(self.work, tuple(asserts)),)
        if current or decision.kind == "reached":
            posts += (Post(self.work, tuple(current), (CURRENT_GOAL_QUERY,)),)
        return posts, done

    def cancel(self) -> None:
        """Stop choosing (the goal channels keep the last goal)."""
        self.cancelled = True


def goal_builder(context: Any) -> Callable[..., GoalProcess]:
    """The builder a mission names, ``builder = "atlantis.navigation.goals:goal_builder"``,
    with ``options = { goals = { A = [x, y], ... } }`` and optionally ``reach``,
    ``switch_ratio``, ``switch_margin``, ``patience``. One selector serves every start of the
    process."""
    face = context.robot
    if face is None:
        raise ValueError("the goal choice needs the robot: run the mission on the simulator")
    options = dict(context.options)
    raw = options.pop("goals", None)
    if not isinstance(raw, Mapping) or not raw:
        raise ValueError("the goal choice needs goals = { name = [x, y], ... }")
    goals = {str(k): (float(v[0]), float(v[1])) for k, v in raw.items()}
    unknown = sorted(set(options) - {"reach", "switch_ratio", "switch_margin", "patience"})
    if unknown:
        raise ValueError(f"unknown goal options: {', '.join(unknown)}")
    selector = GoalSelector(
        goals,
        reach=float(options.get("reach", 1.5)),
        switch_ratio=float(options.get("switch_ratio", 0.8)),
        switch_margin=float(options.get("switch_margin", 2.0)),
        patience=int(options.get("patience", 60)),
    )

    def factory(args: tuple[Any, ...], facts: FactsLike, now: float) -> GoalProcess:
        return GoalProcess(selector, face, facts)

    return factory
