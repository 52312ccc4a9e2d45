//! `preselect solve`: targets (a CSV file, stdin or a path) in, one answer per target out.

use super::args::SolveArgs;
use super::exit::{BadInput, Exit, bad};
use anyhow::{Context, Result};
use preselect::error::Num;
use preselect::nn::{Dataset, json};
use preselect::readjust::max_change_deg;
use preselect::scenario::Scenario;
use preselect::solve::{SolveError, SolveOptions, Solver, Status, table};
use std::io::{Read, Write};
use std::path::Path;
use std::time::Instant;

/// The solver the arguments name: a run folder, or a network and a scenario.
fn solver(a: &SolveArgs, options: SolveOptions) -> Result<Solver> {
    let solver = match (&a.run, &a.net, &a.scenario) {
        (Some(dir), None, None) => Solver::from_run(dir, options),
        (None, Some(net), Some(name)) => {
            let scenario = Scenario::resolve(name)?;
            let (net, _) = json::load(net)?;
            let rows = match &a.dataset {
                Some(file) => Some(Dataset::read(file)?),
                None => None,
            };
            Solver::new(net, scenario, rows.as_ref(), options)
        }
        _ => return bad("give --run DIR, or --net FILE with --scenario NAME|FILE"),
    };
    solver.map_err(|e| match e {
        SolveError::Nn(e) => e.into(),
        other => BadInput(other.to_string()).into(),
    })
}

fn read_targets(file: &Path) -> Result<Vec<[f64; 2]>> {
    let (bytes, name) = if file == Path::new("-") {
        let mut b = Vec::new();
        std::io::stdin()
            .read_to_end(&mut b)
            .context("reading targets from stdin")?;
        (b, "stdin".to_string())
    } else {
        let b = std::fs::read(file)
            .map_err(|e| BadInput(format!("cannot read --targets {}: {e}", file.display())))?;
        (b, file.display().to_string())
    };
    table::read_targets(&bytes, &name).map_err(|e| BadInput(e.to_string()).into())
}

/// Refuses, before any work, an --out that cannot be written or that lies in the run
/// folder or any folder preselect wrote (whose files it would replace).
fn check_out(out: &Path, run: Option<&Path>) -> Result<()> {
    if out == Path::new("-") {
        return Ok(());
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let (Some(run), Ok(folder)) = (run, std::fs::canonicalize(parent))
        && let Ok(run) = std::fs::canonicalize(run)
        && folder.starts_with(&run)
    {
        return bad(format!(
            "--out {}: inside the run folder {}, whose files it would replace; write it elsewhere",
            out.display(),
            run.display()
        ));
    }
    preselect::io::check_file_out(out, None).map_err(|e| BadInput(format!("--out {e}")))?;
    Ok(())
}

fn write_out(out: &Path, text: &str) -> Result<()> {
    if out == Path::new("-") {
        let mut o = std::io::stdout().lock();
        o.write_all(text.as_bytes()).and_then(|_| o.flush())?;
        return Ok(());
    }
    super::interrupt::write_file(out, text.as_bytes())
        .with_context(|| format!("writing {}", out.display()))
}

fn counts(statuses: impl Iterator<Item = Status>) -> String {
    let all: Vec<Status> = statuses.collect();
    Status::ALL
        .iter()
        .map(|s| format!("{s} {}", all.iter().filter(|t| *t == s).count()))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn solve(a: &SolveArgs) -> Result<Exit> {
    if !(a.step.is_finite() && a.step > 0.0) {
        return bad(format!("--step {}: must be a positive length", Num(a.step)));
    }
    check_out(&a.out, a.run.as_deref())?;
    let options = SolveOptions {
        seed: a.seed,
        restarts: a.restarts,
        ..SolveOptions::default()
    };
    let solver = solver(a, options)?;
    let n = solver.scenario().n_links();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(super::config::threads(a.threads)?)
        .build()
        .context("starting the solver's threads")?;
    let started = Instant::now();
    let (text, summary) = match (&a.targets, &a.path) {
        (Some(file), None) => {
            let targets = read_targets(file)?;
            let solutions = pool.install(|| solver.solve(&targets));
            let seconds = started.elapsed().as_secs_f64();
            let change = solutions
                .iter()
                .filter(|s| s.is_success())
                .map(|s| max_change_deg(&s.network, &s.pose))
                .fold(0.0, f64::max);
            let line = format!(
                "solved {} targets in {seconds:.3} s ({:.0} targets/s): {}; largest change from the network's pose {change:.2} deg",
                targets.len(),
                targets.len() as f64 / seconds.max(1e-9),
                counts(solutions.iter().map(|s| s.status)),
            );
            (table::solutions_csv(&solutions, n), vec![line])
        }
        (None, Some(path)) => {
            let polyline = table::parse_path(path)?;
            let p = pool
                .install(|| solver.solve_path(&polyline, a.step))
                .map_err(|e| match e {
                    SolveError::Step { step, rule } => {
                        BadInput(format!("--step {}: {rule}", Num(step)))
                    }
                    e => BadInput(e.to_string()),
                })?;
            let seconds = started.elapsed().as_secs_f64();
            let mut lines = vec![format!(
                "solved {} path points in {seconds:.3} s ({:.0} targets/s): {}; largest joint step {:.2} deg ({:.2} deg within families), {} seams",
                p.points.len(),
                p.points.len() as f64 / seconds.max(1e-9),
                counts(p.points.iter().map(|x| x.solution.status)),
                p.max_step_deg(),
                p.max_step_deg_within_families(),
                p.seams.len()
            )];
            for s in &p.seams {
                lines.push(format!(
                    "seam: segment {} at ({:.3}, {:.3}), {} point(s): {}, largest joint step {:.2} deg",
                    s.segment,
                    s.target[0],
                    s.target[1],
                    s.points,
                    s.reason.as_str(),
                    s.step_deg
                ));
            }
            (table::path_csv(&p, n), lines)
        }
        _ => return bad("give --targets FILE.csv (or - for stdin), or --path \"x,y x,y ...\""),
    };
    write_out(&a.out, &text)?;
    if !a.quiet {
        for line in summary {
            eprintln!("{line}");
        }
    }
    Ok(Exit::Done)
}
