"""The task planner of Experiment 3 (thesis 5.4.3) against an independent checker and the
thesis's own linear planner (the baseline over total orderings of the orders).

Random instances (small enough for the exponential baseline) must give plans the checker
accepts from both planners, and the answer-set plan must never be worse than the baseline's.
The checker itself is tested the other way round: valid plans broken on purpose must be caught.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atlantis.deliberative.asp import PlannerError
from atlantis.deliberative.baseline import plan_by_orderings
from atlantis.deliberative.plan_checker import PlanViolation, assert_valid_plan, check_plan
from atlantis.deliberative.planner_processes import task_instance_facts, task_instance_from_facts
from atlantis.deliberative.reference import reference_optimum
from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_instance import (
    HOME,
    TASK_FACT_PATTERNS,
    TOML_SCHEMA,
    Durations,
    InstanceError,
    Martian,
    Order,
    Quarry,
    Site,
    TaskInstance,
    load_task_instance,
    parse_task_instance,
    task_instance_toml,
)
from atlantis.deliberative.task_planner import (
    SPARE_PARTS,
    IncrementalTaskPlanner,
    PlannedTrip,
    PlanStop,
    TaskPlan,
    plan_tasks,
    situation_facts,
    task_facts,
)
from atlantis.deliberative.trip_candidates import order_parts
from atlantis.deliberative.trip_routes import leg_times, world_legs
from atlantis.facts import FactBase

ROOT = Path(__file__).resolve().parents[1]

# ------------------------------------------------------------------------------ strategies


@st.composite
def generated(draw: st.DrawFn) -> TaskInstance:
    """An instance as the generator makes them: the robot at home with a full tank."""
    return generate_task_instance(
        orders=draw(st.integers(1, 6)),
        seed=draw(st.integers(0, 10_000)),
        quarries=draw(st.integers(1, 5)),
        sites=draw(st.integers(0, 3)),
        martians=draw(st.integers(0, 2)),
        storage=draw(st.integers(1, 6)),
        fuel_capacity=draw(st.integers(900, 5000)),
        max_count=draw(st.integers(1, 6)),
    )


@st.composite
def midway(draw: st.DrawFn) -> TaskInstance:
    """An instance in the middle of things: the robot away from home, partly fuelled (perhaps
    too little to do anything but go home), with rocks aboard for some orders."""
    inst = draw(generated())
    x = draw(st.floats(-22.0, 22.0, allow_nan=False))
    y = draw(st.floats(-17.0, 17.0, allow_nan=False))
    fuel = draw(st.integers(inst.fuel_capacity // 6, inst.fuel_capacity))
    aboard: dict[str, int] = {}
    room = inst.storage
    for order in inst.orders:
        n = draw(st.integers(0, min(order.count, room)))
        room -= n
        if n:
            aboard[order.name] = n
    return dataclasses.replace(inst, position=(round(x, 2), round(y, 2)), fuel=fuel, aboard=aboard)


def any_instance() -> st.SearchStrategy[TaskInstance]:
    return st.one_of(generated(), midway())


def _plan_or_none(inst: TaskInstance) -> TaskPlan | None:
    """The trip model's plan (the exact search has tests of its own), or None."""
    try:
        return plan_tasks(inst, proof_nodes=0)
    except PlannerError:
        return None


def _replan_as_afresh(
    planner: IncrementalTaskPlanner,
    inst: TaskInstance,
    on_plan: Callable[[TaskPlan], None] | None = None,
) -> TaskPlan | None:
    """The planner's replan of ``inst``, checked against a solve from scratch: both fail, or
    the replan is valid, proven within the trip model and as cheap, or cheaper still (an
    order slot's plan can deliver part of an order short of stock, which the trip model
    cannot). None when both fail."""
    fresh = _plan_or_none(inst)
    try:
        plan = planner.replan(inst, on_plan=on_plan)
    except PlannerError:
        assert fresh is None
        return None
    assert fresh is not None
    assert_valid_plan(inst, plan)
    assert plan.cost <= fresh.cost
    assert plan.model_optimal or plan.cost < fresh.cost
    return plan


# ------------------------------------------------------------ planners against the checker


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(any_instance())
def test_asp_and_baseline_plans_are_valid_and_asp_is_no_worse(inst: TaskInstance) -> None:
    plan = _plan_or_none(inst)
    base = plan_by_orderings(inst)
    assert base.complete
    # Both find a plan, or neither does (the robot cannot get home with the fuel it has).
    assert (plan is None) == (base.plan is None)
    if plan is None or base.plan is None:
        return
    assert_valid_plan(inst, plan)
    assert_valid_plan(inst, base.plan)
    # The cost vectors are what the plans say: most rocks, then least time less the photo.
    for p in (plan, base.plan):
        assert p.cost == (-p.delivered, p.duration - p.photo_value)
    assert plan.cost <= base.plan.cost
    if plan.optimal:
        assert plan.delivered >= base.plan.delivered


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(generated())
def test_the_stop_by_stop_encoding_decodes_to_a_plan_the_checker_accepts(
    inst: TaskInstance,
) -> None:
    # task_steps.lp reads only the situation facts (no rocks aboard, no martians), so it is
    # given instances from home; whatever answer it has when stopped is a valid plan.
    try:
        plan = plan_tasks(inst, encoding="task_steps", time_limit=0.5)
    except PlannerError as err:
        assert err.code == "time_limit"
        return
    assert_valid_plan(inst, plan)
    assert plan.cost[0] == -plan.delivered


