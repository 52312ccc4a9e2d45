//! The command line as clap parses it ("low" arguments): every option, its help, its default.
//! Checks clap cannot express live in [`super::config`].

use clap::{Parser, Subcommand, ValueEnum};
use preselect::experiment::DEFAULT_POSITION_WEIGHT;
use preselect::nn::Method;
use preselect::nn::position::DEFAULT_EPOCHS;
use preselect::nn::{DEFAULT_HIDDEN, DEFAULT_MAX_EPOCHS, DEFAULT_RUNS};
use preselect::sampling::BackendChoice;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "preselect",
    version,
    about = "Neural inverse kinematics of redundant planar arms, trained on Monte-Carlo data \
             preselected by feasibility and fitness functions",
    long_about = None,
    after_help = "Exit codes: 0 done; 1 the run failed; 2 bad input (nothing was done); \
                  3 tiles short of rows with --require-full; 130 / 143 interrupted \
                  (SIGINT / SIGTERM; the output folder is as it was)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// The whole experiment: generate, train BR and LM networks, evaluate them on the path,
    /// check poses densely, readjust exactly, draw figures and write report.md.
    Run(RunArgs),
    /// Sample, smooth, refine and select a training set; writes dataset.csv, pools.csv,
    /// seams.csv and summary.json.
    Generate(GenerateArgs),
    /// Train networks on a dataset.csv (or fine-tune one near a path).
    Train(TrainArgs),
    /// Evaluate a network on a scenario's path (SPEC 9 table).
    Eval(EvalArgs),
    /// Solve targets with a trained network: for each, a pose that reaches it exactly and
    /// breaks no rule (network, feasibility-aware readjustment, the kept rows, random
    /// restarts); a batch from a CSV file or stdin, or a path walked point by point.
    /// Writes one CSV row per target; a summary line on stderr.
    Solve(SolveArgs),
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
pub enum ScenarioCommand {
    /// Print a scenario (built-in name or TOML file) as TOML with every default explicit;
    /// the output loads back to the same scenario.
    Show {
        /// Built-in name or path to a TOML file.
        name: String,
    },
}

/// `--backend`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU adapter if one exists, else the CPU (saying why).
    Auto,
    /// Any wgpu adapter, software ones (lavapipe) included; an error if none.
    Gpu,
    /// The CPU sampler; never touches wgpu.
    Cpu,
}

impl From<BackendArg> for BackendChoice {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Auto => BackendChoice::Auto,
            BackendArg::Gpu => BackendChoice::Gpu,
            BackendArg::Cpu => BackendChoice::Cpu,
        }
    }
}

/// `--method`, `--methods`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Levenberg-Marquardt (Matlab trainlm).
    Lm,
    /// Bayesian regularization (Matlab trainbr).
    Br,
    /// Scaled conjugate gradient (Matlab trainscg).
    Scg,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Lm => Method::Lm,
            MethodArg::Br => Method::Br,
            MethodArg::Scg => Method::Scg,
        }
    }
}

#[derive(clap::Args, Clone)]
pub struct SamplingArgs {
    /// Scenario: a built-in name (see `preselect scenarios`) or a TOML file.
    #[arg(long, short, default_value = "obstacle-refined")]
    pub scenario: String,
    /// Seed of the random stream (overrides the scenario's sampling.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Most raw samples to draw in generation (overrides sampling.budget).
    #[arg(long)]
    pub budget: Option<u64>,
    /// Which executor samples: auto (a hardware GPU, else the CPU), gpu (any adapter,
    /// software included) or cpu.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// CPU sampler threads (0: one per core; at most 4 per core). Results do not depend on
    /// it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress output on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct GenerateArgs {
    #[command(flatten)]
    pub sampling: SamplingArgs,
    /// Output folder (default: outputs/<scenario name>). Replaced as a whole when the command
    /// succeeds; left as it was otherwise.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Exit with an error (code 3) if any active tile has fewer than `keep` rows.
    #[arg(long)]
    pub require_full: bool,
}

