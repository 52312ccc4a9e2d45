//! Batched evaluation, what training repeats every epoch: the rows prepared once in a
//! network's scaled space ([`Batch`]) and one forward pass over all of them ([`Forward`]).

use super::{Mlp, dot, tansig};
use crate::nn::position::{EndForward, EndPoints, PositionTerm};
use nalgebra::DMatrix;

impl Mlp {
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
        let labelled = batch.labelled;
        f.sse = if labelled == rows {
            dot(e, e)
        } else {
            e.chunks_exact(rows)
                .map(|c| dot(&c[..labelled], &c[..labelled]))
                .sum()
        };
        if let (Some(ep), Some(end)) = (&batch.end, f.end.as_mut()) {
            f.sse += end.compute(ep, &f.e, labelled, f.sse);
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
    /// The first `labelled` rows have angle targets; the rest, an end-point term's path
    /// points, only its residuals.
    pub(crate) labelled: usize,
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
            labelled: inputs.len(),
        }
    }

    /// A batch whose objective adds the end-point residuals of `term` (weight > 0, one link
    /// per output) to the angle residuals, and the term's path points as rows after the
    /// labelled ones, with end-point (and clearance) residuals only.
    pub fn with_position(
        net: &Mlp,
        inputs: &[[f64; 2]],
        targets: &[f64],
        term: &PositionTerm,
    ) -> Self {
        assert_eq!(term.links.len(), net.outputs(), "one link per output");
        let all: Vec<[f64; 2]> = inputs.iter().chain(&term.path).copied().collect();
        // A path point's angle targets are placeholders: its angle residuals do not count,
        // and target - residual is still its output.
        let mut t = targets.to_vec();
        t.resize(all.len() * net.outputs(), 0.0);
        Self {
            end: Some(EndPoints::new(&all, &t, term)),
            labelled: inputs.len(),
            ..Self::new(net, &all, &t)
        }
    }

    pub fn rows(&self) -> usize {
        self.u.nrows()
    }

    /// Number of residuals N: labelled rows times outputs, plus two per row (path points
    /// too) with end points.
    pub fn residuals(&self) -> usize {
        self.angle_residuals() + self.end.as_ref().map_or(0, |_| 2 * self.rows())
    }

    /// Whether the objective has the end-point residuals.
    pub fn has_end_points(&self) -> bool {
        self.end.is_some()
    }

    /// Number of angle residuals (labelled rows times outputs).
    pub fn angle_residuals(&self) -> usize {
        self.labelled * self.t.ncols()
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
