//! The trained network as a solver (`preselect::solve`, `preselect solve`): every exact answer
//! recomputed here, statuses at the edges, continuity along paths, and the command's files.
//! Two run folders, made once: the paper's obstacle-refined and our own three-sides (a
//! rectangle floating above the base, path around it), both with small pools.

mod common;
use common::{assert_refused, bin, show};

use preselect::check::{Checker, Rule};
use preselect::solve::area::random_targets;
use preselect::solve::{
    CONTINUITY_DEG_PER_UNIT, PathSolution, SeamReason, SolveOptions, Solver, Status, Step, densify,
};
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::sync::OnceLock;

/// `preselect run` of `scenario` (TOML text) with small pools and one BR network.
fn make_run(name: &str, scenario: &str) -> PathBuf {
    // Cargo's scratch folder for integration tests: replaced on each run, never left in /tmp.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("solve-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = scenario
        .replace("pool = 5000", "pool = 400")
        .replace("per_tile = 20000", "per_tile = 3000");
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = bin()
        .args(["run", "--quiet", "--backend", "cpu", "--runs", "1"])
        .args([
            "--methods",
            "br",
            "--epochs",
            "300",
            "--area-targets",
            "300",
        ])
        .arg("--scenario")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("run"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("run")
}

fn paper_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| make_run("paper", &show("obstacle-refined")))
}

fn own_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenarios/three-sides.toml"),
        )
        .unwrap();
        make_run("three-sides", &text)
    })
}

fn solver(dir: &Path) -> Solver {
    Solver::from_run(dir, SolveOptions::default()).unwrap()
}

/// Forward kinematics written out here, apart from the library's.
fn end_point(links: &[f64], beta: &[f64]) -> [f64; 2] {
    let mut angle = 0.0;
    let mut p = [0.0, 0.0];
    for (l, b) in links.iter().zip(beta) {
        angle += b;
        p[0] += l * angle.cos();
        p[1] += l * angle.sin();
    }
    p
}

/// Over random targets of the covered area: at least 99 % exact, and each exact answer
/// reaches its target within 1e-9 by an FK of this file and breaks no rule.
fn exact_answers_hold(dir: &Path) {
    let solver = solver(dir);
    let s = solver.scenario().clone();
    let checker = Checker::new(&s);
    let targets = random_targets(&solver, 1500, 7);
    assert_eq!(targets.len(), 1500);
    let answers = solver.solve(&targets);
    let mut exact = 0;
    for (t, a) in targets.iter().zip(&answers) {
        assert_eq!(a.target, *t, "answers come in the targets' order");
        if a.status != Status::Exact {
            continue;
        }
        exact += 1;
        let e = end_point(&s.arm.links, &a.pose);
        let miss = (e[0] - t[0]).hypot(e[1] - t[1]);
        assert!(miss < 1e-9, "{t:?}: exact, but misses by {miss}");
        assert!(a.violations.is_empty());
        assert!(checker.violations(&a.pose).is_empty(), "{t:?}");
        assert!(a.method.is_some());
    }
    assert!(
        exact as f64 >= 0.99 * targets.len() as f64,
        "{}: only {exact} of {} exact",
        s.name,
        targets.len()
    );
}

#[test]
fn every_exact_answer_is_exact_and_feasible_on_the_papers_scenario() {
    exact_answers_hold(paper_run());
}

#[test]
fn every_exact_answer_is_exact_and_feasible_on_our_own_scenario() {
    exact_answers_hold(own_run());
}

/// Answers depend on the target and the seed only: not on the order, the batch or the
/// threads.
#[test]
fn answers_do_not_depend_on_order_or_threads() {
    let solver = solver(own_run());
    let targets = random_targets(&solver, 400, 3);
    let forward = solver.solve(&targets);
    let mut reversed: Vec<[f64; 2]> = targets.clone();
    reversed.reverse();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut backward = pool.install(|| solver.solve(&reversed));
    backward.reverse();
    assert_eq!(forward, backward);
    let one: Vec<_> = targets.iter().map(|&t| solver.solve_one(t)).collect();
    assert_eq!(forward, one);
}

