//! `preselect.run`: what `preselect run` does, into a folder staged whole and swapped in
//! only when everything is written (an interrupted run leaves the folder as it was).

use crate::dataset::{backend_choice, seeded};
use crate::errors::{classified, failure, refused};
use crate::network::method;
use crate::scenario::Scenario;
use crate::work;
use preselect::experiment::{self, RunOptions};
use preselect::io::{Staging, check_replaceable, resolve_out};
use preselect::sampling::Backend;
use pyo3::prelude::*;
use std::path::PathBuf;

/// Generates the training set of `scenario`, trains `run`'s networks (`runs` of each of
/// `methods`: "br", "lm", "scg"; default br and lm), checks and readjusts the path, measures the solver over the area and draws
/// the figures, as `preselect run --out OUT` does: the same files in `out`.
///
/// `out` is replaced as a whole when all is done, and refused (ValueError) where it holds
/// files preselect did not write. area_targets: targets of report.md's solver section (0
/// leaves it out). Returns summary.json as a dict. Ctrl-C raises KeyboardInterrupt within
/// a fraction of a second and leaves `out` as it was.
#[pyfunction]
#[pyo3(signature = (scenario, out, backend = "auto", seed = None, threads = None,
    methods = None, runs = 3,
    area_targets = 2000, progress = None))]
pub fn run(
    py: Python<'_>,
    scenario: &Scenario,
    out: PathBuf,
    backend: &str,
    seed: Option<u64>,
    threads: Option<usize>,
    methods: Option<Vec<String>>,
    runs: usize,
    area_targets: usize,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let choice = backend_choice(backend)?;
    let threads = crate::dataset::threads(threads)?;
    let s = seeded(scenario, seed);
    let mut options = RunOptions {
        methods: match methods {
            Some(names) => names.iter().map(|m| method(m)).collect::<PyResult<_>>()?,
            None => RunOptions::default().methods,
        },
        runs,
        ..RunOptions::default()
    };
    options.area.targets = area_targets;
    options.check(&s).map_err(|e| refused(&e))?;
    let target = resolve_out(&out).map_err(classified)?;
    check_replaceable(&target).map_err(classified)?;
    let staging = Staging::begin(&target).map_err(classified)?;
    let sink = work::sink(py, progress)?;
    work::run(py, sink, |p| {
        let mut backend = Backend::choose(choice, threads, p).map_err(failure)?;
        experiment::run(&s, &mut backend, &options, staging.dir(), p).map_err(failure)?;
        if p.cancelled() {
            return Ok(());
        }
        staging
            .commit()
            .map_err(|e| failure(format!("replacing {}: {e}", target.display())))
    })??;
    let text = std::fs::read_to_string(out.join("summary.json"))
        .map_err(|e| failure(format!("reading {}/summary.json: {e}", out.display())))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

// The signature's literal defaults (Python shows literals, not paths) are the library's.
const _: () = assert!(preselect::nn::DEFAULT_RUNS == 3);
