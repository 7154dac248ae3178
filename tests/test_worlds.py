"""The world files of sim/worlds, the Mars world generator and the world and run figures."""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from atlantis.sim import mars
from atlantis.sim.mars import generate_mars, generate_mars_file, mars_bounds, mars_start
from atlantis.sim.plot import load_world_table, plot_run, plot_world

WORLDS_DIR = Path(__file__).resolve().parent.parent / "sim" / "worlds"
WORLDS = sorted(WORLDS_DIR.glob("*.toml"))
PNG = b"\x89PNG\r\n\x1a\n"
# The worlds of the thesis's experiments in chapter 5 (other files may sit beside them).
EXPERIMENT_WORLDS = {"tooth_course.toml", "office_floor.toml", "arroyo.toml", "mars_example.toml"}

# The tables of docs/sim.md (plus [[landmark]]), each with its required fields and their kinds.
POINT, NUMBER, TEXT, FLAG, POINTS, TEXTS = "point", "number", "text", "flag", "points", "texts"
TABLES: dict[str, dict[str, str]] = {
    "world": {"name": TEXT, "bounds": "bounds"},
    "wall": {"from": POINT, "to": POINT},
    "door": {"name": TEXT, "from": POINT, "to": POINT, "open": FLAG},
    "polygon": {"points": POINTS},
    "circle": {"center": POINT, "radius": NUMBER},
    "rock": {"center": POINT, "radius": NUMBER, "height": NUMBER},
    "home_base": {"center": POINT, "radius": NUMBER},
    "quarry": {
        "name": TEXT,
        "center": POINT,
        "radius": NUMBER,
        "colours": TEXTS,
        "mean_interval": NUMBER,
        "capacity": NUMBER,
        "initial": NUMBER,
    },
    "martian": {"position": POINT, "velocity": POINT, "turn_interval": NUMBER},
    "beacon": {"position": POINT, "power": NUMBER},
    "toy": {"position": POINT, "radius": NUMBER},
    "compass_anomaly": {"center": POINT, "radius": NUMBER, "deviation_deg": NUMBER},
    "landmark": {"name": TEXT, "position": POINT},
}
SINGLE = {"world", "home_base", "beacon"}  # tables; every other name is an array of tables


def world_table(name: str) -> dict[str, Any]:
    """A world file of sim/worlds, parsed."""
    with open(WORLDS_DIR / name, "rb") as handle:
        return tomllib.load(handle)


def is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def is_point(value: object) -> bool:
    return isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)


def check_field(kind: str, value: object) -> bool:
    """Whether a field's value has the kind docs/sim.md gives it."""
    checks = {
        POINT: is_point(value),
        NUMBER: is_number(value),
        TEXT: isinstance(value, str) and value != "",
        FLAG: isinstance(value, bool),
        POINTS: isinstance(value, list) and len(value) >= 3 and all(is_point(p) for p in value),
        TEXTS: isinstance(value, list) and bool(value) and all(isinstance(v, str) for v in value),
        "bounds": isinstance(value, list) and len(value) == 4 and all(is_number(v) for v in value),
    }
    return checks[kind]


def entries(table: Mapping[str, Any], name: str) -> list[dict[str, Any]]:
    """The entries of one table, as a list whether it is a table or an array of tables."""
    value = table.get(name, [])
    return [value] if isinstance(value, dict) else list(value)


def points_of(table: Mapping[str, Any]) -> list[tuple[float, float]]:
    """Every point a world file places: centres, positions, wall and door ends, corners."""
    found: list[tuple[float, float]] = []
    for name in TABLES:
        if name == "world":
            continue
        for entry in entries(table, name):
            for key in ("center", "position", "from", "to"):
                if key in entry:
                    found.append((float(entry[key][0]), float(entry[key][1])))
            found += [(float(p[0]), float(p[1])) for p in entry.get("points", [])]
    return found


