//! Shared helpers for the integration tests.
#![allow(dead_code)]

pub mod arms;
pub mod counting;
pub mod fixtures;
pub mod meshes;
pub mod passes;
pub mod robot_loop;

use std::path::PathBuf;

use nalgebra::DMatrix;
use serde_json::Value;

/// The project root: the workspace's (the app crate's tests, in `app/`,
/// share this module).
pub fn root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if here.join("scenarios").is_dir() {
        here
    } else {
        here.join("..")
    }
}

/// `../shared` beside the checkout. Its absence is a hard failure, not a skip.
pub fn shared() -> PathBuf {
    let p = root().join("../shared");
    assert!(
        p.join("robots").is_dir(),
        "../shared/robots is missing beside the checkout ({}); these tests need it",
        p.display()
    );
    p
}

/// URDFs bundled in `robots/`, by file stem.
pub const BUNDLED: [&str; 4] = ["paper_sdof", "planar_2link", "ur5e", "panda_arm"];

/// Every robot the identity tests run on: (name, URDF path).
pub fn all_robots() -> Vec<(String, PathBuf)> {
    let mut v: Vec<(String, PathBuf)> = BUNDLED
        .iter()
        .map(|n| (n.to_string(), root().join(format!("robots/{n}.urdf"))))
        .collect();
    v.push(("branched".into(), root().join("tests/data/branched.urdf")));
    for n in ["panda", "ur5_robot"] {
        v.push((n.to_string(), shared().join(format!("robots/{n}.urdf"))));
    }
    v
}

pub fn load_json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("bad JSON {}: {e}", path.display()))
}

pub fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn mat_of(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(vec_of).collect();
    let nr = rows.len();
    let nc = rows.first().map_or(0, |r| r.len());
    DMatrix::from_fn(nr, nc, |i, j| rows[i][j])
}

/// `|a − b| ≤ rel·|b| + abs` element-wise, with a message naming the quantity.
pub fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64, abs: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let tol = rel * w.abs() + abs;
        assert!(
            (g - w).abs() <= tol,
            "{what}[{k}]: got {g:.17e}, want {w:.17e} (diff {:.3e} > tol {tol:.3e})",
            (g - w).abs()
        );
    }
}

