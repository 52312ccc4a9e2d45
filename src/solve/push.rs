//! The solver's readjustments, on the stack and without allocation (they run for every
//! target): damped least squares to the target, and the feasibility-aware variant whose
//! null-space motion pushes the arm clear of what [`Penalty`] counts while the end point
//! stays on the target.

use super::penalty::{Penalty, Points};
use crate::check::Checker;
use crate::scenario::MAX_LINKS;

/// Exact: the end point within this of the target (f64 forward kinematics).
pub const EXACT: f64 = 1e-9;
/// Damping of the end-point task, length units (as `readjust.rs`).
const LAMBDA: f64 = 1.0;
/// Largest null-space motion of any joint in one step, radians.
const MAX_PUSH: f64 = 0.05;
/// The push gives up after this many steps without lowering the penalty by [`STALL_GAIN`].
const STALL_STEPS: usize = 12;
const STALL_GAIN: f64 = 1e-3;
/// Plain steps after the push, to land exactly on the target.
const POLISH: usize = 30;

/// Where a readjustment ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Reached {
    pub beta: Vec<f64>,
    /// Distance from the end point to the target.
    pub error: f64,
    /// Exact and breaking no rule of the checker.
    pub feasible: bool,
    pub iterations: usize,
    /// Whether the null-space motion was used (false: plain damped least squares).
    pub pushed: bool,
}

/// Forward kinematics into `p` (p_0..p_n); returns n.
pub fn forward(links: &[f64], beta: &[f64], p: &mut Points) -> usize {
    let (mut x, mut y, mut alpha) = (0.0f64, 0.0f64, 0.0f64);
    p[0] = [0.0, 0.0];
    for (i, (a, b)) in links.iter().zip(beta).enumerate() {
        alpha += b;
        let (s, c) = alpha.sin_cos();
        x += a * c;
        y += a * s;
        p[i + 1] = [x, y];
    }
    links.len()
}

/// The readjustment of one pose towards one target.
pub struct Readjuster<'a> {
    pub penalty: &'a Penalty,
    pub checker: &'a Checker,
}

impl Readjuster<'_> {
    /// From `start`, at most `budget` steps: each the damped least-squares step to the
    /// target, plus (when `push`) the penalty's descent projected into the end-point task's
    /// null space. Stops at the first exact pose the checker finds feasible.
    pub fn reach(&self, start: &[f64], target: [f64; 2], budget: usize, push: bool) -> Reached {
        let n = start.len();
        let mut beta = [0.0f64; MAX_LINKS];
        beta[..n].copy_from_slice(start);
        let mut it = 0;
        let mut pushed = false;
        if push {
            let (done, steps) = self.descend(&mut beta[..n], target, budget, &mut pushed);
            it = steps;
            if let Some(error) = done {
                return self.done(&beta[..n], error, true, it, pushed);
            }
        }
        // Plain damped least squares to finish: the push keeps the end point only to first
        // order, so a pose it leaves (stalled, or out of steps) is brought onto the target.
        let polish = if push { POLISH } else { budget };
        let (done, steps) = self.descend_plain(&mut beta[..n], target, polish);
        let error = done.unwrap_or_else(|| self.error(&beta[..n], target));
        let feasible = error < EXACT && self.checker.violations(&beta[..n]).is_empty();
        self.done(&beta[..n], error, feasible, it + steps, pushed)
    }

    /// From `start`, a null-space motion towards `rest` (at most `max_pull` radians per
    /// joint), then plain steps onto the target: a warm start that does not drift from the
    /// posture `rest` stands for (the network's, along a path).
    pub fn toward(&self, start: &[f64], target: [f64; 2], rest: &[f64], max_pull: f64) -> Reached {
        let (links, limits) = (self.penalty.links(), self.penalty.limits());
        let n = start.len();
        let mut beta = [0.0f64; MAX_LINKS];
        beta[..n].copy_from_slice(start);
        let mut p: Points = [[0.0; 2]; MAX_LINKS + 1];
        forward(links, &beta[..n], &mut p);
        let mut g = [0.0f64; MAX_LINKS];
        for i in 0..n {
            g[i] = beta[i] - rest[i];
        }
        let gn = Task::at(&p, n).null(&g[..n]);
        let top = gn[..n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let alpha = if top > max_pull { max_pull / top } else { 1.0 };
        for i in 0..n {
            beta[i] = (beta[i] - alpha * gn[i]).clamp(-limits[i], limits[i]);
        }
        let (done, steps) = self.descend_plain(&mut beta[..n], target, POLISH);
        let error = done.unwrap_or_else(|| self.error(&beta[..n], target));
        let feasible = error < EXACT && self.checker.violations(&beta[..n]).is_empty();
        self.done(&beta[..n], error, feasible, steps + 1, false)
    }

    fn error(&self, beta: &[f64], target: [f64; 2]) -> f64 {
        let mut p: Points = [[0.0; 2]; MAX_LINKS + 1];
        let n = forward(self.penalty.links(), beta, &mut p);
        (target[0] - p[n][0]).hypot(target[1] - p[n][1])
    }

    /// Pushed steps until a feasible exact pose (its error returned), a stall or `budget`.
    fn descend(
        &self,
        beta: &mut [f64],
        target: [f64; 2],
        budget: usize,
        pushed: &mut bool,
    ) -> (Option<f64>, usize) {
        let (links, limits) = (self.penalty.links(), self.penalty.limits());
        let n = beta.len();
        let mut p: Points = [[0.0; 2]; MAX_LINKS + 1];
        let mut grad = [0.0f64; MAX_LINKS];
        let (mut best_phi, mut stalled) = (f64::INFINITY, 0);
        for it in 0..budget {
            forward(links, beta, &mut p);
            let e = [target[0] - p[n][0], target[1] - p[n][1]];
            let error = e[0].hypot(e[1]);
            if error < EXACT && self.checker.violations(beta).is_empty() {
                return (Some(error), it);
            }
            let phi = self.penalty.evaluate(beta, &p, &mut grad[..n]);
            if phi == 0.0 && error < EXACT {
                // Exact and clear of every margin, yet the checker objects: nothing to push.
                return (None, it);
            }
            // A push that no longer gains is in a local minimum: another start does better.
            if phi == 0.0 || phi < best_phi * (1.0 - STALL_GAIN) {
                (best_phi, stalled) = (phi, 0);
            } else {
                stalled += 1;
                if stalled > STALL_STEPS {
                    return (None, it);
                }
            }
            *pushed |= phi > 0.0;
            let step = step(&p, n, e, phi, &grad[..n]);
            for i in 0..n {
                beta[i] = (beta[i] + step[i]).clamp(-limits[i], limits[i]);
            }
        }
        (None, budget)
    }

    /// Plain damped least-squares steps until exact (its error returned) or `budget`.
    fn descend_plain(
        &self,
        beta: &mut [f64],
        target: [f64; 2],
        budget: usize,
    ) -> (Option<f64>, usize) {
        let (links, limits) = (self.penalty.links(), self.penalty.limits());
        let n = beta.len();
        let mut p: Points = [[0.0; 2]; MAX_LINKS + 1];
        for it in 0..=budget {
            forward(links, beta, &mut p);
            let e = [target[0] - p[n][0], target[1] - p[n][1]];
            let error = e[0].hypot(e[1]);
            if error < EXACT {
                return (Some(error), it);
            }
            if it == budget {
                break;
            }
            let step = Task::at(&p, n).dls(e);
            for i in 0..n {
                beta[i] = (beta[i] + step[i]).clamp(-limits[i], limits[i]);
            }
        }
        (None, budget)
    }

    fn done(
        &self,
        beta: &[f64],
        error: f64,
        feasible: bool,
        iterations: usize,
        pushed: bool,
    ) -> Reached {
        Reached {
            beta: beta.to_vec(),
            error,
            feasible,
            iterations,
            pushed,
        }
    }
}

