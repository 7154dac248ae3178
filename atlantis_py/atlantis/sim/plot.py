"""Figures of simulator worlds and runs, drawn straight from the world's TOML file.

:func:`plot_world` draws everything a world file of ``docs/sim.md`` holds (walls, open and closed
doors, boulders, low rocks, the home base, quarries, martians, the beacon, toys, landmarks and
compass anomalies) the way the thesis's figures do: obstacles shaded, toys as small black discs,
the beacon as a white one. :func:`plot_run` adds a robot's path. Both parse the file with
:mod:`tomllib` themselves, so a figure never needs the Rust core, and both take and return a
matplotlib ``Axes`` (a new ``Figure``, without pyplot, when none is given): safe under any backend,
and nothing is shown.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    # matplotlib costs most of a short run's start-up; the drawing functions import it when they
    # draw, so load_world_table (the replay's reader) does not pull it in.
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.patches import Patch, Polygon

__all__ = ["WorldSource", "load_world_table", "plot_mission", "plot_run", "plot_world"]

WorldSource = str | os.PathLike[str] | Mapping[str, Any]
"""A world file's path, its TOML text (anything containing ``[world]``), or the parsed table."""

OBSTACLE = "0.55"
WALL = "0.2"
ROCK = "#c8a878"
DOOR_OPEN = "tab:green"
DOOR_CLOSED = "saddlebrown"
HOME = "tab:blue"
ANOMALY = "tab:purple"
LANDMARK = "tab:red"
PATH = "tab:orange"
BELIEVED = "tab:blue"
BELIEVED_BOULDER = "tab:red"
GOAL = "gold"
MARTIAN_TRACK = "darkred"

_COLOURS = {"white": "whitesmoke"}


def load_world_table(world: WorldSource) -> dict[str, Any]:
    """The world as a parsed TOML table, from a path, TOML text or an already parsed table."""
    if isinstance(world, Mapping):
        return dict(world)
    if isinstance(world, str) and "[world]" in world:
        return tomllib.loads(world)
    return tomllib.loads(Path(world).read_text(encoding="utf-8"))


def plot_world(world: WorldSource, ax: Axes | None = None) -> Axes:
    """Draw a world (its file, TOML text or parsed table) on ``ax``: equal aspect, a legend."""
    ax, legend = _draw_world(world, ax)
    if legend:
        _legend(ax, legend)
    return ax


def _draw_world(world: WorldSource, ax: Axes | None) -> tuple[Axes, dict[str, Artist]]:
    """The world drawn, and its legend's entries: the legend itself is made once, by the
    caller that draws last (each one costs a deep copy of every handle)."""
    from matplotlib.patches import Rectangle

    table = load_world_table(world)
    info = table.get("world", {})
    bounds = info.get("bounds")
    ax = _axes(ax, bounds)
    legend: dict[str, Artist] = {}
    if bounds is not None:
        xmin, ymin, xmax, ymax = (float(b) for b in bounds)
        border = Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, ec="black", lw=2.0)
        ax.add_patch(border)
        legend["bounds (walled)"] = border
        pad = 0.03 * max(xmax - xmin, ymax - ymin)
        ax.set_xlim(xmin - pad, xmax + pad)
        ax.set_ylim(ymin - pad, ymax + pad)
    _draw_sites(ax, table, legend)
    _draw_obstacles(ax, table, legend)
    _draw_walls(ax, table, legend)
    _draw_things(ax, table, legend)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    if info.get("name"):
        ax.set_title(str(info["name"]))
    if bounds is None:
        ax.autoscale_view()
    return ax, legend


def plot_run(world: WorldSource, poses: npt.ArrayLike, ax: Axes | None = None) -> Axes:
    """Draw a world and a robot's path: ``poses`` is (n, 4) of t, x, y, heading (radians)."""
    ax, legend = _draw_run(world, poses, ax)
    _legend(ax, legend)
    return ax


