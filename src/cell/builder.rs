//! [`CellBuilder`]: a cell from library objects, with every part checked.

use nalgebra::Vector3;

use super::{Cell, CellError, OutputSettings, TorqueLimits};
use crate::contact::{ContactError, ContactLinks, ContactModel, EnvObject};
use crate::control::{inverse_kinematics, IkOptions, InnerLoopConfig, OperationalSpaceGains};
use crate::drc::{
    DelayLaw, DelayMode, DrcController, DrcError, ForceSensing, LawConfig, TorqueRateLimit,
    WatchdogSettings,
};
use crate::model::{FrameId, Model};
use crate::path::Path;
use crate::sim::{SimError, SimSettings, Simulator};
use crate::spatial::Se3;
use crate::{dynamics, Data};

/// Points at which the path geometry is sampled for the path error.
const PATH_SAMPLES: usize = 2000;
/// Points along the path at which the workspace check solves the IK.
const WORKSPACE_POINTS: usize = 100;
/// IK residual (m + weighted rad) above which a path point is out of reach.
const WORKSPACE_RESIDUAL: f64 = 1e-3;
/// Orientation weight of the workspace IK for loops that track orientation.
const WORKSPACE_ORIENTATION_WEIGHT: f64 = 0.2;

/// Assembles a [`Cell`]: robot, environment, path, laws, inner loop, torque
/// limits, simulation and outputs.
///
/// Defaults, each the default of the library type it sets: contacts on the
/// tool's link only ([`ContactLinks::Tool`]); the scalar delay of the paper
/// ([`DelayMode::Scalar`]); the measured forces as they are, in the laws
/// and in the reference velocity (no force filter, no rate filter: see
/// [`CellBuilder::rate_filter`]); operational-space control with
/// [`OperationalSpaceGains::default`] (the inner loop that decouples an arm's
/// task axes); no torque limits; [`SimSettings::default`];
/// [`OutputSettings::default`]; the path's start time 0 s; and the
/// workspace check on (the offline IK along the path, at
/// 100 points, that turns an unreachable path into an error before the run).
///
/// ```
/// use delayref::cell::CellBuilder;
/// use delayref::contact::{EnvObject, EnvShape};
/// use delayref::control::{InnerLoopConfig, TaskPdGains};
/// use delayref::drc::LawConfig;
/// use delayref::path::StraightLine;
/// use delayref::spatial::Se3;
/// use delayref::Model;
/// use nalgebra::{Matrix3, Vector3};
/// let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
/// let tool = model.frame_id("tool").unwrap();
/// let wall = EnvObject::new("surface", EnvShape::Plane { normal: -Vector3::x() },
///     Se3::new(Matrix3::identity(), Vector3::new(0.03, 0.0, 0.0)), 10.0);
/// let path = StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, Matrix3::identity()).unwrap();
/// let mut cell = CellBuilder::new(model, tool, &[0.0])
///     .object(wall)
///     .path(Box::new(path), 0.0)
///     .law("surface", LawConfig::Linear { alpha: 1.0 })
///     .inner_loop(InnerLoopConfig::TaskPd(TaskPdGains::position(4000.0, 370.0)))
///     .build()
///     .unwrap();
/// let summary = cell.summary().unwrap();
/// assert!((summary.contacts["surface"].steady_normal_force.unwrap() - 1.0).abs() < 1e-3);
/// ```
#[derive(Debug)]
pub struct CellBuilder {
    model: Model,
    tool: FrameId,
    initial_q: Vec<f64>,
    contact_links: ContactLinks,
    objects: Vec<EnvObject>,
    path: Option<Box<dyn Path>>,
    path_start: f64,
    laws: Vec<(String, LawConfig)>,
    mode: DelayMode,
    inner: InnerLoopConfig,
    torque_limits: Option<TorqueLimits>,
    sim: SimSettings,
    output: OutputSettings,
    check_workspace: bool,
    force_filter: Option<f64>,
    rate_filter: Option<f64>,
    /// [`auto_rate_filter`](Self::auto_rate_filter) was asked for.
    auto_rate_filter: bool,
    plant: (crate::sim::PlantModel, crate::sim::PlantSettings),
    sensor: Option<crate::sim::SensorSettings>,
    sensing: Option<ForceSensing>,
    watchdog: WatchdogSettings,
    search: Option<crate::drc::SearchSettings>,
    torque_rate_limit: Option<f64>,
    /// The planned surface, the contact whose law gives the budget, and
    /// the settings ([`approach`](Self::approach)).
    approach: Option<(EnvObject, String, crate::drc::approach::ApproachSettings)>,
}

