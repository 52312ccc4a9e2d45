//! Smoothing with repair, then the refinement rounds (SPEC 6, 6b, 7): each round samples
//! inside every tile's allowed box, merges with the survivors and smooths again from the
//! same start.

use super::GenerateError;
use super::fill::Filled;
use super::repair::{BackendRepair, RuleTables};
use super::start::choose;
use crate::motion::Motion;
use crate::path::{self, Chain, Crossing};
use crate::progress::Progress;
use crate::sampling::{Backend, Draw, Params, SampleBatch, Tables, kernel};
use crate::scenario::{Grid, Order, Scenario};
use crate::smoothing::{self, Rules, Smoothed, StartChoice, StartPose};
use crate::tiles::{Pools, Sample};
use std::time::Instant;

pub(super) struct Refined {
    pub smoothed: Smoothed,
    pub start_choice: Option<StartChoice>,
    /// The path's chain, where it was kept (where growth alone crossed a seam): laid, or
    /// (`seeded`) only giving a given start its pose.
    pub chain: Option<Chain>,
    /// A given start grown from the pose the path's chain chose in its tile, the chain
    /// itself not laid.
    pub seeded: bool,
    /// Under a given start, the start `auto` would choose, where the chain needed it.
    pub given_auto: Option<StartChoice>,
    pub survival_pct: f64,
    pub final_survival_pct: f64,
    pub refinement_samples: u64,
    pub repair_samples: u64,
    /// Per tile: feasible refinement and repair samples that landed there.
    pub feasible: Vec<u64>,
    /// Per tile: repair samples drawn for it, over every pass.
    pub repair_drawn: Vec<u64>,
    pub sampling_seconds: f64,
    pub smoothing_seconds: f64,
    pub refinement_seconds: f64,
}

pub(super) fn smooth_and_refine(
    s: &Scenario,
    grid: &Grid,
    backend: &mut Backend,
    filled: &Filled,
    progress: &dyn Progress,
) -> Result<Refined, GenerateError> {
    let mut params = Params::new(s, grid, s.sampling.seed);
    params.flags |= kernel::FLAG_F6;
    let tables = RuleTables::new(s, grid, &params);
    let rules = tables.rules(s, grid, progress);
    let mut repair = BackendRepair::new(backend, s, grid, params);
    let t = Instant::now();
    let (start, start_choice) = choose(s, &rules, &filled.sorted(), filled.drawn)?;
    super::go_on(progress)?;
    let pass = |pools, start, chain: Option<&Chain>, repair: &mut BackendRepair| {
        passes(s, &rules, filled, pools, start, chain, repair, progress)
    };
    let mut out = pass(filled.sorted(), start, None, &mut repair)?;
    super::go_on(progress)?;
    out.smoothing_seconds += t.elapsed().as_secs_f64() - out.wall_seconds;
    let (mut chain, mut seeded, mut given_auto) = (None, false, None);
    let seams = |sm: &Smoothed| path_seams(s, grid, sm, rules.motion);
    if rules.order != Order::Paper
        && seams(&out.smoothed) > 0
        && let Some(auto) = auto_choice(&rules, filled, start_choice.as_ref())
    {
        // Growth one tile at a time left a seam or an obstructed step on the path: choose the
        // path's poses jointly, through the family `auto`'s start grows (whatever the start).
        let t = Instant::now();
        let mut pools = filled.sorted();
        let ch = path::plan(&rules, &s.path, &mut pools, auto.chosen.tile, &mut repair)?;
        given_auto = start_choice.is_none().then_some(auto);
        super::go_on(progress)?;
        // A given start on the path first grows again alone, from the chain's pose in its
        // tile: the family `auto` grows, grown as `auto`'s own start grows it. Where that
        // leaves no seam the chain is not laid (laid where growth works, it moves seams
        // next to the path).
        if start_choice.is_none()
            && let Some(pose) = ch.pose_in(start.tile)
        {
            let t = Instant::now();
            let from = StartPose {
                tile: start.tile,
                pose: Some(pose.beta),
            };
            let again = pass(pools.clone(), from, None, &mut repair)?;
            super::go_on(progress)?;
            seeded = take_fewer(&mut out, again, t, &seams);
        }
        chain = seeded.then(|| ch.clone());
        // Otherwise grow from the chain, if that leaves fewer.
        if seams(&out.smoothed) > 0
            && let Some(start) = chain_start(start, start_choice.is_some(), &ch)
        {
            let second = pass(pools, start, Some(&ch), &mut repair)?;
            super::go_on(progress)?;
            if take_fewer(&mut out, second, t, &seams) {
                chain = Some(ch);
                seeded = false;
            }
        }
    }
    Ok(Refined {
        final_survival_pct: out.final_survival_pct,
        smoothed: out.smoothed,
        start_choice,
        chain,
        seeded,
        given_auto,
        survival_pct: out.survival_pct,
        refinement_samples: out.refinement_samples,
        repair_samples: repair.drawn,
        feasible: repair.feasible,
        repair_drawn: repair.drawn_per_tile,
        sampling_seconds: out.refinement_sampling_seconds + repair.seconds,
        smoothing_seconds: out.smoothing_seconds,
        refinement_seconds: out.refinement_seconds,
    })
}

