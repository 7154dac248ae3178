"""Several goals (5.3.3, 5.3.6; atlantis.navigation.goals): the easiest goal first, and on the
Arroyo (sim/worlds/arroyo.toml) B first, then A, A dropped for C when the way to A turns out
blocked, then back to A.

The Arroyo run here is kinematic, to test the choice and not the driving: the robot follows the
grid planner's path a metre at a time, and learns the obstacles its cameras would see (within
10 m and 75 degrees of its heading) from the world file; only the goal choice is judged.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from pathlib import Path

from atlantis._core import grid_path
from atlantis.facts import FactBase
from atlantis.navigation.goals import GoalProcess, GoalSelector, easiest_goal
from atlantis.resources import data_root

DATA = Path(data_root())


def test_on_open_ground_the_nearest_goal_is_the_easiest() -> None:
    best, costs = easiest_goal((0.0, 0.0), {"far": (20.0, 0.0), "near": (0.0, 8.0)}, [])
    assert best == "near"
    assert abs(costs["near"] - 8.0) < 0.5 and abs(costs["far"] - 20.0) < 0.5


def test_a_wall_of_boulders_makes_the_farther_goal_the_easier() -> None:
    wall = [(x * 0.8 - 8.0, 4.0, 0.5) for x in range(21)]  # from x = -8 to 8 across the way
    best, costs = easiest_goal((0.0, 0.0), {"behind": (0.0, 8.0), "aside": (14.0, 0.0)}, wall)
    assert best == "aside"
    assert costs["behind"] > 14.0


def test_a_goal_with_no_path_costs_infinity_and_none_is_chosen() -> None:
    ring = [
        (10.0 + 3.0 * math.cos(a / 10), 3.0 * math.sin(a / 10), 0.6) for a in range(63)
    ]  # a closed ring of boulders round (10, 0)
    best, costs = easiest_goal((0.0, 0.0), {"inside": (10.0, 0.0)}, ring)
    assert best is None and math.isinf(costs["inside"])


def test_two_nearly_equal_goals_do_not_make_it_dither() -> None:
    selector = GoalSelector({"a": (10.0, 1.0), "b": (10.0, -1.0)})
    assert selector.update((0.0, 0.0), []).kind == "chosen"
    first = selector.current
    for y in (0.2, -0.2, 0.3, -0.3):  # the robot wobbles between them
        assert selector.update((1.0, y), []).kind == "kept"
    assert selector.current == first and not selector.abandoned


def arroyo_obstacles() -> tuple[list[tuple[float, float, float]], dict[str, tuple[float, float]]]:
    """The Arroyo's obstacles as circles (a polygon as small circles along its sides), and its
    three goals."""
    world = tomllib.loads((DATA / "sim/worlds/arroyo.toml").read_text())
    circles = [(c["center"][0], c["center"][1], c["radius"]) for c in world.get("circle", [])]
    for polygon in world.get("polygon", []):
        corners = [tuple(p) for p in polygon["points"]]
        for (ax, ay), (bx, by) in itertools.pairwise([*corners, corners[0]]):
            n = max(1, math.ceil(math.dist((ax, ay), (bx, by)) / 0.5))
            circles += [(ax + (bx - ax) * k / n, ay + (by - ay) * k / n, 0.3) for k in range(n)]
    goals = {m["name"]: (m["position"][0], m["position"][1]) for m in world["landmark"]}
    return circles, goals


def test_on_the_arroyo_b_then_a_then_a_dropped_for_c_then_back_to_a() -> None:
    obstacles, goals = arroyo_obstacles()
    assert set(goals) == {"A", "B", "C"}
    # A row of rocks across the way from B to A, north to the bank's end: the robot finds it
    # on its way to A, as it found "many obstacles" in 5.3.6.
    obstacles += [(9.0 + 4.0 * k / 33, 6.0 + 26.0 * k / 33, 0.5) for k in range(34)]
    selector = GoalSelector(dict(goals))
    position, heading = (0.0, 0.0), math.pi / 2
    known: set[int] = set()
    story: list[tuple[str, str | None, str | None]] = []
    for _ in range(400):
        for i, (x, y, _r) in enumerate(obstacles):
            bearing = math.atan2(y - position[1], x - position[0]) - heading
            in_view = abs(math.atan2(math.sin(bearing), math.cos(bearing))) <= math.radians(75)
            if in_view and math.dist(position, (x, y)) <= 10.0:
                known.add(i)
        believed = [obstacles[i] for i in sorted(known)]
        decision = selector.update(position, believed)
        if decision.kind in ("chosen", "reached", "abandoned"):
            story.append((decision.kind, decision.goal, decision.other))
        if not selector.pending():
            break
        if selector.current is None:
            continue
        path = grid_path(
            position,
            goals[selector.current],
            believed,
            (-30.0, -6.0, 30.0, 32.0),
            cell=0.5,
            clearance=1.0,
            margin=0.6,
        )
        step, here = 1.0, position
        for corner in path:
            d = math.dist(here, corner)
            if d >= step:
                here = (
                    here[0] + (corner[0] - here[0]) * step / d,
                    here[1] + (corner[1] - here[1]) * step / d,
                )
                break
            step -= d
            here = corner
        if here != position:
            heading = math.atan2(here[1] - position[1], here[0] - position[0])
        position = here
    assert story == [
        ("chosen", "B", None),
        ("reached", "B", None),
        ("chosen", "A", None),  # the thicket left of B blocks the direct way to C
        ("abandoned", "A", "C"),  # the rocks on the way make C the easier
        ("reached", "C", None),
        ("chosen", "A", None),  # and then it comes back
        ("reached", "A", None),
    ]
    assert selector.visited == ["B", "C", "A"] and selector.abandoned == [("A", "C")]


class Face:
    """A robot face of two pose sensors and the goal channels, for the process alone."""

    def __init__(self) -> None:
        self.values = {"_odo_x": 0.0, "_odo_y": 0.0}
        self.parameters: dict[str, float] = {}

    def sensor(self, interface: str) -> float:
        return self.values[interface]

    def set_parameter(self, name: str, value: float) -> None:
        self.parameters[name] = value


def test_the_goal_process_writes_the_goal_channels_and_posts_its_decisions() -> None:
    face, facts = Face(), FactBase()
    process = GoalProcess(GoalSelector({"a": (10.0, 0.0), "b": (0.0, 30.0)}), face, facts)
    first = process.advance(1)
    assert face.parameters == {"goal-x": 10.0, "goal-y": 0.0}
    assert first.posts[0].asserts == ("(goal-chosen a)",) and not first.done
    face.values["_odo_x"] = 9.5  # arrived
    assert process.advance(1).posts[0].asserts == ("(goal-reached a)",)
    chosen = process.advance(1)
    assert chosen.posts[0].asserts == ("(goal-chosen b)",)
    assert face.parameters == {"goal-x": 0.0, "goal-y": 30.0}
    # A boulder the vision process posts right on the way changes nothing it cannot round.
    facts.assert_fact("(boulder b1 5 15 1)")
    assert process.advance(1).posts == ()
    face.values.update({"_odo_x": 0.0, "_odo_y": 29.0})
    assert process.advance(1).done
