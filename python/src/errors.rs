//! The library's errors as Python exceptions: bad input (what the CLI exits 2 for) is
//! `ValueError`, a failure of the work is `RuntimeError`; the message is the CLI's.

use preselect::error::Classified;
use pyo3::PyErr;
use pyo3::exceptions::{PyRuntimeError, PyValueError};

/// Bad input as `ValueError`, anything else as `RuntimeError`.
pub fn classified<E: Classified + std::fmt::Display>(e: E) -> PyErr {
    if e.is_bad_input() {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// A failure of the work (the library says so by giving it no [`Classified`]).
pub fn failure(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// Bad input, in the CLI's words.
pub fn bad(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
