//! When generation stops (issue 35): every pool full, the budget spent, or more samples
//! stopped helping. A long arm's pools at the edge of its reach fill so slowly that the
//! budget ran out first, minutes after the data had stopped changing; the stall rule ends
//! generation there, between rounds, from the pools alone, so every executor stops after
//! the same round.

use crate::tiles::Pools;

/// The short pools' `keep`-th best fitness must rise, summed, by more than this share of
/// their summed spread (best minus worst) over a round for the round to count as helping.
pub const STALL_RISE: f32 = 0.01;

/// Why generation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every active pool within reach holds `pool` samples.
    PoolsFull,
    /// Over a round the short pools stopped improving, and some of them fill too slowly
    /// to ever fill ([`Before::stalled`]).
    Stalled,
    BudgetSpent,
}

impl StopReason {
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::PoolsFull => "every pool full",
            StopReason::Stalled => "more samples stopped helping",
            StopReason::BudgetSpent => "budget spent",
        }
    }
}

/// Why generation stopped, and how full the pools were then.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stop {
    pub reason: StopReason,
    /// Active tiles within reach, those any feasible sample reached, and the full ones.
    pub pools: usize,
    pub reached: usize,
    pub full: usize,
    /// Samples in the emptiest reached pool, and the reached pools' mean fill (% of `pool`).
    pub least: usize,
    pub mean_fill_pct: f64,
}

impl Stop {
    pub fn of(reason: StopReason, pools: &Pools, cap: usize) -> Stop {
        let active: Vec<usize> = pools
            .pools
            .iter()
            .zip(&pools.active)
            .filter(|(_, a)| **a)
            .map(|(p, _)| p.len())
            .collect();
        let reached: Vec<usize> = active.iter().copied().filter(|&n| n > 0).collect();
        let mean = reached.iter().sum::<usize>() as f64 / reached.len().max(1) as f64;
        Stop {
            reason,
            pools: active.len(),
            reached: reached.len(),
            full: reached.iter().filter(|&&n| n >= cap).count(),
            least: reached.iter().copied().min().unwrap_or(0),
            mean_fill_pct: 100.0 * mean / cap as f64,
        }
    }

    /// The reason and the pools' fill, for stdout's line and report.md's row.
    pub fn describe(&self, cap: usize) -> String {
        format!(
            "{}; {} of {} reached pools full, the emptiest holds {} of {}, {:.1} % filled on average",
            self.reason.as_str(),
            self.full,
            self.reached,
            self.least,
            cap,
            self.mean_fill_pct
        )
    }
}

/// Uniform samples still help while more than one reached pool in this many is short.
pub const STALL_SHORT_SHARE: usize = 16;

/// A short pool that the last round's rate would not fill within this many more samples
/// is in the long tail, where uniform samples reach it too rarely to matter.
pub const STALL_HORIZON: u64 = 8 * super::fill::ROUND;

/// Per tile, what the stall rule compares across a round: the pool's size and its
/// `keep`-th best fitness (None below `keep` samples).
pub(super) struct Before {
    len: Vec<usize>,
    kth: Vec<Option<f32>>,
}

/// The short pools over one round, summed.
#[derive(Default)]
struct Tally {
    /// Pools holding any sample, and those short of `pool`.
    reached: usize,
    short: usize,
    /// Reached for the first time.
    new: usize,
    /// Below `keep` samples and coming to `keep` within the horizon.
    nearing_keep: usize,
    /// In the long tail: not full within the horizon.
    tail: usize,
    /// The `keep`-th best fitness's rise and the pool's spread (best minus worst).
    rise: f64,
    spread: f64,
}

impl Before {
    pub fn of(pools: &Pools, keep: usize) -> Before {
        Before {
            len: pools.pools.iter().map(|p| p.len()).collect(),
            kth: pools
                .pools
                .iter()
                .map(|p| p.sorted().get(keep - 1).map(|s| s.fitness))
                .collect(),
        }
    }

    /// Whether the full-size round of `count` samples just filed showed that more samples
    /// stopped helping: no tile reached for the first time, none below `keep` samples that
    /// would come to `keep` within [`STALL_HORIZON`], at most one reached pool in
    /// [`STALL_SHORT_SHARE`] short and most of those in the long tail, and the short pools'
    /// `keep`-th best fitness risen, summed, by at most [`STALL_RISE`] of their summed
    /// spread.
    pub fn stalled(&self, pools: &Pools, keep: usize, cap: usize, count: u64) -> bool {
        if count < super::fill::ROUND {
            return false;
        }
        let t = self.tally(pools, keep, cap, STALL_HORIZON as f64 / count as f64);
        t.new == 0
            && t.nearing_keep == 0
            && t.short * STALL_SHORT_SHARE <= t.reached
            && t.tail * 2 > t.short
            && t.rise <= STALL_RISE as f64 * t.spread
    }

