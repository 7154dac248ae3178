"""Missions whose deliberative processes get the robot face through builders: Robbie's
look-and-plan mission on the simulator (vision on its stereo frames and odometry, then the task
planner), its determinism and clean shutdown; builders on the scripted back end; their errors.

Only the tests read ground truth (the world file), to judge what the robot reported.
"""

from __future__ import annotations

import json
import math
import re
import threading
import time
import tomllib
from pathlib import Path
from typing import Any

import pytest
from test_sequencer_fake import new_facts

from atlantis.cli import main as atlantis_main
from atlantis.deliberative.builders import ProcessContext
from atlantis.missions import MissionError, MissionRun, run_mission

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "robots" / "robbie" / "missions" / "look_and_plan.toml"
WORLD = ROOT / "sim" / "worlds" / "mars_example.toml"
SEEN = re.compile(r"^Robbie sees boulder (b\d+) at \((-?[\d.]+), (-?[\d.]+)\), radius ([\d.]+) m$")


def _events(run: MissionRun) -> list[dict[str, Any]]:
    return [json.loads(line) for line in run.jsonl().splitlines()]


@pytest.fixture(scope="module")
def look() -> tuple[MissionRun, float]:
    began = time.perf_counter()
    run = run_mission(MISSION, facts=new_facts())
    return run, time.perf_counter() - began


def test_the_mission_succeeds_quickly(look: tuple[MissionRun, float]) -> None:
    run, wall = look
    assert run.succeeded, [f.chain() for f in run.report]
    assert wall < 30.0


def test_boulders_are_reported_once_each_and_are_real(look: tuple[MissionRun, float]) -> None:
    run, _ = look
    lines = run.transcript(cycles=False).splitlines()
    seen = [m.groups() for m in map(SEEN.match, lines) if m]
    names = [s[0] for s in seen]
    assert len(names) >= 2 and len(set(names)) == len(names)
    # Judging only: each reported boulder lies near an obstacle of the world, or near its
    # boundary wall (the mapper reports a stretch of wall as a boulder: docs/deliberative.md).
    world = tomllib.loads(WORLD.read_text())
    centres = [tuple(c["center"]) for c in world["circle"] + world["rock"]]
    centres += [p for poly in world["polygon"] for p in map(tuple, poly["points"])]
    x0, y0, x1, y1 = world["world"]["bounds"]
    near_obstacle = 0
    for _, x, y, _r in seen:
        px, py = float(x), float(y)
        wall = min(abs(px - x0), abs(px - x1), abs(py - y0), abs(py - y1))
        obstacle = min(math.dist((px, py), c) for c in centres)
        assert obstacle < 1.5 or wall < 0.5
        near_obstacle += obstacle < 1.5
    assert near_obstacle >= 2
    # The vision process posted them as facts, and they are still in the database.
    posted = [
        e
        for e in _events(run)
        if e["event"] == "process-result" and e["process"] == "vision" and e["asserts"]
    ]
    # Besides boulders it posts where the cameras looked, for the camera aiming.
    assert posted and all(
        a.startswith(("(boulder b", "(boulder-margin b", "(scanned "))
        for e in posted
        for a in e["asserts"]
    )
    assert any(a.startswith("(boulder b") for e in posted for a in e["asserts"])
    assert run.sequencer.facts.query("(boulder ?b ?x ?y ?r)")


def test_a_plan_next_is_reported(look: tuple[MissionRun, float]) -> None:
    run, _ = look
    text = run.transcript(cycles=False)
    assert "Robbie's next stop: " in text
    assert re.search(r"posted \(plan-next \S+ \S+ \S+\)", text)
    assert run.sequencer.facts.query("(next-stop ?p ?a ?r)")
    assert run.sequencer.facts.query("(plan-model-optimal)")


def test_the_processes_are_stopped_and_no_thread_is_left(look: tuple[MissionRun, float]) -> None:
    run, _ = look
    ends = {e["process"]: e for e in _events(run) if e["event"] == "process-end"}
    assert set(ends) == {"vision", "task-planner"}
    before = set(threading.enumerate())
    again = run_mission(MISSION, facts=new_facts())
    assert again.succeeded
    # The clingo solver's thread ends with the planner; nothing lingers after the mission.
    assert set(threading.enumerate()) <= before


def test_two_runs_with_the_same_seed_are_byte_identical(look: tuple[MissionRun, float]) -> None:
    run, _ = look
    again = run_mission(MISSION, facts=new_facts())
    assert again.transcript() == run.transcript()
    assert again.jsonl() == run.jsonl()


