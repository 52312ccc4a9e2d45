//! The exact final readjustment (SPEC section 9, paper 5.2): the network's pose lands within
//! a few units of the target; a small change of the last two angles (two-link inverse
//! kinematics from p_{n-2}) reaches it exactly. Where that fails (target out of the two
//! links' reach, a joint limit, or a large change because the links are nearly straight),
//! damped least squares over all joints, seeded by the network's pose, reaches it with the
//! smallest steps.

use crate::arm;
use crate::check::{Checker, Rule};
use std::f64::consts::PI;

/// Largest change of either angle accepted from the two-link solution.
const MAX_TWO_LINK_CHANGE_DEG: f64 = 30.0;
/// Damping of the least-squares steps, in length units.
const DLS_LAMBDA: f64 = 1.0;
const TOLERANCE: f64 = 1e-9;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    TwoLink,
    DampedLeastSquares,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::TwoLink => "two-link",
            Method::DampedLeastSquares => "damped least squares",
        })
    }
}

#[derive(Clone, Debug)]
pub struct Readjusted {
    pub method: Method,
    pub beta: Vec<f64>,
    /// Largest change of any angle, degrees.
    pub max_change_deg: f64,
    /// Distance from the reached point to the target after the correction.
    pub error: f64,
    /// What the corrected pose violates (empty: feasible).
    pub violations: Vec<Rule>,
}

fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI { w + 2.0 * PI } else { w }
}

/// Distance between two points (the end-point error of a pose).
pub(crate) fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The two-link correction of joints n-1 and n, the solution nearer the current angles.
pub fn two_link(links: &[f64], limits: &[f64], beta: &[f64], target: [f64; 2]) -> Option<Vec<f64>> {
    let n = beta.len();
    let p = arm::forward(links, beta);
    let base = p[n - 2];
    let alpha: f64 = beta[..n - 2].iter().sum();
    let (a1, a2) = (links[n - 2], links[n - 1]);
    let (dx, dy) = (target[0] - base[0], target[1] - base[1]);
    let r2 = dx * dx + dy * dy;
    let c2 = (r2 - a1 * a1 - a2 * a2) / (2.0 * a1 * a2);
    if !(-1.0..=1.0).contains(&c2) {
        return None;
    }
    let mut best: Option<(f64, Vec<f64>)> = None;
    for sign in [1.0, -1.0] {
        let b2 = sign * c2.acos();
        let phi = dy.atan2(dx) - (a2 * b2.sin()).atan2(a1 + a2 * b2.cos());
        let b1 = wrap(phi - alpha);
        if b1.abs() > limits[n - 2] || b2.abs() > limits[n - 1] {
            continue;
        }
        let change = wrap(b1 - beta[n - 2])
            .abs()
            .max(wrap(b2 - beta[n - 1]).abs());
        if best.as_ref().is_none_or(|(c, _)| change < *c) {
            let mut out = beta.to_vec();
            out[n - 2] = b1;
            out[n - 1] = b2;
            best = Some((change, out));
        }
    }
    best.filter(|(c, _)| c.to_degrees() <= MAX_TWO_LINK_CHANGE_DEG)
        .map(|(_, b)| b)
}

/// Damped least squares on all joints from `beta`, clamped to the joint limits.
fn damped_least_squares(links: &[f64], limits: &[f64], beta: &[f64], target: [f64; 2]) -> Vec<f64> {
    let lo: Vec<f64> = limits.iter().map(|l| -l).collect();
    arm::reach_within(links, &lo, limits, beta, target, DLS_LAMBDA, TOLERANCE, 500)
}

/// Largest change of any angle between two poses, degrees.
pub fn max_change_deg(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        .to_degrees()
}

