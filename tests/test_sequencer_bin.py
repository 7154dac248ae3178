"""The task bin: priorities, methods and failures, resources and the Wesson Oil problem,
interruption and resumption, constraints, processes, cachables and the ALFA back end."""

from __future__ import annotations

from typing import Any

import pytest
from test_sequencer_fake import new_facts

from atlantis.sequencer import (
    AlfaBackend,
    SchemaError,
    ScriptedBackend,
    ScriptedProcesses,
    ScriptTable,
    Sequencer,
    SequencerError,
    TaskStatus,
    parse,
)


def make(
    text: str, script: dict[str, Any] | None = None, facts: list[str] | None = None
) -> Sequencer:
    lib = parse.parse(text, "test.schema")
    parse.check(lib)
    db = new_facts()
    for f in facts or []:
        db.assert_fact(f)
    script = script or {}
    prims = ScriptedBackend(ScriptTable.from_mapping(script, "primitive", "<script>"))
    procs = ScriptedProcesses(ScriptTable.from_mapping(script, "process", "<script>"))
    return Sequencer(lib, db, prims, procs)


def run(
    seq: Sequencer,
    until: float = 100.0,
    period: float = 0.5,
    add: dict[float, tuple[str, float]] | None = None,
) -> None:
    now = 0.0
    pending = dict(add or {})
    while now <= until:
        for at in sorted(pending):
            if at <= now:
                name, prio = pending.pop(at)
                seq.add_task(name, (), prio)
        seq.step(now)
        if seq.idle and not pending:
            return
        now += period


def kinds(seq: Sequencer, *names: str) -> list[tuple[str, str]]:
    out = []
    for e in seq.events:
        if e.kind in names:
            label = e.data.get("primitive") or e.data.get("process") or e.data.get("task") or ""
            out.append((e.kind, str(label)))
    return out


WESSON = """
(define-primitive fry () (:timeout 100.0) (:resources stove))
(define-primitive turn-off-stove () (:timeout 10.0) (:resources stove))
(define-primitive drive-to-hospital () (:timeout 100.0) (:resources stove))
(define-task fry-chicken ()
  (:method fry
    (:steps (assert (frying)) (primitive fry) (assert (fried)))
    (:cleanup (when (frying) (primitive turn-off-stove)))))
(define-task hospital ()
  (:method go (:steps (primitive drive-to-hospital))))
"""
WESSON_SCRIPT = {
    "primitive": [
        {"name": "fry", "outcomes": [{"after": 10.0}]},
        {"name": "turn-off-stove", "outcomes": [{"after": 2.0}]},  # several cycles
        {"name": "drive-to-hospital", "outcomes": [{"after": 3.0}]},
    ]
}


def test_wesson_oil_cleanup_runs_before_the_interrupter_and_the_task_resumes() -> None:
    seq = make(WESSON, WESSON_SCRIPT)
    run(seq, add={0.0: ("fry-chicken", 1.0), 2.0: ("hospital", 5.0)})
    got = kinds(
        seq,
        "primitive-start",
        "primitive-end",
        "interrupt",
        "cleanup-start",
        "cleanup-end",
        "interrupted",
        "resume",
        "task-end",
    )
    assert got == [
        ("primitive-start", "fry"),
        ("interrupt", "fry-chicken"),
        ("primitive-end", "fry"),  # terminated
        ("cleanup-start", "fry-chicken"),
        ("primitive-start", "turn-off-stove"),
        ("primitive-end", "turn-off-stove"),
        ("cleanup-end", "fry-chicken"),
        ("interrupted", "fry-chicken"),
        ("primitive-start", "drive-to-hospital"),
        ("primitive-end", "drive-to-hospital"),
        ("task-end", "hospital"),
        ("resume", "fry-chicken"),
        ("primitive-start", "fry"),  # the interrupted step again, same method
        ("primitive-end", "fry"),
        ("task-end", "fry-chicken"),
    ]
    stove = [e for e in seq.events if e.data.get("primitive") == "turn-off-stove"]
    start, stop = (
        next(e for e in stove if e.kind == k) for k in ("primitive-start", "primitive-end")
    )
    assert stop.time - start.time == pytest.approx(2.0)  # the clean-up took cycles
    assert all(t.status is TaskStatus.SUCCEEDED for t in seq.tasks)
    assert not seq.report
    # progress kept: (frying) was asserted once, before the interruption
    assert sum(1 for e in seq.events if e.kind == "assert" and e.data["fact"] == "(frying)") == 1


