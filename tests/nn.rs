//! The network stage through its public API and the built binary: Jacobian, training on a
//! known function, reproducibility, the network file, bad input, evaluation, fine-tuning.

mod common;
use common::{assert_refused, bin, training_info};

use preselect::eval;
use preselect::experiment::finetune::rows_near_path;
use preselect::nn::clearance::{ClearanceTerm, link_clearance};
use preselect::nn::json::{self, NetworkFile};
use preselect::nn::{
    DataError, Dataset, Method, Mlp, PositionTerm, Scaling, TrainOptions, new_network, train,
};
use preselect::scenario::Scenario;
use std::path::Path;

const TWO_LINKS: [f64; 2] = [25.0, 20.0];

/// Exact inverse kinematics of the two-link arm, elbow-up branch (elbow bent clockwise).
fn two_link_ik(x: f64, y: f64) -> [f64; 2] {
    let [a1, a2] = TWO_LINKS;
    let c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2.0 * a1 * a2);
    let b2 = -c2.acos();
    let b1 = y.atan2(x) - (a2 * b2.sin()).atan2(a1 + a2 * b2.cos());
    [b1, b2]
}

/// A 15 x 15 grid on x in [15, 30], y in [10, 25], as dataset.csv text.
fn two_link_csv() -> String {
    let mut text = String::from("tile_col,tile_row,x,y,beta_1,beta_2,fitness\n");
    for i in 0..15 {
        for k in 0..15 {
            let (x, y) = (15.0 + i as f64 * 15.0 / 14.0, 10.0 + k as f64 * 15.0 / 14.0);
            let b = two_link_ik(x, y);
            text += &format!("{},{},{x},{y},{},{},0\n", i / 3, k / 3, b[0], b[1]);
        }
    }
    text
}

fn two_link_data() -> Dataset {
    Dataset::parse(two_link_csv().as_bytes(), "two-link").unwrap()
}

/// Largest angle error against the exact inverse on points between the training grid's.
fn held_out_error(net: &Mlp) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..14 {
        for k in 0..14 {
            let x = 15.0 + (i as f64 + 0.5) * 15.0 / 14.0;
            let y = 10.0 + (k as f64 + 0.5) * 15.0 / 14.0;
            let (exact, net) = (two_link_ik(x, y), net.predict([x, y]));
            worst = worst
                .max((exact[0] - net[0]).abs())
                .max((exact[1] - net[1]).abs());
        }
    }
    worst
}

fn options(method: Method, epochs: usize) -> TrainOptions {
    TrainOptions {
        method,
        epochs,
        validation: false,
        seed: 1,
        position: None,
    }
}

#[test]
fn exact_two_link_inverse_is_what_the_data_holds() {
    for (x, y) in [(15.0, 10.0), (30.0, 25.0), (22.0, 17.0)] {
        let b = two_link_ik(x, y);
        let e = preselect::arm::end_point(&TWO_LINKS, &b);
        assert!((e[0] - x).abs() < 1e-9 && (e[1] - y).abs() < 1e-9);
        assert!(b[1] < 0.0, "elbow-up branch");
    }
}

#[test]
fn jacobian_matches_central_differences_to_1e6_relative() {
    let si = Scaling {
        min: vec![-3.0, 1.0],
        max: vec![5.0, 4.0],
    };
    let so = Scaling {
        min: vec![-1.0, 0.0, -2.0],
        max: vec![2.0, 0.5, 3.0],
    };
    let mut net = Mlp::nguyen_widrow(5, si, so, 11);
    let p0 = net.params();
    for point in [[0.5, 2.0], [-2.0, 3.5], [4.0, 1.2]] {
        let jac = net.jacobian(point);
        for i in 0..p0.len() {
            let h = 1e-6 * p0[i].abs().max(1.0);
            let mut p = p0.clone();
            p[i] += h;
            net.set_params(&p);
            let plus = net.predict(point);
            p[i] -= 2.0 * h;
            net.set_params(&p);
            let minus = net.predict(point);
            net.set_params(&p0);
            for k in 0..3 {
                let fd = (plus[k] - minus[k]) / (2.0 * h);
                let an = jac[(k, i)];
                // Relative where the entry is not tiny; rounding of the differences (~1e-10
                // absolute for a step of 1e-6) bounds how closely a near-zero entry can be
                // checked: below 1e-3 the bound is 1e-9 absolute.
                let tol = 1e-6 * an.abs().max(1e-3);
                assert!(
                    (fd - an).abs() <= tol,
                    "output {k}, parameter {i}: fd {fd} vs {an}"
                );
            }
        }
    }
}

#[test]
fn end_point_jacobian_matches_central_differences_to_1e6_relative() {
    let si = Scaling {
        min: vec![-3.0, 1.0],
        max: vec![5.0, 4.0],
    };
    let so = Scaling {
        min: vec![-1.0, 0.0, -2.0],
        max: vec![2.0, 0.5, 3.0],
    };
    let links = [3.0, 2.0, 1.5];
    let mut net = Mlp::nguyen_widrow(5, si, so, 11);
    let p0 = net.params();
    for point in [[0.5, 2.0], [-2.0, 3.5], [4.0, 1.2]] {
        let jac = net.end_point_jacobian(point, &links);
        assert_eq!(jac.shape(), (2, p0.len()));
        for i in 0..p0.len() {
            let h = 1e-6 * p0[i].abs().max(1.0);
            let mut p = p0.clone();
            let mut at = |v: f64| {
                p[i] = v;
                net.set_params(&p);
                preselect::arm::end_point(&links, &net.predict(point))
            };
            let (plus, minus) = (at(p0[i] + h), at(p0[i] - h));
            net.set_params(&p0);
            for d in 0..2 {
                let fd = (plus[d] - minus[d]) / (2.0 * h);
                let an = jac[(d, i)];
                // As for the angles' Jacobian, but the rounding of the differences grows with
                // the end point's size (about the reach, 6.5): absolute below 1e-3 reach.
                let tol = 1e-6 * an.abs().max(1e-3 * 6.5);
                assert!(
                    (fd - an).abs() <= tol,
                    "coordinate {d}, parameter {i}: fd {fd} vs {an}"
                );
            }
        }
    }
}

