//! What the host and `shaders/passes.wgsl` lay out alike: the structs they share, and every
//! buffer size in one place ([`BufferSizes`], after vello's), so that no size is computed
//! twice or from a bare number.

use crate::scenario::MAX_LINKS;
use std::mem::size_of;

/// Twin of `struct ProbeOut` in `shaders/passes.wgsl`: everything the kernel computes for
/// one sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ProbeOut {
    pub tile: i32,
    /// A `Verdict` code; `GpuSampler::probe` hands on only known ones.
    pub verdict: u32,
    pub fitness: f32,
    pub _pad0: u32,
    pub beta: [f32; MAX_LINKS],
    pub px: [f32; MAX_LINKS],
    pub py: [f32; MAX_LINKS],
}

/// How the kernel reads a binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    Uniform,
    /// A uniform at a dynamic offset (one job of a submit's jobs).
    DynamicUniform,
    ReadOnly,
    ReadWrite,
}

/// One binding of `@group(0)` in `shaders/passes.wgsl`: its index, the shader's name of
/// it, and how the kernel reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    pub index: u32,
    pub name: &'static str,
    pub kind: BindingKind,
}

const fn binding(index: u32, name: &'static str, kind: BindingKind) -> Binding {
    Binding { index, name, kind }
}

/// The kernel's bindings, the one table the host's layout and bind groups are built from;
/// `tests/shaders.rs` holds it to the bindings naga reflects from the shader, so a swapped
/// index fails without a GPU.
pub const BINDINGS: [Binding; 10] = [
    binding(0, "params", BindingKind::Uniform),
    binding(1, "job", BindingKind::DynamicUniform),
    binding(2, "active_tiles", BindingKind::ReadOnly),
    binding(3, "boxes", BindingKind::ReadOnly),
    binding(4, "thresholds", BindingKind::ReadOnly),
    binding(5, "sources", BindingKind::ReadOnly),
    binding(6, "counts", BindingKind::ReadWrite),
    binding(7, "candidates", BindingKind::ReadWrite),
    binding(8, "probe_out", BindingKind::ReadWrite),
    binding(9, "landed", BindingKind::ReadWrite),
];

/// The index of the binding the shader calls `name`.
pub fn binding_index(name: &str) -> u32 {
    BINDINGS
        .iter()
        .find(|b| b.name == name)
        .unwrap_or_else(|| panic!("no binding {name} in BINDINGS"))
        .index
}

/// Invocations per workgroup (the WGSL's `WG_SIZE`, from the generated header).
pub const WG_SIZE: u32 = 64;
/// Samples each invocation loops over at most (the WGSL's 32 * `MAX_MASK_WORDS`):
/// amortises the workgroup's count flush.
pub const SAMPLES_PER_INVOCATION: u64 = 512;
const _: () = assert!(
    SAMPLES_PER_INVOCATION.is_multiple_of(32),
    "whole mask words"
);
/// Dispatches per submit (counts regions of a slot).
pub const MAX_JOBS: usize = 16;
/// Candidates a slot can hold; less where the adapter's storage binding is smaller.
const MAX_CANDIDATES: u64 = 1 << 21;
/// Entries of a dispatch's landed list, which must hold all its samples (in the free
/// scenario most land); less where the adapter's storage binding is smaller.
const MAX_LANDED: u64 = 1 << 23;
/// Samples one probe dispatch covers at most: its output is 200 bytes a sample.
const MAX_PROBE: u64 = 1 << 18;
/// u32 words before the per-tile counts (the candidates appended).
const COUNTS_HEADER: u64 = 4;
/// Tags a candidate with its dispatch in the top bits of the tile word.
pub const TILE_BITS: u32 = 24;
/// wgpu refuses empty buffers; the smallest any buffer is made.
pub const MIN_BUFFER_BYTES: u64 = 16;

/// One dispatch's share of a batch. Twin of `struct Job` in `shaders/passes.wgsl` (uniform
/// binding 1, dynamic offset).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Job {
    pub stream: u32,
    /// 0: from the joint limits; 1: from the boxes of `sources`.
    pub boxes: u32,
    pub first_lo: u32,
    pub first_hi: u32,
    pub source_first: u32,
    pub offset: u32,
    pub per_tile: u32,
    pub count: u32,
    pub iters: u32,
    pub counts_base: u32,
    pub cap: u32,
    /// The dispatch's number within its submit, returned in the tile word's top bits.
    pub tag: u32,
    /// Columns and rows (inclusive) holding every active tile.
    pub col_lo: u32,
    pub col_hi: u32,
    pub row_lo: u32,
    pub row_hi: u32,
    /// Where pass 2's per-workgroup survivor lists start in the landed buffer.
    pub survivors_at: u32,
    pub _pad1: u32,
    pub _pad2: u32,
    pub _pad3: u32,
}

