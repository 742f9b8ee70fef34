//! Issue 24, "done when": every catalog structure (a family such as
//! `tf<m>/<n>` by its example, `tf3/3`) and every series `a+b` of
//! two catalog structures goes through the real `flexloop design` and then
//! through every command that reads a result — `compare`, `report`, `export`
//! in every `--format` (`c` with a sample time), `certify` and `sweep` — on
//! the RESULT.json it wrote. (The bug that asked for it: `pid2z+notch`
//! designed and certified, then every one of those commands exited 2 on its
//! result, because derived values written among the parameters were read
//! back by position.)
//!
//! The design is the paper's arm at k = 31 N·m/rad alone, the default
//! requirements (integral action only where the structure has it) and a tiny
//! search: the point is the round trip, not a good controller, and a design
//! that ends uncertified still writes its result (exit 3).
//!
//! The exit-code contract asserted (crates/cli/src/main.rs): 2 is bad input,
//! never right for a result `design` wrote; 3 is "specification not met",
//! allowed only where a command documents it — `design` (result written),
//! `export --ts` (sampled loop fails, output written), `certify` (not proved)
//! — and `compare`, `report`, `sweep` and `export` without `--ts` exit 0. A
//! series of two parts that both carry a gain is refused by `design` with
//! exit 2 and a one-line message, and writes nothing.
//!
//! Every command must also end within [`COMMAND_LIMIT`] (`certify` of a
//! result with lightly damped notch zeros is the slowest, bounded by the box
//! proof's work budget to about 30 s).
//!
//! The default run designs every structure and a covering set of pairs
//! ([`covering_pairs`]: each structure first and second at least once) and
//! checks every refused pair, ~10–20 s on 2 cores; the `#[ignore]`d test runs
//! all 210 (about a minute on 2 cores).

use crate::support::{flexloop, scratch, BIN};
use design::structure::{structure_examples, structure_from_name, LoopGain, Scale};
use std::io::Read;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Relative agreement of coefficients read back (JSON prints every digit).
const REL_TOL: f64 = 1e-12;

/// The catalog's structure names, in catalog order, a family (`tf<m>/<n>`)
/// by its example (`tf3/3`).
fn catalog() -> Vec<&'static str> {
    structure_examples()
}

/// The catalog's structures on one measured signal, the ones a series
/// combines (a structure on several, pid2-dual, is used alone).
fn combinable() -> Vec<&'static str> {
    catalog().into_iter().filter(|n| channels(n) == 1).collect()
}

/// Every ordered pair `a+b` of catalog names.
fn all_pairs() -> Vec<String> {
    let c = catalog();
    c.iter().flat_map(|a| c.iter().map(move |b| format!("{a}+{b}"))).collect()
}

fn unit() -> Scale {
    Scale::new(1.0, 1.0).unwrap()
}

/// True for a series the design file reader refuses: two parts that both
/// carry a loop gain (the PID family, `tf<m>/<n>`), or a part on several
/// measured signals (pid2-dual), which combines with nothing.
fn refused(name: &str) -> bool {
    let parts: Vec<_> = name.split('+').map(|p| structure_from_name(p, &unit()).unwrap()).collect();
    let carriers = parts.iter().filter(|s| s.loop_gain() == LoopGain::Carries).count();
    carriers > 1 || (parts.len() > 1 && parts.iter().any(|s| s.channels() > 1))
}

/// Measured signals of the structure `name` (a refused series: 1).
fn channels(name: &str) -> usize {
    structure_from_name(name, &unit()).map_or(1, |s| s.channels())
}

/// The accepted pairs, chosen deterministically so that every structure on
/// one signal is the first part of one and the second part of one: for each structure in
/// catalog order, the first accepted `x+y` (y after x, cyclically) whose y
/// is not yet a second part (else the first accepted one at all), then the
/// same for second parts still missing. Sixteen pairs today.
fn covering_pairs() -> Vec<String> {
    let c = combinable();
    let n = c.len();
    let mut chosen: Vec<(usize, usize)> = Vec::new();
    let ok = |i: usize, j: usize| !refused(&format!("{}+{}", c[i], c[j]));
    for i in 0..n {
        if chosen.iter().any(|&(a, _)| a == i) {
            continue;
        }
        let cands: Vec<usize> = (1..=n).map(|d| (i + d) % n).filter(|&j| ok(i, j)).collect();
        let fresh = cands.iter().copied().find(|&j| !chosen.iter().any(|&(_, b)| b == j));
        let j = fresh.or(cands.first().copied()).expect("every structure combines with some other");
        chosen.push((i, j));
    }
    for j in 0..n {
        if chosen.iter().any(|&(_, b)| b == j) {
            continue;
        }
        let i =
            (1..=n).map(|d| (j + n - d) % n).find(|&i| ok(i, j)).expect("a first part for every structure");
        chosen.push((i, j));
    }
    chosen.into_iter().map(|(i, j)| format!("{}+{}", c[i], c[j])).collect()
}

