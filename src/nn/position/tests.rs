//! The end-point term's Jacobian, products and training, against dense and finite-difference
//! references.

use super::*;
use crate::nn::GaussNewton;
use nalgebra::DVector;

/// The Jacobian of every residual, angles then end points per row, term by term from
/// [`Mlp::jacobian`] and [`Mlp::end_point_jacobian`], and the residuals themselves.
fn dense(
    net: &Mlp,
    inputs: &[[f64; 2]],
    targets: &[f64],
    term: &PositionTerm,
) -> (DMatrix<f64>, DVector<f64>) {
    let (n, c) = (net.outputs(), term.factor());
    // Labelled rows: n angle and 2 end-point residuals; path points: the 2 end-point ones.
    let all: Vec<[f64; 2]> = inputs.iter().chain(&term.path).copied().collect();
    let size = inputs.len() * (n + 2) + term.path.len() * 2;
    let mut j = DMatrix::zeros(size, net.n_params());
    let mut r = DVector::zeros(size);
    let mut o = 0;
    for (s, &p) in all.iter().enumerate() {
        let beta = net.predict(p);
        if s < inputs.len() {
            j.rows_mut(o, n).copy_from(&net.jacobian(p));
            for k in 0..n {
                r[o + k] = targets[s * n + k] - beta[k];
            }
            o += n;
        }
        j.rows_mut(o, 2)
            .copy_from(&(net.end_point_jacobian(p, &term.links) * c));
        let e = crate::arm::end_point(&term.links, &beta);
        r[o] = c * (p[0] - e[0]);
        r[o + 1] = c * (p[1] - e[1]);
        o += 2;
    }
    let Some(clear) = &term.clearance else {
        return (j, r);
    };
    // The clearance residuals: value r, Jacobian row q G_s (dr/dw = -q G_s).
    let mut hinges = Vec::new();
    for (s, &p) in all.iter().enumerate() {
        clear.hinges(
            &term.links,
            term.length_scale(),
            s,
            p,
            &net.predict(p),
            &mut hinges,
        );
    }
    let rows = j.nrows();
    let (mut j, mut r) = (
        j.resize_vertically(rows + hinges.len(), 0.0),
        r.resize_vertically(rows + hinges.len(), 0.0),
    );
    for (i, h) in hinges.iter().enumerate() {
        let q = nalgebra::RowDVector::from_row_slice(&h.q);
        j.row_mut(rows + i)
            .copy_from(&(q * net.jacobian(all[h.row])));
        r[rows + i] = h.r;
    }
    (j, r)
}

fn check(net: &Mlp, inputs: &[[f64; 2]], targets: &[f64], term: &PositionTerm) {
    let batch = Batch::with_position(net, inputs, targets, term);
    let f = net.forward(&batch);
    let (j, r) = dense(net, inputs, targets, term);
    let hinges = f.end.as_ref().map_or(0, |e| e.hinges.len());
    assert_eq!(batch.residuals() + hinges, r.len());
    assert!(
        (f.sse - r.norm_squared()).abs() <= 1e-12 * f.sse,
        "{} vs {}",
        f.sse,
        r.norm_squared()
    );
    let (jj, jr) = (j.transpose() * &j, j.transpose() * &r);
    // Buffers used before, as in training.
    let mut gn = GaussNewton::new(net, &batch);
    let mut other = net.clone();
    other.set_params(&net.params().map(|w| 0.7 * w + 0.1));
    gn.compute(&other, &batch, &other.forward(&batch));
    gn.compute(net, &batch, &f);
    let s_jr = net.gradient_terms(&batch, &f);
    let djj = (&gn.jj - &jj).amax();
    assert!(
        djj <= 1e-12 * jj.amax(),
        "JᵀJ differs by {djj} of {}",
        jj.amax()
    );
    let djr = (&s_jr - &jr).amax();
    assert!(
        djr <= 1e-12 * jr.amax(),
        "Jᵀr differs by {djr} of {}",
        jr.amax()
    );
}

