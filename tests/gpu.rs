//! GPU against CPU, stage by stage: random bits, verdicts and tiles (exact but for
//! documented boundary cases), positions and fitness (a stated tolerance), candidates, and
//! the whole obstacle-refined dataset. On a Linux machine without a Vulkan driver they are
//! ignored (`build.rs`); where a driver is installed but no adapter opens, each test prints
//! `SKIP` and passes; with `PRESELECT_REQUIRE_GPU=1` (CI, with lavapipe) either fails.

use preselect::generate;
use preselect::sampling::gpu::{self, GpuSampler, ProbeOut};
use preselect::sampling::kernel::{self, FLAG_F5, FLAG_F6, Source, Verdict};
use preselect::sampling::passes::sample_key;
use preselect::sampling::source;
use preselect::sampling::{
    Backend, BackendChoice, BatchResult, Draw, GpuBackend, JointBox, Params, SampleBatch, Tables,
};
use preselect::scenario::{Grid, MAX_LINKS, Obstacle, Scenario, builtin};
use rayon::prelude::*;
use std::sync::{Mutex, MutexGuard, OnceLock};

#[path = "gpu/boundary.rs"]
mod boundary;
use boundary::boundary_distance;

/// One GPU backend for the whole test binary: lavapipe with two cores is no place for
/// several devices at once. Err: why there is none.
static GPU: OnceLock<Result<Mutex<Backend>, String>> = OnceLock::new();

fn gpu_or_skip(test: &str) -> Option<MutexGuard<'static, Backend>> {
    let g = GPU.get_or_init(|| {
        let opened = gpu::find_adapter(false).and_then(|a| {
            GpuSampler::new(&a)
                .map_err(|e| e.to_string())
                .map(|sampler| Backend::Gpu(Box::new(GpuBackend::new(sampler, 0, false))))
        });
        opened.map(|b| {
            eprintln!("gpu tests on {}", b.describe());
            Mutex::new(b)
        })
    });
    match g {
        Ok(m) => Some(m.lock().unwrap_or_else(|e| e.into_inner())),
        Err(why) => {
            if std::env::var("PRESELECT_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("PRESELECT_REQUIRE_GPU=1 but no GPU: {why}");
            }
            // Straight to the file descriptor: the test harness would hide an eprintln!.
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "SKIP {test}: no GPU to test on: {why}");
            None
        }
    }
}

fn sampler(b: &mut Backend) -> &mut GpuSampler {
    match b {
        Backend::Gpu(g) => &mut g.sampler,
        Backend::Cpu(_) => unreachable!("the test backend is a GPU"),
    }
}

struct Setup {
    params: Params,
    active: Vec<u32>,
    boxes: Vec<JointBox>,
    thresholds: Vec<f32>,
}

impl Setup {
    fn new(s: &Scenario) -> Self {
        let grid = Grid::new(s);
        let params = Params::new(s, &grid, s.sampling.seed);
        let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
        let n = s.n_links();
        // Allowed boxes of varied widths around one feasible pose, so that F6 both passes
        // and fails, as in refinement.
        let center = (0..)
            .map(|i| kernel::evaluate(&params, 0, i, Source::Limits, &active, &[]))
            .find(|o| o.verdict == Verdict::Feasible)
            .expect("a feasible sample")
            .pose
            .beta;
        let boxes = (0..grid.len())
            .flat_map(|t| {
                (0..n).map(move |i| {
                    let c = center[i];
                    let w = [0.5f32, 0.3, 0.2][(t + i) % 3];
                    [c, 0.5, c - w, c + w]
                })
            })
            .collect();
        let thresholds = vec![f32::NEG_INFINITY; grid.len()];
        Self {
            params,
            active,
            boxes,
            thresholds,
        }
    }

    fn tables(&self) -> Tables<'_> {
        Tables {
            params: &self.params,
            active: &self.active,
            boxes: &self.boxes,
            thresholds: &self.thresholds,
        }
    }
}

fn fine() -> Scenario {
    builtin("obstacle-fine").expect("built-in")
}

