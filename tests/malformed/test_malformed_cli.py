"""Malformed command lines of ``atlantis alfa``, ``atlantis sim run`` and ``atlantis plan``:
each ends with status 1 (the job failed) or 2 (a usage error) and an ``atlantis...: error:``
line naming what was wrong (the file and line where a file is at fault), never a traceback and
never the "internal error" of an exception nobody expected."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import INSTANCES, MUTATION_SETTINGS

from atlantis.cli import main

GOOD_ALFA = """\
(define-channel s :sensor :analog "_range")
(define-channel a :priority 0.0 m :actuator "_speed")
(define-module m (DRIVE a s))
"""
WORLD = '[world]\nname = "w"\nbounds = [0.0, 0.0, 10.0, 10.0]\n\n'
BAD_WORLD = WORLD + "[[polygon]]\npoints = [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]\n"
BLOCKED_WORLD = WORLD + "[[circle]]\ncenter = [5.0, 5.0]\nradius = 1.0\n"
TASK = INSTANCES / "task_5_orders.toml"


@pytest.fixture
def files(tmp_path: Path) -> dict[str, str]:
    """The files the command lines name, by placeholder."""
    made = {
        "good.alfa": GOOD_ALFA,
        "bad.alfa": "(define-channel s :sensor :analog\n",
        "trace.csv": "time,_range\n0.0,1.0\n0.1,2.0\n",
        "bad_world.toml": BAD_WORLD,
        "blocked.toml": BLOCKED_WORLD,
        "no_storage.toml": TASK.read_text(encoding="utf-8").replace("storage = 4", "storage = 0"),
    }
    out = {}
    for name, text in made.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
        out[name] = str(tmp_path / name)
    (tmp_path / "latin1.alfa").write_bytes(b"; caf\xe9\n(define-module m)\n")
    out["latin1.alfa"] = str(tmp_path / "latin1.alfa")
    out["task"] = str(TASK)
    out["tmp"] = str(tmp_path)
    return out


# (name, arguments with {placeholders}, exit status, a fragment the error line must hold)
VARIANTS: list[tuple[str, list[str], int, str]] = [
    ("alfa: missing file", ["alfa", "check", "/no/such.alfa"], 1, "/no/such.alfa"),
    ("alfa: syntax error", ["alfa", "check", "{bad.alfa}"], 1, "bad.alfa:1:"),
    ("alfa: not utf-8", ["alfa", "check", "{latin1.alfa}"], 1, "latin1.alfa"),
    ("alfa: run without a trace", ["alfa", "run", "{good.alfa}"], 2, "--trace"),
    ("alfa: missing trace", ["alfa", "run", "{good.alfa}", "--trace", "/no/trace.csv"], 1, "trace"),
    (
        "alfa: negative dt",
        ["alfa", "run", "{good.alfa}", "--trace", "{trace.csv}", "--dt", "-1"],
        2,
        "-1",
    ),
    (
        "alfa: nan dt",
        ["alfa", "run", "{good.alfa}", "--trace", "{trace.csv}", "--dt", "nan"],
        2,
        "nan",
    ),
    ("alfa: unknown command", ["alfa", "frobnicate"], 2, "frobnicate"),
    ("sim: no --until", ["sim", "run", "office_floor", "toto", "wander"], 2, "--until"),
    (
        "sim: negative until",
        ["sim", "run", "office_floor", "toto", "wander", "--until", "-5"],
        2,
        "-5",
    ),
    (
        "sim: nan until",
        ["sim", "run", "office_floor", "toto", "wander", "--until", "nan"],
        2,
        "nan",
    ),
    (
        "sim: negative seed",
        ["sim", "run", "office_floor", "toto", "wander", "--until", "1", "--seed", "-1"],
        2,
        "seed",
    ),
    (
        "sim: word seed",
        ["sim", "run", "office_floor", "toto", "wander", "--until", "1", "--seed", "abc"],
        2,
        "abc",
    ),
    (
        "sim: two-number start",
        ["sim", "run", "office_floor", "toto", "wander", "--until", "1", "--start", "1", "2"],
        2,
        "--start",
    ),
    (
        "sim: nan start",
        [
            "sim",
            "run",
            "office_floor",
            "toto",
            "wander",
            "--until",
            "1",
            "--start",
            "nan",
            "0",
            "0",
        ],
        2,
        "nan",
    ),
    (
        "sim: zero physics rate",
        ["sim", "run", "office_floor", "toto", "wander", "--until", "1", "--physics-rate", "0"],
        2,
        "0",
    ),
    (
        "sim: missing world",
        ["sim", "run", "/no/world.toml", "toto", "wander", "--until", "1"],
        1,
        "/no/world.toml",
    ),
    (
        "sim: degenerate polygon",
        [
            "sim",
            "run",
            "{bad_world.toml}",
            "toto",
            "wander",
            "--until",
            "1",
            "--no-plot",
            "--out",
            "{tmp}/o1",
        ],
        1,
        "bad_world.toml:5:",
    ),
    (
        "sim: start in an obstacle",
        [
            "sim",
            "run",
            "{blocked.toml}",
            "toto",
            "wander",
            "--until",
            "1",
            "--start",
            "5",
            "5",
            "0",
            "--no-plot",
            "--out",
            "{tmp}/o2",
        ],
        1,
        "inside circle 1",
    ),
    ("plan: missing instance", ["plan", "task", "/no/instance.toml"], 1, "/no/instance.toml"),
    ("plan: no storage", ["plan", "task", "{no_storage.toml}", "-q"], 1, "no_storage.toml:"),
    ("plan: /dev/zero", ["plan", "task", "/dev/zero", "-q"], 1, "/dev/zero"),
    ("plan: zero time limit", ["plan", "task", "{task}", "--time-limit", "0"], 2, "0"),
    ("plan: negative time limit", ["plan", "task", "{task}", "--time-limit", "-3"], 2, "-3"),
    ("plan: missing corridor instance", ["plan", "corridor", "/no/c.toml"], 1, "/no/c.toml"),
    ("plan: negative orders", ["plan", "generate", "task", "--orders", "-1"], 2, "-1"),
    (
        "plan: a million quarries",
        ["plan", "generate", "task", "--quarries", "1000000"],
        1,
        "quarries",
    ),
    (
        "plan: a million boulders",
        ["plan", "generate", "corridor", "--boulders", "1000000"],
        1,
        "boulders",
    ),
    (
        "plan: unwritable output",
        ["plan", "generate", "task", "--out", "/proc/no/such/dir/x.toml"],
        1,
        "cannot write",
    ),
]


def _fill(argument: str, files: dict[str, str]) -> str:
    for name, path in files.items():
        argument = argument.replace("{" + name + "}", path)
    return argument


ERROR_LINE = re.compile(r"^atlantis[\w -]*: error: ", re.MULTILINE)


def run(arguments: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    status = main(arguments)
    return status, capsys.readouterr().err


@pytest.mark.parametrize(
    ("name", "arguments", "status", "fragment"), VARIANTS, ids=[v[0] for v in VARIANTS]
)
def test_each_command_line_fails_with_one_clear_error(
    name: str,
    arguments: list[str],
    status: int,
    fragment: str,
    files: dict[str, str],
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = [_fill(a, files) for a in arguments]
    got, err = run(argv, capsys)
    assert got == status, err
    assert ERROR_LINE.search(err), err
    assert "Traceback" not in err and "internal error" not in err, err
    assert fragment in err, err


WORDS = [
    "alfa",
    "check",
    "run",
    "sim",
    "plan",
    "task",
    "corridor",
    "generate",
    "--until",
    "--seed",
    "--start",
    "--time-limit",
    "--dt",
    "--trace",
    "-q",
    "--json",
    "--facts",
    "nan",
    "-1",
    "0",
    "1e308",
    "office_floor",
    "toto",
    "wander",
    "/dev/zero",
    "/no/file",
    "",
]


@MUTATION_SETTINGS
@given(st.lists(st.sampled_from(WORDS), min_size=1, max_size=7))
def test_random_command_lines_never_raise(arguments: list[str]) -> None:
    # Only commands that finish at once: a well-formed simulation or plan is not the point here.
    if "sim" in arguments and "run" in arguments and "--until" in arguments:
        return
    if "plan" in arguments and ("task" in arguments or "corridor" in arguments):
        arguments = [a for a in arguments if a not in ("office_floor", "toto", "wander")]
    status = main(arguments)
    assert status in (0, 1, 2)


def test_an_instance_of_the_other_planner_and_a_bad_figure_path_are_clear_errors(
    capsys: pytest.CaptureFixture[str],
) -> None:
    corridor = INSTANCES / "corridor_detour.toml"
    assert main(["plan", "task", str(corridor), "-q"]) == 1
    err = capsys.readouterr().err
    assert f"{corridor}:18:1: the instance: unknown key 'start'" in err
    assert main(["plan", "corridor", str(TASK)]) == 1
    assert f"{TASK}:2: unknown key 'home'" in capsys.readouterr().err
    status = main(["plan", "task", str(TASK), "-q", "--plot", "/proc/no/such/dir/x.png"])
    err = capsys.readouterr().err
    assert status == 1 and "cannot write the figure" in err and "internal error" not in err
    assert main(["plan", "task", str(TASK), "-q", "--encoding", str(TASK)]) == 1
    assert f"{TASK}:1:1" in capsys.readouterr().err  # a TOML file given as an encoding
