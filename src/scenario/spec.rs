//! The scenario file schema (TOML). Every field is documented in
//! `scenarios/README.md`; unknown fields are errors.
//!
//! Options are typed (serde enums), and every default comes from the
//! library's own settings type (`SimSettings::default()`,
//! `QpSettings::default()`, the gains' `Default`s, `OutputSettings`),
//! never from a second copy here. The schema is also `Serialize`, so a
//! field can be read back by its dotted path ([`Scenario::get`](super::Scenario::get)).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::cell::OutputSettings;
use crate::contact::ContactLinks;
use crate::drc::LawConfig;
use crate::sim::Integrator;

/// A whole scenario file.
///
/// The file itself: the one typed description of a cell that `--set`,
/// samples and Python edit in memory ([`Scenario`](super::Scenario)). Its
/// parts below are file types only where the file says something the
/// library's types do not (a name to resolve, a keyword, a default taken
/// from another field); each says which.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The robot.
    pub robot: RobotSpec,
    /// Environment objects.
    #[serde(default)]
    pub environment: Vec<ObjectSpec>,
    /// Holes made of walls (each expands to five objects).
    #[serde(default)]
    pub hole: Vec<HoleSpec>,
    /// The path.
    pub path: PathSpec,
    /// The delay.
    pub drc: DrcSpec,
    /// The inner loop.
    pub inner: InnerSpec,
    /// Torque limits.
    #[serde(default)]
    pub limits: Option<LimitsSpec>,
    /// The torque-limiting QP.
    #[serde(default)]
    pub qp: Option<QpSpec>,
    /// Simulation settings.
    #[serde(default)]
    pub sim: Option<SimSpec>,
    /// The plant where it differs from the controller's model.
    #[serde(default)]
    pub plant: Option<PlantSpec>,
    /// A tool at the robot's tool frame, whatever the URDF has there.
    #[serde(default)]
    pub tool: Option<ToolSpec>,
    /// `[sensor]`.
    #[serde(default)]
    pub sensor: Option<SensorSpec>,
    /// Outputs.
    #[serde(default)]
    pub output: OutputSettings,
    /// The plan check's settings (`delayref check`).
    #[serde(default)]
    pub check: crate::plan_check::CheckSettings,
    /// The ROS 2 node's topics and watchdog (`delayref ros2`), when the
    /// file sets them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ros2: Option<super::ros2::Ros2Settings>,
}

/// `[robot]`.
///
/// File form: a URDF *path* and frame *names*, resolved when the cell is
/// built (the library takes a loaded `Model` and a `FrameId`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF path, relative to the scenario file's folder.
    pub urdf: String,
    /// End-effector (tool) link.
    pub tool: String,
    /// Joints to lock, `{ name = value }`.
    #[serde(default)]
    pub lock: std::collections::BTreeMap<String, f64>,
    /// Initial joint positions (joint order after locking).
    pub initial_q: Vec<f64>,
    /// `"all"` (every moving link's shapes, the default) or `"tool"` (the
    /// tool link's only).
    #[serde(default)]
    pub contact_links: ContactLinks,
    /// ROS packages by name, `{ NAME = "dir" }`, each dir relative to the
    /// scenario's folder: where `package://NAME/…` meshes are looked for
    /// first, before `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH`
    /// ([`crate::model::package`]).
    #[serde(default)]
    pub packages: std::collections::BTreeMap<String, String>,
    /// A mesh that is not found is an error, not a warning (default false).
    #[serde(default)]
    pub require_meshes: bool,
    /// Link pairs allowed to touch (MoveIt's SRDF `disable_collisions`):
    /// the plan check does not report them. Adjacent links are never
    /// checked. Default: the bundled robot's list (`robots::Robot`), for a
    /// robot of `robots/`, and none for another.
    #[serde(default)]
    pub allowed_collisions: Option<Vec<[String; 2]>>,
}

/// A shape in `[[environment]]`.
///
/// File form: full box sizes and mesh *files* (the contact model takes half
/// extents and a loaded mesh).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// Half-space with outward normal (object frame).
    Plane {
        /// Outward normal.
        normal: [f64; 3],
    },
    /// Box.
    Box {
        /// Full size, m.
        size: [f64; 3],
    },
    /// Sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// Cylinder along the object's z.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Length, m.
        length: f64,
    },
    /// A triangle mesh from an STL or OBJ file.
    Mesh {
        /// The file, relative to the scenario's folder.
        file: String,
        /// Units to metres: one factor or one per axis (default 1; a mesh
        /// in mm takes 0.001).
        #[serde(default)]
        scale: Option<GainSpec>,
        /// A closed surface bounding a solid (default true); false: a
        /// one-sided sheet.
        #[serde(default)]
        solid: Option<bool>,
    },
    /// A chamfered round bore ([`crate::contact::Bore`]); the object's
    /// position is the mouth's centre and its z points out of the bore.
    Bore {
        /// Bore radius, m.
        radius: f64,
        /// Depth below the top face, m.
        depth: f64,
        /// 45° chamfer width, m (0: a sharp mouth).
        #[serde(default)]
        chamfer: f64,
        /// The block's outer radius, m (default: 2 cm beyond the chamfer).
        #[serde(default)]
        outer_radius: Option<f64>,
    },
}

