//! Evaluation of a network on a scenario's path (SPEC 9, paper table I): the net's angles
//! through f64 forward kinematics, compared with each required point.

use crate::arm::end_point;
use crate::nn::{Mlp, NnError};
use crate::scenario::Scenario;
use std::io::Write;

/// The trained range of the paper that the relative error divides by: with it the formula
/// reproduces table I (target (-10, 80), reached (-9.115, 81.660): 2.30 %).
pub const TRAINED_RANGE: [f64; 2] = [90.0, 80.0];

#[derive(Clone, Debug, PartialEq)]
pub struct PathError {
    pub target: [f64; 2],
    pub reached: [f64; 2],
    /// reached - target.
    pub ex: f64,
    pub ey: f64,
    pub abs_error: f64,
    /// 100 sqrt((ex / 90)² + (ey / 80)²).
    pub rel_error_pct: f64,
    /// The network's angles, radians.
    pub beta: Vec<f64>,
}

impl PathError {
    pub fn new(target: [f64; 2], reached: [f64; 2], beta: Vec<f64>) -> Self {
        let (ex, ey) = (reached[0] - target[0], reached[1] - target[1]);
        Self {
            target,
            reached,
            ex,
            ey,
            abs_error: ex.hypot(ey),
            rel_error_pct: 100.0 * (ex / TRAINED_RANGE[0]).hypot(ey / TRAINED_RANGE[1]),
            beta,
        }
    }
}

/// One row per path point of `scenario`.
pub fn path_errors(net: &Mlp, scenario: &Scenario) -> Result<Vec<PathError>, NnError> {
    if net.outputs() != scenario.n_links() {
        return Err(NnError::OutputsMismatch {
            net: net.outputs(),
            links: scenario.n_links(),
            scenario: scenario.name.clone(),
        });
    }
    let limits = scenario.limits_rad();
    scenario
        .path
        .iter()
        .map(|&target| {
            let beta = net.pose(target, &limits);
            let reached = end_point(&scenario.arm.links, &beta);
            if !(reached[0].is_finite() && reached[1].is_finite()) {
                return Err(NnError::NonFiniteOutput { target, reached });
            }
            Ok(PathError::new(target, reached, beta))
        })
        .collect()
}

/// Largest and mean absolute and relative error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub max_abs: f64,
    pub mean_abs: f64,
    pub max_rel_pct: f64,
    pub mean_rel_pct: f64,
}

pub fn summarize(rows: &[PathError]) -> Summary {
    let n = rows.len().max(1) as f64;
    let fold = |f: fn(&PathError) -> f64| {
        (
            rows.iter().map(f).fold(0.0, f64::max),
            rows.iter().map(f).sum::<f64>() / n,
        )
    };
    let (max_abs, mean_abs) = fold(|r| r.abs_error);
    let (max_rel_pct, mean_rel_pct) = fold(|r| r.rel_error_pct);
    Summary {
        max_abs,
        mean_abs,
        max_rel_pct,
        mean_rel_pct,
    }
}

/// The SPEC 9 table with a max and a mean line.
pub fn write_table(out: &mut dyn Write, rows: &[PathError]) -> std::io::Result<()> {
    writeln!(
        out,
        "{:>9} {:>9}  {:>9} {:>9}  {:>8} {:>8} {:>8} {:>7}",
        "target x", "target y", "reached x", "reached y", "ex", "ey", "|e|", "rel %"
    )?;
    for r in rows {
        writeln!(
            out,
            "{:>9.3} {:>9.3}  {:>9.3} {:>9.3}  {:>8.3} {:>8.3} {:>8.3} {:>7.2}",
            r.target[0],
            r.target[1],
            r.reached[0],
            r.reached[1],
            r.ex,
            r.ey,
            r.abs_error,
            r.rel_error_pct
        )?;
    }
    let n = rows.len().max(1) as f64;
    let max = |f: fn(&PathError) -> f64| rows.iter().map(f).fold(0.0, f64::max);
    let mean = |f: fn(&PathError) -> f64| rows.iter().map(f).sum::<f64>() / n;
    let s = summarize(rows);
    writeln!(
        out,
        "{:>41}  {:>8.3} {:>8.3} {:>8.3} {:>7.2}",
        "max (of |ex|, |ey|)",
        max(|r| r.ex.abs()),
        max(|r| r.ey.abs()),
        s.max_abs,
        s.max_rel_pct
    )?;
    writeln!(
        out,
        "{:>41}  {:>8.3} {:>8.3} {:>8.3} {:>7.2}",
        "mean",
        mean(|r| r.ex.abs()),
        mean(|r| r.ey.abs()),
        s.mean_abs,
        s.mean_rel_pct
    )
}

/// `eval.csv`: target_x,target_y,reached_x,reached_y,ex,ey,abs_error,rel_error_pct,beta_1..n.
pub fn csv_bytes(rows: &[PathError]) -> Vec<u8> {
    let n = rows.first().map_or(0, |r| r.beta.len());
    let mut w = csv::Writer::from_writer(vec![]);
    let mut header: Vec<String> = [
        "target_x",
        "target_y",
        "reached_x",
        "reached_y",
        "ex",
        "ey",
        "abs_error",
        "rel_error_pct",
    ]
    .map(String::from)
    .to_vec();
    header.extend((1..=n).map(|i| format!("beta_{i}")));
    w.write_record(&header).expect("writing to memory");
    for r in rows {
        let fixed = [
            r.target[0],
            r.target[1],
            r.reached[0],
            r.reached[1],
            r.ex,
            r.ey,
            r.abs_error,
            r.rel_error_pct,
        ];
        let record: Vec<String> = fixed.iter().chain(&r.beta).map(|v| v.to_string()).collect();
        w.write_record(&record).expect("writing to memory");
    }
    w.into_inner().expect("writing to memory")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_network_without_a_finite_pose_fails_naming_the_point() {
        let s = crate::scenario::builtin("obstacle").expect("built-in");
        let scaling = |n: usize| crate::nn::Scaling {
            min: vec![-1.0; n],
            max: vec![1.0; n],
        };
        let mut net = Mlp::nguyen_widrow(3, scaling(2), scaling(7), 1);
        assert!(path_errors(&net, &s).is_ok());
        net.w2[(2, 0)] = f64::NAN;
        match path_errors(&net, &s) {
            Err(NnError::NonFiniteOutput { target, .. }) => assert_eq!(target, s.path[0]),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn relative_error_reproduces_table_one() {
        let e = PathError::new([-10.0, 80.0], [-9.115, 81.660], vec![]);
        assert!(
            (e.rel_error_pct - 2.30).abs() < 0.005,
            "{}",
            e.rel_error_pct
        );
        assert!((e.ex - 0.885).abs() < 1e-9 && (e.ey - 1.66).abs() < 1e-9);
    }
}
