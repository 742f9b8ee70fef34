//! The arm with its motor encoder (`designs/paper-dual.toml`, k ∈ [10, 55]
//! N·m/rad × M ∈ [0.3, 1.2] kg, GM ≥ 20 dB; `designs/paper-dual-workspace.toml`,
//! the same with every operating angle up to π/2, GM ≥ 10 dB): per design
//! file and seed, wall time, certified and proved, and the worst case over
//! the box — as the final certification's refined grid found it — of GM and
//! PM (continuous and sampled at 1 ms), the damping of the closed-loop poles
//! below 400 rad/s and (computed here on the same grid, the file bounds
//! only the first band) below 20 rad/s, the load-torque settling time, the
//! reference step's settling time and overshoot, Ms, and the nonlinear arm's
//! worst settling time and overshoot over its steps. A bench binary rather
//! than criterion: one design takes seconds and the table is what matters.
//!
//! cargo bench -p design --bench dual_sensor [-- --seeds N] [FILE ...]
//! (default both files, N = 0: the file's seed only; FILE `paper-dual` or
//! `paper-dual-workspace`)

use design::config::DesignFile;
use design::controller::Controller;
use std::time::Instant;

#[path = "common/per_seed.rs"]
mod per_seed;

/// The smallest damping ratio of the closed-loop poles below `band_rad_s`
/// over the box's `n`-point grid.
fn worst_damping(f: &DesignFile, k: &Controller, band_rad_s: f64, n: usize) -> Option<f64> {
    let bx = f.models.uncertainty_box(&f.plant).ok()??;
    let mut worst: Option<f64> = None;
    for pt in bx.grid(n) {
        let m = bx.model_at(&pt).ok()?;
        let l = k.loop_gain(&m.member).ok()?;
        let poles = plant::closed_loop_poles(&l).ok()?;
        if let Some(z) = design::evaluate::band_damping_ratio(&poles, band_rad_s) {
            worst = Some(worst.map_or(z, |w: f64| w.min(z)));
        }
    }
    worst
}

fn main() {
    let (extra_seeds, mut files) = per_seed::parse(0);
    if files.is_empty() {
        files = vec!["paper-dual".into(), "paper-dual-workspace".into()];
    }
    println!(
        "{:<21} {:>4} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>5} {:>6} {:>6}",
        "file",
        "seed",
        "cert",
        "proved",
        "wall s",
        "GM dB",
        "GMs dB",
        "PM °",
        "PMs °",
        "ζ<400",
        "ζ<20",
        "dist s",
        "ref s",
        "OS %",
        "Ms",
        "NL s/%"
    );
    for name in &files {
        let path = format!("{}/../../designs/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let base: DesignFile = toml::from_str(&text).expect("a valid design file");
        let seeds: Vec<u64> = std::iter::once(base.design.search.seed)
            .chain((1..=extra_seeds).filter(|&s| s != base.design.search.seed))
            .collect();
        for seed in seeds {
            let mut f = base.clone();
            f.design.search.seed = seed;
            let t = Instant::now();
            let r = match design::run(&f) {
                Ok(r) => r,
                Err(e) => {
                    println!("{name:<21} {seed:>4} error: {e}");
                    continue;
                }
            };
            let wall = t.elapsed().as_secs_f64();
            let w = |req: &str| per_seed::worst_in_box(&r, req);
            let k = r.controller.controller().expect("the result's controller");
            let z20 = worst_damping(&f, &k, 20.0, f.design.box_search.final_grid_points)
                .map_or("—".into(), |z| format!("{z:.3}"));
            let nl = r.nonlinear.as_ref().map_or("—".into(), |n| {
                let ts = n.worst_settling_s().map_or("—".into(), |t| format!("{t:.2}"));
                let os = n.worst_overshoot_pct().map_or("—".into(), |o| format!("{o:.1}"));
                format!("{ts}/{os}")
            });
            println!(
                "{:<21} {:>4} {:>5} {:>6} {:>6.2} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>5} {:>6} {:>6}",
                name,
                seed,
                r.certified,
                r.box_proof.as_ref().is_some_and(|p| p.certified),
                wall,
                w("gain_margin_db"),
                w("sampled_gain_margin_db"),
                w("phase_margin_deg"),
                w("sampled_phase_margin_deg"),
                w("min_damping_ratio"),
                z20,
                w("max_disturbance_settling_s"),
                w("max_settling_time_s"),
                w("max_overshoot_pct"),
                w("max_ms"),
                nl
            );
        }
    }
}
