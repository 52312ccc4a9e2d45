//! What the suites share: the binary, a built-in scenario's TOML, and the one-line refusal
//! every bad input must get. (Each suite uses a part; the rest is not dead code.)
#![allow(dead_code)]

use std::process::{Command, Output};

/// The `preselect` binary cargo built for the tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_preselect"))
}

/// `preselect scenario show NAME`: the scenario's TOML with every default explicit.
pub fn show(name: &str) -> String {
    let out = bin().args(["scenario", "show", name]).output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

/// Bad input: exit 2, no panic, one line on stderr naming every needle. Returns the line.
pub fn assert_refused(out: &Output, needles: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{needles:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    err
}

/// The names in `dir`, sorted.
pub fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The built-in `obstacle` with pools of 300 (600 rows, as the built-in's): a whole
/// `generate` in about a second, for the tests of folders, links and signals. Written once
/// per test binary into cargo's scratch folder for integration tests.
pub fn small_obstacle() -> &'static std::path::Path {
    static FILE: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    FILE.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
        let f = dir.join("small-obstacle.toml");
        let text = show("obstacle").replace("pool = 5000", "pool = 300");
        assert!(text.contains("pool = 300"), "{text}");
        // Each binary writes its own copy and renames it into place: whole, whoever wins.
        let tmp = dir.join(format!(".small-obstacle-{}.toml", std::process::id()));
        std::fs::write(&tmp, text).unwrap();
        std::fs::rename(&tmp, &f).unwrap();
        f
    })
}

/// `generate` of [`small_obstacle`] on the CPU into `out`, quietly, to run or spawn.
pub fn generate_cmd(out: &std::path::Path) -> Command {
    let mut c = bin();
    c.args(["generate", "-q", "--backend", "cpu", "-s"])
        .arg(small_obstacle())
        .arg("--out")
        .arg(out);
    c
}

/// [`generate_cmd`], run to its end.
pub fn generate_into(out: &std::path::Path) -> Output {
    generate_cmd(out).output().unwrap()
}

/// A command spawned with its stderr read: [`spawn_paused`] gives it, [`signal`] ends it.
pub struct Paused {
    pub child: std::process::Child,
    pub stderr: std::io::BufReader<std::process::ChildStderr>,
}

/// Spawns `c` to wait `secs` at the pause point `stage` (`PRESELECT_PAUSE_AT`), and
/// returns once it says it is there.
pub fn spawn_paused(c: &mut Command, stage: &str, secs: &str) -> Paused {
    let mut child = c
        .env("PRESELECT_PAUSE_AT", stage)
        .env("PRESELECT_PAUSE_S", secs)
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut stderr, &mut line).unwrap();
    assert_eq!(line.trim(), format!("paused at {stage}"));
    Paused { child, stderr }
}

/// Sends `sig` (`INT`, `TERM`, ...) to the paused command and returns its exit code and
/// the rest of its stderr.
pub fn signal(mut p: Paused, sig: &str) -> (Option<i32>, String) {
    let kill = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(p.child.id().to_string())
        .status()
        .unwrap();
    assert!(kill.success());
    let status = p.child.wait().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut p.stderr, &mut rest).unwrap();
    (status.code(), rest)
}

/// A network file's training record with nothing trained (`method`, run 1, seed 1, no
/// epochs, every optional field empty): tests set what they check with `..training_info(m)`.
pub fn training_info(method: &str) -> preselect::nn::json::TrainingInfo {
    preselect::nn::json::TrainingInfo {
        method: method.into(),
        run: 1,
        seed: 1,
        epochs: 0,
        final_performance: 0.0,
        objective: None,
        position_weight: 0.0,
        clearance_weight: 0.0,
        clearance_margin: None,
        end_point_rms: None,
        gamma: None,
        stop_reason: "untrained".into(),
        seconds: 0.0,
        rows: 0,
        validation_performance: None,
        test_performance: None,
        best_epoch: None,
        finetuned_from: None,
        near_path: None,
        end_point_stage: None,
    }
}
