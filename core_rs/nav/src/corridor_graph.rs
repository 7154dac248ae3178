//! The corridor planner's ways over unknown ground (Gat 1991, 5.4.4): the shortest way between
//! every two route points round the boulders the robot knows, keeping a clearance.
//!
//! The ways run over a visibility graph of the route points and a ring of waypoints round every
//! boulder. Which vertices see each other is found from each vertex's angular shadows: a segment
//! leaving `u` in one direction can come within a boulder's clearance only if that direction
//! lies in the boulder's shadow as seen from `u`, so with the vertices sorted by direction each
//! shadow picks its range of them by binary search and only those pairs get the exact test
//! (about `V log V` a vertex instead of `V * B`). Dijkstra then runs from the route points only.
//! The whole is about `V^2 log V` for `V` vertices, against the plain way's `V^2 B + V^3`.

use std::f64::consts::PI;
use std::fmt;
use std::time::{Duration, Instant};

/// Waypoints a boulder's ring has.
pub const RING_SIDES: usize = 8;
/// How far outside a boulder's clearance its ring's edges run (metres), so that a way along the
/// ring never grazes the clearance it goes round.
pub const RING_MARGIN: f64 = 0.001;
/// The most vertices a graph may have: its dense matrix of edge lengths is `8 V^2` bytes.
pub const MAX_VERTICES: usize = 20_000;

/// A boulder as the corridor planner knows it: centre and radius, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rock {
    /// Centre, east.
    pub x: f64,
    /// Centre, north.
    pub y: f64,
    /// Radius.
    pub radius: f64,
}

/// What the ways over unknown ground refuse. Each variant has a stable snake_case code.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum CorridorGraphError {
    /// A number that must be finite was NaN or infinite (`non_finite`).
    NonFinite {
        /// Which input, e.g. "boulder 3 radius".
        what: Box<str>,
    },
    /// A radius or the clearance was negative (radius: or zero) (`not_positive`).
    NotPositive {
        /// Which input.
        what: Box<str>,
        /// The value given.
        value: f64,
    },
    /// The graph would have more vertices than [`MAX_VERTICES`] (`graph_too_large`).
    TooLarge {
        /// Vertices it would have.
        vertices: usize,
    },
    /// The time given ran out before the ways were found (`time_limit`).
    TimeLimit {
        /// The time given, seconds.
        seconds: f64,
    },
}

impl CorridorGraphError {
    /// The stable code of this error.
    pub fn code(&self) -> &'static str {
        match self {
            CorridorGraphError::NonFinite { .. } => "non_finite",
            CorridorGraphError::NotPositive { .. } => "not_positive",
            CorridorGraphError::TooLarge { .. } => "graph_too_large",
            CorridorGraphError::TimeLimit { .. } => "time_limit",
        }
    }
}

impl fmt::Display for CorridorGraphError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CorridorGraphError::NonFinite { what } => write!(f, "{what} must be a finite number"),
            CorridorGraphError::NotPositive { what, value } => {
                write!(f, "{what} must be positive, got {value}")
            }
            CorridorGraphError::TooLarge { vertices } => write!(
                f,
                "the ways over unknown ground would need a graph of {vertices} vertices, more \
                 than the bound of {MAX_VERTICES}"
            ),
            CorridorGraphError::TimeLimit { seconds } => write!(
                f,
                "the time limit of {seconds} s ran out while finding the ways over unknown ground"
            ),
        }
    }
}

impl std::error::Error for CorridorGraphError {}

fn finite(x: f64, what: impl FnOnce() -> String) -> Result<f64, CorridorGraphError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(CorridorGraphError::NonFinite {
            what: what().into(),
        })
    }
}

/// Stops the work once its time is up; checked every few vertices, not every pair.
struct Clock {
    began: Instant,
    limit: Option<Duration>,
    seconds: f64,
}

impl Clock {
    fn new(seconds: Option<f64>) -> Self {
        Clock {
            began: Instant::now(),
            limit: seconds.map(|s| Duration::from_secs_f64(s.max(0.0))),
            seconds: seconds.unwrap_or(0.0),
        }
    }

