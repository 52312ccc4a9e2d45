//! Every rule a spatial scenario must satisfy, each failure naming the field, the value and
//! the rule, as planar scenarios' do.

use super::super::validate::{
    bad, check_counts, check_name, check_refinement, finite, magnitude, positive, range,
};
use super::*;
use crate::geometry::capsule::{capsule_meets_box, point_seg_dist2, seg_seg_dist2};

/// Voxels at most in a grid (the pools' index and the per-voxel tables).
pub const MAX_VOXELS: usize = 4_000_000;

pub(super) fn check(file: SpatialFile, chain: Chain) -> Result<SpatialScenario, ScenarioError> {
    check_name(&file.name)?;
    let n = chain.joints.len();
    let limits = check_limits(&file.arm, &chain)?;
    let radii = check_radii(&file.arm, n)?;
    check_contacts(&file.arm, n)?;
    for (k, v) in file.arm.tool_offset.iter().enumerate() {
        magnitude(&format!("arm.tool_offset[{k}]"), *v)?;
    }
    check_area(&file)?;
    let obstacles = check_obstacles(&file)?;
    check_path(&file)?;
    check_feasibility(&file.feasibility)?;
    if let Some(f) = file.fitness {
        for (field, v) in [
            ("fitness.clearance_sum", f.clearance_sum),
            ("fitness.clearance_min", f.clearance_min),
            ("fitness.least_bending", f.least_bending),
        ] {
            magnitude(field, v)?;
        }
        positive("fitness.clearance_cap", f.clearance_cap)?;
    }
    let m = &file.smoothing;
    check_counts(&file.sampling, m.delta, m.keep, m.repair)?;
    if m.order == Order::Paper {
        return Err(bad(
            "smoothing.order",
            "paper",
            "the paper's order walks the rows and columns of a plane; use \"path-first\" or \"breadth-first\" over voxels",
        ));
    }
    if let Some(p) = m.start {
        point_in_area("smoothing.start", p, &file.area)?;
    }
    check_refinement(&file.refinement)?;
    let s = SpatialScenario {
        file,
        chain,
        limits,
        radii,
        obstacles,
    };
    check_base_clear(&s)?;
    check_grid(&s)?;
    Ok(s)
}

/// The URDF's limits, narrowed where the scenario says; radians.
fn check_limits(arm: &UrdfArm, chain: &Chain) -> Result<Vec<[f64; 2]>, ScenarioError> {
    let n = chain.joints.len();
    let urdf: Vec<[f64; 2]> = chain.joints.iter().map(|j| [j.lower, j.upper]).collect();
    let Some(deg) = &arm.joint_limits_deg else {
        return Ok(urdf);
    };
    if deg.len() != n {
        return Err(bad(
            "arm.joint_limits_deg",
            deg,
            &format!("needs one [lower, upper] per moving joint ({n})"),
        ));
    }
    let mut out = Vec::with_capacity(n);
    for (i, (&[lo, hi], j)) in deg.iter().zip(&chain.joints).enumerate() {
        let field = format!("arm.joint_limits_deg[{i}]");
        range(&field, [lo, hi])?;
        let (ulo, uhi) = (j.lower.to_degrees(), j.upper.to_degrees());
        let tol = 1e-9 * (1.0 + ulo.abs().max(uhi.abs()));
        if lo < ulo - tol || hi > uhi + tol {
            return Err(bad(
                field,
                [lo, hi],
                &format!(
                    "must lie within `{}`'s limits in the URDF, [{ulo:.4}, {uhi:.4}] degrees",
                    j.name
                ),
            ));
        }
        out.push([lo.to_radians().max(j.lower), hi.to_radians().min(j.upper)]);
    }
    Ok(out)
}

fn check_radii(arm: &UrdfArm, n: usize) -> Result<Vec<f64>, ScenarioError> {
    let radii = match &arm.link_radius {
        Radii::All(r) => vec![*r; n + 1],
        Radii::Each(v) if v.len() == n + 1 => v.clone(),
        Radii::Each(v) => {
            return Err(bad(
                "arm.link_radius",
                v,
                &format!(
                    "needs one radius for all capsules or one per capsule: the base's, then one \
                     per moving joint ({})",
                    n + 1
                ),
            ));
        }
    };
    for (k, &r) in radii.iter().enumerate() {
        let field = match arm.link_radius {
            Radii::All(_) => "arm.link_radius".to_string(),
            Radii::Each(_) => format!("arm.link_radius[{k}]"),
        };
        magnitude(&field, r)?;
        if r < 0.0 {
            return Err(bad(field, r, "a capsule radius must not be negative"));
        }
    }
    Ok(radii)
}

