//! Runs one dynamics algorithm in a loop, for profilers (`perf record`,
//! `valgrind --tool=callgrind`) and quick A/B checks: it prints the minimum
//! and median time of batches of 10 000 calls. The claims stay with the
//! criterion benchmarks in `benches/`.
//! Usage: cargo run --release --example profile_loop -- URDF ALGO [ITERS]
//! with ALGO one of rnea, crba, aba, fk.
use delayref::{dynamics, Data, Model};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: profile_loop URDF rnea|crba|aba|fk [ITERS]".into());
    }
    let model = Model::from_urdf_file(&args[1])?;
    let iters: usize = args
        .get(3)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(5_000_000);
    let mut data = Data::new(&model);
    let nv = model.nv();
    let q: Vec<f64> = (0..nv).map(|i| 0.3 + 0.1 * i as f64).collect();
    let v: Vec<f64> = (0..nv).map(|i| 0.5 - 0.1 * i as f64).collect();
    let mut acc = 0.0;
    let mut qk = q.clone();
    let mut call = |k: usize, acc: &mut f64| -> Result<(), Box<dyn std::error::Error>> {
        // Every joint moves (a Data reuses a joint's sine at the same q).
        for (qi, q0) in qk.iter_mut().zip(&q) {
            *qi = q0 + 1e-9 * (k % 1000) as f64;
        }
        *acc += match args[2].as_str() {
            "rnea" => dynamics::rnea(&model, &mut data, &qk, &v, &v)?[0],
            "crba" => dynamics::crba(&model, &mut data, &qk)?[(0, 0)],
            "aba" => dynamics::aba(&model, &mut data, &qk, &v, &v)?[0],
            "fk" => {
                dynamics::forward_kinematics(&model, &mut data, &qk)?;
                data.joint_placements()[nv].translation.x
            }
            other => return Err(format!("unknown algorithm {other}").into()),
        };
        Ok(())
    };
    // Batches of 10 000 calls: the minimum and median batch times are
    // steadier than a single long loop on a shared machine.
    let batch = 10_000.min(iters.max(1));
    let mut times = Vec::new();
    let mut k = 0;
    while k < iters {
        let t0 = std::time::Instant::now();
        for _ in 0..batch {
            call(k, &mut acc)?;
            k += 1;
        }
        times.push(t0.elapsed().as_secs_f64() * 1e9 / batch as f64);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{} {}: min {:.1} ns, median {:.1} ns per call (checksum {acc:.3})",
        args[1],
        args[2],
        times[0],
        times[times.len() / 2]
    );
    Ok(())
}
