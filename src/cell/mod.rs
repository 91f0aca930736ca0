//! A **cell**: one robot with its tool, the environment it touches, the
//! path, the delay laws, the inner loop, the torque limits, the simulator
//! and the output settings, assembled once and then run, changed and run
//! again.
//!
//! [`CellBuilder`] assembles a [`Cell`] from library objects (no TOML);
//! scenario files ([`crate::scenario`]) are a thin layer that turns a
//! file into a builder. Everything `delayref run`, `stability`, `sweep`
//! and `paper` do goes through a `Cell`.
//!
//! A `Cell` is `Clone`: analyses copy a built cell and change one field
//! (α, a stiffness) instead of rebuilding from text, so a sweep never parses
//! a URDF or solves the workspace IK again. A run always starts from the
//! initial state ([`Cell::reset`]): the same cell run twice gives the same
//! signals, bit for bit, as long as the torque QP's deadline is
//! [`Deadline::Iterations`](crate::qp::Deadline) (the default).

mod builder;
mod error;
mod output;
#[cfg(feature = "progress")]
mod progress;
mod summary;

use crate::field::FieldPath;
pub use builder::CellBuilder;
pub use error::{AutoMissing, CellError, CellRule, Fault};
pub use output::{write_plots, OutputError, OutputSettings, RunOutput};
#[cfg(feature = "progress")]
pub use progress::Progress;
pub use summary::{
    ContactSummary, HoldSummary, JointStopSummary, NumericsSummary, PadSummary, SafetySummary,
    SearchSummary, Summary, SummaryContext, SummaryObserver, UnexpectedContact, UnresolvedMesh,
};

use nalgebra::Vector3;

use crate::drc::{DrcController, LawConfig};
use crate::model::{FrameId, Model};
use crate::qp::QpSettings;
use crate::sim::{ControlRate, Observer, Recorder, Simulator};

/// Torque limits enforced by the QP inside the DRC
/// ([`DrcBuilder::torque_limits`](crate::drc::DrcBuilder::torque_limits)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TorqueLimits {
    /// The QP's settings.
    pub qp: QpSettings,
    /// Torque-aware path timing: the path slows where the limits bind.
    pub path_timing: bool,
}

/// A built cell, ready to run. See the [module docs](self).
#[derive(Clone, Debug)]
pub struct Cell {
    model: Model,
    tool: FrameId,
    simulator: Simulator,
    controller: DrcController,
    contact_names: Vec<String>,
    laws: Vec<(String, LawConfig)>,
    path_samples: Vec<Vector3<f64>>,
    path_duration: f64,
    path_start: f64,
    initial_q: Vec<f64>,
    output: OutputSettings,
    approach: Option<crate::drc::approach::ApproachPlan>,
    auto_rate_filter: bool,
    /// The contacts on links with no delay law, by index (unexpected).
    unexpected: Vec<usize>,
    /// The pairs set aside: links under a plane at the start
    /// ([`ContactModel::set_aside_under_planes`](crate::contact::ContactModel::set_aside_under_planes)).
    under_planes: Vec<[String; 2]>,
    /// The torque limits, if the DRC enforces them.
    torque_limits: Option<TorqueLimits>,
    /// Whether the inner loop tracks the reference orientation.
    controls_orientation: bool,
}

impl Cell {
    /// Whether the rate filter's cut-off was chosen from the approach
    /// ([`CellBuilder::auto_rate_filter`](crate::cell::CellBuilder::auto_rate_filter)).
    pub fn rate_filter_auto(&self) -> bool {
        self.auto_rate_filter
    }

    /// The approach plan, when the cell slows its approach
    /// ([`CellBuilder::approach`](crate::cell::CellBuilder::approach)).
    pub fn approach(&self) -> Option<&crate::drc::approach::ApproachPlan> {
        self.approach.as_ref()
    }

    /// The torque limits the DRC enforces, if any
    /// ([`CellBuilder::torque_limits`](crate::cell::CellBuilder::torque_limits)).
    pub fn torque_limits(&self) -> Option<&TorqueLimits> {
        self.torque_limits.as_ref()
    }

    /// Whether the inner loop tracks the reference orientation
    /// ([`InnerLoopConfig::controls_orientation`](crate::control::InnerLoopConfig::controls_orientation)).
    pub fn controls_orientation(&self) -> bool {
        self.controls_orientation
    }

    /// The robot model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The tool frame.
    pub fn tool(&self) -> FrameId {
        self.tool
    }

    /// The simulator (its state is that of the last run, or the initial one).
    pub fn simulator(&self) -> &Simulator {
        &self.simulator
    }

    /// The simulator, for stepping by hand.
    pub fn simulator_mut(&mut self) -> &mut Simulator {
        &mut self.simulator
    }

    /// The DRC controller.
    pub fn controller(&self) -> &DrcController {
        &self.controller
    }

