//! Force/torque sensor processing: what a real cell does to a wrist
//! sensor's reading before the DRC can use it as a contact force.
//!
//! **Sign convention.** A [`Wrench`] is what the tool side applies to the
//! sensor, in the sensor's frame (as ATI and the UR e-Series report it):
//! a tool of mass `m` at rest in free air reads its weight, `Rᵀ m g`, and
//! a contact force `f_c` on the tool (the environment's push, in the
//! sensor frame) adds to it: `f = Rᵀ m g + f_c + b` with `R` the sensor's
//! `world_from_sensor` rotation, `g` gravity and `b` the sensor's bias.
//! Torques are about the sensor's origin.
//!
//! The chain ([`ForceChain::process`]), in order:
//! 1. tool gravity compensation: the tool's weight, rotated with the wrist,
//!    taken off ([`ToolLoad`], identified by [`identify_payload`] from
//!    static poses);
//! 2. the bias taken off ([`Tare`], averaged at a start pose);
//! 3. a second-order Butterworth low-pass per channel (`biquad`);
//! 4. the contact force in the world, and its component along a contact
//!    normal ([`ForceChain::normal_force`]).
//!
//! Everything is preallocated: a sample allocates nothing.

use biquad::{Biquad, Coefficients, DirectForm2Transposed, ToHertz, Type, Q_BUTTERWORTH_F64};
use nalgebra::{Matrix3, Vector3};

/// A force (N) and a torque (N·m) in the sensor's frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque about the sensor's origin, N·m.
    pub torque: Vector3<f64>,
}

/// One reading of a force/torque sensor as a controller receives it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WrenchSample {
    /// The wrench, in the sensor's frame ([sign convention](self)).
    pub wrench: Wrench,
    /// When the sensor took it, s, on the controller's clock (`ControlInput::t`):
    /// a reading older than the watchdog's `stale_after` holds the path.
    pub time: f64,
}

impl Wrench {
    /// Force then torque, `[fx, fy, fz, τx, τy, τz]`.
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.force.x,
            self.force.y,
            self.force.z,
            self.torque.x,
            self.torque.y,
            self.torque.z,
        ]
    }

    /// From `[fx, fy, fz, τx, τy, τz]`.
    pub fn from_array(w: [f64; 6]) -> Self {
        Self {
            force: Vector3::new(w[0], w[1], w[2]),
            torque: Vector3::new(w[3], w[4], w[5]),
        }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.force
            .iter()
            .chain(self.torque.iter())
            .all(|x| x.is_finite())
    }
}

/// A tool's mass and centre of mass, in the sensor's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolLoad {
    /// kg.
    pub mass: f64,
    /// m, in the sensor's frame.
    pub com: Vector3<f64>,
}

impl ToolLoad {
    /// The wrench the tool's weight applies to the sensor when the sensor
    /// is at `world_from_sensor` rotation `r`, with gravity `g` (world).
    pub fn weight(&self, r: &Matrix3<f64>, g: &Vector3<f64>) -> Wrench {
        let f = r.transpose() * g * self.mass;
        Wrench {
            force: f,
            torque: self.com.cross(&f),
        }
    }
}

/// Why a sample or a setting was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SensorError {
    /// A reading with a NaN or an infinity.
    #[error("sensor reading is not finite: {0:?}")]
    NotFinite(Wrench),
    /// The tare has not seen its samples yet.
    #[error("tare incomplete: {have} of {need} samples")]
    TareIncomplete {
        /// Samples seen.
        have: usize,
        /// Samples needed.
        need: usize,
    },
    /// A filter that cannot be built at this rate.
    #[error("low-pass {cutoff_hz} Hz at {rate_hz} Hz: {reason}")]
    Filter {
        /// Cut-off, Hz.
        cutoff_hz: f64,
        /// Sample rate, Hz.
        rate_hz: f64,
        /// Why.
        reason: String,
    },
    /// Too few or degenerate poses to identify a payload.
    #[error("payload identification: {0}")]
    Identification(String),
}

/// The bias, as the mean of the first `samples` compensated readings
/// (taken at rest, out of contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tare {
    need: usize,
    have: usize,
    sum: Wrench,
}

impl Tare {
    /// A tare over `samples` readings; `0`: no tare (done at once, zero bias).
    pub fn new(samples: usize) -> Self {
        Self {
            need: samples,
            have: 0,
            sum: Wrench::default(),
        }
    }

    /// Adds a reading; true once the tare is complete.
    pub fn add(&mut self, w: &Wrench) -> bool {
        if self.have < self.need {
            self.sum.force += w.force;
            self.sum.torque += w.torque;
            self.have += 1;
        }
        self.done()
    }

