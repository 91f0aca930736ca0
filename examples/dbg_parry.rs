use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::shape::{Ball, HalfSpace};
fn main() {
    let hs = HalfSpace::new(Vector::new(-1.0, 0.0, 0.0));
    let ball = Ball::new(0.01);
    let ph = Pose::translation(0.01, 0.0, 0.0);
    for x in [-0.1, 0.0, 0.3] {
        let pb = Pose::translation(x, 0.0, 0.0);
        let c = parry3d_f64::query::contact(&pb, &ball, &ph, &hs, 0.0);
        println!("ball first x={x}: {:?}", c.map(|c| c.map(|c| (c.dist, c.normal1, c.normal2, c.point1))));
        let c = parry3d_f64::query::contact(&ph, &hs, &pb, &ball, 0.0);
        println!("hs first   x={x}: {:?}", c.map(|c| c.map(|c| (c.dist, c.normal1, c.normal2, c.point1, c.point2))));
    }
}
