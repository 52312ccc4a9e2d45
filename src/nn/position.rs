//! The end-point term of the training objective (issue 11). The paper's networks learn the
//! angles of the preselected rows but are judged by where those angles put the end point;
//! this term adds, for a row with end point x_s and network angles beta_s, two residuals
//!
//!   rho_s = c (x_s - FK(beta_s)),  c = w / L,  L = the mean link length,
//!
//! so a miss of one mean link length weighs like an angle error of w radians, whatever the
//! arm's size (for the paper's arm, L = 25: at w = 1 a miss of 1 unit weighs 0.04 rad).
//! w = 0 is not this term with a zero factor: the batch then has no end points and training
//! takes the angle-only code path unchanged, bit for bit.
//!
//! Training with the term has two stages: first the angles alone, exactly as without it
//! (that fit picks the branch of the redundancy, the preselected poses; from random weights
//! the end-point term, blind to the branch, let one seed in three settle on poses 0.2 rad²
//! away from the rows), then [`PositionTerm::epochs`] more on both residual kinds.
//!
//! Jacobian: with P_s = c dFK/dbeta (2 x n; rotating joint i swings the end point about
//! p_{i-1}, so column i is c Σ_{l>=i} a_l (-sin alpha_l, cos alpha_l)) and G_s the output
//! Jacobian (n x P, original units, through mapminmax's gain), the end-point rows are
//! P_s G_s: two linear combinations of the n output rows. Hence
//! - Jᵀr = Σ_s G_sᵀ (e_s + P_sᵀ rho_s): the angle gradient of a modified residual, and
//! - JᵀJ gains Σ_s G_sᵀ P_sᵀ P_s G_s. With Q_s = P_s diag(g), a_sq = (Q_s W2)_q ∘ d_s and
//!   b_sq = (Q_s)_q, an end-point row is [a_sq ⊗ ũ_s | b_sq ⊗ h̃_s], so the blocks are
//!   hidden-hidden Σ_{s,q} a_sqj a_sql ũ_sc ũ_sc', output k with k' Σ_s (Q_sᵀQ_s)_kk' h̃_s h̃_sᵀ
//!   and hidden-output Σ_s (Σ_q a_sqj b_sqk) ũ_sc h̃_sm, each one product over the rows of
//!   per-row weights and the distinct products of ũ and h̃. The outputs are now coupled:
//!   JᵀJ is dense, no longer the arrow of [`super::mlp`].

use super::clearance::{ClearanceTerm, Hinge};
use super::mlp::{Batch, Forward, Mlp, dot, pair_block};
use crate::error::{Opt, OptionError};
use nalgebra::{DMatrix, Dyn, MatrixView};

/// The end-point term: its weight w, the arm it is measured on, and how long training
/// continues with it.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionTerm {
    /// w >= 0; 0 trains on the angles alone (the paper's objective).
    pub weight: f64,
    /// The arm's link lengths, one per network output.
    pub links: Vec<f64>,
    /// Epochs of the second stage, on both residual kinds, after the training on the
    /// angles alone.
    pub epochs: usize,
    /// The clearance residuals of [`super::clearance`], added in the second stage.
    pub clearance: Option<ClearanceTerm>,
    /// Points the network must follow, with no angle target: the second stage adds their
    /// end-point and clearance residuals (empty: none). With a scenario, its path every
    /// [`PATH_STEP`]: the rows are tile-sized samples of the area, and between them a fit
    /// that keeps the rows can still miss the path or cut an obstacle on it.
    pub path: Vec<[f64; 2]>,
}

/// Spacing of the path points of [`PositionTerm::path`], length units: a quarter of the
/// dense check's step, whose points then mostly fall between them. Measured with `run` on
/// every built-in: the best BR network's path error fell on eight of nine (obstacle 0.22 to
/// 0.12 %, wrap 1.56 to 1.19 %; ten-link's rose 0.23 to 0.50 %), the best LM's on seven
/// (ten-link 0.40 to 0.12 %; obstacle-fine's rose 0.20 to 0.23 %, obstacle's 0.22 to 0.24 %),
/// and wrap's dense poses that break a rule 9 to 6, for 220 to 310 points beside 540 to 2030
/// rows.
pub const PATH_STEP: f64 = crate::check::DENSE_STEP / 4.0;

/// `--position-epochs` of `train` and `run`. Measured on obstacle-refined at w = 20 (best BR
/// of seeds 1-3): 50 epochs of the second stage leave up to 0.22 % path error, 80 and 100
/// both 0.06 to 0.11 %; each costs about 4.3 ms on two cores, three times an epoch on the
/// angles alone, so 80 keeps the whole training within twice the angle-only one.
pub const DEFAULT_EPOCHS: usize = 80;

