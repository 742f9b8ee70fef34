//! Fitting text output to the terminal: the output width (the terminal's
//! columns, 100 when stdout is not a terminal, unlimited with `--wide`), text
//! tables whose text cells wrap inside their column and which split into
//! column groups repeating the key columns when they still do not fit (as
//! pandas and R print wide data frames), and prose wrapped at word boundaries
//! with a hanging indent. Every command's text output goes through here.

use std::sync::OnceLock;

/// Width used when stdout is not a terminal (a pipe, a file), columns.
pub const DEFAULT_WIDTH: usize = 100;

static WIDTH: OnceLock<Option<usize>> = OnceLock::new();

/// Decide the output width once, at start-up: `None` (no limit) with `--wide`.
pub fn init(wide: bool) {
    let _ = WIDTH.set(if wide { None } else { Some(detect_width()) });
}

/// The output width in columns (characters), `None` for no limit.
pub fn width() -> Option<usize> {
    *WIDTH.get_or_init(|| Some(detect_width()))
}

/// The terminal's columns when stdout is a terminal (the window size, else
/// `COLUMNS`), otherwise [`DEFAULT_WIDTH`].
fn detect_width() -> usize {
    use std::io::IsTerminal;
    if !std::io::stdout().is_terminal() {
        return DEFAULT_WIDTH;
    }
    terminal_columns()
        .or_else(|| std::env::var("COLUMNS").ok().and_then(|c| c.trim().parse().ok()))
        .filter(|&c: &usize| c >= 20)
        .unwrap_or(DEFAULT_WIDTH)
}

#[cfg(unix)]
fn terminal_columns() -> Option<usize> {
    // SAFETY: TIOCGWINSZ writes one `winsize` into the struct we own.
    let mut ws: libc::winsize = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::ioctl(libc::STDOUT_FILENO, libc::TIOCGWINSZ, &mut ws) };
    (r == 0 && ws.ws_col > 0).then_some(ws.ws_col as usize)
}

#[cfg(not(unix))]
fn terminal_columns() -> Option<usize> {
    None
}

/// Width of `s` in columns: one per character.
fn cols(s: &str) -> usize {
    s.chars().count()
}

/// Indent of a wrapped cell's continuation lines.
const CELL_CONTINUATION: &str = "  ";

/// Narrowest a wrapped text column is made (or its natural width when
/// smaller): below it a sentence reads a word or two per line, and the
/// table is split into column groups instead.
const TEXT_MIN_WIDTH: usize = 30;

/// How a column is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Identifies the row (a model, a requirement): never wrapped, repeated
    /// in every column group. Key columns come first.
    Key,
    /// A key column of words (a quantity's name): repeated in every column
    /// group like [`Kind::Key`], wrapped like [`Kind::Text`].
    Label,
    /// A number (or a short token): never wrapped or cut.
    Num,
    /// Text: wraps at spaces (preferably at "; ") inside its column.
    Text,
}

/// Alignment of a column's cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

#[derive(Debug, Clone)]
struct Column {
    header: String,
    kind: Kind,
    align: Align,
    /// Printed before this column (ignored for the first column of a group
    /// but the key columns').
    sep: String,
}

/// A text table: columns with a header, kind and alignment, rows of cells.
#[derive(Debug, Clone, Default)]
pub struct Table {
    indent: String,
    columns: Vec<Column>,
    rows: Vec<Vec<String>>,
    next_sep: Option<String>,
}

impl Table {
    /// An empty table whose lines start with `indent`.
    pub fn new(indent: &str) -> Self {
        Table { indent: indent.into(), ..Default::default() }
    }

    /// Add a column (separated from the previous one by two spaces, or by
    /// the separator given with [`Table::sep`]).
    pub fn col(mut self, header: &str, kind: Kind, align: Align) -> Self {
        let sep = self.next_sep.take().unwrap_or_else(|| "  ".into());
        self.columns.push(Column { header: header.into(), kind, align, sep });
        self
    }

