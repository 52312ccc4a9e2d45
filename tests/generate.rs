//! The generation pipeline end to end: every dataset row re-checked by an independent f64
//! computation, the smoothing invariant, the paper's counts, and determinism.

use preselect::dataset;
use preselect::generate::{Generated, StopReason, generate};
use preselect::sampling::Backend;
use preselect::sampling::cpu::CpuSampler;
use preselect::scenario::{Grid, Order, Scenario, Start, builtin};
use std::collections::HashMap;
use std::sync::OnceLock;

fn run(s: &Scenario, threads: usize) -> Generated {
    let mut b = Backend::Cpu(CpuSampler::new(threads));
    generate(s, &mut b, &preselect::progress::Silent).expect("generation succeeds")
}

/// A scenario generated once for all tests here, its files written to disk.
type Fixture = (Scenario, Generated, tempfile::TempDir);

fn generated_into(
    cell: &'static OnceLock<Fixture>,
    s: impl FnOnce() -> Scenario,
) -> &'static Fixture {
    cell.get_or_init(|| {
        let s = s();
        let g = run(&s, 0);
        let dir = tempfile::tempdir().unwrap();
        dataset::write_all(dir.path(), &g, &s).unwrap();
        (s, g, dir)
    })
}

fn refined() -> &'static Fixture {
    static CELL: OnceLock<Fixture> = OnceLock::new();
    generated_into(&CELL, || builtin("obstacle-refined").unwrap())
}

fn two_obstacles() -> &'static Fixture {
    static CELL: OnceLock<Fixture> = OnceLock::new();
    generated_into(&CELL, || builtin("two-obstacles").unwrap())
}

fn wrap() -> &'static Fixture {
    static CELL: OnceLock<Fixture> = OnceLock::new();
    generated_into(&CELL, || builtin("wrap").unwrap())
}

fn three_sides() -> &'static Fixture {
    static CELL: OnceLock<Fixture> = OnceLock::new();
    generated_into(&CELL, three_sides_scenario)
}

/// The scenarios whose paths wrap obstacles (two-obstacles, wrap and our own three-sides),
/// each checked by its own tests so that their generations run side by side.
macro_rules! around_obstacles {
    ($($name:ident: $check:ident on $fixture:ident;)*) => {
        $(
            #[test]
            fn $name() {
                $check($fixture());
            }
        )*
    };
}

around_obstacles! {
    two_obstacles_path_crosses_no_seam: path_crosses_no_seam on two_obstacles;
    wrap_path_crosses_no_seam: path_crosses_no_seam on wrap;
    three_sides_path_crosses_no_seam: path_crosses_no_seam on three_sides;
    two_obstacles_chain_is_unbroken: the_chain_is_unbroken_and_compatible_pairwise on two_obstacles;
    wrap_chain_is_unbroken: the_chain_is_unbroken_and_compatible_pairwise on wrap;
    three_sides_chain_is_unbroken: the_chain_is_unbroken_and_compatible_pairwise on three_sides;
}

struct Row {
    col: usize,
    row: usize,
    x: f64,
    y: f64,
    beta: Vec<f64>,
    fitness: f64,
}

fn read_dataset(path: &std::path::Path, n: usize) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let mut want = vec![
        "tile_col".to_string(),
        "tile_row".into(),
        "x".into(),
        "y".into(),
    ];
    want.extend((1..=n).map(|i| format!("beta_{i}")));
    want.push("fitness".into());
    assert_eq!(header, want.join(","));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            assert_eq!(v.len(), n + 5);
            Row {
                col: v[0] as usize,
                row: v[1] as usize,
                x: v[2],
                y: v[3],
                beta: v[4..4 + n].to_vec(),
                fitness: v[4 + n],
            }
        })
        .collect()
}

// ---- an independent f64 model of SPEC sections 1, 4 and 5 for one rectangle obstacle ----

fn fk(links: &[f64], beta: &[f64]) -> Vec<[f64; 2]> {
    let mut p = vec![[0.0, 0.0]];
    let mut a = 0.0;
    for (l, b) in links.iter().zip(beta) {
        a += b;
        let q = *p.last().unwrap();
        p.push([q[0] + l * a.cos(), q[1] + l * a.sin()]);
    }
    p
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let (d1, d2, d3, d4) = (
        cross(c, d, a),
        cross(c, d, b),
        cross(a, b, c),
        cross(a, b, d),
    );
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0 && !(d1 == 0.0 && d2 == 0.0 && d3 == 0.0 && d4 == 0.0)
}

