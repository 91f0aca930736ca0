//! DRC on the 6- and 7-DOF arms with each inner loop.

mod common;

use common::arms::*;

#[test]
fn pressing_settles_at_one_over_alpha_for_every_arm_loop_stiffness_and_alpha() {
    for arm in ARMS {
        for inner in LOOPS {
            for stiffness in [5e3, 2e4] {
                for alpha in [0.1, 0.05] {
                    let p = Press::new(arm, inner, stiffness, alpha);
                    let rec = p.run().unwrap_or_else(|e| {
                        panic!("{arm:?} {inner:?} k {stiffness} α {alpha}: {e}")
                    });
                    let f = mean(&rec, "F_table", p.duration - 0.5, p.duration);
                    let err = (f * alpha - 1.0).abs();
                    println!("{arm:?} {inner:?} k {stiffness} α {alpha}: F {f:.4} N (1/α = {}), rel err {err:.2e}", 1.0 / alpha);
                    assert!(
                        err <= 0.02,
                        "{arm:?} {inner:?} k {stiffness} α {alpha}: F {f} vs {}",
                        1.0 / alpha
                    );
                }
            }
        }
    }
}