/// The end point's Jacobian (J's column i: rotating joint i swings the end point about
/// p_i) and the solve with J Jᵀ + λ² I.
struct Task {
    jac: [[f64; 2]; MAX_LINKS],
    n: usize,
    a: f64,
    b: f64,
    d: f64,
    det: f64,
}

impl Task {
    fn at(p: &Points, n: usize) -> Self {
        let mut jac = [[0.0f64; 2]; MAX_LINKS];
        for i in 0..n {
            jac[i] = [-(p[n][1] - p[i][1]), p[n][0] - p[i][0]];
        }
        let (mut a, mut b, mut d) = (LAMBDA * LAMBDA, 0.0, LAMBDA * LAMBDA);
        for g in &jac[..n] {
            a += g[0] * g[0];
            b += g[0] * g[1];
            d += g[1] * g[1];
        }
        Self {
            jac,
            n,
            a,
            b,
            d,
            det: a * d - b * b,
        }
    }

    /// (J Jᵀ + λ² I)⁻¹ v
    fn solve(&self, v: [f64; 2]) -> [f64; 2] {
        let (a, b, d) = (self.a, self.b, self.d);
        [
            (d * v[0] - b * v[1]) / self.det,
            (a * v[1] - b * v[0]) / self.det,
        ]
    }

    /// Jᵀ (J Jᵀ + λ² I)⁻¹ e: the damped least-squares step for the end-point error e.
    fn dls(&self, e: [f64; 2]) -> [f64; MAX_LINKS] {
        let w = self.solve(e);
        let mut out = [0.0f64; MAX_LINKS];
        for i in 0..self.n {
            out[i] = self.jac[i][0] * w[0] + self.jac[i][1] * w[1];
        }
        out
    }

    /// g - Jᵀ (J Jᵀ + λ² I)⁻¹ J g: the part of a joint motion g that leaves the end point.
    fn null(&self, g: &[f64]) -> [f64; MAX_LINKS] {
        let mut jg = [0.0f64; 2];
        for i in 0..self.n {
            jg[0] += self.jac[i][0] * g[i];
            jg[1] += self.jac[i][1] * g[i];
        }
        let u = self.solve(jg);
        let mut out = [0.0f64; MAX_LINKS];
        for i in 0..self.n {
            out[i] = g[i] - (self.jac[i][0] * u[0] + self.jac[i][1] * u[1]);
        }
        out
    }
}

/// One step: the damped least-squares step for the end-point error `e`, plus, where the
/// penalty `phi` is positive, its gradient's null-space part scaled to the Gauss-Newton
/// step that would zero the hinges (at most [`MAX_PUSH`] per joint).
fn step(p: &Points, n: usize, e: [f64; 2], phi: f64, grad: &[f64]) -> [f64; MAX_LINKS] {
    let task = Task::at(p, n);
    let mut out = task.dls(e);
    if phi > 0.0 {
        let gn = task.null(grad);
        let dot: f64 = (0..n).map(|i| grad[i] * gn[i]).sum();
        let top = gn[..n].iter().fold(0.0f64, |m, g| m.max(g.abs()));
        if dot > 0.0 && top > 0.0 {
            let alpha = (2.0 * phi / dot).min(MAX_PUSH / top);
            for i in 0..n {
                out[i] -= alpha * gn[i];
            }
        }
    }
    out
}
