//! The solver judged over the whole covered area, not only the path (`run`'s area section):
//! seeded random targets uniform in the covered tiles, answered by the network alone, the
//! whole solver, and the numerical baseline cold and with restarts, side by side with their
//! times; and continuity along random straight segments.

use super::baseline;
use super::{Solver, Status, densify, mix, unit};
use crate::error::{Opt, OptionError};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::time::Instant;

#[derive(Clone, Debug, PartialEq)]
pub struct AreaOptions {
    /// Random targets.
    pub targets: usize,
    /// Keys the targets and segments (and the baseline's restarts).
    pub seed: u64,
    /// Random straight segments for the continuity check.
    pub segments: usize,
    pub segment_length: f64,
    /// Spacing of the points along each segment.
    pub step: f64,
}

impl AreaOptions {
    /// The targets drawn at most, [`super::MAX_TARGETS`] as for one batch of `solve`: they
    /// are held at once, and drawn only after the training, so a count past it is refused
    /// before any work.
    pub fn check(&self) -> Result<(), OptionError> {
        if self.targets > super::MAX_TARGETS {
            return Err(OptionError::new(
                Opt::AreaTargets,
                self.targets,
                format!(
                    "at most {}, as many as one batch of `solve` holds",
                    super::MAX_TARGETS
                ),
            ));
        }
        Ok(())
    }
}

impl Default for AreaOptions {
    fn default() -> Self {
        Self {
            targets: 2000,
            seed: 1,
            segments: 20,
            segment_length: 20.0,
            step: 0.5,
        }
    }
}

