//! [`DrcBuilder`]: a DRC assembled by contact name, with every option's
//! default stated once.

use super::approach::Approach;
use super::contact_name::{find_contact, UnknownContact};
use super::controller::DrcController;
use super::filter::{ForceFilter, RateFilter};
use super::force_source::{Estimating, ForceEstimation, ForceSensing, Sensing, Source};
use super::limiter::Limiter;
use super::path_variable::Delay;
use super::reference::{DelayMode, Reference};
use super::safety::{HoldClock, Safety, TorqueRate, TorqueRateLimit, Watchdog, WatchdogSettings};
use super::search::{Search, SearchFault, SpiralSearch};
use super::stage::{ForceStage, Placed, StateLayout};
use super::{check_law, DelayLaw, LawError, LAW_CHECK_FORCE};
use crate::control::{CommandKind, InnerLoop};
use crate::model::Model;
use crate::path::Path;
use crate::qp::{QpError, QpSettings};
use crate::Data;
use nalgebra::DVector;

/// Why a DRC could not be built; each variant names the option at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DrcError {
    /// The path start time is not finite.
    #[error("start time {0} s is not finite")]
    StartTime(f64),
    /// A law names a contact that was not declared.
    #[error("delay law for unknown contact '{name}' (contacts: {})", known.join(", "))]
    UnknownContact {
        /// The name given.
        name: String,
        /// The declared contacts.
        known: Vec<String>,
    },
    /// Two laws for one contact.
    #[error("two delay laws for contact '{0}'")]
    DuplicateLaw(String),
    /// A law fails [`check_law`].
    #[error("contact '{contact}': {source}")]
    Law {
        /// The contact.
        contact: String,
        /// What is wrong with its law.
        source: LawError,
    },
    /// A directional normal that is zero or not finite.
    #[error("directional delay normal {0:?} must be finite and non-zero")]
    Normal([f64; 3]),
    /// The surface-normal delay on a path that is not on a surface.
    #[error(
        "the surface-normal delay needs a path planned on a surface (a surface raster or polyline)"
    )]
    SurfaceNormal,
    /// The force filter's cut-off.
    #[error("force filter cut-off {0}")]
    ForceFilter(CutOff),
    /// The reference-rate filter's cut-off.
    #[error("reference-rate filter cut-off {0}")]
    RateFilter(CutOff),
    /// The force sensor's settings.
    #[error("force sensor: {0}")]
    ForceSensor(SensorFault),
    /// The joint-torque force estimate's settings.
    #[error("force estimate: {0}")]
    ForceEstimate(EstimateFault),
    /// The search's settings.
    #[error("search {0}")]
    Search(SearchFault),
    /// A watchdog limit that is not finite and positive.
    #[error("watchdog {name}: {value} must be finite and positive")]
    Watchdog {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A torque-rate limit or its period that is not finite and positive.
    #[error(
        "torque-rate limit {rate} N·m/s at a {period} s period: both must be finite and positive"
    )]
    TorqueRate {
        /// The limit, N·m/s.
        rate: f64,
        /// The control period it is applied over, s.
        period: f64,
    },
    /// An option that needs a torque-commanding inner loop, on one that
    /// streams joint positions.
    #[error("{}", match .0 {
        NeedsTorque::TorqueLimits => "torque limits: the inner loop streams joint positions, and the robot's servo sets the torques",
        NeedsTorque::TorqueRate => "torque-rate limit: the inner loop streams joint positions (its targets have velocity and acceleration limits instead)",
    })]
    Streaming(NeedsTorque),
    /// The torque limiter's QP could not be set up.
    #[error("torque limits: {0}")]
    TorqueLimits(#[from] QpError),
}

/// The options that need a torque-commanding inner loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum NeedsTorque {
    /// [`DrcBuilder::torque_limits`].
    TorqueLimits,
    /// [`DrcBuilder::torque_rate_limit`].
    TorqueRate,
}

