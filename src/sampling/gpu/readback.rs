//! Reading buffers back. One convention for every readback (a submit's counts and
//! candidates, the candidates past its copy, the probe's outputs, the bench's timing): the
//! maps are requested with the submit, checked once it is done, and read by one function.

use super::adapter::Device;
use super::layout::{BufferSizes, CANDIDATE_BYTES, GpuCandidate};
use super::{GpuSampler, err};
use crate::sampling::SamplingError;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;
use wgpu::BufferUsages as U;

/// Read maps of the first bytes of some buffers, requested after a submit and complete
/// once it is: [`Mapping::check`] says whether every one succeeded.
pub struct Mapping {
    mapped: Arc<AtomicU32>,
    buffers: u32,
}

impl Mapping {
    pub fn request(reads: &[(&wgpu::Buffer, u64)]) -> Self {
        let mapped = Arc::new(AtomicU32::new(0));
        for &(buf, bytes) in reads {
            let m = mapped.clone();
            buf.map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
                if r.is_ok() {
                    m.fetch_add(1, Ordering::SeqCst);
                }
            });
        }
        Self {
            mapped,
            buffers: reads.len() as u32,
        }
    }

    /// After the wait for the submit: every map succeeded.
    pub fn check(&self) -> Result<(), SamplingError> {
        if self.mapped.load(Ordering::SeqCst) == self.buffers {
            Ok(())
        } else {
            Err(err("mapping a readback buffer failed"))
        }
    }
}

/// The first `bytes` of a mapped buffer as `T`s; unmaps it.
pub fn read<T: bytemuck::Pod>(buf: &wgpu::Buffer, bytes: u64) -> Result<Vec<T>, SamplingError> {
    let out = if bytes == 0 {
        Vec::new()
    } else {
        let v = buf.slice(0..bytes).get_mapped_range().map_err(err)?;
        bytemuck::cast_slice(&v).to_vec()
    };
    buf.unmap();
    Ok(out)
}

/// Appends to `enc` a copy of `bytes` of `src` from `offset` into the mappable `dst`,
/// submits, waits (the work expected to take `expected` seconds) and reads the copy.
pub fn submit_and_read<T: bytemuck::Pod>(
    dev: &Device,
    mut enc: wgpu::CommandEncoder,
    (src, offset): (&wgpu::Buffer, u64),
    dst: &wgpu::Buffer,
    bytes: u64,
    expected: f64,
) -> Result<Vec<T>, SamplingError> {
    enc.copy_buffer_to_buffer(src, offset, dst, 0, bytes);
    let submission = dev.queue.submit([enc.finish()]);
    let mapping = Mapping::request(&[(dst, bytes)]);
    dev.wait(submission, expected)?;
    mapping.check()?;
    read(dst, bytes)
}

impl GpuSampler {
    /// Reads candidates `from..to` of slot `s` that the submit's own copy did not cover.
    pub(super) fn read_rest(
        &self,
        s: usize,
        from: u32,
        to: u32,
    ) -> Result<Vec<GpuCandidate>, SamplingError> {
        let slot = &self.slots[s];
        submit_and_read(
            &self.dev,
            self.dev.encoder(),
            (&slot.candidates, from as u64 * CANDIDATE_BYTES),
            &slot.read_candidates,
            BufferSizes::candidate_bytes((to - from) as u64),
            1.0,
        )
    }

    /// Seconds to copy `bytes` of a storage buffer back to the host and read them: what
    /// returning more per candidate would cost (for `preselect bench`).
    pub fn readback_seconds(&mut self, bytes: u64) -> Result<f64, SamplingError> {
        let bytes = bytes.min(self.dev.device.limits().max_buffer_size) & !255;
        let make = |usage| {
            self.dev.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback test"),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        };
        let (src, dst) = (
            make(U::STORAGE | U::COPY_SRC),
            make(U::MAP_READ | U::COPY_DST),
        );
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let start = Instant::now();
            let copy: Vec<u8> =
                submit_and_read(&self.dev, self.dev.encoder(), (&src, 0), &dst, bytes, 10.0)?;
            std::hint::black_box(&copy);
            best = best.min(start.elapsed().as_secs_f64());
        }
        Ok(best)
    }
}
