//! `preselect.Scenario`: the library's scenario, loaded and validated by it.

use crate::errors::{bad, classified};
use numpy::{PyArray1, PyArray2};
use preselect::scenario::{BUILTIN_NAMES, Scenario as Inner, ScenarioError, builtin};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// A manipulator, its working area, obstacles and path, with the method's settings.
///
/// Build one with `Scenario.builtin(name)` or `Scenario.from_toml(path_or_text)`; a
/// scenario that does not validate raises `ValueError` with the CLI's message.
#[pyclass(module = "preselect", frozen)]
#[derive(Clone)]
pub struct Scenario {
    pub inner: Inner,
}

#[pymethods]
impl Scenario {
    /// A built-in scenario by name (`Scenario.builtin_names()` lists them).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        builtin(name).map(|inner| Self { inner }).ok_or_else(|| {
            bad(format!(
                "`{name}` is not a built-in scenario ({})",
                BUILTIN_NAMES.join(", ")
            ))
        })
    }

    /// The names `Scenario.builtin` takes.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        BUILTIN_NAMES.to_vec()
    }

    /// A scenario from a TOML file (a `str` naming an existing file, or an
    /// `os.PathLike`) or from TOML text.
    #[staticmethod]
    fn from_toml(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let inner = if let Ok(text) = source.cast::<PyString>() {
            let text: String = text.extract()?;
            let text = text.as_str();
            let path = std::path::Path::new(text);
            if !text.contains('\n') && path.is_file() {
                Inner::from_file(path)
            } else if text.contains('=') || text.contains('[') {
                Inner::from_toml_str(text)
            } else {
                Err(ScenarioError::Io(format!(
                    "`{text}` is neither an existing file nor TOML text"
                )))
            }
        } else {
            let path: PathBuf = source
                .extract()
                .map_err(|_| bad("source: expected a path (str or os.PathLike) or TOML text"))?;
            Inner::from_file(&path)
        };
        inner.map(|inner| Self { inner }).map_err(classified)
    }

    /// TOML with every default made explicit; `Scenario.from_toml` loads it back.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// One line on what it is.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// Link lengths, base to end point.
    #[getter]
    fn links(&self) -> Vec<f64> {
        self.inner.arm.links.clone()
    }

    /// Number of links (and joints, and network outputs).
    #[getter]
    fn n_links(&self) -> usize {
        self.inner.n_links()
    }

    /// Joint limits in radians, one per joint: joint i keeps |beta_i| <= limits[i].
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.limits_rad())
    }

    /// The working area: {"x": (min, max), "y": (min, max), "tile": side}.
    #[getter]
    fn area<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let a = &self.inner.area;
        let d = PyDict::new(py);
        d.set_item("x", (a.x[0], a.x[1]))?;
        d.set_item("y", (a.y[0], a.y[1]))?;
        d.set_item("tile", a.tile)?;
        Ok(d)
    }

    /// Each obstacle's vertices, counter-clockwise, as a (k, 2) float64 array.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        self.inner
            .polygons()
            .iter()
            .map(|v| points(py, v))
            .collect()
    }

    /// The path's polyline, (P, 2) float64 (P = 0 where the scenario has none).
    #[getter]
    fn path<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        points(py, &self.inner.path)
    }

    /// The sampling seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.sampling.seed
    }

    /// Name, arm, area, obstacles and path in one line.
    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Scenario('{}': {} links of total length {}, area x {:?} y {:?}, tile {}, {} obstacles, path of {} points)",
            s.name,
            s.n_links(),
            s.reach(),
            s.area.x,
            s.area.y,
            s.area.tile,
            s.obstacles.len(),
            s.path.len()
        )
    }
}

/// A polyline as a (k, 2) float64 array.
pub fn points<'py>(py: Python<'py>, v: &[[f64; 2]]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    numpy::ndarray::Array2::from_shape_vec((v.len(), 2), flat)
        .map_err(|e| bad(e.to_string()))
        .map(|a| PyArray2::from_owned_array(py, a))
}
