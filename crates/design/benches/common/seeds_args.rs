//! The command line of the per-seed bench binaries: `[--seeds N] [STRUCTURE ...]`
//! (other flags, such as cargo's `--bench`, are ignored).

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
