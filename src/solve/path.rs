//! A path solved point after point, each warm-started from the previous exact pose, so
//! that the arm stays in one family of poses. Where the warm start fails, or would turn a
//! joint further than [`CONTINUITY_DEG_PER_UNIT`] allows, the whole strategy runs and the
//! place is reported as a seam: the path never changes family silently.

use super::{MAX_COORDINATE, MAX_PATH_POINTS, Solution, SolveError, Solver, Status};
use crate::error::Num;
use crate::readjust::max_change_deg;

/// Seams of one reason this few points apart are one stretch.
const MERGE_GAP: usize = 2;

/// Steps the previous pose is carried in where one warm start fails.
const SUBSTEPS: usize = 8;

/// Largest joint step counted as continuous: 2° per half unit of path.
pub const CONTINUITY_DEG_PER_UNIT: f64 = 4.0;

/// Why the path's joints stepped further than continuity allows.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SeamReason {
    /// The previous pose readjusted reaches no feasible exact pose here: the pose is the
    /// whole strategy's, from another family.
    FamilyChange,
    /// The previous pose carried on, feasible, but only by turning a joint faster than
    /// [`CONTINUITY_DEG_PER_UNIT`] (pushed clear of an obstacle or a limit).
    Fast,
    /// The previous point has no exact feasible pose to start from.
    NoPrevious,
}

impl SeamReason {
    pub fn as_str(self) -> &'static str {
        match self {
            SeamReason::FamilyChange => "family change",
            SeamReason::Fast => "fast",
            SeamReason::NoPrevious => "no previous pose",
        }
    }
}

/// A stretch of points where the joints stepped further than continuity allows, for one
/// reason (points between them within the bound count in its span).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Seam {
    /// 1-based segment of the polyline at its first point.
    pub segment: usize,
    /// Index of its first point in [`PathSolution::points`], and how many points it spans.
    pub point: usize,
    pub points: usize,
    /// Its first point.
    pub target: [f64; 2],
    /// Largest joint change between consecutive poses in it, degrees.
    pub step_deg: f64,
    pub reason: SeamReason,
}

impl Seam {
    /// Whether point `i` of the path lies in it.
    pub fn contains(&self, i: usize) -> bool {
        (self.point..self.point + self.points).contains(&i)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct PathPoint {
    /// 1-based segment of the polyline the point lies on (the first point: segment 1).
    pub segment: usize,
    pub solution: Solution,
    /// Largest joint change from the previous point's pose, degrees (0 at the first).
    pub step_deg: f64,
    /// Distance from the previous point.
    pub spacing: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PathSolution {
    pub points: Vec<PathPoint>,
    pub seams: Vec<Seam>,
}

impl PathSolution {
    /// The largest joint change between consecutive points, degrees.
    pub fn max_step_deg(&self) -> f64 {
        self.points.iter().map(|p| p.step_deg).fold(0.0, f64::max)
    }

    /// The same, seams left out.
    pub fn max_step_deg_within_families(&self) -> f64 {
        self.points
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.seams.iter().any(|s| s.contains(*i)))
            .map(|(_, p)| p.step_deg)
            .fold(0.0, f64::max)
    }

    /// Points whose answer is not `exact`.
    pub fn failures(&self) -> usize {
        self.points
            .iter()
            .filter(|p| p.solution.status != Status::Exact)
            .count()
    }
}

/// Points every at most `step` units along the polyline, both ends and every vertex
/// included, each with its 1-based segment.
pub fn densify(polyline: &[[f64; 2]], step: f64) -> Vec<(usize, [f64; 2])> {
    let Some(&first) = polyline.first() else {
        return Vec::new();
    };
    let mut out = vec![(1, first)];
    for (s, w) in polyline.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let k = (len / step).ceil().max(1.0) as usize;
        for j in 1..=k {
            let t = j as f64 / k as f64;
            out.push((s + 1, [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]));
        }
    }
    out
}

/// How many points [`densify`] makes of `polyline` at `step`, counted without making them
/// (in f64, which holds any count that overflows a `usize`).
pub fn dense_count(polyline: &[[f64; 2]], step: f64) -> f64 {
    if polyline.is_empty() {
        return 0.0;
    }
    let between: f64 = polyline
        .windows(2)
        .map(|w| {
            ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) / step)
                .ceil()
                .max(1.0)
        })
        .sum();
    1.0 + between
}

