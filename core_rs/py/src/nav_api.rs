//! The navigation kernels (`core_rs/nav`): Navigation Templates, spin assignment, the tactical
//! and strategic planners and the grid planner, for `atlantis.navigation`.
//!
//! Poses cross as `(x, y, heading)` tuples, boulders as `(x, y, radius, spin)` with spin +1
//! counter-clockwise and -1 clockwise; the Python package gives them names.

use crate::errors::AtlantisError;
use nalgebra::Point2;
use nav::geometry::{Footprint, Pose};
use nav::grid::{GridParams, Known, Obstacle};
use nav::nat::{Boulder, NatField as Field, Spin, Substrate};
use nav::spin::{SpinParams, SpinReason};
use nav::tactical::{ExactCheck, FirstLeg, Manoeuvre, TacticalParams};
use nav::NavError;
use pyo3::prelude::*;

pyo3::create_exception!(
    atlantis.errors,
    NavigationError,
    AtlantisError,
    "A navigation kernel refuses its input or finds no path. Carries `code` (`non_finite`, `not_positive`, `short_trajectory`, `grid_too_large`, `no_path`)."
);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("NavigationError", m.py().get_type::<NavigationError>())?;
    m.add_class::<NatField>()?;
    m.add_class::<TacticalPlanner>()?;
    m.add_function(wrap_pyfunction!(assign_spins, m)?)?;
    m.add_function(wrap_pyfunction!(project_to_goal, m)?)?;
    m.add_function(wrap_pyfunction!(suggest_spins, m)?)?;
    m.add_function(wrap_pyfunction!(grid_path, m)?)?;
    m.add_function(wrap_pyfunction!(grid_path_plain, m)?)?;
    Ok(())
}

fn nav_error(py: Python<'_>, e: &NavError) -> PyErr {
    let err = NavigationError::new_err(e.to_string());
    match err.value(py).setattr("code", e.code()) {
        Ok(()) => err,
        Err(failure) => failure,
    }
}

fn spin_of(sign: i64) -> Spin {
    if sign >= 0 {
        Spin::CounterClockwise
    } else {
        Spin::Clockwise
    }
}

fn sign_of(spin: Spin) -> i64 {
    spin.sign() as i64
}

fn boulders(py: Python<'_>, given: Vec<(f64, f64, f64, i64)>) -> PyResult<Vec<Boulder>> {
    given
        .into_iter()
        .map(|(x, y, r, s)| Boulder::new(x, y, r, spin_of(s)).map_err(|e| nav_error(py, &e)))
        .collect()
}

/// A shuffle as Python sees it: `(turn, legs, poses)`.
type ShuffleOut = (f64, usize, Vec<(f64, f64, f64)>);

fn poses_out(poses: &[Pose]) -> Vec<(f64, f64, f64)> {
    poses.iter().map(Pose::to_tuple).collect()
}

/// A substrate NaT and its modifier NaTs (boulders with spins): the field whose gradient the
/// robot follows.
#[pyclass(module = "atlantis.navigation", frozen)]
pub struct NatField {
    field: Field,
}