def test_an_encoding_of_another_vocabulary_is_refused_as_a_plan(tmp_path: Path) -> None:
    enc = tmp_path / "own.lp"
    enc.write_text("pick(T) :- trip(T,first,_,_).\n#show pick/1.\n", encoding="utf-8")
    with pytest.raises(PlannerError, match="neither first/1"):
        plan_tasks(generate_task_instance(orders=2, seed=1), encoding=enc)


@settings(max_examples=25, deadline=None)
@given(any_instance())
def test_planning_is_deterministic(inst: TaskInstance) -> None:
    first = _plan_or_none(inst)
    second = _plan_or_none(inst)
    if first is None or second is None:
        assert first is second
        return
    assert first.trips == second.trips
    assert first.cost == second.cost
    assert first.facts() == second.facts()


@settings(max_examples=60, deadline=None)
@given(any_instance())
def test_instance_toml_round_trip(inst: TaskInstance) -> None:
    text = task_instance_toml(inst, comment="a round trip")
    assert parse_task_instance(text, "round.toml", inst.name) == inst


# ------------------------------------------------------------ the checker catches mistakes

INSTANCE = """\
home = [0.0, 0.0]

[robot]
position = [0.0, 0.0]
fuel_capacity = 5000
storage = 3

[[quarry]]
name = "q1"
colour = "red"
rocks = 4
position = [10.0, 0.0]

[[quarry]]
name = "q2"
colour = "blue"
rocks = 3
position = [0.0, 10.0]

[[site]]
name = "s1"
position = [10.0, 10.0]

[[site]]
name = "s2"
position = [-10.0, 10.0]

[[order]]
name = "o1"
colour = "red"
count = 2
destination = "s1"

[[order]]
name = "o2"
colour = "blue"
count = 1
destination = "home"

[[order]]
name = "o3"
colour = "red"
count = 2
destination = "home"
"""


@pytest.fixture(scope="module")
def planned() -> tuple[TaskInstance, TaskPlan]:
    """A small instance and the trip model's optimal plan (no exact search: the checker's tests
    need its shape): two trips (five rocks, room for three), both collecting at q1, one
    delivering at s1."""
    inst = parse_task_instance(INSTANCE, "fixed.toml", "fixed")
    plan = plan_tasks(inst, proof_nodes=0)
    assert plan.model_optimal and not plan.optimal
    assert check_plan(inst, plan) == []
    collects = [s for t in plan.trips for s in t.stops if s.action == "collect"]
    assert sum(1 for s in collects if s.place == "q1") == 2
    assert any(s.action == "deliver" and s.place == "s1" for t in plan.trips for s in t.stops)
    return inst, plan


def _find(plan: TaskPlan, action: str, place: str | None = None) -> tuple[int, int]:
    """(trip index, stop index) of the first stop with that action (and place)."""
    for i, trip in enumerate(plan.trips):
        for j, s in enumerate(trip.stops):
            if s.action == action and (place is None or s.place == place):
                return i, j
    raise AssertionError(f"no {action} stop")


def _with_stop(plan: TaskPlan, at: tuple[int, int], **changes: object) -> TaskPlan:
    """The plan with one stop changed."""
    i, j = at
    trip = plan.trips[i]
    stops = list(trip.stops)
    stops[j] = dataclasses.replace(stops[j], **changes)  # type: ignore[arg-type]
    trips = list(plan.trips)
    trips[i] = dataclasses.replace(trip, stops=tuple(stops))
    return dataclasses.replace(plan, trips=tuple(trips))


def _reported(violations: list[str], *words: str) -> bool:
    return any(all(w in v for w in words) for v in violations)


def test_too_much_load_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    # The same plan on a robot with room for one rock fewer than it carries at once.
    most = max(s.load for t in plan.trips for s in t.stops)
    smaller = dataclasses.replace(inst, storage=most - 1)
    violations = check_plan(smaller, plan)
    assert _reported(violations, "storage holds")


def test_a_collect_of_the_wrong_colour_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "collect", "q2")  # blue
    bad = _with_stop(plan, at, rocks=(("o3", 1),))  # o3 is red
    assert _reported(check_plan(inst, bad), "o3", "blue quarry")


