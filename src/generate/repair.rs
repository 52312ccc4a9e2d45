//! Repair (SPEC 6b): samples drawn inside a short tile's allowed box with the run's
//! executor, and the tables every pass of one generation borrows.

use crate::arm;
use crate::motion::Motion;
use crate::path::{near_path, path_tiles};
use crate::progress::Progress;
use crate::sampling::kernel::{EMPTY_BOX, joint_boxes};
use crate::sampling::{Backend, Draw, Params, SampleBatch, SamplingError, Tables, kernel};
use crate::scenario::{Grid, MAX_LINKS, Scenario};
use crate::smoothing::{Angles, Bounds, Repair, Rules, Stop};
use crate::tiles::{REPAIR_STREAM, Sample};
use std::time::Instant;

/// Draws repair samples with the run's executor. Uniform samples in a whole allowed box
/// rarely land in one tile and, for a folded arm, nearly all cross themselves; so the draws
/// start in small boxes around the pose nearest `from` that puts the end point at the tile's
/// centre (damped least squares inside the allowed box), widening to the whole box.
pub(super) struct BackendRepair<'a> {
    pub(super) backend: &'a mut Backend,
    /// With F6 on: only samples inside the tile's box count.
    pub(super) params: Params,
    pub(super) active: Vec<u32>,
    pub(super) grid: &'a Grid,
    links: Vec<f64>,
    next_stream: u32,
    pub(super) drawn: u64,
    /// Repair samples in all at most (the scenario's sampling budget): past it, short tiles
    /// stay short and say so.
    limit: u64,
    pub(super) feasible: Vec<u64>,
    pub(super) drawn_per_tile: Vec<u64>,
    pub(super) seconds: f64,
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
        let chosen = self.tables_for(tile, bounds, |_, t| {
            let feasible = |b: &Vec<f64>| {
                let mut beta = [0.0f32; MAX_LINKS];
                for i in 0..n {
                    beta[i] = b[i] as f32;
                }
                let pose = kernel::fk(t.params, beta);
                let at = kernel::tile_of(t.params, pose.px[n - 1], pose.py[n - 1]);
                at == tile as i32
                    && kernel::feasibility(t.params, at, &pose, t.active, t.boxes)
                        == kernel::Verdict::Feasible
            };
            aimed
                .iter()
                .find(|b| feasible(b))
                .or(aimed.first())
                .cloned()
        });
        chosen.expect("repair aims from at least one pose")
    }

    /// The sampler's tables with `tile`'s box set to `bounds` (every other box stays empty)
    /// for `f`, the box cleared again after: the one table every check and draw of repair
    /// borrows.
    fn tables_for<T>(
        &mut self,
        tile: usize,
        bounds: &Bounds,
        f: impl FnOnce(&mut Backend, &Tables) -> T,
    ) -> T {
        let n = self.params.n();
        for (i, jb) in joint_boxes(&bounds[..n]).enumerate() {
            self.boxes[tile * n + i] = jb;
        }
        let tables = Tables {
            params: &self.params,
            active: &self.active,
            boxes: &self.boxes,
            thresholds: &self.thresholds,
        };
        let out = f(self.backend, &tables);
        self.boxes[tile * n..tile * n + n].fill(EMPTY_BOX);
        out
    }

    /// Feasible samples of one batch drawn inside `b` that land in `tile`.
    fn draw(&mut self, tile: usize, b: &Bounds, count: u32) -> Result<Vec<Sample>, SamplingError> {
        let stream = self.next_stream;
        self.next_stream += 1;
        let sources = [tile as u32];
        let batch = SampleBatch {
            stream,
            draw: Draw::Boxes {
                sources: &sources,
                per_tile: count,
            },
        };
        let r = self.tables_for(tile, b, |backend, tables| backend.run(tables, &batch))?;
        Ok(r.candidates
            .iter()
            .filter(|c| c.tile as usize == tile)
            .map(Sample::from)
            .collect())
    }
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

