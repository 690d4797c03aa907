//! Reads back the `.vtu` files that [`crate::vtk`] writes: one
//! UnstructuredGrid piece, every DataArray inline base64 binary with a
//! UInt64 byte-count header, little endian, uncompressed. It is a reader for
//! that format only, not for VTK files in general: anything else (appended
//! or ASCII data, compression, big endian, several pieces) is refused with a
//! message naming the file.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};

use super::Array;

/// The content of one `.vtu` file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VtuPiece {
    /// Point positions.
    pub points: Vec<[f64; 3]>,
    /// Per-point arrays, in file order.
    pub point_data: Vec<(String, Array)>,
    /// Per-cell arrays, in file order.
    pub cell_data: Vec<(String, Array)>,
    /// Cell connectivity (point indices).
    pub connectivity: Vec<i64>,
    /// End offset of each cell in `connectivity`.
    pub offsets: Vec<i64>,
    /// VTK cell type of each cell.
    pub types: Vec<u8>,
}

/// One decoded DataArray.
struct RawArray {
    name: String,
    ty: String,
    components: usize,
    bytes: Vec<u8>,
}

/// Reads a `.vtu` file written by [`crate::vtk`].
pub fn read_vtu(path: &Path) -> Result<VtuPiece> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_vtu(&text).with_context(|| format!("cannot parse {}", path.display()))
}

/// Parses the text of a `.vtu` file (see [`read_vtu`]).
pub fn parse_vtu(text: &str) -> Result<VtuPiece> {
    let header = tag_at(text, "<VTKFile").ok_or_else(|| anyhow!("no <VTKFile> element"))?;
    if attribute(header, "type").as_deref() != Some("UnstructuredGrid") {
        bail!("not an UnstructuredGrid file");
    }
    if attribute(header, "byte_order").as_deref() != Some("LittleEndian") {
        bail!("only little-endian files are read");
    }
    if attribute(header, "header_type").as_deref() != Some("UInt64") {
        bail!("only UInt64 array headers are read");
    }
    if attribute(header, "compressor").is_some() {
        bail!("compressed files are not read");
    }
    if text.matches("<Piece").count() != 1 {
        bail!("exactly one <Piece> expected");
    }
    let piece = tag_at(text, "<Piece").expect("counted above");
    let count = |name: &str| -> Result<usize> {
        attribute(piece, name)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| anyhow!("<Piece> has no valid {name}"))
    };
    let n_points = count("NumberOfPoints")?;
    let n_cells = count("NumberOfCells")?;

    let mut out = VtuPiece::default();
    let section = |open: &str, close: &str| -> Result<Vec<RawArray>> {
        match (text.find(open), text.find(close)) {
            (Some(a), Some(b)) if a < b => arrays(&text[a..b]),
            (None, None) => Ok(Vec::new()),
            _ => bail!("malformed {open} section"),
        }
    };
    for a in section("<PointData", "</PointData>")? {
        let v = to_array(&a, n_points)?;
        out.point_data.push((a.name, v));
    }
    for a in section("<CellData", "</CellData>")? {
        let v = to_array(&a, n_cells)?;
        out.cell_data.push((a.name, v));
    }
    let points = section("<Points", "</Points>")?;
    let p = points.first().ok_or_else(|| anyhow!("no <Points> array"))?;
    match to_array(p, n_points)? {
        Array::Vector(v) => out.points = v,
        _ => bail!("<Points> must be Float64 with 3 components"),
    }
    for a in section("<Cells", "</Cells>")? {
        match a.name.as_str() {
            "connectivity" => out.connectivity = int64s(&a)?,
            "offsets" => {
                out.offsets = int64s(&a)?;
                if out.offsets.len() != n_cells {
                    bail!("{} offsets for {n_cells} cells", out.offsets.len());
                }
            }
            "types" => {
                if a.ty != "UInt8" || a.bytes.len() != n_cells {
                    bail!("`types` must be UInt8, one per cell");
                }
                out.types = a.bytes;
            }
            _ => {}
        }
    }
    Ok(out)
}

/// The text of the opening tag that starts with `start`.
fn tag_at<'a>(text: &'a str, start: &str) -> Option<&'a str> {
    let a = text.find(start)?;
    let b = a + text[a..].find('>')?;
    Some(&text[a..=b])
}

