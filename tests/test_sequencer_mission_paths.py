"""A mission's paths and heading (issue 15): ``program``, ``schemas``, ``add_schemas`` and
``script`` are looked for relative to the mission file first and in the shipped data second; a
missing one is an error at its line; ``start``'s heading is in degrees."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from atlantis.missions import Mission, run_mission
from atlantis.missions.build import assemble
from atlantis.missions.errors import MissionFileError
from atlantis.resources import data_root

SCHEMA = (
    "(define-primitive mine () (:timeout 5.0))\n"
    "(define-task own () (:method m (:steps (primitive mine))))\n"
)

GO_TO = '[[task]]\nname = "toto-go-to"\nargs = [1]\n'


def _write(tmp_path: Path, body: str) -> Path:
    f = tmp_path / "m.toml"
    f.write_text(body)
    return f


def test_add_schemas_adds_to_the_robots_shipped_ones(tmp_path: Path) -> None:
    (tmp_path / "extra").mkdir()
    (tmp_path / "extra" / "own.schema").write_text(SCHEMA)
    f = _write(
        tmp_path,
        '[mission]\nrobot = "toto"\nadd_schemas = ["extra"]\n[[task]]\nname = "own"\n',
    )
    library = assemble(Mission.from_file(f)).sequencer.library
    assert "own" in library.tasks  # the mission's
    assert "toto-count-doors" in library.tasks  # and the robot's, still there
    run = run_mission(f)
    assert run.succeeded


def test_schemas_replace_the_shipped_ones_and_fall_back_to_the_shipped_data(
    tmp_path: Path,
) -> None:
    (tmp_path / "own.schema").write_text(SCHEMA)
    f = _write(tmp_path, '[mission]\nrobot = "toto"\nschemas = ["."]\n[[task]]\nname = "own"\n')
    library = assemble(Mission.from_file(f)).sequencer.library
    assert set(library.tasks) == {"own"}
    # "schemas" names no folder beside this mission: the robot's shipped robots/toto/schemas
    g = _write(
        tmp_path,
        '[mission]\nrobot = "toto"\nschemas = ["schemas"]\n' + GO_TO,
    )
    (tmp_path / "own.schema").unlink()
    library = assemble(Mission.from_file(g)).sequencer.library
    assert "toto-count-doors" in library.tasks


def test_a_local_file_comes_before_a_shipped_one_of_the_same_name(tmp_path: Path) -> None:
    shipped = data_root() / "robots" / "toto" / "alfa" / "wall_follow.alfa"
    assert shipped.is_file()
    # A local program of the shipped one's name that does not compile: being refused proves
    # it was the one read.
    (tmp_path / "wall_follow.alfa").write_text("(this is not ALFA\n")
    f = _write(
        tmp_path,
        '[mission]\nrobot = "toto"\nworld = "office_floor"\nprogram = "wall_follow.alfa"\n'
        'backend = "simulator"\n[[task]]\nname = "toto-follow-wall"\n',
    )
    with pytest.raises(Exception) as info:
        assemble(Mission.from_file(f))
    assert str(tmp_path / "wall_follow.alfa") in str(info.value)


@pytest.mark.parametrize(
    ("key", "line"),
    [("script", 'script = "nowhere.toml"'), ("add_schemas", 'add_schemas = ["nowhere"]')],
)
def test_a_missing_file_is_an_error_at_its_line(tmp_path: Path, key: str, line: str) -> None:
    f = _write(tmp_path, f'[mission]\nrobot = "toto"\n{line}\n' + GO_TO)
    with pytest.raises(MissionFileError) as info:
        assemble(Mission.from_file(f))
    err = info.value
    assert (err.filename, err.line, err.key) == (str(f), 3, key)
    assert str(err).startswith(f"{f}:3: [mission] {key}: nowhere")
    assert "looked in" in err.message


def test_the_start_heading_is_in_degrees() -> None:
    mission = Mission.from_file(
        data_root() / "robots" / "toto" / "missions" / "follow_wall.toml"
    ).replace(start=[13.2, 8.9, 90.0], until=1.0)
    assembly = assemble(mission)
    [[_time, _x, _y, heading]] = assembly.simulation.world.poses()  # the start: x, y, radians
    assert math.isclose(float(heading), math.pi / 2, abs_tol=1e-6)
