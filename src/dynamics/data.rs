//! [`Data`]: the preallocated workspace of one model, with one buffer per
//! result.

use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

use crate::model::Model;
use crate::spatial::{CompactInertia, Force, Motion, Se3};

/// The preallocated workspace of one [`Model`]: every buffer the algorithms
/// of [`dynamics`](super) need, sized once in [`Data::new`].
///
/// Per-joint arrays are indexed by joint (0 = universe); joint-space vectors
/// and the mass matrix are in velocity order.
///
/// Glossary of the per-joint buffers (Pinocchio's names in brackets):
/// `parent_from_joint` (`liMi`), `world_from_joint` (`oMi`), body twist `v`,
/// spatial acceleration `a` (with gravity folded in for RNEA/ABA: `a_gf`),
/// body wrench `f`, composite inertia (`Ycrb`), articulated inertia (`Yaba`).
///
/// One buffer per result, as in Pinocchio: [`rnea`](super::rnea) writes
/// [`tau`](Self::tau), [`gravity_torques`](super::gravity_torques) writes
/// [`g`](Self::g), [`nonlinear_effects`](super::nonlinear_effects) writes
/// [`nle`](Self::nle), [`crba`](super::crba) writes `M`
/// ([`mass_matrix`](Self::mass_matrix)) and [`aba`](super::aba) writes
/// [`ddq`](Self::ddq); no result depends on which of the others ran last.
///
/// A `Data` is sized for one model's joint tree. Every algorithm checks it
/// against the model it is given and answers
/// [`DynamicsError::DataMismatch`](super::DynamicsError::DataMismatch)
/// rather than indexing out of range; a `Data` of another model with the
/// same tree shape is a valid workspace for it (it holds no model values).
///
/// ```
/// use delayref::{dynamics, model::Model};
/// let model = Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/planar_2link.urdf")).unwrap();
/// let mut data = dynamics::Data::new(&model);
/// let tau = dynamics::rnea(&model, &mut data, &[0.3, -0.2], &[0.0; 2], &[0.0; 2]).unwrap();
/// assert_eq!(tau.len(), 2);
/// ```
#[derive(Clone, Debug)]
pub struct Data {
    pub(crate) parent_from_joint: Vec<Se3>,
    pub(crate) world_from_joint: Vec<Se3>,
    pub(crate) v: Vec<Motion>,
    pub(crate) a: Vec<Motion>,
    pub(crate) f: Vec<Force>,
    pub(crate) composite: Vec<CompactInertia>,
    /// CRBA: `Y_i S_i` per joint, the wrench that accelerates composite body `i` along its axis.
    pub(crate) axis_force: Vec<[f64; 6]>,
    /// Joint coordinates with their sines and cosines.
    pub(crate) joint_values: Vec<super::joint::JointValue>,
    /// The last sine and cosine of each joint's coordinate, reused at the
    /// same coordinate by the next placement pass.
    pub(crate) sin_cos: Vec<super::joint::SinCos>,
    pub(crate) articulated: Vec<Matrix6<f64>>,
    pub(crate) bias_force: Vec<Vector6<f64>>,
    /// ABA: velocity-product accelerations `c_i`; CRBA: world-frame joint axes `S_i`.
    pub(crate) bias_accel: Vec<Motion>,
    pub(crate) u_force: Vec<Vector6<f64>>,
    pub(crate) d_inv: Vec<f64>,
    pub(crate) u: Vec<f64>,
    pub(crate) tau: DVector<f64>,
    pub(crate) g: DVector<f64>,
    pub(crate) nle: DVector<f64>,
    pub(crate) ddq: DVector<f64>,
    pub(crate) mass_matrix: DMatrix<f64>,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.joints.len();
        let nv = model.nv();
        Self {
            parent_from_joint: vec![Se3::identity(); n],
            world_from_joint: vec![Se3::identity(); n],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            composite: vec![CompactInertia::default(); n],
            axis_force: vec![[0.0; 6]; n],
            joint_values: vec![Default::default(); n],
            sin_cos: vec![Default::default(); n],
            articulated: vec![Matrix6::zeros(); n],
            bias_force: vec![Vector6::zeros(); n],
            bias_accel: vec![Motion::zero(); n],
            u_force: vec![Vector6::zeros(); n],
            d_inv: vec![0.0; n],
            u: vec![0.0; n],
            tau: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
            mass_matrix: DMatrix::zeros(nv, nv),
            g: DVector::zeros(nv),
            nle: DVector::zeros(nv),
        }
    }

    /// `world_from_joint` of every joint after the last kinematics pass.
    pub fn joint_placements(&self) -> &[Se3] {
        &self.world_from_joint
    }

    /// Body twists in their joint frames after the last pass that computed velocities.
    pub fn body_velocities(&self) -> &[Motion] {
        &self.v
    }

    /// The last result of [`rnea`](super::rnea) (Pinocchio's `tau`).
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }

    /// The last result of [`gravity_torques`](super::gravity_torques) (Pinocchio's `g`).
    pub fn g(&self) -> &DVector<f64> {
        &self.g
    }

    /// The last result of [`nonlinear_effects`](super::nonlinear_effects) (Pinocchio's `nle`).
    pub fn nle(&self) -> &DVector<f64> {
        &self.nle
    }

    /// Checks that this workspace was sized for `model`'s joint tree.
    #[inline(always)]
    pub(crate) fn check(&self, model: &Model) -> Result<(), super::DynamicsError> {
        if self.world_from_joint.len() == model.joints.len() && self.tau.len() == model.nv() {
            Ok(())
        } else {
            Err(self.mismatch(model))
        }
    }

    #[cold]
    #[inline(never)]
    fn mismatch(&self, model: &Model) -> super::DynamicsError {
        super::DynamicsError::DataMismatch {
            model_joints: model.joints.len(),
            data_joints: self.world_from_joint.len(),
        }
    }

    /// The last result of [`aba`](super::aba).
    pub fn ddq(&self) -> &DVector<f64> {
        &self.ddq
    }

    /// The last result of [`crba`](super::crba).
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass_matrix
    }
}