impl PositionTerm {
    /// The term on `s`'s arm: `weight` for `epochs`, with the clearance term of
    /// `clearance` (weight, margin) on its obstacles (none without obstacles or at weight
    /// 0), and `s`'s path as its path points. The one construction `run` and `train` share.
    pub fn for_scenario(
        s: &crate::scenario::Scenario,
        weight: f64,
        epochs: usize,
        clearance: (f64, Option<f64>),
    ) -> Self {
        Self {
            weight,
            links: s.arm.links.clone(),
            epochs,
            clearance: ClearanceTerm::for_scenario(s, clearance.0, clearance.1),
            path: crate::check::dense_path(&s.path, PATH_STEP),
        }
    }

    /// L, the length a residual is divided by: the mean link length.
    pub fn length_scale(&self) -> f64 {
        self.links.iter().sum::<f64>() / self.links.len() as f64
    }

    /// c = w / L.
    pub fn factor(&self) -> f64 {
        self.weight / self.length_scale()
    }
}

/// A weight is a finite number >= 0.
pub fn check_weight(w: f64) -> Result<(), OptionError> {
    if (0.0..=super::MAX_WEIGHT).contains(&w) {
        Ok(())
    } else {
        Err(OptionError::new(
            Opt::PositionWeight,
            crate::error::Num(w),
            format!("must be a number in [0, {}]", super::MAX_WEIGHT),
        ))
    }
}

/// A batch's end points, beside its scaled rows.
#[derive(Clone, Debug)]
pub(crate) struct EndPoints {
    /// c a_l: link lengths times the factor, so the sums below are already c FK.
    scaled_links: Vec<f64>,
    /// rows x 2: c x_s.
    target: DMatrix<f64>,
    /// rows x n: the angle targets in original units; an output is its target minus its
    /// residual.
    angles: DMatrix<f64>,
    /// The rows' end points, for the clearance term's F4 test.
    inputs: Vec<[f64; 2]>,
    links: Vec<f64>,
    length_scale: f64,
    clearance: Option<ClearanceTerm>,
}

impl EndPoints {
    pub fn new(inputs: &[[f64; 2]], targets: &[f64], term: &PositionTerm) -> Self {
        let (n, c) = (term.links.len(), term.factor());
        Self {
            scaled_links: term.links.iter().map(|a| c * a).collect(),
            target: DMatrix::from_fn(inputs.len(), 2, |s, d| c * inputs[s][d]),
            angles: DMatrix::from_fn(inputs.len(), n, |s, k| targets[s * n + k]),
            inputs: inputs.to_vec(),
            links: term.links.clone(),
            length_scale: term.length_scale(),
            clearance: term.clearance.clone().filter(|c| c.weight > 0.0),
        }
    }
}

/// What a forward pass keeps of the end points.
#[derive(Clone, Debug)]
pub(crate) struct EndForward {
    /// rows x 2: rho.
    pub rho: DMatrix<f64>,
    /// rows x n: the x and y rows of P_s.
    pub px: DMatrix<f64>,
    pub py: DMatrix<f64>,
    /// rows x n: e + Pᵀ rho, the residual the gradient terms see.
    pub eff: DMatrix<f64>,
    /// Σ e² of the angles alone.
    pub angle_sse: f64,
    /// The active clearance residuals.
    pub hinges: Vec<Hinge>,
}

impl EndForward {
    pub fn new(rows: usize, n: usize) -> Self {
        Self {
            rho: DMatrix::zeros(rows, 2),
            px: DMatrix::zeros(rows, n),
            py: DMatrix::zeros(rows, n),
            eff: DMatrix::zeros(rows, n),
            angle_sse: 0.0,
            hinges: Vec::new(),
        }
    }

