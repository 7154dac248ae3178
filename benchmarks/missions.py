#!/usr/bin/env python3
"""How fast do the shipped missions run with every layer on, and where does the wall time go?

For each shipped mission (``robots/*/missions/*.toml``): simulated seconds per wall second of
the whole run (the sequencer's cycles, the ALFA back end's primitives, the deliberative
processes, the simulator), the wall seconds by layer (timers around each layer's calls:
``atlantis.missions.timing``), and, for a mission on the simulator, the same simulated time run
again in the same run of this script by the simulator alone (the same world, robot, program,
seed and start, advanced cycle by cycle with no sequencer), so the ratio shows what the layers
above cost. The best of ``--repeat`` runs is kept. ``--json`` prints the figures as JSON.

``--profile`` runs each mission once more under cProfile and prints its own (not cumulative)
time by area: the simulator (``Simulation.advance``: physics, sensors and the ALFA cycles),
the fact base (the Rust ``FactBase``'s methods), the sequencer, vision, navigation, the
planners (clingo and the task and corridor planners' Python), the situation process, the
deliberative layer and the missions layer. The wall seconds of each process are printed too
(the ``deliberative`` column holds the navigator's as well as the situation's). ``--until``
cuts every run short; ``--seed`` runs every mission under another seed than its file's (a long
seed of rocks and martians).

    python benchmarks/missions.py [--repeat 3] [--only look_and_plan] [--json]
    python benchmarks/missions.py --only rocks_and_martians --repeat 1 --profile
    python benchmarks/missions.py --only rocks_and_martians --repeat 1 --seed 4
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from atlantis.errors import AtlantisError
from atlantis.missions import Mission, start_run
from atlantis.missions.names import shipped_missions

#: The layers the figures name, in the order printed; "sequencer" is its own time, without
#: the calls it makes into the control layer and the processes (timed apart).
LAYERS = ("simulator", "sequencer", "control", "vision", "planners", "deliberative")

#: ``--quick``'s missions: one short mission of Toto's and one of Robbie's.
QUICK = ("toto/follow_wall", "robbie/look_and_plan")


def _own_seconds(times: dict[str, Any]) -> dict[str, float]:
    seconds = {k: float(v["seconds"]) for k, v in times.items()}
    nested = sum(seconds.get(k, 0.0) for k in ("control", "vision", "planners", "deliberative"))
    seconds["sequencer"] = max(seconds.get("sequencer", 0.0) - nested, 0.0)
    return seconds


def _mission(name: str, seed: int | None) -> Mission:
    mission = Mission.from_file(name)
    return mission if seed is None else mission.with_seed(seed)


def measure_mission(
    name: str, until: float | None = None, seed: int | None = None
) -> dict[str, Any]:
    """One run of a shipped mission, timed by layer; and the simulator alone over its time."""
    mission = _mission(name, seed)
    began = time.perf_counter()
    run = start_run(mission, until=until)
    setup = time.perf_counter() - began
    cpu_began = time.process_time()
    run.run()
    cpu = time.process_time() - cpu_began
    wall = run.wall_seconds
    simulated = float(run.sequencer.now)
    figures: dict[str, Any] = {
        "mission": name,
        "seed": mission.spec.mission.seed,
        "stopped_by": run.stopped_by,
        "simulated_seconds": simulated,
        "cycles": run.cycles,
        "setup_seconds": round(setup, 4),
        "wall_seconds": round(wall, 4),
        "speed": round(simulated / wall, 1) if wall > 0 else None,
        # On a shared machine the wall time grows with the load; the CPU time much less.
        "cpu_seconds": round(cpu, 4),
        "cpu_speed": round(simulated / cpu, 1) if cpu > 0 else None,
        "layer_seconds": {k: round(v, 4) for k, v in _own_seconds(run.times.as_json()).items()},
        "process_seconds": {k: round(v, 4) for k, v in sorted(run.times.processes.items())},
    }
    if run.assembly.simulation is not None:
        alone = _simulator_alone(mission, run.cycles)
        figures["simulator_alone_speed"] = round(simulated / alone, 1) if alone > 0 else None
        figures["ratio_to_simulator_alone"] = round(alone / wall, 3) if wall > 0 else None
    return figures


def _simulator_alone(mission: Mission, cycles: int) -> float:
    """Wall seconds for the simulator alone over ``cycles`` cycles of the mission's period."""
    from atlantis.missions.build import assemble

    bare = assemble(mission)  # the same simulator, built the same way; its sequencer unused
    simulation = bare.simulation
    period = mission.spec.mission.cycle
    began = time.perf_counter()
    t = bare.first_cycle
    for _ in range(cycles):
        simulation.advance(until=t)
        t += period
    spent = time.perf_counter() - began
    bare.close()
    return spent


