//! What the commands print on stdout (results) and, for warnings about the data, stderr.

use preselect::experiment::RunOutcome;
use preselect::generate::Generated;
use preselect::generate::summary::GenerationSummary;
use preselect::scenario::Scenario;
use std::path::Path;

/// The generation in a few lines; the path's crossings as warnings on stderr.
pub fn generation(g: &Generated, s: &Scenario) {
    let summary = GenerationSummary::of(g, s);
    for line in summary.head_lines() {
        println!("{line}");
    }
    let (sc, sr) = g.grid.col_row(g.start);
    let how = match (&g.start_choice, &g.chain) {
        (Some(_), Some(c)) => format!(
            "the path's first: its poses chosen jointly along {} tiles, {} break(s)",
            c.links.len(),
            c.breaks.len()
        ),
        (None, Some(c)) if g.start_seeded => format!(
            "given by the scenario, grown from the pose the path's chain chose there (chosen jointly along {} tiles, through the family `auto` would start, {} break(s); not laid)",
            c.links.len(),
            c.breaks.len()
        ),
        (None, Some(c)) => format!(
            "given by the scenario; the path's poses chosen jointly along {} tiles, through the family `auto` would start, {} break(s)",
            c.links.len(),
            c.breaks.len()
        ),
        (Some(c), None) => format!(
            "chosen automatically from {} candidates, {} path tiles in its first component",
            c.candidates, c.chosen.path_tiles
        ),
        (None, None) => "given by the scenario".into(),
    };
    println!("start tile: ({sc}, {sr}), {how}");
    println!("{}", summary.coverage_line());
    let mut path = g.chain_lines(&s.path);
    path.extend(g.crossing_lines(&s.path));
    for line in path.iter().take(FIRST_TILES) {
        eprintln!("warning: {line}");
    }
    if let Some(more) = path.len().checked_sub(FIRST_TILES).filter(|&m| m > 0) {
        eprintln!(
            "warning: ... and {more} more on the path's tiles (summary.json's path_crossings lists every crossing)"
        );
    }
    if let Some(q) = &g.start_question {
        eprintln!("warning: {}", q.line());
    }
    // The heading, then one line per short tile.
    let short = summary.short_lines();
    for line in short.iter().take(1 + FIRST_TILES) {
        println!("{line}");
    }
    if let Some(more) = short.len().checked_sub(1 + FIRST_TILES).filter(|&m| m > 0) {
        println!("  ... and {more} more tiles (pools.csv's shortfall column lists every tile)");
    }
}

/// Lines about single tiles printed before the rest are only counted: a fine grid gave
/// hundreds (619 warnings on 450 000 tiles), which the files list anyway.
const FIRST_TILES: usize = 5;

/// The networks, the dense check and where the files went.
pub fn run(o: &RunOutcome, out: &Path, seconds: f64) {
    for n in &o.nets {
        if let Some(v) = n.report.end_point_stage.as_ref().filter(|v| !v.kept) {
            println!(
                "{} run {}: kept the angles-alone network, because {}",
                n.method,
                n.run,
                v.reason
                    .as_deref()
                    .unwrap_or("the end-point stage made it worse")
            );
        }
    }
    for &(method, i) in &o.best {
        let n = &o.nets[i];
        println!(
            "best {method}: run {}, mse {:.3e}, path error max {:.2} % mean {:.2} % (paper: max 2.30 %)",
            n.run, n.report.performance, n.summary.max_rel_pct, n.summary.mean_rel_pct
        );
    }
    println!(
        "dense path: {} poses, {} with a violation ({} of {} at the dataset rows){}; readjusted {} points, largest remaining error {:.1e}",
        o.dense.points.len(),
        o.dense.poses_with_violations,
        o.dense.rows_with_violations,
        o.dense.rows_checked,
        match o.dense.at_obstructed {
            0 => String::new(),
            k => format!(", {k} of the poses at a step the path's rows obstruct"),
        },
        o.readjusted.len(),
        o.readjusted.iter().map(|r| r.1.error).fold(0.0, f64::max)
    );
    if let Some(a) = &o.area {
        let r = &a.report;
        println!(
            "solver over the area: {:.2} % of {} random targets exact and feasible ({:.1} us each; network alone {:.2} % feasible, cold + 20 restarts {:.2} % in {:.1} us); `preselect solve --run {}`",
            r.solver.success_pct,
            r.targets,
            r.solver.microseconds_per_target,
            r.network.success_pct,
            r.restarts.success_pct,
            r.restarts.microseconds_per_target,
            out.display()
        );
    }
    println!(
        "wrote {} files to {} in {seconds:.1} s; see report.md",
        o.files.len(),
        out.display()
    );
}

/// `wrote DIR/NAME` for each file, named where it lies after the swap.
pub fn wrote(out: &Path, files: &[std::path::PathBuf]) {
    for f in files {
        if let Some(name) = f.file_name() {
            println!("wrote {}", out.join(name).display());
        }
    }
}
