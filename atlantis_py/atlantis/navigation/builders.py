"""The builder a mission names to run the navigator on the robot face:
``builder = "atlantis.navigation.builders:navigator_builder"`` in a
``[[deliberative.process]]`` entry. The missions layer gives it a context with the robot face
(never the world face) and the clock; its ``options`` are :class:`NavigatorConfig` fields."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from atlantis.navigation.navigator import Navigator, NavigatorConfig, RobotControl
from atlantis.navigation.process import NavigatorComputation, navigator_factory

__all__ = ["navigator_builder"]


class ContextLike(Protocol):
    """The builder's context (``atlantis.deliberative.builders.ProcessContext`` by shape)."""

    @property
    def robot(self) -> Any: ...

    @property
    def clock(self) -> Callable[[], float]: ...

    @property
    def mode(self) -> str: ...

    @property
    def options(self) -> Mapping[str, Any]: ...


def navigator_builder(context: ContextLike) -> Callable[..., NavigatorComputation]:
    """One navigator for the robot of the mission, as a process factory. The navigator sets
    parameters and enables modules from the layer's thread, so the mode must be
    deterministic."""
    face: RobotControl | None = context.robot
    if face is None:
        raise ValueError("the navigator needs the robot: run the mission on the simulator")
    if context.mode != "deterministic":
        raise ValueError("the navigator builder needs mode = deterministic")
    names = {f.name: f for f in dataclasses.fields(NavigatorConfig)}
    unknown = sorted(set(context.options) - set(names))
    if unknown:
        raise ValueError(f"unknown navigator options: {', '.join(unknown)}")
    options: dict[str, Any] = {}
    for key, value in context.options.items():
        options[key] = tuple(value) if isinstance(value, list) else value
    config = NavigatorConfig(**options)
    bumpers = [b for b in (config.front_bumper, config.rear_bumper) if b is not None]
    for sensor in (*config.pose_sensors, config.current_sensor, *config.tilt_sensors, *bumpers):
        try:
            face.sensor(sensor)
        except Exception as err:
            raise ValueError(
                f"the navigator reads sensor {sensor!r}, which the robot does not have: {err}"
            ) from err
    return navigator_factory(Navigator(face, config), context.clock)
