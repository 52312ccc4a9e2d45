//! Several independent trainings of one method: what `preselect train` and `preselect run`
//! both do, written once.

use super::json::TrainingInfo;
use super::{
    Dataset, EpochRecord, History, Method, Mlp, NnError, PositionTerm, TrainOptions, TrainReport,
    new_network, train_until,
};
use crate::progress::Progress;

/// `runs` networks of one method; run r starts from Nguyen-Widrow weights of seed + r - 1.
#[derive(Clone, Debug, PartialEq)]
pub struct RunPlan {
    pub method: Method,
    pub runs: usize,
    pub hidden: usize,
    pub seed: u64,
    pub epochs: usize,
    pub validation: bool,
    pub position: Option<PositionTerm>,
}

impl RunPlan {
    pub fn options(&self, seed: u64) -> TrainOptions {
        TrainOptions {
            method: self.method,
            epochs: self.epochs,
            validation: self.validation,
            seed,
            position: self.position.clone(),
        }
    }

    /// Epochs a run takes at most: the angles, then the end-point stage.
    fn max_epochs(&self) -> usize {
        self.epochs
            + self
                .position
                .as_ref()
                .filter(|p| p.weight > 0.0)
                .map_or(0, |p| p.epochs)
    }
}

/// One trained network and how it went.
pub struct TrainedRun {
    pub method: Method,
    pub run: usize,
    pub seed: u64,
    pub net: Mlp,
    pub report: TrainReport,
}

impl TrainedRun {
    pub fn info(&self) -> TrainingInfo {
        TrainingInfo::from_report(self.method, self.run, self.seed, &self.report)
    }

    /// `net-<method>-<run>.json`
    pub fn file_name(&self) -> String {
        format!("net-{}-{}.json", self.method, self.run)
    }
}

/// Trains the plan's runs in order, recording every epoch in `history` and on `progress`;
/// `done` sees each run as it finishes.
pub fn train_runs(
    data: &Dataset,
    plan: &RunPlan,
    history: &mut History,
    progress: &dyn Progress,
    done: &mut dyn FnMut(&TrainedRun),
) -> Result<Vec<TrainedRun>, NnError> {
    data.check_capacity(plan.hidden)?;
    let mut out = Vec::with_capacity(plan.runs);
    for run in 1..=plan.runs {
        let seed = plan.seed.wrapping_add(run as u64 - 1);
        let mut net = new_network(data, plan.hidden, seed)?;
        let label = format!("{} run {run}/{}", plan.method, plan.runs);
        progress.start(&label, "epochs", plan.max_epochs() as u64);
        let on_epoch = &mut |r: &EpochRecord| {
            history.push(plan.method, run, r);
            progress.advance(r.epoch as u64, &epoch_message(r));
        };
        let report = train_until(&mut net, data, &plan.options(seed), on_epoch, &|| {
            progress.cancelled()
        })?;
        progress.finish();
        let trained = TrainedRun {
            method: plan.method,
            run,
            seed,
            net,
            report,
        };
        done(&trained);
        out.push(trained);
    }
    Ok(out)
}

/// One line on a finished training: epochs, fit, gamma, end-point error, stop, time.
pub fn summary_line(label: &str, report: &TrainReport, params: usize) -> String {
    let mut line = format!(
        "{label}: {} epochs, mse {:.4e} rad²",
        report.epochs, report.performance
    );
    if let Some(g) = report.gamma {
        line += &format!(", gamma {g:.1} of {params}");
    }
    if let Some(e) = report.end_point_rms {
        line += &format!(", end point rms {e:.3} (w {})", report.position_weight);
    }
    if let (Some(v), Some(t)) = (report.validation_performance, report.test_performance) {
        line += &format!(", validation {v:.4e}, test {t:.4e}");
    }
    line + &format!(", {} ({:.2} s)", report.stop, report.seconds)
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