def test_a_collect_away_from_a_quarry_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "collect", "q1")
    assert _reported(check_plan(inst, _with_stop(plan, at, place="s2")), "no quarry")


def test_a_quarry_emptied_twice_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    # q1 with only the rocks for one of the two trips that collect there.
    taken = plan.trips[_find(plan, "collect", "q1")[0]]
    first = next(s for s in taken.stops if s.place == "q1")
    quarries = tuple(
        dataclasses.replace(q, rocks=sum(n for _, n in first.rocks)) if q.name == "q1" else q
        for q in inst.quarries
    )
    violations = check_plan(dataclasses.replace(inst, quarries=quarries), plan)
    assert _reported(violations, "taken from q1")


def test_fuel_too_low_to_get_home_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    # Less fuel at the start, and the plan's fuel figures lowered to match, so only the rule
    # "never unable to get home" is broken: the first trip's longest need is a little short.
    trip = plan.trips[0]
    spare = min(s.fuel - _home_seconds(inst, s.place) for s in trip.stops[:-1])
    cut = spare + 1
    low = dataclasses.replace(inst, fuel=inst.fuel - cut)
    stops = tuple(dataclasses.replace(s, fuel=s.fuel - cut) for s in trip.stops)
    bad = dataclasses.replace(plan, trips=(dataclasses.replace(trip, stops=stops), *plan.trips[1:]))
    violations = check_plan(low, bad)
    assert _reported(violations, "could not get home")
    assert not _reported(violations, "reports")


def _home_seconds(inst: TaskInstance, place: str) -> int:
    return inst.travel_time(place, HOME)


def test_misreported_fuel_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "deliver")
    fuel = plan.trips[at[0]].stops[at[1]].fuel
    assert _reported(check_plan(inst, _with_stop(plan, at, fuel=fuel + 5)), "fuel")


def test_a_wrong_arrival_time_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = (0, 1)
    stop = plan.trips[0].stops[1]
    bad = _with_stop(plan, at, arrive=stop.arrive - 1)
    assert _reported(check_plan(inst, bad), "arrives at")


def test_a_wrong_departure_time_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "collect")
    stop = plan.trips[at[0]].stops[at[1]]
    assert _reported(check_plan(inst, _with_stop(plan, at, depart=stop.depart - 10)), "departs")


def test_delivery_at_the_wrong_site_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "deliver", "s1")
    assert _reported(check_plan(inst, _with_stop(plan, at, place="s2")), "bound for s1")


def test_unloading_rocks_for_a_site_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "deliver", "s1")
    stop = plan.trips[at[0]].stops[at[1]]
    # Skip the delivery at s1 and unload o1's rocks at home instead.
    bad = _with_stop(plan, at, rocks=())
    end = (at[0], len(plan.trips[at[0]].stops) - 1)
    unload = bad.trips[end[0]].stops[end[1]]
    bad = _with_stop(bad, end, rocks=(*unload.rocks, *stop.rocks))
    assert _reported(check_plan(inst, bad), "bound for s1")


def test_delivering_rocks_not_aboard_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    at = _find(plan, "deliver", "s1")
    bad = _with_stop(plan, at, rocks=(("o1", 3),))
    violations = check_plan(inst, bad)
    assert _reported(violations, "only 2 are aboard")


def test_delivering_more_than_ordered_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    orders = tuple(dataclasses.replace(o, count=1) if o.name == "o1" else o for o in inst.orders)
    violations = check_plan(dataclasses.replace(inst, orders=orders), plan)
    assert _reported(violations, "asked for 1")


def test_a_trip_not_ending_at_home_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    last = plan.trips[-1]
    bad = dataclasses.replace(
        plan, trips=(*plan.trips[:-1], dataclasses.replace(last, stops=last.stops[:-1]))
    )
    assert _reported(check_plan(inst, bad), "not unload at home")


def test_a_later_trip_out_of_time_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    second = plan.trips[1]
    bad = dataclasses.replace(
        plan, trips=(plan.trips[0], dataclasses.replace(second, departs=second.departs - 60))
    )
    assert _reported(check_plan(inst, bad), "previous trip ended")


def test_wrong_totals_are_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    violations = check_plan(
        inst,
        dataclasses.replace(
            plan,
            delivered=plan.delivered + 1,
            duration=plan.duration - 1,
            photo_value=100,
        ),
    )
    assert _reported(violations, "rocks delivered")
    assert _reported(violations, "duration")
    assert _reported(violations, "photograph worth")


def test_a_late_photograph_is_caught(planned: tuple[TaskInstance, TaskPlan]) -> None:
    inst, plan = planned
    martian = Martian("m1", (5.0, 5.0), (0.0, 0.0), 300)
    with_martian = dataclasses.replace(inst, martians=(martian,))
    second = plan.trips[1]
    photo = PlanStop("m1", "photograph", (), second.departs, second.departs + 10, 0, 0)
    bad = dataclasses.replace(
        plan,
        trips=(plan.trips[0], PlannedTrip(HOME, second.departs, (photo, *second.stops))),
    )
    assert _reported(check_plan(with_martian, bad), "not the first thing")


