//! The library's errors as Python exceptions: bad input (what the CLI exits 2 for) is
//! `ValueError`, a failure of the work is `RuntimeError`; an option the library refused is
//! named as Python spells it (`threads=99: ...`), the rest in the library's words.

use preselect::error::{Classified, Opt, OptionError};
use pyo3::PyErr;
use pyo3::exceptions::{PyRuntimeError, PyValueError};

/// Bad input as `ValueError`, anything else as `RuntimeError`.
pub fn classified<E: Classified + std::fmt::Display>(e: E) -> PyErr {
    if let Some(o) = e.option() {
        refused(&o)
    } else if e.is_bad_input() {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// The keyword argument (or parameter) that carries an option the library checks.
pub fn arg(o: Opt) -> &'static str {
    match o {
        Opt::Threads => "threads",
        Opt::Runs => "runs",
        Opt::Hidden => "hidden",
        Opt::Epochs => "epochs",
        Opt::PositionEpochs => "position_epochs",
        Opt::PositionWeight => "position_weight",
        Opt::ClearanceWeight => "clearance_weight",
        Opt::ClearanceMargin => "clearance_margin",
        Opt::Methods => "methods",
        Opt::Validation => "validation",
        Opt::AreaTargets => "area_targets",
        Opt::NearPath => "near_path",
        Opt::OutFolder | Opt::OutFile => "out",
        Opt::Path => "points",
        Opt::Seconds => "seconds",
        Opt::Repeats => "repeats",
    }
}

/// An option the library refused, as `ValueError` in Python's words (`runs=0: ...`).
pub fn refused(e: &OptionError) -> PyErr {
    PyValueError::new_err(e.spelled(arg(e.option), "="))
}

/// A failure of the work (the library says so by giving it no [`Classified`]).
pub fn failure(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// Bad input, in the CLI's words.
pub fn bad(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
