//! Generates a bundled robot's allowed self-collisions
//! ([`delayref::robots::Robot::allowed_collisions`]) by sampling its joint
//! ranges, as MoveIt's setup assistant does for an SRDF: beside the
//! adjacent links (never checked), a pair is allowed when it touches at
//! the home pose ("default") or in at least 95 % of the samples
//! ("always"). Pairs that never touch stay checked (MoveIt also disables
//! those, for speed; a plan check needs no such speed).
//!
//! Run: `cargo run --release --example allowed_collisions -- ur5e [SAMPLES]`
//! (default 10 000 samples, seeded: the output is the same every run). It
//! prints the Rust list that `src/robots.rs` holds, with each pair's
//! reason, and as comments every pair that touches at all, with its share
//! of the samples.

use delayref::contact::SelfCollision;
use delayref::{dynamics, robots, Data};

/// The fraction of samples in touch above which a pair is "always".
const ALWAYS: f64 = 0.95;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args
        .next()
        .ok_or("usage: allowed_collisions ROBOT [SAMPLES]")?;
    let samples: usize = args.next().map_or(Ok(10_000), |s| s.parse())?;
    let robot = robots::ALL
        .iter()
        .find(|r| r.name == name)
        .ok_or_else(|| format!("no bundled robot '{name}'"))?;
    let model = robot.model()?;
    let tool = model.frame_id(robot.tool)?;
    let arm = SelfCollision::new(&model, tool, &[])?;
    let pairs: Vec<[&str; 2]> = arm.pairs().collect();
    let mut data = Data::new(&model);
    let mut touching = vec![0usize; pairs.len()];
    let mut at_home = vec![false; pairs.len()];
    dynamics::forward_kinematics(&model, &mut data, robot.home)?;
    arm.distances(&model, &data, 0.0, |k, _, d| at_home[k] |= d <= 0.0)?;
    let lim = model.limits();
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut q = vec![0.0; model.nv()];
    for _ in 0..samples {
        for (i, qi) in q.iter_mut().enumerate() {
            let (lo, hi) = (
                lim.position_lower[i].max(-std::f64::consts::PI),
                lim.position_upper[i].min(std::f64::consts::PI),
            );
            *qi = lo + (hi - lo) * uniform(&mut state);
        }
        dynamics::forward_kinematics(&model, &mut data, &q)?;
        arm.distances(&model, &data, 0.0, |k, _, d| {
            if d <= 0.0 {
                touching[k] += 1;
            }
        })?;
    }
    println!(
        "// {name}: {samples} samples of the joint ranges (within ±π), {} pairs checked",
        pairs.len()
    );
    let mut listed: Vec<[&str; 2]> = Vec::new();
    for (k, pair) in pairs.iter().enumerate() {
        let fraction = touching[k] as f64 / samples as f64;
        if touching[k] > 0 {
            println!(
                "    // {} and {} touch in {:.2} % of samples",
                pair[0],
                pair[1],
                100.0 * fraction
            );
        }
        let reason = if at_home[k] {
            "default"
        } else if fraction >= ALWAYS {
            "always"
        } else {
            continue;
        };
        if listed.contains(pair) {
            continue;
        }
        listed.push(*pair);
        println!(
            "    [\"{}\", \"{}\"], // {reason}, in touch in {:.1} % of samples",
            pair[0],
            pair[1],
            100.0 * fraction
        );
    }
    if listed.is_empty() {
        println!(
            "    // none: no pair touches at home or in {:.0} % of samples",
            100.0 * ALWAYS
        );
    }
    Ok(())
}

/// A uniform sample in [0, 1) (splitmix64).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}
