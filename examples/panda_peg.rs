//! A Panda-class arm inserts a peg (the 2 cm sphere on its flange) into a
//! square hole made of four walls and a bottom, each with its own delay
//! law, through the library API. The hole is 3 mm off the planned axis, so
//! the peg rubs a wall on the way down and then seats on the bottom; DRC
//! settles where Σ αᵢ Fᵢ = 1.
//!
//! Run: `cargo run --release --example panda_peg` (CSV in `out/examples/`).

use delayref::contact::{hole, ContactModel, RobotShapes};
use delayref::control::{OperationalSpace, OperationalSpaceGains};
use delayref::drc::{DrcController, Linear};
use delayref::path::{Curve, MinimumJerk, TimedPath};
use delayref::sim::{Recorder, SimSettings, Simulator};
use delayref::spatial::Se3;
use delayref::{dynamics, robots, Data};
use nalgebra::{Matrix3, Vector3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = robots::PANDA_ARM.model()?;
    let tool = model.frame_id(robots::PANDA_ARM.tool)?;
    let home = robots::PANDA_ARM.home;
    let mut data = Data::new(&model);
    dynamics::forward_kinematics(&model, &mut data, home)?;
    let start = dynamics::frame_placement(&model, &data, tool)?;
    // The planned hole axis is 5 cm in front of the tool; the real hole is 3 mm off it.
    let planned_entry = start.translation + Vector3::new(0.05, 0.0, -0.12);
    let actual_entry = planned_entry + Vector3::new(0.003, 0.0, 0.0);
    let parts = hole(
        "hole",
        &Se3::new(Matrix3::identity(), actual_entry),
        0.0215,
        0.04,
        0.01,
        2e4,
    );
    let names: Vec<String> = parts.iter().map(|p| p.name.clone()).collect();
    // Approach to 3 cm above the entry, then down the axis to 3 cm deep (the
    // sphere's lowest point would be 1 cm below the bottom).
    let curve = Curve::approach_insert(
        start.translation,
        planned_entry,
        -Vector3::z(),
        0.03,
        0.03,
        0.01,
    )?;
    let path = TimedPath::new(
        curve.clone(),
        Box::new(MinimumJerk::new(curve.length(), 3.0)?),
        start.rotation,
        start.rotation,
    )?;
    let contacts = ContactModel::new(&model, RobotShapes::Tool(tool), parts)?;
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut sim = Simulator::new(
        &model,
        contacts,
        SimSettings {
            duration: 6.0,
            integrator: delayref::sim::Integrator::Rk4,
            ..SimSettings::default()
        },
    )?;
    sim.set_state(0.0, home, &[0.0; 7])?;
    let inner = OperationalSpace::new(&model, tool, OperationalSpaceGains::default(), home)?;
    // The bottom's law gives 10 N alone; each wall's 20 N.
    let mut drc = DrcController::builder(&model, Box::new(path), Box::new(inner)).contacts(&refs);
    for n in &names {
        let alpha = if n.ends_with("bottom") { 0.1 } else { 0.05 };
        drc = drc.law(n, Box::new(Linear::new(alpha)?));
    }
    let mut drc = drc.build()?;
    let mut rec = Recorder::new(model.nv(), &refs);
    sim.run(&mut drc, &mut rec)?;
    std::fs::create_dir_all("out/examples")?;
    rec.write_csv(std::path::Path::new("out/examples/panda_peg.csv"))?;
    let mut sum = 0.0;
    for n in &names {
        let f = rec.column(&format!("F_{n}")).unwrap();
        let last = f[f.len() - 200..].iter().sum::<f64>() / 200.0;
        let alpha = if n.ends_with("bottom") { 0.1 } else { 0.05 };
        sum += alpha * last;
        println!(
            "{n:>14}: peak {:7.3} N, final {last:7.3} N",
            f.iter().cloned().fold(0.0, f64::max)
        );
    }
    let t = rec.column("T").unwrap();
    println!("Σ αᵢ Fᵢ at the end = {sum:.4} (DRC equilibrium: 1), delay T = {:.2} s → out/examples/panda_peg.csv", t.last().unwrap());
    Ok(())
}
