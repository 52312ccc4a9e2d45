//! `preselect.train` and `preselect.Network`: the library's training and its 2-H-n MLP,
//! saved and loaded as the CLI's JSON.

use crate::arrays::rows;
use crate::dataset::Dataset;
use crate::errors::{bad, classified, failure, refused};
use crate::scenario::Scenario;
use crate::work;
use numpy::{PyArray2, PyArrayMethods};
use preselect::experiment::{DEFAULT_CLEARANCE_WEIGHT, DEFAULT_POSITION_WEIGHT};
use preselect::nn::runs::{RunPlan, train_runs};
use preselect::nn::{History, Method, Mlp, PositionTerm, TrainRequest, TrainingInfo, json};
use pyo3::prelude::*;
use rayon::prelude::*;
use std::path::PathBuf;

/// A trained network: end point (x, y) in, one angle per joint (radians) out.
#[pyclass(module = "preselect", frozen)]
#[derive(Clone)]
pub struct Network {
    pub net: Mlp,
    pub info: TrainingInfo,
}

/// Targets per parallel chunk of `predict`.
const CHUNK: usize = 4096;

#[pymethods]
impl Network {
    /// The angles for end points `xy` ((N, 2) float64): (N, n) float64, the reference
    /// evaluation of the CLI's `eval` bit for bit. With `scenario`, each angle is held to
    /// its joint limit, as `eval` and a controller do. Runs on all cores, GIL released.
    #[pyo3(signature = (xy, scenario = None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        xy: &Bound<'py, PyAny>,
        scenario: Option<&Scenario>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let xy = rows(py, "xy", xy, 2)?;
        let n = self.net.outputs();
        let limits = match scenario {
            Some(s) if s.inner.n_links() != n => {
                return Err(bad(format!(
                    "scenario: `{}` has {} links, the network {n} outputs",
                    s.inner.name,
                    s.inner.n_links()
                )));
            }
            Some(s) => Some(s.inner.limits_rad()),
            None => None,
        };
        let count = xy.as_array().nrows();
        // Every element is written below before Python sees the array.
        let out = unsafe { PyArray2::<f64>::new(py, [count, n], false) };
        let mut write = out.readwrite();
        let (input, output) = (xy.as_slice()?, write.as_slice_mut()?);
        let net = &self.net;
        py.detach(|| {
            input
                .par_chunks(2 * CHUNK)
                .zip(output.par_chunks_mut(n * CHUNK))
                .for_each(|(i, o)| {
                    for (p, a) in i.chunks_exact(2).zip(o.chunks_exact_mut(n)) {
                        match &limits {
                            Some(l) => net.pose_into([p[0], p[1]], l, a),
                            None => net.predict_into([p[0], p[1]], a),
                        }
                    }
                })
        });
        drop(write);
        Ok(out)
    }

    /// Writes the network as the CLI's JSON (atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        json::save(&path, &self.net, self.info.clone())
            .map_err(|e| failure(format!("writing {}: {e}", path.display())))
    }

    /// Reads a network file the CLI (or `save`) wrote.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let (net, info) = json::load(&path).map_err(classified)?;
        Ok(Self { net, info })
    }

    /// Hidden neurons.
    #[getter]
    fn hidden(&self) -> usize {
        self.net.hidden()
    }

    /// Outputs: one per joint.
    #[getter]
    fn outputs(&self) -> usize {
        self.net.outputs()
    }

    /// How it was trained: the `training` record of its JSON file, as a dict.
    #[getter]
    fn training<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.info).map_err(failure)?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// Shape, method, run, epochs and fit.
    fn __repr__(&self) -> String {
        format!(
            "Network(2-{}-{}, {} run {}, {} epochs, mse {:.4e})",
            self.net.hidden(),
            self.net.outputs(),
            self.info.method,
            self.info.run,
            self.info.epochs,
            self.info.final_performance
        )
    }
}

pub fn method(name: &str) -> PyResult<Method> {
    match name {
        "br" => Ok(Method::Br),
        "lm" => Ok(Method::Lm),
        "scg" => Ok(Method::Scg),
        _ => Err(bad(format!("method: `{name}` is none of br, lm, scg"))),
    }
}

/// The end-point term: with a scenario, `position_weight` (default: `run`'s) and the
/// clearance term; without one, none (the angles alone).
fn position_term(
    scenario: Option<&Scenario>,
    position_weight: Option<f64>,
    clearance_weight: Option<f64>,
    epochs: usize,
) -> PyResult<Option<PositionTerm>> {
    let Some(s) = scenario else {
        return Ok(None);
    };
    let weight = position_weight.unwrap_or(DEFAULT_POSITION_WEIGHT);
    let clearance = clearance_weight.unwrap_or(if weight > 0.0 {
        DEFAULT_CLEARANCE_WEIGHT
    } else {
        0.0
    });
    Ok(Some(PositionTerm::for_scenario(
        &s.inner,
        weight,
        epochs,
        (clearance, None),
    )))
}

/// Trains a 2-`hidden`-n network on `dataset`, as `preselect train` does (one run).
///
/// method: "br" (Bayesian regularization, Matlab's trainbr), "lm" (Levenberg-Marquardt)
/// or "scg". seed: the initial weights' seed (Nguyen-Widrow). scenario: with it, after
/// the angles alone the training continues on the end points too (`position_weight`,
/// default `run`'s 20, with the obstacle clearance term, default weight 10, and at points
/// every 0.5 units along the scenario's path), kept only where it makes the network
/// better; without it, the angles alone. Ctrl-C raises
/// KeyboardInterrupt within a fraction of a second.
#[pyfunction]
#[pyo3(signature = (dataset, method = "br", hidden = 19, seed = 1,
    position_weight = None, scenario = None, epochs = 1000,
    clearance_weight = None, validation = false, progress = None))]
pub fn train(
    py: Python<'_>,
    dataset: &Dataset,
    method: &str,
    hidden: usize,
    seed: u64,
    position_weight: Option<f64>,
    scenario: Option<&Scenario>,
    epochs: usize,
    clearance_weight: Option<f64>,
    validation: bool,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Network> {
    let request = TrainRequest {
        method: self::method(method)?,
        hidden,
        runs: 1,
        epochs,
        position_epochs: preselect::nn::position::DEFAULT_EPOCHS,
        validation,
        position_weight,
        clearance_weight,
        clearance_margin: None,
        finetune: false,
    };
    request
        .check(scenario.map(|s| &s.inner))
        .map_err(|e| refused(&e))?;
    let data = &dataset.rows;
    if let Some(s) = scenario {
        data.check_area(s.inner.area.x, s.inner.area.y)
            .map_err(classified)?;
    }
    let position = position_term(
        scenario,
        position_weight,
        clearance_weight,
        preselect::nn::position::DEFAULT_EPOCHS,
    )?;
    let plan = RunPlan {
        method: self::method(method)?,
        runs: 1,
        hidden,
        seed,
        epochs,
        validation,
        position,
    };
    plan.options(seed).check().map_err(classified)?;
    let sink = work::sink(py, progress)?;
    let mut trained = work::run(py, sink, |p| {
        train_runs(data, &plan, &mut History::new(), p, &mut |_| {})
    })?
    .map_err(classified)?;
    let r = trained.pop().expect("one run");
    Ok(Network {
        info: r.info(),
        net: r.net,
    })
}

// The signature's literal defaults (Python shows literals, not paths) are the library's.
const _: () =
    assert!(preselect::nn::DEFAULT_HIDDEN == 19 && preselect::nn::DEFAULT_MAX_EPOCHS == 1000);
