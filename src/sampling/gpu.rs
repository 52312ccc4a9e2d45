//! The GPU executor: `shaders/sample.wgsl` through wgpu (Vulkan, Metal, DX12; lavapipe
//! counts, being Vulkan). Each dispatch runs three passes over many samples per invocation,
//! each on the survivors of the last so that SIMD lanes stay busy (they would otherwise idle,
//! or on lavapipe run, through the long tests of the few): `sample` draws every sample and
//! marks (one bit each) those landing in an active tile, `finish_landed` lists the marked
//! ones of its workgroup, counts them and runs every test but F1, listing the survivors, and
//! `finish_survivors` runs F1 and the fitness on those. Only candidates that can still enter
//! a pool come back, as (tile, fitness, key), and the host re-evaluates each with the scalar
//! CPU kernel, so the pools hold CPU-exact values and the two executors differ only where
//! the GPU rejects a sample right at a boundary.
//!
//! Memory is fixed at creation: a batch of any size is cut into dispatches, dispatches are
//! grouped into submits of about [`SUBMIT_SECONDS`] of work, and two submits are in flight
//! (the GPU runs one while the host reads the other back).

use super::kernel::{self, JointBox, Params, Source, Verdict};
use super::passes::active_box;
use super::{BatchResult, Candidate, Draw, SampleBatch, SamplingError, Tables};
use crate::scenario::MAX_LINKS;
use rayon::prelude::*;
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The kernel, embedded so the binary needs no file at run time.
pub const SHADER: &str = include_str!("../../shaders/sample.wgsl");

/// Invocations per workgroup (twin of `WG_SIZE`).
pub const WG_SIZE: u32 = 64;
/// Samples each invocation loops over at most (twin of 32 * `MAX_MASK_WORDS`): amortises
/// the workgroup's count flush.
pub const SAMPLES_PER_INVOCATION: u64 = 512;
/// Dispatches per submit (counts regions of a slot).
const MAX_JOBS: usize = 16;
/// Work per submit: a launch costs far more under wgpu than under CUDA.
pub const SUBMIT_SECONDS: f64 = 0.025;
/// Candidates a slot can hold; less where the adapter's storage binding is smaller.
const MAX_CANDIDATES: u64 = 1 << 21;
/// Entries of a dispatch's landed list, which must hold all its samples (in the free
/// scenario most land); less where the adapter's storage binding is smaller.
const MAX_LANDED: u64 = 1 << 23;
/// u32 words before the per-tile counts (the candidates appended).
const COUNTS_HEADER: u64 = 4;
/// The GPU fitness may differ from the CPU's in the last bits (an approximate sqrt): the
/// threshold test on the GPU is this much looser, relative, so boundary cases come back.
pub const THRESHOLD_SLACK: f32 = 1e-5;
/// Tags a candidate with its dispatch in the top bits of the tile word.
const TILE_BITS: u32 = 24;

/// One dispatch's share of a batch. Twin of `struct Job` in `shaders/sample.wgsl` (uniform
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

/// Twin of `struct Candidate` in the shader: 16 bytes per returned sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuCandidate {
    /// Tile in the low 24 bits, the dispatch's tag above.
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

/// Twin of `struct ProbeOut` in the shader: everything the kernel computes for one sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ProbeOut {
    pub tile: i32,
    pub verdict: u32,
    pub fitness: f32,
    pub _pad0: u32,
    pub beta: [f32; MAX_LINKS],
    pub px: [f32; MAX_LINKS],
    pub py: [f32; MAX_LINKS],
}

/// The adapter as logged and recorded in summary.json.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    /// A CPU implementation (lavapipe, WARP, SwiftShader).
    pub software: bool,
}

impl AdapterSummary {
    pub fn of(info: &wgpu::AdapterInfo) -> Self {
        Self {
            name: info.name.clone(),
            backend: info.backend.to_str().to_string(),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            software: info.device_type == wgpu::DeviceType::Cpu,
        }
    }
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
            if !self.driver_info.is_empty() {
                write!(f, " {}", self.driver_info)?;
            }
        }
        if self.software {
            write!(f, ", software")?;
        }
        write!(f, ")")
    }
}

/// The wgpu instance: primary backends (Vulkan, Metal, DX12; GL only prints noise here),
/// overridable with `WGPU_BACKEND`.
pub fn instance() -> wgpu::Instance {
    let desc = wgpu::InstanceDescriptor {
        backends: wgpu::Backends::PRIMARY,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    };
    wgpu::Instance::new(desc.with_env())
}

/// Picks an adapter: the one `WGPU_ADAPTER_NAME` names (a substring, any case), else the
/// most capable (discrete, integrated, virtual, other, software). With `hardware_only`, a
/// software adapter is refused. The error says what was found.
pub fn find_adapter(hardware_only: bool) -> Result<wgpu::Adapter, String> {
    let instance = instance();
    let adapters: Vec<wgpu::Adapter> =
        pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
            .into_iter()
            .filter(|a| a.get_info().backend != wgpu::Backend::Noop)
            .collect();
    let names = || {
        adapters
            .iter()
            .map(|a| AdapterSummary::of(&a.get_info()).to_string())
            .collect::<Vec<_>>()
            .join("; ")
    };
    if adapters.is_empty() {
        return Err(format!(
            "no wgpu adapter on backends {:?} (on Linux, a Vulkan driver: a GPU's, or \
             mesa-vulkan-drivers for lavapipe)",
            wgpu::Backends::PRIMARY.with_env()
        ));
    }
    let wanted = std::env::var("WGPU_ADAPTER_NAME")
        .ok()
        .map(|s| s.to_lowercase());
    let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let best = adapters
        .iter()
        .filter(|a| {
            wanted
                .as_ref()
                .is_none_or(|w| a.get_info().name.to_lowercase().contains(w))
        })
        .min_by_key(|a| rank(a));
    let Some(best) = best else {
        return Err(format!(
            "WGPU_ADAPTER_NAME={} matches none of: {}",
            wanted.unwrap_or_default(),
            names()
        ));
    };
    if hardware_only && best.get_info().device_type == wgpu::DeviceType::Cpu {
        return Err(format!("only a software adapter: {}", names()));
    }
    Ok(best.clone())
}