/// `[[environment]]`.
///
/// File form: a pose as `position` and `rpy` (the library takes an `Se3`),
/// and an `active` window of two numbers.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Name (contacts with the tool carry it).
    pub name: String,
    /// Shape.
    pub shape: ShapeSpec,
    /// Position, m (world).
    #[serde(default)]
    pub position: [f64; 3],
    /// Orientation, roll-pitch-yaw, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N·s/m.
    #[serde(default)]
    pub damping: f64,
    /// Coulomb friction coefficient (kinetic, where there is stiction).
    #[serde(default)]
    pub friction: f64,
    /// Static friction coefficient `μ_s ≥ friction`: set, the object's
    /// point contacts stick (a bristle as stiff as the normal,
    /// `contact::stiction`) instead of the regularised Coulomb law. A
    /// bore always sticks (default `μ_s = friction`).
    #[serde(default)]
    pub static_friction: Option<f64>,
    /// `[start, end]` s, when the object exists.
    #[serde(default)]
    pub active: Option<[f64; 2]>,
}

/// `[[hole]]`.
///
/// File form: one table that expands to five wall objects; the library has
/// no hole type.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HoleSpec {
    /// Name prefix of its five objects.
    pub name: String,
    /// Centre of the opening, m.
    pub entry: [f64; 3],
    /// Orientation of the hole frame (z out of the hole), rpy rad.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Half the clear width, m.
    pub half_width: f64,
    /// Depth, m.
    pub depth: f64,
    /// Wall thickness, m.
    #[serde(default = "default_wall")]
    pub thickness: f64,
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N·s/m.
    #[serde(default)]
    pub damping: f64,
    /// Friction coefficient.
    #[serde(default)]
    pub friction: f64,
}

fn default_wall() -> f64 {
    0.01
}

/// A point: coordinates, or `"tool"` for the tool's initial position.
///
/// File form: the keyword `"tool"`, resolved at the start pose.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(untagged, expecting = "a point: [x, y, z] in m, or \"tool\"")]
pub enum PointSpec {
    /// World coordinates, m.
    At([f64; 3]),
    /// A named point.
    Named(NamedPoint),
}

/// The points a path can name.
///
/// File form: the keyword itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NamedPoint {
    /// The tool's position at the initial joint positions.
    Tool,
}

/// `[path.timing]`.
///
/// File form: a tagged table; the library's timing laws are constructors
/// that check their arguments.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TimingSpec {
    /// Constant speed over `duration` s.
    Constant {
        /// s.
        duration: f64,
    },
    /// Minimum jerk over `duration` s.
    MinJerk {
        /// s.
        duration: f64,
    },
    /// Trapezoidal velocity.
    Trapezoidal {
        /// m/s.
        v_max: f64,
        /// m/s².
        a_max: f64,
    },
}

