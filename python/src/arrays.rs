//! Arrays in: a float64 array of shape (N, cols), C-contiguous. A list converts; an array
//! of another dtype or shape raises `ValueError` naming the argument and the shape expected.

use crate::errors::bad;
use numpy::{PyArray2, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray2, PyUntypedArray};
use numpy::{PyUntypedArrayMethods, dtype};
use preselect::solve::MAX_COORDINATE;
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
    let array = contiguous.cast_into::<PyArray2<f64>>()?.readonly();
    // NaN and inf have no answer: the CLI refuses them, and so does every front end.
    if let Some((i, row)) = array
        .as_array()
        .rows()
        .into_iter()
        .enumerate()
        .find(|(_, r)| !r.iter().all(|v| v.is_finite()))
    {
        return Err(bad(format!(
            "{name}: row {i} is not finite: {}",
            tuple(row.iter())
        )));
    }
    Ok(array)
}

/// Values as Python prints a tuple of floats: `(nan, 1.0)`.
fn tuple<'a>(values: impl Iterator<Item = &'a f64>) -> String {
    let repr = |v: f64| {
        if v.is_nan() {
            "nan".to_string()
        } else if v.is_infinite() {
            if v > 0.0 { "inf" } else { "-inf" }.to_string()
        } else {
            format!("{v:?}")
        }
    };
    let all: Vec<String> = values.map(|v| repr(*v)).collect();
    format!("({})", all.join(", "))
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map_or_else(|_| "an object".into(), |n| format!("a {n}"))
}

/// `value` as (x, y) points, for the argument `name` (see [`rows`]), each coordinate at most
/// the solver's largest magnitude, as the CLI's targets and path.
pub fn points_in<'py>(
    py: Python<'py>,
    name: &str,
    value: &Bound<'py, PyAny>,
) -> PyResult<Vec<[f64; 2]>> {
    let points: Vec<[f64; 2]> = rows(py, name, value, 2)?
        .as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1]])
        .collect();
    if let Some((i, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| p[0].abs().max(p[1].abs()) > MAX_COORDINATE)
    {
        return Err(bad(format!(
            "{name}: row {i} is beyond the largest coordinate magnitude {MAX_COORDINATE:e}: {}",
            tuple(p.iter())
        )));
    }
    Ok(points)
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
