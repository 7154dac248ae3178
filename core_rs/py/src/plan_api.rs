//! The task planner's fuel-free relaxation (`atlantis-plan`), a bound for the exact search.

use plan::{Problem, Quarry, RelaxError, Relaxation};
use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError, PyValueError};
use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FuelFreeRelaxation>()?;
    Ok(())
}

fn err(e: &RelaxError) -> PyErr {
    match e {
        RelaxError::TooLarge { .. } => PyMemoryError::new_err(e.to_string()),
        RelaxError::Interrupted => PyKeyboardInterrupt::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The least seconds to finish from every situation of the task planner's problem with fuel
/// left out, by dynamic programming, remembered: a lower bound for the exact search.
#[pyclass(module = "atlantis._core", unsendable)]
pub struct FuelFreeRelaxation {
    inner: Relaxation,
}

#[pymethods]
impl FuelFreeRelaxation {
    #[new]
    #[pyo3(signature = (travel, start, home, quarries, sites, group_dest, group_colour, home_dest, dests, storage, durations, need, limit, guided=true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        travel: Vec<Vec<u32>>,
        start: usize,
        home: usize,
        quarries: Vec<(usize, Vec<usize>, Option<u32>)>,
        sites: Vec<(usize, usize)>,
        group_dest: Vec<usize>,
        group_colour: Vec<usize>,
        home_dest: usize,
        dests: usize,
        storage: u32,
        durations: (u32, u32, u32),
        need: Vec<u32>,
        limit: usize,
        guided: bool,
    ) -> PyResult<Self> {
        let problem = Problem {
            travel,
            start,
            home,
            quarries: quarries
                .into_iter()
                .map(|(place, groups, stock)| Quarry {
                    place,
                    groups,
                    stock,
                })
                .collect(),
            sites,
            group_dest,
            group_colour,
            home_dest,
            dests,
            storage,
            collect: durations.0,
            deliver: durations.1,
            refuel: durations.2,
            need,
        };
        let mut inner = Relaxation::guided(problem, limit, guided).map_err(|e| err(&e))?;
        // The programme runs detached from the interpreter, so Ctrl-C is looked for here: a
        // signal handler that raises stops it (the search keeps its best plan so far).
        inner.stop_when(Box::new(|| {
            Python::attach(|py| py.check_signals().is_err())
        }));
        Ok(FuelFreeRelaxation { inner })
    }

    /// Seconds to finish at least from a situation, or None if it cannot finish: exact below
    /// ``budget``, else a bound of at least ``budget`` (the search cut where it cannot come in
    /// under it, so a small budget is cheap).
    #[pyo3(signature = (at, need, load, stock, budget=None))]
    fn value(
        &mut self,
        py: Python<'_>,
        at: usize,
        need: Vec<u32>,
        load: Vec<u32>,
        stock: Vec<u32>,
        budget: Option<u32>,
    ) -> PyResult<Option<u32>> {
        let inner = &mut self.inner;
        let budget = budget.unwrap_or(plan::relaxed::UNREACHABLE);
        let v = py
            .detach(|| inner.bounded_value(at, &need, &load, &stock, budget))
            .map_err(|e| err(&e))?;
        Ok((v != plan::relaxed::UNREACHABLE).then_some(v))
    }

    /// Give up (as past the limit of situations) after this many seconds from now.
    fn give_up_after(&mut self, seconds: f64) {
        self.inner.give_up_after(seconds);
    }

    /// How many situations are remembered.
    #[getter]
    fn states(&self) -> usize {
        self.inner.states()
    }
}
