//! Robot files: body, drive, sensors and the interface strings that bind them to ALFA channels
//! (docs/sim.md, "Robot files").

use crate::error::{from_toml, SimError};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// The robot's footprint, centred on its origin.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A disc of this radius.
    Circle(f64),
    /// A box: length (along x) and width.
    Box([f64; 2]),
}

impl Shape {
    /// Distance from the origin to the footprint's edge along a robot-frame direction.
    pub fn reach(&self, angle: f64) -> f64 {
        match *self {
            Shape::Circle(r) => r,
            Shape::Box([l, w]) => {
                let (c, s) = (angle.cos().abs(), angle.sin().abs());
                let along = if c > 1e-9 { l / 2.0 / c } else { f64::INFINITY };
                let across = if s > 1e-9 { w / 2.0 / s } else { f64::INFINITY };
                along.min(across)
            }
        }
    }
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Header {
    name: String,
    shape: Shape,
    #[serde(default = "default_mass")]
    mass: f64,
    #[serde(default = "default_control_rate")]
    control_rate: f64,
    #[serde(default = "default_physics_rate")]
    physics_rate: f64,
}

fn default_mass() -> f64 {
    20.0
}

fn default_control_rate() -> f64 {
    10.0
}

/// rapier steps per second when the robot file names none: Toto's sonar and bumper timing was
/// tuned at this rate.
fn default_physics_rate() -> f64 {
    60.0
}

/// The drive kinds of docs/sim.md.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DriveKind {
    /// Speed and turn rate; turns in place.
    Synchro,
    /// Left and right wheel speeds.
    Differential,
    /// Front-wheel steering: a speed (or two rear motors) and a steering angle or curvature.
    Steered,
}

/// The drive: how actuator channels move the body.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Its kind.
    pub kind: DriveKind,
    /// Interface of the speed command, m/s.
    pub speed: Option<String>,
    /// Interface of the turn-rate command, rad/s.
    pub turn_rate: Option<String>,
    /// Interface of the left wheel (or rear motor), m/s.
    pub left: Option<String>,
    /// Interface of the right wheel (or rear motor), m/s.
    pub right: Option<String>,
    /// Interface of the steering angle, rad.
    pub steer: Option<String>,
    /// Interface of the curvature, 1/m.
    pub curvature: Option<String>,
    /// Top speed, m/s.
    #[serde(default = "default_max_speed")]
    pub max_speed: f64,
    /// Top turn rate, rad/s.
    #[serde(default = "default_max_turn_rate")]
    pub max_turn_rate: f64,
    /// m/s^2, and rad/s^2 for turning.
    #[serde(default = "default_acceleration")]
    pub acceleration: f64,
    /// Wheel separation, m (differential).
    #[serde(default = "default_track")]
    pub track: f64,
    /// Axle separation, m (steered).
    #[serde(default = "default_wheelbase")]
    pub wheelbase: f64,
    /// Largest steering angle, degrees (steered).
    #[serde(default = "default_max_steer")]
    pub max_steer_deg: f64,
    /// Smallest turning radius, m (steered; overrides max_steer_deg when given).
    pub min_turn_radius: Option<f64>,
    /// Largest heading error per metre travelled, degrees (a misaligned wheel); the actual error
    /// varies with the heading, in a way each seed draws afresh.
    #[serde(default)]
    pub misalignment_deg_per_m: f64,
}

fn default_max_speed() -> f64 {
    0.5
}
fn default_max_turn_rate() -> f64 {
    1.0
}
fn default_acceleration() -> f64 {
    1.0
}
fn default_track() -> f64 {
    0.2
}
fn default_wheelbase() -> f64 {
    0.2
}
fn default_max_steer() -> f64 {
    35.0
}

macro_rules! defaults {
    ($($name:ident = $value:expr;)*) => {
        $(fn $name() -> f64 { $value })*
    };
}