    /// The DRC controller, mutably.
    pub fn controller_mut(&mut self) -> &mut DrcController {
        &mut self.controller
    }

    /// Both at once, for [`Simulator::run`] or [`Simulator::step`].
    pub fn parts_mut(&mut self) -> (&mut Simulator, &mut DrcController) {
        (&mut self.simulator, &mut self.controller)
    }

    /// Contact names, in index order.
    pub fn contact_names(&self) -> &[String] {
        &self.contact_names
    }

    /// The delay laws by contact name, in the order given.
    pub fn laws(&self) -> &[(String, LawConfig)] {
        &self.laws
    }

    /// The path geometry sampled densely (2001 points), m.
    pub fn path_samples(&self) -> &[Vector3<f64>] {
        &self.path_samples
    }

    /// `l_f`, s.
    pub fn path_duration(&self) -> f64 {
        self.path_duration
    }

    /// Path start time `t₀`, s.
    pub fn path_start(&self) -> f64 {
        self.path_start
    }

    /// Initial joint positions.
    pub fn initial_q(&self) -> &[f64] {
        &self.initial_q
    }

    /// The output settings.
    pub fn output(&self) -> &OutputSettings {
        &self.output
    }

    /// Changes the output settings, after checking them.
    pub fn set_output(&mut self, output: OutputSettings) -> Result<(), CellError> {
        check_output(&output)?;
        self.output = output;
        Ok(())
    }

    /// Whether the delay is directional (polishing).
    pub fn directional(&self) -> bool {
        matches!(
            self.controller.mode(),
            crate::drc::DelayMode::Directional { .. } | crate::drc::DelayMode::SurfaceNormal
        )
    }

