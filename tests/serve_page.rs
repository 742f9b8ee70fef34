//! `flexloop serve` at its HTTP endpoints (the page's own requests, no
//! browser): the numbers it serves equal the command line's — `compare` for
//! the loaded result, `analyze` for a changed controller, `certify` for the
//! proof — its downloads are the files `export` and the result are, bad
//! requests get a status and a message naming the field, a design's progress
//! streams, it listens on 127.0.0.1 only, and Ctrl-C stops it with exit 0.

use crate::support::served::{assert_close, certify_verdicts, cli_json as json_of, coefficients, Served};
use crate::support::{flexloop, scratch};
use serde_json::Value;

const RESULT: &str = "tests/reference/paper_robust_result.json";

/// "k=10 M=0.3" → (10, 0.3).
fn k_and_mass(label: &str) -> (String, String) {
    let mut k = None;
    let mut m = None;
    for part in label.split_whitespace() {
        if let Some(v) = part.strip_prefix("k=") {
            k = Some(v.to_string());
        }
        if let Some(v) = part.strip_prefix("M=") {
            m = Some(v.to_string());
        }
    }
    (k.expect("k in the label"), m.expect("M in the label"))
}

#[test]
fn serve_shows_the_margins_compare_prints_and_a_moved_parameter_gives_analyzes_numbers() {
    let s = Served::start(&[RESULT]);
    assert!(s.banner.contains("http://127.0.0.1:"), "{}", s.banner);
    let state = s.get("/api/state").json();
    let values: Vec<f64> = state["values"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(state["structure"], "pid2z");
    assert_eq!(values.len(), state["parameters"].as_array().unwrap().len());

    // The loaded controller: every scenario's numbers are compare's.
    let view = s.post_values("/api/evaluate", &values);
    let cmp = json_of(&["compare", RESULT, "--json"]);
    let cmp_models = cmp["models"].as_array().unwrap();
    let rows = view["models"].as_array().unwrap();
    assert!(rows.len() >= cmp_models.len());
    for (row, m) in rows.iter().zip(cmp_models) {
        assert_eq!(row["label"], m["label"]);
        assert_eq!(row["role"], "scenario");
        for q in [
            "gain_margin_db",
            "gain_margin_freq_rad_s",
            "phase_margin_deg",
            "phase_margin_freq_rad_s",
            "delay_margin_s",
            "disk_alpha",
            "ms",
            "settling_time_s",
            "overshoot_pct",
        ] {
            assert_eq!(row[q].as_f64(), m["after"][q].as_f64(), "{} {q}", m["label"]);
        }
    }
    // The grid check of the table: 144 points, every requirement passing for the design.
    assert!(view["grid"]["method"].as_str().unwrap().contains("12 × 12 grid (144 points)"));
    assert_eq!(view["grid"]["pass"], true);
    let names: Vec<&str> =
        view["figures"].as_array().unwrap().iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["bode", "step", "nyquist", "pole_zero", "disturbance"]);

    // Kd (the loop gain) up by 60 %: other numbers, each analyze's for the new controller.
    let mut moved = values.clone();
    moved[0] *= 1.6;
    let view2 = s.post_values("/api/evaluate", &moved);
    let (num, den) = (coefficients(&view2["controller"]["num"]), coefficients(&view2["controller"]["den"]));
    assert_ne!(num, coefficients(&view["controller"]["num"]));
    for row in view2["models"].as_array().unwrap().iter().filter(|r| r["role"] == "scenario") {
        let (k, m) = k_and_mass(row["label"].as_str().unwrap());
        let a = json_of(&[
            "analyze",
            "--k",
            &k,
            "--mass",
            &m,
            "--controller-num",
            &num,
            "--controller-den",
            &den,
            "--json",
        ]);
        let label = row["label"].as_str().unwrap();
        assert_close(&row["gain_margin_db"], &a["margins"]["gain_margin_db"], &format!("{label} GM"));
        assert_close(&row["phase_margin_deg"], &a["margins"]["phase_margin_deg"], &format!("{label} PM"));
        assert_close(
            &row["delay_margin_s"],
            &a["margins"]["delay_margin_s"],
            &format!("{label} delay margin"),
        );
        assert_close(&row["ms"], &a["margins"]["ms"], &format!("{label} Ms"));
        assert_close(
            &row["settling_time_s"],
            &a["closed_loop"]["step"]["settling_time_s"],
            &format!("{label} settling"),
        );
        assert_eq!(
            row["stability"],
            a["closed_loop"]["stability"].as_str().unwrap().to_lowercase(),
            "{label}"
        );
    }
    let changed = rows
        .iter()
        .zip(view2["models"].as_array().unwrap())
        .any(|(a, b)| a["gain_margin_db"] != b["gain_margin_db"]);
    assert!(changed, "the margins did not change with Kd");
    // More gain costs gain margin: the grid fails GM somewhere.
    let gm = view2["grid"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["requirement"] == "gain_margin_db")
        .unwrap();
    assert_eq!(gm["verdict"], "fail", "{gm}");
    // The grid's worst GM point is drawn (a scenario, or added beside them).
    assert!(
        view2["models"].as_array().unwrap().iter().any(|r| r["label"] == gm["at"]),
        "{} not drawn",
        gm["at"]
    );
}

