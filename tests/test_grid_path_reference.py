"""The grid planner (``grid_path``, core_rs/nav/src/grid.rs) answers exactly as a plain A*
written here: the same path to the last bit, the same ties, the same errors. The kernel's
search is made faster (a flood from the goal proves "no path" early, the start's escape is
looked for only near the start); the recovery paths, and so every transcript, must not move."""

from __future__ import annotations

import heapq
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from atlantis._core import grid_path_plain
from atlantis.navigation import NavigationError, grid_path

Point = tuple[float, float]
Circle = tuple[float, float, float]
Answer = tuple[str, object]


def norm(dx: float, dy: float) -> float:
    """The Euclidean length the kernel computes (nalgebra's: the root of the summed squares)."""
    return math.sqrt(dx * dx + dy * dy)


def plain_grid_path(
    start: Point,
    goal: Point,
    obstacles: list[Circle],
    bounds: tuple[float, float, float, float],
    *,
    cell: float,
    clearance: float,
    margin: float,
    soft_cost: float,
    start_escape: float,
    known: set[tuple[int, int]] | None = None,
    known_cell: float = 1.0,
    unknown_cost: float = 1.0,
) -> Answer:
    """The grid planner as its documentation says, step by step: ``("path", points)`` or
    ``("no_path", reason)``."""
    xmin, ymin, xmax, ymax = bounds
    nx, ny = math.ceil((xmax - xmin) / cell), math.ceil((ymax - ymin) / cell)
    xs = [xmin + (ix + 0.5) * cell for ix in range(nx)]
    ys = [ymin + (iy + 0.5) * cell for iy in range(ny)]
    cost = [1.0] * (nx * ny)
    clear = [True] * (nx * ny)  # outside every soft margin
    for ox, oy, r in obstacles:
        hard = r + clearance
        soft = hard + margin
        ix0 = max(math.floor((ox - soft - xmin) / cell), 0)
        iy0 = max(math.floor((oy - soft - ymin) / cell), 0)
        ix1 = min(max(math.ceil((ox + soft - xmin) / cell), 0), nx)
        iy1 = min(max(math.ceil((oy + soft - ymin) / cell), 0), ny)
        for iy in range(iy0, iy1):
            for ix in range(ix0, ix1):
                i = iy * nx + ix
                d = norm(xs[ix] - ox, ys[iy] - oy)
                if d <= hard:
                    cost[i], clear[i] = math.inf, False
                elif d <= soft:
                    cost[i], clear[i] = max(cost[i], soft_cost), False

    def index(p: Point) -> int | None:
        ix, iy = math.floor((p[0] - xmin) / cell), math.floor((p[1] - ymin) / cell)
        return iy * nx + ix if 0 <= ix < nx and 0 <= iy < ny else None

    s, g = index(start), index(goal)
    if s is None:
        return ("no_path", "the start is outside the grid")
    if g is None:
        return ("no_path", "the goal is outside the grid")
    if math.isinf(cost[g]):
        return ("no_path", "the goal lies inside an obstacle")
    for i in range(nx * ny):
        if (
            math.isinf(cost[i])
            and norm(xs[i % nx] - start[0], ys[i // nx] - start[1]) <= start_escape
        ):
            cost[i] = soft_cost
    if known is not None and unknown_cost > 1.0:
        for i in range(nx * ny):
            x, y = xs[i % nx], ys[i // nx]
            if (
                math.isfinite(cost[i])
                and (math.floor(x / known_cell), math.floor(y / known_cell)) not in known
            ):
                cost[i] *= unknown_cost
    gx, gy = xs[g % nx], ys[g // nx]

    def h(i: int) -> float:
        return norm(xs[i % nx] - gx, ys[i // nx] - gy)

    best = [math.inf] * (nx * ny)
    came = [-1] * (nx * ny)
    best[s] = 0.0
    # Smallest f first, then the largest g, then the smallest cell.
    heap = [(h(s), -0.0, s)]
    steps = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0)] + [
        (dx, dy, math.sqrt(2.0)) for dx, dy in ((1, 1), (1, -1), (-1, 1), (-1, -1))
    ]
    while heap:
        _, neg_g, c = heapq.heappop(heap)
        gc = -neg_g
        if gc > best[c]:
            continue
        if c == g:
            break
        cx, cy = c % nx, c // nx
        for dx, dy, length in steps:
            x, y = cx + dx, cy + dy
            if not (0 <= x < nx and 0 <= y < ny):
                continue
            j = y * nx + x
            if math.isinf(cost[j]):
                continue
            ng = gc + length * cell * cost[j]
            if ng < best[j]:
                best[j], came[j] = ng, c
                heapq.heappush(heap, (ng + h(j), -ng, j))
    else:
        return ("no_path", "nothing connects the start to the goal")
    cells = [g]
    while cells[-1] != s:
        cells.append(came[cells[-1]])
    raw = [(xs[i % nx], ys[i // nx]) for i in reversed(cells)]
    raw[0], raw[-1] = start, goal

    def clear_line(a: Point, b: Point) -> bool:
        n = max(math.ceil(norm(b[0] - a[0], b[1] - a[1]) / (cell / 2.0)), 1)
        for k in range(n + 1):
            t = k / n
            i = index((a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t))
            if i is None or not clear[i]:
                return False
        return True

    out = [raw[0]]
    i = 0
    while i + 1 < len(raw):
        j = i + 1
        while j + 1 < len(raw) and clear_line(raw[i], raw[j + 1]):
            j += 1
        out.append(raw[j])
        i = j
    return ("path", out)


def kernel(
    start: Point,
    goal: Point,
    obstacles: list[Circle],
    bounds: tuple[float, float, float, float],
    **kw: object,
) -> Answer:
    """The kernel's answer in the reference's form."""
    try:
        return ("path", grid_path(start, goal, obstacles, bounds, **kw))  # type: ignore[arg-type]
    except NavigationError as e:
        assert e.code == "no_path", e
        return ("no_path", str(e).removeprefix("no recovery path: "))


coord = st.floats(-4.0, 4.0, allow_nan=False)
point = st.tuples(coord, coord)


@st.composite
def scenes(
    draw: st.DrawFn,
) -> tuple[Point, Point, list[Circle], tuple[float, float, float, float], dict[str, object]]:
    """A start and goal among scattered boulders, often with a ring (sometimes gapped) shutting
    one of them in, sometimes a boulder on the start itself (the robot that has just met it)."""
    start, goal = draw(point), draw(point)
    obstacles = draw(
        st.lists(
            st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(0.1, 1.2)), max_size=10
        )
    )
    shut = draw(st.sampled_from(["none", "goal", "start"]))
    if shut != "none":
        cx, cy = goal if shut == "goal" else start
        radius = draw(st.floats(1.5, 3.0))
        gap = draw(st.integers(0, 3))
        for k in range(gap, 20):
            a = k * math.tau / 20
            obstacles.append((cx + radius * math.cos(a), cy + radius * math.sin(a), 0.5))
    if draw(st.booleans()):
        obstacles.append((start[0], start[1], draw(st.floats(0.2, 1.0))))
    lo = draw(st.floats(-8.0, -5.0))
    hi = draw(st.floats(5.0, 8.0))
    kw: dict[str, object] = {
        "cell": draw(st.sampled_from([0.25, 0.3, 0.5])),
        "clearance": draw(st.floats(0.2, 1.0)),
        "margin": draw(st.floats(0.0, 0.8)),
        "soft_cost": draw(st.sampled_from([1.0, 4.0, 7.5])),
        "start_escape": draw(st.sampled_from([-1.0, 0.0, 1.0, 2.5])),
    }
    if draw(st.booleans()):
        # Scanned ground with holes in it.
        kw["known"] = {(i, j) for i in range(-8, 8) for j in range(-8, 8) if (i * 7 + j * 3) % 4}
        kw["known_cell"] = draw(st.sampled_from([1.0, 1.5]))
        kw["unknown_cost"] = draw(st.sampled_from([1.0, 3.0]))
    return start, goal, obstacles, (lo, lo, hi, hi), kw


@settings(max_examples=150, deadline=None)
@given(scenes())
def test_the_kernel_answers_as_the_plain_search(
    scene: tuple[Point, Point, list[Circle], tuple[float, float, float, float], dict[str, object]],
) -> None:
    start, goal, obstacles, bounds, kw = scene
    want = plain_grid_path(start, goal, obstacles, bounds, **kw)  # type: ignore[arg-type]
    got = kernel(
        start,
        goal,
        obstacles,
        bounds,
        **{**kw, "known": sorted(kw["known"]) if "known" in kw else None},
    )  # type: ignore[arg-type]
    assert got == want


def test_a_shut_in_goal_and_a_shut_in_start_are_no_path_and_a_gap_lets_through() -> None:
    # The cases the flood decides: a ring closed round the goal, round the start, and open.
    ring = [
        (4.0 + 2.0 * math.cos(k * math.tau / 24), 2.0 * math.sin(k * math.tau / 24), 0.5)
        for k in range(24)
    ]
    kw: dict[str, object] = {
        "cell": 0.25,
        "clearance": 0.4,
        "margin": 0.3,
        "soft_cost": 4.0,
        "start_escape": 0.5,
    }
    bounds = (-8.0, -8.0, 8.0, 8.0)
    for start, goal, obstacles in [
        ((-4.0, 0.0), (4.0, 0.0), ring),
        ((4.0, 0.0), (-4.0, 0.0), ring),
        ((-4.0, 0.0), (4.0, 0.0), ring[3:]),
    ]:
        want = plain_grid_path(start, goal, obstacles, bounds, **kw)  # type: ignore[arg-type]
        assert kernel(start, goal, obstacles, bounds, **kw) == want
    assert want[0] == "path"
    assert kernel((-4.0, 0.0), (4.0, 0.0), ring, bounds, **kw)[0] == "no_path"


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-30.0, 30.0), st.floats(-30.0, 30.0), st.floats(0.2, 2.0)), max_size=120
    ),
    point,
    st.tuples(st.floats(-25.0, 25.0), st.floats(-25.0, 25.0)),
    st.booleans(),
)
def test_the_kernel_answers_as_the_plain_kernel_on_larger_scenes(
    boulders: list[Circle], start: Point, goal: Point, shut_in: bool
) -> None:
    # The navigator's grids (0.25 m, its clearance and escape) over a box 12 m round, with
    # many boulders, the goal shut in by a ring or not: the plain kernel (no flood) gives the
    # same answers.
    if shut_in:
        boulders = boulders + [
            (
                goal[0] + 3.0 * math.cos(k * math.tau / 24),
                goal[1] + 3.0 * math.sin(k * math.tau / 24),
                0.5,
            )
            for k in range(24)
        ]
    bounds = (
        min(start[0], goal[0]) - 12,
        min(start[1], goal[1]) - 12,
        max(start[0], goal[0]) + 12,
        max(start[1], goal[1]) + 12,
    )
    kw = {"cell": 0.25, "clearance": 1.0, "margin": 0.8, "start_escape": 2.8}
    answers = []
    for planner in (grid_path, grid_path_plain):
        try:
            answers.append(("path", planner(start, goal, boulders, bounds, **kw)))
        except NavigationError as e:
            answers.append(("no_path", str(e)))
    assert answers[0] == answers[1]
