//! The hardening catalogue (issue 12): every bad input and fault a hostile but fair user tried,
//! each a test that failed before its fix. Numbers refer to the issue's items.

mod common;
use common::{
    assert_refused, bin, generate_cmd, generate_into, names, show, signal, small_obstacle,
    spawn_paused,
};

use preselect::progress::Stage;
use std::path::Path;
use std::process::{Command, Output};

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

/// A scenario refused: exit 2, one line naming every needle, nothing written.
fn assert_toml_refused(toml: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, toml).unwrap();
    let out = generate(&f, Some(&dir.path().join("out")));
    assert_refused(&out, needles);
    assert!(!dir.path().join("out/dataset.csv").exists());
}

/// 4: the name names the output folder, so it must not be a path.
#[test]
fn a_scenario_name_is_not_a_path() {
    for name in ["../../x", "/tmp/abs", "", ".hidden", "a/b", &"n".repeat(65)] {
        assert_toml_refused(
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
    assert_refused(&out, &["name"]);
    assert!(!dir.path().join("../../escaped").exists());
    assert!(!dir.path().join("outputs").exists());
}

/// 7: an area no pose can reach, and absurd magnitudes, are refused before sampling.
#[test]
fn unreachable_areas_and_absurd_magnitudes() {
    assert_toml_refused(
        &with(
            "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
            "links = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
        ),
        &["`active`", "reach (7", "arm.links"],
    );
    assert_toml_refused(
        &with(
            "links = [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
            "links = [1e300, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]",
        ),
        &["arm.links[0]", "at most 1e6"],
    );
    assert_toml_refused(
        &with("x = [-90.0, 90.0]", "x = [-9e9, 90.0]"),
        &["area.x[0]", "at most 1e6"],
    );
}

/// 7: active tiles beyond the reach are unreachable from the start: no pool waits for them,
/// and they say so.
#[test]
fn tiles_beyond_the_reach_are_reported_unreachable() {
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
fn long_lines_are_cut_and_huge_files_refused() {
    let long = format!("description = \"{}\" junk", "x".repeat(20_000));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(
        &f,
        with("description = ", &format!("{long}\nold_description = ")),
    )
    .unwrap();
    let out = generate(&f, Some(&dir.path().join("out")));
    let err = assert_refused(&out, &[]);
    assert!(err.len() < 400, "a {}-byte message", err.len());
    assert!(err.contains("..."), "{err}");
    let big = dir.path().join("big.toml");
    std::fs::write(
        &big,
        format!("{}\n# {}\n", show("obstacle"), "y".repeat(2 << 20)),
    )
    .unwrap();
    let out = generate(&big, Some(&dir.path().join("out")));
    assert_refused(&out, &["at most 1048576 bytes"]);
}

/// 9: a self-intersecting polygon (a star) turns the same way at every vertex but twice
/// round: not convex.
#[test]
fn a_star_is_not_convex() {
    let rect = "[obstacles.rect]\nx = [10.0, 50.0]\ny = [20.0, 70.0]";
    assert_toml_refused(
        &with(
            rect,
            "polygon = [[30.0, 70.0], [18.24, 33.82], [48.99, 56.18], [11.01, 56.18], [41.76, 33.82]]",
        ),
        &["obstacles[0].polygon", "revolutions", "crosses itself"],
    );
}

/// 6: refinement rounds are bounded, and refinement counts against the sample budget.
#[test]
fn refinement_is_bounded_by_rounds_and_the_budget() {
    assert_toml_refused(
        &with("rounds = 0", "rounds = 1000000000"),
        &["refinement.rounds", "at most 100"],
    );
    assert_toml_refused(
        &with("rounds = 0", "rounds = 100").replacen("per_tile = 20000", "per_tile = 1000000", 1),
        &["refinement.per_tile", "exceeds sampling.budget"],
    );
}

// ---- the output folder: replaced as a set, never half-written, one writer at a time ----

/// `run` quietly on the CPU, as small as the folder's tests allow: BR only, 30 epochs, no
/// area check.
fn run_into(scenario: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args([
        "run",
        "-q",
        "--backend",
        "cpu",
        "--epochs",
        "30",
        "--methods",
        "br",
        "--area-targets",
        "0",
        "--scenario",
    ])
    .arg(scenario)
    .args(extra)
    .arg("--out")
    .arg(out);
    c
}

/// Every file of a folder with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// What lies beside `out` in its parent, but the lock file: no staging folder, no temp file.
fn siblings(out: &Path) -> Vec<String> {
    let mut v = names(out.parent().unwrap());
    v.retain(|n| !n.ends_with(".preselect-lock"));
    v
}

/// 1 (a), (b): a run refused for its options changes nothing; (c) a rerun's folder holds only
/// its own files.
#[test]
fn the_output_folder_is_replaced_as_a_set() {
    let dir = tempfile::tempdir().unwrap();
    let s = small_obstacle();
    let out = dir.path().join("out");
    let first = run_into(s, &out, &["--runs", "3"]).output().unwrap();
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    assert!(out.join("net-br-3.json").exists());
    let before = snapshot(&out);
    // 60 tiles x keep 10 = 600 rows at most, fewer than 2007 parameters: refused before work.
    let refused = run_into(s, &out, &["--runs", "1", "--seed", "5", "--hidden", "200"])
        .output()
        .unwrap();
    assert_refused(&refused, &["--hidden 200", "2007 parameters"]);
    assert!(
        snapshot(&out) == before,
        "the refused run touched the folder"
    );
    // A rerun with fewer runs: its folder has no net-br-3.json from the first.
    let rerun = run_into(s, &out, &["--runs", "2"]).output().unwrap();
    assert!(
        rerun.status.success(),
        "{}",
        String::from_utf8_lossy(&rerun.stderr)
    );
    assert!(
        !out.join("net-br-3.json").exists(),
        "a stale network survived"
    );
    assert!(out.join("net-br-2.json").exists());
    assert_eq!(siblings(&out), ["out"]);
}

/// 1, 2: an interrupt at any stage of `run` leaves the previous complete folder, no staging
/// folder and no temporary file; SIGINT exits 130, SIGTERM 143.
#[test]
fn an_interrupt_at_any_stage_leaves_the_previous_folder() {
    let dir = tempfile::tempdir().unwrap();
    let s = small_obstacle();
    let out = dir.path().join("out");
    let first = run_into(s, &out, &["--runs", "1"]).output().unwrap();
    assert!(first.status.success());
    let before = snapshot(&out);
    for (stage, sig, code) in [
        (Stage::Generation.name(), "INT", 130),
        (Stage::Training.name(), "INT", 130),
        (Stage::Figures.name(), "TERM", 143),
        ("commit", "INT", 130),
    ] {
        let mut c = run_into(s, &out, &["--runs", "1", "--seed", "9"]);
        let paused = spawn_paused(&mut c, stage, "60");
        // The staging folder exists while the run is held.
        assert!(
            siblings(&out)
                .iter()
                .any(|n| n.contains("preselect-staging"))
        );
        let (got, rest) = signal(paused, sig);
        assert_eq!(got, Some(code), "{stage}: {rest}");
        assert!(
            rest.contains("interrupted") && rest.contains("as it was"),
            "{rest}"
        );
        assert!(snapshot(&out) == before, "{stage}: the folder changed");
        assert_eq!(siblings(&out), ["out"], "{stage}");
    }
}

/// 3: a second writer into the same folder is refused at once, naming the first.
#[test]
fn a_second_writer_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let first = spawn_paused(&mut generate_cmd(&out), "commit", "60");
    let second = generate_into(&out);
    let err = assert_refused(&second, &[]);
    assert!(
        err.contains("is being written by another preselect")
            && err.contains(&format!("(pid {})", first.child.id())),
        "{err}"
    );
    assert_eq!(signal(first, "TERM").0, Some(143));
    assert!(!out.exists(), "the interrupted first writer left nothing");
}

/// A folder preselect did not write is never replaced.
#[test]
fn a_users_folder_is_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("thesis.tex"), "mine").unwrap();
    let out = generate_into(dir.path());
    assert_refused(&out, &["did not write"]);
    assert!(dir.path().join("thesis.tex").exists());
}

