//! Levenberg-Marquardt as Matlab's trainlm, written once for both objectives: plain sum of
//! squares (trainlm) and beta E_D + alpha E_W with MacKay's updates (trainbr, [`super::br`]).

use super::br::Bayes;
use super::mlp::{Batch, Forward, GaussNewton, Mlp};
use super::{EpochRecord, StopReason, TrainingOutcome, Watch};
use nalgebra::{DMatrix, DVector};

/// trainlm / trainbr parameters (Matlab's names and defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmSettings {
    pub mu: f64,
    pub mu_dec: f64,
    pub mu_inc: f64,
    pub mu_max: f64,
    pub epochs: usize,
    /// Performance (mse) at or below which training stops.
    pub goal: f64,
    pub min_grad: f64,
    /// Consecutive validation failures that stop training.
    pub max_fail: usize,
}

impl LmSettings {
    pub fn trainlm(epochs: usize) -> Self {
        Self {
            mu: 1e-3,
            mu_dec: 0.1,
            mu_inc: 10.0,
            mu_max: 1e10,
            epochs,
            goal: 0.0,
            min_grad: 1e-7,
            max_fail: 6,
        }
    }

    pub fn trainbr(epochs: usize) -> Self {
        Self {
            mu: 5e-3,
            ..Self::trainlm(epochs)
        }
    }
}

/// Matlab keeps mu from underflowing after long runs of successful steps.
const MU_FLOOR: f64 = 1e-20;

/// Trains `net` in place; with `bayes`, the objective is regularized and no validation set
/// may be given. Each epoch (0 = the start) is reported to `on_epoch`.
pub(crate) fn levenberg_marquardt(
    net: &mut Mlp,
    train: &Batch,
    val: Option<&Batch>,
    s: &LmSettings,
    bayes: bool,
    on_epoch: &mut dyn FnMut(&EpochRecord),
    stop: &dyn Fn() -> bool,
) -> TrainingOutcome {
    debug_assert!(!(bayes && val.is_some()), "trainbr uses no validation set");
    let n_res = train.residuals() as f64;
    let mut lm = Iterate::new(net, train, s, bayes);
    let mut watch = val.map(|v| Watch::new(net, v));
    let mut epoch = 0;
    let stop = loop {
        let rhs = lm.half_negative_gradient(net);
        let gradient_norm = 2.0 * rhs.norm();
        let performance = lm.f.sse / n_res;
        on_epoch(&EpochRecord {
            epoch,
            performance,
            mu: Some(lm.mu),
            gamma: lm.gamma(),
            gradient_norm,
            validation: watch.as_ref().map(|v| v.last),
        });
        if stop() {
            break StopReason::UserStop;
        }
        let fails = watch.as_ref().map(|v| v.fails);
        if let Some(stop) = stop_reason(s, epoch, performance, gradient_norm, lm.mu, fails) {
            break stop;
        }
        lm.advance(net, &rhs, s);
        epoch += 1;
        if let Some(v) = watch.as_mut() {
            v.observe(epoch, net);
        }
    };
    TrainingOutcome::finish(net, watch, epoch, stop, lm.gamma())
}

/// Matlab's stopping tests, in its order (the first that holds names the stop): `fails` is
/// the count of consecutive validation failures, with a validation set.
fn stop_reason(
    s: &LmSettings,
    epoch: usize,
    performance: f64,
    gradient_norm: f64,
    mu: f64,
    fails: Option<usize>,
) -> Option<StopReason> {
    if performance <= s.goal {
        Some(StopReason::Goal)
    } else if epoch >= s.epochs {
        Some(StopReason::MaxEpochs)
    } else if gradient_norm < s.min_grad {
        Some(StopReason::MinGradient)
    } else if mu > s.mu_max {
        Some(StopReason::MaxMu)
    } else if fails.is_some_and(|f| f >= s.max_fail) {
        Some(StopReason::Validation)
    } else {
        None
    }
}

/// The accepted weights with what the next epoch needs of them, and the buffers reused
/// across epochs (a fresh allocation of these sizes every epoch costs page faults).
struct Iterate<'a> {
    train: &'a Batch,
    /// The accepted weights; `net` holds them between epochs.
    w: DVector<f64>,
    /// The forward pass at `w`.
    f: Forward,
    /// Buffers of the pass at a trial step.
    trial_pass: Forward,
    /// JᵀJ at `w`.
    gn: GaussNewton,
    /// The damped system b JᵀJ + (mu + a) I, factored in place.
    system: DMatrix<f64>,
    /// |w|², the E_W of the regularized objective.
    ssw: f64,
    /// trainbr's alpha and beta, with `bayes`.
    reg: Option<Bayes>,
    /// The objective at `w`.
    obj: f64,
    /// The damping.
    mu: f64,
}