#[pymethods]
impl NatField {
    /// Exactly one substrate: `goal=(x, y)`, `direction=heading` or `trajectory=[(x, y), ...]`.
    #[new]
    #[pyo3(signature = (boulders, *, goal=None, direction=None, trajectory=None, clearance=1.0, influence=3.0, lookahead=2.0, trajectory_lookahead=2.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        boulders: Vec<(f64, f64, f64, i64)>,
        goal: Option<(f64, f64)>,
        direction: Option<f64>,
        trajectory: Option<Vec<(f64, f64)>>,
        clearance: f64,
        influence: f64,
        lookahead: f64,
        trajectory_lookahead: f64,
    ) -> PyResult<NatField> {
        let err = |e: NavError| nav_error(py, &e);
        let substrate = match (goal, direction, trajectory) {
            (Some((x, y)), None, None) => {
                nav::error::finite(x, "the goal's x").map_err(err)?;
                nav::error::finite(y, "the goal's y").map_err(err)?;
                Substrate::Goal(Point2::new(x, y))
            }
            (None, Some(h), None) => {
                Substrate::Direction(nav::error::finite(h, "the direction").map_err(err)?)
            }
            (None, None, Some(points)) => Substrate::trajectory(
                points.into_iter().map(|(x, y)| Point2::new(x, y)).collect(),
                trajectory_lookahead,
            )
            .map_err(err)?,
            _ => {
                return Err(pyo3::exceptions::PyTypeError::new_err(
                    "give exactly one substrate: goal, direction or trajectory",
                ))
            }
        };
        let bs = self::boulders(py, boulders)?;
        let field = Field::new(substrate, bs, clearance, influence, lookahead).map_err(err)?;
        Ok(NatField { field })
    }

    /// `(dx, dy, hemmed_in)`: the preferred direction of travel at `(x, y)` for a robot heading
    /// `heading`, and whether no direction within the look-ahead avoids every boulder.
    fn gradient(&self, x: f64, y: f64, heading: f64) -> (f64, f64, bool) {
        let g = self.field.gradient(&Point2::new(x, y), heading);
        (g.direction.x, g.direction.y, g.hemmed_in)
    }

    /// Whether the ray from `(x, y)` along `(dx, dy)` (a unit vector) meets a boulder within
    /// the look-ahead.
    fn points_into(&self, x: f64, y: f64, dx: f64, dy: f64) -> bool {
        self.field
            .points_into(&Point2::new(x, y), &nalgebra::Vector2::new(dx, dy))
    }

    /// The boulders, `(x, y, radius, spin)`.
    #[getter]
    fn boulders(&self) -> Vec<(f64, f64, f64, i64)> {
        self.field
            .boulders
            .iter()
            .map(|b| (b.center.x, b.center.y, b.radius, sign_of(b.spin)))
            .collect()
    }

    /// Where the substrate ends (`None` for a direction).
    #[getter]
    fn goal(&self) -> Option<(f64, f64)> {
        self.field.substrate.goal().map(|g| (g.x, g.y))
    }

    /// How far from a boulder's edge the robot's centre line keeps, m.
    #[getter]
    fn clearance(&self) -> f64 {
        self.field.clearance
    }

    /// The same substrate with other spins (one per boulder, in order).
    fn with_spins(&self, spins: Vec<i64>) -> PyResult<NatField> {
        if spins.len() != self.field.boulders.len() {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "{} spins for {} boulders",
                spins.len(),
                self.field.boulders.len()
            )));
        }
        let mut field = self.field.clone();
        for (b, s) in field.boulders.iter_mut().zip(spins) {
            b.spin = spin_of(s);
        }
        Ok(NatField { field })
    }
}

/// The tactical planner of 5.4.3.2 for one robot: its footprint, turning radius and how far it
/// looks ahead.
#[pyclass(module = "atlantis.navigation", frozen)]
pub struct TacticalPlanner {
    params: TacticalParams,
}

