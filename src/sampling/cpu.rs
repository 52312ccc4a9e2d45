//! The CPU executor: the kernel of `kernel.rs` over a batch, 8 samples at a time in f32
//! SIMD (`wide`) for the stream, kinematics and tile index, then the scalar kernel for the
//! few lanes that land in an active tile. Work is split over a rayon pool; results do not
//! depend on the thread count because pools keep a total order.

use super::kernel::{self, JointBox, Params, Pose, Verdict};
use super::passes::{TileBox, active_box};
use super::stream::{THREEFRY_PARITY, THREEFRY_ROT, stream_key};
use super::{BatchResult, Candidate, Draw, SampleBatch, Tables};
use crate::arm::{C1, C2, C3, PIO2_HI, PIO2_LO, PIO2_MID, S1, S2, S3, TWO_OVER_PI};
use crate::scenario::MAX_LINKS;
use rayon::prelude::*;

/// The SIMD lanes reproduce the scalar kernel bit for bit only with hardware fma.
pub const SIMD: bool = cfg!(all(target_feature = "avx2", target_feature = "fma"));
/// 16 lanes where AVX-512 is there: half the instructions for the Threefry rounds.
pub const SIMD16: bool = SIMD && cfg!(target_feature = "avx512f");

/// Samples per rayon task: large enough to amortise, small enough to balance two cores.
const CHUNK: u64 = 1 << 15;

pub struct CpuSampler {
    pool: rayon::ThreadPool,
    threads: usize,
    lanes: usize,
    /// Why this sampler took over from the GPU, until someone reports it.
    fallback: Option<String>,
}

impl CpuSampler {
    /// `threads` = 0: one per core.
    pub fn new(threads: usize) -> Self {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool of plain threads");
        let threads = pool.current_num_threads();
        let lanes = if SIMD16 {
            16
        } else if SIMD {
            8
        } else {
            1
        };
        Self {
            pool,
            threads,
            lanes,
            fallback: None,
        }
    }

    /// A sampler taking over from a GPU that failed for `why`.
    pub fn after_failure(threads: usize, why: String) -> Self {
        Self {
            fallback: Some(why),
            ..Self::new(threads)
        }
    }

    /// Why this sampler took over from the GPU, once.
    pub fn take_fallback(&mut self) -> Option<String> {
        self.fallback.take()
    }