fn attribute(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(xml_unescape(&tag[start..start + len]))
}

fn xml_unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&gt;", ">")
        .replace("&lt;", "<")
        .replace("&amp;", "&")
}

/// Every DataArray of a section, decoded.
fn arrays(section: &str) -> Result<Vec<RawArray>> {
    let mut out = Vec::new();
    let mut rest = section;
    while let Some(a) = rest.find("<DataArray") {
        let tag_end = a + rest[a..]
            .find('>')
            .ok_or_else(|| anyhow!("unterminated <DataArray>"))?;
        let tag = &rest[a..=tag_end];
        let name = attribute(tag, "Name").ok_or_else(|| anyhow!("a DataArray has no Name"))?;
        if attribute(tag, "format").as_deref() != Some("binary") {
            bail!("array `{name}`: only inline binary arrays are read");
        }
        let ty = attribute(tag, "type").ok_or_else(|| anyhow!("array `{name}` has no type"))?;
        let components = attribute(tag, "NumberOfComponents")
            .map_or(Some(1), |v| v.parse().ok())
            .filter(|&c| c > 0)
            .ok_or_else(|| anyhow!("array `{name}`: bad NumberOfComponents"))?;
        let body_end = tag_end
            + rest[tag_end..]
                .find("</DataArray>")
                .ok_or_else(|| anyhow!("array `{name}` is not closed"))?;
        let raw = base64_decode(&rest[tag_end + 1..body_end])
            .with_context(|| format!("array `{name}`"))?;
        if raw.len() < 8 {
            bail!("array `{name}`: no header");
        }
        let len = u64::from_le_bytes(raw[..8].try_into().expect("8 bytes")) as usize;
        if len != raw.len() - 8 {
            bail!(
                "array `{name}`: header says {len} bytes, {} present",
                raw.len() - 8
            );
        }
        out.push(RawArray {
            name,
            ty,
            components,
            bytes: raw[8..].to_vec(),
        });
        rest = &rest[body_end..];
    }
    Ok(out)
}

