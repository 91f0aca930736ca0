//! The wrist force/torque sensor in the loop: the simulator's `[sensor]`
//! (bias, noise, bandwidth, latency, rate) against closed forms, and the
//! DRC's processing chain (`[drc.sensor]`: tare, tool compensation,
//! low-pass) on the polishing task.

use crate::common;

use common::passes::{col, passes};
use delayref::scenario::Scenario;
use nalgebra::{Matrix3, Vector3};

const G: f64 = 9.81;

/// The UR5e's tool0 rotation at polish_ur5e's start pose (the tool points down).
fn start_rotation() -> Matrix3<f64> {
    start_pose().rotation
}

/// tool0's pose at polish_ur5e's start.
fn start_pose() -> delayref::spatial::Se3 {
    let cell = common::bundled("polish_ur5e").build().unwrap();
    let model = cell.model();
    let mut data = delayref::Data::new(model);
    let q = cell.simulator().q().to_vec();
    delayref::dynamics::forward_kinematics(model, &mut data, &q).unwrap();
    let x = delayref::dynamics::frame_placement(model, &data, cell.tool()).unwrap();
    assert!(
        x.rotation[(2, 2)] < -0.999,
        "tool0's z points down: {}",
        x.rotation
    );
    x
}

/// A sensor bias of `along_normal` N along the table normal (world +z),
/// in the sensor's frame, as `[fx, fy, fz, τx, τy, τz]`.
fn bias_along_normal(along_normal: f64) -> String {
    let b = start_rotation().transpose() * Vector3::z() * along_normal;
    format!("[{}, {}, {}, 0.0, 0.0, 0.0]", b.x, b.y, b.z)
}

/// polish_ur5e with a 0.5 kg tool (its centre of mass 5 cm out), a sensor
/// and `drc` lines added to `[drc.sensor]`; `free_air` moves the table 1 m
/// down.
fn with_sensor(tool_mass: f64, sensor: &str, drc: &str, free_air: bool) -> Scenario {
    with_sensor_and_path(tool_mass, sensor, drc, free_air, None)
}

/// [`with_sensor`] with the `[path]` table replaced by `path`'s lines.
fn with_sensor_and_path(
    tool_mass: f64,
    sensor: &str,
    drc: &str,
    free_air: bool,
    path: Option<&str>,
) -> Scenario {
    let mut s = common::edited("polish_ur5e", |s| {
        let s = match path {
            None => s,
            Some(p) => {
                let i = s.find("\n[path]\n").unwrap();
                let j = i + s[i..].find("\n\n").unwrap();
                format!("{}\n[path]\n{p}{}", &s[..i], &s[j..])
            }
        };
        format!(
            "{s}\n[tool]\nshape = {{ type = \"sphere\", radius = 0.02 }}\nmass = {tool_mass}\ncom = [0.0, 0.0, 0.05]\n\n[sensor]\n{sensor}\n\n[drc.sensor]\n{drc}\n"
        )
    });
    if free_air {
        s.set("environment[0].position", "[0.0, 0.0, -0.6]")
            .unwrap();
    }
    if path.is_some() {
        // Not a raster: no planned surface for the approach, nor its
        // "auto" rate filter.
        s.unset("drc.approach").unwrap();
        s.set("drc.rate_filter", "20").unwrap();
    }
    s
}

#[test]
fn at_rest_the_sensor_reads_the_tools_weight_plus_its_bias() {
    // f = Rᵀ m g + b, τ = c × (Rᵀ m g) + b_τ: the sign convention of
    // delayref::sensor_processing (the wrench the tool side applies to the sensor).
    let s = with_sensor(
        0.5,
        "bias = [0.5, -0.4, 3.0, 0.02, -0.03, 0.01]",
        "tare_samples = 0",
        true,
    );
    let mut cell = s.build().unwrap();
    let r = start_rotation();
    let sim = cell.simulator_mut();
    sim.start_plant().unwrap();
    let w = sim.sensor_reading().expect("a reading at the start").wrench;
    let weight = r.transpose() * Vector3::new(0.0, 0.0, -G) * 0.5;
    let want_f = weight + Vector3::new(0.5, -0.4, 3.0);
    let want_t = Vector3::new(0.0, 0.0, 0.05).cross(&weight) + Vector3::new(0.02, -0.03, 0.01);
    assert!(
        (w.force - want_f).norm() < 1e-9,
        "force {:?} vs {want_f:?}",
        w.force
    );
    assert!(
        (w.torque - want_t).norm() < 1e-9,
        "torque {:?} vs {want_t:?}",
        w.torque
    );
    // The tool hangs down: its weight pulls the sensor along its own +z.
    assert!((w.force.z - (0.5 * G + 3.0)).abs() < 1e-6);
}

