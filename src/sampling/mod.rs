//! Sampling: draw joint vectors, apply the feasibility functions, score, and return the
//! candidates that can still enter a pool. One kernel, in Rust twins of the files of
//! `shaders/` (`stream.rs`, `kernel.rs`, `passes.rs`, with `arm.rs` and `geometry.rs`),
//! two executors (`cpu.rs`, `gpu/`) behind one [`Backend`], which also re-evaluates the
//! GPU's candidates on the CPU (`reevaluate.rs`).

pub mod cpu;
mod error;
pub mod gpu;
pub mod kernel;
pub mod lanes;
pub mod passes;
pub mod reevaluate;
pub mod spatial;
pub mod stream;

use crate::scenario::MAX_LINKS;
pub use error::{SamplingError, THREADS_PER_CORE, ThreadsError, check_threads};
pub use kernel::{JointBox, Params};

/// What a batch draws: a range of sample indices from the joint limits, or `per_tile`
/// samples inside each listed tile's allowed box (key index = tile * per_tile + j).
#[derive(Clone, Copy, Debug)]
pub enum Draw<'a> {
    Range { first: u64, count: u64 },
    Boxes { sources: &'a [u32], per_tile: u32 },
}

/// Samples to draw from one stream.
#[derive(Clone, Copy, Debug)]
pub struct SampleBatch<'a> {
    /// 0 for generation, round + 1 for refinement rounds.
    pub stream: u32,
    pub draw: Draw<'a>,
}

impl SampleBatch<'_> {
    pub fn samples(&self) -> u64 {
        match self.draw {
            Draw::Range { count, .. } => count,
            Draw::Boxes { sources, per_tile } => sources.len() as u64 * per_tile as u64,
        }
    }
}

/// Per-tile inputs of the kernel; indices are row-major tile numbers.
#[derive(Clone, Copy, Debug)]
pub struct Tables<'a> {
    pub params: &'a Params,
    /// Non-zero for active tiles.
    pub active: &'a [u32],
    /// n joint boxes per tile; read only with F6 on.
    pub boxes: &'a [JointBox],
    /// A sample enters a tile's candidates only with fitness >= its threshold (-inf while
    /// the pool fills).
    pub thresholds: &'a [f32],
}

/// A feasible sample that may enter its tile's pool.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    pub tile: u32,
    pub fitness: f32,
    pub stream: u32,
    pub index: u64,
    pub beta: [f32; MAX_LINKS],
    /// The end point (z = 0 for a planar arm).
    pub end: [f32; 3],
}

#[derive(Clone, Debug, Default)]
pub struct BatchResult {
    pub candidates: Vec<Candidate>,
    /// Samples whose end point landed in each active tile.
    pub landed: Vec<u64>,
    /// Of those, the feasible ones.
    pub feasible: Vec<u64>,
    pub samples: u64,
}

impl BatchResult {
    pub fn empty(tiles: usize) -> Self {
        Self {
            candidates: Vec::new(),
            landed: vec![0; tiles],
            feasible: vec![0; tiles],
            samples: 0,
        }
    }

    /// Joins partial results, copying each candidate once.
    pub fn concat(mut parts: Vec<Self>, tiles: usize) -> Self {
        if parts.len() == 1 {
            return parts.pop().expect("one part");
        }
        let mut out = Self::empty(tiles);
        out.candidates
            .reserve_exact(parts.iter().map(|p| p.candidates.len()).sum());
        for p in parts {
            out.candidates.extend_from_slice(&p.candidates);
            for (a, b) in out.landed.iter_mut().zip(&p.landed) {
                *a += b;
            }
            for (a, b) in out.feasible.iter_mut().zip(&p.feasible) {
                *a += b;
            }
            out.samples += p.samples;
        }
        out
    }

    pub fn merge(mut self, other: Self) -> Self {
        self.candidates.extend(other.candidates);
        for (a, b) in self.landed.iter_mut().zip(&other.landed) {
            *a += b;
        }
        for (a, b) in self.feasible.iter_mut().zip(&other.feasible) {
            *a += b;
        }
        self.samples += other.samples;
        self
    }
}

