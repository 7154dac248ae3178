"""Building the layers of a mission: the simulator (both faces), the primitive and process back
ends, the deliberative layer, the fact database and the sequencer over them.

This is the composition root's wiring: only here is a simulator built and handed, robot face
only, to the deciding layers; the world face stays with :class:`Assembly` for metrics and
figures (ARCHITECTURE.md, "Two faces of the simulator").
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from atlantis.errors import AtlantisError
from atlantis.missions import names, program_check
from atlantis.missions.errors import MissionError, MissionFileError
from atlantis.missions.load import KeyLines, load_script_file, read_text
from atlantis.missions.mission import Mission
from atlantis.missions.spec import (
    DefaultResult,
    DeliberativeTable,
    MissionFile,
    ScriptedResult,
    ScriptEntry,
    ScriptFile,
)
from atlantis.missions.timing import LayerTimes, TimedPrimitives, TimedProcesses
from atlantis.resources import data_root
from atlantis.sequencer import parse
from atlantis.sequencer.backends import (
    AlfaBackend,
    PrimitiveBackend,
    ProcessBackend,
    RoutedProcesses,
    ScriptedBackend,
    ScriptedOutcome,
    ScriptedProcesses,
    ScriptTable,
)
from atlantis.sequencer.errors import SequencerError
from atlantis.sequencer.taskbin import FactsLike, Sequencer
from atlantis.vocabulary import Outcome

__all__ = ["Assembly", "assemble"]

_T = TypeVar("_T")


@dataclass
class Assembly:
    """A mission's layers, wired: the sequencer, how to advance the clock, and the simulator
    (None on the scripted back end) whose world face only the missions layer reads."""

    mission: Mission
    sequencer: Sequencer
    advance: Callable[[float], float]
    clock: Callable[[], float]
    first_cycle: float
    processes: ProcessBackend
    realtime: bool
    simulation: Any = None
    world_path: Path | None = None
    times: LayerTimes = field(default_factory=LayerTimes)
    #: The program's actuator channels, which a replay plots beside the sensors.
    channels: tuple[str, ...] = ()

    def believed_pose(self) -> tuple[float, float, float] | None:
        """Where the robot thinks it is and which way it thinks it faces (its odometry), or
        None when it has none."""
        if self.simulation is None:
            return None
        face = self.simulation.robot
        try:
            x, y = float(face.sensor("_odo_x")), float(face.sensor("_odo_y"))
        except Exception:
            return None
        try:
            heading = float(face.sensor("_odo_heading"))
        except Exception:
            heading = math.nan
        return (x, y, heading)

    def close(self) -> None:
        """Stop the processes still thinking (they hold threads and solvers)."""
        close = getattr(self.processes, "close", None)
        if callable(close):
            close()


def _default_facts() -> FactsLike:
    from atlantis.facts import FactBase

    db: FactsLike = FactBase()
    return db


def _table(
    entries: list[ScriptEntry], default: DefaultResult | None, use_default: bool
) -> ScriptTable:
    """The sequencer's script table from validated entries."""
    table = ScriptTable()
    for e in entries:
        table.add(e.name, e.args, [_scripted(o) for o in e.outcomes])
    if use_default and default is not None:
        table.default = None if default.result == "none" else _scripted(default)
    return table


def _scripted(o: ScriptedResult) -> ScriptedOutcome:
    ok = o.result != "failed"
    reason = o.reason if o.reason is not None else ("" if ok else "failed")
    return ScriptedOutcome(o.after, Outcome(ok, reason, tuple(o.asserts), tuple(o.retracts)))


