//! The grid planner for recovery paths (Gat 1991, 5.3.3: "a simple search algorithm searching a
//! discretization of the robot's configuration space", after a collision): A* over an
//! 8-connected grid where the boulders the robot believes in and the areas it has marked
//! impassable are grown by its half width. Cells within a further margin cost more, so the path
//! keeps its distance where it can; the path comes back pruned to the corners a straight line
//! cannot cut. Ground the robot has not scanned may cost more ([`Known`]): a gap in what vision
//! has seen of a line of shrubs is as likely closed as open, and the way over ground already
//! seen is the surer one.

use crate::error::{finite, positive, NavError};
use nalgebra::Point2;
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashSet};

/// The most cells the planner searches.
pub const MAX_CELLS: usize = 4_000_000;

/// A circle to keep out of (a boulder, or an area marked impassable).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Centre, m.
    pub center: Point2<f64>,
    /// Radius, m.
    pub radius: f64,
}

/// The search's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridParams {
    /// `[xmin, ymin, xmax, ymax]`, m.
    pub bounds: [f64; 4],
    /// Cell size, m.
    pub cell: f64,
    /// Grown by this (the robot's half width), an obstacle's cells are impassable.
    pub clearance: f64,
    /// Within this much more, cells cost `soft_cost` times as much.
    pub margin: f64,
    /// The cost factor of the margin's cells.
    pub soft_cost: f64,
    /// Impassable cells this near the start are passable (at the soft cost): the robot that
    /// has just bumped into something must be able to leave.
    pub start_escape: f64,
}

/// The ground the robot has scanned, as square cells of its own size (the camera record's,
/// `atlantis.navigation.aiming.ScannedAreas`), and what a grid cell outside it costs.
#[derive(Clone, Debug, PartialEq)]
pub struct Known {
    /// The side of a scanned cell, m.
    pub cell: f64,
    /// The scanned cells, `(floor(x / cell), floor(y / cell))`.
    pub cells: HashSet<(i64, i64)>,
    /// A grid cell whose centre is in no scanned cell costs this many times as much (at
    /// least 1, so the search's straight-line estimate stays a lower bound).
    pub unknown_cost: f64,
}

impl Known {
    fn holds(&self, p: &Point2<f64>) -> bool {
        let key = (
            (p.x / self.cell).floor() as i64,
            (p.y / self.cell).floor() as i64,
        );
        self.cells.contains(&key)
    }
}

#[derive(Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    cell: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Smallest f first; ties by the larger g, then the cell, so the order is total and
        // the search deterministic.
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

struct Grid {
    nx: usize,
    ny: usize,
    x0: f64,
    y0: f64,
    cell: f64,
    cost: Vec<f64>,
    // Cells outside every obstacle's soft margin (whatever the ground's cost): the pruned
    // path's straight lines keep to them.
    open: Vec<bool>,
}

impl Grid {
    fn center(&self, i: usize) -> Point2<f64> {
        let (ix, iy) = (i % self.nx, i / self.nx);
        Point2::new(
            self.x0 + (ix as f64 + 0.5) * self.cell,
            self.y0 + (iy as f64 + 0.5) * self.cell,
        )
    }

    fn index(&self, p: &Point2<f64>) -> Option<usize> {
        let ix = ((p.x - self.x0) / self.cell).floor();
        let iy = ((p.y - self.y0) / self.cell).floor();
        if ix < 0.0 || iy < 0.0 || ix >= self.nx as f64 || iy >= self.ny as f64 {
            return None;
        }
        Some(iy as usize * self.nx + ix as usize)
    }

    /// Whether the straight line between two points crosses only passable cells.
    fn clear_line(&self, a: &Point2<f64>, b: &Point2<f64>) -> bool {
        let n = ((b - a).norm() / (self.cell / 2.0)).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let p = a + (b - a) * (k as f64 / n as f64);
            match self.index(&p) {
                Some(i) => self.open[i],
                None => false,
            }
        })
    }
}

