//! Choosing the executor, through the built binary: `--backend gpu` without a usable
//! adapter fails with a message that suggests `--backend cpu`; `--backend auto` without a
//! hardware adapter samples on the CPU and says why in one line.

use std::process::Command;

fn preselect() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_preselect"));
    // Mesa's device-select layer prints XDG_RUNTIME_DIR noise without a display.
    c.env("NODEVICE_SELECT", "1");
    c
}

#[test]
fn gpu_without_a_matching_adapter_fails_and_suggests_the_cpu() {
    let out = preselect()
        .args([
            "bench",
            "--backend",
            "gpu",
            "--no-generate",
            "--seconds",
            "0.01",
        ])
        .args(["--repeats", "1", "--quiet"])
        .env("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")
        .output()
        .expect("the binary runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    // Names the adapter asked for, or says there is none at all.
    assert!(
        err.contains("no-such-adapter-anywhere") || err.contains("no wgpu adapter"),
        "{err}"
    );
    assert!(err.contains("--backend cpu"), "{err}");
}

#[test]
fn auto_without_a_hardware_adapter_samples_on_the_cpu_saying_why() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = preselect()
        .args(["generate", "--scenario", "free", "--budget", "16777216"])
        .args(["--backend", "auto", "--out"])
        .arg(dir.path())
        .env("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")
        .output()
        .expect("the binary runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let why: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("backend: cpu (no hardware GPU"))
        .collect();
    assert_eq!(why.len(), 1, "{err}");
    assert!(
        why[0].contains("no-such-adapter-anywhere") || why[0].contains("no wgpu adapter"),
        "{err}"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("summary.json")).expect("summary.json"),
    )
    .expect("json");
    assert!(
        summary["backend"]
            .as_str()
            .expect("a string")
            .starts_with("cpu")
    );
    assert!(summary["adapter"].is_null());
}