def test_a_photograph_of_a_martian_not_there_is_caught() -> None:
    # A martian standing still 10 m away: met 130 s after setting off (13 s a metre).
    martian = Martian("m1", (10.0, 0.0), (0.0, 0.0), 300)
    inst = dataclasses.replace(
        parse_task_instance(INSTANCE, "fixed.toml", "fixed"), martians=(martian,)
    )
    plan = plan_tasks(inst)
    assert check_plan(inst, plan) == []
    # On the way to q1 and worth 300 s: the optimal plan photographs it first.
    assert plan.next.action == "photograph"
    early = _with_stop(plan, (0, 0), arrive=plan.next.arrive - 20)
    assert _reported(check_plan(inst, early), "meeting point")
    moved = dataclasses.replace(inst, martians=(dataclasses.replace(martian, velocity=(0.1, 0)),))
    assert check_plan(moved, plan) != []


def test_assert_valid_plan_raises_with_the_violations(
    planned: tuple[TaskInstance, TaskPlan],
) -> None:
    inst, plan = planned
    assert_valid_plan(inst, plan)
    bad = dataclasses.replace(plan, delivered=0)
    with pytest.raises(PlanViolation) as caught:
        assert_valid_plan(inst, bad)
    assert isinstance(caught.value, AssertionError)
    assert caught.value.violations
    assert "rocks delivered" in str(caught.value)


# ------------------------------------------------------------------ the planner's interface


def test_anytime_plans_improve_and_end_with_the_result() -> None:
    inst = generate_task_instance(orders=8, seed=3)
    seen: list[TaskPlan] = []
    plan = plan_tasks(inst, on_plan=seen.append)
    assert seen
    for earlier, later in itertools.pairwise(seen):
        assert later.cost < earlier.cost
    for p in seen:
        assert_valid_plan(inst, p)
    assert seen[-1].trips == plan.trips
    assert seen[-1].cost == plan.cost
    # Here the exact search finds a better plan than the trip model's optimum and, with the
    # fuel-free relaxation, proves it within the default steps: the last plan passed on is
    # the result, optimal.
    assert seen[-1].optimal and plan.optimal
    assert [c for c, _ in plan.improvements] == [p.cost for p in seen]


def test_plan_facts_parse_and_next_is_the_first_stop(
    planned: tuple[TaskInstance, TaskPlan],
) -> None:
    inst, _ = planned
    plan = plan_tasks(inst)  # proven optimal for the problem by the exact search
    assert plan.optimal
    assert plan.next == plan.trips[0].stops[0]
    facts = plan.facts()
    assert facts[0].startswith(f"(plan-next {plan.next.place} {plan.next.action} ")
    db = FactBase()
    for fact in facts:
        assert db.assert_fact(fact) == 1
    assert "(plan-optimal)" in facts


# --------------------------------------------------------------------------------- errors


def _error_line(tmp_path: Path, text: str) -> tuple[str | None, int | None, str]:
    path = tmp_path / "broken.toml"
    path.write_text(text)
    with pytest.raises(InstanceError) as caught:
        load_task_instance(path)
    assert caught.value.file == str(path)
    assert str(path) in str(caught.value)
    return caught.value.file, caught.value.line, str(caught.value)


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_a_toml_syntax_error_names_its_line(tmp_path: Path) -> None:
    text = INSTANCE.replace('colour = "blue"', 'colour = "blue')
    _, line, _ = _error_line(tmp_path, text)
    assert line == _line_of(INSTANCE, 'colour = "blue"')


def test_a_missing_key_names_its_table(tmp_path: Path) -> None:
    text = INSTANCE.replace('colour = "blue"\n', "")
    _, line, message = _error_line(tmp_path, text)
    # The second [[quarry]] table is the one without a colour.
    headers = [i + 1 for i, t in enumerate(text.splitlines()) if t == "[[quarry]]"]
    assert line == headers[1]
    assert "colour" in message


def test_a_wrong_type_names_its_line(tmp_path: Path) -> None:
    text = INSTANCE.replace("rocks = 3", 'rocks = "three"')
    _, line, message = _error_line(tmp_path, text)
    assert line == _line_of(text, 'rocks = "three"')
    assert "rocks" in message


def test_an_unknown_destination_names_its_line(tmp_path: Path) -> None:
    text = INSTANCE.replace('destination = "s1"', 'destination = "s9"')
    _, line, message = _error_line(tmp_path, text)
    assert line == _line_of(text, 'destination = "s9"')
    assert "s9" in message


def test_an_encoding_syntax_error_names_its_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.lp"
    path.write_text("% a broken encoding\n1 { first(T) : trip(T,first,_,_) } 1.\nfoo(X :- bar.\n")
    inst = parse_task_instance(INSTANCE, "fixed.toml", "fixed")
    with pytest.raises(PlannerError) as caught:
        plan_tasks(inst, encoding=path)
    assert caught.value.file == str(path)
    assert caught.value.line == 3


