//! Møller's scaled conjugate gradient (Neural Networks 6, 1993), the third method of
//! Matlab's nftool (trainscg) and the one that gave no usable network in the paper. It needs
//! only gradients, so each epoch costs two gradients and one forward pass and no P x P
//! solve; the price is many more epochs to the same error.

use super::mlp::{Batch, Forward, Mlp};
use super::{EpochRecord, StopReason, TrainingOutcome, Watch};
use nalgebra::DVector;

/// trainscg parameters (Matlab's names and defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScgSettings {
    /// Step for the finite-difference Hessian-vector product, relative to |p|.
    pub sigma: f64,
    /// Initial Hessian regularization.
    pub lambda: f64,
    pub epochs: usize,
    pub goal: f64,
    pub min_grad: f64,
    pub max_fail: usize,
}

impl ScgSettings {
    pub fn trainscg(epochs: usize) -> Self {
        Self {
            sigma: 5e-5,
            lambda: 5e-7,
            epochs,
            goal: 0.0,
            min_grad: 1e-6,
            max_fail: 6,
        }
    }
}

/// Gradient of the mean squared error (original units) over the batch.
fn gradient(net: &Mlp, batch: &Batch, f: &Forward) -> DVector<f64> {
    net.gradient_terms(batch, f) * (-2.0 / batch.residuals() as f64)
}

/// Trains `net` in place, reporting each epoch (0 = the start) to `on_epoch`.
pub(crate) fn scaled_conjugate_gradient(
    net: &mut Mlp,
    train: &Batch,
    val: Option<&Batch>,
    s: &ScgSettings,
    on_epoch: &mut dyn FnMut(&EpochRecord),
    stop: &dyn Fn() -> bool,
) -> TrainingOutcome {
    let mut scg = Iterate::new(net, train, s);
    let mut watch = val.map(|v| Watch::new(net, v));
    let mut epoch = 0;
    let stop = loop {
        let gradient_norm = scg.g.norm();
        on_epoch(&EpochRecord {
            epoch,
            performance: scg.perf,
            mu: None,
            gamma: None,
            gradient_norm,
            validation: watch.as_ref().map(|v| v.last),
        });
        if stop() {
            break StopReason::UserStop;
        }
        let fails = watch.as_ref().map(|v| v.fails);
        if let Some(stop) = stop_reason(s, epoch, scg.perf, gradient_norm, fails) {
            break stop;
        }
        scg.advance(net, epoch, s);
        epoch += 1;
        if let Some(v) = watch.as_mut() {
            v.observe(epoch, net);
        }
    };
    TrainingOutcome::finish(net, watch, epoch, stop, None)
}

/// Matlab's stopping tests, in its order (the first that holds names the stop): `fails` is
/// the count of consecutive validation failures, with a validation set.
fn stop_reason(
    s: &ScgSettings,
    epoch: usize,
    perf: f64,
    gradient_norm: f64,
    fails: Option<usize>,
) -> Option<StopReason> {
    if perf <= s.goal {
        Some(StopReason::Goal)
    } else if epoch >= s.epochs {
        Some(StopReason::MaxEpochs)
    } else if gradient_norm < s.min_grad {
        Some(StopReason::MinGradient)
    } else if fails.is_some_and(|f| f >= s.max_fail) {
        Some(StopReason::Validation)
    } else {
        None
    }
}

/// Møller's state between epochs (his symbols), with the buffers of the two passes per
/// epoch, reused.
struct Iterate<'a> {
    train: &'a Batch,
    /// Number of residuals N, as a divisor.
    n_res: f64,
    /// The accepted weights; `net` holds them between epochs.
    w: DVector<f64>,
    /// The mean squared error at `w`.
    perf: f64,
    /// Its gradient at `w`.
    g: DVector<f64>,
    /// The search direction.
    p: DVector<f64>,
    /// Whether the last step was taken: only then is the curvature along `p` new.
    success: bool,
    /// The regularization of the Hessian estimate, and its raise after a failed step.
    lambda: f64,
    lambda_bar: f64,
    /// pᵀ(H + lambda I)p, the curvature along `p`.
    delta: f64,
    /// The pass at the difference point w + sigma_k p.
    difference_pass: Forward,
    /// The pass at the trial step.
    trial_pass: Forward,
}