defaults! {
    d_beam = 30.0; d_min_range = 0.3; d_max_range = 6.0; d_resolution = 0.15; d_accurate = 4.0;
    d_growth = 0.1; d_period = 2.0; d_bump_width = 60.0; d_ir_range = 0.2; d_cell_width = 90.0;
    d_compass_noise = 1.0; d_current_gain = 10.0; d_gyro_drift = 5.0; d_gyro_noise = 0.1;
    d_burn = 0.1; d_refuel = 0.5; d_stereo_min = 2.0; d_stereo_max = 20.0; d_stereo_noise = 0.05;
    d_myopia = 0.04; d_frame_cost = 20.0; d_scan_fov = 270.0; d_scan_range = 30.0; d_scan_noise = 0.01;
    d_phantoms = 2.0; d_photo_range = 10.0; d_orbit_period = 60.0; d_orbit_delay = 30.0;
    d_orbit_noise = 1.0;
}

fn d_stereo_fov() -> [f64; 2] {
    [30.0, 23.0]
}
fn d_pan() -> [f64; 2] {
    [-90.0, 90.0]
}
fn d_capacity() -> u32 {
    8
}
fn d_beams() -> u32 {
    541
}
fn d_columns() -> u32 {
    crate::vision::STEREO_COLUMNS as u32
}
fn d_rows() -> u32 {
    crate::vision::STEREO_ROWS as u32
}

/// One sensor and its model's parameters.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[allow(missing_docs)]
pub enum Sensor {
    /// A sonar of the ring.
    Sonar {
        interface: String,
        #[serde(default)]
        x: f64,
        #[serde(default)]
        y: f64,
        #[serde(default)]
        angle_deg: f64,
        #[serde(default = "d_beam")]
        beam_width_deg: f64,
        #[serde(default = "d_min_range")]
        min_range: f64,
        #[serde(default = "d_max_range")]
        max_range: f64,
        #[serde(default = "d_resolution")]
        resolution: f64,
        #[serde(default = "d_accurate")]
        accurate_range: f64,
        #[serde(default = "d_growth")]
        error_growth: f64,
        #[serde(default)]
        pair: u32,
        #[serde(default = "d_period")]
        period: f64,
    },
    /// A contact switch on an arc of the body.
    Bump {
        interface: String,
        #[serde(default)]
        angle_deg: f64,
        #[serde(default = "d_bump_width")]
        width_deg: f64,
    },
    /// A short infrared proximity detector.
    Infrared {
        interface: String,
        #[serde(default)]
        x: f64,
        #[serde(default)]
        y: f64,
        #[serde(default)]
        angle_deg: f64,
        #[serde(default = "d_ir_range")]
        range: f64,
    },
    /// A CdS cell seeing the beacon.
    Photocell {
        interface: String,
        #[serde(default)]
        angle_deg: f64,
        #[serde(default = "d_cell_width")]
        width_deg: f64,
        #[serde(default)]
        dead: bool,
    },
    /// A magnetic compass.
    Compass {
        interface: String,
        #[serde(default = "d_compass_noise")]
        noise_deg: f64,
    },
    /// Dead reckoning: x, y, heading.
    Odometry {
        interfaces: BTreeMap<String, String>,
        /// Where the heading comes from: the wheels' turn, or the robot's gyro.
        #[serde(default)]
        heading_from: HeadingSource,
    },
    /// Drive motor current.
    DriveCurrent {
        interface: String,
        #[serde(default = "d_current_gain")]
        gain: f64,
    },
    /// A wheel's speed.
    Tachometer { interface: String, wheel: String },
    /// A heading gyro.
    Gyro {
        interface: String,
        #[serde(default = "d_gyro_drift")]
        drift_deg_per_hour: f64,
        #[serde(default = "d_gyro_noise")]
        noise_deg: f64,
    },
    /// Body tilt.
    Inclinometer { interface: String, axis: String },
    /// Remaining fuel.
    Fuel {
        interface: String,
        #[serde(default = "d_burn")]
        burn_per_hour: f64,
        #[serde(default = "d_refuel")]
        refuel_per_minute: f64,
    },
    /// Rocks held.
    Storage {
        interface: String,
        #[serde(default = "d_capacity")]
        capacity: u32,
        /// BIT actuator: while on at a quarry, take one rock a second.
        #[serde(default)]
        collect: Option<String>,
        /// BIT actuator: while on at the home base, deliver every rock held.
        #[serde(default)]
        unload: Option<String>,
    },
    /// A toy held by the gripper.
    Grasp { interface: String },
    /// A toy between the gripper's jaws.
    BreakBeam { interface: String },
    /// The stereo cameras on the pan-tilt head.
    Stereo {
        #[serde(default)]
        pan: Option<String>,
        #[serde(default)]
        tilt: Option<String>,
        #[serde(default = "d_stereo_fov")]
        fov_deg: [f64; 2],
        #[serde(default = "d_pan")]
        pan_deg: [f64; 2],
        #[serde(default = "d_stereo_min")]
        min_range: f64,
        #[serde(default = "d_stereo_max")]
        max_range: f64,
        #[serde(default = "d_stereo_noise")]
        noise: f64,
        #[serde(default = "d_myopia")]
        myopia: f64,
        #[serde(default = "d_phantoms")]
        phantoms: f64,
        #[serde(default = "d_frame_cost")]
        frame_cost: f64,
        /// Rays across the field of view (a frame has at most columns x rows points).
        #[serde(default = "d_columns")]
        columns: u32,
        /// Points up each column that hits something.
        #[serde(default = "d_rows")]
        rows: u32,
        /// How far a martian may be for a photograph (`face.photograph()`) to show it, m.
        #[serde(default = "d_photo_range")]
        photo_range: f64,
    },
    /// The orbiter's report of the martians' positions (5.4.3): a feed, not a channel
    /// (`face.martians()`). Every `period` seconds the orbiter sees every martian, with
    /// `noise` (m, one standard deviation per coordinate); the report reaches the robot
    /// `delay` seconds later.
    Orbiter {
        #[serde(default = "d_orbit_period")]
        period: f64,
        #[serde(default = "d_orbit_delay")]
        delay: f64,
        #[serde(default = "d_orbit_noise")]
        noise: f64,
    },
    /// A 2-D range scanner.
    Scanner {
        #[serde(default)]
        x: f64,
        #[serde(default)]
        y: f64,
        #[serde(default = "d_scan_fov")]
        fov_deg: f64,
        #[serde(default = "d_beams")]
        beams: u32,
        #[serde(default = "d_scan_range")]
        max_range: f64,
        #[serde(default = "d_scan_noise")]
        noise: f64,
    },
}

