//! The four scenarios of SPEC section 10 (reconstructions of the paper's figures), and five
//! users' scenarios beyond the paper (other arms, other obstacles) defined by the TOML files
//! in `scenarios/`.

use super::*;

pub const BUILTIN_NAMES: [&str; 9] = [
    "free",
    "obstacle",
    "obstacle-fine",
    "obstacle-refined",
    "five-link",
    "mid-obstacle",
    "two-obstacles",
    "wrap",
    "ten-link",
];

/// The users' scenarios, as files a user would write.
const USER_SCENARIOS: [(&str, &str); 5] = [
    ("five-link", include_str!("../../scenarios/five-link.toml")),
    (
        "mid-obstacle",
        include_str!("../../scenarios/mid-obstacle.toml"),
    ),
    (
        "two-obstacles",
        include_str!("../../scenarios/two-obstacles.toml"),
    ),
    ("wrap", include_str!("../../scenarios/wrap.toml")),
    ("ten-link", include_str!("../../scenarios/ten-link.toml")),
];

/// The spatial built-ins (SPEC 11): real robots, read from the URDF files of `robots/`.
pub const SPATIAL_BUILTIN_NAMES: [&str; 2] = ["panda", "iiwa7"];

const SPATIAL_SCENARIOS: [(&str, &str); 2] = [
    ("panda", include_str!("../../scenarios/panda.toml")),
    ("iiwa7", include_str!("../../scenarios/iiwa7.toml")),
];

/// The robots the spatial built-ins name, under the paths their files give.
pub const ROBOTS: [(&str, &str); 2] = [
    (
        "../robots/panda.urdf",
        include_str!("../../robots/panda.urdf"),
    ),
    (
        "../robots/iiwa7.urdf",
        include_str!("../../robots/iiwa7.urdf"),
    ),
];

/// A spatial built-in by name.
pub fn spatial_builtin(name: &str) -> Option<spatial::SpatialScenario> {
    let (_, text) = SPATIAL_SCENARIOS.iter().find(|(n, _)| *n == name)?;
    let robots = spatial::UrdfSource::Embedded(&ROBOTS);
    Some(
        spatial::SpatialScenario::from_toml_str(text, &robots)
            .expect("a built-in spatial scenario is valid"),
    )
}

/// The 13-point path shared by all built-ins: every table I point and (-20, 70).
const PAPER_PATH: [[f64; 2]; 13] = [
    [0.0, 40.0],
    [-10.0, 40.0],
    [-20.0, 40.0],
    [-30.0, 50.0],
    [-30.0, 60.0],
    [-20.0, 70.0],
    [-20.0, 80.0],
    [-10.0, 80.0],
    [0.0, 80.0],
    [10.0, 80.0],
    [20.0, 80.0],
    [30.0, 80.0],
    [40.0, 80.0],
];

fn paper_arm() -> Arm {
    Arm {
        links: vec![25.0; 7],
        joint_limits_deg: JointLimits::All(120.0),
    }
}

/// SPEC 10's `free`: no obstacle, least bending, start at (0, 70).
fn free() -> Scenario {
    Scenario {
        name: "free".into(),
        description: "No obstacle; all 180 tiles of side 10; least bending".into(),
        arm: paper_arm(),
        area: paper_area(10.0),
        active: None,
        obstacles: vec![],
        path: PAPER_PATH.to_vec(),
        feasibility: Feasibility {
            approach_from_above: false,
            ..Feasibility::default()
        },
        fitness: Some(Fitness {
            least_bending: 1.0,
            ..Fitness::default()
        }),
        sampling: Sampling::default(),
        smoothing: Smoothing {
            delta: 0.5,
            keep: 3,
            start: Start::Point([0.0, 70.0]),
            order: Order::default(),
            repair: default_repair(),
        },
        refinement: Refinement {
            rounds: 1,
            per_tile: 20_000,
        },
    }
}

/// SPEC 10's obstacle scenarios: the rectangle on the bottom edge, start above it.
fn obstacle(name: &str, description: &str, tile: f64, keep: usize, rounds: u32) -> Scenario {
    Scenario {
        name: name.into(),
        description: description.into(),
        arm: paper_arm(),
        area: paper_area(tile),
        active: Some(Region {
            x: [-50.0, 50.0],
            y: [20.0, 100.0],
        }),
        obstacles: vec![Obstacle::rect([10.0, 50.0], [20.0, 70.0])],
        path: PAPER_PATH.to_vec(),
        feasibility: Feasibility::default(),
        fitness: Some(Fitness {
            clearance_sum: 1.0,
            ..Fitness::default()
        }),
        sampling: Sampling::default(),
        smoothing: Smoothing {
            delta: 0.5,
            keep,
            start: Start::Point([20.0, 72.0]),
            order: Order::default(),
            repair: default_repair(),
        },
        refinement: Refinement {
            rounds,
            per_tile: 20_000,
        },
    }
}

fn paper_area(tile: f64) -> Area {
    Area {
        x: [-90.0, 90.0],
        y: [20.0, 120.0],
        tile,
    }
}

pub fn builtin(name: &str) -> Option<Scenario> {
    if let Some((_, text)) = USER_SCENARIOS.iter().find(|(n, _)| *n == name) {
        return Some(Scenario::from_toml_str(text).expect("a built-in scenario is valid"));
    }
    let s = match name {
        "free" => free(),
        "obstacle" => obstacle(
            "obstacle",
            "Rectangle obstacle on the bottom edge; 60 tiles of side 10; clearance sum",
            10.0,
            10,
            0,
        ),
        "obstacle-fine" => obstacle(
            "obstacle-fine",
            "The obstacle scenario with tiles of side 5: 240 tiles, keep 7",
            5.0,
            7,
            0,
        ),
        "obstacle-refined" => obstacle(
            "obstacle-refined",
            "obstacle-fine plus 2 refinement rounds (the paper's final network)",
            5.0,
            7,
            2,
        ),
        _ => return None,
    };
    Some(s)
}
