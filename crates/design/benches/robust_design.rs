//! The default robust design (`DesignFile::paper_robust()`: the paper's arm
//! over k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg with every robustness
//! requirement) per structure and seed: wall time, evaluations, whether it is
//! certified, and the worst case over the box of the quantities the floor is
//! stated in. A bench binary rather than criterion: one design takes seconds
//! and the table is what matters.
//!
//! cargo bench -p design --bench robust_design [-- --seeds N] [STRUCTURE ...]
//!
//! Structures without integral action (leadlag+notch) are run with
//! `zero_steady_state_error = false` (they cannot meet it), and say so.

use design::config::DesignFile;
use design::structure::{structure_from_name, Scale};
use std::time::Instant;

#[path = "common/per_seed.rs"]
mod per_seed;

fn main() {
    let (seeds, mut structures) = per_seed::parse(1);
    if structures.is_empty() {
        structures = ["pid2z", "pid2", "pid2+lead", "pid2z+notch", "leadlag+notch"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    }
    println!(
        "{:<14} {:>4} {:>9} {:>7} {:>7} {:>9} {:>8} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8}",
        "structure",
        "seed",
        "certified",
        "wall s",
        "evals",
        "worst Ts",
        "GM dB",
        "PM °",
        "ζ<20",
        "dist Ts",
        "NL Ts",
        "NL OS %",
        "rounds"
    );
    for st in &structures {
        for seed in 1..=seeds {
            let mut f = DesignFile::paper_robust();
            f.design.structure = st.clone();
            f.design.search.seed = seed;
            let unit = Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 };
            let no_integrator = structure_from_name(st, &unit).is_ok_and(|s| !s.has_integrator());
            if no_integrator {
                f.requirements.zero_steady_state_error = false;
            }
            let t = Instant::now();
            match design::run(&f) {
                Ok(r) => {
                    let w = |name: &str| per_seed::worst_in_box(&r, name);
                    let obj = r
                        .box_check
                        .as_ref()
                        .and_then(|b| b.worst_objective.as_ref())
                        .and_then(|w| w.value)
                        .map_or("—".to_string(), |v| format!("{v:.3}"));
                    let (nts, nos) = r.nonlinear.as_ref().map_or(("—".into(), "—".into()), |n| {
                        (
                            n.worst_settling_s().map_or("never".into(), |v| format!("{v:.3}")),
                            n.worst_overshoot_pct().map_or("—".into(), |v| format!("{v:.2}")),
                        )
                    });
                    println!(
                        "{:<14} {:>4} {:>9} {:>7.2} {:>7} {:>9} {:>8} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8}{}",
                        st,
                        seed,
                        r.certified,
                        t.elapsed().as_secs_f64(),
                        r.optimizer.evaluations,
                        obj,
                        w("gain_margin_db"),
                        w("phase_margin_deg"),
                        w("min_damping_ratio"),
                        w("max_disturbance_settling_s"),
                        nts,
                        nos,
                        r.rounds.len(),
                        if no_integrator { "  (zero_steady_state_error relaxed)" } else { "" }
                    );
                }
                Err(e) => println!("{st:<14} {seed:>4} error: {e}"),
            }
        }
    }
}
