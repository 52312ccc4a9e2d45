//! The `preselect` command line: parse, validate into a config, call the library.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use preselect::generate::{self, Generated};
use preselect::nn::Method;
use preselect::nn::cli::{EvalArgs, TrainArgs, run_eval, run_train};
use preselect::sampling::{Backend, BackendChoice};
use preselect::scenario::{BUILTIN_NAMES, Scenario, builtin};
use preselect::{dataset, experiment};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "preselect",
    version,
    about = "Neural inverse kinematics of redundant planar arms, trained on Monte-Carlo data \
             preselected by feasibility and fitness functions",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The whole experiment: generate, train BR and LM networks, evaluate them on the path,
    /// check poses densely, readjust exactly, draw figures and write report.md.
    Run(RunArgs),
    /// Sample, smooth, refine and select a training set; writes dataset.csv, pools.csv and
    /// summary.json.
    Generate(GenerateArgs),
    /// Train networks on a dataset.csv (or fine-tune one near a path).
    Train(TrainArgs),
    /// Evaluate a network on a scenario's path (SPEC 9 table).
    Eval(EvalArgs),
    /// Raw samples per second of the GPU and the CPU measured in the same run, and the whole
    /// generate of the scenario on each; prints a table.
    Bench(BenchArgs),
    /// Write viewer.html, the interactive page of a run folder (the network following the
    /// pointer, the path played as in the paper's Fig. 12, the tiles' kept rows as in Fig. 10).
    View(ViewArgs),
    /// List the built-in scenarios.
    Scenarios,
    /// Inspect a scenario.
    Scenario {
        #[command(subcommand)]
        what: ScenarioCommand,
    },
}

#[derive(Subcommand)]
enum ScenarioCommand {
    /// Print a scenario (built-in name or TOML file) as TOML with every default explicit;
    /// the output loads back to the same scenario.
    Show {
        /// Built-in name or path to a TOML file.
        name: String,
    },
}

#[derive(clap::Args, Clone)]
struct SamplingArgs {
    /// Scenario: a built-in name (see `preselect scenarios`) or a TOML file.
    #[arg(long, short, default_value = "obstacle-refined")]
    scenario: String,
    /// Seed of the random stream (overrides the scenario's sampling.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Most raw samples to draw in generation (overrides sampling.budget).
    #[arg(long)]
    budget: Option<u64>,
    /// Which executor samples: auto (a hardware GPU, else the CPU), gpu (any adapter,
    /// software included) or cpu.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    backend: BackendChoice,
    /// CPU sampler threads (0: one per core). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress output on stderr.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct GenerateArgs {
    #[command(flatten)]
    sampling: SamplingArgs,
    /// Output directory (default: outputs/<scenario name>).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Exit with an error (code 3) if any active tile has fewer than `keep` rows.
    #[arg(long)]
    require_full: bool,
}

#[derive(clap::Args)]
struct RunArgs {
    #[command(flatten)]
    sampling: SamplingArgs,
    /// Output directory (default: outputs/<scenario name>).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Independent trainings per method.
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Training methods, comma-separated: br (Bayesian regularization), lm
    /// (Levenberg-Marquardt), scg (scaled conjugate gradient).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Method::Br, Method::Lm])]
    methods: Vec<Method>,
    /// Neurons in the hidden layer (the paper: 19, a 2-19-7 network).
    #[arg(long, default_value_t = 19)]
    hidden: usize,
    /// Maximum training epochs per run.
    #[arg(long, default_value_t = 1000)]
    epochs: usize,
    /// Seed of the first run's initial weights; run r uses seed + r - 1.
    #[arg(long, default_value_t = 1)]
    train_seed: u64,
    /// Weight w of the end-point term of the training objective: each row's residuals are its
    /// angle errors (rad) plus w (FK(net(x, y)) - (x, y)) / L, L the mean link length of the
    /// scenario. 0 trains on the angles alone, as the paper.
    #[arg(
        long,
        value_name = "W",
        allow_negative_numbers = true,
        default_value_t = experiment::DEFAULT_POSITION_WEIGHT
    )]
    position_weight: f64,
    /// With --position-weight > 0: training first fits the angles alone (--epochs), then
    /// continues for this many epochs on both residual kinds.
    #[arg(long, value_name = "N", default_value_t = preselect::nn::position::DEFAULT_EPOCHS)]
    position_epochs: usize,
}

