//! The plan check (`delayref check`, `plan_check`): every bundled scenario
//! passes, and each broken plan is reported with the right reason at an
//! `l` within one sample of the truth. The truth is a fine scan: the
//! plan's IK chained at steps of 1 ms of `l` (10 times finer than the
//! check's `time_spacing`), with the quantity at fault computed by the
//! test itself (a closed form where there is one: the forearm's lowest
//! point, the effort ratio from RNEA).

use crate::common;

use delayref::control::{inverse_kinematics, IkOptions};
use delayref::plan_check::{CheckReport, Finding, FindingKind};
use delayref::scenario::Scenario;
use delayref::{dynamics, Data};

/// The fine scan's step of `l`, s.
const FINE: f64 = 1e-3;

/// The check's IK (its module docs: orientation weight 0.2 m/rad where
/// the loop tracks orientation, as every bundled arm's does).
fn ik() -> IkOptions {
    IkOptions {
        orientation_weight: 0.2,
        tolerance: 1e-7,
        max_iter: 300,
    }
}

/// The first `l` on the fine grid at which `bad(l, q, residual)` holds,
/// with `q` the IK chained from the initial joints.
fn scan(s: &Scenario, mut bad: impl FnMut(f64, &[f64], f64) -> bool) -> Option<f64> {
    let cell = s.clone_for_check();
    let (model, tool, path) = (cell.model(), cell.tool(), cell.controller().path());
    let mut data = Data::new(model);
    let mut q = cell.initial_q().to_vec();
    let n = (path.duration() / FINE).ceil() as usize;
    for k in 0..=n {
        let l = (k as f64 * FINE).min(path.duration());
        let g = path.sample(l);
        let target = delayref::spatial::Se3::new(g.rotation, g.position);
        let sol = inverse_kinematics(model, &mut data, tool, &target, &q, &ik()).unwrap();
        if bad(l, &sol.q, sol.residual) {
            return Some(l);
        }
        if sol.residual <= 1e-3 {
            q = sol.q;
        }
    }
    None
}

/// Builds a scenario's cell without the workspace check, as the plan
/// check does.
trait CheckCell {
    fn clone_for_check(&self) -> delayref::cell::Cell;
}

impl CheckCell for Scenario {
    fn clone_for_check(&self) -> delayref::cell::Cell {
        // An out-of-reach plan must still build: the check replaces the
        // builder's workspace check.
        self.build_for_check().unwrap()
    }
}

/// The report's violation of `kind`, its `l` checked against the truth:
/// at or after it (the check cannot see a violation before it happens)
/// and within one sample (`time_spacing`).
fn reported_at(report: &CheckReport, kind: FindingKind, truth: f64) -> Finding {
    let v = report
        .violation(kind)
        .unwrap_or_else(|| panic!("no {kind:?} in\n{report}"));
    let spacing = report.settings.time_spacing;
    assert!(
        v.place.l >= truth - 1e-9 && v.place.l - truth <= spacing + 1e-9,
        "{kind:?} at l = {} against the fine scan's {truth} (one sample: {spacing} s)\n{report}",
        v.place.l
    );
    v.finding.clone()
}

#[test]
fn every_bundled_scenario_passes() {
    let mut paths: Vec<_> = std::fs::read_dir(common::root().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 8, "{paths:?}");
    for path in paths {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let report = Scenario::load(&path).unwrap().check().unwrap();
        assert!(report.passed(), "{name}:\n{report}");
        assert!(report.samples >= 10, "{name}: {} samples", report.samples);
        // The spacing holds between every two samples' l.
        let l: Vec<f64> = report.margins.iter().map(|m| m.l).collect();
        assert!(
            l.windows(2)
                .all(|w| w[1] > w[0] && w[1] - w[0] <= report.settings.time_spacing + 1e-12),
            "{name}"
        );
    }
}

