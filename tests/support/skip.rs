//! A check that needs an external tool (octave, python-control, cc, chromium)
//! and does not find it. Outside CI it is skipped *visibly*: the reason goes
//! straight to the terminal (past cargo's output capture) and, when
//! `FLEXLOOP_SKIP_LOG` names a file, is appended to it, so `.ci/run` counts
//! and prints every skip. With `FLEXLOOP_REQUIRE_TOOLS` set (`.ci/run` sets
//! it after installing the tools) a missing tool fails the test instead.

use std::io::Write;

/// Record that `test` skipped `what` because of `reason`; panics when the
/// tools are required. Call it, then return from the test.
pub fn skip(test: &str, what: &str, reason: &str) {
    if std::env::var_os("FLEXLOOP_REQUIRE_TOOLS").is_some() {
        panic!("{test}: {reason}, but FLEXLOOP_REQUIRE_TOOLS is set (the CI installed it): {what} not run");
    }
    let line = format!("SKIPPED {test}: {what} not run — {reason}\n");
    // Not print!/eprint!: those are captured for a passing test and never shown.
    let _ = std::io::stderr().write_all(line.as_bytes());
    if let Some(log) = std::env::var_os("FLEXLOOP_SKIP_LOG") {
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log) {
            let _ = f.write_all(line.as_bytes());
        }
    }
}
