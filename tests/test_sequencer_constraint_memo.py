"""A task's constraint answer is kept while the fact base says no answer can have changed
(``FactBase.generation`` and ``next_expiry``): hypothesis laws that this gives the decisions of
testing every cycle, over random facts (with and without lifetimes), retractions, steps that
change facts in the middle of a cycle, subtasks that inherit constraints, and time that jumps
past expiries."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st
from test_sequencer_fake import new_facts

from atlantis.sequencer import ScriptedBackend, ScriptTable, Sequencer, parse, transcript

SCHEMA = """
(define-primitive watch (?src) (:timeout 1000.0))
(define-task gather (?src)
  (:constraints (and (rock-count ?src ?n) (> ?n 0) (not (blocked ?src))))
  (:succeed (done ?src))
  (:method go (:steps (say "gather ~a" ?src) (subtask haul ?src))))
(define-task haul (?src)
  (:constraints (not (jammed ?src)))
  (:method carry (:steps (say "haul ~a" ?src) (primitive watch ?src) (assert (hauled ?src)))))
(define-task toggle (?a ?b)
  (:method flip (:steps (retract (blocked ?a)) (assert (blocked ?b)) (say "flip ~a ~a" ?a ?b))))
"""

SOURCES = ["s0", "s1"]
LIFETIMES = [None, None, 0.0, 0.01, 0.02, 0.05]


@dataclass(frozen=True)
class Op:
    """One thing that happens between two cycles."""

    kind: str  # "assert", "retract", "task", "step"
    text: str = ""
    lifetime: float | None = None  # of an asserted fact
    dt: float = 0.0  # the time a step advances
    priority: float | None = None  # of a task


def _fact(draw: st.DrawFn) -> str:
    src = draw(st.sampled_from(SOURCES))
    return draw(
        st.sampled_from(
            [
                f"(rock-count {src} {draw(st.integers(0, 2))})",
                f"(blocked {src})",
                f"(blocked {src})",
                f"(jammed {src})",
                f"(done {src})",
            ]
        )
    )


@st.composite
def op(draw: st.DrawFn) -> Op:
    kind = draw(st.sampled_from(["assert"] * 3 + ["retract"] + ["task"] * 2 + ["step"] * 4))
    if kind == "assert":
        return Op("assert", _fact(draw), draw(st.sampled_from(LIFETIMES)))
    if kind == "retract":
        src = draw(st.sampled_from([*SOURCES, "?_"]))
        pred = draw(st.sampled_from(["rock-count", "blocked", "jammed"]))
        return Op("retract", f"({pred} {src}{' ?_' if pred == 'rock-count' else ''})")
    if kind == "task":
        if draw(st.booleans()):
            return Op("task", f"gather {draw(st.sampled_from(SOURCES))}")
        a, b = draw(st.permutations(SOURCES))
        return Op("task", f"toggle {a} {b}", priority=draw(st.sampled_from([None, 5.0])))
    return Op("step", dt=draw(st.sampled_from([0.0, 0.005, 0.01, 0.01, 0.03, 0.2])))


def _sequencer(track_changes: bool, preamble: bool = True) -> Sequencer:
    table = ScriptTable.from_mapping(
        {"primitive": [{"name": "watch", "outcomes": [{"after": 0.02}, {"after": 0.04}]}]},
        "primitive",
        "<memo>",
    )
    seq = Sequencer(parse.parse(SCHEMA, "memo.schema"), new_facts(), ScriptedBackend(table))
    seq._tracks_changes = track_changes  # False: the base is treated as one without a count
    # Where every run starts: both sources have rocks and are blocked, a gather task waits for
    # each (so a toggle ahead of it in the bin unblocks it in the middle of a cycle).
    if preamble:
        seq.facts.assert_fact("(rock-count s0 1) (rock-count s1 1) (blocked s0) (blocked s1)")
        for src in SOURCES:
            seq.add_task("gather", [src])
    return seq


def _apply(seq: Sequencer, o: Op, now: float) -> None:
    if o.kind == "assert":
        seq.facts.assert_fact(o.text, time=now, lifetime=o.lifetime)
    elif o.kind == "retract":
        seq.facts.retract(o.text)
    elif o.kind == "task":
        name, *args = o.text.split()
        seq.add_task(name, args, o.priority)


def _fresh(seq: Sequencer, t: Any) -> bool:
    """The constraints asked now, with nothing kept."""
    db, now = seq.facts, seq.now
    return all(
        seq.queries.compile(template, bindings).holds(db, now)
        for template, bindings in t.constraints.templates
    )


OPS = st.lists(op(), min_size=1, max_size=60)
EXAMPLES = int(os.environ.get("SEQ_EXAMPLES", "200"))  # as test_sequencer_properties.py


@settings(max_examples=EXAMPLES, deadline=None)
@given(OPS)
def test_a_kept_answer_is_the_answer_of_asking_again(ops: list[Op]) -> None:
    """Before and after every cycle, and after every change of the facts, every unfinished
    task's kept constraint answer equals its constraints asked afresh."""
    seq = _sequencer(track_changes=True)
    now = 0.0
    for o in ops:
        if o.kind == "step":
            now += o.dt
            seq.now = max(seq.now, now)  # the answer at the time the next cycle will ask
            for t in seq.tasks:
                assert seq._constraints_hold(t) == _fresh(seq, t), (o, t.label)
            seq.step(now)
        else:
            _apply(seq, o, now)
        for t in seq.tasks:
            assert seq._constraints_hold(t) == _fresh(seq, t), (o, t.label)


