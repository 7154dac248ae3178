"""The corridor topology planner of Experiment 4: the encoding, its Python side and the recorder."""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atlantis.deliberative.asp import PlannerError, encoding_path
from atlantis.deliberative.corridor_planner import (
    CorridorPlan,
    centimetres,
    corridor_facts,
    generate_corridor_instance,
    plan_corridors,
    plan_facts,
    unknown_ground_distances,
)
from atlantis.deliberative.corridors import (
    Boulder,
    Corridor,
    CorridorInstance,
    CorridorInstanceError,
    CorridorMap,
    CorridorRecorder,
    Transition,
    corridor_instance_toml,
    load_corridor_instance,
    write_corridor_instance,
)
from atlantis.resources import data_root

INSTANCES = data_root() / "planners" / "asp" / "instances"
DETOUR = INSTANCES / "corridor_detour.toml"


# ---- independent checks --------------------------------------------------------------------


def demanded_spins(instance: CorridorInstance, name: str, direction: str) -> dict[str, str]:
    """The spins a pass through the corridor demands, from the geometry of the drive: a boulder
    on the robot's left is passed on its right (counterclockwise), one on its right clockwise."""
    c = instance.map.corridor(name)
    (x0, y0), (x1, y1) = (c.entry, c.exit) if direction == "forward" else (c.exit, c.entry)
    out = {}
    for b in (instance.map.boulder(c.left), instance.map.boulder(c.right)):
        z = (x1 - x0) * (b.y - y0) - (y1 - y0) * (b.x - x0)
        assert z != 0
        out[b.name] = "counterclockwise" if z > 0 else "clockwise"
    return out


