//! The interactive page in headless Chromium (driven over WebDriver by
//! chromedriver): for the default result the margins it shows are `flexloop
//! compare`'s; a slider held after a drag has changed them (and the nonlinear
//! arm is simulated again) without a proof; after release they are `flexloop
//! analyze`'s numbers for the new controller and the proof's verdicts are
//! `flexloop certify`'s; every plot is drawn (series paths with
//! points inside their axes) and no legend covers a plotting area; the
//! screenshot is not blank. With `FLEXLOOP_SCREENSHOT=FILE` the screenshot is
//! also written there (README's picture: examples/serve-page.png).

use crate::support::scratch;
use crate::support::served::{
    assert_close as close, certify_verdicts, cli_json as json_of, coefficients, Served,
};
use crate::support::skip::skip;
use crate::support::webdriver::Browser;
use serde_json::Value;
use std::time::Duration;

const RESULT: &str = "tests/reference/paper_robust_result.json";
const WAIT: Duration = Duration::from_secs(60);

/// Every model row of the page: label → (quantity → value), read from the
/// cells' `data-value` (the number as the page received it).
const READ_MODELS: &str = r#"
return Array.from(document.querySelectorAll('#models tr.model-row')).map(tr => ({
  label: tr.dataset.label,
  values: Object.fromEntries(Array.from(tr.querySelectorAll('td[data-q]')).map(td => [td.dataset.q, JSON.parse(td.dataset.value)]))
}));"#;

/// The proof's verdicts shown: requirement → verdict.
const READ_PROOF: &str = r#"
return Array.from(document.querySelectorAll('#proof tr.proof-row')).map(tr => [tr.dataset.requirement, tr.querySelector('td.verdict').textContent.trim()]);"#;

/// Each panel: its figure, title, plotting area, series (non-empty `d`),
/// and how many of them have points inside the plotting area; and every
/// legend's box against every plotting area's (page coordinates).
const READ_PLOTS: &str = r#"
const box = r => ({x0: r.left, y0: r.top, x1: r.right, y1: r.bottom});
const inter = (a, b) => a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
const panels = Array.from(document.querySelectorAll('figure.plot svg.panel')).map(svg => {
  const area = svg.querySelector('rect.plot-area');
  const a = box(area.getBoundingClientRect());
  const series = Array.from(svg.querySelectorAll('g.data path.series')).filter(p => (p.getAttribute('d') || '').trim().length > 0);
  const inside = series.filter(p => { const b = box(p.getBoundingClientRect()); return inter(a, {x0: b.x0 - 1, y0: b.y0 - 1, x1: b.x1 + 1, y1: b.y1 + 1}); }).length;
  return {figure: svg.closest('figure.plot').dataset.name, title: svg.dataset.title, area: a, series: series.length, inside};
});
const areas = panels.map(p => p.area);
const legends = Array.from(document.querySelectorAll('figure.plot ul.legend')).filter(l => l.children.length > 0).map(l => box(l.getBoundingClientRect()));
const overlaps = [];
legends.forEach((l, i) => areas.forEach((a, j) => { if (inter(l, a)) overlaps.push([i, panels[j].figure + ': ' + panels[j].title]); }));
return {panels, legends: legends.length, overlaps};"#;

fn seq(b: &Browser, name: &str) -> u64 {
    b.execute(&format!("return Number(document.body.dataset.{name} || 0)"), vec![]).as_u64().unwrap_or(0)
}

/// Wait until `data-NAME` exceeds `after` and nothing is in flight.
fn wait_seq(b: &Browser, name: &str, after: u64) -> u64 {
    let js = format!(
        "return [Number(document.body.dataset.{name} || 0), document.body.dataset.busy || '0', document.getElementById('status') ? document.getElementById('status').textContent : '']"
    );
    let v = b.wait_for(&format!("{name} > {after}"), WAIT, &js, |v| {
        v[0].as_u64().unwrap_or(0) > after && v[1] == "0"
    });
    v[0].as_u64().unwrap()
}

fn models(b: &Browser) -> Vec<(String, Value)> {
    b.execute(READ_MODELS, vec![])
        .as_array()
        .expect("model rows")
        .iter()
        .map(|m| (m["label"].as_str().unwrap().to_string(), m["values"].clone()))
        .collect()
}

fn verdicts(v: &Value) -> Vec<(String, String)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| (r[0].as_str().unwrap().to_string(), r[1].as_str().unwrap().to_string()))
        .collect()
}

/// Every plot drawn inside its axes and no legend on a plotting area.
fn check_plots(b: &Browser, needed: &[&str]) {
    let p = b.execute(READ_PLOTS, vec![]);
    let panels = p["panels"].as_array().expect("panels");
    for name in needed {
        assert!(panels.iter().any(|q| q["figure"] == *name), "no {name} plot on the page");
    }
    for q in panels {
        let what = format!("{}: {}", q["figure"], q["title"]);
        assert!(q["series"].as_u64().unwrap() > 0, "{what}: no series drawn");
        assert!(q["inside"].as_u64().unwrap() > 0, "{what}: no series inside the plotting area");
        let a = &q["area"];
        assert!(
            a["x1"].as_f64().unwrap() - a["x0"].as_f64().unwrap() > 50.0,
            "{what}: plotting area too small {a}"
        );
    }
    assert!(p["legends"].as_u64().unwrap() > 0, "no legend on the page");
    assert_eq!(p["overlaps"], serde_json::json!([]), "legends over plotting areas");
}