impl Sensor {
    /// The interface strings this sensor supplies, with the part they name (`value`, or `x` ...).
    pub fn interfaces(&self) -> Vec<(String, String)> {
        use Sensor::*;
        match self {
            Sonar { interface, .. }
            | Bump { interface, .. }
            | Infrared { interface, .. }
            | Photocell { interface, .. }
            | Compass { interface, .. }
            | DriveCurrent { interface, .. }
            | Tachometer { interface, .. }
            | Gyro { interface, .. }
            | Inclinometer { interface, .. }
            | Fuel { interface, .. }
            | Storage { interface, .. }
            | Grasp { interface }
            | BreakBeam { interface } => vec![("value".into(), interface.clone())],
            Odometry { interfaces, .. } => interfaces
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
            Stereo { .. } | Scanner { .. } | Orbiter { .. } => vec![],
        }
    }
}

/// What dead reckoning turns its heading by.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum HeadingSource {
    /// The turn the drive was commanded: blind to a wheel that curls and to a body turned by a
    /// contact.
    #[default]
    Wheels,
    /// The robot's gyro, with its drift: Robbie's "inertial gyro fixes the heading" (5.3).
    Gyro,
}

/// Tooth's gripper: actuator interfaces for closing and raising it.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gripper {
    /// BIT: close the jaws.
    pub close: String,
    /// BIT: raise the gripper.
    pub raise: String,
    /// How far in front of the body's edge the jaws reach, m.
    #[serde(default = "default_reach")]
    pub reach: f64,
    /// The chance (0 to 1) that closing on a toy between the jaws does not hold it: the toy
    /// slips out, as when the tip of the gripper catches it (5.1.4).
    #[serde(default)]
    pub miss: f64,
}

fn default_reach() -> f64 {
    0.06
}

/// The smallest size of a robot's body, m.
const MIN_BODY: f64 = 1e-3;
/// The largest size of a robot's body, m.
const MAX_BODY: f64 = 100.0;
/// The heaviest robot, kg.
const MAX_MASS: f64 = 1e6;