/// Inside the obstacle a network has no rows to fit, and one may put every joint at its limit
/// there (an LM network on obstacle-refined did: plain steps from it could not move, and
/// 1232 of 2000 targets inside ended 110 units short). A network whose output biases push
/// every joint to a limit, alternately, stands for it: each target inside is still reached
/// exactly (recomputed here) and reported exact but infeasible, the obstacle broken.
#[test]
fn inside_the_obstacle_a_network_at_its_limits_still_gets_exact_poses() {
    let paper = solver(paper_run());
    let s = paper.scenario().clone();
    let mut net = paper.network().clone();
    let mut p = net.params();
    let (h, n) = (net.hidden(), net.outputs());
    for k in 0..n {
        p[3 * h + k * (h + 1) + h] = if k % 2 == 0 { -1e3 } else { 1e3 };
    }
    net.set_params(&p);
    let limits = s.limits_rad();
    let data = preselect::nn::Dataset::read(&paper_run().join("dataset.csv")).unwrap();
    let solver = Solver::new(net, s.clone(), Some(&data), SolveOptions::default()).unwrap();
    let mut k = 0u64;
    for i in 0..15 {
        for j in 0..20 {
            let target = [11.0 + 38.0 * i as f64 / 14.0, 21.0 + 48.0 * j as f64 / 19.0];
            assert!(solver.inside_obstacle(target));
            let pose = solver.network_pose(target);
            assert!(
                pose.iter()
                    .zip(&limits)
                    .all(|(b, l)| (b.abs() - l).abs() < 1e-12)
            );
            let a = solver.solve_one(target);
            assert_eq!(a.status, Status::ExactButInfeasible, "{target:?}: {a:?}");
            let e = end_point(&s.arm.links, &a.pose);
            assert!(
                (e[0] - target[0]).hypot(e[1] - target[1]) < 1e-9,
                "{target:?}"
            );
            assert!(
                a.pose
                    .iter()
                    .zip(&limits)
                    .all(|(b, l)| b.abs() <= l + 1e-12)
            );
            assert!(
                a.violations
                    .iter()
                    .any(|r| matches!(r, Rule::Obstacle { .. })),
                "{target:?}: {:?}",
                a.violations
            );
            k += (a.method == Some(Step::Restart)) as u64;
        }
    }
    assert!(k > 0, "some targets need the restarts");
}

#[test]
fn statuses_at_the_edges() {
    let solver = solver(paper_run());
    let s = solver.scenario().clone();
    let reach: f64 = s.arm.links.iter().sum();
    // Beyond the reach of the arm.
    let far = solver.solve_one([reach + 1.0, 30.0]);
    assert_eq!(far.status, Status::Unreachable);
    assert_eq!(far.method, None);
    // Inside the obstacle (x in [10, 50], y in [20, 70]): reached exactly, F3 broken.
    let inside = solver.solve_one([30.0, 40.0]);
    assert_eq!(inside.status, Status::ExactButInfeasible);
    let e = end_point(&s.arm.links, &inside.pose);
    assert!((e[0] - 30.0).hypot(e[1] - 40.0) < 1e-9);
    assert!(
        inside
            .violations
            .iter()
            .any(|r| matches!(r, Rule::Obstacle { .. })),
        "{:?}",
        inside.violations
    );
    // In the area but outside its active tiles (x beyond 50): no pose sought.
    let outside = solver.solve_one([70.0, 60.0]);
    assert_eq!(outside.status, Status::OutsideCoveredArea);
    assert_eq!(outside.pose, outside.network);
    // In a covered tile: exact.
    assert_eq!(solver.solve_one([0.0, 80.0]).status, Status::Exact);
}

/// Every step above the continuity bound lies in a reported seam, each naming the segment
/// its first point lies on.
fn no_silent_jump(p: &PathSolution, polyline: &[[f64; 2]], step: f64) {
    let points = densify(polyline, step);
    assert_eq!(points.len(), p.points.len());
    for (i, (pt, (segment, target))) in p.points.iter().zip(&points).enumerate() {
        assert_eq!(pt.segment, *segment);
        assert_eq!(pt.solution.target, *target);
        let bound = CONTINUITY_DEG_PER_UNIT * pt.spacing;
        if i > 0 && pt.step_deg > bound + 1e-9 {
            assert!(
                p.seams.iter().any(|s| s.contains(i)),
                "point {i}: a step of {} deg, bound {bound}, in no seam",
                pt.step_deg
            );
        }
    }
    for s in &p.seams {
        assert_eq!(s.segment, points[s.point].0);
        assert_eq!(s.target, points[s.point].1);
    }
}