/// A deterministic pseudo-random generator for test configurations.
pub struct Lcg(pub u64);
impl Lcg {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// A bundled scenario file's path.
pub fn scenario_path(name: &str) -> PathBuf {
    root().join(format!("scenarios/{name}.toml"))
}

/// The message of the first refusal of `sets` applied to `s` in order,
/// then of building it: by the parser (`set`: a wrong type, a non-finite
/// number) or by the setting's owner (`build`: a range). Panics if the
/// cell builds.
pub fn refusal(mut s: delayref::scenario::Scenario, sets: &[(&str, &str)]) -> String {
    for (path, value) in sets {
        if let Err(e) = s.set(path, value) {
            return e.to_string();
        }
    }
    match s.build() {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{sets:?} was accepted"),
    }
}

/// `polish_ur5e`'s table as it was before issue 32: the half-space
/// z < 0.40 m (the bundled file's is a 30 × 30 × 4 cm plate since).
pub fn with_half_space_table(s: &mut delayref::scenario::Scenario) {
    s.set(
        "environment[0].shape",
        "{type=\"plane\",normal=[0.0,0.0,1.0]}",
    )
    .unwrap();
    s.set("environment[0].position", "[0.0, 0.0, 0.40]")
        .unwrap();
}

/// The contacts of `scenario`'s cell on links other than the tool's
/// (`<link>/<object>`).
pub fn other_links(scenario: &delayref::scenario::Scenario) -> Vec<String> {
    let cell = scenario.build().unwrap();
    let names = cell.contact_names().iter();
    names.filter(|n| n.contains('/')).cloned().collect()
}

/// A bundled scenario.
pub fn bundled(name: &str) -> delayref::scenario::Scenario {
    delayref::scenario::Scenario::load(scenario_path(name)).unwrap()
}

/// The `--unset`/`--set` arguments that turn `polish_ur5e.toml` (and the
/// curved-part scenarios) back into what they were before issue 21 (no
/// `[drc.approach]`, the 20 Hz rate filter, 12 s): for the tests of the
/// issues before it, whose subject is that loop.
pub const BEFORE_ISSUE_21_ARGS: [&str; 6] = [
    "--unset",
    "drc.approach",
    "--set",
    "drc.rate_filter=20",
    "--set",
    "sim.duration=12",
];

/// A bundled scenario as it was before issue 21 ([`BEFORE_ISSUE_21_ARGS`]).
pub fn before_issue_21(name: &str) -> delayref::scenario::Scenario {
    let mut s = bundled(name);
    s.unset("drc.approach").unwrap();
    s.set("drc.rate_filter", "20").unwrap();
    s.set("sim.duration", "12").unwrap();
    s
}

/// A bundled scenario with its text edited in memory, parsed as if it were
/// the bundled file (so relative paths hold); nothing is written into
/// `scenarios/`. The edit must change the text.
pub fn edited(name: &str, edit: impl Fn(String) -> String) -> delayref::scenario::Scenario {
    try_edited(name, edit).unwrap()
}

/// [`edited`], for edits that may not parse.
pub fn try_edited(
    name: &str,
    edit: impl Fn(String) -> String,
) -> Result<delayref::scenario::Scenario, delayref::scenario::ScenarioError> {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    let changed = edit(text.clone());
    assert_ne!(changed, text, "the edit must change the scenario");
    delayref::scenario::Scenario::from_str_at(&changed, scenario_path(name))
}

/// Runs a scenario without writing files: its record and summary.
pub fn run(s: &delayref::scenario::Scenario) -> (delayref::sim::Recorder, delayref::cell::Summary) {
    let r = s.run(None).unwrap();
    (r.recorder, r.summary)
}

/// `cell`'s sampled analysis with one period of added latency tried (the
/// latency margin left out), for tests of the multipliers themselves.
pub fn analyze_quick(cell: &delayref::cell::Cell) -> delayref::analysis::sampled::SampledReport {
    delayref::analysis::sampled::analyze(
        cell,
        &delayref::analysis::sampled::SampledOptions {
            latency_cap: 1,
            ..Default::default()
        },
    )
    .unwrap()
}

/// The last operating point of `r`, which must be the end at rest.
pub fn at_rest(
    r: &delayref::analysis::sampled::SampledReport,
) -> &delayref::analysis::sampled::PointReport {
    let p = r.points.last().expect("an operating point");
    assert!(
        matches!(
            p.operating_point.as_ref().map(|o| o.kind),
            Some(delayref::analysis::sampled::OperatingKind::AtRest)
        ),
        "{:?}",
        p.operating_point
    );
    p
}

/// An empty folder of its own for a test's files (`name` tells the
/// tests apart), emptied first.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("delayref-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small Monte-Carlo study of the polishing scenario (three fields: a
/// payload, the table's stiffness, its height).
pub const MC_STUDY: &str = r#"
[[vary]]
field = "plant.payload.mass"
dist = "uniform"
low = 0.0
high = 2.0

[[vary]]
field = "environment[0].stiffness"
dist = "loguniform"
low = 0.3
high = 3.0
apply = "scale"

[[vary]]
field = "environment[0].position[2]"
dist = "normal"
mean = 0.0
std = 0.002
apply = "offset"

[success]
force_tolerance = 0.002
"#;

/// The paper's rig with the surface there from the start (contact planned
/// at l = 0, as in its section 2) for long enough to settle.
pub fn paper_settling(alpha: f64, ke: f64) -> delayref::paper::PaperParams {
    delayref::paper::PaperParams {
        alpha,
        ke,
        contact_start: 0.0,
        contact_end: 40.0,
        duration: 40.0,
        path_duration: 100.0,
        ..delayref::paper::PaperParams::default()
    }
}

/// One frictionless press of `force` N on contact `contact`, whose outward
/// normal is −x (the paper rig's surface), at the origin.
pub fn press_x(contact: usize, force: f64) -> [delayref::control::ContactMeasurement; 1] {
    [delayref::control::ContactMeasurement {
        contact,
        normal_force: force,
        normal: -nalgebra::Vector3::x(),
        point: nalgebra::Vector3::zeros(),
        force: -nalgebra::Vector3::x() * force,
    }]
}

/// The paper's rig, its path (`speed · path_duration` along x from the
/// origin) and its task-space PD, as library objects.
pub fn paper_parts(
    p: &delayref::paper::PaperParams,
) -> (
    delayref::Model,
    Box<dyn delayref::path::Path>,
    Box<dyn delayref::control::InnerLoop>,
) {
    use delayref::control::{TaskPd, TaskPdGains};
    let model = delayref::paper::model(p.m, p.c).unwrap();
    let tool = model.frame_id("tool").unwrap();
    let inner = TaskPd::new(&model, tool, TaskPdGains::position(p.kp, p.kd)).unwrap();
    let path = delayref::path::StraightLine::new(
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::new(p.speed * p.path_duration, 0.0, 0.0),
        p.path_duration,
        nalgebra::Matrix3::identity(),
    )
    .unwrap();
    (model, Box::new(path), Box::new(inner))
}

/// The paper rig's controller input at t = 1 s, q = q̇ = 0.1, with
/// `contacts` and no wrench.
pub fn sdof_input(
    contacts: &[delayref::control::ContactMeasurement],
) -> delayref::control::ControlInput<'_> {
    delayref::control::ControlInput {
        t: 1.0,
        q: &[0.1],
        v: &[0.1],
        contacts,
        wrench: None,
        joint_torque: None,
    }
}

