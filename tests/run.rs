//! `preselect run` end to end on a small scenario, and its bad-input cases.

mod common;
use common::{assert_refused, bin, show};

use std::path::Path;
use std::process::Output;

/// obstacle-refined with small pools: the whole method in a couple of seconds.
fn small_scenario(dir: &Path) -> std::path::PathBuf {
    let text = show("obstacle-refined")
        .replace("pool = 5000", "pool = 400")
        .replace("per_tile = 20000", "per_tile = 3000");
    let f = dir.join("small.toml");
    std::fs::write(&f, text).unwrap();
    f
}

fn run(args: &[&str], scenario: &Path, out: &Path) -> Output {
    bin()
        .arg("run")
        .args(args)
        .arg("--scenario")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn run_writes_every_output_and_a_readable_report() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let out_dir = dir.path().join("out");
    let out = run(
        &[
            "--quiet",
            "--backend",
            "cpu",
            "--runs",
            "2",
            "--epochs",
            "60",
        ],
        &scenario,
        &out_dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut names: Vec<String> = std::fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let want = [
        ".preselect-manifest.json",
        "arm.gif",
        "arm.png",
        "best-br.json",
        "best-lm.json",
        "dataset.csv",
        "generator.png",
        "net-br-1.json",
        "net-br-2.json",
        "net-lm-1.json",
        "net-lm-2.json",
        "pools.csv",
        "report.md",
        "results.png",
        "seams.csv",
        "summary.json",
        "tiles.png",
        "training.csv",
        "viewer.html",
    ];
    assert_eq!(names, want, "exactly these files, no temporaries");
    // The manifest by which preselect knows the folder as its own lists every other file.
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join(".preselect-manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(manifest["written_by"], "preselect");
    let listed: Vec<&str> = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        listed,
        want[1..],
        "the manifest lists every file but itself"
    );
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    for section in [
        "## Generation",
        "| executor | cpu",
        "samples drawn",
        "feasible",
        "survival",
        "| rows | ",
        "### Coverage",
        "component(s)",
        "### Stage times",
        "## Training",
        "## Path errors, best BR network",
        "## Path errors, best LM network",
        "paper rel %",
        "## Dense path check",
        "## Readjustment",
    ] {
        assert!(
            report.contains(section),
            "report.md lacks {section:?}:\n{report}"
        );
    }
    // The 13 path points each appear in the readjustment table with an error <= 1e-5.
    let readjust = report.split("## Readjustment").nth(1).unwrap();
    let rows: Vec<&str> = readjust.lines().filter(|l| l.starts_with("| (")).collect();
    assert_eq!(rows.len(), 13);
    for r in rows {
        let err: f64 = r.split('|').nth(4).unwrap().trim().parse().unwrap();
        assert!(err <= 1e-5, "remaining error in {r}");
    }
    // The best network is a copy of the run with the lowest training objective, recomputed
    // here from every run's own file.
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("best-br.json")).unwrap())
            .unwrap();
    let run = best["training"]["run"].as_u64().unwrap();
    let lowest = (1..=2u64)
        .map(|r| {
            let text = std::fs::read_to_string(out_dir.join(format!("net-br-{r}.json"))).unwrap();
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            (
                v["training"]["objective"].as_f64().expect("an objective"),
                r,
            )
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap();
    assert_eq!(
        run, lowest.1,
        "best-br.json is run {run}; the lowest objective is {lowest:?}"
    );
    let same = std::fs::read(out_dir.join(format!("net-br-{run}.json"))).unwrap();
    assert_eq!(std::fs::read(out_dir.join("best-br.json")).unwrap(), same);
}

#[test]
fn a_scenario_with_an_error_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, show("obstacle").replace("tile = 10.0", "tile = -1.0")).unwrap();
    let out_dir = dir.path().join("out");
    let out = run(&["--quiet"], &f, &out_dir);
    assert_refused(&out, &["area.tile"]);
    assert!(!out_dir.exists());
}

#[test]
fn an_unwritable_output_folder_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, b"").unwrap();
    let out = run(&["--quiet"], Path::new("obstacle"), &blocker.join("out"));
    assert_refused(&out, &["cannot create output folder"]);
}

