//! Scenario → library objects.

use nalgebra::{Matrix3, Vector3};

use super::spec::*;
use super::{Scenario, ScenarioError};
use crate::contact::{hole, ContactModel, EnvObject, EnvShape, RobotShapes};
use crate::control::{
    inverse_kinematics, IkOptions, InnerLoop, JointComputedTorque, JointCtGains, OperationalSpace,
    OperationalSpaceGains, TaskPd, TaskPdGains,
};
use crate::drc::{check_law, Deadband, DelayLaw, DelayMode, DrcController, Linear, Saturating};
use crate::model::{FrameId, LoadOptions, Model};
use crate::path::{
    ConstantSpeed, Curve, MinimumJerk, Path, StraightLine, TimedPath, TimingLaw, Trapezoidal,
};
use crate::sim::{ControlRate, Integrator, SimSettings, Simulator};
use crate::spatial::Se3;
use crate::{dynamics, Data};

/// A built cell, ready to run.
#[derive(Debug)]
pub struct Cell {
    /// The robot.
    pub model: Model,
    /// The tool frame.
    pub tool: FrameId,
    /// The simulator, at the initial state.
    pub simulator: Simulator,
    /// The controller.
    pub controller: DrcController,
    /// Contact names, in index order.
    pub contact_names: Vec<String>,
    /// `(contact, law)` as configured.
    pub laws: Vec<(String, LawSpec)>,
    /// The path sampled densely (for path errors), with its duration.
    pub path_samples: Vec<Vector3<f64>>,
    /// `l_f`, s.
    pub path_duration: f64,
    /// Path start time, s.
    pub path_start: f64,
    /// Initial joint positions.
    pub initial_q: Vec<f64>,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn finite_all(a: &[f64]) -> bool {
    a.iter().all(|x| x.is_finite())
}

impl Scenario {
    /// Builds the cell: loads the URDF, checks every field, checks that the
    /// path stays inside the workspace (offline IK along it), and assembles
    /// the simulator and the DRC controller.
    pub fn build(&self) -> Result<Cell, ScenarioError> {
        let s = &self.spec;
        let err = |span: Option<std::ops::Range<usize>>, field: &str, reason: String| {
            self.field_error(span, field, reason)
        };
        // --- robot ---------------------------------------------------------
        let urdf = self.folder().join(&s.robot.urdf);
        if !urdf.is_file() {
            return Err(err(
                None,
                "robot.urdf",
                format!("file {} does not exist", urdf.display()),
            ));
        }
        let opts = LoadOptions {
            locked: s.robot.lock.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            ..LoadOptions::default()
        };
        let mut model = Model::from_urdf_file_with(&urdf, &opts)
            .map_err(|e| err(None, "robot.urdf", e.to_string()))?;
        let tool = model
            .frame_id(&s.robot.tool)
            .map_err(|e| err(None, "robot.tool", e.to_string()))?;
        let nv = model.nv();
        if s.robot.initial_q.len() != nv || !finite_all(&s.robot.initial_q) {
            return Err(err(
                None,
                "robot.initial_q",
                format!(
                    "has {} values but the model has {nv} joints ({}), all finite",
                    s.robot.initial_q.len(),
                    model.joint_names().join(", ")
                ),
            ));
        }
        let q0 = s.robot.initial_q.clone();
        if let Some(l) = &s.limits {
            if let Some(e) = &l.get_ref().effort {
                model
                    .set_effort_limits(e)
                    .map_err(|x| err(Some(l.span()), "limits.effort", x.to_string()))?;
            }
        }
        let robot_shapes = match s.robot.contact_links.as_str() {
            "tool" => RobotShapes::Tool(tool),
            "all" => RobotShapes::AllLinks(tool),
            other => {
                return Err(err(
                    None,
                    "robot.contact_links",
                    format!("'{other}' must be \"tool\" or \"all\""),
                ))
            }
        };
        let mut data = Data::new(&model);
        dynamics::forward_kinematics(&model, &mut data, &q0)
            .map_err(|e| err(None, "robot.initial_q", e.to_string()))?;
        let start_pose = dynamics::frame_placement(&model, &data, tool);

        // --- environment -----------------------------------------------------
        let mut objects = Vec::new();
        for (i, o) in s.environment.iter().enumerate() {
            let span = Some(o.span());
            let o = o.get_ref();
            let field = |f: &str| format!("environment[{i}].{f}");
            for (f, v) in [
                ("stiffness", o.stiffness),
                ("damping", o.damping),
                ("friction", o.friction),
            ] {
                if !v.is_finite() || v < 0.0 {
                    return Err(err(
                        span.clone(),
                        &field(f),
                        format!("{v} must be finite and non-negative"),
                    ));
                }
            }
            if !finite_all(&o.position) || !finite_all(&o.rpy) {
                return Err(err(
                    span,
                    &field("position"),
                    "position and rpy must be finite".into(),
                ));
            }
            let shape = match &o.shape {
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
            };
            let mut obj = EnvObject::new(
                o.name.clone(),
                shape,
                Se3::from_rpy_xyz(o.rpy, o.position),
                o.stiffness,
            )
            .with_damping(o.damping)
            .with_friction(o.friction);
            if let Some([a, b]) = o.active {
                obj = obj.active_between(a, b);
            }
            objects.push((obj, span, field("shape")));
        }
        for (i, h) in s.hole.iter().enumerate() {
            let span = Some(h.span());
            let h = h.get_ref();
            for (f, v) in [
                ("half_width", h.half_width),
                ("depth", h.depth),
                ("thickness", h.thickness),
            ] {
                if !v.is_finite() || v <= 0.0 {
                    return Err(err(
                        span.clone(),
                        &format!("hole[{i}].{f}"),
                        format!("{v} must be finite and positive"),
                    ));
                }
            }
            for (f, v) in [
                ("stiffness", h.stiffness),
                ("damping", h.damping),
                ("friction", h.friction),
            ] {
                if !v.is_finite() || v < 0.0 {
                    return Err(err(
                        span.clone(),
                        &format!("hole[{i}].{f}"),
                        format!("{v} must be finite and non-negative"),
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
                objects.push((
                    p.with_damping(h.damping).with_friction(h.friction),
                    span.clone(),
                    format!("hole[{i}]"),
                ));
            }
        }
        let env: Vec<EnvObject> = objects.iter().map(|(o, _, _)| o.clone()).collect();
        let contacts = ContactModel::new(&model, robot_shapes, env).map_err(|e| {
            // Name the object's table when the message names it.
            let at = objects
                .iter()
                .find(|(o, _, _)| e.to_string().contains(&format!("'{}'", o.name)));
            match at {
                Some((_, span, field)) => err(span.clone(), field, e.to_string()),
                None => err(None, "environment", e.to_string()),
            }
        })?;
        let contact_names: Vec<String> = contacts.names().iter().map(|n| n.to_string()).collect();

        // --- path ------------------------------------------------------------
        let pspan = Some(s.path.span());
        let (path, start_time): (Box<dyn Path>, f64) = self
            .path(s.path.get_ref(), &start_pose)
            .map_err(|(f, r)| err(pspan.clone(), &format!("path.{f}"), r))?;
        if !start_time.is_finite() {
            return Err(err(
                pspan,
                "path.start_time",
                format!("{start_time} must be finite"),
            ));
        }
        let duration = path.duration();
        let samples: Vec<Vector3<f64>> = (0..=2000)
            .map(|k| path.sample(duration * k as f64 / 2000.0).position)
            .collect();

        // --- inner loop ------------------------------------------------------
        let ispan = Some(s.inner.span());
        let (inner, controls_orientation) = self
            .inner(s.inner.get_ref(), &model, tool, &q0)
            .map_err(|(f, r)| err(ispan, &format!("inner.{f}"), r))?;

        // --- workspace check: offline IK along the path -------------------------
        let weight = if controls_orientation { 0.2 } else { 0.0 };
        let mut seed = q0.clone();
        for k in 0..=100 {
            let l = duration * k as f64 / 100.0;
            let g = path.sample(l);
            let target = Se3::new(g.rotation, g.position);
            let opts = IkOptions {
                orientation_weight: weight,
                tolerance: 1e-7,
                max_iter: 300,
            };
            let sol = inverse_kinematics(&model, &mut data, tool, &target, &seed, &opts)
                .map_err(|e| err(pspan.clone(), "path", e.to_string()))?;
            if sol.residual > 1e-3 {
                return Err(err(
                    pspan,
                    "path",
                    format!(
                        "leaves the workspace of '{}': at l = {l:.3} s the point [{:.4}, {:.4}, {:.4}] m cannot be reached (IK residual {:.4})",
                        s.robot.tool, g.position.x, g.position.y, g.position.z, sol.residual
                    ),
                ));
            }
            seed = sol.q;
        }

        // --- delay laws ------------------------------------------------------
        let dspan = Some(s.drc.span());
        let d = s.drc.get_ref();
        let mut laws: Vec<(String, Box<dyn DelayLaw>)> = Vec::new();
        for (i, l) in d.law.iter().enumerate() {
            let field = format!("drc.law[{i}]");
            if !contact_names.iter().any(|n| n == l.contact()) {
                return Err(err(
                    dspan,
                    &format!("{field}.contact"),
                    format!(
                        "no contact named '{}' (contacts: {})",
                        l.contact(),
                        contact_names.join(", ")
                    ),
                ));
            }
            let law: Box<dyn DelayLaw> = match l {
                LawSpec::Linear { alpha, .. } => {
                    Box::new(Linear::new(*alpha).map_err(|e| {
                        err(dspan.clone(), &format!("{field}.alpha"), e.to_string())
                    })?)
                }
                LawSpec::Deadband {
                    alpha, threshold, ..
                } => Box::new(
                    Deadband::new(*alpha, *threshold)
                        .map_err(|e| err(dspan.clone(), &field, e.to_string()))?,
                ),
                LawSpec::Saturating {
                    alpha, max_rate, ..
                } => Box::new(
                    Saturating::new(*alpha, *max_rate)
                        .map_err(|e| err(dspan.clone(), &field, e.to_string()))?,
                ),
            };
            check_law(law.as_ref(), 1e4).map_err(|e| err(dspan.clone(), &field, e.to_string()))?;
            laws.push((l.contact().to_string(), law));
        }
        let mode = match d.mode.as_str() {
            "scalar" => DelayMode::Scalar,
            "directional" => {
                let n = d.normal.ok_or_else(|| {
                    err(
                        dspan.clone(),
                        "drc.normal",
                        "the directional mode needs the surface normal".into(),
                    )
                })?;
                DelayMode::Directional { normal: v3(n) }
            }
            other => {
                return Err(err(
                    dspan,
                    "drc.mode",
                    format!("'{other}' must be \"scalar\" or \"directional\""),
                ))
            }
        };
        let refs: Vec<&str> = contact_names.iter().map(String::as_str).collect();
        let mut controller = DrcController::new(&model, path, inner, start_time, &refs, laws)
            .and_then(|c| c.with_mode(mode))
            .map_err(|e| err(dspan, "drc", e.to_string()))?;
        if let Some(q) = &s.qp {
            let qspan = Some(q.span());
            let q = q.get_ref();
            if q.enable {
                let d = crate::qp::QpSettings::default();
                let settings = crate::qp::QpSettings {
                    regularization: q.regularization.unwrap_or(d.regularization),
                    time_limit: q.time_limit.unwrap_or(d.time_limit),
                    max_iter: q.max_iter.unwrap_or(d.max_iter),
                    tolerance: q.tolerance.unwrap_or(d.tolerance),
                    joint_acceleration_limit: q
                        .joint_acceleration_limit
                        .or(d.joint_acceleration_limit),
                    path_rate_change_limit: q
                        .path_rate_change_limit
                        .unwrap_or(d.path_rate_change_limit),
                };
                controller = controller
                    .with_torque_limits(settings, q.path_timing)
                    .map_err(|e| err(qspan, "qp", e.to_string()))?;
            } else if q.path_timing {
                return Err(err(
                    qspan,
                    "qp.path_timing",
                    "needs qp.enable = true".into(),
                ));
            }
        }

        // --- simulation ------------------------------------------------------
        let sim_spec = s
            .sim
            .as_ref()
            .map(|x| x.get_ref().clone())
            .unwrap_or_default();
        let sspan = s.sim.as_ref().map(|x| x.span());
        let control = match &sim_spec.control_period {
            None => ControlRate::Period(sim_spec.dt),
            Some(ControlSpec::Period(p)) => ControlRate::Period(*p),
            Some(ControlSpec::Named(n)) if n == "continuous" => ControlRate::Continuous,
            Some(ControlSpec::Named(n)) => {
                return Err(err(
                    sspan,
                    "sim.control_period",
                    format!("'{n}' must be a period in s or \"continuous\""),
                ))
            }
        };
        let integrator = match sim_spec.integrator.as_str() {
            "semi_implicit_euler" | "euler" => Integrator::SemiImplicitEuler,
            "rk4" => Integrator::Rk4,
            other => {
                return Err(err(
                    sspan,
                    "sim.integrator",
                    format!("'{other}' must be \"semi_implicit_euler\" or \"rk4\""),
                ))
            }
        };
        let settings = SimSettings {
            dt: sim_spec.dt,
            duration: sim_spec.duration,
            integrator,
            control,
        };
        let mut simulator = Simulator::new(&model, contacts, settings).map_err(|e| {
            let field = match &e {
                crate::sim::SimError::Setting { name, .. } if *name == "dt" => "sim.dt",
                crate::sim::SimError::Setting { name, .. } if *name == "duration" => "sim.duration",
                _ => "sim.control_period",
            };
            err(sspan.clone(), field, e.to_string())
        })?;
        simulator
            .set_state(0.0, &q0, &vec![0.0; nv])
            .map_err(|e| err(None, "robot.initial_q", e.to_string()))?;
        Ok(Cell {
            model,
            tool,
            simulator,
            controller,
            contact_names,
            laws: d
                .law
                .iter()
                .map(|l| (l.contact().to_string(), l.clone()))
                .collect(),
            path_samples: samples,
            path_duration: duration,
            path_start: start_time,
            initial_q: q0,
        })
    }

    fn point(
        &self,
        p: &PointSpec,
        tool: &Se3,
        field: &str,
    ) -> Result<Vector3<f64>, (String, String)> {
        match p {
            PointSpec::At(a) if finite_all(a) => Ok(v3(*a)),
            PointSpec::At(a) => Err((field.into(), format!("{a:?} must be finite"))),
            PointSpec::Named(n) if n == "tool" => Ok(tool.translation),
            PointSpec::Named(n) => Err((
                field.into(),
                format!("'{n}': a point is [x, y, z] or \"tool\""),
            )),
        }
    }

    fn timing(t: &TimingSpec, length: f64) -> Result<Box<dyn TimingLaw>, (String, String)> {
        let e = |x: crate::path::PathError| ("timing".to_string(), x.to_string());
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

    fn path(&self, p: &PathSpec, tool: &Se3) -> Result<(Box<dyn Path>, f64), (String, String)> {
        let geo = |x: crate::path::PathError| ("geometry".to_string(), x.to_string());
        let r0 = tool.rotation;
        let end_rot = |rpy: &Option<[f64; 3]>| {
            rpy.map(|a| Se3::from_rpy_xyz(a, [0.0; 3]).rotation)
                .unwrap_or(r0)
        };
        let timed = |curve: Curve,
                     timing: &TimingSpec,
                     r1: Matrix3<f64>|
         -> Result<Box<dyn Path>, (String, String)> {
            let t = Self::timing(timing, curve.length())?;
            Ok(Box::new(TimedPath::new(curve, t, r0, r1).map_err(geo)?))
        };
        Ok(match p {
            PathSpec::Line {
                start,
                end,
                timing,
                end_rpy,
                start_time,
            } => {
                let (a, b) = (
                    self.point(start, tool, "start")?,
                    self.point(end, tool, "end")?,
                );
                // A constant-speed line with fixed orientation is the paper's g(l) = b·l exactly.
                if let (TimingSpec::Constant { duration }, None) = (timing, end_rpy) {
                    (
                        Box::new(StraightLine::new(a, b, *duration, r0).map_err(geo)?)
                            as Box<dyn Path>,
                        *start_time,
                    )
                } else {
                    (
                        timed(Curve::line(a, b).map_err(geo)?, timing, end_rot(end_rpy))?,
                        *start_time,
                    )
                }
            }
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
                (
                    timed(
                        Curve::polyline(&pts, *blend_radius).map_err(geo)?,
                        timing,
                        end_rot(end_rpy),
                    )?,
                    *start_time,
                )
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
                (
                    timed(
                        Curve::arc(v3(*center), v3(*axis), a, *angle).map_err(geo)?,
                        timing,
                        r0,
                    )?,
                    *start_time,
                )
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
                let (corners, step) =
                    Curve::raster_waypoints(v3(*origin), v3(*u), v3(*v), *width, *height, *spacing)
                        .map_err(geo)?;
                let blend = 0.5 * step * (1.0 - 1e-9);
                let curve = if *approach_height > 0.0 {
                    let n = v3(*u).cross(&v3(*v)).normalize();
                    let mut pts = vec![tool.translation, v3(*origin) + n * *approach_height];
                    pts.extend(corners);
                    Curve::polyline(&pts, blend.min(0.5 * approach_height)).map_err(geo)?
                } else {
                    Curve::polyline(&corners, blend).map_err(geo)?
                };
                (timed(curve, timing, r0)?, *start_time)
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
                (timed(c, timing, r0)?, *start_time)
            }
        })
    }

    fn inner(
        &self,
        i: &InnerSpec,
        model: &Model,
        tool: FrameId,
        q0: &[f64],
    ) -> Result<(Box<dyn InnerLoop>, bool), (String, String)> {
        let gain3 = |g: &GainSpec, f: &str| -> Result<Vector3<f64>, (String, String)> {
            match g {
                GainSpec::All(x) => Ok(Vector3::repeat(*x)),
                GainSpec::Each(v) if v.len() == 3 => Ok(Vector3::new(v[0], v[1], v[2])),
                GainSpec::Each(v) => Err((
                    f.to_string(),
                    format!("needs 1 or 3 values, got {}", v.len()),
                )),
            }
        };
        let gain6 = |g: &GainSpec, f: &str| -> Result<nalgebra::Vector6<f64>, (String, String)> {
            match g {
                GainSpec::All(x) => Ok(nalgebra::Vector6::repeat(*x)),
                GainSpec::Each(v) if v.len() == 6 => Ok(nalgebra::Vector6::from_column_slice(v)),
                GainSpec::Each(v) => Err((
                    f.to_string(),
                    format!("needs 1 or 6 values, got {}", v.len()),
                )),
            }
        };
        let cfg = |e: crate::control::ControlError| ("type".to_string(), e.to_string());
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
                let kr = gain3(kr.as_ref().unwrap_or(&zero), "kr")?;
                let gains = TaskPdGains {
                    kp: gain3(kp, "kp")?,
                    kd: gain3(kd, "kd")?,
                    kr,
                    kw: gain3(kw.as_ref().unwrap_or(&zero), "kw")?,
                    joint_damping: *joint_damping,
                    gravity_compensation: *gravity_compensation,
                };
                (
                    Box::new(TaskPd::new(model, tool, gains).map_err(cfg)?),
                    kr.norm() > 0.0,
                )
            }
            InnerSpec::JointCt {
                kp,
                kd,
                ik_gain,
                ik_damping,
                null_gain,
            } => {
                let d = JointCtGains::default();
                let gains = JointCtGains {
                    kp: kp.unwrap_or(d.kp),
                    kd: kd.unwrap_or(d.kd),
                    ik_gain: ik_gain.unwrap_or(d.ik_gain),
                    ik_damping: ik_damping.unwrap_or(d.ik_damping),
                    null_gain: null_gain.unwrap_or(d.null_gain),
                    ..d
                };
                (
                    Box::new(JointComputedTorque::new(model, tool, gains, q0).map_err(cfg)?),
                    true,
                )
            }
            InnerSpec::Osc {
                kp,
                kd,
                kp_null,
                kd_null,
            } => {
                let d = OperationalSpaceGains::default();
                let gains = OperationalSpaceGains {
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
                };
                (
                    Box::new(OperationalSpace::new(model, tool, gains, q0).map_err(cfg)?),
                    true,
                )
            }
        })
    }
}
