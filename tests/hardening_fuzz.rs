//! Hardening: the stable-Rust counterpart of the cargo-fuzz targets in fuzz/
//! (same three entry points, seeded random inputs, bounded): (a) the design
//! file parser, (b) coefficient lists through the real CLI parser
//! (`analyze --num … --den …`), (c) margins / step_info / closed_loop on
//! arbitrary finite coefficients (degree ≤ 12, magnitudes 1e-6…1e6).
//!
//! Every call runs under a wall-clock guard (a worker thread, or a killed
//! child process): a panic, a hang or a slow input is a finding. The default
//! run is short; the `#[ignore]`d `*_long` tests run many more inputs.
//! Crashing inputs found are kept in fuzz/regressions/ and replayed by
//! `regressions_replay`.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// xorshift64*: a tiny seeded generator (no dev-dependency needed).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Signed coefficient 10^U(−6, 6), sometimes exactly 0.
    fn coeff(&mut self) -> f64 {
        if self.below(12) == 0 {
            return 0.0;
        }
        let s = if self.below(2) == 0 { 1.0 } else { -1.0 };
        s * 10f64.powf(-6.0 + 12.0 * self.unit())
    }
}

/// Run `f` on a worker thread; Err with a description on panic or when it exceeds `limit`.
fn guarded<T: Send + 'static>(limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> Result<T, String> {
    let (tx, rx) = mpsc::channel();
    let h = std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(limit) {
        Ok(Ok(v)) => {
            let _ = h.join();
            Ok(v)
        }
        Ok(Err(p)) => Err(format!(
            "panicked: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or(p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )),
        // The worker is left running (it cannot be stopped); the test fails anyway.
        Err(_) => Err(format!("no result within {limit:?} (hang)")),
    }
}

// ---------------------------------------------------------------- (c) kernels

fn random_loop(r: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let nd = 1 + r.below(13);
    let nn = 1 + r.below(nd);
    let den = (0..nd).map(|_| r.coeff()).collect();
    let num = (0..nn).map(|_| r.coeff()).collect();
    (num, den)
}

fn kernels(num: Vec<f64>, den: Vec<f64>) {
    let Ok(l) = plant::TransferFunction::new(&num, &den) else { return };
    let _ = plant::closed_loop(&l);
    let _ = plant::margins(&l);
    if let Ok(t) = l.unity_feedback() {
        if t.is_proper() {
            let _ = plant::step_info(&t);
        }
    }
    if l.is_proper() {
        let _ = plant::step_info(&l);
    }
}

fn fuzz_kernels(seed: u64, n: usize, limit: Duration) {
    let mut r = Rng(seed);
    let start = Instant::now();
    let mut findings = Vec::new();
    let mut slowest = (Duration::ZERO, String::new());
    for _ in 0..n {
        let (num, den) = random_loop(&mut r);
        let t0 = Instant::now();
        let input = format!("num {num:?} den {den:?}");
        if let Err(e) = guarded(limit, move || kernels(num, den)) {
            findings.push(format!("{input}: {e}"));
            if findings.len() >= 5 {
                break;
            }
        }
        if t0.elapsed() > slowest.0 {
            slowest = (t0.elapsed(), input);
        }
    }
    eprintln!("kernels: {n} inputs in {:.1?}; slowest {:.1?} for {}", start.elapsed(), slowest.0, slowest.1);
    assert!(findings.is_empty(), "{} finding(s):\n  {}", findings.len(), findings.join("\n  "));
}

#[test]
fn fuzz_kernels_short() {
    fuzz_kernels(0x5eed_0001, 1500, Duration::from_secs(10));
}

#[test]
#[ignore = "long run (≈ 5 min): cargo test --release --test end_to_end hardening_fuzz -- --ignored"]
fn fuzz_kernels_long() {
    fuzz_kernels(0x5eed_1001, 200_000, Duration::from_secs(20));
}

// ---------------------------------------------------------------- (a) design file parser

const KEYS: &[&str] = &[
    "type",
    "ja_kg_m2",
    "jm_kg_m2",
    "g_m_s2",
    "l_m",
    "mass_kg",
    "k_nm_per_rad",
    "link_damping_nms_per_rad",
    "motor_damping_nms_per_rad",
    "torque_limit_nm",
    "num",
    "den",
    "k_range",
    "plants",
    "gain_margin_db",
    "phase_margin_deg",
    "max_settling_time_s",
    "max_overshoot_pct",
    "max_ms",
    "structure",
    "objective",
    "convex_warm_start",
    "seed",
    "particles",
    "iterations",
    "from",
    "to",
    "points",
    "bogus",
];
const TABLES: &[&str] =
    &["[plant]", "[models]", "[requirements]", "[design]", "[design.search]", "[[models.plants]]", "[x]"];
const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0.0",
    "-1.0",
    "1e308",
    "-0",
    "31",
    "\"pid2\"",
    "\"flexible_joint\"",
    "\"transfer_function\"",
    "[]",
    "[1.0]",
    "[0.0, 0.0]",
    "[1.0, 2.0, 1.0]",
    "[nan]",
    "true",
    "{ from = 1.0, to = 2.0, points = 3 }",
    "{ num = [1.0], den = [1.0, 1.0] }",
    "\"",
    "[1.0,",
    "18446744073709551616",
    "1979-05-27",
    "'x'",
];

fn random_toml(r: &mut Rng) -> String {
    let mut s = String::new();
    for _ in 0..r.below(12) {
        match r.below(6) {
            0 => s += TABLES[r.below(TABLES.len())],
            1 => {
                // Raw bytes, mostly printable.
                for _ in 0..r.below(8) {
                    s.push(char::from_u32(32 + r.below(95) as u32).unwrap());
                }
            }
            _ => {
                s += KEYS[r.below(KEYS.len())];
                s += " = ";
                s += VALUES[r.below(VALUES.len())];
            }
        }
        s.push('\n');
    }
    s
}

