//! Spatial arms from URDF (SPEC 11), without a GPU: scenarios read and refused field by
//! field, the chain's kinematics against an independent product of exponentials written
//! here, the f32 kernel against the f64 one, every SIMD width against the scalar kernel
//! sample for sample, and every sample the kernel keeps checked again by the f64 checker.

use preselect::arm::spatial::SpatialArm;
use preselect::check::spatial::SpatialChecker;
use preselect::generate::fill_voxels;
use preselect::progress::Silent;
use preselect::sampling::cpu::Kernel;
use preselect::sampling::spatial::cpu::{SpatialSampler, SpatialTables};
use preselect::sampling::spatial::kernel::{self, SpatialParams, SpatialVerdict};
use preselect::sampling::{BatchResult, Draw, SampleBatch};
use preselect::scenario::Grid;
use preselect::scenario::spatial::{SpatialScenario, UrdfSource};
use preselect::scenario::{AnyScenario, ROBOTS, ScenarioError, spatial_builtin};
use preselect::tiles::Sample;
use rand::{RngExt, SeedableRng, rngs::StdRng};

fn own() -> SpatialScenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenarios/panda-shelf.toml"
    );
    match AnyScenario::resolve(path).expect("our own spatial scenario loads") {
        AnyScenario::Spatial(s) => *s,
        AnyScenario::Planar(_) => panic!("panda-shelf is spatial"),
    }
}

fn scenarios() -> Vec<SpatialScenario> {
    vec![
        spatial_builtin("panda").expect("panda"),
        spatial_builtin("iiwa7").expect("iiwa7"),
        own(),
    ]
}

// ---------------------------------------------------------------- reading and refusing

const TWO_LINKS: &str = r#"<robot name="t">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="x"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="KIND"><parent link="b"/><child link="c"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>MIMIC</joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="jx" type="fixed"><parent link="a"/><child link="x"/></joint>
</robot>"#;

fn scenario_text(base: &str, tip: &str, extra_arm: &str) -> String {
    format!(
        r#"name = "t"
path = [[0.3, 0.0, 0.2]]
[arm]
urdf = "t.urdf"
base_link = "{base}"
tip_link = "{tip}"
link_radius = 0.01
{extra_arm}
[area]
x = [-0.7, 0.7]
y = [-0.7, 0.7]
z = [0.0, 0.8]
voxel = 0.1
[smoothing]
keep = 2
"#
    )
}

fn load(urdf: &str, toml: &str) -> Result<SpatialScenario, ScenarioError> {
    let files = [("t.urdf", urdf)];
    SpatialScenario::from_toml_str(toml, &UrdfSource::Embedded(&files))
}

fn refusal(urdf: &str, toml: &str) -> String {
    let e = load(urdf, toml).expect_err("refused").to_string();
    assert!(!e.contains('\n'), "one line: {e}");
    e
}

#[test]
fn a_urdf_chain_is_read_with_its_limits_and_axes() {
    let urdf = TWO_LINKS.replace("KIND", "revolute").replace("MIMIC", "");
    let s = load(&urdf, &scenario_text("a", "d", "")).expect("valid");
    assert_eq!(s.n_joints(), 3);
    let names: Vec<&str> = s.chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j1", "j2", "j3"]);
    assert_eq!(s.limits, vec![[-1.0, 1.0], [-2.0, 2.0], [-2.0, 2.0]]);
    assert_eq!(s.radii, vec![0.01; 4]);
    // At q = 0 the arm lies along x at height 0.1.
    let e = s.arm().end_point(&[0.0; 3]);
    assert!((e[0] - 0.6).abs() < 1e-15 && e[1].abs() < 1e-15 && (e[2] - 0.1).abs() < 1e-15);
}

