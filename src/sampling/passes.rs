//! The rules of the GPU's passes that are not the kernel's, as scalar Rust (twins of the
//! functions of the same names in `shaders/passes.wgsl`): which key a sample of a draw
//! has (`sample_key`), and pass 1's fused end point and its mark (`end_point`, `mark`),
//! which the shader computes without a pose. The tests hold them to [`super::kernel::evaluate`],
//! so that these rules are checked on machines without an adapter too; the CPU executor
//! uses the same [`active_box`] to pre-test its SIMD lanes.

use super::kernel::{Params, Source};
use super::stream::{angle_from_bits, counter, stream_key, threefry4x32_20};
use super::{Draw, TileBox};
use crate::arm::sin_cos;
use crate::geometry::P2;

/// The key index of sample `v` of a draw, and the tile whose box it draws from (None: the
/// joint limits). Twin of `sample_key`, which derives the same from a dispatch's share of
/// the draw (its `Job`).
pub fn sample_key(draw: &Draw, v: u64) -> (u64, Option<u32>) {
    match *draw {
        Draw::Range { first, .. } => (first.wrapping_add(v), None),
        Draw::Boxes { sources, per_tile } => {
            let per = per_tile as u64;
            let tile = sources[(v / per) as usize];
            (tile as u64 * per + v % per, Some(tile))
        }
    }
}

/// The end point of a sample: `draw_angles` and `fk` fused, no pose kept, for the many
/// samples that land nowhere useful (twin of `end_point`). The same operations as
/// [`super::kernel::evaluate`]'s, so the same bits.
pub fn end_point(p: &Params, stream: u32, index: u64, source: Source) -> P2 {
    let key = stream_key(p.key());
    let (mut x, mut y, mut alpha) = (0.0f32, 0.0f32, 0.0f32);
    let mut bits = [0u32; 4];
    for i in 0..p.n() {
        if i % 4 == 0 {
            bits = threefry4x32_20(counter(index, stream, (i / 4) as u32), key);
        }
        let (center, half) = match source {
            Source::Limits => (0.0, p.limit(i)),
            Source::Box(b) => (b[i][0], b[i][1]),
        };
        alpha += angle_from_bits(bits[i % 4], center, half);
        let (s, c) = sin_cos(alpha);
        x = p.link(i).mul_add(c, x);
        y = p.link(i).mul_add(s, y);
    }
    [x, y]
}

/// Pass 1's mark: does end point `e` fall in an active tile? `tile_of`'s arithmetic,
/// against the active tiles' box first, so that `active` is read only at a tile that
/// exists (twin of `mark`, whose bit is also clear for a trip past the dispatch's samples).
pub fn mark(p: &Params, tile_box: Option<TileBox>, active: &[u32], e: P2) -> bool {
    let Some(b) = tile_box else {
        return false;
    };
    let c = ((e[0] - p.x_min) * p.inv_tile).floor();
    let r = ((e[1] - p.y_min) * p.inv_tile).floor();
    let inside = c >= b.col_lo as f32
        && c <= b.col_hi as f32
        && r >= b.row_lo as f32
        && r <= b.row_hi as f32;
    inside && active[r as usize * p.cols as usize + c as usize] != 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::kernel::{Verdict, evaluate};
    use crate::sampling::{active_box, source};
    use crate::scenario::{Grid, builtin};

    /// Allowed boxes of varied widths around the joint limits' centre, as refinement gives.
    fn boxes(p: &Params, tiles: usize) -> Vec<crate::sampling::JointBox> {
        let n = p.n();
        (0..tiles * n)
            .map(|k| {
                let (t, i) = (k / n, k % n);
                let half = p.limit(i) * [0.2f32, 0.5, 0.9][(t + i) % 3];
                [0.1 * (t % 5) as f32 - 0.2, half, -half, half]
            })
            .collect()
    }

    /// Pass 1 on the CPU against the scalar reference, for draws from the limits and from
    /// boxes past 2^32 keys: the fused end point is the reference pose's, bit for bit, and
    /// the mark is set exactly where the reference passes F2.
    #[test]
    fn end_point_and_mark_match_evaluate() {
        for name in ["obstacle-fine", "free", "five-link", "two-obstacles"] {
            let s = builtin(name).expect("built-in");
            let grid = Grid::new(&s);
            let p = Params::new(&s, &grid, 3);
            let n = p.n();
            let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
            let tile_box = active_box(&active, p.cols);
            let boxes = boxes(&p, grid.len());
            let sources: Vec<u32> = (0..grid.len() as u32).step_by(7).collect();
            let draws = [
                Draw::Range {
                    first: (1 << 32) - 1000,
                    count: 60_000,
                },
                Draw::Boxes {
                    sources: &sources,
                    per_tile: 6_000_000,
                },
            ];
            let mut marked = 0;
            for (d, draw) in draws.iter().enumerate() {
                for v in (0..60_000u64).map(|v| v * 997) {
                    let (index, tile) = sample_key(draw, v);
                    let src = source(tile, &boxes, n);
                    let o = evaluate(&p, d as u32, index, src, &active, &boxes);
                    let e = end_point(&p, d as u32, index, src);
                    let want = [o.pose.px[n - 1], o.pose.py[n - 1]];
                    assert_eq!(e.map(f32::to_bits), want.map(f32::to_bits), "{name} {v}");
                    let m = mark(&p, tile_box, &active, e);
                    assert_eq!(
                        m,
                        o.verdict != Verdict::Area,
                        "{name}: draw {d}, sample {v}"
                    );
                    marked += m as u32;
                }
            }
            assert!(marked > 1000, "{name}: only {marked} marked");
        }
    }

    #[test]
    fn sample_keys_number_boxes_tile_by_tile() {
        let sources = [5u32, 1];
        let draw = Draw::Boxes {
            sources: &sources,
            per_tile: 3,
        };
        let keys: Vec<_> = (0..6).map(|v| sample_key(&draw, v)).collect();
        assert_eq!(
            keys,
            [15, 16, 17, 3, 4, 5].map(|k| (k, Some(if k < 10 { 1 } else { 5 })))
        );
        let range = Draw::Range {
            first: u64::MAX,
            count: 2,
        };
        assert_eq!(sample_key(&range, 1), (0, None));
    }

    #[test]
    fn active_box_holds_every_active_tile() {
        // 4 columns, 3 rows: active (1, 0), (3, 1), (2, 2).
        let mut active = vec![0u32; 12];
        for i in [1, 7, 10] {
            active[i] = 1;
        }
        let b = active_box(&active, 4).expect("some active");
        assert_eq!((b.col_lo, b.col_hi, b.row_lo, b.row_hi), (1, 3, 0, 2));
        assert_eq!(active_box(&[0; 12], 4), None);
    }
}
