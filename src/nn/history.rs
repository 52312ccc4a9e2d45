//! `training.csv`: the per-epoch record of one or more trainings.

use super::{EpochRecord, Method};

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

    /// The CSV text so far.
    pub fn bytes(&mut self) -> &[u8] {
        self.writer.flush().expect("writing to memory");
        self.writer.get_ref()
    }
}
