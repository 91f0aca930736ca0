//! One control period of a bundled scenario — contacts, controller and
//! integration — `sim/step/<scenario>/<integrator>`, from a state in
//! contact (the run is advanced 4 s first). At a 1 kHz control rate,
//! real-time factor = 1 ms / (time per step). Run with `cargo bench --bench sim`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for name in ["polish_ur5e", "peg_insert_panda"] {
        let text = std::fs::read_to_string(root.join(format!("scenarios/{name}.toml"))).unwrap();
        for integrator in ["semi_implicit_euler", "rk4"] {
            let text = text.replace("[sim]", &format!("[sim]\nintegrator = \"{integrator}\""));
            let scenario =
                Scenario::from_str_at(&text, root.join(format!("scenarios/{name}.toml"))).unwrap();
            let mut cell = scenario.build().unwrap();
            cell.simulator.start(&mut cell.controller).unwrap();
            for _ in 0..4000 {
                cell.simulator.step(&mut cell.controller).unwrap();
            }
            c.bench_function(&format!("sim/step/{name}/{integrator}"), |b| {
                b.iter(|| {
                    cell.simulator.step(&mut cell.controller).unwrap();
                    black_box(cell.simulator.q()[0])
                })
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1)).sample_size(40);
    targets = bench
}
criterion_main!(benches);
