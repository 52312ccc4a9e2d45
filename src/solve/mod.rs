//! The trained network as an inverse-kinematics solver (SPEC 9b): for any target in the
//! covered area, a pose that reaches it exactly (f64 forward kinematics within
//! [`EXACT`]) and breaks no rule of [`Checker`]. The network's pose is the first guess;
//! where its readjustment breaks a rule, a readjustment that pushes the arm clear in the
//! end-point task's null space; then the kept rows of the target's tile and its neighbours
//! as seeds; then a bounded number of random restarts. The first success ends the search,
//! and the solution says which step gave it.
//!
//! Every step is a pure function of the target and the options' seed (the restarts draw
//! from a counter-based stream keyed by the target's bits), so a batch gives the same
//! answers in any order and on any number of threads.
//!
//! ```
//! use preselect::nn::{Mlp, Scaling};
//! use preselect::scenario::builtin;
//! use preselect::solve::{SolveOptions, Solver, Status};
//!
//! let scenario = builtin("free").unwrap();
//! // Any network with one output per link serves; a trained one (`Solver::from_run` on a
//! // folder `preselect run` wrote) starts the search at the answer.
//! let scaling = |lo: f64, hi: f64, n| Scaling { min: vec![lo; n], max: vec![hi; n] };
//! let net = Mlp::nguyen_widrow(19, scaling(-90.0, 90.0, 2), scaling(-1.0, 1.0, 7), 1);
//! let solver = Solver::new(net, scenario, None, SolveOptions::default()).unwrap();
//! let answers = solver.solve(&[[0.0, 80.0], [500.0, 0.0]]);
//! assert_eq!(answers[0].status, Status::Exact);
//! assert!(answers[0].error < 1e-9 && answers[0].violations.is_empty());
//! assert_eq!(answers[1].status, Status::Unreachable);
//! ```

mod answer;
pub mod area;
pub mod baseline;
mod path;
pub mod penalty;
pub mod push;
pub mod table;

use answer::Search;
pub use answer::{Solution, Status, Step};
pub use path::{
    CONTINUITY_DEG_PER_UNIT, PathPoint, PathSolution, Seam, SeamReason, dense_count, densify,
};
pub use push::EXACT;

use crate::check::Checker;
use crate::error::Classified;
use crate::nn::{Dataset, Mlp, NnError};
use crate::readjust::{self, distance};
use crate::scenario::{Grid, Scenario};
use penalty::Penalty;
use push::{Reached, Readjuster};
use rayon::prelude::*;
use std::path::Path;

/// Budgets of the strategy's steps.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveOptions {
    /// Keys the random restarts.
    pub seed: u64,
    /// Random restarts at most, after the rows.
    pub restarts: usize,
    /// Kept rows tried as seeds at most.
    pub seeds: usize,
    /// Readjustment steps per start.
    pub budget: usize,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            restarts: 20,
            seeds: 8,
            budget: 100,
        }
    }
}

/// Points a path is walked in at most (its vertices and the points between them). Each
/// holds an answer and a CSV row, some 500 bytes with 7 links: the largest path takes about
/// 5 GB, where `--step 1e-9` on a path 20 long asked for 2e10 points and aborted the
/// process; a controller's path is thousands.
pub const MAX_PATH_POINTS: usize = 10_000_000;

/// Targets one batch holds at most, for the same reason as [`MAX_PATH_POINTS`].
pub const MAX_TARGETS: usize = 10_000_000;

/// Largest magnitude of a target's or a path point's coordinate: the scenario's bound on
/// lengths and coordinates, so no arm reaches further.
pub const MAX_COORDINATE: f64 = crate::scenario::MAX_MAGNITUDE;

