//! Repair over voxels (SPEC 6b, 11): samples drawn with the spatial sampler inside a short
//! voxel's allowed box, aimed as the planar repair aims (a pose inside the box that puts
//! the end point at the voxel's centre, then boxes widening round it; `repair::staged`).

use super::repair::staged;
use crate::arm::spatial::SpatialArm;
use crate::sampling::kernel::{EMPTY_BOX, JointBox, joint_boxes};
use crate::sampling::spatial::kernel::FLAG_REFINE;
use crate::sampling::spatial::{SpatialParams, SpatialSampler, SpatialTables};
use crate::sampling::{Draw, SampleBatch};
use crate::scenario::Grid;
use crate::scenario::spatial::SpatialScenario;
use crate::smoothing::{Angles, Bounds, Repair};
use crate::tiles::{REPAIR_STREAM, Sample};

pub struct SpatialRepair<'a> {
    sampler: &'a SpatialSampler,
    grid: &'a Grid,
    arm: SpatialArm,
    /// With the refinement flag on: only samples inside the voxel's box count.
    params: SpatialParams,
    active: Vec<u32>,
    /// Every box empty but the drawing voxel's, set and cleared by each draw.
    boxes: Vec<JointBox>,
    thresholds: Vec<f32>,
    next_stream: u32,
    /// Samples drawn, and per voxel.
    pub drawn: u64,
    pub drawn_per_voxel: Vec<u64>,
}

impl<'a> SpatialRepair<'a> {
    pub fn new(sampler: &'a SpatialSampler, s: &SpatialScenario, grid: &'a Grid) -> Self {
        let mut params = SpatialParams::new(s, grid, s.file.sampling.seed);
        params.flags |= FLAG_REFINE;
        Self {
            sampler,
            grid,
            arm: s.arm(),
            params,
            active: grid.active.iter().map(|&a| a as u32).collect(),
            boxes: vec![EMPTY_BOX; grid.len() * s.n_joints()],
            thresholds: vec![f32::NEG_INFINITY; grid.len()],
            next_stream: REPAIR_STREAM,
            drawn: 0,
            drawn_per_voxel: vec![0; grid.len()],
        }
    }

    /// The pose nearest the first of `from` inside `bounds` that puts the end point at the
    /// voxel's centre.
    fn aim(&self, voxel: usize, bounds: &Bounds, from: &[Angles]) -> Vec<f64> {
        let n = self.arm.n();
        let lo: Vec<f64> = bounds[..n].iter().map(|b| b[0] as f64).collect();
        let hi: Vec<f64> = bounds[..n].iter().map(|b| b[1] as f64).collect();
        let [a, b] = self.grid.bounds(voxel);
        let centre = std::array::from_fn(|k| (a[k] + b[k]) / 2.0);
        let start: Vec<f64> = (0..n)
            .map(|i| (from[0][i] as f64).clamp(lo[i], hi[i]))
            .collect();
        let tolerance = self.grid.side / 20.0;
        self.arm
            .reach_within(&lo, &hi, &start, centre, 0.05, tolerance, 30)
    }

    /// Feasible samples of one batch drawn inside `b` that land in `voxel`.
    fn draw(&mut self, voxel: usize, b: &Bounds, count: u32) -> Vec<Sample> {
        let n = self.arm.n();
        for (i, jb) in joint_boxes(&b[..n]).enumerate() {
            self.boxes[voxel * n + i] = jb;
        }
        let stream = self.next_stream;
        self.next_stream += 1;
        let sources = [voxel as u32];
        let batch = SampleBatch {
            stream,
            draw: Draw::Boxes {
                sources: &sources,
                per_tile: count,
            },
        };
        let t = SpatialTables {
            params: &self.params,
            active: &self.active,
            boxes: &self.boxes,
            thresholds: &self.thresholds,
        };
        let r = self.sampler.run(&t, &batch);
        self.boxes[voxel * n..voxel * n + n].fill(EMPTY_BOX);
        r.candidates
            .iter()
            .filter(|c| c.tile as usize == voxel)
            .map(Sample::from)
            .collect()
    }
}

impl Repair for SpatialRepair<'_> {
    type Error = std::convert::Infallible;

    fn repair(
        &mut self,
        voxel: usize,
        bounds: &Bounds,
        from: &[Angles],
        need: usize,
        budget: u32,
        accept: &dyn Fn(&Sample) -> bool,
    ) -> Result<(Vec<Sample>, u64), Self::Error> {
        let aim = self.aim(voxel, bounds, from);
        let (found, drawn) = staged(bounds, &aim, need, budget, accept, |b, count| {
            Ok::<_, Self::Error>(self.draw(voxel, b, count))
        })?;
        self.drawn += drawn as u64;
        self.drawn_per_voxel[voxel] += drawn as u64;
        Ok((found, drawn as u64))
    }
}
