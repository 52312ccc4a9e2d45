//! The generation pipeline: sample into pools ([`fill`]), smooth with repair and refine
//! ([`refine`]), select the rows and say what every tile got ([`select`]) (SPEC sections 3-7).

mod fill;
mod messages;
mod refine;
mod repair;
mod select;
mod start;
pub mod stop;
pub mod summary;
mod voxel_repair;

pub use fill::{Filled, ROUND, fill_voxels, round_size};
pub use select::{Row, Shortfall, TileReport, TileState};
pub use stop::{Stop, StopReason};
pub use voxel_repair::SpatialRepair;

use crate::path::{Chain, Crossing};
use crate::progress::Progress;
use crate::sampling::gpu::AdapterSummary;
use crate::sampling::{Backend, SamplingError};
use crate::scenario::{Grid, Order, Scenario, Start};
use crate::smoothing::{Seam, Smoothed, StartChoice};
use std::time::Instant;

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
    /// Drawn inside short tiles' boxes during the smoothing passes.
    pub repair_samples: u64,
    /// Seconds inside the sampler (generation, refinement and repair).
    pub sampling_seconds: f64,
    pub feasible_fraction: f64,
    /// % of pooled samples that survived the first smoothing.
    pub survival_pct: f64,
    /// % of pooled and refinement samples that survived the final smoothing.
    pub final_survival_pct: f64,
    pub budget_spent: bool,
    /// Why generation stopped, and how full the pools were.
    pub stop: Stop,
    pub stages: StageSeconds,
    pub seed: u64,
    pub backend: String,
    /// The CPU sampler's kernel (`avx512-16`, `avx2-8`, `scalar`), where the CPU sampled.
    pub cpu_kernel: Option<&'static str>,
    /// The GPU adapter that sampled, if one did.
    pub adapter: Option<AdapterSummary>,
    /// The start tile, and how it was chosen under `start = "auto"`.
    pub start: usize,
    pub start_choice: Option<StartChoice>,
    /// The path's poses chosen jointly, where growth alone crossed a seam on the path: laid
    /// before the area grew, or (`start_seeded`) only giving a given start its pose.
    pub chain: Option<Chain>,
    /// A given start grown from the pose the path's chain chose in its tile, the chain
    /// itself not laid (growth from there left fewer seams on the path).
    pub start_seeded: bool,
    /// A given start that `auto` beats off the path.
    pub start_question: Option<StartQuestion>,
    /// The final smoothing: survivors by origin, references, what the pass did per tile.
    pub smoothed: Smoothed,
    pub seams: Vec<Seam>,
    /// Seams and unfilled tiles along the path, in path order.
    pub crossings: Vec<Crossing>,
}

impl Generated {
    pub fn raw_samples(&self) -> u64 {
        self.generation_samples + self.refinement_samples + self.repair_samples
    }

    pub fn samples_per_second(&self) -> f64 {
        self.raw_samples() as f64 / self.sampling_seconds.max(1e-9)
    }

    pub fn short_tiles(&self) -> Vec<&TileReport> {
        self.tiles
            .iter()
            .filter(|t| t.shortfall.is_some())
            .collect()
    }

    /// % of the tiles where any feasible sample landed that hold `keep` rows.
    pub fn coverage_pct(&self) -> f64 {
        let reached = self.tiles.iter().filter(|t| t.reached()).count();
        let full = self
            .tiles
            .iter()
            .filter(|t| t.reached() && t.shortfall.is_none())
            .count();
        100.0 * full as f64 / reached.max(1) as f64
    }

    pub fn components(&self) -> usize {
        self.smoothed.components()
    }

    /// A seam or an unfilled tile on the path (an obstructed step is not one).
    pub fn path_crosses_seam(&self) -> bool {
        self.crossings.iter().any(Crossing::breaks_family)
    }

    /// The path's steps whose rows are compatible but cannot move into each other clear of
    /// the obstacles (SPEC 6c's motion check on the final rows).
    pub fn obstructed(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        self.crossings.iter().filter_map(|c| match *c {
            Crossing::Obstructed { segment, a, b } => Some((segment, a, b)),
            _ => None,
        })
    }
}

