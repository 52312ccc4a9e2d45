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

use super::position::{EndForward, EndGaussNewton, EndPoints, PositionTerm};
use nalgebra::{DMatrix, DVector, Dyn, MatrixView};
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
        let hidden = self.hidden_layer(p);
        (0..self.outputs())
            .map(|k| {
                let y =
                    (0..self.hidden()).fold(self.b2[k], |acc, j| acc + self.w2[(k, j)] * hidden[j]);
                self.output_scaling.unscale(k, y)
            })
            .collect()
    }

    /// The pose the arm takes for an end point: the network's angles held to the joint
    /// limits (radians, one per joint), as a controller must command them. Near the edge of
    /// the area a fit can overshoot a limit the data only touches.
    pub fn pose(&self, p: [f64; 2], limits: &[f64]) -> Vec<f64> {
        let mut beta = self.predict(p);
        for (b, l) in beta.iter_mut().zip(limits) {
            *b = b.clamp(-l, *l);
        }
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
        (0..self.hidden())
            .map(|j| tansig(self.w1[(j, 0)] * u[0] + self.w1[(j, 1)] * u[1] + self.b1[j]))
            .collect()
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

    /// The forward pass over a whole batch, kept for the Gauss-Newton products.
    pub fn forward(&self, batch: &Batch) -> Forward {
        let mut f = Forward::new(self, batch);
        self.forward_into(batch, &mut f);
        f
    }

    /// [`Mlp::forward`] into buffers from an earlier pass over the same batch: a fresh
    /// allocation of this size costs a page fault per 4 KiB, which was a fifth of training.
    /// The hidden layer is a plain column loop: nalgebra sends products with a dimension of
    /// 5 or less (here the 3 inputs) to a slow generic path, and this one vectorizes.
    pub fn forward_into(&self, batch: &Batch, f: &mut Forward) {
        let (h, n, rows) = (self.hidden(), self.outputs(), batch.rows());
        let u = batch.u.as_slice();
        let (u0, u1) = (&u[..rows], &u[rows..2 * rows]);
        let ht = f.ht.as_mut_slice();
        for j in 0..h {
            let (a, b, c) = (self.w1[(j, 0)], self.w1[(j, 1)], self.b1[j]);
            for ((v, x), y) in ht[j * rows..(j + 1) * rows].iter_mut().zip(u0).zip(u1) {
                *v = tansig(a * x + b * y + c);
            }
        }
        let mut w2t = DMatrix::zeros(h + 1, n);
        for k in 0..n {
            for j in 0..h {
                w2t[(j, k)] = self.w2[(k, j)];
            }
            w2t[(h, k)] = self.b2[k];
        }
        f.e.copy_from(&batch.t);
        f.e.gemm(-1.0, &f.ht, &w2t, 1.0);
        for k in 0..n {
            f.e.column_mut(k).scale_mut(batch.gain[k]);
        }
        let e = f.e.as_slice();
        f.sse = dot(e, e);
        if let (Some(ep), Some(end)) = (&batch.end, f.end.as_mut()) {
            f.sse += end.compute(ep, &f.e, f.sse);
        }
    }

    /// g_k w2[k, j]: the output weights as seen by residuals in original units.
    fn gained_w2(&self, batch: &Batch) -> DMatrix<f64> {
        let mut gw = self.w2.clone();
        for k in 0..self.outputs() {
            gw.row_mut(k).scale_mut(batch.gain[k]);
        }
        gw
    }

    /// Jᵀe without forming J: output block k is g_k H̃ᵀ e_k; the hidden block is Ũᵀ(D ∘ Q)
    /// with Q = E G W2. All dot products and axpys of contiguous columns. With end points,
    /// E is the residual e + Pᵀ rho of [`super::position`], which gives their terms too.
    pub fn gradient_terms(&self, batch: &Batch, f: &Forward) -> DVector<f64> {
        let (h, n, rows) = (self.hidden(), self.outputs(), batch.rows());
        let e = f.end.as_ref().map_or(&f.e, |end| &end.eff);
        fn col(m: &DMatrix<f64>, c: usize) -> &[f64] {
            &m.as_slice()[c * m.nrows()..(c + 1) * m.nrows()]
        }
        let mut je = DVector::zeros(self.n_params());
        for k in 0..n {
            let o = 3 * h + k * (h + 1);
            for m in 0..=h {
                je[o + m] = batch.gain[k] * dot(col(&f.ht, m), col(e, k));
            }
        }
        let mut r = vec![0.0; rows];
        for j in 0..h {
            r.fill(0.0);
            for k in 0..n {
                let w = batch.gain[k] * self.w2[(k, j)];
                for (rv, e) in r.iter_mut().zip(col(e, k)) {
                    *rv += w * e;
                }
            }
            for (rv, hv) in r.iter_mut().zip(col(&f.ht, j)) {
                *rv *= 1.0 - hv * hv;
            }
            for c in 0..3 {
                je[3 * j + c] = dot(col(&batch.u, c), &r);
            }
        }
        je
    }

    /// JᵀJ, see [`GaussNewton`] (allocating its buffers on every call).
    pub fn gauss_newton(&self, batch: &Batch, f: &Forward) -> DMatrix<f64> {
        let mut g = GaussNewton::new(self, batch);
        g.compute(self, batch, f);
        g.jj
    }
}

