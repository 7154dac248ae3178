"""The C back end (``Program.to_c``) against the Rust runtime: the same program, the same trace,
the same value on every channel after every cycle, bit for bit (NaN equals NaN).

The generated C is compiled with the system's compiler: through ``ctypes`` for random programs
from ``atlantis.testing.strategies``, for every thesis example and every shipped robot program,
and in a driver executable built with ``-fsanitize=undefined,address -fno-sanitize-recover`` so
undefined behaviour fails the test. Compilations are bounded: programs built together share
one library, and libraries are cached by the hash of their sources.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from atlantis import alfa, alfa_c
from atlantis.cli import main
from atlantis.errors import AlfaSemanticError
from atlantis.testing.strategies import GeneratedProgram, alfa_program_specs, sensor_traces

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

ROOT = Path(__file__).resolve().parent.parent
OK_DIR = ROOT / "tests" / "alfa" / "ok"
SHIPPED = sorted((ROOT / "robots").glob("*/alfa/*.alfa")) + sorted(
    (ROOT / "examples").glob("*.alfa")
)
THESIS = sorted(OK_DIR.glob("*.alfa"))
Trace = tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[Any]]]

# Every example costs a C compilation, so shrinking (hundreds of them) is left out; a failure
# is reported as drawn.
DIFFERENTIAL = settings(
    max_examples=30,
    deadline=None,
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def prefix_for(path: Path) -> str:
    """A distinct C prefix for a file, from its folder and stem."""
    parts = [path.parent.parent.name, path.stem] if path.parent.name == "alfa" else [path.stem]
    return re.sub(r"[^a-z0-9]", "_", "_".join(["p", *parts]).lower())


def rust_every_channel(
    program: Any, sensors: Mapping[str, npt.NDArray[Any]], times: npt.NDArray[np.float64]
) -> list[dict[str, Any]]:
    """Every channel's value after every cycle, read from the Rust runtime."""
    rt = program.instantiate()
    rows = []
    for k, now in enumerate(times):
        for name, values in sensors.items():
            rt.set_sensor(name, values[k])
        rt.step(float(now))
        rows.append({name: rt.read(name) for name in program.channels})
    return rows


def same_value(got: Any, want: Any) -> bool:
    """Equal values of equal types; floats bit for bit, except that every NaN is equal."""
    if isinstance(want, np.ndarray):
        if not (isinstance(got, np.ndarray) and got.dtype == want.dtype):
            return False
        if want.dtype.kind == "f":
            both_nan = np.isnan(got) & np.isnan(want)
            bits = got.view(np.uint64) == want.view(np.uint64)
            return bool(np.all(both_nan | bits))
        return bool(np.array_equal(got, want))
    if type(got) is not type(want):
        return False
    if isinstance(want, float):
        return (got != got and want != want) or (
            np.float64(got).view(np.uint64) == np.float64(want).view(np.uint64)
        )
    return bool(got == want)


def assert_agree(
    program: Any,
    c_channels: Mapping[str, npt.NDArray[np.float64]],
    sensors: Mapping[str, npt.NDArray[Any]],
    times: npt.NDArray[np.float64],
    what: str,
) -> None:
    """The C run's channels equal the Rust runtime's on every channel, every cycle."""
    rows = rust_every_channel(program, sensors, times)
    assert sorted(c_channels) == sorted(program.channels), what
    for k, row in enumerate(rows):
        for name, want in row.items():
            got = alfa_c.as_runtime_value(c_channels[name][k], want)
            assert same_value(got, want), f"{what}: {name} at cycle {k}: C {got!r}, Rust {want!r}"


@st.composite
def program_and_trace(draw: st.DrawFn, bounded: bool = True, **options: Any) -> Any:
    """A generated program and a trace for its sensors; unbounded ones reach inf and NaN."""
    spec: GeneratedProgram = draw(alfa_program_specs(bounded=bounded, **options))
    extremes: dict[str, Any] = (
        {} if bounded else {"analog_min": -1e300, "analog_max": 1e300, "digital_min": -(2**52)}
    )
    trace = draw(sensor_traces(spec, max_length=10, **extremes))
    return spec, trace


def run_in_c(spec: GeneratedProgram, trace: Trace) -> None:
    program = alfa.compile(spec.source, "generated.alfa")
    generated = program.to_c()
    times, sensors = trace
    instance = alfa_c.load([generated], flags=("-O1",))[generated.prefix]
    channels = instance.run(sensors, times)
    assert_agree(program, channels, sensors, times, "generated program")


