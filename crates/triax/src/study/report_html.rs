//! `report.html` of a study: one self-contained page (no network, no file
//! beside it needed) with the description, the tables and every plot inlined
//! as an SVG data URI.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use super::collect::{mohr_table, regression_table, short_table, Collected};
use super::definition::StudyDef;

/// Standard base64 (RFC 4648, with padding).
pub fn base64(data: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// HTML text escaping.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn table(html: &mut String, header: &[String], rows: &[Vec<String>]) {
    html.push_str("<table>\n<tr>");
    for h in header {
        let _ = write!(html, "<th>{}</th>", esc(h));
    }
    html.push_str("</tr>\n");
    for r in rows {
        let failed = r.iter().any(|c| c == "failed");
        html.push_str(if failed {
            "<tr class=\"failed\">"
        } else {
            "<tr>"
        });
        for c in r {
            let _ = write!(html, "<td>{}</td>", esc(c));
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</table>\n");
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1200px;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:0.85em}\
th,td{border:1px solid #bbb;padding:3px 7px;text-align:right}\
th{background:#eee}td:first-child,td:nth-child(2),td:nth-child(3){text-align:left}\
tr.failed{background:#fdd}figure{display:inline-block;margin:0.5em;vertical-align:top}\
figure img{width:520px;border:1px solid #ddd}figcaption{font-size:0.85em;color:#555}\
.ok{color:#070}.bad{color:#b00}pre{background:#f6f6f6;padding:0.5em;white-space:pre-wrap}";

/// Builds the page.
pub fn render(out: &Path, def: &StudyDef, c: &Collected) -> Result<String> {
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>triax study {name}</title><style>{STYLE}</style></head><body>\n\
         <h1>Study <code>{name}</code></h1>\n",
        name = esc(&def.name)
    );
    if !def.description.is_empty() {
        let _ = writeln!(html, "<p>{}</p>", esc(&def.description));
    }
    let finished = c.tests.iter().filter(|t| t.status == "finished").count();
    let failed = c.tests.iter().filter(|t| t.status == "failed").count();
    let _ = writeln!(
        html,
        "<p>{} tests: {finished} finished, {failed} failed, {} not finished. Written by triax {}.</p>",
        c.tests.len(),
        c.tests.len() - finished - failed,
        env!("CARGO_PKG_VERSION")
    );
    if !def.sets.is_empty() {
        let _ = writeln!(
            html,
            "<p>Base overrides: <code>{}</code></p>",
            esc(&def.sets.join(" "))
        );
    }
    html.push_str("<h2>Tests</h2>\n");
    let (h, r) = short_table(c);
    table(&mut html, &h, &r);
    if !c.mohr.is_empty() {
        let _ = writeln!(
            html,
            "<h2>Mohr–Coulomb envelopes at peak ({})</h2>",
            if def.mohr_cohesion {
                "with cohesion"
            } else {
                "through the origin"
            }
        );
        let (h, r) = mohr_table(c);
        table(&mut html, &h, &r);
    }
    if !c.regressions.is_empty() {
        html.push_str("<h2>Regressions on the size parameter</h2>\n");
        let (h, r) = regression_table(c);
        table(&mut html, &h, &r);
    }
    if !c.repeats.is_empty() {
        html.push_str("<h2>Repeats</h2>\n<ul>\n");
        for r in &c.repeats {
            let _ = writeln!(
                html,
                "<li>{}: {}</li>",
                esc(&r.tests.join(" / ")),
                if r.identical {
                    "<span class=\"ok\">identical</span>".to_string()
                } else {
                    format!(
                        "<span class=\"bad\">differ</span>: {}",
                        esc(&r.differences.join("; "))
                    )
                }
            );
        }
        html.push_str("</ul>\n");
    }
    let failed: Vec<_> = c.tests.iter().filter(|t| t.status == "failed").collect();
    if !failed.is_empty() {
        html.push_str("<h2>Failed tests</h2>\n");
        for t in failed {
            let _ = writeln!(
                html,
                "<p><code>{}</code></p><pre>{}</pre>",
                esc(&t.def.name),
                esc(t.error.as_deref().unwrap_or("(no message)"))
            );
        }
    }
    let mut section = "";
    for p in &c.plots {
        if p.section != section {
            section = p.section;
            let _ = writeln!(html, "<h2>{}</h2>", esc(section));
        }
        let svg_path = out.join(format!("{}.svg", p.stem));
        let svg = std::fs::read(&svg_path)
            .with_context(|| format!("cannot read {}", svg_path.display()))?;
        let _ = writeln!(
            html,
            "<figure><img alt=\"{t}\" src=\"data:image/svg+xml;base64,{}\"><figcaption>{t}</figcaption></figure>",
            base64(&svg),
            t = esc(&p.title)
        );
    }
    html.push_str("<h2>Study definition</h2>\n<pre>");
    html.push_str(&esc(&def.to_toml()));
    html.push_str("</pre>\n</body></html>\n");
    Ok(html)
}

/// Writes `report.html` into the study folder.
pub fn write(out: &Path, def: &StudyDef, c: &Collected) -> Result<()> {
    let html = render(out, def, c)?;
    let path = out.join("report.html");
    std::fs::write(&path, html).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (a, b) in cases {
            assert_eq!(base64(a.as_bytes()), b);
        }
    }
}
