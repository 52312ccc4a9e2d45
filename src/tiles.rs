//! Pools: per active tile, the best `pool` feasible samples, in a total order (fitness
//! descending, then stream and index ascending) so that the kept set is independent of
//! the order candidates arrive in, and therefore of threads and executors.

use crate::sampling::Candidate;
use crate::scenario::MAX_LINKS;
use std::cmp::Ordering;

/// Which stage put a sample in its pool.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    Generated,
    Refined(u32),
    /// Drawn by smoothing for a short tile.
    Repaired,
}

/// Streams of repair batches start here, clear of generation (0) and refinement rounds
/// (round + 1).
pub const REPAIR_STREAM: u32 = 1 << 30;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub fitness: f32,
    pub stream: u32,
    pub index: u64,
    pub beta: [f32; MAX_LINKS],
    /// The end point (z = 0 for a planar arm).
    pub end: [f32; 3],
}

impl Sample {
    /// The end point in the plane (a planar arm's whole end point).
    pub fn end_xy(&self) -> [f32; 2] {
        [self.end[0], self.end[1]]
    }

    pub fn origin(&self) -> Origin {
        match self.stream {
            0 => Origin::Generated,
            s if s >= REPAIR_STREAM => Origin::Repaired,
            s => Origin::Refined(s - 1),
        }
    }

    /// `Less` means better: sorting ascending puts the best first.
    pub fn rank(&self, other: &Self) -> Ordering {
        other
            .fitness
            .total_cmp(&self.fitness)
            .then(self.stream.cmp(&other.stream))
            .then(self.index.cmp(&other.index))
    }
}

/// Repair samples put ahead of the pool's best, best first, so the pass's top candidates
/// include them.
pub fn put_ahead(pool: &mut Vec<Sample>, mut new: Vec<Sample>) {
    if new.is_empty() {
        return;
    }
    new.sort_unstable_by(Sample::rank);
    new.append(pool);
    *pool = new;
}

#[cfg(test)]
impl Sample {
    /// A unit test's sample: generated (stream 0), `index` to tell it apart, the first
    /// joints `joints` and the rest 0, its end point at the origin.
    pub(crate) fn of_joints(index: u64, fitness: f32, joints: &[f32]) -> Self {
        let mut beta = [0.0; MAX_LINKS];
        beta[..joints.len()].copy_from_slice(joints);
        Self {
            fitness,
            stream: 0,
            index,
            beta,
            end: [0.0; 3],
        }
    }
}

impl From<&Candidate> for Sample {
    fn from(c: &Candidate) -> Self {
        Self {
            fitness: c.fitness,
            stream: c.stream,
            index: c.index,
            beta: c.beta,
            end: c.end,
        }
    }
}

/// The best `cap` samples seen, sorted best first.
pub struct Pool {
    cap: usize,
    samples: Vec<Sample>,
}

impl Pool {
    pub fn new(cap: usize) -> Self {
        Self {
            cap,
            samples: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    fn is_full(&self) -> bool {
        self.samples.len() >= self.cap
    }

    /// Fitness a sample needs to possibly enter: the worst kept, once full.
    pub fn threshold(&self) -> f32 {
        match self.samples.last() {
            Some(w) if self.is_full() => w.fitness,
            _ => f32::NEG_INFINITY,
        }
    }

    /// Merges a batch of candidates: one sort and one linear merge, rather than a heap
    /// operation per candidate (which thrashed the cache on millions of them).
    pub fn merge(&mut self, mut new: Vec<Sample>) {
        if new.is_empty() {
            return;
        }
        new.sort_unstable_by(Sample::rank);
        new.truncate(self.cap);
        let old = std::mem::take(&mut self.samples);
        let mut out = Vec::with_capacity(self.cap.min(old.len() + new.len()));
        let (mut i, mut j) = (0, 0);
        while out.len() < self.cap && (i < old.len() || j < new.len()) {
            let take_old =
                j == new.len() || (i < old.len() && old[i].rank(&new[j]) != Ordering::Greater);
            if take_old {
                out.push(old[i]);
                i += 1;
            } else {
                out.push(new[j]);
                j += 1;
            }
        }
        self.samples = out;
    }

    pub fn sorted(&self) -> &[Sample] {
        &self.samples
    }
}

/// One pool per tile of the grid (inactive tiles stay empty), with the counts per tile.
pub struct Pools {
    pub pools: Vec<Pool>,
    pub active: Vec<bool>,
    pub landed: Vec<u64>,
    pub feasible: Vec<u64>,
}

impl Pools {
    pub fn new(active: &[bool], cap: usize) -> Self {
        let n = active.len();
        Self {
            pools: (0..n).map(|_| Pool::new(cap)).collect(),
            active: active.to_vec(),
            landed: vec![0; n],
            feasible: vec![0; n],
        }
    }

    /// Merges per-tile batches of samples, tiles in parallel.
    pub fn merge(&mut self, buckets: Vec<Vec<Sample>>) {
        use rayon::prelude::*;
        self.pools
            .par_iter_mut()
            .zip(buckets)
            .for_each(|(p, b)| p.merge(b));
    }

    pub fn thresholds(&self) -> Vec<f32> {
        self.pools.iter().map(Pool::threshold).collect()
    }

    pub fn all_full(&self) -> bool {
        self.pools
            .iter()
            .zip(&self.active)
            .all(|(p, &a)| !a || p.is_full())
    }

    pub fn full_count(&self) -> usize {
        self.pools
            .iter()
            .zip(&self.active)
            .filter(|(p, a)| **a && p.is_full())
            .count()
    }

    pub fn file(&mut self, r: &crate::sampling::BatchResult) {
        let mut buckets: Vec<Vec<Sample>> = vec![Vec::new(); self.pools.len()];
        for c in &r.candidates {
            buckets[c.tile as usize].push(Sample::from(c));
        }
        self.merge(buckets);
        for (a, b) in self.landed.iter_mut().zip(&r.landed) {
            *a += b;
        }
        for (a, b) in self.feasible.iter_mut().zip(&r.feasible) {
            *a += b;
        }
    }
}
