"""The navigator's belief reader keeps its answers only while the fact base is unchanged: after
any sequence of posts and retractions it answers what a fresh read of the facts answers."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis.facts import FactBase
from atlantis.navigation.beliefs import (
    BeliefReader,
    believed_boulders,
    boulder_margins,
    given_spins,
)

NAMES = ("b1", "b2", "b3", "mark-1")

_post = st.builds(
    lambda name, x, r: f"(boulder {name} {x} 1.5 {r})",
    st.sampled_from(NAMES),
    st.integers(-20, 20),
    st.sampled_from(("0.5", "1.25", "0.0")),
)
_mark = st.builds(lambda name: f"(impassable {name} 3.0 4.0 0.8)", st.sampled_from(NAMES))
_margin = st.builds(lambda name: f"(boulder-margin {name} 0.4)", st.sampled_from(NAMES))
_spin = st.builds(
    lambda name, d: f"(spin {name} {d})",
    st.sampled_from(NAMES),
    st.sampled_from(("clockwise", "counterclockwise")),
)
_retract = st.sampled_from(
    (
        "(boulder ?_ ?_ ?_ ?_)",
        "(impassable ?_ ?_ ?_ ?_)",
        "(boulder-margin ?_ ?_)",
        "(spin ?_ ?_)",
        "(boulder b1 ?_ ?_ ?_)",
    )
)
_change = st.one_of(
    st.tuples(st.just("assert"), st.one_of(_post, _mark, _margin, _spin)),
    st.tuples(st.just("retract"), _retract),
    st.tuples(st.just("read"), st.just("")),
)


@settings(max_examples=150, deadline=None)
@given(st.lists(_change, max_size=30))
def test_the_reader_answers_what_a_fresh_read_answers(changes: list[tuple[str, str]]) -> None:
    db = FactBase()
    reader = BeliefReader()
    for kind, text in changes:
        if kind == "assert":
            db.assert_fact(text)
        elif kind == "retract":
            db.retract(text)
        assert reader.boulders(db) == believed_boulders(db)
        assert reader.margins(db) == boulder_margins(db)
        assert reader.spins(db) == given_spins(db)


def test_an_answer_is_kept_while_nothing_changes_and_callers_cannot_spoil_it() -> None:
    db = FactBase()
    db.assert_fact("(boulder b1 1.0 2.0 0.5)")
    reader = BeliefReader()
    first = reader.boulders(db)
    first.clear()
    assert [b.name for b in reader.boulders(db)] == ["b1"]
    db.assert_fact("(boulder b2 4.0 2.0 0.5)")
    assert [b.name for b in reader.boulders(db)] == ["b1", "b2"]


class _Uncounted:
    """A fact source without a generation: read every time."""

    def __init__(self) -> None:
        self.rows: list[dict[str, object]] = []

    def query(self, query: str) -> list[dict[str, object]]:
        return list(self.rows) if query.startswith("(boulder ?") else []


def test_a_fact_source_that_does_not_count_its_changes_is_read_every_time() -> None:
    facts = _Uncounted()
    reader = BeliefReader()
    assert reader.boulders(facts) == []
    facts.rows.append({"?name": "b1", "?x": 1.0, "?y": 2.0, "?radius": 0.5})
    assert [b.name for b in reader.boulders(facts)] == ["b1"]
