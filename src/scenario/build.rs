//! Scenario → [`CellBuilder`]: the spec's parts as library objects, and
//! the builder's typed errors back as `file:line: field: reason`.

use nalgebra::{Matrix3, Vector3};

use super::spec::*;
use super::{Bound, Reason, Rule, Scenario, ScenarioError};
use crate::cell::{Cell, CellBuilder, CellError, TorqueLimits};
use crate::contact::{hole, EnvObject, EnvShape};
use crate::control::{
    InnerLoopConfig, JointCtGains, OperationalSpaceGains, PositionStreamSettings, TaskPdGains,
};
use crate::drc::DelayMode;
use crate::model::{LoadOptions, Model};
use crate::path::{
    ConstantSpeed, Curve, MinimumJerk, Path, PoseList, PosePath, StraightLine, TimedPath,
    TimingLaw, Trapezoidal,
};
use crate::qp::{Deadline, QpSettings};
use crate::sim::{ControlRate, SimSettings};
use crate::spatial::Se3;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn finite_all(a: &[f64]) -> bool {
    a.iter().all(|x| x.is_finite())
}

/// A path error as the field it names and the reason.
/// A field below the table being read, and why it is refused.
type FieldError = (String, Reason);

/// `path.surface` as a surface; a projected part is sampled under the
/// coordinates' `rect` (u and v ranges).
fn surface_of(
    spec: &SurfaceSpec,
    objects: &[EnvObject],
    rect: ([f64; 2], [f64; 2]),
    tool: &Vector3<f64>,
) -> Result<crate::path::Surface, FieldError> {
    let up_or_z = |up: &Option<[f64; 3]>| v3(up.unwrap_or([0.0, 0.0, 1.0]));
    match spec {
        SurfaceSpec::Cylinder {
            centre,
            axis,
            up,
            radius,
        } => crate::path::Surface::cylinder(v3(*centre), v3(*axis), up_or_z(up), *radius),
        SurfaceSpec::Sphere {
            centre,
            axis,
            up,
            radius,
        } => crate::path::Surface::sphere(v3(*centre), v3(*axis), up_or_z(up), *radius),
        SurfaceSpec::Projected {
            object,
            origin,
            u,
            v,
            resolution,
        } => projected_surface(
            objects,
            object,
            (v3(*origin), v3(*u), v3(*v)),
            (rect, resolution.unwrap_or(PROJECTION_RESOLUTION)),
            tool,
        ),
    }
    .map_err(|e| {
        // Up along the axis is the axis's fault when up is the default.
        let up_given = matches!(
            spec,
            SurfaceSpec::Cylinder { up: Some(_), .. } | SurfaceSpec::Sphere { up: Some(_), .. }
        );
        let name = match e.name() {
            "up" if !up_given => "axis",
            name => name,
        };
        (format!("surface.{name}"), e.into())
    })
}

/// A path's own error at the field it names.
fn geo(x: crate::path::PathError) -> FieldError {
    (x.name().to_string(), Reason::from(x))
}

/// The end orientation of `end_rpy` (roll, pitch, yaw about x, y, z), or
/// `r0` when there is none.
fn end_rot(rpy: &Option<[f64; 3]>, r0: Matrix3<f64>) -> Matrix3<f64> {
    rpy.map(|a| Se3::from_rpy_xyz(a, [0.0; 3]).rotation)
        .unwrap_or(r0)
}

/// `curve` timed by `timing`, its orientation from `r0` to `r1`.
fn timed(
    curve: Curve,
    timing: &TimingSpec,
    r0: Matrix3<f64>,
    r1: Matrix3<f64>,
) -> Result<Box<dyn Path>, FieldError> {
    let t = Scenario::timing(timing, curve.length())?;
    Ok(Box::new(TimedPath::new(curve, t, r0, r1).map_err(geo)?))
}

/// `path.type = "raster"`: the rows in the plane `(origin, u, v)` of
/// `(width, height, spacing)`, blended at the corners, and from the tool
/// down to the first corner when `approach_height` is positive.
fn raster(
    (origin, u, v): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
    (width, height, spacing): (f64, f64, f64),
    approach_height: f64,
    tool: &Se3,
) -> Result<Curve, FieldError> {
    let (corners, step) =
        Curve::raster_waypoints(origin, u, v, width, height, spacing).map_err(geo)?;
    let blend = 0.5 * step * (1.0 - 1e-9);
    if approach_height > 0.0 {
        let n = u.cross(&v).normalize();
        let mut pts = vec![tool.translation, origin + n * approach_height];
        pts.extend(corners);
        Curve::polyline(&pts, blend.min(0.5 * approach_height)).map_err(geo)
    } else {
        Curve::polyline(&corners, blend).map_err(geo)
    }
}

/// `path.type = "surface_polyline"`: the waypoints `(u, v)` on the surface
/// named `surface` among `objects` (the tool at `tool`), pressed
/// `(depth, approach_height, tool_tilt)`, timed by `(timing, start_time)`.
fn surface_polyline(
    (surface, objects, tool): (&SurfaceSpec, &[EnvObject], &Vector3<f64>),
    waypoints: &[[f64; 2]],
    blend_radius: f64,
    press: (f64, f64, Option<[f64; 3]>),
    timing: (&TimingSpec, f64),
) -> Result<(Box<dyn Path>, f64), FieldError> {
    if waypoints.len() < 2 {
        let got = waypoints.len();
        return Err(("waypoints".into(), Rule::TooFew { need: 2, got }.into()));
    }
    if let Some(i) = waypoints.iter().position(|w| !finite_all(w)) {
        let values = waypoints[i].to_vec();
        return Err((format!("waypoints[{i}]"), Rule::NotFinite { values }.into()));
    }
    let range = |k: usize| {
        let it = waypoints.iter().map(|w| w[k]);
        [
            it.clone().fold(f64::INFINITY, f64::min),
            it.fold(f64::NEG_INFINITY, f64::max),
        ]
    };
    let surface = surface_of(surface, objects, (range(0), range(1)), tool)?;
    let (depth, approach_height, _) = press;
    check_press(depth, approach_height)?;
    let points = waypoints.iter().map(|w| Vector3::new(w[0], w[1], -depth));
    SurfacePlan::new(points.collect(), blend_radius, press).boxed(surface, tool, timing)
}

/// A pose list's fit, run by its stamps or by `timing` (one of the two).
fn pose_fit(list: &PoseList, timing: Option<&TimingSpec>) -> Result<PosePath, FieldError> {
    let law = match (timing, &list.times) {
        (Some(_), Some(_)) => {
            return Err((
                "timing".into(),
                Rule::Exclusive("time stamps (a 't' column in the file)", "path.timing").into(),
            ))
        }
        (None, None) => {
            return Err((
                "timing".into(),
                Rule::RequiredBy("a pose list without time stamps (no 't' column)").into(),
            ))
        }
        (Some(t), None) => Some(Scenario::timing(t, PosePath::chord_length(list))?),
        (None, Some(_)) => None,
    };
    Ok(PosePath::new(list, law)
        .expect("stamps xor a timing law over the chord length, checked above"))
}