#[test]
fn the_sensors_rate_and_latency_set_each_readings_age() {
    let s = with_sensor(
        0.5,
        "rate = 100.0\nlatency = 0.005",
        "tare_samples = 0",
        true,
    );
    let mut cell = s.build().unwrap();
    let (sim, drc) = cell.parts_mut();
    sim.start(drc).unwrap();
    let mut times = Vec::new();
    for k in 0..200 {
        sim.step(drc).unwrap();
        let t = sim.time();
        let r = sim.sensor_reading().unwrap();
        if k < 20 {
            // Until a reading is 5 ms old, the oldest one is all there is.
            continue;
        }
        let age = t - r.time;
        assert!(
            (0.005 - 1e-9..0.015 + 1e-9).contains(&age),
            "age {age} at t = {t}"
        );
        times.push(r.time);
    }
    times.dedup();
    for w in times.windows(2) {
        assert!(
            (w[1] - w[0] - 0.01).abs() < 1e-9,
            "a new sample every 10 ms: {w:?}"
        );
    }
}

/// Mean `Ṫ` over 0.5–2 s in free air.
fn free_air_delay_rate(s: &Scenario) -> f64 {
    let (rec, _) = common::run(s);
    let (t, rate) = (col(&rec, "t"), col(&rec, "delay_rate"));
    let f = col(&rec, "F_table");
    assert!(f.iter().all(|x| *x == 0.0), "nothing touches in free air");
    let w: Vec<f64> = t
        .iter()
        .zip(&rate)
        .filter(|(t, _)| **t >= 0.5 && **t <= 2.0)
        .map(|(_, r)| *r)
        .collect();
    w.iter().sum::<f64>() / w.len() as f64
}

#[test]
fn without_tare_and_compensation_the_free_air_path_slows_by_alpha_times_bias_plus_weight() {
    // l̇ = 1 − α · max(0, (b + m g) · n): the sensed force along the table
    // normal n = +z is the bias along n plus the tool's weight along n
    // (−m g: a tool hanging down pulls away from the table).
    let alpha = 0.1;
    let cases = [
        // (bias along n, tool mass, expected force the laws see)
        (3.0, 0.0, 3.0),
        (8.0, 0.5, 8.0 - 0.5 * G),
        (3.0, 0.5, 0.0),
    ];
    for (bias, mass, force) in cases {
        let s = with_sensor(
            mass,
            &format!("bias = {}", bias_along_normal(bias)),
            "compensate_tool = false\ntare_samples = 0",
            true,
        );
        let rate = free_air_delay_rate(&s);
        let want = alpha * force;
        assert!(
            (rate - want).abs() < 1e-3,
            "bias {bias} N, tool {mass} kg: Ṫ = {rate}, closed form α·{force:.3} = {want:.4} (path rate {:.4})",
            1.0 - want
        );
    }
    // With the tare and the tool compensation the same sensor leaves the
    // free-air path on time.
    let s = with_sensor(
        0.5,
        &format!(
            "bias = {}\nnoise_force = 0.3\nseed = 3",
            bias_along_normal(8.0)
        ),
        "tare_samples = 100",
        true,
    );
    let rate = free_air_delay_rate(&s);
    assert!(rate.abs() < 0.01, "tared and compensated: Ṫ = {rate}");
}

#[test]
fn a_bias_of_one_over_alpha_stalls_the_path_and_the_summary_says_why() {
    let s = with_sensor(
        0.0,
        &format!("bias = {}", bias_along_normal(12.0)),
        "compensate_tool = false\nlowpass = 0",
        false,
    );
    let (rec, summary) = common::run(&s);
    assert_eq!(
        summary.contacts["table"].max_normal_force, 0.0,
        "it never reaches the table"
    );
    // The delayed (normal) part of the path backs up from its start:
    // l̇ = 1 − α·12 N = −0.2, and the reference holds its start (l < 0).
    let l = col(&rec, "l");
    let t = col(&rec, "t");
    let (l_end, t_end) = (*l.last().unwrap(), *t.last().unwrap());
    assert!(
        (l_end + 0.2 * t_end).abs() < 0.05,
        "l = {l_end} at t = {t_end}"
    );
    let safety = summary.safety.unwrap();
    let why = safety.stall.expect("the summary says why the path stalled");
    assert!(
        why.contains("nothing in contact") && why.contains("12.00 N"),
        "{why}"
    );
    assert!((safety.free_air_force_max - 12.0).abs() < 1e-6);
}