/// What is wrong with a filter's cut-off.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CutOff {
    /// Not finite and positive.
    #[error("{0} Hz must be finite and positive (or no filter at all)")]
    NotPositive(f64),
    /// Too high for the control period: the filter's explicit-Euler step
    /// needs `2π·f_c·period < 1`.
    #[error("{hz} Hz is too high for the control period {period} s (the filter's explicit-Euler step needs 2π·f_c·period < 1)")]
    TooHigh {
        /// The cut-off, Hz.
        hz: f64,
        /// The control period, s.
        period: f64,
    },
}

/// What is wrong with the force sensor's settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SensorFault {
    /// It names a contact the controller does not have.
    #[error(transparent)]
    UnknownContact(UnknownContact),
    /// Its frame is not in the model.
    #[error("frame index {0} out of range")]
    Frame(usize),
    /// Its processing chain refused it.
    #[error(transparent)]
    Chain(#[from] crate::sensor_processing::SensorError),
}

/// Why the joint-torque force estimate ([`ForceEstimation`]) was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EstimateFault {
    /// It names a contact the controller does not have.
    #[error(transparent)]
    UnknownContact(UnknownContact),
    /// Its frame is not in the model.
    #[error("frame index {0} out of range")]
    Frame(usize),
    /// The observer refused its gain, period or friction.
    #[error(transparent)]
    Observer(#[from] crate::force_estimate::ObserverError),
    /// A DRC with other than one law: several simultaneous contacts cannot
    /// be told apart from joint torques alone.
    #[error("it needs exactly one contact with a law ({laws} have one): several contacts cannot be told apart from joint torques alone")]
    Laws {
        /// How many contacts have a law.
        laws: usize,
    },
    /// Its contact has no law.
    #[error("contact '{0}' has no law")]
    NoLaw(String),
    /// A wrist sensor is the force signal too.
    #[error("a wrist sensor is the force signal already: give one of the two")]
    WithSensor,
    /// The tare's speed is not finite and positive.
    #[error("tare speed {0} rad/s: must be finite and positive")]
    TareSpeed(f64),
}

/// Builds a [`DrcController`]. Start from [`DrcController::builder`].
///
/// Defaults, and why:
/// * start time `t₀ = 0` s: the path starts with the run;
/// * no contacts: a contact delays the path only once it is declared
///   ([`contacts`](Self::contacts)) and given a law ([`law`](Self::law));
///   the order of the declared names is the order of the measurement
///   indices ([`ContactMeasurement::contact`](crate::control::ContactMeasurement::contact));
/// * [`DelayMode::Scalar`]: the paper's DRC;
/// * no rate filter: the reference velocity is `g′(l) l̇` with the `l̇` of
///   the measured force, as in the paper. Its direct path from the force to
///   the torque is a force-rate lead that keeps undamped, soft contacts
///   stable; against a stiff, rigid-like contact it chatters wherever
///   `α k_d |g′_n| m_n > 1`, where [`rate_filter`](Self::rate_filter) at
///   [`RECOMMENDED_RATE_FILTER_HZ`](super::RECOMMENDED_RATE_FILTER_HZ)
///   removes it (docs/validation.md weighs the two);
/// * no force filter: the laws see the measured force, as in the paper;
/// * no torque limits: the inner loop's torque is sent as it is;
/// * no force sensor: the laws see the measured contacts
///   ([`force_sensor`](Self::force_sensor));
/// * no watchdog trigger ([`watchdog`](Self::watchdog)) and no torque-rate
///   limit ([`torque_rate_limit`](Self::torque_rate_limit)): a simulated arm
///   with a perfect sensor needs neither; a real cell sets both.
///
/// ```
/// use delayref::{control::{TaskPd, TaskPdGains}, drc::{DrcController, Linear}, path::StraightLine, Model};
/// use nalgebra::{Matrix3, Vector3};
/// let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
/// let tool = model.frame_id("tool").unwrap();
/// let inner = TaskPd::new(&model, tool, TaskPdGains::position(4000.0, 370.0)).unwrap();
/// let path = StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, Matrix3::identity()).unwrap();
/// let drc = DrcController::builder(&model, Box::new(path), Box::new(inner))
///     .contacts(["surface"])
///     .law("surface", Box::new(Linear::new(0.1).unwrap()))
///     .build()
///     .unwrap();
/// assert!(drc.law(0).is_some());
/// let path = StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, Matrix3::identity()).unwrap();
/// let inner = TaskPd::new(&model, tool, TaskPdGains::position(4000.0, 370.0)).unwrap();
/// let unknown = DrcController::builder(&model, Box::new(path), Box::new(inner))
///     .law("wall", Box::new(Linear::new(0.1).unwrap()))
///     .build();
/// assert!(unknown.unwrap_err().to_string().contains("unknown contact 'wall'"));
/// ```
#[derive(Debug)]
pub struct DrcBuilder {
    model: Model,
    path: Box<dyn Path>,
    inner: Box<dyn InnerLoop>,
    start_time: f64,
    contacts: Vec<String>,
    laws: Vec<(String, Box<dyn DelayLaw>)>,
    mode: DelayMode,
    force_filter_hz: Option<f64>,
    rate_filter_hz: Option<f64>,
    torque_limits: Option<(QpSettings, bool)>,
    /// The period the controller is updated at, s, where it is sampled.
    control_period: Option<f64>,
    sensor: Option<(ForceSensing, f64)>,
    estimate: Option<(ForceEstimation, f64)>,
    watchdog: WatchdogSettings,
    torque_rate: Option<TorqueRateLimit>,
    search: Option<SearchSettings>,
    approach: Option<(super::approach::ApproachPlan, String)>,
    stages: Vec<Box<dyn ForceStage>>,
    unexpected: Vec<String>,
}

