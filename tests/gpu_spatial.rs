//! The spatial kernel on a GPU against the CPU's, sample by sample and bit for bit: the
//! angles, the end point, the voxel, the verdict and the fitness of every sample, on both
//! built-ins and a scenario of our own, from the limits, past 2^32 and from refinement
//! boxes. On a Linux machine without a Vulkan driver it is ignored (`build.rs`); where a
//! driver is installed but no adapter opens it prints `SKIP` and passes; with
//! `PRESELECT_REQUIRE_GPU=1` (CI, with lavapipe) either fails.

use preselect::sampling::gpu::find_adapter;
use preselect::sampling::kernel::JointBox;
use preselect::sampling::spatial::gpu::{SpatialGpu, SpatialProbeOut};
use preselect::sampling::spatial::kernel::{self, FLAG_REFINE, SpatialParams, SpatialVerdict};
use preselect::scenario::spatial::SpatialScenario;
use preselect::scenario::{AnyScenario, spatial_builtin};

fn gpu_or_skip(test: &str) -> Option<SpatialGpu> {
    let opened = find_adapter(false).and_then(|a| SpatialGpu::new(&a).map_err(|e| e.to_string()));
    match opened {
        Ok(g) => {
            eprintln!("spatial gpu tests on {}", g.adapter_name());
            Some(g)
        }
        Err(why) => {
            if std::env::var("PRESELECT_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("PRESELECT_REQUIRE_GPU=1 but no GPU: {why}");
            }
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "SKIP {test}: no GPU to test on: {why}");
            None
        }
    }
}

fn own() -> SpatialScenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenarios/panda-shelf.toml"
    );
    match AnyScenario::resolve(path).expect("loads") {
        AnyScenario::Spatial(s) => *s,
        AnyScenario::Planar(_) => panic!("spatial"),
    }
}

/// Samples `first .. first + count` on the GPU and the scalar kernel; the number of
/// feasible ones. Every output must agree bit for bit.
fn compare(
    g: &SpatialGpu,
    s: &SpatialScenario,
    p: &SpatialParams,
    boxes: &[JointBox],
    src: &[JointBox],
    first: u64,
    count: u64,
) -> usize {
    let grid = s.grid();
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    let out: Vec<SpatialProbeOut> = g
        .probe(p, &active, boxes, src, 0, first, count)
        .expect("the probe runs");
    assert_eq!(out.len() as u64, count);
    let n = s.n_joints();
    let mut feasible = 0;
    for (k, o) in out.iter().enumerate() {
        let index = first + k as u64;
        let c = kernel::evaluate(p, 0, index, src, &active, boxes);
        let at = format!("{} sample {index}", s.name());
        for i in 0..n {
            assert_eq!(o.q[i].to_bits(), c.pose.q[i].to_bits(), "{at}: angle {i}");
        }
        for k in 0..3 {
            assert_eq!(
                o.end[k].to_bits(),
                c.pose.p[n + 1][k].to_bits(),
                "{at}: end {k}"
            );
        }
        assert_eq!(o.voxel, c.voxel, "{at}: voxel");
        assert_eq!(
            SpatialVerdict::from_code(o.verdict),
            Some(c.verdict),
            "{at}: verdict"
        );
        assert_eq!(o.fitness.to_bits(), c.fitness.to_bits(), "{at}: fitness");
        feasible += (c.verdict == SpatialVerdict::Feasible) as usize;
    }
    feasible
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn the_gpu_gives_the_same_survivors_and_fitness_bit_for_bit() {
    let Some(g) = gpu_or_skip("the_gpu_gives_the_same_survivors_and_fitness_bit_for_bit") else {
        return;
    };
    let scenarios = [
        spatial_builtin("panda").expect("panda"),
        spatial_builtin("iiwa7").expect("iiwa7"),
        own(),
    ];
    for s in &scenarios {
        let p = SpatialParams::new(s, &s.grid(), 11);
        let limits = &p.limits[..s.n_joints()];
        let feasible = compare(&g, s, &p, &[], limits, 0, 1 << 17)
            + compare(&g, s, &p, &[], limits, (1 << 32) - 5000, 10_000);
        eprintln!(
            "{}: {feasible} feasible of {} samples agree",
            s.name(),
            (1 << 17) + 10_000
        );
        assert!(feasible > 1000, "{}: the test tests little", s.name());
    }
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn refinement_boxes_agree_bit_for_bit() {
    let Some(g) = gpu_or_skip("refinement_boxes_agree_bit_for_bit") else {
        return;
    };
    let s = spatial_builtin("panda").expect("panda");
    let grid = s.grid();
    let mut p = SpatialParams::new(&s, &grid, 5);
    p.flags |= FLAG_REFINE;
    let n = s.n_joints();
    // Every voxel allows the same box: a third of each joint's range about a pose.
    let pose = [0.3f32, -0.4, 0.2, -2.0, 0.1, 1.8, 0.5];
    let allowed: Vec<JointBox> = (0..n)
        .map(|i| {
            let h = p.limits[i][1] / 3.0;
            [pose[i], h, pose[i] - h, pose[i] + h]
        })
        .collect();
    let boxes: Vec<JointBox> = (0..grid.len()).flat_map(|_| allowed.clone()).collect();
    let feasible = compare(&g, &s, &p, &boxes, &allowed, 77, 1 << 16);
    eprintln!("panda, refinement boxes: {feasible} feasible agree");
    assert!(feasible > 0, "nothing feasible inside the box");
}
