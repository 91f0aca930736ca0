//! The sampled-loop analysis (`delayref stability`'s default) of the
//! bundled polishing scenario, whole: the 12 s run, its three operating
//! points, the α scan and bisection and the latency margin,
//! `stability/sampled/polish_ur5e`; and the period map's Jacobian at one
//! point, `stability/jacobian/polish_ur5e` (14 states, 29 map
//! evaluations). Issue 20 asks for at most 1 s for the whole. Run with
//! `cargo bench --bench stability`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::analysis::sampled::{self, SampledOptions, TickMap};
use delayref::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let cell = Scenario::load(root.join("scenarios/polish_ur5e.toml"))
        .unwrap()
        .build()
        .unwrap();
    c.bench_function("stability/sampled/polish_ur5e", |b| {
        b.iter(|| black_box(sampled::analyze(&cell, &SampledOptions::default()).unwrap()))
    });
    let mut base = cell.clone();
    {
        let (sim, ctrl) = base.parts_mut();
        sim.start(ctrl).unwrap();
        for _ in 0..4000 {
            sim.step(ctrl).unwrap();
        }
        sim.advance_to_tick(ctrl).unwrap();
    }
    let mut map = TickMap::new(base, 1, u64::MAX).unwrap();
    let w = map.state();
    c.bench_function("stability/jacobian/polish_ur5e", |b| {
        b.iter(|| black_box(map.jacobian(&w).unwrap()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(20));
    targets = bench
}
criterion_main!(benches);
