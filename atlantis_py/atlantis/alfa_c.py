"""ALFA programs as C: write the generated files, build them, drive them, measure them.

``Program.to_c()`` translates a program to one freestanding C99 file and its header (see
``docs/alfa.md``, "The C back end"). This module does the rest with the system's tools: it
writes the files, compiles one or several programs into a shared library (cached by the hash
of the sources and flags) and steps them through ``ctypes`` (:class:`CInstance`), and measures
the footprint: the bytes of the state struct and of the step function's code, for the host and,
where ``arm-none-eabi-gcc`` is installed, for a Cortex-M4.

>>> from atlantis import alfa
>>> from atlantis.alfa_c import load
>>> program = alfa.compile('''
... (define-channel range :sensor :analog "_range")
... (define-channel speed :average :actuator "_speed")
... (define-module approach
...   (drive speed (if (> range 0.1) (* 10.0 (- range 0.1)) 0.0)))''', "approach.alfa")
>>> instance = load([program.to_c()])["approach"]
>>> instance.step({"range": 0.5}, 0.0)
>>> round(float(instance.read("speed")[0]), 6)
4.0
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from atlantis._core import CProgram
from atlantis.errors import AtlantisError

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())

#: The flags the generated C needs for the Rust runtime's results bit for bit: C99, no
#: contraction of a multiply and an add into one rounding, nothing of -ffast-math.
SEMANTIC_FLAGS: tuple[str, ...] = ("-std=c99", "-ffp-contract=off", "-fno-fast-math")
#: Warnings the generated code is clean of.
WARNING_FLAGS: tuple[str, ...] = ("-Wall", "-Wextra", "-pedantic", "-Werror")
#: Undefined behaviour and memory errors stop the program at once.
SANITIZER_FLAGS: tuple[str, ...] = (
    # float-cast-overflow is not part of gcc's "undefined": a double out of range of the
    # integer it is converted to is undefined behaviour all the same.
    "-fsanitize=undefined,address,float-cast-overflow",
    "-fno-sanitize-recover=all",
    "-fno-omit-frame-pointer",
)
#: The Cortex-M4 of the footprint table: Thumb-2, code optimised for size.
CORTEX_M4_FLAGS: tuple[str, ...] = ("-mcpu=cortex-m4", "-mthumb", "-Os")


class CToolchainError(AtlantisError):
    """The C compiler or a binary tool is missing, or refused the generated code."""


def _tool(name: str) -> str:
    """The path of a tool on PATH, or a CToolchainError naming it."""
    path = shutil.which(name)
    if path is None:
        raise CToolchainError(f"`{name}` is not installed (needed to build the generated C)")
    return path


def host_compiler() -> str:
    """The system C compiler: ``$CC`` if set, else ``cc``."""
    return _tool(os.environ.get("CC", "cc"))


def _run(command: Sequence[str], what: str) -> str:
    """Runs a tool; its failure becomes a CToolchainError with the tool's own message."""
    done = subprocess.run(list(command), capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise CToolchainError(f"{what} failed ({command[0]}):\n{done.stderr.strip()}")
    return done.stdout


def write_c(program: CProgram, directory: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Writes ``PREFIX.h`` and ``PREFIX.c`` into ``directory`` (made if missing)."""
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    header = folder / f"{program.prefix}.h"
    source = folder / f"{program.prefix}.c"
    header.write_text(program.header, encoding="utf-8")
    source.write_text(program.source, encoding="utf-8")
    return header, source


#: Built libraries and drivers kept in the cache; past this the oldest go.
CACHE_LIMIT = 400


def _cache_dir() -> Path:
    """Where built libraries are kept between runs, one folder per user."""
    root = Path(tempfile.gettempdir()) / f"atlantis-alfa-c-{os.getuid()}"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _prune_cache() -> None:
    """Removes the least recently built files past :data:`CACHE_LIMIT` (a random program per
    hypothesis example would otherwise fill the folder run after run)."""
    built = [p for p in _cache_dir().iterdir() if p.is_file()]
    if len(built) <= CACHE_LIMIT:
        return
    built.sort(key=lambda p: p.stat().st_mtime)
    for old in built[: len(built) - CACHE_LIMIT]:
        try:
            old.unlink()
        except OSError:  # another process removed it first
            continue


def _digest(programs: Sequence[CProgram], flags: Sequence[str], extra: str = "") -> str:
    h = hashlib.sha256()
    for p in programs:
        for text in (p.prefix, p.header, p.source):
            h.update(text.encode())
            h.update(b"\0")
    h.update("\0".join(flags).encode())
    h.update(extra.encode())
    return h.hexdigest()[:24]


def _distinct(programs: Sequence[CProgram]) -> None:
    prefixes = [p.prefix for p in programs]
    if len(set(prefixes)) != len(prefixes):
        raise CToolchainError(f"programs built together need distinct prefixes: {prefixes}")


def build_library(
    programs: Sequence[CProgram],
    *,
    flags: Sequence[str] = ("-O2",),
    compiler: str | None = None,
) -> Path:
    """Compiles programs (distinct prefixes) into one shared library and returns its path.

    The library is cached by the hash of the sources and flags, so the same programs are
    compiled once per machine.
    """
    _distinct(programs)
    cc = compiler or host_compiler()
    all_flags = [*SEMANTIC_FLAGS, *WARNING_FLAGS, "-fPIC", "-shared", *flags]
    key = _digest(programs, [cc, *all_flags])
    library = _cache_dir() / f"lib{key}.so"
    try:
        os.utime(library)  # recently used: the last to be pruned
        return library
    except OSError:  # not built yet, or pruned meanwhile
        pass
    with tempfile.TemporaryDirectory(dir=_cache_dir()) as work:
        sources = [str(write_c(p, work)[1]) for p in programs]
        partial = Path(work) / library.name
        _run([cc, *all_flags, "-o", str(partial), *sources, "-lm"], "building the C library")
        # A rename is atomic: a concurrent build of the same key finds a whole file or none.
        os.replace(partial, library)
    _prune_cache()
    return library


class _Layout:
    """Offsets of a program's structs, in doubles, from its CProgram."""

    def __init__(self, program: CProgram) -> None:
        self.prefix = program.prefix
        self.state_doubles = program.state_doubles
        self.channels = {name: (offset, width) for name, _, offset, width in program.channels}
        self.sensors = {name: (offset, width) for name, _, offset, width in program.sensors}
        self.actuators = {name: (offset, width) for name, _, offset, width in program.actuators}
        self.modules = {name: offset for name, _, offset, _ in program.modules}
        self.state = {name: (offset, width) for name, _, offset, width in program.state_variables}


class CInstance:
    """One instance of a generated program in a loaded library, stepped through ctypes."""

    def __init__(self, library: ctypes.CDLL, program: CProgram) -> None:
        self._layout = _Layout(program)
        p = program.prefix
        self._init = getattr(library, f"{p}_init")
        self._step = getattr(library, f"{p}_step")
        self._init.restype = None
        self._init.argtypes = [ctypes.c_void_p]
        self._step.restype = None
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p]
        # C99 has no empty struct: an empty one holds one unused double.
        n_in = max(1, sum(w for _, w in self._layout.sensors.values()))
        n_out = max(1, sum(w for _, w in self._layout.actuators.values()))
        self.state = np.zeros(max(1, self._layout.state_doubles), dtype=np.float64)
        self.sensors = np.zeros(n_in, dtype=np.float64)
        self.actuators = np.zeros(n_out, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Back to the values before the first cycle; every sensor reads 0 until set."""
        self.sensors[:] = 0.0
        self.actuators[:] = 0.0
        self._init(self.state.ctypes.data)

    @property
    def channel_names(self) -> list[str]:
        """Every channel, in program order."""
        return list(self._layout.channels)

    def set_sensors(self, values: Mapping[str, npt.ArrayLike]) -> None:
        """Latches sensor values for the next cycle (a bundle's elements row-major)."""
        for name, value in values.items():
            try:
                offset, width = self._layout.sensors[name]
            except KeyError:
                raise CToolchainError(
                    f"no sensor named `{name}` in {self._layout.prefix}"
                ) from None
            flat = np.asarray(value, dtype=np.float64).reshape(-1)
            if flat.size != width:
                raise CToolchainError(f"sensor `{name}` takes {width} value(s), got {flat.size}")
            self.sensors[offset : offset + width] = flat

    def step(self, sensors: Mapping[str, npt.ArrayLike], now: float) -> None:
        """Runs one cycle at time ``now`` with these sensor values (others keep theirs)."""
        self.set_sensors(sensors)
        self._step(
            self.state.ctypes.data, self.sensors.ctypes.data, now, self.actuators.ctypes.data
        )

    def read(self, channel: str) -> npt.NDArray[np.float64]:
        """A channel's output as raw doubles (one for a scalar, every element of a bundle)."""
        offset, width = self._layout.channels[channel]
        return self.state[offset : offset + width].copy()

    def actuator(self, channel: str) -> npt.NDArray[np.float64]:
        """What the last step wrote to an actuator."""
        offset, width = self._layout.actuators[channel]
        return self.actuators[offset : offset + width].copy()

    def set_enabled(self, module: str, enabled: bool) -> None:
        """Connects or disconnects a module from the next cycle on."""
        self.state[self._layout.modules[module]] = 1.0 if enabled else 0.0

    def set_parameter(self, channel: str, value: float) -> None:
        """Sets a parameter channel (its output field holds it)."""
        offset, _ = self._layout.channels[channel]
        self.state[offset] = value

    def run(
        self, sensors: Mapping[str, npt.ArrayLike], times: npt.ArrayLike
    ) -> dict[str, npt.NDArray[np.float64]]:
        """One cycle per time; every channel's raw output after each, shape ``(cycles, width)``."""
        clock = np.asarray(times, dtype=np.float64)
        columns = {
            name: np.asarray(values, dtype=np.float64).reshape(len(clock), -1)
            for name, values in sensors.items()
        }
        out = {
            name: np.empty((len(clock), width), dtype=np.float64)
            for name, (_, width) in self._layout.channels.items()
        }
        for k, now in enumerate(clock):
            self.step({name: column[k] for name, column in columns.items()}, float(now))
            for name, (offset, width) in self._layout.channels.items():
                out[name][k] = self.state[offset : offset + width]
        return out


def load(programs: Sequence[CProgram], *, flags: Sequence[str] = ("-O2",)) -> dict[str, CInstance]:
    """Builds programs into one library and returns a fresh instance of each, by prefix."""
    library = ctypes.CDLL(str(build_library(programs, flags=flags)))
    return {p.prefix: CInstance(library, p) for p in programs}


# --------------------------------------------------------------------------------------------
# A driver executable: the step run in a C loop over a trace, for sanitizers and benchmarks
# --------------------------------------------------------------------------------------------


def driver_source(programs: Sequence[CProgram]) -> str:
    """A C program that runs one of ``programs`` over a binary trace.

    ``driver INDEX CYCLES IN OUT`` reads, per cycle, the time and the sensors struct (doubles)
    from file IN, steps program INDEX, and writes its whole state struct to file OUT.
    ``driver INDEX CYCLES - -`` with ``REPEAT`` in the environment steps the first cycle's
    inputs ``CYCLES`` times and prints a checksum of the state, for timing.
    """
    lines = ["#include <stdio.h>", "#include <stdlib.h>", "#include <string.h>"]
    lines += [f'#include "{p.prefix}.h"' for p in programs]
    lines.append("")
    for i, p in enumerate(programs):
        x = p.prefix
        lines += [
            f"static int run_{i}(long cycles, FILE *in, FILE *out, int timing) {{",
            f"    static {x}_state s; static {x}_sensors sen; static {x}_actuators act;",
            "    double now = 0.0, sum = 0.0; long k;",
            f"    {x}_init(&s);",
            "    memset(&sen, 0, sizeof sen);",
            "    if (timing) {",
            "        if (fread(&now, sizeof now, 1, in) != 1) return 2;",
            "        if (fread(&sen, sizeof sen, 1, in) != 1) return 2;",
            "        for (k = 0; k < cycles; k++) {",
            "            now += 1e-3;",
            f"            {x}_step(&s, &sen, now, &act);",
            "            sum += ((const double *)&s)[k % (sizeof s / sizeof(double))];",
            "        }",
            '        printf("%.17g\\n", sum);',
            "        return 0;",
            "    }",
            "    for (k = 0; k < cycles; k++) {",
            "        if (fread(&now, sizeof now, 1, in) != 1) return 2;",
            "        if (fread(&sen, sizeof sen, 1, in) != 1) return 2;",
            f"        {x}_step(&s, &sen, now, &act);",
            "        if (fwrite(&s, sizeof s, 1, out) != 1) return 3;",
            "    }",
            "    return 0;",
            "}",
            "",
        ]
    lines += [
        "int main(int argc, char **argv) {",
        "    long index, cycles; FILE *in, *out = NULL; int timing, rc = 1;",
        "    if (argc != 5) return 1;",
        "    index = strtol(argv[1], NULL, 10); cycles = strtol(argv[2], NULL, 10);",
        '    timing = strcmp(argv[4], "-") == 0;',
        '    in = fopen(argv[3], "rb"); if (!in) return 4;',
        '    if (!timing) { out = fopen(argv[4], "wb"); if (!out) return 4; }',
        "    switch (index) {",
    ]
    lines += [
        f"    case {i}: rc = run_{i}(cycles, in, out, timing); break;" for i in range(len(programs))
    ]
    lines += [
        "    default: break;",
        "    }",
        "    fclose(in); if (out) fclose(out);",
        "    return rc;",
        "}",
        "",
    ]
    return "\n".join(lines)


def build_driver(
    programs: Sequence[CProgram],
    *,
    flags: Sequence[str] = ("-O2",),
    compiler: str | None = None,
) -> Path:
    """Compiles ``programs`` with :func:`driver_source` into one executable (cached by hash)."""
    _distinct(programs)
    cc = compiler or host_compiler()
    all_flags = [*SEMANTIC_FLAGS, *WARNING_FLAGS, *flags]
    driver = driver_source(programs)
    key = _digest(programs, [cc, *all_flags], driver)
    executable = _cache_dir() / f"driver{key}"
    try:
        os.utime(executable)
        return executable
    except OSError:
        pass
    with tempfile.TemporaryDirectory(dir=_cache_dir()) as work:
        sources = [str(write_c(p, work)[1]) for p in programs]
        main = Path(work) / "driver_main.c"
        main.write_text(driver, encoding="utf-8")
        partial = Path(work) / executable.name
        command = [cc, *all_flags, "-I", work, "-o", str(partial), str(main), *sources, "-lm"]
        _run(command, "building the C driver")
        os.replace(partial, executable)
    _prune_cache()
    return executable


def run_driver(
    executable: Path,
    index: int,
    program: CProgram,
    sensors: Mapping[str, npt.ArrayLike],
    times: npt.ArrayLike,
) -> dict[str, npt.NDArray[np.float64]]:
    """Runs program ``index`` of a driver over a trace; every channel's raw output per cycle."""
    layout = _Layout(program)
    clock = np.asarray(times, dtype=np.float64)
    n_in = max(1, sum(w for _, w in layout.sensors.values()))
    rows = np.zeros((len(clock), 1 + n_in), dtype=np.float64)
    rows[:, 0] = clock
    for name, values in sensors.items():
        offset, width = layout.sensors[name]
        rows[:, 1 + offset : 1 + offset + width] = np.asarray(values, dtype=np.float64).reshape(
            len(clock), width
        )
    with tempfile.TemporaryDirectory() as work:
        trace, result = Path(work) / "trace.bin", Path(work) / "state.bin"
        trace.write_bytes(rows.tobytes())
        command = [str(executable), str(index), str(len(clock)), str(trace), str(result)]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise CToolchainError(
                f"the C driver failed with status {done.returncode}:\n{done.stderr.strip()}"
            )
        state = np.frombuffer(result.read_bytes(), dtype=np.float64)
    state = state.reshape(len(clock), max(1, layout.state_doubles))
    return {
        name: state[:, offset : offset + width].copy()
        for name, (offset, width) in layout.channels.items()
    }


# --------------------------------------------------------------------------------------------
# Footprint
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Footprint:
    """What one program costs on one target, in bytes."""

    #: ``gcc -Os`` for the host, or ``cortex-m4``.
    target: str
    #: ``sizeof`` the state struct: every value that lives from one cycle to the next.
    state_bytes: int
    #: The step function's code, with the helpers it calls that the compiler kept apart.
    step_code_bytes: int
    #: The init function's code.
    init_code_bytes: int
    #: Read-only data (literals the compiler put in memory).
    rodata_bytes: int


_NM_LINE = re.compile(r"^([0-9a-fA-F]+)\s+([0-9a-fA-F]+)\s+([tTrRdDbB])\s+(\S+)$")


def _measure(obj: Path, prefix: str, nm: str, target: str, state_bytes: int) -> Footprint:
    step = init = rodata = 0
    for line in _run([nm, "--size-sort", "-S", str(obj)], "reading the symbol sizes").splitlines():
        m = _NM_LINE.match(line.strip())
        if not m:
            continue
        size, kind, name = int(m.group(2), 16), m.group(3), m.group(4)
        if kind in "tT":
            if name == f"{prefix}_init":
                init += size
            else:
                step += size
        elif kind in "rR":
            rodata += size
    return Footprint(target, state_bytes, step, init, rodata)


def footprint(program: CProgram, *, cortex_m4: bool | None = None) -> list[Footprint]:
    """The footprint for the host (``cc -Os``) and, where ``arm-none-eabi-gcc`` is installed
    (or ``cortex_m4=True`` demands it), for a Cortex-M4 (``-mcpu=cortex-m4 -mthumb -Os``)."""
    targets: list[tuple[str, str, tuple[str, ...], str]] = [
        ("host -Os", host_compiler(), ("-Os",), _tool("nm"))
    ]
    arm = shutil.which("arm-none-eabi-gcc")
    if cortex_m4 or (cortex_m4 is None and arm is not None):
        targets.append(
            (
                "cortex-m4 -Os",
                _tool("arm-none-eabi-gcc"),
                CORTEX_M4_FLAGS,
                _tool("arm-none-eabi-nm"),
            )
        )
    results: list[Footprint] = []
    with tempfile.TemporaryDirectory() as work:
        _, source = write_c(program, work)
        for target, cc, flags, nm in targets:
            obj = Path(work) / f"{program.prefix}-{len(results)}.o"
            command = [
                cc,
                *SEMANTIC_FLAGS,
                *WARNING_FLAGS,
                *flags,
                "-c",
                str(source),
                "-o",
                str(obj),
            ]
            _run(command, f"compiling for {target}")
            results.append(_measure(obj, program.prefix, nm, target, 8 * program.state_doubles))
    return results


def format_footprint(filename: str, program: CProgram, prints: Sequence[Footprint]) -> str:
    """The lines ``atlantis alfa check --target c`` prints."""
    lines = [f"{filename}: C back end, prefix {program.prefix}"]
    if program.math_functions:
        lines.append(f"  <math.h>: {', '.join(program.math_functions)}")
    for f in prints:
        lines.append(
            f"  {f.target:<14} state {f.state_bytes:>6} B   step code {f.step_code_bytes:>6} B"
            f"   init code {f.init_code_bytes:>5} B"
        )
    return "\n".join(lines)


def _saturating_int(value: float) -> int:
    """Rust's ``f64 as i64``: towards zero, NaN to 0, saturating at the ends of the range."""
    if value != value:
        return 0
    if value >= 2.0**63:
        return 2**63 - 1
    if value <= -(2.0**63):
        return -(2**63)
    return int(value)


def as_runtime_value(raw: npt.NDArray[np.float64], like: Any) -> Any:
    """Raw C doubles in the form ``Runtime.read`` gives a channel whose value is ``like``: a
    bool for BIT, an int for DIGITAL, a float for ANALOG, an array for a bundle."""
    if isinstance(like, np.ndarray):
        flat = np.asarray(raw, dtype=np.float64).reshape(-1)
        if like.dtype.kind == "b":
            return (flat != 0.0).reshape(like.shape)
        if like.dtype.kind == "i":
            ints = [_saturating_int(float(v)) for v in flat]
            return np.array(ints, dtype=like.dtype).reshape(like.shape)
        return flat.reshape(like.shape)
    value = float(raw[0])
    if isinstance(like, bool):
        return value != 0.0
    if isinstance(like, int):
        return _saturating_int(value)
    return value
