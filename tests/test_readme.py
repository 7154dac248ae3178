"""The README as a new user reads it: its two set-up commands are the ones CI runs, and every
example of its Use section works from an empty folder with the wheel installed."""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest
from wheel_env import ROOT, run_in

README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, flags=re.MULTILINE | re.DOTALL)


def _use_commands() -> list[str]:
    """The runnable `atlantis …` commands of the Use section (no PLACEHOLDERS, no brackets)."""
    use = README.split("## Use", 1)[1].split("## Layout", 1)[0]
    found = re.findall(r"`(atlantis [^`]+)`", use)
    return [c for c in found if not re.search(r"[A-Z]{2,}|\[|…", c)]


def test_ci_runs_the_readme_set_up_commands_verbatim() -> None:
    setup = [block.strip() for block in _blocks("sh")[:2]]
    assert setup == ["pip install . && atlantis mission run toto/follow_wall", "./scripts/test"]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    for command in setup:
        assert f"\n{command}\n" in ci, command
    # .ci/run refuses to run when the README's commands and its own differ: try it.
    guard = ci.split("# The README's set-up commands", 1)[1].split('echo "+ $install_and_run"')[0]
    assert "exit 1" in guard


def test_the_use_section_has_commands_to_run() -> None:
    commands = _use_commands()
    assert "atlantis alfa check child_chaser" in commands
    assert "atlantis sim run office_floor toto wander --until 600" in commands
    assert len(commands) >= 6


@pytest.mark.parametrize("command", _use_commands())
def test_a_readme_command_works_from_an_empty_folder(
    command: str, wheel_env: Path, tmp_path: Path
) -> None:
    argv = shlex.split(command)
    if argv[:3] == ["atlantis", "sim", "run"]:
        argv[argv.index("--until") + 1] = "5"  # the same command, a shorter run
    done = run_in(wheel_env, tmp_path, *argv, timeout=600)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    assert "Traceback" not in done.stderr


def test_the_readme_python_runs_from_an_empty_folder(wheel_env: Path, tmp_path: Path) -> None:
    [code] = _blocks("python")
    done = run_in(wheel_env, tmp_path, "python", "-c", code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["18", "0.6"]


def test_the_main_job_writes_its_figure(wheel_env: Path, tmp_path: Path) -> None:
    done = run_in(wheel_env, tmp_path, "atlantis", "mission", "run", "toto/follow_wall")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "runs" / "toto-follow-wall-seed1"
    assert (out / "run.png").stat().st_size > 10_000
    assert (out / "transcript.txt").read_text(encoding="utf-8") == done.stdout


def test_the_readme_figure_is_the_main_jobs() -> None:
    assert "(docs/images/follow_wall.png)" in README
    assert (ROOT / "docs" / "images" / "follow_wall.png").is_file()


def test_scripts_test_installs_what_the_tests_need() -> None:
    script = (ROOT / "scripts" / "test").read_text(encoding="utf-8")
    assert '"optional-dependencies"' in script and "pip install" in script
    done = subprocess.run(["bash", "-n", str(ROOT / "scripts" / "test")], capture_output=True)
    assert done.returncode == 0, done.stderr