/// A spiral hole search ([`SpiralSearch`]) as the builder takes it: the
/// contacts that drive it by name. No field has a default: each is the
/// task's.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchSettings {
    /// Insertion axis (world; normalised).
    pub axis: nalgebra::Vector3<f64>,
    /// Distance between turns, m.
    pub pitch: f64,
    /// Speed along the spiral, m per second of search.
    pub speed: f64,
    /// Largest radius, m.
    pub radius: f64,
    /// The contacts whose delay drives it (the face beside the hole).
    pub contacts: Vec<String>,
}

impl DrcController {
    /// A builder for a DRC on `model` tracking `path` with `inner`
    /// ([`DrcBuilder`] states the defaults).
    pub fn builder(model: &Model, path: Box<dyn Path>, inner: Box<dyn InnerLoop>) -> DrcBuilder {
        DrcBuilder::new(model, path, inner)
    }
}

impl DrcBuilder {
    fn new(model: &Model, path: Box<dyn Path>, inner: Box<dyn InnerLoop>) -> Self {
        Self {
            model: model.clone(),
            path,
            inner,
            start_time: 0.0,
            contacts: Vec::new(),
            laws: Vec::new(),
            mode: DelayMode::Scalar,
            force_filter_hz: None,
            rate_filter_hz: None,
            torque_limits: None,
            control_period: None,
            sensor: None,
            estimate: None,
            watchdog: WatchdogSettings::default(),
            torque_rate: None,
            search: None,
            approach: None,
            stages: Vec::new(),
            unexpected: Vec::new(),
        }
    }

    /// Adds a stage in front of the delay laws ([`ForceStage`]), after the
    /// ones added before it; none by default. Its states are a block of
    /// the controller's after the built-in stages' ([`super::stage`]).
    pub fn force_stage(mut self, stage: Box<dyn ForceStage>) -> Self {
        self.stages.push(stage);
        self
    }

    /// A spiral search for the hole, driven by the delay of the contacts it
    /// names ([`SpiralSearch`]); default none.
    pub fn search(mut self, settings: SearchSettings) -> Self {
        self.search = Some(settings);
        self
    }

    /// The path starts at `t₀ = start_time` s.
    pub fn start_time(mut self, start_time: f64) -> Self {
        self.start_time = start_time;
        self
    }

    /// Declares the contacts the measurements refer to, in index order
    /// (replaces any declared before).
    pub fn contacts<S: AsRef<str>>(mut self, names: impl IntoIterator<Item = S>) -> Self {
        self.contacts = names.into_iter().map(|n| n.as_ref().to_string()).collect();
        self
    }