    /// Fills every field from the angle residuals `e` (target - output, original units)
    /// whose sum of squares is `angle_sse`, of which the first `labelled` rows count (the
    /// rest are path points: their outputs only place the end points); returns Σ rho².
    pub fn compute(
        &mut self,
        ep: &EndPoints,
        e: &DMatrix<f64>,
        labelled: usize,
        angle_sse: f64,
    ) -> f64 {
        let (rows, n) = e.shape();
        let (px, py) = (self.px.as_mut_slice(), self.py.as_mut_slice());
        let (t, e) = (ep.angles.as_slice(), e.as_slice());
        // Column k first holds c a_k (-sin alpha_k, cos alpha_k), then the suffix sums.
        let mut alpha = vec![0.0; rows];
        for k in 0..n {
            let a = ep.scaled_links[k];
            let col = k * rows..(k + 1) * rows;
            let beta = t[col.clone()].iter().zip(&e[col.clone()]);
            for (((al, (t, e)), x), y) in alpha
                .iter_mut()
                .zip(beta)
                .zip(&mut px[col.clone()])
                .zip(&mut py[col])
            {
                *al += t - e;
                let (sn, cs) = al.sin_cos();
                *x = -a * sn;
                *y = a * cs;
            }
        }
        for k in (0..n.saturating_sub(1)).rev() {
            let (head, tail) = px.split_at_mut((k + 1) * rows);
            head[k * rows..]
                .iter_mut()
                .zip(&tail[..rows])
                .for_each(|(v, w)| *v += w);
            let (head, tail) = py.split_at_mut((k + 1) * rows);
            head[k * rows..]
                .iter_mut()
                .zip(&tail[..rows])
                .for_each(|(v, w)| *v += w);
        }
        // c FK = (Σ c a cos, Σ c a sin) = (py[:, 0], -px[:, 0]).
        let (tg, rho) = (ep.target.as_slice(), self.rho.as_mut_slice());
        for s in 0..rows {
            rho[s] = tg[s] - py[s];
            rho[rows + s] = tg[rows + s] + px[s];
        }
        let eff = self.eff.as_mut_slice();
        for k in 0..n {
            let col = k * rows..(k + 1) * rows;
            for (s, v) in eff[col.clone()].iter_mut().enumerate() {
                let e = if s < labelled { e[k * rows + s] } else { 0.0 };
                *v = e + px[k * rows + s] * rho[s] + py[k * rows + s] * rho[rows + s];
            }
        }
        self.angle_sse = angle_sse;
        dot(rho, rho) + self.add_clearance(ep, e)
    }

    /// The clearance residuals at the outputs (targets minus `e`), into `hinges` and the
    /// gradient residual; returns their Σ r².
    fn add_clearance(&mut self, ep: &EndPoints, e: &[f64]) -> f64 {
        self.hinges.clear();
        let Some(term) = &ep.clearance else {
            return 0.0;
        };
        let (rows, n) = self.eff.shape();
        let t = ep.angles.as_slice();
        let mut beta = vec![0.0; n];
        for s in 0..rows {
            for (k, b) in beta.iter_mut().enumerate() {
                *b = t[k * rows + s] - e[k * rows + s];
            }
            let x = ep.inputs[s];
            term.hinges(&ep.links, ep.length_scale, s, x, &beta, &mut self.hinges);
        }
        let mut sse = 0.0;
        for h in &self.hinges {
            sse += h.r * h.r;
            for (k, q) in h.q.iter().enumerate() {
                self.eff[(h.row, k)] += q * h.r;
            }
        }
        sse
    }
}

/// Index of the pair (i, j) = (j, i) among the i <= j of a packed symmetric matrix.
fn packed(i: usize, j: usize) -> usize {
    let (a, b) = (i.min(j), i.max(j));
    b * (b + 1) / 2 + a
}

/// Rows per pass of [`EndGaussNewton`]: its per-row buffers (about 680 columns) then stay
/// in cache between being filled and multiplied; whole-batch buffers (8 MB for 1680 rows)
/// made filling and reading them back half of its time.
const CHUNK: usize = 64;

/// The end-point part of JᵀJ (module doc), in buffers kept across epochs. Every block is
/// one product of per-row weights with the distinct products of ũ and h̃, accumulated over
/// chunks of rows: hidden-hidden (Σ_q a_qj a_ql) with the six ũ_c ũ_c' (1.9 M
/// multiply-adds for N = 1680, H = 19, n = 7), output-output (Q_sᵀQ_s)_kk' with h̃_m h̃_m'
/// (9.9 M) and hidden-output Σ_q a_qj b_qk with ũ_c h̃_m (13.4 M).
pub(crate) struct EndGaussNewton {
    /// CHUNK x 2n: Q_s, its x row then its y row.
    q: DMatrix<f64>,
    /// CHUNK x 2H: a_s0 then a_s1.
    a: DMatrix<f64>,
    /// CHUNK x H(H+1)/2: Σ_q a_qj a_ql packed.
    aa: DMatrix<f64>,
    /// CHUNK x 6: ũ_c ũ_c' in the order of [`pair_block`].
    uu: DMatrix<f64>,
    /// CHUNK x n(n+1)/2: (Q_sᵀQ_s)_kk' packed.
    qq: DMatrix<f64>,
    /// CHUNK x (H+1)(H+2)/2: h̃_m h̃_m' packed.
    hh: DMatrix<f64>,
    /// CHUNK x Hn: Σ_q a_qj b_qk at j n + k.
    ab: DMatrix<f64>,
    /// CHUNK x 3(H+1): ũ_c h̃_m at c (H+1) + m.
    uh: DMatrix<f64>,
    /// The sums over all rows: aaᵀuu, qqᵀhh, abᵀuh.
    hid: DMatrix<f64>,
    out: DMatrix<f64>,
    mixed: DMatrix<f64>,
}