def assemble(
    mission: Mission,
    *,
    facts: FactsLike | None = None,
    times: LayerTimes | None = None,
) -> Assembly:
    """Build every layer of ``mission``; a :class:`MissionError` names what cannot be built."""
    spec = mission.spec
    m = spec.mission
    times = times if times is not None else LayerTimes()
    text = _text_of(mission)
    lines = KeyLines.scan(text)
    if m.schemas is None:
        paths = _named(
            mission, lines, "robot", lambda: names.schema_paths(None, m.robot, mission.base)
        )
    else:  # the mission's own replace the robot's
        paths = [_mission_path(mission, lines, "schemas", s, "schema folder") for s in m.schemas]
    for s in m.add_schemas or []:  # added to the robot's (or the mission's) folders
        paths.append(_mission_path(mission, lines, "add_schemas", s, "schema folder"))
    try:
        library = parse.load(paths)
    except (OSError, UnicodeDecodeError) as err:
        raise MissionFileError(
            mission.source,
            f"cannot read a schema file: {err}",
            line=lines.line(("mission", "schemas")),
            table="[mission]",
            key="schemas",
        ) from None
    parse.check(library)
    db = facts if facts is not None else _default_facts()
    for i, fact in enumerate(m.facts):
        try:
            db.assert_fact(fact, time=0.0, lifetime=None)
        except AtlantisError as err:
            raise MissionFileError(
                mission.source,
                f"the fact database refuses {fact!r}: {err}",
                line=lines.line(("mission", "facts")),
                table="[mission]",
                key=f"facts[{i}]",
            ) from None
    script: ScriptFile | MissionFile = spec
    if m.script is not None:
        script = load_script_file(_mission_path(mission, lines, "script", m.script, "script file"))
    prims: PrimitiveBackend
    advance: Callable[[float], float]
    clock: Callable[[], float]
    simulation: Any = None
    world_path: Path | None = None
    channels: tuple[str, ...] = ()
    reporter: Callable[[float], str | None] | None = None
    if m.backend == "scripted":
        prims = ScriptedBackend(_table(script.primitive, script.default, True))
        scripted_now = [0.0]

        def advance(t: float) -> float:
            scripted_now[0] = t
            return t

        def clock() -> float:
            return scripted_now[0]

        first = 0.0
    else:
        simulation, world_path, channels = _simulation(mission, lines, library)
        face = simulation.robot
        prims = AlfaBackend(face)

        def advance(t: float) -> float:
            simulation.advance(until=t)
            return float(face.time)

        def clock() -> float:
            return float(face.time)

        reporter = _state_reporter(face, m.robot)
        # The first cycle comes after one period, so that the sensors have been read once
        # before an initiator notes the channels' starting values.
        first = m.cycle
    processes: ProcessBackend = ScriptedProcesses(_table(script.process, script.default, True))
    realtime = False
    layer_processes = dict(mission.processes)
    feeds = _feeds(mission, lines, simulation, world_path)
    if spec.deliberative is not None or layer_processes:
        processes, realtime = _deliberative(
            spec.deliberative or DeliberativeTable(),
            layer_processes,
            db,
            processes,
            mission,
            simulation.robot if simulation is not None else None,
            clock,
            lines,
            feeds,
        )
    timed_prims = TimedPrimitives(prims, times)
    timed_processes = TimedProcesses(processes, times)
    seq = Sequencer(library, db, timed_prims, timed_processes, state_reporter=reporter)
    for i, task in enumerate(spec.task):
        if task.name not in library.tasks:
            known = ", ".join(sorted(library.tasks)) or "none"
            raise MissionFileError(
                mission.source,
                f"{task.name!r} names no task schema (the schemas define {known})",
                line=lines.line(("task", i, "name")),
                table=f"[[task]] #{i + 1}",
                key="name",
            )
        try:
            seq.add_task(task.name, list(task.args), task.priority)
        except SequencerError as err:
            raise MissionFileError(
                mission.source,
                str(err),
                line=lines.tables.get(("task", i), 0),
                table=f"[[task]] #{i + 1} ({task.name})",
            ) from None
    return Assembly(
        mission,
        seq,
        advance,
        clock,
        first,
        timed_processes,
        realtime,
        simulation,
        world_path,
        times,
        channels,
    )


def _text_of(mission: Mission) -> str:
    """The mission file's text, for the lines of later errors ("" for a mission built in code)."""
    if mission.source == "<python>":
        return ""
    try:
        return read_text(Path(mission.source))
    except MissionError:
        return ""


def _named(mission: Mission, lines: KeyLines, key: str, find: Callable[[], _T]) -> _T:
    """What ``[mission] key`` names, or a MissionFileError at that key's line."""
    try:
        return find()
    except MissionFileError:
        raise
    except MissionError as err:
        raise MissionFileError(
            mission.source, str(err), line=lines.line(("mission", key)), table="[mission]", key=key
        ) from None


def _mission_path(mission: Mission, lines: KeyLines, key: str, name: str, what: str) -> Path:
    """A file or folder ``[mission] key`` names: relative to the mission file first, then in
    the shipped data (the robot's folder, then the data root); else a MissionFileError at the
    key's line saying where it was looked for."""
    m = mission.spec.mission
    shipped: list[Path] = []
    try:
        shipped = [names.robot_file(m.robot).parent, data_root()]
    except (MissionError, AtlantisError):
        pass  # no robot or data root: the mission's folder alone
    for root in (mission.base, *shipped):
        candidate = root / name
        if candidate.exists():
            return candidate
    looked = ", ".join(str(r) for r in (mission.base, *shipped))
    raise MissionFileError(
        mission.source,
        f"{name}: no such {what} (looked in {looked})",
        line=lines.line(("mission", key)),
        table="[mission]",
        key=key,
    )


