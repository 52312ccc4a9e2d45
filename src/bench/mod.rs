//! `preselect bench`: raw samples per second of the GPU and the CPU executors measured in the
//! same run, and the whole generate of a scenario on each; a table on stdout. A spatial
//! scenario's kernel is measured by [`spatial`].

pub mod spatial;

use crate::error::{Num, Opt, OptionError};
use crate::generate::{self, GenerateError, Generated};
use crate::progress::{Progress, Silent};
use crate::sampling::cpu::Kernel;
use crate::sampling::{
    Backend, BackendChoice, Draw, Params, SampleBatch, SamplingError, Tables, kernel,
};
use crate::scenario::{Grid, Scenario};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub backend: BackendChoice,
    pub threads: usize,
    /// Seconds of each raw measurement.
    pub seconds: f64,
    pub repeats: usize,
    pub generate: bool,
}

impl BenchOptions {
    /// A positive, finite measurement time and at least one repeat.
    pub fn check(&self) -> Result<(), OptionError> {
        if !(self.seconds > 0.0 && self.seconds.is_finite()) {
            return Err(OptionError::new(
                Opt::Seconds,
                Num(self.seconds),
                "must be a positive number",
            ));
        }
        OptionError::at_least_one(Opt::Repeats, self.repeats)
    }
}

/// One executor's numbers.
#[derive(Clone, Debug)]
pub struct BenchRow {
    pub executor: String,
    /// Median samples per second with every pool full (+inf thresholds: nothing returns).
    pub raw: f64,
    /// Median samples per second with every pool filling (every feasible sample returns and
    /// is filed).
    pub filling: f64,
    /// Median over the repeats of raw / the CPU's raw in the same repeat.
    pub ratio: f64,
    pub generate_seconds: Option<f64>,
    pub rows: Option<usize>,
    /// Rows that differ from the first executor's dataset.
    pub rows_differing: Option<usize>,
}