/// A batch as a ticket keeps it (the caller's slices are gone by collection time).
#[derive(Clone, Debug)]
pub struct OwnedBatch {
    pub stream: u32,
    pub draw: OwnedDraw,
}

#[derive(Clone, Debug)]
pub enum OwnedDraw {
    Range { first: u64, count: u64 },
    Boxes { sources: Vec<u32>, per_tile: u32 },
}

impl OwnedBatch {
    pub fn of(b: &SampleBatch) -> Self {
        Self {
            stream: b.stream,
            draw: match b.draw {
                Draw::Range { first, count } => OwnedDraw::Range { first, count },
                Draw::Boxes { sources, per_tile } => OwnedDraw::Boxes {
                    sources: sources.to_vec(),
                    per_tile,
                },
            },
        }
    }

    pub fn as_batch(&self) -> SampleBatch<'_> {
        SampleBatch {
            stream: self.stream,
            draw: match &self.draw {
                OwnedDraw::Range { first, count } => Draw::Range {
                    first: *first,
                    count: *count,
                },
                OwnedDraw::Boxes { sources, per_tile } => Draw::Boxes {
                    sources,
                    per_tile: *per_tile,
                },
            },
        }
    }
}

/// The tables a ticket was submitted with, for re-evaluation and for a CPU rerun.
#[derive(Clone, Debug)]
pub struct OwnedTables {
    pub params: Params,
    pub active: Vec<u32>,
    pub boxes: Vec<JointBox>,
}

impl OwnedTables {
    pub fn of(t: &Tables) -> Self {
        Self {
            params: *t.params,
            active: t.active.to_vec(),
            boxes: t.boxes.to_vec(),
        }
    }

    pub fn with<'a>(&'a self, thresholds: &'a [f32]) -> Tables<'a> {
        Tables {
            params: &self.params,
            active: &self.active,
            boxes: &self.boxes,
            thresholds,
        }
    }
}

/// How GPU and CPU agreed on the candidates so far (boundary cases, for the log).
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuStats {
    /// Candidates the GPU returned.
    pub returned: u64,
    /// Of those, re-evaluated on the CPU (the rest fell under a fresher threshold).
    pub reevaluated: u64,
    /// The CPU found infeasible, or in another tile.
    pub disagreed: u64,
    /// Largest |f_gpu - f_cpu| / max(1, |f_cpu|) among agreeing candidates.
    pub worst_fitness_rel: f32,
    /// Submits whose candidates overflowed the buffer and were rerun smaller.
    pub overflows: u64,
    /// Submits that returned more candidates than their own readback copied.
    pub second_reads: u64,
    pub submits: u64,
}

/// A dispatch: a contiguous piece of one batch of one ticket.
#[derive(Clone, Copy, Debug)]
struct Piece {
    ticket: u64,
    batch: usize,
    job: Job,
    /// Samples, up to 2^31.
    count: u64,
}

impl Piece {
    /// All of batch `b` as one (possibly oversized) piece.
    fn of(ticket: u64, batch: usize, b: &SampleBatch) -> Piece {
        let mut job = Job {
            stream: b.stream,
            ..Job::default()
        };
        match b.draw {
            Draw::Range { first, .. } => {
                job.first_lo = first as u32;
                job.first_hi = (first >> 32) as u32;
            }
            Draw::Boxes { per_tile, .. } => {
                job.boxes = 1;
                job.per_tile = per_tile;
            }
        }
        Piece {
            ticket,
            batch,
            job,
            count: b.samples(),
        }
    }

    /// Splits off the first `k` samples; `self` keeps the rest.
    fn split_front(&mut self, k: u64) -> Piece {
        let mut head = *self;
        head.count = k;
        head.job.count = k as u32;
        self.count -= k;
        self.job.count = self.count as u32;
        if self.job.boxes == 0 {
            let first =
                (self.job.first_lo as u64 | (self.job.first_hi as u64) << 32).wrapping_add(k);
            self.job.first_lo = first as u32;
            self.job.first_hi = (first >> 32) as u32;
        } else {
            let w = self.job.offset as u64 + k;
            let per = self.job.per_tile as u64;
            self.job.source_first += (w / per) as u32;
            self.job.offset = (w % per) as u32;
        }
        head
    }
}

struct TicketState {
    results: Vec<BatchResult>,
    raw: Vec<Vec<GpuCandidate>>,
    outstanding: usize,
}

struct InFlight {
    pieces: Vec<Piece>,
    submission: wgpu::SubmissionIndex,
    /// Candidate entries copied for readback in the same submit.
    copied: u32,
    counts_bytes: u64,
    samples: u64,
    submitted_at: Instant,
    /// Map callbacks: +1 ok, +1000 failed.
    mapped: Arc<AtomicU32>,
}

/// The entry points of `sample.wgsl` for one arm length.
struct Pipelines {
    sample: wgpu::ComputePipeline,
    finish_landed: wgpu::ComputePipeline,
    finish_survivors: wgpu::ComputePipeline,
    probe: wgpu::ComputePipeline,
}

struct Slot {
    jobs: wgpu::Buffer,
    landed: wgpu::Buffer,
    /// Rebuilt when a buffer grows.
    group: Option<wgpu::BindGroup>,
    counts: wgpu::Buffer,
    candidates: wgpu::Buffer,
    read_counts: wgpu::Buffer,
    read_candidates: wgpu::Buffer,
    busy: Option<InFlight>,
}

