"""The typed model of the schema language: tasks, methods, steps, primitives and cachables.

The parser (:mod:`atlantis.sequencer.parse`) builds these from ``*.schema`` files; the task bin
(:mod:`atlantis.sequencer.taskbin`) runs them. They are plain frozen data, so a library can be
inspected, compared and shared between runs.
"""

from __future__ import annotations

import enum
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

# The shared vocabulary, re-exported: the sequencer's model has always offered these names.
from atlantis.vocabulary import Value as Value
from atlantis.vocabulary import render_value as render_value


@dataclass(frozen=True)
class Var:
    """A variable of the schema language, ``?name``; bound by parameters and query solutions."""

    name: str


#: A term in a step: a literal value or a variable (``Var``).
Term = Value | Var


@dataclass(frozen=True)
class Where:
    """A source position, kept on every definition and step for messages and the transcript."""

    filename: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.filename}:{self.line}:{self.column}"


@dataclass(frozen=True)
class Template:
    """A fact-database query or fact with holes for variables, rendered against bindings.

    ``parts`` alternates literal text and variables; rendering substitutes bound variables and
    leaves unbound ones as ``?name``, so the query can bind them.
    """

    parts: tuple[str | Var, ...]
    where: Where

    def variables(self) -> set[str]:
        """The names of the variables the template mentions."""
        return set(self.names)

    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        """The variable names in order of first mention (the key of a rendered query)."""
        return tuple(dict.fromkeys(p.name for p in self.parts if isinstance(p, Var)))

    def render(self, bindings: Mapping[str, Value]) -> str:
        """The text with every bound variable replaced by its value."""
        out: list[str] = []
        for p in self.parts:
            if isinstance(p, Var):
                out.append(render_value(bindings[p.name]) if p.name in bindings else "?" + p.name)
            else:
                out.append(p)
        return "".join(out)


class TaskStatus(enum.Enum):
    """Where a task is in its lifecycle. A task never leaves SUCCEEDED or FAILED."""

    PENDING = "pending"
    """In the bin, not yet started: its succeed test and methods have not been looked at."""
    RUNNING = "running"
    """A method has been chosen and its steps are under way (possibly waiting for a result)."""
    INTERRUPTED = "interrupted"
    """A higher-priority task took a resource it held; its clean-up ran (or is running) and it
    waits in the bin, keeping its bindings and progress, to resume when the resources are free."""
    SUCCEEDED = "succeeded"
    """Its succeed test held, or a method ran to its end."""
    FAILED = "failed"
    """No applicable method was left; the failure has gone to its parent or the top-level report."""


class PrimitiveStatus(enum.Enum):
    """The lifecycle of one primitive activity: initiated, monitored, then one of three ends.

    The monitor never blocks: each sequencer cycle polls it once.
    """

    INITIATED = "initiated"
    """The initiator ran: resources taken, modules enabled, parameters set."""
    MONITORING = "monitoring"
    """The monitor is being polled each cycle; neither success nor a failure has been seen."""
    SUCCEEDED = "succeeded"
    """The monitor saw the success condition; the terminator has run."""
    FAILED = "failed"
    """The monitor saw a named failure, the timeout passed, or a resource was busy."""
    TERMINATED = "terminated"
    """Stopped from outside (a stop step, the end of its task, or an interruption)."""


# ---------------------------------------------------------------------------------------------
# Steps


@dataclass(frozen=True)
class PrimitiveStep:
    """``(primitive name args... [:wait|:go] [:as label])``: start an activity; wait or go on."""

    name: str
    args: tuple[Term, ...]
    wait: bool
    label: str
    where: Where


@dataclass(frozen=True)
class StopStep:
    """``(stop label)``: terminate a running activity (primitive or process) of this task."""

    label: str
    where: Where


@dataclass(frozen=True)
class SetStep:
    """``(set label channel value)``: write a parameter channel of a running primitive of this
    task (one its ``:parameters`` name), so a step can change what the activity is doing, such
    as a navigation goal, while it runs."""

    label: str
    channel: str
    value: Term
    where: Where


@dataclass(frozen=True)
class WaitStep:
    """``(wait label)``: wait for an activity started with ``:go`` to end; its failure fails."""

    label: str
    where: Where


@dataclass(frozen=True)
class SubtaskStep:
    """``(subtask name args... [:wait|:go] [:as label])``: put a subtask in the bin; wait for its
    outcome or go on (a method ends only when its ``:go`` subtasks have)."""

    name: str
    args: tuple[Term, ...]
    where: Where
    wait: bool = True
    label: str = ""


@dataclass(frozen=True)
class StartProcessStep:
    """``(start-process name args... [:as label])``: start a deliberative process; go on."""

    name: str
    args: tuple[Term, ...]
    label: str
    where: Where


@dataclass(frozen=True)
class StopProcessStep:
    """``(stop-process label)``: interrupt a deliberative process (it may never end by itself)."""

    label: str
    where: Where