    /// Gives the contact named `contact` a delay law (checked with
    /// [`check_law`] up to [`LAW_CHECK_FORCE`] when built).
    pub fn law(mut self, contact: &str, law: Box<dyn DelayLaw>) -> Self {
        self.laws.push((contact.to_string(), law));
        self
    }

    /// The delay mode; a directional normal is normalised when built.
    pub fn mode(mut self, mode: DelayMode) -> Self {
        self.mode = mode;
        self
    }

    /// A first-order low-pass of cut-off `cutoff_hz` on every measured
    /// normal force before the laws see it
    /// ([`DrcController::force_filter_time_constant`]).
    pub fn force_filter(mut self, cutoff_hz: f64) -> Self {
        self.force_filter_hz = Some(cutoff_hz);
        self
    }

    /// The rate filter's cut-off, Hz (`None`: off, the paper's DRC):
    /// a first-order low-pass on the contacts' path rate `1 − Σ c(F)` where
    /// it enters the reference's velocity and acceleration; `l`, `T` and
    /// `x_d = g(l)` see the measured forces directly
    /// ([`DrcController::rate_filter_time_constant`]).
    pub fn rate_filter(mut self, cutoff_hz: Option<f64>) -> Self {
        self.rate_filter_hz = cutoff_hz;
        self
    }

    /// Enforces the model's effort limits with the torque QP
    /// ([`crate::qp`]); with `path_timing` the path also slows where the
    /// limits bind and catches up after (torque-aware timing: the path
    /// rate `r` becomes a state and `ṙ` a QP variable; the path moves at
    /// `l̇ = min(1 − Σ c(F), r)`, the smaller of what the contacts and the
    /// torques allow).
    pub fn torque_limits(mut self, settings: QpSettings, path_timing: bool) -> Self {
        self.torque_limits = Some((settings, path_timing));
        self
    }

    /// The period the controller is updated at, s (sampled control). The
    /// torque QP's joint limits ([`QpSettings::joint_limits`]) bound the
    /// next period's acceleration and need it.
    pub fn control_period(mut self, period: f64) -> Self {
        self.control_period = Some(period);
        self
    }

    /// A wrist force/torque sensor as the force signal of its contact
    /// ([`ForceSensing`]), processed at `rate_hz` (the control rate): the
    /// laws then see the sensor's normal force only, from
    /// [`ControlInput::wrench`](crate::control::ControlInput::wrench), and
    /// the measured contacts are ignored. Needs sampled control (the chain
    /// is run once per update).
    pub fn force_sensor(mut self, sensing: ForceSensing, rate_hz: f64) -> Self {
        self.sensor = Some((sensing, rate_hz));
        self
    }

    /// The contact force estimated from the measured joint torques as the
    /// force signal of its contact ([`ForceEstimation`]), sampled at
    /// `rate_hz` (the control rate): the laws then see the estimate only,
    /// from [`ControlInput::joint_torque`](crate::control::ControlInput::joint_torque),
    /// and the measured contacts are ignored. For a DRC with one law, and
    /// no wrist sensor; needs sampled control.
    pub fn force_estimate(mut self, estimate: ForceEstimation, rate_hz: f64) -> Self {
        self.estimate = Some((estimate, rate_hz));
        self
    }

    /// The watchdog's triggers ([`WatchdogSettings`]; none by default).
    pub fn watchdog(mut self, settings: WatchdogSettings) -> Self {
        self.watchdog = settings;
        self
    }

    /// The contacts, by name, that are unexpected: on links that carry no
    /// delay law (the cell's, with every link in contact). The watchdog's
    /// [`unexpected_contact`](WatchdogSettings::unexpected_contact) holds
    /// the path on them; without it they do nothing.
    pub fn unexpected_contacts(mut self, names: Vec<String>) -> Self {
        self.unexpected = names;
        self
    }

    /// A torque-rate limit on the command ([`TorqueRateLimit`]; none by
    /// default: a simulated arm takes any step).
    pub fn torque_rate_limit(mut self, limit: Option<TorqueRateLimit>) -> Self {
        self.torque_rate = limit;
        self
    }

