//! Raw samples per second of the CPU sampler on `obstacle` (1 thread and all cores), and the
//! whole `generate` of `obstacle-refined`. State is built outside the timed loops.
//!
//! `cargo bench --bench sampling`; the median is the middle of criterion's estimate.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use preselect::generate::generate;
use preselect::sampling::cpu::{CpuSampler, Kernel};
use preselect::sampling::{Backend, Draw, Params, SampleBatch, Tables};
use preselect::scenario::{Grid, builtin};
use std::hint::black_box;
use std::time::Duration;

const BATCH: u64 = 1 << 23;

fn sampler(c: &mut Criterion) {
    let s = builtin("obstacle").unwrap();
    let grid = Grid::new(&s);
    let params = Params::new(&s, &grid, 1);
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    // Thresholds of full pools would return fewer candidates; -inf is the filling phase.
    let thresholds = vec![f32::NEG_INFINITY; grid.len()];
    let tables = Tables {
        params: &params,
        active: &active,
        boxes: &[],
        thresholds: &thresholds,
    };
    let mut g = c.benchmark_group("cpu_sampler_obstacle");
    g.throughput(Throughput::Elements(BATCH));
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    // Every kernel this CPU runs (chosen at run time), on one and two threads.
    let kernels = Kernel::ALL.into_iter().filter(|k| k.supported());
    for (kernel, threads) in kernels.flat_map(|k| [(k, 1), (k, 2)]) {
        let cpu = CpuSampler::new(threads).with_lanes(kernel.lanes());
        let mut first = 0u64;
        g.bench_function(format!("{threads}_threads_{}", cpu.kernel().name()), |b| {
            b.iter(|| {
                let r = cpu.run(
                    &tables,
                    &SampleBatch {
                        stream: 0,
                        draw: Draw::Range {
                            first,
                            count: BATCH,
                        },
                    },
                );
                first += BATCH;
                black_box(r.candidates.len())
            })
        });
    }
    g.finish();
}

fn whole_generate(c: &mut Criterion) {
    let s = builtin("obstacle-refined").unwrap();
    let mut backend = Backend::Cpu(CpuSampler::new(0));
    let mut g = c.benchmark_group("generate");
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("obstacle-refined", |b| {
        b.iter(|| {
            black_box(
                generate(&s, &mut backend, &preselect::progress::Silent)
                    .unwrap()
                    .rows
                    .len(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, sampler, whole_generate);
criterion_main!(benches);
