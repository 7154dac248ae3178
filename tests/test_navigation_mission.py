"""Robbie navigates on the simulated Mars world (robots/robbie/missions/navigate.toml): the
navigator, the navigation primitive, collisions sensed by the drive current, and a goal the
sequencer changes while the primitive runs."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import pytest
from vision_events import believed_before

from atlantis.missions import Mission, MissionFileError, run_mission

ROOT = Path(__file__).resolve().parents[1]
ROBBIE = ROOT / "robots" / "robbie"
MISSION = ROBBIE / "missions" / "navigate.toml"
SCHEMA = ROBBIE / "schemas" / "navigate.schema"


def _shipped_navigator_options() -> str:
    """The shipped mission's navigator options as an inline TOML table, so the copies keep step."""
    shipped = tomllib.loads(MISSION.read_text())
    (navigator,) = [p for p in shipped["deliberative"]["process"] if p["name"] == "navigator"]
    pairs = ", ".join(f"{k} = {json.dumps(v)}" for k, v in navigator.get("options", {}).items())
    return "{ " + pairs + " }"


NAVIGATOR_OPTIONS = _shipped_navigator_options()


def mission_file(
    tmp_path: Path,
    task: str,
    args: list[float],
    extra: str = "",
    until: float = 3600.0,
    vision: bool = True,
) -> Path:
    """A copy of the navigate mission with another task (and schema text added)."""
    schemas = [str(SCHEMA)]
    if extra:
        (tmp_path / "extra.schema").write_text(extra)
        schemas.append(str(tmp_path / "extra.schema"))
    vision_table = (
        '[[deliberative.process]]\nname = "vision"\nbuilder = "vision"\nseconds_per_unit = 0.1\n'
        if vision
        else ""
    )
    text = f"""
[mission]
name = "robbie-navigate-test"
robot = "robbie"
world = "mars_example"
program = "drive.alfa"
backend = "simulator"
seed = 1
start = [-25.0, 20.0, 0.0]
cycle = 0.5
until = {until}
schemas = {json.dumps(schemas)}

[deliberative]
mode = "deterministic"

{vision_table}
[[deliberative.process]]
name = "navigator"
builder = "atlantis.navigation.builders:navigator_builder"
seconds_per_unit = 0.5
options = {NAVIGATOR_OPTIONS}

[[task]]
name = "{task}"
args = {json.dumps(args)}
"""
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def crossing():  # type: ignore[no-untyped-def]
    """The shipped mission, run once for the tests that read it."""
    return run_mission(Mission.from_file(MISSION))


def test_robbie_crosses_the_clutter_without_touching_a_boulder_it_had_seen(crossing) -> None:  # type: ignore[no-untyped-def]
    run = crossing
    assert run.succeeded, run.transcript(cycles=False)[-2000:]
    face = run.assembly.simulation.robot
    # It is where the goal is, by its own odometry (within the primitive's 1.5 m).
    assert math.hypot(face.sensor("_odo_x") - 15.238, face.sensor("_odo_y") - 8.931) < 1.5
    truth = run.assembly.simulation.world
    true_x, true_y = truth.poses()[-1][1:3]
    assert math.hypot(true_x - 15.238, true_y - 8.931) < 3.0
    assert run.metrics().undetected_collisions == 0
    events = list(run.events)
    assert any(e["event"] == "process-result" and e.get("process") == "vision" for e in events)
    for t, x, y in truth.contacts():
        for bx, by, r in believed_before(events, float(t)):
            # A contact is never with a boulder the robot believed in (0.5 m for the fit).
            assert math.hypot(x - bx, y - by) > r + 0.5, (t, x, y, bx, by, r)


# Goals across the Mars world's clutter from the home base, on the default seed, besides the
# shipped mission's blue quarry: each one a different way through the boulders.
GOALS = {"north": (0.0, 18.0), "north-west": (-5.0, 18.0), "north-east": (5.0, 14.0)}


# Two of the goals fail since the simulator's martians keep to their own speeds
# (docs/sim.md, "The martians"): the runs part where a martian turns a second time, and meet
# what the navigator still gets wrong (docs/results.md, "What does not hold yet").
KNOWN = {
    # Wedged from 1,383 s between a low rock under its nose (tilted) and a boulder 2 m behind
    # it, which it backs into eleven times; the hour runs out 8 m short of the goal.
    "north-east": "wedged between a rock ahead and a boulder behind until the hour runs out",
    # A back-up of 3 m checked clear behind it touches b1 at 837 s, 0.09 m outside the circle
    # vision fitted to the face it saw (the fit too small); it then reaches the goal.
    "north-west": "a checked back-up touches a seen boulder whose fitted circle is too small",
}