/// Liang-Barsky: does segment ab meet the closed rectangle?
fn segment_meets_rect(a: [f64; 2], b: [f64; 2], r: [f64; 4]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = [b[0] - a[0], b[1] - a[1]];
    for (p, q) in [
        (-d[0], a[0] - r[0]),
        (d[0], r[2] - a[0]),
        (-d[1], a[1] - r[1]),
        (d[1], r[3] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t)
            } else {
                t1 = t1.min(t)
            }
        }
    }
    t0 <= t1
}

fn rect_distance(p: [f64; 2], r: [f64; 4]) -> f64 {
    let dx = (r[0] - p[0]).max(0.0).max(p[0] - r[2]);
    let dy = (r[1] - p[1]).max(0.0).max(p[1] - r[3]);
    (dx * dx + dy * dy).sqrt()
}

#[test]
fn every_row_passes_an_independent_f64_check() {
    let (s, _, dir) = refined();
    let n = s.n_links();
    let rows = read_dataset(&dir.path().join("dataset.csv"), n);
    assert_eq!(rows.len(), 1680);
    let grid = Grid::new(s);
    let r = s.obstacles[0].rect.unwrap();
    let rect = [r.x[0], r.y[0], r.x[1], r.y[1]];
    let limit = 120f64.to_radians();
    let near_edge = |v: f64, lo: f64| {
        let t = (v - lo) / grid.side;
        (t - t.round()).abs() < 1e-4
    };
    let mut worst_fitness = 0.0f64;
    for (k, row) in rows.iter().enumerate() {
        let ctx = format!("row {k} (tile {} {})", row.col, row.row);
        assert!(
            row.beta.iter().all(|b| b.abs() <= limit + 1e-6),
            "{ctx}: joint limit"
        );
        let p = fk(&s.arm.links, &row.beta);
        let e = p[n];
        assert!(
            (e[0] - row.x).abs() < 1e-3 && (e[1] - row.y).abs() < 1e-3,
            "{ctx}: end point {e:?}"
        );
        // F2: the row's tile is the end point's, and active.
        let col = ((e[0] - grid.x_min) / grid.side).floor() as usize;
        let rw = ((e[1] - grid.y_min) / grid.side).floor() as usize;
        if !near_edge(e[0], grid.x_min) {
            assert_eq!(col, row.col, "{ctx}: column");
        }
        if !near_edge(e[1], grid.y_min) {
            assert_eq!(rw, row.row, "{ctx}: row");
        }
        assert!(
            grid.active[grid.index(row.col, row.row)],
            "{ctx}: inactive tile"
        );
        // F1: no two non-adjacent links intersect.
        for i in 0..n {
            for j in i + 2..n {
                assert!(
                    !segments_cross(p[i], p[i + 1], p[j], p[j + 1]),
                    "{ctx}: links {} and {} cross",
                    i + 1,
                    j + 1
                );
            }
        }
        // F3: no link (hence no joint) meets the obstacle.
        for i in 0..n {
            assert!(
                !segment_meets_rect(p[i], p[i + 1], rect),
                "{ctx}: link {} hits the obstacle",
                i + 1
            );
        }
        // F4: above the obstacle, the last joint is higher than the end point.
        if e[0] >= rect[0] && e[0] <= rect[2] && e[1] > rect[3] {
            assert!(p[n - 1][1] > e[1], "{ctx}: approach from above");
        }
        // Fitness: the sum of clearances of p_1..p_n.
        let f: f64 = p[1..].iter().map(|q| rect_distance(*q, rect)).sum();
        let rel = (f - row.fitness).abs() / f.max(1.0);
        worst_fitness = worst_fitness.max(rel);
        assert!(rel < 1e-4, "{ctx}: fitness {} vs f64 {f}", row.fitness);
    }
    eprintln!("worst relative fitness difference f32 vs f64: {worst_fitness:e}");
}

#[test]
fn rows_are_grouped_by_tile_best_first_in_row_major_order() {
    let (s, _, dir) = refined();
    let rows = read_dataset(&dir.path().join("dataset.csv"), s.n_links());
    let mut per_tile: HashMap<(usize, usize), usize> = HashMap::new();
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            (a.row, a.col) <= (b.row, b.col),
            "tiles out of row-major order"
        );
        if (a.row, a.col) == (b.row, b.col) {
            assert!(a.fitness >= b.fitness, "rows of a tile not best first");
        }
    }
    for r in &rows {
        *per_tile.entry((r.col, r.row)).or_default() += 1;
    }
    assert_eq!(per_tile.len(), 240);
    assert!(per_tile.values().all(|&k| k == 7));
}

