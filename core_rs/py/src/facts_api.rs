//! The fact database and its compiled logic queries: `atlantis.facts`.

use crate::errors::fact_error;
use facts::value::FastMap;
use facts::{FactError, Sym, Value};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::collections::HashMap;
use std::sync::Arc;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FactBase>()?;
    m.add_class::<Query>()?;
    m.add_function(wrap_pyfunction!(compile_query, m)?)?;
    Ok(())
}

/// Compiled queries kept by a FactBase for `query` and `holds` on text; cleared when it fills.
const CACHE_LIMIT: usize = 4096;

/// The shared fact database: ground facts with time stamps and optional lifetimes.
#[pyclass(module = "atlantis.facts")]
pub struct FactBase {
    db: facts::FactBase,
    cache: HashMap<String, Arc<facts::Query>>,
}

/// A query compiled once, to evaluate many times against any FactBase.
#[pyclass(module = "atlantis.facts", frozen)]
pub struct Query {
    q: Arc<facts::Query>,
}

fn err(py: Python<'_>, e: &FactError) -> PyErr {
    fact_error(py, e)
}

fn compile(py: Python<'_>, text: &str, filename: &str) -> PyResult<Arc<facts::Query>> {
    facts::Query::compile(text, filename)
        .map(Arc::new)
        .map_err(|e| err(py, &e))
}

/// Converts values to Python, each symbol's name made once per call.
struct Converter<'py> {
    py: Python<'py>,
    names: FastMap<Sym, Bound<'py, PyString>>,
}

impl<'py> Converter<'py> {
    fn new(py: Python<'py>) -> Self {
        Converter {
            py,
            names: FastMap::default(),
        }
    }

    fn value(&mut self, v: Value) -> PyResult<Bound<'py, PyAny>> {
        Ok(match v {
            Value::Sym(s) | Value::Str(s) => {
                let py = self.py;
                self.names
                    .entry(s)
                    .or_insert_with(|| PyString::new(py, &s.name()))
                    .clone()
                    .into_any()
            }
            Value::Int(i) => i.into_pyobject(self.py)?.into_any(),
            Value::Real(r) => PyFloat::new(self.py, r).into_any(),
        })
    }

    fn row(
        &mut self,
        keys: &[Bound<'py, PyString>],
        row: &[Value],
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(self.py);
        for (k, v) in keys.iter().zip(row) {
            d.set_item(k, self.value(*v)?)?;
        }
        Ok(d)
    }
}

fn keys<'py>(py: Python<'py>, q: &facts::Query) -> Vec<Bound<'py, PyString>> {
    q.variables().iter().map(|n| PyString::new(py, n)).collect()
}

fn solutions<'py>(
    py: Python<'py>,
    q: &facts::Query,
    db: &facts::FactBase,
    now: f64,
) -> PyResult<Bound<'py, PyList>> {
    let keys = keys(py, q);
    let mut conv = Converter::new(py);
    let out = PyList::empty(py);
    let mut failure = None;
    q.for_each(db, now, |row| {
        match conv.row(&keys, row).and_then(|d| out.append(d)) {
            Ok(()) => true,
            Err(e) => {
                failure = Some(e);
                false
            }
        }
    });
    match failure {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

fn first<'py>(
    py: Python<'py>,
    q: &facts::Query,
    db: &facts::FactBase,
    now: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    match q.first(db, now) {
        Some(row) => Ok(Some(Converter::new(py).row(&keys(py, q), &row)?)),
        None => Ok(None),
    }
}

/// A Python atom as a fact's value: str is a symbol (folded to lower case, as the reader
/// folds symbols), int an integer, float a real.
fn atom(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(
            "a fact holds symbols, numbers and strings, not booleans",
        ));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        let s = s.to_str()?.to_lowercase();
        if s.starts_with('?') || s == "_" || s.is_empty() {
            return Err(PyValueError::new_err(format!(
                "expected a symbol, number or string, found {s:?}: a fact is ground"
            )));
        }
        return Ok(Value::sym(&s));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(Value::Int(obj.extract::<i64>()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::Real(obj.extract::<f64>()?));
    }
    Err(PyTypeError::new_err(format!(
        "a fact holds str, int and float values, not {}",
        obj.get_type().name()?
    )))
}