#[pymethods]
impl TacticalPlanner {
    #[new]
    #[pyo3(signature = (*, length, width, min_turn_radius, step=0.25, horizon=6.0, steer_gain=0.5, margin=0.1, max_backup=4.0, skid_leg=1.0, forward_shuffles=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        length: f64,
        width: f64,
        min_turn_radius: f64,
        step: f64,
        horizon: f64,
        steer_gain: f64,
        margin: f64,
        max_backup: f64,
        skid_leg: f64,
        forward_shuffles: bool,
    ) -> PyResult<TacticalPlanner> {
        let check =
            |v: f64, what: &str| nav::error::positive(v, what).map_err(|e| nav_error(py, &e));
        check(length, "the footprint's length")?;
        check(width, "the footprint's width")?;
        check(min_turn_radius, "the minimum turning radius")?;
        check(step, "the projection step")?;
        check(horizon, "the horizon")?;
        check(steer_gain, "the steering gain")?;
        check(max_backup, "the longest back-up")?;
        check(skid_leg, "the skid turn's leg")?;
        nav::error::finite(margin, "the margin").map_err(|e| nav_error(py, &e))?;
        Ok(TacticalPlanner {
            params: TacticalParams {
                footprint: Footprint { length, width },
                min_turn_radius,
                step,
                horizon,
                steer_gain,
                margin,
                max_backup,
                skid_leg,
                forward_shuffles,
            },
        })
    }

    /// The forward path from `pose` over `distance` metres, steering toward the gradient
    /// within the turning radius: `[(x, y, heading), ...]`.
    fn project(
        &self,
        field: &NatField,
        pose: (f64, f64, f64),
        distance: f64,
    ) -> Vec<(f64, f64, f64)> {
        let p = Pose::new(pose.0, pose.1, pose.2);
        poses_out(&nav::tactical::project(
            &field.field,
            &p,
            distance,
            &self.params,
        ))
    }

    /// `(curvature, poses)`: backing up `distance` metres at full lock toward the gradient.
    fn backing_arc(
        &self,
        field: &NatField,
        pose: (f64, f64, f64),
        distance: f64,
    ) -> (f64, Vec<(f64, f64, f64)>) {
        let p = Pose::new(pose.0, pose.1, pose.2);
        let (k, poses) = nav::tactical::backing_arc(&field.field, &p, distance, &self.params);
        (k, poses_out(&poses))
    }

    /// `(turn, legs, poses)`: the skid turn's shuffle toward the gradient, legs of `leg`
    /// metres (default `skid_leg`), the first forwards when `forward_first`, else backwards.
    #[pyo3(signature = (field, pose, max_legs, leg=None, forward_first=false))]
    fn shuffle(
        &self,
        py: Python<'_>,
        field: &NatField,
        pose: (f64, f64, f64),
        max_legs: usize,
        leg: Option<f64>,
        forward_first: bool,
    ) -> PyResult<ShuffleOut> {
        let leg = leg.unwrap_or(self.params.skid_leg);
        nav::error::positive(leg, "the shuffle's leg").map_err(|e| nav_error(py, &e))?;
        let first = if forward_first {
            FirstLeg::Forward
        } else {
            FirstLeg::Backward
        };
        let p = Pose::new(pose.0, pose.1, pose.2);
        let (turn, legs, poses) =
            nav::tactical::shuffle_legs(&field.field, &p, max_legs, leg, first, &self.params);
        Ok((turn, legs, poses_out(&poses)))
    }

    /// The shuffles the planner tries, in order: `(forward_first, leg)`, leg in metres (the
    /// thesis's alone unless `forward_shuffles`).
    #[getter]
    fn shuffles(&self) -> Vec<(bool, f64)> {
        self.params
            .shuffles()
            .iter()
            .map(|(first, fraction)| (*first == FirstLeg::Forward, self.params.skid_leg * fraction))
            .collect()
    }

    /// The index of the first pose whose footprint (grown by the margin) meets a boulder of
    /// `field`, by exact geometry, or None.
    fn first_hit(&self, field: &NatField, poses: Vec<(f64, f64, f64)>) -> Option<usize> {
        let ps: Vec<Pose> = poses.iter().map(|p| Pose::new(p.0, p.1, p.2)).collect();
        let check = ExactCheck {
            boulders: &field.field.boulders,
            footprint: self.params.footprint,
            margin: self.params.margin,
        };
        nav::tactical::SweepCheck::first_hit(&check, &ps)
    }

    /// `(kind, value, poses)`: the manoeuvre committed to, by exact geometry. `kind` is
    /// `forward` (value 0), `back-up` (value: its distance, m), `skid-turn` (value: its legs)
    /// or `blocked`.
    fn plan(
        &self,
        field: &NatField,
        pose: (f64, f64, f64),
    ) -> (&'static str, f64, Vec<(f64, f64, f64)>) {
        let p = Pose::new(pose.0, pose.1, pose.2);
        let check = ExactCheck {
            boulders: &field.field.boulders,
            footprint: self.params.footprint,
            margin: self.params.margin,
        };
        let m = nav::tactical::plan(&field.field, &p, &self.params, &check);
        let value = match &m {
            Manoeuvre::BackUp { distance, .. } => *distance,
            Manoeuvre::SkidTurn { legs, .. } => *legs as f64,
            _ => 0.0,
        };
        (m.kind(), value, poses_out(m.poses()))
    }

    /// The curvature (1/m) the control layer steers for heading error `error` (rad).
    fn steer(&self, error: f64) -> f64 {
        nav::tactical::steer(error, &self.params)
    }
}