def test_the_command_line_runs_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # the run's folder goes to runs/ here
    out = tmp_path / "events.jsonl"
    assert atlantis_main(["mission", "run", str(MISSION), "--no-cycles", "--jsonl", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Robbie sees boulder b1" in text and "Robbie's next stop: " in text
    assert atlantis_main(["mission", "run", str(MISSION), "--no-cycles"]) == 0
    assert capsys.readouterr().out == text
    first = out.read_text()
    assert atlantis_main(["mission", "run", str(MISSION), "--jsonl", str(out)]) == 0
    capsys.readouterr()
    assert out.read_text() == first


# ---- builders on the scripted back end, and errors ------------------------------------------

BUILDER = """
from atlantis.deliberative import Found, GeneratorComputation

SEEN = []

def clock_process(context):
    SEEN.append(context)

    def factory(args, facts, now):
        def run():
            yield 1
            yield Found([f"(clock {context.clock()})", f"(robotless {context.robot is None})"])
        return GeneratorComputation(run())

    return factory
"""

SCHEMA = """
(define-primitive p () (:timeout 5.0))
(define-task t () (:method m (:steps (primitive p) (start-process clock :as c) (wait c))))
"""


def _scripted(tmp_path: Path, process: str) -> Path:
    (tmp_path / "builders.py").write_text(BUILDER)
    (tmp_path / "s.schema").write_text(SCHEMA)
    f = tmp_path / "m.toml"
    f.write_text(
        '[mission]\nrobot = "toto"\nschemas = ["s.schema"]\ncycle = 0.5\n'
        '[[primitive]]\nname = "p"\noutcomes = [{ result = "succeeded", after = 2.0 }]\n'
        '[deliberative]\n[[deliberative.process]]\nname = "clock"\n'
        f"{process}\nseconds_per_unit = 0.5\n"
        '[[task]]\nname = "t"\n'
    )
    return f


def test_a_builder_on_the_scripted_back_end_gets_a_clock_and_no_robot(tmp_path: Path) -> None:
    run = run_mission(_scripted(tmp_path, 'builder = "builders.py:clock_process"'))
    assert run.succeeded, [f.chain() for f in run.report]
    [row] = run.sequencer.facts.query("(clock ?t)")
    # Started at 2.0 (after the primitive), one unit at 0.5 s: polled at 2.5.
    assert float(str(row["t"])) == 2.5
    assert run.sequencer.facts.query("(robotless True)")


@pytest.mark.parametrize(
    ("process", "words"),
    [
        ('builder = "vision"', "needs the robot"),
        ('builder = "visoin"', "no built-in builder named 'visoin'"),
        ('factory = "builders.py:clock_process"\nbuilder = "vision"', "one of factory and"),
        ('builder = "task-planner"\noptions = { x = 1 }', "takes no options"),
        ('factory = "builders.py:clock_process"\noptions = { x = 1 }', "options are for a"),
    ],
)
def test_builder_errors_name_the_entry(tmp_path: Path, process: str, words: str) -> None:
    with pytest.raises(MissionError) as info:
        run_mission(_scripted(tmp_path, process))
    assert "[[deliberative.process]] #1 (clock)" in str(info.value)
    assert words in str(info.value)


def test_vision_without_the_pose_sensors_says_so(tmp_path: Path) -> None:
    text = MISSION.read_text().replace(
        'builder = "vision"', 'builder = "vision"\noptions = { pose = ["_x", "_y", "_h"] }'
    )
    f = tmp_path / "m.toml"
    f.write_text(text.replace('"../schemas/', f'"{MISSION.parent}/../schemas/'))
    with pytest.raises(MissionError) as info:
        run_mission(f)
    assert "'_x', which the robot does not have" in str(info.value)


def test_vision_options_reach_the_mapper(tmp_path: Path) -> None:
    text = MISSION.read_text().replace(
        'builder = "vision"', 'builder = "vision"\noptions = { prefix = "rock", min_points = 8 }'
    )
    f = tmp_path / "m.toml"
    f.write_text(text.replace('"../schemas/', f'"{MISSION.parent}/../schemas/'))
    run = run_mission(f, facts=new_facts())
    assert run.succeeded
    assert "Robbie sees boulder rock1" in run.transcript(cycles=False)
    bad = f.read_text().replace("min_points = 8", "minpoints = 8")
    f.write_text(bad)
    with pytest.raises(MissionError, match="unknown vision options: minpoints"):
        run_mission(f)


def test_the_context_is_frozen() -> None:
    context = ProcessContext(None, lambda: 0.0)
    with pytest.raises(AttributeError):
        context.robot = None  # type: ignore[misc]
    with pytest.raises(ValueError, match="needs the robot: run the mission on the simulator"):
        context.require_robot("x")
