//! The hardening catalogue, third round (issue 33), its input items: counts and magnitudes
//! bounded before any work, rows outside the grid, duplicate columns, short numbers in
//! refusals and per-tile warnings cut. Each test failed before its fix.

mod common;
use common::{assert_refused, bin, show, training_info};

use preselect::nn::json;
use preselect::nn::{Mlp, Scaling};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// An untrained network for `free` (7 links): the solver starts from it, which is enough for
/// refusals made before any work.
fn free_net(dir: &Path) -> PathBuf {
    let scaling = |lo: f64, hi: f64, n| Scaling {
        min: vec![lo; n],
        max: vec![hi; n],
    };
    let net = Mlp::nguyen_widrow(5, scaling(-90.0, 120.0, 2), scaling(-1.0, 1.0, 7), 1);
    let info = training_info("br");
    let file = dir.join("net.json");
    json::save(&file, &net, info).unwrap();
    file
}

/// `preselect solve` with `free_net` on `free`, at most `mib` MiB of address space (so
/// that an unbounded allocation aborts at once instead of filling the machine) and two
/// threads (each thread's malloc arena counts against it).
fn solve(dir: &Path, mib: u64, args: &[&str]) -> Output {
    let net = free_net(dir);
    let mut line = format!(
        "ulimit -v {} && exec \"$0\" solve -q --threads 2 --net \"$1\" --scenario free",
        mib * 1024
    );
    for i in 0..args.len() {
        line.push_str(&format!(" \"${}\"", i + 2));
    }
    Command::new("sh")
        .arg("-c")
        .arg(line)
        .arg(env!("CARGO_BIN_EXE_preselect"))
        .arg(&net)
        .args(args)
        .output()
        .unwrap()
}

/// A file in `dir` holding `text`.
fn file(dir: &Path, name: &str, text: &str) -> String {
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap();
    f.display().to_string()
}

/// 33.5: `--step 1e-9` or `1e-300`, or a point at 1e300, asked for billions of points, and
/// the process aborted (exit 134) allocating them; now they are refused before any work.
#[test]
fn a_path_of_too_many_points_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    for step in ["1e-9", "1e-300"] {
        let out = solve(
            dir.path(),
            2048,
            &["--path", "0,60 0,80", &format!("--step={step}")],
        );
        assert_refused(&out, &[&format!("--step {step}"), "10000000 points"]);
    }
    let out = solve(dir.path(), 2048, &["--path", "1e300,0 0,80"]);
    assert_refused(&out, &["--path point 1 `1e300,0`", "at most 1e6"]);
    let out = solve(dir.path(), 2048, &["--path", "0,80 0,-2e6"]);
    assert_refused(&out, &["--path point 2 `0,-2e6`", "at most 1e6"]);
}

/// 33.5: a target beyond the largest coordinate magnitude is refused with its line, as the
/// path's points are.
#[test]
fn targets_beyond_the_largest_coordinate_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let targets = file(dir.path(), "t.csv", "x,y\n0,80\n1e300,0\n");
    let out = solve(dir.path(), 2048, &["--targets", &targets]);
    let line = assert_refused(&out, &["line 3", "column x", "1e300", "at most 1e6"]);
    assert!(line.len() < 200, "{line}");
}

/// 33.5: more targets than the largest count are refused before they are solved.
#[test]
fn too_many_targets_are_refused() {
    let mut text = String::from("x,y\n");
    text.push_str(&"0,80\n".repeat(10_000_001));
    let e = preselect::solve::table::read_targets(text.as_bytes(), "t.csv")
        .expect_err("10 000 001 targets are refused");
    let e = e.to_string();
    assert!(e.contains("t.csv") && e.contains("10000000 targets"), "{e}");
}

/// `obstacle` as TOML with each `(old, new)` replaced (once), refused by `scenario show`.
fn assert_scenario_refused(edits: &[(&str, &str)], needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut toml = show("obstacle");
    for (old, new) in edits {
        assert!(toml.contains(old), "obstacle lacks {old:?}");
        toml = toml.replacen(old, new, 1);
    }
    let f = file(dir.path(), "s.toml", &toml);
    let out = bin().args(["scenario", "show", &f]).output().unwrap();
    assert_refused(&out, needles)
}

