"""Vision's beliefs (thesis 5.3.2-5.3.4): a boulder believed in more as it is seen again,
forgotten when its place is rescanned empty (phantoms fade and their facts are retracted); a
long wall as a chain of boulders, never one huge one; the mapper's state bounded over a long
run; frames of a configurable number of points from the robot file.

Frames are made here from known geometry (a ray a column, as the simulator's stereo model
does), or grabbed from the simulator's robot face; only the test knows the truth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis import alfa, sim
from atlantis.deliberative.vision import (
    BOULDER_PATTERN,
    MARGIN_PATTERN,
    SCANNED_PATTERN,
    Boulder,
    BoulderMapper,
    ChangePoster,
    Frame,
    RobotFrameSource,
    boulder_facts,
    boulder_retracts,
    vision_process,
)
from atlantis.facts import FactBase
from atlantis.navigation.beliefs import believed_boulders, boulder_margins
from atlantis.resources import data_root

DATA = Path(data_root())

FOV = math.radians(30.0)


def circles_frame(
    circles: list[tuple[float, float, float]],
    pose: tuple[float, float, float],
    rng: np.random.Generator,
    *,
    pan: float = 0.0,
    noise: float = 0.05,
    columns: int = 48,
    rows: int = 4,
) -> np.ndarray:
    """Points (n, 3) in the robot frame: each column's ray meets the nearest circle."""
    x, y, h = pose
    out: list[list[float]] = []
    for c in range(columns):
        a = pan - FOV / 2 + FOV * (c + 0.5) / columns
        ux, uy = math.cos(h + a), math.sin(h + a)
        best = math.inf
        for cx, cy, r in circles:
            dx, dy = cx - x, cy - y
            along = dx * ux + dy * uy
            off2 = dx * dx + dy * dy - along * along
            if along > 0 and off2 < r * r:
                best = min(best, along - math.sqrt(r * r - off2))
        if math.isfinite(best) and best <= 20.0:
            for _ in range(rows):
                rho = best + rng.normal(0.0, noise * best)
                out.append([rho * math.cos(a), rho * math.sin(a), 0.5])
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def to_robot(world_xy: list[tuple[float, float]], pose: tuple[float, float, float]) -> np.ndarray:
    """World points as a frame's points (robot frame, z = 0.5)."""
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    return np.array(
        [[c * (px - x) + s * (py - y), -s * (px - x) + c * (py - y), 0.5] for px, py in world_xy]
    )


BOULDER = (9.0, 0.0, 0.6)
HOME = (0.0, 0.0, 0.0)


# ---- belief: phantoms fade -------------------------------------------------------------------


def test_a_phantom_seen_once_is_gone_after_a_rescan() -> None:
    rng = np.random.default_rng(1)
    credulous = BoulderMapper(min_points=1, min_frames=1)
    phantom = to_robot([(5.0, 0.8)], HOME)
    credulous.add_frame(np.vstack([circles_frame([BOULDER], HOME, rng), phantom]), HOME, 0.0)
    first = credulous.boulders()
    assert len(first) == 2, "with no filter the phantom is a boulder"
    ghost = min(first, key=lambda b: math.dist((b.x, b.y), (5.0, 0.8)))
    assert math.dist((ghost.x, ghost.y), (5.0, 0.8)) < 0.2
    # The same view again: the phantom's place is seen empty (the ray goes on to the boulder).
    credulous.add_frame(circles_frame([BOULDER], HOME, rng), HOME, 0.0)
    second = credulous.boulders()
    assert [b.name for b in second] == [b.name for b in first if b.name != ghost.name]
    assert credulous.forgotten >= 1
    # Without the pan the mapper cannot know what a frame took in, so it forgets nothing.
    blind = BoulderMapper(min_points=1, min_frames=1)
    blind.add_frame(np.vstack([circles_frame([BOULDER], HOME, rng), phantom]), HOME)
    blind.add_frame(circles_frame([BOULDER], HOME, rng), HOME)
    assert len(blind.boulders()) == 2


