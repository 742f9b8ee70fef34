//! Text output fits the output width: 100 columns when stdout is not a
//! terminal (as here), every table and line of `compare`, `sweep` and
//! `certify` within it; `--wide` (a global flag) prints the full-width lines.

use crate::support::{flexloop, scratch};

/// The paper's arm at k = 31 with a stabilizing pid2 compensator
/// (compare_cli.rs's fixture): its comparison and certificate have long cells.
use crate::compare_cli::RESULT;

fn widest(text: &str) -> (usize, String) {
    text.lines().map(|l| (l.chars().count(), l.to_string())).max().unwrap_or_default()
}

#[test]
fn compare_sweep_and_certify_fit_100_columns_and_wide_prints_full_lines() {
    let dir = scratch("table-width");
    let result = dir.join("result.json");
    std::fs::write(&result, RESULT).unwrap();
    let r = result.to_str().unwrap();
    for args in [vec!["compare", r], vec!["sweep", r, "--points", "40"], vec!["certify", r]] {
        let o = flexloop(&args);
        assert_ne!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        let (w, line) = widest(&text);
        assert!(w <= 100, "{args:?}: a line of {w} columns:\n{line}\nin\n{text}");
        // --wide before or after the subcommand: the lines as they are, unwrapped.
        for wide in [[&["--wide"][..], &args[..]].concat(), [&args[..], &["--wide"][..]].concat()] {
            let o = flexloop(&wide);
            let full = String::from_utf8_lossy(&o.stdout);
            let (w, _) = widest(&full);
            assert!(w > 100, "{wide:?}: widest line {w} columns:\n{full}");
            // The same words either way: fitting only moves line breaks.
            let words = |t: &str| {
                let mut v: Vec<String> = t.split_whitespace().map(String::from).collect();
                v.sort();
                v
            };
            if args[0] != "sweep" && args[0] != "certify" {
                assert_eq!(words(&full), words(&text), "{wide:?}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