/// Rows `s0..s0 + len` of column `c` of a column-major matrix.
fn col(m: &DMatrix<f64>, c: usize, s0: usize, len: usize) -> &[f64] {
    &m.as_slice()[c * m.nrows() + s0..][..len]
}

/// The first `len` rows of column `c`.
fn col_mut(m: &mut DMatrix<f64>, c: usize, len: usize) -> &mut [f64] {
    let r = m.nrows();
    &mut m.as_mut_slice()[c * r..][..len]
}

/// dst = a ∘ b + c ∘ d, elementwise.
fn two_products(dst: &mut [f64], a: &[f64], b: &[f64], c: &[f64], d: &[f64]) {
    for (i, v) in dst.iter_mut().enumerate() {
        *v = a[i] * b[i] + c[i] * d[i];
    }
}

/// dst = a ∘ b, elementwise.
fn product(dst: &mut [f64], a: &[f64], b: &[f64]) {
    for (i, v) in dst.iter_mut().enumerate() {
        *v = a[i] * b[i];
    }
}

impl EndGaussNewton {
    pub fn new(net: &Mlp) -> Self {
        let (h, n) = (net.hidden(), net.outputs());
        let (ph, pn, pt) = (h * (h + 1) / 2, n * (n + 1) / 2, (h + 1) * (h + 2) / 2);
        Self {
            q: DMatrix::zeros(CHUNK, 2 * n),
            a: DMatrix::zeros(CHUNK, 2 * h),
            aa: DMatrix::zeros(CHUNK, ph),
            uu: DMatrix::zeros(CHUNK, 6),
            qq: DMatrix::zeros(CHUNK, pn),
            hh: DMatrix::zeros(CHUNK, pt),
            ab: DMatrix::zeros(CHUNK, h * n),
            uh: DMatrix::zeros(CHUNK, 3 * (h + 1)),
            hid: DMatrix::zeros(ph, 6),
            out: DMatrix::zeros(pn, pt),
            mixed: DMatrix::zeros(h * n, 3 * (h + 1)),
        }
    }

    /// Adds the end-point part to `jj`, the angle part of the same pass.
    pub fn add_to(
        &mut self,
        net: &Mlp,
        batch: &Batch,
        f: &Forward,
        end: &EndForward,
        jj: &mut DMatrix<f64>,
    ) {
        self.hid.fill(0.0);
        self.out.fill(0.0);
        self.mixed.fill(0.0);
        for s0 in (0..batch.rows()).step_by(CHUNK) {
            let len = CHUNK.min(batch.rows() - s0);
            self.fill(net, batch, f, end, s0, len);
            add_cross(&mut self.hid, &self.aa, &self.uu, len);
            add_cross(&mut self.out, &self.qq, &self.hh, len);
            add_cross(&mut self.mixed, &self.ab, &self.uh, len);
        }
        self.scatter(net, jj);
        super::clearance::add_to_gauss_newton(net, batch, f, &end.hinges, jj);
    }

    /// The sums into their places in JᵀJ.
    fn scatter(&self, net: &Mlp, jj: &mut DMatrix<f64>) {
        let (h, n) = (net.hidden(), net.outputs());
        for l in 0..h {
            for j in 0..h {
                for cl in 0..3 {
                    for c in 0..3 {
                        jj[(3 * j + c, 3 * l + cl)] += self.hid[(packed(j, l), pair_block(c, cl))];
                    }
                }
            }
        }
        for k in 0..n {
            let ok = 3 * h + k * (h + 1);
            for k2 in 0..n {
                let o2 = 3 * h + k2 * (h + 1);
                for m2 in 0..=h {
                    for m in 0..=h {
                        let v = self.out[(packed(k, k2), packed(m, m2))];
                        // The angle part leaves the blocks of two outputs as they were.
                        if k == k2 {
                            jj[(ok + m, o2 + m2)] += v;
                        } else {
                            jj[(ok + m, o2 + m2)] = v;
                        }
                    }
                }
            }
            for m in 0..=h {
                for j in 0..h {
                    for c in 0..3 {
                        let v = self.mixed[(j * n + k, c * (h + 1) + m)];
                        jj[(3 * j + c, ok + m)] += v;
                        jj[(ok + m, 3 * j + c)] += v;
                    }
                }
            }
        }
    }

