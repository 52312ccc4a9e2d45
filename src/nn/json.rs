//! The network file: `{"inputs":2,"hidden":H,"outputs":n,"w1":[[..]..],"b1":[..],
//! "w2":[[..]..],"b2":[..],"input_scaling":{"min":[..],"max":[..]},"output_scaling":{..},
//! "training":{..}}`, self-contained so another program can evaluate it with
//! scaled = 2 (x - min) / (max - min) - 1, hidden = tanh(w1 scaled + b1),
//! output = unscale(w2 hidden + b2). serde_json's `float_roundtrip` keeps every weight
//! bit-exact through a save and load.

use super::{Mlp, NnError, Scaling};
use crate::error::Num;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NetworkFile {
    pub inputs: usize,
    pub hidden: usize,
    pub outputs: usize,
    /// H rows of 2.
    pub w1: Vec<Vec<f64>>,
    pub b1: Vec<f64>,
    /// n rows of H.
    pub w2: Vec<Vec<f64>>,
    pub b2: Vec<f64>,
    pub input_scaling: ScalingFile,
    pub output_scaling: ScalingFile,
    pub training: TrainingInfo,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScalingFile {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

/// How the network came to be: enough to reproduce it and to judge it.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct TrainingInfo {
    pub method: String,
    pub run: usize,
    /// Seed of the initial weights (and of the division with validation).
    pub seed: u64,
    /// Epochs run.
    pub epochs: usize,
    /// Mean squared error of the angles on the training rows, rad².
    pub final_performance: f64,
    /// E_D / N of the whole objective on the training rows (the angles' mse without an
    /// end-point term): what `run` compares to pick each method's best run. Files from
    /// before it have none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<f64>,
    /// Weight w of the end-point term (0: trained on the angles alone; files from before the
    /// term have none and read as 0).
    #[serde(default)]
    pub position_weight: f64,
    /// Weight and margin (length units) of the clearance term (0 and none: trained without
    /// it; files from before the term read so).
    #[serde(default)]
    pub clearance_weight: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_margin: Option<f64>,
    /// Root mean square end-point miss on the training rows, length units (when the arm's
    /// links were known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_point_rms: Option<f64>,
    /// Effective number of parameters at the end (br).
    pub gamma: Option<f64>,
    pub stop_reason: String,
    pub seconds: f64,
    #[serde(default)]
    pub rows: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation_performance: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test_performance: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_epoch: Option<usize>,
    /// The network file fine-tuning started from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finetuned_from: Option<String>,
    /// K of fine-tuning: rows of tiles within K tiles of the path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_path: Option<usize>,
    /// With an end-point term: whether its stage was kept or the angles-alone network
    /// restored, and why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_point_stage: Option<super::safeguard::StageVerdict>,
}

impl TrainingInfo {
    pub fn from_report(
        method: super::Method,
        run: usize,
        seed: u64,
        r: &super::TrainReport,
    ) -> Self {
        Self {
            method: method.name().into(),
            run,
            seed,
            epochs: r.epochs,
            final_performance: r.performance,
            objective: Some(r.objective),
            position_weight: r.position_weight,
            clearance_weight: r.clearance.map_or(0.0, |c| c.0),
            clearance_margin: r.clearance.map(|c| c.1),
            end_point_rms: r.end_point_rms,
            gamma: r.gamma,
            stop_reason: r.stop.to_string(),
            seconds: r.seconds,
            rows: r.training_rows,
            validation_performance: r.validation_performance,
            test_performance: r.test_performance,
            best_epoch: r.best_epoch,
            finetuned_from: None,
            near_path: None,
            end_point_stage: r.end_point_stage.clone(),
        }
    }
}

impl NetworkFile {
    pub fn new(net: &Mlp, training: TrainingInfo) -> Self {
        let rows = |m: &DMatrix<f64>| {
            (0..m.nrows())
                .map(|r| m.row(r).iter().copied().collect())
                .collect::<Vec<Vec<f64>>>()
        };
        let scaling = |s: &Scaling| ScalingFile {
            min: s.min.clone(),
            max: s.max.clone(),
        };
        Self {
            inputs: 2,
            hidden: net.hidden(),
            outputs: net.outputs(),
            w1: rows(&net.w1),
            b1: net.b1.as_slice().to_vec(),
            w2: rows(&net.w2),
            b2: net.b2.as_slice().to_vec(),
            input_scaling: scaling(&net.input_scaling),
            output_scaling: scaling(&net.output_scaling),
            training,
        }
    }

    /// The network, after checking every shape and range the evaluation relies on.
    fn to_mlp(&self) -> Result<Mlp, String> {
        let (h, n) = (self.hidden, self.outputs);
        if self.inputs != 2 {
            return Err(format!(
                "inputs is {}, only 2 (x, y) is supported",
                self.inputs
            ));
        }
        if h == 0 || n == 0 {
            return Err(format!("hidden ({h}) and outputs ({n}) must be at least 1"));
        }
        let matrix = |name: &str, m: &[Vec<f64>], rows: usize, cols: usize| {
            if m.len() != rows || m.iter().any(|r| r.len() != cols) {
                return Err(format!("{name} must have {rows} rows of {cols} numbers"));
            }
            Ok(DMatrix::from_fn(rows, cols, |r, c| m[r][c]))
        };
        let vector = |name: &str, v: &[f64], len: usize| {
            if v.len() != len {
                return Err(format!("{name} must have {len} numbers, has {}", v.len()));
            }
            Ok(DVector::from_column_slice(v))
        };
        let scaling = |name: &str, s: &ScalingFile, len: usize| {
            if s.min.len() != len || s.max.len() != len {
                return Err(format!("{name}.min and .max must have {len} numbers each"));
            }
            if let Some(c) = (0..len).find(|&c| s.min[c] >= s.max[c]) {
                return Err(format!(
                    "{name}: column {c} has min {} >= max {}",
                    Num(s.min[c]),
                    Num(s.max[c])
                ));
            }
            // Beyond this an unscaled output overflows or loses every digit.
            const SANE: f64 = 1e6;
            if let Some(c) = (0..len).find(|&c| !(s.min[c].abs() <= SANE && s.max[c].abs() <= SANE))
            {
                return Err(format!(
                    "{name}: column {c} has range [{}, {}]; min and max must be finite and at most {SANE:e} in magnitude",
                    Num(s.min[c]),
                    Num(s.max[c])
                ));
            }
            Ok(Scaling {
                min: s.min.clone(),
                max: s.max.clone(),
            })
        };
        Ok(Mlp {
            w1: matrix("w1", &self.w1, h, 2)?,
            b1: vector("b1", &self.b1, h)?,
            w2: matrix("w2", &self.w2, n, h)?,
            b2: vector("b2", &self.b2, n)?,
            input_scaling: scaling("input_scaling", &self.input_scaling, 2)?,
            output_scaling: scaling("output_scaling", &self.output_scaling, n)?,
        })
    }
}

/// Writes the network file atomically.
/// Writes a network file; a non-finite weight or scaling is refused (JSON would write it as
/// `null`, which no reader accepts).
pub fn save(path: &Path, net: &Mlp, training: TrainingInfo) -> std::io::Result<()> {
    let finite = net.params().iter().all(|w| w.is_finite())
        && [&net.input_scaling, &net.output_scaling]
            .iter()
            .all(|s| s.min.iter().chain(&s.max).all(|v| v.is_finite()));
    if !finite {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "the network has a non-finite weight or scaling",
        ));
    }
    let text = serde_json::to_string_pretty(&NetworkFile::new(net, training))
        .expect("finite weights always serialise");
    super::write_atomic(path, text.as_bytes())
}