// ---- limits and values that were accepted ----

/// 5: thousands of threads are refused, naming the limit.
#[test]
fn threads_are_capped() {
    let out = bin()
        .args([
            "generate",
            "-q",
            "--backend",
            "cpu",
            "--threads",
            "10000",
            "-s",
            "obstacle",
            "--out",
            "/nonexistent/never",
        ])
        .output()
        .unwrap();
    assert_refused(&out, &["--threads 10000", "per core"]);
}

/// A dataset as `generate` writes it for `obstacle`, and a place to train into.
fn dataset(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("gen");
    let g = bin()
        .args(["generate", "-q", "--backend", "cpu", "-s"])
        .arg(small_obstacle())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    out.join("dataset.csv")
}

fn train(data: &Path, out: &Path, extra: &[&str]) -> Output {
    bin()
        .args([
            "train", "-q", "--runs", "1", "--epochs", "3", "--hidden", "3", "--data",
        ])
        .arg(data)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// 10: huge values, angles that are no angles and rows outside the scenario's area are
/// refused, naming the line and the column; nothing is written.
#[test]
fn train_refuses_values_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let text = std::fs::read_to_string(&data).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let row = |line: &str, col: usize, v: &str| {
        let mut c: Vec<&str> = line.split(',').collect();
        c[col] = v;
        c.join(",")
    };
    for (col, value, needles) in [
        (4, "1e300", vec!["line 3", "beta_1", "[-pi, pi]"]),
        (2, "1e300", vec!["line 3", "column x", "1e6"]),
    ] {
        let mut l = lines.clone();
        l[2] = row(&lines[2], col, value);
        let bad = dir.path().join("bad.csv");
        std::fs::write(&bad, l.join("\n") + "\n").unwrap();
        let out_dir = dir.path().join("t");
        let out = train(&bad, &out_dir, &[]);
        let err = assert_refused(&out, &[]);
        for n in needles {
            assert!(err.contains(n), "{n:?} not in {err}");
        }
        assert!(!out_dir.exists());
    }
    // x = 95 lies in no tile of obstacle's area x in [-90, 90].
    lines[2] = row(&lines[2], 2, "95");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let out = train(&bad, &dir.path().join("t"), &["--scenario", "obstacle"]);
    assert_refused(&out, &["line 3", "outside the scenario's working area"]);
}