/// Per tile of `pools.csv`: its state, component and reference tile.
struct TileLine {
    state: String,
    component: Option<u32>,
    reference: Option<(usize, usize)>,
}

fn read_pools(path: &std::path::Path) -> HashMap<(usize, usize), TileLine> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c, r, st, comp, rc, rr) = (
        col("tile_col"),
        col("tile_row"),
        col("state"),
        col("component"),
        col("ref_col"),
        col("ref_row"),
    );
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let reference =
                (!v[rc].is_empty()).then(|| (v[rc].parse().unwrap(), v[rr].parse().unwrap()));
            (
                (v[c].parse().unwrap(), v[r].parse().unwrap()),
                TileLine {
                    state: v[st].to_string(),
                    component: v[comp].parse().ok(),
                    reference,
                },
            )
        })
        .collect()
}

/// SPEC 6b, from the files alone: every row of a tile is compatible with the best row of
/// the tile `pools.csv` names as its reference, a 4-neighbour in the same component, or the
/// tile itself for the one seed of each component.
fn assert_graph_smoothing(s: &Scenario, dir: &std::path::Path) -> usize {
    let rows = read_dataset(&dir.join("dataset.csv"), s.n_links());
    let pools = read_pools(&dir.join("pools.csv"));
    let mut best: HashMap<(usize, usize), &Vec<f64>> = HashMap::new();
    for r in &rows {
        best.entry((r.col, r.row)).or_insert(&r.beta);
    }
    let mut seeds: HashMap<u32, (usize, usize)> = HashMap::new();
    for (&t, line) in &pools {
        if !best.contains_key(&t) {
            continue;
        }
        let reference = line.reference.expect("a tile with rows has a reference");
        let k = line.component.expect("a tile with rows has a component");
        if reference == t {
            assert!(seeds.insert(k, t).is_none(), "component {k} has two seeds");
        } else {
            let d = reference.0.abs_diff(t.0) + reference.1.abs_diff(t.1);
            assert_eq!(
                d, 1,
                "tile {t:?}: reference {reference:?} is not a 4-neighbour"
            );
            assert_eq!(
                pools[&reference].component,
                Some(k),
                "tile {t:?}: reference in another component"
            );
        }
    }
    let delta = s.smoothing.delta;
    for row in &rows {
        let reference = best[&pools[&(row.col, row.row)].reference.unwrap()];
        for (i, (a, b)) in row.beta.iter().zip(reference).enumerate() {
            assert!(
                (a - b).abs() <= delta + 1e-9,
                "tile {} {}: beta_{} differs by {} from its reference",
                row.col,
                row.row,
                i + 1,
                (a - b).abs()
            );
        }
    }
    let start = pools.iter().filter(|(_, l)| l.component == Some(0)).count();
    assert!(
        start > 0 && seeds.contains_key(&0),
        "component 0 grows from the start"
    );
    assert!(pools.values().all(|l| !l.state.is_empty()));
    rows.len()
}

#[test]
fn graph_smoothing_invariant_holds_for_every_row() {
    let (s, _, dir) = refined();
    assert_eq!(assert_graph_smoothing(s, dir.path()), 1680);
}

/// SPEC 6, the paper's order: every kept row is compatible with the best row of the tile
/// the pass came from (the start tile: its own best). The pass order is recomputed here from
/// the grid alone.
#[test]
fn paper_order_invariant_holds_for_every_row() {
    let mut s = small();
    s.smoothing.order = Order::Paper;
    let g = run(&s, 0);
    let dir = tempfile::tempdir().unwrap();
    dataset::write_all(dir.path(), &g, &s).unwrap();
    let rows = read_dataset(&dir.path().join("dataset.csv"), s.n_links());
    assert_eq!(rows.len(), 1680, "the paper's order still fills every tile");
    let grid = Grid::new(&s);
    let mut best: HashMap<(usize, usize), &Vec<f64>> = HashMap::new();
    for r in &rows {
        best.entry((r.col, r.row)).or_insert(&r.beta);
    }
    let Start::Point(p) = s.smoothing.start else {
        panic!("obstacle-refined names its start")
    };
    let start = grid.tile_of(p[0], p[1]).unwrap();
    let (c0, r0) = grid.col_row(start);
    // The nearest tile with rows walking from (c, r) towards the start: along the column
    // to row r0, then along row r0 to c0.
    let reference = |c: usize, r: usize| -> &Vec<f64> {
        if (c, r) == (c0, r0) {
            return best[&(c0, r0)];
        }
        let mut path: Vec<(usize, usize)> = Vec::new();
        let mut rr = r;
        while rr != r0 {
            rr = if rr > r0 { rr - 1 } else { rr + 1 };
            path.push((c, rr));
        }
        let mut cc = c;
        if r != r0 || cc != c0 {
            if r == r0 {
                path.clear();
            }
            while cc != c0 {
                cc = if cc > c0 { cc - 1 } else { cc + 1 };
                path.push((cc, r0));
            }
        }
        path.iter()
            .find_map(|t| best.get(t).copied())
            .expect("the start tile has rows")
    };
    let delta = s.smoothing.delta;
    for row in &rows {
        let reference = reference(row.col, row.row);
        for (i, (a, b)) in row.beta.iter().zip(reference).enumerate() {
            assert!(
                (a - b).abs() <= delta + 1e-9,
                "tile {} {}: beta_{} differs by {}",
                row.col,
                row.row,
                i + 1,
                (a - b).abs()
            );
        }
    }
}