def test_belief_rises_with_sightings_and_falls_to_nothing_when_rescanned_empty() -> None:
    rng = np.random.default_rng(2)
    mapper = BoulderMapper()  # two frames make a belief
    ghost = (6.0, -0.5, 0.4)  # a boulder that is there for two frames, then is not
    beliefs = []
    for k in range(6):
        scene = [BOULDER, ghost] if k < 2 else [BOULDER]
        mapper.add_frame(circles_frame(scene, HOME, rng), HOME, 0.0)
        found = mapper.boulders()
        near = [b for b in found if math.dist((b.x, b.y), ghost[:2]) < 1.0]
        beliefs.append(mapper.belief()[near[0].name] if near else 0)
    assert beliefs[0] == 0, "one sighting is not yet a belief"
    assert beliefs[1] == 2, "a second sighting makes it one"
    assert beliefs[2:] == [0, 0, 0, 0], "one empty rescan and it is gone for good"
    # The real boulder, behind it, is believed in all along, more with every frame.
    (real,) = [b for b in mapper.boulders() if math.dist((b.x, b.y), BOULDER[:2]) < 1.0]
    assert mapper.belief()[real.name] >= 5


def test_a_boulder_out_of_view_is_not_forgotten() -> None:
    rng = np.random.default_rng(3)
    mapper = BoulderMapper()
    for _ in range(3):
        mapper.add_frame(circles_frame([BOULDER], HOME, rng), HOME, 0.0)
    names = [b.name for b in mapper.boulders()]
    # Looking 60 degrees to the left, at nothing, takes none of the boulder in.
    for _ in range(3):
        mapper.add_frame(circles_frame([BOULDER], HOME, rng, pan=1.05), HOME, 1.05)
    assert [b.name for b in mapper.boulders()] == names
    assert mapper.forgotten == 0


def test_the_process_retracts_a_phantom_boulder_fact_after_a_rescan() -> None:
    rng = np.random.default_rng(4)
    phantom = to_robot([(5.0, 0.8)], HOME)
    frames = [
        Frame(np.vstack([circles_frame([BOULDER], HOME, rng), phantom]), HOME, 0.0, 0.0),
        Frame(circles_frame([BOULDER], HOME, rng), HOME, 20.0, 0.0),
    ]
    source = iter(frames)
    factory = vision_process(
        lambda: next(source, None), mapper=lambda: BoulderMapper(min_points=1, min_frames=1)
    )
    posted = [(p.asserts, p.retracts) for p in factory((), None, 0.0).advance(100_000).posts]
    boulder_posts = [(a, r) for a, r in posted if any(f.startswith("(boulder") for f in a + r)]
    assert len(boulder_posts) == 2
    # The first post: both boulders, each with its margin, replacing whatever was there.
    first, then = boulder_posts
    assert first[1] == (BOULDER_PATTERN, MARGIN_PATTERN)
    names = [f.split()[1] for f in first[0] if f.startswith("(boulder ")]
    assert len(names) == 2
    assert [f.split()[1] for f in first[0] if f.startswith("(boulder-margin ")] == names
    # The second: the phantom's two facts retracted by name; the boulder's stay (or are
    # posted again in place of their own), as the fact base shows.
    db = FactBase()
    for asserts, retracts in boulder_posts:
        for pattern in retracts:
            db.retract(pattern)
        for fact in asserts:
            db.assert_fact(fact)
    kept = [str(r["b"]) for r in db.query("(boulder ?b ?x ?y ?r)")]
    assert len(kept) == 1 and kept[0] in names, "the phantom's fact is retracted"
    gone = next(n for n in names if n != kept[0])
    assert set(boulder_retracts(gone)) <= set(then[1])
    assert [str(r["b"]) for r in db.query("(boulder-margin ?b ?m)")] == kept
    # Each frame with a pan says where the cameras looked, replacing the last.
    views = [a for a, r in posted if SCANNED_PATTERN in r]
    assert views == [("(scanned 0 0 0 0)",), ("(scanned 0 0 0 20)",)]


# ---- walls ------------------------------------------------------------------------------------