/// 11: a network whose scaling is absurd (the way outputs of NaN got in) is refused when
/// read, and no eval.csv is written.
#[test]
fn eval_refuses_non_finite_networks() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let nets = dir.path().join("nets");
    assert!(train(&data, &nets, &[]).status.success());
    let net: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(nets.join("net-br-1.json")).unwrap())
            .unwrap();
    let eval = |v: &serde_json::Value| {
        let f = dir.path().join("n.json");
        std::fs::write(&f, v.to_string()).unwrap();
        bin()
            .args(["eval", "--scenario", "obstacle", "--out"])
            .arg(dir.path().join("e"))
            .arg("--net")
            .arg(&f)
            .output()
            .unwrap()
    };
    let mut wide = net.clone();
    wide["output_scaling"]["min"][0] = (-1e308).into();
    wide["output_scaling"]["max"][0] = 1e308.into();
    let out = eval(&wide);
    assert_refused(&out, &["output_scaling", "at most 1e6"]);
    // A network whose outputs are not finite fails eval with exit 1, naming the point:
    // `eval::tests::a_network_without_a_finite_pose_fails_naming_the_point` (JSON cannot
    // carry one; the scaling above was how one got in).
}

/// 12: a method named twice and zero repeats are refused.
#[test]
fn duplicates_and_zero_repeats() {
    let out = bin()
        .args([
            "run",
            "-q",
            "--methods",
            "br,br",
            "--out",
            "/nonexistent/never",
        ])
        .output()
        .unwrap();
    assert_refused(&out, &["--methods br,br: names br twice"]);
    let out = bin().args(["bench", "--repeats", "0"]).output().unwrap();
    assert_refused(&out, &["--repeats 0: must be at least 1"]);
    assert!(out.stdout.is_empty(), "no table");
}

/// 13: an output folder that cannot be made is bad input for every command, found before
/// any training.
#[test]
fn unwritable_output_is_bad_input_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "").unwrap();
    let started = std::time::Instant::now();
    let t = train(&data, &blocker.join("out"), &[]);
    assert_refused(&t, &["cannot create output folder"]);
    assert!(
        started.elapsed().as_secs() < 20,
        "found only after training"
    );
    let nets = dir.path().join("nets");
    assert!(train(&data, &nets, &[]).status.success());
    let e = bin()
        .args(["eval", "--scenario", "obstacle", "--net"])
        .arg(nets.join("net-br-1.json"))
        .arg("--out")
        .arg(blocker.join("out"))
        .output()
        .unwrap();
    assert_refused(&e, &["output folder"]);
}

