"""``atlantis sim run WORLD ROBOT PROGRAM --until T``: the files it writes, its summary, its
progress line, its exit statuses, and its one-line ``file:line:column: message`` errors."""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from atlantis import cli
from atlantis.cli import main

sim = pytest.importorskip("atlantis.sim")
if not hasattr(sim, "Simulation"):
    pytest.skip("the simulator core is not built", allow_module_level=True)

# A 6 m x 3 m room with a wall across it at x = 4 (from y = 0 to y = 3: no way round).
ROOM = """\
[world]
name = "room"
bounds = [0.0, 0.0, 6.0, 3.0]

[[wall]]
from = [4.0, 0.0]
to = [4.0, 3.0]
thickness = 0.1
"""

# The same room with a home base in its south-west corner.
HOME = """\
[world]
name = "home"
bounds = [0.0, 0.0, 6.0, 3.0]

[home_base]
center = [1.0, 0.8]
radius = 0.5
"""

CART = """\
[robot]
name = "cart"
shape = { circle = 0.2 }
control_rate = 10.0

[drive]
kind = "synchro"
speed = "_speed"
turn_rate = "_turn"
max_speed = 0.5
acceleration = 1.0

[[sensor]]
kind = "compass"
interface = "_compass"
noise_deg = 5.0
"""

# Straight ahead at 0.5 m/s: from x = 1 it reaches the wall at x = 4 in about six seconds.
FORWARD = '(define-channel speed :maximum 0.5 :actuator "_speed")\n'

# Nothing moves.
STILL = '(define-channel speed :maximum 0.0 :actuator "_speed")\n'

# Steers by the noisy compass towards heading 0.3 rad, so the path depends on the seed.
STEER = """\
(define-channel compass :sensor :analog "_compass")
(define-channel speed :maximum 0.3 :actuator "_speed")
(define-channel turn :average :actuator "_turn")
(define-module steer (drive turn (* 2.0 (- 0.3 compass))))
"""


def write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def files(
    tmp_path: Path, world: str = ROOM, robot: str = CART, program: str = FORWARD
) -> list[str]:
    return [
        write(tmp_path, "world.toml", world),
        write(tmp_path, "robot.toml", robot),
        write(tmp_path, "program.alfa", program),
    ]


def trajectory(out: Path) -> list[list[float]]:
    with (out / "trajectory.csv").open(newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ["t", "x", "y", "heading"]
    return [[float(v) for v in row] for row in rows[1:]]


def test_help_text_names_the_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "run", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--until", "--seed", "--out", "--start", "--realtime", "--quiet"):
        assert option in out
    assert "trajectory.csv" in out and "events.jsonl" in out and "run.png" in out


def test_run_writes_the_trajectory_events_and_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    args = [*files(tmp_path), "--until", "10", "--start", "1", "1.5", "0", "--out", str(out)]
    assert main(["sim", "run", *args]) == 0
    rows = trajectory(out)
    assert len(rows) == 101  # t = 0, 0.1, ..., 10
    times = [r[0] for r in rows]
    assert times[0] == 0.0 and math.isclose(times[-1], 10.0)
    assert all(b > a for a, b in itertools.pairwise(times))
    xs = [r[1] for r in rows]
    assert xs[0] == pytest.approx(1.0) and all(b >= a - 1e-6 for a, b in itertools.pairwise(xs))
    # It drove into the wall (front at 4 - 0.05) and stopped there.
    assert xs[-1] == pytest.approx(4.0 - 0.05 - 0.2, abs=0.05)
    assert all(r[2] == pytest.approx(1.5, abs=1e-3) for r in rows)

    lines = (out / "events.jsonl").read_text(encoding="utf-8").splitlines()
    events = [json.loads(line) for line in lines]
    assert events and all(set(e) >= {"time", "kind", "detail", "position"} for e in events)
    assert events[0]["kind"] == "contact"
    assert 4.0 < events[0]["time"] < 10.0
    assert events[0]["position"][0] == pytest.approx(3.95, abs=0.05)

    assert (out / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    summary = capsys.readouterr().out
    assert "simulated time  10.0 s" in summary
    distance = float(re.search(r"distance\s+([0-9.]+) m", summary).group(1))  # type: ignore[union-attr]
    assert distance == pytest.approx(xs[-1] - xs[0], abs=0.01)
    assert re.search(r"contacts\s+1\b", summary)
    assert "contact 1" in summary
    assert re.search(r"wall time\s+[0-9.]+ s, \d+x real time", summary)


def test_same_seed_same_file_different_seed_different_path(tmp_path: Path) -> None:
    paths = files(tmp_path, program=STEER)

    def run(seed: int, name: str) -> bytes:
        out = tmp_path / name
        status = main(
            [
                *("sim", "run", *paths, "--until", "5", "--seed", str(seed), "--out", str(out)),
                *("--start", "1", "1", "0", "--no-plot"),
            ]
        )
        assert status == 0
        return (out / "trajectory.csv").read_bytes()

    first, again, other = run(7, "a"), run(7, "b"), run(8, "c")
    assert first == again
    assert first != other


def test_default_start_is_the_home_base(tmp_path: Path) -> None:
    out = tmp_path / "out"
    paths = files(tmp_path, world=HOME, program=STILL)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(out), "--no-plot"]) == 0
    _, x, y, heading = trajectory(out)[0]
    assert (x, y, heading) == pytest.approx((1.0, 0.8, 0.0))


