//! The GPU executor: the kernel of `shaders/` through wgpu (Vulkan, Metal, DX12; lavapipe
//! counts, being Vulkan). Each dispatch runs three passes over many samples per invocation,
//! each on the survivors of the last so that SIMD lanes stay busy (they would otherwise idle,
//! or on lavapipe run, through the long tests of the few): `sample` draws every sample and
//! marks (one bit each) those landing in an active tile, `finish_landed` lists the marked
//! ones of its workgroup, counts them and runs every test but F1, listing the survivors, and
//! `finish_survivors` runs F1 and the fitness on those. Only candidates that can still enter
//! a pool come back, as (tile, fitness, key); the sampling layer re-evaluates each with the
//! scalar CPU kernel (`sampling/reevaluate.rs`), so this module only runs the device.
//!
//! Memory is fixed at creation: a batch of any size is cut into dispatches, dispatches are
//! grouped into submits of about [`SUBMIT_SECONDS`] of work, and two submits are in flight.
//!
//! One concern a file: `adapter` (finding one, opening a device, its errors and waits),
//! `pipelines` (the joined source and its compiled entry points), `layout` (the structs
//! shared with the WGSL and every buffer size), `buffers` (allocation, tables, bind
//! groups), `schedule` (tickets into dispatches and submits), `readback` (the one read),
//! `probe` (every output of chosen samples, for the tests).

mod adapter;
mod buffers;
mod layout;
mod pipelines;
mod probe;
mod readback;
mod schedule;

pub use adapter::{AdapterSummary, Device, find_adapter, instance};
pub use layout::ProbeOut;
pub use layout::{
    BINDINGS, Binding, BindingKind, GpuCandidate, Job, SAMPLES_PER_INVOCATION, WG_SIZE,
};
pub use pipelines::{SHADER, SHADER_FILES, shader_header};
pub use readback::submit_and_read;
pub use schedule::Returned;

use super::SamplingError;
use buffers::{Slot, TableBuffers};
use layout::BufferSizes;
use pipelines::Pipelines;
use schedule::{Piece, Steering, TicketState};
use std::collections::{HashMap, VecDeque};

/// Work per submit: a launch costs far more under wgpu than under CUDA.
pub const SUBMIT_SECONDS: f64 = 0.025;
/// The GPU fitness may differ from the CPU's in the last bits (an approximate sqrt): the
/// threshold test on the GPU is this much looser, relative, so boundary cases come back.
const THRESHOLD_SLACK: f32 = 1e-5;

/// A threshold as the GPU tests it: looser by [`THRESHOLD_SLACK`], relative (and absolute
/// near zero), so a sample the CPU keeps is not lost to the GPU's last bits.
pub fn loosen(f: f32) -> f32 {
    if f.is_finite() {
        f - THRESHOLD_SLACK * f.abs().max(1.0)
    } else {
        f
    }
}

/// What the device did so far, for the log and the tests of the overflow paths.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuStats {
    /// Candidates the GPU returned.
    pub returned: u64,
    /// Submits whose candidates overflowed the buffer and were rerun smaller.
    pub overflows: u64,
    /// Submits that returned more candidates than their own readback copied.
    pub second_reads: u64,
    pub submits: u64,
}

pub struct GpuSampler {
    dev: Device,
    bind_group_layout: wgpu::BindGroupLayout,
    pipelines: Pipelines,
    sizes: BufferSizes,
    tables: TableBuffers,
    slots: Vec<Slot>,
    /// Submission order of busy slots.
    order: VecDeque<usize>,
    pending: VecDeque<Piece>,
    tickets: HashMap<u64, TicketState>,
    next_ticket: u64,
    /// Candidates a submit may return; at most `sizes.candidates`, what the buffers hold.
    cap: u32,
    steering: Steering,
    pub stats: GpuStats,
}

fn err(what: impl std::fmt::Display) -> SamplingError {
    SamplingError::Gpu(what.to_string())
}

impl GpuSampler {
    /// Opens a device on `adapter` and allocates the fixed buffers.
    pub fn new(adapter: &wgpu::Adapter) -> Result<Self, SamplingError> {
        let dev = Device::open(adapter)?;
        let sizes = BufferSizes::new(&dev.device.limits());
        let (bind_group_layout, pipelines, tables, slots) = dev.guarded("setting up", || {
            let layout = buffers::bind_group_layout(&dev.device);
            let pipelines = Pipelines::new(&dev, &layout);
            let tables = TableBuffers::new(&dev.device);
            let slots = (0..2).map(|_| Slot::new(&dev.device, &sizes)).collect();
            (layout, pipelines, tables, slots)
        })?;
        Ok(Self {
            dev,
            bind_group_layout,
            pipelines,
            sizes,
            tables,
            slots,
            order: VecDeque::new(),
            pending: VecDeque::new(),
            tickets: HashMap::new(),
            next_ticket: 0,
            cap: sizes.candidates,
            steering: Steering::new(),
            stats: GpuStats::default(),
        })
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.dev.info
    }
}
