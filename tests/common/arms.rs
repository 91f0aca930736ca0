//! Test cells on the bundled arms, built with the library API only.
#![allow(dead_code)]

use delayref::contact::{ContactModel, EnvObject, EnvShape, RobotShapes};
use delayref::control::{
    InnerLoop, JointComputedTorque, JointCtGains, OperationalSpace, OperationalSpaceGains,
    PathTracker, TaskPd, TaskPdGains,
};
use delayref::drc::{DrcController, Linear};
use delayref::path::{Curve, MinimumJerk, TimedPath};
use delayref::sim::{Recorder, SimSettings, Simulator};
use delayref::spatial::Se3;
use delayref::{dynamics, Data, Model};
use nalgebra::{Matrix3, Vector3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arm {
    Ur5e,
    Panda,
}

impl Arm {
    pub fn model(self) -> Model {
        self.robot().model().unwrap()
    }
    /// The bundled robot.
    pub fn robot(self) -> delayref::robots::Robot {
        match self {
            Arm::Ur5e => delayref::robots::UR5E,
            Arm::Panda => delayref::robots::PANDA_ARM,
        }
    }
    pub fn tool(self) -> &'static str {
        self.robot().tool
    }
    /// A configuration with the tool pointing down.
    pub fn home(self) -> Vec<f64> {
        self.robot().home.to_vec()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Loop {
    TaskPd,
    JointCt,
    Osc,
}

pub const LOOPS: [Loop; 3] = [Loop::TaskPd, Loop::JointCt, Loop::Osc];
pub const ARMS: [Arm; 2] = [Arm::Ur5e, Arm::Panda];

pub fn inner(model: &Model, arm: Arm, kind: Loop) -> Box<dyn InnerLoop> {
    let tool = model.frame_id(arm.tool()).unwrap();
    let home = arm.home();
    match kind {
        Loop::TaskPd => Box::new(
            TaskPd::new(
                model,
                tool,
                TaskPdGains {
                    kp: Vector3::repeat(3000.0),
                    kd: Vector3::repeat(150.0),
                    // The last wrist link has ~3e-4 kg·m²: with a 1 ms hold,
                    // damping above I/h·2 ≈ 0.6 N·m·s/rad would be unstable.
                    kr: Vector3::repeat(10.0),
                    kw: Vector3::repeat(0.2),
                    joint_damping: 0.1,
                    gravity_compensation: true,
                },
            )
            .unwrap(),
        ),
        Loop::JointCt => {
            Box::new(JointComputedTorque::new(model, tool, JointCtGains::default(), &home).unwrap())
        }
        Loop::Osc => Box::new(
            OperationalSpace::new(model, tool, OperationalSpaceGains::default(), &home).unwrap(),
        ),
    }
}

/// The tool pose at the home configuration.
pub fn home_pose(model: &Model, arm: Arm) -> Se3 {
    let mut data = Data::new(model);
    dynamics::forward_kinematics(model, &mut data, &arm.home()).unwrap();
    dynamics::frame_placement(model, &data, model.frame_id(arm.tool()).unwrap()).unwrap()
}

pub const TOOL_RADIUS: f64 = 0.02;

/// A downward press: the path goes `depth` below the table surface,
/// which sits `gap` below the tool's lowest point.
pub struct Press {
    pub arm: Arm,
    pub inner: Loop,
    pub stiffness: f64,
    pub alphas: Vec<(String, f64)>,
    pub tables: Vec<EnvObject>,
    pub gap: f64,
    pub depth: f64,
    pub path_time: f64,
    pub duration: f64,
    pub with_drc: bool,
    /// Also move this far along +x (into a wall), m.
    pub corner: Option<f64>,
    /// The DRC's rate filter, Hz (none, the library's default, unless set).
    pub rate_filter: Option<f64>,
}

impl Press {
    pub fn new(arm: Arm, inner: Loop, stiffness: f64, alpha: f64) -> Self {
        let model = arm.model();
        let x = home_pose(&model, arm);
        let gap = 0.03;
        let top = x.translation.z - TOOL_RADIUS - gap;
        let table = EnvObject::new(
            "table",
            EnvShape::Plane {
                normal: Vector3::z(),
            },
            Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, top)),
            stiffness,
        )
        .with_damping(0.0);
        Self {
            arm,
            inner,
            stiffness,
            alphas: vec![("table".into(), alpha)],
            tables: vec![table],
            gap,
            depth: 0.05,
            path_time: 2.0,
            duration: 6.0,
            with_drc: true,
            corner: None,
            rate_filter: None,
        }
    }

    pub fn path(&self, model: &Model) -> TimedPath {
        let x = home_pose(model, self.arm);
        let end =
            x.translation - Vector3::new(-self.corner.unwrap_or(0.0), 0.0, self.gap + self.depth);
        let curve = Curve::line(x.translation, end).unwrap();
        let timing = MinimumJerk::new(curve.length(), self.path_time).unwrap();
        TimedPath::new(curve, Box::new(timing), x.rotation, x.rotation).unwrap()
    }

    pub fn run(&self) -> Result<Recorder, delayref::sim::SimError> {
        let model = self.arm.model();
        let tool = model.frame_id(self.arm.tool()).unwrap();
        let contacts =
            ContactModel::new(&model, RobotShapes::Tool(tool), self.tables.clone()).unwrap();
        let names: Vec<String> = contacts.names().iter().map(|s| s.to_string()).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let settings = SimSettings {
            duration: self.duration,
            integrator: delayref::sim::Integrator::Rk4,
            ..SimSettings::default()
        };
        let mut sim = Simulator::new(&model, contacts, settings)?;
        sim.set_state(0.0, &self.arm.home(), &vec![0.0; model.nv()])?;
        let mut rec = Recorder::new(model.nv(), &refs);
        let inner = inner(&model, self.arm, self.inner);
        if self.with_drc {
            let mut drc = DrcController::builder(&model, Box::new(self.path(&model)), inner)
                .contacts(&refs)
                .rate_filter(self.rate_filter);
            for (n, a) in &self.alphas {
                drc = drc.law(n, Box::new(Linear::new(*a).unwrap()));
            }
            let mut drc = drc.build().unwrap();
            sim.run(&mut drc, &mut rec)?;
        } else {
            let mut plain = PathTracker::new(&model, Box::new(self.path(&model)), inner, 0.0);
            sim.run(&mut plain, &mut rec)?;
        }
        Ok(rec)
    }
}

/// Mean of a column over `[from, to)`.
pub fn mean(rec: &Recorder, name: &str, from: f64, to: f64) -> f64 {
    let t = rec.column("t").unwrap();
    let c = rec.column(name).unwrap();
    let (s, n) = t
        .iter()
        .zip(&c)
        .filter(|(ti, _)| **ti >= from && **ti < to)
        .fold((0.0, 0), |(s, n), (_, x)| (s + x, n + 1));
    s / n as f64
}