# ----------------------------------------------------------- regressions: rocks already aboard

SAME_SITE = """\
home = [0.0, 0.0]

[robot]
position = [20.0, 0.0]
fuel = 3000
fuel_capacity = 5000
storage = 4

[[quarry]]
name = "q1"
colour = "red"
rocks = 5
position = [0.0, 20.0]

[[site]]
name = "s1"
position = [20.0, 10.0]

[[site]]
name = "s2"
position = [-20.0, 10.0]

[[order]]
name = "o1"
colour = "red"
count = 1
destination = "s1"

[[order]]
name = "o2"
colour = "red"
count = 1
destination = "s1"

[[order]]
name = "o3"
colour = "red"
count = 1
destination = "s2"

[[aboard]]
order = "o1"
count = 1

[[aboard]]
order = "o2"
count = 1
"""


def test_baseline_delivers_rocks_aboard_for_one_site() -> None:
    # Two orders aboard bound for one site: the baseline once added the site's bit twice,
    # which named another site, and kept the rocks aboard instead of delivering them.
    inst = parse_task_instance(SAME_SITE, "same_site.toml", "same_site")
    plan = plan_tasks(inst)
    base = plan_by_orderings(inst).plan
    assert base is not None
    assert_valid_plan(inst, plan)
    assert_valid_plan(inst, base)
    assert plan.delivered == base.delivered == 3
    assert not base.kept


GO_HOME = """\
home = [0.0, 0.0]

[robot]
position = [20.0, 0.0]
fuel = 300
fuel_capacity = 5000
storage = 2

[[quarry]]
name = "q1"
colour = "red"
rocks = 5
position = [0.0, 10.0]

[[site]]
name = "s1"
position = [20.0, 20.0]

[[order]]
name = "o1"
colour = "red"
count = 1
destination = "s1"

[[order]]
name = "o2"
colour = "red"
count = 1
destination = "home"

[[order]]
name = "o3"
colour = "red"
count = 1
destination = "home"

[[aboard]]
order = "o1"
count = 1

[[aboard]]
order = "o2"
count = 1
"""


def test_going_home_first_unloads_the_rocks_for_home() -> None:
    # Fuel enough only to go home: the rock aboard for home is unloaded there and only the one
    # for s1 stays aboard, so the next trip has room for o3. (The planner once kept both aboard
    # and so delivered nothing; the baseline delivered at s1 with fuel it did not have.)
    inst = parse_task_instance(GO_HOME, "go_home.toml", "go_home")
    plan = plan_tasks(inst, proof_nodes=0)
    base = plan_by_orderings(inst).plan
    assert base is not None
    assert_valid_plan(inst, plan)
    assert_valid_plan(inst, base)
    assert plan.trips[0].stops == (plan.trips[0].stops[0],)
    assert plan.trips[0].stops[0].rocks == (("o2", 1),)
    assert plan.kept == ("o1",)
    assert plan.delivered == base.delivered == 2
    # Without the trip model's restriction the rock for s1 is delivered on a later trip.
    exact = plan_tasks(inst)
    assert_valid_plan(inst, exact)
    assert exact.optimal and exact.cost == reference_optimum(inst).cost
    assert exact.delivered == 3 and not exact.kept


def test_ctrl_c_stops_the_search_and_keeps_the_best_plan() -> None:
    import _thread

    instances = Path(__file__).resolve().parent.parent / "planners" / "asp" / "instances"
    instance = load_task_instance(instances / "task_15_orders.toml")
    seen: list[int] = []

    def first(plan: object) -> None:
        if not seen:
            seen.append(1)
            _thread.interrupt_main()

    plan = plan_tasks(instance, on_plan=first)
    assert plan.statistics is not None and plan.statistics.stopped == "interrupted"
    assert not plan.optimal and plan.trips


def test_a_solve_stops_at_its_time_limit_and_a_ctrl_c_stops_nothing_after_it() -> None:
    import _thread

    import clingo

    from atlantis.deliberative.asp import AspModel, solve

    # pigeons into too few holes: no model, and a search far longer than the limit
    hard = clingo.Control()
    hard.add(
        "base",
        [],
        "h(1..11). p(1..12). 1 { in(P,H) : h(H) } 1 :- p(P). :- in(P,H), in(Q,H), P < Q.",
    )
    hard.ground([("base", [])])
    result = solve(hard, time_limit=0.2)
    assert result.statistics.stopped == "time limit" and result.statistics.result == "unknown"
    assert result.statistics.seconds_total < 2.0
    easy = clingo.Control()
    easy.add("base", [], "{ a(1..8) }. :- not a(3). #minimize{ X : a(X) }.")
    easy.ground([("base", [])])

    def press(model: AspModel) -> None:
        _thread.interrupt_main()

    first = solve(easy, on_model=press)
    assert first.statistics.stopped == "interrupted" and first.models
    # the signal belonged to the solve it stopped: the next runs to its optimum
    again = solve(easy)
    assert again.statistics.stopped is None and again.statistics.result == "optimum"
    assert again.models[-1].cost == (3,)


