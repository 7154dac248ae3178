"""Toto's door-counting schemas (5.2.5) against scripted outcomes reproduce the recovery of the
Experiment 2 transcript (5.2.7) when TOTO-GO-FORWARD fails at a door jamb."""

from __future__ import annotations

import json
from pathlib import Path

from test_sequencer_fake import FakeFactBase, new_facts

from atlantis.missions import run_mission

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "robots" / "toto" / "missions" / "door_jamb.toml"

# The thesis's transcript (5.2.7), from the second door on, without the "New state" lines and
# the dashes (the printed transcript is edited: its dash counts are not consistent).
THESIS_RECOVERY = """
Invoking primitive TOTO-FOLLOW-WALL...completed.
Found a door after travelling 0.1490572749911064 meters.
Invoking procedure TOTO-ROBUST-GO-FORWARD.
Invoking procedure TOTO-ROBUST-GO-TO.
Invoking procedure TOTO-GO-TO.
Invoking procedure TOTO-TURN-TO.
Procedure TOTO-TURN-TO completed.
Invoking primitive TOTO-GO-FORWARD...FAILED!
Procedure TOTO-GO-TO FAILED!
Invoking procedure TOTO-GO-THROUGH-DOOR.
Invoking procedure TOTO-GO-FORWARD-AT-LEAST.
Invoking primitive TOTO-GO-FORWARD...FAILED!
Procedure TOTO-GO-FORWARD-AT-LEAST FAILED!
Invoking procedure TOTO-ROBUST-TURN-TO-CLEAR-HEADING.
Invoking procedure TOTO-GO-FORWARD-AT-LEAST.
Invoking primitive TOTO-GO-FORWARD...completed.
Procedure TOTO-GO-FORWARD-AT-LEAST completed.
Procedure TOTO-ROBUST-TURN-TO-CLEAR-HEADING completed.
Invoking procedure TOTO-GO-FORWARD-AT-LEAST.
Invoking primitive TOTO-GO-FORWARD...completed.
Procedure TOTO-GO-FORWARD-AT-LEAST completed.
Procedure TOTO-GO-THROUGH-DOOR completed.
Invoking procedure TOTO-ROBUST-GO-TO.
Invoking procedure TOTO-GO-TO.
Invoking procedure TOTO-TURN-TO.
Invoking primitive TOTO-TURN...completed.
Procedure TOTO-TURN-TO completed.
Invoking primitive TOTO-GO-FORWARD...completed.
Procedure TOTO-GO-TO completed.
Procedure TOTO-ROBUST-GO-TO completed.
Procedure TOTO-ROBUST-GO-TO completed.
Invoking procedure TOTO-TURN-TO.
Invoking primitive TOTO-TURN...completed.
Procedure TOTO-TURN-TO completed.
Procedure TOTO-ROBUST-GO-FORWARD completed.
""".strip().splitlines()

# The first door (no mishap), as the thesis prints it.
THESIS_FIRST_DOOR = """
Invoking primitive TOTO-FOLLOW-WALL...completed.
Found a door after travelling 0.07541800071149057 meters.
Invoking procedure TOTO-ROBUST-GO-FORWARD.
Invoking procedure TOTO-ROBUST-GO-TO.
Invoking procedure TOTO-GO-TO.
Invoking procedure TOTO-TURN-TO.
Procedure TOTO-TURN-TO completed.
Invoking primitive TOTO-GO-FORWARD...completed.
Procedure TOTO-GO-TO completed.
Procedure TOTO-ROBUST-GO-TO completed.
Invoking procedure TOTO-TURN-TO.
Procedure TOTO-TURN-TO completed.
Procedure TOTO-ROBUST-GO-FORWARD completed.
""".strip().splitlines()


def _run() -> tuple[list[str], str, str]:
    run = run_mission(MISSION, facts=new_facts())
    assert run.succeeded, run.report
    text = run.transcript(cycles=False).splitlines()
    return text, run.transcript(cycles=True), run.jsonl()


def test_the_door_jamb_recovery_is_the_thesis_sequence() -> None:
    text, _, _ = _run()
    stripped = [line.lstrip("-") for line in text]
    assert stripped[0] == "Invoking procedure TOTO-COUNT-DOORS."
    assert stripped[-1] == "Procedure TOTO-COUNT-DOORS completed."
    body = stripped[1:-1]
    assert body == THESIS_FIRST_DOOR + THESIS_RECOVERY


def test_dashes_give_the_depth_of_the_task() -> None:
    text, _, _ = _run()
    depth = {line.lstrip("-"): len(line) - len(line.lstrip("-")) for line in text}
    assert depth["Invoking procedure TOTO-ROBUST-GO-FORWARD."] == 1
    assert depth["Invoking procedure TOTO-GO-THROUGH-DOOR."] == 3
    # a primitive is one deeper than the task that invoked it
    first_failure = next(i for i, line in enumerate(text) if line.endswith("GO-FORWARD...FAILED!"))
    assert text[first_failure].startswith("----Invoking") and not text[first_failure].startswith(
        "-----"
    )


def test_cycles_and_json_lines_carry_simulated_time() -> None:
    _, with_cycles, jsonl = _run()
    assert "Beginning cycle 1. Robot status is :STOPPED." in with_cycles
    assert "Robot status is :MOVING." in with_cycles  # TOTO-FOLLOW-WALL holds the drive
    events = [json.loads(line) for line in jsonl.splitlines()]
    times = [e["time"] for e in events]
    assert times == sorted(times) and times[-1] > 0.0
    ends = [e for e in events if e["event"] == "primitive-end" and e["outcome"] == "failed"]
    assert [e["reason"] for e in ends] == ["blocked", "blocked"]
    assert all(e["primitive"] == "toto-go-forward" for e in ends)


def test_the_run_is_deterministic() -> None:
    assert _run() == _run()


def test_the_sequencer_needs_only_the_fact_base_interface() -> None:
    real = run_mission(MISSION, facts=new_facts())
    fake = run_mission(MISSION, facts=FakeFactBase())
    assert real.jsonl() == fake.jsonl()