/// 33.5: the samples the pools can hold (`sampling.pool` x tiles, or the budget where it is
/// less) and one refinement round's samples (`per_tile` x active tiles) are bounded.
#[test]
fn scenario_counts_are_capped() {
    // 450 000 tiles of side 0.2, 150 000 within reach, 5000 samples each: 7.5e8 held.
    assert_scenario_refused(
        &[("tile = 10.0", "tile = 0.2")],
        &["sampling.pool", "5000", "at most 1e8 samples"],
    );
    // The same grid with a budget that cannot fill it is accepted.
    let dir = tempfile::tempdir().unwrap();
    let toml = show("obstacle")
        .replacen("tile = 10.0", "tile = 0.2", 1)
        .replacen("budget = 1000000000", "budget = 50000000", 1);
    let f = file(dir.path(), "s.toml", &toml);
    let out = bin().args(["scenario", "show", &f]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // One round of 10 million samples in each of 60 tiles: within the budget, beyond a round.
    assert_scenario_refused(
        &[
            ("rounds = 0", "rounds = 1"),
            ("per_tile = 20000", "per_tile = 10000000"),
        ],
        &["refinement.per_tile", "10000000", "at most 1e8 samples"],
    );
}

/// The header and a row of `free`'s dataset.csv for tile (`col`, `row`).
fn dataset(col: usize, row: usize) -> String {
    let header = preselect::nn::data::expected_header(7).join(",");
    format!("{header}\n0,4,-85,65,0,0,0,0,0,0,0,0\n{col},{row},-85,65,0,0,0,0,0,0,0,0\n")
}

/// 33.13: a dataset row whose tile lies outside the grid was dropped silently by `solve`
/// (and refused by `view`); now it is refused with its line.
#[test]
fn dataset_rows_outside_the_grid_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let targets = file(dir.path(), "t.csv", "x,y\n0,80\n");
    let inside = file(dir.path(), "in.csv", &dataset(17, 9));
    let out = solve(
        dir.path(),
        4096,
        &["--targets", &targets, "--dataset", &inside, "-o", "-"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (col, row) in [(18, 0), (0, 10)] {
        let outside = file(dir.path(), "out.csv", &dataset(col, row));
        let out = solve(
            dir.path(),
            4096,
            &["--targets", &targets, "--dataset", &outside],
        );
        assert_refused(
            &out,
            &[
                "out.csv",
                "line 3",
                &format!("tile ({col}, {row}) lies outside the 18 x 10 grid"),
            ],
        );
    }
}

/// 33.14: a targets header naming `x` (or `y`) twice was read from its first column.
#[test]
fn a_column_named_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (header, twice) in [("x,y,x", "x"), ("y,x,y", "y"), (" x ,y,x", "x")] {
        let targets = file(dir.path(), "t.csv", &format!("{header}\n0,80,3\n"));
        let out = solve(dir.path(), 2048, &["--targets", &targets]);
        assert_refused(&out, &["line 1", &format!("names column {twice} twice")]);
    }
}

/// 33.16: numbers such as 1e300 were printed as 301-digit decimals in refusals.
#[test]
fn large_numbers_print_short_in_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let out_dir = out_dir.to_str().unwrap();
    for (option, value) in [
        ("--position-weight", "1e300"),
        ("--clearance-weight", "1e300"),
        ("--clearance-margin", "1e300"),
    ] {
        let out = bin()
            .args([
                "run", "-q", "-s", "obstacle", "--out", out_dir, option, value,
            ])
            .output()
            .unwrap();
        let line = assert_refused(&out, &[&format!("{option} 1e300: ")]);
        assert!(line.len() < 200, "{line}");
    }
    let out = bin()
        .args(["bench", "-q", "-s", "obstacle", "--seconds=-1e300"])
        .output()
        .unwrap();
    assert_refused(&out, &["--seconds -1e300: "]);
    let out = solve(dir.path(), 2048, &["--path", "0,80", "--step=-1e300"]);
    assert_refused(&out, &["--step -1e300"]);
    // A dataset's end point beyond 1e6.
    let header = preselect::nn::data::expected_header(7).join(",");
    let far = file(
        dir.path(),
        "far.csv",
        &format!("{header}\n0,0,1e300,65,0,0,0,0,0,0,0,0\n"),
    );
    let targets = file(dir.path(), "t.csv", "x,y\n0,80\n");
    let out = solve(
        dir.path(),
        2048,
        &["--targets", &targets, "--dataset", &far],
    );
    let line = assert_refused(&out, &["line 2", "column x", "1e300"]);
    assert!(line.len() < 200, "{line}");
}

