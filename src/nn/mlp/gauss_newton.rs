//! The Gauss-Newton products Jᵀe and JᵀJ over a batch, built from the structure that the
//! parameter layout of [`super`] gives J instead of from the (N n) x P Jacobian itself.

use super::{Batch, Forward, Mlp, dot};
use crate::nn::position::EndGaussNewton;
use nalgebra::{DMatrix, DVector, Dyn, MatrixView};

impl Mlp {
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
    /// E is the residual e + Pᵀ rho of [`crate::nn::position`], which gives their terms too.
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
        let labelled = batch.labelled;
        for j in 0..h {
            for s in 0..labelled {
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
        // A path point has no angle residuals: its rows of w are zero.
        for c in w.chunks_exact_mut(rows).take(6 * h) {
            c[labelled..].fill(0.0);
        }
        for c in w[6 * h * rows..].chunks_exact_mut(rows) {
            c[labelled..].fill(0.0);
        }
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
