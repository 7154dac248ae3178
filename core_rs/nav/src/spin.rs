//! Spin assignment (Gat 1991, 5.3.1 and 5.4.3.2).
//!
//! The heuristic of 5.3.1: a boulder's spin follows from which side of the robot's heading it
//! lies on and which side of the substrate's direction, the two weighted by distance (near
//! boulders go by the heading, far ones by the substrate) and averaged. *Forced* spins add the
//! turning radius: a boulder that meets the robot's minimum-radius turn to one side can only be
//! passed the other way without backing up. 5.4.3.2 dropped forcing (it makes long detours round
//! large clusters) for *nominal* spins, the heuristic alone, with the tactical planner taking
//! care of the turning radius.

use crate::geometry::{perp, Footprint, Pose};
use crate::nat::{Spin, Substrate};
use nalgebra::Point2;

/// How a spin was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpinReason {
    /// By the side-of-heading and side-of-substrate heuristic.
    Nominal,
    /// Forced: the boulder meets the minimum-radius turn to the other side.
    Forced,
    /// The boulder meets both minimum-radius turns: no spin gets round it without backing
    /// up (the heuristic's spin is kept; the tactical planner must act).
    Blocked,
    /// Given from outside (the corridor planner's constraints).
    Given,
}

/// The parameters of the heuristic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinParams {
    /// Beyond this distance (m) a boulder's spin goes by the substrate alone; at 0 by the
    /// heading alone, linearly between.
    pub heading_range: f64,
    /// The robot's minimum turning radius, m.
    pub min_turn_radius: f64,
    /// The robot's footprint.
    pub footprint: Footprint,
    /// Extra clearance around the swept band of a turn, m.
    pub margin: f64,
}

/// +1 when `p` is to the left of the line from `origin` along `d`, -1 right, 0 on it.
fn side(origin: &Point2<f64>, d: &nalgebra::Vector2<f64>, p: &Point2<f64>) -> f64 {
    let v = p - origin;
    let cross = d.x * v.y - d.y * v.x;
    if cross > 0.0 {
        1.0
    } else if cross < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The heuristic's spin for a boulder at `c`: positive score = on the left = keep it there.
pub fn nominal_spin(
    pose: &Pose,
    substrate: &Substrate,
    c: &Point2<f64>,
    params: &SpinParams,
) -> Spin {
    let p = pose.position();
    let heading = pose.forward();
    let toward = substrate.direction(&p, &heading);
    let dist = (c - p).norm();
    let w = (1.0 - dist / params.heading_range).clamp(0.0, 1.0);
    let score = w * side(&p, &heading, c) + (1.0 - w) * side(&p, &toward, c);
    Spin::keeping_on_left(score >= 0.0)
}

/// Whether a boulder meets the band swept by a minimum-radius turn to the left (`left`) or
/// right, over the first half turn ahead of the robot.
pub fn meets_min_turn(
    pose: &Pose,
    c: &Point2<f64>,
    radius: f64,
    left: bool,
    params: &SpinParams,
) -> bool {
    let r = params.min_turn_radius;
    let sign = if left { 1.0 } else { -1.0 };
    let center = pose.position() + perp(&pose.forward()) * (sign * r);
    let half = params.footprint.circumradius() + params.margin;
    let d = (c - center).norm();
    if (d - r).abs() >= radius + half {
        return false;
    }
    // Only the half turn ahead: the boulder must not be behind the robot's rear.
    (c - pose.position()).dot(&pose.forward()) > -params.footprint.length / 2.0 - radius
}

/// The spin of one boulder at `pose`, and why: forced when `forced` and the boulder meets one
/// minimum-radius turn only, else the heuristic's.
pub fn assign_spin(
    pose: &Pose,
    substrate: &Substrate,
    c: &Point2<f64>,
    radius: f64,
    forced: bool,
    params: &SpinParams,
) -> (Spin, SpinReason) {
    let nominal = nominal_spin(pose, substrate, c, params);
    if !forced {
        return (nominal, SpinReason::Nominal);
    }
    let left = meets_min_turn(pose, c, radius, true, params);
    let right = meets_min_turn(pose, c, radius, false, params);
    match (left, right) {
        // It is in the way of a left turn: go right of it, keeping it on the left.
        (true, false) => (Spin::CounterClockwise, SpinReason::Forced),
        (false, true) => (Spin::Clockwise, SpinReason::Forced),
        (true, true) => (nominal, SpinReason::Blocked),
        (false, false) => (nominal, SpinReason::Nominal),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SpinParams {
        SpinParams {
            heading_range: 10.0,
            min_turn_radius: 3.0,
            footprint: Footprint {
                length: 3.0,
                width: 1.5,
            },
            margin: 0.2,
        }
    }

    #[test]
    fn a_boulder_left_of_both_stays_on_the_left() {
        let pose = Pose::new(0.0, 0.0, 0.0);
        let s = Substrate::Goal(Point2::new(30.0, 0.0));
        let c = Point2::new(8.0, 1.0);
        assert_eq!(
            nominal_spin(&pose, &s, &c, &params()),
            Spin::CounterClockwise
        );
        assert_eq!(
            nominal_spin(&pose, &s, &Point2::new(8.0, -1.0), &params()),
            Spin::Clockwise
        );
    }

    #[test]
    fn near_boulders_go_by_the_heading_far_ones_by_the_goal() {
        // Heading north-east, goal due east: a boulder between the two lines is left of the
        // goal line and right of the heading.
        let pose = Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_4);
        let s = Substrate::Goal(Point2::new(100.0, 0.0));
        let near = Point2::new(1.5, 0.5);
        let far = Point2::new(30.0, 10.0);
        assert_eq!(nominal_spin(&pose, &s, &near, &params()), Spin::Clockwise);
        assert_eq!(
            nominal_spin(&pose, &s, &far, &params()),
            Spin::CounterClockwise
        );
    }

    #[test]
    fn a_boulder_in_the_left_turn_forces_passing_it_on_the_right() {
        let pose = Pose::new(0.0, 0.0, 0.0);
        // The left turn's centre is (0, 3): its arc passes (3, 3).
        let s = Substrate::Goal(Point2::new(0.0, 20.0));
        let (spin, why) = assign_spin(&pose, &s, &Point2::new(3.0, 3.0), 0.5, true, &params());
        assert_eq!((spin, why), (Spin::CounterClockwise, SpinReason::Forced));
        let (spin, why) = assign_spin(&pose, &s, &Point2::new(3.0, -3.0), 0.5, true, &params());
        assert_eq!((spin, why), (Spin::Clockwise, SpinReason::Forced));
        // Straight ahead, near: in both turns' way.
        let (_, why) = assign_spin(&pose, &s, &Point2::new(2.5, 0.0), 0.5, true, &params());
        assert_eq!(why, SpinReason::Blocked);
        // Without forcing the heuristic stands.
        let (_, why) = assign_spin(&pose, &s, &Point2::new(3.0, 3.0), 0.5, false, &params());
        assert_eq!(why, SpinReason::Nominal);
    }
}