def _draw_run(
    world: WorldSource, poses: npt.ArrayLike, ax: Axes | None
) -> tuple[Axes, dict[str, Artist]]:
    """The world and the path drawn, and the legend's entries (see :func:`_draw_world`)."""
    track = np.asarray(poses, dtype=float)
    if track.ndim != 2 or track.shape[1] < 4:
        raise ValueError(f"poses must be an (n, 4) array of t, x, y, heading, not {track.shape}")
    ax, legend = _draw_world(world, ax)
    if len(track):
        (line,) = ax.plot(track[:, 1], track[:, 2], color=PATH, lw=1.5, zorder=6)
        legend["path"] = line
        for row, style, label in ((track[0], "go", "start"), (track[-1], "rs", "end")):
            (mark,) = ax.plot([row[1]], [row[2]], style, ms=7, mec="black", zorder=7)
            legend[label] = mark
            reach = 2.0 * _scale(ax)  # an arrow along the heading
            ax.annotate(
                "",
                xy=(row[1] + reach * math.cos(row[3]), row[2] + reach * math.sin(row[3])),
                xytext=(row[1], row[2]),
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.0},
                zorder=7,
            )
        t0, t1 = track[0, 0], track[-1, 0]
        ax.set_title(f"{ax.get_title()}  t = {t0:g} .. {t1:g} s".strip())
    return ax, legend


def plot_mission(
    world: WorldSource,
    poses: npt.ArrayLike,
    believed: npt.ArrayLike | None = None,
    boulders: Sequence[tuple[float, float, float]] = (),
    goals: Sequence[tuple[str, float, float]] = (),
    ax: Axes | None = None,
    martians: Sequence[npt.ArrayLike] = (),
) -> Axes:
    """A mission's figure, drawn as the thesis draws its runs: the world (its true boulders
    shaded), the true path, the path the robot believed it drove (``believed``, rows that
    begin t, x, y: its odometry), the boulders it believed in ((x, y, radius) each, dashed red
    circles) and its goals ((label, x, y) each, stars) and where the martians went
    (``martians``: one (n, 3) track of t, x, y each, dotted, ending in a ring)."""
    from matplotlib.patches import Circle

    ax, legend = _draw_run(world, poses, ax)
    if legend.get("path") is not None:
        legend["true path"] = legend.pop("path")
    if believed is not None:
        track = np.asarray(believed, dtype=float)
        if track.ndim == 2 and track.shape[1] >= 3 and len(track):
            (line,) = ax.plot(track[:, 1], track[:, 2], color=BELIEVED, lw=1.2, ls="--", zorder=6)
            legend["believed path (odometry)"] = line
    rings = [Circle((x, y), radius) for x, y, radius in boulders]
    if rings:
        style = {"fill": False, "ec": BELIEVED_BOULDER, "lw": 1.2, "ls": "--"}
        legend["boulders believed"] = _add_patches(ax, rings, style, zorder=8)
    for sampled in martians:
        path = np.asarray(sampled, dtype=float)
        if path.ndim != 2 or path.shape[1] < 3 or not len(path):
            continue
        (line,) = ax.plot(path[:, 1], path[:, 2], color=MARTIAN_TRACK, lw=1.0, ls=":", zorder=6)
        ax.plot([path[-1, 1]], [path[-1, 2]], "o", mfc="none", mec=MARTIAN_TRACK, zorder=6)
        legend["martian tracks"] = line
    for label, x, y in goals:
        (star,) = ax.plot([x], [y], marker="*", ms=13, color=GOAL, mec="black", zorder=9)
        ax.annotate(label, (x, y), xytext=(4, 4), textcoords="offset points", fontsize="small")
        legend["goals"] = star
    _legend(ax, legend)
    return ax


# -- parts -----------------------------------------------------------------------------------


def _axes(ax: Axes | None, bounds: Sequence[float] | None) -> Axes:
    """The given axes, or those of a new figure shaped like the world (no pyplot: no window)."""
    from matplotlib.figure import Figure

    if ax is not None:
        return ax
    aspect = 1.5
    if bounds is not None:
        aspect = max(0.5, min(3.0, (bounds[2] - bounds[0]) / max(bounds[3] - bounds[1], 1e-9)))
    width = 11.0 if aspect > 1.6 else 9.0
    # Room beside the map for the tick labels and the legend (about 3.3 in), below for the x label.
    figure = Figure(figsize=(width, (width - 3.3) / aspect + 0.9), layout="constrained")
    return figure.add_subplot()


