//! The CPU executor: the kernel of `kernel.rs` over a batch, 16 or 8 samples at a time in
//! f32 SIMD for the stream, kinematics and tile index, then the scalar kernel for the few
//! lanes that land in an active tile. The vector width is chosen at run time from what the
//! CPU has ([`Kernel::detect`]), so one portable binary runs at full speed everywhere. Work
//! is split over a rayon pool; results do not depend on the thread count or the width
//! because pools keep a total order and every width is bit for bit the scalar kernel.

use super::kernel::{self, JointBox, Params, Pose, Verdict};
use super::stream::{THREEFRY_PARITY, THREEFRY_ROT, stream_key};
use super::{BatchResult, Candidate, Draw, SampleBatch, Tables};
use super::{TileBox, active_box};
use crate::arm::{C1, C2, C3, PIO2_HI, PIO2_LO, PIO2_MID, S1, S2, S3, TWO_OVER_PI};
use crate::scenario::MAX_LINKS;
use rayon::prelude::*;

/// Samples per rayon task: large enough to amortise, small enough to balance two cores.
const CHUNK: u64 = 1 << 15;

/// The sampler's inner loop, by vector width and the instructions it is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// 16 lanes in AVX-512 registers (x86-64 with AVX-512F, BW, DQ, VL and FMA).
    Avx512x16,
    /// 8 lanes in AVX2 registers with FMA.
    Avx2x8,
    /// The scalar kernel, one sample at a time: any CPU.
    Scalar,
}

impl Kernel {
    /// Widest first.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512x16, Kernel::Avx2x8, Kernel::Scalar];

    /// The widest kernel this CPU runs.
    pub fn detect() -> Kernel {
        Self::ALL
            .into_iter()
            .find(|k| k.supported())
            .unwrap_or(Kernel::Scalar)
    }

    /// Whether this CPU has the instructions the kernel is compiled for. The vector kernels
    /// need a hardware fma: only with it do their lanes round as the scalar kernel's
    /// `mul_add` does, bit for bit.
    pub fn supported(self) -> bool {
        match self {
            Kernel::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2x8 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512x16 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    pub fn lanes(self) -> usize {
        match self {
            Kernel::Avx512x16 => 16,
            Kernel::Avx2x8 => 8,
            Kernel::Scalar => 1,
        }
    }

    /// The name `bench` and `summary.json` give it.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Avx512x16 => "avx512-16",
            Kernel::Avx2x8 => "avx2-8",
            Kernel::Scalar => "scalar",
        }
    }

    /// The widest supported kernel of at most `lanes` lanes.
    pub fn at_most(lanes: usize) -> Kernel {
        Self::ALL
            .into_iter()
            .find(|k| k.lanes() <= lanes && k.supported())
            .unwrap_or(Kernel::Scalar)
    }

