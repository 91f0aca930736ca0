use delayref::qp::{QpInput, QpSettings, TorqueQp};
use delayref::{dynamics, Data, Model};
fn main() {
    let model = Model::from_urdf_str(delayref::robots::UR5E_URDF).unwrap();
    let q = vec![0.0, -1.2, 1.4, -1.57, -1.57, 0.0];
    let n = 6;
    let mut data = Data::new(&model);
    let m = dynamics::crba(&model, &mut data, &q).unwrap().clone();
    let minv = m.try_inverse().unwrap();
    let h = dynamics::gravity_torques(&model, &mut data, &q)
        .unwrap()
        .clone();
    let effort: Vec<f64> = model.limits().effort.iter().copied().collect();
    let lo: Vec<f64> = effort.iter().map(|e| -e).collect();
    let tau0: Vec<f64> = (0..n)
        .map(|i| {
            h[i] + if i < 2 {
                1.5 * effort[i]
            } else {
                0.2 * effort[i]
            }
        })
        .collect();
    for tol in [1e-9] {
        let mut qp = TorqueQp::new(&lo, &effort, QpSettings::default()).unwrap();
        let mut tau = vec![0.0; n];
        for k in 0..3000 {
            let t = std::time::Instant::now();
            let out = qp.solve(
                &QpInput {
                    mass_inverse: &minv,
                    tau0: &tau0,
                    tau1: &vec![0.0; n],
                    bias: h.as_slice(),
                    rate_change_desired: 0.0,
                },
                &mut tau,
            );
            if out.fallback.is_some() || k % 1000 == 0 {
                println!(
                    "tol {tol}: {:?} {:?} {:?} in {:?}; minv diag {:?}",
                    out,
                    tau,
                    qp.debug_status(),
                    t.elapsed(),
                    (0..n).map(|i| minv[(i, i)]).collect::<Vec<_>>()
                );
            }
        }
    }
}
