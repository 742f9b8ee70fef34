//! README.md stays a short guide and the details stay in the commands' long
//! help (`flexloop CMD --help`):
//! - README has at most [`MAX_LINES`] lines;
//! - no Markdown table cell renders over two lines: a cell's text (between
//!   unescaped `|`, trimmed, counted in characters) is at most
//!   2 × [`RENDERED_COLUMNS`] characters;
//! - every subcommand `flexloop --help` lists has its row in README's command
//!   table (a first cell starting with `` `flexloop NAME``);
//! - `flexloop CMD --help` says more than `flexloop CMD -h` for every
//!   subcommand.

use crate::support::flexloop;

/// Longest README, in lines.
const MAX_LINES: usize = 220;
/// Width of a rendered line of a table cell, in characters: a cell longer
/// than two of these renders over more than two lines.
const RENDERED_COLUMNS: usize = 110;

fn readme() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
    std::fs::read_to_string(path).expect("read README.md")
}

/// The cells of a Markdown table row (`| a | b |`), split at `|` not
/// escaped as `\|`, trimmed; `None` for a line that is not a table row.
fn table_cells(line: &str) -> Option<Vec<String>> {
    let t = line.trim();
    if !t.starts_with('|') {
        return None;
    }
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut chars = t[1..].chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cell.push('|');
                chars.next();
            }
            '|' => cells.push(std::mem::take(&mut cell).trim().to_string()),
            _ => cell.push(c),
        }
    }
    if !cell.trim().is_empty() {
        cells.push(cell.trim().to_string());
    }
    Some(cells)
}

/// The subcommands `flexloop --help` lists (its `Commands:` section, without
/// clap's `help`).
fn subcommands() -> Vec<String> {
    let o = flexloop(&["--help"]);
    assert!(o.status.success(), "flexloop --help failed");
    let help = String::from_utf8_lossy(&o.stdout).into_owned();
    let names: Vec<String> = help
        .lines()
        .skip_while(|l| l.trim() != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "help")
        .collect();
    assert!(names.len() >= 9, "flexloop --help lists too few commands: {names:?}\n{help}");
    names
}

#[test]
fn readme_is_at_most_220_lines() {
    let n = readme().lines().count();
    assert!(n <= MAX_LINES, "README.md has {n} lines, more than {MAX_LINES}: move details into `--help`");
}

#[test]
fn readme_table_cells_render_on_at_most_two_lines() {
    let text = readme();
    let mut rows = 0;
    for (i, line) in text.lines().enumerate() {
        let Some(cells) = table_cells(line) else { continue };
        rows += 1;
        for cell in cells {
            let n = cell.chars().count();
            assert!(
                n <= 2 * RENDERED_COLUMNS,
                "README.md line {}: a table cell of {n} characters (over two lines of {RENDERED_COLUMNS}): {cell}",
                i + 1
            );
        }
    }
    assert!(rows > 0, "README.md has no table");
}

#[test]
fn readme_command_table_lists_every_subcommand() {
    let text = readme();
    let firsts: Vec<String> =
        text.lines().filter_map(table_cells).filter_map(|c| c.into_iter().next()).collect();
    for name in subcommands() {
        let want = format!("`flexloop {name}");
        assert!(
            firsts.iter().any(|c| c == &format!("{want}`") || c.starts_with(&format!("{want} "))),
            "README.md's command table has no row for `flexloop {name}`"
        );
    }
}

/// The description `flexloop CMD --help` or `-h` prints before `Usage:`.
fn description(out: &[u8]) -> String {
    let text = String::from_utf8_lossy(out);
    text[..text.find("Usage:").unwrap_or(text.len())].trim().to_string()
}

#[test]
fn readme_every_subcommand_has_a_long_help() {
    for name in subcommands() {
        let short = flexloop(&[&name, "-h"]);
        let long = flexloop(&[&name, "--help"]);
        assert!(short.status.success() && long.status.success(), "{name} -h / --help failed");
        let (s, l) = (short.stdout.len(), long.stdout.len());
        assert!(l > s, "`flexloop {name} --help` ({l} bytes) is not longer than `-h` ({s} bytes)");
        // Longer not only through the options' long texts: the description itself.
        let (ds, dl) = (description(&short.stdout), description(&long.stdout));
        assert!(
            dl.chars().count() > ds.chars().count(),
            "`flexloop {name} --help` has no long description beyond `-h`'s {ds:?}"
        );
    }
}