#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error(transparent)]
    Nn(#[from] NnError),
    #[error("{dir} is not a run folder: {reason}")]
    NotARunFolder { dir: String, reason: String },
    #[error("{file}: {reason}")]
    Format { file: String, reason: String },
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Option(#[from] crate::error::OptionError),
    /// The path's step does not serve (`rule` says why): each front end names the option
    /// its own way before the rule.
    #[error("the path's step {}: {rule}", crate::error::Num(*step))]
    Step { step: f64, rule: String },
}

/// A trained network, its scenario and the kept rows: ready for many targets.
pub struct Solver {
    pub(crate) scenario: Scenario,
    net: Mlp,
    pub(crate) limits: Vec<f64>,
    pub(crate) checker: Checker,
    pub(crate) penalty: Penalty,
    pub(crate) grid: Grid,
    /// Per tile, the kept rows' angles (empty when the solver has no rows).
    rows: Vec<Vec<Vec<f64>>>,
    /// Per tile: targets in it are solved.
    pub(crate) covered: Vec<bool>,
    /// The obstacles' edges, for a target inside one.
    obstacles: Vec<Vec<crate::geometry::Edge>>,
    options: SolveOptions,
}

/// Along a path, how far a warm start moves towards the network's posture per point
/// (radians per joint, in the end-point task's null space): half a degree, so that the
/// trajectory does not drift from the trained family into the limits, while each step stays
/// well inside the continuity bound.
const WARM_PULL: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Along a path, the fraction of each joint limit a warm start is pulled back inside.
const SOFT_LIMIT: f64 = 0.85;

/// The network `run` chose for its area section (`area.network_file` of summary.json): the name
/// of a `.json` file in the folder itself, nothing that leads elsewhere.
fn chosen_network(summary: &Path) -> Option<String> {
    let text = std::fs::read_to_string(summary).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let name = v.get("area")?.get("network_file")?.as_str()?;
    let plain = Path::new(name).file_name().is_some_and(|f| f == name);
    (plain && name.ends_with(".json")).then(|| name.to_string())
}

/// The networks a run folder may hold, in the order the solver prefers them where summary.json
/// names none.
const RUN_NETWORKS: [&str; 3] = ["best-br.json", "best-lm.json", "best-scg.json"];

impl Solver {
    /// `net` for `scenario`; with `rows` (the dataset it was trained on) the covered area is
    /// the tiles holding rows and they seed step 3, without it every active tile within reach.
    pub fn new(
        net: Mlp,
        scenario: Scenario,
        rows: Option<&Dataset>,
        options: SolveOptions,
    ) -> Result<Self, SolveError> {
        if net.outputs() != scenario.n_links() {
            return Err(NnError::OutputsMismatch {
                net: net.outputs(),
                links: scenario.n_links(),
                scenario: scenario.name.clone(),
            }
            .into());
        }
        let grid = Grid::new(&scenario);
        let mut tile_rows = vec![Vec::new(); grid.len()];
        let covered = match rows {
            Some(d) => {
                if d.outputs != scenario.n_links() {
                    return Err(NnError::DataMismatch {
                        net: net.outputs(),
                        data: d.outputs,
                        file: d.file.clone(),
                    }
                    .into());
                }
                for (r, &[c, row]) in d.tiles.iter().enumerate() {
                    // A row of another grid is refused, as `view` refuses it, not dropped.
                    if c >= grid.cols || row >= grid.rows {
                        return Err(SolveError::Format {
                            file: d.file.clone(),
                            reason: format!(
                                "line {}: tile ({c}, {row}) lies outside the {} x {} grid of scenario `{}`",
                                r + 2,
                                grid.cols,
                                grid.rows,
                                scenario.name
                            ),
                        });
                    }
                    tile_rows[grid.index(c, row)].push(d.target(r).to_vec());
                }
                tile_rows.iter().map(|r| !r.is_empty()).collect()
            }
            None => grid.within_reach(scenario.reach()),
        };
        Ok(Self {
            obstacles: scenario
                .polygons()
                .iter()
                .map(|p| crate::geometry::Edge::polygon(p))
                .collect(),
            limits: scenario.limits_rad(),
            checker: Checker::new(&scenario),
            penalty: Penalty::new(&scenario),
            grid,
            rows: tile_rows,
            covered,
            net,
            scenario,
            options,
        })
    }

    /// From a run folder: the scenario in its `summary.json`, its best network (BR, else
    /// LM, else SCG) and its `dataset.csv`.
    pub fn from_run(dir: &Path, options: SolveOptions) -> Result<Self, SolveError> {
        let not_run = |reason: String| SolveError::NotARunFolder {
            dir: dir.display().to_string(),
            reason,
        };
        if !dir.is_dir() {
            return Err(not_run("no such folder".into()));
        }
        let summary = dir.join("summary.json");
        if !summary.is_file() {
            return Err(not_run(
                "no summary.json (`preselect run` writes one)".into(),
            ));
        }
        let scenario =
            crate::dataset::read_summary_scenario(&summary).map_err(|e| SolveError::Format {
                file: summary.display().to_string(),
                reason: e.to_string(),
            })?;
        let Some(file) = chosen_network(&summary)
            .into_iter()
            .chain(RUN_NETWORKS.iter().map(|f| f.to_string()))
            .map(|f| dir.join(f))
            .find(|f| f.is_file())
        else {
            return Err(not_run(format!(
                "no network ({}; `preselect run` writes them)",
                RUN_NETWORKS.join(", ")
            )));
        };
        let (net, _) = crate::nn::json::load(&file)?;
        let rows = Dataset::read(&dir.join("dataset.csv")).map_err(NnError::from)?;
        Self::new(net, scenario, Some(&rows), options)
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn network(&self) -> &Mlp {
        &self.net
    }

    pub fn checker(&self) -> &Checker {
        &self.checker
    }

    pub fn options(&self) -> &SolveOptions {
        &self.options
    }

    /// Tiles whose targets are solved.
    pub fn covered(&self) -> &[bool] {
        &self.covered
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The network's pose for `target`, held to the limits.
    pub fn network_pose(&self, target: [f64; 2]) -> Vec<f64> {
        self.net.pose(target, &self.limits)
    }

    /// Every target, in parallel; the answers in the targets' order.
    pub fn solve(&self, targets: &[[f64; 2]]) -> Vec<Solution> {
        targets.par_iter().map(|&t| self.solve_one(t)).collect()
    }

    fn readjuster(&self) -> Readjuster<'_> {
        Readjuster {
            penalty: &self.penalty,
            checker: &self.checker,
        }
    }

    /// Beyond the arm's reach, or nearer the base than its links can fold.
    pub fn unreachable(&self, target: [f64; 2]) -> bool {
        let links = &self.scenario.arm.links;
        let reach: f64 = links.iter().sum();
        let longest = links.iter().copied().fold(0.0, f64::max);
        let inner = (2.0 * longest - reach).max(0.0);
        let r = target[0].hypot(target[1]);
        !(target[0].is_finite() && target[1].is_finite()) || r > reach + EXACT || r < inner - EXACT
    }

    /// The target lies in (or on) an obstacle.
    pub fn inside_obstacle(&self, target: [f64; 2]) -> bool {
        let p = [target[0] as f32, target[1] as f32];
        self.obstacles
            .iter()
            .any(|edges| crate::geometry::point_in_convex_polygon(p, edges))
    }

    /// The covered tile holding `target`.
    pub fn covered_tile(&self, target: [f64; 2]) -> Option<usize> {
        self.grid
            .tile_of(target[0], target[1])
            .filter(|&t| self.covered[t])
    }

    /// The strategy for one target (SPEC 9b), stopping at the first success.
    pub fn solve_one(&self, target: [f64; 2]) -> Solution {
        let network = self.network_pose(target);
        let mut search = Search::new(self, target, network);
        if self.unreachable(target) {
            return search.unsought(Status::Unreachable);
        }
        if self.inside_obstacle(target) {
            // No pose can be feasible (the end joint would lie in the obstacle): an exact
            // pose with the rule it breaks, from the network's readjustment or, where that
            // stops short, from random restarts. The network has no rows there to fit: an
            // LM network on obstacle-refined put every joint at its limit inside the
            // rectangle, where plain steps cannot move (1232 of 2000 targets 110 units short).
            self.network_steps(&mut search, false);
            if !search.exact() {
                self.restart_steps(&mut search, false);
            }
            return search.finish();
        }
        let Some(tile) = self.covered_tile(target) else {
            return search.unsought(Status::OutsideCoveredArea);
        };
        if !self.network_steps(&mut search, true) && !self.row_steps(&mut search, tile) {
            self.restart_steps(&mut search, true);
        }
        search.finish()
    }

    /// Steps 1 and 2: two-link from the network's pose, then damped least squares from it,
    /// pushing clear (when `push`) only where the plain steps leave a rule broken.
    fn network_steps(&self, search: &mut Search, push: bool) -> bool {
        let net = search.network.clone();
        if let Some(two) =
            readjust::two_link(&self.scenario.arm.links, &self.limits, &net, search.target)
        {
            let error = distance(
                crate::arm::end_point(&self.scenario.arm.links, &two),
                search.target,
            );
            let feasible = error < EXACT && self.checker.violations(&two).is_empty();
            let r = Reached {
                beta: two,
                error,
                feasible,
                iterations: 1,
                pushed: false,
            };
            if search.offer(r, Step::Network) {
                return true;
            }
        }
        let r = self
            .readjuster()
            .reach(&net, search.target, self.options.budget, push);
        let step = if r.pushed {
            Step::FeasibleReadjust
        } else {
            Step::Network
        };
        search.offer(r, step)
    }

    /// Step 3: the kept rows of the tile and its 8 neighbours, nearest the network's pose
    /// first.
    fn row_steps(&self, search: &mut Search, tile: usize) -> bool {
        let (c, r) = self.grid.col_row(tile);
        let mut seeds: Vec<(f64, &[f64])> = Vec::new();
        for dr in -1i64..=1 {
            for dc in -1i64..=1 {
                let (cc, rr) = (c as i64 + dc, r as i64 + dr);
                if cc < 0 || rr < 0 || cc >= self.grid.cols as i64 || rr >= self.grid.rows as i64 {
                    continue;
                }
                for row in &self.rows[self.grid.index(cc as usize, rr as usize)] {
                    seeds.push((joint_distance2(row, &search.network), row));
                }
            }
        }
        seeds.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, seed) in seeds.into_iter().take(self.options.seeds) {
            let r = self
                .readjuster()
                .reach(seed, search.target, self.options.budget, true);
            if search.offer(r, Step::TileRows) {
                return true;
            }
        }
        false
    }

    /// Step 4: random poses within the limits, each readjusted (with the push where a
    /// feasible pose is sought), until one succeeds, or without the push one is exact.
    fn restart_steps(&self, search: &mut Search, push: bool) -> bool {
        for k in 0..self.options.restarts {
            let start = random_pose(&self.limits, self.options.seed, search.target, k as u64);
            let r = self
                .readjuster()
                .reach(&start, search.target, self.options.budget, push);
            if search.offer(r, Step::Restart) || (!push && search.exact()) {
                return true;
            }
        }
        false
    }

    /// From `start` (a previous exact pose): plain damped least squares, the smallest joint
    /// motion, and only where that breaks a rule the feasibility-aware readjustment.
    pub(crate) fn warm(&self, start: &[f64], target: [f64; 2]) -> Reached {
        let r = self.readjuster();
        // Towards the network's posture where it is feasible itself (pulled towards a pose
        // in an obstacle, the walk would come to its edge and be pushed back, point after
        // point), and in any case away from the joint limits, before it walks into one and
        // has to turn the other joints fast.
        let network = self.network_pose(target);
        let mut rest = if self.checker.violations(&network).is_empty() {
            network
        } else {
            start.to_vec()
        };
        for (b, l) in rest.iter_mut().zip(&self.limits) {
            *b = b.clamp(-SOFT_LIMIT * l, SOFT_LIMIT * l);
        }
        let pulled = r.toward(start, target, &rest, WARM_PULL);
        if pulled.feasible {
            return pulled;
        }
        let plain = r.reach(start, target, self.options.budget, false);
        if plain.feasible {
            return plain;
        }
        let mut pushed = r.reach(start, target, self.options.budget, true);
        pushed.iterations += plain.iterations;
        pushed
    }

    /// A warm-started result as a solution of `target`.
    pub(crate) fn warm_solution(&self, target: [f64; 2], r: Reached) -> Solution {
        let mut search = Search::new(self, target, self.network_pose(target));
        search.offer(r, Step::WarmStart);
        search.finish()
    }
}

fn joint_distance2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// SplitMix64's finaliser: a counter-based stream, one value per key.
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from a key.
pub(crate) fn unit(key: u64) -> f64 {
    (mix(key) >> 11) as f64 / (1u64 << 53) as f64
}

/// Restart `k` of `target` under `seed`: uniform within the limits, a pure function of
/// the four.
pub fn random_pose(limits: &[f64], seed: u64, target: [f64; 2], k: u64) -> Vec<f64> {
    let key = mix(seed ^ mix(target[0].to_bits() ^ mix(target[1].to_bits() ^ mix(k))));
    limits
        .iter()
        .enumerate()
        .map(|(i, l)| (2.0 * unit(key ^ mix(i as u64 + 1)) - 1.0) * l)
        .collect()
}

impl Classified for SolveError {
    /// A run folder, a network or targets that do not serve; a network's own error as
    /// [`crate::nn::NnError`] says.
    fn is_bad_input(&self) -> bool {
        match self {
            SolveError::Nn(e) => e.is_bad_input(),
            _ => true,
        }
    }

    fn option(&self) -> Option<crate::error::OptionError> {
        match self {
            SolveError::Option(e) => Some(e.clone()),
            SolveError::Nn(e) => e.option(),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests;
