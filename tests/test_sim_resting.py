"""Robots put to sleep (issue 17): when nothing can move, rapier is not stepped, and the run is
the run it would have been. Counts and poses only, never wall time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from atlantis import alfa, sim

REPO = Path(__file__).resolve().parent.parent
TOTO = REPO / "robots" / "toto"
OFFICE = REPO / "sim" / "worlds" / "office_floor.toml"
STILL = (
    '(define-channel speed :maximum 0.0 :actuator "_speed") '
    '(define-channel turn :maximum 0.0 :actuator "_turn")'
)


def _toto(program: Any, *, step_at_rest: bool = False, profile: bool = True) -> Any:
    return sim.Simulation(
        sim.load_world(OFFICE),
        sim.load_robot(TOTO / "robot.toml"),
        program,
        seed=5,
        start=(0.8, 2.0, 0.0),
        profile=profile,
        step_at_rest=step_at_rest,
    )


def test_a_robot_standing_still_is_not_stepped_and_ends_where_a_stepped_one_does() -> None:
    program = alfa.compile(STILL, "still.alfa")
    resting, stepped = _toto(program), _toto(program, step_at_rest=True)
    for run in (resting, stepped):
        run.advance(30.0)
    spared = resting.profile()["resting_steps"]
    assert spared >= resting.profile()["steps"] - 5  # all but the first few
    assert stepped.profile()["resting_steps"] == 0
    assert resting.world.pose() == stepped.world.pose()
    assert resting.robot.sensors() == stepped.robot.sensors()


def test_a_wandering_toto_is_the_same_run_whether_resting_steps_are_taken_or_not() -> None:
    # wander.alfa stops when its sonars read an obstacle near and turns away: its stops are
    # spared steps, and the rest of the run must not notice.
    program = alfa.compile_file(TOTO / "alfa" / "wander.alfa")
    resting, stepped = _toto(program), _toto(program, step_at_rest=True)
    for run in (resting, stepped):
        run.advance(120.0)
    assert resting.profile()["resting_steps"] > 0
    assert (resting.world.poses() == stepped.world.poses()).all()
    assert (resting.world.contacts() == stepped.world.contacts()).all()
    assert resting.robot.sensors() == stepped.robot.sensors()
