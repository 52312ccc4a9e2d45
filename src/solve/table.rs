//! `solve`'s files: targets in (CSV with columns x and y, read by name), answers out (one
//! row per target, in the targets' order).

use super::{MAX_COORDINATE, MAX_PATH_POINTS, MAX_TARGETS, PathSolution, Solution, SolveError};
use crate::error::{Opt, OptionError};

/// Reads targets from CSV text with a header naming columns `x` and `y` once each (others
/// are ignored); `file` names the source in errors, which give the line and the value. At
/// most [`MAX_TARGETS`], each coordinate at most [`MAX_COORDINATE`] in magnitude.
pub fn read_targets(text: &[u8], file: &str) -> Result<Vec<[f64; 2]>, SolveError> {
    let bad =
        |line: u64, reason: String| SolveError::Input(format!("{file} line {line}: {reason}"));
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text);
    let header = reader
        .headers()
        .map_err(|e| bad(1, format!("not CSV: {e}")))?
        .clone();
    let column = |name: &str| header.iter().position(|h| h == name);
    let joined = || header.iter().collect::<Vec<_>>().join(",");
    for name in ["x", "y"] {
        if header.iter().filter(|h| *h == name).count() > 1 {
            return Err(bad(
                1,
                format!(
                    "the header names column {name} twice (it is `{}`); name each column once",
                    joined()
                ),
            ));
        }
    }
    let (Some(ix), Some(iy)) = (column("x"), column("y")) else {
        return Err(bad(
            1,
            format!(
                "the header must name columns x and y (it is `{}`)",
                joined()
            ),
        ));
    };
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            bad(line, format!("not CSV: {e}"))
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let cell = |i: usize, name: &str| -> Result<f64, SolveError> {
            let text = record
                .get(i)
                .ok_or_else(|| bad(line, format!("no value in column {name}")))?;
            match text.parse::<f64>() {
                Ok(v) if v.abs() <= MAX_COORDINATE => Ok(v),
                Ok(v) if v.is_finite() => Err(bad(
                    line,
                    format!(
                        "column {name}: `{text}` must be at most {MAX_COORDINATE:e} in magnitude"
                    ),
                )),
                _ => Err(bad(
                    line,
                    format!("column {name}: `{text}` is not a finite number"),
                )),
            }
        };
        if out.len() == MAX_TARGETS {
            return Err(SolveError::Input(format!(
                "{file}: more than {MAX_TARGETS} targets, the most one batch solves; split the file"
            )));
        }
        out.push([cell(ix, "x")?, cell(iy, "y")?]);
    }
    if out.is_empty() {
        return Err(SolveError::Input(format!(
            "{file}: no targets (a header and no rows)"
        )));
    }
    Ok(out)
}

/// Parses `"x,y x,y ..."` (points separated by spaces or semicolons): at most
/// [`MAX_PATH_POINTS`], each coordinate at most [`MAX_COORDINATE`] in magnitude.
pub fn parse_path(text: &str) -> Result<Vec<[f64; 2]>, SolveError> {
    let mut out = Vec::new();
    for (i, point) in text
        .split(|c: char| c.is_whitespace() || c == ';')
        .filter(|p| !p.is_empty())
        .enumerate()
    {
        let bad =
            |why: &str| OptionError::new(Opt::Path, format!("point {} `{point}`", i + 1), why);
        let mut parts = point.split(',');
        let (Some(x), Some(y), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad("expected x,y").into());
        };
        if out.len() == MAX_PATH_POINTS {
            return Err(OptionError::new(
                Opt::Path,
                "",
                format!("has more than {MAX_PATH_POINTS} points"),
            )
            .into());
        }
        let num = |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        match (num(x), num(y)) {
            (Some(x), Some(y)) if x.abs().max(y.abs()) <= MAX_COORDINATE => out.push([x, y]),
            (Some(_), Some(_)) => {
                return Err(bad(&format!(
                    "x and y must be at most {MAX_COORDINATE:e} in magnitude"
                ))
                .into());
            }
            _ => return Err(bad("x and y must be finite numbers").into()),
        }
    }
    if out.is_empty() {
        return Err(OptionError::new(Opt::Path, "", "has no points").into());
    }
    Ok(out)
}

/// The header of the answers for an arm of `n` links; `path` adds where each point lies.
pub fn header(n: usize, path: bool) -> String {
    let mut cols = vec!["x", "y"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    if path {
        cols.extend(["segment", "step_deg", "seam"].map(String::from));
    }
    cols.extend(["status", "method", "error", "iterations", "violations"].map(String::from));
    cols.extend((1..=n).map(|i| format!("beta_{i}")));
    cols.join(",") + "\n"
}

fn row(out: &mut String, s: &Solution, path: Option<(usize, f64, bool)>) {
    out.push_str(&format!("{},{}", s.target[0], s.target[1]));
    if let Some((segment, step, seam)) = path {
        out.push_str(&format!(",{segment},{step},{}", seam as u8));
    }
    let rules: Vec<String> = s.violations.iter().map(|r| r.key()).collect();
    out.push_str(&format!(
        ",{},{},{:e},{},{}",
        s.status,
        s.method.map_or("", |m| m.as_str()),
        s.error,
        s.iterations,
        rules.join(";")
    ));
    for b in &s.pose {
        out.push_str(&format!(",{b}"));
    }
    out.push('\n');
}

/// One row per solution, in order; angles in radians, printed to round-trip.
pub fn solutions_csv(solutions: &[Solution], n: usize) -> String {
    let mut out = header(n, false);
    for s in solutions {
        row(&mut out, s, None);
    }
    out
}

/// One row per point of the path.
pub fn path_csv(p: &PathSolution, n: usize) -> String {
    let mut out = header(n, true);
    for (i, point) in p.points.iter().enumerate() {
        let seam = p.seams.iter().any(|s| s.contains(i));
        row(
            &mut out,
            &point.solution,
            Some((point.segment, point.step_deg, seam)),
        );
    }
    out
}
