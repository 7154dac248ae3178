"""A run's figure (``run.png``), drawn like the thesis's: the world, the true path (world face)
and the believed one (odometry), the boulders the robot believed in beside the true ones, and
its goals (home, quarries, sites and ``goal`` facts)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from atlantis.missions.errors import MissionError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from atlantis.missions.run import MissionRun

__all__ = ["beliefs", "draw_run"]

_GOALS: tuple[tuple[str, Callable[[Any], str]], ...] = (
    ("(home ?x ?y)", lambda s: "home"),
    ("(quarry ?n ?c ?k ?x ?y)", lambda s: str(s["n"])),
    ("(site ?n ?x ?y)", lambda s: str(s["n"])),
    ("(goal ?n ?x ?y)", lambda s: str(s["n"])),
)


def beliefs(
    facts: Any, now: float
) -> tuple[list[tuple[float, float, float]], list[tuple[str, float, float]]]:
    """The boulders ``(boulder ?b ?x ?y ?r)`` and the goals in the robot's fact database."""
    boulders = [
        (float(s["x"]), float(s["y"]), float(s["r"]))
        for s in facts.compile("(boulder ?b ?x ?y ?r)").solutions(facts, now)
    ]
    goals: list[tuple[str, float, float]] = []
    for query, label in _GOALS:
        for s in facts.compile(query).solutions(facts, now):
            goals.append((label(s), float(s["x"]), float(s["y"])))
    return boulders, goals


def draw_run(run: MissionRun) -> Figure:
    """The figure of a run on the simulator (a scripted run has no world to draw)."""
    from atlantis.sim.plot import plot_mission

    simulation = run.assembly.simulation
    if simulation is None or run.assembly.world_path is None:
        raise MissionError(f"{run.name} runs on the scripted back end: there is no world to draw")
    boulders, goals = beliefs(run.sequencer.facts, run.sequencer.now)
    count = max((len(where) for _, where in run.martians), default=0)
    tracks = [[(t, *where[k]) for t, where in run.martians if len(where) > k] for k in range(count)]
    ax = plot_mission(
        run.assembly.world_path,
        simulation.world.poses(),
        believed=run.believed or None,
        boulders=boulders,
        goals=goals,
        martians=tracks,
    )
    ax.set_title(f"{run.name} (seed {run.mission.spec.mission.seed})  {ax.get_title()}")
    figure = ax.get_figure()
    assert figure is not None
    return figure  # type: ignore[return-value]
