//! `flexloop export --ts` checks the sampled loop against the design's
//! requirements: with GM ≥ 25.2 dB required, the k = 31 loop meets it
//! continuous (25.37 dB, an independent figure: the Octave and python-control
//! runs of tests/export_octave.rs and export_python.rs reproduce it) but not
//! sampled at 1 ms (25.08 dB); the text table and both scripts say so next
//! to the number.

use crate::support::export::*;

#[test]
fn sampled_loss_of_the_specification_is_flagged() {
    let dir = test_dir("spec");
    let json = result_json_for(&undamped_models()).replace(
        r#""requirements": {}"#,
        r#""requirements": {"gain_margin_db": 25.2, "phase_margin_deg": 30.0}"#,
    );
    let result = dir.join("result.json");
    std::fs::write(&result, json).unwrap();
    let out = dir.join("table.txt");
    export_with_ts(&result, "text", 0.001, &out);
    let table = std::fs::read_to_string(&out).unwrap();
    println!("{table}");
    let row =
        table.lines().find(|l| l.trim_start().starts_with("k=31") && l.contains("closed loop")).unwrap();
    assert!(row.contains("FAILS the specification: GM 25.08"), "{row}");
    assert!(row.contains("< 25.2 dB"), "{row}");
    let row55 =
        table.lines().find(|l| l.trim_start().starts_with("k=55") && l.contains("closed loop")).unwrap();
    assert!(row55.contains("meets GM ≥ 25.2 dB, PM ≥ 30°"), "{row55}");
    assert!(
        table.contains("1 of 2 sampled loops FAIL the design's specification at Ts = 0.001 s"),
        "{table}"
    );
    for fmt in ["python", "matlab"] {
        let script = dir.join(format!("check.{fmt}"));
        export_with_ts(&result, fmt, 0.001, &script);
        let s = std::fs::read_to_string(&script).unwrap();
        assert!(s.contains("FAILS the specification: GM 25.08"), "{fmt}: {s}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
