//! The tactical planner (Gat 1991, 5.4.3.2): project the robot's forward path a short way
//! along the gradient, with the steering the turning radius allows; if the footprint swept
//! along it meets a boulder, answer with an alignment manoeuvre that backs up into line with
//! the gradient, checked too; failing that, in a tight spot, a skid turn.
//!
//! Robbie's simulated drive steers by curvature and cannot turn on the spot, so its skid turn
//! is a shuffle: short legs at full lock, backwards one way and forwards the other, each
//! turning the body by leg / radius. Where the first leg backwards is not clear (a boulder a
//! few decimetres behind), the shuffle may start forwards, and where a metre's leg either way
//! is not clear, legs half as long may be (with `forward_shuffles`): [`SHUFFLES`] is the
//! order they are tried in.

use crate::geometry::{angle_between, unit, Footprint, Pose};
use crate::nat::{Boulder, NatField};

/// The robot and how far to look.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TacticalParams {
    /// The footprint swept along a motion.
    pub footprint: Footprint,
    /// Minimum turning radius, m.
    pub min_turn_radius: f64,
    /// Distance between projected poses, m.
    pub step: f64,
    /// How far ahead the forward path is projected, m.
    pub horizon: f64,
    /// Curvature (1/m) per radian of heading error, as the control layer steers.
    pub steer_gain: f64,
    /// Extra clearance a swept footprint keeps from boulders, m.
    pub margin: f64,
    /// The longest backing-up the alignment manoeuvre tries, m.
    pub max_backup: f64,
    /// One leg of the skid turn's shuffle, m.
    pub skid_leg: f64,
    /// Whether the shuffles after the thesis's (forwards first, half legs) are tried too.
    pub forward_shuffles: bool,
}

impl TacticalParams {
    /// The shuffles [`plan`] tries, in order: all of [`SHUFFLES`] with `forward_shuffles`,
    /// else the thesis's alone.
    pub fn shuffles(&self) -> &'static [(FirstLeg, f64)] {
        if self.forward_shuffles {
            &SHUFFLES
        } else {
            &SHUFFLES[..1]
        }
    }
}

/// What the tactical planner commits to.
#[derive(Clone, Debug, PartialEq)]
pub enum Manoeuvre {
    /// Follow the gradient: the projected path is clear.
    Forward {
        /// The projected poses.
        poses: Vec<Pose>,
    },
    /// Back up `distance` metres at `curvature` (1/m, of the arc driven backwards), then
    /// follow the gradient.
    BackUp {
        /// Of the reversing arc, 1/m.
        curvature: f64,
        /// m, positive.
        distance: f64,
        /// The reversing arc's poses, then the forward projection after it.
        poses: Vec<Pose>,
    },
    /// Shuffle on the spot by `legs` legs of `leg` metres, the first `first`, until in line.
    SkidTurn {
        /// Left positive, rad.
        turn: f64,
        /// Legs of the shuffle.
        legs: usize,
        /// Which way the first leg goes.
        first: FirstLeg,
        /// One leg, m.
        leg: f64,
        /// The poses of every leg, then the forward projection.
        poses: Vec<Pose>,
    },
    /// Nothing tried is clear: the gradient cannot be followed from here.
    Blocked {
        /// The forward projection that was refused.
        poses: Vec<Pose>,
    },
}

impl Manoeuvre {
    /// The poses that were checked.
    pub fn poses(&self) -> &[Pose] {
        match self {
            Manoeuvre::Forward { poses }
            | Manoeuvre::BackUp { poses, .. }
            | Manoeuvre::SkidTurn { poses, .. }
            | Manoeuvre::Blocked { poses } => poses,
        }
    }

    /// A short name: `forward`, `back-up`, `skid-turn`, `blocked`.
    pub fn kind(&self) -> &'static str {
        match self {
            Manoeuvre::Forward { .. } => "forward",
            Manoeuvre::BackUp { .. } => "back-up",
            Manoeuvre::SkidTurn { .. } => "skid-turn",
            Manoeuvre::Blocked { .. } => "blocked",
        }
    }
}

/// Which way a shuffle's first leg goes; the legs after it alternate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FirstLeg {
    /// Backwards, the wheels turned away from the turn (the thesis's skid turn).
    Backward,
    /// Forwards, the wheels turned toward the turn.
    Forward,
}