/// 14: each message names its option or field and says what to do.
#[test]
fn messages_name_the_option_or_field() {
    for (opt, args) in [
        ("--runs", vec!["run", "--runs", "0"]),
        ("--hidden", vec!["run", "--hidden", "0"]),
        ("--epochs", vec!["run", "--epochs", "0"]),
    ] {
        let out = bin()
            .args(&args)
            .args(["-q", "--out", "/nonexistent/never"])
            .output()
            .unwrap();
        assert_refused(&out, &[&format!("{opt} 0: must be at least 1")]);
    }
    assert_toml_refused(
        &with("tile = 10.0", "tile = 500.0"),
        &["area.tile", "larger than the working area"],
    );
    let out = bin()
        .env("WGPU_BACKEND", "bogus")
        .args([
            "generate",
            "-q",
            "--backend",
            "gpu",
            "-s",
            "obstacle",
            "--out",
        ])
        .arg(tempfile::tempdir().unwrap().path().join("o"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("WGPU_BACKEND=\"bogus\"") && err.contains("unset it"),
        "{err}"
    );
    // A budget too small for the CPU is no GPU failure.
    let tiny = tempfile::tempdir().unwrap();
    let f = tiny.path().join("s.toml");
    std::fs::write(&f, with("budget = 1000000000", "budget = 1000")).unwrap();
    let out = bin()
        .args([
            "bench",
            "--backend",
            "cpu",
            "--seconds",
            "0.05",
            "--repeats",
            "1",
            "-q",
            "-s",
        ])
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !err.contains("GPU sampling failed") && err.contains("raise sampling.budget"),
        "{err}"
    );
}

// ---- the second catalogue (issue 24): links, foreign folders, targets checked up front ----

/// `view RUN [--out OUT]`.
fn view(run: &Path, out: Option<&Path>) -> Output {
    let mut c = bin();
    c.arg("view").arg(run);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    c.output().unwrap()
}

/// 24.1: a folder is preselect's by its manifest, not by a file named `summary.json`; one
/// `train` wrote is recognised too.
#[test]
fn a_foreign_folder_with_a_summary_json_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let other = dir.path().join("other");
    std::fs::create_dir_all(other.join("src")).unwrap();
    std::fs::write(
        other.join("summary.json"),
        r#"{"project": "my other tool"}"#,
    )
    .unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    std::fs::write(other.join("src/main.c"), "int main;").unwrap();
    let listing = |d: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    let before = listing(&other);
    assert_refused(&generate_into(&other), &["did not write", "manifest"]);
    assert_eq!(listing(&other), before);
    assert!(other.join("src/main.c").exists());

    // A folder preselect wrote, with one file of the user's added, is refused too.
    let ours = dir.path().join("ours");
    assert!(generate_into(&ours).status.success());
    std::fs::write(ours.join("notes.txt"), "mine").unwrap();
    assert_refused(&generate_into(&ours), &["did not write", "notes.txt"]);
    assert!(ours.join("notes.txt").exists());
    std::fs::remove_file(ours.join("notes.txt")).unwrap();
    assert!(generate_into(&ours).status.success());

    // `train`'s folder is preselect's: another `train` and a `generate` may replace it.
    let data = ours.join("dataset.csv");
    let nets = dir.path().join("nets");
    let t = train(&data, &nets, &[]);
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let t = train(&data, &nets, &["--method", "lm"]);
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    assert!(nets.join("net-br-1.json").exists() && nets.join("net-lm-1.json").exists());
    let g = generate_into(&nets);
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    assert!(!nets.join("net-br-1.json").exists(), "replaced as a set");
}