/// A projected surface's `[u, v]` ranges over a pose list's positions (its
/// plane's coordinates); the curved surfaces take none.
fn spec_plane_ranges(spec: &SurfaceSpec, list: &PoseList) -> ([f64; 2], [f64; 2]) {
    let SurfaceSpec::Projected { origin, u, v, .. } = spec else {
        return ([0.0, 0.0], [0.0, 0.0]);
    };
    let (o, u, v) = (v3(*origin), v3(*u).normalize(), v3(*v).normalize());
    let range = |axis: &Vector3<f64>| {
        list.poses
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], p| {
                let x = (p.position - o).dot(axis);
                [lo.min(x), hi.max(x)]
            })
    };
    (range(&u), range(&v))
}

/// The press and the approach of a path on a surface, checked.
fn check_press(depth: f64, approach_height: f64) -> Result<(), FieldError> {
    if !(approach_height.is_finite() && approach_height > 0.0) {
        Err((
            "approach_height".into(),
            Rule::range(approach_height, " m", Bound::Positive).into(),
        ))
    } else if !(depth.is_finite() && depth > -approach_height) {
        // A negative depth presses short of the surface, but below the
        // approach point.
        Err((
            "depth".into(),
            Rule::range(
                depth,
                " m",
                Bound::Above {
                    name: "-approach_height",
                    value: -approach_height,
                },
            )
            .into(),
        ))
    } else {
        Ok(())
    }
}

/// A path on a surface in its coordinates `(u, v, h)`: from the tool's
/// start to `approach_height` above the first waypoint, then through the
/// waypoints (at `h = −depth`), corners blended.
struct SurfacePlan {
    waypoints: Vec<Vector3<f64>>,
    blend: f64,
    approach_height: f64,
    depth: f64,
    tool_tilt: Option<[f64; 3]>,
}

impl SurfacePlan {
    /// Waypoints `(u, v, −depth)`, a blend radius, and the press: depth,
    /// approach height and the tool's tilt.
    fn new(
        waypoints: Vec<Vector3<f64>>,
        blend: f64,
        (depth, approach_height, tool_tilt): (f64, f64, Option<[f64; 3]>),
    ) -> Self {
        Self {
            waypoints,
            blend,
            approach_height,
            depth,
            tool_tilt,
        }
    }

    /// [`path`](Self::path) boxed with its start time.
    fn boxed(
        self,
        surface: crate::path::Surface,
        tool: &Vector3<f64>,
        (timing, start_time): (&TimingSpec, f64),
    ) -> Result<(Box<dyn Path>, f64), FieldError> {
        Ok((Box::new(self.path(surface, tool, timing)?), start_time))
    }

    fn path(
        self,
        surface: crate::path::Surface,
        tool: &Vector3<f64>,
        timing: &TimingSpec,
    ) -> Result<crate::path::SurfacePath, FieldError> {
        let geo = |e: crate::path::PathError| (e.name().to_string(), Reason::from(e));
        let tilt = self.tool_tilt.unwrap_or([0.0; 3]);
        if !finite_all(&tilt) {
            return Err((
                "tool_tilt".into(),
                Rule::NotFinite {
                    values: tilt.to_vec(),
                }
                .into(),
            ));
        }
        let first = self.waypoints[0];
        let above = Vector3::new(first.x, first.y, self.approach_height);
        let mut pts = vec![surface.coordinates(tool), above];
        pts.extend(self.waypoints);
        let blend = self.blend.min(0.5 * (self.approach_height + self.depth));
        let curve = Curve::polyline(&pts, blend).map_err(geo)?;
        let timing = Scenario::timing(timing, curve.length())?;
        let plan =
            TimedPath::new(curve, timing, Matrix3::identity(), Matrix3::identity()).map_err(geo)?;
        Ok(crate::path::SurfacePath::new(surface, plan)
            .with_tilt(Se3::from_rpy_xyz(tilt, [0.0; 3]).rotation))
    }
}

/// The default sample spacing of a projected part, m: the B-spline's
/// departure from a smooth part, `Δ² s″/6`, is 4 µm on a 0.15 m
/// cylinder, and a raster of a few dm² takes some 10⁴ rays.
const PROJECTION_RESOLUTION: f64 = 0.002;

