//! Validated configurations ("high" arguments): every check that can be made before work
//! is made here, naming the option, the value and what to do.

use super::args::{BenchArgs, EvalArgs, GenerateArgs, MethodArg, RunArgs, SamplingArgs, TrainArgs};
use super::exit::bad;
use anyhow::Result;
use preselect::bench::BenchOptions;
use preselect::error::Num;
use preselect::experiment::{DEFAULT_CLEARANCE_WEIGHT, RunOptions};
use preselect::nn::position::check_weight;
use preselect::nn::{Method, Mlp};
use preselect::sampling::BackendChoice;
use preselect::scenario::Scenario;
use preselect::solve::area::AreaOptions;
use std::path::PathBuf;

pub struct Sampling {
    pub scenario: Scenario,
    pub backend: BackendChoice,
    pub threads: usize,
    pub quiet: bool,
}

/// `--threads`, checked by the library (at most `THREADS_PER_CORE` per core), in the CLI's
/// words.
pub fn threads(t: usize) -> Result<usize> {
    preselect::sampling::check_threads(t)
        .or_else(|e| bad(format!("--threads {}: {}", e.asked, e.rule())))
}

pub fn sampling(a: &SamplingArgs) -> Result<Sampling> {
    let mut s = Scenario::resolve(&a.scenario)?;
    if let Some(seed) = a.seed {
        s.sampling.seed = seed;
    }
    if let Some(b) = a.budget {
        s.sampling.budget = b;
    }
    s.validate()?;
    Ok(Sampling {
        scenario: s,
        backend: a.backend.into(),
        threads: threads(a.threads)?,
        quiet: a.quiet,
    })
}

/// `--out`, or `outputs/<scenario name>` (the name is validated to be a plain file name).
fn out_dir(out: &Option<PathBuf>, s: &Scenario) -> PathBuf {
    out.clone()
        .unwrap_or_else(|| PathBuf::from("outputs").join(&s.name))
}

pub struct Generate {
    pub sampling: Sampling,
    pub out: PathBuf,
    pub require_full: bool,
}

pub fn generate(a: &GenerateArgs) -> Result<Generate> {
    let sampling = sampling(&a.sampling)?;
    Ok(Generate {
        out: out_dir(&a.out, &sampling.scenario),
        sampling,
        require_full: a.require_full,
    })
}

pub struct Run {
    pub sampling: Sampling,
    pub out: PathBuf,
    pub options: RunOptions,
}

fn at_least_one(option: &str, v: usize) -> Result<()> {
    if v == 0 {
        return bad(format!("{option} must be at least 1, not 0"));
    }
    Ok(())
}

/// Each method once.
pub fn methods(list: &[MethodArg]) -> Result<Vec<Method>> {
    let mut out: Vec<Method> = Vec::new();
    for &m in list {
        let m = Method::from(m);
        if out.contains(&m) {
            return bad(format!("--methods names {m} twice; give each method once"));
        }
        out.push(m);
    }
    if out.is_empty() {
        return bad("--methods must name at least one method");
    }
    Ok(out)
}

pub fn run(a: &RunArgs) -> Result<Run> {
    at_least_one("--runs", a.runs)?;
    at_least_one("--hidden", a.hidden)?;
    at_least_one("--epochs", a.training.epochs)?;
    at_least_one("--position-epochs", a.training.position_epochs)?;
    check_weight(a.position_weight)?;
    let clearance_weight = a.clearance_weight.unwrap_or(if a.position_weight > 0.0 {
        DEFAULT_CLEARANCE_WEIGHT
    } else {
        0.0
    });
    check_clearance(
        clearance_weight,
        a.training.clearance_margin,
        a.position_weight,
    )?;
    let methods = methods(&a.methods)?;
    let sampling = sampling(&a.sampling)?;
    let s = &sampling.scenario;
    check_margin(a.training.clearance_margin, s)?;
    let params = Mlp::param_count(a.hidden, s.n_links());
    let rows = s.max_rows();
    if rows < params {
        return bad(format!(
            "--hidden {}: a 2-{}-{} network has {params} parameters, more than the {rows} rows `{}` can give at most ({} active tiles x keep {}); use a smaller --hidden",
            a.hidden,
            a.hidden,
            s.n_links(),
            s.name,
            rows / s.smoothing.keep,
            s.smoothing.keep
        ));
    }
    let area = AreaOptions {
        targets: a.area_targets,
        ..AreaOptions::default()
    };
    area.check()
        .or_else(|e| bad(format!("--area-targets {}: {e}", a.area_targets)))?;
    Ok(Run {
        out: out_dir(&a.out, s),
        options: RunOptions {
            methods,
            runs: a.runs,
            hidden: a.hidden,
            epochs: a.training.epochs,
            train_seed: a.train_seed,
            position_weight: a.position_weight,
            position_epochs: a.training.position_epochs,
            clearance_weight,
            clearance_margin: a.training.clearance_margin,
            area,
        },
        sampling,
    })
}

