"""A wheel of this checkout installed in a fresh virtual environment, for the tests that check
what a user gets from ``pip install``: built once a test session with ``pip wheel`` (reusing the
Rust build in core_rs/target) and run from folders outside the checkout."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def tools_missing() -> str | None:
    """Why a wheel cannot be built here, or None."""
    # `pip wheel --no-build-isolation` imports maturin into this interpreter (scripts/test
    # installs it with the test tools).
    if importlib.util.find_spec("maturin") is None:
        return "maturin is not installed in this interpreter"
    if shutil.which("cargo") is None:
        return "cargo is not installed"
    return None


def build_wheel_env(where: Path) -> Path:
    """Build the wheel into ``where/dist`` and install it into the venv ``where/venv``."""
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
    # The dependencies come from the running interpreter's site-packages; the package itself
    # only from the wheel (the venv's own site-packages come first on its path).
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(env)], check=True)
    install = [str(env / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps"]
    done = subprocess.run(
        [*install, "--no-index", "--force-reinstall", str(wheel)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return env


def run_in(
    env: Path, cwd: Path, *args: str, timeout: float = 900
) -> subprocess.CompletedProcess[str]:
    """Run the venv's ``args[0]`` (``python``, ``atlantis``) in ``cwd``, without ATLANTIS_DATA or
    PYTHONPATH pointing back into the checkout."""
    clean = {k: v for k, v in os.environ.items() if k not in ("ATLANTIS_DATA", "PYTHONPATH")}
    clean["PATH"] = f"{env / 'bin'}{os.pathsep}{clean.get('PATH', '')}"
    return subprocess.run(
        [str(env / "bin" / args[0]), *args[1:]],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=clean,
        timeout=timeout,
    )


@pytest.fixture(scope="session")
def wheel_env(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The venv with this checkout's wheel installed (skipped only without the build tools)."""
    missing = tools_missing()
    if missing:
        pytest.skip(missing)
    return build_wheel_env(tmp_path_factory.mktemp("wheel"))
