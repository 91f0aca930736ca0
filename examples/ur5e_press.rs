//! A UR5e-class arm presses its tool on a table with each inner loop,
//! through the library API (no scenario file). The path goes 5 cm below
//! the table surface; DRC stalls it where the normal force is 1/α = 10 N.
//!
//! Run: `cargo run --release --example ur5e_press` (CSV files in `out/examples/`).

use delayref::contact::{ContactModel, EnvObject, EnvShape, RobotShapes};
use delayref::control::{
    InnerLoop, JointComputedTorque, JointCtGains, OperationalSpace, OperationalSpaceGains, TaskPd,
    TaskPdGains,
};
use delayref::drc::{DrcController, Linear};
use delayref::path::{Curve, MinimumJerk, TimedPath};
use delayref::sim::{Recorder, SimSettings, Simulator};
use delayref::spatial::Se3;
use delayref::{dynamics, robots, Data};
use nalgebra::{Matrix3, Vector3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = robots::UR5E.model()?;
    let tool = model.frame_id(robots::UR5E.tool)?;
    let home = robots::UR5E.home;
    let mut data = Data::new(&model);
    dynamics::forward_kinematics(&model, &mut data, home)?;
    let start = dynamics::frame_placement(&model, &data, tool)?;
    // Table top 3 cm below the 2 cm tool sphere; stiffness 10 kN/m.
    let top = start.translation.z - 0.02 - 0.03;
    let table = EnvObject::new(
        "table",
        EnvShape::Plane {
            normal: Vector3::z(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, top)),
        1e4,
    )
    .with_damping(20.0)
    .with_friction(0.3);
    let alpha = 0.1;
    std::fs::create_dir_all("out/examples")?;
    let loops: Vec<(&str, Box<dyn InnerLoop>)> = vec![
        (
            "task_pd",
            Box::new(TaskPd::new(
                &model,
                tool,
                TaskPdGains {
                    kp: Vector3::repeat(3000.0),
                    kd: Vector3::repeat(150.0),
                    kr: Vector3::repeat(10.0),
                    kw: Vector3::repeat(0.2),
                    joint_damping: 0.1,
                    gravity_compensation: true,
                },
            )?),
        ),
        (
            "joint_ct",
            Box::new(JointComputedTorque::new(
                &model,
                tool,
                JointCtGains::default(),
                home,
            )?),
        ),
        (
            "osc",
            Box::new(OperationalSpace::new(
                &model,
                tool,
                OperationalSpaceGains::default(),
                home,
            )?),
        ),
    ];
    for (name, inner) in loops {
        let curve = Curve::line(
            start.translation,
            start.translation - Vector3::new(0.0, 0.0, 0.08),
        )?;
        let path = TimedPath::new(
            curve.clone(),
            Box::new(MinimumJerk::new(curve.length(), 2.0)?),
            start.rotation,
            start.rotation,
        )?;
        let contacts = ContactModel::new(&model, RobotShapes::Tool(tool), vec![table.clone()])?;
        let mut sim = Simulator::new(
            &model,
            contacts,
            SimSettings {
                duration: 5.0,
                integrator: delayref::sim::Integrator::Rk4,
                ..SimSettings::default()
            },
        )?;
        sim.set_state(0.0, home, &[0.0; 6])?;
        let mut drc = DrcController::builder(&model, Box::new(path), inner)
            .contacts(["table"])
            .law("table", Box::new(Linear::new(alpha)?))
            .build()?;
        let mut rec = Recorder::new(model.nv(), &["table"]);
        sim.run(&mut drc, &mut rec)?;
        let f = rec.column("F_table").unwrap();
        let t = rec.column("T").unwrap();
        let steady: f64 = f[f.len() - 500..].iter().sum::<f64>() / 500.0;
        let csv = format!("out/examples/ur5e_press_{name}.csv");
        rec.write_csv(std::path::Path::new(&csv))?;
        println!(
            "{name:>9}: steady normal force {steady:.3} N (1/α = {:.1} N), peak {:.2} N, delay {:.2} s → {csv}",
            1.0 / alpha,
            f.iter().cloned().fold(0.0, f64::max),
            t.last().unwrap()
        );
    }
    Ok(())
}