impl CellBuilder {
    /// A cell for `model`, with `tool` the controlled frame, starting at
    /// rest at joint positions `initial_q` (joint order).
    pub fn new(model: Model, tool: FrameId, initial_q: &[f64]) -> Self {
        Self {
            model,
            tool,
            initial_q: initial_q.to_vec(),
            contact_links: ContactLinks::default(),
            objects: Vec::new(),
            path: None,
            path_start: 0.0,
            laws: Vec::new(),
            mode: DelayMode::Scalar,
            inner: InnerLoopConfig::Osc(OperationalSpaceGains::default()),
            torque_limits: None,
            sim: SimSettings::default(),
            output: OutputSettings::default(),
            check_workspace: true,
            force_filter: None,
            rate_filter: None,
            auto_rate_filter: false,
            plant: Default::default(),
            sensor: None,
            sensing: None,
            watchdog: WatchdogSettings::default(),
            search: None,
            torque_rate_limit: None,
            approach: None,
        }
    }

    /// A simulated wrist force/torque sensor on the plant
    /// ([`SensorSettings`](crate::sim::SensorSettings); none by default:
    /// the controller sees exact contact forces).
    pub fn sensor(mut self, sensor: crate::sim::SensorSettings) -> Self {
        self.sensor = Some(sensor);
        self
    }

    /// The DRC takes its force from the wrist sensor through this chain
    /// ([`ForceSensing`]; needs sampled control).
    pub fn force_sensing(mut self, sensing: ForceSensing) -> Self {
        self.sensing = Some(sensing);
        self
    }

    /// The DRC's hole search ([`crate::drc::SpiralSearch`]; none by default).
    pub fn search(mut self, settings: crate::drc::SearchSettings) -> Self {
        self.search = Some(settings);
        self
    }

    /// The DRC's watchdog ([`WatchdogSettings`]; no trigger by default).
    pub fn watchdog(mut self, settings: WatchdogSettings) -> Self {
        self.watchdog = settings;
        self
    }

    /// A torque-rate limit on the DRC's command, N·m/s (none by default;
    /// needs sampled control).
    pub fn torque_rate_limit(mut self, rate: Option<f64>) -> Self {
        self.torque_rate_limit = rate;
        self
    }

    /// Which links take part in contacts.
    pub fn contact_links(mut self, links: ContactLinks) -> Self {
        self.contact_links = links;
        self
    }

    /// Adds an environment object.
    pub fn object(mut self, object: EnvObject) -> Self {
        self.objects.push(object);
        self
    }

    /// Adds environment objects.
    pub fn objects(mut self, objects: impl IntoIterator<Item = EnvObject>) -> Self {
        self.objects.extend(objects);
        self
    }

    /// Slows the path where it approaches `planned` (the surface as the
    /// plan expects it, not the environment), so that the impact is at
    /// most the force limit of `contact`'s law whatever the stiffness up
    /// to the bound ([`crate::drc::approach`]).
    pub fn approach(
        mut self,
        planned: EnvObject,
        contact: &str,
        settings: crate::drc::approach::ApproachSettings,
    ) -> Self {
        self.approach = Some((planned, contact.to_string(), settings));
        self
    }

    /// The path `g(l)` and the time `t₀` at which it starts, s.
    pub fn path(mut self, path: Box<dyn Path>, start_time: f64) -> Self {
        self.path = Some(path);
        self.path_start = start_time;
        self
    }

    /// The delay law of the contact named `contact` (an environment
    /// object's name for the tool's contacts).
    pub fn law(mut self, contact: impl Into<String>, law: LawConfig) -> Self {
        self.laws.push((contact.into(), law));
        self
    }

    /// Which part of the path the delay acts on.
    pub fn delay_mode(mut self, mode: DelayMode) -> Self {
        self.mode = mode;
        self
    }

    /// The inner loop.
    pub fn inner_loop(mut self, inner: InnerLoopConfig) -> Self {
        self.inner = inner;
        self
    }

