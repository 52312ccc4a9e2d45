//! Every rule a scenario must satisfy, each failure naming the field, the value and the rule.

use super::*;
use crate::error::Classified;
use crate::error::Num;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ScenarioError {
    #[error("scenario field `{field}` = {value}: {rule}")]
    Invalid {
        field: String,
        value: String,
        rule: String,
    },
    #[error("not a valid scenario TOML: {0}")]
    Toml(String),
    #[error("{0}")]
    Io(String),
    #[error(
        "`{0}` is neither a built-in scenario ({names}) nor an existing TOML file",
        names = BUILTIN_NAMES.join(", ")
    )]
    Unknown(String),
    #[error(
        "`{0}` is a spatial scenario (an arm read from a URDF): this version reads, validates \
         and samples it (`preselect scenario show`, `preselect bench`), but cannot yet \
         generate, train or solve on it"
    )]
    Spatial(String),
    #[error("arm.urdf `{file}`: {error}")]
    Urdf {
        file: String,
        error: spatial::UrdfError,
    },
    #[error("{file}: {inner}")]
    InFile {
        file: String,
        inner: Box<ScenarioError>,
    },
}

impl ScenarioError {
    pub(super) fn in_file(self, path: &Path) -> Self {
        Self::InFile {
            file: path.display().to_string(),
            inner: Box::new(self),
        }
    }
}

/// Refinement rounds at most.
const MAX_ROUNDS: u32 = 100;
/// Refinement samples per tile and round at most.
const MAX_PER_TILE: u32 = 10_000_000;
/// Pool size per tile at most (samples held in memory per tile).
const MAX_POOL: usize = 1_000_000;

/// Repair samples per tile and reference at most: beyond it a tile is not short of samples.
const MAX_REPAIR: u32 = 10_000_000;

/// Samples held at once at most: in the pools (`sampling.pool` x the tiles within reach,
/// where the budget can fill them) and in one refinement round's candidates (`per_tile` x
/// the active tiles). Some 90 bytes each, copied once between stages: about 18 GB at the
/// cap, where tiles of side 0.2 on the paper's area (150 000 within reach) with pools of
/// 5000 asked for 7.5e8.
pub const MAX_HELD_SAMPLES: u64 = 100_000_000;

pub(super) fn bad(
    field: impl Into<String>,
    value: impl std::fmt::Debug,
    rule: &str,
) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.into(),
        value: format!("{value:?}"),
        rule: rule.into(),
    }
}

pub(super) fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(field, v, "must be a finite number"))
    }
}

pub(super) fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be positive"))
    }
}

pub(super) fn range(field: &str, r: [f64; 2]) -> Result<(), ScenarioError> {
    finite(&format!("{field}[0]"), r[0])?;
    finite(&format!("{field}[1]"), r[1])?;
    if r[0] < r[1] {
        Ok(())
    } else {
        Err(bad(field, r, "must be a range [min, max] with min < max"))
    }
}

fn point_in_area(field: &str, p: [f64; 2], a: &Area) -> Result<(), ScenarioError> {
    finite(&format!("{field}[0]"), p[0])?;
    finite(&format!("{field}[1]"), p[1])?;
    if p[0] < a.x[0] || p[0] > a.x[1] || p[1] < a.y[0] || p[1] > a.y[1] {
        return Err(bad(
            field,
            p,
            &format!(
                "must lie inside the working area x in {:?}, y in {:?}",
                a.x, a.y
            ),
        ));
    }
    Ok(())
}

/// Lengths and coordinates at most this large: beyond it f32 kinematics lose the tile.
pub const MAX_MAGNITUDE: f64 = 1e6;

/// A finite number of sane size.
pub(super) fn magnitude(field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(field, v)?;
    if v.abs() > MAX_MAGNITUDE {
        return Err(bad(
            field,
            v,
            &format!("must be at most {MAX_MAGNITUDE:e} in magnitude"),
        ));
    }
    Ok(())
}

impl Scenario {
    pub fn validate(&self) -> Result<(), ScenarioError> {
        check_name(&self.name)?;
        let limits = self.check_arm()?;
        self.check_area()?;
        self.check_obstacles()?;
        self.check_path()?;
        self.check_feasibility(&limits)?;
        self.check_fitness()?;
        self.check_sampling_and_smoothing()?;
        self.check_refinement()?;
        self.check_grid()
    }