fn to_array(a: &RawArray, n: usize) -> Result<Array> {
    let size = match a.ty.as_str() {
        "Float64" => 8,
        "UInt32" => 4,
        other => bail!("array `{}`: type {other} is not read", a.name),
    };
    if a.bytes.len() != n * a.components * size {
        bail!(
            "array `{}`: {} bytes for {n} values of {} x {}",
            a.name,
            a.bytes.len(),
            a.components,
            a.ty
        );
    }
    match (a.ty.as_str(), a.components) {
        ("Float64", 1) => Ok(Array::Scalar(f64s(&a.bytes))),
        ("Float64", 3) => Ok(Array::Vector(
            f64s(&a.bytes)
                .chunks(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
        )),
        ("UInt32", 1) => Ok(Array::Id(
            a.bytes
                .chunks(4)
                .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect(),
        )),
        (ty, c) => bail!("array `{}`: {c} components of {ty} are not read", a.name),
    }
}

fn f64s(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

fn int64s(a: &RawArray) -> Result<Vec<i64>> {
    if a.ty != "Int64" || a.components != 1 || !a.bytes.len().is_multiple_of(8) {
        bail!("`{}` must be Int64 with one component", a.name);
    }
    Ok(a.bytes
        .chunks(8)
        .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

/// Standard base64 with padding (RFC 4648); whitespace is skipped.
fn base64_decode(s: &str) -> Result<Vec<u8>> {
    let val = |c: u8| -> Result<u32> {
        Ok(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => bail!("invalid base64 character {:?}", c as char),
        } as u32)
    };
    let bytes: Vec<u8> = s.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    if !bytes.len().is_multiple_of(4) {
        bail!("base64 length {} is not a multiple of 4", bytes.len());
    }
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3);
    for q in bytes.chunks(4) {
        let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 {
            bail!("bad base64 padding");
        }
        let mut n = 0u32;
        for &c in q {
            n = (n << 6) | if c == b'=' { 0 } else { val(c)? };
        }
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vtk::{write_lines_vtu, write_particles_vtu, write_surface_vtu, Field};

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("triax-vturead-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn particles_round_trip() {
        let path = temp("grains.vtu");
        let pos = [[0.0, 0.0, 0.0], [1.0, -2.0, 3.5], [-1.5, 0.25, 1e-3]];
        let radius = [0.004, 0.005, f64::NAN];
        let ids = [7u32, 8, 9];
        let vel = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
        write_particles_vtu(
            &path,
            &pos,
            &[
                ("id", Field::Id(&ids)),
                ("radius", Field::Scalar(&radius)),
                ("velocity & <spin>", Field::Vector(&vel)),
            ],
        )
        .unwrap();
        let p = read_vtu(&path).unwrap();
        assert_eq!(p.points, pos);
        assert_eq!(p.point_data.len(), 3);
        assert_eq!(p.point_data[0], ("id".into(), Array::Id(ids.to_vec())));
        match &p.point_data[1] {
            (n, Array::Scalar(r)) => {
                assert_eq!(n, "radius");
                assert_eq!(r[..2], radius[..2]);
                assert!(r[2].is_nan());
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            p.point_data[2],
            ("velocity & <spin>".into(), Array::Vector(vel.to_vec()))
        );
        assert_eq!(p.connectivity, vec![0, 1, 2]);
        assert_eq!(p.offsets, vec![1, 2, 3]);
        assert_eq!(p.types, vec![1, 1, 1]);
    }

    #[test]
    fn surface_and_lines_round_trip() {
        let verts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let path = temp("surface.vtu");
        write_surface_vtu(
            &path,
            &verts,
            &[[0, 1, 2], [1, 3, 2]],
            &[("radius", Field::Scalar(&[1.0; 4]))],
            &[("area", Field::Scalar(&[0.5, 0.25]))],
        )
        .unwrap();
        let s = read_vtu(&path).unwrap();
        assert_eq!(s.points, verts);
        assert_eq!(s.connectivity, vec![0, 1, 2, 1, 3, 2]);
        assert_eq!(s.offsets, vec![3, 6]);
        assert_eq!(s.types, vec![5, 5]);
        assert_eq!(
            s.cell_data,
            vec![("area".into(), Array::Scalar(vec![0.5, 0.25]))]
        );
        let path = temp("lines.vtu");
        write_lines_vtu(
            &path,
            &verts,
            &[[0, 3], [1, 2], [2, 3]],
            &[],
            &[("force_n", Field::Scalar(&[1.0, 2.0, 3.0]))],
        )
        .unwrap();
        let l = read_vtu(&path).unwrap();
        assert_eq!(l.connectivity, vec![0, 3, 1, 2, 2, 3]);
        assert_eq!(l.offsets, vec![2, 4, 6]);
        assert!(l.point_data.is_empty());
    }

    #[test]
    fn corrupt_files_are_refused() {
        let path = temp("bad.vtu");
        write_particles_vtu(&path, &[[0.0; 3]; 2], &[("r", Field::Scalar(&[1.0, 2.0]))]).unwrap();
        let good = std::fs::read_to_string(&path).unwrap();
        // A truncated payload, a wrong point count, and not a VTK file.
        let cut = good.replacen("format=\"binary\">", "format=\"binary\">AAAA", 1);
        assert!(parse_vtu(&cut).is_err());
        let wrong = good.replace("NumberOfPoints=\"2\"", "NumberOfPoints=\"3\"");
        let e = parse_vtu(&wrong).unwrap_err();
        assert!(format!("{e:#}").contains("array `r`"), "{e:#}");
        assert!(parse_vtu("hello").is_err());
        let e = read_vtu(&temp("absent.vtu")).unwrap_err();
        assert!(format!("{e:#}").contains("absent.vtu"), "{e:#}");
    }

    #[test]
    fn base64_vectors() {
        for (text, bytes) in [
            ("", ""),
            ("Zg==", "f"),
            ("Zm8=", "fo"),
            ("Zm9vYmFy", "foobar"),
        ] {
            assert_eq!(base64_decode(text).unwrap(), bytes.as_bytes());
        }
        assert!(base64_decode("Zm9").is_err());
        assert!(base64_decode("Zm9*").is_err());
    }
}
