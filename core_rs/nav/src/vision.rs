//! The vision mapper's hot kernels (Gat 1991, 5.3.4): grouping a frame's world points into
//! boulders on a grid, and fitting a circle to each group as stereo sees it, the near side
//! along the lines of sight.
//!
//! `atlantis.deliberative.vision` keeps the mapper (belief, rescans, naming) in Python and
//! calls these for the work that grows with the points; its NumPy versions of the same two
//! functions are the reference the tests compare these with. The steps and their order follow
//! the NumPy code, so the answers agree to rounding.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt;

/// A circle `(x, y, radius)`, metres.
pub type Circle = (f64, f64, f64);

/// What the vision kernels refuse.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum VisionError {
    /// A fit was given no points (`no_points`).
    NoPoints,
    /// Two inputs that go together have different lengths (`length_mismatch`).
    LengthMismatch {
        /// Which input, e.g. "weights".
        what: &'static str,
        /// Its length.
        got: usize,
        /// The points' count.
        expected: usize,
    },
    /// A size that must be positive was not (`not_positive`).
    NotPositive {
        /// Which input.
        what: &'static str,
        /// The value given.
        value: f64,
    },
}

impl VisionError {
    /// The stable code of this error.
    pub fn code(&self) -> &'static str {
        match self {
            VisionError::NoPoints => "no_points",
            VisionError::LengthMismatch { .. } => "length_mismatch",
            VisionError::NotPositive { .. } => "not_positive",
        }
    }
}

impl fmt::Display for VisionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VisionError::NoPoints => write!(f, "a circle fit needs at least one point"),
            VisionError::LengthMismatch {
                what,
                got,
                expected,
            } => write!(f, "{what} has {got} entries for {expected} points"),
            VisionError::NotPositive { what, value } => {
                write!(f, "{what} must be positive, not {value}")
            }
        }
    }
}

impl std::error::Error for VisionError {}

/// The parameters of a fit: the radii it may give and its iteration cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitParams {
    /// The smallest radius a fit returns (m).
    pub min_radius: f64,
    /// The largest radius a fit returns (m).
    pub max_radius: f64,
    /// The most Gauss-Newton or Levenberg-Marquardt steps a stage takes.
    pub iterations: usize,
}

impl FitParams {
    fn check(&self) -> Result<(), VisionError> {
        if self.min_radius.is_nan() || self.min_radius <= 0.0 {
            return Err(VisionError::NotPositive {
                what: "min_radius",
                value: self.min_radius,
            });
        }
        if self.max_radius.is_nan() || self.max_radius < self.min_radius {
            return Err(VisionError::NotPositive {
                what: "max_radius - min_radius",
                value: self.max_radius - self.min_radius,
            });
        }
        Ok(())
    }

    fn clamp(&self, c: Circle) -> Circle {
        (c.0, c.1, c.2.max(self.min_radius).min(self.max_radius))
    }
}

/// A hasher for grid cells: two `i64`s mixed by multiply-rotate, much cheaper than the
/// default SipHash for the flood fill's many lookups (the keys are not chosen by anyone
/// hostile, so its resistance to collision attacks is not needed).
#[derive(Default, Clone, Copy)]
struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_i64(&mut self, value: i64) {
        self.write_u64(value as u64);
    }

    fn write_u64(&mut self, value: u64) {
        self.0 = (self.0.rotate_left(5) ^ value).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type CellMap = HashMap<(i64, i64), usize, std::hash::BuildHasherDefault<CellHasher>>;

/// The points of each 8-connected group of occupied `cell`-metre grid cells, as ascending
/// indices into `xy`, the groups in the order of their first cells (cells sorted by column,
/// then row).
pub fn clusters(xy: &[[f64; 2]], cell: f64) -> Result<Vec<Vec<usize>>, VisionError> {
    if cell.is_nan() || cell <= 0.0 {
        return Err(VisionError::NotPositive {
            what: "cell",
            value: cell,
        });
    }
    let cells: Vec<(i64, i64)> = xy
        .iter()
        .map(|p| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64))
        .collect();
    // The points in the order of their cells: the distinct cells, sorted, and each point's
    // cell's place among them, without a lookup a point.
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_unstable_by_key(|&p| cells[p]);
    let mut keys: Vec<(i64, i64)> = Vec::new();
    let mut key_of = vec![0usize; cells.len()];
    for &p in &order {
        if keys.last() != Some(&cells[p]) {
            keys.push(cells[p]);
        }
        key_of[p] = keys.len() - 1;
    }
    let mut index = CellMap::with_capacity_and_hasher(keys.len(), Default::default());
    for (k, &c) in keys.iter().enumerate() {
        index.insert(c, k);
    }
    let mut label = vec![usize::MAX; keys.len()];
    let mut groups = 0;
    let mut todo = Vec::new();
    for k in 0..keys.len() {
        if label[k] != usize::MAX {
            continue;
        }
        label[k] = groups;
        todo.push(k);
        while let Some(m) = todo.pop() {
            let (i, j) = keys[m];
            for di in -1..=1 {
                for dj in -1..=1 {
                    if let Some(&nb) = index.get(&(i + di, j + dj)) {
                        if label[nb] == usize::MAX {
                            label[nb] = groups;
                            todo.push(nb);
                        }
                    }
                }
            }
        }
        groups += 1;
    }
    let mut out = vec![Vec::new(); groups];
    for (p, &k) in key_of.iter().enumerate() {
        out[label[k]].push(p);
    }
    Ok(out)
}

/// A cluster's points with what its belief needs: how many distinct frames saw them and
/// the newest of those frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// The points' indices, ascending.
    pub members: Vec<usize>,
    /// The distinct frames among them.
    pub frames: usize,
    /// The newest frame among them.
    pub newest: i64,
}

