//! Plane geometry that world files are checked with before rapier sees them: degenerate and
//! self-crossing polygons, and whether a point lies inside an obstacle.
//!
//! Physics runs in f32, so the polygon checks look at each corner as rapier will store it (rounded
//! to f32): a polygon that is fine in f64 but collapses in f32 is refused too, since it is the f32
//! polygon that parry has to decompose.

use crate::world::Point;

/// The smallest side, wall, thickness or radius a world may hold, m: below it parry's hulls and
/// decompositions degenerate in f32.
pub const MIN_FEATURE: f64 = 1e-3;

/// The largest magnitude of a world coordinate, m: beyond it f32 cannot place a millimetre feature.
pub const MAX_COORDINATE: f64 = 1e5;

/// How far a polygon's corner must stand off the line through its neighbours, m; nearer is
/// collinear.
const MIN_CORNER_OFFSET: f64 = 1e-5;

fn as_physics(p: Point) -> Point {
    [f64::from(p[0] as f32), f64::from(p[1] as f32)]
}

fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(a: Point, b: Point) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn length(a: Point) -> f64 {
    a[0].hypot(a[1])
}

/// The sign of the turn a -> b -> c: positive counter-clockwise, 0 collinear.
fn orientation(a: Point, b: Point, c: Point) -> f64 {
    cross(sub(b, a), sub(c, a))
}

fn within_box(a: Point, b: Point, p: Point) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether the closed segments ab and cd share a point (touching counts).
fn segments_meet(a: Point, b: Point, c: Point, d: Point) -> bool {
    let (o1, o2) = (orientation(a, b, c), orientation(a, b, d));
    let (o3, o4) = (orientation(c, d, a), orientation(c, d, b));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    (o1 == 0.0 && within_box(a, b, c))
        || (o2 == 0.0 && within_box(a, b, d))
        || (o3 == 0.0 && within_box(c, d, a))
        || (o4 == 0.0 && within_box(c, d, b))
}

/// Why a polygon's outline cannot become a collider, or `None` when it can: fewer than 3 corners,
/// a side shorter than [`MIN_FEATURE`], a corner on the line through its neighbours, or two sides
/// that cross or touch. Corners are numbered from 1 in the message.
pub fn polygon_defect(points: &[Point]) -> Option<String> {
    let n = points.len();
    if n < 3 {
        return Some(format!("a polygon needs at least 3 points, found {n}"));
    }
    let pts: Vec<Point> = points.iter().map(|p| as_physics(*p)).collect();
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        let side = length(sub(b, a));
        if side < MIN_FEATURE {
            return Some(format!(
                "a polygon's side from point {} to point {} is {side:e} m long; sides must be at least {MIN_FEATURE} m (repeated points are not allowed)",
                i + 1,
                (i + 1) % n + 1
            ));
        }
    }
    for i in 0..n {
        let (a, b, c) = (pts[i], pts[(i + 1) % n], pts[(i + 2) % n]);
        let base = length(sub(c, a));
        let offset = if base > 0.0 {
            orientation(a, b, c).abs() / base
        } else {
            0.0
        };
        if offset < MIN_CORNER_OFFSET {
            return Some(format!(
                "a polygon's point {} lies on the line through its neighbours (collinear points); leave it out",
                (i + 1) % n + 1
            ));
        }
    }
    for i in 0..n {
        for j in (i + 2)..n {
            // Sides i and j share a corner when they are neighbours (the last side and the first).
            if i == 0 && j == n - 1 {
                continue;
            }
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            let (c, d) = (pts[j], pts[(j + 1) % n]);
            if segments_meet(a, b, c, d) {
                return Some(format!(
                    "a polygon crosses itself: its side from point {} to {} meets its side from point {} to {}",
                    i + 1,
                    (i + 1) % n + 1,
                    j + 1,
                    (j + 1) % n + 1
                ));
            }
        }
    }
    None
}

/// Distance from `p` to the segment ab.
pub fn segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let ab = sub(b, a);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2
    } else {
        0.0
    };
    let t = t.clamp(0.0, 1.0);
    length(sub(p, [a[0] + t * ab[0], a[1] + t * ab[1]]))
}

