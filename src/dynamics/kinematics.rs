//! Forward kinematics: joint and frame placements, and the first- and
//! second-order pass (twists and spatial accelerations).

use super::joint::{motion, parent_from_joint_at, world_from_joint, JointValue};
use super::{check_len, Data, DynamicsError};
use crate::model::{FrameId, Model};
use crate::spatial::{Motion, Se3};

/// Computes `parent_from_joint` and `world_from_joint` for every joint at `q`.
///
/// Frames are placed on demand with [`frame_placement`].
///
/// ```
/// use delayref::{dynamics, model::Model};
/// let model = Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/planar_2link.urdf")).unwrap();
/// let mut data = dynamics::Data::new(&model);
/// dynamics::forward_kinematics(&model, &mut data, &[0.0, 0.0]).unwrap();
/// let tip = model.frame_id("tip").unwrap();
/// let pose = dynamics::frame_placement(&model, &data, tip).unwrap();
/// assert!((pose.translation.x - 1.0).abs() < 1e-12); // two 0.5 m links along x
/// ```
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    for i in 1..model.joints.len() {
        place_joint(model, data, i, q[i - 1]);
    }
    Ok(())
}

/// The placement pass of one joint, shared by the kinematics, RNEA and ABA:
/// writes `parent_from_joint[i]` and `world_from_joint[i]` at the joint
/// coordinate `qi` (the parent is placed first, joints being numbered depth
/// first) and returns `parent_from_joint[i]`.
#[inline(always)]
pub(crate) fn place_joint(model: &Model, data: &mut Data, i: usize, qi: f64) -> Se3 {
    let joint = &model.joints[i];
    let value = JointValue::cached(&joint.kind, qi, &mut data.sin_cos[i]);
    let x = parent_from_joint_at(joint, &value);
    data.parent_from_joint[i] = x;
    data.world_from_joint[i] = if joint.parent == 0 {
        x
    } else {
        data.world_from_joint[joint.parent].compose(&x)
    };
    x
}

/// `world_from_joint` of every joint at `q` (whose length the caller has
/// checked), without the parent-relative placements: CRBA's kinematics.
/// The sines and cosines come first, in a loop of their own, so that their
/// calls overlap; along a chain the parent's placement is taken from
/// registers rather than read back from the store just made (the gain is
/// measured in `docs/performance.md`).
#[inline(always)]
pub(crate) fn world_placements(model: &Model, data: &mut Data, q: &[f64]) {
    let n = model.joints.len();
    let values = &mut data.joint_values[..n];
    let cache = &mut data.sin_cos[1..n];
    for ((value, cache), (joint, &q)) in values[1..]
        .iter_mut()
        .zip(cache)
        .zip(model.joints[1..].iter().zip(q))
    {
        *value = JointValue::cached(&joint.kind, q, cache);
    }
    let mut previous = Se3::identity();
    #[allow(clippy::needless_range_loop)] // i also names the parent test
    for i in 1..n {
        let joint = &model.joints[i];
        let world = if joint.parent == 0 {
            parent_from_joint_at(joint, &values[i])
        } else if joint.parent == i - 1 {
            world_from_joint(&previous, joint, &values[i])
        } else {
            world_from_joint(&data.world_from_joint[joint.parent], joint, &values[i])
        };
        data.world_from_joint[i] = world;
        previous = world;
    }
}

/// `world_from_frame` from the last kinematics pass.
#[inline(always)]
pub fn frame_placement(model: &Model, data: &Data, frame: FrameId) -> Result<Se3, DynamicsError> {
    data.check(model)?;
    let f = model
        .frames
        .get(frame.0)
        .ok_or(DynamicsError::Frame(frame.0))?;
    Ok(placement_of(data, f))
}

/// `world_from_frame` of `f`, a frame of the model `data` was checked against.
#[inline(always)]
pub(crate) fn placement_of(data: &Data, f: &crate::model::Frame) -> Se3 {
    data.world_from_joint[f.joint].compose(&f.placement)
}

/// Placements, body twists `v_i` and spatial accelerations `a_i` (joint
/// frames) at `(q, q̇, q̈)`, **without** gravity. With `q̈ = 0` the
/// accelerations are the bias terms behind `J̇ q̇`.
pub fn forward_kinematics_acceleration(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    check_len("v", v.len(), model.nv())?;
    check_len("a", a.len(), model.nv())?;
    first_and_second_order(model, data, q, Some(v), Some(a), Motion::zero());
    Ok(())
}

/// The shared forward pass of RNEA and the acceleration kinematics: `a_0`
/// is the base acceleration (−gravity for dynamics); `None` for `v` or `a`
/// means zero. Lengths are checked by the callers.
#[inline]
pub(crate) fn first_and_second_order(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: Option<&[f64]>,
    a: Option<&[f64]>,
    a0: Motion,
) {
    data.v[0] = Motion::zero();
    data.a[0] = a0;
    for i in 1..model.joints.len() {
        let joint = &model.joints[i];
        let x = place_joint(model, data, i, q[i - 1]);
        let p = joint.parent;
        let mut ai = x.act_inv_motion(&data.a[p]);
        let vi = match v {
            Some(v) => {
                let vj = motion(&joint.kind, v[i - 1]);
                let vi = x.act_inv_motion(&data.v[p]) + vj;
                ai += vi.cross_motion(&vj);
                vi
            }
            None => Motion::zero(),
        };
        if let Some(a) = a {
            ai += motion(&joint.kind, a[i - 1]);
        }
        data.v[i] = vi;
        data.a[i] = ai;
    }
}
