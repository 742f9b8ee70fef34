use design::evaluate::certify;
use design::model_set::{ModelSetSpec, PlantSpec};
use design::spec::{Objective, Requirements};
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|x| x.parse().unwrap()).collect();
    let c = plant::TransferFunction::new(&a[..3], &a[3..]).unwrap();
    let models = ModelSetSpec::paper().expand(&PlantSpec::default()).unwrap();
    let plants: Vec<_> = models.iter().map(|m| m.tf.clone()).collect();
    let cert = certify(&c, &plants, &Requirements::default(), Objective::SettlingTime).unwrap();
    for (m, e) in models.iter().zip(&cert.models) {
        println!(
            "{} stab={} gm={:?} pm={:?} ts={:?} os={:?} zmin={:.2e}",
            m.label,
            e.stability,
            e.gain_margin_db,
            e.phase_margin_deg,
            e.settling_time_s,
            e.overshoot_pct,
            e.min_damping_ratio
        );
    }
}
