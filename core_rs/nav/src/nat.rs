//! Navigation Templates (Gat 1991, 5.3.1, after Slack 1990): substrate NaTs say where the robot
//! would go with no obstacles (a goal, a direction, a trajectory); modifier NaTs are boulders,
//! each with a spin that says which way round it the robot passes; the *gradient* combines
//! them into one preferred direction of travel at a point.

use crate::error::{finite, positive, NavError};
use crate::geometry::{angle_between, perp, ray_hits_circle, unit};
use nalgebra::{Point2, Rotation2, Vector2};

/// Which way round a boulder the robot goes. Clockwise: the robot circles the boulder
/// clockwise, keeping it on its right, so it passes to the boulder's left (the thesis's
/// words); counter-clockwise: the other way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Spin {
    /// Keep the boulder on the right.
    Clockwise,
    /// Keep the boulder on the left.
    CounterClockwise,
}

impl Spin {
    /// +1 for counter-clockwise, -1 for clockwise (the sign of the angular motion).
    pub fn sign(self) -> f64 {
        match self {
            Spin::Clockwise => -1.0,
            Spin::CounterClockwise => 1.0,
        }
    }

    /// The other spin.
    pub fn flipped(self) -> Spin {
        match self {
            Spin::Clockwise => Spin::CounterClockwise,
            Spin::CounterClockwise => Spin::Clockwise,
        }
    }

    /// The spin that keeps a boulder on the given side: `left` → counter-clockwise.
    pub fn keeping_on_left(left: bool) -> Spin {
        if left {
            Spin::CounterClockwise
        } else {
            Spin::Clockwise
        }
    }
}

/// A modifier NaT: a boulder the robot believes in, and its spin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boulder {
    /// Centre, m.
    pub center: Point2<f64>,
    /// Radius, m.
    pub radius: f64,
    /// Which way round.
    pub spin: Spin,
}

impl Boulder {
    /// A boulder, checked: a finite centre and a positive radius.
    pub fn new(x: f64, y: f64, radius: f64, spin: Spin) -> Result<Boulder, NavError> {
        finite(x, "a boulder's x")?;
        finite(y, "a boulder's y")?;
        positive(radius, "a boulder's radius")?;
        Ok(Boulder {
            center: Point2::new(x, y),
            radius,
            spin,
        })
    }
}

/// A substrate NaT: the preferred direction with no obstacles.
#[derive(Clone, Debug, PartialEq)]
pub enum Substrate {
    /// Head for a point.
    Goal(Point2<f64>),
    /// Travel at a fixed heading (rad).
    Direction(f64),
    /// Follow a polyline (a recovery path, or a planner's route), ending at its last point:
    /// the robot heads for the point `lookahead` metres further along than its nearest one.
    Trajectory {
        /// At least two points.
        points: Vec<Point2<f64>>,
        /// m.
        lookahead: f64,
    },
}

impl Substrate {
    /// A trajectory substrate, checked.
    pub fn trajectory(points: Vec<Point2<f64>>, lookahead: f64) -> Result<Substrate, NavError> {
        if points.len() < 2 {
            return Err(NavError::ShortTrajectory {
                points: points.len(),
            });
        }
        for p in &points {
            finite(p.x, "a trajectory point's x")?;
            finite(p.y, "a trajectory point's y")?;
        }
        positive(lookahead, "the trajectory's lookahead")?;
        Ok(Substrate::Trajectory { points, lookahead })
    }

    /// Where the substrate ends, if it has an end.
    pub fn goal(&self) -> Option<Point2<f64>> {
        match self {
            Substrate::Goal(g) => Some(*g),
            Substrate::Direction(_) => None,
            Substrate::Trajectory { points, .. } => points.last().copied(),
        }
    }

    /// The unit direction at `p`, or `fallback` where it has none (at the goal itself).
    pub fn direction(&self, p: &Point2<f64>, fallback: &Vector2<f64>) -> Vector2<f64> {
        let toward = |target: &Point2<f64>| {
            let v = target - p;
            let n = v.norm();
            if n < 1e-9 {
                *fallback
            } else {
                v / n
            }
        };
        match self {
            Substrate::Goal(g) => toward(g),
            Substrate::Direction(theta) => unit(*theta),
            Substrate::Trajectory { points, lookahead } => {
                toward(&trajectory_target(points, *lookahead, p))
            }
        }
    }
}