/// 24.2: no temporary, probe or lock file is written through a link someone planted.
#[cfg(unix)]
#[test]
fn planted_links_are_never_written_through() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    let precious = "the victim's bytes";
    std::fs::write(&victim, precious).unwrap();
    let intact = || assert_eq!(std::fs::read_to_string(&victim).unwrap(), precious);

    // The lock beside the folder.
    let out = dir.path().join("out");
    symlink(&victim, dir.path().join(".out.preselect-lock")).unwrap();
    assert_refused(&generate_into(&out), &["lock", "symbolic link"]);
    intact();
    assert!(!out.exists());

    // eval's temporary and the writability probe, in its --out folder.
    let run = dir.path().join("gen");
    assert!(generate_into(&run).status.success());
    let nets = dir.path().join("nets");
    assert!(train(&run.join("dataset.csv"), &nets, &[]).status.success());
    let evald = dir.path().join("evald");
    std::fs::create_dir(&evald).unwrap();
    symlink(&victim, evald.join(".eval.csv.tmp")).unwrap();
    symlink(&victim, evald.join(".preselect-write-test")).unwrap();
    let e = bin()
        .args(["eval", "--scenario", "obstacle", "--net"])
        .arg(nets.join("net-br-1.json"))
        .arg("--out")
        .arg(&evald)
        .output()
        .unwrap();
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    assert!(evald.join("eval.csv").is_file());
    intact();

    // view's temporary beside its --out file.
    symlink(&victim, dir.path().join(".page.html.tmp")).unwrap();
    let page = dir.path().join("page.html");
    let v = view(&run, Some(&page));
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    assert!(std::fs::read_to_string(&page).unwrap().contains("<html"));
    intact();
}

/// 24.3, 24.7: `--out` that is a link is followed once (the output goes where it points, the
/// link stays); a dangling link, a loop, `.` and a mount point are refused before any work.
#[cfg(unix)]
#[test]
fn links_and_impossible_targets_are_settled_up_front() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real");
    assert!(generate_into(&real).status.success());
    let link = dir.path().join("link");
    symlink(&real, &link).unwrap();
    let g = generate_into(&link);
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(real.join("dataset.csv").is_file());
    assert!(
        !siblings(&real)
            .iter()
            .any(|n| n.contains("staging") || n.contains("-old"))
    );

    symlink(dir.path().join("nowhere"), dir.path().join("dangling")).unwrap();
    symlink(dir.path().join("loop"), dir.path().join("loop")).unwrap();
    for (out, needle) in [
        (dir.path().join("dangling"), "leads to no folder"),
        (dir.path().join("loop"), "leads to no folder"),
        (real.join("."), "no folder of its own"),
        (real.join(".."), "no folder of its own"),
        (Path::new("/proc").to_path_buf(), "mount point"),
    ] {
        let started = std::time::Instant::now();
        assert_refused(&generate_into(&out), &[needle]);
        assert!(
            started.elapsed().as_secs() < 5,
            "{out:?}: refused only after work"
        );
    }
    assert!(
        real.join("dataset.csv").is_file(),
        "the folder is untouched"
    );
}

/// 24.4: `view --out` never replaces a file of the run folder but its page.
#[test]
fn view_never_overwrites_the_runs_own_files() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("gen");
    assert!(generate_into(&run).status.success());
    let before = snapshot(&run);
    for name in ["summary.json", "dataset.csv", "page.html"] {
        let v = view(&run, Some(&run.join(name)));
        assert_refused(&v, &["inside the run folder"]);
    }
    assert_eq!(snapshot(&run), before);
    // Its own page may be written there, and the folder stays preselect's.
    let v = view(&run, Some(&run.join("viewer.html")));
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    let g = generate_into(&run);
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    let v = view(&run, None);
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    assert!(
        generate_into(&run).status.success(),
        "still preselect's folder"
    );
}

/// 24.9: `view` refuses an impossible `--out` with exit 2, before any work.
#[test]
fn view_refuses_an_impossible_out_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("gen");
    assert!(generate_into(&run).status.success());
    let file = dir.path().join("file");
    std::fs::write(&file, "").unwrap();
    for out in [
        dir.path().to_path_buf(),
        dir.path().join("missing/page.html"),
        file.join("page.html"),
    ] {
        let v = view(&run, Some(&out));
        assert_refused(&v, &["--out"]);
    }
}

