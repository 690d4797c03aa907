//! Packings in the formats other codes read and write, besides triax's own
//! `packing.csv` (`id,x,y,z,r`):
//!
//! - YADE's `textExt` (`yade.export.textExt(file, 'x_y_z_r')`, read back by
//!   `ymport.textExt`): a `#format x_y_z_r` comment, then one sphere per
//!   line, `x y z r`, separated by spaces; lines starting with `#` are
//!   comments (the peers' benchmark packings are of this kind).
//! - The LAMMPS / LIGGGHTS dump (`dump … custom … id type x y z radius`, read
//!   by OVITO, `read_dump` and LIGGGHTS' `read_dump`): `ITEM: TIMESTEP`,
//!   `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS`, then `ITEM: ATOMS` with its
//!   column names. Reading takes the columns by name (`x y z`, or the
//!   unwrapped `xu yu zu`; `radius`, or `diameter`), in any order and with
//!   any others beside them, and orders the spheres by `id` when there is
//!   one. Only the first snapshot of a file with several is read.
//!
//! Lengths are in metres in every format (SI: YADE's units, LAMMPS' `units
//! si`). Numbers are written as every CSV of triax writes them
//! (`triax_post::csv::format_float`, shortest round-trip), so a packing
//! written and read back is the same to the bit.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};
use triax_core::specimen::generate::Packing;
use triax_core::DVec3;
use triax_post::csv::format_float as f;

/// A file format for a packing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PackingFormat {
    /// triax's `packing.csv` (`id,x,y,z,r`).
    Csv,
    /// YADE's `textExt` (`x y z r`).
    Yade,
    /// The LAMMPS / LIGGGHTS dump (`ITEM: ATOMS id type x y z radius`).
    Lammps,
}

impl PackingFormat {
    /// The file name `triax generate` gives a packing in this format.
    pub fn file_name(self) -> &'static str {
        match self {
            Self::Csv => "packing.csv",
            Self::Yade => "packing.txt",
            Self::Lammps => "packing.dump",
        }
    }

    /// What the format is, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Csv => "triax packing.csv (id,x,y,z,r)",
            Self::Yade => "YADE textExt (x y z r)",
            Self::Lammps => "LAMMPS/LIGGGHTS dump (ITEM: ATOMS id type x y z radius)",
        }
    }
}

/// The text of `packing` in `format`.
pub fn to_text(packing: &Packing, format: PackingFormat) -> String {
    let mut s = String::new();
    let spheres = || packing.pos.iter().zip(&packing.radius);
    match format {
        PackingFormat::Csv => {
            s.push_str("id,x,y,z,r\n");
            for (i, (x, r)) in spheres().enumerate() {
                let _ = writeln!(s, "{i},{},{},{},{}", f(x.x), f(x.y), f(x.z), f(*r));
            }
        }
        PackingFormat::Yade => {
            s.push_str("#format x_y_z_r\n");
            for (x, r) in spheres() {
                let _ = writeln!(s, "{} {} {} {}", f(x.x), f(x.y), f(x.z), f(*r));
            }
        }
        PackingFormat::Lammps => {
            // The spheres' bounding box, walls not periodic (ff).
            let (lo, hi) = bounds(packing);
            let _ = write!(
                s,
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n\
                 {} {}\n{} {}\n{} {}\nITEM: ATOMS id type x y z radius\n",
                packing.radius.len(),
                f(lo.x),
                f(hi.x),
                f(lo.y),
                f(hi.y),
                f(lo.z),
                f(hi.z)
            );
            for (i, (x, r)) in spheres().enumerate() {
                let _ = writeln!(s, "{} 1 {} {} {} {}", i + 1, f(x.x), f(x.y), f(x.z), f(*r));
            }
        }
    }
    s
}

/// The box that holds every sphere whole.
fn bounds(packing: &Packing) -> (DVec3, DVec3) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for (x, &r) in packing.pos.iter().zip(&packing.radius) {
        lo = lo.min(*x - DVec3::splat(r));
        hi = hi.max(*x + DVec3::splat(r));
    }
    if packing.radius.is_empty() {
        (DVec3::ZERO, DVec3::ZERO)
    } else {
        (lo, hi)
    }
}

