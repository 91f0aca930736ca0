//! The force-sensing stage: the force the DRC's laws see, from the exact
//! contacts the caller measured or from a wrist force/torque sensor, whose
//! processing chain ([`crate::sensor_processing`]) runs inside the
//! controller's tick. A future joint-torque estimate is a third source.

use nalgebra::Vector3;

use super::safety::{HoldReason, Watchdog};
use crate::control::{ContactMeasurement, ControlError, ControlInput};
use crate::dynamics;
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
        let normal = config
            .normal
            .or(normal)
            .and_then(|n| n.try_normalize(1e-12));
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
        let age = input.t - sample.time;
        if let Some(limit) = settings.stale_after {
            if age > limit || !age.is_finite() {
                return Ok(Sensed::Hold(HoldReason::StaleForce { age }));
            }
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

/// The force-sensing stage's tick: the contacts the laws see (the measured
/// ones, or the sensor's one, written into `sensed`) and whether the
/// sensor's tare is still taking readings. A sensor's reason to hold is
/// raised on `watchdog`.
pub(super) fn read<'a>(
    sensing: Option<&mut Sensing>,
    (model, data): (&Model, &mut Data),
    input: &'a ControlInput,
    watchdog: &mut Watchdog,
    sensed: &'a mut [ContactMeasurement; 1],
) -> Result<(&'a [ContactMeasurement], bool), ControlError> {
    let Some(s) = sensing else {
        return Ok((input.contacts, false));
    };
    Ok(match s.read(model, data, input, watchdog)? {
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