def leg_cost(instance: CorridorInstance, ways: dict[tuple[str, str], float], p: str, q: str):
    """The cheapest leg from point p to point q, recomputed from the instance: (cost, ground)."""
    options = []
    for t in instance.map.transitions:
        a, b = f"{t.origin}.{t.origin_end}", f"{t.target}.{t.target_end}"
        if {a, b} == {p, q} and a != b:
            options.append((centimetres(t.distance), "recorded"))
    same = "." in p and "." in q and p.split(".")[0] == q.split(".")[0]
    if (p, q) in ways and not same:
        factor = centimetres(instance.unknown_penalty)
        options.append((centimetres(ways[(p, q)]) * factor // 100, "unknown"))
    # At equal cost the planner reports recorded ground.
    return min(options, key=lambda o: (o[0], o[1] != "recorded")) if options else None


def cheapest_route(instance: CorridorInstance) -> int | None:
    """Dijkstra over (point, corridors driven): legs and corridors alternate, each corridor once,
    and a route whose corridors demand two spins of one boulder is refused."""
    ways = unknown_ground_distances(instance)
    corridors = {c.name: c for c in instance.map.corridors}
    tie = itertools.count()
    heap: list[tuple[int, int, str, frozenset[tuple[str, str]]]] = [
        (0, next(tie), "start", frozenset())
    ]
    seen = set()
    while heap:
        cost, _, here, used = heapq.heappop(heap)
        if here == "goal":
            return cost
        if (here, used) in seen:
            continue
        seen.add((here, used))
        spins: dict[str, str] = {}
        for name, direction in used:
            spins.update(demanded_spins(instance, name, direction))
        driven = {name for name, _ in used}
        targets = ["goal"] + [
            f"{n}.{e}" for n in corridors if n not in driven for e in ("entry", "exit")
        ]
        for q in targets:
            leg = leg_cost(instance, ways, here, q)
            if leg is None:
                continue
            if q == "goal":
                heapq.heappush(heap, (cost + leg[0], next(tie), "goal", used))
                continue
            name, end = q.split(".")
            direction = "forward" if end == "entry" else "backward"
            new = demanded_spins(instance, name, direction)
            if any(spins.get(b, s) != s for b, s in new.items()):
                continue
            far = f"{name}.{'exit' if end == 'entry' else 'entry'}"
            length = centimetres(corridors[name].length)
            heapq.heappush(
                heap, (cost + leg[0] + length, next(tie), far, used | {(name, direction)})
            )
    return None


def check_route(instance: CorridorInstance, plan: CorridorPlan) -> int:
    """The route is connected from start to goal, alternates legs and corridors, each step costs
    what the instance says, and the spins are those its corridors demand. Its recomputed cost."""
    ways = unknown_ground_distances(instance)
    assert plan.route[0].origin == "start"
    assert plan.route[-1].target == "goal"
    total = 0
    demanded: dict[str, str] = {}
    for i, step in enumerate(plan.route):
        if i > 0:
            assert step.origin == plan.route[i - 1].target
        assert step.kind == ("leg" if i % 2 == 0 else "corridor")
        if step.kind == "leg":
            assert leg_cost(instance, ways, step.origin, step.target) == (step.cost, step.ground)
        else:
            assert step.corridor is not None and step.direction is not None
            c = instance.map.corridor(step.corridor)
            ends = (f"{c.name}.entry", f"{c.name}.exit")
            assert (step.origin, step.target) == (
                ends if step.direction == "forward" else ends[::-1]
            )
            assert step.cost == centimetres(math.dist(c.entry, c.exit))
            for b, s in demanded_spins(instance, c.name, step.direction).items():
                assert demanded.setdefault(b, s) == s, f"boulder {b} given both spins"
        total += step.cost
    assert plan.spins == demanded
    names = [s.corridor for s in plan.route if s.kind == "corridor"]
    assert len(names) == len(set(names))
    return total


# ---- the detour of figures 5.4-9 and 5.4-10 -------------------------------------------------


def test_detour_prefers_the_recorded_corridors() -> None:
    instance = load_corridor_instance(DETOUR)
    plan = plan_corridors(instance)
    assert plan.optimal
    assert plan.corridors == [("c3", "backward"), ("c2", "backward"), ("c1", "backward")]
    assert plan.cost == 2400 == check_route(instance, plan)
    direct = centimetres(unknown_ground_distances(instance)[("start", "goal")])
    # The unknown way round the east end is shorter, but not once its risk is priced in.
    assert direct < sum(s.cost for s in plan.route if s.ground == "recorded") + 500
    assert direct * 150 // 100 > plan.cost
    assert plan.cost == cheapest_route(instance)
    assert plan.models == tuple(sorted(plan.models, reverse=True))
    assert plan.models[-1] == plan.cost


def test_detour_with_unknown_ground_as_good_as_known_takes_the_shorter_way() -> None:
    instance = dataclasses.replace(load_corridor_instance(DETOUR), unknown_penalty=1.0)
    plan = plan_corridors(instance)
    assert [(s.kind, s.origin, s.target, s.ground) for s in plan.route] == [
        ("leg", "start", "goal", "unknown")
    ]
    assert plan.spins == {}
    assert plan.cost == centimetres(unknown_ground_distances(instance)[("start", "goal")])
    assert plan.cost == cheapest_route(instance)
    assert plan.cost < 2150  # the recorded west way at penalty 1.0


def test_spins_follow_the_direction_of_travel() -> None:
    home = load_corridor_instance(DETOUR)
    back = plan_corridors(home)
    # Driving c2 backward (south), g1 (west) is on the robot's right: it passes g1's left.
    assert back.spins["g1"] == "clockwise"
    assert back.spins["m1"] == "counterclockwise"
    out = plan_corridors(dataclasses.replace(home, start=home.goal, goal=home.start))
    assert out.corridors == [("c1", "forward"), ("c2", "forward"), ("c3", "forward")]
    flip = {"clockwise": "counterclockwise", "counterclockwise": "clockwise"}
    assert set(out.spins) == set(back.spins)
    assert all(out.spins[b] == flip[s] for b, s in back.spins.items())
    check_route(home, back)


def test_plan_facts_for_the_sequencer() -> None:
    plan = plan_corridors(load_corridor_instance(DETOUR))
    facts = plan_facts(plan)
    assert facts[:3] == [
        "(corridor-route 1 c3 backward)",
        "(corridor-route 2 c2 backward)",
        "(corridor-route 3 c1 backward)",
    ]
    assert "(spin g1 clockwise)" in facts and "(spin m1 counterclockwise)" in facts
    assert facts[-1] == "(corridor-route-cost 2400)"
    from atlantis.facts import FactBase

    db = FactBase()
    db.assert_fact(" ".join(facts))
    assert db.query("(spin h1 ?s)") == [{"s": "counterclockwise"}]


def test_a_boulder_is_never_given_both_spins(tmp_path: Path) -> None:
    # b sits between corridors ab and bc, both recorded heading north; a (cheap, recorded)
    # transition joins ab's exit to bc's entry. Driving both north would pass b on both sides.
    boulders = (
        Boulder("a", -2.0, 0.0, 0.5),
        Boulder("b", 0.0, 0.0, 0.5),
        Boulder("c", 2.0, 0.0, 0.5),
    )
    corridors = (
        Corridor("ab", "a", "b", (-1.0, -0.5), (-1.0, 0.5)),
        Corridor("bc", "b", "c", (1.0, -0.5), (1.0, 0.5)),
    )
    transitions = (Transition("ab", "bc", 1.0),)
    instance = CorridorInstance(
        CorridorMap(boulders, corridors, transitions), (-1.0, -2.0), (1.0, 2.0), 10.0
    )
    plan = plan_corridors(instance)
    check_route(instance, plan)
    assert {c for c, _ in plan.corridors} != {"ab", "bc"}
    assert plan.cost == cheapest_route(instance)
    # Without the integrity constraint the conflicting route is cheaper: the constraint binds.
    text = encoding_path("corridor").read_text(encoding="utf-8")
    rule = ":- spin(B,clockwise), spin(B,counterclockwise)."
    assert rule in text
    loose = tmp_path / "loose.lp"
    loose.write_text(text.replace(rule, ""), encoding="utf-8")
    unconstrained = plan_corridors(instance, encoding=loose)
    assert unconstrained.corridors == [("ab", "forward"), ("bc", "forward")]
    assert unconstrained.cost < plan.cost


def gadget(angle: float, dx: float, dy: float, hop: float, penalty: float, flip: bool):
    """The three boulders a, b, c of the test above, turned by ``angle`` and moved, with a
    recorded hop of ``hop`` metres from ab's exit to bc's entry (or exit, when ``flip``)."""

    def at(x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(angle), math.sin(angle)
        return (round(c * x - s * y + dx, 2), round(s * x + c * y + dy, 2))

    boulders = tuple(Boulder(n, *at(x, 0.0), 0.5) for n, x in (("a", -2.0), ("b", 0.0), ("c", 2.0)))
    corridors = (
        Corridor("ab", "a", "b", at(-1.0, -0.5), at(-1.0, 0.5)),
        Corridor("bc", "b", "c", at(1.0, -0.5), at(1.0, 0.5)),
    )
    end = "exit" if flip else "entry"
    transitions = (Transition("ab", "bc", hop, "exit", end),)
    return CorridorInstance(
        CorridorMap(boulders, corridors, transitions), at(-1.0, -2.0), at(1.0, 2.0), penalty
    )


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(0.0, 2 * math.pi),
    dx=st.floats(-5.0, 5.0),
    dy=st.floats(-5.0, 5.0),
    hop=st.floats(0.2, 8.0),
    penalty=st.sampled_from([1.0, 1.5, 3.0, 10.0]),
    flip=st.booleans(),
)
def test_routes_round_a_shared_boulder_match_a_spin_aware_dijkstra(
    angle: float, dx: float, dy: float, hop: float, penalty: float, flip: bool
) -> None:
    instance = gadget(angle, dx, dy, hop, penalty, flip)
    plan = plan_corridors(instance)
    assert check_route(instance, plan) == plan.cost == cheapest_route(instance)


# ---- generated instances ------------------------------------------------------------------


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 100_000),
    corridors=st.integers(1, 5),
    boulders=st.integers(4, 14),
    transitions=st.integers(0, 3),
    penalty=st.sampled_from([1.0, 1.2, 1.5, 2.0, 4.0]),
)
def test_generated_instances_get_the_cheapest_consistent_route(
    seed: int, corridors: int, boulders: int, transitions: int, penalty: float
) -> None:
    instance = generate_corridor_instance(
        seed,
        boulders=boulders,
        corridors=corridors,
        transitions=transitions,
        unknown_penalty=penalty,
        shared=0.5,
    )
    plan = plan_corridors(instance)
    assert plan.optimal
    assert check_route(instance, plan) == plan.cost
    assert cheapest_route(instance) == plan.cost