/// JᵀJ from the arrow structure, in buffers kept across epochs. With d_s = 1 - h_s²,
/// ũ_s = [x, y, 1] and h̃_s = [h_s, 1], a residual of output k has hidden part
/// g_k (w2_k ⊗ 1) ∘ (d_s ⊗ ũ_s) and output part g_k h̃_s, so the blocks are
/// - hidden-hidden (3j+c, 3l+c') = (W2ᵀG²W2)_jl Σ_s d_sj d_sl ũ_sc ũ_sc',
/// - output k with itself = g_k² H̃ᵀH̃, the same matrix for every k and no k-k' coupling,
/// - hidden-output k = g_k² w2_kj Σ_s d_sj ũ_sc h̃_s.
///
/// Only six products ũ_c ũ_c' are distinct, so the first block needs Dᵀ(D ∘ ũ_c ũ_c') for
/// those six (19 x 114 from N rows) and the rest [D∘ũ | H̃]ᵀ H̃: 6.2 M multiply-adds for
/// N = 1680, H = 19, instead of 10 M for the Gram matrix of [Z | H̃].
pub struct GaussNewton {
    /// rows x (7H + 1): [D∘x² | D∘xy | D∘y² | D∘x | D∘y | D | H̃].
    w: DMatrix<f64>,
    /// P x P.
    pub jj: DMatrix<f64>,
    /// The end-point part, for a batch with end points.
    end: Option<EndGaussNewton>,
}

/// Column block (0..6) of the weighted copies of D for the product ũ_c ũ_c'.
pub(crate) fn pair_block(c: usize, c2: usize) -> usize {
    match (c.min(c2), c.max(c2)) {
        (0, 0) => 0,
        (0, 1) => 1,
        (1, 1) => 2,
        (0, 2) => 3,
        (1, 2) => 4,
        _ => 5,
    }
}

/// (columns a0..a0+na of m)ᵀ (columns b0..b0+nb of m). Large products read the left
/// operand through a transposed view, which nalgebra hands with its strides to
/// matrixmultiply, saving the copy `.transpose()` makes of a tall matrix. nalgebra 0.35
/// sends products with a dimension of 5 or less to a generic loop that writes past its
/// output for views with a row stride (`axcpy_uninit` iterates over the strided slice's
/// length, not the row count): below a safe margin the operand is copied instead.
fn cross_columns(m: &DMatrix<f64>, a0: usize, na: usize, b0: usize, nb: usize) -> DMatrix<f64> {
    cross(m, a0, na, m, b0, nb)
}

