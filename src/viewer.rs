//! `viewer.html`: the paper's two interactive tools (the generator interface of Fig. 10 and
//! the visualiser of Fig. 12) in one self-contained page that any browser opens offline.
//!
//! The page is built from a run folder's FILES only (`summary.json`, `pools.csv`,
//! `seams.csv` if present, `dataset.csv`, `best-*.json`), through the one [`load`] that both
//! `run` and `view` call: so the page follows the files as they gain columns, and a folder
//! written by an older or newer `run` still opens. CSV files are read by column name and
//! unknown columns are carried along for the page's tile panel.
//!
//! The page itself is real HTML, CSS and JavaScript in `src/viewer/`, where it can be read
//! and linted; this module only gathers the data and inlines the three files. The page's
//! script evaluates the networks and the rules of `check.rs` itself (its self-test,
//! `viewer.html#selftest`, is held to the Rust by `tests/viewer.rs`).

use crate::check::{Checker, DENSE_STEP, Rule};
use crate::dataset::SummaryError;
use crate::nn::json::{self, NetworkFile};
use crate::readjust;
use crate::scenario::{Grid, Scenario};
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("viewer/viewer.html");
/// One script in three files, joined into one scope: the model, the drawing, the interaction.
const SCRIPT: &str = concat!(
    include_str!("viewer/viewer-model.js"),
    include_str!("viewer/viewer-draw.js"),
    include_str!("viewer/viewer-ui.js"),
);
const STYLE: &str = include_str!("viewer/viewer.css");
/// The tags of the template that name the three parts, each replaced by its content (the
/// page's Content-Security-Policy then allows nothing but inline code: no request leaves it).
const STYLE_TAG: &str = r#"<link rel="stylesheet" href="viewer.css">"#;
const SCRIPT_TAG: &str = r#"<script src="viewer.js"></script>"#;
const DATA_TAG: &str = r#"<script type="application/json" id="viewer-data">null</script>"#;

/// The networks the page offers, in the order of its selector (each file optional: the
/// methods option of `run` may have left it out).
const NETWORKS: [&str; 3] = ["br", "lm", "scg"];

/// The page's file name in a run folder.
const FILE_NAME: &str = "viewer.html";

/// Everything the page embeds, as JSON.
#[derive(Serialize, Clone, Debug)]
pub struct ViewerData {
    pub scenario: Scenario,
    pub geometry: Geometry,
    pub tiles: Vec<TileView>,
    /// `pools.csv` as read, every column: the tile panel lists them all.
    pub pools: RawTable,
    pub seams: Vec<[[usize; 2]; 2]>,
    pub rows: Vec<DataRow>,
    pub nets: Vec<NetView>,
}

/// What the page would otherwise have to derive from the scenario a second time.
#[derive(Serialize, Clone, Debug)]
pub struct Geometry {
    /// Obstacles as counter-clockwise convex polygons ([`Scenario::polygons`]).
    pub polygons: Vec<Vec<[f64; 2]>>,
    pub limits_rad: Vec<f64>,
    pub x_min: f64,
    pub y_min: f64,
    pub side: f64,
    pub cols: usize,
    pub rows: usize,
    pub dense_step: f64,
    pub trained_range: [f64; 2],
}

#[derive(Serialize, Clone, Debug)]
pub struct TileView {
    pub col: usize,
    pub row: usize,
    pub active: bool,
    /// pools.csv's `state` (`inactive`, `unreachable`, `kept`, `repaired`, `short`); for a
    /// file without it, derived from `active`, `kept` and `shortfall`.
    pub state: String,
    pub component: Option<u32>,
    pub kept: usize,
    pub reference: Option<Reference>,
}

/// The pose smoothing compared a tile's samples with, drawn over its kept rows.
#[derive(Serialize, Clone, Debug)]
pub struct Reference {
    pub beta: Vec<f64>,
    /// Where it came from, shown on the page: the reference tile, or a stand-in.
    pub source: String,
}

