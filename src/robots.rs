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
