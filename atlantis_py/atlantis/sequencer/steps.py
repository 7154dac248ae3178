"""Step execution: a task's frames of steps run until one has to wait; each step kind has its
handler.

Functions of the task bin (:class:`~atlantis.sequencer.taskbin.Sequencer`), which binds
each as its method of the same name with a leading underscore.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from atlantis.sequencer.errors import ErrorCode, SchemaError
from atlantis.sequencer.model import (
    AssertStep,
    CachedStep,
    FailStep,
    PrimitiveStatus,
    PrimitiveStep,
    RetractStep,
    SayStep,
    SetStep,
    StartProcessStep,
    Step,
    StopProcessStep,
    StopStep,
    SubtaskStep,
    TaskStatus,
    Term,
    Value,
    Var,
    WaitStep,
    WhenStep,
)
from atlantis.sequencer.queries import refusal
from atlantis.sequencer.records import (
    DONE_STATES,
    MAX_TASK_DEPTH,
    Activity,
    Failure,
    Frame,
    StepFailed,
    Task,
)

if TYPE_CHECKING:
    from atlantis.sequencer.taskbin import Sequencer

log = logging.getLogger("atlantis.sequencer.taskbin")  # one logger for the task bin's reports


def execute(seq: Sequencer, t: Task, frames: list[Frame], cleanup: bool) -> None:
    """Run steps until one waits; returns when the task waits, fails or finishes."""
    while True:
        if t.progress.waiting is not None:
            if t.progress.result is None:
                return
            result, t.progress.result = t.progress.result, None
            t.progress.waiting = None
            if isinstance(result, Failure):
                seq._step_failed(t, result, cleanup)
                return
            frames[-1].pc += 1
        while frames and frames[-1].pc >= len(frames[-1].steps):
            frames.pop()
            if frames:
                frames[-1].pc += 1
        if not frames:
            if cleanup:
                seq._cleanup_done(t)
            else:
                seq._method_done(t)
            return
        s = frames[-1].steps[frames[-1].pc]
        try:
            advanced = seq._do(t, s, frames, cleanup)
        except StepFailed as err:
            seq._step_failed(t, err.failure, cleanup)
            return
        if not advanced:
            return
        if t.status in DONE_STATES or t.cleanup.running != cleanup:
            return


def step_failed(seq: Sequencer, t: Task, failure: Failure, cleanup: bool) -> None:
    if cleanup:
        f = Failure(f"{t.label} clean-up", failure.reason, seq.now, failure)
        seq.report.append(f)
        seq._emit("cleanup-failed", t.depth, task=t.schema.name, chain=f.chain(), id=t.id)
        t.cleanup.frames = []
        seq._cleanup_done(t)
    else:
        seq._method_failed(t, failure)


def value(seq: Sequencer, term: Term, b: Mapping[str, Value], s: Step) -> Value:
    if isinstance(term, Var):
        if term.name not in b:
            w = s.where
            raise SchemaError(
                ErrorCode.UNBOUND_VARIABLE,
                f"?{term.name} is not bound here",
                w.filename,
                w.line,
                w.column,
            )
        return b[term.name]
    return term


def set_parameter(seq: Sequencer, t: Task, s: SetStep) -> None:
    """``(set label channel value)``: write one of the ``:parameters`` channels of a running
    primitive of this task through its back end; anything else fails the step."""
    act = t.holdings.activities.get(s.label)
    if act is None or act.kind != "primitive" or not act.active:
        raise StepFailed(
            Failure(t.label, f"(set {s.label} ...): no running primitive {s.label}", seq.now)
        )
    prim = seq.library.primitives.get(act.name)
    if prim is None or s.channel not in {c for c, _ in prim.parameters}:
        raise StepFailed(
            Failure(
                t.label,
                f"(set {s.label} {s.channel} ...): {act.name} has no parameter {s.channel}",
                seq.now,
            )
        )
    value = seq._value(s.value, t.progress.bindings, s)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StepFailed(
            Failure(t.label, f"(set {s.label} {s.channel} ...): {value!r} is not a number", seq.now)
        )
    setter = getattr(seq.primitives, "set_parameter", None)
    if setter is None:
        raise StepFailed(Failure(t.label, "the primitive back end cannot set parameters", seq.now))
    setter(act.handle, s.channel, float(value), seq.now)
    seq._emit(
        "set-parameter",
        t.depth + 1,
        primitive=act.name,
        channel=s.channel,
        value=float(value),
        id=act.id,
    )


def do(seq: Sequencer, t: Task, s: Step, frames: list[Frame], cleanup: bool) -> bool:
    """Execute one step by its kind's handler; True if the task may go on to the next step at
    once (False: it waits, or it finished, failed or began a clean-up)."""
    return _HANDLERS[type(s)](seq, t, s, frames, cleanup)


def _primitive(
    seq: Sequencer, t: Task, s: PrimitiveStep, frames: list[Frame], cleanup: bool
) -> bool:
    """start a primitive activity; wait for it or go on."""
    b = t.progress.bindings
    prim = seq.library.primitives.get(s.name)
    if prim is None:
        raise StepFailed(Failure(t.label, f"no primitive named {s.name}", seq.now))
    args = tuple(seq._value(a, b, s) for a in s.args)
    act = seq._start_primitive(t, prim, args, s.label, cleanup)
    if act is None:
        return False  # waiting for a resource being freed
    if s.wait:
        t.progress.waiting = act
        t.progress.result = None
        return False
    frames[-1].pc += 1
    return True


def _subtask(seq: Sequencer, t: Task, s: SubtaskStep, frames: list[Frame], cleanup: bool) -> bool:
    """put a subtask in the bin; wait for it or go on."""
    b = t.progress.bindings
    schema = seq.library.tasks.get(s.name)
    if schema is None:
        raise StepFailed(Failure(t.label, f"no task named {s.name}", seq.now))
    if t.depth + 1 >= MAX_TASK_DEPTH:
        raise StepFailed(
            Failure(
                t.label,
                f"subtask {s.name} would nest tasks {MAX_TASK_DEPTH} deep, the "
                "sequencer's bound (a task that subtasks itself without end?)",
                seq.now,
            )
        )
    child = seq._new_task(schema, tuple(seq._value(a, b, s) for a in s.args), t, None)
    if not s.wait:
        t.progress.spawned[s.label] = child
        frames[-1].pc += 1
        return True
    t.progress.waiting = child
    t.progress.result = None
    return False


def _stop(
    seq: Sequencer, t: Task, s: StopStep | StopProcessStep, frames: list[Frame], cleanup: bool
) -> bool:
    """terminate an activity of this task (primitive or process)."""
    act2 = t.holdings.activities.get(s.label)
    if act2 is not None and act2.active:
        seq._terminate(act2)
    frames[-1].pc += 1
    return True


def _set(seq: Sequencer, t: Task, s: SetStep, frames: list[Frame], cleanup: bool) -> bool:
    """write a parameter channel of a running primitive."""
    seq._set_parameter(t, s)
    frames[-1].pc += 1
    return True


def _wait(seq: Sequencer, t: Task, s: WaitStep, frames: list[Frame], cleanup: bool) -> bool:
    """wait for a :go activity or subtask to end."""
    sub = t.progress.spawned.get(s.label)
    if sub is not None:
        if sub.status not in DONE_STATES:
            t.progress.waiting = sub
            t.progress.result = None
            return False
        if sub.status is TaskStatus.FAILED:
            t.progress.pending_failure = None  # kept for this task by _fail: handled here
            raise StepFailed(Failure(t.label, f"subtask {sub.label} failed", seq.now))
        frames[-1].pc += 1
        return True
    act3 = t.holdings.activities.get(s.label)
    if act3 is None:
        raise StepFailed(Failure(t.label, f"no activity labelled {s.label}", seq.now))
    if act3.active:
        t.progress.waiting = act3
        t.progress.result = None
        return False
    if act3.outcome is not None and not act3.outcome.succeeded:
        t.progress.pending_failure = None  # _finish kept it for this task: handled here
        raise StepFailed(Failure(t.label, f"{act3.name} failed: {act3.outcome.reason}", seq.now))
    frames[-1].pc += 1
    return True


def _start_process(
    seq: Sequencer, t: Task, s: StartProcessStep, frames: list[Frame], cleanup: bool
) -> bool:
    """start a deliberative process and go on."""
    b = t.progress.bindings
    if seq.processes is None:
        raise StepFailed(Failure(t.label, "no process back end", seq.now))
    pargs = tuple(seq._value(a, b, s) for a in s.args)
    launch_process(seq, t, s.name, pargs, s.label, cleanup)
    frames[-1].pc += 1
    return True


def launch_process(
    seq: Sequencer, t: Task, name: str, pargs: tuple[Value, ...], label: str, cleanup: bool
) -> Activity:
    """Start a deliberative process for ``t`` (a step's, or one restarted on resumption)."""
    assert seq.processes is not None
    handle = seq.processes.start(name, pargs, seq.now)
    act = Activity(
        seq._next_id,
        "process",
        name,
        label,
        pargs,
        t,
        handle,
        seq.now,
        None,
        (),
        cleanup,
        PrimitiveStatus.MONITORING,
    )
    seq._next_id += 1
    seq.activities.append(act)
    seq._schedule(act)
    t.holdings.activities[label] = act
    seq._emit("process-start", t.depth + 1, process=name, args=list(pargs), id=act.id)
    return act


def _assert(seq: Sequencer, t: Task, s: AssertStep, frames: list[Frame], cleanup: bool) -> bool:
    """add a ground fact to the base."""
    b = t.progress.bindings
    text = s.fact.render(b)
    if any(isinstance(p, Var) and p.name not in b for p in s.fact.parts):
        raise StepFailed(Failure(t.label, f"cannot assert a fact with variables: {text}", seq.now))
    try:
        seq.facts.assert_fact(text, time=seq.now, lifetime=s.lifetime)
    except Exception as err:  # the fact base is a protocol: whatever it raises, say where
        w = s.where
        raise SchemaError(
            ErrorCode.BAD_FACT,
            f"the fact base refuses the fact {text}: {refusal(err)}",
            w.filename,
            w.line,
            w.column,
        ) from None
    seq._emit("assert", t.depth, fact=text)
    frames[-1].pc += 1
    return True


def _retract(seq: Sequencer, t: Task, s: RetractStep, frames: list[Frame], cleanup: bool) -> bool:
    """remove the facts matching a pattern."""
    b = t.progress.bindings
    text = s.pattern.render(b)
    n = seq.facts.retract(text)
    seq._emit("retract", t.depth, pattern=text, count=n)
    frames[-1].pc += 1
    return True


def _when(seq: Sequencer, t: Task, s: WhenStep, frames: list[Frame], cleanup: bool) -> bool:
    """the steps the situation chooses (the first solution binds variables)."""
    b = t.progress.bindings
    sol = seq._first(s.query, b)
    if sol is not None:
        b.update(sol)
    branch = s.then if sol is not None else s.otherwise
    frames.append(Frame(branch))
    return True


def _cached(seq: Sequencer, t: Task, s: CachedStep, frames: list[Frame], cleanup: bool) -> bool:
    """bind a variable to a cachable's value."""
    b = t.progress.bindings
    c = seq.library.cachables.get(s.name)
    if c is None:
        raise StepFailed(Failure(t.label, f"no cachable named {s.name}", seq.now))
    v = seq.cachables.value(c, tuple(seq._value(a, b, s) for a in s.args), seq.now)
    if v is None:
        raise StepFailed(Failure(t.label, f"cachable {s.name} has no value", seq.now))
    b[s.var] = v
    frames[-1].pc += 1
    return True


def _say(seq: Sequencer, t: Task, s: SayStep, frames: list[Frame], cleanup: bool) -> bool:
    """a line of the transcript."""
    b = t.progress.bindings
    out = s.text
    for a in s.args:
        out = out.replace("~a", str(seq._value(a, b, s)), 1)
    seq._emit("say", t.depth, text=out, task=t.schema.name)
    frames[-1].pc += 1
    return True


def _fail(seq: Sequencer, t: Task, s: FailStep, frames: list[Frame], cleanup: bool) -> bool:
    """fail the method on purpose."""
    raise StepFailed(Failure(t.label, s.reason, seq.now))


#: Each step kind's handler (every member of :data:`~.model.Step` has one).
_HANDLERS: dict[type, Callable[[Sequencer, Task, Any, list[Frame], bool], bool]] = {
    PrimitiveStep: _primitive,
    SubtaskStep: _subtask,
    StopStep: _stop,
    StopProcessStep: _stop,
    SetStep: _set,
    WaitStep: _wait,
    StartProcessStep: _start_process,
    AssertStep: _assert,
    RetractStep: _retract,
    WhenStep: _when,
    CachedStep: _cached,
    SayStep: _say,
    FailStep: _fail,
}
