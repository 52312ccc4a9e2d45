//! Validated configurations ("high" arguments): every check that can be made before work
//! is made here, naming the option, the value and what to do.

use super::args::{BenchArgs, EvalArgs, GenerateArgs, MethodArg, RunArgs, SamplingArgs, TrainArgs};
use super::exit::{BadInput, spelled};
use anyhow::Result;
use preselect::bench::BenchOptions;
use preselect::error::OptionError;
use preselect::experiment::{DEFAULT_CLEARANCE_WEIGHT, RunOptions};
use preselect::nn::{Method, TrainRequest};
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

/// An option the library refused, as the command line's bad input.
fn refused(e: OptionError) -> anyhow::Error {
    BadInput(spelled(&e)).into()
}

/// `--threads`, checked by the library (at most `THREADS_PER_CORE` per core).
pub fn threads(t: usize) -> Result<usize> {
    preselect::sampling::check_threads(t).map_err(|e| refused((&e).into()))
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

/// The methods as given (the library refuses an empty list and a method named twice).
fn methods(list: &[MethodArg]) -> Vec<Method> {
    list.iter().map(|&m| Method::from(m)).collect()
}

pub fn run(a: &RunArgs) -> Result<Run> {
    let clearance_weight = a.clearance_weight.unwrap_or(if a.position_weight > 0.0 {
        DEFAULT_CLEARANCE_WEIGHT
    } else {
        0.0
    });
    let options = RunOptions {
        methods: methods(&a.methods),
        runs: a.runs,
        hidden: a.hidden,
        epochs: a.training.epochs,
        train_seed: a.train_seed,
        position_weight: a.position_weight,
        position_epochs: a.training.position_epochs,
        clearance_weight,
        clearance_margin: a.training.clearance_margin,
        area: AreaOptions {
            targets: a.area_targets,
            ..AreaOptions::default()
        },
    };
    // What needs no scenario first: a bad count is named before a scenario is read.
    options.check_alone().map_err(refused)?;
    let sampling = sampling(&a.sampling)?;
    options.check(&sampling.scenario).map_err(refused)?;
    Ok(Run {
        out: out_dir(&a.out, &sampling.scenario),
        options,
        sampling,
    })
}

/// `train`'s options that need no file, checked by the library; the scenario, if given.
pub fn train(a: &TrainArgs) -> Result<Option<Scenario>> {
    let request = TrainRequest {
        method: Method::from(a.method),
        hidden: a.hidden,
        runs: a.runs,
        epochs: a.training.epochs,
        position_epochs: a.training.position_epochs,
        validation: a.validation,
        position_weight: a.position_weight,
        clearance_weight: a.clearance_weight,
        clearance_margin: a.training.clearance_margin,
        finetune: a.finetune.is_some(),
    };
    let scenario = a.scenario.as_deref().map(Scenario::resolve).transpose()?;
    request.check(scenario.as_ref()).map_err(refused)?;
    Ok(scenario)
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
    pub scenario: preselect::scenario::AnyScenario,
    pub options: BenchOptions,
    pub quiet: bool,
}

pub fn bench(a: &BenchArgs) -> Result<Bench> {
    let options = BenchOptions {
        backend: a.backend.into(),
        threads: a.threads,
        seconds: a.seconds,
        repeats: a.repeats,
        generate: !a.no_generate,
    };
    options.check().map_err(refused)?;
    Ok(Bench {
        scenario: preselect::scenario::AnyScenario::resolve(&a.scenario)?,
        options: BenchOptions {
            threads: threads(a.threads)?,
            ..options
        },
        quiet: a.quiet,
    })
}
