//! The force-sensing stage: the force the DRC's laws see, from one of
//! three sources:
//! * the exact contacts the caller measured (a simulator's);
//! * a wrist force/torque sensor, whose processing chain
//!   ([`crate::sensor_processing`]) runs inside the controller's tick
//!   ([`ForceSensing`]);
//! * an estimate from the measured joint torques, by the momentum observer
//!   ([`crate::force_estimate`]; [`ForceEstimation`]), for an arm without
//!   a wrist sensor.

use nalgebra::Vector3;

use super::safety::{HoldReason, Watchdog};
use crate::control::{ContactMeasurement, ControlError, ControlInput, InnerLoop};
use crate::dynamics;
use crate::force_estimate::{MomentumObserver, ObserverError, ObserverFriction};
use crate::model::{FrameId, Model};
use crate::sensor_processing::{ForceChain, SensorError, ToolLoad};
use crate::Data;

/// How the DRC turns a wrist sensor's wrench into a contact's normal force
/// ([`DrcBuilder::force_sensor`](super::DrcBuilder::force_sensor)).
///
/// Defaults ([`ForceSensing::new`]), and why:
/// * no tool compensation (`tool.mass = 0`): the cell states its tool;
/// * no tare (`tare_samples = 0`): a sensor zeroed by its own driver (UR's
///   `zeroFtSensor`) needs none; a cell with a raw sensor sets it;
/// * the low-pass at [`RECOMMENDED_SENSOR_LOWPASS_HZ`]: a raw wrist signal
///   is noisy, and an unfiltered force against a stiff contact makes the
///   loop chatter (docs/validation.md); `None` turns it off;
/// * the normal: the directional delay's normal when the DRC has one, else
///   `None` (the force's own magnitude, for a frictionless press).
#[derive(Clone, Debug, PartialEq)]
pub struct ForceSensing {
    /// The contact whose normal force the sensor gives (by name).
    pub contact: String,
    /// The sensor's frame on the robot (its reading's frame).
    pub frame: FrameId,
    /// The tool beyond the sensor, in the sensor's frame (mass 0: none).
    pub tool: ToolLoad,
    /// Readings averaged for the tare at the start pose, out of contact.
    pub tare_samples: usize,
    /// Second-order Butterworth cut-off, Hz, at the control rate (`None`: off).
    pub lowpass_hz: Option<f64>,
    /// The contact normal, world, out of the surface (`None`: the
    /// directional normal, or the force's magnitude).
    pub normal: Option<Vector3<f64>>,
}

/// Cut-off of [`ForceSensing`]'s default Butterworth low-pass, Hz: the
/// first-order force filter's measured cut-off against MuJoCo's stiff
/// table ([`super::RECOMMENDED_FORCE_FILTER_HZ`]), which a second-order
/// filter at the same cut-off meets with less lag below it.
pub const RECOMMENDED_SENSOR_LOWPASS_HZ: f64 = 50.0;

impl ForceSensing {
    /// A sensor at `frame` giving contact `contact`'s force, with the defaults.
    pub fn new(contact: &str, frame: FrameId) -> Self {
        Self {
            contact: contact.to_string(),
            frame,
            tool: ToolLoad {
                mass: 0.0,
                com: Vector3::zeros(),
            },
            tare_samples: 0,
            lowpass_hz: Some(RECOMMENDED_SENSOR_LOWPASS_HZ),
            normal: None,
        }
    }
}

