//! The spatial sampler (SPEC 11): one kernel, a scalar reference and SIMD CPU lanes here
//! and a WGSL twin in `shaders/spatial.wgsl`, whose outputs go into the same pools as the
//! planar sampler's, a voxel standing for a tile.

pub mod cpu;
pub mod gpu;
pub mod kernel;

pub use cpu::{SpatialSampler, SpatialTables};
pub use kernel::{SpatialParams, SpatialVerdict};
