//! The vision mapper's kernels (`core_rs/nav/src/vision.rs`) for `atlantis.deliberative.vision`:
//! grid clusters and circle fits over NumPy arrays of world points.

use nav::vision::{
    self, BoundParams, FitParams, MarginParams, MarginPoints, Rescan, View, VisionError,
};
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(vision_clusters, m)?)?;
    m.add_function(wrap_pyfunction!(vision_fit_circle, m)?)?;
    m.add_function(wrap_pyfunction!(vision_fit_boulder, m)?)?;
    m.add_function(wrap_pyfunction!(vision_clusters_seen, m)?)?;
    m.add_function(wrap_pyfunction!(vision_pieces, m)?)?;
    m.add_function(wrap_pyfunction!(vision_bound, m)?)?;
    m.add_function(wrap_pyfunction!(vision_rescan, m)?)?;
    m.add_function(wrap_pyfunction!(vision_margin, m)?)?;
    m.add_function(wrap_pyfunction!(vision_silhouette_cut, m)?)?;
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

/// The mapper's state held to its bound (`BoulderMapper._bound`): `(kept, groups, frames,
/// newest)`, `kept` the indices of the points kept (None: all of them) and the groups those
/// of the kept points, with indices among them.
#[pyfunction]
#[pyo3(signature = (xy, frame, sigma, seq, *, cell, cluster_points, min_frames, patience, newest_frame))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn vision_bound<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    frame: PyReadonlyArray1<'py, i64>,
    sigma: PyReadonlyArray1<'py, f64>,
    seq: PyReadonlyArray1<'py, i64>,
    cell: f64,
    cluster_points: usize,
    min_frames: usize,
    patience: i64,
    newest_frame: i64,
) -> PyResult<(
    Option<Bound<'py, PyArray1<i64>>>,
    Vec<Bound<'py, PyArray1<i64>>>,
    Vec<usize>,
    Vec<i64>,
)> {
    let points = pairs(&xy, "xy")?;
    let frame = frame.as_array().to_vec();
    let sigma = sigma.as_array().to_vec();
    let seq = seq.as_array().to_vec();
    let params = BoundParams {
        cell,
        cluster_points,
        min_frames,
        patience,
        newest_frame,
    };
    let bounded = py
        .detach(|| vision::bound(&points, &frame, &sigma, &seq, &params))
        .map_err(refused)?;
    let kept = bounded
        .kept
        .map(|k| PyArray1::from_iter(py, k.into_iter().map(|i| i as i64)));
    let frames = bounded.groups.iter().map(|g| g.frames).collect();
    let newest = bounded.groups.iter().map(|g| g.newest).collect();
    let members = bounded
        .groups
        .into_iter()
        .map(|g| PyArray1::from_iter(py, g.members.into_iter().map(|i| i as i64)))
        .collect();
    Ok((kept, members, frames, newest))
}

/// The kept points a frame shows to be empty space (`BoulderMapper._rescan`): their indices,
/// ascending.
#[pyfunction]
#[pyo3(signature = (local, ranges, xy, sigma, pose, *, pan, fov, width, bins, clear_range, min_range, noise))]
#[allow(clippy::too_many_arguments)]
fn vision_rescan<'py>(
    py: Python<'py>,
    local: PyReadonlyArray2<'py, f64>,
    ranges: PyReadonlyArray1<'py, f64>,
    xy: PyReadonlyArray2<'py, f64>,
    sigma: PyReadonlyArray1<'py, f64>,
    pose: (f64, f64, f64),
    pan: f64,
    fov: f64,
    width: f64,
    bins: usize,
    clear_range: f64,
    min_range: f64,
    noise: f64,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let local = pairs(&local, "local")?;
    let ranges = ranges.as_array().to_vec();
    let xy = pairs(&xy, "xy")?;
    let sigma = sigma.as_array().to_vec();
    let view = View {
        pan,
        fov,
        width,
        bins,
    };
    let how = Rescan {
        pose: [pose.0, pose.1, pose.2],
        clear_range,
        min_range,
        noise,
    };
    let gone = py
        .detach(|| vision::rescan(&local, &ranges, &xy, &sigma, &view, &how))
        .map_err(refused)?;
    Ok(PyArray1::from_iter(py, gone.into_iter().map(|i| i as i64)))
}