/// (columns a0..a0+na of a)ᵀ (columns b0..b0+nb of b), as [`cross_columns`].
fn cross(
    a: &DMatrix<f64>,
    a0: usize,
    na: usize,
    b: &DMatrix<f64>,
    b0: usize,
    nb: usize,
) -> DMatrix<f64> {
    const VIEW_MIN: usize = 16;
    let r = a.nrows();
    debug_assert_eq!(r, b.nrows());
    if na.min(nb).min(r) < VIEW_MIN {
        return a.columns(a0, na).transpose() * b.columns(b0, nb);
    }
    let data = &a.as_slice()[a0 * r..(a0 + na) * r];
    let at = MatrixView::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        data,
        Dyn(na),
        Dyn(r),
        Dyn(r),
        Dyn(1),
    );
    at * b.columns(b0, nb)
}

impl GaussNewton {
    pub fn new(net: &Mlp, batch: &Batch) -> Self {
        let p = net.n_params();
        Self {
            w: DMatrix::zeros(batch.rows(), 7 * net.hidden() + 1),
            jj: DMatrix::zeros(p, p),
            end: batch.end.as_ref().map(|_| EndGaussNewton::new(net)),
        }
    }

    /// Fills `self.jj` for the pass `f` of `net` over `batch`.
    pub fn compute(&mut self, net: &Mlp, batch: &Batch, f: &Forward) {
        let (h, n, rows) = (net.hidden(), net.outputs(), batch.rows());
        let u = batch.u.as_slice();
        let (x, y) = (&u[..rows], &u[rows..2 * rows]);
        let w = self.w.as_mut_slice();
        let ht = f.ht.as_slice();
        for j in 0..h {
            for s in 0..rows {
                let hv = ht[j * rows + s];
                let d = 1.0 - hv * hv;
                let (dx, dy) = (d * x[s], d * y[s]);
                for (b, v) in [dx * x[s], dx * y[s], dy * y[s], dx, dy, d]
                    .into_iter()
                    .enumerate()
                {
                    w[(b * h + j) * rows + s] = v;
                }
            }
        }
        w[6 * h * rows..].copy_from_slice(ht);
        // ga[j, b H + l] = Σ_s d_sj d_sl (ũũ)_b; gb[c H + j, m] = Σ_s d_sj ũ_sc h̃_sm, and
        // gb[3H + m', m] = (H̃ᵀH̃)_m'm.
        let ga = cross_columns(&self.w, 5 * h, h, 0, 6 * h);
        let gb = cross_columns(&self.w, 3 * h, 4 * h + 1, 6 * h, h + 1);
        let gw = net.gained_w2(batch);
        let m = gw.transpose() * &gw;

        let jj = &mut self.jj;
        for l in 0..h {
            for cl in 0..3 {
                let b = 3 * l + cl;
                for j in 0..h {
                    for c in 0..3 {
                        jj[(3 * j + c, b)] = m[(j, l)] * ga[(j, pair_block(c, cl) * h + l)];
                    }
                }
            }
        }
        for k in 0..n {
            let g2 = batch.gain[k] * batch.gain[k];
            let o = 3 * h + k * (h + 1);
            for mb in 0..=h {
                for ma in 0..=h {
                    jj[(o + ma, o + mb)] = g2 * gb[(3 * h + ma, mb)];
                }
                for j in 0..h {
                    let wk = g2 * net.w2[(k, j)];
                    for c in 0..3 {
                        let v = wk * gb[(c * h + j, mb)];
                        jj[(3 * j + c, o + mb)] = v;
                        jj[(o + mb, 3 * j + c)] = v;
                    }
                }
            }
        }
        if let (Some(g), Some(end)) = (self.end.as_mut(), f.end.as_ref()) {
            g.add_to(net, batch, f, end, &mut self.jj);
        }
    }
}

/// Rows prepared in a network's scaled space: ũ = [x, y, 1] scaled, targets scaled, and
/// each output's gain back to original units; with an end-point term, the end points.
#[derive(Clone, Debug)]
pub struct Batch {
    /// rows x 3.
    pub(crate) u: DMatrix<f64>,
    /// rows x n, scaled targets.
    pub(crate) t: DMatrix<f64>,
    pub(crate) gain: Vec<f64>,
    pub(crate) end: Option<EndPoints>,
}