pub fn load(path: &Path) -> Result<(Mlp, TrainingInfo), NnError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| NnError::NetRead {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    let parsed: NetworkFile = serde_json::from_str(&text).map_err(|e| NnError::NetFormat {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    let net = parsed
        .to_mlp()
        .map_err(|reason| NnError::NetFormat { file, reason })?;
    Ok((net, parsed.training))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// JSON has no NaN: serde would write `null`, which no reader takes back.
    #[test]
    fn a_non_finite_weight_is_never_written() {
        let s = |n: usize| Scaling {
            min: vec![-1.0; n],
            max: vec![1.0; n],
        };
        let mut net = Mlp::nguyen_widrow(3, s(2), s(2), 1);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("n.json");
        let info = || {
            serde_json::from_value::<TrainingInfo>(serde_json::json!({
                "method": "br", "run": 1, "seed": 1, "epochs": 1, "final_performance": 0.5,
                "gamma": null, "stop_reason": "goal met", "seconds": 0.0
            }))
            .expect("a minimal record")
        };
        save(&path, &net, info()).unwrap();
        assert!(load(&path).is_ok());
        net.b1[0] = f64::NAN;
        let other = dir.path().join("m.json");
        assert!(save(&other, &net, info()).is_err());
        assert!(!other.exists());
    }
}