    /// Forces a vector width (16, 8, or 1 for the scalar kernel), for benchmarks; a width
    /// this build cannot run falls back to the next narrower one.
    pub fn with_lanes(mut self, lanes: usize) -> Self {
        self.lanes = match lanes {
            16 if SIMD16 => 16,
            8.. if SIMD => 8,
            _ => 1,
        };
        self
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn lanes(&self) -> usize {
        self.lanes
    }

    /// The thread pool, for other work of the sampling layer (re-evaluating the GPU's
    /// candidates).
    pub fn pool(&self) -> &rayon::ThreadPool {
        &self.pool
    }

    pub fn run(&self, t: &Tables, batch: &SampleBatch) -> BatchResult {
        let n = t.params.n();
        let tiles = t.active.len();
        // Work items: (first key index, count, source box or None for the joint limits).
        let items: Vec<(u64, u64, Option<u32>)> = match batch.draw {
            Draw::Range { first, count } => (0..count.div_ceil(CHUNK))
                .map(|c| (first + c * CHUNK, CHUNK.min(count - c * CHUNK), None))
                .collect(),
            Draw::Boxes { sources, per_tile } => sources
                .iter()
                .flat_map(|&tile| {
                    let per = per_tile as u64;
                    (0..per.div_ceil(CHUNK)).map(move |c| {
                        (
                            tile as u64 * per + c * CHUNK,
                            CHUNK.min(per - c * CHUNK),
                            Some(tile),
                        )
                    })
                })
                .collect(),
        };
        // The SIMD lanes pre-test F2 against it, so only lanes that may be active reach
        // the scalar kernel.
        let active_box = active_box(t.active, t.params.cols);
        let limits: Vec<JointBox> = (0..n).map(|i| [0.0, t.params.limit(i), 0.0, 0.0]).collect();
        // Collect per-chunk results and concatenate once: a rayon reduce would copy the
        // candidate vectors at every level of its tree.
        let parts: Vec<BatchResult> = self.pool.install(|| {
            items
                .par_iter()
                .map(|&(first, count, source)| {
                    let mut acc = BatchResult::empty(tiles);
                    let src = match source {
                        None => &limits[..],
                        Some(tile) => &t.boxes[tile as usize * n..tile as usize * n + n],
                    };
                    match self.lanes {
                        16 => {
                            lanes16::run(t, active_box, batch.stream, first, count, src, &mut acc)
                        }
                        8 => lanes8::run(t, active_box, batch.stream, first, count, src, &mut acc),
                        _ => run_scalar(t, batch.stream, first, count, src, &mut acc),
                    }
                    acc
                })
                .collect()
        });
        BatchResult::concat(parts, tiles)
    }
}

/// Files one sample whose kinematics are known: counts, feasibility, fitness, threshold.
#[inline(always)]
fn file(t: &Tables, stream: u32, index: u64, tile: i32, pose: &Pose, acc: &mut BatchResult) {
    if tile < 0 || t.active[tile as usize] == 0 {
        return;
    }
    let tu = tile as usize;
    acc.landed[tu] += 1;
    if kernel::feasibility(t.params, tile, pose, t.active, t.boxes) != Verdict::Feasible {
        return;
    }
    acc.feasible[tu] += 1;
    let f = kernel::fitness(t.params, pose);
    if f >= t.thresholds[tu] {
        let n = t.params.n();
        acc.candidates.push(Candidate {
            tile: tile as u32,
            fitness: f,
            stream,
            index,
            beta: pose.beta,
            end: [pose.px[n - 1], pose.py[n - 1]],
        });
    }
}

fn run_scalar(
    t: &Tables,
    stream: u32,
    first: u64,
    count: u64,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    let p = t.params;
    let n = p.n();
    let center: Vec<f32> = src.iter().map(|b| b[0]).collect();
    let half: Vec<f32> = src.iter().map(|b| b[1]).collect();
    for index in first..first + count {
        let mut beta = [0.0f32; MAX_LINKS];
        kernel::draw_angles(p.key(), stream, index, &center, &half, &mut beta[..n]);
        let pose = kernel::fk(p, beta);
        let tile = kernel::tile_of(p, pose.px[n - 1], pose.py[n - 1]);
        acc.samples += 1;
        file(t, stream, index, tile, &pose, acc);
    }
}

/// The SIMD sampler for one vector width: `F`, `I`, `U` are wide's f32, i32 and u32 vectors
/// of `W` lanes. Written once, instantiated for AVX2 (8 lanes) and AVX-512 (16).
macro_rules! lanes {
    ($name:ident, $f:ident, $i:ident, $u:ident, $w:expr, $from_int:ident) => {
        pub mod $name {
            use super::*;
            use wide::{$f as F, $i as I, $u as U};
            pub const W: usize = $w;

            trait FromInt {
                fn from_int(v: I) -> F;
            }
            impl FromInt for F {
                #[inline(always)]
                fn from_int(v: I) -> F {
                    F::$from_int(v)
                }
            }

            #[inline(always)]
            fn rotl(x: U, r: u32) -> U {
                (x << r) | (x >> (32 - r))
            }

            /// W lanes of `threefry4x32_20`.
            #[inline(always)]
            pub fn threefry(c: [U; 4], key: [u32; 4]) -> [U; 4] {
                let k4 = THREEFRY_PARITY ^ key[0] ^ key[1] ^ key[2] ^ key[3];
                let ks = [key[0], key[1], key[2], key[3], k4].map(U::splat);
                let mut x: [U; 4] = std::array::from_fn(|i| c[i] + ks[i]);
                for r in 0..20 {
                    let [ra, rb] = THREEFRY_ROT[r % 8];
                    if r % 2 == 0 {
                        x[0] += x[1];
                        x[1] = rotl(x[1], ra) ^ x[0];
                        x[2] += x[3];
                        x[3] = rotl(x[3], rb) ^ x[2];
                    } else {
                        x[0] += x[3];
                        x[3] = rotl(x[3], ra) ^ x[0];
                        x[2] += x[1];
                        x[1] = rotl(x[1], rb) ^ x[2];
                    }
                    if r % 4 == 3 {
                        let q = (r + 1) / 4;
                        for (i, w) in x.iter_mut().enumerate() {
                            *w += ks[(q + i) % 5];
                        }
                        x[3] += U::splat(q as u32);
                    }
                }
                x
            }

            /// W lanes of `angle_from_bits`.
            #[inline(always)]
            fn angle(bits: U, center: F, half: F) -> F {
                let v: I = bytemuck::cast(bits >> 8);
                let v = F::from_int(v - I::splat(1 << 23)) * F::splat(1.0 / (1u32 << 23) as f32);
                v.mul_add(half, center)
            }

            /// W lanes of `arm::sin_cos`, the quadrant chosen by bit operations.
            #[inline(always)]
            pub fn sin_cos(a: F) -> (F, F) {
                let k = a.mul_add(F::splat(TWO_OVER_PI), F::splat(0.5)).floor();
                let nk = -k;
                let mut r = nk.mul_add(F::splat(PIO2_HI), a);
                r = nk.mul_add(F::splat(PIO2_MID), r);
                r = nk.mul_add(F::splat(PIO2_LO), r);
                let z = r * r;
                let s = F::splat(S3)
                    .mul_add(z, F::splat(S2))
                    .mul_add(z, F::splat(S1))
                    .mul_add(z * r, r);
                let c = F::splat(C3)
                    .mul_add(z, F::splat(C2))
                    .mul_add(z, F::splat(C1))
                    .mul_add(z * z, F::splat(-0.5).mul_add(z, F::splat(1.0)));
                let q = k.round_int();
                let swap: F = bytemuck::cast((q & I::splat(1)).simd_eq(I::splat(1)));
                let (s, c) = (swap.bitselect(c, s), swap.bitselect(s, c));
                let sin_sign: F = bytemuck::cast((q & I::splat(2)) << 30);
                let cos_sign: F = bytemuck::cast(((q + I::splat(1)) & I::splat(2)) << 30);
                (s ^ sin_sign, c ^ cos_sign)
            }

            /// What every trip of [`run`] reads, splat over the lanes: the stream key, and
            /// per joint the angles' centre and half range and the link's length.
            struct Arm {
                n: usize,
                key: [u32; 4],
                center: [F; MAX_LINKS],
                half: [F; MAX_LINKS],
                links: [F; MAX_LINKS],
            }

            /// W lanes' poses: the angles, and the points p_1..p_n.
            struct Poses {
                beta: [F; MAX_LINKS],
                px: [F; MAX_LINKS],
                py: [F; MAX_LINKS],
            }

            impl Arm {
                fn new(p: &Params, src: &[JointBox]) -> Self {
                    let n = p.n();
                    let splat = |f: &dyn Fn(usize) -> f32| -> [F; MAX_LINKS] {
                        std::array::from_fn(|i| F::splat(if i < n { f(i) } else { 0.0 }))
                    };
                    Self {
                        n,
                        key: stream_key(p.key()),
                        center: splat(&|i| src[i][0]),
                        half: splat(&|i| src[i][1]),
                        links: splat(&|i| p.link(i)),
                    }
                }

                /// W lanes of `draw_angles` then `fk`, for the key indices (lo, hi) of
                /// `stream`, into `out`; returns the end points.
                #[inline(always)]
                fn draw(&self, lo: U, hi: U, stream: u32, out: &mut Poses) -> (F, F) {
                    let n = self.n;
                    for b in 0..n.div_ceil(4) {
                        let r = threefry([lo, hi, U::splat(stream), U::splat(b as u32)], self.key);
                        for l in 0..4 {
                            let i = b * 4 + l;
                            if i < n {
                                out.beta[i] = angle(r[l], self.center[i], self.half[i]);
                            }
                        }
                    }
                    let zero = F::splat(0.0);
                    let (mut x, mut y, mut alpha) = (zero, zero, zero);
                    for i in 0..n {
                        alpha += out.beta[i];
                        let (s, c) = sin_cos(alpha);
                        x = self.links[i].mul_add(c, x);
                        y = self.links[i].mul_add(s, y);
                        out.px[i] = x;
                        out.py[i] = y;
                    }
                    (x, y)
                }
            }

            /// The (low, high) words of key indices base .. base + W.
            #[inline(always)]
            fn indices(base: u64, lane: U) -> (U, U) {
                if (base as u32).checked_add(W as u32 - 1).is_some() {
                    (U::splat(base as u32) + lane, U::splat((base >> 32) as u32))
                } else {
                    let idx: [u64; W] = std::array::from_fn(|l| base + l as u64);
                    (
                        U::new(idx.map(|i| i as u32)),
                        U::new(idx.map(|i| (i >> 32) as u32)),
                    )
                }
            }

            /// Files the lanes set in `mask`, one by one, with the scalar kernel.
            #[inline(always)]
            fn file_lanes(
                t: &Tables,
                stream: u32,
                base: u64,
                mask: u32,
                tile: [i32; W],
                poses: &Poses,
                acc: &mut BatchResult,
            ) {
                let (ba, xa, ya) = (
                    poses.beta.map(|v| v.to_array()),
                    poses.px.map(|v| v.to_array()),
                    poses.py.map(|v| v.to_array()),
                );
                let mut m = mask;
                while m != 0 {
                    let l = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let pose = Pose {
                        beta: std::array::from_fn(|i| ba[i][l]),
                        px: std::array::from_fn(|i| xa[i][l]),
                        py: std::array::from_fn(|i| ya[i][l]),
                    };
                    file(t, stream, base + l as u64, tile[l], &pose, acc);
                }
            }

            /// Samples `first .. first + count` of `stream`, W at a time: kinematics and
            /// the box test in lanes, the rest for the few lanes inside the box.
            pub fn run(
                t: &Tables,
                active_box: Option<TileBox>,
                stream: u32,
                first: u64,
                count: u64,
                src: &[JointBox],
                acc: &mut BatchResult,
            ) {
                let p = t.params;
                let Some(b) = active_box else {
                    acc.samples += count;
                    return;
                };
                let arm = Arm::new(p, src);
                let (x_min, y_min, inv) =
                    (F::splat(p.x_min), F::splat(p.y_min), F::splat(p.inv_tile));
                let cols = F::splat(p.cols as f32);
                let (c_lo, c_hi) = (F::splat(b.col_lo as f32), F::splat(b.col_hi as f32));
                let (r_lo, r_hi) = (F::splat(b.row_lo as f32), F::splat(b.row_hi as f32));
                let lane = U::new(std::array::from_fn(|l| l as u32));
                let zeros = [F::splat(0.0); MAX_LINKS];
                let mut poses = Poses {
                    beta: zeros,
                    px: zeros,
                    py: zeros,
                };
                let mut base = first;
                let end = first + count;
                while base < end {
                    let live = (end - base).min(W as u64) as usize;
                    let (lo, hi) = indices(base, lane);
                    let (x, y) = arm.draw(lo, hi, stream, &mut poses);
                    let cf = ((x - x_min) * inv).floor();
                    let rf = ((y - y_min) * inv).floor();
                    let inside =
                        cf.simd_ge(c_lo) & rf.simd_ge(r_lo) & cf.simd_le(c_hi) & rf.simd_le(r_hi);
                    let mask = inside.to_bitmask() & (((1u64 << live) - 1) as u32);
                    acc.samples += live as u64;
                    if mask != 0 {
                        let tile = (rf * cols + cf).round_int().to_array();
                        file_lanes(t, stream, base, mask, tile, &poses, acc);
                    }
                    base += W as u64;
                }
            }
        }
    };
}

lanes!(lanes8, f32x8, i32x8, u32x8, 8, from_i32x8);
lanes!(lanes16, f32x16, i32x16, u32x16, 16, from_i32x16);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::sin_cos;
    use crate::sampling::stream::{counter, stream_key, threefry4x32_20};

