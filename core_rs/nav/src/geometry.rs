//! Poses, footprints and the motions of a steered robot, with nalgebra's rigid transforms.

use nalgebra::{Isometry2, Point2, Vector2};

/// A planar pose: position (m) and heading (rad, counter-clockwise from east), as a rigid
/// transform from the robot frame (x forward, y left) into the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The transform robot frame → world frame.
    pub iso: Isometry2<f64>,
}

impl Pose {
    /// The pose at `(x, y)` heading `heading`.
    pub fn new(x: f64, y: f64, heading: f64) -> Pose {
        Pose {
            iso: Isometry2::new(Vector2::new(x, y), heading),
        }
    }

    /// The position.
    pub fn position(&self) -> Point2<f64> {
        Point2::from(self.iso.translation.vector)
    }

    /// The heading, in (-π, π].
    pub fn heading(&self) -> f64 {
        self.iso.rotation.angle()
    }

    /// The unit vector the robot faces.
    pub fn forward(&self) -> Vector2<f64> {
        self.iso.rotation * Vector2::x()
    }

    /// `(x, y, heading)`.
    pub fn to_tuple(&self) -> (f64, f64, f64) {
        let p = self.position();
        (p.x, p.y, self.heading())
    }

    /// The pose after driving `distance` metres (negative: backwards) on a constant
    /// `curvature` (1/m, left positive): an arc of the bicycle model, exact.
    pub fn drive(&self, distance: f64, curvature: f64) -> Pose {
        let dtheta = distance * curvature;
        // The displacement in the robot frame: a chord of the arc (a straight line when the
        // curvature vanishes; the series keeps it exact and smooth near zero).
        let local = if dtheta.abs() < 1e-6 {
            Vector2::new(distance, distance * dtheta / 2.0)
        } else {
            Vector2::new(dtheta.sin() / curvature, (1.0 - dtheta.cos()) / curvature)
        };
        let step = Isometry2::new(local, dtheta);
        Pose {
            iso: self.iso * step,
        }
    }
}

/// The robot's footprint: a box `length` × `width` centred on the robot's origin (Robbie's
/// 3 m × 1.5 m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Along the heading, m.
    pub length: f64,
    /// Across it, m.
    pub width: f64,
}

impl Footprint {
    /// Half the diagonal: the radius of the circle that holds the box.
    pub fn circumradius(&self) -> f64 {
        (self.length * self.length + self.width * self.width).sqrt() / 2.0
    }

    /// The corners at `pose`, counter-clockwise from the front left.
    pub fn corners(&self, pose: &Pose) -> [Point2<f64>; 4] {
        let (hl, hw) = (self.length / 2.0, self.width / 2.0);
        [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)].map(|(x, y)| pose.iso * Point2::new(x, y))
    }

    /// The distance from the box at `pose` to the point `p` (0 inside): the point is moved
    /// into the robot frame by the inverse transform, then clamped to the box.
    pub fn distance_to_point(&self, pose: &Pose, p: &Point2<f64>) -> f64 {
        let local = pose.iso.inverse_transform_point(p);
        let dx = (local.x.abs() - self.length / 2.0).max(0.0);
        let dy = (local.y.abs() - self.width / 2.0).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// Whether the box at `pose`, grown by `margin`, meets the circle (`center`, `radius`).
    pub fn hits_circle(&self, pose: &Pose, center: &Point2<f64>, radius: f64, margin: f64) -> bool {
        self.distance_to_point(pose, center) < radius + margin
    }
}

/// The signed angle from `a` to `b`, in (-π, π].
pub fn angle_between(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let cross = a.x * b.y - a.y * b.x;
    cross.atan2(a.dot(b))
}

/// `angle` wrapped into (-π, π].
pub fn wrap(angle: f64) -> f64 {
    let a = angle.sin().atan2(angle.cos());
    if a <= -std::f64::consts::PI {
        a + 2.0 * std::f64::consts::PI
    } else {
        a
    }
}

/// The unit vector at `angle`.
pub fn unit(angle: f64) -> Vector2<f64> {
    Vector2::new(angle.cos(), angle.sin())
}

/// `v` turned a quarter turn counter-clockwise.
pub fn perp(v: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// Whether the ray from `p` along the unit vector `d` meets the circle (`c`, `r`) within
/// `reach` metres (a start inside the circle counts as a hit).
pub fn ray_hits_circle(
    p: &Point2<f64>,
    d: &Vector2<f64>,
    c: &Point2<f64>,
    r: f64,
    reach: f64,
) -> bool {
    let to_c = c - p;
    let dist2 = to_c.norm_squared();
    if dist2 <= r * r {
        return true;
    }
    let along = to_c.dot(d);
    if along <= 0.0 {
        return false;
    }
    let off2 = dist2 - along * along;
    if off2 >= r * r {
        return false;
    }
    // The first meeting point lies `along - sqrt(r² - off²)` metres ahead.
    along - (r * r - off2).sqrt() <= reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn a_quarter_circle_at_full_lock_ends_where_geometry_says() {
        let start = Pose::new(0.0, 0.0, 0.0);
        let end = start.drive(3.0 * FRAC_PI_2, 1.0 / 3.0);
        let (x, y, h) = end.to_tuple();
        assert!(
            close(x, 3.0) && close(y, 3.0) && close(h, FRAC_PI_2),
            "{x} {y} {h}"
        );
        let back = end.drive(-3.0 * FRAC_PI_2, 1.0 / 3.0);
        let (x, y, h) = back.to_tuple();
        assert!(close(x, 0.0) && close(y, 0.0) && close(h, 0.0));
    }

    #[test]
    fn straight_driving_and_wrapping() {
        let p = Pose::new(1.0, 2.0, PI / 4.0).drive(2.0_f64.sqrt(), 0.0);
        assert!(close(p.position().x, 2.0) && close(p.position().y, 3.0));
        assert!(close(wrap(3.0 * PI), PI));
        assert!(close(angle_between(&unit(0.1), &unit(-0.2)), -0.3));
    }

    #[test]
    fn box_to_point_distance_follows_the_pose() {
        let fp = Footprint {
            length: 3.0,
            width: 1.5,
        };
        let pose = Pose::new(10.0, 0.0, FRAC_PI_2);
        // In front of the turned box: 1.5 m half length, then 1 m more.
        assert!(close(
            fp.distance_to_point(&pose, &Point2::new(10.0, 2.5)),
            1.0
        ));
        assert!(close(
            fp.distance_to_point(&pose, &Point2::new(10.0, 0.0)),
            0.0
        ));
        assert!(fp.hits_circle(&pose, &Point2::new(11.0, 0.0), 0.3, 0.0));
        assert!(!fp.hits_circle(&pose, &Point2::new(12.0, 0.0), 0.3, 0.0));
        let corners = fp.corners(&pose);
        assert!(close(corners[0].x, 9.25) && close(corners[0].y, 1.5));
    }

    #[test]
    fn rays_meet_circles_only_ahead_and_within_reach() {
        let p = Point2::new(0.0, 0.0);
        let c = Point2::new(5.0, 0.5);
        assert!(ray_hits_circle(&p, &unit(0.0), &c, 1.0, 10.0));
        assert!(!ray_hits_circle(&p, &unit(0.0), &c, 1.0, 3.0));
        assert!(!ray_hits_circle(&p, &unit(PI), &c, 1.0, 10.0));
        assert!(!ray_hits_circle(&p, &unit(FRAC_PI_2), &c, 1.0, 10.0));
        assert!(ray_hits_circle(
            &Point2::new(5.0, 0.0),
            &unit(2.0),
            &c,
            1.0,
            0.1
        ));
    }
}
