//! The numerical IK the solver is judged against: bounded damped least squares from the
//! zero pose ("cold"), and the same with random restarts until a pose is exact and
//! feasible, the recipe of classical IK libraries. The same damped least-squares kernel as
//! the solver's own ([`super::push`]), without the push, so that only the strategy differs.

use super::push::{Reached, Readjuster};
use super::{Solver, random_pose};

/// Steps of one damped least-squares solve (as `readjust.rs`).
const BUDGET: usize = 500;
/// Random restarts after the cold start, at most.
pub const RESTARTS: usize = 20;

/// Outcome of a baseline on one target.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineResult {
    pub success: bool,
    /// Solves run (1 cold, plus the restarts used).
    pub solves: usize,
    pub pose: Vec<f64>,
}

fn readjuster(solver: &Solver) -> Readjuster<'_> {
    Readjuster {
        penalty: &solver.penalty,
        checker: &solver.checker,
    }
}

/// From the zero pose.
pub fn cold(solver: &Solver, target: [f64; 2]) -> BaselineResult {
    let n = solver.scenario.n_links();
    let r = readjuster(solver).reach(&vec![0.0; n], target, BUDGET, false);
    result(r, 1)
}

/// Cold, then up to `restarts` random starts (drawn as the solver draws its own, under
/// `seed`), stopping at the first exact feasible pose.
pub fn restarts(solver: &Solver, target: [f64; 2], restarts: usize, seed: u64) -> BaselineResult {
    let first = cold(solver, target);
    if first.success {
        return first;
    }
    for k in 0..restarts {
        // Keys apart from the solver's own restarts (k + 1000).
        let start = random_pose(&solver.limits, seed, target, 1000 + k as u64);
        let r = readjuster(solver).reach(&start, target, BUDGET, false);
        if r.feasible {
            return result(r, k + 2);
        }
    }
    BaselineResult {
        success: false,
        solves: restarts + 1,
        pose: first.pose,
    }
}

fn result(r: Reached, solves: usize) -> BaselineResult {
    BaselineResult {
        success: r.feasible,
        solves,
        pose: r.beta,
    }
}