#[test]
fn every_refusal_names_its_joint_or_link_on_one_line() {
    let good = TWO_LINKS.replace("MIMIC", "");
    let text = scenario_text("a", "d", "");
    let e = refusal(&good.replace("KIND", "prismatic"), &text);
    assert!(e.contains("`j2`") && e.contains("prismatic"), "{e}");
    let e = refusal(&good.replace("KIND", "planar"), &text);
    assert!(e.contains("`j2`") && e.contains("planar"), "{e}");
    let mimic = TWO_LINKS
        .replace("KIND", "revolute")
        .replace("MIMIC", r#"<mimic joint="j1"/>"#);
    let e = refusal(&mimic, &text);
    assert!(e.contains("`j2`") && e.contains("mimic"), "{e}");
    let urdf = good.replace("KIND", "revolute");
    let e = refusal(&urdf, &scenario_text("a", "nope", ""));
    assert!(e.contains("`nope`") && e.contains("no link"), "{e}");
    let e = refusal(&urdf, &scenario_text("x", "d", ""));
    assert!(e.contains("`d`") && e.contains("`x`"), "not a chain: {e}");
    let e = refusal(&urdf, &scenario_text("c", "c", ""));
    assert!(
        e.contains("`c` and `c`") && e.contains("no moving joint"),
        "{e}"
    );
    let narrowed = "joint_limits_deg = [[-50, 50], [-150, 50], [-10, 10]]";
    let e = refusal(&urdf, &scenario_text("a", "d", narrowed));
    assert!(
        e.contains("arm.joint_limits_deg[1]") && e.contains("`j2`"),
        "{e}"
    );
    let e = refusal(
        &urdf,
        &scenario_text("a", "d", "allowed_contacts = [[1, 2]]"),
    );
    assert!(e.contains("arm.allowed_contacts[0]"), "{e}");
    let two = scenario_text("a", "d", "").replace("link_radius = 0.01", "link_radius = [0.1, 0.1]");
    let e = refusal(&urdf, &two);
    assert!(e.contains("arm.link_radius") && e.contains("(4)"), "{e}");
}

#[test]
fn a_spatial_scenario_shown_loads_back_equal() {
    for name in preselect::scenario::SPATIAL_BUILTIN_NAMES {
        let s = spatial_builtin(name).expect("built-in");
        let back = SpatialScenario::from_toml_str(&s.to_toml(), &UrdfSource::Embedded(&ROBOTS))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // The file with its fitness weights made explicit, as `show` writes them.
        let mut explicit = s.file.clone();
        explicit.fitness = Some(s.fitness());
        assert_eq!(back.file, explicit);
        assert_eq!(back.chain, s.chain);
        assert_eq!(back.radii, s.radii);
        assert_eq!(back.fitness(), s.fitness());
    }
}

#[test]
fn a_planar_command_refuses_a_spatial_scenario_by_name() {
    let e = preselect::scenario::Scenario::resolve("panda").expect_err("spatial");
    assert!(
        matches!(e, ScenarioError::Spatial(ref n) if n == "panda"),
        "{e}"
    );
}

// ---------------------------------------------------------------- kinematics

fn rot(axis: [f64; 3], q: f64) -> [[f64; 3]; 3] {
    let [x, y, z] = axis;
    let (s, c) = q.sin_cos();
    let v = 1.0 - c;
    [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
}

fn rpy(r: [f64; 3]) -> [[f64; 3]; 3] {
    let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
    };
    mul(
        rot([0.0, 0.0, 1.0], r[2]),
        mul(rot([0.0, 1.0, 0.0], r[1]), rot([1.0, 0.0, 0.0], r[0])),
    )
}

/// A homogeneous transform as a 4x4 matrix.
type H = [[f64; 4]; 4];

fn h(r: [[f64; 3]; 3], t: [f64; 3]) -> H {
    std::array::from_fn(|i| {
        if i == 3 {
            [0.0, 0.0, 0.0, 1.0]
        } else {
            [r[i][0], r[i][1], r[i][2], t[i]]
        }
    })
}

fn hmul(a: &H, b: &H) -> H {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|k| a[i][k] * b[k][j]).sum()))
}

