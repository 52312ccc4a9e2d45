//! Forward kinematics of the planar chain (SPEC section 1, paper eq. 1-2); the spatial
//! chain's is [`spatial`], over the rigid transforms of [`frame`].
//!
//! Two precisions: [`forward_f32`] is the sampler's (twin of `fk` in `shaders/arm.wgsl`,
//! using the shared polynomial [`sin_cos`] so CPU and GPU agree bit for bit); [`forward`] is
//! f64 with the standard library's trigonometry, for evaluation and readjustment.

pub mod frame;
pub mod spatial;

/// Positions p_0..p_n (p_0 = origin) for relative joint angles `beta` (radians).
pub fn forward(links: &[f64], beta: &[f64]) -> Vec<[f64; 2]> {
    let mut p = Vec::with_capacity(links.len() + 1);
    let (mut x, mut y, mut alpha) = (0.0f64, 0.0f64, 0.0f64);
    p.push([x, y]);
    for (a, b) in links.iter().zip(beta) {
        alpha += b;
        x += a * alpha.cos();
        y += a * alpha.sin();
        p.push([x, y]);
    }
    p
}

/// End point p_n of [`forward`].
pub fn end_point(links: &[f64], beta: &[f64]) -> [f64; 2] {
    *forward(links, beta).last().expect("an arm has links")
}

/// Jacobian of the end point with respect to each relative angle: d p_n / d beta_i.
pub fn end_jacobian(links: &[f64], beta: &[f64]) -> Vec<[f64; 2]> {
    let p = forward(links, beta);
    let e = p[p.len() - 1];
    // Rotating joint i swings everything after p_{i-1} about p_{i-1}.
    (0..beta.len())
        .map(|i| [-(e[1] - p[i][1]), e[0] - p[i][0]])
        .collect()
}

/// Damped least squares steps towards `target` from `beta`, each angle clamped to
/// [lo_i, hi_i]: the smallest joint motions that move the end point there. Stops within
/// `tolerance` or after `steps`.
pub fn reach_within(
    links: &[f64],
    lo: &[f64],
    hi: &[f64],
    beta: &[f64],
    target: [f64; 2],
    lambda: f64,
    tolerance: f64,
    steps: usize,
) -> Vec<f64> {
    let mut b = beta.to_vec();
    for _ in 0..steps {
        let e = end_point(links, &b);
        let (ex, ey) = (target[0] - e[0], target[1] - e[1]);
        if (ex * ex + ey * ey).sqrt() < tolerance {
            break;
        }
        let j = end_jacobian(links, &b);
        // (J J^T + lambda^2 I) w = e, then step = J^T w.
        let (mut a, mut bb, mut d) = (lambda * lambda, 0.0, lambda * lambda);
        for g in &j {
            a += g[0] * g[0];
            bb += g[0] * g[1];
            d += g[1] * g[1];
        }
        let det = a * d - bb * bb;
        let (wx, wy) = ((d * ex - bb * ey) / det, (a * ey - bb * ex) / det);
        for (i, g) in j.iter().enumerate() {
            b[i] = (b[i] + g[0] * wx + g[1] * wy).clamp(lo[i], hi[i]);
        }
    }
    b
}

// Cody-Waite split of pi/2 (sum exact to ~1e-15) and Cephes minimax polynomials on
// [-pi/4, pi/4]: about 1e-7 absolute error for |a| < 20.
pub const TWO_OVER_PI: f32 = std::f32::consts::FRAC_2_PI;
pub const PIO2_HI: f32 = 1.570_312_5;
pub const PIO2_MID: f32 = 4.837_513e-4;
pub const PIO2_LO: f32 = 7.549_79e-8;
pub const S1: f32 = -1.666_665_5e-1;
pub const S2: f32 = 8.332_161e-3;
pub const S3: f32 = -1.951_529_6e-4;
pub const C1: f32 = 4.166_664_6e-2;
pub const C2: f32 = -1.388_731_6e-3;
pub const C3: f32 = 2.443_315_7e-5;

/// sin and cos of `a` with only +, *, fma and floor, every multiply-add an explicit fma, so
/// that a GPU compiler has nothing to contract and both executors round identically.
#[inline(always)]
pub fn sin_cos(a: f32) -> (f32, f32) {
    sin_cos_by::<Fused>(a)
}

/// How a multiply-add rounds: fused (once, the planar kernel's) or rounded after the
/// multiply and after the add (the spatial kernel's: lavapipe computes WGSL's fma() so, and
/// a plain multiply and add round so everywhere).
pub trait Madd {
    fn madd(a: f32, b: f32, c: f32) -> f32;
}

pub struct Fused;
pub struct Rounded;

impl Madd for Fused {
    #[inline(always)]
    fn madd(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

impl Madd for Rounded {
    #[inline(always)]
    fn madd(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

/// [`sin_cos`] with its multiply-adds rounded as `M` rounds them.
#[inline(always)]
pub fn sin_cos_by<M: Madd>(a: f32) -> (f32, f32) {
    let m = M::madd;
    let k = m(a, TWO_OVER_PI, 0.5).floor();
    let mut r = m(-k, PIO2_HI, a);
    r = m(-k, PIO2_MID, r);
    r = m(-k, PIO2_LO, r);
    let z = r * r;
    let s = m(m(m(S3, z, S2), z, S1), z * r, r);
    let c = m(m(m(C3, z, C2), z, C1), z * z, m(-0.5, z, 1.0));
    match (k as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// f32 forward kinematics of the sampler: fills `px`, `py` with p_1..p_n.
#[inline(always)]
pub fn forward_f32(links: &[f32], beta: &[f32], px: &mut [f32], py: &mut [f32]) {
    let (mut x, mut y, mut alpha) = (0.0f32, 0.0f32, 0.0f32);
    for i in 0..links.len() {
        alpha += beta[i];
        let (s, c) = sin_cos(alpha);
        x = links[i].mul_add(c, x);
        y = links[i].mul_add(s, y);
        px[i] = x;
        py[i] = y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_matches_std_to_2e7() {
        let mut worst = 0.0f64;
        let mut a = -20.0f32;
        while a < 20.0 {
            let (s, c) = sin_cos(a);
            let (es, ec) = (a as f64).sin_cos();
            worst = worst.max((s as f64 - es).abs()).max((c as f64 - ec).abs());
            a += 1.37e-4;
        }
        assert!(worst < 2e-7, "worst abs error {worst}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let links = [25.0, 20.0, 15.0, 10.0];
        let beta = [0.3, -0.7, 1.1, 0.4];
        let j = end_jacobian(&links, &beta);
        for i in 0..4 {
            let (mut bp, mut bm) = (beta, beta);
            bp[i] += 1e-6;
            bm[i] -= 1e-6;
            let (ep, em) = (end_point(&links, &bp), end_point(&links, &bm));
            for d in 0..2 {
                let fd = (ep[d] - em[d]) / 2e-6;
                assert!(
                    (fd - j[i][d]).abs() < 1e-6,
                    "joint {i} dim {d}: {fd} vs {}",
                    j[i][d]
                );
            }
        }
    }
}