#[derive(Clone, Debug)]
pub struct BenchReport {
    pub scenario: String,
    /// The CPU's model name, where the system tells it.
    pub cpu: Option<String>,
    /// The CPU sampler's kernel, and the kernels this CPU can run, widest first.
    pub kernel: Kernel,
    pub kernels: Vec<Kernel>,
    pub rows: Vec<BenchRow>,
    /// Nanoseconds to re-derive one candidate's angles on the CPU, and to read them back
    /// from the GPU instead (at the measured readback bandwidth).
    pub rederive_ns: f64,
    pub readback_ns: Option<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Samples per second of each backend on `t`, each run calibrated to about `seconds`:
/// per backend, the median of `repeats` runs over fresh key ranges, and the median of its
/// ratios to the first backend's run in the same repeat. The executors take turns, repeat
/// by repeat, so that a shared machine's swings reach both alike.
fn rates(
    backends: &mut [Backend],
    t: &Tables,
    seconds: f64,
    repeats: usize,
) -> Result<Vec<(f64, f64)>, SamplingError> {
    let mut first = 0u64;
    let mut run = |backend: &mut Backend, count: u64| -> Result<f64, SamplingError> {
        let batch = SampleBatch {
            stream: 0,
            draw: Draw::Range { first, count },
        };
        first += count;
        let start = Instant::now();
        backend.run(t, &batch)?;
        Ok(count as f64 / start.elapsed().as_secs_f64())
    };
    // Warm up (pipeline compilation, pools of threads) and calibrate.
    let mut counts = Vec::new();
    for b in backends.iter_mut() {
        run(b, 1 << 20)?;
        let r = run(b, 1 << 22)?;
        counts.push(((r * seconds) as u64).clamp(1 << 22, 1 << 40));
    }
    let mut rates = vec![Vec::new(); backends.len()];
    for _ in 0..repeats.max(1) {
        for (k, b) in backends.iter_mut().enumerate() {
            rates[k].push(run(b, counts[k])?);
        }
    }
    Ok(rates
        .iter()
        .map(|r| {
            let ratios = r.iter().zip(&rates[0]).map(|(a, b)| a / b).collect();
            (median(r.clone()), median(ratios))
        })
        .collect())
}

fn differing(a: &Generated, b: &Generated) -> usize {
    let common = a
        .rows
        .iter()
        .zip(&b.rows)
        .filter(|(x, y)| x.tile != y.tile || x.sample != y.sample)
        .count();
    common + a.rows.len().abs_diff(b.rows.len())
}

pub fn bench(
    s: &Scenario,
    o: &BenchOptions,
    progress: &dyn Progress,
) -> Result<BenchReport, GenerateError> {
    let grid = Grid::new(s);
    let params = Params::new(s, &grid, s.sampling.seed);
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    let full = vec![f32::INFINITY; grid.len()];
    let open = vec![f32::NEG_INFINITY; grid.len()];
    let tables = |thresholds| Tables {
        params: &params,
        active: &active,
        boxes: &[],
        thresholds,
    };

    let mut backends = vec![Backend::choose(BackendChoice::Cpu, o.threads, &Silent)?];
    match o.backend {
        BackendChoice::Cpu => {}
        BackendChoice::Gpu => {
            backends.push(Backend::choose(BackendChoice::Gpu, o.threads, progress)?)
        }
        // A benchmark measures whatever adapter there is, software ones included.
        BackendChoice::Auto => match Backend::choose(BackendChoice::Gpu, o.threads, progress) {
            Ok(b) => backends.push(b),
            Err(e) => progress.note(&format!("bench: cpu only ({e})")),
        },
    }
    for backend in &backends {
        progress.note(&format!("bench: {}", backend.describe()));
    }
    let raw = rates(&mut backends, &tables(&full), o.seconds, o.repeats)?;
    let filling = rates(&mut backends, &tables(&open), o.seconds / 2.0, o.repeats)?;
    let mut rows = Vec::new();
    let mut first_dataset: Option<Generated> = None;
    let mut readback_ns = None;
    for (k, backend) in backends.iter_mut().enumerate() {
        let (mut generate_seconds, mut n_rows, mut rows_differing) = (None, None, None);
        if o.generate {
            let start = Instant::now();
            let g = generate::generate(s, backend, &Silent)?;
            generate_seconds = Some(start.elapsed().as_secs_f64());
            n_rows = Some(g.rows.len());
            match &first_dataset {
                None => first_dataset = Some(g),
                Some(f) => rows_differing = Some(differing(f, &g)),
            }
        }
        if let Backend::Gpu(g) = backend {
            let bytes = 64u64 << 20;
            let secs = g.sampler.readback_seconds(bytes)?;
            // Angles would add n f32 to each 16-byte candidate.
            readback_ns = Some(secs / bytes as f64 * 4.0 * params.n() as f64 * 1e9);
        }
        rows.push(BenchRow {
            executor: backend.describe(),
            raw: raw[k].0,
            filling: filling[k].0,
            ratio: raw[k].1,
            generate_seconds,
            rows: n_rows,
            rows_differing,
        });
    }
    Ok(BenchReport {
        scenario: s.name.clone(),
        cpu: cpu_model(),
        kernel: Kernel::detect(),
        kernels: Kernel::ALL.into_iter().filter(|k| k.supported()).collect(),
        rows,
        rederive_ns: rederive_ns(&params),
        readback_ns,
    })
}

/// The first "model name" of /proc/cpuinfo (Linux).
fn cpu_model() -> Option<String> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    info.lines()
        .find_map(|l| l.strip_prefix("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, m)| m.trim().to_string())
}

/// Nanoseconds to re-derive a candidate's angles from its key with the CPU stream.
fn rederive_ns(p: &Params) -> f64 {
    let n = p.n();
    let half: Vec<f32> = (0..n).map(|i| p.limit(i)).collect();
    let center = vec![0.0f32; n];
    let mut beta = vec![0.0f32; n];
    let count = 1u64 << 20;
    let start = Instant::now();
    let mut sink = 0.0f32;
    for i in 0..count {
        kernel::draw_angles(p.key(), 0, i, &center, &half, &mut beta);
        sink += beta[0];
    }
    std::hint::black_box(sink);
    start.elapsed().as_secs_f64() / count as f64 * 1e9
}

impl BenchReport {
    pub fn table(&self) -> String {
        let mut out = format!("preselect bench: {}\n", self.scenario);
        let runs: Vec<&str> = self.kernels.iter().map(|k| k.name()).collect();
        out.push_str(&format!(
            "  cpu: {}; sampler kernel {} (this CPU runs: {})\n",
            self.cpu.as_deref().unwrap_or("unknown model"),
            self.kernel.name(),
            runs.join(", ")
        ));
        for r in &self.rows {
            out.push_str(&format!("  {}\n", r.executor));
        }
        out.push_str(&format!(
            "{:<40} {:>9} {:>7} {:>12} {:>11}  {}\n",
            "executor", "raw M/s", "x cpu", "filling M/s", "generate s", "rows"
        ));
        for r in &self.rows {
            let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
            let rows = match (r.rows, r.rows_differing) {
                (Some(n), Some(0)) => format!("{n} (same as cpu)"),
                (Some(n), Some(d)) => format!("{n} ({d} differ from cpu)"),
                (Some(n), None) => n.to_string(),
                (None, _) => "-".to_string(),
            };
            out.push_str(&format!(
                "{:<40} {:>9.1} {:>7.2} {:>12.1} {:>11}  {}\n",
                r.executor.chars().take(40).collect::<String>(),
                r.raw / 1e6,
                r.ratio,
                r.filling / 1e6,
                opt(r.generate_seconds),
                rows
            ));
        }
        out.push_str(
            "raw: every pool full, nothing returned; x cpu: median of raw / the cpu's raw, \
             the executors taking turns run by run; filling: every feasible sample returned \
             and filed\n",
        );
        out.push_str(&format!(
            "a candidate's angles: re-derived on the CPU in {:.0} ns",
            self.rederive_ns
        ));
        match self.readback_ns {
            Some(r) => out.push_str(&format!(", read back from the GPU in {r:.1} ns\n")),
            None => out.push('\n'),
        }
        out
    }
}