/// The shuffles [`plan`] may try, in order: which way the first leg goes, and a leg as a
/// fraction of `skid_leg`. Backwards first with full legs is the thesis's; the others (with
/// `forward_shuffles`) only where it is not clear (rocks and martians seed 72 dithered
/// 6,700 s between a boulder 0.3 m behind it and the rock it had tilted on ahead, and ran
/// dry).
pub const SHUFFLES: [(FirstLeg, f64); 4] = [
    (FirstLeg::Backward, 1.0),
    (FirstLeg::Forward, 1.0),
    (FirstLeg::Backward, 0.5),
    (FirstLeg::Forward, 0.5),
];

/// Something that says where a swept path first meets an obstacle (the exact geometry here,
/// or python-fcl's broad phase on the Python side).
pub trait SweepCheck {
    /// The index of the first pose whose footprint meets an obstacle, if any.
    fn first_hit(&self, poses: &[Pose]) -> Option<usize>;
}

/// The exact check against circles: the box at each pose against each boulder.
pub struct ExactCheck<'a> {
    /// The boulders.
    pub boulders: &'a [Boulder],
    /// The footprint.
    pub footprint: Footprint,
    /// Extra clearance, m.
    pub margin: f64,
}

impl SweepCheck for ExactCheck<'_> {
    fn first_hit(&self, poses: &[Pose]) -> Option<usize> {
        poses.iter().position(|pose| {
            self.boulders.iter().any(|b| {
                self.footprint
                    .hits_circle(pose, &b.center, b.radius, self.margin)
            })
        })
    }
}

/// The curvature the control layer would steer toward heading error `error`, within the
/// turning radius.
pub fn steer(error: f64, params: &TacticalParams) -> f64 {
    let max = 1.0 / params.min_turn_radius;
    (params.steer_gain * error).clamp(-max, max)
}

/// The robot's forward path from `pose` over `distance` metres, steering toward the gradient
/// at every step as the control layer does: one pose a step, the start excluded.
pub fn project(field: &NatField, pose: &Pose, distance: f64, params: &TacticalParams) -> Vec<Pose> {
    let steps = (distance / params.step).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(steps);
    let mut at = *pose;
    let goal = field.substrate.goal();
    for _ in 0..steps {
        if let Some(g) = goal {
            if (g - at.position()).norm() < params.step {
                break;
            }
        }
        let grad = field.gradient(&at.position(), at.heading());
        let error = angle_between(&at.forward(), &grad.direction);
        at = at.drive(params.step, steer(error, params));
        out.push(at);
    }
    out
}

/// The reversing arc that turns the body toward the gradient: `distance` metres back at full
/// lock, and its poses.
pub fn backing_arc(
    field: &NatField,
    pose: &Pose,
    distance: f64,
    params: &TacticalParams,
) -> (f64, Vec<Pose>) {
    let grad = field.gradient(&pose.position(), pose.heading());
    let error = angle_between(&pose.forward(), &grad.direction);
    // Backwards, dθ = -distance·κ: a left turn of the body needs the wheels turned right.
    let curvature = -error.signum() / params.min_turn_radius;
    let steps = (distance / params.step).ceil().max(1.0) as usize;
    let ds = distance / steps as f64;
    let mut at = *pose;
    let poses = (0..steps)
        .map(|_| {
            at = at.drive(-ds, curvature);
            at
        })
        .collect();
    (curvature, poses)
}

/// The skid turn's shuffle toward the gradient: legs at full lock until in line (at most
/// `max_legs`), the first backwards, each `skid_leg` long, and its poses.
pub fn shuffle(
    field: &NatField,
    pose: &Pose,
    max_legs: usize,
    params: &TacticalParams,
) -> (f64, usize, Vec<Pose>) {
    shuffle_legs(
        field,
        pose,
        max_legs,
        params.skid_leg,
        FirstLeg::Backward,
        params,
    )
}

