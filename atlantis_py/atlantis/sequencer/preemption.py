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
    cleanups: list[Task] = []
    for t in tree:
        for act in list(t.holdings.activities.values()):
            if act.active and act.kind == "process":
                # The process's owner stops it (the back ends have no pause); it starts again
                # with the tree, unless a clean-up started it.
                seq._terminate(act)
                if not act.cleanup:
                    t.interrupted.processes.append((act.name, act.args, act.label))
            elif act.active and act.kind == "primitive":
                res = [r for r in act.resources if seq.holders.get(r) is act]
                seq._terminate(act)
                if t.progress.waiting is not act and not act.cleanup:
                    t.interrupted.primitives.append((act.name, act.args, act.label))  # a :go one
                for r in res:
                    seq.reservations[r] = root
                    root.holdings.reserved.append(r)
                    held.append(r)
                if t.progress.waiting is act:
                    t.progress.waiting = None  # the step is run again on resumption
                    t.progress.result = None
        t.holdings.activities = {k: a for k, a in t.holdings.activities.items() if a.active}
        held.extend(t.holdings.reserved if t is not root else [])
        if t.status is TaskStatus.INTERRUPTED:
            # Already in a subtree interrupted before this one: that interruption keeps its
            # status to come back to, and its clean-up.
            continue
        t.interrupted.status_before = t.status
        t.status = TaskStatus.INTERRUPTED
        if t.progress.method is not None and t.progress.method.cleanup:
            cleanups.append(t)
    root.interrupted.held = sorted(set(held) | set(root.holdings.reserved))
    root.interrupted.by = by
    root.interrupted.state = Interruption.CLEANING_UP
    root.interrupted.cleanups = list(reversed(cleanups))  # innermost first


def begin_cleanup(seq: Sequencer, t: Task, after: str) -> None:
    assert t.progress.method is not None
    t.cleanup.running = True
    t.cleanup.then = after
    t.cleanup.frames = [Frame(t.progress.method.cleanup)]
    if after == "interrupted":  # the steps resume afterwards: keep what they wait for
        t.cleanup.saved_wait = (t.progress.waiting, t.progress.result)
    t.progress.waiting = None
    t.progress.result = None
    seq._emit(
        "cleanup-start",
        t.depth,
        task=t.schema.name,
        id=t.id,
        method=t.progress.method.name,
        why=after,
    )


def run_cleanup_of(seq: Sequencer, t: Task) -> None:
    seq._execute(t, t.cleanup.frames, cleanup=True)


def run_cleanups(seq: Sequencer, root: Task) -> None:
    while root.interrupted.cleanups:
        t = root.interrupted.cleanups[0]
        if not t.cleanup.running and (t.progress.method is None or not t.progress.method.cleanup):
            # Its method ended while the tree was cleaning up (a failed method's clean-up
            # that was under way when the interruption came, say): nothing left to clean.
            root.interrupted.cleanups.pop(0)
            continue
        if not t.cleanup.running:
            seq._begin_cleanup(t, "interrupted")
        seq._execute(t, t.cleanup.frames, cleanup=True)
        if t.cleanup.running:
            return  # waits for a clean-up step; more cycles
    root.interrupted.state = Interruption.WAITING
    for t in root.subtree():
        if t.interrupted_root() is not root:
            continue  # its own interruption releases what it reserved, after its clean-ups
        for r in list(t.holdings.reserved):
            if seq.reservations.get(r) is t:
                del seq.reservations[r]
        if t is not root:
            t.holdings.reserved = []
    for r in list(root.holdings.reserved):
        if seq.reservations.get(r) is root:
            del seq.reservations[r]
    root.holdings.reserved = []
    seq._emit(
        "interrupted",
        root.depth,
        task=root.schema.name,
        id=root.id,
        by=root.interrupted.by.schema.name if root.interrupted.by else "",
    )


def cleanup_done(seq: Sequencer, t: Task) -> None:
    t.cleanup.running = False
    t.cleanup.frames = []
    t.progress.waiting = None
    t.progress.result = None
    if t.cleanup.saved_wait is not None:
        (t.progress.waiting, t.progress.result), t.cleanup.saved_wait = t.cleanup.saved_wait, None
        w = t.progress.waiting
        if isinstance(w, Activity) and not w.active and t.progress.result is None:
            ok = w.outcome is not None and w.outcome.succeeded
            t.progress.result = True if ok else Failure(f"{w.kind} {w.name}", "ended", seq.now)
    for act in list(t.holdings.activities.values()):
        if act.active and act.cleanup:
            seq._terminate(act)
    seq._emit("cleanup-end", t.depth, task=t.schema.name, id=t.id)
    after, t.cleanup.then = t.cleanup.then, ""
    root = t.interrupted_root() or t.root
    if root.interrupted.cleanups and root.interrupted.cleanups[0] is t:
        root.interrupted.cleanups.pop(0)
    if after == "next-method":
        if t.status is TaskStatus.INTERRUPTED:
            t.progress.method = None  # the next method is chosen on resumption
            t.progress.frames = []
        else:
            seq._next_method(t)


def try_resume(seq: Sequencer, root: Task) -> None:
    tree = root.subtree()
    for r in root.interrupted.held:
        if r in seq.holders or (
            r in seq.reservations and not any(seq.reservations[r] is x for x in tree)
        ):
            return
    if not seq._constraints_hold(root):
        return
    for t in tree:
        if t.interrupted_root() is not root:
            continue  # in a subtree interrupted on its own: it resumes with that one's root
        t.status = t.interrupted.status_before
        if t.progress.method is not None:
            for r in t.progress.method.resources:
                if r not in seq.reservations:
                    seq.reservations[r] = t
                    t.holdings.reserved.append(r)
    root.interrupted.by = None
    root.interrupted.held = []
    root.interrupted.state = Interruption.NONE
    seq._emit("resume", root.depth, task=root.schema.name, id=root.id)
    for t in tree:
        again, t.interrupted.processes = t.interrupted.processes, []
        for name, args, label in again:
            launch_process(seq, t, name, args, label, cleanup=False)
        restart, t.interrupted.primitives = t.interrupted.primitives, []
        for name, args, label in restart:
            try:
                act = seq._start_primitive(
                    t, seq.library.primitives[name], args, label, cleanup=False
                )
            except StepFailed as err:
                t.progress.pending_failure = err.failure
                continue
            if act is None:
                t.holdings.waiting_for = ""
                t.progress.pending_failure = Failure(
                    f"primitive {name}",
                    "could not be restarted after the interruption",
                    seq.now,
                )