/// 24.8: an obstacle over the arm's base is refused in validation, naming it.
#[test]
fn an_obstacle_over_the_base_is_refused() {
    let toml = with("y = [20.0, 120.0]", "y = [-20.0, 120.0]").replace(
        "x = [10.0, 50.0]\ny = [20.0, 70.0]",
        "x = [-5.0, 5.0]\ny = [-5.0, 5.0]",
    );
    assert!(toml.contains("x = [-5.0, 5.0]"), "{toml}");
    assert_toml_refused(&toml, &["obstacles[0]", "covers the arm's base"]);
}

/// 24.11: a pair given three numbers is refused as one number is.
#[test]
fn a_pair_of_three_numbers_is_refused() {
    for (old, new) in [
        ("x = [-90.0, 90.0]", "x = [-90.0, 90.0, 5.0]"),
        ("start = [20.0, 72.0]", "start = [20.0, 72.0, 1.0]"),
        (
            "[[0.0, 40.0], [-10.0, 40.0]",
            "[[0.0, 40.0, 3.0], [-10.0, 40.0]",
        ),
        ("x = [10.0, 50.0]", "x = [10.0, 50.0, 60.0]"),
    ] {
        assert_toml_refused(&with(old, new), &["invalid length 3", "length 2"]);
    }
    let polygon = with(
        "[obstacles.rect]\nx = [10.0, 50.0]\ny = [20.0, 70.0]",
        "polygon = [[10.0, 20.0], [50.0, 20.0, 9.0], [50.0, 70.0]]",
    );
    assert_toml_refused(&polygon, &["invalid length 3"]);
}

/// 24.10, 24.13: weights and margins out of their documented ranges, and a margin that is
/// not a number, are refused by `train` and `run` alike, before any work.
#[test]
fn weights_and_margins_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let out = dir.path().join("nets");
    for (args, needle) in [
        (
            vec!["--position-weight", "1e300"],
            "--position-weight 1e300: must be a number in [0, 1000]",
        ),
        (
            vec!["--position-weight", "20", "--clearance-weight", "1e300"],
            "--clearance-weight 1e300: must be a number in [0, 1000]",
        ),
        (
            vec![
                "--position-weight",
                "20",
                "--clearance-weight",
                "1",
                "--clearance-margin",
                "1e300",
            ],
            "at most the mean link length 25",
        ),
        (
            vec!["--clearance-margin", "nan"],
            "--clearance-margin NaN: must be a finite length > 0",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["--scenario", "obstacle"]);
        let t = train(&data, &out, &a);
        assert_refused(&t, &[needle]);
        let r = run_into(small_obstacle(), &dir.path().join("run"), &args)
            .output()
            .unwrap();
        assert_refused(&r, &[needle]);
    }
    assert!(!out.exists() && !dir.path().join("run").exists());
}

/// 24.6: a signal that arrives during the swap waits for it and then tells the truth: the
/// folder holds the new output (exit 0). 24.16: SIGHUP, SIGQUIT and SIGUSR1 end a run as
/// SIGTERM does, with a message, no staging folder left, and 128 + the signal's number.
#[test]
fn signals_tell_the_truth_and_clean_up() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    assert!(generate_into(&out).status.success());
    let spawn = |stage: &str, secs: &str| {
        spawn_paused(generate_cmd(&out).args(["--seed", "7"]), stage, secs)
    };

    let before = snapshot(&out);
    let (code, rest) = signal(spawn("swapped", "2"), "TERM");
    assert_eq!(code, Some(0), "{rest}");
    assert!(rest.contains("after the output was complete"), "{rest}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"seed\": 7"),
        "the new output is in place"
    );
    assert_ne!(snapshot(&out), before);

    let before = snapshot(&out);
    for (sig, code) in [("HUP", 129), ("QUIT", 131), ("USR1", 138)] {
        let (got, rest) = signal(spawn("commit", "60"), sig);
        assert_eq!(got, Some(code), "{sig}: {rest}");
        assert!(rest.contains(&format!("interrupted (SIG{sig})")) && rest.contains("as it was"));
        assert!(snapshot(&out) == before, "{sig}: the folder changed");
        assert_eq!(siblings(&out), ["out"], "{sig}: nothing left beside it");
    }
}

