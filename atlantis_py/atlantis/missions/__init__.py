"""The missions layer: the composition root above the sequencer, the deliberative layer and
the simulator. It loads a mission (a file or Python), builds every layer, runs it, and collects
what happened: the transcript, the events, the metrics and a figure; and sweeps seeds.

>>> from atlantis.missions import run_mission
>>> run = run_mission("toto/door_jamb")
>>> run.succeeded, run.stopped_by
(True, 'done')
>>> "TOTO-GO-FORWARD...FAILED!" in run.transcript(cycles=False)
True

The format, the API and the outputs are described in ``docs/missions.md``.
"""

from atlantis.missions.errors import MissionError, MissionFileError
from atlantis.missions.mission import Mission, TaskOrder
from atlantis.missions.run import MissionRun, run_mission, start_run
from atlantis.missions.spec import MAX_CYCLES, MissionFile

__all__ = [
    "MAX_CYCLES",
    "Mission",
    "MissionError",
    "MissionFile",
    "MissionFileError",
    "MissionRun",
    "TaskOrder",
    "run_mission",
    "start_run",
]
