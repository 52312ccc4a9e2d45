//! The hardening catalogue (issue 12): every bad input and fault a hostile but fair user tried,
//! each a test that failed before its fix. Numbers refer to the items.

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_preselect"))
}

fn show(name: &str) -> String {
    let out = bin().args(["scenario", "show", name]).output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

/// `obstacle` as TOML with `old` replaced by `new` (once).
fn with(old: &str, new: &str) -> String {
    let b = show("obstacle");
    assert!(b.contains(old), "base lacks {old:?}");
    b.replacen(old, new, 1)
}

fn generate(scenario: &Path, out: Option<&Path>) -> Output {
    let mut c = bin();
    c.args(["generate", "--quiet", "--backend", "cpu", "--scenario"])
        .arg(scenario);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    c.output().unwrap()
}

/// Exit 2, one line naming every needle, nothing written.
fn assert_refused(toml: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, toml).unwrap();
    let out = generate(&f, Some(&dir.path().join("out")));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{needles:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!dir.path().join("out/dataset.csv").exists());
}

/// 4: the name names the output folder, so it must not be a path.
#[test]
fn item_4_a_scenario_name_is_not_a_path() {
    for name in ["../../x", "/tmp/abs", "", ".hidden", "a/b", &"n".repeat(65)] {
        assert_refused(
            &with("name = \"obstacle\"", &format!("name = {name:?}")),
            &["`name`", "letters, digits"],
        );
    }
    // Without --out, nothing is written outside outputs/ (the run is refused first).
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, with("name = \"obstacle\"", "name = \"../../escaped\"")).unwrap();
    let out = bin()
        .current_dir(dir.path())
        .args(["generate", "-q", "--backend", "cpu", "--scenario", "s.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.path().join("../../escaped").exists());
    assert!(!dir.path().join("outputs").exists());
}

/// 7: an area no pose can reach, and absurd magnitudes, are refused before sampling.
#[test]
fn item_7_unreachable_areas_and_absurd_magnitudes() {
    assert_refused(
        &with(
            "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
            "links = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
        ),
        &["`active`", "reach (7", "arm.links"],
    );
    assert_refused(
        &with(
            "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
            "links = [1e300, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
        ),
        &["arm.links[0]", "at most 1e6"],
    );
    assert_refused(
        &with("x = [-90.0, 90.0]", "x = [-9e9, 90.0]"),
        &["area.x[0]", "at most 1e6"],
    );
}

/// 7: active tiles beyond the reach are unreachable from the start: no pool waits for them,
/// and they say so.
#[test]
fn item_7_tiles_beyond_the_reach_are_reported_unreachable() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    // Reach 80: the active region's upper tiles lie beyond it.
    let toml = with(
        "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
        "links = [20.0, 20.0, 20.0, 20.0]",
    )
    .replacen("budget = 1000000000", "budget = 20000000", 1)
    .replacen("start = [20.0, 72.0]", "start = \"auto\"", 1);
    std::fs::write(&f, toml).unwrap();
    let out_dir = dir.path().join("out");
    let out = generate(&f, Some(&out_dir));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pools = std::fs::read_to_string(out_dir.join("pools.csv")).unwrap();
    let beyond: Vec<&str> = pools
        .lines()
        .filter(|l| l.starts_with("4,7,") || l.starts_with("8,7,") || l.starts_with("13,7,"))
        .collect();
    assert_eq!(beyond.len(), 3);
    for l in beyond {
        assert!(l.contains("nothing feasible landed,unreachable,"), "{l}");
    }
}

/// 8: a long offending line is cut in the message; a huge file is refused by its size.
#[test]
fn item_8_long_lines_are_cut_and_huge_files_refused() {
    let long = format!("description = \"{}\" junk", "x".repeat(20_000));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(
        &f,
        with("description = ", &format!("{long}\nold_description = ")),
    )
    .unwrap();
    let out = generate(&f, Some(&dir.path().join("out")));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.len() < 400, "a {}-byte message", err.len());
    assert!(err.contains("..."), "{err}");
    let big = dir.path().join("big.toml");
    std::fs::write(
        &big,
        format!("{}\n# {}\n", show("obstacle"), "y".repeat(2 << 20)),
    )
    .unwrap();
    let out = generate(&big, Some(&dir.path().join("out")));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("at most 1048576 bytes"), "{err}");
}

/// 9: a self-intersecting polygon (a star) turns the same way at every vertex but twice
/// round: not convex.
#[test]
fn item_9_a_star_is_not_convex() {
    let rect = "[obstacles.rect]\nx = [10.0, 50.0]\ny = [20.0, 70.0]";
    assert_refused(
        &with(
            rect,
            "polygon = [[30.0, 70.0], [18.24, 33.82], [48.99, 56.18], [11.01, 56.18], [41.76, 33.82]]",
        ),
        &["obstacles[0].polygon", "revolutions", "crosses itself"],
    );
}

/// 6: refinement rounds are bounded, and refinement counts against the sample budget.
#[test]
fn item_6_refinement_is_bounded_by_rounds_and_the_budget() {
    assert_refused(
        &with("rounds = 0", "rounds = 1000000000"),
        &["refinement.rounds", "at most 100"],
    );
    assert_refused(
        &with("rounds = 0", "rounds = 100").replacen("per_tile = 20000", "per_tile = 1000000", 1),
        &["refinement.per_tile", "exceeds sampling.budget"],
    );
}