/// The design file: the paper's arm at k = 31 alone, default margins,
/// integral action when `structure` has it, a search of a few hundred
/// evaluations on one thread.
fn design_file(structure: &str) -> String {
    // A refused series has no structure to ask; the refusal comes first.
    let integral = structure_from_name(structure, &unit()).map_or(true, |s| s.has_integrator());
    // A controller on two signals needs the motor encoder too.
    let sensors = if channels(structure) == 2 { "sensors = [\"link\", \"motor\"]" } else { "" };
    format!(
        r#"
[plant]
type = "flexible_joint"
ja_kg_m2 = 0.03
jm_kg_m2 = 0.004
g_m_s2 = 9.81
l_m = 0.135
mass_kg = 0.6
k_nm_per_rad = 31.0
{sensors}

[requirements]
zero_steady_state_error = {integral}

[design]
structure = "{structure}"
convex_warm_start = false

[design.search]
seed = 1
particles = 6
iterations = 3
local_iterations = 20
local_starts = 1
swarms = 1
local_restarts = 0
restart_best = 0
hops = 0
parallel = false
"#
    )
}

fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The `--format` values `flexloop export --help` offers.
fn export_formats() -> Vec<String> {
    let o = flexloop(&["export", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout).into_owned();
    let at = help.find("[possible values: ").expect("export --help lists the formats") + 18;
    let list = &help[at..at + help[at..].find(']').unwrap()];
    list.split(',').map(|s| s.trim().to_string()).collect()
}

fn floats(v: &serde_json::Value, what: &str) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{what}: not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("{what}: not a number: {x}")))
        .collect()
}

/// `got` equals `want` to [`REL_TOL`] of the largest coefficient.
fn close(got: &[f64], want: &[f64]) -> bool {
    let scale = want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() <= REL_TOL * scale)
}

/// Longest any one command may take: every one takes well under a second
/// on these results; a command still running then is killed and reported.
const COMMAND_LIMIT: Duration = Duration::from_secs(120);

/// `flexloop args` with its output, killed after [`COMMAND_LIMIT`].
fn flexloop_limited(args: &[&str]) -> Result<Output, String> {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn flexloop");
    let pipe = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let (out, err) =
        (pipe(Box::new(child.stdout.take().unwrap())), pipe(Box::new(child.stderr.take().unwrap())));
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if start.elapsed() > COMMAND_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!(
                "`flexloop {}` still running after {COMMAND_LIMIT:?}: killed",
                args.join(" ")
            ));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Ok(Output { status, stdout: out.join().unwrap(), stderr: err.join().unwrap() })
}

/// Run `flexloop args`; `Err` describing it unless it exited with one of
/// `codes` within [`COMMAND_LIMIT`] and printed no internal error (a panic).
fn run(args: &[&str], codes: &[i32]) -> Result<Output, String> {
    let o = flexloop_limited(args)?;
    let err = String::from_utf8_lossy(&o.stderr);
    if err.contains("internal error") || !o.status.code().is_some_and(|c| codes.contains(&c)) {
        return Err(format!(
            "`flexloop {}` exited {:?} (expected {codes:?})\n{}",
            args.join(" "),
            o.status.code(),
            text(&o)
        ));
    }
    Ok(o)
}

/// A command allowed to exit 3 must say why on stderr: one line, the
/// specification not met (export) or the proof's summary (certify).
fn exit3_says_why(o: &Output, args: &[&str], needle: &str) -> Result<(), String> {
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() == Some(3) && !(err.lines().count() == 1 && err.contains(needle)) {
        return Err(format!(
            "`flexloop {}` exited 3 without one line naming {needle:?}\n{}",
            args.join(" "),
            text(o)
        ));
    }
    Ok(())
}

