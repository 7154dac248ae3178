"""The mission file format as typed, frozen models, validated with pydantic.

Every table and key of a mission file (``docs/missions.md``) has a model here: unknown keys and
tables are refused (``extra="forbid"``), types are strict (a string is never read as a number),
numbers are finite and in range. :mod:`atlantis.missions.load` turns a file into a
:class:`MissionFile` and a :class:`pydantic.ValidationError` into a :class:`MissionError` that
names the file, the line, the table and key, and what was expected.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PlainValidator, model_validator

__all__ = [
    "MAX_CYCLES",
    "DeliberativeTable",
    "FeedEntry",
    "MissionFile",
    "MissionTable",
    "OrderEntry",
    "ProcessEntry",
    "ScriptEntry",
    "ScriptFile",
    "ScriptedResult",
    "TaskEntry",
]

#: The most sequencer cycles a mission may ask for (``max_cycles``), and its default: a million
#: cycles are 5.8 simulated days at Robbie's 0.5 s, far beyond any experiment of the thesis,
#: yet a task that loops forever on the scripted back end still ends, and says why.
MAX_CYCLES = 1_000_000


def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError("expected a finite number")
    return value


Finite = Annotated[float, AfterValidator(_finite)]
Positive = Annotated[float, Field(gt=0.0), AfterValidator(_finite)]
NonNegative = Annotated[float, Field(ge=0.0), AfterValidator(_finite)]
Name = Annotated[str, Field(min_length=1, max_length=200)]
Fact = Annotated[str, Field(min_length=1, max_length=10_000)]


def _argument(value: Any) -> bool | int | float | str:
    if isinstance(value, (bool, int, str)) or (isinstance(value, float) and math.isfinite(value)):
        return value
    raise ValueError(f"expected a boolean, an integer, a finite number or a string, got {value!r}")


def _option(value: Any, depth: int = 0) -> Any:
    """A builder option: a value, or an array or table of them; no NaN or infinity anywhere."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    if isinstance(value, (list, dict)):
        if depth >= 4:
            raise ValueError("options nest at most 4 deep")
        items = value if isinstance(value, list) else list(value.values())
        for item in items:
            _option(item, depth + 1)
    return value


#: A ground value as a TOML file gives one: a task's or a script's argument.
Argument = Annotated[bool | int | float | str, PlainValidator(_argument)]


