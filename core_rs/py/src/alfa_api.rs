//! The Python face of the ALFA compiler and runtime: `compile`, `Program`, `Runtime`.

use crate::errors::{compile_error, runtime_error};
use alfa::ast::Type;
use alfa::runtime::{Runtime, Value};
use alfa::{CompileOptions, Compiled};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Program>()?;
    m.add_class::<AlfaRuntime>()?;
    m.add_class::<CProgram>()?;
    m.add_function(wrap_pyfunction!(compile, m)?)?;
    m.add_function(wrap_pyfunction!(compile_file, m)?)?;
    m.add_function(wrap_pyfunction!(format_source, m)?)?;
    m.add("PRELUDE", alfa::PRELUDE)?;
    Ok(())
}

fn base_dir_of(filename: &str) -> PathBuf {
    let p = Path::new(filename);
    match p.parent() {
        Some(dir) if p.is_file() && !dir.as_os_str().is_empty() => dir.to_path_buf(),
        _ => std::env::current_dir().unwrap_or_default(),
    }
}

fn compile_text(
    py: Python<'_>,
    source: &str,
    filename: &str,
    base: &Path,
    prelude: bool,
) -> PyResult<Program> {
    let options = CompileOptions { prelude };
    let result = py.detach(|| alfa::compile(source, filename, base, &options));
    match result {
        Ok(c) => Ok(Program { inner: Arc::new(c) }),
        Err(e) => Err(compile_error(py, &e)),
    }
}

/// Compiles ALFA source text; includes resolve against the file's folder (or the current one).
#[pyfunction]
#[pyo3(signature = (source, filename = "<string>", *, prelude = true))]
fn compile(py: Python<'_>, source: &str, filename: &str, prelude: bool) -> PyResult<Program> {
    compile_text(py, source, filename, &base_dir_of(filename), prelude)
}

/// Compiles an ALFA file.
#[pyfunction]
#[pyo3(signature = (path, *, prelude = true))]
fn compile_file(py: Python<'_>, path: PathBuf, prelude: bool) -> PyResult<Program> {
    let source = crate::errors::read_text(&path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = if base.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        base
    };
    compile_text(py, &source, &path.display().to_string(), &base, prelude)
}

/// Prints a program in canonical form.
#[pyfunction]
#[pyo3(name = "format", signature = (source, filename = "<string>"))]
fn format_source(py: Python<'_>, source: &str, filename: &str) -> PyResult<String> {
    alfa::format_source(source, filename).map_err(|e| compile_error(py, &e))
}

/// A compiled ALFA program. Immutable; `instantiate` makes as many runtimes as you need.
#[pyclass(module = "atlantis.alfa", frozen)]
pub struct Program {
    pub(crate) inner: Arc<Compiled>,
}

fn channel_names(c: &Compiled, pick: impl Fn(&alfa::ir::ChannelInfo) -> bool) -> Vec<String> {
    c.lowered
        .channels
        .iter()
        .filter(|ch| pick(ch))
        .map(|ch| ch.name.clone())
        .collect()
}

#[pymethods]
impl Program {
    /// The report: modules, channels, drive graph, operations per cycle, bytes of state.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.inner.report())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// A fresh runtime: every channel at its default, every state variable at its initial value.
    fn instantiate(&self) -> AlfaRuntime {
        AlfaRuntime {
            inner: self.inner.instantiate(),
        }
    }

    /// The program after a pass: "read", "expand" or "lower".
    fn dump(&self, stage: &str) -> PyResult<String> {
        self.inner.dump(stage).ok_or_else(|| {
            PyValueError::new_err(format!(
                "unknown stage `{stage}`; expected one of {}",
                alfa::STAGES.join(", ")
            ))
        })
    }

    /// The main file's name.
    #[getter]
    fn filename(&self) -> String {
        self.inner.filename.clone()
    }

    /// Names of the sensor channels, in definition order.
    #[getter]
    fn sensors(&self) -> Vec<String> {
        channel_names(&self.inner, |c| c.kind == "sensor")
    }

    /// Names of the actuator channels, in definition order.
    #[getter]
    fn actuators(&self) -> Vec<String> {
        channel_names(&self.inner, |c| c.actuator.is_some())
    }

    /// Names of every channel, the clock first.
    #[getter]
    fn channels(&self) -> Vec<String> {
        channel_names(&self.inner, |_| true)
    }