    fn check(&self) -> Result<(), CorridorGraphError> {
        match self.limit {
            Some(limit) if self.began.elapsed() >= limit => Err(CorridorGraphError::TimeLimit {
                seconds: self.seconds,
            }),
            _ => Ok(()),
        }
    }
}

/// The shortest ways between the route points.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteWays {
    /// Route points.
    pub points: usize,
    /// Vertices of the graph (route points and the waypoints kept).
    pub vertices: usize,
    /// `lengths[i * points + j]`: the shortest way from point `i` to point `j`, infinite where
    /// no way goes round.
    pub lengths: Vec<f64>,
}

impl RouteWays {
    /// The way from point `i` to point `j`.
    pub fn length(&self, i: usize, j: usize) -> f64 {
        self.lengths[i * self.points + j]
    }
}

/// The shortest way between every two of `points` round `rocks`, keeping `clearance` from each
/// rock, except from one whose clearance one end of a leg lies in (the leg still never crosses
/// the rock itself). `seconds` bounds the wall time.
pub fn route_ways(
    points: &[(f64, f64)],
    rocks: &[Rock],
    clearance: f64,
    seconds: Option<f64>,
) -> Result<RouteWays, CorridorGraphError> {
    let clock = Clock::new(seconds);
    finite(clearance, || "clearance".into())?;
    if clearance < 0.0 {
        return Err(CorridorGraphError::NotPositive {
            what: "clearance".into(),
            value: clearance,
        });
    }
    for (i, &(x, y)) in points.iter().enumerate() {
        finite(x, || format!("route point {} x", i + 1))?;
        finite(y, || format!("route point {} y", i + 1))?;
    }
    for (i, rock) in rocks.iter().enumerate() {
        finite(rock.x, || format!("boulder {} x", i + 1))?;
        finite(rock.y, || format!("boulder {} y", i + 1))?;
        finite(rock.radius, || format!("boulder {} radius", i + 1))?;
        if rock.radius <= 0.0 {
            return Err(CorridorGraphError::NotPositive {
                what: format!("boulder {} radius", i + 1).into(),
                value: rock.radius,
            });
        }
    }
    let most = points.len() + RING_SIDES * rocks.len();
    if most > MAX_VERTICES {
        return Err(CorridorGraphError::TooLarge { vertices: most });
    }
    let graph = Graph::new(points, rocks, clearance);
    let weights = graph.edge_lengths(&clock)?;
    let lengths = shortest_ways(&weights, graph.vertices.len(), points.len(), &clock)?;
    Ok(RouteWays {
        points: points.len(),
        vertices: graph.vertices.len(),
        lengths,
    })
}

struct Graph {
    vertices: Vec<(f64, f64)>,
    rocks: Vec<Rock>,
    /// Each rock's radius plus the clearance.
    needed: Vec<f64>,
    /// `inside[v * rocks + b]`: vertex `v` lies within rock `b`'s clearance.
    inside: Vec<bool>,
}

impl Graph {
    fn new(points: &[(f64, f64)], rocks: &[Rock], clearance: f64) -> Self {
        let needed: Vec<f64> = rocks.iter().map(|r| r.radius + clearance).collect();
        let mut vertices = points.to_vec();
        let ring: Vec<(f64, f64)> = (0..RING_SIDES)
            .map(|k| {
                let angle = 2.0 * PI * k as f64 / RING_SIDES as f64;
                (angle.cos(), angle.sin())
            })
            .collect();
        let widen = (PI / RING_SIDES as f64).cos();
        for (rock, need) in rocks.iter().zip(&needed) {
            let scale = (need + RING_MARGIN) / widen;
            for &(cx, cy) in &ring {
                let w = (rock.x + scale * cx, rock.y + scale * cy);
                // A waypoint inside another rock's clearance is no way round anything.
                let free = rocks
                    .iter()
                    .zip(&needed)
                    .all(|(o, n)| (w.0 - o.x).hypot(w.1 - o.y) >= *n);
                if free {
                    vertices.push(w);
                }
            }
        }
        let mut inside = Vec::with_capacity(vertices.len() * rocks.len());
        for &(vx, vy) in &vertices {
            for (rock, need) in rocks.iter().zip(&needed) {
                inside.push((vx - rock.x).hypot(vy - rock.y) < *need);
            }
        }
        Graph {
            vertices,
            rocks: rocks.to_vec(),
            needed,
            inside,
        }
    }