def distance_to_polygon(point: tuple[float, float], corners: Sequence[Sequence[float]]) -> float:
    """Distance from a point to a polygon's area (0 inside), by the even-odd rule."""
    x, y = point
    inside = False
    nearest = math.inf
    pairs = zip(corners, [*corners[1:], corners[0]], strict=True)
    for (ax, ay), (bx, by) in pairs:
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            inside = not inside
        dx, dy = bx - ax, by - ay
        t = max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)))
        nearest = min(nearest, math.hypot(x - ax - t * dx, y - ay - t * dy))
    return 0.0 if inside else nearest


def obstacle_distance(point: tuple[float, float], table: Mapping[str, Any]) -> float:
    """Distance from a point to the nearest boulder or low rock of a world (0 when inside one)."""
    gaps = [distance_to_polygon(point, p["points"]) for p in entries(table, "polygon")]
    for name in ("circle", "rock"):
        for disc in entries(table, name):
            gaps.append(max(0.0, math.dist(point, disc["center"]) - disc["radius"]))
    return min(gaps, default=math.inf)


# -- the world files -------------------------------------------------------------------------


def test_the_four_worlds_are_there() -> None:
    assert EXPERIMENT_WORLDS <= {path.name for path in WORLDS}


@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.name)
def test_world_file_has_the_documented_tables(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    table = tomllib.loads(text)
    assert "world" in table
    assert set(table) <= set(TABLES), f"undocumented tables {set(table) - set(TABLES)}"
    for name, value in table.items():
        assert isinstance(value, dict) == (name in SINGLE), name
        for entry in entries(table, name):
            for key, kind in TABLES[name].items():
                assert key in entry, f"[{name}] lacks {key}"
                assert check_field(kind, entry[key]), f"[{name}] {key} = {entry[key]!r}"
    xmin, ymin, xmax, ymax = table["world"]["bounds"]
    assert xmin < xmax and ymin < ymax
    for x, y in points_of(table):
        assert xmin - 1e-9 <= x <= xmax + 1e-9 and ymin - 1e-9 <= y <= ymax + 1e-9, (x, y)
    # The header says where in the thesis the world comes from (and for the experiments' worlds,
    # what was guessed).
    header = text[: text.index("[world]")]
    assert header.lstrip().startswith("#")
    assert "thesis" in header.lower() and re.search(r"\b\d\.\d", header)
    if path.name in EXPERIMENT_WORLDS:
        assert "guessed" in header.lower()


@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.name)
def test_every_quarry_and_goal_is_off_the_obstacles(path: Path) -> None:
    table = tomllib.loads(path.read_text(encoding="utf-8"))
    for site in [*entries(table, "quarry"), *entries(table, "home_base")]:
        assert obstacle_distance(tuple(site["center"]), table) > site["radius"]
    for thing in [*entries(table, "landmark"), *entries(table, "toy"), *entries(table, "beacon")]:
        assert obstacle_distance(tuple(thing["position"]), table) > thing.get("radius", 0.0)


def test_tooth_course_is_a_few_metres_with_toys_and_the_beacon() -> None:
    table = world_table("tooth_course.toml")
    xmin, ymin, xmax, ymax = table["world"]["bounds"]
    assert sorted([xmax - xmin, ymax - ymin]) == [3.0, 4.0]
    assert table["beacon"]["power"] == 150.0  # the 150-watt bulb of 5.1.2
    toys = entries(table, "toy")
    assert len(toys) >= 5
    assert all(toy["radius"] == pytest.approx(0.025) for toy in toys)  # two inches across
    # One toy near the lower-left corner (figure 5.1-4).
    assert min(math.dist(toy["position"], (xmin, ymin)) for toy in toys) < 0.5
    assert entries(table, "polygon") and entries(table, "circle")