    /// Names of the modules.
    #[getter]
    fn modules(&self) -> Vec<String> {
        self.inner
            .lowered
            .modules
            .iter()
            .map(|m| m.0.clone())
            .collect()
    }

    /// Names of the state variables (`module.variable`).
    #[getter]
    fn state_variables(&self) -> Vec<String> {
        self.inner
            .lowered
            .state_vars
            .iter()
            .map(|s| s.name.clone())
            .collect()
    }

    /// Runs the slow reference interpreter over the checked tree, exactly like
    /// `instantiate().run(sensors, times)`; for testing the compiler, never for control.
    fn run_reference<'py>(
        &self,
        py: Python<'py>,
        sensors: &Bound<'py, PyDict>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let runtime = self.inner.instantiate();
        let batch = Batch::gather(py, &runtime, sensors, times)?;
        let compiled = &self.inner;
        let outputs = py.detach(|| {
            batch.execute(|feeds, times, outputs| compiled.reference_run(feeds, times, outputs))
        });
        batch.results(py, outputs)
    }

    /// The program as one freestanding C99 source file and its header, with the layout of
    /// their structs; `prefix` (a C identifier) names everything, the file's stem by default.
    #[pyo3(signature = (prefix = None))]
    fn to_c(&self, py: Python<'_>, prefix: Option<&str>) -> PyResult<CProgram> {
        let compiled = &self.inner;
        match py.detach(|| compiled.to_c(prefix)) {
            Ok(c) => Ok(CProgram::from(c)),
            Err((e, at)) => Err(c_error(py, &self.inner.filename, &e, at)),
        }
    }

    fn __repr__(&self) -> String {
        let l = &self.inner.lowered;
        format!(
            "<alfa.Program {} : {} modules, {} channels, {} operations per cycle>",
            self.inner.filename,
            l.modules.len(),
            l.channels.len(),
            l.operations_per_cycle()
        )
    }
}

/// One running instance of a program: set sensors, step cycles, read channels.
#[pyclass(name = "Runtime", module = "atlantis.alfa")]
pub struct AlfaRuntime {
    inner: Runtime,
}

pub(crate) fn value_to_python<'py>(py: Python<'py>, v: Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Bit(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Digital(i) => i.into_pyobject(py)?.into_any(),
        Value::Analog(f) => f.into_pyobject(py)?.into_any(),
        Value::Bundle(values, dims, elem) => typed_array(py, values, &dims, &elem)?,
    })
}

/// Slot values as a numpy array of the type's dtype: bool for BIT, int64 for DIGITAL (saturating,
/// NaN as 0, as Rust casts), float64 otherwise.
fn typed_array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
    elem: &Type,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = shape.to_vec();
    Ok(match elem {
        Type::Bit => PyArray1::from_vec(py, values.iter().map(|v| *v != 0.0).collect())
            .reshape(shape)?
            .into_any(),
        Type::Digital => PyArray1::from_vec(py, values.iter().map(|v| *v as i64).collect())
            .reshape(shape)?
            .into_any(),
        _ => PyArray1::from_vec(py, values).reshape(shape)?.into_any(),
    })
}

/// Any number, boolean or array-like as contiguous float64 values.
fn as_floats(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<usize>)> {
    if value.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "expected a number, a boolean or an array of numbers, found a string",
        ));
    }
    let np = py.import("numpy")?;
    let array = np
        .call_method1("asarray", (value, "float64", "C"))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "expected a number, a boolean or an array of numbers: {e}"
            ))
        })?;
    let array: PyReadonlyArrayDyn<'_, f64> = array.extract()?;
    let shape = array.shape().to_vec();
    let values = array
        .as_slice()
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .to_vec();
    Ok((values, shape))
}

fn scalar(py: Python<'_>, value: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    let (values, shape) = as_floats(py, value)?;
    if !shape.is_empty() || values.len() != 1 {
        return Err(PyValueError::new_err(format!(
            "{what} takes one value, found an array of shape {shape:?}"
        )));
    }
    Ok(values[0])
}

#[pymethods]
impl AlfaRuntime {
    /// Supplies a sensor's value (by channel name or interface string); the next cycle latches it.
    fn set_sensor(&mut self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (values, _) = as_floats(py, value)?;
        self.inner.set_sensor(name, &values).map_err(runtime_error)
    }

    /// Sets a parameter channel (`:parameter`); it holds until set again.
    fn set_parameter(
        &mut self,
        py: Python<'_>,
        name: &str,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let v = scalar(py, value, "a parameter")?;
        self.inner.set_parameter(name, v).map_err(runtime_error)
    }

