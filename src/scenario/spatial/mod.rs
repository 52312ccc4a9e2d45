//! Spatial scenarios (SPEC 11): a serial arm read from a URDF file, a box of voxels, box,
//! sphere and capsule obstacles, a floor, an optional approach cone and a 3-D path, in the
//! same TOML as the planar scenarios and validated field by field the same way.

pub mod urdf;
mod validate;

pub use urdf::{Chain, ChainJoint, UrdfError, UrdfJoint};

use super::{Order, Refinement, Sampling, ScenarioError};
use crate::arm::spatial::SpatialArm;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Moving joints at most: the kernel's parameter block holds this many.
pub const MAX_JOINTS: usize = 15;
/// Capsules at most: the base's and one per joint.
pub const MAX_CAPSULES: usize = MAX_JOINTS + 1;
/// Obstacles of each kind at most.
pub const MAX_SPATIAL_OBSTACLES: usize = 16;

/// A spatial scenario as its TOML file writes it.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpatialFile {
    pub name: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    pub arm: UrdfArm,
    pub area: VoxelArea,
    /// End-point region whose voxels are active (minus obstacle voxels); absent: the area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active: Option<Cuboid>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Solid>,
    pub path: Vec<[f64; 3]>,
    #[serde(default)]
    pub feasibility: SpatialFeasibility,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fitness: Option<SpatialFitness>,
    #[serde(default)]
    pub sampling: Sampling,
    pub smoothing: SpatialSmoothing,
    #[serde(default)]
    pub refinement: Refinement,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UrdfArm {
    /// The URDF file, relative to the scenario file's folder.
    pub urdf: String,
    pub base_link: String,
    pub tip_link: String,
    /// The end point in the tip link's frame.
    #[serde(default)]
    pub tool_offset: [f64; 3],
    /// Capsule radii: one for all, or one per capsule (the base's, then one per joint).
    pub link_radius: Radii,
    /// Narrowed limits [lower, upper] per joint, degrees; absent: the URDF's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limits_deg: Option<Vec<[f64; 2]>>,
    /// Capsule pairs [i, j] exempt from the self-contact test (S2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub allowed_contacts: Vec<[usize; 2]>,
}

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(untagged)]
pub enum Radii {
    All(f64),
    Each(Vec<f64>),
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VoxelArea {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
    /// Side of the cubic voxels.
    pub voxel: f64,
}

/// An axis-aligned box.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Cuboid {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
}

impl Cuboid {
    pub fn lo(&self) -> [f64; 3] {
        [self.x[0], self.y[0], self.z[0]]
    }

    pub fn hi(&self) -> [f64; 3] {
        [self.x[1], self.y[1], self.z[1]]
    }
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ball {
    pub center: [f64; 3],
    pub radius: f64,
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Rod {
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub radius: f64,
}

/// One obstacle: exactly one of its fields is given.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Solid {
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub cuboid: Option<Cuboid>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere: Option<Ball>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub capsule: Option<Rod>,
}

/// An obstacle of a validated scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Box(Cuboid),
    Sphere(Ball),
    Capsule(Rod),
}

impl Solid {
    /// The one shape given (validation refuses none or several).
    pub fn shape(&self) -> Option<Shape> {
        match (self.cuboid, self.sphere, self.capsule) {
            (Some(b), None, None) => Some(Shape::Box(b)),
            (None, Some(s), None) => Some(Shape::Sphere(s)),
            (None, None, Some(c)) => Some(Shape::Capsule(c)),
            _ => None,
        }
    }
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Approach {
    /// The direction the last link should point along (normalised when read).
    pub axis: [f64; 3],
    pub within_deg: f64,
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SpatialFeasibility {
    /// S4: no capsule but the base's below this height; absent: no floor.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor: Option<f64>,
    /// S5: the last link within `within_deg` of `axis`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub approach: Option<Approach>,
    /// S2 on or off.
    pub self_contact: bool,
}

impl Default for SpatialFeasibility {
    fn default() -> Self {
        Self {
            floor: None,
            approach: None,
            self_contact: true,
        }
    }
}

/// Fitness weights (SPEC 11): clearance of the joint origins and the end point to the
/// obstacles, capped, summed and least; least bending from mid-range.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SpatialFitness {
    pub clearance_sum: f64,
    pub clearance_min: f64,
    pub least_bending: f64,
    /// Clearances count up to this distance (the URDF's units).
    pub clearance_cap: f64,
}

impl Default for SpatialFitness {
    fn default() -> Self {
        Self {
            clearance_sum: 0.0,
            clearance_min: 0.0,
            least_bending: 0.0,
            clearance_cap: 0.2,
        }
    }
}

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpatialSmoothing {
    #[serde(default = "super::default_delta")]
    pub delta: f64,
    pub keep: usize,
    /// The start voxel: a point in it; absent: chosen from the pools.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<[f64; 3]>,
    #[serde(default)]
    pub order: Order,
    #[serde(default = "super::default_repair")]
    pub repair: u32,
}

/// A validated spatial scenario: the file, and the chain it names, read.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialScenario {
    pub file: SpatialFile,
    pub chain: Chain,
    /// Joint limits [lower, upper] in radians, the scenario's narrowing of the URDF's.
    pub limits: Vec<[f64; 2]>,
    /// One radius per capsule: the base's, then one per joint.
    pub radii: Vec<f64>,
    pub obstacles: Vec<Shape>,
}

