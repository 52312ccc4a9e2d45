//! Rigid transforms in f64, for reading a chain and for its exact kinematics.

/// x -> r x + t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
}

impl Frame {
    pub const IDENTITY: Frame = Frame {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    /// URDF's origin: translate by xyz, rotate by roll about x, pitch about y, yaw about z
    /// (fixed axes), so R = Rz(yaw) Ry(pitch) Rx(roll).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let (sr, cr) = rpy[0].sin_cos();
        let (sp, cp) = rpy[1].sin_cos();
        let (sy, cy) = rpy[2].sin_cos();
        Frame {
            r: [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ],
            t: xyz,
        }
    }

    /// A rotation taking z onto the unit vector `a` (the identity for z itself), so a turn
    /// about `a` is this, a turn about z, and this undone.
    pub fn z_onto(a: [f64; 3]) -> Self {
        let [x, y, z] = a;
        if z > 1.0 - 1e-15 {
            return Self::IDENTITY;
        }
        if z < -1.0 + 1e-15 {
            // Half a turn about x.
            return Frame {
                r: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
                t: [0.0; 3],
            };
        }
        // Rodrigues about k = z x a / |z x a|, by the angle whose cosine is z.
        let s = (x * x + y * y).sqrt();
        let (kx, ky) = (-y / s, x / s);
        let (c, v) = (z, 1.0 - z);
        Frame {
            r: [
                [c + kx * kx * v, kx * ky * v, ky * s],
                [kx * ky * v, c + ky * ky * v, -kx * s],
                [-ky * s, kx * s, c],
            ],
            t: [0.0; 3],
        }
    }

    /// A turn by `q` about z.
    pub fn rot_z(q: f64) -> Self {
        let (s, c) = q.sin_cos();
        Frame {
            r: [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
            t: [0.0; 3],
        }
    }

    /// `self` then `o` in `self`'s frame: x -> self(o(x)).
    pub fn then(&self, o: &Frame) -> Frame {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| self.r[i][k] * o.r[k][j]).sum();
            }
        }
        Frame {
            r,
            t: self.apply(o.t),
        }
    }

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| (0..3).map(|k| self.r[i][k] * p[k]).sum::<f64>() + self.t[i])
    }

    pub fn inverse(&self) -> Frame {
        let rt: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| self.r[j][i]));
        let t = std::array::from_fn(|i| -(0..3).map(|k| rt[i][k] * self.t[k]).sum::<f64>());
        Frame { r: rt, t }
    }

    /// Column `j` of the rotation (the frame's axis j in its parent).
    pub fn axis(&self, j: usize) -> [f64; 3] {
        [self.r[0][j], self.r[1][j], self.r[2][j]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-14)
    }

    #[test]
    fn z_onto_takes_z_to_the_axis_and_stays_a_rotation() {
        for a in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.6, 0.0, 0.8],
            [0.48, -0.6, 0.64],
        ] {
            let f = Frame::z_onto(a);
            assert!(close(f.axis(2), a), "{a:?}: {:?}", f.axis(2));
            let id = f.then(&f.inverse());
            for i in 0..3 {
                assert!(
                    close(id.r[i], Frame::IDENTITY.r[i]),
                    "{a:?} not orthonormal"
                );
            }
        }
    }

    #[test]
    fn rpy_is_yaw_after_pitch_after_roll() {
        let (r, p, y) = (0.3, -0.7, 1.1);
        let f = Frame::from_xyz_rpy([0.0; 3], [r, p, y]);
        let rx = Frame::from_xyz_rpy([0.0; 3], [r, 0.0, 0.0]);
        let ry = Frame::from_xyz_rpy([0.0; 3], [0.0, p, 0.0]);
        let rz = Frame::rot_z(y);
        let g = rz.then(&ry).then(&rx);
        for i in 0..3 {
            assert!(close(f.r[i], g.r[i]));
        }
        // Roll alone turns y towards z.
        assert!(close(rx.apply([0.0, 1.0, 0.0]), [0.0, r.cos(), r.sin()]));
    }
}
