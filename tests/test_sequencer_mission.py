"""Missions: the runner with the scripted back end and on the simulator, and its errors; the
package's docstring example."""

from __future__ import annotations

import doctest
import json
import re
from pathlib import Path

import pytest
from test_sequencer_fake import new_facts

import atlantis.sequencer
from atlantis.missions import MissionError, run_mission
from atlantis.sequencer import SchemaError, ScriptedBackend

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "robots" / "toto" / "missions"


def test_docstring_examples() -> None:
    result = doctest.testmod(atlantis.sequencer)
    assert result.attempted > 0 and result.failed == 0


def test_a_mission_on_the_simulator_drives_alfa_through_the_robot_face() -> None:
    run = run_mission(MISSIONS / "follow_wall.toml", facts=new_facts())
    events = [json.loads(line) for line in run.jsonl().splitlines()]
    ends = [e for e in events if e["event"] == "primitive-end"]
    assert ends and ends[0]["primitive"] == "toto-follow-wall"
    assert ends[0]["outcome"] == "completed"  # WALL-FOLLOW reported a door
    # three metres along the hallway's north wall from x = 12, to the door of office-201
    # (x 15.2 to 16.1), by odometry
    x = float(ends[0]["state"].split("X:")[1].split("m")[0])
    assert 15.0 < x < 16.3 and ends[0]["time"] > 20.0
    assert run.finished
    again = run_mission(MISSIONS / "follow_wall.toml", facts=new_facts())
    assert again.jsonl() == run.jsonl()  # same seed, same run


def _mission(tmp_path: Path, body: str, schema: str = "") -> Path:
    (tmp_path / "s.schema").write_text(
        schema
        or "(define-primitive p () (:timeout 5.0))\n"
        "(define-task t () (:method m (:steps (primitive p))))\n"
    )
    f = tmp_path / "m.toml"
    f.write_text(body)
    return f


def test_a_scripted_mission_with_a_separate_script(tmp_path: Path) -> None:
    (tmp_path / "out.toml").write_text(
        '[[primitive]]\nname = "p"\noutcomes = [{ result = "failed", reason = "jammed" }]\n'
    )
    f = _mission(
        tmp_path,
        '[mission]\nrobot = "toto"\nschemas = ["."]\nscript = "out.toml"\n[[task]]\nname = "t"\n',
    )
    run = run_mission(f, facts=new_facts())
    assert run.finished and not run.succeeded
    [failure] = run.report
    assert failure.chain()[-1] == "primitive p: jammed"
    assert "*** Task T FAILED" in run.transcript()
    assert isinstance(ScriptedBackend.from_toml(tmp_path / "out.toml"), ScriptedBackend)


@pytest.mark.parametrize(
    ("body", "words"),
    [
        (
            '[mission]\nschemas = ["."]\n[[task]]\nname = "t"\n',
            "m.toml:1: [mission] robot: required",
        ),
        ('[mission]\nrobot = "toto"\nschemas = ["."]\n', "m.toml: [[task]]: required"),
        (
            '[mission]\nrobot = "toto"\nschemas = ["."]\n[[task]]\nname = "zz"\n',
            "m.toml:5: [[task]] #1 name: 'zz' names no task schema",
        ),
        (
            '[mission]\nrobot = "toto"\nschemas = ["."]\nbackend = "x"\n[[task]]\nname = "t"\n',
            "m.toml:4: [mission] backend: expected 'scripted' or 'simulator', got 'x'",
        ),
        ("[task\n", "m.toml:1: not valid TOML"),
    ],
)
def test_mission_errors_say_what_is_wrong(tmp_path: Path, body: str, words: str) -> None:
    with pytest.raises(MissionError, match=re.escape(words)):
        run_mission(_mission(tmp_path, body), facts=new_facts())


def test_a_schema_error_in_a_mission_names_the_schema_file(tmp_path: Path) -> None:
    f = _mission(
        tmp_path,
        '[mission]\nrobot = "toto"\nschemas = ["."]\n[[task]]\nname = "t"\n',
        schema="(define-task t ()\n  (:method m (:steps (go))))\n",
    )
    with pytest.raises(SchemaError) as info:
        run_mission(f, facts=new_facts())
    assert info.value.filename.endswith("s.schema") and info.value.line == 2


def test_the_old_entry_point_runs_a_mission(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``python -m atlantis.sequencer`` is kept for old scripts: it is ``atlantis mission run``."""
    from atlantis.sequencer.__main__ import main

    out = tmp_path / "events.jsonl"
    argv = [str(MISSIONS / "door_jamb.toml"), "--no-cycles", "--jsonl", str(out)]
    assert main([*argv, "--out", str(tmp_path / "run")]) == 0
    text = capsys.readouterr().out
    assert "----Invoking primitive TOTO-GO-FORWARD...FAILED!" in text
    assert "Beginning cycle" not in text
    assert all(json.loads(line)["time"] >= 0.0 for line in out.read_text().splitlines())
    assert (tmp_path / "run" / "transcript.txt").read_text() == text
    assert main([str(tmp_path / "missing.toml")]) == 1
    assert main(["--backend", "nonsense", "x.toml"]) == 2


def test_dead_reckoning_on_the_simulator_measures_odometry_from_initiation() -> None:
    run = run_mission(MISSIONS / "go_forward.toml", facts=new_facts())
    assert run.succeeded, run.report
    events = [json.loads(line) for line in run.jsonl().splitlines()]
    start = next(e for e in events if e["event"] == "primitive-start")
    end = next(e for e in events if e["event"] == "primitive-end")
    assert start["primitive"] == end["primitive"] == "toto-go-forward"
    assert end["outcome"] == "completed"
    # 0.5 m at Toto's 0.12 m/s (the safety modules may hold it lower) takes over 4 s
    assert end["time"] - start["time"] >= 4.0
