//! flexloop side of the python-control comparison (benches/compare/compare.py
//! does the same work): margins over all crossings and step metrics on the
//! same 4th-, 8th-, 10th- and 12th-order loops, on the plant crate's lightly
//! damped 10th-order bench loop and on the paper's arm with a PID2
//! controller, best and median seconds per call of 15 runs; the optimizer's
//! cost function; the complete PID2 design for k = 31 and for the six
//! stiffness values. Reads the
//! python figures (FLEXLOOP_PY_JSON, default benches/compare/python-results.json)
//! and prints the ratios; re-checks python's differential-evolution designs with
//! flexloop's exact evaluation. Not a criterion bench: one table, run by
//! `bash benches/compare/run.sh`.

use design::config::DesignFile;
use design::evaluate::{certify, evaluate, Mode};
use design::model_set::{ModelSetSpec, PAPER_K_VALUES_NM_PER_RAD};
use design::spec::{Objective, Requirements};
use plant::FlexibleJoint;
use plant::{Poly, TransferFunction};
use std::hint::black_box;
use std::time::Instant;

// Identical definitions in compare.py.
const MODE_W: [f64; 5] = [2.0, 5.0, 11.0, 23.0, 47.0];
const MODE_ZETA: f64 = 0.05;
const PID: (f64, f64, f64, f64) = (0.2, 0.1, 0.01, 0.01); // kp, ki, kd, tau
const PID2_K31: [f64; 5] =
    [0.013871943516996152, 2.955570378225251, 0.12835291331983378, 41.451097430455235, 1.0543816202157892];

fn mode_loop(order: usize) -> TransferFunction {
    let (kp, ki, kd, tau) = PID;
    let mut num = Poly::from_coeffs(vec![kd, kp, ki]);
    let mut den = Poly::from_coeffs(vec![tau, 1.0, 0.0]);
    for &w in &MODE_W[..(order - 2) / 2] {
        num = num.mul(&Poly::from_coeffs(vec![w * w]));
        den = den.mul(&Poly::from_coeffs(vec![1.0, 2.0 * MODE_ZETA * w, w * w]));
    }
    TransferFunction::from_polys(num, den).unwrap()
}

/// The plant crate's 10th-order bench loop (crates/plant/benches/margins.rs):
/// 2/(s(s + 1)) times modes at 20, 35, 60, 100 rad/s with ζ 0.02, 0.01, 0.03, 0.05.
fn light_tenth_order() -> TransferFunction {
    let mut den = Poly::from_coeffs(vec![1.0, 1.0, 0.0]);
    for (w, z) in [(20.0, 0.02), (35.0, 0.01), (60.0, 0.03), (100.0, 0.05)] {
        den = den.mul(&Poly::from_coeffs(vec![1.0 / (w * w), 2.0 * z / w, 1.0]));
    }
    TransferFunction::from_polys(Poly::from_coeffs(vec![2.0]), den).unwrap()
}

fn pid2(p: &[f64; 5]) -> TransferFunction {
    let [kp, ki, kd, wf, zf] = *p;
    let g = wf * wf;
    TransferFunction::new(&[kd * g, kp * g, ki * g], &[1.0, 2.0 * zf * wf, wf * wf, 0.0]).unwrap()
}

fn arm(k: f64) -> TransferFunction {
    FlexibleJoint::default().with_stiffness(k).transfer_function().unwrap()
}

/// (best, median) seconds per call over 15 runs, each long enough (≥ ~0.1 s)
/// to time. The best is the figure compared, as on the python side: other
/// processes only ever add time, so the minimum is the reproducible figure on
/// a shared machine; the median shows the spread.
fn time_per_call(mut f: impl FnMut()) -> (f64, f64) {
    let mut n = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        if t.elapsed().as_secs_f64() >= 0.1 || n >= 1 << 20 {
            break;
        }
        n *= 2;
    }
    let mut v: Vec<f64> = (0..15)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..n {
                f();
            }
            t.elapsed().as_secs_f64() / n as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    (v[0], v[7])
}

/// The values the GM and PM requirements bound (worst distance from 0 dB,
/// smallest |PM|), as the acceptance rule computes them.
fn worst_gm_pm(l: &TransferFunction) -> (Option<f64>, Option<f64>) {
    let m = plant::margins(l).unwrap();
    (design::evaluate::worst_gain_margin_distance_db(&m), design::evaluate::worst_phase_margin_deg(&m))
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("inf".into(), |v| format!("{v:.3}"))
}