/// The grid's columns and rows, once the settings, the path's ends and `known` are checked.
fn grid_size(
    start: &Point2<f64>,
    goal: &Point2<f64>,
    params: &GridParams,
    known: Option<&Known>,
) -> Result<(usize, usize), NavError> {
    let [xmin, ymin, xmax, ymax] = params.bounds;
    for (v, what) in [
        (xmin, "xmin"),
        (ymin, "ymin"),
        (xmax, "xmax"),
        (ymax, "ymax"),
    ] {
        finite(v, what)?;
    }
    positive(params.cell, "the grid cell")?;
    positive(xmax - xmin, "the grid's width")?;
    positive(ymax - ymin, "the grid's height")?;
    for p in [start, goal] {
        finite(p.x, "a path end's x")?;
        finite(p.y, "a path end's y")?;
    }
    if let Some(k) = known {
        positive(k.cell, "the scanned cell")?;
        finite(k.unknown_cost, "the unknown ground's cost")?;
        if k.unknown_cost < 1.0 {
            // Below 1 the search's straight-line estimate would overestimate.
            return Err(NavError::NotPositive {
                what: "the unknown ground's cost less 1".into(),
                value: k.unknown_cost - 1.0,
            });
        }
    }
    let nx = ((xmax - xmin) / params.cell).ceil() as usize;
    let ny = ((ymax - ymin) / params.cell).ceil() as usize;
    let cells = nx.saturating_mul(ny);
    if cells > MAX_CELLS {
        return Err(NavError::GridTooLarge {
            cells,
            limit: MAX_CELLS,
        });
    }
    Ok((nx, ny))
}

/// A recovery path from `start` to `goal` around `obstacles`: its points, the start first and
/// the goal last.
pub fn plan_path(
    start: &Point2<f64>,
    goal: &Point2<f64>,
    obstacles: &[Obstacle],
    params: &GridParams,
) -> Result<Vec<Point2<f64>>, NavError> {
    plan_path_known(start, goal, obstacles, params, None)
}

/// [`plan_path`], with the ground outside `known`'s scanned cells costing its `unknown_cost`
/// times as much.
pub fn plan_path_known(
    start: &Point2<f64>,
    goal: &Point2<f64>,
    obstacles: &[Obstacle],
    params: &GridParams,
    known: Option<&Known>,
) -> Result<Vec<Point2<f64>>, NavError> {
    let (nx, ny) = grid_size(start, goal, params, known)?;
    let [xmin, ymin, ..] = params.bounds;
    let cells = nx * ny;
    // The cells' centres, a column's x and a row's y, computed once as `Grid::center` does.
    let xs: Vec<f64> = (0..nx)
        .map(|ix| xmin + (ix as f64 + 0.5) * params.cell)
        .collect();
    let ys: Vec<f64> = (0..ny)
        .map(|iy| ymin + (iy as f64 + 0.5) * params.cell)
        .collect();
    let mut grid = Grid {
        nx,
        ny,
        x0: xmin,
        y0: ymin,
        cell: params.cell,
        cost: vec![1.0; cells],
        open: vec![true; cells],
    };
    for o in obstacles {
        finite(o.center.x, "an obstacle's x")?;
        finite(o.center.y, "an obstacle's y")?;
        positive(o.radius, "an obstacle's radius")?;
        let hard = o.radius + params.clearance;
        let soft = hard + params.margin;
        let (lo, hi) = (
            o.center - nalgebra::Vector2::repeat(soft),
            o.center + nalgebra::Vector2::repeat(soft),
        );
        let ix0 = (((lo.x - xmin) / params.cell).floor().max(0.0)) as usize;
        let iy0 = (((lo.y - ymin) / params.cell).floor().max(0.0)) as usize;
        let ix1 = (((hi.x - xmin) / params.cell).ceil() as usize).min(nx);
        let iy1 = (((hi.y - ymin) / params.cell).ceil() as usize).min(ny);
        for (iy, &y) in ys.iter().enumerate().take(iy1).skip(iy0) {
            for (ix, &x) in xs.iter().enumerate().take(ix1).skip(ix0) {
                let i = iy * nx + ix;
                let d = (Point2::new(x, y) - o.center).norm();
                if d <= hard {
                    grid.cost[i] = f64::INFINITY;
                    grid.open[i] = false;
                } else if d <= soft {
                    if grid.cost[i] < params.soft_cost {
                        grid.cost[i] = params.soft_cost;
                    }
                    grid.open[i] = false;
                }
            }
        }
    }
    let s = grid.index(start).ok_or_else(|| NavError::NoPath {
        reason: "the start is outside the grid".into(),
    })?;
    let g = grid.index(goal).ok_or_else(|| NavError::NoPath {
        reason: "the goal is outside the grid".into(),
    })?;
    if grid.cost[g].is_infinite() {
        return Err(NavError::NoPath {
            reason: "the goal lies inside an obstacle".into(),
        });
    }
    // Let the robot out of the obstacle it has just met. A centre within `escape` of the start
    // is within it along each axis (a rounded distance is never below the rounded difference
    // along one axis), so only the cells of that square, one more each side, are looked at.
    let escape = params.start_escape;
    if escape >= 0.0 {
        let span = |c: f64, lo: f64, n: usize| {
            let a = ((c - escape - lo) / params.cell).floor() - 1.0;
            let b = ((c + escape - lo) / params.cell).ceil() + 1.0;
            (a.max(0.0) as usize, (b.max(0.0) as usize).min(n))
        };
        let (ix0, ix1) = span(start.x, xmin, nx);
        let (iy0, iy1) = span(start.y, ymin, ny);
        for (iy, &y) in ys.iter().enumerate().take(iy1).skip(iy0) {
            for (ix, &x) in xs.iter().enumerate().take(ix1).skip(ix0) {
                let i = iy * nx + ix;
                if grid.cost[i].is_infinite() && (Point2::new(x, y) - start).norm() <= escape {
                    grid.cost[i] = params.soft_cost;
                }
            }
        }
    }
    if let Some(k) = known {
        if k.unknown_cost > 1.0 {
            for i in 0..cells {
                if grid.cost[i].is_finite() && !k.holds(&grid.center(i)) {
                    grid.cost[i] *= k.unknown_cost;
                }
            }
        }
    }
    let cells_path = search(&grid, &xs, &ys, s, g).ok_or_else(|| NavError::NoPath {
        reason: "nothing connects the start to the goal".into(),
    })?;
    let mut raw: Vec<Point2<f64>> = cells_path.iter().map(|&i| grid.center(i)).collect();
    raw[0] = *start;
    if let Some(last) = raw.last_mut() {
        *last = *goal;
    }
    // Keep only the corners: from each kept point, the farthest point in clear line of sight
    // over cells of the base cost (so the soft margin is never cut across).
    let mut out = vec![raw[0]];
    let mut i = 0;
    while i + 1 < raw.len() {
        let mut j = i + 1;
        while j + 1 < raw.len() && grid.clear_line(&raw[i], &raw[j + 1]) {
            j += 1;
        }
        out.push(raw[j]);
        i = j;
    }
    Ok(out)
}

