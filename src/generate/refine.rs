//! Smoothing with repair, then the refinement rounds (SPEC 6, 6b, 7): each round samples
//! inside every tile's allowed box, merges with the survivors and smooths again from the
//! same start.

use super::fill::Filled;
use super::{GenerateError, StartQuestion};
use crate::arm;
use crate::progress::Progress;
use crate::sampling::{Backend, Draw, Params, SampleBatch, SamplingError, Tables, kernel};
use crate::scenario::{Grid, MAX_LINKS, Order, Scenario, Start};
use crate::smoothing::{
    self, Angles, Bounds, Chain, EMPTY_BOX, Repair, Rules, Smoothed, StartChoice, StartPose,
    joint_boxes, path_tiles,
};
use crate::tiles::{Pools, REPAIR_STREAM, Sample};
use std::time::Instant;

pub(super) struct Refined {
    pub smoothed: Smoothed,
    pub start_choice: Option<StartChoice>,
    /// The path's chain, under `auto` with a graph order.
    pub chain: Option<Chain>,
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

/// Draws repair samples with the run's executor. Uniform samples in a whole allowed box
/// rarely land in one tile and, for a folded arm, nearly all cross themselves; so the draws
/// start in small boxes around the pose nearest `from` that puts the end point at the tile's
/// centre (damped least squares inside the allowed box), widening to the whole box.
struct BackendRepair<'a> {
    backend: &'a mut Backend,
    /// With F6 on: only samples inside the tile's box count.
    params: Params,
    active: Vec<u32>,
    grid: &'a Grid,
    links: Vec<f64>,
    next_stream: u32,
    drawn: u64,
    /// Repair samples in all at most (the scenario's sampling budget): past it, short tiles
    /// stay short and say so.
    limit: u64,
    feasible: Vec<u64>,
    drawn_per_tile: Vec<u64>,
    seconds: f64,
    /// The sampler's tables, made once: every box empty but the drawing tile's, which
    /// `draw` sets and clears again (a fresh table per draw made repair on a large grid
    /// cost a grid's worth of memory per batch).
    boxes: Vec<kernel::JointBox>,
    thresholds: Vec<f32>,
}

/// Half-widths (radians) of the boxes around the aimed pose, before the whole allowed box.
const REPAIR_HALF_WIDTHS: [f64; 4] = [0.02, 0.05, 0.1, 0.2];
/// Samples per repair batch (the whole box: doubling from here).
const REPAIR_CHUNK: u32 = 4096;

impl BackendRepair<'_> {
    /// The pose nearest one of `from` inside `bounds` that puts the end point at the tile's
    /// centre: the first such pose that is feasible, else the first.
    fn aim(&mut self, tile: usize, bounds: &Bounds, from: &[Angles]) -> Vec<f64> {
        let n = self.links.len();
        let lo: Vec<f64> = bounds[..n].iter().map(|b| b[0] as f64).collect();
        let hi: Vec<f64> = bounds[..n].iter().map(|b| b[1] as f64).collect();
        let r = self.grid.rect(tile);
        let centre = [(r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0];
        let aimed: Vec<Vec<f64>> = from
            .iter()
            .map(|f| {
                let start: Vec<f64> = (0..n).map(|i| (f[i] as f64).clamp(lo[i], hi[i])).collect();
                arm::reach_within(&self.links, &lo, &hi, &start, centre, 1.0, 1e-3, 20)
            })
            .collect();
        // The shared tables, the tile's box set for the check and cleared after it.
        for (i, jb) in joint_boxes(bounds, n).enumerate() {
            self.boxes[tile * n + i] = jb;
        }
        let boxes = &self.boxes;
        let feasible = |b: &Vec<f64>| {
            let mut beta = [0.0f32; MAX_LINKS];
            for i in 0..n {
                beta[i] = b[i] as f32;
            }
            let pose = kernel::fk(&self.params, beta);
            let t = kernel::tile_of(&self.params, pose.px[n - 1], pose.py[n - 1]);
            t == tile as i32
                && kernel::feasibility(&self.params, t, &pose, &self.active, boxes)
                    == kernel::Verdict::Feasible
        };
        let chosen = aimed
            .iter()
            .find(|b| feasible(b))
            .or(aimed.first())
            .cloned();
        self.boxes[tile * n..tile * n + n].fill(EMPTY_BOX);
        chosen.expect("repair aims from at least one pose")
    }

    /// The k-th box to draw in: around the aimed pose, then the whole allowed box.
    fn stage_box(bounds: &Bounds, aim: &[f64], k: usize) -> Bounds {
        let Some(&h) = REPAIR_HALF_WIDTHS.get(k) else {
            return *bounds;
        };
        let mut b = *bounds;
        for (i, a) in aim.iter().enumerate() {
            b[i] = [b[i][0].max((a - h) as f32), b[i][1].min((a + h) as f32)];
        }
        b
    }

    /// Feasible samples of one batch drawn inside `b` that land in `tile`.
    fn draw(&mut self, tile: usize, b: &Bounds, count: u32) -> Result<Vec<Sample>, SamplingError> {
        let n = self.params.n();
        for (i, jb) in joint_boxes(b, n).enumerate() {
            self.boxes[tile * n + i] = jb;
        }
        let tables = Tables {
            params: &self.params,
            active: &self.active,
            boxes: &self.boxes,
            thresholds: &self.thresholds,
        };
        let batch = SampleBatch {
            stream: self.next_stream,
            draw: Draw::Boxes {
                sources: &[tile as u32],
                per_tile: count,
            },
        };
        self.next_stream += 1;
        let r = self.backend.run(&tables, &batch);
        self.boxes[tile * n..tile * n + n].fill(EMPTY_BOX);
        let r = r?;
        Ok(r.candidates
            .iter()
            .filter(|c| c.tile as usize == tile)
            .map(Sample::from)
            .collect())
    }
}

