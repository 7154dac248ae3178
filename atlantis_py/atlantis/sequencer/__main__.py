"""``python -m atlantis.sequencer MISSION``: kept for old scripts; it is ``atlantis mission run``.

Running a mission is the missions layer's job (:mod:`atlantis.missions`), which sits above the
sequencer; this entry point is a program, never imported by the package, so handing over to it
adds no import from the sequencer up to the layer that builds it.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Run the mission named on the command line, as ``atlantis mission run`` does."""
    from atlantis.cli_mission import mission_main

    return mission_main(argv)


if __name__ == "__main__":
    sys.exit(main())