    /// Enforces the model's effort limits with the torque QP.
    pub fn torque_limits(mut self, limits: TorqueLimits) -> Self {
        self.torque_limits = Some(limits);
        self
    }

    /// Simulation settings.
    pub fn sim(mut self, settings: SimSettings) -> Self {
        self.sim = settings;
        self
    }

    /// Output settings.
    pub fn output(mut self, output: OutputSettings) -> Self {
        self.output = output;
        self
    }

    /// The cut-off of the low-pass on the measured forces, Hz, or `None`
    /// for none (the default, and the paper's DRC). See
    /// [`RECOMMENDED_FORCE_FILTER_HZ`](crate::drc::RECOMMENDED_FORCE_FILTER_HZ).
    pub fn force_filter(mut self, cutoff_hz: Option<f64>) -> Self {
        self.force_filter = cutoff_hz;
        self
    }

    /// The cut-off of the low-pass on the contacts' path rate where it
    /// enters the reference velocity, Hz, or `None` for none (the default,
    /// and the paper's DRC):
    /// [`DrcBuilder::rate_filter`](crate::drc::DrcBuilder::rate_filter).
    pub fn rate_filter(mut self, cutoff_hz: Option<f64>) -> Self {
        self.rate_filter = cutoff_hz;
        self.auto_rate_filter = false;
        self
    }

    /// The rate filter's cut-off chosen from the approach's regulated force
    /// loop ([`ApproachPlan::auto_rate_filter`](crate::drc::approach::ApproachPlan::auto_rate_filter));
    /// needs an [`approach`](Self::approach) and an inner loop whose
    /// stiffness delayref knows (not a position stream).
    pub fn auto_rate_filter(mut self) -> Self {
        self.rate_filter = None;
        self.auto_rate_filter = true;
        self
    }

    /// The plant where it differs from the model the controller is given:
    /// its model changes (payload, mass scale) and what the simulator adds
    /// (joint stops, friction, armature, actuators). The default is the
    /// model itself with its joint stops ([`crate::sim::PlantSettings`]).
    pub fn plant(
        mut self,
        model: crate::sim::PlantModel,
        settings: crate::sim::PlantSettings,
    ) -> Self {
        self.plant = (model, settings);
        self
    }

    /// The controller's model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Turns the offline workspace check off (for paths known to be reachable).
    pub fn skip_workspace_check(mut self) -> Self {
        self.check_workspace = false;
        self
    }

    /// The tool's pose at the initial joint positions (after checking them):
    /// what a path given relative to the tool starts from.
    pub fn tool_start_pose(&self) -> Result<Se3, CellError> {
        let nv = self.model.nv();
        let q0 = &self.initial_q;
        if q0.len() != nv || !q0.iter().all(|x| x.is_finite()) {
            return Err(CellError::InitialQ(format!(
                "has {} values but the model has {nv} joints ({}), all finite",
                q0.len(),
                self.model.joint_names().join(", ")
            )));
        }
        let mut data = Data::new(&self.model);
        dynamics::forward_kinematics(&self.model, &mut data, q0)
            .map_err(|e| CellError::InitialQ(e.to_string()))?;
        dynamics::frame_placement(&self.model, &data, self.tool).map_err(Into::into)
    }

