//! The probe, for the parity tests: every output of chosen samples (angles, points, tile,
//! verdict, fitness), computed by the kernel's own functions through the `probe` entry
//! point, so each stage can be compared with `kernel::evaluate`.

use super::layout::{BufferSizes, ProbeOut};
use super::pipelines::shape;
use super::readback::submit_and_read;
use super::schedule::Piece;
use super::{GpuSampler, err};
use crate::sampling::kernel::Verdict;
use crate::sampling::{Draw, SampleBatch, SamplingError, Tables};

impl GpuSampler {
    /// Every output (twin of `kernel::evaluate`) of samples `skip .. skip + count` of
    /// `batch`, handed to `each` in chunks with the number of the chunk's first sample; for
    /// the parity tests. Runs after all queued work. A verdict code the Rust does not know
    /// is an error.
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
        let pi = self
            .pipelines
            .get(&self.dev, shape(t.params), !sources.is_empty())?;
        self.upload(t, sources)?;
        while !self.order.is_empty() || !self.pending.is_empty() {
            self.advance()?;
        }
        self.grow_probe(self.sizes.probe_samples);
        let read = self.dev.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe read"),
            size: BufferSizes::probe_bytes(self.sizes.probe_samples),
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
            let k = rest.count.min(self.sizes.probe_samples);
            let out = self.probe_dispatch(rest.split_front(k), pi, &read)?;
            if let Some((i, o)) = out
                .iter()
                .enumerate()
                .find(|(_, o)| Verdict::from_code(o.verdict).is_none())
            {
                let sample = done + i as u64;
                return Err(err(format!(
                    "the probe returned the unknown verdict code {} for sample {sample}",
                    o.verdict
                )));
            }
            each(done, &out);
            done += k;
        }
        Ok(())
    }

    /// Runs the probe entry point on one piece and reads its outputs back through `read`.
    fn probe_dispatch(
        &mut self,
        mut p: Piece,
        pi: usize,
        read: &wgpu::Buffer,
    ) -> Result<Vec<ProbeOut>, SamplingError> {
        let (groups, iters) = self.sizes.dispatch(p.count);
        p.job.iters = iters;
        self.dev
            .queue
            .write_buffer(&self.slots[0].jobs, 0, bytemuck::bytes_of(&p.job));
        self.bind_group(0);
        let mut enc = self.dev.encoder();
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(&self.pipelines.entry_points(pi).probe);
            let group = self.slots[0].group.as_ref().expect("bind group built");
            pass.set_bind_group(0, group, &[0]);
            pass.dispatch_workgroups(groups, 1, 1);
        }
        let bytes = BufferSizes::probe_bytes(p.count);
        submit_and_read(&self.dev, enc, (&self.tables.probe, 0), read, bytes, 10.0)
    }
}