    /// Whether it has its samples.
    pub fn done(&self) -> bool {
        self.have >= self.need
    }

    /// The bias.
    pub fn bias(&self) -> Result<Wrench, SensorError> {
        if !self.done() {
            return Err(SensorError::TareIncomplete {
                have: self.have,
                need: self.need,
            });
        }
        if self.need == 0 {
            return Ok(Wrench::default());
        }
        let n = self.need as f64;
        Ok(Wrench {
            force: self.sum.force / n,
            torque: self.sum.torque / n,
        })
    }
}

/// The processing chain of one sensor. Build it with [`ForceChain::new`];
/// [`tare`](Self::tare) at rest, then [`process`](Self::process) each
/// reading.
#[derive(Clone, Debug)]
pub struct ForceChain {
    load: ToolLoad,
    gravity: Vector3<f64>,
    tare: Tare,
    bias: Wrench,
    filters: Option<[DirectForm2Transposed<f64>; 6]>,
    out: Wrench,
}

impl ForceChain {
    /// A chain for a tool `load`, with gravity `gravity` (world), a tare
    /// over `tare_samples` readings and, when `lowpass` is
    /// `Some((cutoff_hz, rate_hz))`, a second-order Butterworth low-pass.
    pub fn new(
        load: ToolLoad,
        gravity: Vector3<f64>,
        tare_samples: usize,
        lowpass: Option<(f64, f64)>,
    ) -> Result<Self, SensorError> {
        let filters = match lowpass {
            None => None,
            Some((cutoff_hz, rate_hz)) => {
                let bad = |reason: String| SensorError::Filter {
                    cutoff_hz,
                    rate_hz,
                    reason,
                };
                if !(cutoff_hz.is_finite()
                    && rate_hz.is_finite()
                    && cutoff_hz > 0.0
                    && cutoff_hz < rate_hz / 2.0)
                {
                    return Err(bad("the cut-off must be in (0, rate/2)".into()));
                }
                let c = Coefficients::<f64>::from_params(
                    Type::LowPass,
                    rate_hz.hz(),
                    cutoff_hz.hz(),
                    Q_BUTTERWORTH_F64,
                )
                .map_err(|e| bad(format!("{e:?}")))?;
                Some([DirectForm2Transposed::<f64>::new(c); 6])
            }
        };
        Ok(Self {
            load,
            gravity,
            tare: Tare::new(tare_samples),
            bias: Wrench::default(),
            filters,
            out: Wrench::default(),
        })
    }

    /// Visits the low-pass filters' states (two per axis, force then
    /// torque; none without the low-pass), for the sampled analysis.
    pub fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        if let Some(filters) = self.filters.as_mut() {
            for b in filters.iter_mut() {
                f(&mut b.s1);
                f(&mut b.s2);
            }
        }
    }

    fn compensated(&self, w: &Wrench, r: &Matrix3<f64>) -> Result<Wrench, SensorError> {
        if !w.is_finite() {
            return Err(SensorError::NotFinite(*w));
        }
        let weight = self.load.weight(r, &self.gravity);
        Ok(Wrench {
            force: w.force - weight.force,
            torque: w.torque - weight.torque,
        })
    }

    /// A reading at rest out of contact (sensor at rotation `r`) for the
    /// tare; true once the tare is complete (the bias is then set).
    pub fn tare(&mut self, w: &Wrench, r: &Matrix3<f64>) -> Result<bool, SensorError> {
        let c = self.compensated(w, r)?;
        let done = self.tare.add(&c);
        if done {
            self.bias = self.tare.bias()?;
        }
        Ok(done)
    }

    /// One reading with the sensor at `world_from_sensor` rotation `r`:
    /// the contact wrench on the tool, in the sensor's frame (weight and
    /// bias off, filtered). A reading that is not finite is refused and
    /// the last output kept.
    pub fn process(&mut self, w: &Wrench, r: &Matrix3<f64>) -> Result<&Wrench, SensorError> {
        if !self.tare.done() {
            return Err(SensorError::TareIncomplete {
                have: self.tare.have,
                need: self.tare.need,
            });
        }
        let c = self.compensated(w, r)?;
        let mut x = [
            c.force.x - self.bias.force.x,
            c.force.y - self.bias.force.y,
            c.force.z - self.bias.force.z,
            c.torque.x - self.bias.torque.x,
            c.torque.y - self.bias.torque.y,
            c.torque.z - self.bias.torque.z,
        ];
        if let Some(filters) = self.filters.as_mut() {
            for (v, f) in x.iter_mut().zip(filters.iter_mut()) {
                *v = f.run(*v);
            }
        }
        self.out = Wrench {
            force: Vector3::new(x[0], x[1], x[2]),
            torque: Vector3::new(x[3], x[4], x[5]),
        };
        Ok(&self.out)
    }

    /// The last output: the contact wrench on the tool in the sensor's
    /// frame (weight and bias off, filtered).
    pub fn output(&self) -> &Wrench {
        &self.out
    }

    /// Whether the tare has its samples (always, without a tare).
    pub fn tare_done(&self) -> bool {
        self.tare.done()
    }

    /// The bias the tare found (zero before it is done, or without a tare).
    pub fn bias(&self) -> Wrench {
        self.bias
    }

    /// The tool load it compensates.
    pub fn load(&self) -> ToolLoad {
        self.load
    }

    /// The last output's force in the world, `R f`.
    pub fn world_force(&self, r: &Matrix3<f64>) -> Vector3<f64> {
        r * self.out.force
    }

    /// The contact's normal force, N: the last output's force in the world
    /// along the unit `normal` (out of the surface, towards the tool),
    /// positive when the tool presses; or, with `normal = None`, along the
    /// force's own direction (its magnitude: the normal estimated as the
    /// force's direction, for a frictionless contact).
    pub fn normal_force(&self, r: &Matrix3<f64>, normal: Option<&Vector3<f64>>) -> f64 {
        let f = self.world_force(r);
        match normal {
            Some(n) => n.dot(&f) / n.norm().max(f64::MIN_POSITIVE),
            None => f.norm(),
        }
    }
}