/// A table with its keys' positions, read only to point an error at a field.
type RawTable = BTreeMap<Spanned<String>, toml::Value>;

/// The robot file's tables with their keys' positions.
#[derive(Deserialize, Default)]
struct RawRobot {
    #[serde(default)]
    robot: Option<RawTable>,
    #[serde(default)]
    drive: Option<RawTable>,
    #[serde(default)]
    sensor: Vec<Spanned<RawTable>>,
    #[serde(default)]
    gripper: Option<RawTable>,
}

fn key_in(table: Option<&RawTable>, name: &str) -> Option<usize> {
    table?
        .keys()
        .find(|k| k.get_ref() == name)
        .map(|k| k.span().start)
}

/// Serde reports an unknown field of a tagged sensor table at the whole table; find the key.
fn unknown_sensor_field(raw: &RawRobot, e: &toml::de::Error) -> Option<usize> {
    let message = e.message();
    let name = message
        .split('`')
        .nth(1)
        .filter(|_| message.starts_with("unknown field"))?;
    let at = e.span()?.start;
    raw.sensor
        .iter()
        .filter(|t| t.span().contains(&at))
        .find_map(|t| key_in(Some(t.get_ref()), name))
}

/// What a number of a robot file must be.
#[derive(Clone, Copy)]
enum Rule {
    /// Any finite number.
    Finite,
    /// Finite and at least 0.
    NonNegative,
    /// Finite and above 0.
    Positive,
    /// An angular width in degrees: above 0, at most 360.
    Width,
    /// A mounting offset in the robot frame: at most 100 m either way.
    Mount,
    /// A speed, rate or acceleration: above 0, at most 1000 (f32 physics overflows beyond).
    Rate,
}

impl Rule {
    fn holds(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Rule::Finite => true,
                Rule::NonNegative => v >= 0.0,
                Rule::Positive => v > 0.0,
                Rule::Width => v > 0.0 && v <= 360.0,
                Rule::Mount => v.abs() <= 100.0,
                Rule::Rate => v > 0.0 && v <= 1000.0,
            }
    }

    fn expected(self) -> &'static str {
        match self {
            Rule::Finite => "a finite number",
            Rule::NonNegative => "a finite number of at least 0",
            Rule::Positive => "a positive finite number",
            Rule::Width => "a width in degrees above 0 and at most 360",
            Rule::Mount => "a finite offset of at most 100 m",
            Rule::Rate => "a positive number of at most 1000",
        }
    }
}

