//! One control period of a bundled scenario — contacts, controller and
//! integration — `sim/step/<scenario>/<integrator>`, from a state in
//! contact (the run is advanced 4 s first; the tight peg 4.5 s, to where it
//! slides down the bore against its wall). At a 1 kHz control rate,
//! real-time factor = 1 ms / (time per step); `polish_ur5e_servo`'s control
//! period is 2 ms (two simulation steps with its servo), and
//! `peg_tight_panda`'s 1 ms period is two 0.5 ms steps, so its step's time
//! in µs is its cost in ms per simulated second. Run with
//! `cargo bench --bench sim`. `sim/summary/polish_ur5e_12s` is a whole
//! 12 s run reduced to its summary. `sim/step/whole_arm/{tool,all}`:
//! `polish_ur5e` (its table a box top), the
//! tool's shapes in contact or every link's: the step cost of whole-arm
//! contacts where no other link touches. `polish_ur5e_elastic` (elastic
//! joints) steps 50 µs twenty times per 1 ms period:
//! `sim/step/polish_ur5e_rigid_50us` is the rigid `polish_ur5e` at the same
//! step and rate, the cost of the springs alone.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::scenario::Scenario;
use delayref::sim::Integrator;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for name in [
        "polish_ur5e",
        "polish_cylinder_ur5e",
        "polish_ur5e_servo",
        "peg_insert_panda",
        "peg_tight_panda",
        "polish_ur5e_elastic",
        "polish_ur5e_rigid_50us",
    ] {
        let file = match name {
            "polish_ur5e_rigid_50us" => "polish_ur5e",
            other => other,
        };
        let mut scenario = Scenario::load(root.join(format!("scenarios/{file}.toml"))).unwrap();
        if name == "polish_ur5e_rigid_50us" {
            scenario.set("sim.dt", "5e-5").unwrap();
            scenario.set("sim.control_period", "1e-3").unwrap();
        }
        let base = scenario.build().unwrap();
        for (label, integrator) in [
            ("semi_implicit_euler", Integrator::SemiImplicitEuler),
            ("rk4", Integrator::Rk4),
        ] {
            let mut cell = base.clone();
            let (sim, controller) = cell.parts_mut();
            sim.set_integrator(integrator);
            sim.start(controller).unwrap();
            let warm_up = if name == "peg_tight_panda" {
                4500
            } else {
                4000
            };
            for _ in 0..warm_up {
                sim.step(controller).unwrap();
            }
            c.bench_function(&format!("sim/step/{name}/{label}"), |b| {
                b.iter(|| {
                    sim.step(controller).unwrap();
                    black_box(sim.q()[0])
                })
            });
        }
    }
}

/// `sim/step/whole_arm/{tool,all}` (module docs).
fn bench_whole_arm(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let file = root.join("scenarios/polish_ur5e.toml");
    // The bundled table is the 30 × 30 × 4 cm top (issue 32).
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("size = [0.3, 0.3, 0.04]"));
    for links in ["tool", "all"] {
        let with = text.replace(
            "tool = \"tool0\"",
            &format!("tool = \"tool0\"\ncontact_links = \"{links}\""),
        );
        let mut cell = Scenario::from_str_at(&with, file.clone())
            .unwrap()
            .build()
            .unwrap();
        let (sim, controller) = cell.parts_mut();
        sim.start(controller).unwrap();
        for _ in 0..4000 {
            sim.step(controller).unwrap();
        }
        c.bench_function(&format!("sim/step/whole_arm/{links}"), |b| {
            b.iter(|| {
                sim.step(controller).unwrap();
                black_box(sim.q()[0])
            })
        });
    }
}

/// `sim/summary/polish_ur5e_12s`: a whole 12 s run of the polishing cell
/// reduced to its summary ([`delayref::cell::Cell::summary`], what a
/// Monte-Carlo sample costs), to set beside 12 000 of its
/// `sim/step/polish_ur5e/semi_implicit_euler`.
fn bench_summary(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut s = Scenario::load(root.join("scenarios/polish_ur5e.toml")).unwrap();
    s.set("sim.duration", "12").unwrap();
    let mut cell = s.build().unwrap();
    let mut group = c.benchmark_group("sim/summary");
    group.sample_size(10);
    group.bench_function("polish_ur5e_12s", |b| {
        b.iter(|| black_box(cell.summary().unwrap().max_path_error))
    });
    group.finish();
}

/// `sim/sample/polish_ur5e/*`: what a Monte-Carlo sample costs before it
/// runs: a copy of the loaded scenario with a study's three draws set
/// (`set`), and the cell built from it (`build`, the URDF shared).
fn bench_sample(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let base = Scenario::load(root.join("scenarios/polish_ur5e.toml")).unwrap();
    let draws = [
        ("environment[0].stiffness", "31250.5"),
        ("environment[0].position[2]", "0.3803"),
        ("drc.law[0].alpha", "0.105"),
    ];
    let sample = || {
        let mut s = base.clone();
        for (path, value) in draws {
            s.set(path, value).unwrap();
        }
        s
    };
    c.bench_function("sim/sample/polish_ur5e/set", |b| {
        b.iter(|| black_box(sample()))
    });
    c.bench_function("sim/sample/polish_ur5e/build", |b| {
        b.iter(|| black_box(sample().build().unwrap()))
    });
}

criterion_group! {
    name = summary;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(4));
    targets = bench_summary
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1)).sample_size(40);
    targets = bench, bench_sample, bench_whole_arm
}
criterion_main!(benches, summary);