impl<'a> Iterate<'a> {
    fn new(net: &Mlp, train: &'a Batch, s: &ScgSettings) -> Self {
        let n_res = train.residuals() as f64;
        let w = net.params();
        let f = net.forward(train);
        let perf = f.sse / n_res;
        let g = gradient(net, train, &f);
        let p = -&g;
        Self {
            train,
            n_res,
            w,
            perf,
            g,
            p,
            success: true,
            lambda: s.lambda,
            lambda_bar: 0.0,
            delta: 0.0,
            difference_pass: Forward::new(net, train),
            trial_pass: Forward::new(net, train),
        }
    }

    /// One epoch after the stopping tests: a step along `p` of the length the scaled
    /// curvature gives, taken if the error falls; lambda follows the ratio of the actual to
    /// the predicted reduction. Leaves `net` at `w`.
    fn advance(&mut self, net: &mut Mlp, epoch: usize, s: &ScgSettings) {
        let p2 = self.p.norm_squared();
        if self.success {
            self.delta = self.curvature(net, p2, s);
        }
        self.scale_curvature(p2);
        let mu = -self.p.dot(&self.g);
        let alpha = mu / self.delta;
        let trial = &self.w + &self.p * alpha;
        net.set_params(&trial);
        net.forward_into(self.train, &mut self.trial_pass);
        let perf_t = self.trial_pass.sse / self.n_res;
        // Ratio of the actual to the predicted reduction.
        let comparison = 2.0 * self.delta * (self.perf - perf_t) / (mu * mu);
        if comparison >= 0.0 {
            self.accept(net, trial, perf_t, mu, epoch);
        } else {
            self.lambda_bar = self.lambda;
            self.success = false;
        }
        if comparison >= 0.75 {
            self.lambda *= 0.25;
        } else if comparison < 0.25 {
            self.lambda += self.delta * (1.0 - comparison) / p2;
        }
        net.set_params(&self.w);
    }

    /// pᵀHp, second-order information along `p` by a one-sided difference of gradients
    /// (`p2` = |p|²).
    fn curvature(&mut self, net: &mut Mlp, p2: f64, s: &ScgSettings) -> f64 {
        let sigma_k = s.sigma / p2.sqrt();
        net.set_params(&(&self.w + &self.p * sigma_k));
        net.forward_into(self.train, &mut self.difference_pass);
        let gs = gradient(net, self.train, &self.difference_pass);
        self.p.dot(&((gs - &self.g) / sigma_k))
    }

    /// Adds the regularization to `delta`, and raises it where the Hessian estimate is not
    /// positive along `p`.
    fn scale_curvature(&mut self, p2: f64) {
        self.delta += (self.lambda - self.lambda_bar) * p2;
        if self.delta <= 0.0 {
            self.lambda_bar = 2.0 * (self.lambda - self.delta / p2);
            self.delta = -self.delta + self.lambda * p2;
            self.lambda = self.lambda_bar;
        }
    }

    /// Takes the trial step (`net` at `trial`, whose pass is in `trial_pass`) and turns the
    /// direction by Møller's beta (the Polak-Ribière form), restarted along the negative gradient every P epochs.
    fn accept(&mut self, net: &Mlp, trial: DVector<f64>, perf_t: f64, mu: f64, epoch: usize) {
        let g_old = std::mem::replace(&mut self.g, gradient(net, self.train, &self.trial_pass));
        (self.w, self.perf) = (trial, perf_t);
        self.lambda_bar = 0.0;
        self.success = true;
        if epoch.is_multiple_of(net.n_params()) {
            self.p = -&self.g;
        } else {
            let beta = (self.g.norm_squared() - self.g.dot(&g_old)) / mu;
            self.p = &self.p * beta - &self.g;
        }
    }
}