    /// Samples `first .. first + count` into `acc` with this kernel.
    #[allow(unsafe_code)]
    fn run(
        self,
        t: &Tables,
        active_box: Option<TileBox>,
        stream: u32,
        first: u64,
        count: u64,
        src: &[JointBox],
        acc: &mut BatchResult,
    ) {
        // The lanes' column and row indices are exact below 2^22 (`whole_to_int`).
        let vector_grid = t.params.cols.max(t.params.rows) < 1 << 22;
        match self {
            Kernel::Scalar => run_scalar(t, stream, first, count, src, acc),
            _ if !vector_grid => run_scalar(t, stream, first, count, src, acc),
            // SAFETY: a `CpuSampler` holds a vector kernel only after `supported()` found
            // every feature its function is compiled for on this CPU.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2x8 => unsafe { run_avx2(t, active_box, stream, first, count, src, acc) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512x16 => unsafe {
                run_avx512(t, active_box, stream, first, count, src, acc)
            },
            #[cfg(not(target_arch = "x86_64"))]
            _ => run_scalar(t, stream, first, count, src, acc),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(
    t: &Tables,
    active_box: Option<TileBox>,
    stream: u32,
    first: u64,
    count: u64,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    vector::run::<8>(t, active_box, stream, first, count, src, acc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
fn run_avx512(
    t: &Tables,
    active_box: Option<TileBox>,
    stream: u32,
    first: u64,
    count: u64,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    vector::run::<16>(t, active_box, stream, first, count, src, acc)
}

pub struct CpuSampler {
    pool: rayon::ThreadPool,
    threads: usize,
    kernel: Kernel,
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
        Self {
            pool,
            threads,
            kernel: Kernel::detect(),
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

    /// Forces a vector width (16, 8, or 1 for the scalar kernel), for benchmarks and tests;
    /// a width this CPU cannot run falls back to the next narrower one.
    pub fn with_lanes(mut self, lanes: usize) -> Self {
        self.kernel = Kernel::at_most(lanes);
        self
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn lanes(&self) -> usize {
        self.kernel.lanes()
    }

    /// The kernel that runs.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The thread pool, for other work of the sampling layer (re-evaluating the GPU's
    /// candidates).
    pub fn pool(&self) -> &rayon::ThreadPool {
        &self.pool
    }

    pub fn run(&self, t: &Tables, batch: &SampleBatch) -> BatchResult {
        let n = t.params.n();
        // The SIMD lanes pre-test F2 against it, so only lanes that may be active reach
        // the scalar kernel.
        let active_box = active_box(t.active, t.params.cols);
        let limits: Vec<JointBox> = (0..n).map(|i| [0.0, t.params.limit(i), 0.0, 0.0]).collect();
        fold_items(
            &self.pool,
            &work_items(&batch.draw),
            t.active.len(),
            |acc, item| {
                let src = item.draws_from(&limits, t.boxes, n);
                self.kernel.run(
                    t,
                    active_box,
                    batch.stream,
                    item.first,
                    item.count,
                    src,
                    acc,
                );
            },
        )
    }
}

/// A piece of a batch for one rayon task: key indices `first .. first + count`, drawn from
/// the joint limits (`source` None) or from the allowed box of tile `source`.
#[derive(Clone, Copy, Debug)]
pub struct WorkItem {
    pub first: u64,
    pub count: u64,
    pub source: Option<u32>,
}

impl WorkItem {
    /// The boxes the item draws from: `limits`, or its tile's n boxes among `boxes`.
    pub fn draws_from<'a>(
        &self,
        limits: &'a [JointBox],
        boxes: &'a [JointBox],
        n: usize,
    ) -> &'a [JointBox] {
        match self.source {
            None => limits,
            Some(tile) => &boxes[tile as usize * n..tile as usize * n + n],
        }
    }
}

/// A batch's draws cut into [`WorkItem`]s of at most [`CHUNK`] samples.
pub fn work_items(draw: &Draw) -> Vec<WorkItem> {
    match *draw {
        Draw::Range { first, count } => (0..count.div_ceil(CHUNK))
            .map(|c| WorkItem {
                first: first + c * CHUNK,
                count: CHUNK.min(count - c * CHUNK),
                source: None,
            })
            .collect(),
        Draw::Boxes { sources, per_tile } => sources
            .iter()
            .flat_map(|&tile| {
                let per = per_tile as u64;
                (0..per.div_ceil(CHUNK)).map(move |c| WorkItem {
                    first: tile as u64 * per + c * CHUNK,
                    count: CHUNK.min(per - c * CHUNK),
                    source: Some(tile),
                })
            })
            .collect(),
    }
}

/// Runs `f` over `items` on `pool` into results over `tiles` tiles. One result per piece
/// of work rayon splits off (a few per thread), not per item: each holds two counters per
/// tile, and per item a round of 2^24 samples on 450 000 tiles held 3.7 GB of them.
/// Collected in order and concatenated once: a rayon reduce would copy the candidate
/// vectors at every level of its tree.
pub fn fold_items(
    pool: &rayon::ThreadPool,
    items: &[WorkItem],
    tiles: usize,
    f: impl Fn(&mut BatchResult, WorkItem) + Sync + Send,
) -> BatchResult {
    let parts: Vec<BatchResult> = pool.install(|| {
        items
            .par_iter()
            .fold(
                || BatchResult::empty(tiles),
                |mut acc, &item| {
                    f(&mut acc, item);
                    acc
                },
            )
            .collect()
    });
    BatchResult::concat(parts, tiles)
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
            end: [pose.px[n - 1], pose.py[n - 1], 0.0],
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

/// The SIMD sampler for `W` lanes, over the portable lanes of `lanes.rs`. Written once;
/// [`Kernel`] instantiates it inside functions compiled for AVX-512 (16) and AVX2 (8).
pub mod vector {
    use super::*;
    use crate::sampling::lanes::{F, I, U};

    /// Round `r` of `threefry4x32_20`, with the key injection that follows it. Called with
    /// a literal `r`, so that the rotations are constants (one shift pair each, not a
    /// shift by a register).
    #[inline(always)]
    fn round<const W: usize>(x: &mut [U<W>; 4], ks: &[U<W>; 5], r: usize) {
        let [ra, rb] = THREEFRY_ROT[r % 8];
        if r.is_multiple_of(2) {
            x[0] += x[1];
            x[1] = x[1].rotate_left(ra) ^ x[0];
            x[2] += x[3];
            x[3] = x[3].rotate_left(rb) ^ x[2];
        } else {
            x[0] += x[3];
            x[3] = x[3].rotate_left(ra) ^ x[0];
            x[2] += x[1];
            x[1] = x[1].rotate_left(rb) ^ x[2];
        }
        if r % 4 == 3 {
            let q = (r + 1) / 4;
            for (i, w) in x.iter_mut().enumerate() {
                *w += ks[(q + i) % 5];
            }
            x[3] += U::splat(q as u32);
        }
    }

    /// W lanes of `threefry4x32_20`, its 20 rounds unrolled.
    #[inline(always)]
    pub fn threefry<const W: usize>(c: [U<W>; 4], key: [u32; 4]) -> [U<W>; 4] {
        let k4 = THREEFRY_PARITY ^ key[0] ^ key[1] ^ key[2] ^ key[3];
        let ks = [key[0], key[1], key[2], key[3], k4].map(U::splat);
        let mut x: [U<W>; 4] = std::array::from_fn(|i| c[i] + ks[i]);
        macro_rules! rounds {
            ($($r:literal)*) => { $(round(&mut x, &ks, $r);)* };
        }
        rounds!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19);
        x
    }

    /// W lanes of `angle_from_bits`.
    #[inline(always)]
    pub fn angle<const W: usize>(bits: U<W>, center: F<W>, half: F<W>) -> F<W> {
        let v = (bits >> 8).to_int();
        let v = F::from_int(v - I::splat(1 << 23)) * F::splat(1.0 / (1u32 << 23) as f32);
        v.mul_add(half, center)
    }

    /// W lanes of `arm::sin_cos`, the quadrant chosen by bit operations.
    #[inline(always)]
    pub fn sin_cos<const W: usize>(a: F<W>) -> (F<W>, F<W>) {
        sin_cos_by::<W, true>(a)
    }

    /// W lanes of `arm::sin_cos_by`: its multiply-adds fused (`FUSED`, `arm::Fused`) or
    /// rounded twice (`arm::Rounded`).
    #[inline(always)]
    pub fn sin_cos_by<const W: usize, const FUSED: bool>(a: F<W>) -> (F<W>, F<W>) {
        let m = |a: F<W>, b: F<W>, c: F<W>| if FUSED { a.mul_add(b, c) } else { a * b + c };
        let sp = F::splat;
        let k = m(a, sp(TWO_OVER_PI), sp(0.5)).floor();
        let nk = -k;
        let mut r = m(nk, sp(PIO2_HI), a);
        r = m(nk, sp(PIO2_MID), r);
        r = m(nk, sp(PIO2_LO), r);
        let z = r * r;
        let s = m(m(m(sp(S3), z, sp(S2)), z, sp(S1)), z * r, r);
        let c = m(
            m(m(sp(C3), z, sp(C2)), z, sp(C1)),
            z * z,
            m(sp(-0.5), z, sp(1.0)),
        );
        let q = k.whole_to_int();
        let swap = (q & I::splat(1)).simd_eq(I::splat(1));
        let (s, c) = (swap.select(c, s), swap.select(s, c));
        let sin_sign = ((q & I::splat(2)) << 30).to_bits();
        let cos_sign = (((q + I::splat(1)) & I::splat(2)) << 30).to_bits();
        (
            (s.to_bits() ^ sin_sign).to_float(),
            (c.to_bits() ^ cos_sign).to_float(),
        )
    }

    /// What every trip of [`run`] reads, splat over the lanes: the stream key, and per
    /// joint the angles' centre and half range and the link's length.
    struct Arm<const W: usize> {
        n: usize,
        key: [u32; 4],
        center: [F<W>; MAX_LINKS],
        half: [F<W>; MAX_LINKS],
        links: [F<W>; MAX_LINKS],
    }

    /// W lanes' poses: the angles, and the points p_1..p_n.
    struct Poses<const W: usize> {
        beta: [F<W>; MAX_LINKS],
        px: [F<W>; MAX_LINKS],
        py: [F<W>; MAX_LINKS],
    }

    impl<const W: usize> Arm<W> {
        #[inline(always)]
        fn new(p: &Params, src: &[JointBox]) -> Self {
            let n = p.n();
            let splat = |f: &dyn Fn(usize) -> f32| -> [F<W>; MAX_LINKS] {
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

        /// W lanes of `draw_angles` then `fk`, for the key indices (lo, hi) of `stream`,
        /// into `out`; returns the end points.
        #[inline(always)]
        fn draw(&self, lo: U<W>, hi: U<W>, stream: u32, out: &mut Poses<W>) -> (F<W>, F<W>) {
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
    fn indices<const W: usize>(base: u64, lane: U<W>) -> (U<W>, U<W>) {
        if (base as u32).checked_add(W as u32 - 1).is_some() {
            (U::splat(base as u32) + lane, U::splat((base >> 32) as u32))
        } else {
            let idx: [u64; W] = std::array::from_fn(|l| base + l as u64);
            (U(idx.map(|i| i as u32)), U(idx.map(|i| (i >> 32) as u32)))
        }
    }

    /// Files the lanes set in `mask`, one by one, with the scalar kernel.
    #[inline(always)]
    fn file_lanes<const W: usize>(
        t: &Tables,
        stream: u32,
        base: u64,
        mask: u32,
        tile: [i32; W],
        poses: &Poses<W>,
        acc: &mut BatchResult,
    ) {
        let mut m = mask;
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            let pose = Pose {
                beta: std::array::from_fn(|i| poses.beta[i].0[l]),
                px: std::array::from_fn(|i| poses.px[i].0[l]),
                py: std::array::from_fn(|i| poses.py[i].0[l]),
            };
            file(t, stream, base + l as u64, tile[l], &pose, acc);
        }
    }

    /// Samples `first .. first + count` of `stream`, W at a time: kinematics and the box
    /// test in lanes, the rest for the few lanes inside the box.
    #[inline(always)]
    pub fn run<const W: usize>(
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
        let arm = Arm::<W>::new(p, src);
        let (x_min, y_min, inv) = (F::splat(p.x_min), F::splat(p.y_min), F::splat(p.inv_tile));
        let cols = I::splat(p.cols as i32);
        let (c_lo, c_hi) = (F::splat(b.col_lo as f32), F::splat(b.col_hi as f32));
        let (r_lo, r_hi) = (F::splat(b.row_lo as f32), F::splat(b.row_hi as f32));
        let lane = U(std::array::from_fn(|l| l as u32));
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
            let inside = cf.simd_ge(c_lo) & rf.simd_ge(r_lo) & cf.simd_le(c_hi) & rf.simd_le(r_hi);
            let mask = inside.to_bitmask() & (((1u64 << live) - 1) as u32);
            acc.samples += live as u64;
            if mask != 0 {
                let tile = (rf.whole_to_int() * cols + cf.whole_to_int()).0;
                file_lanes(t, stream, base, mask, tile, &poses, acc);
            }
            base += W as u64;
        }
    }
}

#[cfg(test)]
mod tests;
