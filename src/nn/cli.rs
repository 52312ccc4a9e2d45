//! `preselect train` and `preselect eval`: clap arguments, checked before any work, then the
//! library calls. Progress goes to stderr, tables to stdout, files are written atomically.

use super::json::{self, TrainingInfo};
use super::{
    Dataset, EpochRecord, Method, Mlp, NnError, PositionTerm, TrainOptions, TrainReport,
    new_network, rows_near_path, train, write_atomic,
};
use crate::eval;
use crate::scenario::Scenario;
use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Args, Clone, Debug)]
pub struct TrainArgs {
    /// Training data: a dataset.csv with header tile_col,tile_row,x,y,beta_1,...,beta_n,fitness
    /// (angles in radians; n is taken from the header).
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,

    /// Training method: lm = Levenberg-Marquardt (Matlab trainlm), br = Bayesian
    /// regularization (trainbr, the paper's best), scg = scaled conjugate gradient (trainscg,
    /// which gave no usable network in the paper).
    #[arg(long, value_enum, default_value_t = Method::Br)]
    pub method: Method,

    /// Neurons in the hidden (tanh) layer; the paper uses 19 (2-19-7, 197 parameters).
    #[arg(
        long,
        value_name = "H",
        default_value_t = 19,
        conflicts_with = "finetune"
    )]
    pub hidden: usize,

    /// Independent trainings, each from its own initial weights; run r uses seed + r - 1.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 3,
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

    /// Maximum training epochs (Matlab's default 1000; use a few tens with --finetune).
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub epochs: usize,

    /// Output directory for net-<method>-<run>.json and training.csv (fine-tuning writes
    /// <net>-finetune.json and training-finetune.csv); created if missing.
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
    /// each training; with --finetune, its path and tile grid select the rows.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: Option<String>,

    /// Weight w of the end-point term: each row's residuals are its angle errors (rad) plus
    /// w (FK(net(x, y)) - (x, y)) / L, L the mean link length of --scenario, which this needs
    /// (dataset.csv holds no links). Default 0: the angles alone, as in the paper, bit for
    /// bit; with --finetune, the network's own weight. `preselect run` uses 20.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub position_weight: Option<f64>,

    /// With --position-weight > 0: training first fits the angles alone (--epochs, exactly
    /// as without the term: that fit picks the branch of the redundancy), then continues for
    /// this many epochs on both residual kinds.
    #[arg(long, value_name = "N", default_value_t = super::position::DEFAULT_EPOCHS)]
    pub position_epochs: usize,

    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args, Clone, Debug)]
pub struct EvalArgs {
    /// Network file written by `preselect train`.
    #[arg(long, value_name = "FILE")]
    pub net: PathBuf,

    /// Scenario whose path is evaluated: a built-in name or a TOML file. Its number of links
    /// must equal the network's outputs.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,

    /// Also write eval.csv (target, reached, errors and the net's angles per path point)
    /// into this directory; created if missing.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl TrainArgs {
    /// Option rules clap cannot express, checked before the data is read.
    fn check(&self) -> Result<(), NnError> {
        let bad = |m: &str| Err(NnError::Options(m.into()));
        if self.hidden == 0 {
            return bad("--hidden must be at least 1");
        }
        if self.runs == 0 {
            return bad("--runs must be at least 1");
        }
        if self.epochs == 0 {
            return bad("--epochs must be at least 1");
        }
        if let Some(w) = self.position_weight {
            super::position::check_weight(w)?;
            if w > 0.0 && self.scenario.is_none() {
                return Err(NnError::Options(format!(
                    "--position-weight {w} needs the arm's link lengths, which dataset.csv does \
                     not hold: give --scenario NAME|FILE, the scenario the dataset was generated \
                     for"
                )));
            }
        }
        if self.position_epochs == 0 {
            return bad("--position-epochs must be at least 1");
        }
        self.options(self.seed, None).check()
    }

