//! Environment fixtures placed against the bundled arms, for the
//! whole-arm contact tests and the plan check's.

use super::root;

/// A 2 cm thick box across the UR5e's forearm at its start pose: 40 cm
/// long across the forearm's axis, its top 3 mm into the forearm's
/// cylinder from below.
pub fn across_forearm(text: String) -> String {
    let model = delayref::Model::from_urdf_file(root().join("robots/ur5e.urdf")).unwrap();
    let mut data = delayref::Data::new(&model);
    delayref::dynamics::forward_kinematics(&model, &mut data, delayref::robots::UR5E.home).unwrap();
    let forearm = model.frame_id("forearm_link").unwrap();
    let x = delayref::dynamics::frame_placement(&model, &data, forearm).unwrap();
    // The collision cylinder's centre (robots/ur5e.urdf: at (−0.1961, 0,
    // 0.02), radius 5 cm, along the frame's x).
    let centre = x.transform_point(&nalgebra::Vector3::new(-0.1961, 0.0, 0.02));
    let axis = x.rotation * nalgebra::Vector3::x();
    assert!(
        axis.z.abs() < 0.1,
        "the forearm lies level at the start: {axis:?}"
    );
    let top = centre.z - 0.05 + 0.003;
    fixture(text, centre.x, centre.y, top, axis.y.atan2(axis.x))
}

/// `text` with a fixture before its `[path]`: a 2 × 40 × 2 cm box of
/// 10⁴ N/m, its top face's centre at `(x, y, top)`, its 2 cm side along
/// the world's yaw `yaw` (rad), so that it lies across a link along it.
pub fn fixture(text: String, x: f64, y: f64, top: f64, yaw: f64) -> String {
    text.replace(
        "[path]",
        &format!(
            "[[environment]]\nname = \"fixture\"\nshape = {{ type = \"box\", size = [0.02, 0.4, 0.02] }}\n\
             position = [{x}, {y}, {}]\nrpy = [0.0, 0.0, {yaw}]\nstiffness = 10000.0\ndamping = 50.0\n\n[path]",
            top - 0.01
        ),
    )
}