/// The shuffle toward the gradient with legs of `leg` metres, the first `first`: `(turn,
/// legs, poses)`, `turn` the heading error it removes (left positive, rad).
pub fn shuffle_legs(
    field: &NatField,
    pose: &Pose,
    max_legs: usize,
    leg: f64,
    first: FirstLeg,
    params: &TacticalParams,
) -> (f64, usize, Vec<Pose>) {
    let grad = field.gradient(&pose.position(), pose.heading());
    let turn = angle_between(&pose.forward(), &grad.direction);
    let per_leg = leg / params.min_turn_radius;
    let legs = ((turn.abs() / per_leg).ceil() as usize).clamp(1, max_legs);
    let k = turn.signum() / params.min_turn_radius;
    let steps = (leg / params.step).ceil().max(1.0) as usize;
    let ds = leg / steps as f64;
    let backward_parity = match first {
        FirstLeg::Backward => 0,
        FirstLeg::Forward => 1,
    };
    let mut at = *pose;
    let mut poses = Vec::with_capacity(legs * steps);
    for n in 0..legs {
        // Backwards with the wheels one way, forwards the other: both legs turn the body the
        // same way.
        let (dir, curvature) = if n % 2 == backward_parity {
            (-1.0, -k)
        } else {
            (1.0, k)
        };
        for _ in 0..steps {
            at = at.drive(dir * ds, curvature);
            poses.push(at);
        }
    }
    (turn, legs, poses)
}

/// The tactical planner: forward if the projected path is clear by `check`, else the shortest
/// clear backing-up alignment (tried in steps of a metre up to `max_backup`), else the first
/// clear skid turn of [`TacticalParams::shuffles`], else blocked. Every manoeuvre is checked together with the forward path that follows it.
pub fn plan(
    field: &NatField,
    pose: &Pose,
    params: &TacticalParams,
    check: &dyn SweepCheck,
) -> Manoeuvre {
    let forward = project(field, pose, params.horizon, params);
    if check.first_hit(&forward).is_none() {
        return Manoeuvre::Forward { poses: forward };
    }
    let mut distance = 1.0;
    while distance <= params.max_backup + 1e-9 {
        let (curvature, mut poses) = backing_arc(field, pose, distance, params);
        let end = *poses.last().unwrap_or(pose);
        poses.extend(project(field, &end, params.horizon, params));
        if check.first_hit(&poses).is_none() {
            return Manoeuvre::BackUp {
                curvature,
                distance,
                poses,
            };
        }
        distance += 1.0;
    }
    for &(first, fraction) in params.shuffles() {
        let leg = params.skid_leg * fraction;
        let (turn, legs, mut poses) = shuffle_legs(field, pose, 16, leg, first, params);
        let end = *poses.last().unwrap_or(pose);
        poses.extend(project(field, &end, params.horizon, params));
        if check.first_hit(&poses).is_none() {
            return Manoeuvre::SkidTurn {
                turn,
                legs,
                first,
                leg,
                poses,
            };
        }
    }
    Manoeuvre::Blocked { poses: forward }
}