def wall_frame(
    y_wall: float, pose: tuple[float, float, float], pan: float, rng: np.random.Generator
) -> np.ndarray:
    """A frame of an endless wall along y = ``y_wall`` (seen from below it)."""
    _, y, h = pose
    out = []
    for c in range(48):
        a = pan - FOV / 2 + FOV * (c + 0.5) / 48
        uy = math.sin(h + a)
        if uy <= 1e-6:
            continue
        rho = (y_wall - y) / uy
        if rho > 20.0:
            continue
        for _ in range(4):
            r = rho + rng.normal(0.0, 0.05 * rho)
            out.append([r * math.cos(a), r * math.sin(a), 0.5])
    return np.array(out).reshape(-1, 3)


def test_a_wall_is_a_chain_of_boulders_not_one_huge_one() -> None:
    rng = np.random.default_rng(5)
    mapper = BoulderMapper()
    # Driving east 5 m south of a wall, looking at it 60 degrees to the left, a frame a metre.
    for k in range(12):
        pose = (float(k), 0.0, 0.0)
        mapper.add_frame(wall_frame(5.0, pose, 1.05, rng), pose, 1.05)
    found = mapper.boulders()
    assert len(found) >= 4, found
    assert max(b.radius for b in found) <= 1.2
    for b in found:
        assert abs(b.y - 5.0) < 1.5, b  # on the wall, or just behind its face
    xs = sorted(b.x for b in found)
    assert xs[-1] - xs[0] > 6.0, "the chain runs along the wall"
    # The one-cluster mapper of before (no wall length) would have made one clamped circle.
    lumped = BoulderMapper(wall_length=1000.0)
    rng = np.random.default_rng(5)
    for k in range(12):
        pose = (float(k), 0.0, 0.0)
        lumped.add_frame(wall_frame(5.0, pose, 1.05, rng), pose, 1.05)
    assert max(b.radius for b in lumped.boulders()) >= 2.0


def test_a_wall_in_the_simulator_gives_no_huge_boulder() -> None:
    world = sim.world_from_toml(
        '[world]\nname = "wall"\nbounds = [-30.0, -30.0, 30.0, 30.0]\n'
        "[[wall]]\nfrom = [-10.0, 8.0]\nto = [10.0, 8.0]\nthickness = 0.3\n"
    )
    robot = sim.load_robot(DATA / "robots/robbie/robot.toml")
    program = alfa.compile_file(DATA / "robots/robbie/alfa/drive.alfa")
    run = sim.Simulation(world, robot, program, seed=3, start=(-4.0, 0.0, 0.0))
    face = run.robot
    mapper = BoulderMapper()
    pans = [0.6, 0.9, 1.2]
    for k in range(9):
        face.set_parameter("camera-pan", pans[k % 3])
        run.advance(20.0 * (k + 1))
        grabbed = face.frame()
        assert grabbed is not None
        pose = (face.sensor("_odo_x"), face.sensor("_odo_y"), face.sensor("_odo_heading"))
        mapper.add_frame(grabbed[0], pose, float(face.read("pan")))
    found = mapper.boulders()
    assert len(found) >= 3
    assert max(b.radius for b in found) <= 1.2
    assert all(abs(b.y - 8.0) < 1.6 for b in found)


# ---- bounded cost ----------------------------------------------------------------------------


SCENE = [(10.0, 3.0, 0.8), (14.0, -2.0, 0.5), (20.0, 1.0, 1.0), (6.0, -4.0, 0.6)]


