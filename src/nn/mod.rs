//! The network of SPEC 8: a 2-H-n MLP trained on the preselected dataset by Matlab's three
//! nftool methods (trainlm, trainbr, trainscg), saved as JSON, and optionally fine-tuned on
//! the tiles around a path.

pub mod br;
pub mod clearance;
pub mod data;
mod divide;
mod error;
pub mod history;
pub mod json;
pub mod lm;
pub mod mlp;
pub mod position;
mod request;
pub mod runs;
pub mod safeguard;
pub mod scg;

pub use data::{DataError, Dataset};
pub use error::NnError;

/// Hidden neurons by default: the paper's 19 (a 2-19-7 network, 197 parameters).
pub const DEFAULT_HIDDEN: usize = 19;
/// Independent trainings per method by default.
pub const DEFAULT_RUNS: usize = 3;
/// Maximum training epochs by default (Matlab's 1000).
pub const DEFAULT_MAX_EPOCHS: usize = 1000;

/// The largest end-point or clearance weight accepted: 50 times `run`'s end-point default.
/// Beyond it the angle residuals no longer count, and the fit loses the pose family the
/// rows teach (a weight of 1e300 gave a network 20 times worse). Here, for both terms, so
/// that neither term's file reaches into the other's.
pub const MAX_WEIGHT: f64 = 1000.0;
pub use history::History;
pub use json::TrainingInfo;
pub use mlp::{Batch, Forward, GaussNewton, Mlp, Scaling};
pub use position::PositionTerm;
pub use request::TrainRequest;
pub use runs::{RunPlan, TrainedRun, train_runs};

use nalgebra::DVector;

use crate::error::{Opt, OptionError};
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Levenberg-Marquardt (Matlab trainlm).
    Lm,
    /// Bayesian regularization (Matlab trainbr).
    Br,
    /// Scaled conjugate gradient (Matlab trainscg).
    Scg,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Lm => "lm",
            Method::Br => "br",
            Method::Scg => "scg",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Matlab's stopping criteria, in the words of its training window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    MaxEpochs,
    Goal,
    MinGradient,
    MaxMu,
    Validation,
    /// The caller asked the training to stop (Matlab's Stop Training button).
    UserStop,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopReason::MaxEpochs => "maximum epoch reached",
            StopReason::Goal => "performance goal met",
            StopReason::MinGradient => "minimum gradient reached",
            StopReason::MaxMu => "maximum mu reached",
            StopReason::Validation => "validation stop",
            StopReason::UserStop => "user stop",
        })
    }
}

/// One line of the training record; epoch 0 is the starting point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochRecord {
    pub epoch: usize,
    /// Mean squared residual E_D / N of the objective on the training rows: the angles' mse
    /// (rad²) without an end-point term, every residual of both kinds with one.
    pub performance: f64,
    /// Levenberg-Marquardt damping (none for scg).
    pub mu: Option<f64>,
    /// Effective number of parameters (br only).
    pub gamma: Option<f64>,
    /// Norm of the gradient of the objective the method minimises.
    pub gradient_norm: f64,
    /// Mean squared residual on the validation rows, with `validation`.
    pub validation: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TrainOptions {
    pub method: Method,
    pub epochs: usize,
    /// Divide the rows 70/15/15 (train/validation/test) and stop after 6 validation
    /// failures, keeping the best validation network (lm and scg only).
    pub validation: bool,
    /// Seeds the division.
    pub seed: u64,
    /// The end-point term of the objective ([`position`]); its links also give the report's
    /// end-point error, so they may come with weight 0, which trains on the angles alone.
    pub position: Option<PositionTerm>,
}

/// A validation division only where the method uses one.
pub fn check_validation(method: Method, validation: bool) -> Result<(), OptionError> {
    if validation && method == Method::Br {
        return Err(OptionError::new(
            Opt::Validation,
            "",
            "does not apply to br (Bayesian regularization trains on all rows and \
             regularizes itself); use it with lm or scg",
        ));
    }
    Ok(())
}

