"""The simulator's opt-in profile, the robot file's physics rate, and benchmarks/sim_speed.py
(issue 17). No wall-clock assertions: counts, equal runs and end poses only."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from atlantis import alfa, sim
from atlantis.sim import mars

REPO = Path(__file__).resolve().parent.parent
ROBBIE = REPO / "robots" / "robbie"
TOTO = REPO / "robots" / "toto"
OFFICE = REPO / "sim" / "worlds" / "office_floor.toml"
ROBBIE_CONSTANT = (
    '(define-channel speed :maximum 0.0333 :actuator "_speed") '
    '(define-channel curvature :maximum 0.05 :actuator "_curvature")'
)


def _toto_run(profile: bool) -> Any:
    world = sim.load_world(OFFICE)
    robot = sim.load_robot(TOTO / "robot.toml")
    program = alfa.compile_file(TOTO / "alfa" / "wander.alfa")
    return sim.Simulation(world, robot, program, seed=3, start=(0.8, 2.0, 0.0), profile=profile)


def test_an_unprofiled_run_has_no_profile() -> None:
    run = _toto_run(False)
    run.advance(1.0)
    assert run.profile() is None


def test_a_profile_counts_steps_and_cycles_and_its_layers_add_up() -> None:
    run = _toto_run(True)
    run.advance(30.0)
    p = run.profile()
    assert p is not None
    assert p["steps"] == 30 * 60
    assert p["control_cycles"] == 30 * 10
    parts = p["sensors"] + p["control"] + p["physics"] + p["rest"]
    assert math.isclose(p["total"], parts, rel_tol=1e-9)
    assert all(p[k] >= 0.0 for k in ("sensors", "control", "physics", "rest"))


def test_profiling_leaves_the_run_unchanged() -> None:
    plain, profiled = _toto_run(False), _toto_run(True)
    plain.advance(60.0)
    profiled.advance(60.0)
    assert np.array_equal(plain.world.poses(), profiled.world.poses())
    assert plain.robot.sensors() == profiled.robot.sensors()


def test_robot_files_state_their_physics_rate() -> None:
    assert sim.load_robot(ROBBIE / "robot.toml").physics_rate == 60.0
    assert "physics_rate = 60.0" in (ROBBIE / "robot.toml").read_text()  # stated, not defaulted
    assert sim.load_robot(TOTO / "robot.toml").physics_rate == 60.0  # the default


def test_a_bad_physics_rate_is_an_error_naming_the_key() -> None:
    text = (TOTO / "robot.toml").read_text(encoding="utf-8")
    bad = text.replace("[robot]\n", "[robot]\nphysics_rate = -5.0\n", 1)
    with pytest.raises(Exception, match="physics_rate"):
        sim.robot_from_toml(bad, "bad.toml")


def _robbie_end(rate: float | None, steps: list[int]) -> np.ndarray:
    world = sim.world_from_toml(mars.generate_mars(2, obstacles=60), "mars.toml")
    robot = sim.load_robot(ROBBIE / "robot.toml")
    program = alfa.compile(ROBBIE_CONSTANT, "constant.alfa")
    run = sim.Simulation(
        world, robot, program, seed=2, start=mars.mars_start(), physics_rate=rate, profile=True
    )
    run.advance(300.0)
    profile = run.profile()
    assert profile is not None
    steps.append(int(profile["steps"]))
    return np.asarray(run.world.poses()[-1, 1:])


def test_robbies_end_pose_agrees_from_15_to_240_hz_and_the_argument_overrides_the_file() -> None:
    steps: list[int] = []
    reference = _robbie_end(240.0, steps)
    for rate in (15.0, 30.0, 60.0, 120.0, None):
        end = _robbie_end(rate, steps)
        # 300 s at 0.033 m/s: a 10 m drive; the rates agree within a few centimetres.
        assert math.hypot(*(end[:2] - reference[:2])) < 0.05, (rate, end, reference)
        assert abs(end[2] - reference[2]) < 0.02, (rate, end, reference)
    assert steps == [240 * 300, 15 * 300, 30 * 300, 60 * 300, 120 * 300, 60 * 300]


def _sim_speed() -> Any:
    spec = importlib.util.spec_from_file_location("sim_speed", REPO / "benchmarks" / "sim_speed.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["sim_speed"] = module
    spec.loader.exec_module(module)
    return module


def test_sim_speed_reports_each_layers_share_of_the_same_run(
    capsys: pytest.CaptureFixture[str],
) -> None:
    bench = _sim_speed()
    assert bench.main(["--until", "5", "--repeat", "1", "--obstacles", "20"]) == 0
    out = capsys.readouterr().out
    assert "layers of the same run" in out
    assert out.count("profiling") >= 7
    assert "physics at 20 Hz instead of 60 Hz" in out
