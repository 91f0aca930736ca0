//! Elastic joints: a spring and a damper between each motor and its link.
//!
//! # Model
//!
//! Spong's reduced flexible-joint model (Spong, *J. Dyn. Sys. Meas.
//! Control* 109, 1987): for an elastic joint `i` with the motor's angle `θ`
//! reflected through the gear to the link side (rad, or m for a prismatic
//! joint),
//!
//! ```text
//! M(q) q̈ + h(q, q̇) = τ_s + τ_contact − friction(q̇),   τ_s = K (θ − q_i) + D (θ̇ − q̇_i)
//! B θ̈             = τ_m − τ_s
//! ```
//!
//! with `τ_m` the actuator's torque (the command, the actuators' delayed
//! and filtered output, or a position-controlled arm's servo torque) and
//! `B` the motor's inertia seen at the link (rotor inertia × ratio²). As
//! in Spong's model, the rotor's kinetic energy is its own spin alone: its
//! coupling to the links' rotation is left out. A joint not listed is
//! rigid: its torque acts on the link directly.
//!
//! * **What the controller sees**: the link side, `q` and `q̇`, as a real
//!   arm's output encoders give. Its model knows nothing of the springs or
//!   the motors.
//! * **Inertia counted once**: with elasticity the rotor's inertia is
//!   [`ElasticJoint::motor_inertia`], on the motor side, and
//!   [`PlantSettings::armature`](super::PlantSettings::armature) (the
//!   rotor of a rigid joint, on the link) is refused.
//! * **Friction** (the URDF's and the plant's `coulomb` and `viscous`)
//!   stays on the link joint.
//! * **State**: `(θ, θ̇)` per elastic joint, in the order of
//!   [`PlantSettings::elasticity`](super::PlantSettings::elasticity),
//!   after the controller's in the simulator's state `x = (q, q̇, z, θ, θ̇)`,
//!   so that the integrators, the tick state and the sampled analysis
//!   carry them as they carry `q`.
//! * **Start**: at rest in the springs' static equilibrium under gravity at
//!   the initial `q`, `θ = q + g(q)/K`, `θ̇ = q̇`: the state of a real arm
//!   standing still.
//! * **The drive's torque loop** (optional, off by default): a joint whose
//!   drive measures its spring's torque `τ_J = K (θ − q)` (a joint-torque
//!   sensor, or motor and output encoders and the known `K`) can close a
//!   loop on it inside the drive, as the DLR/KUKA and Franka arms do
//!   (Albu-Schäffer, Ott and Hirzinger, *IJRR* 26(1), 2007, §3):
//!
//!   ```text
//!   τ_m = τ_a + k_τ (τ_a − τ_J) − d_τ τ̇_J,   τ̇_J = K (θ̇ − q̇)
//!   ```
//!
//!   with `τ_a` the actuator's torque as above. At rest `τ_J = τ_a`, so the
//!   link gets the torque it was commanded, as without the loop; in motion
//!   the gain `k_τ` scales the motor's inertia seen by the link down by
//!   `1 + k_τ` and `d_τ` damps the spring. The loop runs in the drive,
//!   continuously here (a drive's current loop runs at 10–40 kHz); the
//!   controller still knows nothing of it.
//! * **Step**: the springs are explicit (semi-implicit Euler: `θ̇` then
//!   `θ`; RK4: in every stage). An explicit spring–damper is stable while
//!   `ω² h² + 2 c h < 4`; [`Simulator::start`](super::Simulator::start)
//!   refuses a step for which upper bounds of the joints' stiffest mode
//!   `ω` and its damping rate `c` give more than [`ELASTIC_STEP_BOUND`],
//!   naming both, the measure and the step that passes.

use nalgebra::{DMatrix, DVector};

/// The largest `ω² dt² + 2 c dt` accepted for the joints' springs, with
/// `ω` and `c` upper bounds of their stiffest mode and its damping rate:
/// a quarter of the explicit step's limit of 4, so that the springs'
/// modes are resolved, not merely stable.
pub const ELASTIC_STEP_BOUND: f64 = 1.0;

/// One elastic joint ([module docs](self)). Units SI, link side.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ElasticJoint {
    /// The joint, by velocity index.
    pub joint: usize,
    /// The spring's stiffness `K`, N·m/rad (N/m), > 0.
    pub stiffness: f64,
    /// The damper across it `D`, N·m·s/rad (N·s/m), ≥ 0.
    pub damping: f64,
    /// The motor's inertia at the link `B` (rotor × ratio²), kg·m² (kg), > 0.
    pub motor_inertia: f64,
    /// The drive's joint-torque loop gain `k_τ` ([module docs](self)),
    /// dimensionless, ≥ 0; 0 for a drive that applies the actuator's
    /// torque to the motor as it is.
    pub torque_gain: f64,
    /// The drive's joint-torque damping `d_τ`, s, ≥ 0 (0 for none).
    pub torque_damping: f64,
}

