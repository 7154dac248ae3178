"""The task planner's situation, sensed (Gat 1991, 5.4.3): a deliberative process that keeps
the planner's input facts true to what the robot senses and is told.

The planner reads facts (``planner_processes``' vocabulary); in Experiment 3 they come from the
robot itself, not from the world: where it is from its odometry, its fuel from the ``_fuel``
gauge, the rocks it holds from the ``_storage`` bin, the martians from the orbiter's reports
(``face.martians()``, late and noisy as robot.toml declares them), the quarries' stock from the
mission's declared quarry feed (5.4.3.1: the rover "is informed of how many rocks are
available"), and orders from the fact base (given at the start, as the appendix's are) or from
an order feed (the mission's ``[[order]]`` tables, or the options' ``orders``), arriving at
their times: posted with ``(order-arrived ?name ?time)`` and a replan. Each update (one unit
of work) posts:

- ``(robot-at ?x ?y)``, ``(fuel ?seconds)`` (seconds of driving above the control layer's
  reserve, where drive.alfa halts the robot), ``(fuel-capacity ?seconds)``,
  ``(rocks-held ?n)``, ``(quarry ?name ?colour ?rocks ?x ?y)``, and, with ``plan_martians``,
  ``(martian ?name ?x ?y ?vx ?vy ?value)`` for each martian not yet photographed, as each
  report of the orbiter arrives;
- ``(in-home-base)`` while the fuel gauge does not fall (the pump works only inside the home
  base, and the tank burns everywhere), retracted when it falls again;
- the odometry's drift, ``(odometry-drift ?dx ?dy)`` and ``(gyro-drift ?degrees-an-hour)``,
  when a landmark shows it (a rock aboard at the planned quarry, the tank starting to fill):
  the robot's own reckoning (``dead_reckoning``: the odometry's steps turned back by the
  gyro's fitted drift) is fixed there, and the quarries and ``(home ?x ?y)`` are posted where
  the odometry will find them;
- the bookkeeping of the bin: rocks that arrive in it at a quarry are credited to the planned
  stop's orders (``(plan-next-part ?order ?rocks)``) as ``(aboard ?order ?n)``; when it empties
  at the home base each order aboard is delivered, ``(delivered ?order ?n ?time)``, its
  ``(order ...)`` count lowered or, when complete, replaced by ``(order-done ?order)``;
- photographs seized as they come: a martian predicted within the camera's reach is aimed at
  (``camera-pan``) and photographed (``face.photograph()``): ``(photographed ?martian ?time)``;
- ``(replan-wanted ?reason ?what)`` when the situation has changed under the current plan
  (``(plan-made ?time)``): an order arrived (``order-arrived``), the next quarry holds fewer
  rocks than the stop wants (``quarry-short``), a martian's report is far from where its track
  put it while the plan chases it, so it turned (``martian-turned``), the navigator finds no
  way to the stop (``blocked``) or the robot has come no nearer it for ``stall_after``
  seconds (``detour``; on the way home only ``(detour home ?time)`` is said), each with
  ``(way-blocked ?place ?time)`` and a travel estimate beyond any tank for a while, or the
  robot is so late for the next stop that the fuel the plan leaves at home falls under the
  margin (``fuel-low``, the seconds late; never on the way home). Each reason is raised once a
  plan; the sequencer decides when to replan.

It never reads the world face; everything it knows arrives through the robot face and the
feeds the mission declares.
"""

from __future__ import annotations

import itertools
import math
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from atlantis._core import grid_path
from atlantis.deliberative.dead_reckoning import DeadReckoning
from atlantis.deliberative.process import Post
from atlantis.engines import UpdateComputation
from atlantis.facts import generation_of
from atlantis.martian_tracks import MartianTrack

__all__ = ["Situation", "SituationComputation", "SituationConfig", "situation_factory"]

Point = tuple[float, float]