#[derive(Serialize, Clone, Debug)]
pub struct RawTable {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// One row of `dataset.csv`, short keys: 1680 of them.
#[derive(Serialize, Clone, Debug)]
pub struct DataRow {
    /// (tile_col, tile_row)
    pub t: [usize; 2],
    /// End point (x, y).
    pub p: [f64; 2],
    /// Angles, radians.
    pub b: Vec<f64>,
    /// Fitness.
    pub f: f64,
}

#[derive(Serialize, Clone, Debug)]
pub struct NetView {
    /// `br`, `lm` or `scg`.
    pub name: String,
    pub file: String,
    pub network: NetworkFile,
    /// The exact readjustment (paper 5.2) of the network's pose at each path point.
    pub readjusted: Vec<ReadjustView>,
}

#[derive(Serialize, Clone, Debug)]
pub struct ReadjustView {
    pub target: [f64; 2],
    pub method: String,
    pub beta: Vec<f64>,
    pub max_change_deg: f64,
    pub error: f64,
    /// [`Rule::key`] of every rule the corrected pose breaks.
    pub violations: Vec<String>,
}

/// A missing run folder is named as such before anything is said of its page.
fn require_folder(dir: &Path) -> Result<(), ViewerError> {
    if dir.is_dir() {
        return Ok(());
    }
    Err(ViewerError::NotARunFolder {
        dir: dir.display().to_string(),
        reason: "no such folder".into(),
    })
}

/// Reads a run folder into what the page embeds.
pub fn load(dir: &Path) -> Result<ViewerData, ViewerError> {
    require_folder(dir)?;
    let summary = dir.join("summary.json");
    if !summary.is_file() {
        return Err(ViewerError::NotARunFolder {
            dir: dir.display().to_string(),
            reason: "no summary.json (`preselect run` or `generate` writes one)".into(),
        });
    }
    let scenario = load_scenario(&summary)?;
    let grid = Grid::new(&scenario);
    let rows = load_rows(&dir.join("dataset.csv"), &scenario, &grid)?;
    let pools = Table::read(&dir.join("pools.csv"))?;
    let tiles = tiles(&pools, &grid, &rows, &scenario)?;
    let seams_file = dir.join("seams.csv");
    let seams = if seams_file.exists() {
        seams(&Table::read(&seams_file)?, &grid)?
    } else {
        Vec::new()
    };
    let mut nets = Vec::new();
    for name in NETWORKS {
        let file = dir.join(format!("best-{name}.json"));
        if file.exists() {
            nets.push(load_net(&file, name, &scenario)?);
        }
    }
    let geometry = Geometry {
        polygons: scenario.polygons(),
        limits_rad: scenario.limits_rad(),
        x_min: grid.x_min,
        y_min: grid.y_min,
        side: grid.side,
        cols: grid.cols,
        rows: grid.rows,
        dense_step: DENSE_STEP,
        trained_range: crate::eval::TRAINED_RANGE,
    };
    Ok(ViewerData {
        scenario,
        geometry,
        tiles,
        pools: pools.raw(),
        seams,
        rows,
        nets,
    })
}

/// The page: the template with the style, the script and the data inlined.
pub fn html(data: &ViewerData) -> String {
    // No `<` anywhere in the data (JSON allows the escape in strings, the only place it can
    // occur), so nothing in it can close the script element.
    let json = serde_json::to_string(data)
        .expect("finite data serialises")
        .replace('<', "\\u003c");
    TEMPLATE
        .replace(STYLE_TAG, &format!("<style>\n{STYLE}</style>"))
        .replace(
            DATA_TAG,
            &format!(r#"<script type="application/json" id="viewer-data">{json}</script>"#),
        )
        .replace(SCRIPT_TAG, &format!("<script>\n{SCRIPT}</script>"))
}

/// A page built and checked, not yet written.
pub struct Page {
    /// Where it goes: `--out`, or the run folder's `viewer.html`.
    pub file: PathBuf,
    pub html: String,
    /// The run folder, where the page lands in it (its manifest then lists the page).
    pub run_dir: Option<PathBuf>,
}

impl Page {
    /// Lists the page in its run folder's manifest, so that the folder stays one preselect
    /// may replace.
    pub fn record(&self) -> Result<(), ViewerError> {
        match &self.run_dir {
            Some(dir) => {
                crate::io::record_in_manifest(dir, &[FILE_NAME]).map_err(|e| ViewerError::Write {
                    file: dir.join(crate::io::MANIFEST).display().to_string(),
                    reason: e.to_string(),
                })
            }
            None => Ok(()),
        }
    }
}

/// Checks where the page of `dir` goes (`out`, default `dir/viewer.html`), then loads the
/// folder and builds the page: every refusal comes before anything is written.
pub fn page(dir: &Path, out: Option<&Path>) -> Result<Page, ViewerError> {
    let file = out.map_or_else(|| dir.join(FILE_NAME), Path::to_path_buf);
    let in_run = match out {
        Some(out) => check_out(dir, out)?,
        None => {
            require_folder(dir)?;
            true
        }
    };
    let own = in_run.then_some(dir);
    crate::io::check_file_out(&file, own).map_err(|e| match out {
        Some(_) => ViewerError::BadOut {
            file: e.file,
            reason: e.reason,
        },
        None => ViewerError::BadPage {
            file: e.file,
            reason: e.reason,
        },
    })?;
    Ok(Page {
        html: html(&load(dir)?),
        file,
        run_dir: own.map(Path::to_path_buf),
    })
}

/// Loads `dir` and writes its page to `out` (default `dir/viewer.html`); returns the path.
pub fn write(dir: &Path, out: Option<&Path>) -> Result<PathBuf, ViewerError> {
    let page = page(dir, out)?;
    crate::io::write_atomic(&page.file, page.html.as_bytes()).map_err(|e| ViewerError::Write {
        file: page.file.display().to_string(),
        reason: e.to_string(),
    })?;
    page.record()?;
    Ok(page.file)
}

/// A page file that can be written, found before any work: a file in an existing, writable
/// folder, not a folder, and not a file of the run folder other than its page (which would
/// replace the run's own data with HTML). True where the page lands in the run folder.
fn check_out(dir: &Path, out: &Path) -> Result<bool, ViewerError> {
    let bad = |reason: String| ViewerError::BadOut {
        file: out.display().to_string(),
        reason,
    };
    if out.is_dir() {
        return Err(bad(
            "a folder; name the page's file, e.g. DIR/viewer.html".into()
        ));
    }
    let Some(name) = out.file_name() else {
        return Err(bad("names no file".into()));
    };
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let parent = std::fs::canonicalize(parent).map_err(|e| {
        bad(format!(
            "its folder {} cannot be used: {e}",
            parent.display()
        ))
    })?;
    if !parent.is_dir() {
        return Err(bad(format!("{} is not a folder", parent.display())));
    }
    let run = std::fs::canonicalize(dir).ok();
    if let Some(run) = &run
        && parent.starts_with(run)
        && (parent != *run || name != FILE_NAME)
    {
        return Err(bad(format!(
            "inside the run folder {}, whose files it would replace; only {FILE_NAME}, the default, may be written there",
            dir.display()
        )));
    }
    Ok(run.is_some_and(|r| r == parent))
}

/// The resolved scenario `run` recorded in `summary.json`.
fn load_scenario(path: &Path) -> Result<Scenario, ViewerError> {
    let file = path.display().to_string();
    crate::dataset::read_summary_scenario(path).map_err(|e| match e {
        SummaryError::Read(reason) => ViewerError::Read { file, reason },
        SummaryError::Format(reason) => ViewerError::Format { file, reason },
    })
}

/// The rows, read and checked as `train` reads a dataset (every value finite, angles in
/// [-pi, pi], end points in the scenario's area), each tile inside its grid.
fn load_rows(path: &Path, s: &Scenario, grid: &Grid) -> Result<Vec<DataRow>, ViewerError> {
    table::check_size(path)?;
    let data = |e: crate::nn::DataError| ViewerError::Data(e.to_string());
    let d = crate::nn::Dataset::read(path).map_err(data)?;
    let n = s.n_links();
    if d.outputs != n {
        return Err(ViewerError::Format {
            file: d.file.clone(),
            reason: format!(
                "rows of {} angles, but scenario `{}` has {n} links",
                d.outputs, s.name
            ),
        });
    }
    d.check_area(s.area.x, s.area.y).map_err(data)?;
    (0..d.rows())
        .map(|i| {
            let [col, row] = d.tiles[i];
            if col >= grid.cols || row >= grid.rows {
                return Err(ViewerError::Format {
                    file: d.file.clone(),
                    reason: format!(
                        "line {}: tile ({col}, {row}) lies outside the {} x {} grid of scenario `{}`",
                        i + 2,
                        grid.cols,
                        grid.rows,
                        s.name
                    ),
                });
            }
            Ok(DataRow {
                t: d.tiles[i],
                p: d.inputs[i],
                b: d.targets[i * n..(i + 1) * n].to_vec(),
                f: d.fitness[i],
            })
        })
        .collect()
}

/// Every tile of pools.csv with its state: the `state` / `component` columns where the file
/// has them, else derived from `active`, `kept` and `shortfall`.
fn tiles(
    t: &Table,
    grid: &Grid,
    rows: &[DataRow],
    s: &Scenario,
) -> Result<Vec<TileView>, ViewerError> {
    let (c, r, active, kept) = (
        t.need("tile_col")?,
        t.need("tile_row")?,
        t.need("active")?,
        t.need("kept")?,
    );
    let (shortfall, state, component) = (t.col("shortfall"), t.col("state"), t.col("component"));
    let reference_tile = t.col("ref_col").zip(t.col("ref_row"));
    let mut best_row: HashMap<[usize; 2], usize> = HashMap::new();
    for (i, row) in rows.iter().enumerate() {
        best_row.entry(row.t).or_insert(i);
    }
    let mut out = Vec::with_capacity(t.records.len());
    let mut seen = vec![false; grid.len()];
    for rec in &t.records {
        let (col, row): (usize, usize) = (t.parse(rec, c)?, t.parse(rec, r)?);
        if col >= grid.cols || row >= grid.rows {
            return Err(t.error(
                rec,
                format!(
                    "tile ({col}, {row}) lies outside the {} x {} grid of scenario `{}`",
                    grid.cols, grid.rows, s.name
                ),
            ));
        }
        let index = row * grid.cols + col;
        if std::mem::replace(&mut seen[index], true) {
            return Err(t.error(rec, format!("tile ({col}, {row}) is listed twice")));
        }
        let active = t.parse::<u8>(rec, active)? != 0;
        let kept: usize = t.parse(rec, kept)?;
        if kept > s.smoothing.keep {
            return Err(t.error(
                rec,
                format!(
                    "kept = {kept}, more than the {} rows per tile of scenario `{}`",
                    s.smoothing.keep, s.name
                ),
            ));
        }
        let cell = |i: Option<usize>| i.map_or("", |i| rec[i].trim());
        let state = tile_state(cell(state), active, kept, cell(shortfall), s);
        let component = match component.filter(|&i| !rec[i].trim().is_empty()) {
            Some(i) => Some(t.parse(rec, i)?),
            None => None,
        };
        let named = match reference_tile.filter(|&(a, _)| !rec[a].trim().is_empty()) {
            Some((a, b)) => Some([t.parse(rec, a)?, t.parse(rec, b)?]),
            None => None,
        };
        let best = |tile: [usize; 2]| best_row.get(&tile).map(|&i| &rows[i]);
        out.push(TileView {
            col,
            row,
            active,
            state,
            component,
            kept,
            reference: reference(named, best(named.unwrap_or([col, row])), best([col, row])),
        });
    }
    Ok(out)
}

/// The `state` cell where the file has one, else derived (files from before it existed).
fn tile_state(given: &str, active: bool, kept: usize, shortfall: &str, s: &Scenario) -> String {
    if !given.is_empty() {
        return given.to_lowercase();
    }
    let state = if !active {
        "inactive"
    } else if !shortfall.is_empty() || kept < s.smoothing.keep {
        "short"
    } else {
        "kept"
    };
    state.to_string()
}

/// The pose smoothing compared a tile with: the best row of the tile pools.csv names as its
/// reference (`ref_col`, `ref_row`; a component's first tile names itself), else, for files
/// without those columns, the tile's own best row as a stand-in.
fn reference(
    named: Option<[usize; 2]>,
    named_best: Option<&DataRow>,
    own_best: Option<&DataRow>,
) -> Option<Reference> {
    match (named, named_best) {
        (Some(t), Some(row)) => Some(Reference {
            beta: row.b.clone(),
            source: format!("the best row of tile ({}, {})", t[0], t[1]),
        }),
        _ => own_best.map(|row| Reference {
            beta: row.b.clone(),
            source: "stand-in: the tile's best kept row".into(),
        }),
    }
}

/// Pairs of tiles, each inside the grid and the two side by side.
fn seams(t: &Table, grid: &Grid) -> Result<Vec<[[usize; 2]; 2]>, ViewerError> {
    let cols = [
        t.need("tile_col_a")?,
        t.need("tile_row_a")?,
        t.need("tile_col_b")?,
        t.need("tile_row_b")?,
    ];
    t.records
        .iter()
        .map(|rec| {
            let v = cols
                .iter()
                .map(|&i| t.parse(rec, i))
                .collect::<Result<Vec<usize>, _>>()?;
            if v[0] >= grid.cols || v[2] >= grid.cols || v[1] >= grid.rows || v[3] >= grid.rows {
                return Err(t.error(
                    rec,
                    format!(
                        "a seam between ({}, {}) and ({}, {}) leaves the {} x {} grid",
                        v[0], v[1], v[2], v[3], grid.cols, grid.rows
                    ),
                ));
            }
            if v[0].abs_diff(v[2]) + v[1].abs_diff(v[3]) != 1 {
                return Err(t.error(
                    rec,
                    format!(
                        "a seam joins tiles side by side, not ({}, {}) and ({}, {})",
                        v[0], v[1], v[2], v[3]
                    ),
                ));
            }
            Ok([[v[0], v[1]], [v[2], v[3]]])
        })
        .collect()
}

fn load_net(path: &Path, name: &str, s: &Scenario) -> Result<NetView, ViewerError> {
    let file = path.display().to_string();
    // The network loader's error names the file itself.
    let (net, training) = json::load(path).map_err(|e| ViewerError::Net(e.to_string()))?;
    if net.outputs() != s.n_links() {
        return Err(ViewerError::Format {
            file,
            reason: format!(
                "the network has {} outputs but scenario `{}` has {} links",
                net.outputs(),
                s.name,
                s.n_links()
            ),
        });
    }
    let checker = Checker::new(s);
    let limits = s.limits_rad();
    let readjusted = s
        .path
        .iter()
        .map(|&target| {
            let r = readjust::readjust(
                &s.arm.links,
                &limits,
                &checker,
                &net.pose(target, &limits),
                target,
            );
            ReadjustView {
                target,
                method: r.method.to_string(),
                beta: r.beta,
                max_change_deg: r.max_change_deg,
                error: r.error,
                violations: r.violations.iter().map(Rule::key).collect(),
            }
        })
        .collect();
    Ok(NetView {
        name: name.into(),
        file: path
            .file_name()
            .map_or(file.clone(), |n| n.to_string_lossy().into_owned()),
        network: NetworkFile::new(&net, training),
        readjusted,
    })
}

mod error;
mod table;

pub use error::ViewerError;

use table::Table;

#[cfg(test)]
mod tests;