fn tuple_fact(t: &Bound<'_, PyTuple>) -> PyResult<(Sym, Vec<Value>)> {
    let mut items = t.iter();
    let pred =
        match items.next().map(|p| atom(&p)) {
            Some(Ok(Value::Sym(s))) => s,
            Some(Err(e)) => return Err(e),
            _ => return Err(PyValueError::new_err(
                "a fact tuple starts with its predicate, a str: (\"at\", \"robot\", \"home-base\")",
            )),
        };
    if facts::query::RESERVED.contains(&&*pred.name()) {
        return Err(PyValueError::new_err(format!(
            "`{}` is a word of the query language and cannot be a fact's predicate",
            pred.name()
        )));
    }
    let args = items.map(|a| atom(&a)).collect::<PyResult<Vec<_>>>()?;
    Ok((pred, args))
}

#[pymethods]
impl FactBase {
    #[new]
    fn new() -> Self {
        FactBase {
            db: facts::FactBase::new(),
            cache: HashMap::new(),
        }
    }

    /// Asserts facts at `time`: text with one or more forms, a tuple, or a list of tuples.
    /// Re-asserting a stored fact refreshes its time stamp and lifetime. Returns how many.
    #[pyo3(signature = (text_or_terms, time = 0.0, lifetime = None))]
    fn assert_fact(
        &mut self,
        py: Python<'_>,
        text_or_terms: &Bound<'_, PyAny>,
        time: f64,
        lifetime: Option<f64>,
    ) -> PyResult<usize> {
        if let Ok(text) = text_or_terms.cast::<PyString>() {
            return self
                .db
                .assert_text(text.to_str()?, "<facts>", time, lifetime)
                .map_err(|e| err(py, &e));
        }
        let mut parsed = Vec::new();
        if let Ok(t) = text_or_terms.cast::<PyTuple>() {
            parsed.push(tuple_fact(t)?);
        } else if let Ok(list) = text_or_terms.cast::<PyList>() {
            for item in list.iter() {
                let t = item.cast::<PyTuple>().map_err(|_| {
                    PyTypeError::new_err(
                        "a list of facts holds tuples such as (\"at\", \"robot\", \"home\")",
                    )
                })?;
                parsed.push(tuple_fact(t)?);
            }
        } else {
            return Err(PyTypeError::new_err(
                "assert_fact takes fact text, a tuple, or a list of tuples",
            ));
        }
        let n = parsed.len();
        for (pred, args) in parsed {
            self.db
                .assert(pred, args, time, lifetime)
                .map_err(|e| err(py, &e))?;
        }
        Ok(n)
    }

    /// Removes every fact matching one pattern (`(at ?who home-base)`); returns how many.
    fn retract(&mut self, py: Python<'_>, pattern: &str) -> PyResult<usize> {
        self.db
            .retract_text(pattern, "<pattern>")
            .map_err(|e| err(py, &e))
    }

