//! Arrays in: a float64 array of shape (N, cols), C-contiguous. A list converts; an array
//! of another dtype or shape raises `ValueError` naming the argument and the shape expected.

use crate::errors::bad;
use numpy::{PyArray2, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray2, PyUntypedArray};
use numpy::{PyUntypedArrayMethods, dtype};
use pyo3::prelude::*;

/// `value` as rows of `cols` float64 values, for the argument `name`.
pub fn rows<'py>(
    py: Python<'py>,
    name: &str,
    value: &Bound<'py, PyAny>,
    cols: usize,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let expected = format!("{name}: expected a float64 array of shape (N, {cols})");
    let np = py.import("numpy")?;
    let array = match value.cast::<PyUntypedArray>() {
        Ok(a) => {
            if !a.dtype().is_equiv_to(&dtype::<f64>(py)) {
                return Err(bad(format!(
                    "{expected}, got a {} array of shape {:?} (convert it with .astype(numpy.float64))",
                    a.dtype().str()?,
                    a.shape()
                )));
            }
            a.clone().into_any()
        }
        Err(_) => np
            .call_method1("asarray", (value, "float64"))
            .map_err(|_| bad(format!("{expected}, got {}", type_name(value))))?,
    };
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != cols {
        return Err(bad(format!("{expected}, got shape {shape:?}")));
    }
    let contiguous = np.call_method1("ascontiguousarray", (array,))?;
    Ok(contiguous.cast_into::<PyArray2<f64>>()?.readonly())
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map_or_else(|_| "an object".into(), |n| format!("a {n}"))
}

/// `value` as (x, y) points, for the argument `name` (see [`rows`]).
pub fn points_in<'py>(
    py: Python<'py>,
    name: &str,
    value: &Bound<'py, PyAny>,
) -> PyResult<Vec<[f64; 2]>> {
    Ok(rows(py, name, value, 2)?
        .as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1]])
        .collect())
}

/// A (N, cols) float64 array of `values` (row after row).
pub fn matrix<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = values.len().checked_div(cols).unwrap_or(0);
    let a = numpy::ndarray::Array2::from_shape_vec((rows, cols), values)
        .map_err(|e| bad(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}
