//! Scenarios: the arm, the working area and its tiles, obstacles, the path and every knob of
//! the method (SPEC sections 1-7, 10). Loaded from TOML or taken from the built-ins, then
//! validated once, so later stages can trust every field.

mod builtin;
mod grid;
pub mod spatial;
mod validate;

pub use builtin::{BUILTIN_NAMES, ROBOTS, SPATIAL_BUILTIN_NAMES, builtin, spatial_builtin};
pub use grid::{Grid, clipped_area};
pub use validate::{MAX_HELD_SAMPLES, MAX_MAGNITUDE, ScenarioError};

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Longest arm the fixed-size kernel parameter blocks (CPU and WGSL) can hold.
pub const MAX_LINKS: usize = 16;
/// Total polygon vertices the kernel parameter block can hold.
pub const MAX_VERTICES: usize = 64;
/// Obstacles at most (the kernel's polygon table).
pub const MAX_OBSTACLES: usize = 16;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    pub arm: Arm,
    pub area: Area,
    /// End-point region whose tiles are active (minus obstacle tiles); absent: the whole area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active: Option<Region>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Obstacle>,
    #[serde(deserialize_with = "pair::many")]
    pub path: Vec<[f64; 2]>,
    #[serde(default)]
    pub feasibility: Feasibility,
    /// Absent: clearance sum with obstacles, least bending without (SPEC 5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fitness: Option<Fitness>,
    #[serde(default)]
    pub sampling: Sampling,
    pub smoothing: Smoothing,
    #[serde(default)]
    pub refinement: Refinement,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Link lengths a_1..a_n.
    pub links: Vec<f64>,
    /// Symmetric limits |beta_i| <= limit, degrees: one value for all joints or one per joint.
    pub joint_limits_deg: JointLimits,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(untagged)]
pub enum JointLimits {
    All(f64),
    Each(Vec<f64>),
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Area {
    #[serde(deserialize_with = "pair::one")]
    pub x: [f64; 2],
    #[serde(deserialize_with = "pair::one")]
    pub y: [f64; 2],
    /// Side of the square tiles.
    pub tile: f64,
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Region {
    #[serde(deserialize_with = "pair::one")]
    pub x: [f64; 2],
    #[serde(deserialize_with = "pair::one")]
    pub y: [f64; 2],
}

/// A convex obstacle: an axis-aligned rectangle (shorthand) or a convex polygon.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rect: Option<Region>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "pair::some_many"
    )]
    pub polygon: Option<Vec<[f64; 2]>>,
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Feasibility {
    /// F4: above an obstacle the last joint is higher than the end point.
    pub approach_from_above: bool,
    /// F5: |beta_n| >= margin and |beta_{n-1}| <= limit - margin.
    pub readjustment: bool,
    pub readjustment_margin_deg: f64,
}

impl Default for Feasibility {
    fn default() -> Self {
        Self {
            approach_from_above: true,
            readjustment: false,
            readjustment_margin_deg: 20.0,
        }
    }
}

/// Fitness weights; the fitness is their weighted sum (higher is better).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Fitness {
    /// Sum over p_1..p_n of the distance to the nearest obstacle (the paper's choice).
    pub clearance_sum: f64,
    /// Minimum of those distances (the paper's failed first attempt, kept for comparison).
    pub clearance_min: f64,
    /// -(sum of beta_i^2): the least bent arm.
    pub least_bending: f64,
}

impl Default for Fitness {
    fn default() -> Self {
        Self {
            clearance_sum: 0.0,
            clearance_min: 0.0,
            least_bending: 0.0,
        }
    }
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Sampling {
    /// Best samples kept per tile while sampling.
    pub pool: usize,
    /// Most raw samples drawn in the generation stage.
    pub budget: u64,
    pub seed: u64,
}

impl Default for Sampling {
    fn default() -> Self {
        Self {
            pool: 5000,
            budget: 1_000_000_000,
            seed: 1,
        }
    }
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Smoothing {
    /// Compatibility threshold, radians.
    #[serde(default = "default_delta")]
    pub delta: f64,
    /// Rows per tile in the training set.
    pub keep: usize,
    /// The start tile: a point in it, or chosen from the pools (`"auto"`, the default).
    #[serde(default)]
    pub start: Start,
    /// The order tiles are compared in.
    #[serde(default)]
    pub order: Order,
    /// Samples drawn at most inside a short tile's allowed box, per tile and reference,
    /// before the pass moves on (0: no repair).
    #[serde(default = "default_repair")]
    pub repair: u32,
}

fn default_delta() -> f64 {
    0.5
}

pub(crate) fn default_repair() -> u32 {
    100_000
}

/// Where smoothing starts (SPEC 6, 6b).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Start {
    /// The candidate whose first component holds most path tiles, then most tiles.
    #[default]
    Auto,
    /// The tile containing this point.
    Point([f64; 2]),
}

impl Serialize for Start {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Start::Auto => s.serialize_str("auto"),
            Start::Point(p) => p.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Start {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Start;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"auto\" or a point [x, y]")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Start, E> {
                if v == "auto" {
                    Ok(Start::Auto)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, a: A) -> Result<Start, A::Error> {
                let v = Vec::<f64>::deserialize(serde::de::value::SeqAccessDeserializer::new(a))?;
                Ok(Start::Point(pair::exact(v)?))
            }
        }
        d.deserialize_any(V)
    }
}

