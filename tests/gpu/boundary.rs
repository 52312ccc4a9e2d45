//! How far a pose is from a boundary of the kernel's predicates: the GPU parity tests
//! accept a disagreement with the CPU only this close to the predicate it concerns.

use preselect::sampling::kernel::{self, Verdict};
use preselect::sampling::{JointBox, Params};

/// How far (position units; radians for F5, F6) a pose is from flipping the predicate of
/// `stage`, measured on the CPU's f32 pose in f64.
pub fn boundary_distance(
    p: &Params,
    pose: &kernel::Pose,
    stage: Verdict,
    boxes: &[JointBox],
) -> f64 {
    let n = p.n();
    let pt = |i: usize| -> [f64; 2] {
        if i == 0 {
            [0.0, 0.0]
        } else {
            [pose.px[i - 1] as f64, pose.py[i - 1] as f64]
        }
    };
    let seg_dist = |q: [f64; 2], a: [f64; 2], b: [f64; 2]| -> f64 {
        let d = [b[0] - a[0], b[1] - a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((q[0] - a[0] - t * d[0]).powi(2) + (q[1] - a[1] - t * d[1]).powi(2)).sqrt()
    };
    // Two segments change from touching to apart only through an end lying on the other.
    let segs = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| -> f64 {
        seg_dist(a, c, d)
            .min(seg_dist(b, c, d))
            .min(seg_dist(c, a, b))
            .min(seg_dist(d, a, b))
    };
    let edges = |k: usize| {
        p.polygon(k)
            .iter()
            .map(|e| {
                (
                    [e.a[0] as f64, e.a[1] as f64],
                    [e.b[0] as f64, e.b[1] as f64],
                )
            })
            .collect::<Vec<_>>()
    };
    let end = pt(n);
    let mut m = f64::INFINITY;
    match stage {
        Verdict::Area => {
            let side = 1.0 / p.inv_tile as f64;
            for (v, lo) in [(end[0], p.x_min as f64), (end[1], p.y_min as f64)] {
                let u = (v - lo) / side;
                m = m.min((u - u.round()).abs() * side);
            }
        }
        Verdict::Readjust => {
            m = m
                .min((pose.beta[n - 1].abs() - p.f5_min_last).abs() as f64)
                .min((pose.beta[n - 2].abs() - p.f5_max_prev).abs() as f64);
        }
        Verdict::Refine => {
            let tile = kernel::tile_of(p, pose.px[n - 1], pose.py[n - 1]) as usize;
            for i in 0..n {
                let b = boxes[tile * n + i];
                m = m
                    .min((pose.beta[i] - b[2]).abs() as f64)
                    .min((pose.beta[i] - b[3]).abs() as f64);
            }
        }
        Verdict::Approach => {
            for k in 0..p.n_polygons as usize {
                let [lo, hi, top, _] = p.above[k].map(|v| v as f64);
                m = m
                    .min((end[0] - lo).abs())
                    .min((end[0] - hi).abs())
                    .min((end[1] - top).abs())
                    .min((pt(n - 1)[1] - end[1]).abs());
            }
        }
        Verdict::Obstacle => {
            for k in 0..p.n_polygons as usize {
                let es = edges(k);
                for i in 0..=n {
                    for &(a, b) in &es {
                        m = m.min(seg_dist(pt(i), a, b));
                    }
                }
                for i in 0..n {
                    for &(a, b) in &es {
                        m = m.min(segs(pt(i), pt(i + 1), a, b));
                    }
                }
            }
        }
        Verdict::SelfCrossing | Verdict::Feasible => {
            for i in 0..n {
                for j in i + 2..n {
                    m = m.min(segs(pt(i), pt(i + 1), pt(j), pt(j + 1)));
                }
            }
        }
    }
    m
}
