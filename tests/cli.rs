//! The built binary: scenario listing and round trip, and every bad-input case of the
//! scenario file giving a one-line error naming the field, exit code 2, and no output.

mod common;
use common::{assert_refused, bin, show};

use preselect::scenario::{BUILTIN_NAMES, Scenario};
use std::path::Path;
use std::process::Output;

#[test]
fn scenarios_lists_every_built_in() {
    let out = bin().arg("scenarios").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for name in BUILTIN_NAMES
        .iter()
        .chain(&preselect::scenario::SPATIAL_BUILTIN_NAMES)
    {
        // The whole first word: `obstacle-fine` must not stand in for `obstacle`.
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().next() == Some(*name)),
            "{name} missing from\n{text}"
        );
    }
}

#[test]
fn show_prints_toml_that_loads_back_to_the_same_scenario() {
    for name in BUILTIN_NAMES {
        let text = show(name);
        let loaded = Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut original = Scenario::resolve(name).unwrap();
        original.fitness = Some(original.fitness());
        assert_eq!(loaded, original, "{name}");
        // And the file form prints identically.
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.toml");
        std::fs::write(&f, &text).unwrap();
        assert_eq!(show(f.to_str().unwrap()), text);
    }
}

#[test]
fn a_polygon_scenario_round_trips_and_orients_counter_clockwise() {
    let text = show("obstacle").replace(
        "[obstacles.rect]\nx = [10.0, 50.0]\ny = [20.0, 70.0]",
        "polygon = [[10.0, 20.0], [30.0, 70.0], [50.0, 20.0]]",
    );
    let s = Scenario::from_toml_str(&text).unwrap();
    let back = Scenario::from_toml_str(&s.to_toml()).unwrap();
    assert_eq!(s, back);
    let v = &s.polygons()[0];
    assert!(
        preselect::scenario::signed_area(v) > 0.0,
        "clockwise input is reversed"
    );
}

fn generate_with(toml: &str) -> (Output, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, toml).unwrap();
    let out_dir = dir.path().join("out");
    let out = bin()
        .args(["generate", "--quiet", "--backend", "cpu", "--scenario"])
        .arg(&f)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    (out, dir)
}

fn assert_bad(toml: &str, needles: &[&str]) {
    let (out, dir) = generate_with(toml);
    assert_refused(&out, needles);
    assert!(
        !Path::new(&dir.path().join("out/dataset.csv")).exists(),
        "nothing written"
    );
}

fn base() -> String {
    show("obstacle")
}

fn with(old: &str, new: &str) -> String {
    let b = base();
    assert!(b.contains(old), "base lacks {old:?}");
    b.replacen(old, new, 1)
}

#[test]
fn bad_link_lengths_and_tile_side() {
    assert_bad(
        &with("links = [25.0, 25.0", "links = [-25.0, 25.0"),
        &["arm.links[0]", "-25", "positive"],
    );
    assert_bad(
        &with("links = [25.0, 25.0, 25.0", "links = [25.0, 0.0, 25.0"),
        &["arm.links[1]", "positive"],
    );
    assert_bad(
        &with("tile = 10.0", "tile = 0.0"),
        &["area.tile", "positive"],
    );
    assert_bad(&with("tile = 10.0", "tile = -5.0"), &["area.tile", "-5"]);
}

#[test]
fn bad_ranges() {
    assert_bad(
        &with("x = [-90.0, 90.0]", "x = [90.0, -90.0]"),
        &["area.x", "min < max"],
    );
    assert_bad(
        &with("x = [-90.0, 90.0]", "x = [5.0, 5.0]"),
        &["area.x", "min < max"],
    );
    assert_bad(
        &with("y = [20.0, 120.0]", "y = [20.0, inf]"),
        &["area.y[1]", "finite"],
    );
    assert_bad(
        &with("x = [-50.0, 50.0]", "x = [50.0, -50.0]"),
        &["active.x", "min < max"],
    );
    assert_bad(
        &with("x = [10.0, 50.0]", "x = [50.0, 10.0]"),
        &["obstacles[0].rect.x", "min < max"],
    );
}

