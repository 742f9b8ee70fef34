//! The HTTP side: a listening socket, a pool of workers answering the page's
//! requests, and the routes (module doc of the crate lists them).
//!
//! tiny_http is synchronous: each worker thread takes one request at a time,
//! computes its answer and writes it; the progress of a design is a
//! server-sent-event stream written by hand on the request's socket
//! (tiny_http's own chunked responses deliver a body only once it is
//! complete).

use crate::job::{End, Progress};
use crate::workbench::{Origin, Workbench};
use crate::{assets, downloads, live};
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::net::SocketAddr;
use std::sync::{Arc, RwLock};
use std::time::Duration;
use tiny_http::{Header, Method, Request, Response};

/// Largest request body accepted, bytes.
const MAX_BODY_BYTES: u64 = 1 << 20;

/// Worker threads answering requests: a design's progress stream holds one,
/// a slider's release sends three at once (evaluate, prove, arm), and a
/// download or certify must not wait behind them.
pub const WORKERS: usize = 8;

/// The page's state: the loaded design and the latest design run.
#[derive(Debug)]
pub struct App {
    workbench: RwLock<Arc<Workbench>>,
    progress: Arc<Progress>,
    /// Progress streams open now (each on its own thread, at most [`MAX_STREAMS`]).
    streams: std::sync::atomic::AtomicUsize,
}

/// Most progress streams open at once (tabs watching a design); beyond, 503.
pub const MAX_STREAMS: usize = 16;

/// Longest wait for a client's next bytes, or for it to take ours: a client
/// that stalls mid-request (or stops reading a stream) frees its worker.
pub const SOCKET_TIMEOUT: Duration = Duration::from_secs(30);

impl App {
    /// The page over `wb`.
    pub fn new(wb: Workbench) -> Arc<App> {
        Arc::new(App {
            workbench: RwLock::new(Arc::new(wb)),
            progress: Arc::new(Progress::default()),
            streams: Default::default(),
        })
    }

    /// The workbench now (a design run replaces it).
    pub fn workbench(&self) -> Arc<Workbench> {
        self.workbench.read().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Start the design of the workbench's design file on its own thread;
    /// Err when there is no design file or a design is running.
    pub fn start_design(self: &Arc<Self>) -> Result<u64, String> {
        let wb = self.workbench();
        let Some(file) = wb.design_file.clone() else {
            return Err(format!(
                "{} is a result: start the page with its design file to design (flexloop serve DESIGN.toml, or {} --design DESIGN.toml)",
                wb.source, wb.source
            ));
        };
        let number = self.progress.begin()?;
        let app = self.clone();
        let source = wb.source.clone();
        std::thread::spawn(move || {
            let progress = app.progress.clone();
            let run = || -> Result<Workbench, String> {
                // The design's parallel search runs on its own threads: the
                // page's evaluations (on rayon's global pool) keep their
                // cores' share instead of queueing behind its tasks.
                let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| e.to_string())?;
                let r = pool
                    .install(|| design::run_with_progress(&file, &|line| progress.line(line)))
                    .map_err(|e| e.to_string())?;
                let text = serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?;
                Workbench::from_result(&source, &text, Some(file.clone()), Origin::Design)
            };
            // A panic in the design is reported to the page, not lost with the thread.
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
                Ok(Ok(wb)) => {
                    *app.workbench.write().unwrap_or_else(|p| p.into_inner()) = Arc::new(wb);
                    app.progress.finish(End::Done);
                }
                Ok(Err(e)) => app.progress.finish(End::Failed(e)),
                Err(_) => {
                    app.progress.finish(End::Failed("internal error in the design (see the terminal)".into()))
                }
            }
        });
        Ok(number)
    }
}

/// What the page needs to lay itself out.
#[derive(Debug, Serialize)]
struct State<'a> {
    source: &'a str,
    origin: Origin,
    structure: &'a str,
    formula: &'a str,
    /// Name, symbol, unit, bounds, log scale, starting value of each parameter.
    parameters: Vec<Parameter<'a>>,
    values: &'a [f64],
    plant: &'static str,
    /// The box in words, e.g. "k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg".
    uncertainty_box: Option<String>,
    gain_margin_db: f64,
    phase_margin_deg: f64,
    sample_time_s: Option<f64>,
    can_design: bool,
    design_running: bool,
    formats: [&'static str; 7],
}