#[test]
fn the_page_shows_compares_margins_follows_a_slider_with_analyzes_numbers_and_proves_as_certify() {
    let Some(b) = Browser::start(1400, 1000) else {
        return skip(
            "the_page_shows_compares_margins_follows_a_slider_with_analyzes_numbers_and_proves_as_certify",
            "the headless-Chromium page test",
            "chromedriver or chromium not installed (apt-get install -y chromium chromium-driver)",
        );
    };
    let s = Served::start(&[RESULT]);
    b.goto(&format!("{}/", s.base));
    wait_seq(&b, "viewSeq", 0);
    wait_seq(&b, "proofSeq", 0);

    // The loaded design: compare's margins, exactly.
    let cmp = json_of(&["compare", RESULT, "--json"]);
    let shown = models(&b);
    for m in cmp["models"].as_array().unwrap() {
        let label = m["label"].as_str().unwrap();
        let (_, v) =
            shown.iter().find(|(l, _)| l == label).unwrap_or_else(|| panic!("{label} not on the page"));
        for q in ["gain_margin_db", "phase_margin_deg", "delay_margin_s", "disk_alpha", "settling_time_s"] {
            assert_eq!(v[q].as_f64(), m["after"][q].as_f64(), "{label} {q}: page vs compare");
        }
    }
    let cert = json_of(&["certify", RESULT, "--json"]);
    let cli = certify_verdicts(&cert);
    assert_eq!(verdicts(&b.execute(READ_PROOF, vec![])), cli);
    check_plots(&b, &["bode", "step", "nyquist", "pole_zero", "disturbance"]);
    // No request failed (the page shows failures on its status line).
    let status = b.execute(
        "return [document.getElementById('status').className, document.getElementById('status').textContent]",
        vec![],
    );
    assert_ne!(status[0], "error", "the page says: {}", status[1]);
    // Offline: everything the page loaded came from the server.
    let loaded = b.execute(
        "return [location.href].concat(performance.getEntriesByType('resource').map(e => e.name))",
        vec![],
    );
    for url in loaded.as_array().unwrap() {
        assert!(url.as_str().unwrap().starts_with(&s.base), "the page loaded {url} from elsewhere");
    }
    wait_seq(&b, "armSeq", 0);
    check_plots(&b, &["nonlinear"]);
    let shot = b.screenshot_png();
    let dir = scratch("serve-browser");
    std::fs::write(dir.join("page.png"), &shot).unwrap();
    if let Some(path) = std::env::var_os("FLEXLOOP_SCREENSHOT") {
        std::fs::write(path, &shot).unwrap();
    }
    let img = report::png::Decoder::new(std::io::Cursor::new(&shot)).read_info().expect("a PNG screenshot");
    let (w, h) = (img.info().width, img.info().height);
    assert!(w >= 1000 && h >= 600, "screenshot {w}×{h}");

    // Drag Kd's slider and hold it: the page follows (the grid check while dragging).
    let proofs = seq(&b, "proofSeq");
    let views = seq(&b, "viewSeq");
    let arms = seq(&b, "armSeq");
    let slider = b.find("#slider-0");
    b.press_and_move(&slider, 12);
    let held = wait_seq(&b, "viewSeq", views);
    // The nonlinear arm follows too.
    wait_seq(&b, "armSeq", arms);
    assert_eq!(seq(&b, "proofSeq"), proofs, "the proof ran before the slider was released");
    let moved = models(&b);
    assert_ne!(
        moved.iter().map(|(_, v)| v["gain_margin_db"].clone()).collect::<Vec<_>>(),
        shown.iter().map(|(_, v)| v["gain_margin_db"].clone()).collect::<Vec<_>>(),
        "the margins did not change"
    );
    b.release();
    wait_seq(&b, "proofSeq", proofs);
    assert!(seq(&b, "viewSeq") >= held);
    // The numbers shown are analyze's for the controller the page now has.
    let view = b.execute("return window.flexloop.view", vec![]);
    let (num, den) = (coefficients(&view["controller"]["num"]), coefficients(&view["controller"]["den"]));
    let now = models(&b);
    for (label, v) in
        now.iter().filter(|(l, _)| cmp["models"].as_array().unwrap().iter().any(|m| m["label"] == *l))
    {
        let kv: Vec<&str> = label.split_whitespace().collect();
        let (k, m) = (kv[0].trim_start_matches("k="), kv[1].trim_start_matches("M="));
        let a = json_of(&[
            "analyze",
            "--k",
            k,
            "--mass",
            m,
            "--controller-num",
            &num,
            "--controller-den",
            &den,
            "--json",
        ]);
        close(&v["gain_margin_db"], &a["margins"]["gain_margin_db"], &format!("{label} GM"));
        close(&v["phase_margin_deg"], &a["margins"]["phase_margin_deg"], &format!("{label} PM"));
        close(&v["delay_margin_s"], &a["margins"]["delay_margin_s"], &format!("{label} delay margin"));
        close(
            &v["settling_time_s"],
            &a["closed_loop"]["step"]["settling_time_s"],
            &format!("{label} settling"),
        );
    }
    // The proof's verdicts are certify's for that controller over the box.
    let cert = json_of(&[
        "certify", "--num", &num, "--den", &den, "--k", "10:55", "--mass", "0.3:1.2", "--gm", "20", "--pm",
        "40", "--json",
    ]);
    let cli = certify_verdicts(&cert);
    assert_eq!(verdicts(&b.execute(READ_PROOF, vec![])), cli);
    let stale = b.execute("return document.getElementById('proof').classList.contains('stale')", vec![]);
    assert_eq!(stale, false, "the proof of the values shown is marked stale");
    check_plots(&b, &["bode", "nyquist"]);
}
