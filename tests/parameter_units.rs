//! One unit rule for the controller's parameters in every output (issue 24,
//! item 12): for the flexible-joint arm a gain maps link angle (rad) to
//! motor torque (N·m), so Kp is in N·m/rad, Ki in N·m/(rad·s) and Kd in
//! N·m·s/rad — in the C header, the JSON and text exports, the Python and
//! MATLAB scripts alike. The result file read here is an older one whose
//! parameters carry the bare units ("", "1/s", "s").

use crate::support::export::*;
use crate::support::flexloop;

/// The line or JSON object of `out` that names the parameter `name`.
fn mentions<'a>(out: &'a str, name: &str) -> Vec<&'a str> {
    out.lines()
        .filter(|l| l.contains(&format!("\"{name}\"")) || l.split_whitespace().any(|w| w == name))
        .collect()
}

#[test]
fn every_export_format_gives_the_gains_the_arms_units() {
    let result = paper_robust_result();
    let want = [("Kp", "N·m/rad"), ("Ki", "N·m/(rad·s)"), ("Kd", "N·m·s/rad")];
    for (format, ts) in
        [("text", None), ("json", None), ("python", None), ("matlab", None), ("c", Some("0.001"))]
    {
        let mut args = vec!["export", result.to_str().unwrap(), "--format", format];
        if let Some(ts) = ts {
            args.extend(["--ts", ts]);
        }
        let o = flexloop(&args);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{format}: {}", String::from_utf8_lossy(&o.stderr));
        if format == "json" {
            let v: serde_json::Value = serde_json::from_str(&out).unwrap();
            for (name, unit) in want {
                let p = v["parameters"].as_array().unwrap().iter().find(|p| p["name"] == name);
                assert_eq!(p.map(|p| p["unit"].as_str().unwrap()), Some(unit), "json {name}: {out}");
            }
            continue;
        }
        for (name, unit) in want {
            let lines = mentions(&out, name);
            let line = lines
                .iter()
                .find(|l| l.contains('='))
                .unwrap_or_else(|| panic!("{format}: no {name} line:\n{out}"));
            assert!(line.trim_end().ends_with(unit), "{format}: {name} line {line:?} lacks the unit {unit}");
        }
    }
}