    /// Checks every part and assembles the cell, at rest at the initial
    /// joint positions.
    pub fn build(mut self) -> Result<Cell, CellError> {
        self.tool_start_pose()?;
        check_objects(&self.objects)?;
        // The plant's model (and geometry, with a URDF of its own); its
        // tool frame found by name.
        let plant_model = self
            .plant
            .0
            .apply(&self.model)
            .map_err(|e| CellError::Plant(e.to_string()))?;
        let plant_tool = plant_model
            .frame_id(&self.model.frame(self.tool).name)
            .map_err(|e| CellError::Plant(e.to_string()))?;
        let contacts = ContactModel::new(
            &plant_model,
            self.contact_links.shapes(plant_tool),
            self.objects.clone(),
        )
        .map_err(|source| CellError::Contacts {
            object: object_at_fault(&self.objects, &source),
            source,
        })?;
        let contact_names: Vec<String> = contacts.names().iter().map(|n| n.to_string()).collect();
        let path = self
            .path
            .take()
            .ok_or_else(|| CellError::Path("the cell has no path".into()))?;
        if !self.path_start.is_finite() {
            return Err(CellError::Path(format!(
                "start time {} must be finite",
                self.path_start
            )));
        }
        // The laws by name first: the approach's budget is one of them.
        let laws = build_laws(&self.laws, &contact_names)?;
        let approach = self.approach_plan(path.as_ref(), &laws)?;
        let duration = path.duration();
        let samples: Vec<Vector3<f64>> = (0..=PATH_SAMPLES)
            .map(|k| {
                path.sample(duration * k as f64 / PATH_SAMPLES as f64)
                    .position
            })
            .collect();
        if let (InnerLoopConfig::PositionStream(s), crate::sim::ControlRate::Period(p)) =
            (&mut self.inner, self.sim.control)
        {
            // One target per control tick.
            s.period = p;
        }
        let inner = self
            .inner
            .build(&self.model, self.tool, &self.initial_q)
            .map_err(|e| CellError::Inner(e.to_string()))?;
        if self.auto_rate_filter {
            let cutoff = approach.as_ref().map(|p| p.auto_rate_filter());
            self.rate_filter = Some(match cutoff {
                Some(Some(f)) => {
                    if let crate::sim::ControlRate::Period(p) = self.sim.control {
                        if 2.0 * std::f64::consts::PI * f * p >= 1.0 {
                            let k = approach.as_ref().and_then(|a| a.servo_stiffness);
                            return Err(CellError::RateFilter(format!(
                                "\"auto\" chose {f} Hz from the inner loop's stiffness along the normal (K = {} N/m, from inner.kp): too high for the control period {p} s (2π·f_c·period must be < 1)",
                                k.unwrap_or(f64::NAN)
                            )));
                        }
                    }
                    f
                }
                Some(None) => {
                    return Err(CellError::RateFilter(
                        if approach.as_ref().is_some_and(|a| !a.settings.regulate) {
                            "\"auto\" is chosen from the approach's regulated force loop, and [drc.approach] regulate = false keeps the law's own: give drc.rate_filter in Hz".into()
                        } else if matches!(self.inner, InnerLoopConfig::PositionStream(_)) {
                            "\"auto\" needs the inner loop's stiffness along the surface's normal, which a position stream (the robot's own servo) does not state".into()
                        } else {
                            "\"auto\" needs the inner loop's stiffness along the surface's normal, and inner.kp gives none there (zero or not finite)".into()
                        },
                    ))
                }
                None => return Err(CellError::RateFilter(
                    "\"auto\" is chosen from the approach's regulated force loop: it needs [drc.approach] (a path that touches its planned surface)".into(),
                )),
            });
        }
        if self.check_workspace {
            check_workspace(
                &self.model,
                self.tool,
                &self.initial_q,
                path.as_ref(),
                self.inner.controls_orientation(),
            )?;
        }
        if let Some(plan) = &approach {
            // Without a contact by the band's end, the path holds.
            self.watchdog.no_contact = Some(crate::drc::NoContactSettings {
                band_end: plan.cap.end,
                threshold: plan.touch_threshold,
            });
        }
        let controller = self.controller(path, inner, (&contact_names, laws), approach.as_ref())?;
        let sim_error = |e: SimError| match e {
            SimError::Setting { name, .. } => CellError::Sim {
                setting: name,
                reason: e.to_string(),
            },
            other => CellError::Run(other),
        };
        let mut simulator = Simulator::new(&plant_model, contacts, self.sim).map_err(sim_error)?;
        simulator
            .set_plant(self.plant.1.clone())
            .map_err(sim_error)?;
        simulator.set_sensor(self.sensor).map_err(sim_error)?;
        {
            use crate::control::Controller;
            simulator
                .check_command(controller.command_kind())
                .map_err(sim_error)?;
        }
        let nv = self.model.nv();
        simulator
            .set_state(0.0, &self.initial_q, &vec![0.0; nv])
            .map_err(|e| CellError::InitialQ(e.to_string()))?;
        Ok(Cell {
            model: self.model,
            tool: self.tool,
            simulator,
            controller,
            contact_names,
            laws: self.laws,
            path_samples: samples,
            path_duration: duration,
            path_start: self.path_start,
            initial_q: self.initial_q,
            output: self.output,
            approach,
            auto_rate_filter: self.auto_rate_filter,
        })
    }