/// The executor, chosen once per run.
pub enum Backend {
    Cpu(cpu::CpuSampler),
    Gpu(Box<GpuBackend>),
}

/// The GPU sampler, and the CPU threads that re-evaluate its candidates (and, under
/// `--backend auto`, continue the run if it fails).
pub struct GpuBackend {
    pub sampler: gpu::GpuSampler,
    /// Re-evaluates on its threads.
    host: cpu::CpuSampler,
    /// Continue on the CPU after a GPU failure, rather than end the run.
    pub fallback: bool,
    agreement: reevaluate::Agreement,
}

impl GpuBackend {
    /// `threads`: of the CPU re-evaluating the candidates (0: one per core).
    pub fn new(sampler: gpu::GpuSampler, threads: usize, fallback: bool) -> Self {
        Self {
            sampler,
            host: cpu::CpuSampler::new(threads),
            fallback,
            agreement: reevaluate::Agreement::default(),
        }
    }

    /// The ticket's results: the GPU's counts, and its candidates re-evaluated.
    fn collect(
        &mut self,
        id: u64,
        batches: &[OwnedBatch],
        tables: &OwnedTables,
        thresholds: &[f32],
    ) -> Result<Vec<BatchResult>, SamplingError> {
        let returned = self.sampler.collect(id)?;
        Ok(returned
            .into_iter()
            .zip(batches)
            .map(|(r, b)| {
                let mut result = r.counts;
                result.candidates = reevaluate::reevaluate(
                    self.host.pool(),
                    b,
                    tables,
                    thresholds,
                    &r.candidates,
                    &mut self.agreement,
                );
                result
            })
            .collect())
    }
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

    fn as_batch(&self) -> SampleBatch<'_> {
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

/// Work handed to [`Backend::submit`], redeemed with [`Backend::collect`].
pub struct Ticket(TicketKind);

enum TicketKind {
    /// The CPU computes on submit.
    Done(Vec<BatchResult>),
    /// Keeps its batches and tables: to re-evaluate the candidates, and to rerun on the CPU
    /// if the GPU fails meanwhile.
    Gpu {
        id: u64,
        batches: Vec<OwnedBatch>,
        tables: Box<OwnedTables>,
    },
}

impl Backend {
    /// Starts `batches` (several only if they share one sources table). The CPU computes
    /// them now; the GPU queues them and returns at once, so the caller can file earlier
    /// results meanwhile.
    pub fn submit(&mut self, t: &Tables, batches: &[SampleBatch]) -> Result<Ticket, SamplingError> {
        match self {
            Backend::Cpu(c) => Ok(Ticket(TicketKind::Done(
                batches.iter().map(|b| c.run(t, b)).collect(),
            ))),
            Backend::Gpu(g) => match g.sampler.submit(t, batches) {
                Ok(id) => Ok(Ticket(TicketKind::Gpu {
                    id,
                    batches: batches.iter().map(OwnedBatch::of).collect(),
                    tables: Box::new(OwnedTables::of(t)),
                })),
                Err(e) => {
                    self.fall_back(e)?;
                    self.submit(t, batches)
                }
            },
        }
    }

    /// The results of a ticket, one per batch. Candidates are those with fitness at least
    /// `thresholds` (the freshest, which only ever rise since the submit).
    pub fn collect(
        &mut self,
        ticket: Ticket,
        thresholds: &[f32],
    ) -> Result<Vec<BatchResult>, SamplingError> {
        match (self, ticket.0) {
            (_, TicketKind::Done(r)) => Ok(r),
            (
                Backend::Cpu(c),
                TicketKind::Gpu {
                    batches, tables, ..
                },
            ) => {
                let t = tables.with(thresholds);
                Ok(batches.iter().map(|b| c.run(&t, &b.as_batch())).collect())
            }
            (
                this @ Backend::Gpu(_),
                TicketKind::Gpu {
                    id,
                    batches,
                    tables,
                },
            ) => {
                let Backend::Gpu(g) = this else {
                    unreachable!()
                };
                match g.collect(id, &batches, &tables, thresholds) {
                    Ok(r) => Ok(r),
                    Err(e) => {
                        this.fall_back(e)?;
                        this.collect(
                            Ticket(TicketKind::Gpu {
                                id,
                                batches,
                                tables,
                            }),
                            thresholds,
                        )
                    }
                }
            }
        }
    }