/// The path's points and step, refused before any work where they do not serve: points
/// beyond [`MAX_COORDINATE`], a step that is no positive length, more than
/// [`MAX_PATH_POINTS`] points to walk.
fn check_path(polyline: &[[f64; 2]], step: f64) -> Result<(), SolveError> {
    if polyline.is_empty() {
        return Err(SolveError::Input("the path has no points".into()));
    }
    for (i, p) in polyline.iter().enumerate() {
        if !p.iter().all(|v| v.abs() <= MAX_COORDINATE) {
            return Err(SolveError::Input(format!(
                "the path's point {} ({}, {}): each coordinate must be finite and at most {MAX_COORDINATE:e} in magnitude",
                i + 1,
                Num(p[0]),
                Num(p[1])
            )));
        }
    }
    let rule = |rule: String| Err(SolveError::Step { step, rule });
    if !(step.is_finite() && step > 0.0) {
        return rule("must be a positive length".into());
    }
    let count = dense_count(polyline, step);
    if count > MAX_PATH_POINTS as f64 {
        let length: f64 = polyline
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        return rule(format!(
            "the path (length {}) would be walked in {} points, more than the largest count of {MAX_PATH_POINTS} points; use a larger step or a shorter path",
            Num(length),
            Num(count)
        ));
    }
    Ok(())
}

impl Solver {
    /// Walks `polyline` in steps of at most `step` units (see the module's doc).
    pub fn solve_path(&self, polyline: &[[f64; 2]], step: f64) -> Result<PathSolution, SolveError> {
        check_path(polyline, step)?;
        let mut points: Vec<PathPoint> = Vec::new();
        let mut seams: Vec<Seam> = Vec::new();
        let mut last = polyline[0];
        for (i, (segment, target)) in densify(polyline, step).into_iter().enumerate() {
            let spacing = (target[0] - last[0]).hypot(target[1] - last[1]);
            last = target;
            let previous = points.last().map(|p| &p.solution);
            let (solution, seam) = self.next_point(previous, target, spacing);
            let step_deg = previous.map_or(0.0, |p| max_change_deg(&p.pose, &solution.pose));
            if let Some(reason) = seam {
                match seams.last_mut() {
                    // A stretch: points of one reason with at most MERGE_GAP between them.
                    Some(s) if s.reason == reason && s.point + s.points + MERGE_GAP >= i => {
                        s.points = i + 1 - s.point;
                        s.step_deg = s.step_deg.max(step_deg);
                    }
                    _ => seams.push(Seam {
                        segment,
                        point: i,
                        points: 1,
                        target,
                        step_deg,
                        reason,
                    }),
                }
            }
            points.push(PathPoint {
                segment,
                solution,
                step_deg,
                spacing,
            });
        }
        Ok(PathSolution { points, seams })
    }

    /// The previous pose carried to `target` in [`SUBSTEPS`] smaller steps, each readjusted
    /// from the last: where one step is too far for the push to stay feasible.
    fn continued(&self, prev: &Solution, target: [f64; 2]) -> super::push::Reached {
        let mut r = self.warm(&prev.pose, prev.target);
        let mut iterations = r.iterations;
        for j in 1..=SUBSTEPS {
            let t = j as f64 / SUBSTEPS as f64;
            let via = [
                prev.target[0] + t * (target[0] - prev.target[0]),
                prev.target[1] + t * (target[1] - prev.target[1]),
            ];
            let start = r.beta.clone();
            r = self.warm(&start, via);
            iterations += r.iterations;
            if !r.feasible {
                break;
            }
        }
        r.iterations = iterations;
        r
    }

    /// The answer at one point given the previous one, and the seam it makes, if any.
    fn next_point(
        &self,
        previous: Option<&Solution>,
        target: [f64; 2],
        spacing: f64,
    ) -> (Solution, Option<SeamReason>) {
        let Some(prev) = previous else {
            return (self.solve_one(target), None);
        };
        let bound = CONTINUITY_DEG_PER_UNIT * spacing.max(f64::EPSILON);
        if !prev.is_success() {
            let s = self.solve_one(target);
            let jump = max_change_deg(&prev.pose, &s.pose) > bound;
            let seam = (s.is_success() || jump).then_some(SeamReason::NoPrevious);
            return (s, seam);
        }
        let mut warm = self.warm(&prev.pose, target);
        if !warm.feasible {
            warm = self.continued(prev, target);
        }
        if warm.feasible && max_change_deg(&prev.pose, &warm.beta) <= bound {
            return (self.warm_solution(target, warm), None);
        }
        let full = self.solve_one(target);
        let reason = if warm.feasible {
            SeamReason::Fast
        } else {
            SeamReason::FamilyChange
        };
        // Of the warm pose that jumps and the strategy's, the one nearer the previous pose.
        if warm.feasible
            && (!full.is_success()
                || max_change_deg(&prev.pose, &warm.beta) <= max_change_deg(&prev.pose, &full.pose))
        {
            return (self.warm_solution(target, warm), Some(reason));
        }
        let jump = max_change_deg(&prev.pose, &full.pose) > bound;
        (full, jump.then_some(reason))
    }
}