@DIFFERENTIAL
@given(program_and_trace(all_actuators=True))
def test_random_programs_agree_with_the_runtime(case: tuple[GeneratedProgram, Trace]) -> None:
    run_in_c(*case)


@settings(DIFFERENTIAL, max_examples=15)
@given(program_and_trace(bounded=False, all_actuators=True, disabled_modules=True))
def test_random_unbounded_programs_agree_on_infinities_and_nans(
    case: tuple[GeneratedProgram, Trace],
) -> None:
    run_in_c(*case)


@DIFFERENTIAL
@given(program_and_trace(all_actuators=True, disabled_modules=True), st.data())
def test_modules_switched_and_parameters_set_mid_run_agree(
    case: tuple[GeneratedProgram, Trace], data: st.DataObject
) -> None:
    """Modules enabled and disabled and parameters set between cycles: the C's enable flags and
    parameter fields are the runtime's."""
    spec, (times, sensors) = case
    program = alfa.compile(spec.source, "switched.alfa")
    generated = program.to_c()
    modules = program.modules
    toggles = data.draw(
        st.lists(
            st.tuples(st.integers(0, len(times) - 1), st.sampled_from(modules), st.booleans()),
            max_size=6,
        ),
        label="toggles",
    )
    values = {
        "bit": st.booleans(),
        "digital": st.integers(-1000, 1000),
        "analog": st.floats(-1e3, 1e3, allow_nan=False),
    }
    parameters = [
        (
            data.draw(st.integers(0, len(times) - 1)),
            name,
            data.draw(values[spec.channel_types[name]]),
        )
        for name, kind in spec.channels.items()
        if kind == "parameter"
    ]
    rt = program.instantiate()
    instance = alfa_c.load([generated], flags=("-O1",))[generated.prefix]
    for k, now in enumerate(times):
        for cycle, module, enabled in toggles:
            if cycle == k:
                (rt.enable if enabled else rt.disable)(module)
                instance.set_enabled(module, enabled)
        for cycle, name, value in parameters:
            if cycle == k:
                rt.set_parameter(name, value)
                instance.set_parameter(name, float(value))
        for name, values in sensors.items():
            rt.set_sensor(name, values[k])
        rt.step(float(now))
        instance.step({name: values[k] for name, values in sensors.items()}, float(now))
        for name in program.channels:
            want = rt.read(name)
            got = alfa_c.as_runtime_value(instance.read(name), want)
            assert same_value(got, want), f"{name} at cycle {k}: C {got!r}, Rust {want!r}"


# --------------------------------------------------------------------------------------------
# the thesis examples and the shipped programs, built into one library
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def every_file() -> dict[Path, tuple[Any, Any, alfa_c.CInstance]]:
    """Every thesis example and shipped program, compiled and loaded from one shared library."""
    compiled = {path: alfa.compile_file(path) for path in [*THESIS, *SHIPPED]}
    generated = {path: p.to_c(prefix_for(path)) for path, p in compiled.items()}
    instances = alfa_c.load(list(generated.values()), flags=("-O2",))
    return {
        path: (compiled[path], generated[path], instances[generated[path].prefix])
        for path in compiled
    }


def test_the_files_are_found() -> None:
    assert len(THESIS) >= 20
    assert {p.parent.parent.name for p in SHIPPED if p.parent.name == "alfa"} >= {"toto", "tooth"}


@settings(DIFFERENTIAL, max_examples=60)
@given(data=st.data())
def test_every_thesis_example_and_shipped_program_agrees(
    every_file: dict[Path, tuple[Any, Any, alfa_c.CInstance]], data: st.DataObject
) -> None:
    path = data.draw(st.sampled_from(sorted(every_file)), label="file")
    program, _, instance = every_file[path]
    times, sensors = data.draw(sensor_traces(program, max_length=25), label="trace")
    instance.reset()
    channels = instance.run(sensors, times)
    assert_agree(program, channels, sensors, times, path.name)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: prefix_for(p))