#[test]
fn lm_fits_the_two_link_inverse() {
    let data = two_link_data();
    let mut net = new_network(&data, 8, 3).unwrap();
    let report = train(&mut net, &data, &options(Method::Lm, 300), &mut |_| {}).unwrap();
    let err = held_out_error(&net);
    // Measured 8.4e-4 rad.
    assert!(
        err < 3e-3,
        "held-out angle error {err} rad, mse {}",
        report.performance
    );
}

#[test]
fn br_fits_the_two_link_inverse_with_gamma_in_range() {
    let data = two_link_data();
    let mut net = new_network(&data, 8, 3).unwrap();
    let p = net.n_params() as f64;
    let mut gammas = vec![];
    let report = train(&mut net, &data, &options(Method::Br, 300), &mut |r| {
        gammas.push(r.gamma.expect("br reports gamma every epoch"));
    })
    .unwrap();
    assert_eq!(gammas.len(), report.epochs + 1);
    assert_eq!(gammas[0], p, "gamma starts at P");
    for (epoch, g) in gammas.iter().enumerate() {
        assert!(
            *g > 0.0 && *g <= p,
            "epoch {epoch}: gamma {g} outside (0, {p}]"
        );
    }
    let err = held_out_error(&net);
    // Measured 6.2e-4 rad.
    assert!(
        err < 3e-3,
        "held-out angle error {err} rad, mse {}",
        report.performance
    );
}

#[test]
fn scg_reduces_the_error_but_less_than_lm() {
    let data = two_link_data();
    let trained = |method| {
        let mut net = new_network(&data, 8, 3).unwrap();
        let mut first = None;
        let report = train(&mut net, &data, &options(method, 300), &mut |r| {
            first.get_or_insert(r.performance);
        })
        .unwrap();
        (first.unwrap(), report)
    };
    let (start, scg) = trained(Method::Scg);
    let (lm_start, lm) = trained(Method::Lm);
    assert_eq!(start, lm_start, "one starting network");
    assert!(scg.performance < start / 100.0, "scg reduces the error");
    assert!(
        lm.performance < scg.performance,
        "lm ends below scg: {} vs {}",
        lm.performance,
        scg.performance
    );
    assert!(scg.gamma.is_none());
}

#[test]
fn same_seed_gives_identical_weights() {
    let data = two_link_data();
    for method in [Method::Lm, Method::Br, Method::Scg] {
        let run = || {
            let mut net = new_network(&data, 6, 42).unwrap();
            train(&mut net, &data, &options(method, 40), &mut |_| {}).unwrap();
            net.params()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<u64>>()
        };
        assert_eq!(run(), run(), "{method}");
    }
    let a = new_network(&data, 6, 1).unwrap().params();
    let b = new_network(&data, 6, 2).unwrap().params();
    assert_ne!(a, b, "another seed, other weights");
}

/// Weight 0 with links is the angle-only training, bit for bit: the links then only feed
/// the report's end-point error.
#[test]
fn position_weight_zero_trains_exactly_as_without_the_term() {
    let data = two_link_data();
    for method in [Method::Lm, Method::Br, Method::Scg] {
        let run = |position: Option<PositionTerm>| {
            let mut net = new_network(&data, 6, 42).unwrap();
            let opts = TrainOptions {
                position,
                ..options(method, 40)
            };
            let report = train(&mut net, &data, &opts, &mut |_| {}).unwrap();
            let bits: Vec<u64> = net.params().iter().map(|v| v.to_bits()).collect();
            (bits, report)
        };
        let (legacy, plain) = run(None);
        let (zero, with_links) = run(Some(PositionTerm {
            path: Vec::new(),
            weight: 0.0,
            links: TWO_LINKS.to_vec(),
            epochs: 30,
            clearance: None,
        }));
        assert_eq!(legacy, zero, "{method}");
        assert_eq!(with_links.epochs, plain.epochs, "{method}: no second stage");
        assert_eq!(with_links.objective, plain.performance, "{method}");
        assert_eq!(plain.end_point_rms, None);
        let rms = with_links
            .end_point_rms
            .expect("links give the end-point error");
        assert!(rms > 0.0 && rms < 5.0, "{method}: {rms}");
    }
}

/// Redundant data whose neighbouring rows resolve the redundancy unevenly, as preselected
/// rows do: poses of a 7-link arm with every angle moved by up to ±0.05 rad, end points
/// recomputed (each row is still an exact pose).
fn uneven_seven_link(rows: usize, links: &[f64], seed: u64) -> Dataset {
    use rand::{RngExt, SeedableRng};
    let mut d = preselect::nn::data::synthetic(rows, links, seed);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed + 100);
    for r in 0..d.rows() {
        let beta = &mut d.targets[r * 7..(r + 1) * 7];
        for b in beta.iter_mut() {
            *b += rng.random_range(-0.05..=0.05);
        }
        d.inputs[r] = preselect::arm::end_point(links, beta);
    }
    d
}

#[test]
fn the_end_point_term_lowers_the_end_point_error() {
    let links = vec![25.0; 7];
    let data = uneven_seven_link(600, &links, 3);
    let held_out = preselect::nn::data::synthetic(200, &links, 77);
    let miss = |net: &Mlp| preselect::nn::end_point_rms(net, &held_out, &links);
    // Measured end-point rms at w = 0 -> w = 10, training rows and held out, and the angles'
    // mse (rad²): lm 0.571 -> 0.064, 0.592 -> 0.063, 8.3e-4 -> 9.0e-4; br 0.369 -> 0.056,
    // 0.295 -> 0.055, 8.4e-4 -> 8.7e-4; scg (first order, slow on the stiff end-point
    // residuals) 2.82 -> 1.57, 2.53 -> 1.44, 9.6e-4 -> 4.8e-3.
    for (method, factor, angles_within) in [
        (Method::Lm, 4.0, Some(1.5)),
        (Method::Br, 4.0, Some(1.5)),
        (Method::Scg, 1.5, None),
    ] {
        let train_with = |weight: f64, records: &mut Vec<usize>| {
            let mut net = new_network(&data, 12, 1).unwrap();
            let opts = TrainOptions {
                position: Some(PositionTerm {
                    path: Vec::new(),
                    weight,
                    links: links.clone(),
                    epochs: 100,
                    clearance: None,
                }),
                ..options(method, 150)
            };
            let r = train(&mut net, &data, &opts, &mut |r| records.push(r.epoch)).unwrap();
            (net, r)
        };
        let (angles, a) = train_with(0.0, &mut vec![]);
        let mut epochs = vec![];
        let (both, b) = train_with(10.0, &mut epochs);
        assert_eq!(b.position_weight, 10.0);
        assert_eq!(
            epochs,
            (0..=b.epochs).collect::<Vec<_>>(),
            "one record per epoch"
        );
        assert!(b.epochs > a.epochs, "{method}: a second stage ran");
        let (ra, rb) = (a.end_point_rms.unwrap(), b.end_point_rms.unwrap());
        assert!(rb < ra / factor, "{method}: training rows {ra} -> {rb}");
        let (ha, hb) = (miss(&angles), miss(&both));
        assert!(hb < ha / factor, "{method}: held out {ha} -> {hb}");
        if let Some(k) = angles_within {
            assert!(
                b.performance < k * a.performance,
                "{method}: the angles still fit: {} -> {}",
                a.performance,
                b.performance
            );
        }
    }
}

