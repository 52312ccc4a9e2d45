//! Bayesian regularization at the paper's size: 2-19-7, 1680 rows, 1000 epochs (target: under
//! 2 s on the 2-core development machine). `PRESELECT_BENCH_DATA=path/to/dataset.csv` times
//! a real dataset; otherwise a smooth synthetic 7-link one of 1680 rows.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use preselect::nn::{Dataset, Method, TrainOptions, data, new_network, train};
use std::time::Duration;

fn dataset() -> Dataset {
    match std::env::var_os("PRESELECT_BENCH_DATA") {
        Some(path) => Dataset::read(path.as_ref()).expect("PRESELECT_BENCH_DATA: a dataset.csv"),
        None => data::synthetic(1680, &[25.0; 7], 1),
    }
}

fn training(c: &mut Criterion) {
    let data = dataset();
    let start = new_network(&data, 19, 1).expect("a usable dataset");
    let opts = TrainOptions {
        method: Method::Br,
        epochs: 1000,
        validation: false,
        seed: 1,
    };
    let name = format!("br_2-19-{}_{}_rows_1000_epochs", data.outputs, data.rows());
    let mut group = c.benchmark_group("training");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(25));
    group.bench_function(name, |b| {
        b.iter_batched(
            || start.clone(),
            |mut net| train(&mut net, &data, &opts, &mut |_| {}).expect("training runs"),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, training);
criterion_main!(benches);
