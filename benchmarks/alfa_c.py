#!/usr/bin/env python3
"""How fast is the generated C step, and how small are the shipped programs in C?

The network of ``benchmarks/alfa_cycle.py`` (imported from it, deterministic from ``--seed``)
is computed three ways in this one run:

(a) the ALFA program compiled and run by the Rust runtime's batch call ``Runtime.run``;
(c) the hand-written Rust loop (``core_rs/alfa/examples/handwritten_network.rs``);
(d) the same ALFA program translated by ``Program.to_c()`` and compiled with ``cc -O2`` and the
    back end's flags, its step driven by a small generated C loop that computes the same
    saw-tooth sensors and sums the actuators, as the hand-written Rust loop is driven.

Each computes the checksum of ``alfa_cycle.py`` (the sum, cycle by cycle and actuator by
actuator, of every actuator output); (a) and (d) must agree bit for bit. Then the footprint of
every shipped robot program (``robots/*/alfa/*.alfa``, ``examples/*.alfa``): bytes of state
(``sizeof`` the state struct) and of the step function's code, for the host with ``-Os`` and,
where ``arm-none-eabi-gcc`` is installed, for a Cortex-M4, beside the thesis's 5 kB.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

import alfa_cycle  # noqa: E402  (the sibling benchmark, imported for its network)

THESIS_BYTES = 5 * 1024


def c_driver(prefix: str, net: alfa_cycle.Network) -> str:
    """A C main that steps the program over the benchmark's sensors and times itself."""
    lines = [
        "#define _POSIX_C_SOURCE 199309L",
        "#include <stdio.h>",
        "#include <stdlib.h>",
        "#include <time.h>",
        f'#include "{prefix}.h"',
        "",
        f"static {prefix}_state s;",
        f"static {prefix}_sensors in;",
        f"static {prefix}_actuators out;",
        "",
        "int main(int argc, char **argv) {",
        "    long cycles = argc > 1 ? strtol(argv[1], NULL, 10) : 1000;",
        "    long prefix_cycles = argc > 2 ? strtol(argv[2], NULL, 10) : cycles;",
        "    double total = 0.0, total_prefix = 0.0;",
        "    struct timespec t0, t1;",
        "    long i;",
        f"    {prefix}_init(&s);",
        "    clock_gettime(CLOCK_MONOTONIC, &t0);",
        "    for (i = 0; i < cycles; i++) {",
    ]
    for sensor in net.sensors:
        # The saw-tooth of alfa_cycle.Sensor.value, in the same integer arithmetic.
        lines.append(
            f"        in.ch_{sensor.name} = (double)((i * {sensor.p} + {sensor.q}) % 2001 - 1000)"
            " / 1000.0;"
        )
    lines.append(f"        {prefix}_step(&s, &in, (double)i * 0.01, &out);")
    for name in net.actuators:
        lines.append(f"        total += out.ch_{name};")
    lines += [
        "        if (i + 1 == prefix_cycles) total_prefix = total;",
        "    }",
        "    clock_gettime(CLOCK_MONOTONIC, &t1);",
        '    printf("seconds %.9f\\n", (double)(t1.tv_sec - t0.tv_sec)'
        " + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-9);",
        '    printf("checksum %.17g\\n", total);',
        '    printf("checksum_prefix %.17g\\n", total_prefix);',
        "    return 0;",
        "}",
        "",
    ]
    return "\n".join(lines)


def build_c(net: alfa_cycle.Network, source: str, work: Path) -> tuple[Path, int]:
    """The generated C of the network and its driver, compiled once; the executable and the
    bytes of the state struct."""
    from atlantis import alfa, alfa_c

    generated = alfa.compile(source, "network.alfa").to_c("network")
    alfa_c.write_c(generated, work)
    main = work / "bench_main.c"
    main.write_text(c_driver(generated.prefix, net))
    exe = work / "bench"
    command = [
        alfa_c.host_compiler(),
        *alfa_c.SEMANTIC_FLAGS,
        "-O2",
        "-I",
        str(work),
        "-o",
        str(exe),
        str(main),
        str(work / "network.c"),
        "-lm",
    ]
    alfa_cycle.progress("(d) compiling the generated C with " + " ".join(command[:5]))
    subprocess.run(command, check=True)
    return exe, 8 * generated.state_doubles


def run_c(exe: Path, cycles: int, prefix_cycles: int) -> tuple[float, float, float]:
    """Cycles/s of one run of the compiled C, and its checksums."""
    done = subprocess.run(
        [str(exe), str(cycles), str(prefix_cycles)], capture_output=True, text=True, check=True
    )
    results = dict(line.split(" ", 1) for line in done.stdout.splitlines())
    rate = cycles / float(results["seconds"])
    return rate, float(results["checksum"]), float(results["checksum_prefix"])


def shipped_programs() -> list[Path]:
    return sorted((REPO / "robots").glob("*/alfa/*.alfa")) + sorted(
        (REPO / "examples").glob("*.alfa")
    )


