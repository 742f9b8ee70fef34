//! The paper reproduction: `plant::paper::table2()` against the independent
//! fixtures, and hand-derived facts about the k = 31 plant (eq. 6 with
//! Table 1: its denominator and that of the unity-feedback loop are
//! quadratics in s², so their poles follow from the quadratic formula).

use crate::support::rel;

use plant::analyze_loop;
use plant::paper::{table2, Table2Row};
use plant::Complex64;
use plant::FlexibleJoint;
use plant::{closed_loop, Stability};
use serde_json::Value;

const FIXTURES: &str = include_str!("reference/fixtures.json");

fn fixture(k: f64) -> Value {
    let root: Value = serde_json::from_str(FIXTURES).unwrap();
    root["loops"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"].as_str() == Some(&format!("flex_plant_k{}", k as i64)))
        .unwrap_or_else(|| panic!("no fixture for k = {k}"))
        .clone()
}

fn rows() -> Vec<Table2Row> {
    table2().expect("table2()")
}

fn row(rows: &[Table2Row], k: f64) -> &Table2Row {
    rows.iter().find(|r| r.k_nm_per_rad == k).unwrap_or_else(|| panic!("no row for k = {k}"))
}

#[test]
fn table2_has_the_six_stiffness_values() {
    let r = rows();
    let mut ks: Vec<f64> = r.iter().map(|r| r.k_nm_per_rad).collect();
    ks.sort_by(f64::total_cmp);
    assert_eq!(ks, vec![10.0, 20.0, 25.0, 31.0, 33.0, 55.0]);
}

/// Each row's GM limit, band and band maximum agree with the fixture to 1e-9
/// relative (both are closed-form evaluations); mode frequencies and DC gain too.
#[test]
fn table2_rows_match_fixtures() {
    let r = rows();
    let mut bad = Vec::new();
    for k in [10.0, 20.0, 25.0, 31.0, 33.0, 55.0] {
        let row = row(&r, k);
        let f = fixture(k);
        // Negated comparison on purpose: a NaN must fail the check.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let mut chk = |what: &str, a: f64, b: f64, tol: f64| {
            if !(rel(a, b) <= tol) {
                bad.push(format!(
                    "k={k}: {what}: flexloop {a:.15e} vs reference {b:.15e} (rel {:.2e})",
                    rel(a, b)
                ));
            }
        };
        chk(
            "gm_equal_damping_limit_db (paper's GM)",
            row.gm_equal_damping_limit_db,
            f["paper_gm_limit_db"].as_f64().unwrap(),
            1e-9,
        );
        chk(
            "band_max_gain_margin_db",
            row.band_max_gain_margin_db,
            f["band_max_gm_db"].as_f64().unwrap(),
            1e-9,
        );
        let modes: Vec<f64> =
            f["mode_freqs_rad_s"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        chk("omega1", row.mode_frequencies_rad_s[0], modes[0], 1e-12);
        chk("omega2", row.mode_frequencies_rad_s[1], modes[1], 1e-12);
        let band: Vec<f64> =
            f["real_negative_bands"][0].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        chk("band from", row.real_negative_band_rad_s[0], band[0], 1e-6);
        chk("band to", row.real_negative_band_rad_s[1], band[1], 1e-6);
        chk("dc gain", row.dc_gain_rad_per_nm, f["open_loop_step"]["final_value"].as_f64().unwrap(), 1e-12);
        let gc = f["gain_crossovers"][0]["freq_rad_s"].as_f64().unwrap();
        match row.gain_crossover_rad_s {
            Some(w) => chk("lowest gain crossover", w, gc, 1e-6),
            None => bad.push(format!("k={k}: no gain crossover")),
        }
        if row.phase_margin_deg.map(|p| p.abs() > 1e-9).unwrap_or(true) {
            bad.push(format!("k={k}: headline PM {:?}, expected exactly 0", row.phase_margin_deg));
        }
        if row.closed_loop_stability != Stability::Marginal {
            bad.push(format!("k={k}: closed loop {}, expected marginal", row.closed_loop_stability));
        }
        if row.settling_time_s.is_some() || row.settling_reason.is_none() {
            bad.push(format!(
                "k={k}: settling {:?} / reason {:?}, expected never with a reason",
                row.settling_time_s, row.settling_reason
            ));
        }
        // Overshoot over the examined horizon: between the first-period value and the supremum.
        let s = &f["open_loop_step"];
        let yf = s["final_value"].as_f64().unwrap();
        let os1 = 100.0 * (s["first_period_peak"].as_f64().unwrap() - yf) / yf;
        let sup = s["overshoot_pct_supremum"].as_f64().unwrap();
        match row.overshoot_pct {
            Some(os) if os >= os1 - 1e-7 && os <= sup + 1e-7 => {}
            other => bad.push(format!("k={k}: overshoot {other:?} not in [{os1}, {sup}]")),
        }
        if row.explanation.is_empty() {
            bad.push(format!("k={k}: no explanation lines"));
        }
    }
    assert!(bad.is_empty(), "{} disagreement(s):\n  {}", bad.len(), bad.join("\n  "));
}

/// The paper's printed GMs: rows 25/20/10 match −20·log10|G(j√(ω1ω2))| to
/// 0.01 dB; the row labelled 33 (22.8 dB) is the k = 31 value, k = 33 itself
/// gives 23.14 dB; PMs are rounding residues of 0.
#[test]
fn printed_gain_margins_are_the_equal_damping_limit() {
    let r = rows();
    for (k, printed) in [(25.0, 21.8), (20.0, 20.7), (10.0, 17.2)] {
        let row = row(&r, k);
        assert_eq!(row.paper.gain_margin_db, Some(printed));
        assert!(
            (row.gm_equal_damping_limit_db - printed).abs() < 0.06,
            "k={k}: limit {} vs printed {printed}",
            row.gm_equal_damping_limit_db
        );
    }
    let r31 = row(&r, 31.0);
    let r33 = row(&r, 33.0);
    assert_eq!(r33.paper.gain_margin_db, Some(22.8));
    assert!((r31.gm_equal_damping_limit_db - 22.836).abs() < 1e-3, "{}", r31.gm_equal_damping_limit_db);
    assert!((r33.gm_equal_damping_limit_db - 23.14).abs() < 0.005, "{}", r33.gm_equal_damping_limit_db);
    assert!(
        r33.explanation.iter().any(|e| e.contains("does not match") && e.contains("k = 31")),
        "the k = 33 row should say its printed GM is the k = 31 value: {:?}",
        r33.explanation
    );
    assert!((r31.band_max_gain_margin_db - 37.42).abs() < 0.005, "{}", r31.band_max_gain_margin_db);
    for row in &r {
        if let Some(pm) = row.paper.phase_margin_deg {
            assert!(pm.abs() < 1e-11, "k={}: printed PM {pm} should be a ~1e-12 residue", row.k_nm_per_rad);
        }
    }
}

fn near(got: &[Complex64], want: Complex64, rtol: f64) -> bool {
    got.iter().any(|z| (z - want).norm() <= rtol * want.norm())
}

/// Poles of the k = 31 plant ±j4.8335 and ±j93.736 rad/s (the quadratic in
/// s², rounded to 5 digits, hence 1e-4 relative); eq. (7) coefficients.
#[test]
fn k31_open_loop_poles_and_eq7() {
    let g = FlexibleJoint::table1().transfer_function().unwrap();
    let p = g.poles().unwrap();
    assert_eq!(p.len(), 4);
    for w in [4.8335, 93.736] {
        for sgn in [1.0, -1.0] {
            let z = Complex64::new(0.0, sgn * w);
            assert!(near(&p, z, 1e-4), "pole {z} not found in {p:?}");
        }
    }
    for z in &p {
        assert!(z.re.abs() <= 1e-9 * z.norm(), "pole {z} should be on the jω axis");
    }
    // Eq. (7) from Table 1: 258333 / (s⁴ + 8809.8 s² + 205274) (the paper prints 206667).
    let n = g.normalized();
    let (num, den) = (n.num().coeffs(), n.den().coeffs());
    assert_eq!(den.len(), 5);
    assert!(rel(num[0], 258333.333) < 1e-6, "{num:?}");
    assert!(rel(den[2], 8809.82) < 1e-5 && rel(den[4], 205274.25) < 1e-6, "{den:?}");
    assert!(den[1] == 0.0 && den[3] == 0.0, "undamped: odd coefficients must be 0, got {den:?}");
    assert!(rel(FlexibleJoint::table1().dc_gain_rad_per_nm(), 1.2585) < 1e-4);
}

/// Under unity feedback the closed loop has poles ±j7.276 and
/// ±j93.58 and is marginal; PM is exactly 0; GM is a band.
#[test]
fn k31_closed_loop_is_marginal() {
    let g = FlexibleJoint::table1().transfer_function().unwrap();
    let cl = closed_loop(&g).unwrap();
    assert_eq!(cl.stability, Stability::Marginal);
    for w in [7.276, 93.58] {
        for sgn in [1.0, -1.0] {
            let z = Complex64::new(0.0, sgn * w);
            assert!(near(&cl.poles, z, 1e-4), "closed-loop pole {z} not in {:?}", cl.poles);
        }
    }
    let an = analyze_loop(&g).unwrap();
    let m = &an.margins;
    assert!(m.marginal);
    assert_eq!(m.phase_margin_deg, Some(0.0));
    assert_eq!(m.band_gain_margins.len(), 1);
    assert!(m.phase_crossovers.is_empty(), "the band replaces isolated phase crossovers");
    let gc: Vec<f64> = m.gain_crossovers.iter().map(|g| g.freq_rad_s).collect();
    assert_eq!(gc.len(), 3, "three gain crossovers, got {gc:?}");
    assert!(rel(gc[0], 7.276) < 1e-4 && rel(gc[1], 93.578) < 1e-4, "{gc:?}");
    assert_eq!(m.gain_crossovers[2].phase_margin_deg, 180.0, "G = +1 just above ω2 has PM +180°");
    assert_eq!(an.closed_loop.stability, Stability::Marginal);
}

/// The paper's "Settling time: infinity" is true; "Overshoot: infinity" is not —
/// the peak is about twice the DC gain, an overshoot of about 100 %.
#[test]
fn k31_open_loop_step_overshoot_about_100_pct_and_never_settles() {
    let g = FlexibleJoint::table1().transfer_function().unwrap();
    let an = analyze_loop(&g).unwrap();
    let s = &an.open_loop.step;
    assert_eq!(s.settling_time_s, None);
    assert!(!s.settles);
    let reason = s.not_settling_reason.as_deref().unwrap_or("");
    assert!(reason.contains("undamped"), "reason should name the undamped modes: {reason:?}");
    let os = s.overshoot_pct.expect("overshoot is finite");
    assert!((99.5..=100.6).contains(&os), "overshoot {os} % should be about 100 %");
    let pk = s.peak.unwrap();
    let dc = FlexibleJoint::table1().dc_gain_rad_per_nm();
    assert!((pk / dc - 2.0).abs() < 0.01, "peak {pk} should be about twice the DC gain {dc}");
    assert!(rel(s.final_value.unwrap(), dc) < 1e-12);
    let row = rows().into_iter().find(|r| r.k_nm_per_rad == 31.0).unwrap();
    assert_eq!(row.settling_time_s, None);
    assert!((99.5..=100.6).contains(&row.overshoot_pct.unwrap()));
}
