//! The loop: physics, sensors and the ALFA control cycle advance together on one simulated clock,
//! each at its own rate. Nothing leaves Rust between two calls of [`Simulation::advance`].

use crate::drive::{wheel_speeds, Commands, DriveState};
use crate::error::SimError;
use crate::physics::Scene;
use crate::robot::{HeadingSource, Robot, Sensor, Shape};
use crate::sensors::{self, noise, wrap, Sonar};
use crate::vision::{self, Scanner, Stereo};
use crate::world::World;
use alfa::ast::Type;
use alfa::runtime::Runtime;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How a run is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Seeds every random choice: sensor noise, quarries, martians.
    pub seed: u64,
    /// The robot's start: x, y, heading (rad).
    pub start: [f64; 3],
    /// Physics steps per simulated second; `None` takes the robot file's `physics_rate`.
    pub physics_rate: Option<f64>,
    /// Seconds between two poses of the log.
    pub log_period: f64,
    /// Whether to time each layer of the step loop (see [`Profile`]); off, a step reads no clock.
    pub profile: bool,
    /// Whether rapier is stepped even when nothing can move (the baseline a benchmark measures
    /// the resting robot's saving against); off, such steps are skipped ([`Scene::step`]).
    pub step_at_rest: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            seed: 0,
            start: [0.0, 0.0, 0.0],
            physics_rate: None,
            log_period: 0.1,
            profile: false,
            step_at_rest: false,
        }
    }
}

/// Something that happened, for the transcript and the metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Simulated time.
    pub time: f64,
    /// What: `contact`, `toy_grasped`, `toy_missed`, `toy_released`, `toy_delivered`,
    /// `rock_produced`, `rock_taken`, `rocks_delivered`, `fuel_out`, `photograph` (a martian's
    /// name).
    pub kind: &'static str,
    /// Which thing, if any (a quarry's name, a toy's index, a colour).
    pub detail: String,
    /// Where.
    pub position: [f64; 2],
}

/// The kind of value a sensor part supplies, to check it against the channel it binds to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Bit,
    Analog,
    Digital,
}

enum Model {
    Sonar {
        sonar: Sonar,
        period: f64,
        next: f64,
    },
    /// A contact switch latches a touch that begins between two readings, so a graze shorter
    /// than the control period is still felt (the switch closed; the program was not looking).
    Bump {
        angle: f64,
        width: f64,
        /// In contact at the last physics step (contacts change only when rapier steps, so
        /// this is what the bumper touches when it is read).
        touching: bool,
        /// A touch began since the last reading.
        begun: bool,
    },
    Infrared {
        at: [f64; 2],
        angle: f64,
        range: f64,
    },
    Photocell {
        angle: f64,
        width: f64,
        dead: bool,
    },
    Compass {
        noise: f64,
    },
    Odometry,
    DriveCurrent {
        gain: f64,
    },
    Tachometer {
        left: bool,
    },
    Gyro {
        drift: f64,
        noise: f64,
    },
    Inclinometer {
        pitch: bool,
    },
    Fuel {
        burn: f64,
        refuel: f64,
    },
    Storage {
        capacity: u32,
    },
    Grasp,
    BreakBeam,
}

/// One value a sensor supplies, and the channel it feeds.
struct Part {
    interface: String,
    model: usize,
    /// Which of a model's values (odometry: 0 x, 1 y, 2 heading).
    index: usize,
    kind: Kind,
    value: f64,
    channel: Option<usize>,
}

#[derive(Default)]
struct Actuators {
    speed: Option<usize>,
    turn_rate: Option<usize>,
    left: Option<usize>,
    right: Option<usize>,
    steer: Option<usize>,
    curvature: Option<usize>,
    pan: Option<usize>,
    tilt: Option<usize>,
    close: Option<usize>,
    raise: Option<usize>,
    collect: Option<usize>,
    unload: Option<usize>,
}

#[derive(Default, Clone, Copy)]
struct Gripper {
    closed: bool,
    raised: bool,
    held: Option<usize>,
}

/// Wall time a profiled run spent in each layer of its step loop, so that the layers' shares of
/// one run (one path) add up to the whole.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Profile {
    /// Physics steps taken while profiling.
    pub steps: u64,
    /// ALFA control cycles run while profiling.
    pub control_cycles: u64,
    /// Firing the sonars and sampling every other sensor.
    pub sensors: Duration,
    /// The control cycle: feeding the program, stepping it, reading and applying its outputs.
    pub control: Duration,
    /// rapier's step.
    pub physics: Duration,
    /// Everything else in a step: the drive, the world's events, odometry, fuel, the log.
    pub rest: Duration,
}

impl Profile {
    /// The wall time of every profiled step.
    pub fn total(&self) -> Duration {
        self.sensors + self.control + self.physics + self.rest
    }
}

/// A stopwatch that reads the clock only when profiling is on, and otherwise returns zero.
struct Lap(Option<Instant>);

impl Lap {
    fn start(on: bool) -> Lap {
        Lap(on.then(Instant::now))
    }

    /// The time since the last lap (or the start).
    fn take(&mut self) -> Duration {
        match &mut self.0 {
            Some(at) => {
                let now = Instant::now();
                let spent = now - *at;
                *at = now;
                spent
            }
            None => Duration::ZERO,
        }
    }
}