/// What the table buffers hold: params, active, boxes, sources.
type Written = (Params, Vec<u32>, Vec<JointBox>, Vec<u32>);

/// Buffers holding the current tables; replaced (and bind groups rebuilt) when too small.
struct TableBuffers {
    params: wgpu::Buffer,
    active: wgpu::Buffer,
    boxes: wgpu::Buffer,
    thresholds: wgpu::Buffer,
    sources: wgpu::Buffer,
    probe: wgpu::Buffer,
    /// What was last written, to know when pending work must be submitted before a rewrite.
    written: Option<Written>,
    tiles: usize,
    /// Columns and rows (inclusive) holding every active tile.
    tile_box: [u32; 4],
}

pub struct GpuSampler {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: AdapterSummary,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    /// Pipelines specialised on ((links, polygons, edges per polygon), drawing from boxes).
    pipelines: Vec<((Shape, bool), Pipelines)>,
    /// Entries of the landed buffer's first half: pass 1's masks, then pass 2's lists, per
    /// workgroup. Pass 2's survivors follow, from this entry on.
    landed_entries: u64,
    tables: TableBuffers,
    slots: Vec<Slot>,
    /// Submission order of busy slots.
    order: VecDeque<usize>,
    pending: VecDeque<Piece>,
    tickets: HashMap<u64, TicketState>,
    next_ticket: u64,
    errors: Arc<Mutex<Vec<String>>>,
    job_stride: u64,
    /// Candidates a submit may return; at most `cap_alloc`, what the buffers hold.
    cap: u32,
    cap_alloc: u32,
    max_workgroups: u32,
    max_probe: u64,
    max_piece: u64,
    /// Samples per submit, steered towards [`SUBMIT_SECONDS`] of GPU time.
    target: f64,
    /// Samples per second, measured on completed submits (sets timeouts).
    rate: f64,
    /// Candidates per sample, recent maximum: sizes the readback copy.
    cand_rate: f64,
    last_done: Instant,
    pool: rayon::ThreadPool,
    pub stats: GpuStats,
}

/// What the pipeline constants fix: links, polygons, edges per polygon.
type Shape = [u32; 3];

/// Words of the landed buffer whose first half holds `entries`: then pass 2's survivors, a
/// count and a list per workgroup, so a word more per workgroup, and a workgroup holds at
/// least WG_SIZE entries.
fn landed_words(entries: u64) -> u64 {
    2 * entries + entries / WG_SIZE as u64
}

fn shape(p: &Params) -> Shape {
    [p.n_links, p.n_polygons, p.poly_edges]
}

fn err(what: impl std::fmt::Display) -> SamplingError {
    SamplingError::Gpu(what.to_string())
}