    /// Slows the path over an approach band until `contact`'s force
    /// marks the touch ([`super::approach`]; the watchdog's
    /// [`no_contact`](super::WatchdogSettings::no_contact) trigger marks
    /// it): a force on another contact first (a peg grazing a hole's wall
    /// on its way to the bottom) does not end the band.
    pub fn approach(mut self, plan: super::approach::ApproachPlan, contact: &str) -> Self {
        self.approach = Some((plan, contact.to_string()));
        self
    }

    /// Checks every option and builds the controller.
    pub fn build(mut self) -> Result<DrcController, DrcError> {
        if !self.start_time.is_finite() {
            return Err(DrcError::StartTime(self.start_time));
        }
        let laws = laws_by_index(&self.contacts, std::mem::take(&mut self.laws))?;
        let approach = match &self.approach {
            None => None,
            Some((plan, name)) => Some(Approach {
                plan: *plan,
                contact: contact_index(&self.contacts, name)?,
            }),
        };
        let mode = normalised(self.mode)?;
        if mode == DelayMode::SurfaceNormal && self.path.split(0.0, 0.0, 1.0).is_none() {
            return Err(DrcError::SurfaceNormal);
        }
        let filters = (
            time_constant(self.force_filter_hz, self.control_period)
                .map_err(DrcError::ForceFilter)?,
            time_constant(self.rate_filter_hz, self.control_period)
                .map_err(DrcError::RateFilter)?,
        );
        self.check_safety()?;
        let spiral = match &self.search {
            None => None,
            Some(s) => Some(search(s, &self.contacts, &laws).map_err(DrcError::Search)?),
        };
        let sensing = match (&self.sensor, &self.estimate) {
            (None, None) => None,
            (Some((config, rate_hz)), None) => Some(Box::new(Source::Wrist(
                sensing(&self.model, config, *rate_hz, &self.contacts, mode)
                    .map_err(DrcError::ForceSensor)?,
            ))),
            (None, Some((config, rate_hz))) => Some(Box::new(Source::Estimate(
                estimating(&self.model, config, *rate_hz, (&self.contacts, &laws), mode)
                    .map_err(DrcError::ForceEstimate)?,
            ))),
            (Some(_), Some(_)) => return Err(DrcError::ForceEstimate(EstimateFault::WithSensor)),
        };
        self.assemble(Checked {
            laws,
            approach,
            mode,
            filters,
            spiral,
            sensing,
        })
    }

    /// The torque limits and the torque-rate limit need a torque command;
    /// the watchdog's and the torque-rate limit's numbers.
    fn check_safety(&self) -> Result<(), DrcError> {
        let streaming = self.inner.command() == CommandKind::JointPosition;
        if self.torque_limits.is_some() && streaming {
            return Err(DrcError::Streaming(NeedsTorque::TorqueLimits));
        }
        check_watchdog(&self.watchdog)?;
        if let Some(limit) = self.torque_rate {
            if streaming {
                return Err(DrcError::Streaming(NeedsTorque::TorqueRate));
            }
            if !(limit.rate.is_finite()
                && limit.rate > 0.0
                && limit.period.is_finite()
                && limit.period > 0.0)
            {
                return Err(DrcError::TorqueRate {
                    rate: limit.rate,
                    period: limit.period,
                });
            }
        }
        Ok(())
    }