/// The eight moves: the column and row steps and the length in cells.
const STEPS: [(isize, isize, f64); 8] = [
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, std::f64::consts::SQRT_2),
    (1, -1, std::f64::consts::SQRT_2),
    (-1, 1, std::f64::consts::SQRT_2),
    (-1, -1, std::f64::consts::SQRT_2),
];

/// The search expands this many cells for each cell the flood grows: often enough that a
/// goal shut in is proved long before the search has exhausted the start's side, seldom
/// enough that the flood costs little when there is a path (the usual answer).
const EXPANSIONS_PER_FLOOD: usize = 2;

/// The neighbour of cell `(x, y)` a step `(dx, dy)` away, if it is on the grid: its index,
/// column and row.
#[inline]
fn neighbour(
    grid: &Grid,
    x: usize,
    y: usize,
    dx: isize,
    dy: isize,
) -> Option<(usize, usize, usize)> {
    let nx = x.wrapping_add_signed(dx);
    let ny = y.wrapping_add_signed(dy);
    // Lazily: off the grid's edge a coordinate has wrapped, and its index would overflow.
    (nx < grid.nx && ny < grid.ny).then(|| (ny * grid.nx + nx, nx, ny))
}

/// A* from cell `s` to cell `g` over the passable cells: the cells of the cheapest path, `s`
/// first, or `None` if nothing connects them.
///
/// Beside the search, a breadth-first flood grows the goal's side of the passable cells, a
/// cell for every few cells the search expands. If it runs out before meeting the start or a
/// cell the search has reached, nothing connects the two, and that is proved without the
/// search exhausting all it can reach from the start (the costly answer when the goal is shut
/// in). The flood only ever ends the search with "no path", which the search would also
/// reach, so the path (and its ties) is the plain A*'s.
fn search(grid: &Grid, xs: &[f64], ys: &[f64], s: usize, g: usize) -> Option<Vec<usize>> {
    let (nx, ny, cells) = (grid.nx, grid.ny, grid.cost.len());
    let goal_c = Point2::new(xs[g % nx], ys[g / nx]);
    let h = |x: usize, y: usize| (Point2::new(xs[x], ys[y]) - goal_c).norm();
    // A step's length in metres, as `len * cell` (the cost a step adds is that times the
    // cell's cost), and its offset in the cells' order.
    let steps: [(isize, isize, f64, isize); 8] =
        STEPS.map(|(dx, dy, len)| (dx, dy, len * grid.cell, dy * nx as isize + dx));
    let mut best = vec![f64::INFINITY; cells];
    let mut came = vec![u32::MAX; cells];
    let mut open = BinaryHeap::new();
    best[s] = 0.0;
    open.push(Open {
        f: h(s % nx, s / nx),
        g: 0.0,
        cell: s,
    });
    // The flood: the cells it has reached, and its queue (`flood[head..]` still to grow).
    let mut flooded = vec![false; cells];
    let mut flood: Vec<u32> = vec![g as u32];
    flooded[g] = true;
    let mut head = 0;
    // Whether the flood still runs: it stops once it has met the search's side.
    let mut flooding = true;
    let mut expanded = 0usize;
    let mut reached = false;
    while let Some(Open { g: gc, cell, .. }) = open.pop() {
        if gc > best[cell] {
            continue;
        }
        if cell == g {
            reached = true;
            break;
        }
        let (cx, cy) = (cell % nx, cell / nx);
        // Away from the grid's edge every neighbour is on it.
        let inside = cx > 0 && cy > 0 && cx + 1 < nx && cy + 1 < ny;
        for (dx, dy, step, offset) in steps {
            let (j, x, y) = if inside {
                (
                    cell.wrapping_add_signed(offset),
                    cx.wrapping_add_signed(dx),
                    cy.wrapping_add_signed(dy),
                )
            } else {
                match neighbour(grid, cx, cy, dx, dy) {
                    Some(n) => n,
                    None => continue,
                }
            };
            let c = grid.cost[j];
            if c.is_infinite() {
                continue;
            }
            let ng = gc + step * c;
            if ng < best[j] {
                best[j] = ng;
                came[j] = cell as u32;
                if flooding && flooded[j] {
                    flooding = false;
                }
                open.push(Open {
                    f: ng + h(x, y),
                    g: ng,
                    cell: j,
                });
            }
        }
        expanded += 1;
        if flooding && expanded.is_multiple_of(EXPANSIONS_PER_FLOOD) {
            let Some(&q) = flood.get(head) else {
                // The goal's side is all flooded and the start is not on it.
                return None;
            };
            head += 1;
            let q = q as usize;
            let (qx, qy) = (q % nx, q / nx);
            for (dx, dy, _, _) in steps {
                let Some((j, _, _)) = neighbour(grid, qx, qy, dx, dy) else {
                    continue;
                };
                // A cell the search has reached (the start among them, passable or not):
                // the two sides meet, so there is a path and the search will find it.
                if best[j].is_finite() {
                    flooding = false;
                    break;
                }
                if !flooded[j] && grid.cost[j].is_finite() {
                    flooded[j] = true;
                    flood.push(j as u32);
                }
            }
        }
    }
    if !reached {
        return None;
    }
    let mut cells_path = vec![g];
    while let Some(&last) = cells_path.last() {
        if last == s {
            break;
        }
        cells_path.push(came[last] as usize);
    }
    cells_path.reverse();
    Some(cells_path)
}

