//! Near the path, compatible poses should also be joinable around the obstacles (issue 20).
//! Every angle within delta is not enough where the arm threads a corridor: two
//! neighbouring tiles' best rows can be within delta in every angle while the straight
//! joint-space motion from one to the other passes into an obstacle (`wrap`'s pentagon, in
//! `docs/measurements.md`). A network blends the poses of neighbouring tiles, so every
//! network trained on them cuts the obstacle there, whatever its size. So near the path the
//! pass prefers candidates that keep [`MARGIN`] from every obstacle and whose motion to each
//! reference keeps the lesser of the two poses' clearances ([`Motion::joinable`]); it falls
//! back to delta alone where no such candidate fills the tile. (As a rule over the whole
//! area, or on the path's chain, it forced a seam onto wrap's path, whose pooled poses at its
//! end all graze the pentagon; the chain asks only that the motion [`Motion::passes`].)

use crate::geometry::{Edge, P2, distance_to_polygon, distance_to_segment, segments_intersect};
use crate::scenario::Scenario;

/// The margin as a fraction of the mean link length: 1 unit for the paper's arm, the
/// clearance term's default margin.
pub const MARGIN: f64 = 0.04;

/// The motion is checked at t = k / STEPS, k = 1..STEPS: two compatible poses' links move
/// up to tens of units between them, and a check at quarters missed a crossing near one end.
pub const STEPS: usize = 10;

/// One convex obstacle: its edges, vertices and bounding box.
#[derive(Clone, Debug)]
struct Obstacle {
    edges: Vec<Edge>,
    vertices: Vec<P2>,
    lo: P2,
    hi: P2,
}

/// The scenario's arm and obstacles, in the sampler's f32.
#[derive(Clone, Debug)]
pub struct Motion {
    links: Vec<f32>,
    obstacles: Vec<Obstacle>,
    margin: f32,
}

impl Motion {
    /// None without obstacles.
    pub fn for_scenario(s: &Scenario) -> Option<Self> {
        let polygons = s.polygons();
        if polygons.is_empty() {
            return None;
        }
        let obstacles = polygons.iter().map(|p| Obstacle::new(p)).collect();
        Some(Self {
            links: s.arm.links.iter().map(|&a| a as f32).collect(),
            obstacles,
            margin: (MARGIN * s.reach() / s.n_links() as f64) as f32,
        })
    }

    /// The least distance of any link from any obstacle, capped at the margin (the part
    /// that matters); None where two links cross.
    pub fn clearance(&self, beta: &[f32]) -> Option<f32> {
        self.clearance_up_to(beta, self.margin)
    }

    /// [`Motion::clearance`] capped at `cap` instead of the margin.
    pub fn clearance_up_to(&self, beta: &[f32], cap: f32) -> Option<f32> {
        let n = self.links.len();
        let joints = self.joints(beta);
        let p = &joints[..=n];
        let crosses = (0..n)
            .any(|i| (i + 2..n).any(|j| segments_intersect(p[i], p[i + 1], p[j], p[j + 1], 0.0)));
        if crosses {
            return None;
        }
        let mut c = cap;
        for w in p.windows(2) {
            for o in &self.obstacles {
                c = c.min(o.link_clearance(w[0], w[1], c));
            }
        }
        Some(c)
    }

    /// The margin, in length units.
    pub fn margin(&self) -> f32 {
        self.margin
    }

    /// The margin from every obstacle, and no link crossing another.
    pub fn clear(&self, beta: &[f32]) -> bool {
        self.clearance(beta).is_some_and(|c| c >= self.margin)
    }

    /// The straight motion from `a` to `b` crosses no link, meets no obstacle and keeps the
    /// lesser of the two poses' clearances: between clear poses it stays clear, and from a
    /// pose that must graze it cuts nothing.
    pub fn joinable(&self, a: &[f32], b: &[f32]) -> bool {
        let (Some(ca), Some(cb)) = (self.clearance(a), self.clearance(b)) else {
            return false;
        };
        self.joinable_at(a, b, ca.min(cb))
    }