def _simulation(
    mission: Mission, lines: KeyLines, library: Any
) -> tuple[Any, Path, tuple[str, ...]]:
    """The simulator of a mission on the simulator back end, its world file and the program's
    actuator channels."""
    from atlantis import alfa, sim

    m = mission.spec.mission
    world_name, program_name = m.world, m.program
    assert world_name is not None and program_name is not None  # checked by the model
    robot_path = _named(mission, lines, "robot", lambda: names.robot_file(m.robot))
    world_path = _named(mission, lines, "world", lambda: names.world_file(world_name, mission.base))
    local_program = mission.base / program_name
    program_path = (
        local_program  # the mission's folder first, the robot's shipped programs second
        if local_program.is_file()
        else _named(
            mission,
            lines,
            "program",
            lambda: names.program_path(program_name, m.robot, mission.base),
        )
    )
    try:
        world = sim.load_world(world_path)
        robot = sim.load_robot(robot_path)
    except (OSError, UnicodeDecodeError) as err:
        raise MissionError(f"{mission.source}: cannot read a file it names: {err}") from None
    program = alfa.compile_file(str(program_path))
    # Every primitive the tasks can reach names only what the program has (program_check.py).
    program_check.require_program(library, program.report(), [t.name for t in mission.spec.task])
    _require_beacon(mission, lines, world.text, robot_path, program.report())
    # A mission's heading is in degrees, as a world's and the CLI's are; the simulator takes
    # radians.
    start = None if m.start is None else (m.start[0], m.start[1], math.radians(m.start[2]))
    try:
        simulation = sim.Simulation(world, robot, program, seed=m.seed, start=start)
    except (AtlantisError, ValueError, OverflowError) as err:
        key = "start" if m.start is not None and "start" in str(err) else ""
        raise MissionFileError(
            mission.source,
            f"the simulator refuses it: {getattr(err, 'message', None) or err}",
            line=lines.line(("mission", key)) if key else lines.tables.get(("mission",), 0),
            table="[mission]",
            key=key,
        ) from None
    actuators = tuple(
        str(c["name"]) for c in program.report()["channels"] if c.get("actuator") is not None
    )
    return simulation, world_path, actuators


def _require_beacon(
    mission: Mission, lines: KeyLines, world_text: str, robot_path: Path, report: Any
) -> None:
    """A program that reads photocells looks for a beacon: a world without one is refused at
    the mission's ``world`` line (its cells would read nothing, and Tooth search for ever)."""
    import tomllib

    if "beacon" in tomllib.loads(world_text):
        return
    sensors = tomllib.loads(read_text(robot_path)).get("sensor", [])
    cells = {s.get("interface") for s in sensors if s.get("kind") == "photocell"}
    read = sorted(str(c["interface"]) for c in report["channels"] if c.get("interface") in cells)
    if read:
        raise MissionFileError(
            mission.source,
            f"world {mission.spec.mission.world!r} has no [beacon], but the program reads the "
            f"photocells {', '.join(read)}; expected a world with a beacon",
            line=lines.line(("mission", "world")),
            table="[mission]",
            key="world",
        )


def _state_reporter(face: Any, robot: str) -> Callable[[float], str | None]:
    """The thesis's ``#{TOTO state: X:..m Y:..m Theta:.. degrees}`` line, from odometry."""

    def reporter(t: float) -> str | None:
        try:
            x, y = face.sensor("_odo_x"), face.sensor("_odo_y")
            h = math.degrees(face.sensor("_odo_heading")) % 360.0
        except Exception:
            return None
        return f"#{{{robot.upper()} state: X:{x:5.2f}m Y:{y:5.2f}m Theta:{h:5.1f} degrees}}"

    return reporter


