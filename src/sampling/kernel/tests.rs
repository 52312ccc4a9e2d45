use super::*;
use crate::scenario::{Obstacle, builtin};

/// A triangle and a pentagon: the kernel's padded edge table gives every verdict and
/// fitness that the polygons' own edges give, computed here without the table.
#[test]
fn padded_polygons_change_no_verdict() {
    let mut s = builtin("obstacle-fine").expect("built-in");
    s.obstacles = vec![
        Obstacle {
            rect: None,
            polygon: Some(vec![[10.0, 30.0], [50.0, 30.0], [30.0, 70.0]]),
        },
        Obstacle {
            rect: None,
            polygon: Some(vec![
                [-40.0, 60.0],
                [-20.0, 55.0],
                [-10.0, 70.0],
                [-25.0, 85.0],
                [-45.0, 75.0],
            ]),
        },
    ];
    s.validate().expect("a valid scenario");
    let grid = Grid::new(&s);
    let p = Params::new(&s, &grid, 5);
    assert_eq!(p.poly_edges, 5);
    assert_eq!(p.polygon(0).len(), 5);
    assert_eq!(p.polygon(0)[3], p.polygon(0)[2]);
    assert_eq!(p.polygon(0)[4], p.polygon(0)[2]);
    let own: Vec<Vec<Edge>> = s.polygons().iter().map(|v| Edge::polygon(v)).collect();
    assert_eq!(own[0].len(), 3);
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    let n = p.n();
    let mut seen = std::collections::HashMap::new();
    for i in 0..200_000u64 {
        let o = evaluate(&p, 0, i, Source::Limits, &active, &[]);
        *seen.entry(o.verdict).or_insert(0) += 1;
        if matches!(o.verdict, Verdict::Area | Verdict::Approach) {
            continue;
        }
        let pt = |i: usize| joint(&o.pose, i);
        let obstacle = own.iter().any(|e| {
            (0..=n).any(|i| point_in_convex_polygon(pt(i), e))
                || (0..n).any(|i| segment_meets_polygon(pt(i), pt(i + 1), e))
        });
        assert_eq!(o.verdict == Verdict::Obstacle, obstacle, "sample {i}");
        if o.verdict == Verdict::Feasible {
            let d = |q: P2| {
                own.iter()
                    .flatten()
                    .map(|e| crate::geometry::distance_to_segment(q, e))
                    .fold(f32::INFINITY, f32::min)
            };
            let sum: f32 = (1..=n).map(|i| d(pt(i))).sum();
            assert_eq!(o.fitness.to_bits(), (p.w_sum * sum).to_bits(), "sample {i}");
        }
    }
    assert!(
        seen.get(&Verdict::Obstacle).is_some_and(|&c| c > 1000),
        "{seen:?}"
    );
    assert!(
        seen.get(&Verdict::Feasible).is_some_and(|&c| c > 1000),
        "{seen:?}"
    );
}

/// The shader's F3, edge by edge for the whole arm in bit masks, against the
/// reference's joint-by-joint and link-by-link predicates: on every pose (whatever its
/// verdict), and as the verdict of [`evaluate`] wherever it reaches F3.
#[test]
fn arm_meets_polygon_is_the_reference_f3() {
    for name in [
        "obstacle-fine",
        "two-obstacles",
        "five-link",
        "mid-obstacle",
    ] {
        let s = builtin(name).expect("built-in");
        let grid = Grid::new(&s);
        let p = Params::new(&s, &grid, 11);
        let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
        let n = p.n();
        let (mut met, mut reached) = (0, 0);
        for i in 0..100_000u64 {
            let o = evaluate(&p, 0, i, Source::Limits, &active, &[]);
            let pt = |i: usize| joint(&o.pose, i);
            let mut any = false;
            for k in 0..p.n_polygons as usize {
                let e = p.polygon(k);
                let reference = (0..=n).any(|i| point_in_convex_polygon(pt(i), e))
                    || (0..n).any(|i| segment_meets_polygon(pt(i), pt(i + 1), e));
                let fused = arm_meets_polygon(&p, &o.pose, k);
                assert_eq!(fused, reference, "{name}: sample {i}, polygon {k}");
                any |= fused;
            }
            met += any as u32;
            if o.verdict.stage() >= Verdict::Obstacle.stage() {
                reached += 1;
                assert_eq!(any, o.verdict == Verdict::Obstacle, "{name}: sample {i}");
            }
        }
        assert!(
            met > 1000 && reached > 1000,
            "{name}: {met} met, {reached} reached F3"
        );
    }
}

/// Unknown codes are refused, known ones round-trip, a sample passing every test comes
/// last.
#[test]
fn verdict_codes_and_order() {
    for v in Verdict::ORDER {
        assert_eq!(Verdict::from_code(v as u32), Some(v));
    }
    assert_eq!(Verdict::from_code(7), None);
    assert_eq!(Verdict::from_code(u32::MAX), None);
    assert_eq!(Verdict::SelfCrossing.constant_name(), "SELF_CROSSING");
    assert!(Verdict::Area.stage() < Verdict::Obstacle.stage());
    assert_eq!(Verdict::Feasible.stage(), Verdict::ORDER.len() - 1);
}