    /// Links and joint limits; returns the limits with their field names.
    fn check_arm(&self) -> Result<Vec<(String, f64)>, ScenarioError> {
        let n = self.arm.links.len();
        if n < 2 {
            return Err(bad("arm.links", &self.arm.links, "needs at least 2 links"));
        }
        if n > MAX_LINKS {
            return Err(bad(
                "arm.links",
                n,
                &format!("at most {MAX_LINKS} links are supported"),
            ));
        }
        for (i, &l) in self.arm.links.iter().enumerate() {
            positive(&format!("arm.links[{i}]"), l)?;
            magnitude(&format!("arm.links[{i}]"), l)?;
        }
        let limits: Vec<(String, f64)> = match &self.arm.joint_limits_deg {
            JointLimits::All(v) => vec![("arm.joint_limits_deg".into(), *v)],
            JointLimits::Each(v) => {
                if v.len() != n {
                    return Err(bad(
                        "arm.joint_limits_deg",
                        v,
                        &format!("needs one limit per link ({n}) or a single value"),
                    ));
                }
                v.iter()
                    .enumerate()
                    .map(|(i, &d)| (format!("arm.joint_limits_deg[{i}]"), d))
                    .collect()
            }
        };
        for (field, d) in &limits {
            finite(field, *d)?;
            if !(*d > 0.0 && *d <= 180.0) {
                return Err(bad(
                    field.as_str(),
                    d,
                    "a joint limit must lie in (0, 180] degrees",
                ));
            }
        }
        Ok(limits)
    }

    fn check_area(&self) -> Result<(), ScenarioError> {
        let a = &self.area;
        range("area.x", a.x)?;
        range("area.y", a.y)?;
        for (i, v) in a.x.iter().chain(&a.y).enumerate() {
            let field = if i < 2 { "area.x" } else { "area.y" };
            magnitude(&format!("{field}[{}]", i % 2), *v)?;
        }
        positive("area.tile", a.tile)?;
        let (w, h) = (a.x[1] - a.x[0], a.y[1] - a.y[0]);
        if a.tile > w || a.tile > h {
            return Err(bad(
                "area.tile",
                a.tile,
                &format!(
                    "is larger than the working area ({} x {}); use a tile at most {}",
                    Num(w),
                    Num(h),
                    Num(w.min(h))
                ),
            ));
        }
        let tiles = ((a.x[1] - a.x[0]) / a.tile).ceil() * ((a.y[1] - a.y[0]) / a.tile).ceil();
        if tiles > 1_000_000.0 {
            return Err(bad("area.tile", a.tile, "gives more than 1 000 000 tiles"));
        }
        if let Some(r) = &self.active {
            range("active.x", r.x)?;
            range("active.y", r.y)?;
            point_in_area("active (lower corner)", [r.x[0], r.y[0]], a)?;
            point_in_area("active (upper corner)", [r.x[1], r.y[1]], a)?;
            if r.x[1] - r.x[0] < a.tile || r.y[1] - r.y[0] < a.tile {
                return Err(bad(
                    "active",
                    format!("x = {:?}, y = {:?}", r.x, r.y),
                    &format!(
                        "is narrower than one tile (area.tile = {}): no tile lies inside it",
                        Num(a.tile)
                    ),
                ));
            }
        }
        Ok(())
    }

    fn check_obstacles(&self) -> Result<(), ScenarioError> {
        let a = &self.area;
        let mut vertices = 0;
        for (k, o) in self.obstacles.iter().enumerate() {
            let field = format!("obstacles[{k}]");
            match (&o.rect, &o.polygon) {
                (Some(r), None) => {
                    range(&format!("{field}.rect.x"), r.x)?;
                    range(&format!("{field}.rect.y"), r.y)?;
                }
                (None, Some(p)) => check_polygon(&format!("{field}.polygon"), p)?,
                _ => {
                    return Err(bad(field, "", "give exactly one of `rect` or `polygon`"));
                }
            }
            let v = o.ccw_vertices();
            for (i, p) in v.iter().enumerate() {
                point_in_area(&format!("{field} vertex {i}"), *p, a)?;
            }
            if covers_base(&v) {
                return Err(bad(
                    field,
                    v,
                    "covers the arm's base (0, 0): every link 1 would start in it, so no pose is feasible",
                ));
            }
            vertices += v.len();
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(bad(
                "obstacles",
                self.obstacles.len(),
                &format!("at most {MAX_OBSTACLES} obstacles are supported"),
            ));
        }
        if vertices > MAX_VERTICES {
            return Err(bad(
                "obstacles",
                vertices,
                &format!("at most {MAX_VERTICES} polygon vertices in all are supported"),
            ));
        }
        Ok(())
    }

    fn check_path(&self) -> Result<(), ScenarioError> {
        if self.path.is_empty() {
            return Err(bad("path", "[]", "needs at least one point"));
        }
        for (i, p) in self.path.iter().enumerate() {
            point_in_area(&format!("path[{i}]"), *p, &self.area)?;
        }
        Ok(())
    }

