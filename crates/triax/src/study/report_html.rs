//! `report.html` of a study: one self-contained page (no network, no file
//! beside it needed) with the description, the tables, every plot inlined
//! as an SVG data URI, and each finished test's end-of-shear pictures
//! (outside and section) side by side per group, inlined as PNG data URIs
//! reduced to [`PICTURE_MAX_WIDTH`] so that the page stays small.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use super::collect::{
    configuration_table, finished_by_group, mohr_table, regression_table, short_table, Collected,
    PICTURES, Q_NOTE, REGRESSION_NOTE, REPLICATES_NOTE,
};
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

/// Largest width (px) of an end-of-shear picture inlined in the page. The
/// runs write them 900 px wide at 0.5–2 MB each; halved they keep their
/// colour-bar labels legible at a quarter of the bytes.
pub const PICTURE_MAX_WIDTH: u32 = 450;

/// A PNG reduced to at most `max_width` pixels wide: the mean of each k x k
/// block of pixels (k the smallest integer that fits; the blocks at the right
/// and bottom edges average what they hold), re-encoded with 8-bit channels of
/// the same colour type. A PNG already narrow enough comes back unchanged.
pub fn shrink_png(data: &[u8], max_width: u32) -> Result<Vec<u8>> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(data));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().context("not a readable PNG")?;
    let (w, h) = (reader.info().width, reader.info().height);
    if w <= max_width.max(1) {
        return Ok(data.to_vec());
    }
    let mut buf = vec![
        0;
        reader
            .output_buffer_size()
            .context("a PNG too large to decode")?
    ];
    let frame = reader.next_frame(&mut buf).context("not a readable PNG")?;
    let color = frame.color_type;
    let n = color.samples();
    let k = w.div_ceil(max_width.max(1));
    let (ow, oh) = (w.div_ceil(k), h.div_ceil(k));
    let (w, h, k) = (w as usize, h as usize, k as usize);
    let stride = frame.line_size;
    let mut out = Vec::with_capacity(ow as usize * oh as usize * n);
    for by in 0..oh as usize {
        let rows = by * k..((by + 1) * k).min(h);
        for bx in 0..ow as usize {
            let cols = bx * k..((bx + 1) * k).min(w);
            let count = (rows.len() * cols.len()) as u32;
            for ch in 0..n {
                let sum: u32 = rows
                    .clone()
                    .flat_map(|y| cols.clone().map(move |x| y * stride + x * n + ch))
                    .map(|i| u32::from(buf[i]))
                    .sum();
                out.push(((sum + count / 2) / count) as u8);
            }
        }
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, ow, oh);
    encoder.set_color(color);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    encoder.set_filter(png::Filter::Adaptive);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&out)?;
    writer.finish()?;
    Ok(bytes)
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
.pictures{display:flex;flex-wrap:wrap;align-items:flex-start}\
.pictures figure img{width:360px}\
.missing{display:inline-block;width:360px;padding:2em 0;text-align:center;\
border:1px dashed #b00;color:#b00;font-size:0.85em}\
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
    let _ = writeln!(html, "<p>{}</p>", esc(Q_NOTE));
    if def.has_replicates() {
        html.push_str("<h2>Replicates: mean ± 95% interval per configuration</h2>\n");
        let (h, r) = configuration_table(c);
        table(&mut html, &h, &r);
        let _ = writeln!(html, "<p>{}</p>", esc(REPLICATES_NOTE));
    }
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
        let _ = writeln!(html, "<p>{}</p>", esc(REGRESSION_NOTE));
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
    pictures(&mut html, out, c);
    html.push_str("<h2>Study definition</h2>\n<pre>");
    html.push_str(&esc(&def.to_toml()));
    html.push_str("</pre>\n</body></html>\n");
    Ok(html)
}