#[test]
fn bad_joint_limits() {
    assert_bad(
        &with("joint_limits_deg = 120.0", "joint_limits_deg = 0.0"),
        &["arm.joint_limits_deg", "(0, 180]"],
    );
    assert_bad(
        &with("joint_limits_deg = 120.0", "joint_limits_deg = 181.0"),
        &["arm.joint_limits_deg", "181"],
    );
    assert_bad(
        &with(
            "joint_limits_deg = 120.0",
            "joint_limits_deg = [120.0, 120.0, 120.0, 120.0, 120.0, 120.0, -1.0]",
        ),
        &["arm.joint_limits_deg[6]", "(0, 180]"],
    );
    assert_bad(
        &with(
            "joint_limits_deg = 120.0",
            "joint_limits_deg = [120.0, 90.0]",
        ),
        &["arm.joint_limits_deg", "one limit per link"],
    );
}

#[test]
fn nan_and_infinity_anywhere() {
    assert_bad(
        &with("links = [25.0, 25.0", "links = [nan, 25.0"),
        &["arm.links[0]", "finite"],
    );
    assert_bad(
        &with("delta = 0.5", "delta = nan"),
        &["smoothing.delta", "finite"],
    );
    assert_bad(
        &with("start = [20.0, 72.0]", "start = [inf, 72.0]"),
        &["smoothing.start[0]", "finite"],
    );
    assert_bad(
        &with("[0.0, 40.0]", "[0.0, -inf]"),
        &["path[0][1]", "finite"],
    );
    assert_bad(
        &with("clearance_sum = 1.0", "clearance_sum = nan"),
        &["fitness.clearance_sum", "finite"],
    );
    assert_bad(
        &with(
            "readjustment_margin_deg = 20.0",
            "readjustment_margin_deg = inf",
        ),
        &["feasibility.readjustment_margin_deg", "finite"],
    );
}

#[test]
fn bad_polygons() {
    let rect = "[obstacles.rect]\nx = [10.0, 50.0]\ny = [20.0, 70.0]";
    // A dart (reflex vertex), a repeated vertex, collinear points, too few vertices.
    assert_bad(
        &with(
            rect,
            "polygon = [[10.0, 20.0], [50.0, 20.0], [30.0, 30.0], [30.0, 70.0]]",
        ),
        &["obstacles[0].polygon", "convex"],
    );
    assert_bad(
        &with(
            rect,
            "polygon = [[10.0, 20.0], [50.0, 20.0], [50.0, 20.0], [30.0, 70.0]]",
        ),
        &["obstacles[0].polygon", "convex"],
    );
    assert_bad(
        &with(rect, "polygon = [[10.0, 20.0], [20.0, 30.0], [30.0, 40.0]]"),
        &["obstacles[0].polygon", "degenerate"],
    );
    assert_bad(
        &with(rect, "polygon = [[10.0, 20.0], [20.0, 30.0]]"),
        &["obstacles[0].polygon", "at least 3"],
    );
    assert_bad(
        &with(rect, "polygon = [[10.0, 20.0], [50.0, 20.0], [30.0, nan]]"),
        &["obstacles[0].polygon[2][1]", "finite"],
    );
    // 17 small triangles: 51 vertices, within the 64 in all, but one obstacle too many.
    let many: String = (0..17)
        .map(|k| {
            let x = -80.0 + 9.0 * k as f64;
            format!(
                "[[obstacles]]\npolygon = [[{x}, 110.0], [{}, 110.0], [{}, 115.0]]\n",
                x + 4.0,
                x + 2.0
            )
        })
        .collect();
    assert_bad(
        &with("[[obstacles]]\n\n", &many).replacen(rect, "", 1),
        &["obstacles", "17", "at most 16 obstacles"],
    );
}

