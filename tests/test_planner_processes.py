"""The task and corridor planners as deliberative processes: inputs read from the fact database,
every improving plan posted at simulated times given by clingo's choices, the same plans as the
planners run directly, stopping mid-search, failures for missing inputs, and missions."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from atlantis.deliberative import (
    ClingoComputation,
    DeliberativeLayer,
    ProcessSpec,
)
from atlantis.deliberative.asp import PlannerError
from atlantis.deliberative.corridor_planner import plan_corridors, plan_facts
from atlantis.deliberative.corridors import load_corridor_instance
from atlantis.deliberative.planner_processes import (
    corridor_instance_facts,
    corridor_instance_from_facts,
    corridor_planner,
    planner_registry,
    task_instance_facts,
    task_instance_from_facts,
    task_planner,
)
from atlantis.deliberative.task_generator import generate_task_instance
from atlantis.deliberative.task_instance import TaskInstance
from atlantis.deliberative.task_planner import TaskPlan, parse_rocks, plan_tasks, rocks_term
from atlantis.facts import FactBase
from atlantis.missions import run_mission
from atlantis.resources import data_root
from atlantis.sequencer import (
    ScriptedBackend,
    ScriptTable,
    Sequencer,
    parse,
    transcript,
)
from atlantis.sequencer.__main__ import main as mission_main

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).parent / "deliberative" / "planners"
SCHEMA = (HERE / "rocks.schema").read_text("utf-8")
TICK = {"primitive": [{"name": "tick", "outcomes": [{"after": 1.0}]}]}
DETOUR = data_root() / "planners/asp/instances/corridor_detour.toml"


def our_threads() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith("atlantis-")]


def database(facts: list[str]) -> FactBase:
    db = FactBase()
    for f in facts:
        db.assert_fact(f)
    return db


def make(facts: list[str], spu: float, startup: float = 0.0) -> tuple[Sequencer, DeliberativeLayer]:
    lib = parse.parse(SCHEMA, "rocks.schema")
    parse.check(lib)
    db = database(facts)
    layer = DeliberativeLayer(planner_registry(spu, startup), db)
    prims = ScriptedBackend(ScriptTable.from_mapping(TICK, "primitive", "<script>"))
    return Sequencer(lib, db, prims, layer), layer


def facts_of(seq: Sequencer) -> FactBase:
    db = seq.facts
    assert isinstance(db, FactBase)
    return db


def run(seq: Sequencer, period: float = 0.1, until: float = 600.0) -> None:
    k = 0
    while k * period <= until:
        seq.step(k * period)
        if seq.idle:
            return
        k += 1


def events(seq: Sequencer, kind: str) -> list[dict[str, Any]]:
    return [{"time": e.time, **e.data} for e in seq.events if e.kind == kind]


def said(seq: Sequencer) -> str:
    return transcript.text(seq.events, cycles=False)


def plan_of(db: Any) -> list[str]:
    """The plan facts in the database, in the order the planner posted them."""
    keep = ("(plan-next ", "(plan-cost ", "(plan-step ", "(plan-optimal)", "(plan-model-optimal)")
    return [f for f in db.facts() if f.startswith(keep)]


INSTANCE = generate_task_instance(orders=6, seed=1)


# ------------------------------------------------------------------------------ reading facts


def _trip_model(instance: TaskInstance) -> TaskPlan:
    """What the task-planner process posts: the trip model's plan without the exact search,
    with clingo's proof within the trip model (``model_optimal``), never a claim of ``optimal``
    for the problem."""
    return plan_tasks(instance, proof_nodes=0)


def test_an_instance_survives_the_round_trip_through_facts() -> None:
    for inst in (INSTANCE, generate_task_instance(orders=5, seed=3, martians=1)):
        back = task_instance_from_facts(database(task_instance_facts(inst)))
        assert replace(back, name=inst.name) == inst
    detour = load_corridor_instance(DETOUR)
    assert corridor_instance_from_facts(database(corridor_instance_facts(detour))) == detour


def test_rocks_are_one_symbol_and_read_back() -> None:
    assert rocks_term(()) == "none" and parse_rocks("none") == ()
    assert rocks_term((("o1", 2), ("o3", 1))) == "o1*2+o3*1"
    assert parse_rocks("o1*2+o3*1") == (("o1", 2), ("o3", 1))
    db = database(_trip_model(INSTANCE).facts())  # the database accepts every fact
    assert db.query("(plan-model-optimal)") == [{}]
    assert db.query("(plan-optimal)") == []


@pytest.mark.parametrize(
    ("drop", "named"),
    [
        ("(fuel ", "no (fuel ?seconds) fact"),
        ("(robot-at ", "no (robot-at ?x ?y) fact"),
        ("(home ", "no (home ?x ?y) fact"),
        ("(storage-capacity ", "no (storage-capacity ?rocks) fact"),
        ("(order ", "no (order ?name ?colour ?count ?destination) fact"),
    ],
)
def test_a_missing_fact_is_named(drop: str, named: str) -> None:
    facts = [f for f in task_instance_facts(INSTANCE) if not f.startswith(drop)]
    with pytest.raises(PlannerError, match=re.escape(named)):
        task_instance_from_facts(database(facts))


def test_malformed_facts_are_named() -> None:
    base = task_instance_facts(INSTANCE)
    cases = {
        "(fuel-capacity lots)": r"\(fuel-capacity \?seconds\): \?seconds = 'lots' is not a number",
        "(robot-at 1.0 2.0)": r"2 \(robot-at \?x \?y\) facts; expected at most one",
        "(order o9 red 1 mars_base)": "destination mars_base is neither home nor a",
        "(aboard o77 1)": r"\(aboard o77 ...\) names no \(order o77 ...\)",
        "(quarry q-x red 3 1.0 1.0)": r"\?name = 'q-x' is not a name",
    }
    for extra, message in cases.items():
        # A malformed fact replaces the well-formed one of its kind; the others are extra.
        kept = [f for f in base if not f.startswith(extra.split()[0] + " ")]
        if extra.startswith("(robot-at"):
            kept = base
        with pytest.raises(PlannerError, match=message):
            task_instance_from_facts(database([*kept, extra]))
    corridor = corridor_instance_facts(load_corridor_instance(DETOUR))
    with pytest.raises(PlannerError, match=r"no \(route-goal \?x \?y\) fact"):
        corridor_instance_from_facts(database([f for f in corridor if "route-goal" not in f]))
    with pytest.raises(PlannerError, match=r"\(corridor c9 ...\) names zz"):
        corridor_instance_from_facts(database([*corridor, "(corridor c9 zz h1 0 0 1 1)"]))


# ------------------------------------------------------------------------------ the engines


def test_the_task_process_posts_every_improving_plan_and_ends_with_the_optimum() -> None:
    comp = task_planner((), database(task_instance_facts(INSTANCE)), 0.0)
    assert isinstance(comp, ClingoComputation)
    progress = comp.advance(None)
    assert progress.done and progress.failure is None
    *plans, last = progress.posts
    assert len(plans) > 1 and last.asserts == ("(plan-done)", "(plan-model-optimal)")
    assert all("(plan-next ?_ ?_ ?_)" in p.retracts for p in plans)
    ref = _trip_model(INSTANCE)
    # The last improving model is the optimum: the same plan (and so cost) as plan_tasks.
    assert [*plans[-1].asserts, "(plan-model-optimal)"] == ref.facts()
    costs = [int(a.split()[2]) for p in plans for a in p.asserts if a.startswith("(plan-cost")]
    assert costs[-1] == ref.duration


def test_the_corridor_process_posts_the_same_spins_as_plan_corridors() -> None:
    instance = load_corridor_instance(DETOUR)
    comp = corridor_planner((), database(corridor_instance_facts(instance)), 0.0)
    progress = comp.advance(None)
    assert progress.done and progress.failure is None
    *routes, last = progress.posts
    assert last.asserts == ("(corridor-route-done)", "(corridor-route-optimal)")
    assert list(routes[-1].asserts) == plan_facts(plan_corridors(instance))


def test_a_choice_limit_ends_the_search_with_its_best_plan_unproven() -> None:
    big = generate_task_instance(orders=15, seed=2)
    comp = task_planner((300,), database(task_instance_facts(big)), 0.0)
    progress = comp.advance(None)
    assert progress.done and progress.failure is None and progress.work == 300
    assert progress.posts[-1].asserts == ("(plan-done)",)
    with pytest.raises(PlannerError, match="choice limit must be a whole number"):
        task_planner(("many",), database(task_instance_facts(big)), 0.0)


# ------------------------------------------------------------------------------ the sequencer


def _plan_rocks(spu: float = 0.1, startup: float = 0.5) -> tuple[Sequencer, DeliberativeLayer]:
    seq, layer = make(task_instance_facts(INSTANCE), spu, startup)
    seq.add_task("plan-rocks")
    seq.add_task("keep-busy")
    run(seq)
    assert seq.idle and not seq.report
    return seq, layer


def test_the_sequencer_acts_on_the_first_plan_while_the_planner_goes_on() -> None:
    seq, layer = _plan_rocks()
    db = facts_of(seq)
    results = events(seq, "process-result")
    (end,) = events(seq, "process-end")
    assert end["process"] == "task-planner" and end["outcome"] == "completed"
    # Each result is visible at startup + choices x seconds_per_choice: replay the engine.
    ref = task_planner((), database(task_instance_facts(INSTANCE)), 0.0).advance(None)
    assert [e["asserts"] for e in results] == [list(p.asserts) for p in ref.posts]
    assert [e["at"] for e in results] == pytest.approx([0.5 + 0.1 * p.work for p in ref.posts])
    assert end["at"] == pytest.approx(0.5 + 0.1 * ref.work)
    # The first plan reached the waiting task long before the planner was done, and the
    # other task ticked on meanwhile.
    heading = [e for e in seq.events if e.kind == "assert" and "(heading-for" in e.data["fact"]]
    ticks = [e for e in events(seq, "primitive-end") if e["time"] < end["time"]]
    assert heading and heading[0].time < end["time"] and len(ticks) >= 2
    # It acted on the best plan at that cycle (several results can reach one cycle).
    seen = [e for e in results if e["time"] <= heading[0].time][-1]
    seen_next = next(a for a in seen["asserts"] if a.startswith("(plan-next"))
    assert f"(heading-for {seen_next.split()[1]})" == heading[0].data["fact"]
    # Once optimal, the database holds exactly plan_tasks's plan.
    ref_plan = _trip_model(INSTANCE)
    assert plan_of(db) == ref_plan.facts()
    assert db.holds(f"(planned {ref_plan.next.place})") and db.holds("(busy-done)")
    text = said(seq)
    assert "best plan so far: go to " in text and "Process TASK-PLANNER completed." in text
    assert f"optimal plan: {ref_plan.delivered} rocks in {ref_plan.duration} s" in text
    assert layer.running() == [] and our_threads() == []


def test_two_runs_give_byte_identical_transcripts() -> None:
    a, _ = _plan_rocks()
    b, _ = _plan_rocks()

    def dump(seq: Sequencer) -> str:
        return "\n".join(json.dumps([e.time, e.kind, e.data], sort_keys=True) for e in seq.events)

    assert transcript.text(a.events) == transcript.text(b.events)
    assert dump(a) == dump(b)


def test_stopping_the_planner_mid_search_keeps_its_best_plan() -> None:
    big = generate_task_instance(orders=15, seed=2)
    seq, layer = make(task_instance_facts(big), spu=0.001)
    seq.add_task("plan-briefly")
    run(seq)
    assert seq.idle and not seq.report
    (end,) = events(seq, "process-end")
    assert end["outcome"] == "terminated"
    db = facts_of(seq)
    plan = plan_of(db)
    assert plan and "(plan-optimal)" not in plan and not db.holds("(plan-done)")
    assert db.holds("(plan-next ?p ?a ?r)") and len(db.query("(plan-cost ?n ?s ?f)")) == 1
    # It was stopped after one tick of 1 s: 1000 choices, and the plan is the last one found.
    results = events(seq, "process-result")
    assert results and all(e["at"] <= 1.0 + 1e-9 for e in results)
    assert plan == results[-1]["asserts"]
    assert "stopped the planner; best so far: " in said(seq)
    assert layer.running() == [] and our_threads() == []


def test_the_corridor_planner_through_the_sequencer() -> None:
    instance = load_corridor_instance(DETOUR)
    seq, _ = make(corridor_instance_facts(instance), spu=0.01)
    seq.add_task("plan-route")
    run(seq)
    assert seq.idle and not seq.report
    db = facts_of(seq)
    expected = plan_facts(plan_corridors(instance))
    spins = sorted(f for f in db.facts() if f.startswith("(spin "))
    assert spins == sorted(f for f in expected if f.startswith("(spin "))
    assert db.holds("(corridor-route-optimal)") and "route home costs 2400 cm" in said(seq)


def test_missing_inputs_fail_the_process_with_the_fact_named() -> None:
    facts = [f for f in task_instance_facts(INSTANCE) if not f.startswith("(fuel ")]
    seq, layer = make(facts, spu=0.1)
    seq.add_task("plan-rocks")
    run(seq, until=5.0)
    (end,) = events(seq, "process-end")
    assert end["outcome"] == "failed"
    assert end["reason"] == (
        "could not start: PlannerError: task planner: no (fuel ?seconds) fact "
        "(seconds of fuel left)"
    )
    text = said(seq)
    assert (
        "Process TASK-PLANNER FAILED! (could not start: PlannerError: task planner: no (fuel"
        in (text)
    )
    (failure,) = seq.report  # the task waiting for the planner fails with the reason
    assert "no (fuel ?seconds) fact" in " ".join(failure.chain())
    assert layer.running() == [] and our_threads() == []


def test_an_unreachable_home_is_an_unsatisfiable_plan() -> None:
    starved = replace(INSTANCE, position=(20.0, -15.0), fuel=10)
    seq, _ = make(task_instance_facts(starved), spu=0.1)
    seq.add_task("plan-rocks")
    run(seq, until=60.0)
    (end,) = events(seq, "process-end")
    assert (end["outcome"], end["reason"]) == ("failed", "unsatisfiable")


# ------------------------------------------------------------------------------ missions


def _user_mission() -> Path:
    return ROOT / "robots" / "robbie" / "missions" / "plan_rocks.toml"


def test_the_test_mission_plans_with_the_real_process(capsys: pytest.CaptureFixture[str]) -> None:
    mission = HERE / "rocks.toml"
    a = run_mission(mission)
    b = run_mission(mission)
    assert a.succeeded and b.succeeded
    assert a.jsonl() == b.jsonl() and a.transcript() == b.transcript()
    db = facts_of(a.sequencer)
    inst = task_instance_from_facts(db)
    assert plan_of(db) == _trip_model(inst).facts()
    assert "Process TASK-PLANNER completed." in a.transcript()
    assert our_threads() == []
    assert mission_main([str(mission), "--no-cycles"]) == 0
    assert "best plan so far: go to " in capsys.readouterr().out


def test_the_user_mission_runs_from_the_command_line() -> None:
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "atlantis",
            "mission",
            "run",
            str(_user_mission().relative_to(ROOT)),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "Robbie's next stop: " in out.stdout
    assert "Process TASK-PLANNER completed." in out.stdout
    run = run_mission(_user_mission())
    assert run.succeeded
    db = facts_of(run.sequencer)
    ref = _trip_model(task_instance_from_facts(db))
    assert plan_of(db) == ref.facts()


def test_the_registry_names_both_planners() -> None:
    reg = planner_registry()
    assert set(reg) == {"task-planner", "corridor-planner"}
    assert reg["task-planner"] == ProcessSpec(task_planner, 0.01, 0.5)


def test_in_real_time_the_planner_gets_to_the_optimum_too() -> None:
    db = database(task_instance_facts(INSTANCE))
    with DeliberativeLayer(planner_registry(), db, mode="realtime", slice_units=5) as layer:
        h = layer.start("task-planner", (), 0.0)
        outcomes = []
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            o = layer.poll(h, 0.0)
            if o is None:
                time.sleep(0.01)
                continue
            outcomes.append(o)
            if o.final:
                break
    assert outcomes and outcomes[-1].final and outcomes[-1].succeeded
    assert outcomes[-2].asserts == ("(plan-done)", "(plan-model-optimal)")
    assert [*outcomes[-3].asserts, "(plan-model-optimal)"] == _trip_model(INSTANCE).facts()
    assert our_threads() == []


# ------------------------------------------------------------------ replanning (multi-shot)


def _replan_db(instance_facts: list[str]) -> FactBase:
    db = FactBase()
    for f in instance_facts:
        db.assert_fact(f)
    return db


def _cold_cost(db: FactBase, now: float) -> str:
    """The plan-cost fact of a planner built afresh for the situation the facts describe."""
    from atlantis.deliberative.task_planner import IncrementalTaskPlanner

    plan = IncrementalTaskPlanner(task_instance_from_facts(db, now)).replan()
    return f"(plan-cost {plan.delivered} {plan.duration} {plan.photo_value})"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_replanning_planner_replans_as_a_planner_built_afresh_would(seed: int) -> None:
    from atlantis.deliberative.planner_processes import REPLAN_OUTPUT, replanning_task_planner

    instance = generate_task_instance(orders=4, seed=seed)
    db = _replan_db(task_instance_facts(instance))
    factory = replanning_task_planner()
    first = factory((), db, 0.0)
    assert first.unit == "choices"
    progress = first.advance(1)
    # The solve is paid for in choices: one unit is not enough unless clingo made one.
    if not progress.done:
        assert progress.posts == ()
        progress = first.advance(None)
    assert progress.done and progress.failure is None
    (post,) = progress.posts
    assert post.retracts == REPLAN_OUTPUT
    assert _cold_cost(db, 0.0) in post.asserts
    assert "(plan-replan 1 0)" in post.asserts and "(plan-done)" in post.asserts
    # A later start reuses the grounding: a lower tank and a move are a new situation, not a
    # new world, and the plan is the one a planner built afresh finds.
    db.retract("(fuel ?_)")
    db.assert_fact(f"(fuel {instance.fuel_capacity // 2})")
    again = factory((), db, 10.0).advance(None)
    (post,) = again.posts
    assert _cold_cost(db, 10.0) in post.asserts
    assert "(plan-replan 2 0)" in post.asserts
    assert "(plan-made 10.0)" in post.asserts


def test_the_replanning_planner_says_where_the_next_stop_is() -> None:
    from atlantis.deliberative.planner_processes import next_stop_facts

    instance = generate_task_instance(orders=3, seed=4)
    plan = plan_tasks(instance)
    facts = next_stop_facts(instance, plan, 100.0)
    nxt = plan.next
    places = {q.name: q.position for q in instance.quarries} | {"home": instance.home}
    places |= {s.name: s.position for s in instance.sites}
    x, y = places[nxt.place]
    assert f"(plan-next-at {x!r} {y!r})" in facts
    assert f"(plan-next-eta {100.0 + nxt.arrive!r})" in facts
    assert f"(plan-next-load {sum(n for _, n in nxt.rocks)})" in facts
    for order, n in nxt.rocks:
        assert f"(plan-next-part {order} {n})" in facts


def test_the_replanning_planner_fails_the_process_without_a_plan() -> None:
    from atlantis.deliberative.planner_processes import replanning_task_planner

    instance = generate_task_instance(orders=2, seed=1)
    db = _replan_db(task_instance_facts(instance))
    factory = replanning_task_planner()
    # Away from home with a nearly empty tank: no plan gets it home.
    db.retract("(robot-at ?_ ?_)")
    db.assert_fact("(robot-at 40.0 -30.0)")
    db.retract("(fuel ?_)")
    db.assert_fact("(fuel 1)")
    progress = factory((), db, 0.0).advance(None)
    assert progress.done and progress.failure is not None and "no plan" in progress.failure


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_an_arriving_order_is_planned_first_from_the_order_slot(seed: int) -> None:
    from atlantis.deliberative.planner_processes import REPLAN_OUTPUT, replanning_task_planner

    instance = generate_task_instance(orders=3, seed=seed)
    db = _replan_db(task_instance_facts(instance))
    factory = replanning_task_planner()
    factory((), db, 0.0).advance(None)
    db.assert_fact(f"(order late {instance.quarries[0].colour} 2 home)")
    replan = factory((), db, 5.0)
    # The order slot's first plan (nothing ground; often poor) comes at once, for one unit,
    # so the sequencer has a plan at once; the search then goes on, and its optimum, which
    # serves the arrived order, is a fresh planner's.
    first = replan.advance(1)
    assert not first.done and first.work == 1
    (quick,) = first.posts
    assert quick.retracts == REPLAN_OUTPUT
    assert "(plan-done)" not in quick.asserts and "(plan-made 5.0)" in quick.asserts
    rest = replan.advance(None)
    assert rest.done and rest.failure is None
    (best,) = rest.posts
    assert "(plan-done)" in best.asserts and _cold_cost(db, 5.0) in best.asserts
    assert any(f.startswith("(plan-step ") and "late*" in f for f in best.asserts)

    def delivered(post: Any) -> int:
        cost = next(f for f in post.asserts if f.startswith("(plan-cost "))
        return int(cost.split()[1])

    assert 0 < delivered(quick) <= delivered(best)
    assert next(f for f in quick.asserts if f.startswith("(plan-cost ")) not in best.asserts


def test_a_replan_without_a_new_order_posts_only_its_optimum() -> None:
    from atlantis.deliberative.planner_processes import replanning_task_planner

    instance = generate_task_instance(orders=3, seed=2)
    db = _replan_db(task_instance_facts(instance))
    factory = replanning_task_planner()
    factory((), db, 0.0).advance(None)
    db.retract("(fuel ?_)")
    db.assert_fact(f"(fuel {instance.fuel_capacity - 100})")
    replan = factory((), db, 5.0)
    progress = replan.advance(1)
    while not progress.done:
        assert progress.posts == ()
        progress = replan.advance(1000)
    (post,) = progress.posts
    assert "(plan-done)" in post.asserts
