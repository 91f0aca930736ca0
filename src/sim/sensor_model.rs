//! A simulated wrist force/torque sensor (`[sensor]`): the wrench a real
//! sensor would report, with its bias, noise, bandwidth, latency, rate and
//! range.
//!
//! **Sign convention** (that of [`crate::sensor_processing`], ATI's and UR's): the
//! reading is the wrench the tool side applies to the sensor, in the
//! sensor's frame, torques about its origin. With `R` the sensor's
//! `world_from_sensor` rotation, `p_s` its origin, the contact forces `f_i`
//! on the robot at points `p_i` and the tool's mass `m` at `c` (world):
//! `f = Rᵀ (Σ f_i + m g) + b_f`, `τ = Rᵀ (Σ (p_i − p_s) × f_i + (c − p_s) × m g) + b_τ`.
//! Every contact the simulator measures is counted: the contacts are on
//! the tool side of the sensor (the robot's contact links are the tool's,
//! the default).
//!
//! The chain, in order, each control tick: the true wrench plus the bias;
//! a first-order low-pass of the sensor's bandwidth (per channel, exact
//! for the time since the last reading); the latency; the sensor's own
//! rate (a new sample once per `1/rate`, held in between, its timestamp
//! kept so that the controller sees its age); white noise on each new
//! sample (seeded); the range (each force component clipped to ±range,
//! as a saturated sensor reads).

use nalgebra::Vector3;

use crate::control::ContactMeasurement;
use crate::model::FrameId;
use crate::sensor_processing::{ToolLoad, Wrench, WrenchSample};
use crate::spatial::Se3;

/// `[sensor]`: a wrist force/torque sensor. Defaults ([`SensorSettings::new`]):
/// no tool, no bias, no noise, no bandwidth limit, no latency, a reading
/// every control tick, no range — a perfect sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSettings {
    /// The frame it sits at (its reading's frame).
    pub frame: FrameId,
    /// What it carries beyond it, in its frame.
    pub load: ToolLoad,
    /// The bias added to every reading.
    pub bias: Wrench,
    /// σ of the white noise on each force component, N.
    pub noise_force: f64,
    /// σ of the white noise on each torque component, N·m.
    pub noise_torque: f64,
    /// First-order bandwidth, Hz (`None`: instantaneous).
    pub bandwidth: Option<f64>,
    /// Time from the wrench to its reading, s.
    pub latency: f64,
    /// The sensor's rate, Hz (`None`: every control tick).
    pub rate: Option<f64>,
    /// Force range, N: each force component clips at ±range (`None`: none).
    pub range: Option<f64>,
    /// Seed of the noise.
    pub seed: u64,
    /// A time window `[from, to)`, s, in which no new sample arrives (a
    /// cable fault or a stalled driver; the last reading's age grows).
    pub dropout: Option<(f64, f64)>,
}

impl SensorSettings {
    /// A perfect sensor at `frame`.
    pub fn new(frame: FrameId) -> Self {
        Self {
            frame,
            load: ToolLoad {
                mass: 0.0,
                com: Vector3::zeros(),
            },
            bias: Wrench::default(),
            noise_force: 0.0,
            noise_torque: 0.0,
            bandwidth: None,
            latency: 0.0,
            rate: None,
            range: None,
            seed: 0,
            dropout: None,
        }
    }

    /// Checks every field: [`SimError::Setting`] names the one at fault
    /// ([`SimSetting::Sensor`]) and why.
    ///
    /// [`SimError::Setting`]: super::SimError::Setting
    /// [`SimSetting::Sensor`]: super::SimSetting::Sensor
    pub(crate) fn validate(&self) -> Result<(), super::SimError> {
        self.check()
            .map_err(|(field, reason)| super::SimError::Setting {
                name: super::SimSetting::Sensor(field),
                reason,
            })
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !self.bias.is_finite() {
            return Err(("bias", "every component must be finite".into()));
        }
        let load_ok = self.load.mass.is_finite()
            && self.load.mass >= 0.0
            && self.load.com.iter().all(|x| x.is_finite());
        if !load_ok {
            return Err((
                "tool",
                "the mass must be ≥ 0 and the centre of mass finite".into(),
            ));
        }
        for (name, x) in [
            ("noise_force", self.noise_force),
            ("noise_torque", self.noise_torque),
            ("latency", self.latency),
        ] {
            if !nonneg(x) {
                return Err((name, format!("{x} must be finite and ≥ 0")));
            }
            let most = super::plant::MAX_LATENCY;
            if name == "latency" && x > most {
                return Err((name, format!("{x} s must be at most {most} s")));
            }
        }
        for (name, x) in [
            ("bandwidth", self.bandwidth),
            ("rate", self.rate),
            ("range", self.range),
        ] {
            if let Some(x) = x {
                if !positive(x) {
                    return Err((name, format!("{x} must be finite and > 0")));
                }
            }
        }
        if let Some((a, b)) = self.dropout {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err((
                    "dropout",
                    format!("[{a}, {b}] must be finite with from < to"),
                ));
            }
        }
        Ok(())
    }
}

