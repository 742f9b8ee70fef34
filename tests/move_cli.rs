//! `flexloop move` (issue 28): a planned rest-to-rest move with flat
//! feedforward on the nonlinear arm. The result is the motor-encoder design
//! over the whole workspace (`designs/paper-dual-workspace.toml`, committed
//! as `tests/reference/dual_workspace_result.json`, certified for every
//! operating angle up to π/2); its 0.5, 1 and 1.5 rad moves are held to the
//! issue's stretch targets (2 % settling ≤ 1.0 s from the start, overshoot ≤ 5 %,
//! at every corner of the box and the nominal arm, |τ| within the 2 N·m
//! limit), and a move the default design is not certified for is refused.

use crate::support::{flexloop, scratch};
use serde_json::Value;

const RESULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/dual_workspace_result.json");

fn json_move(args: &[&str]) -> Value {
    let mut a = vec!["move", RESULT, "--json"];
    a.extend_from_slice(args);
    let o = flexloop(&a);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn moves_with_the_motor_encoder_meet_the_targets_at_every_corner() {
    for to in ["0.5", "1", "1.5"] {
        let v = json_move(&["--to", to]);
        let t = &v["trajectory"];
        // The duration is the shortest within 80 % of the limit at the
        // heaviest payload, and three periods of the slowest joint mode
        // (2π/√(10·(Ja + Jm)/(Ja·Jm)) = 0.11804 s by hand) at least.
        let dur = t["duration_s"].as_f64().unwrap();
        assert!((3.0 * 0.11804..1.0).contains(&dur), "{to} rad: T = {dur}");
        assert_eq!(t["coefficients"].as_array().unwrap().len(), 10);
        let runs = v["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 5, "four corners and the nominal arm");
        for r in runs {
            let ts = r["settling_time_s"].as_f64().unwrap();
            let os = r["overshoot_pct"].as_f64().unwrap();
            let peak = r["peak_torque_nm"].as_f64().unwrap();
            // The stretch target (1.5 s / 10 % is the target).
            assert!(
                ts <= 1.0 && os <= 5.0 && peak <= 2.0,
                "{to} rad, {}: {ts} s, {os} %, {peak} N·m",
                r["label"]
            );
        }
        assert_eq!(v["channels"], serde_json::json!(["link", "motor"]));
    }
}

#[test]
fn a_given_duration_is_used_and_bad_requests_are_refused_naming_the_flag() {
    let v = json_move(&["--to", "0.5", "--from", "0.2", "--duration", "0.9"]);
    assert_eq!(v["trajectory"]["duration_s"].as_f64(), Some(0.9));
    assert_eq!(v["trajectory"]["from_rad"].as_f64(), Some(0.2));
    let dir = scratch("move-refusals");
    for (args, needle) in [
        (vec!["--to", "2"], "--to"),
        (vec!["--to", "1", "--duration", "-1"], "--duration"),
        (vec!["--to", "1", "--torque-fraction", "1.5"], "--torque-fraction"),
    ] {
        let mut a = vec!["move", RESULT];
        a.extend(args.iter().copied());
        let o = flexloop(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && err.lines().count() == 1, "{args:?}: {err}");
    }
    // The default design (link angle only, angle 0) is certified for
    // M·g·l·cos q ≥ 0.397 N·m/rad: a 1 rad move of its light arm leaves
    // that, and is refused with the range it reaches.
    let r = dir.join("default.json");
    let o = flexloop(&["design", "--out", r.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = flexloop(&["move", r.to_str().unwrap(), "--to", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot hold this move") && err.contains("0.214665"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The report draws the largest listed planned move beside a step of its
/// size at every corner (a figure of its own), every series inside its
/// plotting area and every legend off the plot.
#[test]
fn the_report_draws_the_planned_move() {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(RESULT).unwrap()).unwrap();
    v["requirements"]["move"] = serde_json::json!({"to_rad": [1.0, 1.5], "max_settling_time_s": 1.5});
    let rf = design::result_file::ResultFile::from_json(&v.to_string()).unwrap();
    let rep = report::build(&rf, "move.json", &report::ReportOptions::default()).unwrap();
    let (fig, layout) =
        rep.layouts.iter().find(|(f, _)| f.name == "planned_move").expect("a planned-move figure");
    assert!(fig.title.contains("1.5 rad"), "{}", fig.title);
    assert_eq!(layout.len(), 3);
    for p in layout {
        let drawn = p.series_px.iter().flatten().count();
        assert!(drawn >= 5, "{}: {drawn} series", p.title);
        for b in p.series_px.iter().flatten() {
            assert!(
                b[0] >= p.plot_px[0] - 8
                    && b[1] >= p.plot_px[1] - 8
                    && b[2] <= p.plot_px[2] + 8
                    && b[3] <= p.plot_px[3] + 8,
                "{}: a series at {b:?} leaves {:?}",
                p.title,
                p.plot_px
            );
        }
        if let Some(l) = p.legend_px {
            assert!(!report::figure::overlaps(l, p.plot_px), "{}: legend on the plot", p.title);
        }
    }
    // compare checks the listed moves too.
    let cmp = report::compare(&rf).unwrap();
    let moves = cmp.robustness.unwrap().moves.unwrap();
    assert_eq!(moves.len(), 2);
    assert!(moves.iter().all(|m| m.pass), "{moves:?}");
}

const LINK_ONLY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/robust_angle_result.json");

/// The link-only design over every angle to 1 rad (paper-robust-angle): its
/// moves of 0.1, 0.5 and 1 rad settle no later, and overshoot no more, than
/// the same move as a step through the design's loop, at every corner and
/// the nominal arm; a move beyond its angles is refused with the reason.
#[test]
fn link_only_moves_do_at_least_as_well_as_the_step_where_certified() {
    for to in ["0.1", "0.5", "1"] {
        let o = flexloop(&["move", LINK_ONLY, "--to", to, "--json"]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["channels"], serde_json::json!(["link"]));
        let runs = v["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 5);
        for r in runs {
            let (m, s) = (&r, &r["step"]);
            let settle = |x: &Value| x["settling_time_s"].as_f64().expect("settles within the span");
            let os = |x: &Value| x["overshoot_pct"].as_f64().unwrap();
            assert!(
                settle(m) <= settle(s) && os(m) <= os(s) + 1e-6,
                "{to} rad, {}: move {} s / {} %, step {} s / {} %",
                r["label"],
                settle(m),
                os(m),
                settle(s),
                os(s)
            );
        }
    }
    let o = flexloop(&["move", LINK_ONLY, "--to", "1.2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot hold this move") && err.contains("outside 0.214665"), "{err}");
}
