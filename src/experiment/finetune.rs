//! Fine-tuning (paper 5.1): a trained network trained on for a limited number of epochs on
//! the rows of the tiles around a scenario's path, in its own scaling, then judged on the
//! path again. Checked whole ([`prepare`]) before any training, so that the caller can
//! refuse bad input before it takes an output folder.

use crate::error::{Opt, OptionError};
use crate::eval::{self, Summary};
use crate::nn::{Dataset, History, Method, Mlp, NnError, PositionTerm, TrainOptions, TrainReport};
use crate::nn::{TrainingInfo, json, train};
use crate::progress::Progress;
use crate::scenario::{Grid, Scenario};
use std::path::Path;

/// What the caller asks of a fine-tuning; None takes the source network's own value.
#[derive(Clone, Debug, PartialEq)]
pub struct FinetunePlan {
    pub method: Method,
    pub epochs: usize,
    pub validation: bool,
    /// Rows of tiles within this many tiles of the path.
    pub near_path: usize,
    pub position_weight: Option<f64>,
    pub position_epochs: usize,
    pub clearance_weight: Option<f64>,
    pub clearance_margin: Option<f64>,
}

/// A fine-tuning checked and ready: the network, its rows and its options.
pub struct Prepared {
    pub net: Mlp,
    pub source: TrainingInfo,
    /// The rows near the path.
    pub near: Dataset,
    pub opts: TrainOptions,
    /// The network's path errors before.
    pub before: Summary,
}

/// The fine-tuned network and what it became.
pub struct Finetuned {
    pub net: Mlp,
    pub info: TrainingInfo,
    pub report: TrainReport,
    pub before: Summary,
    pub after: Summary,
    pub history: History,
}

/// Loads the network at `net_path` and checks everything: its arm, the rows near the path
/// (at least as many as the network's parameters) and the options.
pub fn prepare(
    net_path: &Path,
    data: &Dataset,
    scenario: &Scenario,
    plan: &FinetunePlan,
) -> Result<Prepared, NnError> {
    let (net, source) = json::load(net_path)?;
    let before = eval::summarize(&eval::path_errors(&net, scenario)?);
    let rows = rows_near_path(data, scenario, plan.near_path)?;
    let near = data.subset(&rows);
    if near.rows() < net.n_params() {
        return Err(OptionError::new(
            Opt::NearPath,
            plan.near_path,
            format!(
                "only {} rows of {} lie within {} tile(s) of the path of `{}`, fewer than the {} parameters of the network; widen the band",
                near.rows(),
                data.file,
                plan.near_path,
                scenario.name,
                net.n_params()
            ),
        )
        .into());
    }
    let opts = TrainOptions {
        method: plan.method,
        epochs: plan.epochs,
        validation: plan.validation,
        seed: source.seed,
        position: Some(PositionTerm::for_scenario(
            scenario,
            plan.position_weight.unwrap_or(source.position_weight),
            plan.position_epochs,
            (
                plan.clearance_weight.unwrap_or(source.clearance_weight),
                plan.clearance_margin.or(source.clearance_margin),
            ),
        )),
    };
    opts.check()?;
    Ok(Prepared {
        net,
        source,
        near,
        opts,
        before,
    })
}

/// Trains the prepared network on its rows; `label` names the progress bar.
pub fn finetune(
    p: Prepared,
    scenario: &Scenario,
    net_path: &Path,
    near_path: usize,
    label: &str,
    progress: &dyn Progress,
) -> Result<Finetuned, NnError> {
    let Prepared {
        mut net,
        source,
        near,
        opts,
        before,
    } = p;
    let mut history = History::new();
    progress.start(label, "epochs", opts.epochs as u64);
    let report = train(&mut net, &near, &opts, &mut |r| {
        history.push(opts.method, source.run, r);
        progress.advance(r.epoch as u64, "");
    })?;
    progress.finish();
    let after = eval::summarize(&eval::path_errors(&net, scenario)?);
    let mut info = TrainingInfo::from_report(opts.method, source.run, source.seed, &report);
    info.finetuned_from = Some(net_path.display().to_string());
    info.near_path = Some(near_path);
    Ok(Finetuned {
        net,
        info,
        report,
        before,
        after,
        history,
    })
}

/// Rows whose tile is within `k` tiles (Chebyshev distance in column and row) of the tile of
/// some path point: the training set of fine-tuning (paper 5.1).
pub fn rows_near_path(
    data: &Dataset,
    scenario: &Scenario,
    k: usize,
) -> Result<Vec<usize>, NnError> {
    let grid = Grid::new(scenario);
    let path_tiles: Vec<(usize, usize)> = scenario
        .path
        .iter()
        .filter_map(|p| grid.tile_of(p[0], p[1]))
        .map(|i| grid.col_row(i))
        .collect();
    if path_tiles.is_empty() {
        return Err(NnError::PathOutsideGrid {
            scenario: scenario.name.clone(),
        });
    }
    Ok((0..data.rows())
        .filter(|&r| {
            let [c, row] = data.tiles[r];
            path_tiles
                .iter()
                .any(|&(pc, pr)| c.abs_diff(pc).max(row.abs_diff(pr)) <= k)
        })
        .collect())
}