/// `[path]`.
///
/// File form: points that may name the tool's start, surfaces that name
/// objects; the library's paths are built from resolved geometry.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSpec {
    /// A straight line.
    Line {
        /// Start.
        start: PointSpec,
        /// End.
        end: PointSpec,
        /// Timing.
        timing: TimingSpec,
        /// End orientation (rpy); default: the start orientation.
        #[serde(default)]
        end_rpy: Option<[f64; 3]>,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// Lines through waypoints with blended corners.
    Polyline {
        /// Waypoints (the first may be `"tool"`).
        waypoints: Vec<PointSpec>,
        /// Corner blend radius, m.
        #[serde(default)]
        blend_radius: f64,
        /// Timing.
        timing: TimingSpec,
        /// End orientation (rpy).
        #[serde(default)]
        end_rpy: Option<[f64; 3]>,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// A circular arc.
    Arc {
        /// Centre.
        center: [f64; 3],
        /// Axis (right-handed sweep).
        axis: [f64; 3],
        /// Start point.
        start: PointSpec,
        /// Swept angle, rad.
        angle: f64,
        /// Timing.
        timing: TimingSpec,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// A boustrophedon raster, reached from the tool by an approach.
    Raster {
        /// First corner of the patch (on the path plane), m.
        origin: [f64; 3],
        /// Pass direction.
        u: [f64; 3],
        /// Step direction.
        v: [f64; 3],
        /// Pass length, m.
        width: f64,
        /// Patch size along v, m.
        height: f64,
        /// Distance between passes, m.
        spacing: f64,
        /// Approach from the tool's start via a point this far above the origin along u×v (m); 0: no approach.
        #[serde(default)]
        approach_height: f64,
        /// Timing.
        timing: TimingSpec,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// A raster on a curved surface, planned in its coordinates (`u` and
    /// `v` arc lengths on it, `h` the height along its normal) with the tool
    /// axis along the local normal.
    SurfaceRaster {
        /// The surface.
        surface: SurfaceSpec,
        /// The patch's first corner, `[u, v]` (m of arc on the surface).
        origin: [f64; 2],
        /// Pass length along `u`, m.
        width: f64,
        /// Patch size along `v`, m.
        height: f64,
        /// Distance between passes, m.
        spacing: f64,
        /// The commanded press: the tool frame this far inside the surface, m.
        depth: f64,
        /// Approach from the tool's start via a point this far above the
        /// first corner along the normal, m.
        approach_height: f64,
        /// The tool's fixed tilt from the surface frame (z along the inward
        /// normal, y along `v`), roll-pitch-yaw in that frame, rad (default
        /// none: the tool along the normal).
        #[serde(default)]
        tool_tilt: Option<[f64; 3]>,
        /// Timing (over the path's length in surface coordinates).
        timing: TimingSpec,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// A polyline planned on a curved surface, in its coordinates.
    SurfacePolyline {
        /// The surface.
        surface: SurfaceSpec,
        /// The waypoints, `[u, v]` (m on the surface; the plane's for a
        /// projected part).
        waypoints: Vec<[f64; 2]>,
        /// Corner blend radius, m (in surface coordinates).
        #[serde(default)]
        blend_radius: f64,
        /// The commanded press: the tool frame this far inside the surface, m.
        depth: f64,
        /// Approach from the tool's start via a point this far above the
        /// first waypoint along the normal, m.
        approach_height: f64,
        /// The tool's fixed tilt from the surface frame, rpy rad (default none).
        #[serde(default)]
        tool_tilt: Option<[f64; 3]>,
        /// Timing (over the path's length in surface coordinates).
        timing: TimingSpec,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// A list of tool poses from a CSV file, as CAM software writes them
    /// ([`crate::path::poses`]: position, then a quaternion or
    /// roll-pitch-yaw, with time stamps or run by `timing`), fitted C² in
    /// position and smooth in orientation. It starts at the tool's start
    /// pose.
    Poses {
        /// The CSV file, relative to the scenario's folder.
        file: String,
        /// Timing over the poses' chord length, for a file without time
        /// stamps (a `t` column); a stamped file takes none.
        #[serde(default)]
        timing: Option<TimingSpec>,
        /// The surface the poses lie on: the path is then planned in its
        /// coordinates (the DRC's `surface_normal` mode delays only the
        /// height along its local normal) and it is the planned surface of
        /// `[drc.approach]`. The tool keeps the file's orientations.
        #[serde(default)]
        surface: Option<SurfaceSpec>,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
    /// Approach then insert along a hole axis.
    ApproachInsert {
        /// Start (usually `"tool"`).
        start: PointSpec,
        /// Hole entry, m.
        entry: [f64; 3],
        /// Insertion direction.
        axis: [f64; 3],
        /// Approach point distance before the entry, m.
        standoff: f64,
        /// Insertion depth past the entry, m.
        depth: f64,
        /// Corner blend radius, m.
        #[serde(default)]
        blend_radius: f64,
        /// Timing.
        timing: TimingSpec,
        /// Path start time, s.
        #[serde(default)]
        start_time: f64,
    },
}

/// `path.surface`.
///
/// File form: a surface by parameters or by an object's name, resolved
/// against `[[environment]]`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceSpec {
    /// The outside of a cylinder.
    Cylinder {
        /// A point on the axis, m.
        centre: [f64; 3],
        /// The axis.
        axis: [f64; 3],
        /// Where `u = 0` faces (default world z).
        #[serde(default)]
        up: Option<[f64; 3]>,
        /// m.
        radius: f64,
    },
    /// The outside of a sphere (a dome).
    Sphere {
        /// Its centre, m.
        centre: [f64; 3],
        /// The direction `v` runs towards (perpendicular to `up`).
        axis: [f64; 3],
        /// The dome's top, where `u = v = 0` (default world z).
        #[serde(default)]
        up: Option<[f64; 3]>,
        /// m.
        radius: f64,
    },
    /// An `[[environment]]` object (a mesh or a primitive) projected along
    /// `−(u × v)` from a plane ([`crate::path::HeightField`]).
    Projected {
        /// The object's name.
        object: String,
        /// The projection plane's origin, m (above the part).
        origin: [f64; 3],
        /// Its `u` axis.
        u: [f64; 3],
        /// Its `v` axis (made perpendicular to `u`); `u × v` points from the
        /// part towards the tool.
        v: [f64; 3],
        /// Sample spacing, m (default 2 mm).
        #[serde(default)]
        resolution: Option<f64>,
    },
}

/// A delay law in `[[drc.law]]`, for one contact.
///
/// File form: [`LawConfig`] with the contact's *name* in each variant: a
/// struct holding the contact and a flattened `LawConfig` could not deny
/// unknown fields (serde's `flatten`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LawSpec {
    /// `c = αF`.
    Linear {
        /// The contact it applies to.
        contact: String,
        /// 1/(N·s).
        alpha: f64,
    },
    /// `c = α max(0, F − F₀)`.
    Deadband {
        /// The contact it applies to.
        contact: String,
        /// 1/(N·s).
        alpha: f64,
        /// N.
        threshold: f64,
    },
    /// `c = r tanh(αF/r)`.
    Saturating {
        /// The contact it applies to.
        contact: String,
        /// 1/(N·s).
        alpha: f64,
        /// 1.
        max_rate: f64,
    },
}

impl LawSpec {
    /// The law as the library's settings type.
    pub fn config(&self) -> LawConfig {
        match *self {
            LawSpec::Linear { alpha, .. } => LawConfig::Linear { alpha },
            LawSpec::Deadband {
                alpha, threshold, ..
            } => LawConfig::Deadband { alpha, threshold },
            LawSpec::Saturating {
                alpha, max_rate, ..
            } => LawConfig::Saturating { alpha, max_rate },
        }
    }

    /// The contact name.
    pub fn contact(&self) -> &str {
        match self {
            LawSpec::Linear { contact, .. }
            | LawSpec::Deadband { contact, .. }
            | LawSpec::Saturating { contact, .. } => contact,
        }
    }
}

/// `[drc]`.
///
/// File form: one table for what the library sets through several builder
/// calls (laws, filters, the approach, the search, the watchdog), with a
/// cut-off of 0 for "no filter" and `"auto"` for the chosen one.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DrcSpec {
    /// `"scalar"` (the paper, the default) or `"directional"` (polishing).
    #[serde(default)]
    pub mode: ModeSpec,
    /// Surface normal for the directional mode (world).
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    /// Laws per contact.
    #[serde(default)]
    pub law: Vec<LawSpec>,
    /// Cut-off of the low-pass on the measured forces, Hz; absent or 0: none.
    /// See [`RECOMMENDED_FORCE_FILTER_HZ`](crate::drc::RECOMMENDED_FORCE_FILTER_HZ).
    #[serde(default)]
    pub force_filter: Option<f64>,
    /// Cut-off of the rate filter (the low-pass on the contacts' path rate
    /// where it enters the reference velocity), Hz, or `"auto"` (chosen
    /// from `[drc.approach]`'s regulated force loop); absent or 0: none
    /// (the paper). See
    /// [`RECOMMENDED_RATE_FILTER_HZ`](crate::drc::RECOMMENDED_RATE_FILTER_HZ)
    /// and [`ApproachPlan::auto_rate_filter`](crate::drc::approach::ApproachPlan::auto_rate_filter).
    #[serde(default)]
    pub rate_filter: Option<RateFilterSpec>,
    /// The wrist sensor as the force signal (`[drc.sensor]`; absent: the
    /// simulator's exact contact forces).
    #[serde(default)]
    pub sensor: Option<DrcSensorSpec>,
    /// The contact force estimated from the measured joint torques as the
    /// force signal (`[drc.force_estimate]`; absent: the exact forces, or
    /// `[drc.sensor]`'s).
    #[serde(default)]
    pub force_estimate: Option<ForceEstimateSpec>,
    /// `[drc.watchdog]`: when the path is held.
    #[serde(default)]
    pub watchdog: Option<crate::drc::WatchdogSettings>,
    /// Largest torque change per second on any joint, N·m/s (absent: none).
    #[serde(default)]
    pub torque_rate_limit: Option<f64>,
    /// `[drc.search]`: a spiral hole search (absent: none).
    #[serde(default)]
    pub search: Option<SearchSpec>,
    /// `[drc.approach]`: slow the approach to the planned surface so that
    /// the impact stays within the force limit (absent: none).
    #[serde(default)]
    pub approach: Option<ApproachSpec>,
}

/// `drc.rate_filter`: a cut-off in Hz (0: none) or `"auto"`.
///
/// File form: the number-or-keyword union.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum RateFilterSpec {
    /// A cut-off, Hz (0: none).
    Hz(f64),
    /// Chosen from the approach ([`CellBuilder::auto_rate_filter`](crate::cell::CellBuilder::auto_rate_filter)).
    Auto(AutoKeyword),
}

/// The word `"auto"`.
///
/// File form: the keyword itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AutoKeyword {
    /// `"auto"`.
    Auto,
}

/// `[drc.approach]` ([`crate::drc::approach`]); absent fields take
/// [`ApproachSettings::default`](crate::drc::approach::ApproachSettings)'s values.
///
/// File form: the contact by name and the settings' fields as options over
/// their `Default`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ApproachSpec {
    /// The hardest surface the cell may meet, N/m.
    #[serde(default)]
    pub stiffness_bound: Option<f64>,
    /// How far the real surface may be from the planned one, m.
    #[serde(default)]
    pub surface_uncertainty: Option<f64>,
    /// The slow stretch's ramps, s of the path.
    #[serde(default)]
    pub ramp: Option<f64>,
    /// Once in touch, the force loop's rate, s⁻¹.
    #[serde(default)]
    pub force_loop_rate: Option<f64>,
    /// The impact allowed, as a multiple of the contact's force limit.
    #[serde(default)]
    pub impact: Option<f64>,
    /// Whether the force loop is regulated to `force_loop_rate` after the
    /// touch; `false` keeps the law's own loop.
    #[serde(default)]
    pub regulate: Option<bool>,
    /// The contact whose law's force limit is the budget (default: the
    /// first law's).
    #[serde(default)]
    pub contact: Option<String>,
}