#[test]
fn a_path_that_crosses_no_seam_turns_no_joint_more_than_two_degrees_per_half_unit() {
    for dir in [paper_run(), own_run()] {
        let solver = solver(dir);
        let path = solver.scenario().path.clone();
        let p = solver.solve_path(&path, 0.5).unwrap();
        no_silent_jump(&p, &path, 0.5);
        assert_eq!(p.failures(), 0, "{}", solver.scenario().name);
        assert!(
            p.seams.is_empty(),
            "{}: {:?}",
            solver.scenario().name,
            p.seams
        );
        for (i, pt) in p.points.iter().enumerate().skip(1) {
            assert!(
                pt.step_deg <= 2.0 * pt.spacing / 0.5 + 1e-9,
                "{}: point {i} turns {} deg over {}",
                solver.scenario().name,
                pt.step_deg,
                pt.spacing
            );
            assert!(pt.spacing <= 0.5 + 1e-12);
        }
        // Warm-started from the previous pose, not solved afresh.
        let warm = p
            .points
            .iter()
            .filter(|x| x.solution.method == Some(Step::WarmStart))
            .count();
        assert!(warm >= p.points.len() - 1, "{warm} of {}", p.points.len());
    }
}

/// A path through the obstacle (x in [10, 50], y in [20, 70]) and out over it: the points
/// inside cannot be feasible, and where the path comes out the walk starts afresh, a seam
/// named with its segment.
#[test]
fn a_path_through_the_obstacle_fails_inside_and_reports_where_it_starts_again() {
    let solver = solver(paper_run());
    let path = [[0.0, 40.0], [30.0, 40.0], [30.0, 78.0]];
    let p = solver.solve_path(&path, 0.5).unwrap();
    no_silent_jump(&p, &path, 0.5);
    let inside = p
        .points
        .iter()
        .filter(|x| solver.inside_obstacle(x.solution.target))
        .count();
    assert!(inside > 40);
    assert_eq!(
        p.failures(),
        inside,
        "exactly the points in the obstacle fail"
    );
    for x in p
        .points
        .iter()
        .filter(|x| solver.inside_obstacle(x.solution.target))
    {
        assert_eq!(x.solution.status, Status::ExactButInfeasible);
    }
    let exit = p
        .points
        .iter()
        .position(|x| x.solution.target[1] > 70.0 && x.solution.is_success())
        .expect("exact again over the obstacle");
    assert_eq!(p.points[exit].segment, 2);
    assert!(
        p.seams
            .iter()
            .any(|s| s.contains(exit) && s.reason == SeamReason::NoPrevious),
        "no seam where the walk starts again: {:?}",
        p.seams
    );
}

#[test]
fn a_solver_without_rows_covers_the_active_tiles_within_reach() {
    let dir = paper_run();
    let s = solver(dir).scenario().clone();
    let (net, _) = preselect::nn::json::load(&dir.join("best-br.json")).unwrap();
    let bare = Solver::new(net, s, None, SolveOptions::default()).unwrap();
    let covered = bare.covered().iter().filter(|&&c| c).count();
    assert_eq!(covered, bare.grid().active_count());
    assert_eq!(bare.solve_one([0.0, 80.0]).status, Status::Exact);
}

fn solve_cli(args: &[&str], stdin: Option<&str>) -> Output {
    let mut cmd = bin();
    cmd.arg("solve").args(args);
    cmd.stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap();
    {
        use std::io::Write;
        let mut input = child.stdin.take().unwrap();
        if let Some(text) = stdin {
            input.write_all(text.as_bytes()).unwrap();
        }
    }
    child.wait_with_output().unwrap()
}

