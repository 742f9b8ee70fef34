//! Issue 24, item 1: every controller `flexloop design` can certify must be
//! readable back from its result file. For every catalog structure and every
//! series `a+b` of two catalog structures (a family, `tf<m>/<n>`, by its
//! example, `tf3/3`), the `parameters` section written
//! for the start parameters is put in a result file (each readable schema
//! version), read back with `ResultFile::from_json`, and the controller
//! rebuilt from the parameters read must have the coefficients written.

use design::result_file::{
    parameter_section, NamedValue, ResultFile, StoredParameters, OLDEST_RESULT_VERSION, RESULT_FORMAT,
    RESULT_VERSION,
};
use design::structure::{
    structure_examples, structure_from_name, LoopGain, Scale, Structure, StructureError,
};
use plant::TransferFunction;
use serde_json::json;

/// Relative agreement of a coefficient read back (JSON prints every digit;
/// parsing may differ from the double written in the last bit).
const REL_TOL: f64 = 1e-12;

/// The paper's flexible arm at k = 31 N·m/rad: torque (N·m) to link angle (rad).
fn arm() -> TransferFunction {
    TransferFunction::new(&[31.0], &[0.00012, 0.0005, 1.05717844, 0.2, 24.63291]).unwrap()
}

/// `got` equals `want` to [`REL_TOL`] of the largest coefficient.
fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    let scale = want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert_eq!(got.len(), want.len(), "{what}: read {got:?}, written {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= REL_TOL * scale, "{what}: read {got:?}, written {want:?}");
    }
}

/// Every catalog name (a family's example) and every ordered pair `a+b` of them.
fn names_and_pairs() -> Vec<String> {
    let catalog = structure_examples();
    let mut out: Vec<String> = catalog.iter().map(|n| n.to_string()).collect();
    for a in &catalog {
        for b in &catalog {
            out.push(format!("{a}+{b}"));
        }
    }
    out
}

/// A result file of `version` for `st` at its start parameters, as
/// `flexloop design` writes it (the sections read back; the evaluated ones
/// are skipped by the reader).
fn result_json(st: &dyn Structure, c: &TransferFunction, g: &TransferFunction, version: u32) -> String {
    json!({
        "format": RESULT_FORMAT,
        "version": version,
        "structure": st.name(),
        "formula": st.formula(),
        "parameters": parameter_section(st, &st.initial_guess(), true),
        "controller": {"structure": st.name(), "num": c.num().coeffs(), "den": c.den().coeffs()},
        "plant": {"type": "transfer_function", "num": g.num().coeffs(), "den": g.den().coeffs()},
        "requirements": {},
        "objective": "settling_time",
        "models": [{"label": "k=31", "k": 31.0, "plant": {"num": g.num().coeffs(), "den": g.den().coeffs()}}],
        "certified": true,
    })
    .to_string()
}

#[test]
fn every_structure_and_series_of_two_reads_back_its_parameters() {
    let g = arm();
    let scale = Scale::from_plant(&g).unwrap();
    let unit = Scale::new(1.0, 1.0).unwrap();
    let carries = |name: &str| structure_from_name(name, &unit).unwrap().loop_gain() == LoopGain::Carries;
    let mut checked = 0;
    let mut refused = 0;
    for name in names_and_pairs() {
        let st = match structure_from_name(&name, &scale) {
            Ok(st) => st,
            // Two parts that each carry a gain are refused when the design
            // file is read: no result file of them exists.
            Err(StructureError::SeveralGains { first, second, .. }) => {
                assert!(
                    carries(&first) && carries(&second),
                    "{name}: refused, but {first} or {second} is gain-free"
                );
                refused += 1;
                continue;
            }
            // A structure on two measured signals combines with nothing.
            Err(StructureError::SeveralChannels { part, .. }) => {
                assert!(structure_from_name(&part, &unit).unwrap().channels() > 1, "{name}");
                refused += 1;
                continue;
            }
            Err(e) => panic!("{name}: {e}"),
        };
        // A controller on two signals (pid2-dual) has no one transfer
        // function to write by hand here; it reads back in
        // tests/catalog_round_trip.rs, designed on the arm with its motor
        // encoder.
        if st.channels() > 1 {
            continue;
        }
        let p = st.initial_guess();
        let c = st.transfer_function(&p).unwrap();
        let section = parameter_section(st.as_ref(), &p, true);
        assert!(section.len() >= p.len(), "{name}: {section:?}");
        for (i, e) in section.iter().enumerate() {
            assert!(
                section[..i].iter().all(|f| f.name != e.name),
                "{name}: parameters[{i}] ({}) is written twice",
                e.name
            );
        }
        for version in [OLDEST_RESULT_VERSION, RESULT_VERSION] {
            let what = format!("{name} (version {version})");
            let r = ResultFile::from_json(&result_json(st.as_ref(), &c, &g, version))
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            let Some(StoredParameters { structure, positions, values }) =
                r.stored_parameters().unwrap_or_else(|e| panic!("{what}: {e}"))
            else {
                panic!("{what}: the parameters written do not name every parameter: {:?}", r.parameters)
            };
            assert_eq!(structure.name(), st.name(), "{what}");
            assert_eq!(positions.len(), p.len(), "{what}");
            assert_close(&format!("{what}: parameter vector"), &values, &p);
            let rebuilt = structure.transfer_function(&values).unwrap_or_else(|e| {
                panic!("{what}: the parameters read, {values:?}, do not rebuild the controller: {e}")
            });
            assert_close(&format!("{what}: numerator"), rebuilt.num().coeffs(), c.num().coeffs());
            assert_close(&format!("{what}: denominator"), rebuilt.den().coeffs(), c.den().coeffs());
            // The derived quantities written agree with the rebuilt controller's.
            let again = parameter_section(structure.as_ref(), &values, true);
            let names = |s: &[NamedValue]| s.iter().map(|e| e.name.clone()).collect::<Vec<_>>();
            assert_eq!(names(&again), names(&r.parameters), "{what}");
            for (a, b) in again.iter().zip(&r.parameters) {
                assert_close(&format!("{what}: {}", a.name), &[a.value], &[b.value]);
            }
        }
        checked += 1;
    }
    let n = structure_examples().len();
    let channels = |name: &str| structure_from_name(name, &unit).unwrap().channels();
    // Structures on several signals (pid2-dual): alone they are not written
    // by hand here, in a pair they are refused.
    let multi = structure_examples().iter().filter(|name| channels(name) > 1).count();
    let one = n - multi;
    let with_gain = structure_examples().iter().filter(|name| channels(name) == 1 && carries(name)).count();
    assert_eq!(
        refused,
        with_gain * with_gain + (n * n - one * one),
        "pairs of two gain-carrying parts, pairs with a part on several signals"
    );
    assert_eq!(checked, one + one * one - with_gain * with_gain);
}
