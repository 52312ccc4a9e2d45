//! `run`'s options checked against the scenario before any work, in the library, so that
//! the CLI and the Python package refuse the same values with the same rule.

use super::RunOptions;
use crate::error::{Opt, OptionError};
use crate::nn::{Mlp, clearance, position};
use crate::scenario::Scenario;

impl RunOptions {
    /// Every check that needs no work: counts, weights, the margin against the arm, each
    /// method once, a network no larger than the rows the scenario can give, the area draw.
    pub fn check(&self, s: &Scenario) -> Result<(), OptionError> {
        self.check_alone()?;
        clearance::check_margin(self.clearance_margin, s.mean_link())?;
        self.check_size(s)
    }

    /// The checks that need no scenario (a front end makes them before reading one).
    pub fn check_alone(&self) -> Result<(), OptionError> {
        OptionError::at_least_one(Opt::Runs, self.runs)?;
        OptionError::at_least_one(Opt::Hidden, self.hidden)?;
        OptionError::at_least_one(Opt::Epochs, self.epochs)?;
        OptionError::at_least_one(Opt::PositionEpochs, self.position_epochs)?;
        position::check_weight(self.position_weight)?;
        clearance::check_options(
            self.clearance_weight,
            self.clearance_margin,
            self.position_weight,
        )?;
        check_methods(&self.methods)?;
        self.area.check()
    }

    /// A network with more parameters than rows cannot be fitted: refused before sampling.
    fn check_size(&self, s: &Scenario) -> Result<(), OptionError> {
        let params = Mlp::param_count(self.hidden, s.n_links());
        let rows = s.max_rows();
        if rows < params {
            return Err(OptionError::new(
                Opt::Hidden,
                self.hidden,
                format!(
                    "a 2-{}-{} network has {params} parameters, more than the {rows} rows `{}` can give at most ({} active tiles x keep {}); use fewer hidden neurons",
                    self.hidden,
                    s.n_links(),
                    s.name,
                    rows / s.smoothing.keep,
                    s.smoothing.keep
                ),
            ));
        }
        Ok(())
    }
}

/// At least one method, each once.
pub fn check_methods(methods: &[crate::nn::Method]) -> Result<(), OptionError> {
    let listed = || {
        methods
            .iter()
            .map(|m| m.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    if methods.is_empty() {
        return Err(OptionError::new(
            Opt::Methods,
            "",
            "must name at least one method",
        ));
    }
    for (i, m) in methods.iter().enumerate() {
        if methods[..i].contains(m) {
            return Err(OptionError::new(
                Opt::Methods,
                listed(),
                format!("names {m} twice; give each method once"),
            ));
        }
    }
    Ok(())
}