fn check_contacts(arm: &UrdfArm, n: usize) -> Result<(), ScenarioError> {
    for (k, &[i, j]) in arm.allowed_contacts.iter().enumerate() {
        let field = format!("arm.allowed_contacts[{k}]");
        if i > n || j > n {
            return Err(bad(
                field,
                [i, j],
                &format!("capsules are numbered 0 (the base) to {n} (the last link)"),
            ));
        }
        if i.abs_diff(j) < 2 {
            return Err(bad(
                field,
                [i, j],
                "only capsules at least two apart are tested for contact",
            ));
        }
    }
    Ok(())
}

fn check_area(file: &SpatialFile) -> Result<(), ScenarioError> {
    let a = &file.area;
    for (axis, r) in [("x", a.x), ("y", a.y), ("z", a.z)] {
        let field = format!("area.{axis}");
        range(&field, r)?;
        magnitude(&format!("{field}[0]"), r[0])?;
        magnitude(&format!("{field}[1]"), r[1])?;
        if a.voxel > r[1] - r[0] {
            return Err(bad(
                "area.voxel",
                a.voxel,
                &format!("is larger than the area's {axis} extent ({})", r[1] - r[0]),
            ));
        }
    }
    positive("area.voxel", a.voxel)?;
    if let Some(c) = &file.active {
        for (axis, r, ar) in [("x", c.x, a.x), ("y", c.y, a.y), ("z", c.z, a.z)] {
            let field = format!("active.{axis}");
            range(&field, r)?;
            if r[1] <= ar[0] || r[0] >= ar[1] {
                return Err(bad(
                    field,
                    r,
                    &format!("must overlap the area's {axis} range {ar:?}"),
                ));
            }
        }
    }
    Ok(())
}

fn check_obstacles(file: &SpatialFile) -> Result<Vec<Shape>, ScenarioError> {
    let mut out = Vec::new();
    for (k, o) in file.obstacles.iter().enumerate() {
        let field = format!("obstacles[{k}]");
        let Some(shape) = o.shape() else {
            return Err(bad(
                field,
                o,
                "needs exactly one of `box`, `sphere` and `capsule`",
            ));
        };
        match shape {
            Shape::Box(b) => {
                for (axis, r) in [("x", b.x), ("y", b.y), ("z", b.z)] {
                    range(&format!("{field}.box.{axis}"), r)?;
                    magnitude(&format!("{field}.box.{axis}[0]"), r[0])?;
                    magnitude(&format!("{field}.box.{axis}[1]"), r[1])?;
                }
            }
            Shape::Sphere(s) => {
                point(&format!("{field}.sphere.center"), s.center)?;
                positive(&format!("{field}.sphere.radius"), s.radius)?;
            }
            Shape::Capsule(c) => {
                point(&format!("{field}.capsule.a"), c.a)?;
                point(&format!("{field}.capsule.b"), c.b)?;
                positive(&format!("{field}.capsule.radius"), c.radius)?;
            }
        }
        out.push(shape);
    }
    for (kind, count) in [
        (
            "box",
            out.iter().filter(|s| matches!(s, Shape::Box(_))).count(),
        ),
        (
            "sphere",
            out.iter().filter(|s| matches!(s, Shape::Sphere(_))).count(),
        ),
        (
            "capsule",
            out.iter()
                .filter(|s| matches!(s, Shape::Capsule(_)))
                .count(),
        ),
    ] {
        if count > MAX_SPATIAL_OBSTACLES {
            return Err(bad(
                "obstacles",
                count,
                &format!("at most {MAX_SPATIAL_OBSTACLES} obstacles of each kind ({kind})"),
            ));
        }
    }
    Ok(out)
}

fn point(field: &str, p: [f64; 3]) -> Result<(), ScenarioError> {
    for (k, v) in p.iter().enumerate() {
        magnitude(&format!("{field}[{k}]"), *v)?;
    }
    Ok(())
}

