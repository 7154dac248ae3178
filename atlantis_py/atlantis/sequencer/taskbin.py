"""The task bin: the sequencer's interpreter (Gat 1991, 2.2.4-2.2.6; Firby's RAPs).

Each call of :meth:`Sequencer.step` is one cycle at the robot's time ``now``:

1. every running activity's monitor is polled (it never blocks); ends go to their tasks;
   results that are not final (an anytime process's) are posted and the monitor polled again;
2. every eligible task (constraints hold, not waiting) runs, highest priority first (ties: the
   older task first), each executing its steps until one has to wait. A task's constraint
   answer is kept while the fact base's generation and next expiry say it cannot have changed,
   so a task blocked by its constraints costs a comparison, not its queries.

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
from typing import Any

from atlantis.sequencer import methods, preemption, resources, steps
from atlantis.sequencer.backends import PrimitiveBackend, ProcessBackend
from atlantis.sequencer.cachables import CachableStore
from atlantis.sequencer.errors import SequencerError
from atlantis.sequencer.model import (
    Library,
    PrimitiveStatus,
    TaskSchema,
    TaskStatus,
    Template,
    Value,
)
from atlantis.sequencer.queries import FactsLike as FactsLike  # re-exported: the missions layer
from atlantis.sequencer.queries import Queries
from atlantis.sequencer.records import (
    DONE_STATES,
    MAX_TASK_DEPTH,
    Activity,
    ConstraintTest,
    Event,
    Failure,
    Interruption,
    Progress,
    Task,
)
from atlantis.vocabulary import Outcome

__all__ = ["MAX_TASK_DEPTH", "Activity", "Event", "FactsLike", "Failure", "Sequencer", "Task"]

log = logging.getLogger(__name__)
log.addHandler(logging.NullHandler())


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
        # A fact base that counts its changes lets a blocked task's constraints go untested
        # until a fact changes or expires (taskbin._constraints_hold).
        self._tracks_changes = hasattr(facts, "generation") and hasattr(facts, "next_expiry")
        self._stable_generation = -1
        self._stable_now = 0.0
        self._stable_until = 0.0
        self.cachables = CachableStore(library.cachables, self.queries, self.externals, self._emit)

    # The parts of the bin, each in its module (see the module docstring).
    _choose_method = methods.choose_method
    _succeed = methods.succeed
    _fail = methods.fail
    _method_failed = methods.method_failed
    _abandon_children = methods.abandon_children
    _next_method = methods.next_method
    _method_done = methods.method_done
    _execute = steps.execute
    _step_failed = steps.step_failed
    _value = steps.value
    _set_parameter = steps.set_parameter
    _do = steps.do
    _conflict = resources.conflict
    _contend = resources.contend
    _start_primitive = resources.start_primitive
    _release = resources.release
    _free = resources.free
    _interrupt = preemption.interrupt
    _begin_cleanup = preemption.begin_cleanup
    _run_cleanup_of = preemption.run_cleanup_of
    _run_cleanups = preemption.run_cleanups
    _cleanup_done = preemption.cleanup_done
    _try_resume = preemption.try_resume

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
        return all(t.status in DONE_STATES for t in self.tasks)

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
        # A pending task's kept constraint answer stands while the base's generation is the one
        # it was found at and no fact has expired since (_constraints_hold); the generation is
        # read again after each task runs, since its steps may change facts.
        track = self._tracks_changes
        generation = self.facts.generation if track else None  # type: ignore[attr-defined]
        for t in order:
            status = t.status
            if status is pending:
                test = t.constraints
                if test.generation == generation and now <= test.until:
                    if not test.held:
                        continue  # still blocked: nothing it asks about has changed
                elif not self._test_constraints(test, generation):
                    continue  # not started: it waits for its constraints (a pure test)
            elif status is running:
                progress = t.progress
                if progress.result is None and progress.waiting is not None:
                    if (
                        progress.pending_failure is None
                        and progress.method is not None
                        and not t.cleanup.running
                    ):
                        # Waiting, with nothing delivered: running it would change nothing
                        # (its constraints, were they tested, only decide whether it runs).
                        continue
            elif status is succeeded or status is failed:
                continue  # ended by an earlier task's steps this cycle
            self._run(t)
            if track:
                generation = self.facts.generation  # type: ignore[attr-defined]
        if self._some_ended:
            self._some_ended = False
            self.activities = [a for a in self.activities if a.active]
            self._order = [t for t in self._order if t.status not in DONE_STATES]
            self.tasks = [t for t in self.tasks if t.status not in DONE_STATES or t.parent is None]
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
        inherited = parent.constraints.templates if parent is not None else ()
        own = ((schema.constraints, bindings),) if schema.constraints is not None else ()
        t = Task(
            self._next_id,
            schema,
            args,
            parent,
            0 if parent is None else parent.depth + 1,
            priority,
            ConstraintTest(inherited + own),
            Progress(bindings),
        )
        self._next_id += 1
        self.tasks.append(t)
        bisect.insort(self._order, t, key=lambda x: (-x.priority, x.id))
        if parent is not None:
            parent.children.append(t)
        return t

    def _run(self, t: Task) -> None:
        if t.status is TaskStatus.INTERRUPTED:
            # the interrupted subtree's root drives it; its other tasks wait with it
            if t.interrupted.state is Interruption.CLEANING_UP:
                self._run_cleanups(t)
            elif t.interrupted.state is Interruption.WAITING:
                self._try_resume(t)
            return
        if t.cleanup.running:
            self._run_cleanup_of(t)
            return
        if not self._constraints_hold(t):
            return
        if t.status is TaskStatus.PENDING:
            self._emit("task-start", t.depth, task=t.schema.name, args=list(t.args), id=t.id)
            t.status = TaskStatus.RUNNING
            if t.schema.succeed is not None and self._holds(t.schema.succeed, t.progress.bindings):
                self._succeed(t)
                return
        if t.progress.pending_failure is not None and t.progress.method is not None:
            f, t.progress.pending_failure = t.progress.pending_failure, None
            self._method_failed(t, f)
            return
        if t.progress.method is None:
            self._choose_method(t)
            if t.progress.method is None:
                return
        self._execute(t, t.progress.frames, cleanup=False)

    def _constraints_hold(self, t: Task) -> bool:
        """Whether the task's and its ancestors' constraints hold now. The answer is kept while
        the fact base says no answer can have changed (its generation is the same and no fact
        has expired since: :class:`~.records.ConstraintTest`); a base without a generation is
        asked every time."""
        test = t.constraints
        generation = self.facts.generation if self._tracks_changes else None  # type: ignore[attr-defined]
        if generation is not None and generation == test.generation and self.now <= test.until:
            return test.held
        return self._test_constraints(test, generation)

    def _test_constraints(self, test: ConstraintTest, generation: int | None) -> bool:
        """Ask the constraints' queries, in order, until one fails, and keep the answer with
        the base's ``generation`` (None: keep nothing). Their bindings are the tasks'
        parameters, fixed at creation, so each is compiled once, the first time the test
        reaches it."""
        compiled = test.compiled
        db, now = self.facts, self.now
        held = True
        if len(compiled) == len(test.templates):  # all compiled: the usual case
            for q in compiled:
                if not q.holds(db, now):
                    held = False
                    break
        else:
            for i, (template, bindings) in enumerate(test.templates):
                if i == len(compiled):
                    compiled.append(self.queries.compile(template, bindings))
                if not compiled[i].holds(db, now):
                    held = False
                    break
        if generation is not None:
            # Until when, the facts staying as they are, every query answers as it does now:
            # the base's next expiry, asked once a generation and time.
            if self._stable_generation != generation or self._stable_now != now:
                self._stable_generation, self._stable_now = generation, now
                self._stable_until = float(self.facts.next_expiry(now))  # type: ignore[attr-defined]
            test.generation, test.held, test.until = generation, held, self._stable_until
        return held

    # ----------------------------------------------------------------------------- steps

    # ----------------------------------------------------------------------------- resources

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
            if failure is not None and t.status not in DONE_STATES:
                t.progress.pending_failure = failure

    def _deliver(self, t: Task, source: Activity | Task, result: Failure | bool) -> bool:
        """Give the outcome of what t waits for to t (or to its wait saved for a clean-up);
        False if t was not waiting for it."""
        if t.progress.waiting is source:
            t.progress.result = result
            return True
        if t.cleanup.saved_wait is not None and t.cleanup.saved_wait[0] is source:
            t.cleanup.saved_wait = (source, result)
            return True
        return False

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
        for act in list(t.holdings.activities.values()):
            if act.active:
                self._terminate(act)
        t.holdings.activities = {}

    # ----------------------------------------------------------------------------- Wesson Oil

    # ----------------------------------------------------------------------------- queries

    def _first(self, template: Template, bindings: Mapping[str, Value]) -> dict[str, Value] | None:
        return self.queries.first(template, bindings, self.now)

    def _holds(self, template: Template, bindings: Mapping[str, Value]) -> bool:
        return self.queries.holds(template, bindings, self.now)

    # ----------------------------------------------------------------------------- events

    def _emit(self, kind: str, depth: int, **data: Any) -> None:
        self.events.append(Event(self.now, self.cycle, kind, depth, data))
