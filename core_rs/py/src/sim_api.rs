//! The Python face of the simulator: worlds, robots, and a `Simulation` with its two faces,
//! the robot's (what it may know) and the world's (ground truth, for runners and figures).

use crate::alfa_api::Program;
use crate::errors::{runtime_error, sim_error};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<World>()?;
    m.add_class::<RobotSpec>()?;
    m.add_class::<Simulation>()?;
    m.add_class::<RobotFace>()?;
    m.add_class::<WorldFace>()?;
    m.add_function(wrap_pyfunction!(load_world, m)?)?;
    m.add_function(wrap_pyfunction!(world_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(load_robot, m)?)?;
    m.add_function(wrap_pyfunction!(robot_from_toml, m)?)?;
    Ok(())
}

/// A world: the ground truth a simulation starts from.
#[pyclass(module = "atlantis.sim", frozen)]
pub struct World {
    inner: sim::world::World,
    text: String,
    filename: String,
}

#[pymethods]
impl World {
    /// The world's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// xmin, ymin, xmax, ymax.
    #[getter]
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let b = self.inner.bounds;
        (b[0], b[1], b[2], b[3])
    }

    /// The file's text (for plots).
    #[getter]
    fn text(&self) -> String {
        self.text.clone()
    }

    /// The file's name.
    #[getter]
    fn filename(&self) -> String {
        self.filename.clone()
    }

    /// Named places: name -> (x, y).
    fn landmarks(&self) -> Vec<(String, (f64, f64))> {
        self.inner
            .landmarks
            .iter()
            .map(|l| (l.name.clone(), (l.position[0], l.position[1])))
            .collect()
    }

    /// Where a robot starts by default: the world's `start`, else its home base, else its middle;
    /// (x, y, heading in radians).
    fn default_start(&self) -> (f64, f64, f64) {
        let s = self.inner.default_start();
        (s[0], s[1], s[2])
    }

    /// The home base: (x, y, radius), if there is one.
    fn home_base(&self) -> Option<(f64, f64, f64)> {
        self.inner
            .home_base
            .as_ref()
            .map(|h| (h.center[0], h.center[1], h.radius))
    }

    fn __repr__(&self) -> String {
        let b = self.inner.bounds;
        format!(
            "<sim.World {} {}x{} m>",
            self.inner.name,
            b[2] - b[0],
            b[3] - b[1]
        )
    }
}

fn parse_world(py: Python<'_>, text: String, filename: String) -> PyResult<World> {
    match sim::world::World::parse(&text, &filename) {
        Ok(inner) => Ok(World {
            inner,
            text,
            filename,
        }),
        Err(e) => Err(sim_error(py, &e)),
    }
}

/// Loads a world file.
#[pyfunction]
fn load_world(py: Python<'_>, path: PathBuf) -> PyResult<World> {
    let text = sim::error::read_source("world", &path).map_err(|e| sim_error(py, &e))?;
    parse_world(py, text, path.display().to_string())
}

/// Reads a world from TOML text (a generated world, say).
#[pyfunction]
#[pyo3(signature = (text, filename = "<string>"))]
fn world_from_toml(py: Python<'_>, text: String, filename: &str) -> PyResult<World> {
    parse_world(py, text, filename.to_string())
}

/// A robot description: body, drive, sensors and their interfaces.
#[pyclass(module = "atlantis.sim", frozen)]
pub struct RobotSpec {
    inner: sim::robot::Robot,
    filename: String,
}

#[pymethods]
impl RobotSpec {
    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The file's name.
    #[getter]
    fn filename(&self) -> String {
        self.filename.clone()
    }

    /// ALFA cycles per second.
    #[getter]
    fn control_rate(&self) -> f64 {
        self.inner.control_rate
    }

    /// rapier steps per second, as the robot file states it (60 when it states none).
    #[getter]
    fn physics_rate(&self) -> f64 {
        self.inner.physics_rate
    }

    /// Every sensor interface, in file order.
    #[getter]
    fn sensor_interfaces(&self) -> Vec<String> {
        self.inner
            .sensors
            .iter()
            .flat_map(|s| s.interfaces())
            .map(|(_, i)| i)
            .collect()
    }

