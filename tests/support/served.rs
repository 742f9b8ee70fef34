//! `flexloop serve` run by a test: the binary started on a free port, its
//! address read from its first line, requests to it, and Ctrl-C (SIGINT) on
//! drop so that no server outlives its test; and the command line's answers
//! the page's numbers are held to (`flexloop … --json`).

use serde_json::Value;
use std::io::{BufRead, BufReader, Read};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::Duration;

/// A running `flexloop serve`.
pub struct Served {
    child: Child,
    /// Its standard output after the first line.
    pub stdout: Option<BufReader<ChildStdout>>,
    /// `http://127.0.0.1:PORT` (no trailing slash).
    pub base: String,
    /// The first line it printed.
    pub banner: String,
    agent: ureq::Agent,
}

/// An HTTP answer: status, headers asked for, body.
pub struct Answer {
    pub status: u16,
    pub body: String,
    pub headers: Vec<(String, String)>,
}

impl Answer {
    /// The body as JSON (panics with the body when it is not).
    pub fn json(&self) -> Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| panic!("not JSON ({e}): {}", &self.body))
    }
    /// A header's value.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(k, _)| k.eq_ignore_ascii_case(name)).map(|(_, v)| v.as_str())
    }
}

impl Served {
    /// Start `flexloop serve ARGS --port 0` and wait for its address.
    pub fn start(args: &[&str]) -> Served {
        let mut child = Command::new(super::BIN)
            .arg("serve")
            .args(args)
            .args(["--port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start flexloop serve");
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        let mut banner = String::new();
        stdout.read_line(&mut banner).expect("read the banner");
        let base = banner
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| panic!("no address in {banner:?}"))
            .trim_end_matches('/')
            .to_string();
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(120)))
            .proxy(None)
            .build()
            .into();
        Served { child, stdout: Some(stdout), base, banner, agent }
    }

    fn answer(r: Result<ureq::http::Response<ureq::Body>, ureq::Error>, keep: &[&str]) -> Answer {
        let mut r = r.expect("HTTP request");
        let status = r.status().as_u16();
        let headers = keep
            .iter()
            .filter_map(|k| {
                r.headers().get(*k).map(|v| (k.to_string(), v.to_str().unwrap_or("").to_string()))
            })
            .collect();
        let body = r.body_mut().with_config().limit(64 << 20).read_to_string().expect("read the body");
        Answer { status, body, headers }
    }

    /// GET `path`.
    pub fn get(&self, path: &str) -> Answer {
        Self::answer(self.agent.get(&format!("{}{path}", self.base)).call(), &["Content-Type"])
    }

    /// GET `path` with the Host header `host`.
    pub fn get_with_host(&self, path: &str, host: &str) -> Answer {
        Self::answer(self.agent.get(&format!("{}{path}", self.base)).header("Host", host).call(), &[])
    }

    /// POST `body` (JSON text) to `path`.
    pub fn post(&self, path: &str, body: &str) -> Answer {
        self.post_with(path, body, &[])
    }

    /// POST `body` to `path` with extra headers (a Content-Type among them
    /// replaces application/json).
    pub fn post_with(&self, path: &str, body: &str, headers: &[(&str, &str)]) -> Answer {
        let mut rq = self.agent.post(&format!("{}{path}", self.base));
        if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("Content-Type")) {
            rq = rq.header("Content-Type", "application/json");
        }
        for (k, v) in headers {
            rq = rq.header(*k, *v);
        }
        Self::answer(rq.send(body), &["Content-Disposition", "X-Flexloop-Warning", "X-Flexloop-File"])
    }

    /// POST `{"values": values}` to `path`; the answer as JSON after checking its status is 200.
    pub fn post_values(&self, path: &str, values: &[f64]) -> Value {
        let a = self.post(path, &serde_json::json!({ "values": values }).to_string());
        assert_eq!(a.status, 200, "POST {path}: {}", a.body);
        a.json()
    }

    /// Raw GET of `path` on a plain TCP stream, read up to the end of its
    /// chunked body (the design's event stream), as text.
    pub fn stream(&self, path: &str) -> String {
        let addr = self.base.trim_start_matches("http://");
        let mut s = std::net::TcpStream::connect(addr).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(300))).ok();
        use std::io::Write;
        write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").expect("send");
        let mut out = Vec::new();
        let mut buf = [0u8; 4096];
        while !out.ends_with(b"\r\n0\r\n\r\n") {
            let n = s.read(&mut buf).expect("read the stream (within 300 s)");
            assert!(n > 0, "the stream closed before its last chunk: {}", String::from_utf8_lossy(&out));
            out.extend_from_slice(&buf[..n]);
        }
        String::from_utf8(out).expect("UTF-8 events")
    }

    /// Send SIGINT (Ctrl-C) and wait for the exit (at most 20 s): the exit
    /// code and what it printed after the banner.
    pub fn interrupt(mut self) -> (Option<i32>, String) {
        let pid = self.child.id().to_string();
        let sent = Command::new("kill").args(["-INT", &pid]).status().expect("kill -INT");
        assert!(sent.success());
        let deadline = std::time::Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(s) = self.child.try_wait().expect("wait") {
                break s;
            }
            assert!(
                std::time::Instant::now() < deadline,
                "flexloop serve did not stop on SIGINT within 20 s"
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        let mut rest = String::new();
        if let Some(mut out) = self.stdout.take() {
            out.read_to_string(&mut rest).ok();
        }
        (status.code(), rest)
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
            for _ in 0..100 {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// `flexloop ARGS` (ending in `--json`) as JSON, whatever its exit code.
pub fn cli_json(args: &[&str]) -> Value {
    let out = super::flexloop(args);
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!("flexloop {args:?}: not JSON ({e}): {}", String::from_utf8_lossy(&out.stderr))
    })
}

/// Coefficients (a JSON array) as `--num`/`--den` take them, at full precision.
pub fn coefficients(v: &Value) -> String {
    v.as_array()
        .expect("coefficients")
        .iter()
        .map(|c| format!("{:?}", c.as_f64().unwrap()))
        .collect::<Vec<_>>()
        .join(",")
}

/// The page's number `a` equal to the command line's `b` to 1e-9 relative
/// (both from the same kernels, reached through other entry points), or
/// both undefined.
pub fn assert_close(a: &Value, b: &Value, what: &str) {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => {
            assert!((x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1.0), "{what}: page {x} vs CLI {y}")
        }
        (None, None) => {}
        _ => panic!("{what}: page {a} vs CLI {b}"),
    }
}

/// `flexloop certify --json`'s verdicts: (requirement, "proved" | "violated" | "undecided").
pub fn certify_verdicts(cert: &Value) -> Vec<(String, String)> {
    cert["requirements"]
        .as_array()
        .expect("certify's requirements")
        .iter()
        .map(|r| (r["requirement"].as_str().unwrap().into(), r["verdict"].as_str().unwrap().to_lowercase()))
        .collect()
}

impl Served {
    /// The page's parameter values as loaded (`/api/state`).
    pub fn values(&self) -> Vec<f64> {
        self.get("/api/state").json()["values"]
            .as_array()
            .expect("values")
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    }
}
