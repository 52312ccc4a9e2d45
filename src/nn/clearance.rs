//! The clearance term of the training objective: hinge residuals that keep the network's
//! own poses at the training rows a margin clear of every obstacle and, over one, pointing
//! down (SPEC F3, F4). The preselected rows are feasible, but the network fits a compromise
//! of neighbouring rows, and around an obstacle a compromise of feasible poses need not be
//! feasible: on `mid-obstacle` the rows left of the obstacle pass its corner 0 to 2 units
//! away, and without this term the fitted poses cut the obstacle at 518 of the 2030 rows;
//! over it the rows' last links are nearly level and the fit tipped them up. The angle and
//! end-point residuals see neither.
//!
//! For a row with target x_s and network pose beta_s, with c = w / L (L the mean link
//! length, as for the end-point term):
//! - each link i against each obstacle: r = c (m - d) when the signed clearance d of
//!   [`link_clearance`] is under the margin m (the distance apart, minus the separating
//!   depth when crossing: continuous through contact);
//! - F4, where x_s lies over an obstacle (its region as the caller gives it, which may be
//!   wider than the obstacle): r = c (m - drop) when the drop p_{n-1}.y - p_n.y is under m.
//!
//! A residual is zero at a pose that keeps the margin, so the term changes nothing where
//! the fit already does. With dr/dbeta = -q (q = c grad d, or c grad drop), a residual adds
//! q r to its row's gradient residual and (q G_s)ᵀ(q G_s) to JᵀJ, G_s the row's output
//! Jacobian ([`super::position`]): dense rank-one updates, for the residuals that are active.
//! Trainbr's N counts the angle and end-point residuals only: these are zero at most rows,
//! and an N that followed the active set would move beta from epoch to epoch.

use super::mlp::{Batch, Forward, Mlp};
use crate::error::{Num, Opt, OptionError};
use crate::geometry::AboveBox;
pub use crate::geometry::{link_clearance, signed_distance};
use crate::scenario::Scenario;
use nalgebra::DMatrix;

/// The clearance term: its weight, margin and the scenario's obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct ClearanceTerm {
    /// w >= 0, as the end-point weight: a margin short by one mean link length weighs like
    /// an angle error of w radians.
    pub weight: f64,
    /// m, length units.
    pub margin: f64,
    /// Convex polygons, counter-clockwise.
    pub obstacles: Vec<Vec<[f64; 2]>>,
    /// F4's regions, empty when approach from above is off.
    pub above: Vec<AboveBox>,
    /// The joint limits in radians (empty: none): a pose is held to them before it is
    /// commanded, and one past a limit misses its target, so outputs within
    /// [`LIMIT_MARGIN`] of one are pushed back, weighted like an angle error of w radians
    /// per radian.
    pub limits: Vec<f64>,
}

/// How far inside a joint limit the limit hinge starts, radians (1°): the rows may lie on a
/// limit, and a fit that stays a degree inside keeps their end points when it is held.
pub const LIMIT_MARGIN: f64 = std::f64::consts::PI / 180.0;

/// The default clearance margin as a fraction of the mean link length: 1 unit for the
/// paper's arm (links of 25), a twentieth of a tile-wide miss.
pub const DEFAULT_CLEARANCE_MARGIN: f64 = 0.04;

