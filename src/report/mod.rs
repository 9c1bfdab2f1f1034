//! Printable reports: a result document → one self-contained HTML document.
//!
//! Pure: a report is a function of the result document and the date to print, nothing else —
//! no HTTP, no I/O, no clock (the caller passes the date), so the routes stay thin and the
//! output is testable and benchmarkable on its own (`benches/report.rs`).
//!
//! Self-contained means the document references nothing outside itself: the style sheet is
//! inline, the plots are inline SVG drawn here with `plotters` (its SVG backend only), and no
//! URL appears at all but one `data:` URI, the empty icon (`<link rel="icon" href="data:,">`),
//! without which a browser opening the report asks its server for /favicon.ico — a report
//! saved, mailed or archived prints the same in ten years, and opening it fetches nothing.
//! It is laid out for A4 (`@page { size: A4 }`, print rules below): "Print → Save as PDF" in
//! any browser gives the PDF. A PDF made on the server would need a layout engine and
//! embedded fonts (no well-kept Rust crate renders HTML and SVG to PDF; writing the PDF by
//! hand with a low-level crate would duplicate this layout), so the service serves the HTML
//! only.
//!
//! One function per kind of result ([`simulation`], [`study`]); a new kind of result (the
//! sustained runs) adds a module and a function here and a variant to [`StudyDocument`]'s
//! sibling of its own, reusing `Page`, the tables and [`plot`].

pub mod plot;
mod simulation;
mod study;
mod sustained;

pub use simulation::simulation;
pub use study::{study, StudyDocument};
pub use sustained::{monte_carlo, sustained};

use std::fmt::Write as _;

/// HTML text escaping (`&`, `<`, `>`, `"`, `'`).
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

/// A number for a table: six significant digits, exponent outside [1e-3, 1e6); a dash where
/// there is no number.
pub fn num(v: f64) -> String {
    if v.is_finite() {
        crate::numbers::six_significant(v)
    } else {
        "—".into()
    }
}

/// `num` of an optional value; `—` when absent.
pub fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), num)
}