/// A running simulation: the ground truth, the robot, and its control program.
pub struct Simulation {
    world: World,
    robot: Robot,
    scene: Scene,
    rng: ChaCha8Rng,
    options: Options,
    steps: u64,
    dt: f64,
    control_period: f64,
    next_control: f64,
    runtime: Option<Runtime>,
    models: Vec<Model>,
    parts: Vec<Part>,
    actuators: Actuators,
    commands: Commands,
    drive: DriveState,
    odometry: [f64; 3],
    /// The gyro's drift (rad/s) when the odometry's heading integrates the gyro, not the wheels.
    odometry_gyro: Option<f64>,
    gyro_sign: f64,
    curl_bias: f64,
    curl_phase: f64,
    fuel: f64,
    /// Burn and refuel rates per second, when the robot has a fuel gauge (read every step).
    fuel_rates: Option<(f64, f64)>,
    storage: u32,
    /// Rocks the store holds at most, when the robot has one.
    storage_capacity: Option<u32>,
    collect_credit: f64,
    quarry_rocks: Vec<u32>,
    quarry_next: Vec<f64>,
    martian_next: Vec<f64>,
    /// The next of the world's door events to apply.
    next_door_event: usize,
    gripper: Gripper,
    delivered: Vec<bool>,
    pan: f64,
    tilt: f64,
    poses: Vec<[f64; 4]>,
    contacts: Vec<[f64; 3]>,
    events: Vec<Event>,
    next_log: f64,
    /// Where the robot touched something at the last step, while it does.
    touch: Option<[f64; 2]>,
    fuel_out: bool,
    stereo: Option<(Stereo, [f64; 2], f64)>,
    /// How far a photograph reaches, m (the stereo head's `photo_range`).
    photo_range: f64,
    scanner: Option<Scanner>,
    orbiter: Option<Orbiter>,
    /// The layers' wall time, when the run is profiled.
    profile: Option<Profile>,
}

/// The orbiter's feed (5.4.3): what it saw, when, and what has reached the robot. It draws its
/// noise from its own generator, so declaring it leaves every other sensor's noise as it was.
struct Orbiter {
    period: f64,
    delay: f64,
    noise: f64,
    next: f64,
    rng: ChaCha8Rng,
    /// Reports seen and still on their way: the time seen, every martian's position.
    pending: VecDeque<(f64, Vec<[f64; 2]>)>,
    /// The latest report that has arrived.
    delivered: Option<(f64, Vec<[f64; 2]>)>,
}

/// One martian as the orbiter's latest report gives it: its name (`martian-N` when the world
/// names none), where it was seen, and when.
#[derive(Clone, Debug, PartialEq)]
pub struct MartianReport {
    /// The martian's name.
    pub name: String,
    /// Where the orbiter saw it (with the feed's noise).
    pub position: [f64; 2],
    /// When the orbiter saw it, s.
    pub seen: f64,
}

fn exp_sample(rng: &mut ChaCha8Rng, mean: f64) -> f64 {
    Exp::new(1.0 / mean.max(1e-9)).map_or(mean, |e| e.sample(rng))
}

/// The gyro's drift (rad/s) when the robot's odometry takes its heading from the gyro.
fn gyro_heading(robot: &Robot) -> Option<f64> {
    let from_gyro = robot.sensors.iter().any(|s| {
        matches!(
            s,
            Sensor::Odometry {
                heading_from: HeadingSource::Gyro,
                ..
            }
        )
    });
    let drift = robot.sensors.iter().find_map(|s| match s {
        Sensor::Gyro {
            drift_deg_per_hour, ..
        } => Some(drift_deg_per_hour.to_radians() / 3600.0),
        _ => None,
    });
    drift.filter(|_| from_gyro)
}