/// How the DRC estimates a contact's normal force from the measured joint
/// torques, without a wrist sensor
/// ([`DrcBuilder::force_estimate`](super::DrcBuilder::force_estimate)):
/// the momentum observer's residual, mapped to a force at the contact
/// point, tared, and projected on the normal.
///
/// It works for a DRC with one law: several simultaneous contacts cannot
/// be told apart from joint torques alone, and the builder refuses more.
///
/// Defaults ([`ForceEstimation::new`]), and why:
/// * the gain `K` at [`RECOMMENDED_OBSERVER_GAIN`];
/// * no friction to subtract: right for link-side torque sensors (the
///   Panda's, the iiwa's), which see none of the gear's; torques from motor
///   currents need the gear's friction here;
/// * a tare of [`RECOMMENDED_ESTIMATE_TARE`] readings at the start pose,
///   after the observer has settled (`5/K`) and while the arm is still
///   (every joint slower than [`RECOMMENDED_TARE_SPEED`]): a payload or a
///   link mass the model does not know reads as a force (0.3 kg is 2.9 N)
///   until it is taken off, and while the arm still sags under it the
///   reading holds that mass's `ΔM q̈` too (3 kg unknown, tared as it
///   sagged, read 1.7 N in free air);
/// * the point at the frame's origin, and the normal as for the wrist
///   sensor: the directional delay's normal, or the force's magnitude.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceEstimation {
    /// The contact whose normal force it estimates (by name).
    pub contact: String,
    /// The frame the contact is on (the tool's).
    pub frame: FrameId,
    /// The contact point in that frame, m.
    pub point: Vector3<f64>,
    /// The observer's gain `K`, 1/s (its first-order bandwidth, rad/s).
    pub gain: f64,
    /// The friction between where the torques are measured and the link.
    pub friction: ObserverFriction,
    /// Readings averaged for the tare at the start pose, out of contact
    /// (0: none).
    pub tare_samples: usize,
    /// The tare counts only readings at which every joint is slower than
    /// this, rad/s or m/s; a faster one starts the tare's readings again.
    pub tare_speed: f64,
    /// The damping `λ` of the Jacobian's pseudo-inverse: it biases the
    /// force by `λ²/(σ² + λ²)` along a direction of singular value `σ`
    /// (m), so it stays far below an arm's `σ` (1e-5: 1e-8 at σ = 0.1 m).
    pub damping: f64,
    /// The contact normal, world, out of the surface (`None`: the
    /// directional normal, or the force's magnitude).
    pub normal: Option<Vector3<f64>>,
}

/// [`ForceEstimation`]'s default gain `K`, 1/s: a 16 Hz first-order lag,
/// 10 ms, well inside a polishing cell's force loop (the approach's
/// regulated loop is near 1.4 Hz) and a tenth of the 1 kHz sample rate
/// (`K dt = 0.1`, far from the discrete bound 2), while white torque noise
/// is averaged over 1/K.
pub const RECOMMENDED_OBSERVER_GAIN: f64 = 100.0;

/// [`ForceEstimation`]'s default tare: readings averaged at the start pose.
pub const RECOMMENDED_ESTIMATE_TARE: usize = 100;

/// [`ForceEstimation`]'s default joint speed below which the tare takes
/// its readings, rad/s: 1 mm/s at half a metre's lever. Choose it above
/// the arm's velocity noise, or the tare waits.
pub const RECOMMENDED_TARE_SPEED: f64 = 2e-3;

impl ForceEstimation {
    /// An estimate of contact `contact`'s force at the origin of `frame`,
    /// with the defaults.
    pub fn new(contact: &str, frame: FrameId) -> Self {
        Self {
            contact: contact.to_string(),
            frame,
            point: Vector3::zeros(),
            gain: RECOMMENDED_OBSERVER_GAIN,
            friction: ObserverFriction::default(),
            tare_samples: RECOMMENDED_ESTIMATE_TARE,
            tare_speed: RECOMMENDED_TARE_SPEED,
            damping: 1e-5,
            normal: None,
        }
    }
}

/// A source's normal: its own, else the directional delay's, as a unit
/// vector (`None`: the force's own direction).
fn unit_normal(own: Option<Vector3<f64>>, mode: Option<Vector3<f64>>) -> Option<Vector3<f64>> {
    own.or(mode).and_then(|n| n.try_normalize(1e-12))
}

