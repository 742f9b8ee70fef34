//! `flexloop reproduce`: the paper's Table 2 beside flexloop's evaluation.

use crate::args::ReproduceArgs;
use crate::layout::{Align, Kind, Table};
use crate::render::num;
use crate::CliError;

pub fn run(a: &ReproduceArgs) -> Result<(), CliError> {
    let rows = plant::paper::table2()?;
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&rows).map_err(|e| CliError::input(e.to_string()))?);
        return Ok(());
    }
    crate::textln!(
        "Reproduction of Table 2 (open-loop step and Bode evaluation of eq. 6, Table 1 parameters)"
    );
    crate::outln!();
    let mut t = Table::new("")
        .col("k", Kind::Key, Align::Right)
        .sep(" | ")
        .col("paper Ts", Kind::Num, Align::Right)
        .col("paper OS", Kind::Num, Align::Right)
        .col("GM dB", Kind::Num, Align::Right)
        .col("PM °", Kind::Num, Align::Right)
        .sep(" | ")
        .col("Ts", Kind::Num, Align::Right)
        .col("OS %", Kind::Num, Align::Right)
        .col("GM lim dB", Kind::Num, Align::Right)
        .col("band rad/s", Kind::Num, Align::Right)
        .col("band max", Kind::Num, Align::Right)
        .col("GM dB", Kind::Num, Align::Right)
        .col("PM °", Kind::Num, Align::Right);
    for r in &rows {
        t.row([
            num(Some(r.k_nm_per_rad)),
            r.paper.settling_time.unwrap_or("—").to_string(),
            r.paper.overshoot.unwrap_or("—").to_string(),
            r.paper.gain_margin_db.map(|v| v.to_string()).unwrap_or("—".into()),
            r.paper.phase_margin_deg.map(|v| format!("{v:e}")).unwrap_or("—".into()),
            r.settling_time_s.map(|v| format!("{v:.3}")).unwrap_or("∞".into()),
            r.overshoot_pct.map(|v| format!("{v:.1}")).unwrap_or("—".into()),
            format!("{:.2}", r.gm_equal_damping_limit_db),
            format!("{:.2}–{:.2}", r.real_negative_band_rad_s[0], r.real_negative_band_rad_s[1]),
            format!("{:.2}", r.band_max_gain_margin_db),
            num(r.headline_gain_margin_db),
            num(r.phase_margin_deg),
        ]);
    }
    t.print();
    crate::outln!();
    crate::textln!("Ts, OS: open-loop 2 % settling time and overshoot; GM lim: −20·log10|G(j√(ω1ω2))|; band: where G(jω) is real and negative;");
    crate::textln!("band max: largest gain margin inside the band; GM, PM: headline margins (MATLAB rule) of the undamped model.");
    for r in &rows {
        crate::outln!();
        crate::textln!("k = {} N·m/rad ({}):", num(Some(r.k_nm_per_rad)), r.paper.source);
        for e in &r.explanation {
            crate::textln!("  - {e}");
        }
    }
    Ok(())
}
