//! The 2-H-n multilayer perceptron of SPEC 8: tanh hidden layer, linear output layer, inputs
//! and targets mapped to [-1, 1] per column (Matlab's mapminmax), Nguyen-Widrow start.
//!
//! Errors are measured in the targets' own units (radians), as Matlab's toolbox does when
//! mapminmax is an output processing function: an output's residual is its scaled residual
//! times the gain (max - min) / 2 of that column.
//!
//! Parameter vector layout (P = 3H + n(H+1)): hidden neuron j owns `3j..3j+3` =
//! (w1[j,0], w1[j,1], b1[j]); output k owns `3H + k(H+1) ..` = (w2[k,0..H], b2[k]). A residual
//! of output k touches only the hidden block and its own output block, which makes JᵀJ an
//! arrow: [`GaussNewton`] builds it from two products over the rows instead of forming the
//! (N n) x P Jacobian.

mod batch;
mod gauss_newton;
#[cfg(test)]
pub(crate) mod tests;

pub use batch::{Batch, Forward};
pub use gauss_newton::GaussNewton;
pub(crate) use gauss_newton::pair_block;

use nalgebra::{DMatrix, DVector};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// tansig = tanh, branch-free so that the batch loop vectorizes (libm's tanh was a third of
/// the training time): tanh|x| = -m / (2 + m) with m = expm1(-2|x|), expm1 by Cody-Waite
/// reduction and a degree-13 Taylor polynomial, accurate to a few ulp (tested).
#[inline(always)]
pub fn tansig(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // Below -40, exp(a) is under 1e-17 and tanh is 1 to the last bit.
    let a = (-2.0 * x.abs()).max(-40.0);
    let k = (a * std::f64::consts::LOG2_E + 0.5).floor();
    let r = (-k).mul_add(LN2_LO, (-k).mul_add(LN2_HI, a));
    // q = exp(r) - 1 for |r| <= ln2 / 2.
    let mut q: f64 = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
    ] {
        q = q.mul_add(r, c);
    }
    q *= r;
    // 2^k from the bits of 2^52 + 1023 + k, whose low mantissa bits are 1023 + k: no
    // float-to-int conversion, which does not vectorize.
    let scale = f64::from_bits((k + (1023.0 + 4_503_599_627_370_496.0)).to_bits() << 52);
    // exp(a) - 1 = 2^k (1 + q) - 1, exact in its last step when k = 0.
    let m = scale.mul_add(q, scale - 1.0);
    (-m / (2.0 + m)).copysign(x)
}

/// Σ a_i b_i in eight interleaved partial sums: a single running sum is one dependent add
/// per element and does not vectorize.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// mapminmax settings: column c maps [min[c], max[c]] onto [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Scaling {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

impl Scaling {
    /// The per-column range of row-major `values` with `cols` columns.
    pub fn fit(values: &[f64], cols: usize) -> Self {
        let mut min = vec![f64::INFINITY; cols];
        let mut max = vec![f64::NEG_INFINITY; cols];
        for row in values.chunks_exact(cols) {
            for c in 0..cols {
                min[c] = min[c].min(row[c]);
                max[c] = max[c].max(row[c]);
            }
        }
        Self { min, max }
    }

    pub fn len(&self) -> usize {
        self.min.len()
    }

    pub fn is_empty(&self) -> bool {
        self.min.is_empty()
    }

    pub fn scale(&self, c: usize, v: f64) -> f64 {
        2.0 * (v - self.min[c]) / (self.max[c] - self.min[c]) - 1.0
    }

    pub fn unscale(&self, c: usize, v: f64) -> f64 {
        (v + 1.0) * (self.max[c] - self.min[c]) / 2.0 + self.min[c]
    }

    /// d(original) / d(scaled) of column c.
    pub fn gain(&self, c: usize) -> f64 {
        (self.max[c] - self.min[c]) / 2.0
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// H x 2.
    pub w1: DMatrix<f64>,
    pub b1: DVector<f64>,
    /// n x H.
    pub w2: DMatrix<f64>,
    pub b2: DVector<f64>,
    pub input_scaling: Scaling,
    pub output_scaling: Scaling,
}

impl Mlp {
    pub fn param_count(hidden: usize, outputs: usize) -> usize {
        3 * hidden + outputs * (hidden + 1)
    }

    /// Nguyen-Widrow as Matlab's initnw: hidden weights of magnitude 0.7 H^(1/2) in random
    /// directions, biases spread over the same range, both doubled for tansig's active
    /// region [-2, 2]; the linear output layer (infinite active region) gets initnw's
    /// fallback, uniform in [-1, 1].
    pub fn nguyen_widrow(
        hidden: usize,
        input_scaling: Scaling,
        output_scaling: Scaling,
        seed: u64,
    ) -> Self {
        assert_eq!(input_scaling.len(), 2, "the network has two inputs");
        let outputs = output_scaling.len();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut uniform = || rng.random_range(-1.0f64..=1.0);
        let magnitude = 0.7 * (hidden as f64).sqrt();
        let mut w1 = DMatrix::zeros(hidden, 2);
        for j in 0..hidden {
            let (a, b) = (uniform(), uniform());
            let norm = a.hypot(b).max(f64::MIN_POSITIVE);
            w1[(j, 0)] = 2.0 * magnitude * a / norm;
            w1[(j, 1)] = 2.0 * magnitude * b / norm;
        }
        let b1 = DVector::from_fn(hidden, |j, _| {
            let spread = if hidden == 1 {
                0.0
            } else {
                -1.0 + 2.0 * j as f64 / (hidden - 1) as f64
            };
            2.0 * magnitude * spread * w1[(j, 0)].signum()
        });
        let w2 = DMatrix::from_fn(outputs, hidden, |_, _| uniform());
        let b2 = DVector::from_fn(outputs, |_, _| uniform());
        Self {
            w1,
            b1,
            w2,
            b2,
            input_scaling,
            output_scaling,
        }
    }

