//! Selection: the best `keep` survivors of every tile become the training set; every tile
//! says what it got and why it fell short; seams and the path's crossings are found.

use super::fill::Filled;
use super::refine::Refined;
use crate::scenario::{Grid, Scenario};
use crate::smoothing::{self, Crossing, Seam, TilePass};
use crate::tiles::{Origin, Sample};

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

/// What a tile ended with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TileState {
    Inactive,
    /// No feasible sample landed here, in generation, refinement or repair.
    Unreachable,
    /// `keep` rows, none drawn by repair.
    Kept,
    /// `keep` rows, some drawn by repair.
    Repaired,
    /// Feasible samples landed, but fewer than `keep` rows are compatible.
    Short,
}

impl TileState {
    pub fn as_str(&self) -> &'static str {
        match self {
            TileState::Inactive => "inactive",
            TileState::Unreachable => "unreachable",
            TileState::Kept => "kept",
            TileState::Repaired => "repaired",
            TileState::Short => "short",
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
    /// Feasible refinement and repair samples that landed here.
    pub feasible_later: u64,
    /// In the pool after generation.
    pub pooled: usize,
    /// Survivors of the final smoothing.
    pub after_smoothing: usize,
    /// Rows in the dataset.
    pub kept: usize,
    /// Kept rows that refinement added.
    pub refined: usize,
    /// Kept rows that repair added.
    pub repaired: usize,
    /// Repair samples drawn for this tile, over every pass.
    pub repair_samples: u64,
    pub state: TileState,
    pub component: Option<u32>,
    /// (col, row) of the tile whose best row this tile was compared with (a component's
    /// first tile: itself).
    pub reference: Option<(usize, usize)>,
    pub shortfall: Option<Shortfall>,
}

impl TileReport {
    /// Whether any feasible sample landed here.
    pub fn reached(&self) -> bool {
        self.active && self.feasible + self.feasible_later > 0
    }
}

#[derive(Clone, Debug)]
pub struct Row {
    pub tile: usize,
    pub sample: Sample,
}

pub(super) struct Selected {
    pub rows: Vec<Row>,
    pub tiles: Vec<TileReport>,
    pub seams: Vec<Seam>,
    pub crossings: Vec<Crossing>,
}

pub(super) fn select(s: &Scenario, grid: &Grid, f: &Filled, r: &Refined) -> Selected {
    let keep = s.smoothing.keep;
    let pooled = f.pooled();
    let sm = &r.smoothed;
    let mut rows = Vec::new();
    let mut tiles = Vec::with_capacity(grid.len());
    for t in 0..grid.len() {
        let (col, row) = grid.col_row(t);
        let survivors = &sm.tiles[t];
        let kept = survivors.len().min(keep);
        rows.extend(
            survivors[..kept]
                .iter()
                .map(|&sample| Row { tile: t, sample }),
        );
        let count =
            |o: fn(Origin) -> bool| survivors[..kept].iter().filter(|s| o(s.origin())).count();
        let mut report = TileReport {
            col,
            row,
            active: grid.active[t],
            landed: f.pools.landed[t],
            feasible: f.pools.feasible[t],
            feasible_later: r.feasible[t],
            pooled: pooled[t],
            after_smoothing: survivors.len(),
            kept,
            refined: count(|o| matches!(o, Origin::Refined(_))),
            repaired: count(|o| o == Origin::Repaired),
            repair_samples: r.repair_drawn[t],
            state: TileState::Inactive,
            component: sm.component[t],
            reference: sm.parent[t].map(|p| grid.col_row(p)),
            shortfall: None,
        };
        report.shortfall = (report.active && kept < keep).then(|| {
            if !report.reached() {
                Shortfall::NothingFeasible
            } else if sm.pass[t] == TilePass::Emptied {
                Shortfall::EmptiedBySmoothing
            } else if f.budget_spent && pooled[t] < s.sampling.pool {
                Shortfall::BudgetSpent
            } else {
                Shortfall::FewCompatible
            }
        });
        report.state = state(&report, keep);
        tiles.push(report);
    }
    let n = s.n_links();
    let (best, full) = (sm.best_rows(), sm.full(grid, keep));
    Selected {
        seams: smoothing::seams(grid, &best, n, s.smoothing.delta),
        crossings: smoothing::path_crossings(grid, &s.path, &best, &full, n, s.smoothing.delta),
        rows,
        tiles,
    }
}

fn state(t: &TileReport, keep: usize) -> TileState {
    if !t.active {
        TileState::Inactive
    } else if !t.reached() {
        TileState::Unreachable
    } else if t.kept < keep {
        TileState::Short
    } else if t.repaired > 0 {
        TileState::Repaired
    } else {
        TileState::Kept
    }
}
