//! `report.md`: what a run did, one function per section, in the order a reader wants it.

use super::{DENSE_STEP, PAPER_TABLE_I, RunOptions, RunOutcome};
use crate::generate::{Generated, TileState};
use crate::scenario::Scenario;
use std::fmt::Write as _;

/// Where the smoothing started, what it covered, its seams and what the path meets; every
/// tile that is not plainly kept in the first component, and why.
fn coverage_md(s: &Scenario, g: &Generated) -> String {
    let mut r = String::from("\n### Coverage\n\n");
    r += &start_md(g);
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
    let mut lines = g.chain_lines(&s.path);
    lines.extend(g.crossing_lines(&s.path));
    lines.extend(g.start_question.iter().map(|q| q.line()));
    if lines.is_empty() {
        let _ = writeln!(r, "The path crosses no seam and no unfilled tile.");
    }
    for line in lines {
        let _ = writeln!(r, "- **Warning:** {line}.");
    }
    r + &odd_tiles_md(g)
}

/// The start tile and, under `auto`, the runner-up.
fn start_md(g: &Generated) -> String {
    let mut r = String::new();
    let at = |t: usize| {
        let (c, row) = g.grid.col_row(t);
        format!("({c}, {row})")
    };
    if let Some(chain) = &g.chain {
        let (first, family) = match g.start_choice {
            Some(_) => ("the path's first", "the automatic start"),
            None => ("given by the scenario", "`auto`'s start"),
        };
        let _ = writeln!(
            r,
            "Start tile {}, {first}: the path's poses were chosen jointly along its {} tiles (one candidate per tile, consecutive ones compatible, summed fitness highest), through the family {family} grows; {} break(s), {} repair samples drawn.\n",
            at(g.start),
            chain.links.len(),
            chain.breaks.len(),
            chain.drawn
        );
        if g.start_seeded {
            let _ = writeln!(
                r,
                "The chain was not laid: the given start's tile was grown from the chain's pose there, which left fewer seams on the path.\n"
            );
        }
    }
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
    r
}

/// Every active tile that is not plainly kept in the first component, and why.
fn odd_tiles_md(g: &Generated) -> String {
    let mut r = String::new();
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
    let l = s.mean_link();
    format!(
        "Objective: the angles of the rows alone, then {e} more epochs on the angle residuals \
         (rad) plus the end-point residuals w (FK(net(x, y)) - (x, y)) / L with w = {w}, L = {l} \
         (the mean link length); the best run of each method is the one with the lowest E_D / \
         N, the mean squared residual of both kinds.",
        e = epochs
    )
}

/// The clearance term's sentence, empty when it is off.
fn clearance_line(s: &Scenario, opts: &RunOptions) -> String {
    if opts.position_weight == 0.0 {
        return String::new();
    }
    match crate::nn::clearance::ClearanceTerm::for_scenario(
        s,
        opts.clearance_weight,
        opts.clearance_margin,
    ) {
        None => String::new(),
        Some(c) => format!(
            " In those epochs the clearance term (weight {}, margin {}) adds c (margin - \
             clearance) wherever the network's pose at a row brings a link that close to an \
             obstacle, or, over one (or within a tile of it), drops the last link less.",
            c.weight, c.margin
        ),
    }
}

/// The whole report, section by section.
pub(super) fn report_md(s: &Scenario, o: &RunOutcome, opts: &RunOptions) -> String {
    let g = &o.generated;
    let mut r = String::new();
    let _ = writeln!(r, "# preselect run: `{}`\n", s.name);
    if !s.description.is_empty() {
        let _ = writeln!(r, "{}\n", markdown_text(&s.description));
    }
    r += &crate::generate::summary::GenerationSummary::of(g, s).markdown();
    r += &coverage_md(s, g);
    r += &stage_times_md(g, o);
    r += &training_md(s, o, opts);
    r += &path_errors_md(o);
    r += &dense_md(o);
    r += &readjustment_md(o);
    if let Some(a) = &o.area {
        r += &super::area::markdown(a);
    }
    r += &figures_md();
    r
}

fn stage_times_md(g: &Generated, o: &RunOutcome) -> String {
    let mut r = String::new();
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

    r
}

