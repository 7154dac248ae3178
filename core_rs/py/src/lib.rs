//! `atlantis._core`: the compiled half of ATLANTIS. Users import `atlantis.alfa`, which
//! re-exports what is here; nothing below is a public name of its own.

mod alfa_api;
mod corridor_api;
mod errors;
mod facts_api;
mod nav_api;
mod plan_api;
mod sexp_api;
mod sim_api;
mod vision_api;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    alfa_api::register(m)?;
    sim_api::register(m)?;
    sexp_api::register(m)?;
    facts_api::register(m)?;
    nav_api::register(m)?;
    vision_api::register(m)?;
    corridor_api::register(m)?;
    plan_api::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
