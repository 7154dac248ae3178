"""The wheel: built with ``pip wheel .`` (reusing the Rust build in core_rs/target), installed
into a fresh virtual environment (the session's ``wheel_env``, see ``tests/wheel_env.py``), it
runs a mission and a sweep from an empty folder outside the checkout, with the robots, worlds
and schemas it carries. It runs in the normal suite; it is skipped only when the build tools
(maturin, cargo) are not installed at all."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from wheel_env import run_in


def test_the_installed_package_is_the_wheel(wheel_env: Path, tmp_path: Path) -> None:
    code = (
        "import atlantis, atlantis.resources as r; print(atlantis.__file__); print(r.data_root())"
    )
    done = run_in(wheel_env, tmp_path, "python", "-c", code)
    assert done.returncode == 0, done.stderr
    package, data = done.stdout.splitlines()
    assert package.startswith(str(wheel_env)) and data.startswith(str(wheel_env))


def test_a_mission_runs_from_an_empty_folder(wheel_env: Path, tmp_path: Path) -> None:
    done = run_in(wheel_env, tmp_path, "atlantis", "mission", "run", "toto/follow_wall", "-q")
    assert done.returncode == 0, done.stderr
    assert "-Invoking primitive TOTO-FOLLOW-WALL...completed." in done.stdout
    run = tmp_path / "runs" / "toto-follow-wall-seed1"
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["succeeded"] and metrics["distance_m"] > 2.0
    assert (run / "transcript.txt").read_text() == done.stdout
    assert (run / "run.png").stat().st_size > 10_000


def test_a_sweep_runs_from_an_empty_folder(wheel_env: Path, tmp_path: Path) -> None:
    done = run_in(
        wheel_env,
        tmp_path,
        "atlantis",
        "sweep",
        "toto/go_forward",
        "--seeds",
        "1-2",
        "--workers",
        "2",
        "-q",
    )
    assert done.returncode == 0, done.stderr
    assert "2 of 2 runs succeeded" in done.stdout
    folder = tmp_path / "runs" / "toto-go-forward-sweep"
    with (folder / "summary.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [r["seed"] for r in rows] == ["1", "2"] and all(r["succeeded"] == "True" for r in rows)
    assert (folder / "seed2" / "run.png").is_file()