def test_every_shipped_program_fits_the_thesis_5_kb_of_state(
    every_file: dict[Path, tuple[Any, Any, alfa_c.CInstance]], path: Path
) -> None:
    program, generated, _ = every_file[path]
    host = alfa_c.footprint(generated, cortex_m4=False)[0]
    assert host.state_bytes == 8 * generated.state_doubles <= 5 * 1024
    assert host.step_code_bytes > 0
    # Only what persists is state: never more than the runtime's whole memory image.
    assert host.state_bytes <= program.report()["memory_bytes"]


# --------------------------------------------------------------------------------------------
# sanitizers: a driver executable, several programs in one build
# --------------------------------------------------------------------------------------------


def _sanitizers_work() -> bool:
    try:
        probe = alfa.compile('(define-channel a :sensor :analog "_a")', "probe.alfa").to_c()
        alfa_c.build_driver([probe], flags=("-O1", *alfa_c.SANITIZER_FLAGS))
    except alfa_c.CToolchainError:
        return False
    return True


@pytest.mark.skipif(not _sanitizers_work(), reason="the C compiler has no sanitizer runtime")
@settings(DIFFERENTIAL, max_examples=4)
@given(st.lists(program_and_trace(bounded=False, all_actuators=True), min_size=5, max_size=5))
def test_sanitized_builds_agree_and_have_no_undefined_behaviour(
    cases: list[tuple[GeneratedProgram, Trace]],
) -> None:
    programs = [alfa.compile(spec.source, f"g{i}.alfa") for i, (spec, _) in enumerate(cases)]
    generated = [p.to_c(f"g{i}") for i, p in enumerate(programs)]
    driver = alfa_c.build_driver(generated, flags=("-O1", *alfa_c.SANITIZER_FLAGS))
    for i, (program, (_, (times, sensors))) in enumerate(zip(programs, cases, strict=True)):
        channels = alfa_c.run_driver(driver, i, generated[i], sensors, times)
        assert_agree(program, channels, sensors, times, f"sanitized program {i}")


@pytest.mark.skipif(not _sanitizers_work(), reason="the C compiler has no sanitizer runtime")
def test_sanitized_shipped_programs_run_clean() -> None:
    programs = [alfa.compile_file(p) for p in [*THESIS, *SHIPPED]]
    generated = [
        p.to_c(prefix_for(path)) for p, path in zip(programs, [*THESIS, *SHIPPED], strict=True)
    ]
    driver = alfa_c.build_driver(generated, flags=("-O1", *alfa_c.SANITIZER_FLAGS))
    rng = np.random.default_rng(18)
    for i, (program, c) in enumerate(zip(programs, generated, strict=True)):
        times = np.cumsum(rng.uniform(0.01, 0.5, size=20))
        sensors = {}
        for name, _, _, width in c.sensors:
            values = rng.uniform(-5.0, 5.0, size=(20, width)).round()
            shape = np.asarray(program.instantiate().read(name)).shape
            sensors[name] = values.reshape((20, *shape))
        channels = alfa_c.run_driver(driver, i, c, sensors, times)
        assert_agree(program, channels, sensors, times, c.prefix)


# --------------------------------------------------------------------------------------------
# the layout, the refusals and the command line
# --------------------------------------------------------------------------------------------

AVOID = """
(define-channel range :sensor :analog "_range")
(define-channel bumps :sensor (bundle :bit 3) "_bumps")
(define-channel speed :average :actuator "_speed")
(define-module avoid
  (drive speed (if (aref bumps (floor range)) 0.0 range)))
"""


def test_parameters_and_module_flags_are_fields_of_the_state() -> None:
    program = alfa.compile(
        "(define-channel gain :parameter 2.0)\n"
        '(define-channel x :sensor :analog "_x")\n'
        '(define-channel y :maximum 0.0 :actuator "_y")\n'
        "(define-module m (drive y (* gain x)))",
        "gain.alfa",
    )
    generated = program.to_c()
    instance = alfa_c.load([generated])["gain"]
    instance.step({"x": 3.0}, 0.0)
    assert instance.actuator("y")[0] == 6.0
    instance.set_parameter("gain", 5.0)
    instance.step({"x": 3.0}, 0.1)
    assert instance.read("y")[0] == 15.0
    instance.set_enabled("m", False)
    instance.step({"x": 3.0}, 0.2)
    assert instance.read("y")[0] == 0.0
    assert instance.read("current-real-time")[0] == 0.2