    /// Drops a ticket whose results are not wanted (rounds past the stop).
    pub fn discard(&mut self, ticket: Ticket) {
        if let (Backend::Gpu(g), TicketKind::Gpu { id, .. }) = (self, ticket.0) {
            g.sampler.discard(id);
        }
    }

    pub fn run(&mut self, t: &Tables, batch: &SampleBatch) -> Result<BatchResult, SamplingError> {
        let ticket = self.submit(t, std::slice::from_ref(batch))?;
        Ok(self
            .collect(ticket, t.thresholds)?
            .pop()
            .expect("one result per batch"))
    }

    /// Rounds of `round` samples worth keeping submitted ahead of the one being filed: one
    /// on the CPU (it computes on submit); on the GPU, enough for two full submits.
    pub fn rounds_ahead(&self, round: u64) -> usize {
        match self {
            Backend::Cpu(_) => 1,
            Backend::Gpu(g) => {
                (2 * g.sampler.submit_samples().div_ceil(round.max(1))).max(2) as usize
            }
        }
    }

    /// Under `auto`, continues on the CPU after a GPU failure (same samples, same
    /// results up to boundary cases); otherwise the error ends the run.
    fn fall_back(&mut self, e: SamplingError) -> Result<(), SamplingError> {
        let Backend::Gpu(g) = self else {
            return Err(e);
        };
        if !g.fallback {
            return Err(e);
        }
        *self = Backend::Cpu(cpu::CpuSampler::after_failure(
            g.host.threads(),
            e.to_string(),
        ));
        Ok(())
    }

    /// Why sampling continued on the CPU after the GPU failed (under `auto`), once.
    pub fn take_fallback(&mut self) -> Option<String> {
        match self {
            Backend::Cpu(c) => c.take_fallback(),
            Backend::Gpu(_) => None,
        }
    }

    /// A short name for reports ("cpu (2 threads)", or the adapter).
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu(c) => format!(
                "cpu ({} threads, {} kernel)",
                c.threads(),
                c.kernel().name()
            ),
            Backend::Gpu(g) => format!("gpu: {}", g.sampler.adapter()),
        }
    }

    /// The CPU sampler's kernel, where the CPU samples.
    pub fn cpu_kernel(&self) -> Option<cpu::Kernel> {
        match self {
            Backend::Cpu(c) => Some(c.kernel()),
            Backend::Gpu(_) => None,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Backend::Cpu(_) => "cpu",
            Backend::Gpu(_) => "gpu",
        }
    }

    pub fn adapter(&self) -> Option<&gpu::AdapterSummary> {
        match self {
            Backend::Cpu(_) => None,
            Backend::Gpu(g) => Some(g.sampler.adapter()),
        }
    }

    /// How the GPU's candidates compared with the CPU's re-evaluation, for the log.
    pub fn report(&self) -> Option<String> {
        let Backend::Gpu(g) = self else {
            return None;
        };
        let (s, a) = (g.sampler.stats, g.agreement);
        Some(format!(
            "gpu: {} submits, {} candidates returned, {} re-evaluated on the CPU, {} in \
             another tile or infeasible there (boundary cases), worst fitness difference \
             {:.1e} relative, {} candidate-buffer overflows rerun",
            s.submits, s.returned, a.reevaluated, a.disagreed, a.worst_fitness_rel, s.overflows
        ))
    }
}

/// The columns and rows (inclusive) holding every active tile: pass 1 and the SIMD lanes
/// test an end point against it before they read the active table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileBox {
    pub col_lo: u32,
    pub col_hi: u32,
    pub row_lo: u32,
    pub row_hi: u32,
}