/// [`plan_path_known`] searched the plain way, as it was before the search was made faster
/// (the start's escape looked for over every cell, no flood from the goal): the reference the
/// tests hold the fast search to, answer for answer, and the benchmark's baseline.
pub fn plan_path_plain(
    start: &Point2<f64>,
    goal: &Point2<f64>,
    obstacles: &[Obstacle],
    params: &GridParams,
    known: Option<&Known>,
) -> Result<Vec<Point2<f64>>, NavError> {
    let (nx, ny) = grid_size(start, goal, params, known)?;
    let [xmin, ymin, ..] = params.bounds;
    let cells = nx * ny;
    let mut grid = Grid {
        nx,
        ny,
        x0: xmin,
        y0: ymin,
        cell: params.cell,
        cost: vec![1.0; cells],
        open: vec![true; cells],
    };
    for o in obstacles {
        finite(o.center.x, "an obstacle's x")?;
        finite(o.center.y, "an obstacle's y")?;
        positive(o.radius, "an obstacle's radius")?;
        let hard = o.radius + params.clearance;
        let soft = hard + params.margin;
        let (lo, hi) = (
            o.center - nalgebra::Vector2::repeat(soft),
            o.center + nalgebra::Vector2::repeat(soft),
        );
        let ix0 = (((lo.x - xmin) / params.cell).floor().max(0.0)) as usize;
        let iy0 = (((lo.y - ymin) / params.cell).floor().max(0.0)) as usize;
        let ix1 = (((hi.x - xmin) / params.cell).ceil() as usize).min(nx);
        let iy1 = (((hi.y - ymin) / params.cell).ceil() as usize).min(ny);
        for iy in iy0..iy1 {
            for ix in ix0..ix1 {
                let i = iy * nx + ix;
                let d = (grid.center(i) - o.center).norm();
                if d <= hard {
                    grid.cost[i] = f64::INFINITY;
                    grid.open[i] = false;
                } else if d <= soft {
                    if grid.cost[i] < params.soft_cost {
                        grid.cost[i] = params.soft_cost;
                    }
                    grid.open[i] = false;
                }
            }
        }
    }
    let s = grid.index(start).ok_or_else(|| NavError::NoPath {
        reason: "the start is outside the grid".into(),
    })?;
    let g = grid.index(goal).ok_or_else(|| NavError::NoPath {
        reason: "the goal is outside the grid".into(),
    })?;
    if grid.cost[g].is_infinite() {
        return Err(NavError::NoPath {
            reason: "the goal lies inside an obstacle".into(),
        });
    }
    // Let the robot out of the obstacle it has just met.
    let escape = params.start_escape;
    for i in 0..cells {
        if grid.cost[i].is_infinite() && (grid.center(i) - start).norm() <= escape {
            grid.cost[i] = params.soft_cost;
        }
    }
    if let Some(k) = known {
        if k.unknown_cost > 1.0 {
            for i in 0..cells {
                if grid.cost[i].is_finite() && !k.holds(&grid.center(i)) {
                    grid.cost[i] *= k.unknown_cost;
                }
            }
        }
    }
    let goal_c = grid.center(g);
    let h = |i: usize| (grid.center(i) - goal_c).norm();
    let mut best = vec![f64::INFINITY; cells];
    let mut came = vec![usize::MAX; cells];
    let mut open = BinaryHeap::new();
    best[s] = 0.0;
    open.push(Open {
        f: h(s),
        g: 0.0,
        cell: s,
    });
    const STEPS: [(i64, i64, f64); 8] = [
        (1, 0, 1.0),
        (-1, 0, 1.0),
        (0, 1, 1.0),
        (0, -1, 1.0),
        (1, 1, std::f64::consts::SQRT_2),
        (1, -1, std::f64::consts::SQRT_2),
        (-1, 1, std::f64::consts::SQRT_2),
        (-1, -1, std::f64::consts::SQRT_2),
    ];
    let mut reached = false;
    while let Some(Open { g: gc, cell, .. }) = open.pop() {
        if gc > best[cell] {
            continue;
        }
        if cell == g {
            reached = true;
            break;
        }
        let (cx, cy) = ((cell % nx) as i64, (cell / nx) as i64);
        for (dx, dy, len) in STEPS {
            let (x, y) = (cx + dx, cy + dy);
            if x < 0 || y < 0 || x >= nx as i64 || y >= ny as i64 {
                continue;
            }
            let j = y as usize * nx + x as usize;
            let c = grid.cost[j];
            if c.is_infinite() {
                continue;
            }
            let ng = gc + len * params.cell * c;
            if ng < best[j] {
                best[j] = ng;
                came[j] = cell;
                open.push(Open {
                    f: ng + h(j),
                    g: ng,
                    cell: j,
                });
            }
        }
    }
    if !reached {
        return Err(NavError::NoPath {
            reason: "nothing connects the start to the goal".into(),
        });
    }
    let mut cells_path = vec![g];
    while let Some(&last) = cells_path.last() {
        if last == s {
            break;
        }
        cells_path.push(came[last]);
    }
    cells_path.reverse();
    let mut raw: Vec<Point2<f64>> = cells_path.iter().map(|&i| grid.center(i)).collect();
    raw[0] = *start;
    if let Some(last) = raw.last_mut() {
        *last = *goal;
    }
    // Keep only the corners: from each kept point, the farthest point in clear line of sight
    // over cells of the base cost (so the soft margin is never cut across).
    let mut out = vec![raw[0]];
    let mut i = 0;
    while i + 1 < raw.len() {
        let mut j = i + 1;
        while j + 1 < raw.len() && grid.clear_line(&raw[i], &raw[j + 1]) {
            j += 1;
        }
        out.push(raw[j]);
        i = j;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> GridParams {
        GridParams {
            bounds: [-10.0, -10.0, 10.0, 10.0],
            cell: 0.25,
            clearance: 0.8,
            margin: 0.5,
            soft_cost: 4.0,
            start_escape: 1.5,
        }
    }

    /// A small deterministic generator for the scenes below (xorshift64*).
    struct Rng(u64);

    impl Rng {
        fn unit(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn between(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
    }

    #[test]
    fn the_fast_search_answers_as_the_reference_on_random_scenes() {
        // Scattered boulders, rings that shut the goal or the start in, starts inside a
        // boulder (let out or not), goals inside one, and unscanned ground: every answer and
        // every error the same as the reference's.
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let (mut paths, mut no_paths) = (0, 0);
        for case in 0..400 {
            let mut p = params();
            p.bounds = [
                rng.between(-12.0, -6.0),
                rng.between(-12.0, -6.0),
                rng.between(6.0, 12.0),
                rng.between(6.0, 12.0),
            ];
            p.cell = [0.25, 0.3, 0.5][case % 3];
            p.start_escape = [1.5, 0.0, -1.0, 4.0][case % 4];
            let start = Point2::new(rng.between(-5.0, 5.0), rng.between(-5.0, 5.0));
            let goal = Point2::new(rng.between(-5.0, 5.0), rng.between(-5.0, 5.0));
            let mut obstacles: Vec<Obstacle> = (0..(case % 30))
                .map(|_| Obstacle {
                    center: Point2::new(rng.between(-8.0, 8.0), rng.between(-8.0, 8.0)),
                    radius: rng.between(0.1, 1.5),
                })
                .collect();
            if case % 5 == 1 {
                // A ring round the goal or the start, sometimes with a gap.
                let centre = if case % 2 == 0 { goal } else { start };
                let radius = rng.between(2.0, 4.0);
                let gap = (rng.unit() * 3.0) as usize;
                obstacles.extend((gap..24).map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 24.0;
                    Obstacle {
                        center: centre + nalgebra::Vector2::new(a.cos(), a.sin()) * radius,
                        radius: 0.6,
                    }
                }));
            }
            if case % 7 == 3 {
                obstacles.push(Obstacle {
                    center: start,
                    radius: 1.0,
                });
            }
            let known = (case % 6 == 5).then(|| Known {
                cell: 1.5,
                cells: (-8..8)
                    .flat_map(|i| (-8..8).map(move |j| (i, j)))
                    .filter(|&(i, j)| (i * 7 + j * 3) % 4 != 0)
                    .collect(),
                unknown_cost: 3.0,
            });
            let fast = plan_path_known(&start, &goal, &obstacles, &p, known.as_ref());
            let slow = plan_path_plain(&start, &goal, &obstacles, &p, known.as_ref());
            assert_eq!(fast, slow, "case {case}");
            match fast {
                Ok(_) => paths += 1,
                Err(_) => no_paths += 1,
            }
        }
        // Both kinds of answer were put to the test.
        assert!(
            paths > 100 && no_paths > 50,
            "{paths} paths, {no_paths} none"
        );
    }

    #[test]
    fn the_path_goes_round_an_obstacle_and_keeps_clear_of_it() {
        let obstacles = [Obstacle {
            center: Point2::new(0.0, 0.0),
            radius: 2.0,
        }];
        let path = plan_path(
            &Point2::new(-6.0, 0.0),
            &Point2::new(6.0, 0.0),
            &obstacles,
            &params(),
        )
        .unwrap();
        assert_eq!(path[0], Point2::new(-6.0, 0.0));
        assert_eq!(*path.last().unwrap(), Point2::new(6.0, 0.0));
        assert!(path.len() >= 3);
        for w in path.windows(2) {
            for k in 0..=50 {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / 50.0);
                assert!(p.coords.norm() > 2.0 + 0.8 - 0.25 * 1.5, "{p}");
            }
        }
    }

    #[test]
    fn a_robot_against_an_obstacle_can_leave_it() {
        let obstacles = [Obstacle {
            center: Point2::new(1.0, 0.0),
            radius: 0.5,
        }];
        let path = plan_path(
            &Point2::new(0.0, 0.0),
            &Point2::new(6.0, 0.0),
            &obstacles,
            &params(),
        )
        .unwrap();
        assert_eq!(*path.last().unwrap(), Point2::new(6.0, 0.0));
    }

    #[test]
    fn unscanned_ground_costs_more_so_the_way_over_seen_ground_is_taken() {
        // A wall across x = 0 from y = -8 to 8 with a gap at y = 0..2 that nobody has seen:
        // the straight way goes through the gap; with the gap's ground unscanned and every
        // other cell scanned, round the wall's south end instead.
        let wall: Vec<Obstacle> = (-8..=8)
            .filter(|&k| !(0..=1).contains(&k))
            .map(|k| Obstacle {
                center: Point2::new(0.0, k as f64),
                radius: 0.5,
            })
            .collect();
        let mut p = params();
        p.bounds = [-12.0, -12.0, 12.0, 12.0];
        p.clearance = 0.5;
        p.margin = 0.2;
        let (start, goal) = (Point2::new(-5.0, 1.0), Point2::new(5.0, 1.0));
        let through = plan_path(&start, &goal, &wall, &p).unwrap();
        let crosses_gap = |path: &[Point2<f64>]| {
            path.windows(2).any(|w| {
                let t = -w[0].x / (w[1].x - w[0].x);
                (0.0..=1.0).contains(&t) && (w[0].y + t * (w[1].y - w[0].y)).abs() < 3.0
            })
        };
        assert!(crosses_gap(&through), "{through:?}");
        let cells: HashSet<(i64, i64)> = (-12..12)
            .flat_map(|i| (-12..12).map(move |j| (i, j)))
            .filter(|&(i, j)| !((-3..3).contains(&i) && (-2..4).contains(&j)))
            .collect();
        let mut known = Known {
            cell: 1.0,
            cells,
            unknown_cost: 1.0,
        };
        let same = plan_path_known(&start, &goal, &wall, &p, Some(&known)).unwrap();
        assert_eq!(same, through);
        known.unknown_cost = 4.0;
        let round = plan_path_known(&start, &goal, &wall, &p, Some(&known)).unwrap();
        assert!(!crosses_gap(&round), "{round:?}");
        assert!(round.iter().any(|q| q.y.abs() > 8.0), "{round:?}");
        known.unknown_cost = 0.5;
        let e = plan_path_known(&start, &goal, &wall, &p, Some(&known)).unwrap_err();
        assert_eq!(e.code(), "not_positive");
        assert!(e.to_string().contains("unknown ground"), "{e}");
    }

    #[test]
    fn a_way_along_the_grids_edge_is_searched_without_overflow() {
        // A wall from the top of the grid down to 0.7 m above its bottom edge: the only way
        // is along the bottom row, whose cells have neighbours off the grid (their indices
        // were computed, and overflowed, before the bounds were checked).
        let wall: Vec<Obstacle> = (-8..=10)
            .map(|k| Obstacle {
                center: Point2::new(0.0, k as f64),
                radius: 0.5,
            })
            .collect();
        let (start, goal) = (Point2::new(-5.0, -9.9), Point2::new(5.0, -9.9));
        for plan in [plan_path_known, plan_path_plain] {
            let path = plan(&start, &goal, &wall, &params(), None).unwrap();
            assert!(path.iter().all(|p| p.y < -9.0), "{path:?}");
        }
    }

    #[test]
    fn no_path_and_bad_grids_are_errors() {
        let ring: Vec<Obstacle> = (0..24)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                Obstacle {
                    center: Point2::new(6.0 * a.cos(), 6.0 * a.sin()),
                    radius: 1.0,
                }
            })
            .collect();
        let e = plan_path(&Point2::origin(), &Point2::new(9.0, 0.0), &ring, &params()).unwrap_err();
        assert_eq!(e.code(), "no_path");
        let mut p = params();
        p.cell = 0.001;
        assert_eq!(
            plan_path(&Point2::origin(), &Point2::new(1.0, 0.0), &[], &p)
                .unwrap_err()
                .code(),
            "grid_too_large"
        );
        let inside = [Obstacle {
            center: Point2::new(5.0, 0.0),
            radius: 1.0,
        }];
        assert_eq!(
            plan_path(
                &Point2::origin(),
                &Point2::new(5.0, 0.0),
                &inside,
                &params()
            )
            .unwrap_err()
            .code(),
            "no_path"
        );
    }
}