#[test]
fn a_network_for_another_arm_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // A 6-link arm's dataset and network.
    let six = show("obstacle")
        .replace(
            "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
            "links = [30.0, 30.0, 30.0, 30.0, 30.0, 30.0]",
        )
        .replace("pool = 5000", "pool = 200");
    let f = dir.path().join("six.toml");
    std::fs::write(&f, six).unwrap();
    let g = bin()
        .args(["generate", "-q", "--backend", "cpu", "--scenario"])
        .arg(&f)
        .arg("--out")
        .arg(dir.path().join("gen"))
        .output()
        .unwrap();
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    let t = bin()
        .args([
            "train", "--quiet", "--runs", "1", "--epochs", "5", "--hidden", "4", "--data",
        ])
        .arg(dir.path().join("gen/dataset.csv"))
        .arg("--out")
        .arg(dir.path().join("nets"))
        .output()
        .unwrap();
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let out_dir = dir.path().join("eval");
    let e = bin()
        .args(["eval", "--scenario", "obstacle-refined", "--net"])
        .arg(dir.path().join("nets/net-br-1.json"))
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_refused(&e, &["6 outputs"]);
    assert!(!out_dir.join("eval.csv").exists());
}

/// The numbers of `run`'s "dense path: N poses, K with a violation (A of B at the dataset
/// rows)" line.
fn dense_line(stdout: &str) -> [usize; 4] {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("dense path: "))
        .unwrap_or_else(|| panic!("no dense path line in {stdout}"));
    let numbers: Vec<usize> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .take(4)
        .map(|w| w.parse().unwrap())
        .collect();
    numbers.try_into().unwrap()
}

/// The coverage scenario with an obstacle in the middle, as shipped, over three seeds:
/// `run`'s defaults, training seed 4 and sampling seed 2 (issues 10, 11 and 22), one test
/// each so that they run side by side. The path crosses no seam at any of them. The chosen
/// network's dense poses along it are all feasible at the defaults, and at most 6 of the 59
/// break a rule at the other seeds (the bound docs/design.md states: 1 at training
/// seeds 4 to 6, 6 at sampling seed 2, all left of the obstacle near the path's start); its
/// poses at the dataset rows mostly feasible (718 of 2030 break a rule without the
/// clearance term, 177 with it at the defaults, under a fifth at the other seeds). What
/// holds at every seed is the solver's: each dense point of the path gets an exact pose
/// that breaks no rule.
///
/// `run` of mid-obstacle with `seeds`: at most `bound` dense poses with a violation, fewer
/// than 1/`k` of the rows with one.
fn mid_obstacle_at(seeds: &[&str], bound: usize, k: usize) {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args([
            "run",
            "-q",
            "--scenario",
            "mid-obstacle",
            "--backend",
            "cpu",
        ])
        .args(["--area-targets", "0"])
        .args(seeds)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let [poses, violating, bad_rows, rows] = dense_line(&stdout);
    assert_eq!(poses, 59, "{seeds:?}: {stdout}");
    assert!(
        violating <= bound,
        "{seeds:?}: {violating} of {poses}: {stdout}"
    );
    assert_eq!(rows, 2030);
    assert!(
        bad_rows * k < rows,
        "{seeds:?}: {bad_rows} of {rows} dataset rows: {stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["path_crosses_seam"], false, "{seeds:?}");
    assert_eq!(summary["coverage_pct"], 100.0, "{seeds:?}");
    let path: Vec<String> = summary["scenario"]["path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| format!("{},{}", p[0], p[1]))
        .collect();
    let solved = bin()
        .args(["solve", "--quiet", "--step", "2", "--run"])
        .arg(dir.path())
        .args(["--path", &path.join(" ")])
        .output()
        .unwrap();
    assert!(solved.status.success());
    let answers = String::from_utf8(solved.stdout).unwrap();
    let statuses: Vec<&str> = answers
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap())
        .collect();
    assert!(statuses.len() >= poses, "{}", statuses.len());
    assert!(
        statuses.iter().all(|s| *s == "exact"),
        "{seeds:?}: {statuses:?}"
    );
}

#[test]
fn mid_obstacle_at_the_defaults_keeps_the_dense_path_feasible() {
    mid_obstacle_at(&[], 0, 8);
}

#[test]
fn mid_obstacle_at_training_seed_4_keeps_the_dense_path_nearly_feasible() {
    mid_obstacle_at(&["--train-seed", "4"], 6, 5);
}

#[test]
fn mid_obstacle_at_sampling_seed_2_keeps_the_dense_path_nearly_feasible() {
    mid_obstacle_at(&["--seed", "2"], 6, 5);
}

/// The clearance options are refused before any work; its default follows the end-point
/// term, which it needs, so `--position-weight 0` alone is not refused.
#[test]
fn clearance_options_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let f = small_scenario(dir.path());
    let out_dir = dir.path().join("out");
    let out = run(
        &["-q", "--position-weight", "0", "--clearance-weight", "5"],
        &f,
        &out_dir,
    );
    assert_refused(
        &out,
        &["--clearance-weight 5: needs an end-point weight > 0"],
    );
    let out = run(&["-q", "--clearance-margin", "-1"], &f, &out_dir);
    assert_refused(
        &out,
        &["--clearance-margin -1: must be a finite length > 0"],
    );
    let out = run(&["-q", "--clearance-weight", "inf"], &f, &out_dir);
    assert_refused(
        &out,
        &["--clearance-weight inf: must be a number in [0, 1000]"],
    );
    assert!(!out_dir.exists());
    let out = run(
        &[
            "-q",
            "--position-weight",
            "0",
            "--runs",
            "1",
            "--methods",
            "br",
        ],
        &f,
        &out_dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (_, info) = preselect::nn::json::load(&out_dir.join("best-br.json")).unwrap();
    assert_eq!((info.position_weight, info.clearance_weight), (0.0, 0.0));
}

/// The largest path error of the best network of `method` ("br", "lm"), from stdout.
fn best_path_error(stdout: &str, method: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(&format!("best {method}: ")))
        .unwrap_or_else(|| panic!("no best {method} line: {stdout}"));
    let max = line.split("path error max ").nth(1).unwrap();
    max.split(' ').next().unwrap().parse().unwrap()
}