/// `[(spin, reason), ...]` for each boulder `(x, y, radius)` seen from `pose` heading for
/// `goal`: the heuristic of 5.3.1, with forced spins for the turning radius when `forced`.
/// Reasons: `nominal`, `forced`, `blocked`.
#[pyfunction]
#[pyo3(signature = (pose, goal, boulders, *, forced, length, width, min_turn_radius, heading_range=10.0, margin=0.2))]
#[allow(clippy::too_many_arguments)]
fn assign_spins(
    pose: (f64, f64, f64),
    goal: (f64, f64),
    boulders: Vec<(f64, f64, f64)>,
    forced: bool,
    length: f64,
    width: f64,
    min_turn_radius: f64,
    heading_range: f64,
    margin: f64,
) -> Vec<(i64, &'static str)> {
    let p = Pose::new(pose.0, pose.1, pose.2);
    let substrate = Substrate::Goal(Point2::new(goal.0, goal.1));
    let params = SpinParams {
        heading_range,
        min_turn_radius,
        footprint: Footprint { length, width },
        margin,
    };
    boulders
        .iter()
        .map(|&(x, y, r)| {
            let (spin, why) =
                nav::spin::assign_spin(&p, &substrate, &Point2::new(x, y), r, forced, &params);
            let reason = match why {
                SpinReason::Nominal => "nominal",
                SpinReason::Forced => "forced",
                SpinReason::Blocked => "blocked",
                SpinReason::Given => "given",
            };
            (sign_of(spin), reason)
        })
        .collect()
}

/// `(points, length, reached)`: the gradient followed from `start` as a point would.
#[pyfunction]
#[pyo3(signature = (field, start, *, step=0.5, max_length=200.0))]
fn project_to_goal(
    field: &NatField,
    start: (f64, f64, f64),
    step: f64,
    max_length: f64,
) -> (Vec<(f64, f64)>, f64, bool) {
    let p = nav::strategic::project_to_goal(
        &field.field,
        &Point2::new(start.0, start.1),
        start.2,
        step,
        max_length,
    );
    (
        p.points.iter().map(|q| (q.x, q.y)).collect(),
        p.length,
        p.reached,
    )
}

/// The strategic planner: `[(boulder index, spin, projected length), ...]`, greedy spin
/// changes that shorten the gradient's projected path to the goal.
#[pyfunction]
#[pyo3(signature = (field, start, *, step=0.5, max_length=200.0, band=2.0, min_gain=1.0, max_changes=3))]
#[allow(clippy::too_many_arguments)]
fn suggest_spins(
    field: &NatField,
    start: (f64, f64, f64),
    step: f64,
    max_length: f64,
    band: f64,
    min_gain: f64,
    max_changes: usize,
) -> Vec<(usize, i64, f64)> {
    let mut f = field.field.clone();
    nav::strategic::suggest_spins(
        &mut f,
        &Point2::new(start.0, start.1),
        start.2,
        step,
        max_length,
        band,
        min_gain,
        max_changes,
    )
    .into_iter()
    .map(|c| (c.boulder, sign_of(c.spin), c.length))
    .collect()
}

/// A grid planner of `nav::grid`: the fast one, or the plain one it is held to.
type GridPlanner = fn(
    &Point2<f64>,
    &Point2<f64>,
    &[Obstacle],
    &GridParams,
    Option<&Known>,
) -> Result<Vec<Point2<f64>>, NavError>;