def test_the_cleanup_depends_on_the_situation() -> None:
    text = WESSON.replace("(assert (frying)) ", "")
    seq = make(text, WESSON_SCRIPT)
    run(seq, add={0.0: ("fry-chicken", 1.0), 2.0: ("hospital", 5.0)})
    assert ("primitive-start", "turn-off-stove") not in kinds(seq, "primitive-start")


def test_a_lower_priority_taker_fails_at_once_cognizantly() -> None:
    seq = make(WESSON, WESSON_SCRIPT)
    run(seq, add={0.0: ("hospital", 5.0), 1.0: ("fry-chicken", 1.0)})
    assert seq.report, "the failure must reach the top-level report"
    [chain] = [f.chain() for f in seq.report if f.what == "(fry-chicken)"]
    assert "no applicable method left" in chain[0]
    assert any("resource stove is held" in line for line in chain)
    assert ("interrupt", "hospital") not in kinds(seq, "interrupt")


def test_methods_in_priority_order_then_failure_to_parent_with_chain() -> None:
    text = """
    (define-primitive p (?x) (:timeout 5.0))
    (define-task child ()
      (:method second (:priority 1) (:steps (primitive p 2)))
      (:method first (:priority 9) (:steps (primitive p 1)))
      (:method never (:when (impossible)) (:steps (primitive p 3))))
    (define-task parent () (:method only (:steps (subtask child))))
    """
    script = {
        "primitive": [
            {"name": "p", "args": [1], "outcomes": [{"result": "failed", "reason": "bump"}]},
            {"name": "p", "args": [2], "outcomes": [{"result": "failed", "reason": "stuck"}]},
        ]
    }
    seq = make(text, script)
    seq.add_task("parent")
    run(seq)
    args = [e.data["args"] for e in seq.events if e.kind == "primitive-start"]
    assert args == [[1], [2]]
    [failure] = seq.report
    chain = failure.chain()
    assert chain[0].startswith("(parent)") and "no applicable method left" in chain[0]
    assert any("stuck" in line for line in chain)
    assert seq.tasks[0].status is TaskStatus.FAILED


def test_a_method_unless_failed_is_left_out_after_those_failures_only() -> None:
    # Robbie's recovery: after a collision it recovers and goes again; held at the fuel
    # reserve there is nothing to recover, and the task fails at once, saying why.
    text = """
    (define-primitive go () (:fail (out-of-fuel (> 0 1))) (:timeout 5.0))
    (define-primitive note () (:timeout 1.0))
    (define-task trip ()
      (:succeed (arrived))
      (:method drive (:steps (primitive go) (assert (arrived))))
      (:method recover (:priority -1) (:unless-failed out-of-fuel timeout)
        (:steps (primitive note))))
    (define-task mission () (:method only (:steps (subtask trip))))
    """

    def trip(outcomes: list[dict[str, Any]]) -> Sequencer:
        script = {
            "primitive": [
                {"name": "go", "outcomes": outcomes},
                {"name": "note", "outcomes": [{"result": "succeeded", "after": 0.5}]},
            ]
        }
        seq = make(text, script)
        seq.add_task("mission")
        run(seq)
        return seq

    def failed(r: str) -> dict[str, Any]:
        return {"result": "failed", "reason": r, "after": 1.0}

    # Two collisions, each recovered from, then the way: the recovery ran twice.
    seq = trip([failed("collision"), failed("collision"), {"result": "succeeded"}])
    starts = [e.data["primitive"] for e in seq.events if e.kind == "primitive-start"]
    assert starts == ["go", "note", "go", "note", "go"]
    assert not seq.report
    # A collision, recovered from; then out of fuel, the last try, reported to the root.
    seq = trip([failed("collision"), failed("out-of-fuel")])
    starts = [e.data["primitive"] for e in seq.events if e.kind == "primitive-start"]
    assert starts == ["go", "note", "go"]
    [failure] = seq.report
    chain = failure.chain()
    assert "no applicable method left" in chain[0]
    assert chain[-1] == "primitive go: out-of-fuel"
    # Either name keeps it out; and a new try after a recovery is not held to an old failure.
    seq = trip([failed("timeout")])
    assert [e.data["primitive"] for e in seq.events if e.kind == "primitive-start"] == ["go"]