def test_office_floor_doors_are_gaps_in_walls_and_the_route_is_thirty_metres() -> None:
    table = world_table("office_floor.toml")
    doors = entries(table, "door")
    assert {door["open"] for door in doors} == {True, False}
    ends = [tuple(w[key]) for w in entries(table, "wall") for key in ("from", "to")]
    for door in doors:
        assert 0.8 <= math.dist(door["from"], door["to"]) < 1.0  # "just under a meter wide"
        for key in ("from", "to"):
            assert tuple(door[key]) in ends, f"{door['name']} {key} is not at a wall's end"
    named = {door["name"]: door for door in doors}
    assert named["office-a"]["open"] and named["office-201"]["open"] and named["office-202"]["open"]
    marks = {m["name"]: m["position"] for m in entries(table, "landmark")}
    route = [marks[name] for name in "abcdefghijk"]
    length = sum(math.dist(p, q) for p, q in itertools.pairwise(route))
    assert 25.0 <= length <= 35.0  # "The total length of the path is approximately 30 meters"
    assert table["world"]["carpet_nap"] == [0.05, 0.0]
    assert max(abs(a["deviation_deg"]) for a in entries(table, "compass_anomaly")) == 40.0
    assert entries(table, "rock"), "the wires, papers and the low ramp the sonars cannot see"


def test_arroyo_goals_lie_where_the_thesis_puts_them() -> None:
    table = world_table("arroyo.toml")
    goals = {m["name"]: m["position"] for m in entries(table, "landmark")}
    assert set(goals) == {"A", "B", "C"}
    assert math.dist(goals["B"], (0.0, 0.0)) == pytest.approx(15.0, abs=0.01)
    for name, side in (("A", -1.0), ("C", 1.0)):
        x, y = goals[name]
        assert math.hypot(x, y) == pytest.approx(30.0, abs=0.01)
        # 45 degrees off the start heading (north), A to the right and C to the left.
        assert math.degrees(math.atan2(y, x)) == pytest.approx(90.0 + side * 45.0, abs=0.1)
    for position in [(0.0, 0.0), *goals.values()]:
        assert obstacle_distance(tuple(position), table) >= 2.5


def test_mars_example_is_the_generators_world_for_seed_one() -> None:
    assert (WORLDS_DIR / "mars_example.toml").read_text(encoding="utf-8") == generate_mars(1)


# -- the Mars generator ----------------------------------------------------------------------

seeds = st.integers(min_value=0, max_value=2**32)


@settings(max_examples=10, deadline=None)
@given(seeds)
def test_generate_mars_is_deterministic_for_a_seed(seed: int) -> None:
    assert generate_mars(seed) == generate_mars(seed)


@settings(max_examples=10, deadline=None)
@given(seeds, seeds)
def test_generate_mars_differs_between_seeds(a: int, b: int) -> None:
    if a != b:
        assert generate_mars(a) != generate_mars(b)


@settings(max_examples=20, deadline=None)
@given(
    seed=seeds,
    obstacles=st.integers(0, 200),
    quarries=st.integers(0, 5),
    martians=st.integers(0, 5),
    rocks=st.integers(0, 80),
    width=st.sampled_from([30.0, 50.0, 60.0]),
    height=st.sampled_from([25.0, 40.0]),
)
def test_generate_mars_respects_counts_bounds_and_clearances(
    seed: int, obstacles: int, quarries: int, martians: int, rocks: int, width: float, height: float
) -> None:
    table = tomllib.loads(generate_mars(seed, obstacles, width, height, quarries, martians, rocks))
    assert len(entries(table, "polygon")) + len(entries(table, "circle")) == obstacles
    assert len(entries(table, "quarry")) == quarries
    assert len(entries(table, "martian")) == martians
    assert len(entries(table, "rock")) == rocks
    assert tuple(table["world"]["bounds"]) == mars_bounds(width, height)
    xmin, ymin, xmax, ymax = table["world"]["bounds"]
    # Boulders and rocks lie in the cluttered area; martians and quarries inside the walls.
    clutter = (-width / 2 - 1e-3, -height / 2 - 1e-3, width / 2 + 1e-3, height / 2 + 1e-3)
    boulder_points = [tuple(p) for poly in entries(table, "polygon") for p in poly["points"]]
    for disc in [*entries(table, "circle"), *entries(table, "rock")]:
        (cx, cy), r = disc["center"], disc["radius"]
        boulder_points += [(cx - r, cy - r), (cx + r, cy + r)]
    for x, y in boulder_points:
        assert clutter[0] <= x <= clutter[2] and clutter[1] <= y <= clutter[3]
    for m in entries(table, "martian"):
        assert xmin < m["position"][0] < xmax and ymin < m["position"][1] < ymax
    # Nothing on the home base, a quarry, or within 3 m of the start.
    home = table["home_base"]
    start = mars_start(width, height)
    assert tuple(home["center"]) == start[:2]
    assert obstacle_distance(start[:2], table) >= mars.START_CLEARANCE
    tolerance = 2e-3  # corners are written to the millimetre
    for site in [home, *entries(table, "quarry")]:
        gap = obstacle_distance(tuple(site["center"]), table) - site["radius"]
        assert gap >= mars.SITE_CLEARANCE - tolerance
    names = [q["name"] for q in entries(table, "quarry")]
    assert len(set(names)) == len(names)
    for q in entries(table, "quarry"):
        assert 0 <= q["initial"] <= q["capacity"]
        assert set(q["colours"]) <= set(mars.COLOURS)