/// [`clusters`] with each group's frames counted (`frame` is each point's frame number).
pub fn clusters_seen(
    xy: &[[f64; 2]],
    frame: &[i64],
    cell: f64,
) -> Result<Vec<Cluster>, VisionError> {
    if frame.len() != xy.len() {
        return Err(VisionError::LengthMismatch {
            what: "frame",
            got: frame.len(),
            expected: xy.len(),
        });
    }
    Ok(clusters(xy, cell)?
        .into_iter()
        .map(|members| {
            let mut seen: Vec<i64> = members.iter().map(|&i| frame[i]).collect();
            // The mapper keeps its points in the order they came, so a cluster's frames
            // usually run in order already: then no sort is needed to count them.
            if !seen.windows(2).all(|w| w[0] <= w[1]) {
                seen.sort_unstable();
            }
            seen.dedup();
            let newest = seen.last().copied().unwrap_or(i64::MIN);
            Cluster {
                members,
                frames: seen.len(),
                newest,
            }
        })
        .collect())
}

/// The limits a mapper's state is held to (see `BoulderMapper._bound`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundParams {
    /// The grid cell points are grouped by (m).
    pub cell: f64,
    /// The most points a cluster keeps.
    pub cluster_points: usize,
    /// The distinct frames a cluster needs to be believed.
    pub min_frames: usize,
    /// How many frames an unbelieved cluster is kept without a new point.
    pub patience: i64,
    /// The number of the newest frame.
    pub newest_frame: i64,
}

/// The state after [`bound`]: the points kept (ascending indices; `None` when every point
/// is), and the clusters of the kept points, as [`clusters_seen`] groups them, with indices
/// among the kept points.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounded {
    /// The points kept, or `None` for all of them.
    pub kept: Option<Vec<usize>>,
    /// The kept points' clusters.
    pub groups: Vec<Cluster>,
}

/// The mapper's state held to its bound in one call: the points grouped, each unbelieved
/// cluster with no new point for `patience` frames dropped, each cluster over
/// `cluster_points` cut to its [`choose`]n points, and the points that are left grouped
/// again (a cut can split a cluster), as `BoulderMapper._bound` followed by `_groups` does
/// it in NumPy.
pub fn bound(
    xy: &[[f64; 2]],
    frame: &[i64],
    sigma: &[f64],
    seq: &[i64],
    params: &BoundParams,
) -> Result<Bounded, VisionError> {
    for (what, got) in [("sigma", sigma.len()), ("seq", seq.len())] {
        if got != xy.len() {
            return Err(VisionError::LengthMismatch {
                what,
                got,
                expected: xy.len(),
            });
        }
    }
    let groups = clusters_seen(xy, frame, params.cell)?;
    let mut keep = vec![true; xy.len()];
    let mut cut = false;
    for g in &groups {
        if g.frames < params.min_frames && params.newest_frame - g.newest >= params.patience {
            for &i in &g.members {
                keep[i] = false;
            }
            cut = true;
        } else if g.members.len() > params.cluster_points {
            for &i in &g.members {
                keep[i] = false;
            }
            for i in choose(&g.members, sigma, seq, params.cluster_points) {
                keep[i] = true;
            }
            cut = true;
        }
    }
    if !cut {
        return Ok(Bounded { kept: None, groups });
    }
    let kept: Vec<usize> = (0..xy.len()).filter(|&i| keep[i]).collect();
    let left: Vec<[f64; 2]> = kept.iter().map(|&i| xy[i]).collect();
    let left_frames: Vec<i64> = kept.iter().map(|&i| frame[i]).collect();
    let groups = clusters_seen(&left, &left_frames, params.cell)?;
    Ok(Bounded {
        kept: Some(kept),
        groups,
    })
}

/// At most `limit` of a cluster's `members` (ascending), as `BoulderMapper._choose` picks
/// them: half the ones with the smallest `sigma` (ties to the latest `seq`), and of the rest
/// an even spread in order, the positions NumPy's `linspace` truncated would give.
pub fn choose(members: &[usize], sigma: &[f64], seq: &[i64], limit: usize) -> Vec<usize> {
    let n = members.len();
    if n <= limit {
        return members.to_vec();
    }
    let best = limit / 2;
    // As NumPy's (stable) lexsort orders them: by sigma, then the latest arrival first, then
    // by place; the keys gathered once, so that the sort compares them in place.
    let mut order: Vec<(f64, i64, usize)> = members
        .iter()
        .enumerate()
        .map(|(k, &i)| (sigma[i], -seq[i], k))
        .collect();
    let by_key = |a: &(f64, i64, usize), b: &(f64, i64, usize)| {
        a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
    };
    if best > 0 {
        order.select_nth_unstable_by(best - 1, by_key);
    }
    let mut keep = vec![false; n];
    for &(_, _, k) in &order[..best] {
        keep[k] = true;
    }
    let mut rest: Vec<usize> = order[best..].iter().map(|&(_, _, k)| k).collect();
    rest.sort_unstable();
    let count = limit - best;
    if count == 1 {
        keep[rest[0]] = true;
    } else if count > 1 {
        let last = rest.len() - 1;
        let step = last as f64 / (count - 1) as f64;
        for k in 0..count - 1 {
            keep[rest[(k as f64 * step) as usize]] = true;
        }
        keep[rest[last]] = true;
    }
    (0..n).filter(|&k| keep[k]).map(|k| members[k]).collect()
}

/// An angle into [-pi, pi) as the mapper's NumPy code wraps one, `(a + pi) % (2 pi) - pi`,
/// with NumPy's floored remainder (the sign of the divisor, +0 for an exact multiple).
fn wrap(a: f64) -> f64 {
    let turn = 2.0 * PI;
    let m = (a + PI) % turn;
    let m = if m == 0.0 {
        0.0
    } else if m < 0.0 {
        m + turn
    } else {
        m
    };
    m - PI
}

/// Where a frame looks: the head's `pan` (rad, from the heading), its field of view `fov` and
/// the width of a bin of bearings (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The head's pan from the robot's heading (rad).
    pub pan: f64,
    /// The horizontal field of view (rad).
    pub fov: f64,
    /// How wide a bin of bearings is (rad).
    pub width: f64,
    /// How many bins span the view.
    pub bins: usize,
}

impl View {
    /// The nearest range the frame saw in each bin, padded with one bin either side (inf
    /// where it saw nothing), from its points `local` (robot frame) and their `ranges`.
    fn nearest(&self, local: &[[f64; 2]], ranges: &[f64]) -> Vec<f64> {
        let mut nearest = vec![f64::INFINITY; self.bins + 2];
        for (p, &r) in local.iter().zip(ranges) {
            let bearing = wrap(p[1].atan2(p[0]) - self.pan);
            let k = ((bearing + self.fov / 2.0) / self.width).floor() as i64 + 1;
            if k >= 1 && k <= self.bins as i64 {
                let slot = &mut nearest[k as usize];
                *slot = slot.min(r);
            }
        }
        nearest
    }
}