impl GpuSampler {
    /// Opens a device on `adapter` and allocates the fixed buffers. `threads` is the host
    /// pool re-evaluating candidates (0: one per core).
    pub fn new(adapter: &wgpu::Adapter, threads: usize) -> Result<Self, SamplingError> {
        let info = AdapterSummary::of(&adapter.get_info());
        let al = adapter.limits();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: al.max_storage_buffer_binding_size,
            max_buffer_size: al.max_buffer_size,
            max_compute_workgroups_per_dimension: al.max_compute_workgroups_per_dimension,
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("preselect"),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| err(format!("cannot open a device on {info}: {e}")))?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        {
            let e = errors.clone();
            device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
                e.lock().expect("error list").push(error.to_string());
            }));
            let e = errors.clone();
            device.set_device_lost_callback(move |reason, msg| {
                e.lock()
                    .expect("error list")
                    .push(format!("device lost ({reason:?}): {msg}"));
            });
        }
        let scope_v = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let scope_m = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sample.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let entry =
            |binding: u32, ty: wgpu::BufferBindingType, dynamic: bool| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty,
                    has_dynamic_offset: dynamic,
                    min_binding_size: None,
                },
                count: None,
            };
        let ro = wgpu::BufferBindingType::Storage { read_only: true };
        let rw = wgpu::BufferBindingType::Storage { read_only: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sample"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform, false),
                entry(1, wgpu::BufferBindingType::Uniform, true),
                entry(2, ro, false),
                entry(3, ro, false),
                entry(4, ro, false),
                entry(5, ro, false),
                entry(6, rw, false),
                entry(7, rw, false),
                entry(8, rw, false),
                entry(9, rw, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sample"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let dl = device.limits();
        let job_stride = (std::mem::size_of::<Job>() as u64)
            .next_multiple_of(dl.min_uniform_buffer_offset_alignment as u64);
        let binding = dl.max_storage_buffer_binding_size.min(dl.max_buffer_size);
        let cap = MAX_CANDIDATES.min(binding / std::mem::size_of::<GpuCandidate>() as u64) as u32;
        let max_probe = (binding / std::mem::size_of::<ProbeOut>() as u64).min(1 << 18);
        let max_wg = dl.max_compute_workgroups_per_dimension as u64;
        let landed_entries =
            MAX_LANDED.min(binding / 4 * WG_SIZE as u64 / (2 * WG_SIZE as u64 + 1));
        // Workgroups may list up to WG_SIZE past a piece's count each: keep a margin. And
        // no invocation loops over more samples than its mask words hold.
        let max_piece = (landed_entries - landed_entries / SAMPLES_PER_INVOCATION)
            .min(max_wg * WG_SIZE as u64 * SAMPLES_PER_INVOCATION);
        let storage = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let cand_bytes = cap as u64 * std::mem::size_of::<GpuCandidate>() as u64;
        let slots = (0..2)
            .map(|_| Slot {
                jobs: storage(
                    "jobs",
                    job_stride * MAX_JOBS as u64,
                    U::UNIFORM | U::COPY_DST,
                ),
                landed: storage("landed", 4 * landed_words(landed_entries), U::STORAGE),
                counts: storage("counts", 16, U::STORAGE | U::COPY_DST | U::COPY_SRC),
                candidates: storage("candidates", cand_bytes, U::STORAGE | U::COPY_SRC),
                read_counts: storage("read counts", 16, U::MAP_READ | U::COPY_DST),
                read_candidates: storage("read candidates", cand_bytes, U::MAP_READ | U::COPY_DST),
                group: None,
                busy: None,
            })
            .collect();
        let tables = TableBuffers {
            params: storage(
                "params",
                std::mem::size_of::<Params>() as u64,
                U::UNIFORM | U::COPY_DST,
            ),
            active: storage("active", 16, U::STORAGE | U::COPY_DST),
            boxes: storage("boxes", 16, U::STORAGE | U::COPY_DST),
            thresholds: storage("thresholds", 16, U::STORAGE | U::COPY_DST),
            sources: storage("sources", 16, U::STORAGE | U::COPY_DST),
            probe: storage(
                "probe",
                std::mem::size_of::<ProbeOut>() as u64,
                U::STORAGE | U::COPY_SRC,
            ),
            written: None,
            tiles: 0,
            tile_box: [0; 4],
        };
        let oom = pollster::block_on(scope_m.pop());
        let invalid = pollster::block_on(scope_v.pop());
        if let Some(e) = oom.or(invalid) {
            return Err(err(format!("setting up {info}: {e}")));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(err)?;
        Ok(Self {
            device,
            queue,
            info,
            layout,
            pipeline_layout,
            module,
            pipelines: Vec::new(),
            landed_entries,
            tables,
            slots,
            order: VecDeque::new(),
            pending: VecDeque::new(),
            tickets: HashMap::new(),
            next_ticket: 0,
            errors,
            job_stride,
            cap,
            cap_alloc: cap,
            max_workgroups: dl.max_compute_workgroups_per_dimension,
            max_probe,
            max_piece,
            target: (1 << 20) as f64,
            rate: 0.0,
            cand_rate: 1.0,
            last_done: Instant::now(),
            pool,
            stats: GpuStats::default(),
        })
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.info
    }

    /// Returns fewer candidates per submit than the buffers hold (None: all), and forgets
    /// the measured rates, so the next submit is sized as if few would return: for tests of
    /// the overflow path.
    pub fn set_candidate_capacity(&mut self, cap: Option<u32>) {
        self.cap = cap.unwrap_or(self.cap_alloc).clamp(1, self.cap_alloc);
        self.cand_rate = 1e-6;
        self.target = (1 << 20) as f64;
    }

    /// Samples one submit aims to carry: [`SUBMIT_SECONDS`] at the measured rate, bounded
    /// by what the candidate buffer can take at the recent candidate rate.
    pub fn submit_samples(&self) -> u64 {
        let by_time = self.target as u64;
        let by_cap = (self.cap as f64 / 2.0 / self.cand_rate.max(1e-9)) as u64;
        by_time.min(by_cap).clamp(1 << 14, 1 << 36)
    }

    /// Largest dispatch: what the landed list holds, the adapter's workgroups per
    /// dimension.
    fn max_piece(&self) -> u64 {
        (self.max_workgroups as u64 * WG_SIZE as u64 * SAMPLES_PER_INVOCATION).min(self.max_piece)
    }

    fn check_errors(&self) -> Result<(), SamplingError> {
        let mut e = self.errors.lock().expect("error list");
        if e.is_empty() {
            return Ok(());
        }
        let msg = e.join("; ");
        e.clear();
        Err(err(format!("{}: {msg}", self.info.name)))
    }

    /// The pipelines for a scenario's shape drawing from boxes or the limits, compiled on
    /// first use.
    fn pipeline(&mut self, shape: Shape, boxes: bool) -> Result<usize, SamplingError> {
        if let Some(i) = self.pipelines.iter().position(|p| p.0 == (shape, boxes)) {
            return Ok(i);
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let [n, polygons, edges] = shape;
        let constants = [
            ("N_LINKS", n as f64),
            ("N_POLYGONS", polygons as f64),
            ("POLY_EDGES", edges as f64),
            ("BOXES", boxes as u32 as f64),
        ];
        let make = |entry: &str, layout: &wgpu::PipelineLayout| {
            self.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(layout),
                    module: &self.module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                })
        };
        let p = Pipelines {
            sample: make("sample", &self.pipeline_layout),
            finish_landed: make("finish_landed", &self.pipeline_layout),
            finish_survivors: make("finish_survivors", &self.pipeline_layout),
            probe: make("probe", &self.pipeline_layout),
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(err(format!(
                "compiling the kernel on {}: {e}",
                self.info.name
            )));
        }
        self.pipelines.push(((shape, boxes), p));
        Ok(self.pipelines.len() - 1)
    }

    /// Writes the tables, first submitting any pending work that still needs the old ones.
    fn upload(&mut self, t: &Tables, sources: &[u32]) -> Result<(), SamplingError> {
        let same = self.tables.written.as_ref().is_some_and(|(p, a, b, s)| {
            bytemuck::bytes_of(p) == bytemuck::bytes_of(t.params)
                && a == t.active
                && bytemuck::cast_slice::<_, u8>(b) == bytemuck::cast_slice::<_, u8>(t.boxes)
                && (sources.is_empty() || s == sources)
        });
        if !same {
            while !self.pending.is_empty() {
                self.advance()?;
            }
        }
        let tiles = t.active.len();
        assert!(tiles < 1 << TILE_BITS, "a grid of {tiles} tiles");
        let mut rebuilt = false;
        let dev = &self.device;
        let grow = |buf: &mut wgpu::Buffer, bytes: u64, rebuilt: &mut bool| {
            if buf.size() < bytes {
                *buf = dev.create_buffer(&wgpu::BufferDescriptor {
                    label: None,
                    size: bytes.next_power_of_two(),
                    usage: buf.usage(),
                    mapped_at_creation: false,
                });
                *rebuilt = true;
            }
        };
        let tb = &mut self.tables;
        grow(&mut tb.active, 4 * tiles as u64, &mut rebuilt);
        grow(&mut tb.thresholds, 4 * tiles as u64, &mut rebuilt);
        grow(&mut tb.boxes, 16 * t.boxes.len() as u64, &mut rebuilt);
        grow(&mut tb.sources, 4 * sources.len() as u64, &mut rebuilt);
        if tb.tiles < tiles {
            tb.tiles = tiles;
            for s in &mut self.slots {
                let bytes = 4 * (COUNTS_HEADER + MAX_JOBS as u64 * 2 * tiles as u64);
                grow(&mut s.counts, bytes, &mut rebuilt);
                grow(&mut s.read_counts, bytes, &mut rebuilt);
            }
        }
        if rebuilt {
            // In-flight submits keep their bind groups (and the old buffers) alive.
            for s in &mut self.slots {
                s.group = None;
            }
        }
        if !same {
            let q = &self.queue;
            q.write_buffer(&tb.params, 0, bytemuck::bytes_of(t.params));
            q.write_buffer(&tb.active, 0, bytemuck::cast_slice(t.active));
            if !t.boxes.is_empty() {
                q.write_buffer(&tb.boxes, 0, bytemuck::cast_slice(t.boxes));
            }
            if !sources.is_empty() {
                q.write_buffer(&tb.sources, 0, bytemuck::cast_slice(sources));
            }
            let kept_sources = if sources.is_empty() {
                tb.written.take().map(|w| w.3).unwrap_or_default()
            } else {
                sources.to_vec()
            };
            tb.written = Some((*t.params, t.active.to_vec(), t.boxes.to_vec(), kept_sources));
            // No active tile: an empty box (lo > hi) that keeps nothing.
            tb.tile_box = active_box(t.active, t.params.cols)
                .map_or([1, 0, 1, 0], |b| [b.col_lo, b.col_hi, b.row_lo, b.row_hi]);
        }
        // Thresholds only ever rise, and a looser one only returns more: always safe to
        // overwrite under work in flight.
        let loose: Vec<f32> = t.thresholds.iter().map(|&f| loosen(f)).collect();
        self.queue
            .write_buffer(&tb.thresholds, 0, bytemuck::cast_slice(&loose));
        Ok(())
    }

    fn bind_group(&mut self, s: usize) {
        if self.slots[s].group.is_some() {
            return;
        }
        let tb = &self.tables;
        let slot = &self.slots[s];
        fn entry(binding: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            }
        }
        let job = wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &slot.jobs,
                offset: 0,
                size: wgpu::BufferSize::new(std::mem::size_of::<Job>() as u64),
            }),
        };
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sample"),
            layout: &self.layout,
            entries: &[
                entry(0, &tb.params),
                job,
                entry(2, &tb.active),
                entry(3, &tb.boxes),
                entry(4, &tb.thresholds),
                entry(5, &tb.sources),
                entry(6, &slot.counts),
                entry(7, &slot.candidates),
                entry(8, &tb.probe),
                entry(9, &slot.landed),
            ],
        });
        self.slots[s].group = Some(group);
    }

    /// Queues a ticket's batches; starts as much as the free slots take.
    pub fn submit(&mut self, t: &Tables, batches: &[SampleBatch]) -> Result<u64, SamplingError> {
        self.check_errors()?;
        // One sources table at a time: a Boxes ticket carries its own.
        let mut sources: &[u32] = &[];
        for b in batches {
            if let Draw::Boxes { sources: s, .. } = b.draw {
                assert!(
                    sources.is_empty() || sources == s,
                    "one sources table per ticket"
                );
                sources = s;
            }
        }
        for b in batches {
            self.pipeline(shape(t.params), matches!(b.draw, Draw::Boxes { .. }))?;
        }
        self.upload(t, sources)?;
        let id = self.next_ticket;
        self.next_ticket += 1;
        let max_piece = self.max_piece();
        let mut outstanding = 0;
        for (bi, b) in batches.iter().enumerate() {
            let mut piece = Piece::of(id, bi, b);
            while piece.count > 0 {
                let k = piece.count.min(max_piece);
                self.pending.push_back(piece.split_front(k));
                outstanding += 1;
            }
        }
        let tiles = t.active.len();
        self.tickets.insert(
            id,
            TicketState {
                results: (0..batches.len())
                    .map(|_| BatchResult::empty(tiles))
                    .collect(),
                raw: vec![Vec::new(); batches.len()],
                outstanding,
            },
        );
        while self.launch()? {}
        Ok(id)
    }

    /// Submits the next pending pieces into a free slot; false when none is free or nothing
    /// is pending.
    fn launch(&mut self) -> Result<bool, SamplingError> {
        let Some(s) = (0..self.slots.len()).find(|&s| self.slots[s].busy.is_none()) else {
            return Ok(false);
        };
        if self.pending.is_empty() {
            return Ok(false);
        }
        let budget = self.submit_samples();
        let mut pieces = Vec::new();
        let mut samples = 0u64;
        while pieces.len() < MAX_JOBS && samples < budget {
            let Some(front) = self.pending.front_mut() else {
                break;
            };
            let room = budget - samples;
            let p = if front.count > room {
                if let Some(t) = self.tickets.get_mut(&front.ticket) {
                    t.outstanding += 1;
                }
                front.split_front(room)
            } else {
                let p = *front;
                self.pending.pop_front();
                p
            };
            samples += p.count;
            pieces.push(p);
        }
        let tiles = self.tables.tiles as u32;
        let shape = shape(&self.tables.written.as_ref().expect("uploaded").0);
        let [col_lo, col_hi, row_lo, row_hi] = self.tables.tile_box;
        let mut jobs = vec![0u8; self.job_stride as usize * pieces.len()];
        let mut dispatch = Vec::new();
        for (j, p) in pieces.iter_mut().enumerate() {
            let pi = self.pipeline(shape, p.job.boxes != 0)?;
            (p.job.col_lo, p.job.col_hi, p.job.row_lo, p.job.row_hi) =
                (col_lo, col_hi, row_lo, row_hi);
            let wg = p
                .count
                .div_ceil(WG_SIZE as u64 * SAMPLES_PER_INVOCATION)
                .clamp(1, self.max_workgroups as u64);
            p.job.iters = p.count.div_ceil(wg * WG_SIZE as u64) as u32;
            p.job.counts_base = COUNTS_HEADER as u32 + j as u32 * 2 * tiles;
            p.job.cap = self.cap;
            p.job.tag = j as u32;
            p.job.survivors_at = self.landed_entries as u32;
            debug_assert!(wg * p.job.iters as u64 * WG_SIZE as u64 <= self.landed_entries);
            debug_assert!(
                wg * (p.job.iters as u64 * WG_SIZE as u64 + 1)
                    <= landed_words(self.landed_entries) - self.landed_entries
            );
            debug_assert!(p.job.iters as u64 <= SAMPLES_PER_INVOCATION);
            let at = j * self.job_stride as usize;
            jobs[at..at + std::mem::size_of::<Job>()].copy_from_slice(bytemuck::bytes_of(&p.job));
            dispatch.push((wg as u32, pi));
        }
        let counts_bytes = 4 * (COUNTS_HEADER + pieces.len() as u64 * 2 * tiles as u64);
        let copied = ((self.cand_rate * samples as f64 * 2.0) as u64 + 4096).min(self.cap as u64);
        self.queue.write_buffer(&self.slots[s].jobs, 0, &jobs);
        self.bind_group(s);
        let slot = &self.slots[s];
        let group = slot.group.as_ref().expect("just built");
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.clear_buffer(&slot.counts, 0, Some(counts_bytes));
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            // The landed list is reused dispatch after dispatch: WebGPU orders each
            // dispatch's writes before the next one's reads.
            for (j, &(wg, pi)) in dispatch.iter().enumerate() {
                let p = &self.pipelines[pi].1;
                let offset = (j as u64 * self.job_stride) as u32;
                pass.set_bind_group(0, group, &[offset]);
                pass.set_pipeline(&p.sample);
                pass.dispatch_workgroups(wg, 1, 1);
                pass.set_pipeline(&p.finish_landed);
                pass.dispatch_workgroups(wg, 1, 1);
                pass.set_pipeline(&p.finish_survivors);
                pass.dispatch_workgroups(wg, 1, 1);
            }
        }
        enc.copy_buffer_to_buffer(&slot.counts, 0, &slot.read_counts, 0, counts_bytes);
        enc.copy_buffer_to_buffer(&slot.candidates, 0, &slot.read_candidates, 0, copied * 16);
        let submission = self.queue.submit([enc.finish()]);
        let mapped = Arc::new(AtomicU32::new(0));
        for (buf, bytes) in [
            (&slot.read_counts, counts_bytes),
            (&slot.read_candidates, copied * 16),
        ] {
            let m = mapped.clone();
            buf.map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
                m.fetch_add(if r.is_ok() { 1 } else { 1000 }, Ordering::SeqCst);
            });
        }
        self.slots[s].busy = Some(InFlight {
            pieces,
            submission,
            copied: copied as u32,
            counts_bytes,
            samples,
            submitted_at: Instant::now(),
            mapped,
        });
        self.order.push_back(s);
        self.stats.submits += 1;
        self.check_errors()?;
        Ok(true)
    }

    /// Waits for a submit, failing instead of hanging.
    fn wait(&self, submission: wgpu::SubmissionIndex, expected: f64) -> Result<(), SamplingError> {
        let timeout = Duration::from_secs_f64((expected * 50.0).max(60.0));
        match self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(timeout),
        }) {
            Ok(_) => self.check_errors(),
            Err(wgpu::PollError::Timeout) => {
                self.check_errors()?;
                Err(err(format!(
                    "{} did not finish a submit within {:.0} s (hung, or far slower than \
                     measured)",
                    self.info.name,
                    timeout.as_secs_f64()
                )))
            }
            Err(e) => Err(err(e)),
        }
    }

    /// Completes the oldest submit, or launches one if none is in flight.
    fn advance(&mut self) -> Result<(), SamplingError> {
        while self.launch()? {}
        let Some(s) = self.order.pop_front() else {
            return Ok(());
        };
        let f = self.slots[s].busy.take().expect("busy slot");
        let expected = f.samples as f64 / self.rate.max(1e5);
        self.wait(f.submission.clone(), expected)?;
        if f.mapped.load(Ordering::SeqCst) != 2 {
            return Err(err("mapping a readback buffer failed"));
        }
        let now = Instant::now();
        let gpu_seconds = (now - f.submitted_at.max(self.last_done)).as_secs_f64();
        self.last_done = now;
        // Multiplicative steering: per-submit overheads make small submits look slow, so
        // a rate-based size would stay small.
        if f.samples as f64 >= 0.5 * self.target {
            let ratio = (SUBMIT_SECONDS / gpu_seconds.max(1e-6)).clamp(0.5, 2.0);
            self.target = (self.target * ratio).clamp((1 << 14) as f64, (1u64 << 36) as f64);
        }
        let r = f.samples as f64 / gpu_seconds.max(1e-6);
        self.rate = if self.rate == 0.0 {
            r
        } else {
            0.5 * (self.rate + r)
        };
        let slot = &self.slots[s];
        let counts: Vec<u32> = {
            let v = slot
                .read_counts
                .slice(0..f.counts_bytes)
                .get_mapped_range()
                .map_err(err)?;
            bytemuck::cast_slice(&v).to_vec()
        };
        slot.read_counts.unmap();
        let total = counts[0];
        let mut cands: Vec<GpuCandidate> = {
            let v = slot
                .read_candidates
                .slice(0..f.copied as u64 * 16)
                .get_mapped_range()
                .map_err(err)?;
            bytemuck::cast_slice(&v[..total.min(f.copied) as usize * 16]).to_vec()
        };
        slot.read_candidates.unmap();
        let rate = total as f64 / f.samples.max(1) as f64;
        self.cand_rate = rate.max(0.5 * self.cand_rate).max(1e-6);
        if total > self.cap {
            // Overflow: rerun these pieces in submits the buffer can take.
            self.stats.overflows += 1;
            for p in f.pieces.into_iter().rev() {
                if self.tickets.contains_key(&p.ticket) {
                    self.pending.push_front(p);
                }
            }
            return Ok(());
        }
        if total > f.copied {
            self.stats.second_reads += 1;
            cands.extend(self.read_rest(s, f.copied, total)?);
        }
        self.stats.returned += total as u64;
        let tiles = self.tables.tiles;
        let mut by_tag: Vec<Vec<GpuCandidate>> = vec![Vec::new(); f.pieces.len()];
        for c in cands {
            by_tag[(c.tile >> TILE_BITS) as usize].push(GpuCandidate {
                tile: c.tile & ((1 << TILE_BITS) - 1),
                ..c
            });
        }
        for (j, (p, mine)) in f.pieces.iter().zip(by_tag).enumerate() {
            let Some(t) = self.tickets.get_mut(&p.ticket) else {
                continue; // discarded
            };
            let r = &mut t.results[p.batch];
            let base = COUNTS_HEADER as usize + j * 2 * tiles;
            for tile in 0..r.landed.len() {
                r.landed[tile] += counts[base + 2 * tile] as u64;
                r.feasible[tile] += counts[base + 2 * tile + 1] as u64;
            }
            r.samples += p.count;
            t.raw[p.batch].extend(mine);
            t.outstanding -= 1;
        }
        Ok(())
    }

    /// Reads candidates `from..to` of slot `s` that the submit's own copy did not cover.
    fn read_rest(&self, s: usize, from: u32, to: u32) -> Result<Vec<GpuCandidate>, SamplingError> {
        let slot = &self.slots[s];
        let bytes = (to - from) as u64 * 16;
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.copy_buffer_to_buffer(
            &slot.candidates,
            from as u64 * 16,
            &slot.read_candidates,
            0,
            bytes,
        );
        let sub = self.queue.submit([enc.finish()]);
        let mapped = Arc::new(AtomicU32::new(0));
        let m = mapped.clone();
        slot.read_candidates
            .map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
                m.fetch_add(if r.is_ok() { 1 } else { 1000 }, Ordering::SeqCst);
            });
        self.wait(sub, 1.0)?;
        if mapped.load(Ordering::SeqCst) != 1 {
            return Err(err("mapping a readback buffer failed"));
        }
        let out = {
            let v = slot
                .read_candidates
                .slice(0..bytes)
                .get_mapped_range()
                .map_err(err)?;
            bytemuck::cast_slice(&v).to_vec()
        };
        slot.read_candidates.unmap();
        Ok(out)
    }

    /// Waits for a ticket and returns its batches' results: every returned candidate
    /// re-evaluated by the CPU kernel, kept if feasible there and at least `thresholds` of
    /// its (CPU) tile.
    pub fn collect(
        &mut self,
        ticket: u64,
        batches: &[OwnedBatch],
        tables: &OwnedTables,
        thresholds: &[f32],
    ) -> Result<Vec<BatchResult>, SamplingError> {
        while self.tickets[&ticket].outstanding > 0 {
            self.advance()?;
        }
        while self.launch()? {}
        let t = self.tickets.remove(&ticket).expect("a live ticket");
        let mut out = t.results;
        let n = tables.params.n();
        let mut stats = GpuStats::default();
        for ((b, raw), r) in batches.iter().zip(t.raw).zip(out.iter_mut()) {
            let per_tile = match b.draw {
                OwnedDraw::Boxes { per_tile, .. } => per_tile as u64,
                OwnedDraw::Range { .. } => 0,
            };
            let stream = b.stream;
            let checked: Vec<(Option<Candidate>, bool, f32)> = self.pool.install(|| {
                raw.par_iter()
                    .filter(|c| c.fitness >= loosen(thresholds[c.tile as usize]))
                    .map(|c| {
                        let index = c.index();
                        let source = match index.checked_div(per_tile) {
                            None => Source::Limits,
                            Some(src) => {
                                let src = src as usize;
                                Source::Box(&tables.boxes[src * n..src * n + n])
                            }
                        };
                        let o = kernel::evaluate(
                            &tables.params,
                            stream,
                            index,
                            source,
                            &tables.active,
                            &tables.boxes,
                        );
                        let agree = o.verdict == Verdict::Feasible && o.tile == c.tile as i32;
                        let rel = if agree {
                            (c.fitness - o.fitness).abs() / o.fitness.abs().max(1.0)
                        } else {
                            0.0
                        };
                        let keep = o.verdict == Verdict::Feasible
                            && o.fitness >= thresholds[o.tile as usize];
                        let cand = keep.then(|| Candidate {
                            tile: o.tile as u32,
                            fitness: o.fitness,
                            stream,
                            index,
                            beta: o.pose.beta,
                            end: [o.pose.px[n - 1], o.pose.py[n - 1]],
                        });
                        (cand, !agree, rel)
                    })
                    .collect()
            });
            stats.reevaluated += checked.len() as u64;
            for (c, disagreed, rel) in checked {
                stats.disagreed += disagreed as u64;
                stats.worst_fitness_rel = stats.worst_fitness_rel.max(rel);
                if let Some(c) = c {
                    r.candidates.push(c);
                }
            }
        }
        self.stats.reevaluated += stats.reevaluated;
        self.stats.disagreed += stats.disagreed;
        self.stats.worst_fitness_rel = self.stats.worst_fitness_rel.max(stats.worst_fitness_rel);
        Ok(out)
    }

    /// Forgets a ticket: its pending pieces are dropped, its in-flight results ignored.
    pub fn discard(&mut self, ticket: u64) {
        self.tickets.remove(&ticket);
        self.pending.retain(|p| p.ticket != ticket);
    }

    /// Every output (twin of `kernel::evaluate`) of samples `skip .. skip + count` of
    /// `batch`, handed to `each` in chunks with the number of the chunk's first sample; for
    /// the parity tests. Runs after all queued work.
    pub fn probe(
        &mut self,
        t: &Tables,
        batch: &SampleBatch,
        skip: u64,
        count: u64,
        mut each: impl FnMut(u64, &[ProbeOut]),
    ) -> Result<(), SamplingError> {
        let sources = match batch.draw {
            Draw::Boxes { sources, .. } => sources,
            Draw::Range { .. } => &[],
        };
        let pi = self.pipeline(shape(t.params), !sources.is_empty())?;
        self.upload(t, sources)?;
        while !self.order.is_empty() || !self.pending.is_empty() {
            self.advance()?;
        }
        let bytes = self.max_probe * std::mem::size_of::<ProbeOut>() as u64;
        if self.tables.probe.size() < bytes {
            self.tables.probe = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("probe"),
                size: bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            for s in &mut self.slots {
                s.group = None;
            }
        }
        let read = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe read"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut rest = Piece::of(u64::MAX, 0, batch);
        assert!(skip + count <= rest.count, "probing past the batch");
        let mut skipped = 0;
        while skipped < skip {
            let k = (skip - skipped).min(1 << 31);
            rest.split_front(k);
            skipped += k;
        }
        rest.count = count;
        let mut done = skip;
        while rest.count > 0 {
            let k = rest.count.min(self.max_probe);
            let mut p = rest.split_front(k);
            let wg = k
                .div_ceil(WG_SIZE as u64 * SAMPLES_PER_INVOCATION)
                .clamp(1, self.max_workgroups as u64);
            p.job.iters = k.div_ceil(wg * WG_SIZE as u64) as u32;
            self.queue
                .write_buffer(&self.slots[0].jobs, 0, bytemuck::bytes_of(&p.job));
            self.bind_group(0);
            let size = k * std::mem::size_of::<ProbeOut>() as u64;
            let mut enc = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
                pass.set_pipeline(&self.pipelines[pi].1.probe);
                pass.set_bind_group(0, self.slots[0].group.as_ref().expect("built"), &[0]);
                pass.dispatch_workgroups(wg as u32, 1, 1);
            }
            enc.copy_buffer_to_buffer(&self.tables.probe, 0, &read, 0, size);
            let sub = self.queue.submit([enc.finish()]);
            let ok = Arc::new(AtomicU32::new(0));
            let o = ok.clone();
            read.map_async(wgpu::MapMode::Read, 0..size, move |r| {
                o.store(if r.is_ok() { 1 } else { 2 }, Ordering::SeqCst);
            });
            self.wait(sub, 10.0)?;
            if ok.load(Ordering::SeqCst) != 1 {
                return Err(err("mapping the probe readback failed"));
            }
            {
                let v = read.slice(0..size).get_mapped_range().map_err(err)?;
                each(done, bytemuck::cast_slice(&v));
            }
            read.unmap();
            done += k;
        }
        Ok(())
    }
}