#[test]
fn the_heavy_panda_reports_where_torque_aware_timing_binds_as_information() {
    let report = common::bundled("heavy_fast_panda").check().unwrap();
    assert!(report.passed(), "{report}");
    // Franka's published limits, by the robot's name (robots/README.md).
    let a = report.acceleration_limits.as_ref().unwrap();
    assert_eq!(a.limits, [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]);
    assert!(a.source.contains("Franka"), "{}", a.source);
    let bind = report
        .timing_binds
        .as_ref()
        .expect("the limits bind by design");
    assert_eq!(bind.joint, "panda_joint1");
    assert!(
        bind.slowest_rate > 0.0 && bind.slowest_rate < 1.0,
        "{bind:?}"
    );
    // Without torque-aware timing the same binding is a violation.
    let mut s = common::bundled("heavy_fast_panda");
    s.set("qp.path_timing", "false").unwrap();
    let report = s.check().unwrap();
    let Finding::Torque {
        joint,
        torque,
        limit,
    } = report
        .violation(FindingKind::Torque)
        .unwrap()
        .finding
        .clone()
    else {
        panic!()
    };
    assert_eq!(joint, "panda_joint1");
    assert!(torque > limit && limit == 5.0, "{torque} {limit}");
}

#[test]
fn the_raster_moved_out_of_reach_is_unreachable_where_the_ik_first_fails() {
    let mut s = common::bundled("polish_ur5e");
    s.set("path.origin", "[-1.15, -0.20, 0.40]").unwrap();
    s.set("environment[0].position", "[-1.09, -0.175, 0.38]")
        .unwrap();
    let report = s.check().unwrap();
    let truth = scan(&s, |_, _, residual| residual > 1e-3).expect("the fine scan fails too");
    let Finding::Unreachable { residual, .. } =
        reported_at(&report, FindingKind::Unreachable, truth)
    else {
        panic!()
    };
    assert!(residual > 1e-3);
}

#[test]
fn a_path_over_the_ur5es_base_axis_is_singular() {
    // The tool pointing down, along a line through the base's axis
    // (x = 0) at the wrist's offset y = −0.1333 m: the shoulder singularity.
    let mut s = common::bundled("polish_ur5e");
    s.unset("drc.approach").unwrap();
    s.set("drc.rate_filter", "0").unwrap();
    s.set(
        "path",
        "{type=\"line\",start=\"tool\",end=[0.49,-0.1333,0.488],timing={type=\"min_jerk\",duration=10.0}}",
    )
    .unwrap();
    let report = s.check().unwrap();
    let cell = s.clone_for_check();
    let (model, tool) = (cell.model().clone(), cell.tool());
    let mut data = Data::new(&model);
    let mut j = nalgebra::Matrix6xX::zeros(model.nv());
    let threshold = report.settings.min_singular_value;
    let truth = scan(&s, |_, q, _| {
        dynamics::forward_kinematics(&model, &mut data, q).unwrap();
        dynamics::frame_jacobian(&model, &data, tool, &mut j).unwrap();
        let m = nalgebra::DMatrix::from_fn(6, model.nv(), |r, c| j[(r, c)]);
        m.singular_values().min() < threshold
    })
    .expect("the scan finds the singularity");
    // The wrist's offset from the base axis: the line crosses it mid-way.
    assert!((4.0..6.0).contains(&truth), "{truth}");
    let Finding::Singular { sigma_min, .. } = reported_at(&report, FindingKind::Singular, truth)
    else {
        panic!()
    };
    assert!(sigma_min < threshold);
}