    macro_rules! lanes_match_scalar {
        ($test:ident, $m:ident, $f:ident, $u:ident, $enabled:expr) => {
            #[test]
            fn $test() {
                use wide::{$f, $u};
                const W: usize = $m::W;
                if !$enabled {
                    eprintln!(
                        "SKIP: this build lacks the target features of {}",
                        stringify!($m)
                    );
                    return;
                }
                let key = stream_key([0x1234_5678, 0x9abc_def0]);
                for base in [0u64, 1 << 20, (1 << 32) - 3, u64::MAX - 20] {
                    let idx: [u64; W] = std::array::from_fn(|l| base.wrapping_add(l as u64));
                    let c = [
                        $u::new(idx.map(|i| i as u32)),
                        $u::new(idx.map(|i| (i >> 32) as u32)),
                        $u::splat(3),
                        $u::splat(1),
                    ];
                    let r = $m::threefry(c, key);
                    for l in 0..W {
                        let s = threefry4x32_20(counter(idx[l], 3, 1), key);
                        for w in 0..4 {
                            assert_eq!(r[w].to_array()[l], s[w]);
                        }
                    }
                }
                let mut a = -15.0f32;
                while a < 15.0 {
                    let v = $f::new(std::array::from_fn(|l| a + l as f32 * 1.1e-3));
                    let (sv, cv) = $m::sin_cos(v);
                    for l in 0..W {
                        let x = v.to_array()[l];
                        let (s, c) = sin_cos(x);
                        assert_eq!(sv.to_array()[l].to_bits(), s.to_bits(), "sin({x})");
                        assert_eq!(cv.to_array()[l].to_bits(), c.to_bits(), "cos({x})");
                    }
                    a += 7.7e-3;
                }
            }
        };
    }

