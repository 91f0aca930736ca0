//! World-aligned Jacobians, frame velocities and bias accelerations `J̇ q̇`.

use nalgebra::{Matrix6xX, Vector3, Vector6};

use super::kinematics::placement_of;
use super::{check_len, Data, DynamicsError};
use crate::model::{FrameId, JointKind, Model};
use crate::spatial::Se3;

/// The world-aligned geometric Jacobian of a frame's origin, written into
/// `out` (6 × nv, rows `vx vy vz wx wy wz`): `[ṗ; ω] = J q̇` with `ṗ` the
/// world velocity of the frame origin and `ω` its world angular velocity.
///
/// Uses the placements of the last [`forward_kinematics`](super::forward_kinematics)
/// (or any pass that computes them).
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: FrameId,
    out: &mut Matrix6xX<f64>,
) -> Result<(), DynamicsError> {
    point_jacobian(model, data, frame, &Vector3::zeros(), out)
}

/// The world-aligned Jacobian of a point fixed to a frame, given by its
/// coordinates `point` in that frame (m). See [`frame_jacobian`].
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    frame: FrameId,
    point: &Vector3<f64>,
    out: &mut Matrix6xX<f64>,
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_len("jacobian columns", out.ncols(), model.nv())?;
    let f = model
        .frames
        .get(frame.0)
        .ok_or(DynamicsError::Frame(frame.0))?;
    let p = placement_of(data, f).transform_point(point);
    out.as_mut_slice().fill(0.0);
    let mut j = f.joint;
    while j != 0 {
        let x = &data.world_from_joint[j];
        let (axis, prismatic) = match model.joints[j].kind {
            JointKind::Revolute { axis } => (axis, false),
            JointKind::Prismatic { axis } => (axis, true),
        };
        let w = x.rotation * axis.vector();
        let mut col = out.column_mut(j - 1);
        if prismatic {
            col.fixed_rows_mut::<3>(0).copy_from(&w);
        } else {
            col.fixed_rows_mut::<3>(0)
                .copy_from(&w.cross(&(p - x.translation)));
            col.fixed_rows_mut::<3>(3).copy_from(&w);
        }
        j = model.joints[j].parent;
    }
    Ok(())
}

/// Placement of a point of a frame as its own frame (joint_from_point).
#[inline]
fn joint_from_point(model: &Model, frame: FrameId, point: &Vector3<f64>) -> (usize, Se3) {
    let f = &model.frames[frame.0];
    let x = f
        .placement
        .compose(&Se3::new(nalgebra::Matrix3::identity(), *point));
    (f.joint, x)
}

/// World-aligned velocity `[ṗ; ω]` of a point of a frame, from the velocities
/// of the last [`forward_kinematics_acceleration`](super::forward_kinematics_acceleration).
pub fn point_velocity(
    model: &Model,
    data: &Data,
    frame: FrameId,
    point: &Vector3<f64>,
) -> Result<Vector6<f64>, DynamicsError> {
    data.check(model)?;
    if frame.0 >= model.frames.len() {
        return Err(DynamicsError::Frame(frame.0));
    }
    let (j, x) = joint_from_point(model, frame, point);
    let world = data.world_from_joint[j].compose(&x);
    let v = x.act_inv_motion(&data.v[j]);
    let lin = world.rotation * v.linear;
    let ang = world.rotation * v.angular;
    Ok(Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
}

/// Classical acceleration `[p̈; ω̇]` (world-aligned) of a point of a frame from
/// the last [`forward_kinematics_acceleration`](super::forward_kinematics_acceleration);
/// with `q̈ = 0` this is `J̇ q̇`.
pub fn point_bias_acceleration(
    model: &Model,
    data: &Data,
    frame: FrameId,
    point: &Vector3<f64>,
) -> Result<Vector6<f64>, DynamicsError> {
    data.check(model)?;
    if frame.0 >= model.frames.len() {
        return Err(DynamicsError::Frame(frame.0));
    }
    let (j, x) = joint_from_point(model, frame, point);
    let world = data.world_from_joint[j].compose(&x);
    let v = x.act_inv_motion(&data.v[j]);
    let a = x.act_inv_motion(&data.a[j]);
    let lin = world.rotation * (a.linear + v.angular.cross(&v.linear));
    let ang = world.rotation * a.angular;
    Ok(Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
}

/// `J̇ q̇` of a frame origin at `(q, q̇)`: runs the second-order kinematics
/// with `q̈ = 0` and no gravity, then [`point_bias_acceleration`].
pub fn frame_bias_acceleration(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    frame: FrameId,
) -> Result<Vector6<f64>, DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    check_len("v", v.len(), model.nv())?;
    super::kinematics::first_and_second_order(
        model,
        data,
        q,
        Some(v),
        None,
        crate::spatial::Motion::zero(),
    );
    point_bias_acceleration(model, data, frame, &Vector3::zeros())
}