/// Our own 10-link arm (links of 15, limits of 90 degrees) started, as a user would, at
/// the path's first point, left of a floating rectangle: the path's poses are chosen
/// jointly all the same, through the family `auto` would start, the start tile is grown
/// from the chain's pose there (its best row), the path crosses no seam, and both networks
/// are within table I's 2.30 %. Before, the given start took the joint choice away: the
/// path crossed a seam and the best BR network missed it by 5.65 %.
#[test]
fn a_start_at_the_paths_first_point_gets_the_joint_chain() {
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenarios/ten-link-first-point.toml"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        &[
            "-q",
            "--runs",
            "1",
            "--area-targets",
            "0",
            "--backend",
            "cpu",
        ],
        Path::new(scenario),
        dir.path(),
    );
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["path_crosses_seam"], false, "{stderr}");
    let start = &summary["start"];
    let tile = (
        start["tile_col"].as_u64().unwrap(),
        start["tile_row"].as_u64().unwrap(),
    );
    assert_eq!(tile, (10, 4), "the given start's tile, (-40, 40)");
    assert!(start["auto"].is_null());
    // Growth from the chain's pose in the start tile crossed no seam, so the chain gave
    // the start its pose and was not laid.
    assert_eq!(start["seeded_from_chain"], true);
    let chain = &start["chain"];
    assert_eq!(chain["breaks"].as_array().unwrap().len(), 0, "{chain}");
    let pose: Vec<f32> = chain["tiles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| {
            (
                l["tile_col"].as_u64().unwrap(),
                l["tile_row"].as_u64().unwrap(),
            ) == tile
        })
        .expect("the chain passes through the start tile")["pose"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(pose.len(), 10);
    let data = std::fs::read_to_string(dir.path().join("dataset.csv")).unwrap();
    let first: Vec<f32> = data
        .lines()
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|f| f[0] == "10" && f[1] == "4")
        .unwrap()[4..14]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first, pose, "the start tile's best row is the chain's pose");
    for method in ["br", "lm"] {
        let e = best_path_error(&stdout, method);
        assert!(e <= 2.30, "best {method}: {e} %: {stdout}");
    }
    assert!(
        stdout.contains(
            "start tile: (10, 4), given by the scenario, grown from the pose the path's chain chose there (chosen jointly along 24 tiles"
        ),
        "{stdout}"
    );
    assert!(
        stdout.contains("generation stopped: every pool full"),
        "{stdout}"
    );
    assert_eq!(dense_line(&stdout)[1], 0, "{stdout}");
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("| generation stopped | every pool full; "));
    assert_eq!(summary["stop"]["reason"], "pools_full");
    // What the start still changes, off the path, is questioned: stderr, report.md and
    // summary.json agree, and say what the chain did on the path.
    let line = stderr
        .lines()
        .find(|l| l.starts_with("warning: the scenario's start (-40, 40) (tile (10, 4)): "))
        .unwrap_or_else(|| panic!("no question: {stderr}"));
    assert!(
        line.contains("the path's poses were chosen jointly along 24 tiles (0 break(s); the start grown from the chain's pose there), and the path crosses 0 seam(s)"),
        "{line}"
    );
    assert!(report.contains(line.trim_start_matches("warning: ")));
    let q = &start["question"];
    assert_eq!(q["data"]["components"], summary["components"]);
    assert_eq!(q["data"]["path_seams"], 0);
    assert!(q["data"]["off_path_seams"].as_u64() <= summary["seams"].as_u64());
    let (mine, auto) = (
        q["first_component"].as_u64().unwrap(),
        q["auto_first_component"].as_u64().unwrap(),
    );
    assert!(mine < auto, "{q}");
    assert!(
        line.contains(&format!("holds {mine} tiles, where")),
        "{line}"
    );
    assert!(
        line.ends_with(&format!("whose first component holds {auto}")),
        "{line}"
    );
}

