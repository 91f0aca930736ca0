//! Reducing a run's record to the numbers users look at first.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use serde::Serialize;

use crate::sim::Recorder;

/// One contact over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactSummary {
    /// Largest normal force, N.
    pub max_normal_force: f64,
    /// Mean normal force over the last 10 % of the samples in contact, N
    /// (null when the contact never touched).
    pub steady_normal_force: Option<f64>,
    /// Total time in contact, s.
    pub time_in_contact: f64,
    /// Normal force at the end of the run, N.
    pub final_normal_force: f64,
}

/// What `delayref run` writes to `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// First time the path variable reached `l_f`, s (null: not within the run).
    pub completion_time: Option<f64>,
    /// Path variable `l` at the end, s.
    pub final_path_variable: f64,
    /// Delay `T` at the end, s.
    pub final_delay: f64,
    /// Per contact.
    pub contacts: BTreeMap<String, ContactSummary>,
    /// Largest |commanded torque| per joint, joint order, N·m or N.
    pub max_abs_torque: Vec<f64>,
    /// Largest distance from the tool to the path's geometry, m.
    pub max_path_error: f64,
    /// Largest distance from the tool to the reference `x_d`, m.
    pub max_tracking_error: f64,
    /// Torque-QP statistics, when the QP is on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qp: Option<crate::qp::QpStats>,
}

fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// What [`summarize`] needs to know about the cell besides the record.
#[derive(Clone, Copy, Debug)]
pub struct SummaryContext<'a> {
    /// Contact names, index order.
    pub contact_names: &'a [String],
    /// Number of joints.
    pub nv: usize,
    /// `l_f`, s.
    pub path_duration: f64,
    /// Path start time `t₀`, s.
    pub path_start: f64,
    /// Directional delay: the path completes on time (the surface part).
    pub directional: bool,
    /// The path geometry as a dense polyline.
    pub path_samples: &'a [Vector3<f64>],
}

/// Reduces a record. With the directional delay the path "completes" when
/// its on-time (tangential) part does, at `t₀ + l_f`; with the scalar delay
/// when the delayed path variable reaches `l_f`.
pub fn summarize(rec: &Recorder, ctx: &SummaryContext) -> Summary {
    let SummaryContext {
        contact_names,
        nv,
        path_duration,
        path_start,
        directional,
        path_samples,
    } = *ctx;
    let col = |n: &str| rec.column(n).unwrap_or_default();
    let t = col("t");
    let l = col("l");
    let delay = col("T");
    let dt = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
    let mut contacts = BTreeMap::new();
    for name in contact_names {
        let f = col(&format!("F_{name}"));
        let touching: Vec<f64> = f.iter().copied().filter(|x| *x > 0.0).collect();
        let tail = touching.len() / 10;
        let steady = (!touching.is_empty()).then(|| {
            let part = &touching[touching.len() - tail.max(1)..];
            part.iter().sum::<f64>() / part.len() as f64
        });
        contacts.insert(
            name.clone(),
            ContactSummary {
                max_normal_force: f.iter().fold(0.0, |m: f64, x| m.max(*x)),
                steady_normal_force: steady,
                time_in_contact: touching.len() as f64 * dt,
                final_normal_force: *f.last().unwrap_or(&0.0),
            },
        );
    }
    let max_abs_torque = (0..nv)
        .map(|j| {
            col(&format!("tau{j}"))
                .iter()
                .fold(0.0, |m: f64, x| m.max(x.abs()))
        })
        .collect();
    let (x, y, z) = (col("x_x"), col("x_y"), col("x_z"));
    let (xd, yd, zd) = (col("xd_x"), col("xd_y"), col("xd_z"));
    let mut max_path_error = 0.0f64;
    let mut max_tracking_error = 0.0f64;
    for k in 0..t.len() {
        let p = Vector3::new(x[k], y[k], z[k]);
        let d = path_samples
            .windows(2)
            .map(|w| point_segment_distance(&p, &w[0], &w[1]))
            .fold(f64::INFINITY, f64::min);
        if d.is_finite() {
            max_path_error = max_path_error.max(d);
        }
        max_tracking_error = max_tracking_error.max((p - Vector3::new(xd[k], yd[k], zd[k])).norm());
    }
    Summary {
        completion_time: if directional {
            t.iter()
                .find(|ti| **ti - path_start >= path_duration)
                .copied()
        } else {
            t.iter()
                .zip(&l)
                .find(|(_, li)| **li >= path_duration)
                .map(|(ti, _)| *ti)
        },
        final_path_variable: *l.last().unwrap_or(&f64::NAN),
        final_delay: *delay.last().unwrap_or(&f64::NAN),
        contacts,
        max_abs_torque,
        max_path_error,
        max_tracking_error,
        qp: None,
    }
}