@dataclass(frozen=True)
class SituationConfig:
    """How the situation is read. ``tank_seconds``: a full tank, in seconds (robot.toml's fuel
    burn rate: 0.4 of a tank an hour is 9,000 s); ``reserve``: the fraction where drive.alfa's
    HALT stops the robot, which the planner must never count on; ``speed`` and ``detour``: the
    planner's travel model, for the fuel projection; ``late_margin``: seconds late at the next
    stop before the plan is called short of fuel; ``martian_turn``: metres between a report and
    its track's prediction that mean the martian turned (the orbiter's noise is 0.5 m);
    ``photo_range``: robot.toml's, less a margin for the feed's noise; ``orders``: an order
    feed, each ``{at, name, colour, count, destination}``; ``order_feed``: the mission's feed
    of arriving orders (its ``[[order]]`` tables), read when the mission declares one;
    ``status_channel``: where the navigator says it finds no way (1); ``blocked_for``: seconds
    a place the navigator found no way to is kept out of the plan (5.3.6: a goal whose route
    is blocked is abandoned for another, and returned to later); ``pose_step`` and
    ``fuel_step``: how far the robot moves and its fuel falls before they are posted again;
    ``fuel_margin``: seconds of fuel the plan must still leave when the robot is back home at
    the end of its trip, however late it runs (below it the plan is called short of fuel, and
    the robot replans, often to go home first; never for less than ``late_floor`` seconds
    late);
    ``stall_after`` and ``stall_progress``: seconds on the way to a stop without getting that
    many metres nearer, a detour so long that the stop is taken out of the plan as a blocked
    one is; ``drift_fix``: whether the places' positions are posted in the odometry's frame,
    corrected each time the bin shows where a quarry truly is; ``camera_pattern``: a fact
    another process holds while it has the camera (the interceptor's), when the situation
    leaves the head alone; ``martian_period`` and ``check_period``: seconds between two looks
    at the martians (the orbiter reports every 30 s) and between two checks of the plan
    against the situation (late, stalled, blocked), 0 for every update, where the robot's
    pose, fuel and bin are read; ``bounds`` (x0, y0, x1, y1) and ``edge_margin``: the world's
    edges as the robot is told them, and how far inside them a martian must be, now and when
    the robot could reach it, to be planned for (posted as ``(world-bounds x0 y0 x1 y1)``
    where the odometry will find them, the box round the four corners seen through the
    reckoning, for the grid ways here and in the navigator); ``home_radius``: the home
    base's, as the robot is told it (the pump fills the tank anywhere within it), and
    ``quarry_radius``: how near a quarry the bin works (the landmarks that fix the
    reckoning); ``place_step``: metres a place, seen through the reckoning, moves before it
    is posted again;
    ``reserve_from_map``: whether the way home is measured over the believed boulders (a grid
    A* of ``way_cell`` metres inside ``bounds``, again each ``way_step`` metres the robot
    moves, or when the boulders, read at most every ``way_period`` seconds, have changed) for
    the planner's travel estimate home and the fuel reserve; ``reserve_home``: whether the
    stop a plan under the reserve goes to instead of home is put out of reach (a travel
    estimate beyond any tank, ``(beyond-reserve place t)``) until the robot is home again;
    ``stuck_after`` and ``stuck_move``: seconds away from home and from the next stop without
    the odometry moving that far, after which ``(stuck ?since)`` is posted (the sequencer backs
    off: a robot tilted on a rock the navigator cannot plan past moves no more); 0 never;
    ``drift_scale``: degrees an hour of gyro drift the reckoning's fit takes as likely (its
    prior: 0.1 m² of misfit at that rate); near the gyro's declared drift"""

    pose: tuple[str, str, str] = ("_odo_x", "_odo_y", "_odo_heading")
    fuel_sensor: str = "_fuel"
    storage_sensor: str = "_storage"
    tank_seconds: float = 9000.0
    reserve: float = 0.1
    speed: float = 0.0333
    detour: float = 1.3
    late_margin: float = 240.0
    martian_turn: float = 3.0
    photo_range: float = 8.0
    photo_value: int = 300
    plan_martians: bool = False
    pan_parameter: str = "camera-pan"
    pan_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    quarry_feed: str = "quarries"
    order_feed: str = "orders"
    orders: tuple[Mapping[str, Any], ...] = ()
    status_channel: str = "nav-status"
    blocked_for: float = 1200.0
    pose_step: float = 0.1
    fuel_step: float = 10.0
    fuel_margin: float = 600.0
    late_floor: float = 120.0
    stall_after: float = 900.0
    stall_progress: float = 2.0
    drift_fix: bool = True
    camera_pattern: str = "(camera-on ?_)"
    martian_period: float = 0.0
    check_period: float = 0.0
    bounds: tuple[float, float, float, float] | None = None
    edge_margin: float = 4.0
    home_radius: float = 2.5
    quarry_radius: float = 1.0
    place_step: float = 0.3
    reserve_from_map: bool = False
    reserve_home: bool = False
    stuck_after: float = 0.0
    stuck_move: float = 0.3
    drift_scale: float = 10.0
    way_cell: float = 0.5
    way_step: float = 2.0
    way_period: float = 20.0


_NAMES: dict[str, str] = {}


def _name(raw: str) -> str:
    """A planner name (a-z, 0-9, _) for a feed's name ("martian-1", "blue-source")."""
    known = _NAMES.get(raw)
    if known is None:
        out = "".join(c if c.isalnum() else "_" for c in raw.lower())
        known = _NAMES[raw] = out if out[:1].isalpha() else f"n_{out}"
    return known


def _num(x: float) -> str:
    return repr(round(float(x), 3))


#: The facts the plan's next stop is read from (``Situation._plan``).
_PLAN_PREDICATES = (
    "plan-made",
    "plan-next",
    "plan-next-at",
    "plan-next-eta",
    "plan-next-part",
    "plan-step",
)


