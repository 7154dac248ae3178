"""The exact search (atlantis.deliberative.task_search) and the planner's claim of optimality
against the exhaustive reference (atlantis.deliberative.reference), written apart from it.

``plan.optimal`` must mean optimal for the problem of 5.4.3, so on random small instances
(robots away from home with part-filled tanks and rocks aboard, quarries short of stock,
martians) every plan the planner calls optimal costs what the reference's optimum costs.
``benchmarks/task_planner.py --check 500`` runs the same on 500 instances of each size.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atlantis.deliberative.asp import PlannerError
from atlantis.deliberative.baseline import plan_by_orderings
from atlantis.deliberative.plan_checker import assert_valid_plan
from atlantis.deliberative.reference import ReferenceOptimum, reference_optimum
from atlantis.deliberative.task_bound import TripCount
from atlantis.deliberative.task_generator import generate_small_instance, generate_task_instance
from atlantis.deliberative.task_instance import TaskInstance, load_task_instance
from atlantis.deliberative.task_planner import plan_tasks
from atlantis.deliberative.task_search import _Search, exact_search
from atlantis.resources import resolve


@pytest.mark.parametrize(("first", "count", "max_count"), [(0, 40, 2), (1000, 20, 3)])
def test_the_planners_proven_optimum_is_the_reference_optimum(
    first: int, count: int, max_count: int
) -> None:
    proven = 0
    for seed in range(first, first + count):
        inst = generate_small_instance(seed, max_count)
        try:
            best = reference_optimum(inst)
        except PlannerError as err:
            assert err.code == "no_fuel"
            with pytest.raises(PlannerError):
                plan_tasks(inst)
            continue
        plan = plan_tasks(inst)
        assert_valid_plan(inst, plan)
        assert plan.cost == (-plan.delivered, plan.duration - plan.photo_value)
        assert plan.cost >= best.cost  # no valid plan beats the optimum
        if plan.optimal:
            proven += 1
            assert plan.cost == best.cost, f"seed {seed}: a wrong optimum claimed"
    assert proven >= count - 2


def test_the_search_from_a_weaker_bound_finds_the_optimum() -> None:
    # From the thesis's linear planner's plan rather than the trip model's.
    for seed in range(200, 210):
        inst = generate_small_instance(seed, 2)
        try:
            best = reference_optimum(inst)
        except PlannerError:
            continue
        start = plan_by_orderings(inst).plan
        assert start is not None
        found = exact_search(inst, known=start)
        assert found.complete
        if found.plan is None:
            assert (-start.delivered, start.duration - start.photo_value) == best.cost
        else:
            assert_valid_plan(inst, found.plan)
            assert found.cost == best.cost


def test_the_shipped_midway_instance_gets_the_problems_optimum() -> None:
    # The trip model's optimum is 2,435 s: it keeps the rocks for sites aboard and never
    # collects after delivering; the problem allows 1,952 s.
    inst = load_task_instance(resolve("instance", "task_midway"))
    plan = plan_tasks(inst)
    assert plan.optimal and plan.cost == (-7, 1952) == reference_optimum(inst).cost
    assert_valid_plan(inst, plan)
    fast = plan_tasks(inst, proof_nodes=0)
    assert fast.model_optimal and not fast.optimal and fast.cost == (-7, 2435)
    assert "optimal within the trip model" in fast.lines()[0]


def test_a_search_cut_short_claims_nothing() -> None:
    inst = generate_task_instance(orders=10, seed=1)
    plan = plan_tasks(inst, proof_nodes=2_000)
    assert not plan.optimal
    assert_valid_plan(inst, plan)
    assert "(plan-optimal)" not in plan.facts()
    found = exact_search(inst, node_limit=2_000)
    assert not found.complete


def test_the_search_is_deterministic() -> None:
    inst = generate_small_instance(7, 3)
    assert exact_search(inst).plan == exact_search(inst).plan
    assert plan_tasks(inst).trips == plan_tasks(inst).trips


def test_the_module_examples_hold() -> None:
    import doctest

    import atlantis.deliberative.task_search as task_search

    result = doctest.testmod(task_search)
    assert result.attempted > 0 and result.failed == 0


def test_ctrl_c_stops_the_search_and_keeps_the_best_plan_so_far() -> None:
    inst = generate_task_instance(orders=5, seed=1)
    known = plan_tasks(inst, proof_nodes=0)
    calls = [0]

    def clock() -> float:
        # The search reads the clock at the start, every 512 steps and at the end; the
        # third read is a Ctrl-C.
        calls[0] += 1
        if calls[0] == 3:
            raise KeyboardInterrupt
        return 0.0

    # (without the fuel-free bound, which proves this instance within 512 steps)
    found = exact_search(inst, known=known, time_limit=1e9, clock=clock, fuel_free_bound=False)
    assert found.interrupted and not found.complete
    if found.plan is not None:
        assert_valid_plan(inst, found.plan)
        assert found.cost is not None and found.cost < known.cost


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 100_000), st.sampled_from([2, 3]))
def test_the_bounds_never_cut_the_reference_optimum(seed: int, max_count: int) -> None:
    # At the search's root: the rocks bound is at least the optimum's rocks, and where the
    # optimum delivers all of them, each time bound (the work's prices, the radial bound and
    # the walk relaxation) is at most its time, from the start or from the martian it
    # photographs.
    found = _small_optimum(seed, max_count)
    if found is None:
        return
    inst, best = found
    # The walk relaxation (task_bound) too, its prices tuned towards the optimum itself.
    search = _Search(inst, best.cost, None, None, time.perf_counter)
    most, work, radial = search.outlook(search.need0, search.load0, search.stock0)
    assert most >= best.delivered
    if most > best.delivered:
        return
    search.start_walk_bound()
    assert search.relaxation is not None
    origin = best.plan.trips[0].origin
    if best.plan.photo_value == 0:
        assert search.least_more("start", work, radial) <= best.cost[1]
        assert search.walk_more("start", None, search.need0, search.load0) <= best.cost[1] + 1e-6
    else:
        meet = inst.meeting(origin)
        assert meet is not None
        done = meet[0] + inst.durations.photograph - best.plan.photo_value
        assert done + search.least_more(origin, work, radial, meet[1]) <= best.cost[1]
        walk = search.walk_more(origin, meet[1], search.need0, search.load0)
        assert done + walk <= best.cost[1] + 1e-6
    # The fuel-free relaxation (atlantis-plan), from the start.
    search.start_fuel_free_bound()
    if best.plan.photo_value == 0:
        assert search.fuel_free_root is not None
        assert search.fuel_free_root <= best.cost[1]
    # The whole-trip count (TripCount), from the same place.
    if best.plan.photo_value == 0:
        trip = search.trip_more("start", None, search.need0, search.load0, search.stock0)
        assert trip <= best.cost[1] + 1e-6
    else:
        assert meet is not None
        trip = search.trip_more(origin, meet[1], search.need0, search.load0, search.stock0)
        assert done + trip <= best.cost[1] + 1e-6


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 100_000), st.sampled_from([2, 3]))
def test_the_fuel_free_bound_holds_at_every_stop_of_the_optimum(seed: int, max_count: int) -> None:
    # Not only at the root: at each stop of the reference's optimal plan (after a collect at a
    # quarry too, where the programme lets more rocks be taken for free), the time gone plus
    # the relaxation's value of the situation there is at most the optimum's time. Where it
    # is tight (most of these instances), a value raised by a second fails here.
    found = _small_optimum(seed, max_count)
    if found is None:
        return
    inst, best = found
    search = _Search(inst, best.cost, None, None, time.perf_counter)
    most, _, _ = search.outlook(search.need0, search.load0, search.stock0)
    if best.plan.photo_value or most > best.delivered:
        return
    search.start_fuel_free_bound()
    assert search.fuel_free is not None
    group = {o: g for g, names in enumerate(search.group_orders) for o in names}
    quarry = {q.name: i for i, q in enumerate(search.quarries)}
    need, load, stock = list(search.need0), list(search.load0), list(search.stock0)
    for trip in best.plan.trips:
        for stop in trip.stops:
            if stop.action == "collect":
                for o, k in stop.rocks:
                    need[group[o]] -= k
                    load[group[o]] += k
                    if search.bounded[quarry[stop.place]]:
                        stock[quarry[stop.place]] -= k
            elif stop.action in ("deliver", "unload"):
                for g in range(search.n):
                    if search.dest[g] == stop.place:
                        load[g] = 0
            else:
                continue
            more = search.fuel_free_more(stop.place, tuple(need), tuple(load), tuple(stock))
            assert stop.depart + more <= best.cost[1], (stop, more)


def _trip_count_at_root(inst: TaskInstance, cost: tuple[int, int]) -> float | None:
    """The whole-trip count at the root towards ``cost`` (None where the optimum leaves rocks
    undelivered or starts with a photograph: then it is not the bound that applies)."""
    search = _Search(inst, cost, None, None, time.perf_counter)
    most, _, _ = search.outlook(search.need0, search.load0, search.stock0)
    if most > -cost[0]:
        return None
    return search.trip_more("start", None, search.need0, search.load0, search.stock0)


def test_ctrl_c_stops_the_fuel_free_programme_inside_it(monkeypatch: pytest.MonkeyPatch) -> None:
    # At 10 orders the root programme visits millions of situations, detached from the
    # interpreter; a Ctrl-C must stop it there (nothing remembered), not once it has finished.
    import _thread
    import threading

    import atlantis.deliberative.task_search as task_search
    from atlantis._core import FuelFreeRelaxation as real

    made = []

    def relaxation_then_ctrl_c(*args: object) -> object:
        made.append(real(*args))  # type: ignore[arg-type]
        threading.Timer(0.2, _thread.interrupt_main).start()
        return made[-1]

    monkeypatch.setattr(task_search, "FuelFreeRelaxation", relaxation_then_ctrl_c)
    inst = generate_task_instance(orders=10, seed=1)
    found = exact_search(inst, time_limit=1e9, radial_bound=False, walk_bound=False)
    assert found.interrupted and not found.complete
    assert len(made) == 1 and made[0].states == 0


def _small_optimum(seed: int, max_count: int) -> tuple[TaskInstance, ReferenceOptimum] | None:
    """The seed's small instance (up to ``max_count`` rocks an order) with the reference's
    optimum, or None where the reference gives none (too large for it, or no plan at all)."""
    inst = generate_small_instance(seed, max_count)
    try:
        return inst, reference_optimum(inst, node_limit=300_000)
    except PlannerError:
        return None


def _small_optima(seeds: range) -> Iterator[tuple[TaskInstance, ReferenceOptimum]]:
    """Each seed's small instance (up to 2 rocks an order) with the reference's optimum,
    where the reference can give one."""
    for seed in seeds:
        found = _small_optimum(seed, 2)
        if found is not None:
            yield found


def test_the_fuel_free_relaxation_is_mostly_the_optimum_itself() -> None:
    # The law above can fail: where fuel does not bind, the relaxation is the optimum's time
    # exactly, so raised by one second it would cut the optimum there; never above it.
    tight = checked = 0
    for inst, best in _small_optima(range(0, 30)):
        search = _Search(inst, best.cost, None, None, time.perf_counter)
        most, _, _ = search.outlook(search.need0, search.load0, search.stock0)
        if best.plan.photo_value or most > best.delivered:
            continue
        search.start_fuel_free_bound()
        assert search.fuel_free_root is not None
        checked += 1
        assert search.fuel_free_root <= best.cost[1]
        tight += search.fuel_free_root == best.cost[1]
    assert checked >= 15 and tight >= checked // 2, (checked, tight)


def test_the_trip_count_is_often_the_optimum_itself() -> None:
    # The law above can fail: on these seeded instances the count is the optimum's time
    # exactly on some (7 of 22 here, 70 of 150 in seeds 0-79 of both sizes), so a count
    # raised by one second would cut the optimum there, and it is never above it.
    tight = checked = 0
    for inst, best in _small_optima(range(0, 40)):
        if best.plan.photo_value:
            continue
        count = _trip_count_at_root(inst, best.cost)
        if count is None:
            continue
        checked += 1
        assert count <= best.cost[1] + 1e-6
        tight += abs(count - best.cost[1]) < 1e-6
    assert checked >= 20 and tight >= 6, (checked, tight)


def test_the_trip_count_sees_that_five_rocks_take_two_trips() -> None:
    # One quarry 300 s from home, five rocks for home, storage 4: two trips at least, each
    # the round trip, a collect and a refuel; a bound over fractions of trips sees 1.25.
    quarry = ("q", "red")
    ways = {("home", "home"): 0, ("q", "q"): 0, ("home", "q"): 300, ("q", "home"): 300}
    count = TripCount(ways, "home", [quarry], [], {}, ["red"], (30, 20, 60), 4, 2400)
    assert count.bound(None, 4, (5,), (), (1,)) == 2 * (600 + 30 + 60)
    assert count.bound(None, 4, (4,), (), (1,)) == 600 + 30 + 60
    # on a trip under way at the quarry with room for one: the way home, then one more trip
    assert count.bound(count.reach_from("q"), 1, (2,), (), (1,)) == 300 + 60 + 690
    # a tank too small for the round trip leaves no plan: no finite bound
    short = TripCount(ways, "home", [quarry], [], {}, ["red"], (30, 20, 60), 4, 600)
    assert short.bound(None, 4, (1,), (), (1,)) == float("inf")


def _root_bounds_at_ten_orders(seed: int) -> tuple[float, float, float, int]:
    """The exact search's bounds at the root of a 10-order instance (the larger of the
    per-visit and radial ones, the walk relaxation's, the trip count's) and the time of the
    trip model's plan."""
    inst = generate_task_instance(orders=10, seed=seed)
    known = plan_tasks(inst, proof_nodes=0)
    bound = (known.cost[0], known.cost[1])  # minus the rocks delivered, the seconds
    search = _Search(inst, bound, None, None, time.perf_counter)
    _, work, radial = search.outlook(search.need0, search.load0, search.stock0)
    search.start_walk_bound()
    assert search.relaxation is not None
    walk = search.walk_more("start", None, search.need0, search.load0)
    trip = search.trip_more("start", None, search.need0, search.load0, search.stock0)
    return search.least_more("start", work, radial), walk, trip, known.cost[1]


def test_the_trip_count_is_tighter_than_the_other_bounds_at_ten_orders() -> None:
    # At 10 orders, seed 1 (13 rocks for home: 5 green, 5 red, 3 blue), the count at the
    # root (3,426 s) is above the radial bound (3,104 s) and the walk relaxation (3,036 s).
    least, walk, trip, plan = _root_bounds_at_ten_orders(1)
    assert max(walk, least) < trip <= plan


def test_the_walk_bound_is_tighter_than_the_radial_one_at_ten_orders() -> None:
    # A relaxation over whole trips: at 10 orders, seed 2, its root bound is above the
    # larger of the per-visit and radial bounds (5,523 s against 4,866 s), within the plan.
    least, walk, _, plan = _root_bounds_at_ten_orders(2)
    assert least < walk <= plan