/// `[drc.search]` ([`crate::drc::SpiralSearch`]): every field is required.
///
/// File form: the contacts by name.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SearchSpec {
    /// Insertion axis (world).
    pub axis: [f64; 3],
    /// Distance between turns, m.
    pub pitch: f64,
    /// Speed along the spiral, m/s.
    pub speed: f64,
    /// Largest radius, m.
    pub radius: f64,
    /// Contacts whose delay drives it.
    pub contacts: Vec<String>,
}

/// `[drc.sensor]`: the controller's processing of the wrist sensor
/// ([`crate::drc::ForceSensing`]).
///
/// File form: the frame and contact by name.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DrcSensorSpec {
    /// The contact whose force it gives (default: the first law's).
    #[serde(default)]
    pub contact: Option<String>,
    /// The sensor's frame (default: `[sensor]`'s, else `robot.tool`).
    #[serde(default)]
    pub frame: Option<String>,
    /// Take the tool's weight off (default true): the tool of `[tool]`, or
    /// `tool_mass`/`tool_com` when given (identified ones, say).
    #[serde(default)]
    pub compensate_tool: Option<bool>,
    /// The tool's mass as the controller knows it, kg.
    #[serde(default)]
    pub tool_mass: Option<f64>,
    /// Its centre of mass in the sensor's frame, m.
    #[serde(default)]
    pub tool_com: Option<[f64; 3]>,
    /// Readings averaged for the tare at the start pose (default 0: none).
    #[serde(default)]
    pub tare_samples: Option<usize>,
    /// Butterworth cut-off, Hz (default
    /// [`RECOMMENDED_SENSOR_LOWPASS_HZ`](crate::drc::RECOMMENDED_SENSOR_LOWPASS_HZ); 0: off).
    #[serde(default)]
    pub lowpass: Option<f64>,
    /// Contact normal, world (default: `drc.normal`, else the force's direction).
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
}