/// One solver's share of the targets.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Column {
    /// Targets answered with an exact pose that breaks no rule (for the network alone: a
    /// pose that breaks no rule, exact or not).
    pub success: usize,
    pub success_pct: f64,
    /// Wall time over all targets, on every thread, divided by the count.
    pub microseconds_per_target: f64,
    pub targets_per_second: f64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Continuity {
    pub segments: usize,
    pub segment_length: f64,
    pub step: f64,
    /// The network alone: the largest joint change between consecutive points, degrees.
    pub network_max_step_deg: f64,
    /// The solver's paths: the same, and the same with the seams left out.
    pub solver_max_step_deg: f64,
    pub solver_max_step_within_families_deg: f64,
    pub solver_seams: usize,
    /// Points of the solver's paths not answered `exact`.
    pub solver_failures: usize,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AreaReport {
    pub targets: usize,
    pub seed: u64,
    pub threads: usize,
    pub network: Column,
    pub solver: Column,
    pub cold: Column,
    pub restarts: Column,
    /// The solver's answers per status and per step that succeeded.
    pub statuses: BTreeMap<String, usize>,
    pub methods: BTreeMap<String, usize>,
    pub continuity: Continuity,
}

/// Target `i` of the draw under `seed`: a covered tile uniformly, then a point uniformly in it.
fn target(solver: &Solver, covered: &[usize], seed: u64, i: u64) -> [f64; 2] {
    let key = mix(seed ^ mix(i));
    let tile = covered[((unit(key) * covered.len() as f64) as usize).min(covered.len() - 1)];
    let [x0, y0, x1, y1] = solver.grid.rect(tile);
    [
        x0 + unit(key ^ 1) * (x1 - x0),
        y0 + unit(key ^ 2) * (y1 - y0),
    ]
}

/// Seeded random targets uniform in the covered tiles.
pub fn random_targets(solver: &Solver, count: usize, seed: u64) -> Vec<[f64; 2]> {
    let covered: Vec<usize> = (0..solver.covered.len())
        .filter(|&t| solver.covered[t])
        .collect();
    if covered.is_empty() {
        return Vec::new();
    }
    (0..count as u64)
        .map(|i| target(solver, &covered, seed, i))
        .collect()
}

fn column(success: usize, count: usize, seconds: f64) -> Column {
    let n = count.max(1) as f64;
    Column {
        success,
        success_pct: 100.0 * success as f64 / n,
        microseconds_per_target: 1e6 * seconds / n,
        targets_per_second: if seconds > 0.0 {
            count as f64 / seconds
        } else {
            0.0
        },
    }
}

/// Times `f` over every target in parallel; returns its successes and the wall seconds.
fn timed<F: Fn([f64; 2]) -> bool + Sync>(targets: &[[f64; 2]], f: F) -> (usize, f64) {
    let t = Instant::now();
    let ok = targets.par_iter().filter(|&&x| f(x)).count();
    (ok, t.elapsed().as_secs_f64())
}

pub fn measure(solver: &Solver, o: &AreaOptions) -> AreaReport {
    let targets = random_targets(solver, o.targets, o.seed);
    let n = targets.len();
    let checker = solver.checker();
    let (net_ok, net_s) = timed(&targets, |t| {
        checker.violations(&solver.network_pose(t)).is_empty()
    });
    let t = Instant::now();
    let solutions = solver.solve(&targets);
    let solver_s = t.elapsed().as_secs_f64();
    let (cold_ok, cold_s) = timed(&targets, |t| baseline::cold(solver, t).success);
    let (restart_ok, restart_s) = timed(&targets, |t| {
        baseline::restarts(solver, t, baseline::RESTARTS, o.seed).success
    });
    let mut statuses = BTreeMap::new();
    let mut methods = BTreeMap::new();
    for s in &solutions {
        *statuses.entry(s.status.to_string()).or_insert(0) += 1;
        if s.status == Status::Exact
            && let Some(m) = s.method
        {
            *methods.entry(m.to_string()).or_insert(0) += 1;
        }
    }
    let solved = solutions.iter().filter(|s| s.is_success()).count();
    AreaReport {
        targets: n,
        seed: o.seed,
        threads: rayon::current_num_threads(),
        network: column(net_ok, n, net_s),
        solver: column(solved, n, solver_s),
        cold: column(cold_ok, n, cold_s),
        restarts: column(restart_ok, n, restart_s),
        statuses,
        methods,
        continuity: continuity(solver, o),
    }
}

/// Seeded straight segments of the options' length lying in the covered area, each point
/// of them covered.
fn random_segments(solver: &Solver, o: &AreaOptions) -> Vec<[[f64; 2]; 2]> {
    let mut out = Vec::new();
    let starts = random_targets(solver, 50 * o.segments, o.seed ^ 0x5e6);
    for (i, a) in starts.into_iter().enumerate() {
        if out.len() == o.segments {
            break;
        }
        let angle = 2.0 * std::f64::consts::PI * unit(mix(o.seed ^ 0xa11) ^ mix(i as u64));
        let b = [
            a[0] + o.segment_length * angle.cos(),
            a[1] + o.segment_length * angle.sin(),
        ];
        let all_covered = densify(&[a, b], o.step)
            .iter()
            .all(|(_, p)| solver.covered_tile(*p).is_some() && !solver.unreachable(*p));
        if all_covered {
            out.push([a, b]);
        }
    }
    out
}

fn continuity(solver: &Solver, o: &AreaOptions) -> Continuity {
    let segments = random_segments(solver, o);
    let per_segment: Vec<(f64, f64, f64, usize, usize)> = segments
        .par_iter()
        .map(|seg| {
            let points = densify(seg, o.step);
            let poses: Vec<Vec<f64>> = points
                .iter()
                .map(|(_, p)| solver.network_pose(*p))
                .collect();
            let net = poses
                .windows(2)
                .map(|w| crate::readjust::max_change_deg(&w[0], &w[1]))
                .fold(0.0, f64::max);
            let path = solver
                .solve_path(seg, o.step)
                .expect("a segment of two points and a positive step");
            (
                net,
                path.max_step_deg(),
                path.max_step_deg_within_families(),
                path.seams.len(),
                path.failures(),
            )
        })
        .collect();
    let max = |f: fn(&(f64, f64, f64, usize, usize)) -> f64| {
        per_segment.iter().map(f).fold(0.0, f64::max)
    };
    Continuity {
        segments: segments.len(),
        segment_length: o.segment_length,
        step: o.step,
        network_max_step_deg: max(|s| s.0),
        solver_max_step_deg: max(|s| s.1),
        solver_max_step_within_families_deg: max(|s| s.2),
        solver_seams: per_segment.iter().map(|s| s.3).sum(),
        solver_failures: per_segment.iter().map(|s| s.4).sum(),
    }
}
