"""Process builders: how a mission gives a deliberative process what it needs from the robot.

A factory ``fn(args, facts, now)`` sees only the step's arguments, the fact database and the
time; a process such as vision also needs the robot's frames and its own pose estimate. The
mission runner holds the simulator's *robot face*, so it builds a :class:`ProcessContext` (the
face, the simulated clock, the entry's options) and hands it to a *builder*,
``builder(context) -> factory``. The layer itself never sees the face: only the factory a
builder closes over it does, and the world face (ground truth) is never in the context.

Built-in builders, by the names a mission's ``[[deliberative.process]] builder`` may give:
``vision`` (:func:`vision_builder`), ``task-planner`` and ``corridor-planner``
(:func:`task_planner_builder`, :func:`corridor_planner_builder`), ``situation``
(:func:`situation_builder`: the planner's situation from the robot's sensors and the declared
feeds), ``corridor-recorder`` (:func:`corridor_recorder_builder`: 5.4.4's corridors, recorded
from the robot's odometry and the boulders vision reports). See "Giving processes the robot
face" in ``docs/deliberative.md``.

A mission may also declare *feeds*: reports the robot receives from outside (the thesis's
rover "is informed of how many rocks are available at any given time", 5.4.3.1). The missions
layer builds them (it alone sees the world) and hands them over in ``ProcessContext.feeds``,
by name; a builder reads a feed only through its ``report(now)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from atlantis.deliberative.layer import Factory
from atlantis.martian_tracks import MARTIAN_RADIUS, MartianFeed

__all__ = [
    "BUILTIN_BUILDERS",
    "Builder",
    "ProcessContext",
    "QuarryFeedLike",
    "RobotFaceLike",
    "corridor_planner_builder",
    "corridor_recorder_builder",
    "situation_builder",
    "task_planner_builder",
    "vision_builder",
]


class RobotFaceLike(Protocol):
    """What a builder may use of the robot: the simulator's robot face (sensor values, frames,
    the robot's clock), never the world face."""

    @property
    def time(self) -> float: ...

    def sensor(self, interface: str) -> float: ...

    def frame(self) -> tuple[Any, float] | None: ...


class QuarryFeedLike(Protocol):
    """A declared feed of the quarries' stock: ``report(now)`` is the latest report the robot
    has received by ``now`` (its time and one ``(name, colour, rocks, x, y)`` a quarry), or None
    before the first."""

    def report(
        self, now: float
    ) -> tuple[float, list[tuple[str, str, int, float, float]]] | None: ...


@dataclass(frozen=True)
class ProcessContext:
    """What a builder is given: the robot face (None on the scripted back end, which has no
    robot), the simulated clock, the layer's mode, the entry's ``options`` table and the
    mission's declared feeds by name (``quarries``: a :class:`QuarryFeedLike`)."""

    robot: RobotFaceLike | None
    clock: Callable[[], float]
    mode: str = "deterministic"
    options: Mapping[str, Any] = field(default_factory=dict)
    feeds: Mapping[str, Any] = field(default_factory=dict)

    def require_robot(self, process: str) -> RobotFaceLike:
        """The robot face, or a ValueError saying that ``process`` needs the simulator."""
        if self.robot is None:
            raise ValueError(f"{process} needs the robot: run the mission on the simulator")
        return self.robot


Builder = Callable[[ProcessContext], Factory]
"""``builder(context) -> factory``."""

#: Built-in builders by name, as ``module:function`` so that a mission imports (numpy, clingo)
#: only what it uses.
BUILTIN_BUILDERS: dict[str, str] = {
    "vision": "atlantis.deliberative.builders:vision_builder",
    "task-planner": "atlantis.deliberative.builders:task_planner_builder",
    "corridor-planner": "atlantis.deliberative.builders:corridor_planner_builder",
    "corridor-recorder": "atlantis.deliberative.builders:corridor_recorder_builder",
    "situation": "atlantis.deliberative.builders:situation_builder",
}

_POSE = ("_odo_x", "_odo_y", "_odo_heading")
_MAPPER_OPTIONS = (
    "cell",
    "min_points",
    "min_frames",
    "min_range",
    "max_range",
    "noise",
    "outlier",
    "min_radius",
    "max_radius",
    "match",
    "prefix",
    "fov",
    "clear_range",
    "patience",
    "cluster_points",
    "wall_length",
    "piece",
    "neck",
    "depth_ratio",
    "spread_seen",
)


