use delayref::analysis::{jacobian, DrcClosedLoop};
use delayref::scenario::Scenario;
fn main() {
    let mut s = Scenario::load("scenarios/polish_ur5e.toml").unwrap();
    for (k, v) in [
        ("inner.kp", "400"),
        ("inner.kd", "40"),
        ("environment[0].stiffness", "3e4"),
        ("drc.force_filter", "50"),
    ] {
        s.set(k, v).unwrap();
    }
    let mut cell = s.build().unwrap().with_continuous_control();
    cell.run().unwrap();
    let sim = cell.simulator();
    let t = sim.time();
    let mut w: Vec<f64> = sim.q().to_vec();
    w.extend_from_slice(sim.v());
    w.extend_from_slice(sim.controller_state());
    w[12] = t - cell.path_start() - w[12];
    let mut x = w.clone();
    x[12] = t - cell.path_start() - w[12];
    let mut xd = vec![0.0; x.len()];
    {
        let (sim, c) = cell.parts_mut();
        sim.closed_loop_derivative(c, t, &x, &mut xd).unwrap();
        sim.contacts_mut().freeze_friction();
    }
    let (sim, c) = cell.parts_mut();
    let mut lin = DrcClosedLoop::new(sim, c, t).unwrap();
    let n = w.len();
    let mut f = vec![0.0; n];
    let mut x = w.clone();
    for it in 0..12 {
        lin.derivative(&x, &mut f).unwrap();
        let r = f.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        let imax = f
            .iter()
            .enumerate()
            .fold(
                (0, 0.0f64),
                |b, (i, a)| if a.abs() > b.1 { (i, a.abs()) } else { b },
            )
            .0;
        let mut g = |a: &[f64], o: &mut [f64]| lin.derivative(a, o);
        let j = jacobian(&mut g, &x).unwrap();
        let sv = j.clone().svd(false, false).singular_values;
        let dx = j
            .lu()
            .solve(&nalgebra::DVector::from_iterator(n, f.iter().map(|v| -v)));
        println!(
            "it {it}: |F| {r:.3e} (row {imax}) cond {:.2e} x13 {:.4} l {:.4}",
            sv.max() / sv.min(),
            x[13],
            x[12]
        );
        let Some(dx) = dx else {
            println!("singular");
            break;
        };
        for i in 0..n {
            x[i] += dx[i];
        }
    }
}