fn point_in_area(field: &str, p: [f64; 3], a: &VoxelArea) -> Result<(), ScenarioError> {
    point(field, p)?;
    let inside = [a.x, a.y, a.z]
        .iter()
        .zip(p)
        .all(|(r, v)| v >= r[0] && v <= r[1]);
    if !inside {
        return Err(bad(
            field,
            p,
            &format!(
                "must lie inside the area x in {:?}, y in {:?}, z in {:?}",
                a.x, a.y, a.z
            ),
        ));
    }
    Ok(())
}

fn check_path(file: &SpatialFile) -> Result<(), ScenarioError> {
    if file.path.is_empty() {
        return Err(bad(
            "path",
            &file.path,
            "needs at least one point [x, y, z]",
        ));
    }
    for (i, p) in file.path.iter().enumerate() {
        point_in_area(&format!("path[{i}]"), *p, &file.area)?;
    }
    Ok(())
}

fn check_feasibility(f: &SpatialFeasibility) -> Result<(), ScenarioError> {
    if let Some(z) = f.floor {
        magnitude("feasibility.floor", z)?;
    }
    if let Some(a) = f.approach {
        point("feasibility.approach.axis", a.axis)?;
        if a.axis.iter().all(|&v| v == 0.0) {
            return Err(bad(
                "feasibility.approach.axis",
                a.axis,
                "must not be the zero vector",
            ));
        }
        finite("feasibility.approach.within_deg", a.within_deg)?;
        if !(a.within_deg > 0.0 && a.within_deg <= 180.0) {
            return Err(bad(
                "feasibility.approach.within_deg",
                a.within_deg,
                "must lie in (0, 180] degrees",
            ));
        }
    }
    Ok(())
}

/// The base's capsule never moves: an obstacle on it, the floor above it, or an approach
/// test on a last link of zero length would refuse every sample.
fn check_base_clear(s: &SpatialScenario) -> Result<(), ScenarioError> {
    let pts = s.arm().points(&vec![0.0; s.n_joints()]);
    let (a, b, r) = (pts[0], pts[1], s.radii[0]);
    for (k, o) in s.obstacles.iter().enumerate() {
        let hit = match o {
            Shape::Box(c) => capsule_meets_box(a, b, r, c.lo(), c.hi()),
            Shape::Sphere(c) => point_seg_dist2(c.center, a, b) < (r + c.radius).powi(2),
            Shape::Capsule(c) => seg_seg_dist2(a, b, c.a, c.b) < (r + c.radius).powi(2),
        };
        if hit {
            return Err(bad(
                format!("obstacles[{k}]"),
                o,
                "meets the base's capsule (from the base origin to the first joint), which \
                 never moves",
            ));
        }
    }
    if let Some(z) = s.file.feasibility.floor
        && pts[1][2] < z + s.radii[1]
    {
        return Err(bad(
            "feasibility.floor",
            z,
            &format!(
                "puts the first joint's capsule (at height {:.4}, radius {}) below the floor \
                 in every pose",
                pts[1][2], s.radii[1]
            ),
        ));
    }
    if s.file.feasibility.approach.is_some() {
        let n = s.n_joints();
        let last = crate::arm::spatial::dist(pts[n], pts[n + 1]);
        if last <= 1e-12 {
            return Err(bad(
                "feasibility.approach",
                "on",
                "needs a last link of positive length (from the last joint to the end \
                 point): set arm.tool_offset or choose another tip_link",
            ));
        }
    }
    Ok(())
}

fn check_grid(s: &SpatialScenario) -> Result<(), ScenarioError> {
    let a = &s.file.area;
    let cells: f64 = [a.x, a.y, a.z]
        .iter()
        .map(|r| ((r[1] - r[0]) / a.voxel).ceil())
        .product();
    if cells > MAX_VOXELS as f64 {
        return Err(bad(
            "area.voxel",
            a.voxel,
            &format!(
                "gives {cells:e} voxels; at most {MAX_VOXELS} are supported: use larger voxels"
            ),
        ));
    }
    let grid = s.grid();
    if grid.active_count() == 0 {
        return Err(bad(
            "active",
            s.file.active,
            "leaves no active voxel (inside the active box and clear of every obstacle)",
        ));
    }
    Ok(())
}