/// `[drc.force_estimate]`: the DRC's force from the measured joint torques
/// by the momentum observer ([`crate::drc::ForceEstimation`]), for an arm
/// without a wrist sensor. The plant measures the torques as
/// `[plant.torque_sensor]` says (absent: a perfect link-side sensor).
///
/// The observer needs `M(q)` and `h(q, q̇)` at the measured state: under
/// `inner.type = "osc"` or `"joint_ct"` it takes the loop's own (and,
/// under OSC at the tool frame's origin, its Jacobian), adding about a
/// fifth to the tick; under the task-space PD, which computes neither, it
/// computes them itself and more than doubles the tick
/// (`docs/performance.md`).
///
/// File form: the frame and contact by name.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ForceEstimateSpec {
    /// The contact whose force it estimates (default: the first law's; the
    /// DRC must have exactly one law).
    #[serde(default)]
    pub contact: Option<String>,
    /// The frame the contact is on (default `robot.tool`).
    #[serde(default)]
    pub frame: Option<String>,
    /// The contact point in that frame, m (default its origin; the force of
    /// the estimated wrench does not depend on it).
    #[serde(default)]
    pub point: Option<[f64; 3]>,
    /// The observer's gain K, 1/s (default
    /// [`RECOMMENDED_OBSERVER_GAIN`](crate::drc::RECOMMENDED_OBSERVER_GAIN)).
    #[serde(default)]
    pub gain: Option<f64>,
    /// The friction between where the torques are measured and the link,
    /// as the controller knows it (default none: link-side sensors).
    #[serde(default)]
    pub friction: Option<crate::force_estimate::ObserverFriction>,
    /// Readings averaged for the tare at the start pose (default
    /// [`RECOMMENDED_ESTIMATE_TARE`](crate::drc::RECOMMENDED_ESTIMATE_TARE); 0: none).
    #[serde(default)]
    pub tare_samples: Option<usize>,
    /// The joint speed below which the tare takes its readings, rad/s
    /// (default [`RECOMMENDED_TARE_SPEED`](crate::drc::RECOMMENDED_TARE_SPEED)).
    #[serde(default)]
    pub tare_speed: Option<f64>,
    /// Contact normal, world (default: `drc.normal`, else the force's direction).
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
}