/// Where a scenario's URDF comes from: a folder on disk, or the built-ins' robots.
pub enum UrdfSource<'a> {
    Folder(&'a Path),
    Embedded(&'a [(&'a str, &'a str)]),
}

impl UrdfSource<'_> {
    fn read(&self, name: &str) -> Result<String, ScenarioError> {
        let fail = |why: String| ScenarioError::Invalid {
            field: "arm.urdf".into(),
            value: format!("{name:?}"),
            rule: why,
        };
        match self {
            UrdfSource::Folder(dir) => {
                let path: PathBuf = dir.join(name);
                let size = std::fs::metadata(&path)
                    .map_err(|e| fail(format!("cannot read {}: {e}", path.display())))?
                    .len();
                if size > MAX_URDF_BYTES {
                    return Err(fail(format!(
                        "{}: {size} bytes; a URDF file is at most {MAX_URDF_BYTES} bytes",
                        path.display()
                    )));
                }
                std::fs::read_to_string(&path)
                    .map_err(|e| fail(format!("cannot read {}: {e}", path.display())))
            }
            UrdfSource::Embedded(files) => files
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, text)| text.to_string())
                .ok_or_else(|| fail("is not one of the built-in robots".into())),
        }
    }
}

/// URDF files at most this large (the Panda's is 20 kB).
pub const MAX_URDF_BYTES: u64 = 8 << 20;

impl SpatialScenario {
    /// Parses a TOML text whose `[arm]` names a URDF, reads the URDF, validates both.
    pub fn from_toml_str(text: &str, urdfs: &UrdfSource) -> Result<Self, ScenarioError> {
        let file: SpatialFile = super::parse_toml(text)?;
        let urdf = urdfs.read(&file.arm.urdf)?;
        let chain =
            urdf::read_chain(&urdf, &file.arm.base_link, &file.arm.tip_link).map_err(|error| {
                ScenarioError::Urdf {
                    file: file.arm.urdf.clone(),
                    error,
                }
            })?;
        validate::check(file, chain)
    }

    pub fn n_joints(&self) -> usize {
        self.chain.joints.len()
    }

    pub fn name(&self) -> &str {
        &self.file.name
    }

    pub fn arm(&self) -> SpatialArm {
        SpatialArm {
            origins: self.chain.joints.iter().map(|j| j.origin).collect(),
            tip: self.chain.tip,
            tool: self.file.arm.tool_offset,
        }
    }

    /// The weights in effect: the file's, or clearance sum with obstacles and least
    /// bending without (as planar scenarios).
    pub fn fitness(&self) -> SpatialFitness {
        self.file.fitness.unwrap_or_else(|| SpatialFitness {
            clearance_sum: if self.obstacles.is_empty() { 0.0 } else { 1.0 },
            least_bending: if self.obstacles.is_empty() { 1.0 } else { 0.0 },
            ..SpatialFitness::default()
        })
    }

    /// Whether capsules i and j are exempt from S2.
    pub fn contact_allowed(&self, i: usize, j: usize) -> bool {
        self.file
            .arm
            .allowed_contacts
            .iter()
            .any(|&[a, b]| (a, b) == (i, j) || (a, b) == (j, i))
    }

    /// TOML with the fitness weights made explicit; loads back to an equal scenario.
    pub fn to_toml(&self) -> String {
        let mut f = self.file.clone();
        f.fitness = Some(self.fitness());
        toml::to_string(&f).expect("a scenario always serialises")
    }

    /// The voxel grid of the area.
    pub fn grid(&self) -> super::Grid {
        super::Grid::voxels(self)
    }
}