#[test]
fn a_panda_path_around_its_base_drives_a_joint_past_its_range() {
    // The flange carried 3.3 rad around the base's axis at a fixed
    // orientation: the wrist's last joint (range ±2.8973 rad) turns the
    // other way and runs out first.
    let mut s = common::bundled("heavy_fast_panda");
    s.set(
        "path",
        "{type=\"arc\",center=[0.0,0.0,0.506193],axis=[0.0,0.0,1.0],start=\"tool\",angle=3.3,\
         timing={type=\"min_jerk\",duration=8.0}}",
    )
    .unwrap();
    let report = s.check().unwrap();
    let model = s.clone_for_check().model().clone();
    let lim = model.limits().clone();
    let margin = report.settings.joint_margin;
    let mut out = None;
    let truth = scan(&s, |_, q, residual| {
        out = (0..q.len()).find(|&i| {
            q[i] < lim.position_lower[i] + margin || q[i] > lim.position_upper[i] - margin
        });
        residual <= 1e-3 && out.is_some()
    })
    .expect("the scan leaves the range");
    let Finding::JointRange {
        joint, q, range, ..
    } = reported_at(&report, FindingKind::JointRange, truth)
    else {
        panic!()
    };
    assert_eq!(joint, model.joint_names()[out.unwrap()], "{report}");
    assert_eq!(joint, "panda_joint7");
    assert!(
        q > range[1] - margin || q < range[0] + margin,
        "{q} {range:?}"
    );
}

/// The fine scan's largest effort ratio `|τᵢ| / τᵢ,max` and the first `l`
/// above `limit` of it: RNEA at the scan's joints with central
/// finite-difference rates (independent of the check's `J⁺`), less `Jᵀ f`
/// of the planned 10 N where the sphere is planned into the table (its
/// centre below 0.42 m), at the sphere's bottom.
fn torque_scan(s: &Scenario, limit: f64) -> (f64, Option<f64>) {
    let cell = s.clone_for_check();
    let (model, tool, path) = (cell.model().clone(), cell.tool(), cell.controller().path());
    let mut data = Data::new(&model);
    let effort = model.limits().effort.clone();
    let mut last: Vec<Vec<f64>> = Vec::new();
    let mut worst = 0.0_f64;
    let first = scan(s, |l, q, _| {
        last.push(q.to_vec());
        if last.len() < 3 {
            return false;
        }
        let n = last.len();
        let (a, b, c) = (&last[n - 3], &last[n - 2], &last[n - 1]);
        let v: Vec<f64> = (0..6).map(|i| (c[i] - a[i]) / (2.0 * FINE)).collect();
        let acc: Vec<f64> = (0..6)
            .map(|i| (c[i] - 2.0 * b[i] + a[i]) / (FINE * FINE))
            .collect();
        let mut tau = dynamics::rnea(&model, &mut data, b, &v, &acc)
            .unwrap()
            .clone();
        if path.sample(l - FINE).position.z < 0.42 {
            dynamics::forward_kinematics(&model, &mut data, b).unwrap();
            let mut j = nalgebra::Matrix6xX::zeros(6);
            let bottom = nalgebra::Vector3::new(0.0, 0.0, 0.02);
            dynamics::point_jacobian(&model, &data, tool, &bottom, &mut j).unwrap();
            for i in 0..6 {
                tau[i] -= j[(2, i)] * 10.0;
            }
        }
        let r = (0..6).map(|i| tau[i].abs() / effort[i]).fold(0.0, f64::max);
        worst = worst.max(r);
        r > limit
    });
    (worst, first)
}

#[test]
fn polishing_five_times_as_fast_on_a_weak_ur5e_exceeds_its_accelerations_not_its_torques() {
    // Five times as fast: v × 5 and a × 25 (the trapezoid's limits), on a
    // UR5e with a third of its effort limits.
    let mut s = common::bundled("polish_ur5e");
    s.set("path.timing.v_max", "0.25").unwrap();
    s.set("path.timing.a_max", "12.5").unwrap();
    s.set("limits.effort", "[50.0, 50.0, 50.0, 9.333, 9.333, 9.333]")
        .unwrap();
    let report = s.check().unwrap();
    // What it exceeds is UR's 5 rad/s²: the truth from the scan's
    // finite-difference accelerations.
    let mut last: Vec<Vec<f64>> = Vec::new();
    let truth = scan(&s, |_, q, _| {
        last.push(q.to_vec());
        let n = last.len();
        n >= 3
            && (0..6).any(|i| {
                ((last[n - 1][i] - 2.0 * last[n - 2][i] + last[n - 3][i]) / (FINE * FINE)).abs()
                    > 5.0
            })
    })
    .expect("the scan exceeds 5 rad/s²");
    // The scan's point is the middle one of its stencil.
    let Finding::JointAcceleration {
        acceleration,
        limit,
        ..
    } = reported_at(&report, FindingKind::JointAcceleration, truth - FINE)
    else {
        panic!()
    };
    assert!(acceleration > limit && limit == 5.0);
    // Its torques stay within a third of the URDF's (gravity holds the
    // shoulder at 20 N·m against 50): the check and the scan agree.
    let (worst, first) = torque_scan(&s, 1.0);
    assert!(first.is_none() && worst < 0.95, "{worst}");
    let checked = report
        .margins
        .iter()
        .map(|m| m.torque_ratio)
        .fold(0.0, f64::max);
    assert!(
        (checked - worst).abs() < 0.05 * worst,
        "{checked} against the scan's {worst}"
    );
    assert!(report.violation(FindingKind::Torque).is_none(), "{report}");
}