/// What the sensor gave this tick.
pub(super) enum Sensed {
    /// The tare is still taking its readings: the path waits.
    Taring,
    /// The contact's measurement.
    Force(ContactMeasurement),
    /// The watchdog's reason to hold.
    Hold(HoldReason),
}

/// The running sensor: the configuration, the chain and its fresh copy.
#[derive(Clone, Debug)]
pub(super) struct Sensing {
    pub(super) config: ForceSensing,
    pub(super) contact: usize,
    normal: Option<Vector3<f64>>,
    chain: ForceChain,
    fresh: ForceChain,
}

impl Sensing {
    pub(super) fn new(
        model: &Model,
        config: ForceSensing,
        contact: usize,
        normal: Option<Vector3<f64>>,
        rate_hz: f64,
    ) -> Result<Self, SensorError> {
        let chain = ForceChain::new(
            config.tool,
            model.gravity(),
            config.tare_samples,
            config.lowpass_hz.map(|fc| (fc, rate_hz)),
        )?;
        let normal = unit_normal(config.normal, normal);
        Ok(Self {
            contact,
            normal,
            fresh: chain.clone(),
            chain,
            config,
        })
    }

    /// Back to the chain as built (no tare, filters at rest).
    pub(super) fn reset(&mut self) {
        self.chain.clone_from(&self.fresh);
    }

    /// The chain's filter states ([`ForceChain::visit_state`]).
    pub(super) fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        self.chain.visit_state(f);
    }

    /// The chain.
    pub(super) fn chain(&self) -> &ForceChain {
        &self.chain
    }

    /// One reading: the watchdog's sensor checks, then the tare or the chain.
    pub(super) fn read(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &ControlInput,
        watchdog: &Watchdog,
    ) -> Result<Sensed, ControlError> {
        let settings = watchdog.settings;
        let Some(sample) = input.wrench else {
            return Ok(Sensed::Hold(HoldReason::StaleForce { age: f64::INFINITY }));
        };
        let w = sample.wrench;
        for (index, value) in w.to_array().into_iter().enumerate() {
            if !value.is_finite() {
                return Err(ControlError::NonFiniteInput {
                    what: "wrench",
                    index,
                    value,
                });
            }
        }
        if let Some(stale) = watchdog.stale(input.t, sample.time) {
            return Ok(Sensed::Hold(stale));
        }
        if let Some(range) = settings.sensor_range {
            if let Some(axis) = (0..3).find(|&i| w.force[i].abs() >= range) {
                return Ok(Sensed::Hold(HoldReason::SensorSaturated {
                    axis,
                    value: w.force[axis],
                }));
            }
        }
        dynamics::forward_kinematics(model, data, input.q)?;
        let pose = dynamics::frame_placement(model, data, self.config.frame)?;
        let r = pose.rotation;
        if !self.chain.tare_done() {
            self.chain.tare(&w, &r).map_err(ControlError::Sensor)?;
            return Ok(Sensed::Taring);
        }
        self.chain.process(&w, &r).map_err(ControlError::Sensor)?;
        let force = self.chain.world_force(&r);
        let normal_force = self.chain.normal_force(&r, self.normal.as_ref()).max(0.0);
        let normal = match self.normal {
            Some(n) => n,
            None => force.try_normalize(1e-12).unwrap_or_else(Vector3::zeros),
        };
        Ok(Sensed::Force(ContactMeasurement {
            contact: self.contact,
            normal_force,
            normal,
            point: pose.translation,
            force,
        }))
    }
}

/// The running estimate: the configuration, the observer and the tare.
#[derive(Clone, Debug)]
pub(super) struct Estimating {
    pub(super) config: ForceEstimation,
    pub(super) contact: usize,
    normal: Option<Vector3<f64>>,
    observer: MomentumObserver,
    /// Readings before the tare's (or after a restart of the observer)
    /// while it settles: `5/K` s.
    settle: usize,
    /// Settling readings still to come.
    settling: usize,
    /// Tare readings taken, and their sum (world force, N).
    tared: usize,
    tare_sum: Vector3<f64>,
}