impl Simulation {
    /// Builds a run of `robot` in `world`, controlled by `runtime` (or by nothing: every command 0).
    pub fn new(
        world: World,
        robot: Robot,
        runtime: Option<Runtime>,
        options: Options,
    ) -> Result<Simulation, SimError> {
        let physics_rate = options.physics_rate.unwrap_or(robot.physics_rate);
        let valid = physics_rate > 0.0
            && physics_rate <= 10_000.0
            && options.log_period > 0.0
            && options.log_period.is_finite();
        if !valid {
            return Err(SimError::Binding {
                message: "physics_rate must lie in (0, 10000] steps per second and log_period be positive".into(),
            });
        }
        world
            .check_start(options.start)
            .map_err(|message| SimError::Binding { message })?;
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        let mut scene = Scene::new(&world, &robot, options.start)
            .map_err(|message| SimError::Binding { message })?;
        scene.step_at_rest = options.step_at_rest;
        let mut models = Vec::new();
        let mut parts = Vec::new();
        let mut stereo = None;
        let mut photo_range = 0.0;
        let mut scanner = None;
        let mut orbiter = None;
        for s in &robot.sensors {
            let model = match s {
                Sensor::Sonar {
                    x,
                    y,
                    angle_deg,
                    beam_width_deg,
                    min_range,
                    max_range,
                    resolution,
                    accurate_range,
                    error_growth,
                    pair,
                    period,
                    ..
                } => Model::Sonar {
                    sonar: Sonar {
                        at: [*x, *y],
                        angle: angle_deg.to_radians(),
                        beam: beam_width_deg.to_radians(),
                        min_range: *min_range,
                        max_range: *max_range,
                        resolution: *resolution,
                        accurate_range: *accurate_range,
                        error_growth: *error_growth,
                    },
                    period: *period,
                    next: *pair as f64 * period / 6.0,
                },
                Sensor::Bump {
                    angle_deg,
                    width_deg,
                    ..
                } => Model::Bump {
                    angle: angle_deg.to_radians(),
                    width: width_deg.to_radians(),
                    touching: false,
                    begun: false,
                },
                Sensor::Infrared {
                    x,
                    y,
                    angle_deg,
                    range,
                    ..
                } => Model::Infrared {
                    at: [*x, *y],
                    angle: angle_deg.to_radians(),
                    range: *range,
                },
                Sensor::Photocell {
                    angle_deg,
                    width_deg,
                    dead,
                    ..
                } => Model::Photocell {
                    angle: angle_deg.to_radians(),
                    width: width_deg.to_radians(),
                    dead: *dead,
                },
                Sensor::Compass { noise_deg, .. } => Model::Compass {
                    noise: noise_deg.to_radians(),
                },
                Sensor::Odometry { .. } => Model::Odometry,
                Sensor::DriveCurrent { gain, .. } => Model::DriveCurrent { gain: *gain },
                Sensor::Tachometer { wheel, .. } => Model::Tachometer {
                    left: wheel == "left",
                },
                Sensor::Gyro {
                    drift_deg_per_hour,
                    noise_deg,
                    ..
                } => Model::Gyro {
                    drift: drift_deg_per_hour.to_radians() / 3600.0,
                    noise: noise_deg.to_radians(),
                },
                Sensor::Inclinometer { axis, .. } => Model::Inclinometer {
                    pitch: axis == "pitch",
                },
                Sensor::Fuel {
                    burn_per_hour,
                    refuel_per_minute,
                    ..
                } => Model::Fuel {
                    burn: burn_per_hour / 3600.0,
                    refuel: refuel_per_minute / 60.0,
                },
                Sensor::Storage { capacity, .. } => Model::Storage {
                    capacity: *capacity,
                },
                Sensor::Grasp { .. } => Model::Grasp,
                Sensor::BreakBeam { .. } => Model::BreakBeam,
                Sensor::Stereo {
                    fov_deg,
                    pan_deg,
                    min_range,
                    max_range,
                    noise,
                    myopia,
                    phantoms,
                    frame_cost,
                    photo_range: reach,
                    columns,
                    rows,
                    ..
                } => {
                    photo_range = *reach;
                    stereo = Some((
                        Stereo {
                            fov: [fov_deg[0].to_radians(), fov_deg[1].to_radians()],
                            min_range: *min_range,
                            max_range: *max_range,
                            noise: *noise,
                            myopia: *myopia,
                            phantoms: *phantoms,
                            columns: *columns as usize,
                            rows: *rows as usize,
                        },
                        [pan_deg[0].to_radians(), pan_deg[1].to_radians()],
                        *frame_cost,
                    ));
                    continue;
                }
                Sensor::Orbiter {
                    period,
                    delay,
                    noise,
                } => {
                    orbiter = Some(Orbiter {
                        period: *period,
                        delay: *delay,
                        noise: *noise,
                        next: 0.0,
                        rng: ChaCha8Rng::seed_from_u64(options.seed ^ 0x6f72_6269_7465_7221),
                        pending: VecDeque::new(),
                        delivered: None,
                    });
                    continue;
                }
                Sensor::Scanner {
                    x,
                    y,
                    fov_deg,
                    beams,
                    max_range,
                    noise,
                } => {
                    scanner = Some(Scanner {
                        at: [*x, *y],
                        fov: fov_deg.to_radians(),
                        beams: *beams as usize,
                        max_range: *max_range,
                        noise: *noise,
                    });
                    continue;
                }
            };
            let kind = match model {
                Model::Bump { .. } | Model::Infrared { .. } | Model::Grasp | Model::BreakBeam => {
                    Kind::Bit
                }
                Model::Storage { .. } => Kind::Digital,
                _ => Kind::Analog,
            };
            let idx = models.len();
            models.push(model);
            for (name, iface) in s.interfaces() {
                let index = match name.as_str() {
                    "y" => 1,
                    "heading" => 2,
                    _ => 0,
                };
                let value = match models[idx] {
                    Model::Sonar { ref sonar, .. } => sonar.max_range,
                    Model::Odometry => options.start[index],
                    Model::Fuel { .. } => 1.0,
                    _ => 0.0,
                };
                parts.push(Part {
                    interface: iface,
                    model: idx,
                    index,
                    kind,
                    value,
                    channel: None,
                });
            }
        }
        let fuel_rates = models.iter().find_map(|m| match m {
            Model::Fuel { burn, refuel } => Some((*burn, *refuel)),
            _ => None,
        });
        let storage_capacity = models.iter().find_map(|m| match m {
            Model::Storage { capacity } => Some(*capacity),
            _ => None,
        });
        let mut sim = Simulation {
            gyro_sign: if rng.random::<bool>() { 1.0 } else { -1.0 },
            curl_bias: rng.random::<f64>() - 0.5,
            curl_phase: rng.random::<f64>() * std::f64::consts::TAU,
            quarry_next: world
                .quarries
                .iter()
                .map(|q| exp_sample(&mut rng, q.mean_interval))
                .collect(),
            next_door_event: 0,
            martian_next: world
                .martians
                .iter()
                .map(|m| exp_sample(&mut rng, m.turn_interval))
                .collect(),
            quarry_rocks: world.quarries.iter().map(|q| q.initial).collect(),
            delivered: vec![false; world.toys.len()],
            odometry: options.start,
            odometry_gyro: gyro_heading(&robot),
            dt: 1.0 / physics_rate,
            profile: options.profile.then(Profile::default),
            control_period: 1.0 / robot.control_rate,
            next_control: 0.0,
            next_log: 0.0,
            world,
            robot,
            scene,
            rng,
            steps: 0,
            runtime: None,
            models,
            parts,
            actuators: Actuators::default(),
            commands: Commands::default(),
            drive: DriveState::default(),
            fuel: 1.0,
            fuel_rates,
            storage: 0,
            storage_capacity,
            collect_credit: 0.0,
            gripper: Gripper::default(),
            pan: 0.0,
            tilt: 0.0,
            poses: Vec::new(),
            contacts: Vec::new(),
            events: Vec::new(),
            touch: None,
            fuel_out: false,
            stereo,
            photo_range,
            scanner,
            orbiter,
            options,
        };
        if let Some(rt) = runtime {
            sim.bind(rt)?;
        }
        sim.log_pose();
        Ok(sim)
    }

