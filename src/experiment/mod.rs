//! The whole experiment of the paper in one call (`preselect run`): generate, train BR and
//! LM networks, evaluate them on the path, check the chosen network's poses densely,
//! readjust exactly, draw the figures and write a report a person can read. Every file goes
//! into one folder the caller gives (the binary's staging folder). Fine-tuning
//! ([`finetune`]) lives here too: it trains on and then judges on the path, so it follows
//! both the network stage and the evaluation.

mod area;
mod check;
mod figures;
pub mod finetune;
mod options;
mod report;
mod train;

pub use area::Area;
pub use check::DenseCheck;
pub use train::TrainedNet;

use crate::dataset;
use crate::error::OptionError;
use crate::eval::PathError;
use crate::generate::{self, GenerateError, Generated};
use crate::nn::{Method, NnError};
use crate::progress::{Progress, Stage};
use crate::readjust::Readjusted;
use crate::sampling::Backend;
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The paper's table I (best BR network): target, reached, relative error %.
pub const PAPER_TABLE_I: [([f64; 2], [f64; 2], f64); 5] = [
    ([-10.0, 80.0], [-9.115, 81.660], 2.30),
    ([-20.0, 80.0], [-21.753, 80.858], 2.22),
    ([0.0, 40.0], [1.273, 38.972], 1.91),
    ([0.0, 80.0], [0.811, 81.077], 1.62),
    ([20.0, 80.0], [21.020, 80.852], 1.56),
];

pub use crate::check::DENSE_STEP;

/// `run`'s weight of the end-point term (issue 11). Measured on obstacle-refined (training
/// seeds 1-3 and 4-6) and free: from 10 up the best BR network's path error meets 0.2 % max
/// and 0.1 % mean; 20 is the smallest with margin on both scenarios (max 0.07 to 0.15 %),
/// costs the angles 4 % of their mse, and is where LM also stays within 0.2 % on free.
pub const DEFAULT_POSITION_WEIGHT: f64 = 20.0;

/// `run`'s clearance weight ([`crate::nn::clearance`]). Measured with the default margin
/// (dense-path poses with a violation, best BR max path error): mid-obstacle 18 and 0.38 %
/// at 0, 0 and 0.74 % at 10, 0 and 1.29 % at 20; the paper's scenarios and five-link keep
/// their errors (obstacle-refined 0.11 %) and their 0 violations.
pub const DEFAULT_CLEARANCE_WEIGHT: f64 = 10.0;

pub use crate::nn::clearance::DEFAULT_CLEARANCE_MARGIN;
pub use options::check_methods;

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub methods: Vec<Method>,
    pub runs: usize,
    pub hidden: usize,
    pub epochs: usize,
    /// Seed of the first run's initial weights; run r uses seed + r - 1.
    pub train_seed: u64,
    /// Weight of the end-point term of the training objective ([`crate::nn::position`]).
    pub position_weight: f64,
    /// Epochs of training on both residual kinds after the angles alone.
    pub position_epochs: usize,
    /// Weight of the clearance term ([`crate::nn::clearance`]); 0 leaves it out.
    pub clearance_weight: f64,
    /// Its margin in length units; None: [`DEFAULT_CLEARANCE_MARGIN`] of the mean link.
    pub clearance_margin: Option<f64>,
    /// The area section's draw; 0 targets leaves it out.
    pub area: crate::solve::area::AreaOptions,
}

impl Default for RunOptions {
    /// `preselect run`'s defaults (the Python package's `run` too).
    fn default() -> Self {
        Self {
            methods: vec![Method::Br, Method::Lm],
            runs: crate::nn::DEFAULT_RUNS,
            hidden: crate::nn::DEFAULT_HIDDEN,
            epochs: crate::nn::DEFAULT_MAX_EPOCHS,
            train_seed: 1,
            position_weight: DEFAULT_POSITION_WEIGHT,
            position_epochs: crate::nn::position::DEFAULT_EPOCHS,
            clearance_weight: DEFAULT_CLEARANCE_WEIGHT,
            clearance_margin: None,
            area: crate::solve::area::AreaOptions::default(),
        }
    }
}

