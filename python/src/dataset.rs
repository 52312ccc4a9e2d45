//! `preselect.generate` and `preselect.Dataset`: the library's generation, and its
//! `dataset.csv` held as the very bytes the CLI writes.

use crate::arrays::matrix;
use crate::errors::{bad, classified, failure};
use crate::scenario::Scenario;
use crate::work;
use numpy::{PyArray1, PyArray2};
use preselect::generate::summary::GenerationSummary;
use preselect::nn::Dataset as Rows;
use preselect::sampling::{Backend, BackendChoice};
use pyo3::exceptions::PyFileNotFoundError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// A preselected training set: one row per kept sample, tiles row-major, best first.
///
/// `xy` (N, 2) end points, `angles` (N, n) joint angles in radians, `tile` (N, 2) the
/// tile's column and row, `fitness` (N,), and, for a generated one, `summary`.
#[pyclass(module = "preselect", frozen)]
pub struct Dataset {
    pub rows: Rows,
    csv: Vec<u8>,
    /// The generation's summary (JSON), as summary.json reports it.
    summary: Option<String>,
}

#[pymethods]
impl Dataset {
    /// The end points, (N, 2) float64.
    #[getter]
    fn xy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, self.rows.inputs.iter().flatten().copied().collect(), 2)
    }

    /// The joint angles in radians, (N, n) float64.
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, self.rows.targets.clone(), self.rows.outputs)
    }

    /// Each row's tile as (column, row), (N, 2) int64.
    #[getter]
    fn tile<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let flat: Vec<i64> = self
            .rows
            .tiles
            .iter()
            .flatten()
            .map(|&v| v as i64)
            .collect();
        let a = numpy::ndarray::Array2::from_shape_vec((self.rows.tiles.len(), 2), flat)
            .map_err(|e| bad(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// Each row's fitness, (N,) float64.
    #[getter]
    fn fitness<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.rows.fitness)
    }

    /// What the generation reported (summary.json's fields); None for a dataset read
    /// from a file.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.summary
            .as_ref()
            .map(|s| py.import("json")?.call_method1("loads", (s,)))
            .transpose()
    }

    /// Joints per row.
    #[getter]
    fn n_links(&self) -> usize {
        self.rows.outputs
    }

    /// Rows.
    fn __len__(&self) -> usize {
        self.rows.rows()
    }

    /// Rows, joints and tiles.
    fn __repr__(&self) -> String {
        format!(
            "Dataset({} rows, {} joints, {} tiles)",
            self.rows.rows(),
            self.rows.outputs,
            {
                let mut t = self.rows.tiles.clone();
                t.sort_unstable();
                t.dedup();
                t.len()
            }
        )
    }

    /// Writes `dataset.csv`: the same bytes as the CLI's, whole or not at all (a FIFO or
    /// a device in place); a folder, a socket or a dangling link raises `ValueError`.
    /// Without the GIL: a FIFO blocks until its reader opens it, which may be a thread.
    fn to_csv(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let csv = &self.csv;
        py.detach(|| preselect::io::write_atomic(&path, csv))
            .map_err(|e| {
                let message = format!("writing {}: {e}", path.display());
                match e.kind() {
                    std::io::ErrorKind::InvalidInput => bad(message),
                    _ => failure(message),
                }
            })
    }

    /// Reads a `dataset.csv` the CLI (or `to_csv`) wrote.
    #[staticmethod]
    fn from_csv(path: PathBuf) -> PyResult<Self> {
        let csv = std::fs::read(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(format!("{}: no such file", path.display()))
            } else {
                bad(format!("cannot read {}: {e}", path.display()))
            }
        })?;
        let rows = Rows::parse(&csv, &path.display().to_string()).map_err(classified)?;
        Ok(Self {
            rows,
            csv,
            summary: None,
        })
    }
}

/// The sampling executor a `backend=` names.
pub fn backend_choice(name: &str) -> PyResult<BackendChoice> {
    match name {
        "auto" => Ok(BackendChoice::Auto),
        "gpu" => Ok(BackendChoice::Gpu),
        "cpu" => Ok(BackendChoice::Cpu),
        _ => Err(bad(format!("backend: `{name}` is none of auto, gpu, cpu"))),
    }
}

/// `threads=` (None or 0: one per core), at most the library's cap, checked before any work.
pub fn threads(threads: Option<usize>) -> PyResult<usize> {
    preselect::sampling::check_threads(threads.unwrap_or(0)).map_err(classified)
}

/// The scenario with `seed` as its sampling seed, where one is given.
pub fn seeded(scenario: &Scenario, seed: Option<u64>) -> preselect::scenario::Scenario {
    let mut s = scenario.inner.clone();
    if let Some(seed) = seed {
        s.sampling.seed = seed;
    }
    s
}

/// Samples, smooths, refines and selects the training set of `scenario`, as
/// `preselect generate` does (same rows for the same scenario and seed).
///
/// backend: "auto" (a hardware GPU if there is one, else the CPU), "gpu" (any adapter,
/// software ones included) or "cpu". seed: the sampling seed (default: the scenario's).
/// threads: CPU sampler threads (default: all cores). progress: True for a progress bar
/// (tqdm if installed, else lines on stderr), or an object with start/advance/finish/note.
/// Ctrl-C stops it within a fraction of a second with KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (scenario, backend = "auto", seed = None, threads = None, progress = None))]
pub fn generate(
    py: Python<'_>,
    scenario: &Scenario,
    backend: &str,
    seed: Option<u64>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Dataset> {
    let choice = backend_choice(backend)?;
    let threads = self::threads(threads)?;
    let s = seeded(scenario, seed);
    let sink = work::sink(py, progress)?;
    let out = work::run(py, sink, |p| {
        let mut backend = Backend::choose(choice, threads, p).map_err(failure)?;
        let g = preselect::generate::generate(&s, &mut backend, p).map_err(failure)?;
        if let Some(why) = backend.take_fallback() {
            p.note(&format!("warning: {why}; continued on the CPU"));
        }
        let csv = preselect::dataset::dataset_csv(&g, s.n_links()).into_bytes();
        let summary = serde_json::Value::Object(GenerationSummary::of(&g, &s).json_fields());
        Ok::<_, PyErr>((csv, summary.to_string()))
    })??;
    let (csv, summary) = out;
    let rows = Rows::parse(&csv, "dataset.csv").map_err(classified)?;
    Ok(Dataset {
        rows,
        csv,
        summary: Some(summary),
    })
}
