//! [`CellBuilder`]: a cell from library objects, with every part checked.

use nalgebra::Vector3;

use super::{AutoMissing, Cell, CellError, CellRule, Fault, OutputSettings, TorqueLimits};
use crate::contact::{ContactError, ContactLinks, ContactModel, EnvObject};
use crate::control::{inverse_kinematics, IkOptions, InnerLoopConfig, OperationalSpaceGains};
use crate::drc::{
    DelayLaw, DelayMode, DrcController, DrcError, ForceSensing, LawConfig, SearchFault,
    SensorFault, TorqueRateLimit, WatchdogSettings,
};
use crate::field::FieldPath;
use crate::model::{FrameId, Model};
use crate::path::Path;
use crate::sim::{SimError, SimSettings, Simulator};
use crate::spatial::Se3;
use crate::{dynamics, Data};

/// How far past a joint's range an initial position may be (rounding in
/// a file's written angles), rad or m.
const RANGE_TOLERANCE: f64 = 1e-9;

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
/// Defaults, each the default of the library type it sets: contacts on
/// every moving link ([`ContactLinks::All`]); the scalar delay of the paper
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
    estimate: Option<crate::drc::ForceEstimation>,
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
            estimate: None,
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

    /// The DRC estimates its force from the measured joint torques
    /// ([`crate::drc::ForceEstimation`]; needs sampled control). The plant
    /// measures them as its [`torque_sensor`](crate::sim::PlantSettings::torque_sensor)
    /// says, or with a perfect link-side sensor when it says nothing.
    pub fn force_estimate(mut self, estimate: crate::drc::ForceEstimation) -> Self {
        self.estimate = Some(estimate);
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
        let initial_q = || FieldPath::key("initial_q").under("robot");
        if q0.len() != nv {
            return Err(CellError::setting(
                initial_q(),
                CellRule::InitialQ {
                    len: q0.len(),
                    joints: self
                        .model
                        .joint_names()
                        .iter()
                        .map(|n| n.to_string())
                        .collect(),
                },
            ));
        }
        if let Some(i) = q0.iter().position(|x| !x.is_finite()) {
            return Err(CellError::setting(
                initial_q().at(i),
                CellRule::NotFinite(q0[i]),
            ));
        }
        // A start outside a joint's URDF range is a start the arm cannot
        // take (its own limits, or the plant's joint stops, would fight
        // it from the first tick).
        let limits = self.model.limits();
        let outside = (0..nv).find(|&i| {
            q0[i] < limits.position_lower[i] - RANGE_TOLERANCE
                || q0[i] > limits.position_upper[i] + RANGE_TOLERANCE
        });
        if let Some(i) = outside {
            return Err(CellError::setting(
                initial_q().at(i),
                CellRule::OutsideRange {
                    joint: self.model.joint_names()[i].to_string(),
                    q: q0[i],
                    range: [limits.position_lower[i], limits.position_upper[i]],
                },
            ));
        }
        let mut data = Data::new(&self.model);
        dynamics::forward_kinematics(&self.model, &mut data, q0)
            .map_err(|e| CellError::setting(initial_q(), e))?;
        dynamics::frame_placement(&self.model, &data, self.tool)
            .map_err(|e| CellError::setting(FieldPath::key("tool").under("robot"), e))
    }

    /// Checks every part and assembles the cell, at rest at the initial
    /// joint positions.
    pub fn build(mut self) -> Result<Cell, CellError> {
        self.tool_start_pose()?;
        super::check_output(&self.output)?;
        let (plant_model, contacts, under_planes) = self.plant_and_contacts()?;
        let contact_names: Vec<String> = contacts.names().iter().map(|n| n.to_string()).collect();
        let unexpected = self.unexpected(&plant_model, &contacts);
        let path = self
            .path
            .take()
            .ok_or_else(|| CellError::setting(FieldPath::key("path"), CellRule::NoPath))?;
        if !self.path_start.is_finite() {
            return Err(CellError::setting(
                FieldPath::key("start_time").under("path"),
                CellRule::NotFinite(self.path_start),
            ));
        }
        // The path inside the workspace first: the approach plans along it.
        if self.check_workspace {
            check_workspace(
                &self.model,
                self.tool,
                &self.initial_q,
                path.as_ref(),
                self.inner.controls_orientation(),
            )?;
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
        let inner = self.built_inner_loop()?;
        if self.auto_rate_filter {
            self.rate_filter = Some(self.chosen_rate_filter(approach.as_ref())?);
        }
        if let Some(plan) = &approach {
            // Without a contact by the band's end, the path holds.
            self.watchdog.no_contact = Some(crate::drc::NoContactSettings {
                band_end: plan.cap.end,
                threshold: plan.touch_threshold,
            });
        }
        let controller = self.controller(
            path,
            inner,
            (&contact_names, laws, &unexpected),
            approach.as_ref(),
        )?;
        let simulator = {
            use crate::control::Controller;
            self.simulator(&plant_model, contacts, controller.command_kind())?
        };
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
            unexpected,
            under_planes,
            torque_limits: self.torque_limits,
            controls_orientation: self.inner.controls_orientation(),
        })
    }

    /// The contacts on links that carry no delay law, by index: on a link
    /// other than the tool's and those of the contacts with a law (frames
    /// by name: a plant's own URDF numbers them its way).
    fn unexpected(&self, plant: &Model, contacts: &ContactModel) -> Vec<usize> {
        let link = |k: usize| {
            contacts
                .contact_frame(k)
                .map(|f| plant.frame(f).name.as_str())
        };
        let names = contacts.names();
        let mut expected = vec![self.model.frame(self.tool).name.as_str()];
        for (contact, _) in &self.laws {
            if let Some(k) = names.iter().position(|n| n == contact) {
                expected.extend(link(k));
            }
        }
        (0..contacts.len())
            .filter(|&k| link(k).is_some_and(|l| !expected.contains(&l)))
            .collect()
    }

    /// The inner loop, built; its gains' errors name `inner.<gain>[i]`.
    fn built_inner_loop(&mut self) -> Result<Box<dyn crate::control::InnerLoop>, CellError> {
        if let (InnerLoopConfig::PositionStream(s), crate::sim::ControlRate::Period(p)) =
            (&mut self.inner, self.sim.control)
        {
            // One target per control tick.
            s.period = p;
        }
        self.inner
            .build(&self.model, self.tool, &self.initial_q)
            .map_err(|e| {
                let field = match &e {
                    // The stream's period is the cell's control period.
                    crate::control::ControlError::Gain { name: "period", .. } => {
                        FieldPath::key("control_period").under("sim")
                    }
                    crate::control::ControlError::Gain { name, index, .. } => {
                        let gain = FieldPath::key(*name).under("inner");
                        match index {
                            Some(i) => gain.at(*i),
                            None => gain,
                        }
                    }
                    _ => FieldPath::key("inner"),
                };
                CellError::setting(field, e)
            })
    }

    /// The plant's model (and geometry, with a URDF of its own) and its
    /// contacts, the tool frame found in it by name.
    fn plant_and_contacts(&self) -> Result<(Model, ContactModel, Vec<[String; 2]>), CellError> {
        let plant_model = self
            .plant
            .0
            .apply(&self.model)
            .map_err(|e| CellError::setting(plant_field(&e), e))?;
        let plant_tool = plant_model
            .frame_id(&self.model.frame(self.tool).name)
            .map_err(|e| CellError::setting(FieldPath::key("urdf").under("plant"), e))?;
        let mut contacts = ContactModel::new(
            &plant_model,
            self.contact_links.shapes(plant_tool),
            self.objects.clone(),
        )
        .map_err(|e| CellError::setting(object_field(&self.objects, &e), e))?;
        let aside = contacts
            .set_aside_under_planes(&plant_model, &self.initial_q)
            .map_err(|e| {
                CellError::setting(
                    FieldPath::key("initial_q").under("robot"),
                    Fault::Dynamics(e),
                )
            })?;
        Ok((plant_model, contacts, aside))
    }

    /// The simulator of the plant, at rest at the initial joint positions.
    fn simulator(
        &self,
        plant_model: &Model,
        contacts: ContactModel,
        command: crate::control::CommandKind,
    ) -> Result<Simulator, CellError> {
        let sim_error = |e: SimError| match e {
            SimError::Setting { name, .. } => CellError::setting(sim_field(name), e),
            other => CellError::Run(other),
        };
        let mut simulator = Simulator::new(plant_model, contacts, self.sim).map_err(sim_error)?;
        let mut plant = self.plant.1.clone();
        if self.estimate.is_some() && plant.torque_sensor.is_none() {
            // The estimate needs measured torques: a perfect link-side sensor.
            plant.torque_sensor = Some(Default::default());
        }
        simulator.set_plant(plant).map_err(sim_error)?;
        simulator.set_sensor(self.sensor).map_err(sim_error)?;
        simulator.check_command(command).map_err(sim_error)?;
        let nv = self.model.nv();
        simulator
            .set_state(0.0, &self.initial_q, &vec![0.0; nv])
            .map_err(|e| {
                CellError::setting(FieldPath::key("initial_q").under("robot"), Fault::Sim(e))
            })?;
        Ok(simulator)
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
        // Only the tool's clearance is asked of it.
        let planned_surface = ContactModel::new(
            &self.model,
            crate::contact::RobotShapes::Tool(self.tool),
            vec![planned.clone()],
        )
        .map_err(|e| CellError::setting(approach_field(), ApproachError::Surface(e)))?;
        let (_, law) = laws
            .iter()
            .find(|(name, _)| name == contact)
            .ok_or_else(|| {
                CellError::setting(approach_field(), ApproachError::NoLaw(contact.clone()))
            })?;
        let plan = crate::drc::approach::plan(
            &self.model,
            self.tool,
            &self.initial_q,
            path,
            &planned_surface,
            law.as_ref(),
            settings,
        )
        .map_err(|e| {
            let field = match &e {
                ApproachError::Setting { name, .. } => approach_field().then(*name),
                _ => approach_field(),
            };
            CellError::setting(field, e)
        })?
        .map(|p| {
            let n = Vector3::from(p.normal);
            // A position-streaming inner loop is the arm's own servo:
            // `τ = M (gain (q_s − q) + …)`, so along the normal its
            // stiffness is the effective mass times its gain (the gain a
            // servoJ-like call is given).
            let stiffness = self
                .inner
                .normal_stiffness(p.effective_mass, &n)
                .or_else(|| self.plant.1.servo.map(|s| p.effective_mass * s.gain));
            p.with_servo_stiffness(stiffness.unwrap_or(f64::NAN))
        });
        Ok(plan)
    }

    /// The DRC of the cell: its laws by contact name, mode, force filter
    /// and torque limits.
    fn controller(
        &self,
        path: Box<dyn Path>,
        inner: Box<dyn crate::control::InnerLoop>,
        (contact_names, laws, unexpected): (&[String], NamedLaws, &[usize]),
        approach: Option<&crate::drc::approach::ApproachPlan>,
    ) -> Result<DrcController, CellError> {
        let mut drc = DrcController::builder(&self.model, path, inner)
            .start_time(self.path_start)
            .contacts(contact_names)
            .unexpected_contacts(
                unexpected
                    .iter()
                    .map(|&k| contact_names[k].clone())
                    .collect(),
            )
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
        let sampled = |what: &'static str| {
            period.ok_or_else(|| {
                CellError::setting(
                    FieldPath::key("control_period").under("sim"),
                    CellRule::NeedsSampledControl(what),
                )
            })
        };
        if let Some(sensing) = &self.sensing {
            drc = drc.force_sensor(sensing.clone(), 1.0 / sampled("a force sensor")?);
        }
        if let Some(estimate) = &self.estimate {
            drc = drc.force_estimate(estimate.clone(), 1.0 / sampled("a force estimate")?);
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
        drc.build().map_err(|e| {
            let field = self.drc_field(&e);
            CellError::setting(field, self.drc_fault(e, approach))
        })
    }

    /// A [`DrcError`] as the cell's fault: a cut-off that `"auto"` chose and
    /// the DRC's builder found too high for the period says where it came
    /// from.
    fn drc_fault(
        &self,
        e: DrcError,
        approach: Option<&crate::drc::approach::ApproachPlan>,
    ) -> Fault {
        match e {
            DrcError::RateFilter(crate::drc::CutOff::TooHigh { hz, period })
                if self.auto_rate_filter =>
            {
                Fault::Rule(CellRule::AutoTooHigh {
                    hz,
                    rate: approach
                        .and_then(|a| a.force_loop_rate())
                        .unwrap_or(f64::NAN),
                    period,
                })
            }
            other => Fault::from_drc(other),
        }
    }

    /// Where a [`DrcError`]'s setting sits in the cell's description.
    fn drc_field(&self, e: &DrcError) -> FieldPath {
        let drc = |key: &'static str| FieldPath::key(key).under("drc");
        let law = |name: &str| match self.laws.iter().position(|(n, _)| n == name) {
            Some(i) => FieldPath::root().under_index("law", i).under("drc"),
            None => drc("law"),
        };
        match e {
            DrcError::StartTime(_) => FieldPath::key("start_time").under("path"),
            DrcError::UnknownContact { name, .. } => law(name).then("contact"),
            DrcError::DuplicateLaw(name) => {
                // The second law for the contact is the one at fault.
                let i = self
                    .laws
                    .iter()
                    .enumerate()
                    .filter(|(_, (n, _))| n == name)
                    .nth(1)
                    .map_or(0, |(i, _)| i);
                FieldPath::key("contact").under_index("law", i).under("drc")
            }
            DrcError::Law { contact, .. } => law(contact),
            DrcError::Normal(_) => drc("normal"),
            DrcError::SurfaceNormal => drc("mode"),
            DrcError::ForceFilter(_) => drc("force_filter"),
            DrcError::RateFilter(_) => drc("rate_filter"),
            DrcError::ForceSensor(f) => FieldPath::key(match f {
                SensorFault::UnknownContact(_) => "contact",
                SensorFault::Frame(_) => "frame",
                _ => return drc("sensor"),
            })
            .under_path(&drc("sensor")),
            DrcError::ForceEstimate(f) => FieldPath::key(match f {
                crate::drc::EstimateFault::UnknownContact(_) => "contact",
                crate::drc::EstimateFault::Frame(_) => "frame",
                crate::drc::EstimateFault::TareSpeed(_) => "tare_speed",
                crate::drc::EstimateFault::Observer(o) => match o {
                    crate::force_estimate::ObserverError::Gain { .. } => "gain",
                    crate::force_estimate::ObserverError::Friction { .. } => "friction",
                    _ => return drc("force_estimate"),
                },
                _ => return drc("force_estimate"),
            })
            .under_path(&drc("force_estimate")),
            DrcError::Search(f) => FieldPath::key(match f {
                SearchFault::NotPositive { name, .. } => name,
                SearchFault::Axis => "axis",
                _ => "contacts",
            })
            .under_path(&drc("search")),
            DrcError::Watchdog { name, .. } => FieldPath::key(*name).under("watchdog").under("drc"),
            DrcError::TorqueRate { .. } => drc("torque_rate_limit"),
            DrcError::Streaming(crate::drc::NeedsTorque::TorqueRate) => drc("torque_rate_limit"),
            DrcError::Streaming(_) => FieldPath::key("enable").under("qp"),
            DrcError::TorqueLimits(q) => qp_field(q),
        }
    }

    /// The cut-off `rate_filter = "auto"` chooses, Hz.
    fn chosen_rate_filter(
        &self,
        approach: Option<&crate::drc::approach::ApproachPlan>,
    ) -> Result<f64, CellError> {
        let field = || FieldPath::key("rate_filter").under("drc");
        let missing = |m: AutoMissing| CellError::setting(field(), CellRule::AutoUnavailable(m));
        let Some(plan) = approach else {
            return Err(missing(AutoMissing::Approach));
        };
        // Whether the period allows it, the DRC's builder checks
        // (`drc_fault` says that "auto" chose it).
        plan.auto_rate_filter().ok_or_else(|| {
            missing(if !plan.settings.regulate {
                AutoMissing::Regulation
            } else if matches!(self.inner, InnerLoopConfig::PositionStream(_)) {
                AutoMissing::StreamStiffness
            } else {
                AutoMissing::Stiffness
            })
        })
    }
}

