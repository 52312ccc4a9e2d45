//! Selection: the best `keep` survivors of every tile become the training set; every tile
//! says what it got and why it fell short; seams and the path's crossings are found.

use super::fill::Filled;
use super::refine::Refined;
use crate::motion::Motion;
use crate::path::{Crossing, path_crossings};
use crate::scenario::{Grid, Scenario};
use crate::smoothing::{self, Seam, TilePass};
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
        let survivors = &clear_first(s, &sm.tiles[t], keep);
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
            } else if f.budget_spent() && pooled[t] < s.sampling.pool {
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
        crossings: path_crossings(
            grid,
            &s.path,
            &best,
            &full,
            (n, s.smoothing.delta),
            Motion::for_scenario(s).as_ref(),
        ),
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

/// A kept row's links stay this far from every obstacle where the tile's survivors allow it
/// (length units, as a fraction of the mean link: 2 units for links of 25).
pub const ROW_CLEARANCE: f64 = 0.08;

/// The survivors with those whose links pass within [`ROW_CLEARANCE`] of an obstacle moved
/// behind the others, the best first whatever it is: it is the tile's reference, which the
/// seams and its neighbours' smoothing were measured against. Every survivor is feasible and
/// compatible with the neighbours, but a network fitted to rows that graze an obstacle cuts
/// it between them.
fn clear_first(s: &Scenario, survivors: &[Sample], keep: usize) -> Vec<Sample> {
    let polygons = s.polygons();
    let Some((best, rest)) = survivors.split_first() else {
        return Vec::new();
    };
    if polygons.is_empty() {
        return survivors.to_vec();
    }
    // Besides the best, the rows the tile keeps.
    let others = keep.saturating_sub(1);
    let n = s.n_links();
    let margin = ROW_CLEARANCE * s.reach() / n as f64;
    let grazes = |x: &Sample| {
        let beta: Vec<f64> = x.beta[..n].iter().map(|&b| f64::from(b)).collect();
        let p = crate::arm::forward(&s.arm.links, &beta);
        p.windows(2).any(|w| {
            polygons
                .iter()
                .any(|poly| crate::geometry::link_clearance(poly, w[0], w[1]).0 < margin)
        })
    };
    let (mut clear, mut grazing): (Vec<Sample>, Vec<Sample>) = (vec![*best], Vec::new());
    let mut seen = 0;
    for x in rest {
        if clear.len() > others {
            break;
        }
        seen += 1;
        if grazes(x) {
            grazing.push(*x);
        } else {
            clear.push(*x);
        }
    }
    clear.extend(grazing);
    clear.extend_from_slice(&rest[seen..]);
    clear
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sample of `beta` (7 joints); `index` tells samples apart.
    fn sample(index: u64, beta: [f32; 7]) -> Sample {
        Sample::of_joints(index, -(index as f32), &beta)
    }

    /// obstacle-refined's rectangle is x 10..50, y 20..70: an arm straight up the y axis
    /// keeps 10 units from it; one whose first link points at 60° enters it.
    #[test]
    fn grazing_rows_go_behind_the_clear_ones_but_the_best_stays_first() {
        let s = crate::scenario::builtin("obstacle-refined").unwrap();
        let up = std::f32::consts::FRAC_PI_2;
        let into = std::f32::consts::FRAC_PI_3;
        let clear = |i| sample(i, [up, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let grazing = |i| sample(i, [into, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let survivors = [
            grazing(0),
            grazing(1),
            clear(2),
            grazing(3),
            clear(4),
            clear(5),
        ];
        let order: Vec<u64> = clear_first(&s, &survivors, 3)
            .iter()
            .map(|x| x.index)
            .collect();
        // The best (0) first; two clear ones fill the keep; the grazing ones seen on the way
        // (1, 3) next; the unexamined rest (5) last.
        assert_eq!(order, [0, 2, 4, 1, 3, 5]);
        // Without obstacles, the order is the survivors'.
        let free = crate::scenario::builtin("free").unwrap();
        let same: Vec<u64> = clear_first(&free, &survivors, 3)
            .iter()
            .map(|x| x.index)
            .collect();
        assert_eq!(same, [0, 1, 2, 3, 4, 5]);
        assert!(clear_first(&s, &[], 3).is_empty());
    }
}
