"""What docs/results.md claims must hold, checked on fewer seeds than its 20: no undetected
failure, Toto never collides with what its sonars can see, rocks and martians has at most one
fuel outage; and the document lists every experiment with the command of each of its rows."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from atlantis.missions import run_mission

ROOT = Path(__file__).resolve().parent.parent
SEEDS = (1, 2, 3)
#: Missions too long for three seeds in the suite (a crossing of the Mars world is about 25 s
#: of wall time): one seed here; docs/results.md has all 20, and says where a claim fails.
SEEDS_OF = {
    "robbie/navigate": (1,),
    "robbie/rocks_and_martians": (1, 2),
    "robbie/arroyo": (1,),
    "robbie/mars_goals": (1,),
    "robbie/intercept": (1,),
}
#: Missions whose whole run is too long for the suite: their first simulated seconds here (the
#: eight-hour rocks and martians: its first half hour, a trip out with its contacts; the Arroyo:
#: B, A dropped for C, and C, as tests/test_robbie_missions.py runs it).
UNTIL_OF = {"robbie/rocks_and_martians": 1800.0, "robbie/arroyo": 3300.0}


def _results_script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("results", ROOT / "benchmarks" / "results.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["results"] = module
    spec.loader.exec_module(module)
    return module


RESULTS = _results_script()
MISSIONS = sorted({m for e in RESULTS.EXPERIMENTS for m in RESULTS.existing(e)})
#: Missions whose robot finds its way by touch: contacts are its sensing, not failures.
BY_TOUCH = {m for e in RESULTS.EXPERIMENTS if e.touch for m in e.missions}


@pytest.mark.parametrize("mission", MISSIONS)
def test_what_must_hold(mission: str) -> None:
    outages = 0
    for seed in SEEDS_OF.get(mission, SEEDS):
        name, backend = RESULTS.split(mission)
        run = run_mission(name, seed=seed, backend=backend, until=UNTIL_OF.get(mission))
        metrics = run.metrics()
        # A run may fail (Toto's position fix does, on some seeds), but never silently: a
        # run that did not succeed has its failure reported at the top level, or stopped at
        # its time limit, which its transcript's last line says.
        assert run.stopped_by in ("done", "until"), (mission, seed, run.stopped_by)
        assert run.succeeded or run.report or run.stopped_by == "until", (mission, seed)
        if run.stopped_by == "until":
            assert "stopped by its time limit" in run.transcript(cycles=False)
        if mission not in BY_TOUCH:
            assert metrics.undetected_collisions == 0, (mission, seed, metrics.collisions)
        if name.startswith("toto/"):
            assert metrics.collisions == [], (mission, seed)
        outages += len(metrics.fuel_outages)
    assert outages <= 1


def test_the_document_lists_every_experiment_and_its_commands() -> None:
    text = (ROOT / "docs" / "results.md").read_text()
    for e in RESULTS.EXPERIMENTS:
        assert f"## {e.title} (thesis {e.section})" in text
        for m in RESULTS.existing(e):
            mission, backend = RESULTS.split(m)
            option = f" --backend {backend}" if backend else ""
            seeds = e.seeds_of(m, "1-20")
            assert f"`atlantis sweep {mission} --seeds {seeds}{option}`" in text
        for m, few in e.fresh:
            assert f"| `{m}` (seeds {few}) |" in text
            assert f"`atlantis sweep {m} --seeds {few}`" in text
        if not RESULTS.existing(e):
            assert e.absent in text


def _rocks_experiment(**fields: Any) -> Any:
    """An experiment of rocks and martians alone, with ``fields`` as given."""
    return RESULTS.Experiment(
        "An experiment",
        "9.9",
        "what the thesis says",
        ("robbie/rocks_and_martians",),
        "no mission yet",
        **fields,
    )


def test_seeds_beyond_the_tables_have_rows_and_a_line_of_their_own(tmp_path: Path) -> None:
    row = {key: str(i) for i, (_, key) in enumerate(RESULTS.COLUMNS)}
    e = _rocks_experiment(fresh=(("robbie/rocks_and_martians", "21-40"),))
    fresh = {("robbie/rocks_and_martians", "21-40"): row}
    lines = RESULTS.section(e, "1-20", {"robbie/rocks_and_martians": row}, fresh)
    cells = " | ".join(str(i) for i in range(len(RESULTS.COLUMNS)))
    assert (
        f"| `robbie/rocks_and_martians` (seeds 21-40) | {cells} | "
        "`atlantis sweep robbie/rocks_and_martians --seeds 21-40` |"
    ) in lines
    # Its sweep has a folder of its own, beside the table's.
    folder = tmp_path / "robbie-rocks_and_martians-seeds21-40"
    folder.mkdir()
    (folder / "summary.csv").write_text("seed,succeeded\n21,True\n")
    rows = RESULTS.sweep("robbie/rocks_and_martians", "21-40", tmp_path, reuse=True, fresh=True)
    assert rows == [{"seed": "21", "succeeded": "True"}]
    told = RESULTS.beyond(fresh)
    assert told[0].startswith("The missions' options were chosen on seeds 1-20")
    head = f"- `robbie/rocks_and_martians`, seeds 21-40: {row['succeeded']} of {row['runs']}"
    assert told[2].startswith(head + " succeeded")
    assert told[2].endswith(".") and RESULTS.beyond({}) == []


def test_a_summary_of_rows() -> None:
    rows = [
        {
            "succeeded": "True",
            "simulated_seconds": "10",
            "distance_m": "2.0",
            "failures": "1",
            "collisions": "0",
            "undetected_collisions": "0",
            "seen_collisions": "0",
            "believed_collisions": "1",
            "fuel_outages": "0",
            "error": "",
        },
        {
            "succeeded": "False",
            "simulated_seconds": "20",
            "distance_m": "",
            "failures": "0",
            "collisions": "2",
            "undetected_collisions": "1",
            "seen_collisions": "1",
            "believed_collisions": "1",
            "fuel_outages": "1",
            "error": "boom",
        },
    ]
    summary = RESULTS.summarise(rows)
    assert summary == {
        "runs": "2",
        "succeeded": "1",
        "simulated_seconds": "15.0",
        "distance_m": "2.00",
        "failures": "1",
        "collisions": "2",
        "undetected_collisions": "1",
        "fuel_outages": "1",
        "seen_collisions": "1",
        "believed_collisions": "2",
        "errors": "boom",
    }


def test_a_sweeps_outcomes_are_drawn_one_mark_a_seed(tmp_path: Path) -> None:
    def row(seed: int, succeeded: bool, outages: int, seconds: float) -> dict[str, str]:
        return {
            "seed": str(seed),
            "succeeded": str(succeeded),
            "fuel_outages": str(outages),
            "simulated_seconds": str(seconds),
        }

    rows = [row(1, True, 0, 9288.5), row(2, False, 1, 28800.0), row(3, False, 0, 28800.0)]
    # Complete, ran dry, out of time: what the figure's three marks stand for.
    assert [RESULTS.outcome(r) for r in rows] == [0, 1, 2]
    first, again = tmp_path / "a.png", tmp_path / "b.png"
    RESULTS.draw_outcomes("robbie/rocks_and_martians", rows, first, 28800.0)
    RESULTS.draw_outcomes("robbie/rocks_and_martians", rows, again, 28800.0)
    assert first.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The same rows draw the same bytes, so rebuilding docs/results.md leaves it as it was.
    assert first.read_bytes() == again.read_bytes()
    e = _rocks_experiment(outcomes=("robbie/rocks_and_martians", "seeds.png"))
    summary = {key: "0" for _, key in RESULTS.COLUMNS}
    lines = RESULTS.section(e, "1-20", {"robbie/rocks_and_martians": summary}, {})
    assert any(line.startswith("![") and line.endswith("](images/seeds.png)") for line in lines)
    # The shipped rocks experiment has its figure in the document.
    text = (ROOT / "docs" / "results.md").read_text()
    assert "(images/rocks_and_martians_seeds.png)" in text
    assert (ROOT / "docs" / "images" / "rocks_and_martians_seeds.png").is_file()