/// What a rescan needs besides the frame: the robot's estimated pose, how far an empty
/// column counts as seen empty, the nearest range kept and the range noise per metre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rescan {
    /// The robot's estimated pose (x, y, heading).
    pub pose: [f64; 3],
    /// How far (m) a column that shows nothing counts as seen empty.
    pub clear_range: f64,
    /// Points nearer than this (m) are not judged.
    pub min_range: f64,
    /// Range noise per metre of range.
    pub noise: f64,
}

/// The kept points (world `xy`, range errors `sigma`) that a frame (its points `local` in
/// the robot frame, `ranges`) shows to be empty space, ascending, as
/// `BoulderMapper._rescan` finds them: in view, and in front of what the frame saw along the
/// same bearing by three sigmas of the two errors, or within `clear_range` where it saw
/// nothing.
pub fn rescan(
    local: &[[f64; 2]],
    ranges: &[f64],
    xy: &[[f64; 2]],
    sigma: &[f64],
    view: &View,
    how: &Rescan,
) -> Result<Vec<usize>, VisionError> {
    if ranges.len() != local.len() {
        return Err(VisionError::LengthMismatch {
            what: "ranges",
            got: ranges.len(),
            expected: local.len(),
        });
    }
    if sigma.len() != xy.len() {
        return Err(VisionError::LengthMismatch {
            what: "sigma",
            got: sigma.len(),
            expected: xy.len(),
        });
    }
    if view.bins == 0 || view.width.is_nan() || view.width <= 0.0 {
        return Err(VisionError::NotPositive {
            what: "width",
            value: view.width,
        });
    }
    let [x, y, heading] = how.pose;
    let direction = heading + view.pan;
    let nearest = view.nearest(local, ranges);
    // A bin is judged by itself and its neighbours (a column lost to myopia at a boulder's
    // edge must not make the edge look empty).
    let guard: Vec<f64> = (0..view.bins)
        .map(|k| nearest[k].min(nearest[k + 1]).min(nearest[k + 2]))
        .collect();
    let farthest = nearest
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let reach = how
        .clear_range
        .max(if farthest.is_finite() { farthest } else { 0.0 });
    let half = view.fov / 2.0 - view.width / 2.0;
    let mut gone = Vec::new();
    for (i, (p, &own)) in xy.iter().zip(sigma).enumerate() {
        let (dx, dy) = (p[0] - x, p[1] - y);
        if !(dx.abs() <= reach && dy.abs() <= reach) {
            continue;
        }
        let rho = dx.hypot(dy);
        let rel = wrap(dy.atan2(dx) - direction);
        if !(rel.abs() <= half && rho >= how.min_range) {
            continue;
        }
        let kb = ((rel + view.fov / 2.0) / view.width).floor() as i64;
        let hit = guard[kb.clamp(0, view.bins as i64 - 1) as usize];
        let empty = if hit.is_finite() {
            rho + 3.0 * own.hypot(how.noise * hit) < hit
        } else {
            rho + 3.0 * own <= how.clear_range
        };
        if empty {
            gone.push(i);
        }
    }
    Ok(gone)
}

/// Which of a frame's `kept` points (robot frame, `kept_ranges`) may lie where their
/// boulder's silhouette is cut rather than ended, as `BoulderMapper._silhouette_cut` finds
/// them: in a column at the edge of the view, or (with `occlusion_step` >= 0) beside a column
/// where the frame (`every` point, `ranges`; `view.width` a column) saw something nearer by
/// more than `occlusion_step` and three of the point's sigmas.
pub fn silhouette_cut(
    every: &[[f64; 2]],
    ranges: &[f64],
    kept: &[[f64; 2]],
    kept_ranges: &[f64],
    view: &View,
    occlusion_step: f64,
    noise: f64,
) -> Result<Vec<bool>, VisionError> {
    for (what, got, expected) in [
        ("ranges", ranges.len(), every.len()),
        ("kept_ranges", kept_ranges.len(), kept.len()),
    ] {
        if got != expected {
            return Err(VisionError::LengthMismatch {
                what,
                got,
                expected,
            });
        }
    }
    if view.bins == 0 || view.width.is_nan() || view.width <= 0.0 {
        return Err(VisionError::NotPositive {
            what: "column",
            value: view.width,
        });
    }
    let bearings: Vec<f64> = kept
        .iter()
        .map(|p| wrap(p[1].atan2(p[0]) - view.pan))
        .collect();
    let mut out: Vec<bool> = bearings
        .iter()
        .map(|b| b.abs() >= view.fov / 2.0 - view.width)
        .collect();
    if occlusion_step < 0.0 || kept.is_empty() {
        return Ok(out);
    }
    let nearest = view.nearest(every, ranges);
    for ((cut, &bearing), &range) in out.iter_mut().zip(&bearings).zip(kept_ranges) {
        let own = ((bearing + view.fov / 2.0) / view.width).floor() as i64 + 1;
        let own = own.clamp(1, view.bins as i64) as usize;
        let beside = nearest[own - 1].min(nearest[own + 1]);
        let sigma = (noise * range).max(0.01);
        if beside < range - occlusion_step - 3.0 * sigma {
            *cut = true;
        }
    }
    Ok(out)
}

/// How a margin is reckoned (see `atlantis.deliberative.vision.boulder_margin`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarginParams {
    /// The angle between two of a frame's columns (rad).
    pub column: f64,
    /// How many sigmas a range is good to.
    pub sigmas: f64,
    /// The percentile of the points' reach that counts as evidence outside.
    pub share: f64,
    /// How far a boulder cut by the view or a wall cut may go on beyond (m).
    pub cut_reach: f64,
    /// The farthest from the circle's centre a wall piece's cluster mates count (m).
    pub wall_length: f64,
    /// How many times as deep as wide a boulder seen from one side may be.
    pub depth_ratio: f64,
    /// The spread of the views' bearings (rad) at which a boulder's depth counts as seen.
    pub spread_seen: f64,
}