/// A parameter of the structure, its unit the plant's physical one
/// ([`Workbench::units`]).
#[derive(Debug, Serialize)]
struct Parameter<'a> {
    name: &'a str,
    symbol: &'a str,
    unit: &'a str,
    lower: f64,
    upper: f64,
    log_scale: bool,
    initial: f64,
}

fn state_json(app: &App) -> String {
    let wb = app.workbench();
    let r = &wb.result;
    let units = wb.units();
    let parameters = wb
        .parameters
        .iter()
        .zip(&units)
        .map(|(p, unit)| Parameter {
            name: &p.name,
            symbol: &p.symbol,
            unit,
            lower: p.lower,
            upper: p.upper,
            log_scale: p.log_scale,
            initial: p.initial,
        })
        .collect();
    let st = State {
        source: &wb.source,
        origin: wb.origin,
        structure: &r.structure,
        formula: &r.formula,
        parameters,
        values: &wb.values,
        plant: match r.plant {
            design::model_set::PlantSpec::FlexibleJoint(_) => "flexible-joint arm",
            design::model_set::PlantSpec::Parametric(_) => "parametric plant",
            design::model_set::PlantSpec::TransferFunction(_) => "transfer function",
        },
        uncertainty_box: wb.uncertainty_box.as_ref().map(box_text),
        gain_margin_db: r.requirements.gain_margin_db,
        phase_margin_deg: r.requirements.phase_margin_deg,
        sample_time_s: r.requirements.sample_time_s,
        can_design: wb.design_file.is_some(),
        design_running: app.progress.running(),
        formats: export::formats::FORMATS,
    };
    serde_json::to_string(&st).unwrap_or_else(|e| error_json(&e.to_string()))
}

/// "k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg".
fn box_text(b: &design::model_set::UncertaintyBox) -> String {
    let unit = |p: design::model_set::Param| match p.unit() {
        "" => String::new(),
        u => format!(" {u}"),
    };
    let mut parts: Vec<String> = b
        .dims
        .iter()
        .map(|d| {
            format!(
                "{} ∈ [{}, {}]{}",
                d.param.symbol(),
                plant::fmt_g(d.interval.from),
                plant::fmt_g(d.interval.to),
                unit(d.param)
            )
        })
        .collect();
    for (p, v) in &b.lists {
        let v: Vec<String> = v.iter().map(|x| plant::fmt_g(*x)).collect();
        parts.push(format!("{} ∈ {{{}}}{}", p.symbol(), v.join(", "), unit(*p)));
    }
    parts.join(" × ")
}

fn error_json(message: &str) -> String {
    serde_json::json!({ "error": message }).to_string()
}

/// The listening server.
pub struct Server {
    http: tiny_http::Server,
    app: Arc<App>,
    addr: SocketAddr,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").field("addr", &self.addr).finish()
    }
}

/// Listen on `addr` (port 0: any free port) for the page over `app`.
pub fn bind(addr: SocketAddr, app: Arc<App>) -> Result<Server, String> {
    use socket2::{Domain, Protocol, Socket, Type};
    let fail = |e: std::io::Error| format!("cannot listen on {addr}: {e}");
    let socket = Socket::new(Domain::for_address(addr), Type::STREAM, Some(Protocol::TCP)).map_err(fail)?;
    socket.set_reuse_address(true).map_err(fail)?;
    // Accepted sockets inherit these: each small response leaves at once,
    // and a stalled client times out.
    socket.set_tcp_nodelay(true).map_err(fail)?;
    socket.set_read_timeout(Some(SOCKET_TIMEOUT)).map_err(fail)?;
    socket.set_write_timeout(Some(SOCKET_TIMEOUT)).map_err(fail)?;
    socket.bind(&addr.into()).map_err(fail)?;
    socket.listen(128).map_err(fail)?;
    let listener: std::net::TcpListener = socket.into();
    let addr = listener.local_addr().map_err(fail)?;
    let http = tiny_http::Server::from_listener(listener, None)
        .map_err(|e| format!("cannot serve on {addr}: {e}"))?;
    Ok(Server { http, app, addr })
}

