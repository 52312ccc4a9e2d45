//! The GPU's candidates re-evaluated by the scalar CPU kernel, so that the pools hold
//! CPU-exact values and the two executors differ only where the GPU rejected a sample right
//! at a boundary. It belongs to the sampling layer, which owns both executors: the GPU
//! executor only runs the device.

use super::gpu::{GpuCandidate, loosen};
use super::kernel::{self, Verdict};
use super::source;
use super::{Candidate, OwnedBatch, OwnedDraw, OwnedTables};
use rayon::prelude::*;

/// How the GPU's candidates agreed with their re-evaluation so far (boundary cases, for the
/// log).
#[derive(Clone, Copy, Debug, Default)]
pub struct Agreement {
    /// Candidates re-evaluated (the rest fell under a fresher threshold).
    pub reevaluated: u64,
    /// The CPU found infeasible, or in another tile.
    pub disagreed: u64,
    /// Largest |f_gpu - f_cpu| / max(1, |f_cpu|) among agreeing candidates.
    pub worst_fitness_rel: f32,
}

/// What one candidate's re-evaluation gave: the candidate if the CPU keeps it, whether the
/// CPU disagreed on its tile or feasibility, and the fitness difference if not.
struct Checked {
    keep: Option<Candidate>,
    disagreed: bool,
    fitness_rel: f32,
}

/// The candidates of one batch that the CPU kernel finds feasible and at least the
/// `thresholds` of their (CPU) tile, in the GPU's order; those under their tile's loosened
/// threshold are not re-evaluated. Runs on `pool`.
pub fn reevaluate(
    pool: &rayon::ThreadPool,
    batch: &OwnedBatch,
    tables: &OwnedTables,
    thresholds: &[f32],
    returned: &[GpuCandidate],
    agreement: &mut Agreement,
) -> Vec<Candidate> {
    let checked: Vec<Checked> = pool.install(|| {
        returned
            .par_iter()
            .filter(|c| c.fitness >= loosen(thresholds[c.tile as usize]))
            .map(|c| check(batch, tables, thresholds, c))
            .collect()
    });
    agreement.reevaluated += checked.len() as u64;
    let mut out = Vec::new();
    for c in checked {
        agreement.disagreed += c.disagreed as u64;
        agreement.worst_fitness_rel = agreement.worst_fitness_rel.max(c.fitness_rel);
        out.extend(c.keep);
    }
    out
}

/// Re-evaluates one candidate: its key gives its angles' source (a tile's box, by the key
/// numbering of `passes::sample_key`, or the joint limits).
fn check(
    batch: &OwnedBatch,
    tables: &OwnedTables,
    thresholds: &[f32],
    c: &GpuCandidate,
) -> Checked {
    let n = tables.params.n();
    let index = c.index();
    let tile = match batch.draw {
        OwnedDraw::Boxes { per_tile, .. } => Some((index / per_tile as u64) as u32),
        OwnedDraw::Range { .. } => None,
    };
    let o = kernel::evaluate(
        &tables.params,
        batch.stream,
        index,
        source(tile, &tables.boxes, n),
        &tables.active,
        &tables.boxes,
    );
    let agree = o.verdict == Verdict::Feasible && o.tile == c.tile as i32;
    let fitness_rel = if agree {
        (c.fitness - o.fitness).abs() / o.fitness.abs().max(1.0)
    } else {
        0.0
    };
    let keep = o.verdict == Verdict::Feasible && o.fitness >= thresholds[o.tile as usize];
    Checked {
        keep: keep.then(|| Candidate {
            tile: o.tile as u32,
            fitness: o.fitness,
            stream: batch.stream,
            index,
            beta: o.pose.beta,
            end: [o.pose.px[n - 1], o.pose.py[n - 1], 0.0],
        }),
        disagreed: !agree,
        fitness_rel,
    }
}
