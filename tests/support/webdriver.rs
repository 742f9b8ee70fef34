//! A minimal, synchronous W3C WebDriver client for the page tests: it starts
//! Debian's `chromedriver` on a free port, opens one headless-Chromium session
//! and drives it over HTTP (ureq, no async runtime). Every call has a timeout,
//! so a hung browser fails the test with a message instead of hanging CI; a
//! WebDriver error (`{"value":{"error":..,"message":..}}`) becomes a panic that
//! names the command, the error and its message.
//!
//! Teardown (the `Drop` of [`Browser`]) deletes the session and then asks
//! chromedriver to exit with its `GET /shutdown`: killing chromedriver instead
//! would orphan the Chromium processes it started.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::{json, Value};

/// The key under which the W3C protocol carries an element reference.
const ELEMENT_KEY: &str = "element-6066-11e4-a52e-4f735466cecf";
/// How long chromedriver may take to print its port.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// The limit of one HTTP exchange with chromedriver (connect, send, receive).
/// Longer than the session's script and page-load timeouts, so that a slow
/// script or page is reported by WebDriver itself first.
const HTTP_TIMEOUT: Duration = Duration::from_secs(60);
/// The session's script timeout (`execute_async`) and page-load timeout.
const SCRIPT_TIMEOUT_MS: u64 = 30_000;
const PAGE_LOAD_TIMEOUT_MS: u64 = 30_000;
/// The limit of each HTTP exchange during teardown.
const TEARDOWN_TIMEOUT: Duration = Duration::from_secs(10);
/// How long chromedriver may take to exit after `/shutdown` before it is killed.
const EXIT_TIMEOUT: Duration = Duration::from_secs(10);
/// The largest response body read (a screenshot is a few hundred kB of base64).
const BODY_LIMIT: u64 = 256 * 1024 * 1024;
/// The number of pointer moves a drag is split into (each fires `input` on a
/// range slider), and the duration of each, in milliseconds.
const DRAG_STEPS: i64 = 6;
const DRAG_STEP_MS: u64 = 20;

/// A WebDriver element reference: the element id chromedriver handed out.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Element(pub String);

impl Element {
    /// The element as a script argument (`arguments[i]` is then the DOM node)
    /// or as an action's origin: `{"element-6066-11e4-a52e-4f735466cecf": id}`.
    pub fn to_json(&self) -> Value {
        json!({ ELEMENT_KEY: self.0 })
    }
}

/// A WebDriver error: the HTTP status, the W3C error code (e.g. `no such
/// element`, `javascript error`) and chromedriver's message.
#[derive(Debug)]
struct WdError {
    status: u16,
    error: String,
    message: String,
}

/// The chromedriver process and the HTTP client talking to it. Its `Drop`
/// shuts chromedriver down, so it also cleans up when the session could not
/// be created.
struct Driver {
    child: Child,
    /// `http://127.0.0.1:PORT`.
    base: String,
    agent: ureq::Agent,
}

/// One headless-Chromium session driven through chromedriver. Dropping it
/// deletes the session and shuts chromedriver down.
pub struct Browser {
    // Dropped after `Browser::drop` has deleted the session.
    driver: Driver,
    session: String,
}

/// The first of the files `names` found in a directory of `PATH`.
fn on_path(names: &[&str]) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).flat_map(|d| names.iter().map(move |n| d.join(n))).find(|p| p.is_file())
}

/// An HTTP agent: WebDriver's error statuses are read as bodies, every
/// exchange is bounded by `timeout`, and no proxy from the environment is used
/// (chromedriver listens on the loopback interface).
fn agent(timeout: Duration) -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .proxy(None)
        .timeout_global(Some(timeout))
        .timeout_connect(Some(Duration::from_secs(10)))
        .build()
        .into()
}

