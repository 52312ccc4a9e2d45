//! The generation pipeline: sample into pools, smooth, refine, select (SPEC sections 3-7).

use crate::sampling::gpu::AdapterSummary;
use crate::sampling::{Backend, Batch, Draw, Params, SamplingError, Tables, Ticket, kernel};
use crate::scenario::{Grid, Scenario};
use crate::smoothing::{self, Smoothed, TilePass};
use crate::tiles::{Origin, Pool, Pools, Sample};
use indicatif::{ProgressBar, ProgressStyle};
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

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Shortfall {
    /// No feasible sample ever landed in the tile.
    NothingFeasible,
    /// The sample budget ran out before the pool filled, and too few survived.
    BudgetSpent,
    /// Smoothing deleted every sample.
    EmptiedBySmoothing,
    /// Fewer than `keep` compatible samples survived smoothing.
    FewCompatible,
}

impl Shortfall {
    pub fn as_str(&self) -> &'static str {
        match self {
            Shortfall::NothingFeasible => "nothing feasible landed",
            Shortfall::BudgetSpent => "budget spent",
            Shortfall::EmptiedBySmoothing => "emptied by smoothing",
            Shortfall::FewCompatible => "too few compatible samples",
        }
    }
}

#[derive(Clone, Debug)]
pub struct TileReport {
    pub col: usize,
    pub row: usize,
    pub active: bool,
    /// Generation samples whose end point landed here.
    pub landed: u64,
    /// Of those, feasible.
    pub feasible: u64,
    /// In the pool after generation.
    pub pooled: usize,
    /// Survivors of the final smoothing.
    pub after_smoothing: usize,
    /// Rows in the dataset.
    pub kept: usize,
    /// Kept rows that refinement added.
    pub refined: usize,
    pub shortfall: Option<Shortfall>,
}

#[derive(Clone, Debug)]
pub struct Row {
    pub tile: usize,
    pub sample: Sample,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StageSeconds {
    pub sampling: f64,
    pub smoothing: f64,
    pub refinement: f64,
    pub selection: f64,
}

#[derive(Clone, Debug)]
pub struct Generated {
    pub grid: Grid,
    pub rows: Vec<Row>,
    pub tiles: Vec<TileReport>,
    /// Generation samples drawn.
    pub generation_samples: u64,
    pub refinement_samples: u64,
    /// Seconds inside the sampler (generation and refinement).
    pub sampling_seconds: f64,
    pub feasible_fraction: f64,
    /// % of pooled samples that survived the first smoothing.
    pub survival_pct: f64,
    /// % of pooled and refinement samples that survived the final smoothing.
    pub final_survival_pct: f64,
    pub budget_spent: bool,
    pub stages: StageSeconds,
    pub seed: u64,
    pub backend: String,
    /// The GPU adapter that sampled, if one did.
    pub adapter: Option<AdapterSummary>,
    /// The final smoothing: survivors by origin, references, what the pass did per tile.
    pub smoothed: Smoothed,
}

impl Generated {
    pub fn raw_samples(&self) -> u64 {
        self.generation_samples + self.refinement_samples
    }

    pub fn short_tiles(&self) -> Vec<&TileReport> {
        self.tiles
            .iter()
            .filter(|t| t.shortfall.is_some())
            .collect()
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error(transparent)]
    Sampling(#[from] SamplingError),
    #[error(
        "the start tile (col {col}, row {row}) received no feasible sample in {samples} samples; raise sampling.budget or move smoothing.start"
    )]
    EmptyStart {
        col: usize,
        row: usize,
        samples: u64,
    },
}

fn bar(quiet: bool, len: u64, what: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{elapsed_precise}] {bar:30} {human_pos}/{human_len} samples ({per_sec}) {msg}",
        )
        .expect("a valid template"),
    );
    pb.set_prefix(what.to_string());
    pb
}