class Situation:
    """The situation's state across updates (one per mission: the robot remembers)."""

    def __init__(self, face: Any, config: SituationConfig, feeds: Mapping[str, Any]) -> None:
        self.face = face
        self.config = config
        self.quarry_feed = feeds.get(config.quarry_feed)
        self.order_feed = feeds.get(config.order_feed)
        self.orders_named: set[str] = set()  # the order feed's orders posted so far
        self.tracks: dict[str, MartianTrack] = {}
        self.photographed: set[str] = set()
        self.held = 0
        self.aboard: dict[str, int] = {}
        self.credited: dict[str, int] = {}  # rocks credited to each part of the current stop
        self.stop_key: tuple[object, ...] | None = None
        self.raised: set[tuple[float, str] | tuple[float, str, str]] = set()
        self.posted: dict[str, str] = {}  # retract pattern -> the fact last posted under it
        self.quarry_facts: dict[str, str] = {}
        self.quarry_report: float | None = None
        self.orders_posted: set[int] = set()
        self.aimed: str | None = None
        self.started = False
        self.values: Mapping[str, float] = {}
        self.blocked: dict[str, float] = {}  # place -> when the navigator found no way to it
        self.status_was: float | None = None  # the navigator's status at the last look
        self.beyond: set[str] = set()  # stops put out of reach by the fuel reserve
        self.posted_at: Point | None = None
        self.plan_cache: tuple[tuple[object, ...], dict[str, Any]] | None = None
        # Where the odometry is off from the truth, as the last landmark showed it (a quarry
        # whose bin took a rock, the home base whose pump filled the tank): the places are
        # posted where the odometry will find them.
        self.reckoning: DeadReckoning | None = None
        self.fixed_at = 0  # the reckoning's steps when it was last fixed
        self.posted_rate: float | None = None
        self.place_at: dict[str, tuple[int, Point]] = {}  # place -> (stock, where posted)
        self.way_generation: int | None = None
        self.way_boulders_generation: int | None = None
        self.way_read_at = -math.inf
        self.way_boulders: tuple[tuple[float, float, float], ...] = ()
        self.way_from: Point | None = None
        self.way_goal: Point = (0.0, 0.0)
        self.way_metres: float | None = None
        self.home: Point | None = None  # the home base, as the mission told it (true frame)
        # The world's bounds where the odometry will find them (None: as the mission told).
        self.bounds_seen: tuple[float, float, float, float] | None = None
        self.quarry_rows: dict[str, tuple[str, int, float, float]] = {}
        self.last_gauge: float | None = None
        # The plan being followed: its key, the fuel when it was first seen, and the progress
        # toward its next stop (the nearest the robot came, and when).
        self.followed: tuple[object, ...] | None = None
        self.plan_fuel = 0.0
        self.nearest = math.inf
        self.nearest_at = 0.0
        self.martians_seen: float | None = None
        self.places_changed = False
        self.martians_at = -math.inf
        self.last_checked: dict[str, Any] | None = None
        self.plan_generation: int | None = None
        self.posted_fuel: int | None = None
        self.posted_held: int | None = None
        self.set_out: tuple[float, float | None] = (0.0, None)
        self.measured: set[str] = set()  # places given a measured travel estimate
        self.seen_generation: int | None = None
        self.camera_taken = False
        self.checked_at = -math.inf
        self.in_home = False  # whether (in-home-base) is posted
        self.still: tuple[Point, float] | None = None  # where the robot last moved, and when
        self.chase_failed: dict[str, float] = {}  # martian -> when a chase of it failed

    # ------------------------------------------------------------------ one update

    def update(self, now: float, facts: Any) -> tuple[list[str], list[str]]:
        """One reading of the sensors and feeds: the facts to assert and the patterns to
        retract (retractions first)."""
        c = self.config
        asserts: list[str] = []
        retracts: list[str] = []

        def put(pattern: str, fact: str) -> None:
            if self.posted.get(pattern) != fact:
                retracts.append(pattern)
                asserts.append(fact)
                self.posted[pattern] = fact

        px, py, ph = c.pose
        read = getattr(self.face, "sensors", None)
        values = read() if read is not None else None
        if values is None:
            names = (px, py, ph, c.fuel_sensor, c.storage_sensor)
            values = {n: self.face.sensor(n) for n in names}
        self.values = values
        here = (values[px], values[py])
        # Posted in steps (a tenth of a metre, ten seconds of fuel, rounded down), so that the
        # fact base changes a few times a minute rather than every cycle: every change makes
        # the sequencer test its conditions afresh.
        if self.posted_at is None or math.dist(here, self.posted_at) >= c.pose_step:
            self.posted_at = here
            put("(robot-at ?_ ?_)", f"(robot-at {_num(here[0])} {_num(here[1])})")
        usable = c.tank_seconds * (1.0 - c.reserve)
        gauge = values[c.fuel_sensor]
        fuel = min(usable, max(0.0, (gauge - c.reserve) * c.tank_seconds))
        step = c.fuel_step
        # Formatted only when the posted value would change (most updates change nothing).
        stepped = math.floor(math.floor(fuel / step) * step)
        if stepped != self.posted_fuel:
            self.posted_fuel = stepped
            put("(fuel ?_)", f"(fuel {stepped})")
        if not self.started:
            put("(fuel-capacity ?_)", f"(fuel-capacity {math.floor(usable)})")
        held = round(values[c.storage_sensor])
        if held != self.posted_held:
            self.posted_held = held
            put("(rocks-held ?_)", f"(rocks-held {held})")
        self._orders(now, facts, asserts)
        if self.home is None:
            rows = facts.query("(home ?x ?y)", now)
            if rows:
                self.home = (float(str(rows[0]["x"])), float(str(rows[0]["y"])))
        plan = self._plan(facts, now)
        if c.drift_fix:
            if self.reckoning is None:
                # the odometry starts true
                self.reckoning = DeadReckoning(here, drift_scale=c.drift_scale)
            else:
                self.reckoning.move(now, here)
        self._landmarks(now, here, gauge, held, plan, asserts, retracts)
        self._quarries(now)
        if self.places_changed:
            self._post_places(now, asserts, retracts)
        self._bin(held, now, facts, plan, asserts, retracts)
        if now - self.martians_at >= c.martian_period - 1e-9:
            self.martians_at = now
            self._martians(now, here, plan, facts, asserts, retracts)
        if now - self.checked_at >= c.check_period - 1e-9 or plan is not self.last_checked:
            self.checked_at, self.last_checked = now, plan
            self._triggers(now, here, fuel, plan, asserts, retracts)
            if c.reserve_from_map:
                self._reserve(now, here, fuel, plan, facts, asserts, retracts)
            self._blocked(now, plan, asserts, retracts)
            self._stalled(now, here, plan, asserts)
        if c.stuck_after > 0.0:
            self._stuck(now, here, plan, asserts)
        self.started = True
        return asserts, retracts

    # ------------------------------------------------------------------ the feeds

    def _orders(self, now: float, facts: Any, asserts: list[str]) -> None:
        """Orders that have arrived by ``now`` (the options' feed, and the mission's ``orders``
        feed), each posted once with its arrival, and a replan when the run is under way."""
        arrived: list[tuple[str, str, int, str]] = []
        for i, order in enumerate(self.config.orders):
            if i in self.orders_posted or float(order["at"]) > now:
                continue
            self.orders_posted.add(i)
            arrived.append(
                (
                    str(order["name"]),
                    str(order["colour"]),
                    int(order["count"]),
                    str(order.get("destination", "home")),
                )
            )
        if self.order_feed is not None:
            for _, name, colour, count, destination in self.order_feed.report(now):
                if name not in self.orders_named:
                    self.orders_named.add(name)
                    arrived.append((name, colour, int(count), destination))
        for name, colour, count, destination in arrived:
            asserts.append(f"(order {name} {colour} {count} {destination})")
            if self.started:
                asserts.append(f"(order-arrived {name} {_num(now)})")
                asserts.append(f"(replan-wanted order-arrived {name})")

    def _quarries(self, now: float) -> None:
        if self.quarry_feed is None:
            return
        report = self.quarry_feed.report(now)
        if report is None or report[0] == self.quarry_report:
            return
        self.quarry_report = report[0]
        for name, colour, rocks, x, y in report[1]:
            self.quarry_rows[_name(name)] = (_name(colour), int(rocks), float(x), float(y))
        self.places_changed = True

    def _post_places(self, now: float, asserts: list[str], retracts: list[str]) -> None:
        """The quarries and the home base where the odometry will find them: their true
        places seen through the reckoning (the odometry's frame turned by the gyro's drift),
        each posted again when it has moved ``place_step`` metres or its stock has changed."""
        self.places_changed = False
        c = self.config
        reckoning = self.reckoning

        def seen(x: float, y: float) -> Point:
            if reckoning is None:
                return (x, y)
            seconds = math.dist(reckoning.here, (x, y)) * c.detour / c.speed
            return reckoning.odometry_at((x, y), now, seconds)

        for q, (colour, rocks, x, y) in sorted(self.quarry_rows.items()):
            at = seen(x, y)
            old = self.place_at.get(q)
            if old is not None and old[0] == rocks and math.dist(old[1], at) < c.place_step:
                continue
            self.place_at[q] = (rocks, at)
            fact = f"(quarry {q} {colour} {rocks} {_num(at[0])} {_num(at[1])})"
            if self.quarry_facts.get(q) != fact:
                retracts.append(f"(quarry {q} ?_ ?_ ?_ ?_)")
                asserts.append(fact)
                self.quarry_facts[q] = fact
        if c.bounds is not None:
            # The walls too: the grid ways (the situation's and the navigator's) are cut to
            # the world, and in the odometry's frame the world has turned and moved with the
            # drift (on rocks seed 2 the west apron lay 1.5-2.5 m beyond the told bounds).
            x0, y0, x1, y1 = c.bounds
            corners = [seen(x, y) for x in (x0, x1) for y in (y0, y1)]
            box = (
                min(p[0] for p in corners),
                min(p[1] for p in corners),
                max(p[0] for p in corners),
                max(p[1] for p in corners),
            )
            last = self.bounds_seen
            moved = math.inf if last is None else max(map(abs, map(operator.sub, box, last)))
            if moved >= c.place_step:
                retracts.append("(world-bounds ?_ ?_ ?_ ?_)")
                asserts.append("(world-bounds " + " ".join(_num(v) for v in box) + ")")
                self.bounds_seen = box
                self.way_from = None
        if self.home is not None:
            at = seen(*self.home)
            old = self.place_at.get("home")
            if math.dist(old[1] if old is not None else self.home, at) >= c.place_step:
                self.place_at["home"] = (0, at)
                fact = f"(home {_num(at[0])} {_num(at[1])})"
                if self.posted.get("(home ?_ ?_)") != fact:
                    retracts.append("(home ?_ ?_)")
                    asserts.append(fact)
                    self.posted["(home ?_ ?_)"] = fact

    # ------------------------------------------------------------------ landmarks

    def _landmarks(
        self,
        now: float,
        here: Point,
        gauge: float,
        held: int,
        plan: dict[str, Any] | None,
        asserts: list[str],
        retracts: list[str],
    ) -> None:
        """Odometry drifts (its heading turns with the gyro's drift, metres over hours), and
        the bin works only within a metre of a quarry's true place, the pump only inside the
        home base. So a rock coming aboard at the planned quarry, and the tank starting to
        fill (the robot has just crossed the base's rim), say where the robot truly is: the
        reckoning is fixed there, and the places posted again where the odometry will find
        them. (in-home-base) is posted while the gauge does not fall."""
        c = self.config
        filling = self.last_gauge is not None and gauge > self.last_gauge + 1e-6
        # The tank burns every step, moving or not, so a gauge that does not fall says the
        # pump is working: the robot is inside the home base (full, it holds at 1).
        home_now = self.last_gauge is not None and (
            filling or (gauge >= 1.0 - 1e-9 and gauge >= self.last_gauge)
        )
        self.last_gauge = gauge
        entered = home_now and not self.in_home
        if home_now != self.in_home:
            self.in_home = home_now
            if home_now:
                asserts.append("(in-home-base)")
                for place in sorted(self.beyond - set(self.blocked)):
                    retracts.append(f"(travel start {place} ?_)")
                    retracts.append(f"(beyond-reserve {place} ?_)")
                self.beyond.clear()
            else:
                retracts.append("(in-home-base)")
        reckoning = self.reckoning
        if reckoning is None:
            return
        fixed = False
        if held > self.held and plan is not None and plan["action"] == "collect":
            row = self.quarry_rows.get(str(plan["place"]))
            if row is not None and len(reckoning.steps) > self.fixed_at:
                reckoning.fix(now, (row[2], row[3]), c.quarry_radius)
                fixed = True
        elif entered and filling and self.home is not None and len(reckoning.steps) > self.fixed_at:
            reckoning.fix(now, self.home, c.home_radius, rim=True)
            fixed = True
        if not fixed:
            return
        self.fixed_at = len(reckoning.steps)
        self.places_changed = True
        tx, ty = reckoning.here
        drift = (round(here[0] - tx, 3), round(here[1] - ty, 3))
        retracts.append("(odometry-drift ?_ ?_)")
        asserts.append(f"(odometry-drift {_num(drift[0])} {_num(drift[1])})")
        rate = round(reckoning.degrees_per_hour(), 2)
        if rate != self.posted_rate:
            self.posted_rate = rate
            retracts.append("(gyro-drift ?_)")
            asserts.append(f"(gyro-drift {_num(rate)})")

    # ------------------------------------------------------------------ the plan's next stop

    def _plan(self, facts: Any, now: float) -> dict[str, Any] | None:
        """The plan's next stop, read once a plan (its facts are posted together), and asked
        again only when the fact base has changed since."""
        # The robot's position, its fuel and vision's boulders change the base every few
        # cycles; the plan's facts change only when a planner posts.
        generation = generation_of(facts, *_PLAN_PREDICATES)
        if generation is not None and generation == self.plan_generation:
            return self.plan_cache[1] if self.plan_cache is not None else None
        self.plan_generation = generation
        found = facts.query("(and (plan-made ?t) (plan-next ?place ?action ?rocks))", now)
        if not found:
            self.plan_cache = None
            return None
        key = (found[0]["t"], found[0]["place"], found[0]["action"], found[0]["rocks"])
        if self.plan_cache is not None and self.plan_cache[0] == key:
            return self.plan_cache[1]
        made = found[0]
        plan: dict[str, Any] = {
            "made": float(str(made["t"])),
            "place": made["place"],
            "action": made["action"],
            "rocks": made["rocks"],
        }
        at = facts.query("(plan-next-at ?x ?y)", now)
        plan["at"] = (float(at[0]["x"]), float(at[0]["y"])) if at else None
        eta = facts.query("(plan-next-eta ?t)", now)
        plan["eta"] = float(eta[0]["t"]) if eta else None
        parts = facts.query("(plan-next-part ?order ?rocks)", now)
        plan["parts"] = sorted((str(p["order"]), int(str(p["rocks"]))) for p in parts)
        # When the plan is back home at the end of the trip under way (seconds after it was
        # made): what its fuel margin is measured at.
        steps = facts.query("(plan-step ?trip ?stop home ?action ?rocks ?arrive)", now)
        first = [float(str(r["arrive"])) for r in steps if str(r["trip"]) == "1"]
        plan["home_after"] = min(first) if first else None
        self.plan_cache = (key, plan)
        return plan

    # ------------------------------------------------------------------ the bin

    def _bin(
        self,
        held: int,
        now: float,
        facts: Any,
        plan: dict[str, Any] | None,
        asserts: list[str],
        retracts: list[str],
    ) -> None:
        if plan is not None:
            key = (plan["made"], plan["place"], tuple(plan["parts"]))
            if key != self.stop_key:
                self.stop_key = key
                self.credited = {}
        if held > self.held:
            new = held - self.held
            parts = plan["parts"] if plan is not None and plan["action"] == "collect" else []
            for order, wanted in parts:
                take = min(new, wanted - self.credited.get(order, 0))
                if take <= 0:
                    continue
                self.credited[order] = self.credited.get(order, 0) + take
                self.aboard[order] = self.aboard.get(order, 0) + take
                retracts.append(f"(aboard {order} ?_)")
                asserts.append(f"(aboard {order} {self.aboard[order]})")
                new -= take
            if new > 0:
                # Rocks no planned order claims (none should come): kept, for no order.
                asserts.append(f"(spare-rocks {new} {_num(now)})")
        elif held < self.held and held == 0:
            for order, n in sorted(self.aboard.items()):
                retracts.append(f"(aboard {order} ?_)")
                asserts.append(f"(delivered {order} {n} {_num(now)})")
                rows = facts.query(f"(order {order} ?colour ?count ?destination)", now)
                if not rows:
                    continue
                row = rows[0]
                left = int(str(row["count"])) - n
                retracts.append(f"(order {order} ?_ ?_ ?_)")
                if left > 0:
                    asserts.append(f"(order {order} {row['colour']} {left} {row['destination']})")
                else:
                    asserts.append(f"(order-done {order})")
            if self.aboard:
                asserts.append(f"(replan-wanted delivered {_num(now)})")
            self.aboard = {}
        self.held = held

    # ------------------------------------------------------------------ martians

    def _martians(
        self,
        now: float,
        here: Point,
        plan: dict[str, Any] | None,
        facts: Any,
        asserts: list[str],
        retracts: list[str],
    ) -> None:
        c = self.config
        for raw, x, y, seen in self.face.martians():
            name = _name(raw)
            old = self.tracks.get(name)
            if old is None:
                self.tracks[name] = MartianTrack(x, y, seen)
                continue
            if seen <= old.seen:
                continue
            if c.plan_martians and old.reports >= 2 and name not in self.photographed:
                off = math.dist(old.at(seen), (x, y))
                # Only a chase is spoilt by a turn; other plans read the martians afresh
                # when they are redone.
                if off > c.martian_turn and plan is not None and plan["place"] == name:
                    self._raise(plan["made"], "martian-turned", name, asserts)
            self.tracks[name] = old.then(x, y, seen)
        newest = max((t.seen for t in self.tracks.values()), default=None)
        generation = getattr(facts, "generation", None)
        changed = generation is None or generation != self.seen_generation
        self.seen_generation = generation
        if c.plan_martians and changed:
            # Another process's photographs (the interceptor's, on a photograph stop).
            for row in facts.query("(photographed ?m ?t)", now):
                name = _name(str(row["m"]))
                if name not in self.photographed:
                    self.photographed.add(name)
                    if name != str(row["m"]):  # said again in the planner's names
                        asserts.append(f"(photographed {name} {row['t']})")
                    retracts.append(f"(martian {name} ?_ ?_ ?_ ?_ ?_)")
                    self.posted.pop(f"(martian {name} ?_ ?_ ?_ ?_ ?_)", None)
        if c.plan_martians and changed:
            # A chase the sequencer gave up: that martian is left out of the plan for a while.
            for row in facts.query("(chase-failed ?m)", now):
                name = _name(str(row["m"]))
                retracts.append(f"(chase-failed {row['m']})")
                if name not in self.chase_failed:
                    self.chase_failed[name] = now
                    self.martians_seen = None  # post the martians again, without it
        for name, since in sorted(self.chase_failed.items()):
            if now - since >= c.blocked_for:
                del self.chase_failed[name]
                self.martians_seen = None
        if c.plan_martians and newest != self.martians_seen:
            # Posted when the orbiter reports (each change makes the sequencer test its
            # conditions afresh), where the track puts each martian then.
            self.martians_seen = newest
            for name, t in sorted(self.tracks.items()):
                if name in self.photographed or t.reports < 2:
                    continue
                x, y = t.at(now)
                put = f"(martian {name} ?_ ?_ ?_ ?_ ?_)"
                if name in self.chase_failed or not self._chaseable(t, now, here):
                    if self.posted.pop(put, None) is not None:
                        retracts.append(put)
                    continue
                fact = (
                    f"(martian {name} {_num(x)} {_num(y)} {_num(t.vx)} {_num(t.vy)} "
                    f"{c.photo_value})"
                )
                if self.posted.get(put) != fact:
                    retracts.append(put)
                    asserts.append(fact)
                    self.posted[put] = fact
        if changed:
            self.camera_taken = bool(facts.query(c.camera_pattern, now))
        if self.camera_taken:
            self.aimed = None  # the head is another process's for now
            return
        self._photograph(now, here, asserts, retracts)

    def _chaseable(self, track: MartianTrack, now: float, here: Point) -> bool:
        """Whether a chase could meet the martian: where it is now, and where its track puts it
        by the time the robot could have driven there, both ``edge_margin`` inside the world's
        ``bounds`` (martians bounce off the edges, where their tracks no longer hold, and a
        robot 1.5 m wide cannot reach the wall)."""
        c = self.config
        if c.bounds is None:
            return True
        x0, y0, x1, y1 = c.bounds
        m = c.edge_margin
        now_at = track.at(now)
        later = track.at(now + math.dist(here, now_at) / c.speed)
        return all(x0 + m <= x <= x1 - m and y0 + m <= y <= y1 - m for x, y in (now_at, later))

    def _photograph(self, now: float, here: Point, asserts: list[str], retracts: list[str]) -> None:
        """Aim at the nearest martian within reach, and shoot once the head has turned (the
        pan reaches the actuator at the next control cycle)."""
        c = self.config
        heading = self.values[c.pose[2]]
        best: tuple[float, str, float] | None = None
        lo, hi = c.pan_limits
        for name, t in sorted(self.tracks.items()):
            if name in self.photographed:
                continue
            at = t.at(now)
            d = math.dist(here, at)
            if d > c.photo_range:
                continue
            bearing = math.atan2(at[1] - here[1], at[0] - here[0]) - heading
            pan = math.atan2(math.sin(bearing), math.cos(bearing))
            if lo <= pan <= hi and (best is None or d < best[0]):
                best = (d, name, pan)
        if best is None:
            if self.aimed is not None:
                self.face.set_parameter(c.pan_parameter, 0.0)
                self.aimed = None
            return
        if self.aimed == best[1]:
            for m in sorted(set(self.face.photograph() or [])):
                name = _name(m)
                if name not in self.photographed:
                    self.photographed.add(name)
                    asserts.append(f"(photographed {name} {_num(now)})")
                    retracts.append(f"(martian {name} ?_ ?_ ?_ ?_ ?_)")
                    self.posted.pop(f"(martian {name} ?_ ?_ ?_ ?_ ?_)", None)
        self.face.set_parameter(c.pan_parameter, best[2])
        self.aimed = best[1]

    # ------------------------------------------------------------------ the fuel reserve

    def way_home(self, now: float, here: Point, facts: Any) -> float | None:
        """Metres home over the believed boulders (the recovery planner's grid A* on a coarse
        grid, about a millisecond), computed again only when the robot has moved
        ``way_step`` metres or vision's boulders have changed; None without a home or a way."""
        c = self.config
        home = self.place_at.get("home")
        goal = home[1] if home is not None else self.home
        if goal is None or c.bounds is None:
            return None
        generation = getattr(facts, "generation", None)
        # Vision posts its boulders a stereo frame at a time (every 20 s of Robbie's): they are
        # read again at most that often, and only when the fact base has changed.
        if now - self.way_read_at >= c.way_period and (
            generation is None or generation != self.way_generation
        ):
            self.way_generation, self.way_read_at = generation, now
            # Read again only when the boulders' facts have changed since: the whole map,
            # which grows with the run.
            of_boulders = generation_of(facts, "boulder")
            if of_boulders is None or of_boulders != self.way_boulders_generation:
                self.way_boulders_generation = of_boulders
                rows = facts.query("(boulder ?b ?x ?y ?r)", now)
                boulders = tuple(
                    (float(str(r["x"])), float(str(r["y"])), float(str(r["r"]))) for r in rows
                )
                if boulders != self.way_boulders:
                    self.way_boulders = boulders
                    self.way_from = None
        if (
            self.way_from is not None
            and math.dist(self.way_from, here) < c.way_step
            and math.dist(self.way_goal, goal) < c.place_step
        ):
            return self.way_metres
        self.way_from, self.way_goal = here, goal
        straight = math.dist(here, goal)
        if straight <= c.home_radius:
            self.way_metres = straight
            return straight
        try:
            bounds = self.bounds_seen if self.bounds_seen is not None else c.bounds
            path = grid_path(here, goal, list(self.way_boulders), bounds, cell=c.way_cell)
        except Exception:
            path = []
        if len(path) < 2:
            self.way_metres = None
            return None
        self.way_metres = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
        return self.way_metres

    def _reserve(
        self,
        now: float,
        here: Point,
        fuel: float,
        plan: dict[str, Any] | None,
        facts: Any,
        asserts: list[str],
        retracts: list[str],
    ) -> None:
        """The fuel reserve from the believed map: the planner is told the way home's seconds
        (``(travel start home ?s)``: the believed way, not the straight line, times the detour
        factor), and when the fuel left is under them and ``fuel_margin`` on a plan not already
        going home, it replans (``fuel-reserve``, once a plan)."""
        c = self.config
        metres = self.way_home(now, here, facts)
        if metres is None:
            return
        seconds = math.ceil(metres * c.detour / c.speed)
        step = max(1, math.ceil(c.fuel_step))
        posted = self.posted.get("(travel start home ?_)")
        if posted is None or abs(int(posted.split()[3].rstrip(")")) - seconds) >= step * 6:
            retracts.append("(travel start home ?_)")
            fact = f"(travel start home {seconds})"
            asserts.append(fact)
            self.posted["(travel start home ?_)"] = fact
        if plan is None or plan["place"] == "home":
            return
        if fuel < seconds + c.fuel_margin and (plan["made"], "fuel-reserve") not in self.raised:
            self.raised.add((plan["made"], "fuel-reserve"))
            place = str(plan["place"])
            if c.reserve_home and place not in self.beyond:
                # The planner's way home from the stop is its straight line, the reserve's
                # from here the believed one: replanned, it chose the same stop again, every
                # 27 s for minutes (seeds 7 and 10), so the stop is out of reach until home.
                self.beyond.add(place)
                retracts.append(f"(travel start {place} ?_)")
                asserts.append(f"(travel start {place} {math.ceil(c.tank_seconds) * 10})")
                asserts.append(f"(beyond-reserve {place} {_num(now)})")
            self._raise(plan["made"], "fuel-reserve", str(math.floor(fuel)), asserts)

    # ------------------------------------------------------------------ blocked ways

    def _blocked(
        self, now: float, plan: dict[str, Any] | None, asserts: list[str], retracts: list[str]
    ) -> None:
        """A place the navigator finds no way to is out of reach from here for a while: the
        planner is told so by a travel estimate beyond any tank, and replans; it returns to it
        later, from elsewhere."""
        c = self.config
        read = getattr(self.face, "read", None)
        status = None
        if read is not None:
            try:
                status = float(read(c.status_channel))
            except Exception:
                status = None
        # Only a report that comes while this stop is pursued: the navigator's 1 stays on the
        # channel until the next leg starts, and read again under the plan made after it, it
        # blamed a stop the robot had not set out for (rocks seeds 2, 7, 8 and 13: the stop
        # after a blocked one reported blocked half a second after it was planned).
        fresh = status == 1.0 and self.status_was != 1.0
        self.status_was = status
        if fresh and plan is not None and plan["action"] in ("collect", "deliver"):
            place = str(plan["place"])
            if place not in self.blocked:
                self.blocked[place] = now
                asserts.append(f"(way-blocked {place} {_num(now)})")
                asserts.append(f"(travel start {place} {math.ceil(c.tank_seconds) * 10})")
                self._raise(plan["made"], "blocked", place, asserts)
        for place, since in sorted(self.blocked.items()):
            if now - since >= c.blocked_for:
                del self.blocked[place]
                retracts.append(f"(travel start {place} ?_)")
                retracts.append(f"(way-blocked {place} ?_)")
                asserts.append(f"(way-open-again {place} {_num(now)})")

    # ------------------------------------------------------------------ replanning

    def _raise(self, made: float, reason: str, what: str, asserts: list[str]) -> None:
        key = (made, reason, what)
        if key not in self.raised:
            self.raised.add(key)
            asserts.append(f"(replan-wanted {reason} {what})")

    def _triggers(
        self,
        now: float,
        here: Point,
        fuel: float,
        plan: dict[str, Any] | None,
        asserts: list[str],
        retracts: list[str],
    ) -> None:
        if plan is None:
            return
        c = self.config
        if plan["action"] == "collect" and self.quarry_feed is not None:
            q = str(plan["place"])
            fact = self.quarry_facts.get(q)
            wanted = sum(n for _, n in plan["parts"]) - sum(self.credited.values())
            if fact is not None and wanted > 0:
                rocks = int(fact.split()[3])
                if rocks < wanted:
                    self._raise(plan["made"], "quarry-short", q, asserts)
        key = (plan["made"], plan["place"], plan["action"])
        if key != self.followed:
            self.followed = key
            self.plan_fuel = fuel
            self.nearest = math.inf
            self.nearest_at = now
            self.set_out = (now, math.dist(here, plan["at"]) if plan["at"] is not None else None)
            for place in sorted(self.measured - set(self.blocked)):
                retracts.append(f"(travel start {place} ?_)")  # used by the plan just made
            self.measured = set()
        if plan["at"] is not None and plan["eta"] is not None:
            left = math.dist(here, plan["at"]) * c.detour / c.speed
            late = now + left - plan["eta"]
            if math.dist(here, plan["at"]) <= 3.0 or late <= 0.0 or plan["place"] == "home":
                return  # on the way home, where the tank fills, there is nothing to replan
            if plan["home_after"] is not None:
                # Late is only fuel lower than planned: the plan needs redoing when what it
                # leaves in the tank at home, less the lateness, falls below the margin (or
                # below half of itself, for a plan that keeps less than the margin).
                planned = self.plan_fuel - plan["home_after"]
                floor = min(c.fuel_margin, planned / 2.0)
                short = late > c.late_floor and planned - late < floor
            else:
                short = late > c.late_margin
            if short and (plan["made"], "fuel-low") not in self.raised:
                self.raised.add((plan["made"], "fuel-low"))  # once a plan
                self._raise(plan["made"], "fuel-low", str(math.floor(late)), asserts)
                self._measured_travel(now, here, plan, asserts, retracts)

    def _measured_travel(
        self,
        now: float,
        here: Point,
        plan: dict[str, Any],
        asserts: list[str],
        retracts: list[str],
    ) -> None:
        """The replan a lateness asks for gets the travel estimate the robot measured: the rest
        of the way at the speed it has made good toward the stop since the plan was made, not
        the planner's straight line times its detour factor, which was too hopeful."""
        c = self.config
        place = str(plan["place"])
        began, start = self.set_out
        if start is None or place in self.blocked or plan["action"] not in ("collect", "deliver"):
            return
        left = math.dist(here, plan["at"])
        made_good = (start - left) / max(now - began, 1.0)
        hopeful = left * c.detour / c.speed
        seconds = left / made_good if made_good > 0.0 else math.inf
        estimate = math.ceil(min(max(seconds, hopeful), c.tank_seconds * 10))
        retracts.append(f"(travel start {place} ?_)")
        asserts.append(f"(travel start {place} {estimate})")
        self.measured.add(place)

    def _stalled(
        self, now: float, here: Point, plan: dict[str, Any] | None, asserts: list[str]
    ) -> None:
        """A detour so long that the stop seems out of reach from here (the navigator boxed in,
        or going round and round): no nearer by ``stall_progress`` metres in ``stall_after``
        seconds. A quarry or site is then taken out of the plan as a blocked way is; the way
        home has no other, so it is only said."""
        c = self.config
        if plan is None or plan["at"] is None:
            return
        d = math.dist(here, plan["at"])
        if d < self.nearest - c.stall_progress:
            self.nearest, self.nearest_at = d, now
            return
        if d <= 3.0 or now - self.nearest_at < c.stall_after:
            return
        place = str(plan["place"])
        self.nearest, self.nearest_at = d, now  # once a stall, then watch again
        if plan["action"] not in ("collect", "deliver"):
            asserts.append(f"(detour home {_num(now)})")
            return
        if place not in self.blocked:
            self.blocked[place] = now
            asserts.append(f"(way-blocked {place} {_num(now)})")
            asserts.append(f"(travel start {place} {math.ceil(c.tank_seconds) * 10})")
            self._raise(plan["made"], "detour", place, asserts)

    def _stuck(
        self, now: float, here: Point, plan: dict[str, Any] | None, asserts: list[str]
    ) -> None:
        """A robot that has not moved ``stuck_move`` metres in ``stuck_after`` seconds, away
        from home and from its next stop, is wedged (tilted on a rock, boxed in by what it
        bumped): ``(stuck ?since)``, once a spell, so that the sequencer backs it off."""
        c = self.config
        if self.still is None or math.dist(self.still[0], here) >= c.stuck_move:
            self.still = (here, now)
            return
        at_stop = plan is not None and plan["at"] is not None and math.dist(here, plan["at"]) <= 3.0
        if self.in_home or at_stop or plan is None or not self.posted_fuel:
            self.still = (here, now)  # at home, at the stop, or with no fuel to move with
            return
        if now - self.still[1] >= c.stuck_after:
            asserts.append(f"(stuck {_num(self.still[1])})")
            self.still = (here, now)


