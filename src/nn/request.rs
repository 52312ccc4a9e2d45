//! `train`'s options as a user gives them, checked before any file is read, in the library,
//! so that the CLI and the Python package refuse the same values with the same rule.

use super::{Method, clearance, position};
use crate::error::{Num, Opt, OptionError};
use crate::scenario::Scenario;

/// What a front end was asked to train: `None` for a weight left at its default.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainRequest {
    pub method: Method,
    pub hidden: usize,
    pub runs: usize,
    pub epochs: usize,
    pub position_epochs: usize,
    pub validation: bool,
    pub position_weight: Option<f64>,
    pub clearance_weight: Option<f64>,
    pub clearance_margin: Option<f64>,
    /// Fine-tuning an existing network (its clearance weight is checked by the training).
    pub finetune: bool,
}

impl TrainRequest {
    /// Counts at least 1, validation only where it applies, weights in range, the terms'
    /// scenario where a weight needs one, and the margin against its arm.
    pub fn check(&self, scenario: Option<&Scenario>) -> Result<(), OptionError> {
        OptionError::at_least_one(Opt::Hidden, self.hidden)?;
        OptionError::at_least_one(Opt::Runs, self.runs)?;
        OptionError::at_least_one(Opt::Epochs, self.epochs)?;
        OptionError::at_least_one(Opt::PositionEpochs, self.position_epochs)?;
        super::check_validation(self.method, self.validation)?;
        if let Some(w) = self.position_weight {
            position::check_weight(w)?;
            needs_scenario(Opt::PositionWeight, w, scenario, "the arm's link lengths")?;
        }
        // A margin given is checked even where no weight uses it (and when fine-tuning).
        clearance::check_options(0.0, self.clearance_margin, 0.0)?;
        if let Some(w) = self.clearance_weight {
            needs_scenario(
                Opt::ClearanceWeight,
                w,
                scenario,
                "the scenario's obstacles and links",
            )?;
            if !self.finetune {
                let position = self.position_weight.unwrap_or(0.0);
                clearance::check_options(w, self.clearance_margin, position)?;
            }
        }
        if let Some(s) = scenario {
            clearance::check_margin(self.clearance_margin, s.mean_link())?;
        }
        Ok(())
    }
}

/// A weight > 0 of a term that needs what only the scenario holds.
fn needs_scenario(
    option: Opt,
    w: f64,
    scenario: Option<&Scenario>,
    what: &str,
) -> Result<(), OptionError> {
    if w > 0.0 && scenario.is_none() {
        return Err(OptionError::new(
            option,
            Num(w),
            format!(
                "needs {what}, which the dataset does not hold: give the scenario the dataset was generated for"
            ),
        ));
    }
    Ok(())
}