    /// Every solution of the query at `now`, as dicts from variable name (without `?`) to value.
    #[pyo3(signature = (query, now = 0.0))]
    fn query<'py>(
        &mut self,
        py: Python<'py>,
        query: &str,
        now: f64,
    ) -> PyResult<Bound<'py, PyList>> {
        let q = self.cached(py, query)?;
        solutions(py, &q, &self.db, now)
    }

    /// Whether the query has a solution at `now`.
    #[pyo3(signature = (query, now = 0.0))]
    fn holds(&mut self, py: Python<'_>, query: &str, now: f64) -> PyResult<bool> {
        let q = self.cached(py, query)?;
        Ok(q.holds(&self.db, now))
    }

    /// Compiles a query once, to evaluate many times.
    #[pyo3(signature = (query, filename = "<query>"))]
    fn compile(&self, py: Python<'_>, query: &str, filename: &str) -> PyResult<Query> {
        Ok(Query {
            q: compile(py, query, filename)?,
        })
    }

    /// The stored facts printed, in insertion order; only the live ones when `now` is given.
    #[pyo3(signature = (now = None))]
    fn facts(&self, now: Option<f64>) -> Vec<String> {
        self.db.facts(now).map(|f| f.to_string()).collect()
    }

    /// Drops every fact that is stale at `now`; returns how many.
    fn expire(&mut self, now: f64) -> usize {
        self.db.expire(now)
    }

    /// Drops every fact.
    fn clear(&mut self) {
        self.db.clear();
    }

    /// A number that changes whenever a change of the facts can alter some query's answer; while
    /// it stays, an answer changes only when time passes `next_expiry`.
    #[getter]
    fn generation(&self) -> u64 {
        self.db.generation()
    }

    /// Like `generation`, for the queries that read only these predicates: it changes whenever
    /// a change of their facts can alter such a query's answer, and not for other predicates'.
    #[pyo3(signature = (*predicates))]
    fn generation_of(&self, predicates: Vec<String>) -> u64 {
        let syms: Vec<Sym> = predicates
            .iter()
            .map(|p| facts::value::intern(&p.to_lowercase()))
            .collect();
        self.db.generation_of(&syms)
    }

    /// The earliest expiry at or after `now` of a stored fact (inf when none expires): with the
    /// same `generation`, every query answers at any time up to it as it answers at `now`.
    fn next_expiry(&self, now: f64) -> f64 {
        self.db.next_expiry(now)
    }

    fn __len__(&self) -> usize {
        self.db.len()
    }

    fn __repr__(&self) -> String {
        format!("<FactBase of {} facts>", self.db.len())
    }
}

impl FactBase {
    fn cached(&mut self, py: Python<'_>, text: &str) -> PyResult<Arc<facts::Query>> {
        if let Some(q) = self.cache.get(text) {
            return Ok(q.clone());
        }
        let q = compile(py, text, "<query>")?;
        if self.cache.len() >= CACHE_LIMIT {
            self.cache.clear();
        }
        self.cache.insert(text.to_string(), q.clone());
        Ok(q)
    }
}

#[pymethods]
impl Query {
    /// Every solution at `now`, as dicts from variable name (without `?`) to value.
    #[pyo3(signature = (db, now = 0.0))]
    fn solutions<'py>(
        &self,
        py: Python<'py>,
        db: PyRef<'_, FactBase>,
        now: f64,
    ) -> PyResult<Bound<'py, PyList>> {
        solutions(py, &self.q, &db.db, now)
    }

    /// Whether the query has a solution at `now` (stops at the first).
    #[pyo3(signature = (db, now = 0.0))]
    fn holds(&self, db: PyRef<'_, FactBase>, now: f64) -> bool {
        self.q.holds(&db.db, now)
    }

    /// The first solution at `now`, or None.
    #[pyo3(signature = (db, now = 0.0))]
    fn first<'py>(
        &self,
        py: Python<'py>,
        db: PyRef<'_, FactBase>,
        now: f64,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        first(py, &self.q, &db.db, now)
    }

    /// The variables every solution binds, in order of first appearance, without `?`.
    #[getter]
    fn variables(&self) -> Vec<String> {
        self.q.variables().to_vec()
    }

    /// The text the query was compiled from.
    #[getter]
    fn text(&self) -> String {
        self.q.text().to_string()
    }

    fn __repr__(&self) -> String {
        format!("<Query {}>", self.q.text())
    }
}

/// Compiles a query once, to evaluate many times against any FactBase.
#[pyfunction]
#[pyo3(signature = (query, filename = "<query>"))]
fn compile_query(py: Python<'_>, query: &str, filename: &str) -> PyResult<Query> {
    Ok(Query {
        q: compile(py, query, filename)?,
    })
}
