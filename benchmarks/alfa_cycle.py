#!/usr/bin/env python3
"""How fast does an ALFA control cycle run?

One generated network (deterministic from ``--seed``) is computed three ways, in this one run:

(a) the ALFA program it is written as, compiled and run by the Rust runtime through its batch
    call ``Runtime.run(sensors, times)``;
(b) the same network generated as straight-line Python source (one local variable per channel,
    each drive written out as an expression, each merge as a comparison), compiled once and run:
    the fastest plain Python a competent engineer would write for a fixed network, and the
    Python baseline the runtime is measured against;
(b') a plain Python interpreter of the same network description (a dict of channel values and a
    loop over the expression trees), for the other case, a network read at run time;
(c) a hand-written Rust loop over plain arrays, one tight loop per node kind
    (``core_rs/alfa/examples/handwritten_network.rs``), run through ``cargo run --release``.

All three share the cycle semantics of docs/alfa.md: latch the sensors; every drive reads the
previous cycle's channel outputs and this cycle's sensors; each channel merges its active inputs
(maximum: max(floor, inputs); minimum: min(ceiling, inputs); average: mean of the active inputs,
else 0.0; priority: the last active drive of the latest-listed active module, else the default);
at the end of the cycle every channel takes its new value at once. Each computes a checksum, the
sum cycle by cycle, actuator by actuator, of every actuator output, and the checksums must agree.

The network: 20 sensors, 100 channels (25 of each merge kind, every fifth an actuator), 50
modules of 20 drives each. A drive is ``(drive c (+ (* a x) (* b y)))`` or
``(drive c (if (> x y) (* a x) (* b y)))``, 40% of them under a guard ``(if (> g t) ...)``.
A *module expression* is one drive; a *node* is one operator application (``+ * > if`` and the
drive itself; constants and channel reads are leaves, not nodes). ns per node is the time of a
cycle divided by the number of nodes in the program (every node, guarded or not).
"""

from __future__ import annotations

import argparse
import math
import random
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
KINDS = ("maximum", "minimum", "average", "priority")

# An expression tree of the Python interpreter: ("const", value), ("ref", name) or
# (operator, operand...).
Expr = tuple[Any, ...]


# --------------------------------------------------------------------------- the network


@dataclass(frozen=True)
class Sensor:
    name: str
    p: int
    q: int

    def value(self, i: int) -> float:
        """The sensor reading at cycle ``i``: a saw-tooth in [-1, 1] from integer arithmetic."""
        return ((i * self.p + self.q) % 2001 - 1000) / 1000.0


@dataclass(frozen=True)
class Drive:
    channel: str
    form: str  # "lin": a*x + b*y; "sel": if x > y then a*x else b*y
    a: str  # coefficients as written in the program text, so that all three read one value
    x: str
    b: str
    y: str
    guard: tuple[str, str] | None  # (g, t): active only while g > t

    def nodes(self) -> int:
        """Operator applications: the drive, its expression, its guard."""
        return 1 + (3 if self.form == "lin" else 4) + (2 if self.guard else 0)


@dataclass
class Channel:
    name: str
    kind: str
    param: str  # floor, ceiling or default (unused for an average)
    actuator: bool
    drivers: list[str] = field(default_factory=list)  # prioritized: the listing order


@dataclass
class Module:
    name: str
    drives: list[Drive]


@dataclass
class Network:
    sensors: list[Sensor]
    channels: list[Channel]
    modules: list[Module]

    @property
    def drives(self) -> int:
        return sum(len(m.drives) for m in self.modules)

    @property
    def nodes(self) -> int:
        return sum(d.nodes() for m in self.modules for d in m.drives)

    @property
    def actuators(self) -> list[str]:
        return [c.name for c in self.channels if c.actuator]