#[test]
fn points_outside_the_working_area() {
    assert_bad(
        &with("x = [10.0, 50.0]", "x = [10.0, 95.0]"),
        &["obstacles[0] vertex", "working area"],
    );
    assert_bad(
        &with("[0.0, 40.0]", "[0.0, 10.0]"),
        &["path[0]", "working area"],
    );
    assert_bad(
        &with("[40.0, 80.0]", "[140.0, 80.0]"),
        &["path[12]", "working area"],
    );
}

#[test]
fn keep_above_pool_and_no_active_tile() {
    assert_bad(
        &with("keep = 10", "keep = 6000"),
        &["smoothing.keep", "6000", "sampling.pool"],
    );
    assert_bad(
        &with(
            "x = [-50.0, 50.0]\ny = [20.0, 100.0]",
            "x = [10.0, 50.0]\ny = [20.0, 70.0]",
        ),
        &["active", "no active tile"],
    );
    assert_bad(
        &with("start = [20.0, 72.0]", "start = [20.0, 50.0]"),
        &["smoothing.start", "active tile"],
    );
}

#[test]
fn unknown_keys_and_non_toml() {
    assert_bad(&with("pool = 5000", "pool = 5000\npoool = 3"), &["poool"]);
    assert_bad(&with("[arm]", "[arm]\nlinkz = [1.0]"), &["linkz"]);
    assert_bad("this is { not toml", &["not a valid scenario TOML"]);
    assert_bad(&with("pool = 5000", "pool = \"many\""), &["pool"]);
}

#[test]
fn unknown_scenario_name_is_bad_input() {
    let out = bin()
        .args(["generate", "-q", "--scenario", "no-such-scenario"])
        .output()
        .unwrap();
    let err = assert_refused(&out, &[]);
    assert!(
        err.contains("no-such-scenario") && err.contains("obstacle-refined"),
        "{err}"
    );
}

#[test]
fn unwritable_output_directory_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = bin()
        .args([
            "generate",
            "-q",
            "--backend",
            "cpu",
            "--scenario",
            "obstacle",
            "--out",
        ])
        .arg(file.join("sub"))
        .output()
        .unwrap();
    assert_refused(&out, &["cannot create output folder"]);
}

#[test]
fn generate_writes_the_four_files_and_no_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    // Without repair a small budget leaves tiles short.
    let scenario = dir.path().join("no-repair.toml");
    std::fs::write(&scenario, with("repair = 100000", "repair = 0")).unwrap();
    let out_dir = dir.path().join("out");
    let generate = |extra: &[&str]| {
        bin()
            .args([
                "generate",
                "-q",
                "--backend",
                "cpu",
                "--budget",
                "3000000",
                "--scenario",
            ])
            .arg(&scenario)
            .args(extra)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap()
    };
    let out = generate(&[]);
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
    assert_eq!(
        names,
        [
            ".preselect-manifest.json",
            "dataset.csv",
            "pools.csv",
            "seams.csv",
            "summary.json"
        ]
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("fell short"),
        "a 3M budget leaves tiles short, and says so: {stdout}"
    );
    // --require-full turns that into a failure.
    assert_eq!(generate(&["--require-full"]).status.code(), Some(3));
}

#[test]
fn smoothing_start_order_and_repair_are_checked() {
    assert_bad(
        &with("start = [20.0, 72.0]", "start = \"middle\""),
        &["start = \"middle\"", "\"auto\" or a point [x, y]"],
    );
    assert_bad(
        &with("order = \"path-first\"", "order = \"spiral\""),
        &["spiral", "path-first", "breadth-first", "paper"],
    );
    assert_bad(
        &with("repair = 100000", "repair = 20000000"),
        &["smoothing.repair", "20000000", "at most"],
    );
    assert_bad(
        &with("rounds = 0", "rounds = 1000000000"),
        &["refinement.rounds", "at most 100"],
    );
}
