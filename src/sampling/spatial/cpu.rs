//! The spatial CPU executor: the kernel of `kernel.rs` over a batch, 16 or 8 samples at a
//! time in f32 SIMD for the stream, the kinematics and the voxel index, then the scalar
//! kernel for the lanes that land in the box of active voxels. The width is the planar
//! sampler's choice ([`Kernel`]); every width is bit for bit the scalar kernel.

use super::kernel::{self, MAX_POINTS, SpatialParams, SpatialPose, SpatialVerdict};
use crate::sampling::cpu::{Kernel, WorkItem, fold_items, work_items};
use crate::sampling::kernel::JointBox;
use crate::sampling::{BatchResult, Candidate, SampleBatch};
use crate::scenario::MAX_LINKS;
use crate::scenario::spatial::MAX_JOINTS;

/// What a batch reads besides its draws: the parameters, the active voxels (non-zero), the
/// allowed boxes (n per voxel, read under refinement) and each voxel's pool threshold.
#[derive(Clone, Copy)]
pub struct SpatialTables<'a> {
    pub params: &'a SpatialParams,
    pub active: &'a [u32],
    pub boxes: &'a [JointBox],
    pub thresholds: &'a [f32],
}

/// The voxel cells (inclusive) holding every active voxel: the SIMD lanes test an end
/// point against it before they read the active table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VoxelBox {
    pub lo: [u32; 3],
    pub hi: [u32; 3],
}

/// The [`VoxelBox`] of the voxels `active` marks in a grid of `dims`; None when none is.
pub fn active_voxel_box(active: &[u32], dims: [u32; 3]) -> Option<VoxelBox> {
    let mut b: Option<VoxelBox> = None;
    for (i, _) in active.iter().enumerate().filter(|(_, a)| **a != 0) {
        let i = i as u32;
        let c = [
            i % dims[0],
            (i / dims[0]) % dims[1],
            i / (dims[0] * dims[1]),
        ];
        b = Some(match b {
            None => VoxelBox { lo: c, hi: c },
            Some(b) => VoxelBox {
                lo: std::array::from_fn(|k| b.lo[k].min(c[k])),
                hi: std::array::from_fn(|k| b.hi[k].max(c[k])),
            },
        });
    }
    b
}

pub struct SpatialSampler {
    pool: rayon::ThreadPool,
    kernel: Kernel,
}

impl SpatialSampler {
    /// `threads` = 0: one per core.
    pub fn new(threads: usize) -> Self {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool of plain threads");
        Self {
            pool,
            kernel: Kernel::detect(),
        }
    }

    /// Forces a vector width (16, 8, or 1 for the scalar kernel), for benchmarks and tests.
    pub fn with_lanes(mut self, lanes: usize) -> Self {
        self.kernel = Kernel::at_most(lanes);
        self
    }

    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    pub fn run(&self, t: &SpatialTables, batch: &SampleBatch) -> BatchResult {
        let p = t.params;
        let n = p.n();
        let vbox = active_voxel_box(t.active, p.dims);
        fold_items(
            &self.pool,
            &work_items(&batch.draw),
            t.active.len(),
            |acc, item| {
                let src = item.draws_from(&p.limits[..n], t.boxes, n);
                run_kernel(self.kernel, t, vbox, batch.stream, item, src, acc);
            },
        )
    }
}