    /// The straight motion from `a` to `b` (at t = k / [`STEPS`]) meets no obstacle and
    /// crosses no link: where two neighbouring tiles' rows fail this, a network that blends
    /// them cuts the obstacle however well it fits them.
    pub fn passes(&self, a: &[f32], b: &[f32]) -> bool {
        self.joinable_at(a, b, 0.0)
    }

    /// The references a tile's candidates are checked against, with their clearances
    /// computed once for all candidates.
    pub fn references<'r>(&self, refs: &[&'r [f32]]) -> Vec<(&'r [f32], Option<f32>)> {
        refs.iter().map(|&r| (r, self.clearance(r))).collect()
    }

    /// A candidate near the path: [`Motion::clear`], and [`Motion::joinable`] to each of
    /// `refs` (from [`Motion::references`]).
    pub fn accepts(&self, beta: &[f32], refs: &[(&[f32], Option<f32>)]) -> bool {
        self.clearance(beta).is_some_and(|c| {
            c >= self.margin
                && refs
                    .iter()
                    .all(|&(r, cr)| cr.is_some_and(|cr| self.joinable_at(beta, r, c.min(cr))))
        })
    }

    /// [`Motion::joinable`] for ends whose lesser clearance is `need`.
    fn joinable_at(&self, a: &[f32], b: &[f32], need: f32) -> bool {
        let n = self.links.len();
        let mut beta = [0.0f32; crate::scenario::MAX_LINKS];
        (1..STEPS).all(|k| {
            let t = k as f32 / STEPS as f32;
            for i in 0..n {
                beta[i] = (b[i] - a[i]).mul_add(t, a[i]);
            }
            self.clearance(&beta[..n])
                .is_some_and(|c| c >= need && c > 0.0)
        })
    }

    /// The joints' positions, base first (the first n + 1 of them).
    fn joints(&self, beta: &[f32]) -> [P2; crate::scenario::MAX_LINKS + 1] {
        let mut p = [[0.0f32; 2]; crate::scenario::MAX_LINKS + 1];
        let (mut x, mut y, mut angle) = (0.0f32, 0.0f32, 0.0f32);
        for (i, (a, b)) in self.links.iter().zip(beta).enumerate() {
            angle += b;
            let (s, c) = angle.sin_cos();
            x = a.mul_add(c, x);
            y = a.mul_add(s, y);
            p[i + 1] = [x, y];
        }
        p
    }
}

impl Obstacle {
    fn new(polygon: &[[f64; 2]]) -> Self {
        let vertices: Vec<P2> = polygon.iter().map(|v| [v[0] as f32, v[1] as f32]).collect();
        let fold = |d: usize, f: fn(f32, f32) -> f32, start: f32| {
            vertices.iter().map(|v| v[d]).fold(start, f)
        };
        let lo = [
            fold(0, f32::min, f32::INFINITY),
            fold(1, f32::min, f32::INFINITY),
        ];
        let hi = [
            fold(0, f32::max, f32::NEG_INFINITY),
            fold(1, f32::max, f32::NEG_INFINITY),
        ];
        Self {
            edges: Edge::polygon(polygon),
            vertices,
            lo,
            hi,
        }
    }