    /// Every actuator interface the robot reads.
    #[getter]
    fn actuator_interfaces(&self) -> Vec<String> {
        self.inner.actuator_interfaces()
    }

    fn __repr__(&self) -> String {
        format!(
            "<sim.RobotSpec {} with {} sensors>",
            self.inner.name,
            self.inner.sensors.len()
        )
    }
}

fn parse_robot(py: Python<'_>, text: &str, filename: String) -> PyResult<RobotSpec> {
    match sim::robot::Robot::parse(text, &filename) {
        Ok(inner) => Ok(RobotSpec { inner, filename }),
        Err(e) => Err(sim_error(py, &e)),
    }
}

/// Loads a robot file.
#[pyfunction]
fn load_robot(py: Python<'_>, path: PathBuf) -> PyResult<RobotSpec> {
    let text = sim::error::read_source("robot", &path).map_err(|e| sim_error(py, &e))?;
    parse_robot(py, &text, path.display().to_string())
}

/// Reads a robot from TOML text.
#[pyfunction]
#[pyo3(signature = (text, filename = "<string>"))]
fn robot_from_toml(py: Python<'_>, text: &str, filename: &str) -> PyResult<RobotSpec> {
    parse_robot(py, text, filename.to_string())
}

type Shared = Arc<Mutex<sim::simulation::Simulation>>;

/// A scan as Python sees it: ranges and beam angles.
type Scan<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn lock(s: &Shared) -> PyResult<MutexGuard<'_, sim::simulation::Simulation>> {
    s.lock()
        .map_err(|_| PyRuntimeError::new_err("the simulation was poisoned by an earlier panic"))
}

/// A run: a world, a robot and its control program, advancing on one simulated clock.
#[pyclass(module = "atlantis.sim")]
pub struct Simulation {
    shared: Shared,
    realtime: bool,
}

#[pymethods]
impl Simulation {
    /// Sets up a run. `program` is an `atlantis.alfa.Program` (or None: every command stays 0);
    /// `start` is (x, y, heading in radians), by default the world's start, else its home base,
    /// else its middle. `physics_rate` (steps a second) overrides the robot file's; `profile` times
    /// each layer of the step loop for [`Simulation::profile`]; `step_at_rest` steps rapier even
    /// when nothing can move (a benchmark's baseline; by default such steps are skipped).
    #[new]
    #[pyo3(signature = (world, robot, program = None, *, seed = 0, start = None, physics_rate = None, log_period = 0.1, realtime = false, profile = false, step_at_rest = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        world: &Bound<'_, World>,
        robot: &Bound<'_, RobotSpec>,
        program: Option<&Bound<'_, Program>>,
        seed: u64,
        start: Option<(f64, f64, f64)>,
        physics_rate: Option<f64>,
        log_period: f64,
        realtime: bool,
        profile: bool,
        step_at_rest: bool,
    ) -> PyResult<Simulation> {
        let runtime = program.map(|p| p.get().inner.instantiate());
        let options = sim::simulation::Options {
            seed,
            start: start.map_or_else(|| world.get().inner.default_start(), |s| [s.0, s.1, s.2]),
            physics_rate,
            log_period,
            profile,
            step_at_rest,
        };
        let sim = sim::simulation::Simulation::new(
            world.get().inner.clone(),
            robot.get().inner.clone(),
            runtime,
            options,
        )
        .map_err(|e| sim_error(py, &e))?;
        Ok(Simulation {
            shared: Arc::new(Mutex::new(sim)),
            realtime,
        })
    }

    /// The wall seconds each layer of the step loop took so far (sensors, control, physics,
    /// rest, total) with the steps, control cycles and resting steps (rapier spared) counted;
    /// None unless set up with profile.
    fn profile<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let sim = lock(&self.shared)?;
        let Some(p) = sim.profile() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("steps", p.steps)?;
        d.set_item("control_cycles", p.control_cycles)?;
        d.set_item("sensors", p.sensors.as_secs_f64())?;
        d.set_item("control", p.control.as_secs_f64())?;
        d.set_item("physics", p.physics.as_secs_f64())?;
        d.set_item("rest", p.rest.as_secs_f64())?;
        d.set_item("total", p.total().as_secs_f64())?;
        d.set_item("resting_steps", sim.resting_steps())?;
        Ok(Some(d))
    }

    /// Runs until simulated time `until` (seconds); in real-time mode, paced to the wall clock.
    fn advance(&self, py: Python<'_>, until: f64) -> PyResult<()> {
        if !until.is_finite() {
            return Err(PyValueError::new_err(
                "until must be a finite time in seconds",
            ));
        }
        let shared = self.shared.clone();
        let realtime = self.realtime;
        py.detach(move || -> PyResult<()> {
            if !realtime {
                lock(&shared)?.advance(until);
                return Ok(());
            }
            let (wall0, sim0) = (Instant::now(), lock(&shared)?.time());
            loop {
                let now = lock(&shared)?.time();
                if now >= until {
                    return Ok(());
                }
                let next = (now + 0.05).min(until);
                lock(&shared)?.advance(next);
                let ahead = (next - sim0) - wall0.elapsed().as_secs_f64();
                if ahead > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(ahead));
                }
            }
        })
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(lock(&self.shared)?.time())
    }

    /// The robot's face: sensors, channels, frames, scans and declared feeds; no ground truth.
    #[getter]
    fn robot(&self) -> RobotFace {
        RobotFace {
            shared: self.shared.clone(),
        }
    }

    /// The world's face: ground truth, for mission runners, metrics and figures only.
    #[getter]
    fn world(&self) -> WorldFace {
        WorldFace {
            shared: self.shared.clone(),
        }
    }

    fn __repr__(&self) -> PyResult<String> {
        let s = lock(&self.shared)?;
        Ok(format!(
            "<sim.Simulation {} in {} at t={:.2} s>",
            s.robot().name,
            s.world().name,
            s.time()
        ))
    }
}

