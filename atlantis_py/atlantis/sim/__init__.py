"""The simulator: rapier2d worlds, the thesis's robots and their sensors, closed loop with ALFA.

>>> from atlantis import alfa, sim
>>> world = sim.world_from_toml('''
... [world]
... name = "corridor"
... bounds = [0.0, 0.0, 10.0, 2.0]
... ''')
>>> robot = sim.robot_from_toml('''
... [robot]
... name = "cart"
... shape = { circle = 0.2 }
... [drive]
... kind = "synchro"
... speed = "_speed"
... turn_rate = "_turn"
... ''')
>>> program = alfa.compile('(define-channel speed :maximum 0.2 :actuator "_speed")')
>>> run = sim.Simulation(world, robot, program, start=(1.0, 1.0, 0.0))
>>> run.advance(until=10.0)
>>> x, y, heading = run.world.pose()
>>> round(x, 1)
3.0

A run has two faces: ``run.robot`` gives what the robot may know (sensors, channels, frames,
scans, declared feeds), ``run.world`` the ground truth (poses, contacts, events) for runners,
metrics and figures. The sequencer and the deliberative layer get only the robot's face.
The file formats are described in ``docs/sim.md``.
"""

from pathlib import Path

from atlantis._core import (
    RobotFace,
    RobotSpec,
    Simulation,
    World,
    WorldFace,
    load_robot,
    load_world,
    robot_from_toml,
    world_from_toml,
)
from atlantis.errors import RobotError, SimulationError, WorldError
from atlantis.resources import find_data_root

#: Where the worlds that ship with ATLANTIS live (see :mod:`atlantis.resources`).
WORLDS = (find_data_root() or Path(__file__).resolve().parents[1] / "data") / "sim" / "worlds"

__all__ = [
    "WORLDS",
    "RobotError",
    "RobotFace",
    "RobotSpec",
    "Simulation",
    "SimulationError",
    "World",
    "WorldError",
    "WorldFace",
    "load_robot",
    "load_world",
    "robot_from_toml",
    "world_from_toml",
]