#[test]
fn polishing_on_a_ur5e_with_a_sixth_of_its_efforts_exceeds_its_torques() {
    let mut s = common::bundled("polish_ur5e");
    s.set("limits.effort", "[25.0, 25.0, 25.0, 4.667, 4.667, 4.667]")
        .unwrap();
    let report = s.check().unwrap();
    let (_, truth) = torque_scan(&s, 1.0);
    let truth = truth.expect("the scan exceeds a limit");
    let Finding::Torque { torque, limit, .. } =
        reported_at(&report, FindingKind::Torque, truth - FINE)
    else {
        panic!()
    };
    assert!(torque > limit);
    // At the bundled limits the same plan passes.
    assert!(common::bundled("polish_ur5e").check().unwrap().passed());
}

#[test]
fn a_fixture_across_the_forearms_path_is_a_collision_of_the_forearm() {
    // The fixture's top 3 mm into the forearm's cylinder where the raster
    // has the arm at l = 8 s; where the forearm first reaches it is the
    // scan's.
    let base = common::bundled("polish_ur5e");
    let cell = base.clone_for_check();
    let model = cell.model().clone();
    let forearm = model.frame_id("forearm_link").unwrap();
    let mut data = Data::new(&model);
    // The cylinder's lowest point, closed form: its axis ends at the frame's
    // x = −0.1961 ± 0.1961 m (robots/ur5e.urdf), radius 5 cm.
    let mut lowest = |q: &[f64]| {
        dynamics::forward_kinematics(&model, &mut data, q).unwrap();
        let x = dynamics::frame_placement(&model, &data, forearm).unwrap();
        let axis = x.rotation * nalgebra::Vector3::x();
        let ends = [0.0, -0.3922].map(|a| x.transform_point(&nalgebra::Vector3::new(a, 0.0, 0.02)));
        let lowest_end = if ends[0].z < ends[1].z {
            ends[0]
        } else {
            ends[1]
        };
        let drop = 0.05 * (1.0 - axis.z * axis.z).sqrt();
        (lowest_end - nalgebra::Vector3::new(0.0, 0.0, drop), x)
    };
    let mut at8 = None;
    scan(&base, |l, q, _| {
        if (l - 8.0).abs() < 1e-9 {
            at8 = Some(lowest(q));
        }
        false
    });
    let (p, x) = at8.unwrap();
    let axis = x.rotation * nalgebra::Vector3::x();
    let top = p.z + 0.003;
    let s = common::edited("polish_ur5e", |t| {
        common::fixtures::fixture(t, p.x, p.y, top, axis.y.atan2(axis.x))
    });
    let report = s.check().unwrap();
    let truth = scan(&s, |_, q, _| lowest(q).0.z < top).expect("the forearm reaches the fixture");
    assert!(truth > 0.5 && truth <= 8.0, "not at the start: {truth}");
    let Finding::Collision {
        link,
        object,
        distance,
        ..
    } = reported_at(&report, FindingKind::Collision, truth)
    else {
        panic!()
    };
    assert_eq!(
        (link.as_str(), object.as_str()),
        ("forearm_link", "fixture")
    );
    assert!(distance < 0.0);
}