/// Twin of `struct Candidate` in `shaders/passes.wgsl`: what comes back of a sample that
/// may enter a pool.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuCandidate {
    /// Tile in the low [`TILE_BITS`] bits, the dispatch's tag above.
    pub tile: u32,
    pub fitness: f32,
    pub index_lo: u32,
    pub index_hi: u32,
}

impl GpuCandidate {
    pub fn index(&self) -> u64 {
        self.index_lo as u64 | (self.index_hi as u64) << 32
    }
}

/// Bytes of one returned candidate.
pub const CANDIDATE_BYTES: u64 = size_of::<GpuCandidate>() as u64;

/// Every size the buffers are made with, fixed at device creation from its limits.
#[derive(Clone, Copy, Debug)]
pub struct BufferSizes {
    /// Bytes between two dispatches' [`Job`]s: the uniform offset alignment.
    pub job_stride: u64,
    /// Candidates a slot holds.
    pub candidates: u32,
    /// Entries of the landed buffer's first half: pass 1's masks, then pass 2's lists, per
    /// workgroup. Pass 2's survivors follow, from this entry on.
    pub landed_entries: u64,
    /// Samples of one probe dispatch.
    pub probe_samples: u64,
    /// Samples of one dispatch: what the landed list holds, the adapter's workgroups.
    pub max_piece: u64,
    pub max_workgroups: u32,
}

impl BufferSizes {
    pub fn new(limits: &wgpu::Limits) -> Self {
        let job_stride = (size_of::<Job>() as u64)
            .next_multiple_of(limits.min_uniform_buffer_offset_alignment as u64);
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let wg = WG_SIZE as u64;
        let max_workgroups = limits.max_compute_workgroups_per_dimension;
        let landed_entries = MAX_LANDED.min(binding / 4 * wg / (2 * wg + 1));
        // Workgroups may list up to WG_SIZE past a piece's count each: keep a margin. And
        // no invocation loops over more samples than its mask words hold.
        let max_piece = (landed_entries - landed_entries / SAMPLES_PER_INVOCATION)
            .min(max_workgroups as u64 * wg * SAMPLES_PER_INVOCATION);
        Self {
            job_stride,
            candidates: MAX_CANDIDATES.min(binding / CANDIDATE_BYTES) as u32,
            landed_entries,
            probe_samples: (binding / size_of::<ProbeOut>() as u64).min(MAX_PROBE),
            max_piece,
            max_workgroups,
        }
    }

    /// The jobs of a submit, one per dispatch.
    pub fn jobs_bytes(&self) -> u64 {
        self.job_stride * MAX_JOBS as u64
    }

    /// Words of the landed buffer: its first half, then pass 2's survivors, a count and a
    /// list per workgroup, so a word more per workgroup (a workgroup holds at least WG_SIZE
    /// entries).
    fn landed_words(&self) -> u64 {
        2 * self.landed_entries + self.landed_entries / WG_SIZE as u64
    }

    pub fn landed_bytes(&self) -> u64 {
        4 * self.landed_words()
    }

    pub fn candidate_bytes(count: u64) -> u64 {
        count * CANDIDATE_BYTES
    }

    /// Where dispatch `job` of a submit counts (landed, feasible) per tile, in u32 words.
    pub fn counts_base(job: usize, tiles: usize) -> usize {
        COUNTS_HEADER as usize + job * 2 * tiles
    }

    /// The counts of a submit of `jobs` dispatches: the header, then theirs.
    pub fn counts_bytes(jobs: usize, tiles: usize) -> u64 {
        4 * Self::counts_base(jobs, tiles) as u64
    }

    pub fn probe_bytes(samples: u64) -> u64 {
        samples * size_of::<ProbeOut>() as u64
    }

    /// Workgroups and samples per invocation of a dispatch of `samples`: as many
    /// workgroups as keep each invocation within its mask words.
    pub fn dispatch(&self, samples: u64) -> (u32, u32) {
        let wg = WG_SIZE as u64;
        let groups = samples
            .div_ceil(wg * SAMPLES_PER_INVOCATION)
            .clamp(1, self.max_workgroups as u64);
        let iters = samples.div_ceil(groups * wg);
        debug_assert!(iters <= SAMPLES_PER_INVOCATION);
        (groups as u32, iters as u32)
    }

    /// The dispatch's pass 1 and 2 regions fit the landed buffer's first half, its
    /// survivors' regions the rest.
    pub fn fits(&self, groups: u32, iters: u32) -> bool {
        let (groups, per) = (groups as u64, iters as u64 * WG_SIZE as u64);
        groups * per <= self.landed_entries
            && groups * (per + 1) <= self.landed_words() - self.landed_entries
    }
}
