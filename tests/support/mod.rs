//! Helpers shared by the end-to-end tests: running the `flexloop` binary,
//! fresh scratch directories, relative differences; `skip` for checks whose
//! external tool is missing, `export` for the export tests' hand-written
//! result and the parsing of the generated scripts' output.
#![allow(dead_code)]

pub mod export;
pub mod served;
pub mod skip;
pub mod webdriver;

use std::collections::HashSet;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::Mutex;

/// The `flexloop` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_flexloop");

/// Run `flexloop` with `args` in the current directory.
pub fn flexloop(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run flexloop")
}

/// A fresh, empty directory for one test: `flexloop-PID-TAG` in the system
/// temporary directory. Every test module shares one process, so a tag may be
/// used once only: a second use panics rather than letting two tests share a
/// directory.
pub fn scratch(tag: &str) -> PathBuf {
    static USED: Mutex<Option<HashSet<String>>> = Mutex::new(None);
    let fresh = USED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert_with(HashSet::new)
        .insert(tag.to_string());
    assert!(fresh, "scratch directory tag {tag:?} used twice: give each test its own tag");
    let d = std::env::temp_dir().join(format!("flexloop-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Relative difference |a − b| / |b| (b = 0 is treated as the smallest
/// positive normal, so the result stays finite).
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}
