//! Cross-check of flexloop against the independent reference values in
//! `tests/reference/fixtures.json` (Python: python-control, numpy, scipy,
//! mpmath; see `tests/reference/README.md`).
//!
//! Every test iterates over **all** loops of the fixture file and collects every
//! disagreement into one message, `loop: quantity: flexloop X vs reference Y`,
//! so one failing run shows every mismatch at once.
//!
//! # Tolerances
//! A scalar agrees when `|flexloop − reference| ≤ max(RTOL·|reference|, floor)`
//! with `RTOL = 1e-6`. The absolute floor only matters for values at or near 0:
//! * phase margins: 1e-6° (PM is exactly 0 at the undamped plant's G = −1 crossings);
//! * delay margins: the delay of 1e-6° at that crossover, `1e-6·π/180/ω` s;
//! * gain margins: 1e-6 dB; frequencies: 1e-9 rad/s (a phase crossover at ω = 0);
//! * step times: 1e-9 s (t₁₀ = 0 for a biproper T); overshoot/undershoot: 1e-6 %;
//! * roots: `|z − r| ≤ 1e-6·|r| + 1e-9·R` with R the largest root magnitude of
//!   the set (roots at the origin; the ~1e-15 real parts numpy gives to
//!   jω-axis poles). A cluster of m ≥ 2 reference roots (a repeated root such as
//!   (s + 1)³ or (s + 100)²) is only determined to about `ε^(1/m)` by *any*
//!   floating-point root finder, numpy included; for those, the cluster's
//!   centroid (well conditioned) is compared to 1e-6 and each root to
//!   `10·ε^(1/m)` relative.
//!
//! Where python-control is wrong (spurious phase crossovers at jω-axis poles of
//! L, H∞ norms off by up to 100 %, PM −180° at a G = +1 crossing), the fixture's
//! refined value is the reference and is what is asserted here; see the
//! comments at each test.

use plant::StepInfo;
use plant::{analyze_loop, LoopAnalysis};
use plant::{closed_loop, Stability};
use plant::{margins, Margins};
use plant::{Complex64, TransferFunction};
use serde_json::Value;

const FIXTURES: &str = include_str!("reference/fixtures.json");
const RTOL: f64 = 1e-6;
const PM_FLOOR_DEG: f64 = 1e-6;
const GM_FLOOR_DB: f64 = 1e-6;
const FREQ_FLOOR: f64 = 1e-9;
const TIME_FLOOR: f64 = 1e-9;
const PCT_FLOOR: f64 = 1e-6;

struct Fixture {
    name: String,
    v: Value,
    l: TransferFunction,
}

