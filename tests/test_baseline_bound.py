"""The branch-and-bound baseline (the thesis's linear planner with the best cost so far as a
bound) finds the plan the exhaustive walk over every ordering finds: pruning never loses it."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.deliberative.baseline import plan_by_orderings
from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_instance import load_task_instance
from atlantis.resources import resolve


@settings(max_examples=40, deadline=None)
@given(
    orders=st.integers(1, 6),
    seed=st.integers(0, 10_000),
    martians=st.integers(0, 2),
    storage=st.integers(1, 6),
    fuel=st.sampled_from([900, 1500, 2400]),
)
def test_the_bound_never_loses_the_best_plan(
    orders: int, seed: int, martians: int, storage: int, fuel: int
) -> None:
    instance = generate_task_instance(
        orders=orders, seed=seed, martians=martians, storage=storage, fuel_capacity=fuel
    )
    every = plan_by_orderings(instance)
    bounded = plan_by_orderings(instance, bound=True)
    assert every.complete and bounded.complete
    assert bounded.orderings <= every.orderings
    assert (bounded.plan is None) == (every.plan is None)
    if every.plan is not None and bounded.plan is not None:
        assert bounded.plan.cost == every.plan.cost
        assert bounded.plan == every.plan


def test_the_bound_prunes_and_agrees_on_the_shipped_instances() -> None:
    for name in ("task_5_orders", "task_martians", "task_midway", "task_thesis_run"):
        instance = load_task_instance(resolve("instance", name))
        every = plan_by_orderings(instance)
        bounded = plan_by_orderings(instance, bound=True)
        assert bounded.plan == every.plan, name
    # On eight orders the bound reaches the end of far fewer orderings than all 8! of them.
    eight = generate_task_instance(orders=8, seed=1)
    assert plan_by_orderings(eight, bound=True).orderings < 40_320 // 100