impl Sensor {
    /// Every number of the sensor with its field name and what it must be.
    fn numbers(&self) -> Vec<(&'static str, f64, Rule)> {
        use Rule::*;
        use Sensor::*;
        match *self {
            Sonar {
                x,
                y,
                angle_deg,
                beam_width_deg,
                min_range,
                max_range,
                resolution,
                accurate_range,
                error_growth,
                period,
                ..
            } => vec![
                ("x", x, Mount),
                ("y", y, Mount),
                ("angle_deg", angle_deg, Finite),
                ("beam_width_deg", beam_width_deg, Width),
                ("min_range", min_range, NonNegative),
                ("max_range", max_range, Positive),
                ("resolution", resolution, Positive),
                ("accurate_range", accurate_range, Positive),
                ("error_growth", error_growth, NonNegative),
                ("period", period, Positive),
            ],
            Bump {
                angle_deg,
                width_deg,
                ..
            }
            | Photocell {
                angle_deg,
                width_deg,
                ..
            } => vec![
                ("angle_deg", angle_deg, Finite),
                ("width_deg", width_deg, Width),
            ],
            Infrared {
                x,
                y,
                angle_deg,
                range,
                ..
            } => vec![
                ("x", x, Mount),
                ("y", y, Mount),
                ("angle_deg", angle_deg, Finite),
                ("range", range, Positive),
            ],
            Compass { noise_deg, .. } => vec![("noise_deg", noise_deg, NonNegative)],
            DriveCurrent { gain, .. } => vec![("gain", gain, Positive)],
            Gyro {
                drift_deg_per_hour,
                noise_deg,
                ..
            } => vec![
                ("drift_deg_per_hour", drift_deg_per_hour, Finite),
                ("noise_deg", noise_deg, NonNegative),
            ],
            Fuel {
                burn_per_hour,
                refuel_per_minute,
                ..
            } => vec![
                ("burn_per_hour", burn_per_hour, NonNegative),
                ("refuel_per_minute", refuel_per_minute, Positive),
            ],
            Stereo {
                fov_deg,
                pan_deg,
                min_range,
                max_range,
                noise,
                myopia,
                phantoms,
                frame_cost,
                photo_range,
                ..
            } => vec![
                ("fov_deg", fov_deg[0], Width),
                ("fov_deg", fov_deg[1], Width),
                ("pan_deg", pan_deg[0], Finite),
                ("pan_deg", pan_deg[1], Finite),
                ("min_range", min_range, NonNegative),
                ("max_range", max_range, Positive),
                ("noise", noise, NonNegative),
                ("myopia", myopia, NonNegative),
                ("phantoms", phantoms, NonNegative),
                ("frame_cost", frame_cost, Positive),
                ("photo_range", photo_range, Positive),
            ],
            Orbiter {
                period,
                delay,
                noise,
            } => vec![
                ("period", period, Positive),
                ("delay", delay, NonNegative),
                ("noise", noise, NonNegative),
            ],
            Scanner {
                x,
                y,
                fov_deg,
                max_range,
                noise,
                ..
            } => vec![
                ("x", x, Mount),
                ("y", y, Mount),
                ("fov_deg", fov_deg, Width),
                ("max_range", max_range, Positive),
                ("noise", noise, NonNegative),
            ],
            Odometry { .. }
            | Tachometer { .. }
            | Inclinometer { .. }
            | Storage { .. }
            | Grasp { .. }
            | BreakBeam { .. } => vec![],
        }
    }