/// An end-point stage that leaves the rows' family (its links are not the data's arm, so
/// reaching the targets takes other poses) is undone: the network is the angles-alone one,
/// bit for bit, and the report and the network file say why.
#[test]
fn the_safeguard_keeps_the_first_stage_when_the_end_point_stage_diverges() {
    let links = vec![25.0; 7];
    let data = uneven_seven_link(400, &links, 5);
    for method in [Method::Lm, Method::Br] {
        let train_with = |position: PositionTerm| {
            let mut net = new_network(&data, 10, 3).unwrap();
            let opts = TrainOptions {
                position: Some(position),
                ..options(method, 60)
            };
            let r = train(&mut net, &data, &opts, &mut |_| {}).unwrap();
            let bits: Vec<u64> = net.params().iter().map(|v| v.to_bits()).collect();
            (net, bits, r)
        };
        let (_, first, _) = train_with(PositionTerm {
            path: Vec::new(),
            weight: 0.0,
            links: links.clone(),
            epochs: 60,
            clearance: None,
        });
        // Links of 14 in all for targets 60 to 175 away: the stage stretches every pose.
        let (net, bits, r) = train_with(PositionTerm {
            path: Vec::new(),
            weight: 50.0,
            links: vec![2.0; 7],
            epochs: 60,
            clearance: None,
        });
        let v = r.end_point_stage.clone().expect("a verdict");
        assert!(!v.kept, "{method}: {v:?}");
        assert!(
            v.after.angle_mse > 10.0 * v.before.angle_mse,
            "{method}: the stage did leave the family: {v:?}"
        );
        assert!(v.reason.as_deref().unwrap().contains("mse"), "{v:?}");
        assert_eq!(
            bits, first,
            "{method}: the first stage's network, bit for bit"
        );
        assert_eq!(r.performance, v.before.angle_mse, "{method}");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("net.json");
        json::save(
            &file,
            &net,
            json::TrainingInfo::from_report(method, 1, 3, &r),
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["training"]["end_point_stage"]["kept"], false, "{text}");
        // With the data's own links the stage is kept.
        let (_, _, r) = train_with(PositionTerm {
            path: Vec::new(),
            weight: 10.0,
            links: links.clone(),
            epochs: 60,
            clearance: None,
        });
        let v = r.end_point_stage.expect("a verdict");
        assert!(v.kept, "{method}: {v:?}");
        assert!(v.after.end_point_rms < v.before.end_point_rms);
    }
}

/// Rows whose angles carry noise: a network big enough to fit the noise gets better on
/// its training rows and worse on the validation rows after some epoch. The training must
/// stop 6 failures after that epoch (Matlab's max_fail) and hand back the network of that
/// epoch: its validation error is the lowest the records show, and the epoch's own.
#[test]
fn validation_stops_and_keeps_the_best_network() {
    use rand::{RngExt, SeedableRng};
    let mut data = two_link_data();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(4);
    for t in data.targets.iter_mut() {
        *t += rng.random_range(-0.4..=0.4);
    }
    let mut net = new_network(&data, 30, 3).unwrap();
    let opts = TrainOptions {
        method: Method::Lm,
        epochs: 1000,
        validation: true,
        seed: 9,
        position: None,
    };
    let mut records = Vec::new();
    let report = train(&mut net, &data, &opts, &mut |r| records.push(*r)).unwrap();
    assert_eq!(report.training_rows, 158, "70 % of 225");
    assert_eq!(
        report.stop,
        preselect::nn::StopReason::Validation,
        "{report:?}"
    );
    let best = report.best_epoch.expect("a best epoch");
    assert!(best < report.epochs && report.epochs < 1000, "{report:?}");
    let val: Vec<f64> = records.iter().map(|r| r.validation.unwrap()).collect();
    assert_eq!(
        records.len(),
        report.epochs + 1,
        "one record per epoch from 0"
    );
    let lowest = val.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(
        val[best], lowest,
        "the best epoch has the lowest validation error"
    );
    // The last 6 records are failures: each worse than the best.
    assert!(val[report.epochs - 5..].iter().all(|&v| v > lowest));
    assert!(val[best + 1..].iter().filter(|&&v| v > lowest).count() >= 6);
    // The network handed back is the best epoch's, not the last one's.
    assert_eq!(report.validation_performance, Some(lowest));
    assert!(val[report.epochs] > lowest);
    let opts = TrainOptions {
        method: Method::Br,
        ..opts
    };
    assert!(
        train(&mut net, &data, &opts, &mut |_| {}).is_err(),
        "br takes no validation set"
    );
}