/// example-robot-data's install prefix (`cmeel.prefix`): the shared URDFs'
/// ROS package with its real meshes, which `scripts/test.sh` installs and
/// names in `DELAYREF_ROBOT_DATA`. The tests that need it fail without it.
pub fn robot_data() -> PathBuf {
    let p = PathBuf::from(std::env::var_os("DELAYREF_ROBOT_DATA").expect(
        "DELAYREF_ROBOT_DATA must name example-robot-data's cmeel.prefix: scripts/test.sh installs it and sets it",
    ));
    assert!(
        p.join("share/example-robot-data/package.xml").is_file(),
        "{}: not example-robot-data's prefix",
        p.display()
    );
    p
}

/// The SHA-256 of `signals.csv` as the baseline (`tests/baseline/`) was
/// written: the columns of the record before its orientations, plan and
/// wrench groups came in, each value at 13 significant digits (`{:.12e}`).
/// `signals.csv` now holds every value in its shortest exact form, so the
/// old file is rebuilt from it byte for byte (a value read back is the
/// recorded `f64`), and every committed hash still checks the same
/// signals.
pub fn legacy_csv_sha(path: &std::path::Path) -> String {
    use sha2::{Digest, Sha256};
    let mut r = csv::Reader::from_path(path).expect("signals.csv");
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let newer = [
        "x_q", "xd_q", "xp_", "fx_", "fy_", "fz_", "mx_", "my_", "mz_",
    ];
    let kept: Vec<usize> = (0..header.len())
        .filter(|&i| !newer.iter().any(|p| header[i].starts_with(p)))
        .collect();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(kept.iter().map(|&i| &header[i])).unwrap();
    for row in r.records() {
        let row = row.unwrap();
        w.write_record(kept.iter().map(|&i| {
            let x: f64 = row[i].parse().expect("a number");
            format!("{x:.12e}")
        }))
        .unwrap();
    }
    let bytes = w.into_inner().unwrap();
    format!("{:x}", Sha256::digest(&bytes))
}

/// The paper's 1-DOF cart (`robots/paper_sdof.urdf`) with no contact, at
/// step `dt` with a 1 ms control period and `integrator`, at rest at
/// `q = 0`; no plant settings and not started.
pub fn paper_cart(
    model: &delayref::Model,
    dt: f64,
    integrator: delayref::sim::Integrator,
) -> delayref::sim::Simulator {
    let contacts = delayref::contact::ContactModel::new(
        model,
        delayref::contact::RobotShapes::Tool(model.frame_id("tool").unwrap()),
        Vec::new(),
    )
    .unwrap();
    let settings = delayref::sim::SimSettings {
        dt,
        control: delayref::sim::ControlRate::Period(1e-3),
        integrator,
        duration: 10.0,
        ..delayref::sim::SimSettings::default()
    };
    delayref::sim::Simulator::new(model, contacts, settings).unwrap()
}