/// Repair's draws, whatever the arm: batches in boxes widening round `aim` (the pose that
/// puts the end point in the tile), then in the whole allowed box with batches doubling,
/// until `need` samples that `accept` takes have come or `budget` are drawn. `draw` gives
/// a batch's feasible samples that land in the tile. Returns those taken and the draws.
pub(crate) fn staged<E>(
    bounds: &Bounds,
    aim: &[f64],
    need: usize,
    budget: u32,
    accept: &dyn Fn(&Sample) -> bool,
    mut draw: impl FnMut(&Bounds, u32) -> Result<Vec<Sample>, E>,
) -> Result<(Vec<Sample>, u32), E> {
    let (mut found, mut drawn, mut chunk) = (Vec::new(), 0u32, REPAIR_CHUNK);
    let mut k = 0;
    while found.len() < need && drawn < budget {
        let count = chunk.min(budget - drawn);
        let b = stage_box(bounds, aim, k);
        found.extend(draw(&b, count)?.into_iter().filter(|s| accept(s)));
        drawn += count;
        if k >= REPAIR_HALF_WIDTHS.len() {
            chunk = chunk.saturating_mul(2);
        }
        k += 1;
    }
    Ok((found, drawn))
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
        accept: &dyn Fn(&Sample) -> bool,
    ) -> Result<(Vec<Sample>, u64), SamplingError> {
        let t = Instant::now();
        let budget = budget.min(self.limit.saturating_sub(self.drawn).min(u32::MAX as u64) as u32);
        let aim = self.aim(tile, bounds, from);
        let (found, drawn) = staged(bounds, &aim, need, budget, accept, |b, count| {
            self.draw(tile, b, count)
        })?;
        self.seconds += t.elapsed().as_secs_f64();
        self.drawn += drawn as u64;
        self.drawn_per_tile[tile] += drawn as u64;
        self.feasible[tile] += found.len() as u64;
        Ok((found, drawn as u64))
    }
}

/// What the passes' [`Rules`] borrow, built once per generation.
pub(super) struct RuleTables {
    limits: Vec<[f32; 2]>,
    path: Vec<usize>,
    reachable: Vec<bool>,
    motion: Option<Motion>,
    near_path: Vec<bool>,
}

impl RuleTables {
    pub(super) fn new(s: &Scenario, grid: &Grid, params: &Params) -> Self {
        let path = path_tiles(grid, &s.path);
        Self {
            limits: (0..s.n_links())
                .map(|i| [-params.limit(i), params.limit(i)])
                .collect(),
            near_path: near_path(grid, &path),
            path,
            reachable: grid.within_reach(s.reach()),
            motion: Motion::for_scenario(s),
        }
    }

    pub(super) fn rules<'a>(
        &'a self,
        s: &Scenario,
        grid: &'a Grid,
        progress: &'a dyn Progress,
    ) -> Rules<'a> {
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
            motion: self.motion.as_ref(),
            near_path: &self.near_path,
            stop: Stop(Some(progress)),
        }
    }
}

impl<'a> BackendRepair<'a> {
    pub(super) fn new(
        backend: &'a mut Backend,
        s: &Scenario,
        grid: &'a Grid,
        params: Params,
    ) -> Self {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::cpu::CpuSampler;
    use crate::scenario::builtin;
    use crate::smoothing;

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
        let limits: Vec<[f32; 2]> = (0..n)
            .map(|i| [-params.limit(i), params.limit(i)])
            .collect();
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
            let (found, drawn) = r
                .repair(tile, &bounds, &[from], need, 30_000, &|_| true)
                .expect("cpu");
            assert!(drawn <= 30_000);
            if found.len() < need {
                assert_eq!(drawn, 30_000, "gave up before the budget was spent");
            }
            let mut boxes = vec![EMPTY_BOX; grid.len() * n];
            for (i, b) in joint_boxes(&bounds[..n]).enumerate() {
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
