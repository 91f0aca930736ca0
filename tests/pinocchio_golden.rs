//! Agreement with Pinocchio 4.1 on every quantity of the golden files, to
//! 1e-9 relative plus 1e-12 absolute.
//!
//! `../shared/golden` covers the public Panda and UR5 URDFs; `tests/golden`
//! covers the URDFs bundled in `robots/` (made by `scripts/pinocchio_golden.py`).

use crate::common;

use std::path::Path;

use common::*;
use delayref::{dynamics, Data, Model};
use nalgebra::Matrix6xX;

const REL: f64 = 1e-9;
const ABS: f64 = 1e-12;

fn check_golden(urdf: &Path, golden: &Path) {
    let model = Model::from_urdf_file(urdf).expect("load");
    let g = load_json(golden);
    let names: Vec<String> = g["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    assert_eq!(model.joint_names(), names, "joint order");
    let gravity = vec_of(&g["gravity"]);
    assert_close("gravity", model.gravity().as_slice(), &gravity, 0.0, 0.0);
    let mut data = Data::new(&model);
    let nv = model.nv();
    let samples = g["samples"].as_array().unwrap();
    assert!(!samples.is_empty());
    for (k, s) in samples.iter().enumerate() {
        let q = vec_of(&s["q"]);
        let v = vec_of(&s["v"]);
        let a = vec_of(&s["a"]);
        let tag = |what: &str| format!("{} sample {k} {what}", golden.display());

        let tau = dynamics::rnea(&model, &mut data, &q, &v, &a)
            .unwrap()
            .clone();
        assert_close(&tag("tau"), tau.as_slice(), &vec_of(&s["tau"]), REL, ABS);
        let gq = dynamics::gravity_torques(&model, &mut data, &q)
            .unwrap()
            .clone();
        assert_close(&tag("g"), gq.as_slice(), &vec_of(&s["g"]), REL, ABS);
        let h = dynamics::nonlinear_effects(&model, &mut data, &q, &v)
            .unwrap()
            .clone();
        assert_close(&tag("h"), h.as_slice(), &vec_of(&s["h"]), REL, ABS);
        let m = dynamics::crba(&model, &mut data, &q).unwrap().clone();
        let m_ref = mat_of(&s["M"]);
        assert_close(&tag("M"), m.as_slice(), m_ref.as_slice(), REL, ABS);
        let ddq = dynamics::aba(&model, &mut data, &q, &v, &vec_of(&s["tau_in"]))
            .unwrap()
            .clone();
        assert_close(&tag("ddq"), ddq.as_slice(), &vec_of(&s["ddq"]), REL, ABS);
        let ke = dynamics::kinetic_energy(&model, &mut data, &q, &v).unwrap();
        assert_close(
            &tag("kinetic_energy"),
            &[ke],
            &[s["kinetic_energy"].as_f64().unwrap()],
            REL,
            ABS,
        );
        let pe = dynamics::potential_energy(&model, &mut data, &q).unwrap();
        assert_close(
            &tag("potential_energy"),
            &[pe],
            &[s["potential_energy"].as_f64().unwrap()],
            REL,
            ABS,
        );

        let links = s["links"].as_object().unwrap();
        assert!(!links.is_empty());
        let mut jac = Matrix6xX::zeros(nv);
        for (name, l) in links {
            let id = model.frame_id(name).unwrap();
            dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
            let x = dynamics::frame_placement(&model, &data, id).unwrap();
            assert_close(
                &tag(&format!("{name} translation")),
                x.translation.as_slice(),
                &vec_of(&l["translation"]),
                REL,
                ABS,
            );
            let r_ref = mat_of(&l["rotation"]);
            assert_close(
                &tag(&format!("{name} rotation")),
                x.rotation.as_slice(),
                r_ref.as_slice(),
                REL,
                ABS,
            );
            dynamics::frame_jacobian(&model, &data, id, &mut jac).unwrap();
            let j_ref = mat_of(&l["jacobian"]);
            assert_close(
                &tag(&format!("{name} jacobian")),
                jac.as_slice(),
                j_ref.as_slice(),
                REL,
                ABS,
            );
            let b = dynamics::frame_bias_acceleration(&model, &mut data, &q, &v, id).unwrap();
            assert_close(
                &tag(&format!("{name} bias_acceleration")),
                b.as_slice(),
                &vec_of(&l["bias_acceleration"]),
                REL,
                ABS,
            );
        }
    }
}

#[test]
fn shared_panda_matches_pinocchio() {
    let s = shared();
    check_golden(&s.join("robots/panda.urdf"), &s.join("golden/panda.json"));
}

#[test]
fn shared_ur5_matches_pinocchio() {
    let s = shared();
    check_golden(
        &s.join("robots/ur5_robot.urdf"),
        &s.join("golden/ur5_robot.json"),
    );
}

fn bundled(name: &str, urdf: &str) {
    let r = root();
    check_golden(&r.join(urdf), &r.join(format!("tests/golden/{name}.json")));
}

#[test]
fn bundled_paper_sdof_matches_pinocchio() {
    bundled("paper_sdof", "robots/paper_sdof.urdf");
}

#[test]
fn bundled_planar_2link_matches_pinocchio() {
    bundled("planar_2link", "robots/planar_2link.urdf");
}

#[test]
fn bundled_ur5e_matches_pinocchio() {
    bundled("ur5e", "robots/ur5e.urdf");
}

#[test]
fn bundled_panda_arm_matches_pinocchio() {
    bundled("panda_arm", "robots/panda_arm.urdf");
}

#[test]
fn branched_tree_matches_pinocchio() {
    bundled("branched", "tests/data/branched.urdf");
}
