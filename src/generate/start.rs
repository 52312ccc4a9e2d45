//! The start of the smoothing: the scenario's point, or under `auto` the best candidate
//! start; the chain `auto` lays along the path; and the question put to a given start
//! that `auto` beats.

use super::fill::Filled;
use super::repair::{BackendRepair, RuleTables};
use super::{GenerateError, StartQuestion};
use crate::path::{self, Chain};
use crate::progress::Progress;
use crate::sampling::{Backend, Params, kernel};
use crate::scenario::{Grid, Order, Scenario, Start};
use crate::smoothing::{self, Rules, StartChoice, StartPose};
use crate::tiles::Sample;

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

/// Under a start the scenario gives, when the data it grew crosses seams on the path: the
/// start `auto` would choose, if its chain breaks fewer times. Laid on the generation pools
/// with a repairer of its own, after the data is made, so the data does not depend on it.
pub(super) fn question(
    s: &Scenario,
    grid: &Grid,
    backend: &mut Backend,
    filled: &Filled,
    given: [f64; 2],
    seam_segments: Vec<usize>,
    progress: &dyn Progress,
) -> Result<Option<StartQuestion>, GenerateError> {
    let Some((c, chain)) = auto_chain(s, grid, backend, filled, progress)? else {
        return Ok(None);
    };
    if chain.breaks.len() >= seam_segments.len() {
        return Ok(None);
    }
    let tile = c.chosen.tile;
    let r = grid.rect(tile);
    Ok(Some(StartQuestion {
        given,
        given_tile: grid.col_row(grid.tile_of(given[0], given[1]).expect("validated start")),
        seam_segments,
        auto_tile: grid.col_row(tile),
        auto_point: [(r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0],
        auto_breaks: chain.breaks.len(),
    }))
}
