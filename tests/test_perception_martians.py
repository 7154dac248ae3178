"""The martians (5.4.3): the orbiter's report is a declared feed of the robot, late and noisy,
and nothing above the simulator reads where the martians truly are; the interceptor
(atlantis.navigation.intercept) chases one on that feed and photographs it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis import alfa, sim
from atlantis.facts import FactBase
from atlantis.navigation import NavigationError
from atlantis.navigation.intercept import InterceptConfig, Interceptor, intercept_point
from atlantis.navigation.navigator import Navigator
from atlantis.resources import data_root

DATA = Path(data_root())
PACKAGE = Path(alfa.__file__).resolve().parent

FIELD = """[world]
name = "field"
bounds = [-40.0, -40.0, 40.0, 40.0]
[[martian]]
name = "fred"
position = [16.0, 6.0]
velocity = [-0.01, 0.004]
turn_interval = 1e9
"""


def robbie(world: str = FIELD, seed: int = 1) -> sim.Simulation:
    return sim.Simulation(
        sim.world_from_toml(world),
        sim.load_robot(DATA / "robots/robbie/robot.toml"),
        alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa"),
        seed=seed,
    )


def test_the_feed_is_declared_late_and_noisy() -> None:
    run = robbie()
    face = run.robot
    assert face.martians() == [], "nothing before the first report arrives (10 s late)"
    truth_at: dict[float, tuple[float, float]] = {}
    offsets = []
    for k in range(1, 241):  # 2 minutes, in half seconds
        run.advance(0.5 * k)
        truth_at[round(run.time, 1)] = tuple(run.world.martians()[0])  # the judge's eye
        for name, x, y, seen in face.martians():
            assert name == "fred"
            assert run.time - seen >= 10.0 - 1e-9, "every report is at least the delay old"
            assert seen % 30.0 == 0.0, "sightings come every period"
            tx, ty = truth_at[round(seen, 1)] if seen > 0 else (16.0, 6.0)
            offsets.append(math.dist((x, y), (tx, ty)))
    assert offsets, "reports arrived"
    assert 0.0 < float(np.mean(offsets)) < 2.0, "noisy, about the declared 0.5 m a coordinate"
    # A robot whose file declares no orbiter hears nothing.
    text = (DATA / "robots/robbie/robot.toml").read_text()
    start = text.index('kind = "orbiter"')
    deaf = text[: text.rindex("[[sensor]]", 0, start)] + text[text.index("[[sensor]]", start) :]
    run = sim.Simulation(sim.world_from_toml(FIELD), sim.robot_from_toml(deaf, "deaf.toml"))
    run.advance(120.0)
    assert run.robot.martians() == []


def test_no_layer_above_the_simulator_reads_true_martian_positions() -> None:
    # The world face's martians() is for missions' metrics and the tests; the true positions
    # appear nowhere else in the package, and the robot face's martians() is the feed.
    readers = []
    for path in PACKAGE.rglob("*.py"):
        if path.parts[-2] in ("missions", "sim") or path.name.startswith("_core"):
            continue
        text = path.read_text()
        if re.search(r"\bworld\.martians\(|martian_positions|WorldFace", text):
            readers.append(path.name)
    assert readers == []
    face_doc = sim.RobotFace.martians.__doc__ or ""
    assert "feed" in face_doc and "declares" in face_doc


def test_the_intercept_point_is_where_robot_and_martian_meet() -> None:
    (mx, my), t = intercept_point((0.0, 0.0), (10.0, 0.0), (0.0, 0.5), 1.0)
    assert math.isclose(math.hypot(mx, my), t, rel_tol=1e-9)
    assert math.isclose(math.dist((mx, my), (10.0, 0.5 * t)), 0.0, abs_tol=1e-9)
    # Too fast to catch: the robot heads for where it will be at the horizon.
    (fx, fy), t = intercept_point((0.0, 0.0), (10.0, 0.0), (5.0, 0.0), 1.0, horizon=60.0)
    assert t == 60.0 and (fx, fy) == (310.0, 0.0)


def test_the_interceptor_photographs_a_martian_on_the_feed() -> None:
    run = robbie()
    face = run.robot
    facts = FactBase()
    navigator = Navigator(face)
    interceptor = Interceptor(face, InterceptConfig(target="fred"))
    face.set_parameter("steer-gain", 1.0)
    navigator.start()
    posted: list[str] = []
    for k in range(1, 2401):  # up to 20 minutes
        now = run.time
        posted += interceptor.update(now)
        navigator.update(now, facts)
        run.advance(0.5 * k)
        if interceptor.photographed:
            break
    assert interceptor.photographed == ["fred"]
    assert any(p.startswith("(photographed fred ") for p in posted)
    shots = [e for e in run.world.events() if e["kind"] == "photograph"]  # the judge's eye
    assert [e["detail"] for e in shots] == ["fred"]
    robot_x, robot_y, _ = run.world.pose()
    assert math.dist((robot_x, robot_y), shots[0]["position"]) <= 10.0
    assert interceptor.attempts <= 3, "it shoots when the martian is there, not at random"


coordinate = st.floats(-30.0, 30.0)
pace = st.floats(-0.08, 0.08)


@given(coordinate, coordinate, pace, pace, st.floats(0.01, 0.05))
@settings(max_examples=200, deadline=None)
def test_an_uncatchable_martian_is_met_where_the_gap_is_least(
    mx: float, my: float, vx: float, vy: float, speed: float
) -> None:
    # "closest": when no meeting comes before the horizon, the goal is the martian's place at
    # the t in [0, horizon] where the gap the robot cannot close is least (a convex function:
    # every other t on a grid leaves at least as large a gap); a meeting, when there is one,
    # is the same under either rule.
    horizon = 600.0
    near, t = intercept_point((0.0, 0.0), (mx, my), (vx, vy), speed, horizon, "closest")
    far, t_far = intercept_point((0.0, 0.0), (mx, my), (vx, vy), speed, horizon, "horizon")
    assert 0.0 <= t <= horizon
    assert near == (mx + vx * t, my + vy * t)
    if t_far < horizon:
        assert (near, t) == (far, t_far)
        return

    def gap(s: float) -> float:
        return math.hypot(mx + vx * s, my + vy * s) - speed * s

    assert all(gap(t) <= gap(s) + 1e-6 for s in np.linspace(0.0, horizon, 241))


def test_the_fitted_track_averages_the_feed_and_restarts_at_a_turn() -> None:
    # A martian at 0.05 m/s east, reported every 30 s with the feed's 0.5 m noise: the last two
    # reports give a velocity off by up to a few hundredths of a m/s, the reports of 150 s by
    # a few thousandths; a turn north starts the fit afresh.
    rng = np.random.default_rng(3)
    reports: list[tuple[str, float, float, float]] = []

    class Feed:
        time = 0.0

        def martians(self) -> list[tuple[str, float, float, float]]:
            return reports

    feed = Feed()
    two = Interceptor(feed, InterceptConfig())  # type: ignore[arg-type]
    fitted = Interceptor(feed, InterceptConfig(track_window=150.0))  # type: ignore[arg-type]
    errors_two, errors_fitted = [], []
    for k in range(40):
        seen = 30.0 * k
        x, y = (0.05 * seen, 0.0) if k < 20 else (0.05 * 570.0, 0.05 * (seen - 570.0))
        nx, ny = rng.normal(0.0, 0.5, 2)
        reports[:] = [("m", x + nx, y + ny, seen)]
        two._observe()
        fitted._observe()
        if k == 23:
            # Within the window there are still reports from before the turn: dropped.
            assert min(r[2] for r in fitted._reports["m"]) >= 600.0
        if 6 <= k < 20:
            truth = (0.05, 0.0)
        elif k >= 26:
            truth = (0.0, 0.05)
        else:
            continue
        for it, errors in ((two, errors_two), (fitted, errors_fitted)):
            track = it.tracks["m"]
            errors.append(math.hypot(track.vx - truth[0], track.vy - truth[1]))
    assert max(errors_fitted) < 0.012
    assert float(np.mean(errors_fitted)) < 0.5 * float(np.mean(errors_two))


def test_bad_intercept_options_are_refused() -> None:
    refused = [
        ({"uncatchable": "nearest"}, "unknown_choice", "'horizon' or 'closest', got 'nearest'"),
        ({"track_window": -1.0}, "negative", "track_window must be 0 or more, got -1.0"),
        ({"aim_range": -12.0}, "not_positive", "aim_range must be positive, got -12.0"),
        ({"reach_margin": 0.0}, "not_positive", "reach_margin must be positive, got 0.0"),
        ({"switch_margin": math.nan}, "non_finite", "switch_margin must be a finite number"),
        ({"speed": "fast"}, "not_number", "speed must be a number, got 'fast'"),
        ({"pan_limits": (1.0, -1.0)}, "bad_limits", "two finite angles, the lower first"),
        ({"pan_limits": (-1.0, 0.0, 1.0)}, "bad_limits", "got [-1.0, 0.0, 1.0]"),
        ({"pan_limits": ("left", 1.0)}, "bad_limits", "two finite angles"),
        ({"pan_limits": 1.0}, "bad_limits", "the lower first, got 1.0"),
    ]
    for options, code, message in refused:
        with pytest.raises(NavigationError, match=re.escape(message)) as err:
            InterceptConfig(**options)  # type: ignore[arg-type]
        assert err.value.code == code, options
    InterceptConfig(track_window=0.0, switch_margin=0, aim_range=12)