/// The point `lookahead` metres along the polyline beyond the point of it nearest to `p`.
fn trajectory_target(points: &[Point2<f64>], lookahead: f64, p: &Point2<f64>) -> Point2<f64> {
    let mut best = (f64::INFINITY, 0usize, 0.0f64);
    for (i, w) in points.windows(2).enumerate() {
        let seg = w[1] - w[0];
        let len2 = seg.norm_squared();
        let t = if len2 > 0.0 {
            ((p - w[0]).dot(&seg) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (w[0] + seg * t - p).norm();
        if d < best.0 {
            best = (d, i, t);
        }
    }
    let (_, mut i, t) = best;
    let mut at = points[i] + (points[i + 1] - points[i]) * t;
    let mut left = lookahead;
    loop {
        let to_end = (points[i + 1] - at).norm();
        if to_end >= left {
            let dir = (points[i + 1] - at) / to_end.max(1e-12);
            return at + dir * left;
        }
        left -= to_end;
        i += 1;
        at = points[i];
        if i + 1 >= points.len() {
            return at;
        }
    }
}

/// The gradient at a point: the preferred direction, and whether it had to be found by the
/// last-resort search (the blend of the templates pointed into a boulder).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gradient {
    /// A unit vector.
    pub direction: Vector2<f64>,
    /// True when no direction within the look-ahead avoids every boulder: the robot is
    /// hemmed in, and the direction is the blend's, unchecked.
    pub hemmed_in: bool,
}

impl Gradient {
    /// The direction as a heading, rad.
    pub fn heading(&self) -> f64 {
        self.direction.y.atan2(self.direction.x)
    }
}

/// A substrate and its modifiers: the field whose gradient the robot follows.
#[derive(Clone, Debug, PartialEq)]
pub struct NatField {
    /// Where the robot wants to go.
    pub substrate: Substrate,
    /// The boulders it believes in, with their spins.
    pub boulders: Vec<Boulder>,
    /// How far from a boulder's edge the robot's centre line keeps (half its width and a
    /// margin), m.
    pub clearance: f64,
    /// How far beyond the cleared edge a boulder starts to bend the path, m.
    pub influence: f64,
    /// How far ahead a direction must be free of every boulder, m.
    pub lookahead: f64,
}

/// Directions the last-resort search tries: half a degree apart.
const SEARCH_DIRECTIONS: usize = 720;

impl NatField {
    /// A field, checked: a positive clearance, influence and look-ahead.
    pub fn new(
        substrate: Substrate,
        boulders: Vec<Boulder>,
        clearance: f64,
        influence: f64,
        lookahead: f64,
    ) -> Result<NatField, NavError> {
        positive(clearance, "the clearance")?;
        positive(influence, "the influence")?;
        positive(lookahead, "the look-ahead")?;
        Ok(NatField {
            substrate,
            boulders,
            clearance,
            influence,
            lookahead,
        })
    }

    /// The direction boulder `b` asks for when `g` would take the robot into its cleared
    /// circle: along the tangent line from `p` to that circle on the side its spin gives
    /// (inside the circle: along its edge, turned outward by how deep the robot is). `None`
    /// when `g` already passes clear, or the boulder is beyond its influence.
    fn deflect(&self, b: &Boulder, p: &Point2<f64>, g: &Vector2<f64>) -> Option<Vector2<f64>> {
        let cleared = b.radius + self.clearance;
        let to_c = b.center - p;
        let dist = to_c.norm();
        if dist - cleared > self.influence {
            return None;
        }
        if !ray_hits_circle(p, g, &b.center, cleared, dist + cleared) {
            return None;
        }
        let s = b.spin.sign();
        if dist <= cleared {
            // Inside the cleared ring: follow the edge the spin's way, pushed out.
            let out = -to_c / dist.max(1e-9);
            let along = perp(&out) * s;
            let depth = (cleared - dist) / cleared;
            return Some((along + out * (2.0 * depth)).normalize());
        }
        // The tangent line: off the centre line by asin(cleared / dist), to the right for a
        // counter-clockwise spin (the boulder stays on the left).
        let off = (cleared / dist).asin();
        Some(Rotation2::new(-s * off) * (to_c / dist))
    }

    /// The blend of the templates at `p`: the substrate's direction, bent by every boulder in
    /// its way, nearest last so that the nearest has the final word (two passes, since a
    /// bend for a near boulder can aim at a farther one).
    pub fn blend(&self, p: &Point2<f64>, heading: f64) -> Vector2<f64> {
        let fallback = unit(heading);
        let mut g = self.substrate.direction(p, &fallback);
        let mut order: Vec<(f64, usize)> = self
            .boulders
            .iter()
            .enumerate()
            .map(|(i, b)| ((b.center - p).norm() - b.radius, i))
            .filter(|(d, _)| *d - self.clearance <= self.influence)
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        for _pass in 0..2 {
            for &(_, i) in &order {
                if let Some(d) = self.deflect(&self.boulders[i], p, &g) {
                    g = d;
                }
            }
        }
        g
    }

    /// Whether the ray from `p` along `d` meets a boulder (its true edge) within the
    /// look-ahead: the direction "points into" it.
    pub fn points_into(&self, p: &Point2<f64>, d: &Vector2<f64>) -> bool {
        self.boulders
            .iter()
            .any(|b| ray_hits_circle(p, d, &b.center, b.radius, self.lookahead))
    }

    /// The boulders a ray from `p` could meet within the look-ahead: those whose edge is that
    /// near, with a margin far above rounding (the first meeting point of a ray is never
    /// nearer than the edge), so that [`points_into`](Self::points_into) over them answers
    /// as over all.
    fn within_reach(&self, p: &Point2<f64>) -> Vec<&Boulder> {
        self.boulders
            .iter()
            .filter(|b| {
                let edge = (b.center - p).norm() - b.radius;
                edge <= self.lookahead + 1e-6 * (1.0 + edge.abs() + b.radius + self.lookahead)
            })
            .collect()
    }

    /// The gradient at `p` for a robot heading `heading`: the blend, or, when the blend points
    /// into a boulder, the nearest direction to it (half a degree apart) that does not.
    pub fn gradient(&self, p: &Point2<f64>, heading: f64) -> Gradient {
        let g = self.blend(p, heading);
        // The search below may ask of 720 directions whether they point into a boulder (a
        // robot hemmed in asks of all of them, every step of a projected path): only the
        // boulders the look-ahead can reach from `p` are asked, picked once.
        let near = self.within_reach(p);
        let points_into = |d: &Vector2<f64>| {
            near.iter()
                .any(|b| ray_hits_circle(p, d, &b.center, b.radius, self.lookahead))
        };
        nearest_clear(g, points_into)
    }

    /// The turn the gradient asks of a robot heading `heading`, rad (left positive).
    pub fn turn(&self, p: &Point2<f64>, heading: f64) -> f64 {
        angle_between(&unit(heading), &self.gradient(p, heading).direction)
    }
}

/// `g` if it does not point into a boulder, else the nearest direction to it (half a degree
/// apart: 0, +½°, -½°, +1°, ...) that does not; `g` hemmed in when every one does.
fn nearest_clear(g: Vector2<f64>, points_into: impl Fn(&Vector2<f64>) -> bool) -> Gradient {
    if !points_into(&g) {
        return Gradient {
            direction: g,
            hemmed_in: false,
        };
    }
    let base = g.y.atan2(g.x);
    for k in 1..SEARCH_DIRECTIONS {
        let step = k.div_ceil(2) as f64 * std::f64::consts::TAU / SEARCH_DIRECTIONS as f64;
        let d = unit(if k % 2 == 1 { base + step } else { base - step });
        if !points_into(&d) {
            return Gradient {
                direction: d,
                hemmed_in: false,
            };
        }
    }
    Gradient {
        direction: g,
        hemmed_in: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn field(boulders: Vec<Boulder>) -> NatField {
        NatField::new(
            Substrate::Goal(Point2::new(20.0, 0.0)),
            boulders,
            1.0,
            3.0,
            2.0,
        )
        .unwrap()
    }

    /// The gradient as it was written first, every direction asked of every boulder.
    fn plain_gradient(f: &NatField, p: &Point2<f64>, heading: f64) -> Gradient {
        nearest_clear(f.blend(p, heading), |d| f.points_into(p, d))
    }

    #[test]
    fn asking_only_the_boulders_within_reach_gives_the_same_gradient() {
        // Random boulders, a ring that hems the robot in (with a gap or none), points inside
        // boulders and on the edge of the look-ahead: the same direction to the bit.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut unit_draw = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut hemmed = 0;
        for case in 0..300 {
            let mut boulders: Vec<Boulder> = (0..(case % 40))
                .map(|k| {
                    let spin = if k % 2 == 0 {
                        Spin::Clockwise
                    } else {
                        Spin::CounterClockwise
                    };
                    Boulder::new(
                        unit_draw() * 30.0 - 15.0,
                        unit_draw() * 30.0 - 15.0,
                        0.2 + unit_draw() * 2.0,
                        spin,
                    )
                    .unwrap()
                })
                .collect();
            let p = Point2::new(unit_draw() * 10.0 - 5.0, unit_draw() * 10.0 - 5.0);
            if case % 3 == 0 {
                let gap = (unit_draw() * 3.0) as usize;
                let radius = 1.0 + unit_draw() * 2.0;
                boulders.extend((gap..16).map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 16.0;
                    Boulder::new(
                        p.x + radius * a.cos(),
                        p.y + radius * a.sin(),
                        0.6,
                        Spin::Clockwise,
                    )
                    .unwrap()
                }));
            }
            let f = NatField::new(
                Substrate::Goal(Point2::new(20.0, unit_draw() * 20.0 - 10.0)),
                boulders,
                1.0,
                3.0,
                0.5 + unit_draw() * 3.0,
            )
            .unwrap();
            let heading = unit_draw() * 6.0 - 3.0;
            let (fast, plain) = (f.gradient(&p, heading), plain_gradient(&f, &p, heading));
            assert_eq!(fast.direction, plain.direction, "case {case}");
            assert_eq!(fast.hemmed_in, plain.hemmed_in, "case {case}");
            hemmed += usize::from(fast.hemmed_in);
        }
        assert!(hemmed > 10, "only {hemmed} hemmed in");
    }

    #[test]
    fn with_nothing_in_the_way_the_gradient_is_the_goal_direction() {
        let f = field(vec![Boulder::new(5.0, 6.0, 1.0, Spin::Clockwise).unwrap()]);
        let g = f.gradient(&Point2::new(0.0, 0.0), 0.0);
        assert!((g.direction - Vector2::x()).norm() < 1e-12);
        assert!(!g.hemmed_in);
    }

    #[test]
    fn the_spin_decides_the_side() {
        let at = Point2::new(0.0, 0.0);
        let ccw = field(vec![
            Boulder::new(5.0, 0.0, 1.0, Spin::CounterClockwise).unwrap()
        ]);
        let cw = field(vec![Boulder::new(5.0, 0.0, 1.0, Spin::Clockwise).unwrap()]);
        // Counter-clockwise keeps the boulder on the left: the robot bears right.
        assert!(ccw.gradient(&at, 0.0).direction.y < -0.3);
        assert!(cw.gradient(&at, 0.0).direction.y > 0.3);
        // Exactly along the tangent of the cleared circle (radius 2 at 5 m).
        let expected = -(2.0f64 / 5.0).asin();
        assert!((ccw.gradient(&at, 0.0).heading() - expected).abs() < 1e-12);
    }

    #[test]
    fn inside_the_cleared_ring_the_robot_is_pushed_out_along_the_edge() {
        let f = field(vec![
            Boulder::new(0.0, 1.8, 1.0, Spin::CounterClockwise).unwrap()
        ]);
        let g = f.gradient(&Point2::new(0.0, 0.0), FRAC_PI_2);
        // Away from the boulder (negative y) and along it.
        assert!(g.direction.y < 0.0, "{g:?}");
        assert!(!f.points_into(&Point2::new(0.0, 0.0), &g.direction));
    }

    #[test]
    fn a_ring_of_boulders_hems_the_robot_in() {
        let ring: Vec<Boulder> = (0..12)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 12.0;
                Boulder::new(1.5 * a.cos(), 1.5 * a.sin(), 0.5, Spin::Clockwise).unwrap()
            })
            .collect();
        let g = field(ring).gradient(&Point2::new(0.0, 0.0), 0.0);
        assert!(g.hemmed_in);
    }

    #[test]
    fn trajectories_lead_along_and_end_at_their_last_point() {
        let s = Substrate::trajectory(
            vec![
                Point2::new(0.0, 0.0),
                Point2::new(10.0, 0.0),
                Point2::new(10.0, 10.0),
            ],
            2.0,
        )
        .unwrap();
        let d = s.direction(&Point2::new(3.0, 0.5), &Vector2::x());
        assert!(d.x > 0.9);
        let near_corner = s.direction(&Point2::new(9.5, 0.0), &Vector2::x());
        assert!(near_corner.y > 0.5);
        assert_eq!(s.goal(), Some(Point2::new(10.0, 10.0)));
        assert_eq!(
            Substrate::trajectory(vec![Point2::origin()], 1.0)
                .unwrap_err()
                .code(),
            "short_trajectory"
        );
    }

    #[test]
    fn bad_numbers_are_refused() {
        assert_eq!(
            Boulder::new(f64::NAN, 0.0, 1.0, Spin::Clockwise)
                .unwrap_err()
                .code(),
            "non_finite"
        );
        assert_eq!(
            Boulder::new(0.0, 0.0, 0.0, Spin::Clockwise)
                .unwrap_err()
                .code(),
            "not_positive"
        );
    }
}