    /// The dense, symmetric matrix of straight-leg lengths: infinite where a leg is blocked.
    fn edge_lengths(&self, clock: &Clock) -> Result<Vec<f64>, CorridorGraphError> {
        let count = self.vertices.len();
        let mut weights = vec![f64::INFINITY; count * count];
        let mut visible = vec![true; count];
        let mut by_direction: Vec<(f64, usize)> = Vec::with_capacity(count);
        let mut around: Vec<f64> = Vec::with_capacity(2 * count);
        for u in 0..count {
            if u % 64 == 0 {
                clock.check()?;
            }
            self.visible_from(u, &mut visible, &mut by_direction, &mut around);
            let (px, py) = self.vertices[u];
            for (v, &seen) in visible.iter().enumerate() {
                if seen {
                    let (qx, qy) = self.vertices[v];
                    let (dx, dy) = (qx - px, qy - py);
                    let length = (dx * dx + dy * dy).sqrt();
                    // A leg either end sees is a leg: rounding may make the test lopsided.
                    if length < weights[u * count + v] {
                        weights[u * count + v] = length;
                        weights[v * count + u] = length;
                    }
                }
            }
        }
        for v in 0..count {
            weights[v * count + v] = 0.0;
        }
        Ok(weights)
    }

    /// Which vertices the straight leg from vertex `u` reaches with its clearance kept.
    fn visible_from(
        &self,
        u: usize,
        visible: &mut [bool],
        by_direction: &mut Vec<(f64, usize)>,
        around: &mut Vec<f64>,
    ) {
        let count = self.vertices.len();
        let rocks = self.rocks.len();
        let (px, py) = self.vertices[u];
        visible.fill(true);
        by_direction.clear();
        by_direction.extend(
            self.vertices
                .iter()
                .enumerate()
                .map(|(v, &(x, y))| ((y - py).atan2(x - px), v)),
        );
        // Directions are finite (the inputs are), so the total order is the numeric one.
        by_direction.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        around.clear();
        around.extend(by_direction.iter().map(|&(a, _)| a));
        around.extend(by_direction.iter().map(|&(a, _)| a + 2.0 * PI));
        for (b, rock) in self.rocks.iter().enumerate() {
            let need = self.needed[b];
            let (wx, wy) = (rock.x - px, rock.y - py);
            let reach = (wx * wx + wy * wy).sqrt();
            let (first, span) = if reach <= need {
                (0, count)
            } else {
                // The shadow's half-width, widened a hair so that rounding never drops a pair
                // the exact test would block.
                let half = (need / reach).clamp(0.0, 1.0).asin() + 1e-9;
                let mut lo = wy.atan2(wx) - half;
                if lo < -PI {
                    lo += 2.0 * PI;
                }
                let first = around.partition_point(|&a| a < lo);
                let last = around.partition_point(|&a| a <= lo + 2.0 * half);
                (first, (last - first).min(count))
            };
            // A leg shorter than the way to the clearance cannot reach it.
            let short = reach - need;
            for k in first..first + span {
                let v = by_direction[k % count].1;
                if !visible[v] {
                    continue;
                }
                let (qx, qy) = self.vertices[v];
                let (dx, dy) = (qx - px, qy - py);
                let dd = dx * dx + dy * dy;
                if dd < short * short && short > 0.0 {
                    continue;
                }
                let t = if dd > 0.0 {
                    ((dx * wx + dy * wy) / dd).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                // Squared lengths, so that no square root (or libm's slower hypot) is taken.
                let (gx, gy) = (wx - t * dx, wy - t * dy);
                let relaxed = self.inside[u * rocks + b] || self.inside[v * rocks + b];
                let required = if relaxed { rock.radius } else { need };
                if gx * gx + gy * gy < required * required {
                    visible[v] = false;
                }
            }
        }
    }
}

/// Dijkstra on the dense graph from each of the first `sources` vertices, stopping once those
/// vertices are settled: `sources x sources` lengths, row by row.
fn shortest_ways(
    weights: &[f64],
    count: usize,
    sources: usize,
    clock: &Clock,
) -> Result<Vec<f64>, CorridorGraphError> {
    let mut out = Vec::with_capacity(sources * sources);
    let mut dist = vec![f64::INFINITY; count];
    let mut settled = vec![false; count];
    for source in 0..sources {
        clock.check()?;
        dist.fill(f64::INFINITY);
        settled.fill(false);
        dist[source] = 0.0;
        let mut left = sources;
        while left > 0 {
            let mut nearest = usize::MAX;
            let mut best = f64::INFINITY;
            for (v, (&d, &done)) in dist.iter().zip(&settled).enumerate() {
                if !done && d < best {
                    best = d;
                    nearest = v;
                }
            }
            if nearest == usize::MAX {
                break;
            }
            settled[nearest] = true;
            if nearest < sources {
                left -= 1;
            }
            let row = &weights[nearest * count..(nearest + 1) * count];
            for ((d, &w), &done) in dist.iter_mut().zip(row).zip(&settled) {
                if !done {
                    let via = best + w;
                    if via < *d {
                        *d = via;
                    }
                }
            }
        }
        out.extend_from_slice(&dist[..sources]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rock(x: f64, y: f64, radius: f64) -> Rock {
        Rock { x, y, radius }
    }

    #[test]
    fn an_open_field_is_straight_lines() {
        let ways = route_ways(&[(0.0, 0.0), (3.0, 4.0)], &[], 0.0, None).unwrap();
        assert_eq!(ways.length(0, 1), 5.0);
        assert_eq!(ways.length(1, 0), 5.0);
        assert_eq!(ways.length(0, 0), 0.0);
    }

    #[test]
    fn a_boulder_in_the_way_is_gone_round() {
        let ways = route_ways(
            &[(-5.0, 0.0), (5.0, 0.0)],
            &[rock(0.0, 0.0, 1.0)],
            0.5,
            None,
        )
        .unwrap();
        let way = ways.length(0, 1);
        // Longer than the straight line, and no shorter than round the clearance's circle.
        let round = 2.0 * (25.0f64 - 2.25).sqrt() + 1.5 * 2.0 * (1.5f64 / 5.0).asin();
        assert!(way > 10.0 && way >= round - 1e-9, "{way}");
        assert!(way < round + 1.0, "{way}");
        assert_eq!(way, ways.length(1, 0));
    }

    #[test]
    fn a_point_walled_in_has_no_way() {
        // A ring of overlapping boulders round the start: no leg crosses it.
        let walls: Vec<Rock> = (0..16)
            .map(|k| {
                let a = 2.0 * PI * k as f64 / 16.0;
                rock(3.0 * a.cos(), 3.0 * a.sin(), 1.0)
            })
            .collect();
        let ways = route_ways(&[(0.0, 0.0), (10.0, 0.0)], &walls, 0.0, None).unwrap();
        assert!(ways.length(0, 1).is_infinite());
    }

    #[test]
    fn bad_input_is_refused_with_its_name() {
        let e = route_ways(&[(f64::NAN, 0.0)], &[], 0.0, None).unwrap_err();
        assert_eq!(e.code(), "non_finite");
        assert!(e.to_string().contains("route point 1 x"));
        let e = route_ways(&[(0.0, 0.0)], &[rock(1.0, 1.0, 0.0)], 0.0, None).unwrap_err();
        assert_eq!(e.code(), "not_positive");
        assert!(e.to_string().contains("boulder 1 radius"));
        let e = route_ways(&[(0.0, 0.0)], &[], -1.0, None).unwrap_err();
        assert_eq!(e.code(), "not_positive");
        let many = vec![rock(0.0, 0.0, 1.0); MAX_VERTICES];
        assert_eq!(
            route_ways(&[], &many, 0.0, None).unwrap_err().code(),
            "graph_too_large"
        );
    }

    #[test]
    fn no_time_left_stops_it() {
        let rocks: Vec<Rock> = (0..50).map(|k| rock(k as f64 * 3.0, 0.0, 1.0)).collect();
        let e = route_ways(&[(0.0, -5.0), (150.0, 5.0)], &rocks, 0.2, Some(0.0)).unwrap_err();
        assert_eq!(e.code(), "time_limit");
    }
}