/// `train`'s options that need no file: counts, the weight and its scenario.
pub fn train(a: &TrainArgs) -> Result<Option<Scenario>> {
    at_least_one("--hidden", a.hidden)?;
    at_least_one("--runs", a.runs)?;
    at_least_one("--epochs", a.training.epochs)?;
    at_least_one("--position-epochs", a.training.position_epochs)?;
    if a.validation && Method::from(a.method) == Method::Br {
        return bad(
            "--validation does not apply to br (Bayesian regularization trains on all rows and regularizes itself); use it with lm or scg",
        );
    }
    if let Some(w) = a.position_weight {
        check_weight(w)?;
        if w > 0.0 && a.scenario.is_none() {
            return bad(format!(
                "--position-weight {} needs the arm's link lengths, which dataset.csv does not hold: give --scenario NAME|FILE, the scenario the dataset was generated for",
                Num(w)
            ));
        }
    }
    // A margin given is checked even where no weight uses it (and with --finetune).
    check_clearance(0.0, a.training.clearance_margin, 0.0)?;
    if let Some(w) = a.clearance_weight {
        if w > 0.0 && a.scenario.is_none() {
            return bad(format!(
                "--clearance-weight {} needs the scenario's obstacles and links, which dataset.csv does not hold: give --scenario NAME|FILE, the scenario the dataset was generated for",
                Num(w)
            ));
        }
        if a.finetune.is_none() {
            check_clearance(
                w,
                a.training.clearance_margin,
                a.position_weight.unwrap_or(0.0),
            )?;
        }
    }
    let scenario = a.scenario.as_deref().map(Scenario::resolve).transpose()?;
    if let Some(s) = &scenario {
        check_margin(a.training.clearance_margin, s)?;
    }
    Ok(scenario)
}

/// The clearance margin against the arm it trains.
fn check_margin(margin: Option<f64>, s: &Scenario) -> Result<()> {
    let links = &s.arm.links;
    let mean = links.iter().sum::<f64>() / links.len() as f64;
    preselect::nn::clearance::check_margin(margin, mean).or_else(|e| bad(e.to_string()))
}

pub struct Eval {
    pub scenario: Scenario,
}

pub fn eval(a: &EvalArgs) -> Result<Eval> {
    Ok(Eval {
        scenario: Scenario::resolve(&a.scenario)?,
    })
}

pub struct Bench {
    pub scenario: Scenario,
    pub options: BenchOptions,
    pub quiet: bool,
}

pub fn bench(a: &BenchArgs) -> Result<Bench> {
    if !(a.seconds > 0.0 && a.seconds.is_finite()) {
        return bad(format!(
            "--seconds must be a positive number, not {}",
            Num(a.seconds)
        ));
    }
    at_least_one("--repeats", a.repeats)?;
    Ok(Bench {
        scenario: Scenario::resolve(&a.scenario)?,
        options: BenchOptions {
            backend: a.backend.into(),
            threads: threads(a.threads)?,
            seconds: a.seconds,
            repeats: a.repeats,
            generate: !a.no_generate,
        },
        quiet: a.quiet,
    })
}

/// The clearance options, refused before any work.
fn check_clearance(weight: f64, margin: Option<f64>, position_weight: f64) -> Result<()> {
    preselect::nn::clearance::check_options(weight, margin, position_weight)
        .or_else(|e| bad(e.to_string()))
}