    fn tally(&self, pools: &Pools, keep: usize, cap: usize, ahead: f64) -> Tally {
        let mut t = Tally::default();
        for (i, (p, _)) in pools
            .pools
            .iter()
            .zip(&pools.active)
            .enumerate()
            .filter(|(_, (_, a))| **a)
        {
            let (was, s) = (self.len[i], p.sorted());
            t.reached += usize::from(!s.is_empty());
            if s.is_empty() || s.len() >= cap {
                continue;
            }
            t.short += 1;
            if was == 0 {
                t.new += 1;
                continue;
            }
            let projected = s.len() as f64 + (s.len() - was) as f64 * ahead;
            if s.len() < keep {
                t.nearing_keep += usize::from(projected >= keep as f64);
                t.tail += 1;
                continue;
            }
            t.tail += usize::from(projected < cap as f64);
            if let Some(k) = self.kth[i] {
                t.rise += (s[keep - 1].fitness - k) as f64;
                t.spread += (s[0].fitness - s[s.len() - 1].fitness) as f64;
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::fill::ROUND;
    use crate::tiles::Sample;

    const KEEP: usize = 5;
    const CAP: usize = 100;
    /// Full pools beside the tiles a test looks at: room for two short pools in 16.
    const FULL: usize = 31;

    /// Adds to each tile's pool (after the [`FULL`] full ones) the samples of `fitness`
    /// given for it; indices run on from `*next` so every sample is new.
    fn add(pools: &mut Pools, next: &mut u64, per_tile: &[Vec<f32>]) {
        let mut buckets: Vec<Vec<Sample>> = vec![Vec::new(); FULL];
        buckets.extend(per_tile.iter().map(|fs| {
            fs.iter()
                .map(|&f| {
                    *next += 1;
                    Sample::of_joints(*next, f, &[0.0])
                })
                .collect()
        }));
        pools.merge(buckets);
    }

    /// [`FULL`] full pools, then `first`'s tiles (active) with the samples given; the
    /// rule's verdict on a round of `count` samples that adds `then`.
    fn verdict(first: &[Vec<f32>], then: &[Vec<f32>], count: u64) -> bool {
        let mut pools = Pools::new(&vec![true; FULL + first.len()], CAP);
        let mut next = 0;
        let full: Vec<Sample> = (0..CAP)
            .map(|i| Sample::of_joints(i as u64, i as f32, &[0.0]))
            .collect();
        let mut b: Vec<Vec<Sample>> = vec![full; FULL];
        b.extend(first.iter().map(|_| Vec::new()));
        pools.merge(b);
        next += CAP as u64;
        add(&mut pools, &mut next, first);
        let before = Before::of(&pools, KEEP);
        add(&mut pools, &mut next, then);
        before.stalled(&pools, KEEP, CAP, count)
    }

    /// A short pool of 50 samples (fitness 0..50), an unreached tile, and a round that adds
    /// `short` to the short pool.
    fn round(short: Vec<f32>, count: u64) -> bool {
        let half: Vec<f32> = (0..50).map(|i| i as f32).collect();
        verdict(&[half, vec![]], &[short, vec![]], count)
    }

    #[test]
    fn a_slow_pool_whose_best_stay_put_has_stalled() {
        // One poor sample in a full round: far from full in 8 more, the 5th best unchanged.
        assert!(round(vec![-1.0], ROUND));
    }

    #[test]
    fn a_pool_that_the_next_rounds_fill_has_not() {
        // 10 samples a round fill the 50 missing within the horizon.
        assert!(!round(vec![-1.0; 10], ROUND));
    }

    #[test]
    fn a_rising_kth_best_keeps_sampling() {
        // 5 better samples lift the 5th best from 45 to 49.5: 9 % of the spread, not < 1 %.
        assert!(!round(vec![49.5; 5], ROUND));
        // A lift of 0.4, under 1 % of the spread of 49, has stalled.
        assert!(round(vec![45.4; 1], ROUND));
    }

    #[test]
    fn only_full_size_rounds_are_judged() {
        assert!(!round(vec![-1.0], ROUND / 2));
    }

    #[test]
    fn many_short_pools_keep_sampling() {
        // Three short pools beside 31 full ones: more than one in 16, each stalled alone;
        // two are at most one in 16.
        let half: Vec<f32> = (0..50).map(|i| i as f32).collect();
        let first = [half.clone(), half.clone(), half];
        let then = [vec![-1.0], vec![-1.0], vec![-1.0]];
        assert!(!verdict(&first, &then, ROUND));
        assert!(verdict(&first[..2], &then[..2], ROUND));
    }

    #[test]
    fn a_newly_reached_tile_keeps_sampling() {
        let half: Vec<f32> = (0..50).map(|i| i as f32).collect();
        assert!(!verdict(&[half, vec![]], &[vec![-1.0], vec![3.0]], ROUND));
    }

    #[test]
    fn a_pool_below_keep_blocks_only_while_it_nears_keep() {
        let half: Vec<f32> = (0..50).map(|i| i as f32).collect();
        let two = vec![1.0, 2.0];
        // Nothing new for the pool of 2: it stays below keep, and the short pools stalled.
        assert!(verdict(
            &[half.clone(), two.clone()],
            &[vec![-1.0], vec![]],
            ROUND
        ));
        // One more for it: 3 + 8 rounds of 1 reach keep, so sampling goes on.
        assert!(!verdict(&[half, two], &[vec![-1.0], vec![0.5]], ROUND));
    }

    #[test]
    fn the_stop_counts_the_reached_pools() {
        let mut pools = Pools::new(&[true, true, true, false], 4);
        let s = |i: u64| Sample::of_joints(i, 1.0, &[0.0]);
        pools.merge(vec![
            (0..4).map(s).collect(),
            (4..6).map(s).collect(),
            vec![],
            vec![],
        ]);
        let s = Stop::of(StopReason::Stalled, &pools, 4);
        assert_eq!((s.pools, s.reached, s.full, s.least), (3, 2, 1, 2));
        assert_eq!(s.mean_fill_pct, 75.0);
    }
}