pub fn generate(
    s: &Scenario,
    backend: &mut Backend,
    quiet: bool,
) -> Result<Generated, GenerateError> {
    let grid = Grid::new(s);
    let n = s.n_links();
    let seed = s.sampling.seed;
    let mut params = Params::new(s, &grid, seed);
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    let limits: Vec<f32> = (0..n).map(|i| params.limit(i)).collect();
    let pool_cap = s.sampling.pool;
    let mut pools = Pools::new(&grid.active, pool_cap);
    let mut stages = StageSeconds::default();
    let mut sampling_seconds = 0.0;

    // Generation.
    let t0 = Instant::now();
    let budget = s.sampling.budget;
    let pb = bar(quiet, budget, "sampling");
    let mut drawn = 0u64;
    let active_tiles = grid.active_count();
    // Rounds are submitted ahead of the one being filed, so a GPU computes while the host
    // files; a round past the stop is discarded unfiled, so every executor files the same
    // rounds. Thresholds only rise, so a round submitted early returns a superset of its
    // candidates, cut to the fresh thresholds when it is collected.
    let mut in_flight: VecDeque<(Ticket, u64)> = VecDeque::new();
    let mut next = 0u64;
    let mut round = 0;
    while drawn < budget && !pools.all_full() {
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
            let batch = Batch {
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
        pools.file(&r);
        drawn += count;
        pb.set_position(drawn);
        pb.set_message(format!(
            "{}/{} tiles full",
            pools.full_count(),
            active_tiles
        ));
    }
    for (ticket, _) in in_flight {
        backend.discard(ticket);
    }
    pb.finish_and_clear();
    let budget_spent = !pools.all_full();
    stages.sampling = t0.elapsed().as_secs_f64();
    let pooled: Vec<usize> = pools.pools.iter().map(Pool::len).collect();
    let feasible_total: u64 = pools.feasible.iter().sum();

    // Smoothing.
    let t1 = Instant::now();
    let start = grid
        .tile_of(s.smoothing.start[0], s.smoothing.start[1])
        .expect("validated start");
    let delta = s.smoothing.delta;
    let sorted: Vec<Vec<Sample>> = pools.pools.iter().map(|p| p.sorted().to_vec()).collect();
    let pooled_total: usize = pooled.iter().sum();
    let mut smoothed = smoothing::smooth(&grid, sorted, n, delta, start).ok_or_else(|| {
        let (col, row) = grid.col_row(start);
        GenerateError::EmptyStart {
            col,
            row,
            samples: drawn,
        }
    })?;
    let survival_pct = 100.0 * smoothed.survivors() as f64 / pooled_total.max(1) as f64;
    stages.smoothing = t1.elapsed().as_secs_f64();

    // Refinement rounds.
    let t2 = Instant::now();
    let mut refinement_samples = 0u64;
    let mut merged_total = pooled_total;
    params.flags |= kernel::FLAG_F6;
    for round in 0..s.refinement.rounds {
        let boxes = smoothing::allowed_boxes(&smoothed.reference, &limits, delta);
        let sources: Vec<u32> = (0..grid.len())
            .filter(|&t| smoothed.reference[t].is_some())
            .map(|t| t as u32)
            .collect();
        let mut merged = Pools::new(&grid.active, pool_cap);
        merged.merge(smoothed.tiles.clone());
        let thresholds = merged.thresholds();
        let tables = Tables {
            params: &params,
            active: &active,
            boxes: &boxes,
            thresholds: &thresholds,
        };
        let batch = Batch {
            stream: round + 1,
            draw: Draw::Boxes {
                sources: &sources,
                per_tile: s.refinement.per_tile,
            },
        };
        let pb = bar(quiet, batch.samples(), &format!("refine {}", round + 1));
        let t = Instant::now();
        let r = backend.run(&tables, &batch)?;
        sampling_seconds += t.elapsed().as_secs_f64();
        pb.finish_and_clear();
        refinement_samples += r.samples;
        merged.file(&r);
        merged_total = merged.pools.iter().map(Pool::len).sum();
        let sorted: Vec<Vec<Sample>> = merged.pools.iter().map(|p| p.sorted().to_vec()).collect();
        smoothed = smoothing::smooth(&grid, sorted, n, delta, start)
            .expect("the start tile kept its samples");
    }
    stages.refinement = t2.elapsed().as_secs_f64();
    let final_survival_pct = 100.0 * smoothed.survivors() as f64 / merged_total.max(1) as f64;

    // Selection.
    let t3 = Instant::now();
    let keep = s.smoothing.keep;
    let mut rows = Vec::new();
    let mut tiles = Vec::with_capacity(grid.len());
    for t in 0..grid.len() {
        let (col, row) = grid.col_row(t);
        let survivors = &smoothed.tiles[t];
        let kept = survivors.len().min(keep);
        rows.extend(
            survivors[..kept]
                .iter()
                .map(|&sample| Row { tile: t, sample }),
        );
        let shortfall = (grid.active[t] && kept < keep).then(|| {
            if pools.feasible[t] == 0 && survivors.is_empty() && pooled[t] == 0 {
                Shortfall::NothingFeasible
            } else if smoothed.pass[t] == TilePass::Emptied {
                Shortfall::EmptiedBySmoothing
            } else if budget_spent && pooled[t] < pool_cap {
                Shortfall::BudgetSpent
            } else {
                Shortfall::FewCompatible
            }
        });
        tiles.push(TileReport {
            col,
            row,
            active: grid.active[t],
            landed: pools.landed[t],
            feasible: pools.feasible[t],
            pooled: pooled[t],
            after_smoothing: survivors.len(),
            kept,
            refined: survivors[..kept]
                .iter()
                .filter(|s| s.origin() != Origin::Generated)
                .count(),
            shortfall,
        });
    }
    stages.selection = t3.elapsed().as_secs_f64();

    Ok(Generated {
        grid,
        rows,
        tiles,
        generation_samples: drawn,
        refinement_samples,
        sampling_seconds,
        feasible_fraction: feasible_total as f64 / drawn.max(1) as f64,
        survival_pct,
        final_survival_pct,
        budget_spent,
        stages,
        seed,
        backend: backend.describe(),
        adapter: backend.adapter().cloned(),
        smoothed,
    })
}