    /// The stages from the checked options, each given its state block in
    /// the order of the declarations ([`super::stage`]: the order a saved
    /// state's indices keep), and the controller from them.
    fn assemble(self, c: Checked) -> Result<DrcController, DrcError> {
        let unexpected = self
            .unexpected
            .iter()
            .map(|name| contact_index(&self.contacts, name))
            .collect::<Result<Vec<_>, _>>()?;
        let mut layout = StateLayout::default();
        let delay = Delay::new(self.start_time, c.laws, &mut layout);
        let limiter = match self.torque_limits {
            None => None,
            Some((settings, timing)) => Some(Box::new(Limiter::new(
                &self.model,
                settings,
                timing,
                self.control_period,
                &mut layout,
            )?)),
        };
        let (force_filter, rate_filter) = c.filters;
        let filter = force_filter
            .map(|tau| ForceFilter::new(tau, delay.laws.iter().map(Option::is_some), &mut layout));
        let rate_filter = rate_filter.map(|tau| RateFilter::new(tau, &mut layout));
        let nv = self.model.nv();
        let torque_rate = self
            .torque_rate
            .map(|limit| TorqueRate::new(limit, nv, &mut layout));
        let holds = c.sensing.is_some()
            || self.watchdog != WatchdogSettings::default()
            || c.spiral.is_some()
            || c.approach.is_some();
        let clock = holds.then(|| HoldClock::new(&mut layout));
        let search = c.spiral.map(|s| Search::new(s, &mut layout));
        let stages = self
            .stages
            .into_iter()
            .map(|stage| {
                let block = layout.block(stage.state_len());
                Placed { stage, block }
            })
            .collect();
        Ok(DrcController {
            data: Data::new(&self.model),
            last_tau: DVector::zeros(nv),
            model: self.model,
            reference: Reference {
                path: self.path,
                mode: c.mode,
            },
            delay,
            limiter,
            sensing: c.sensing,
            stages,
            filter,
            rate_filter,
            safety: Safety {
                watchdog: Watchdog {
                    settings: self.watchdog,
                    ..Watchdog::default()
                },
                clock,
                torque_rate,
                unexpected,
            },
            search,
            approach: c.approach,
            inner: self.inner,
            inner_start: layout.len(),
            signals: super::DrcSignals::default(),
            plan_clock: 0.0,
        })
    }
}

/// What [`DrcBuilder::build`] checked, for the stages.
struct Checked {
    laws: Vec<Option<Box<dyn DelayLaw>>>,
    approach: Option<Approach>,
    mode: DelayMode,
    /// The force filter's and the rate filter's time constants, s.
    filters: (Option<f64>, Option<f64>),
    spiral: Option<SpiralSearch>,
    sensing: Option<Box<Source>>,
}

fn check_watchdog(w: &WatchdogSettings) -> Result<(), DrcError> {
    let all = [
        ("stale_after", w.stale_after),
        ("sensor_range", w.sensor_range),
        ("force_limit", w.force_limit),
        ("unexpected_contact", w.unexpected_contact),
        ("ik_residual", w.ik_residual),
        ("stall.window", w.stall.map(|s| s.window)),
        ("stall.force", w.stall.map(|s| s.force)),
        ("stall.distance", w.stall.map(|s| s.distance)),
        ("no_contact.threshold", w.no_contact.map(|s| s.threshold)),
    ];
    if let Some(n) = w.no_contact {
        if !n.band_end.is_finite() {
            return Err(DrcError::Watchdog {
                name: "no_contact.band_end",
                value: n.band_end,
            });
        }
    }
    for (name, value) in all {
        if let Some(value) = value {
            if !(value.is_finite() && value > 0.0) {
                return Err(DrcError::Watchdog { name, value });
            }
        }
    }
    Ok(())
}

/// A filter's time constant from its cut-off (`None`: no filter), checked
/// against the control period when there is one.
fn time_constant(hz: Option<f64>, period: Option<f64>) -> Result<Option<f64>, CutOff> {
    let Some(hz) = hz else {
        return Ok(None);
    };
    if !(hz.is_finite() && hz > 0.0) {
        return Err(CutOff::NotPositive(hz));
    }
    if let Some(period) = period {
        if 2.0 * std::f64::consts::PI * hz * period >= 1.0 {
            return Err(CutOff::TooHigh { hz, period });
        }
    }
    Ok(Some(1.0 / (2.0 * std::f64::consts::PI * hz)))
}

/// The search, its contacts by index.
fn search(
    s: &SearchSettings,
    contacts: &[String],
    laws: &[Option<Box<dyn DelayLaw>>],
) -> Result<SpiralSearch, SearchFault> {
    let mut by_index = Vec::with_capacity(s.contacts.len());
    for name in &s.contacts {
        let k = find_contact(contacts, name).map_err(SearchFault::UnknownContact)?;
        if laws[k].is_none() {
            return Err(SearchFault::NoLaw(name.clone()));
        }
        by_index.push(k);
    }
    SpiralSearch::new(s.axis, s.pitch, s.speed, s.radius, by_index)
}