impl Server {
    /// The address listened on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Answer requests on [`WORKERS`] threads until [`Server::stop`].
    pub fn run(&self) {
        std::thread::scope(|s| {
            for _ in 0..WORKERS {
                s.spawn(|| {
                    for rq in self.http.incoming_requests() {
                        handle(&self.app, self.addr, rq);
                    }
                });
            }
        });
    }

    /// Make [`Server::run`] return (its workers finish the requests they
    /// hold; progress streams end at once).
    pub fn stop(&self) {
        self.app.progress.stop();
        for _ in 0..WORKERS {
            self.http.unblock();
        }
    }
}

/// A request's JSON body.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Body {
    /// Parameter values, in the order of the state's `parameters`.
    #[serde(default)]
    values: Vec<f64>,
    /// Export format.
    format: Option<String>,
    /// Export arithmetic.
    numeric: Option<String>,
    /// Export sample time, s.
    ts_s: Option<f64>,
}

/// An answer: status, media type, body, extra headers.
struct Answer {
    status: u16,
    media_type: &'static str,
    body: Vec<u8>,
    headers: Vec<(&'static str, String)>,
}

impl Answer {
    fn json(status: u16, body: String) -> Answer {
        Answer { status, media_type: "application/json", body: body.into_bytes(), headers: Vec::new() }
    }
    fn error(status: u16, message: &str) -> Answer {
        Answer::json(status, error_json(message))
    }
    fn of<T: Serialize>(r: Result<T, String>) -> Answer {
        match r {
            Ok(v) => match serde_json::to_string(&v) {
                Ok(s) => Answer::json(200, s),
                Err(e) => Answer::error(500, &e.to_string()),
            },
            Err(e) => Answer::error(400, &e),
        }
    }
}

fn header<'a>(rq: &'a Request, name: &'static str) -> Option<&'a str> {
    rq.headers().iter().find(|h| h.field.equiv(name)).map(|h| h.value.as_str())
}

/// Why a request is refused, if it is (status and message). The page's own
/// requests pass; refused are:
/// - on a loopback server, a Host other than its loopback names: a page from
///   elsewhere that resolves its own name to 127.0.0.1 (DNS rebinding);
/// - a request another site's page sent (an `Origin` other than this
///   server's, or `Sec-Fetch-Site: cross-site`): no other page may design,
///   download or load the machine through it (cross-site request forgery);
/// - a POST whose body is not declared JSON (a cross-site form or a no-cors
///   fetch can send only form or text bodies without asking first).
fn refusal(rq: &Request, addr: SocketAddr) -> Option<(u16, &'static str)> {
    let host = header(rq, "Host").map(str::to_ascii_lowercase);
    if addr.ip().is_loopback() {
        let port = addr.port();
        let mut names =
            vec![format!("127.0.0.1:{port}"), format!("localhost:{port}"), format!("[::1]:{port}")];
        if port == 80 {
            names.extend(["127.0.0.1", "localhost", "[::1]"].map(String::from));
        }
        if !host.as_ref().is_some_and(|h| names.contains(h)) {
            return Some((403, "this server answers pages of 127.0.0.1/localhost only"));
        }
    }
    if let Some(origin) = header(rq, "Origin") {
        if host.as_ref().is_none_or(|h| !origin.eq_ignore_ascii_case(&format!("http://{h}"))) {
            return Some((403, "requests from another site's page are refused"));
        }
    }
    if header(rq, "Sec-Fetch-Site").is_some_and(|s| s.eq_ignore_ascii_case("cross-site")) {
        return Some((403, "requests from another site's page are refused"));
    }
    let json =
        header(rq, "Content-Type").is_some_and(|t| t.to_ascii_lowercase().starts_with("application/json"));
    if *rq.method() == Method::Post && !json {
        return Some((415, "a POST body is JSON: send it with Content-Type: application/json"));
    }
    None
}

fn handle(app: &Arc<App>, addr: SocketAddr, mut rq: Request) {
    if let Some((status, why)) = refusal(&rq, addr) {
        return respond(rq, Answer::error(status, why));
    }
    let url = rq.url().to_string();
    let (path, query) = url.split_once('?').unwrap_or((url.as_str(), ""));
    let method = rq.method().clone();
    if method == Method::Get && path == "/api/design/events" {
        let seen = query.strip_prefix("seen=").and_then(|s| s.parse().ok()).unwrap_or(0);
        // A stream lasts as long as the design: on its own thread, so that
        // watchers never hold the workers the page's requests need.
        use std::sync::atomic::Ordering::SeqCst;
        if app.streams.fetch_add(1, SeqCst) >= MAX_STREAMS {
            app.streams.fetch_sub(1, SeqCst);
            return respond(rq, Answer::error(503, "too many progress streams open"));
        }
        let app = app.clone();
        std::thread::spawn(move || {
            stream_progress(&app, rq, seen);
            app.streams.fetch_sub(1, SeqCst);
        });
        return;
    }
    let body = if method == Method::Post { read_body(&mut rq) } else { Ok(None) };
    // A panic while computing an answer is a bug: the page gets a 500, the
    // worker lives on.
    let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| route(app, &method, path, body)))
        .unwrap_or_else(|_| Answer::error(500, "internal error (see the terminal)"));
    respond(rq, answer)
}