    fn check_feasibility(&self, limits: &[(String, f64)]) -> Result<(), ScenarioError> {
        let f = &self.feasibility;
        finite(
            "feasibility.readjustment_margin_deg",
            f.readjustment_margin_deg,
        )?;
        let min_limit = limits.iter().map(|l| l.1).fold(f64::INFINITY, f64::min);
        if f.readjustment
            && !(f.readjustment_margin_deg >= 0.0 && f.readjustment_margin_deg < min_limit)
        {
            return Err(bad(
                "feasibility.readjustment_margin_deg",
                f.readjustment_margin_deg,
                "must lie in [0, the smallest joint limit)",
            ));
        }
        Ok(())
    }

    fn check_fitness(&self) -> Result<(), ScenarioError> {
        let w = self.fitness();
        for (field, v) in [
            ("fitness.clearance_sum", w.clearance_sum),
            ("fitness.clearance_min", w.clearance_min),
            ("fitness.least_bending", w.least_bending),
        ] {
            magnitude(field, v)?;
        }
        if w.clearance_sum == 0.0 && w.clearance_min == 0.0 && w.least_bending == 0.0 {
            return Err(bad(
                "fitness",
                "all weights 0",
                "at least one weight must be non-zero",
            ));
        }
        if self.obstacles.is_empty() && (w.clearance_sum != 0.0 || w.clearance_min != 0.0) {
            return Err(bad(
                "fitness.clearance_sum",
                w.clearance_sum,
                "clearance needs an obstacle; use fitness.least_bending in a free scenario",
            ));
        }
        Ok(())
    }

    fn check_sampling_and_smoothing(&self) -> Result<(), ScenarioError> {
        let m = &self.smoothing;
        check_counts(&self.sampling, m.delta, m.keep, m.repair)?;
        if let Start::Point(p) = m.start {
            point_in_area("smoothing.start", p, &self.area)?;
        }
        Ok(())
    }

    fn check_refinement(&self) -> Result<(), ScenarioError> {
        check_refinement(&self.refinement)
    }

    /// Rules of the tile grid: some active tile, one the arm can reach, the start in one.
    fn check_grid(&self) -> Result<(), ScenarioError> {
        let grid = Grid::new(self);
        if grid.active_count() == 0 {
            return Err(bad(
                "active",
                self.active.map_or("the whole area".into(), |r| {
                    format!("x = {:?}, y = {:?}", r.x, r.y)
                }),
                "leaves no active tile (every tile is outside the region or overlaps an obstacle)",
            ));
        }
        let reach = self.reach();
        if !grid.within_reach(reach).iter().any(|&r| r) {
            let nearest = (0..grid.len())
                .filter(|&t| grid.active[t])
                .map(|t| grid.distance_from_base(t))
                .fold(f64::INFINITY, f64::min);
            return Err(bad(
                "active",
                format!("nearest active tile at {nearest:.1} from the base"),
                &format!(
                    "no active tile lies within the arm's reach ({reach}, the sum of arm.links)"
                ),
            ));
        }
        let refinement = self.refinement.rounds as f64
            * self.refinement.per_tile as f64
            * grid.active_count() as f64;
        if refinement > self.sampling.budget as f64 {
            return Err(bad(
                "refinement.per_tile",
                self.refinement.per_tile,
                &format!(
                    "rounds x per_tile x {} active tiles = {refinement:e} samples exceeds sampling.budget ({}); refinement counts against it",
                    grid.active_count(),
                    self.sampling.budget
                ),
            ));
        }
        let reached = grid.within_reach(reach).iter().filter(|&&r| r).count() as u64;
        let pooled = self.sampling.pool as u64 * reached;
        if pooled.min(self.sampling.budget) > MAX_HELD_SAMPLES {
            return Err(bad(
                "sampling.pool",
                self.sampling.pool,
                &format!(
                    "with {reached} tiles within reach the pools hold up to {:e} samples, and sampling.budget ({}) can fill them; at most {MAX_HELD_SAMPLES:e} samples are held; lower sampling.pool or sampling.budget, or use larger tiles",
                    pooled as f64, self.sampling.budget
                ),
            ));
        }
        let active = grid.active_count() as u64;
        let round = self.refinement.per_tile as u64 * active;
        if self.refinement.rounds > 0 && round > MAX_HELD_SAMPLES {
            return Err(bad(
                "refinement.per_tile",
                self.refinement.per_tile,
                &format!(
                    "with {active} active tiles one round draws {:e} samples, whose candidates are held at once; at most {MAX_HELD_SAMPLES:e} samples are held; lower refinement.per_tile",
                    round as f64
                ),
            ));
        }
        if let Start::Point(p) = self.smoothing.start {
            match grid.tile_of(p[0], p[1]) {
                Some(t) if grid.active[t] => {}
                _ => {
                    return Err(bad("smoothing.start", p, "must lie in an active tile"));
                }
            }
        }
        Ok(())
    }
}

