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
        [sys.executable, "-m", "atlantis", "plan", "task", str(instance), "-q", "--proof-nodes=0"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    # The encoding and the shipped data were found: a plan, within the trip model's proof.
    assert done.stdout.startswith("plan: 11 of 15 rocks delivered")
    assert "(optimal within the trip model" in done.stdout and "next: go to " in done.stdout


@pytest.mark.parametrize(
    ("kind", "name", "relative"),
    [
        ("mission", "toto/follow_wall", "robots/toto/missions/follow_wall.toml"),
        ("mission", "follow_wall", "robots/toto/missions/follow_wall.toml"),
        ("mission", "toto/follow_wall.toml", "robots/toto/missions/follow_wall.toml"),
        ("world", "office_floor", "sim/worlds/office_floor.toml"),
        ("robot", "toto", "robots/toto/robot.toml"),
        ("program", "toto/wander", "robots/toto/alfa/wander.alfa"),
        ("program", "child_chaser", "examples/child_chaser.alfa"),
        ("instance", "task_5_orders", "planners/asp/instances/task_5_orders.toml"),
        ("encoding", "task", "planners/asp/task.lp"),
        ("example", "child_chaser_trace", "examples/child_chaser_trace.csv"),
        ("example", "child_chaser.alfa", "examples/child_chaser.alfa"),
    ],
)
def test_shipped_names_resolve_from_any_folder(
    kind: str, name: str, relative: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    assert resources.resolve(kind, name) == resources.data_root() / relative


def test_a_program_is_looked_up_beside_its_robot_first(tmp_path: Path) -> None:
    robot = tmp_path / "mybot"
    (robot / "alfa").mkdir(parents=True)
    (robot / "robot.toml").write_text("", encoding="utf-8")
    mine = robot / "alfa" / "wander.alfa"
    mine.write_text("", encoding="utf-8")
    assert resources.resolve("robot", robot) == robot / "robot.toml"
    assert resources.resolve("program", "wander", robot=robot / "robot.toml") == mine
    shipped = resources.resolve("program", "wander", robot=resources.resolve("robot", "toto"))
    assert shipped == resources.data_root() / "robots" / "toto" / "alfa" / "wander.alfa"


def test_a_path_wins_over_a_shipped_name(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "office_floor").write_text("mine", encoding="utf-8")
    assert resources.resolve("world", "office_floor") == Path("office_floor")


def test_an_unknown_name_suggests_near_ones() -> None:
    with pytest.raises(resources.NotFoundError, match="did you mean office_floor"):
        resources.resolve("world", "ofice_floor")
    with pytest.raises(resources.NotFoundError, match="atlantis data list mission"):
        resources.resolve("mission", "toto/nothing_like_it")
    with pytest.raises(AtlantisError, match="expected one of mission, world"):
        resources.resolve("planet", "mars")


def test_the_catalogue_lists_every_kind() -> None:
    shipped = resources.catalogue()
    assert list(shipped) == list(resources.KINDS)
    assert ("toto/follow_wall", resources.resolve("mission", "toto/follow_wall")) in shipped[
        "mission"
    ]
    for entries in shipped.values():
        for name, path in entries:
            assert path.is_file(), name
    assert [n for n, _ in resources.catalogue("world")["world"]] == sorted(
        n for n, _ in shipped["world"]
    )
