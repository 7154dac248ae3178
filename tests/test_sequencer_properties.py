"""Properties of the task bin over random task sets and failure schedules (hypothesis):
no resource is ever held by two activities; every interrupted task's clean-up runs exactly once
before the interrupter proceeds; every failure reaches a handler or the top-level report; the
run is deterministic."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from hypothesis import example, given, settings
from hypothesis import strategies as st
from test_sequencer_fake import new_facts

from atlantis.sequencer import ScriptedBackend, ScriptTable, Sequencer, parse, transcript

RESOURCES = ["drive", "camera", "arm"]


@dataclass
class Scenario:
    """Schema text, a script and when each top-level task enters the bin."""

    schema: str
    script: dict[str, Any]
    arrivals: list[tuple[float, str, float]]


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    n_prims = draw(st.integers(2, 5))
    prims = []
    script: list[dict[str, Any]] = []
    for i in range(n_prims):
        res = draw(st.lists(st.sampled_from(RESOURCES), max_size=2, unique=True))
        prims.append(f"(define-primitive p{i} () (:timeout 50.0) (:resources {' '.join(res)}))")
        outcomes = draw(
            st.lists(
                st.fixed_dictionaries(
                    {
                        "result": st.sampled_from(["succeeded", "succeeded", "failed"]),
                        "after": st.sampled_from([0.5, 1.0, 2.0, 3.5]),
                    }
                ),
                min_size=1,
                max_size=4,
            )
        )
        script.append({"name": f"p{i}", "outcomes": outcomes})
    prims.append("(define-primitive stop-all () (:timeout 5.0) (:resources drive))")
    script.append(
        {"name": "stop-all", "outcomes": [{"after": draw(st.sampled_from([0.5, 1.5, 2.5]))}]}
    )
    tasks = []
    arrivals = []
    n_tasks = draw(st.integers(1, 4))
    for k in range(n_tasks):
        methods = []
        for j in range(draw(st.integers(1, 2))):
            parts = []
            for s in range(draw(st.integers(1, 3))):
                if k + 1 < n_tasks and draw(st.integers(0, 3)) == 0:
                    go = " :go" if draw(st.booleans()) else ""
                    parts.append(f"(subtask t{draw(st.integers(k + 1, n_tasks - 1))}{go})")
                else:
                    go = " :go" if draw(st.booleans()) and s < 2 else ""
                    parts.append(f"(primitive p{draw(st.integers(0, n_prims - 1))}{go})")
            steps = " ".join(parts)
            cleanup = "(:cleanup (primitive stop-all))" if draw(st.booleans()) else ""
            methods.append(f"(:method m{j} (:priority {j}) (:steps {steps}) {cleanup})")
        tasks.append(f"(define-task t{k} () {' '.join(methods)})")
        arrivals.append(
            (draw(st.sampled_from([0.0, 1.0, 2.5, 4.0])), f"t{k}", float(draw(st.integers(0, 5))))
        )
    return Scenario("\n".join(prims + tasks), {"primitive": script}, arrivals)


class EveryCycle:
    """The scripted back end without ``quiet_until``: the sequencer polls it every cycle."""

    def __init__(self, inner: ScriptedBackend) -> None:
        self.inner = inner

    def start(self, prim: Any, args: Any, now: float) -> object:
        return self.inner.start(prim, args, now)

    def poll(self, handle: object, now: float) -> Any:
        return self.inner.poll(handle, now)

    def terminate(self, handle: object, now: float) -> None:
        self.inner.terminate(handle, now)


def simulate(sc: Scenario, every_cycle: bool = False) -> Sequencer:
    lib = parse.parse(sc.schema, "random.schema")
    parse.check(lib)
    scripted = ScriptedBackend(ScriptTable.from_mapping(sc.script, "primitive", "<s>"))
    seq = Sequencer(lib, new_facts(), EveryCycle(scripted) if every_cycle else scripted)
    pending = sorted(sc.arrivals)
    now = 0.0
    while now < 400.0:
        while pending and pending[0][0] <= now:
            _, name, prio = pending.pop(0)
            seq.add_task(name, (), prio)
        seq.step(now)
        if seq.idle and not pending:
            break
        now += 0.5
    return seq


# Found by CI (2026-12-25): a :go subtask, its failed method's clean-up under way, interrupted
# for drive, then its parent's tree interrupted for camera. The clean-up was queued in both
# interruptions (the second found its method gone: an AssertionError), the subtask's status to
# come back to was overwritten (it never resumed), and the outer interruption released the
# inner one's reservation before its clean-up ended.
NESTED = Scenario(
    "(define-primitive p0 () (:timeout 50.0) (:resources drive))\n"
    "(define-primitive p2 () (:timeout 50.0) (:resources camera))\n"
    "(define-primitive p3 () (:timeout 50.0) (:resources camera))\n"
    "(define-primitive stop-all () (:timeout 5.0) (:resources drive))\n"
    "(define-task t0 () (:method m0 (:priority 0) (:steps (subtask t1))))\n"
    "(define-task t1 () (:method m0 (:priority 0) (:steps (primitive p0))))\n"
    "(define-task t2 () (:method m0 (:priority 0)"
    " (:steps (subtask t3 :go) (primitive p0) (primitive p3))))\n"
    "(define-task t3 () (:method m0 (:priority 0) (:steps (primitive p2) (primitive p0))"
    " (:cleanup (primitive stop-all))))",
    {
        "primitive": [
            {"name": "p0", "outcomes": [{"result": "succeeded", "after": 0.5}]},
            {"name": "p2", "outcomes": [{"result": "succeeded", "after": 0.5}]},
            {"name": "p3", "outcomes": [{"result": "succeeded", "after": 2.0}]},
            {"name": "stop-all", "outcomes": [{"after": 1.5}]},
        ]
    },
    [(0.0, "t0", 0.0), (4.0, "t1", 1.0), (2.5, "t2", 0.0), (4.0, "t3", 1.0)],
)


@settings(max_examples=int(os.environ.get("SEQ_EXAMPLES", "150")), deadline=None)
@given(scenarios())
@example(NESTED)
def test_task_bin_laws(sc: Scenario) -> None:
    seq = simulate(sc)
    events = seq.events
    assert seq.idle, "every task ends"

    # no resource is ever held by two activities
    holder: dict[str, int] = {}
    resources_of: dict[int, list[str]] = {}
    for e in events:
        if e.kind == "primitive-start":
            for r in e.data["resources"]:
                assert r not in holder, f"{r} held by {holder[r]} and {e.data['id']}"
                holder[r] = e.data["id"]
            resources_of[e.data["id"]] = e.data["resources"]
        elif e.kind == "primitive-end" and e.data["id"]:
            for r in resources_of.get(e.data["id"], []):
                assert holder.pop(r) == e.data["id"]

    # every interruption: clean-ups once each, done before the interrupter takes the resource
    for i, e in enumerate(events):
        if e.kind != "interrupt":
            continue
        root, by, res = e.data["id"], e.data["by_id"], e.data["resource"]
        later = events[i + 1 :]
        done = next(
            j
            for j, x in enumerate(later)
            if x.data.get("id") == root
            and (
                x.kind == "interrupted"
                or (x.kind == "task-end" and x.data["outcome"] != "completed")
            )
        )  # its clean-ups done, or the subtree abandoned by its parent's failing method
        window = later[:done]
        if later[done].kind == "task-end":  # abandoned mid clean-up: only the resource law holds
            assert not any(
                x.kind == "primitive-start"
                and x.data["task_id"] == by
                and res in x.data["resources"]
                for x in window
            )
            continue
        mine = [
            x for x in window if x.kind in ("cleanup-start", "cleanup-end") and x.data["id"] == root
        ]  # the interrupted subtree's root's own clean-up
        starts = [x for x in mine if x.kind == "cleanup-start"]
        ends = [x for x in mine if x.kind == "cleanup-end"]
        assert len(starts) <= 1 and len(ends) <= 1
        assert len(ends) >= len(starts)  # a clean-up begun ends before the interrupter goes on
        assert not any(
            x.kind == "primitive-start" and x.data["task_id"] == by and res in x.data["resources"]
            for x in window
        )
        interrupted = [x for x in events[:i] if x.kind == "method" and x.data["id"] == root]
        if interrupted:
            method = next(
                m
                for m in seq.library.tasks[e.data["task"]].methods  # the subtree's root's
                if m.name == interrupted[-1].data["method"]
            )
            if method.cleanup and not any(
                x.kind == "cleanup-start" and x.data["id"] == root for x in events[:i]
            ):
                assert len(starts) == 1, "the interrupted method's clean-up must run"

    # the interruption state machine: per subtree root, interrupt -> interrupted -> resume,
    # again and again, cut short only by the end of the run or the subtree's end
    step_of = {"interrupt": "interrupted", "interrupted": "resume", "resume": "interrupt"}
    state: dict[int, str] = {}
    for e in events:
        if e.kind in step_of:
            expected = step_of[state.get(e.data["id"], "resume")]
            assert e.kind == expected, (e.kind, e.data, expected)
            state[e.data["id"]] = e.kind
        elif e.kind == "task-end":
            state.pop(e.data["id"], None)

    # every failure reaches a handler (its task's next method or clean-up) or the report
    for i, e in enumerate(events):
        if e.kind == "primitive-end" and e.data["outcome"] == "failed":
            tid = e.data["task_id"]
            # handled by its task, or moot because a failure of its parent's abandoned the task
            # (that failure is handled in turn)
            assert any(
                (x.kind in ("method-failed", "cleanup-failed") and x.data["id"] == tid)
                or (
                    x.kind == "task-end"
                    and x.data["outcome"] == "abandoned"
                    and x.data["id"] == tid
                )
                for x in events[i:]
            ), e
        if e.kind == "task-end" and e.data["outcome"] == "failed":
            parent = e.data["parent"]
            if parent is None:
                handled = [
                    x
                    for x in events[i:]
                    if x.kind == "top-level-failure" and x.data["id"] == e.data["id"]
                ]
            else:
                handled = [
                    x
                    for x in events[i:]
                    if x.data.get("id") == parent
                    and (
                        x.kind in ("method-failed", "cleanup-failed")
                        or (x.kind == "task-end" and x.data["outcome"] == "abandoned")
                    )
                ]  # the parent handles it, or was itself abandoned by a failing ancestor
            assert handled, e
    failed_roots = {t.id for t in seq.tasks if t.parent is None and t.status.value == "failed"}
    reported = {x.data["id"] for x in events if x.kind == "top-level-failure"}
    assert failed_roots == reported


@settings(max_examples=40, deadline=None)
@given(scenarios())
def test_the_run_is_deterministic(sc: Scenario) -> None:
    assert transcript.jsonl(simulate(sc).events) == transcript.jsonl(simulate(sc).events)


@settings(max_examples=60, deadline=None)
@given(scenarios())
def test_polling_only_when_a_monitor_may_answer_changes_nothing(sc: Scenario) -> None:
    """A back end's ``quiet_until`` lets the cycle skip monitors that cannot answer yet; the
    run is byte for byte the run that polls every monitor every cycle."""
    quiet = transcript.jsonl(simulate(sc).events)
    assert quiet == transcript.jsonl(simulate(sc, every_cycle=True).events)
