#!/usr/bin/env python3
"""Rebuild ``docs/results.md``: every experiment of the thesis, what the thesis reports beside
what our missions do over 20 seeds, each table with the ``atlantis sweep`` command that made it.

Each experiment's missions are swept with ``atlantis sweep`` (here run as
``python -m atlantis.cli_mission sweep``, the same command); the tables hold only figures that
are the same for the same seeds (no wall-clock time), so rebuilding gives the same file. An
experiment whose mission is not built yet says so. The missions whose claims are about a
sweep are swept again on seeds beyond the table's (``Experiment.fresh``), since their options
were chosen on seeds 1-20. Rocks and martians, swept on 100 seeds, also gets a figure of every
seed's outcome (``docs/images/rocks_and_martians_seeds.png``), drawn from the same rows.

    python benchmarks/results.py [--seeds 1-20] [--out runs/results] [--check]

``--check`` rebuilds into memory and exits 1 when docs/results.md differs.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from atlantis.missions import Mission
from atlantis.resources import data_root

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "results.md"
IMAGES = DOC.parent / "images"


@dataclass(frozen=True)
class Experiment:
    """A thesis experiment: where it is, what the thesis reports, the missions that stand for
    it (``robot/name``, with `` --backend simulator`` for a run on the other back end than its
    file's), what is said when none of them is shipped yet (``absent``), and what is still
    missing when they are (``gap``)."""

    title: str
    section: str
    thesis: str
    missions: tuple[str, ...]
    absent: str
    gap: str = ""
    #: The robot finds its way by touch (bump sensors, under ALFA alone): its contacts are
    #: sensing, not failures, so "undetected collisions" does not apply to it.
    touch: bool = False
    #: Missions swept on fewer seeds than ``--seeds`` (an eight-hour mission takes minutes of
    #: wall time a seed), as (mission, seeds) pairs, and why: the table says so.
    seeds: tuple[tuple[str, str], ...] = ()
    seeds_why: str = ""
    #: Missions swept again on seeds beyond the table's, as (mission, seeds) pairs, each a row
    #: of its own: the missions' options were chosen on seeds 1-20, and these rows say whether
    #: what holds there holds on seeds nothing was chosen on.
    fresh: tuple[tuple[str, str], ...] = ()
    #: A figure of every seed's outcome, the table's and the fresh ones, for this mission: the
    #: file under docs/images it is drawn to (none: no figure).
    outcomes: tuple[str, str] = ("", "")
    #: A map of where this mission's collisions were, the table's seeds and the fresh ones,
    #: each marked by how near a circle vision had fitted before it: the file under
    #: docs/images it is drawn to (none: no map).
    touches: tuple[str, str] = ("", "")

    def seeds_of(self, mission: str, default: str) -> str:
        """The seeds ``mission``'s sweep uses."""
        return dict(self.seeds).get(mission, default)


EXPERIMENTS = (
    Experiment(
        "Tooth: object collecting",
        "5.1",
        "collects every toy and drops it by the beacon in about 11 minutes, ALFA alone, with "
        "one dead photocell",
        ("tooth/collect_toys",),
        "no mission yet: Tooth has a robot and a world (tooth_course); `atlantis sim run` "
        "drives it under ALFA alone",
        touch=True,
    ),
    Experiment(
        "Toto, Experiment 1: office to office",
        "5.2.6",
        "30 m through a cluttered office and the hall; 4 runs, 2 complete, never a collision, "
        "every failure detected",
        ("toto/office_to_office", "toto/go_forward", "toto/follow_wall"),
        "no mission yet",
    ),
    Experiment(
        "Toto, Experiment 2: door map matching",
        "5.2.7",
        "finds the target door whatever doors are open or closed, by matching its own map of "
        "doors to an a priori map; recovers from the opposing door jamb",
        ("toto/door_map", "toto/door_jamb", "toto/door_jamb --backend simulator"),
        "no mission yet",
    ),
    Experiment(
        "Toto, Experiment 3: position fixing",
        "5.2.8",
        "compass off by up to 40 degrees; two wall alignments; the final position is "
        "reproducible within a few centimetres",
        ("toto/position_fix",),
        "no mission yet (Toto's programs have no wall-alignment module)",
    ),
    Experiment(
        "Robbie, Experiment 1: the Arroyo, three goals",
        "5.4.1",
        "replans on the fly when a goal turns out to be blocked",
        ("robbie/arroyo",),
        "no mission yet",
        "all three goals before the reserve at 8,100 s on every seed: over seeds 1-20 "
        "4 reach all three goals: seed 1 tells the story (B, A dropped for C, C, A reported "
        "blocked once and chosen again, A at 7,079.5 s), and seeds 12, 14 and 20 do too; the "
        "other 16 reach B, and C but for seeds 8 and 16, which report C blocked, and then "
        "report A blocked again and again until the reserve halts the robot at "
        "8,100 s, where the leg fails with out-of-fuel, reported once, and the run ends with "
        "the reserve still in the tank, so the table counts no fuel outage (1 of 20 reached "
        "all three before a commitment, the way on after a checked back-up or away from a "
        "touch behind, was given up where a believed boulder lies within 1 m of it, "
        "`commit_reach`; the "
        "ways to A through gaps in the gully fit Robbie on paper, not with its turning radius, "
        "and the progress watch measures the straight distance while the way goes round; "
        "before the recovery was kept out after out-of-fuel, the failure came again every "
        "2.5 s until the tank ran dry, 60,274 failures in all; the thesis's own run ended"
        " short of A, its time up); 10 of 44 collisions near a fitted circle (4 inside one), "
        "9 counted in the robot's own frame, all reported (34 of 67 before `commit_reach`)",
    ),
    Experiment(
        "Simulated Robbie, Experiment 2: complex navigation",
        "5.4.2",
        "three goals in a 50 x 40 m cluttered world; abandons a blocked goal for another; "
        "backs up out of tight spots",
        ("robbie/mars_goals", "robbie/navigate", "robbie/look_and_plan"),
        "no mission yet",
        "never touching a boulder vision had seen: on `navigate` 23 of 59 collisions over seeds"
        " 1-20 are within 0.5 m of a circle vision had fitted (15 inside one; 26 in the robot's "
        "own frame), though all 20 seeds arrive within 5,400 s (on seeds 21-40, which no "
        "option was chosen on, all 20 too, and 23 of 52 near, 9 inside one); `mars_goals`: "
        "20 of 20 reach "
        "all three goals within 7,200 s, and 45 of its 95 collisions are near a fitted circle "
        "(5 inside one; 46 in the robot's own frame), since its navigator also tries skid "
        "turns that start forwards where the thesis's is not clear (`forward_shuffles`; "
        "without them 17 of 20, seeds 5 and 15 reporting A blocked and seed 10 B, and 48 of 97 "
        "near; on seeds 21-40, 17 of 20 against 16: seeds 21, 22 and 25 run out of the "
        "7,200 s, and 45 of 100 collisions are near, 17 inside one); before the simulator's "
        "martians kept to "
        "their own speeds (014b8e8) those were 14 of 33 on `navigate` and 41 of 87 on "
        "`mars_goals`, whose vision now keeps a martian's points out of its boulders (a78971b;"
        " 61 of 115 without)",
        fresh=(("robbie/navigate", "21-40"), ("robbie/mars_goals", "21-40")),
    ),
    Experiment(
        "Simulated Robbie, Experiment 3: rocks and martians",
        "5.4.3",
        "20+ runs, 30+ hours, 30+ km: orders filled, fuel kept, martians photographed; one "
        "fuel outage in over twenty hours",
        ("robbie/rocks_and_martians", "robbie/intercept", "robbie/plan_rocks"),
        "no mission yet",
        "the claim over 20 seeds: 19 of 20 complete their orders and one runs dry (at most "
        "one outage in 20 is the claim): seed 6 runs dry at 14,408 s on its way home with the "
        "green rocks; on seeds none of the options was chosen on, 21-40: 18 of 20 complete, "
        "seed 30 runs dry at 20,258 s on its way home with the green rocks and seed 34 waits "
        "in the home base, the green order left, when the eight hours are up; 41-60: 20 of 20;"
        " 61-80: 18 of 20, seed 66 is on its way home with the green rocks when the eight hours"
        " are up, seed 71 runs dry on its way home with them; 81-100: 19 of 20, seed 89 runs "
        "dry on its way home after reporting the green quarry blocked; over the 100 seeds 94 "
        "complete and 4 run dry; these are the figures since"
        " a commitment (the way on after a checked back-up or shuffle, or away from a touch "
        "behind, followed unchecked) is given up where a believed boulder lies within 1 m of "
        "the way on (`commit_reach`: 22 of the 40 collisions near a fitted circle on seeds 1-20"
        " had been made committed; without it 17 of 20 with one outage, and 93 of 100 with 5),"
        " since the navigator also tries skid turns that start"
        " forwards where the thesis's is not clear (`forward_shuffles`: seeds 7, 54, 66 and 72"
        " had stood for 4,000 to 6,700 s on their way home where nothing the tactical planner "
        "tried was clear; without them 17 of 20 with two outages, and 89 of 100 with 7), since"
        " the simulator's martians keep to their own speeds (014b8e8: before, their speeds "
        "walked away, to 0.7 m/s on seed 7, and the options had been chosen on those runs: 19 "
        "of 20 with no outage, 89 of 100 with 9) and since vision keeps a martian's points out "
        "of its boulders (a78971b); the robot still touches boulders it had seen: 30 of 76 "
        "collisions on seeds 1-20 are within 0.5 m of a circle vision had fitted (15 inside "
        "one), 32 in the robot's own frame, where vision placed the circles (5 inside one); "
        "the default seed completes at 15,350.5 s with 2 collisions, one near a fitted circle"
        " (its first trip to the green quarry is reported blocked, and it goes home first);"
        " `intercept`: 19 of 20 photograph their martian (seed 17 "
        "chases it for the hour, with 12 collisions); orders arriving during the run are "
        "built ([[order]] tables, tested with one more order at 300 s), the shipped mission "
        "gives the appendix's orders at the start",
        fresh=tuple(
            ("robbie/rocks_and_martians", few) for few in ("21-40", "41-60", "61-80", "81-100")
        ),
        outcomes=("robbie/rocks_and_martians", "rocks_and_martians_seeds.png"),
        touches=("robbie/rocks_and_martians", "rocks_and_martians_touches.png"),
    ),
    Experiment(
        "Simulated Robbie, Experiment 4: corridors",
        "5.4.4",
        "remembering corridors makes return trips prefer known routes",
        ("robbie/corridors", "robbie/corridors_without_memory"),
        "no mission yet",
        "the claim over 20 seeds: each pair of runs is the same up to the rock; with the "
        "corridor memory the way home from it takes the southern passage on 19 of 20 seeds "
        "(1,317-1,542.5 s, 44-51 m), and seed 16 goes round the north (2,151 s, 71 m); without "
        "it the way home goes round the north on 19 (1,556-3,726.5 s, 52-122 m) and seed 5 "
        "comes back south (2,302 s, 75 m): on seed 16 the memory does not help; with the memory"
        " 7 collisions in 20 runs (4 within 0.5 m of a circle vision had fitted, none inside "
        "one; 4 in the robot's own frame), without it 11 (8 near, 2 inside; 7 in the robot's "
        "frame), all reported; the way home's time and length "
        "are from the second leg's start to the home base, its side where the true path crosses"
        " the obstacle's meridian; on seeds 21-40, which no option was chosen on, the way home "
        "takes the southern passage on 18 with the memory (seeds 35 and 36 go round the north)"
        " and on 1 without it (seed 30)",
        fresh=(("robbie/corridors", "21-40"), ("robbie/corridors_without_memory", "21-40")),
    ),
)


def shipped(entry: str) -> bool:
    """Whether the mission of an entry ships (``robots/<robot>/missions/<name>.toml``)."""
    robot, _, name = split(entry)[0].partition("/")
    return (data_root() / "robots" / robot / "missions" / f"{name}.toml").is_file()


def existing(e: Experiment) -> list[str]:
    """The entries of an experiment whose missions ship."""
    return [m for m in e.missions if shipped(m)]


def describe(entry: str) -> str:
    """The first sentence of the mission file's opening comment: what the mission does."""
    robot, _, name = split(entry)[0].partition("/")
    text = (data_root() / "robots" / robot / "missions" / f"{name}.toml").read_text()
    words: list[str] = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        words += line.lstrip("#").split()
    prose = " ".join(words)
    sentence = re.split(r"(?<=[.])\s", prose, maxsplit=1)[0] if prose else "(no description)"
    return sentence.rstrip(".")


COLUMNS = (
    ("runs", "runs"),
    ("succeeded", "succeeded"),
    ("mean simulated s", "simulated_seconds"),
    ("mean distance m", "distance_m"),
    ("failures", "failures"),
    ("collisions", "collisions"),
    ("undetected collisions", "undetected_collisions"),
    ("near a seen boulder", "seen_collisions"),
    ("near one, robot's frame", "believed_collisions"),
    ("fuel outages", "fuel_outages"),
)


def split(entry: str) -> tuple[str, str | None]:
    """``"toto/door_jamb --backend simulator"``: the mission and the back end it is run on."""
    mission, _, rest = entry.partition(" --backend ")
    return mission, rest or None


def sweep_folder(entry: str, seeds: str, out: Path, fresh: bool = False) -> Path:
    """Where ``sweep`` puts a mission's sweep: a ``fresh`` one (seeds beyond the table's) in
    a folder of its own."""
    mission, backend = split(entry)
    folder = out / (mission.replace("/", "-") + (f"-{backend}" if backend else ""))
    return folder.with_name(f"{folder.name}-seeds{seeds}") if fresh else folder


def sweep(
    entry: str, seeds: str, out: Path, reuse: bool = False, fresh: bool = False
) -> list[dict[str, str]]:
    """``atlantis sweep MISSION --seeds SEEDS [--backend B]`` into ``out``; the rows of its
    summary.csv. A ``fresh`` sweep (seeds beyond the table's) has a folder of its own."""
    mission, backend = split(entry)
    folder = sweep_folder(entry, seeds, out, fresh)
    command = [sys.executable, "-m", "atlantis.cli_mission", "sweep", mission]
    command += ["--seeds", seeds, "--out", str(folder), "--no-plot", "-q"]
    if backend:
        command += ["--backend", backend]
    if reuse and (folder / "summary.csv").is_file():
        with (folder / "summary.csv").open() as stream:
            return list(csv.DictReader(stream))
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
    with (folder / "summary.csv").open() as stream:
        return list(csv.DictReader(stream))


def summarise(rows: list[dict[str, str]]) -> dict[str, str]:
    """The figures of a table row from a sweep's rows."""
    n = len(rows)
    distances = [float(r["distance_m"]) for r in rows if r["distance_m"]]
    out = {
        "runs": str(n),
        "succeeded": str(sum(r["succeeded"] == "True" for r in rows)),
        "simulated_seconds": f"{sum(float(r['simulated_seconds']) for r in rows) / n:.1f}",
        "distance_m": f"{sum(distances) / len(distances):.2f}" if distances else "-",
    }
    keys = ("failures", "collisions", "undetected_collisions", "fuel_outages")
    for key in (*keys, "seen_collisions", "believed_collisions"):
        out[key] = str(sum(int(r[key]) for r in rows))
    errors = sorted({r["error"] for r in rows if r["error"]})
    if errors:
        out["errors"] = "; ".join(errors)
    return out


Fresh = dict[tuple[str, str], dict[str, str]]


def claims(seeds: str, results: dict[str, dict[str, str]], fresh: Fresh) -> list[str]:
    """How the claims fare over every seed of the tables (the test checks only a few), and on
    the seeds beyond them."""
    touch = {m for e in EXPERIMENTS if e.touch for m in e.missions}

    def where(key: str, missions: list[str]) -> str:
        found = [f"`{m}` {results[m][key]}" for m in missions if int(results[m][key]) > 0]
        return ", ".join(found) if found else "none"

    deciding = [m for m in results if m not in touch]
    toto = [m for m in results if m.startswith("toto/")]
    return [
        f"Over seeds {seeds} (the claims above, where they do not hold yet):",
        "",
        "- collisions no layer reported a failure for: "
        f"{where('undetected_collisions', deciding)};",
        f"- Toto's collisions: {where('collisions', toto)};",
        "- collisions within 0.5 m of a boulder vision had reported before them, or inside "
        "one (no collision with a boulder the robot had seen), in the world's frame: "
        f"{where('seen_collisions', list(results))}; in the robot's own (the contact placed "
        "where the odometry puts the robot, as vision placed the boulders): "
        f"{where('believed_collisions', list(results))};",
        f"- fuel outages: {where('fuel_outages', list(results))}.",
        "",
        *beyond(fresh),
    ]


def beyond(fresh: Fresh) -> list[str]:
    """The lines on the seeds beyond the tables' (none when no mission is swept on more)."""
    if not fresh:
        return []
    rows = [
        f"- `{m}`, seeds {few}: {r['succeeded']} of {r['runs']} succeeded, "
        f"{r['fuel_outages']} fuel outage{'' if r['fuel_outages'] == '1' else 's'}, "
        f"{r['collisions']} collisions "
        f"({r['seen_collisions']} near a seen boulder, {r['believed_collisions']} in the "
        "robot's frame);"
        for (m, few), r in fresh.items()
    ]
    rows[-1] = rows[-1].rstrip(";") + "."
    return [
        "The missions' options were chosen on seeds 1-20; on seeds none of them was chosen on:",
        "",
        *rows,
        "",
    ]


def render(seeds: str, results: dict[str, dict[str, str]], fresh: Fresh | None = None) -> str:
    """The text of docs/results.md."""
    lines = [
        "# Results: the thesis's experiments, and ours",
        "",
        "For every experiment of Chapter 5, what the thesis reports beside what our missions do "
        f"over seeds {seeds}, with the command that made each row. Rebuilt by "
        "`python benchmarks/results.py` (which runs those commands); every figure here is the "
        "same for the same seeds, so rebuilding gives the same file. Wall-clock speed is not "
        "shown: `python benchmarks/missions.py` measures it.",
        "",
        "What must hold, and is checked on fewer seeds by `tests/test_mission_results.py`: no "
        "undetected failure (every collision is followed by a failure some layer reports); Toto "
        "never collides with an obstacle its sonars can see; rocks and martians has at most one "
        "fuel outage in 20 runs. Where an experiment's mission is not built yet, its table says "
        "so.",
        "",
        *claims(seeds, results, fresh or {}),
    ]
    for e in EXPERIMENTS:
        lines += section(e, seeds, results, fresh or {})
    return "\n".join(lines).rstrip() + "\n"


def table_row(shown: str, summary: dict[str, str], command: str) -> str:
    """One row of an experiment's table: what was swept, its summary's columns, the command."""
    cells = " | ".join(summary[k] for _, k in COLUMNS)
    return f"| {shown} | {cells} | {command} |"


def section(
    e: Experiment, seeds: str, results: dict[str, dict[str, str]], fresh: Fresh
) -> list[str]:
    """The lines of one experiment's section of docs/results.md."""
    lines = [f"## {e.title} (thesis {e.section})", "", f"**Thesis:** {e.thesis}.", ""]
    entries = existing(e)
    if not entries:
        return [*lines, f"**Ours:** {e.absent}.", ""]
    lines.append("**Ours:**")
    lines.append("")
    for m in dict.fromkeys(split(m)[0] for m in entries):
        lines.append(f"- `{m}`: {describe(m)}.")
    if e.gap:
        lines.append(f"- What does not hold yet: {e.gap}.")
    if e.touch:
        lines.append(
            "- Tooth finds walls, toys and obstacles by touch (its five bump sensors) "
            "under ALFA alone: its contacts are sensing, not failures, and no layer above "
            'ALFA reports them, so the collision columns count touches and "undetected" '
            "does not apply."
        )
    lines.append("")
    lines.append("| mission | " + " | ".join(h for h, _ in COLUMNS) + " | command |")
    lines.append("|---" * (len(COLUMNS) + 2) + "|")
    for m in entries:
        r = results[m]
        mission, backend = split(m)
        shown = f"`{mission}`" + (f" ({backend})" if backend else "")
        option = f" --backend {backend}" if backend else ""
        command = f"`atlantis sweep {mission} --seeds {e.seeds_of(m, seeds)}{option}`"
        lines.append(table_row(shown, r, command))
    for m, few in e.fresh:
        if (m, few) in fresh:
            command = f"`atlantis sweep {m} --seeds {few}`"
            lines.append(table_row(f"`{m}` (seeds {few})", fresh[m, few], command))
    errors = [f"`{m}`: {results[m]['errors']}" for m in entries if "errors" in results[m]]
    lines += ["", *(f"Errors: {x}" for x in errors), ""] if errors else [""]
    for m, few in e.seeds:
        if m in entries:
            lines += [f"`{m}` on seeds {few} only: {e.seeds_why}.", ""]
    mission, image = e.outcomes
    if image and mission in entries:
        alt = f"Every seed of {mission}: when it ended, and how"
        lines += [f"![{alt}](images/{image})", ""]
    mission, image = e.touches
    if image and mission in entries:
        alt = f"Where the collisions of {mission} were, and how near a circle vision had fitted"
        lines += [f"![{alt}](images/{image})", ""]
    return lines


#: How a run ended, as the outcome figure marks it: (label, colour, marker).
OUTCOMES = (
    ("orders complete", "tab:green", "o"),
    ("ran dry", "tab:red", "x"),
    ("out of time", "tab:orange", "s"),
)


def outcome(row: dict[str, str]) -> int:
    """Which of OUTCOMES a sweep's row is."""
    if row["succeeded"] == "True":
        return 0
    return 1 if int(row["fuel_outages"]) > 0 else 2


def draw_outcomes(
    mission: str, rows: list[dict[str, str]], path: Path, until: float | None
) -> None:
    """Every seed's simulated hours, marked by how the run ended (a picture of what the
    sweep rows count): over 100 seeds a table of 100 rows says less. ``until`` is the
    mission's time limit (s), drawn as a line; None: it has none."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for k, (label, colour, marker) in enumerate(OUTCOMES):
        mine = [r for r in rows if outcome(r) == k]
        if mine:
            ax.scatter(
                [int(r["seed"]) for r in mine],
                [float(r["simulated_seconds"]) / 3600.0 for r in mine],
                c=colour,
                marker=marker,
                s=22,
                label=f"{label} ({len(mine)})",
            )
    top = max(float(r["simulated_seconds"]) for r in rows) / 3600.0
    if until is not None:
        limit = until / 3600.0
        top = max(top, limit)
        ax.axhline(limit, color="0.6", lw=0.8, ls="--")
        ax.text(
            0.01,
            limit * 0.985,
            "the mission's time limit",
            fontsize=7,
            color="0.4",
            va="top",
            transform=ax.get_yaxis_transform(),
        )
    ax.set_xlabel("seed")
    ax.set_ylabel("simulated hours")
    ax.set_ylim(0.0, top * 1.08)
    ax.set_title(f"{mission}, seeds {rows[0]['seed']}-{rows[-1]['seed']}", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    # No software tag: the same sweeps draw the same bytes.
    fig.savefig(path, dpi=90, metadata={"Software": None})


#: How the touches map marks a collision, by how far outside the nearest circle vision had
#: fitted before it the contact was (metrics.json's ``outside_seen``): (label, colour, marker).
TOUCHES = (
    ("inside a circle vision had fitted", "tab:red", "x"),
    ("within 0.5 m of one", "tab:orange", "o"),
    ("further, or none fitted", "0.35", "."),
)


def touch_kind(collision: dict[str, float | None]) -> int:
    """Which of TOUCHES a collision of a run's metrics.json is."""
    outside = collision.get("outside_seen")
    if outside is None or outside > 0.5:
        return 2
    return 0 if outside < 0.0 else 1


def draw_touches(mission: str, folders: list[Path], path: Path, seeds: str) -> None:
    """Every collision of the runs in ``folders`` on the mission's world, marked by how near a
    circle vision had fitted it was: a table counts them, the map shows where they gather (the
    pockets the runs are wedged in)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from atlantis.missions.names import world_file
    from atlantis.sim.plot import plot_world

    spec = Mission.from_file(mission)
    world = spec.spec.mission.world
    if world is None:
        raise SystemExit(f"{mission} runs on no world: its collisions have no map to go on")
    fig = Figure(figsize=(10.0, 6.4))
    FigureCanvasAgg(fig)
    ax = plot_world(world_file(world, spec.base), fig.add_subplot())
    world_legend = ax.get_legend()
    points: list[list[tuple[float, float]]] = [[] for _ in TOUCHES]
    for folder in folders:
        metrics = json.loads((folder / "metrics.json").read_text())
        for c in metrics["collisions"]:
            points[touch_kind(c)].append((float(c["x"]), float(c["y"])))
    handles = []
    for (label, colour, marker), mine in zip(TOUCHES, points, strict=True):
        xs, ys = [p[0] for p in mine], [p[1] for p in mine]
        handles.append(
            ax.scatter(xs, ys, c=colour, marker=marker, s=16, label=f"{label} ({len(mine)})")
        )
    ax.legend(
        handles=handles,
        loc="lower left",
        bbox_to_anchor=(1.01, 0.0),
        fontsize="small",
        frameon=False,
        title="collisions",
    )
    if world_legend is not None:
        ax.add_artist(world_legend)
    ax.set_title(f"{mission}, seeds {seeds}: where the collisions were", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    # No software tag: the same sweeps draw the same bytes.
    fig.savefig(path, dpi=90, metadata={"Software": None})


def main() -> int:
    """Sweep every experiment's missions and write (or ``--check``) docs/results.md."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-20", help="the seeds of every sweep (default 1-20)")
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "results", help="sweep folders")
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/results.md differs")
    ap.add_argument(
        "--reuse", action="store_true", help="use the summaries already in --out (text changes)"
    )
    args = ap.parse_args()
    seeds_of = {m: e.seeds_of(m, args.seeds) for e in EXPERIMENTS for m in existing(e)}
    rows = {m: sweep(m, seeds_of[m], args.out, args.reuse) for m in sorted(seeds_of)}
    results = {m: summarise(r) for m, r in rows.items()}
    fresh_rows = {
        (m, few): sweep(m, few, args.out, args.reuse, fresh=True)
        for e in EXPERIMENTS
        for m, few in e.fresh
        if m in existing(e)
    }
    fresh = {key: summarise(r) for key, r in fresh_rows.items()}
    text = render(args.seeds, results, fresh)
    if args.check:
        same = DOC.exists() and DOC.read_text() == text
        print("docs/results.md is up to date" if same else "docs/results.md differs")
        return 0 if same else 1
    DOC.write_text(text)
    print(f"wrote {DOC}")
    for e in EXPERIMENTS:
        mission, image = e.outcomes
        if image and mission in rows:
            every = [
                *rows[mission],
                *(r for m, few in e.fresh if m == mission for r in fresh_rows[m, few]),
            ]
            every.sort(key=lambda r: int(r["seed"]))
            until = Mission.from_file(mission).spec.mission.until
            draw_outcomes(mission, every, IMAGES / image, until)
            print(f"wrote {IMAGES / image}")
        mission, image = e.touches
        if image and mission in rows:
            table = seeds_of[mission]
            sets = [(table, False), *((few, True) for m, few in e.fresh if m == mission)]
            runs = [
                (int(r["seed"]), sweep_folder(mission, few, args.out, fresh) / f"seed{r['seed']}")
                for few, fresh in sets
                for r in (fresh_rows[mission, few] if fresh else rows[mission])
            ]
            # Titled by the seeds the rows hold, as the outcome figure is.
            numbers = [n for n, _ in runs]
            shown = f"{min(numbers)}-{max(numbers)}"
            draw_touches(mission, [f for _, f in runs], IMAGES / image, shown)
            print(f"wrote {IMAGES / image}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