fn no_program() -> PyErr {
    PyRuntimeError::new_err("this simulation runs no ALFA program")
}

/// What the robot can know: its sensors, its control program's channels, camera frames, scans,
/// the photographs it takes, and the feeds its robot file declares (the orbiter's martian
/// reports).
#[pyclass(module = "atlantis.sim", frozen)]
pub struct RobotFace {
    shared: Shared,
}

#[pymethods]
impl RobotFace {
    /// The robot's clock, s.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(lock(&self.shared)?.time())
    }

    /// Reads an ALFA channel or state variable of the control program.
    fn read<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let s = lock(&self.shared)?;
        let rt = s.runtime().ok_or_else(no_program)?;
        crate::alfa_api::value_to_python(py, rt.read(name).map_err(runtime_error)?)
    }

    /// Connects a module of the control program from the next cycle on.
    fn enable(&self, module: &str) -> PyResult<()> {
        let mut s = lock(&self.shared)?;
        s.runtime_mut()
            .ok_or_else(no_program)?
            .enable(module)
            .map_err(runtime_error)
    }

    /// Disconnects a module of the control program from the next cycle on.
    fn disable(&self, module: &str) -> PyResult<()> {
        let mut s = lock(&self.shared)?;
        s.runtime_mut()
            .ok_or_else(no_program)?
            .disable(module)
            .map_err(runtime_error)
    }

    /// Whether a module is connected.
    fn is_enabled(&self, module: &str) -> PyResult<bool> {
        let s = lock(&self.shared)?;
        s.runtime()
            .ok_or_else(no_program)?
            .is_enabled(module)
            .map_err(runtime_error)
    }

    /// Sets a parameter channel of the control program.
    fn set_parameter(&self, name: &str, value: f64) -> PyResult<()> {
        let mut s = lock(&self.shared)?;
        s.runtime_mut()
            .ok_or_else(no_program)?
            .set_parameter(name, value)
            .map_err(runtime_error)
    }

    /// The held reading of one sensor interface.
    fn sensor(&self, interface: &str) -> PyResult<f64> {
        let s = lock(&self.shared)?;
        s.sensor(interface).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "robot `{}` has no sensor interface \"{interface}\"; it has {}",
                s.robot().name,
                if s.sensor_interfaces().is_empty() {
                    "none".to_string()
                } else {
                    s.sensor_interfaces().join(", ")
                }
            ))
        })
    }

    /// Every sensor interface with its held reading.
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = lock(&self.shared)?;
        let d = PyDict::new(py);
        for iface in s.sensor_interfaces() {
            d.set_item(&iface, s.sensor(&iface).unwrap_or(f64::NAN))?;
        }
        Ok(d)
    }

    /// A stereo frame: (points as an (n, 3) array in the robot frame, its processing cost in s),
    /// or None for a robot without cameras.
    fn frame<'py>(&self, py: Python<'py>) -> PyResult<Option<(Bound<'py, PyAny>, f64)>> {
        let frame = lock(&self.shared)?.frame();
        let Some((points, cost)) = frame else {
            return Ok(None);
        };
        let n = points.len();
        let flat: Vec<f64> = points.into_iter().flatten().collect();
        let array = PyArray1::from_vec(py, flat).reshape([n, 3])?;
        Ok(Some((array.into_any(), cost)))
    }

    /// A range scan: (ranges, beam angles in the robot frame), or None without a scanner.
    fn scan<'py>(&self, py: Python<'py>) -> PyResult<Option<Scan<'py>>> {
        let scan = lock(&self.shared)?.scan();
        Ok(scan.map(|(r, a)| (PyArray1::from_vec(py, r), PyArray1::from_vec(py, a))))
    }

    /// The orbiter's feed, as the robot file declares it (period, delay, noise): the latest
    /// report that has arrived, a list of (name, x, y, time seen); empty before the first
    /// report and for a robot without an orbiter.
    fn martians(&self) -> PyResult<Vec<(String, f64, f64, f64)>> {
        Ok(lock(&self.shared)?
            .martian_reports()
            .into_iter()
            .map(|m| (m.name, m.position[0], m.position[1], m.seen))
            .collect())
    }

    /// Takes a photograph with the stereo head as it is aimed: the names of the martians in
    /// the picture (within the head's photo_range and field of view), or None for a robot
    /// without cameras.
    fn photograph(&self) -> PyResult<Option<Vec<String>>> {
        Ok(lock(&self.shared)?.photograph())
    }
}