/// The sensor's state; readings allocate nothing.
#[derive(Clone, Debug)]
pub(crate) struct SensorModel {
    pub(crate) settings: SensorSettings,
    filtered: [f64; 6],
    last_t: Option<f64>,
    /// `(time, filtered wrench)` of recent readings, a ring.
    ring: Vec<(f64, [f64; 6])>,
    head: usize,
    len: usize,
    next_sample: f64,
    output: Option<WrenchSample>,
    period: f64,
    rng: rand_xoshiro::Xoshiro256PlusPlus,
}

impl SensorModel {
    /// A sensor read about once per `period` s.
    pub(crate) fn new(settings: SensorSettings, period: f64) -> Self {
        use rand::SeedableRng;
        let slots = (settings.latency / period).ceil() as usize * 2 + 8;
        Self {
            settings,
            filtered: [0.0; 6],
            last_t: None,
            ring: vec![(0.0, [0.0; 6]); slots],
            head: 0,
            len: 0,
            next_sample: f64::NEG_INFINITY,
            output: None,
            period,
            rng: rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(settings.seed),
        }
    }

    /// The low-pass state, the latency line's wrenches (newest first) and
    /// the held sample.
    pub(crate) fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for y in self.filtered.iter_mut() {
            f(y);
        }
        let n = self.ring.len();
        for k in 1..=self.len {
            for v in self.ring[(self.head + n - k) % n].1.iter_mut() {
                f(v);
            }
        }
        if let Some(out) = self.output.as_mut() {
            let mut a = out.wrench.to_array();
            for v in a.iter_mut() {
                f(v);
            }
            out.wrench = crate::sensor_processing::Wrench::from_array(a);
        }
    }

    /// Back to a sensor that has read nothing (its noise from the seed again).
    pub(crate) fn reset(&mut self) {
        *self = Self::new(self.settings, self.period);
    }

    /// The true wrench at the sensor at `pose` (world) from the measured
    /// contacts and gravity `g`, in the sensor's frame.
    pub(crate) fn true_wrench(
        &self,
        pose: &Se3,
        contacts: &[ContactMeasurement],
        g: &Vector3<f64>,
    ) -> Wrench {
        let load = &self.settings.load;
        let weight = g * load.mass;
        let com = pose.transform_point(&load.com);
        let mut f = weight;
        let mut n = (com - pose.translation).cross(&weight);
        for c in contacts {
            f += c.force;
            n += (c.point - pose.translation).cross(&c.force);
        }
        let rt = pose.rotation.transpose();
        Wrench {
            force: rt * f,
            torque: rt * n,
        }
    }

    /// A reading at time `t` of the true wrench `w`: the latest sample the
    /// controller would have (`None` before the first).
    pub(crate) fn read(&mut self, t: f64, w: &Wrench) -> Option<WrenchSample> {
        use rand_distr::Distribution;
        let s = self.settings;
        let mut x = w.to_array();
        for (xi, b) in x.iter_mut().zip(s.bias.to_array()) {
            *xi += b;
        }
        match (self.last_t, s.bandwidth) {
            (Some(last), Some(f)) => {
                let a = 1.0 - (-2.0 * std::f64::consts::PI * f * (t - last).max(0.0)).exp();
                for (y, xi) in self.filtered.iter_mut().zip(x) {
                    *y += a * (xi - *y);
                }
            }
            _ => self.filtered = x,
        }
        self.last_t = Some(t);
        let n = self.ring.len();
        self.ring[self.head] = (t, self.filtered);
        self.head = (self.head + 1) % n;
        self.len = (self.len + 1).min(n);
        // The newest entry at least `latency` old (the oldest kept, if none).
        let due = t - s.latency + 1e-12;
        let mut entry = self.ring[(self.head + n - self.len) % n];
        for k in 1..=self.len {
            let e = self.ring[(self.head + n - k) % n];
            if e.0 <= due {
                entry = e;
                break;
            }
        }
        let dropped = s.dropout.is_some_and(|(a, b)| t >= a && t < b);
        if t >= self.next_sample - 1e-12 && !dropped {
            let mut value = entry.1;
            let normal = rand_distr::StandardNormal;
            for (i, v) in value.iter_mut().enumerate() {
                let sigma = if i < 3 { s.noise_force } else { s.noise_torque };
                if sigma > 0.0 {
                    let z: f64 = normal.sample(&mut self.rng);
                    *v += sigma * z;
                }
                if let (true, Some(range)) = (i < 3, s.range) {
                    *v = v.clamp(-range, range);
                }
            }
            self.output = Some(WrenchSample {
                wrench: Wrench::from_array(value),
                time: entry.0,
            });
            self.next_sample = match s.rate {
                Some(rate) => {
                    let period = 1.0 / rate;
                    let next = if self.next_sample.is_finite() {
                        self.next_sample + period
                    } else {
                        t + period
                    };
                    next.max(t + 0.5 * period)
                }
                None => f64::NEG_INFINITY,
            };
        }
        self.output
    }
}