/// The order smoothing compares tiles in (SPEC 6, 6b).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// The path's tiles in path order from the start, then outward breadth-first over the
    /// 4-neighbour graph: seams fall away from the path.
    #[default]
    PathFirst,
    /// Breadth-first over the 4-neighbour graph of active tiles from the start.
    BreadthFirst,
    /// The paper's: along the start tile's row, then up and down every column.
    Paper,
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Refinement {
    pub rounds: u32,
    /// Samples drawn inside each tile's allowed box per round.
    pub per_tile: u32,
}

impl Default for Refinement {
    fn default() -> Self {
        Self {
            rounds: 0,
            per_tile: 20_000,
        }
    }
}

/// Scenario files at most this large (a scenario is a few hundred bytes).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// The first `max` characters of `s`, with an ellipsis if it was longer.
fn excerpt(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        Some((i, _)) => format!("{}...", &s[..i]),
        None => s.to_string(),
    }
}

/// TOML text as `T`, its error on one line: "line L, column C: message" rather than toml's
/// multi-line snippet.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        let at = e.span().map(|sp| {
            let before = &text[..sp.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let line_start = before.rfind('\n').map_or(0, |i| i + 1);
            let col = before.len() - line_start + 1;
            let src = text[line_start..].lines().next().unwrap_or("").trim();
            format!("line {line}, column {col} (`{}`): ", excerpt(src, 80))
        });
        ScenarioError::Toml(format!("{}{}", at.unwrap_or_default(), e.message().trim()))
    })
}

/// Whether a scenario text names a URDF arm (`[arm] urdf = ...`): a spatial scenario.
pub fn is_spatial(text: &str) -> bool {
    toml::from_str::<toml::Table>(text).is_ok_and(|t| {
        t.get("arm")
            .and_then(|a| a.as_table())
            .is_some_and(|a| a.contains_key("urdf"))
    })
}

fn toml_name(text: &str) -> String {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get("name").and_then(|n| n.as_str().map(String::from)))
        .unwrap_or_default()
}

/// A planar or a spatial scenario, as a name or a file gives it.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyScenario {
    Planar(Box<Scenario>),
    Spatial(Box<spatial::SpatialScenario>),
}

impl AnyScenario {
    /// A built-in name (planar or spatial), or else a path to a TOML file; a spatial
    /// file's URDF is read relative to the file's folder.
    pub fn resolve(name_or_path: &str) -> Result<Self, ScenarioError> {
        if let Some(s) = builtin(name_or_path) {
            return Ok(Self::Planar(Box::new(s)));
        }
        if let Some(s) = spatial_builtin(name_or_path) {
            return Ok(Self::Spatial(Box::new(s)));
        }
        let p = Path::new(name_or_path);
        if !p.exists() {
            return Err(ScenarioError::Unknown(name_or_path.to_string()));
        }
        let text = read_scenario_file(p)?;
        if !is_spatial(&text) {
            return Scenario::from_toml_str(&text)
                .map(|s| Self::Planar(Box::new(s)))
                .map_err(|e| e.in_file(p));
        }
        let dir = p.parent().unwrap_or(Path::new("."));
        spatial::SpatialScenario::from_toml_str(&text, &spatial::UrdfSource::Folder(dir))
            .map(|s| Self::Spatial(Box::new(s)))
            .map_err(|e| e.in_file(p))
    }
}

/// A scenario file's text, refused past [`MAX_FILE_BYTES`].
fn read_scenario_file(path: &Path) -> Result<String, ScenarioError> {
    let cannot =
        |e: std::io::Error| ScenarioError::Io(format!("cannot read {}: {e}", path.display()));
    let size = std::fs::metadata(path).map_err(cannot)?.len();
    if size > MAX_FILE_BYTES {
        return Err(ScenarioError::Io(format!(
            "{}: {size} bytes; a scenario file is at most {MAX_FILE_BYTES} bytes",
            path.display()
        )));
    }
    std::fs::read_to_string(path).map_err(cannot)
}

