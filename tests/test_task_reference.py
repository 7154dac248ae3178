"""The exhaustive reference for the task planner (atlantis.deliberative.reference) against the
independent checker and the planners.

The reference searches action sequences with only the rules of 5.4.3, so its plan must pass the
checker, its cost must be what its plan says, and no planner's valid plan may beat it.
"""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atlantis.deliberative.asp import PlannerError
from atlantis.deliberative.baseline import plan_by_orderings
from atlantis.deliberative.plan_checker import assert_valid_plan
from atlantis.deliberative.reference import ReferenceTooLarge, reference_optimum
from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_instance import TaskInstance
from atlantis.deliberative.task_planner import TaskPlan, plan_tasks


@st.composite
def small(draw: st.DrawFn) -> TaskInstance:
    """A small instance, perhaps in the middle of things: the robot away from home with a
    part-filled tank and rocks aboard, quarries short of stock, martians about."""
    inst = generate_task_instance(
        orders=draw(st.integers(1, 3)),
        seed=draw(st.integers(0, 10_000)),
        quarries=draw(st.integers(1, 4)),
        sites=draw(st.integers(0, 2)),
        martians=draw(st.integers(0, 2)),
        storage=draw(st.integers(1, 4)),
        fuel_capacity=draw(st.integers(900, 4000)),
        max_count=draw(st.integers(1, 2)),
    )
    if draw(st.booleans()):
        aboard: dict[str, int] = {}
        room = inst.storage
        for order in inst.orders:
            n = draw(st.integers(0, min(order.count, room)))
            room -= n
            if n:
                aboard[order.name] = n
        x = draw(st.floats(-22.0, 22.0, allow_nan=False))
        y = draw(st.floats(-17.0, 17.0, allow_nan=False))
        inst = dataclasses.replace(
            inst,
            position=(round(x, 2), round(y, 2)),
            fuel=draw(st.integers(inst.fuel_capacity // 6, inst.fuel_capacity)),
            aboard=aboard,
        )
    if draw(st.booleans()):
        inst = dataclasses.replace(
            inst,
            quarries=tuple(
                dataclasses.replace(q, rocks=draw(st.integers(0, q.rocks))) for q in inst.quarries
            ),
        )
    return inst


def _cost(plan: TaskPlan) -> tuple[int, int]:
    return (-plan.delivered, plan.duration - plan.photo_value)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small())
def test_the_reference_plan_is_valid_and_no_planner_beats_it(inst: TaskInstance) -> None:
    try:
        best = reference_optimum(inst, node_limit=300_000)
    except ReferenceTooLarge:
        return
    except PlannerError as err:
        # Going straight home is a plan, so there is none only when even that is out of reach.
        assert err.code == "no_fuel"
        with pytest.raises(PlannerError):
            plan_tasks(inst)
        return
    assert_valid_plan(inst, best.plan)
    assert best.cost == _cost(best.plan)
    plan = plan_tasks(inst)
    assert_valid_plan(inst, plan)
    assert best.cost <= _cost(plan)
    base = plan_by_orderings(inst).plan
    assert base is not None and best.cost <= _cost(base)


def test_the_reference_collects_again_after_delivering_where_that_is_sooner() -> None:
    # Two orders, one for a site and one for home: deliver at the site, then collect the rocks
    # for home on the way back, in one trip. The trip model makes two trips (2,383 s).
    inst = generate_task_instance(orders=2, seed=0, max_count=3)
    best = reference_optimum(inst)
    assert best.cost == (-5, 1355)
    assert_valid_plan(inst, best.plan)
    actions = [[s.action for s in trip.stops] for trip in best.plan.trips]
    assert ["collect", "deliver", "collect", "unload"] in actions
    assert plan_tasks(inst, proof_nodes=0).cost > best.cost
    assert plan_tasks(inst).cost == best.cost  # the exact search finds it


def test_a_search_beyond_its_node_limit_is_refused() -> None:
    inst = generate_task_instance(orders=5, seed=0, max_count=3)
    with pytest.raises(ReferenceTooLarge) as caught:
        reference_optimum(inst, node_limit=1_000)
    assert caught.value.code == "instance_too_large" and "1000 stops" in str(caught.value)


def test_the_reference_is_deterministic() -> None:
    inst = generate_task_instance(orders=3, seed=5, max_count=2, martians=1)
    first, second = reference_optimum(inst), reference_optimum(inst)
    assert first == second


def test_the_module_examples_hold() -> None:
    import doctest

    import atlantis.deliberative.reference as reference

    result = doctest.testmod(reference)
    assert result.attempted > 0 and result.failed == 0
