//! The buffers: two slots of per-submit buffers (one computing while the host reads the
//! other), the tables every dispatch reads, and the bind group joining them to the
//! bindings of `shaders/passes.wgsl`.

use super::layout::{
    BINDINGS, BindingKind, BufferSizes, Job, MAX_JOBS, MIN_BUFFER_BYTES, TILE_BITS, binding_index,
};
use super::schedule::InFlight;
use super::{GpuSampler, loosen};
use crate::sampling::active_box;
use crate::sampling::{JointBox, Params, SamplingError, Tables};
use std::mem::{size_of, size_of_val};
use wgpu::BufferUsages as U;

/// One submit's buffers.
pub struct Slot {
    pub jobs: wgpu::Buffer,
    pub landed: wgpu::Buffer,
    /// Rebuilt when a buffer grows.
    pub group: Option<wgpu::BindGroup>,
    pub counts: wgpu::Buffer,
    pub candidates: wgpu::Buffer,
    pub read_counts: wgpu::Buffer,
    pub read_candidates: wgpu::Buffer,
    pub busy: Option<InFlight>,
}

/// What the table buffers hold: params, active, boxes, sources.
type Written = (Params, Vec<u32>, Vec<JointBox>, Vec<u32>);

/// Buffers holding the current tables; replaced (and bind groups rebuilt) when too small.
pub struct TableBuffers {
    pub params: wgpu::Buffer,
    pub active: wgpu::Buffer,
    pub boxes: wgpu::Buffer,
    pub thresholds: wgpu::Buffer,
    pub sources: wgpu::Buffer,
    pub probe: wgpu::Buffer,
    /// What was last written, to know when pending work must be submitted before a rewrite.
    pub written: Option<Written>,
    pub tiles: usize,
    /// Columns and rows (inclusive) holding every active tile, as the jobs carry them.
    pub tile_box: [u32; 4],
}

fn buffer(device: &wgpu::Device, label: &str, size: u64, usage: U) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(MIN_BUFFER_BYTES),
        usage,
        mapped_at_creation: false,
    })
}

/// Replaces `buf` by one of at least `bytes` (the next power of two, so that growing tables
/// reallocate rarely) if it is smaller; true if it did.
fn grow(device: &wgpu::Device, buf: &mut wgpu::Buffer, bytes: u64) -> bool {
    if buf.size() >= bytes {
        return false;
    }
    *buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: bytes.next_power_of_two(),
        usage: buf.usage(),
        mapped_at_creation: false,
    });
    true
}

impl Slot {
    /// The counts buffers start at their least and grow with the grid (`upload`).
    pub fn new(device: &wgpu::Device, sizes: &BufferSizes) -> Self {
        let candidates = BufferSizes::candidate_bytes(sizes.candidates as u64);
        Slot {
            jobs: buffer(device, "jobs", sizes.jobs_bytes(), U::UNIFORM | U::COPY_DST),
            landed: buffer(device, "landed", sizes.landed_bytes(), U::STORAGE),
            counts: buffer(device, "counts", 0, U::STORAGE | U::COPY_DST | U::COPY_SRC),
            candidates: buffer(device, "candidates", candidates, U::STORAGE | U::COPY_SRC),
            read_counts: buffer(device, "read counts", 0, U::MAP_READ | U::COPY_DST),
            read_candidates: buffer(
                device,
                "read candidates",
                candidates,
                U::MAP_READ | U::COPY_DST,
            ),
            group: None,
            busy: None,
        }
    }
}

impl TableBuffers {
    /// The tables start at their least and grow with the scenario (`upload`).
    pub fn new(device: &wgpu::Device) -> Self {
        let params = size_of::<Params>() as u64;
        let probe = BufferSizes::probe_bytes(1);
        TableBuffers {
            params: buffer(device, "params", params, U::UNIFORM | U::COPY_DST),
            active: buffer(device, "active", 0, U::STORAGE | U::COPY_DST),
            boxes: buffer(device, "boxes", 0, U::STORAGE | U::COPY_DST),
            thresholds: buffer(device, "thresholds", 0, U::STORAGE | U::COPY_DST),
            sources: buffer(device, "sources", 0, U::STORAGE | U::COPY_DST),
            probe: buffer(device, "probe", probe, U::STORAGE | U::COPY_SRC),
            written: None,
            tiles: 0,
            tile_box: [0; 4],
        }
    }

    /// Whether the tables hold `t` and `sources` already (no sources: any will do).
    fn hold(&self, t: &Tables, sources: &[u32]) -> bool {
        self.written.as_ref().is_some_and(|(p, a, b, s)| {
            bytemuck::bytes_of(p) == bytemuck::bytes_of(t.params)
                && a == t.active
                && bytemuck::cast_slice::<_, u8>(b) == bytemuck::cast_slice::<_, u8>(t.boxes)
                && (sources.is_empty() || s == sources)
        })
    }
}