/// Whether `p` lies inside the polygon or on its outline (even-odd rule).
pub fn in_polygon(p: Point, points: &[Point]) -> bool {
    let n = points.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (points[i], points[(i + 1) % n]);
        if segment_distance(p, a, b) <= 1e-9 {
            return true;
        }
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Splits a simple polygon (as [`polygon_defect`] accepts) into triangles by ear clipping, as
/// index triples into `points`. Always terminates; triangles of no area are left out, since they
/// cover nothing.
pub fn triangulate(points: &[Point]) -> Vec<[usize; 3]> {
    let pts: Vec<Point> = points.iter().map(|p| as_physics(*p)).collect();
    let area2: f64 = (0..pts.len())
        .map(|i| cross(pts[i], pts[(i + 1) % pts.len()]))
        .sum();
    let turn = if area2 >= 0.0 { 1.0 } else { -1.0 };
    let mut ring: Vec<usize> = (0..pts.len()).collect();
    let mut triangles = Vec::new();
    while ring.len() > 3 {
        let m = ring.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
            let o = orientation(pts[a], pts[b], pts[c]) * turn;
            o > 0.0
                && ring
                    .iter()
                    .filter(|&&q| q != a && q != b && q != c)
                    .all(|&q| !in_triangle(pts[q], pts[a], pts[b], pts[c]))
        });
        // Rounding can leave no strict ear; a flat corner is then dropped, and failing that any
        // corner, so that the loop always ends.
        let k = ear
            .or_else(|| {
                (0..m).find(|&k| {
                    let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
                    orientation(pts[a], pts[b], pts[c]) == 0.0
                })
            })
            .unwrap_or(0);
        let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
        if orientation(pts[a], pts[b], pts[c]) * turn > 0.0 {
            triangles.push([a, b, c]);
        }
        ring.remove(k);
    }
    if ring.len() == 3 && orientation(pts[ring[0]], pts[ring[1]], pts[ring[2]]) != 0.0 {
        triangles.push([ring[0], ring[1], ring[2]]);
    }
    triangles
}

/// Whether `p` lies inside or on the triangle abc, of either orientation.
fn in_triangle(p: Point, a: Point, b: Point, c: Point) -> bool {
    let (d1, d2, d3) = (
        orientation(a, b, p),
        orientation(b, c, p),
        orientation(c, a, p),
    );
    let negative = d1 < 0.0 || d2 < 0.0 || d3 < 0.0;
    let positive = d1 > 0.0 || d2 > 0.0 || d3 > 0.0;
    !(negative && positive)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_is_fine() {
        assert_eq!(
            polygon_defect(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
            None
        );
    }

    #[test]
    fn degenerate_outlines_are_named() {
        let collinear = polygon_defect(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).unwrap();
        assert!(collinear.contains("collinear"), "{collinear}");
        let repeated = polygon_defect(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]).unwrap();
        assert!(repeated.contains("repeated"), "{repeated}");
        let tiny = polygon_defect(&[[0.0, 0.0], [1e-12, 0.0], [0.0, 1e-12]]).unwrap();
        assert!(tiny.contains("at least"), "{tiny}");
        // Distinct in f64, one point in f32.
        let f32_twins = polygon_defect(&[[1000.0, 0.0], [1000.0 + 1e-9, 0.0], [0.0, 1.0]]).unwrap();
        assert!(f32_twins.contains("side"), "{f32_twins}");
    }

    #[test]
    fn a_bow_tie_crosses_itself() {
        let bow = polygon_defect(&[[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]).unwrap();
        assert!(bow.contains("crosses itself"), "{bow}");
        // A corner touching a far side is a crossing too.
        let touch =
            polygon_defect(&[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 0.0], [0.0, 4.0]]).unwrap();
        assert!(touch.contains("crosses itself"), "{touch}");
    }

    #[test]
    fn a_concave_outline_becomes_triangles_covering_its_area() {
        let l_shape = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        let triangles = triangulate(&l_shape);
        assert_eq!(triangles.len(), 4);
        let area: f64 = triangles
            .iter()
            .map(|t| orientation(l_shape[t[0]], l_shape[t[1]], l_shape[t[2]]).abs() / 2.0)
            .sum();
        assert!((area - 3.0).abs() < 1e-12, "{area}");
    }

    #[test]
    fn points_inside_and_near() {
        let square = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!(in_polygon([1.0, 1.0], &square));
        assert!(in_polygon([0.0, 1.0], &square));
        assert!(!in_polygon([3.0, 1.0], &square));
        assert!((segment_distance([1.0, 1.0], [0.0, 0.0], [2.0, 0.0]) - 1.0).abs() < 1e-12);
    }
}
