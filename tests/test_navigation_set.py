"""The schema step that changes a running primitive's parameter channel, ``(set label channel
value)``: how the sequencer moves a running navigation primitive's goal (docs/sequencer.md)."""

from __future__ import annotations

from typing import Any

import pytest

from atlantis.facts import FactBase
from atlantis.sequencer import (
    AlfaBackend,
    SchemaError,
    ScriptedBackend,
    ScriptTable,
    Sequencer,
    parse,
)

SCHEMA = """
(define-primitive go (?x)
  (:parameters (goal-x ?x) (speed 0.1))
  (:succeed (>= position goal-x))
  (:timeout 600.0)
  (:resources drive))

(define-primitive pause (?s)
  (:succeed (>= (- current-real-time (start current-real-time)) ?s)))

(define-task move (?x ?x2)
  (:method m
    (:steps (primitive go ?x :go :as trip)
            (primitive pause 2.0)
            (set trip goal-x ?x2)
            (wait trip))))

(define-task wrong-label ()
  (:method m (:steps (primitive pause 1.0 :as p) (set nowhere goal-x 1.0))))

(define-task wrong-channel ()
  (:method m (:steps (primitive go 5.0 :go :as trip) (set trip brakes 1.0))))

(define-task not-a-number ()
  (:method m (:steps (primitive go 5.0 :go :as trip) (set trip goal-x "far"))))
"""


class Cart:
    """A robot face: a cart at ``position`` moving 1 m a second toward nothing in particular;
    parameter channels are stored, and the clock is the sequencer's."""

    def __init__(self) -> None:
        self.channels: dict[str, float] = {"position": 0.0, "current-real-time": 0.0, "goal-x": 0.0}
        self.log: list[tuple[str, float]] = []

    def read(self, name: str) -> Any:
        return self.channels[name]

    def enable(self, module: str) -> None:
        pass

    def disable(self, module: str) -> None:
        pass

    def set_parameter(self, name: str, value: float) -> None:
        self.channels[name] = value
        self.log.append((name, value))


def run(task: str, args: list[float], backend: Any) -> Sequencer:
    lib = parse.parse(SCHEMA, "set.schema")
    parse.check(lib)
    seq = Sequencer(lib, FactBase(), backend, None)
    seq.add_task(task, args, 0)
    now = 0.0
    while not seq.idle and now < 60.0:
        if isinstance(backend, AlfaBackend):
            backend.robot.channels["current-real-time"] = now  # type: ignore[attr-defined]
            backend.robot.channels["position"] = now  # type: ignore[attr-defined]
        seq.step(now)
        now += 0.5
    return seq


def test_set_changes_the_goal_the_running_primitive_succeeds_at() -> None:
    cart = Cart()
    seq = run("move", [30.0, 6.0], AlfaBackend(cart))
    assert not seq.report, [f.chain() for f in seq.report]
    # Set once by the initiator, then by the step, while the primitive ran; it then succeeded
    # at the new goal (6 m at 1 m/s), long before the old one (30 m).
    assert ("goal-x", 30.0) in cart.log and cart.log[-1] == ("goal-x", 6.0)
    ends = [e for e in seq.events if e.kind == "primitive-end" and e.data["primitive"] == "go"]
    assert ends[0].data["outcome"] == "completed" and ends[0].time < 10.0
    sets = [e for e in seq.events if e.kind == "set-parameter"]
    assert [(e.data["channel"], e.data["value"]) for e in sets] == [("goal-x", 6.0)]


def scripted() -> ScriptedBackend:
    """GO takes ten seconds, the rest one."""
    script = {"primitive": [{"name": "go", "outcomes": [{"result": "succeeded", "after": 10.0}]}]}
    return ScriptedBackend(ScriptTable.from_mapping(script, "primitive", "<script>"))


def test_the_scripted_back_end_takes_the_value() -> None:
    seq = run("move", [30.0, 6.0], scripted())
    assert not seq.report
    sets = [e for e in seq.events if e.kind == "set-parameter"]
    assert [(e.data["channel"], e.data["value"]) for e in sets] == [("goal-x", 6.0)]


@pytest.mark.parametrize(
    ("task", "why"),
    [
        ("wrong-label", "no running primitive nowhere"),
        ("wrong-channel", "go has no parameter brakes"),
        ("not-a-number", "is not a number"),
    ],
)
def test_a_set_that_cannot_be_done_fails_the_step(task: str, why: str) -> None:
    seq = run(task, [], scripted())
    assert seq.report and why in " ".join(seq.report[0].chain())


def test_set_takes_a_label_a_channel_and_a_value() -> None:
    for text in ("(set trip goal-x)", "(set trip goal-x 1.0 2.0)", '(set "trip" goal-x 1.0)'):
        with pytest.raises(SchemaError):
            parse.parse(f"(define-task t () (:method m (:steps {text})))", "bad.schema")
