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

/// NumPy's default (linear) percentile of sorted values, `q` in [0, 100], computed as NumPy
/// computes it so the two agree to the last bit.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q / 100.0;
    let lo = h.floor();
    let t = h - lo;
    let i = lo as usize;
    let (a, b) = (sorted[i], sorted[(i + 1).min(sorted.len() - 1)]);
    let diff = b - a;
    if t >= 0.5 {
        b - diff * (1.0 - t)
    } else {
        a + diff * t
    }
}

/// How far the middle 90 % of the values spread: a few strays do not make a wall.
fn span(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    percentile(&values, 95.0) - percentile(&values, 5.0)
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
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
            let root = inside.max((0.1 * r) * (0.1 * r)).sqrt();
            let (ds_dx, ds_dy, ds_dr) = if inside > 0.0 {
                (-off * u[1] / root, off * u[0] / root, r / root)
            } else {
                (0.0, 0.0, 0.0)
            };
            let depth = along - inside.max(0.0).sqrt();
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