/// The points p_0..p_n, e by the URDF's own recipe, as 4x4 products: each joint's fixed
/// predecessors, its origin (xyz, rpy) and the turn about its axis by Rodrigues' formula.
fn independent_points(s: &SpatialScenario, q: &[f64]) -> Vec<[f64; 3]> {
    let id = h(rpy([0.0; 3]), [0.0; 3]);
    let mut t = id;
    let mut pts = vec![[0.0; 3]];
    for (j, &qi) in s.chain.joints.iter().zip(q) {
        for &(xyz, r) in &j.urdf.fixed_before {
            t = hmul(&t, &h(rpy(r), xyz));
        }
        t = hmul(&t, &h(rpy(j.urdf.rpy), j.urdf.xyz));
        t = hmul(&t, &h(rot(j.urdf.axis, qi), [0.0; 3]));
        pts.push([t[0][3], t[1][3], t[2][3]]);
    }
    for &(xyz, r) in &s.chain.tip_fixed {
        t = hmul(&t, &h(rpy(r), xyz));
    }
    let tool = s.file.arm.tool_offset;
    pts.push(std::array::from_fn(|i| {
        (0..3).map(|k| t[i][k] * tool[k]).sum::<f64>() + t[i][3]
    }));
    pts
}

fn random_q(s: &SpatialScenario, rng: &mut StdRng) -> Vec<f64> {
    s.limits
        .iter()
        .map(|[lo, hi]| rng.random_range(*lo..=*hi))
        .collect()
}

#[test]
fn the_chains_kinematics_are_an_independent_product_of_exponentials_to_1e_12() {
    for s in scenarios() {
        let arm: SpatialArm = s.arm();
        let mut rng = StdRng::seed_from_u64(7);
        let mut worst = 0.0f64;
        for _ in 0..1000 {
            let q = random_q(&s, &mut rng);
            let (a, b) = (arm.points(&q), independent_points(&s, &q));
            assert_eq!(a.len(), s.n_joints() + 2);
            for (x, y) in a.iter().zip(&b) {
                for k in 0..3 {
                    worst = worst.max((x[k] - y[k]).abs());
                }
            }
        }
        eprintln!("{}: worst |FK - PoE| {worst:.1e} m", s.name());
        assert!(worst <= 1e-12, "{}: {worst:e}", s.name());
    }
}

#[test]
fn the_built_in_robots_have_the_data_sheets_dimensions() {
    // iiwa 7 R800 (KUKA): 0.340 to joint 2, 0.400, 0.400, 0.126 to the flange; straight up
    // at q = 0. Panda (Franka): 0.333, 0.316, 0.0825, 0.384, 0.088, flange 0.107.
    let iiwa = spatial_builtin("iiwa7").expect("iiwa7");
    let e = iiwa.arm().end_point(&[0.0; 7]);
    assert!((e[2] - 1.266).abs() < 1e-9 && e[0].abs() < 1e-12, "{e:?}");
    let panda = spatial_builtin("panda").expect("panda");
    let e = panda.arm().end_point(&[0.0; 7]);
    assert!(
        (e[0] - 0.088).abs() < 1e-9 && (e[2] - 0.926).abs() < 1e-9,
        "{e:?}"
    );
    assert_eq!(ROBOTS.len(), 2);
}

#[test]
fn the_f32_kernel_follows_the_f64_kinematics() {
    for s in scenarios() {
        let p = SpatialParams::new(&s, &s.grid(), 1);
        let arm = s.arm();
        let mut worst = 0.0f64;
        for index in 0..2000 {
            let q = kernel::draw(&p, 0, index, &p.limits[..s.n_joints()]);
            let pose = kernel::fk(&p, q);
            let q64: Vec<f64> = q[..s.n_joints()].iter().map(|&v| v as f64).collect();
            for (a, b) in pose.p.iter().zip(arm.points(&q64)) {
                for k in 0..3 {
                    worst = worst.max((a[k] as f64 - b[k]).abs());
                }
            }
            for (i, [lo, hi]) in s.limits.iter().enumerate() {
                assert!(
                    (q[i] as f64) >= *lo && (q[i] as f64) <= *hi,
                    "{}: joint {i} drawn outside its limits",
                    s.name()
                );
            }
        }
        eprintln!("{}: worst f32 point error {worst:.1e} m", s.name());
        assert!(worst < 5e-6, "{}: {worst:e}", s.name());
    }
}

// ---------------------------------------------------------------- the sampler

