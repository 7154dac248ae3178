"""Resources: semaphores held by activities and reserved by methods; a conflict fails at once or
interrupts the holder's tree (the Wesson Oil problem, preemption.py).

Functions of the task bin (:class:`~atlantis.sequencer.taskbin.Sequencer`), which binds
each as its method of the same name with a leading underscore.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from atlantis.sequencer.model import (
    PrimitiveDef,
    PrimitiveStatus,
    TaskStatus,
    Value,
)
from atlantis.sequencer.records import (
    Activity,
    Failure,
    Interruption,
    StepFailed,
    Task,
)

if TYPE_CHECKING:
    from atlantis.sequencer.taskbin import Sequencer

log = logging.getLogger("atlantis.sequencer.taskbin")  # one logger for the task bin's reports


def conflict(seq: Sequencer, t: Task, r: str) -> Task | None:
    """The task whose activity or reservation keeps r from t, or None if t may take it."""
    act = seq.holders.get(r)
    if act is not None:
        return act.task
    owner = seq.reservations.get(r)
    if owner is not None and not owner.is_ancestor_or_self(t):
        return owner
    return None


def contend(seq: Sequencer, t: Task, r: str, holder: Task, cleanup: bool) -> bool:
    """Decide a conflict over r: True if t is to wait (the holder's tree is interrupted or
    cleaning up), False if t's step fails at once."""
    if cleanup or holder.root is t.root:
        return False
    under = holder.interrupted_root()
    if (
        under is not None
        and under.status is TaskStatus.INTERRUPTED
        and under.interrupted.state is Interruption.CLEANING_UP
    ):
        # only the interrupter waits for the clean-ups; another taker fails at once
        return under.interrupted.by is not None and under.interrupted.by.root is t.root
    subtree = holder.contested_subtree(r)
    if t.priority > subtree.priority:
        seq._interrupt(subtree, t, r)
        return True
    return False


def start_primitive(
    seq: Sequencer, t: Task, prim: PrimitiveDef, args: tuple[Value, ...], label: str, cleanup: bool
) -> Activity | None:
    for r in prim.resources:
        holder_task = seq._conflict(t, r)
        if holder_task is None:
            continue
        if seq._contend(t, r, holder_task, cleanup):
            if t.holdings.waiting_for != r:
                seq._emit(
                    "resource-wait",
                    t.depth + 1,
                    primitive=prim.name,
                    resource=r,
                    holder=holder_task.schema.name,
                )
            t.holdings.waiting_for = r
            return None
        holder_act = seq.holders.get(r)
        by = f"activity {holder_act.name}" if holder_act else "task"
        reason = f"resource {r} is held by {by} of {holder_task.label}"
        seq._emit(
            "primitive-end",
            t.depth + 1,
            primitive=prim.name,
            args=list(args),
            outcome="failed",
            reason=reason,
            id=0,
            task_id=t.id,
        )
        raise StepFailed(Failure(f"{prim.name}", reason, seq.now))
    t.holdings.waiting_for = ""
    bound = dict(zip(prim.params, args, strict=True))
    handle = seq.primitives.start(prim, bound, seq.now)
    deadline = seq.now + prim.timeout if prim.timeout is not None else None
    act = Activity(
        seq._next_id,
        "primitive",
        prim.name,
        label,
        args,
        t,
        handle,
        seq.now,
        deadline,
        prim.resources,
        cleanup,
    )
    seq._next_id += 1
    for r in prim.resources:
        if r in seq.holders:  # the invariant the semaphores exist for
            raise AssertionError(f"resource {r} taken twice")
        seq.holders[r] = act
    seq.activities.append(act)
    seq._schedule(act)
    old = t.holdings.activities.get(label)
    if old is not None and old.active:
        seq._terminate(old)
    t.holdings.activities[label] = act
    seq._emit(
        "primitive-start",
        t.depth + 1,
        primitive=prim.name,
        args=list(args),
        id=act.id,
        resources=list(prim.resources),
        task=t.schema.name,
        task_id=t.id,
    )
    act.status = PrimitiveStatus.MONITORING
    return act


def release(seq: Sequencer, t: Task) -> None:
    for r in t.holdings.reserved:
        if seq.reservations.get(r) is t:
            del seq.reservations[r]
    t.holdings.reserved = []


def free(seq: Sequencer, act: Activity) -> None:
    seq._ended(act)
    for r in act.resources:
        if seq.holders.get(r) is act:
            del seq.holders[r]