def test_an_instance_too_large_for_the_route_search_is_refused() -> None:
    from atlantis.deliberative.trip_routes import MAX_QUARRIES

    instance = generate_task_instance(orders=30, seed=2, quarries=MAX_QUARRIES + 6)
    with pytest.raises(PlannerError) as info:
        plan_tasks(instance)
    assert info.value.code == "instance_too_large"


def test_plans_that_could_overflow_32_bits_are_refused(tmp_path: Path) -> None:
    # 10,000 rocks one at a time from a quarry 10 km away at 1 cm/s: 10,001 trips of ~2.6e6 s.
    text = """\
home = [0.0, 0.0]
[robot]
position = [0.0, 0.0]
fuel_capacity = 10000000
storage = 1
speed = 0.01
[[quarry]]
name = "q1"
colour = "red"
rocks = 10000
position = [10000.0, 0.0]
[[order]]
name = "o1"
colour = "red"
count = 10000
"""
    (tmp_path / "far.toml").write_text(text, encoding="utf-8")
    with pytest.raises(PlannerError) as info:
        task_facts(load_task_instance(tmp_path / "far.toml"))
    assert info.value.code == "instance_too_large"
    assert "32-bit" in str(info.value)


def test_an_instance_built_in_code_with_a_trillion_rocks_is_refused_not_split_forever() -> None:
    instance = generate_task_instance(orders=1, seed=1)
    huge = dataclasses.replace(
        instance, orders=(dataclasses.replace(instance.orders[0], count=10**12),)
    )
    with pytest.raises(PlannerError) as info:
        plan_tasks(huge)
    assert info.value.code == "instance_too_large"


# ------------------------------------------------------------------ one schema of an instance


def test_the_toml_schema_covers_every_field_of_the_records() -> None:
    records = {
        "Quarry": Quarry,
        "Site": Site,
        "Order": Order,
        "Martian": Martian,
        "Durations": Durations,
    }
    filled_by_tables = {"robot"}
    for table, (record, keys) in TOML_SCHEMA.items():
        if record in records:
            fields = {f.name for f in dataclasses.fields(records[record])}
            assert set(keys.values()) == fields, table
    robot = set(TOML_SCHEMA["robot"][1].values())
    instance_fields = {f.name for f in dataclasses.fields(TaskInstance)}
    # Every field of the instance is a [robot] key, the top-level home, a table, or its name
    # (the file's stem).
    tables = {"quarries", "sites", "orders", "martians", "aboard", "durations", "travel"}
    assert instance_fields == robot | {"home", "name"} | tables
    assert filled_by_tables <= set(TOML_SCHEMA)
    # The fact-database form names every field but the name.
    assert set(TASK_FACT_PATTERNS) == instance_fields - {"name"}


def _head(fact: str) -> tuple[str, int]:
    words = fact.strip("()").split()
    return words[0], len(words) - 1


@settings(max_examples=40, deadline=None)
@given(any_instance())
def test_writers_and_readers_agree_with_the_schema(inst: TaskInstance) -> None:
    rich = dataclasses.replace(inst, travel={("start", HOME): 7})
    # The TOML writer's text reads back to the same instance, and every table it writes is in
    # the schema.
    text = task_instance_toml(rich)
    assert parse_task_instance(text, "x.toml", rich.name) == rich
    headers = {line.strip("[]") for line in text.splitlines() if line.startswith("[")}
    assert headers <= set(TOML_SCHEMA)
    # Every fact the fact-database writer emits has the form of a schema pattern, and the
    # reader gives the instance back.
    patterns = {_head(p) for p in TASK_FACT_PATTERNS.values()}
    facts = task_instance_facts(rich)
    assert {_head(f) for f in facts} <= patterns
    db = FactBase()
    for f in facts:
        db.assert_fact(f)
    back = task_instance_from_facts(db, name=rich.name)
    assert back == rich


def test_the_encodings_read_predicates_the_fact_writer_emits_and_the_docs_name() -> None:
    inst = generate_task_instance(orders=3, seed=2, martians=2)
    inst = dataclasses.replace(inst, aboard={"o1": 1})
    emitted = set()
    for line in situation_facts(inst):
        if line.startswith("%"):
            continue
        name, _, rest = line.partition("(")
        emitted.add(f"{name}/{rest.count(',') + 1}")
    docs = (ROOT / "docs" / "planners.md").read_text("utf-8")
    for predicate in emitted:
        assert f"`{predicate.split('/')[0]}" in docs, predicate
    header = (ROOT / "planners" / "asp" / "task_steps.lp").read_text("utf-8").split("\n\n")[0]
    read = set(re.findall(r"\b([a-z_]+/\d)\b", header.split("It reads only")[1].split(";")[0]))
    assert read and read <= emitted