    /// Distance of link ab from the obstacle, or `cap` where it is at least that far by
    /// bounding boxes: 0 where they meet, else the least of its ends' distances to the
    /// polygon and the vertices' to the link.
    fn link_clearance(&self, a: P2, b: P2, cap: f32) -> f32 {
        let apart =
            (0..2).any(|d| a[d].max(b[d]) < self.lo[d] - cap || a[d].min(b[d]) > self.hi[d] + cap);
        if apart {
            return cap;
        }
        if crate::geometry::segment_meets_polygon(a, b, &self.edges) {
            return 0.0;
        }
        let link = Edge::new([a[0] as f64, a[1] as f64], [b[0] as f64, b[1] as f64]);
        let ends = distance_to_polygon(a, &self.edges).min(distance_to_polygon(b, &self.edges));
        self.vertices
            .iter()
            .fold(ends, |m, &v| m.min(distance_to_segment(v, &link)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::builtin;

    /// obstacle-refined's rectangle, x 10..50, y 20..70, and an arm of `links` from the
    /// origin, with a margin of 1. (A straight arm of more than two links would do as well
    /// but for f32: its collinear links can test as crossing.)
    fn motion(links: &[f32]) -> Motion {
        let s = builtin("obstacle-refined").expect("built-in");
        Motion {
            links: links.to_vec(),
            obstacles: s.polygons().iter().map(|p| Obstacle::new(p)).collect(),
            margin: 1.0,
        }
    }

    /// Two links of 90 along one line at `deg` degrees from the x axis.
    fn straight(deg: f32) -> [f32; 2] {
        [deg.to_radians(), 0.0]
    }

    /// Up, then two turns of -150°: the third link comes back across the first.
    const FOLDED: [f32; 4] = [
        std::f32::consts::FRAC_PI_2,
        -150.0 * std::f32::consts::PI / 180.0,
        -150.0 * std::f32::consts::PI / 180.0,
        0.0,
    ];

    /// A straight arm at θ passes the rectangle's corner (10, 70) at |10 sin θ - 70 cos θ|:
    /// 7.55 at 88°, 3.86 at 85°, 0.16 at 82° (within the 1-unit margin); at 80° it enters it.
    #[test]
    fn clearance_is_the_distance_from_the_obstacle_up_to_the_margin() {
        let m = motion(&[90.0, 90.0]);
        assert_eq!(m.clearance(&straight(90.0)), Some(1.0));
        assert!(m.clear(&straight(88.0)) && m.clear(&straight(85.0)));
        let c = m.clearance(&straight(82.0)).expect("no crossing");
        assert!((c - 0.16).abs() < 0.01, "{c}");
        assert!(!m.clear(&straight(82.0)));
        assert_eq!(m.clearance(&straight(80.0)), Some(0.0));
        let far = m
            .clearance_up_to(&straight(85.0), 10.0)
            .expect("no crossing");
        assert!((far - 3.86).abs() < 0.01, "{far}");
        assert_eq!(m.clearance_up_to(&straight(88.0), 5.0), Some(5.0));
        assert!(Motion::for_scenario(&builtin("free").expect("built-in")).is_none());
        let paper = Motion::for_scenario(&builtin("obstacle-refined").expect("built-in"));
        assert_eq!(paper.map(|m| m.margin), Some(1.0), "0.04 of links of 25");
    }

    #[test]
    fn a_pose_that_crosses_itself_has_no_clearance() {
        let m = motion(&[25.0; 4]);
        assert_eq!(m.clearance(&FOLDED), None);
        assert!(!m.clear(&FOLDED));
        let mut once = FOLDED;
        once[2] = 0.3;
        assert!(m.clear(&once), "one turn alone stays clear");
    }

    /// From 85° to 10° (both clear, the second under the rectangle) the arm sweeps through
    /// it; from 85° to 95° it stays clear; from the grazing 82° to 88° the motion keeps
    /// 82°'s 0.16, so it is joinable, but to 80° (inside) it is not.
    #[test]
    fn joinable_motions_keep_the_lesser_clearance_of_their_ends() {
        let m = motion(&[90.0, 90.0]);
        assert!(m.clear(&straight(10.0)));
        assert!(!m.joinable(&straight(85.0), &straight(10.0)));
        assert!(m.joinable(&straight(85.0), &straight(95.0)));
        assert!(m.joinable(&straight(82.0), &straight(88.0)));
        assert!(!m.joinable(&straight(82.0), &straight(80.0)));
        let four = motion(&[25.0; 4]);
        let mut once = FOLDED;
        once[2] = 0.3;
        assert!(!four.joinable(&once, &FOLDED), "its end crosses");
        assert!(four.joinable(&once, &[FOLDED[0], FOLDED[1], 0.2, 0.0]));
    }

    /// Passing asks only that the motion cut nothing: from the grazing 82° to 10° the arm
    /// sweeps through the rectangle; from 82° to 80°, whose end touches it (clearance 0), it
    /// does not pass either; from 82° to 84°, under the margin all the way, it passes.
    #[test]
    fn a_motion_passes_where_it_cuts_no_obstacle_and_no_link() {
        let m = motion(&[90.0, 90.0]);
        assert!(!m.passes(&straight(82.0), &straight(10.0)));
        assert!(!m.passes(&straight(82.0), &straight(79.0)));
        assert!(m.passes(&straight(82.0), &straight(84.0)));
        let four = motion(&[25.0; 4]);
        let mut once = FOLDED;
        once[2] = 0.3;
        assert!(
            !four.passes(&once, &[FOLDED[0], FOLDED[1], -2.9, 0.0]),
            "it folds through itself"
        );
        assert!(four.passes(&once, &[FOLDED[0], FOLDED[1], 0.2, 0.0]));
    }

    /// The motion's worst pose, recomputed in f64 apart from the f32 predicates: the least,
    /// over t = k / STEPS, of every link's signed clearance from the rectangle
    /// ([`crate::geometry::link_clearance`]) and every pair of links two or more apart,
    /// signed by whether they properly cross (orientation signs), sized by the nearest end.
    fn worst_f64(links: &[f64], poly: &[[f64; 2]], a: &[f64], b: &[f64]) -> f64 {
        let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
            (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        };
        let seg = |p: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
        };
        let mut worst = f64::INFINITY;
        for k in 1..STEPS {
            let t = k as f64 / STEPS as f64;
            let mut p = vec![[0.0f64; 2]];
            let mut angle = 0.0;
            for (l, (x, y)) in links.iter().zip(a.iter().zip(b)) {
                angle += x + t * (y - x);
                let q = *p.last().unwrap();
                p.push([q[0] + l * angle.cos(), q[1] + l * angle.sin()]);
            }
            for i in 0..links.len() {
                worst = worst.min(crate::geometry::link_clearance(poly, p[i], p[i + 1]).0);
                for j in i + 2..links.len() {
                    let (u, v, w, z) = (p[i], p[i + 1], p[j], p[j + 1]);
                    let near = seg(u, w, z)
                        .min(seg(v, w, z))
                        .min(seg(w, u, v))
                        .min(seg(z, u, v));
                    let cross = orient(u, v, w) * orient(u, v, z) < 0.0
                        && orient(w, z, u) * orient(w, z, v) < 0.0;
                    worst = worst.min(if cross { -near } else { near });
                }
            }
        }
        worst
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]

        /// On a four-link arm of 25 beside obstacle-refined's rectangle, `passes` holds
        /// exactly where the f64 recomputation finds every pose between clear, away from
        /// touching (within 1e-3 either side f32 and f64 may part).
        #[test]
        fn passes_matches_an_f64_recomputation(
            a in proptest::collection::vec(-2.0f32..2.0, 4),
            b in proptest::collection::vec(-2.0f32..2.0, 4),
        ) {
            let m = motion(&[25.0; 4]);
            let poly = builtin("obstacle-refined").expect("built-in").polygons()[0].clone();
            let (a64, b64): (Vec<f64>, Vec<f64>) = (
                a.iter().map(|&x| x as f64).collect(),
                b.iter().map(|&x| x as f64).collect(),
            );
            let worst = worst_f64(&[25.0; 4], &poly, &a64, &b64);
            proptest::prop_assume!(worst.abs() > 1e-3);
            proptest::prop_assert_eq!(m.passes(&a, &b), worst > 0.0, "worst {}", worst);
        }
    }
}