#[test]
fn saved_network_loads_back_bit_for_bit() {
    let data = preselect::nn::data::synthetic(300, &[25.0; 7], 5);
    let mut net = new_network(&data, 19, 7).unwrap();
    train(&mut net, &data, &options(Method::Br, 5), &mut |_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("net.json");
    let info = json::TrainingInfo {
        seed: 7,
        epochs: 5,
        final_performance: 0.1,
        gamma: Some(100.0),
        stop_reason: "maximum epoch reached".into(),
        seconds: 0.5,
        rows: 300,
        ..training_info("br")
    };
    json::save(&path, &net, info.clone()).unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        ["net.json"],
        "only the network file, no temporary left"
    );
    let (loaded, loaded_info) = json::load(&path).unwrap();
    assert_eq!(loaded_info, info);
    let bits = |m: &Mlp| m.params().iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    assert_eq!(bits(&loaded), bits(&net));
    assert_eq!(loaded.input_scaling, net.input_scaling);
    assert_eq!(loaded.output_scaling, net.output_scaling);
    for p in data.inputs.iter().step_by(7) {
        let (a, b) = (net.predict(*p), loaded.predict(*p));
        assert_eq!(
            a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn network_file_has_exactly_the_documented_fields() {
    let data = two_link_data();
    let net = new_network(&data, 3, 1).unwrap();
    let info = json::TrainingInfo {
        run: 2,
        stop_reason: "x".into(),
        rows: 225,
        ..training_info("lm")
    };
    let v = serde_json::to_value(NetworkFile::new(&net, info)).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    let mut expected = vec![
        "inputs",
        "hidden",
        "outputs",
        "w1",
        "b1",
        "w2",
        "b2",
        "input_scaling",
        "output_scaling",
        "training",
    ];
    let mut sorted = keys.clone();
    sorted.sort();
    expected.sort();
    assert_eq!(sorted, expected);
    assert_eq!(v["inputs"], 2);
    assert_eq!(v["hidden"], 3);
    assert_eq!(v["outputs"], 2);
    assert_eq!(v["w1"].as_array().unwrap().len(), 3);
    assert_eq!(v["w1"][0].as_array().unwrap().len(), 2);
    assert_eq!(v["w2"].as_array().unwrap().len(), 2);
    assert_eq!(v["w2"][0].as_array().unwrap().len(), 3);
    assert_eq!(v["input_scaling"]["min"].as_array().unwrap().len(), 2);
    assert_eq!(v["output_scaling"]["max"].as_array().unwrap().len(), 2);
    for key in [
        "method",
        "run",
        "seed",
        "epochs",
        "final_performance",
        "position_weight",
        "gamma",
        "stop_reason",
        "seconds",
    ] {
        assert!(v["training"].get(key).is_some(), "training.{key}");
    }

    // The documented formula, applied by hand to the JSON, gives what predict gives.
    let (x, y) = (20.0, 17.0);
    let scale = |s: &serde_json::Value, c: usize, v: f64| {
        let (lo, hi) = (s["min"][c].as_f64().unwrap(), s["max"][c].as_f64().unwrap());
        2.0 * (v - lo) / (hi - lo) - 1.0
    };
    let u = [
        scale(&v["input_scaling"], 0, x),
        scale(&v["input_scaling"], 1, y),
    ];
    let f = |a: &serde_json::Value| a.as_f64().unwrap();
    let hidden: Vec<f64> = (0..3)
        .map(|j| (f(&v["w1"][j][0]) * u[0] + f(&v["w1"][j][1]) * u[1] + f(&v["b1"][j])).tanh())
        .collect();
    let out = net.predict([x, y]);
    for k in 0..2 {
        let s = (0..3).map(|j| f(&v["w2"][k][j]) * hidden[j]).sum::<f64>() + f(&v["b2"][k]);
        let (lo, hi) = (
            f(&v["output_scaling"]["min"][k]),
            f(&v["output_scaling"]["max"][k]),
        );
        let y = (s + 1.0) * (hi - lo) / 2.0 + lo;
        assert!((y - out[k]).abs() < 1e-12, "output {k}: {y} vs {}", out[k]);
    }
}

#[test]
fn malformed_network_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = two_link_data();
    let net = new_network(&data, 3, 1).unwrap();
    let path = dir.path().join("n.json");
    let info = json::TrainingInfo {
        stop_reason: "x".into(),
        ..training_info("lm")
    };
    json::save(&path, &net, info).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["b1"] = serde_json::json!([1.0]);
    std::fs::write(&path, v.to_string()).unwrap();
    let err = json::load(&path).unwrap_err().to_string();
    assert!(err.contains("b1 must have 3 numbers"), "{err}");
    std::fs::write(&path, "{}").unwrap();
    assert!(json::load(&path).is_err());
}

#[test]
fn files_without_a_position_weight_read_as_weight_zero() {
    let dir = tempfile::tempdir().unwrap();
    let net = new_network(&two_link_data(), 3, 1).unwrap();
    let path = dir.path().join("n.json");
    let info = json::TrainingInfo {
        position_weight: 2.5,
        clearance_weight: 10.0,
        clearance_margin: Some(1.0),
        end_point_rms: Some(0.1),
        stop_reason: "x".into(),
        ..training_info("br")
    };
    json::save(&path, &net, info.clone()).unwrap();
    assert_eq!(json::load(&path).unwrap().1, info);
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let training = v["training"].as_object_mut().unwrap();
    assert!(training.remove("position_weight").is_some());
    assert!(training.remove("end_point_rms").is_some());
    assert!(training.remove("clearance_weight").is_some());
    assert!(training.remove("clearance_margin").is_some());
    std::fs::write(&path, v.to_string()).unwrap();
    let (loaded, old) = json::load(&path).unwrap();
    assert_eq!(loaded, net);
    assert_eq!((old.position_weight, old.end_point_rms), (0.0, None));
    assert_eq!((old.clearance_weight, old.clearance_margin), (0.0, None));
}

fn parse(text: &str) -> Result<Dataset, DataError> {
    Dataset::parse(text.as_bytes(), "bad.csv")
}

#[test]
fn bad_datasets_get_clear_errors() {
    const HEAD: &str = "tile_col,tile_row,x,y,beta_1,beta_2,fitness\n";
    let missing = format!("{HEAD}0,0,1,2,0.1,0.2\n");
    match parse(&missing) {
        Err(DataError::Columns {
            line: 2,
            found: 6,
            expected: 7,
            ..
        }) => {}
        other => panic!("missing column: {other:?}"),
    }
    let extra = format!("{HEAD}0,0,1,2,0.1,0.2,0,9\n");
    assert!(matches!(
        parse(&extra),
        Err(DataError::Columns { found: 8, .. })
    ));
    let header = "tile_col,tile_row,x,y,theta_1,beta_2,fitness\n0,0,1,2,0.1,0.2,0\n";
    let e = parse(header).unwrap_err();
    assert!(matches!(e, DataError::Header { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("column 5 is `theta_1`, expected `beta_1`"),
        "{e}"
    );
    let no_fitness = "tile_col,tile_row,x,y,beta_1,beta_2\n0,0,1,2,0.1,0.2\n";
    assert!(matches!(parse(no_fitness), Err(DataError::Header { .. })));
    let nan = format!("{HEAD}0,0,1,2,0.1,0.2,0\n1,0,1,2,NaN,0.2,0\n");
    let e = parse(&nan).unwrap_err();
    assert_eq!(
        e,
        DataError::Value {
            file: "bad.csv".into(),
            line: 3,
            column: "beta_1".into(),
            value: "NaN".into()
        }
    );
    assert!(
        e.to_string()
            .contains("bad.csv: line 3, column beta_1: `NaN`"),
        "{e}"
    );
    let inf = format!("{HEAD}0,0,inf,2,0.1,0.2,0\n");
    assert!(matches!(parse(&inf), Err(DataError::Value { .. })));

    let few = parse(&format!("{HEAD}0,0,1,2,0.1,0.2,0\n0,1,3,4,0.5,0.6,0\n")).unwrap();
    let e = few.check_capacity(19).unwrap_err();
    assert!(
        matches!(
            e,
            DataError::TooFewRows {
                rows: 2,
                params: 97,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn constant_column_cannot_be_scaled() {
    let text = "tile_col,tile_row,x,y,beta_1,fitness\n0,0,1,2,0.5,0\n0,0,2,3,0.5,0\n";
    let e = new_network(&parse(text).unwrap(), 2, 1).unwrap_err();
    assert!(
        matches!(e, DataError::Constant { ref column, .. } if column == "beta_1"),
        "{e}"
    );
}

#[test]
fn path_errors_match_forward_kinematics() {
    let data = preselect::nn::data::synthetic(400, &[25.0; 7], 1);
    let net = new_network(&data, 19, 1).unwrap();
    let scenario = Scenario::resolve("free").unwrap();
    let rows = eval::path_errors(&net, &scenario).unwrap();
    assert_eq!(rows.len(), scenario.path.len());
    for r in &rows {
        let reached = preselect::arm::end_point(&scenario.arm.links, &r.beta);
        assert_eq!(r.reached, reached);
        assert_eq!(r.ex, reached[0] - r.target[0]);
        let rel = 100.0 * ((r.ex / 90.0).powi(2) + (r.ey / 80.0).powi(2)).sqrt();
        assert!((r.rel_error_pct - rel).abs() < 1e-12);
    }
    let two = new_network(&two_link_data(), 3, 1).unwrap();
    let e = eval::path_errors(&two, &scenario).unwrap_err().to_string();
    assert!(e.contains("2 outputs") && e.contains("7 links"), "{e}");
}

/// The `free` scenario with its path moved onto points the synthetic data covers.
fn synthetic_scenario(data: &Dataset) -> Scenario {
    let mut s = Scenario::resolve("free").unwrap();
    s.name = "synthetic".into();
    s.path = data.inputs.iter().step_by(97).take(8).copied().collect();
    s
}

#[test]
fn rows_near_path_use_chebyshev_distance_in_tiles() {
    let data = preselect::nn::data::synthetic(600, &[25.0; 7], 2);
    let scenario = synthetic_scenario(&data);
    let grid = preselect::scenario::Grid::new(&scenario);
    let path_tiles: Vec<(usize, usize)> = scenario
        .path
        .iter()
        .map(|p| grid.col_row(grid.tile_of(p[0], p[1]).unwrap()))
        .collect();
    for k in [0, 1, 2] {
        let rows = rows_near_path(&data, &scenario, k).unwrap();
        for r in 0..data.rows() {
            let [c, row] = data.tiles[r];
            let near = path_tiles
                .iter()
                .any(|&(pc, pr)| c.abs_diff(pc) <= k && row.abs_diff(pr) <= k);
            assert_eq!(rows.contains(&r), near, "k {k}, row {r}");
        }
    }
}

#[test]
fn fine_tuning_near_the_path_lowers_the_path_error() {
    let data = preselect::nn::data::synthetic(1200, &[25.0; 7], 4);
    let scenario = synthetic_scenario(&data);
    let mut net = new_network(&data, 19, 2).unwrap();
    train(&mut net, &data, &options(Method::Lm, 4), &mut |_| {}).unwrap();
    let before = eval::summarize(&eval::path_errors(&net, &scenario).unwrap());
    let near = data.subset(&rows_near_path(&data, &scenario, 1).unwrap());
    assert!(near.rows() < data.rows() && near.rows() >= net.n_params());
    train(&mut net, &near, &options(Method::Lm, 20), &mut |_| {}).unwrap();
    let after = eval::summarize(&eval::path_errors(&net, &scenario).unwrap());
    assert!(after.mean_abs < before.mean_abs, "{before:?} -> {after:?}");
}

// ---- the binary ----

fn preselect(args: &[&str]) -> std::process::Output {
    bin().args(args).output().unwrap()
}

fn write_dataset(dir: &Path, data: &Dataset) -> String {
    let mut text = preselect::nn::data::expected_header(data.outputs).join(",") + "\n";
    for r in 0..data.rows() {
        let [c, row] = data.tiles[r];
        let [x, y] = data.inputs[r];
        let beta: Vec<String> = data.target(r).iter().map(|b| b.to_string()).collect();
        text += &format!("{c},{row},{x},{y},{},{}\n", beta.join(","), data.fitness[r]);
    }
    let path = dir.join("dataset.csv");
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn cli_trains_evaluates_and_fine_tunes() {
    let dir = tempfile::tempdir().unwrap();
    let data = preselect::nn::data::synthetic(400, &[25.0; 7], 6);
    let csv = write_dataset(dir.path(), &data);
    let out = dir.path().join("out");
    let out_s = out.to_str().unwrap();
    let o = preselect(&[
        "train", "--data", &csv, "--method", "lm", "--hidden", "19", "--runs", "2", "--seed", "3",
        "--epochs", "15", "--out", out_s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("lm run 1/2") && stderr.contains("lm run 2/2"),
        "{stderr}"
    );

    let history = std::fs::read_to_string(out.join("training.csv")).unwrap();
    let mut lines = history.lines();
    assert_eq!(
        lines.next().unwrap(),
        "method,run,epoch,performance,mu,gamma,gradient_norm,validation_performance"
    );
    assert_eq!(lines.count(), 2 * 16, "epochs 0..=15 of two runs");

    let net1 = out.join("net-lm-1.json");
    let (_, info) = json::load(&net1).unwrap();
    assert_eq!(
        (info.method.as_str(), info.run, info.seed, info.epochs),
        ("lm", 1, 3, 15)
    );
    assert_eq!(json::load(&out.join("net-lm-2.json")).unwrap().1.seed, 4);

    // Evaluation on a scenario file with a path inside the data.
    let scenario = synthetic_scenario(&data);
    let toml = dir.path().join("synthetic.toml");
    std::fs::write(&toml, scenario.to_toml()).unwrap();
    let toml_s = toml.to_str().unwrap();
    let eval_dir = dir.path().join("eval");
    let o = preselect(&[
        "eval",
        "--net",
        net1.to_str().unwrap(),
        "--scenario",
        toml_s,
        "--out",
        eval_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("rel %") && table.contains("max") && table.contains("mean"),
        "{table}"
    );
    let csv_text = std::fs::read_to_string(eval_dir.join("eval.csv")).unwrap();
    let header = csv_text.lines().next().unwrap();
    assert_eq!(
        header,
        "target_x,target_y,reached_x,reached_y,ex,ey,abs_error,rel_error_pct,\
         beta_1,beta_2,beta_3,beta_4,beta_5,beta_6,beta_7"
    );
    assert_eq!(csv_text.lines().count(), 1 + scenario.path.len());

    // Fine-tuning writes a new network next to the old ones.
    let o = preselect(&[
        "train",
        "--data",
        &csv,
        "--method",
        "lm",
        "--finetune",
        net1.to_str().unwrap(),
        "--near-path",
        "2",
        "--epochs",
        "5",
        "--scenario",
        toml_s,
        "--out",
        out_s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("path of `synthetic`"));
    let (_, tuned) = json::load(&out.join("net-lm-1-finetune.json")).unwrap();
    assert_eq!(tuned.near_path, Some(2));
    assert_eq!(
        (tuned.seed, tuned.run),
        (3, 1),
        "the source network's seed and run"
    );
    assert!(tuned.rows < data.rows());
    assert!(out.join("training-finetune.csv").exists());
}

#[test]
fn cli_trains_with_the_end_point_term_on_the_links_of_a_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let data = preselect::nn::data::synthetic(300, &[25.0; 7], 6);
    let csv = write_dataset(dir.path(), &data);
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "train", "--data", &csv, "--method", "br", "--hidden", "6", "--runs", "1", "--epochs",
            "10", "--out",
        ];
        args.push(out.to_str().unwrap());
        args.extend(extra);
        preselect(&args)
    };
    let o = run(&["--position-weight", "3"]);
    let err = assert_refused(&o, &[]);
    assert!(
        err.contains("--position-weight 3: needs the arm's link lengths")
            && err.contains("give the scenario the dataset was generated for"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for bad in ["-1", "NaN"] {
        let o = run(&["--scenario", "free", "--position-weight", bad]);
        assert_refused(&o, &[&format!("--position-weight {bad}: must be")]);
    }

    let o = run(&[
        "--scenario",
        "free",
        "--position-weight",
        "3",
        "--position-epochs",
        "5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("end point rms"));
    let (_, info) = json::load(&out.join("net-br-1.json")).unwrap();
    assert_eq!(info.position_weight, 3.0);
    assert!(info.end_point_rms.unwrap() > 0.0);
    assert!(
        info.epochs > 10 && info.epochs <= 15,
        "{} epochs",
        info.epochs
    );
    let history = std::fs::read_to_string(out.join("training.csv")).unwrap();
    assert_eq!(
        history.lines().count(),
        1 + info.epochs + 1,
        "one line per epoch"
    );

    // A scenario for another arm.
    let six = dir.path().join("six.toml");
    let text = Scenario::resolve("free").unwrap().to_toml().replace(
        "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
        "links = [30.0, 30.0, 30.0, 30.0, 30.0, 30.0]",
    );
    std::fs::write(&six, text).unwrap();
    let o = run(&[
        "--scenario",
        six.to_str().unwrap(),
        "--position-weight",
        "1",
    ]);
    let err = assert_refused(&o, &[]);
    assert!(
        err.contains("6 links") && err.contains("7 angle columns"),
        "{err}"
    );
}

#[test]
fn cli_bad_input_exits_with_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "tile_col,tile_row,x,y,beta_1,fitness\n0,0,1,NaN,0,0\n",
    )
    .unwrap();
    let out = dir.path().join("o");
    let o = preselect(&[
        "train",
        "--data",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = assert_refused(&o, &[]);
    assert!(stderr.contains("line 2, column y: `NaN`"), "{stderr}");

    let data = preselect::nn::data::synthetic(50, &[25.0; 7], 1);
    let csv = write_dataset(dir.path(), &data);
    let o = preselect(&["train", "--data", &csv, "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["fewer than the 197 parameters"]);

    let o = preselect(&["train", "--data", &csv, "--method", "br", "--validation"]);
    assert_refused(&o, &["--validation: does not apply to br"]);

    // A 2-output network on a 7-link scenario.
    let two = dir.path().join("two.csv");
    std::fs::write(&two, two_link_csv()).unwrap();
    let o = preselect(&[
        "train",
        "--data",
        two.to_str().unwrap(),
        "--hidden",
        "3",
        "--runs",
        "1",
        "--epochs",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "--quiet");
    let net = out.join("net-br-1.json");
    let o = preselect(&[
        "eval",
        "--net",
        net.to_str().unwrap(),
        "--scenario",
        "obstacle",
    ]);
    assert_refused(&o, &["7 links"]);
    let o = preselect(&["eval", "--net", "missing.json", "--scenario", "obstacle"]);
    assert_refused(&o, &["missing.json"]);
}

/// Poses of a 7-link arm with every angle moved by up to ±`noise` rad: neighbouring rows
/// that pass an obstacle on either side, whose mean pose may cut it.
fn noisy_seven_link(rows: usize, links: &[f64], noise: f64) -> Dataset {
    use rand::{RngExt, SeedableRng};
    let mut d = preselect::nn::data::synthetic(rows, links, 5);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(105);
    for r in 0..d.rows() {
        let beta = &mut d.targets[r * 7..(r + 1) * 7];
        for b in beta.iter_mut() {
            *b += rng.random_range(-noise..=noise);
        }
        d.inputs[r] = preselect::arm::end_point(links, beta);
    }
    d
}

/// The rows of `data` whose poses keep `margin` from `rect` (counter-clockwise).
fn clear_of(data: &Dataset, links: &[f64], rect: &[[f64; 2]], margin: f64) -> Dataset {
    let n = links.len();
    let keep: Vec<usize> = (0..data.rows())
        .filter(|&r| {
            let p = preselect::arm::forward(links, &data.targets[r * n..(r + 1) * n]);
            (1..=n).all(|i| link_clearance(rect, p[i - 1], p[i]).0 >= margin)
        })
        .collect();
    data.subset(&keep)
}

/// Σ (margin - clearance)² over the rows' network poses and links short of `margin`: what
/// the clearance term minimizes, in length units.
fn shortfall(net: &Mlp, data: &Dataset, links: &[f64], rect: &[[f64; 2]], margin: f64) -> f64 {
    let term = ClearanceTerm {
        weight: 1.0,
        margin,
        obstacles: vec![rect.to_vec()],
        above: Vec::new(),
        limits: Vec::new(),
    };
    let mut hinges = Vec::new();
    for (s, &x) in data.inputs.iter().enumerate() {
        term.hinges(links, 1.0, s, x, &net.predict(x), &mut hinges);
    }
    hinges.iter().map(|h| h.r * h.r).sum()
}

/// End points (rows or path points) where the network's pose has a link through `rect`.
fn crossing_at(net: &Mlp, points: &[[f64; 2]], links: &[f64], rect: &[[f64; 2]]) -> usize {
    points
        .iter()
        .filter(|&&x| {
            let p = preselect::arm::forward(links, &net.predict(x));
            (1..=links.len()).any(|i| link_clearance(rect, p[i - 1], p[i]).0 < 0.0)
        })
        .count()
}

/// The end-point term of the rectangle tests: weight 10 for 100 epochs, the clearance term
/// (`weight`, margin 1) round `rect` (F4 over it if `above`), and `path` as its path points.
fn rect_term(
    links: &[f64],
    rect: &[[f64; 2]],
    weight: f64,
    above: bool,
    path: Vec<[f64; 2]>,
) -> PositionTerm {
    PositionTerm {
        path,
        weight: 10.0,
        links: links.to_vec(),
        epochs: 100,
        clearance: Some(ClearanceTerm {
            weight,
            margin: 1.0,
            obstacles: vec![rect.to_vec()],
            above: if above {
                vec![preselect::geometry::AboveBox::of(rect)]
            } else {
                Vec::new()
            },
            limits: Vec::new(),
        }),
    }
}

/// Rows that all clear a rectangle, and a fit of them that cuts it at many rows: the
/// clearance term cuts the shortfall and those rows by stated factors and keeps the fit of
/// the angles. Measured (654 rows): crossing rows lm 33 -> 11, br 27 -> 15; shortfall
/// Σ (1 - clearance)² 1040 -> 56 and 979 -> 147; angle mse 0.027 -> 0.037 and 0.026 -> 0.035.
#[test]
fn the_clearance_term_keeps_the_networks_poses_clear() {
    let links = vec![25.0; 7];
    let rect = vec![[0.0, 30.0], [20.0, 30.0], [20.0, 50.0], [0.0, 50.0]];
    let data = clear_of(&noisy_seven_link(1500, &links, 0.3), &links, &rect, 0.5);
    for method in [Method::Lm, Method::Br] {
        let train_with = |weight: f64| {
            let mut net = new_network(&data, 12, 1).unwrap();
            let opts = TrainOptions {
                position: Some(rect_term(&links, &rect, weight, true, Vec::new())),
                ..options(method, 150)
            };
            let r = train(&mut net, &data, &opts, &mut |_| {}).unwrap();
            let short = shortfall(&net, &data, &links, &rect, 1.0);
            (crossing_at(&net, &data.inputs, &links, &rect), short, r)
        };
        let (without, sa, a) = train_with(0.0);
        let (with, sb, b) = train_with(10.0);
        assert_eq!((a.clearance, b.clearance), (None, Some((10.0, 1.0))));
        assert!(
            without >= 20,
            "{method}: the fit cuts the rectangle at {without} rows"
        );
        assert!(sb < sa / 4.0, "{method}: shortfall {sa} -> {sb}");
        assert!(
            3 * with < 2 * without,
            "{method}: crossing rows {without} -> {with}"
        );
        assert!(
            b.performance < 1.6 * a.performance,
            "{method}: the angles still fit: {} -> {}",
            a.performance,
            b.performance
        );
    }
}

#[test]
fn cli_trains_with_the_clearance_term_on_the_obstacles_of_a_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let data = preselect::nn::data::synthetic(300, &[25.0; 7], 6);
    let csv = write_dataset(dir.path(), &data);
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "train",
            "--data",
            &csv,
            "--method",
            "lm",
            "--hidden",
            "6",
            "--runs",
            "1",
            "--epochs",
            "10",
            "--position-epochs",
            "5",
            "--out",
        ];
        args.push(out.to_str().unwrap());
        args.extend(extra);
        preselect(&args)
    };
    let refused = |extra: &[&str], says: &[&str]| {
        assert_refused(&run(extra), says);
    };
    refused(
        &["--clearance-weight", "5"],
        &[
            "--clearance-weight 5: needs the scenario's obstacles",
            "give the scenario",
        ],
    );
    refused(
        &["--scenario", "obstacle", "--clearance-weight", "5"],
        &["--clearance-weight 5: needs an end-point weight > 0"],
    );
    for bad in ["-1", "NaN"] {
        refused(
            &[
                "--scenario",
                "obstacle",
                "--position-weight",
                "3",
                "--clearance-weight",
                bad,
            ],
            &[&format!("--clearance-weight {bad}: must be")],
        );
    }
    refused(
        &[
            "--scenario",
            "obstacle",
            "--position-weight",
            "3",
            "--clearance-weight",
            "5",
            "--clearance-margin",
            "0",
        ],
        &["--clearance-margin 0: must be a finite length > 0"],
    );
    let o = run(&[
        "--scenario",
        "obstacle",
        "--position-weight",
        "3",
        "--clearance-weight",
        "5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, info) = json::load(&out.join("net-lm-1.json")).unwrap();
    // The default margin: 0.04 of the mean link of 25.
    assert_eq!(
        (info.clearance_weight, info.clearance_margin),
        (5.0, Some(1.0))
    );

    let o = preselect(&["run", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    let default = preselect::experiment::DEFAULT_CLEARANCE_WEIGHT;
    assert!(
        help.contains("--clearance-weight <W>")
            && help.contains(&format!("Default: {default} with the end-point term")),
        "{help}"
    );
}

/// Rows up to each joint's limit, and a fit that overshoots the limits at many of them: the
/// limit hinges of the clearance term bring the overshoot back (measured below) and keep
/// the fit of the angles. Held to the limits, an overshooting pose misses its row's end
/// point: on the built-ins this was the whole of the path error above 2 %.
#[test]
fn the_limit_hinges_keep_the_networks_angles_inside_the_limits() {
    let links = vec![25.0; 7];
    let data = noisy_seven_link(1500, &links, 0.3);
    let n = links.len();
    // Each joint's limit is the largest |angle| its rows hold: rows reach the limits.
    let limits: Vec<f64> = (0..n)
        .map(|k| {
            (0..data.rows())
                .map(|r| data.targets[r * n + k].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let over = |net: &Mlp| -> (usize, f64) {
        let mut count = 0;
        let mut worst = 0.0f64;
        for &x in &data.inputs {
            let beta = net.predict(x);
            let o = beta
                .iter()
                .zip(&limits)
                .map(|(b, l)| b.abs() - l)
                .fold(f64::NEG_INFINITY, f64::max);
            count += usize::from(o > 0.0);
            worst = worst.max(o);
        }
        (count, worst)
    };
    // Measured: lm 19 -> 10 rows, worst 0.226 -> 0.075 rad; br 2 -> 0, 0.022 -> 0; the
    // angle mse unchanged to 4 digits.
    let mut overshooting = 0;
    for method in [Method::Lm, Method::Br] {
        let train_with = |limited: bool| {
            let mut net = new_network(&data, 12, 1).unwrap();
            let opts = TrainOptions {
                position: Some(PositionTerm {
                    path: Vec::new(),
                    weight: 10.0,
                    links: links.clone(),
                    epochs: 100,
                    clearance: Some(ClearanceTerm {
                        weight: 10.0,
                        margin: 1.0,
                        obstacles: Vec::new(),
                        above: Vec::new(),
                        limits: if limited { limits.clone() } else { Vec::new() },
                    }),
                }),
                ..options(method, 150)
            };
            let r = train(&mut net, &data, &opts, &mut |_| {}).unwrap();
            (over(&net), r.performance)
        };
        let ((without, worst_without), a) = train_with(false);
        let ((with, worst_with), b) = train_with(true);
        eprintln!(
            "{method}: rows over a limit {without} -> {with}, worst {worst_without:.3} -> {worst_with:.3} rad, mse {a:.4} -> {b:.4}"
        );
        overshooting += without;
        assert!(3 * with < 2 * without, "{method}: {without} -> {with} rows");
        assert!(
            worst_with < 0.5 * worst_without,
            "{method}: worst overshoot"
        );
        assert!(b < 1.5 * a, "{method}: the angles still fit: {a} -> {b}");
    }
    assert!(
        overshooting >= 10,
        "the fits overshoot at {overshooting} rows"
    );
}

/// Path points join the end-point stage (issue 20): the end-point and clearance residuals at
/// points along a path beside and over a rectangle, no angle target there. Checked every 0.1
/// units, mostly between the 0.5-unit training points: the largest miss on the path and the
/// poses through the rectangle both fall by stated factors, and the rows' angles still fit.
/// Measured: miss lm 28.2 -> 1.7, br 12.5 -> 0.69 units; poses through it 252 -> 28 and
/// 154 -> 23 of 432; angle mse 0.0274 -> 0.0317 and 0.0265 -> 0.0266.
#[test]
fn path_points_keep_the_network_on_its_path() {
    let links = vec![25.0; 7];
    let rect = vec![[0.0, 30.0], [20.0, 30.0], [20.0, 50.0], [0.0, 50.0]];
    let data = clear_of(&noisy_seven_link(1500, &links, 0.3), &links, &rect, 0.5);
    let path = vec![[25.0, 20.0], [25.0, 45.0], [10.0, 55.0]];
    let check = preselect::check::dense_path(&path, 0.1);
    for method in [Method::Lm, Method::Br] {
        let train_with = |step: Option<f64>| {
            let mut net = new_network(&data, 12, 1).unwrap();
            let points = step.map_or_else(Vec::new, |s| preselect::check::dense_path(&path, s));
            let opts = TrainOptions {
                position: Some(rect_term(&links, &rect, 10.0, false, points)),
                ..options(method, 150)
            };
            let r = train(&mut net, &data, &opts, &mut |_| {}).unwrap();
            let miss = check
                .iter()
                .map(|&x| {
                    let e = preselect::arm::end_point(&links, &net.predict(x));
                    (e[0] - x[0]).hypot(e[1] - x[1])
                })
                .fold(0.0, f64::max);
            let crossing = crossing_at(&net, &check, &links, &rect);
            (miss, crossing, r.performance)
        };
        let (miss_a, cross_a, mse_a) = train_with(None);
        let (miss_b, cross_b, mse_b) = train_with(Some(0.5));
        eprintln!(
            "{method}: path miss {miss_a:.3} -> {miss_b:.3}, crossing {cross_a} -> {cross_b} of {}, mse {mse_a:.4} -> {mse_b:.4}",
            check.len()
        );
        assert!(
            cross_a >= 100,
            "{method}: the fit cuts the rectangle at {cross_a} points"
        );
        assert!(
            miss_b < miss_a / 4.0,
            "{method}: path miss {miss_a} -> {miss_b}"
        );
        assert!(
            4 * cross_b < cross_a,
            "{method}: crossing {cross_a} -> {cross_b}"
        );
        assert!(mse_b < 1.3 * mse_a, "{method}: mse {mse_a} -> {mse_b}");
    }
}