/// The coverage issue's scenario with an automatic start: one component over every tile, and
/// its rows smooth by the files alone.
#[test]
fn five_link_auto_start_covers_every_tile() {
    let s = builtin("five-link").unwrap();
    assert_eq!(s.smoothing.start, Start::Auto);
    let g = run(&s, 0);
    let active = g.grid.active_count();
    assert_eq!(active, 336);
    assert_eq!(g.rows.len(), active * s.smoothing.keep);
    assert!(g.short_tiles().is_empty());
    assert_eq!(g.coverage_pct(), 100.0);
    assert_eq!(g.components(), 1);
    assert!(!g.path_crosses_seam(), "{:?}", g.crossings);
    let choice = g.start_choice.as_ref().expect("auto records its choice");
    assert_eq!(choice.chosen.tile, g.start);
    assert!(choice.candidates >= 20, "{} candidates", choice.candidates);
    let dir = tempfile::tempdir().unwrap();
    dataset::write_all(dir.path(), &g, &s).unwrap();
    assert_eq!(assert_graph_smoothing(&s, dir.path()), 1680);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["coverage_pct"], 100.0);
    assert_eq!(summary["components"], 1);
    assert_eq!(summary["path_crosses_seam"], false);
}

/// Seams are recomputed from the dataset: exactly the 4-adjacent pairs whose best rows
/// differ by more than delta in some joint, and `seams.csv` lists them all.
#[test]
fn seams_csv_lists_every_incompatible_adjacent_pair() {
    let (s, g, dir) = two_obstacles();
    let s = s.clone();
    let rows = read_dataset(&dir.path().join("dataset.csv"), s.n_links());
    let mut best: HashMap<(usize, usize), &Vec<f64>> = HashMap::new();
    for r in &rows {
        best.entry((r.col, r.row)).or_insert(&r.beta);
    }
    let mut want = std::collections::BTreeSet::new();
    for (&(c, r), a) in &best {
        for n in [(c + 1, r), (c, r + 1)] {
            if let Some(b) = best.get(&n)
                && a.iter()
                    .zip(b.iter())
                    .any(|(x, y)| (x - y).abs() > s.smoothing.delta)
            {
                want.insert(((c, r), n));
            }
        }
    }
    let text = std::fs::read_to_string(dir.path().join("seams.csv")).unwrap();
    let got: std::collections::BTreeSet<_> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<usize> = l.split(',').take(4).map(|x| x.parse().unwrap()).collect();
            ((v[0], v[1]), (v[2], v[3]))
        })
        .collect();
    assert!(!want.is_empty(), "two-obstacles has seams");
    assert_eq!(got, want);
    assert!(g.coverage_pct() >= 99.0, "coverage {}", g.coverage_pct());
    // Every tile a feasible sample reached holds rows; the rest say why.
    for t in g.tiles.iter().filter(|t| t.active) {
        assert!(t.kept > 0 || !t.reached(), "tile {} {}", t.col, t.row);
    }
    assert_eq!(assert_graph_smoothing(&s, dir.path()), rows.len());
}

