//! The ACC robust control benchmark (`designs/acc-benchmark.toml`: two unit
//! masses, spring k ∈ [0.5, 2], impulse on mass 2, |x2| < 0.1, peak |u| ≤ 1,
//! GM ≥ 6 dB and PM ≥ 30° proved) per structure and seed: wall time,
//! whether it is certified and proved, and the worst case over the interval
//! of the settling time, the peak |u|, GM and PM. The file's own seed is the
//! first row of each structure; the other seeds show how much the result
//! depends on where the search starts. A bench binary rather than criterion:
//! one design takes seconds and the table is what matters.
//!
//! The file's search settings are used, its restarts included. A
//! third-order controller (`tf3/…`) is held to 25 s instead of the file's
//! 20 s (the benchmark's target for that order).
//!
//! cargo bench -p design --bench acc_benchmark [-- --seeds N] [STRUCTURE ...]
//! (default structures tf4/4 and tf3/3, N = 0: the file's seed only)

use design::config::DesignFile;
use std::time::Instant;

#[path = "common/per_seed.rs"]
mod per_seed;

fn main() {
    let (extra_seeds, mut structures) = per_seed::parse(0);
    if structures.is_empty() {
        structures = vec!["tf4/4".into(), "tf3/3".into()];
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../designs/acc-benchmark.toml");
    let text = std::fs::read_to_string(path).expect("designs/acc-benchmark.toml");
    let base: DesignFile = toml::from_str(&text).expect("a valid design file");
    println!(
        "{:<8} {:>5} {:>9} {:>7} {:>7} {:>11} {:>9} {:>8} {:>7}",
        "struct", "seed", "certified", "proved", "wall s", "worst Ts s", "peak |u|", "GM dB", "PM °"
    );
    for st in &structures {
        let seeds: Vec<u64> = std::iter::once(base.design.search.seed)
            .chain((1..=extra_seeds).filter(|&s| s != base.design.search.seed))
            .collect();
        for seed in seeds {
            let mut f = base.clone();
            f.design.structure = st.clone();
            f.design.search.seed = seed;
            if st.starts_with("tf3/") {
                f.requirements.max_disturbance_settling_s = Some(25.0);
            }
            let t = Instant::now();
            match design::run(&f) {
                Ok(r) => {
                    let w = |name: &str| per_seed::worst_in_box(&r, name);
                    let proved = r.box_proof.as_ref().is_some_and(|p| p.certified);
                    println!(
                        "{:<8} {:>5} {:>9} {:>7} {:>7.2} {:>11} {:>9} {:>8} {:>7}",
                        st,
                        seed,
                        r.certified,
                        proved,
                        t.elapsed().as_secs_f64(),
                        w("max_disturbance_settling_s"),
                        w("max_disturbance_control"),
                        w("gain_margin_db"),
                        w("phase_margin_deg"),
                    );
                }
                Err(e) => println!("{st:<8} {seed:>5} error: {e}"),
            }
        }
    }
}
