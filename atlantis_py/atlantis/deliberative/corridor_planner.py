"""The corridor topology planner of Experiment 4 (thesis 5.4.4), run with clingo.

The robot prefers ground it has driven: a leg over recorded ground costs the distance it drove,
a leg over unknown ground its length times a penalty. The planner (``planners/asp/corridor.lp``)
finds the cheapest route from the robot to the goal as a sequence of corridors, each driven one
way, and the NaT spins that make the robot pass between each corridor's boulders.

Costs are integer centimetres. Legs over unknown ground go round the boulders the robot knows
(the shortest way in a visibility graph around them, which is the straight line when that is
clear); they are computed here, in Python, and handed to clingo as facts.

>>> from atlantis.deliberative.corridor_planner import plan_corridors, plan_facts
>>> from atlantis.deliberative.corridors import load_corridor_instance
>>> from atlantis.resources import data_root
>>> instance = load_corridor_instance(
...     data_root() / "planners/asp/instances/corridor_detour.toml")
>>> plan = plan_corridors(instance)
>>> plan.cost, [(s.corridor, s.direction) for s in plan.route if s.kind == "corridor"]
(2400, [('c3', 'backward'), ('c2', 'backward'), ('c1', 'backward')])
>>> plan_facts(plan)[:2]
['(corridor-route 1 c3 backward)', '(corridor-route 2 c2 backward)']
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import clingo

from atlantis._core import NavigationError, corridor_route_ways
from atlantis.deliberative.asp import (
    Deadline,
    PlannerError,
    SolveStatistics,
    encoding_path,
    load_control,
    solve,
)
from atlantis.deliberative.corridors import (
    Boulder,
    Corridor,
    CorridorInstance,
    CorridorMap,
    End,
    Point,
    Transition,
    side_of,
    write_corridor_instance,
)

__all__ = [
    "CorridorPlan",
    "RouteStep",
    "centimetres",
    "corridor_facts",
    "decode_route",
    "generate_corridor_instance",
    "plan_corridors",
    "plan_facts",
    "route_facts",
    "route_points",
    "route_polyline",
    "route_spins",
    "unknown_ground_distances",
    "write_corridor_instance",
]

Spin = Literal["clockwise", "counterclockwise"]

# Waypoints round each boulder for the visibility graph: a polygon outside the boulder.
_SIDES = 8
_MARGIN = 0.001


def centimetres(metres: float) -> int:
    """Metres as whole centimetres, rounding halves up (the planner's unit of cost)."""
    return math.floor(metres * 100.0 + 0.5)


def route_points(instance: CorridorInstance) -> list[tuple[str, Point]]:
    """The points a route goes through, by name: start, goal, then ``c.entry`` and ``c.exit``
    for every corridor, in the map's order."""
    points: list[tuple[str, Point]] = [("start", instance.start), ("goal", instance.goal)]
    for c in instance.map.corridors:
        points += [(f"{c.name}.entry", c.entry), (f"{c.name}.exit", c.exit)]
    return points


# The kernel's refusals as the planners' codes (PLANNER_ERROR_CODES).
_KERNEL_CODES = {
    "non_finite": "not_finite",
    "not_positive": "bad_value",
    "graph_too_large": "instance_too_large",
}


def unknown_ground_distances(
    instance: CorridorInstance, deadline: Deadline | None = None
) -> dict[tuple[str, str], float]:
    """The shortest way between every two route points round the known boulders (metres).

    The way keeps ``instance.clearance`` from each boulder, except from one whose clearance a
    point itself lies in (it still never crosses the boulder). Keys are pairs of names from
    :func:`route_points`, both orders; a pair with no way round is missing. Ways run over a
    visibility graph of the route points and a ring of waypoints round every boulder, found by
    angular shadows and Dijkstra from the route points in about ``V^2 log V`` for ``V``
    vertices (the Rust kernel ``core_rs/nav/src/corridor_graph.rs``); ``deadline`` stops it
    when its time is up.
    """
    deadline = deadline or Deadline(None)
    deadline.check("finding the ways over unknown ground")
    points = route_points(instance)
    try:
        ways = corridor_route_ways(
            [p for _, p in points],
            [(b.x, b.y, b.radius) for b in instance.map.boulders],
            instance.clearance,
            deadline.remaining(),
        )
    except NavigationError as e:
        if getattr(e, "code", None) == "time_limit":
            raise PlannerError(
                f"the time limit of {deadline.seconds} s ran out while finding the ways over "
                "unknown ground; no plan was found",
                code="time_limit",
            ) from None
        code = _KERNEL_CODES.get(getattr(e, "code", ""), "planner_error")
        raise PlannerError(f"the ways over unknown ground: {e}", code=code) from None
    out: dict[tuple[str, str], float] = {}
    for i, (a, _) in enumerate(points):
        row = ways[i]
        for j, (b, _) in enumerate(points):
            if i != j and math.isfinite(row[j]):
                out[(a, b)] = float(row[j])
    return out


def _term(name: str) -> str:
    if "." in name:
        corridor, end = name.split(".")
        return f"end({corridor},{end})"
    return name


def _check_sides_in_centimetres(corridor_map: CorridorMap, c: Corridor) -> None:
    """The encoding finds the sides from whole centimetres; they must still be left and right."""
    cm = centimetres
    (x0, y0), (x1, y1) = (cm(c.entry[0]), cm(c.entry[1])), (cm(c.exit[0]), cm(c.exit[1]))
    for name, sign in ((c.left, 1), (c.right, -1)):
        b = corridor_map.boulder(name)
        z = (x1 - x0) * (cm(b.y) - y0) - (y1 - y0) * (cm(b.x) - x0)
        if z * sign <= 0:
            raise PlannerError(
                f"corridor {c.name}: in whole centimetres boulder {name} is not on its "
                f"{'left' if sign > 0 else 'right'}"
            )


def corridor_facts(instance: CorridorInstance, deadline: Deadline | None = None) -> str:
    """The ASP facts ``corridor.lp`` reads for this instance (its header comment lists them);
    ``deadline`` bounds the search of the ways over unknown ground."""
    cm = centimetres
    out = [f"penalty({centimetres(instance.unknown_penalty)})."]
    out += [f"start({cm(instance.start[0])},{cm(instance.start[1])})."]
    out += [f"goal({cm(instance.goal[0])},{cm(instance.goal[1])})."]
    for b in instance.map.boulders:
        out.append(f"boulder({b.name},{cm(b.x)},{cm(b.y)},{cm(b.radius)}).")
    for c in instance.map.corridors:
        _check_sides_in_centimetres(instance.map, c)
        out.append(f"corridor({c.name},{c.left},{c.right}).")
        out.append(f"entry({c.name},{cm(c.entry[0])},{cm(c.entry[1])}).")
        out.append(f"exit({c.name},{cm(c.exit[0])},{cm(c.exit[1])}).")
        out.append(f"length({c.name},{cm(c.length)}).")
    for t in instance.map.transitions:
        out.append(
            f"transition({t.origin},{t.origin_end},{t.target},{t.target_end},{cm(t.distance)})."
        )
    names = [name for name, _ in route_points(instance)]
    distances = unknown_ground_distances(instance, deadline)
    for i, p in enumerate(names):
        for q in names[i + 1 :]:
            if (p, q) in distances:
                out.append(f"unknown({_term(p)},{_term(q)},{cm(distances[(p, q)])}).")
    _check_costs_fit(instance, distances)
    return "\n".join(out) + "\n"


_INT32 = 2**31 - 1


def _check_costs_fit(instance: CorridorInstance, distances: dict[tuple[str, str], float]) -> None:
    """Refuse an instance whose costs could overflow clingo's 32-bit integers: a leg over
    unknown ground is D*P in the encoding before it is divided, and a route sums its legs."""
    penalty = centimetres(instance.unknown_penalty)
    unknown = [centimetres(d) * penalty for d in distances.values()]
    known = [centimetres(c.length) for c in instance.map.corridors]
    known += [centimetres(t.distance) for t in instance.map.transitions]
    worst_route = sum(u // 100 for u in unknown) + sum(known)
    if max(unknown, default=0) > _INT32 or worst_route > _INT32:
        raise PlannerError(
            f"the instance's distances are too large for the planner's 32-bit costs (a route "
            f"could cost {worst_route} cm, the limit is {_INT32}); bring the start, goal and "
            "corridors nearer together",
            code="instance_too_large",
        )


@dataclass(frozen=True)
class RouteStep:
    """One step of a route: a leg from point to point over recorded or unknown ground, or a
    corridor driven forward (entry to exit) or backward. Costs in centimetres."""

    kind: Literal["leg", "corridor"]
    origin: str
    target: str
    cost: int
    ground: Literal["recorded", "unknown"] = "recorded"
    corridor: str | None = None
    direction: Literal["forward", "backward"] | None = None

    def text(self) -> str:
        """The step on one line."""
        if self.kind == "corridor":
            return f"corridor {self.corridor} {self.direction} ({self.cost} cm)"
        return f"{self.ground} leg {self.origin} -> {self.target} ({self.cost} cm)"


@dataclass(frozen=True)
class CorridorPlan:
    """The route (steps from start to goal), the spins it demands, its cost (cm), clingo's
    statistics, and the cost of every improving model in the order found."""

    route: tuple[RouteStep, ...]
    spins: dict[str, Spin]
    cost: int
    statistics: SolveStatistics
    models: tuple[int, ...]

    @property
    def corridors(self) -> list[tuple[str, str]]:
        """The corridors driven, in order, with their direction."""
        return [(s.corridor or "", s.direction or "") for s in self.route if s.kind == "corridor"]

    @property
    def optimal(self) -> bool:
        """clingo proved no route is cheaper."""
        return self.statistics.optimal

    def lines(self) -> list[str]:
        """The plan as text lines for a terminal."""
        proven = "optimal" if self.optimal else "best found"
        out = [f"route cost {self.cost} cm ({proven}, {len(self.models)} models)"]
        out += [f"  {i}. {s.text()}" for i, s in enumerate(self.route, start=1)]
        out += [f"spin {b} {s}" for b, s in self.spins.items()]
        return out


def _point_name(symbol: clingo.Symbol) -> str:
    if symbol.name == "end":
        return f"{symbol.arguments[0].name}.{symbol.arguments[1].name}"
    return symbol.name


def _route(instance: CorridorInstance, symbols: Sequence[clingo.Symbol]) -> list[RouteStep]:
    legs: dict[str, RouteStep] = {}
    goes: dict[str, str] = {}
    for s in symbols:
        if s.name == "leg":
            p, q = _point_name(s.arguments[0]), _point_name(s.arguments[1])
            ground: Literal["recorded", "unknown"] = (
                "recorded" if s.arguments[2].name == "recorded" else "unknown"
            )
            legs[p] = RouteStep("leg", p, q, s.arguments[3].number, ground)
        elif s.name == "go":
            goes[s.arguments[0].name] = s.arguments[1].name
    route: list[RouteStep] = []
    here = "start"
    while here != "goal":
        leg = legs.pop(here, None)
        if leg is None:
            raise PlannerError(f"the answer set has no leg from {here}: corridor.lp is broken")
        route.append(leg)
        if leg.target == "goal":
            break
        name, end = leg.target.split(".")
        direction: Literal["forward", "backward"] = "forward" if end == "entry" else "backward"
        if goes.get(name) != direction:
            raise PlannerError(f"the answer set enters {name} but does not drive it")
        far = f"{name}.{'exit' if end == 'entry' else 'entry'}"
        length = centimetres(instance.map.corridor(name).length)
        route.append(RouteStep("corridor", leg.target, far, length, "recorded", name, direction))
        here = far
    return route


def decode_route(
    instance: CorridorInstance, symbols: Sequence[clingo.Symbol]
) -> tuple[tuple[RouteStep, ...], dict[str, Spin]]:
    """The route and the spins of the corridors it drives, from the shown symbols of one answer
    set (what :func:`plan_corridors` keeps of its best model, and the corridor process of each
    improving one)."""
    route = _route(instance, symbols)
    asp_spins: dict[str, Spin] = {}
    for s in symbols:
        if s.name == "spin":
            spin: Spin = "clockwise" if s.arguments[1].name == "clockwise" else "counterclockwise"
            asp_spins[s.arguments[0].name] = spin
    spins: dict[str, Spin] = {}
    for step in route:
        if step.corridor is not None:
            c = instance.map.corridor(step.corridor)
            for b in (c.left, c.right):
                if b in asp_spins:
                    spins[b] = asp_spins[b]
    return tuple(route), spins


def plan_corridors(
    instance: CorridorInstance,
    encoding: str | Path | None = None,
    time_limit: float | None = None,
) -> CorridorPlan:
    """The cheapest route from ``instance.start`` to ``instance.goal`` and the spins it needs.

    ``encoding`` replaces ``planners/asp/corridor.lp`` (an experiment's variant); ``time_limit``
    (wall-clock seconds) keeps the best route found by then. Raises :class:`PlannerError` when
    the encoding is broken or there is no route.
    """
    deadline = Deadline(time_limit)
    path = encoding_path("corridor") if encoding is None else Path(encoding)
    facts = corridor_facts(instance, deadline)
    ctl = load_control([path], facts, "<corridor instance>", (), deadline)
    result = solve(ctl, time_limit=deadline.remaining())
    best = result.best
    if best is None:
        stats = result.statistics
        code = {"interrupted": "interrupted", "time limit": "time_limit"}.get(
            stats.stopped or "", "unsatisfiable"
        )
        raise PlannerError(
            f"no route from {instance.start} to {instance.goal} ({stats.result}"
            + (f", stopped: {stats.stopped})" if stats.stopped else ")"),
            code=code,
        )
    route, spins = decode_route(instance, best.symbols)
    return CorridorPlan(
        route,
        spins,
        sum(best.cost),
        result.statistics,
        tuple(sum(m.cost) for m in result.models),
    )


def plan_facts(plan: CorridorPlan) -> list[str]:
    """The plan as facts for the sequencer's database: ``(corridor-route i c dir)`` in route
    order, ``(spin b s)`` for each constrained boulder, and ``(corridor-route-cost cm)``."""
    return route_facts(plan.route, plan.spins, plan.cost)


def route_facts(route: Sequence[RouteStep], spins: dict[str, Spin], cost: int) -> list[str]:
    """The facts of :func:`plan_facts` from a decoded route, its spins and its cost (cm)."""
    driven = [(s.corridor, s.direction) for s in route if s.kind == "corridor"]
    out = [f"(corridor-route {i} {c} {d})" for i, (c, d) in enumerate(driven, start=1)]
    out += [f"(spin {b} {s})" for b, s in spins.items()]
    out.append(f"(corridor-route-cost {cost})")
    return out


def route_polyline(
    start: Point, corridors: Sequence[tuple[Corridor, str]], goal: Point
) -> list[Point]:
    """The route as points to drive through: the start, each corridor's near end and far end
    (entry then exit driven ``forward``, exit then entry ``backward``), then the goal."""
    points = [start]
    for c, direction in corridors:
        points += [c.entry, c.exit] if direction == "forward" else [c.exit, c.entry]
    points.append(goal)
    return points


def route_spins(
    polyline: Sequence[Point], boulders: Sequence[Boulder], reach: float
) -> dict[str, Spin]:
    """The spin that passes each boulder on the side of the route it lies on, for every
    boulder whose surface is within ``reach`` of the route (its nearest segment decides:
    counter-clockwise keeps it on the left). A boulder in line with that segment, or one the
    route's straight segments cross (its centre within its radius of them), is left out: the
    legs over unknown ground go round boulders, so which side such a one is passed is not the
    segments' to say.

    The corridor planner's own spins are only for the boulders round its corridors; these carry
    its route to the NaTs along the rest of the way (the central obstacle among them), which is
    what makes the navigator's gradient lead the way the route goes.
    """
    out: dict[str, Spin] = {}
    if len(polyline) < 2:
        return out
    for b in boulders:
        best: tuple[float, float] | None = None
        for (ax, ay), (bx, by) in itertools.pairwise(polyline):
            dx, dy = bx - ax, by - ay
            length2 = dx * dx + dy * dy
            if length2 == 0.0:
                continue
            t = max(0.0, min(1.0, ((b.x - ax) * dx + (b.y - ay) * dy) / length2))
            # The nearest point measured from the nearer end, so that a segment and its
            # reverse agree to the bit at their ends: from the far end, 6 + (1.56 - 6) is not
            # 1.56, and a boulder touching the end was passed one way and left out the other.
            if t <= 0.5:
                px, py = ax + t * dx, ay + t * dy
            else:
                px, py = bx - (1.0 - t) * dx, by - (1.0 - t) * dy
            d = math.hypot(b.x - px, b.y - py)
            if best is None or d < best[0]:
                best = (d, dx * (b.y - ay) - dy * (b.x - ax))
        if best is None or best[0] <= b.radius or best[0] - b.radius > reach or best[1] == 0:
            continue
        out[b.name] = "counterclockwise" if best[1] > 0 else "clockwise"
    return out


# ---- random instances ----------------------------------------------------------------------


def _round(p: Point) -> Point:
    return (round(p[0], 2), round(p[1], 2))


def generate_corridor_instance(
    seed: int,
    boulders: int = 12,
    corridors: int = 4,
    transitions: int = 2,
    size: float = 20.0,
    unknown_penalty: float = 1.5,
    shared: float = 0.3,
) -> CorridorInstance:
    """A random but reproducible instance: a ``size`` x ``size`` field with a start and a goal,
    and the corridors of an earlier drive between them.

    ``corridors`` sites lie along a wandering way from start to goal; at each the robot passed
    between two boulders (mostly in the direction of that drive) and a transition joins
    consecutive corridors. With probability ``shared`` a corridor gets a sibling sharing one of
    its boulders, so a route through both can demand opposite spins of it. ``transitions`` more
    join random pairs of corridors; then boulders are scattered until there are ``boulders``.
    A transition's distance is the shortest way round the boulders times 1.0-1.2, as a robot
    drives. Coordinates are whole centimetres. More than 200 boulders (a 20 m field holds
    about 130; 100 take 20 s to route around), 100 corridors or transitions, or a field beyond
    10 km is refused (:class:`ValueError`) rather than left to run for minutes.
    """
    limits = {"boulders": (boulders, 200), "corridors": (corridors, 100)}
    limits["transitions"] = (transitions, 100)
    for name, (value, most) in limits.items():
        if not 0 <= value <= most:
            raise ValueError(f"{name} must be from 0 to {most}, got {value}")
    if not (1.0 <= size <= 10_000.0 and 1.0 <= unknown_penalty <= 10.0 and 0 <= shared <= 1):
        raise ValueError("size must be 1 to 10000 m, unknown_penalty 1 to 10, shared 0 to 1")
    rng = random.Random(seed)
    placed: list[Boulder] = []
    passages: list[tuple[Point, Point]] = []
    made: list[Corridor] = []

    def clear(x: float, y: float, r: float) -> bool:
        if not (r <= x <= size - r and r <= y <= size - r):
            return False
        if any(math.dist((x, y), (b.x, b.y)) < r + b.radius + 0.3 for b in placed):
            return False
        return all(_point_segment((x, y), a, z) >= r + 0.3 for a, z in passages)

    def free_point(away: Point | None = None) -> Point:
        for _ in range(1000):
            p = (round(rng.uniform(0.5, size - 0.5), 2), round(rng.uniform(0.5, size - 0.5), 2))
            if away is not None and math.dist(p, away) < size / 2:
                continue
            if all(math.dist(p, (b.x, b.y)) > b.radius + 0.5 for b in placed) and all(
                _point_segment(p, a, z) > 0.5 for a, z in passages
            ):
                return p
        raise PlannerError(f"cannot place a point in a field of size {size}")

    def corridor_at(
        mx: float, my: float, heading: float, left: Boulder | None
    ) -> tuple[Corridor, list[Boulder]] | None:
        """A corridor centred at (mx, my), driven along ``heading``; ``left`` reuses a boulder
        (it must lie on the left there)."""
        hx, hy = math.cos(heading), math.sin(heading)
        nx, ny = -hy, hx  # to the left of the heading
        gap = rng.uniform(0.6, 1.4)
        fresh: list[Boulder] = []
        sides: list[Boulder] = []
        for sign, given in ((1.0, left), (-1.0, None)):
            if given is not None:
                sides.append(given)
                continue
            r = round(rng.uniform(0.3, 0.7), 2)
            reach = gap / 2 + r
            bx, by = round(mx + sign * reach * nx, 2), round(my + sign * reach * ny, 2)
            if not clear(bx, by, r) or any(
                math.dist((bx, by), (f.x, f.y)) < r + f.radius + 0.3 for f in fresh
            ):
                return None
            b = Boulder(f"b{len(placed) + len(fresh) + 1}", bx, by, r)
            fresh.append(b)
            sides.append(b)
        entry = _round((mx - 0.5 * hx, my - 0.5 * hy))
        exit_ = _round((mx + 0.5 * hx, my + 0.5 * hy))
        c = Corridor(f"c{len(made) + 1}", sides[0].name, sides[1].name, entry, exit_)
        if side_of(c, sides[0]) != "left" or side_of(c, sides[1]) != "right":
            return None
        others = [b for b in placed if b.name not in (c.left, c.right)]
        if any(_point_segment((b.x, b.y), entry, exit_) < b.radius + 0.3 for b in others):
            return None
        return c, fresh

    def add(found: tuple[Corridor, list[Boulder]] | None) -> Corridor | None:
        if found is None:
            return None
        c, fresh = found
        placed.extend(fresh)
        made.append(c)
        passages.append((c.entry, c.exit))
        return c

    start = free_point()
    goal = free_point(away=start)
    side = rng.choice((1.0, -1.0))
    chain: list[tuple[Corridor, bool]] = []
    for k in range(1, corridors + 1):
        for _attempt in range(30):
            f = k / (corridors + 1)
            bend = side * rng.uniform(0.0, size / 4) * math.sin(math.pi * f)
            ax, ay = goal[0] - start[0], goal[1] - start[1]
            norm = math.hypot(ax, ay)
            mx = start[0] + f * ax - bend * ay / norm
            my = start[1] + f * ay + bend * ax / norm
            heading = math.atan2(ay, ax) + rng.uniform(-0.6, 0.6)
            forward = rng.random() < 0.8
            c = add(corridor_at(mx, my, heading if forward else heading + math.pi, None))
            if c is not None:
                chain.append((c, forward))
                if rng.random() < shared:
                    # A sibling beyond c's right boulder: that boulder is the sibling's left.
                    right = next(b for b in placed if b.name == c.right)
                    nx, ny = c.exit[1] - c.entry[1], c.entry[0] - c.exit[0]  # to c's right
                    scale = math.hypot(nx, ny)
                    gap = rng.uniform(0.6, 1.4)
                    sx = right.x + (right.radius + gap / 2) * nx / scale
                    sy = right.y + (right.radius + gap / 2) * ny / scale
                    h = math.atan2(c.exit[1] - c.entry[1], c.exit[0] - c.entry[0])
                    add(corridor_at(sx, sy, h, right))
                break
    while len(placed) < boulders:
        for _attempt in range(200):
            r = round(rng.uniform(0.3, 0.9), 2)
            x, y = round(rng.uniform(0, size), 2), round(rng.uniform(0, size), 2)
            far = all(math.dist(p, (x, y)) > r + 0.5 for p in (start, goal))
            if far and clear(x, y, r):
                placed.append(Boulder(f"b{len(placed) + 1}", x, y, r))
                break
        else:
            break
    draft = CorridorInstance(CorridorMap(tuple(placed), tuple(made)), start, goal, unknown_penalty)
    ways = unknown_ground_distances(draft)
    joins: list[tuple[str, End, str, End]] = []
    for (a, fa), (b, fb) in itertools.pairwise(chain):
        joins.append((a.name, "exit" if fa else "entry", b.name, "entry" if fb else "exit"))
    pairs = [(a.name, b.name) for a in made for b in made if a is not b]
    rng.shuffle(pairs)
    for a_name, b_name in pairs[:transitions]:
        joins.append((a_name, rng.choice(_ENDS), b_name, rng.choice(_ENDS)))
    recorded: list[Transition] = []
    for a_name, ea, b_name, eb in joins:
        way = ways.get((f"{a_name}.{ea}", f"{b_name}.{eb}"))
        if way is not None:
            distance = round(way * rng.uniform(1.0, 1.2), 2)
            recorded.append(Transition(a_name, b_name, distance, ea, eb))
    return CorridorInstance(
        CorridorMap(tuple(placed), tuple(made), tuple(recorded)), start, goal, unknown_penalty
    )


_ENDS: tuple[End, End] = ("entry", "exit")


def _point_segment(p: Point, a: Point, b: Point) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    dd = dx * dx + dy * dy
    t = 0.0 if dd == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / dd))
    return math.dist(p, (a[0] + t * dx, a[1] + t * dy))