impl GpuSampler {
    /// Seconds to copy `bytes` of a storage buffer back to the host and read them: what
    /// returning more per candidate would cost.
    pub fn readback_seconds(&mut self, bytes: u64) -> Result<f64, SamplingError> {
        let bytes = bytes.min(self.device.limits().max_buffer_size) & !255;
        let make = |usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback test"),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let (src, dst) = (
            make(U::STORAGE | U::COPY_SRC),
            make(U::MAP_READ | U::COPY_DST),
        );
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let start = Instant::now();
            let mut enc = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            enc.copy_buffer_to_buffer(&src, 0, &dst, 0, bytes);
            let sub = self.queue.submit([enc.finish()]);
            let ok = Arc::new(AtomicU32::new(0));
            let o = ok.clone();
            dst.map_async(wgpu::MapMode::Read, .., move |r| {
                o.store(if r.is_ok() { 1 } else { 2 }, Ordering::SeqCst);
            });
            self.wait(sub, 10.0)?;
            if ok.load(Ordering::SeqCst) != 1 {
                return Err(err("mapping a readback buffer failed"));
            }
            let copy: Vec<u8> = dst.get_mapped_range(..).map_err(err)?.to_vec();
            std::hint::black_box(&copy);
            dst.unmap();
            best = best.min(start.elapsed().as_secs_f64());
        }
        Ok(best)
    }
}

/// A threshold as the GPU tests it: looser by [`THRESHOLD_SLACK`], relative (and absolute
/// near zero), so a sample the CPU keeps is not lost to the GPU's last bits.
pub fn loosen(f: f32) -> f32 {
    if f.is_finite() {
        f - THRESHOLD_SLACK * f.abs().max(1.0)
    } else {
        f
    }
}
