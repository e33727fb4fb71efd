//! HTML pieces of the report: escaping and tables. No templates and no scripts: the page is
//! plain HTML with inline CSS and inline SVG figures, so it opens offline and reads without
//! JavaScript.

use super::render::{Align, Table};

/// Text with `&`, `<`, `>`, `"` and `'` escaped.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// An SVG document as an inline element: without its XML declaration, and with a `<title>`
/// (what screen readers and hovering show) right after its opening tag.
pub fn titled_svg(svg: &str, title: &str) -> String {
    let body = svg.find("<svg").map_or(svg, |i| &svg[i..]);
    match body.find('>') {
        Some(end) => format!(
            "{}<title>{}</title>{}",
            &body[..=end],
            escape(title),
            &body[end + 1..]
        ),
        None => body.to_string(),
    }
}

/// A table as HTML, `class` on the `<table>`; numeric columns right-aligned.
pub fn table(t: &Table, class: &str) -> String {
    // In a scrolling box: a wide table scrolls rather than wrapping its numbers.
    let mut out = format!(
        "<div class=\"wide\"><table class=\"{}\">\n<thead><tr>",
        escape(class)
    );
    for h in &t.headers {
        out.push_str(&format!("<th>{}</th>", escape(h)));
    }
    out.push_str("</tr></thead>\n<tbody>\n");
    for r in &t.rows {
        out.push_str("<tr>");
        for (c, a) in r.iter().zip(&t.align) {
            let cls = if *a == Align::Right {
                " class=\"num\""
            } else {
                ""
            };
            out.push_str(&format!("<td{cls}>{}</td>", escape(c)));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table></div>\n");
    out
}

/// The page's style sheet (inline, so the file stands alone).
pub const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:0.2em}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #ccc;padding-bottom:0.2em}
table{border-collapse:collapse;margin:0.8em 0;font-size:0.9em}th,td{border:1px solid #ddd;padding:0.25em 0.6em;text-align:left}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}tbody tr:nth-child(even){background:#fafafa}
pre{background:#f6f6f6;padding:0.8em;overflow-x:auto;font-size:0.85em}figure{margin:1.5em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:0.9em;color:#555}.meta td:first-child{font-weight:600}details{margin:0.6em 0}.note{color:#555;font-size:0.9em}.provisional{color:#b35900;font-weight:600;font-size:0.8em}
table.summary td{white-space:nowrap}.wide{overflow-x:auto}
@media print{body{max-width:none;margin:0;font-size:10pt}h2{break-after:avoid}table{font-size:8pt;break-inside:auto}.wide{overflow:visible}table.summary{font-size:6.5pt;width:100%}table.summary td,table.summary th{white-space:normal;padding:0.15em 0.3em}tr{break-inside:avoid}figure{break-inside:avoid;margin:0.6em 0}figure svg{max-height:42vh;width:auto;border:none}pre{white-space:pre-wrap}}";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_inline_svg_gets_its_title_and_loses_its_declaration() {
        let svg = "<?xml version=\"1.0\"?>\n<svg width=\"10\" height=\"5\"><rect/></svg>";
        assert_eq!(
            titled_svg(svg, "a < b"),
            "<svg width=\"10\" height=\"5\"><title>a &lt; b</title><rect/></svg>"
        );
    }

    #[test]
    fn text_and_tables_are_escaped() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        let mut t = Table::new(&["law", "rate"], &[Align::Left, Align::Right]);
        t.push(vec!["<x>".into(), "5".into()]);
        let h = table(&t, "data");
        assert!(
            h.contains("<td>&lt;x&gt;</td><td class=\"num\">5</td>"),
            "{h}"
        );
        assert!(h.starts_with("<div class=\"wide\"><table class=\"data\">"));
    }
}