/// Takes `candidate` (begun at `t`) for `out` if it leaves fewer seams on the path, its
/// seconds and refinement samples added to `out`'s.
fn take_fewer(
    out: &mut Passes,
    mut candidate: Passes,
    t: Instant,
    seams: &dyn Fn(&Smoothed) -> usize,
) -> bool {
    candidate.smoothing_seconds += t.elapsed().as_secs_f64() - candidate.wall_seconds;
    if seams(&candidate.smoothed) >= seams(&out.smoothed) {
        return false;
    }
    candidate.smoothing_seconds += out.smoothing_seconds;
    candidate.refinement_seconds += out.refinement_seconds;
    candidate.refinement_samples += out.refinement_samples;
    *out = candidate;
    true
}

/// `auto`'s start, whose family the path's chain goes through: the start's own under
/// `auto`, chosen here for a start the scenario gives (the chain does not depend on where
/// growth begins). None without a candidate start.
fn auto_choice(rules: &Rules, filled: &Filled, own: Option<&StartChoice>) -> Option<StartChoice> {
    own.cloned()
        .or_else(|| smoothing::choose_start(rules, &filled.sorted()))
}

/// Where the smoothing starts once `chain` is laid: under `auto`, the chain's first pose;
/// from a given start, its tile, with the chain's pose there where the path passes through
/// it (growth from the chain joins a start off the path). None for a chain with no pose.
fn chain_start(given: StartPose, auto: bool, chain: &Chain) -> Option<StartPose> {
    let (tile, sample) = chain.first()?;
    Some(if auto {
        StartPose {
            tile,
            pose: Some(sample.beta),
        }
    } else {
        StartPose {
            tile: given.tile,
            pose: chain.pose_in(given.tile).map(|s| s.beta),
        }
    })
}

/// One smoothing and its refinement rounds.
struct Passes {
    smoothed: Smoothed,
    survival_pct: f64,
    final_survival_pct: f64,
    refinement_samples: u64,
    /// Seconds in the refinement rounds' sampler.
    refinement_sampling_seconds: f64,
    smoothing_seconds: f64,
    refinement_seconds: f64,
    /// Seconds of the whole call.
    wall_seconds: f64,
}

/// Smooths from `start` (and the chain, if any), then runs the refinement rounds, each
/// smoothing again from the same start.
#[allow(clippy::too_many_arguments)]
fn passes(
    s: &Scenario,
    rules: &Rules,
    filled: &Filled,
    pools: Vec<Vec<Sample>>,
    start: StartPose,
    chain: Option<&Chain>,
    repair: &mut BackendRepair,
    progress: &dyn Progress,
) -> Result<Passes, GenerateError> {
    let t1 = Instant::now();
    let pooled_total: usize = filled.pooled().iter().sum();
    let laid = chain.map(|c| &c.links[..]);
    let first = smoothing::smooth(rules, pools, start, laid, repair)?;
    super::go_on(progress)?;
    let mut smoothed = first.ok_or_else(|| {
        let (col, row) = rules.grid.col_row(start.tile);
        GenerateError::EmptyStart {
            col,
            row,
            samples: filled.drawn,
        }
    })?;
    let survival_pct = 100.0 * smoothed.pooled_survivors() as f64 / pooled_total.max(1) as f64;
    let smoothing_seconds = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let (mut refinement_samples, mut refinement_sampling_seconds) = (0u64, 0.0);
    let mut merged_total = pooled_total;
    for round in 0..s.refinement.rounds {
        super::go_on(progress)?;
        let t = Instant::now();
        let (merged, samples) = refinement_round(s, &smoothed, repair, round, progress)?;
        refinement_sampling_seconds += t.elapsed().as_secs_f64();
        refinement_samples += samples;
        merged_total = merged.iter().map(Vec::len).sum();
        let again = smoothing::smooth(rules, merged, start, laid, repair)?;
        super::go_on(progress)?;
        smoothed = again.expect("the start tile kept its samples");
    }
    Ok(Passes {
        final_survival_pct: 100.0 * smoothed.pooled_survivors() as f64 / merged_total.max(1) as f64,
        smoothed,
        survival_pct,
        refinement_samples,
        refinement_sampling_seconds,
        smoothing_seconds,
        refinement_seconds: t2.elapsed().as_secs_f64(),
        wall_seconds: t1.elapsed().as_secs_f64(),
    })
}