def generate(
    seed: int, sensors: int = 20, channels: int = 100, modules: int = 50, drives: int = 20
) -> Network:
    """The benchmark network. Coefficients keep |a| + |b| < 1, so every value stays in [-1, 1]."""
    rng = random.Random(seed)

    def coefficient(bound: float) -> str:
        return f"{rng.uniform(-bound, bound):.3f}"

    sensor_list = [
        Sensor(f"s{j}", rng.randint(1, 60), rng.randint(0, 2000)) for j in range(sensors)
    ]
    kinds = [KINDS[k % 4] for k in range(channels)]
    rng.shuffle(kinds)
    channel_list = []
    for k, kind in enumerate(kinds):
        param = {
            "maximum": f"{rng.uniform(-1.0, 0.2):.3f}",
            "minimum": f"{rng.uniform(-0.2, 1.0):.3f}",
            "average": "0.0",
            "priority": f"{rng.uniform(-0.5, 0.5):.3f}",
        }[kind]
        channel_list.append(Channel(f"c{k}", kind, param, actuator=k % 5 == 0))
    slots = [s.name for s in sensor_list] + [c.name for c in channel_list]
    # Every channel gets the same number of drives, in a random order.
    destinations = [channel_list[k % channels].name for k in range(modules * drives)]
    rng.shuffle(destinations)
    module_list = []
    for m in range(modules):
        drive_list = []
        for _ in range(drives):
            form = "lin" if rng.random() < 0.6 else "sel"
            guard = (rng.choice(slots), coefficient(0.5)) if rng.random() < 0.4 else None
            drive_list.append(
                Drive(
                    destinations.pop(),
                    form,
                    coefficient(0.45),
                    rng.choice(slots),
                    coefficient(0.45),
                    rng.choice(slots),
                    guard,
                )
            )
        module_list.append(Module(f"m{m}", drive_list))
    by_name = {c.name: c for c in channel_list}
    for module in module_list:
        for d in module.drives:
            channel = by_name[d.channel]
            if channel.kind == "priority" and module.name not in channel.drivers:
                channel.drivers.append(module.name)
    for channel in channel_list:
        rng.shuffle(channel.drivers)
    return Network(sensor_list, channel_list, module_list)


# --------------------------------------------------------------------------- (a) ALFA text


def to_alfa(net: Network, seed: int) -> str:
    lines = [
        f";; Generated by benchmarks/alfa_cycle.py --seed {seed}: {len(net.sensors)} sensors,",
        f";; {len(net.channels)} channels, {len(net.modules)} modules, {net.drives} drives,",
        f";; {net.nodes} nodes.",
    ]
    for s in net.sensors:
        lines.append(f'(define-channel {s.name} :sensor :analog "_{s.name}")')
    for c in net.channels:
        spec = {
            "maximum": f":maximum {c.param}",
            "minimum": f":minimum {c.param}",
            "average": ":average",
            "priority": f":priority {c.param} {' '.join(c.drivers)}",
        }[c.kind]
        actuator = f' :actuator "_{c.name}"' if c.actuator else ""
        lines.append(f"(define-channel {c.name} {spec}{actuator})")
    for module in net.modules:
        lines.append(f"(define-module {module.name}")
        for d in module.drives:
            products = f"(* {d.a} {d.x}) (* {d.b} {d.y})"
            if d.form == "lin":
                expr = f"(+ {products})"
            else:
                expr = f"(if (> {d.x} {d.y}) {products})"
            command = f"(drive {d.channel} {expr})"
            if d.guard:
                command = f"(if (> {d.guard[0]} {d.guard[1]}) {command})"
            lines.append(f"  {command}")
        lines[-1] += ")"
    return "\n".join(lines) + "\n"


def sensor_arrays(net: Network, cycles: int) -> dict[str, Any]:
    import numpy as np

    i = np.arange(cycles, dtype=np.int64)
    return {s.name: ((i * s.p + s.q) % 2001 - 1000) / 1000.0 for s in net.sensors}


