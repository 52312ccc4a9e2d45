//! The generation in numbers, computed once from [`Generated`] and rendered three ways:
//! the lines `generate` and `run` print, the table of report.md, and the fields of
//! summary.json. Each rendering adds what only it shows (the start's story, the path's
//! crossings, the scenario), but no number is computed or formatted twice.

use super::{Generated, Stop};
use crate::scenario::Scenario;
use std::fmt::Write;

/// A tile short of rows: where, how many it kept, why.
#[derive(Clone, Debug, PartialEq)]
pub struct Short {
    pub col: usize,
    pub row: usize,
    pub kept: usize,
    pub reason: Option<&'static str>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GenerationSummary {
    pub scenario_name: String,
    pub backend: String,
    pub seed: u64,
    pub active_tiles: usize,
    pub generation_samples: u64,
    pub refinement_samples: u64,
    pub repair_samples: u64,
    pub raw_samples: u64,
    pub sampling_seconds: f64,
    pub raw_samples_per_second: f64,
    pub feasible_fraction: f64,
    pub survival_pct: f64,
    pub final_survival_pct: f64,
    pub rows: usize,
    pub keep: usize,
    pub short_tiles: Vec<Short>,
    pub coverage_pct: f64,
    pub components: usize,
    pub seams: usize,
    pub stop: Stop,
    pub pool: usize,
}

impl GenerationSummary {
    pub fn of(g: &Generated, s: &Scenario) -> Self {
        Self {
            scenario_name: s.name.clone(),
            backend: g.backend.clone(),
            seed: g.seed,
            active_tiles: g.grid.active_count(),
            generation_samples: g.generation_samples,
            refinement_samples: g.refinement_samples,
            repair_samples: g.repair_samples,
            raw_samples: g.raw_samples(),
            sampling_seconds: g.sampling_seconds,
            raw_samples_per_second: g.samples_per_second(),
            feasible_fraction: g.feasible_fraction,
            survival_pct: g.survival_pct,
            final_survival_pct: g.final_survival_pct,
            rows: g.rows.len(),
            keep: s.smoothing.keep,
            short_tiles: g
                .short_tiles()
                .iter()
                .map(|t| Short {
                    col: t.col,
                    row: t.row,
                    kept: t.kept,
                    reason: t.shortfall.map(|r| r.as_str()),
                })
                .collect(),
            coverage_pct: g.coverage_pct(),
            components: g.components(),
            seams: g.seams.len(),
            stop: g.stop,
            pool: s.sampling.pool,
        }
    }

    /// The lines printed before the start tile's.
    pub fn head_lines(&self) -> [String; 5] {
        [
            format!(
                "scenario {}: {} active tiles, backend {}",
                self.scenario_name, self.active_tiles, self.backend
            ),
            format!(
                "samples: {} generation + {} refinement + {} repair in {:.2} s sampling ({:.1} M/s); feasible {:.3} %",
                self.generation_samples,
                self.refinement_samples,
                self.repair_samples,
                self.sampling_seconds,
                self.raw_samples_per_second / 1e6,
                100.0 * self.feasible_fraction
            ),
            format!("generation stopped: {}", self.stop.describe(self.pool)),
            format!(
                "smoothing: {:.2} % of pooled samples survived the first pass, {:.2} % the last",
                self.survival_pct, self.final_survival_pct
            ),
            format!("rows: {} ({} per tile)", self.rows, self.keep),
        ]
    }

    /// The line printed after the start tile's.
    pub fn coverage_line(&self) -> String {
        format!(
            "coverage: {:.1} % of the reached tiles hold {} rows; {} component(s), {} seam(s)",
            self.coverage_pct, self.keep, self.components, self.seams
        )
    }

    /// The short tiles as printed (none: no lines).
    pub fn short_lines(&self) -> Vec<String> {
        if self.short_tiles.is_empty() {
            return Vec::new();
        }
        let mut out = vec![format!(
            "{} active tiles fell short:",
            self.short_tiles.len()
        )];
        out.extend(self.short_tiles.iter().map(|t| {
            format!(
                "  tile col {} row {}: {} of {} rows ({})",
                t.col,
                t.row,
                t.kept,
                self.keep,
                t.reason.unwrap_or("")
            )
        }));
        out
    }

    /// report.md's section.
    pub fn markdown(&self) -> String {
        let mut r = String::new();
        let _ = writeln!(r, "## Generation\n");
        let _ = writeln!(r, "| quantity | value |\n|---|---|");
        let _ = writeln!(r, "| executor | {} |", self.backend);
        let _ = writeln!(r, "| seed | {} |", self.seed);
        let _ = writeln!(r, "| active tiles | {} |", self.active_tiles);
        let _ = writeln!(
            r,
            "| samples drawn | {} generation + {} refinement + {} repair |",
            self.generation_samples, self.refinement_samples, self.repair_samples
        );
        let _ = writeln!(
            r,
            "| sampling rate | {:.1} M samples/s ({:.2} s in the sampler) |",
            self.raw_samples_per_second / 1e6,
            self.sampling_seconds
        );
        let _ = writeln!(
            r,
            "| feasible | {:.3} % of generation samples |",
            100.0 * self.feasible_fraction
        );
        let _ = writeln!(
            r,
            "| generation stopped | {} |",
            self.stop.describe(self.pool)
        );
        let _ = writeln!(
            r,
            "| survival of the first smoothing | {:.2} % of pooled samples (paper: 1 to 3 %) |",
            self.survival_pct
        );
        let _ = writeln!(
            r,
            "| survival of the last smoothing | {:.2} % |",
            self.final_survival_pct
        );
        let _ = writeln!(r, "| rows | {} ({} per tile) |", self.rows, self.keep);
        let _ = writeln!(r, "| tiles short of rows | {} |", self.short_tiles.len());
        for t in &self.short_tiles {
            let _ = writeln!(
                r,
                "| &nbsp; tile ({}, {}) | {} rows: {} |",
                t.col,
                t.row,
                t.kept,
                t.reason.unwrap_or("")
            );
        }
        r
    }

    /// summary.json's fields of these numbers.
    pub fn json_fields(&self) -> serde_json::Map<String, serde_json::Value> {
        let short: Vec<serde_json::Value> = self
            .short_tiles
            .iter()
            .map(|t| {
                serde_json::json!({"tile_col": t.col, "tile_row": t.row, "kept": t.kept,
                    "reason": t.reason})
            })
            .collect();
        let v = serde_json::json!({
            "scenario_name": self.scenario_name,
            "raw_samples": self.raw_samples,
            "generation_samples": self.generation_samples,
            "refinement_samples": self.refinement_samples,
            "sampling_seconds": self.sampling_seconds,
            "repair_samples": self.repair_samples,
            "raw_samples_per_second": self.raw_samples_per_second,
            "feasible_fraction": self.feasible_fraction,
            "survival_pct": self.survival_pct,
            "final_survival_pct": self.final_survival_pct,
            "rows": self.rows,
            "active_tiles": self.active_tiles,
            "short_tiles": short,
            "coverage_pct": self.coverage_pct,
            "components": self.components,
            "seams": self.seams,
            "stop": self.stop,
            "seed": self.seed,
            "backend": self.backend,
        });
        match v {
            serde_json::Value::Object(m) => m,
            _ => unreachable!("a JSON object"),
        }
    }
}
