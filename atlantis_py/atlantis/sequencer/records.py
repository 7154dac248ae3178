"""The task bin's records: tasks, activities, failures and events, and the bounds they keep.

Plain data: the task bin (taskbin.py) and its parts (methods.py, steps.py, resources.py,
preemption.py) change them; nothing here runs a step. A :class:`Task` keeps its identity fixed
and its changing state in one record per concern (:class:`Progress`, :class:`Holdings`,
:class:`Cleanup`, :class:`Interrupted`, :class:`ConstraintTest`), each changed by one part of
the bin (docs/sequencer.md, "A task's parts").
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

from atlantis.sequencer.model import (
    Method,
    PrimitiveStatus,
    Step,
    TaskSchema,
    TaskStatus,
    Template,
    Value,
)
from atlantis.vocabulary import Outcome


class Interruption(enum.Enum):
    """Where a top-level task tree is in an interruption: the one state machine of preemption.

    ``NONE`` --interrupted--> ``CLEANING_UP`` --its last clean-up ends--> ``WAITING``
    --its resources are free and its constraints hold--> ``NONE`` (resumed). The tasks of an
    interrupted tree have status ``INTERRUPTED`` from the interruption to the resumption; the
    tree's root carries this state (preemption.py does every transition).
    """

    NONE = "none"
    """Not interrupted, or resumed."""
    CLEANING_UP = "cleaning-up"
    """Its primitive activities are terminated and the resources they held reserved for the
    tree; the clean-ups of its tasks run innermost first, over as many cycles as they take,
    while the interrupter waits; another task wanting those resources fails at once."""
    WAITING = "waiting"
    """Its clean-ups have run and its resources are released; it waits in the bin, keeping its
    bindings, methods and step positions, until the resources it held are free again."""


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


@dataclass(slots=True)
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


@dataclass(slots=True)
class Frame:
    """A run of steps (a method's, a clean-up's, a ``when`` branch's) and the next one's index."""

    steps: tuple[Step, ...]
    pc: int = 0


@dataclass(slots=True)
class ConstraintTest:
    """A task's constraints (its ancestors' and its own, each with the bindings of the task that
    wrote it), compiled once as the test reaches them, and the last answer with how long it
    stands: while the fact base's ``generation`` is the one it was found at and the time is at
    most ``until`` (the base's next expiry then), no query can answer otherwise, so the test is
    not run again (a blocked task costs a comparison a cycle, not its queries)."""

    templates: tuple[tuple[Template, dict[str, Value]], ...]
    compiled: list[Any] = field(default_factory=list)
    generation: int = -1
    until: float = -math.inf
    held: bool = False


@dataclass(slots=True)
class Progress:
    """Where a task is in its methods: the method under way and those tried, its bindings (the
    parameters, then what the method's ``:when`` and its steps bound), the frames of steps
    with the next step of each, what the current step waits for and what it delivered, and
    the failures still to handle. A new method starts them afresh (methods.py)."""

    bindings: dict[str, Value]
    method: Method | None = None
    tried: list[str] = field(default_factory=list)
    frames: list[Frame] = field(default_factory=list)
    waiting: Activity | Task | None = None
    """The activity or subtask the current step waits for."""
    result: Failure | bool | None = None
    """What ``waiting`` ended with (True: success), until the step loop takes it."""
    pending_failure: Failure | None = None
    """A failure delivered while the task was not waiting for it (a ``:go`` activity's or
    subtask's): the method fails with it when the task next runs."""
    last_failure: Failure | None = None
    """Why the last method failed: the cause of the task's failure when none is left."""
    spawned: dict[str, Task] = field(default_factory=dict)
    """The method's ``:go`` subtasks by label; the method ends only when they have."""


@dataclass(slots=True)
class Holdings:
    """What a task holds (resources.py): its activities by label, the resources its method
    reserves, and the resource a primitive step waits to be freed ('' when none)."""

    activities: dict[str, Activity] = field(default_factory=dict)
    reserved: list[str] = field(default_factory=list)
    waiting_for: str = ""


@dataclass(slots=True)
class Cleanup:
    """A task's own clean-up (preemption.py): running after a failed method (``then`` is
    ``next-method``) or in an interruption of its subtree (``interrupted``), its frames of
    steps, and the wait its method's steps resume with afterwards."""

    running: bool = False
    then: str = ""
    frames: list[Frame] = field(default_factory=list)
    saved_wait: tuple[Activity | Task | None, Failure | bool | None] | None = None


@dataclass(slots=True)
class Interrupted:
    """A task's part in an interruption (preemption.py). On the interrupted subtree's root:
    the :class:`Interruption` state machine, the clean-ups still to run (innermost first), the
    task it yielded to and the resources it waits to take back. On every task of the subtree:
    its status before, and the ``:go`` primitives and processes stopped, to start again on
    resumption."""

    state: Interruption = Interruption.NONE
    cleanups: list[Task] = field(default_factory=list)
    by: Task | None = None
    held: list[str] = field(default_factory=list)
    status_before: TaskStatus = TaskStatus.PENDING
    primitives: list[tuple[str, tuple[Value, ...], str]] = field(default_factory=list)
    processes: list[tuple[str, tuple[Value, ...], str]] = field(default_factory=list)


#: The fields of a task fixed at its creation.
_IDENTITY = frozenset({"id", "schema", "args", "parent", "depth", "priority", "constraints"})


@dataclass(eq=False, slots=True)
class Task:
    """A task schema invoked with arguments: an entry of the bin.

    Its identity (``id`` .. ``priority``) and its constraints are fixed at creation; its
    lifecycle is ``status``; everything else that changes is grouped by concern, each in its
    own record: :class:`Progress` (methods and steps), :class:`Holdings` (activities and
    resources), :class:`Cleanup` (its clean-up), :class:`Interrupted` (preemption) and
    :class:`ConstraintTest` (the compiled constraints and their kept answer).
    """

    id: int
    schema: TaskSchema
    args: tuple[Value, ...]
    parent: Task | None
    depth: int
    priority: float
    constraints: ConstraintTest
    progress: Progress
    status: TaskStatus = TaskStatus.PENDING
    children: list[Task] = field(default_factory=list)
    holdings: Holdings = field(default_factory=Holdings)
    cleanup: Cleanup = field(default_factory=Cleanup)
    interrupted: Interrupted = field(default_factory=Interrupted)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _IDENTITY and hasattr(self, name):
            raise AttributeError(f"a task's {name} is fixed when it is created")
        object.__setattr__(self, name, value)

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

    def contested_subtree(self, resource: str) -> Task:
        """The root of the subtree that holds ``resource`` for this task (which holds it or
        serves a task that reserves it): the outermost task from this one up to its top-level
        task that reserves it, else this task. An interruption takes that subtree only."""
        top: Task = self
        t: Task | None = self
        while t is not None:
            if resource in t.holdings.reserved:
                top = t
            t = t.parent
        return top

    def interrupted_root(self) -> Task | None:
        """The root of the interrupted subtree this task is in (itself or an ancestor whose
        :class:`Interruption` is not ``NONE``), or None."""
        t: Task | None = self
        while t is not None:
            if t.interrupted.state is not Interruption.NONE:
                return t
            t = t.parent
        return None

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


class StepFailed(Exception):
    """A step failed: its failure, raised to the task's step loop (steps.py)."""

    def __init__(self, failure: Failure) -> None:
        super().__init__(failure.reason)
        self.failure = failure


DONE_STATES = (TaskStatus.SUCCEEDED, TaskStatus.FAILED)