    /// What a [`SummaryObserver`] needs to know about the cell.
    pub fn summary_context(&self) -> SummaryContext<'_> {
        SummaryContext {
            contact_names: &self.contact_names,
            nv: self.model.nv(),
            path_duration: self.path_duration,
            path_start: self.path_start,
            directional: self.directional(),
            path_samples: &self.path_samples,
            search: self.controller.spiral_search().is_some(),
            unexpected: &self.unexpected,
        }
    }

    /// Back to the initial state: the robot at rest at the initial joint
    /// positions at t = 0, the controller as built (its QP statistics
    /// cleared), friction not frozen.
    pub fn reset(&mut self) -> Result<(), CellError> {
        let nv = self.model.nv();
        self.simulator
            .set_state(0.0, &self.initial_q, &vec![0.0; nv])
            .map_err(CellError::Run)?;
        self.simulator.contacts_mut().unfreeze_friction();
        self.controller.reset();
        Ok(())
    }

    /// Controller evaluated inside every integrator stage (the loop the
    /// stability analysis linearises), instead of sampled.
    pub fn with_continuous_control(mut self) -> Self {
        self.set_continuous_control();
        self
    }

    /// In place: see [`with_continuous_control`](Self::with_continuous_control).
    pub fn set_continuous_control(&mut self) {
        // Continuous control is valid at any dt.
        let _ = self.simulator.set_control_rate(ControlRate::Continuous);
    }

    fn law_index(&self, contact: &str) -> Result<usize, CellError> {
        self.laws
            .iter()
            .position(|(n, _)| n == contact)
            .ok_or_else(|| CellError::UnknownName {
                what: "contact with a delay law",
                name: contact.to_string(),
                known: self.laws.iter().map(|(n, _)| n.clone()).collect(),
            })
    }

    /// Sets α of the law of `contact`, 1/(N·s).
    pub fn set_alpha(&mut self, contact: &str, alpha: f64) -> Result<(), CellError> {
        let i = self.law_index(contact)?;
        self.replace_law(i, self.laws[i].1.with_alpha(alpha))
    }

    /// Multiplies every law's α by `factor`.
    pub fn scale_alphas(&mut self, factor: f64) -> Result<(), CellError> {
        for i in 0..self.laws.len() {
            let a = self.laws[i].1.alpha();
            self.replace_law(i, self.laws[i].1.with_alpha(a * factor))?;
        }
        Ok(())
    }

    fn replace_law(&mut self, i: usize, cfg: LawConfig) -> Result<(), CellError> {
        let contact = &self.laws[i].0;
        let alpha = FieldPath::key("alpha").under_index("law", i).under("drc");
        let law = cfg
            .build()
            .map_err(|e| CellError::setting(alpha.clone(), e))?;
        let unknown = || CellError::UnknownName {
            what: "contact",
            name: contact.clone(),
            known: self.contact_names.clone(),
        };
        let index = self
            .contact_names
            .iter()
            .position(|n| n == contact)
            .ok_or_else(unknown)?;
        self.controller
            .set_law(index, Some(law))
            .map_err(|e| match e {
                crate::drc::SetLawError::Law(e) => CellError::setting(alpha, e),
                _ => unknown(),
            })?;
        self.laws[i].1 = cfg;
        Ok(())
    }

    /// Sets the contact stiffness of the environment object `object`, N/m.
    pub fn set_stiffness(&mut self, object: &str, stiffness: f64) -> Result<(), CellError> {
        let contacts = self.simulator.contacts_mut();
        let i = contacts
            .object_index(object)
            .ok_or_else(|| CellError::UnknownName {
                what: "environment object",
                name: object.to_string(),
                known: contacts.objects().iter().map(|o| o.name.clone()).collect(),
            })?;
        contacts.set_stiffness(i, stiffness).map_err(|e| {
            CellError::setting(FieldPath::key("stiffness").under_index("environment", i), e)
        })
    }

    /// The contacts set aside because their link was under a plane at the
    /// start, as (link, object): on its other side, not in it.
    pub fn contacts_under_planes(&self) -> &[[String; 2]] {
        &self.under_planes
    }

    /// The contacts a run records (`signals.csv`'s `F_`/`depth_` columns)
    /// and summarises by name, with their indices: every contact but the
    /// unexpected ones, which `summary.json` lists apart
    /// ([`Summary::unexpected_contacts`]) only if they touched.
    pub fn expected_contacts(&self) -> Vec<(usize, &str)> {
        self.contact_names
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.unexpected.contains(k))
            .map(|(k, n)| (k, n.as_str()))
            .collect()
    }

    /// Runs the configured duration from the initial state, recording at
    /// the output settings' rate; the summary is taken from every tick.
    pub fn run(&mut self) -> Result<RunOutput, CellError> {
        self.run_observed(&mut ())
    }

    /// [`run`](Self::run), also showing every tick to `observer`.
    pub fn run_observed(&mut self, observer: &mut dyn Observer) -> Result<RunOutput, CellError> {
        let mut recorder = Recorder::of_contacts(self.model.nv(), &self.expected_contacts())
            .with_decimation(self.output.record_every)
            .with_signals(&self.output.signals);
        let summary = self.run_into(&mut Tee(&mut recorder, observer))?;
        Ok(RunOutput {
            recorder,
            summary,
            joint_names: self
                .model
                .joint_names()
                .iter()
                .map(|n| n.to_string())
                .collect(),
        })
    }

    /// Runs from the initial state and returns only the summary (nothing
    /// is recorded): the cheap run for sweeps and studies.
    pub fn summary(&mut self) -> Result<Summary, CellError> {
        self.run_into(&mut ())
    }

    /// [`summary`](Self::summary) with `observer` shown every tick
    /// (nothing is recorded): a study's own measures beside the summary.
    pub fn summary_observed(&mut self, observer: &mut dyn Observer) -> Result<Summary, CellError> {
        self.run_into(observer)
    }

    fn run_into(&mut self, observer: &mut dyn Observer) -> Result<Summary, CellError> {
        self.reset()?;
        let mut stats = SummaryObserver::new(&self.summary_context());
        self.simulator
            .run(&mut self.controller, &mut Tee(&mut stats, observer))?;
        let safety = self.controller.has_safety().then(|| {
            let limited = self.controller.torque_rate_limit().is_some();
            stats.safety(&self.controller.safety(), limited)
        });
        let mut summary = stats.finish(&self.summary_context());
        summary.qp = self.controller.qp_stats();
        summary.safety = safety;
        summary.numerics = Some(summary::NumericsSummary::new(&self.simulator));
        summary.approach = self.approach;
        summary.unresolved_meshes = summary::UnresolvedMesh::of(&self.model);
        summary.under_planes = self
            .under_planes
            .iter()
            .map(|[link, object]| format!("{link}/{object}"))
            .collect();
        let hits = self.simulator.stop_hits();
        for (name, (count, first)) in self
            .model
            .joint_names()
            .iter()
            .zip(hits.count.iter().zip(&hits.first))
        {
            if let (true, Some(first)) = (*count > 0, first) {
                summary.joint_stops.insert(
                    name.to_string(),
                    JointStopSummary {
                        hits: *count,
                        first: *first,
                    },
                );
            }
        }
        Ok(summary)
    }

    /// The DRC delay `T` in the simulator's state (s).
    pub fn delay(&self) -> Option<f64> {
        let d = self.controller.delay_state();
        self.simulator.controller_state().get(d.index).copied()
    }
}

/// Shows every sample to two observers.
pub struct Tee<'a>(pub &'a mut dyn Observer, pub &'a mut dyn Observer);

impl Observer for Tee<'_> {
    fn observe(&mut self, s: &crate::sim::SimSample) {
        self.0.observe(s);
        self.1.observe(s);
    }
    fn finish(&mut self) {
        self.0.finish();
        self.1.finish();
    }
}

/// [`OutputSettings::check`], its error at `output.signals[i]`.
pub(crate) fn check_output(output: &OutputSettings) -> Result<(), CellError> {
    output
        .check()
        .map_err(|(i, e)| CellError::setting(FieldPath::key("signals").at(i).under("output"), e))
}