    /// The separator printed before the next column, e.g. " | ".
    pub fn sep(mut self, sep: &str) -> Self {
        self.next_sep = Some(sep.into());
        self
    }

    /// Add a row, one cell per column (missing cells are empty).
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        let mut r: Vec<String> = cells.into_iter().map(Into::into).collect();
        r.resize(self.columns.len(), String::new());
        self.rows.push(r);
    }

    fn has_header(&self) -> bool {
        self.columns.iter().any(|c| !c.header.is_empty())
    }

    /// Width column `i` needs to show every cell on one line.
    fn natural(&self, i: usize) -> usize {
        self.rows.iter().map(|r| cols(&r[i])).chain([cols(&self.columns[i].header)]).max().unwrap_or(0)
    }

    /// Narrowest width of column `i`: its longest number or key, its longest
    /// word (with the continuation indent) for text; headers wrap at spaces.
    fn minimum(&self, i: usize, text_floor: usize) -> usize {
        let c = &self.columns[i];
        let head = longest_word(&c.header);
        let cells = match c.kind {
            Kind::Key | Kind::Num => self.rows.iter().map(|r| cols(&r[i])).max().unwrap_or(0),
            Kind::Text | Kind::Label => self
                .rows
                .iter()
                .map(|r| {
                    let w = longest_word(&r[i]);
                    // A one-word cell has no continuation line.
                    if r[i].trim().contains(' ') {
                        w + cols(CELL_CONTINUATION)
                    } else {
                        w
                    }
                })
                .max()
                .unwrap_or(0),
        };
        let floor = if matches!(c.kind, Kind::Text) { text_floor } else { 0 };
        cells.max(head).max(floor).min(self.natural(i))
    }

    /// Total width of columns `idx` at widths `w` (indent and separators included).
    fn total(&self, idx: &[usize], w: &[usize]) -> usize {
        cols(&self.indent)
            + idx
                .iter()
                .enumerate()
                .map(|(n, &i)| w[i] + if n == 0 { 0 } else { cols(&self.columns[i].sep) })
                .sum::<usize>()
    }

    /// The table's lines fitted to `width` (`None`: every column at its natural width).
    pub fn render(&self, width: Option<usize>) -> Vec<String> {
        let n = self.columns.len();
        let natural: Vec<usize> = (0..n).map(|i| self.natural(i)).collect();
        let all: Vec<usize> = (0..n).collect();
        let Some(width) = width.filter(|&w| self.total(&all, &natural) > w) else {
            return self.render_group(&all, &natural);
        };
        let keys: Vec<usize> = all
            .iter()
            .copied()
            .take_while(|&i| matches!(self.columns[i].kind, Kind::Key | Kind::Label))
            .collect();
        // A text column beside the keys gets at least TEXT_MIN_WIDTH, or
        // what the width leaves beside them.
        let beside_keys = width.saturating_sub(self.total(&keys, &natural) + 2);
        let floor = TEXT_MIN_WIDTH.min(beside_keys);
        let minimum: Vec<usize> = (0..n).map(|i| self.minimum(i, floor)).collect();
        // Column groups: the key columns and as many further columns as fit at their minimum widths.
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let mut cur = keys.clone();
        for i in keys.len()..n {
            let mut cand = cur.clone();
            cand.push(i);
            if cur.len() > keys.len() && self.total(&cand, &minimum) > width {
                groups.push(std::mem::replace(&mut cur, keys.clone()));
                cur.push(i);
            } else {
                cur = cand;
            }
        }
        groups.push(cur);
        let mut lines = Vec::new();
        for (g, idx) in groups.iter().enumerate() {
            if g > 0 {
                lines.push(String::new());
            }
            let w = self.distribute(idx, &minimum, &natural, width);
            lines.extend(self.render_group(idx, &w));
        }
        lines
    }

    /// Widths for columns `idx`: each at its minimum, the room left to
    /// `width` given first to the number and key columns (so their headings
    /// stay on one line), then shared out one column at a time up to each
    /// natural width.
    fn distribute(&self, idx: &[usize], minimum: &[usize], natural: &[usize], width: usize) -> Vec<usize> {
        let mut w = minimum.to_vec();
        let mut room = width.saturating_sub(self.total(idx, &w));
        let wraps = |i: usize| matches!(self.columns[i].kind, Kind::Text | Kind::Label);
        for &i in idx.iter().filter(|&&i| !wraps(i)) {
            let grow = (natural[i] - w[i]).min(room);
            w[i] += grow;
            room -= grow;
        }
        while room > 0 {
            let mut grew = false;
            for &i in idx {
                if room > 0 && w[i] < natural[i] {
                    w[i] += 1;
                    room -= 1;
                    grew = true;
                }
            }
            if !grew {
                break;
            }
        }
        w
    }

    /// Columns `idx` at widths `w`, every cell wrapped to its column.
    fn render_group(&self, idx: &[usize], w: &[usize]) -> Vec<String> {
        let mut lines = Vec::new();
        let header: Vec<String> = self.columns.iter().map(|c| c.header.clone()).collect();
        let rows = self.has_header().then_some(&header).into_iter().chain(&self.rows);
        for (r, row) in rows.enumerate() {
            let is_header = r == 0 && self.has_header();
            let cells: Vec<Vec<String>> = idx
                .iter()
                .map(|&i| {
                    let c = &self.columns[i];
                    if cols(&row[i]) <= w[i] {
                        vec![row[i].clone()]
                    } else if is_header || !matches!(c.kind, Kind::Text | Kind::Label) {
                        wrap_words(&row[i], w[i], "")
                    } else {
                        wrap_cell(&row[i], w[i])
                    }
                })
                .collect();
            let height = cells.iter().map(Vec::len).max().unwrap_or(1);
            for k in 0..height {
                let mut line = self.indent.clone();
                for (n, (&i, cell)) in idx.iter().zip(&cells).enumerate() {
                    let c = &self.columns[i];
                    if n > 0 {
                        line.push_str(&c.sep);
                    }
                    let text = cell.get(k).map(String::as_str).unwrap_or("");
                    let pad = " ".repeat(w[i].saturating_sub(cols(text)));
                    match c.align {
                        Align::Left => {
                            line.push_str(text);
                            line.push_str(&pad);
                        }
                        Align::Right => {
                            line.push_str(&pad);
                            line.push_str(text);
                        }
                    }
                }
                lines.push(line.trim_end().to_string());
            }
        }
        lines
    }

    /// Print the table fitted to the output width.
    pub fn print(&self) {
        for line in self.render(width()) {
            crate::emit(format_args!("{line}"), true);
        }
    }
}