fn main() {
    let py_path = std::env::var("FLEXLOOP_PY_JSON").unwrap_or_else(|_| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../benches/compare/python-results.json").into()
    });
    let py: Option<serde_json::Value> =
        std::fs::read_to_string(&py_path).ok().and_then(|t| serde_json::from_str(&t).ok());
    if py.is_none() {
        println!("(no python figures at {py_path}: run benches/compare/compare.py first for ratios)");
    }
    // python's (best, median); files written before the best was recorded
    // hold the median alone, under "ops".
    let py_op = |name: &str| {
        let p = py.as_ref()?;
        let best = p["ops"][name].as_f64()?;
        Some((best, p["ops_median"][name].as_f64().unwrap_or(best)))
    };
    let threads = rayon::current_num_threads();
    println!(
        "flexloop vs python-control — best (median) time per call of 15 runs ({threads} rayon threads for the designs)"
    );
    println!("{:<32} {:>20} {:>20} {:>16}", "operation", "flexloop", "python", "py/flexloop");
    let row = |label: String, key: &str, (t, tm): (f64, f64)| {
        let p = py_op(key);
        println!(
            "{:<32} {:>9.4} ({:.4}) ms {:>20} {:>16}",
            label,
            1e3 * t,
            1e3 * tm,
            p.map_or("—".into(), |(p, pm)| format!("{:.4} ({:.4}) ms", 1e3 * p, 1e3 * pm)),
            p.map_or("—".into(), |(p, pm)| format!("{:.1}× ({:.1}×)", p / t, pm / tm))
        );
    };

    let mut loops: Vec<(String, TransferFunction)> =
        [4, 8, 10, 12].iter().map(|&n| (format!("order{n}"), mode_loop(n))).collect();
    loops.push(("light10".into(), light_tenth_order()));
    loops.push(("paper_pid2_k31".into(), pid2(&PID2_K31).series(&arm(31.0))));
    let mut values = Vec::new();
    let ms_only = plant::MarginOptions { peaks: plant::MarginPeaks::Ms, ..Default::default() };
    for (name, l) in &loops {
        let t = l.unity_feedback().unwrap();
        let key = format!("margins/{name}");
        row(key.clone(), &key, time_per_call(|| drop(black_box(plant::margins(black_box(l))))));
        // Like for like: the quantities python-control's stability_margins returns (crossings, delay
        // margins, Ms) plus stability; ratio against the same python timing.
        row(
            format!("  same quantities/{name}"),
            &key,
            time_per_call(|| drop(black_box(plant::margins_opts(black_box(l), &ms_only)))),
        );
        let key = format!("step_info/{name}");
        row(key.clone(), &key, time_per_call(|| drop(black_box(plant::step_info(black_box(&t))))));
        let (gm, pm) = worst_gm_pm(l);
        let info = plant::step_info(&t).unwrap();
        values.push((name.clone(), l.order(), gm, pm, info.settling_time_s, info.overshoot_pct));
    }
    let c31 = pid2(&PID2_K31);
    let req = Requirements::default();
    let six: Vec<TransferFunction> = PAPER_K_VALUES_NM_PER_RAD.iter().map(|&k| arm(k)).collect();
    let one = vec![arm(31.0)];
    for (name, plants) in [("design_cost/k31", &one), ("design_cost/six_k", &six)] {
        row(
            name.into(),
            name,
            time_per_call(|| {
                for g in plants.iter() {
                    drop(black_box(evaluate(&c31, g, &req, Objective::SettlingTime, Mode::Search)));
                }
            }),
        );
    }

    println!();
    println!(
        "values (flexloop exact | python-control), worst GM distance from 0 dB, smallest |PM|, 2 % settling:"
    );
    for (name, order, gm, pm, ts, os) in &values {
        let pv = py.as_ref().map(|p| &p["values"][name]);
        let pyv = |k: &str| pv.and_then(|v| v[k].as_f64()).map_or("—".into(), |v| format!("{v:.4}"));
        println!(
            "  {name:<16} order {order:>2}: GM {} | {} dB, PM {} | {} °, Ts {} | {} s, OS {} | {} %",
            fmt(*gm),
            pyv("worst_gm_db"),
            fmt(*pm),
            pyv("worst_pm_deg"),
            ts.map_or("inf".into(), |v| format!("{v:.4}")),
            pyv("settling_s"),
            fmt(*os),
            pyv("overshoot_pct"),
        );
    }

    println!();
    println!(
        "complete PID2 design (flexloop: default search settings, {threads} threads; python: DE, 1 worker)"
    );
    println!(
        "{:<8} {:>10} {:>8} {:>12} {:>10} | {:>10} {:>8} {:>12} {:>11} {:>10}",
        "models",
        "flexloop s",
        "evals",
        "worst Ts s",
        "certified",
        "python s",
        "evals",
        "worst Ts s",
        "py/flexloop",
        "py exact"
    );
    for (label, models) in [("k31", ModelSetSpec::default()), ("six_k", ModelSetSpec::paper())] {
        let mut f = DesignFile::paper_six_k();
        f.models = models;
        f.design.structure = "pid2".into();
        let t = Instant::now();
        let r = design::run(&f).expect("design");
        let wall = t.elapsed().as_secs_f64();
        let d = py.as_ref().map(|p| &p["designs"][label]).filter(|d| !d.is_null());
        // Re-check python's design with flexloop's exact evaluation.
        let exact = d.map(|d| {
            let p = &d["params"];
            let x = ["kp", "ki", "kd", "wf", "zf"].map(|k| p[k].as_f64().unwrap());
            let plants: Vec<TransferFunction> =
                f.models.expand(&f.plant).unwrap().into_iter().map(|m| m.tf).collect();
            let cert = certify(&pid2(&x), &plants, &req, Objective::SettlingTime).unwrap();
            let worst =
                cert.models.iter().map(|m| m.settling_time_s.unwrap_or(f64::INFINITY)).fold(0.0, f64::max);
            format!("{}{:.3} s", if cert.certified { "✓ " } else { "✗ " }, worst)
        });
        let num = |k: &str| d.and_then(|d| d[k].as_f64());
        println!(
            "{:<8} {:>10.2} {:>8} {:>12.4} {:>10} | {:>10} {:>8} {:>12} {:>11} {:>10}",
            label,
            wall,
            r.optimizer.evaluations,
            r.worst_objective.unwrap_or(f64::INFINITY),
            r.certified,
            num("wall_s").map_or("—".into(), |v| format!("{v:.1}")),
            num("evaluations").map_or("—".into(), |v| format!("{v:.0}")),
            num("worst_settling_s").map_or("—".into(), |v| format!("{v:.4}")),
            num("wall_s").map_or("—".into(), |v| format!("{:.1}×", v / wall)),
            exact.unwrap_or("—".into())
        );
    }
    println!("(py exact: python's DE design re-checked by flexloop — ✓ certified GM ≥ 20 dB, PM ≥ 40° on every model — and its exact worst settling)");
}
