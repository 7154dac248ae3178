"""The laws the long runs' speed rests on: a predicate's generation (``FactBase.generation_of``)
moves with its facts and with nothing else, so what is read from those facts may be kept while
it stands; and what the navigator keeps (the believed map, rebuilt from the whole map only when
it changes) is what it would build afresh."""

from __future__ import annotations

import math
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st
from test_navigation import Face

from atlantis.facts import FactBase
from atlantis.navigation import Navigator
from atlantis.navigation.beliefs import BOULDER_QUERY, BeliefReader, Boulder
from atlantis.navigation.navigator import NavigatorConfig

PREDICATES = ("boulder", "robot-at", "spin")

_op = st.one_of(
    st.tuples(
        st.just("assert"),
        st.sampled_from(PREDICATES),
        st.integers(0, 3),
        st.floats(0.0, 20.0, allow_nan=False),
        st.one_of(st.none(), st.sampled_from([1.0, 5.0])),
    ),
    st.tuples(
        st.just("retract"), st.sampled_from(PREDICATES), st.one_of(st.none(), st.integers(0, 3))
    ),
    st.tuples(st.just("expire"), st.floats(0.0, 30.0, allow_nan=False)),
    st.tuples(st.just("clear")),
)


def _apply(db: FactBase, op: tuple[Any, ...]) -> None:
    if op[0] == "assert":
        _, pred, arg, time, lifetime = op
        db.assert_fact(f"({pred} a{arg})", time=time, lifetime=lifetime)
    elif op[0] == "retract":
        _, pred, arg = op
        db.retract(f"({pred} {'?_' if arg is None else f'a{arg}'})")
    elif op[0] == "expire":
        db.expire(op[1])
    else:
        db.clear()


def _answers(db: FactBase, pred: str) -> tuple[tuple[str, ...], ...]:
    """What queries of ``pred`` alone answer, at times before, among and after the expiries."""
    return tuple(
        tuple(sorted(str(r["x"]) for r in db.query(f"({pred} ?x)", t))) for t in (0.0, 4.0, 30.0)
    )


@settings(max_examples=150, deadline=None)
@given(st.lists(_op, max_size=300))
def test_a_generation_of_stands_only_while_its_predicates_answers_do(
    ops: list[tuple[Any, ...]],
) -> None:
    # The robot's position and the spins change all the time; the boulders seldom. Any
    # generation of a predicate met twice must come with the same answers (retractions leave
    # holes, and 300 changes compact the base several times over).
    db = FactBase()
    seen: dict[tuple[str, int], tuple[tuple[str, ...], ...]] = {}
    for op in [("assert", "boulder", 0, 0.0, None), *ops]:
        _apply(db, op)
        for pred in PREDICATES:
            token = db.generation_of(pred)
            answers = _answers(db, pred)
            assert seen.setdefault((pred, token), answers) == answers, (pred, op)
        assert db.generation_of(*PREDICATES) == max(db.generation_of(p) for p in PREDICATES)
        assert db.generation_of("ROBOT-AT") == db.generation_of("robot-at"), "folded as facts are"


class _CountingBase:
    """A fact base that counts its boulder queries (what a reader of the map costs)."""

    def __init__(self) -> None:
        self.inner = FactBase()
        self.boulder_reads = 0

    @property
    def generation(self) -> int:
        return self.inner.generation

    def generation_of(self, *predicates: str) -> int:
        return self.inner.generation_of(*predicates)

    def query(self, query: str, now: float = 0.0) -> list[dict[str, object]]:
        self.boulder_reads += query == BOULDER_QUERY
        return self.inner.query(query, now)


def test_the_map_is_not_read_again_for_the_robots_moves() -> None:
    facts = _CountingBase()
    for k in range(300):
        facts.inner.assert_fact(f"(boulder b{k} {k} {k % 7} 0.5)")
    reader = BeliefReader()
    for step in range(500):
        facts.inner.retract("(robot-at ?_ ?_)")
        facts.inner.assert_fact(f"(robot-at {step * 0.1} 0)", time=step * 0.5)
        assert len(reader.boulders(facts)) == 300
    assert facts.boulder_reads == 1, "500 moves of the robot, one reading of 300 boulders"
    facts.inner.assert_fact("(boulder b300 1 1 0.5)")
    assert len(reader.boulders(facts)) == 301 and facts.boulder_reads == 2


class _Face(Face):
    """The navigation tests' robot face, with an orbiter feed of martians."""

    def __init__(self) -> None:
        super().__init__()
        self.reports: list[tuple[str, float, float, float]] = []

    def martians(self) -> list[tuple[str, float, float, float]]:
        return list(self.reports)


