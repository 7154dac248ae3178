"""The task bin: the sequencer's interpreter (Gat 1991, 2.2.4-2.2.6; Firby's RAPs).

Each call of :meth:`Sequencer.step` is one cycle at the robot's time ``now``:

1. every running activity's monitor is polled (it never blocks); ends go to their tasks;
   results that are not final (an anytime process's) are posted and the monitor polled again;
2. every eligible task (constraints hold, not waiting) runs, highest priority first (ties: the
   older task first), each executing its steps until one has to wait.

Failures go to the task that started the step, which tries its next applicable method; a task
with no method left fails to its parent, and a top-level failure goes into :attr:`Sequencer.report`
with the chain of what failed and why. Resources are semaphores: a primitive that needs a held
resource fails at once (cognizantly) unless its task outranks the holder's, in which case the
holder's task tree is interrupted, its clean-ups run (possibly over several cycles) while the
interrupter waits, and only then is the resource free. The interrupted tree waits in the bin,
keeping its bindings and progress, and resumes when its resources are free again.
"""

from __future__ import annotations

import bisect
import heapq
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from atlantis.sequencer.backends import PrimitiveBackend, ProcessBackend
from atlantis.sequencer.cachables import CachableStore
from atlantis.sequencer.errors import ErrorCode, SchemaError, SequencerError
from atlantis.sequencer.model import (
    AssertStep,
    CachedStep,
    FailStep,
    Library,
    Method,
    PrimitiveDef,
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
    TaskSchema,
    TaskStatus,
    Template,
    Term,
    Value,
    Var,
    WaitStep,
    WhenStep,
)
from atlantis.sequencer.queries import FactsLike as FactsLike  # re-exported: the missions layer
from atlantis.sequencer.queries import Queries, refusal
from atlantis.vocabulary import Outcome

log = logging.getLogger(__name__)
log.addHandler(logging.NullHandler())


@dataclass(frozen=True)
class Failure:
    """Why something failed, and what failure caused it: the chain of a top-level report."""

    what: str
    reason: str
    time: float
    cause: Failure | None = None

    def chain(self) -> list[str]:
        """From the outermost failure to its root cause, one line each."""
        out: list[str] = []
        f: Failure | None = self
        while f is not None:
            out.append(f"{f.what}: {f.reason}")
            f = f.cause
        return out


@dataclass
class Event:
    """One thing the sequencer did; the transcript is rendered from these."""

    time: float
    cycle: int
    kind: str
    depth: int
    data: dict[str, Any]

    def as_json(self) -> dict[str, Any]:
        """The event as a JSON-ready mapping."""
        return {
            "time": self.time,
            "cycle": self.cycle,
            "event": self.kind,
            "depth": self.depth,
            **self.data,
        }


@dataclass
class Activity:
    """A running primitive or deliberative process, started by a task step."""

    id: int
    kind: str  # "primitive" or "process"
    name: str
    label: str
    args: tuple[Value, ...]
    task: Task
    handle: object
    started: float
    deadline: float | None
    resources: tuple[str, ...]
    cleanup: bool
    status: PrimitiveStatus = PrimitiveStatus.INITIATED
    outcome: Outcome | None = None

    @property
    def active(self) -> bool:
        """Still initiated or monitoring."""
        return self.status in (PrimitiveStatus.INITIATED, PrimitiveStatus.MONITORING)


@dataclass
class _Frame:
    steps: tuple[Step, ...]
    pc: int = 0


@dataclass
class Task:
    """A task schema invoked with arguments: an entry of the bin."""

    id: int
    schema: TaskSchema
    args: tuple[Value, ...]
    bindings: dict[str, Value]
    parent: Task | None
    depth: int
    priority: float
    constraints: tuple[tuple[Template, dict[str, Value]], ...]
    status: TaskStatus = TaskStatus.PENDING
    method: Method | None = None
    tried: list[str] = field(default_factory=list)
    frames: list[_Frame] = field(default_factory=list)
    waiting: Activity | Task | None = None
    result: Failure | bool | None = None  # True: what it waited for succeeded
    pending_failure: Failure | None = None
    last_failure: Failure | None = None
    activities: dict[str, Activity] = field(default_factory=dict)
    reserved: list[str] = field(default_factory=list)
    children: list[Task] = field(default_factory=list)
    # clean-up
    cleaning: bool = False
    tree_cleaning: bool = False
    cleanup_frames: list[_Frame] = field(default_factory=list)
    cleanup_queue: list[Task] = field(default_factory=list)
    after_cleanup: str = ""
    held_for_resume: list[str] = field(default_factory=list)
    interrupted_by: Task | None = None
    blocked_on_resource: str = ""
    saved_status: TaskStatus = TaskStatus.PENDING
    to_restart: list[tuple[str, tuple[Value, ...], str]] = field(default_factory=list)
    spawned: dict[str, Task] = field(default_factory=dict)
    saved_wait: tuple[Activity | Task | None, Failure | bool | None] | None = None
    checks: list[Any] = field(default_factory=list)  # the constraints, compiled as reached

    @property
    def label(self) -> str:
        """NAME(args) for messages."""
        args = " ".join(str(a) for a in self.args)
        return f"({self.schema.name}{' ' + args if args else ''})"

    @property
    def root(self) -> Task:
        """The top-level task this one serves."""
        t = self
        while t.parent is not None:
            t = t.parent
        return t

    def subtree(self) -> list[Task]:
        """This task and its live descendants, parents before children."""
        out = [self]
        for c in self.children:
            if c.status not in (TaskStatus.SUCCEEDED, TaskStatus.FAILED):
                out.extend(c.subtree())
        return out

    def is_ancestor_or_self(self, other: Task) -> bool:
        """Whether this task is other or one of its ancestors."""
        t: Task | None = other
        while t is not None:
            if t is self:
                return True
            t = t.parent
        return False


