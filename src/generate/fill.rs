//! Generation (SPEC 3): rounds of samples from the joint limits into per-tile pools, until
//! every active tile's pool is full, more samples stop helping ([`super::stop`]) or the
//! budget is spent.

use super::GenerateError;
use super::stop::{Before, Stop, StopReason};
use crate::progress::Progress;
use crate::sampling::spatial::{SpatialParams, SpatialSampler, SpatialTables};
use crate::sampling::{
    Backend, BatchResult, Draw, Params, SampleBatch, SamplingError, Tables, Ticket,
};
use crate::scenario::spatial::SpatialScenario;
use crate::scenario::{Grid, Sampling, Scenario};
use crate::tiles::{Pool, Pools, Sample};
use std::collections::VecDeque;
use std::time::Instant;

/// Largest generation round; pools are checked for fullness between rounds.
pub const ROUND: u64 = 1 << 24;

/// Samples in generation round `k`: 2^20 doubling up to [`ROUND`], so thresholds exist
/// early (few candidates come back) while later rounds stay large. A function of `k` only,
/// so every executor draws exactly the same samples before it stops.
pub fn round_size(k: u32) -> u64 {
    (1u64 << 20).checked_shl(k).unwrap_or(ROUND).min(ROUND)
}

/// The pools after generation.
pub struct Filled {
    pub pools: Pools,
    pub drawn: u64,
    pub stop: Stop,
    pub sampling_seconds: f64,
}

impl Filled {
    pub(super) fn budget_spent(&self) -> bool {
        self.stop.reason == StopReason::BudgetSpent
    }

    pub fn pooled(&self) -> Vec<usize> {
        self.pools.pools.iter().map(Pool::len).collect()
    }

    pub fn feasible_total(&self) -> u64 {
        self.pools.feasible.iter().sum()
    }

    /// Per tile, best first.
    pub fn sorted(&self) -> Vec<Vec<Sample>> {
        self.pools
            .pools
            .iter()
            .map(|p| p.sorted().to_vec())
            .collect()
    }
}

/// What generation's rounds need of an executor, whatever the arm: rounds submitted ahead
/// (a GPU computes while the host files), collected in order with the pools' fresh
/// thresholds, or discarded unfiled.
pub(crate) trait Rounds {
    type Ticket;
    /// Rounds of [`ROUND`] samples worth submitting ahead of the one being filed.
    fn ahead(&self) -> usize;
    fn submit(
        &mut self,
        thresholds: &[f32],
        batch: SampleBatch,
    ) -> Result<Self::Ticket, SamplingError>;
    fn collect(
        &mut self,
        ticket: Self::Ticket,
        thresholds: &[f32],
    ) -> Result<BatchResult, SamplingError>;
    fn discard(&mut self, ticket: Self::Ticket);
}

/// A planar arm's rounds on the run's backend.
struct PlanarRounds<'a> {
    backend: &'a mut Backend,
    params: Params,
    active: Vec<u32>,
}

impl Rounds for PlanarRounds<'_> {
    type Ticket = Ticket;

    fn ahead(&self) -> usize {
        self.backend.rounds_ahead(ROUND)
    }

    fn submit(&mut self, thresholds: &[f32], batch: SampleBatch) -> Result<Ticket, SamplingError> {
        let tables = Tables {
            params: &self.params,
            active: &self.active,
            boxes: &[],
            thresholds,
        };
        self.backend.submit(&tables, &[batch])
    }

    fn collect(
        &mut self,
        ticket: Ticket,
        thresholds: &[f32],
    ) -> Result<BatchResult, SamplingError> {
        Ok(self
            .backend
            .collect(ticket, thresholds)?
            .pop()
            .expect("one result per batch"))
    }

    fn discard(&mut self, ticket: Ticket) {
        self.backend.discard(ticket);
    }
}

/// A spatial arm's rounds on the spatial CPU sampler: each runs when submitted.
struct SpatialRounds<'a> {
    sampler: &'a SpatialSampler,
    params: SpatialParams,
    active: Vec<u32>,
}

impl Rounds for SpatialRounds<'_> {
    type Ticket = BatchResult;

    fn ahead(&self) -> usize {
        1
    }

    fn submit(
        &mut self,
        thresholds: &[f32],
        batch: SampleBatch,
    ) -> Result<BatchResult, SamplingError> {
        let tables = SpatialTables {
            params: &self.params,
            active: &self.active,
            boxes: &[],
            thresholds,
        };
        Ok(self.sampler.run(&tables, &batch))
    }

    fn collect(&mut self, done: BatchResult, _: &[f32]) -> Result<BatchResult, SamplingError> {
        Ok(done)
    }

    fn discard(&mut self, _: BatchResult) {}
}