#[test]
fn polishing_through_a_biased_noisy_sensor_holds_the_force_within_5_percent() {
    // The sensor: bias 3 N, a 0.5 kg tool at 5 cm, σ 0.3 N, 200 Hz,
    // 1 ms; the chain: a 100-reading tare, the tool's weight taken off, the
    // default 50 Hz Butterworth.
    let s = with_sensor(
        0.5,
        &format!(
            "bias = {}\nnoise_force = 0.3\nnoise_torque = 0.01\nbandwidth = 200.0\nlatency = 0.001\nseed = 7",
            bias_along_normal(3.0).replacen("0.0, 0.0, 0.0]", "0.02, -0.03, 0.01]", 1)
        ),
        "tare_samples = 100",
        false,
    );
    let (rec, summary) = common::run(&s);
    let passes = passes(&rec, "F_table", 0.05, 0.3);
    assert_eq!(passes.len(), 3, "{passes:?}");
    for p in &passes {
        assert!(
            (p.force.0 - 10.0).abs() <= 0.5 && (p.force.1 - 10.0).abs() <= 0.5,
            "the true contact force stays within 5 % of 1/α: {p:?}"
        );
        assert!(p.worst_speed <= 0.05, "{p:?}");
    }
    let safety = summary.safety.unwrap();
    assert!(safety.tare_done && safety.hold.is_none() && safety.stall.is_none());
}

#[test]
fn a_90_degree_wrist_turn_in_free_air_leaves_a_compensated_residual_below_0_2_n() {
    let r0 = start_rotation();
    // Turn the tool about the world x axis by 90° over 2 s, 5 cm up.
    let turn =
        nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let end = nalgebra::Rotation3::from_matrix_unchecked(turn.matrix() * r0);
    let (roll, pitch, yaw) = end.euler_angles();
    let residuals = |compensate: bool, noise: f64| -> (Vec<Vector3<f64>>, f64) {
        let p = start_pose().translation + Vector3::new(0.0, 0.0, 0.05);
        let path = format!(
            "type = \"line\"\nstart = \"tool\"\nend = [{}, {}, {}]\n", p.x, p.y, p.z
        ) + &format!(
            "timing = {{ type = \"constant\", duration = 2.0 }}\nend_rpy = [{roll}, {pitch}, {yaw}]\nstart_time = 0.3\n"
        );
        let mut s = with_sensor_and_path(
            0.5,
            &format!(
                "bias = [0.5, -0.4, 3.0, 0.02, -0.03, 0.01]\nnoise_force = {noise}\nbandwidth = 200.0\nlatency = 0.001\nseed = 11"
            ),
            &format!("tare_samples = 100\ncompensate_tool = {compensate}"),
            true,
            Some(&path),
        );
        s.set("sim.duration", "3.0").unwrap();
        let mut cell = s.build().unwrap();
        let (sim, drc) = cell.parts_mut();
        sim.start(drc).unwrap();
        let mut out = Vec::new();
        while sim.time() < 3.0 - 1e-9 {
            sim.step(drc).unwrap();
            if sim.time() > 0.2 {
                out.push(drc.force_chain().unwrap().output().force);
            }
        }
        let tool = cell.tool();
        let model = cell.model();
        let mut data = delayref::Data::new(model);
        delayref::dynamics::forward_kinematics(model, &mut data, cell.simulator().q()).unwrap();
        let r = delayref::dynamics::frame_placement(model, &data, tool)
            .unwrap()
            .rotation;
        let turned = (r.column(2).dot(&r0.column(2))).clamp(-1.0, 1.0).acos();
        (out, turned.to_degrees())
    };
    let (clean, turned) = residuals(true, 0.0);
    assert!((turned - 90.0).abs() < 1.0, "the tool turned {turned}°");
    let worst = clean.iter().map(|f| f.norm()).fold(0.0, f64::max);
    assert!(
        worst < 0.2,
        "noise-free: largest compensated residual {worst} N"
    );
    eprintln!("90° turn: largest compensated residual {worst:.4} N (noise-free)");
    // With the sensor's noise, the residual's 100 ms means (the noise
    // itself is not a compensation error; the filtered noise alone is
    // about 0.1 N per axis).
    let (noisy, _) = residuals(true, 0.3);
    let means: Vec<f64> = noisy
        .chunks(100)
        .map(|c| (c.iter().sum::<Vector3<f64>>() / c.len() as f64).norm())
        .collect();
    let worst_mean = means.iter().copied().fold(0.0, f64::max);
    assert!(
        worst_mean < 0.2,
        "σ 0.3 N: largest 100 ms mean residual {worst_mean} N"
    );
    eprintln!("90° turn: largest 100 ms mean residual {worst_mean:.4} N (σ 0.3 N)");
    // Without the compensation the turn shows the weight moving: m g √2.
    let (raw, _) = residuals(false, 0.0);
    let last = raw.last().unwrap().norm();
    assert!(
        (last - 0.5 * G * std::f64::consts::SQRT_2).abs() < 0.1,
        "uncompensated residual after the turn {last} N"
    );
}