/// The part `name` of `objects` as a height field under the raster
/// `rect` (u and v ranges) of the plane `(origin, u, v)`, sampled every
/// `resolution` m, with the tool's start `tool` when it is over the part
/// (so that its approach is over sampled ground; otherwise the approach
/// runs over the field's edge continued).
fn projected_surface(
    objects: &[EnvObject],
    name: &str,
    (origin, u, v): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
    (rect, resolution): (([f64; 2], [f64; 2]), f64),
    tool: &Vector3<f64>,
) -> Result<crate::path::Surface, crate::path::PathError> {
    use crate::path::{PathError, Projection};
    let object = objects
        .iter()
        .find(|o| o.name == name)
        .ok_or_else(|| PathError::Parameter {
            name: "object",
            reason: format!(
                "no environment object named '{name}' (objects: {})",
                objects
                    .iter()
                    .map(|o| o.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
    let projection = Projection::new(origin, u, v)?;
    let d = tool - projection.origin;
    let (tu, tv) = (d.dot(&projection.u), d.dot(&projection.v));
    let (mut ur, mut vr) = rect;
    if object.under(&projection, tu, tv) {
        ur = [ur[0].min(tu), ur[1].max(tu)];
        vr = [vr[0].min(tv), vr[1].max(tv)];
    }
    object.projected(projection, (ur, vr), resolution)
}

/// The first of a rigid body's mass (kg, finite and ≥ 0), centre of mass
/// (finite) and principal moments (kg·m², finite and ≥ 0) that is not
/// one, by its field name (`mass`, `com`, `inertia`).
pub(super) fn body_fault(
    mass: f64,
    com: [f64; 3],
    moments: [f64; 3],
) -> Option<(&'static str, Rule)> {
    if !(mass.is_finite() && mass >= 0.0) {
        Some(("mass", Rule::range(mass, " kg", Bound::NonNegative)))
    } else if !finite_all(&com) {
        Some((
            "com",
            Rule::NotFinite {
                values: com.to_vec(),
            },
        ))
    } else if !moments.iter().all(|m| m.is_finite() && *m >= 0.0) {
        let values = moments.to_vec();
        Some((
            "inertia",
            Rule::Range {
                values,
                unit: " kg·m²",
                bound: Bound::NonNegative,
            },
        ))
    } else {
        None
    }
}

/// `plant.coulomb`, or `plant.coulomb_of_effort` times the URDF's effort
/// limits (empty: none).
fn coulomb(
    p: &super::spec::PlantSpec,
    model: &crate::model::Model,
    err: &dyn Fn(&str, Reason) -> ScenarioError,
) -> Result<Vec<f64>, ScenarioError> {
    let nv = model.nv();
    Ok(match (&p.coulomb, p.coulomb_of_effort) {
        (Some(_), Some(_)) => {
            return Err(err(
                "coulomb_of_effort",
                Rule::Exclusive("coulomb", "coulomb_of_effort").into(),
            ))
        }
        (Some(c), None) => c.values(nv),
        (None, Some(f)) => {
            if !(f.is_finite() && f >= 0.0) {
                return Err(err(
                    "coulomb_of_effort",
                    Rule::range(f, "", Bound::NonNegative).into(),
                ));
            }
            let effort = &model.limits().effort;
            if let Some(j) = effort.iter().position(|e| !e.is_finite()) {
                return Err(err(
                    "coulomb_of_effort",
                    Rule::NoEffortLimit {
                        joint: model.joints()[j + 1].name.clone(),
                    }
                    .into(),
                ));
            }
            effort.iter().map(|e| f * e).collect()
        }
        (None, None) => Vec::new(),
    })
}

/// How far a bore's block reaches beyond its chamfer by default, m.
const BORE_RIM: f64 = 0.02;

/// Where each environment object of the builder came from: its table's
/// span, the field prefix of its parameters, and the field of its shape.
#[derive(Debug, Default)]
pub(crate) struct Origins {
    /// Per cell object: its table's span and path (`environment[i]`, or
    /// `hole[i]` for each of a hole's parts).
    objects: Vec<crate::field::FieldPath>,
}

impl Scenario {
    /// Builds the cell: loads the URDF, checks every field, checks that the
    /// path stays inside the workspace (offline IK along it), and assembles
    /// the simulator and the DRC controller through [`CellBuilder`].
    pub fn build(&self) -> Result<Cell, ScenarioError> {
        let (builder, origins) = self.builder()?;
        builder.build().map_err(|e| self.cell_error(e, &origins))
    }

    /// The spec as a [`CellBuilder`] (every field checked that the builder
    /// does not check itself), with where its objects came from.
    pub(crate) fn builder(&self) -> Result<(CellBuilder, Origins), ScenarioError> {
        let s = &self.spec;
        let (model, tool) = self.robot()?;
        let builder =
            CellBuilder::new(model, tool, &s.robot.initial_q).contact_links(s.robot.contact_links);
        let start_pose = builder
            .tool_start_pose()
            .map_err(|e| self.cell_error(e, &Origins::default()))?;
        let (objects, origins) = self.objects()?;
        let (path, start_time) = self
            .path(&s.path, &start_pose, &objects)
            .map_err(|(f, r)| {
                // The constructor's parameter where the file has it, else
                // the nearest table that holds it: a parameter derived
                // from several (a raster's waypoints) is the path's.
                let mut field = format!("path.{f}");
                while self.get(&field).is_none() {
                    match field.rsplit_once('.') {
                        Some((parent, _)) => field = parent.to_string(),
                        None => break,
                    }
                }
                self.field_error(&field, r)
            })?;
        let inner =
            Self::inner(&s.inner).map_err(|(f, r)| self.field_error(format!("inner.{f}"), r))?;
        let mut builder = builder
            .objects(objects)
            .path(path, start_time)
            .inner_loop(inner)
            .delay_mode(self.mode()?)
            .sim(self.sim_settings())
            .output(s.output.clone());
        for l in &s.drc.law {
            builder = builder.law(l.contact(), l.config());
        }
        let drc = &s.drc;
        // A cut-off of 0 is no filter; the DRC's builder checks the others.
        let cutoff = |value: f64| (value != 0.0).then_some(value);
        if let Some(f) = drc.force_filter {
            builder = builder.force_filter(cutoff(f));
        }
        match drc.rate_filter {
            Some(super::spec::RateFilterSpec::Auto(_)) => builder = builder.auto_rate_filter(),
            Some(super::spec::RateFilterSpec::Hz(f)) => builder = builder.rate_filter(cutoff(f)),
            None => {}
        }
        if let Some(limits) = self.torque_limits()? {
            builder = builder.torque_limits(limits);
        }
        if let Some(p) = &s.plant {
            let (model, settings) = self.plant(p, builder.model())?;
            builder = builder.plant(model, settings);
        }
        if let Some(a) = &drc.approach {
            builder = self.approach(builder, a)?;
        }
        builder = self.safety(builder)?;
        Ok((builder, origins))
    }

    /// How `[robot]`'s URDF loads (its locked joints); a plant's own URDF
    /// loads the same way.
    fn load_options(&self) -> LoadOptions {
        let r = &self.spec.robot;
        let mut options = LoadOptions {
            locked: r.lock.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            require_meshes: r.require_meshes,
            ..LoadOptions::default()
        };
        for (name, dir) in &r.packages {
            options = options.package(name, self.folder().join(dir));
        }
        options
    }

    fn robot(&self) -> Result<(Model, crate::model::FrameId), ScenarioError> {
        let s = &self.spec;
        let urdf = self.folder().join(&s.robot.urdf);
        if !urdf.is_file() {
            return Err(self.field_error("robot.urdf", Rule::NoFile(urdf.clone())));
        }
        let mut model = self
            .loaded
            .get(&urdf, &self.load_options())
            .map_err(|e| self.field_error("robot.urdf", e))?;
        if let Some(l) = &s.limits {
            if let Some(e) = &l.effort {
                model.set_effort_limits(e).map_err(|x| {
                    let field = match &x {
                        crate::model::ModelError::EffortLimit { index, .. } => {
                            format!("limits.effort[{index}]")
                        }
                        _ => "limits.effort".to_string(),
                    };
                    self.field_error(field, x)
                })?;
            }
        }
        let tool = model
            .frame_id(&s.robot.tool)
            .map_err(|e| self.field_error("robot.tool", e))?;
        if let Some(t) = self.tool()? {
            model = self.mount_tool(model, &t)?;
        }
        Ok((model, tool))
    }

    /// `[[environment]]` and `[[hole]]` as objects (a hole is five, a bore
    /// one).
    fn objects(&self) -> Result<(Vec<EnvObject>, Origins), ScenarioError> {
        let s = &self.spec;
        let mut objects = Vec::new();
        let mut origins = Origins::default();
        for (i, o) in s.environment.iter().enumerate() {
            let shape = self.shape(&o.shape, i)?;
            let mut obj = EnvObject::new(
                o.name.clone(),
                shape,
                Se3::from_rpy_xyz(o.rpy, o.position),
                o.stiffness,
            )
            .with_damping(o.damping)
            .with_friction(o.friction);
            obj.static_friction = o.static_friction;
            if let Some([a, b]) = o.active {
                obj = obj.active_between(a, b);
            }
            objects.push(obj);
            origins
                .objects
                .push(crate::field::FieldPath::root().under_index("environment", i));
        }
        self.holes(&mut objects, &mut origins)?;
        Ok((objects, origins))
    }

    /// `environment[i].shape` as the contact model's shape.
    fn shape(&self, shape: &ShapeSpec, i: usize) -> Result<EnvShape, ScenarioError> {
        Ok(match shape {
            ShapeSpec::Plane { normal } => EnvShape::Plane {
                normal: v3(*normal),
            },
            ShapeSpec::Box { size } => EnvShape::Box {
                half_extents: v3(*size) * 0.5,
            },
            ShapeSpec::Sphere { radius } => EnvShape::Sphere { radius: *radius },
            ShapeSpec::Cylinder { radius, length } => EnvShape::Cylinder {
                radius: *radius,
                length: *length,
            },
            ShapeSpec::Mesh { file, scale, solid } => {
                let field = |f: &str| format!("environment[{i}].shape.{f}");
                let scale = match scale {
                    None => Vector3::repeat(1.0),
                    Some(GainSpec::All(x)) => Vector3::repeat(*x),
                    Some(GainSpec::Each(v)) if v.len() == 3 => Vector3::new(v[0], v[1], v[2]),
                    Some(GainSpec::Each(v)) => {
                        return Err(self.field_error(
                            field("scale"),
                            Rule::Count {
                                allowed: &[1, 3],
                                got: v.len(),
                            },
                        ))
                    }
                };
                if !scale.iter().all(|x| x.is_finite() && *x > 0.0) {
                    let values = scale.iter().copied().collect();
                    let rule = Rule::Range {
                        values,
                        unit: "",
                        bound: Bound::Positive,
                    };
                    return Err(self.field_error(field("scale"), rule));
                }
                let path = self.folder().join(file);
                let mesh = crate::contact::mesh::read_mesh(&path, &scale)
                    .map_err(|e| self.field_error(field("file"), e))?;
                EnvShape::Mesh {
                    mesh: std::sync::Arc::new(mesh),
                    source: path.display().to_string(),
                    solid: solid.unwrap_or(true),
                }
            }
            ShapeSpec::Bore {
                radius,
                depth,
                chamfer,
                outer_radius,
            } => EnvShape::Bore(crate::contact::Bore {
                radius: *radius,
                depth: *depth,
                chamfer: *chamfer,
                outer_radius: outer_radius.unwrap_or(radius + chamfer + BORE_RIM),
            }),
        })
    }

    /// Each `[[hole]]` as its five wall objects.
    fn holes(
        &self,
        objects: &mut Vec<EnvObject>,
        origins: &mut Origins,
    ) -> Result<(), ScenarioError> {
        let s = &self.spec;
        for (i, h) in s.hole.iter().enumerate() {
            for (f, v) in [
                ("half_width", h.half_width),
                ("depth", h.depth),
                ("thickness", h.thickness),
            ] {
                if !v.is_finite() || v <= 0.0 {
                    return Err(self.field_error(
                        format!("hole[{i}].{f}"),
                        Rule::range(v, " m", Bound::Positive),
                    ));
                }
            }
            let entry = Se3::from_rpy_xyz(h.rpy, h.entry);
            for p in hole(
                &h.name,
                &entry,
                h.half_width,
                h.depth,
                h.thickness,
                h.stiffness,
            ) {
                objects.push(p.with_damping(h.damping).with_friction(h.friction));
                origins
                    .objects
                    .push(crate::field::FieldPath::root().under_index("hole", i));
            }
        }
        Ok(())
    }

    fn mode(&self) -> Result<DelayMode, ScenarioError> {
        let d = &self.spec.drc;
        Ok(match d.mode {
            ModeSpec::Scalar => DelayMode::Scalar,
            ModeSpec::SurfaceNormal => DelayMode::SurfaceNormal,
            ModeSpec::Directional => {
                let n = d.normal.ok_or_else(|| {
                    self.field_error("drc.normal", Rule::RequiredBy("drc.mode = \"directional\""))
                })?;
                DelayMode::Directional { normal: v3(n) }
            }
        })
    }

    /// The tool's mass and centre of mass in `frame`'s axes, from `[tool]`
    /// (mounted at `robot.tool`): what a sensor at `frame` carries.
    fn tool_load(
        &self,
        model: &Model,
        frame: crate::model::FrameId,
    ) -> Result<crate::sensor_processing::ToolLoad, ScenarioError> {
        let none = crate::sensor_processing::ToolLoad {
            mass: 0.0,
            com: Vector3::zeros(),
        };
        let Some(t) = self.tool()? else {
            return Ok(none);
        };
        let com_tool = t.com;
        let tool = model
            .frame_id(&self.spec.robot.tool)
            .map_err(|e| self.field_error("robot.tool", e))?;
        // Both frames at the start pose: their relative placement is fixed
        // when they are on one body (a sensor between them moves with it).
        let mut data = crate::Data::new(model);
        let q0 = &self.spec.robot.initial_q;
        let placed = crate::dynamics::forward_kinematics(model, &mut data, q0).and_then(|_| {
            Ok((
                crate::dynamics::frame_placement(model, &data, tool)?,
                crate::dynamics::frame_placement(model, &data, frame)?,
            ))
        });
        let (world_tool, world_sensor) =
            placed.map_err(|e| self.field_error("robot.initial_q", e))?;
        if model.frame(tool).joint != model.frame(frame).joint {
            return Err(self.field_error(
                "sensor.frame",
                Rule::OffTool {
                    frame: model.frame(frame).name.clone(),
                    tool: self.spec.robot.tool.clone(),
                },
            ));
        }
        let com = world_sensor.inverse_transform_point(&world_tool.transform_point(&com_tool));
        Ok(crate::sensor_processing::ToolLoad { mass: t.mass, com })
    }

    /// The frame `name` of `model` (the tool frame without one), its
    /// error naming `field`.
    fn frame_of(
        &self,
        model: &Model,
        field: &str,
        name: Option<&String>,
    ) -> Result<crate::model::FrameId, ScenarioError> {
        model
            .frame_id(name.unwrap_or(&self.spec.robot.tool))
            .map_err(|e| self.field_error(field, e))
    }

    /// `[sensor]`: the simulated wrist sensor's settings and frame.
    fn wrist_sensor(
        &self,
        model: &Model,
    ) -> Result<
        (
            Option<crate::sim::SensorSettings>,
            Option<crate::model::FrameId>,
        ),
        ScenarioError,
    > {
        let s = &self.spec;
        Ok(match &s.sensor {
            None => (None, None),
            Some(spec) => {
                let frame = self.frame_of(model, "sensor.frame", spec.frame.as_ref())?;
                let mut settings = crate::sim::SensorSettings::new(frame);
                settings.load = self.tool_load(model, frame)?;
                if let Some(b) = spec.bias {
                    settings.bias = crate::sensor_processing::Wrench::from_array(b);
                }
                settings.noise_force = spec.noise_force.unwrap_or(0.0);
                settings.noise_torque = spec.noise_torque.unwrap_or(0.0);
                settings.bandwidth = spec.bandwidth;
                settings.latency = spec.latency.unwrap_or(0.0);
                settings.rate = spec.rate;
                settings.range = spec.range;
                settings.seed = spec.seed.unwrap_or(0);
                settings.dropout = spec.dropout.map(|[a, b]| (a, b));
                settings.validate().map_err(|e| {
                    let field = match &e {
                        crate::sim::SimError::Setting { name, .. } => format!("sensor.{name}"),
                        _ => "sensor".to_string(),
                    };
                    self.field_error(field, e)
                })?;
                (Some(settings), Some(frame))
            }
        })
    }

    /// The contact a section names at `field`, or else the first law's (a
    /// cell with no law: [`Rule::NoLaw`] at `field`).
    fn law_contact(&self, given: Option<&String>, field: &str) -> Result<String, ScenarioError> {
        match (given, self.spec.drc.law.first()) {
            (Some(c), _) => Ok(c.clone()),
            (None, Some(l)) => Ok(l.contact().to_string()),
            (None, None) => Err(self.field_error(field, Rule::NoLaw)),
        }
    }

    /// `[drc.sensor]`: the DRC's force from the wrist sensor, its frame
    /// `[sensor]`'s unless it names one.
    fn force_sensing(
        &self,
        model: &Model,
        sensor_frame: Option<crate::model::FrameId>,
    ) -> Result<Option<crate::drc::ForceSensing>, ScenarioError> {
        let s = &self.spec;
        let drc = &s.drc;
        let Some(ds) = &drc.sensor else {
            return Ok(None);
        };
        let contact = self.law_contact(ds.contact.as_ref(), "drc.sensor.contact")?;
        let frame = match (&ds.frame, sensor_frame) {
            (None, Some(f)) => f,
            (name, _) => self.frame_of(model, "drc.sensor.frame", name.as_ref())?,
        };
        let mut sensing = crate::drc::ForceSensing::new(&contact, frame);
        if ds.compensate_tool.unwrap_or(true) {
            let known = self.tool_load(model, frame)?;
            sensing.tool = crate::sensor_processing::ToolLoad {
                mass: ds.tool_mass.unwrap_or(known.mass),
                com: ds.tool_com.map(v3).unwrap_or(known.com),
            };
        }
        sensing.tare_samples = ds.tare_samples.unwrap_or(0);
        sensing.lowpass_hz = match ds.lowpass {
            None => sensing.lowpass_hz,
            Some(0.0) => None,
            Some(f) => Some(f),
        };
        sensing.normal = ds.normal.map(v3);
        Ok(Some(sensing))
    }

    /// `[drc.force_estimate]`: the DRC's force from the joint torques.
    fn force_estimate(
        &self,
        model: &Model,
    ) -> Result<Option<crate::drc::ForceEstimation>, ScenarioError> {
        let drc = &self.spec.drc;
        let Some(fe) = &drc.force_estimate else {
            return Ok(None);
        };
        let contact = self.law_contact(fe.contact.as_ref(), "drc.force_estimate.contact")?;
        let frame = self.frame_of(model, "drc.force_estimate.frame", fe.frame.as_ref())?;
        let mut e = crate::drc::ForceEstimation::new(&contact, frame);
        e.point = fe.point.map(v3).unwrap_or(e.point);
        e.gain = fe.gain.unwrap_or(e.gain);
        e.friction = fe.friction.clone().unwrap_or(e.friction);
        e.tare_samples = fe.tare_samples.unwrap_or(e.tare_samples);
        e.tare_speed = fe.tare_speed.unwrap_or(e.tare_speed);
        e.normal = fe.normal.map(v3);
        Ok(Some(e))
    }

    /// `[sensor]`, `[drc.sensor]`, `[drc.force_estimate]`, `[drc.watchdog]` and
    /// `drc.torque_rate_limit` on the builder.
    fn safety(&self, mut builder: CellBuilder) -> Result<CellBuilder, ScenarioError> {
        let s = &self.spec;
        let model = builder.model().clone();
        let (sensor, sensor_frame) = self.wrist_sensor(&model)?;
        if let Some(settings) = sensor {
            builder = builder.sensor(settings);
        }
        let drc = &s.drc;
        if let Some(sensing) = self.force_sensing(&model, sensor_frame)? {
            builder = builder.force_sensing(sensing);
        }
        if let Some(estimate) = self.force_estimate(&model)? {
            builder = builder.force_estimate(estimate);
        }
        if let Some(w) = drc.watchdog {
            builder = builder.watchdog(w);
        }
        if let Some(search) = &drc.search {
            builder = builder.search(crate::drc::SearchSettings {
                axis: v3(search.axis),
                pitch: search.pitch,
                speed: search.speed,
                radius: search.radius,
                contacts: search.contacts.clone(),
            });
        }
        Ok(builder.torque_rate_limit(drc.torque_rate_limit))
    }

    /// The environment object `name`, as the scenario places it (a hole's
    /// parts among them); else a [`Rule::NoObject`] of `drc.approach`
    /// that lists every object there is.
    fn object_named(&self, name: &str) -> Result<EnvObject, ScenarioError> {
        let objects = self.objects()?.0;
        let known = objects.iter().map(|o| o.name.clone()).collect();
        objects.into_iter().find(|o| o.name == name).ok_or_else(|| {
            let name = name.to_string();
            self.field_error("drc.approach", Rule::NoObject { name, known })
        })
    }

    /// The surface the path is planned on, as an object (the plan's own,
    /// not the environment's, which the grid and the real cell move): a
    /// raster's plane, or a surface path's cylinder or sphere (1 km long:
    /// only its face near the touch matters); a projected part's is its
    /// object, as the scenario places it, and so is an insertion's: the
    /// object of the approach's `contact` (a hole's bottom). Its errors
    /// name `drc.approach`.
    fn planned_surface(&self, contact: &str) -> Result<EnvObject, ScenarioError> {
        let err = |reason: Rule| self.field_error("drc.approach", reason);
        let surface = match &self.spec.path {
            PathSpec::ApproachInsert { .. } => {
                // An insertion plans no surface of its own: the part it
                // seats on is the approach's contact's object (a hole's
                // bottom), as a projected raster's part is its object.
                let o = self.object_named(contact)?;
                return if matches!(o.shape, EnvShape::Bore(_)) {
                    Err(err(Rule::Bore {
                        object: contact.to_string(),
                    }))
                } else {
                    Ok(o)
                };
            }
            PathSpec::Raster { origin, u, v, .. } => {
                let normal = v3(*u).cross(&v3(*v));
                if !(normal.norm() > 0.0 && normal.norm().is_finite()) {
                    return Err(err(Rule::Parallel));
                }
                return Ok(EnvObject::new(
                    "planned",
                    EnvShape::Plane {
                        normal: normal.normalize(),
                    },
                    Se3::new(Matrix3::identity(), v3(*origin)),
                    1.0,
                ));
            }
            PathSpec::SurfaceRaster { surface, .. }
            | PathSpec::SurfacePolyline { surface, .. }
            | PathSpec::Poses {
                surface: Some(surface),
                ..
            } => surface,
            _ => return Err(err(Rule::NoPlannedSurface)),
        };
        let along = |centre: &[f64; 3], axis: &[f64; 3]| {
            let rotation = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &v3(*axis))
                .map_or_else(
                    || Se3::from_rpy_xyz([std::f64::consts::PI, 0.0, 0.0], [0.0; 3]).rotation,
                    |r| r.to_rotation_matrix().into_inner(),
                );
            Se3::new(rotation, v3(*centre))
        };
        let (shape, placement) = match surface {
            SurfaceSpec::Cylinder {
                centre,
                axis,
                radius,
                ..
            } => (
                EnvShape::Cylinder {
                    radius: *radius,
                    length: 1000.0,
                },
                along(centre, axis),
            ),
            SurfaceSpec::Sphere { centre, radius, .. } => (
                EnvShape::Sphere { radius: *radius },
                Se3::new(Matrix3::identity(), v3(*centre)),
            ),
            SurfaceSpec::Projected { object, .. } => {
                return self.object_named(object);
            }
        };
        Ok(EnvObject::new("planned", shape, placement, 1.0))
    }

    /// `[drc.approach]`: the planned surface ([`planned_surface`](Self::planned_surface)),
    /// the contact (default the first law's) and the settings over
    /// [`ApproachSettings::default`].
    ///
    /// [`ApproachSettings::default`]: crate::drc::approach::ApproachSettings
    fn approach(
        &self,
        builder: CellBuilder,
        a: &ApproachSpec,
    ) -> Result<CellBuilder, ScenarioError> {
        let contact = self.law_contact(a.contact.as_ref(), "drc.approach.contact")?;
        let planned = self.planned_surface(&contact)?;
        let d = crate::drc::approach::ApproachSettings::default();
        let settings = crate::drc::approach::ApproachSettings {
            stiffness_bound: a.stiffness_bound.unwrap_or(d.stiffness_bound),
            surface_uncertainty: a.surface_uncertainty.unwrap_or(d.surface_uncertainty),
            ramp: a.ramp.unwrap_or(d.ramp),
            force_loop_rate: a.force_loop_rate.unwrap_or(d.force_loop_rate),
            impact: a.impact.unwrap_or(d.impact),
            regulate: a.regulate.unwrap_or(d.regulate),
        };
        Ok(builder.approach(planned, &contact, settings))
    }

    /// `[plant.payload]`, its frame found in `model`.
    fn payload(
        &self,
        p: &super::spec::PlantSpec,
        model: &crate::model::Model,
        err: &dyn Fn(&str, Reason) -> ScenarioError,
    ) -> Result<Option<crate::sim::Payload>, ScenarioError> {
        use crate::sim::Payload;
        Ok(match &p.payload {
            None => None,
            Some(pl) => {
                let name = pl
                    .frame
                    .clone()
                    .unwrap_or_else(|| self.spec.robot.tool.clone());
                let frame = model
                    .frame_id(&name)
                    .map_err(|e| self.field_error("plant.payload.frame", e))?;
                let com = pl.com.unwrap_or([0.0; 3]);
                let moments = pl.inertia.unwrap_or([0.0; 3]);
                if let Some((f, rule)) = body_fault(pl.mass, com, moments) {
                    return Err(err(&format!("payload.{f}"), rule.into()));
                }
                Some(Payload {
                    frame,
                    mass: pl.mass,
                    com: v3(com),
                    inertia: nalgebra::Matrix3::from_diagonal(&v3(moments)),
                })
            }
        })
    }

    /// `[plant.elasticity]`, its joints found in `model` by name (checked
    /// by [`PlantSettings::validate`](crate::sim::PlantSettings::validate)).
    fn elasticity(
        &self,
        p: &super::spec::PlantSpec,
        model: &crate::model::Model,
    ) -> Result<Vec<crate::sim::ElasticJoint>, ScenarioError> {
        let mut joints = Vec::new();
        for (name, e) in p.elasticity.iter().flatten() {
            let joint = model
                .joint_index(name)
                .map_err(|err| self.field_error(format!("plant.elasticity.{name}"), err))?;
            joints.push(crate::sim::ElasticJoint {
                joint,
                stiffness: e.stiffness,
                damping: e.damping,
                motor_inertia: e.motor_inertia,
                torque_gain: e.torque_gain,
                torque_damping: e.torque_damping,
            });
        }
        // Velocity order, whatever the table's.
        joints.sort_by_key(|j| j.joint);
        Ok(joints)
    }

    /// `[plant]` as the plant's model changes and settings, checked.
    fn plant(
        &self,
        p: &super::spec::PlantSpec,
        model: &crate::model::Model,
    ) -> Result<(crate::sim::PlantModel, crate::sim::PlantSettings), ScenarioError> {
        use crate::sim::{PlantModel, PlantSettings};
        let err = |field: &str, reason: Reason| self.field_error(format!("plant.{field}"), reason);
        let nv = model.nv();
        let payload = self.payload(p, model, &err)?;
        let coulomb = coulomb(p, model, &err)?;
        let d = PlantSettings::default();
        let settings = PlantSettings {
            joint_stops: p.joint_stops.unwrap_or(d.joint_stops),
            coulomb,
            stiction: p.stiction.unwrap_or(d.stiction),
            viscous: p.viscous.as_ref().map(|v| v.values(nv)).unwrap_or_default(),
            armature: p
                .armature
                .as_ref()
                .map(|v| v.values(nv))
                .unwrap_or_default(),
            torque_latency: p.torque_latency.unwrap_or(d.torque_latency),
            torque_bandwidth: p.torque_bandwidth,
            torque_noise: p.torque_noise.unwrap_or(d.torque_noise),
            seed: p.seed.unwrap_or(d.seed),
            servo: p.servo,
            torque_sensor: p.torque_sensor.clone(),
            elasticity: self.elasticity(p, model)?,
        };
        settings.validate(nv).map_err(|e| {
            // An elastic joint's field sits under its name.
            let field = match (e.joint, e.field.strip_prefix("elasticity")) {
                (Some(j), Some(leaf)) => {
                    format!("elasticity.{}{leaf}", model.joint_names()[j])
                }
                _ => e.field.to_string(),
            };
            err(&field, e.into())
        })?;
        let mut link_scales = Vec::new();
        for (link, f) in p.link_mass_scale.iter().flatten() {
            let frame = model
                .frame_id(link)
                .map_err(|e| self.field_error(format!("plant.link_mass_scale.{link}"), e))?;
            link_scales.push((frame, *f));
        }
        let own = match &p.urdf {
            None => None,
            Some(file) => {
                let path = self.folder().join(file);
                let own = self
                    .loaded
                    .get(&path, &self.load_options())
                    .map_err(|e| err("urdf", e.into()))?;
                // The tool is on the plant as on the controller's model.
                match self.tool()? {
                    Some(t) => Some(self.mount_tool(own, &t)?),
                    None => Some(own),
                }
            }
        };
        let plant_model = PlantModel {
            model: own,
            payload,
            mass_scale: p.mass_scale.unwrap_or(1.0),
            link_scales,
        };
        // Applied here too for `plant_parts` (the MuJoCo plant's build),
        // which builds no cell; the error names its own field.
        plant_model.apply(model).map_err(|e| {
            let field = format!("plant.{}", e.field().unwrap_or("urdf"));
            self.field_error(field, e)
        })?;
        Ok((plant_model, settings))
    }

    fn torque_limits(&self) -> Result<Option<TorqueLimits>, ScenarioError> {
        let Some(q) = &self.spec.qp else {
            return Ok(None);
        };
        if !q.enable {
            if q.path_timing {
                return Err(self.field_error("qp.path_timing", Rule::Requires("qp.enable = true")));
            }
            return Ok(None);
        }
        let d = QpSettings::default();
        let dj = crate::qp::JointLimitSettings::default();
        for (field, given) in [
            ("qp.joint_limit_margin", q.joint_limit_margin.is_some()),
            (
                "qp.joint_limit_acceleration",
                q.joint_limit_acceleration.is_some(),
            ),
        ] {
            if given && !q.joint_limits {
                return Err(self.field_error(field, Rule::Requires("qp.joint_limits = true")));
            }
        }
        let qp = QpSettings {
            joint_limits: q.joint_limits.then(|| crate::qp::JointLimitSettings {
                margin: q.joint_limit_margin.unwrap_or(dj.margin),
                acceleration: q.joint_limit_acceleration.unwrap_or(dj.acceleration),
            }),
            regularization: q.regularization.unwrap_or(d.regularization),
            deadline: q.time_limit.map(Deadline::WallClock).unwrap_or(d.deadline),
            max_iter: q.max_iter.unwrap_or(d.max_iter),
            tolerance: q.tolerance.unwrap_or(d.tolerance),
            joint_acceleration_limit: q.joint_acceleration_limit.or(d.joint_acceleration_limit),
            path_rate_change_limit: q.path_rate_change_limit.unwrap_or(d.path_rate_change_limit),
        };
        Ok(Some(TorqueLimits {
            qp,
            path_timing: q.path_timing,
        }))
    }

    /// `[sim]` over [`SimSettings::default`]; the control period defaults to `dt`.
    pub fn sim_settings(&self) -> SimSettings {
        let d = SimSettings::default();
        let spec = self.spec.sim.clone().unwrap_or_default();
        let dt = spec.dt.unwrap_or(d.dt);
        SimSettings {
            dt,
            duration: spec.duration.unwrap_or(d.duration),
            integrator: spec.integrator.unwrap_or(d.integrator),
            control: match spec.control_period {
                None => ControlRate::Period(dt),
                Some(ControlSpec::Period(p)) => ControlRate::Period(p),
                Some(ControlSpec::Named(ContinuousControl::Continuous)) => ControlRate::Continuous,
            },
            max_omega_h: spec.max_omega_h.unwrap_or(d.max_omega_h),
            max_substeps: spec.max_substeps.unwrap_or(d.max_substeps),
            contact_integration: spec.contact_integration.unwrap_or(d.contact_integration),
        }
    }

    /// `[plant]` resolved and checked: the plant's model changes (over the
    /// controller's model) and its settings, [`PlantModel::default`] and
    /// [`PlantSettings::default`] without the table. What an outside engine
    /// (`delayref.mujoco`) builds its plant from.
    ///
    /// [`PlantModel::default`]: crate::sim::PlantModel
    /// [`PlantSettings::default`]: crate::sim::PlantSettings
    pub fn plant_parts(
        &self,
    ) -> Result<(crate::sim::PlantModel, crate::sim::PlantSettings), ScenarioError> {
        let (model, _) = self.robot()?;
        match &self.spec.plant {
            None => Ok(Default::default()),
            Some(p) => self.plant(p, &model),
        }
    }

    /// The plant's URDF file: `plant.urdf`, else `robot.urdf`, resolved
    /// against the scenario's folder.
    pub fn plant_urdf(&self) -> std::path::PathBuf {
        let file = self
            .spec
            .plant
            .as_ref()
            .and_then(|p| p.urdf.as_ref())
            .unwrap_or(&self.spec.robot.urdf);
        self.folder().join(file)
    }

    /// A builder error as `file:line: field: reason`: the field is the
    /// error's own [`FieldPath`](crate::field::FieldPath), its
    /// `environment[i]` (the cell's object `i`) put back to the table it
    /// came from, and the line that of the field (or of what holds it).
    pub(crate) fn cell_error(&self, e: CellError, origins: &Origins) -> ScenarioError {
        let CellError::Setting { field, source } = e else {
            return self.field_error("scenario", Reason::Build(Box::new(e)));
        };
        self.field_error(
            self.locate(field, origins).to_string(),
            Reason::Cell(source),
        )
    }

    /// A cell's field as the file names it.
    fn locate(&self, field: crate::field::FieldPath, origins: &Origins) -> crate::field::FieldPath {
        use crate::field::{FieldPath, Segment};
        // An entry of a per-axis setting written as one number (`kp =
        // 4000`) is that number.
        let field = match field.segments().split_last() {
            Some((Segment::Index(_), parent)) => {
                let parent = FieldPath::from_segments(parent.to_vec());
                let scalar = self.get(&field.to_string()).is_none()
                    && self.get(&parent.to_string()).is_some_and(|v| !v.is_array());
                if scalar {
                    parent
                } else {
                    field
                }
            }
            _ => field,
        };
        if field.head() != Some("environment") {
            return field;
        }
        match field.head_index().and_then(|i| origins.objects.get(i)) {
            Some(table) => {
                FieldPath::from_segments(field.segments()[2..].to_vec()).under_path(table)
            }
            None => field,
        }
    }

    fn point(&self, p: &PointSpec, tool: &Se3, field: &str) -> Result<Vector3<f64>, FieldError> {
        match p {
            PointSpec::At(a) if finite_all(a) => Ok(v3(*a)),
            PointSpec::At(a) => Err((field.into(), Rule::NotFinite { values: a.to_vec() }.into())),
            PointSpec::Named(NamedPoint::Tool) => Ok(tool.translation),
        }
    }

    fn timing(t: &TimingSpec, length: f64) -> Result<Box<dyn TimingLaw>, FieldError> {
        let e = |x: crate::path::PathError| (format!("timing.{}", x.name()), Reason::from(x));
        Ok(match t {
            TimingSpec::Constant { duration } => {
                Box::new(ConstantSpeed::new(length, *duration).map_err(e)?)
            }
            TimingSpec::MinJerk { duration } => {
                Box::new(MinimumJerk::new(length, *duration).map_err(e)?)
            }
            TimingSpec::Trapezoidal { v_max, a_max } => {
                Box::new(Trapezoidal::new(length, *v_max, *a_max).map_err(e)?)
            }
        })
    }

    /// The path of `p` from the tool's pose `tool`, and its start time; a
    /// surface path's surface among `objects`. One arm per `path.type`;
    /// the longer ones are methods of their own.
    fn path(
        &self,
        p: &PathSpec,
        tool: &Se3,
        objects: &[EnvObject],
    ) -> Result<(Box<dyn Path>, f64), FieldError> {
        let r0 = tool.rotation;
        Ok(match p {
            PathSpec::Line {
                start,
                end,
                timing,
                end_rpy,
                start_time,
            } => (self.line((start, end), tool, timing, end_rpy)?, *start_time),
            PathSpec::Polyline {
                waypoints,
                blend_radius,
                timing,
                end_rpy,
                start_time,
            } => {
                let pts = waypoints
                    .iter()
                    .enumerate()
                    .map(|(i, w)| self.point(w, tool, &format!("waypoints[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                let curve = Curve::polyline(&pts, *blend_radius).map_err(geo)?;
                (timed(curve, timing, r0, end_rot(end_rpy, r0))?, *start_time)
            }
            PathSpec::Arc {
                center,
                axis,
                start,
                angle,
                timing,
                start_time,
            } => {
                let a = self.point(start, tool, "start")?;
                let curve = Curve::arc(v3(*center), v3(*axis), a, *angle).map_err(geo)?;
                (timed(curve, timing, r0, r0)?, *start_time)
            }
            PathSpec::Raster {
                origin,
                u,
                v,
                width,
                height,
                spacing,
                approach_height,
                timing,
                start_time,
            } => {
                let plane = (v3(*origin), v3(*u), v3(*v));
                let curve = raster(plane, (*width, *height, *spacing), *approach_height, tool)?;
                (timed(curve, timing, r0, r0)?, *start_time)
            }
            PathSpec::SurfaceRaster {
                surface,
                origin,
                width,
                height,
                spacing,
                depth,
                approach_height,
                tool_tilt,
                timing,
                start_time,
            } => {
                let rect = (
                    [origin[0], origin[0] + width],
                    [origin[1], origin[1] + height],
                );
                let surface = surface_of(surface, objects, rect, &tool.translation)?;
                check_press(*depth, *approach_height)?;
                // The raster in surface coordinates (u, v, h): the plane h = −depth.
                let first = Vector3::new(origin[0], origin[1], -depth);
                let (corners, step) = Curve::raster_waypoints(
                    first,
                    Vector3::x(),
                    Vector3::y(),
                    *width,
                    *height,
                    *spacing,
                )
                .map_err(geo)?;
                let press = (*depth, *approach_height, *tool_tilt);
                SurfacePlan::new(corners, 0.5 * step * (1.0 - 1e-9), press).boxed(
                    surface,
                    &tool.translation,
                    (timing, *start_time),
                )?
            }
            PathSpec::SurfacePolyline {
                surface,
                waypoints,
                blend_radius,
                depth,
                approach_height,
                tool_tilt,
                timing,
                start_time,
            } => {
                let press = (*depth, *approach_height, *tool_tilt);
                let on = (surface, objects, &tool.translation);
                surface_polyline(on, waypoints, *blend_radius, press, (timing, *start_time))?
            }
            PathSpec::Poses {
                file,
                timing,
                surface,
                start_time,
            } => {
                let on = (surface.as_ref(), objects);
                (self.poses(file, timing.as_ref(), on, tool)?, *start_time)
            }
            PathSpec::ApproachInsert {
                start,
                entry,
                axis,
                standoff,
                depth,
                blend_radius,
                timing,
                start_time,
            } => {
                let a = self.point(start, tool, "start")?;
                let c = Curve::approach_insert(
                    a,
                    v3(*entry),
                    v3(*axis),
                    *standoff,
                    *depth,
                    *blend_radius,
                )
                .map_err(geo)?;
                (timed(c, timing, r0, r0)?, *start_time)
            }
        })
    }

    /// `path.type = "poses"`: the file read and checked to start at the
    /// tool's pose `tool`, fitted in world coordinates or, with a surface,
    /// in the surface's (the tool keeping the file's orientations), run by
    /// its stamps or by `timing`.
    fn poses(
        &self,
        file: &str,
        timing: Option<&TimingSpec>,
        (surface, objects): (Option<&SurfaceSpec>, &[EnvObject]),
        tool: &Se3,
    ) -> Result<Box<dyn Path>, FieldError> {
        let path = self.folder().join(file);
        if !path.is_file() {
            return Err(("file".into(), Rule::NoFile(path).into()));
        }
        let list = PoseList::from_csv_file(&path)
            .map_err(|e| ("file".to_string(), Reason::Poses(Box::new(e))))?;
        let first = list.poses[0];
        let distance = (first.position - tool.translation).norm();
        let turn =
            crate::spatial::rotation_log(&(tool.rotation.transpose() * first.rotation)).norm();
        if !(distance <= 1e-3 && turn <= 1f64.to_radians()) {
            let degrees = turn.to_degrees();
            let line = list.lines[0];
            return Err((
                "file".into(),
                Rule::PoseStart {
                    line,
                    distance,
                    degrees,
                }
                .into(),
            ));
        }
        let list = match surface {
            None => list,
            Some(spec) => {
                let (u, v) = spec_plane_ranges(spec, &list);
                let surface = surface_of(spec, objects, (u, v), &tool.translation)?;
                let coordinates = list
                    .poses
                    .iter()
                    .map(|p| crate::path::Pose {
                        position: surface.coordinates(&p.position),
                        rotation: p.rotation,
                    })
                    .collect();
                let plan = PoseList {
                    poses: coordinates,
                    ..list
                };
                let fit = pose_fit(&plan, timing)?;
                let path = crate::path::SurfacePath::of_plan(surface, Box::new(fit))
                    .with_plan_orientation();
                return Ok(Box::new(path));
            }
        };
        Ok(Box::new(pose_fit(&list, timing)?))
    }

    /// `path.type = "line"`: a constant-speed line with fixed orientation is
    /// the paper's `g(l) = b·l` exactly ([`StraightLine`]); any other timing
    /// or an end orientation makes it a timed curve.
    fn line(
        &self,
        (start, end): (&PointSpec, &PointSpec),
        tool: &Se3,
        timing: &TimingSpec,
        end_rpy: &Option<[f64; 3]>,
    ) -> Result<Box<dyn Path>, FieldError> {
        let (a, b) = (
            self.point(start, tool, "start")?,
            self.point(end, tool, "end")?,
        );
        let r0 = tool.rotation;
        if let (TimingSpec::Constant { duration }, None) = (timing, end_rpy) {
            let line = StraightLine::new(a, b, *duration, r0).map_err(|e| match e.name() {
                "duration" => ("timing.duration".to_string(), e.into()),
                _ => geo(e),
            })?;
            Ok(Box::new(line))
        } else {
            timed(
                Curve::line(a, b).map_err(geo)?,
                timing,
                r0,
                end_rot(end_rpy, r0),
            )
        }
    }

    // About 100 lines: one match arm per `inner.type`.
    fn inner(i: &InnerSpec) -> Result<InnerLoopConfig, FieldError> {
        let gain3 = |g: &GainSpec, f: &str| -> Result<Vector3<f64>, FieldError> {
            match g {
                GainSpec::All(x) => Ok(Vector3::repeat(*x)),
                GainSpec::Each(v) if v.len() == 3 => Ok(Vector3::new(v[0], v[1], v[2])),
                GainSpec::Each(v) => Err((
                    f.to_string(),
                    Rule::Count {
                        allowed: &[1, 3],
                        got: v.len(),
                    }
                    .into(),
                )),
            }
        };
        let gain6 = |g: &GainSpec, f: &str| -> Result<nalgebra::Vector6<f64>, FieldError> {
            match g {
                GainSpec::All(x) => Ok(nalgebra::Vector6::repeat(*x)),
                GainSpec::Each(v) if v.len() == 6 => Ok(nalgebra::Vector6::from_column_slice(v)),
                GainSpec::Each(v) => Err((
                    f.to_string(),
                    Rule::Count {
                        allowed: &[1, 6],
                        got: v.len(),
                    }
                    .into(),
                )),
            }
        };
        Ok(match i {
            InnerSpec::TaskPd {
                kp,
                kd,
                kr,
                kw,
                joint_damping,
                gravity_compensation,
            } => {
                let zero = GainSpec::All(0.0);
                InnerLoopConfig::TaskPd(TaskPdGains {
                    kp: gain3(kp, "kp")?,
                    kd: gain3(kd, "kd")?,
                    kr: gain3(kr.as_ref().unwrap_or(&zero), "kr")?,
                    kw: gain3(kw.as_ref().unwrap_or(&zero), "kw")?,
                    joint_damping: *joint_damping,
                    gravity_compensation: *gravity_compensation,
                })
            }
            InnerSpec::JointCt {
                kp,
                kd,
                ik_gain,
                ik_damping,
                null_gain,
            } => {
                let d = JointCtGains::default();
                InnerLoopConfig::JointCt(JointCtGains {
                    kp: kp.unwrap_or(d.kp),
                    kd: kd.unwrap_or(d.kd),
                    ik_gain: ik_gain.unwrap_or(d.ik_gain),
                    ik_damping: ik_damping.unwrap_or(d.ik_damping),
                    null_gain: null_gain.unwrap_or(d.null_gain),
                    ..d
                })
            }
            InnerSpec::PositionStream {
                ik_gain,
                ik_damping,
                null_gain,
                velocity_scale,
                acceleration_limit,
            } => {
                let d = PositionStreamSettings::default();
                InnerLoopConfig::PositionStream(PositionStreamSettings {
                    ik_gain: ik_gain.unwrap_or(d.ik_gain),
                    ik_damping: ik_damping.unwrap_or(d.ik_damping),
                    null_gain: null_gain.unwrap_or(d.null_gain),
                    velocity_scale: velocity_scale.unwrap_or(d.velocity_scale),
                    acceleration_limit: acceleration_limit.unwrap_or(d.acceleration_limit),
                    ..d
                })
            }
            InnerSpec::Osc {
                kp,
                kd,
                kp_null,
                kd_null,
            } => {
                let d = OperationalSpaceGains::default();
                InnerLoopConfig::Osc(OperationalSpaceGains {
                    kp: kp
                        .as_ref()
                        .map(|g| gain6(g, "kp"))
                        .transpose()?
                        .unwrap_or(d.kp),
                    kd: kd
                        .as_ref()
                        .map(|g| gain6(g, "kd"))
                        .transpose()?
                        .unwrap_or(d.kd),
                    kp_null: kp_null.unwrap_or(d.kp_null),
                    kd_null: kd_null.unwrap_or(d.kd_null),
                    ..d
                })
            }
        })
    }
}