#[test]
fn the_backed_up_pose_of_the_directional_delay_is_checked() {
    // The raster planned 4 cm into the table (the sphere's centre at
    // 0.38 m): the force holds the delayed reference at the surface (the
    // centre at 0.42 m), 4 cm above. The directional cell's margins at
    // each sample are the worse of the planned and the backed-up pose's;
    // the scalar cell's (no backed-up pose) are the planned one's alone.
    let directional = common::edited("polish_ur5e", |t| {
        t.replace(
            "origin = [-0.55, -0.20, 0.40]",
            "origin = [-0.55, -0.20, 0.38]",
        )
        .replace(
            "[drc.approach]\nstiffness_bound = 3e6\nsurface_uncertainty = 0.005\n",
            "",
        )
        .replace("rate_filter = \"auto\"", "rate_filter = 0.0")
    });
    let mut scalar = directional.clone();
    scalar.set("drc.mode", "scalar").unwrap();
    scalar.unset("drc.normal").unwrap();
    let (d, s) = (directional.check().unwrap(), scalar.check().unwrap());
    assert_eq!(d.margins.len(), s.margins.len());
    let mut lower = 0;
    for (a, b) in d.margins.iter().zip(&s.margins) {
        assert_eq!(a.l, b.l);
        assert!(
            a.sigma_min <= b.sigma_min && a.joint_range <= b.joint_range,
            "{a:?} {b:?}"
        );
        // The timing margins are the planned pose's in both.
        assert_eq!(a.torque_ratio.to_bits(), b.torque_ratio.to_bits());
        if a.sigma_min < b.sigma_min - 1e-12 || a.joint_range < b.joint_range - 1e-12 {
            lower += 1;
        }
    }
    // The backed-up pose differs where the plan is into the table: the
    // passes, most of the plan.
    assert!(
        lower > d.margins.len() / 2,
        "{lower} of {}",
        d.margins.len()
    );
}

#[test]
fn a_panda_path_that_folds_the_arm_into_itself_is_a_self_collision() {
    // The flange brought down beside the base: the elbow folds past its
    // range (reported first) and the wrist's link meets the upper arm.
    let mut s = common::bundled("heavy_fast_panda");
    s.set("path.end", "[0.2, 0.0, 0.25]").unwrap();
    s.set("path.timing.duration", "6.0").unwrap();
    let report = s.check().unwrap();
    let cell = s.clone_for_check();
    let model = cell.model().clone();
    let arm = delayref::contact::SelfCollision::new(&model, cell.tool(), &[]).unwrap();
    let mut data = Data::new(&model);
    let mut links = None;
    let truth = scan(&s, |_, q, _| {
        dynamics::forward_kinematics(&model, &mut data, q).unwrap();
        let hit = arm.nearest(&model, &data, 0.0).unwrap();
        links = hit.map(|(_, l)| l.map(str::to_string));
        hit.is_some_and(|(d, _)| d < 0.0)
    })
    .expect("the scan folds the arm into itself");
    let Finding::SelfCollision {
        links: found,
        distance,
        ..
    } = reported_at(&report, FindingKind::SelfCollision, truth)
    else {
        panic!()
    };
    assert_eq!(Some(found.clone()), links, "{report}");
    assert!(distance < 0.0);
    assert!(
        report.violation(FindingKind::JointRange).is_some(),
        "{report}"
    );
    // The same pair allowed (as an SRDF's disable_collisions would): no
    // self-collision is reported.
    let mut allowed = s.clone();
    allowed
        .set(
            "robot.allowed_collisions",
            &format!("[[\"{}\", \"{}\"]]", found[1], found[0]),
        )
        .unwrap();
    let report = allowed.check().unwrap();
    assert!(
        report.violation(FindingKind::SelfCollision).is_none(),
        "{report}"
    );
    // A link the model does not have is named, with the entry.
    let mut wrong = s.clone();
    wrong
        .set(
            "robot.allowed_collisions",
            "[[\"panda_link1\", \"panda_hand\"]]",
        )
        .unwrap();
    let e = wrong.check().unwrap_err().to_string();
    assert!(
        e.contains("robot.allowed_collisions[0]: no link 'panda_hand' in the model"),
        "{e}"
    );
}

