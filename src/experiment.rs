//! The whole experiment of the paper in one call (`preselect run`): generate, train BR and
//! LM networks, evaluate them on the path, check the best network's poses densely, readjust
//! exactly, draw the figures and write a report a person can read.

use crate::check::{Checker, Rule, dense_path};
use crate::dataset;
use crate::eval::{self, PathError, Summary};
use crate::generate::{self, Generated, TileState};
use crate::nn::cli::History;
use crate::nn::{
    self, Dataset, Method, Mlp, PositionTerm, TrainOptions, TrainReport, TrainingInfo, json,
};
use crate::readjust::{self, Readjusted};
use crate::render::{self, NetPoints};
use crate::sampling::Backend;
use crate::scenario::Scenario;
use crate::tiles::Origin;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The paper's table I (best BR network): target, reached, relative error %.
pub const PAPER_TABLE_I: [([f64; 2], [f64; 2], f64); 5] = [
    ([-10.0, 80.0], [-9.115, 81.660], 2.30),
    ([-20.0, 80.0], [-21.753, 80.858], 2.22),
    ([0.0, 40.0], [1.273, 38.972], 1.91),
    ([0.0, 80.0], [0.811, 81.077], 1.62),
    ([20.0, 80.0], [21.020, 80.852], 1.56),
];

/// Spacing of the dense path check (paper Fig. 8).
pub const DENSE_STEP: f64 = 2.0;

/// `run`'s weight of the end-point term (issue 11). Measured on obstacle-refined (training
/// seeds 1-3 and 4-6) and free: from 10 up the best BR network's path error meets 0.2 % max
/// and 0.1 % mean; 20 is the smallest with margin on both scenarios (max 0.07 to 0.15 %),
/// costs the angles 4 % of their mse, and is where LM also stays within 0.2 % on free.
pub const DEFAULT_POSITION_WEIGHT: f64 = 20.0;

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out: PathBuf,
    pub methods: Vec<Method>,
    pub runs: usize,
    pub hidden: usize,
    pub epochs: usize,
    /// Seed of the first run's initial weights; run r uses seed + r - 1.
    pub train_seed: u64,
    /// Weight of the end-point term of the training objective ([`nn::position`]).
    pub position_weight: f64,
    /// Epochs of training on both residual kinds after the angles alone.
    pub position_epochs: usize,
    pub quiet: bool,
}

pub struct TrainedNet {
    pub method: Method,
    pub run: usize,
    pub net: Mlp,
    pub report: TrainReport,
    pub path: Vec<PathError>,
    pub summary: Summary,
    pub file: PathBuf,
}

pub struct DenseCheck {
    pub points: Vec<[f64; 2]>,
    pub reached: Vec<[f64; 2]>,
    /// (position on the path, broken rule)
    pub violations: Vec<([f64; 2], Rule)>,
    pub poses_with_violations: usize,
    pub max_abs_error: f64,
}

