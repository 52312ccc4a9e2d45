//! Property tests of the capsule distances (`geometry::capsule`) against an independent
//! reference: each distance as the minimum over the segment's parameter of a point's
//! distance, a convex function of it, found by ternary search in f64. The f32 instance (the
//! sampler's) is held to the f64 one within f32's precision.

use preselect::geometry::capsule::{
    capsule_meets_box, point_box_dist2, point_seg_dist2, seg_seg_dist2, segment_meets_box,
};
use proptest::prelude::*;

type V = [f64; 3];

/// min over t in [0, 1] of f(t), f convex.
fn ternary(f: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let (a, b) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if f(a) < f(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    f(0.0).min(f(1.0)).min(f((lo + hi) / 2.0))
}

fn at(a: V, b: V, t: f64) -> V {
    std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
}

fn norm(a: V) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Point to segment: the distance to the segment's points, minimised over t.
fn ref_point_seg(p: V, a: V, b: V) -> f64 {
    ternary(|t| {
        let x = at(a, b, t);
        norm([p[0] - x[0], p[1] - x[1], p[2] - x[2]])
    })
}

fn ref_seg_seg(p1: V, q1: V, p2: V, q2: V) -> f64 {
    ternary(|s| ref_point_seg(at(p1, q1, s), p2, q2))
}

fn ref_seg_box(a: V, b: V, lo: V, hi: V) -> f64 {
    ternary(|t| {
        let x = at(a, b, t);
        let g: V = std::array::from_fn(|k| x[k] - x[k].clamp(lo[k], hi[k]));
        norm(g)
    })
}

fn point() -> impl Strategy<Value = V> {
    prop::array::uniform3(-1.0f64..1.0)
}

/// Mostly ordinary segments, some of zero length, some parallel to an axis.
fn segment() -> impl Strategy<Value = (V, V)> {
    prop_oneof![
        6 => (point(), point()),
        1 => point().prop_map(|p| (p, p)),
        1 => (point(), 0usize..3, -1.0f64..1.0).prop_map(|(p, k, d)| {
            let mut q = p;
            q[k] += d;
            (p, q)
        }),
    ]
}

fn cuboid() -> impl Strategy<Value = (V, V)> {
    (point(), prop::array::uniform3(0.01f64..0.8)).prop_map(|(c, h)| {
        (
            std::array::from_fn(|k| c[k] - h[k]),
            std::array::from_fn(|k| c[k] + h[k]),
        )
    })
}

fn f32s(v: V) -> [f32; 3] {
    v.map(|x| x as f32)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn segment_distances_are_the_references(s1 in segment(), s2 in segment()) {
        let d = seg_seg_dist2(s1.0, s1.1, s2.0, s2.1).sqrt();
        let r = ref_seg_seg(s1.0, s1.1, s2.0, s2.1);
        prop_assert!((d - r).abs() <= 1e-9, "f64 {d} against {r}");
        // Squared distances of points within 3 of each other: f32's rounding, a few ulps of 10.
        let d32 = seg_seg_dist2(f32s(s1.0), f32s(s1.1), f32s(s2.0), f32s(s2.1)) as f64;
        prop_assert!((d32 - r * r).abs() <= 4e-6, "f32 {d32} against {}", r * r);
    }

    #[test]
    fn point_distances_are_the_references(p in point(), s in segment(), b in cuboid()) {
        let d = point_seg_dist2(p, s.0, s.1).sqrt();
        prop_assert!((d - ref_point_seg(p, s.0, s.1)).abs() <= 1e-9);
        let g: V = std::array::from_fn(|k| p[k] - p[k].clamp(b.0[k], b.1[k]));
        prop_assert!((point_box_dist2(p, b.0, b.1).sqrt() - norm(g)).abs() <= 1e-12);
    }

    #[test]
    fn a_capsule_meets_a_box_exactly_when_the_reference_says(
        s in segment(),
        b in cuboid(),
        r in 0.0f64..0.5,
    ) {
        let d = ref_seg_box(s.0, s.1, b.0, b.1);
        // Away from the boundary (the reference's own error), both precisions agree with it.
        prop_assume!((d - r).abs() > 1e-6);
        prop_assert_eq!(capsule_meets_box(s.0, s.1, r, b.0, b.1), d < r, "distance {} radius {}", d, r);
        prop_assume!((d - r).abs() > 1e-4);
        prop_assert_eq!(
            capsule_meets_box(f32s(s.0), f32s(s.1), r as f32, f32s(b.0), f32s(b.1)),
            d < r
        );
    }

    #[test]
    fn a_segment_meets_a_box_exactly_when_it_touches_it(s in segment(), b in cuboid()) {
        let d = ref_seg_box(s.0, s.1, b.0, b.1);
        prop_assume!(d == 0.0 || d > 1e-7);
        prop_assert_eq!(segment_meets_box(s.0, s.1, b.0, b.1), d == 0.0, "distance {}", d);
    }
}