# ------------------------------------------------------------------------ multi-shot replanning


def _changed(inst: TaskInstance, change: str, amount: int) -> TaskInstance:
    """The instance after one fact changed, as the rocks-and-martians mission sees them."""
    if change == "fuel":
        return dataclasses.replace(inst, fuel=max(0, inst.fuel - amount * 40))
    if change == "moved":
        x, y = inst.position
        return dataclasses.replace(inst, position=(x + amount, y - amount / 2), fuel=inst.fuel - 60)
    if change == "dry" and inst.quarries:
        q = inst.quarries[amount % len(inst.quarries)]
        dry = dataclasses.replace(q, rocks=max(0, q.rocks - amount))
        return dataclasses.replace(
            inst, quarries=tuple(dry if x.name == q.name else x for x in inst.quarries)
        )
    if change == "way":
        # the situation's estimate of the way home over the believed boulders, longer than
        # the straight line (it is revised every 2 m)
        straight = inst.travel_time("start", HOME)
        travel = {**inst.travel, ("start", HOME): straight + 10 * amount}
        return dataclasses.replace(inst, travel=travel)
    if change == "martian":
        m = Martian("mx", (inst.position[0] + amount, inst.position[1]), (0.01, 0.0), 300)
        return dataclasses.replace(inst, martians=(m,))  # it moved: where it is now
    colour = inst.quarries[0].colour
    order = Order(f"new{len(inst.orders)}", colour, 1 + amount % 3, HOME)
    return dataclasses.replace(inst, orders=(*inst.orders, order))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    any_instance(),
    st.lists(
        st.tuples(
            st.sampled_from(["fuel", "moved", "way", "dry", "martian", "order"]), st.integers(1, 9)
        ),
        min_size=1,
        max_size=3,
    ),
)
def test_replanning_incrementally_finds_the_optimum_of_planning_afresh(
    inst: TaskInstance, changes: list[tuple[str, int]]
) -> None:
    try:
        planner = IncrementalTaskPlanner(inst)
    except PlannerError:
        return
    first_seen: dict[tuple[str, int, str], int] = {}
    grown = 0  # the most parts a class gained since it was first seen
    for change, amount in [("same", 0), *changes]:
        if change != "same":
            inst = _changed(inst, change, amount)
        _replan_as_afresh(planner, inst)
        classes = Counter((p.colour, p.count, p.destination) for p in order_parts(inst))
        for k, n in classes.items():
            grown = max(grown, n - first_seen.setdefault(k, n))
    # Nothing grounds the world again: the robot's moves, its estimates of the way from
    # where it is, fuel and martians and a quarry running short reassign externals or ground
    # a situation, a new order a generation (unless a class outgrows its spare parts).
    if grown <= SPARE_PARTS:
        assert planner.regrounds == 0


@st.composite
def arrivals(draw: st.DrawFn, inst: TaskInstance) -> list[Order]:
    """Orders arriving one after another: any colour a quarry has, one rock to more than a
    storage holds (several parts), for home or a site."""
    colours = sorted({q.colour for q in inst.quarries})
    places = [HOME, *(s.name for s in inst.sites)]
    return [
        Order(
            f"new{i}",
            draw(st.sampled_from(colours)),
            draw(st.integers(1, inst.storage + 2)),
            draw(st.sampled_from(places)),
        )
        for i in range(draw(st.integers(1, 3)))
    ]


def test_an_order_slots_plan_that_beats_the_trip_models_optimum_is_kept() -> None:
    # Found by the law above: an order arrives for more blue rocks than the quarry has left.
    # The trip model delivers whole parts only, so its optimum leaves the new order out (3
    # rocks); the slot's plan delivers one of its two rocks (4 rocks, the true optimum), and
    # the replan keeps it, as not proven within the model, rather than hand back a worse plan.
    inst = TaskInstance(
        position=(-25.0, 20.0),
        fuel=1004,
        fuel_capacity=1004,
        storage=2,
        home=(-25.0, 20.0),
        quarries=(
            Quarry("q1", "red", 3, (13.15, 12.39)),
            Quarry("q2", "green", 4, (-6.25, 11.88)),
            Quarry("q3", "blue", 3, (9.05, 4.54)),
        ),
        orders=(Order("o1", "green", 1, HOME), Order("o2", "blue", 2, HOME)),
        name="slot_beats_model",
    )
    planner = IncrementalTaskPlanner(inst)
    planner.replan(inst)
    inst = dataclasses.replace(inst, orders=(*inst.orders, Order("new0", "blue", 2, HOME)))
    seen: list[TaskPlan] = []
    plan = planner.replan(inst, on_plan=seen.append)
    assert_valid_plan(inst, plan)
    fresh = plan_tasks(inst, proof_nodes=0)
    assert fresh.model_optimal and fresh.cost[0] == -3
    assert plan.cost == reference_optimum(inst).cost and plan.cost[0] == -4
    assert not plan.model_optimal and plan == dataclasses.replace(
        seen[-1], statistics=plan.statistics, model_optimal=False
    )