def test_generation_and_planning_are_reproducible_byte_for_byte() -> None:
    a = generate_corridor_instance(11, corridors=5)
    b = generate_corridor_instance(11, corridors=5)
    assert corridor_instance_toml(a) == corridor_instance_toml(b)
    assert corridor_facts(a) == corridor_facts(b)
    assert plan_facts(plan_corridors(a)) == plan_facts(plan_corridors(b))
    assert corridor_instance_toml(generate_corridor_instance(12)) != corridor_instance_toml(a)


def test_instances_round_trip_through_toml(tmp_path: Path) -> None:
    instance = generate_corridor_instance(5, corridors=4, transitions=3)
    path = tmp_path / "i.toml"
    write_corridor_instance(instance, path, comment="a test")
    assert load_corridor_instance(path) == instance


@pytest.mark.parametrize("name", ["corridor_random_1", "corridor_random_2"])
def test_shipped_random_instances_plan(name: str) -> None:
    instance = load_corridor_instance(INSTANCES / f"{name}.toml")
    plan = plan_corridors(instance)
    assert plan.optimal and plan.corridors
    assert check_route(instance, plan) == plan.cost


def test_unknown_ground_goes_round_known_boulders() -> None:
    rock = Boulder("r", 0.0, 0.0, 1.0)
    instance = CorridorInstance(CorridorMap((rock,)), (-3.0, 0.0), (3.0, 0.0))
    around = unknown_ground_distances(instance)[("start", "goal")]
    # Round a circle of radius 1 from 3 m either side: tangents and an arc.
    exact = 2 * math.sqrt(8) + (math.pi - 2 * math.acos(1 / 3))
    assert exact < around < exact * 1.05
    clear = dataclasses.replace(instance, goal=(-3.0, 5.0))
    assert unknown_ground_distances(clear)[("start", "goal")] == pytest.approx(5.0)


