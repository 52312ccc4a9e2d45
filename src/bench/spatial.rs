//! `preselect bench` on a spatial scenario: raw samples per second of the spatial kernel on
//! the CPU, at each vector width this CPU runs, measured in one run, the executors taking
//! turns repeat by repeat.

use super::{BenchOptions, median};
use crate::sampling::cpu::Kernel;
use crate::sampling::spatial::{SpatialParams, SpatialSampler, SpatialTables};
use crate::sampling::{Draw, SampleBatch};
use crate::scenario::spatial::SpatialScenario;
use std::fmt::Write;
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct SpatialBenchRow {
    pub kernel: Kernel,
    /// Median samples per second with every pool full (every test runs, nothing is kept).
    pub raw: f64,
    /// Median samples per second with every pool open (every feasible sample is kept).
    pub filling: f64,
    /// Of the samples drawn, the share that lands in an active voxel and the feasible share.
    pub landed: f64,
    pub feasible: f64,
}

#[derive(Clone, Debug)]
pub struct SpatialBenchReport {
    pub scenario: String,
    pub threads: usize,
    pub rows: Vec<SpatialBenchRow>,
}

/// Measures each kernel this CPU runs (the widest first, the scalar one last).
pub fn bench_spatial(s: &SpatialScenario, o: &BenchOptions) -> SpatialBenchReport {
    let grid = s.grid();
    let params = SpatialParams::new(s, &grid, s.file.sampling.seed);
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    let full = vec![f32::INFINITY; grid.len()];
    let open = vec![f32::NEG_INFINITY; grid.len()];
    let kernels: Vec<Kernel> = Kernel::ALL.into_iter().filter(|k| k.supported()).collect();
    let samplers: Vec<SpatialSampler> = kernels
        .iter()
        .map(|k| SpatialSampler::new(o.threads).with_lanes(k.lanes()))
        .collect();
    let mut first = 0u64;
    let mut run = |sampler: &SpatialSampler, thresholds: &[f32], count: u64| {
        let t = SpatialTables {
            params: &params,
            active: &active,
            boxes: &[],
            thresholds,
        };
        let batch = SampleBatch {
            stream: 0,
            draw: Draw::Range { first, count },
        };
        first += count;
        let start = Instant::now();
        let r = sampler.run(&t, &batch);
        let rate = count as f64 / start.elapsed().as_secs_f64();
        let landed: u64 = r.landed.iter().sum();
        let feasible: u64 = r.feasible.iter().sum();
        (
            rate,
            landed as f64 / count as f64,
            feasible as f64 / count as f64,
        )
    };
    let counts: Vec<u64> = samplers
        .iter()
        .map(|sm| {
            run(sm, &full, 1 << 18);
            let (r, ..) = run(sm, &full, 1 << 20);
            ((r * o.seconds) as u64).clamp(1 << 20, 1 << 40)
        })
        .collect();
    let mut raw = vec![Vec::new(); samplers.len()];
    let mut filling = vec![Vec::new(); samplers.len()];
    let mut shares = vec![(0.0, 0.0); samplers.len()];
    for _ in 0..o.repeats.max(1) {
        for (k, sm) in samplers.iter().enumerate() {
            raw[k].push(run(sm, &full, counts[k]).0);
            let (rate, landed, feasible) = run(sm, &open, counts[k]);
            filling[k].push(rate);
            shares[k] = (landed, feasible);
        }
    }
    let rows = kernels
        .into_iter()
        .enumerate()
        .map(|(k, kernel)| SpatialBenchRow {
            kernel,
            raw: median(raw[k].clone()),
            filling: median(filling[k].clone()),
            landed: shares[k].0,
            feasible: shares[k].1,
        })
        .collect();
    SpatialBenchReport {
        scenario: s.name().to_string(),
        threads: samplers[0].threads(),
        rows,
    }
}

impl SpatialBenchReport {
    /// The table `preselect bench` prints.
    pub fn table(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "spatial kernel on {} ({} threads), medians of repeated runs in one process",
            self.scenario, self.threads
        );
        let _ = writeln!(
            t,
            "{:<12} {:>16} {:>16} {:>9} {:>9}",
            "kernel", "raw samples/s", "filling/s", "landed", "feasible"
        );
        for r in &self.rows {
            let _ = writeln!(
                t,
                "{:<12} {:>16.0} {:>16.0} {:>8.2}% {:>8.2}%",
                r.kernel.name(),
                r.raw,
                r.filling,
                100.0 * r.landed,
                100.0 * r.feasible
            );
        }
        t
    }
}