    pub fn hidden(&self) -> usize {
        self.w1.nrows()
    }

    pub fn outputs(&self) -> usize {
        self.w2.nrows()
    }

    pub fn n_params(&self) -> usize {
        Self::param_count(self.hidden(), self.outputs())
    }

    /// The weights in the layout of the module doc.
    pub fn params(&self) -> DVector<f64> {
        let (h, n) = (self.hidden(), self.outputs());
        let mut p = DVector::zeros(self.n_params());
        for j in 0..h {
            p[3 * j] = self.w1[(j, 0)];
            p[3 * j + 1] = self.w1[(j, 1)];
            p[3 * j + 2] = self.b1[j];
        }
        for k in 0..n {
            let o = 3 * h + k * (h + 1);
            for j in 0..h {
                p[o + j] = self.w2[(k, j)];
            }
            p[o + h] = self.b2[k];
        }
        p
    }

    pub fn set_params(&mut self, p: &DVector<f64>) {
        let (h, n) = (self.hidden(), self.outputs());
        assert_eq!(p.len(), self.n_params());
        for j in 0..h {
            self.w1[(j, 0)] = p[3 * j];
            self.w1[(j, 1)] = p[3 * j + 1];
            self.b1[j] = p[3 * j + 2];
        }
        for k in 0..n {
            let o = 3 * h + k * (h + 1);
            for j in 0..h {
                self.w2[(k, j)] = p[o + j];
            }
            self.b2[k] = p[o + h];
        }
    }

    /// The angles (original units) for end point `p`: the reference evaluation, also what
    /// a saved network reproduces bit for bit. ([`tansig`] is tanh to a few ulp, so another
    /// program using tanh agrees to about 1e-15.)
    pub fn predict(&self, p: [f64; 2]) -> Vec<f64> {
        let mut out = vec![0.0; self.outputs()];
        self.predict_into(p, &mut out);
        out
    }

    /// [`Mlp::predict`] into `out` (one per output), allocating nothing: for batches. Each
    /// output sums its bias and then the hidden terms in order, so the two agree bit for bit.
    pub fn predict_into(&self, p: [f64; 2], out: &mut [f64]) {
        let u = self.scaled_input(p);
        let n = self.outputs();
        out[..n].copy_from_slice(&self.b2.as_slice()[..n]);
        for j in 0..self.hidden() {
            let h = self.hidden_unit(u, j);
            for k in 0..n {
                out[k] += self.w2[(k, j)] * h;
            }
        }
        for (k, y) in out[..n].iter_mut().enumerate() {
            *y = self.output_scaling.unscale(k, *y);
        }
    }

    /// [`Mlp::pose`] into `out`, allocating nothing.
    pub fn pose_into(&self, p: [f64; 2], limits: &[f64], out: &mut [f64]) {
        self.predict_into(p, out);
        for (b, l) in out.iter_mut().zip(limits) {
            *b = b.clamp(-l, *l);
        }
    }

    /// The pose the arm takes for an end point: the network's angles held to the joint
    /// limits (radians, one per joint), as a controller must command them. Near the edge of
    /// the area a fit can overshoot a limit the data only touches.
    pub fn pose(&self, p: [f64; 2], limits: &[f64]) -> Vec<f64> {
        let mut beta = vec![0.0; self.outputs()];
        self.pose_into(p, limits, &mut beta);
        beta
    }

    fn scaled_input(&self, p: [f64; 2]) -> [f64; 3] {
        [
            self.input_scaling.scale(0, p[0]),
            self.input_scaling.scale(1, p[1]),
            1.0,
        ]
    }

    fn hidden_layer(&self, p: [f64; 2]) -> Vec<f64> {
        let u = self.scaled_input(p);
        (0..self.hidden()).map(|j| self.hidden_unit(u, j)).collect()
    }

    /// Hidden neuron j's output for the scaled input `u`.
    fn hidden_unit(&self, u: [f64; 3], j: usize) -> f64 {
        tansig(self.w1[(j, 0)] * u[0] + self.w1[(j, 1)] * u[1] + self.b1[j])
    }

    /// d output_k / d parameter at end point `p` (n x P, original units), written out term
    /// by term as the reference for the structured products.
    pub fn jacobian(&self, p: [f64; 2]) -> DMatrix<f64> {
        let (h, n) = (self.hidden(), self.outputs());
        let u = self.scaled_input(p);
        let hid = self.hidden_layer(p);
        let mut jac = DMatrix::zeros(n, self.n_params());
        for k in 0..n {
            let g = self.output_scaling.gain(k);
            let o = 3 * h + k * (h + 1);
            for j in 0..h {
                let d = 1.0 - hid[j] * hid[j];
                for c in 0..3 {
                    jac[(k, 3 * j + c)] = g * self.w2[(k, j)] * d * u[c];
                }
                jac[(k, o + j)] = g * hid[j];
            }
            jac[(k, o + h)] = g;
        }
        jac
    }

    /// d FK(outputs) / d parameter at end point `p` for an arm of `links` (2 x P): the
    /// forward-kinematics Jacobian times [`Mlp::jacobian`], the reference for the end-point
    /// rows of [`super::position`].
    pub fn end_point_jacobian(&self, p: [f64; 2], links: &[f64]) -> DMatrix<f64> {
        let fk = crate::arm::end_jacobian(links, &self.predict(p));
        DMatrix::from_fn(2, fk.len(), |d, i| fk[i][d]) * self.jacobian(p)
    }
}