impl TrainOptions {
    /// Combinations that make no sense, refused before any work.
    pub fn check(&self) -> Result<(), NnError> {
        check_validation(self.method, self.validation)?;
        if let Some(p) = &self.position {
            position::check_weight(p.weight)?;
            if let Some(c) = &p.clearance {
                clearance::check(c, p.weight)?;
            }
            if p.links.is_empty() || p.links.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
                return Err(NnError::Options(format!(
                    "the end-point term needs positive link lengths, not {:?}",
                    p.links
                )));
            }
        }
        Ok(())
    }

    /// The end-point term the objective has: none at weight 0.
    fn active_position(&self) -> Option<&PositionTerm> {
        self.position.as_ref().filter(|p| p.weight > 0.0)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct TrainReport {
    /// Epochs run.
    pub epochs: usize,
    pub stop: StopReason,
    /// Mean squared error of the angles on the training rows (all rows without
    /// validation), rad².
    pub performance: f64,
    /// E_D / N of the objective on the training rows: `performance` without an end-point
    /// term. What a choice among runs compares.
    pub objective: f64,
    /// The end-point term's weight (0: angles only).
    pub position_weight: f64,
    /// The clearance term's weight and margin, when it was on.
    pub clearance: Option<(f64, f64)>,
    /// Root mean square distance from FK(net(x, y)) to (x, y) over the training rows, in
    /// length units; with the links of [`TrainOptions::position`].
    pub end_point_rms: Option<f64>,
    /// Mean squared residual of the objective on the validation and test rows.
    pub validation_performance: Option<f64>,
    pub test_performance: Option<f64>,
    pub best_epoch: Option<usize>,
    pub gamma: Option<f64>,
    pub seconds: f64,
    pub training_rows: usize,
    /// With an end-point term: whether its stage was kept, and the fits before and after.
    pub end_point_stage: Option<safeguard::StageVerdict>,
}

/// What a training loop hands back to [`train`].
pub(crate) struct TrainingOutcome {
    pub epochs: usize,
    pub stop: StopReason,
    pub gamma: Option<f64>,
    pub best_epoch: Option<usize>,
}

impl TrainingOutcome {
    /// The outcome of this training continued by `next`.
    fn then(self, next: TrainingOutcome) -> Self {
        Self {
            epochs: self.epochs + next.epochs,
            stop: next.stop,
            gamma: next.gamma,
            best_epoch: next.best_epoch.map(|e| e + self.epochs),
        }
    }

    /// Ends a training loop: with validation, back to the best validation network.
    pub(crate) fn finish(
        net: &mut Mlp,
        watch: Option<Watch>,
        epochs: usize,
        stop: StopReason,
        gamma: Option<f64>,
    ) -> Self {
        if let Some(v) = &watch {
            v.restore(net);
        }
        Self {
            epochs,
            stop,
            gamma,
            best_epoch: watch.map(|v| v.best_epoch),
        }
    }
}

/// Early stopping on a validation set, as Matlab: a failure is an epoch whose validation
/// error exceeds the best so far; the best network is the one returned.
pub(crate) struct Watch<'a> {
    batch: &'a Batch,
    best: f64,
    best_params: DVector<f64>,
    pub best_epoch: usize,
    pub fails: usize,
    pub last: f64,
}

impl<'a> Watch<'a> {
    pub fn new(net: &Mlp, batch: &'a Batch) -> Self {
        let perf = mse(net, batch);
        Self {
            batch,
            best: perf,
            best_params: net.params(),
            best_epoch: 0,
            fails: 0,
            last: perf,
        }
    }

    pub fn observe(&mut self, epoch: usize, net: &Mlp) {
        self.last = mse(net, self.batch);
        if self.last < self.best {
            self.best = self.last;
            self.best_params = net.params();
            self.best_epoch = epoch;
            self.fails = 0;
        } else if self.last > self.best {
            self.fails += 1;
        }
    }

    pub fn restore(&self, net: &mut Mlp) {
        net.set_params(&self.best_params);
    }
}

/// E_D / N of the objective over `batch`.
fn mse(net: &Mlp, batch: &Batch) -> f64 {
    net.forward(batch).sse / batch.residuals() as f64
}

/// The angles' mean squared error over `batch`, whatever its objective.
fn angle_mse(net: &Mlp, batch: &Batch) -> f64 {
    net.forward(batch).angle_sse() / batch.angle_residuals() as f64
}