def vision_builder(context: ProcessContext) -> Factory:
    """The vision process on the robot's own stereo frames (``face.frame()``) and its own pose
    estimate: the sensors named by option ``pose`` (default the odometry's ``_odo_x``,
    ``_odo_y``, ``_odo_heading``).

    Options: ``pose``, ``pan`` (the channel the head's pan is read from, ``pan`` by default;
    without it frames rescan nothing), ``martian_clearance`` (m, 0 by default: off; a
    robot with an orbiter keeps no point within a martian's 0.5 m and this of where the
    feed's last two reports put it when the frame was grabbed: the cameras see a martian,
    and one walking across the view would leave boulders along its way), ``frame_units``,
    ``wait_units`` (see :func:`vision_process`) and the
    :class:`BoulderMapper` parameters (``cell``, ``min_points``, ...). One mapper is shared by
    every start of the process, since the robot keeps what it has seen. The frames are grabbed
    from the process's thread, so the layer must be deterministic.
    """
    from atlantis.deliberative.vision import BoulderMapper, RobotFrameSource, vision_process

    face = context.require_robot("the vision process")
    if context.mode != "deterministic":
        # RobotFrameSource calls the face from the worker thread in real time.
        raise ValueError("the vision builder needs mode = deterministic")
    opts = dict(context.options)
    unknown = sorted(
        set(opts)
        - {"pose", "pan", "martian_clearance", "frame_units", "wait_units"}
        - set(_MAPPER_OPTIONS)
    )
    if unknown:
        raise ValueError(f"unknown vision options: {', '.join(unknown)}")
    pose_names = opts.pop("pose", _POSE)
    if not isinstance(pose_names, Sequence) or isinstance(pose_names, str) or len(pose_names) != 3:
        raise ValueError("pose = [x, y, heading] sensor interfaces")
    px, py, ph = (str(n) for n in pose_names)
    for name in (px, py, ph):
        try:
            face.sensor(name)
        except Exception as err:
            # Said at start-up, not at the first frame: the robot has no such sensor.
            raise ValueError(
                f"the vision process reads the pose from sensor {name!r}, which the robot "
                f"does not have (fit an odometry sensor): {err}"
            ) from err
    # The head's pan as the program commands it (Robbie's PAN channel), so that each frame
    # rescans what it takes in and phantoms fade; a program without one rescans nothing.
    pan_name = str(opts.pop("pan", "pan"))
    pan: Callable[[], float] | None = None
    read = getattr(face, "read", None)
    if read is not None:
        try:
            float(read(pan_name))
        except Exception:
            read = None
    if read is not None:
        reader = read

        def pan_now() -> float:
            return float(reader(pan_name))

        pan = pan_now
    clearance = float(opts.pop("martian_clearance", 0.0))
    if not (math.isfinite(clearance) and clearance >= 0.0):
        raise ValueError(f"martian_clearance must be a finite number >= 0, not {clearance}")
    feed = getattr(face, "martians", None)
    movers: Callable[[float], list[tuple[float, float, float]]] | None = None
    if clearance > 0.0 and feed is not None:
        martians = MartianFeed(feed)
        reach = MARTIAN_RADIUS + clearance

        def movers_at(now: float) -> list[tuple[float, float, float]]:
            return [(x, y, reach) for _, x, y in martians.at(now)]

        movers = movers_at
    frame_units = int(opts.pop("frame_units", 1))
    wait_units = int(opts.pop("wait_units", 1))
    mapper = BoulderMapper(**opts)

    def pose() -> tuple[float, float, float]:
        return (face.sensor(px), face.sensor(py), face.sensor(ph))

    return vision_process(
        RobotFrameSource(face, pose, pan, movers),
        mapper=mapper,
        frame_units=frame_units,
        wait_units=wait_units,
    )


def _no_options(context: ProcessContext, process: str) -> None:
    if context.options:
        raise ValueError(
            f"the {process} takes no options, got {', '.join(sorted(context.options))}"
        )


def task_planner_builder(context: ProcessContext) -> Factory:
    """The task planner (it reads everything from the fact database; the robot is not used).

    Option ``incremental = true``: replan by multi-shot solving, one
    :class:`~atlantis.deliberative.task_planner.IncrementalTaskPlanner` kept across the
    process's starts (what is ground stays ground), each start one replan of the situation the
    facts then describe (:func:`~atlantis.deliberative.planner_processes.replanning_task_planner`).
    """
    from atlantis.deliberative.planner_processes import replanning_task_planner, task_planner

    opts = dict(context.options)
    incremental = opts.pop("incremental", False)
    if opts:
        raise ValueError(
            f"the task planner takes no options but incremental, got {', '.join(sorted(opts))}"
        )
    if not isinstance(incremental, bool):
        raise ValueError("incremental = true or false")
    return replanning_task_planner() if incremental else task_planner


def situation_builder(context: ProcessContext) -> Factory:
    """The situation process (:mod:`atlantis.deliberative.situation`): the task planner's input
    facts from the robot's sensors (odometry, fuel gauge, storage bin), the orbiter's martian
    reports and the mission's quarry feed, its bookkeeping of the rocks aboard and delivered,
    and the changes that call for a replan. Options are
    :class:`~atlantis.deliberative.situation.SituationConfig` fields."""
    from atlantis.deliberative.situation import situation_factory

    face = context.require_robot("the situation process")
    if context.mode != "deterministic":
        raise ValueError("the situation builder needs mode = deterministic")
    return situation_factory(face, context.clock, context.options, context.feeds)


def corridor_planner_builder(context: ProcessContext) -> Factory:
    """The corridor planner (it reads everything from the fact database)."""
    from atlantis.deliberative.planner_processes import corridor_planner

    _no_options(context, "corridor planner")
    return corridor_planner


def corridor_recorder_builder(context: ProcessContext) -> Factory:
    """The corridor recorder (:mod:`atlantis.deliberative.corridor_process`) on the robot's
    odometry and the boulders in the fact database; options ``pose``, ``max_gap``, ``band``."""
    from atlantis.deliberative.corridor_process import corridor_recorder_factory

    face = context.require_robot("the corridor recorder")
    return corridor_recorder_factory(face, context.clock, context.options)
