//! One small table type with the renderings skidlab prints: an aligned terminal table, Markdown
//! and CSV. Numbers are formatted by the caller; the renderer only lays out text.

/// Column alignment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// The text renderings of a [`Table`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextFormat {
    /// Columns padded to line up, for a terminal.
    Aligned,
    Markdown,
    Csv,
}

/// The columns `s` takes in a terminal: a combining mark (the hat of `p̂`) takes none, a wide
/// character two.
fn display_width(s: &str) -> usize {
    unicode_width::UnicodeWidthStr::width(s)
}

/// A table of already-formatted cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub headers: Vec<String>,
    pub align: Vec<Align>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these headers; text columns left-aligned, the rest right-aligned by `align`.
    pub fn new(headers: &[&str], align: &[Align]) -> Self {
        assert_eq!(headers.len(), align.len(), "one alignment per header");
        Table {
            headers: headers.iter().map(|s| s.to_string()).collect(),
            align: align.to_vec(),
            rows: vec![],
        }
    }

    /// Append a row (must have one cell per header).
    pub fn push(&mut self, row: Vec<String>) {
        debug_assert_eq!(row.len(), self.headers.len());
        self.rows.push(row);
    }

    fn widths(&self) -> Vec<usize> {
        (0..self.headers.len())
            .map(|j| {
                self.rows
                    .iter()
                    .map(|r| display_width(&r[j]))
                    .chain([display_width(&self.headers[j])])
                    .max()
                    .unwrap_or(0)
            })
            .collect()
    }

    fn pad(cell: &str, w: usize, a: Align) -> String {
        let n = display_width(cell);
        let fill = " ".repeat(w.saturating_sub(n));
        match a {
            Align::Left => format!("{cell}{fill}"),
            Align::Right => format!("{fill}{cell}"),
        }
    }

    /// Aligned plain text with a rule under the header.
    pub fn to_aligned(&self) -> String {
        let w = self.widths();
        let line = |cells: &[String]| {
            cells
                .iter()
                .enumerate()
                .map(|(j, c)| Self::pad(c, w[j], self.align[j]))
                .collect::<Vec<_>>()
                .join("  ")
                .trim_end()
                .to_string()
        };
        let mut out = line(&self.headers);
        out.push('\n');
        out.push_str(
            &w.iter()
                .map(|n| "-".repeat(*n))
                .collect::<Vec<_>>()
                .join("  "),
        );
        out.push('\n');
        for r in &self.rows {
            out.push_str(&line(r));
            out.push('\n');
        }
        out
    }

    /// GitHub-flavoured Markdown.
    pub fn to_markdown(&self) -> String {
        let w = self.widths();
        let line = |cells: &[String]| {
            format!(
                "| {} |",
                cells
                    .iter()
                    .enumerate()
                    .map(|(j, c)| Self::pad(c, w[j], self.align[j]))
                    .collect::<Vec<_>>()
                    .join(" | ")
            )
        };
        let mut out = line(&self.headers);
        out.push('\n');
        let rule: Vec<String> = w
            .iter()
            .zip(&self.align)
            .map(|(n, a)| match a {
                Align::Left => format!(":{}", "-".repeat((*n).max(2) - 1)),
                Align::Right => format!("{}:", "-".repeat((*n).max(2) - 1)),
            })
            .collect();
        out.push_str(&format!("| {} |\n", rule.join(" | ")));
        for r in &self.rows {
            out.push_str(&line(r));
            out.push('\n');
        }
        out
    }

    /// The table in format `f`.
    pub fn to_text(&self, f: TextFormat) -> String {
        match f {
            TextFormat::Aligned => self.to_aligned(),
            TextFormat::Markdown => self.to_markdown(),
            TextFormat::Csv => self.to_csv(),
        }
    }

    pub fn to_csv(&self) -> String {
        let esc = |c: &String| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        };
        let mut out = self.headers.iter().map(esc).collect::<Vec<_>>().join(",");
        out.push('\n');
        for r in &self.rows {
            out.push_str(&r.iter().map(esc).collect::<Vec<_>>().join(","));
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        let mut t = Table::new(&["controller", "rms [m]"], &[Align::Left, Align::Right]);
        t.push(vec!["lyapunov".into(), "0.0750".into()]);
        t.push(vec!["dfl".into(), "22.6843".into()]);
        t
    }

    /// A header with a combining mark (`p̂`, two chars, one column) lines up with its cells:
    /// counted in chars, the column after it sat one to the left.
    #[test]
    fn combining_marks_take_no_column() {
        let mut t = Table::new(&["p̂", "δ"], &[Align::Right, Align::Right]);
        t.push(vec!["1.0e-3".into(), "0.25".into()]);
        assert_eq!(t.to_aligned(), "     p̂     δ\n------  ----\n1.0e-3  0.25\n");
    }

    #[test]
    fn aligned_snapshot() {
        assert_eq!(
            sample().to_aligned(),
            "controller  rms [m]\n----------  -------\nlyapunov     0.0750\ndfl         22.6843\n"
        );
    }

    #[test]
    fn markdown_snapshot() {
        assert_eq!(
            sample().to_markdown(),
            "| controller | rms [m] |\n| :--------- | ------: |\n| lyapunov   |  0.0750 |\n| dfl        | 22.6843 |\n"
        );
    }

    #[test]
    fn csv_quotes_when_needed() {
        let mut t = Table::new(&["a", "b"], &[Align::Left, Align::Left]);
        t.push(vec!["x,y".into(), "say \"hi\"".into()]);
        assert_eq!(t.to_csv(), "a,b\n\"x,y\",\"say \"\"hi\"\"\"\n");
    }
}