@given(any_instance(), st.floats(-30, 30), st.floats(-30, 30))
def test_legs_from_a_kept_world_table_are_the_legs_computed_afresh(
    inst: TaskInstance, dx: float, dy: float
) -> None:
    # the replanner keeps the legs between the world's places and computes only the start's
    # and the martians' (the robot moved since the table was made)
    moved = dataclasses.replace(inst, position=(inst.position[0] + dx, inst.position[1] + dy))
    kept, afresh = leg_times(moved, world_legs(inst)), leg_times(moved)
    met = [m.name for m in moved.martians if moved.meeting(m.name)]
    for a, b in itertools.product([*moved.places, *met], moved.places):
        assert kept(a, b) == afresh(a, b) and kept(b, a) == afresh(b, a)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data(), any_instance())
def test_orders_arriving_ground_generations_whose_optimum_is_planning_afresh(
    data: st.DataObject, inst: TaskInstance
) -> None:
    if not inst.quarries:
        return
    try:
        planner = IncrementalTaskPlanner(inst)
        planner.replan(inst)
    except PlannerError:
        return
    arrived = data.draw(arrivals(inst))
    most_parts = 0  # the most parts any class had
    for order in arrived:
        inst = dataclasses.replace(inst, orders=(*inst.orders, order))
        first = inst.orders[0]
        if data.draw(st.booleans()) and first.count - inst.aboard.get(first.name, 0) > 1:
            # an order partly served on the way: its parts shrink (a class loses one)
            shrunk = dataclasses.replace(first, count=first.count - 1)
            inst = dataclasses.replace(inst, orders=(shrunk, *inst.orders[1:]))
        classes = Counter((p.colour, p.count, p.destination) for p in order_parts(inst))
        most_parts = max(most_parts, *classes.values())
        seen: list[TaskPlan] = []
        if _replan_as_afresh(planner, inst, on_plan=seen.append) is None:
            continue
        # every plan handed on, the order slot's quick first plan among them, is a plan for
        # the instance with the new order, and each beats the last
        for early in seen:
            assert_valid_plan(inst, early)
        assert [p.cost for p in seen] == sorted({p.cost for p in seen}, reverse=True)
    # an arrival grounds a world generation (none where the parts are as before: one order
    # grew as another shrank), the world again only for a class beyond its spare parts
    assert planner.generations <= len(arrived)
    if most_parts <= SPARE_PARTS:
        assert planner.regrounds == 0


def _slot_plans(inst: TaskInstance, changed: TaskInstance) -> list[TaskPlan]:
    """The plans a replan for ``changed`` hands on from the order slot, before the order's
    own trips are ground."""
    planner = IncrementalTaskPlanner(inst)
    planner.replan()  # to the end: a solve cut short leaves clingo's state to the clock
    seen: list[TaskPlan] = []
    slot_plans: list[TaskPlan] = []
    first_plan = planner._first_plan

    def in_slot(i: TaskInstance, o: Callable[[TaskPlan], None] | None) -> TaskPlan | None:
        found = first_plan(i, o)
        slot_plans.extend(seen)
        return found

    planner._first_plan = in_slot  # type: ignore[method-assign]
    planner.replan(changed, time_limit=0.2, on_plan=seen.append)
    return slot_plans


def test_an_arriving_orders_slot_plans_improve_and_are_the_same_every_time() -> None:
    # 10 orders, seed 1, an order of 2 red rocks for home: within the slot's conflicts
    # clingo finds a plan for all 26 rocks the stock allows before the order's trips are
    # ground (once its first model delivered 18, now at once), each plan beating the last,
    # and a count of conflicts (not seconds) makes them the same on every run (where the
    # solves before ran to their end).
    inst = generate_task_instance(orders=10, seed=1)
    changed = dataclasses.replace(
        inst, orders=(*inst.orders, Order("o99", inst.quarries[0].colour, 2, HOME))
    )
    runs = [_slot_plans(inst, changed) for _ in range(2)]
    for plan in runs[0]:
        assert_valid_plan(changed, plan)
    costs = [p.cost for p in runs[0]]
    assert costs == [p.cost for p in runs[1]]
    assert costs == sorted(set(costs), reverse=True)
    # all the stock allows: the red quarries hold 10 rocks for the 12 now wanted
    red = [q.rocks for q in changed.quarries if q.colour == "red"]
    wanted = sum(o.count for o in changed.orders)
    assert sum(red) == 10 and -costs[-1][0] == wanted - 2 == 26