@settings(max_examples=EXAMPLES, deadline=None)
@given(OPS)
def test_keeping_answers_changes_no_decision(ops: list[Op]) -> None:
    """The same run with answers kept and with every constraint asked every cycle: the same
    transcript, event for event."""
    runs = []
    for track in (True, False):
        seq = _sequencer(track)
        now = 0.0
        for o in ops:
            if o.kind == "step":
                now += o.dt
                seq.step(now)
            else:
                _apply(seq, o, now)
        seq.step(now + 1.0)  # past every lifetime
        runs.append((transcript.jsonl(seq.events), transcript.text(seq.events)))
    assert runs[0] == runs[1]


def test_an_expiry_unblocks_a_task_with_no_change_of_the_facts() -> None:
    """A blocking fact with a lifetime: the task starts in the first cycle after it expires,
    though no fact was asserted or retracted in between."""
    seq = _sequencer(track_changes=True, preamble=False)
    seq.facts.assert_fact("(rock-count s0 1)", time=0.0)
    seq.facts.assert_fact("(blocked s0)", time=0.0, lifetime=0.05)
    seq.add_task("gather", ["s0"])
    generation = seq.facts.generation
    started = []
    for k in range(10):
        seq.step(k * 0.01)
        started.append(any(e.kind == "task-start" for e in seq.events if e.time == k * 0.01))
    assert seq.facts.generation > generation  # only the task's own steps changed facts
    assert started.index(True) == 6  # live at 0.05, stale at 0.06
    assert math.isinf(seq.facts.next_expiry(0.06))


def test_a_step_that_unblocks_a_later_task_does_so_in_the_same_cycle() -> None:
    """A task ahead in the bin's order retracts the fact that blocks one behind it: the one
    behind starts in that cycle, as it would had its constraints been asked afresh."""
    seq = _sequencer(track_changes=True, preamble=False)
    seq.facts.assert_fact("(rock-count s1 1) (blocked s1)")
    seq.add_task("gather", ["s1"])
    seq.step(0.0)
    seq.step(0.01)
    assert not any(e.kind == "task-start" for e in seq.events if e.data.get("task") == "gather")
    toggle = seq.add_task("toggle", ["s1", "s2"], priority=5.0)
    seq.step(0.02)
    starts = [e.data["task"] for e in seq.events if e.kind == "task-start" and e.time == 0.02]
    assert starts[:2] == ["toggle", "gather"], starts
    assert toggle.status.value == "succeeded"