fn read_body(rq: &mut Request) -> Result<Option<Body>, String> {
    let mut text = String::new();
    rq.as_reader()
        .take(MAX_BODY_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("request body: {e}"))?;
    if text.len() as u64 > MAX_BODY_BYTES {
        return Err(format!("request body: more than {MAX_BODY_BYTES} bytes"));
    }
    if text.trim().is_empty() {
        return Ok(None);
    }
    serde_json::from_str(&text).map(Some).map_err(|e| format!("request body: {e}"))
}

fn route(app: &Arc<App>, method: &Method, path: &str, body: Result<Option<Body>, String>) -> Answer {
    let static_file = |media_type: &'static str, text: &'static str| Answer {
        status: 200,
        media_type,
        body: text.as_bytes().to_vec(),
        headers: vec![("Cache-Control", "no-cache".into())],
    };
    match (method, path) {
        (Method::Get, "/" | "/index.html") => static_file("text/html; charset=utf-8", assets::INDEX_HTML),
        (Method::Get, "/app.js") => static_file("text/javascript; charset=utf-8", assets::APP_JS),
        (Method::Get, "/plot.js") => static_file("text/javascript; charset=utf-8", assets::PLOT_JS),
        (Method::Get, "/style.css") => static_file("text/css; charset=utf-8", assets::STYLE_CSS),
        (Method::Get, "/api/state") => Answer::json(200, state_json(app)),
        (Method::Post, "/api/design") => match app.start_design() {
            Ok(n) => Answer::json(202, serde_json::json!({ "run": n }).to_string()),
            Err(e) if app.progress.running() => Answer::error(409, &e),
            Err(e) => Answer::error(400, &e),
        },
        (Method::Post, _) => {
            let body = match body {
                Ok(b) => b.unwrap_or(Body { values: Vec::new(), format: None, numeric: None, ts_s: None }),
                Err(e) => return Answer::error(400, &e),
            };
            let wb = app.workbench();
            let v = &body.values;
            match path {
                "/api/evaluate" => Answer::of(live::evaluate(&wb, v)),
                "/api/prove" => match live::prove(&wb, v) {
                    Ok(Ok(p)) => Answer::of(Ok(p)),
                    Ok(Err(why)) => {
                        Answer::json(200, serde_json::json!({ "values": v, "unavailable": why }).to_string())
                    }
                    Err(e) => Answer::error(400, &e),
                },
                "/api/arm" => Answer::of(live::arm(&wb, v)),
                "/api/certify" => Answer::of(live::certify(&wb, v)),
                "/api/download/result" => download(downloads::result_file(&wb, v)),
                "/api/download/export" => {
                    let format = body.format.as_deref().unwrap_or("json");
                    let numeric =
                        body.numeric.as_deref().unwrap_or(if format == "cmsis" { "f32" } else { "f64" });
                    download(downloads::export_file(&wb, v, format, numeric, body.ts_s))
                }
                _ => Answer::error(404, &format!("no such endpoint: POST {path}")),
            }
        }
        _ => Answer::error(404, &format!("no such page: {path}")),
    }
}