    /// The sensor's (min_range, max_range), for the kinds that have both.
    fn range(&self) -> Option<(f64, f64)> {
        match *self {
            Sensor::Sonar {
                min_range,
                max_range,
                ..
            }
            | Sensor::Stereo {
                min_range,
                max_range,
                ..
            } => Some((min_range, max_range)),
            _ => None,
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    robot: Header,
    drive: Spanned<Drive>,
    #[serde(default)]
    sensor: Vec<Spanned<Sensor>>,
    #[serde(default)]
    gripper: Option<Spanned<Gripper>>,
}

/// A robot description.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Its name.
    pub name: String,
    /// Its footprint.
    pub shape: Shape,
    /// kg.
    pub mass: f64,
    /// ALFA cycles per second.
    pub control_rate: f64,
    /// rapier steps per second (a run's `physics_rate` option overrides it).
    pub physics_rate: f64,
    /// The drive.
    pub drive: Drive,
    /// The sensors.
    pub sensors: Vec<Sensor>,
    /// The gripper, if it has one.
    pub gripper: Option<Gripper>,
}

impl Robot {
    /// Parses a robot file's text; `filename` is shown in errors.
    pub fn parse(text: &str, filename: &str) -> Result<Robot, SimError> {
        // The same text read loosely, only to find the line of a field an error is about.
        let raw: RawRobot = toml::from_str(text).unwrap_or_default();
        let file: RobotFile = toml::from_str(text).map_err(|e| {
            let mut err = from_toml("robot", filename, text, &e);
            if let Some(key_at) = unknown_sensor_field(&raw, &e) {
                err = SimError::at("robot", filename, text, key_at, e.message().trim());
            }
            err
        })?;
        let err = |offset: usize, msg: String| SimError::at("robot", filename, text, offset, msg);
        let r = &file.robot;
        let header = raw.robot.as_ref();
        let header_at = |key: &str| key_in(header, key).unwrap_or(0);
        // Physics runs in f32: a body below a millimetre or beyond a hectometre, or a mass past
        // a kilotonne, gives rapier a degenerate or overflowing shape.
        let size_ok = |v: f64| (MIN_BODY..=MAX_BODY).contains(&v);
        let shape_ok = match r.shape {
            Shape::Circle(radius) => size_ok(radius),
            Shape::Box([l, w]) => size_ok(l) && size_ok(w),
        };
        if !shape_ok {
            return Err(err(
                header_at("shape"),
                format!(
                    "the robot's shape must have sizes from {MIN_BODY} to {MAX_BODY} m, found {:?}",
                    r.shape
                ),
            ));
        }
        if !(Rule::Positive.holds(r.mass) && r.mass <= MAX_MASS) {
            return Err(err(
                header_at("mass"),
                format!(
                    "the robot's mass must be a positive number of kg up to {MAX_MASS}, found {}",
                    r.mass
                ),
            ));
        }
        if !(r.control_rate > 0.0 && r.control_rate <= 1000.0) {
            return Err(err(
                header_at("control_rate"),
                format!(
                    "the robot's control_rate must lie in (0, 1000] cycles per second, found {}",
                    r.control_rate
                ),
            ));
        }
        if !(r.physics_rate > 0.0 && r.physics_rate <= 10_000.0) {
            return Err(err(
                header_at("physics_rate"),
                format!(
                    "the robot's physics_rate must lie in (0, 10000] steps per second, found {}",
                    r.physics_rate
                ),
            ));
        }
        let d = file.drive.get_ref();
        let at = file.drive.span().start;
        let drive_at = |key: &str| key_in(raw.drive.as_ref(), key).unwrap_or(at);
        let needs = |have: bool, what: &str| -> Result<(), SimError> {
            if have {
                Ok(())
            } else {
                Err(err(
                    at,
                    format!("a {:?} drive needs {what}", d.kind).to_lowercase(),
                ))
            }
        };
        match d.kind {
            DriveKind::Synchro => needs(
                d.speed.is_some() && d.turn_rate.is_some(),
                "the interfaces `speed` and `turn_rate`",
            )?,
            DriveKind::Differential => needs(
                d.left.is_some() && d.right.is_some(),
                "the interfaces `left` and `right`",
            )?,
            DriveKind::Steered => needs(
                (d.speed.is_some() || (d.left.is_some() && d.right.is_some()))
                    && (d.steer.is_some() || d.curvature.is_some()),
                "`speed` (or `left` and `right`) and `steer` (or `curvature`)",
            )?,
        }
        let mut drive_numbers = vec![
            ("max_speed", d.max_speed, Rule::Rate, "m/s"),
            ("max_turn_rate", d.max_turn_rate, Rule::Rate, "rad/s"),
            ("acceleration", d.acceleration, Rule::Rate, "m/s^2"),
            ("track", d.track, Rule::Rate, "m"),
            ("wheelbase", d.wheelbase, Rule::Rate, "m"),
            (
                "misalignment_deg_per_m",
                d.misalignment_deg_per_m,
                Rule::NonNegative,
                "degrees per m",
            ),
        ];
        if let Some(radius) = d.min_turn_radius {
            drive_numbers.push(("min_turn_radius", radius, Rule::Positive, "m"));
        }
        for (field, value, rule, unit) in drive_numbers {
            if !rule.holds(value) {
                return Err(err(
                    drive_at(field),
                    format!(
                        "the drive's {field} must be {} ({unit}), found {value}",
                        rule.expected()
                    ),
                ));
            }
        }
        if !(d.max_steer_deg > 0.0 && d.max_steer_deg < 90.0) {
            return Err(err(
                drive_at("max_steer_deg"),
                format!(
                    "the drive's max_steer_deg must lie in (0, 90) degrees, found {}",
                    d.max_steer_deg
                ),
            ));
        }
        if let Some(g) = &file.gripper {
            if !Rule::Positive.holds(g.get_ref().reach) {
                return Err(err(
                    key_in(raw.gripper.as_ref(), "reach").unwrap_or(g.span().start),
                    format!(
                        "the gripper's reach must be a positive finite number of m, found {}",
                        g.get_ref().reach
                    ),
                ));
            }
            let miss = g.get_ref().miss;
            if !(0.0..=1.0).contains(&miss) {
                return Err(err(
                    key_in(raw.gripper.as_ref(), "miss").unwrap_or(g.span().start),
                    format!("the gripper's miss must be a chance from 0 to 1, found {miss}"),
                ));
            }
        }
        for (index, s) in file.sensor.iter().enumerate() {
            let table = raw.sensor.get(index).map(Spanned::get_ref);
            let field_at = |key: &str| key_in(table, key).unwrap_or(s.span().start);
            let sensor = s.get_ref();
            for (field, value, rule) in sensor.numbers() {
                if !rule.holds(value) {
                    return Err(err(
                        field_at(field),
                        format!(
                            "a sensor's {field} must be {}, found {value}",
                            rule.expected()
                        ),
                    ));
                }
            }
            if let Some((lo, hi)) = sensor.range() {
                if lo >= hi {
                    return Err(err(
                        field_at("min_range"),
                        format!(
                            "a sensor's min_range ({lo} m) must be below its max_range ({hi} m)"
                        ),
                    ));
                }
            }
            if let Sensor::Stereo { pan_deg, .. } = sensor {
                if pan_deg[0] > pan_deg[1] {
                    return Err(err(
                        field_at("pan_deg"),
                        format!("a stereo head's pan_deg is [lowest, highest], found {pan_deg:?}"),
                    ));
                }
            }
            if let Sensor::Storage { capacity: 0, .. } = sensor {
                return Err(err(
                    field_at("capacity"),
                    "a storage's capacity must be at least 1 rock".into(),
                ));
            }
            if let Sensor::Sonar { pair, .. } = sensor {
                if *pair > 5 {
                    return Err(err(
                        field_at("pair"),
                        format!("a sonar's pair is 0 to 5, found {pair}"),
                    ));
                }
            }
        }
        let mut seen = std::collections::HashSet::new();
        for s in &file.sensor {
            for (_, iface) in s.get_ref().interfaces() {
                if !seen.insert(iface.clone()) {
                    return Err(err(
                        s.span().start,
                        format!("interface \"{iface}\" is used twice; every sensor needs its own"),
                    ));
                }
            }
            match s.get_ref() {
                Sensor::Tachometer { wheel, .. } if wheel != "left" && wheel != "right" => {
                    return Err(err(
                        s.span().start,
                        format!("a tachometer's wheel is \"left\" or \"right\", found \"{wheel}\""),
                    ));
                }
                Sensor::Inclinometer { axis, .. } if axis != "pitch" && axis != "roll" => {
                    return Err(err(
                        s.span().start,
                        format!(
                            "an inclinometer's axis is \"pitch\" or \"roll\", found \"{axis}\""
                        ),
                    ));
                }
                Sensor::Odometry { interfaces, .. }
                    if interfaces
                        .keys()
                        .any(|k| !["x", "y", "heading"].contains(&k.as_str())) =>
                {
                    return Err(err(
                        s.span().start,
                        "odometry's interfaces are x, y and heading".into(),
                    ));
                }
                Sensor::Odometry {
                    heading_from: HeadingSource::Gyro,
                    ..
                } if !file
                    .sensor
                    .iter()
                    .any(|g| matches!(g.get_ref(), Sensor::Gyro { .. })) =>
                {
                    return Err(err(
                        s.span().start,
                        "odometry's heading_from = \"gyro\" needs a gyro sensor on the robot"
                            .into(),
                    ));
                }
                Sensor::Stereo { columns, rows, .. }
                    if !(1..=10_000).contains(columns) || !(1..=100).contains(rows) =>
                {
                    return Err(err(
                        s.span().start,
                        "a stereo head has 1 to 10000 columns and 1 to 100 rows".into(),
                    ));
                }
                Sensor::Scanner { beams, .. } if *beams < 2 || *beams > 100_000 => {
                    return Err(err(
                        s.span().start,
                        "a scanner has 2 to 100000 beams".into(),
                    ));
                }
                _ => {}
            }
        }
        Ok(Robot {
            name: r.name.clone(),
            shape: r.shape,
            mass: r.mass,
            control_rate: r.control_rate,
            physics_rate: r.physics_rate,
            drive: file.drive.into_inner(),
            sensors: file.sensor.into_iter().map(Spanned::into_inner).collect(),
            gripper: file.gripper.map(Spanned::into_inner),
        })
    }

