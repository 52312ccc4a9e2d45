//! Feasibility of a given pose (SPEC section 9): joint limits, self-crossing, obstacle and
//! approach from above, every violation listed rather than the first. The predicates are
//! the sampler's own (`geometry.rs`), on the f64 pose rounded to f32, so "feasible" means
//! the same thing to the generator and to the evaluation. A spatial arm's S1-S5 are
//! [`spatial`]'s, in f64.

pub mod spatial;

use crate::arm;
use crate::geometry::{
    AboveBox, Edge, P2, point_in_convex_polygon, segment_meets_polygon, segments_intersect,
};
use crate::scenario::Scenario;

#[derive(Clone, Debug, PartialEq)]
pub enum Rule {
    /// Joint i (1-based) beyond its limit.
    JointLimit {
        joint: usize,
        angle_deg: f64,
        limit_deg: f64,
    },
    /// Links i and j (1-based, non-adjacent) intersect.
    SelfCrossing { links: (usize, usize) },
    /// Link i (1-based) or its end joint touches obstacle k (0-based).
    Obstacle { link: usize, obstacle: usize },
    /// Above an obstacle, the last joint is not higher than the end point.
    Approach { obstacle: usize },
}

impl Rule {
    /// A short stable name of the rule and where it is broken (`obstacle:3:0`): `solve`'s
    /// CSV cell, and the string the viewer page's checker writes, so that the two can be
    /// compared flag by flag.
    pub fn key(&self) -> String {
        match self {
            Rule::JointLimit { joint, .. } => format!("joint_limit:{joint}"),
            Rule::SelfCrossing { links } => format!("self_crossing:{}-{}", links.0, links.1),
            Rule::Obstacle { link, obstacle } => format!("obstacle:{link}:{obstacle}"),
            Rule::Approach { obstacle } => format!("approach:{obstacle}"),
        }
    }
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rule::JointLimit {
                joint,
                angle_deg,
                limit_deg,
            } => {
                write!(
                    f,
                    "joint limit: beta_{joint} = {angle_deg:.1} deg beyond +-{limit_deg:.0}"
                )
            }
            Rule::SelfCrossing { links } => {
                write!(f, "self-crossing: links {} and {}", links.0, links.1)
            }
            Rule::Obstacle { link, obstacle } => {
                write!(f, "obstacle: link {link} touches obstacle {obstacle}")
            }
            Rule::Approach { obstacle } => {
                write!(f, "approach from above: over obstacle {obstacle}")
            }
        }
    }
}

/// The scenario's geometry, prepared once for many poses.
pub struct Checker {
    links: Vec<f64>,
    limits: Vec<f64>,
    obstacles: Vec<Vec<Edge>>,
    /// Per obstacle, for F4.
    above: Vec<AboveBox>,
    approach: bool,
}

impl Checker {
    pub fn new(s: &Scenario) -> Self {
        let polygons = s.polygons();
        let above = polygons.iter().map(|p| AboveBox::of(p)).collect();
        Self {
            links: s.arm.links.clone(),
            limits: s.limits_rad(),
            obstacles: polygons.iter().map(|p| Edge::polygon(p)).collect(),
            above,
            approach: s.feasibility.approach_from_above,
        }
    }

    /// Every rule the pose breaks; empty if feasible.
    pub fn violations(&self, beta: &[f64]) -> Vec<Rule> {
        let mut out = Vec::new();
        for (i, (b, l)) in beta.iter().zip(&self.limits).enumerate() {
            if b.abs() > *l + 1e-12 {
                out.push(Rule::JointLimit {
                    joint: i + 1,
                    angle_deg: b.to_degrees(),
                    limit_deg: l.to_degrees(),
                });
            }
        }
        let p64 = arm::forward(&self.links, beta);
        let p: Vec<P2> = p64.iter().map(|q| [q[0] as f32, q[1] as f32]).collect();
        let n = beta.len();
        for i in 0..n {
            for j in i + 2..n {
                if segments_intersect(p[i], p[i + 1], p[j], p[j + 1], 0.0) {
                    out.push(Rule::SelfCrossing {
                        links: (i + 1, j + 1),
                    });
                }
            }
        }
        for (k, edges) in self.obstacles.iter().enumerate() {
            for i in 0..n {
                if segment_meets_polygon(p[i], p[i + 1], edges)
                    || point_in_convex_polygon(p[i + 1], edges)
                {
                    out.push(Rule::Obstacle {
                        link: i + 1,
                        obstacle: k,
                    });
                }
            }
            let AboveBox { x_lo, x_hi, top } = self.above[k];
            let e = p64[n];
            if self.approach && e[0] >= x_lo && e[0] <= x_hi && e[1] > top && p64[n - 1][1] <= e[1]
            {
                out.push(Rule::Approach { obstacle: k });
            }
        }
        out
    }
}

/// Spacing of the dense path check (paper Fig. 8).
pub const DENSE_STEP: f64 = 2.0;

/// Points every `step` units of arc length along the polyline, both ends included.
pub fn dense_path(path: &[[f64; 2]], step: f64) -> Vec<[f64; 2]> {
    let mut out = vec![path[0]];
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let k = (len / step).ceil().max(1.0) as usize;
        for j in 1..=k {
            let t = j as f64 / k as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::builtin;

    #[test]
    fn dense_path_spacing_is_at_most_the_step() {
        let s = builtin("obstacle").unwrap();
        let d = dense_path(&s.path, 2.0);
        assert_eq!(d[0], s.path[0]);
        assert_eq!(*d.last().unwrap(), *s.path.last().unwrap());
        for w in d.windows(2) {
            let l = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            assert!(l <= 2.0 + 1e-9 && l > 1.0, "{l}");
        }
        for p in &s.path {
            assert!(d.contains(p), "every path point is on the dense path");
        }
    }

    #[test]
    fn violations_are_found_and_named() {
        let s = builtin("obstacle").unwrap();
        let c = Checker::new(&s);
        // Straight up: clear of the obstacle (x in [10, 50]) and of itself.
        let mut up = vec![0.0; 7];
        up[0] = std::f64::consts::FRAC_PI_2;
        assert!(c.violations(&up).is_empty());
        // Straight along +x at y = 0: below the obstacle (y from 20), feasible too.
        assert!(c.violations(&[0.0; 7]).is_empty());
        // 30 degrees up from the base: the arm passes through the obstacle.
        let mut through = vec![0.0; 7];
        through[0] = 30f64.to_radians();
        assert!(
            c.violations(&through)
                .iter()
                .any(|r| matches!(r, Rule::Obstacle { .. }))
        );
        // Folded back on itself: links cross.
        let t = 120f64.to_radians();
        let folded = vec![1.5, t, t, t, t, t, t];
        assert!(
            c.violations(&folded)
                .iter()
                .any(|r| matches!(r, Rule::SelfCrossing { .. }))
        );
        // Beyond the joint limit.
        let mut over = up.clone();
        over[3] = 2.2;
        assert!(
            c.violations(&over)
                .iter()
                .any(|r| matches!(r, Rule::JointLimit { joint: 4, .. }))
        );
    }
}
