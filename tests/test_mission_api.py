"""The missions layer's Python API: missions from files and from code, runs driven by a
callback, tasks and facts added while a run goes on, and what a run gives back."""

from __future__ import annotations

import ast
import doctest
import json
from pathlib import Path

import pytest

import atlantis.missions
import atlantis.missions.mission
from atlantis.missions import (
    Mission,
    MissionError,
    MissionFileError,
    MissionRun,
    TaskOrder,
    run_mission,
    start_run,
)
from atlantis.missions.record import JsonLines, Transcript

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "atlantis_py" / "atlantis"

SCHEMA = """
(define-primitive tick () (:timeout 100.0))
(define-task ticker (?n) (:method only (:steps (primitive tick) (say "tick ~a" ?n))))
(define-primitive long () (:timeout 1e9))
(define-task forever () (:method only (:steps (primitive long))))
"""


def _scripted(tmp_path: Path, *tasks: TaskOrder | str, after: float = 1.0) -> Mission:
    (tmp_path / "t.schema").write_text(SCHEMA)
    return Mission.build(
        robot="toto",
        tasks=list(tasks),
        schemas=["t.schema"],
        cycle=0.5,
        until=1000.0,
        scripts={
            "primitive": [
                {"name": "tick", "outcomes": [{"after": after}]},
                {"name": "long", "outcomes": [{"after": 1e9}]},
            ]
        },
        base=tmp_path,
    )


def test_docstring_examples() -> None:
    for module in (atlantis.missions, atlantis.missions.mission):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0


def test_a_shipped_name_and_a_path_give_the_same_mission() -> None:
    by_name = Mission.from_file("toto/follow_wall")
    by_path = Mission.from_file(ROOT / "robots" / "toto" / "missions" / "follow_wall.toml")
    assert by_name.spec == by_path.spec and by_name.name == "toto-follow-wall"


def test_an_unknown_name_lists_near_ones() -> None:
    with pytest.raises(MissionError, match="did you mean toto/follow_wall"):
        Mission.from_file("toto/folow_wall")


def test_a_mission_built_in_code_runs_with_a_callback_each_cycle(tmp_path: Path) -> None:
    seen: list[float] = []
    run = run_mission(
        _scripted(tmp_path, TaskOrder("ticker", (1,))),
        on_cycle=lambda r: seen.append(r.sequencer.now),
    )
    assert run.succeeded and run.stopped_by == "done"
    assert seen == [0.0, 0.5, 1.0][: len(seen)] and len(seen) == run.cycles
    assert "tick 1" in run.transcript(cycles=False)
    assert run.events[-1]["event"] == "mission-end"


def test_tasks_and_facts_can_be_added_while_it_runs(tmp_path: Path) -> None:
    run = start_run(_scripted(tmp_path, TaskOrder("ticker", (1,)), after=2.0))

    def feed(r: MissionRun) -> None:
        if r.cycles == 2:
            r.add_task("ticker", [2])
            r.assert_fact("(order geology red 3 home)")

    run.run(on_cycle=feed)
    assert run.succeeded
    text = run.transcript(cycles=False)
    assert text.index("tick 1") < text.index("tick 2")
    assert run.sequencer.facts.query("(order ?n ?c ?k ?d)") == [
        {"n": "geology", "c": "red", "k": 3, "d": "home"}
    ]


def test_a_run_can_be_stopped_and_stepped(tmp_path: Path) -> None:
    run = start_run(_scripted(tmp_path, "forever"))
    assert run.step() and run.step()
    run.stop()
    assert not run.step()
    assert run.stopped_by == "stopped" and run.cycles == 2 and not run.finished


def test_a_run_stopped_at_its_cycle_cap_says_so(tmp_path: Path) -> None:
    mission = _scripted(tmp_path, "forever")
    data = mission.spec.model_dump(by_alias=True, exclude_unset=True)
    data["mission"]["max_cycles"] = 7
    capped = Mission(type(mission.spec).model_validate(data), tmp_path)
    run = run_mission(capped)
    assert run.stopped_by == "cycle-cap" and run.cycles == 7
    assert "stopped at its cycle cap (max_cycles) at t = 3.00 s after 7 cycles" in run.transcript()
    assert run.metrics().stopped_by == "cycle-cap"


def test_an_interrupt_keeps_every_cycle_streamed(tmp_path: Path) -> None:
    events = (tmp_path / "events.jsonl").open("w")
    text = (tmp_path / "transcript.txt").open("w")
    run = start_run(_scripted(tmp_path, "forever"), sinks=[Transcript(text), JsonLines(events)])

    def interrupt(r: MissionRun) -> None:
        if r.cycles == 10:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run.run(on_cycle=interrupt)
    assert run.stopped_by == "interrupted"
    lines = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    assert sorted({e["cycle"] for e in lines if e["event"] == "cycle"}) == list(range(1, 11))
    assert lines[-1]["event"] == "mission-end" and lines[-1]["stopped_by"] == "interrupted"
    written = (tmp_path / "transcript.txt").read_text()
    assert written.count("Beginning cycle") == 10 and "interrupted at t = 4.50 s" in written


def test_a_crash_in_a_layer_keeps_what_was_done(tmp_path: Path) -> None:
    stream = (tmp_path / "events.jsonl").open("w")
    run = start_run(_scripted(tmp_path, "forever"), sinks=[JsonLines(stream)])

    def crash(r: MissionRun) -> None:
        if r.cycles == 3:
            raise RuntimeError("a bug")

    with pytest.raises(RuntimeError):
        run.run(on_cycle=crash)
    last = json.loads((tmp_path / "events.jsonl").read_text().splitlines()[-1])
    assert last["stopped_by"] == "crashed" and last["error"] == "RuntimeError: a bug"


