//! What the per-seed bench binaries share: their command line
//! `[--seeds N] [STRUCTURE ...]` (other flags, such as cargo's `--bench`, are
//! ignored) and the worst value of a requirement over the box.

/// (`--seeds N`, or `default_seeds`; the structures named, in order).
pub fn parse(default_seeds: u64) -> (u64, Vec<String>) {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let mut seeds = default_seeds;
    let mut structures = Vec::new();
    let mut i = 0;
    while i < argv.len() {
        match argv[i].as_str() {
            "--seeds" => {
                seeds = argv.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(default_seeds);
                i += 1;
            }
            a if a.starts_with('-') => {}
            a => structures.push(a.to_string()),
        }
        i += 1;
    }
    (seeds, structures)
}

/// The worst value over the box of requirement `name` in a design result,
/// to 3 decimals ("—" when the box check has none).
pub fn worst_in_box(r: &design::DesignResult, name: &str) -> String {
    r.box_check
        .as_ref()
        .and_then(|b| b.worst.iter().find(|w| w.requirement == name))
        .and_then(|w| w.value)
        .map_or("—".to_string(), |v| format!("{v:.3}"))
}
