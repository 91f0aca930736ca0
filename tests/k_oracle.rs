//! Forward kinematics and Jacobians against the independent `k` crate
//! (openrr), which parses the same URDFs with its own code.

use crate::common;

use common::*;
use delayref::{dynamics, Data, Model};
use nalgebra::Matrix6xX;

fn compare(path: &std::path::Path, end_links: &[&str], seed: u64) {
    let model = Model::from_urdf_file(path).unwrap();
    let chain = k::Chain::<f64>::from_urdf_file(path).unwrap();
    let mut data = Data::new(&model);
    let mut rng = Lcg(seed);
    let names = model.joint_names();
    let mut jac = Matrix6xX::zeros(model.nv());
    for _ in 0..20 {
        let mut q: Vec<f64> = (0..model.nv()).map(|_| rng.uniform(-2.5, 2.5)).collect();
        // k enforces mimic joints; give both coordinates the same value.
        for (i, j) in model.joints()[1..].iter().enumerate() {
            if let Some(m) = &j.mimic {
                let src = model.joint_index(&m.joint).unwrap();
                q[i] = m.multiplier * q[src] + m.offset;
            }
        }
        for (i, n) in names.iter().enumerate() {
            let node = chain
                .find(n)
                .unwrap_or_else(|| panic!("k has no joint {n}"));
            node.set_joint_position_unchecked(q[i]);
        }
        chain.update_transforms();
        dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
        // Every link's pose.
        for frame in model.frames() {
            let node = chain
                .find_link(&frame.name)
                .unwrap_or_else(|| panic!("k has no link {}", frame.name));
            let iso = node.world_transform().unwrap();
            let id = model.frame_id(&frame.name).unwrap();
            let x = dynamics::frame_placement(&model, &data, id).unwrap();
            let t = iso.translation.vector;
            assert_close(
                &format!("{} position", frame.name),
                x.translation.as_slice(),
                &[t.x, t.y, t.z],
                0.0,
                1e-12,
            );
            let r = iso.rotation.to_rotation_matrix();
            let rk: Vec<f64> = r.matrix().iter().copied().collect();
            assert_close(
                &format!("{} rotation", frame.name),
                x.rotation.as_slice(),
                &rk,
                0.0,
                1e-12,
            );
        }
        // Jacobians of chosen end links.
        for end in end_links {
            let node = chain.find_link(end).unwrap();
            let arm = k::SerialChain::from_end(node);
            let jk = k::jacobian(&arm);
            let id = model.frame_id(end).unwrap();
            dynamics::frame_jacobian(&model, &data, id, &mut jac).unwrap();
            let mut seen = vec![false; model.nv()];
            for (c, joint) in arm.iter_joints().enumerate() {
                let col = model.joint_index(&joint.name).unwrap();
                seen[col] = true;
                let ours: Vec<f64> = jac.column(col).iter().copied().collect();
                let theirs: Vec<f64> = jk.column(c).iter().copied().collect();
                assert_close(
                    &format!("{end} J col {}", joint.name),
                    &ours,
                    &theirs,
                    0.0,
                    1e-12,
                );
            }
            for (col, s) in seen.iter().enumerate() {
                if !s {
                    assert!(
                        jac.column(col).iter().all(|&x| x == 0.0),
                        "{end}: column {col} off the chain is not zero"
                    );
                }
            }
        }
    }
}

#[test]
fn shared_panda_kinematics_match_k() {
    compare(
        &shared().join("robots/panda.urdf"),
        &["panda_hand_tcp", "panda_link7", "panda_leftfinger"],
        1,
    );
}

#[test]
fn shared_ur5_kinematics_match_k() {
    compare(
        &shared().join("robots/ur5_robot.urdf"),
        &["tool0", "forearm_link"],
        2,
    );
}

#[test]
fn bundled_arms_kinematics_match_k() {
    compare(
        &root().join("robots/ur5e.urdf"),
        &["tool0", "wrist_2_link"],
        3,
    );
    compare(
        &root().join("robots/panda_arm.urdf"),
        &["panda_flange", "panda_link3"],
        4,
    );
    compare(&root().join("robots/planar_2link.urdf"), &["tip"], 5);
    compare(&root().join("robots/paper_sdof.urdf"), &["tool"], 6);
}

#[test]
fn branched_tree_kinematics_match_k() {
    compare(
        &root().join("tests/data/branched.urdf"),
        &["left_hand", "right_slider", "head"],
        7,
    );
}
