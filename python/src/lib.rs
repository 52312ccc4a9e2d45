//! The Python face of preselect (`import preselect`): a thin layer over the library that
//! converts arguments and answers and releases the GIL; every algorithm is the library's.

mod arrays;
mod dataset;
mod errors;
mod network;
mod run;
mod scenario;
mod solver;
mod work;

use pyo3::prelude::*;

#[pymodule]
fn _preselect(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<dataset::Dataset>()?;
    m.add_class::<network::Network>()?;
    m.add_class::<solver::Solver>()?;
    m.add_function(wrap_pyfunction!(dataset::generate, m)?)?;
    m.add_function(wrap_pyfunction!(network::train, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
