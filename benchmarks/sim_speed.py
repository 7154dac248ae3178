#!/usr/bin/env python3
"""How much faster than real time does the simulator run?

Two robots of the thesis, each three ways, so that the cost of every layer shows:

- Toto (robots/toto/robot.toml: twelve sonars, compass, odometry, drive current) on the office
  floor (sim/worlds/office_floor.toml), under wander.alfa (the safety modules and a wanderer);
- Robbie (robots/robbie/robot.toml: gyro, inclinometers, fuel, storage, a stereo head) on a
  generated Mars world with 500 boulders (atlantis.sim.mars.generate_mars), under drive.alfa
  (heading control and the halt module);

and each again with its ALFA program replaced by a one-line program that drives the actuators
with constants (the sensors are still simulated, the control cycle costs next to nothing), and
with a robot of the same body that has no sensors, driven by the same constants (rapier alone).
Robbie runs at its robot file's physics rate (20 Hz) and once more at 60 Hz, the default, to
show what the lower rate saves.

Every figure is simulated seconds per wall second for one ``Simulation.advance(until)`` call,
the best of ``--repeat`` fresh runs; setting a run up (parsing, building the rapier scene, which
for 500 polygons means their convex decomposition) is timed apart. Each case is run once more
with ``profile=True``: the simulator then times each layer of its step loop (sensors, the ALFA
control cycle, physics, the rest) on that one run, so the shares are of the same path and add up
to one; the profiled run's extra wall time is the profiling's own cost. The goals: at least 2000x
real time for Toto and 1000x for Robbie, under their ALFA programs.

Robots put to sleep: when nothing can move (the robot commanded to stand still and touching
nothing, every toy asleep, every martian still) the simulator does not step rapier at all
(core_rs/sim/src/physics.rs, ``Scene::step``). Each robot is measured standing still under
constant zero commands that way and, in the same run, with ``step_at_rest=True``, which steps
rapier all the same (the baseline); the end poses must agree. Every run's count of spared steps
is printed beside its layers.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from atlantis import alfa, sim
from atlantis.sim import mars

REPO = Path(__file__).resolve().parent.parent
OFFICE = REPO / "sim" / "worlds" / "office_floor.toml"
TOTO = REPO / "robots" / "toto"
ROBBIE = REPO / "robots" / "robbie"

TOTO_START = (0.8, 2.0, 0.0)  # the office floor's point (a), heading east
GOALS = {"toto": 2000.0, "robbie": 1000.0}

# The constant commands: one line each. Toto circles (0.1 m/s, 0.5 rad/s: a 0.2 m circle, which
# the misaligned wheel and the carpet nap carry slowly east, clear of the furniture); Robbie
# creeps along a 20 m circle at its top speed.
TOTO_CONSTANT = (
    '(define-channel speed :maximum 0.1 :actuator "_speed") '
    '(define-channel turn :maximum 0.5 :actuator "_turn")'
)
ROBBIE_CONSTANT = (
    '(define-channel speed :maximum 0.0333 :actuator "_speed") '
    '(define-channel curvature :maximum 0.05 :actuator "_curvature")'
)

# The same bodies with no sensors; no program drives them.
TOTO_BARE = """\
[robot]
name = "toto-bare"
shape = { circle = 0.15 }
mass = 20.0
[drive]
kind = "synchro"
speed = "_speed"
turn_rate = "_turn"
"""
ROBBIE_BARE = """\
[robot]
name = "robbie-bare"
shape = { box = [3.0, 1.5] }
mass = 1100.0
[drive]
kind = "steered"
speed = "_speed"
curvature = "_curvature"
wheelbase = 2.0
min_turn_radius = 3.0
"""


@dataclass(frozen=True)
class Case:
    robot: str  # "toto" or "robbie": which goal applies
    control: str  # "alfa", "constant" or "none"
    label: str
    make: Callable[[bool], Any]  # a fresh Simulation, profiled or not
    program: Any = None  # the ALFA program, to time its control cycle alone
    control_rate: float = 10.0


@dataclass
class Result:
    robot: str
    control: str
    label: str
    simulated: float
    setup: float
    wall: float
    steps_per_second: float
    distance: float
    contacts: int
    alfa_alone: float | None  # wall s of the same number of control cycles, Runtime.run alone
    physics_rate: float  # rapier steps per simulated second
    layers: dict[str, float]  # share of the profiled run's step-loop time per layer
    profiled_wall: float  # wall s of the profiled run (best of repeat)
    resting_steps: int  # physics steps rapier was spared, nothing being able to move
    end: tuple[float, float, float]  # the last logged pose

    @property
    def speedup(self) -> float:
        return self.simulated / self.wall if self.wall > 0 else float("inf")


def need(path: Path) -> Path:
    if not path.is_file():
        sys.exit(f"sim_speed: {path} is missing; the benchmark runs the shipped files")
    return path


def cases(seed: int, obstacles: int) -> list[Case]:
    office = sim.load_world(need(OFFICE))
    toto = sim.load_robot(need(TOTO / "robot.toml"))
    wander = alfa.compile_file(need(TOTO / "alfa" / "wander.alfa"))
    toto_constant = alfa.compile(TOTO_CONSTANT, "toto-constant.alfa")
    toto_bare = sim.robot_from_toml(TOTO_BARE, "toto-bare.toml")

    text = mars.generate_mars(seed, obstacles=obstacles)
    planet = sim.world_from_toml(text, f"mars-{obstacles}.toml")
    robbie = sim.load_robot(need(ROBBIE / "robot.toml"))
    drive = alfa.compile_file(need(ROBBIE / "alfa" / "drive.alfa"))
    robbie_constant = alfa.compile(ROBBIE_CONSTANT, "robbie-constant.alfa")
    robbie_bare = sim.robot_from_toml(ROBBIE_BARE, "robbie-bare.toml")
    start = mars.mars_start()

    def toto_run(robot: Any, program: Any) -> Callable[[bool], Any]:
        return lambda profile: sim.Simulation(
            office, robot, program, seed=seed, start=TOTO_START, profile=profile
        )

    def robbie_run(robot: Any, program: Any, rate: float | None = None) -> Callable[[bool], Any]:
        return lambda profile: sim.Simulation(
            planet, robot, program, seed=seed, start=start, physics_rate=rate, profile=profile
        )

    where = f"mars, {obstacles} boulders"
    return [
        Case(
            "toto",
            "alfa",
            "Toto, office floor, wander.alfa",
            toto_run(toto, wander),
            wander,
            toto.control_rate,
        ),
        Case("toto", "constant", "Toto, office floor, constant", toto_run(toto, toto_constant)),
        Case(
            "toto",
            "none",
            "bare body, office floor, constant (rapier)",
            toto_run(toto_bare, toto_constant),
        ),
        Case(
            "robbie",
            "alfa",
            f"Robbie, {where}, drive.alfa",
            robbie_run(robbie, drive),
            drive,
            robbie.control_rate,
        ),
        Case(
            "robbie", "constant", f"Robbie, {where}, constant", robbie_run(robbie, robbie_constant)
        ),
        Case(
            "robbie",
            "none",
            f"bare body, {where}, constant (rapier)",
            robbie_run(robbie_bare, robbie_constant, robbie.physics_rate),
        ),
        Case(
            "robbie",
            "alfa-20hz",
            f"Robbie, {where}, drive.alfa, 20 Hz physics",
            robbie_run(robbie, drive, 20.0),
            drive,
            robbie.control_rate,
        ),
    ]


# Standing still: both robots' actuators held at zero.
TOTO_STILL = (
    '(define-channel speed :maximum 0.0 :actuator "_speed") '
    '(define-channel turn :maximum 0.0 :actuator "_turn")'
)
ROBBIE_STILL = (
    '(define-channel speed :maximum 0.0 :actuator "_speed") '
    '(define-channel curvature :maximum 0.0 :actuator "_curvature")'
)


@dataclass
class Resting:
    label: str
    skipping: float  # x real time, resting steps skipped (the default)
    stepping: float  # x real time, rapier stepped all the same (step_at_rest=True)
    spared: int  # steps rapier was spared in the skipping run
    steps: int
    same_end: bool  # the two runs end at the same pose, bit for bit


def resting(seed: int, obstacles: int, until: float, repeat: int) -> list[Resting]:
    """Each robot standing still, with resting steps skipped and, in turns, stepped."""
    office = sim.load_world(need(OFFICE))
    planet = sim.world_from_toml(mars.generate_mars(seed, obstacles=obstacles), "mars.toml")
    toto = sim.load_robot(need(TOTO / "robot.toml"))
    robbie = sim.load_robot(need(ROBBIE / "robot.toml"))
    runs = (
        ("Toto standing still, office floor", office, toto, TOTO_STILL, TOTO_START),
        ("Robbie standing still, mars", planet, robbie, ROBBIE_STILL, mars.mars_start()),
    )
    out = []
    for label, world, robot, text, start in runs:
        program = alfa.compile(text, "still.alfa")
        best = {False: float("inf"), True: float("inf")}
        ends: dict[bool, Any] = {}
        spared = steps = 0
        for _ in range(repeat):
            for step_at_rest in (False, True):
                run = sim.Simulation(
                    world, robot, program, seed=seed, start=start, step_at_rest=step_at_rest
                )
                begin = time.perf_counter()
                run.advance(until=until)
                best[step_at_rest] = min(best[step_at_rest], time.perf_counter() - begin)
                ends[step_at_rest] = run.world.pose()
        counted = sim.Simulation(world, robot, program, seed=seed, start=start, profile=True)
        counted.advance(until=until)
        profile = counted.profile()
        assert profile is not None
        spared, steps = int(profile["resting_steps"]), int(profile["steps"])
        out.append(
            Resting(
                label,
                until / best[False],
                until / best[True],
                spared,
                steps,
                ends[False] == ends[True],
            )
        )
    return out


def resting_lines(results: Sequence[Resting]) -> list[str]:
    out = ["robots at rest: rapier's steps skipped (default) against stepped all the same"]
    for r in results:
        out.append(
            f"  {r.label}: {r.skipping:,.0f}x real time skipping, {r.stepping:,.0f}x stepping: "
            f"{r.skipping / r.stepping:.2f}x faster; {r.spared} of {r.steps} steps spared; "
            f"end poses equal: {'yes' if r.same_end else 'NO'}"
        )
    return out


def alfa_alone(program: Any, cycles: int, rate: float, repeat: int) -> float:
    """Wall seconds for ``cycles`` control cycles of ``program`` through ``Runtime.run``, fed
    with saw-tooth readings (0.3 .. 6.0 for ANALOG sensors, so sonar thresholds trip both ways),
    with no simulator around it."""
    sensors: dict[str, Any] = {}
    index = np.arange(cycles)
    for k, channel in enumerate(program.report()["channels"]):
        if channel["kind"] != "sensor":
            continue
        wave = (index * (k + 3)) % 97
        kind = str(channel["type"]).lower()
        if kind == "bit":
            sensors[channel["name"]] = wave % 2 == 0
        elif kind == "digital":
            sensors[channel["name"]] = wave.astype(np.int64)
        else:
            sensors[channel["name"]] = 0.3 + 5.7 * wave / 96.0
    times = index / rate
    best = float("inf")
    for _ in range(repeat):
        runtime = program.instantiate()
        begin = time.perf_counter()
        runtime.run(sensors, times)
        best = min(best, time.perf_counter() - begin)
    return best


def measure(case: Case, until: float, repeat: int) -> Result:
    """The best of ``repeat`` plain runs and of ``repeat`` profiled ones, taken in turns so that
    a load on the machine that comes and goes weighs on both alike."""
    best_wall, best_setup = float("inf"), float("inf")
    profiled_wall, profile = float("inf"), None
    for _ in range(repeat):
        begin = time.perf_counter()
        run = case.make(False)
        setup = time.perf_counter() - begin
        begin = time.perf_counter()
        run.advance(until=until)
        wall = time.perf_counter() - begin
        best_wall, best_setup = min(best_wall, wall), min(best_setup, setup)
        profiled = case.make(True)
        begin = time.perf_counter()
        profiled.advance(until=until)
        wall = time.perf_counter() - begin
        if wall < profiled_wall:
            profiled_wall, profile = wall, profiled.profile()
    simulated = float(run.time)
    assert profile is not None  # set up with profile=True
    total = float(profile["total"]) or float("inf")
    layers = {k: float(profile[k]) / total for k in ("sensors", "control", "physics", "rest")}
    poses = run.world.poses()
    distance = float(np.sum(np.hypot(np.diff(poses[:, 1]), np.diff(poses[:, 2]))))
    alone = None
    if case.program is not None:
        cycles = round(simulated * case.control_rate)
        alone = alfa_alone(case.program, cycles, case.control_rate, repeat)
    return Result(
        robot=case.robot,
        control=case.control,
        label=case.label,
        simulated=simulated,
        setup=best_setup,
        wall=best_wall,
        steps_per_second=float(profile["steps"]) / best_wall,
        distance=distance,
        contacts=len(run.world.contacts()),
        alfa_alone=alone,
        physics_rate=float(profile["steps"]) / simulated,
        layers=layers,
        profiled_wall=profiled_wall,
        resting_steps=int(profile.get("resting_steps", 0)),
        end=(float(poses[-1, 1]), float(poses[-1, 2]), float(poses[-1, 3])),
    )


def table(results: Sequence[Result]) -> list[str]:
    headers = (
        "run",
        "simulated s",
        "setup s",
        "wall s",
        "x real time",
        "physics Hz",
        "us / physics step",
        "path m",
        "contacts",
    )
    rows = [
        (
            r.label,
            f"{r.simulated:.0f}",
            f"{r.setup:.3f}",
            f"{r.wall:.3f}",
            f"{r.speedup:,.0f}",
            f"{r.physics_rate:.0f}",
            f"{1e6 / r.steps_per_second:.2f}",
            f"{r.distance:.1f}",
            str(r.contacts),
        )
        for r in results
    ]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(headers)]
    line = "  ".join(
        h.ljust(w) if i == 0 else h.rjust(w)
        for i, (h, w) in enumerate(zip(headers, widths, strict=True))
    )
    out = [line, "  ".join("-" * w for w in widths)]
    for row in rows:
        out.append(
            "  ".join(
                c.ljust(w) if i == 0 else c.rjust(w)
                for i, (c, w) in enumerate(zip(row, widths, strict=True))
            )
        )
    return out


def layer_table(results: Sequence[Result]) -> list[str]:
    """Each run's profiled step loop: the layers' shares of one run, and what profiling cost."""
    out = [
        "layers of the same run (profile=True): sensors / ALFA control cycle / physics / rest;"
        " the profiled run's wall time over the plain run's"
    ]
    width = max(len(r.label) for r in results)
    for r in results:
        shares = "  ".join(
            f"{name} {100.0 * r.layers[name]:5.1f}%"
            for name in ("sensors", "control", "physics", "rest")
        )
        overhead = 100.0 * (r.profiled_wall / r.wall - 1.0) if r.wall > 0 else 0.0
        out.append(
            f"  {r.label.ljust(width)}  {shares}  profiling {overhead:+.1f}%  "
            f"spared {r.resting_steps} steps"
        )
    return out


def ratios(results: Sequence[Result]) -> tuple[list[str], bool]:
    """Per robot: the goal, the cost of the control cycle, and of the sensors and the drive."""
    lines, ok = [], True
    for robot in ("toto", "robbie"):
        by = {r.control: r for r in results if r.robot == robot}
        program, constant, bare = by["alfa"], by["constant"], by["none"]
        goal = GOALS[robot]
        met = program.speedup >= goal
        ok &= met
        lines.append(
            f"{robot}: {program.speedup:,.0f}x real time under its ALFA program "
            f"({program.physics_rate:.0f} Hz physics); "
            f"goal >= {goal:,.0f}x: {'met' if met else 'MISSED'}"
        )
        lines.append(
            f"  wall time, ALFA program / constant command: {program.wall / constant.wall:.2f}; "
            f"constant command / rapier alone: {constant.wall / bare.wall:.2f} (different paths)"
        )
        if program.alfa_alone is not None:
            share = 100.0 * program.alfa_alone / program.wall
            lines.append(
                f"  the control cycle alone (Runtime.run over the run's cycles): "
                f"{program.alfa_alone * 1e3:.2f} ms, {share:.1f}% of the run's wall time; "
                f"in the run, profiled: {100.0 * program.layers['control']:.1f}%"
            )
        if "alfa-20hz" in by:
            fast = by["alfa-20hz"]
            lines.append(
                f"  physics at {fast.physics_rate:.0f} Hz instead of "
                f"{program.physics_rate:.0f} Hz: {program.wall / fast.wall:.2f}x faster "
                f"(end poses {end_gap(program, fast):.3f} m apart)"
            )
    return lines, ok


def end_gap(a: Result, b: Result) -> float:
    """Metres between the end positions of two runs."""
    return float(np.hypot(a.end[0] - b.end[0], a.end[1] - b.end[1]))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0] if __doc__ else None,
        epilog="Prints a table of speed-ups and the ratios between the three ways of each robot.",
    )
    parser.add_argument(
        "--quick", action="store_true", help="60 simulated seconds, one repetition (a smoke test)"
    )
    parser.add_argument(
        "--until", type=float, default=600.0, metavar="S", help="simulated seconds (default 600)"
    )
    parser.add_argument("--repeat", type=int, default=5, metavar="N", help="best of N (default 5)")
    parser.add_argument("--seed", type=int, default=1, metavar="N", help="seed (default 1)")
    parser.add_argument(
        "--obstacles", type=int, default=500, metavar="N", help="boulders on Mars (default 500)"
    )
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    parser.add_argument(
        "--check", action="store_true", help="exit with status 1 when a goal is missed"
    )
    args = parser.parse_args(argv)
    until, repeat = (60.0, 1) if args.quick else (args.until, args.repeat)
    if not (until > 0 and repeat >= 1):
        parser.error("--until must be positive and --repeat at least 1")

    print(
        f"sim_speed: {until:g} simulated s a run, best of {repeat}; seed {args.seed}; "
        f"python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} CPUs"
    )
    results = [measure(case, until, repeat) for case in cases(args.seed, args.obstacles)]
    print()
    print("\n".join(table(results)))
    print()
    print("\n".join(layer_table(results)))
    print()
    lines, ok = ratios(results)
    print("\n".join(lines))
    still = resting(args.seed, args.obstacles, until, repeat)
    print()
    print("\n".join(resting_lines(still)))
    ok &= all(r.same_end for r in still)
    if args.json:
        payload = [asdict(r) | {"speedup": r.speedup} for r in results]
        Path(args.json).write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    return 0 if ok or not args.check else 1


if __name__ == "__main__":
    sys.exit(main())
