//! LM, BR and SCG on synthetic 7-link data (3 runs each, 2-19-7, 1000 epochs): training mse,
//! end-point error of the net's angles on 500 held-out end points, time. Two datasets: the
//! smooth family of `nn::data::synthetic`, and the same with every angle moved by up to
//! ±0.05 rad (end points recomputed, so each row is still an exact pose, but neighbouring
//! rows resolve the redundancy unevenly, as preselected data do).
//!
//! cargo run --release --example compare_methods

use preselect::arm::end_point;
use preselect::nn::{Dataset, Method, TrainOptions, data, new_network, train};
use rand::{RngExt, SeedableRng};

const LINKS: [f64; 7] = [25.0; 7];

fn jittered(d: &Dataset, amplitude: f64, seed: u64) -> Dataset {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out = d.clone();
    for r in 0..d.rows() {
        let beta = &mut out.targets[r * d.outputs..(r + 1) * d.outputs];
        for b in beta.iter_mut() {
            *b += rng.random_range(-amplitude..=amplitude);
        }
        out.inputs[r] = end_point(&LINKS, beta);
    }
    out
}

fn main() {
    let held_out = data::synthetic(500, &LINKS, 99);
    for (label, d) in [
        ("smooth", data::synthetic(1680, &LINKS, 1)),
        (
            "jittered",
            jittered(&data::synthetic(1680, &LINKS, 1), 0.05, 7),
        ),
    ] {
        println!("{label} data, 1680 rows");
        println!("method run  epochs  train mse   end-point error max / mean   seconds  stop");
        for method in [Method::Lm, Method::Br, Method::Scg] {
            for run in 1..=3u64 {
                let mut net = new_network(&d, 19, run).unwrap();
                let opts = TrainOptions {
                    method,
                    epochs: 1000,
                    validation: false,
                    seed: run,
                    position: None,
                };
                let r = train(&mut net, &d, &opts, &mut |_| {}).unwrap();
                let errors: Vec<f64> = held_out
                    .inputs
                    .iter()
                    .map(|p| {
                        let e = end_point(&LINKS, &net.predict(*p));
                        (e[0] - p[0]).hypot(e[1] - p[1])
                    })
                    .collect();
                let max = errors.iter().fold(0.0f64, |a, &b| a.max(b));
                let mean = errors.iter().sum::<f64>() / errors.len() as f64;
                println!(
                    "{:<6} {run:>3} {:>7}  {:>9.3e}   {max:>10.3} / {mean:<10.4}   {:>7.2}  {}{}",
                    method.name(),
                    r.epochs,
                    r.performance,
                    r.seconds,
                    r.stop,
                    r.gamma
                        .map_or(String::new(), |g| format!(" (gamma {g:.1})")),
                );
            }
        }
        println!();
    }
}