    lanes_match_scalar!(lanes8_match_scalar_bits, lanes8, f32x8, u32x8, SIMD);
    lanes_match_scalar!(lanes16_match_scalar_bits, lanes16, f32x16, u32x16, SIMD16);

    /// The whole SIMD executor against the scalar kernel, candidate for candidate.
    #[test]
    fn executor_matches_scalar_kernel() {
        use crate::sampling::kernel::{Source, Verdict, evaluate};
        use crate::scenario::{Grid, builtin};
        for name in ["obstacle", "free"] {
            let s = builtin(name).unwrap();
            let grid = Grid::new(&s);
            let p = crate::sampling::Params::new(&s, &grid, 9);
            let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
            let thresholds = vec![f32::NEG_INFINITY; grid.len()];
            let t = Tables {
                params: &p,
                active: &active,
                boxes: &[],
                thresholds: &thresholds,
            };
            let first = (1u64 << 32) - 50_000;
            let count = 200_003;
            let batch = SampleBatch {
                stream: 0,
                draw: Draw::Range { first, count },
            };
            let runs: Vec<_> = [16, 8, 1]
                .iter()
                .map(|&l| {
                    let mut c = CpuSampler::new(2).with_lanes(l).run(&t, &batch).candidates;
                    c.sort_by_key(|c| c.index);
                    c
                })
                .collect();
            assert_eq!(runs[0], runs[2], "{name}: 16 lanes vs scalar");
            assert_eq!(runs[1], runs[2], "{name}: 8 lanes vs scalar");
            let got = &runs[0];
            let want: Vec<u64> = (first..first + count)
                .filter(|&i| {
                    evaluate(&p, 0, i, Source::Limits, &active, &[]).verdict == Verdict::Feasible
                })
                .collect();
            assert_eq!(
                got.iter().map(|c| c.index).collect::<Vec<_>>(),
                want,
                "{name}"
            );
            for c in got.iter().take(2000) {
                let o = evaluate(&p, 0, c.index, Source::Limits, &active, &[]);
                assert_eq!(o.fitness.to_bits(), c.fitness.to_bits());
                assert_eq!(o.pose.beta, c.beta);
                assert_eq!(o.tile as u32, c.tile);
            }
        }
    }
}