/// Which of a frame's kept points may lie where their silhouette is cut rather than ended
/// (`BoulderMapper._silhouette_cut`).
#[pyfunction]
#[pyo3(signature = (every, ranges, kept, kept_ranges, *, pan, fov, column, columns, occlusion_step, noise))]
#[allow(clippy::too_many_arguments)]
fn vision_silhouette_cut<'py>(
    py: Python<'py>,
    every: PyReadonlyArray2<'py, f64>,
    ranges: PyReadonlyArray1<'py, f64>,
    kept: PyReadonlyArray2<'py, f64>,
    kept_ranges: PyReadonlyArray1<'py, f64>,
    pan: f64,
    fov: f64,
    column: f64,
    columns: usize,
    occlusion_step: f64,
    noise: f64,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let every = pairs(&every, "every")?;
    let ranges = ranges.as_array().to_vec();
    let kept = pairs(&kept, "kept")?;
    let kept_ranges = kept_ranges.as_array().to_vec();
    let view = View {
        pan,
        fov,
        width: column,
        bins: columns,
    };
    let cut = py
        .detach(|| {
            vision::silhouette_cut(
                &every,
                &ranges,
                &kept,
                &kept_ranges,
                &view,
                occlusion_step,
                noise,
            )
        })
        .map_err(refused)?;
    Ok(PyArray1::from_vec(py, cut))
}

fn indices(array: &PyReadonlyArray1<'_, i64>, n: usize, what: &str) -> PyResult<Vec<usize>> {
    array
        .as_array()
        .iter()
        .map(|&m| match usize::try_from(m) {
            Ok(i) if i < n => Ok(i),
            _ => Err(PyValueError::new_err(format!(
                "{what}: {m} is not a point's index (0..{n})"
            ))),
        })
        .collect()
}

/// A boulder's margin (`atlantis.deliberative.vision.boulder_margin`) from the points `part`
/// of the mapper's state, and, for a wall piece, the `cluster` it was cut from.
#[pyfunction]
#[pyo3(signature = (xy, view, sigma, edge, frame, part, circle, cluster=None, *, column, cut_reach, wall_length, sigmas=2.0, share=99.0, depth_ratio=1.0, spread_seen=0.5))]
#[allow(clippy::too_many_arguments)]
fn vision_margin(
    py: Python<'_>,
    xy: PyReadonlyArray2<'_, f64>,
    view: PyReadonlyArray2<'_, f64>,
    sigma: PyReadonlyArray1<'_, f64>,
    edge: PyReadonlyArray1<'_, bool>,
    frame: PyReadonlyArray1<'_, i64>,
    part: PyReadonlyArray1<'_, i64>,
    circle: (f64, f64, f64),
    cluster: Option<PyReadonlyArray1<'_, i64>>,
    column: f64,
    cut_reach: f64,
    wall_length: f64,
    sigmas: f64,
    share: f64,
    depth_ratio: f64,
    spread_seen: f64,
) -> PyResult<f64> {
    // Only the piece's own rows (and its cluster's places) are read: the arrays are the
    // mapper's whole state.
    let (xy, view, sigma) = (xy.as_array(), view.as_array(), sigma.as_array());
    let (edge, frame) = (edge.as_array(), frame.as_array());
    let n = xy.nrows();
    if xy.ncols() != 2
        || view.ncols() != 2
        || view.nrows() != n
        || sigma.len() != n
        || edge.len() != n
        || frame.len() != n
    {
        return Err(PyValueError::new_err(
            "xy and view must be (n, 2), sigma, edge and frame (n,), one row a point",
        ));
    }
    let part = indices(&part, n, "part")?;
    let cluster = cluster.map(|c| indices(&c, n, "cluster")).transpose()?;
    let row = |a: &numpy::ndarray::ArrayView2<'_, f64>, i: usize| [a[(i, 0)], a[(i, 1)]];
    let own_xy: Vec<[f64; 2]> = part.iter().map(|&i| row(&xy, i)).collect();
    let own_view: Vec<[f64; 2]> = part.iter().map(|&i| row(&view, i)).collect();
    let own_sigma: Vec<f64> = part.iter().map(|&i| sigma[i]).collect();
    let own_edge: Vec<bool> = part.iter().map(|&i| edge[i]).collect();
    let own_frame: Vec<i64> = part.iter().map(|&i| frame[i]).collect();
    let mates: Option<Vec<[f64; 2]>> = cluster.map(|c| c.iter().map(|&i| row(&xy, i)).collect());
    let points = MarginPoints {
        xy: &own_xy,
        view: &own_view,
        sigma: &own_sigma,
        edge: &own_edge,
        frame: &own_frame,
    };
    let local: Vec<usize> = (0..part.len()).collect();
    let params = MarginParams {
        column,
        sigmas,
        share,
        cut_reach,
        wall_length,
        depth_ratio,
        spread_seen,
    };
    py.detach(|| vision::margin(&points, &local, circle, mates.as_deref(), &params))
        .map_err(refused)
}