def _scale(ax: Axes) -> float:
    """A length (m) that reads well at this figure's size: 2 % of the larger side of the view."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    return 0.02 * max(abs(x1 - x0), abs(y1 - y0), 1.0)


def _legend(ax: Axes, entries: Mapping[str, Artist]) -> None:
    """One legend entry a kind of thing, outside the map on the right."""
    ax.legend(
        list(entries.values()),
        list(entries.keys()),
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize="small",
        frameon=False,
    )


def _pair(value: Sequence[float]) -> tuple[float, float]:
    return float(value[0]), float(value[1])


def _thick_segment(a: tuple[float, float], b: tuple[float, float], width: float) -> Polygon:
    """A segment drawn as the rectangle it occupies, so that thickness is in metres."""
    from matplotlib.patches import Polygon

    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy) or 1.0
    nx, ny = -dy / length * width / 2, dx / length * width / 2
    corners = [
        (a[0] + nx, a[1] + ny),
        (b[0] + nx, b[1] + ny),
        (b[0] - nx, b[1] - ny),
        (a[0] - nx, a[1] - ny),
    ]
    return Polygon(corners, closed=True, fc=WALL, ec=WALL, lw=0.5, zorder=4)


def _draw_walls(ax: Axes, table: Mapping[str, Any], legend: dict[str, Artist]) -> None:
    for wall in table.get("wall", []):
        patch = _thick_segment(
            _pair(wall["from"]), _pair(wall["to"]), float(wall.get("thickness", 0.1))
        )
        ax.add_patch(patch)
        legend.setdefault("wall", patch)
    for door in table.get("door", []):
        a, b = _pair(door["from"]), _pair(door["to"])
        is_open = bool(door.get("open", True))
        (line,) = ax.plot(
            [a[0], b[0]],
            [a[1], b[1]],
            color=DOOR_OPEN if is_open else DOOR_CLOSED,
            ls="--" if is_open else "-",
            lw=1.5 if is_open else 3.0,
            solid_capstyle="butt",
            zorder=5,
        )
        legend.setdefault("door (open)" if is_open else "door (closed)", line)
        if door.get("name"):
            ax.annotate(
                str(door["name"]),
                ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2),
                xytext=(3, 3),
                textcoords="offset points",
                fontsize=6,
                color=line.get_color(),
                zorder=8,
            )


def _draw_obstacles(ax: Axes, table: Mapping[str, Any], legend: dict[str, Artist]) -> None:
    from matplotlib.patches import Circle, Polygon

    solid: list[Patch] = [
        Polygon([_pair(p) for p in poly["points"]], closed=True)
        for poly in table.get("polygon", [])
    ]
    solid += [Circle(_pair(c["center"]), float(c["radius"])) for c in table.get("circle", [])]
    if solid:
        style = {"fc": OBSTACLE, "ec": "0.3", "lw": 0.5}
        legend["obstacle"] = _add_patches(ax, solid, style, zorder=3)
    rocks: list[Patch] = [
        Circle(_pair(r["center"]), float(r["radius"])) for r in table.get("rock", [])
    ]
    if rocks:
        style = {"fc": ROCK, "ec": "0.45", "lw": 0.4, "hatch": "..."}
        legend["low rock (drive over)"] = _add_patches(ax, rocks, style, zorder=2)


def _add_patches(
    ax: Axes, patches: Sequence[Patch], style: Mapping[str, Any], zorder: float
) -> Patch:
    """Many shapes of one style as one collection (a Mars world's 240 patches added one by one
    cost most of a run's figure), and a patch of that style, not drawn, for the legend."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    kwargs = dict(style)
    fill = kwargs.pop("fill", True)
    hatch = kwargs.pop("hatch", None)
    collection = PatchCollection(
        patches,
        facecolor=kwargs["fc"] if fill else "none",
        edgecolor=kwargs["ec"],
        linewidth=kwargs["lw"],
        linestyle=kwargs.get("ls", "solid"),
        hatch=hatch,
        zorder=zorder,
    )
    ax.add_collection(collection, autolim=True)
    return Rectangle((0.0, 0.0), 1.0, 1.0, fill=fill, hatch=hatch, **kwargs)


def _draw_sites(ax: Axes, table: Mapping[str, Any], legend: dict[str, Artist]) -> None:
    """The areas under everything else: compass anomalies, the home base, the quarries."""
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Circle, Wedge

    for anomaly in table.get("compass_anomaly", []):
        center, radius = _pair(anomaly["center"]), float(anomaly["radius"])
        patch = Circle(center, radius, fill=False, ec=ANOMALY, ls=":", lw=1.2, zorder=1)
        ax.add_patch(patch)
        ax.annotate(
            f"{float(anomaly.get('deviation_deg', 0.0)):+g}°",
            center,
            ha="center",
            va="center",
            fontsize=7,
            color=ANOMALY,
            zorder=1,
        )
        legend.setdefault("compass anomaly", patch)
    home = table.get("home_base")
    if home is not None:
        center, radius = _pair(home["center"]), float(home["radius"])
        patch = Circle(center, radius, fc=to_rgba(HOME, 0.15), ec=HOME, lw=1.5, ls="--", zorder=1)
        ax.add_patch(patch)
        ax.annotate("HOME BASE", center, ha="center", va="center", fontsize=7, color=HOME, zorder=8)
        legend.setdefault("home base", patch)
    for quarry in table.get("quarry", []):
        center, radius = _pair(quarry["center"]), float(quarry["radius"])
        colours = [str(c) for c in quarry.get("colours", [])] or ["grey"]
        share = 360.0 / len(colours)
        for k, colour in enumerate(colours):
            wedge = Wedge(
                center,
                radius,
                90.0 + k * share,
                90.0 + (k + 1) * share,
                fc=_COLOURS.get(colour, colour),
                ec="black",
                lw=0.8,
                zorder=2,
            )
            ax.add_patch(wedge)
            legend.setdefault("quarry", wedge)
        ax.annotate(
            str(quarry.get("name", "")),
            (center[0], center[1] - radius),
            xytext=(0, -3),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=7,
            zorder=8,
        )


def _draw_things(ax: Axes, table: Mapping[str, Any], legend: dict[str, Artist]) -> None:
    """Points: the beacon, toys, martians (with their velocities) and landmarks."""
    from matplotlib.patches import Circle

    beacon = table.get("beacon")
    if beacon is not None:
        x, y = _pair(beacon["position"])
        (mark,) = ax.plot([x], [y], "o", ms=11, mfc="white", mec="black", mew=1.5, zorder=6)
        ax.annotate(
            f"beacon {float(beacon.get('power', 0.0)):g} W",
            (x, y),
            xytext=(8, -4),
            textcoords="offset points",
            fontsize=7,
            zorder=8,
        )
        legend["beacon"] = mark
    toys = table.get("toy", [])
    if toys:
        for toy in toys:
            ax.add_patch(
                Circle(
                    _pair(toy["position"]), float(toy.get("radius", 0.025)), fc="black", zorder=6
                )
            )
        xy = np.array([_pair(t["position"]) for t in toys])
        (mark,) = ax.plot(xy[:, 0], xy[:, 1], "o", ms=3.5, color="black", zorder=6)
        legend["toy"] = mark
    martians = table.get("martian", [])
    if martians:
        xy = np.array([_pair(m["position"]) for m in martians])
        uv = np.array([_pair(m.get("velocity", (0.0, 0.0))) for m in martians])
        (mark,) = ax.plot(
            xy[:, 0], xy[:, 1], ls="none", marker="$M$", ms=11, color="darkred", zorder=7
        )
        speed = np.hypot(uv[:, 0], uv[:, 1])
        if speed.any():
            length = 4.0 * _scale(ax) / max(float(speed.max()), 1e-9)
            ax.quiver(
                xy[:, 0],
                xy[:, 1],
                uv[:, 0] * length,
                uv[:, 1] * length,
                angles="xy",
                scale_units="xy",
                scale=1.0,
                color="darkred",
                width=0.003,
                zorder=7,
            )
        legend["martian (velocity)"] = mark
    for landmark in table.get("landmark", []):
        x, y = _pair(landmark["position"])
        (mark,) = ax.plot([x], [y], "X", ms=9, color=LANDMARK, mec="black", zorder=7)
        ax.annotate(
            str(landmark.get("name", "")),
            (x, y),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=10,
            fontweight="bold",
            color=LANDMARK,
            zorder=8,
        )
        legend.setdefault("landmark / goal", mark)