def test_default_start_without_a_home_base_is_the_middle(tmp_path: Path) -> None:
    out = tmp_path / "out"
    world = '[world]\nname = "open"\nbounds = [-2.0, 1.0, 4.0, 3.0]\n'
    paths = files(tmp_path, world=world, program=STILL)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(out), "--no-plot"]) == 0
    assert trajectory(out)[0][1:] == pytest.approx([1.0, 2.0, 0.0])


def test_start_heading_is_in_degrees(tmp_path: Path) -> None:
    out = tmp_path / "out"
    paths = files(tmp_path, world=HOME)
    args = ["--until", "2", "--start", "3", "0.6", "90", "--out", str(out), "--no-plot"]
    assert main(["sim", "run", *paths, *args]) == 0
    rows = trajectory(out)
    assert rows[0][3] == pytest.approx(math.pi / 2, abs=1e-6)
    assert rows[-1][2] > 1.0 and rows[-1][1] == pytest.approx(3.0, abs=1e-3)  # it went north


def test_no_plot_removes_an_old_figure(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.png").write_bytes(b"an earlier run's figure")
    paths = files(tmp_path)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(out), "--no-plot"]) == 0
    assert not (out / "run.png").exists()
    assert (out / "trajectory.csv").is_file() and (out / "events.jsonl").is_file()


def test_default_out_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    paths = files(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["sim", "run", *paths, "--until", "1", "--seed", "3", "--no-plot"]) == 0
    assert (tmp_path / "runs" / "world-cart-program-seed3" / "trajectory.csv").is_file()


def test_log_period(tmp_path: Path) -> None:
    out = tmp_path / "out"
    paths = files(tmp_path)
    args = ["--until", "3", "--log-period", "0.5", "--out", str(out), "--no-plot"]
    assert main(["sim", "run", *paths, *args]) == 0
    assert [r[0] for r in trajectory(out)] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0])


# --------------------------------------------------------------------------- progress


