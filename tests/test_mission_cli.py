"""``atlantis mission run`` and ``atlantis sweep`` (through :mod:`atlantis.cli_mission`): the
files a run writes, streamed; errors as one line; Ctrl-C; sweeps on both engines."""

from __future__ import annotations

import csv
import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from atlantis.cli_mission import main, parse_seeds
from atlantis.missions import run_mission
from atlantis.missions.sweep import sweep

ROOT = Path(__file__).resolve().parent.parent

SCHEMA = """
(define-primitive tick () (:timeout 1e9))
(define-task once () (:method only (:steps (primitive tick))))
"""


def _forever(tmp_path: Path, cycle: float = 0.01) -> Path:
    (tmp_path / "t.schema").write_text(SCHEMA)
    f = tmp_path / "forever.toml"
    f.write_text(
        f'[mission]\nname = "forever"\nrobot = "toto"\nschemas = ["t.schema"]\ncycle = {cycle}\n'
        '[[primitive]]\nname = "tick"\noutcomes = [{ after = 1e9 }]\n[[task]]\nname = "once"\n'
    )
    return f


def test_a_run_writes_its_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["mission", "run", "toto/go_forward", "--out", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert (out / "transcript.txt").read_text() == printed
    assert "-Invoking primitive TOTO-GO-FORWARD...completed." in printed
    again = run_mission("toto/go_forward")
    assert (out / "events.jsonl").read_text() == again.jsonl()
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "simulated_seconds",
        "distance_m",
        "tasks_done",
        "tasks_failed",
        "failures",
        "collisions",
        "undetected_collisions",
        "fuel_outages",
        "photographs",
        "planner_calls",
        "speed",
        "wall_seconds",
        "layer_seconds",
    ):
        assert key in metrics
    assert metrics["tasks_done"] == 1 and metrics["stopped_by"] == "done"
    assert (out / "run.png").read_bytes()[:4] == b"\x89PNG"


def test_the_default_folder_names_the_mission_and_seed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["mission", "run", "toto/door_jamb", "--seed", "4", "--no-cycles"]) == 0
    capsys.readouterr()
    folder = tmp_path / "runs" / "toto-door-jamb-seed4"
    assert (folder / "transcript.txt").is_file() and (folder / "metrics.json").is_file()
    assert not (folder / "run.png").exists()  # scripted: no world to draw


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["toto/nope"], "toto/nope: no such file, and no shipped mission of that name"),
        (["missing.toml"], "missing.toml: no such file"),
        (["toto/door_jamb", "--out", "/proc/version/x"], "cannot write /proc/version/x"),
        (["toto/door_jamb", "--jsonl", "/proc/version/e.jsonl"], "cannot write /proc/version"),
        (["/dev/zero"], "/dev/zero: larger than"),
    ],
)
def test_errors_are_one_line(
    tmp_path: Path, argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["mission", "run", *argv]
    if "--out" not in argv:
        args += ["--out", str(tmp_path / "o")]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("atlantis: error: ") and words in err[0]


def test_usage_errors_are_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["mission", "run", "x.toml", "--seed", "-1"]) == 2
    assert main(["sweep", "x.toml", "--seeds", "5-1"]) == 2
    assert "expected" in capsys.readouterr().err


def test_a_mission_that_fails_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "t.schema").write_text(SCHEMA)
    f = tmp_path / "m.toml"
    f.write_text(
        '[mission]\nrobot = "toto"\nschemas = ["t.schema"]\n'
        '[[primitive]]\nname = "tick"\noutcomes = [{ result = "failed", reason = "jammed" }]\n'
        '[[task]]\nname = "once"\n'
    )
    assert main(["mission", "run", str(f), "--out", str(tmp_path / "o")]) == 1
    assert "*** Task ONCE FAILED" in capsys.readouterr().out
    failures = json.loads((tmp_path / "o" / "metrics.json").read_text())["failures"]
    assert failures == [
        {"time": 1.0, "what": "primitive tick", "reason": "jammed", "layer": "control"}
    ]


@pytest.mark.parametrize(
    ("stop", "ctrl_c"),
    [
        (signal.SIGINT, signal.SIG_DFL),
        (signal.SIGTERM, signal.SIG_DFL),
        # A background job of a shell without job control starts with Ctrl-C ignored; a
        # kill must still stop the run at a cycle's end.
        (signal.SIGTERM, signal.SIG_IGN),
    ],
    ids=["ctrl-c", "kill", "kill-with-ctrl-c-ignored"],
)
def test_ctrl_c_keeps_everything_up_to_it_and_exits_130(
    tmp_path: Path, stop: int, ctrl_c: signal.Handlers
) -> None:
    mission = _forever(tmp_path)
    out = tmp_path / "o"
    screen = (tmp_path / "stdout.txt").open("w")  # a file, not a pipe nobody reads yet
    child = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "atlantis.cli_mission",
            "mission",
            "run",
            str(mission),
            "--out",
            str(out),
            "--jsonl",
            str(tmp_path / "e.jsonl"),
        ],
        stdout=screen,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C as the case says, however the suite was started: a shell's background job
        # (`./scripts/test &`) starts with SIGINT ignored, and the child would inherit it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, ctrl_c),
    )
    events = out / "events.jsonl"
    for _ in range(600):  # until the run has streamed a few hundred cycles
        if events.exists() and events.stat().st_size > 200_000:
            break
        time.sleep(0.05)
    child.send_signal(stop)
    _, stderr = child.communicate(timeout=60)
    screen.close()
    stdout = (tmp_path / "stdout.txt").read_text()
    assert child.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted at t = " in stderr
    lines = [json.loads(line) for line in events.read_text().splitlines()]
    cycles = [e["cycle"] for e in lines if e["event"] == "cycle"]
    assert len(cycles) > 100 and cycles == list(range(1, len(cycles) + 1))
    assert lines[-1]["event"] == "mission-end" and lines[-1]["stopped_by"] == "interrupted"
    assert (tmp_path / "e.jsonl").read_text() == events.read_text()
    text = (out / "transcript.txt").read_text()
    assert text == stdout and text.count("Beginning cycle") == len(cycles)
    assert json.loads((out / "metrics.json").read_text())["stopped_by"] == "interrupted"


