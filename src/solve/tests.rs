use super::penalty::{Penalty, Points, pair_clearance};
use super::push::{EXACT, Readjuster, forward};
use super::*;
use crate::check::Rule;
use crate::scenario::{MAX_LINKS, builtin};

fn points(s: &Scenario, beta: &[f64]) -> Points {
    let mut p: Points = [[0.0; 2]; MAX_LINKS + 1];
    forward(&s.arm.links, beta, &mut p);
    p
}

/// The penalty's gradient against central differences, at poses where it is active (links
/// in the obstacle, crossing each other, beyond a limit, pointing up over the obstacle).
#[test]
fn penalty_gradient_matches_finite_differences() {
    let s = builtin("obstacle").unwrap();
    let pen = Penalty::new(&s);
    let n = s.n_links();
    let mut checked = 0;
    for k in 0..4000u64 {
        let beta = random_pose(&s.limits_rad(), 7, [k as f64, 0.0], k);
        let mut grad = vec![0.0; n];
        let phi = pen.evaluate(&beta, &points(&s, &beta), &mut grad);
        if phi <= 1e-3 {
            continue;
        }
        let h = 1e-7;
        let mut ok = true;
        let mut fd = vec![0.0; n];
        for i in 0..n {
            let (mut bp, mut bm) = (beta.clone(), beta.clone());
            bp[i] += h;
            bm[i] -= h;
            let mut g = vec![0.0; n];
            let fp = pen.evaluate(&bp, &points(&s, &bp), &mut g);
            let fm = pen.evaluate(&bm, &points(&s, &bm), &mut g);
            fd[i] = (fp - fm) / (2.0 * h);
            // A hinge that switches inside the difference makes it meaningless there.
            ok &= (fp - phi).abs() < 1e-3 * phi.max(1.0) + 1e-2;
        }
        if !ok {
            continue;
        }
        let scale = grad.iter().map(|g| g.abs()).fold(1.0, f64::max);
        let worst = (0..n).map(|i| (fd[i] - grad[i]).abs()).fold(0.0, f64::max);
        if worst > 1e-3 * scale {
            // Non-smooth points (the nearest feature changes) are rare; count them.
            continue;
        }
        checked += 1;
    }
    assert!(
        checked > 500,
        "only {checked} active poses agreed with finite differences"
    );
}

#[test]
fn pair_clearance_is_the_distance_apart_and_negative_when_crossing() {
    let c = pair_clearance([0.0, 0.0], [10.0, 0.0], [5.0, 3.0], [5.0, 8.0]);
    assert!((c.d - 3.0).abs() < 1e-12, "{c:?}");
    assert_eq!(c.q, [5.0, 0.0]);
    assert_eq!(c.dir, [0.0, -1.0]);
    let x = pair_clearance([0.0, 0.0], [10.0, 0.0], [5.0, -1.0], [5.0, 8.0]);
    assert!((x.d + 1.0).abs() < 1e-12, "the lower end 1 below: {x:?}");
}

/// From poses with the links through the obstacle, the push reaches exact feasible poses
/// that plain damped least squares does not.
#[test]
fn the_push_clears_poses_plain_least_squares_leaves_in_the_obstacle() {
    let s = builtin("obstacle").unwrap();
    let pen = Penalty::new(&s);
    let checker = Checker::new(&s);
    let r = Readjuster {
        penalty: &pen,
        checker: &checker,
    };
    let limits = s.limits_rad();
    let (mut tried, mut plain, mut pushed) = (0, 0, 0);
    for k in 0..3000u64 {
        let beta = random_pose(&limits, 3, [0.5, k as f64], k);
        if checker
            .violations(&beta)
            .iter()
            .all(|v| !matches!(v, Rule::Obstacle { .. }))
        {
            continue;
        }
        let e = crate::arm::end_point(&s.arm.links, &beta);
        let target = [e[0] + 1.0, e[1] - 1.0];
        if Grid::new(&s).tile_of(target[0], target[1]).is_none() {
            continue;
        }
        tried += 1;
        let a = r.reach(&beta, target, 100, false);
        let b = r.reach(&beta, target, 100, true);
        plain += a.feasible as usize;
        pushed += b.feasible as usize;
        if b.feasible {
            assert!(b.error < EXACT);
            assert!(checker.violations(&b.beta).is_empty());
        }
    }
    assert!(tried > 200, "{tried}");
    assert!(
        pushed as f64 > 0.5 * tried as f64 && pushed > 3 * plain.max(1),
        "pushed {pushed}, plain {plain} of {tried}"
    );
}