def test_progress_line_for_long_runs_and_quiet(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # Make every run "long", and report every chunk.
    monkeypatch.setattr(cli, "PROGRESS_AFTER", 0.0)
    monkeypatch.setattr(cli, "PROGRESS_PLAIN_EVERY", 0.0)
    paths = files(tmp_path)
    args = ["--until", "20", "--out", str(tmp_path / "out"), "--no-plot"]
    assert main(["sim", "run", *paths, *args]) == 0
    err = capsys.readouterr().err
    assert re.search(r"\d+%\s+t = [0-9.]+ / 20 s\s+\d+x real time", err)
    assert main(["sim", "run", *paths, *args, "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_no_progress_line_for_short_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paths = files(tmp_path)
    assert main(["sim", "run", *paths, "--until", "5", "--out", str(tmp_path / "o")]) == 0
    assert capsys.readouterr().err == ""


def test_realtime_paces_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    paths = files(tmp_path)
    args = ["--until", "0.5", "--realtime", "--out", str(tmp_path / "o"), "--no-plot"]
    begin = time.perf_counter()
    assert main(["sim", "run", *paths, *args]) == 0
    assert time.perf_counter() - begin >= 0.4
    assert re.search(r"\b1x real time", capsys.readouterr().out)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to oneself")
def test_ctrl_c_writes_what_was_simulated(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    paths = files(tmp_path)
    timer = threading.Timer(0.6, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        status = main(["sim", "run", *paths, "--until", "5", "--realtime", "--out", str(out)])
    finally:
        timer.cancel()
    assert status == 130  # as a shell reports a process ended by SIGINT
    last = trajectory(out)[-1][0]
    assert 0.3 < last < 4.0
    captured = capsys.readouterr()
    assert "(interrupted)" in captured.out and "interrupted" in captured.err


# --------------------------------------------------------------------------- errors


def one_error_line(text: str) -> str:
    """The message of the one ``atlantis: error:`` line every failed command ends with."""
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    assert lines[0].startswith("atlantis: error: "), text
    return lines[0].removeprefix("atlantis: error: ")


def test_bad_world_names_file_and_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = ROOM + "colour = 3\n"  # line 9, inside [[wall]]
    paths = files(tmp_path, world=world)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(tmp_path / "o")]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert re.fullmatch(re.escape(paths[0]) + r":9:\d+: unknown field `colour`.*", line)
    assert not (tmp_path / "o").exists()


def test_polygon_with_two_points(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = ROOM + "\n[[polygon]]\npoints = [[1.0, 1.0], [2.0, 2.0]]\n"  # lines 10-11
    paths = files(tmp_path, world=world)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(tmp_path / "o")]) == 1
    line = one_error_line(capsys.readouterr().err)
    match = re.fullmatch(re.escape(paths[0]) + r":(\d+):(\d+): (.*)", line)
    assert match is not None
    assert int(match.group(1)) in (10, 11)
    assert "3 points" in match.group(3)


def test_bad_robot_names_file_and_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = CART.replace("max_speed = 0.5", "max_speed = 0.5\nwheels = 3")  # line 11
    paths = files(tmp_path, robot=robot)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(tmp_path / "o")]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert re.fullmatch(re.escape(paths[1]) + r":11:\d+: unknown field `wheels`.*", line)


def test_bad_sensor_field_names_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = CART + "range = 3.0\n"  # line 17, inside the [[sensor]] of line 13
    paths = files(tmp_path, robot=robot)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(tmp_path / "o")]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert re.fullmatch(re.escape(paths[1]) + r":17:\d+: unknown field `range`.*", line)


def test_bad_program_names_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = FORWARD + "(define-module m\n  (drive nothing 1.0))\n"
    paths = files(tmp_path, program=program)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(tmp_path / "o")]) == 1
    head, source, caret, last = capsys.readouterr().err.splitlines()
    assert re.fullmatch(re.escape(paths[2]) + r":3:\d+: error\[\w+\]: .*nothing.*", head)
    assert source.endswith("| " + program.splitlines()[2]) and caret.endswith("^")
    assert last == f"atlantis: error: 1 error in {paths[2]}"


def test_program_that_does_not_fit_the_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = '(define-channel range :sensor :analog "_range")\n' + FORWARD
    paths = files(tmp_path, program=program)
    assert main(["sim", "run", *paths, "--until", "1", "--out", str(tmp_path / "o")]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert '"_range"' in line


def test_actuator_the_robot_does_not_read_is_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = FORWARD + '(define-channel lamp :maximum 1.0 :actuator "_lamp")\n'
    paths = files(tmp_path, program=program)
    args = ["--until", "1", "--out", str(tmp_path / "o"), "--no-plot"]
    assert main(["sim", "run", *paths, *args]) == 0
    err = capsys.readouterr().err
    assert "WARNING" in err and "_lamp" in err


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world, _, program = files(tmp_path)
    missing = str(tmp_path / "nope.toml")
    assert main(["sim", "run", world, missing, program, "--until", "1"]) == 1
    assert one_error_line(capsys.readouterr().err) == f"{missing}: no such file"


def test_start_outside_the_world(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    paths = files(tmp_path)
    args = ["--until", "1", "--start", "7", "1", "0", "--out", str(tmp_path / "o")]
    assert main(["sim", "run", *paths, *args]) == 1
    assert "outside the bounds" in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra",
    [
        [],  # no --until
        ["--until", "0"],
        ["--until", "nan"],
        ["--until", "1", "--seed", "-1"],
        ["--until", "1", "--seed", "1.5"],
        ["--until", "1", "--start", "1", "1"],
        ["--until", "1", "--start", "1", "1", "inf"],
        ["--until", "1", "--physics-rate", "0"],
    ],
)
def test_usage_errors(tmp_path: Path, extra: list[str]) -> None:
    assert main(["sim", "run", *files(tmp_path), *extra]) == 2


def test_usage_error_without_files() -> None:
    assert main(["sim", "run", "--until", "1"]) == 2
    assert main(["sim"]) == 2


def test_the_installed_command(tmp_path: Path) -> None:
    out = tmp_path / "out"
    command = [sys.executable, "-m", "atlantis", "sim", "run", *files(tmp_path)]
    command += ["--until", "2", "--out", str(out), "--no-plot"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert "simulated time" in done.stdout
    assert len(trajectory(out)) == 21
