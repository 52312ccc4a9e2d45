//! S1-S5 of a spatial pose in f64 (SPEC 11), every violation listed: the capsule distances
//! of `geometry::capsule` at f64 on the f64 kinematics, so that a row the f32 sampler kept
//! is checked by an independent precision.

use crate::arm::spatial::SpatialArm;
use crate::geometry::capsule::{capsule_meets_box, dot3, point_seg_dist2, seg_seg_dist2, sub3};
use crate::scenario::spatial::{Shape, SpatialScenario};

/// A broken rule of SPEC 11.
#[derive(Clone, Debug, PartialEq)]
pub enum SpatialRule {
    /// S1: joint i outside its limits.
    Limit(usize),
    /// S2: capsules i and j meet.
    SelfContact(usize, usize),
    /// S3: capsule k meets obstacle o.
    Obstacle(usize, usize),
    /// S4: capsule k below the floor.
    Floor(usize),
    /// S5: the last link outside the approach cone.
    Approach,
}

pub struct SpatialChecker {
    arm: SpatialArm,
    limits: Vec<[f64; 2]>,
    radii: Vec<f64>,
    obstacles: Vec<Shape>,
    floor: Option<f64>,
    /// The unit axis and the cosine of the cone's half angle.
    approach: Option<([f64; 3], f64)>,
    /// Pairs S2 tests.
    pairs: Vec<(usize, usize)>,
}

impl SpatialChecker {
    pub fn new(s: &SpatialScenario) -> Self {
        let n = s.n_joints();
        let f = &s.file.feasibility;
        let pairs = if f.self_contact {
            (0..=n)
                .flat_map(|i| (i + 2..=n).map(move |j| (i, j)))
                .filter(|&(i, j)| !s.contact_allowed(i, j))
                .collect()
        } else {
            Vec::new()
        };
        Self {
            arm: s.arm(),
            limits: s.limits.clone(),
            radii: s.radii.clone(),
            obstacles: s.obstacles.clone(),
            floor: f.floor,
            approach: f.approach.map(|a| {
                let len = dot3(a.axis, a.axis).sqrt();
                (a.axis.map(|v| v / len), a.within_deg.to_radians().cos())
            }),
            pairs,
        }
    }

    /// Every rule `q` breaks; empty when feasible.
    pub fn violations(&self, q: &[f64]) -> Vec<SpatialRule> {
        let mut out = Vec::new();
        for (i, (&v, [lo, hi])) in q.iter().zip(&self.limits).enumerate() {
            if v < *lo || v > *hi {
                out.push(SpatialRule::Limit(i));
            }
        }
        let p = self.arm.points(q);
        let n = self.arm.n();
        for &(i, j) in &self.pairs {
            let reach = self.radii[i] + self.radii[j];
            if seg_seg_dist2(p[i], p[i + 1], p[j], p[j + 1]) < reach * reach {
                out.push(SpatialRule::SelfContact(i, j));
            }
        }
        for k in 1..=n {
            let (a, b, r) = (p[k], p[k + 1], self.radii[k]);
            for (o, shape) in self.obstacles.iter().enumerate() {
                if meets(shape, a, b, r) {
                    out.push(SpatialRule::Obstacle(k, o));
                }
            }
            if let Some(z) = self.floor
                && a[2].min(b[2]) < z + r
            {
                out.push(SpatialRule::Floor(k));
            }
        }
        if let Some((axis, cos)) = self.approach {
            let d = sub3(p[n + 1], p[n]);
            if dot3(d, axis) < cos * dot3(d, d).sqrt() {
                out.push(SpatialRule::Approach);
            }
        }
        out
    }
}

fn meets(shape: &Shape, a: [f64; 3], b: [f64; 3], r: f64) -> bool {
    match shape {
        Shape::Box(c) => capsule_meets_box(a, b, r, c.lo(), c.hi()),
        Shape::Sphere(s) => point_seg_dist2(s.center, a, b) < (r + s.radius).powi(2),
        Shape::Capsule(c) => seg_seg_dist2(a, b, c.a, c.b) < (r + c.radius).powi(2),
    }
}
