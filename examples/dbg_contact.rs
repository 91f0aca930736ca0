fn main() {
    let p = delayref::paper::PaperParams::default();
    let model = delayref::paper::model(p.m, p.c).unwrap();
    let tool = model.frame_id("tool").unwrap();
    println!("collisions: {:?}", model.collisions().iter().map(|c| (&c.link, c.frame, c.joint)).collect::<Vec<_>>());
    let mut cm = delayref::contact::ContactModel::new(&model, delayref::contact::RobotShapes::Tool(tool), vec![delayref::paper::surface(&p)]).unwrap();
    println!("names {:?}", cm.names());
    let mut data = delayref::Data::new(&model);
    let mut tau = nalgebra::DVector::zeros(1);
    for x in [-0.1, 0.0, 0.05, 0.3] {
        cm.evaluate(&model, &mut data, 4.0, &[x], &[0.0], &mut tau).unwrap();
        println!("x {x}: {:?} tau {}", cm.states()[0], tau[0]);
    }
}