fn rows(csv_text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_reader(csv_text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            header
                .iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn the_command_answers_each_target_in_order() {
    let run = paper_run();
    let run_arg = run.to_str().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let targets = tmp.path().join("targets.csv");
    let points = [
        [0.0, 40.0],
        [-20.0, 70.0],
        [500.0, 0.0],
        [30.0, 40.0],
        [-35.5, 62.25],
    ];
    let mut text = String::from("id,x,y\n");
    for (i, p) in points.iter().enumerate() {
        text += &format!("{i},{},{}\n", p[0], p[1]);
    }
    std::fs::write(&targets, &text).unwrap();
    let out_file = tmp.path().join("answers.csv");
    let out = solve_cli(
        &[
            "--run",
            run_arg,
            "--targets",
            targets.to_str().unwrap(),
            "--out",
            out_file.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("solved 5 targets"), "{stderr}");
    assert!(stderr.contains("exact 3"), "{stderr}");
    let answers = rows(&std::fs::read_to_string(&out_file).unwrap());
    assert_eq!(answers.len(), points.len());
    let s = solver(run).scenario().clone();
    for (p, a) in points.iter().zip(&answers) {
        assert_eq!(a["x"].parse::<f64>().unwrap(), p[0]);
        assert_eq!(a["y"].parse::<f64>().unwrap(), p[1]);
        let beta: Vec<f64> = (1..=s.n_links())
            .map(|i| a[&format!("beta_{i}")].parse().unwrap())
            .collect();
        if a["status"] == "exact" {
            let e = end_point(&s.arm.links, &beta);
            assert!((e[0] - p[0]).hypot(e[1] - p[1]) < 1e-9, "{a:?}");
            assert!(a["violations"].is_empty());
        }
    }
    let statuses: Vec<&str> = answers.iter().map(|a| a["status"].as_str()).collect();
    assert_eq!(statuses[2], "unreachable");
    assert_eq!(statuses[3], "exact-but-infeasible");
    assert!(answers[3]["violations"].contains("obstacle:"));
    // The same targets from stdin, answers on stdout: the same bytes.
    let piped = solve_cli(
        &["--run", run_arg, "--targets", "-", "--quiet"],
        Some(&text),
    );
    assert!(piped.status.success());
    assert!(piped.stderr.is_empty(), "--quiet");
    assert_eq!(piped.stdout, std::fs::read(&out_file).unwrap());
}

#[test]
fn the_command_walks_a_path() {
    let run = paper_run();
    let out = solve_cli(
        &[
            "--run",
            run.to_str().unwrap(),
            "--path",
            "-20,70 -20,80 0,80",
            "--step",
            "0.5",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answers = rows(&String::from_utf8(out.stdout).unwrap());
    assert_eq!(
        answers.len(),
        densify(&[[-20.0, 70.0], [-20.0, 80.0], [0.0, 80.0]], 0.5).len()
    );
    assert_eq!(answers[0]["segment"], "1");
    assert_eq!(answers.last().unwrap()["segment"], "2");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("path points") && stderr.contains("largest joint step"),
        "{stderr}"
    );
}

/// One line on stderr naming the file, the line and the value; exit 2; nothing written.
#[test]
fn bad_input_is_refused_in_one_line() {
    let run = paper_run();
    let run_arg = run.to_str().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.csv");
    std::fs::write(&bad, "x,y\n1,2\n3,oops\n").unwrap();
    let out_file = tmp.path().join("answers.csv");
    let cases: Vec<(Vec<&str>, Option<&str>, &str)> = vec![
        (
            vec!["--targets", bad.to_str().unwrap()],
            None,
            "bad.csv line 3: column y: `oops` is not a finite number",
        ),
        (
            vec!["--targets", "-"],
            Some("a,b\n1,2\n"),
            "stdin line 1: the header must name columns x and y",
        ),
        (vec!["--targets", "-"], Some("x,y\n"), "no targets"),
        (
            vec!["--path", "1,2 3"],
            None,
            "--path point 2 `3`: expected x,y",
        ),
        (vec!["--path", "1,2", "--step", "0"], None, "--step 0"),
        (vec![], None, "give --targets FILE.csv"),
    ];
    for (args, stdin, want) in cases {
        let mut all = vec!["--run", run_arg, "--out", out_file.to_str().unwrap()];
        all.extend(args);
        let out = solve_cli(&all, stdin);
        assert_refused(&out, &[want]);
        assert!(!out_file.exists(), "nothing written on bad input");
    }
    let out = solve_cli(
        &["--run", tmp.path().to_str().unwrap(), "--path", "0,80"],
        None,
    );
    assert_refused(&out, &["is not a run folder"]);
}

/// `run` writes the area section: report.md's table and summary.json's counts agree with a
/// solver built from the folder.
#[test]
fn run_measures_the_area() {
    let run = paper_run();
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(report.contains("## The network as a solver, over the covered area"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let area = &summary["area"];
    assert_eq!(area["targets"], 300);
    let solver = solver(run);
    let targets = random_targets(&solver, 300, area["seed"].as_u64().unwrap());
    let exact = solver
        .solve(&targets)
        .iter()
        .filter(|a| a.is_success())
        .count();
    assert_eq!(area["solver"]["success"].as_u64().unwrap() as usize, exact);
    assert!(run.join(area["network_file"].as_str().unwrap()).is_file());
    for key in ["network", "solver", "cold", "restarts"] {
        assert!(
            area[key]["targets_per_second"].as_f64().unwrap() > 0.0,
            "{key}"
        );
    }
}