#[test]
fn end_point_products_match_the_dense_jacobian() {
    let (net, inputs, targets) = crate::nn::mlp::tests::small();
    let term = PositionTerm {
        path: Vec::new(),
        weight: 2.0,
        links: vec![3.0, 2.0, 1.5],
        epochs: 0,
        clearance: None,
    };
    check(&net, &inputs, &targets, &term);
}

/// Large enough for the view path of `add_cross` (every dimension >= 16) and for two
/// whole chunks of rows and a part of one.
#[test]
fn end_point_products_match_the_dense_jacobian_2_16_7() {
    let links = [25.0, 20.0, 25.0, 30.0, 25.0, 20.0, 15.0];
    let data = crate::nn::data::synthetic(2 * CHUNK + 22, &links, 3);
    let net = crate::nn::new_network(&data, 16, 5).unwrap();
    let term = PositionTerm {
        path: Vec::new(),
        weight: 3.0,
        links: links.to_vec(),
        epochs: 0,
        clearance: None,
    };
    check(&net, &data.inputs, &data.targets, &term);
}

/// A 7-link arm's term with clearance residuals round a rectangle the untrained network's
/// poses cross (and its region over it for F4), and `path` as its path points.
fn rect_term(links: &[f64], path: Vec<[f64; 2]>) -> PositionTerm {
    let rect = vec![[-30.0, 40.0], [30.0, 40.0], [30.0, 70.0], [-30.0, 70.0]];
    PositionTerm {
        path,
        weight: 3.0,
        links: links.to_vec(),
        epochs: 0,
        clearance: Some(ClearanceTerm {
            weight: 4.0,
            margin: 2.0,
            above: vec![crate::geometry::AboveBox::of(&rect)],
            obstacles: vec![rect],
            limits: Vec::new(),
        }),
    }
}

/// With clearance residuals active at some rows (a rectangle the untrained network's
/// poses cross, and its region over it for F4) the products still match.
#[test]
fn clearance_products_match_the_dense_jacobian() {
    let links = [25.0, 20.0, 25.0, 30.0, 25.0, 20.0, 15.0];
    let data = crate::nn::data::synthetic(2 * CHUNK + 22, &links, 3);
    let net = crate::nn::new_network(&data, 16, 5).unwrap();
    let term = rect_term(&links, Vec::new());
    let batch = Batch::with_position(&net, &data.inputs, &data.targets, &term);
    let active = net.forward(&batch).end.expect("end points").hinges.len();
    assert!(
        active > 10 && active < 7 * data.rows(),
        "{active} active residuals"
    );
    check(&net, &data.inputs, &data.targets, &term);
}

/// Path points (end-point and clearance residuals, no angle residuals) after the rows: the
/// products still match a Jacobian built row by row, and the angle part counts the rows only.
#[test]
fn path_point_products_match_the_dense_jacobian() {
    let links = [25.0, 20.0, 25.0, 30.0, 25.0, 20.0, 15.0];
    let data = crate::nn::data::synthetic(CHUNK + 9, &links, 3);
    let net = crate::nn::new_network(&data, 16, 5).unwrap();
    let path = crate::check::dense_path(&[[-60.0, 30.0], [0.0, 90.0], [60.0, 30.0]], 0.7);
    let term = rect_term(&links, path.clone());
    let batch = Batch::with_position(&net, &data.inputs, &data.targets, &term);
    assert_eq!(batch.rows(), data.rows() + path.len());
    assert_eq!(batch.angle_residuals(), data.rows() * links.len());
    let f = net.forward(&batch);
    let hinges = &f.end.as_ref().expect("end points").hinges;
    let at_path = hinges.iter().filter(|h| h.row >= data.rows()).count();
    assert!(at_path > 5, "{at_path} clearance residuals at path points");
    // The angles' sum of squares is the rows' alone.
    let rows_only = Batch::new(&net, &data.inputs, &data.targets);
    let plain = net.forward(&rows_only).sse;
    assert!((f.angle_sse() - plain).abs() <= 1e-12 * plain);
    check(&net, &data.inputs, &data.targets, &term);
}
