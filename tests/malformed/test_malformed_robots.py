"""Malformed robot files: each variant is a RobotError naming the file and the line of the
offending field (not line 1); mutated shipped robots give a RobotError or a robot that runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from malformed_support import MUTATION_SETTINGS, ROBOTS, Variant, mutated, names_line, write

from atlantis import sim
from atlantis.errors import AtlantisError, RobotError

BASE = """\
[robot]
name = "probe"
shape = { circle = 0.2 }
mass = 20.0
control_rate = 10.0

[drive]
kind = "synchro"
speed = "_speed"
turn_rate = "_turn"
max_speed = 0.5

[[sensor]]
kind = "sonar"
interface = "_sonar"
min_range = 0.3
max_range = 6.0
period = 2.0

[[sensor]]
kind = "stereo"
min_range = 2.0
max_range = 20.0
"""

VARIANTS = [
    Variant("min above max", "min_range = 0.3", "min_range = 7.0", 16, "below its max_range"),
    Variant("stereo min above max", "min_range = 2.0", "min_range = 30.0", 22, "max_range"),
    Variant("nan max range", "max_range = 6.0", "max_range = nan", 17, "max_range"),
    Variant("zero period", "period = 2.0", "period = 0.0", 18, "period"),
    Variant("negative period", "period = 2.0", "period = -2.0", 18, "period"),
    Variant("negative min range", "min_range = 0.3", "min_range = -0.3", 16, "min_range"),
    Variant("zero mass", "mass = 20.0", "mass = 0.0", 4, "mass"),
    Variant("infinite mass", "mass = 20.0", "mass = inf", 4, "mass"),
    Variant("zero radius", "shape = { circle = 0.2 }", "shape = { circle = 0.0 }", 3, "shape"),
    Variant("picometre body", "shape = { circle = 0.2 }", "shape = { circle = 1e-12 }", 3, "shape"),
    Variant("zero control rate", "control_rate = 10.0", "control_rate = 0.0", 5, "control_rate"),
    Variant("nan speed", "max_speed = 0.5", "max_speed = nan", 11, "max_speed"),
    Variant("huge speed", "max_speed = 0.5", "max_speed = 1e30", 11, "max_speed"),
    Variant("unknown sensor key", "period = 2.0", "period = 2.0\nbeam = 3.0", 19, "beam"),
    Variant(
        "unknown drive key", "max_speed = 0.5", "max_speed = 0.5\ntop_speed = 1.0", 12, "top_speed"
    ),
    Variant(
        "unknown table",
        "max_range = 20.0",
        'max_range = 20.0\n\n[motors]\nleft = "_l"',
        25,
        "motors",
    ),
    Variant("unknown sensor kind", 'kind = "sonar"', 'kind = "radar"', 14, "radar"),
    Variant("wrong type", "mass = 20.0", 'mass = "heavy"', 4, "mass"),
    Variant("mount far away", "period = 2.0", "period = 2.0\nx = 1e300", 19, "x"),
    Variant("missing interface", 'interface = "_sonar"\n', "", 13, "interface"),
]


def test_the_base_robot_loads() -> None:
    assert sim.robot_from_toml(BASE, "r.toml").name == "probe"


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_each_variant_is_refused_at_the_fields_line(variant: Variant) -> None:
    with pytest.raises(RobotError) as info:
        sim.robot_from_toml(variant.apply(BASE), "r.toml")
    err = info.value
    assert err.filename == "r.toml"
    names_line(err, variant.line)
    assert variant.needle in str(err)


@pytest.mark.parametrize("path", ["/dev/zero", "/no/such/robot.toml"])
def test_unreadable_files_are_robot_errors(path: str) -> None:
    with pytest.raises(RobotError) as info:
        sim.load_robot(path)
    assert info.value.filename == path


def test_a_byte_that_is_not_utf8_names_its_line(tmp_path: Path) -> None:
    path = write(tmp_path, "r.toml", BASE.encode().replace(b'"probe"', b'"pr\xf6be"'))
    with pytest.raises(RobotError) as info:
        sim.load_robot(path)
    names_line(info.value, 2)


WORLD = '[world]\nname = "w"\nbounds = [0.0, 0.0, 20.0, 20.0]\n'

SHIPPED = sorted(ROBOTS.glob("*/robot.toml"))


@MUTATION_SETTINGS
@given(st.sampled_from([BASE, *(p.read_text(encoding="utf-8") for p in SHIPPED)]).flatmap(mutated))
def test_mutated_robots_load_and_run_or_are_refused(text: str) -> None:
    try:
        robot = sim.robot_from_toml(text, "mutant.toml")
    except RobotError as err:
        assert err.filename == "mutant.toml" and err.line >= 1
        return
    world = sim.world_from_toml(WORLD, "w.toml")
    try:
        run = sim.Simulation(world, robot, None, seed=1, start=(10.0, 10.0, 0.0))
    except AtlantisError:
        return
    run.advance(until=0.5)