#[derive(clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub sampling: SamplingArgs,
    /// Output folder (default: outputs/<scenario name>). Replaced as a whole when the run
    /// succeeds; left as it was otherwise.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Independent trainings per method.
    #[arg(long, default_value_t = DEFAULT_RUNS)]
    pub runs: usize,
    /// Training methods, comma-separated, each once: br (Bayesian regularization), lm
    /// (Levenberg-Marquardt), scg (scaled conjugate gradient).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [MethodArg::Br, MethodArg::Lm])]
    pub methods: Vec<MethodArg>,
    /// Neurons in the hidden layer (the paper: 19, a 2-19-7 network).
    #[arg(long, default_value_t = DEFAULT_HIDDEN)]
    pub hidden: usize,
    #[command(flatten)]
    pub training: TrainingArgs,
    /// Seed of the first run's initial weights; run r uses seed + r - 1.
    #[arg(long, default_value_t = 1)]
    pub train_seed: u64,
    /// Weight w of the end-point term of the training objective: each row's residuals are its
    /// angle errors (rad) plus w (FK(net(x, y)) - (x, y)) / L, L the mean link length of the
    /// scenario; the scenario's path, every 0.5 units, adds points with these (and the
    /// clearance) residuals and no angle target, so the network is fitted to the path it
    /// will follow. 0 trains on the angles alone, as the paper.
    #[arg(
        long,
        value_name = "W",
        allow_negative_numbers = true,
        default_value_t = DEFAULT_POSITION_WEIGHT
    )]
    pub position_weight: f64,
    /// Weight w of the clearance term, in the same epochs as the end-point term: where the
    /// network's pose at a training row brings a link within --clearance-margin of an
    /// obstacle (or through it), or over an obstacle lets the last link drop less than the
    /// margin, a residual w (margin - clearance) / L. The rows are feasible but a fit of
    /// them need not be; this keeps the network's own poses clear. 0 leaves it out; no
    /// effect without obstacles. Default: 10 with the end-point term, 0 with
    /// --position-weight 0 (the term needs it).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub clearance_weight: Option<f64>,
    /// Random targets of the area section (report.md, summary.json): the chosen network as
    /// a solver over the covered tiles, beside a numerical IK with restarts. 0 leaves it out.
    #[arg(long, value_name = "N", default_value_t = 2000)]
    pub area_targets: usize,
}

/// The training options `run` and `train` share, each with its one default.
#[derive(clap::Args, Clone, Debug)]
pub struct TrainingArgs {
    /// Maximum training epochs per run (Matlab's default 1000; use a few tens with
    /// `train --finetune`).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_EPOCHS)]
    pub epochs: usize,
    /// With --position-weight > 0: training first fits the angles alone (--epochs, exactly
    /// as without the term: that fit picks the branch of the redundancy), then continues for
    /// this many epochs on both residual kinds.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_EPOCHS)]
    pub position_epochs: usize,
    /// The clearance term's margin in length units. Default: 0.04 of the mean link length
    /// (1 for links of 25); with `train --finetune`, the network's own.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub clearance_margin: Option<f64>,
}

#[derive(clap::Args, Clone, Debug)]
pub struct TrainArgs {
    /// Training data: a dataset.csv with header tile_col,tile_row,x,y,beta_1,...,beta_n,fitness
    /// (angles in radians; n is taken from the header).
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,

    /// Training method: lm = Levenberg-Marquardt (Matlab trainlm), br = Bayesian
    /// regularization (trainbr, the paper's best), scg = scaled conjugate gradient (trainscg,
    /// which gave no usable network in the paper).
    #[arg(long, value_enum, default_value_t = MethodArg::Br)]
    pub method: MethodArg,

    /// Neurons in the hidden (tanh) layer; the paper uses 19 (2-19-7, 197 parameters).
    #[arg(
        long,
        value_name = "H",
        default_value_t = DEFAULT_HIDDEN,
        conflicts_with = "finetune"
    )]
    pub hidden: usize,

    /// Independent trainings, each from its own initial weights; run r uses seed + r - 1.
    #[arg(
        long,
        value_name = "N",
        default_value_t = DEFAULT_RUNS,
        conflicts_with = "finetune"
    )]
    pub runs: usize,

    /// Seed of the first run's Nguyen-Widrow weights (and of the 70/15/15 division with
    /// --validation). The seed of each run is stored in its network file; fine-tuning uses
    /// the stored one.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        conflicts_with = "finetune"
    )]
    pub seed: u64,

    #[command(flatten)]
    pub training: TrainingArgs,

    /// Output folder for net-<method>-<run>.json and training.csv (fine-tuning writes
    /// <net>-finetune.json and training-finetune.csv); created if missing. The files appear
    /// together when training succeeds; older net-<method>-<k>.json beyond --runs go.
    #[arg(long, value_name = "DIR", default_value = "outputs/train")]
    pub out: PathBuf,

    /// Divide the rows 70/15/15 into training, validation and test sets (seeded) and stop
    /// once 6 epochs in a row fail to improve on the best validation error, keeping the
    /// network of that best epoch. lm and scg only: br regularizes itself and trains on all
    /// rows.
    #[arg(long)]
    pub validation: bool,

    /// Fine-tune this network file instead of training new ones: continue training it for
    /// --epochs on the rows near the path of --scenario only (paper 5.1).
    #[arg(long, value_name = "NET", requires = "scenario")]
    pub finetune: Option<PathBuf>,

    /// With --finetune: use the rows of tiles within K tiles (Chebyshev distance in tile
    /// column and row) of the tile of some path point.
    #[arg(long, value_name = "K", default_value_t = 1, requires = "finetune")]
    pub near_path: usize,

    /// The scenario (a built-in name or a TOML file) the dataset was generated for. Its links
    /// give the end-point term (--position-weight) and the end-point error reported after
    /// each training, and its path the term's path points (every 0.5 units, end-point and
    /// clearance residuals, no angle target); its area bounds the rows; with --finetune, its
    /// path and tile grid select the rows.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: Option<String>,

    /// Weight w of the end-point term: each row's residuals are its angle errors (rad) plus
    /// w (FK(net(x, y)) - (x, y)) / L, L the mean link length of --scenario, which this needs
    /// (dataset.csv holds no links). Default 0: the angles alone, as in the paper, bit for
    /// bit; with --finetune, the network's own weight. `preselect run` uses 20.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub position_weight: Option<f64>,

    /// Weight w of the clearance term (see `preselect run --help`), which needs --scenario
    /// (its obstacles) and --position-weight > 0. Default 0; with --finetune, the network's
    /// own. `preselect run` uses 10.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub clearance_weight: Option<f64>,

    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args, Clone, Debug)]