/// Where the setting of a [`QpError`](crate::qp::QpError) sits: the
/// `[qp]` table's key (its joint-limit settings flat, `joint_limit_margin`;
/// the deadline as `time_limit`), the control period for the bounds' need
/// of one, `qp` itself else.
fn qp_field(e: &crate::qp::QpError) -> FieldPath {
    use crate::qp::{QpError, QpField};
    if matches!(e, QpError::NeedsPeriod) {
        return FieldPath::key("control_period").under("sim");
    }
    let key = match e.field() {
        Some(QpField::Regularization) => "regularization",
        Some(QpField::MaxIter) => "max_iter",
        Some(QpField::Deadline) => "time_limit",
        Some(QpField::Tolerance) => "tolerance",
        Some(QpField::PathRateChangeLimit) => "path_rate_change_limit",
        Some(QpField::JointAccelerationLimit) => "joint_acceleration_limit",
        Some(QpField::JointLimitMargin) => "joint_limit_margin",
        Some(QpField::JointLimitAcceleration) => "joint_limit_acceleration",
        _ => return FieldPath::key("qp"),
    };
    FieldPath::key(key).under("qp")
}

/// Where a plant model's error sits in the cell's description.
fn plant_field(e: &crate::sim::PlantModelError) -> FieldPath {
    match e.field() {
        Some(f) => FieldPath::key(f).under("plant"),
        None => FieldPath::key("plant"),
    }
}