/// What a margin is reckoned from: the mapper's whole state and which of its points count.
pub struct MarginPoints<'a> {
    /// Every point kept (world frame).
    pub xy: &'a [[f64; 2]],
    /// Where each was seen from.
    pub view: &'a [[f64; 2]],
    /// Each one's range error (m).
    pub sigma: &'a [f64],
    /// Whether each lies where its silhouette may be cut.
    pub edge: &'a [bool],
    /// Each one's frame number.
    pub frame: &'a [i64],
}

/// How far (m) beyond `circle` the boulder of the points `part` (indices into `points`) may
/// reach, as `atlantis.deliberative.vision.boulder_margin` reckons it, step for step (so to
/// the last bit); `cluster`: the points of the cluster a wall piece was cut from, of which
/// those within `wall_length` of the centre are its mates.
pub fn margin(
    points: &MarginPoints<'_>,
    part: &[usize],
    circle: Circle,
    cluster: Option<&[[f64; 2]]>,
    params: &MarginParams,
) -> Result<f64, VisionError> {
    let n = points.xy.len();
    for (what, got) in [
        ("view", points.view.len()),
        ("sigma", points.sigma.len()),
        ("edge", points.edge.len()),
        ("frame", points.frame.len()),
    ] {
        if got != n {
            return Err(VisionError::LengthMismatch {
                what,
                got,
                expected: n,
            });
        }
    }
    if part.is_empty() {
        return Err(VisionError::NoPoints);
    }
    let (cx, cy, r) = circle;
    let mut reach = Vec::with_capacity(part.len());
    let mut nearest = f64::INFINITY;
    let mut tightest = f64::INFINITY;
    let mut frames: Vec<(i64, bool)> = Vec::with_capacity(part.len());
    for &i in part {
        let (p, v) = (points.xy[i], points.view[i]);
        let (sx, sy) = (p[0] - v[0], p[1] - v[1]);
        let rho = (sx * sx + sy * sy).sqrt();
        let inv = 1.0 / rho.max(1e-9);
        let (dx, dy) = (cx - v[0], cy - v[1]);
        let depth = (dx * sx + dy * sy) * inv;
        let off = (dx * sy - dy * sx) * inv;
        let gap = ((rho - depth).abs() - params.sigmas * points.sigma[i]).max(0.0);
        reach.push((off * off + gap * gap).sqrt());
        nearest = nearest.min(rho);
        tightest = tightest.min(points.sigma[i]);
        frames.push((points.frame[i], points.edge[i]));
    }
    let m = reach.len();
    let h = (m - 1) as f64 * params.share / 100.0;
    let low = h.floor();
    let (a, b) = ranks(&mut reach, low as usize);
    let at = a + (b - a) * (h - low);
    let own = (at - r).max(0.0);
    let mut outside = own;
    if let Some(cluster) = cluster {
        let mut farthest: Option<f64> = None;
        for p in cluster {
            let d = (p[0] - cx).hypot(p[1] - cy);
            if d <= params.wall_length {
                farthest = Some(farthest.map_or(d, |f: f64| f.max(d)));
            }
        }
        if let Some(f) = farthest {
            outside = own.max(f - r);
        }
    }
    let columns = params.column * nearest * (1.0 + nearest / 5.0);
    // Whether some frame gave three points or more, none at an edge of its view.
    frames.sort_unstable_by_key(|f| f.0);
    let whole = frames
        .chunk_by(|a, b| a.0 == b.0)
        .any(|run| run.len() >= 3 && run.iter().all(|f| !f.1));
    let depth_error = params.sigmas * tightest / (m as f64).sqrt();
    let mut unseen = 0.0;
    if params.depth_ratio > 1.0 {
        // The views' bearings from the centre, from the first point's view.
        let first = points.view[part[0]];
        let (ux, uy) = (first[0] - cx, first[1] - cy);
        let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in part {
            let (vx, vy) = (points.view[i][0] - cx, points.view[i][1] - cy);
            let turn = (ux * vy - uy * vx).atan2(ux * vx + uy * vy);
            low = low.min(turn);
            high = high.max(turn);
        }
        let spread = high - low;
        unseen =
            (params.depth_ratio - 1.0) * 2.0 * r * (1.0 - spread / params.spread_seen).max(0.0);
    }
    let cut = if whole { 0.0 } else { r.max(params.cut_reach) };
    let mut margin = outside + columns + depth_error + cut.max(unseen);
    if cluster.is_some() && params.cut_reach > 0.0 {
        margin = margin.min((2.0 * params.cut_reach - r).max(own + columns + depth_error));
    }
    Ok(margin)
}

/// NumPy's linear interpolation between two neighbouring ranks, `t` of the way.
fn interpolate(a: f64, b: f64, t: f64) -> f64 {
    let diff = b - a;
    if t >= 0.5 {
        b - diff * (1.0 - t)
    } else {
        a + diff * t
    }
}

/// The values of ranks `i` and `i + 1` (the last rank when `i` is it), as a sort by
/// `total_cmp` would place them, without sorting the rest.
fn ranks(values: &mut [f64], i: usize) -> (f64, f64) {
    let (_, at, above) = values.select_nth_unstable_by(i, f64::total_cmp);
    let at = *at;
    let next = above.iter().copied().min_by(f64::total_cmp).unwrap_or(at);
    (at, next)
}

/// NumPy's default (linear) percentile, `q` in [0, 100], computed as NumPy computes it so the
/// two agree to the last bit; only the two ranks it reads are selected, not the values sorted.
fn select_percentile(values: &mut [f64], q: f64) -> f64 {
    let h = (values.len() - 1) as f64 * q / 100.0;
    let lo = h.floor();
    let (a, b) = ranks(values, lo as usize);
    interpolate(a, b, h - lo)
}

/// How far the middle 90 % of the values spread: a few strays do not make a wall.
fn span(mut values: Vec<f64>) -> f64 {
    select_percentile(&mut values, 95.0) - select_percentile(&mut values, 5.0)
}

fn median(mut values: Vec<f64>) -> f64 {
    let n = values.len();
    let (low, high) = ranks(&mut values, (n - 1) / 2);
    if n % 2 == 1 {
        low
    } else {
        (low + high) / 2.0
    }
}