#[test]
fn paper_counts() {
    let tiles = |name: &str| Grid::new(&builtin(name).unwrap()).active_count();
    assert_eq!(tiles("free"), 180);
    assert_eq!(tiles("obstacle"), 60);
    assert_eq!(tiles("obstacle-fine"), 240);
    assert_eq!(tiles("obstacle-refined"), 240);
    let (_, g, dir) = refined();
    assert_eq!(g.rows.len(), 1680);
    assert!(g.short_tiles().is_empty());
    assert!(!g.budget_spent, "every pool filled");
    assert_eq!(g.stop.reason, StopReason::PoolsFull);
    assert_eq!(
        (g.stop.reached, g.stop.full, g.stop.least),
        (240, 240, 5000)
    );
    let pools = std::fs::read_to_string(dir.path().join("pools.csv")).unwrap();
    // The documented columns, written out here: a change to the writer's header fails.
    assert_eq!(
        pools.lines().next().unwrap(),
        "tile_col,tile_row,active,landed,pooled,after_smoothing,kept,feasible,refined,shortfall,\
         state,component,ref_col,ref_row,repaired,repair_samples"
    );
    let active_full = pools
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(2) == Some("1"))
        .filter(|l| l.split(',').nth(4) == Some("5000"))
        .count();
    assert_eq!(
        active_full, 240,
        "240 active tiles, every pool of 5000 full"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    for key in [
        "raw_samples",
        "sampling_seconds",
        "raw_samples_per_second",
        "feasible_fraction",
        "survival_pct",
        "rows",
        "stage_seconds",
        "seed",
        "backend",
        "scenario",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["rows"], 1680);
    assert_eq!(summary["scenario"]["name"], "obstacle-refined");

    // Pools of 1000, not 5000: the rows are the tiles' count times keep either way.
    for (name, rows) in [("free", 540), ("obstacle", 600), ("obstacle-fine", 1680)] {
        let mut s = builtin(name).unwrap();
        s.sampling.pool = 1000;
        let g = run(&s, 0);
        assert_eq!(g.rows.len(), rows, "{name}");
        assert!(g.short_tiles().is_empty(), "{name}");
    }
}

#[test]
fn without_refinement_short_tiles_are_reported_with_reasons() {
    let mut s = builtin("obstacle").unwrap();
    s.sampling.pool = 1000;
    s.smoothing.order = Order::Paper;
    s.smoothing.repair = 0;
    let g = run(&s, 0);
    let short = g.short_tiles();
    assert!(
        !short.is_empty(),
        "smoothing without refinement empties some tiles"
    );
    for t in &short {
        assert!(t.active && t.kept < s.smoothing.keep);
        assert!(t.shortfall.is_some());
    }
    let text = dataset::pools_csv(&g);
    assert!(text.contains("emptied by smoothing") || text.contains("too few compatible samples"));
    // A tiny budget leaves pools short for want of samples.
    s.sampling.budget = 200_000;
    let g = run(&s, 0);
    assert!(g.budget_spent);
    assert!(
        g.short_tiles()
            .iter()
            .any(|t| t.shortfall.unwrap().as_str() == "budget spent")
    );
}

/// Repair fills, during the pass, the tiles the paper's pass empties or leaves short.
#[test]
fn repair_fills_the_tiles_smoothing_left_short() {
    let mut s = builtin("obstacle").unwrap();
    s.sampling.pool = 1000;
    s.smoothing.order = Order::Paper;
    s.smoothing.repair = 0;
    let before = run(&s, 0);
    assert!(!before.short_tiles().is_empty());
    assert_eq!(before.repair_samples, 0);
    s.smoothing.repair = 100_000;
    let after = run(&s, 0);
    assert!(
        after.short_tiles().is_empty(),
        "{} short",
        after.short_tiles().len()
    );
    assert!(after.repair_samples > 0);
    let repaired: Vec<_> = after.tiles.iter().filter(|t| t.repaired > 0).collect();
    assert!(!repaired.is_empty());
    for t in &repaired {
        assert_eq!(t.state.as_str(), "repaired");
        assert!(t.repair_samples > 0);
    }
}

/// obstacle-refined with pools of 300 and refinement boxes of 2000: its 1680 rows, every
/// stage, a fraction of the time.
fn small() -> Scenario {
    let mut s = builtin("obstacle-refined").unwrap();
    s.sampling.pool = 300;
    s.refinement.per_tile = 2000;
    s
}

/// Sampling, smoothing, refinement and repair give the same bytes from the same seed,
/// whatever the thread count; on `obstacle` (60 tiles) with pools of 300 and two rounds of
/// refinement.
#[test]
fn same_seed_same_bytes_and_thread_count_does_not_matter() {
    let mut s = builtin("obstacle").unwrap();
    s.sampling.pool = 300;
    s.refinement.rounds = 2;
    s.refinement.per_tile = 2000;
    let n = s.n_links();
    let g = run(&s, 2);
    assert!(g.refinement_samples > 0, "the refinement ran");
    let a = dataset::dataset_csv(&g, n);
    let one = dataset::dataset_csv(&run(&s, 1), n);
    assert!(a == one, "same seed, different datasets (1 and 2 threads)");
    let mut other = s.clone();
    other.sampling.seed += 1;
    assert!(
        dataset::dataset_csv(&run(&other, 2), n) != a,
        "the seed has no effect"
    );
}