/// `[sensor]`: a simulated wrist force/torque sensor
/// ([`crate::sim::SensorSettings`]). It weighs `[tool]`'s mass.
///
/// File form: the frame by name, the dropout window as two numbers; the
/// tool's weight is taken from `[tool]`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Its frame (default `robot.tool`).
    #[serde(default)]
    pub frame: Option<String>,
    /// Bias `[fx, fy, fz, τx, τy, τz]`, N and N·m, in its frame.
    #[serde(default)]
    pub bias: Option<[f64; 6]>,
    /// σ per force component, N.
    #[serde(default)]
    pub noise_force: Option<f64>,
    /// σ per torque component, N·m.
    #[serde(default)]
    pub noise_torque: Option<f64>,
    /// First-order bandwidth, Hz.
    #[serde(default)]
    pub bandwidth: Option<f64>,
    /// s.
    #[serde(default)]
    pub latency: Option<f64>,
    /// Hz (default: every control tick).
    #[serde(default)]
    pub rate: Option<f64>,
    /// Force range, N.
    #[serde(default)]
    pub range: Option<f64>,
    /// Noise seed (default 0).
    #[serde(default)]
    pub seed: Option<u64>,
    /// `[from, to]`, s: no new samples.
    #[serde(default)]
    pub dropout: Option<[f64; 2]>,
}

/// `drc.mode`.
///
/// File form: the mode without its normal, which the file gives as
/// `drc.normal`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModeSpec {
    /// The whole reference is delayed (the paper; assembly).
    #[default]
    Scalar,
    /// Only the motion along `drc.normal` is delayed (polishing).
    Directional,
    /// Only the height along the local normal of a `surface_raster` or `surface_polyline` is
    /// delayed (curved parts).
    SurfaceNormal,
}

/// `[inner]`.
///
/// File form: gains as one number or one per axis; the library's inner
/// loops are built on the loaded model.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum InnerSpec {
    /// Jacobian-transpose PD plus gravity compensation.
    TaskPd {
        /// N/m (scalar or per axis).
        kp: GainSpec,
        /// N·s/m.
        kd: GainSpec,
        /// N·m/rad.
        #[serde(default)]
        kr: Option<GainSpec>,
        /// N·m·s/rad.
        #[serde(default)]
        kw: Option<GainSpec>,
        /// N·m·s/rad.
        #[serde(default)]
        joint_damping: f64,
        /// Default true.
        #[serde(default = "yes")]
        gravity_compensation: bool,
    },
    /// Joint-space computed torque with differential IK.
    JointCt {
        /// s⁻².
        #[serde(default)]
        kp: Option<f64>,
        /// s⁻¹.
        #[serde(default)]
        kd: Option<f64>,
        /// s⁻¹.
        #[serde(default)]
        ik_gain: Option<f64>,
        /// λ.
        #[serde(default)]
        ik_damping: Option<f64>,
        /// s⁻¹.
        #[serde(default)]
        null_gain: Option<f64>,
    },
    /// Joint-position targets for the robot's own servo.
    PositionStream {
        /// s⁻¹.
        #[serde(default)]
        ik_gain: Option<f64>,
        /// λ.
        #[serde(default)]
        ik_damping: Option<f64>,
        /// s⁻¹.
        #[serde(default)]
        null_gain: Option<f64>,
        /// Fraction of the URDF velocity limits.
        #[serde(default)]
        velocity_scale: Option<f64>,
        /// rad/s².
        #[serde(default)]
        acceleration_limit: Option<f64>,
    },
    /// Operational-space control.
    Osc {
        /// s⁻².
        #[serde(default)]
        kp: Option<GainSpec>,
        /// s⁻¹.
        #[serde(default)]
        kd: Option<GainSpec>,
        /// s⁻².
        #[serde(default)]
        kp_null: Option<f64>,
        /// s⁻¹.
        #[serde(default)]
        kd_null: Option<f64>,
    },
}

fn yes() -> bool {
    true
}

/// A gain: one value for every axis, or one per axis.
///
/// File form: the scalar-or-list union.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum GainSpec {
    /// The same on every axis.
    All(f64),
    /// Per axis (3 or 6 values).
    Each(Vec<f64>),
}

