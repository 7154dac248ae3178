//! Sensor models, each with the failure modes the thesis measured: sonar specular reflection,
//! minimum range, resolution and far-range error; compass anomalies; bump arcs; occluded photocells.

use crate::physics::{Hit, Scene};
use crate::world::World;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;

/// Rays cast across a sonar's beam (one a degree for the usual 30-degree beam).
pub const SONAR_RAYS: usize = 31;
/// How far from head-on a surface may be and still echo, beyond the rays' spacing: the roughness
/// of real walls and furniture, radians.
pub const SONAR_ROUGHNESS: f64 = 2.0 * PI / 180.0;

/// Wraps an angle into (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let mut x = (a + PI).rem_euclid(2.0 * PI) - PI;
    if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

/// A sample of zero-mean noise (0 when `sigma` is not positive).
pub fn noise(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    if sigma > 0.0 && sigma.is_finite() {
        Normal::new(0.0, sigma).map_or(0.0, |n| n.sample(rng))
    } else {
        0.0
    }
}

/// Parameters of one sonar.
pub struct Sonar {
    /// Mounting point, robot frame.
    pub at: [f64; 2],
    /// Direction, robot frame, rad.
    pub angle: f64,
    /// Full beam width, rad.
    pub beam: f64,
    /// Nearest readable range.
    pub min_range: f64,
    /// Reading with no echo.
    pub max_range: f64,
    /// Quantum.
    pub resolution: f64,
    /// Range beyond which the error grows.
    pub accurate_range: f64,
    /// Error growth, m of sigma per m beyond `accurate_range`.
    pub error_growth: f64,
}

/// A point of the robot frame in the world frame.
pub fn to_world(pose: [f64; 3], p: [f64; 2]) -> [f64; 2] {
    let (c, s) = (pose[2].cos(), pose[2].sin());
    [pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]]
}

/// Signed angle from a ray coming back to the surface normal (0 when the ray meets it head on).
fn incidence(ray_angle: f64, normal: [f64; 2]) -> f64 {
    let back = [-ray_angle.cos(), -ray_angle.sin()];
    let cross = back[0] * normal[1] - back[1] * normal[0];
    let dot = back[0] * normal[0] + back[1] * normal[1];
    cross.atan2(dot)
}

/// Two neighbouring rays on one surface whose incidences lie on either side of head on, neither
/// grazing, straddle a point that faces the sonar: a curved surface echoes from there.
const STRADDLE_LIMIT: f64 = 30.0 * PI / 180.0;

/// One sonar reading. Rays fan across the beam; a ray returns an echo only where it meets a
/// surface nearly head on (within the rays' spacing and the surface's roughness), or where two
/// neighbouring rays straddle a point of one surface that faces the sonar. So a flat wall whose
/// normal lies outside the beam, more than half the beam width off its axis, reflects it away
/// like a mirror, while a pillar anywhere in the beam echoes from its nearest face; a convex
/// corner, whose two faces both look away, stays invisible as the thesis found.
pub fn sonar(scene: &Scene, pose: [f64; 3], s: &Sonar, rng: &mut ChaCha8Rng) -> f64 {
    let origin = to_world(pose, s.at);
    let axis = pose[2] + s.angle;
    let spacing = s.beam / (SONAR_RAYS - 1) as f64;
    let mut nearest: Option<f64> = None;
    let mut previous: Option<(Hit, f64)> = None;
    for k in 0..SONAR_RAYS {
        let a = axis - s.beam / 2.0 + spacing * k as f64;
        let Some(hit) = scene.cast(origin, a, s.max_range) else {
            previous = None;
            continue;
        };
        let i = incidence(a, hit.normal);
        let mut echo = i.abs() <= spacing / 2.0 + SONAR_ROUGHNESS;
        if let Some((p, pi)) = previous {
            let straddles = p.collider == hit.collider
                && pi.signum() != i.signum()
                && pi.abs().max(i.abs()) < STRADDLE_LIMIT;
            echo |= straddles;
        }
        if echo {
            nearest = Some(nearest.map_or(hit.distance, |n: f64| n.min(hit.distance)));
        }
        previous = Some((hit, i));
    }
    let Some(range) = nearest else {
        return s.max_range;
    };
    let sigma = (range - s.accurate_range).max(0.0) * s.error_growth;
    let noisy = (range + noise(rng, sigma)).clamp(0.0, s.max_range);
    let quantised = (noisy / s.resolution).round() * s.resolution;
    quantised.max(s.min_range).min(s.max_range)
}