def test_unless_failed_needs_a_failure_name() -> None:
    for clause, code in (
        ("(:unless-failed)", "missing_argument"),
        ("(:unless-failed 3)", "expected_symbol"),
        ("(:unless-failed a) (:unless-failed b)", "duplicate_clause"),
    ):
        with pytest.raises(SchemaError) as err:
            parse.parse(f'(define-task t () (:method m {clause} (:steps (say "x"))))', "bad.schema")
        assert err.value.code == code, clause
        assert "bad.schema:1:" in str(err.value), str(err.value)
    # A name no primitive or fail step gives is a typo the check catches, with the names it knows.
    lib = parse.parse(
        "(define-primitive p () (:fail (out-of-fuel (> 1 0))) (:timeout 1.0))\n"
        "(define-task t () (:method m (:unless-failed out-of-fule) (:steps (primitive p))))",
        "typo.schema",
    )
    with pytest.raises(SchemaError) as err:
        parse.check(lib)
    assert err.value.code == "unknown_failure"
    assert "typo.schema:2:" in str(err.value) and "out-of-fuel" in str(err.value), str(err.value)
    for known in ("out-of-fuel", "timeout"):
        parse.check(
            parse.parse(
                "(define-primitive p () (:fail (out-of-fuel (> 1 0))) (:timeout 1.0))\n"
                f"(define-task t () (:method m (:unless-failed {known}) (:steps (primitive p))))",
                "ok.schema",
            )
        )
    parse.check(
        parse.parse(
            "(define-task t () (:method a (:steps (fail stuck)))"
            " (:method b (:unless-failed stuck) (:steps (fail stuck))))",
            "ok.schema",
        )
    )


def test_constraints_are_inherited_by_subtasks() -> None:
    text = """
    (define-primitive p () (:timeout 5.0))
    (define-task child () (:method m (:steps (primitive p))))
    (define-task parent ()
      (:constraints (power on))
      (:method m (:steps (subtask child))))
    """
    seq = make(text, {}, facts=["(power on)"])
    seq.add_task("parent")
    seq.step(0.0)  # the child is in the bin now
    seq.facts.retract("(power on)")
    for i in range(2, 10):
        seq.step(i * 0.5)
    assert ("primitive-start", "p") not in kinds(seq, "primitive-start")
    seq.facts.assert_fact("(power on)")
    for i in range(10, 20):
        seq.step(i * 0.5)
    assert seq.idle and not seq.report


def test_overlapping_activities_go_wait_and_stop() -> None:
    text = """
    (define-primitive move () (:timeout 50.0) (:resources drive))
    (define-primitive aim () (:timeout 50.0) (:resources camera))
    (define-task look-around ()
      (:method m (:steps (primitive move :go :as mover)
                         (primitive aim)
                         (stop mover)
                         (assert (looked)))))
    """
    script = {
        "primitive": [
            {"name": "move", "outcomes": [{"after": 30.0}]},
            {"name": "aim", "outcomes": [{"after": 2.0}]},
        ]
    }
    seq = make(text, script)
    seq.add_task("look-around")
    statuses = []
    now = 0.0
    while not seq.idle:
        seq.step(now)
        statuses.append(seq.robot_status())
        now += 0.5
    assert "MOVING" in statuses and statuses[-1] == "STOPPED"
    ends = [
        (e.data["primitive"], e.data["outcome"]) for e in seq.events if e.kind == "primitive-end"
    ]
    assert ends == [("aim", "completed"), ("move", "terminated")]


def test_processes_post_facts_and_can_be_stopped() -> None:
    text = """
    (define-task plan ()
      (:method m (:steps (start-process planner :as p)
                         (start-process forever :as f)
                         (wait p)
                         (stop-process f))))
    """
    script = {
        "process": [
            {"name": "planner", "outcomes": [{"after": 3.0, "assert": ["(plan go-home)"]}]},
            {"name": "forever", "outcomes": [{"after": 1e9}]},
        ]
    }
    seq = make(text, script)
    seq.add_task("plan")
    run(seq)
    assert seq.facts.holds("(plan go-home)")
    ends = [(e.data["process"], e.data["outcome"]) for e in seq.events if e.kind == "process-end"]
    assert ends == [("planner", "completed"), ("forever", "terminated")]


