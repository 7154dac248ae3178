"""The task bin's records: tasks, activities, failures and events, and the bounds they keep.

Plain mutable data: the task bin (taskbin.py) and its parts (methods.py, steps.py,
resources.py, preemption.py) change them; nothing here runs a step.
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
class Frame:
    """A run of steps (a method's, a clean-up's, a ``when`` branch's) and the next one's index."""

    steps: tuple[Step, ...]
    pc: int = 0


@dataclass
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
    constraints: ConstraintTest
    status: TaskStatus = TaskStatus.PENDING
    method: Method | None = None
    tried: list[str] = field(default_factory=list)
    frames: list[Frame] = field(default_factory=list)
    waiting: Activity | Task | None = None
    result: Failure | bool | None = None  # True: what it waited for succeeded
    pending_failure: Failure | None = None
    last_failure: Failure | None = None
    activities: dict[str, Activity] = field(default_factory=dict)
    reserved: list[str] = field(default_factory=list)
    children: list[Task] = field(default_factory=list)
    # clean-up of this task (after a failed method, or in an interruption of its tree)
    cleaning: bool = False
    # interruption: the state machine (on a tree's root) and what resumption needs
    interruption: Interruption = Interruption.NONE
    cleanup_frames: list[Frame] = field(default_factory=list)
    cleanup_queue: list[Task] = field(default_factory=list)
    after_cleanup: str = ""
    held_for_resume: list[str] = field(default_factory=list)
    interrupted_by: Task | None = None
    blocked_on_resource: str = ""
    saved_status: TaskStatus = TaskStatus.PENDING
    to_restart: list[tuple[str, tuple[Value, ...], str]] = field(default_factory=list)
    processes_to_restart: list[tuple[str, tuple[Value, ...], str]] = field(default_factory=list)
    spawned: dict[str, Task] = field(default_factory=dict)
    saved_wait: tuple[Activity | Task | None, Failure | bool | None] | None = None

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
            if resource in t.reserved:
                top = t
            t = t.parent
        return top

    def interrupted_root(self) -> Task | None:
        """The root of the interrupted subtree this task is in (itself or an ancestor whose
        :class:`Interruption` is not ``NONE``), or None."""
        t: Task | None = self
        while t is not None:
            if t.interruption is not Interruption.NONE:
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
