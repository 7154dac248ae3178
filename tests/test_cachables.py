"""Cachables (Gat 1991, 2.2.7): ``changed?`` of any expression, fact queries included, and the
laws a kept value obeys, checked with hypothesis against a model of the thesis's rule."""

from __future__ import annotations

from collections.abc import Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_sequencer_fake import new_facts

from atlantis.sequencer import (
    SchemaError,
    ScriptedBackend,
    ScriptTable,
    Sequencer,
    SequencerError,
    parse,
)

COUNT = """
(define-cachable (door-count ?hall)
  (changed? (count ?n (door ?hall ?d)))
  (:value ?n (count ?n (door ?hall ?d))))
"""


def sequencer(text: str, facts: Sequence[str] = ()) -> Sequencer:
    lib = parse.parse(text, "c.schema")
    parse.check(lib)
    db = new_facts()
    for f in facts:
        db.assert_fact(f)
    return Sequencer(lib, db, ScriptedBackend(ScriptTable()))


def computed(seq: Sequencer) -> int:
    """How many times a value was computed (a ``cachable`` event each)."""
    return sum(1 for e in seq.events if e.kind == "cachable")


def test_a_count_of_facts_recomputes_when_a_fact_arrives() -> None:
    # The case: a count about the argument, asked again after a new fact arrived.
    seq = sequencer(COUNT, ["(door main d1)"])
    assert seq.cached("door-count", ["main"]) == 1
    assert seq.cached("door-count", ["main"]) == 1
    assert computed(seq) == 1
    seq.facts.assert_fact("(door main d2)")
    assert seq.cached("door-count", ["main"]) == 2
    assert computed(seq) == 2
    seq.facts.assert_fact("(door side s1)")  # the query does not see it: kept
    assert seq.cached("door-count", ["main"]) == 2
    assert computed(seq) == 2


def test_changed_of_a_pattern_compares_its_solutions_not_their_order() -> None:
    text = """
    (define-cachable (first-door ?hall)
      (changed? (door ?hall ?d))
      (:value ?d (door ?hall ?d)))
    """
    seq = sequencer(text, ["(door main d1)"])
    assert seq.cached("first-door", ["main"]) == "d1"
    seq.facts.retract("(door main d1)")
    seq.facts.assert_fact("(door main d1)")  # the same answers again
    seq.cached("first-door", ["main"])
    assert computed(seq) == 1
    seq.facts.assert_fact("(door main d2)")
    seq.cached("first-door", ["main"])
    assert computed(seq) == 2


def test_changed_of_an_argument_recomputes_for_another_argument() -> None:
    # One kept value per cachable, as in the thesis: (changed? ?hall) is what makes a call
    # with another hall recompute; without it the kept value is returned whatever the hall.
    with_arg = "(define-cachable (c ?h) (changed? ?h) (:value ?n (count ?n (door ?h ?d))))"
    seq = sequencer(with_arg, ["(door a 1)", "(door b 1)", "(door b 2)"])
    assert [seq.cached("c", [h]) for h in ("a", "a", "b", "a")] == [1, 1, 2, 1]
    assert computed(seq) == 3
    never = "(define-cachable (c ?h) :false (:value ?n (count ?n (door ?h ?d))))"
    seq = sequencer(never, ["(door a 1)", "(door b 1)", "(door b 2)"])
    assert [seq.cached("c", [h]) for h in ("a", "b")] == [1, 1]


def test_a_cachable_called_with_the_wrong_number_of_arguments() -> None:
    seq = sequencer(COUNT)
    with pytest.raises(SequencerError, match="takes 1 arguments, given 2"):
        seq.cached("door-count", ["main", "extra"])
    bad = (
        COUNT + "(define-task t () (:method m (:steps (cached ?n door-count main extra) "
        '(say "~a" ?n))))'
    )
    lib = parse.parse(bad, "c.schema")
    with pytest.raises(SchemaError) as info:
        parse.check(lib)
    assert info.value.code == "arity"
    assert (info.value.filename, info.value.line) == ("c.schema", 5)
    assert "door-count takes 1 arguments, given 2" in info.value.message


def test_a_cachable_step_sees_new_facts_in_a_running_task() -> None:
    text = (
        COUNT
        + """
    (define-primitive pause () (:timeout 1.0))
    (define-task report ()
      (:method m (:steps (cached ?n door-count main) (say "doors ~a" ?n) (primitive pause)
                         (cached ?k door-count main) (say "doors ~a" ?k))))
    """
    )
    seq = sequencer(text, ["(door main d1)"])
    seq.add_task("report")
    seq.step(0.0)
    seq.facts.assert_fact("(door main d2)")
    for t in (1.0, 2.0):
        seq.step(t)
    assert [e.data["text"] for e in seq.events if e.kind == "say"] == ["doors 1", "doors 2"]


# ---------------------------------------------------------------------------------------------
# Laws

HALLS = ("a", "b", "c")
ACTION = st.one_of(
    st.tuples(st.just("assert"), st.sampled_from(HALLS), st.integers(0, 5)),
    st.tuples(st.just("retract"), st.sampled_from(HALLS), st.integers(0, 5)),
    st.tuples(st.just("ask"), st.sampled_from(HALLS), st.just(0)),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(ACTION, max_size=30))
def test_a_value_watched_by_changed_is_never_stale(actions: list[tuple[str, str, int]]) -> None:
    """With ``(changed? q)`` for the value's own query q, every call returns what q says now."""
    seq = sequencer(COUNT)
    for kind, hall, door in actions:
        if kind == "assert":
            seq.facts.assert_fact(f"(door {hall} d{door})")
        elif kind == "retract":
            seq.facts.retract(f"(door {hall} d{door})")
        else:
            fresh = seq.facts.compile(f"(count ?n (door {hall} ?d))").first(seq.facts, 0.0)
            assert seq.cached("door-count", [hall]) == fresh["n"]


@settings(max_examples=60, deadline=None)
@given(st.lists(ACTION, max_size=30))
def test_recomputes_exactly_when_the_expression_changed(
    actions: list[tuple[str, str, int]],
) -> None:
    """The thesis's rule as a model: a call computes iff it is the first or the watched
    expression (here the doors of hall a) differs from what it was at the last computation."""
    text = """
    (define-cachable (doors-of-a ?h)
      (changed? (door a ?d))
      (:value ?n (count ?n (door ?h ?d))))
    """
    seq = sequencer(text)
    doors: set[tuple[str, int]] = set()
    seen_at_last: frozenset[int] | None = None
    expected = 0
    for kind, hall, door in actions:
        if kind == "assert":
            seq.facts.assert_fact(f"(door {hall} d{door})")
            doors.add((hall, door))
        elif kind == "retract":
            seq.facts.retract(f"(door {hall} d{door})")
            doors.discard((hall, door))
        else:
            now = frozenset(d for h, d in doors if h == "a")
            if seen_at_last is None or now != seen_at_last:
                expected += 1
                seen_at_last = now
            seq.cached("doors-of-a", [hall])
            assert computed(seq) == expected


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(HALLS), st.floats(0.0, 5.0)), max_size=20))
def test_elapsed_time_recomputes_only_past_its_bound(calls: list[tuple[str, float]]) -> None:
    text = "(define-cachable (c ?h) (> (elapsed-time) 10.0) (:value ?n (count ?n (door ?h ?d))))"
    seq = sequencer(text)
    now, last, expected = 0.0, None, 0
    for hall, dt in calls:
        now += dt
        seq.step(now)
        if last is None or now - last > 10.0:
            expected, last = expected + 1, now
        seq.cached("c", [hall])
        assert computed(seq) == expected