#[test]
fn the_bundled_arms_allowed_lists_are_what_sampling_their_ranges_gives() {
    // robots::Robot::allowed_collisions is generated by the example
    // `allowed_collisions`: a pair is listed when it touches at home or in
    // ≥ 95 % of 10 000 samples of the joint ranges (within ±π). The same
    // rule on 2000 samples of another generator gives the committed lists.
    for robot in [delayref::robots::UR5E, delayref::robots::PANDA_ARM] {
        let model = robot.model().unwrap();
        // The check finds a bundled robot by its URDF name.
        assert_eq!(model.name(), robot.name);
        let tool = model.frame_id(robot.tool).unwrap();
        let arm = delayref::contact::SelfCollision::new(&model, tool, &[]).unwrap();
        let pairs: Vec<[&str; 2]> = arm.pairs().collect();
        assert!(pairs.len() >= 20, "{}: {}", robot.name, pairs.len());
        let mut data = Data::new(&model);
        let mut home = vec![false; pairs.len()];
        dynamics::forward_kinematics(&model, &mut data, robot.home).unwrap();
        arm.distances(&model, &data, 0.0, |k, _, d| home[k] |= d <= 0.0)
            .unwrap();
        let lim = model.limits();
        let mut rng = common::Lcg(7);
        let samples = 2000;
        let mut touching = vec![0usize; pairs.len()];
        for _ in 0..samples {
            let q: Vec<f64> = (0..model.nv())
                .map(|i| {
                    let pi = std::f64::consts::PI;
                    rng.uniform(
                        lim.position_lower[i].max(-pi),
                        lim.position_upper[i].min(pi),
                    )
                })
                .collect();
            dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
            arm.distances(&model, &data, 0.0, |k, _, d| {
                if d <= 0.0 {
                    touching[k] += 1;
                }
            })
            .unwrap();
        }
        // The sampling sees the arm touch itself (the rule is not vacuous)…
        assert!(touching.iter().any(|&n| n > 0), "{}", robot.name);
        // …and lists exactly the committed pairs.
        let listed: Vec<[&str; 2]> = (0..pairs.len())
            .filter(|&k| home[k] || touching[k] as f64 >= 0.95 * samples as f64)
            .map(|k| pairs[k])
            .collect();
        let committed: Vec<[&str; 2]> = robot.allowed_collisions.to_vec();
        assert_eq!(listed, committed, "{}", robot.name);
    }
}

#[test]
fn a_link_without_collision_geometry_is_named_as_not_checked() {
    // The UR5e's forearm with its collision cylinder turned into a visual.
    let urdf = std::fs::read_to_string(common::root().join("robots/ur5e.urdf")).unwrap();
    let start = urdf.find("<link name=\"forearm_link\">").unwrap();
    let at = start + urdf[start..].find("<collision>").unwrap();
    let end = at + urdf[at..].find("</collision>").unwrap() + "</collision>".len();
    let visual = urdf[at..end].replace("collision>", "visual>");
    let edited = format!("{}{}{}", &urdf[..at], visual, &urdf[end..]);
    let dir = common::scratch("plan_check_bare_link");
    std::fs::write(dir.join("ur5e.urdf"), edited).unwrap();
    let s = common::edited("polish_ur5e", |t| {
        t.replace(
            "urdf = \"../robots/ur5e.urdf\"",
            &format!("urdf = \"{}\"", dir.join("ur5e.urdf").display()),
        )
    });
    let report = s.check().unwrap();
    let bare: Vec<&str> = report
        .not_checked
        .iter()
        .filter(|n| n.kind == FindingKind::Collision)
        .map(|n| n.reason.as_str())
        .collect();
    assert_eq!(
        bare,
        ["link 'forearm_link' has a visual and no collision geometry: its collisions with the objects and the other links are not checked"],
        "{report}"
    );
    // The bundled arm has none.
    let report = common::bundled("polish_ur5e").check().unwrap();
    assert!(
        report
            .not_checked
            .iter()
            .all(|n| n.kind != FindingKind::Collision),
        "{report}"
    );
}

