//! The trained network as a solver (`preselect solve`), targets per second on 2 cores:
//! the network alone (its pose for each target), the whole solver (exact and feasible), and
//! the numerical baseline cold with up to 20 random restarts, on one run's dataset and
//! network. The targets: network >= 2 000 000 targets/s, solver >= 100 000, and the
//! solver >= 20x the baseline at equal or better success (both printed first).
//!
//! `PRESELECT_BENCH_RUN=DIR` uses a run folder written by `preselect run`; otherwise the
//! bench makes one of obstacle-refined in a temporary folder first (`run`'s defaults, one
//! BR run; about half a minute).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use preselect::experiment::{self, RunOptions};
use preselect::nn::Method;
use preselect::progress::Silent;
use preselect::sampling::{Backend, BackendChoice};
use preselect::solve::area::{AreaOptions, random_targets};
use preselect::solve::{SolveOptions, Solver, baseline};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Duration;

/// A run folder, made here where none is given (kept alive by the returned guard).
fn run_folder() -> (PathBuf, Option<tempfile::TempDir>) {
    if let Some(dir) = std::env::var_os("PRESELECT_BENCH_RUN") {
        return (PathBuf::from(dir), None);
    }
    let tmp = tempfile::tempdir().expect("a temporary folder");
    let s = preselect::scenario::builtin("obstacle-refined").expect("a built-in");
    let mut backend = Backend::choose(BackendChoice::Cpu, 0, &Silent).expect("the CPU sampler");
    let o = RunOptions {
        methods: vec![Method::Br],
        runs: 1,
        hidden: 19,
        epochs: 1000,
        train_seed: 1,
        position_weight: experiment::DEFAULT_POSITION_WEIGHT,
        position_epochs: preselect::nn::position::DEFAULT_EPOCHS,
        clearance_weight: experiment::DEFAULT_CLEARANCE_WEIGHT,
        clearance_margin: None,
        area: AreaOptions {
            targets: 0,
            ..AreaOptions::default()
        },
    };
    experiment::run(&s, &mut backend, &o, tmp.path(), &Silent).expect("the run");
    (tmp.path().to_path_buf(), Some(tmp))
}

fn success_line(solver: &Solver, targets: &[[f64; 2]]) {
    let solved = solver
        .solve(targets)
        .iter()
        .filter(|s| s.is_success())
        .count();
    let restarts = targets
        .par_iter()
        .filter(|&&t| baseline::restarts(solver, t, baseline::RESTARTS, 1).success)
        .count();
    eprintln!(
        "success on {} targets of `{}`: solver {:.2} %, cold + {} restarts {:.2} %",
        targets.len(),
        solver.scenario().name,
        100.0 * solved as f64 / targets.len() as f64,
        baseline::RESTARTS,
        100.0 * restarts as f64 / targets.len() as f64
    );
}

fn solve(c: &mut Criterion) {
    let (dir, _guard) = run_folder();
    let solver = Solver::from_run(&dir, SolveOptions::default()).expect("a run folder");
    let many = random_targets(&solver, 1_000_000, 1);
    let some = &many[..20_000];
    let few = &many[..2_000];
    success_line(&solver, few);
    let mut group = c.benchmark_group("solve");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    group.throughput(Throughput::Elements(many.len() as u64));
    group.bench_function("network_alone_1M", |b| {
        b.iter(|| {
            many.par_iter()
                .map(|&t| solver.network_pose(t)[0])
                .sum::<f64>()
        })
    });
    group.throughput(Throughput::Elements(some.len() as u64));
    group.bench_function("solver_20k", |b| b.iter(|| solver.solve(some)));
    group.throughput(Throughput::Elements(few.len() as u64));
    group.bench_function("cold_with_20_restarts_2k", |b| {
        b.iter(|| {
            few.par_iter()
                .filter(|&&t| baseline::restarts(&solver, t, baseline::RESTARTS, 1).success)
                .count()
        })
    });
    group.finish();
}

criterion_group!(benches, solve);
criterion_main!(benches);