/// A cluster as the boulders it stands for, as `BoulderMapper._pieces` documents: itself, or,
/// when it is wider than `wall_length` across the mean line of sight or longer than that (plus
/// four median sigmas) along its main axis, its pieces of three points or more on a world grid
/// of `piece` metres, in the order of their cells.
pub fn pieces(
    xy: &[[f64; 2]],
    views: &[[f64; 2]],
    sigma: &[f64],
    members: &[usize],
    wall_length: f64,
    piece: f64,
) -> Result<Vec<Vec<usize>>, VisionError> {
    if piece.is_nan() || piece <= 0.0 {
        return Err(VisionError::NotPositive {
            what: "piece",
            value: piece,
        });
    }
    let n = members.len();
    if n < 3 {
        return Ok(vec![members.to_vec()]);
    }
    let mean = |of: &[[f64; 2]]| {
        let (mut x, mut y) = (0.0, 0.0);
        for &i in members {
            x += of[i][0];
            y += of[i][1];
        }
        [x / n as f64, y / n as f64]
    };
    let centre = mean(xy);
    let eye = mean(views);
    let centred: Vec<[f64; 2]> = members
        .iter()
        .map(|&i| [xy[i][0] - centre[0], xy[i][1] - centre[1]])
        .collect();
    let sight = [centre[0] - eye[0], centre[1] - eye[1]];
    let norm = sight[0].hypot(sight[1]);
    let across = if norm > 1e-9 {
        span(
            centred
                .iter()
                .map(|c| (c[0] * -sight[1] + c[1] * sight[0]) / norm)
                .collect(),
        )
    } else {
        0.0
    };
    // The main axis: the scatter matrix's larger eigenvector (the first right singular vector
    // of the centred points).
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for p in &centred {
        a += p[0] * p[0];
        b += p[0] * p[1];
        c += p[1] * p[1];
    }
    let largest = (a + c) / 2.0 + (((a - c) / 2.0).powi(2) + b * b).sqrt();
    let axis = if a >= c {
        [largest - c, b]
    } else {
        [b, largest - a]
    };
    let axis_norm = axis[0].hypot(axis[1]);
    let axis = if axis_norm > 0.0 {
        [axis[0] / axis_norm, axis[1] / axis_norm]
    } else {
        [1.0, 0.0]
    };
    let length = span(
        centred
            .iter()
            .map(|p| p[0] * axis[0] + p[1] * axis[1])
            .collect(),
    );
    let smear = 4.0 * median(members.iter().map(|&i| sigma[i]).collect());
    if across <= wall_length && length <= wall_length + smear {
        return Ok(vec![members.to_vec()]);
    }
    let mut cells: Vec<((i64, i64), usize)> = members
        .iter()
        .map(|&i| {
            let cell = (
                (xy[i][0] / piece).floor() as i64,
                (xy[i][1] / piece).floor() as i64,
            );
            (cell, i)
        })
        .collect();
    // By cell, then by index: each piece's members stay ascending.
    cells.sort_unstable();
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut last = None;
    for (cell, i) in cells {
        if last != Some(cell) {
            out.push(Vec::new());
            last = Some(cell);
        }
        if let Some(part) = out.last_mut() {
            part.push(i);
        }
    }
    out.retain(|p| p.len() >= 3);
    Ok(out)
}

fn solve3(a: Matrix3<f64>, b: Vector3<f64>) -> Option<Vector3<f64>> {
    a.lu().solve(&b)
}

fn weighted_mean(w: &[f64], pts: &[[f64; 2]]) -> [f64; 2] {
    let mut m = [0.0, 0.0];
    for (wi, p) in w.iter().zip(pts) {
        m[0] += wi * p[0];
        m[1] += wi * p[1];
    }
    m
}

/// The circle the points lie on, as `atlantis.deliberative.vision.fit_circle` documents it:
/// the least-squares circle without `viewpoints`; with them, the silhouette estimate refined
/// by the ray fit when the ray fit stays near it. `weights` are 1/sigma^2 of each point.
pub fn fit_circle(
    pts: &[[f64; 2]],
    weights: Option<&[f64]>,
    viewpoints: Option<&[[f64; 2]]>,
    params: &FitParams,
) -> Result<Circle, VisionError> {
    params.check()?;
    let n = pts.len();
    if n == 0 {
        return Err(VisionError::NoPoints);
    }
    let raw: Vec<f64> = match weights {
        Some(w) if w.len() != n => {
            return Err(VisionError::LengthMismatch {
                what: "weights",
                got: w.len(),
                expected: n,
            })
        }
        Some(w) => w.to_vec(),
        None => vec![1.0; n],
    };
    if let Some(v) = viewpoints {
        if v.len() != n {
            return Err(VisionError::LengthMismatch {
                what: "viewpoints",
                got: v.len(),
                expected: n,
            });
        }
    }
    let total: f64 = raw.iter().sum();
    let w: Vec<f64> = if total > 0.0 {
        raw.iter().map(|x| x / total).collect()
    } else {
        vec![1.0 / n as f64; n]
    };
    let centroid = weighted_mean(&w, pts);
    if n < 3 {
        return Ok((centroid[0], centroid[1], params.min_radius));
    }
    // The algebraic circle starts the least-squares fit, which is wanted only without
    // viewpoints or for a boulder seen all round.
    let algebraic = || kasa(pts, &w, centroid, params.min_radius);
    let least_squares = || {
        let start = algebraic();
        geometric(pts, &w, start, params.iterations).unwrap_or(start)
    };
    let Some(views) = viewpoints else {
        return Ok(params.clamp(least_squares()));
    };
    let Some(mut start) = silhouette(pts, &w, centroid, views, params) else {
        return Ok(params.clamp(least_squares()));
    };
    if surrounds(views, start) {
        if let Some(least) = geometric(pts, &w, algebraic(), params.iterations) {
            if params.min_radius <= least.2 && least.2 <= params.max_radius {
                start = least;
            }
        }
    }
    if let Some(ray) = ray_fit(pts, views, &raw, start, params.iterations) {
        let moved = (ray.0 - start.0).hypot(ray.1 - start.1);
        if moved <= start.2 / 2.0
            && (ray.2 - start.2).abs() <= start.2 / 2.0
            && params.min_radius <= ray.2
            && ray.2 <= params.max_radius
        {
            return Ok(ray);
        }
    }
    Ok(params.clamp(start))
}