@dataclass(frozen=True)
class AssertStep:
    """``(assert fact [:lifetime s])``: add a ground fact (variables substituted) to the base."""

    fact: Template
    lifetime: float | None
    where: Where


@dataclass(frozen=True)
class RetractStep:
    """``(retract pattern)``: remove every fact matching the pattern."""

    pattern: Template
    where: Where


@dataclass(frozen=True)
class WhenStep:
    """``(when query step... [:else step...])``: steps chosen by the situation (first solution
    binds variables), which is how a clean-up depends on the situation."""

    query: Template
    then: tuple[Step, ...]
    otherwise: tuple[Step, ...]
    where: Where


@dataclass(frozen=True)
class CachedStep:
    """``(cached ?var name args...)``: bind ?var to a cachable's value (recomputed if its
    recompute test says so)."""

    var: str
    name: str
    args: tuple[Term, ...]
    where: Where


@dataclass(frozen=True)
class SayStep:
    """``(say "text with ~a" term...)``: a line of the transcript, each ``~a`` replaced by the
    next term's value (the thesis's ``Found a door after travelling ... meters.``)."""

    text: str
    args: tuple[Term, ...]
    where: Where


@dataclass(frozen=True)
class FailStep:
    """``(fail reason)``: fail the method on purpose, with a reason for the report."""

    reason: str
    where: Where


Step = (
    PrimitiveStep
    | StopStep
    | SetStep
    | WaitStep
    | SubtaskStep
    | StartProcessStep
    | StopProcessStep
    | AssertStep
    | RetractStep
    | WhenStep
    | CachedStep
    | SayStep
    | FailStep
)


# ---------------------------------------------------------------------------------------------
# Definitions


@dataclass(frozen=True)
class Method:
    """One way of achieving a task: when it applies, its priority among the task's methods,
    the resources it reserves for the task, its steps and its clean-up. ``unless_failed``
    names the failures after which it does not apply: a method of the task that failed, in
    the same try, for one of these reasons at its root (a primitive's named failure, say)."""

    name: str
    when: Template | None
    priority: float
    resources: tuple[str, ...]
    steps: tuple[Step, ...]
    cleanup: tuple[Step, ...]
    where: Where
    unless_failed: tuple[str, ...] = ()


@dataclass(frozen=True)
class TaskSchema:
    """``define-task``: a RAP. ``constraints`` must hold for the task and all its subtasks to
    run; ``priority`` orders tasks in the bin and decides who interrupts whom."""

    name: str
    params: tuple[str, ...]
    succeed: Template | None
    constraints: Template | None
    priority: float | None
    methods: tuple[Method, ...]
    where: Where


#: A compiled channel condition or expression: reads channels through a function, gets the
#: primitive's arguments and the channel values at initiation.
ChannelFn = Callable[[Callable[[str], Value], Mapping[str, Value], Mapping[str, Value]], Value]


@dataclass(frozen=True)
class ChannelExpr:
    """A condition or expression over ALFA channels, compiled to a function."""

    fn: ChannelFn
    channels: frozenset[str]
    text: str
    where: Where


@dataclass(frozen=True)
class PrimitiveDef:
    """``define-primitive``: the initiator (enable, parameters), the monitor (succeed, named
    failures, timeout), the terminator (disable) and the resources the activity takes."""

    name: str
    params: tuple[str, ...]
    enable: tuple[str, ...]
    parameters: tuple[tuple[str, ChannelExpr], ...]
    succeed: ChannelExpr | None
    failures: tuple[tuple[str, ChannelExpr], ...]
    timeout: float | None
    disable: tuple[str, ...]
    resources: tuple[str, ...]
    where: Where


@dataclass(frozen=True)
class Cachable:
    """``define-cachable``: a value computed by a fact query, kept until its recompute test
    (``changed?``, ``elapsed-time``, external predicates, fact queries) says otherwise."""

    name: str
    params: tuple[str, ...]
    recompute: RecomputeTest
    result: str
    query: Template
    default: Value | None
    where: Where


@dataclass(frozen=True)
class RecomputeTest:
    """A node of a cachable's recompute test: ``op`` is one of and, or, not, changed,
    elapsed (a comparison on elapsed-time), external, holds, const. A ``changed`` node watches
    ``term`` (a value or parameter) or, when ``query`` is given, that query's solutions."""

    op: str
    children: tuple[RecomputeTest, ...] = ()
    term: Term | None = None
    compare: str = ""
    number: float = 0.0
    query: Template | None = None
    name: str = ""
    const: bool = False


@dataclass
class Library:
    """Every definition read from a set of schema files, by name."""

    tasks: dict[str, TaskSchema] = field(default_factory=dict)
    primitives: dict[str, PrimitiveDef] = field(default_factory=dict)
    cachables: dict[str, Cachable] = field(default_factory=dict)

    def merge(self, other: Library) -> None:
        """Add another library's definitions (a later definition of one name replaces it)."""
        self.tasks.update(other.tasks)
        self.primitives.update(other.primitives)
        self.cachables.update(other.cachables)