/// `drc.approach`.
fn approach_field() -> FieldPath {
    FieldPath::key("approach").under("drc")
}

/// Where a simulator setting sits in the cell's description.
fn sim_field(setting: crate::sim::SimSetting) -> FieldPath {
    use crate::sim::SimSetting;
    match setting {
        SimSetting::Dt => FieldPath::key("dt").under("sim"),
        SimSetting::Duration => FieldPath::key("duration").under("sim"),
        SimSetting::MaxOmegaH => FieldPath::key("max_omega_h").under("sim"),
        SimSetting::MaxSubsteps => FieldPath::key("max_substeps").under("sim"),
        SimSetting::InitialState => FieldPath::key("initial_q").under("robot"),
        SimSetting::Plant(field) => FieldPath::key(field).under("plant"),
        SimSetting::Sensor(field) => FieldPath::key(field).under("sensor"),
        _ => FieldPath::key("control_period").under("sim"),
    }
}

/// Where a contact model's error sits: the object it names
/// (`environment[i]`, and the field where it names one), else `environment`.
fn object_field(objects: &[EnvObject], e: &ContactError) -> FieldPath {
    use crate::contact::{BoreFault, ObjectFault};
    let (name, field) = match e {
        ContactError::Object {
            object,
            field,
            fault,
        } => {
            // A shape's fault names the shape's own setting.
            let field = match fault {
                // The file writes the box's full size along the same axis.
                ObjectFault::HalfExtent { axis, .. } => {
                    FieldPath::key("size").at(*axis).under(*field)
                }
                ObjectFault::NotPositive { name, .. }
                | ObjectFault::Bore(BoreFault::NotPositive { name, .. }) => {
                    FieldPath::key(*name).under(*field)
                }
                ObjectFault::Bore(BoreFault::Chamfer(_)) => FieldPath::key("chamfer").under(*field),
                ObjectFault::Bore(BoreFault::Outer { .. }) => {
                    FieldPath::key("outer_radius").under(*field)
                }
                ObjectFault::Normal => FieldPath::key("normal").under(*field),
                // The start, unless it is a start and the end comes before it.
                ObjectFault::Window(a, _) if !(a.is_finite() || *a == f64::NEG_INFINITY) => {
                    FieldPath::key(*field).at(0)
                }
                ObjectFault::Window(..) => FieldPath::key(*field).at(1),
                _ => FieldPath::key(*field),
            };
            (object, field)
        }
        ContactError::DuplicateObject(name) => (name, FieldPath::key("name")),
        _ => return FieldPath::key("environment"),
    };
    match objects.iter().position(|o| &o.name == name) {
        Some(i) => field.under_index("environment", i),
        None => FieldPath::key("environment"),
    }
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
            .map_err(|e| CellError::setting(FieldPath::key("path"), e))?;
        if sol.residual > WORKSPACE_RESIDUAL {
            return Err(CellError::setting(
                FieldPath::key("path"),
                CellRule::Unreachable {
                    frame: model.frame(tool).name.clone(),
                    l,
                    point: g.position.into(),
                    residual: sol.residual,
                },
            ));
        }
        seed = sol.q;
    }
    Ok(())
}

