//! What the feasibility-aware readjustment pushes against: hinge residuals that are zero
//! where a pose keeps a margin from every rule (F1 between non-adjacent links, F3 for
//! each link and obstacle, F4 over an obstacle, and the joint limits), with their exact
//! gradients in the joint angles. The same signed clearances as the training's clearance
//! term ([`crate::nn::clearance::link_clearance`]), so that the two mean one thing.

use crate::geometry::{AboveBox, segments_intersect};
use crate::nn::clearance::{link_clearance, signed_distance};
use crate::scenario::{MAX_LINKS, Scenario};

/// Positions p_0..p_n, on the stack (an arm has at most [`MAX_LINKS`] links).
pub type Points = [[f64; 2]; MAX_LINKS + 1];

/// The scenario's rules as hinge residuals.
#[derive(Clone, Debug)]
pub struct Penalty {
    links: Vec<f64>,
    limits: Vec<f64>,
    polygons: Vec<Vec<[f64; 2]>>,
    /// Bounding boxes of the polygons, [x_lo, y_lo, x_hi, y_hi], for a cheap skip.
    boxes: Vec<[f64; 4]>,
    above: Vec<AboveBox>,
    /// Margin in length units (links and obstacles, links and links, F4's drop).
    margin: f64,
    /// Margin in radians inside each joint limit.
    angle_margin: f64,
    /// Length a radian of joint-limit overshoot weighs like (the mean link).
    angle_scale: f64,
}

/// The margin as a fraction of the mean link: a quarter unit on the paper's arm (links of
/// 25). Small, since a margin narrows the space a pose may use; enough that the f32 check
/// (`check.rs`), which counts touching as meeting, sees the links apart.
pub const MARGIN: f64 = 0.01;
/// Inside each joint limit, radians (half a degree).
const ANGLE_MARGIN: f64 = 0.5 * std::f64::consts::PI / 180.0;

impl Penalty {
    pub fn new(s: &Scenario) -> Self {
        let polygons = s.polygons();
        let boxes = polygons
            .iter()
            .map(|p| {
                p.iter().fold(
                    [
                        f64::INFINITY,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::NEG_INFINITY,
                    ],
                    |b, v| {
                        [
                            b[0].min(v[0]),
                            b[1].min(v[1]),
                            b[2].max(v[0]),
                            b[3].max(v[1]),
                        ]
                    },
                )
            })
            .collect();
        let above = if s.feasibility.approach_from_above {
            polygons.iter().map(|p| AboveBox::of(p)).collect()
        } else {
            Vec::new()
        };
        let mean_link = s.reach() / s.n_links() as f64;
        Self {
            links: s.arm.links.clone(),
            limits: s.limits_rad(),
            polygons,
            boxes,
            above,
            margin: MARGIN * mean_link,
            angle_margin: ANGLE_MARGIN,
            angle_scale: mean_link,
        }
    }

    pub fn links(&self) -> &[f64] {
        &self.links
    }

    pub fn limits(&self) -> &[f64] {
        &self.limits
    }

    /// Sum of squared hinge residuals at `beta` (positions `p`), its gradient added into
    /// `grad` (zeroed first). Zero exactly where every margin is kept.
    pub fn evaluate(&self, beta: &[f64], p: &Points, grad: &mut [f64]) -> f64 {
        grad.iter_mut().for_each(|g| *g = 0.0);
        let mut phi = self.limits_term(beta, grad);
        phi += self.obstacle_term(p, grad);
        phi += self.self_term(p, grad);
        phi += self.approach_term(p, grad);
        phi
    }

    fn limits_term(&self, beta: &[f64], grad: &mut [f64]) -> f64 {
        let mut phi = 0.0;
        let k2 = self.angle_scale * self.angle_scale;
        for (i, (b, l)) in beta.iter().zip(&self.limits).enumerate() {
            let r = b.abs() - (l - self.angle_margin).max(0.0);
            if r > 0.0 {
                phi += k2 * r * r;
                grad[i] += 2.0 * k2 * r * b.signum();
            }
        }
        phi
    }

    /// Adds the hinge (margin - d)² of a clearance d attained at `q` on link `link`
    /// (0-based; q swings with joints 0..=link), with `dir` the direction in which moving q
    /// gains clearance.
    fn hinge(
        &self,
        margin: f64,
        d: f64,
        q: [f64; 2],
        dir: [f64; 2],
        link: usize,
        p: &Points,
        grad: &mut [f64],
    ) -> f64 {
        let r = margin - d;
        if r <= 0.0 {
            return 0.0;
        }
        add_point_gradient(-2.0 * r, q, dir, link, p, grad);
        r * r
    }

    fn obstacle_term(&self, p: &Points, grad: &mut [f64]) -> f64 {
        let n = self.links.len();
        let mut phi = 0.0;
        for (poly, b) in self.polygons.iter().zip(&self.boxes) {
            // The end point is held at the target, so no link can keep more clearance from
            // an obstacle than the target has: half of that at most, or the push would
            // chase a margin no pose keeps.
            let (end, _) = signed_distance(poly, p[n]);
            let m = self.margin.min(0.5 * end.max(0.0));
            for i in 0..n {
                let (a, e) = (p[i], p[i + 1]);
                if a[0].max(e[0]) < b[0] - m
                    || a[0].min(e[0]) > b[2] + m
                    || a[1].max(e[1]) < b[1] - m
                    || a[1].min(e[1]) > b[3] + m
                {
                    continue;
                }
                let (d, q, dir) = link_clearance(poly, a, e);
                phi += self.hinge(m, d, q, dir, i, p, grad);
            }
        }
        phi
    }