/// The layout of the kernel's bindings, `@group(0)` of `shaders/passes.wgsl`, from
/// [`BINDINGS`].
pub fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = BINDINGS
        .iter()
        .map(|b| {
            let (ty, dynamic) = match b.kind {
                BindingKind::Uniform => (wgpu::BufferBindingType::Uniform, false),
                BindingKind::DynamicUniform => (wgpu::BufferBindingType::Uniform, true),
                BindingKind::ReadOnly => {
                    (wgpu::BufferBindingType::Storage { read_only: true }, false)
                }
                BindingKind::ReadWrite => {
                    (wgpu::BufferBindingType::Storage { read_only: false }, false)
                }
            };
            wgpu::BindGroupLayoutEntry {
                binding: b.index,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty,
                    has_dynamic_offset: dynamic,
                    min_binding_size: None,
                },
                count: None,
            }
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("sample"),
        entries: &entries,
    })
}

impl GpuSampler {
    /// Writes the tables, first submitting any pending work that still needs the old ones.
    pub(super) fn upload(&mut self, t: &Tables, sources: &[u32]) -> Result<(), SamplingError> {
        let same = self.tables.hold(t, sources);
        if !same {
            while !self.pending.is_empty() {
                self.advance()?;
            }
        }
        let tiles = t.active.len();
        assert!(tiles < 1 << TILE_BITS, "a grid of {tiles} tiles");
        if self.grow_tables(t, sources) {
            // In-flight submits keep their bind groups (and the old buffers) alive.
            for s in &mut self.slots {
                s.group = None;
            }
        }
        let tb = &mut self.tables;
        if !same {
            let q = &self.dev.queue;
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
        self.dev
            .queue
            .write_buffer(&tb.thresholds, 0, bytemuck::cast_slice(&loose));
        Ok(())
    }

    /// Grows the table buffers, and the counts buffers with the grid, to what `t` needs;
    /// true if any was replaced.
    fn grow_tables(&mut self, t: &Tables, sources: &[u32]) -> bool {
        let dev = &self.dev.device;
        let tb = &mut self.tables;
        let tiles = t.active.len();
        let mut rebuilt = grow(dev, &mut tb.active, size_of_val(t.active) as u64);
        rebuilt |= grow(dev, &mut tb.thresholds, (tiles * size_of::<f32>()) as u64);
        rebuilt |= grow(dev, &mut tb.boxes, size_of_val(t.boxes) as u64);
        rebuilt |= grow(dev, &mut tb.sources, size_of_val(sources) as u64);
        if tb.tiles < tiles {
            tb.tiles = tiles;
            let bytes = BufferSizes::counts_bytes(MAX_JOBS, tiles);
            for s in &mut self.slots {
                rebuilt |= grow(dev, &mut s.counts, bytes);
                rebuilt |= grow(dev, &mut s.read_counts, bytes);
            }
        }
        rebuilt
    }

    /// Makes sure the probe buffer holds `samples` outputs.
    pub(super) fn grow_probe(&mut self, samples: u64) {
        let bytes = BufferSizes::probe_bytes(samples);
        if grow_exact(&self.dev.device, &mut self.tables.probe, "probe", bytes) {
            for s in &mut self.slots {
                s.group = None;
            }
        }
    }

    /// Builds the bind group of slot `s` if a buffer changed since it was last built.
    pub(super) fn bind_group(&mut self, s: usize) {
        if self.slots[s].group.is_none() {
            let group = self.make_bind_group(s);
            self.slots[s].group = Some(group);
        }
    }

    fn make_bind_group(&self, s: usize) -> wgpu::BindGroup {
        let tb = &self.tables;
        let slot = &self.slots[s];
        // Each buffer by the shader's name of its binding.
        fn entry<'a>(name: &str, b: &'a wgpu::Buffer) -> wgpu::BindGroupEntry<'a> {
            wgpu::BindGroupEntry {
                binding: binding_index(name),
                resource: b.as_entire_binding(),
            }
        }
        let job = wgpu::BindGroupEntry {
            binding: binding_index("job"),
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &slot.jobs,
                offset: 0,
                size: wgpu::BufferSize::new(size_of::<Job>() as u64),
            }),
        };
        self.dev
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("sample"),
                layout: &self.bind_group_layout,
                entries: &[
                    entry("params", &tb.params),
                    job,
                    entry("active_tiles", &tb.active),
                    entry("boxes", &tb.boxes),
                    entry("thresholds", &tb.thresholds),
                    entry("sources", &tb.sources),
                    entry("counts", &slot.counts),
                    entry("candidates", &slot.candidates),
                    entry("probe_out", &tb.probe),
                    entry("landed", &slot.landed),
                ],
            })
    }
}

/// Replaces `buf` by one of exactly `bytes` if it is smaller (the probe's, sized once for
/// its largest dispatch); true if it did.
fn grow_exact(device: &wgpu::Device, buf: &mut wgpu::Buffer, label: &str, bytes: u64) -> bool {
    if buf.size() >= bytes {
        return false;
    }
    *buf = buffer(device, label, bytes, buf.usage());
    true
}