fn longest_word(s: &str) -> usize {
    s.split(' ').map(cols).max().unwrap_or(0)
}

/// Lines being filled word by word: at most `w` columns each, continuation
/// lines starting with `hang`; a word longer than a line stays whole.
struct Filler<'a> {
    lines: Vec<String>,
    cur: String,
    has_word: bool,
    w: usize,
    hang: &'a str,
}

impl<'a> Filler<'a> {
    fn new(w: usize, hang: &'a str) -> Self {
        Filler { lines: Vec::new(), cur: String::new(), has_word: false, w, hang }
    }

    fn break_line(&mut self) {
        let next = self.hang.to_string();
        self.lines.push(std::mem::replace(&mut self.cur, next).trim_end().to_string());
        self.has_word = false;
    }

    /// One space-separated token (empty for a run of spaces).
    fn word(&mut self, word: &str) {
        if !self.has_word {
            if !word.is_empty() {
                self.cur.push_str(word);
                self.has_word = true;
            }
        } else if cols(&self.cur) + 1 + cols(word) <= self.w {
            self.cur.push(' ');
            self.cur.push_str(word);
        } else if !word.is_empty() {
            self.break_line();
            self.cur.push_str(word);
            self.has_word = true;
        }
    }

    fn words(&mut self, s: &str) {
        for word in s.split(' ') {
            self.word(word);
        }
    }