/// Percent-encode `s` for a URL path segment.
fn encode_segment(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

impl Driver {
    /// Start `chromedriver --port=0` and read the port it chose from its
    /// standard output.
    fn start(chromedriver: &Path) -> Driver {
        let mut child = Command::new(chromedriver)
            .arg("--port=0")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", chromedriver.display()));
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        // Forwards every line, then keeps draining the pipe (a full pipe would
        // block chromedriver) until chromedriver and its browsers have exited.
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                let _ = tx.send(line);
            }
        });
        let deadline = Instant::now() + STARTUP_TIMEOUT;
        let mut seen = Vec::new();
        let port = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(line) => {
                    // Not the first line "Starting ChromeDriver … on port 0".
                    if let Some(rest) = line.split("started successfully on port ").nth(1) {
                        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
                        match digits.parse::<u16>() {
                            Ok(p) if p != 0 => break p,
                            _ => {}
                        }
                    }
                    seen.push(line);
                }
                Err(e) => {
                    let _ = child.kill();
                    let status = child.wait();
                    panic!(
                        "chromedriver did not report its port ({}; exit status {status:?}); its output:\n{}",
                        match e {
                            mpsc::RecvTimeoutError::Timeout => format!("timed out after {STARTUP_TIMEOUT:?}"),
                            mpsc::RecvTimeoutError::Disconnected => "its output ended".to_string(),
                        },
                        seen.join("\n")
                    );
                }
            }
        };
        Driver { child, base: format!("http://127.0.0.1:{port}"), agent: agent(HTTP_TIMEOUT) }
    }

    /// Send one command: `method` (GET, POST or DELETE) on `path` (below the
    /// base URL) with the JSON `body` (POST only); the response's `value`.
    fn send(
        &self,
        agent: &ureq::Agent,
        method: &str,
        path: &str,
        body: Option<&Value>,
    ) -> Result<Value, WdError> {
        let url = format!("{}{path}", self.base);
        let transport =
            |e: ureq::Error| WdError { status: 0, error: "transport".into(), message: e.to_string() };
        let resp = match method {
            "GET" => agent.get(&url).call(),
            "DELETE" => agent.delete(&url).call(),
            "POST" => agent.post(&url).send_json(body.cloned().unwrap_or_else(|| json!({}))),
            _ => unreachable!("HTTP method {method}"),
        };
        let mut resp = resp.map_err(transport)?;
        let status = resp.status().as_u16();
        let text = resp.body_mut().with_config().limit(BODY_LIMIT).read_to_string().map_err(transport)?;
        let parsed: Value = serde_json::from_str(&text).map_err(|e| WdError {
            status,
            error: "invalid response".into(),
            message: format!("{e}: {}", text.chars().take(500).collect::<String>()),
        })?;
        let mut value = parsed.get("value").cloned().unwrap_or(Value::Null);
        if !(200..300).contains(&status) || value.get("error").is_some_and(Value::is_string) {
            let field = |k: &str| value.get(k).and_then(Value::as_str).unwrap_or("").to_string();
            return Err(WdError { status, error: field("error"), message: field("message") });
        }
        Ok(value.take())
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let quick = agent(TEARDOWN_TIMEOUT);
        let _ = self.send(&quick, "GET", "/shutdown", None);
        let deadline = Instant::now() + EXIT_TIMEOUT;
        loop {
            match self.child.try_wait() {
                Ok(Some(_)) => return,
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
                _ => break,
            }
        }
        // Last resort: chromedriver ignored /shutdown.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    /// Start chromedriver and a headless Chromium whose window is `width` ×
    /// `height` CSS pixels. `None` when `chromedriver` or `chromium` (or
    /// `chromium-browser`) is not on `PATH`: the caller then calls
    /// `support::skip::skip` and returns. Panics on any other failure.
    pub fn start(width: u32, height: u32) -> Option<Browser> {
        let chromedriver = on_path(&["chromedriver"])?;
        on_path(&["chromium", "chromium-browser"])?;
        let driver = Driver::start(&chromedriver);
        let caps = json!({
            "capabilities": {
                "alwaysMatch": {
                    "browserName": "chrome",
                    "timeouts": {
                        "script": SCRIPT_TIMEOUT_MS,
                        "pageLoad": PAGE_LOAD_TIMEOUT_MS,
                        "implicit": 0,
                    },
                    "goog:chromeOptions": {
                        "args": [
                            "--headless=new",
                            "--no-sandbox",
                            "--disable-gpu",
                            "--disable-dev-shm-usage",
                            format!("--window-size={width},{height}"),
                        ],
                    },
                },
            },
        });
        let value = driver
            .send(&driver.agent, "POST", "/session", Some(&caps))
            .unwrap_or_else(|e| panic!("WebDriver new session: {} ({}): {}", e.error, e.status, e.message));
        let session = value
            .get("sessionId")
            .and_then(Value::as_str)
            .unwrap_or_else(|| panic!("WebDriver new session: no sessionId in {value}"))
            .to_string();
        Some(Browser { driver, session })
    }

    /// Run a session command (`path` below `/session/{id}`); panics with the
    /// command and the WebDriver error.
    fn cmd(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        self.try_cmd(method, path, body).unwrap_or_else(|e| {
            panic!("WebDriver {method} {path}: {} ({}): {}", e.error, e.status, e.message)
        })
    }

    fn try_cmd(&self, method: &str, path: &str, body: Option<Value>) -> Result<Value, WdError> {
        let full = format!("/session/{}{path}", self.session);
        self.driver.send(&self.driver.agent, method, &full, body.as_ref())
    }

    /// The element id in a WebDriver element reference.
    fn element_of(v: &Value) -> Element {
        let id = v.get(ELEMENT_KEY).and_then(Value::as_str);
        Element(id.unwrap_or_else(|| panic!("not an element reference: {v}")).to_string())
    }

    /// Navigate to `url` (http:, file: or data:) and wait until it has loaded.
    pub fn goto(&self, url: &str) {
        self.cmd("POST", "/url", Some(json!({ "url": url })));
    }

    /// The first element matching the CSS selector `css`; panics naming the
    /// selector when there is none (no implicit wait).
    pub fn find(&self, css: &str) -> Element {
        match self.try_cmd("POST", "/element", Some(json!({"using": "css selector", "value": css}))) {
            Ok(v) => Self::element_of(&v),
            Err(e) if e.error == "no such element" => panic!("no element matches the selector {css:?}"),
            Err(e) => panic!("WebDriver find {css:?}: {} ({}): {}", e.error, e.status, e.message),
        }
    }

    /// Every element matching the CSS selector `css`, in document order
    /// (empty when none does).
    pub fn find_all(&self, css: &str) -> Vec<Element> {
        let v = self.cmd("POST", "/elements", Some(json!({"using": "css selector", "value": css})));
        v.as_array()
            .unwrap_or_else(|| panic!("find_all {css:?}: not a list: {v}"))
            .iter()
            .map(Self::element_of)
            .collect()
    }

    /// The attribute `name` of `e` as written in the document (`None` when
    /// absent). Not the live property: for an `<input>` edited by typing,
    /// read `arguments[0].value` with [`Browser::execute`] instead.
    pub fn attribute(&self, e: &Element, name: &str) -> Option<String> {
        let path = format!("/element/{}/attribute/{}", e.0, encode_segment(name));
        match self.cmd("GET", &path, None) {
            Value::Null => None,
            Value::String(s) => Some(s),
            other => Some(other.to_string()),
        }
    }

    /// The rendered (visible) text of `e`.
    pub fn text(&self, e: &Element) -> String {
        let v = self.cmd("GET", &format!("/element/{}/text", e.0), None);
        v.as_str().unwrap_or_else(|| panic!("element text is not a string: {v}")).to_string()
    }

    /// Click the centre of `e` (scrolled into view first).
    pub fn click(&self, e: &Element) {
        self.cmd("POST", &format!("/element/{}/click", e.0), Some(json!({})));
    }

    /// Empty the editable element `e` (an `<input>` or `<textarea>`).
    pub fn clear(&self, e: &Element) {
        self.cmd("POST", &format!("/element/{}/clear", e.0), Some(json!({})));
    }

    /// Focus `e` and type `text` into it, key by key (each key fires the
    /// keyboard and `input` events).
    pub fn type_text(&self, e: &Element, text: &str) {
        self.cmd("POST", &format!("/element/{}/value", e.0), Some(json!({ "text": text })));
    }

    /// Run `script` as the body of a function (`return …` gives the result;
    /// `arguments[i]` are `args`, [`Element::to_json`] passes an element) and
    /// return its result as JSON (a DOM element comes back as an element
    /// reference). Panics with the JavaScript error when the script throws.
    pub fn execute(&self, script: &str, args: Vec<Value>) -> Value {
        self.cmd("POST", "/execute/sync", Some(json!({ "script": script, "args": args })))
    }

    /// Like [`Browser::execute`], but the script ends by calling the callback
    /// passed as its last argument (`arguments[arguments.length - 1](result)`);
    /// its argument is returned. Panics after the session's script timeout
    /// (30 s) when the callback is never called.
    pub fn execute_async(&self, script: &str, args: Vec<Value>) -> Value {
        self.cmd("POST", "/execute/async", Some(json!({ "script": script, "args": args })))
    }

    /// Perform the pointer actions `steps` of the mouse input source.
    fn pointer(&self, steps: Vec<Value>) {
        let actions = json!({
            "actions": [{
                "type": "pointer",
                "id": "mouse",
                "parameters": { "pointerType": "mouse" },
                "actions": steps,
            }],
        });
        self.cmd("POST", "/actions", Some(actions));
    }

    /// The actions pointer-move to the centre of `e`, button down, then
    /// [`DRAG_STEPS`] relative moves adding up to (`dx`, `dy`) pixels.
    fn press_steps(e: &Element, dx: i64, dy: i64) -> Vec<Value> {
        let mut steps = vec![
            json!({"type": "pointerMove", "duration": 0, "origin": e.to_json(), "x": 0, "y": 0}),
            json!({"type": "pointerDown", "button": 0}),
        ];
        let (mut x, mut y) = (0, 0);
        for i in 1..=DRAG_STEPS {
            let (nx, ny) = (dx * i / DRAG_STEPS, dy * i / DRAG_STEPS);
            steps.push(json!({
                "type": "pointerMove",
                "duration": DRAG_STEP_MS,
                "origin": "pointer",
                "x": nx - x,
                "y": ny - y,
            }));
            (x, y) = (nx, ny);
        }
        steps
    }

    /// Drag the element (e.g. an `<input type=range>`) with the mouse: button
    /// down at its centre, moves adding up to `dx` right and `dy` down (CSS
    /// pixels), button up.
    pub fn drag_by(&self, e: &Element, dx: i64, dy: i64) {
        let mut steps = Self::press_steps(e, dx, dy);
        steps.push(json!({"type": "pointerUp", "button": 0}));
        self.pointer(steps);
        self.cmd("DELETE", "/actions", None);
    }

    /// Press the mouse button at the centre of `e` and move `dx` CSS pixels
    /// to the right, without releasing it; [`Browser::release`] ends the drag.
    pub fn press_and_move(&self, e: &Element, dx: i64) {
        self.pointer(Self::press_steps(e, dx, 0));
    }

    /// Release the mouse button pressed by [`Browser::press_and_move`] (where
    /// the pointer now is) and reset the input state.
    pub fn release(&self) {
        self.pointer(vec![json!({"type": "pointerUp", "button": 0})]);
        self.cmd("DELETE", "/actions", None);
    }

    /// Run `script` (as in [`Browser::execute`], without arguments) every 50 ms
    /// until `done` holds for its result, and return that result. Panics,
    /// naming `what` and the last result, after `timeout`.
    pub fn wait_for(
        &self,
        what: &str,
        timeout: Duration,
        script: &str,
        done: impl Fn(&Value) -> bool,
    ) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            let v = self.execute(script, vec![]);
            if done(&v) {
                return v;
            }
            if Instant::now() >= deadline {
                panic!("timed out after {timeout:?} waiting for {what}; the last result was {v}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// A PNG screenshot of the viewport (in device pixels).
    pub fn screenshot_png(&self) -> Vec<u8> {
        let v = self.cmd("GET", "/screenshot", None);
        let b64 = v.as_str().unwrap_or_else(|| panic!("screenshot is not a string: {v}"));
        base64::engine::general_purpose::STANDARD.decode(b64).expect("screenshot is not base64")
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        // Then `driver` drops: /shutdown and reaping chromedriver.
        let quick = agent(TEARDOWN_TIMEOUT);
        let path = format!("/session/{}", self.session);
        let _ = self.driver.send(&quick, "DELETE", &path, None);
    }
}

/// Percent-encode `html` into a `data:text/html` URL.
fn data_url(html: &str) -> String {
    format!("data:text/html;charset=utf-8,{}", encode_segment(html))
}

#[test]
fn webdriver_client_drives_headless_chromium() {
    let t0 = Instant::now();
    let Some(b) = Browser::start(800, 600) else {
        crate::support::skip::skip(
            "webdriver_client_drives_headless_chromium",
            "the WebDriver client check",
            "chromedriver or chromium not installed (apt-get install -y chromium chromium-driver)",
        );
        return;
    };
    let started = t0.elapsed();
    let page = r#"<!doctype html><html><body style="margin:0">
<input type=range min=0 max=100 value=50 id=r style="display:block;width:400px;margin:20px;padding:0">
<p id=out>50 0 0</p>
<input type=text id=t>
<svg width=20 height=20><path id=p d="M0 0 L10 10" stroke=black /></svg>
<script>
var inputs = 0, changes = 0, r = document.getElementById('r');
function show() { document.getElementById('out').textContent = r.value + ' ' + inputs + ' ' + changes; }
r.oninput = function () { inputs++; show(); };
r.onchange = function () { changes++; show(); };
</script></body></html>"#;
    b.goto(&data_url(page));
    let state = "return [Number(r.value), inputs, changes];";
    let nums =
        |v: &Value| -> Vec<i64> { v.as_array().unwrap().iter().map(|x| x.as_i64().unwrap()).collect() };

    // Attributes, text, find_all and a missing selector.
    let path = b.find("#p");
    assert_eq!(b.attribute(&path, "d").as_deref(), Some("M0 0 L10 10"));
    assert_eq!(b.attribute(&path, "no-such-attribute"), None);
    assert_eq!(b.find_all("input").len(), 2);
    assert!(b.find_all(".absent").is_empty());
    assert_eq!(b.text(&b.find("#out")), "50 0 0");
    let missing = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| b.find("#absent")));
    let msg = missing.expect_err("find of an absent selector must panic");
    let msg = msg.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(msg.contains("#absent"), "the panic names the selector: {msg}");

    // A held drag fires `input` while moving and `change` only on release.
    let r = b.find("#r");
    b.press_and_move(&r, 60);
    let during =
        nums(&b.wait_for("input events during the drag", Duration::from_secs(5), state, |v| nums(v)[1] > 0));
    assert!(during[0] > 50, "the slider moved right: {during:?}");
    assert_eq!(during[2], 0, "no change event before the release: {during:?}");
    b.release();
    let after =
        nums(&b.wait_for("the change event on release", Duration::from_secs(5), state, |v| nums(v)[2] > 0));
    assert_eq!(after[2], 1, "one change event: {after:?}");
    // 60 px of a 400 px, 0..100 slider: about 15 steps.
    assert!((58..=72).contains(&after[0]), "value after +60 px: {after:?}");
    // A whole drag back.
    b.drag_by(&r, -60, 0);
    let back =
        nums(&b.wait_for("the second change event", Duration::from_secs(5), state, |v| nums(v)[2] > 1));
    assert!(back[0] < after[0] && back[1] > after[1], "dragged back: {after:?} -> {back:?}");
    assert_eq!(b.text(&b.find("#out")), format!("{} {} {}", back[0], back[1], back[2]));

    // Typing, clicking and clearing.
    let t = b.find("#t");
    b.click(&t);
    b.type_text(&t, "héllo 1.5");
    assert_eq!(b.execute("return arguments[0].value;", vec![t.to_json()]), json!("héllo 1.5"));
    // The attribute, not the property: the field has no `value` attribute.
    assert_eq!(b.attribute(&t, "value"), None);
    b.clear(&t);
    assert_eq!(b.execute("return document.getElementById('t').value;", vec![]), json!(""));

    // Scripts: arguments, an element round trip, async, a thrown error.
    assert_eq!(b.execute("return arguments[0] + arguments[1];", vec![json!(2), json!(3)]), json!(5));
    let same = b.execute("return document.getElementById('p');", vec![]);
    assert_eq!(Browser::element_of(&same), path);
    let slow = "var done = arguments[arguments.length - 1], x = arguments[0];\
                setTimeout(function () { done({twice: 2 * x}); }, 50);";
    assert_eq!(b.execute_async(slow, vec![json!(21)]), json!({"twice": 42}));
    let thrown = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        b.execute("throw new Error('boom');", vec![])
    }));
    let msg = thrown.expect_err("a throwing script must panic");
    let msg = msg.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(msg.contains("javascript error") && msg.contains("boom"), "{msg}");

    // The screenshot is a PNG of the viewport.
    let png = b.screenshot_png();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&png[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(png[i..i + 4].try_into().unwrap());
    let (w, h) = (be(16), be(20));
    let view = b.execute("return [innerWidth, innerHeight, devicePixelRatio];", vec![]);
    let (vw, vh, dpr) = (view[0].as_f64().unwrap(), view[1].as_f64().unwrap(), view[2].as_f64().unwrap());
    assert!(w > 0 && h > 0);
    assert_eq!((w as f64, h as f64), ((vw * dpr).round(), (vh * dpr).round()), "screenshot = viewport");
    println!(
        "webdriver: started in {:.2} s, whole check {:.2} s; window 800 x 600, viewport {vw} x {vh} \
         (dpr {dpr}), screenshot {w} x {h}, {} bytes; slider {during:?} -> {after:?} -> {back:?}",
        started.as_secs_f64(),
        t0.elapsed().as_secs_f64(),
        png.len(),
    );
}