    /// Connects the program's channels to the robot's interfaces, checking that they fit.
    fn bind(&mut self, rt: Runtime) -> Result<(), SimError> {
        let channels = &rt.program().channels;
        let available: Vec<String> = self.parts.iter().map(|p| p.interface.clone()).collect();
        for c in channels.iter().filter(|c| c.kind == "sensor") {
            let iface = c.interface.as_deref().unwrap_or("");
            let Some(part) = self.parts.iter_mut().find(|p| p.interface == iface) else {
                return Err(SimError::Binding {
                    message: format!(
                        "the program's sensor channel `{}` reads interface \"{iface}\", which robot `{}` does not have; its sensor interfaces are {}",
                        c.name,
                        self.robot.name,
                        if available.is_empty() {
                            "none".to_string()
                        } else {
                            available.iter().map(|a| format!("\"{a}\"")).collect::<Vec<_>>().join(", ")
                        }
                    ),
                });
            };
            let fits = matches!(
                (part.kind, &c.ty),
                (Kind::Bit, Type::Bit)
                    | (Kind::Analog, Type::Analog)
                    | (Kind::Digital, Type::Digital | Type::Analog)
            );
            if !fits {
                return Err(SimError::Binding {
                    message: format!(
                        "sensor channel `{}` is {}, but interface \"{iface}\" supplies a {} value; declare it `:sensor :{}`",
                        c.name,
                        c.ty,
                        format!("{:?}", part.kind).to_lowercase(),
                        format!("{:?}", part.kind).to_lowercase()
                    ),
                });
            }
            part.channel = rt.interface_index(iface);
        }
        let find = |iface: &Option<String>| -> Option<usize> {
            let iface = iface.as_deref()?;
            let i = rt.interface_index(iface)?;
            (channels[i].actuator.as_deref() == Some(iface)).then_some(i)
        };
        let d = &self.robot.drive;
        let mut a = Actuators {
            speed: find(&d.speed),
            turn_rate: find(&d.turn_rate),
            left: find(&d.left),
            right: find(&d.right),
            steer: find(&d.steer),
            curvature: find(&d.curvature),
            ..Actuators::default()
        };
        for s in &self.robot.sensors {
            match s {
                Sensor::Stereo { pan, tilt, .. } => {
                    a.pan = find(pan);
                    a.tilt = find(tilt);
                }
                Sensor::Storage {
                    collect, unload, ..
                } => {
                    a.collect = find(collect);
                    a.unload = find(unload);
                }
                _ => {}
            }
        }
        if let Some(g) = &self.robot.gripper {
            a.close = find(&Some(g.close.clone()));
            a.raise = find(&Some(g.raise.clone()));
        }
        self.actuators = a;
        self.runtime = Some(rt);
        Ok(())
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// Runs until simulated time `until`.
    pub fn advance(&mut self, until: f64) {
        while self.time() + self.dt / 2.0 <= until {
            self.step();
        }
    }

    fn body_dims(&self) -> (f64, f64) {
        match self.robot.shape {
            Shape::Circle(r) => (2.0 * r, 2.0 * r),
            Shape::Box([l, w]) => (l, w),
        }
    }

    fn jaw_point(&self, pose: [f64; 3]) -> [f64; 2] {
        let reach = self.robot.gripper.as_ref().map_or(0.0, |g| g.reach);
        let front = self.robot.shape.reach(0.0);
        sensors::to_world(pose, [front + reach / 2.0, 0.0])
    }

    fn toy_in_jaws(&self, pose: [f64; 3]) -> Option<usize> {
        let jaw = self.jaw_point(pose);
        let reach = self.robot.gripper.as_ref().map_or(0.0, |g| g.reach);
        (0..self.world.toys.len()).find(|&i| {
            Some(i) != self.gripper.held && {
                let p = self.scene.toy_position(i);
                (p[0] - jaw[0]).hypot(p[1] - jaw[1]) <= reach / 2.0 + self.world.toys[i].radius
            }
        })
    }

    /// Samples every sensor that is read at control time (sonars keep their own schedule).
    fn sample(&mut self, t: f64) {
        let pose = self.scene.robot_pose();
        let vel = self.scene.robot_velocity();
        let (length, width) = self.body_dims();
        let jaws = self.toy_in_jaws(pose);
        for k in 0..self.parts.len() {
            let (m, index) = (self.parts[k].model, self.parts[k].index);
            let value = match &self.models[m] {
                Model::Sonar { .. } => continue,
                Model::Bump {
                    touching, begun, ..
                } => f64::from(u8::from(*touching || *begun)),
                Model::Infrared { at, angle, range } => f64::from(u8::from(sensors::infrared(
                    &self.scene,
                    pose,
                    *at,
                    *angle,
                    *range,
                ))),
                Model::Photocell { angle, width, dead } => {
                    if *dead {
                        0.0
                    } else {
                        sensors::photocell(&self.scene, &self.world, pose, *angle, *width)
                    }
                }
                Model::Compass { noise } => {
                    sensors::compass(&self.world, pose, *noise, &mut self.rng)
                }
                Model::Odometry => self.odometry[index],
                Model::DriveCurrent { gain } => {
                    gain * (self.drive.speed.abs() - vel[0].abs()).max(0.0)
                }
                Model::Tachometer { left } => {
                    let (l, r) = wheel_speeds(&self.robot, vel[0], vel[2]);
                    if *left {
                        l
                    } else {
                        r
                    }
                }
                Model::Gyro {
                    drift,
                    noise: sigma,
                } => wrap(pose[2] + self.gyro_sign * drift * t + noise(&mut self.rng, *sigma)),
                Model::Inclinometer { pitch } => {
                    let (p, r) = sensors::tilt(&self.world, pose, length, width);
                    if *pitch {
                        p
                    } else {
                        r
                    }
                }
                Model::Fuel { .. } => self.fuel,
                Model::Storage { .. } => self.storage as f64,
                Model::Grasp => f64::from(u8::from(self.gripper.held.is_some())),
                Model::BreakBeam => {
                    f64::from(u8::from(jaws.is_some() || self.gripper.held.is_some()))
                }
            };
            self.parts[k].value = value;
        }
        for model in &mut self.models {
            if let Model::Bump { begun, .. } = model {
                *begun = false;
            }
        }
    }

    fn fire_sonars(&mut self, t: f64) {
        let pose = self.scene.robot_pose();
        for m in 0..self.models.len() {
            let Model::Sonar {
                sonar,
                period,
                next,
            } = &mut self.models[m]
            else {
                continue;
            };
            if *next > t + 1e-9 {
                continue;
            }
            *next += *period;
            let reading = sensors::sonar(&self.scene, pose, sonar, &mut self.rng);
            for p in self.parts.iter_mut().filter(|p| p.model == m) {
                p.value = reading;
            }
        }
    }

    /// Runs one control cycle on the sensor values [`Simulation::sample`] left.
    fn control(&mut self, t: f64) {
        let Some(rt) = self.runtime.as_mut() else {
            return;
        };
        for p in &self.parts {
            if let Some(c) = p.channel {
                // The binding checked the types, so the value always fits.
                let _ = rt.write_sensor(c, &[p.value]);
            }
        }
        rt.step(t);
        let read = |i: Option<usize>| i.map_or(0.0, |i| rt.output(i));
        let a = &self.actuators;
        self.commands = Commands {
            speed: read(a.speed),
            turn_rate: read(a.turn_rate),
            left: read(a.left),
            right: read(a.right),
            steer: read(a.steer),
            curvature: read(a.curvature),
        };
        self.pan = read(a.pan);
        self.tilt = read(a.tilt);
        let (close, raise) = (read(a.close) != 0.0, read(a.raise) != 0.0);
        let (collect, unload) = (read(a.collect) != 0.0, read(a.unload) != 0.0);
        self.grip(close, raise, t);
        self.handle_storage(collect, unload, t);
    }

    fn grip(&mut self, close: bool, raise: bool, t: f64) {
        if self.robot.gripper.is_none() {
            return;
        }
        let pose = self.scene.robot_pose();
        if close && !self.gripper.closed && !self.gripper.raised {
            if let Some(toy) = self.toy_in_jaws(pose) {
                let at = self.jaw_point(pose);
                // The chance is drawn only for a gripper that can miss, so that the other
                // robots' runs keep their random sequences.
                let miss = self.robot.gripper.as_ref().map_or(0.0, |g| g.miss);
                if miss > 0.0 && self.rng.random::<f64>() < miss {
                    self.event(t, "toy_missed", toy.to_string(), at);
                } else {
                    self.gripper.held = Some(toy);
                    self.scene.place_toy(toy, at, false);
                    self.event(t, "toy_grasped", toy.to_string(), at);
                }
            }
        }
        if !close && self.gripper.closed {
            if let Some(toy) = self.gripper.held.take() {
                let at = self.jaw_point(pose);
                self.scene.place_toy(toy, at, true);
                self.event(t, "toy_released", toy.to_string(), at);
                let near_beacon =
                    self.world.beacon.as_ref().is_some_and(|b| {
                        (b.position[0] - at[0]).hypot(b.position[1] - at[1]) <= 1.0
                    });
                if near_beacon && !self.delivered[toy] {
                    self.delivered[toy] = true;
                    self.event(t, "toy_delivered", toy.to_string(), at);
                }
            }
        }
        self.gripper.closed = close;
        self.gripper.raised = raise;
    }

    fn handle_storage(&mut self, collect: bool, unload: bool, t: f64) {
        let Some(capacity) = self.storage_capacity else {
            return;
        };
        let pose = self.scene.robot_pose();
        let here = [pose[0], pose[1]];
        if collect {
            self.collect_credit += self.control_period;
            let quarry = self.world.quarries.iter().position(|q| {
                (q.center[0] - here[0]).hypot(q.center[1] - here[1]) <= q.radius + 1.0
            });
            while self.collect_credit >= 1.0 {
                self.collect_credit -= 1.0;
                if let Some(q) = quarry {
                    if self.quarry_rocks[q] > 0 && self.storage < capacity {
                        self.quarry_rocks[q] -= 1;
                        self.storage += 1;
                        let name = self.world.quarries[q].name.clone();
                        self.event(t, "rock_taken", name, here);
                    }
                }
            }
        } else {
            self.collect_credit = 0.0;
        }
        if unload && self.storage > 0 && self.world.at_home(here) {
            let n = self.storage;
            self.storage = 0;
            self.event(t, "rocks_delivered", n.to_string(), here);
        }
    }

    fn event(&mut self, time: f64, kind: &'static str, detail: String, position: [f64; 2]) {
        self.events.push(Event {
            time,
            kind,
            detail,
            position,
        });
    }

    fn update_world(&mut self, t: f64) {
        while let Some(e) = self.world.door_events.get(self.next_door_event) {
            if t + 1e-9 < e.at {
                break;
            }
            let (name, open) = (e.door.clone(), e.open);
            self.next_door_event += 1;
            if let Some(i) = self.world.doors.iter().position(|d| d.name == name) {
                let door = &self.world.doors[i];
                let mid = [
                    (door.from[0] + door.to[0]) / 2.0,
                    (door.from[1] + door.to[1]) / 2.0,
                ];
                self.scene.set_door(i, open);
                self.world.doors[i].open = open;
                let kind = if open { "door_opened" } else { "door_closed" };
                self.event(t, kind, name, mid);
            }
        }
        self.update_orbiter(t);
        let [x0, y0, x1, y1] = self.world.bounds;
        for i in 0..self.scene.martians.len() {
            let (p, mut v) = self.scene.martian(i);
            if t >= self.martian_next[i] {
                // A new speed about the martian's own, never about the last one: a speed
                // drawn as a fraction of the one before walks away multiplicatively, and
                // on mars_rocks seed 7 one martian crossed the world at 0.7 m/s by 8 h
                // (20 times Robbie's speed), its stereo trail a line of false boulders.
                let own = self.world.martians[i].velocity;
                let speed = own[0].hypot(own[1]).max(0.01) * (0.5 + self.rng.random::<f64>());
                let dir = self.rng.random::<f64>() * std::f64::consts::TAU;
                v = [speed * dir.cos(), speed * dir.sin()];
                let mean = self.world.martians[i].turn_interval;
                self.martian_next[i] = t + exp_sample(&mut self.rng, mean);
            }
            if (p[0] <= x0 + 0.5 && v[0] < 0.0) || (p[0] >= x1 - 0.5 && v[0] > 0.0) {
                v[0] = -v[0];
            }
            if (p[1] <= y0 + 0.5 && v[1] < 0.0) || (p[1] >= y1 - 0.5 && v[1] > 0.0) {
                v[1] = -v[1];
            }
            self.scene.steer_martian(i, v);
        }
        for q in 0..self.world.quarries.len() {
            if t >= self.quarry_next[q] {
                let quarry = &self.world.quarries[q];
                let (mean, capacity, centre) =
                    (quarry.mean_interval, quarry.capacity, quarry.center);
                if self.quarry_rocks[q] < capacity {
                    self.quarry_rocks[q] += 1;
                    let colour =
                        quarry.colours[self.rng.random_range(0..quarry.colours.len())].clone();
                    self.event(t, "rock_produced", colour, centre);
                }
                self.quarry_next[q] = t + exp_sample(&mut self.rng, mean);
            }
        }
    }

    /// The orbiter sees every martian each period and its report arrives `delay` later.
    fn update_orbiter(&mut self, t: f64) {
        let Some(o) = self.orbiter.as_mut() else {
            return;
        };
        if t + 1e-9 >= o.next {
            let seen = (0..self.scene.martians.len())
                .map(|i| {
                    let p = self.scene.martian(i).0;
                    [
                        p[0] + noise(&mut o.rng, o.noise),
                        p[1] + noise(&mut o.rng, o.noise),
                    ]
                })
                .collect();
            o.pending.push_back((o.next, seen));
            o.next += o.period;
        }
        while o
            .pending
            .front()
            .is_some_and(|(seen, _)| t + 1e-9 >= seen + o.delay)
        {
            o.delivered = o.pending.pop_front();
        }
    }

    fn step(&mut self) {
        let mut lap = Lap::start(self.profile.is_some());
        let (mut sensors, mut control) = (Duration::ZERO, Duration::ZERO);
        let t = self.time();
        let dt = self.dt;
        self.fire_sonars(t);
        let due = t + 1e-9 >= self.next_control;
        if due {
            self.sample(t);
            sensors += lap.take();
            self.control(t);
            self.next_control += self.control_period;
            control += lap.take();
        } else {
            sensors += lap.take();
        }
        let mut rest = Duration::ZERO;
        let mut commands = self.commands;
        if self.fuel <= 0.0 {
            commands = Commands::default();
        }
        self.drive.update(&self.robot, &commands, dt);
        let pose = self.scene.robot_pose();
        let (v, w) = (self.drive.speed, self.drive.turn_rate);
        // The misaligned wheel turns the robot as it rolls, by an amount that depends on its
        // heading against the carpet (the thesis found it unpredictable, up to the rated amount);
        // the carpet's nap pushes it along.
        let factor = (self.curl_bias + 0.5 * (pose[2] - self.curl_phase).sin()).clamp(-1.0, 1.0);
        let curl = self.robot.drive.misalignment_deg_per_m.to_radians() * factor * v;
        let nap = self.world.carpet_nap;
        let linear = [
            v * pose[2].cos() + nap[0] * v.abs(),
            v * pose[2].sin() + nap[1] * v.abs(),
        ];
        self.scene.command(linear, w + curl);
        self.update_world(t);
        rest += lap.take();
        self.scene.step(dt);
        let physics = lap.take();
        // Dead reckoning counts what the wheels did, not what the body did; a gyro, where the
        // odometry has one, sees the body's true turn, with its own drift.
        let vel = self.scene.robot_velocity();
        let turn = match self.odometry_gyro {
            Some(drift) => wrap(self.scene.robot_pose()[2] - pose[2]) + self.gyro_sign * drift * dt,
            None => w * dt,
        };
        self.odometry[2] = wrap(self.odometry[2] + turn);
        self.odometry[0] += vel[0] * dt * self.odometry[2].cos();
        self.odometry[1] += vel[0] * dt * self.odometry[2].sin();
        self.burn_fuel(dt);
        if let Some(toy) = self.gripper.held {
            let at = self.jaw_point(self.scene.robot_pose());
            self.scene.place_toy(toy, at, false);
        }
        self.steps += 1;
        let now = self.time();
        let contacts = self.scene.contacts();
        for model in &mut self.models {
            if let Model::Bump {
                angle,
                width,
                touching,
                begun,
            } = model
            {
                let on = sensors::bump(&contacts, *angle, *width);
                *begun |= on && !*touching;
                *touching = on;
            }
        }
        match (contacts.first(), self.touch) {
            (Some((_, p)), None) => {
                self.contacts.push([now, p[0], p[1]]);
                self.event(now, "contact", String::new(), *p);
            }
            (None, Some(p)) => {
                // When a touch breaks, so that a contact remade a moment later (rapier's
                // contact flickers under a body pressed against another) can be told from a
                // new collision.
                self.event(now, "contact_end", String::new(), p);
            }
            _ => {}
        }
        self.touch = contacts.first().map(|(_, p)| *p);
        if now + 1e-9 >= self.next_log {
            self.log_pose();
        }
        if let Some(p) = self.profile.as_mut() {
            p.steps += 1;
            p.control_cycles += u64::from(due);
            p.sensors += sensors;
            p.control += control;
            p.physics += physics;
            p.rest += rest + lap.take();
        }
    }

    /// The layers' wall time so far, when the run was set up to be profiled.
    pub fn profile(&self) -> Option<Profile> {
        self.profile
    }

    /// Physics steps rapier was spared because nothing could move (see [`Scene::step`]).
    pub fn resting_steps(&self) -> u64 {
        self.scene.resting_steps
    }

    fn burn_fuel(&mut self, dt: f64) {
        let Some((burn, refuel)) = self.fuel_rates else {
            return;
        };
        let p = self.scene.robot_pose();
        self.fuel = (self.fuel - burn * dt).max(0.0);
        if self.world.at_home([p[0], p[1]]) {
            self.fuel = (self.fuel + refuel * dt).min(1.0);
        }
        if self.fuel <= 0.0 && !self.fuel_out {
            self.fuel_out = true;
            self.event(self.time(), "fuel_out", String::new(), [p[0], p[1]]);
        }
        if self.fuel > 0.0 {
            self.fuel_out = false;
        }
    }

    fn log_pose(&mut self) {
        let p = self.scene.robot_pose();
        self.poses.push([self.time(), p[0], p[1], p[2]]);
        self.next_log += self.options.log_period;
    }

    // ---- the robot's face: what the robot can know ----

    /// The control program's runtime, if one is attached.
    pub fn runtime(&self) -> Option<&Runtime> {
        self.runtime.as_ref()
    }

    /// The control program's runtime, to enable modules and set parameters between cycles.
    pub fn runtime_mut(&mut self) -> Option<&mut Runtime> {
        self.runtime.as_mut()
    }

    /// The held reading of a sensor interface.
    pub fn sensor(&self, interface: &str) -> Option<f64> {
        self.parts
            .iter()
            .find(|p| p.interface == interface)
            .map(|p| p.value)
    }

    /// Every sensor interface the robot has.
    pub fn sensor_interfaces(&self) -> Vec<String> {
        self.parts.iter().map(|p| p.interface.clone()).collect()
    }

    /// A stereo frame from the head's current pan and tilt: points in the robot frame, and its
    /// cost in s.
    pub fn frame(&mut self) -> Option<(Vec<[f64; 3]>, f64)> {
        let (model, limits, cost) = self.stereo.as_ref()?;
        let pan = self.pan.clamp(limits[0], limits[1]);
        let tilt = self.tilt.clamp(-1.4, 1.4);
        let pose = self.scene.robot_pose();
        let points = vision::stereo_frame(&self.scene, pose, pan, tilt, model, &mut self.rng);
        Some((points, *cost))
    }

    /// A range scan: ranges and their beam angles (robot frame).
    pub fn scan(&mut self) -> Option<(Vec<f64>, Vec<f64>)> {
        let s = self.scanner.as_ref()?;
        let pose = self.scene.robot_pose();
        let ranges = vision::scan(&self.scene, pose, s, &mut self.rng);
        let angles = (0..s.beams).map(|k| vision::beam_angle(s, k)).collect();
        Some((ranges, angles))
    }

    /// The orbiter's feed (declared in the robot file, 5.4.3): the latest report that has
    /// reached the robot, seen `delay` seconds or more ago with the feed's noise. Empty before
    /// the first report arrives, and always for a robot that declares no orbiter.
    pub fn martian_reports(&self) -> Vec<MartianReport> {
        let Some((seen, positions)) = self.orbiter.as_ref().and_then(|o| o.delivered.as_ref())
        else {
            return Vec::new();
        };
        positions
            .iter()
            .enumerate()
            .map(|(i, p)| MartianReport {
                name: self.martian_name(i),
                position: *p,
                seen: *seen,
            })
            .collect()
    }

    fn martian_name(&self, i: usize) -> String {
        self.world.martians[i]
            .name
            .clone()
            .unwrap_or_else(|| format!("martian-{}", i + 1))
    }

    /// Takes a photograph with the stereo head as it is aimed now: every martian within the
    /// head's `photo_range` and inside its horizontal field of view is in the picture (a
    /// `photograph` event each, for the metrics). Returns the names pictured, or None for a
    /// robot without cameras. Boulders do not hide a martian (they are 1 m tall, martians
    /// are seen from above the cameras' line).
    pub fn photograph(&mut self) -> Option<Vec<String>> {
        let (model, limits, _) = self.stereo.as_ref()?;
        let half = model.fov[0] / 2.0;
        let pan = self.pan.clamp(limits[0], limits[1]);
        let pose = self.scene.robot_pose();
        let t = self.time();
        let mut pictured = Vec::new();
        for i in 0..self.scene.martians.len() {
            let p = self.scene.martian(i).0;
            let (dx, dy) = (p[0] - pose[0], p[1] - pose[1]);
            let bearing = wrap(dy.atan2(dx) - pose[2] - pan);
            if dx.hypot(dy) <= self.photo_range && bearing.abs() <= half {
                let name = self.martian_name(i);
                self.event(t, "photograph", name.clone(), p);
                pictured.push(name);
            }
        }
        Some(pictured)
    }

    // ---- the world's face: ground truth, for runners, metrics and figures ----

    /// The pose log: t, x, y, heading.
    pub fn poses(&self) -> &[[f64; 4]] {
        &self.poses
    }

    /// The start of every contact: t, x, y.
    pub fn contacts(&self) -> &[[f64; 3]] {
        &self.contacts
    }

    /// Everything that happened.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The robot's true pose now.
    pub fn true_pose(&self) -> [f64; 3] {
        self.scene.robot_pose()
    }

    /// Every martian's true position, for the world face.
    pub fn martian_positions(&self) -> Vec<[f64; 2]> {
        (0..self.scene.martians.len())
            .map(|i| self.scene.martian(i).0)
            .collect()
    }

    /// Where every toy is.
    pub fn toy_positions(&self) -> Vec<[f64; 2]> {
        (0..self.world.toys.len())
            .map(|i| self.scene.toy_position(i))
            .collect()
    }

    /// Rocks waiting at each quarry.
    pub fn quarry_rocks(&self) -> &[u32] {
        &self.quarry_rocks
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The robot's description.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
}