    /// The approach's plan ([`approach`](Self::approach)) along `path`,
    /// its budget from `laws`.
    fn approach_plan(
        &self,
        path: &dyn Path,
        laws: &NamedLaws,
    ) -> Result<Option<crate::drc::approach::ApproachPlan>, CellError> {
        use crate::drc::approach::ApproachError;
        let Some((planned, contact, settings)) = &self.approach else {
            return Ok(None);
        };
        let planned_surface = ContactModel::new(
            &self.model,
            self.contact_links.shapes(self.tool),
            vec![planned.clone()],
        )
        .map_err(|e| CellError::Approach(ApproachError::Surface(e)))?;
        let (_, law) = laws
            .iter()
            .find(|(name, _)| name == contact)
            .ok_or_else(|| CellError::Approach(ApproachError::NoLaw(contact.clone())))?;
        let plan = crate::drc::approach::plan(
            &self.model,
            self.tool,
            &self.initial_q,
            path,
            &planned_surface,
            law.as_ref(),
            settings,
        )
        .map_err(CellError::Approach)?
        .map(|p| {
            let n = Vector3::from(p.normal);
            p.with_servo_stiffness(
                self.inner
                    .normal_stiffness(p.effective_mass, &n)
                    .unwrap_or(f64::NAN),
            )
        });
        Ok(plan)
    }

    /// The DRC of the cell: its laws by contact name, mode, force filter
    /// and torque limits.
    fn controller(
        &self,
        path: Box<dyn Path>,
        inner: Box<dyn crate::control::InnerLoop>,
        (contact_names, laws): (&[String], NamedLaws),
        approach: Option<&crate::drc::approach::ApproachPlan>,
    ) -> Result<DrcController, CellError> {
        if let crate::sim::ControlRate::Period(p) = self.sim.control {
            for (fc, error) in [
                (
                    self.force_filter,
                    CellError::ForceFilter as fn(String) -> CellError,
                ),
                (self.rate_filter, CellError::RateFilter),
            ] {
                if let Some(fc) = fc.filter(|fc| 2.0 * std::f64::consts::PI * fc * p >= 1.0) {
                    return Err(error(format!(
                        "a {fc} Hz cut-off is too high for the control period {p} s (the filter's explicit-Euler step needs 2π·f_c·period < 1)"
                    )));
                }
            }
        }
        let mut drc = DrcController::builder(&self.model, path, inner)
            .start_time(self.path_start)
            .contacts(contact_names)
            .mode(self.mode);
        for (name, law) in laws {
            drc = drc.law(&name, law);
        }
        if let Some(fc) = self.force_filter {
            drc = drc.force_filter(fc);
        }
        drc = drc.rate_filter(self.rate_filter);
        if let Some(t) = &self.torque_limits {
            drc = drc.torque_limits(t.qp, t.path_timing);
        }
        if let crate::sim::ControlRate::Period(p) = self.sim.control {
            drc = drc.control_period(p);
        }
        let period = match self.sim.control {
            crate::sim::ControlRate::Period(p) => Some(p),
            crate::sim::ControlRate::Continuous => None,
        };
        let sampled = |what: &str| {
            period.ok_or_else(|| {
                CellError::Sim {
                    setting: crate::sim::SimSetting::ControlPeriod,
                    reason: format!("{what} runs once per control tick, which needs sampled control (a control period, not \"continuous\")"),
                }
            })
        };
        if let Some(sensing) = &self.sensing {
            drc = drc.force_sensor(sensing.clone(), 1.0 / sampled("a force sensor")?);
        }
        if let Some(rate) = self.torque_rate_limit {
            let period = sampled("the torque-rate limit")?;
            drc = drc.torque_rate_limit(Some(TorqueRateLimit { rate, period }));
        }
        drc = drc.watchdog(self.watchdog);
        if let (Some(plan), Some((_, contact, _))) = (approach, &self.approach) {
            drc = drc.approach(*plan, contact);
        }
        if let Some(search) = self.search.clone() {
            drc = drc.search(search);
        }
        drc.build().map_err(|e| match e {
            DrcError::StartTime(_) => CellError::Path(e.to_string()),
            DrcError::ForceFilter(_) => CellError::ForceFilter(e.to_string()),
            DrcError::RateFilter(_) => CellError::RateFilter(e.to_string()),
            DrcError::TorqueLimits(_) | DrcError::Streaming(_) => {
                CellError::TorqueLimits(e.to_string())
            }
            DrcError::ForceSensor(_) | DrcError::Watchdog { .. } | DrcError::TorqueRate(_) => {
                CellError::Safety(e.to_string())
            }
            // Laws are checked by name and index in `build_laws` first.
            _ => CellError::Mode(e.to_string()),
        })
    }
}