// ---- issue 20: the path's poses in one family ----

/// Our own scenario: a rectangle floating above the base and a path round three of its
/// sides.
fn three_sides_scenario() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenarios/three-sides.toml"
    );
    Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The tiles a walk along the path passes through, in order, recomputed here in steps of a
/// sixteenth of a tile (col, row).
fn walked_tiles(s: &Scenario) -> Vec<(usize, usize)> {
    let side = s.area.tile;
    let mut out: Vec<(usize, usize)> = Vec::new();
    for w in s.path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let steps = (len / (side / 16.0)).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let f = k as f64 / steps as f64;
            let (x, y) = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
            let t = (
                ((x - s.area.x[0]) / side).floor() as usize,
                ((y - s.area.y[0]) / side).floor() as usize,
            );
            if out.last() != Some(&t) {
                out.push(t);
            }
        }
    }
    out
}

fn compatible_f64(a: &[f64], b: &[f64], delta: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= delta + 1e-9)
}

/// From dataset.csv alone: the steps of the path from tile to tile where the tiles' best
/// rows are not compatible (through a corner: neither way round is compatible).
fn path_seams_from_files(
    s: &Scenario,
    dir: &std::path::Path,
) -> Vec<((usize, usize), (usize, usize))> {
    let rows = read_dataset(&dir.join("dataset.csv"), s.n_links());
    let mut best: HashMap<(usize, usize), &Vec<f64>> = HashMap::new();
    for r in &rows {
        best.entry((r.col, r.row)).or_insert(&r.beta);
    }
    let delta = s.smoothing.delta;
    let ok = |a: (usize, usize), b: (usize, usize)| match (best.get(&a), best.get(&b)) {
        (Some(x), Some(y)) => compatible_f64(x, y, delta),
        _ => false,
    };
    let walked = walked_tiles(s);
    let mut out = Vec::new();
    for w in walked.windows(2) {
        let (a, b) = (w[0], w[1]);
        let joined = if a.0 != b.0 && a.1 != b.1 {
            [(a.0, b.1), (b.0, a.1)]
                .iter()
                .any(|&m| ok(a, m) && ok(m, b))
        } else {
            ok(a, b)
        };
        if !joined {
            out.push((a, b));
        }
    }
    out
}

