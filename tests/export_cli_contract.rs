//! Exit codes and messages a CI job or a script can rely on (issue 24):
//! `export --ts` exits 3 (specification not met) when a sampled loop fails
//! the design's specification, the output still written; `report
//! --torque-limit` replaces the plant's own limit in the nonlinear runs and
//! says so; `design --json` names the result file it wrote on stderr,
//! stdout being the JSON alone.

use crate::support::export::*;
use crate::support::scratch;

#[test]
fn export_exits_3_when_a_sampled_loop_fails_the_specification() {
    let result = paper_robust_result();
    let (code, table, err) = export_run(&result, "text", "0.02");
    assert_eq!(code, Some(3), "{err}");
    assert!(table.contains("5 of 5 sampled loops FAIL the design's specification"), "{table}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("flexloop: specification not met: 5 of 5 sampled loops"), "{err}");
    // Written all the same, to --out too.
    let dir = test_dir("cli-exit3");
    for fmt in ["c", "json", "python"] {
        let out = dir.join(format!("out.{fmt}"));
        let o = flexloop(&[
            "export",
            result.to_str().unwrap(),
            "--format",
            fmt,
            "--ts",
            "0.02",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(3), "{fmt}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::metadata(&out).is_ok_and(|m| m.len() > 0), "{fmt}: not written");
    }
    // Meeting it at the specification's sample time: 0.
    let (code, _, err) = export_run(&result, "text", "0.001");
    assert_eq!(code, Some(0), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_torque_limit_replaces_the_plants_and_says_so() {
    let result = paper_robust_result();
    let dir = scratch("report-torque-limit");
    let out = dir.join("rep");
    let o = flexloop(&[
        "report",
        result.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--torque-limit",
        "0.5",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("--torque-limit 0.5 N·m replaces the plant's motor torque limit 2 N·m"),
        "{stdout}"
    );
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("torque limit: 0.5 N·m") && !md.contains("torque limit: 2 N·m"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn design_json_names_the_result_file_on_stderr() {
    let dir = scratch("design-json-out");
    let toml = "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\nl_m = 0.135\nmass_kg = 0.6\nk_nm_per_rad = 31.0\n\
        [design]\nstructure = \"pid2\"\nconvex_warm_start = false\n\n[design.search]\nseed = 1\nparticles = 6\niterations = 2\nlocal_iterations = 10\nlocal_starts = 1\n";
    std::fs::write(dir.join("d.toml"), toml).unwrap();
    let o = std::process::Command::new(crate::support::BIN)
        .args(["design", "d.toml", "--json"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(matches!(o.status.code(), Some(0 | 3)), "{stderr}");
    // stdout is the JSON alone; stderr says where the file went.
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("stdout is the result JSON");
    assert_eq!(v["format"], "flexloop-design-result");
    // One line: "result written to …", or the failure naming the file.
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    match o.status.code() {
        Some(0) => assert_eq!(stderr.trim_end(), "flexloop: result written to flexloop-result.json"),
        _ => assert!(stderr.contains("written to flexloop-result.json"), "{stderr}"),
    }
    assert!(dir.join("flexloop-result.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
