//! The HTML report of a search directory (`[rare_event]` or `[worst_case]`, or its shards):
//! provenance, the experiment file, the tables `summarize` prints, the figures inline, and the
//! commands that reproduce it. Assembled here from parts the caller computed (figures drawn,
//! worst runs replayed): no I/O.

use super::html::{escape, table, CSS};
use super::render::Table;
use std::fmt::Write as _;

/// What a search report shows.
#[derive(Debug, Default)]
pub struct SearchReport {
    /// "skidlab report — worst-case-model".
    pub title: String,
    /// Provenance rows (key, value).
    pub provenance: Vec<(String, String)>,
    pub experiment_toml: String,
    /// Warnings (an unfinished search, a missing shard).
    pub warnings: Vec<String>,
    /// (heading, note, table).
    pub tables: Vec<(String, String, Table)>,
    /// (heading, caption, SVG document) of each figure.
    pub figures: Vec<(String, String, String)>,
    /// The commands that rebuild the directory and this report.
    pub reproduce: Vec<String>,
}

/// The report as one self-contained HTML document (`generated` adds a timestamp line).
pub fn html(r: &SearchReport, generated: Option<&str>) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = escape(&r.title)
    );
    if let Some(now) = generated {
        let _ = writeln!(out, "<p class=\"note\">generated {}</p>", escape(now));
    }
    out.push_str("<h2>Provenance</h2>\n<table class=\"meta\">\n");
    for (k, v) in &r.provenance {
        let _ = writeln!(out, "<tr><td>{}</td><td>{}</td></tr>", escape(k), escape(v));
    }
    out.push_str("</table>\n<details open><summary>Experiment file</summary>\n<pre>");
    out.push_str(&escape(&r.experiment_toml));
    out.push_str("</pre></details>\n");
    if !r.warnings.is_empty() {
        out.push_str("<h2>Warnings</h2>\n<ul>\n");
        for w in &r.warnings {
            let _ = writeln!(out, "<li>{}</li>", escape(w));
        }
        out.push_str("</ul>\n");
    }
    for (heading, note, t) in &r.tables {
        let _ = writeln!(
            out,
            "<h2>{}</h2>\n<p class=\"note\">{}</p>",
            escape(heading),
            escape(note)
        );
        out.push_str(&table(t, "summary"));
    }
    let mut last = "";
    for (heading, caption, svg) in &r.figures {
        if heading != last {
            let _ = writeln!(out, "<h2>{}</h2>", escape(heading));
            last = heading;
        }
        let body = super::html::titled_svg(svg, caption);
        let _ = writeln!(
            out,
            "<figure>\n{body}\n<figcaption>{}</figcaption></figure>",
            escape(caption)
        );
    }
    out.push_str("<h2>How to reproduce</h2>\n<p>Same experiment file and seed, same rows and results, bit for bit, on any thread count, interruption or split into shards.</p>\n<pre>");
    out.push_str(&escape(&r.reproduce.join("\n")));
    out.push_str("</pre>\n</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::render::Align;

    /// Every part lands, escaped; an SVG loses its XML declaration; figures under one heading
    /// share it.
    #[test]
    fn the_report_holds_every_part_escaped() {
        let mut t = Table::new(&["controller", "worst g [m]"], &[Align::Left, Align::Right]);
        t.push(vec!["dfl".into(), "-4.0169".into()]);
        let r = SearchReport {
            title: "skidlab report — a<b".into(),
            provenance: vec![("runs".into(), "800".into())],
            experiment_toml: "name = \"x\"".into(),
            warnings: vec!["shard 2/2 missing".into()],
            tables: vec![("Worst cases".into(), "g ≤ 0 fails".into(), t)],
            figures: vec![
                (
                    "Figures".into(),
                    "one".into(),
                    "<?xml version=\"1.0\"?><svg>1</svg>".into(),
                ),
                ("Figures".into(), "two".into(), "<svg>2</svg>".into()),
            ],
            reproduce: vec!["skidlab run x.toml --out d".into()],
        };
        let h = html(&r, None);
        assert!(h.contains("<h1>skidlab report — a&lt;b</h1>"));
        assert!(h.contains("name = &quot;x&quot;") || h.contains("name = \"x\""));
        assert!(h.contains("<li>shard 2/2 missing</li>") && h.contains("-4.0169"));
        assert_eq!(h.matches("<h2>Figures</h2>").count(), 1);
        assert!(!h.contains("<?xml") && h.contains("<svg><title>one</title>1</svg>"));
        assert!(h.contains("skidlab run x.toml --out d") && !h.contains("generated"));
    }
}