    /// Runs one cycle at clock time `now`, in seconds.
    fn step(&mut self, now: f64) {
        self.inner.step(now)
    }

    /// Reads a channel (name or interface) or a state variable (`"module.variable"`).
    fn read<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        value_to_python(py, self.inner.read(name).map_err(runtime_error)?)
    }

    /// Connects a module from the next cycle on.
    fn enable(&mut self, module: &str) -> PyResult<()> {
        self.inner.enable(module).map_err(runtime_error)
    }

    /// Disconnects a module from the next cycle on; its state holds.
    fn disable(&mut self, module: &str) -> PyResult<()> {
        self.inner.disable(module).map_err(runtime_error)
    }

    /// Whether a module is connected.
    fn is_enabled(&self, module: &str) -> PyResult<bool> {
        self.inner.is_enabled(module).map_err(runtime_error)
    }

    /// Cycles run so far.
    #[getter]
    fn cycles(&self) -> u64 {
        self.inner.cycles()
    }

    /// Runs one cycle per entry of `times`, feeding each sensor in `sensors` its row, and returns
    /// every actuator channel's values after each cycle. Stays in Rust between cycles.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        sensors: &Bound<'py, PyDict>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let batch = Batch::gather(py, &self.inner, sensors, times)?;
        let runtime = &mut self.inner;
        let outputs =
            py.detach(|| batch.execute(|feeds, times, outputs| runtime.run(feeds, times, outputs)));
        batch.results(py, outputs)
    }

    fn __repr__(&self) -> String {
        format!("<alfa.Runtime after {} cycles>", self.inner.cycles())
    }
}

/// A batch of sensor traces checked against a program, ready to run in Rust.
struct Batch {
    times: Vec<f64>,
    inputs: Vec<(usize, Vec<f64>)>,
    actuators: Vec<(usize, Type, String)>,
}

impl Batch {
    fn gather(
        py: Python<'_>,
        runtime: &Runtime,
        sensors: &Bound<'_, PyDict>,
        times: &Bound<'_, PyAny>,
    ) -> PyResult<Batch> {
        let (times, tshape) = as_floats(py, times)?;
        if tshape.len() != 1 {
            return Err(PyValueError::new_err(format!(
                "times must be a one-dimensional array, found shape {tshape:?}"
            )));
        }
        let n = times.len();
        let channels = &runtime.program().channels;
        let mut inputs: Vec<(usize, Vec<f64>)> = Vec::new();
        for (key, value) in sensors.iter() {
            let name: String = key
                .extract()
                .map_err(|_| PyTypeError::new_err("sensor names are strings"))?;
            let index = runtime.sensor_index(&name).map_err(runtime_error)?;
            let (mut values, shape) = as_floats(py, &value)?;
            let ty = &channels[index].ty;
            let ok = shape.first() == Some(&n)
                && match ty {
                    Type::Bundle { dims, .. } => {
                        shape[1..] == dims[..] || (shape.len() == 2 && shape[1] == ty.slots())
                    }
                    _ => shape.len() == 1,
                };
            if !ok {
                let dims = match ty {
                    Type::Bundle { dims, .. } => {
                        dims.iter().map(|d| format!(", {d}")).collect::<String>()
                    }
                    _ => ",".into(),
                };
                return Err(PyValueError::new_err(format!("sensor `{name}` is a {ty}, so its trace has shape ({n}{dims}), found {shape:?}")));
            }
            runtime
                .normalise_batch(index, &mut values)
                .map_err(runtime_error)?;
            inputs.push((index, values));
        }
        let actuators = channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.actuator.is_some())
            .map(|(i, c)| (i, c.ty.clone(), c.name.clone()))
            .collect();
        Ok(Batch {
            times,
            inputs,
            actuators,
        })
    }

    fn execute(
        &self,
        run: impl FnOnce(&[(usize, &[f64])], &[f64], &mut [(usize, Vec<f64>)]),
    ) -> Vec<(usize, Vec<f64>)> {
        let feeds: Vec<(usize, &[f64])> = self
            .inputs
            .iter()
            .map(|(i, v)| (*i, v.as_slice()))
            .collect();
        let mut outputs: Vec<(usize, Vec<f64>)> = self
            .actuators
            .iter()
            .map(|(i, ty, _)| (*i, Vec::with_capacity(self.times.len() * ty.slots())))
            .collect();
        run(&feeds, &self.times, &mut outputs);
        outputs
    }

    fn results<'py>(
        &self,
        py: Python<'py>,
        outputs: Vec<(usize, Vec<f64>)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let result = PyDict::new(py);
        for ((_, values), (_, ty, name)) in outputs.into_iter().zip(&self.actuators) {
            let mut shape = vec![self.times.len()];
            let elem = match ty {
                Type::Bundle { dims, elem } => {
                    shape.extend(dims);
                    (**elem).clone()
                }
                other => other.clone(),
            };
            result.set_item(name, typed_array(py, values, &shape, &elem)?)?;
        }
        Ok(result)
    }
}

