//! Bayesian regularization (MacKay 1992; Foresee and Hagan 1997), as Matlab's trainbr: the
//! Levenberg-Marquardt loop of [`super::lm`] on F = beta E_D + alpha E_W, with alpha, beta
//! and the effective number of parameters gamma re-estimated after every accepted step:
//! gamma = P - alpha tr((beta JᵀJ + alpha I)^-1), alpha = gamma / (2 E_W),
//! beta = (N - gamma) / (2 E_D), E_W = Σ w² and E_D the sum of squared residuals.
//!
//! With the end-point term ([`super::position`]) the same formulas hold over both residual
//! kinds: E_D = Σ e² + Σ rho² (angle errors in rad, end-point residuals w (x - FK) / L),
//! N = (n + 2) rows counts both in beta's update, and JᵀJ is the Gauss-Newton matrix of all
//! of them. Its end-point rows couple the output blocks, so the trace comes from the dense
//! Cholesky factor ([`trace_of_inverse`]) instead of the arrow. That stage starts as trainbr
//! does (gamma = P, alpha and beta from it) from the weights of the angle-only stage.

use super::Mlp;
use nalgebra::DMatrix;

/// The hyperparameters of F = beta E_D + alpha E_W.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bayes {
    pub alpha: f64,
    pub beta: f64,
    /// Effective number of parameters, in (0, P].
    pub gamma: f64,
    residuals: usize,
    hidden: usize,
    outputs: usize,
    /// Whether JᵀJ couples the output blocks (end-point residuals), so that its arrow
    /// structure is lost.
    coupled: bool,
}

impl Bayes {
    /// Matlab's start: gamma = P, then alpha and beta from it.
    pub fn new(hidden: usize, outputs: usize, residuals: usize, sse: f64, ssw: f64) -> Self {
        let gamma = Mlp::param_count(hidden, outputs) as f64;
        let mut b = Self {
            alpha: 0.0,
            beta: 0.0,
            gamma,
            residuals,
            hidden,
            outputs,
            coupled: false,
        };
        b.set_alpha_beta(sse, ssw);
        b
    }

    /// For a JᵀJ whose output blocks are coupled (end-point residuals): gamma from the
    /// dense inverse.
    pub fn coupled(self) -> Self {
        Self {
            coupled: true,
            ..self
        }
    }

    /// gamma = P - alpha tr((beta JᵀJ + alpha I)^-1), then alpha and beta from the new gamma.
    /// A Hessian that cannot be factored (it is positive definite unless alpha underflows)
    /// leaves gamma as it was.
    pub fn update(&mut self, jj: &DMatrix<f64>, sse: f64, ssw: f64) {
        let (head, block) = (3 * self.hidden, self.hidden + 1);
        let trace = if self.coupled {
            trace_of_inverse(jj, self.beta, self.alpha)
        } else {
            trace_of_inverse_arrow(jj, self.beta, self.alpha, head, block, self.outputs)
        };
        if let Some(t) = trace {
            self.gamma = Mlp::param_count(self.hidden, self.outputs) as f64 - self.alpha * t;
        }
        self.set_alpha_beta(sse, ssw);
    }

    fn set_alpha_beta(&mut self, sse: f64, ssw: f64) {
        self.alpha = if ssw == 0.0 {
            1.0
        } else {
            self.gamma / (2.0 * ssw)
        };
        self.beta = if sse == 0.0 {
            1.0
        } else {
            (self.residuals as f64 - self.gamma) / (2.0 * sse)
        };
    }
}

/// tr(A^-1) for A = scale J + shift I, symmetric positive definite, where J has the arrow
/// structure of JᵀJ (see [`super::mlp`]): a dense leading `head` x `head` block, then
/// `blocks` diagonal blocks of size `block` coupled to the head only. Eliminating the
/// diagonal blocks first creates no fill: with D_k = L_k L_kᵀ, X_k the coupling of block k,
/// E_k = X_k L_k^-ᵀ and S = A_hh - Σ E_k E_kᵀ = L_S L_Sᵀ,
/// tr(A^-1) = ||L^-1||_F² = Σ ||L_k^-1||² + ||L_S^-1||² + ||L_S^-1 [X_k D_k^-1]_k||²,
/// all in small dense products: a third of the work of factoring A whole.
fn trace_of_inverse_arrow(
    j: &DMatrix<f64>,
    scale: f64,
    shift: f64,
    head: usize,
    block: usize,
    blocks: usize,
) -> Option<f64> {
    debug_assert_eq!(j.nrows(), head + block * blocks);
    let shifted = |o: usize, len: usize| {
        let mut d = j.view((o, o), (len, len)) * scale;
        for i in 0..len {
            d[(i, i)] += shift;
        }
        d
    };
    let mut total = 0.0;
    let mut e = DMatrix::zeros(head, block * blocks);
    let mut y = DMatrix::zeros(head, block * blocks);
    for k in 0..blocks {
        let o = head + k * block;
        let linv = lower_inverse(shifted(o, block).cholesky()?.l_dirty());
        total += linv.norm_squared();
        let x = j.view((0, o), (head, block)) * scale;
        let ek = x * linv.transpose();
        y.columns_mut(k * block, block).copy_from(&(&ek * &linv));
        e.columns_mut(k * block, block).copy_from(&ek);
    }
    let mut s = shifted(0, head);
    s.gemm(-1.0, &e, &e.transpose(), 1.0);
    let ls = lower_inverse(s.cholesky()?.l_dirty());
    total += ls.norm_squared();
    total += (&ls * &y).norm_squared();
    Some(total)
}