fn fixtures() -> Vec<Fixture> {
    let root: Value = serde_json::from_str(FIXTURES).expect("fixtures.json parses");
    let loops = root["loops"].as_array().expect("loops array");
    assert_eq!(loops.len(), 32, "fixture file should hold 32 loops");
    loops
        .iter()
        .map(|v| {
            let name = v["name"].as_str().unwrap().to_string();
            let num = f64s(&v["num"]);
            let den = f64s(&v["den"]);
            let l = TransferFunction::new(&num, &den).unwrap_or_else(|e| panic!("{name}: {e}"));
            Fixture { name, v: v.clone(), l }
        })
        .collect()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn cplx(v: &Value) -> Vec<Complex64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

fn opt(v: &Value) -> Option<f64> {
    v.as_f64()
}

/// Known flexloop bugs, as (loop, quantity prefix). A disagreement matching
/// one of these is printed but does not fail the family test; the
/// `#[ignore = "BUG: …"]` strict variant of that family asserts it. Remove an
/// entry (and the `ignore`) when the bug is fixed.
///
/// (Empty: the spurious phase crossovers far above every pole and zero that
/// were listed here — 2.89e10 rad/s for resonant_collocated, 8.15e10 rad/s for
/// cascaded_modes10, where Im L never changes sign — are now rejected by the
/// sign-change test in `plant::margins`.)
const KNOWN_BUGS: &[(&str, &str)] = &[];

/// Collects disagreements; panics with all of them at the end.
#[derive(Default)]
struct Report {
    lines: Vec<String>,
    known: Vec<String>,
    checked: usize,
    strict: bool,
}

impl Report {
    /// A report that fails on known bugs too (for the `#[ignore]`d strict tests).
    fn strict() -> Self {
        Report { strict: true, ..Report::default() }
    }

    fn fail(&mut self, name: &str, what: &str, msg: String) {
        let line = format!("{name}: {what}: {msg}");
        if !self.strict && KNOWN_BUGS.iter().any(|(n, q)| *n == name && what.starts_with(q)) {
            self.known.push(line);
        } else {
            self.lines.push(line);
        }
    }

    /// `|a − r| ≤ max(RTOL·|r|, floor)`.
    fn close(&mut self, name: &str, what: &str, a: f64, r: f64, floor: f64) {
        self.checked += 1;
        let ok = if a.is_infinite() || r.is_infinite() {
            a == r
        } else {
            (a - r).abs() <= (RTOL * r.abs()).max(floor)
        };
        if !ok {
            let rel = if r != 0.0 { (a - r).abs() / r.abs() } else { f64::NAN };
            self.fail(name, what, format!("flexloop {a:.15e} vs reference {r:.15e} (rel {rel:.2e})"));
        }
    }

    /// Option-aware comparison; `None` on both sides agrees.
    fn close_opt(&mut self, name: &str, what: &str, a: Option<f64>, r: Option<f64>, floor: f64) {
        match (a, r) {
            (Some(a), Some(r)) => self.close(name, what, a, r, floor),
            (None, None) => self.checked += 1,
            (a, r) => {
                self.checked += 1;
                self.fail(name, what, format!("flexloop {a:?} vs reference {r:?}"))
            }
        }
    }

    fn finish(self, family: &str) {
        assert!(self.checked > 0, "{family}: nothing was checked");
        for k in &self.known {
            eprintln!("{family}: KNOWN BUG (see KNOWN_BUGS): {k}");
        }
        if !self.lines.is_empty() {
            panic!(
                "{family}: {} disagreement(s) with tests/reference/fixtures.json ({} checks):\n  {}",
                self.lines.len(),
                self.checked,
                self.lines.join("\n  ")
            );
        }
        eprintln!("{family}: {} checks agree", self.checked);
    }
}

/// Compare root multisets (see module docs for the tolerance).
fn compare_roots(rep: &mut Report, name: &str, what: &str, got: &[Complex64], want: &[Complex64]) {
    rep.checked += 1;
    if got.len() != want.len() {
        rep.fail(
            name,
            what,
            format!("flexloop has {} roots {got:?}, reference {} {want:?}", got.len(), want.len()),
        );
        return;
    }
    let big = want.iter().map(|z| z.norm()).fold(0.0_f64, f64::max).max(1e-300);
    let tol = |r: Complex64, m: usize| -> f64 {
        let rel = if m <= 1 { RTOL } else { (10.0 * f64::EPSILON.powf(1.0 / m as f64)).max(RTOL) };
        rel * r.norm() + 1e-9 * big
    };
    // Clusters of reference roots (repeated roots), by single linkage at 1e-3 relative.
    let n = want.len();
    let mut cluster: Vec<usize> = (0..n).collect();
    for i in 0..n {
        for j in 0..i {
            if (want[i] - want[j]).norm() <= 1e-3 * want[i].norm().max(want[j].norm()) + 1e-9 * big {
                let (ci, cj) = (cluster[i], cluster[j]);
                for c in cluster.iter_mut() {
                    if *c == ci {
                        *c = cj;
                    }
                }
            }
        }
    }
    let mult = |i: usize| cluster.iter().filter(|&&c| c == cluster[i]).count();
    // Greedy nearest matching, tightest roots first.
    let mut used = vec![false; n];
    let mut matched = vec![Complex64::new(f64::NAN, f64::NAN); n];
    for i in 0..n {
        let (j, _) = got
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, z)| (j, (z - want[i]).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        used[j] = true;
        matched[i] = got[j];
        let d = (got[j] - want[i]).norm();
        let m = mult(i);
        if d > tol(want[i], m) {
            rep.fail(
                name,
                what,
                format!(
                    "root {:?} (multiplicity {m}) matched to flexloop {:?}, distance {d:.3e} > tol {:.3e}",
                    want[i],
                    got[j],
                    tol(want[i], m)
                ),
            );
        }
    }
    // Centroids of clusters.
    let mut seen = vec![];
    for i in 0..n {
        if mult(i) < 2 || seen.contains(&cluster[i]) {
            continue;
        }
        seen.push(cluster[i]);
        let idx: Vec<usize> = (0..n).filter(|&k| cluster[k] == cluster[i]).collect();
        let cw: Complex64 = idx.iter().map(|&k| want[k]).sum::<Complex64>() / idx.len() as f64;
        let cg: Complex64 = idx.iter().map(|&k| matched[k]).sum::<Complex64>() / idx.len() as f64;
        if (cw - cg).norm() > RTOL * cw.norm() + 1e-9 * big {
            rep.fail(name, what, format!("centroid of repeated root {cw:?} x{}: flexloop {cg:?}", idx.len()));
        }
    }
}

fn expected_stability(v: &Value) -> Stability {
    match (v["closed_loop_stable"].as_bool().unwrap(), v["closed_loop_marginal"].as_bool().unwrap()) {
        (true, false) => Stability::Stable,
        (false, true) => Stability::Marginal,
        (false, false) => Stability::Unstable,
        _ => panic!("inconsistent stability flags"),
    }
}

fn m_of(f: &Fixture) -> Margins {
    margins(&f.l).unwrap_or_else(|e| panic!("{}: margins: {e}", f.name))
}

#[test]
fn open_loop_poles_and_zeros() {
    let mut rep = Report::default();
    for f in fixtures() {
        let poles = f.l.poles().unwrap();
        let zeros = f.l.zeros().unwrap();
        compare_roots(&mut rep, &f.name, "open-loop poles", &poles, &cplx(&f.v["poles"]));
        compare_roots(&mut rep, &f.name, "open-loop zeros", &zeros, &cplx(&f.v["zeros"]));
        // The same through analyze_loop (what the CLI prints).
        let an = analyze_loop(&f.l).unwrap();
        compare_roots(
            &mut rep,
            &f.name,
            "analyze_loop open_loop.poles",
            &an.open_loop.poles,
            &cplx(&f.v["poles"]),
        );
        compare_roots(
            &mut rep,
            &f.name,
            "analyze_loop open_loop.zeros",
            &an.open_loop.zeros,
            &cplx(&f.v["zeros"]),
        );
    }
    rep.finish("open-loop poles/zeros");
}

#[test]
fn closed_loop_poles_and_stability() {
    let mut rep = Report::default();
    for f in fixtures() {
        let cl = closed_loop(&f.l).unwrap();
        compare_roots(&mut rep, &f.name, "closed-loop poles", &cl.poles, &cplx(&f.v["closed_loop_poles"]));
        let want = expected_stability(&f.v);
        rep.checked += 1;
        if cl.stability != want {
            rep.fail(
                &f.name,
                "closed-loop stability",
                format!("flexloop {} vs reference {want}", cl.stability),
            );
        }
        let m = m_of(&f);
        rep.checked += 1;
        if m.closed_loop_stability != want {
            rep.fail(
                &f.name,
                "margins().closed_loop_stability",
                format!("flexloop {} vs reference {want}", m.closed_loop_stability),
            );
        }
        let rhp = f.v["open_loop_rhp_poles"].as_u64().unwrap() as usize;
        rep.checked += 1;
        if cl.open_loop_rhp_poles != rhp {
            rep.fail(
                &f.name,
                "open-loop RHP poles",
                format!("flexloop {} vs reference {rhp}", cl.open_loop_rhp_poles),
            );
        }
        // Marginal flag: a real-negative band or closed-loop poles on the axis.
        let want_marginal =
            want == Stability::Marginal || !f.v["real_negative_bands"].as_array().unwrap().is_empty();
        rep.checked += 1;
        if m.marginal != want_marginal {
            rep.fail(
                &f.name,
                "margins().marginal",
                format!("flexloop {} vs expected {want_marginal}", m.marginal),
            );
        }
    }
    rep.finish("closed-loop poles/stability");
}

/// Every gain crossover: count, frequency, PM, delay margin. For the undamped
/// plant the crossing just above ω2 has G(jω) = +1, whose PM is +180° with the
/// (−180°, 180°] wrap (python-control reports −180°; the fixture holds the
/// refined +180°, which is what is asserted).
#[test]
fn gain_crossovers() {
    let mut rep = Report::default();
    for f in fixtures() {
        let m = m_of(&f);
        let want = f.v["gain_crossovers"].as_array().unwrap();
        rep.checked += 1;
        if m.gain_crossovers.len() != want.len() {
            rep.fail(
                &f.name,
                "gain crossover count",
                format!(
                    "flexloop {} at {:?} vs reference {} at {:?}",
                    m.gain_crossovers.len(),
                    m.gain_crossovers.iter().map(|g| g.freq_rad_s).collect::<Vec<_>>(),
                    want.len(),
                    want.iter().map(|g| g["freq_rad_s"].as_f64().unwrap()).collect::<Vec<_>>()
                ),
            );
            continue;
        }
        for (i, (g, w)) in m.gain_crossovers.iter().zip(want).enumerate() {
            let wf = w["freq_rad_s"].as_f64().unwrap();
            rep.close(&f.name, &format!("gain crossover #{i} freq"), g.freq_rad_s, wf, FREQ_FLOOR);
            rep.close(
                &f.name,
                &format!("gain crossover #{i} (ω={wf:.6}) PM deg"),
                g.phase_margin_deg,
                w["phase_margin_deg"].as_f64().unwrap(),
                PM_FLOOR_DEG,
            );
            rep.close(
                &f.name,
                &format!("gain crossover #{i} (ω={wf:.6}) delay margin s"),
                g.delay_margin_s,
                w["delay_margin_s"].as_f64().unwrap(),
                PM_FLOOR_DEG.to_radians() / wf,
            );
        }
    }
    rep.finish("gain crossovers");
}

/// Every phase crossover: count, frequency, GM. The fixture's list is the
/// refined one: python-control reports spurious phase crossovers with gain
/// margins ~1e-14 at the jω-axis poles of L (jw_pole_loop at 2 rad/s,
/// flex_k31_pd_f2 at 93.736, flex_k55_pid_f2 at 4.834 and 124.85) and none at
/// all for the undamped plant's band; flexloop must match the refined list,
/// i.e. must not report those frequencies either.
#[test]
fn phase_crossovers() {
    check_phase_crossovers(Report::default());
}

#[test]
fn phase_crossovers_strict() {
    check_phase_crossovers(Report::strict());
}

fn check_phase_crossovers(mut rep: Report) {
    for f in fixtures() {
        let m = m_of(&f);
        let want = f.v["phase_crossovers"].as_array().unwrap();
        rep.checked += 1;
        if m.phase_crossovers.len() != want.len() {
            rep.fail(
                &f.name,
                "phase crossover count",
                format!(
                    "flexloop {} at {:?} vs reference {} at {:?}",
                    m.phase_crossovers.len(),
                    m.phase_crossovers.iter().map(|p| (p.freq_rad_s, p.gain_margin_db)).collect::<Vec<_>>(),
                    want.len(),
                    want.iter()
                        .map(|p| (p["freq_rad_s"].as_f64().unwrap(), p["gain_margin_db"].as_f64().unwrap()))
                        .collect::<Vec<_>>()
                ),
            );
            continue;
        }
        for (i, (p, w)) in m.phase_crossovers.iter().zip(want).enumerate() {
            let wf = w["freq_rad_s"].as_f64().unwrap();
            rep.close(&f.name, &format!("phase crossover #{i} freq"), p.freq_rad_s, wf, FREQ_FLOOR);
            rep.close(
                &f.name,
                &format!("phase crossover #{i} (ω={wf:.6}) GM dB"),
                p.gain_margin_db,
                w["gain_margin_db"].as_f64().unwrap(),
                GM_FLOOR_DB,
            );
            rep.close(
                &f.name,
                &format!("phase crossover #{i} GM factor vs 10^(dB/20)"),
                p.gain_margin,
                10f64.powf(w["gain_margin_db"].as_f64().unwrap() / 20.0),
                0.0,
            );
        }
        // No phase crossover may sit at a jω-axis pole of L.
        for wp in f64s(&f.v["open_loop_jw_axis_pole_freqs_rad_s"]) {
            for p in &m.phase_crossovers {
                rep.checked += 1;
                if (p.freq_rad_s - wp).abs() <= 1e-6 * wp.max(1e-9) {
                    rep.fail(&f.name, "spurious phase crossover", format!("at jω-axis pole ω = {wp}"));
                }
            }
        }
    }
    rep.finish("phase crossovers");
}

#[test]
fn real_negative_bands() {
    let mut rep = Report::default();
    for f in fixtures() {
        let m = m_of(&f);
        let want: Vec<Vec<f64>> = f.v["real_negative_bands"].as_array().unwrap().iter().map(f64s).collect();
        rep.checked += 1;
        if m.band_gain_margins.len() != want.len() {
            rep.fail(
                &f.name,
                "band count",
                format!("flexloop {:?} vs reference {want:?}", m.real_negative_bands()),
            );
            continue;
        }
        for (i, (b, w)) in m.real_negative_bands().iter().zip(&want).enumerate() {
            rep.close(&f.name, &format!("band #{i} from"), b[0], w[0], FREQ_FLOOR);
            rep.close(&f.name, &format!("band #{i} to"), b[1], w[1], FREQ_FLOOR);
            if let Some(bg) = m.band_gain_margins.get(i) {
                // The band's GM range: −∞ at the band edges (poles of L), up to
                // band_max_gm_db at √((ω1² + ω2²)/2).
                rep.close(
                    &f.name,
                    "band GM max dB",
                    bg.max_gain_margin_db,
                    f.v["band_max_gm_db"].as_f64().unwrap(),
                    GM_FLOOR_DB,
                );
                rep.close_opt(
                    &f.name,
                    "band GM max freq",
                    bg.max_gain_margin_freq_rad_s,
                    opt(&f.v["band_max_gm_freq_rad_s"]),
                    FREQ_FLOOR,
                );
                rep.checked += 1;
                if bg.min_gain_margin_db != f64::NEG_INFINITY {
                    rep.fail(
                        &f.name,
                        "band GM min dB",
                        format!("flexloop {} vs reference −∞ (null)", bg.min_gain_margin_db),
                    );
                }
            }
        }
    }
    rep.finish("real-negative bands");
}

/// Headline GM (closest to 0 dB; null without phase crossover — also for the
/// undamped plant, whose band replaces the crossovers) and PM (smallest |PM|).
#[test]
fn headline_margins() {
    check_headline_margins(Report::default());
}

#[test]
fn headline_margins_strict() {
    check_headline_margins(Report::strict());
}

fn check_headline_margins(mut rep: Report) {
    for f in fixtures() {
        let m = m_of(&f);
        let bands = !f.v["real_negative_bands"].as_array().unwrap().is_empty();
        if bands {
            // Convention difference: the fixture's headline GM is null for the
            // undamped plant ("the band replaces them"); flexloop's doc says the
            // headline is taken "over phase crossovers and bands", i.e. 0 dB.
            // Both are recorded; the test accepts null or the band's −∞…max
            // closest-to-0 value (0 dB) and reports anything else.
            rep.checked += 1;
            match m.gain_margin_db {
                None => {}
                Some(g) if g.abs() <= GM_FLOOR_DB => {
                    eprintln!(
                        "{}: convention: flexloop headline GM {g} dB (band contains 0 dB), fixture null",
                        f.name
                    )
                }
                Some(g) => {
                    rep.fail(&f.name, "headline GM dB", format!("flexloop {g} vs reference null (band)"))
                }
            }
        } else {
            rep.close_opt(
                &f.name,
                "headline GM dB",
                m.gain_margin_db,
                opt(&f.v["gain_margin_db"]),
                GM_FLOOR_DB,
            );
        }
        rep.close_opt(
            &f.name,
            "headline PM deg",
            m.phase_margin_deg,
            opt(&f.v["phase_margin_deg"]),
            PM_FLOOR_DEG,
        );
    }
    rep.finish("headline GM/PM");
}

/// Ms, Mt and the balanced disk margin, where the fixture has them (closed
/// loop asymptotically stable). The fixture's values are located exactly
/// (stationary points of |F(jω)|²); python-control's `norm` is off by up to
/// 100 % on butterworth10_1000 and cascaded_modes10 and its grid-based disk
/// margins by up to 0.5 %: the refined values are asserted.
#[test]
fn sensitivity_peaks_and_disk_margin() {
    let mut rep = Report::default();
    for f in fixtures() {
        let m = m_of(&f);
        let v = &f.v;
        let st = expected_stability(v);
        if st != Stability::Stable {
            // Fixture: null. flexloop contract: None when unstable, ∞ when marginal.
            rep.checked += 1;
            match st {
                Stability::Unstable => {
                    if m.ms.is_some() || m.mt.is_some() || m.disk_margin.is_some() {
                        rep.fail(
                            &f.name,
                            "Ms/Mt/disk (unstable)",
                            format!("expected None, got {:?} {:?} {:?}", m.ms, m.mt, m.disk_margin),
                        );
                    }
                }
                _ => {
                    if m.ms != Some(f64::INFINITY) || m.mt != Some(f64::INFINITY) {
                        rep.fail(
                            &f.name,
                            "Ms/Mt (marginal)",
                            format!("expected ∞, got {:?} {:?}", m.ms, m.mt),
                        );
                    }
                    if let Some(d) = m.disk_margin {
                        if d.alpha != 0.0 {
                            rep.fail(&f.name, "disk α (marginal)", format!("expected 0, got {}", d.alpha));
                        }
                    }
                }
            }
            continue;
        }
        let peak_freq = |at_inf: &Value, w: &Value| -> Option<f64> {
            if at_inf.as_bool() == Some(true) {
                Some(f64::INFINITY)
            } else {
                opt(w)
            }
        };
        rep.close_opt(&f.name, "Ms", m.ms, opt(&v["ms"]), 0.0);
        rep.close_opt(
            &f.name,
            "Ms freq",
            m.ms_freq_rad_s,
            peak_freq(&v["ms_at_infinity"], &v["ms_freq_rad_s"]),
            FREQ_FLOOR,
        );
        rep.close_opt(&f.name, "Mt", m.mt, opt(&v["mt"]), 0.0);
        rep.close_opt(
            &f.name,
            "Mt freq",
            m.mt_freq_rad_s,
            peak_freq(&v["mt_at_infinity"], &v["mt_freq_rad_s"]),
            FREQ_FLOOR,
        );
        let Some(d) = m.disk_margin else {
            rep.fail(&f.name, "disk margin", "flexloop None for a stable loop".into());
            continue;
        };
        rep.close(&f.name, "disk α", d.alpha, v["disk_alpha"].as_f64().unwrap(), 0.0);
        if v["disk_gm_infinite"].as_bool() == Some(true) {
            rep.checked += 1;
            if d.gain_margin != f64::INFINITY {
                rep.fail(&f.name, "disk GM", format!("flexloop {} vs reference ∞ (α ≥ 2)", d.gain_margin));
            }
        } else {
            rep.close(&f.name, "disk GM", d.gain_margin, v["disk_gm"].as_f64().unwrap(), 0.0);
            rep.close(
                &f.name,
                "disk GM dB",
                d.gain_margin_db,
                v["disk_gm_db"].as_f64().unwrap(),
                GM_FLOOR_DB,
            );
        }
        rep.close(
            &f.name,
            "disk PM deg",
            d.phase_margin_deg,
            v["disk_pm_deg"].as_f64().unwrap(),
            PM_FLOOR_DEG,
        );
        rep.close_opt(
            &f.name,
            "disk peak freq",
            Some(d.freq_rad_s),
            peak_freq(&v["disk_at_infinity"], &v["disk_freq_rad_s"]),
            FREQ_FLOOR,
        );
    }
    rep.finish("Ms/Mt/disk margin");
}

fn check_step(rep: &mut Report, name: &str, what: &str, s: &StepInfo, w: &Value) {
    let q = |k: &str| format!("{what} {k}");
    // Rise time: thresholds are fractions of y_final measured from 0 (not from
    // y(0⁺)); for a biproper T with y(0⁺) ≥ 10 % the fixture has t10 = 0.
    rep.close_opt(name, &q("rise_time_s"), s.rise_time_s, opt(&w["rise_time_s"]), TIME_FLOOR);
    rep.close_opt(name, &q("settling_time_s"), s.settling_time_s, opt(&w["settling_time_s"]), TIME_FLOOR);
    rep.close_opt(name, &q("overshoot_pct"), s.overshoot_pct, opt(&w["overshoot_pct"]), PCT_FLOOR);
    rep.close_opt(name, &q("undershoot_pct"), s.undershoot_pct, opt(&w["undershoot_pct"]), PCT_FLOOR);
    rep.close_opt(name, &q("peak"), s.peak, opt(&w["peak"]), 0.0);
    // Monotone approach: peak = |y_final|, peak time null (a supremum at t → ∞).
    rep.close_opt(name, &q("peak_time_s"), s.peak_time_s, opt(&w["peak_time_s"]), TIME_FLOOR);
    rep.close_opt(name, &q("final_value"), s.final_value, opt(&w["final_value"]), 0.0);
    rep.checked += 1;
    if !s.settles {
        rep.fail(name, &q("settles"), "flexloop false for a stable closed loop".into());
    }
}

/// Closed-loop step metrics (MATLAB stepinfo definitions on the continuous
/// response), for every closed-loop-stable loop; null → flexloop must not
/// claim a settled response either.
#[test]
fn closed_loop_step_metrics() {
    let mut rep = Report::default();
    for f in fixtures() {
        let an: LoopAnalysis = analyze_loop(&f.l).unwrap();
        let s = &an.closed_loop.step;
        let w = &f.v["closed_loop_step"];
        if w.is_null() {
            rep.checked += 1;
            if s.settles || s.settling_time_s.is_some() {
                rep.fail(
                    &f.name,
                    "closed-loop step",
                    format!("reference null (not stable) but flexloop settles at {:?}", s.settling_time_s),
                );
            }
            continue;
        }
        check_step(&mut rep, &f.name, "closed-loop step", s, w);
        // step_info on T directly gives the same.
        let t = f.l.unity_feedback().unwrap();
        let s2 = plant::step_info(&t).unwrap();
        rep.checked += 1;
        if s2.rise_time_s != s.rise_time_s || s2.settling_time_s != s.settling_time_s || s2.peak != s.peak {
            rep.fail(&f.name, "step_info(T) vs analyze_loop", format!("{s2:?} vs {s:?}"));
        }
    }
    rep.finish("closed-loop step");
}

/// Open-loop step of the undamped plant alone (flex_plant_k*):
/// y(t) = (1/(Mgl))[1 + (ω1² cos ω2t − ω2² cos ω1t)/(ω2² − ω1²)]. It never
/// settles; the peak/overshoot/undershoot flexloop reports are over its finite
/// horizon, so they must lie between the first-period extrema and the suprema
/// of the fixture, and the reported peak must be y at the reported peak time.
#[test]
fn open_loop_step_of_undamped_plant() {
    let mut rep = Report::default();
    for f in fixtures() {
        let w = &f.v["open_loop_step"];
        if w.is_null() {
            continue;
        }
        let an = analyze_loop(&f.l).unwrap();
        let s = &an.open_loop.step;
        let n = &f.name;
        rep.close_opt(n, "open-loop final_value", s.final_value, opt(&w["final_value"]), 0.0);
        rep.close_opt(n, "open-loop rise_time_s", s.rise_time_s, opt(&w["rise_time_s"]), TIME_FLOOR);
        rep.checked += 1;
        if s.settling_time_s.is_some() || s.settles || s.not_settling_reason.is_none() {
            rep.fail(
                n,
                "open-loop settling",
                format!(
                    "expected never (None, settles = false, a reason), got {:?} {} {:?}",
                    s.settling_time_s, s.settles, s.not_settling_reason
                ),
            );
        }
        let sup = w["peak_supremum"].as_f64().unwrap();
        let p1 = w["first_period_peak"].as_f64().unwrap();
        let p1t = w["first_period_peak_time_s"].as_f64().unwrap();
        let os_sup = w["overshoot_pct_supremum"].as_f64().unwrap();
        let us_sup = w["undershoot_pct_supremum"].as_f64().unwrap();
        let us1 = w["first_period_undershoot_pct"].as_f64().unwrap();
        let yf = w["final_value"].as_f64().unwrap();
        let os1 = 100.0 * (p1 - yf) / yf;
        rep.checked += 1;
        match (s.peak, s.peak_time_s, s.overshoot_pct, s.undershoot_pct) {
            (Some(pk), Some(pt), Some(os), Some(us)) => {
                if s.horizon_s >= p1t && !(pk >= p1 * (1.0 - 1e-9) && pk <= sup * (1.0 + 1e-9)) {
                    rep.fail(
                        n,
                        "open-loop peak",
                        format!("{pk} not in [first-period peak {p1}, supremum {sup}]"),
                    );
                }
                if s.horizon_s >= p1t && !(os >= os1 - 1e-7 && os <= os_sup + 1e-7) {
                    rep.fail(n, "open-loop overshoot_pct", format!("{os} not in [{os1}, {os_sup}]"));
                }
                if !(us >= us1 - 1e-7 && us <= us_sup + 1e-7) {
                    rep.fail(n, "open-loop undershoot_pct", format!("{us} not in [{us1}, {us_sup}]"));
                }
                // y at the reported peak time, from the closed form.
                let [w1, w2] = [w1w2(&f.v)[0], w1w2(&f.v)[1]];
                let y = |t: f64| {
                    yf * (1.0 + (w1 * w1 * (w2 * t).cos() - w2 * w2 * (w1 * t).cos()) / (w2 * w2 - w1 * w1))
                };
                rep.close(n, "open-loop y(peak_time) (closed form) vs peak", pk, y(pt).abs(), 0.0);
                rep.close(n, "open-loop overshoot vs peak", os, 100.0 * (pk - yf) / yf, PCT_FLOOR);
            }
            other => rep.fail(n, "open-loop peak/overshoot", format!("missing: {other:?}")),
        }
    }
    rep.finish("open-loop step (undamped plant)");
}

fn w1w2(v: &Value) -> Vec<f64> {
    f64s(&v["mode_freqs_rad_s"])
}

/// Every fixture loop is covered, with its stability flags consistent.
#[test]
fn fixture_sanity() {
    let fx = fixtures();
    let names: Vec<&str> = fx.iter().map(|f| f.name.as_str()).collect();
    for n in ["flex_plant_k31", "jw_pole_loop", "butterworth10_1000", "cascaded_modes10", "biproper_nmp"] {
        assert!(names.contains(&n), "{n} missing from fixtures");
    }
    let ol = fx.iter().filter(|f| !f.v["open_loop_step"].is_null()).count();
    assert_eq!(ol, 6, "six plant-alone loops carry open_loop_step");
}
