//! The strategic planner (Gat 1991, 5.4.3.2): project the gradient forward to the goal and
//! suggest spin changes that shorten the global path. The projection follows the field as a
//! point would (the turning radius is the tactical planner's business), so it is cheap enough
//! to run for every boulder worth flipping.

use crate::geometry::unit;
use crate::nat::{NatField, Spin};
use nalgebra::Point2;

/// A projected path to the goal.
#[derive(Clone, Debug, PartialEq)]
pub struct Projection {
    /// The points, from the start.
    pub points: Vec<Point2<f64>>,
    /// Its length, m.
    pub length: f64,
    /// Whether it came within a step of the goal before the length ran out.
    pub reached: bool,
}

/// A suggested spin change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinChange {
    /// Index of the boulder in the field.
    pub boulder: usize,
    /// The spin it should have.
    pub spin: Spin,
    /// The projected length with this change and those before it, m.
    pub length: f64,
}

/// The gradient followed from `start` in steps of `step` metres, for at most `max_length`.
pub fn project_to_goal(
    field: &NatField,
    start: &Point2<f64>,
    heading: f64,
    step: f64,
    max_length: f64,
) -> Projection {
    let mut at = *start;
    let mut h = heading;
    let mut points = vec![at];
    let mut length = 0.0;
    let goal = field.substrate.goal();
    while length < max_length {
        if let Some(g) = goal {
            if (g - at).norm() <= step {
                length += (g - at).norm();
                points.push(g);
                return Projection {
                    points,
                    length,
                    reached: true,
                };
            }
        }
        let d = field.gradient(&at, h).direction;
        h = d.y.atan2(d.x);
        at += d * step;
        length += step;
        points.push(at);
    }
    Projection {
        points,
        length,
        reached: false,
    }
}

/// The cost of a projection: its length, with an unreached goal charged the straight
/// distance left twice over (a path that loops is worse than any that arrives).
fn cost(field: &NatField, p: &Projection) -> f64 {
    match (p.reached, field.substrate.goal()) {
        (false, Some(g)) => p.length + 2.0 * (g - p.points.last().copied().unwrap_or(g)).norm(),
        _ => p.length,
    }
}

/// Greedy spin changes: for each boulder within `band` metres of the projected path, try the
/// other spin; keep the single change that shortens the projection most (by at least
/// `min_gain` metres), and repeat, at most `max_changes` times. Returns the changes in the
/// order found and leaves `field` with them applied.
#[allow(clippy::too_many_arguments)]
pub fn suggest_spins(
    field: &mut NatField,
    start: &Point2<f64>,
    heading: f64,
    step: f64,
    max_length: f64,
    band: f64,
    min_gain: f64,
    max_changes: usize,
) -> Vec<SpinChange> {
    let mut changes = Vec::new();
    let mut best = project_to_goal(field, start, heading, step, max_length);
    let mut best_cost = cost(field, &best);
    for _ in 0..max_changes {
        let near: Vec<usize> = (0..field.boulders.len())
            .filter(|&i| {
                let b = &field.boulders[i];
                best.points
                    .iter()
                    .any(|p| (p - b.center).norm() - b.radius <= band + field.clearance)
            })
            .collect();
        let mut found: Option<(usize, f64, Projection)> = None;
        for i in near {
            let old = field.boulders[i].spin;
            field.boulders[i].spin = old.flipped();
            let p = project_to_goal(field, start, heading, step, max_length);
            let c = cost(field, &p);
            field.boulders[i].spin = old;
            let better = match &found {
                Some((_, fc, _)) => c < *fc,
                None => c < best_cost - min_gain,
            };
            if better {
                found = Some((i, c, p));
            }
        }
        let Some((i, c, p)) = found else { break };
        field.boulders[i].spin = field.boulders[i].spin.flipped();
        changes.push(SpinChange {
            boulder: i,
            spin: field.boulders[i].spin,
            length: p.length,
        });
        best = p;
        best_cost = c;
    }
    changes
}

/// The straight-line heading from `start` to the goal, or `heading` without one.
pub fn goal_heading(field: &NatField, start: &Point2<f64>, heading: f64) -> f64 {
    field
        .substrate
        .direction(start, &unit(heading))
        .y
        .atan2(field.substrate.direction(start, &unit(heading)).x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nat::{Boulder, Substrate};

    #[test]
    fn an_open_field_projects_a_straight_line() {
        let f = NatField::new(
            Substrate::Goal(Point2::new(10.0, 0.0)),
            vec![],
            1.0,
            3.0,
            2.0,
        )
        .unwrap();
        let p = project_to_goal(&f, &Point2::origin(), 0.0, 0.5, 100.0);
        assert!(p.reached);
        assert!((p.length - 10.0).abs() < 1e-9);
    }

    #[test]
    fn a_spin_that_sends_the_robot_round_the_long_way_is_flipped() {
        // A long wall of boulders north of the line, its west end just north of the start's
        // line: passing it on the north side is a long detour.
        let mut boulders = vec![Boulder::new(5.0, 0.3, 1.0, Spin::Clockwise).unwrap()];
        for k in 1..8 {
            boulders.push(Boulder::new(5.0, 0.3 + 1.8 * k as f64, 1.0, Spin::Clockwise).unwrap());
        }
        let mut f = NatField::new(
            Substrate::Goal(Point2::new(15.0, 0.0)),
            boulders,
            1.0,
            3.0,
            2.0,
        )
        .unwrap();
        let before = project_to_goal(&f, &Point2::origin(), 0.0, 0.25, 200.0);
        let changes = suggest_spins(&mut f, &Point2::origin(), 0.0, 0.25, 200.0, 2.0, 0.5, 4);
        assert!(!changes.is_empty());
        assert_eq!(changes[0].spin, Spin::CounterClockwise);
        let after = project_to_goal(&f, &Point2::origin(), 0.0, 0.25, 200.0);
        assert!(after.reached);
        assert!(after.length + 0.5 < before.length || !before.reached);
    }

    #[test]
    fn the_goal_heading_points_at_the_goal() {
        let f = NatField::new(
            Substrate::Goal(Point2::new(0.0, 5.0)),
            vec![],
            1.0,
            3.0,
            2.0,
        )
        .unwrap();
        assert!(
            (goal_heading(&f, &Point2::origin(), 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
    }
}