def run_runtime(
    net: Network, seed: int, cycles: int, repeat: int, keep: Path | None
) -> tuple[float, list[Any], dict[str, Any]]:
    """Best seconds of ``repeat`` batch runs, the output columns and the program report."""
    import numpy as np

    from atlantis import alfa

    source = to_alfa(net, seed)
    if keep:
        (keep / "network.alfa").write_text(source)
    start = time.perf_counter()
    program = alfa.compile(source, filename="<benchmark network>")
    progress(f"compiled the ALFA program in {time.perf_counter() - start:.3f} s")
    sensors = sensor_arrays(net, cycles)
    times = np.arange(cycles, dtype=np.float64) * 0.01
    best = math.inf
    columns: list[Any] = []
    for r in range(repeat):
        runtime = program.instantiate()
        start = time.perf_counter()
        out = runtime.run(sensors, times)
        seconds = time.perf_counter() - start
        best = min(best, seconds)
        progress(f"(a) run {r + 1}/{repeat}: {cycles / seconds:,.0f} cycles/s")
        columns = [np.asarray(out[name], dtype=np.float64) for name in net.actuators]
    return best, columns, program.report()


def checksum_of_columns(columns: Sequence[Any], cycles: int) -> float:
    lists = [list(col[:cycles].tolist()) for col in columns]
    total = 0.0
    for i in range(cycles):
        for col in lists:
            total += col[i]
    return total


# --------------------------------------------------------------------------- (b) Python


def expression(d: Drive) -> Expr:
    products = (
        ("*", ("const", float(d.a)), ("ref", d.x)),
        ("*", ("const", float(d.b)), ("ref", d.y)),
    )
    if d.form == "lin":
        return ("+", *products)
    return ("if", (">", ("ref", d.x), ("ref", d.y)), *products)


def evaluate(expr: Expr, values: dict[str, float]) -> Any:
    op = expr[0]
    if op == "ref":
        return values[expr[1]]
    if op == "const":
        return expr[1]
    if op == "+":
        return evaluate(expr[1], values) + evaluate(expr[2], values)
    if op == "*":
        return evaluate(expr[1], values) * evaluate(expr[2], values)
    if op == ">":
        return evaluate(expr[1], values) > evaluate(expr[2], values)
    if op == "if":
        if evaluate(expr[1], values):
            return evaluate(expr[2], values)
        return evaluate(expr[3], values)
    raise ValueError(f"unknown operator {op!r}")


def run_python(net: Network, cycles: int) -> tuple[float, list[list[float]]]:
    """Seconds for ``cycles`` cycles and the actuator outputs, one row per cycle."""
    modules = [
        (
            module.name,
            [
                (
                    d.channel,
                    expression(d),
                    (">", ("ref", d.guard[0]), ("const", float(d.guard[1]))) if d.guard else None,
                )
                for d in module.drives
            ],
        )
        for module in net.modules
    ]
    params = {c.name: float(c.param) for c in net.channels}
    rank = {c.name: {m: r for r, m in enumerate(c.drivers)} for c in net.channels}
    values: dict[str, float] = {s.name: 0.0 for s in net.sensors}
    for c in net.channels:
        values[c.name] = 0.0 if c.kind == "average" else params[c.name]
    actuators = net.actuators
    rows = []
    start = time.perf_counter()
    for i in range(cycles):
        for s in net.sensors:
            values[s.name] = s.value(i)
        inputs: dict[str, list[tuple[int, float]]] = {c.name: [] for c in net.channels}
        for name, drives in modules:
            for channel, expr, guard in drives:
                if guard is None or evaluate(guard, values):
                    inputs[channel].append((rank[channel].get(name, 0), evaluate(expr, values)))
        new = {}
        for c in net.channels:
            active = [v for _, v in inputs[c.name]]
            if c.kind == "maximum":
                new[c.name] = max([params[c.name], *active])
            elif c.kind == "minimum":
                new[c.name] = min([params[c.name], *active])
            elif c.kind == "average":
                new[c.name] = sum(active) / len(active) if active else 0.0
            else:
                best, value = -1, params[c.name]
                for r, v in inputs[c.name]:
                    if r >= best:
                        best, value = r, v
                new[c.name] = value
        values.update(new)
        rows.append([values[a] for a in actuators])
    return time.perf_counter() - start, rows