impl<'a> Iterate<'a> {
    fn new(net: &Mlp, train: &'a Batch, s: &LmSettings, bayes: bool) -> Self {
        let p = net.n_params();
        let w = net.params();
        let f = net.forward(train);
        let trial_pass = Forward::new(net, train);
        let gn = GaussNewton::new(net, train);
        let system = DMatrix::zeros(p, p);
        let ssw = w.norm_squared();
        let reg = bayes.then(|| {
            let b = Bayes::new(net.hidden(), net.outputs(), train.residuals(), f.sse, ssw);
            if train.has_end_points() {
                b.coupled()
            } else {
                b
            }
        });
        let obj = objective(&reg, f.sse, ssw);
        Self {
            train,
            w,
            f,
            trial_pass,
            gn,
            system,
            ssw,
            reg,
            obj,
            mu: s.mu,
        }
    }

    /// Half the negative gradient of the objective at `w`: b Jᵀe - a w, the right-hand
    /// side of the damped system.
    fn half_negative_gradient(&self, net: &Mlp) -> DVector<f64> {
        let (a, b) = alpha_beta(&self.reg);
        net.gradient_terms(self.train, &self.f) * b - &self.w * a
    }

    fn gamma(&self) -> Option<f64> {
        self.reg.as_ref().map(|r| r.gamma)
    }

    /// One epoch after the stopping tests: a step that lowers the objective, or back to `w`
    /// when mu passes its maximum first; after a step, trainbr re-estimates alpha and beta.
    fn advance(&mut self, net: &mut Mlp, rhs: &DVector<f64>, s: &LmSettings) {
        self.gn.compute(net, self.train, &self.f);
        if !self.find_step(net, rhs, s) {
            net.set_params(&self.w);
        } else if let Some(r) = self.reg.as_mut() {
            // MacKay's re-estimate, with the Gauss-Newton Hessian of the step just taken.
            r.update(&self.gn.jj, self.f.sse, self.ssw);
            self.obj = objective(&self.reg, self.f.sse, self.ssw);
        }
    }

    /// Damped steps with mu raised by `mu_inc` after each one that fails (no factorization,
    /// or no decrease), until one is accepted (true) or mu exceeds `mu_max` (false).
    fn find_step(&mut self, net: &mut Mlp, rhs: &DVector<f64>, s: &LmSettings) -> bool {
        let (a, b) = alpha_beta(&self.reg);
        while self.mu <= s.mu_max {
            if let Some(dx) = self.damped_solve(rhs, a, b)
                && self.try_step(net, dx, s)
            {
                return true;
            }
            self.mu *= s.mu_inc;
        }
        false
    }

    /// The step dx of (b JᵀJ + (mu + a) I) dx = `rhs`, or none where the damped matrix is
    /// not numerically positive definite.
    fn damped_solve(&mut self, rhs: &DVector<f64>, a: f64, b: f64) -> Option<DVector<f64>> {
        let p = self.gn.jj.nrows();
        self.system.zip_apply(&self.gn.jj, |s, j| *s = b * j);
        for i in 0..p {
            self.system[(i, i)] += self.mu + a;
        }
        // The factorization works in place on `system`; take the buffer back after.
        match std::mem::take(&mut self.system).cholesky() {
            Some(chol) => {
                let dx = chol.solve(rhs);
                self.system = chol.unpack_dirty();
                Some(dx)
            }
            None => {
                self.system = DMatrix::zeros(p, p);
                None
            }
        }
    }

    /// Moves to `w + dx` if that lowers the objective, and then lowers mu by `mu_dec`.
    /// Leaves `net` at the trial weights either way.
    fn try_step(&mut self, net: &mut Mlp, dx: DVector<f64>, s: &LmSettings) -> bool {
        let trial = &self.w + dx;
        net.set_params(&trial);
        net.forward_into(self.train, &mut self.trial_pass);
        let ssw2 = trial.norm_squared();
        let obj2 = objective(&self.reg, self.trial_pass.sse, ssw2);
        if obj2 < self.obj {
            std::mem::swap(&mut self.f, &mut self.trial_pass);
            (self.w, self.ssw, self.obj) = (trial, ssw2, obj2);
            self.mu = (self.mu * s.mu_dec).max(MU_FLOOR);
            true
        } else {
            false
        }
    }
}

/// b E_D + a E_W: the plain sum of squares without `reg`.
fn objective(reg: &Option<Bayes>, sse: f64, ssw: f64) -> f64 {
    let (a, b) = alpha_beta(reg);
    b * sse + a * ssw
}

fn alpha_beta(r: &Option<Bayes>) -> (f64, f64) {
    r.as_ref().map_or((0.0, 1.0), |b| (b.alpha, b.beta))
}
