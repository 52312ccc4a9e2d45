//! The kernel's source and its compiled entry points. The source is the files of
//! `shaders/`, each beside its Rust twin, joined at build time, after a header of the
//! constants the WGSL shares with the Rust, written from the Rust.

use super::adapter::Device;
use super::layout::{SAMPLES_PER_INVOCATION, WG_SIZE};
use crate::sampling::SamplingError;
use crate::sampling::kernel::{
    FLAG_F4, FLAG_F5, FLAG_F6, MAX_EDGES, MAX_POLYGONS, Params, Verdict,
};
use crate::scenario::{MAX_LINKS, MAX_VERTICES};
use std::fmt::Write;
use std::sync::LazyLock;

macro_rules! shader_files {
    ($($file:literal),* $(,)?) => {
        /// The files of `shaders/` in the order they are joined, with their text as built
        /// in. (WGSL resolves names across the whole module, so the order is for readers:
        /// the stream, the arm, the predicates, one sample, the passes over many.)
        pub const SHADER_FILES: &[(&str, &str)] =
            &[$(($file, include_str!(concat!("../../../shaders/", $file)))),*];
        /// The files joined, without the header.
        const SHADER_BODY: &str = concat!($(include_str!(concat!("../../../shaders/", $file))),*);
    };
}

shader_files!(
    "stream.wgsl",
    "trig.wgsl",
    "arm.wgsl",
    "geometry.wgsl",
    "kernel.wgsl",
    "passes.wgsl"
);

/// The whole kernel: [`shader_header`], then the files of [`SHADER_FILES`].
pub static SHADER: LazyLock<String> = LazyLock::new(|| shader_header() + SHADER_BODY);

/// `const` declarations of the sizes and codes the WGSL shares with the Rust, so that an
/// array bound, a flag or a verdict code cannot drift from its Rust twin: the arrays of
/// MAX_LINKS angles and points, the polygon and edge tables of `Params`, the workgroup and
/// mask sizes the buffers are made for, the `Params::flags` bits, the verdict codes in the
/// order the kernel tests them.
pub fn shader_header() -> String {
    let mut h =
        String::from("// Generated from the Rust constants by src/sampling/gpu/pipelines.rs.\n");
    for (name, value) in [
        ("MAX_LINKS", MAX_LINKS as u32),
        ("MAX_POLYGONS", MAX_POLYGONS as u32),
        ("MAX_VERTICES", MAX_VERTICES as u32),
        ("MAX_EDGES", MAX_EDGES as u32),
        ("WG_SIZE", WG_SIZE),
        ("MAX_MASK_WORDS", (SAMPLES_PER_INVOCATION / 32) as u32),
        ("FLAG_F4", FLAG_F4),
        ("FLAG_F5", FLAG_F5),
        ("FLAG_F6", FLAG_F6),
    ] {
        writeln!(h, "const {name}: u32 = {value}u;").expect("a String");
    }
    for v in Verdict::ORDER {
        writeln!(h, "const {}: u32 = {}u;", v.constant_name(), v as u32).expect("a String");
    }
    h + "\n"
}

/// What the pipeline constants fix: links, polygons, edges per polygon.
pub type Shape = [u32; 3];

pub fn shape(p: &Params) -> Shape {
    [p.n_links, p.n_polygons, p.poly_edges]
}

/// The entry points of the kernel for one shape.
pub struct EntryPoints {
    pub sample: wgpu::ComputePipeline,
    pub finish_landed: wgpu::ComputePipeline,
    pub finish_survivors: wgpu::ComputePipeline,
    pub probe: wgpu::ComputePipeline,
}

/// The shader module and its pipelines, specialised on ((links, polygons, edges per
/// polygon), drawing from boxes) and compiled on first use: the override constants give
/// every loop a fixed trip count, which the driver unrolls.
pub struct Pipelines {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    compiled: Vec<((Shape, bool), EntryPoints)>,
}

impl Pipelines {
    pub fn new(dev: &Device, bind_group_layout: &wgpu::BindGroupLayout) -> Self {
        let module = dev
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("sampling kernel"),
                source: wgpu::ShaderSource::Wgsl(SHADER.as_str().into()),
            });
        let layout = dev
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("sample"),
                bind_group_layouts: &[Some(bind_group_layout)],
                immediate_size: 0,
            });
        Self {
            module,
            layout,
            compiled: Vec::new(),
        }
    }

    /// The number of the pipelines for `shape` drawing from boxes or the limits, compiling
    /// them on first use.
    pub fn get(&mut self, dev: &Device, shape: Shape, boxes: bool) -> Result<usize, SamplingError> {
        if let Some(i) = self.compiled.iter().position(|p| p.0 == (shape, boxes)) {
            return Ok(i);
        }
        let [n, polygons, edges] = shape;
        let constants = [
            ("N_LINKS", n as f64),
            ("N_POLYGONS", polygons as f64),
            ("POLY_EDGES", edges as f64),
            ("BOXES", boxes as u32 as f64),
        ];
        let make = |entry: &str| {
            dev.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&self.layout),
                    module: &self.module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                })
        };
        let entries = dev.guarded("compiling the kernel", || EntryPoints {
            sample: make("sample"),
            finish_landed: make("finish_landed"),
            finish_survivors: make("finish_survivors"),
            probe: make("probe"),
        })?;
        self.compiled.push(((shape, boxes), entries));
        Ok(self.compiled.len() - 1)
    }

    pub fn entry_points(&self, i: usize) -> &EntryPoints {
        &self.compiled[i].1
    }
}
