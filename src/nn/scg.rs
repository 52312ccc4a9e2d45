//! Møller's scaled conjugate gradient (Neural Networks 6, 1993), the third method of
//! Matlab's nftool (trainscg) and the one that gave no usable network in the paper. It needs
//! only gradients, so each epoch costs two gradients and one forward pass and no P x P
//! solve; the price is many more epochs to the same error.

use super::mlp::{Batch, Forward, Mlp};
use super::{EpochRecord, Outcome, StopReason, Watch};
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

pub(crate) fn scaled_conjugate_gradient(
    net: &mut Mlp,
    train: &Batch,
    val: Option<&Batch>,
    s: &ScgSettings,
    on_epoch: &mut dyn FnMut(&EpochRecord),
) -> Outcome {
    let n_res = train.residuals() as f64;
    let params = net.n_params();
    let mut w = net.params();
    let f = net.forward(train);
    let mut perf = f.sse / n_res;
    let mut g = gradient(net, train, &f);
    let mut p = -&g;
    let mut success = true;
    let (mut lambda, mut lambda_bar, mut delta) = (s.lambda, 0.0, 0.0);
    let mut watch = val.map(|v| Watch::new(net, v));
    // Buffers of the two passes per epoch, reused.
    let (mut fs, mut ft) = (Forward::new(net, train), Forward::new(net, train));
    let mut epoch = 0;
    let stop = loop {
        let gradient_norm = g.norm();
        on_epoch(&EpochRecord {
            epoch,
            performance: perf,
            mu: None,
            gamma: None,
            gradient_norm,
            validation: watch.as_ref().map(|v| v.last),
        });
        let stop = if perf <= s.goal {
            Some(StopReason::Goal)
        } else if epoch >= s.epochs {
            Some(StopReason::MaxEpochs)
        } else if gradient_norm < s.min_grad {
            Some(StopReason::MinGradient)
        } else if watch.as_ref().is_some_and(|v| v.fails >= s.max_fail) {
            Some(StopReason::Validation)
        } else {
            None
        };
        if let Some(stop) = stop {
            break stop;
        }

        let p2 = p.norm_squared();
        if success {
            // Second-order information along p by a one-sided difference of gradients.
            let sigma_k = s.sigma / p2.sqrt();
            net.set_params(&(&w + &p * sigma_k));
            net.forward_into(train, &mut fs);
            let gs = gradient(net, train, &fs);
            delta = p.dot(&((gs - &g) / sigma_k));
        }
        // Scale, and force the Hessian estimate positive along p.
        delta += (lambda - lambda_bar) * p2;
        if delta <= 0.0 {
            lambda_bar = 2.0 * (lambda - delta / p2);
            delta = -delta + lambda * p2;
            lambda = lambda_bar;
        }
        let mu = -p.dot(&g);
        let alpha = mu / delta;
        let trial = &w + &p * alpha;
        net.set_params(&trial);
        net.forward_into(train, &mut ft);
        let perf_t = ft.sse / n_res;
        // Ratio of the actual to the predicted reduction.
        let comparison = 2.0 * delta * (perf - perf_t) / (mu * mu);
        if comparison >= 0.0 {
            let g_old = std::mem::replace(&mut g, gradient(net, train, &ft));
            (w, perf) = (trial, perf_t);
            lambda_bar = 0.0;
            success = true;
            if epoch % params == 0 {
                p = -&g;
            } else {
                let beta = (g.norm_squared() - g.dot(&g_old)) / mu;
                p = &p * beta - &g;
            }
        } else {
            lambda_bar = lambda;
            success = false;
        }
        if comparison >= 0.75 {
            lambda *= 0.25;
        } else if comparison < 0.25 {
            lambda += delta * (1.0 - comparison) / p2;
        }
        net.set_params(&w);
        epoch += 1;
        if let Some(v) = watch.as_mut() {
            v.observe(epoch, net);
        }
    };
    Outcome::finish(net, watch, epoch, stop, None)
}
