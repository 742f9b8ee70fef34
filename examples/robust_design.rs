//! The default robust design with the library API: the paper's arm over the
//! continuous box k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg, PID with a
//! second-order filter, the robustness requirements (GM ≥ 20 dB, PM ≥ 40°,
//! damping, disturbance settling, Ms, disk margin, noise, the sampled loop,
//! the nonlinear arm) checked exactly on every scenario and over the box.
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
    if let Some(b) = &result.box_check {
        println!("over the box ({}):", b.method);
        for w in &b.worst {
            let verdict = if w.pass { "PASS" } else { "FAIL" };
            println!("  {:<28} worst {:>10} at {:<16} {verdict}", w.requirement, show(w.value), w.at);
        }
    }
    println!("certified: {} in {:.2} s", result.certified, result.optimizer.wall_time_s);
    Ok(())
}