/// The heading of the gradient at `pose`, for the control layer.
pub fn gradient_heading(field: &NatField, pose: &Pose) -> f64 {
    let g = field.gradient(&pose.position(), pose.heading()).direction;
    angle_between(&unit(0.0), &g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nat::{Spin, Substrate};
    use nalgebra::Point2;

    fn params() -> TacticalParams {
        TacticalParams {
            footprint: Footprint {
                length: 3.0,
                width: 1.5,
            },
            min_turn_radius: 3.0,
            step: 0.25,
            horizon: 6.0,
            steer_gain: 0.5,
            margin: 0.1,
            max_backup: 4.0,
            skid_leg: 1.0,
            forward_shuffles: true,
        }
    }

    fn field(goal: (f64, f64), boulders: Vec<Boulder>) -> NatField {
        NatField::new(
            Substrate::Goal(Point2::new(goal.0, goal.1)),
            boulders,
            1.0,
            3.0,
            2.0,
        )
        .unwrap()
    }

    #[test]
    fn an_open_field_goes_forward_within_the_turning_radius() {
        let f = field((0.0, 20.0), vec![]);
        let pose = Pose::new(0.0, 0.0, 0.0);
        let m = plan(
            &f,
            &pose,
            &params(),
            &ExactCheck {
                boulders: &[],
                footprint: params().footprint,
                margin: 0.1,
            },
        );
        assert_eq!(m.kind(), "forward");
        // The goal is due north: the heading turns left at no more than 1/3 rad a metre.
        let poses = m.poses();
        let mut last = pose;
        for p in poses {
            let dtheta = crate::geometry::wrap(p.heading() - last.heading()).abs();
            assert!(dtheta <= params().step / 3.0 + 1e-9);
            last = *p;
        }
    }

    #[test]
    fn a_boulder_inside_the_turn_makes_it_back_up_first() {
        // Goal behind-left; a boulder where the left turn would sweep.
        let b = vec![Boulder::new(2.0, 3.2, 0.8, Spin::Clockwise).unwrap()];
        let f = field((-10.0, 3.0), b.clone());
        let pose = Pose::new(0.0, 0.0, 0.0);
        let check = ExactCheck {
            boulders: &b,
            footprint: params().footprint,
            margin: 0.1,
        };
        let forward = project(&f, &pose, 6.0, &params());
        let m = plan(&f, &pose, &params(), &check);
        if check.first_hit(&forward).is_some() {
            assert_ne!(m.kind(), "forward");
        }
        assert!(check.first_hit(m.poses()).is_none() || m.kind() == "blocked");
    }

    #[test]
    fn a_wall_of_boulders_ahead_blocks_or_shuffles() {
        let wall: Vec<Boulder> = (-6..=6)
            .map(|k| Boulder::new(3.0, k as f64, 0.6, Spin::Clockwise).unwrap())
            .collect();
        let f = field((20.0, 0.0), wall.clone());
        let check = ExactCheck {
            boulders: &wall,
            footprint: params().footprint,
            margin: 0.1,
        };
        let m = plan(&f, &Pose::new(0.0, 0.0, 0.0), &params(), &check);
        assert_ne!(m.kind(), "forward");
        if m.kind() != "blocked" {
            assert!(check.first_hit(m.poses()).is_none());
        }
    }

    #[test]
    fn the_shuffle_turns_the_body_by_leg_over_radius_each_leg() {
        let f = field((0.0, -20.0), vec![]);
        let (turn, legs, poses) = shuffle(&f, &Pose::new(0.0, 0.0, 0.0), 16, &params());
        assert!(turn < 0.0);
        let end = poses.last().unwrap();
        let expected = -(legs as f64) / 3.0;
        assert!(
            (end.heading() - expected).abs() < 1e-9,
            "{} {}",
            end.heading(),
            expected
        );
        // It stays near where it was.
        assert!(end.position().coords.norm() < 1.5);
    }

    #[test]
    fn a_shuffle_that_starts_forwards_turns_the_body_as_much_by_its_last_leg() {
        let f = field((0.0, -20.0), vec![]);
        let pose = Pose::new(0.0, 0.0, 0.0);
        for leg in [1.0, 0.5] {
            let (turn, legs, poses) =
                shuffle_legs(&f, &pose, 16, leg, FirstLeg::Forward, &params());
            let steps = poses.len() / legs;
            // The first leg moves the body ahead of where it was, the second back.
            assert!(poses[steps - 1].position().x > 0.0);
            assert!(poses[2 * steps - 1].position().x < poses[steps - 1].position().x);
            let end = poses.last().unwrap();
            assert!(turn < 0.0);
            assert!((end.heading() + legs as f64 * leg / 3.0).abs() < 1e-9);
            assert!(legs as f64 * leg / 3.0 >= turn.abs() - 1e-9);
        }
    }

    #[test]
    fn a_boulder_just_behind_leaves_a_shuffle_that_starts_forwards() {
        // The goal due behind; a boulder 0.4 m behind the rear bumper and one ahead: the
        // forward path, the backing-up alignment and the thesis's shuffle (a metre back
        // first) all meet one of them.
        let behind = vec![
            Boulder::new(-2.4, 0.0, 0.5, Spin::Clockwise).unwrap(),
            Boulder::new(3.5, -0.5, 0.8, Spin::Clockwise).unwrap(),
        ];
        let f = field((-20.0, 0.5), behind.clone());
        let check = ExactCheck {
            boulders: &behind,
            footprint: params().footprint,
            margin: 0.1,
        };
        let pose = Pose::new(0.0, 0.0, 0.0);
        let (_, _, backwards) = shuffle(&f, &pose, 16, &params());
        assert!(check.first_hit(&backwards).is_some());
        let thesis = TacticalParams {
            forward_shuffles: false,
            ..params()
        };
        assert_eq!(plan(&f, &pose, &thesis, &check).kind(), "blocked");
        match plan(&f, &pose, &params(), &check) {
            Manoeuvre::SkidTurn {
                first, poses, leg, ..
            } => {
                assert_ne!((first, leg), (FirstLeg::Backward, 1.0));
                assert!(check.first_hit(&poses).is_none());
            }
            m => panic!("expected a skid turn, got {}", m.kind()),
        }
    }
}
