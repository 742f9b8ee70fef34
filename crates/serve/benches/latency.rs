//! Latency of the interactive page: from a slider change to the updated
//! numbers and plots, for the default box (k ∈ [10, 55] × M ∈ [0.3, 1.2]:
//! the result's 5 scenarios plus the grid's worst points drawn, the 12 × 12
//! grid checked). Measured at the HTTP endpoint (`POST /api/evaluate` on
//! loopback, the whole JSON read), and the evaluation alone; the proof on
//! release beside them. Target: under 50 ms at the endpoint.

use criterion::{criterion_group, criterion_main, Criterion};
use std::io::{Read, Write};
use std::sync::Arc;

const RESULT: &str = include_str!("../../../tests/reference/paper_robust_result.json");

/// One HTTP/1.1 POST on a fresh connection; the body of the answer.
fn post(addr: std::net::SocketAddr, path: &str, body: &str) -> Vec<u8> {
    let mut s = std::net::TcpStream::connect(addr).expect("connect");
    s.set_nodelay(true).ok();
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .expect("send");
    let mut out = Vec::new();
    s.read_to_end(&mut out).expect("read");
    assert!(out.starts_with(b"HTTP/1.1 200"), "{}", String::from_utf8_lossy(&out[..out.len().min(300)]));
    out
}

fn latency(c: &mut Criterion) {
    let wb = serve::Workbench::from_result("paper_robust_result.json", RESULT, None, serve::Origin::Result)
        .expect("the default result loads");
    // A slider moved: Kd 10 % up.
    let mut values = wb.values.clone();
    values[0] *= 1.1;
    let app = serve::App::new(wb);
    let server = Arc::new(serve::bind("127.0.0.1:0".parse().unwrap(), app.clone()).expect("bind"));
    let addr = server.addr();
    let s = server.clone();
    let handle = std::thread::spawn(move || s.run());
    let body = serde_json::json!({ "values": values }).to_string();
    let size = post(addr, "/api/evaluate", &body).len();
    eprintln!("POST /api/evaluate answers {size} bytes");
    let mut g = c.benchmark_group("serve");
    g.sample_size(30);
    g.bench_function("POST /api/evaluate (5 scenarios + worst points, 12x12 grid)", |b| {
        b.iter(|| post(addr, "/api/evaluate", &body))
    });
    let wb = app.workbench();
    g.bench_function("live::evaluate alone", |b| b.iter(|| serve::live::evaluate(&wb, &values).unwrap()));
    g.sample_size(10);
    g.bench_function("POST /api/prove (box proof on release)", |b| {
        b.iter(|| post(addr, "/api/prove", &body))
    });
    g.finish();
    server.stop();
    handle.join().unwrap();
}

criterion_group!(benches, latency);
criterion_main!(benches);