/// An infrared proximity detector: anything within range along its beam.
pub fn infrared(scene: &Scene, pose: [f64; 3], at: [f64; 2], angle: f64, range: f64) -> bool {
    scene
        .cast(to_world(pose, at), pose[2] + angle, range)
        .is_some()
}

/// A bump switch: some contact's bearing lies within its arc.
pub fn bump(contacts: &[(f64, [f64; 2])], angle: f64, width: f64) -> bool {
    contacts
        .iter()
        .any(|(bearing, _)| wrap(bearing - angle).abs() <= width / 2.0)
}

/// A photocell: the beacon's power, weighted by the cosine of its bearing off the cell's axis,
/// over the squared distance; nothing outside the field of view or behind an obstacle (toys lie
/// below the light and never shade it).
pub fn photocell(scene: &Scene, world: &World, pose: [f64; 3], angle: f64, width: f64) -> f64 {
    let Some(beacon) = &world.beacon else {
        return 0.0;
    };
    let (dx, dy) = (beacon.position[0] - pose[0], beacon.position[1] - pose[1]);
    let d = dx.hypot(dy).max(0.1);
    let bearing = dy.atan2(dx);
    let off = wrap(bearing - pose[2] - angle);
    if off.abs() > width / 2.0 {
        return 0.0;
    }
    if scene
        .cast_over_toys([pose[0], pose[1]], bearing, d - 0.05)
        .is_some_and(|h| h.distance < d - 0.05)
    {
        return 0.0;
    }
    beacon.power * off.cos() / (d * d)
}

/// A compass: the true heading, bent by any anomaly at the robot, plus noise.
pub fn compass(world: &World, pose: [f64; 3], noise_sigma: f64, rng: &mut ChaCha8Rng) -> f64 {
    wrap(pose[2] + world.compass_deviation([pose[0], pose[1]]) + noise(rng, noise_sigma))
}

/// Pitch and roll, rad, from the rocks under the robot's footprint.
pub fn tilt(world: &World, pose: [f64; 3], length: f64, width: f64) -> (f64, f64) {
    let reach = length.max(width) / 2.0;
    let (mut pitch, mut roll) = (0.0, 0.0);
    for r in &world.rocks {
        let (dx, dy) = (r.center[0] - pose[0], r.center[1] - pose[1]);
        let d = dx.hypot(dy);
        if d > reach + r.radius {
            continue;
        }
        let bearing = wrap(dy.atan2(dx) - pose[2]);
        // The nearer the rock to a wheel's track under the body, the more it lifts that side.
        let lift = r.height * (1.0 - (d / (reach + r.radius)).min(1.0)).max(0.2);
        pitch += (lift / length).atan() * bearing.cos();
        roll += (lift / width).atan() * bearing.sin();
    }
    (pitch, roll)
}

/// A random phantom count with the given mean (a Poisson draw by inversion).
pub fn poisson(rng: &mut ChaCha8Rng, mean: f64) -> usize {
    if mean <= 0.0 {
        return 0;
    }
    let limit = (-mean).exp();
    let (mut k, mut p) = (0usize, rng.random::<f64>());
    while p > limit && k < 1000 {
        k += 1;
        p *= rng.random::<f64>();
    }
    k
}
