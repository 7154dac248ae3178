"""Deliberative processes as engines: generator and clingo computations, the deliberative layer
as the sequencer's process back end (deterministic and real-time), anytime results, stopping
computations that never end, failures, and missions that use real processes."""

from __future__ import annotations

import importlib.util
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.deliberative import (
    ClingoComputation,
    DeliberativeLayer,
    Found,
    GeneratorComputation,
    Post,
    ProcessSpec,
)
from atlantis.facts import FactBase
from atlantis.missions import run_mission
from atlantis.sequencer import (
    MissionError,
    ScriptedBackend,
    ScriptedProcesses,
    ScriptTable,
    Sequencer,
    parse,
    transcript,
)
from atlantis.sequencer.__main__ import main as mission_main

HERE = Path(__file__).parent / "deliberative"


def _load_fixtures() -> ModuleType:
    spec = importlib.util.spec_from_file_location("deliberative_fixtures", HERE / "processes.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


fx = _load_fixtures()

CITIES = ["(city 1)", "(city 2)", "(city 3)", "(city 4)", "(city 5)", "(city 6)", "(city 7)"]


def our_threads() -> list[str]:
    """Threads of computations and real-time workers still alive."""
    return [t.name for t in threading.enumerate() if t.name.startswith("atlantis-")]


def registry(spu: float = 0.01, startup: float = 0.0) -> dict[str, ProcessSpec]:
    return {
        "pi": ProcessSpec(fx.pi, spu, startup),
        "pigeonhole": ProcessSpec(fx.pigeonhole, spu, startup),
        "tour": ProcessSpec(fx.tour, spu, startup),
        "broken": ProcessSpec(fx.broken, spu, startup),
        "cannot-start": ProcessSpec(fx.cannot_start, spu, startup),
        "bad-model": ProcessSpec(fx.bad_model, spu, startup),
    }


class Recording(DeliberativeLayer):
    """The layer, keeping the handles of the processes it started."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.handles: list[object] = []

    def start(self, name: str, args: tuple[Any, ...], now: float) -> object:
        h = super().start(name, args, now)
        self.handles.append(h)
        return h


def make(
    text: str,
    facts: list[str] | None = None,
    *,
    spu: float = 0.01,
    startup: float = 0.0,
    mode: str = "deterministic",
    script: dict[str, Any] | None = None,
) -> tuple[Sequencer, Recording]:
    lib = parse.parse(text, "test.schema")
    parse.check(lib)
    db = FactBase()
    for f in facts or []:
        db.assert_fact(f)
    layer = Recording(registry(spu, startup), db, mode=mode)
    prims = ScriptedBackend(ScriptTable.from_mapping(script or {}, "primitive", "<script>"))
    return Sequencer(lib, db, prims, layer), layer


def run(seq: Sequencer, period: float = 0.1, until: float = 60.0) -> None:
    k = 0
    while k * period <= until:
        seq.step(k * period)  # k * period, not a running sum: cycle times are exact
        if seq.idle:
            return
        k += 1


def facts(seq: Sequencer) -> FactBase:
    db = seq.facts
    assert isinstance(db, FactBase)
    return db


def events(seq: Sequencer, kind: str) -> list[dict[str, Any]]:
    return [{"time": e.time, **e.data} for e in seq.events if e.kind == kind]


# ------------------------------------------------------------------------------ engines


def test_generator_budgets_are_met_exactly_and_posts_carry_their_work() -> None:
    def gen() -> Any:
        yield 3
        yield Found("(a)")
        yield 4
        yield Found(["(b)"], ["(a)"])
        return Found(["(c)"])

    c = GeneratorComputation(gen())
    p1 = c.advance(2)
    assert (p1.work, p1.posts, p1.done) == (2, (), False)
    p2 = c.advance(2)  # the rest of the 3, the post, 1 of the 4
    assert (p2.work, p2.posts, p2.done) == (2, (Post(3, ("(a)",)),), False)
    p3 = c.advance(None)
    assert p3.work == 3 and p3.done and p3.failure is None
    assert p3.posts == (Post(7, ("(b)",), ("(a)",)), Post(7, ("(c)",)))
    assert c.advance(5) == type(p3)(0, (), True, None)


def test_generator_that_never_ends_is_cancelled_and_closed() -> None:
    fx.closed.clear()
    c = fx.pi((5,), FactBase(), 0.0)
    p = c.advance(12)
    assert p.work == 12 and not p.done
    assert [post.asserts for post in p.posts] == [("(pi-digits 5)",), ("(pi-digits 10)",)]
    c.cancel()
    assert fx.closed == ["pi"]
    p = c.advance(10)
    assert p.done and p.failure == "cancelled" and p.work == 0


def test_generator_failures_are_reported() -> None:
    c = fx.broken((5,), FactBase(), 0.0)
    p = c.advance(100)
    assert p.done and p.work == 5 and p.failure == "ValueError: the map is inconsistent"
    assert p.posts == (Post(0, ("(broken-started)",)),)

    def wrong() -> Any:
        yield "a fact"

    p = GeneratorComputation(wrong()).advance(None)
    assert p.done and p.failure is not None and "yielded 'a fact'" in p.failure

    def idle() -> Any:
        while True:
            yield 0

    p = GeneratorComputation(idle(), max_idle=50).advance(None)
    assert p.done and p.failure == "51 yields in a row did no work"


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=12), min_size=1, max_size=40))
def test_generator_results_depend_on_total_work_only(slices: list[int]) -> None:
    def gen() -> Any:
        for i in range(1, 8):
            yield i
            yield Found([f"(step {i})"])
        return Found(["(end)"])

    def run(budgets: Sequence[int | None]) -> list[Post]:
        c = GeneratorComputation(gen())
        out: list[Post] = []
        for b in [*budgets, None]:
            p = c.advance(b)
            assert b is None or p.work == b or p.done
            out.extend(p.posts)
            if p.done:
                return out
        raise AssertionError("advance(None) must end it")

    assert run(slices) == run([])


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=40), min_size=1, max_size=30))
def test_clingo_results_depend_on_total_work_only(slices: list[int]) -> None:
    """However the choices are sliced, the same models are found after the same choices."""

    def run(budgets: list[int | None]) -> tuple[list[Post], int, str | None]:
        c = _tour()
        posts: list[Post] = []
        for b in [*budgets, None]:
            p = c.advance(b)
            posts.extend(p.posts)
            if p.done:
                return posts, c.choices, p.failure
        raise AssertionError("advance(None) must end the search")

    ref = run([])
    assert run(list(slices)) == ref
    assert [p.asserts[0] for p in ref[0]][-1].startswith("(tour-optimal")


def _cities() -> FactBase:
    db = FactBase()
    for f in CITIES:
        db.assert_fact(f)
    return db


def _tour() -> ClingoComputation:
    c = fx.tour((), _cities(), 0.0)
    assert isinstance(c, ClingoComputation)
    return c


def test_clingo_choices_are_clingos_own_count() -> None:
    c = _tour()
    p = c.advance(None)
    assert p.done and p.failure is None
    stats = c._ctl.statistics["solving"]["solvers"]["choices"]
    assert c.choices == int(stats) > 0
    costs = [int(post.asserts[0].split()[1][:-1]) for post in p.posts[:-1]]
    assert (
        len(costs) >= 3 and costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)
    )
    works = [post.work for post in p.posts]
    assert works == sorted(works)


def test_clingo_limit_unsat_and_callback_errors() -> None:
    c = ClingoComputation(fx.tour_control([1, 2, 3, 4, 5, 6, 7]), fx.tour_model, limit=25)
    p = c.advance(None)
    assert p.done and p.failure is None and c.choices == 25 and p.posts
    unsat = fx.pigeonhole((4, 3), FactBase(), 0.0)
    p = unsat.advance(None)
    assert p.done and p.failure == "unsatisfiable"
    limited = ClingoComputation(fx.tour_control([1, 2, 3]), fx.tour_model, limit=0)
    assert limited.advance(None).failure == "no model within 0 choices"
    bad = fx.bad_model((), FactBase(), 0.0)
    p = bad.advance(None)
    assert p.done and p.failure == "on_model: KeyError: 'cost'"
    assert not any([c.alive, unsat.alive, limited.alive, bad.alive])


def test_clingo_pigeonhole_is_cancelled_while_blocked_and_while_searching() -> None:
    c = fx.pigeonhole((), FactBase(), 0.0)
    p = c.advance(2000)
    assert p.work == 2000 and not p.done and c.alive  # blocked in decide, waiting for budget
    c.cancel()
    assert not c.alive and c.advance(10).failure == "cancelled"
    c.cancel()  # after the end: nothing happens
    # Searching with no bound, on another thread: cancel interrupts the search.
    c2 = fx.pigeonhole((), FactBase(), 0.0)
    got: list[Any] = []
    worker = threading.Thread(target=lambda: got.append(c2.advance(None)))
    worker.start()
    while c2.choices < 1000:
        time.sleep(0.001)
    c2.cancel()
    worker.join(timeout=30)
    assert not worker.is_alive() and not c2.alive
    assert got[0].done and got[0].failure == "cancelled"
    # Cancelled before it ever ran.
    c3 = fx.pigeonhole((), FactBase(), 0.0)
    c3.cancel()
    assert c3.advance(5).failure == "cancelled" and not c3.alive
    assert our_threads() == []


def test_clingo_control_is_forced_to_one_thread() -> None:
    import clingo

    ctl = clingo.Control(["-t4"])
    ctl.add("base", [], "a.")
    ctl.ground([("base", [])])
    c = ClingoComputation(ctl, lambda m: ([], []))
    assert str(ctl.configuration.solve.parallel_mode).startswith("1")  # type: ignore[union-attr]
    assert c.advance(None).done


# ------------------------------------------------------------------------------ the layer


def test_layer_pigeonhole_grants_work_by_simulated_time_and_stops() -> None:
    layer = DeliberativeLayer(registry(spu=0.001, startup=0.5), FactBase())
    h = layer.start("pigeonhole", (), 10.0)
    assert layer.poll(h, 10.4) is None and layer.stats(h).granted == 0  # starting up
    assert layer.poll(h, 11.0) is None
    assert layer.stats(h).work == 500
    assert layer.poll(h, 12.5) is None
    s = layer.stats(h)
    assert (s.granted, s.work, s.done, s.unit) == (2000, 2000, False, "choices")
    layer.stop(h, 13.0)
    assert layer.stats(h).stopped and layer.running() == [] and our_threads() == []
    assert layer.poll(h, 14.0) is None


def test_layer_unknown_names_and_factory_errors_fail_at_the_first_poll() -> None:
    layer = DeliberativeLayer(registry(), FactBase())
    out = layer.poll(layer.start("nothing", (), 1.0), 1.5)
    assert out is not None and not out.succeeded and out.final
    assert out.reason == "no deliberative process named nothing" and out.time == 1.0
    out = layer.poll(layer.start("cannot-start", (), 1.0), 1.5)
    assert out is not None and out.reason == "could not start: RuntimeError: no camera"
    with pytest.raises(ValueError):
        ProcessSpec(fx.pi, 0.0)
    with pytest.raises(ValueError):
        DeliberativeLayer({}, FactBase(), mode="sometimes")


def test_layer_results_are_visible_at_times_given_by_their_work() -> None:
    layer = DeliberativeLayer(registry(spu=0.01, startup=1.0), _cities())
    h = layer.start("tour", (), 2.0)
    ref = _tour().advance(None)
    outs = []
    while True:
        o = layer.poll(h, 100.0)
        assert o is not None
        outs.append(o)
        if o.final:
            break
    assert [o.asserts for o in outs[:-1]] == [p.asserts for p in ref.posts]
    assert [o.time for o in outs[:-1]] == [3.0 + p.work * 0.01 for p in ref.posts]
    assert outs[-1].succeeded and outs[-1].time == 3.0 + layer.stats(h).work * 0.01
    assert layer.poll(h, 101.0) is None and our_threads() == []


# ------------------------------------------------------------------------------ the sequencer

PI_SCHEMA = """
(define-primitive tick () (:timeout 100.0))
(define-task think ()
  (:method m (:steps (start-process pi 10 :as p)
                     (primitive tick)
                     (primitive tick)
                     (stop-process p)
                     (assert (thought)))))
(define-task count ()
  (:method m (:steps (primitive tick) (primitive tick) (primitive tick) (assert (counted)))))
"""
TICK = {"primitive": [{"name": "tick", "outcomes": [{"after": 1.0}]}]}


@pytest.mark.parametrize("mode", ["deterministic", "realtime"])
def test_never_ending_generator_is_stopped_through_the_sequencer(mode: str) -> None:
    fx.closed.clear()
    seq, layer = make(PI_SCHEMA, spu=0.01, mode=mode, script=TICK)
    seq.add_task("think")
    seq.add_task("count")
    run(seq)
    assert seq.idle and not seq.report
    assert facts(seq).holds("(thought)") and facts(seq).holds("(counted)")
    ends = events(seq, "process-end")
    assert [(e["process"], e["outcome"]) for e in ends] == [("pi", "terminated")]
    assert fx.closed == ["pi"] and layer.running() == [] and our_threads() == []
    results = events(seq, "process-result")
    if mode == "deterministic":  # in real time pi may have had no time to count 10 digits
        assert results, "the digits counted so far are posted while pi runs"
        # Two ticks of 1 s (started at 0.0, ended at 1.0 and 2.0); stopped at 2.0: 200 digits.
        assert facts(seq).query("(pi-digits ?n)") == [{"n": 200}]
        assert [e["at"] for e in results] == pytest.approx([0.1 * k for k in range(1, 21)])


PIGEON_SCHEMA = """
(define-primitive tick () (:timeout 100.0))
(define-task puzzle ()
  (:method m (:steps (start-process pigeonhole :as p)
                     (primitive tick)
                     (stop-process p))))
"""


@pytest.mark.parametrize("mode", ["deterministic", "realtime"])
def test_pigeonhole_is_started_and_stopped_through_the_sequencer(mode: str) -> None:
    seq, layer = make(PIGEON_SCHEMA, spu=0.001, mode=mode, script=TICK)
    seq.add_task("puzzle")
    run(seq)
    assert seq.idle and not seq.report
    ends = events(seq, "process-end")
    assert [(e["process"], e["outcome"]) for e in ends] == [("pigeonhole", "terminated")]
    assert layer.running() == [] and our_threads() == []
    (h,) = layer.handles
    if mode == "deterministic":
        assert layer.stats(h).work == 1000  # 1 s at a millisecond a choice


TOUR_SCHEMA = """
(define-task plan ()
  (:method m (:steps (start-process tour :as t) (wait t) (assert (planned)))))
(define-task watch ()
  (:constraints (tour-cost ?c))
  (:method m (:steps (when (tour-cost ?c) (assert (saw-cost ?c)) (say "best so far ~a" ?c)))))
"""


def test_optimisation_posts_better_models_at_times_from_their_choices() -> None:
    seq, layer = make(TOUR_SCHEMA, CITIES, spu=0.01)
    seq.add_task("plan")
    seq.add_task("watch")
    run(seq, period=0.1)
    assert seq.idle and not seq.report
    ref = _tour().advance(None)
    results = events(seq, "process-result")
    assert [e["asserts"] for e in results] == [list(p.asserts) for p in ref.posts]
    ats = [e["at"] for e in results]
    assert ats == [p.work * 0.01 for p in ref.posts] and ats == sorted(ats)
    for e in results:  # at the first cycle at or after the result's time
        assert e["time"] >= e["at"] - 1e-9 and e["time"] - 0.1 < e["at"] + 1e-9
    (end,) = events(seq, "process-end")
    assert end["outcome"] == "completed" and end["at"] == 0.01 * layer.stats(layer.handles[0]).work
    best = facts(seq).query("(tour-optimal ?c)")[0]["c"]
    assert facts(seq).query("(tour-cost ?c)") == [{"c": best}]
    # The watcher saw the first best-so-far before the planner was done; the planner's task
    # got the final outcome through its wait.
    saw = [e for e in seq.events if e.kind == "assert" and e.data["fact"].startswith("(saw-cost")]
    assert saw and saw[0].time < end["time"]
    assert facts(seq).holds("(planned)")
    text = transcript.text(seq.events, cycles=False)
    assert "-Process TOUR posted (tour-cost " in text and "Process TOUR completed." in text


def _tour_run(spu: float, period: float) -> Sequencer:
    seq, _ = make(TOUR_SCHEMA, CITIES, spu=spu, startup=0.05)
    seq.add_task("plan")
    seq.add_task("watch")
    run(seq, period=period, until=1e4)
    assert seq.idle and not seq.report
    return seq


def _tour_events(spu: float, period: float) -> list[tuple[float, list[str], float]]:
    seq = _tour_run(spu, period)
    return [(e["at"], e["asserts"], e["time"]) for e in events(seq, "process-result")]


@settings(max_examples=15, deadline=None)
@given(
    spu=st.sampled_from([0.001, 0.0025, 0.01, 0.03]),
    period=st.sampled_from([0.05, 0.1, 0.25, 0.5, 1.0]),
)
def test_visible_times_depend_on_work_not_on_the_poll_period(spu: float, period: float) -> None:
    fine = _tour_events(spu, 0.001)
    got = _tour_events(spu, period)
    assert [(at, facts) for at, facts, _ in got] == [(at, facts) for at, facts, _ in fine]
    for at, _, seen in got:
        assert seen >= at - 1e-9 and (seen - period < at + 1e-9 or seen == period)
    # and two runs with the same cost model and period give the same transcript, byte for byte
    a, b = _tour_run(spu, period), _tour_run(spu, period)
    assert transcript.jsonl(a.events) == transcript.jsonl(b.events)
    assert transcript.text(a.events) == transcript.text(b.events)


def test_realtime_results_eventually_arrive_and_stop_works() -> None:
    layer = DeliberativeLayer(registry(), _cities(), mode="realtime", slice_units=7)
    h = layer.start("tour", (), 0.0)
    outs = []
    give_up = time.monotonic() + 60.0  # a test guard only; the layer never reads a clock
    while time.monotonic() < give_up:
        o = layer.poll(h, 0.0)
        if o is None:
            time.sleep(0.001)
            continue
        outs.append(o)
        if o.final:
            break
    assert outs and outs[-1].final and outs[-1].succeeded
    assert outs[-2].asserts[0].startswith("(tour-optimal") and not outs[0].final
    assert our_threads() == []
    h2 = layer.start("pigeonhole", (), 0.0)
    while layer.stats(h2).work < 50:
        time.sleep(0.001)
    assert layer.poll(h2, 1.0) is None
    layer.stop(h2, 1.0)
    assert our_threads() == [] and layer.stats(h2).stopped
    h3 = layer.start("pi", (), 0.0)
    layer.close()  # closing the layer stops what still runs
    assert our_threads() == [] and layer.stats(h3).stopped


FAIL_SCHEMA = """
(define-task careful ()
  (:method first (:steps (start-process broken 30 :as b) (wait b)))
  (:method second (:steps (start-process bad-model :as b) (wait b))))
"""


def test_exceptions_in_computations_are_failed_outcomes_in_the_transcript() -> None:
    seq, _ = make(FAIL_SCHEMA, spu=0.1)
    seq.add_task("careful")
    run(seq)
    assert seq.idle
    ends = events(seq, "process-end")
    assert [(e["process"], e["outcome"], e["reason"]) for e in ends] == [
        ("broken", "failed", "ValueError: the map is inconsistent"),
        ("bad-model", "failed", "on_model: KeyError: 'cost'"),
    ]
    assert ends[0]["at"] == pytest.approx(3.0)
    (failure,) = seq.report
    assert "on_model: KeyError: 'cost'" in " ".join(failure.chain())
    text = transcript.text(seq.events, cycles=False)
    assert "Process BROKEN FAILED! (ValueError: the map is inconsistent)" in text
    assert facts(seq).holds("(broken-started)")


# ------------------------------------------------------------------------------ missions


def test_missions_with_a_clingo_process_give_identical_transcripts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    mission = HERE / "tour.toml"
    a = run_mission(mission)
    b = run_mission(mission)
    assert a.succeeded and b.succeeded
    assert a.jsonl() == b.jsonl() and a.transcript() == b.transcript()
    assert '"event": "process-result"' in a.jsonl()
    # the scripted [[process]] table serves the names the layer does not have
    assert facts(a.sequencer).holds("(map-ready)")
    assert our_threads() == []
    assert mission_main([str(mission), "--no-cycles"]) == 0
    assert "Process TOUR completed." in capsys.readouterr().out


def test_a_realtime_mission_is_paced_and_gets_its_results(tmp_path: Path) -> None:
    text = (HERE / "tour.toml").read_text("utf-8").replace('"."', repr(str(HERE)))
    text = text.replace('"processes.py:tour"', repr(str(HERE / "processes.py") + ":tour"))
    mission = tmp_path / "realtime.toml"
    mission.write_text(text.replace('mode = "deterministic"', 'mode = "realtime"'), "utf-8")
    run = run_mission(mission)
    assert run.succeeded and our_threads() == []
    db = facts(run.sequencer)
    best = db.query("(tour-optimal ?c)")
    assert best and db.query("(tour-cost ?c)") == best
    assert all("at" not in e.data for e in run.sequencer.events if e.kind == "process-result")


def test_a_mission_ending_before_its_process_stops_it(tmp_path: Path) -> None:
    run = run_mission(HERE / "tour.toml", until=0.05)
    assert not run.finished and our_threads() == []


def test_mission_errors_name_the_file(tmp_path: Path) -> None:
    text = (HERE / "tour.toml").read_text("utf-8").replace('"."', repr(str(HERE)))
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('"processes.py:tour"', '"nowhere:tour"'), "utf-8")
    with pytest.raises(MissionError, match=r"bad\.toml.*deliberative\.process.*#1 \(tour\)"):
        run_mission(bad)
    fixtures = repr(str(HERE / "processes.py") + ":tour")
    bad.write_text(text.replace('"processes.py:tour"', fixtures), "utf-8")
    assert run_mission(bad).succeeded  # a factory path may be absolute
    bad.write_text(
        text.replace('"processes.py:tour"', fixtures).replace('"deterministic"', '"psychic"'),
        "utf-8",
    )
    with pytest.raises(MissionError, match=r"bad\.toml.*\[deliberative\].*psychic"):
        run_mission(bad)


def test_scripted_outcomes_are_final_and_untimed() -> None:
    procs = ScriptedProcesses(
        ScriptTable.from_mapping(
            {"process": [{"name": "p", "outcomes": [{"after": 1.0}]}]}, "process", "<s>"
        )
    )
    h = procs.start("p", (), 0.0)
    assert procs.poll(h, 0.5) is None
    out = procs.poll(h, 1.0)
    assert out is not None and out.final and out.time is None
