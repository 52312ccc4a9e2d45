//! Levenberg-Marquardt as Matlab's trainlm, written once for both objectives: plain sum of
//! squares (trainlm) and beta E_D + alpha E_W with MacKay's updates (trainbr, [`super::br`]).

use super::br::Bayes;
use super::mlp::{Batch, Forward, GaussNewton, Mlp};
use super::{EpochRecord, Outcome, StopReason, Watch};
use nalgebra::DMatrix;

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
) -> Outcome {
    debug_assert!(!(bayes && val.is_some()), "trainbr uses no validation set");
    let p = net.n_params();
    let n_res = train.residuals() as f64;
    let mut w = net.params();
    let mut f = net.forward(train);
    // Buffers reused across epochs: the trial pass, JᵀJ and the damped system.
    let mut f2 = Forward::new(net, train);
    let mut gn = GaussNewton::new(net, train);
    let mut system = DMatrix::zeros(p, p);
    let mut ssw = w.norm_squared();
    let mut reg = bayes.then(|| {
        let b = Bayes::new(net.hidden(), net.outputs(), train.residuals(), f.sse, ssw);
        if train.has_end_points() {
            b.coupled()
        } else {
            b
        }
    });
    let objective = |r: &Option<Bayes>, sse: f64, ssw: f64| {
        let (a, b) = alpha_beta(r);
        b * sse + a * ssw
    };
    let mut obj = objective(&reg, f.sse, ssw);
    let mut mu = s.mu;
    let mut watch = val.map(|v| Watch::new(net, v));
    let mut epoch = 0;
    let stop = loop {
        let (a, b) = alpha_beta(&reg);
        // Half the negative gradient of the objective.
        let rhs = net.gradient_terms(train, &f) * b - &w * a;
        let gradient_norm = 2.0 * rhs.norm();
        let performance = f.sse / n_res;
        on_epoch(&EpochRecord {
            epoch,
            performance,
            mu: Some(mu),
            gamma: reg.as_ref().map(|r| r.gamma),
            gradient_norm,
            validation: watch.as_ref().map(|v| v.last),
        });
        let stop = if performance <= s.goal {
            Some(StopReason::Goal)
        } else if epoch >= s.epochs {
            Some(StopReason::MaxEpochs)
        } else if gradient_norm < s.min_grad {
            Some(StopReason::MinGradient)
        } else if mu > s.mu_max {
            Some(StopReason::MaxMu)
        } else if watch.as_ref().is_some_and(|v| v.fails >= s.max_fail) {
            Some(StopReason::Validation)
        } else {
            None
        };
        if let Some(stop) = stop {
            break stop;
        }

        gn.compute(net, train, &f);
        let mut accepted = false;
        while mu <= s.mu_max {
            system.zip_apply(&gn.jj, |s, j| *s = b * j);
            for i in 0..p {
                system[(i, i)] += mu + a;
            }
            // The factorization works in place on `system`; take the buffer back after.
            let factored = std::mem::take(&mut system).cholesky();
            let step = factored.map(|chol| {
                let dx = chol.solve(&rhs);
                system = chol.unpack_dirty();
                dx
            });
            if let Some(dx) = step {
                let trial = &w + dx;
                net.set_params(&trial);
                net.forward_into(train, &mut f2);
                let ssw2 = trial.norm_squared();
                let obj2 = objective(&reg, f2.sse, ssw2);
                if obj2 < obj {
                    std::mem::swap(&mut f, &mut f2);
                    (w, ssw, obj) = (trial, ssw2, obj2);
                    mu = (mu * s.mu_dec).max(MU_FLOOR);
                    accepted = true;
                    break;
                }
            } else {
                system = DMatrix::zeros(p, p);
            }
            mu *= s.mu_inc;
        }
        if !accepted {
            net.set_params(&w);
        } else if let Some(r) = reg.as_mut() {
            // MacKay's re-estimate, with the Gauss-Newton Hessian of the step just taken.
            r.update(&gn.jj, f.sse, ssw);
            obj = objective(&reg, f.sse, ssw);
        }
        epoch += 1;
        if let Some(v) = watch.as_mut() {
            v.observe(epoch, net);
        }
    };
    Outcome::finish(net, watch, epoch, stop, reg.map(|r| r.gamma))
}

fn alpha_beta(r: &Option<Bayes>) -> (f64, f64) {
    r.as_ref().map_or((0.0, 1.0), |b| (b.alpha, b.beta))
}