/// tr(A^-1) for A = scale J + shift I, symmetric positive definite, from its Cholesky
/// factor: tr(A^-1) = ||L^-1||_F².
fn trace_of_inverse(j: &DMatrix<f64>, scale: f64, shift: f64) -> Option<f64> {
    let mut a = j * scale;
    for i in 0..a.nrows() {
        a[(i, i)] += shift;
    }
    Some(lower_inverse(a.cholesky()?.l_dirty()).norm_squared())
}

/// L^-1 of a lower-triangular L (entries above its diagonal are ignored), column by column
/// by forward substitution from the diagonal down.
fn lower_inverse(l: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l.nrows();
    let ls = l.as_slice();
    let mut inv = DMatrix::zeros(n, n);
    for i in 0..n {
        let x = &mut inv.as_mut_slice()[i * n..(i + 1) * n];
        x[i] = 1.0;
        for k in i..n {
            let xk = x[k] / ls[k * n + k];
            x[k] = xk;
            for (xv, lv) in x[k + 1..].iter_mut().zip(&ls[k * n + k + 1..(k + 1) * n]) {
                *xv -= xk * lv;
            }
        }
    }
    inv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lower_inverse_inverts_the_cholesky_factor() {
        let m = DMatrix::from_fn(9, 9, |i, j| ((i * 5 + j * 3) % 7) as f64 - 3.0);
        let a = m.transpose() * &m + DMatrix::identity(9, 9) * 0.5;
        let chol = a.cholesky().unwrap();
        let inv = lower_inverse(chol.l_dirty());
        assert!((inv * chol.l() - DMatrix::identity(9, 9)).amax() < 1e-12);
    }

    #[test]
    fn arrow_trace_matches_the_dense_inverse() {
        let (net, inputs, targets) = crate::nn::mlp::tests::small();
        let batch = crate::nn::Batch::new(&net, &inputs, &targets);
        let jj = net.gauss_newton(&batch, &net.forward(&batch));
        let mut a = &jj * 3.0;
        for i in 0..a.nrows() {
            a[(i, i)] += 0.01;
        }
        let direct = a.try_inverse().unwrap().trace();
        let t = trace_of_inverse_arrow(&jj, 3.0, 0.01, 12, 5, 3).unwrap();
        assert!((t - direct).abs() < 1e-9 * direct, "{t} vs {direct}");
    }

    /// The sizes of training (gemm paths), with a scale and shift like trainbr's.
    #[test]
    fn arrow_trace_matches_the_dense_inverse_2_19_7() {
        let data = crate::nn::data::synthetic(300, &[25.0; 7], 2);
        let net = crate::nn::new_network(&data, 19, 4).unwrap();
        let batch = crate::nn::Batch::new(&net, &data.inputs, &data.targets);
        let jj = net.gauss_newton(&batch, &net.forward(&batch));
        let (scale, shift) = (50.0, 0.02);
        let mut a = &jj * scale;
        for i in 0..a.nrows() {
            a[(i, i)] += shift;
        }
        let direct = a.cholesky().unwrap().inverse().trace();
        let t = trace_of_inverse_arrow(&jj, scale, shift, 57, 20, 7).unwrap();
        assert!((t - direct).abs() < 1e-8 * direct, "{t} vs {direct}");
    }

    #[test]
    fn dense_trace_matches_the_inverse() {
        let m = DMatrix::from_fn(9, 9, |i, j| ((i * 5 + j * 3) % 7) as f64 - 3.0);
        let jj = m.transpose() * &m;
        let mut a = &jj * 3.0;
        for i in 0..9 {
            a[(i, i)] += 0.01;
        }
        let direct = a.try_inverse().unwrap().trace();
        let t = trace_of_inverse(&jj, 3.0, 0.01).unwrap();
        assert!((t - direct).abs() < 1e-9 * direct, "{t} vs {direct}");
    }

    #[test]
    fn gamma_is_p_minus_alpha_trace() {
        let jj = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![4.0, 1.0, 0.0]));
        // 2-0-3: no hidden neuron, three output biases, a diagonal JᵀJ.
        let mut b = Bayes::new(0, 3, 30, 2.0, 1.5);
        assert_eq!(b.gamma, 3.0);
        assert_eq!(b.alpha, 1.0);
        assert_eq!(b.beta, 27.0 / 4.0);
        b.update(&jj, 2.0, 1.5);
        let (a, be) = (1.0, 27.0 / 4.0);
        let expected = 3.0 - a * (1.0 / (be * 4.0 + a) + 1.0 / (be + a) + 1.0 / a);
        assert!((b.gamma - expected).abs() < 1e-14);
        assert!((b.alpha - expected / 3.0).abs() < 1e-14);
    }
}