def test_cachables_recompute_on_changed_elapsed_and_external() -> None:
    text = """
    (define-cachable (door-estimate ?hall)
      (or (changed? ?hall) (> (elapsed-time) 10.0) recompute-doors?)
      (:value ?n (count ?n (door ?hall ?d))))
    """
    flag = {"now": False}
    lib = parse.parse(text, "c.schema")
    db = new_facts()
    db.assert_fact("(door main d1)")
    seq = Sequencer(
        lib, db, ScriptedBackend(ScriptTable()), externals={"recompute-doors?": lambda: flag["now"]}
    )
    assert seq.cached("door-estimate", ["main"]) == 1
    db.assert_fact("(door main d2)")
    seq.step(5.0)
    assert seq.cached("door-estimate", ["main"]) == 1  # cached
    flag["now"] = True
    assert seq.cached("door-estimate", ["main"]) == 2  # external condition
    flag["now"] = False
    db.assert_fact("(door main d3)")
    seq.step(11.0)
    assert seq.cached("door-estimate", ["main"]) == 2
    seq.step(16.0)
    assert seq.cached("door-estimate", ["main"]) == 3  # elapsed time
    seq.reset_cachable("door-estimate")
    db.assert_fact("(door main d4)")
    assert seq.cached("door-estimate", ["main"]) == 4
    with pytest.raises(SequencerError):
        seq.cached("nothing")


class FakeRobot:
    """A robot face whose channels the test sets."""

    def __init__(self) -> None:
        self.channels: dict[str, Any] = {"odo-x": 0.0, "blocked": False}
        self.enabled: set[str] = set()
        self.params: dict[str, float] = {}

    def read(self, name: str) -> Any:
        return self.channels[name]

    def enable(self, module: str) -> None:
        self.enabled.add(module)

    def disable(self, module: str) -> None:
        self.enabled.discard(module)

    def set_parameter(self, name: str, value: float) -> None:
        self.params[name] = value


def test_alfa_backend_enables_sets_monitors_and_disables() -> None:
    text = """
    (define-primitive forward (?d)
      (:enable cruise)
      (:parameters (cruise-speed (* 0.1 ?d)))
      (:succeed (>= (- odo-x (start odo-x)) ?d))
      (:fail (blocked blocked))
      (:resources drive))
    (define-task go (?d) (:method m (:steps (primitive forward ?d))))
    """
    lib = parse.parse(text, "a.schema")
    robot = FakeRobot()
    robot.channels["odo-x"] = 5.0
    seq = Sequencer(lib, new_facts(), AlfaBackend(robot))
    seq.add_task("go", [2.0])
    seq.step(0.0)
    assert robot.enabled == {"cruise"} and robot.params == {"cruise-speed": pytest.approx(0.2)}
    robot.channels["odo-x"] = 6.0
    seq.step(1.0)
    assert not seq.idle
    robot.channels["odo-x"] = 7.5
    seq.step(2.0)
    seq.step(2.5)
    assert seq.idle and not seq.report and robot.enabled == set()

    seq2 = Sequencer(lib, new_facts(), AlfaBackend(robot))
    seq2.add_task("go", [2.0])
    seq2.step(0.0)
    robot.channels["blocked"] = True
    seq2.step(1.0)
    seq2.step(1.5)
    assert seq2.report and "blocked" in " ".join(seq2.report[0].chain())


def test_an_interrupted_go_activity_is_restarted_on_resumption() -> None:
    text = """
    (define-primitive move () (:timeout 50.0) (:resources drive))
    (define-primitive aim () (:timeout 50.0) (:resources camera))
    (define-primitive photograph () (:timeout 50.0) (:resources camera))
    (define-task survey ()
      (:method m (:steps (primitive aim :go :as aimer) (primitive move) (wait aimer))))
    (define-task snap () (:method m (:steps (primitive photograph))))
    """
    script = {
        "primitive": [
            {"name": "move", "outcomes": [{"after": 4.0}]},
            {"name": "aim", "outcomes": [{"after": 6.0}]},
            {"name": "photograph", "outcomes": [{"after": 1.0}]},
        ]
    }
    seq = make(text, script)
    run(seq, add={0.0: ("survey", 0.0), 1.0: ("snap", 3.0)})
    starts = [e.data["primitive"] for e in seq.events if e.kind == "primitive-start"]
    assert starts == ["aim", "move", "photograph", "aim", "move"]
    assert seq.idle and not seq.report