/// Ground truth: the robot's true path, its contacts, what happened. For mission runners, metrics
/// and figures; nothing that decides may read it.
#[pyclass(module = "atlantis.sim", frozen)]
pub struct WorldFace {
    shared: Shared,
}

fn rows<'py, const N: usize>(
    py: Python<'py>,
    data: &[[f64; N]],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = data.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([data.len(), N])
}

#[pymethods]
impl WorldFace {
    /// The pose log: an (n, 4) array of t, x, y, heading.
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows(py, lock(&self.shared)?.poses())
    }

    /// The start of every contact: an (n, 3) array of t, x, y.
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows(py, lock(&self.shared)?.contacts())
    }

    /// Everything that happened, as dicts with time, kind, detail and position.
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let s = lock(&self.shared)?;
        let list = PyList::empty(py);
        for e in s.events() {
            let d = PyDict::new(py);
            d.set_item("time", e.time)?;
            d.set_item("kind", e.kind)?;
            d.set_item("detail", &e.detail)?;
            d.set_item("position", (e.position[0], e.position[1]))?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The robot's true pose now: (x, y, heading).
    fn pose(&self) -> PyResult<(f64, f64, f64)> {
        let p = lock(&self.shared)?.true_pose();
        Ok((p[0], p[1], p[2]))
    }

    /// Where every toy is: an (n, 2) array.
    fn toys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows(py, &lock(&self.shared)?.toy_positions())
    }

    /// Rocks waiting at each quarry, in world order.
    fn quarry_rocks(&self) -> PyResult<Vec<u32>> {
        Ok(lock(&self.shared)?.quarry_rocks().to_vec())
    }

    /// Where every martian truly is now: an (n, 2) array in world order.
    fn martians<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows(py, &lock(&self.shared)?.martian_positions())
    }
}
