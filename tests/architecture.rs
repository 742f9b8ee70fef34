//! The architecture's rules, checked on the sources: inside each crate no
//! circle of imports between files (a file's module uses another's through
//! `crate::…` or `super::…` paths; a parent module and the files below it
//! are one room and may refer to each other), and no source file over 1,000
//! lines or 60 kB.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 1000;
const MAX_BYTES: u64 = 60 * 1024;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a source file below `src` (`lib.rs`/`main.rs` the
/// root, `a/mod.rs` the module `a`).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Every path written after `crate::` or `super::` in `code` (the code
/// without comments, before its `#[cfg(test)]` part), resolved against the
/// file's module `m`; a brace group `a::{b, c::d}` gives one path per item.
fn referenced_paths(code: &str, m: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let chars: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let at_word_start = i == 0 || !is_ident(chars[i - 1]) && chars[i - 1] != ':';
        let rest: String = chars[i..chars.len().min(i + 7)].iter().collect();
        let base: Option<(Vec<String>, usize)> = if at_word_start && rest.starts_with("crate::") {
            Some((Vec::new(), 7))
        } else if at_word_start && rest.starts_with("super::") {
            let mut k = i;
            let mut ups = 0;
            while chars[k..].iter().collect::<String>().starts_with("super::") {
                ups += 1;
                k += 7;
            }
            Some((m[..m.len().saturating_sub(ups)].to_vec(), k - i))
        } else {
            None
        };
        let Some((prefix, skip)) = base else {
            i += 1;
            continue;
        };
        i += skip;
        let (paths, next) = read_tree(&chars, i, prefix);
        out.extend(paths);
        i = next.max(i + 1);
    }
    out
}

/// The paths of a use tree starting at `i`: `a::b`, `a::{b, c::d}`,
/// `{a, b::c}`.
fn read_tree(chars: &[char], mut i: usize, mut prefix: Vec<String>) -> (Vec<Vec<String>>, usize) {
    loop {
        if i < chars.len() && chars[i] == '{' {
            i += 1;
            let mut all = Vec::new();
            loop {
                while i < chars.len() && (chars[i].is_whitespace() || chars[i] == ',') {
                    i += 1;
                }
                if i >= chars.len() || chars[i] == '}' {
                    return (all, i + 1);
                }
                let (sub, next) = read_tree(chars, i, prefix.clone());
                all.extend(sub);
                i = next.max(i + 1);
            }
        }
        let start = i;
        while i < chars.len() && is_ident(chars[i]) {
            i += 1;
        }
        if i > start {
            prefix.push(chars[start..i].iter().collect());
        }
        if i > start && i + 1 < chars.len() && chars[i] == ':' && chars[i + 1] == ':' {
            i += 2;
            continue;
        }
        return (vec![prefix], i);
    }
}

/// `code` without line comments and without its test module.
fn code_of(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or(text);
    text.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n")
}

/// The circles (strongly connected components of two or more files) of
/// the file-level import graph of one crate.
fn circles(src: &Path) -> Vec<Vec<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeMap<Vec<String>, PathBuf> =
        files.iter().map(|f| (module_of(src, f), f.clone())).collect();
    let mut graph: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (m, f) in &modules {
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        let mut edges = BTreeSet::new();
        for path in referenced_paths(&code, m) {
            // The longest prefix of the path that is a module (file).
            let Some(target) =
                (1..=path.len()).rev().map(|k| path[..k].to_vec()).find(|p| modules.contains_key(p))
            else {
                continue;
            };
            // A module and the files below it are one room.
            if target != *m && !m.starts_with(&target) && !target.starts_with(m) {
                edges.insert(target);
            }
        }
        graph.insert(m.clone(), edges);
    }
    // Tarjan's strongly connected components.
    struct T<'g> {
        g: &'g BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        index: BTreeMap<Vec<String>, usize>,
        low: BTreeMap<Vec<String>, usize>,
        stack: Vec<Vec<String>>,
        on: BTreeSet<Vec<String>>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit(t: &mut T, v: &Vec<String>) {
        t.index.insert(v.clone(), t.next);
        t.low.insert(v.clone(), t.next);
        t.next += 1;
        t.stack.push(v.clone());
        t.on.insert(v.clone());
        for w in t.g[v].clone() {
            if !t.index.contains_key(&w) {
                visit(t, &w);
                let lw = t.low[&w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(&w) {
                let iw = t.index[&w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(&w);
                comp.push(w.join("/"));
                if w == *v {
                    break;
                }
            }
            if comp.len() > 1 {
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g: &graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn crate_sources() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(repo().join("crates"))
        .unwrap()
        .flatten()
        .map(|e| e.path().join("src"))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    dirs
}

#[test]
fn no_crate_has_a_circle_of_imports_between_its_files() {
    let mut found = Vec::new();
    for src in crate_sources() {
        for c in circles(&src) {
            found.push(format!("{}: {}", src.display(), c.join(" ↔ ")));
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

/// The checker itself finds a circle: two files using each other, and one
/// through a brace group and `super::`.
#[test]
fn the_circle_check_sees_crate_and_super_paths_and_brace_groups() {
    let dir = crate::support::scratch("architecture-circle");
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("a")).unwrap();
    std::fs::write(src.join("lib.rs"), "mod a;\nmod b;\n").unwrap();
    std::fs::write(src.join("a/mod.rs"), "mod x;\nmod y;\n").unwrap();
    std::fs::write(src.join("a/x.rs"), "use super::y::f;\n// use crate::b; (a comment)\n").unwrap();
    std::fs::write(src.join("a/y.rs"), "use crate::{b::g, a::x::h};\n").unwrap();
    std::fs::write(src.join("b.rs"), "pub fn g() { crate::a::mod_level(); }\n").unwrap();
    let c = circles(&src);
    assert_eq!(c.len(), 1, "{c:?}");
    let mut names = c[0].clone();
    names.sort();
    assert_eq!(names, ["a/x", "a/y"]);
    // b → a (the parent module, not a file below it) and a/y → b: no circle
    // through b, since a and its files are one room only for each other.
    std::fs::write(src.join("a/x.rs"), "pub fn h() {}\n").unwrap();
    assert!(circles(&src).is_empty(), "{:?}", circles(&src));
}

#[test]
fn no_source_file_is_over_1000_lines_or_60_kb() {
    let mut files = Vec::new();
    for dir in ["crates", "tests", "examples"] {
        rust_files(&repo().join(dir), &mut files);
    }
    let mut over = Vec::new();
    for f in files {
        let bytes = std::fs::metadata(&f).unwrap().len();
        let lines = std::fs::read_to_string(&f).unwrap().lines().count();
        if lines > MAX_LINES || bytes > MAX_BYTES {
            over.push(format!("{}: {lines} lines, {bytes} bytes", f.display()));
        }
    }
    assert!(over.is_empty(), "files over {MAX_LINES} lines or {MAX_BYTES} bytes:\n{}", over.join("\n"));
}
