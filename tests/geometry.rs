//! The sampler's f32 geometry predicates against exact references: integer coordinates
//! (exact in f32 and in i64) for the boolean predicates, f64 for distances.

use preselect::geometry::{
    Edge, distance_to_polygon, orient, point_in_convex_polygon, segment_meets_polygon,
    segments_intersect,
};
use proptest::prelude::*;

type I2 = (i64, i64);

fn orient_exact(a: I2, b: I2, c: I2) -> i64 {
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

fn on_box(a: I2, b: I2, c: I2) -> bool {
    c.0 >= a.0.min(b.0) && c.0 <= a.0.max(b.0) && c.1 >= a.1.min(b.1) && c.1 <= a.1.max(b.1)
}

/// Closed segments share a point (CLRS 33.1), exactly.
fn intersect_exact(a: I2, b: I2, c: I2, d: I2) -> bool {
    let (d1, d2, d3, d4) = (
        orient_exact(c, d, a),
        orient_exact(c, d, b),
        orient_exact(a, b, c),
        orient_exact(a, b, d),
    );
    if d1.signum() * d2.signum() < 0 && d3.signum() * d4.signum() < 0 {
        return true;
    }
    (d1 == 0 && on_box(c, d, a))
        || (d2 == 0 && on_box(c, d, b))
        || (d3 == 0 && on_box(a, b, c))
        || (d4 == 0 && on_box(a, b, d))
}

fn f(p: I2) -> [f32; 2] {
    [p.0 as f32, p.1 as f32]
}

fn pt() -> impl Strategy<Value = I2> {
    (-40i64..=40, -40i64..=40)
}

/// Convex hull (counter-clockwise, no collinear vertices) of integer points.
fn hull(mut p: Vec<I2>) -> Vec<I2> {
    p.sort();
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut h: Vec<I2> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &I2>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in it {
            while h.len() >= start + 2 && orient_exact(h[h.len() - 2], h[h.len() - 1], q) <= 0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

fn convex_polygon() -> impl Strategy<Value = Vec<I2>> {
    prop::collection::vec(pt(), 3..12)
        .prop_map(hull)
        .prop_filter("a proper polygon", |h| h.len() >= 3)
}

fn edges(v: &[I2]) -> Vec<Edge> {
    let fv: Vec<[f64; 2]> = v.iter().map(|p| [p.0 as f64, p.1 as f64]).collect();
    Edge::polygon(&fv)
}

fn inside_exact(p: I2, v: &[I2]) -> bool {
    (0..v.len()).all(|i| orient_exact(v[i], v[(i + 1) % v.len()], p) >= 0)
}

fn dist_segment_f64(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn orient_is_exact_on_integers(a in pt(), b in pt(), c in pt()) {
        prop_assert_eq!(orient(f(a), f(b), f(c)) as i64, orient_exact(a, b, c));
    }

    #[test]
    fn segments_intersect_matches_exact(a in pt(), b in pt(), c in pt(), d in pt()) {
        prop_assert_eq!(segments_intersect(f(a), f(b), f(c), f(d), 0.0), intersect_exact(a, b, c, d));
        // Symmetric in the two segments and in each segment's direction.
        prop_assert_eq!(segments_intersect(f(c), f(d), f(a), f(b), 0.0), intersect_exact(a, b, c, d));
        prop_assert_eq!(segments_intersect(f(b), f(a), f(d), f(c), 0.0), intersect_exact(a, b, c, d));
    }

    /// Collinear segments on one line: overlap, touch at one end, or stay apart.
    #[test]
    fn collinear_cases(o in pt(), dir in (-3i64..=3, -3i64..=3), s in -10i64..10, l1 in 0i64..8, t in -10i64..10, l2 in 0i64..8) {
        prop_assume!(dir != (0, 0));
        let at = |k: i64| (o.0 + k * dir.0, o.1 + k * dir.1);
        let (a, b, c, d) = (at(s), at(s + l1), at(t), at(t + l2));
        let overlap = s.max(t) <= (s + l1).min(t + l2);
        prop_assert_eq!(intersect_exact(a, b, c, d), overlap);
        prop_assert_eq!(segments_intersect(f(a), f(b), f(c), f(d), 0.0), overlap);
    }

    /// Segments that share an end point always intersect (adjacent links touch).
    #[test]
    fn shared_end_points_intersect(a in pt(), b in pt(), c in pt()) {
        prop_assert!(segments_intersect(f(a), f(b), f(b), f(c), 0.0));
    }

    #[test]
    fn point_in_convex_polygon_matches_exact(v in convex_polygon(), p in pt()) {
        prop_assert_eq!(point_in_convex_polygon(f(p), &edges(&v)), inside_exact(p, &v));
    }

    #[test]
    fn vertices_and_edge_midpoints_count_as_inside(v in convex_polygon(), k in 0usize..12) {
        let e = edges(&v);
        let a = v[k % v.len()];
        prop_assert!(point_in_convex_polygon(f(a), &e));
        let b = v[(k + 1) % v.len()];
        if (a.0 + b.0) % 2 == 0 && (a.1 + b.1) % 2 == 0 {
            prop_assert!(point_in_convex_polygon(f(((a.0 + b.0) / 2, (a.1 + b.1) / 2)), &e));
        }
    }

    #[test]
    fn segment_meets_polygon_matches_exact(v in convex_polygon(), a in pt(), b in pt()) {
        let n = v.len();
        let exact = inside_exact(a, &v) || inside_exact(b, &v) || (0..n).any(|i| intersect_exact(a, b, v[i], v[(i + 1) % n]));
        prop_assert_eq!(segment_meets_polygon(f(a), f(b), &edges(&v)), exact);
    }

    #[test]
    fn distance_to_polygon_matches_f64(v in convex_polygon(), p in (-60.0f64..60.0, -60.0f64..60.0)) {
        let fv: Vec<[f64; 2]> = v.iter().map(|q| [q.0 as f64, q.1 as f64]).collect();
        let q = [p.0 as f32 as f64, p.1 as f32 as f64];
        let n = fv.len();
        let inside = (0..n).all(|i| {
            let (a, b) = (fv[i], fv[(i + 1) % n]);
            (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= 0.0
        });
        let exact = if inside { 0.0 } else { (0..n).map(|i| dist_segment_f64(q, fv[i], fv[(i + 1) % n])).fold(f64::INFINITY, f64::min) };
        let got = distance_to_polygon([q[0] as f32, q[1] as f32], &edges(&v)) as f64;
        // f32 arithmetic on coordinates up to 60: about 1e-5 absolute.
        prop_assert!((got - exact).abs() <= 2e-5 + 1e-6 * exact, "got {got}, exact {exact}");
    }
}

#[test]
fn hand_picked_touching_cases() {
    let s =
        |a: [f32; 2], b: [f32; 2], c: [f32; 2], d: [f32; 2]| segments_intersect(a, b, c, d, 0.0);
    // Crossing.
    assert!(s([0.0, 0.0], [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]));
    // T-junction: an end touches the other segment's interior.
    assert!(s([0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 5.0]));
    // Parallel, apart.
    assert!(!s([0.0, 0.0], [2.0, 0.0], [0.0, 1.0], [2.0, 1.0]));
    // Collinear, disjoint; then touching at one point.
    assert!(!s([0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]));
    assert!(s([0.0, 0.0], [2.0, 0.0], [2.0, 0.0], [3.0, 0.0]));
    // Almost touching: 1e-4 short.
    assert!(!s([0.0, 0.0], [2.0, 0.0], [1.0, 1e-4], [1.0, 5.0]));
    // An orientation epsilon turns a near-touching end point into a touching one.
    let (a, b, c, d) = ([0.0, 0.0], [2.0, 2.0], [1.0, 1.0001], [1.0, 5.0]);
    assert!(!segments_intersect(a, b, c, d, 0.0));
    assert!(segments_intersect(a, b, c, d, 1e-3));
}
