//! The default robust design with the library API: the paper's arm over
//! k ∈ {10, 20, 25, 31, 33, 55} N·m/rad, PID with a second-order filter,
//! GM ≥ 20 dB and PM ≥ 40° on every model, certified by the exact check.
//!
//! cargo run --release --example robust_design

/// A value with 4 decimals, "none" when absent.
fn show(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "none".into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let problem = design::DesignFile::paper_robust();
    let result = design::run(&problem)?;
    println!("C(s) = {}", result.formula);
    for p in &result.parameters {
        println!("  {} = {} {}", p.name, p.value, p.unit);
    }
    for m in &result.models {
        println!(
            "{}: GM {} dB, PM {}°, settling {} s, {}",
            m.label,
            show(m.evaluation.gain_margin_db),
            show(m.evaluation.phase_margin_deg),
            show(m.evaluation.settling_time_s),
            m.evaluation.stability
        );
    }
    println!("certified: {} in {:.2} s", result.certified, result.optimizer.wall_time_s);
    Ok(())
}
