"""The benchmarks' baselines compute what they are compared with: a ratio means nothing if the
baseline does other work. (Speed itself is measured by the scripts, never asserted here.)"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import alfa_cycle
import fact_query
import sequencer_cycle

from atlantis.facts import FactBase, compile


@pytest.mark.parametrize("seed", [1, 2])
def test_the_generated_python_network_is_the_alfa_network(seed: int) -> None:
    net = alfa_cycle.generate(seed, sensors=6, channels=16, modules=8, drives=6)
    _, generated = alfa_cycle.run_generated(net, 60)
    _, interpreted = alfa_cycle.run_python(net, 60)
    _, columns, _ = alfa_cycle.run_runtime(net, seed, 60, 1, None)
    assert np.array_equal(np.array(generated), np.array(interpreted))
    assert np.allclose(np.array(generated), np.stack(columns, axis=1), rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 3])
def test_the_indexed_matcher_finds_what_the_store_finds(seed: int) -> None:
    rng = random.Random(seed)
    facts = fact_query.make_facts(2_000, 8, 30, rng)
    conditions = fact_query.make_conditions(36, 8, 30, rng)
    db = FactBase()
    db.assert_fact(list(facts))
    indexed = fact_query.first_argument_index(facts)
    scan = fact_query.predicate_index(facts)
    for condition in conditions:
        expected = len(compile(condition.render()).solutions(db))
        assert len(fact_query.solve_plain(condition, indexed)) == expected, condition
        assert len(fact_query.solve_plain(condition, scan)) == expected, condition


def test_the_py_trees_reference_ticks_its_leaves() -> None:
    pytest.importorskip("py_trees")
    for with_condition in (False, True):
        seconds = sequencer_cycle.py_trees_tick_seconds(10, 3, with_condition)
        assert seconds is not None and seconds > 0.0


def test_the_missions_benchmark_runs_the_seed_it_is_given() -> None:
    import missions

    figures = missions.measure_mission("robbie/look_and_plan", until=5.0, seed=3)
    assert figures["seed"] == 3 and figures["simulated_seconds"] <= 5.5
    assert missions.measure_mission("robbie/look_and_plan", until=5.0)["seed"] == 1  # its file's
