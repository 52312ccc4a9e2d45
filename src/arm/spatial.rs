//! Kinematics of a spatial serial chain in f64 (SPEC 11), for evaluation, the checks and
//! the solver: T_i = T_{i-1} · O_i · Rz(q_i) in the chain's normal form, where each joint
//! turns about its own z. The sampler's f32 twin is `sampling::spatial::kernel::fk`.

use super::frame::Frame;

/// The moving part of a chain: each joint's origin (normal form), the fixed transform to
/// the tip link, and the tool point in the tip frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialArm {
    pub origins: Vec<Frame>,
    pub tip: Frame,
    pub tool: [f64; 3],
}

impl SpatialArm {
    pub fn n(&self) -> usize {
        self.origins.len()
    }

    /// T_1..T_n, then the tip link's frame.
    pub fn frames(&self, q: &[f64]) -> Vec<Frame> {
        let mut t = Frame::IDENTITY;
        let mut out = Vec::with_capacity(self.n() + 1);
        for (o, &qi) in self.origins.iter().zip(q) {
            t = t.then(o).then(&Frame::rot_z(qi));
            out.push(t);
        }
        out.push(t.then(&self.tip));
        out
    }

    /// The capsules' points: p_0 (the base origin), p_1..p_n (the joint origins), and the
    /// end point e (the tool point). Capsule k runs from point k to point k + 1.
    pub fn points(&self, q: &[f64]) -> Vec<[f64; 3]> {
        let frames = self.frames(q);
        let mut pts = Vec::with_capacity(self.n() + 2);
        pts.push([0.0; 3]);
        pts.extend(frames[..self.n()].iter().map(|f| f.t));
        pts.push(frames[self.n()].apply(self.tool));
        pts
    }

    pub fn end_point(&self, q: &[f64]) -> [f64; 3] {
        *self.points(q).last().expect("n + 2 points")
    }

    /// Upper bound of the end point's distance from p_1: the summed lengths of the rigid
    /// pieces between consecutive points, from p_1 on.
    pub fn reach_from_first_joint(&self) -> f64 {
        let q = vec![0.0; self.n()];
        let p = self.points(&q);
        p.windows(2).skip(1).map(|w| dist(w[0], w[1])).sum()
    }
}

pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl SpatialArm {
    /// The end point's derivative by each joint: the joint's axis (its frame's z, in the
    /// normal form) crossed with the lever from the joint's origin to the end point.
    pub fn end_jacobian(&self, q: &[f64]) -> Vec<[f64; 3]> {
        let frames = self.frames(q);
        let e = frames[self.n()].apply(self.tool);
        frames[..self.n()]
            .iter()
            .map(|f| {
                let (z, p) = (f.axis(2), f.t);
                let r = [e[0] - p[0], e[1] - p[1], e[2] - p[2]];
                [
                    z[1] * r[2] - z[2] * r[1],
                    z[2] * r[0] - z[0] * r[2],
                    z[0] * r[1] - z[1] * r[0],
                ]
            })
            .collect()
    }

    /// Damped least squares from `q` towards an end point at `target`, every joint kept in
    /// [lo, hi]: at most `steps` steps, stopping within `tolerance`. For aiming repair's
    /// draws, not for exact solutions.
    pub fn reach_within(
        &self,
        lo: &[f64],
        hi: &[f64],
        q: &[f64],
        target: [f64; 3],
        lambda: f64,
        tolerance: f64,
        steps: usize,
    ) -> Vec<f64> {
        use nalgebra::{Matrix3, Vector3};
        let mut b = q.to_vec();
        for _ in 0..steps {
            let e = self.end_point(&b);
            let err = Vector3::new(target[0] - e[0], target[1] - e[1], target[2] - e[2]);
            if err.norm() < tolerance {
                break;
            }
            let j = self.end_jacobian(&b);
            // (J J^T + lambda^2 I) w = err, then step = J^T w.
            let mut a = Matrix3::identity() * (lambda * lambda);
            for g in &j {
                let v = Vector3::from(*g);
                a += v * v.transpose();
            }
            let Some(w) = a.try_inverse().map(|inv| inv * err) else {
                break;
            };
            for (i, g) in j.iter().enumerate() {
                b[i] = (b[i] + Vector3::from(*g).dot(&w)).clamp(lo[i], hi[i]);
            }
        }
        b
    }
}
