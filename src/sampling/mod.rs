//! Sampling: draw joint vectors, apply the feasibility functions, score, and return the
//! candidates that can still enter a pool. One kernel (`kernel.rs`, twin of
//! `shaders/sample.wgsl`), executors behind one [`Backend`].

pub mod cpu;
pub mod kernel;
pub mod stream;

use crate::scenario::MAX_LINKS;
pub use kernel::{JointBox, Params};

/// What a batch draws: a range of sample indices from the joint limits, or `per_tile`
/// samples inside each listed tile's allowed box (key index = tile * per_tile + j).
#[derive(Clone, Copy, Debug)]
pub enum Draw<'a> {
    Range { first: u64, count: u64 },
    Boxes { sources: &'a [u32], per_tile: u32 },
}

#[derive(Clone, Copy, Debug)]
pub struct Batch<'a> {
    /// 0 for generation, round + 1 for refinement rounds.
    pub stream: u32,
    pub draw: Draw<'a>,
}

impl Batch<'_> {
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
    pub end: [f32; 2],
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
    pub fn concat(parts: Vec<Self>, tiles: usize) -> Self {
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
}

impl Backend {
    pub fn run(&mut self, t: &Tables, batch: &Batch) -> Result<BatchResult, SamplingError> {
        match self {
            Backend::Cpu(c) => Ok(c.run(t, batch)),
        }
    }

    /// A short name for reports ("cpu (2 threads)", or the adapter).
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu(c) => format!("cpu ({} threads, {} lanes)", c.threads(), c.lanes()),
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Backend::Cpu(_) => "cpu",
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SamplingError {
    #[error("GPU sampling failed: {0} (rerun with --backend cpu)")]
    Gpu(String),
}

/// `--backend`: which executor samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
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
    /// Picks the executor once, logging the choice on stderr unless `quiet`.
    pub fn choose(
        choice: BackendChoice,
        threads: usize,
        quiet: bool,
    ) -> Result<Self, SamplingError> {
        match choice {
            BackendChoice::Cpu => Ok(Backend::Cpu(cpu::CpuSampler::new(threads))),
            BackendChoice::Auto => {
                if !quiet {
                    eprintln!("backend: cpu (this build has no GPU sampler yet)");
                }
                Ok(Backend::Cpu(cpu::CpuSampler::new(threads)))
            }
            BackendChoice::Gpu => Err(SamplingError::Gpu(
                "this build has no GPU sampler yet".into(),
            )),
        }
    }
}
