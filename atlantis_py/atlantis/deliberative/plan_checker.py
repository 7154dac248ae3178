"""An independent checker for the plans of Experiment 3's task planner (thesis 5.4.3).

The planner and its baseline build plans from the same trip model (``trip_routes`` and
``trip_candidates``), so a mistake there would be shared by both and invisible when one is
compared with the other. This checker shares none of that code: it re-simulates a plan stop by
stop from the instance alone (its places, travel times, durations, quarries, orders and
martians) and reports every claim of the plan that the simulation does not bear out, and every
rule of the task the plan breaks:

- trips follow one another, the first leaving the robot's position at time 0, every later one
  leaving home when the previous one ended, and each ending by unloading at home;
- times are travel plus the actions' durations; a martian is met where it really is then;
- fuel burns one second a second, is refilled only at home, and after every action the robot can
  still drive straight home ("the robot must never be unable to get home");
- the load never exceeds the storage, rocks come from quarries of their colour that have them,
  and go only to their order's destination, never more than the order asked for;
- at most one photograph, and only as the first thing the robot does.

>>> from atlantis.deliberative.task_generator import generate_task_instance
>>> from atlantis.deliberative.task_planner import plan_tasks
>>> instance = generate_task_instance(orders=3, seed=2)
>>> check_plan(instance, plan_tasks(instance))
[]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from atlantis.deliberative.task_instance import HOME, Martian, TaskInstance
from atlantis.deliberative.task_planner import PlanStop, TaskPlan

__all__ = ["MEETING_TOLERANCE", "PlanViolation", "assert_valid_plan", "check_plan"]

MEETING_TOLERANCE = 0.5
"""Metres a martian may be from the meeting point at the planned time: the planner rounds the
intercept to whole seconds, and martians move a few centimetres a second."""

_ACTIONS = ("collect", "deliver", "photograph", "unload")


class PlanViolation(AssertionError):
    """A plan that breaks the rules of the task or misstates its own times, fuel or load.
    ``violations`` lists what :func:`check_plan` found."""

    def __init__(self, violations: Sequence[str]) -> None:
        self.violations = tuple(violations)
        super().__init__(
            f"{len(self.violations)} plan violation(s):\n"
            + "\n".join(f"  - {v}" for v in self.violations)
        )


def assert_valid_plan(instance: TaskInstance, plan: TaskPlan) -> None:
    """Raise :class:`PlanViolation` listing every violation, if the plan has any."""
    violations = check_plan(instance, plan)
    if violations:
        raise PlanViolation(violations)


@dataclass
class _Robot:
    """The simulated state: where the robot is (a place name, or a point once it has met a
    martian), the time, its fuel and what it carries."""

    place: str
    point: tuple[float, float]
    time: int
    fuel: int
    carried: dict[str, int]
    delivered: dict[str, int] = field(default_factory=dict)
    taken: dict[str, int] = field(default_factory=dict)
    off_map: bool = False  # at a martian's meeting point, which has no place name

    @property
    def load(self) -> int:
        """Rocks aboard, for all orders."""
        return sum(self.carried.values())


def _at_home_full(instance: TaskInstance) -> bool:
    """The robot is at home with a full tank and nothing aboard, so its plan may begin with a
    trip from home (there is nothing to do before it)."""
    return (
        instance.travel_time("start", HOME) == 0
        and instance.fuel >= instance.fuel_capacity
        and not any(instance.aboard.values())
    )


def _martian_at(martian: Martian, t: float) -> tuple[float, float]:
    """Where a martian is t seconds from now, moving straight on as reported."""
    return (
        martian.position[0] + martian.velocity[0] * t,
        martian.position[1] + martian.velocity[1] * t,
    )


class _Checker:
    """One pass over a plan, collecting violations as it re-simulates it."""

    def __init__(self, instance: TaskInstance, plan: TaskPlan) -> None:
        self.inst = instance
        self.plan = plan
        self.out: list[str] = []
        self.martians = {m.name: m for m in instance.martians}
        self.quarries = {q.name: q for q in instance.quarries}
        self.sites = {s.name for s in instance.sites}
        self.orders = {o.name: o for o in instance.orders}
        self.photo_value = 0
        self.photos = 0

    def fail(self, where: str, message: str) -> None:
        """Record a violation, prefixed by where in the plan it is."""
        self.out.append(f"{where}: {message}")

    # ------------------------------------------------------------------------ travel

    def seconds_to(self, robot: _Robot, place: str) -> int:
        """Travel seconds from where the robot is to a named place."""
        if robot.off_map:
            return self.inst.seconds_between(robot.point, self.inst.places[place])
        return self.inst.travel_time(robot.place, place)

    def check_fuel_home(self, robot: _Robot, where: str) -> None:
        """After an action the fuel left must still take the robot straight home."""
        need = self.seconds_to(robot, HOME)
        if robot.fuel < need:
            self.fail(
                where,
                f"{robot.fuel} s of fuel left but home is {need} s away: "
                "the robot could not get home",
            )

    # ------------------------------------------------------------------------ the plan

    def run(self) -> list[str]:
        """Simulate the trips in order and return every violation found."""
        inst, plan = self.inst, self.plan
        if not plan.trips:
            self.fail("plan", "has no trips")
            return self.out
        robot = _Robot("start", inst.position, 0, inst.fuel, dict(inst.aboard))
        for i, trip in enumerate(plan.trips, 1):
            where = f"trip {i}"
            if i == 1:
                allowed = {"start", *self.martians}
                if _at_home_full(inst):
                    allowed.add(HOME)
                if trip.origin not in allowed:
                    self.fail(where, f"the first trip starts from {trip.origin!r}")
                if trip.departs != 0:
                    self.fail(where, f"departs at {trip.departs} s, not at 0 s")
                start_fuel = inst.fuel
                if trip.origin == HOME and HOME in allowed:
                    # At home and full the plan may start from home: the robot is there, and
                    # its legs are the home base's (travel estimates may name either place).
                    robot.place = HOME
            else:
                if trip.origin != HOME:
                    self.fail(where, f"a later trip starts from {trip.origin!r}, not from home")
                if trip.departs != robot.time:
                    self.fail(
                        where,
                        f"departs at {trip.departs} s but the previous trip ended at "
                        f"{robot.time} s",
                    )
                robot.place, robot.point, robot.off_map = HOME, inst.home, False
                start_fuel = inst.fuel_capacity
            departs = robot.time
            robot.fuel = start_fuel
            if not trip.stops:
                self.fail(where, "has no stops")
                continue
            if trip.origin in self.martians and trip.stops[0].place != trip.origin:
                self.fail(where, f"starts from {trip.origin} but does not photograph it first")
            for j, stop in enumerate(trip.stops, 1):
                self.stop(
                    robot,
                    stop,
                    f"{where} stop {j} ({stop.action} at {stop.place})",
                    first=(i == 1 and j == 1),
                    departs=departs,
                    start_fuel=start_fuel,
                )
                if stop.action == "unload" and j != len(trip.stops):
                    self.fail(f"{where} stop {j}", "unloads at home before the trip's end")
            last = trip.stops[-1]
            if last.action != "unload" or last.place != HOME:
                self.fail(where, f"ends with {last.action} at {last.place}, not unload at home")
                # The robot must still get home and refuel before the next trip: not simulated.
        self.totals(robot)
        return self.out

    def stop(
        self,
        robot: _Robot,
        stop: PlanStop,
        where: str,
        first: bool,
        departs: int,
        start_fuel: int,
    ) -> None:
        """Simulate one stop: travel there, do the action, and compare the plan's times, fuel
        and load with the simulation's."""
        inst = self.inst
        d = inst.durations
        if stop.action not in _ACTIONS:
            self.fail(where, f"unknown action {stop.action!r}")
            return
        # Arrival: travel from where the robot is, or the meeting with a martian.
        if stop.action == "photograph":
            arrive = self.meet(robot, stop, where, first)
        else:
            if stop.place not in inst.places:
                self.fail(where, f"{stop.place!r} is not a place of the instance")
                return
            arrive = robot.time + self.seconds_to(robot, stop.place)
            robot.place, robot.point, robot.off_map = stop.place, inst.places[stop.place], False
        if stop.arrive != arrive:
            self.fail(where, f"arrives at {stop.arrive} s; the travel times give {arrive} s")
        robot.time = arrive
        robot.fuel = start_fuel - (arrive - departs)
        if robot.fuel < 0:
            self.fail(where, f"runs out of fuel on the way ({robot.fuel} s)")
        for order, n in stop.rocks:
            if n <= 0:
                self.fail(where, f"names {n} rocks for {order}")
            if order not in self.orders:
                self.fail(where, f"names no order of the instance: {order!r}")
        rocks = [(o, n) for o, n in stop.rocks if o in self.orders and n > 0]
        if stop.action == "collect":
            duration = d.collect
            self.collect(robot, stop.place, rocks, where)
        elif stop.action == "deliver":
            duration = d.deliver
            self.deliver(robot, stop.place, rocks, where)
        elif stop.action == "unload":
            fuel_on_arrival = robot.fuel
            if stop.fuel != fuel_on_arrival:
                self.fail(
                    where, f"reports {stop.fuel} s of fuel on arrival; it is {fuel_on_arrival} s"
                )
            if stop.place != HOME:
                self.fail(where, "unloads away from home")
            self.deliver(robot, HOME, rocks, where)
            # Refuelling a tank that is full already takes no time (a plan that does nothing).
            full = fuel_on_arrival >= inst.fuel_capacity and not rocks
            duration = 0 if full and stop.depart == arrive else d.refuel
        else:
            duration = d.photograph
        depart = arrive + duration
        if stop.depart != depart:
            self.fail(where, f"departs at {stop.depart} s; arriving at {arrive} s it is {depart} s")
        robot.time = depart
        if stop.action == "unload":
            robot.fuel = inst.fuel_capacity
        else:
            robot.fuel = start_fuel - (depart - departs)
            if stop.fuel != robot.fuel:
                self.fail(where, f"reports {stop.fuel} s of fuel; it is {robot.fuel} s")
            if robot.fuel < 0:
                self.fail(where, f"runs out of fuel ({robot.fuel} s)")
            self.check_fuel_home(robot, where)
        if not 0 <= robot.load <= inst.storage:
            self.fail(where, f"carries {robot.load} rocks; the storage holds {inst.storage}")
        if stop.load != robot.load:
            self.fail(where, f"reports a load of {stop.load}; it is {robot.load}")

    def meet(self, robot: _Robot, stop: PlanStop, where: str, first: bool) -> int:
        """Check a photograph: the first stop, of a martian the robot can reach by the planned
        time and that is then where the robot is. Returns the arrival time."""
        inst = self.inst
        self.photos += 1
        if self.photos > 1:
            self.fail(where, "a second photograph")
        if not first:
            self.fail(where, "a photograph that is not the first thing the robot does")
        martian = self.martians.get(stop.place)
        if martian is None:
            self.fail(where, f"photographs {stop.place!r}, which is no martian of the instance")
            return stop.arrive
        if stop.rocks:
            self.fail(where, "a photograph that moves rocks")
        if first and self.plan.trips[0].origin != martian.name:
            self.fail(where, f"the trip's origin is {self.plan.trips[0].origin!r}, not the martian")
        meeting = inst.meeting(martian.name)
        if meeting is None:
            self.fail(where, f"the robot cannot catch {martian.name}")
            return stop.arrive
        _, point = meeting
        arrive = stop.arrive
        # The robot must be able to get to the meeting point by the time it says it is there...
        reach = inst.seconds_between(robot.point, point)
        if reach > arrive - robot.time + 1:
            self.fail(
                where,
                f"meets {martian.name} at {arrive} s but the meeting point is {reach} s away",
            )
        # ...and the martian, moving straight on, must be there then.
        gap = math.dist(_martian_at(martian, arrive), point)
        if gap > MEETING_TOLERANCE:
            self.fail(where, f"{martian.name} is {gap:.2f} m from the meeting point at {arrive} s")
        robot.point, robot.off_map, robot.place = point, True, martian.name
        self.photo_value = martian.value
        return arrive

    def collect(self, robot: _Robot, place: str, rocks: list[tuple[str, int]], where: str) -> None:
        """Take rocks aboard: only at a quarry, of its colour, within its stock and the
        orders' counts."""
        quarry = self.quarries.get(place)
        if quarry is None:
            self.fail(where, f"collects at {place}, which is no quarry")
            return
        for o, n in rocks:
            order = self.orders[o]
            if order.colour != quarry.colour:
                self.fail(
                    where,
                    f"collects {n} rocks for {o} ({order.colour}) at a {quarry.colour} quarry",
                )
                continue
            robot.carried[o] = robot.carried.get(o, 0) + n
            robot.taken[place] = robot.taken.get(place, 0) + n
            if robot.carried[o] + robot.delivered.get(o, 0) > order.count:
                self.fail(where, f"collects more rocks for {o} than its {order.count}")
        if robot.taken.get(place, 0) > quarry.rocks:
            self.fail(
                where,
                f"{robot.taken[place]} rocks taken from {place} in all; it has {quarry.rocks}",
            )

    def deliver(self, robot: _Robot, place: str, rocks: list[tuple[str, int]], where: str) -> None:
        """Hand rocks over at a site or the home base: only rocks aboard, only for orders
        bound there, never more than an order asked for."""
        if place != HOME and place not in self.sites:
            self.fail(where, f"delivers at {place}, which is no delivery site")
            return
        for o, n in rocks:
            order = self.orders[o]
            if order.destination != place:
                self.fail(where, f"delivers {o} at {place}; it is bound for {order.destination}")
                continue
            have = robot.carried.get(o, 0)
            if n > have:
                self.fail(where, f"delivers {n} rocks for {o} but only {have} are aboard")
                n = have
            robot.carried[o] = have - n
            robot.delivered[o] = robot.delivered.get(o, 0) + n
            if robot.delivered[o] > order.count:
                self.fail(
                    where,
                    f"{robot.delivered[o]} rocks delivered for {o}; it asked for {order.count}",
                )

    def totals(self, robot: _Robot) -> None:
        """Compare the plan's summary (rocks delivered and wanted, duration, photograph, rocks
        kept aboard) with the simulation's."""
        plan = self.plan
        delivered = sum(robot.delivered.values())
        if plan.delivered != delivered:
            self.fail(
                "plan", f"claims {plan.delivered} rocks delivered; the trips deliver {delivered}"
            )
        wanted = sum(o.count for o in self.inst.orders)
        if plan.wanted != wanted:
            self.fail("plan", f"claims {plan.wanted} rocks wanted; the orders want {wanted}")
        if plan.duration != robot.time:
            self.fail("plan", f"claims a duration of {plan.duration} s; it ends at {robot.time} s")
        if plan.photo_value != self.photo_value:
            self.fail(
                "plan",
                f"claims a photograph worth {plan.photo_value} s; it is worth {self.photo_value} s",
            )
        kept = tuple(sorted(o for o, n in robot.carried.items() if n > 0))
        if tuple(sorted(plan.kept)) != kept:
            self.fail("plan", f"claims {list(plan.kept)} kept aboard; at the end {list(kept)} are")


def check_plan(instance: TaskInstance, plan: TaskPlan) -> list[str]:
    """Every way the plan breaks the task's rules or misstates its own times, fuel, load and
    totals, re-simulated from the instance alone; empty when the plan is valid."""
    return _Checker(instance, plan).run()
