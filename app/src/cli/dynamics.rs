//! `delayref dynamics`: one state of a URDF through every algorithm.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use nalgebra::{DMatrix, Matrix6xX};
use serde::Serialize;

use super::{parse_lock, CliError};
use delayref::dynamics;
use delayref::model::{LoadOptions, Model};
use delayref::Data;

/// Arguments of `delayref dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    /// The robot description.
    pub urdf: PathBuf,
    /// Lock a joint at a value (rad or m), removing it from the model; repeatable.
    #[arg(long = "lock", value_name = "NAME=VALUE", value_parser = parse_lock)]
    pub lock: Vec<(String, f64)>,
    /// Joint positions, one per joint in joint order (rad or m).
    #[arg(long, num_args = 1.., allow_negative_numbers = true, required = true)]
    pub q: Vec<f64>,
    /// Joint velocities (default zero).
    #[arg(long, num_args = 1.., allow_negative_numbers = true)]
    pub v: Option<Vec<f64>>,
    /// Joint accelerations (default zero).
    #[arg(long, num_args = 1.., allow_negative_numbers = true)]
    pub a: Option<Vec<f64>>,
    /// Links whose pose, Jacobian and bias acceleration to print; repeatable.
    #[arg(long = "link", num_args = 1..)]
    pub links: Vec<String>,
    /// Print JSON (keys as in ../shared/golden) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Where ROS package NAME is (its own folder), for `package://NAME/…`
    /// meshes; searched before ROS_PACKAGE_PATH and AMENT_PREFIX_PATH;
    /// repeatable.
    #[arg(long = "package", value_name = "NAME=DIR", value_parser = parse_package)]
    pub packages: Vec<(String, PathBuf)>,
    /// A folder that holds ROS packages (Pinocchio's `package_dirs`);
    /// repeatable.
    #[arg(long = "package-dir", value_name = "DIR")]
    pub package_dirs: Vec<PathBuf>,
    /// A mesh that is not found is an error, not a warning.
    #[arg(long)]
    pub require_meshes: bool,
}

fn parse_package(s: &str) -> Result<(String, PathBuf), String> {
    match s.split_once('=') {
        Some((name, dir)) if !name.is_empty() && !dir.is_empty() => {
            Ok((name.to_string(), PathBuf::from(dir)))
        }
        _ => Err(format!("expected NAME=DIR, got '{s}'")),
    }
}

/// One of the model's meshes, and the file it resolved to (None: not found).
#[derive(Serialize)]
struct MeshOut {
    link: String,
    role: &'static str,
    filename: String,
    file: Option<PathBuf>,
}