pub struct Outcome {
    pub generated: Generated,
    pub nets: Vec<TrainedNet>,
    /// Index into `nets` of the best of each method by training performance.
    pub best: Vec<(Method, usize)>,
    /// Index into `nets` of the network used for the dense check and readjustment.
    pub chosen: usize,
    pub dense: DenseCheck,
    pub readjusted: Vec<(PathError, Readjusted)>,
    pub stage_seconds: Vec<(&'static str, f64)>,
    pub files: Vec<PathBuf>,
}

fn say(quiet: bool, msg: &str) {
    if !quiet {
        eprintln!("{msg}");
    }
}

pub fn run(s: &Scenario, backend: &mut Backend, o: &RunOptions) -> Result<Outcome> {
    let out = &o.out;
    let mut stages = Vec::new();
    let mut files = Vec::new();

    say(
        o.quiet,
        &format!(
            "[1/5] generating the training set of `{}` on {}",
            s.name,
            backend.describe()
        ),
    );
    let t = Instant::now();
    let g = generate::generate(s, backend, o.quiet)?;
    files.extend(
        dataset::write_all(out, &g, s).with_context(|| format!("writing {}", out.display()))?,
    );
    stages.push(("generation", t.elapsed().as_secs_f64()));
    say(
        o.quiet,
        &format!(
            "      {} rows from {} samples ({:.1} M/s), survival {:.2} %",
            g.rows.len(),
            g.raw_samples(),
            g.samples_per_second() / 1e6,
            g.survival_pct
        ),
    );

    say(
        o.quiet,
        &format!(
            "[2/5] training {} x {} networks 2-{}-{}",
            o.methods.len(),
            o.runs,
            o.hidden,
            s.n_links()
        ),
    );
    let t = Instant::now();
    let data = Dataset::read(&out.join("dataset.csv"))?;
    data.check_capacity(o.hidden)?;
    let mut history = History::new();
    let mut nets = Vec::new();
    for &method in &o.methods {
        for run in 1..=o.runs {
            let seed = o.train_seed.wrapping_add(run as u64 - 1);
            let mut net = nn::new_network(&data, o.hidden, seed)?;
            let opts = TrainOptions {
                method,
                epochs: o.epochs,
                validation: false,
                seed,
                position: Some(PositionTerm {
                    weight: o.position_weight,
                    links: s.arm.links.clone(),
                    epochs: o.position_epochs,
                }),
            };
            let report = nn::train(&mut net, &data, &opts, &mut |r| {
                history.push(method, run, r)
            })?;
            let file = out.join(format!("net-{method}-{run}.json"));
            json::save(
                &file,
                &net,
                TrainingInfo::from_report(method, run, seed, &report),
            )
            .with_context(|| format!("writing {}", file.display()))?;
            let path = eval::path_errors(&net, s)?;
            let summary = eval::summarize(&path);
            say(
                o.quiet,
                &format!(
                    "      {method} run {run}: {} epochs, mse {:.3e}, end point rms {:.3}, max path error {:.2} % ({:.1} s)",
                    report.epochs,
                    report.performance,
                    report.end_point_rms.unwrap_or(f64::NAN),
                    summary.max_rel_pct,
                    report.seconds
                ),
            );
            files.push(file.clone());
            nets.push(TrainedNet {
                method,
                run,
                net,
                report,
                path,
                summary,
                file,
            });
        }
    }
    history.save(&out.join("training.csv"))?;
    files.push(out.join("training.csv"));
    let mut best = Vec::new();
    for &method in &o.methods {
        let i = (0..nets.len())
            .filter(|&i| nets[i].method == method)
            .min_by(|&a, &b| {
                nets[a]
                    .report
                    .objective
                    .total_cmp(&nets[b].report.objective)
            })
            .expect("at least one run per method");
        let file = out.join(format!("best-{method}.json"));
        std::fs::copy(&nets[i].file, out.join(format!(".best-{method}.json.tmp")))
            .and_then(|_| std::fs::rename(out.join(format!(".best-{method}.json.tmp")), &file))
            .with_context(|| format!("writing {}", file.display()))?;
        files.push(file);
        best.push((method, i));
    }
    stages.push(("training", t.elapsed().as_secs_f64()));

    say(
        o.quiet,
        &format!("[3/5] checking poses every {DENSE_STEP} units along the path"),
    );
    let t = Instant::now();
    let chosen = best
        .iter()
        .map(|&(_, i)| i)
        .min_by(|&a, &b| {
            nets[a]
                .summary
                .max_rel_pct
                .total_cmp(&nets[b].summary.max_rel_pct)
        })
        .expect("a best network");
    let checker = Checker::new(s);
    let dense = dense_check(s, &checker, &nets[chosen].net);
    stages.push(("dense check", t.elapsed().as_secs_f64()));

    say(o.quiet, "[4/5] readjusting the path points exactly");
    let t = Instant::now();
    let limits = s.limits_rad();
    let readjusted: Vec<(PathError, Readjusted)> = nets[chosen]
        .path
        .iter()
        .map(|p| {
            (
                p.clone(),
                readjust::readjust(&s.arm.links, &limits, &checker, &p.beta, p.target),
            )
        })
        .collect();
    stages.push(("readjustment", t.elapsed().as_secs_f64()));

    say(o.quiet, "[5/5] drawing figures");
    let t = Instant::now();
    files.extend(draw(s, &g, &nets, chosen, &dense, out)?);
    stages.push(("rendering", t.elapsed().as_secs_f64()));

    let outcome = Outcome {
        generated: g,
        nets,
        best,
        chosen,
        dense,
        readjusted,
        stage_seconds: stages,
        files,
    };
    let report = out.join("report.md");
    dataset::write_atomic(&report, report_md(s, &outcome, o).as_bytes())
        .with_context(|| format!("writing {}", report.display()))?;
    let mut outcome = outcome;
    outcome.files.push(report);
    // Last, from the files just written: the same loader as `preselect view`.
    outcome.files.push(crate::viewer::write(out, None)?);
    Ok(outcome)
}

fn dense_check(s: &Scenario, checker: &Checker, net: &Mlp) -> DenseCheck {
    let points = dense_path(&s.path, DENSE_STEP);
    let limits = s.limits_rad();
    let mut reached = Vec::with_capacity(points.len());
    let mut violations = Vec::new();
    let mut poses_with_violations = 0;
    let mut max_abs_error = 0.0f64;
    for &p in &points {
        let beta = net.pose(p, &limits);
        let e = crate::arm::end_point(&s.arm.links, &beta);
        max_abs_error = max_abs_error.max(((e[0] - p[0]).powi(2) + (e[1] - p[1]).powi(2)).sqrt());
        reached.push(e);
        let v = checker.violations(&beta);
        if !v.is_empty() {
            poses_with_violations += 1;
        }
        violations.extend(v.into_iter().map(|r| (p, r)));
    }
    DenseCheck {
        points,
        reached,
        violations,
        poses_with_violations,
        max_abs_error,
    }
}

/// What the tiles plot shows of the generation.
fn tile_map(g: &Generated) -> render::TileMap {
    use render::TileShade;
    let shade = g
        .tiles
        .iter()
        .map(|t| match t.state {
            TileState::Inactive => TileShade::Inactive,
            TileState::Unreachable => TileShade::Unreachable,
            TileState::Short => TileShade::Short,
            TileState::Kept | TileState::Repaired => TileShade::Component(t.component.unwrap_or(0)),
        })
        .collect();
    render::TileMap {
        shade,
        seams: g.seams.iter().map(|s| (s.a, s.b)).collect(),
    }
}

fn draw(
    s: &Scenario,
    g: &Generated,
    nets: &[TrainedNet],
    chosen: usize,
    dense: &DenseCheck,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let grid = &g.grid;
    let f = |name: &str| out.join(name);
    render::tiles_png(&f("tiles.png"), s, grid, Some(&tile_map(g)))?;
    let points: Vec<NetPoints> = nets
        .iter()
        .enumerate()
        .map(|(i, n)| NetPoints {
            label: format!(
                "{} run {}{}: max {:.2} %",
                n.method.name().to_uppercase(),
                n.run,
                if i == chosen { " (best)" } else { "" },
                n.summary.max_rel_pct
            ),
            reached: n.path.iter().map(|p| p.reached).collect(),
        })
        .collect();
    render::results_png(&f("results.png"), s, grid, &points, &dense.reached)?;
    let (mut survived, mut refined) = (Vec::new(), Vec::new());
    for tile in &g.smoothed.tiles {
        for smp in tile {
            match smp.origin() {
                Origin::Generated => survived.push(smp.end),
                Origin::Refined(_) | Origin::Repaired => refined.push(smp.end),
            }
        }
    }
    let selected: Vec<[f32; 2]> = g.rows.iter().map(|r| r.sample.end).collect();
    render::generator_png(&f("generator.png"), s, grid, &survived, &refined, &selected)?;
    let links = &s.arm.links;
    let path_poses: Vec<Vec<[f64; 2]>> = nets[chosen]
        .path
        .iter()
        .map(|p| crate::arm::forward(links, &p.beta))
        .collect();
    render::arm_png(&f("arm.png"), s, &path_poses)?;
    let limits = s.limits_rad();
    let dense_poses: Vec<Vec<[f64; 2]>> = dense
        .points
        .iter()
        .map(|&p| crate::arm::forward(links, &nets[chosen].net.pose(p, &limits)))
        .collect();
    render::arm_gif(&f("arm.gif"), s, &dense_poses, 60)?;
    Ok([
        "tiles.png",
        "results.png",
        "generator.png",
        "arm.png",
        "arm.gif",
    ]
    .iter()
    .map(|n| f(n))
    .collect())
}

/// Where the smoothing started, what it covered, its seams and what the path meets; every
/// tile that is not plainly kept in the first component, and why.
fn coverage_md(s: &Scenario, g: &Generated) -> String {
    let mut r = String::new();
    let at = |t: usize| {
        let (c, row) = g.grid.col_row(t);
        format!("({c}, {row})")
    };
    let _ = writeln!(r, "\n### Coverage\n");
    match &g.start_choice {
        Some(c) => {
            let _ = writeln!(
                r,
                "Start tile {} chosen automatically from {} candidates: {} path tiles and {} tiles in its first component (scored without repair), {:.1} from the centre.",
                at(c.chosen.tile),
                c.candidates,
                c.chosen.path_tiles,
                c.chosen.tiles,
                c.chosen.centre_distance
            );
            if let Some(u) = &c.runner_up {
                let _ = writeln!(
                    r,
                    "Runner-up {}: {} path tiles, {} tiles, {:.1} from the centre.",
                    at(u.tile),
                    u.path_tiles,
                    u.tiles,
                    u.centre_distance
                );
            }
        }
        None => {
            let _ = writeln!(r, "Start tile {}, given by the scenario.", at(g.start));
        }
    }
    let _ = writeln!(
        r,
        "\nOrder `{}`: {:.1} % of the tiles where a feasible sample landed hold {} rows; {} component(s); {} seam(s) (`seams.csv`).\n",
        serde_json::to_value(s.smoothing.order)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default(),
        g.coverage_pct(),
        s.smoothing.keep,
        g.components(),
        g.seams.len()
    );
    let lines = g.crossing_lines(&s.path);
    if lines.is_empty() {
        let _ = writeln!(r, "The path crosses no seam and no unfilled tile.");
    }
    for line in lines {
        let _ = writeln!(r, "- **Warning:** {line}.");
    }
    let odd: Vec<_> = g
        .tiles
        .iter()
        .filter(|t| t.active && !(t.state == TileState::Kept && t.component == Some(0)))
        .collect();
    if !odd.is_empty() {
        let _ = writeln!(
            r,
            "\n<details><summary>{} tiles not plainly kept in the first component</summary>\n\n| tile | state | component | rows | repaired rows | repair samples | why short |\n|---|---|---|---|---|---|---|",
            odd.len()
        );
        for t in odd {
            let _ = writeln!(
                r,
                "| ({}, {}) | {} | {} | {} | {} | {} | {} |",
                t.col,
                t.row,
                t.state.as_str(),
                t.component.map_or("-".into(), |c| c.to_string()),
                t.kept,
                t.repaired,
                t.repair_samples,
                t.shortfall.map_or("", |x| x.as_str())
            );
        }
        let _ = writeln!(r, "\n</details>");
    }
    r
}

/// What the networks were trained on, in a sentence of report.md.
fn objective_line(s: &Scenario, w: f64, epochs: usize) -> String {
    if w == 0.0 {
        return "Objective: the angles of the rows alone (the paper's); the best run of each \
                method is the one with the lowest training mse."
            .into();
    }
    let l = s.arm.links.iter().sum::<f64>() / s.n_links() as f64;
    format!(
        "Objective: the angles of the rows alone, then {e} more epochs on the angle residuals \
         (rad) plus the end-point residuals w (FK(net(x, y)) - (x, y)) / L with w = {w}, L = {l} \
         (the mean link length); the best run of each method is the one with the lowest E_D / \
         N, the mean squared residual of both kinds.",
        e = epochs
    )
}

fn report_md(s: &Scenario, o: &Outcome, opts: &RunOptions) -> String {
    let g = &o.generated;
    let mut r = String::new();
    let _ = writeln!(r, "# preselect run: `{}`\n", s.name);
    if !s.description.is_empty() {
        let _ = writeln!(r, "{}\n", s.description);
    }
    let _ = writeln!(r, "## Generation\n");
    let _ = writeln!(r, "| quantity | value |\n|---|---|");
    let _ = writeln!(r, "| executor | {} |", g.backend);
    let _ = writeln!(r, "| seed | {} |", g.seed);
    let _ = writeln!(r, "| active tiles | {} |", g.grid.active_count());
    let _ = writeln!(
        r,
        "| samples drawn | {} generation + {} refinement + {} repair |",
        g.generation_samples, g.refinement_samples, g.repair_samples
    );
    let _ = writeln!(
        r,
        "| sampling rate | {:.1} M samples/s ({:.2} s in the sampler) |",
        g.samples_per_second() / 1e6,
        g.sampling_seconds
    );
    let _ = writeln!(
        r,
        "| feasible | {:.3} % of generation samples |",
        100.0 * g.feasible_fraction
    );
    let _ = writeln!(
        r,
        "| survival of the first smoothing | {:.2} % of pooled samples (paper: 1 to 3 %) |",
        g.survival_pct
    );
    let _ = writeln!(
        r,
        "| survival of the last smoothing | {:.2} % |",
        g.final_survival_pct
    );
    let _ = writeln!(
        r,
        "| rows | {} ({} per tile) |",
        g.rows.len(),
        s.smoothing.keep
    );
    let short = g.short_tiles();
    let _ = writeln!(r, "| tiles short of rows | {} |", short.len());
    for t in short {
        let _ = writeln!(
            r,
            "| &nbsp; tile ({}, {}) | {} rows: {} |",
            t.col,
            t.row,
            t.kept,
            t.shortfall.map_or("", |x| x.as_str())
        );
    }
    r.push_str(&coverage_md(s, g));
    let _ = writeln!(r, "\n### Stage times\n\n| stage | seconds |\n|---|---|");
    let st = &g.stages;
    for (name, v) in [
        ("sampling", st.sampling),
        ("smoothing", st.smoothing),
        ("refinement", st.refinement),
        ("selection", st.selection),
    ] {
        let _ = writeln!(r, "| &nbsp; {name} | {v:.3} |");
    }
    for (name, v) in &o.stage_seconds {
        let _ = writeln!(r, "| {name} | {v:.3} |");
    }

    let _ = writeln!(
        r,
        "\n## Training (2-{}-{}, {} epochs at most)\n",
        opts.hidden,
        s.n_links(),
        opts.epochs
    );
    let _ = writeln!(
        r,
        "{}\n",
        objective_line(s, opts.position_weight, opts.position_epochs)
    );
    let _ = writeln!(
        r,
        "| method | run | epochs | final mse (rad²) | objective E_D/N | end-point rms | gamma | stop | seconds | max path error % |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|");
    for n in &o.nets {
        let _ = writeln!(
            r,
            "| {} | {} | {} | {:.4e} | {:.4e} | {:.3} | {} | {} | {:.2} | {:.2} |",
            n.method,
            n.run,
            n.report.epochs,
            n.report.performance,
            n.report.objective,
            n.report.end_point_rms.unwrap_or(f64::NAN),
            n.report.gamma.map_or("-".into(), |g| format!("{g:.1}")),
            n.report.stop,
            n.report.seconds,
            n.summary.max_rel_pct
        );
    }

    for &(method, i) in &o.best {
        let n = &o.nets[i];
        let _ = writeln!(
            r,
            "\n## Path errors, best {} network (run {}, by training objective)\n",
            method.name().to_uppercase(),
            n.run
        );
        let _ = writeln!(
            r,
            "| target | reached | ex | ey | abs | rel % | paper rel % |\n|---|---|---|---|---|---|---|"
        );
        for p in &n.path {
            let paper = PAPER_TABLE_I
                .iter()
                .find(|t| t.0 == p.target)
                .map_or(String::new(), |t| format!("{:.2}", t.2));
            let _ = writeln!(
                r,
                "| ({}, {}) | ({:.3}, {:.3}) | {:.3} | {:.3} | {:.3} | {:.2} | {paper} |",
                p.target[0],
                p.target[1],
                p.reached[0],
                p.reached[1],
                p.ex,
                p.ey,
                p.abs_error,
                p.rel_error_pct
            );
        }
        let _ = writeln!(
            r,
            "| **max / mean** | | | | {:.3} / {:.3} | {:.2} / {:.2} | 2.30 / 1.92 |",
            n.summary.max_abs, n.summary.mean_abs, n.summary.max_rel_pct, n.summary.mean_rel_pct
        );
    }

    let chosen = &o.nets[o.chosen];
    let d = &o.dense;
    let _ = writeln!(
        r,
        "\n## Dense path check ({} run {}, a pose every {} units)\n",
        chosen.method.name().to_uppercase(),
        chosen.run,
        DENSE_STEP
    );
    let _ = writeln!(
        r,
        "{} poses checked; {} with a violation; {} violations in all; largest position error {:.3}.\n",
        d.points.len(),
        d.poses_with_violations,
        d.violations.len(),
        d.max_abs_error
    );
    if !d.violations.is_empty() {
        let _ = writeln!(r, "| position | rule |\n|---|---|");
        for (p, rule) in &d.violations {
            let _ = writeln!(r, "| ({:.2}, {:.2}) | {rule} |", p[0], p[1]);
        }
    }
    let _ = writeln!(r, "\n## Readjustment (exact positioning, paper 5.2)\n");
    let _ = writeln!(
        r,
        "| target | method | largest angle change (deg) | remaining error | feasible after |\n|---|---|---|---|---|"
    );
    for (p, a) in &o.readjusted {
        let feasible = if a.violations.is_empty() {
            "yes".to_string()
        } else {
            format!(
                "no: {}",
                a.violations
                    .iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        };
        let _ = writeln!(
            r,
            "| ({}, {}) | {} | {:.3} | {:.1e} | {feasible} |",
            p.target[0], p.target[1], a.method, a.max_change_deg, a.error
        );
    }
    let _ = writeln!(r, "\n## Figures\n");
    for f in [
        "tiles.png",
        "results.png",
        "generator.png",
        "arm.png",
        "arm.gif",
    ] {
        let _ = writeln!(r, "![{f}]({f})");
    }
    r
}
