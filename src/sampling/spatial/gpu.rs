//! The spatial kernel on a GPU, through wgpu: `shaders/spatial.wgsl` joined after the
//! stream, the trigonometry and the capsule distances, behind a header of the constants it
//! shares with the Rust. The `probe` entry point returns every output of each sample, so
//! the parity test holds it to [`kernel::evaluate`](super::kernel::evaluate) sample by
//! sample.

use super::kernel::{
    FLAG_APPROACH, FLAG_FLOOR, FLAG_REFINE, FLAG_SELF, MAX_POINTS, SpatialParams, SpatialVerdict,
};
use crate::sampling::SamplingError;
use crate::sampling::gpu::{Device, submit_and_read};
use crate::sampling::kernel::{JointBox, constant_name};
use crate::scenario::MAX_LINKS;
use crate::scenario::spatial::{MAX_CAPSULES, MAX_JOINTS, MAX_SPATIAL_OBSTACLES};
use std::fmt::Write;
use wgpu::util::DeviceExt;

/// The files of `shaders/` the spatial kernel joins, in order, with their text as built in.
pub const SPATIAL_SHADER_FILES: &[(&str, &str)] = &[
    ("stream.wgsl", include_str!("../../../shaders/stream.wgsl")),
    ("trig.wgsl", include_str!("../../../shaders/trig.wgsl")),
    (
        "capsule.wgsl",
        include_str!("../../../shaders/capsule.wgsl"),
    ),
    (
        "spatial.wgsl",
        include_str!("../../../shaders/spatial.wgsl"),
    ),
];

/// `const` declarations of what the WGSL shares with the Rust: array bounds, flag bits and
/// the verdict codes.
pub fn spatial_header() -> String {
    let mut h =
        String::from("// Generated from the Rust constants by src/sampling/spatial/gpu.rs.\n");
    for (name, value) in [
        ("MAX_LINKS", MAX_LINKS as u32),
        ("MAX_JOINTS", MAX_JOINTS as u32),
        ("MAX_JOINTS_1", MAX_JOINTS as u32 + 1),
        ("MAX_CAPSULES_4", MAX_CAPSULES as u32 / 4),
        ("MAX_POINTS", MAX_POINTS as u32),
        ("MAX_SPATIAL_OBSTACLES", MAX_SPATIAL_OBSTACLES as u32),
        ("FLAG_FLOOR", FLAG_FLOOR),
        ("FLAG_APPROACH", FLAG_APPROACH),
        ("FLAG_REFINE", FLAG_REFINE),
        ("FLAG_SELF", FLAG_SELF),
    ] {
        writeln!(h, "const {name}: u32 = {value}u;").expect("a String");
    }
    for v in SpatialVerdict::ORDER {
        let name = constant_name(&format!("{v:?}"));
        writeln!(h, "const {name}: u32 = {}u;", v as u32).expect("a String");
    }
    h + "\n"
}

/// The whole spatial kernel's source.
pub fn spatial_shader() -> String {
    SPATIAL_SHADER_FILES
        .iter()
        .fold(spatial_header(), |s, (_, text)| s + text)
}

/// Twin of `struct SpatialJob`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SpatialJob {
    pub first_lo: u32,
    pub first_hi: u32,
    pub stream: u32,
    pub count: u32,
}

/// Every output of one sample: twin of `struct SpatialProbeOut`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SpatialProbeOut {
    pub verdict: u32,
    pub voxel: i32,
    pub fitness: f32,
    pub pad: u32,
    pub q: [f32; MAX_LINKS],
    pub end: [f32; 4],
}

/// Samples per probe dispatch at most (the output buffer's size).
const PROBE_SAMPLES: u32 = 1 << 16;
const WORKGROUP: u32 = 64;

/// The spatial kernel compiled on one device.
pub struct SpatialGpu {
    dev: Device,
    module: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
}

