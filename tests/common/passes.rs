//! The raster's passes in a polishing run's record: where the plan cruises
//! along a pass with the tool in contact, and how the force and the
//! tangential progress behave there.

use delayref::sim::Recorder;

pub fn col(rec: &Recorder, n: &str) -> Vec<f64> {
    rec.column(n).unwrap_or_else(|| panic!("no column {n}"))
}

/// Tangential (x, y) speed of a column triple by central differences.
pub fn planar_speed(rec: &Recorder, prefix: &str) -> Vec<f64> {
    let (t, x, y) = (
        col(rec, "t"),
        col(rec, &format!("{prefix}_x")),
        col(rec, &format!("{prefix}_y")),
    );
    let mut s = vec![0.0; t.len()];
    for k in 1..t.len() - 1 {
        let dt = t[k + 1] - t[k - 1];
        s[k] = ((x[k + 1] - x[k - 1]).powi(2) + (y[k + 1] - y[k - 1]).powi(2)).sqrt() / dt;
    }
    s
}

/// One pass after its first `settle` seconds (the lag built in the corner
/// decays).
#[derive(Debug)]
pub struct Pass {
    pub start: f64,
    pub end: f64,
    /// Smallest and largest normal force, N.
    pub force: (f64, f64),
    /// Worst |tool speed − planned speed| / planned speed.
    pub worst_speed: f64,
    /// Arc length the tool covered over the arc length planned.
    pub progress: f64,
}

/// The passes at least 1 s long: planned motion along one direction at the
/// cruise speed `v_max`, the tool in contact with `force` (a column), and
/// no planned motion across the pass.
pub fn passes(rec: &Recorder, force: &str, v_max: f64, settle: f64) -> Vec<Pass> {
    let t = col(rec, "t");
    let f = col(rec, force);
    let plan = planar_speed(rec, "xd");
    let tool = planar_speed(rec, "x");
    let yd = col(rec, "xd_y");
    let n = t.len();
    let on = |k: usize| {
        k > 0
            && k + 1 < n
            && plan[k] > 0.999 * v_max
            && f[k] > 0.0
            && ((yd[k + 1] - yd[k - 1]) / (t[k + 1] - t[k - 1])).abs() < 1e-6
    };
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        if !on(k) {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && on(k) {
            k += 1;
        }
        if t[k - 1] - t[a] < 1.0 {
            continue;
        }
        let from = (a..k).find(|&i| t[i] >= t[a] + settle).unwrap_or(a);
        let seg = from..k;
        let fmin = seg.clone().map(|i| f[i]).fold(f64::INFINITY, f64::min);
        let fmax = seg.clone().map(|i| f[i]).fold(f64::NEG_INFINITY, f64::max);
        let worst = seg
            .clone()
            .map(|i| (tool[i] - plan[i]).abs() / plan[i])
            .fold(0.0, f64::max);
        let covered: f64 = seg.clone().map(|i| tool[i]).sum();
        let planned: f64 = seg.map(|i| plan[i]).sum();
        out.push(Pass {
            start: t[from],
            end: t[k - 1],
            force: (fmin, fmax),
            worst_speed: worst,
            progress: covered / planned,
        });
    }
    out
}
