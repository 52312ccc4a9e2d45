//! The serial chain of a URDF file between two links (SPEC 11): revolute and continuous
//! joints move, fixed joints fold into the next transform, anything else is refused by
//! name. The chain is kept in a normal form where every joint turns about its own z axis,
//! so that both kinematics executors do one kind of rotation.

use crate::arm::frame::Frame;
use std::collections::HashMap;

/// One moving joint of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    pub name: String,
    /// The link the joint moves.
    pub child: String,
    /// URDF limits, radians (continuous joints: ±π).
    pub lower: f64,
    pub upper: f64,
    /// From the previous joint's frame (normal form) to this joint's frame before its
    /// rotation: the folded fixed joints, the URDF origin, and the turn that puts the
    /// joint's axis on z.
    pub origin: Frame,
    /// The URDF's own data, for checks against an independent kinematics: the fixed
    /// joints' origins before this one (in order), this joint's origin and unit axis.
    pub urdf: UrdfJoint,
}

/// A joint as the URDF writes it.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    pub fixed_before: Vec<([f64; 3], [f64; 3])>,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub axis: [f64; 3],
}

/// The moving joints from base to tip, and the fixed transform from the last joint's frame
/// (normal form) to the tip link.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    pub joints: Vec<ChainJoint>,
    pub tip: Frame,
    /// The fixed joints after the last moving one, as the URDF writes them.
    pub tip_fixed: Vec<([f64; 3], [f64; 3])>,
}

/// Why a URDF cannot give a chain: one line naming the joint or the link.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum UrdfError {
    #[error("not a URDF the reader understands: {0}")]
    Parse(String),
    #[error("there is no link `{link}` in the URDF (its links: {known})")]
    MissingLink { link: String, known: String },
    #[error(
        "`{tip}` does not hang below `{base}`: the chain up from `{tip}` ends at `{root}` \
         without passing `{base}`"
    )]
    NotAChain {
        base: String,
        tip: String,
        root: String,
    },
    #[error("joint `{joint}` is {kind}: only revolute, continuous and fixed joints are supported")]
    Kind { joint: String, kind: String },
    #[error("joint `{joint}` mimics `{of}`: mimic joints are not supported")]
    Mimic { joint: String, of: String },
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis { joint: String },
    #[error("joint `{joint}` has the limits [{lower}, {upper}]: lower must be below upper")]
    Limits {
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("`{base}` and `{tip}` are joined by no moving joint")]
    NoJoint { base: String, tip: String },
    #[error("the chain has {0} moving joints; at most {max} are supported", max = super::MAX_JOINTS)]
    TooLong(usize),
}

/// The chain of `text` (a URDF document) from `base` to `tip`.
pub fn read_chain(text: &str, base: &str, tip: &str) -> Result<Chain, UrdfError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse(one_line(&e)))?;
    for link in [base, tip] {
        if !robot.links.iter().any(|l| l.name == link) {
            let known: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
            return Err(UrdfError::MissingLink {
                link: link.to_string(),
                known: known.join(", "),
            });
        }
    }
    let path = joints_between(&robot, base, tip)?;
    fold(&path, base, tip)
}

fn one_line(e: &impl std::fmt::Display) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// The URDF joints from `base` down to `tip`, in order.
fn joints_between<'a>(
    robot: &'a urdf_rs::Robot,
    base: &str,
    tip: &str,
) -> Result<Vec<&'a urdf_rs::Joint>, UrdfError> {
    let parent_of: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let mut path = Vec::new();
    let mut link = tip;
    while link != base {
        match parent_of.get(link) {
            Some(j) if path.len() <= robot.joints.len() => {
                path.push(*j);
                link = j.parent.link.as_str();
            }
            _ => {
                return Err(UrdfError::NotAChain {
                    base: base.into(),
                    tip: tip.into(),
                    root: link.into(),
                });
            }
        }
    }
    path.reverse();
    Ok(path)
}

/// The joints from `base` to `tip` in normal form: fixed joints folded forward, each axis
/// turned onto z.
fn fold(path: &[&urdf_rs::Joint], base: &str, tip: &str) -> Result<Chain, UrdfError> {
    let mut joints = Vec::new();
    let mut pending = Frame::IDENTITY;
    let mut fixed = Vec::new();
    for j in path {
        if let Some(m) = &j.mimic {
            return Err(UrdfError::Mimic {
                joint: j.name.clone(),
                of: m.joint.clone(),
            });
        }
        let (xyz, rpy) = (j.origin.xyz.0, j.origin.rpy.0);
        let (lower, upper) = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                pending = pending.then(&Frame::from_xyz_rpy(xyz, rpy));
                fixed.push((xyz, rpy));
                continue;
            }
            urdf_rs::JointType::Revolute => (j.limit.lower, j.limit.upper),
            urdf_rs::JointType::Continuous => (-std::f64::consts::PI, std::f64::consts::PI),
            ref other => {
                return Err(UrdfError::Kind {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        };
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(UrdfError::Limits {
                joint: j.name.clone(),
                lower,
                upper,
            });
        }
        let axis = unit(j.axis.xyz.0).ok_or_else(|| UrdfError::ZeroAxis {
            joint: j.name.clone(),
        })?;
        let turn = Frame::z_onto(axis);
        let origin = pending.then(&Frame::from_xyz_rpy(xyz, rpy)).then(&turn);
        // The next transform starts in this joint's turned frame: undo the turn there.
        pending = turn.inverse();
        joints.push(ChainJoint {
            name: j.name.clone(),
            child: j.child.link.clone(),
            lower,
            upper,
            origin,
            urdf: UrdfJoint {
                fixed_before: std::mem::take(&mut fixed),
                xyz,
                rpy,
                axis,
            },
        });
    }
    if joints.is_empty() {
        // The same link, or joined by fixed joints only.
        return Err(UrdfError::NoJoint {
            base: base.into(),
            tip: tip.into(),
        });
    }
    if joints.len() > super::MAX_JOINTS {
        return Err(UrdfError::TooLong(joints.len()));
    }
    Ok(Chain {
        joints,
        tip: pending,
        tip_fixed: fixed,
    })
}

fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    (n.is_finite() && n > 1e-12).then(|| [a[0] / n, a[1] / n, a[2] / n])
}