pub struct EvalArgs {
    /// Network file written by `preselect train`.
    #[arg(long, value_name = "FILE")]
    pub net: PathBuf,

    /// Scenario whose path is evaluated: a built-in name or a TOML file. Its number of links
    /// must equal the network's outputs.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,

    /// Also write eval.csv (target, reached, errors and the net's angles per path point)
    /// into this folder; created if missing.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

#[derive(clap::Args)]
#[command(
    after_help = "Output columns: x, y, [segment, step_deg, seam with --path], status \
(exact, exact-but-infeasible, unreachable, outside-covered-area, no-feasible-pose-found), \
method (network, feasible-readjust, tile-rows, restart, warm-start), error (end-point \
distance), iterations, violations (rules broken, `;`-separated), beta_1..beta_n (radians)."
)]
pub struct SolveArgs {
    /// Run folder written by `preselect run`: its scenario (summary.json), the network `run`
    /// chose (summary.json's area.network_file; else best-br.json, best-lm.json,
    /// best-scg.json) and its kept rows (dataset.csv).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["net", "scenario", "dataset"])]
    pub run: Option<PathBuf>,

    /// Network file written by `preselect train` or `run` (needs --scenario).
    #[arg(long, value_name = "FILE", requires = "scenario")]
    pub net: Option<PathBuf>,

    /// The network's scenario: a built-in name or a TOML file (with --net).
    #[arg(long, value_name = "NAME|FILE", requires = "net")]
    pub scenario: Option<String>,

    /// With --net: the dataset.csv it was trained on, whose rows seed the search and whose
    /// tiles are the covered area (without it: every active tile within reach, no row seeds).
    #[arg(long, value_name = "FILE", requires = "net")]
    pub dataset: Option<PathBuf>,

    /// Targets: a CSV file with columns x and y (header required; other columns ignored),
    /// or - for stdin.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "path")]
    pub targets: Option<PathBuf>,

    /// A path instead of targets: points "x,y x,y ...", walked in steps of --step, each
    /// point warm-started from the previous exact pose; seams are reported.
    #[arg(long, value_name = "\"x,y x,y ...\"", allow_hyphen_values = true)]
    pub path: Option<String>,

    /// Largest spacing of the points along --path, length units.
    #[arg(long, default_value_t = 0.5, value_name = "D")]
    pub step: f64,

    /// Output CSV file (written whole, or not at all; not inside the --run folder), or - for
    /// stdout.
    #[arg(long, short, default_value = "-", value_name = "FILE.csv")]
    pub out: PathBuf,

    /// Seed of the random restarts (answers depend on it and the targets only).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,

    /// Random restarts per target at most, after the network and the rows.
    #[arg(long, default_value_t = 20)]
    pub restarts: usize,

    /// Solver threads (0: one per core). Answers do not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,

    /// No summary on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Scenario: a built-in name or a TOML file. A spatial one (panda, iiwa7, a URDF
    /// scenario) measures the spatial kernel on the CPU at every vector width.
    #[arg(long, short, default_value = "obstacle-refined")]
    pub scenario: String,
    /// Executors to measure besides the CPU: auto (any wgpu adapter, software ones included,
    /// else the CPU alone), gpu (an error without an adapter) or cpu (the CPU alone).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// Seconds each raw measurement runs; the table shows the median of --repeats.
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
    /// Measurements per executor (at least 1).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Skip the whole generate.
    #[arg(long)]
    pub no_generate: bool,
    /// CPU sampler threads (0: one per core; at most 4 per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress output on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct ViewArgs {
    /// A folder written by `preselect run` (or `generate`: then without networks).
    pub run_dir: PathBuf,
    /// Where to write the page (default: RUN_DIR/viewer.html).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}
