//! The start of the smoothing: the scenario's point, or under `auto` the best candidate
//! start; the chain `auto` lays along the path; and the question put to a given start
//! that `auto` beats.

use super::fill::Filled;
use super::refine::Refined;
use super::repair::{BackendRepair, RuleTables};
use super::select::Selected;
use super::{ChainOutcome, GenerateError, GivenData, StartQuestion};
use crate::path::{self, Chain, Crossing};
use crate::progress::Progress;
use crate::sampling::{Backend, Params, kernel};
use crate::scenario::{Grid, Order, Scenario, Start};
use crate::smoothing::{self, Rules, StartChoice, StartPose};
use crate::tiles::Sample;
use std::collections::HashSet;

/// The start: the scenario's point (its tile's best pose), or the best candidate under
/// `auto` (a tile and the seed of one of its families).
pub(super) fn choose(
    s: &Scenario,
    rules: &Rules,
    pools: &[Vec<Sample>],
    drawn: u64,
) -> Result<(StartPose, Option<StartChoice>), GenerateError> {
    match s.smoothing.start {
        Start::Point(p) => Ok((
            StartPose {
                tile: rules.grid.tile_of(p[0], p[1]).expect("validated start"),
                pose: None,
            },
            None,
        )),
        Start::Auto => {
            let c = smoothing::choose_start(rules, pools)
                .ok_or(GenerateError::NothingFeasible { samples: drawn })?;
            let start = StartPose {
                tile: c.chosen.tile,
                pose: None,
            };
            Ok((start, Some(c)))
        }
    }
}

/// The chain `auto` lays along the path on the generation pools, through the family of
/// its best start; None without a path, under the paper's order, or with no candidate
/// start. Drawn with a repairer of its own.
pub(super) fn auto_chain(
    s: &Scenario,
    grid: &Grid,
    backend: &mut Backend,
    filled: &Filled,
    progress: &dyn Progress,
) -> Result<Option<(StartChoice, Chain)>, GenerateError> {
    let mut params = Params::new(s, grid, s.sampling.seed);
    params.flags |= kernel::FLAG_F6;
    let tables = RuleTables::new(s, grid, &params);
    let rules = tables.rules(s, grid, progress);
    if rules.order == Order::Paper || rules.path.is_empty() {
        return Ok(None);
    }
    let mut pools = filled.sorted();
    let mut repair = BackendRepair::new(backend, s, grid, params);
    let choice = smoothing::choose_start(&rules, &pools);
    super::go_on(progress)?;
    let Some(c) = choice else {
        return Ok(None);
    };
    let chain = path::plan(&rules, &s.path, &mut pools, c.chosen.tile, &mut repair)?;
    super::go_on(progress)?;
    Ok(Some((c, chain)))
}

/// Under a start the scenario gives, where the data it grew is not one seamless component:
/// the start `auto` would choose (`auto`, where the chain already chose it), where its
/// first component (grown over the generation pools without repair, as `auto` scores
/// starts) holds more tiles than the given start's, by at least one active tile in 20. The
/// path's poses are chosen jointly from either start; what the start still changes is what
/// grows off the path. Asked after the data is made, so the data does not depend on it.
pub(super) fn question(
    s: &Scenario,
    grid: &Grid,
    filled: &Filled,
    given: [f64; 2],
    data: GivenData,
    auto: Option<&StartChoice>,
    progress: &dyn Progress,
) -> Option<StartQuestion> {
    if data.components == 1 && data.off_path_seams == 0 {
        return None;
    }
    let mut params = Params::new(s, grid, s.sampling.seed);
    params.flags |= kernel::FLAG_F6;
    let tables = RuleTables::new(s, grid, &params);
    let rules = tables.rules(s, grid, progress);
    let pools = filled.sorted();
    let tile = grid.tile_of(given[0], given[1]).expect("validated start");
    let auto = match auto {
        Some(c) => c.chosen,
        None => smoothing::choose_start(&rules, &pools)?.chosen,
    };
    let mine = smoothing::start::score_of(&rules, &pools, tile);
    if auto.tile == tile || auto.tiles < mine.tiles + (grid.active_count() / 20).max(1) {
        return None;
    }
    let r = grid.rect(auto.tile);
    Some(StartQuestion {
        given,
        given_tile: grid.col_row(tile),
        first_component: mine.tiles,
        data,
        auto_tile: grid.col_row(auto.tile),
        auto_point: [(r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0],
        auto_first_component: auto.tiles,
    })
}

impl GivenData {
    /// What the selected data grown from a given start holds.
    pub(super) fn of(refined: &Refined, selected: &Selected) -> GivenData {
        let on_path: HashSet<(usize, usize)> = selected
            .crossings
            .iter()
            .filter_map(|c| match *c {
                Crossing::Seam { a, b, .. } => Some((a.min(b), a.max(b))),
                _ => None,
            })
            .collect();
        GivenData {
            chain: refined.chain.as_ref().map(|c| ChainOutcome {
                tiles: c.links.len(),
                breaks: c.breaks.len(),
                laid: !refined.seeded,
            }),
            path_seams: selected
                .crossings
                .iter()
                .filter(|c| c.breaks_family())
                .count(),
            components: refined.smoothed.components(),
            off_path_seams: selected
                .seams
                .iter()
                .filter(|m| !on_path.contains(&(m.a, m.b)))
                .count(),
        }
    }
}