def test_metrics_and_figure_of_a_simulated_run() -> None:
    run = run_mission("toto/go_forward")
    metrics = run.metrics()
    assert metrics.succeeded and metrics.tasks_done == 1 and metrics.tasks_failed == 0
    assert metrics.distance_m is not None and 0.45 < metrics.distance_m < 1.0
    assert metrics.collisions == [] and metrics.seed == 1
    data = json.loads(json.dumps(metrics.as_json()))
    assert data["simulated_seconds"] == run.sequencer.now
    figure = run.figure()
    labels = [t.get_text() for t in figure.axes[0].get_legend().get_texts()]
    assert "true path" in labels and "believed path (odometry)" in labels


def test_a_scripted_run_has_no_figure(tmp_path: Path) -> None:
    run = run_mission(_scripted(tmp_path, TaskOrder("ticker", (1,))))
    with pytest.raises(MissionError, match="no world to draw"):
        run.figure()
    assert run.metrics().distance_m is None


def test_a_mission_built_in_code_is_checked_like_a_file(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match=r"<python>: \[mission\] cycle: expected a number"):
        Mission.build(robot="toto", tasks=["t"], cycle="fast")  # type: ignore[arg-type]
    with pytest.raises(MissionFileError, match="the simulator back end needs world and program"):
        Mission.build(robot="toto", tasks=["t"], backend="simulator")


def test_the_same_seed_gives_the_same_bytes_and_another_seed_is_applied() -> None:
    a = run_mission("toto/follow_wall")
    b = run_mission("toto/follow_wall")
    assert a.jsonl() == b.jsonl() and a.transcript() == b.transcript()
    c = run_mission("toto/follow_wall", seed=2)
    assert c.mission.spec.mission.seed == 2 and c.metrics().seed == 2


def _imports(folder: Path) -> set[str]:
    found: set[str] = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                found.add(node.module)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
    return found


def test_no_import_runs_between_the_sequencer_and_the_deliberative_layer() -> None:
    sequencer = {m for m in _imports(PACKAGE / "sequencer") if m.startswith("atlantis.")}
    deliberative = {m for m in _imports(PACKAGE / "deliberative") if m.startswith("atlantis.")}
    assert not any(m.startswith("atlantis.deliberative") for m in sequencer)
    assert not any(m.startswith("atlantis.sequencer") for m in deliberative)
    # Nothing below the missions layer builds missions (the old entry point is a program).
    below = _imports(PACKAGE / "sequencer") - {"atlantis.cli_mission"}
    assert not any(m.startswith("atlantis.missions") for m in below | deliberative)
    # Navigation is a deciding layer too: it shares only what lies beneath (atlantis.engines,
    # atlantis.vocabulary), never the other deciding layers, and they never import it.
    navigation = {m for m in _imports(PACKAGE / "navigation") if m.startswith("atlantis.")}
    deciding = ("atlantis.deliberative", "atlantis.sequencer")
    assert not any(m.startswith(deciding) for m in navigation)
    assert not any(m.startswith("atlantis.navigation") for m in sequencer | deliberative)
    assert not any(m.startswith("atlantis.missions") for m in navigation)


POSTER = """
from atlantis.deliberative import Found, GeneratorComputation

def poster(args, facts, now):
    def run():
        yield 1
        yield Found(["(seen 1)"])
        yield 1
        yield Found(["(seen 2", "(never)"])  # the second post is malformed
    return GeneratorComputation(run())
"""


def test_a_process_posts_its_own_facts_and_a_malformed_one_fails_only_it(tmp_path: Path) -> None:
    (tmp_path / "poster.py").write_text(POSTER)
    (tmp_path / "p.schema").write_text(
        "(define-task t () (:method m (:steps (start-process poster :as p) (wait p))))\n"
        '(define-task u () (:method m (:steps (say "still here"))))\n'
    )
    mission = Mission.build(
        robot="toto",
        tasks=["t", "u"],
        schemas=["p.schema"],
        cycle=0.5,
        deliberative={"process": [{"name": "poster", "factory": "poster.py:poster"}]},
        base=tmp_path,
    )
    run = run_mission(mission)
    assert run.stopped_by == "done" and not run.succeeded
    text = run.transcript(cycles=False)
    assert "Process POSTER posted (seen 1)." in text and "still here" in text
    assert "Process POSTER FAILED! (posted a malformed fact '(seen 2'" in text
    assert run.query("(seen ?n)") == [{"n": 1}] and run.query("(never)") == []
    [failure] = [f for f in run.metrics().failures if f.what == "process poster"]
    assert failure.layer == "deliberative"


def test_wall_time_is_counted_by_layer_and_planner_calls_have_latencies() -> None:
    run = run_mission("robbie/look_and_plan")
    times = run.times.as_json()
    assert {"simulator", "sequencer", "control", "vision", "planners"} <= set(times)
    assert times["simulator"]["calls"] == run.cycles
    calls = {c.process: c for c in run.metrics().planner_calls}
    assert set(calls) == {"vision", "task-planner"}
    assert calls["task-planner"].layer == "planners" and calls["task-planner"].latency > 0
    assert calls["vision"].outcome == "terminated" and calls["vision"].wall_seconds is not None


def test_the_figure_shows_where_the_martians_went() -> None:
    run = run_mission("robbie/look_and_plan")
    assert run.martians and all(len(where) == 3 for _, where in run.martians)
    ax = run.figure().axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"martian tracks", "boulders believed", "goals", "true path"} <= set(labels)