/// The refused series `name`: `design` exits 2 with one line naming the
/// structure key and both gain-carrying parts, and writes no result.
fn refusal(dir: &Path, name: &str) -> Result<(), String> {
    let toml = dir.join("design.toml");
    std::fs::write(&toml, design_file(name)).unwrap();
    let result = dir.join("RESULT.json");
    let args = ["design", toml.to_str().unwrap(), "--out", result.to_str().unwrap()];
    let o = run(&args, &[2])?;
    let err = String::from_utf8_lossy(&o.stderr);
    let (a, b) = name.split_once('+').unwrap();
    let names_parts = err.contains(&format!("parts '{a}' and '{b}' both carry a gain"))
        || [a, b].iter().any(|p| {
            channels(p) > 1 && err.contains(&format!("'{p}' feeds back {} measured signals", channels(p)))
        });
    if err.lines().count() != 1 || !err.contains("design.structure") || !names_parts || result.exists() {
        return Err(format!("`flexloop {}`: not a clean refusal\n{}", args.join(" "), text(&o)));
    }
    Ok(())
}

/// `design` on `name`, then every command on the RESULT.json it wrote.
fn round_trip(dir: &Path, name: &str, formats: &[String]) -> Result<(), String> {
    let toml = dir.join("design.toml");
    std::fs::write(&toml, design_file(name)).unwrap();
    let result = dir.join("RESULT.json");
    let r = result.to_str().unwrap();
    let args = ["design", toml.to_str().unwrap(), "--out", r];
    let o = run(&args, &[0, 3])?;
    if !result.exists() {
        return Err(format!("`flexloop {}` wrote no result\n{}", args.join(" "), text(&o)));
    }
    if o.status.code() == Some(3) {
        exit3_says_why(&o, &args, "specification not met")?;
    }
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap())
        .map_err(|e| format!("{r}: not JSON: {e}"))?;
    if written["structure"] != name || written["certified"] != (o.status.code() == Some(0)) {
        return Err(format!(
            "{r}: structure {} certified {} after exit {:?}",
            written["structure"],
            written["certified"],
            o.status.code()
        ));
    }
    let (num, den) =
        (floats(&written["controller"]["num"], "num"), floats(&written["controller"]["den"], "den"));

    // The library reads the parameters back by name into the same controller.
    let file = design::result_file::ResultFile::from_json(&std::fs::read_to_string(&result).unwrap())
        .map_err(|e| format!("{r}: ResultFile::from_json: {e}"))?;
    let stored = file
        .stored_parameters()
        .map_err(|e| format!("{r}: stored_parameters: {e}"))?
        .ok_or_else(|| format!("{r}: the parameters do not name every parameter of {name}"))?;
    let k = stored.structure.controller(&stored.values).map_err(|e| format!("{r}: rebuild: {e}"))?;
    let c = k.feedback()[0].clone();
    if !close(c.num().coeffs(), &num) || !close(c.den().coeffs(), &den) {
        return Err(format!(
            "{r}: parameters rebuild {:?}/{:?}, written {num:?}/{den:?}",
            c.num().coeffs(),
            c.den().coeffs()
        ));
    }
    // A controller on two signals: its motor channel too.
    if let Some(m) = k.feedback().get(1) {
        let motor = &written["controller"]["motor"];
        let (mn, md) = (floats(&motor["num"], "motor.num"), floats(&motor["den"], "motor.den"));
        if !close(m.num().coeffs(), &mn) || !close(m.den().coeffs(), &md) {
            return Err(format!("{r}: parameters rebuild the motor channel {m}, written {mn:?}/{md:?}"));
        }
    }

    run(&["compare", r], &[0])?;
    run(&["compare", r, "--json"], &[0])?;
    let report_dir = dir.join("report");
    let o = run(&["report", r, "--out", report_dir.to_str().unwrap()], &[0])?;
    if !report_dir.join(report::HTML_FILE).is_file() {
        return Err(format!("report: {} not written\n{}", report_dir.display(), text(&o)));
    }

    // A sample time the controller and plant can take: a tenth of the
    // Nyquist limit π/ω_max (what export's own refusal recommends), at most
    // 1 ms; when that is too small for accurate coefficients (slow poles or
    // zeros near z = 1), the smallest one export itself suggests — which it
    // must then accept.
    let plants = [("k=31".to_string(), file.plant_tfs()[0].clone())];
    let mut ts_max = f64::INFINITY;
    for ch in k.feedback() {
        let (t, _, _) = plant::sampled::max_sample_time(ch, &plants).map_err(|e| format!("{r}: {e}"))?;
        ts_max = ts_max.min(t);
    }
    let mut ts = format!("{:e}", (ts_max / 10.0).min(1e-3));
    let args = ["export", r, "--format", "json", "--ts", &ts];
    let o = run(&args, &[0, 2, 3])?;
    if o.status.code() == Some(2) {
        let err = String::from_utf8_lossy(&o.stderr);
        let suggested = err
            .split_once("use --ts ≥ ")
            .and_then(|(_, t)| t.split_once(" s"))
            .map(|(t, _)| t.to_string())
            .filter(|t| t.parse::<f64>().is_ok_and(|v| v <= ts_max));
        match suggested {
            Some(t) => ts = t,
            None => {
                return Err(format!(
                    "`flexloop {}` refused, suggesting no --ts\n{}",
                    args.join(" "),
                    text(&o)
                ))
            }
        }
        let args = ["export", r, "--format", "json", "--ts", &ts];
        let o = run(&args, &[0, 3])?;
        exit3_says_why(&o, &args, "specification not met")?;
    } else {
        exit3_says_why(&o, &args, "specification not met")?;
    }
    for f in formats {
        let out = dir.join(format!("export.{f}"));
        let o = if f == "c" || f == "rust" || f == "cmsis" {
            let args = ["export", r, "--format", f.as_str(), "--ts", &ts, "--out", out.to_str().unwrap()];
            let o = run(&args, &[0, 3])?;
            exit3_says_why(&o, &args, "specification not met")?;
            if !out.is_file() {
                return Err(format!("`flexloop {}` wrote nothing\n{}", args.join(" "), text(&o)));
            }
            o
        } else {
            run(&["export", r, "--format", f], &[0])?
        };
        if f == "json" {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout)
                .map_err(|e| format!("export --format json: not JSON: {e}"))?;
            let (en, ed) = (
                floats(&v["controller"]["num"], "export num"),
                floats(&v["controller"]["den"], "export den"),
            );
            if !close(&en, &num) || !close(&ed, &den) {
                return Err(format!(
                    "export --format json: controller {en:?}/{ed:?}, result {num:?}/{den:?}"
                ));
            }
            if v["parameters"] != written["parameters"] {
                return Err(format!(
                    "export --format json: parameters {} vs result {}",
                    v["parameters"], written["parameters"]
                ));
            }
        }
    }
    let o = run(&["certify", r], &[0, 3])?;
    exit3_says_why(&o, &["certify", r], "")?;
    run(&["sweep", r, "--points", "5"], &[0])?;
    Ok(())
}