/// The tool's mass and centre of mass and the sensor's bias, by linear
/// least squares from readings at rest in several orientations (`r`: the
/// sensor's `world_from_sensor` rotation, `w`: its reading): with
/// `p = m c`, `f = m Rᵀ g + b_f` and `τ = −[Rᵀ g]× p + b_τ`, ten unknowns.
/// Needs at least three orientations that are not about one axis.
pub fn identify_payload(
    samples: &[(Matrix3<f64>, Wrench)],
    gravity: &Vector3<f64>,
) -> Result<(ToolLoad, Wrench), SensorError> {
    if samples.len() < 3 {
        return Err(SensorError::Identification(format!(
            "{} poses; at least 3 are needed",
            samples.len()
        )));
    }
    let rows = 6 * samples.len();
    let mut a = nalgebra::DMatrix::<f64>::zeros(rows, 10);
    let mut y = nalgebra::DVector::<f64>::zeros(rows);
    for (k, (r, w)) in samples.iter().enumerate() {
        if !w.is_finite() {
            return Err(SensorError::NotFinite(*w));
        }
        let gs = r.transpose() * gravity;
        let o = 6 * k;
        for i in 0..3 {
            // Force rows: [g_s, 0, I, 0] · [m, p, b_f, b_τ].
            a[(o + i, 0)] = gs[i];
            a[(o + i, 4 + i)] = 1.0;
            y[o + i] = w.force[i];
            // Torque rows: [0, −[g_s]×, 0, I].
            a[(o + 3 + i, 7 + i)] = 1.0;
            y[o + 3 + i] = w.torque[i];
        }
        let skew = Matrix3::new(0.0, -gs.z, gs.y, gs.z, 0.0, -gs.x, -gs.y, gs.x, 0.0);
        for i in 0..3 {
            for j in 0..3 {
                a[(o + 3 + i, 1 + j)] = -skew[(i, j)];
            }
        }
    }
    let svd = a.svd(true, true);
    let smallest = svd
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let largest = svd.singular_values.iter().copied().fold(0.0, f64::max);
    if smallest.is_nan() || smallest <= 1e-9 * largest {
        return Err(SensorError::Identification(
            "the poses do not excite every unknown (turn the wrist about two axes)".into(),
        ));
    }
    let x = svd
        .solve(&y, 1e-12)
        .map_err(|e| SensorError::Identification(e.to_string()))?;
    let mass = x[0];
    if !(mass.is_finite() && mass.abs() > 1e-9) {
        return Err(SensorError::Identification(format!("mass {mass} kg")));
    }
    let p = Vector3::new(x[1], x[2], x[3]);
    Ok((
        ToolLoad {
            mass,
            com: p / mass,
        },
        Wrench {
            force: Vector3::new(x[4], x[5], x[6]),
            torque: Vector3::new(x[7], x[8], x[9]),
        },
    ))
}