# ---- the recorder --------------------------------------------------------------------------


def drive(recorder: CorridorRecorder, points: list[tuple[float, float]], rocks, step=0.05):
    """Feed the recorder poses every ``step`` metres along the polyline."""
    for (x0, y0), (x1, y1) in itertools.pairwise(points):
        n = max(1, round(math.dist((x0, y0), (x1, y1)) / step))
        for i in range(n):
            recorder.observe(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n, rocks)
    recorder.observe(*points[-1], rocks)


PAIR_A = [Boulder("a1", 0.0, 1.0, 0.4), Boulder("a2", 0.0, -1.0, 0.4)]
PAIR_B = [Boulder("b1", 5.0, 1.0, 0.4), Boulder("b2", 5.0, -1.0, 0.4)]


def test_recorder_records_a_drive_between_two_boulders() -> None:
    recorder = CorridorRecorder(max_gap=1.5, band=0.5)
    drive(recorder, [(-3.0, 0.1), (3.0, 0.1)], PAIR_A)
    (c,) = recorder.map.corridors
    assert (c.name, c.left, c.right) == ("c_a1_a2", "a1", "a2")
    assert c.entry[0] == pytest.approx(-0.5, abs=0.06) and c.entry[1] == pytest.approx(0.1)
    assert c.exit[0] == pytest.approx(0.5, abs=0.06)
    assert recorder.map.transitions == ()
    assert {b.name for b in recorder.map.boulders} == {"a1", "a2"}


def test_recorder_ignores_a_single_boulder_a_wide_gap_and_a_turn_back() -> None:
    recorder = CorridorRecorder(max_gap=1.5)
    drive(recorder, [(-3.0, 0.0), (3.0, 0.0)], [Boulder("s", 0.0, 1.0, 0.5)])
    wide = [Boulder("w1", 10.0, 2.0, 0.4), Boulder("w2", 10.0, -2.0, 0.4)]  # gap 3.2 m
    drive(recorder, [(7.0, 0.0), (13.0, 0.0)], wide)
    # Into the band between a1 and a2 and back out the way it came.
    drive(recorder, [(-3.0, 0.0), (-0.2, 0.0), (-3.0, 0.0)], PAIR_A)
    assert recorder.map.corridors == ()
    assert recorder.map.transitions == ()


def test_recorder_records_the_transition_with_the_distance_driven() -> None:
    recorder = CorridorRecorder()
    way = [(-3.0, 0.0), (2.0, 0.0), (2.5, 3.0), (3.0, 0.0), (8.0, 0.0)]
    drive(recorder, way, [*PAIR_A, *PAIR_B])
    a, b = recorder.map.corridors
    (t,) = recorder.map.transitions
    assert (t.origin, t.origin_end, t.target, t.target_end) == (a.name, "exit", b.name, "entry")
    # From a's exit (x = 0.5) to b's entry (x = 4.5) by way of the excursion north.
    driven = (2.0 - a.exit[0]) + 2 * math.hypot(0.5, 3.0) + (b.entry[0] - 3.0)
    assert t.distance == pytest.approx(driven, abs=1e-6)
    assert t.distance > math.dist(a.exit, b.entry) + 5


def test_recorder_knows_a_corridor_driven_again_the_other_way() -> None:
    recorder = CorridorRecorder()
    drive(
        recorder,
        [(-3.0, 0.0), (3.0, 0.0), (3.0, 4.0), (-3.0, 4.0), (-3.0, 0.2), (3.0, 0.2)],
        PAIR_A,
    )
    drive(recorder, [(3.0, 0.2), (3.0, -0.2), (-3.0, -0.2)], PAIR_A)
    (c,) = recorder.map.corridors
    assert c.entry[0] < c.exit[0]  # first driven eastward
    ends = {(t.origin_end, t.target_end) for t in recorder.map.transitions}
    # Out of the exit and back into the entry (the loop), out of the exit and into the exit.
    assert ends == {("exit", "entry"), ("exit", "exit")}


