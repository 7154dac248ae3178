"""Every program in examples/ compiles, and runs over its trace to the expected last line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from atlantis.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

# The last line `atlantis alfa run EXAMPLE --trace EXAMPLE_trace.csv --dt 0.1` prints.
LAST_LINE = {
    # t = 3.0 s: the child is 0.30 m away, inside stop-range: SAFETY stops the robot, no turning.
    "child_chaser": "3,0,0",
}

PROGRAMS = sorted(EXAMPLES.glob("*.alfa"))

# The last line each Python example prints (they are deterministic: same seed, same line).
SCRIPT_LAST_LINE = {
    "scripted_mission": "Toto drove 1.58 m in 14.0 s: 2 tasks done, 0 failed, 0 collisions",
    "planner_experiment": "shortest plan: storage 8, 4935 s",
    "property_test": "the guard held on every trace",
}
SCRIPTS = sorted(EXAMPLES.glob("*.py"))


def test_there_are_examples() -> None:
    assert PROGRAMS


@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.stem)
def test_example_checks(program: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["alfa", "check", str(program)]) == 0, capsys.readouterr().err
    assert capsys.readouterr().out.startswith(f"{program}: ok")


@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.stem)
def test_example_runs(program: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trace = program.with_name(f"{program.stem}_trace.csv")
    if not trace.exists():
        pytest.skip(f"{program.name} has no trace")
    assert program.stem in LAST_LINE, f"add the expected last line of {program.name} to LAST_LINE"
    status = main(["alfa", "run", str(program), "--trace", str(trace), "--dt", "0.1"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    lines = captured.out.splitlines()
    assert lines[0].split(",")[0] == "time"
    rows = sum(1 for line in trace.read_text().splitlines()[1:] if line.strip())
    assert len(lines) == rows + 1
    assert lines[-1] == LAST_LINE[program.stem]


def test_child_chaser_from_the_shell() -> None:
    """The README's command, as a user types it (through ``python -m atlantis``)."""
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "atlantis",
            "alfa",
            "run",
            "examples/child_chaser.alfa",
            "--trace",
            "examples/child_chaser_trace.csv",
            "--dt",
            "0.1",
        ],
        cwd=EXAMPLES.parent,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "time,speed,turn"
    assert lines[1] == "0,0.8,0.45"  # 4 m away: top speed; 0.3 rad to the left
    assert lines[-1] == LAST_LINE["child_chaser"]
    speeds = [float(line.split(",")[1]) for line in lines[1:]]
    assert all(0.0 <= s <= 0.8 for s in speeds), "the robot never backs up"
    assert speeds[-1] == 0.0 < speeds[0]


def test_every_script_has_its_last_line() -> None:
    assert {p.stem for p in SCRIPTS} == set(SCRIPT_LAST_LINE)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_script_example_runs(script: Path, tmp_path: Path) -> None:
    """Run from an empty folder, as a user would after copying it."""
    done = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == SCRIPT_LAST_LINE[script.stem]


def test_the_readme_main_job() -> None:
    """The README's first command: a Toto mission on the simulator, its transcript printed."""
    readme = (EXAMPLES.parent / "README.md").read_text(encoding="utf-8")
    command = next(line for line in readme.splitlines() if line.startswith("pip install . && "))
    words = command.removeprefix("pip install . && ").split()
    assert words[:3] == ["atlantis", "mission", "run"]
    done = subprocess.run(
        [sys.executable, "-m", "atlantis", *words[1:]],
        cwd=EXAMPLES.parent,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "-Invoking primitive TOTO-FOLLOW-WALL...completed." in done.stdout
    assert done.stdout.rstrip().endswith("Robot status is: :STOPPED.")