MAX_TASK_DEPTH = 100
"""How deep subtasks may nest (a top-level task is depth 0): a subtask step that would start a
task this deep fails instead, so a task that subtasks itself without end is stopped with a
failure that says so (docs/sequencer.md)."""


class _StepFailed(Exception):
    def __init__(self, failure: Failure) -> None:
        super().__init__(failure.reason)
        self.failure = failure


_DONE_STATES = (TaskStatus.SUCCEEDED, TaskStatus.FAILED)


class Sequencer:
    """The task bin and its interpreter.

    ``facts`` is the fact database (``atlantis.facts.FactBase`` or anything with its interface);
    ``primitives`` and ``processes`` are back ends; ``externals`` are the named predicates a
    cachable's recompute test may call. Step it with the robot's clock: ``step(now)``.
    """

    def __init__(
        self,
        library: Library,
        facts: FactsLike,
        primitives: PrimitiveBackend,
        processes: ProcessBackend | None = None,
        *,
        externals: Mapping[str, Callable[[], bool]] | None = None,
        moving_resource: str = "drive",
        state_reporter: Callable[[float], str | None] | None = None,
    ) -> None:
        self.library = library
        self.facts = facts
        self.primitives = primitives
        self.processes = processes
        self.externals = dict(externals or {})
        self.moving_resource = moving_resource
        self.state_reporter = state_reporter
        self.tasks: list[Task] = []
        self.activities: list[Activity] = []
        self.events: list[Event] = []
        self.report: list[Failure] = []
        self.holders: dict[str, Activity] = {}
        self.reservations: dict[str, Task] = {}
        self.cycle = 0
        self.now = 0.0
        self._next_id = 1
        self.queries = Queries(facts)
        # The cycle's bookkeeping, kept incrementally so that a cycle costs what changed: the
        # unfinished tasks in run order, the activities to poll every cycle (by id, which is
        # start order), the others by the time their back end says they may first answer.
        self._order: list[Task] = []
        self._poll_always: dict[int, Activity] = {}
        self._poll_later: list[tuple[float, int, Activity]] = []
        self._quiet_primitives = getattr(primitives, "quiet_until", None)
        self._quiet_processes = getattr(processes, "quiet_until", None)
        self._some_ended = False
        self.cachables = CachableStore(library.cachables, self.queries, self.externals, self._emit)

    # ----------------------------------------------------------------------------- public

    def add_task(
        self, name: str, args: Sequence[Value] = (), priority: float | None = None
    ) -> Task:
        """Put a top-level task in the bin."""
        schema = self.library.tasks.get(name)
        if schema is None:
            raise SequencerError(f"no task schema named {name}")
        return self._new_task(schema, tuple(args), None, priority)

    @property
    def idle(self) -> bool:
        """No task in the bin is unfinished."""
        return all(t.status in _DONE_STATES for t in self.tasks)

    def robot_status(self) -> str:
        """``MOVING`` while an activity holds the moving resource, else ``STOPPED``."""
        return "MOVING" if self.moving_resource in self.holders else "STOPPED"

    def step(self, now: float) -> None:
        """One cycle at time ``now`` (the robot's clock; it must not go back)."""
        if now < self.now:
            raise SequencerError(f"time went back from {self.now} to {now}")
        self.now = now
        self.cycle += 1
        self._emit("cycle", 0, status=self.robot_status())
        for act in self._due(now):
            self._monitor(act)
            if act.active:
                self._schedule(act)
        # The unfinished tasks (the order is pruned at the end of a cycle in which any ended,
        # and the monitors end none), as they stand now: subtasks put in the bin by this
        # cycle's steps run from the next.
        order = self._order.copy()
        running, pending = TaskStatus.RUNNING, TaskStatus.PENDING
        succeeded, failed = TaskStatus.SUCCEEDED, TaskStatus.FAILED
        for t in order:
            status = t.status
            if status is running and t.result is None and t.waiting is not None:
                if t.pending_failure is None and not t.cleaning and t.method is not None:
                    # Waiting, with nothing delivered: running it would change nothing (its
                    # constraints, were they tested, only decide whether it runs at all).
                    continue
            elif status is succeeded or status is failed:
                continue  # ended by an earlier task's steps this cycle
            elif status is pending and not self._constraints_hold(t):
                continue  # not started: it waits for its constraints (a pure test)
            self._run(t)
        if self._some_ended:
            self._some_ended = False
            self.activities = [a for a in self.activities if a.active]
            self._order = [t for t in self._order if t.status not in _DONE_STATES]
            self.tasks = [t for t in self.tasks if t.status not in _DONE_STATES or t.parent is None]
        self._emit("cycle-end", 0, status=self.robot_status())

    def _due(self, now: float) -> list[Activity]:
        """The active activities whose monitors may answer at ``now``, in start order."""
        due = [a for a in self._poll_always.values() if a.active]
        later = self._poll_later
        if later and later[0][0] <= now:
            while later and later[0][0] <= now:
                act = heapq.heappop(later)[2]
                if act.active:
                    due.append(act)
            due.sort(key=lambda a: a.id)
        return due

    def _schedule(self, act: Activity) -> None:
        """Poll ``act`` every cycle, or from the time its back end says it may first answer
        (``quiet_until``; a scripted outcome's time) or its timeout, whichever is sooner."""
        quiet = self._quiet_primitives if act.kind == "primitive" else self._quiet_processes
        if quiet is None:
            self._poll_always[act.id] = act
            return
        wake = float(quiet(act.handle))
        if act.deadline is not None:
            wake = min(wake, act.deadline)
        heapq.heappush(self._poll_later, (wake, act.id, act))

    def _ended(self, act: Activity) -> None:
        self._poll_always.pop(act.id, None)
        self._some_ended = True

    def cached(self, name: str, args: Sequence[Value] = ()) -> Value:
        """The value of a cachable, recomputed when its recompute test says so (2.2.7)."""
        c = self.library.cachables.get(name)
        if c is None:
            raise SequencerError(f"no cachable named {name}")
        value = self.cachables.value(c, tuple(args), self.now)
        if value is None:
            raise SequencerError(f"cachable {name} has no value (its query has no solution)")
        return value

    def reset_cachable(self, name: str) -> None:
        """Forget a cachable's values, so the next call recomputes."""
        self.cachables.reset(name)

    # ----------------------------------------------------------------------------- tasks

    def _new_task(
        self,
        schema: TaskSchema,
        args: tuple[Value, ...],
        parent: Task | None,
        priority: float | None,
    ) -> Task:
        if len(args) != len(schema.params):
            raise SequencerError(
                f"{schema.name} takes {len(schema.params)} arguments, given {len(args)}"
            )
        bindings = dict(zip(schema.params, args, strict=True))
        if priority is None:
            priority = schema.priority if schema.priority is not None else 0.0
            if parent is not None:
                priority = max(priority, parent.priority)
        inherited = parent.constraints if parent is not None else ()
        own = ((schema.constraints, bindings),) if schema.constraints is not None else ()
        t = Task(
            self._next_id,
            schema,
            args,
            bindings,
            parent,
            0 if parent is None else parent.depth + 1,
            priority,
            inherited + own,
        )
        self._next_id += 1
        self.tasks.append(t)
        bisect.insort(self._order, t, key=lambda x: (-x.priority, x.id))
        if parent is not None:
            parent.children.append(t)
        return t

    def _run(self, t: Task) -> None:
        if t.status is TaskStatus.INTERRUPTED:
            if t.parent is None:
                if t.tree_cleaning:
                    self._run_cleanups(t)
                else:
                    self._try_resume(t)
            return
        if t.cleaning:
            self._run_cleanup_of(t)
            return
        if not self._constraints_hold(t):
            return
        if t.status is TaskStatus.PENDING:
            self._emit("task-start", t.depth, task=t.schema.name, args=list(t.args), id=t.id)
            t.status = TaskStatus.RUNNING
            if t.schema.succeed is not None and self._holds(t.schema.succeed, t.bindings):
                self._succeed(t)
                return
        if t.pending_failure is not None and t.method is not None:
            f, t.pending_failure = t.pending_failure, None
            self._method_failed(t, f)
            return
        if t.method is None:
            self._choose_method(t)
            if t.method is None:
                return
        self._execute(t, t.frames, cleanup=False)

    def _constraints_hold(self, t: Task) -> bool:
        """Whether the task's and its ancestors' constraints hold now. Their bindings are the
        tasks' parameters, fixed at creation, so each is compiled once, the first time it is
        tested (in order, as the test goes: a later one is compiled only when reached)."""
        checks = t.checks
        db, now = self.facts, self.now
        if len(checks) == len(t.constraints):  # all compiled: the cycle's usual case
            for q in checks:
                if not q.holds(db, now):
                    return False
            return True
        for i, (template, bindings) in enumerate(t.constraints):
            if i == len(checks):
                checks.append(self.queries.compile(template, bindings))
            if not checks[i].holds(db, now):
                return False
        return True

    def _choose_method(self, t: Task) -> None:
        candidates: list[tuple[float, int, Method, dict[str, Value]]] = []
        base = dict(zip(t.schema.params, t.args, strict=True))
        for i, m in enumerate(t.schema.methods):
            if m.name in t.tried:
                continue
            b = dict(base)
            if m.when is not None:
                sol = self._first(m.when, b)
                if sol is None:
                    continue
                b.update(sol)
            candidates.append((-m.priority, i, m, b))
        if not candidates:
            reason = "no applicable method left" if t.tried else "no applicable method"
            self._fail(t, Failure(t.label, reason, self.now, t.last_failure))
            return
        candidates.sort(key=lambda c: (c[0], c[1]))
        _, _, m, b = candidates[0]
        for r in m.resources:
            holder = self._conflict(t, r)
            if holder is not None:
                t.tried.append(m.name)
                if self._contend(t, r, holder, cleanup=False):
                    t.tried.remove(m.name)
                    return
                t.last_failure = Failure(
                    f"{t.label} method {m.name}",
                    f"resource {r} is held by {holder.label}",
                    self.now,
                )
                self._emit(
                    "resource-busy",
                    t.depth,
                    task=t.schema.name,
                    resource=r,
                    holder=holder.schema.name,
                )
                return
        t.tried.append(m.name)
        t.method = m
        t.bindings = b
        for r in m.resources:
            self.reservations[r] = t
            t.reserved.append(r)
        t.frames = [_Frame(m.steps)]
        self._emit("method", t.depth, task=t.schema.name, method=m.name, id=t.id)

    def _succeed(self, t: Task) -> None:
        self._end_activities(t)
        self._release(t)
        t.status = TaskStatus.SUCCEEDED
        self._some_ended = True
        self._emit("task-end", t.depth, task=t.schema.name, outcome="completed", id=t.id)
        if t.parent is not None:
            self._deliver(t.parent, t, True)

    def _fail(self, t: Task, failure: Failure) -> None:
        self._abandon_children(t)
        self._end_activities(t)
        self._release(t)
        t.status = TaskStatus.FAILED
        self._some_ended = True
        self._emit(
            "task-end",
            t.depth,
            task=t.schema.name,
            outcome="failed",
            id=t.id,
            reason=failure.reason,
            parent=t.parent.id if t.parent is not None else None,
        )
        if t.parent is not None:
            if not self._deliver(t.parent, t, failure) and t.parent.status not in _DONE_STATES:
                t.parent.pending_failure = failure  # a :go subtask failed
        else:
            self.report.append(failure)
            self._emit("top-level-failure", 0, task=t.schema.name, chain=failure.chain(), id=t.id)
            log.warning("top-level task %s failed: %s", t.label, " <- ".join(failure.chain()))

    def _method_failed(self, t: Task, failure: Failure) -> None:
        m = t.method
        assert m is not None
        if failure.what == t.label:  # the task's own step (fail, a refused resource, ...)
            reason, cause = failure.reason, failure.cause
        elif failure.what.startswith("("):  # a subtask failed
            reason, cause = f"subtask {failure.what} failed", failure
        else:  # a primitive or a process
            reason, cause = failure.reason, failure
        t.last_failure = Failure(f"{t.label} method {m.name}", reason, self.now, cause)
        self._emit(
            "method-failed",
            t.depth,
            task=t.schema.name,
            method=m.name,
            reason=reason,
            id=t.id,
        )
        self._end_activities(t)
        self._abandon_children(t)
        if m.cleanup:
            self._begin_cleanup(t, "next-method")
        else:
            self._next_method(t)

    def _abandon_children(self, t: Task) -> None:
        for c in t.children:
            if c.status in _DONE_STATES:
                continue
            self._abandon_children(c)
            self._end_activities(c)
            self._release(c)
            c.status = TaskStatus.FAILED
            self._some_ended = True
            self._emit(
                "task-end",
                c.depth,
                task=c.schema.name,
                outcome="abandoned",
                id=c.id,
                reason=f"its parent {t.label} gave up the method",
            )

    def _next_method(self, t: Task) -> None:
        self._abandon_children(t)
        t.spawned = {}
        t.pending_failure = None
        self._release(t)
        t.method = None
        t.frames = []
        t.waiting = None
        t.result = None
        self._choose_method(t)

    def _method_done(self, t: Task) -> None:
        if any(c.status not in _DONE_STATES for c in t.spawned.values()):
            return  # the method ends when its :go subtasks have
        t.spawned = {}
        self._end_activities(t)
        params = dict(zip(t.schema.params, t.args, strict=True))
        if t.schema.succeed is not None and not self._holds(t.schema.succeed, params):
            # RAP semantics: a method ran to its end but the goal does not hold yet: try again.
            self._release(t)
            t.method = None
            t.frames = []
            t.tried = []
            return
        self._succeed(t)

    # ----------------------------------------------------------------------------- steps

    def _execute(self, t: Task, frames: list[_Frame], cleanup: bool) -> None:
        """Run steps until one waits; returns when the task waits, fails or finishes."""
        while True:
            if t.waiting is not None:
                if t.result is None:
                    return
                result, t.result = t.result, None
                t.waiting = None
                if isinstance(result, Failure):
                    self._step_failed(t, result, cleanup)
                    return
                frames[-1].pc += 1
            while frames and frames[-1].pc >= len(frames[-1].steps):
                frames.pop()
                if frames:
                    frames[-1].pc += 1
            if not frames:
                if cleanup:
                    self._cleanup_done(t)
                else:
                    self._method_done(t)
                return
            s = frames[-1].steps[frames[-1].pc]
            try:
                advanced = self._do(t, s, frames, cleanup)
            except _StepFailed as err:
                self._step_failed(t, err.failure, cleanup)
                return
            if not advanced:
                return
            if t.status in _DONE_STATES or t.cleaning != cleanup:
                return

    def _step_failed(self, t: Task, failure: Failure, cleanup: bool) -> None:
        if cleanup:
            f = Failure(f"{t.label} clean-up", failure.reason, self.now, failure)
            self.report.append(f)
            self._emit("cleanup-failed", t.depth, task=t.schema.name, chain=f.chain(), id=t.id)
            t.cleanup_frames = []
            self._cleanup_done(t)
        else:
            self._method_failed(t, failure)

    def _value(self, term: Term, b: Mapping[str, Value], s: Step) -> Value:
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

    def _set_parameter(self, t: Task, s: SetStep) -> None:
        """``(set label channel value)``: write one of the ``:parameters`` channels of a running
        primitive of this task through its back end; anything else fails the step."""
        act = t.activities.get(s.label)
        if act is None or act.kind != "primitive" or not act.active:
            raise _StepFailed(
                Failure(t.label, f"(set {s.label} ...): no running primitive {s.label}", self.now)
            )
        prim = self.library.primitives.get(act.name)
        if prim is None or s.channel not in {c for c, _ in prim.parameters}:
            raise _StepFailed(
                Failure(
                    t.label,
                    f"(set {s.label} {s.channel} ...): {act.name} has no parameter {s.channel}",
                    self.now,
                )
            )
        value = self._value(s.value, t.bindings, s)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _StepFailed(
                Failure(
                    t.label, f"(set {s.label} {s.channel} ...): {value!r} is not a number", self.now
                )
            )
        setter = getattr(self.primitives, "set_parameter", None)
        if setter is None:
            raise _StepFailed(
                Failure(t.label, "the primitive back end cannot set parameters", self.now)
            )
        setter(act.handle, s.channel, float(value), self.now)
        self._emit(
            "set-parameter",
            t.depth + 1,
            primitive=act.name,
            channel=s.channel,
            value=float(value),
            id=act.id,
        )

    def _do(self, t: Task, s: Step, frames: list[_Frame], cleanup: bool) -> bool:
        """Execute one step; True if the task may go on to the next step at once."""
        b = t.bindings
        if isinstance(s, PrimitiveStep):
            prim = self.library.primitives.get(s.name)
            if prim is None:
                raise _StepFailed(Failure(t.label, f"no primitive named {s.name}", self.now))
            args = tuple(self._value(a, b, s) for a in s.args)
            act = self._start_primitive(t, prim, args, s.label, cleanup)
            if act is None:
                return False  # waiting for a resource being freed
            if s.wait:
                t.waiting = act
                t.result = None
                return False
            frames[-1].pc += 1
            return True
        if isinstance(s, SubtaskStep):
            schema = self.library.tasks.get(s.name)
            if schema is None:
                raise _StepFailed(Failure(t.label, f"no task named {s.name}", self.now))
            if t.depth + 1 >= MAX_TASK_DEPTH:
                raise _StepFailed(
                    Failure(
                        t.label,
                        f"subtask {s.name} would nest tasks {MAX_TASK_DEPTH} deep, the "
                        "sequencer's bound (a task that subtasks itself without end?)",
                        self.now,
                    )
                )
            child = self._new_task(schema, tuple(self._value(a, b, s) for a in s.args), t, None)
            if not s.wait:
                t.spawned[s.label] = child
                frames[-1].pc += 1
                return True
            t.waiting = child
            t.result = None
            return False
        if isinstance(s, (StopStep, StopProcessStep)):
            act2 = t.activities.get(s.label)
            if act2 is not None and act2.active:
                self._terminate(act2)
            frames[-1].pc += 1
            return True
        if isinstance(s, SetStep):
            self._set_parameter(t, s)
            frames[-1].pc += 1
            return True
        if isinstance(s, WaitStep):
            sub = t.spawned.get(s.label)
            if sub is not None:
                if sub.status not in _DONE_STATES:
                    t.waiting = sub
                    t.result = None
                    return False
                if sub.status is TaskStatus.FAILED:
                    t.pending_failure = None  # kept for this task by _fail: handled here
                    raise _StepFailed(Failure(t.label, f"subtask {sub.label} failed", self.now))
                frames[-1].pc += 1
                return True
            act3 = t.activities.get(s.label)
            if act3 is None:
                raise _StepFailed(Failure(t.label, f"no activity labelled {s.label}", self.now))
            if act3.active:
                t.waiting = act3
                t.result = None
                return False
            if act3.outcome is not None and not act3.outcome.succeeded:
                t.pending_failure = None  # _finish kept it for this task: handled here
                raise _StepFailed(
                    Failure(t.label, f"{act3.name} failed: {act3.outcome.reason}", self.now)
                )
            frames[-1].pc += 1
            return True
        if isinstance(s, StartProcessStep):
            if self.processes is None:
                raise _StepFailed(Failure(t.label, "no process back end", self.now))
            pargs = tuple(self._value(a, b, s) for a in s.args)
            handle = self.processes.start(s.name, pargs, self.now)
            act4 = Activity(
                self._next_id,
                "process",
                s.name,
                s.label,
                pargs,
                t,
                handle,
                self.now,
                None,
                (),
                cleanup,
                PrimitiveStatus.MONITORING,
            )
            self._next_id += 1
            self.activities.append(act4)
            self._schedule(act4)
            t.activities[s.label] = act4
            self._emit("process-start", t.depth + 1, process=s.name, args=list(pargs), id=act4.id)
            frames[-1].pc += 1
            return True
        if isinstance(s, AssertStep):
            text = s.fact.render(b)
            if any(isinstance(p, Var) and p.name not in b for p in s.fact.parts):
                raise _StepFailed(
                    Failure(t.label, f"cannot assert a fact with variables: {text}", self.now)
                )
            try:
                self.facts.assert_fact(text, time=self.now, lifetime=s.lifetime)
            except Exception as err:  # the fact base is a protocol: whatever it raises, say where
                w = s.where
                raise SchemaError(
                    ErrorCode.BAD_FACT,
                    f"the fact base refuses the fact {text}: {refusal(err)}",
                    w.filename,
                    w.line,
                    w.column,
                ) from None
            self._emit("assert", t.depth, fact=text)
            frames[-1].pc += 1
            return True
        if isinstance(s, RetractStep):
            text = s.pattern.render(b)
            n = self.facts.retract(text)
            self._emit("retract", t.depth, pattern=text, count=n)
            frames[-1].pc += 1
            return True
        if isinstance(s, WhenStep):
            sol = self._first(s.query, b)
            if sol is not None:
                b.update(sol)
            branch = s.then if sol is not None else s.otherwise
            frames.append(_Frame(branch))
            return True
        if isinstance(s, CachedStep):
            c = self.library.cachables.get(s.name)
            if c is None:
                raise _StepFailed(Failure(t.label, f"no cachable named {s.name}", self.now))
            v = self.cachables.value(c, tuple(self._value(a, b, s) for a in s.args), self.now)
            if v is None:
                raise _StepFailed(Failure(t.label, f"cachable {s.name} has no value", self.now))
            b[s.var] = v
            frames[-1].pc += 1
            return True
        if isinstance(s, SayStep):
            out = s.text
            for a in s.args:
                out = out.replace("~a", str(self._value(a, b, s)), 1)
            self._emit("say", t.depth, text=out, task=t.schema.name)
            frames[-1].pc += 1
            return True
        if isinstance(s, FailStep):
            raise _StepFailed(Failure(t.label, s.reason, self.now))
        raise AssertionError(f"unknown step {s!r}")

    # ----------------------------------------------------------------------------- resources

    def _conflict(self, t: Task, r: str) -> Task | None:
        """The task whose activity or reservation keeps r from t, or None if t may take it."""
        act = self.holders.get(r)
        if act is not None:
            return act.task
        owner = self.reservations.get(r)
        if owner is not None and not owner.is_ancestor_or_self(t):
            return owner
        return None

    def _contend(self, t: Task, r: str, holder: Task, cleanup: bool) -> bool:
        """Decide a conflict over r: True if t is to wait (the holder's tree is interrupted or
        cleaning up), False if t's step fails at once."""
        root = holder.root
        if cleanup or root is t.root:
            return False
        if root.status is TaskStatus.INTERRUPTED and root.tree_cleaning:
            if root.interrupted_by is not None and root.interrupted_by.root is t.root:
                return True
            return False
        if t.priority > root.priority:
            self._interrupt(root, t, r)
            return True
        return False

    def _start_primitive(
        self, t: Task, prim: PrimitiveDef, args: tuple[Value, ...], label: str, cleanup: bool
    ) -> Activity | None:
        for r in prim.resources:
            holder_task = self._conflict(t, r)
            if holder_task is None:
                continue
            if self._contend(t, r, holder_task, cleanup):
                if t.blocked_on_resource != r:
                    self._emit(
                        "resource-wait",
                        t.depth + 1,
                        primitive=prim.name,
                        resource=r,
                        holder=holder_task.schema.name,
                    )
                t.blocked_on_resource = r
                return None
            holder_act = self.holders.get(r)
            by = f"activity {holder_act.name}" if holder_act else "task"
            reason = f"resource {r} is held by {by} of {holder_task.label}"
            self._emit(
                "primitive-end",
                t.depth + 1,
                primitive=prim.name,
                args=list(args),
                outcome="failed",
                reason=reason,
                id=0,
                task_id=t.id,
            )
            raise _StepFailed(Failure(f"{prim.name}", reason, self.now))
        t.blocked_on_resource = ""
        bound = dict(zip(prim.params, args, strict=True))
        handle = self.primitives.start(prim, bound, self.now)
        deadline = self.now + prim.timeout if prim.timeout is not None else None
        act = Activity(
            self._next_id,
            "primitive",
            prim.name,
            label,
            args,
            t,
            handle,
            self.now,
            deadline,
            prim.resources,
            cleanup,
        )
        self._next_id += 1
        for r in prim.resources:
            if r in self.holders:  # the invariant the semaphores exist for
                raise AssertionError(f"resource {r} taken twice")
            self.holders[r] = act
        self.activities.append(act)
        self._schedule(act)
        old = t.activities.get(label)
        if old is not None and old.active:
            self._terminate(old)
        t.activities[label] = act
        self._emit(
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

    def _release(self, t: Task) -> None:
        for r in t.reserved:
            if self.reservations.get(r) is t:
                del self.reservations[r]
        t.reserved = []

    # ----------------------------------------------------------------------------- activities

    def _monitor(self, act: Activity) -> None:
        outcome: Outcome | None
        while True:
            if act.kind == "primitive":
                outcome = self.primitives.poll(act.handle, self.now)
                if outcome is None and act.deadline is not None and self.now >= act.deadline:
                    outcome = Outcome(False, "timeout")
            else:
                assert self.processes is not None
                outcome = self.processes.poll(act.handle, self.now)
            if outcome is None:
                return
            self._post(outcome)
            if outcome.final:
                break
            # An anytime result: posted while the activity runs on; the back end may have more.
            self._result(act, outcome)
        self._finish(act, outcome)

    def _post(self, outcome: Outcome) -> None:
        if outcome.posted:  # the process put its facts into the database itself
            return
        for text in outcome.retracts:
            self.facts.retract(text)
        for text in outcome.asserts:
            self.facts.assert_fact(text, time=self.now, lifetime=None)

    def _result(self, act: Activity, outcome: Outcome) -> None:
        data: dict[str, Any] = {
            act.kind: act.name,
            "args": list(act.args),
            "id": act.id,
            "task_id": act.task.id,
            "asserts": list(outcome.asserts),
            "retracts": list(outcome.retracts),
        }
        if outcome.time is not None:
            data["at"] = outcome.time
        self._emit(f"{act.kind}-result", act.task.depth + 1, **data)

    def _finish(self, act: Activity, outcome: Outcome) -> None:
        act.outcome = outcome
        act.status = PrimitiveStatus.SUCCEEDED if outcome.succeeded else PrimitiveStatus.FAILED
        if act.kind == "primitive":
            self.primitives.terminate(act.handle, self.now)
        self._free(act)
        data: dict[str, Any] = {
            act.kind: act.name,
            "args": list(act.args),
            "id": act.id,
            "outcome": "completed" if outcome.succeeded else "failed",
            "task_id": act.task.id,
        }
        if not outcome.succeeded:
            data["reason"] = outcome.reason
        if outcome.asserts:
            data["asserts"] = list(outcome.asserts)
        if outcome.time is not None:
            data["at"] = outcome.time
        if act.kind == "primitive" and self.state_reporter is not None:
            state = self.state_reporter(self.now)
            if state:
                data["state"] = state
        self._emit(f"{act.kind}-end", act.task.depth + 1, **data)
        t = act.task
        failure = (
            None
            if outcome.succeeded
            else Failure(f"{act.kind} {act.name}", outcome.reason, self.now)
        )
        if not self._deliver(t, act, True if failure is None else failure):
            if failure is not None and t.status not in _DONE_STATES:
                t.pending_failure = failure

    def _deliver(self, t: Task, source: Activity | Task, result: Failure | bool) -> bool:
        """Give the outcome of what t waits for to t (or to its wait saved for a clean-up);
        False if t was not waiting for it."""
        if t.waiting is source:
            t.result = result
            return True
        if t.saved_wait is not None and t.saved_wait[0] is source:
            t.saved_wait = (source, result)
            return True
        return False

    def _free(self, act: Activity) -> None:
        self._ended(act)
        for r in act.resources:
            if self.holders.get(r) is act:
                del self.holders[r]

    def _terminate(self, act: Activity) -> None:
        if not act.active:
            return
        act.status = PrimitiveStatus.TERMINATED
        if act.kind == "primitive":
            self.primitives.terminate(act.handle, self.now)
        elif self.processes is not None:
            self.processes.stop(act.handle, self.now)
        self._free(act)
        self._emit(
            f"{act.kind}-end",
            act.task.depth + 1,
            **{act.kind: act.name},
            args=list(act.args),
            id=act.id,
            outcome="terminated",
            task_id=act.task.id,
        )

    def _end_activities(self, t: Task) -> None:
        for act in list(t.activities.values()):
            if act.active:
                self._terminate(act)
        t.activities = {}

    # ----------------------------------------------------------------------------- Wesson Oil

    def _interrupt(self, root: Task, by: Task, resource: str) -> None:
        """Interrupt root's tree for ``by``: stop its activities (their resources stay reserved
        for the tree), queue the clean-ups innermost first."""
        self._emit(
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
                if act.active and act.kind == "primitive":  # processes think on meanwhile
                    res = [r for r in act.resources if self.holders.get(r) is act]
                    self._terminate(act)
                    if t.waiting is not act and not act.cleanup:
                        t.to_restart.append((act.name, act.args, act.label))  # a :go one
                    for r in res:
                        self.reservations[r] = root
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
        root.tree_cleaning = True
        root.cleanup_queue = [
            t for t in reversed(tree) if t.method is not None and t.method.cleanup
        ]

    def _begin_cleanup(self, t: Task, after: str) -> None:
        assert t.method is not None
        t.cleaning = True
        t.after_cleanup = after
        t.cleanup_frames = [_Frame(t.method.cleanup)]
        if after == "interrupted":  # the steps resume afterwards: keep what they wait for
            t.saved_wait = (t.waiting, t.result)
        t.waiting = None
        t.result = None
        self._emit(
            "cleanup-start", t.depth, task=t.schema.name, id=t.id, method=t.method.name, why=after
        )

    def _run_cleanup_of(self, t: Task) -> None:
        self._execute(t, t.cleanup_frames, cleanup=True)

    def _run_cleanups(self, root: Task) -> None:
        while root.cleanup_queue:
            t = root.cleanup_queue[0]
            if not t.cleaning:
                self._begin_cleanup(t, "interrupted")
            self._execute(t, t.cleanup_frames, cleanup=True)
            if t.cleaning:
                return  # waits for a clean-up step; more cycles
        root.tree_cleaning = False
        for t in root.subtree():
            for r in list(t.reserved):
                if self.reservations.get(r) is t:
                    del self.reservations[r]
            if t is not root:
                t.reserved = []
        for r in list(root.reserved):
            if self.reservations.get(r) is root:
                del self.reservations[r]
        root.reserved = []
        self._emit(
            "interrupted",
            root.depth,
            task=root.schema.name,
            id=root.id,
            by=root.interrupted_by.schema.name if root.interrupted_by else "",
        )

    def _cleanup_done(self, t: Task) -> None:
        t.cleaning = False
        t.cleanup_frames = []
        t.waiting = None
        t.result = None
        if t.saved_wait is not None:
            (t.waiting, t.result), t.saved_wait = t.saved_wait, None
            w = t.waiting
            if isinstance(w, Activity) and not w.active and t.result is None:
                ok = w.outcome is not None and w.outcome.succeeded
                t.result = True if ok else Failure(f"{w.kind} {w.name}", "ended", self.now)
        for act in list(t.activities.values()):
            if act.active and act.cleanup:
                self._terminate(act)
        self._emit("cleanup-end", t.depth, task=t.schema.name, id=t.id)
        after, t.after_cleanup = t.after_cleanup, ""
        root = t.root
        if root.cleanup_queue and root.cleanup_queue[0] is t:
            root.cleanup_queue.pop(0)
        if after == "next-method":
            if t.status is TaskStatus.INTERRUPTED:
                t.method = None  # the next method is chosen on resumption
                t.frames = []
            else:
                self._next_method(t)

    def _try_resume(self, root: Task) -> None:
        tree = root.subtree()
        for r in root.held_for_resume:
            if r in self.holders or (
                r in self.reservations and not any(self.reservations[r] is x for x in tree)
            ):
                return
        if not self._constraints_hold(root):
            return
        for t in tree:
            t.status = t.saved_status
            if t.method is not None:
                for r in t.method.resources:
                    if r not in self.reservations:
                        self.reservations[r] = t
                        t.reserved.append(r)
        root.interrupted_by = None
        root.held_for_resume = []
        self._emit("resume", root.depth, task=root.schema.name, id=root.id)
        for t in tree:
            restart, t.to_restart = t.to_restart, []
            for name, args, label in restart:
                try:
                    act = self._start_primitive(
                        t, self.library.primitives[name], args, label, cleanup=False
                    )
                except _StepFailed as err:
                    t.pending_failure = err.failure
                    continue
                if act is None:
                    t.blocked_on_resource = ""
                    t.pending_failure = Failure(
                        f"primitive {name}",
                        "could not be restarted after the interruption",
                        self.now,
                    )

    # ----------------------------------------------------------------------------- queries

    def _first(self, template: Template, bindings: Mapping[str, Value]) -> dict[str, Value] | None:
        return self.queries.first(template, bindings, self.now)

    def _holds(self, template: Template, bindings: Mapping[str, Value]) -> bool:
        return self.queries.holds(template, bindings, self.now)

    # ----------------------------------------------------------------------------- events

    def _emit(self, kind: str, depth: int, **data: Any) -> None:
        self.events.append(Event(self.now, self.cycle, kind, depth, data))