pub(super) fn fill(
    s: &Scenario,
    grid: &Grid,
    backend: &mut Backend,
    progress: &dyn Progress,
) -> Result<Filled, GenerateError> {
    let mut rounds = PlanarRounds {
        backend,
        params: Params::new(s, grid, s.sampling.seed),
        active: grid.active.iter().map(|&a| a as u32).collect(),
    };
    // Tiles beyond the arm's reach are unreachable before sampling starts: no pool waits.
    let reach = grid.within_reach(s.reach());
    fill_rounds(&mut rounds, &reach, &s.sampling, s.smoothing.keep, progress)
}

/// Generation's rounds over a spatial scenario's voxels, on the spatial CPU sampler: the
/// planar rounds, pools and stopping rule.
pub fn fill_voxels(
    s: &SpatialScenario,
    grid: &Grid,
    sampler: &SpatialSampler,
    progress: &dyn Progress,
) -> Result<Filled, GenerateError> {
    let mut rounds = SpatialRounds {
        sampler,
        params: SpatialParams::new(s, grid, s.file.sampling.seed),
        active: grid.active.iter().map(|&a| a as u32).collect(),
    };
    let first = s.arm().points(&vec![0.0; s.n_joints()])[1];
    let reach = grid.voxels_within(first, s.arm().reach_from_first_joint());
    fill_rounds(
        &mut rounds,
        &reach,
        &s.file.sampling,
        s.file.smoothing.keep,
        progress,
    )
}

/// Rounds of samples from the joint limits into the pools of the tiles in `reach`, until
/// every pool is full, more samples stop helping, or the budget is spent.
fn fill_rounds<R: Rounds>(
    exec: &mut R,
    reach: &[bool],
    sampling: &Sampling,
    keep: usize,
    progress: &dyn Progress,
) -> Result<Filled, GenerateError> {
    let mut pools = Pools::new(reach, sampling.pool);
    let mut sampling_seconds = 0.0;
    let budget = sampling.budget;
    progress.start("sampling", "samples", budget);
    let mut drawn = 0u64;
    let active_tiles = pools.active.iter().filter(|&&a| a).count();
    // Rounds are submitted ahead of the one being filed, so a GPU computes while the host
    // files; a round past the stop is discarded unfiled, so every executor files the same
    // rounds. Thresholds only rise, so a round submitted early returns a superset of its
    // candidates, cut to the fresh thresholds when it is collected.
    let mut in_flight: VecDeque<(R::Ticket, u64)> = VecDeque::new();
    let mut next = 0u64;
    let mut round = 0;
    let cap = sampling.pool;
    let mut stalled = false;
    while drawn < budget && !pools.all_full() && !stalled {
        if let Err(e) = super::go_on(progress) {
            for (ticket, _) in in_flight {
                exec.discard(ticket);
            }
            return Err(e);
        }
        while in_flight.len() < exec.ahead() && next < budget {
            let count = round_size(round).min(budget - next);
            round += 1;
            let batch = SampleBatch {
                stream: 0,
                draw: Draw::Range { first: next, count },
            };
            let t = Instant::now();
            in_flight.push_back((exec.submit(&pools.thresholds(), batch)?, count));
            sampling_seconds += t.elapsed().as_secs_f64();
            next += count;
        }
        let (ticket, count) = in_flight.pop_front().expect("a round in flight");
        let t = Instant::now();
        let r = exec.collect(ticket, &pools.thresholds())?;
        sampling_seconds += t.elapsed().as_secs_f64();
        let before = Before::of(&pools, keep);
        pools.file(&r);
        drawn += count;
        stalled = drawn < budget && before.stalled(&pools, keep, cap, count);
        progress.advance(
            drawn,
            &format!("{}/{} tiles full", pools.full_count(), active_tiles),
        );
    }
    for (ticket, _) in in_flight {
        exec.discard(ticket);
    }
    progress.finish();
    let reason = if pools.all_full() {
        StopReason::PoolsFull
    } else if stalled {
        StopReason::Stalled
    } else {
        StopReason::BudgetSpent
    };
    Ok(Filled {
        stop: Stop::of(reason, &pools, cap),
        pools,
        drawn,
        sampling_seconds,
    })
}