/// Root mean square end-point miss of `net` on the rows of `data` for an arm of `links`.
pub fn end_point_rms(net: &Mlp, data: &Dataset, links: &[f64]) -> f64 {
    let sum: f64 = data
        .inputs
        .iter()
        .map(|&p| {
            let e = crate::arm::end_point(links, &net.predict(p));
            (e[0] - p[0]).powi(2) + (e[1] - p[1]).powi(2)
        })
        .sum();
    (sum / data.rows().max(1) as f64).sqrt()
}

/// A fresh 2-`hidden`-n network for `data`: mapminmax fitted on all rows (as Matlab, before
/// any division), Nguyen-Widrow weights from `seed`.
pub fn new_network(data: &Dataset, hidden: usize, seed: u64) -> Result<Mlp, DataError> {
    let flat_inputs: Vec<f64> = data.inputs.iter().flatten().copied().collect();
    let input_scaling = Scaling::fit(&flat_inputs, 2);
    let output_scaling = Scaling::fit(&data.targets, data.outputs);
    let names = ["x".to_string(), "y".to_string()]
        .into_iter()
        .chain((1..=data.outputs).map(|i| format!("beta_{i}")));
    let ranges = input_scaling.min.iter().zip(&input_scaling.max);
    let ranges = ranges.chain(output_scaling.min.iter().zip(&output_scaling.max));
    for (name, (lo, hi)) in names.zip(ranges) {
        if lo >= hi {
            return Err(DataError::Constant {
                file: data.file.clone(),
                column: name,
                value: *lo,
            });
        }
    }
    Ok(Mlp::nguyen_widrow(
        hidden,
        input_scaling,
        output_scaling,
        seed,
    ))
}

/// Trains `net` on `data` (in the network's own scaling, so fine-tuning keeps it).
pub fn train(
    net: &mut Mlp,
    data: &Dataset,
    opts: &TrainOptions,
    on_epoch: &mut dyn FnMut(&EpochRecord),
) -> Result<TrainReport, NnError> {
    train_until(net, data, opts, on_epoch, &|| false)
}

/// [`train`], ending with [`NnError::Cancelled`] at the first epoch where `stop` holds.
pub fn train_until(
    net: &mut Mlp,
    data: &Dataset,
    opts: &TrainOptions,
    on_epoch: &mut dyn FnMut(&EpochRecord),
    stop: &dyn Fn() -> bool,
) -> Result<TrainReport, NnError> {
    check_inputs(net, data, opts)?;
    let start = Instant::now();
    let (train_rows, val_rows, test_rows) = if opts.validation {
        divide::divide(data.rows(), opts.seed)
    } else {
        ((0..data.rows()).collect(), vec![], vec![])
    };
    let rows = [train_rows, val_rows, test_rows];
    let plain = Batches::new(net, data, &rows, None);
    let mut outcome = run_method(net, &plain, opts.method, opts.epochs, on_epoch, stop);
    let position = opts.active_position();
    let train_data = data.subset(&rows[0]);
    let (batches, verdict) = match position {
        None => (plain, None),
        Some(p) => {
            let both = Batches::new(net, data, &rows, Some(p));
            let (verdict, second) = end_point_stage(
                net,
                &both,
                &train_data,
                p,
                opts,
                outcome.epochs,
                on_epoch,
                stop,
            );
            outcome = outcome.then(second);
            (both, Some(verdict))
        }
    };
    if outcome.stop == StopReason::UserStop {
        return Err(NnError::Cancelled);
    }
    let seconds = start.elapsed().as_secs_f64();
    let performance = angle_mse(net, &batches.train);
    if !performance.is_finite() || net.params().iter().any(|w| !w.is_finite()) {
        return Err(NnError::Diverged {
            method: opts.method,
            epochs: outcome.epochs,
            file: data.file.clone(),
        });
    }
    Ok(TrainReport {
        epochs: outcome.epochs,
        stop: outcome.stop,
        performance,
        objective: mse(net, &batches.train),
        position_weight: position.map_or(0.0, |p| p.weight),
        clearance: position
            .and_then(|p| p.clearance.as_ref())
            .filter(|c| c.weight > 0.0)
            .map(|c| (c.weight, c.margin)),
        end_point_rms: opts
            .position
            .as_ref()
            .map(|p| end_point_rms(net, &train_data, &p.links)),
        validation_performance: batches.val.as_ref().map(|b| mse(net, b)),
        test_performance: batches.test.as_ref().map(|b| mse(net, b)),
        best_epoch: outcome.best_epoch,
        gamma: outcome.gamma,
        seconds,
        training_rows: rows[0].len(),
        end_point_stage: verdict,
    })
}