/// 24.12: `view` checks a run folder as strictly as `train` checks a dataset.
#[test]
fn view_checks_the_run_folder() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("gen");
    assert!(generate_into(&run).status.success());
    let pristine: Vec<(String, Vec<u8>)> = snapshot(&run);
    let restore = || {
        for (name, bytes) in &pristine {
            std::fs::write(run.join(name), bytes).unwrap();
        }
    };
    let edit = |file: &str, f: &dyn Fn(&str) -> String| {
        let text = std::fs::read_to_string(run.join(file)).unwrap();
        std::fs::write(run.join(file), f(&text)).unwrap();
    };
    // The second line (the first row) with column `col` set to `v`.
    type Edit = Box<dyn Fn(&str) -> String>;
    fn first_row(col: usize, v: &'static str) -> Edit {
        Box::new(move |text: &str| {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let mut c: Vec<String> = lines[1].split(',').map(String::from).collect();
            c[col] = v.into();
            lines[1] = c.join(",");
            lines.join("\n") + "\n"
        })
    }
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("dataset.csv", first_row(4, "1e300"), "beta_1"),
        ("dataset.csv", first_row(2, "1e300"), "x"),
        ("dataset.csv", first_row(0, "4000"), "outside the"),
        (
            "seams.csv",
            Box::new(|t: &str| {
                t.lines().next().unwrap().to_string() + "\n999999,999999,4000000000,1,0,0,1,0.5\n"
            }),
            "leaves the",
        ),
        ("pools.csv", first_row(6, "18446744073709551615"), "kept"),
        (
            "pools.csv",
            Box::new(|t: &str| {
                let mut lines: Vec<&str> = t.lines().collect();
                let rows: Vec<&str> = lines[1..].to_vec();
                lines.extend(rows);
                lines.join("\n") + "\n"
            }),
            "listed twice",
        ),
    ];
    for (file, change, needle) in cases {
        edit(file, &*change);
        let v = view(&run, None);
        assert_refused(&v, &[file, needle]);
        restore();
    }
    // The size cap: a pools.csv over 64 MiB is refused before it is read.
    let big = std::fs::OpenOptions::new()
        .append(true)
        .open(run.join("pools.csv"))
        .unwrap();
    big.set_len(65 << 20).unwrap();
    let v = view(&run, None);
    assert_refused(&v, &["pools.csv", "64 MiB"]);
    restore();
    let v = view(&run, None);
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
}

/// 24.14: `train` refuses a folder `run` wrote, whose report describes its own networks.
#[test]
fn train_refuses_a_run_folder() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let r = run_into(small_obstacle(), &run, &["--runs", "1"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let before = snapshot(&run);
    let t = train(&run.join("dataset.csv"), &run, &[]);
    assert_refused(&t, &["a folder `run` wrote", "report.md"]);
    assert!(snapshot(&run) == before);
}

/// 24.19: a lock that cannot be made is named: its name too long for the file system (a
/// legal 240-character folder name), or a folder in its place.
#[test]
fn the_lock_is_named_when_it_is_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let long = dir.path().join("n".repeat(240));
    assert_refused(&generate_into(&long), &[".preselect-lock", "too long"]);
    let out = dir.path().join("out");
    std::fs::create_dir(dir.path().join(".out.preselect-lock")).unwrap();
    assert_refused(
        &generate_into(&out),
        &[".out.preselect-lock", "a folder is in its place"],
    );
}

/// 24.5: `report.md` shows a scenario's description as text: no raw HTML, no open comment.
/// 24.18: `view` names a bad network file once.
#[test]
fn a_description_is_escaped_and_a_bad_network_named_once() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("html.toml");
    let text = std::fs::read_to_string(small_obstacle()).unwrap();
    let description = "description = \"<b>bold</b> <!-- never closed & *stars*\"";
    let text = text
        .lines()
        .map(|l| {
            if l.starts_with("description = ") {
                description
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&f, text).unwrap();
    let run = dir.path().join("run");
    let r = run_into(&f, &run, &["--runs", "1"]).output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(
        report.contains("&lt;b&gt;bold&lt;/b&gt; &lt;!-- never closed &amp; \\*stars\\*"),
        "{report}"
    );
    assert!(
        !report.contains("<b>") && !report.contains("<!--"),
        "{report}"
    );

    std::fs::write(run.join("best-br.json"), "{ not a network").unwrap();
    let v = view(&run, None);
    let err = assert_refused(&v, &["best-br.json", "not a network file"]);
    assert_eq!(err.matches("best-br.json").count(), 1, "{err}");
}