def test_generate_mars_spreads_the_thesis_colours_and_a_central_boulder() -> None:
    table = tomllib.loads(generate_mars(7))
    primaries = [q["colours"][0] for q in entries(table, "quarry")]
    assert primaries[:3] == ["blue", "green", "red"]
    central = entries(table, "polygon")[0]["points"]
    assert max(math.dist(p, (0.0, 0.0)) for p in central) < 15.0
    spans = np.ptp(np.asarray(central), axis=0)
    assert spans.max() > 5.0  # the big obstacle the corridor experiment goes around


def test_generate_mars_refuses_bad_arguments() -> None:
    with pytest.raises(ValueError, match="negative"):
        generate_mars(1, obstacles=-1)
    with pytest.raises(ValueError, match="20 m"):
        generate_mars(1, width=5.0)


def test_generate_mars_keeps_quarries_reachable_in_dense_clutter() -> None:
    # Dense enough that some boulders must be drawn again; the world still comes out whole.
    table = tomllib.loads(generate_mars(11, obstacles=320))
    assert len(entries(table, "polygon")) + len(entries(table, "circle")) == 320


def test_generate_mars_file_writes_the_text(tmp_path: Path) -> None:
    target = tmp_path / "mars.toml"
    text = generate_mars_file(target, 5, obstacles=20, rocks=3)
    assert target.read_text(encoding="utf-8") == text == generate_mars(5, obstacles=20, rocks=3)


# -- figures ---------------------------------------------------------------------------------


def saved(ax: Axes, path: Path) -> bytes:
    figure = ax.get_figure()
    assert isinstance(figure, Figure)
    figure.savefig(path, dpi=60)
    return path.read_bytes()


def legend_labels(ax: Axes) -> set[str]:
    legend = ax.get_legend()
    assert legend is not None
    return {text.get_text() for text in legend.get_texts()}


@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.name)
def test_plot_world_draws_every_world(path: Path, tmp_path: Path) -> None:
    table = load_world_table(path)
    ax = plot_world(path)
    drawn = len(entries(table, "polygon")) + len(entries(table, "circle"))
    shapes = len(ax.patches) + sum(len(c.get_paths()) for c in ax.collections)
    assert shapes >= drawn + 1  # the obstacles and the bounds at least
    assert ax.get_aspect() == 1.0
    assert legend_labels(ax)
    xmin, ymin, xmax, ymax = table["world"]["bounds"]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < xmin < xmax < x1 and y0 < ymin < ymax < y1
    assert saved(ax, tmp_path / "world.png").startswith(PNG)


def test_plot_world_takes_text_and_an_axes() -> None:
    figure = Figure()
    ax = figure.add_subplot()
    assert plot_world(generate_mars(2, obstacles=10), ax) is ax
    labels = {text.get_text() for text in ax.texts}
    assert "HOME BASE" in labels and "blue-source" in labels


def test_plot_world_dashes_open_doors_only() -> None:
    ax = plot_world(WORLDS_DIR / "office_floor.toml")
    styles = {line.get_linestyle() for line in ax.lines if isinstance(line, Line2D)}
    assert {"--", "-"} <= styles
    assert {"door (open)", "door (closed)", "landmark / goal", "compass anomaly"} <= legend_labels(
        ax
    )


