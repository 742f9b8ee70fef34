//! How the robust PID with second-order filter of the `box_certify` tests and
//! bench was found: a seeded random search (log-uniform start, then
//! multiplicative perturbations of the best) over (Kd, Kp, Ki, ωf, ζf) of
//! `C = (Kd s² + Kp s + Ki)/(s (s²/ωf² + 2ζf s/ωf + 1))`, maximizing the worst
//! over a 5 × 5 grid of k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg of
//! min(GM − 20 dB, (PM − 40°)/2, 5·(ωc − 2 rad/s), 3). The grid is only the
//! search's; `flexloop certify` then proves the result over the whole box.
//!
//! cargo run --release -p design --example find_pid2
use plant::margins;
use plant::FlexibleJoint;
use plant::Stability;
use plant::TransferFunction;
fn ctrl(x: &[f64]) -> TransferFunction {
    let (kd, kp, ki, wf, zf) = (x[0], x[1], x[2], x[3], x[4]);
    TransferFunction::new(&[kd, kp, ki], &[1.0 / (wf * wf), 2.0 * zf / wf, 1.0, 0.0]).unwrap()
}
fn score(x: &[f64]) -> f64 {
    if x.iter().any(|v| *v <= 0.0) {
        return -1e9;
    }
    let c = ctrl(x);
    let mut worst = f64::INFINITY;
    for k in [10.0, 20.0, 32.5, 45.0, 55.0] {
        for m in [0.3, 0.5, 0.75, 1.0, 1.2] {
            let mut a = FlexibleJoint::table1();
            a.k_nm_per_rad = k;
            a.mass_kg = m;
            let g = a.transfer_function().unwrap();
            let l = c.series(&g);
            let mg = match margins(&l) {
                Ok(m) => m,
                Err(_) => return -1e9,
            };
            if mg.closed_loop_stability != Stability::Stable {
                return -1e6;
            }
            let gm = mg.phase_crossovers.iter().map(|c| c.gain_margin_db.abs()).fold(f64::INFINITY, f64::min);
            let pm =
                mg.gain_crossovers.iter().map(|c| c.phase_margin_deg.abs()).fold(f64::INFINITY, f64::min);
            let wc = mg.gain_crossovers.iter().map(|c| c.freq_rad_s).fold(0.0, f64::max);
            worst = worst.min((gm - 20.0).min((pm - 40.0) / 2.0).min(5.0 * (wc - 2.0)).min(3.0));
        }
    }
    worst
}
fn main() {
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut best = vec![0.05, 0.2, 0.2, 30.0, 0.7];
    let mut bs = score(&best);
    for it in 0..6000 {
        let scale = if it < 5000 { 1.0 } else { 0.2 };
        let cand: Vec<f64> = if it < 3000 {
            vec![
                10f64.powf(-3.0 + 3.0 * rnd()),
                10f64.powf(-3.0 + 3.5 * rnd()),
                10f64.powf(-3.0 + 3.5 * rnd()),
                10f64.powf(0.5 + 2.0 * rnd()),
                0.2 + 1.5 * rnd(),
            ]
        } else {
            best.iter().map(|v| v * (1.0 + scale * (rnd() - 0.5))).collect()
        };
        let s = score(&cand);
        if s > bs {
            bs = s;
            best = cand;
            println!("{it} {bs:.3} {:?}", best);
        }
    }
}