/// Samples `first .. first + count` from the joint limits, the pools at `thresholds`.
fn draw_range(
    sampler: &SpatialSampler,
    p: &SpatialParams,
    grid: &Grid,
    thresholds: &[f32],
    first: u64,
    count: u64,
) -> BatchResult {
    let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
    let t = SpatialTables {
        params: p,
        active: &active,
        boxes: &[],
        thresholds,
    };
    let batch = SampleBatch {
        stream: 0,
        draw: Draw::Range { first, count },
    };
    sampler.run(&t, &batch)
}

fn run(s: &SpatialScenario, kernel: Kernel, count: u64) -> BatchResult {
    let grid = s.grid();
    let p = SpatialParams::new(s, &grid, 3);
    let sampler = SpatialSampler::new(2).with_lanes(kernel.lanes());
    assert_eq!(
        sampler.kernel(),
        kernel,
        "the sampler runs the kernel asked for"
    );
    let open = vec![f32::NEG_INFINITY; grid.len()];
    draw_range(&sampler, &p, &grid, &open, 5, count)
}

/// `kernel`'s results on every scenario equal the scalar kernel's, sample for sample.
fn same_as_scalar(kernel: Kernel) {
    for s in scenarios() {
        let mut scalar = run(&s, Kernel::Scalar, 1 << 16);
        scalar.candidates.sort_by_key(|c| c.index);
        assert!(
            scalar.candidates.len() > 100,
            "{}: too few survivors",
            s.name()
        );
        let mut v = run(&s, kernel, 1 << 16);
        v.candidates.sort_by_key(|c| c.index);
        let at = format!("{} on {}", s.name(), kernel.name());
        assert_eq!(v.samples, scalar.samples, "{at}");
        assert_eq!(v.landed, scalar.landed, "{at}");
        assert_eq!(v.feasible, scalar.feasible, "{at}");
        assert_eq!(v.candidates.len(), scalar.candidates.len(), "{at}");
        for (a, b) in v.candidates.iter().zip(&scalar.candidates) {
            assert_eq!(a.fitness.to_bits(), b.fitness.to_bits(), "{at}");
            assert_eq!(
                (a.index, a.tile, a.beta, a.end),
                (b.index, b.tile, b.beta, b.end)
            );
        }
    }
}

#[test]
#[cfg_attr(not(cpu_avx2), ignore = "this CPU lacks AVX2 and FMA")]
fn the_avx2_lanes_are_the_scalar_kernel_sample_for_sample() {
    same_as_scalar(Kernel::Avx2x8);
}

#[test]
#[cfg_attr(not(cpu_avx512), ignore = "this CPU lacks AVX-512")]
fn the_avx512_lanes_are_the_scalar_kernel_sample_for_sample() {
    same_as_scalar(Kernel::Avx512x16);
}

#[test]
fn every_kept_sample_passes_s1_to_s5_in_f64_and_every_verdict_is_counted() {
    for s in scenarios() {
        let grid = s.grid();
        let p = SpatialParams::new(&s, &grid, 3);
        let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
        let checker = SpatialChecker::new(&s);
        let n = s.n_joints();
        let mut counts = std::collections::HashMap::new();
        let (mut feasible, mut disagree) = (0u32, 0u32);
        for index in 0..20_000 {
            let o = kernel::evaluate(&p, 0, index, &p.limits[..n], &active, &[]);
            *counts.entry(o.verdict).or_insert(0u32) += 1;
            if o.verdict == SpatialVerdict::Area {
                continue;
            }
            let q: Vec<f64> = o.pose.q[..n].iter().map(|&v| v as f64).collect();
            let v = checker.violations(&q);
            if o.verdict == SpatialVerdict::Feasible {
                feasible += 1;
                assert!(
                    v.is_empty(),
                    "{}: sample {index} kept but breaks {v:?}",
                    s.name()
                );
                let e = s.arm().end_point(&q);
                assert_eq!(grid.voxel_of(e), Some(o.voxel as usize), "{}", s.name());
            } else if v.is_empty() {
                // f32 and f64 may differ at a boundary; rare.
                disagree += 1;
            }
        }
        eprintln!("{}: verdicts {counts:?}, {feasible} feasible", s.name());
        assert!(feasible > 200, "{}: the test tests little", s.name());
        assert!(
            disagree <= 2,
            "{}: {disagree} refusals the f64 check does not see",
            s.name()
        );
    }
}

