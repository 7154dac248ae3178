"""Preemption and clean-up: interrupting a task tree for a higher-priority task, running its
clean-ups innermost first, releasing its resources, resuming it (the Wesson Oil problem).

The tree's state is :class:`~atlantis.sequencer.records.Interruption`, one state machine whose
every transition is here::

    NONE --interrupt()--> CLEANING_UP --run_cleanups(): the last ends--> WAITING
    WAITING --try_resume(): resources free, constraints hold--> NONE

A task's own clean-up (``begin_cleanup`` .. ``cleanup_done``) runs after a failed method
(then the next method is chosen) or in its tree's ``CLEANING_UP`` (then it waits).

Functions of the task bin (:class:`~atlantis.sequencer.taskbin.Sequencer`), which binds
each as its method of the same name with a leading underscore.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from atlantis.sequencer.model import (
    TaskStatus,
)
from atlantis.sequencer.records import (
    Activity,
    Failure,
    Frame,
    Interruption,
    StepFailed,
    Task,
)
from atlantis.sequencer.steps import launch_process

if TYPE_CHECKING:
    from atlantis.sequencer.taskbin import Sequencer

log = logging.getLogger("atlantis.sequencer.taskbin")  # one logger for the task bin's reports


def interrupt(seq: Sequencer, root: Task, by: Task, resource: str) -> None:
    """Interrupt root's tree for ``by``: stop its activities (their resources stay reserved
    for the tree), queue the clean-ups innermost first."""
    seq._emit(
        "interrupt",
        root.depth,
        task=root.schema.name,
        id=root.id,
        by=by.schema.name,
        by_id=by.id,
        resource=resource,
    )
    tree = root.subtree()
    held: list[str] = []
    for t in tree:
        for act in list(t.activities.values()):
            if act.active and act.kind == "process":
                # The process's owner stops it (the back ends have no pause); it starts again
                # with the tree, unless a clean-up started it.
                seq._terminate(act)
                if not act.cleanup:
                    t.processes_to_restart.append((act.name, act.args, act.label))
            elif act.active and act.kind == "primitive":
                res = [r for r in act.resources if seq.holders.get(r) is act]
                seq._terminate(act)
                if t.waiting is not act and not act.cleanup:
                    t.to_restart.append((act.name, act.args, act.label))  # a :go one
                for r in res:
                    seq.reservations[r] = root
                    root.reserved.append(r)
                    held.append(r)
                if t.waiting is act:
                    t.waiting = None  # the step is run again on resumption
                    t.result = None
        t.activities = {k: a for k, a in t.activities.items() if a.active}
        held.extend(t.reserved if t is not root else [])
        t.saved_status = t.status
        t.status = TaskStatus.INTERRUPTED
    root.held_for_resume = sorted(set(held) | set(root.reserved))
    root.interrupted_by = by
    root.interruption = Interruption.CLEANING_UP
    root.cleanup_queue = [t for t in reversed(tree) if t.method is not None and t.method.cleanup]


def begin_cleanup(seq: Sequencer, t: Task, after: str) -> None:
    assert t.method is not None
    t.cleaning = True
    t.after_cleanup = after
    t.cleanup_frames = [Frame(t.method.cleanup)]
    if after == "interrupted":  # the steps resume afterwards: keep what they wait for
        t.saved_wait = (t.waiting, t.result)
    t.waiting = None
    t.result = None
    seq._emit(
        "cleanup-start", t.depth, task=t.schema.name, id=t.id, method=t.method.name, why=after
    )


def run_cleanup_of(seq: Sequencer, t: Task) -> None:
    seq._execute(t, t.cleanup_frames, cleanup=True)


def run_cleanups(seq: Sequencer, root: Task) -> None:
    while root.cleanup_queue:
        t = root.cleanup_queue[0]
        if not t.cleaning:
            seq._begin_cleanup(t, "interrupted")
        seq._execute(t, t.cleanup_frames, cleanup=True)
        if t.cleaning:
            return  # waits for a clean-up step; more cycles
    root.interruption = Interruption.WAITING
    for t in root.subtree():
        for r in list(t.reserved):
            if seq.reservations.get(r) is t:
                del seq.reservations[r]
        if t is not root:
            t.reserved = []
    for r in list(root.reserved):
        if seq.reservations.get(r) is root:
            del seq.reservations[r]
    root.reserved = []
    seq._emit(
        "interrupted",
        root.depth,
        task=root.schema.name,
        id=root.id,
        by=root.interrupted_by.schema.name if root.interrupted_by else "",
    )


def cleanup_done(seq: Sequencer, t: Task) -> None:
    t.cleaning = False
    t.cleanup_frames = []
    t.waiting = None
    t.result = None
    if t.saved_wait is not None:
        (t.waiting, t.result), t.saved_wait = t.saved_wait, None
        w = t.waiting
        if isinstance(w, Activity) and not w.active and t.result is None:
            ok = w.outcome is not None and w.outcome.succeeded
            t.result = True if ok else Failure(f"{w.kind} {w.name}", "ended", seq.now)
    for act in list(t.activities.values()):
        if act.active and act.cleanup:
            seq._terminate(act)
    seq._emit("cleanup-end", t.depth, task=t.schema.name, id=t.id)
    after, t.after_cleanup = t.after_cleanup, ""
    root = t.interrupted_root() or t.root
    if root.cleanup_queue and root.cleanup_queue[0] is t:
        root.cleanup_queue.pop(0)
    if after == "next-method":
        if t.status is TaskStatus.INTERRUPTED:
            t.method = None  # the next method is chosen on resumption
            t.frames = []
        else:
            seq._next_method(t)


def try_resume(seq: Sequencer, root: Task) -> None:
    tree = root.subtree()
    for r in root.held_for_resume:
        if r in seq.holders or (
            r in seq.reservations and not any(seq.reservations[r] is x for x in tree)
        ):
            return
    if not seq._constraints_hold(root):
        return
    for t in tree:
        t.status = t.saved_status
        if t.method is not None:
            for r in t.method.resources:
                if r not in seq.reservations:
                    seq.reservations[r] = t
                    t.reserved.append(r)
    root.interrupted_by = None
    root.held_for_resume = []
    root.interruption = Interruption.NONE
    seq._emit("resume", root.depth, task=root.schema.name, id=root.id)
    for t in tree:
        again, t.processes_to_restart = t.processes_to_restart, []
        for name, args, label in again:
            launch_process(seq, t, name, args, label, cleanup=False)
        restart, t.to_restart = t.to_restart, []
        for name, args, label in restart:
            try:
                act = seq._start_primitive(
                    t, seq.library.primitives[name], args, label, cleanup=False
                )
            except StepFailed as err:
                t.pending_failure = err.failure
                continue
            if act is None:
                t.blocked_on_resource = ""
                t.pending_failure = Failure(
                    f"primitive {name}",
                    "could not be restarted after the interruption",
                    seq.now,
                )