impl Scenario {
    /// Parses TOML text and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = parse_toml(text).map_err(|e| {
            if is_spatial(text) {
                ScenarioError::Spatial(toml_name(text))
            } else {
                e
            }
        })?;
        s.validate()?;
        Ok(s)
    }

    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = read_scenario_file(path)?;
        Self::from_toml_str(&text).map_err(|e| e.in_file(path))
    }

    /// A built-in name, or else a path to a TOML file.
    pub fn resolve(name_or_path: &str) -> Result<Self, ScenarioError> {
        if let Some(s) = builtin(name_or_path) {
            return Ok(s);
        }
        if SPATIAL_BUILTIN_NAMES.contains(&name_or_path) {
            return Err(ScenarioError::Spatial(name_or_path.to_string()));
        }
        let p = Path::new(name_or_path);
        if p.exists() {
            return Self::from_file(p);
        }
        Err(ScenarioError::Unknown(name_or_path.to_string()))
    }

    /// TOML with every default made explicit; loads back to an equal scenario.
    pub fn to_toml(&self) -> String {
        let mut s = self.clone();
        s.fitness = Some(self.fitness());
        toml::to_string(&s).expect("a scenario always serialises")
    }

    pub fn n_links(&self) -> usize {
        self.arm.links.len()
    }

    /// Joint limits in radians, one per joint.
    pub fn limits_rad(&self) -> Vec<f64> {
        match &self.arm.joint_limits_deg {
            JointLimits::All(v) => vec![v.to_radians(); self.n_links()],
            JointLimits::Each(v) => v.iter().map(|d| d.to_radians()).collect(),
        }
    }

    pub fn fitness(&self) -> Fitness {
        self.fitness.unwrap_or(if self.obstacles.is_empty() {
            Fitness {
                least_bending: 1.0,
                ..Fitness::default()
            }
        } else {
            Fitness {
                clearance_sum: 1.0,
                ..Fitness::default()
            }
        })
    }

    /// Obstacles as counter-clockwise convex polygons.
    pub fn polygons(&self) -> Vec<Vec<[f64; 2]>> {
        self.obstacles.iter().map(Obstacle::ccw_vertices).collect()
    }

    /// Rows a generation can give at most: every active tile with `keep`.
    pub fn max_rows(&self) -> usize {
        Grid::new(self).active_count() * self.smoothing.keep
    }

    pub fn reach(&self) -> f64 {
        self.arm.links.iter().sum()
    }

    /// The mean link length: the clearance margin's bound and its default's unit.
    pub fn mean_link(&self) -> f64 {
        self.reach() / self.n_links() as f64
    }
}

impl Obstacle {
    pub fn rect(x: [f64; 2], y: [f64; 2]) -> Self {
        Self {
            rect: Some(Region { x, y }),
            polygon: None,
        }
    }

    /// Vertices counter-clockwise (the file may give either orientation).
    pub fn ccw_vertices(&self) -> Vec<[f64; 2]> {
        if let Some(r) = self.rect {
            return vec![
                [r.x[0], r.y[0]],
                [r.x[1], r.y[0]],
                [r.x[1], r.y[1]],
                [r.x[0], r.y[1]],
            ];
        }
        let mut v = self.polygon.clone().unwrap_or_default();
        if signed_area(&v) < 0.0 {
            v.reverse();
        }
        v
    }
}

/// Shoelace area, positive for counter-clockwise vertices.
pub fn signed_area(v: &[[f64; 2]]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

/// Pairs `[x, y]` read strictly: serde's arrays take the first two numbers of a longer list
/// and drop the rest, which would hide a typo in a point or a range.
mod pair {
    use serde::{Deserialize, Deserializer, de::Error};

    pub fn exact<E: Error>(v: Vec<f64>) -> Result<[f64; 2], E> {
        match v[..] {
            [a, b] => Ok([a, b]),
            _ => Err(E::invalid_length(v.len(), &"an array of length 2")),
        }
    }

    pub fn one<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        exact(Vec::<f64>::deserialize(d)?)
    }

    pub fn many<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
        Vec::<Vec<f64>>::deserialize(d)?
            .into_iter()
            .map(exact)
            .collect()
    }

    pub fn some_many<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<[f64; 2]>>, D::Error> {
        many(d).map(Some)
    }
}
