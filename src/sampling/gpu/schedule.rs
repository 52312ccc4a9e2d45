//! Scheduling: a ticket's batches are cut into dispatches ([`Piece`]s), dispatches grouped
//! into submits of about [`SUBMIT_SECONDS`] of work, two submits in flight (the GPU runs
//! one while the host reads the other back), and each submit's counts and candidates filed
//! back to the batches they came from.

use super::layout::{BufferSizes, CANDIDATE_BYTES, GpuCandidate, Job, MAX_JOBS, TILE_BITS};
use super::pipelines::shape;
use super::readback::{Mapping, read};
use super::{GpuSampler, SUBMIT_SECONDS};
use crate::sampling::{BatchResult, Draw, SampleBatch, SamplingError, Tables};
use std::mem::size_of;
use std::time::Instant;

/// A dispatch: a contiguous piece of one batch of one ticket.
#[derive(Clone, Copy, Debug)]
pub struct Piece {
    ticket: u64,
    batch: usize,
    pub job: Job,
    /// Samples, up to 2^31.
    pub count: u64,
}

impl Piece {
    /// All of batch `b` as one (possibly oversized) piece.
    pub fn of(ticket: u64, batch: usize, b: &SampleBatch) -> Piece {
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

    /// Splits off the first `k` samples; `self` keeps the rest (`passes::sample_key`
    /// numbers them on).
    pub fn split_front(&mut self, k: u64) -> Piece {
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

/// What the GPU returned for one batch: its counts (candidates left empty), and the
/// candidates as the GPU scored them, for the sampling layer to re-evaluate.
#[derive(Clone, Debug)]
pub struct Returned {
    pub counts: BatchResult,
    pub candidates: Vec<GpuCandidate>,
}

pub struct TicketState {
    batches: Vec<Returned>,
    /// Pieces not yet filed.
    outstanding: usize,
}

/// One dispatch of a submit: its workgroups, and which pipelines run it.
#[derive(Clone, Copy, Debug)]
struct Dispatch {
    groups: u32,
    pipelines: usize,
}

/// A submit the GPU may still be running.
pub struct InFlight {
    pieces: Vec<Piece>,
    submission: wgpu::SubmissionIndex,
    /// Candidate entries copied for readback in the same submit.
    copied: u32,
    counts_bytes: u64,
    samples: u64,
    submitted_at: Instant,
    mapping: Mapping,
}

/// Sizes submits from what the finished ones took.
pub struct Steering {
    /// Samples per submit, steered towards [`SUBMIT_SECONDS`] of GPU time.
    target: f64,
    /// Samples per second, measured on completed submits (sets timeouts).
    rate: f64,
    /// Candidates per sample, recent maximum: sizes the readback copy.
    cand_rate: f64,
    last_done: Instant,
}

impl Steering {
    pub fn new() -> Self {
        Self {
            target: (1 << 20) as f64,
            rate: 0.0,
            cand_rate: 1.0,
            last_done: Instant::now(),
        }
    }

    /// Seconds a submit of `samples` is expected to take, at the measured rate.
    fn expected_seconds(&self, samples: u64) -> f64 {
        samples as f64 / self.rate.max(1e5)
    }

    /// A submit of `samples` submitted at `at` has just finished.
    fn finished(&mut self, samples: u64, at: Instant) {
        let now = Instant::now();
        let gpu_seconds = (now - at.max(self.last_done)).as_secs_f64();
        self.last_done = now;
        // Multiplicative steering: per-submit overheads make small submits look slow, so
        // a rate-based size would stay small.
        if samples as f64 >= 0.5 * self.target {
            let ratio = (SUBMIT_SECONDS / gpu_seconds.max(1e-6)).clamp(0.5, 2.0);
            self.target = (self.target * ratio).clamp((1 << 14) as f64, (1u64 << 36) as f64);
        }
        let r = samples as f64 / gpu_seconds.max(1e-6);
        self.rate = if self.rate == 0.0 {
            r
        } else {
            0.5 * (self.rate + r)
        };
    }

    /// A submit of `samples` returned `total` candidates.
    fn returned(&mut self, total: u32, samples: u64) {
        let rate = total as f64 / samples.max(1) as f64;
        self.cand_rate = rate.max(0.5 * self.cand_rate).max(1e-6);
    }

    /// Candidate entries worth copying back with a submit of `samples`: twice the recent
    /// rate, so that a second read is rare.
    fn copy(&self, samples: u64, cap: u32) -> u64 {
        ((self.cand_rate * samples as f64 * 2.0) as u64 + 4096).min(cap as u64)
    }
}

impl GpuSampler {
    /// Returns fewer candidates per submit than the buffers hold (None: all), and forgets
    /// the measured rates, so the next submit is sized as if few would return: for tests of
    /// the overflow path.
    pub fn set_candidate_capacity(&mut self, cap: Option<u32>) {
        let most = self.sizes.candidates;
        self.cap = cap.unwrap_or(most).clamp(1, most);
        self.steering.cand_rate = 1e-6;
        self.steering.target = (1 << 20) as f64;
    }

    /// Samples one submit aims to carry: [`SUBMIT_SECONDS`] at the measured rate, bounded
    /// by what the candidate buffer can take at the recent candidate rate.
    pub fn submit_samples(&self) -> u64 {
        let by_time = self.steering.target as u64;
        let by_cap = (self.cap as f64 / 2.0 / self.steering.cand_rate.max(1e-9)) as u64;
        by_time.min(by_cap).clamp(1 << 14, 1 << 36)
    }

    /// Queues a ticket's batches; starts as much as the free slots take.
    pub fn submit(&mut self, t: &Tables, batches: &[SampleBatch]) -> Result<u64, SamplingError> {
        self.dev.check_errors()?;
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
            let boxes = matches!(b.draw, Draw::Boxes { .. });
            self.pipelines.get(&self.dev, shape(t.params), boxes)?;
        }
        self.upload(t, sources)?;
        let id = self.next_ticket;
        self.next_ticket += 1;
        let mut outstanding = 0;
        for (bi, b) in batches.iter().enumerate() {
            let mut piece = Piece::of(id, bi, b);
            while piece.count > 0 {
                let k = piece.count.min(self.sizes.max_piece);
                self.pending.push_back(piece.split_front(k));
                outstanding += 1;
            }
        }
        let tiles = t.active.len();
        let returned = Returned {
            counts: BatchResult::empty(tiles),
            candidates: Vec::new(),
        };
        let state = TicketState {
            batches: vec![returned; batches.len()],
            outstanding,
        };
        self.tickets.insert(id, state);
        while self.launch()? {}
        Ok(id)
    }

    /// Waits for a ticket and returns what the GPU returned for each of its batches.
    pub fn collect(&mut self, ticket: u64) -> Result<Vec<Returned>, SamplingError> {
        while self.tickets[&ticket].outstanding > 0 {
            self.advance()?;
        }
        // Keep the GPU busy while the caller re-evaluates.
        while self.launch()? {}
        Ok(self.tickets.remove(&ticket).expect("a live ticket").batches)
    }

    /// Forgets a ticket: its pending pieces are dropped, its in-flight results ignored.
    pub fn discard(&mut self, ticket: u64) {
        self.tickets.remove(&ticket);
        self.pending.retain(|p| p.ticket != ticket);
    }

    /// Up to [`MAX_JOBS`] pending pieces, cut to `budget` samples in all.
    fn take_pieces(&mut self, budget: u64) -> Vec<Piece> {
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
        pieces
    }

    /// Completes each piece's job for its place in a submit; returns the jobs as the jobs
    /// buffer holds them and the pieces' dispatches.
    fn jobs(&mut self, pieces: &mut [Piece]) -> Result<(Vec<u8>, Vec<Dispatch>), SamplingError> {
        let tiles = self.tables.tiles;
        let shape = shape(&self.tables.written.as_ref().expect("uploaded").0);
        let [col_lo, col_hi, row_lo, row_hi] = self.tables.tile_box;
        let stride = self.sizes.job_stride as usize;
        let mut jobs = vec![0u8; stride * pieces.len()];
        let mut dispatch = Vec::new();
        for (j, p) in pieces.iter_mut().enumerate() {
            let pi = self.pipelines.get(&self.dev, shape, p.job.boxes != 0)?;
            let (groups, iters) = self.sizes.dispatch(p.count);
            debug_assert!(self.sizes.fits(groups, iters));
            p.job = Job {
                col_lo,
                col_hi,
                row_lo,
                row_hi,
                iters,
                counts_base: BufferSizes::counts_base(j, tiles) as u32,
                cap: self.cap,
                tag: j as u32,
                survivors_at: self.sizes.landed_entries as u32,
                ..p.job
            };
            jobs[j * stride..][..size_of::<Job>()].copy_from_slice(bytemuck::bytes_of(&p.job));
            dispatch.push(Dispatch {
                groups,
                pipelines: pi,
            });
        }
        Ok((jobs, dispatch))
    }

    /// Submits the next pending pieces into a free slot; false when none is free or nothing
    /// is pending.
    pub(super) fn launch(&mut self) -> Result<bool, SamplingError> {
        let Some(s) = (0..self.slots.len()).find(|&s| self.slots[s].busy.is_none()) else {
            return Ok(false);
        };
        if self.pending.is_empty() {
            return Ok(false);
        }
        let mut pieces = self.take_pieces(self.submit_samples());
        let samples = pieces.iter().map(|p| p.count).sum();
        let (jobs, dispatch) = self.jobs(&mut pieces)?;
        let counts_bytes = BufferSizes::counts_bytes(pieces.len(), self.tables.tiles);
        let copied = self.steering.copy(samples, self.cap);
        self.dev.queue.write_buffer(&self.slots[s].jobs, 0, &jobs);
        self.bind_group(s);
        let submission = self.encode(s, &dispatch, counts_bytes, copied);
        let slot = &self.slots[s];
        let mapping = Mapping::request(&[
            (&slot.read_counts, counts_bytes),
            (&slot.read_candidates, BufferSizes::candidate_bytes(copied)),
        ]);
        self.slots[s].busy = Some(InFlight {
            pieces,
            submission,
            copied: copied as u32,
            counts_bytes,
            samples,
            submitted_at: Instant::now(),
            mapping,
        });
        self.order.push_back(s);
        self.stats.submits += 1;
        self.dev.check_errors()?;
        Ok(true)
    }

    /// Records and submits slot `s`'s dispatches, three passes each, and the copies of its
    /// counts and first `copied` candidates for readback.
    fn encode(
        &self,
        s: usize,
        dispatch: &[Dispatch],
        counts_bytes: u64,
        copied: u64,
    ) -> wgpu::SubmissionIndex {
        let slot = &self.slots[s];
        let group = slot.group.as_ref().expect("bind group built");
        let mut enc = self.dev.encoder();
        enc.clear_buffer(&slot.counts, 0, Some(counts_bytes));
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            // The landed list is reused dispatch after dispatch: WebGPU orders each
            // dispatch's writes before the next one's reads.
            for (j, d) in dispatch.iter().enumerate() {
                let p = self.pipelines.entry_points(d.pipelines);
                let offset = (j as u64 * self.sizes.job_stride) as u32;
                pass.set_bind_group(0, group, &[offset]);
                for pipeline in [&p.sample, &p.finish_landed, &p.finish_survivors] {
                    pass.set_pipeline(pipeline);
                    pass.dispatch_workgroups(d.groups, 1, 1);
                }
            }
        }
        enc.copy_buffer_to_buffer(&slot.counts, 0, &slot.read_counts, 0, counts_bytes);
        let cand_bytes = BufferSizes::candidate_bytes(copied);
        enc.copy_buffer_to_buffer(&slot.candidates, 0, &slot.read_candidates, 0, cand_bytes);
        self.dev.queue.submit([enc.finish()])
    }

    /// Completes the oldest submit, or launches one if none is in flight.
    pub(super) fn advance(&mut self) -> Result<(), SamplingError> {
        while self.launch()? {}
        let Some(s) = self.order.pop_front() else {
            return Ok(());
        };
        let f = self.slots[s].busy.take().expect("busy slot");
        let expected = self.steering.expected_seconds(f.samples);
        self.dev.wait(f.submission.clone(), expected)?;
        f.mapping.check()?;
        self.steering.finished(f.samples, f.submitted_at);
        let slot = &self.slots[s];
        let counts: Vec<u32> = read(&slot.read_counts, f.counts_bytes)?;
        let total = counts[0];
        let mut cands: Vec<GpuCandidate> = read(
            &slot.read_candidates,
            total.min(f.copied) as u64 * CANDIDATE_BYTES,
        )?;
        self.steering.returned(total, f.samples);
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
        self.file(&f.pieces, &counts, cands);
        Ok(())
    }

    /// Files a submit's counts and candidates with the batches of its pieces (by the tag in
    /// each candidate's tile word); pieces of discarded tickets are dropped.
    fn file(&mut self, pieces: &[Piece], counts: &[u32], cands: Vec<GpuCandidate>) {
        let tiles = self.tables.tiles;
        let mut by_tag: Vec<Vec<GpuCandidate>> = vec![Vec::new(); pieces.len()];
        for c in cands {
            by_tag[(c.tile >> TILE_BITS) as usize].push(GpuCandidate {
                tile: c.tile & ((1 << TILE_BITS) - 1),
                ..c
            });
        }
        for (j, (p, mine)) in pieces.iter().zip(by_tag).enumerate() {
            let Some(t) = self.tickets.get_mut(&p.ticket) else {
                continue; // discarded
            };
            let r = &mut t.batches[p.batch];
            let base = BufferSizes::counts_base(j, tiles);
            for tile in 0..r.counts.landed.len() {
                r.counts.landed[tile] += counts[base + 2 * tile] as u64;
                r.counts.feasible[tile] += counts[base + 2 * tile + 1] as u64;
            }
            r.counts.samples += p.count;
            r.candidates.extend(mine);
            t.outstanding -= 1;
        }
    }
}
