"""Method selection and the ends of methods and tasks: choosing the applicable untried method of
highest priority, a task's success and failure, a failed method's clean-up and the next method,
abandoning subtasks.

Functions of the task bin (:class:`~atlantis.sequencer.taskbin.Sequencer`), which binds
each as its method of the same name with a leading underscore.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from atlantis.sequencer.model import (
    Method,
    TaskStatus,
    Value,
)
from atlantis.sequencer.records import (
    DONE_STATES,
    Failure,
    Frame,
    Task,
)

if TYPE_CHECKING:
    from atlantis.sequencer.taskbin import Sequencer

log = logging.getLogger("atlantis.sequencer.taskbin")  # one logger for the task bin's reports


def choose_method(seq: Sequencer, t: Task) -> None:
    candidates: list[tuple[float, int, Method, dict[str, Value]]] = []
    base = dict(zip(t.schema.params, t.args, strict=True))
    # Why this try's last method failed, at the root (a task that runs again starts a new try,
    # with nothing tried, and an older failure is not its business).
    failed = _root_reason(t.progress.last_failure) if t.progress.tried else None
    for i, m in enumerate(t.schema.methods):
        if m.name in t.progress.tried:
            continue
        if failed is not None and failed in m.unless_failed:
            continue
        b = dict(base)
        if m.when is not None:
            sol = seq._first(m.when, b)
            if sol is None:
                continue
            b.update(sol)
        candidates.append((-m.priority, i, m, b))
    if not candidates:
        reason = "no applicable method left" if t.progress.tried else "no applicable method"
        seq._fail(t, Failure(t.label, reason, seq.now, t.progress.last_failure))
        return
    candidates.sort(key=lambda c: (c[0], c[1]))
    _, _, m, b = candidates[0]
    for r in m.resources:
        holder = seq._conflict(t, r)
        if holder is not None:
            t.progress.tried.append(m.name)
            if seq._contend(t, r, holder, cleanup=False):
                t.progress.tried.remove(m.name)
                return
            t.progress.last_failure = Failure(
                f"{t.label} method {m.name}",
                f"resource {r} is held by {holder.label}",
                seq.now,
            )
            seq._emit(
                "resource-busy",
                t.depth,
                task=t.schema.name,
                resource=r,
                holder=holder.schema.name,
            )
            return
    t.progress.tried.append(m.name)
    t.progress.method = m
    t.progress.bindings = b
    for r in m.resources:
        seq.reservations[r] = t
        t.holdings.reserved.append(r)
    t.progress.frames = [Frame(m.steps)]
    seq._emit("method", t.depth, task=t.schema.name, method=m.name, id=t.id)


def _root_reason(failure: Failure | None) -> str | None:
    """The reason of the failure at the root of ``failure``'s chain (None without one)."""
    if failure is None:
        return None
    while failure.cause is not None:
        failure = failure.cause
    return failure.reason


def succeed(seq: Sequencer, t: Task) -> None:
    seq._end_activities(t)
    seq._release(t)
    t.status = TaskStatus.SUCCEEDED
    seq._some_ended = True
    seq._emit("task-end", t.depth, task=t.schema.name, outcome="completed", id=t.id)
    if t.parent is not None:
        seq._deliver(t.parent, t, True)


def fail(seq: Sequencer, t: Task, failure: Failure) -> None:
    seq._abandon_children(t)
    seq._end_activities(t)
    seq._release(t)
    t.status = TaskStatus.FAILED
    seq._some_ended = True
    seq._emit(
        "task-end",
        t.depth,
        task=t.schema.name,
        outcome="failed",
        id=t.id,
        reason=failure.reason,
        parent=t.parent.id if t.parent is not None else None,
    )
    if t.parent is not None:
        if not seq._deliver(t.parent, t, failure) and t.parent.status not in DONE_STATES:
            t.parent.progress.pending_failure = failure  # a :go subtask failed
    else:
        seq.report.append(failure)
        seq._emit("top-level-failure", 0, task=t.schema.name, chain=failure.chain(), id=t.id)
        log.warning("top-level task %s failed: %s", t.label, " <- ".join(failure.chain()))


def method_failed(seq: Sequencer, t: Task, failure: Failure) -> None:
    m = t.progress.method
    assert m is not None
    if failure.what == t.label:  # the task's own step (fail, a refused resource, ...)
        reason, cause = failure.reason, failure.cause
    elif failure.what.startswith("("):  # a subtask failed
        reason, cause = f"subtask {failure.what} failed", failure
    else:  # a primitive or a process
        reason, cause = failure.reason, failure
    t.progress.last_failure = Failure(f"{t.label} method {m.name}", reason, seq.now, cause)
    seq._emit(
        "method-failed",
        t.depth,
        task=t.schema.name,
        method=m.name,
        reason=reason,
        id=t.id,
    )
    seq._end_activities(t)
    seq._abandon_children(t)
    if m.cleanup:
        seq._begin_cleanup(t, "next-method")
    else:
        seq._next_method(t)


def abandon_children(seq: Sequencer, t: Task) -> None:
    for c in t.children:
        if c.status in DONE_STATES:
            continue
        seq._abandon_children(c)
        seq._end_activities(c)
        seq._release(c)
        c.status = TaskStatus.FAILED
        seq._some_ended = True
        seq._emit(
            "task-end",
            c.depth,
            task=c.schema.name,
            outcome="abandoned",
            id=c.id,
            reason=f"its parent {t.label} gave up the method",
        )


def next_method(seq: Sequencer, t: Task) -> None:
    seq._abandon_children(t)
    t.progress.spawned = {}
    t.progress.pending_failure = None
    seq._release(t)
    t.progress.method = None
    t.progress.frames = []
    t.progress.waiting = None
    t.progress.result = None
    seq._choose_method(t)


def method_done(seq: Sequencer, t: Task) -> None:
    if any(c.status not in DONE_STATES for c in t.progress.spawned.values()):
        return  # the method ends when its :go subtasks have
    t.progress.spawned = {}
    seq._end_activities(t)
    params = dict(zip(t.schema.params, t.args, strict=True))
    if t.schema.succeed is not None and not seq._holds(t.schema.succeed, params):
        # RAP semantics: a method ran to its end but the goal does not hold yet: try again.
        seq._release(t)
        t.progress.method = None
        t.progress.frames = []
        t.progress.tried = []
        return
    seq._succeed(t)