    fn finish(mut self) -> Vec<String> {
        self.lines.push(self.cur.trim_end().to_string());
        self.lines
    }
}

/// A text cell in lines of at most `w` columns: whole "; "-separated parts
/// per line where they fit, else words; continuation lines indented.
fn wrap_cell(s: &str, w: usize) -> Vec<String> {
    let mut f = Filler::new(w, CELL_CONTINUATION);
    for part in s.split_inclusive("; ").map(str::trim_end) {
        let fits_here = !f.has_word || cols(&f.cur) + 1 + cols(part) <= w;
        if !fits_here && cols(CELL_CONTINUATION) + cols(part) <= w {
            f.break_line();
        }
        f.words(part);
    }
    f.finish()
}

/// `s` wrapped at spaces into lines of at most `w` columns, continuation
/// lines starting with `hang`; a word longer than a line stays whole.
fn wrap_words(s: &str, w: usize, hang: &str) -> Vec<String> {
    let mut f = Filler::new(w, hang);
    f.words(s);
    f.finish()
}

/// A line of prose wrapped at `width` at word boundaries: continuation lines
/// indented two columns past the line's own indent (past a "- " marker).
pub fn wrap_prose(line: &str, width: Option<usize>) -> Vec<String> {
    let Some(width) = width.filter(|&w| cols(line) > w) else { return vec![line.to_string()] };
    let body = line.trim_start_matches(' ');
    let lead = cols(line) - cols(body);
    // Two columns in: under the text of a list item ("- "), past the first
    // word's start for other prose.
    let mut out = wrap_words(body, width.saturating_sub(lead), "  ");
    for l in &mut out {
        l.insert_str(0, &line[..lead]);
    }
    out
}

/// Print `text` (one or more lines) as prose fitted to the output width.
pub fn prose(text: std::fmt::Arguments) {
    let s = text.to_string();
    let w = width();
    for line in s.split('\n') {
        for l in wrap_prose(line, w) {
            crate::emit(format_args!("{l}"), true);
        }
    }
}