/// The UTC date and time `secs` seconds after the Unix epoch, `YYYY-MM-DD hh:mm UTC`
/// (proleptic Gregorian; Howard Hinnant's days-to-civil). For the caller that prints "now".
pub fn utc_date(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

/// The style sheet: screen and A4 print.
const STYLE: &str = "\
@page { size: A4; margin: 14mm 12mm 16mm 12mm; }
html { font: 10pt/1.35 'DejaVu Sans', 'Helvetica Neue', Arial, sans-serif; color: #111; background: #fff; }
body { margin: 0 auto; max-width: 186mm; padding: 8mm 4mm; }
header { border-bottom: 2px solid #1f4e9c; margin-bottom: 4mm; }
h1 { font-size: 17pt; margin: 0 0 1mm; }
.subtitle { color: #444; margin: 0 0 2mm; }
h2 { font-size: 12pt; color: #1f4e9c; border-bottom: 1px solid #bbb; margin: 6mm 0 2mm; break-after: avoid; page-break-after: avoid; }
h3 { font-size: 10.5pt; margin: 4mm 0 1mm; break-after: avoid; page-break-after: avoid; }
table { border-collapse: collapse; width: 100%; margin: 1mm 0 3mm; font-size: 8.8pt; }
th, td { border-bottom: 1px solid #ddd; padding: 0.5mm 1.5mm; text-align: left; vertical-align: top; }
thead th { border-bottom: 1px solid #555; background: #f3f5f9; }
thead { display: table-header-group; }
tr { break-inside: avoid; page-break-inside: avoid; }
td.n, th.n { text-align: right; font-variant-numeric: tabular-nums; }
td.n { white-space: nowrap; }
table.meta td:first-child { color: #555; width: 32%; }
table.wide { font-size: 7.6pt; }
table.wide th, table.wide td { padding: 0.4mm 0.8mm; }
code { font-family: 'DejaVu Sans Mono', monospace; font-size: 8.5pt; word-break: break-all; }
.figs { display: grid; grid-template-columns: 1fr 1fr; gap: 2mm 4mm; }
figure { margin: 0 0 2mm; break-inside: avoid; page-break-inside: avoid; }
figure svg { width: 100%; height: auto; display: block; }
figcaption { font-size: 8.5pt; color: #444; margin-top: 0.5mm; }
.note { color: #555; font-size: 8.8pt; }
ul { margin: 1mm 0 2mm; padding-left: 5mm; }
footer { margin-top: 8mm; border-top: 1px solid #bbb; padding-top: 1mm; font-size: 8pt; color: #555; }
@media screen and (max-width: 640px) {
  body { padding: 4mm 2mm; }
  .figs { grid-template-columns: 1fr; }
  table:not(.meta) { display: block; overflow-x: auto; }
}
@media print {
  body { padding: 0; max-width: none; }
  h2 { margin-top: 4mm; }
  section.plots { break-before: page; page-break-before: always; }
}
";

/// A report page under construction: sections of HTML appended in order.
pub(crate) struct Page {
    html: String,
    figures: usize,
}

impl Page {
    /// A page titled `title`, with the identification every report has.
    pub(crate) fn new(title: &str, subtitle: &str, id: &str, engine_version: &str, generated: &str) -> Self {
        let mut html = String::with_capacity(256 * 1024);
        let _ = write!(
            html,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <link rel=\"icon\" href=\"data:,\">\n\
             <title>{} — {}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<header>\n<h1>{}</h1>\n\
             <p class=\"subtitle\">{}</p>\n</header>\n",
            escape(title),
            escape(&id[..id.len().min(12)]),
            escape(title),
            escape(subtitle),
        );
        let mut page = Page { html, figures: 0 };
        page.meta_table(&[
            ("Result id", format!("<code>{}</code>", escape(id))),
            ("Engine version", escape(engine_version)),
            ("Report generated", escape(generated)),
        ]);
        page
    }

    /// A section heading.
    pub(crate) fn h2(&mut self, text: &str) {
        let _ = writeln!(self.html, "<h2>{}</h2>", escape(text));
    }

    /// A sub-heading.
    pub(crate) fn h3(&mut self, text: &str) {
        let _ = writeln!(self.html, "<h3>{}</h3>", escape(text));
    }

    /// A paragraph of plain text.
    pub(crate) fn note(&mut self, text: &str) {
        let _ = writeln!(self.html, "<p class=\"note\">{}</p>", escape(text));
    }

    /// A bulleted list of plain text.
    pub(crate) fn list(&mut self, items: &[String]) {
        self.html.push_str("<ul>\n");
        for item in items {
            let _ = writeln!(self.html, "<li>{}</li>", escape(item));
        }
        self.html.push_str("</ul>\n");
    }

    /// Raw HTML made by this module.
    pub(crate) fn raw(&mut self, html: &str) {
        self.html.push_str(html);
    }

    /// A two-column table of (label, HTML value).
    pub(crate) fn meta_table(&mut self, rows: &[(&str, String)]) {
        self.html.push_str("<table class=\"meta\">\n");
        for (label, value) in rows {
            let _ = writeln!(self.html, "<tr><td>{}</td><td>{value}</td></tr>", escape(label));
        }
        self.html.push_str("</table>\n");
    }

    /// A table with a header; `numeric[i]` right-aligns column `i`. Cells are plain text.
    pub(crate) fn table(&mut self, head: &[&str], numeric: &[bool], rows: &[Vec<String>]) {
        self.table_of_class("", head, numeric, rows);
    }

    /// [`Page::table`] in a smaller type with tighter cells: for tables of a dozen columns,
    /// which must still fit the A4 text column (186 mm) when printed.
    pub(crate) fn wide_table(&mut self, head: &[&str], numeric: &[bool], rows: &[Vec<String>]) {
        self.table_of_class(" class=\"wide\"", head, numeric, rows);
    }

    fn table_of_class(&mut self, class: &str, head: &[&str], numeric: &[bool], rows: &[Vec<String>]) {
        let _ = write!(self.html, "<table{class}>\n<thead><tr>");
        for (i, h) in head.iter().enumerate() {
            let class = if numeric.get(i).copied().unwrap_or(false) { " class=\"n\"" } else { "" };
            let _ = write!(self.html, "<th{class}>{}</th>", escape(h));
        }
        self.html.push_str("</tr></thead>\n<tbody>\n");
        for row in rows {
            self.html.push_str("<tr>");
            for (i, cell) in row.iter().enumerate() {
                let class = if numeric.get(i).copied().unwrap_or(false) { " class=\"n\"" } else { "" };
                let _ = write!(self.html, "<td{class}>{}</td>", escape(cell));
            }
            self.html.push_str("</tr>\n");
        }
        self.html.push_str("</tbody>\n</table>\n");
    }

    /// Figures numbered so far (the next is this plus one).
    pub(crate) fn figure_count(&self) -> usize {
        self.figures
    }

    /// Plots two to a row, each numbered with its caption.
    pub(crate) fn figures(&mut self, plots: &[(plot::Plot<'_>, String)]) {
        self.html.push_str("<div class=\"figs\">\n");
        for (p, caption) in plots {
            self.figures += 1;
            let _ = writeln!(
                self.html,
                "<figure>\n{}\n<figcaption>Fig. {}: {}</figcaption>\n</figure>",
                plot::svg(p),
                self.figures,
                escape(caption)
            );
        }
        self.html.push_str("</div>\n");
    }

    /// The finished document.
    pub(crate) fn finish(mut self, id: &str, engine_version: &str, generated: &str) -> String {
        let _ = write!(
            self.html,
            "<footer>{} · result {} · {}. Self-contained document: print it, or save it \
             as PDF from the browser's print dialogue (A4).</footer>\n</body>\n</html>\n",
            escape(engine_version),
            escape(id),
            escape(generated)
        );
        self.html
    }
}

/// The model in a few lines, shared by every report of slamming events.
pub(crate) fn model_lines() -> Vec<String> {
    vec![
        "One slamming event (model.md): a failed guide roller lets the skip's corner strike a steel \
         guide with lateral velocity u₀ at height ξ₀ of a span; the skip rises at the hoisting speed \
         while in contact and leaves the guide when the contact force falls to zero."
            .into(),
        "The guide is a continuous beam on elastic buntons (stiffness k_b) at every span l, \
         compressed axially by P = p·P_cr; its shape is a Fourier series (or the exact closed form)."
            .into(),
        "Secondary stiffening: the guide's lateral deflection stretches it against axial end springs \
         k_a, inducing a tension q·P_cr that stiffens it (large deflections); the `linear` guide \
         model leaves this out."
            .into(),
        "The skip is a point mass m_e at the corner (rigid-body skip reduced to it); no damping, \
         no friction, no guide mass (quasi-static guide); results are reported dimensionless \
         (model.md §3, §7) and, for physical cases, in SI."
            .into(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_escapes() {
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(61.663), "61.663");
        assert_eq!(num(1.0 / 3.0), "0.333333");
        assert_eq!(num(2.0e11), "2e11");
        assert_eq!(num(1.0096e-5), "1.0096e-5");
        assert_eq!(num(123456.7), "123457");
        assert_eq!(escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }

    #[test]
    fn dates() {
        assert_eq!(utc_date(0), "1970-01-01 00:00 UTC");
        assert_eq!(utc_date(951_782_400), "2000-02-29 00:00 UTC");
        assert_eq!(utc_date(1_797_379_200 + 15 * 3600 + 60), "2026-12-16 15:01 UTC");
    }
}