def test_the_mappers_state_stays_bounded_over_a_long_drive() -> None:
    rng = np.random.default_rng(6)
    mapper = BoulderMapper()
    sizes = []
    received = 0
    # 400 frames (more than two hours of Robbie's frames): back and forth along the same 8 m,
    # scanning left, ahead and right, with two phantom points a frame.
    for k in range(400):
        leg = (k // 20) % 2
        x = 0.4 * (k % 20) if leg == 0 else 8.0 - 0.4 * (k % 20)
        pose = (x, 0.0, 0.0)
        pan = (-0.4, 0.0, 0.4)[k % 3]
        pts = circles_frame(SCENE, pose, rng, pan=pan)
        ghosts = np.column_stack(
            [rng.uniform(2.0, 15.0, 2), rng.uniform(-1.0, 1.0, 2), np.full(2, 0.5)]
        )
        frame = np.vstack([pts, ghosts])
        received += len(frame)
        mapper.add_frame(frame, pose, pan)
        if k % 50 == 49:
            mapper.boulders()
            sizes.append(mapper.points)
    # The stated bound: cluster_points per boulder believed in, plus the unconfirmed points of
    # the last `patience` frames (each frame here has at most 48 x 4 + 2 points).
    bound = mapper.cluster_points * len(SCENE) + mapper.patience * (48 * 4 + 2)
    assert max(sizes) <= bound
    assert received > 4 * max(sizes), "everything received would be far beyond it"
    found = mapper.boulders()
    assert len(found) == len(SCENE)
    for cx, cy, r in SCENE:
        b = min(found, key=lambda b: math.dist((b.x, b.y), (cx, cy)))
        assert math.dist((b.x, b.y), (cx, cy)) < 0.5 and abs(b.radius - r) < 0.4


@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    frames=st.integers(1, 40),
    cap=st.integers(20, 200),
    seed=st.integers(0, 2**31),
)
def test_no_cluster_ever_holds_more_than_its_cap(frames: int, cap: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    mapper = BoulderMapper(cluster_points=cap)
    for k in range(frames):
        pose = (0.2 * k, 0.0, 0.0)
        mapper.add_frame(circles_frame(SCENE, pose, rng), pose, 0.0)
        assert mapper.points <= cap * len(SCENE) + mapper.patience * 48 * 4


# ---- frames of a configurable size ------------------------------------------------------------


@pytest.mark.parametrize(("columns", "rows"), [(48, 4), (75, 4), (100, 10)])
def test_the_robot_file_sets_how_many_points_a_frame_carries(columns: int, rows: int) -> None:
    world = sim.world_from_toml(
        '[world]\nname = "w"\nbounds = [-30.0, -30.0, 30.0, 30.0]\n'
        "[[wall]]\nfrom = [8.0, -10.0]\nto = [8.0, 10.0]\n"
    )
    text = (DATA / "robots/robbie/robot.toml").read_text()
    text = text.replace("columns = 48 ", f"columns = {columns} ").replace(
        "rows = 4 ", f"rows = {rows} "
    )
    text = text.replace("phantoms = 2.0", "phantoms = 0.0").replace("myopia = 0.04", "myopia = 0.0")
    robot = sim.robot_from_toml(text, "robbie.toml")
    run = sim.Simulation(world, robot, None, seed=1)
    run.advance(0.5)
    source = RobotFrameSource(run.robot, lambda: (0.0, 0.0, 0.0), lambda: 0.0)
    frame = source()
    assert frame is not None and frame.pan == 0.0
    # The wall fills the whole view: every column, every row.
    assert len(frame.points) == columns * rows


# ---- posting only what changed --------------------------------------------------------------

frames_of_boulders = st.lists(
    st.dictionaries(
        st.sampled_from([f"b{k}" for k in range(1, 9)]),
        st.tuples(
            st.floats(-20.0, 20.0),
            st.floats(-20.0, 20.0),
            st.floats(0.1, 2.0),
            st.one_of(st.none(), st.floats(0.0, 3.0)),
        ),
        max_size=8,
    ),
    min_size=1,
    max_size=12,
)


@given(frames_of_boulders, st.sampled_from([0.0, 0.01, 0.2]), st.randoms(use_true_random=False))
@settings(max_examples=80, deadline=None)
def test_posting_what_changed_leaves_the_map_a_full_post_would(
    frames: list[dict[str, tuple[float, float, float, float | None]]], tolerance: float, rnd: Any
) -> None:
    # Whatever the mapper reports frame after frame (boulders appear, move a little or much,
    # change margins, fade), the navigator's reader (navigation.beliefs) finds in the fact base
    # the same boulders, by name, as if every boulder had been posted again each frame, each
    # within the tolerance of its fit (exactly, at a tolerance of 0).
    poster = ChangePoster(tolerance)
    changed, full = FactBase(), FactBase()
    full.assert_fact("(boulder b99 0 0 1)")  # left from an earlier start: the first post clears
    changed.assert_fact("(boulder b99 0 0 1)")
    last: dict[str, tuple[float, float, float, float | None]] = {}
    for wanted in frames:
        # Some boulders keep the fit they had, or move by a hair, as most do between frames.
        now = {}
        for name, value in wanted.items():
            if name in last and rnd.random() < 0.5:
                x, y, r, m = last[name]
                hair = rnd.choice([0.0, 0.004, 0.3])
                value = (x + hair, y, r, m)
            now[name] = value
        last = now
        boulders = [Boulder(n, x, y, r) for n, (x, y, r, _) in sorted(now.items())]
        margins = {n: m for n, (_, _, _, m) in now.items() if m is not None}
        asserts, retracts = poster(boulders, margins)
        for db, (a, r) in (
            (changed, (asserts, retracts)),
            (full, (boulder_facts(boulders, margins=margins), (BOULDER_PATTERN, MARGIN_PATTERN))),
        ):
            for pattern in r:
                db.retract(pattern)
            for fact in a:
                db.assert_fact(fact)
        seen, truth = believed_boulders(changed), believed_boulders(full)
        assert [b.name for b in seen] == [b.name for b in truth]
        slack = tolerance + 1e-3  # the facts' three decimals
        for b, t in zip(seen, truth, strict=True):
            assert abs(b.x - t.x) <= slack and abs(b.y - t.y) <= slack, (b, t)
            assert abs(b.radius - t.radius) <= slack, (b, t)
        got, want = boulder_margins(changed), boulder_margins(full)
        assert sorted(got) == sorted(want)
        assert all(abs(got[n] - want[n]) <= slack for n in want)
        if tolerance == 0.0:
            assert sorted(map(str, changed.facts())) == sorted(map(str, full.facts()))
        # The count of facts: never two of one boulder.
        assert len(changed.query("(boulder ?b ?x ?y ?r)")) == len(truth)


def test_a_margin_that_comes_from_zero_is_posted_however_small() -> None:
    # The reader takes a margin of 0 for none, so 0 -> 0.008 is a margin that appears, not one
    # within the 0.01 m tolerance of the last (hypothesis found it: the full post's map had
    # b7's margin, the changed post's did not).
    poster, facts = ChangePoster(0.01), FactBase()
    for margin in (0.0, 5e-84, 0.0078):  # 5e-84 is written as 0
        asserts, retracts = poster([Boulder("b7", 0.0, 0.0, 1.0)], {"b7": margin})
        for pattern in retracts:
            facts.retract(pattern)
        for fact in asserts:
            facts.assert_fact(fact)
    assert boulder_margins(facts) == {"b7": 0.008}


def test_a_bad_posting_tolerance_is_refused() -> None:
    with pytest.raises(ValueError, match="tolerance"):
        vision_process(lambda: None, tolerance=-0.1)


class _PostEverything(ChangePoster):
    """How vision posted before: every boulder, every frame that changed any."""

    def __call__(
        self, boulders: Sequence[Boulder], margins: dict[str, float]
    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        facts = boulder_facts(boulders, margins=margins)
        if facts == getattr(self, "_last", None):
            return (), ()
        self._last = facts
        return tuple(facts), (BOULDER_PATTERN, MARGIN_PATTERN)


def test_a_mission_drives_the_same_when_vision_posts_only_what_changed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # robbie/intercept's first 300 s (vision, the navigator, the aimer and the interceptor
    # reading the fact base) posting everything each frame, then only what changed: the same
    # transcript but for vision's own lines, and the same boulders in the fact base at the end.
    from atlantis.deliberative import vision
    from atlantis.missions import run_mission

    def story(run: Any) -> list[str]:
        return [line for line in run.transcript().splitlines() if "VISION" not in line]

    with monkeypatch.context() as m:
        m.setattr(vision, "ChangePoster", _PostEverything)
        before = run_mission("robbie/intercept", until=300.0)
    after = run_mission("robbie/intercept", until=300.0)
    assert story(after) == story(before)
    assert believed_boulders(after.sequencer.facts) == believed_boulders(before.sequencer.facts)
    assert len(believed_boulders(after.sequencer.facts)) >= 5

    def posted(run: Any) -> int:
        return sum(
            len(e.get("asserts", ()))
            for e in run.events
            if e["event"] == "process-result" and e.get("process") == "vision"
        )

    assert posted(after) < posted(before), "fewer facts posted"