    fn options(&self, seed: u64, position: Option<PositionTerm>) -> TrainOptions {
        TrainOptions {
            method: self.method,
            epochs: self.epochs,
            validation: self.validation,
            seed,
            position,
        }
    }

    /// The end-point term of a training: `weight` on the links of `scenario`, if there is
    /// one.
    fn position_term(&self, scenario: Option<&Scenario>, weight: f64) -> Option<PositionTerm> {
        scenario.map(|s| PositionTerm {
            weight,
            links: s.arm.links.clone(),
            epochs: self.position_epochs,
        })
    }
}

pub fn run_train(args: &TrainArgs) -> anyhow::Result<()> {
    args.check()?;
    let scenario = args
        .scenario
        .as_deref()
        .map(Scenario::resolve)
        .transpose()?;
    let data = Dataset::read(&args.data)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;
    match &args.finetune {
        None => train_runs(args, &data, scenario.as_ref()),
        Some(net) => {
            let scenario = scenario.expect("clap requires --scenario with --finetune");
            finetune(args, &data, net, &scenario)
        }
    }
}

fn train_runs(args: &TrainArgs, data: &Dataset, scenario: Option<&Scenario>) -> anyhow::Result<()> {
    data.check_capacity(args.hidden)?;
    let mut history = History::new();
    let position = args.position_term(scenario, args.position_weight.unwrap_or(0.0));
    for run in 1..=args.runs {
        let seed = args.seed.wrapping_add(run as u64 - 1);
        let mut net = new_network(data, args.hidden, seed)?;
        let label = format!("{} run {run}/{}", args.method, args.runs);
        let opts = args.options(seed, position.clone());
        let report = train_one(args, &mut net, data, &opts, run, &label, &mut history)?;
        let info = TrainingInfo::from_report(args.method, run, seed, &report);
        let path = args.out.join(format!("net-{}-{run}.json", args.method));
        json::save(&path, &net, info)
            .with_context(|| format!("cannot write {}", path.display()))?;
        history.save(&args.out.join("training.csv"))?;
    }
    Ok(())
}

fn finetune(
    args: &TrainArgs,
    data: &Dataset,
    net_path: &Path,
    scenario: &Scenario,
) -> anyhow::Result<()> {
    let (mut net, source) = json::load(net_path)?;
    let before = eval::summarize(&eval::path_errors(&net, scenario)?);
    let rows = rows_near_path(data, scenario, args.near_path)?;
    let near = data.subset(&rows);
    if near.rows() < net.n_params() {
        return Err(NnError::Options(format!(
            "only {} rows of {} lie within {} tile(s) of the path of `{}`, fewer than the {} \
             parameters of the network; use a larger --near-path",
            near.rows(),
            data.file,
            args.near_path,
            scenario.name,
            net.n_params()
        ))
        .into());
    }
    let mut history = History::new();
    let label = format!(
        "finetune {} ({} rows near the path)",
        args.method,
        near.rows()
    );
    let weight = args.position_weight.unwrap_or(source.position_weight);
    let opts = args.options(source.seed, args.position_term(Some(scenario), weight));
    let report = train_one(
        args,
        &mut net,
        &near,
        &opts,
        source.run,
        &label,
        &mut history,
    )?;
    let after = eval::summarize(&eval::path_errors(&net, scenario)?);
    if !args.quiet {
        eprintln!(
            "path of `{}`: max rel error {:.2} % -> {:.2} %, mean {:.2} % -> {:.2} %",
            scenario.name,
            before.max_rel_pct,
            after.max_rel_pct,
            before.mean_rel_pct,
            after.mean_rel_pct
        );
    }
    let mut info = TrainingInfo::from_report(args.method, source.run, source.seed, &report);
    info.finetuned_from = Some(net_path.display().to_string());
    info.near_path = Some(args.near_path);
    let stem = net_path
        .file_stem()
        .map_or("net".into(), |s| s.to_string_lossy().into_owned());
    let path = args.out.join(format!("{stem}-finetune.json"));
    json::save(&path, &net, info).with_context(|| format!("cannot write {}", path.display()))?;
    history.save(&args.out.join("training-finetune.csv"))?;
    Ok(())
}

