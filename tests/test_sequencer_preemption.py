"""Preemption (issue 15): an interruption takes only the subtree that holds the contested
resource, its state machine goes NONE -> CLEANING_UP -> WAITING -> NONE, and a deliberative
process of an interrupted subtree is stopped by the sequencer and started again on resumption."""

from __future__ import annotations

from test_sequencer_bin import make, run

from atlantis.sequencer.records import Interruption

SCHEMA = """
(define-primitive drive-along () (:timeout 50.0) (:resources drive))
(define-primitive look () (:timeout 50.0) (:resources camera))
(define-primitive dodge () (:timeout 50.0) (:resources drive))
(define-primitive park () (:timeout 50.0) (:resources drive))
(define-task drive-leg () (:method go (:steps (primitive drive-along))
                                      (:cleanup (primitive park))))
(define-task watch () (:method go (:steps (primitive look))))
(define-task tour ()
  (:method both (:steps (subtask drive-leg :go :as leg) (subtask watch :go :as eyes)
                        (wait leg) (wait eyes))))
(define-task avoid () (:priority 5) (:method go (:steps (primitive dodge))))
"""
SCRIPT = {
    "primitive": [
        {"name": "drive-along", "outcomes": [{"after": 6.0}]},
        {"name": "look", "outcomes": [{"after": 10.0}]},
        {"name": "dodge", "outcomes": [{"after": 1.0}]},
        {"name": "park", "outcomes": [{"after": 1.0}]},
    ]
}


def test_an_interruption_takes_only_the_subtree_holding_the_resource() -> None:
    seq = make(SCHEMA, SCRIPT)
    run(seq, until=40.0, add={0.0: ("tour", 0.0), 2.0: ("avoid", 5.0)})
    events = seq.events
    [interrupt] = [e for e in events if e.kind == "interrupt"]
    assert interrupt.data["task"] == "drive-leg"  # not the top-level tour
    ends = [(e.data["primitive"], e.data["outcome"]) for e in events if e.kind == "primitive-end"]
    assert ("drive-along", "terminated") in ends
    assert ("look", "terminated") not in ends  # the sibling subtree went on watching
    assert ("look", "completed") in ends
    kinds = [e.kind for e in events if e.kind in ("interrupt", "interrupted", "resume")]
    assert kinds == ["interrupt", "interrupted", "resume"]
    # the clean-up (park) ran before the interrupter's dodge took the drive
    starts = [e.data["primitive"] for e in events if e.kind == "primitive-start"]
    assert starts.index("park") < starts.index("dodge")
    assert all(t.interrupted.state is Interruption.NONE for t in seq.tasks)
    assert not seq.report  # everything ended well: the leg resumed and drove on


def test_the_interruption_state_machine_goes_through_its_states() -> None:
    seq = make(SCHEMA, SCRIPT)
    seen: list[Interruption] = []
    now = 0.0
    while now <= 40.0:
        if now == 2.0:
            seq.add_task("avoid", (), 5.0)
        if now == 0.0:
            seq.add_task("tour")
        seq.step(now)
        legs = [t for t in seq.tasks if t.schema.name == "drive-leg"]
        state = legs[0].interrupted.state if legs else Interruption.NONE
        if not seen or seen[-1] is not state:
            seen.append(state)
        now += 0.5
    assert seen == [
        Interruption.NONE,
        Interruption.CLEANING_UP,
        Interruption.WAITING,
        Interruption.NONE,
    ]


def test_an_interrupted_process_is_stopped_and_started_again() -> None:
    schema = """
    (define-primitive drive-along () (:timeout 50.0) (:resources drive))
    (define-primitive dodge () (:timeout 50.0) (:resources drive))
    (define-task leg () (:method go (:steps (start-process planner :as plan)
                                            (primitive drive-along))))
    (define-task avoid () (:priority 5) (:method go (:steps (primitive dodge))))
    """
    script = {
        "primitive": [
            {"name": "drive-along", "outcomes": [{"after": 6.0}]},
            {"name": "dodge", "outcomes": [{"after": 1.0}]},
        ],
        "process": [{"name": "planner", "outcomes": [{"after": 30.0}]}],
    }
    seq = make(schema, script)
    run(seq, until=60.0, add={0.0: ("leg", 0.0), 2.0: ("avoid", 5.0)})
    processes = [
        (e.kind, e.data.get("outcome", "")) for e in seq.events if e.kind.startswith("process-")
    ]
    started, stopped = ("process-start", ""), ("process-end", "terminated")
    assert processes[:3] == [started, stopped, started]
    kinds = [e.kind for e in seq.events]
    second_start = [i for i, k in enumerate(kinds) if k == "process-start"][1]
    assert kinds.index("resume") < second_start  # started again with the resumed tree