fn check_objects(objects: &[EnvObject]) -> Result<(), CellError> {
    for (i, o) in objects.iter().enumerate() {
        let bad = |field: &'static str, reason: String| CellError::Object {
            object: i,
            name: o.name.clone(),
            field,
            reason,
        };
        for (f, v) in [
            ("stiffness", o.stiffness),
            ("damping", o.damping),
            ("friction", o.friction),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(f, format!("{v} must be finite and non-negative")));
            }
        }
        let pose_finite = o.pose.rotation.iter().all(|x| x.is_finite())
            && o.pose.translation.iter().all(|x| x.is_finite());
        if !pose_finite {
            return Err(bad("position", "position and rpy must be finite".into()));
        }
    }
    Ok(())
}

/// The object a contact error is about, by the name it carries.
fn object_at_fault(objects: &[EnvObject], e: &ContactError) -> Option<usize> {
    let name = match e {
        ContactError::Parameter { object, .. } | ContactError::Field { object, .. } => object,
        ContactError::DuplicateObject(name) => name,
        _ => return None,
    };
    objects.iter().position(|o| &o.name == name)
}

/// Offline IK at evenly spaced points along the path, each seeded with the
/// previous solution.
fn check_workspace(
    model: &Model,
    tool: FrameId,
    q0: &[f64],
    path: &dyn Path,
    controls_orientation: bool,
) -> Result<(), CellError> {
    let mut data = Data::new(model);
    let weight = if controls_orientation {
        WORKSPACE_ORIENTATION_WEIGHT
    } else {
        0.0
    };
    let duration = path.duration();
    let mut seed = q0.to_vec();
    for k in 0..=WORKSPACE_POINTS {
        let l = duration * k as f64 / WORKSPACE_POINTS as f64;
        let g = path.sample(l);
        let target = Se3::new(g.rotation, g.position);
        let opts = IkOptions {
            orientation_weight: weight,
            tolerance: 1e-7,
            max_iter: 300,
        };
        let sol = inverse_kinematics(model, &mut data, tool, &target, &seed, &opts)
            .map_err(|e| CellError::Workspace(e.to_string()))?;
        if sol.residual > WORKSPACE_RESIDUAL {
            return Err(CellError::Workspace(format!(
                "leaves the workspace of '{}': at l = {l:.3} s the point [{:.4}, {:.4}, {:.4}] m cannot be reached (IK residual {:.4})",
                model.frame(tool).name, g.position.x, g.position.y, g.position.z, sol.residual
            )));
        }
        seed = sol.q;
    }
    Ok(())
}

type NamedLaws = Vec<(String, Box<dyn DelayLaw>)>;

fn build_laws(laws: &[(String, LawConfig)], contacts: &[String]) -> Result<NamedLaws, CellError> {
    let mut out: NamedLaws = Vec::new();
    for (i, (contact, cfg)) in laws.iter().enumerate() {
        let bad = |field: &'static str, reason: String| CellError::Law {
            law: i,
            contact: contact.clone(),
            field,
            reason,
        };
        if !contacts.iter().any(|n| n == contact) {
            return Err(bad(
                "contact",
                format!(
                    "no contact named '{contact}' (contacts: {})",
                    contacts.join(", ")
                ),
            ));
        }
        if out.iter().any(|(n, _)| n == contact) {
            return Err(bad(
                "contact",
                format!("two delay laws for contact '{contact}'"),
            ));
        }
        let field = if matches!(cfg, LawConfig::Linear { .. }) {
            "alpha"
        } else {
            "law"
        };
        let law = cfg.build().map_err(|e| bad(field, e.to_string()))?;
        crate::drc::check_law(law.as_ref(), crate::drc::LAW_CHECK_FORCE)
            .map_err(|e| bad("law", e.to_string()))?;
        out.push((contact.clone(), law));
    }
    Ok(out)
}