/// Pool, budget, delta, keep and repair: the rules planar and spatial scenarios share.
pub(super) fn check_counts(
    s: &Sampling,
    delta: f64,
    keep: usize,
    repair: u32,
) -> Result<(), ScenarioError> {
    if s.pool == 0 {
        return Err(bad("sampling.pool", s.pool, "must be at least 1"));
    }
    if s.pool > MAX_POOL {
        return Err(bad(
            "sampling.pool",
            s.pool,
            &format!("at most {MAX_POOL} samples per tile"),
        ));
    }
    if s.budget == 0 {
        return Err(bad("sampling.budget", s.budget, "must be at least 1"));
    }
    positive("smoothing.delta", delta)?;
    if keep == 0 {
        return Err(bad("smoothing.keep", keep, "must be at least 1"));
    }
    if keep > s.pool {
        return Err(bad(
            "smoothing.keep",
            keep,
            &format!("must not exceed sampling.pool ({})", s.pool),
        ));
    }
    if repair > MAX_REPAIR {
        return Err(bad(
            "smoothing.repair",
            repair,
            &format!("at most {MAX_REPAIR} samples per tile and reference"),
        ));
    }
    Ok(())
}

pub(super) fn check_refinement(r: &Refinement) -> Result<(), ScenarioError> {
    if r.rounds > MAX_ROUNDS {
        return Err(bad(
            "refinement.rounds",
            r.rounds,
            &format!("at most {MAX_ROUNDS} rounds (the paper's second gave little)"),
        ));
    }
    if r.rounds > 0 && r.per_tile == 0 {
        return Err(bad(
            "refinement.per_tile",
            0,
            "must be at least 1 when rounds > 0",
        ));
    }
    if r.per_tile > MAX_PER_TILE {
        return Err(bad(
            "refinement.per_tile",
            r.per_tile,
            &format!("at most {MAX_PER_TILE} samples per tile and round"),
        ));
    }
    Ok(())
}

/// A scenario's name names its output folder: a plain file name, not a path.
pub(super) fn check_name(name: &str) -> Result<(), ScenarioError> {
    let ok_chars = name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.');
    if name.is_empty() || name.chars().count() > 64 || !ok_chars || name.starts_with('.') {
        return Err(bad(
            "name",
            name,
            "must be 1 to 64 letters, digits, `-`, `_` or `.`, not starting with `.` (it names the output folder)",
        ));
    }
    Ok(())
}

fn check_polygon(field: &str, p: &[[f64; 2]]) -> Result<(), ScenarioError> {
    if p.len() < 3 {
        return Err(bad(field, p, "a polygon needs at least 3 vertices"));
    }
    for (i, v) in p.iter().enumerate() {
        finite(&format!("{field}[{i}][0]"), v[0])?;
        finite(&format!("{field}[{i}][1]"), v[1])?;
    }
    let area = signed_area(p);
    let scale = p
        .iter()
        .flat_map(|v| v.iter())
        .fold(0.0f64, |m, c| m.max(c.abs()))
        .max(1.0);
    if area.abs() <= 1e-12 * scale * scale {
        return Err(bad(field, p, "is degenerate (zero area)"));
    }
    let sign = area.signum();
    let n = p.len();
    let mut turn = 0.0f64;
    for i in 0..n {
        let (a, b, c) = (p[i], p[(i + 1) % n], p[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross * sign <= 1e-12 * scale * scale {
            return Err(bad(
                field,
                p,
                &format!(
                    "must be strictly convex; the turn at vertex {} is not (repeated, collinear or reflex vertex)",
                    (i + 1) % n
                ),
            ));
        }
        let dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]);
        turn += cross.atan2(dot).abs();
    }
    // Turning one way at every vertex, a self-intersecting star turns two or more times.
    if (turn - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(bad(
            field,
            p,
            &format!(
                "must be convex: its edges turn {:.2} revolutions, not one (the polygon crosses itself)",
                turn / std::f64::consts::TAU
            ),
        ));
    }
    Ok(())
}

/// Whether the convex polygon `v` (counter-clockwise) holds the base (0, 0), its boundary
/// included: there every pose's first link meets the obstacle.
fn covers_base(v: &[[f64; 2]]) -> bool {
    (0..v.len()).all(|i| {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        (b[0] - a[0]) * (0.0 - a[1]) - (b[1] - a[1]) * (0.0 - a[0]) >= 0.0
    })
}
impl Classified for ScenarioError {
    /// A scenario that does not load or validate.
    fn is_bad_input(&self) -> bool {
        true
    }
}
