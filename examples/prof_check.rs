use design::evaluate::{evaluate, Mode};
use design::model_set::{ModelSetSpec, PlantSpec};
use design::spec::{Objective, Requirements};
use std::time::Instant;
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|x| x.parse().unwrap()).collect();
    let c = plant::TransferFunction::new(&a[..3], &a[3..]).unwrap();
    let models = ModelSetSpec::paper().expand(&PlantSpec::default()).unwrap();
    let req = Requirements::default();
    for m in &models {
        let l = c.series(&m.tf);
        let t = Instant::now();
        let n = 20;
        for _ in 0..n {
            evaluate(&c, &m.tf, &req, Objective::SettlingTime, Mode::Search).unwrap();
        }
        let ev = evaluate(&c, &m.tf, &req, Objective::SettlingTime, Mode::Search).unwrap();
        let t1 = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        let tt = l.unity_feedback().unwrap();
        let t = Instant::now();
        for _ in 0..n {
            plant::timeresp::step_info(&tt).unwrap();
        }
        let t2 = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        let si = plant::timeresp::step_info(&tt).unwrap();
        println!(
            "{} eval {:.0} us step {:.0} us horizon {:.1} ts {:?} pass {}",
            m.label, t1, t2, si.horizon_s, ev.settling_time_s, ev.pass
        );
    }
}
