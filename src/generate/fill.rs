//! Generation (SPEC 3): rounds of samples from the joint limits into per-tile pools, until
//! every active tile's pool is full, more samples stop helping ([`super::stop`]) or the
//! budget is spent.

use super::GenerateError;
use super::stop::{Before, Stop, StopReason};
use crate::progress::Progress;
use crate::sampling::{Backend, Draw, Params, SampleBatch, Tables, Ticket};
use crate::scenario::{Grid, Scenario};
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
pub(super) struct Filled {
    pub pools: Pools,
    pub drawn: u64,
    pub stop: Stop,
    pub sampling_seconds: f64,
}

impl Filled {
    pub fn budget_spent(&self) -> bool {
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

pub(super) fn fill(
    s: &Scenario,
    grid: &Grid,
    backend: &mut Backend,
    progress: &dyn Progress,
) -> Result<Filled, GenerateError> {
    let params = Params::new(s, grid, s.sampling.seed);
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    // Tiles beyond the arm's reach are unreachable before sampling starts: no pool waits.
    let mut pools = Pools::new(&grid.within_reach(s.reach()), s.sampling.pool);
    let mut sampling_seconds = 0.0;
    let budget = s.sampling.budget;
    progress.start("sampling", "samples", budget);
    let mut drawn = 0u64;
    let active_tiles = pools.active.iter().filter(|&&a| a).count();
    // Rounds are submitted ahead of the one being filed, so a GPU computes while the host
    // files; a round past the stop is discarded unfiled, so every executor files the same
    // rounds. Thresholds only rise, so a round submitted early returns a superset of its
    // candidates, cut to the fresh thresholds when it is collected.
    let mut in_flight: VecDeque<(Ticket, u64)> = VecDeque::new();
    let mut next = 0u64;
    let mut round = 0;
    let (keep, cap) = (s.smoothing.keep, s.sampling.pool);
    let mut stalled = false;
    while drawn < budget && !pools.all_full() && !stalled {
        if let Err(e) = super::go_on(progress) {
            for (ticket, _) in in_flight {
                backend.discard(ticket);
            }
            return Err(e);
        }
        while in_flight.len() < backend.rounds_ahead(ROUND) && next < budget {
            let count = round_size(round).min(budget - next);
            round += 1;
            let thresholds = pools.thresholds();
            let tables = Tables {
                params: &params,
                active: &active,
                boxes: &[],
                thresholds: &thresholds,
            };
            let batch = SampleBatch {
                stream: 0,
                draw: Draw::Range { first: next, count },
            };
            let t = Instant::now();
            in_flight.push_back((backend.submit(&tables, &[batch])?, count));
            sampling_seconds += t.elapsed().as_secs_f64();
            next += count;
        }
        let (ticket, count) = in_flight.pop_front().expect("a round in flight");
        let t = Instant::now();
        let r = backend
            .collect(ticket, &pools.thresholds())?
            .pop()
            .expect("one result per batch");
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
        backend.discard(ticket);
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
