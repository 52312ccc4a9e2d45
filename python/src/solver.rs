//! `preselect.Solver`: the library's solver (the network's pose made exact and feasible),
//! its answers as dicts of numpy arrays.

use crate::arrays::{matrix, points_in};
use crate::dataset::Dataset;
use crate::errors::{bad, classified};
use crate::network::Network;
use crate::scenario::{Scenario, points};
use crate::work;
use numpy::PyArray1;
use preselect::error::Num;
use preselect::solve::{
    MAX_TARGETS, PathSolution, Solution, SolveError, SolveOptions, Solver as Inner,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Targets per batch between two looks for Ctrl-C.
const BATCH: usize = 8192;

/// Inverse kinematics from a trained network: for each target a pose that reaches it
/// exactly and breaks no rule (joint limits, self-crossing, obstacles, approach from
/// above), with a status saying what became of it.
///
/// `Solver.from_run(dir)` takes a folder `preselect run` wrote (its network, scenario and
/// rows); `Solver(network, scenario, dataset=None)` any network, with the rows it was
/// trained on if there are some (without them the covered area is every active tile in
/// reach). seed keys the random restarts; restarts bounds them.
#[pyclass(module = "preselect", frozen)]
pub struct Solver {
    inner: Inner,
}

fn options(seed: u64, restarts: usize) -> SolveOptions {
    SolveOptions {
        seed,
        restarts,
        ..SolveOptions::default()
    }
}

#[pymethods]
impl Solver {
    #[new]
    #[pyo3(signature = (network, scenario, dataset = None, seed = 1, restarts = 20))]
    fn new(
        network: &Network,
        scenario: &Scenario,
        dataset: Option<&Dataset>,
        seed: u64,
        restarts: usize,
    ) -> PyResult<Self> {
        let rows = dataset.map(|d| &d.rows);
        Inner::new(
            network.net.clone(),
            scenario.inner.clone(),
            rows,
            options(seed, restarts),
        )
        .map(|inner| Self { inner })
        .map_err(classified)
    }

    /// The solver of a folder `preselect run` wrote: the network it chose, its scenario
    /// and its kept rows.
    #[staticmethod]
    #[pyo3(signature = (dir, seed = 1, restarts = 20))]
    fn from_run(dir: PathBuf, seed: u64, restarts: usize) -> PyResult<Self> {
        Inner::from_run(&dir, options(seed, restarts))
            .map(|inner| Self { inner })
            .map_err(classified)
    }

    /// The scenario it solves for.
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            inner: self.inner.scenario().clone(),
        }
    }

    /// Solves each target of `xy` ((N, 2) float64), in parallel, GIL released.
    ///
    /// Returns a dict of arrays, one entry per target: `angles` (N, n) the pose, `network`
    /// (N, n) the network's own pose, `error` (N,) the end point's distance from the
    /// target, `status` (N,) str (exact, exact-but-infeasible, unreachable,
    /// outside-covered-area, no-feasible-pose-found), `method` (N,) str (the step that gave
    /// the pose: network, feasible-readjust, tile-rows, restart; "" where none),
    /// `iterations` (N,) int64, and `violations`, a list of the rules each pose breaks.
    fn solve<'py>(&self, py: Python<'py>, xy: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let targets = points_in(py, "xy", xy)?;
        if targets.len() > MAX_TARGETS {
            return Err(bad(format!(
                "xy: {} targets, at most {MAX_TARGETS} in one call; solve them in parts",
                targets.len()
            )));
        }
        let inner = &self.inner;
        let answers = work::run(py, None, |p| {
            let mut out = Vec::with_capacity(targets.len());
            for chunk in targets.chunks(BATCH) {
                if p.cancelled() {
                    break;
                }
                out.extend(inner.solve(chunk));
            }
            out
        })?;
        let all: Vec<&Solution> = answers.iter().collect();
        solutions(py, &all, self.inner.scenario().n_links())
    }

    /// Walks the polyline `points` ((P, 2) float64) in steps of at most `step`, each point
    /// warm-started from the previous exact pose, and reports every seam.
    ///
    /// Returns `solve`'s dict for the dense points, plus `xy` (M, 2) the points, `segment`
    /// (M,) int64 (1-based), `step_deg` (M,) the largest joint change from the previous
    /// point, and `seams`: a list of dicts (segment, point, points, target, step_deg,
    /// reason) where the pose changes family or turns faster than the continuity bound.
    #[pyo3(signature = (points, step = 0.5))]
    fn solve_path<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        step: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let polyline = points_in(py, "points", points)?;
        let inner = &self.inner;
        let path =
            work::run(py, None, |_| inner.solve_path(&polyline, step))?.map_err(|e| match e {
                SolveError::Step { step, rule } => bad(format!("step={}: {rule}", Num(step))),
                e => classified(e),
            })?;
        path_dict(py, &path, self.inner.scenario().n_links())
    }
}

/// `solve`'s dict of arrays.
fn solutions<'py>(py: Python<'py>, s: &[&Solution], n: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let flat = |f: fn(&Solution) -> &[f64]| s.iter().flat_map(|x| f(x).iter().copied()).collect();
    d.set_item("angles", matrix(py, flat(|x| &x.pose), n)?)?;
    d.set_item("network", matrix(py, flat(|x| &x.network), n)?)?;
    let error: Vec<f64> = s.iter().map(|x| x.error).collect();
    d.set_item("error", PyArray1::from_vec(py, error))?;
    let np = py.import("numpy")?;
    let strings = |v: Vec<&str>| np.call_method1("array", (v, "U"));
    d.set_item(
        "status",
        strings(s.iter().map(|x| x.status.as_str()).collect())?,
    )?;
    let method = s
        .iter()
        .map(|x| x.method.map_or("", |m| m.as_str()))
        .collect();
    d.set_item("method", strings(method)?)?;
    let iterations: Vec<i64> = s.iter().map(|x| x.iterations as i64).collect();
    d.set_item("iterations", PyArray1::from_vec(py, iterations))?;
    let violations: Vec<Vec<String>> = s
        .iter()
        .map(|x| x.violations.iter().map(|r| r.key()).collect())
        .collect();
    d.set_item("violations", violations)?;
    Ok(d)
}

/// `solve_path`'s dict.
fn path_dict<'py>(py: Python<'py>, p: &PathSolution, n: usize) -> PyResult<Bound<'py, PyDict>> {
    let answers: Vec<&Solution> = p.points.iter().map(|q| &q.solution).collect();
    let d = solutions(py, &answers, n)?;
    let xy: Vec<[f64; 2]> = answers.iter().map(|a| a.target).collect();
    d.set_item("xy", points(py, &xy)?)?;
    let segment: Vec<i64> = p.points.iter().map(|q| q.segment as i64).collect();
    d.set_item("segment", PyArray1::from_vec(py, segment))?;
    let steps: Vec<f64> = p.points.iter().map(|q| q.step_deg).collect();
    d.set_item("step_deg", PyArray1::from_vec(py, steps))?;
    let seams = p
        .seams
        .iter()
        .map(|s| {
            let e = PyDict::new(py);
            e.set_item("segment", s.segment)?;
            e.set_item("point", s.point)?;
            e.set_item("points", s.points)?;
            e.set_item("target", (s.target[0], s.target[1]))?;
            e.set_item("step_deg", s.step_deg)?;
            e.set_item("reason", s.reason.as_str())?;
            Ok(e)
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("seams", seams)?;
    Ok(d)
}