#[test]
fn the_proof_on_release_is_certifys_verdict_for_the_loaded_and_a_moved_controller() {
    let s = Served::start(&[RESULT]);
    let values = s.values();
    let verdicts = |proof: &Value| -> Vec<(String, String)> {
        proof["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| (r["requirement"].as_str().unwrap().into(), r["verdict"].as_str().unwrap().into()))
            .collect()
    };
    let proof = s.post_values("/api/prove", &values);
    // The values it proved, for the page to show it only while the sliders hold them.
    assert_eq!(proof["values"], serde_json::json!(values));
    let cert = json_of(&["certify", RESULT, "--json"]);
    assert_eq!(verdicts(&proof), certify_verdicts(&cert));
    assert_eq!(proof["certified"], true);
    for (row, c) in proof["rows"].as_array().unwrap().iter().zip(cert["requirements"].as_array().unwrap()) {
        assert_eq!(row["worst"].as_f64(), c["worst_lower_bound"].as_f64(), "{}", row["requirement"]);
    }
    // Kd × 1.6 violates the gain margin somewhere in the box: the same verdicts as certify's.
    let mut moved = values.clone();
    moved[0] *= 1.6;
    let view = s.post_values("/api/evaluate", &moved);
    let proof = s.post_values("/api/prove", &moved);
    let (num, den) = (coefficients(&view["controller"]["num"]), coefficients(&view["controller"]["den"]));
    let cert = json_of(&[
        "certify", "--num", &num, "--den", &den, "--k", "10:55", "--mass", "0.3:1.2", "--gm", "20", "--pm",
        "40", "--json",
    ]);
    assert_eq!(verdicts(&proof), certify_verdicts(&cert));
    assert!(verdicts(&proof).contains(&("gain_margin".into(), "violated".into())), "{proof}");
    assert_eq!(proof["certified"], false);
}

#[test]
fn serve_downloads_the_result_and_exports_and_refuses_bad_requests_by_name() {
    let s = Served::start(&[RESULT]);
    let values = s.values();
    let body = |extra: Value| {
        let mut b = serde_json::json!({ "values": values });
        b.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
        b.to_string()
    };
    // The result for the loaded values is the loaded file.
    let r = s.post("/api/download/result", &body(serde_json::json!({})));
    assert_eq!(r.status, 200);
    assert_eq!(r.body, std::fs::read_to_string(RESULT).unwrap());
    assert_eq!(r.header("X-Flexloop-File"), Some("flexloop-result.json"));
    // Other values need the design file to be re-certified: the reason, and how.
    let mut moved = values.clone();
    moved[1] *= 1.1;
    let r = s.post("/api/download/result", &serde_json::json!({ "values": moved }).to_string());
    assert_eq!(r.status, 400);
    assert!(r.json()["error"].as_str().unwrap().contains("--design"), "{}", r.body);
    // An export is `flexloop export`'s file.
    let dir = scratch("serve-export");
    let c = s.post("/api/download/export", &body(serde_json::json!({ "format": "c", "numeric": "f32" })));
    assert_eq!(c.status, 200, "{}", c.body);
    assert_eq!(c.header("X-Flexloop-File"), Some("flexloop_ctrl.h"));
    assert_eq!(c.header("X-Flexloop-Warning"), None);
    let path = dir.join("c.h");
    let out = flexloop(&[
        "export",
        RESULT,
        "--format",
        "c",
        "--ts",
        "0.001",
        "--numeric",
        "f32",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cli = std::fs::read_to_string(&path).unwrap();
    // The header names its source file; everything else is the same.
    let strip = |t: &str| {
        t.lines().filter(|l| !l.contains("paper_robust_result.json")).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(strip(&c.body), strip(&cli));
    // q15 fails the specification after rounding (26 bits needed): the file comes with the warning.
    let q15 = s.post("/api/download/export", &body(serde_json::json!({ "format": "c", "numeric": "q15" })));
    assert_eq!(q15.status, 200);
    assert!(
        q15.header("X-Flexloop-Warning").is_some_and(|w| w.contains("after rounding")),
        "{:?}",
        q15.headers
    );
    for (format, ext) in
        [("json", "json"), ("python", "py"), ("matlab", "m"), ("rust", "rs"), ("cmsis", "h"), ("text", "txt")]
    {
        let a = s.post("/api/download/export", &body(serde_json::json!({ "format": format })));
        assert_eq!(a.status, 200, "{format}: {}", a.body);
        assert!(a.header("X-Flexloop-File").is_some_and(|n| n.ends_with(ext)), "{format}");
        assert!(!a.body.is_empty());
    }

    // Bad requests: a status and the field.
    let wrong = s.post("/api/evaluate", r#"{"values": [1, 2]}"#);
    assert_eq!(wrong.status, 400);
    assert!(
        wrong.json()["error"].as_str().unwrap().starts_with("values: 2 given, pid2z has 5 parameters"),
        "{}",
        wrong.body
    );
    let huge = s.post("/api/evaluate", r#"{"values": [1e999, 1, 1, 1, 1]}"#);
    assert_eq!(huge.status, 400);
    assert!(huge.json()["error"].as_str().unwrap().starts_with("request body"), "{}", huge.body);
    let unknown = s.post("/api/evaluate", r#"{"value": [1]}"#);
    assert_eq!(unknown.status, 400);
    assert!(unknown.json()["error"].as_str().unwrap().contains("unknown field `value`"), "{}", unknown.body);
    // A value outside the range a design searches is evaluated, and said.
    let negative = s.post(
        "/api/evaluate",
        &serde_json::json!({ "values": [-1.0, values[1], values[2], values[3], values[4]] }).to_string(),
    );
    assert_eq!(negative.status, 200, "{}", negative.body);
    assert!(
        negative.json()["warnings"][0]
            .as_str()
            .unwrap()
            .starts_with("Kd = -1 N·m·s/rad lies outside [0.000401869, 401.869] N·m·s/rad"),
        "{}",
        &negative.body[..600]
    );
    // Not a controller (a filter frequency of 0 rad/s): refused, naming the parameters.
    let zero = s.post(
        "/api/evaluate",
        &serde_json::json!({ "values": [values[0], values[1], values[2], 0.0, values[4]] }).to_string(),
    );
    assert_eq!(zero.status, 400, "{}", &zero.body[..zero.body.len().min(300)]);
    assert!(zero.json()["error"].as_str().unwrap().starts_with("parameters:"), "{}", zero.body);
    let fmt = s.post("/api/download/export", &body(serde_json::json!({ "format": "fortran" })));
    assert_eq!(fmt.status, 400);
    assert!(fmt.json()["error"].as_str().unwrap().starts_with("format: \"fortran\""), "{}", fmt.body);
    assert_eq!(s.post("/api/design", "").status, 400, "a result without its design file cannot be designed");
    assert_eq!(s.get("/nowhere").status, 404);
    // A page of another site resolving its name to 127.0.0.1 is refused.
    let port = s.base.rsplit(':').next().unwrap();
    assert_eq!(s.get_with_host("/api/state", &format!("evil.example:{port}")).status, 403);
    assert_eq!(s.get_with_host("/api/state", &format!("localhost:{port}")).status, 200);
    // Another site's page cannot drive it (cross-site request forgery): an
    // Origin other than the server's, a cross-site fetch, a body not declared
    // JSON (what a form or a no-cors fetch sends) are refused before anything runs.
    let values_body = serde_json::json!({ "values": values }).to_string();
    let evil = s.post_with("/api/evaluate", &values_body, &[("Origin", "https://evil.example")]);
    assert_eq!(evil.status, 403, "{}", evil.body);
    let cross = s.post_with("/api/evaluate", &values_body, &[("Sec-Fetch-Site", "cross-site")]);
    assert_eq!(cross.status, 403, "{}", cross.body);
    let text = s.post_with("/api/design", "{}", &[("Content-Type", "text/plain")]);
    assert_eq!(text.status, 415, "{}", text.body);
    let own = s.post_with("/api/evaluate", &values_body, &[("Origin", &s.base)]);
    assert_eq!(own.status, 200, "the page's own origin");
    // Every file of the page comes from the server: nothing loaded from elsewhere.
    for path in ["/", "/app.js", "/plot.js", "/style.css"] {
        let a = s.get(path);
        assert_eq!(a.status, 200, "{path}");
        for pattern in ["src=\"http", "href=\"http", "url(http", "fetch(\"http", "import "] {
            assert!(!a.body.contains(pattern), "{path} loads something from elsewhere ({pattern})");
        }
    }
    let (code, rest) = s.interrupt();
    assert_eq!(code, Some(0), "exit on Ctrl-C");
    assert!(rest.contains("stopped"), "{rest}");
}

#[test]
fn a_design_file_is_designed_on_start_and_its_progress_streams_to_the_page() {
    let s = Served::start(&["designs/paper-k31.toml"]);
    let events = s.stream("/api/design/events?seen=0");
    assert!(events.starts_with("HTTP/1.1 200 OK") && events.contains("text/event-stream"), "{events}");
    let progress = events.matches("event: progress").count();
    assert!(progress >= 2, "{progress} progress events: {events}");
    assert!(events.contains("final certification"), "{events}");
    let done = events.split("event: done\ndata: ").nth(1).expect("a done event").lines().next().unwrap();
    let state: Value = serde_json::from_str(done).unwrap();
    assert_eq!(state["origin"], "design");
    assert_eq!(state["can_design"], true);
    assert!(events.trim_end().ends_with("0"), "the chunked stream is closed");
    // The page's state is now the design; a second design runs once at a time.
    assert_eq!(s.get("/api/state").json()["origin"], "design");
    assert_eq!(s.post("/api/design", "").status, 202);
    assert_eq!(s.post("/api/design", "").status, 409);
    let again = s.stream("/api/design/events?seen=0");
    assert!(again.contains("event: done"), "{again}");
    // The result for other values is re-certified from the design file.
    let st = s.get("/api/state").json();
    let mut v: Vec<f64> = st["values"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    v[0] *= 1.05;
    let r = s.post("/api/download/result", &serde_json::json!({ "values": v }).to_string());
    assert_eq!(r.status, 200, "{}", r.body);
    let written: Value = serde_json::from_str(&r.body).unwrap();
    assert_eq!(written["optimizer"]["path"], "none: the controller was evaluated as given");
}

#[test]
fn serve_listens_on_loopback_refuses_a_port_in_use_and_a_bad_file() {
    let s = Served::start(&[RESULT]);
    let port = s.base.rsplit(':').next().unwrap().to_string();
    // Not reachable at the machine's own address on its network (the
    // interface a route out would use; a UDP "connect" sends nothing).
    let probe = std::net::UdpSocket::bind("0.0.0.0:0").and_then(|u| u.connect("10.255.255.255:9").map(|_| u));
    if let Some(ip) =
        probe.ok().and_then(|u| u.local_addr().ok()).map(|a| a.ip()).filter(|ip| !ip.is_loopback())
    {
        let addr = std::net::SocketAddr::new(ip, port.parse().unwrap());
        let reached = std::net::TcpStream::connect_timeout(&addr, std::time::Duration::from_secs(2));
        assert!(reached.is_err(), "the page answers at {addr}, not only on 127.0.0.1");
    }
    let out = flexloop(&["serve", RESULT, "--port", &port]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("cannot listen on 127.0.0.1:{port}")), "{err}");
    let out = flexloop(&["serve", "tests/reference/README.md"]);
    assert_eq!(out.status.code(), Some(2));
    let out = flexloop(&["serve", "designs/paper.toml", "--design", "designs/paper.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--design: only with a RESULT.json"));
    // A design file other than the result's is refused, naming what differs;
    // its own is taken.
    let out = flexloop(&["serve", RESULT, "--design", "designs/paper-k31.toml", "--port", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--design: its [plant] differs from the result's"), "{err}");
    let own = Served::start(&[RESULT, "--design", "designs/paper-robust.toml"]);
    assert_eq!(own.get("/api/state").json()["can_design"], true);
    drop(own);
    // Parameters edited apart from the coefficients: refused as every command refuses them.
    let dir = crate::support::scratch("serve-edited");
    let mut edited: Value = serde_json::from_str(&std::fs::read_to_string(RESULT).unwrap()).unwrap();
    edited["parameters"][0]["value"] = serde_json::json!(0.5);
    let path = dir.join("edited.json");
    std::fs::write(&path, edited.to_string()).unwrap();
    let out = flexloop(&["serve", path.to_str().unwrap(), "--port", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("parameters and controller disagree"));
    let out = flexloop(&["serve", "no-such.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such.json"));
    drop(s);
}

#[test]
fn ctrl_c_stops_the_server_while_a_design_runs_and_a_page_watches_it() {
    // The default design takes seconds: the page's stream is open meanwhile.
    let s = Served::start(&["designs/paper-robust.toml"]);
    let base = s.base.clone();
    let watcher = std::thread::spawn(move || {
        use std::io::{Read, Write};
        let addr = base.trim_start_matches("http://").to_string();
        let mut c = std::net::TcpStream::connect(&addr).unwrap();
        write!(c, "GET /api/design/events?seen=0 HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
        c.set_read_timeout(Some(std::time::Duration::from_secs(60))).ok();
        let mut out = Vec::new();
        let mut buf = [0u8; 4096];
        while let Ok(n) = c.read(&mut buf) {
            if n == 0 {
                break;
            }
            out.extend_from_slice(&buf[..n]);
            if out.ends_with(b"\r\n0\r\n\r\n") {
                break;
            }
        }
        String::from_utf8_lossy(&out).into_owned()
    });
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert_eq!(s.get("/api/state").json()["design_running"], true);
    let start = std::time::Instant::now();
    let (code, _) = s.interrupt();
    assert_eq!(code, Some(0));
    assert!(start.elapsed() < std::time::Duration::from_secs(3), "stopped after {:?}", start.elapsed());
    let events = watcher.join().unwrap();
    assert!(events.contains("event: progress") && events.contains("the server stopped"), "{events}");
}

#[test]
fn certify_on_the_page_proves_a_parametric_plant_as_certify_does() {
    let result = "tests/reference/acc_result.json";
    let s = Served::start(&[result]);
    let values = s.values();
    let c = s.post_values("/api/certify", &values);
    let cli = json_of(&["certify", result, "--json"]);
    let rows = c["proof"]["rows"].as_array().expect("the parametric family's proof");
    let verdicts: Vec<(&str, String)> = rows
        .iter()
        .map(|r| (r["requirement"].as_str().unwrap(), r["verdict"].as_str().unwrap().to_string()))
        .collect();
    let want: Vec<(&str, String)> = cli["requirements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["requirement"].as_str().unwrap(), r["verdict"].as_str().unwrap().to_lowercase()))
        .collect();
    assert_eq!(verdicts, want);
    assert_eq!(c["pass"], cli["certified"]);
}