/// On two-obstacles (where growth one tile at a time leaves a seam on the path), wrap, and
/// a path round three sides of a floating rectangle, the data along the path is one family:
/// every step of the path from tile to tile joins compatible best rows, recomputed from
/// dataset.csv; where the chain was laid, its tiles' best rows are compatible pairwise.
fn path_crosses_no_seam(f: &'static Fixture) {
    let (s, g, dir) = f;
    assert_eq!(s.smoothing.start, Start::Auto);
    let seams = path_seams_from_files(s, dir.path());
    assert!(seams.is_empty(), "{}: the path crosses {seams:?}", s.name);
    assert!(!g.path_crosses_seam(), "{}: {:?}", s.name, g.crossings);
    assert_eq!(g.short_tiles().len(), 0, "{}", s.name);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    if s.name == "two-obstacles" {
        let chain = g
            .chain
            .as_ref()
            .expect("growth alone crosses here: the chain is laid");
        assert!(chain.breaks.is_empty(), "{:?}", chain.breaks);
        // The chain's tiles, from summary.json, against their best rows in dataset.csv.
        let rows = read_dataset(&dir.path().join("dataset.csv"), s.n_links());
        let mut best: HashMap<(usize, usize), &Vec<f64>> = HashMap::new();
        for r in &rows {
            best.entry((r.col, r.row)).or_insert(&r.beta);
        }
        let tiles: Vec<(usize, usize)> = summary["start"]["chain"]["tiles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                (
                    t["tile_col"].as_u64().unwrap() as usize,
                    t["tile_row"].as_u64().unwrap() as usize,
                )
            })
            .collect();
        assert_eq!(tiles.len(), chain.links.len());
        assert!(tiles.len() >= 30, "{} chain tiles", tiles.len());
        for w in tiles.windows(2) {
            let d = w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1);
            assert_eq!(d, 1, "chain tiles {:?} not 4-adjacent", w);
            assert!(
                compatible_f64(best[&w[0]], best[&w[1]], s.smoothing.delta),
                "chain tiles {:?} hold incompatible best rows",
                w
            );
        }
        assert_eq!(
            summary["start"]["chain"]["breaks"]
                .as_array()
                .unwrap()
                .len(),
            0
        );
    }
    assert_eq!(summary["path_crosses_seam"], false);
    if s.name == "wrap" {
        let near = grazing_steps(s, dir.path(), 1.0);
        assert!(near.len() <= 2, "wrap: {near:?}");
    }
    // The steps summary.json calls obstructed are the ones whose motion cuts an obstacle,
    // recomputed in f64 (a hair either side of touching for f32 against f64).
    let obstructed: Vec<((usize, usize), (usize, usize))> = summary["path_crossings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == "obstructed")
        .map(|c| {
            let at = |k: &str| {
                let t = &c[k];
                let u = |f: &str| t[f].as_u64().unwrap() as usize;
                (u("tile_col"), u("tile_row"))
            };
            (at("from"), at("to"))
        })
        .collect();
    let cutting = grazing_steps(s, dir.path(), -0.05);
    let touching = grazing_steps(s, dir.path(), 0.05);
    for step in &cutting {
        assert!(
            obstructed.contains(step),
            "{}: {step:?} cuts, not reported in {obstructed:?}",
            s.name
        );
    }
    let adjacent =
        |(a, b): &((usize, usize), (usize, usize))| a.0.abs_diff(b.0) + a.1.abs_diff(b.1) == 1;
    for step in obstructed.iter().filter(|s| adjacent(s)) {
        assert!(
            touching.contains(step),
            "{}: {step:?} reported, but clear: {touching:?}",
            s.name
        );
    }
    let warned = g.crossing_lines(&s.path);
    let cuts = warned
        .iter()
        .filter(|l| l.contains("cuts an obstacle"))
        .count();
    assert_eq!(cuts, obstructed.len(), "{}: {warned:?}", s.name);
}

/// The path's steps from tile to tile (4-adjacent ones) whose best rows, from dataset.csv,
/// move into each other (straight in joint space, 20 poses, f64) with a link within `within`
/// of an obstacle (negative: into it by that much). Within 1 unit a network, which blends
/// them, cuts the obstacle there. On wrap the pass prefers joinable rows near the path
/// (`motion`); measured 2 such steps (15 before, recomputed the same way), one of
/// them cutting the pentagon.
fn grazing_steps(
    s: &Scenario,
    dir: &std::path::Path,
    within: f64,
) -> Vec<((usize, usize), (usize, usize))> {
    let rows = read_dataset(&dir.join("dataset.csv"), s.n_links());
    let mut best: HashMap<(usize, usize), &Vec<f64>> = HashMap::new();
    for r in &rows {
        best.entry((r.col, r.row)).or_insert(&r.beta);
    }
    let clearance = |beta: &[f64]| link_clearance_of(s, beta);
    let walked = walked_tiles(s);
    walked
        .windows(2)
        .filter(|w| w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1) == 1)
        .filter_map(|w| Some((w[0], w[1], best.get(&w[0])?, best.get(&w[1])?)))
        .filter(|(_, _, a, b)| {
            (0..=20).any(|k| {
                let t = k as f64 / 20.0;
                let beta: Vec<f64> = a
                    .iter()
                    .zip(b.iter())
                    .map(|(x, y)| x + t * (y - x))
                    .collect();
                clearance(&beta) < within
            })
        })
        .map(|(a, b, _, _)| (a, b))
        .collect()
}