    /// Every actuator interface the robot reads.
    pub fn actuator_interfaces(&self) -> Vec<String> {
        let d = &self.drive;
        let mut out: Vec<String> = [
            &d.speed,
            &d.turn_rate,
            &d.left,
            &d.right,
            &d.steer,
            &d.curvature,
        ]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
        for s in &self.sensors {
            match s {
                Sensor::Stereo { pan, tilt, .. } => {
                    out.extend(pan.iter().cloned());
                    out.extend(tilt.iter().cloned());
                }
                Sensor::Storage {
                    collect, unload, ..
                } => {
                    out.extend(collect.iter().cloned());
                    out.extend(unload.iter().cloned());
                }
                _ => {}
            }
        }
        if let Some(g) = &self.gripper {
            out.push(g.close.clone());
            out.push(g.raise.clone());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOTO: &str = r#"
[robot]
name = "toto"
shape = { circle = 0.15 }
[drive]
kind = "synchro"
speed = "_speed"
turn_rate = "_turn"
[[sensor]]
kind = "sonar"
interface = "_sonar_0"
[[sensor]]
kind = "odometry"
interfaces = { x = "_x", y = "_y", heading = "_h" }
"#;

    #[test]
    fn parses_a_robot() {
        let r = Robot::parse(TOTO, "toto.toml").unwrap();
        assert_eq!(r.sensors.len(), 2);
        assert!(
            matches!(r.sensors[0], Sensor::Sonar { beam_width_deg, .. } if beam_width_deg == 30.0)
        );
        assert_eq!(r.actuator_interfaces(), vec!["_speed", "_turn"]);
    }

    #[test]
    fn unknown_sensor_fields_are_errors_with_lines() {
        let bad = TOTO.replace(
            "interface = \"_sonar_0\"",
            "interface = \"_sonar_0\"\nbeam = 3",
        );
        match Robot::parse(&bad, "toto.toml").unwrap_err() {
            SimError::File { line, message, .. } => {
                assert!(message.contains("beam"), "{message}");
                assert!((9..=13).contains(&line), "{line}");
            }
            e => panic!("{e:?}"),
        }
        let bad = TOTO.replace("kind = \"sonar\"", "kind = \"radar\"");
        assert!(Robot::parse(&bad, "toto.toml")
            .unwrap_err()
            .to_string()
            .contains("radar"));
    }
    #[test]
    fn range_errors_name_the_field_line() {
        let cases: &[(&str, &str, usize, &str)] = &[
            (
                "interface = \"_sonar_0\"",
                "interface = \"_sonar_0\"\nmin_range = 7.0",
                12,
                "below its max_range",
            ),
            (
                "interface = \"_sonar_0\"",
                "interface = \"_sonar_0\"\nperiod = 0.0",
                12,
                "period",
            ),
            (
                "interface = \"_sonar_0\"",
                "interface = \"_sonar_0\"\nmax_range = nan",
                12,
                "max_range",
            ),
            (
                "interface = \"_sonar_0\"",
                "interface = \"_sonar_0\"\npair = 9",
                12,
                "pair",
            ),
            (
                "shape = { circle = 0.15 }",
                "shape = { circle = 0.15 }\nmass = -1.0",
                5,
                "mass",
            ),
            (
                "shape = { circle = 0.15 }",
                "shape = { circle = 0.15 }\ncontrol_rate = 0.0",
                5,
                "control_rate",
            ),
            (
                "shape = { circle = 0.15 }",
                "shape = { circle = 0.15 }\nphysics_rate = 0.0",
                5,
                "physics_rate",
            ),
            (
                "turn_rate = \"_turn\"",
                "turn_rate = \"_turn\"\nmax_speed = inf",
                9,
                "max_speed",
            ),
        ];
        for (from, to, line, needle) in cases {
            let bad = TOTO.replace(from, to);
            match Robot::parse(&bad, "toto.toml").unwrap_err() {
                SimError::File {
                    line: found,
                    message,
                    ..
                } => {
                    assert_eq!(found, *line, "{to}: {message}");
                    assert!(message.contains(needle), "{to}: {message}");
                }
                e => panic!("{e:?}"),
            }
        }
    }
}