fn download(d: Result<downloads::Download, String>) -> Answer {
    match d {
        Ok(d) => {
            let mut headers = vec![("Content-Disposition", format!("attachment; filename=\"{}\"", d.name))];
            if let Some(w) = &d.warning {
                // Header values are ASCII: the warning's text goes JSON-escaped.
                headers.push(("X-Flexloop-Warning", serde_json::to_string(w).unwrap_or_default()));
            }
            headers.push(("X-Flexloop-File", d.name.clone()));
            Answer { status: 200, media_type: d.media_type, body: d.text.into_bytes(), headers }
        }
        Err(e) => Answer::error(400, &e),
    }
}

fn respond(rq: Request, a: Answer) {
    let mut r = Response::from_data(a.body).with_status_code(a.status);
    let mut add = |k: &str, v: &str| {
        if let Ok(h) = Header::from_bytes(k.as_bytes(), v.as_bytes()) {
            r.add_header(h);
        }
    };
    add("Content-Type", a.media_type);
    // The page and its data come from this server only, and no other page frames it.
    add(
        "Content-Security-Policy",
        "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; frame-ancestors 'none'",
    );
    add("X-Content-Type-Options", "nosniff");
    for (k, v) in &a.headers {
        add(k, &ascii(v));
    }
    // The page may have gone away: nothing to tell it.
    let _ = rq.respond(r);
}

/// `v` (a JSON string literal) with every non-ASCII or control character
/// written as JSON's `\uXXXX` escape (UTF-16, surrogate pairs beyond the
/// basic plane), so that a header value stays ASCII and is still valid JSON.
fn ascii(v: &str) -> String {
    let mut out = String::with_capacity(v.len());
    for c in v.chars() {
        if c.is_ascii() && !c.is_ascii_control() {
            out.push(c);
        } else {
            for unit in c.encode_utf16(&mut [0; 2]) {
                out.push_str(&format!("\\u{unit:04x}"));
            }
        }
    }
    out
}

/// The latest design run's progress as server-sent events, from line `seen`
/// on: `progress` events (one line each), then `done` (the new state) or
/// `failed` (the reason); `idle` when no design ever ran.
fn stream_progress(app: &Arc<App>, rq: Request, mut seen: usize) {
    let mut w = rq.into_writer();
    let head =
        "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream; charset=utf-8\r\nCache-Control: no-store\r\n\
                Connection: close\r\nTransfer-Encoding: chunked\r\n\r\n";
    let chunk = |w: &mut Box<dyn Write + Send>, event: &str, data: &str| -> std::io::Result<()> {
        let text = if event.is_empty() {
            ": keep-alive\n\n".to_string()
        } else {
            format!("event: {event}\ndata: {data}\n\n")
        };
        write!(w, "{:x}\r\n{text}\r\n", text.len())?;
        w.flush()
    };
    let mut stream = |w: &mut Box<dyn Write + Send>| -> std::io::Result<()> {
        w.write_all(head.as_bytes())?;
        loop {
            let u = app.progress.after(seen, Duration::from_secs(10));
            if u.stopping {
                return chunk(w, "failed", &error_json("the server stopped"));
            }
            if u.number == 0 {
                return chunk(w, "idle", "{}");
            }
            for line in &u.lines {
                chunk(w, "progress", &serde_json::to_string(line).unwrap_or_default())?;
            }
            seen += u.lines.len();
            match u.end {
                Some(End::Done) => return chunk(w, "done", &state_json(app)),
                Some(End::Failed(e)) => return chunk(w, "failed", &error_json(&e)),
                None if u.lines.is_empty() => chunk(w, "", "")?,
                None => {}
            }
        }
    };
    // A page that left mid-stream closes the socket: nothing more to do.
    if stream(&mut w).is_ok() {
        let _ = w.write_all(b"0\r\n\r\n").and_then(|_| w.flush());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warning_header_is_ascii_json_that_reads_back_as_the_text() {
        let text = "the q15 law fails 3 requirements (e.g. gain_margin_db: −1.2 dB < 20 dB; 𝛼 < 0.7)";
        let header = ascii(&serde_json::to_string(text).unwrap());
        assert!(header.is_ascii(), "{header}");
        assert_eq!(serde_json::from_str::<String>(&header).unwrap(), text);
    }

    #[test]
    fn the_box_is_written_with_its_units() {
        let bx = design::model_set::ModelSetSpec::paper_box()
            .uncertainty_box(&design::model_set::PlantSpec::default())
            .unwrap()
            .unwrap();
        assert_eq!(box_text(&bx), "k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg");
    }
}
