"""The shipped robots, worlds, schemas and planners are part of the package (or where
ATLANTIS_DATA says), so a mission or a planner runs from any folder."""

import subprocess
import sys
from pathlib import Path

import pytest

import atlantis
from atlantis import resources
from atlantis.errors import AtlantisError

CHECKOUT = Path(__file__).resolve().parent.parent


def test_the_package_holds_the_data(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("ATLANTIS_DATA", raising=False)
    monkeypatch.chdir(tmp_path)
    root = resources.data_root()
    assert root.is_relative_to(Path(atlantis.__file__).resolve().parent)
    assert (root / "robots" / "toto" / "robot.toml").is_file()
    assert (root / "sim" / "worlds" / "office_floor.toml").is_file()
    assert (root / "schemas").is_dir()
    assert (root / "planners" / "asp" / "task.lp").is_file()


def test_the_checkout_folders_are_the_package_data() -> None:
    # The top-level folders of the layout point into the package, so nothing is kept twice.
    data = CHECKOUT / "atlantis_py" / "atlantis" / "data"
    for name in ("robots", "sim", "schemas", "planners"):
        assert (CHECKOUT / name).is_symlink()
        assert (CHECKOUT / name).resolve() == (data / name).resolve()


def test_atlantis_data_wins(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ATLANTIS_DATA", str(tmp_path))
    assert resources.data_root() == tmp_path.resolve()


def test_no_data_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("ATLANTIS_DATA", raising=False)
    monkeypatch.setattr(resources, "_PACKAGED", tmp_path / "nowhere")
    with pytest.raises(AtlantisError, match="ATLANTIS_DATA"):
        resources.data_root()


def test_a_planner_runs_from_any_folder(tmp_path: Path) -> None:
    instance = CHECKOUT / "planners" / "asp" / "instances" / "task_5_orders.toml"
    done = subprocess.run(
        [sys.executable, "-m", "atlantis", "plan", "task", str(instance), "-q"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "(optimal)" in done.stdout