/// The network, the data and the options fit together.
fn check_inputs(net: &Mlp, data: &Dataset, opts: &TrainOptions) -> Result<(), NnError> {
    if data.outputs != net.outputs() {
        return Err(NnError::DataMismatch {
            net: net.outputs(),
            data: data.outputs,
            file: data.file.clone(),
        });
    }
    opts.check()?;
    if let Some(p) = &opts.position
        && p.links.len() != data.outputs
    {
        return Err(NnError::LinksMismatch {
            links: p.links.len(),
            data: data.outputs,
            file: data.file.clone(),
        });
    }
    Ok(())
}

/// After the angles alone, both residual kinds for `p.epochs`: the angles' fit picks the
/// branch of the redundancy (the preselected poses), which the end-point term alone cannot
/// see. The stage is kept only where the safeguard judges it better; else the angles-alone
/// network is restored.
fn end_point_stage(
    net: &mut Mlp,
    both: &Batches,
    train_data: &Dataset,
    p: &PositionTerm,
    opts: &TrainOptions,
    offset: usize,
    on_epoch: &mut dyn FnMut(&EpochRecord),
    stop: &dyn Fn() -> bool,
) -> (safeguard::StageVerdict, TrainingOutcome) {
    let fit = |net: &Mlp| safeguard::Fit {
        angle_mse: angle_mse(net, &both.train),
        end_point_rms: end_point_rms(net, train_data, &p.links),
    };
    let (first, before) = (net.params(), fit(net));
    let second = run_method(
        net,
        both,
        opts.method,
        p.epochs,
        &mut |r| {
            if r.epoch > 0 {
                on_epoch(&EpochRecord {
                    epoch: r.epoch + offset,
                    ..*r
                })
            }
        },
        stop,
    );
    let v = safeguard::judge(before, fit(net));
    if !v.kept {
        net.set_params(&first);
    }
    (v, second)
}

/// The training, validation and test rows as batches of one objective.
struct Batches {
    train: Batch,
    val: Option<Batch>,
    test: Option<Batch>,
}

impl Batches {
    fn new(net: &Mlp, data: &Dataset, rows: &[Vec<usize>; 3], p: Option<&PositionTerm>) -> Self {
        let batch_of = |rows: &[usize], p: Option<&PositionTerm>| {
            let d = data.subset(rows);
            match p {
                Some(p) => Batch::with_position(net, &d.inputs, &d.targets, p),
                None => Batch::new(net, &d.inputs, &d.targets),
            }
        };
        // The path's points join the training rows only: validation and test measure rows.
        let rows_only = p.map(|p| PositionTerm {
            path: Vec::new(),
            ..p.clone()
        });
        let nonempty =
            |rows: &Vec<usize>| (!rows.is_empty()).then(|| batch_of(rows, rows_only.as_ref()));
        Self {
            train: batch_of(&rows[0], p),
            val: nonempty(&rows[1]),
            test: nonempty(&rows[2]),
        }
    }
}

/// One training loop of `method` on `b`.
fn run_method(
    net: &mut Mlp,
    b: &Batches,
    method: Method,
    epochs: usize,
    on_epoch: &mut dyn FnMut(&EpochRecord),
    stop: &dyn Fn() -> bool,
) -> TrainingOutcome {
    let val = b.val.as_ref();
    match method {
        Method::Lm => {
            let settings = lm::LmSettings::trainlm(epochs);
            lm::levenberg_marquardt(net, &b.train, val, &settings, false, on_epoch, stop)
        }
        Method::Br => {
            let settings = lm::LmSettings::trainbr(epochs);
            lm::levenberg_marquardt(net, &b.train, None, &settings, true, on_epoch, stop)
        }
        Method::Scg => {
            let settings = scg::ScgSettings::trainscg(epochs);
            scg::scaled_conjugate_gradient(net, &b.train, val, &settings, on_epoch, stop)
        }
    }
}

/// One atomic writer for every stage's files.
pub use crate::io::write_atomic;
