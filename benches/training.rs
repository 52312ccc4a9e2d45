//! Bayesian regularization at the paper's size: 2-19-7, 1680 rows, 1000 epochs (target: under
//! 2 s on the 2-core development machine), on the angles alone, with the end-point term
//! at `run`'s default weight (its 80 more epochs on both residual kinds: target at most
//! twice the first), and with `run`'s clearance term too, on obstacle-refined's obstacle.
//! `PRESELECT_BENCH_DATA=path/to/dataset.csv` times a real dataset of the
//! paper's arm (7 links of 25); otherwise a smooth synthetic one of 1680 rows.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use preselect::experiment::{DEFAULT_CLEARANCE_WEIGHT, DEFAULT_POSITION_WEIGHT};
use preselect::nn::clearance::ClearanceTerm;
use preselect::nn::{
    Dataset, Method, PositionTerm, TrainOptions, data, new_network, position, train,
};
use std::time::Duration;

const LINKS: [f64; 7] = [25.0; 7];

fn dataset() -> Dataset {
    match std::env::var_os("PRESELECT_BENCH_DATA") {
        Some(path) => Dataset::read(path.as_ref()).expect("PRESELECT_BENCH_DATA: a dataset.csv"),
        None => data::synthetic(1680, &LINKS, 1),
    }
}

fn training(c: &mut Criterion) {
    let data = dataset();
    let start = new_network(&data, 19, 1).expect("a usable dataset");
    let angles = TrainOptions {
        method: Method::Br,
        epochs: 1000,
        validation: false,
        seed: 1,
        position: None,
    };
    let both = TrainOptions {
        position: Some(PositionTerm {
            path: Vec::new(),
            weight: DEFAULT_POSITION_WEIGHT,
            links: LINKS.to_vec(),
            epochs: position::DEFAULT_EPOCHS,
            clearance: None,
        }),
        ..angles.clone()
    };
    let scenario = preselect::scenario::builtin("obstacle-refined").expect("a built-in");
    let mut clear = both.clone();
    if let Some(p) = clear.position.as_mut() {
        p.clearance = ClearanceTerm::for_scenario(&scenario, DEFAULT_CLEARANCE_WEIGHT, None);
    }
    let size = format!("2-19-{}_{}_rows_1000_epochs", data.outputs, data.rows());
    let mut group = c.benchmark_group("training");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(25));
    for (name, opts) in [
        (format!("br_{size}"), &angles),
        (
            format!("br_{size}_position_{DEFAULT_POSITION_WEIGHT}"),
            &both,
        ),
        (
            format!(
                "br_{size}_position_{DEFAULT_POSITION_WEIGHT}_clearance_{DEFAULT_CLEARANCE_WEIGHT}"
            ),
            &clear,
        ),
    ] {
        group.bench_function(name, |b| {
            b.iter_batched(
                || start.clone(),
                |mut net| train(&mut net, &data, opts, &mut |_| {}).expect("training runs"),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, training);
criterion_main!(benches);