fn entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl SpatialGpu {
    pub fn new(adapter: &wgpu::Adapter) -> Result<Self, SamplingError> {
        let dev = Device::open(adapter)?;
        let source = spatial_shader();
        let (module, layout, pipeline_layout) =
            dev.guarded("setting up the spatial kernel", || {
                let module = dev
                    .device
                    .create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some("spatial kernel"),
                        source: wgpu::ShaderSource::Wgsl(source.as_str().into()),
                    });
                let read = wgpu::BufferBindingType::Storage { read_only: true };
                let layout =
                    dev.device
                        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                            label: Some("spatial"),
                            entries: &[
                                entry(0, wgpu::BufferBindingType::Uniform),
                                entry(1, read),
                                entry(2, read),
                                entry(3, read),
                                entry(4, wgpu::BufferBindingType::Uniform),
                                entry(5, wgpu::BufferBindingType::Storage { read_only: false }),
                            ],
                        });
                let pipeline_layout =
                    dev.device
                        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                            label: Some("spatial"),
                            bind_group_layouts: &[Some(&layout)],
                            immediate_size: 0,
                        });
                (module, layout, pipeline_layout)
            })?;
        Ok(Self {
            dev,
            module,
            layout,
            pipeline_layout,
        })
    }

    pub fn adapter_name(&self) -> &str {
        &self.dev.info.name
    }

    /// Every output of samples `first .. first + count` of `stream`, drawn from `src` (a
    /// box per joint), with `active` (per voxel) and `boxes` (n per voxel, read under
    /// refinement).
    pub fn probe(
        &self,
        params: &SpatialParams,
        active: &[u32],
        boxes: &[JointBox],
        src: &[JointBox],
        stream: u32,
        first: u64,
        count: u64,
    ) -> Result<Vec<SpatialProbeOut>, SamplingError> {
        let d = &self.dev.device;
        let constants = [("N_LINKS", params.n_joints as f64)];
        let pipeline = self.dev.guarded("compiling the spatial kernel", || {
            d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("spatial probe"),
                layout: Some(&self.pipeline_layout),
                module: &self.module,
                entry_point: Some("probe"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            })
        })?;
        let storage = |label, bytes: &[u8]| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let uniform = |label, bytes: &[u8]| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        // A storage binding may not be empty.
        let nonempty = |b: &[JointBox]| -> Vec<JointBox> {
            if b.is_empty() {
                vec![[0.0; 4]]
            } else {
                b.to_vec()
            }
        };
        let params_buf = uniform("params", bytemuck::bytes_of(params));
        let active_buf = storage("active", bytemuck::cast_slice(active));
        let boxes_buf = storage("boxes", bytemuck::cast_slice(&nonempty(boxes)));
        let src_buf = storage("source", bytemuck::cast_slice(&nonempty(src)));
        let job_buf = uniform("job", bytemuck::bytes_of(&SpatialJob::zeroed_job()));
        let out_bytes = PROBE_SAMPLES as u64 * size_of::<SpatialProbeOut>() as u64;
        let out_buf = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe out"),
            size: out_bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let read_buf = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe read"),
            size: out_bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("spatial"),
            layout: &self.layout,
            entries: &[
                params_buf.as_entire_binding(),
                active_buf.as_entire_binding(),
                boxes_buf.as_entire_binding(),
                src_buf.as_entire_binding(),
                job_buf.as_entire_binding(),
                out_buf.as_entire_binding(),
            ]
            .into_iter()
            .enumerate()
            .map(|(i, resource)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource,
            })
            .collect::<Vec<_>>(),
        });
        let mut out = Vec::with_capacity(count as usize);
        let mut done = 0u64;
        while done < count {
            let k = (count - done).min(PROBE_SAMPLES as u64) as u32;
            let start = first + done;
            let job = SpatialJob {
                first_lo: start as u32,
                first_hi: (start >> 32) as u32,
                stream,
                count: k,
            };
            self.dev
                .queue
                .write_buffer(&job_buf, 0, bytemuck::bytes_of(&job));
            let mut enc = self.dev.encoder();
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &group, &[]);
                pass.dispatch_workgroups(k.div_ceil(WORKGROUP), 1, 1);
            }
            let bytes = k as u64 * size_of::<SpatialProbeOut>() as u64;
            let part: Vec<SpatialProbeOut> =
                submit_and_read(&self.dev, enc, (&out_buf, 0), &read_buf, bytes, 10.0)?;
            if let Some(o) = part
                .iter()
                .find(|o| SpatialVerdict::from_code(o.verdict).is_none())
            {
                return Err(SamplingError::Gpu(format!(
                    "the spatial probe returned the unknown verdict code {}",
                    o.verdict
                )));
            }
            out.extend(part);
            done += k as u64;
        }
        Ok(out)
    }
}

impl SpatialJob {
    fn zeroed_job() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}