/// The force sensor's processing, its contact by index.
fn sensing(
    model: &Model,
    config: &ForceSensing,
    rate_hz: f64,
    contacts: &[String],
    mode: DelayMode,
) -> Result<Sensing, SensorFault> {
    let contact = find_contact(contacts, &config.contact).map_err(SensorFault::UnknownContact)?;
    if config.frame.0 >= model.frames().len() {
        return Err(SensorFault::Frame(config.frame.0));
    }
    let normal = directional_normal(mode);
    Ok(Sensing::new(
        model,
        config.clone(),
        contact,
        normal,
        rate_hz,
    )?)
}

/// The directional delay's normal, which a force source projects on when
/// it is given none of its own.
fn directional_normal(mode: DelayMode) -> Option<nalgebra::Vector3<f64>> {
    match mode {
        DelayMode::Directional { normal } => Some(normal),
        DelayMode::Scalar | DelayMode::SurfaceNormal => None,
    }
}

/// A contact's law, in measurement-index order (None: it does not delay).
type Law = Option<Box<dyn DelayLaw>>;

/// The joint-torque estimate, its contact by index: the one contact with
/// a law.
fn estimating(
    model: &Model,
    config: &ForceEstimation,
    rate_hz: f64,
    (contacts, laws): (&[String], &[Law]),
    mode: DelayMode,
) -> Result<Estimating, EstimateFault> {
    let contact = find_contact(contacts, &config.contact).map_err(EstimateFault::UnknownContact)?;
    if config.frame.0 >= model.frames().len() {
        return Err(EstimateFault::Frame(config.frame.0));
    }
    let with_law = laws.iter().filter(|l| l.is_some()).count();
    if with_law != 1 {
        return Err(EstimateFault::Laws { laws: with_law });
    }
    if laws[contact].is_none() {
        return Err(EstimateFault::NoLaw(config.contact.clone()));
    }
    if !(config.tare_speed.is_finite() && config.tare_speed > 0.0) {
        return Err(EstimateFault::TareSpeed(config.tare_speed));
    }
    let normal = directional_normal(mode);
    Ok(Estimating::new(
        model,
        config.clone(),
        contact,
        normal,
        rate_hz,
    )?)
}

/// The laws in measurement-index order (None: that contact does not delay).
/// The index of contact `name` in `contacts` (measurement order).
fn contact_index(contacts: &[String], name: &str) -> Result<usize, DrcError> {
    find_contact(contacts, name).map_err(|u| DrcError::UnknownContact {
        name: u.name,
        known: u.known,
    })
}

fn laws_by_index(
    contacts: &[String],
    laws: Vec<(String, Box<dyn DelayLaw>)>,
) -> Result<Vec<Option<Box<dyn DelayLaw>>>, DrcError> {
    let mut by_index: Vec<Option<Box<dyn DelayLaw>>> = contacts.iter().map(|_| None).collect();
    for (name, law) in laws {
        let i = contact_index(contacts, &name)?;
        check_law(law.as_ref(), LAW_CHECK_FORCE).map_err(|source| DrcError::Law {
            contact: name.clone(),
            source,
        })?;
        if by_index[i].is_some() {
            return Err(DrcError::DuplicateLaw(name));
        }
        by_index[i] = Some(law);
    }
    Ok(by_index)
}

fn normalised(mode: DelayMode) -> Result<DelayMode, DrcError> {
    match mode {
        DelayMode::Scalar => Ok(DelayMode::Scalar),
        DelayMode::SurfaceNormal => Ok(DelayMode::SurfaceNormal),
        DelayMode::Directional { normal } => normal
            .try_normalize(1e-12)
            .filter(|n| n.iter().all(|x| x.is_finite()))
            .map(|normal| DelayMode::Directional { normal })
            .ok_or(DrcError::Normal([normal.x, normal.y, normal.z])),
    }
}
