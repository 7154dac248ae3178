"""Start-up cost (issue 17): reading a world file for a replay must not import matplotlib."""

from __future__ import annotations

import subprocess
import sys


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
