//! The corridor planner's ways over unknown ground (`core_rs/nav/src/corridor_graph.rs`), for
//! `atlantis.deliberative.corridor_planner`.

use crate::nav_api::NavigationError;
use nav::corridor_graph::{route_ways, Rock};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(corridor_route_ways, m)?)?;
    Ok(())
}

/// The shortest way between every two route points `points` (`(x, y)`) round `boulders`
/// (`(x, y, radius)`), keeping `clearance` (metres): an (n, n) array, infinite where no way goes
/// round. `seconds` bounds the wall time; past it, NavigationError with code `time_limit`.
#[pyfunction]
#[pyo3(signature = (points, boulders, clearance, seconds=None))]
fn corridor_route_ways<'py>(
    py: Python<'py>,
    points: Vec<(f64, f64)>,
    boulders: Vec<(f64, f64, f64)>,
    clearance: f64,
    seconds: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rocks: Vec<Rock> = boulders
        .into_iter()
        .map(|(x, y, radius)| Rock { x, y, radius })
        .collect();
    let n = points.len();
    match py.detach(|| route_ways(&points, &rocks, clearance, seconds)) {
        Ok(ways) => PyArray1::from_vec(py, ways.lengths).reshape([n, n]),
        Err(e) => {
            let err = NavigationError::new_err(e.to_string());
            err.value(py).setattr("code", e.code())?;
            Err(err)
        }
    }
}