    /// The per-row weights and products of rows `s0..s0 + len`, column by column.
    fn fill(
        &mut self,
        net: &Mlp,
        batch: &Batch,
        f: &Forward,
        end: &EndForward,
        s0: usize,
        len: usize,
    ) {
        let (h, n) = (net.hidden(), net.outputs());
        for (d, p) in [&end.px, &end.py].into_iter().enumerate() {
            for k in 0..n {
                let g = batch.gain[k];
                let src = col(p, k, s0, len);
                col_mut(&mut self.q, d * n + k, len)
                    .iter_mut()
                    .zip(src)
                    .for_each(|(v, p)| *v = g * p);
            }
        }
        // a_qj = d_j ∘ Σ_k Q_qk w2_kj.
        for d in 0..2 {
            for j in 0..h {
                let dst = col_mut(&mut self.a, d * h + j, len);
                dst.fill(0.0);
                for k in 0..n {
                    let w = net.w2[(k, j)];
                    let qk = col(&self.q, d * n + k, 0, len);
                    dst.iter_mut().zip(qk).for_each(|(a, q)| *a += w * q);
                }
                dst.iter_mut()
                    .zip(col(&f.ht, j, s0, len))
                    .for_each(|(a, hv)| *a *= 1.0 - hv * hv);
            }
        }
        let (a, q) = (&self.a, &self.q);
        let ca = |c: usize| col(a, c, 0, len);
        let cq = |c: usize| col(q, c, 0, len);
        for l in 0..h {
            for j in 0..=l {
                let dst = col_mut(&mut self.aa, packed(j, l), len);
                two_products(dst, ca(j), ca(l), ca(h + j), ca(h + l));
            }
            for k in 0..n {
                let dst = col_mut(&mut self.ab, l * n + k, len);
                two_products(dst, ca(l), cq(k), ca(h + l), cq(n + k));
            }
        }
        for k2 in 0..n {
            for k in 0..=k2 {
                let dst = col_mut(&mut self.qq, packed(k, k2), len);
                two_products(dst, cq(k), cq(k2), cq(n + k), cq(n + k2));
            }
        }
        self.fill_inputs(batch, f, s0, len);
    }

    /// uu = ũ_c ũ_c', hh = h̃_m h̃_m' and uh = ũ_c h̃_m of rows `s0..s0 + len`.
    fn fill_inputs(&mut self, batch: &Batch, f: &Forward, s0: usize, len: usize) {
        let h = f.ht.ncols() - 1;
        let cu = |c: usize| col(&batch.u, c, s0, len);
        for (b, (c, c2)) in [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]
            .into_iter()
            .enumerate()
        {
            debug_assert_eq!(pair_block(c, c2), b);
            product(col_mut(&mut self.uu, b, len), cu(c), cu(c2));
        }
        for m2 in 0..=h {
            let b = col(&f.ht, m2, s0, len);
            for m in 0..=m2 {
                let dst = col_mut(&mut self.hh, packed(m, m2), len);
                product(dst, col(&f.ht, m, s0, len), b);
            }
            for c in 0..3 {
                product(col_mut(&mut self.uh, c * (h + 1) + m2, len), cu(c), b);
            }
        }
    }
}

/// acc += (the first `len` rows of a)ᵀ (the first `len` rows of b), through a transposed
/// view as in `mlp::gauss_newton::cross_columns`. nalgebra 0.35's `gemm_uninit` hands a
/// product to matrixmultiply (which honours the view's strides) exactly when every dimension
/// exceeds its SMALL_DIM = 5, and otherwise to the loop that writes past its output: there
/// the operand is copied. (The six columns of ũ_c ũ_c' are the smallest dimension here.)
fn add_cross(acc: &mut DMatrix<f64>, a: &DMatrix<f64>, b: &DMatrix<f64>, len: usize) {
    const VIEW_MIN: usize = 6;
    let (r, na) = (a.nrows(), a.ncols());
    if len.min(na).min(b.ncols()) < VIEW_MIN {
        *acc += a.rows(0, len).transpose() * b.rows(0, len);
        return;
    }
    let at = MatrixView::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        a.as_slice(),
        Dyn(na),
        Dyn(len),
        Dyn(r),
        Dyn(1),
    );
    acc.gemm(1.0, &at, &b.rows(0, len), 1.0);
}

#[cfg(test)]
mod tests;
