"""Malformed world files: each variant is refused when the world loads, as a WorldError naming
the file and the line of the offending entry; mutated shipped worlds give a WorldError or a
world that builds a simulation and runs, never a panic."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import MUTATION_SETTINGS, WORLDS, Variant, mutated, names_line, write

from atlantis import sim
from atlantis.errors import AtlantisError, WorldError

BASE = """\
[world]
name = "m"
bounds = [0.0, 0.0, 20.0, 10.0]
start = [1.0, 1.0, 0.0]

[[wall]]
from = [5.0, 0.0]
to = [5.0, 4.0]

[[polygon]]
points = [[8.0, 2.0], [10.0, 2.0], [9.0, 4.0]]

[[circle]]
center = [15.0, 5.0]
radius = 1.0

[[quarry]]
name = "q1"
center = [12.0, 8.0]
colours = ["blue"]
mean_interval = 600.0

[[martian]]
position = [3.0, 8.0]
velocity = [0.1, 0.0]
"""

POLYGON = "points = [[8.0, 2.0], [10.0, 2.0], [9.0, 4.0]]"

VARIANTS = [
    Variant(
        "collinear", POLYGON, "points = [[8.0, 2.0], [9.0, 2.0], [10.0, 2.0]]", 10, "collinear"
    ),
    Variant("repeated", POLYGON, "points = [[8.0, 2.0], [8.0, 2.0], [9.0, 4.0]]", 10, "repeated"),
    Variant(
        "picometre sides",
        POLYGON,
        "points = [[8.0, 2.0], [8.000000000001, 2.0], [8.0, 2.000000000001]]",
        10,
        "at least",
    ),
    Variant(
        "bow tie",
        POLYGON,
        "points = [[8.0, 2.0], [10.0, 4.0], [10.0, 2.0], [8.0, 4.0]]",
        10,
        "crosses itself",
    ),
    Variant("two points", POLYGON, "points = [[8.0, 2.0], [10.0, 2.0]]", 10, "at least 3"),
    Variant(
        "outside point", POLYGON, "points = [[8.0, 2.0], [30.0, 2.0], [9.0, 4.0]]", 10, "outside"
    ),
    Variant("nan radius", "radius = 1.0", "radius = nan", 13, "radius"),
    Variant("negative radius", "radius = 1.0", "radius = -1.0", 13, "positive"),
    Variant("string radius", "radius = 1.0", 'radius = "big"', 15, "radius"),
    Variant(
        "zero thickness", "to = [5.0, 4.0]", "to = [5.0, 4.0]\nthickness = 0.0", 6, "thickness"
    ),
    Variant("wall of one point", "to = [5.0, 4.0]", "to = [5.0, 0.0]", 6, "apart"),
    Variant("start outside", "start = [1.0, 1.0, 0.0]", "start = [30.0, 1.0, 0.0]", 4, "outside"),
    Variant(
        "start in a circle", "start = [1.0, 1.0, 0.0]", "start = [15.0, 5.0, 0.0]", 4, "circle 1"
    ),
    Variant("start in a wall", "start = [1.0, 1.0, 0.0]", "start = [5.0, 2.0, 0.0]", 4, "wall 1"),
    Variant(
        "start in a polygon", "start = [1.0, 1.0, 0.0]", "start = [9.0, 3.0, 0.0]", 4, "polygon 1"
    ),
    Variant("nan heading", "start = [1.0, 1.0, 0.0]", "start = [1.0, 1.0, nan]", 4, "finite"),
    Variant("unknown table", "[[quarry]]", "[[quarryx]]", 17, "quarryx"),
    Variant("unknown key", "center = [15.0, 5.0]", "centre = [15.0, 5.0]", 14, "centre"),
    Variant("zero interval", "mean_interval = 600.0", "mean_interval = 0.0", 17, "(s)"),
    Variant("infinite velocity", "velocity = [0.1, 0.0]", "velocity = [inf, 0.0]", 23, "velocity"),
    Variant(
        "inverted bounds",
        "bounds = [0.0, 0.0, 20.0, 10.0]",
        "bounds = [20.0, 0.0, 0.0, 10.0]",
        3,
        "bounds",
    ),
    Variant(
        "huge bounds",
        "bounds = [0.0, 0.0, 20.0, 10.0]",
        "bounds = [0.0, 0.0, 1e300, 10.0]",
        3,
        "bounds",
    ),
    Variant("no world table", "[world]", "[worldx]", 1, "worldx"),
]


def test_the_base_world_loads() -> None:
    assert sim.world_from_toml(BASE, "m.toml").name == "m"


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_each_variant_is_refused_with_its_line(variant: Variant) -> None:
    with pytest.raises(WorldError) as info:
        sim.world_from_toml(variant.apply(BASE), "m.toml")
    err = info.value
    assert err.filename == "m.toml"
    names_line(err, variant.line)
    assert variant.needle in str(err)


def test_seconds_are_not_called_metres() -> None:
    for old, new in [
        ("mean_interval = 600.0", "mean_interval = -3.0"),
        ("velocity = [0.1, 0.0]", "velocity = [0.1, 0.0]\nturn_interval = 0.0"),
    ]:
        with pytest.raises(WorldError) as info:
            sim.world_from_toml(BASE.replace(old, new), "m.toml")
        assert "(s)" in str(info.value) and "metres" not in str(info.value)


FILE_VARIANTS = [
    ("not utf-8", b'[world]\nname = "caf\xe9"\n', 2),
    ("nul bytes", b"[world]\x00\n", 1),
]


@pytest.mark.parametrize(("name", "data", "line"), FILE_VARIANTS, ids=[v[0] for v in FILE_VARIANTS])
def test_bad_bytes_name_their_line(tmp_path: Path, name: str, data: bytes, line: int) -> None:
    path = write(tmp_path, "w.toml", data)
    with pytest.raises(WorldError) as info:
        sim.load_world(path)
    assert info.value.filename == str(path)
    names_line(info.value, line)


@pytest.mark.parametrize("path", ["/dev/zero", "/no/such/world.toml", "/"])
def test_unreadable_files_are_world_errors(path: str) -> None:
    with pytest.raises(WorldError) as info:
        sim.load_world(path)
    assert info.value.filename == path


ROBOT = """\
[robot]
name = "probe"
shape = { circle = 0.2 }
[drive]
kind = "synchro"
speed = "_speed"
turn_rate = "_turn"
[[sensor]]
kind = "sonar"
interface = "_sonar"
"""

SHIPPED = sorted(WORLDS.glob("*.toml"))


@MUTATION_SETTINGS
@given(st.sampled_from([BASE, *(p.read_text(encoding="utf-8") for p in SHIPPED)]).flatmap(mutated))
def test_mutated_worlds_load_and_run_or_are_refused(text: str) -> None:
    try:
        world = sim.world_from_toml(text, "mutant.toml")
    except WorldError as err:
        assert err.filename == "mutant.toml" and err.line >= 1
        return
    robot = sim.robot_from_toml(ROBOT, "probe.toml")
    try:
        run = sim.Simulation(world, robot, None, seed=1)
    except AtlantisError:
        return  # the default start lies in an obstacle: refused, not a panic
    run.advance(until=0.5)


@pytest.mark.parametrize(
    ("start", "needle"),
    [
        ((float("nan"), 1.0, 0.0), "finite"),
        ((1.0, 1.0, float("inf")), "finite"),
        ((-5.0, 1.0, 0.0), "outside"),
        ((15.0, 5.0, 0.0), "circle 1"),
        ((9.0, 3.0, 0.0), "polygon 1"),
    ],
)
def test_a_start_given_to_the_simulation_is_checked_as_the_worlds_is(
    start: tuple[float, float, float], needle: str
) -> None:
    from atlantis.errors import SimulationError

    world = sim.world_from_toml(BASE, "m.toml")
    robot = sim.robot_from_toml(ROBOT, "probe.toml")
    with pytest.raises(SimulationError) as info:
        sim.Simulation(world, robot, None, start=start)
    assert needle in str(info.value)