def footprint_table() -> tuple[list[str], bool]:
    """The footprint of every shipped program, as table lines, and whether all fit in 5 kB."""
    from atlantis import alfa, alfa_c

    lines = [
        "| program | state (B) | step code, host -Os (B) | step code, Cortex-M4 -Os (B) |"
        " runtime memory (B) |",
        "|---|---:|---:|---:|---:|",
    ]
    fits = True
    for path in shipped_programs():
        program = alfa.compile_file(path)
        generated = program.to_c()
        prints = {f.target.split()[0]: f for f in alfa_c.footprint(generated)}
        host = prints["host"]
        arm = prints.get("cortex-m4")
        fits = fits and host.state_bytes <= THESIS_BYTES
        arm_code = str(arm.step_code_bytes) if arm else "n/a"
        lines.append(
            f"| `{path.relative_to(REPO)}` | {host.state_bytes} | {host.step_code_bytes} |"
            f" {arm_code} | {program.report().get('memory_bytes')} |"
        )
    return lines, fits


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="alfa_c.py",
        description=(
            "Time the generated C step against the ALFA Rust runtime and the hand-written Rust "
            "loop on the network of alfa_cycle.py, check the checksums agree, and print the "
            "footprint of every shipped robot program. Needs the extension built, cargo and cc."
        ),
        epilog="Exit status: 0 when the checksums agree and every program fits in 5 kB, else 1.",
    )
    parser.add_argument("--seed", type=int, default=1, help="network seed (default 1)")
    parser.add_argument("--cycles", type=int, default=20_000, help="cycles (default 20000)")
    parser.add_argument("--repeat", type=int, default=3, help="runs; the best counts (default 3)")
    parser.add_argument("--quick", action="store_true", help="2000 cycles, one repeat")
    args = parser.parse_args(argv)
    if args.quick:
        args.cycles, args.repeat = 2_000, 1
    if args.cycles < 2 or args.repeat < 1:
        parser.error("--cycles must be at least 2 and --repeat at least 1")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    net = alfa_cycle.generate(args.seed)
    nodes = net.nodes
    prefix_cycles = args.cycles // 2
    print(
        f"network (seed {args.seed}): {len(net.sensors)} sensors, {len(net.channels)} channels, "
        f"{len(net.actuators)} actuators, {len(net.modules)} modules, {net.drives} drives, "
        f"{nodes} nodes"
    )
    with tempfile.TemporaryDirectory(prefix="alfa_c_") as tmp:
        work = Path(tmp)
        exe, state_d = build_c(net, alfa_cycle.to_alfa(net, args.seed), work)
        # The three are interleaved, run by run, so a change in the load of a shared machine
        # falls on all of them; the best run of each counts.
        rate_a = rate_c = rate_d = 0.0
        sum_a = sum_c = sum_d = math.nan
        report: dict[str, object] = {}
        for r in range(args.repeat):
            alfa_cycle.progress(f"round {r + 1}/{args.repeat}: (a) runtime, (c) Rust loop, (d) C")
            seconds_a, columns, report = alfa_cycle.run_runtime(
                net, args.seed, args.cycles, 1, None
            )
            rate_a = max(rate_a, args.cycles / seconds_a)
            sum_a = alfa_cycle.checksum_of_columns(columns, args.cycles)
            one_c, sum_c, _ = alfa_cycle.run_handwritten(net, args.cycles, prefix_cycles, 1, work)
            rate_c = max(rate_c, one_c)
            one_d, sum_d, _ = run_c(exe, args.cycles, prefix_cycles)
            alfa_cycle.progress(f"(d) {one_d:,.0f} cycles/s")
            rate_d = max(rate_d, one_d)

    def ns(rate: float) -> float:
        return 1e9 / rate / nodes

    print()
    print(f"{'':32} {'cycles/s':>12} {'ns/node':>9}  checksum")
    for label, rate, total in (
        ("(a) ALFA Rust runtime", rate_a, sum_a),
        ("(c) hand-written Rust loop", rate_c, sum_c),
        ("(d) generated C step (cc -O2)", rate_d, sum_d),
    ):
        print(f"{label:32} {rate:>12,.0f} {ns(rate):>9.2f}  {total!r}")
    print()
    print(f"C step / Rust runtime: {rate_d / rate_a:.2f}x")
    print(
        f"state: the runtime's memory image {report.get('memory_bytes')} B, the C state struct "
        f"{state_d} B (temporaries are locals of the step, constants are literals)"
    )
    exact = sum_a == sum_d
    verdict = "yes (bit-exact)" if exact else f"NO ({sum_a!r} vs {sum_d!r})"
    print(f"checksums agree, a and d: {verdict}")
    print(f"checksums agree, a and c: {alfa_cycle.agree(sum_a, sum_c)}")
    print()
    print(f"footprint of the shipped programs (the thesis: about {THESIS_BYTES} B in all)")
    lines, fits = footprint_table()
    print("\n".join(lines))
    print(f"every program's state within {THESIS_BYTES} B: {'yes' if fits else 'NO'}")
    ok = exact and fits and math.isfinite(sum_d)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
