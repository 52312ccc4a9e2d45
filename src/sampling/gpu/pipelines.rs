//! The kernel's source and its compiled entry points.

use super::adapter::Device;
use crate::sampling::SamplingError;
use crate::sampling::kernel::Params;

/// The kernel, embedded so the binary needs no file at run time.
pub const SHADER: &str = include_str!("../../../shaders/sample.wgsl");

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
                source: wgpu::ShaderSource::Wgsl(SHADER.into()),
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