@pytest.mark.parametrize(
    "goal",
    [
        pytest.param(g, marks=pytest.mark.xfail(reason=KNOWN[g], strict=True)) if g in KNOWN else g
        for g in sorted(GOALS)
    ],
)
def test_robbie_reaches_other_goals_without_touching_a_boulder_it_had_seen(
    tmp_path: Path, goal: str
) -> None:
    gx, gy = GOALS[goal]
    run = run_mission(Mission.from_file(mission_file(tmp_path, "robbie-cross", [gx, gy])))
    assert run.succeeded, run.transcript(cycles=False)[-2000:]
    true_x, true_y = run.assembly.simulation.world.poses()[-1][1:3]
    assert math.hypot(true_x - gx, true_y - gy) < 3.0
    events = list(run.events)
    for t, x, y in run.assembly.simulation.world.contacts():
        for bx, by, r in believed_before(events, float(t)):
            assert math.hypot(x - bx, y - by) > r + 0.5, (t, x, y, bx, by, r)
    assert run.metrics().undetected_collisions == 0


@pytest.mark.parametrize(
    ("shipped", "bad", "shown"),
    [
        ("contact_repeat = 4.0", "contact_repeat = nan", "options.contact_repeat"),
        ("martian_clearance = 1.0", "martian_clearance = inf", "options.martian_clearance"),
        ("[-28.0, -23.0, 28.0, 23.0]", "[-28.0, -23.0, nan, 23.0]", "options.world_bounds"),
    ],
)
def test_a_navigator_option_that_is_not_a_finite_number_is_refused_where_it_is(
    tmp_path: Path, shipped: str, bad: str, shown: str
) -> None:
    # The mission file's check (missions/spec.py), before any builder sees the options.
    text = MISSION.read_text().replace('"../schemas/', f'"{ROBBIE}/schemas/')
    lines = text.splitlines()
    line = next(i for i, t in enumerate(lines, 1) if t.startswith("options = ") and shipped in t)
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(shipped, bad, 1))
    with pytest.raises(MissionFileError) as err:
        Mission.from_file(path)
    message = str(err.value)
    assert f"bad.toml:{line}" in message and shown in message, message
    assert "expected a finite number" in message, message


def test_the_same_seed_gives_the_same_transcript(crossing) -> None:  # type: ignore[no-untyped-def]
    again = run_mission(Mission.from_file(MISSION))
    assert again.transcript(cycles=False) == crossing.transcript(cycles=False)


def test_a_collision_with_an_unseen_boulder_is_sensed_and_reported_as_a_failure(
    tmp_path: Path,
) -> None:
    # No vision: the navigator knows only what it bumps into. The straight way to the red
    # quarry runs into a boulder after five minutes.
    path = mission_file(tmp_path, "robbie-grope", [-2.403, 7.532], until=420.0, vision=False)
    run = run_mission(Mission.from_file(path))
    events = list(run.events)
    ends = [
        e for e in events if e["event"] == "primitive-end" and e["primitive"] == "robbie-navigate"
    ]
    assert ends and ends[0]["outcome"] == "failed" and ends[0]["reason"] == "collision"
    contacts = run.assembly.simulation.world.contacts()
    assert len(contacts) >= 1
    # Sensed by the drive current, not looked up: the failure follows the contact.
    assert float(ends[0]["time"]) >= float(contacts[0][0])
    marks = [
        f
        for e in events
        if e["event"] == "process-result"
        for f in e.get("asserts", [])
        if str(f).startswith("(impassable")
    ]
    assert marks, "the navigator marks the place impassable"
    _, _name, mx, my, _r = marks[0].strip("()").split()
    assert math.hypot(float(mx) - contacts[0][1], float(my) - contacts[0][2]) < 2.0
    metrics = run.metrics().as_json()
    assert metrics["collisions"][0]["detected"] is True
    assert any(f["reason"] == "collision" and f["layer"] == "control" for f in metrics["failures"])
    # The recovery: a grid path round what it has met, and a checked back-up away from it.
    posted = [
        str(f)
        for e in events
        if e["event"] == "process-result" and float(e["time"]) > float(ends[0]["time"])
        for f in e.get("asserts", [])
    ]
    assert any(f.startswith("(recovery-path") for f in posted)
    assert any(f.startswith(("(nav-manoeuvre back-up", "(nav-manoeuvre retrace")) for f in posted)


CHANGE_GOAL = """
(define-primitive robbie-pause (?seconds)
  (:succeed (>= (- current-real-time (start current-real-time)) ?seconds)))

(define-task robbie-change-of-mind (?x ?y ?x2 ?y2)
  (:method go
    (:steps (start-process navigator :as nav)
            (primitive robbie-navigate ?x ?y :go :as drive)
            (primitive robbie-pause 60.0)
            (set drive goal-x ?x2)
            (set drive goal-y ?y2)
            (wait drive)
            (stop-process nav))))
"""


def test_the_sequencer_changes_the_goal_of_the_running_primitive(tmp_path: Path) -> None:
    path = mission_file(
        tmp_path,
        "robbie-change-of-mind",
        [-2.403, 7.532, -10.0, 19.0],
        CHANGE_GOAL,
        until=1800.0,
        vision=False,
    )
    run = run_mission(Mission.from_file(path))
    assert run.succeeded, run.transcript(cycles=False)[-1500:]
    face = run.assembly.simulation.robot
    assert math.hypot(face.sensor("_odo_x") + 10.0, face.sensor("_odo_y") - 19.0) < 1.5
    text = run.transcript(cycles=False)
    assert "Setting GOAL-X of ROBBIE-NAVIGATE to -10.0." in text
