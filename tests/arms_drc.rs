//! DRC on the 6- and 7-DOF arms with each inner loop.

use crate::common;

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

#[test]
fn without_contact_drc_equals_plain_tracking_for_every_inner_loop() {
    for arm in ARMS {
        for inner in LOOPS {
            let mut p = Press::new(arm, inner, 5e3, 0.1);
            p.tables[0].active = Some((100.0, 200.0)); // never there
            p.duration = 3.0;
            let drc = p.run().unwrap();
            p.with_drc = false;
            let plain = p.run().unwrap();
            let delay = drc.column("T").unwrap();
            assert!(
                delay.iter().all(|d| *d == 0.0),
                "{arm:?} {inner:?}: T must stay exactly 0"
            );
            let nv = arm.model().nv();
            for j in 0..nv {
                for name in [format!("q{j}"), format!("tau{j}")] {
                    assert_eq!(
                        drc.column(&name),
                        plain.column(&name),
                        "{arm:?} {inner:?}: {name} differs"
                    );
                }
            }
            // and the plain loop tracks its path: the tool ends where the path ends.
            let end = p.path(&arm.model());
            use delayref::path::Path;
            let goal = end.sample(end.duration()).position;
            let x = [
                mean(&drc, "x_x", 2.9, 3.0),
                mean(&drc, "x_y", 2.9, 3.0),
                mean(&drc, "x_z", 2.9, 3.0),
            ];
            let err = ((x[0] - goal.x).powi(2) + (x[1] - goal.y).powi(2) + (x[2] - goal.z).powi(2))
                .sqrt();
            assert!(err < 5e-3, "{arm:?} {inner:?}: final tool error {err} m");
        }
    }
}

#[test]
fn after_the_surface_goes_the_path_resumes_with_constant_delay_and_completes_late() {
    for arm in ARMS {
        for inner in LOOPS {
            let mut p = Press::new(arm, inner, 1e4, 0.1);
            let removal = 3.0;
            p.tables[0].active = Some((0.0, removal));
            p.duration = 6.0;
            let rec = p.run().unwrap();
            let t = rec.column("t").unwrap();
            let delay = rec.column("T").unwrap();
            let l = rec.column("l").unwrap();
            let i = t.iter().position(|x| *x > removal + 0.002).unwrap();
            let t_ev = delay[i];
            assert!(
                t_ev > 0.5,
                "{arm:?} {inner:?}: the contact delayed the path ({t_ev} s)"
            );
            assert!(
                delay[i..].iter().all(|d| *d == t_ev),
                "{arm:?} {inner:?}: T changes after removal"
            );
            // l = t − T advances at the planned rate again, and the path ends at l_f + T.
            let done = t
                .iter()
                .zip(&l)
                .find(|(_, li)| **li >= p.path_time)
                .map(|(ti, _)| *ti)
                .expect("path completes");
            assert!(
                (done - (p.path_time + t_ev)).abs() <= 2e-3,
                "{arm:?} {inner:?}: done at {done}, expected {}",
                p.path_time + t_ev
            );
            assert_eq!(mean(&rec, "F_table", removal + 0.01, p.duration), 0.0);
        }
    }
}

#[test]
fn two_simultaneous_contacts_settle_on_the_sum_of_their_delay_rates() {
    use delayref::contact::{EnvObject, EnvShape};
    use delayref::spatial::Se3;
    use nalgebra::{Matrix3, Vector3};
    for arm in ARMS {
        for inner in LOOPS {
            let mut p = Press::new(arm, inner, 1e4, 0.1);
            // A wall just beside the tool, facing it, and a path that goes
            // down into the table and sideways into the wall: a corner.
            let x = home_pose(&arm.model(), arm);
            let wall_x = x.translation.x + TOOL_RADIUS + 0.01;
            p.tables.push(EnvObject::new(
                "wall",
                EnvShape::Plane {
                    normal: -Vector3::x(),
                },
                Se3::new(Matrix3::identity(), Vector3::new(wall_x, 0.0, 0.0)),
                8e3,
            ));
            p.alphas = vec![("table".into(), 0.1), ("wall".into(), 0.04)];
            p.corner = Some(0.04);
            let rec = p.run().unwrap();
            let f1 = mean(&rec, "F_table", p.duration - 0.5, p.duration);
            let f2 = mean(&rec, "F_wall", p.duration - 0.5, p.duration);
            let sum = 0.1 * f1 + 0.04 * f2;
            println!(
                "{arm:?} {inner:?}: F_table {f1:.3} N, F_wall {f2:.3} N, α₁F₁ + α₂F₂ = {sum:.5}"
            );
            assert!(
                f1 > 1.0 && f2 > 1.0,
                "{arm:?} {inner:?}: both contacts must carry load ({f1}, {f2})"
            );
            assert!(
                (sum - 1.0).abs() <= 0.02,
                "{arm:?} {inner:?}: α₁F₁ + α₂F₂ = {sum}"
            );
        }
    }
}
