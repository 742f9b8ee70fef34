//! Seed robustness of the default search: different seeds must land in the
//! same basin. Criterion independent of any recorded output: the spread of the
//! certified objective across seeds (and, for the cheap problem, its distance
//! to a bound known by hand).

use design::config::DesignFile;
use design::model_set::{ModelSetSpec, PlantSpec, TfSpec};
use design::optimize::SearchSettings;

/// G = 1/(s + 1), C = Kp + Ki/s with |C(j∞)| = Kp ≤ 2: the cancelling PI
/// (Ki = Kp = 2) settles in ln(50)/2 s, the optimum (see pipeline.rs).
fn first_order_pi(seed: u64, search: SearchSettings) -> f64 {
    let mut f = DesignFile::paper_six_k();
    f.plant = PlantSpec::TransferFunction(TfSpec { num: vec![1.0], den: vec![1.0, 1.0] });
    f.models = ModelSetSpec::default();
    f.design.structure = "pi".into();
    f.design.convex_warm_start = false;
    f.design.search = SearchSettings { seed, ..search };
    f.requirements.max_noise_gain = Some(2.0);
    f.requirements.noise_band_from_rad_s = Some(100.0);
    let r = design::run(&f).unwrap();
    assert!(r.certified, "seed {seed}: {:?}", r.binding_requirement);
    r.worst_objective.unwrap()
}

fn spread(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(0.0, f64::max);
    (lo, hi)
}

#[test]
fn cheap_problem_every_seed_reaches_the_known_optimum() {
    // A deliberately small budget (split over the default number of swarms):
    // restarts and hops must still bring every seed to the bound.
    let search =
        SearchSettings { particles: 16, iterations: 15, local_iterations: 100, ..SearchSettings::default() };
    let bound = 50f64.ln() / 2.0;
    let ts: Vec<f64> = (1..=4).map(|s| first_order_pi(s, search.clone())).collect();
    let (lo, hi) = spread(&ts);
    assert!(hi <= bound * 1.01, "per-seed settling {ts:?}, bound {bound}");
    assert!((hi - lo) / lo < 0.01, "spread across seeds {ts:?}");
    // Same seed, same result, with the parallel swarms and local stage.
    assert_eq!(first_order_pi(3, search.clone()), ts[2]);
}

/// The paper's arm at k = 31 with the default search: every seed certified and
/// within a factor 2.5 of the best seed (before the multi-start search the
/// spread was 0.59–1.74 s, a factor 3).
#[test]
#[ignore = "slow: eight full designs (≈ 1 s each on an idle machine)"]
fn paper_k31_default_search_spread_across_seeds_is_small() {
    let mut f = DesignFile::paper_six_k();
    f.models = ModelSetSpec::default();
    let ts: Vec<f64> = (1..=8)
        .map(|seed| {
            f.design.search = SearchSettings { seed, ..SearchSettings::default() };
            let r = design::run(&f).unwrap();
            assert!(r.certified, "seed {seed}");
            r.worst_objective.unwrap()
        })
        .collect();
    let (lo, hi) = spread(&ts);
    assert!(hi <= 2.5 * lo, "per-seed settling {ts:?}");
}