impl ClearanceTerm {
    /// The clearance term of a training on `s`'s data: its obstacles, and F4's regions (when
    /// the scenario asks for approach from above) widened by one tile each side, since the rows
    /// of the tile beside an obstacle and the path between them are where a fit tips the last
    /// link up. None without obstacles or at weight 0.
    pub fn for_scenario(s: &Scenario, weight: f64, margin: Option<f64>) -> Option<ClearanceTerm> {
        if weight == 0.0 || s.obstacles.is_empty() {
            return None;
        }
        let polygons = s.polygons();
        let above = if s.feasibility.approach_from_above {
            let pad = s.area.tile;
            polygons
                .iter()
                .map(|p| {
                    let a = AboveBox::of(p);
                    AboveBox {
                        x_lo: a.x_lo - pad,
                        x_hi: a.x_hi + pad,
                        top: a.top,
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        let mean_link = s.reach() / s.n_links() as f64;
        Some(ClearanceTerm {
            weight,
            margin: margin.unwrap_or(DEFAULT_CLEARANCE_MARGIN * mean_link),
            obstacles: polygons,
            above,
            limits: s.limits_rad(),
        })
    }
}

/// A weight is finite and >= 0, a margin finite and > 0; the residuals join the end-point
/// stage, so a weight > 0 needs an end-point weight > 0.
pub fn check(c: &ClearanceTerm, position_weight: f64) -> Result<(), OptionError> {
    check_options(c.weight, Some(c.margin), position_weight)
}

/// [`check`] on the options as given, before a term is built (`margin` None: the default).
pub fn check_options(
    weight: f64,
    margin: Option<f64>,
    position_weight: f64,
) -> Result<(), OptionError> {
    let max = super::MAX_WEIGHT;
    if !(0.0..=max).contains(&weight) {
        return Err(OptionError::new(
            Opt::ClearanceWeight,
            Num(weight),
            format!("must be a number in [0, {max}]"),
        ));
    }
    if let Some(m) = margin.filter(|m| !(m.is_finite() && *m > 0.0)) {
        return Err(OptionError::new(
            Opt::ClearanceMargin,
            Num(m),
            "must be a finite length > 0",
        ));
    }
    if weight > 0.0 && position_weight == 0.0 {
        return Err(OptionError::new(
            Opt::ClearanceWeight,
            Num(weight),
            "needs an end-point weight > 0: its residuals join the end-point stage of training",
        ));
    }
    Ok(())
}

/// A margin is at most the mean link length `mean_link` of the arm it trains: a wider one
/// holds every link away from everything, and only bends the fit.
pub fn check_margin(margin: Option<f64>, mean_link: f64) -> Result<(), OptionError> {
    match margin {
        Some(m) if m > mean_link => Err(OptionError::new(
            Opt::ClearanceMargin,
            Num(m),
            format!(
                "must be at most the mean link length {} of the scenario",
                Num(mean_link)
            ),
        )),
        _ => Ok(()),
    }
}

/// One active residual of one row: its value and q (dr/dbeta = -q).
#[derive(Clone, Debug, PartialEq)]
pub struct Hinge {
    pub row: usize,
    pub r: f64,
    pub q: Vec<f64>,
}

/// The link's and the polygon's bounding boxes are more than `margin` apart: most links,
/// skipped before the exact test.
fn apart(poly: &[[f64; 2]], a: [f64; 2], b: [f64; 2], margin: f64) -> bool {
    (0..2).any(|d| {
        let (lo, hi) = (a[d].min(b[d]), a[d].max(b[d]));
        let plo = poly.iter().map(|v| v[d]).fold(f64::INFINITY, f64::min);
        let phi = poly.iter().map(|v| v[d]).fold(f64::NEG_INFINITY, f64::max);
        lo > phi + margin || hi < plo - margin
    })
}

impl ClearanceTerm {
    /// The active residuals of one row (index `row`) with pose `beta` for target `x`, each
    /// scaled by c = weight / `length_scale`, appended to `out`.
    pub fn hinges(
        &self,
        links: &[f64],
        length_scale: f64,
        row: usize,
        x: [f64; 2],
        beta: &[f64],
        out: &mut Vec<Hinge>,
    ) {
        let c = self.weight / length_scale;
        let p = crate::arm::forward(links, beta);
        let n = links.len();
        for i in 1..=n {
            for poly in &self.obstacles {
                if apart(poly, p[i - 1], p[i], self.margin) {
                    continue;
                }
                let (d, point, dir) = link_clearance(poly, p[i - 1], p[i]);
                if d < self.margin {
                    // Rotating joint j (j <= i) swings the link's nearest point about p_{j-1}.
                    let grad = (0..n).map(|j| {
                        if j < i {
                            let v = [point[0] - p[j][0], point[1] - p[j][1]];
                            c * (dir[0] * -v[1] + dir[1] * v[0])
                        } else {
                            0.0
                        }
                    });
                    out.push(Hinge {
                        row,
                        r: c * (self.margin - d),
                        q: grad.collect(),
                    });
                }
            }
        }
        self.approach_hinge(c, row, x, &p, out);
        self.limit_hinges(row, beta, out);
    }

    /// Joint k past its limit less [`LIMIT_MARGIN`]: r = w (|beta_k| - l_k + margin), so
    /// dr/dbeta_k = w sign(beta_k).
    fn limit_hinges(&self, row: usize, beta: &[f64], out: &mut Vec<Hinge>) {
        for (k, (&b, &l)) in beta.iter().zip(&self.limits).enumerate() {
            let over = b.abs() - (l - LIMIT_MARGIN);
            if over > 0.0 {
                let mut q = vec![0.0; beta.len()];
                q[k] = -self.weight * b.signum();
                out.push(Hinge {
                    row,
                    r: self.weight * over,
                    q,
                });
            }
        }
    }

    /// F4's residual of a row whose target lies over an obstacle: the drop is
    /// a_n sin(-alpha_n), and turning any joint turns the last link, so every joint's
    /// derivative is -a_n cos(alpha_n) = p_{n-1}.x - p_n.x.
    fn approach_hinge(
        &self,
        c: f64,
        row: usize,
        x: [f64; 2],
        p: &[[f64; 2]],
        out: &mut Vec<Hinge>,
    ) {
        let over = self
            .above
            .iter()
            .any(|a| x[0] >= a.x_lo && x[0] <= a.x_hi && x[1] > a.top);
        let n = p.len() - 1;
        let drop = p[n - 1][1] - p[n][1];
        if over && drop < self.margin {
            out.push(Hinge {
                row,
                r: c * (self.margin - drop),
                q: vec![c * (p[n - 1][0] - p[n][0]); n],
            });
        }
    }
}

/// The clearance residuals' part of JᵀJ: for each, the row q G_s of J (hidden weight
/// (j, c): (Σ_k q_k g_k w2_kj) d_sj ũ_sc; output weight (k, m): q_k g_k h̃_sm), then AᵀA.
pub(crate) fn add_to_gauss_newton(
    net: &Mlp,
    batch: &Batch,
    f: &Forward,
    hinges: &[Hinge],
    jj: &mut DMatrix<f64>,
) {
    if hinges.is_empty() {
        return;
    }
    let (h, n) = (net.hidden(), net.outputs());
    let mut a = DMatrix::zeros(hinges.len(), net.n_params());
    for (i, hg) in hinges.iter().enumerate() {
        let s = hg.row;
        for j in 0..h {
            let w: f64 = (0..n)
                .map(|k| hg.q[k] * batch.gain[k] * net.w2[(k, j)])
                .sum();
            let hv = f.ht[(s, j)];
            let d = w * (1.0 - hv * hv);
            for c in 0..3 {
                a[(i, 3 * j + c)] = d * batch.u[(s, c)];
            }
        }
        for k in 0..n {
            let o = 3 * h + k * (h + 1);
            let qg = hg.q[k] * batch.gain[k];
            for m in 0..=h {
                a[(i, o + m)] = qg * f.ht[(s, m)];
            }
        }
    }
    jj.gemm(1.0, &a.transpose(), &a, 1.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const RECT: [[f64; 2]; 4] = [[2.0, 1.0], [4.0, 1.0], [4.0, 2.5], [2.0, 2.5]];

    /// Distance from q to the rectangle RECT, closed form: the independent reference.
    fn rect_distance(q: [f64; 2]) -> f64 {
        let dx = (2.0 - q[0]).max(0.0).max(q[0] - 4.0);
        let dy = (1.0 - q[1]).max(0.0).max(q[1] - 2.5);
        dx.hypot(dy)
    }

    /// Fine samples of ab: the least distance to RECT and whether one lies strictly inside.
    fn sampled(a: [f64; 2], b: [f64; 2]) -> (f64, bool) {
        let (mut least, mut inside) = (f64::INFINITY, false);
        for k in 0..=20_000 {
            let t = k as f64 / 20_000.0;
            let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            least = least.min(rect_distance(q));
            inside |= q[0] > 2.0 && q[0] < 4.0 && q[1] > 1.0 && q[1] < 2.5;
        }
        (least, inside)
    }

    fn moved(a: [f64; 2], b: [f64; 2], v: [f64; 2], by: f64) -> ([f64; 2], [f64; 2]) {
        (
            [a[0] + by * v[0], a[1] + by * v[1]],
            [b[0] + by * v[0], b[1] + by * v[1]],
        )
    }

    #[test]
    fn signed_distance_inside_outside_and_corner() {
        let (d, g) = signed_distance(&RECT, [3.0, 2.0]);
        assert!((d + 0.5).abs() < 1e-12 && g == [0.0, 1.0], "{d} {g:?}");
        let (d, g) = signed_distance(&RECT, [5.0, 2.0]);
        assert!(
            (d - 1.0).abs() < 1e-12 && (g[0] - 1.0).abs() < 1e-12,
            "{d} {g:?}"
        );
        let (d, _) = signed_distance(&RECT, [5.0, 3.5]);
        assert!((d - 2f64.sqrt()).abs() < 1e-12);
    }

    proptest! {
        /// Apart, the clearance is the distance (against fine sampling, within its resolution); crossing, it is
        /// minus a depth: moving the link that far along the returned direction clears the
        /// rectangle, and 1 % less in any of 16 directions does not.
        #[test]
        fn link_clearance_is_distance_or_separating_depth(
            ax in -1.0f64..7.0, ay in -2.0f64..5.0, bx in -1.0f64..7.0, by in -2.0f64..5.0,
        ) {
            let (a, b) = ([ax, ay], [bx, by]);
            prop_assume!((bx - ax).hypot(by - ay) > 1e-3);
            let (d, point, dir) = link_clearance(&RECT, a, b);
            let (least, inside) = sampled(a, b);
            prop_assert!((dir[0].hypot(dir[1]) - 1.0).abs() < 1e-9);
            if least > 1e-6 {
                // Samples h apart overstate the distance by at most sqrt(d² + (h/2)²) - d
                // (a nearest point halfway between two), and never understate it.
                let h = (bx - ax).hypot(by - ay) / 20_000.0;
                let slack = (d * d + h * h / 4.0).sqrt() - d;
                prop_assert!(d <= least + 1e-12 && least - d <= slack + 1e-12,
                    "d {} sampled {} slack {}", d, least, slack);
                prop_assert!((rect_distance(point) - d).abs() < 1e-9);
            } else if inside {
                prop_assert!(d < 0.0, "crossing, d {}", d);
                let (a2, b2) = moved(a, b, dir, -d + 1e-9);
                prop_assert!(sampled(a2, b2).0 >= 0.0 && !sampled(a2, b2).1);
                for k in 0..16 {
                    let t = k as f64 * std::f64::consts::TAU / 16.0;
                    let (a3, b3) = moved(a, b, [t.cos(), t.sin()], -0.99 * d);
                    prop_assert!(link_clearance(&RECT, a3, b3).0 < 0.0 || sampled(a3, b3).1,
                        "moved {} along {}, clear", -0.99 * d, t);
                }
            }
        }
    }

    fn term() -> ClearanceTerm {
        ClearanceTerm {
            weight: 2.0,
            margin: 0.8,
            obstacles: vec![RECT.to_vec()],
            above: vec![AboveBox {
                x_lo: 2.0,
                x_hi: 4.0,
                top: 2.5,
            }],
            limits: Vec::new(),
        }
    }

    /// Each active residual's q against central differences of its value, over poses of a
    /// 4-link arm that put links beside, near and through the rectangle, and a target over
    /// it; a derivative is compared where the active set is the same on both sides.
    #[test]
    fn hinge_gradients_match_finite_differences() {
        let links = [3.0, 2.5, 2.0, 1.5];
        // Limits the poses below cross (|beta| up to 1.4), so the limit hinges are checked too.
        let t = ClearanceTerm {
            limits: vec![1.2, 1.3, 1.1, 1.25],
            ..term()
        };
        let mut limit_hinges = 0;
        let hinges = |beta: &[f64]| {
            let mut v = Vec::new();
            t.hinges(&links, 2.25, 0, [3.0, 3.0], beta, &mut v);
            v
        };
        let (mut checked, mut kinds) = (0, [0usize; 2]);
        for k in 0..200 {
            let beta: Vec<f64> = (0..4)
                .map(|j| ((k * 7 + j * 13) as f64 * 0.618).sin() * 1.4)
                .collect();
            let hs = hinges(&beta);
            for (idx, h) in hs.iter().enumerate() {
                for j in 0..links.len() {
                    let eps = 1e-6;
                    let (mut up, mut down) = (beta.clone(), beta.clone());
                    up[j] += eps;
                    down[j] -= eps;
                    let (hu, hd) = (hinges(&up), hinges(&down));
                    if hu.len() != hs.len() || hd.len() != hs.len() {
                        continue;
                    }
                    let fd = (hu[idx].r - hd[idx].r) / (2.0 * eps);
                    assert!(
                        (fd + h.q[j]).abs() < 1e-5 * (1.0 + fd.abs()),
                        "pose {beta:?} residual {idx} joint {j}: fd {fd}, -q {}",
                        -h.q[j]
                    );
                    checked += 1;
                }
                kinds[usize::from(h.r > t.weight / 2.25 * t.margin)] += 1;
                limit_hinges += usize::from(h.q.iter().filter(|q| **q != 0.0).count() == 1);
            }
        }
        assert!(checked >= 500, "only {checked} derivatives checked");
        assert!(limit_hinges > 20, "only {limit_hinges} limit hinges");
        assert!(kinds[0] > 0 && kinds[1] > 0, "near and crossing: {kinds:?}");
    }

    /// A joint past its limit less the margin gives one residual, on that joint alone,
    /// pushing it back; inside, none.
    #[test]
    fn a_joint_past_its_limit_is_pushed_back() {
        let t = ClearanceTerm {
            limits: vec![1.0, 1.0],
            ..term()
        };
        let links = [1.0, 1.0];
        let mut v = Vec::new();
        // Far from the rectangle, along -x then bent: joint 2 at -1.3 (limit 1).
        let beta = [std::f64::consts::PI - 0.2, -1.3];
        let only_limits = ClearanceTerm {
            obstacles: Vec::new(),
            above: Vec::new(),
            ..t.clone()
        };
        only_limits.hinges(&links, 1.0, 5, [-2.0, 0.0], &beta, &mut v);
        // Joint 1 (pi - 0.2) and joint 2 (-1.3) are both past 1 - margin.
        assert_eq!(v.len(), 2, "{v:?}");
        let want = t.weight * (1.3 - (1.0 - LIMIT_MARGIN));
        assert!((v[1].r - want).abs() < 1e-12 && v[1].row == 5);
        assert_eq!(
            v[1].q,
            vec![0.0, t.weight],
            "dr/dbeta_2 = -w: back towards 0"
        );
        v.clear();
        only_limits.hinges(&links, 1.0, 5, [-2.0, 0.0], &[0.9, -0.9], &mut v);
        assert!(v.is_empty(), "{v:?}");
    }

    /// A pose that keeps the margin everywhere has no residual; over the obstacle a last
    /// link pointing up has one.
    #[test]
    fn hinges_only_where_the_margin_is_broken() {
        let t = term();
        let links = [1.0, 1.0];
        let mut v = Vec::new();
        // Straight along -x: far from the rectangle, target not over it.
        t.hinges(
            &links,
            1.0,
            3,
            [-2.0, 0.0],
            &[std::f64::consts::PI, 0.0],
            &mut v,
        );
        assert!(v.is_empty(), "{v:?}");
        // Up the y axis to (0, 2), then along +x to (1, 2)... the target given as over it.
        t.hinges(
            &links,
            1.0,
            3,
            [3.0, 3.0],
            &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2],
            &mut v,
        );
        assert_eq!(v.len(), 1, "{v:?}");
        assert_eq!(v[0].row, 3);
        assert!(
            (v[0].r - 2.0 * 0.8).abs() < 1e-12,
            "drop 0 under margin 0.8: {}",
            v[0].r
        );
    }
}