/// 33.16: `generate` on many tiles printed one warning per tile of the path and one line per
/// short tile (1633 lines here); now the first few, then how many more.
#[test]
fn per_tile_lines_are_cut_after_the_first_few() {
    let dir = tempfile::tempdir().unwrap();
    let toml = show("obstacle")
        .replacen("tile = 10.0", "tile = 2.0", 1)
        .replacen("repair = 100000", "repair = 0", 1)
        .replacen("pool = 5000", "pool = 300", 1);
    let f = file(dir.path(), "fine.toml", &toml);
    let out = bin()
        .args(["generate", "-q", "--backend", "cpu", "--budget", "3000000"])
        .args(["--scenario", &f, "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    let warnings: Vec<&str> = stderr.lines().collect();
    assert_eq!(warnings.len(), 6, "{stderr}");
    assert!(
        warnings[5].starts_with("warning: ... and ")
            && warnings[5].contains("more on the path's tiles (summary.json's path_crossings"),
        "{stderr}"
    );
    // The header line, then the tiles' lines, indented.
    let mut short = stdout
        .lines()
        .skip_while(|l| !l.contains("active tiles fell short:"));
    assert_eq!(
        short.next(),
        Some("1500 active tiles fell short:"),
        "{stdout}"
    );
    let short: Vec<&str> = short.take_while(|l| l.starts_with("  ")).collect();
    assert_eq!(short.len(), 6, "{stdout}");
    assert!(short[0].starts_with("  tile col "), "{stdout}");
    assert_eq!(
        short[5], "  ... and 1495 more tiles (pools.csv's shortfall column lists every tile)",
        "{stdout}"
    );
    assert!(stdout.lines().count() < 20, "{stdout}");
}

/// 33.5: the CPU sampler held two counters per tile for every chunk of 32 768 samples, so a
/// fine grid (450 000 tiles of side 0.2) took 0.9 GB for 2^22 samples and 3.7 GB for a
/// round of `generate`; `bench` aborted (exit 134) within 700 MB. Now one set per piece of
/// work the threads split.
#[test]
fn the_samplers_counters_do_not_grow_with_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let toml = show("obstacle")
        .replacen("tile = 10.0", "tile = 0.2", 1)
        .replacen("budget = 1000000000", "budget = 50000000", 1);
    let f = file(dir.path(), "fine.toml", &toml);
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 700000 && exec \"$0\" bench -q --backend cpu --threads 2 --no-generate --seconds 0.2 --repeats 1 -s \"$1\"")
        .arg(env!("CARGO_BIN_EXE_preselect"))
        .arg(&f)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// 33.5: `run --area-targets` drew its targets only after the training, all at once: a
/// count past the batch cap is refused before any work, and the folder stays untouched.
#[test]
fn area_targets_are_capped_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    for n in ["10000001", "18446744073709551615"] {
        let out = bin()
            .args(["run", "-q", "-s", "obstacle", "--area-targets", n, "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        assert_refused(&out, &[&format!("--area-targets {n}"), "at most 10000000"]);
        assert!(!out_dir.exists(), "nothing is written");
    }
}
