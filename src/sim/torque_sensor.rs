//! Measured joint torques (`[plant.torque_sensor]`): what an arm without a
//! wrist sensor gives a force estimate
//! ([`crate::force_estimate::MomentumObserver`]).
//!
//! **Where it measures** ([`TorqueSensing`]):
//! * `link`: a torque sensor after the gear, on the link side (the Panda's
//!   and the iiwa's): `τ_link = τ_m − τ_f − I_a q̈`, the motor's torque
//!   `τ_m` less the plant's joint friction `τ_f` (the URDF's `<dynamics>`,
//!   `plant.viscous`, `plant.coulomb`) and the rotor's inertial torque
//!   (`plant.armature`): the torque the link side's equation of motion
//!   `M q̈ + h = τ_link + τ_ext` sees. The friction and the armature sit on
//!   the motor side of the sensor.
//! * `motor_current`: the motor's current times its torque constant,
//!   before the gear: `τ_m` itself, so the gear's friction is in the
//!   reading and the observer must subtract it.
//!
//! Each control tick, before the new command: the torque delivered over
//! the last simulation step (`τ_m`, after the actuators' latency, lag and
//! noise), the friction at the tick's velocity (the dry part and `q̈` from
//! the last step), then the bias, a first-order low-pass of the sensor's
//! bandwidth at the control rate, and white noise (seeded) on each reading.
//! Joint order is the model's velocity order.

use nalgebra::DVector;

/// Where the torque is measured ([module docs](self)).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TorqueSensing {
    /// After the gear: the gear's friction is not seen.
    #[default]
    Link,
    /// The motor current times the torque constant, before the gear: the
    /// gear's friction is seen.
    MotorCurrent,
}

/// `[plant.torque_sensor]`: the joint-torque measurement. `Default` (the
/// one source of the defaults): link-side sensors, no noise, no bias, no
/// bandwidth limit, seed 0 — a perfect link-side sensor. The scenario file
/// reads this type itself; a field left out takes its `Default`.
#[derive(
    Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct TorqueSensorSettings {
    /// Where it measures.
    pub kind: TorqueSensing,
    /// σ of the white noise on each joint's reading, N·m (N).
    pub noise: f64,
    /// A constant offset per joint, N·m (N) (empty: none).
    pub bias: Vec<f64>,
    /// First-order bandwidth, Hz (`None`: instantaneous).
    pub bandwidth: Option<f64>,
    /// Seed of the noise.
    pub seed: u64,
}

impl TorqueSensorSettings {
    /// Checks every field against `nv` joints: the field at fault and why.
    pub(crate) fn check(&self, nv: usize) -> Result<(), (&'static str, String)> {
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return Err((
                "torque_sensor.noise",
                format!("{} N·m must be finite and ≥ 0", self.noise),
            ));
        }
        if !self.bias.is_empty() && self.bias.len() != nv {
            return Err((
                "torque_sensor.bias",
                format!("{} values for {nv} joints", self.bias.len()),
            ));
        }
        if let Some(b) = self.bias.iter().find(|b| !b.is_finite()) {
            return Err(("torque_sensor.bias", format!("{b} must be finite")));
        }
        if let Some(f) = self.bandwidth {
            if !(f.is_finite() && f > 0.0) {
                return Err((
                    "torque_sensor.bandwidth",
                    format!("{f} Hz must be finite and > 0"),
                ));
            }
        }
        Ok(())
    }
}

/// The running sensor: its low-pass state, the torque delivered over the
/// last step and the last step's dry-friction and rotor torques.
/// Preallocated; a reading allocates nothing.
#[derive(Clone, Debug)]
pub(crate) struct TorqueSensor {
    pub(crate) settings: TorqueSensorSettings,
    /// `τ_m` over the last simulation step.
    pub(crate) delivered: DVector<f64>,
    /// The dry friction's and the rotor's torque over the last step
    /// (link-side sensing only).
    pub(crate) motor_side: DVector<f64>,
    /// The velocity a step started from (for `q̈`).
    pub(crate) v_start: DVector<f64>,
    /// The low-pass output.
    filtered: DVector<f64>,
    primed: bool,
    /// `1 − e^{−2π f T}` at the control period `T` (1: no lag).
    lag: f64,
    period: f64,
    rng: rand_xoshiro::Xoshiro256PlusPlus,
    /// The last reading and its time.
    pub(crate) reading: DVector<f64>,
    pub(crate) time: f64,
}

impl TorqueSensor {
    pub(crate) fn new(settings: TorqueSensorSettings, nv: usize, period: f64) -> Self {
        use rand::SeedableRng;
        let lag = settings.bandwidth.map_or(1.0, |f| {
            1.0 - (-2.0 * std::f64::consts::PI * f * period).exp()
        });
        Self {
            rng: rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(settings.seed),
            settings,
            delivered: DVector::zeros(nv),
            motor_side: DVector::zeros(nv),
            v_start: DVector::zeros(nv),
            filtered: DVector::zeros(nv),
            primed: false,
            lag,
            period,
            reading: DVector::zeros(nv),
            time: f64::NAN,
        }
    }

    /// The start of a run: the filter primed by the first reading, the
    /// noise from its seed again.
    pub(crate) fn reset(&mut self) {
        *self = Self::new(self.settings.clone(), self.delivered.len(), self.period);
    }

    /// The last reading, once there is one.
    pub(crate) fn sample(&self) -> Option<crate::control::TorqueSample<'_>> {
        self.time.is_finite().then(|| crate::control::TorqueSample {
            tau: self.reading.as_slice(),
            time: self.time,
        })
    }

    /// Whether the reading subtracts the plant's friction (link side).
    pub(crate) fn link_side(&self) -> bool {
        self.settings.kind == TorqueSensing::Link
    }

    /// A reading at time `t`: `friction` is the plant's smooth joint
    /// friction at the tick's velocity (link side only).
    pub(crate) fn read(&mut self, t: f64, friction: impl Fn(usize) -> f64) {
        use rand_distr::Distribution;
        let link = self.link_side();
        for j in 0..self.reading.len() {
            let mut x = self.delivered[j];
            if link {
                x -= friction(j) + self.motor_side[j];
            }
            x += self.settings.bias.get(j).copied().unwrap_or(0.0);
            if !self.primed {
                self.filtered[j] = x;
            }
            self.filtered[j] += self.lag * (x - self.filtered[j]);
            let z: f64 = if self.settings.noise > 0.0 {
                rand_distr::StandardNormal.sample(&mut self.rng)
            } else {
                0.0
            };
            self.reading[j] = self.filtered[j] + self.settings.noise * z;
        }
        self.primed = true;
        self.time = t;
    }

    /// The states a tick carries to the next: the delivered torque and the
    /// motor side's, and the low-pass output when it lags
    /// ([`Simulator::visit_tick_state`](super::Simulator::visit_tick_state)).
    pub(crate) fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in self.delivered.iter_mut().chain(self.motor_side.iter_mut()) {
            f(x);
        }
        if self.lag < 1.0 {
            for x in self.filtered.iter_mut() {
                f(x);
            }
        }
    }
}