/// A boulder's fit from its points, their viewpoints and their range errors (sigma, m): the
/// fit of all of them, then, when some lie more than `outlier` sigmas off that circle and at
/// least `min_points` (or all, if fewer) do not, the fit of those that do not.
pub fn fit_boulder(
    pts: &[[f64; 2]],
    views: &[[f64; 2]],
    sigma: &[f64],
    outlier: f64,
    min_points: usize,
    params: &FitParams,
) -> Result<Circle, VisionError> {
    let n = pts.len();
    if sigma.len() != n {
        return Err(VisionError::LengthMismatch {
            what: "sigma",
            got: sigma.len(),
            expected: n,
        });
    }
    let w: Vec<f64> = sigma.iter().map(|s| 1.0 / (s * s)).collect();
    let (cx, cy, r) = fit_circle(pts, Some(&w), Some(views), params)?;
    let inliers: Vec<usize> = (0..n)
        .filter(|&i| ((pts[i][0] - cx).hypot(pts[i][1] - cy) - r).abs() <= outlier * sigma[i])
        .collect();
    if inliers.len() < min_points.min(n) || inliers.len() == n {
        return Ok((cx, cy, r));
    }
    let pick = |i: &usize| pts[*i];
    let sub: Vec<[f64; 2]> = inliers.iter().map(pick).collect();
    let sub_views: Vec<[f64; 2]> = inliers.iter().map(|&i| views[i]).collect();
    let sub_w: Vec<f64> = inliers.iter().map(|&i| w[i]).collect();
    fit_circle(&sub, Some(&sub_w), Some(&sub_views), params)
}

fn surrounds(views: &[[f64; 2]], circle: Circle) -> bool {
    // No gap of half a turn between the viewpoints' bearings from the centre: seen all round.
    // Views all well inside the half-plane facing the first one leave a gap wider than half a
    // turn, whatever the bearings' rounding: the usual one-sided view needs no bearings.
    let first = [views[0][0] - circle.0, views[0][1] - circle.1];
    let first_norm = first[0].hypot(first[1]);
    if first_norm > 0.0
        && views.iter().all(|v| {
            let d = [v[0] - circle.0, v[1] - circle.1];
            d[0] * first[0] + d[1] * first[1] > 1e-9 * first_norm * d[0].hypot(d[1])
        })
    {
        return false;
    }
    let mut bearings: Vec<f64> = views
        .iter()
        .map(|v| (v[1] - circle.1).atan2(v[0] - circle.0))
        .collect();
    bearings.sort_by(f64::total_cmp);
    let mut widest = bearings[0] + 2.0 * PI - bearings[bearings.len() - 1];
    for pair in bearings.windows(2) {
        widest = widest.max(pair[1] - pair[0]);
    }
    widest < PI
}

fn silhouette(
    pts: &[[f64; 2]],
    w: &[f64],
    centroid: [f64; 2],
    views: &[[f64; 2]],
    params: &FitParams,
) -> Option<Circle> {
    let eye = weighted_mean(w, views);
    let sight = [centroid[0] - eye[0], centroid[1] - eye[1]];
    let length = sight[0].hypot(sight[1]);
    if length < 1e-9 {
        return None;
    }
    let u = [sight[0] / length, sight[1] / length];
    let spread: f64 = pts
        .iter()
        .zip(w)
        .map(|(p, wi)| {
            let across = (p[0] - centroid[0]) * -u[1] + (p[1] - centroid[1]) * u[0];
            wi * across * across
        })
        .sum();
    let r = (3.0 * spread)
        .sqrt()
        .max(params.min_radius)
        .min(params.max_radius);
    let depth = (PI / 4.0) * r;
    Some((centroid[0] + depth * u[0], centroid[1] + depth * u[1], r))
}

fn kasa(pts: &[[f64; 2]], w: &[f64], centroid: [f64; 2], min_radius: f64) -> Circle {
    // x^2 + y^2 + D x + E y + F = 0 is linear in D, E, F: weighted least squares about the
    // centroid. The normal equations are well conditioned there; a rank-deficient arc (points
    // on a line) is solved as NumPy's lstsq solves it, by the SVD with small values cut.
    let fallback = (centroid[0], centroid[1], min_radius);
    let mut m = [0.0f64; 6]; // xx, xy, x, yy, y, 1
    let mut rhs = [0.0f64; 3];
    for (p, wi) in pts.iter().zip(w) {
        let (qx, qy) = (p[0] - centroid[0], p[1] - centroid[1]);
        let b = -(qx * qx + qy * qy);
        m[0] += wi * qx * qx;
        m[1] += wi * qx * qy;
        m[2] += wi * qx;
        m[3] += wi * qy * qy;
        m[4] += wi * qy;
        m[5] += wi;
        rhs[0] += wi * qx * b;
        rhs[1] += wi * qy * b;
        rhs[2] += wi * b;
    }
    let normal = Matrix3::new(m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5]);
    let eigen = normal.symmetric_eigenvalues();
    let (low, high) = (eigen.min(), eigen.max());
    let sol = if high > 0.0 && low > high * 1e-20 {
        match solve3(normal, Vector3::from(rhs)) {
            Some(sol) => sol,
            None => return fallback,
        }
    } else {
        let n = pts.len();
        let mut a = DMatrix::<f64>::zeros(n, 3);
        let mut b = DVector::<f64>::zeros(n);
        for (i, (p, wi)) in pts.iter().zip(w).enumerate() {
            let (qx, qy) = (p[0] - centroid[0], p[1] - centroid[1]);
            let sw = wi.sqrt();
            a[(i, 0)] = qx * sw;
            a[(i, 1)] = qy * sw;
            a[(i, 2)] = sw;
            b[i] = -(qx * qx + qy * qy) * sw;
        }
        let svd = a.svd(true, true);
        let cut = f64::EPSILON * n.max(3) as f64 * svd.singular_values.max();
        match svd.solve(&b, cut) {
            Ok(sol) => Vector3::new(sol[0], sol[1], sol[2]),
            Err(_) => return fallback,
        }
    };
    let (cx, cy) = (-sol[0] / 2.0, -sol[1] / 2.0);
    let r2 = cx * cx + cy * cy - sol[2];
    if !r2.is_finite() || r2 <= 0.0 {
        return fallback;
    }
    (cx + centroid[0], cy + centroid[1], r2.sqrt())
}