/// Wrap, as shipped: the path's steps whose rows cut the pentagon between them are named on
/// stderr and in report.md, and the dense poses that break a rule near them (within two
/// tiles) are counted, recomputed here from report.md's table and summary.json's tiles. And
/// the issue's target: no such step, and no dense pose of the chosen network breaks a rule
/// (3 of 81 did, all at the step (18, 3) -> (17, 3), before the chain kept to one family
/// and was lifted off the pentagon).
/// `run` on `scenario` (with `extra`): every step summary.json calls obstructed is named in
/// the warnings and in report.md, and the dense line and the report count the dense poses
/// within two tiles of one, recomputed here from report.md's rows. Returns the steps and
/// the dense line.
fn obstructed_steps_are_named(
    scenario: &str,
    extra: &[&str],
) -> (Vec<[(usize, usize); 2]>, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["run", "--scenario", scenario, "--backend", "cpu"])
        .args(extra)
        .args(["--area-targets", "0", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let tile = |t: &serde_json::Value| {
        let u = |f: &str| t[f].as_u64().unwrap() as usize;
        (u("tile_col"), u("tile_row"))
    };
    let steps: Vec<[(usize, usize); 2]> = summary["path_crossings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == "obstructed")
        .map(|c| [tile(&c["from"]), tile(&c["to"])])
        .collect();
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    for [a, b] in &steps {
        let named = format!("tiles ({}, {}) and ({}, {})", a.0, a.1, b.0, b.1);
        assert!(stderr.contains(&named), "{named} not warned: {stderr}");
        assert!(report.contains(&named), "{named} not in report.md");
    }
    // The area's grid, from the scenario in summary.json.
    let area = &summary["scenario"]["area"];
    let (x0, y0, w) = (
        area["x"][0].as_f64().unwrap(),
        area["y"][0].as_f64().unwrap(),
        area["tile"].as_f64().unwrap(),
    );
    let dense = report.split("## Dense path check").nth(1).unwrap();
    let dense = dense.split("\n## ").next().unwrap();
    let mut near = std::collections::BTreeSet::new();
    for row in dense.lines().filter(|l| l.starts_with("| (")) {
        let xy: Vec<f64> = row[3..row.find(')').unwrap()]
            .split(", ")
            .map(|v| v.parse().unwrap())
            .collect();
        let (c, r) = (((xy[0] - x0) / w) as usize, ((xy[1] - y0) / w) as usize);
        let close = steps
            .iter()
            .flatten()
            .any(|&(sc, sr)| c.abs_diff(sc).max(r.abs_diff(sr)) <= 2);
        if close {
            near.insert(row[..row.find(')').unwrap()].to_string());
        }
    }
    let line = stdout
        .lines()
        .find(|l| l.starts_with("dense path: "))
        .unwrap();
    if near.is_empty() {
        assert!(!line.contains("obstruct"), "{line}");
    } else {
        let said = format!(
            ", {} of the poses at a step the path's rows obstruct",
            near.len()
        );
        assert!(line.contains(&said), "{line}: want {said}");
        assert!(
            dense.contains(&format!(
                "{} of the poses with a violation lie within two tiles",
                near.len()
            )),
            "{dense}"
        );
    }
    (steps, line.to_string())
}

/// Wrap's path: no step of its rows cuts the pentagon, and the chosen network's dense poses
/// have no violation.
#[test]
fn wrap_names_the_steps_where_its_rows_cut_the_obstacle() {
    let (steps, line) = obstructed_steps_are_named("wrap", &[]);
    assert!(steps.is_empty(), "obstructed steps: {steps:?}");
    assert!(
        line.contains(" poses, 0 with a violation"),
        "wrap's chosen network: {line}"
    );
}

/// Our own scenario, wrap with pools of 200: too few poses for a joinable one at every step,
/// so a step of the path's rows cuts the pentagon. It is named (segment and tiles) on stderr
/// and in report.md, and the dense poses near it are counted and attributed to the data.
#[test]
fn an_obstructed_step_is_named_and_its_poses_counted() {
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenarios/wrap-small-pools.toml"
    );
    let (steps, line) = obstructed_steps_are_named(scenario, &["--runs", "1", "--methods", "br"]);
    assert!(!steps.is_empty(), "no obstructed step: {line}");
    assert!(
        line.contains("at a step the path's rows obstruct"),
        "{line}"
    );
}