pub struct RunOutcome {
    pub generated: Generated,
    pub nets: Vec<TrainedNet>,
    /// Index into `nets` of the best of each method by training objective.
    pub best: Vec<(Method, usize)>,
    /// Index into `nets` of the network used for the dense check and readjustment.
    pub chosen: usize,
    pub dense: DenseCheck,
    /// (index into `nets`, dense poses that break a rule) of each method's best: what the
    /// choice compared first.
    pub dense_of_best: Vec<(usize, usize)>,
    pub readjusted: Vec<(PathError, Readjusted)>,
    /// The chosen network as a solver over the covered area.
    pub area: Option<Area>,
    pub stage_seconds: Vec<(&'static str, f64)>,
    /// Every file written into the folder.
    pub files: Vec<PathBuf>,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Generate(#[from] GenerateError),
    #[error(transparent)]
    Nn(#[from] NnError),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    #[error(transparent)]
    Viewer(#[from] crate::viewer::ViewerError),
    #[error("writing {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Option(#[from] OptionError),
    #[error("run cancelled")]
    Cancelled,
}

impl crate::error::Classified for RunError {
    /// An option refused before any work; the stages' own errors are the work's.
    fn is_bad_input(&self) -> bool {
        matches!(self, RunError::Option(_))
    }

    fn option(&self) -> Option<OptionError> {
        match self {
            RunError::Option(e) => Some(e.clone()),
            _ => None,
        }
    }
}

/// Err([`RunError::Cancelled`]) once the caller asked the run to stop: looked at between
/// stages (generation and training look within theirs).
fn go_on(progress: &dyn Progress) -> Result<(), RunError> {
    crate::progress::go_on(progress, RunError::Cancelled)
}

pub(crate) fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The generation stage: the dataset and its files written into `dir`.
fn generation(
    s: &Scenario,
    backend: &mut Backend,
    dir: &Path,
    progress: &dyn Progress,
) -> Result<(Generated, Vec<PathBuf>), RunError> {
    progress.stage(
        Stage::Generation,
        &format!(
            "generating the training set of `{}` on {}",
            s.name,
            backend.describe()
        ),
    );
    let g = generate::generate(s, backend, progress)?;
    go_on(progress)?;
    let files = dataset::write_all(dir, &g, s).map_err(io_error(dir))?;
    progress.note(&format!(
        "      {} rows from {} samples ({:.1} M/s), survival {:.2} %",
        g.rows.len(),
        g.raw_samples(),
        g.samples_per_second() / 1e6,
        g.survival_pct
    ));
    Ok((g, files))
}

pub fn run(
    s: &Scenario,
    backend: &mut Backend,
    o: &RunOptions,
    dir: &Path,
    progress: &dyn Progress,
) -> Result<RunOutcome, RunError> {
    o.check(s)?;
    let mut stages = Vec::new();
    let timed =
        |stages: &mut Vec<_>, name, t: Instant| stages.push((name, t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let (g, mut files) = generation(s, backend, dir, progress)?;
    timed(&mut stages, "generation", t);
    let t = Instant::now();
    let trained = train::train(s, o, dir, progress)?;
    files.extend(trained.files);
    timed(&mut stages, "training", t);
    let (nets, best) = (trained.nets, trained.best);
    go_on(progress)?;
    progress.stage(
        Stage::Check,
        &format!("checking poses every {DENSE_STEP} units along the path"),
    );
    let t = Instant::now();
    let ends: Vec<[f64; 2]> = g
        .rows
        .iter()
        .map(|r| r.sample.end_xy().map(f64::from))
        .collect();
    let (chosen, mut dense, dense_of_best) = check::choose(s, &nets, &best, &ends);
    check::attribute(&mut dense, &g);
    timed(&mut stages, "dense check", t);
    progress.stage(Stage::Readjustment, "readjusting the path points exactly");
    let t = Instant::now();
    let readjusted = check::readjust_path(s, &nets[chosen]);
    timed(&mut stages, "readjustment", t);
    go_on(progress)?;
    let t = Instant::now();
    let area = area::area(s, &nets[chosen], dir, &o.area, progress)?;
    if area.is_some() {
        timed(&mut stages, "area", t);
    }
    go_on(progress)?;
    progress.stage(Stage::Figures, "drawing figures");
    let t = Instant::now();
    files.extend(figures::draw(s, &g, &nets, chosen, &dense, dir)?);
    timed(&mut stages, "rendering", t);
    let mut outcome = RunOutcome {
        generated: g,
        nets,
        best,
        chosen,
        dense,
        dense_of_best,
        readjusted,
        area,
        stage_seconds: stages,
        files,
    };
    let path = dir.join("report.md");
    crate::io::write_atomic(&path, report::report_md(s, &outcome, o).as_bytes())
        .map_err(io_error(&path))?;
    outcome.files.push(path);
    // Last, from the files just written: the same loader as `preselect view`.
    outcome.files.push(crate::viewer::write(dir, None)?);
    Ok(outcome)
}