/// Run every case of `names` (a structure or a series) on `threads` workers;
/// panics listing every failure.
fn run_cases(tag: &str, names: &[String]) {
    let root = scratch(tag);
    let formats = export_formats();
    assert!(formats.len() >= 5 && formats.iter().any(|f| f == "c"), "{formats:?}");
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).clamp(1, 4);
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(name) = names.get(i) else { break };
                let dir = root.join(name.replace(['+', '/'], "_"));
                std::fs::create_dir_all(&dir).unwrap();
                let t = Instant::now();
                let r = if refused(name) { refusal(&dir, name) } else { round_trip(&dir, name, &formats) };
                println!(
                    "{name}: {} ({:.1} s)",
                    if r.is_ok() { "ok" } else { "FAILED" },
                    t.elapsed().as_secs_f64()
                );
                if let Err(e) = r {
                    failures.lock().unwrap().push(format!("{name}: {e}"));
                }
            });
        }
    });
    println!("{} cases in {:.1} s on {threads} threads", names.len(), start.elapsed().as_secs_f64());
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n\n{}",
        failures.len(),
        names.len(),
        failures.join("\n\n")
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn covering_pairs_put_every_structure_first_and_second() {
    let pairs = covering_pairs();
    for s in combinable() {
        assert!(pairs.iter().any(|p| p.split_once('+').unwrap().0 == s), "{s} never first: {pairs:?}");
        assert!(pairs.iter().any(|p| p.split_once('+').unwrap().1 == s), "{s} never second: {pairs:?}");
    }
    assert!(pairs.iter().all(|p| !refused(p)), "{pairs:?}");
}

#[test]
fn every_structure_and_a_covering_set_of_pairs_round_trip_through_every_command() {
    let mut names: Vec<String> = catalog().into_iter().map(String::from).collect();
    names.extend(covering_pairs());
    // Every refused pair: each is refused before any search, in milliseconds.
    names.extend(all_pairs().into_iter().filter(|p| refused(p)));
    run_cases("catalog-round-trip", &names);
}

#[test]
#[ignore = "exhaustive: 240 designs (15 structures, 225 series; 93 refused) × 11 commands, ~1 min on 2 cores: cargo test --test end_to_end catalog_round_trip -- --ignored"]
fn every_structure_and_every_series_of_two_round_trip_through_every_command() {
    let mut names: Vec<String> = catalog().into_iter().map(String::from).collect();
    names.extend(all_pairs());
    run_cases("catalog-round-trip-all", &names);
}