/// One training with its progress bar and a summary line on stderr.
fn train_one(
    args: &TrainArgs,
    net: &mut Mlp,
    data: &Dataset,
    opts: &TrainOptions,
    run: usize,
    label: &str,
    history: &mut History,
) -> anyhow::Result<TrainReport> {
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.epochs as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(label.to_string());
    let report = train(net, data, opts, &mut |r: &EpochRecord| {
        history.push(args.method, run, r);
        bar.set_position(r.epoch as u64);
        if r.epoch.is_multiple_of(10) {
            bar.set_message(epoch_message(r));
        }
    })?;
    bar.finish_and_clear();
    if !args.quiet {
        let mut line = format!(
            "{label}: {} epochs, mse {:.4e} rad²",
            report.epochs, report.performance
        );
        if let Some(g) = report.gamma {
            line += &format!(", gamma {g:.1} of {}", net.n_params());
        }
        if let Some(e) = report.end_point_rms {
            line += &format!(", end point rms {e:.3} (w {})", report.position_weight);
        }
        if let (Some(v), Some(t)) = (report.validation_performance, report.test_performance) {
            line += &format!(", validation {v:.4e}, test {t:.4e}");
        }
        line += &format!(", {} ({:.2} s)", report.stop, report.seconds);
        eprintln!("{line}");
    }
    Ok(report)
}

fn epoch_message(r: &EpochRecord) -> String {
    let mut m = format!("mse {:.3e}", r.performance);
    if let Some(mu) = r.mu {
        m += &format!(" mu {mu:.0e}");
    }
    if let Some(g) = r.gamma {
        m += &format!(" gamma {g:.1}");
    }
    m
}

/// The training record of every run of one invocation, as `training.csv`.
/// The per-epoch record of one or more trainings, saved as `training.csv`.
pub struct History {
    writer: csv::Writer<Vec<u8>>,
}

impl Default for History {
    fn default() -> Self {
        Self::new()
    }
}

impl History {
    pub fn new() -> Self {
        let mut writer = csv::Writer::from_writer(vec![]);
        writer
            .write_record([
                "method",
                "run",
                "epoch",
                "performance",
                "mu",
                "gamma",
                "gradient_norm",
                "validation_performance",
            ])
            .expect("writing to memory");
        Self { writer }
    }

    pub fn push(&mut self, method: Method, run: usize, r: &EpochRecord) {
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        self.writer
            .write_record([
                method.name().to_string(),
                run.to_string(),
                r.epoch.to_string(),
                r.performance.to_string(),
                opt(r.mu),
                opt(r.gamma),
                r.gradient_norm.to_string(),
                opt(r.validation),
            ])
            .expect("writing to memory");
    }

    /// Rewritten after every run, so an interrupted invocation keeps the finished runs.
    pub fn save(&mut self, path: &Path) -> anyhow::Result<()> {
        self.writer.flush()?;
        write_atomic(path, self.writer.get_ref())
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

pub fn run_eval(args: &EvalArgs) -> anyhow::Result<()> {
    let (net, info) = json::load(&args.net)?;
    let scenario = Scenario::resolve(&args.scenario)?;
    let rows = eval::path_errors(&net, &scenario)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output directory {}", dir.display()))?;
        let path = dir.join("eval.csv");
        write_atomic(&path, &eval::csv_bytes(&rows))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let mut out = std::io::stdout().lock();
    let printed = writeln!(
        out,
        "network {} (2-{}-{}, {} run {}, {} epochs, mse {:.4e}) on the path of `{}`",
        args.net.display(),
        net.hidden(),
        net.outputs(),
        info.method,
        info.run,
        info.epochs,
        info.final_performance,
        scenario.name
    )
    .and_then(|_| eval::write_table(&mut out, &rows))
    .and_then(|_| out.flush());
    match printed {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("cannot write to stdout"),
    }
}