/// `[limits]`.
///
/// File form: an override of the URDF's `effort`, applied to the loaded
/// model.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Torque limits per joint (overrides the URDF `effort`), N·m or N.
    #[serde(default)]
    pub effort: Option<Vec<f64>>,
}

/// `[qp]`.
///
/// File form: one table for [`QpSettings`](crate::qp::QpSettings), the
/// joint-limit bounds and the torque-aware timing, each field an option
/// over its owner's `Default`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct QpSpec {
    /// Enforce the torque limits with the QP.
    #[serde(default)]
    pub enable: bool,
    /// Torque-aware path timing.
    #[serde(default)]
    pub path_timing: bool,
    /// Weight of the path-rate term.
    #[serde(default)]
    pub regularization: Option<f64>,
    /// Solver time limit per tick, s.
    #[serde(default)]
    pub time_limit: Option<f64>,
    /// Solver iteration limit.
    #[serde(default)]
    pub max_iter: Option<u32>,
    /// Solver tolerance.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Joint-acceleration bound, rad/s².
    #[serde(default)]
    pub joint_acceleration_limit: Option<f64>,
    /// Bound on the path-rate change `|ṙ|`, 1/s.
    #[serde(default)]
    pub path_rate_change_limit: Option<f64>,
    /// Keep the joints within their URDF ranges and speeds, as viable
    /// acceleration bounds (`qp::JointLimitSettings`).
    #[serde(default)]
    pub joint_limits: bool,
    /// With `joint_limits`: kept clear of each end of a range, rad (m).
    #[serde(default)]
    pub joint_limit_margin: Option<f64>,
    /// With `joint_limits`: the deceleration the bounds plan with, rad/s².
    #[serde(default)]
    pub joint_limit_acceleration: Option<f64>,
}

/// `[sim]`. Absent fields take [`SimSettings::default`](crate::sim::SimSettings)'s values.
///
/// File form: `control_period` defaults to `dt` (a default taken from
/// another field), and `"continuous"` is a keyword; the library's
/// `ControlRate` has neither.
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Integration step, s.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Control period, s, or `"continuous"` (default: `dt`).
    #[serde(default)]
    pub control_period: Option<ControlSpec>,
    /// Simulated time, s.
    #[serde(default)]
    pub duration: Option<f64>,
    /// `"semi_implicit_euler"` or `"rk4"`.
    #[serde(default)]
    pub integrator: Option<Integrator>,
    /// The largest `ω h` of a substep in touch.
    #[serde(default)]
    pub max_omega_h: Option<f64>,
    /// The most substeps a step may take.
    #[serde(default)]
    pub max_substeps: Option<u32>,
    /// `"implicit"` or `"explicit"`.
    #[serde(default)]
    pub contact_integration: Option<crate::sim::ContactIntegration>,
}

/// A control period or `"continuous"`.
///
/// File form: the number-or-keyword union.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(untagged, expecting = "a control period in s, or \"continuous\"")]
pub enum ControlSpec {
    /// Period, s.
    Period(f64),
    /// `"continuous"`.
    Named(ContinuousControl),
}

/// The keyword `"continuous"`.
///
/// File form: the keyword itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContinuousControl {
    /// The controller runs inside every integrator stage.
    Continuous,
}

/// `[plant]`: what the simulated arm has that the controller's model does
/// not ([`crate::sim::plant`]). Every field is optional; without the table
/// the plant is the model, with the joint stops on.
///
/// File form: a URDF path and joints by name; the plant's model changes are
/// resolved against the loaded model.
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// The plant's own URDF (relative to the scenario's folder), its
    /// joints those of `[robot]`'s by name, in order.
    #[serde(default)]
    pub urdf: Option<String>,
    /// Joint ranges as hard stops (default true).
    #[serde(default)]
    pub joint_stops: Option<bool>,
    /// Every link's mass and inertia times this (default 1).
    #[serde(default)]
    pub mass_scale: Option<f64>,
    /// Per link name, a further factor on its body's mass and inertia.
    #[serde(default)]
    pub link_mass_scale: Option<std::collections::BTreeMap<String, f64>>,
    /// A mass at a frame.
    #[serde(default)]
    pub payload: Option<PayloadSpec>,
    /// Dry friction, N·m: one value for every joint or one per joint.
    #[serde(default)]
    pub coulomb: Option<PerJoint>,
    /// Dry friction as a fraction of each joint's effort limit (instead of
    /// `coulomb`).
    #[serde(default)]
    pub coulomb_of_effort: Option<f64>,
    /// Breakaway over Coulomb friction, ≥ 1 (default 1).
    #[serde(default)]
    pub stiction: Option<f64>,
    /// Viscous friction, N·m·s/rad: one value or one per joint.
    #[serde(default)]
    pub viscous: Option<PerJoint>,
    /// Rotor inertia, kg·m²: one value or one per joint.
    #[serde(default)]
    pub armature: Option<PerJoint>,
    /// Actuator latency, s.
    #[serde(default)]
    pub torque_latency: Option<f64>,
    /// Actuator bandwidth, Hz.
    #[serde(default)]
    pub torque_bandwidth: Option<f64>,
    /// Torque noise (standard deviation), N·m.
    #[serde(default)]
    pub torque_noise: Option<f64>,
    /// Seed of the torque noise (default 0).
    #[serde(default)]
    pub seed: Option<u64>,
    /// A position-controlled arm's servo.
    #[serde(default)]
    pub servo: Option<crate::sim::ServoSettings>,
    /// `[plant.torque_sensor]`: the joint torques measured for a force
    /// estimate (`[drc.force_estimate]`; absent: none, or a perfect
    /// link-side one when the DRC estimates its force).
    #[serde(default)]
    pub torque_sensor: Option<crate::sim::TorqueSensorSettings>,
    /// `[plant.elasticity.<joint>]`: elastic joints by name, each a spring
    /// and damper between its motor and its link
    /// ([`crate::sim::elastic`]); a joint not named is rigid.
    #[serde(default)]
    pub elasticity: Option<std::collections::BTreeMap<String, ElasticJointSpec>>,
}