impl Estimating {
    pub(super) fn new(
        model: &Model,
        config: ForceEstimation,
        contact: usize,
        normal: Option<Vector3<f64>>,
        rate_hz: f64,
    ) -> Result<Self, ObserverError> {
        let dt = 1.0 / rate_hz;
        let observer = MomentumObserver::new(model, config.gain, dt, config.friction.clone())?;
        let settle = (5.0 / (config.gain * dt)).ceil() as usize;
        let normal = unit_normal(config.normal, normal);
        Ok(Self {
            contact,
            normal,
            observer,
            settle,
            settling: settle,
            tared: 0,
            tare_sum: Vector3::zeros(),
            config,
        })
    }

    /// Back to the start: the observer restarted, the tare to take again.
    pub(super) fn reset(&mut self) {
        self.observer.reset();
        self.settling = self.settle;
        self.tared = 0;
        self.tare_sum = Vector3::zeros();
    }

    /// Whether the tare has its readings.
    pub(super) fn tare_done(&self) -> bool {
        self.settling == 0 && self.tared >= self.config.tare_samples
    }

    /// The observer's carried states, for the sampled analysis.
    pub(super) fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        self.observer.visit_state(f);
    }

    /// The observer.
    pub(super) fn observer(&self) -> &MomentumObserver {
        &self.observer
    }

    /// One reading: the watchdog's checks of the torques (missing, stale
    /// or not finite: the observer restarts and settles again once they
    /// are back), the observer's sample, then the settling, the tare or
    /// the force.
    fn read(
        &mut self,
        (model, data, inner): (&Model, &mut Data, &mut dyn InnerLoop),
        input: &ControlInput,
        watchdog: &Watchdog,
    ) -> Result<Sensed, ControlError> {
        let Some(sample) = input.joint_torque else {
            self.restart();
            return Ok(Sensed::Hold(HoldReason::StaleForce { age: f64::INFINITY }));
        };
        if let Some((joint, &value)) = sample.tau.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            self.restart();
            return Ok(Sensed::Hold(HoldReason::BadTorque { joint, value }));
        }
        if let Some(stale) = watchdog.stale(input.t, sample.time) {
            self.restart();
            return Ok(Sensed::Hold(stale));
        }
        // The inner loop's M and h at the measured state when it computes
        // them (its `prepare`, which its command then uses): the observer
        // needs no dynamics of its own.
        let prepared = inner.prepare(model, data, input.q, input.v)?;
        let c = &self.config;
        // The loop's own Jacobian when it is the estimate's point's: the
        // frame's origin (`+0` bits, the zeros `frame_jacobian` passes).
        let at_origin = c.point.iter().all(|x| x.to_bits() == 0);
        let loop_jacobian = inner
            .prepared_jacobian()
            .filter(|(frame, _)| prepared && at_origin && *frame == c.frame);
        let shared = loop_jacobian.is_some();
        let force = if prepared {
            let (m, h) = (data.mass_matrix(), data.nle());
            self.observer
                .update_from_dynamics(m, h, input.v, sample.tau)
                .map_err(ControlError::Estimate)?;
            match loop_jacobian {
                Some((_, jacobian)) => self
                    .observer
                    .contact_force_from_jacobian(jacobian, c.damping),
                None => self
                    .observer
                    .contact_force_in(model, data, c.frame, &c.point, c.damping),
            }
        } else {
            self.observer
                .update(model, input.q, input.v, sample.tau)
                .map_err(ControlError::Estimate)?;
            self.observer
                .contact_force(model, input.q, c.frame, &c.point, c.damping)
        }
        .map_err(ControlError::Estimate)?;
        if self.settling > 0 {
            self.settling -= 1;
            return Ok(Sensed::Taring);
        }
        if self.tared < c.tare_samples {
            if input.v.iter().any(|v| v.abs() >= c.tare_speed) {
                // Still moving (settling under a load the model does not
                // know): the readings so far are not the load's alone.
                self.tared = 0;
                self.tare_sum = Vector3::zeros();
                return Ok(Sensed::Taring);
            }
            self.tare_sum += force;
            self.tared += 1;
            return Ok(Sensed::Taring);
        }
        let tare = if c.tare_samples > 0 {
            self.tare_sum / c.tare_samples as f64
        } else {
            Vector3::zeros()
        };
        let force = force - tare;
        let (normal_force, normal) = match self.normal {
            Some(n) => (force.dot(&n).max(0.0), n),
            None => (
                force.norm(),
                force.try_normalize(1e-12).unwrap_or_else(Vector3::zeros),
            ),
        };
        let pose = if shared {
            // The loop's frame is the estimate's: its placement at `q`.
            inner.tool_placement()
        } else if prepared {
            dynamics::frame_placement(model, data, c.frame)?
        } else {
            self.observer
                .frame_placement(model, c.frame)
                .map_err(ControlError::Estimate)?
        };
        Ok(Sensed::Force(ContactMeasurement {
            contact: self.contact,
            normal_force,
            normal,
            point: pose.transform_point(&c.point),
            force,
        }))
    }

    /// A gap in the torques: the observer starts again from the next
    /// reading and settles before its force is used (the tare is kept).
    fn restart(&mut self) {
        self.observer.reset();
        self.settling = self.settle;
    }
}