/// Seams the path crosses in a smoothing's result, and steps whose rows cannot move into
/// each other clear of the obstacles (with `motion`), counted as `select` will find them:
/// a network cuts the obstacle at either.
fn path_seams(s: &Scenario, grid: &Grid, sm: &Smoothed, motion: Option<&Motion>) -> usize {
    let (best, full) = (sm.best_rows(), sm.full(grid, s.smoothing.keep));
    let rules = (s.n_links(), s.smoothing.delta);
    path::path_crossings(grid, &s.path, &best, &full, rules, motion)
        .iter()
        .filter(|c| !matches!(c, Crossing::Unfilled { .. }))
        .count()
}

/// One refinement round (SPEC 7): `per_tile` samples inside every reached tile's allowed
/// box, each filed in the tile it lands in if it passes that tile's F6, merged with the
/// survivors. Returns the merged pools, best first, and the samples drawn.
fn refinement_round(
    s: &Scenario,
    smoothed: &Smoothed,
    repair: &mut BackendRepair,
    round: u32,
    progress: &dyn Progress,
) -> Result<(Vec<Vec<Sample>>, u64), GenerateError> {
    let grid = repair.grid;
    let boxes = crate::sampling::kernel::allowed_boxes(&smoothed.bounds, s.n_links());
    let sources: Vec<u32> = (0..grid.len())
        .filter(|&t| smoothed.bounds[t].is_some())
        .map(|t| t as u32)
        .collect();
    let mut merged = Pools::new(&grid.active, s.sampling.pool);
    merged.merge(smoothed.tiles.clone());
    let thresholds = merged.thresholds();
    let tables = Tables {
        params: &repair.params,
        active: &repair.active,
        boxes: &boxes,
        thresholds: &thresholds,
    };
    let batch = SampleBatch {
        stream: round + 1,
        draw: Draw::Boxes {
            sources: &sources,
            per_tile: s.refinement.per_tile,
        },
    };
    progress.start(&format!("refine {}", round + 1), "samples", batch.samples());
    let r = repair.backend.run(&tables, &batch)?;
    progress.finish();
    for (f, &g) in repair.feasible.iter_mut().zip(&r.feasible) {
        *f += g;
    }
    merged.file(&r);
    let sorted = merged.pools.iter().map(|p| p.sorted().to_vec()).collect();
    Ok((sorted, r.samples))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smoothing::Link;

    fn chain(tiles: &[(usize, Option<f32>)]) -> Chain {
        let links = tiles
            .iter()
            .map(|&(tile, b)| Link {
                segment: 0,
                tile,
                sample: b.map(|b| Sample::of_joints(tile as u64, 1.0, &[b])),
                piece: 0,
            })
            .collect();
        Chain {
            links,
            ..Chain::default()
        }
    }

    #[test]
    fn a_laid_chain_starts_auto_at_its_first_pose_and_a_given_start_at_its_own_tile() {
        let ch = chain(&[(3, None), (4, Some(0.5)), (5, Some(0.7))]);
        let given = StartPose {
            tile: 5,
            pose: None,
        };
        let auto = chain_start(given, true, &ch).unwrap();
        assert_eq!((auto.tile, auto.pose.map(|p| p[0])), (4, Some(0.5)));
        // On the path: the given tile, with the chain's pose there.
        let on = chain_start(given, false, &ch).unwrap();
        assert_eq!((on.tile, on.pose.map(|p| p[0])), (5, Some(0.7)));
        // Off the path: the given tile, its own best pose; growth from the chain joins it.
        let off = chain_start(
            StartPose {
                tile: 9,
                pose: None,
            },
            false,
            &ch,
        )
        .unwrap();
        assert_eq!((off.tile, off.pose), (9, None));
        // A chain without a pose starts nothing.
        assert!(chain_start(given, false, &chain(&[(3, None)])).is_none());
    }
}