_change = st.one_of(
    st.tuples(st.just("boulder"), st.integers(0, 5), st.floats(-10, 10), st.floats(0.1, 2.0)),
    st.tuples(st.just("forget"), st.integers(0, 5)),
    st.tuples(st.just("margin"), st.integers(0, 5), st.floats(0.0, 3.0)),
    st.tuples(st.just("impassable"), st.integers(0, 5), st.floats(-10, 10)),
    st.tuples(st.just("move"), st.floats(-10, 10)),
    st.tuples(st.just("grow"), st.integers(0, 5), st.floats(0.0, 1.0)),
    st.tuples(st.just("mark"), st.sampled_from(["b1", "bump1", "martian-m1"]), st.floats(-5, 5)),
    st.tuples(st.just("martian"), st.sampled_from(["m1", "m2", "b2"]), st.floats(-10, 10)),
    st.tuples(st.just("forget-marks")),
    st.tuples(st.just("turn"), st.sampled_from(["b0", "b1", "martian-m1"]), st.booleans()),
    st.tuples(st.just("given"), st.sampled_from(["b0", "b1"]), st.booleans()),
)


@settings(max_examples=100, deadline=None)
@given(st.lists(_change, max_size=40), st.sampled_from([0.0, 1.0]))
def test_the_navigators_kept_map_is_the_map_built_afresh(
    changes: list[tuple[Any, ...]], cap: float
) -> None:
    config = NavigatorConfig(max_margin=cap, check_margin=cap / 2, martian_clearance=1.0)
    face = _Face()
    facts = FactBase()
    nav = Navigator(face, config)
    now = 0.0
    for change in changes:
        kind = change[0]
        if kind == "boulder":
            facts.retract(f"(boulder b{change[1]} ?_ ?_ ?_)")
            facts.assert_fact(f"(boulder b{change[1]} {change[2]} 3 {change[3]})")
        elif kind == "forget":
            facts.retract(f"(boulder b{change[1]} ?_ ?_ ?_)")
        elif kind == "margin":
            facts.retract(f"(boulder-margin b{change[1]} ?_)")
            facts.assert_fact(f"(boulder-margin b{change[1]} {change[2]})")
        elif kind == "impassable":
            facts.assert_fact(f"(impassable i{change[1]} {change[2]} -3 0.8)")
        elif kind == "move":
            facts.retract("(robot-at ?_ ?_)")
            facts.assert_fact(f"(robot-at {change[1]} 0)")
        elif kind == "grow":
            nav.growth[f"b{change[1]}"] = change[2]
        elif kind == "mark":
            nav.marks.append(Boulder(change[1], change[2], 1.0, 0.8, sensed=True))
        elif kind == "martian":
            now += 30.0
            face.reports = [r for r in face.reports if r[0] != change[1]]
            face.reports.append((change[1], change[2], -1.0, now))
        elif kind == "turn":
            # The strategic planner, or a recovery path, turns a spin the navigator chose.
            nav.spins[change[1]] = "clockwise" if change[2] else "counterclockwise"
        elif kind == "given":
            facts.retract(f"(spin {change[1]} ?_)")
            facts.assert_fact(
                f"(spin {change[1]} {'clockwise' if change[2] else 'counterclockwise'})"
            )
        else:
            nav.marks = nav.marks[1:]
        nav.last_update = now
        for margin in (None, cap / 2):
            fresh = Navigator(face, config)
            fresh.growth, fresh.marks = dict(nav.growth), list(nav.marks)
            fresh.martian_feed.tracks, fresh.last_update = dict(nav.martian_feed.tracks), now
            fresh.spins = dict(nav.spins)
            kept = nav.obstacles(facts, margin)
            built = fresh.obstacles(facts, margin)
            assert kept == built
            assert [b.name for b in kept] == sorted(b.name for b in kept)
            assert all(math.isfinite(b.radius) for b in kept)
            # The field over the kept map, its modifiers partly kept from the last call, pulls
            # as the one built afresh does, to the last bit.
            pose, goal = (-12.0, 0.5, 0.0), (12.0, 0.0)
            field_kept = nav.field(pose, goal, kept, facts)
            field_built = fresh.field(pose, goal, built, facts)
            assert nav.spins == fresh.spins
            near = [(b.x + b.radius + 0.4, b.y + 0.2) for b in kept]
            for x, y in [(-12.0, 0.5), (0.0, 3.0), (5.0, -3.0), *near]:
                # repr: the same bits, NaN (inside a boulder) included
                pulled = field_kept.gradient(x, y, 0.0)
                assert repr(pulled) == repr(field_built.gradient(x, y, 0.0))
