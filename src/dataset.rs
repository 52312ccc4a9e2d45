//! Writing the generation's results: `dataset.csv`, `pools.csv`, `seams.csv`, `summary.json`, each to a
//! temporary name and renamed, so an interrupted run never leaves a half-written file.

use crate::generate::Generated;
use crate::generate::summary::GenerationSummary;
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};

use crate::io::write_atomic;

/// The header line of `dataset.csv` (the schema is [`crate::io::dataset_columns`]).
fn dataset_header(n: usize) -> String {
    crate::io::dataset_columns(n).join(",") + "\n"
}

/// Rows per tile best first, tiles row-major; f32 printed shortest-exact.
pub fn dataset_csv(g: &Generated, n: usize) -> String {
    let mut out = dataset_header(n);
    for r in &g.rows {
        let (c, row) = g.grid.col_row(r.tile);
        out.push_str(&format!(
            "{c},{row},{},{}",
            r.sample.end[0], r.sample.end[1]
        ));
        for b in &r.sample.beta[..n] {
            out.push_str(&format!(",{b}"));
        }
        out.push_str(&format!(",{}\n", r.sample.fitness));
    }
    out
}

const POOLS_HEADER: &str = "tile_col,tile_row,active,landed,pooled,after_smoothing,kept,feasible,refined,shortfall,\
     state,component,ref_col,ref_row,repaired,repair_samples\n";

pub fn pools_csv(g: &Generated) -> String {
    let mut out = String::from(POOLS_HEADER);
    let opt = |v: Option<usize>| v.map_or(String::new(), |v| v.to_string());
    for t in &g.tiles {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            t.col,
            t.row,
            t.active as u8,
            t.landed,
            t.pooled,
            t.after_smoothing,
            t.kept,
            t.feasible,
            t.refined,
            t.shortfall.map_or("", |s| s.as_str()),
            t.state.as_str(),
            opt(t.component.map(|c| c as usize)),
            opt(t.reference.map(|r| r.0)),
            opt(t.reference.map(|r| r.1)),
            t.repaired,
            t.repair_samples,
        ));
    }
    out
}

const SEAMS_HEADER: &str =
    "tile_col_a,tile_row_a,tile_col_b,tile_row_b,component_a,component_b,joint,difference_rad\n";

/// One line per seam: the two tiles, their components, the joint (1-based) whose best-row
/// angles differ most and by how much.
fn seams_csv(g: &Generated) -> String {
    let mut out = String::from(SEAMS_HEADER);
    let comp = |t: usize| g.smoothed.component[t].map_or(String::new(), |c| c.to_string());
    for s in &g.seams {
        let ((ca, ra), (cb, rb)) = (g.grid.col_row(s.a), g.grid.col_row(s.b));
        out.push_str(&format!(
            "{ca},{ra},{cb},{rb},{},{},{},{:.6}\n",
            comp(s.a),
            comp(s.b),
            s.joint + 1,
            s.difference
        ));
    }
    out
}

fn summary_json(g: &Generated, s: &Scenario, write_seconds: f64) -> serde_json::Value {
    let mut stages = serde_json::to_value(&g.stages).expect("plain numbers");
    stages["writing"] = write_seconds.into();
    let mut scenario = serde_json::to_value(s).expect("a scenario serialises");
    scenario["fitness"] = serde_json::to_value(s.fitness()).expect("plain numbers");
    let mut out = GenerationSummary::of(g, s).json_fields();
    let n_links = s.n_links();
    let rest = serde_json::json!({
        "budget_spent": g.budget_spent,
        "path_crosses_seam": g.path_crosses_seam(),
        "path_crossings": crossings(g),
        "start": {
            "tile_col": g.grid.col_row(g.start).0,
            "tile_row": g.grid.col_row(g.start).1,
            "auto": g.start_choice,
            "seeded_from_chain": g.start_seeded,
            "chain": g.chain.as_ref().map(|c| serde_json::json!({
                "tiles": c.links.iter().map(|l| {
                    let (col, row) = g.grid.col_row(l.tile);
                    let pose = l.sample.map(|c| c.beta[..n_links].to_vec());
                    serde_json::json!({"tile_col": col, "tile_row": row, "segment": l.segment + 1, "piece": l.piece, "pose": pose})
                }).collect::<Vec<_>>(),
                "breaks": c.breaks.iter().map(|b| {
                    let (col, row) = g.grid.col_row(b.tile);
                    serde_json::json!({"tile_col": col, "tile_row": row, "segment": b.segment + 1, "candidates": b.candidates, "repair_samples": b.drawn, "repair_feasible": b.found})
                }).collect::<Vec<_>>(),
                "repair_samples": c.drawn,
            })),
            "question": g.start_question,
        },
        "stage_seconds": stages,
        "cpu_kernel": g.cpu_kernel,
        "adapter": g.adapter,
        "scenario": scenario,
    });
    if let serde_json::Value::Object(m) = rest {
        out.extend(m);
    }
    serde_json::Value::Object(out)
}