class _Table(BaseModel):
    """A table of a mission file: frozen, strict, no key it does not know."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, populate_by_name=True)


class MissionTable(_Table):
    """``[mission]``: the robot, its world and program, the back end and the clock."""

    name: Name | None = None
    robot: Name
    world: Name | None = None
    program: Name | None = None
    backend: Literal["scripted", "simulator"] = "scripted"
    seed: Annotated[int, Field(ge=0, lt=2**64)] = 0
    #: x, y (m) and heading (degrees, as in the world files and the CLI).
    start: Annotated[list[Finite], Field(min_length=3, max_length=3)] | None = None
    cycle: Positive = 0.5
    until: Positive | None = None
    max_cycles: Annotated[int, Field(ge=1, le=MAX_CYCLES)] = MAX_CYCLES
    #: Schema files and folders replacing the robot's shipped ones; ``add_schemas`` adds to
    #: them. Each is looked for relative to the mission file first, in the shipped data second.
    schemas: Annotated[list[Name], Field(min_length=1, max_length=1000)] | None = None
    add_schemas: Annotated[list[Name], Field(min_length=1, max_length=1000)] | None = None
    facts: Annotated[list[Fact], Field(max_length=100_000)] = []
    script: Name | None = None

    @model_validator(mode="after")
    def _simulator_needs_a_world(self) -> MissionTable:
        if self.backend == "simulator" and (self.world is None or self.program is None):
            raise ValueError("the simulator back end needs world and program")
        return self


class ScriptedResult(_Table):
    """One scripted outcome: ``{ result, after, reason, assert, retract }``."""

    result: Literal["succeeded", "failed"] = "succeeded"
    after: NonNegative = 1.0
    reason: str | None = None
    asserts: list[Fact] = Field(default=[], alias="assert")
    retracts: list[Fact] = Field(default=[], alias="retract")


class DefaultResult(ScriptedResult):
    """``[default]``: what an unscripted primitive or process does (``result = "none"``: fail)."""

    result: Literal["succeeded", "failed", "none"] = "succeeded"  # type: ignore[assignment]


class ScriptEntry(_Table):
    """``[[primitive]]`` or ``[[process]]``: the outcomes of successive invocations of a name
    (with these arguments, when given); the last repeats."""

    name: Name
    args: list[Argument] | None = None
    outcomes: Annotated[list[ScriptedResult], Field(min_length=1)]


class ProcessEntry(_Table):
    """``[[deliberative.process]]``: a real process, by ``factory`` or ``builder``, and its cost."""

    name: Name
    factory: Name | None = None
    builder: Name | None = None
    options: dict[str, Annotated[Any, AfterValidator(_option)]] = {}
    seconds_per_unit: Positive = 0.01
    startup: NonNegative = 0.0

    @model_validator(mode="after")
    def _one_source(self) -> ProcessEntry:
        if (self.factory is None) == (self.builder is None):
            raise ValueError("give one of factory and builder")
        if self.factory is not None and self.options:
            raise ValueError("options are for a builder")
        return self


class DeliberativeTable(_Table):
    """``[deliberative]``: the layer's mode and the processes it runs."""

    mode: Literal["deterministic", "realtime"] = "deterministic"
    slice_units: Annotated[int, Field(ge=1, le=10**9)] = 1000
    process: list[ProcessEntry] = []


class TaskEntry(_Table):
    """``[[task]]``: a top-level task for the bin."""

    name: Name
    args: list[Argument] = []
    priority: Finite | None = None


class FeedEntry(_Table):
    """``[[feed]]``: a report the robot receives from outside its sensors, relayed by the
    missions layer from the world (``quarries``: the quarries' stock, 5.4.3.1), every
    ``period`` simulated seconds; builders find it in their context's ``feeds`` by ``name``
    (the kind by default)."""

    kind: Literal["quarries"]
    name: Name | None = None
    period: Positive = 60.0


def _planner_name(value: str) -> str:
    if not re.fullmatch(r"[a-z][a-z0-9_]*", value):
        raise ValueError(f"expected a planner name (a-z, 0-9 and _, a letter first), got {value!r}")
    return value


#: A name the task planner can read (its facts' constants).
PlannerName = Annotated[str, Field(max_length=200), AfterValidator(_planner_name)]


class OrderEntry(_Table):
    """``[[order]]``: an order for rock samples that reaches the robot at ``arrives`` simulated
    seconds (5.4.3.1: "Orders for rock samples could be received at any time"), relayed by the
    missions layer as the ``orders`` feed, which the situation process reads and posts as an
    ``(order ...)`` fact when it arrives. Names are the planner's (a-z, 0-9, _)."""

    name: PlannerName
    colour: PlannerName
    count: Annotated[int, Field(ge=1, le=10_000)]
    destination: PlannerName = "home"
    arrives: NonNegative


class MissionFile(_Table):
    """A whole mission file."""

    mission: MissionTable
    task: Annotated[list[TaskEntry], Field(min_length=1)]
    deliberative: DeliberativeTable | None = None
    feed: list[FeedEntry] = []
    order: list[OrderEntry] = []
    primitive: list[ScriptEntry] = []
    process: list[ScriptEntry] = []
    default: DefaultResult | None = None

    @model_validator(mode="after")
    def _orders_named_once(self) -> MissionFile:
        names = [o.name for o in self.order]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"[[order]] names must differ: {', '.join(twice)} given twice")
        return self


class ScriptFile(_Table):
    """A separate script file (``[mission] script``): the scripted tables only."""

    primitive: list[ScriptEntry] = []
    process: list[ScriptEntry] = []
    default: DefaultResult | None = None
