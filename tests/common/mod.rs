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

/// `generate` of the built-in `obstacle` on the CPU into `out`, quietly.
pub fn generate_into(out: &std::path::Path) -> Output {
    bin()
        .args([
            "generate",
            "-q",
            "--backend",
            "cpu",
            "-s",
            "obstacle",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap()
}