fn design_file(text: String) {
    let Ok(file) = toml::from_str::<design::DesignFile>(&text) else { return };
    let _ = file.requirements.validate();
    if let Ok(models) = file.models.expand(&file.plant) {
        for m in models.iter().take(8) {
            let _ = m.tf.poles();
        }
    }
    let _ = file.plant.transfer_function();
}

fn fuzz_design_files(seed: u64, n: usize) {
    let mut r = Rng(seed);
    let start = Instant::now();
    let mut parsed = 0;
    let mut findings = Vec::new();
    for _ in 0..n {
        let text = random_toml(&mut r);
        if toml::from_str::<design::DesignFile>(&text).is_ok() {
            parsed += 1;
        }
        let t = text.clone();
        if let Err(e) = guarded(Duration::from_secs(10), move || design_file(t)) {
            findings.push(format!("{text:?}: {e}"));
        }
    }
    eprintln!("design files: {n} inputs ({parsed} parsed) in {:.1?}", start.elapsed());
    assert!(findings.is_empty(), "{} finding(s):\n  {}", findings.len(), findings.join("\n  "));
}

#[test]
fn fuzz_design_files_short() {
    fuzz_design_files(0x5eed_0002, 3000);
}

#[test]
#[ignore = "long run (≈ 2 min): cargo test --release --test end_to_end hardening_fuzz -- --ignored"]
fn fuzz_design_files_long() {
    fuzz_design_files(0x5eed_1002, 300_000);
}

// ---------------------------------------------------------------- (b) coefficients through the binary

use crate::support::BIN;

/// Run `flexloop analyze --num N --den D`; Err describing a non-clean outcome.
fn analyze_cli(num: &str, den: &str, limit: Duration) -> Result<(), String> {
    let start = Instant::now();
    let mut child = Command::new(BIN)
        .args(["analyze", "--num", num, "--den", den, "--json"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = child.stderr.take().unwrap();
    let te = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("hang (> {limit:?})"));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let stderr = te.join().unwrap();
    match status.code() {
        Some(0) => Ok(()),
        Some(101) | None => Err(format!("exit {:?}: {stderr:?}", status.code())),
        Some(_)
            if stderr.lines().count() == 1
                && stderr.starts_with("flexloop: ")
                && !stderr.contains("panicked") =>
        {
            Ok(())
        }
        Some(c) => Err(format!("exit {c}, stderr not one clean line: {stderr:?}")),
    }
}

fn random_coeff_text(r: &mut Rng) -> String {
    const TOK: &[&str] = &[
        "0", "-0", "1", "-1", "1e-6", "1e6", "2.5", ".5", "5.", "1e", "--1", "+1", "nan", "inf", "x", "1_0",
        "١",
    ];
    let n = r.below(8);
    let sep = [" ", ",", ", ", "\t", ",,"][r.below(5)];
    let mut toks: Vec<String> =
        (0..n)
            .map(|_| {
                if r.below(3) == 0 {
                    TOK[r.below(TOK.len())].to_string()
                } else {
                    format!("{:e}", r.coeff())
                }
            })
            .collect();
    if r.below(10) == 0 {
        toks.insert(0, "[".into());
        toks.push("]".into());
    }
    toks.join(sep)
}

fn fuzz_cli_coefficients(seed: u64, n: usize) {
    let mut r = Rng(seed);
    let start = Instant::now();
    let mut findings = Vec::new();
    for _ in 0..n {
        let (num, den) = (random_coeff_text(&mut r), random_coeff_text(&mut r));
        if let Err(e) = analyze_cli(&num, &den, Duration::from_secs(20)) {
            findings.push(format!("--num {num:?} --den {den:?}: {e}"));
        }
    }
    eprintln!("cli coefficients: {n} runs in {:.1?}", start.elapsed());
    assert!(findings.is_empty(), "{} finding(s):\n  {}", findings.len(), findings.join("\n  "));
}

#[test]
fn fuzz_cli_coefficients_short() {
    fuzz_cli_coefficients(0x5eed_0003, 150);
}

#[test]
#[ignore = "long run (≈ 5 min): cargo test --release --test end_to_end hardening_fuzz -- --ignored"]
fn fuzz_cli_coefficients_long() {
    fuzz_cli_coefficients(0x5eed_1003, 5000);
}

// ---------------------------------------------------------------- regressions

/// Replays every fuzz/regressions/*.txt file: a line `num: …`, a line `den: …`
/// (coefficient lists), run through the kernels under the guard. Files named
/// `bug-*` are known open bugs and are only replayed by `regressions_replay_bugs`.
fn replay(bugs: bool) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut bad = Vec::new();
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if !name.ends_with(".txt") || name.starts_with("bug-") != bugs {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let field = |k: &str| -> Vec<f64> {
            let line = text.lines().find(|l| l.starts_with(k)).unwrap_or_else(|| panic!("{name}: no {k}"));
            line[k.len()..].split([',', ' ']).filter(|t| !t.is_empty()).map(|t| t.parse().unwrap()).collect()
        };
        let (num, den) = (field("num:"), field("den:"));
        n += 1;
        if let Err(e) = guarded(Duration::from_secs(15), move || kernels(num, den)) {
            bad.push(format!("{name}: {e}"));
        }
    }
    assert!(n > 0 || !bugs);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn regressions_replay() {
    replay(false);
}

#[test]
fn regressions_replay_bugs() {
    replay(true);
}