/// The key index and angle source of sample `v` of a batch (as the kernel derives them).
fn key_of<'a>(batch: &SampleBatch, boxes: &'a [JointBox], n: usize, v: u64) -> (u64, Source<'a>) {
    let (index, tile) = sample_key(&batch.draw, v);
    (index, source(tile, boxes, n))
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn stream_angles_are_bit_identical_past_2_32() {
    let Some(mut b) = gpu_or_skip("stream_angles_are_bit_identical_past_2_32") else {
        return;
    };
    let g = sampler(&mut b);
    let setup = Setup::new(&fine());
    let n = setup.params.n();
    let sources = [719u32, 3, 400];
    let per_tile = 6_000_000u32; // 719 * 6e6 > 2^32
    let cases: Vec<(SampleBatch, u64, u64)> = vec![
        (
            SampleBatch {
                stream: 0,
                draw: Draw::Range {
                    first: 0,
                    count: 1 << 16,
                },
            },
            0,
            1 << 16,
        ),
        (
            SampleBatch {
                stream: 0,
                draw: Draw::Range {
                    first: (1 << 32) - (1 << 15),
                    count: 1 << 16,
                },
            },
            0,
            1 << 16,
        ),
        (
            SampleBatch {
                stream: 7,
                draw: Draw::Range {
                    first: u64::MAX - (1 << 16) + 1,
                    count: 1 << 16,
                },
            },
            0,
            1 << 16,
        ),
        (
            SampleBatch {
                stream: 2,
                draw: Draw::Boxes {
                    sources: &sources,
                    per_tile,
                },
            },
            per_tile as u64 - 3000,
            6000,
        ),
    ];
    for (batch, skip, count) in cases {
        let mut checked = 0u64;
        g.probe(&setup.tables(), &batch, skip, count, |first, out| {
            for (k, o) in out.iter().enumerate() {
                let (index, source) = key_of(&batch, &setup.boxes, n, first + k as u64);
                let mut beta = [0.0f32; MAX_LINKS];
                let (mut center, mut half) = ([0.0f32; MAX_LINKS], [0.0f32; MAX_LINKS]);
                for i in 0..n {
                    (center[i], half[i]) = match source {
                        Source::Limits => (0.0, setup.params.limit(i)),
                        Source::Box(b) => (b[i][0], b[i][1]),
                    };
                }
                kernel::draw_angles(
                    setup.params.key(),
                    batch.stream,
                    index,
                    &center[..n],
                    &half[..n],
                    &mut beta[..n],
                );
                for i in 0..n {
                    assert_eq!(
                        o.beta[i].to_bits(),
                        beta[i].to_bits(),
                        "stream {} key {index} angle {i}",
                        batch.stream
                    );
                }
                checked += 1;
            }
        })
        .expect("probe");
        assert_eq!(checked, count);
    }
}

#[derive(Default, Debug)]
struct Parity {
    samples: u64,
    disagree: u64,
    worst_boundary: f64,
    worst_pos_rel: f64,
    worst_fit_rel: f64,
    feasible: u64,
}

/// Runs `count` samples of `batch` through the probe and the scalar kernel and compares.
fn parity(g: &mut GpuSampler, setup: &Setup, batch: &SampleBatch, count: u64) -> Parity {
    let p = &setup.params;
    let n = p.n();
    let reach: f64 = (0..n).map(|i| p.link(i) as f64).sum();
    let mut acc = Parity::default();
    g.probe(
        &setup.tables(),
        batch,
        0,
        count,
        |first, out: &[ProbeOut]| {
            let parts: Vec<Parity> = out
                .par_chunks(4096)
                .enumerate()
                .map(|(c, chunk)| {
                    let mut a = Parity::default();
                    for (k, o) in chunk.iter().enumerate() {
                        let v = first + (c * 4096 + k) as u64;
                        let (index, source) = key_of(batch, &setup.boxes, n, v);
                        let cpu = kernel::evaluate(
                            p,
                            batch.stream,
                            index,
                            source,
                            &setup.active,
                            &setup.boxes,
                        );
                        a.samples += 1;
                        for i in 0..n {
                            assert_eq!(o.beta[i].to_bits(), cpu.pose.beta[i].to_bits());
                            for (gv, cv) in [(o.px[i], cpu.pose.px[i]), (o.py[i], cpu.pose.py[i])] {
                                a.worst_pos_rel =
                                    a.worst_pos_rel.max((gv - cv).abs() as f64 / reach);
                            }
                        }
                        let gv = Verdict::from_code(o.verdict)
                            .expect("the probe hands on only known verdict codes");
                        if gv != cpu.verdict || o.tile != cpu.tile {
                            a.disagree += 1;
                            let s = if o.tile != cpu.tile {
                                Verdict::Area
                            } else {
                                [gv, cpu.verdict][(cpu.verdict.stage() < gv.stage()) as usize]
                            };
                            let d = boundary_distance(p, &cpu.pose, s, &setup.boxes);
                            a.worst_boundary = a.worst_boundary.max(d);
                        } else if gv == Verdict::Feasible {
                            a.feasible += 1;
                            let rel = (o.fitness - cpu.fitness).abs() as f64
                                / (cpu.fitness.abs() as f64).max(1.0);
                            a.worst_fit_rel = a.worst_fit_rel.max(rel);
                        }
                    }
                    a
                })
                .collect();
            for a in parts {
                acc.samples += a.samples;
                acc.disagree += a.disagree;
                acc.feasible += a.feasible;
                acc.worst_boundary = acc.worst_boundary.max(a.worst_boundary);
                acc.worst_pos_rel = acc.worst_pos_rel.max(a.worst_pos_rel);
                acc.worst_fit_rel = acc.worst_fit_rel.max(a.worst_fit_rel);
            }
        },
    )
    .expect("probe");
    acc
}

/// Positions, relative to the arm's reach. Bounded by lavapipe (Mesa 22.3 llvmpipe), which
/// computes WGSL fma() as a multiply and an add, rounding twice (the Vulkan precision rules
/// allow it): 2.6e-7 measured (4.6e-5 absolute, 3 ulps at 150), against bit-identical
/// angles. A GPU with a fused fma (NVIDIA, AMD, Apple) should be exact.
const POSITION_TOLERANCE: f64 = 1e-6;
/// Fitness, relative to max(1, |fitness|): the positions' error, and an approximate sqrt
/// on some GPUs; lavapipe measured 8.5e-7. The GPU threshold slack (1e-5) is five times this.
const FITNESS_TOLERANCE: f64 = 2e-6;

fn check(what: &str, r: &Parity) {
    eprintln!(
        "{what}: {} samples, {} feasible, {} disagreements (worst {:.2e} from a boundary), \
         worst position error {:.2e} of the reach, worst fitness error {:.2e} relative",
        r.samples, r.feasible, r.disagree, r.worst_boundary, r.worst_pos_rel, r.worst_fit_rel
    );
    assert!(
        r.disagree as f64 <= 1e-5 * r.samples as f64,
        "{what}: {} of {} verdicts or tiles differ",
        r.disagree,
        r.samples
    );
    assert!(
        r.worst_boundary <= 1e-5,
        "{what}: a disagreement {:.2e} from any boundary",
        r.worst_boundary
    );
    assert!(r.worst_pos_rel <= POSITION_TOLERANCE, "{what}: positions");
    assert!(r.worst_fit_rel <= FITNESS_TOLERANCE, "{what}: fitness");
    assert!(
        r.feasible > 0,
        "{what}: nothing feasible: the test tests nothing"
    );
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn verdicts_tiles_positions_and_fitness_agree_on_1e7_samples() {
    let Some(mut b) = gpu_or_skip("verdicts_tiles_positions_and_fitness_agree_on_1e7_samples")
    else {
        return;
    };
    let g = sampler(&mut b);
    let setup = Setup::new(&fine());
    let count = 10_000_000;
    let batch = SampleBatch {
        stream: 0,
        draw: Draw::Range { first: 0, count },
    };
    check("obstacle-fine, 1e7", &parity(g, &setup, &batch, count));
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn refinement_and_readjustment_agree() {
    let Some(mut b) = gpu_or_skip("refinement_and_readjustment_agree") else {
        return;
    };
    let g = sampler(&mut b);
    let mut setup = Setup::new(&fine());
    setup.params.flags |= FLAG_F6;
    let sources: Vec<u32> = (0..setup.active.len() as u32)
        .filter(|&t| setup.active[t as usize] != 0)
        .collect();
    let batch = SampleBatch {
        stream: 1,
        draw: Draw::Boxes {
            sources: &sources,
            per_tile: 5000,
        },
    };
    check(
        "F6 boxes",
        &parity(g, &setup, &batch, sources.len() as u64 * 5000),
    );
    let mut s = fine();
    s.feasibility.readjustment = true;
    let setup = Setup::new(&s);
    assert!(setup.params.flags & FLAG_F5 != 0);
    let batch = SampleBatch {
        stream: 0,
        draw: Draw::Range {
            first: 1 << 40,
            count: 2_000_000,
        },
    };
    check("F5", &parity(g, &setup, &batch, 2_000_000));
    let free = builtin("free").expect("built-in");
    let setup = Setup::new(&free);
    let batch = SampleBatch {
        stream: 0,
        draw: Draw::Range {
            first: 0,
            count: 2_000_000,
        },
    };
    check(
        "free (least bending)",
        &parity(g, &setup, &batch, 2_000_000),
    );
}

/// Polygons of 3 and 5 edges: the shader's edge loops run over the padded table (5 edges
/// each, the triangle's last repeated), the CPU over the same table.
#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn polygons_of_different_sizes_agree() {
    let Some(mut b) = gpu_or_skip("polygons_of_different_sizes_agree") else {
        return;
    };
    let g = sampler(&mut b);
    let mut s = fine();
    s.obstacles = vec![
        Obstacle {
            rect: None,
            polygon: Some(vec![[10.0, 30.0], [50.0, 30.0], [30.0, 70.0]]),
        },
        Obstacle {
            rect: None,
            polygon: Some(vec![
                [-40.0, 60.0],
                [-20.0, 55.0],
                [-10.0, 70.0],
                [-25.0, 85.0],
                [-45.0, 75.0],
            ]),
        },
    ];
    s.validate().expect("a valid scenario");
    let setup = Setup::new(&s);
    assert_eq!(setup.params.poly_edges, 5);
    let batch = SampleBatch {
        stream: 0,
        draw: Draw::Range {
            first: 0,
            count: 1_000_000,
        },
    };
    check("triangle + pentagon", &parity(g, &setup, &batch, 1_000_000));
}

fn sorted(mut r: BatchResult) -> BatchResult {
    r.candidates.sort_by_key(|c| (c.tile, c.index));
    r
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn candidates_and_counts_match_the_cpu_executor() {
    let Some(mut b) = gpu_or_skip("candidates_and_counts_match_the_cpu_executor") else {
        return;
    };
    let mut setup = Setup::new(&fine());
    let mut cpu =
        Backend::choose(BackendChoice::Cpu, 0, &preselect::progress::Silent).expect("cpu");
    // Thresholds from a first pass: about the median feasible fitness of every other tile.
    let first = SampleBatch {
        stream: 0,
        draw: Draw::Range {
            first: 0,
            count: 1 << 21,
        },
    };
    let r0 = cpu.run(&setup.tables(), &first).expect("cpu");
    let mut per_tile: Vec<Vec<f32>> = vec![Vec::new(); setup.active.len()];
    for c in &r0.candidates {
        per_tile[c.tile as usize].push(c.fitness);
    }
    for (t, f) in per_tile.iter_mut().enumerate() {
        f.sort_by(f32::total_cmp);
        if t % 2 == 0 && !f.is_empty() {
            setup.thresholds[t] = f[f.len() / 2];
        }
    }
    let batch = SampleBatch {
        stream: 0,
        draw: Draw::Range {
            // Across 2^32: the counter's high word changes inside the batch.
            first: (1 << 32) - (1 << 20),
            count: 1 << 21,
        },
    };
    // The GPU returns a subset of the CPU's candidates (each re-evaluated by the CPU
    // kernel); it can miss only samples whose end point or verdict it put on the other side
    // of a boundary, which the counts show as well.
    let mut compare = |b: &mut Backend, setup: &Setup, what: &str| {
        let want = sorted(cpu.run(&setup.tables(), &batch).expect("cpu"));
        assert!(!want.candidates.is_empty());
        let got = sorted(b.run(&setup.tables(), &batch).expect("gpu"));
        assert_eq!(got.samples, want.samples);
        let diff =
            |a: &[u64], b: &[u64]| -> u64 { a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).sum() };
        let counts = diff(&got.landed, &want.landed) + diff(&got.feasible, &want.feasible);
        let mut missing = 0;
        let mut it = got.candidates.iter().peekable();
        for w in &want.candidates {
            if it.peek() == Some(&w) {
                it.next();
            } else {
                missing += 1;
            }
        }
        assert!(
            it.next().is_none(),
            "{what}: the GPU returned a candidate the CPU did not"
        );
        eprintln!(
            "{what}: {} candidates, {missing} missed, counts differ by {counts}",
            want.candidates.len()
        );
        assert!(
            missing as f64 <= 1e-5 * want.samples as f64,
            "{what}: {missing} missed"
        );
        assert!(
            counts as f64 <= 1e-5 * want.samples as f64,
            "{what}: counts differ by {counts}"
        );
    };
    compare(&mut b, &setup, "half the tiles with a threshold");
    // Everything feasible into a small buffer, the first submit sized as if little would
    // return: the readback copy falls short and the buffer overflows, then the rerun fits.
    sampler(&mut b).set_candidate_capacity(Some(2000));
    let open = Setup::new(&fine());
    compare(&mut b, &open, "no threshold, 2000 candidates per submit");
    // A buffer large enough, but the copy sized for few: a second readback.
    sampler(&mut b).set_candidate_capacity(Some(100_000));
    compare(&mut b, &open, "no threshold, copy sized for few");
    sampler(&mut b).set_candidate_capacity(None);
    // More tiles than a workgroup counts in shared memory: counts go straight to storage.
    let mut finer = fine();
    finer.area.tile = 2.5;
    let many = Setup::new(&finer);
    assert!(many.active.len() > 2048, "{} tiles", many.active.len());
    compare(&mut b, &many, "2880 tiles, no threshold");
    let stats = sampler(&mut b).stats;
    assert!(
        stats.overflows > 0,
        "the small buffer overflowed: {stats:?}"
    );
    assert!(stats.second_reads > 0, "a second readback: {stats:?}");
}

#[test]
#[cfg_attr(
    no_gpu,
    ignore = "no Vulkan driver on the machine that built the tests"
)]
fn obstacle_refined_dataset_matches_the_cpu() {
    let Some(mut b) = gpu_or_skip("obstacle_refined_dataset_matches_the_cpu") else {
        return;
    };
    // Small pools: every stage (sampling, smoothing, refinement, repair) on both executors
    // in a fraction of the built-in's time; its 1680 rows all the same.
    let mut s = builtin("obstacle-refined").expect("built-in");
    s.sampling.pool = 300;
    s.refinement.per_tile = 2000;
    let t = std::time::Instant::now();
    let gpu = generate::generate(&s, &mut b, &preselect::progress::Silent).expect("gpu generate");
    let gpu_s = t.elapsed().as_secs_f64();
    let mut cpu_backend =
        Backend::choose(BackendChoice::Cpu, 0, &preselect::progress::Silent).expect("cpu");
    let t = std::time::Instant::now();
    let cpu = generate::generate(&s, &mut cpu_backend, &preselect::progress::Silent)
        .expect("cpu generate");
    let cpu_s = t.elapsed().as_secs_f64();
    eprintln!(
        "obstacle-refined: gpu {gpu_s:.1} s, cpu {cpu_s:.1} s; {}",
        b.report().unwrap_or_default()
    );
    let adapter = gpu.adapter.as_ref().expect("the GPU run names its adapter");
    assert!(!adapter.name.is_empty() && !adapter.backend.is_empty());
    assert!(cpu.adapter.is_none());
    assert_eq!(cpu.rows.len(), 1680);
    assert_eq!(gpu.rows.len(), cpu.rows.len());
    assert_eq!(gpu.generation_samples, cpu.generation_samples);
    assert_eq!(gpu.refinement_samples, cpu.refinement_samples);
    let differing = gpu
        .rows
        .iter()
        .zip(&cpu.rows)
        .filter(|(g, c)| g.tile != c.tile || g.sample != c.sample)
        .count();
    let count_diffs: u64 = gpu
        .tiles
        .iter()
        .zip(&cpu.tiles)
        .map(|(g, c)| g.landed.abs_diff(c.landed) + g.feasible.abs_diff(c.feasible))
        .sum();
    eprintln!(
        "obstacle-refined: {differing} of {} rows differ, per-tile counts differ by {count_diffs}",
        cpu.rows.len()
    );
    // Rows can differ only through a sample the GPU wrongly rejected at a boundary, which
    // would also show in the counts.
    if count_diffs == 0 {
        assert_eq!(differing, 0, "rows differ with identical counts");
    }
    assert!(
        count_diffs as f64 <= 1e-5 * cpu.generation_samples as f64,
        "counts differ by {count_diffs}"
    );
    assert!(differing <= 7, "{differing} rows differ");
}