def test_seed_lists() -> None:
    assert parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    assert parse_seeds("5") == [5]


def test_a_local_sweep_writes_a_row_and_a_folder_a_seed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    argv = ["sweep", "toto/door_jamb", "--seeds", "1-3", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "3 of 3 runs succeeded" in table
    with (out / "summary.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [r["seed"] for r in rows] == ["1", "2", "3"]
    assert all(r["succeeded"] == "True" and r["error"] == "" for r in rows)
    for seed in (1, 2, 3):
        assert (out / f"seed{seed}" / "events.jsonl").is_file()


CRASH = """
import os

def boom(context):
    os._exit(3)  # the worker dies, as a segfault in a native library would take it
"""


def test_a_run_that_kills_its_worker_is_a_row_not_a_lost_sweep(tmp_path: Path) -> None:
    (tmp_path / "crash.py").write_text(CRASH)
    (tmp_path / "t.schema").write_text(SCHEMA)
    f = tmp_path / "m.toml"
    f.write_text(
        '[mission]\nrobot = "toto"\nschemas = ["t.schema"]\n'
        '[deliberative]\n[[deliberative.process]]\nname = "x"\nbuilder = "crash.py:boom"\n'
        '[[task]]\nname = "once"\n'
    )
    rows = sweep(f, [1, 2], tmp_path / "s", workers=2, plot=False)
    assert [r.seed for r in rows] == [1, 2]
    assert all(r.stopped_by == "crashed" and "BrokenProcessPool" in r.error for r in rows)
    assert len((tmp_path / "s" / "summary.csv").read_text().splitlines()) == 3


def test_a_run_that_cannot_be_built_is_a_row_with_its_error(tmp_path: Path) -> None:
    (tmp_path / "t.schema").write_text(SCHEMA)
    f = tmp_path / "m.toml"
    f.write_text('[mission]\nrobot = "toto"\nschemas = ["t.schema"]\n[[task]]\nname = "nope"\n')
    [row] = sweep(f, [1], tmp_path / "s", workers=1, plot=False)
    assert not row.succeeded and "names no task schema" in row.error


def test_a_dask_sweep_gives_the_same_rows(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    local = sweep("toto/door_jamb", [1, 2], tmp_path / "a", workers=1, plot=False)
    dask = sweep(
        "toto/door_jamb",
        [1, 2],
        tmp_path / "b",
        workers=2,
        engine="dask",
        processes=False,
        plot=False,
    )
    strip = lambda r: (r.seed, r.succeeded, r.stopped_by, r.simulated_seconds, r.tasks_done)  # noqa: E731
    assert [strip(r) for r in dask] == [strip(r) for r in local]
    for seed in (1, 2):
        a = (tmp_path / "a" / f"seed{seed}" / "events.jsonl").read_text()
        assert (tmp_path / "b" / f"seed{seed}" / "events.jsonl").read_text() == a


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "kill"])
def test_ctrl_c_during_a_sweep_keeps_the_rows_and_exits_130(tmp_path: Path, stop: int) -> None:
    mission = _forever(tmp_path)
    out = tmp_path / "s"
    child = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "atlantis.cli_mission",
            "sweep",
            str(mission),
            "--seeds",
            "1-2",
            "--workers",
            "2",
            "--out",
            str(out),
            "--no-plot",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # as above
    )
    first = out / "seed1" / "events.jsonl"
    for _ in range(1200):  # until the first run is well under way
        if first.exists() and first.stat().st_size > 50_000:
            break
        time.sleep(0.05)
    child.send_signal(stop)
    _, stderr = child.communicate(timeout=120)
    assert child.returncode == 130, stderr
    assert "Traceback" not in stderr and "sweep interrupted" in stderr
    with (out / "summary.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [(r["seed"], r["stopped_by"]) for r in rows] == [
        ("1", "interrupted"),
        ("2", "interrupted"),
    ]
    assert first.read_text().count('"event": "cycle"') > 100

    # Its workers stopped with it: the runs they held write nothing more.
    def sizes() -> list[int]:
        return [f.stat().st_size for f in sorted(out.glob("seed*/events.jsonl"))]

    written = sizes()
    time.sleep(1.0)
    assert sizes() == written


def test_the_progress_bar_shows_on_a_terminal_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["mission", "run", "toto/door_jamb", "--out", str(tmp_path / "a")]) == 0
    assert capsys.readouterr().err.splitlines() == [
        f"atlantis: toto-door-jamb: done; wrote {tmp_path / 'a'}"
    ]

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    screen = Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    assert main(["mission", "run", "toto/door_jamb", "--out", str(tmp_path / "b")]) == 0
    assert "toto-door-jamb" in screen.getvalue() and "t = " in screen.getvalue()


def test_a_sweep_on_the_other_back_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s"
    argv = ["sweep", "toto/door_jamb", "--seeds", "1", "--backend", "simulator", "--out", str(out)]
    main([*argv, "--no-plot", "-q"])
    capsys.readouterr()
    with (out / "summary.csv").open() as stream:
        [row] = list(csv.DictReader(stream))
    assert row["distance_m"] != ""  # it drove: the simulator, not the script