def test_recorded_outbound_trip_plans_the_way_home() -> None:
    truth = load_corridor_instance(DETOUR)
    recorder = CorridorRecorder()
    outbound = [(0.0, 0.0), (-2.1, 2.8), (-3.6, 5.7), (-6.0, 8.0), (-6.0, 9.0), (0.0, 17.0)]

    def seen(x: float, y: float) -> list[Boulder]:
        return [b for b in truth.map.boulders if math.dist((x, y), (b.x, b.y)) < 6.0]

    for (x0, y0), (x1, y1) in itertools.pairwise(outbound):
        n = round(math.dist((x0, y0), (x1, y1)) / 0.05)
        for i in range(n):
            x, y = x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n
            recorder.observe(x, y, seen(x, y))
    recorder.observe(0.0, 17.0, seen(0.0, 17.0))
    names = [c.name for c in recorder.map.corridors]
    assert names == ["c_h1_h2", "c_g1_m1", "c_r1_r2"]
    assert len(recorder.map.transitions) == 2
    home = CorridorInstance(recorder.map, (0.0, 17.0), (0.0, 0.0), 1.5)
    plan = plan_corridors(home)
    assert [c for c, _ in plan.corridors] == names[::-1]
    assert {d for _, d in plan.corridors} == {"backward"}
    assert plan.cost == check_route(home, plan) == cheapest_route(home)


# ---- errors -------------------------------------------------------------------------------


def test_malformed_toml_names_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('start = [0.0, 0.0]\ngoal = [1.0, 1.0]\n[[boulder]]\nname = "b1\n', "utf-8")
    with pytest.raises(CorridorInstanceError) as err:
        load_corridor_instance(bad)
    assert err.value.file == str(bad) and err.value.line == 4
    assert f"{bad}:4" in str(err.value)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("start = [0.0, 0.0]\ngoal = [1.0]\n", 2, "expected a point"),
        ("goal = [1.0, 1.0]\n", 1, "missing 'start'"),
        (
            'start = [0.0, 0.0]\ngoal = [1.0, 1.0]\n\n[[boulder]]\nname = "b1"\nat = [0, 0]\n'
            "radius = -1\n",
            7,
            "positive radius",
        ),
        (
            'start = [0, 0]\ngoal = [1, 1]\n[[boulder]]\nname = "b1"\nat = [0, 1]\nradius = 0.4\n'
            '[[boulder]]\nname = "b2"\nat = [0, -1]\nradius = 0.4\n[[corridor]]\nname = "c1"\n'
            'left = "b1"\nright = "b9"\nentry = [-0.5, 0]\nexit = [0.5, 0]\n',
            14,
            "known boulder",
        ),
        (
            'start = [0, 0]\ngoal = [1, 1]\n[[boulder]]\nname = "b1"\nat = [0, 1]\nradius = 0.4\n'
            '[[boulder]]\nname = "b2"\nat = [0, -1]\nradius = 0.4\n[[corridor]]\nname = "c1"\n'
            'left = "b2"\nright = "b1"\nentry = [-0.5, 0]\nexit = [0.5, 0]\n',
            13,
            "lies right of entry->exit, expected left",
        ),
        (
            "start = [0, 0]\ngoal = [1, 1]\nunknown_penalty = 0.5\n",
            3,
            "expected a number from 1 to 10",
        ),
    ],
)
def test_invalid_instances_name_the_line_and_what_was_expected(
    tmp_path: Path, text: str, line: int, words: str
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(text, "utf-8")
    with pytest.raises(CorridorInstanceError) as err:
        load_corridor_instance(bad)
    assert err.value.line == line, str(err.value)
    assert words in str(err.value)
    assert str(err.value).startswith(f"{bad}:{line}:")


def test_an_encoding_with_a_syntax_error_names_its_file_and_line(tmp_path: Path) -> None:
    broken = tmp_path / "broken.lp"
    broken.write_text("point(start).\nleg(P,Q) :- point(P) point(Q).\n", "utf-8")
    with pytest.raises(PlannerError) as err:
        plan_corridors(load_corridor_instance(DETOUR), encoding=broken)
    assert err.value.file == str(broken)
    assert err.value.line == 2


def test_docstring_examples() -> None:
    import doctest

    import atlantis.deliberative.corridor_planner
    import atlantis.deliberative.corridors

    for module in (atlantis.deliberative.corridors, atlantis.deliberative.corridor_planner):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0