impl Batch {
    /// `targets` row-major with `net.outputs()` per row.
    pub fn new(net: &Mlp, inputs: &[[f64; 2]], targets: &[f64]) -> Self {
        let n = net.outputs();
        assert_eq!(targets.len(), inputs.len() * n, "one target row per input");
        let si = &net.input_scaling;
        let so = &net.output_scaling;
        let u = DMatrix::from_fn(inputs.len(), 3, |s, c| {
            if c == 2 {
                1.0
            } else {
                si.scale(c, inputs[s][c])
            }
        });
        let t = DMatrix::from_fn(inputs.len(), n, |s, k| so.scale(k, targets[s * n + k]));
        let gain = (0..n).map(|k| so.gain(k)).collect();
        Self {
            u,
            t,
            gain,
            end: None,
        }
    }

    /// A batch whose objective adds the end-point residuals of `term` (weight > 0, one link
    /// per output) to the angle residuals.
    pub fn with_position(
        net: &Mlp,
        inputs: &[[f64; 2]],
        targets: &[f64],
        term: &PositionTerm,
    ) -> Self {
        assert_eq!(term.links.len(), net.outputs(), "one link per output");
        Self {
            end: Some(EndPoints::new(inputs, targets, term)),
            ..Self::new(net, inputs, targets)
        }
    }

    pub fn rows(&self) -> usize {
        self.u.nrows()
    }

    /// Number of residuals N: rows times outputs, plus two per row with end points.
    pub fn residuals(&self) -> usize {
        self.t.len() + self.end.as_ref().map_or(0, |_| 2 * self.rows())
    }

    /// Whether the objective has the end-point residuals.
    pub fn has_end_points(&self) -> bool {
        self.end.is_some()
    }

    /// Number of angle residuals (rows times outputs).
    pub fn angle_residuals(&self) -> usize {
        self.t.len()
    }
}

/// One forward pass over a batch.
#[derive(Clone, Debug)]
pub struct Forward {
    /// rows x (H+1): tanh activations and a column of ones.
    pub(crate) ht: DMatrix<f64>,
    /// rows x n: target - output in original units.
    pub(crate) e: DMatrix<f64>,
    /// The sum of squares of every residual, the E_D of the objective.
    pub sse: f64,
    /// The end-point residuals, for a batch with end points.
    pub(crate) end: Option<EndForward>,
}

impl Forward {
    /// Buffers for passes of `net`'s shape over `batch`.
    pub fn new(net: &Mlp, batch: &Batch) -> Self {
        Self {
            ht: DMatrix::from_element(batch.rows(), net.hidden() + 1, 1.0),
            e: DMatrix::zeros(batch.rows(), net.outputs()),
            sse: 0.0,
            end: batch
                .end
                .as_ref()
                .map(|_| EndForward::new(batch.rows(), net.outputs())),
        }
    }

    /// Σ e² of the angle residuals alone.
    pub fn angle_sse(&self) -> f64 {
        self.end.as_ref().map_or(self.sse, |end| end.angle_sse)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A 2-4-3 network with scalings that are not the identity, on 9 rows.
    pub fn small() -> (Mlp, Vec<[f64; 2]>, Vec<f64>) {
        let si = Scaling {
            min: vec![-3.0, 1.0],
            max: vec![5.0, 4.0],
        };
        let so = Scaling {
            min: vec![-1.0, 0.0, -2.0],
            max: vec![2.0, 0.5, 3.0],
        };
        let net = Mlp::nguyen_widrow(4, si, so, 7);
        let inputs: Vec<[f64; 2]> = (0..9)
            .map(|i| [-3.0 + i as f64, 1.0 + 0.3 * ((i * 5) % 9) as f64])
            .collect();
        let targets = (0..27)
            .map(|i| ((i * 7) % 11) as f64 / 11.0 - 0.3)
            .collect();
        (net, inputs, targets)
    }

    fn dense(net: &Mlp, inputs: &[[f64; 2]]) -> DMatrix<f64> {
        let n = net.outputs();
        let mut j = DMatrix::zeros(inputs.len() * n, net.n_params());
        for (s, &p) in inputs.iter().enumerate() {
            j.rows_mut(s * n, n).copy_from(&net.jacobian(p));
        }
        j
    }

    #[test]
    fn tansig_is_tanh_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let mut x = -25.0;
        while x < 25.0 {
            let (t, e) = (tansig(x), f64::tanh(x));
            worst = worst.max((t - e).abs() / (e.abs() * f64::EPSILON).max(f64::MIN_POSITIVE));
            x += 1.234_567e-4;
        }
        for x in [0.0, -0.0, 1e-300, -1e-20, 1e-9, 30.0, -700.0, 1e300] {
            let (t, e) = (tansig(x), f64::tanh(x));
            assert!(
                (t - e).abs() <= 4.0 * f64::EPSILON * e.abs(),
                "{x}: {t} vs {e}"
            );
            assert_eq!(t.is_sign_negative(), e.is_sign_negative(), "{x}");
        }
        assert!(worst <= 4.0, "worst error {worst} ulp");
    }