type NamedLaws = Vec<(String, Box<dyn DelayLaw>)>;

/// The laws by contact name, built from their settings and checked: the
/// names against the cell's contacts, and each law by [`check_law`]. The
/// approach plans with one of them before the DRC's builder (which checks
/// the same for its own callers) sees them, so the cell checks first, and
/// only one of the two can report.
///
/// [`check_law`]: crate::drc::check_law
fn build_laws(laws: &[(String, LawConfig)], contacts: &[String]) -> Result<NamedLaws, CellError> {
    let mut out: NamedLaws = Vec::new();
    for (i, (contact, cfg)) in laws.iter().enumerate() {
        let at = FieldPath::root().under_index("law", i).under("drc");
        crate::drc::find_contact(contacts, contact).map_err(|u| {
            CellError::setting(at.clone().then("contact"), CellRule::UnknownContact(u))
        })?;
        if out.iter().any(|(n, _)| n == contact) {
            return Err(CellError::setting(
                at.then("contact"),
                CellRule::DuplicateLaw(contact.clone()),
            ));
        }
        let built = cfg.build().map_err(|e| {
            let field = if matches!(cfg, LawConfig::Linear { .. }) {
                at.clone().then("alpha")
            } else {
                at.clone()
            };
            CellError::setting(field, e)
        })?;
        crate::drc::check_law(built.as_ref(), crate::drc::LAW_CHECK_FORCE)
            .map_err(|e| CellError::setting(at, e))?;
        out.push((contact.clone(), built));
    }
    Ok(out)
}
