//! Tells the tests what the building CPU runs (`cargo test` builds and runs on one machine),
//! so that a vector kernel this CPU lacks shows as ignored rather than as passed.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo::rustc-check-cfg=cfg(cpu_avx2)");
    println!("cargo::rustc-check-cfg=cfg(cpu_avx512)");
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