/// `outln!` for prose: the line wraps at the output width (see [`prose`]).
#[macro_export]
macro_rules! textln {
    ($($t:tt)*) => { $crate::layout::prose(format_args!($($t)*)) };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wide_table() -> Table {
        let mut t = Table::new("  ")
            .col("requirement", Kind::Key, Align::Left)
            .col("bound", Kind::Text, Align::Left)
            .col("worst scenario", Kind::Num, Align::Right)
            .col("at", Kind::Num, Align::Left)
            .col("worst in box", Kind::Num, Align::Right)
            .col("at", Kind::Num, Align::Left)
            .col("verdict", Kind::Text, Align::Left);
        t.row([
            "sampled_gain_margin_db",
            "≥ 20 dB from 0 dB at every phase crossover of the sampled loop",
            "20.0105",
            "k=10 M=1.2",
            "20.0105",
            "k=10 M=1.2",
            "PASS",
        ]);
        t.row([
            "closed_loop_stable",
            "asymptotically stable",
            "-0.000412674",
            "k=55 M=0.3",
            "-0.000412674",
            "k=55 M=0.3",
            "PASS  (least relative damping: max Re p/|p| = -4.1267e-4)",
        ]);
        t
    }

    fn words(lines: &[String]) -> Vec<String> {
        lines.join(" ").split_whitespace().map(String::from).collect()
    }

    #[test]
    fn a_table_that_fits_is_unchanged_and_wide_gives_one_line_per_row() {
        let t = wide_table();
        let full = t.render(None);
        assert_eq!(full.len(), 3);
        assert!(cols(&full[2]) > 100, "{full:?}");
        assert_eq!(t.render(Some(1000)), full);
    }

    #[test]
    fn a_wide_table_wraps_its_text_cells_and_keeps_every_word_whole() {
        let t = wide_table();
        let full = t.render(None);
        for width in [110, 100, 80, 60, 40] {
            let fitted = t.render(Some(width));
            for l in &fitted {
                assert!(cols(l) <= width, "width {width}: {} columns: {l:?}", cols(l));
            }
            // Every word of every cell is printed whole (multiset of words, keys repeated per group).
            let got = words(&fitted);
            for w in words(&full) {
                assert!(got.contains(&w), "width {width}: {w:?} lost in {fitted:#?}");
            }
            for cell in ["-0.000412674", "-4.1267e-4)", "k=10 M=1.2", "20.0105"] {
                let first = cell.split(' ').next().unwrap();
                assert!(fitted.iter().any(|l| l.contains(first)), "width {width}: {cell}");
            }
        }
        // At 150 columns the table wraps but needs no column groups.
        let fitted = t.render(Some(150));
        assert_eq!(fitted.iter().filter(|l| l.contains("requirement")).count(), 1, "{fitted:#?}");
        assert!(fitted.len() > 3);
        // At 110 both text columns would have to shrink below TEXT_MIN_WIDTH:
        // the table splits rather than print a word or two per line.
        let fitted = t.render(Some(110));
        assert_eq!(fitted.iter().filter(|l| l.contains("requirement")).count(), 2, "{fitted:#?}");
        assert!(fitted.iter().any(|l| l.contains("PASS  (least relative damping:")), "{fitted:#?}");
    }

    #[test]
    fn a_table_too_wide_to_wrap_splits_into_groups_repeating_the_key() {
        let t = wide_table();
        let fitted = t.render(Some(40));
        let heads = fitted.iter().filter(|l| l.trim_start().starts_with("requirement")).count();
        assert!(heads >= 2, "{fitted:#?}");
        // The key is repeated in every group.
        assert_eq!(fitted.iter().filter(|l| l.contains("closed_loop_stable")).count(), heads);
        // Numbers are never cut: each appears whole on some line.
        assert!(fitted.iter().any(|l| l.contains("-0.000412674")));
    }

    #[test]
    fn an_unbreakable_token_longer_than_the_width_stays_whole() {
        let mut t = Table::new("").col("k", Kind::Key, Align::Left).col("v", Kind::Num, Align::Right);
        t.row(["a", "123456789012345678901234567890"]);
        let fitted = t.render(Some(20));
        assert!(fitted.iter().any(|l| l.contains("123456789012345678901234567890")), "{fitted:?}");
    }

    #[test]
    fn cells_break_at_semicolons_first() {
        let s = "6.443 rad/s: PM 0°, |PM| 0 < 40; 52.96 rad/s: PM 0°, |PM| 0 < 40; 53.52 rad/s: PM 180°";
        let l = wrap_cell(s, 40);
        assert_eq!(l[0], "6.443 rad/s: PM 0°, |PM| 0 < 40;");
        assert_eq!(l[1], "  52.96 rad/s: PM 0°, |PM| 0 < 40;");
        assert_eq!(l[2], "  53.52 rad/s: PM 180°");
    }

    #[test]
    fn prose_wraps_at_words_with_a_hanging_indent() {
        let line =
            "  - GM 22.8 dB: does not match this k (23.14 dB here); it is the k = 31 value, the limit for \
                    equal vanishing damping of both modes";
        let out = wrap_prose(line, Some(60));
        assert!(out.len() > 1);
        assert!(out[0].starts_with("  - GM 22.8 dB"));
        for l in &out[1..] {
            assert!(l.starts_with("    ") && !l.starts_with("     "), "{l:?}");
        }
        for l in &out {
            assert!(cols(l) <= 60, "{l:?}");
        }
        assert_eq!(words(&out), words(&[line.to_string()]));
        assert_eq!(wrap_prose(line, None), vec![line.to_string()]);
        assert_eq!(wrap_prose("short", Some(60)), vec!["short".to_string()]);
    }
}
