"""`atlantis data`, `--version`, shipped names on the command line and the one error format."""

from __future__ import annotations

from pathlib import Path

import pytest

import atlantis
from atlantis import resources
from atlantis.cli import main


@pytest.fixture
def empty_folder(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ATLANTIS_DATA", raising=False)
    return tmp_path


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"atlantis {atlantis.__version__}\n"


def test_data_list_shows_every_kind(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "list"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"data folder: {resources.data_root()}\n")
    for kind in resources.KINDS.values():
        assert f"\n{kind.what} (" in out
    assert any(
        line.split() == ["toto/follow_wall", "robots/toto/missions/follow_wall.toml"]
        for line in out.splitlines()
    )


def test_data_list_names_of_one_kind(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "list", "world", "--names"]) == 0
    names = capsys.readouterr().out.split()
    assert names == sorted(names) and "office_floor" in names and "arroyo" in names


def test_data_path(empty_folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "path", "toto/follow_wall"]) == 0
    shown = Path(capsys.readouterr().out.strip())
    assert shown == resources.data_root() / "robots" / "toto" / "missions" / "follow_wall.toml"
    assert main(["data", "path"]) == 0
    assert Path(capsys.readouterr().out.strip()) == resources.data_root()
    assert main(["data", "path", "task_5_orders", "--kind", "instance"]) == 0
    assert capsys.readouterr().out.strip().endswith("task_5_orders.toml")


def test_data_path_of_nothing_is_one_error_line(
    empty_folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["data", "path", "no_such_thing"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("atlantis: error: no_such_thing: ")
    assert main(["data", "path", "ofice_floor", "--kind", "world"]) == 1
    assert "did you mean office_floor" in capsys.readouterr().err


def test_sim_run_takes_shipped_names(
    empty_folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = empty_folder / "out"
    argv = ["sim", "run", "office_floor", "toto", "wander", "--until", "2", "--out", str(out)]
    assert main([*argv, "--no-plot"]) == 0
    assert "office-floor: toto under wander.alfa" in capsys.readouterr().out
    assert (out / "trajectory.csv").is_file()


def test_alfa_commands_take_shipped_names(
    empty_folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["alfa", "check", "child_chaser"]) == 0
    assert "child_chaser.alfa: ok" in capsys.readouterr().out
    argv = ["alfa", "run", "child_chaser", "--trace", "child_chaser_trace.csv", "--dt", "0.1"]
    assert main(argv) == 0
    assert capsys.readouterr().out.startswith("time,")
    assert main(["alfa", "format", "toto/wander"]) == 0
    assert "define-module" in capsys.readouterr().out


def test_an_unknown_name_is_one_error_line(
    empty_folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", "run", "office_flor", "toto", "wander", "--until", "1"]) == 1
    err = capsys.readouterr().err
    assert err == (
        "atlantis: error: office_flor: no such file, and no shipped world of that name; "
        "did you mean office_floor?\n"
    )


def test_a_bug_is_one_error_line_not_a_traceback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def broken(*_args: object, **_kwargs: object) -> None:
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(resources, "catalogue", broken)
    monkeypatch.setattr("atlantis.cli_data.catalogue", broken)
    assert main(["data", "list"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("atlantis: error: internal error (ZeroDivisionError: division by zero)")
    assert "Traceback" not in err and err.count("\n") == 1