def test_a_bit_sensor_reads_any_non_zero_value_as_one() -> None:
    program = alfa.compile(AVOID, "avoid.alfa")
    instance = alfa_c.load([program.to_c()])["avoid"]
    instance.step({"range": 1.7, "bumps": [0.0, 7.5, 0.0]}, 0.0)
    assert list(instance.read("bumps")) == [0.0, 1.0, 0.0]
    instance.step({"range": 1.7, "bumps": [0.0, 7.5, 0.0]}, 0.1)
    assert instance.read("speed")[0] == 0.0


def test_too_wide_an_average_is_refused_with_its_file_and_line() -> None:
    drives = " ".join(f"(drive mean {k}.0)" for k in range(65))
    program = alfa.compile(
        f"\n(define-channel mean :average)\n(define-module m {drives})", "w.alfa"
    )
    with pytest.raises(AlfaSemanticError) as caught:
        program.to_c()
    err: Any = caught.value
    assert (err.code, err.filename, err.line) == ("c_average_too_wide", "w.alfa", 2)
    assert "65 drive sites" in str(err)


def test_a_bad_prefix_is_refused() -> None:
    program = alfa.compile(AVOID, "avoid.alfa")
    with pytest.raises(AlfaSemanticError, match="starts with a letter"):
        program.to_c("1st")


def test_compile_writes_the_header_and_the_source(tmp_path: Path, capsys: Any) -> None:
    source = tmp_path / "avoid.alfa"
    source.write_text(AVOID)
    out = tmp_path / "c"
    assert main(["alfa", "compile", str(source), "--target", "c", "-o", str(out)]) == 0
    header, body = (out / "avoid.h").read_text(), (out / "avoid.c").read_text()
    assert "void avoid_step(avoid_state *s, const avoid_sensors *in, double now," in header
    assert '#include "avoid.h"' in body
    assert capsys.readouterr().out.split() == [str(out / "avoid.h"), str(out / "avoid.c")]


def test_compile_into_a_file_is_an_error(tmp_path: Path, capsys: Any) -> None:
    source = tmp_path / "avoid.alfa"
    source.write_text(AVOID)
    assert main(["alfa", "compile", str(source), "-o", str(source)]) == 1
    assert capsys.readouterr().err.startswith("atlantis: error: ")


def test_check_prints_the_footprint(tmp_path: Path, capsys: Any) -> None:
    source = tmp_path / "avoid.alfa"
    source.write_text(AVOID)
    assert main(["alfa", "check", str(source), "--target", "c"]) == 0
    out = capsys.readouterr().out
    state = 8 * alfa.compile(AVOID).to_c().state_doubles
    assert re.search(rf"host -Os\s+state\s+{state} B\s+step code\s+\d+ B", out), out
    if shutil.which("arm-none-eabi-gcc"):
        assert re.search(rf"cortex-m4 -Os\s+state\s+{state} B", out), out


def test_the_runtime_semantics_hold_in_c_for_a_sequence_of_programs() -> None:
    """Several programs in one library keep separate states."""
    a = alfa.compile(AVOID, "a.alfa").to_c("first")
    b = alfa.compile(AVOID, "a.alfa").to_c("second")
    instances = alfa_c.load([a, b])
    instances["first"].step({"range": 2.0, "bumps": [0, 0, 0]}, 0.0)
    assert instances["first"].read("range")[0] == 2.0
    assert instances["second"].read("range")[0] == 0.0


def _benchmark() -> Any:
    """``benchmarks/alfa_c.py`` as a module (it imports its sibling ``alfa_cycle``)."""
    import importlib.util
    import sys

    path = ROOT / "benchmarks" / "alfa_c.py"
    spec = importlib.util.spec_from_file_location("benchmark_alfa_c", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("benchmark_alfa_c", module)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("seed", [1, 7])
def test_the_benchmarks_c_driver_computes_the_runtimes_checksum(seed: int, tmp_path: Path) -> None:
    bench = _benchmark()
    cycle = bench.alfa_cycle
    net = cycle.generate(seed, sensors=6, channels=16, modules=8, drives=6)
    exe, state = bench.build_c(net, cycle.to_alfa(net, seed), tmp_path)
    _, total, half = bench.run_c(exe, 60, 30)
    _, columns, _ = cycle.run_runtime(net, seed, 60, 1, None)
    assert total == cycle.checksum_of_columns(columns, 60)
    assert half == cycle.checksum_of_columns(columns, 30)
    assert 0 < state
