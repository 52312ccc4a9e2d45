//! The chosen network on the path: its poses every [`DENSE_STEP`] units checked against
//! every rule, and the exact readjustment at the path points.

use super::{DENSE_STEP, TrainedNet};
use crate::check::{Checker, Rule, dense_path};
use crate::eval::PathError;
use crate::generate::Generated;
use crate::nn::{Method, Mlp};
use crate::path::NEAR_PATH;
use crate::readjust::{self, Readjusted};
use crate::scenario::Scenario;

pub struct DenseCheck {
    pub points: Vec<[f64; 2]>,
    pub reached: Vec<[f64; 2]>,
    /// (position on the path, broken rule)
    pub violations: Vec<([f64; 2], Rule)>,
    pub poses_with_violations: usize,
    pub max_abs_error: f64,
    /// The network's poses at the dataset's rows (their end points): how many, and how many
    /// break a rule. The rows are feasible; their fit, away from the path too, need not be.
    pub rows_checked: usize,
    pub rows_with_violations: usize,
    /// Poses with a violation within two tiles of a path step whose rows cut an obstacle
    /// between them ([`Generated::obstructed`]): where the data, not the fit, fails.
    pub at_obstructed: usize,
}

/// Sets `d.at_obstructed`: the poses with a violation whose tile is within
/// [`NEAR_PATH`] (Chebyshev distance in columns and rows) of either tile of an obstructed
/// step: as far as the pass near the path looks, since a network blends that far.
pub(super) fn attribute(d: &mut DenseCheck, g: &Generated) {
    let steps: Vec<[(usize, usize); 2]> = g
        .obstructed()
        .map(|(_, a, b)| [g.grid.col_row(a), g.grid.col_row(b)])
        .collect();
    let near = |p: [f64; 2]| {
        g.grid.tile_of(p[0], p[1]).is_some_and(|t| {
            let (c, r) = g.grid.col_row(t);
            steps
                .iter()
                .flatten()
                .any(|&(sc, sr)| c.abs_diff(sc).max(r.abs_diff(sr)) <= NEAR_PATH)
        })
    };
    let mut at: Vec<[f64; 2]> = d.violations.iter().map(|v| v.0).collect();
    at.dedup();
    d.at_obstructed = at.into_iter().filter(|&p| near(p)).count();
}

/// Of the best networks of each method, the one whose dense path has the fewest poses that
/// break a rule, then the lowest path error: a pose through an obstacle is worse than a miss
/// the readjustment closes. Returns its index, its dense check, and each candidate's count
/// of dense poses that break a rule (for the report).
pub(super) fn choose(
    s: &Scenario,
    nets: &[TrainedNet],
    best: &[(Method, usize)],
    rows: &[[f64; 2]],
) -> (usize, DenseCheck, Vec<(usize, usize)>) {
    let checked: Vec<(usize, DenseCheck)> = best
        .iter()
        .map(|&(_, i)| (i, dense(s, &nets[i].net, rows)))
        .collect();
    let counts = checked
        .iter()
        .map(|(i, d)| (*i, d.poses_with_violations))
        .collect();
    let (chosen, dense) = checked
        .into_iter()
        .min_by(|(a, da), (b, db)| {
            da.poses_with_violations
                .cmp(&db.poses_with_violations)
                .then(
                    nets[*a]
                        .summary
                        .max_rel_pct
                        .total_cmp(&nets[*b].summary.max_rel_pct),
                )
        })
        .expect("a best network");
    (chosen, dense, counts)
}

fn dense(s: &Scenario, net: &Mlp, rows: &[[f64; 2]]) -> DenseCheck {
    let checker = Checker::new(s);
    let points = dense_path(&s.path, DENSE_STEP);
    let limits = s.limits_rad();
    let mut reached = Vec::with_capacity(points.len());
    let mut violations = Vec::new();
    let mut poses_with_violations = 0;
    let mut max_abs_error = 0.0f64;
    for &p in &points {
        let beta = net.pose(p, &limits);
        let e = crate::arm::end_point(&s.arm.links, &beta);
        max_abs_error = max_abs_error.max(((e[0] - p[0]).powi(2) + (e[1] - p[1]).powi(2)).sqrt());
        reached.push(e);
        let v = checker.violations(&beta);
        if !v.is_empty() {
            poses_with_violations += 1;
        }
        violations.extend(v.into_iter().map(|r| (p, r)));
    }
    let limits = s.limits_rad();
    let rows_with_violations = rows
        .iter()
        .filter(|&&p| !checker.violations(&net.pose(p, &limits)).is_empty())
        .count();
    DenseCheck {
        points,
        reached,
        violations,
        poses_with_violations,
        max_abs_error,
        rows_checked: rows.len(),
        rows_with_violations,
        at_obstructed: 0,
    }
}

pub(super) fn readjust_path(s: &Scenario, net: &TrainedNet) -> Vec<(PathError, Readjusted)> {
    let checker = Checker::new(s);
    let limits = s.limits_rad();
    net.path
        .iter()
        .map(|p| {
            (
                p.clone(),
                readjust::readjust(&s.arm.links, &limits, &checker, &p.beta, p.target),
            )
        })
        .collect()
}
