"""The wheel: built with ``pip wheel .`` (reusing the Rust build in core_rs/target), installed
into a fresh virtual environment, it runs a mission and a sweep from an empty folder outside
the checkout, with the robots, worlds and schemas it carries.

It runs in the normal suite; it is skipped only when the build tools (maturin, cargo) are
not installed at all.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _tools_missing() -> str | None:
    if importlib.util.find_spec("maturin") is None and shutil.which("maturin") is None:
        return "maturin is not installed"
    if shutil.which("cargo") is None:
        return "cargo is not installed"
    return None


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    missing = _tools_missing()
    if missing:
        pytest.skip(missing)
    where = tmp_path_factory.mktemp("wheel")
    build = [
        sys.executable,
        "-m",
        "pip",
        "wheel",
        str(ROOT),
        "--no-deps",
        "--no-build-isolation",
        "-q",
        "-w",
        str(where / "dist"),
    ]
    if shutil.which("flock"):
        # The lock scripts/dev-build takes: one Rust build at a time on the shared target.
        build = ["flock", "/tmp/atlantis-dev-build.lock", *build]
    done = subprocess.run(build, capture_output=True, text=True, timeout=3600)
    assert done.returncode == 0, done.stderr[-3000:]
    [wheel] = (where / "dist").glob("*.whl")
    env = where / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(env)], check=True)
    python = env / "bin" / "python"
    done = subprocess.run(
        [
            str(python),
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            "--force-reinstall",
            str(wheel),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return env


def _run(env: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if k not in ("ATLANTIS_DATA", "PYTHONPATH")}
    return subprocess.run(
        [str(env / "bin" / "python"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=clean,
        timeout=900,
    )


def test_the_installed_package_is_the_wheel(venv: Path, tmp_path: Path) -> None:
    done = _run(
        venv,
        tmp_path,
        "-c",
        "import atlantis, atlantis.resources as r; print(atlantis.__file__); print(r.data_root())",
    )
    assert done.returncode == 0, done.stderr
    package, data = done.stdout.splitlines()
    assert package.startswith(str(venv)) and data.startswith(str(venv))


def test_a_mission_runs_from_an_empty_folder(venv: Path, tmp_path: Path) -> None:
    done = _run(
        venv,
        tmp_path,
        "-m",
        "atlantis.cli_mission",
        "mission",
        "run",
        "toto/follow_wall",
        "--out",
        "run",
        "-q",
    )
    assert done.returncode == 0, done.stderr
    assert "-Invoking primitive TOTO-FOLLOW-WALL...completed." in done.stdout
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["succeeded"] and metrics["distance_m"] > 2.0
    assert (tmp_path / "run" / "run.png").stat().st_size > 10_000


def test_a_sweep_runs_from_an_empty_folder(venv: Path, tmp_path: Path) -> None:
    done = _run(
        venv,
        tmp_path,
        "-m",
        "atlantis.cli_mission",
        "sweep",
        "toto/door_jamb",
        "--seeds",
        "1-2",
        "--workers",
        "2",
        "--out",
        "sweep",
        "-q",
    )
    assert done.returncode == 0, done.stderr
    with (tmp_path / "sweep" / "summary.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [r["seed"] for r in rows] == ["1", "2"] and all(r["succeeded"] == "True" for r in rows)