impl ElasticJoint {
    /// A joint with no torque loop in its drive.
    pub fn new(joint: usize, stiffness: f64, damping: f64, motor_inertia: f64) -> Self {
        Self {
            joint,
            stiffness,
            damping,
            motor_inertia,
            torque_gain: 0.0,
            torque_damping: 0.0,
        }
    }

    /// The stiffness the motor sees, `(1 + k_τ) K`.
    pub(crate) fn motor_stiffness(&self) -> f64 {
        (1.0 + self.torque_gain) * self.stiffness
    }

    /// The damping the motor sees, `D + d_τ K`.
    pub(crate) fn motor_damping(&self) -> f64 {
        self.damping + self.torque_damping * self.stiffness
    }
}

/// The motors of the elastic joints: their spring torques and
/// accelerations at one state. Preallocated; evaluations allocate nothing.
#[derive(Clone, Debug, Default)]
pub(crate) struct Motors {
    pub joints: Vec<ElasticJoint>,
    /// The torque on each link (velocity order): the actuator's for a
    /// rigid joint, the spring's for an elastic one.
    pub drive: DVector<f64>,
    /// `θ̈` per elastic joint.
    pub accel: Vec<f64>,
}

impl Motors {
    pub fn new(joints: &[ElasticJoint], nv: usize) -> Self {
        Self {
            joints: joints.to_vec(),
            drive: DVector::zeros(nv),
            accel: vec![0.0; joints.len()],
        }
    }

    /// The number of elastic joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// The links' drive torques and the motors' accelerations at link
    /// state `(q, v)`, motor state `motor = (θ, θ̇)` and actuator torque
    /// `actuator` (velocity order).
    pub fn evaluate(&mut self, q: &[f64], v: &[f64], motor: &[f64], actuator: &DVector<f64>) {
        self.drive.copy_from(actuator);
        let n = self.joints.len();
        let (theta, omega) = motor.split_at(n);
        for (k, j) in self.joints.iter().enumerate() {
            let i = j.joint;
            let deflection = theta[k] - q[i];
            let rate = omega[k] - v[i];
            let spring = j.stiffness * deflection + j.damping * rate;
            // The drive's loop on τ_J = K (θ − q); with k_τ = d_τ = 0 the
            // motor gets τ_a.
            let motor = actuator[i] + j.torque_gain * (actuator[i] - j.stiffness * deflection)
                - j.torque_damping * j.stiffness * rate;
            self.accel[k] = (motor - spring) / j.motor_inertia;
            self.drive[i] = spring;
        }
    }

    /// The static start: `θ = q + g/K`, `θ̇ = v` (`g` the gravity torques).
    pub fn rest(&self, q: &[f64], v: &[f64], g: &DVector<f64>, motor: &mut [f64]) {
        let n = self.joints.len();
        let (theta, omega) = motor.split_at_mut(n);
        for (k, j) in self.joints.iter().enumerate() {
            theta[k] = q[j.joint] + g[j.joint] / j.stiffness;
            omega[k] = v[j.joint];
        }
    }
}

/// Upper bounds `(ω, c)` of the joints' stiffest mode and its damping
/// rate at mass matrix `mass` (the link side): the coupled stiffness
/// `[[K, −K], [−K, K]]` is at most `2 diag(K, K)`, so `ω² ≤ 2
/// max(λ_max(M⁻¹K), max K/B')`, and likewise `c` with `D`. The drive's
/// loop leaves the undamped motion that of a motor of inertia `B' = B /
/// (1 + k_τ)` on the same spring (divide its equation by `1 + k_τ`), and
/// adds `d_τ K` to the damping the motor sees. Allocates (once per run, at
/// the start).
pub(crate) fn step_bound(joints: &[ElasticJoint], mass: &DMatrix<f64>) -> (f64, f64) {
    let top = |pick: fn(&ElasticJoint) -> f64, pick_motor: fn(&ElasticJoint) -> f64| {
        let n = mass.nrows();
        let mut s = DMatrix::zeros(n, n);
        for j in joints {
            s[(j.joint, j.joint)] = pick(j).sqrt();
        }
        // λ_max(M⁻¹ S²) = λ_max(S M⁻¹ S), symmetric.
        let link = mass
            .clone()
            .try_inverse()
            .map(|mi| {
                let a = &s * mi * &s;
                nalgebra::SymmetricEigen::new(a).eigenvalues.max()
            })
            .unwrap_or(f64::INFINITY);
        let motor = joints
            .iter()
            .map(|j| pick_motor(j) / j.motor_inertia)
            .fold(0.0, f64::max);
        2.0 * link.max(motor)
    };
    (
        top(|j| j.stiffness, ElasticJoint::motor_stiffness).sqrt(),
        top(|j| j.damping, ElasticJoint::motor_damping),
    )
}