#[derive(Serialize)]
struct LinkOut {
    translation: Vec<f64>,
    rotation: Vec<Vec<f64>>,
    jacobian: Vec<Vec<f64>>,
    bias_acceleration: Vec<f64>,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct Out {
    joint_names: Vec<String>,
    tau: Vec<f64>,
    M: Vec<Vec<f64>>,
    g: Vec<f64>,
    h: Vec<f64>,
    kinetic_energy: f64,
    potential_energy: f64,
    links: BTreeMap<String, LinkOut>,
    meshes: Vec<MeshOut>,
}

/// Every collision and visual mesh of `model`.
fn meshes(model: &Model) -> Vec<MeshOut> {
    model
        .geometries()
        .filter_map(|(role, o)| match &o.geometry {
            delayref::model::Geometry::Mesh { filename, path, .. } => Some(MeshOut {
                link: o.link.clone(),
                role: role.name(),
                filename: filename.clone(),
                file: path.clone(),
            }),
            _ => None,
        })
        .collect()
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn vector_arg(what: &str, v: &Option<Vec<f64>>, model: &Model) -> Result<Vec<f64>, CliError> {
    let nv = model.nv();
    match v {
        None => Ok(vec![0.0; nv]),
        Some(v) => check_arg(what, v, model).map(|_| v.clone()),
    }
}

fn check_arg(what: &str, v: &[f64], model: &Model) -> Result<(), CliError> {
    if v.len() != model.nv() {
        return Err(CliError::Usage(format!(
            "{what} has {} values but the model has {} joints: {}",
            v.len(),
            model.nv(),
            model.joint_names().join(", ")
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(CliError::Usage(format!("{what}[{i}] is not finite")));
    }
    Ok(())
}

pub(super) fn run(args: &DynamicsArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let mut opts = LoadOptions {
        locked: args.lock.clone(),
        require_meshes: args.require_meshes,
        ..LoadOptions::default()
    };
    opts.packages.package_dirs = args.package_dirs.clone();
    for (name, dir) in &args.packages {
        opts = opts.package(name, dir);
    }
    let model = Model::from_urdf_file_with(&args.urdf, &opts)?;
    for w in model.warnings() {
        eprintln!("warning: {w}");
    }
    check_arg("--q", &args.q, &model)?;
    let q = args.q.clone();
    let v = vector_arg("--v", &args.v, &model)?;
    let a = vector_arg("--a", &args.a, &model)?;
    let frames = args
        .links
        .iter()
        .map(|n| model.frame_id(n).map(|id| (n.clone(), id)))
        .collect::<Result<Vec<_>, _>>()?;

    let mut data = Data::new(&model);
    let tau = dynamics::rnea(&model, &mut data, &q, &v, &a)?.clone();
    let g = dynamics::gravity_torques(&model, &mut data, &q)?.clone();
    let h = dynamics::nonlinear_effects(&model, &mut data, &q, &v)?.clone();
    let m = dynamics::crba(&model, &mut data, &q)?.clone();
    let ke = dynamics::kinetic_energy(&model, &mut data, &q, &v)?;
    let pe = dynamics::potential_energy(&model, &mut data, &q)?;
    let mut jac = Matrix6xX::zeros(model.nv());
    let mut links = BTreeMap::new();
    for (name, id) in &frames {
        let bias = dynamics::frame_bias_acceleration(&model, &mut data, &q, &v, *id)?;
        let x = dynamics::frame_placement(&model, &data, *id)?;
        dynamics::frame_jacobian(&model, &data, *id, &mut jac)?;
        let jm = DMatrix::from_column_slice(6, model.nv(), jac.as_slice());
        let rm = DMatrix::from_column_slice(3, 3, x.rotation.as_slice());
        links.insert(
            name.clone(),
            LinkOut {
                translation: x.translation.iter().copied().collect(),
                rotation: rows(&rm),
                jacobian: rows(&jm),
                bias_acceleration: bias.iter().copied().collect(),
            },
        );
    }
    let result = Out {
        joint_names: model.joint_names().iter().map(|s| s.to_string()).collect(),
        tau: tau.iter().copied().collect(),
        M: rows(&m),
        g: g.iter().copied().collect(),
        h: h.iter().copied().collect(),
        kinetic_energy: ke,
        potential_energy: pe,
        links,
        meshes: meshes(&model),
    };
    if args.json {
        serde_json::to_writer_pretty(&mut *out, &result)?;
        writeln!(out)?;
        return Ok(());
    }
    print_text(&result, model.name(), (&q, &v, &a), out)
}

/// The human-readable form of `result`, with the state `(q, q̇, q̈)`.
fn print_text(
    result: &Out,
    robot: &str,
    (q, v, a): (&[f64], &[f64], &[f64]),
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let (ke, pe) = (result.kinetic_energy, result.potential_energy);
    writeln!(
        out,
        "robot '{}', {} joints (SI units; joint order below)",
        robot,
        q.len()
    )?;
    let vecline = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:12.6}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    writeln!(
        out,
        "{:>24} {:>12} {:>12} {:>12}",
        "joint", "q", "qd", "qdd"
    )?;
    for (i, n) in result.joint_names.iter().enumerate() {
        writeln!(out, "{n:>24} {:12.6} {:12.6} {:12.6}", q[i], v[i], a[i])?;
    }
    writeln!(out, "tau  [N·m|N] {}", vecline(&result.tau))?;
    writeln!(out, "g    [N·m|N] {}", vecline(&result.g))?;
    writeln!(out, "h    [N·m|N] {}", vecline(&result.h))?;
    writeln!(out, "M (mass matrix):")?;
    for r in &result.M {
        writeln!(out, "    {}", vecline(r))?;
    }
    writeln!(out, "kinetic energy   {ke:.9} J")?;
    writeln!(out, "potential energy {pe:.9} J")?;
    for (name, l) in &result.links {
        writeln!(out, "link '{name}':")?;
        writeln!(out, "  translation [m] {}", vecline(&l.translation))?;
        writeln!(out, "  rotation:")?;
        for r in &l.rotation {
            writeln!(out, "    {}", vecline(r))?;
        }
        writeln!(out, "  jacobian (world-aligned, rows vx vy vz wx wy wz):")?;
        for r in &l.jacobian {
            writeln!(out, "    {}", vecline(r))?;
        }
        writeln!(
            out,
            "  bias acceleration J̇q̇ [m/s², rad/s²] {}",
            vecline(&l.bias_acceleration)
        )?;
    }
    Ok(())
}