fn geometric(pts: &[[f64; 2]], w: &[f64], start: Circle, iterations: usize) -> Option<Circle> {
    let (mut cx, mut cy, mut r) = start;
    for _ in 0..iterations {
        // The Jacobian of |p - c| - r in (cx, cy, r) is (-dx/d, -dy/d, -1): its normal
        // equations, accumulated entry by entry.
        let (mut xx, mut xy, mut x1, mut yy, mut y1, mut ones) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut gx, mut gy, mut g1) = (0.0, 0.0, 0.0);
        for (p, wi) in pts.iter().zip(w) {
            let (dx, dy) = (p[0] - cx, p[1] - cy);
            let dist = (dx * dx + dy * dy).sqrt();
            if dist < 1e-12 {
                return None;
            }
            let (jx, jy) = (-dx / dist, -dy / dist);
            let res = dist - r;
            xx += wi * jx * jx;
            xy += wi * jx * jy;
            x1 -= wi * jx;
            yy += wi * jy * jy;
            y1 -= wi * jy;
            ones += wi;
            gx -= wi * jx * res;
            gy -= wi * jy * res;
            g1 += wi * res;
        }
        // A little damping keeps short, noisy arcs from sending the centre to infinity.
        let normal = Matrix3::new(xx + 1e-6, xy, x1, xy, yy + 1e-6, y1, x1, y1, ones + 1e-6);
        let step = solve3(normal, Vector3::new(gx, gy, g1))?;
        cx += step[0];
        cy += step[1];
        r += step[2];
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) {
            return None;
        }
        if step.amax() < 1e-7 {
            break;
        }
    }
    Some((cx, cy, r.abs()))
}

// How far (m) a ray may pass outside the circle, as a residual's scale: rays are exact in
// direction, so a miss is nearly a hard constraint.
const RAY_MISS: f64 = 0.02;
// How much wider (m) than the widest ray that met it the circle may be.
const RAY_SLACK: f64 = 0.1;

/// The rays of a ray fit, relative to the start's centre: where each was seen from, its
/// direction, its range and the square root of its weight.
struct Ray {
    view: [f64; 2],
    dir: [f64; 2],
    range: f64,
    root_weight: f64,
}

struct Rays(Vec<Ray>);

impl Rays {
    /// The residuals' sum of squares: each ray's range error, each ray's miss of the circle,
    /// and the circle's excess width over the widest ray.
    fn cost(&self, p: &Vector3<f64>) -> f64 {
        let r = p[2];
        let mut total = 0.0;
        let mut widest: f64 = 0.0;
        for ray in &self.0 {
            let (dx, dy) = (p[0] - ray.view[0], p[1] - ray.view[1]);
            let along = dx * ray.dir[0] + dy * ray.dir[1];
            let off = dx * ray.dir[1] - dy * ray.dir[0];
            let depth = along - (r * r - off * off).max(0.0).sqrt();
            let e = (ray.range - depth) * ray.root_weight;
            let miss = (off.abs() - r).max(0.0) / RAY_MISS;
            total += e * e + miss * miss;
            widest = widest.max(off.abs());
        }
        let wide = (r - widest - RAY_SLACK).max(0.0) / RAY_MISS;
        total + wide * wide
    }

    /// The normal equations' matrix and gradient, J^T J and J^T r, at `p`, with the cost
    /// there ([`Rays::cost`], to the last bit): a step the fit takes needs both, so the rays
    /// are gone over once for them.
    fn normal(&self, p: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>, f64) {
        let r = p[2];
        let mut total = 0.0;
        let mut m = [0.0f64; 6]; // xx, xy, xr, yy, yr, rr
        let mut g = [0.0f64; 3];
        let mut add = |row: [f64; 3], e: f64| {
            m[0] += row[0] * row[0];
            m[1] += row[0] * row[1];
            m[2] += row[0] * row[2];
            m[3] += row[1] * row[1];
            m[4] += row[1] * row[2];
            m[5] += row[2] * row[2];
            g[0] += row[0] * e;
            g[1] += row[1] * e;
            g[2] += row[2] * e;
        };
        let mut widest = (0usize, -1.0f64, 0.0f64);
        for (k, ray) in self.0.iter().enumerate() {
            let u = ray.dir;
            let (dx, dy) = (p[0] - ray.view[0], p[1] - ray.view[1]);
            let along = dx * u[0] + dy * u[1];
            let off = dx * u[1] - dy * u[0];
            if off.abs() > widest.1 {
                widest = (k, off.abs(), off);
            }
            // Near a tangent the square root's slope is held to that of a tenth of the radius.
            let inside = r * r - off * off;
            let floor = (0.1 * r) * (0.1 * r);
            let root = inside.max(floor).sqrt();
            let (ds_dx, ds_dy, ds_dr) = if inside > 0.0 {
                (-off * u[1] / root, off * u[0] / root, r / root)
            } else {
                (0.0, 0.0, 0.0)
            };
            // Above the floor the two square roots are of the same number.
            let depth = along
                - if inside >= floor {
                    root
                } else {
                    inside.max(0.0).sqrt()
                };
            let sw = ray.root_weight;
            let e = (ray.range - depth) * sw;
            let miss = (off.abs() - r).max(0.0) / RAY_MISS;
            total += e * e + miss * miss;
            add([-(u[0] - ds_dx) * sw, -(u[1] - ds_dy) * sw, ds_dr * sw], e);
            if off.abs() > r {
                let sign = off.signum();
                add(
                    [
                        sign * u[1] / RAY_MISS,
                        -sign * u[0] / RAY_MISS,
                        -1.0 / RAY_MISS,
                    ],
                    (off.abs() - r) / RAY_MISS,
                );
            }
        }
        let (k, far, off) = widest;
        let excess = r - far - RAY_SLACK;
        let wide = excess.max(0.0) / RAY_MISS;
        total += wide * wide;
        if excess > 0.0 {
            let sign = if off == 0.0 { 0.0 } else { off.signum() };
            let u = self.0[k].dir;
            add(
                [
                    -sign * u[1] / RAY_MISS,
                    sign * u[0] / RAY_MISS,
                    1.0 / RAY_MISS,
                ],
                excess / RAY_MISS,
            );
        }
        let a = Matrix3::new(m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5]);
        (a, Vector3::new(g[0], g[1], g[2]), total)
    }
}