/// The objective and every run of every method.
fn training_md(s: &Scenario, o: &RunOutcome, opts: &RunOptions) -> String {
    let mut r = String::new();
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
        objective_line(s, opts.position_weight, opts.position_epochs) + &clearance_line(s, opts)
    );
    let _ = writeln!(
        r,
        "| method | run | epochs | final mse (rad²) | objective E_D/N | end-point rms | gamma | stop | end-point stage | seconds | max path error % |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|");
    for n in &o.nets {
        let stage = match &n.report.end_point_stage {
            None => "-",
            Some(v) if v.kept => "kept",
            Some(_) => "rejected",
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {:.4e} | {:.4e} | {:.3} | {} | {} | {stage} | {:.2} | {:.2} |",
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
    for n in &o.nets {
        if let Some(v) = n.report.end_point_stage.as_ref().filter(|v| !v.kept) {
            let _ = writeln!(
                r,
                "\n{} run {}: the angles-alone network was kept, because {}.",
                n.method,
                n.run,
                v.reason
                    .as_deref()
                    .unwrap_or("the end-point stage made it worse")
            );
        }
    }
    r += &choice_md(o);
    r
}

/// Which network the dense check and readjustment use, and why, where the methods' best
/// networks disagree on the path by more than 3x or on the dense poses that break a rule.
fn choice_md(o: &RunOutcome) -> String {
    let errors: Vec<(crate::nn::Method, f64)> = o
        .best
        .iter()
        .map(|&(m, i)| (m, o.nets[i].summary.max_rel_pct))
        .collect();
    let (lo, hi) = errors.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), e| {
        (lo.min(e.1), hi.max(e.1))
    });
    if errors.len() < 2 {
        return String::new();
    }
    let counts: Vec<usize> = o.dense_of_best.iter().map(|c| c.1).collect();
    let by_rules = counts.windows(2).any(|w| w[0] != w[1]);
    if hi <= 3.0 * lo && !by_rules {
        return String::new();
    }
    let chosen = &o.nets[o.chosen];
    if by_rules {
        let list: Vec<String> = o
            .dense_of_best
            .iter()
            .map(|&(i, c)| format!("{} {c}", o.nets[i].method.name().to_uppercase()))
            .collect();
        return format!(
            "\nThe best networks of the methods differ in the dense path's poses that break a rule ({}): `run` chose {} run {} for the dense check and the readjustment, because its poses break the fewest (then: the lowest path error).\n",
            list.join(", "),
            chosen.method.name().to_uppercase(),
            chosen.run
        );
    }
    let list: Vec<String> = errors
        .iter()
        .map(|(m, e)| format!("{} {e:.2} %", m.name().to_uppercase()))
        .collect();
    format!(
        "\nThe best networks of the methods miss the path by more than 3x apart ({}): `run` chose {} run {} for the dense check and the readjustment, because it misses the path least.\n",
        list.join(", "),
        chosen.method.name().to_uppercase(),
        chosen.run
    )
}

/// The table-I style path errors of the best network of each method.
fn path_errors_md(o: &RunOutcome) -> String {
    let mut r = String::new();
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

    r
}

fn dense_md(o: &RunOutcome) -> String {
    let mut r = String::new();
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
        "{} poses checked; {} with a violation; {} violations in all; largest position error {:.3}. \
         Off the path, at the end points of the {} dataset rows, the same network's poses break a rule at {}.\n",
        d.points.len(),
        d.poses_with_violations,
        d.violations.len(),
        d.max_abs_error,
        d.rows_checked,
        d.rows_with_violations
    );
    if d.at_obstructed > 0 {
        let _ = writeln!(
            r,
            "{} of the poses with a violation lie within two tiles of a path step whose rows cut an obstacle between them (the warning under Coverage): there the data, not the fit, is at fault.\n",
            d.at_obstructed
        );
    }
    if !d.violations.is_empty() {
        let _ = writeln!(r, "| position | rule |\n|---|---|");
        for (p, rule) in &d.violations {
            let _ = writeln!(r, "| ({:.2}, {:.2}) | {rule} |", p[0], p[1]);
        }
    }
    r
}

fn readjustment_md(o: &RunOutcome) -> String {
    let mut r = String::new();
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
    r
}

fn figures_md() -> String {
    let mut r = String::new();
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

/// `text` as plain Markdown text: HTML (a tag, an unclosed `<!--`) and the characters that
/// would start Markdown syntax are escaped, so a scenario's description shows as written.
fn markdown_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '\\' | '`' | '*' | '_' | '[' | ']' | '#' | '|' => {
                out.push('\\');
                out.push(c);
            }
            '\n' | '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod markdown_tests {
    use super::markdown_text;

    #[test]
    fn html_and_markdown_in_a_description_show_as_text() {
        let t = markdown_text("<b>x</b> <!-- & *y* [l](u) `c`\n# h");
        assert_eq!(
            t,
            "&lt;b&gt;x&lt;/b&gt; &lt;!-- &amp; \\*y\\* \\[l\\](u) \\`c\\` \\# h"
        );
        assert!(!t.contains('<') && !t.contains('\n'));
    }
}
