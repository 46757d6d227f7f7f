//! `report.html` of a sweep: one page to read at a glance, with the plots and each grid's render
//! embedded (PNG data URIs, so the page can be mailed on its own), the table of every measured
//! column (from the same CSV text `sweep.csv` holds) and a link to each grid's viewer page.

use std::path::Path;

use base64::Engine as _;

use super::sweep::{self as sw, Sweep};
use crate::error::{Error, Result};

/// One grid of the sweep as the report shows it.
pub struct ReportGrid {
    /// Resolution (samples along the longest axis).
    pub res: u32,
    /// The render, a PNG file.
    pub render_png: Option<std::path::PathBuf>,
    /// The viewer page, relative to the report's folder, or how to make one.
    pub viewer: ViewerLink,
}

/// Where a grid's viewer is.
pub enum ViewerLink {
    /// A page beside the report (a file name relative to it).
    Page(String),
    /// Not written (too large for a sweep to write by default): the command that makes it.
    Command(String),
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn data_uri(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    ))
}

/// Splits one CSV line (fields may be double-quoted, with `""` for a quote).
fn csv_fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// A CSV number shown with 4 significant digits (the cell's tooltip keeps the full text);
/// integers and words as they are.
fn short_number(f: &str) -> String {
    let is_real = f.contains(['.', 'e', 'E']);
    match f.parse::<f64>() {
        Ok(v) if is_real && v.is_finite() => {
            let a = v.abs();
            if a == 0.0 {
                "0".into()
            } else if (1e-3..1e4).contains(&a) {
                let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
                format!("{v:.decimals$}")
            } else {
                format!("{v:.3e}")
            }
        }
        _ => f.to_string(),
    }
}

/// The report as HTML. `plots` are (caption, PNG file) pairs, embedded; `note` is the sweep's
/// machine/date line.
pub fn report_html(
    sweep: &Sweep,
    note: &str,
    plots: &[(&str, &Path)],
    grids: &[ReportGrid],
) -> Result<String> {
    let mut o = String::new();
    let title = format!("sdfbake sweep: {}", sweep.reference);
    o.push_str("<!doctype html>\n<!-- sdfbake sweep report: plots, table, renders and viewer links of one resolution sweep. -->\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    o.push_str(&format!("<title>{}</title>\n", escape(&title)));
    o.push_str(
        "<script>\nwindow.__sdfbakeErrors = [];\nwindow.addEventListener('error', function (e) { window.__sdfbakeErrors.push(String(e.message)); console.log('sdfbake-report: ERROR ' + e.message); }, true);\n</script>\n",
    );
    o.push_str(
        "<style>\nbody { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em; color: #222; }\n\
         table { border-collapse: collapse; font-size: 12px; }\n\
         th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; white-space: nowrap; }\n\
         th { background: #f0f0f0; position: sticky; top: 0; }\n\
         .plots img { max-width: 48%; margin-right: 1%; }\n\
         .grids { display: flex; flex-wrap: wrap; gap: 12px; }\n\
         .grids figure { margin: 0; text-align: center; }\n\
         .grids img { width: 256px; height: 256px; display: block; }\n\
         .scroll { overflow-x: auto; }\n</style>\n</head>\n<body>\n",
    );
    o.push_str(&format!("<h1>{}</h1>\n", escape(&title)));
    o.push_str(&format!(
        "<p>Reference: {}{}.</p>\n<p>{}</p>\n",
        escape(&sweep.description),
        sweep.analytic.as_ref().map_or(String::new(), |a| format!(
            " (analytic field behind it: {})",
            escape(a)
        )),
        escape(note)
    ));
    if let Some(order) = sweep.convergence_order() {
        o.push_str(&format!(
            "<p>Convergence order of the near-surface RMS error: <b>{order:.2}</b>.</p>\n"
        ));
    }
    o.push_str("<h2>Plots</h2>\n<div class=\"plots\">\n");
    for (caption, path) in plots {
        o.push_str(&format!(
            "<img class=\"plot\" alt=\"{0}\" title=\"{0}\" src=\"{1}\">\n",
            escape(caption),
            data_uri(path)?
        ));
    }
    o.push_str("</div>\n<h2>Table</h2>\n<p>Every column of <a href=\"sweep.csv\">sweep.csv</a> (world units; <a href=\"sweep.md\">sweep.md</a> explains them).</p>\n<div class=\"scroll\"><table>\n");
    let csv = sw::csv(sweep);
    for (n, line) in csv.lines().enumerate() {
        let cell = if n == 0 { "th" } else { "td" };
        o.push_str("<tr>");
        for f in csv_fields(line) {
            let shown = if n == 0 { f.clone() } else { short_number(&f) };
            o.push_str(&format!(
                "<{cell} title=\"{}\">{}</{cell}>",
                escape(&f),
                escape(&shown)
            ));
        }
        o.push_str("</tr>\n");
    }
    o.push_str("</table></div>\n<h2>Grids</h2>\n<p>Each grid sphere-traced from the default camera; the link opens it in the viewer (orbit, slices, error on the surface).</p>\n<div class=\"grids\">\n");
    for g in grids {
        o.push_str("<figure>");
        if let Some(p) = &g.render_png {
            o.push_str(&format!(
                "<img class=\"render\" alt=\"render at res {0}\" src=\"{1}\">",
                g.res,
                data_uri(p)?
            ));
        }
        o.push_str(&format!("<figcaption>res {}<br>", g.res));
        match &g.viewer {
            ViewerLink::Page(f) => o.push_str(&format!(
                "<a class=\"viewer\" href=\"{0}\">open the viewer ({0})</a>",
                escape(f)
            )),
            ViewerLink::Command(c) => o.push_str(&format!(
                "viewer not written (large); make it with<br><code>{}</code>",
                escape(c)
            )),
        }
        o.push_str("</figcaption></figure>\n");
    }
    o.push_str("</div>\n<script>\n// Tells a reader (or a test) that every image decoded.\nwindow.addEventListener('load', function () {\n  var imgs = document.images, ok = 0;\n  for (var i = 0; i < imgs.length; i++) if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++;\n  document.body.dataset.images = ok + '/' + imgs.length;\n  document.title = 'ready: ' + document.title;\n  console.log('sdfbake-report: ready images=' + ok + '/' + imgs.length + ' errors=' + window.__sdfbakeErrors.length);\n});\n</script>\n</body>\n</html>\n");
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::csv_fields;

    #[test]
    fn numbers_are_shortened_to_four_significant_digits() {
        use super::short_number;
        assert_eq!(short_number("1.4153322e0"), "1.415");
        assert_eq!(short_number("0.0012346"), "0.001235");
        assert_eq!(short_number("6.521221995e-5"), "6.521e-5");
        assert_eq!(short_number("2000"), "2000");
        assert_eq!(short_number("sphere"), "sphere");
    }

    #[test]
    fn csv_fields_split_on_unquoted_commas() {
        assert_eq!(csv_fields("a,\"b,c\",d"), ["a", "b,c", "d"]);
        assert_eq!(csv_fields("\"x\"\"y\","), ["x\"y", ""]);
    }
}
