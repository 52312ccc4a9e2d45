//! `run`'s area section: the chosen network as a solver ([`crate::solve`]) over seeded
//! random targets in the covered tiles, beside the numerical baseline, and continuity along
//! random segments; rendered for report.md and added to summary.json.

use super::{RunError, TrainedNet, io_error};
use crate::nn::Dataset;
use crate::progress::Progress;
use crate::scenario::Scenario;
use crate::solve::area::{AreaOptions, AreaReport, measure};
use crate::solve::{SolveError, SolveOptions, Solver};
use std::fmt::Write;
use std::path::Path;

pub struct Area {
    /// The network's file in the run folder (what `solve --run` uses).
    pub network: String,
    pub report: AreaReport,
}

/// Measures the chosen network over the area, with the rows just written as seeds, and
/// adds the numbers to summary.json.
pub(super) fn area(
    s: &Scenario,
    chosen: &TrainedNet,
    dir: &Path,
    o: &AreaOptions,
    progress: &dyn Progress,
) -> Result<Option<Area>, RunError> {
    if o.targets == 0 {
        return Ok(None);
    }
    progress.note(&format!(
        "      solving {} random targets over the covered area",
        o.targets
    ));
    let rows = Dataset::read(&dir.join("dataset.csv")).map_err(crate::nn::NnError::from)?;
    let solver = Solver::new(
        chosen.net.clone(),
        s.clone(),
        Some(&rows),
        SolveOptions::default(),
    )
    .map_err(|e| match e {
        SolveError::Nn(e) => RunError::Nn(e),
        other => RunError::Nn(crate::nn::NnError::Options(other.to_string())),
    })?;
    let network = chosen
        .file
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let a = Area {
        network,
        report: measure(&solver, o),
    };
    add_to_summary(dir, &a)?;
    Ok(Some(a))
}

/// summary.json gains `area` (written whole again, atomically).
fn add_to_summary(dir: &Path, a: &Area) -> Result<(), RunError> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(io_error(&path))?;
    let mut summary: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| io_error(&path)(std::io::Error::other(e)))?;
    let mut value = serde_json::to_value(&a.report).expect("an area report serialises");
    value["network_file"] = serde_json::Value::from(a.network.clone());
    summary["area"] = value;
    let bytes = serde_json::to_string_pretty(&summary).expect("JSON serialises");
    crate::io::write_atomic(&path, bytes.as_bytes()).map_err(io_error(&path))
}

/// The report's section.
pub(super) fn markdown(a: &Area) -> String {
    let r = &a.report;
    let mut m = String::new();
    let _ = writeln!(m, "## The network as a solver, over the covered area\n");
    let _ = writeln!(
        m,
        "{} seeded random targets (seed {}), uniform in the tiles holding rows; `{}` (the network `preselect solve --run` uses), {} threads. Success: an end point within 1e-9 of the target and no rule broken (limits, F1, F3, F4); for the network alone, no rule broken.\n",
        r.targets, r.seed, a.network, r.threads
    );
    let _ = writeln!(
        m,
        "| solver | success | time per target | targets/s |\n|---|---|---|---|"
    );
    for (name, c) in [
        ("network alone (breaks no rule)", &r.network),
        (
            "solver (network, feasible readjustment, rows, restarts)",
            &r.solver,
        ),
        ("cold: damped least squares from the zero pose", &r.cold),
        ("cold + up to 20 random restarts", &r.restarts),
    ] {
        let _ = writeln!(
            m,
            "| {name} | {:.2} % ({}) | {:.1} µs | {:.0} |",
            c.success_pct, c.success, c.microseconds_per_target, c.targets_per_second
        );
    }
    let list = |map: &std::collections::BTreeMap<String, usize>| {
        map.iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        m,
        "\nThe solver's answers: {}. The step that succeeded: {}.\n",
        list(&r.statuses),
        list(&r.methods)
    );
    let c = &r.continuity;
    let _ = writeln!(
        m,
        "Continuity on {} random straight segments of {} units in the covered area, points every {} units: the network alone turns a joint by at most {:.2} deg between points; the solver's walk (each point warm-started from the previous exact pose) by at most {:.2} deg, {:.2} deg outside its {} reported seam(s); {} point(s) not exact.\n",
        c.segments,
        c.segment_length,
        c.step,
        c.network_max_step_deg,
        c.solver_max_step_deg,
        c.solver_max_step_within_families_deg,
        c.solver_seams,
        c.solver_failures
    );
    m
}