/// `plant.elasticity.<joint>`: one elastic joint.
///
/// File form: the joint by its name (the table's key); link-side SI units.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ElasticJointSpec {
    /// The spring's stiffness, N·m/rad.
    pub stiffness: f64,
    /// The damper across it, N·m·s/rad (default 0).
    #[serde(default)]
    pub damping: f64,
    /// The motor's inertia at the link (rotor × ratio²), kg·m².
    pub motor_inertia: f64,
    /// The drive's joint-torque loop gain `k_τ` (dimensionless, default 0:
    /// no loop; [`crate::sim::elastic`]).
    #[serde(default)]
    pub torque_gain: f64,
    /// The drive's damping on the joint torque's rate `d_τ`, s (default 0).
    #[serde(default)]
    pub torque_damping: f64,
}

/// `plant.payload`.
///
/// File form: the frame by name and the inertia as principal moments.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// kg.
    pub mass: f64,
    /// Centre of mass in the frame, m (default its origin).
    #[serde(default)]
    pub com: Option<[f64; 3]>,
    /// The frame (default the robot's tool).
    #[serde(default)]
    pub frame: Option<String>,
    /// Principal moments about the centre of mass along the frame's axes,
    /// kg·m² (default a point mass).
    #[serde(default)]
    pub inertia: Option<[f64; 3]>,
}

/// One value for every joint, or one per joint (velocity order).
///
/// File form: the scalar-or-list union.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(untagged, expecting = "a number, or a list of one number per joint")]
pub enum PerJoint {
    /// Every joint.
    All(f64),
    /// Per joint.
    Each(Vec<f64>),
}

impl PerJoint {
    /// The values for `nv` joints.
    pub fn values(&self, nv: usize) -> Vec<f64> {
        match self {
            PerJoint::All(x) => vec![*x; nv],
            PerJoint::Each(v) => v.clone(),
        }
    }
}

/// `[tool]`: the end-effector the user mounts at `[robot] tool`, which a
/// vendor's URDF does not describe. Its shape replaces the frame's
/// collision shapes (so the contacts use it, whatever the URDF has), and
/// its mass enters the model as a payload, for the controller and the
/// plant alike.
///
/// File form: the shape, mass and pose as numbers; mounted on the loaded
/// model's frame at build.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// The shape, in the tool's frame.
    pub shape: ToolShapeSpec,
    /// The tool's frame in the robot's tool frame: position, m.
    #[serde(default)]
    pub position: [f64; 3],
    /// And roll, pitch, yaw, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Mass, kg (default 0: no load).
    #[serde(default)]
    pub mass: f64,
    /// Centre of mass in the robot's tool frame, m (default the tool's
    /// position).
    #[serde(default)]
    pub com: Option<[f64; 3]>,
    /// Principal moments of inertia about the centre of mass along the
    /// tool's own axes (its `rpy`), kg·m² (default 0: a point mass).
    #[serde(default)]
    pub inertia: Option<[f64; 3]>,
}

/// `tool.shape`.
///
/// File form: sizes by their names.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ToolShapeSpec {
    /// A sphere (a ball tool).
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A box.
    Box {
        /// Full size, m.
        size: [f64; 3],
    },
    /// A cylinder along the tool's z.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Length, m.
        length: f64,
    },
    /// A flat disc (a pad) along the tool's z: a short cylinder.
    Disc {
        /// Radius, m.
        radius: f64,
        /// Thickness, m.
        thickness: f64,
    },
}