impl Repair for BackendRepair<'_> {
    type Error = SamplingError;

    fn repair(
        &mut self,
        tile: usize,
        bounds: &Bounds,
        from: &[Angles],
        need: usize,
        budget: u32,
    ) -> Result<(Vec<Sample>, u64), SamplingError> {
        let t = Instant::now();
        let budget = budget.min(self.limit.saturating_sub(self.drawn).min(u32::MAX as u64) as u32);
        let aim = self.aim(tile, bounds, from);
        let (mut found, mut drawn, mut chunk) = (Vec::new(), 0u32, REPAIR_CHUNK);
        let mut k = 0;
        while found.len() < need && drawn < budget {
            let count = chunk.min(budget - drawn);
            let b = Self::stage_box(bounds, &aim, k);
            found.extend(self.draw(tile, &b, count)?);
            drawn += count;
            if k >= REPAIR_HALF_WIDTHS.len() {
                chunk = chunk.saturating_mul(2);
            }
            k += 1;
        }
        self.seconds += t.elapsed().as_secs_f64();
        self.drawn += drawn as u64;
        self.drawn_per_tile[tile] += drawn as u64;
        self.feasible[tile] += found.len() as u64;
        Ok((found, drawn as u64))
    }
}

/// What the passes' [`Rules`] borrow, built once per generation.
struct RuleTables {
    limits: Vec<f32>,
    path: Vec<usize>,
    reachable: Vec<bool>,
}

impl RuleTables {
    fn new(s: &Scenario, grid: &Grid, params: &Params) -> Self {
        Self {
            limits: (0..s.n_links()).map(|i| params.limit(i)).collect(),
            path: path_tiles(grid, &s.path),
            reachable: grid.within_reach(s.reach()),
        }
    }

    fn rules<'a>(&'a self, s: &Scenario, grid: &'a Grid) -> Rules<'a> {
        Rules {
            grid,
            n: s.n_links(),
            delta: s.smoothing.delta,
            keep: s.smoothing.keep,
            limits: &self.limits,
            order: s.smoothing.order,
            path: &self.path,
            repair: s.smoothing.repair,
            reachable: &self.reachable,
        }
    }
}