/// Writes `packing` to `path` in `format`, synced to disk.
pub fn write(path: &Path, packing: &Packing, format: PackingFormat) -> Result<()> {
    use std::io::Write as _;
    let mut file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    file.write_all(to_text(packing, format).as_bytes())
        .and_then(|()| file.sync_all())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// The format of a packing's text, from its first line that is not blank:
/// the CSV header, a dump's `ITEM:`, or else YADE's text.
pub fn detect(text: &str) -> PackingFormat {
    match text.lines().map(str::trim).find(|l| !l.is_empty()) {
        Some("id,x,y,z,r") => PackingFormat::Csv,
        Some(l) if l.starts_with("ITEM:") => PackingFormat::Lammps,
        _ => PackingFormat::Yade,
    }
}

/// Reads a packing in any of the formats ([`detect`]). The error says what
/// is wrong and where (the line number, 1-based).
pub fn from_text(text: &str) -> Result<Packing> {
    let packing = match detect(text) {
        PackingFormat::Csv => read_csv(text)?,
        PackingFormat::Yade => read_yade(text)?,
        PackingFormat::Lammps => read_dump(text)?,
    };
    if packing.radius.is_empty() {
        bail!("the file holds no sphere");
    }
    Ok(packing)
}

/// One sphere from its numbers, checked: finite, r > 0.
fn sphere(x: f64, y: f64, z: f64, r: f64, line: usize, text: &str) -> Result<(DVec3, f64)> {
    if !(x.is_finite() && y.is_finite() && z.is_finite() && r.is_finite() && r > 0.0) {
        bail!("line {line} reads `{text}`: the position must be finite and the radius positive");
    }
    Ok((DVec3::new(x, y, z), r))
}

fn numbers(line: &str, sep: impl Fn(char) -> bool) -> Option<Vec<f64>> {
    line.split(sep)
        .filter(|c| !c.is_empty())
        .map(|c| c.trim().parse::<f64>().ok())
        .collect()
}

fn read_csv(text: &str) -> Result<Packing> {
    let mut p = Packing::default();
    let mut seen_header = false;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        if !seen_header {
            seen_header = true;
            continue;
        }
        match numbers(l, |c| c == ',').as_deref() {
            Some(&[_, x, y, z, r]) => {
                let (c, r) = sphere(x, y, z, r, i + 1, l)?;
                p.pos.push(c);
                p.radius.push(r);
            }
            _ => bail!(
                "line {} reads `{l}`: five numbers id,x,y,z,r (metres) on every line",
                i + 1
            ),
        }
    }
    Ok(p)
}

fn read_yade(text: &str) -> Result<Packing> {
    let mut p = Packing::default();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        match numbers(l, char::is_whitespace).as_deref() {
            Some(&[x, y, z, r]) => {
                let (c, r) = sphere(x, y, z, r, i + 1, l)?;
                p.pos.push(c);
                p.radius.push(r);
            }
            _ => bail!(
                "line {} reads `{l}`: four numbers x y z r (metres) on every line that is not a \
                 # comment (YADE textExt, format x_y_z_r), or the header id,x,y,z,r of a \
                 packing.csv, or a LAMMPS dump starting with ITEM: TIMESTEP",
                i + 1
            ),
        }
    }
    Ok(p)
}

fn read_dump(text: &str) -> Result<Packing> {
    let lines: Vec<&str> = text.lines().collect();
    let item = |name: &str| lines.iter().position(|l| l.trim_start().starts_with(name));
    let Some(k) = item("ITEM: NUMBER OF ATOMS") else {
        bail!("a LAMMPS dump without `ITEM: NUMBER OF ATOMS`");
    };
    let n: usize = lines
        .get(k + 1)
        .and_then(|l| l.trim().parse().ok())
        .with_context(|| format!("line {}: the number of atoms, an integer", k + 2))?;
    let Some(a) = item("ITEM: ATOMS") else {
        bail!("a LAMMPS dump without `ITEM: ATOMS`");
    };
    let columns: Vec<&str> = lines[a]
        .trim_start()
        .trim_start_matches("ITEM: ATOMS")
        .split_whitespace()
        .collect();
    let col = |names: &[&str]| columns.iter().position(|c| names.contains(c));
    let (Some(cx), Some(cy), Some(cz)) = (col(&["x", "xu"]), col(&["y", "yu"]), col(&["z", "zu"]))
    else {
        bail!(
            "line {}: the ATOMS columns `{}` lack x y z (or xu yu zu); scaled coordinates (xs) \
             are not read",
            a + 1,
            columns.join(" ")
        );
    };
    let (radius, half) = match (col(&["radius"]), col(&["diameter"])) {
        (Some(c), _) => (c, 1.0),
        (None, Some(c)) => (c, 0.5),
        _ => bail!(
            "line {}: the ATOMS columns `{}` lack radius (or diameter)",
            a + 1,
            columns.join(" ")
        ),
    };
    let id = col(&["id"]);
    let rows = lines.iter().enumerate().skip(a + 1).take(n);
    let mut spheres = Vec::with_capacity(n);
    for (i, line) in rows {
        let l = line.trim();
        let v = numbers(l, char::is_whitespace)
            .filter(|v| v.len() == columns.len())
            .with_context(|| {
                format!(
                    "line {} reads `{l}`: {} numbers, one per column of `ITEM: ATOMS {}`",
                    i + 1,
                    columns.len(),
                    columns.join(" ")
                )
            })?;
        let (c, r) = sphere(v[cx], v[cy], v[cz], half * v[radius], i + 1, l)?;
        spheres.push((id.map_or(0.0, |k| v[k]), c, r));
    }
    if spheres.len() < n {
        bail!(
            "the dump announces {n} atoms but lists {} after `ITEM: ATOMS`",
            spheres.len()
        );
    }
    // Stable ids in file order when the dump has none (a stable sort).
    spheres.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(Packing {
        pos: spheres.iter().map(|s| s.1).collect(),
        radius: spheres.iter().map(|s| s.2).collect(),
    })
}