class SituationComputation(UpdateComputation):
    """One start of the situation process: an update per granted unit, never done."""

    def __init__(self, situation: Situation, facts: Any, clock: Callable[[], float]) -> None:
        self.situation = situation
        self.facts = facts
        self.clock = clock
        super().__init__()

    def update(self) -> tuple[tuple[Post, ...], bool]:
        """One update (see :class:`~atlantis.engines.UpdateComputation`)."""
        asserts, retracts = self.situation.update(self.clock(), self.facts)
        posts: tuple[Post, ...] = ()
        if asserts or retracts:
            posts = (Post(self.work, tuple(asserts), tuple(retracts)),)
        return posts, False

    def cancel(self) -> None:
        """Stop (the situation keeps what it knows for the next start)."""
        self.cancelled = True


def situation_factory(
    face: Any,
    clock: Callable[[], float],
    options: Mapping[str, Any],
    feeds: Mapping[str, Any],
) -> Callable[[tuple[Any, ...], Any, float], SituationComputation]:
    """A process factory over one :class:`Situation` (kept across starts); ``options`` are
    :class:`SituationConfig` fields. Raises ValueError naming an unknown option, a sensor the
    robot lacks or a feed the mission does not declare."""
    known = {f.name for f in fields(SituationConfig)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise ValueError(f"unknown situation options: {', '.join(unknown)}")
    values: dict[str, Any] = {}
    for key, value in options.items():
        if key == "orders":
            values[key] = tuple(dict(v) for v in value)
            for v in values[key]:
                missing = {"at", "name", "colour", "count"} - set(v)
                if missing:
                    raise ValueError(f"an order of the feed lacks {', '.join(sorted(missing))}")
        else:
            values[key] = tuple(value) if isinstance(value, list) else value
    config = SituationConfig(**values)
    for sensor in (*config.pose, config.fuel_sensor, config.storage_sensor):
        try:
            face.sensor(sensor)
        except Exception as err:
            raise ValueError(
                f"the situation reads sensor {sensor!r}, which the robot does not have: {err}"
            ) from err
    situation = Situation(face, config, feeds)

    def factory(args: tuple[Any, ...], facts: Any, now: float) -> SituationComputation:
        return SituationComputation(situation, facts, clock)

    return factory
