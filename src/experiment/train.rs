//! The training stage of `run`: every method's runs on the dataset just written, each
//! network saved and evaluated on the path, the best of each method by training objective.

use super::{RunError, RunOptions, io_error};
use crate::eval::{self, PathError, Summary};
use crate::nn::runs::{RunPlan, train_runs};
use crate::nn::{self, Dataset, History, Method, Mlp, PositionTerm, TrainReport, json};
use crate::progress::{Progress, Stage};
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};

pub struct TrainedNet {
    pub method: Method,
    pub run: usize,
    pub net: Mlp,
    pub report: TrainReport,
    pub path: Vec<PathError>,
    pub summary: Summary,
    pub file: PathBuf,
}

pub(super) struct Trained {
    pub nets: Vec<TrainedNet>,
    pub best: Vec<(Method, usize)>,
    pub files: Vec<PathBuf>,
}

pub(super) fn train(
    s: &Scenario,
    o: &RunOptions,
    dir: &Path,
    progress: &dyn Progress,
) -> Result<Trained, RunError> {
    progress.stage(
        Stage::Training,
        &format!(
            "training {} x {} networks 2-{}-{}",
            o.methods.len(),
            o.runs,
            o.hidden,
            s.n_links()
        ),
    );
    let data = Dataset::read(&dir.join("dataset.csv")).map_err(nn::NnError::from)?;
    let mut history = History::new();
    let (mut nets, mut files) = (Vec::new(), Vec::new());
    for &method in &o.methods {
        let plan = plan(s, o, method);
        for r in train_runs(&data, &plan, &mut history, progress, &mut |_| {})? {
            let file = dir.join(r.file_name());
            json::save(&file, &r.net, r.info()).map_err(io_error(&file))?;
            let path = eval::path_errors(&r.net, s)?;
            let summary = eval::summarize(&path);
            progress.note(&format!(
                "      {method} run {}: {} epochs, mse {:.3e}, end point rms {:.3}, max path error {:.2} % ({:.1} s)",
                r.run,
                r.report.epochs,
                r.report.performance,
                r.report.end_point_rms.unwrap_or(f64::NAN),
                summary.max_rel_pct,
                r.report.seconds
            ));
            files.push(file.clone());
            nets.push(TrainedNet {
                method,
                run: r.run,
                net: r.net,
                report: r.report,
                path,
                summary,
                file,
            });
        }
    }
    let path = dir.join("training.csv");
    nn::write_atomic(&path, history.bytes()).map_err(io_error(&path))?;
    files.push(path);
    let best = best_of_each(o, &nets);
    for &(method, i) in &best {
        let file = dir.join(format!("best-{method}.json"));
        std::fs::copy(&nets[i].file, &file).map_err(io_error(&file))?;
        files.push(file);
    }
    Ok(Trained { nets, best, files })
}

fn plan(s: &Scenario, o: &RunOptions, method: Method) -> RunPlan {
    RunPlan {
        method,
        runs: o.runs,
        hidden: o.hidden,
        seed: o.train_seed,
        epochs: o.epochs,
        validation: false,
        position: Some(PositionTerm::for_scenario(
            s,
            o.position_weight,
            o.position_epochs,
            (o.clearance_weight, o.clearance_margin),
        )),
    }
}

/// The best run of each method by training objective, never by path error.
fn best_of_each(o: &RunOptions, nets: &[TrainedNet]) -> Vec<(Method, usize)> {
    o.methods
        .iter()
        .map(|&method| {
            let i = (0..nets.len())
                .filter(|&i| nets[i].method == method)
                .min_by(|&a, &b| {
                    nets[a]
                        .report
                        .objective
                        .total_cmp(&nets[b].report.objective)
                })
                .expect("at least one run per method");
            (method, i)
        })
        .collect()
}