/// Reads the packing file at `path`, in any of the formats.
pub fn read(path: &Path) -> Result<Packing> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    from_text(&text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Packing {
        Packing {
            pos: vec![
                DVec3::new(0.1, -0.2, 0.3),
                DVec3::new(1.0 / 3.0, 2e-17, 0.035),
                DVec3::new(-1.5e-3, 0.07, 0.14),
            ],
            radius: vec![0.002, 0.004 / 3.0, 6e-3],
        }
    }

    #[test]
    fn each_format_reads_back_what_it_wrote_bit_for_bit() {
        let p = sample();
        for f in [
            PackingFormat::Csv,
            PackingFormat::Yade,
            PackingFormat::Lammps,
        ] {
            let text = to_text(&p, f);
            assert_eq!(detect(&text), f, "{text}");
            let q = from_text(&text).unwrap();
            assert_eq!(q.pos, p.pos, "{f:?}");
            assert_eq!(q.radius, p.radius, "{f:?}");
        }
    }

    #[test]
    fn a_dump_is_read_by_column_name_and_ordered_by_id() {
        let text = "ITEM: TIMESTEP\n5000\nITEM: NUMBER OF ATOMS\n2\n\
                    ITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 2\n\
                    ITEM: ATOMS type diameter vx zu id x y\n\
                    1 0.004 0.0 0.5 7 0.25 0.75\n\
                    1 0.002 0.0 1.5 3 0.5 0.125\n\
                    ITEM: TIMESTEP\n6000\n";
        let p = from_text(text).unwrap();
        assert_eq!(
            p.pos,
            vec![DVec3::new(0.5, 0.125, 1.5), DVec3::new(0.25, 0.75, 0.5)]
        );
        assert_eq!(p.radius, vec![0.001, 0.002]);
    }

    #[test]
    fn yade_text_skips_comments_and_blank_lines() {
        // The peers' benchmark packings: a `# box` comment, then x y z r.
        let text = "# box 0 0 0 1 1 1\n\n1e-2 2e-2 3e-2 2e-3\n  4e-2\t5e-2 6e-2 1e-3  \n";
        let p = from_text(text).unwrap();
        assert_eq!(p.radius, vec![2e-3, 1e-3]);
        assert_eq!(p.pos[1], DVec3::new(4e-2, 5e-2, 6e-2));
    }

    #[test]
    fn bad_files_say_what_and_where() {
        let e = from_text("#format x_y_z_r\n0 0 0 0.001\n0 0 0.001\n").unwrap_err();
        assert!(
            format!("{e:#}").contains("line 3 reads `0 0 0.001`"),
            "{e:#}"
        );
        let e = from_text("0 0 0 -0.001\n").unwrap_err();
        assert!(format!("{e:#}").contains("radius positive"), "{e:#}");
        let e = from_text("id,x,y,z,r\n0,1,2,3\n").unwrap_err();
        assert!(
            format!("{e:#}").contains("five numbers id,x,y,z,r"),
            "{e:#}"
        );
        let dump = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: ATOMS id xs ys zs radius\n";
        let e = from_text(dump).unwrap_err();
        assert!(format!("{e:#}").contains("lack x y z"), "{e:#}");
        let dump =
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: ATOMS id x y z radius\n1 0 0 0 1\n";
        let e = from_text(dump).unwrap_err();
        assert!(
            format!("{e:#}").contains("announces 2 atoms but lists 1"),
            "{e:#}"
        );
        let e = from_text("# nothing\n").unwrap_err();
        assert!(format!("{e:#}").contains("no sphere"), "{e:#}");
    }
}
