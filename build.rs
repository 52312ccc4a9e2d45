//! Tells the tests what the building machine has (`cargo test` builds and runs on one
//! machine), so that a test with nothing to run on shows as ignored rather than as passed:
//! a vector kernel this CPU lacks, a Vulkan driver (Linux: no loader or no ICD file) or a
//! Chromium-family browser. Where CI requires the GPU or the browser
//! (`PRESELECT_REQUIRE_GPU=1`, `PRESELECT_REQUIRE_BROWSER=1`) nothing is ignored: a missing
//! one fails its tests.

use std::path::Path;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=tests/support/find_browser.rs");
    println!("cargo::rustc-check-cfg=cfg(cpu_avx2)");
    println!("cargo::rustc-check-cfg=cfg(cpu_avx512)");
    println!("cargo::rustc-check-cfg=cfg(no_gpu)");
    println!("cargo::rustc-check-cfg=cfg(no_browser)");
    for var in [
        "PATH",
        "PRESELECT_BROWSER",
        "PRESELECT_REQUIRE_GPU",
        "PRESELECT_REQUIRE_BROWSER",
    ] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    let required = |var: &str| std::env::var(var).is_ok_and(|v| v == "1");
    if !required("PRESELECT_REQUIRE_GPU") && !vulkan_installed() {
        println!("cargo::rustc-cfg=no_gpu");
    }
    if !required("PRESELECT_REQUIRE_BROWSER") && find_browser().is_none() {
        println!("cargo::rustc-cfg=no_browser");
    }
    #[cfg(target_arch = "x86_64")]
    {
        // Only when the build is for this machine's own kind of CPU.
        if std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() == Ok("x86_64") {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") && has!("fma") {
                println!("cargo::rustc-cfg=cpu_avx2");
            }
            if has!("avx512f")
                && has!("avx512bw")
                && has!("avx512dq")
                && has!("avx512vl")
                && has!("avx2")
                && has!("fma")
            {
                println!("cargo::rustc-cfg=cpu_avx512");
            }
        }
    }
}

/// Linux without a Vulkan loader or an ICD file has no adapter for the GPU tests (they ask
/// for Vulkan). Elsewhere nothing is assumed: the tests find out at run time.
fn vulkan_installed() -> bool {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("linux") {
        return true;
    }
    let loader = [
        "/usr/lib/x86_64-linux-gnu/libvulkan.so.1",
        "/usr/lib/aarch64-linux-gnu/libvulkan.so.1",
        "/usr/lib64/libvulkan.so.1",
        "/usr/lib/libvulkan.so.1",
        "/usr/local/lib/libvulkan.so.1",
    ]
    .iter()
    .any(|p| Path::new(p).exists());
    let icd = [
        "/usr/share/vulkan/icd.d",
        "/etc/vulkan/icd.d",
        "/usr/local/share/vulkan/icd.d",
    ]
    .iter()
    .filter_map(|d| std::fs::read_dir(d).ok())
    .flatten()
    .flatten()
    .any(|e| e.path().extension().is_some_and(|x| x == "json"));
    loader && icd
}

include!("tests/support/find_browser.rs");