/// The path's crossings with the tiles named by (col, row).
fn crossings(g: &Generated) -> Vec<serde_json::Value> {
    use crate::path::Crossing;
    let at = |t: usize| {
        let (c, r) = g.grid.col_row(t);
        serde_json::json!({"tile_col": c, "tile_row": r})
    };
    g.crossings
        .iter()
        .map(|c| match *c {
            Crossing::Seam { segment, a, b } => {
                serde_json::json!({"kind": "seam", "segment": segment, "from": at(a), "to": at(b)})
            }
            Crossing::Unfilled { segment, tile } => {
                serde_json::json!({"kind": "unfilled", "segment": segment, "tile": at(tile)})
            }
            Crossing::Obstructed { segment, a, b } => {
                serde_json::json!({"kind": "obstructed", "segment": segment, "from": at(a), "to": at(b)})
            }
        })
        .collect()
}

/// Writes the four files into `dir` (created if missing); returns their paths.
pub fn write_all(dir: &Path, g: &Generated, s: &Scenario) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let t = std::time::Instant::now();
    let n = s.n_links();
    let files = [
        (dir.join("dataset.csv"), dataset_csv(g, n)),
        (dir.join("pools.csv"), pools_csv(g)),
        (dir.join("seams.csv"), seams_csv(g)),
    ];
    for (p, text) in &files {
        write_atomic(p, text.as_bytes())?;
    }
    let summary = summary_json(g, s, t.elapsed().as_secs_f64());
    let sp = dir.join("summary.json");
    write_atomic(
        &sp,
        serde_json::to_string_pretty(&summary)
            .expect("json")
            .as_bytes(),
    )?;
    let mut paths: Vec<PathBuf> = files.into_iter().map(|(p, _)| p).collect();
    paths.push(sp);
    Ok(paths)
}

/// Why the scenario of a `summary.json` could not be had.
#[derive(Clone, Debug, PartialEq)]
pub enum SummaryError {
    /// The file could not be read.
    Read(String),
    /// It was read, but holds no valid scenario.
    Format(String),
}

impl std::fmt::Display for SummaryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SummaryError::Read(r) | SummaryError::Format(r) => f.write_str(r),
        }
    }
}

/// The resolved scenario a run recorded in its `summary.json`, validated (the viewer's and
/// the solver's one reader).
pub fn read_summary_scenario(path: &Path) -> Result<Scenario, SummaryError> {
    let text = std::fs::read_to_string(path).map_err(|e| SummaryError::Read(e.to_string()))?;
    let format = SummaryError::Format;
    let summary: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format(format!("not JSON: {e}")))?;
    let value = summary
        .get("scenario")
        .ok_or_else(|| format("no \"scenario\" field".into()))?;
    let s: Scenario = serde_json::from_value(value.clone())
        .map_err(|e| format(format!("the \"scenario\" field is not a scenario: {e}")))?;
    s.validate()
        .map_err(|e| format(format!("the \"scenario\" field: {e}")))?;
    Ok(s)
}
