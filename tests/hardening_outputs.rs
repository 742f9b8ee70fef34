//! Hardening: outputs are never half-written. `flexloop design --out X` and
//! `flexloop report --out DIR` are killed (SIGKILL via `Child::kill`) at
//! several moments of a run; a pre-existing X / DIR must be intact (or, once
//! the rename has happened, wholly new) and no temporary file may stand in for X.

use crate::support::scratch;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::support::BIN;

fn leftovers(dir: &Path, name: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != name && n.ends_with(".tmp"))
        .collect()
}

/// Spawn, sleep `ms`, SIGKILL, reap. Returns whether it had already exited.
fn kill_after(dir: &Path, args: &[&str], ms: u64) -> bool {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(ms));
    let done = child.try_wait().unwrap().is_some();
    let _ = child.kill();
    let _ = child.wait();
    done
}

#[test]
fn killed_design_leaves_the_existing_result_intact() {
    let dir = scratch("killed-design");
    // The default problem (six models, the full search) runs for many seconds.
    let precious = "{\"precious\": true}\n";
    for ms in [300, 700, 1500] {
        std::fs::write(dir.join("X.json"), precious).unwrap();
        let finished = kill_after(&dir, &["design", "--out", "X.json", "--force"], ms);
        assert!(!finished, "design finished within {ms} ms: the kill test needs a longer search");
        assert_eq!(
            std::fs::read_to_string(dir.join("X.json")).unwrap(),
            precious,
            "X.json changed after a kill at {ms} ms"
        );
        let left = leftovers(&dir, "X.json");
        // A temp file may remain after SIGKILL (no handler can run) but never under the name X.
        for l in &left {
            assert!(l.starts_with(".flexloop-"), "unexpected leftover {l}");
        }
        eprintln!("design killed at {ms} ms: X intact, leftovers {left:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killed_report_leaves_the_existing_directory_intact_or_wholly_new() {
    let dir = scratch("killed-report");
    // A valid result to report on (fixture of tests/hardening_inputs.rs).
    let result = r#"{"format":"flexloop-design-result","version":1,"structure":"pid2","formula":"","parameters":[],
"controller":{"structure":"pid2","num":[176.32059631685408,430.2194477390662,57.71965702069263],"den":[1.0,58.02909102700863,1452.921620918612,0.0]},
"plant":{"type":"flexible_joint","ja_kg_m2":0.03,"jm_kg_m2":0.004,"g_m_s2":9.81,"l_m":0.135,"mass_kg":0.6,"k_nm_per_rad":31.0,"link_damping_nms_per_rad":0.0,"motor_damping_nms_per_rad":0.0,"torque_limit_nm":null},
"requirements":{"gain_margin_db":20.0,"phase_margin_deg":40.0,"max_settling_time_s":null,"max_overshoot_pct":null,"zero_steady_state_error":true,"max_ms":null,"min_crossover_rad_s":null,"max_noise_gain":null,"noise_band_from_rad_s":null,"max_torque_nm":null,"torque_step_rad":1.0,"min_delay_margin_s":null,"min_damping_ratio":null},
"objective":"settling_time","models":[{"label":"k=31","k":31.0,"plant":{"num":[31.0],"den":[0.00012,0.0,1.05717844,0.0,24.632910000000003]}}],"certified":true}"#;
    std::fs::write(dir.join("r.json"), result).unwrap();
    // A complete run first, for the list of files a whole report has.
    let full =
        Command::new(BIN).args(["report", "r.json", "--out", "full"]).current_dir(&dir).output().unwrap();
    assert!(full.status.success(), "{}", String::from_utf8_lossy(&full.stderr));
    let mut whole: Vec<String> = std::fs::read_dir(dir.join("full"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    whole.sort();
    let mut killed_midway = 0;
    for ms in [20, 60, 150, 300, 600, 1200] {
        let out = dir.join("DIR");
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("old.txt"), "old report").unwrap();
        // --force replaces only an earlier report: one that has the marker.
        std::fs::write(out.join(".flexloop-report"), "").unwrap();
        let finished = kill_after(&dir, &["report", "r.json", "--out", "DIR", "--force"], ms);
        if !finished {
            killed_midway += 1;
        }
        assert!(out.is_dir(), "DIR missing after a kill at {ms} ms");
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        if names == [".flexloop-report", "old.txt"] {
            assert_eq!(std::fs::read_to_string(out.join("old.txt")).unwrap(), "old report");
        } else {
            assert_eq!(
                names, whole,
                "DIR is neither the old report nor a whole new one after a kill at {ms} ms"
            );
        }
        eprintln!("report killed at {ms} ms (finished: {finished}): DIR has {} file(s)", names.len());
    }
    assert!(killed_midway > 0, "report always finished before the kill: no mid-run kill was tested");
    // The next run removes the hidden temporaries the killed ones left
    // (their PIDs are dead), and leaves none of its own.
    let again = Command::new(BIN)
        .args(["report", "r.json", "--out", "DIR", "--force"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let stale: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".flexloop-") && n.ends_with(".tmp"))
        .collect();
    assert!(stale.is_empty(), "temporaries left after a clean run: {stale:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