    #[test]
    fn params_round_trip() {
        let (mut net, ..) = small();
        let p = net.params();
        let before = net.clone();
        net.set_params(&p);
        assert_eq!(net, before);
        assert_eq!(p.len(), 3 * 4 + 3 * 5);
    }

    #[test]
    fn nguyen_widrow_hidden_rows_have_the_stated_norm() {
        let (net, ..) = small();
        for j in 0..4 {
            let norm = net.w1.row(j).norm();
            assert!((norm - 1.4 * 2.0).abs() < 1e-12, "row {j}: {norm}");
        }
    }

    #[test]
    fn the_pose_is_the_prediction_held_to_the_joint_limits() {
        let (net, inputs, _) = small();
        let mut held = 0;
        for &p in &inputs {
            let (raw, limits) = (net.predict(p), [0.05, 1.0, 0.2]);
            let pose = net.pose(p, &limits);
            for k in 0..3 {
                if raw[k].abs() <= limits[k] {
                    assert_eq!(pose[k], raw[k]);
                } else {
                    assert_eq!(pose[k], limits[k].copysign(raw[k]));
                    held += 1;
                }
            }
        }
        assert!(held > 0, "some output beyond a limit");
    }

    #[test]
    fn batch_forward_matches_predict() {
        let (net, inputs, targets) = small();
        let batch = Batch::new(&net, &inputs, &targets);
        let f = net.forward(&batch);
        let mut sse = 0.0;
        for (s, &p) in inputs.iter().enumerate() {
            let y = net.predict(p);
            for k in 0..3 {
                let e = targets[s * 3 + k] - y[k];
                assert!((f.e[(s, k)] - e).abs() < 1e-12);
                sse += e * e;
            }
        }
        assert!((f.sse - sse).abs() < 1e-10 * sse);
    }

    #[test]
    fn structured_products_match_dense_jacobian() {
        let (net, inputs, targets) = small();
        check_structured_products(&net, &inputs, &targets);
    }

    /// Large enough for the view path of `cross_columns` (every dimension >= 16).
    #[test]
    fn structured_products_match_dense_jacobian_2_16_7() {
        let data = crate::nn::data::synthetic(40, &[25.0; 7], 3);
        let net = crate::nn::new_network(&data, 16, 5).unwrap();
        check_structured_products(&net, &data.inputs, &data.targets);
    }

    fn check_structured_products(net: &Mlp, inputs: &[[f64; 2]], targets: &[f64]) {
        let n = net.outputs();
        let batch = Batch::new(net, inputs, targets);
        let f = net.forward(&batch);
        let j = dense(net, inputs);
        let e = DVector::from_fn(inputs.len() * n, |r, _| f.e[(r / n, r % n)]);
        let jj = j.transpose() * &j;
        let je = j.transpose() * &e;
        let s_jj = net.gauss_newton(&batch, &f);
        let s_je = net.gradient_terms(&batch, &f);
        assert!(
            (&s_jj - &jj).amax() <= 1e-12 * jj.amax(),
            "JᵀJ differs by {}",
            (&s_jj - &jj).amax()
        );
        assert!(
            (&s_je - &je).amax() <= 1e-12 * je.amax(),
            "Jᵀe differs by {}",
            (&s_je - &je).amax()
        );
    }
}