/// The [`TileBox`] of the tiles of a row-major grid of `cols` columns that `active` marks
/// (non-zero); None when no tile is active.
pub fn active_box(active: &[u32], cols: u32) -> Option<TileBox> {
    let mut b: Option<TileBox> = None;
    for (i, _) in active.iter().enumerate().filter(|(_, a)| **a != 0) {
        let (c, r) = (i as u32 % cols, i as u32 / cols);
        b = Some(match b {
            None => TileBox {
                col_lo: c,
                col_hi: c,
                row_lo: r,
                row_hi: r,
            },
            Some(b) => TileBox {
                col_lo: b.col_lo.min(c),
                col_hi: b.col_hi.max(c),
                row_lo: b.row_lo.min(r),
                row_hi: b.row_hi.max(r),
            },
        });
    }
    b
}

/// The angle source of a key's tile (see [`passes::sample_key`]) among `boxes`, n per tile.
pub fn source<'a>(tile: Option<u32>, boxes: &'a [JointBox], n: usize) -> kernel::Source<'a> {
    match tile {
        None => kernel::Source::Limits,
        Some(t) => kernel::Source::Box(&boxes[t as usize * n..t as usize * n + n]),
    }
}

use crate::progress::Progress;

/// Which executor samples (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A hardware GPU adapter if one exists, else the CPU (saying why).
    #[default]
    Auto,
    /// Any wgpu adapter, software ones (lavapipe) included; an error if none.
    Gpu,
    /// The CPU sampler; never touches wgpu.
    Cpu,
}

impl Backend {
    /// Picks the executor once, noting the choice (and a software adapter) on `progress`.
    pub fn choose(
        choice: BackendChoice,
        threads: usize,
        progress: &dyn Progress,
    ) -> Result<Self, SamplingError> {
        check_threads(threads)?;
        let gpu = |hardware_only: bool| -> Result<Self, SamplingError> {
            let adapter = gpu::find_adapter(hardware_only).map_err(SamplingError::Gpu)?;
            let sampler = gpu::GpuSampler::new(&adapter)?;
            Ok(Backend::Gpu(Box::new(GpuBackend::new(
                sampler, threads, false,
            ))))
        };
        let backend = match choice {
            BackendChoice::Cpu => Backend::Cpu(cpu::CpuSampler::new(threads)),
            BackendChoice::Gpu => gpu(false)?,
            BackendChoice::Auto => match gpu(true) {
                Ok(Backend::Gpu(mut g)) => {
                    g.fallback = true;
                    Backend::Gpu(g)
                }
                Ok(b) => b,
                Err(SamplingError::Gpu(why)) => {
                    progress.note(&format!("backend: cpu (no hardware GPU: {why})"));
                    return Ok(Backend::Cpu(cpu::CpuSampler::new(threads)));
                }
                Err(e) => return Err(e),
            },
        };
        progress.note(&format!("backend: {}", backend.describe()));
        if backend.adapter().is_some_and(|a| a.software) {
            progress.note("warning: a software adapter runs on the CPU; expect CPU speed at best");
        }
        Ok(backend)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every front end gets the cap from the library: a count past it starts no thread and
    /// no adapter, and the error is the user's (exit 2, Python's ValueError).
    #[test]
    fn choose_refuses_threads_beyond_the_cap() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let cap = THREADS_PER_CORE * cores;
        for choice in [BackendChoice::Cpu, BackendChoice::Gpu, BackendChoice::Auto] {
            for asked in [cap + 1, 100_000] {
                let e = Backend::choose(choice, asked, &crate::progress::Silent)
                    .err()
                    .expect("refused");
                assert_eq!(e, SamplingError::Threads(ThreadsError { asked, cores }));
                assert!(crate::error::Classified::is_bad_input(&e));
            }
        }
        let b = Backend::choose(BackendChoice::Cpu, cap, &crate::progress::Silent).unwrap();
        assert!(b.describe().starts_with(&format!("cpu ({cap} threads")));
    }
}