    /// F1 with a margin: each pair of non-adjacent links kept apart.
    fn self_term(&self, p: &Points, grad: &mut [f64]) -> f64 {
        let n = self.links.len();
        let mut phi = 0.0;
        for i in 0..n {
            for j in i + 2..n {
                let c = pair_clearance(p[i], p[i + 1], p[j], p[j + 1]);
                if c.d >= self.margin {
                    continue;
                }
                let r = self.margin - c.d;
                // Moving q (on link i) along dir, or r (on link j) against it, gains clearance.
                add_point_gradient(-2.0 * r, c.q, c.dir, i, p, grad);
                add_point_gradient(2.0 * r, c.r, c.dir, j, p, grad);
                phi += r * r;
            }
        }
        phi
    }

    /// F4: over an obstacle the last joint stays a margin above the end point.
    fn approach_term(&self, p: &Points, grad: &mut [f64]) -> f64 {
        let n = self.links.len();
        let e = p[n];
        if !self
            .above
            .iter()
            .any(|a| e[0] >= a.x_lo && e[0] <= a.x_hi && e[1] > a.top)
        {
            return 0.0;
        }
        let drop = p[n - 1][1] - e[1];
        let r = self.margin - drop;
        if r <= 0.0 {
            return 0.0;
        }
        add_point_gradient(-2.0 * r, p[n - 1], [0.0, 1.0], n - 2, p, grad);
        add_point_gradient(-2.0 * r, e, [0.0, -1.0], n - 1, p, grad);
        r * r
    }
}

/// grad_j += c · dir · d q / d beta_j for a point q on link `link` (0-based): turning joint j
/// (j <= link) swings q about p_j.
fn add_point_gradient(
    c: f64,
    q: [f64; 2],
    dir: [f64; 2],
    link: usize,
    p: &Points,
    grad: &mut [f64],
) {
    for j in 0..=link {
        let v = [q[0] - p[j][0], q[1] - p[j][1]];
        grad[j] += c * (dir[0] * -v[1] + dir[1] * v[0]);
    }
}

/// The clearance of two links and where it is attained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairClearance {
    /// Distance apart; minus the depth to separate them when they cross.
    pub d: f64,
    /// The point of the first link that moves.
    pub q: [f64; 2],
    /// The point of the second link it moves from.
    pub r: [f64; 2],
    /// Unit direction in which q moving (or r moving against) gains clearance.
    pub dir: [f64; 2],
}

/// Signed clearance of segments ab and cd. Apart: the least of the four end-to-segment
/// distances. Crossing (the sampler's own test, exact on f32): minus the least distance
/// by which one segment's end must cross the other's line to undo the crossing.
pub fn pair_clearance(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> PairClearance {
    let f = |p: [f64; 2]| [p[0] as f32, p[1] as f32];
    if segments_intersect(f(a), f(b), f(c), f(d), 0.0) {
        return crossing_depth(a, b, c, d);
    }
    let mut best = PairClearance {
        d: f64::INFINITY,
        q: a,
        r: c,
        dir: [0.0, 0.0],
    };
    let mut consider = |q: [f64; 2], r: [f64; 2], flip: bool| {
        let (dx, dy) = (q[0] - r[0], q[1] - r[1]);
        let dist = dx.hypot(dy);
        if dist < best.d && dist > 0.0 {
            let dir = [dx / dist, dy / dist];
            best = if flip {
                PairClearance {
                    d: dist,
                    q: r,
                    r: q,
                    dir: [-dir[0], -dir[1]],
                }
            } else {
                PairClearance { d: dist, q, r, dir }
            };
        }
    };
    for q in [a, b] {
        consider(q, foot(q, c, d), false);
    }
    for r in [c, d] {
        consider(r, foot(r, a, b), true);
    }
    if best.d == f64::INFINITY {
        best.d = 0.0;
    }
    best
}

/// The nearest point to q on segment ab.
fn foot(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    if len2 == 0.0 {
        return a;
    }
    let t = (((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / len2).clamp(0.0, 1.0);
    [a[0] + t * ex, a[1] + t * ey]
}

/// Crossing segments: each end's distance to the other segment's line is a way to undo the
/// crossing (that end moves over to its partner's side); the least of the four.
fn crossing_depth(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> PairClearance {
    let mut best = PairClearance {
        d: f64::INFINITY,
        q: a,
        r: c,
        dir: [0.0, 0.0],
    };
    // (moving end, its partner, the other segment, whether the end belongs to cd)
    for (end, partner, (l0, l1), second) in [
        (a, b, (c, d), false),
        (b, a, (c, d), false),
        (c, d, (a, b), true),
        (d, c, (a, b), true),
    ] {
        let (ex, ey) = (l1[0] - l0[0], l1[1] - l0[1]);
        let len = ex.hypot(ey);
        if len == 0.0 {
            continue;
        }
        let normal = [-ey / len, ex / len];
        let side = |p: [f64; 2]| normal[0] * (p[0] - l0[0]) + normal[1] * (p[1] - l0[1]);
        let (s_end, s_partner) = (side(end), side(partner));
        // The end moves towards the partner's side of the line.
        let toward = if s_partner >= 0.0 {
            normal
        } else {
            [-normal[0], -normal[1]]
        };
        let depth = s_end.abs();
        if depth < best.d {
            let base = foot(end, l0, l1);
            best = if second {
                PairClearance {
                    d: depth,
                    q: base,
                    r: end,
                    dir: [-toward[0], -toward[1]],
                }
            } else {
                PairClearance {
                    d: depth,
                    q: end,
                    r: base,
                    dir: toward,
                }
            };
        }
    }
    best.d = -best.d;
    best
}
