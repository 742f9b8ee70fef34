//! `flexloop report` end to end: a result from a fast `flexloop design` run,
//! then the report directory — files present, SVGs well formed with plotted
//! paths, PNGs decodable and not blank, the HTML self-contained (every plot
//! inline, no URL, script or external font) — and, where Debian's `chromium`
//! is installed, a headless screenshot of the page that is not blank.

use crate::support::{flexloop, scratch, skip};

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PLOTS: [&str; 5] = ["bode", "step", "nyquist", "pole_zero", "nonlinear"];

const FAST_DESIGN: &str = r#"
[plant]
type = "flexible_joint"
ja_kg_m2 = 0.03
jm_kg_m2 = 0.004
g_m_s2 = 9.81
l_m = 0.135
mass_kg = 0.6
k_nm_per_rad = 31.0

[requirements]
gain_margin_db = 20.0
phase_margin_deg = 40.0
zero_steady_state_error = true

[design]
structure = "pid2"
objective = "settling_time"
convex_warm_start = false

[design.search]
seed = 1
particles = 8
iterations = 3
local_iterations = 20
local_starts = 1
"#;

/// A result file from a fast design run (certified or not: exit 0 or 3 both write it).
fn design_result(dir: &Path) -> PathBuf {
    let toml = dir.join("fast.toml");
    std::fs::write(&toml, FAST_DESIGN).unwrap();
    let result = dir.join("result.json");
    let out = flexloop(&["design", &toml.to_string_lossy(), "--out", &result.to_string_lossy()]);
    assert!(matches!(out.status.code(), Some(0) | Some(3)), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(result.exists());
    result
}

struct Image {
    width: u32,
    height: u32,
    rgb: Vec<[u8; 3]>,
}

fn decode_png(bytes: &[u8]) -> Image {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let mut dec = report::png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(report::png::Transformations::EXPAND | report::png::Transformations::STRIP_16);
    let mut reader = dec.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    let ch = info.color_type.samples();
    let rgb = buf[..info.buffer_size()]
        .chunks_exact(ch)
        .map(|p| if ch >= 3 { [p[0], p[1], p[2]] } else { [p[0], p[0], p[0]] })
        .collect();
    Image { width: info.width, height: info.height, rgb }
}

/// Variance of the grey level and the share of non-white pixels.
fn ink(img: &Image) -> (f64, f64) {
    let n = img.rgb.len() as f64;
    let grey: Vec<f64> = img.rgb.iter().map(|p| (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0).collect();
    let mean = grey.iter().sum::<f64>() / n;
    let var = grey.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / n;
    let dark = img.rgb.iter().filter(|p| p.iter().any(|&c| c < 200)).count() as f64 / n;
    (var, dark)
}

fn check_svg(name: &str, svg: &str) {
    let s = svg.trim();
    assert!(s.starts_with("<svg") || s.starts_with("<?xml"), "{name}: not an SVG document");
    assert!(s.ends_with("</svg>"), "{name}: SVG not closed");
    assert_eq!(s.matches('<').count(), s.matches('>').count(), "{name}: unbalanced tags");
    let opened = s.matches("<svg").count();
    assert_eq!(opened, s.matches("</svg>").count(), "{name}: unbalanced <svg>");
    // Plotted data: polylines with many points.
    let longest = s
        .split("<polyline")
        .skip(1)
        .map(|p| {
            p.split("points=\"")
                .nth(1)
                .map(|q| q.split('"').next().unwrap().split_whitespace().count())
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0);
    if name == "pole_zero" {
        // Markers: closed-loop poles are filled circles, open-loop poles crosses.
        let marks = s.matches("<circle").count();
        assert!(marks >= 4, "{name}: no plotted markers ({marks} circles)");
    } else {
        assert!(longest >= 50, "{name}: no plotted path (longest polyline {longest} points)");
    }
    assert!(s.contains("<text"), "{name}: no text");
    for unit in ["(s)", "(rad/s)", "(rad)", "(dB)", "(N·m)", "(dimensionless)", "(1/s)", "(degrees)"] {
        if s.contains(unit) {
            return;
        }
    }
    panic!("{name}: no axis label with a unit");
}

#[test]
fn report_end_to_end() {
    let dir = scratch("report-e2e");
    let result = design_result(&dir);
    let out_dir = dir.join("report");
    let r = result.to_string_lossy().into_owned();
    let o = out_dir.to_string_lossy().into_owned();
    let out = flexloop(&["report", &r, "--out", &o, "--torque-limit", "5"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    for f in ["report.html", "summary.md", "comparison.json"] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    for p in PLOTS {
        let svg = std::fs::read_to_string(out_dir.join(format!("{p}.svg"))).expect("svg");
        check_svg(p, &svg);
        let img = decode_png(&std::fs::read(out_dir.join(format!("{p}.png"))).expect("png"));
        assert!(img.width >= 800 && img.height >= 500, "{p}: {}x{}", img.width, img.height);
        let (var, dark) = ink(&img);
        assert!(var > 50.0 && dark > 0.01, "{p}.png looks blank (variance {var}, dark share {dark})");
    }

    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<svg").count(), PLOTS.len(), "every plot inline once");
    for p in PLOTS {
        assert!(html.contains(&format!("<figure id=\"{p}\">")), "{p} not in the HTML");
    }
    let lower = html.to_lowercase();
    for banned in ["http://", "https://", "<script", "<link", "@import", "@font-face", "<img", "url("] {
        assert!(!lower.contains(banned), "HTML contains {banned:?}");
    }
    let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    for p in PLOTS {
        assert!(md.contains(&format!("]({p}.png)")), "summary.md does not link {p}.png");
    }
    assert!(md.contains("| closed-loop stability | marginal |"), "{md}");

    // An existing DIR is kept without --force, replaced with it; no temporary left behind.
    std::fs::write(out_dir.join("marker"), "old").unwrap();
    let again = flexloop(&["report", &r, "--out", &o]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert!(out_dir.join("marker").exists());
    let forced = flexloop(&["report", &r, "--out", &o, "--force"]);
    assert!(forced.status.success(), "{}", String::from_utf8_lossy(&forced.stderr));
    assert!(!out_dir.join("marker").exists() && out_dir.join("report.html").exists());
    let leftovers: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary directories left: {leftovers:?}");

    browser_screenshot(&dir, &out_dir.join("report.html"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_rejects_unreadable_and_foreign_results() {
    let dir = scratch("report-bad");
    let foreign = dir.join("foreign.json");
    std::fs::write(&foreign, r#"{"format": "python-control-export"}"#).unwrap();
    let out_dir = dir.join("out");
    for p in [foreign.clone(), dir.join("missing.json")] {
        let out = flexloop(&["report", &p.to_string_lossy(), "--out", &out_dir.to_string_lossy()]);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(&*p.to_string_lossy()) && !err.contains("panicked"), "{err}");
        assert!(!out_dir.exists(), "nothing is written on error");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn find_chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for d in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser"] {
            let p = d.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Screenshot the page in headless Chromium (no network) and check it is not blank.
fn browser_screenshot(dir: &Path, html: &Path) {
    let Some(chromium) = find_chromium() else {
        skip::skip(
            "report_end_to_end",
            "the headless-Chromium screenshot of the report",
            "chromium not installed (apt-get install -y chromium)",
        );
        return;
    };
    let page = format!("file://{}", html.canonicalize().unwrap().display());
    let img = chromium_shot(&chromium, dir, &page, "screenshot.png", 2400);
    assert_eq!((img.width, img.height), (1280, 2400));
    let (var, dark) = ink(&img);
    assert!(var > 100.0 && dark > 0.02, "screenshot looks blank (variance {var}, dark share {dark})");
    println!("browser screenshot: grey-level variance {var:.0}, {:.1} % non-white", 100.0 * dark);
    // The browser draws the inline SVG plots: on the whole page (a window
    // tall enough for it) the compensated loop's curves, in the first model
    // colour, are on screen.
    let bode = chromium_shot(&chromium, dir, &page, "screenshot-page.png", 9000);
    let c = report::figure::model_color(0);
    let near = |p: &[u8; 3]| {
        (p[0] as i32 - c.0 as i32).abs() + (p[1] as i32 - c.1 as i32).abs() + (p[2] as i32 - c.2 as i32).abs()
            < 40
    };
    let curve_px = bode.rgb.iter().filter(|p| near(p)).count();
    println!("browser screenshot of the whole page: {curve_px} pixels of the model colour");
    assert!(curve_px > 500, "the plots' curves are not drawn by the browser ({curve_px} pixels)");
}

/// A headless-Chromium screenshot (1280 × `height`, no network) of `url`.
fn chromium_shot(chromium: &Path, dir: &Path, url: &str, name: &str, height: u32) -> Image {
    let profile = dir.join("chromium-profile");
    std::fs::create_dir_all(&profile).unwrap();
    let shot = dir.join(name);
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("--window-size=1280,{height}"))
        .arg(url)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromium");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish the screenshot within 120 s");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    decode_png(&std::fs::read(&shot).expect("chromium wrote no screenshot"))
}

/// The e2e design result with its single model replaced by the arm at each
/// stiffness of `ks` (same controller), as JSON text.
fn with_models(result: &Path, ks: &[f64]) -> String {
    let text = std::fs::read_to_string(result).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let models: Vec<serde_json::Value> = ks
        .iter()
        .map(|&k| {
            let g = plant::FlexibleJoint::default().with_stiffness(k).transfer_function().unwrap();
            serde_json::json!({
                "label": format!("k={k}"),
                "k": k,
                "plant": {"num": g.num().coeffs(), "den": g.den().coeffs()},
            })
        })
        .collect();
    v["models"] = serde_json::Value::Array(models);
    v.to_string()
}

/// What a broken plot would fail: every legend box lies outside its plotting
/// area and off every drawn series; all Bode phase curves of the compensated
/// loops start on the same branch; every drawn series sits inside its plotting area.
#[test]
fn report_layout_legends_off_the_data_and_one_phase_branch() {
    let dir = scratch("report-layout");
    let result = design_result(&dir);
    let json = with_models(&result, &[10.0, 20.0, 31.0, 55.0]);
    let rf = design::result_file::ResultFile::from_json(&json).unwrap();
    let rep = report::build(&rf, "layout.json", &report::ReportOptions::default()).unwrap();
    let mut legends = 0;
    for (fig, layout) in &rep.layouts {
        assert_eq!(layout.len(), fig.panels.len(), "{}", fig.name);
        for p in layout {
            for (k, s) in p.series_px.iter().enumerate() {
                if let Some(b) = s {
                    // Markers and line widths may reach a few pixels past the axes.
                    let slack = 8;
                    assert!(
                        b[0] >= p.plot_px[0] - slack
                            && b[1] >= p.plot_px[1] - slack
                            && b[2] <= p.plot_px[2] + slack
                            && b[3] <= p.plot_px[3] + slack,
                        "{} / {}: series {k} at {b:?} leaves the plotting area {:?}",
                        fig.name,
                        p.title,
                        p.plot_px
                    );
                }
            }
            if let Some(l) = p.legend_px {
                legends += 1;
                assert!(
                    !report::figure::overlaps(l, p.plot_px),
                    "{} / {}: legend {l:?} on the plot {:?}",
                    fig.name,
                    p.title,
                    p.plot_px
                );
                for b in p.series_px.iter().flatten() {
                    assert!(
                        !report::figure::overlaps(l, *b),
                        "{} / {}: legend {l:?} covers a series at {b:?}",
                        fig.name,
                        p.title
                    );
                }
            }
        }
    }
    assert!(legends >= 5, "only {legends} legends drawn");
    // Bode phase: the bold (compensated) curves, one per model, at the lowest frequency.
    let bode = &rep.layouts.iter().find(|(f, _)| f.name == "bode").unwrap().0;
    let phase = bode.panels.iter().find(|p| p.title == "phase").unwrap();
    let starts: Vec<f64> = phase
        .items
        .iter()
        .filter_map(|i| match i {
            // The compensated curves: bold (width 2), each model its own pattern.
            report::figure::Item::Line { points, width: 2, .. } if points.len() > 50 => Some(points[0].1),
            _ => None,
        })
        .collect();
    assert_eq!(starts.len(), 4, "{starts:?}");
    let spread =
        starts.iter().cloned().fold(f64::MIN, f64::max) - starts.iter().cloned().fold(f64::MAX, f64::min);
    // A pid2 loop starts at −90° (one integrator); another 360° branch would show as a spread of 360°.
    assert!(spread < 1.0, "phase curves start on different branches: {starts:?}");
    assert!((starts[0] + 90.0).abs() < 5.0, "{starts:?}");
    // Distinct colours per model in the legend of the magnitude panel.
    let mag = bode.panels.iter().find(|p| p.title == "magnitude").unwrap();
    let mut colours: Vec<report::figure::Rgb> = mag
        .items
        .iter()
        .filter_map(|i| match i {
            report::figure::Item::Line { label: Some(_), color, width: 2, .. } => Some(*color),
            _ => None,
        })
        .collect();
    let n = colours.len();
    colours.dedup();
    assert_eq!(colours.len(), n, "repeated model colour");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A result with many models draws a bounded number of them.
#[test]
fn report_of_many_models_draws_a_bounded_selection() {
    let dir = scratch("report-many");
    let result = design_result(&dir);
    let ks: Vec<f64> = (0..40).map(|i| 10.0 + 45.0 * i as f64 / 39.0).collect();
    let rf = design::result_file::ResultFile::from_json(&with_models(&result, &ks)).unwrap();
    let rep = report::build(&rf, "many.json", &report::ReportOptions::default()).unwrap();
    assert_eq!(rep.comparison.models.len(), 40);
    assert!(rep.shown.len() <= report::figures::MAX_SHOWN_MODELS, "{:?}", rep.shown);
    assert!(rep.runs.len() <= report::figures::MAX_SHOWN_MODELS);
    let bode = rep.files.iter().find(|f| f.name == "bode.svg").unwrap();
    assert!(bode.bytes.len() < 4_000_000, "bode.svg is {} bytes", bode.bytes.len());
    let html = rep.files.iter().find(|f| f.name == "report.html").unwrap();
    let text = String::from_utf8_lossy(&html.bytes);
    assert!(text.contains("40 models; the plots and the detailed tables below show"), "no summary table");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A generic num/den plant is not labelled as the arm and has no nonlinear section.
#[test]
fn report_of_a_generic_plant_has_no_arm_labels() {
    let dir = scratch("report-generic");
    let result = design_result(&dir);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let plant = v["models"][0]["plant"].clone();
    v["plant"] = serde_json::json!({"type": "transfer_function", "num": plant["num"], "den": plant["den"]});
    v["models"][0]["label"] = serde_json::json!("model 1");
    v["models"][0]["k"] = serde_json::Value::Null;
    let rf = design::result_file::ResultFile::from_json(&v.to_string()).unwrap();
    let rep = report::build(&rf, "generic.json", &report::ReportOptions::default()).unwrap();
    assert!(rep.files.iter().all(|f| !f.name.starts_with("nonlinear")), "nonlinear plot for a num/den plant");
    for f in &rep.files {
        if f.name.ends_with(".svg") || f.name.ends_with(".html") || f.name.ends_with(".md") {
            let t = String::from_utf8_lossy(&f.bytes);
            for arm_word in ["link angle", "motor torque", "Nonlinear arm"] {
                assert!(!t.contains(arm_word), "{}: says {arm_word:?} for a generic plant", f.name);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A nonlinear run whose move leaves the gravity stiffness range of the
/// result's uncertainty box says so on its row. The box
/// here has M ∈ [0.7, 1.2] kg at q0 = 0, the model M = 0.6 kg: a 1 rad move
/// passes M·g·l·cos q down to 0.6·9.81·0.135·cos 1 = 0.429330 N·m/rad (hand),
/// and the box starts at 0.7·9.81·0.135 = 0.927045 N·m/rad.
#[test]
fn report_says_when_a_move_leaves_the_models_checked() {
    let dir = scratch("report-leaves-box");
    let result = design_result(&dir);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let nominal = v["models"][0]["physical"].clone();
    assert!(nominal.is_object(), "the fast design's model has its physical parameters");
    v["uncertainty_box"] = serde_json::json!({
        "k_nm_per_rad": {"from": 30.0, "to": 32.0},
        "mass_kg": {"from": 0.7, "to": 1.2},
        "angle_max_rad": 0.0,
        "lists": {},
        "nominal": nominal,
    });
    let rf = design::result_file::ResultFile::from_json(&v.to_string()).unwrap();
    let text = v.to_string();
    let opts = report::ReportOptions {
        step_rad: Some(1.0),
        torque_limit_nm: Some(5.0),
        physical: report::physical_from_json(&text),
    };
    let rep = report::build(&rf, "leaves.json", &opts).unwrap();
    let md = rep.files.iter().find(|f| f.name == "summary.md").expect("summary.md");
    let md = String::from_utf8_lossy(&md.bytes);
    let lo = 0.6 * 9.81 * 0.135 * 1f64.cos();
    assert!((lo - 0.42933).abs() < 1e-5, "{lo}");
    assert!(
        md.contains("the move leaves the models checked: M·g·l·cos q goes down to 0.42933 N·m/rad, outside 0.927045–1.58922 N·m/rad"),
        "{md}"
    );
    assert!(md.contains("gravity stiffness M·g·l·cos q along the move: 0.4293–0.7946 N·m/rad"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}