// ---------------------------------------------------------------- smoothing over voxels

#[test]
fn smoothing_grows_through_voxel_faces_with_every_joint_within_delta() {
    use preselect::generate::SpatialRepair;
    use preselect::scenario::Order;
    use preselect::smoothing::{Rules, StartPose, Stop, choose_start, seams, smooth};
    let mut s = spatial_builtin("panda").expect("panda");
    (s.file.sampling.pool, s.file.sampling.budget) = (40, 1 << 23);
    let grid = s.grid();
    assert!(grid.layers > 1);
    let n = s.n_joints();
    let sampler = SpatialSampler::new(2);
    // Generation's own rounds and stopping rule, over the voxels.
    let generated =
        fill_voxels(&s, &grid, &sampler, &Silent).expect("the CPU sampler does not fail");
    assert_eq!(generated.drawn, 1 << 23, "{:?}", generated.stop.reason);
    let pools = generated.sorted();
    let reached = (0..grid.len())
        .filter(|&t| generated.pools.feasible[t] > 0)
        .count();
    let full = (0..grid.len()).filter(|&t| pools[t].len() == 40).count();
    let limits: Vec<[f32; 2]> = s
        .limits
        .iter()
        .map(|&[lo, hi]| [lo as f32, hi as f32])
        .collect();
    let reachable = vec![true; grid.len()];
    let delta = 0.5;
    let rules = Rules {
        grid: &grid,
        n,
        delta,
        keep: 5,
        limits: &limits,
        order: Order::BreadthFirst,
        path: &[],
        repair: 20_000,
        reachable: &reachable,
        motion: None,
        near_path: &[],
        stop: Stop::default(),
    };
    let choice = choose_start(&rules, &pools).expect("a voxel holds samples");
    let start = StartPose {
        tile: choice.chosen.tile,
        pose: None,
    };
    let mut repair = SpatialRepair::new(&sampler, &s, &grid);
    let t = std::time::Instant::now();
    let sm = smooth(&rules, pools.clone(), start, None, &mut repair)
        .expect("the CPU sampler does not fail")
        .expect("the start holds samples");
    let seconds = t.elapsed().as_secs_f64();
    let near = |a: usize, b: usize| {
        let (x, y) = (grid.cell(a), grid.cell(b));
        (0..3).map(|k| x[k].abs_diff(y[k])).sum::<usize>() == 1
    };
    let (mut filled, mut through_z) = (0, 0);
    for t in 0..grid.len() {
        let rows = &sm.tiles[t];
        if rows.is_empty() {
            continue;
        }
        filled += 1;
        assert!(grid.active[t], "voxel {t} inactive but filled");
        let parent = sm.parent[t].expect("a filled voxel has a reference");
        if parent == t {
            continue;
        }
        assert!(
            near(t, parent),
            "voxel {t}'s reference {parent} is not a face neighbour"
        );
        through_z += (grid.cell(t)[2] != grid.cell(parent)[2]) as usize;
        let reference = sm.tiles[parent][0].beta;
        for r in rows {
            for i in 0..n {
                let d = (r.beta[i] as f64 - reference[i] as f64).abs();
                assert!(d <= delta, "voxel {t} joint {i}: {d} from its reference");
            }
        }
    }
    // Seams, recomputed here over every face-adjacent pair of filled voxels.
    let best = sm.best_rows();
    let found = seams(&grid, &best, n, delta);
    let mut expected = 0;
    for a in 0..grid.len() {
        for b in a + 1..grid.len() {
            let (Some(x), Some(y)) = (best[a], best[b]) else {
                continue;
            };
            if near(a, b) && (0..n).any(|i| (x[i] as f64 - y[i] as f64).abs() > delta) {
                expected += 1;
                assert!(
                    found.iter().any(|s| (s.a, s.b) == (a, b)),
                    "seam {a}-{b} missed"
                );
            }
        }
    }
    assert_eq!(found.len(), expected);
    let kept = (0..grid.len())
        .filter(|&t| sm.tiles[t].len() >= rules.keep)
        .count();
    eprintln!(
        "panda: generation reached {reached} voxels and filled {full} pools of 40; the pass \
         filled {filled} of {} active voxels ({kept} with keep rows), {through_z} through a z \
         face, {} components, {} seams, {} repair samples, {seconds:.1} s",
        grid.active_count(),
        sm.components(),
        found.len(),
        repair.drawn
    );
    assert!(
        filled * 2 > grid.active_count(),
        "the pass reached few voxels"
    );
    assert!(
        sm.components() * 20 < filled,
        "{} components for {filled} voxels: repair did not join them",
        sm.components()
    );
    assert!(
        through_z > 0,
        "no reference across a z face: not a 3-D pass"
    );
    views_of(&s, &grid, &sm.tiles, rules.keep);
}