def to_python(net: Network) -> str:
    """The network as one straight-line Python function ``run(cycles) -> rows``: channel values
    in local variables, every drive and merge written out, no lookups and no interpretation."""
    sensor = {s.name: f"s{j}" for j, s in enumerate(net.sensors)}
    now = {c.name: f"c{k}" for k, c in enumerate(net.channels)}
    new = {c.name: f"n{k}" for k, c in enumerate(net.channels)}
    read = {**sensor, **now}
    by_name = {c.name: c for c in net.channels}
    body = ["def run(cycles):"]
    body += [
        f"    {now[c.name]} = {0.0 if c.kind == 'average' else float(c.param)!r}"
        for c in net.channels
    ]
    body += ["    rows = []", "    append = rows.append", "    for i in range(cycles):"]
    body += [
        f"        {sensor[s.name]} = ((i * {s.p} + {s.q}) % 2001 - 1000) / 1000.0"
        for s in net.sensors
    ]
    for c in net.channels:
        n = new[c.name]
        if c.kind == "average":
            body += [f"        {n} = 0.0", f"        k{n} = 0"]
        elif c.kind == "priority":
            body += [f"        {n} = {float(c.param)!r}", f"        r{n} = -1"]
        else:
            body += [f"        {n} = {float(c.param)!r}"]
    for module in net.modules:
        for d in module.drives:
            c = by_name[d.channel]
            n = new[c.name]
            x, y = read[d.x], read[d.y]
            products = f"{float(d.a)!r} * {x}", f"{float(d.b)!r} * {y}"
            value = (
                f"{products[0]} + {products[1]}"
                if d.form == "lin"
                else f"{products[0]} if {x} > {y} else {products[1]}"
            )
            indent = "        "
            if d.guard:
                body.append(f"{indent}if {read[d.guard[0]]} > {float(d.guard[1])!r}:")
                indent += "    "
            body.append(f"{indent}v = {value}")
            if c.kind == "maximum":
                body.append(f"{indent}if v > {n}: {n} = v")
            elif c.kind == "minimum":
                body.append(f"{indent}if v < {n}: {n} = v")
            elif c.kind == "average":
                body += [f"{indent}{n} += v", f"{indent}k{n} += 1"]
            else:
                rank = c.drivers.index(module.name)
                body.append(f"{indent}if {rank} >= r{n}: r{n} = {rank}; {n} = v")
    for c in net.channels:
        n = new[c.name]
        if c.kind == "average":
            body.append(f"        {now[c.name]} = {n} / k{n} if k{n} else 0.0")
        else:
            body.append(f"        {now[c.name]} = {n}")
    body.append(f"        append(({', '.join(now[a] for a in net.actuators)},))")
    body.append("    return rows")
    return "\n".join(body) + "\n"


def run_generated(net: Network, cycles: int) -> tuple[float, list[Sequence[float]]]:
    """Seconds for ``cycles`` cycles of the generated straight-line function, and its rows."""
    namespace: dict[str, Any] = {}
    exec(compile(to_python(net), "<generated network>", "exec"), namespace)
    start = time.perf_counter()
    rows = namespace["run"](cycles)
    return time.perf_counter() - start, rows


def checksum_of_rows(rows: Sequence[Sequence[float]]) -> float:
    total = 0.0
    for row in rows:
        for v in row:
            total += v
    return total


# --------------------------------------------------------------------------- (c) Rust


def to_description(net: Network) -> str:
    slot = {s.name: j for j, s in enumerate(net.sensors)}
    slot.update({c.name: len(net.sensors) + k for k, c in enumerate(net.channels)})
    index = {c.name: k for k, c in enumerate(net.channels)}
    lines = [
        "# network description for core_rs/alfa/examples/handwritten_network.rs",
        f"network {len(net.sensors)} {len(net.channels)}",
    ]
    lines += [f"sensor {j} {s.p} {s.q}" for j, s in enumerate(net.sensors)]
    lines += [f"channel {k} {c.kind} {c.param}" for k, c in enumerate(net.channels)]
    for module in net.modules:
        for d in module.drives:
            channel = net.channels[index[d.channel]]
            rank = channel.drivers.index(module.name) if channel.kind == "priority" else 0
            line = f"drive {index[d.channel]} {rank} {d.form} {d.a} {slot[d.x]} {d.b} {slot[d.y]}"
            if d.guard:
                line += f" guard {slot[d.guard[0]]} {d.guard[1]}"
            lines.append(line)
    lines.append("actuators " + " ".join(str(index[a]) for a in net.actuators))
    return "\n".join(lines) + "\n"