#[test]
fn a_plane_table_holds_no_link_that_starts_under_it_and_any_that_dips_into_it() {
    // polish_ur5e as it was, its table the half-space z < 0.40 m, which
    // holds the shoulder and the upper arm from the start: they are on the
    // plane's other side, listed as not checked, and the plan passes.
    let mut s = common::bundled("polish_ur5e");
    common::with_half_space_table(&mut s);
    let report = s.check().unwrap();
    assert!(report.passed(), "{report}");
    let under = report
        .not_checked
        .iter()
        .find(|n| n.reason.starts_with("links under a plane"))
        .unwrap_or_else(|| panic!("{report}"));
    assert!(
        under.reason.contains("shoulder_link/table"),
        "{}",
        under.reason
    );
    assert!(!under.reason.contains("forearm_link"), "{}", under.reason);
    // The raster planned 12 cm into it: the forearm, above the plane at
    // the start, goes into it.
    s.set("path.origin", "[-0.55, -0.20, 0.28]").unwrap();
    s.unset("drc.approach").unwrap();
    s.set("drc.rate_filter", "0").unwrap();
    let report = s.check().unwrap();
    let v = report
        .violation(FindingKind::Collision)
        .unwrap_or_else(|| panic!("{report}"));
    assert!(
        matches!(&v.finding, Finding::Collision { link, object, .. } if link == "forearm_link" && object == "table"),
        "{report}"
    );
}

#[test]
fn bad_plans_and_settings_are_typed_errors_that_name_the_field() {
    // NaN waypoints: refused as the file is read.
    let e = common::try_edited("polish_ur5e", |t| {
        t.replace(
            "origin = [-0.55, -0.20, 0.40]",
            "origin = [nan, -0.20, 0.40]",
        )
    })
    .unwrap_err();
    assert!(
        e.to_string().contains("path.origin[0]: NaN must be finite"),
        "{e}"
    );
    // A zero-length segment and an empty path: refused by the path's
    // constructor, under the path's field.
    let mut s = common::bundled("heavy_fast_panda");
    s.set("path", "{type=\"line\",start=[0.4,0.0,0.5],end=[0.4,0.0,0.5],timing={type=\"min_jerk\",duration=0.5}}")
        .unwrap();
    let e = s.check().unwrap_err().to_string();
    assert!(e.contains("path"), "{e}");
    let mut s = common::bundled("heavy_fast_panda");
    s.set(
        "path",
        "{type=\"polyline\",waypoints=[],timing={type=\"min_jerk\",duration=0.5}}",
    )
    .unwrap();
    let e = s.check().unwrap_err().to_string();
    assert!(e.contains("path"), "{e}");
    // The check's own settings.
    for (field, value, named) in [
        ("check.position_spacing", "0.0", "check.position_spacing"),
        ("check.time_spacing", "-1.0", "check.time_spacing"),
        (
            "check.acceleration_limits",
            "[1.0, 2.0]",
            "check.acceleration_limits",
        ),
        (
            "check.acceleration_limits",
            "[1.0, 1.0, -2.0, 1.0, 1.0, 1.0]",
            "check.acceleration_limits[2]",
        ),
    ] {
        let mut s = common::bundled("polish_ur5e");
        s.set(field, value).unwrap();
        let e = s.check().unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(&format!("{named}:")),
            "{field}={value}: {text}"
        );
        assert!(
            matches!(
                &e,
                delayref::scenario::ScenarioError::Field {
                    reason: delayref::scenario::Reason::Check(_),
                    ..
                }
            ),
            "{e:?}"
        );
    }
}
