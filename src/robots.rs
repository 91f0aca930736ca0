//! The URDFs of `robots/`, embedded in the crate so that the tools work
//! from any folder. Sources of their numbers: `robots/README.md`.

/// The paper's 1-DOF rig: a 19 kg cart on a rail along x, damping 20 N·s/m.
pub const PAPER_SDOF_URDF: &str = include_str!("../robots/paper_sdof.urdf");
/// A planar 2-link arm (two 0.5 m, 1 kg rods hinged about y).
pub const PLANAR_2LINK_URDF: &str = include_str!("../robots/planar_2link.urdf");
/// A UR5e-class 6-DOF arm.
pub const UR5E_URDF: &str = include_str!("../robots/ur5e.urdf");
/// A Franka-Panda-class 7-DOF arm (no hand).
pub const PANDA_ARM_URDF: &str = include_str!("../robots/panda_arm.urdf");

use std::f64::consts::FRAC_PI_2;

use crate::model::{Model, ModelError};

/// A bundled robot: its URDF, the frame its tool is attached to, and the
/// home pose that tests, benches and examples start from (joint order of
/// [`Model::joint_names`], rad or m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Robot {
    /// The file stem in `robots/`.
    pub name: &'static str,
    /// The URDF text.
    pub urdf: &'static str,
    /// The tool frame (the flange of the arms).
    pub tool: &'static str,
    /// The home pose: for the arms, the tool points straight down above
    /// the table of the bundled scenarios, away from joint limits and
    /// singularities.
    pub home: &'static [f64],
}

impl Robot {
    /// The robot's model.
    pub fn model(&self) -> Result<Model, ModelError> {
        Model::from_urdf_str(self.urdf)
    }
}

/// The paper's 1-DOF cart; the tool is the cart's contact face, home at x = 0.
pub const PAPER_SDOF: Robot = Robot {
    name: "paper_sdof",
    urdf: PAPER_SDOF_URDF,
    tool: "tool",
    home: &[0.0],
};

/// The planar 2-link arm, stretched out along x.
pub const PLANAR_2LINK: Robot = Robot {
    name: "planar_2link",
    urdf: PLANAR_2LINK_URDF,
    tool: "tip",
    home: &[0.0, 0.0],
};

/// The UR5e-class arm; at home the flange points straight down.
pub const UR5E: Robot = Robot {
    name: "ur5e",
    urdf: UR5E_URDF,
    tool: "tool0",
    home: &[0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0],
};

/// The Panda-class arm; home is near Franka's "ready" pose, the flange pointing down.
pub const PANDA_ARM: Robot = Robot {
    name: "panda_arm",
    urdf: PANDA_ARM_URDF,
    tool: "panda_flange",
    home: &[0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785],
};

/// Every bundled robot.
pub const ALL: [Robot; 4] = [PAPER_SDOF, PLANAR_2LINK, UR5E, PANDA_ARM];