impl<'a> BackendRepair<'a> {
    fn new(backend: &'a mut Backend, s: &Scenario, grid: &'a Grid, params: Params) -> Self {
        Self {
            backend,
            params,
            active: grid.active.iter().map(|&a| a as u32).collect(),
            grid,
            links: s.arm.links.clone(),
            next_stream: REPAIR_STREAM,
            drawn: 0,
            limit: s.sampling.budget,
            feasible: vec![0; grid.len()],
            drawn_per_tile: vec![0; grid.len()],
            seconds: 0.0,
            boxes: vec![EMPTY_BOX; grid.len() * s.n_links()],
            thresholds: vec![f32::NEG_INFINITY; grid.len()],
        }
    }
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
    let rules = tables.rules(s, grid);
    let mut repair = BackendRepair::new(backend, s, grid, params);
    let t = Instant::now();
    let (start, start_choice) = choose(s, &rules, &filled.sorted(), filled.drawn)?;
    let pass = |pools, start, chain: Option<&Chain>, repair: &mut BackendRepair| {
        passes(s, &rules, filled, pools, start, chain, repair, progress)
    };
    let mut out = pass(filled.sorted(), start, None, &mut repair)?;
    out.smoothing_seconds += t.elapsed().as_secs_f64() - out.wall_seconds;
    let mut chain = None;
    let seams = |sm: &Smoothed| path_seams(s, grid, sm);
    if let Some(c) = &start_choice
        && rules.order != Order::Paper
        && seams(&out.smoothed) > 0
    {
        // Growth one tile at a time left a seam on the path: choose the path's poses jointly
        // and grow from them instead, if that crosses fewer.
        let t = Instant::now();
        let mut pools = filled.sorted();
        let family = smoothing::start::family(&rules, &pools, c.chosen.tile);
        let ch = smoothing::chain::choose(&rules, &s.path, &mut pools, &family, &mut repair)?;
        if let Some((tile, sample)) = ch.first() {
            let start = StartPose {
                tile,
                pose: Some(sample.beta),
            };
            let mut second = pass(pools, start, Some(&ch), &mut repair)?;
            second.smoothing_seconds += t.elapsed().as_secs_f64() - second.wall_seconds;
            if seams(&second.smoothed) < seams(&out.smoothed) {
                second.smoothing_seconds += out.smoothing_seconds;
                second.refinement_seconds += out.refinement_seconds;
                second.refinement_samples += out.refinement_samples;
                out = second;
                chain = Some(ch);
            }
        }
    }
    Ok(Refined {
        final_survival_pct: out.final_survival_pct,
        smoothed: out.smoothed,
        start_choice,
        chain,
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
    let mut smoothed = smoothing::smooth(rules, pools, start, chain, repair)?.ok_or_else(|| {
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
        let t = Instant::now();
        let (merged, samples) = refinement_round(s, &smoothed, repair, round, progress)?;
        refinement_sampling_seconds += t.elapsed().as_secs_f64();
        refinement_samples += samples;
        merged_total = merged.iter().map(Vec::len).sum();
        smoothed = smoothing::smooth(rules, merged, start, chain, repair)?
            .expect("the start tile kept its samples");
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

/// Seams the path crosses in a smoothing's result, counted as `select` will find them.
fn path_seams(s: &Scenario, grid: &Grid, sm: &Smoothed) -> usize {
    let keep = s.smoothing.keep;
    let best: Vec<Option<Angles>> = sm.tiles.iter().map(|t| t.first().map(|s| s.beta)).collect();
    let full: Vec<bool> = (0..grid.len())
        .map(|t| grid.active[t] && sm.tiles[t].len() >= keep)
        .collect();
    smoothing::path_crossings(grid, &s.path, &best, &full, s.n_links(), s.smoothing.delta)
        .iter()
        .filter(|c| matches!(c, smoothing::Crossing::Seam { .. }))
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
    let boxes = smoothing::allowed_boxes(&smoothed.bounds, s.n_links());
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

/// The start: the scenario's point (its tile's best pose), or the best candidate under
/// `auto` (a tile and the seed of one of its families).
fn choose(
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
) -> Result<Option<(StartChoice, Chain)>, GenerateError> {
    let mut params = Params::new(s, grid, s.sampling.seed);
    params.flags |= kernel::FLAG_F6;
    let tables = RuleTables::new(s, grid, &params);
    let rules = tables.rules(s, grid);
    if rules.order == Order::Paper || rules.path.is_empty() {
        return Ok(None);
    }
    let mut pools = filled.sorted();
    let mut repair = BackendRepair::new(backend, s, grid, params);
    let Some(c) = smoothing::choose_start(&rules, &pools) else {
        return Ok(None);
    };
    let family = smoothing::start::family(&rules, &pools, c.chosen.tile);
    let chain = smoothing::chain::choose(&rules, &s.path, &mut pools, &family, &mut repair)?;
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
) -> Result<Option<StartQuestion>, GenerateError> {
    let Some((c, chain)) = auto_chain(s, grid, backend, filled)? else {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::cpu::CpuSampler;
    use crate::scenario::builtin;

    /// Repair files only feasible samples inside its tile and its box, whatever box and
    /// tile it is asked for, and stops once it has what it needs.
    #[test]
    fn repair_never_files_a_sample_outside_its_tile_or_its_box() {
        let s = builtin("mid-obstacle").expect("built-in");
        let grid = Grid::new(&s);
        let plain = Params::new(&s, &grid, 3);
        let mut params = plain;
        params.flags |= kernel::FLAG_F6;
        let n = s.n_links();
        let limits: Vec<f32> = (0..n).map(|i| params.limit(i)).collect();
        let mut backend = Backend::Cpu(CpuSampler::new(2));
        let mut r = BackendRepair {
            backend: &mut backend,
            params,
            active: grid.active.iter().map(|&a| a as u32).collect(),
            grid: &grid,
            links: s.arm.links.clone(),
            next_stream: REPAIR_STREAM,
            drawn: 0,
            limit: u64::MAX,
            feasible: vec![0; grid.len()],
            drawn_per_tile: vec![0; grid.len()],
            seconds: 0.0,
            boxes: vec![EMPTY_BOX; grid.len() * n],
            thresholds: vec![f32::NEG_INFINITY; grid.len()],
        };
        // References: poses of a few generation samples, boxes around them.
        let mut checked = 0;
        for (k, index) in (0..400_000u64).step_by(997).enumerate().take(60) {
            let o = kernel::evaluate(&plain, 0, index, kernel::Source::Limits, &r.active, &[]);
            let from = o.pose.beta;
            let delta = [0.5, 0.3, 0.1][k % 3];
            let Some(bounds) = smoothing::bounds_of(&[from], &limits, delta) else {
                continue;
            };
            // The tile of the reference's end point, or a neighbour of it.
            let Some(tile) = grid.tile_of(
                o.pose.px[n - 1] as f64 + 5.0 * (k % 2) as f64,
                o.pose.py[n - 1] as f64,
            ) else {
                continue;
            };
            if !grid.active[tile] {
                continue;
            }
            let need = 1 + k % 7;
            let (found, drawn) = r.repair(tile, &bounds, &[from], need, 30_000).expect("cpu");
            assert!(drawn <= 30_000);
            if found.len() < need {
                assert_eq!(drawn, 30_000, "gave up before the budget was spent");
            }
            let mut boxes = vec![EMPTY_BOX; grid.len() * n];
            for (i, b) in joint_boxes(&bounds, n).enumerate() {
                boxes[tile * n + i] = b;
            }
            let [x0, y0, x1, y1] = grid.rect(tile);
            for smp in &found {
                assert_eq!(smp.origin(), crate::tiles::Origin::Repaired);
                let (x, y) = (smp.end[0] as f64, smp.end[1] as f64);
                assert!(
                    x >= x0 - 1e-4 && x <= x1 + 1e-4 && y >= y0 - 1e-4 && y <= y1 + 1e-4,
                    "end {x} {y} outside tile {tile}"
                );
                for i in 0..n {
                    assert!(
                        smp.beta[i] >= bounds[i][0] && smp.beta[i] <= bounds[i][1],
                        "joint {i} outside the box"
                    );
                }
                let pose = kernel::fk(&r.params, smp.beta);
                let t = kernel::tile_of(&r.params, pose.px[n - 1], pose.py[n - 1]);
                assert_eq!(t, tile as i32);
                assert_eq!(
                    kernel::feasibility(&r.params, t, &pose, &r.active, &boxes),
                    kernel::Verdict::Feasible
                );
                checked += 1;
            }
        }
        assert!(checked > 50, "only {checked} repaired samples checked");
        assert_eq!(r.drawn, r.drawn_per_tile.iter().sum::<u64>());
    }
}