/// The three views of the smoothed voxels, with the pose of each path point's voxel: the
/// picture's size, and known points where they must land.
fn views_of(s: &SpatialScenario, grid: &Grid, rows: &[Vec<Sample>], keep: usize) {
    use preselect::render::TileShade;
    use preselect::render::views::{SpatialFigure, VIEWS, layout_of, spatial_view, views_image};
    let shades: Vec<TileShade> = (0..grid.len())
        .map(|t| match rows[t].len() {
            _ if !grid.active[t] => TileShade::Inactive,
            0 => TileShade::Unreachable,
            k if k < keep => TileShade::Short,
            _ => TileShade::Component(0),
        })
        .collect();
    let arm = s.arm();
    let n = s.n_joints();
    let poses: Vec<Vec<[f64; 3]>> = s
        .file
        .path
        .iter()
        .filter_map(|&p| grid.voxel_of(p))
        .filter_map(|v| rows[v].first())
        .map(|r| arm.points(&r.beta[..n].iter().map(|&b| b as f64).collect::<Vec<_>>()))
        .collect();
    assert_eq!(
        poses.len(),
        s.file.path.len(),
        "every path point's voxel holds a row"
    );
    let fig = SpatialFigure {
        title: s.name(),
        grid,
        shades: &shades,
        obstacles: &s.obstacles,
        floor: s.file.feasibility.floor,
        path: &s.file.path,
        poses: &poses,
        radii: &s.radii,
    };
    let img = views_image(&fig);
    // docs/figures.sh names README's copy; else the picture goes to the temporary folder.
    let out = std::env::var_os("PRESELECT_VIEWS_PNG").map_or_else(
        || std::env::temp_dir().join(format!("{}-views.png", s.name())),
        std::path::PathBuf::from,
    );
    img.save(&out).expect("a PNG");
    eprintln!("wrote {}", out.display());
    let bare = views_image(&SpatialFigure { poses: &[], ..fig });
    let bare_view = spatial_view(&layout_of(0), &SpatialFigure { poses: &[], ..fig }, 0, 1);
    let widths: u32 = (0..VIEWS.len()).map(|k| layout_of(k).width).sum();
    assert_eq!((img.width(), img.height()), (widths, layout_of(0).height));
    // Without the poses, the box's centre seen from above is the obstacle's grey; the first
    // path point seen from the front is the path's red.
    let preselect::scenario::spatial::Shape::Box(b) = s.obstacles[0] else {
        panic!("panda's obstacle is a box")
    };
    let centre = [(b.x[0] + b.x[1]) / 2.0, (b.y[0] + b.y[1]) / 2.0];
    let (px, py) = bare_view.pixel(centre).expect("in view");
    let c = bare.get_pixel(px, py).0;
    assert!(
        c[0] < 150 && c[1] < 150 && c[2] < 150,
        "box centre from above: {c:?}"
    );
    let p = s.file.path[0];
    let front = spatial_view(&layout_of(1), &fig, 0, 2);
    let (px, py) = front.pixel([p[0], p[2]]).expect("in view");
    let c = img.get_pixel(px + layout_of(0).width, py).0;
    assert!(c[0] > 150 && c[1] < 100, "path point from the front: {c:?}");
}

#[test]
fn the_papers_order_is_refused_over_voxels() {
    let urdf = TWO_LINKS.replace("KIND", "revolute").replace("MIMIC", "");
    let text = scenario_text("a", "d", "").replace("keep = 2", "keep = 2\norder = \"paper\"");
    let e = refusal(&urdf, &text);
    assert!(e.contains("smoothing.order"), "{e}");
}
