//! The vision mapper's kernels (`core_rs/nav/src/vision.rs`) for `atlantis.deliberative.vision`:
//! grid clusters and circle fits over NumPy arrays of world points.

use nav::vision::{self, FitParams, VisionError};
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(vision_clusters, m)?)?;
    m.add_function(wrap_pyfunction!(vision_fit_circle, m)?)?;
    m.add_function(wrap_pyfunction!(vision_fit_boulder, m)?)?;
    m.add_function(wrap_pyfunction!(vision_clusters_seen, m)?)?;
    m.add_function(wrap_pyfunction!(vision_pieces, m)?)?;
    Ok(())
}

fn refused(e: VisionError) -> PyErr {
    PyValueError::new_err(format!("{e} ({})", e.code()))
}

fn pairs(array: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Vec<[f64; 2]>> {
    let shape = array.shape();
    if shape[1] != 2 {
        return Err(PyValueError::new_err(format!(
            "{what} must be (n, 2), not {shape:?}"
        )));
    }
    Ok(array
        .as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1]])
        .collect())
}

/// Indices of the points of each 8-connected group of occupied grid cells, each ascending, the
/// groups in the order of their first cells.
#[pyfunction]
fn vision_clusters<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    cell: f64,
) -> PyResult<Vec<Bound<'py, PyArray1<i64>>>> {
    let points = pairs(&xy, "xy")?;
    let groups = py
        .detach(|| vision::clusters(&points, cell))
        .map_err(refused)?;
    Ok(groups
        .into_iter()
        .map(|g| PyArray1::from_iter(py, g.into_iter().map(|i| i as i64)))
        .collect())
}

/// The circle `(x, y, radius)` the points lie on (see `atlantis.deliberative.vision.fit_circle`).
#[pyfunction]
#[pyo3(signature = (xy, weights=None, viewpoints=None, *, min_radius=0.05, max_radius=5.0, iterations=40))]
fn vision_fit_circle(
    py: Python<'_>,
    xy: PyReadonlyArray2<'_, f64>,
    weights: Option<PyReadonlyArray1<'_, f64>>,
    viewpoints: Option<PyReadonlyArray2<'_, f64>>,
    min_radius: f64,
    max_radius: f64,
    iterations: usize,
) -> PyResult<(f64, f64, f64)> {
    let points = pairs(&xy, "xy")?;
    let weights = weights.map(|w| w.as_array().to_vec());
    let views = viewpoints.map(|v| pairs(&v, "viewpoints")).transpose()?;
    let params = FitParams {
        min_radius,
        max_radius,
        iterations,
    };
    py.detach(|| vision::fit_circle(&points, weights.as_deref(), views.as_deref(), &params))
        .map_err(refused)
}

/// A boulder's circle from its points, viewpoints and range errors: a fit, then a refit
/// without the points more than `outlier` sigmas off it.
#[pyfunction]
#[pyo3(signature = (xy, views, sigma, *, outlier, min_points, min_radius, max_radius, iterations=40))]
#[allow(clippy::too_many_arguments)]
fn vision_fit_boulder(
    py: Python<'_>,
    xy: PyReadonlyArray2<'_, f64>,
    views: PyReadonlyArray2<'_, f64>,
    sigma: PyReadonlyArray1<'_, f64>,
    outlier: f64,
    min_points: usize,
    min_radius: f64,
    max_radius: f64,
    iterations: usize,
) -> PyResult<(f64, f64, f64)> {
    let points = pairs(&xy, "xy")?;
    let views = pairs(&views, "views")?;
    let sigma = sigma.as_array().to_vec();
    let params = FitParams {
        min_radius,
        max_radius,
        iterations,
    };
    py.detach(|| vision::fit_boulder(&points, &views, &sigma, outlier, min_points, &params))
        .map_err(refused)
}

/// `vision_clusters` with each group's distinct frames and newest frame: `(groups, frames,
/// newest)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn vision_clusters_seen<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    frame: PyReadonlyArray1<'py, i64>,
    cell: f64,
) -> PyResult<(Vec<Bound<'py, PyArray1<i64>>>, Vec<usize>, Vec<i64>)> {
    let points = pairs(&xy, "xy")?;
    let frame = frame.as_array().to_vec();
    let groups = py
        .detach(|| vision::clusters_seen(&points, &frame, cell))
        .map_err(refused)?;
    let frames = groups.iter().map(|g| g.frames).collect();
    let newest = groups.iter().map(|g| g.newest).collect();
    let members = groups
        .into_iter()
        .map(|g| PyArray1::from_iter(py, g.members.into_iter().map(|i| i as i64)))
        .collect();
    Ok((members, frames, newest))
}

/// A cluster (`members`, indices into the arrays) as its boulders: itself, or a wall's pieces.
#[pyfunction]
#[pyo3(signature = (xy, views, sigma, members, *, wall_length, piece))]
fn vision_pieces<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    views: PyReadonlyArray2<'py, f64>,
    sigma: PyReadonlyArray1<'py, f64>,
    members: PyReadonlyArray1<'py, i64>,
    wall_length: f64,
    piece: f64,
) -> PyResult<Vec<Bound<'py, PyArray1<i64>>>> {
    let (xy, views, sigma) = (xy.as_array(), views.as_array(), sigma.as_array());
    let n = xy.nrows();
    if xy.ncols() != 2 || views.ncols() != 2 || views.nrows() != n || sigma.len() != n {
        return Err(PyValueError::new_err(
            "xy and views must be (n, 2) and sigma (n,), one row a point",
        ));
    }
    // Only the cluster's own rows are read: the arrays are the mapper's whole state.
    let mut chosen = Vec::with_capacity(members.len());
    for &m in members.as_array() {
        match usize::try_from(m) {
            Ok(i) if i < n => chosen.push(i),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "member {m} is not a point's index (0..{n})"
                )))
            }
        }
    }
    let points: Vec<[f64; 2]> = chosen.iter().map(|&i| [xy[(i, 0)], xy[(i, 1)]]).collect();
    let eyes: Vec<[f64; 2]> = chosen
        .iter()
        .map(|&i| [views[(i, 0)], views[(i, 1)]])
        .collect();
    let errors: Vec<f64> = chosen.iter().map(|&i| sigma[i]).collect();
    let local: Vec<usize> = (0..chosen.len()).collect();
    let parts =
        vision::pieces(&points, &eyes, &errors, &local, wall_length, piece).map_err(refused)?;
    Ok(parts
        .into_iter()
        .map(|p| PyArray1::from_iter(py, p.into_iter().map(|i| chosen[i] as i64)))
        .collect())
}