def test_a_timeout_is_a_named_failure_and_method_resources_are_reserved() -> None:
    text = """
    (define-primitive slow () (:timeout 2.0))
    (define-primitive drive () (:timeout 9.0) (:resources wheels))
    (define-task careful ()
      (:method hold-the-wheels (:resources wheels) (:steps (primitive slow) (primitive drive))))
    (define-task rival () (:method go (:steps (primitive drive))))
    """
    script = {
        "primitive": [
            {"name": "slow", "outcomes": [{"after": 50.0}]},
            {"name": "drive", "outcomes": [{"after": 1.0}]},
        ]
    }
    seq = make(text, script)
    seq.add_task("careful", (), 0.0)
    seq.step(0.0)
    seq.add_task("rival", (), 0.0)
    seq.step(0.5)  # the wheels are reserved by careful's method: rival fails at once
    rival = [f for f in seq.report if f.what == "(rival)"]
    assert rival and "resource wheels is held by task of (careful)" in rival[0].chain()[-1]
    for i in range(2, 12):
        seq.step(i * 0.5)
    [careful] = [f for f in seq.report if f.what == "(careful)"]
    assert careful.chain()[-1] == "primitive slow: timeout"
    assert "wheels" not in seq.reservations


def test_go_subtasks_run_beside_the_method_which_ends_when_they_have() -> None:
    text = """
    (define-primitive move () (:timeout 50.0) (:resources drive))
    (define-primitive aim () (:timeout 50.0) (:resources camera))
    (define-task look () (:method m (:steps (primitive aim))))
    (define-task roam ()
      (:method m (:steps (subtask look :go :as looker) (primitive move) (wait looker)
                         (subtask look :go))))
    (define-task broken () (:method m (:steps (fail "no camera"))))
    (define-task hopeful ()
      (:method m (:steps (subtask broken :go) (primitive move))))
    """
    script = {
        "primitive": [
            {"name": "move", "outcomes": [{"after": 2.0}]},
            {"name": "aim", "outcomes": [{"after": 3.0}]},
        ]
    }
    seq = make(text, script)
    seq.add_task("roam")
    run(seq)
    starts = [(e.time, e.data["primitive"]) for e in seq.events if e.kind == "primitive-start"]
    assert [p for _, p in starts] == ["move", "aim", "aim"]
    assert abs(starts[0][0] - starts[1][0]) <= 0.5  # side by side: the move does not wait
    roam_end = next(e for e in seq.events if e.kind == "task-end" and e.data["task"] == "roam")
    last_aim = [e for e in seq.events if e.kind == "primitive-end"][-1]
    assert roam_end.time >= last_aim.time and not seq.report

    seq2 = make(text, script)
    seq2.add_task("hopeful")
    run(seq2)
    [failure] = seq2.report
    assert any("no camera" in line for line in failure.chain())


def test_a_tasks_identity_is_fixed_and_its_state_grouped_by_concern() -> None:
    """A task's id, schema, arguments, parent, depth, priority and constraints cannot be
    reassigned; what changes lives in one record per concern, each starting empty."""
    text = """
    (define-primitive move () (:timeout 50.0) (:resources drive))
    (define-task roam (?where) (:method m (:steps (primitive move))))
    """
    seq = make(text, {"primitive": [{"name": "move", "outcomes": [{"after": 2.0}]}]})
    t = seq.add_task("roam", ["hall"])
    for name in ("id", "schema", "args", "parent", "depth", "priority", "constraints"):
        with pytest.raises(AttributeError, match="fixed"):
            setattr(t, name, getattr(t, name))
    assert t.progress.bindings == {"where": "hall"} and t.progress.method is None
    assert not t.holdings.activities and not t.cleanup.running
    seq.step(0.0)
    assert t.progress.method is not None and t.progress.method.name == "m"
    assert set(t.holdings.activities) and t.holdings.activities["move"].active
    assert seq.holders["drive"] is t.holdings.activities["move"]
