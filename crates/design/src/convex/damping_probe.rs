use super::affine_loop::pid_filter_tf;
use plant::TransferFunction;
#[test]
#[ignore = "diagnostic probe, prints closed-loop damping"]
fn probe() {
    let (ja, jm, g, l, m) = (0.03, 0.004, 9.81, 0.135, 0.6);
    for (x, wf, zf) in [
        ([0.0, 1.580219, 0.067639], 10.0, 0.5),
        ([0.0, 3.314860, 0.141994], 20.0, 0.5),
        ([0.0, 0.837019, 0.035827], 20.0, 0.3),
    ] {
        for k in [10.0, 31.0, 55.0] {
            let p = TransferFunction::new(
                &[k],
                &[ja * jm, 0.0, ja * k + m * g * l * jm + k * jm, 0.0, m * g * l * k],
            )
            .unwrap();
            let cl = plant::closed_loop(&pid_filter_tf(x, wf, zf).unwrap().series(&p)).unwrap();
            let zmin = cl.poles.iter().map(|p| -p.re / p.norm()).fold(f64::INFINITY, f64::min);
            let slow = cl.poles.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
            eprintln!("x {x:?} k {k}: {} min zeta {zmin:.2e} min decay {slow:.3e} 1/s", cl.stability);
        }
    }
}
