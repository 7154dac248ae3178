"""Missions: a TOML file naming the robot, the world, the program, the schemas and the top-level
tasks; :func:`run_mission` runs it with the scripted back end or on the simulator.

Paths in a mission are relative to the mission file, except ``robot`` (a folder of
``robots/``), ``world`` (a file of ``sim/worlds/``) and the default schema folders. The format is
described in ``docs/sequencer.md``.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from atlantis.resources import data_root
from atlantis.sequencer import parse, transcript
from atlantis.sequencer.backends import (
    AlfaBackend,
    PrimitiveBackend,
    ProcessBackend,
    RoutedProcesses,
    ScriptedBackend,
    ScriptedProcesses,
    ScriptTable,
)
from atlantis.sequencer.errors import MissionError
from atlantis.sequencer.model import Value
from atlantis.sequencer.taskbin import FactsLike, Failure, Sequencer


@dataclass
class MissionRun:
    """The result of a mission: the sequencer (its events, bin and report) and how it ended."""

    name: str
    sequencer: Sequencer
    finished: bool

    @property
    def succeeded(self) -> bool:
        """Every top-level task ended and none failed."""
        return self.finished and not self.sequencer.report

    @property
    def report(self) -> list[Failure]:
        """The top-level failures (and failed clean-ups), each with its chain."""
        return self.sequencer.report

    def transcript(self, cycles: bool = True) -> str:
        """The thesis-style transcript."""
        return transcript.text(self.sequencer.events, cycles)

    def jsonl(self) -> str:
        """The events as JSON lines with simulated time stamps."""
        return transcript.jsonl(self.sequencer.events)


def _pose(value: Any, mpath: Path) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise MissionError(f"{mpath}: start = [x, y, heading] (metres, radians)")
    return (float(value[0]), float(value[1]), float(value[2]))


def _default_facts() -> FactsLike:
    module = importlib.import_module("atlantis.facts")
    db: FactsLike = module.FactBase()
    return db


def run_mission(
    path: str | Path,
    *,
    backend: str | None = None,
    facts: FactsLike | None = None,
    until: float | None = None,
    max_cycles: int = 100_000,
) -> MissionRun:
    """Run a mission file until its top-level tasks have ended (or ``until`` simulated seconds).

    ``backend`` overrides the mission's (``"scripted"`` or ``"simulator"``); ``facts`` gives the
    fact database (by default a new ``atlantis.facts.FactBase``).
    """
    mpath = Path(path)
    try:
        data = tomllib.loads(mpath.read_text("utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise MissionError(f"{mpath}: {err}") from err
    m = data.get("mission")
    if not isinstance(m, dict):
        raise MissionError(f"{mpath}: no [mission] table")
    name = str(m.get("name", mpath.stem))
    robot = m.get("robot")
    if not isinstance(robot, str):
        raise MissionError(f'{mpath}: [mission] robot = "name" is required')
    kind = backend or str(m.get("backend", "scripted"))
    period = float(m.get("cycle", 0.5))
    horizon = float(until if until is not None else m.get("until", math.inf))
    base = mpath.parent
    schema_paths = [base / s for s in m.get("schemas", [])] or [
        data_root() / "schemas",
        data_root() / "robots" / robot / "schemas",
    ]
    library = parse.load(schema_paths)
    parse.check(library)
    db = facts if facts is not None else _default_facts()
    for fact in m.get("facts", []):
        db.assert_fact(str(fact), time=0.0, lifetime=None)
    script: dict[str, Any] = {}
    if "script" in m:
        spath = base / str(m["script"])
        try:
            script = tomllib.loads(spath.read_text("utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise MissionError(f"{spath}: {err}") from err
        script_name = str(spath)
    else:
        script = data
        script_name = str(mpath)
    advance: Callable[[float], float]
    prims: PrimitiveBackend
    reporter: Callable[[float], str | None] | None = None
    # What deliberative builders are given: the robot face (simulator only) and the clock.
    face: Any = None
    clock: Callable[[], float]
    if kind == "scripted":
        prims = ScriptedBackend(ScriptTable.from_mapping(script, "primitive", script_name))
        scripted_now = [0.0]

        def advance(t: float) -> float:
            scripted_now[0] = t
            return t

        def clock() -> float:
            return scripted_now[0]
    elif kind == "simulator":
        from atlantis import alfa, sim

        world = m.get("world")
        program = m.get("program")
        if not isinstance(world, str) or not isinstance(program, str):
            raise MissionError(f"{mpath}: the simulator needs [mission] world and program")
        wpath = data_root() / "sim" / "worlds" / f"{world}.toml"
        run = sim.Simulation(
            sim.load_world(wpath),
            sim.load_robot(data_root() / "robots" / robot / "robot.toml"),
            alfa.compile_file(str(data_root() / "robots" / robot / "alfa" / program)),
            seed=int(m.get("seed", 0)),
            start=None if "start" not in m else _pose(m["start"], mpath),
        )
        face = run.robot
        prims = AlfaBackend(face)

        def advance(t: float) -> float:
            run.advance(until=t)
            return float(face.time)

        def clock() -> float:
            return float(face.time)

        def reporter(t: float) -> str | None:
            try:
                x, y = face.sensor("_odo_x"), face.sensor("_odo_y")
                h = math.degrees(face.sensor("_odo_heading")) % 360.0
            except Exception:
                return None
            return f"#{{{robot.upper()} state: X:{x:5.2f}m Y:{y:5.2f}m Theta:{h:5.1f} degrees}}"
    else:
        raise MissionError(f"{mpath}: unknown backend {kind!r}; expected scripted or simulator")

    realtime = False
    processes: ProcessBackend = ScriptedProcesses(
        ScriptTable.from_mapping(script, "process", script_name)
    )
    if "deliberative" in data:
        processes, realtime = _deliberative(data["deliberative"], db, processes, mpath, face, clock)

    seq = Sequencer(library, db, prims, processes, state_reporter=reporter)
    tasks = data.get("task", [])
    if not tasks:
        raise MissionError(f"{mpath}: no [[task]] to run")
    for entry in tasks:
        tname = str(entry.get("name", ""))
        if tname not in library.tasks:
            raise MissionError(f"{mpath}: [[task]] {tname!r} names no task schema")
        args: list[Value] = list(entry.get("args", []))
        prio = entry.get("priority")
        seq.add_task(tname, args, None if prio is None else float(prio))
    # On the simulator the first cycle comes after one period, so that the sensors have been
    # read once before an initiator notes the channels' starting values.
    now = period if kind == "simulator" else 0.0
    cycles = 0
    # Real-time processes think by the wall clock, so the cycles are paced to it; a
    # deterministic run never reads it.
    pace = _pacer() if realtime else None
    try:
        while not seq.idle and now <= horizon and cycles < max_cycles:
            if pace is not None:
                pace(now)
            now = advance(now)
            seq.step(now)
            cycles += 1
            now += period
    finally:
        # Processes still thinking when the mission ends hold threads and solvers: stop them.
        close = getattr(processes, "close", None)
        if callable(close):
            close()
    return MissionRun(name, seq, seq.idle)


def _pacer() -> Callable[[float], None]:
    """Sleep until the wall clock has caught up with simulated time (real-time mode only)."""
    import time

    origin = time.monotonic()

    def pace(now: float) -> None:
        delay = origin + now - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)

    return pace


def _deliberative(
    table: Any,
    facts: FactsLike,
    scripted: ProcessBackend,
    mpath: Path,
    robot: Any,
    clock: Callable[[], float],
) -> tuple[ProcessBackend, bool]:
    """The ``[deliberative]`` table: the layer for the processes it names, the script for the
    rest; and whether it runs in real time.

    An entry names its ``factory``, or a ``builder`` given a
    :class:`~atlantis.deliberative.builders.ProcessContext` (the robot face, None on the
    scripted back end, and the clock) that returns the factory."""
    from atlantis.deliberative.builders import BUILTIN_BUILDERS, ProcessContext
    from atlantis.deliberative.layer import DeliberativeLayer, ProcessSpec

    if not isinstance(table, dict):
        raise MissionError(f"{mpath}: [deliberative] must be a table")
    mode = str(table.get("mode", "deterministic"))
    registry: dict[str, ProcessSpec] = {}
    for i, entry in enumerate(table.get("process", [])):
        where = f"{mpath}: [[deliberative.process]] #{i + 1}"
        try:
            pname = str(entry["name"])
            where += f" ({pname})"
            if ("factory" in entry) == ("builder" in entry):
                raise MissionError("give one of factory and builder")
            options = entry.get("options", {})
            if not isinstance(options, dict):
                raise MissionError("options must be a table")
            if "factory" in entry:
                if options:
                    raise MissionError("options are for a builder")
                factory = _factory(str(entry["factory"]), mpath.parent)
            else:
                spec = str(entry["builder"])
                if ":" not in spec and spec not in BUILTIN_BUILDERS:
                    known = ", ".join(sorted(BUILTIN_BUILDERS))
                    raise MissionError(f"no built-in builder named {spec!r} ({known})")
                builder = _factory(BUILTIN_BUILDERS.get(spec, spec), mpath.parent)
                context = ProcessContext(robot, clock, mode, dict(options))
                try:
                    factory = builder(context)
                except Exception as err:
                    raise MissionError(f"builder {spec!r}: {type(err).__name__}: {err}") from err
                if not callable(factory):
                    raise MissionError(f"builder {spec!r} returned no factory")
            registry[pname] = ProcessSpec(
                factory,
                float(entry.get("seconds_per_unit", 0.01)),
                float(entry.get("startup", 0.0)),
            )
        except MissionError as err:
            raise MissionError(f"{where}: {err}") from err
        except (KeyError, TypeError, ValueError) as err:
            raise MissionError(f"{where}: {err}") from err
    try:
        layer = DeliberativeLayer(
            registry,
            facts,
            mode=mode,
            slice_units=int(table.get("slice_units", 1000)),
        )
    except (TypeError, ValueError) as err:
        raise MissionError(f"{mpath}: [deliberative]: {err}") from err
    return RoutedProcesses(dict.fromkeys(registry, layer), scripted), layer.mode == "realtime"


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
