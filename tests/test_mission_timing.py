"""Where a mission's wall time goes, by process: each process's seconds, which add up to the
seconds of the layers they are counted under (the navigator's and the situation's share
``deliberative``)."""

from __future__ import annotations

import math

from atlantis.missions import Mission, start_run
from atlantis.missions.timing import layer_of_process


def test_the_processes_seconds_add_up_to_their_layers() -> None:
    run = start_run(Mission.from_file("robbie/rocks_and_martians"), until=30.0)
    run.run()
    processes = run.times.processes
    assert {"situation", "vision", "task-planner", "navigator"} <= set(processes), processes
    layers: dict[str, float] = {}
    for name, seconds in processes.items():
        assert seconds >= 0.0
        layers[layer_of_process(name)] = layers.get(layer_of_process(name), 0.0) + seconds
    for layer, seconds in layers.items():
        assert math.isclose(seconds, run.times.seconds[layer], rel_tol=1e-9, abs_tol=1e-9)
    timed = {k for k in run.times.seconds if k in ("vision", "planners", "deliberative")}
    assert timed == set(layers)
