"""Camera aiming (5.3.2, atlantis.navigation.aiming): the record of scanned areas, the rule's
choices on constructed cases, and Robbie's pan channel moving in a run as the rule drives it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis import alfa, sim
from atlantis.deliberative.vision import BoulderMapper
from atlantis.facts import FactBase
from atlantis.navigation.aiming import AimerConfig, CameraAimer, ScannedAreas, aim
from atlantis.resources import data_root

DATA = Path(data_root())
HALF = math.radians(15.0)  # half the field of view: the rule's step
HERE = (0.0, 0.0, 0.0)


def test_with_nothing_scanned_it_looks_along_its_heading_first() -> None:
    # "preferring to look closer to its own heading than towards the gradient"
    assert aim(HERE, math.radians(60.0), ScannedAreas()) == 0.0


def test_it_looks_at_the_first_unscanned_view_toward_the_gradient() -> None:
    areas = ScannedAreas()
    areas.mark(0.0, 0.0, 0.0)  # ahead is scanned
    assert math.isclose(aim(HERE, math.radians(60.0), areas), HALF)
    areas.mark(0.0, 0.0, HALF)
    assert math.isclose(aim(HERE, math.radians(60.0), areas), 2 * HALF)
    # To the right the same way, with the sign of the turn.
    assert math.isclose(aim(HERE, math.radians(-60.0), areas), -HALF)


def test_with_everything_between_scanned_it_looks_into_its_path() -> None:
    areas = ScannedAreas()
    for k in range(-6, 7):
        areas.mark(0.0, 0.0, k * HALF)
    assert aim(HERE, math.radians(2.0), areas) == 0.0, "straight ahead when moving straight"
    assert math.isclose(aim(HERE, math.radians(40.0), areas), HALF), "toward a left turn"
    assert math.isclose(aim(HERE, math.radians(-40.0), areas), -HALF), "toward a right turn"
    assert math.isclose(aim(HERE, math.radians(10.0), areas), math.radians(10.0))


def test_the_pan_stays_within_the_heads_limits() -> None:
    areas = ScannedAreas()
    for k in range(-6, 6):  # scanned from the right to 75 degrees left
        areas.mark(0.0, 0.0, k * HALF)
    # The gradient behind the robot: the head turns as far as it can toward it, no further.
    pan = aim(HERE, math.radians(170.0), areas, pan_limits=(-math.pi / 2, math.pi / 2))
    assert math.isclose(pan, math.pi / 2)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    heading=st.floats(-math.pi, math.pi),
    gradient=st.floats(-math.pi, math.pi),
    views=st.lists(st.floats(-math.pi, math.pi), max_size=12),
)
def test_the_pan_lies_between_the_heading_and_the_gradient(
    heading: float, gradient: float, views: list[float]
) -> None:
    areas = ScannedAreas()
    for v in views:
        areas.mark(0.0, 0.0, v)
    pan = aim((0.0, 0.0, heading), gradient, areas)
    delta = math.atan2(math.sin(gradient - heading), math.cos(gradient - heading))
    assert -math.pi / 2 - 1e-9 <= pan <= math.pi / 2 + 1e-9
    # Never the other way from the turn, never past the gradient (beyond the pan limits).
    if abs(delta) > 1e-9:
        assert pan * delta >= -1e-12
    assert abs(pan) <= max(abs(delta), 0.0) + 1e-9


def test_views_are_recorded_from_the_facts_once_each() -> None:
    facts = FactBase()
    areas = ScannedAreas()
    facts.assert_fact("(scanned 0 0 0 20)")
    assert areas.record(facts) == 1
    covered = len(areas)
    assert covered > 10 and areas.is_scanned(5.0, 0.0) and not areas.is_scanned(-5.0, 0.0)
    assert areas.record(facts) == 0 and len(areas) == covered
    facts.retract("(scanned ?_ ?_ ?_ ?_)")
    facts.assert_fact("(scanned 0 0 3.1416 40)")
    assert areas.record(facts) == 1 and areas.is_scanned(-5.0, 0.0)


def test_the_pan_channel_moves_in_a_run_and_covers_more_ground() -> None:
    """Robbie drives a gentle left curve through open ground; every 20 s a frame is grabbed and
    its view posted as vision does. With the aimer the head turns (the pan actuator follows
    CAMERA-PAN), and the cameras take in more ground than looking straight ahead."""

    def run(with_aimer: bool) -> tuple[list[float], int]:
        world = sim.world_from_toml(
            '[world]\nname = "open"\nbounds = [-60.0, -60.0, 60.0, 60.0]\n'
            "[[circle]]\ncenter = [12.0, 6.0]\nradius = 0.8\n"
        )
        robot = sim.load_robot(DATA / "robots/robbie/robot.toml")
        program = alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa")
        simulation = sim.Simulation(world, robot, program, seed=2)
        face = simulation.robot
        facts = FactBase()
        aimer = CameraAimer(face, AimerConfig())
        mapper = BoulderMapper()
        record = ScannedAreas()
        pans = []
        for k in range(1, 121):  # 10 minutes, the gradient swinging left
            face.set_parameter("goal-heading", min(0.02 * k, 1.2))
            if with_aimer:
                aimer.update(facts)
            simulation.advance(5.0 * k)
            pans.append(float(face.read("pan")))
            if k % 4 == 0:
                grabbed = face.frame()
                assert grabbed is not None
                pose = (face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading"))
                pan = float(face.read("pan"))
                mapper.add_frame(grabbed[0], pose, pan)
                facts.retract("(scanned ?_ ?_ ?_ ?_)")
                facts.assert_fact(f"(scanned {pose[0]} {pose[1]} {pose[2] + pan} {5.0 * k})")
                record.mark(pose[0], pose[1], pose[2] + pan)
        return pans, len(record)

    aimed, covered = run(True)
    fixed, straight = run(False)
    assert len({round(p, 3) for p in aimed}) >= 3, "the head turns"
    assert max(aimed) > 0.2 and min(aimed) >= -1e-9, "toward the left turn, never away"
    assert set(fixed) == {0.0}
    assert covered > straight
    assert np.isfinite(aimed).all()
