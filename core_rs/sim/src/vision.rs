//! Stereo frames and range scans: arrays for the deliberative layer, not ALFA channels.

use crate::physics::Scene;
use crate::sensors::{noise, poisson, to_world};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Rays across a stereo frame's horizontal field of view, unless the robot file says.
pub const STEREO_COLUMNS: usize = 48;
/// Points sampled up each column that hits something, unless the robot file says.
pub const STEREO_ROWS: usize = 4;
/// Height of the obstacles the cameras see, m.
pub const OBSTACLE_HEIGHT: f64 = 1.0;
/// Height of the cameras above the ground, m (Robbie is two metres tall).
pub const CAMERA_HEIGHT: f64 = 1.5;

/// The stereo model's parameters.
pub struct Stereo {
    /// Horizontal and vertical field of view, rad.
    pub fov: [f64; 2],
    /// Nearest range seen.
    pub min_range: f64,
    /// Farthest range seen.
    pub max_range: f64,
    /// Range noise, m per m.
    pub noise: f64,
    /// Drop probability per metre.
    pub myopia: f64,
    /// Mean phantom points per frame.
    pub phantoms: f64,
    /// Rays across the horizontal field of view.
    pub columns: usize,
    /// Points sampled up each column that hits something (a frame has at most columns x rows
    /// points and its phantoms).
    pub rows: usize,
}

/// One stereo frame from a head panned by `pan` and tilted by `tilt` (rad, up positive): 3-D
/// points (x forward, y left, z up from the ground) in the robot frame, on the part of each
/// obstacle the vertical field of view takes in. Far points are dropped more often (myopia) and a
/// few phantoms appear.
pub fn stereo_frame(
    scene: &Scene,
    pose: [f64; 3],
    pan: f64,
    tilt: f64,
    s: &Stereo,
    rng: &mut ChaCha8Rng,
) -> Vec<[f64; 3]> {
    let mut points = Vec::new();
    let origin = [pose[0], pose[1]];
    for col in 0..s.columns {
        let offset = -s.fov[0] / 2.0 + s.fov[0] * (col as f64 + 0.5) / s.columns as f64;
        let local = pan + offset;
        let Some(hit) = scene.cast(origin, pose[2] + local, s.max_range) else {
            continue;
        };
        if hit.distance < s.min_range {
            continue;
        }
        let low = (CAMERA_HEIGHT + hit.distance * (tilt - s.fov[1] / 2.0).tan()).max(0.0);
        let high =
            (CAMERA_HEIGHT + hit.distance * (tilt + s.fov[1] / 2.0).tan()).min(OBSTACLE_HEIGHT);
        if high <= low {
            continue;
        }
        for row in 0..s.rows {
            let r = hit.distance + noise(rng, s.noise * hit.distance);
            if rng.random::<f64>() < (s.myopia * hit.distance).min(1.0) {
                continue;
            }
            let z = low + (high - low) * (row as f64 + rng.random::<f64>()) / s.rows as f64;
            points.push([r * local.cos(), r * local.sin(), z]);
        }
    }
    for _ in 0..poisson(rng, s.phantoms) {
        let a = pan + (rng.random::<f64>() - 0.5) * s.fov[0];
        let r = s.min_range + rng.random::<f64>() * (s.max_range - s.min_range);
        let elevation = tilt + (rng.random::<f64>() - 0.5) * s.fov[1];
        let z = (CAMERA_HEIGHT + r * elevation.tan()).max(0.0);
        points.push([r * a.cos(), r * a.sin(), z]);
    }
    points
}

/// The scanner's parameters.
pub struct Scanner {
    /// Mounting point, robot frame.
    pub at: [f64; 2],
    /// Field of view, rad.
    pub fov: f64,
    /// Beams across it.
    pub beams: usize,
    /// Reading with no return.
    pub max_range: f64,
    /// Range noise, m.
    pub noise: f64,
}

/// One scan: ranges from the rightmost beam to the leftmost; `max_range` where nothing returns.
pub fn scan(scene: &Scene, pose: [f64; 3], s: &Scanner, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let origin = to_world(pose, s.at);
    (0..s.beams)
        .map(|k| {
            let a = -s.fov / 2.0 + s.fov * k as f64 / (s.beams - 1) as f64;
            match scene.cast(origin, pose[2] + a, s.max_range) {
                Some(h) => (h.distance + noise(rng, s.noise)).clamp(0.0, s.max_range),
                None => s.max_range,
            }
        })
        .collect()
}

/// Angle of scan beam `k` in the robot frame.
pub fn beam_angle(s: &Scanner, k: usize) -> f64 {
    -s.fov / 2.0 + s.fov * k as f64 / (s.beams - 1) as f64
}