def _deliberative(
    table: DeliberativeTable,
    given: Mapping[str, Any],
    facts: FactsLike,
    scripted: ProcessBackend,
    mission: Mission,
    robot: Any,
    clock: Callable[[], float],
    lines: KeyLines,
    feeds: Mapping[str, Any] | None = None,
) -> tuple[ProcessBackend, bool]:
    """The deliberative layer for the processes the table names (and those given in code), the
    script for the rest; and whether it runs in real time. An entry's error is reported at its
    line in the mission file (its ``options`` where a builder refused them).

    An entry names its ``factory``, or a ``builder`` given a
    :class:`~atlantis.deliberative.builders.ProcessContext` (the robot face, None on the
    scripted back end, and the clock) that returns the factory."""
    from atlantis.deliberative.builders import BUILTIN_BUILDERS, ProcessContext
    from atlantis.deliberative.layer import DeliberativeLayer, ProcessSpec

    registry: dict[str, ProcessSpec] = dict(given)
    for i, entry in enumerate(table.process):
        where = f"{mission.source}: [[deliberative.process]] #{i + 1} ({entry.name})"
        try:
            if entry.factory is not None:
                factory = _factory(entry.factory, mission.base)
            else:
                assert entry.builder is not None  # one of the two, by the model
                spec = entry.builder
                if ":" not in spec and spec not in BUILTIN_BUILDERS:
                    known = ", ".join(sorted(BUILTIN_BUILDERS))
                    raise MissionError(f"no built-in builder named {spec!r} ({known})")
                builder = _factory(BUILTIN_BUILDERS.get(spec, spec), mission.base)
                context = ProcessContext(
                    robot, clock, table.mode, dict(entry.options), dict(feeds or {})
                )
                try:
                    factory = builder(context)
                except Exception as err:
                    raise MissionError(f"builder {spec!r}: {type(err).__name__}: {err}") from err
                if not callable(factory):
                    raise MissionError(f"builder {spec!r} returned no factory")
            registry[entry.name] = ProcessSpec(factory, entry.seconds_per_unit, entry.startup)
        except MissionError as err:
            entry_at = ("deliberative", "process", i)
            line = lines.line((*entry_at, "options")) if entry.options else 0
            if not line:
                line = lines.tables.get(entry_at, 0)
            if not line:
                raise MissionError(f"{where}: {err}") from err
            raise MissionFileError(
                mission.source,
                str(err),
                line=line,
                table=f"[[deliberative.process]] #{i + 1} ({entry.name})",
            ) from err
    layer = DeliberativeLayer(
        registry, facts, mode=table.mode, slice_units=table.slice_units, post=True
    )
    return RoutedProcesses(dict.fromkeys(registry, layer), scripted), layer.mode == "realtime"


def _feeds(
    mission: Mission, lines: KeyLines, simulation: Any, world_path: Path | None
) -> dict[str, Any]:
    """The mission's declared feeds, by name, relayed from the world face (which stays here)."""
    from atlantis.missions.feeds import OrderFeed, QuarryFeed

    feeds: dict[str, Any] = {}
    for i, entry in enumerate(mission.spec.feed):
        name = entry.name or entry.kind
        if simulation is None or world_path is None:
            raise MissionFileError(
                mission.source,
                f"the {entry.kind} feed relays the simulated world: run on the simulator",
                line=lines.tables.get(("feed", i), 0),
                table=f"[[feed]] #{i + 1}",
            )
        if name in feeds:
            raise MissionFileError(
                mission.source,
                f"two feeds named {name!r}",
                line=lines.tables.get(("feed", i), 0),
                table=f"[[feed]] #{i + 1}",
            )
        feeds[name] = QuarryFeed(simulation.world, world_path, entry.period)
    if mission.spec.order:
        if "orders" in feeds:
            raise MissionFileError(
                mission.source,
                "a feed is named 'orders', the name the [[order]] tables arrive under",
                line=lines.tables.get(("order", 0), 0),
                table="[[order]] #1",
            )
        feeds["orders"] = OrderFeed(
            [(o.arrives, o.name, o.colour, o.count, o.destination) for o in mission.spec.order]
        )
    return feeds


def _factory(spec: str, base: Path) -> Any:
    """``module:function`` (importable) or ``file.py:function`` (relative to the mission): a
    factory or a builder."""
    module_name, sep, attr = spec.rpartition(":")
    if not sep or not module_name or not attr:
        raise MissionError(f"factory {spec!r} is not module:function or file.py:function")
    try:
        if module_name.endswith(".py"):
            path = (base / module_name).resolve()
            # Named by its path and kept in sys.modules, as an import would be: dataclasses and
            # pickling look a module up there, and two missions sharing a file share its state.
            key = "_atlantis_process_" + "".join(c if c.isalnum() else "_" for c in str(path))
            module = sys.modules.get(key)
            if module is None:
                mspec = importlib.util.spec_from_file_location(key, path)
                if mspec is None or mspec.loader is None:
                    raise MissionError(f"cannot load {path}")
                module = importlib.util.module_from_spec(mspec)
                sys.modules[key] = module
                try:
                    mspec.loader.exec_module(module)
                except BaseException:
                    del sys.modules[key]
                    raise
        else:
            module = importlib.import_module(module_name)
    except MissionError:
        raise
    except Exception as err:
        raise MissionError(f"factory {spec!r}: {type(err).__name__}: {err}") from err
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise MissionError(f"factory {spec!r}: {module_name} has no function {attr}")
    return fn