/// The DRC's force signal when it is not the exact contacts. The
/// controller holds it boxed, so its variants' sizes do not matter.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub(super) enum Source {
    /// A wrist force/torque sensor.
    Wrist(Sensing),
    /// The joint-torque estimate.
    Estimate(Estimating),
}

impl Source {
    /// Back to the source as built (its tare to take again).
    pub(super) fn reset(&mut self) {
        match self {
            Source::Wrist(s) => s.reset(),
            Source::Estimate(e) => e.reset(),
        }
    }

    /// The states a tick carries to the next.
    pub(super) fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        match self {
            Source::Wrist(s) => s.visit_state(f),
            Source::Estimate(e) => e.visit_state(f),
        }
    }

    /// Whether the tare has its readings.
    pub(super) fn tare_done(&self) -> bool {
        match self {
            Source::Wrist(s) => s.chain().tare_done(),
            Source::Estimate(e) => e.tare_done(),
        }
    }

    /// The wrist sensor, when it is the source.
    pub(super) fn wrist(&self) -> Option<&Sensing> {
        match self {
            Source::Wrist(s) => Some(s),
            Source::Estimate(_) => None,
        }
    }

    /// The estimate, when it is the source.
    pub(super) fn estimate(&self) -> Option<&Estimating> {
        match self {
            Source::Wrist(_) => None,
            Source::Estimate(e) => Some(e),
        }
    }
}

/// The force-sensing stage's tick: the contacts the laws see (the measured
/// ones, or the source's one, written into `sensed`) and whether the
/// source's tare is still taking readings. A source's reason to hold is
/// raised on `watchdog`.
pub(super) fn read<'a>(
    sensing: Option<&mut Source>,
    (model, data, inner): (&Model, &mut Data, &mut dyn InnerLoop),
    input: &'a ControlInput,
    watchdog: &mut Watchdog,
    sensed: &'a mut [ContactMeasurement; 1],
) -> Result<(&'a [ContactMeasurement], bool), ControlError> {
    let Some(s) = sensing else {
        return Ok((input.contacts, false));
    };
    let sensed_now = match s {
        Source::Wrist(w) => w.read(model, data, input, watchdog)?,
        Source::Estimate(e) => e.read((model, data, inner), input, watchdog)?,
    };
    Ok(match sensed_now {
        Sensed::Taring => (&[], true),
        Sensed::Force(m) => {
            sensed[0] = m;
            (&sensed[..], false)
        }
        Sensed::Hold(reason) => {
            watchdog.raise(input.t, reason);
            (&[], false)
        }
    })
}