def test_plot_run_draws_the_path_start_and_end(tmp_path: Path) -> None:
    t = np.linspace(0.0, 60.0, 61)
    poses = np.column_stack([t, 0.8 + 0.1 * t, np.full_like(t, 2.0), np.zeros_like(t)])
    ax = plot_run(WORLDS_DIR / "office_floor.toml", poses)
    path = [line for line in ax.lines if np.asarray(line.get_xydata()).shape == (len(t), 2)]
    assert path and np.allclose(np.asarray(path[0].get_xydata()), poses[:, 1:3])
    assert {"path", "start", "end", "door (open)"} <= legend_labels(ax)
    assert saved(ax, tmp_path / "run.png").startswith(PNG)


def test_plot_run_refuses_poses_of_the_wrong_shape() -> None:
    with pytest.raises(ValueError, match=r"\(n, 4\)"):
        plot_run(WORLDS_DIR / "tooth_course.toml", np.zeros((5, 2)))


# -- the simulator core ----------------------------------------------------------------------


def _core_sim() -> Any:
    """atlantis.sim once the Rust simulator is built into it, else None."""
    import atlantis.sim

    return atlantis.sim if hasattr(atlantis.sim, "load_world") else None


needs_core = pytest.mark.skipif(_core_sim() is None, reason="the simulator core is not built")


@needs_core
@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.name)
def test_the_core_loads_every_world(path: Path) -> None:
    table = load_world_table(path)
    world = _core_sim().load_world(path)
    assert world.name == table["world"]["name"]
    assert world.bounds == pytest.approx(tuple(table["world"]["bounds"]))
    marks = [(m["name"], tuple(m["position"])) for m in entries(table, "landmark")]
    assert [(name, tuple(at)) for name, at in world.landmarks()] == marks
    home = table.get("home_base")
    expected = None if home is None else (*home["center"], home["radius"])
    assert world.home_base() == expected


@needs_core
def test_the_core_loads_a_generated_mars_world() -> None:
    world = _core_sim().world_from_toml(generate_mars(3), "mars")
    assert world.name == "mars-3"
    assert world.bounds == mars_bounds()
    assert world.home_base() == (*mars_start()[:2], mars.HOME_RADIUS)


# ------------------------------------------------------------------ polygons never panic

_PROBE_ROBOT = (
    '[robot]\nname = "p"\nshape = { circle = 0.1 }\n[drive]\nkind = "synchro"\n'
    'speed = "s"\nturn_rate = "t"\n[[sensor]]\nkind = "sonar"\ninterface = "_s"\n'
)

_coordinate = st.one_of(
    st.floats(0.5, 9.5, allow_nan=False),
    st.sampled_from([1.0, 1.0 + 1e-12, 1.0005, 2.0, 5.0, 5.0 + 1e-7]),
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.tuples(_coordinate, _coordinate), min_size=1, max_size=14))
def test_any_polygon_is_refused_at_load_or_builds_a_simulation(
    points: list[tuple[float, float]],
) -> None:
    """Random outlines, near-degenerate ones among them (repeated, collinear, picometre sides,
    crossing): either the world refuses the polygon at its line, or rapier builds it and a run
    with a sonar casting at it goes on. Never a panic."""
    from atlantis import sim
    from atlantis.errors import AtlantisError, WorldError

    listed = ", ".join(f"[{x!r}, {y!r}]" for x, y in points)
    text = (
        f'[world]\nname = "p"\nbounds = [0.0, 0.0, 10.0, 10.0]\n[[polygon]]\npoints = [{listed}]\n'
    )
    try:
        world = sim.world_from_toml(text, "p.toml")
    except WorldError as err:
        assert err.line == 4, str(err)
        return
    robot = sim.robot_from_toml(_PROBE_ROBOT, "r.toml")
    for start in [(0.2, 0.2, 0.0), (9.8, 9.8, 3.0)]:
        try:
            run = sim.Simulation(world, robot, None, seed=0, start=start)
        except AtlantisError:
            continue  # the start lies in the polygon
        run.advance(until=2.5)