def cargo(*args: str) -> list[str]:
    return [
        "cargo",
        *args,
        "--release",
        "--example",
        "handwritten_network",
        "--manifest-path",
        str(REPO / "core_rs" / "Cargo.toml"),
    ]


def run_handwritten(
    net: Network, cycles: int, prefix: int, repeat: int, workdir: Path
) -> tuple[float, float, float]:
    """Best cycles/s of ``repeat`` runs, the checksum and the checksum over ``prefix`` cycles."""
    path = workdir / "network.txt"
    path.write_text(to_description(net))
    progress("(c) building the hand-written loop (cargo build --release --example ...)")
    build = subprocess.run(cargo("build", "-q"), cwd=REPO, capture_output=True, text=True)
    if build.returncode != 0:
        raise SystemExit(f"cargo build failed:\n{build.stderr}")
    best = 0.0
    results: dict[str, str] = {}
    for r in range(repeat):
        command = [*cargo("run", "-q"), "--", str(path), str(cycles), str(prefix)]
        done = subprocess.run(command, cwd=REPO, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
        results = dict(
            line.split(" ", 1) for line in done.stdout.splitlines() if re.match(r"^\w+ ", line)
        )
        rate = float(results["cycles_per_second"])
        best = max(best, rate)
        progress(f"(c) run {r + 1}/{repeat}: {rate:,.0f} cycles/s")
    return best, float(results["checksum"]), float(results["checksum_prefix"])


# --------------------------------------------------------------------------- main


def progress(message: str) -> None:
    print(f".. {message}", flush=True)


def agree(x: float, y: float) -> str:
    if x == y:
        return "yes (bit-exact)"
    if math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-9):
        return f"yes (within 1e-9; differ by {x - y:.3g})"
    return f"NO ({x!r} vs {y!r})"


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="alfa_cycle.py",
        description=(
            "Measure cycles per second of one generated ALFA network of about 1,000 module "
            "expressions over 100 channels, computed (a) by the ALFA Rust runtime's batch call "
            "Runtime.run, (b) by the network generated as straight-line Python, (b') by a plain "
            "Python interpreter and (c) by a hand-written Rust loop "
            "(cargo run --release --example handwritten_network), and check that their "
            "checksums agree. Needs the extension built (scripts/dev-build) and cargo."
        ),
        epilog="Exit status: 0 when the checksums agree, 1 when they do not.",
    )
    parser.add_argument("--seed", type=int, default=1, help="network seed (default 1)")
    parser.add_argument(
        "--cycles", type=int, default=20_000, help="cycles for (a) and (c) (default 20000)"
    )
    parser.add_argument(
        "--python-cycles",
        type=int,
        default=2_000,
        help="cycles for (b) and (b'), compared with the first as many of (a) (default 2000)",
    )
    parser.add_argument(
        "--repeat", type=int, default=3, help="runs of (a) and (c); the best counts (default 3)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a short run: 2000 cycles, 200 Python cycles, one repeat",
    )
    parser.add_argument(
        "--keep",
        type=Path,
        metavar="DIR",
        help="write the generated network.alfa and network.txt to DIR and keep them",
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.cycles, args.python_cycles, args.repeat = 2_000, 200, 1
    if args.cycles < 1 or args.python_cycles < 1 or args.repeat < 1:
        parser.error("--cycles, --python-cycles and --repeat must be at least 1")
    args.python_cycles = min(args.python_cycles, args.cycles)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    net = generate(args.seed)
    nodes = net.nodes
    print(
        f"network (seed {args.seed}): {len(net.sensors)} sensors, {len(net.channels)} channels "
        f"({', '.join(f'{sum(c.kind == k for c in net.channels)} {k}' for k in KINDS)}), "
        f"{len(net.actuators)} actuators, {len(net.modules)} modules, "
        f"{net.drives} module expressions (drives), {nodes} nodes"
    )
    print(
        "  a node is one operator application (+ * > if, and the drive itself); "
        "ns/node = time per cycle / nodes"
    )
    with tempfile.TemporaryDirectory(prefix="alfa_cycle_") as tmp:
        workdir = args.keep or Path(tmp)
        workdir.mkdir(parents=True, exist_ok=True)

        progress(f"(a) ALFA runtime, Runtime.run over {args.cycles} cycles")
        seconds_a, columns, report = run_runtime(
            net, args.seed, args.cycles, args.repeat, args.keep
        )
        rate_a = args.cycles / seconds_a
        sum_a = checksum_of_columns(columns, args.cycles)
        sum_a_prefix = checksum_of_columns(columns, args.python_cycles)
        print(
            f"  compiled program: {report.get('operations_per_cycle')} operations per cycle, "
            f"{report.get('state_bytes')} bytes of state"
        )

        progress(f"(b) generated straight-line Python over {args.python_cycles} cycles")
        seconds_b, rows_b = min(
            (run_generated(net, args.python_cycles) for _ in range(args.repeat)),
            key=lambda run: run[0],
        )
        rate_b = args.python_cycles / seconds_b
        sum_b = checksum_of_rows(rows_b)
        progress(f"(b) {rate_b:,.0f} cycles/s")
        progress(f"(b') Python interpreter over {args.python_cycles} cycles")
        seconds_i, rows_i = run_python(net, args.python_cycles)
        rate_i = args.python_cycles / seconds_i
        sum_i = checksum_of_rows(rows_i)
        progress(f"(b') {rate_i:,.0f} cycles/s")
        import numpy as np

        diff_ab = float(
            np.max(np.abs(np.array(rows_b) - np.stack(columns, axis=1)[: args.python_cycles]))
        )

        progress(f"(c) hand-written Rust loop over {args.cycles} cycles")
        rate_c, sum_c, sum_c_prefix = run_handwritten(
            net, args.cycles, args.python_cycles, args.repeat, workdir
        )

    def ns(rate: float) -> float:
        return 1e9 / rate / nodes

    print()
    print(f"{'':28} {'cycles':>8} {'cycles/s':>12} {'ns/node':>9}  checksum")
    for label, cycles, rate, total in (
        ("(a) ALFA runtime (Rust)", args.cycles, rate_a, sum_a),
        ("(b) generated Python", args.python_cycles, rate_b, sum_b),
        ("(b') Python interpreter", args.python_cycles, rate_i, sum_i),
        ("(c) hand-written Rust loop", args.cycles, rate_c, sum_c),
    ):
        print(f"{label:28} {cycles:>8} {rate:>12,.0f} {ns(rate):>9.2f}  {total!r}")
    print()
    print(f"a/b  = {rate_a / rate_b:.1f}  (the runtime against straight-line Python, the baseline)")
    print(f"a/b' = {rate_a / rate_i:.1f}  (against a Python interpreter of the network)")
    goal = "met" if rate_c / rate_a <= 2 else "NOT met"
    print(
        f"c/a  = {rate_c / rate_a:.2f}  (hand-written Rust against the runtime; goal <= 2: {goal})"
    )
    ok_ab = agree(sum_a_prefix, sum_b)
    ok_bi = agree(sum_b, sum_i)
    ok_ac = agree(sum_a, sum_c)
    ok_ac_prefix = agree(sum_a_prefix, sum_c_prefix)
    print(f"checksums agree, a and b over {args.python_cycles} cycles: {ok_ab}")
    print(f"  (largest difference of one actuator output: {diff_ab:.3g})")
    print(f"checksums agree, b and b' over {args.python_cycles} cycles: {ok_bi}")
    print(f"checksums agree, a and c over {args.cycles} cycles: {ok_ac}")
    print(f"checksums agree, a and c over {args.python_cycles} cycles: {ok_ac_prefix}")
    checks = (ok_ab, ok_bi, ok_ac, ok_ac_prefix)
    return 0 if all(s.startswith("yes") for s in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
