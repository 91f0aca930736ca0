use delayref::paper::{self, PaperParams};
use delayref::sim::ControlRate;
fn main() {
    let base = PaperParams { kd: 50.0, control: ControlRate::Continuous, contact_start: 0.0, contact_end: 40.0, duration: 40.0, path_duration: 100.0, ..PaperParams::default() };
    let am = base.sdof().alpha_max().unwrap();
    for f in [0.9, 1.1] {
        let r = paper::run(&PaperParams { alpha: f * am, ..base }).unwrap();
        let t = r.recorder.column("t").unwrap();
        let fz = r.recorder.column("F_surface").unwrap();
        let mut s = String::new();
        for w in 0..20 {
            let (a, b) = (2.0 * w as f64, 2.0 * w as f64 + 2.0);
            let v: Vec<f64> = t.iter().zip(&fz).filter(|(ti, _)| **ti >= a && **ti < b).map(|(_, x)| *x).collect();
            let mx = v.iter().cloned().fold(f64::MIN, f64::max); let mn = v.iter().cloned().fold(f64::MAX, f64::min);
            s += &format!("{:.2e} ", mx - mn);
        }
        println!("{f}: F_eq {:.3}  {s}", 1.0 / (f * am));
    }
}