fn ray_fit(
    pts: &[[f64; 2]],
    views: &[[f64; 2]],
    weights: &[f64],
    start: Circle,
    iterations: usize,
) -> Option<Circle> {
    let mut all = Vec::with_capacity(pts.len());
    for (p, v) in pts.iter().zip(views) {
        let sight = [p[0] - v[0], p[1] - v[1]];
        let rho = sight[0].hypot(sight[1]);
        if rho < 1e-9 {
            return None;
        }
        all.push(([sight[0] / rho, sight[1] / rho], rho));
    }
    let mut rays = Rays(Vec::with_capacity(all.len()));
    for (((dir, range), v), w) in all.into_iter().zip(views).zip(weights) {
        // Rays that pass far outside the start are phantoms or strays: they would only widen it.
        let (dx, dy) = (start.0 - v[0], start.1 - v[1]);
        if (dx * dir[1] - dy * dir[0]).abs() <= 1.5 * start.2 + 0.2 {
            // Relative to the start's centre, so the steps do not depend on where it is.
            rays.0.push(Ray {
                view: [v[0] - start.0, v[1] - start.1],
                dir,
                range,
                root_weight: w.sqrt(),
            });
        }
    }
    if rays.0.len() < 3 {
        return None;
    }
    // Levenberg-Marquardt (three unknowns).
    let mut p = Vector3::new(0.0, 0.0, start.2);
    let (mut a, mut g, mut cost) = rays.normal(&p);
    let mut lam: f64 = 1e-3;
    for _ in 0..iterations {
        let mut step;
        loop {
            let mut damped = a;
            for i in 0..3 {
                damped[(i, i)] += lam * (a[(i, i)] + 1e-9);
            }
            step = solve3(damped, -g)?;
            let q = p + step;
            // A step tried first is nearly always taken: its normal equations come with its
            // cost, for the next step; a refused one costs the cost alone.
            let cq = if lam <= 1e-3 {
                let (qa, qg, cq) = rays.normal(&q);
                if cq < cost {
                    (a, g) = (qa, qg);
                }
                cq
            } else {
                let cq = rays.cost(&q);
                if cq < cost {
                    (a, g, _) = rays.normal(&q);
                }
                cq
            };
            if cq < cost {
                p = q;
                cost = cq;
                lam = (lam / 3.0).max(1e-9);
                break;
            }
            lam *= 4.0;
            if lam > 1e9 {
                break;
            }
        }
        // A step under a micrometre: the fit has converged for every use (facts are in mm).
        if lam > 1e9 || step.amax() < 1e-6 {
            break;
        }
    }
    if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
        return None;
    }
    Some((p[0] + start.0, p[1] + start.1, p[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARAMS: FitParams = FitParams {
        min_radius: 0.05,
        max_radius: 5.0,
        iterations: 40,
    };

    #[test]
    fn touching_cells_group_and_distant_ones_do_not() {
        let xy = [[0.1, 0.1], [5.0, 5.0], [0.5, 0.5], [0.9, 0.1], [5.1, 5.1]];
        let groups = clusters(&xy, 0.4).unwrap();
        assert_eq!(groups, vec![vec![0, 2, 3], vec![1, 4]]);
    }

    #[test]
    fn a_full_circle_is_found() {
        let pts: Vec<[f64; 2]> = (0..36)
            .map(|k| {
                let a = k as f64 * PI / 18.0;
                [2.0 + 0.7 * a.cos(), -1.0 + 0.7 * a.sin()]
            })
            .collect();
        let (x, y, r) = fit_circle(&pts, None, None, &PARAMS).unwrap();
        assert!((x - 2.0).abs() < 1e-9 && (y + 1.0).abs() < 1e-9 && (r - 0.7).abs() < 1e-9);
    }

    #[test]
    fn a_near_side_seen_from_the_cameras_is_fitted_along_the_rays() {
        // The near half of a 0.5 m boulder 5 m ahead, seen from the origin.
        let pts: Vec<[f64; 2]> = (0..9)
            .map(|k| {
                let a = -1.2 + 0.3 * k as f64;
                [5.0 - 0.5 * a.cos(), 0.5 * a.sin()]
            })
            .collect();
        let views = vec![[0.0, 0.0]; pts.len()];
        let (x, y, r) = fit_circle(&pts, None, Some(&views), &PARAMS).unwrap();
        assert!((x - 5.0).abs() < 0.01 && y.abs() < 0.01 && (r - 0.5).abs() < 0.01);
    }

    #[test]
    fn a_cut_cluster_keeps_its_limit_and_its_nearest_half() {
        let members: Vec<usize> = (0..10).collect();
        let sigma: Vec<f64> = (0..10).map(|k| 0.1 * (10 - k) as f64).collect();
        let seq: Vec<i64> = (0..10).collect();
        let kept = choose(&members, &sigma, &seq, 4);
        // The two smallest errors (8, 9), and an even spread of the rest's ends (0, 7).
        assert_eq!(kept, vec![0, 7, 8, 9]);
        assert_eq!(choose(&members, &sigma, &seq, 20), members);
    }

    #[test]
    fn angles_wrap_as_numpy_wraps_them() {
        assert_eq!(wrap(PI), -PI);
        assert_eq!(wrap(-PI), -PI);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert_eq!(wrap(0.25), 0.25);
    }

    #[test]
    fn bad_input_is_refused_with_its_code() {
        assert_eq!(
            fit_circle(&[], None, None, &PARAMS).unwrap_err().code(),
            "no_points"
        );
        let e = fit_circle(&[[0.0, 0.0]], Some(&[1.0, 2.0]), None, &PARAMS).unwrap_err();
        assert_eq!(e.code(), "length_mismatch");
        assert_eq!(clusters(&[], 0.0).unwrap_err().code(), "not_positive");
    }
}
