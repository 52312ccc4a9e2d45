//! `generate` on grids of 18 000, 72 000 and 450 000 tiles (`obstacle` with tiles of side 1,
//! 0.5 and 0.2, a budget of 3 M samples): smoothing's growth, its next seed and the repair
//! batches must stay linear in the tiles (they were quadratic: 72 000 tiles took 37 s).
//!
//! `cargo bench --bench growth`.

use criterion::{Criterion, criterion_group, criterion_main};
use preselect::generate::generate;
use preselect::progress::Silent;
use preselect::sampling::Backend;
use preselect::sampling::cpu::CpuSampler;
use preselect::scenario::builtin;
use std::time::Duration;

fn growth(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate_obstacle_budget_3M");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for (side, tiles) in [(1.0, "18k"), (0.5, "72k"), (0.2, "450k")] {
        let mut s = builtin("obstacle").unwrap();
        s.area.tile = side;
        s.sampling.budget = 3_000_000;
        let mut backend = Backend::Cpu(CpuSampler::new(0));
        g.bench_function(format!("{tiles}_tiles"), |b| {
            b.iter(|| generate(&s, &mut backend, &Silent).unwrap().rows.len())
        });
    }
    g.finish();
}

criterion_group!(benches, growth);
criterion_main!(benches);