#[allow(unsafe_code)]
fn run_kernel(
    k: Kernel,
    t: &SpatialTables,
    vbox: Option<VoxelBox>,
    stream: u32,
    item: WorkItem,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    match k {
        // SAFETY: a sampler holds a vector kernel only after `supported()` found every
        // feature its function is compiled for on this CPU.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2x8 => unsafe { run_avx2(t, vbox, stream, item, src, acc) },
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512x16 => unsafe { run_avx512(t, vbox, stream, item, src, acc) },
        _ => run_scalar(t, stream, item, src, acc),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(
    t: &SpatialTables,
    vbox: Option<VoxelBox>,
    stream: u32,
    item: WorkItem,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    vector::run::<8>(t, vbox, stream, item, src, acc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
fn run_avx512(
    t: &SpatialTables,
    vbox: Option<VoxelBox>,
    stream: u32,
    item: WorkItem,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    vector::run::<16>(t, vbox, stream, item, src, acc)
}

/// Files one sample whose kinematics are known: counts, feasibility, fitness, threshold.
#[inline(always)]
fn file(
    t: &SpatialTables,
    stream: u32,
    index: u64,
    voxel: i32,
    pose: &SpatialPose,
    acc: &mut BatchResult,
) {
    if voxel < 0 || t.active[voxel as usize] == 0 {
        return;
    }
    let v = voxel as usize;
    acc.landed[v] += 1;
    let p = t.params;
    if kernel::feasibility(p, voxel, pose, t.active, t.boxes) != SpatialVerdict::Feasible {
        return;
    }
    acc.feasible[v] += 1;
    let f = kernel::fitness(p, pose);
    if f >= t.thresholds[v] {
        let mut beta = [0.0f32; MAX_LINKS];
        beta[..MAX_JOINTS].copy_from_slice(&pose.q);
        acc.candidates.push(Candidate {
            tile: voxel as u32,
            fitness: f,
            stream,
            index,
            beta,
            end: pose.p[p.n() + 1],
        });
    }
}

fn run_scalar(
    t: &SpatialTables,
    stream: u32,
    item: WorkItem,
    src: &[JointBox],
    acc: &mut BatchResult,
) {
    let p = t.params;
    for index in item.first..item.first + item.count {
        let pose = kernel::fk(p, kernel::draw(p, stream, index, src));
        let voxel = kernel::voxel_of(p, pose.p[p.n() + 1]);
        acc.samples += 1;
        file(t, stream, index, voxel, &pose, acc);
    }
}

/// The SIMD sampler for `W` lanes, over the portable lanes of `lanes.rs`.
mod vector {
    use super::*;
    use crate::sampling::cpu::vector::{angle, sin_cos_by, threefry};
    use crate::sampling::lanes::{F, U};
    use crate::sampling::stream::stream_key;

    type M<const W: usize> = [[F<W>; 4]; 3];

    /// `kernel::compose` lane by lane, `o` the same for every lane: written out, so that the
    /// twelve sums stay in registers.
    #[inline(always)]
    fn compose<const W: usize>(r: &M<W>, o: &[[f32; 4]; 3]) -> M<W> {
        let s = F::<W>::splat;
        let mut out = *r;
        for a in 0..3 {
            let [r0, r1, r2, r3] = r[a];
            for b in 0..4 {
                let v = r0 * s(o[0][b]) + r1 * s(o[1][b]) + r2 * s(o[2][b]);
                out[a][b] = if b == 3 { v + r3 } else { v };
            }
        }
        out
    }

    /// W lanes of `kernel::draw` then `kernel::fk`: the points p_0..p_n, e per lane.
    #[inline(always)]
    fn draw_fk<const W: usize>(
        p: &SpatialParams,
        src: &[JointBox],
        key: [u32; 4],
        lo: U<W>,
        hi: U<W>,
        stream: u32,
        q: &mut [F<W>; MAX_JOINTS],
        pts: &mut [[F<W>; 3]; MAX_POINTS],
    ) {
        let n = p.n();
        for b in 0..n.div_ceil(4) {
            let r = threefry([lo, hi, U::splat(stream), U::splat(b as u32)], key);
            for l in 0..4 {
                let i = b * 4 + l;
                if i < n {
                    q[i] = angle(r[l], F::splat(0.0), F::splat(src[i][1])) + F::splat(src[i][0]);
                }
            }
        }
        let (one, zero) = (F::splat(1.0), F::splat(0.0));
        let mut t: M<W> = [
            [one, zero, zero, zero],
            [zero, one, zero, zero],
            [zero, zero, one, zero],
        ];
        for i in 0..n {
            t = compose(&t, &p.origins[i]);
            let (s, c) = sin_cos_by::<W, false>(q[i]);
            for row in t.iter_mut() {
                let (x0, x1) = (row[0], row[1]);
                row[0] = c * x0 + s * x1;
                row[1] = c * x1 - s * x0;
            }
            pts[i + 1] = [t[0][3], t[1][3], t[2][3]];
        }
        let tip = compose(&t, &p.tip);
        let tool = p.tool.map(F::splat);
        pts[n + 1] = std::array::from_fn(|a| {
            tip[a][0] * tool[0] + tip[a][1] * tool[1] + tip[a][2] * tool[2] + tip[a][3]
        });
    }

    /// Samples of `item`, W at a time: kinematics and the box test in lanes, the rest for
    /// the lanes inside the box.
    #[inline(always)]
    pub fn run<const W: usize>(
        t: &SpatialTables,
        vbox: Option<VoxelBox>,
        stream: u32,
        item: WorkItem,
        src: &[JointBox],
        acc: &mut BatchResult,
    ) {
        let p = t.params;
        let n = p.n();
        let Some(b) = vbox else {
            acc.samples += item.count;
            return;
        };
        let key = stream_key(p.key());
        let origin = p.origin.map(F::splat);
        let inv = F::<W>::splat(p.inv_voxel);
        let lane = U(std::array::from_fn(|l| l as u32));
        let mut q = [F::splat(0.0); MAX_JOINTS];
        let mut pts = [[F::splat(0.0); 3]; MAX_POINTS];
        let (mut base, end) = (item.first, item.first + item.count);
        while base < end {
            let live = (end - base).min(W as u64) as usize;
            let idx: [u64; W] = std::array::from_fn(|l| base + l as u64);
            let (lo, hi) = if (base as u32).checked_add(W as u32 - 1).is_some() {
                (U::splat(base as u32) + lane, U::splat((base >> 32) as u32))
            } else {
                (U(idx.map(|i| i as u32)), U(idx.map(|i| (i >> 32) as u32)))
            };
            draw_fk(p, src, key, lo, hi, stream, &mut q, &mut pts);
            let e = pts[n + 1];
            let cell: [F<W>; 3] = std::array::from_fn(|k| ((e[k] - origin[k]) * inv).floor());
            let mut inside = U::splat(!0);
            for k in 0..3 {
                inside = inside
                    & cell[k].simd_ge(F::splat(b.lo[k] as f32))
                    & cell[k].simd_le(F::splat(b.hi[k] as f32));
            }
            let mut m = inside.to_bitmask() & (((1u64 << live) - 1) as u32);
            acc.samples += live as u64;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                m &= m - 1;
                let pose = SpatialPose {
                    q: std::array::from_fn(|i| q[i].0[l]),
                    p: std::array::from_fn(|i| [pts[i][0].0[l], pts[i][1].0[l], pts[i][2].0[l]]),
                };
                let voxel = kernel::voxel_of(p, pose.p[n + 1]);
                file(t, stream, idx[l], voxel, &pose, acc);
            }
            base += W as u64;
        }
    }
}