fn run_run(a: &RunArgs) -> Result<ExitCode> {
    if a.runs == 0
        || a.hidden == 0
        || a.epochs == 0
        || a.position_epochs == 0
        || a.methods.is_empty()
    {
        return Err(BadInput(
            "--runs, --hidden, --epochs, --position-epochs and --methods must be at least 1".into(),
        )
        .into());
    }
    preselect::nn::position::check_weight(a.position_weight)?;
    let (s, out, mut backend) = prepare(&a.sampling, &a.out)?;
    let started = std::time::Instant::now();
    let opts = experiment::RunOptions {
        out: out.clone(),
        methods: a.methods.clone(),
        runs: a.runs,
        hidden: a.hidden,
        epochs: a.epochs,
        train_seed: a.train_seed,
        position_weight: a.position_weight,
        position_epochs: a.position_epochs,
        quiet: a.sampling.quiet,
    };
    let o = experiment::run(&s, &mut backend, &opts)?;
    report(&o.generated, &s);
    for &(method, i) in &o.best {
        let n = &o.nets[i];
        println!(
            "best {method}: run {}, mse {:.3e}, path error max {:.2} % mean {:.2} % (paper: max 2.30 %)",
            n.run, n.report.performance, n.summary.max_rel_pct, n.summary.mean_rel_pct
        );
    }
    println!(
        "dense path: {} poses, {} with a violation; readjusted {} points, largest remaining error {:.1e}",
        o.dense.points.len(),
        o.dense.poses_with_violations,
        o.readjusted.len(),
        o.readjusted.iter().map(|r| r.1.error).fold(0.0, f64::max)
    );
    println!(
        "wrote {} files to {} in {:.1} s; see report.md",
        o.files.len(),
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Scenario: a built-in name or a TOML file.
    #[arg(long, short, default_value = "obstacle-refined")]
    scenario: String,
    /// Executors to measure besides the CPU: auto (any wgpu adapter, software ones included,
    /// else the CPU alone), gpu (an error without an adapter) or cpu (the CPU alone).
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    backend: BackendChoice,
    /// Seconds each raw measurement runs; the table shows the median of --repeats.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Skip the whole generate.
    #[arg(long)]
    no_generate: bool,
    /// CPU sampler threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress output on stderr.
    #[arg(long, short)]
    quiet: bool,
}

fn run_bench(a: &BenchArgs) -> Result<ExitCode> {
    let s = Scenario::resolve(&a.scenario)?;
    if !(a.seconds > 0.0 && a.seconds.is_finite()) {
        return Err(BadInput(format!("--seconds must be positive, not {}", a.seconds)).into());
    }
    let report = preselect::bench::bench(
        &s,
        &preselect::bench::BenchOptions {
            backend: a.backend,
            threads: a.threads,
            seconds: a.seconds,
            repeats: a.repeats,
            generate: !a.no_generate,
            quiet: a.quiet,
        },
    )?;
    print!("{}", report.table());
    Ok(ExitCode::SUCCESS)
}

#[derive(clap::Args)]
struct ViewArgs {
    /// A folder written by `preselect run` (or `generate`: then without networks).
    run_dir: PathBuf,
    /// Where to write the page (default: RUN_DIR/viewer.html).
    #[arg(long, short)]
    out: Option<PathBuf>,
}

fn run_view(a: &ViewArgs) -> Result<ExitCode> {
    let file = preselect::viewer::write(&a.run_dir, a.out.as_deref()).map_err(|e| {
        if e.is_bad_input() {
            anyhow::Error::new(BadInput(e.to_string()))
        } else {
            e.into()
        }
    })?;
    println!("wrote {}", file.display());
    Ok(ExitCode::SUCCESS)
}

/// Bad input (exit code 2), as opposed to a failure while working (exit code 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct BadInput(String);

fn load_scenario(a: &SamplingArgs) -> Result<Scenario> {
    let mut s = Scenario::resolve(&a.scenario)?;
    if let Some(seed) = a.seed {
        s.sampling.seed = seed;
    }
    if let Some(b) = a.budget {
        s.sampling.budget = b;
    }
    s.validate()?;
    Ok(s)
}

/// Everything a sampling command needs before work starts: the validated scenario, a
/// writable output directory (default `outputs/<scenario>`), the chosen executor.
fn prepare(a: &SamplingArgs, out: &Option<PathBuf>) -> Result<(Scenario, PathBuf, Backend)> {
    let s = load_scenario(a)?;
    let out = out
        .clone()
        .unwrap_or_else(|| PathBuf::from("outputs").join(&s.name));
    check_writable(&out)?;
    let backend = Backend::choose(a.backend, a.threads, a.quiet)?;
    Ok((s, out, backend))
}

fn run_generate(a: &GenerateArgs) -> Result<ExitCode> {
    let (s, out, mut backend) = prepare(&a.sampling, &a.out)?;
    let g = generate::generate(&s, &mut backend, a.sampling.quiet)?;
    if let Some(line) = backend.report().filter(|_| !a.sampling.quiet) {
        eprintln!("{line}");
    }
    let files =
        dataset::write_all(&out, &g, &s).with_context(|| format!("writing {}", out.display()))?;
    report(&g, &s);
    for f in files {
        println!("wrote {}", f.display());
    }
    if a.require_full && !g.short_tiles().is_empty() {
        eprintln!(
            "error: {} active tiles have fewer than {} rows (--require-full)",
            g.short_tiles().len(),
            s.smoothing.keep
        );
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}

/// Fails early, before any work, if `dir` cannot be created or written.
fn check_writable(dir: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        BadInput(format!(
            "cannot create output directory {}: {e}",
            dir.display()
        ))
    })?;
    let probe = dir.join(".preselect-write-test");
    std::fs::write(&probe, b"").map_err(|e| {
        BadInput(format!(
            "output directory {} is not writable: {e}",
            dir.display()
        ))
    })?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

fn report(g: &Generated, s: &Scenario) {
    println!(
        "scenario {}: {} active tiles, backend {}",
        s.name,
        g.grid.active_count(),
        g.backend
    );
    println!(
        "samples: {} generation + {} refinement + {} repair in {:.2} s sampling ({:.1} M/s); feasible {:.3} %",
        g.generation_samples,
        g.refinement_samples,
        g.repair_samples,
        g.sampling_seconds,
        g.samples_per_second() / 1e6,
        100.0 * g.feasible_fraction
    );
    println!(
        "smoothing: {:.2} % of pooled samples survived the first pass, {:.2} % the last",
        g.survival_pct, g.final_survival_pct
    );
    println!("rows: {} ({} per tile)", g.rows.len(), s.smoothing.keep);
    let (sc, sr) = g.grid.col_row(g.start);
    let how = match &g.start_choice {
        Some(c) => format!(
            "chosen automatically from {} candidates, {} path tiles in its first component",
            c.candidates, c.chosen.path_tiles
        ),
        None => "given by the scenario".into(),
    };
    println!("start tile: ({sc}, {sr}), {how}");
    println!(
        "coverage: {:.1} % of the reached tiles hold {} rows; {} component(s), {} seam(s)",
        g.coverage_pct(),
        s.smoothing.keep,
        g.components(),
        g.seams.len()
    );
    for line in g.crossing_lines(&s.path) {
        eprintln!("warning: {line}");
    }
    let short = g.short_tiles();
    if !short.is_empty() {
        println!("{} active tiles fell short:", short.len());
        for t in short {
            println!(
                "  tile col {} row {}: {} of {} rows ({})",
                t.col,
                t.row,
                t.kept,
                s.smoothing.keep,
                t.shortfall.map_or("", |r| r.as_str())
            );
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(a) => run_run(&a),
        Command::Generate(a) => run_generate(&a),
        Command::Train(a) => run_train(&a).map(|()| ExitCode::SUCCESS),
        Command::Eval(a) => run_eval(&a).map(|()| ExitCode::SUCCESS),
        Command::Bench(a) => run_bench(&a),
        Command::View(a) => run_view(&a),
        Command::Scenarios => {
            for name in BUILTIN_NAMES {
                let s = builtin(name).expect("listed built-in");
                println!("{name:<18} {}", s.description);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario {
            what: ScenarioCommand::Show { name },
        } => {
            print!("{}", Scenario::resolve(&name)?.to_toml());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e:#}");
            let bad = preselect::nn::is_bad_input(&e) || e.chain().any(|c| c.is::<BadInput>());
            ExitCode::from(if bad { 2 } else { 1 })
        }
    }
}
