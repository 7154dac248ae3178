"""Start-up cost (issue 17): reading a world file for a replay must not import matplotlib, and a
Toto mission, which has no camera, planner or vision process, loads none of them nor clingo."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def test_reading_a_world_table_leaves_matplotlib_unimported() -> None:
    code = (
        "import sys\n"
        "from atlantis.sim.plot import load_world_table\n"
        "table = load_world_table('[world]\\nname = \"w\"\\nbounds = [0.0, 0.0, 1.0, 1.0]\\n')\n"
        "assert table['world']['name'] == 'w'\n"
        "print('matplotlib' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "False"


# What a Toto mission must not load: it has no camera, no planner and no vision process.
NOT_ON_A_TOTO_MISSION = (
    "clingo",
    "atlantis.deliberative.vision",
    "atlantis.deliberative.corridors",
    "atlantis.deliberative.corridor_planner",
    "atlantis.deliberative.clingo_process",
    "atlantis.deliberative.asp",
    "atlantis.navigation",
)


def test_a_toto_mission_run_imports_no_vision_planner_or_clingo(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from atlantis.cli import main\n"
        f"status = main(['mission', 'run', 'toto/follow_wall', '--out', {str(tmp_path)!r}, '-q'])\n"
        f"loaded = [m for m in {NOT_ON_A_TOTO_MISSION!r} if m in sys.modules]\n"
        "print(status, loaded)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "0 []"
    # The run wrote its replay all the same (the page draws no scanned view: there is none).
    assert (tmp_path / "replay.html").stat().st_size > 0
    assert (tmp_path / "run.png").stat().st_size > 0


def test_the_deliberative_package_loads_its_names_on_first_use() -> None:
    code = (
        "import sys\n"
        "import atlantis.deliberative as d\n"
        "before = 'clingo' in sys.modules\n"
        "layer = d.DeliberativeLayer\n"
        "middle = 'clingo' in sys.modules\n"
        "computation = d.ClingoComputation\n"
        "print(before, middle, 'clingo' in sys.modules, layer.__name__, computation.__name__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == ["False", "False", "True", "DeliberativeLayer", "ClingoComputation"]
