//! What the solver answers: a target's [`Solution`], its [`Status`] and the [`Step`] that
//! gave it, and the search that keeps the best pose found while the steps run.

use super::Solver;
use super::push::{EXACT, Reached};
use crate::check::Rule;
use crate::readjust::distance;

/// What became of one target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Reached exactly, no rule broken.
    Exact,
    /// Reached exactly, but every exact pose found breaks a rule (listed).
    ExactButInfeasible,
    /// Beyond the arm's reach (or inside the radius its links cannot fold into).
    Unreachable,
    /// In no tile that holds training rows: the network was not trained there, and no pose
    /// is sought.
    OutsideCoveredArea,
    /// In reach and covered, but no step reached it exactly within its budget.
    NoFeasiblePoseFound,
}

impl Status {
    pub const ALL: [Status; 5] = [
        Status::Exact,
        Status::ExactButInfeasible,
        Status::Unreachable,
        Status::OutsideCoveredArea,
        Status::NoFeasiblePoseFound,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Status::Exact => "exact",
            Status::ExactButInfeasible => "exact-but-infeasible",
            Status::Unreachable => "unreachable",
            Status::OutsideCoveredArea => "outside-covered-area",
            Status::NoFeasiblePoseFound => "no-feasible-pose-found",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The step of the strategy that gave a solution's pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Step {
    /// The network's pose readjusted (two-link, else damped least squares), as `eval` does.
    Network,
    /// The feasibility-aware readjustment from the network's pose.
    FeasibleReadjust,
    /// A kept row of the target's tile or a neighbour, readjusted.
    TileRows,
    /// A random restart, readjusted.
    Restart,
    /// Along a path: the previous point's exact pose, readjusted.
    WarmStart,
}

impl Step {
    pub fn as_str(self) -> &'static str {
        match self {
            Step::Network => "network",
            Step::FeasibleReadjust => "feasible-readjust",
            Step::TileRows => "tile-rows",
            Step::Restart => "restart",
            Step::WarmStart => "warm-start",
        }
    }
}

impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One target's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub target: [f64; 2],
    /// The network's angles held to the joint limits (radians).
    pub network: Vec<f64>,
    /// The exact pose (or, failing that, the best found: the network's where none was
    /// sought).
    pub pose: Vec<f64>,
    /// Distance from `pose`'s end point to the target.
    pub error: f64,
    /// Rules `pose` breaks; empty on success.
    pub violations: Vec<Rule>,
    pub status: Status,
    /// The step that gave `pose`; None where no step ran or none reached.
    pub method: Option<Step>,
    /// Readjustment steps spent over every step tried.
    pub iterations: usize,
}

impl Solution {
    pub fn is_success(&self) -> bool {
        self.status == Status::Exact
    }
}

/// The best pose a target's search has found so far.
pub(super) struct Search<'a> {
    solver: &'a Solver,
    pub(super) target: [f64; 2],
    pub(super) network: Vec<f64>,
    /// (pose, error, violations, step): the feasible one, else the exact one breaking the
    /// fewest rules, else the nearest.
    best: Option<(Vec<f64>, f64, Vec<Rule>, Step)>,
    iterations: usize,
}

impl<'a> Search<'a> {
    pub(super) fn new(solver: &'a Solver, target: [f64; 2], network: Vec<f64>) -> Self {
        Self {
            solver,
            target,
            network,
            best: None,
            iterations: 0,
        }
    }

    /// Keeps `r` if it beats the best so far; true when it is a success.
    pub(super) fn offer(&mut self, r: Reached, step: Step) -> bool {
        self.iterations += r.iterations;
        if r.feasible {
            self.best = Some((r.beta, r.error, Vec::new(), step));
            return true;
        }
        let violations = if r.error < EXACT {
            self.solver.checker.violations(&r.beta)
        } else {
            Vec::new()
        };
        let better = match &self.best {
            None => true,
            Some((_, e, v, _)) => match (r.error < EXACT, *e < EXACT) {
                (true, true) => violations.len() < v.len(),
                (true, false) => true,
                (false, true) => false,
                (false, false) => r.error < *e,
            },
        };
        if better {
            self.best = Some((r.beta, r.error, violations, step));
        }
        false
    }

    /// Whether the best pose so far reaches the target exactly.
    pub(super) fn exact(&self) -> bool {
        self.best.as_ref().is_some_and(|b| b.1 < EXACT)
    }

    /// The answer where no pose is sought: the network's pose as it is.
    pub(super) fn unsought(self, status: Status) -> Solution {
        let links = &self.solver.scenario.arm.links;
        let error = distance(crate::arm::end_point(links, &self.network), self.target);
        Solution {
            target: self.target,
            violations: self.solver.checker.violations(&self.network),
            pose: self.network.clone(),
            network: self.network,
            error,
            status,
            method: None,
            iterations: 0,
        }
    }

    pub(super) fn finish(self) -> Solution {
        let Some((pose, error, violations, step)) = self.best else {
            return self.unsought(Status::NoFeasiblePoseFound);
        };
        let (status, method) = if error >= EXACT {
            (Status::NoFeasiblePoseFound, Some(step))
        } else if violations.is_empty() {
            (Status::Exact, Some(step))
        } else {
            (Status::ExactButInfeasible, Some(step))
        };
        let violations = if error < EXACT {
            violations
        } else {
            self.solver.checker.violations(&pose)
        };
        Solution {
            target: self.target,
            network: self.network,
            pose,
            error,
            violations,
            status,
            method,
            iterations: self.iterations,
        }
    }
}