/// A start the scenario gives that `auto` beats on what the start still changes: the path's
/// poses are chosen jointly from either, but the area grows from the start.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StartQuestion {
    pub given: [f64; 2],
    pub given_tile: (usize, usize),
    /// Tiles in the given start's first component, grown over the generation pools without
    /// repair (as `auto` scores its candidates).
    pub first_component: usize,
    /// What the data grown from the given start holds.
    pub data: GivenData,
    /// The start tile `auto` would choose, the tile's centre and its first component.
    pub auto_tile: (usize, usize),
    pub auto_point: [f64; 2],
    pub auto_first_component: usize,
}

/// What the data grown from a given start holds: the path's poses, the seams the path
/// crosses, the area's components and its seams off the path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct GivenData {
    /// The path's chain, where one was kept (laid, or giving the start its pose).
    pub chain: Option<ChainOutcome>,
    /// Seams and unfilled tiles the path crosses.
    pub path_seams: usize,
    pub components: usize,
    pub off_path_seams: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ChainOutcome {
    /// Path tiles the chain chose a pose for, and where it broke.
    pub tiles: usize,
    pub breaks: usize,
    /// Laid before the area grew; false: it only gave the start tile its pose.
    pub laid: bool,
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
    #[error(
        "no feasible sample landed in any active tile in {samples} samples; check the arm's reach and the obstacles, or raise sampling.budget"
    )]
    NothingFeasible { samples: u64 },
    #[error("generation cancelled")]
    Cancelled,
}

/// Err([`GenerateError::Cancelled`]) once the caller asked the work to stop.
pub(crate) fn go_on(progress: &dyn Progress) -> Result<(), GenerateError> {
    crate::progress::go_on(progress, GenerateError::Cancelled)
}

/// The chain `auto` would lay along the path: generation's pools sampled, the best start's
/// family found, the path's poses chosen jointly (with repair). None where the scenario
/// has no path or uses the paper's order. For checking a chain on its own.
pub fn path_chain(
    s: &Scenario,
    backend: &mut Backend,
    progress: &dyn Progress,
) -> Result<Option<Chain>, GenerateError> {
    let grid = Grid::new(s);
    let filled = fill::fill(s, &grid, backend, progress)?;
    Ok(start::auto_chain(s, &grid, backend, &filled, progress)?.map(|(_, c)| c))
}

pub fn generate(
    s: &Scenario,
    backend: &mut Backend,
    progress: &dyn Progress,
) -> Result<Generated, GenerateError> {
    let grid = Grid::new(s);
    let t0 = Instant::now();
    let filled = fill::fill(s, &grid, backend, progress)?;
    let sampling = t0.elapsed().as_secs_f64();
    go_on(progress)?;
    let refined = refine::smooth_and_refine(s, &grid, backend, &filled, progress)?;
    go_on(progress)?;
    let t3 = Instant::now();
    let selected = select::select(s, &grid, &filled, &refined);
    let start_question = match s.smoothing.start {
        Start::Point(p) if s.smoothing.order != Order::Paper => {
            let data = GivenData::of(&refined, &selected);
            let auto = refined.given_auto.as_ref();
            start::question(s, &grid, &filled, p, data, auto, progress)
        }
        _ => None,
    };
    let stages = StageSeconds {
        sampling,
        smoothing: refined.smoothing_seconds,
        refinement: refined.refinement_seconds,
        selection: t3.elapsed().as_secs_f64(),
    };
    Ok(Generated {
        rows: selected.rows,
        tiles: selected.tiles,
        generation_samples: filled.drawn,
        refinement_samples: refined.refinement_samples,
        repair_samples: refined.repair_samples,
        sampling_seconds: filled.sampling_seconds + refined.sampling_seconds,
        feasible_fraction: filled.feasible_total() as f64 / filled.drawn.max(1) as f64,
        survival_pct: refined.survival_pct,
        final_survival_pct: refined.final_survival_pct,
        budget_spent: filled.budget_spent(),
        stop: filled.stop,
        stages,
        seed: s.sampling.seed,
        backend: backend.describe(),
        cpu_kernel: backend.cpu_kernel().map(|k| k.name()),
        adapter: backend.adapter().cloned(),
        start: refined.smoothed.start,
        start_choice: refined.start_choice,
        chain: refined.chain,
        start_seeded: refined.seeded,
        start_question,
        seams: selected.seams,
        crossings: selected.crossings,
        smoothed: refined.smoothed,
        grid,
    })
}
