//! Forward kinematics against poses computed by hand.

use preselect::arm::{end_point, forward, forward_f32};
use std::f64::consts::FRAC_PI_2;

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

#[test]
fn straight_arm_reaches_175_along_x() {
    assert!(close(end_point(&[25.0; 7], &[0.0; 7]), [175.0, 0.0], 1e-12));
}

#[test]
fn first_joint_turns_the_whole_arm() {
    let mut b = [0.0; 7];
    b[0] = FRAC_PI_2;
    assert!(close(end_point(&[25.0; 7], &b), [0.0, 175.0], 1e-12));
}

#[test]
fn angles_are_relative_to_the_previous_link() {
    // +90 then -90: up one link, then along +x for the rest: (150, 25).
    let mut b = [0.0; 7];
    b[0] = FRAC_PI_2;
    b[1] = -FRAC_PI_2;
    let p = forward(&[25.0; 7], &b);
    assert!(close(p[1], [0.0, 25.0], 1e-12));
    assert!(close(p[2], [25.0, 25.0], 1e-12));
    assert!(close(p[7], [150.0, 25.0], 1e-12));
    // Three quarter turns of 90 degrees close a square of side 10.
    let p = forward(&[10.0; 4], &[0.0, FRAC_PI_2, FRAC_PI_2, FRAC_PI_2]);
    assert!(close(p[4], [0.0, 0.0], 1e-12), "{:?}", p[4]);
    assert!(close(p[2], [10.0, 10.0], 1e-12));
}

#[test]
fn equilateral_pose() {
    // Turning 120 degrees twice with unit links walks an equilateral triangle back home.
    let t = 120f64.to_radians();
    let p = forward(&[1.0, 1.0, 1.0], &[0.0, t, t]);
    assert!(close(p[1], [1.0, 0.0], 1e-12));
    assert!(close(p[2], [0.5, 3f64.sqrt() / 2.0], 1e-12));
    assert!(close(p[3], [0.0, 0.0], 1e-12));
}

#[test]
fn f32_sampler_kinematics_agrees_with_f64() {
    let links = [25.0f32; 7];
    let links64 = [25.0f64; 7];
    let mut worst = 0.0f64;
    for k in 0..2000 {
        let beta: [f32; 7] =
            std::array::from_fn(|i| (((k * 7 + i) as f32 * 0.618_034).fract() * 2.0 - 1.0) * 2.094);
        let (mut px, mut py) = ([0.0f32; 7], [0.0f32; 7]);
        forward_f32(&links, &beta, &mut px, &mut py);
        let b64: Vec<f64> = beta.iter().map(|&b| b as f64).collect();
        let p = forward(&links64, &b64);
        for i in 0..7 {
            worst = worst
                .max((px[i] as f64 - p[i + 1][0]).abs())
                .max((py[i] as f64 - p[i + 1][1]).abs());
        }
    }
    // f32 over a reach of 175: a few ulps of 175 (1.5e-5 each).
    assert!(worst < 1e-4, "worst {worst}");
}