/// Of the two-link pose and the damped least-squares pose, the feasible one that reaches the
/// target with the smaller largest change (near-straight last links make two-link turn far
/// for a small miss); if neither is both, the two-link pose where it exists; feasibility
/// re-checked.
pub fn readjust(
    links: &[f64],
    limits: &[f64],
    checker: &Checker,
    beta: &[f64],
    target: [f64; 2],
) -> Readjusted {
    let two = two_link(links, limits, beta, target);
    let d = damped_least_squares(links, limits, beta, target);
    let dls_ok = distance(arm::end_point(links, &d), target) < TOLERANCE
        && checker.violations(&d).is_empty();
    let two_ok = two
        .as_ref()
        .is_some_and(|b| checker.violations(b).is_empty());
    let (method, b) = match two {
        Some(t) if !dls_ok || (two_ok && max_change_deg(&t, beta) <= max_change_deg(&d, beta)) => {
            (Method::TwoLink, t)
        }
        _ => (Method::DampedLeastSquares, d),
    };
    let max_change_deg = max_change_deg(&b, beta);
    let error = distance(arm::end_point(links, &b), target);
    let violations = checker.violations(&b);
    Readjusted {
        method,
        beta: b,
        max_change_deg,
        error,
        violations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::builtin;

    fn setup() -> (Vec<f64>, Vec<f64>, Checker) {
        let s = builtin("obstacle").unwrap();
        (s.arm.links.clone(), s.limits_rad(), Checker::new(&s))
    }

    #[test]
    fn two_link_reaches_a_nearby_target_exactly() {
        let (links, limits, c) = setup();
        let beta = [1.2, 0.3, -0.4, 0.2, 0.5, -0.6, 0.8];
        let e = arm::end_point(&links, &beta);
        let target = [e[0] + 1.5, e[1] - 1.0];
        let r = readjust(&links, &limits, &c, &beta, target);
        assert_eq!(r.method, Method::TwoLink);
        assert!(r.error < 1e-9, "{}", r.error);
        assert_eq!(&r.beta[..5], &beta[..5], "only the last two joints move");
        assert!(r.max_change_deg > 0.0 && r.max_change_deg < 10.0);
    }

    #[test]
    fn straight_last_links_fall_back_to_least_squares() {
        let (links, limits, c) = setup();
        // The last two links straight: a target further out along them is beyond their reach.
        let beta = [1.2, 0.3, -0.4, 0.2, 0.5, 0.0, 0.0];
        let p = arm::forward(&links, &beta);
        let (e, q) = (p[7], p[6]);
        let dir = [(e[0] - q[0]) / 25.0, (e[1] - q[1]) / 25.0];
        let target = [e[0] + 2.0 * dir[0], e[1] + 2.0 * dir[1]];
        assert!(two_link(&links, &limits, &beta, target).is_none());
        let r = readjust(&links, &limits, &c, &beta, target);
        assert_eq!(r.method, Method::DampedLeastSquares);
        assert!(r.error < 1e-5, "{}", r.error);
        assert!(r.max_change_deg < 15.0, "kept close: {}", r.max_change_deg);
    }

    /// Over many start poses and nearby targets: the two-link pose is kept only when least
    /// squares reaches no feasible pose, or when it is feasible itself and changes no angle
    /// more; least squares is chosen only when its pose is feasible and reaches.
    #[test]
    fn a_feasible_result_is_preferred() {
        let (links, limits, c) = setup();
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut replaced, mut kept) = (0, 0);
        for _ in 0..20000 {
            let beta: Vec<f64> = limits.iter().map(|l| (2.0 * next() - 1.0) * l).collect();
            if !c.violations(&beta).is_empty() {
                continue;
            }
            let e = arm::end_point(&links, &beta);
            let target = [e[0] + 10.0 * next() - 5.0, e[1] + 10.0 * next() - 5.0];
            let r = readjust(&links, &limits, &c, &beta, target);
            let two = two_link(&links, &limits, &beta, target);
            let dls = damped_least_squares(&links, &limits, &beta, target);
            let dls_ok = distance(arm::end_point(&links, &dls), target) < TOLERANCE
                && c.violations(&dls).is_empty();
            let change = |b: &[f64]| max_change_deg(b, &beta);
            match (&two, r.method) {
                (Some(t), Method::TwoLink) => {
                    assert_eq!(&r.beta, t);
                    assert!(
                        !dls_ok || (r.violations.is_empty() && change(t) <= change(&dls)),
                        "two-link kept over a feasible, smaller least-squares change"
                    );
                    kept += 1;
                }
                (Some(t), Method::DampedLeastSquares) => {
                    assert!(dls_ok && r.violations.is_empty());
                    assert!(!c.violations(t).is_empty() || change(&dls) < change(t));
                    replaced += 1;
                }
                (None, m) => assert_eq!(m, Method::DampedLeastSquares),
            }
        }
        assert!(kept > 100, "two-link kept {kept} times");
        assert!(
            replaced > 0,
            "an infeasible two-link pose was never replaced ({kept} kept)"
        );
    }
}