/// The least signed clearance (f64) of a pose's links from the scenario's obstacles:
/// negative where a link goes into one.
fn link_clearance_of(s: &Scenario, beta: &[f64]) -> f64 {
    let p = fk(&s.arm.links, beta);
    s.polygons()
        .iter()
        .flat_map(|poly| {
            p.windows(2)
                .map(move |w| preselect::geometry::link_clearance(poly, w[0], w[1]).0)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The chain on its own, recomputed: unbroken; each pose's end point (f64 FK) lands in its
/// tile; consecutive tiles 4-adjacent and their poses compatible; the straight motion from
/// each pose to the next (20 poses, f64) goes into no obstacle; and on wrap every pose keeps
/// the margin (1 unit) from the pentagon. Without the motion rule the chain stepped through
/// the pentagon between (18, 3) and (17, 3); without the lift its poses came 0.01 from it at
/// the path's end.
fn the_chain_is_unbroken_and_compatible_pairwise(f: &'static Fixture) {
    let (s, g, _) = f;
    // The chain generation kept; where it kept none (three-sides), the one `auto` lays.
    let chain = g.chain.clone().unwrap_or_else(|| {
        let mut b = Backend::Cpu(CpuSampler::new(0));
        preselect::generate::path_chain(s, &mut b, &preselect::progress::Silent)
            .unwrap()
            .expect("a path and a graph order")
    });
    assert!(chain.breaks.is_empty(), "{}: {:?}", s.name, chain.breaks);
    let grid = Grid::new(s);
    let n = s.n_links();
    let poses: Vec<Vec<f64>> = chain
        .links
        .iter()
        .map(|l| {
            let smp = l.sample.expect("every link has a pose");
            let beta: Vec<f64> = smp.beta[..n].iter().map(|&b| b as f64).collect();
            let end = *fk(&s.arm.links, &beta).last().unwrap();
            let [x0, y0, x1, y1] = grid.rect(l.tile);
            assert!(
                end[0] >= x0 - 1e-3
                    && end[0] <= x1 + 1e-3
                    && end[1] >= y0 - 1e-3
                    && end[1] <= y1 + 1e-3,
                "{}: pose ends at {end:?}, outside its tile",
                s.name
            );
            beta
        })
        .collect();
    for (k, w) in chain.links.windows(2).enumerate() {
        let ((a, b), (c, d)) = (grid.col_row(w[0].tile), grid.col_row(w[1].tile));
        assert_eq!(a.abs_diff(c) + b.abs_diff(d), 1, "{}: step {k}", s.name);
        assert!(
            compatible_f64(&poses[k], &poses[k + 1], s.smoothing.delta),
            "{}: step {k} incompatible",
            s.name
        );
    }
    for (k, w) in poses.windows(2).enumerate() {
        let worst = (0..=20)
            .map(|j| {
                let t = j as f64 / 20.0;
                let beta: Vec<f64> = w[0]
                    .iter()
                    .zip(&w[1])
                    .map(|(a, b)| a + t * (b - a))
                    .collect();
                link_clearance_of(s, &beta)
            })
            .fold(f64::INFINITY, f64::min);
        // A hair for f32 poses checked at 9 points against f64 at 21.
        assert!(
            worst > -0.05,
            "{}: step {k} goes {worst} into an obstacle",
            s.name
        );
    }
    let least = poses
        .iter()
        .map(|b| link_clearance_of(s, b))
        .fold(f64::INFINITY, f64::min);
    // Wrap's chain is lifted off the pentagon (`path::lift`); on three-sides no walk
    // gets past the corner over the rectangle, where F4 turns the last link down, and the
    // joint pass's chain, 0.00 from the rectangle, stays (growth alone crosses no seam
    // there, so `run` lays no chain).
    if s.name == "wrap" {
        assert!(
            least >= 0.99,
            "{}: a chain pose {least} from an obstacle",
            s.name
        );
    }
    let walked: Vec<(usize, usize)> = walked_tiles(s)
        .into_iter()
        .filter(|&(c, r)| grid.active[grid.index(c, r)])
        .collect();
    for t in walked {
        assert!(
            chain.links.iter().any(|l| grid.col_row(l.tile) == t),
            "{}: path tile {t:?} not in the chain",
            s.name
        );
    }
}

/// Our own long arm (16 links of 7, limits of 60 degrees): the pools at the edge of its
/// reach fill so slowly that the budget of 10^9 samples ran out first, minutes after the
/// data stopped changing. The stall rule ends generation early, and every reached tile
/// still holds `keep` rows.
#[test]
fn the_stall_rule_ends_a_long_arm_early_with_every_reached_tile_full() {
    let s = Scenario::from_toml_str(include_str!("scenarios/sixteen-link.toml")).unwrap();
    let g = run(&s, 0);
    assert_eq!(g.stop.reason, StopReason::Stalled, "{:?}", g.stop);
    assert!(
        g.generation_samples * 5 < s.sampling.budget,
        "{} of {} samples",
        g.generation_samples,
        s.sampling.budget
    );
    assert!(
        g.stop.full < g.stop.reached,
        "some pools short: {:?}",
        g.stop
    );
    let reached: Vec<_> = g.tiles.iter().filter(|t| t.active && t.reached()).collect();
    for t in &reached {
        assert_eq!(t.kept, s.smoothing.keep, "tile ({}, {})", t.col, t.row);
    }
    assert_eq!(g.coverage_pct(), 100.0);
    assert_eq!(g.rows.len(), reached.len() * s.smoothing.keep);
}