/// A refusal of the C back end as an `AlfaSemanticError` with its code and position (the
/// program's file, line 1, when the error has no place in the source, as a bad prefix).
fn c_error(
    py: Python<'_>,
    filename: &str,
    e: &alfa::c_backend::CError,
    at: Option<alfa::source::Location>,
) -> PyErr {
    let (file, line, column) = match &at {
        Some(l) => (l.filename.clone(), l.line, l.column),
        None => (filename.to_string(), 1, 1),
    };
    let message = e.to_string();
    // An error with no place in the source (a bad prefix) names the file but no line.
    let text = match &at {
        Some(_) => format!("{file}:{line}:{column}: error[{}]: {message}", e.code()),
        None => format!("{file}: error[{}]: {message}", e.code()),
    };
    let err = crate::errors::AlfaSemanticError::new_err(text);
    let value = err.value(py);
    let attach = || -> PyResult<()> {
        value.setattr("code", e.code())?;
        value.setattr("filename", &file)?;
        value.setattr("line", line)?;
        value.setattr("column", column)?;
        value.setattr("message", &message)?;
        value.setattr("diagnostics", PyList::empty(py))?;
        Ok(())
    };
    match attach() {
        Ok(()) => err,
        Err(failure) => failure,
    }
}

/// A field of a generated C struct: (ALFA name, C field, offset in doubles, width in doubles).
type CField = (String, String, usize, usize);

fn c_fields(fields: &[alfa::c_backend::Field]) -> Vec<CField> {
    fields
        .iter()
        .map(|f| (f.name.clone(), f.c_name.clone(), f.offset, f.width))
        .collect()
}

/// A program translated to C: `header` (`PREFIX.h`) and `source` (`PREFIX.c`), and where every
/// channel, state variable, module flag, sensor and actuator lives in the structs, as
/// (ALFA name, C field, offset in doubles, width in doubles).
#[pyclass(module = "atlantis.alfa", frozen)]
pub struct CProgram {
    /// The prefix of every C name.
    #[pyo3(get)]
    prefix: String,
    /// The header text.
    #[pyo3(get)]
    header: String,
    /// The source text.
    #[pyo3(get)]
    source: String,
    /// Every channel's output in `PREFIX_state`.
    #[pyo3(get)]
    channels: Vec<CField>,
    /// Every state variable in `PREFIX_state`.
    #[pyo3(get)]
    state_variables: Vec<CField>,
    /// Every module's enable flag in `PREFIX_state`.
    #[pyo3(get)]
    modules: Vec<CField>,
    /// The fields of `PREFIX_sensors`.
    #[pyo3(get)]
    sensors: Vec<CField>,
    /// The fields of `PREFIX_actuators`.
    #[pyo3(get)]
    actuators: Vec<CField>,
    /// Size of `PREFIX_state` in doubles.
    #[pyo3(get)]
    state_doubles: usize,
    /// The `<math.h>` functions the code calls.
    #[pyo3(get)]
    math_functions: Vec<String>,
}

impl From<alfa::c_backend::CProgram> for CProgram {
    fn from(c: alfa::c_backend::CProgram) -> Self {
        CProgram {
            channels: c_fields(&c.channels),
            state_variables: c_fields(&c.state_vars),
            modules: c_fields(&c.modules),
            sensors: c_fields(&c.sensors),
            actuators: c_fields(&c.actuators),
            state_doubles: c.state_doubles,
            math_functions: c.math_functions.iter().map(|f| f.to_string()).collect(),
            prefix: c.prefix,
            header: c.header,
            source: c.source,
        }
    }
}

#[pymethods]
impl CProgram {
    fn __repr__(&self) -> String {
        format!(
            "<alfa.CProgram {}: {} doubles of state, {} sensors, {} actuators>",
            self.prefix,
            self.state_doubles,
            self.sensors.len(),
            self.actuators.len()
        )
    }
}
