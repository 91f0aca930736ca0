//! Quick look at the paper experiment (development aid).
fn main() {
    for alpha in [1.0, 100.0] {
        let p = delayref::paper::PaperParams { alpha, ..Default::default() };
        let r = delayref::paper::run(&p).unwrap();
        println!("alpha {alpha}: steady F {:.6} pen {:.6} T_rem {:.6} T_formula {:.6} final T {:.6} completion {:?} maxF {:.3} maxU {:.1} xd {:.6} l {:.6}",
            r.steady_force, r.steady_penetration, r.delay_at_removal, r.delay_formula, r.final_delay, r.completion_time, r.max_force, r.max_control, r.steady_reference, r.steady_path_variable);
    }
}
