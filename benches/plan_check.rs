//! The plan check of every bundled scenario, `plan_check/<scenario>`: the
//! whole `Scenario::check` (the cell built, the path sampled, every check
//! at every sample), which the issue bounds at 0.5 s each. Run with
//! `cargo bench --bench plan_check`.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    let mut group = c.benchmark_group("plan_check");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3));
    for path in paths {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let scenario = Scenario::load(&path).unwrap();
        group.bench_function(&name, |b| b.iter(|| scenario.check().unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