#: Profile areas: (area, test on a cProfile entry's file name and function name), first match.
AREAS: tuple[tuple[str, Any], ...] = (
    ("simulator", lambda f, n: "atlantis.sim.Simulation" in n),
    ("fact base", lambda f, n: "atlantis.facts.FactBase" in n or "/atlantis/facts" in f),
    ("vision", lambda f, n: "deliberative/vision" in f or "vision_" in n),
    ("navigation", lambda f, n: "/atlantis/navigation/" in f or "fcl" in f or "nat_" in n),
    (
        "planners",
        lambda f, n: (
            "clingo" in f
            or "clingo" in n
            or any(
                k in f
                for k in ("task_", "trip_", "asp.py", "planner_processes", "corridor", "plan_")
            )
        ),
    ),
    ("situation", lambda f, n: "deliberative/situation" in f),
    ("deliberative layer", lambda f, n: "/atlantis/deliberative/" in f),
    ("sequencer", lambda f, n: "/atlantis/sequencer/" in f or "/atlantis/sexp" in f),
    ("missions layer", lambda f, n: "/atlantis/missions/" in f),
)


def profile_mission(
    name: str, until: float | None = None, seed: int | None = None
) -> dict[str, float]:
    """Own wall seconds by area of one profiled run (cProfile's overhead included)."""
    import cProfile
    import pstats

    mission = _mission(name, seed)
    run = start_run(mission, until=until)
    profiler = cProfile.Profile()
    profiler.enable()
    run.run()
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    areas: dict[str, float] = {}
    for (filename, _line, function), (_cc, _nc, own, _cum, _callers) in stats.items():
        area = next((a for a, test in AREAS if test(filename, function)), "other")
        areas[area] = areas.get(area, 0.0) + own
    areas["simulated seconds"] = float(run.sequencer.now)
    return areas


def main() -> None:
    """Measure every shipped mission (or ``--only`` some) and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs a mission; the fastest is kept")
    ap.add_argument("--only", nargs="*", help="mission names (ROBOT/NAME or NAME)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    ap.add_argument(
        "--quick", action="store_true", help=f"one run each of {', '.join(QUICK)} (a smoke test)"
    )
    ap.add_argument("--until", type=float, help="simulated seconds at most, each run")
    ap.add_argument("--profile", action="store_true", help="own time by area, under cProfile")
    ap.add_argument("--seed", type=int, help="run under this seed, not the mission file's")
    args = ap.parse_args()
    names = shipped_missions()
    if args.quick:
        args.repeat, args.only = 1, args.only or list(QUICK)
    if args.only:
        names = [n for n in names if n in args.only or n.split("/")[1] in args.only]
    results = []
    for name in names:
        try:
            runs = [
                measure_mission(name, args.until, args.seed) for _ in range(max(args.repeat, 1))
            ]
        except AtlantisError as err:
            print(f"{name}: cannot be run: {err}", file=sys.stderr)
            continue
        best = min(runs, key=lambda r: r["wall_seconds"])
        if args.profile:
            best["profile_seconds"] = {
                k: round(v, 3) for k, v in profile_mission(name, args.until, args.seed).items()
            }
        results.append(best)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    header = (
        f"{'mission':24} {'seed':>4} {'sim s':>7} {'wall s':>7} {'x real':>8} {'x CPU':>8} "
        f"{'sim alone':>10} {'ratio':>6}"
    )
    print(header + "".join(f" {k[:9]:>9}" for k in LAYERS))
    for r in results:
        alone = r.get("simulator_alone_speed")
        ratio = r.get("ratio_to_simulator_alone")
        line = (
            f"{r['mission']:24} {r['seed']:4} {r['simulated_seconds']:7.1f} "
            f"{r['wall_seconds']:7.3f} "
            f"{r['speed'] or 0:8.0f} {r['cpu_speed'] or 0:8.0f} "
            f"{alone if alone is not None else '-':>10} "
            f"{ratio if ratio is not None else '-':>6}"
        )
        print(line + "".join(f" {r['layer_seconds'].get(k, 0.0):9.4f}" for k in LAYERS))
    print(
        "(x CPU: simulated seconds per CPU second of the run; layer columns: wall seconds; "
        "'sequencer' excludes the calls it makes into the others)"
    )
    for r in results:
        spent = sorted(r.get("process_seconds", {}).items(), key=lambda kv: -kv[1])
        if spent:
            said = ", ".join(f"{name} {seconds:.2f}" for name, seconds in spent)
            print(f"{r['mission']}: wall seconds by process: {said}")
    for r in results:
        areas = r.get("profile_seconds")
        if not areas:
            continue
        total = sum(v for k, v in areas.items() if k != "simulated seconds")
        print(f"\n{r['mission']} under cProfile: {total:.2f} s own time in all")
        for area, spent in sorted(areas.items(), key=lambda kv: -kv[1]):
            if area != "simulated seconds":
                print(f"  {area:20} {spent:8.2f} s  {100 * spent / total:5.1f} %")


if __name__ == "__main__":
    main()
