//! The paper's evaluation of the Table 1 arm with the library API:
//! eq. 6, its poles, the open-loop step, and every margin.
//!
//! cargo run --release --example paper_evaluation

use plant::analyze_loop;
use plant::FlexibleJoint;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arm = FlexibleJoint::default(); // Table 1, k = 31 N·m/rad
    let g = arm.transfer_function()?; // eq. 6
    let a = analyze_loop(&g)?;

    println!("G(s) = {g}");
    let poles: Vec<String> = a
        .open_loop
        .poles
        .iter()
        .map(|p| format!("{:.4} {} j{:.4}", p.re, if p.im < 0.0 { "−" } else { "+" }, p.im.abs()))
        .collect();
    println!("poles (rad/s): {}", poles.join(", "));
    match a.open_loop.step.settling_time_s {
        Some(t) => println!("open-loop settling time: {t:.4} s"),
        None => println!(
            "open-loop settling time: ∞ ({})",
            a.open_loop.step.not_settling_reason.as_deref().unwrap_or("never settles")
        ),
    }
    for gc in &a.margins.gain_crossovers {
        println!("gain crossover {:.4} rad/s: PM = {:.4}°", gc.freq_rad_s, gc.phase_margin_deg);
    }
    for b in &a.margins.band_gain_margins {
        println!(
            "real-negative band {:.4}–{:.4} rad/s, GM up to {:.2} dB",
            b.from_rad_s, b.to_rad_s, b.max_gain_margin_db
        );
    }
    println!("unity-feedback closed loop: {}", a.closed_loop.stability);
    Ok(())
}
