"""A picture of a task plan: the places of the instance and each trip's route, numbered."""

from __future__ import annotations

from pathlib import Path

from atlantis.deliberative.task_instance import HOME, TaskInstance
from atlantis.deliberative.task_planner import TaskPlan

__all__ = ["plot_task_plan"]

_ROCK_COLOURS = {"red": "tab:red", "green": "tab:green", "blue": "tab:blue", "yellow": "gold"}


def plot_task_plan(instance: TaskInstance, plan: TaskPlan, path: Path) -> None:
    """Draw the home base, quarries (in their colours), sites, martians' meeting points and the
    trips of ``plan`` into a PNG file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    places = dict(instance.places)
    for m in instance.martians:
        meet = instance.meeting(m.name)
        if meet is not None:
            places[m.name] = meet[1]
    fig, ax = plt.subplots(figsize=(8, 6.5))
    ax.plot(*instance.home, marker="s", markersize=14, color="black", linestyle="none")
    ax.annotate("home", instance.home, textcoords="offset points", xytext=(8, 8))
    for q in instance.quarries:
        colour = _ROCK_COLOURS.get(q.colour, "grey")
        ax.plot(*q.position, marker="o", markersize=11, color=colour, linestyle="none")
        ax.annotate(f"{q.name} ({q.rocks})", q.position, textcoords="offset points", xytext=(8, 6))
    for s in instance.sites:
        ax.plot(*s.position, marker="^", markersize=11, color="dimgrey", linestyle="none")
        ax.annotate(s.name, s.position, textcoords="offset points", xytext=(8, 6))
    for m in instance.martians:
        ax.plot(*m.position, marker="$\\mu$", markersize=13, color="purple", linestyle="none")
        ax.annotate(m.name, m.position, textcoords="offset points", xytext=(8, -12))
        if m.name in places:  # where it will be met, along its predicted straight path
            (mx, my), (px, py) = m.position, places[m.name]
            ax.plot([mx, px], [my, py], color="purple", linestyle=":")
            ax.plot(px, py, marker="x", markersize=9, color="purple", linestyle="none")
    if places["start"] != instance.home:
        ax.plot(*places["start"], marker="*", markersize=15, color="black", linestyle="none")
    cmap = plt.get_cmap("tab10")
    for i, trip in enumerate(plan.trips):
        here = "start" if i == 0 and trip.origin != HOME else HOME
        xs, ys = [places[here][0]], [places[here][1]]
        for stop in trip.stops:
            xs.append(places[stop.place][0])
            ys.append(places[stop.place][1])
        ax.plot(xs, ys, color=cmap(i % 10), linewidth=2, alpha=0.8, label=f"trip {i + 1}")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    state = "optimal" if plan.optimal else "best so far"
    ax.set_title(
        f"{instance.name}: {plan.delivered}/{plan.wanted} rocks in {plan.duration} s ({state})"
    )
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