/// The end-of-shear pictures of the finished tests, per group: a row of the
/// outside views, then a row of the sections, each captioned with its test's
/// label, so that the final shapes of a group's tests (the two boundaries of
/// one specimen, say) sit next to each other. A picture that is missing or
/// unreadable is said to be, in its place.
fn pictures(html: &mut String, out: &Path, c: &Collected) {
    let groups = finished_by_group(c);
    if groups.is_empty() {
        return;
    }
    html.push_str("<h2>Final pictures</h2>\n");
    for (g, members) in groups {
        let _ = writeln!(html, "<h3>{}</h3>", esc(g));
        for (kind, _) in PICTURES {
            html.push_str("<div class=\"pictures\">\n");
            for t in &members {
                let Some(p) = t.pictures.iter().find(|p| p.name == kind) else {
                    continue;
                };
                let caption = format!("{}: {kind} ({})", t.def.label, t.def.name);
                let body = if p.present {
                    let shrunk = std::fs::read(out.join(&p.path))
                        .map_err(anyhow::Error::from)
                        .and_then(|png| shrink_png(&png, PICTURE_MAX_WIDTH));
                    match shrunk {
                        Ok(png) => format!(
                            "<img alt=\"{}\" src=\"data:image/png;base64,{}\">",
                            esc(&caption),
                            base64(&png)
                        ),
                        Err(e) => format!(
                            "<span class=\"missing\">{} unreadable: {}</span>",
                            esc(&p.path),
                            esc(&format!("{e:#}"))
                        ),
                    }
                } else {
                    format!("<span class=\"missing\">{} missing</span>", esc(&p.path))
                };
                let _ = writeln!(
                    html,
                    "<figure>{body}<figcaption>{}</figcaption></figure>",
                    esc(&caption)
                );
            }
            html.push_str("</div>\n");
        }
    }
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

    fn decode(png: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut r = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let f = r.next_frame(&mut buf).unwrap();
        buf.truncate(f.buffer_size());
        (f.width, f.height, buf)
    }

    #[test]
    fn a_wide_png_is_shrunk_by_block_means_and_a_narrow_one_kept() {
        use crate::study::collect::fixture::png;
        let small = png(40, 20);
        assert_eq!(shrink_png(&small, 40).unwrap(), small);
        // 40 px to at most 15: blocks of 3, the last column and row partial.
        let (w, h, px) = decode(&shrink_png(&small, 15).unwrap());
        assert_eq!((w, h), (14, 7));
        // Block (0, 0): x, y in 0..3, so R = G = mean(0, 1, 2) = 1.
        assert_eq!(&px[..3], [1, 1, 7]);
        // Block (13, 6): x = 39 alone, y in 18..20.
        let last = &px[px.len() - 3..];
        assert_eq!(last, [39, 19, 7], "(18 + 19) / 2 rounds to 19");
        assert!(shrink_png(b"not a png", 10).is_err());
    }

    #[test]
    fn the_page_inlines_each_finished_tests_pictures_and_names_a_missing_one() {
        let (out, def, tests) = crate::study::collect::fixture::study("html");
        let mut c = crate::study::collect::collect(&out, &def, &tests, None).unwrap();
        crate::study::collect::write_all(&out, &def, &mut c).unwrap();
        let html = render(&out, &def, &c).unwrap();
        assert_eq!(
            html.matches("data:image/png;base64,").count(),
            3,
            "both pictures of the first test, the outside of the second"
        );
        let missing = format!("{}/plots/section.png missing", tests[1].name);
        assert!(html.contains(&missing), "{html}");
        // The outside views of the group's tests in one row, in study order.
        let row = html.split("<div class=\"pictures\">").nth(1).unwrap();
        let row = &row[..row.find("</div>").unwrap()];
        let (a, b) = (row.find(&tests[0].name), row.find(&tests[1].name));
        assert!(
            a.unwrap() < b.unwrap() && row.contains(": outside"),
            "{row}"
        );
        assert!(html.contains("q_final"));
        let _ = std::fs::remove_dir_all(&out);
    }
}