/// [`grid_path`] and [`grid_path_plain`] with the planner given: a recovery path from `start` to `goal` around the circles `obstacles`
/// (`(x, y, radius)`), by A* on a grid over `bounds` (`(xmin, ymin, xmax, ymax)`).
/// With `known` (the scanned cells `(i, j)`, `known_cell` m square), ground outside them costs
/// `unknown_cost` times as much.
#[allow(clippy::too_many_arguments)]
fn grid_path_with(
    plan: GridPlanner,
    py: Python<'_>,
    start: (f64, f64),
    goal: (f64, f64),
    obstacles: Vec<(f64, f64, f64)>,
    bounds: (f64, f64, f64, f64),
    cell: f64,
    clearance: f64,
    margin: f64,
    soft_cost: f64,
    start_escape: f64,
    known: Option<Vec<(i64, i64)>>,
    known_cell: f64,
    unknown_cost: f64,
) -> PyResult<Vec<(f64, f64)>> {
    let obs: Vec<Obstacle> = obstacles
        .into_iter()
        .map(|(x, y, r)| Obstacle {
            center: Point2::new(x, y),
            radius: r,
        })
        .collect();
    let params = GridParams {
        bounds: [bounds.0, bounds.1, bounds.2, bounds.3],
        cell,
        clearance,
        margin,
        soft_cost,
        start_escape,
    };
    let known = known.map(|cells| Known {
        cell: known_cell,
        cells: cells.into_iter().collect(),
        unknown_cost,
    });
    let path = py
        .detach(|| {
            plan(
                &Point2::new(start.0, start.1),
                &Point2::new(goal.0, goal.1),
                &obs,
                &params,
                known.as_ref(),
            )
        })
        .map_err(|e| nav_error(py, &e))?;
    Ok(path.iter().map(|p| (p.x, p.y)).collect())
}

/// A recovery path `[(x, y), ...]` from `start` to `goal` around the circles `obstacles`
/// (`(x, y, radius)`), by A* on a grid over `bounds` (`(xmin, ymin, xmax, ymax)`).
/// With `known` (the scanned cells `(i, j)`, `known_cell` m square), ground outside them costs
/// `unknown_cost` times as much.
#[pyfunction]
#[pyo3(signature = (start, goal, obstacles, bounds, *, cell=0.25, clearance=0.8, margin=0.6, soft_cost=4.0, start_escape=2.0, known=None, known_cell=1.0, unknown_cost=1.0))]
#[allow(clippy::too_many_arguments)]
fn grid_path(
    py: Python<'_>,
    start: (f64, f64),
    goal: (f64, f64),
    obstacles: Vec<(f64, f64, f64)>,
    bounds: (f64, f64, f64, f64),
    cell: f64,
    clearance: f64,
    margin: f64,
    soft_cost: f64,
    start_escape: f64,
    known: Option<Vec<(i64, i64)>>,
    known_cell: f64,
    unknown_cost: f64,
) -> PyResult<Vec<(f64, f64)>> {
    grid_path_with(
        nav::grid::plan_path_known,
        py,
        start,
        goal,
        obstacles,
        bounds,
        cell,
        clearance,
        margin,
        soft_cost,
        start_escape,
        known,
        known_cell,
        unknown_cost,
    )
}

/// `grid_path` searched the plain way (no flood from the goal): the same answers, slower.
/// The reference the tests hold `grid_path` to and the benchmark's baseline, not for use.
#[pyfunction]
#[pyo3(signature = (start, goal, obstacles, bounds, *, cell=0.25, clearance=0.8, margin=0.6, soft_cost=4.0, start_escape=2.0, known=None, known_cell=1.0, unknown_cost=1.0))]
#[allow(clippy::too_many_arguments)]
fn grid_path_plain(
    py: Python<'_>,
    start: (f64, f64),
    goal: (f64, f64),
    obstacles: Vec<(f64, f64, f64)>,
    bounds: (f64, f64, f64, f64),
    cell: f64,
    clearance: f64,
    margin: f64,
    soft_cost: f64,
    start_escape: f64,
    known: Option<Vec<(i64, i64)>>,
    known_cell: f64,
    unknown_cost: f64,
) -> PyResult<Vec<(f64, f64)>> {
    grid_path_with(
        nav::grid::plan_path_plain,
        py,
        start,
        goal,
        obstacles,
        bounds,
        cell,
        clearance,
        margin,
        soft_cost,
        start_escape,
        known,
        known_cell,
        unknown_cost,
    )
}
