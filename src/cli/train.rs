//! `preselect train` (and fine-tuning) and `preselect eval`: checked before any work, then
//! the library's trainings; files appear together in `--out` when all is done.

use super::args::{EvalArgs, TrainArgs};
use super::commands::{replaced_output, writable};
use super::config;
use super::exit::{BadInput, Exit, bad};
use super::interrupt::write_file;
use super::progress::Bars;
use anyhow::{Context, Result};
use preselect::eval;
use preselect::experiment::finetune::{self, FinetunePlan};
use preselect::nn::runs::{RunPlan, summary_line, train_runs};
use preselect::nn::{self, Dataset, History, Method, NnError, PositionTerm, json};
use preselect::progress::Progress;
use preselect::scenario::Scenario;
use std::io::Write;
use std::path::Path;

pub fn train(a: &TrainArgs) -> Result<Exit> {
    let scenario = config::train(a)?;
    // A run folder's report, best networks and page describe the networks `run` trained
    // there: new ones beside them would contradict it.
    if preselect::io::manifest_lists(&a.out, "report.md") {
        return bad(format!(
            "--out {} is a folder `run` wrote (its report.md, best-*.json and viewer.html describe its own networks); train into a folder of its own",
            a.out.display()
        ));
    }
    let data = Dataset::read(&a.data)?;
    if let Some(s) = &scenario {
        data.check_area(s.area.x, s.area.y)?;
    }
    let progress = Bars::new(a.quiet);
    match &a.finetune {
        None => runs(a, &data, scenario.as_ref(), &progress),
        Some(net) => {
            let s = scenario.expect("clap requires --scenario with --finetune");
            finetune(a, &data, net, &s, &progress)
        }
    }
}

/// The end-point term of a training: `weight` on the links of `scenario`, if there is one,
/// with the clearance term of `clearance` (weight, margin) on its obstacles.
fn position_term(
    a: &TrainArgs,
    scenario: Option<&Scenario>,
    weight: f64,
    clearance: (f64, Option<f64>),
) -> Option<PositionTerm> {
    scenario.map(|s| PositionTerm::for_scenario(s, weight, a.training.position_epochs, clearance))
}

fn runs(a: &TrainArgs, data: &Dataset, s: Option<&Scenario>, progress: &Bars) -> Result<Exit> {
    data.check_capacity(a.hidden)?;
    let method = Method::from(a.method);
    let plan = RunPlan {
        method,
        runs: a.runs,
        hidden: a.hidden,
        seed: a.seed,
        epochs: a.training.epochs,
        validation: a.validation,
        position: position_term(
            a,
            s,
            a.position_weight.unwrap_or(0.0),
            (
                a.clearance_weight.unwrap_or(0.0),
                a.training.clearance_margin,
            ),
        ),
    };
    plan.options(a.seed).check()?;
    let output = replaced_output(&a.out)?;
    let mut history = History::new();
    let trained = train_runs(data, &plan, &mut history, progress, &mut |r| {
        let label = format!("{} run {}/{}", r.method, r.run, a.runs);
        progress.note(&summary_line(&label, &r.report, r.net.n_params()));
    })?;
    for r in &trained {
        if let Some(v) = r.report.end_point_stage.as_ref().filter(|v| !v.kept) {
            println!(
                "{} run {}: kept the angles-alone network, because {}",
                r.method,
                r.run,
                v.reason
                    .as_deref()
                    .unwrap_or("the end-point stage made it worse")
            );
        }
    }
    for r in &trained {
        let path = output.dir().join(r.file_name());
        json::save(&path, &r.net, r.info())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    nn::write_atomic(&output.dir().join("training.csv"), history.bytes())?;
    // This command's files: its nets beyond --runs would pass for this run's.
    let prefix = format!("net-{method}-");
    output
        .commit_merge(&|name| name.starts_with(&prefix) && name.ends_with(".json"))
        .with_context(|| format!("writing into {}", a.out.display()))?;
    Ok(Exit::Done)
}

fn finetune(
    a: &TrainArgs,
    data: &Dataset,
    net_path: &Path,
    scenario: &Scenario,
    progress: &Bars,
) -> Result<Exit> {
    let method = Method::from(a.method);
    let plan = FinetunePlan {
        method,
        epochs: a.training.epochs,
        validation: a.validation,
        near_path: a.near_path,
        position_weight: a.position_weight,
        position_epochs: a.training.position_epochs,
        clearance_weight: a.clearance_weight,
        clearance_margin: a.training.clearance_margin,
    };
    let prepared = finetune::prepare(net_path, data, scenario, &plan)?;
    let output = replaced_output(&a.out)?;
    let label = format!(
        "finetune {method} ({} rows near the path)",
        prepared.near.rows()
    );
    let mut f = finetune::finetune(prepared, scenario, net_path, a.near_path, &label, progress)?;
    progress.note(&summary_line(&label, &f.report, f.net.n_params()));
    progress.note(&format!(
        "path of `{}`: max rel error {:.2} % -> {:.2} %, mean {:.2} % -> {:.2} %",
        scenario.name,
        f.before.max_rel_pct,
        f.after.max_rel_pct,
        f.before.mean_rel_pct,
        f.after.mean_rel_pct
    ));
    let stem = net_path
        .file_stem()
        .map_or("net".into(), |s| s.to_string_lossy().into_owned());
    let path = output.dir().join(format!("{stem}-finetune.json"));
    json::save(&path, &f.net, f.info).with_context(|| format!("writing {}", path.display()))?;
    nn::write_atomic(
        &output.dir().join("training-finetune.csv"),
        f.history.bytes(),
    )?;
    output
        .commit_merge(&|_| false)
        .with_context(|| format!("writing into {}", a.out.display()))?;
    Ok(Exit::Done)
}

/// What `eval --out DIR` writes there.
const EVAL_FILE: &str = "eval.csv";

pub fn eval(a: &EvalArgs) -> Result<Exit> {
    let c = config::eval(a)?;
    let (net, info) = json::load(&a.net)?;
    if net.outputs() != c.scenario.n_links() {
        return Err(NnError::OutputsMismatch {
            net: net.outputs(),
            links: c.scenario.n_links(),
            scenario: c.scenario.name.clone(),
        }
        .into());
    }
    if let Some(dir) = &a.out {
        writable(dir)?;
        preselect::io::check_file_out(&dir.join(EVAL_FILE), Some(dir))
            .map_err(|e| BadInput(format!("--out {e}")))?;
    }
    let rows = eval::path_errors(&net, &c.scenario)?;
    if let Some(dir) = &a.out {
        let path = dir.join(EVAL_FILE);
        write_file(&path, &eval::csv_bytes(&rows))
            .with_context(|| format!("cannot write {}", path.display()))?;
        // A run folder stays one preselect may replace, with this file listed.
        preselect::io::record_in_manifest(dir, &[EVAL_FILE])
            .with_context(|| format!("cannot write {}", dir.display()))?;
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "network {} (2-{}-{}, {} run {}, {} epochs, mse {:.4e}) on the path of `{}`",
        a.net.display(),
        net.hidden(),
        net.outputs(),
        info.method,
        info.run,
        info.epochs,
        info.final_performance,
        c.scenario.name
    )
    .and_then(|_| eval::write_table(&mut out, &rows))
    .and_then(|_| out.flush())?;
    Ok(Exit::Done)
}
