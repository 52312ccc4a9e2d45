//! The network checked against its references: tanh, the point-wise evaluation and the
//! dense Jacobian.

use super::*;

/// A 2-4-3 network with scalings that are not the identity, on 9 rows.
pub fn small() -> (Mlp, Vec<[f64; 2]>, Vec<f64>) {
    let si = Scaling {
        min: vec![-3.0, 1.0],
        max: vec![5.0, 4.0],
    };
    let so = Scaling {
        min: vec![-1.0, 0.0, -2.0],
        max: vec![2.0, 0.5, 3.0],
    };
    let net = Mlp::nguyen_widrow(4, si, so, 7);
    let inputs: Vec<[f64; 2]> = (0..9)
        .map(|i| [-3.0 + i as f64, 1.0 + 0.3 * ((i * 5) % 9) as f64])
        .collect();
    let targets = (0..27)
        .map(|i| ((i * 7) % 11) as f64 / 11.0 - 0.3)
        .collect();
    (net, inputs, targets)
}

fn dense(net: &Mlp, inputs: &[[f64; 2]]) -> DMatrix<f64> {
    let n = net.outputs();
    let mut j = DMatrix::zeros(inputs.len() * n, net.n_params());
    for (s, &p) in inputs.iter().enumerate() {
        j.rows_mut(s * n, n).copy_from(&net.jacobian(p));
    }
    j
}

#[test]
fn tansig_is_tanh_to_a_few_ulp() {
    let mut worst = 0.0f64;
    let mut x = -25.0;
    while x < 25.0 {
        let (t, e) = (tansig(x), f64::tanh(x));
        worst = worst.max((t - e).abs() / (e.abs() * f64::EPSILON).max(f64::MIN_POSITIVE));
        x += 1.234_567e-4;
    }
    for x in [0.0, -0.0, 1e-300, -1e-20, 1e-9, 30.0, -700.0, 1e300] {
        let (t, e) = (tansig(x), f64::tanh(x));
        assert!(
            (t - e).abs() <= 4.0 * f64::EPSILON * e.abs(),
            "{x}: {t} vs {e}"
        );
        assert_eq!(t.is_sign_negative(), e.is_sign_negative(), "{x}");
    }
    assert!(worst <= 4.0, "worst error {worst} ulp");
}

#[test]
fn params_round_trip() {
    let (mut net, ..) = small();
    let p = net.params();
    let before = net.clone();
    net.set_params(&p);
    assert_eq!(net, before);
    assert_eq!(p.len(), 3 * 4 + 3 * 5);
}

#[test]
fn nguyen_widrow_hidden_rows_have_the_stated_norm() {
    let (net, ..) = small();
    for j in 0..4 {
        let norm = net.w1.row(j).norm();
        assert!((norm - 1.4 * 2.0).abs() < 1e-12, "row {j}: {norm}");
    }
}

#[test]
fn the_pose_is_the_prediction_held_to_the_joint_limits() {
    let (net, inputs, _) = small();
    let mut held = 0;
    for &p in &inputs {
        let (raw, limits) = (net.predict(p), [0.05, 1.0, 0.2]);
        let pose = net.pose(p, &limits);
        for k in 0..3 {
            if raw[k].abs() <= limits[k] {
                assert_eq!(pose[k], raw[k]);
            } else {
                assert_eq!(pose[k], limits[k].copysign(raw[k]));
                held += 1;
            }
        }
    }
    assert!(held > 0, "some output beyond a limit");
}

#[test]
fn batch_forward_matches_predict() {
    let (net, inputs, targets) = small();
    let batch = Batch::new(&net, &inputs, &targets);
    let f = net.forward(&batch);
    let mut sse = 0.0;
    for (s, &p) in inputs.iter().enumerate() {
        let y = net.predict(p);
        for k in 0..3 {
            let e = targets[s * 3 + k] - y[k];
            assert!((f.e[(s, k)] - e).abs() < 1e-12);
            sse += e * e;
        }
    }
    assert!((f.sse - sse).abs() < 1e-10 * sse);
}

#[test]
fn structured_products_match_dense_jacobian() {
    let (net, inputs, targets) = small();
    check_structured_products(&net, &inputs, &targets);
}

/// Large enough for the view path of `cross_columns` (every dimension >= 16).
#[test]
fn structured_products_match_dense_jacobian_2_16_7() {
    let data = crate::nn::data::synthetic(40, &[25.0; 7], 3);
    let net = crate::nn::new_network(&data, 16, 5).unwrap();
    check_structured_products(&net, &data.inputs, &data.targets);
}

fn check_structured_products(net: &Mlp, inputs: &[[f64; 2]], targets: &[f64]) {
    let n = net.outputs();
    let batch = Batch::new(net, inputs, targets);
    let f = net.forward(&batch);
    let j = dense(net, inputs);
    let e = DVector::from_fn(inputs.len() * n, |r, _| f.e[(r / n, r % n)]);
    let jj = j.transpose() * &j;
    let je = j.transpose() * &e;
    let s_jj = net.gauss_newton(&batch, &f);
    let s_je = net.gradient_terms(&batch, &f);
    assert!(
        (&s_jj - &jj).amax() <= 1e-12 * jj.amax(),
        "JᵀJ differs by {}",
        (&s_jj - &jj).amax()
    );
    assert!(
        (&s_je - &je).amax() <= 1e-12 * je.amax(),
        "Jᵀe differs by {}",
        (&s_je - &je).amax()
    );
}
