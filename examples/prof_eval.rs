use design::evaluate::{evaluate, Mode};
use design::spec::{Objective, Requirements};
use plant::flexible_joint::FlexibleJoint;
use std::time::Instant;
fn main() {
    let g = FlexibleJoint::default().transfer_function().unwrap();
    let a: Vec<f64> = std::env::args().skip(1).map(|x| x.parse().unwrap()).collect();
    let c = plant::TransferFunction::new(&a[..3], &a[3..]).unwrap();
    let req = Requirements::default();
    let l = c.series(&g);
    let n = 2000;
    let t = Instant::now();
    for _ in 0..n {
        let _ = l.poles().unwrap();
    }
    println!("poles: {:.1} us", t.elapsed().as_secs_f64() / n as f64 * 1e6);
    let t = Instant::now();
    for _ in 0..n {
        let _ = plant::stability::closed_loop(&l).unwrap();
    }
    println!("closed_loop: {:.1} us", t.elapsed().as_secs_f64() / n as f64 * 1e6);
    let cl = plant::stability::closed_loop(&l).unwrap();
    let t = Instant::now();
    for _ in 0..n {
        let _ = plant::margins::margins_with(&l, &cl).unwrap();
    }
    println!("margins_with: {:.1} us", t.elapsed().as_secs_f64() / n as f64 * 1e6);
    let tt = l.unity_feedback().unwrap();
    let t = Instant::now();
    for _ in 0..n {
        let _ = plant::timeresp::step_info(&tt).unwrap();
    }
    println!("{:?}", plant::timeresp::step_info(&tt).unwrap());
    println!("poles {:?}", tt.poles().unwrap());
    println!("step_info: {:.1} us", t.elapsed().as_secs_f64() / n as f64 * 1e6);
    let t = Instant::now();
    for _ in 0..n {
        let _ = evaluate(&c, &g, &req, Objective::SettlingTime, Mode::Search).unwrap();
    }
    println!("evaluate: {:.1} us", t.elapsed().as_secs_f64() / n as f64 * 1e6);
}
#[allow(dead_code)]
fn dbg_info() {}
