//! VTK XML files for ParaView (and Python's `meshio`).
//!
//! Everything is written as `.vtu` (UnstructuredGrid) rather than `.vtp`:
//! ParaView reads both, but `meshio` reads only `.vtu`. Particles are vertex
//! cells (use ParaView's "Point Gaussian" representation with the `radius`
//! array as scale), the membrane is a triangle surface, force chains are line
//! segments. Arrays are inline base64 binary (`format="binary"`, UInt64
//! headers, little endian), uncompressed.
//!
//! Every file is written to a temporary name and renamed into place, and the
//! `.pvd` collection is rewritten the same way after each snapshot, so a
//! crash never leaves a truncated file or a collection that names one.

use std::fmt::Write as _;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

pub mod read;

/// Per-point (or per-cell) data: one value or vector per point.
#[derive(Debug, Clone, Copy)]
pub enum Field<'a> {
    /// One float per point (radius, stress, D²min, ...).
    Scalar(&'a [f64]),
    /// One unsigned integer per point (ids, flags, ...).
    Id(&'a [u32]),
    /// One 3-vector per point (velocity, displacement, rotation, ...).
    Vector(&'a [[f64; 3]]),
}

impl Field<'_> {
    fn len(&self) -> usize {
        match self {
            Field::Scalar(v) => v.len(),
            Field::Id(v) => v.len(),
            Field::Vector(v) => v.len(),
        }
    }
}

/// A named array.
pub type NamedField<'a> = (&'a str, Field<'a>);

/// Cell types of the VTK format used here.
const VTK_VERTEX: u8 = 1;
const VTK_LINE: u8 = 3;
const VTK_TRIANGLE: u8 = 5;

/// Particles as points with vertex cells, and their per-particle arrays.
pub fn write_particles_vtu(
    path: &Path,
    positions: &[[f64; 3]],
    point_data: &[NamedField],
) -> io::Result<()> {
    let cells: Vec<u32> = (0..positions.len() as u32).collect();
    write_unstructured(path, positions, &cells, 1, VTK_VERTEX, point_data, &[])
}

/// A triangle surface (the membrane: ball centres and the triangles of §4.4).
pub fn write_surface_vtu(
    path: &Path,
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    point_data: &[NamedField],
    cell_data: &[NamedField],
) -> io::Result<()> {
    let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
    write_unstructured(
        path,
        vertices,
        &flat,
        3,
        VTK_TRIANGLE,
        point_data,
        cell_data,
    )
}

/// Line segments between points (contact-force chains: particle centres and
/// one segment per contact, the force in `cell_data`).
pub fn write_lines_vtu(
    path: &Path,
    points: &[[f64; 3]],
    segments: &[[u32; 2]],
    point_data: &[NamedField],
    cell_data: &[NamedField],
) -> io::Result<()> {
    let flat: Vec<u32> = segments.iter().flatten().copied().collect();
    write_unstructured(path, points, &flat, 2, VTK_LINE, point_data, cell_data)
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// An UnstructuredGrid whose cells all have `per_cell` points of `cell_type`.
fn write_unstructured(
    path: &Path,
    points: &[[f64; 3]],
    connectivity: &[u32],
    per_cell: usize,
    cell_type: u8,
    point_data: &[NamedField],
    cell_data: &[NamedField],
) -> io::Result<()> {
    let n_points = points.len();
    let n_cells = connectivity.len() / per_cell;
    if let Some(bad) = connectivity.iter().find(|&&i| i as usize >= n_points) {
        return Err(invalid(format!(
            "{}: cell refers to point {bad} of {n_points}",
            path.display()
        )));
    }
    for (set, n, what) in [
        (point_data, n_points, "points"),
        (cell_data, n_cells, "cells"),
    ] {
        for (name, field) in set {
            if field.len() != n {
                return Err(invalid(format!(
                    "{}: array `{name}` has {} values for {n} {what}",
                    path.display(),
                    field.len()
                )));
            }
        }
    }

    let mut x = String::with_capacity(64 + 40 * n_points);
    x.push_str("<?xml version=\"1.0\"?>\n");
    x.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n<UnstructuredGrid>\n",
    );
    let _ = writeln!(
        x,
        "<Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">"
    );
    x.push_str("<PointData>\n");
    for (name, field) in point_data {
        push_field(&mut x, name, field);
    }
    x.push_str("</PointData>\n<CellData>\n");
    for (name, field) in cell_data {
        push_field(&mut x, name, field);
    }
    x.push_str("</CellData>\n<Points>\n");
    push_array(
        &mut x,
        "Points",
        "Float64",
        3,
        &f64_bytes(points.iter().flatten()),
    );
    x.push_str("</Points>\n<Cells>\n");
    let conn: Vec<u8> = connectivity
        .iter()
        .flat_map(|&i| i64::from(i).to_le_bytes())
        .collect();
    push_array(&mut x, "connectivity", "Int64", 1, &conn);
    let offsets: Vec<u8> = (1..=n_cells)
        .flat_map(|c| ((c * per_cell) as i64).to_le_bytes())
        .collect();
    push_array(&mut x, "offsets", "Int64", 1, &offsets);
    push_array(&mut x, "types", "UInt8", 1, &vec![cell_type; n_cells]);
    x.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomically(path, x.as_bytes())
}

fn f64_bytes<'a>(values: impl Iterator<Item = &'a f64>) -> Vec<u8> {
    values.flat_map(|v| v.to_le_bytes()).collect()
}

fn push_field(x: &mut String, name: &str, field: &Field) {
    match field {
        Field::Scalar(v) => push_array(x, name, "Float64", 1, &f64_bytes(v.iter())),
        Field::Id(v) => {
            let bytes: Vec<u8> = v.iter().flat_map(|i| i.to_le_bytes()).collect();
            push_array(x, name, "UInt32", 1, &bytes);
        }
        Field::Vector(v) => push_array(x, name, "Float64", 3, &f64_bytes(v.iter().flatten())),
    }
}

/// One inline binary DataArray: base64 of (UInt64 byte count ‖ data).
fn push_array(x: &mut String, name: &str, ty: &str, components: usize, data: &[u8]) {
    let _ = write!(
        x,
        "<DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{components}\" \
         format=\"binary\">",
        xml_escape(name)
    );
    let mut payload = Vec::with_capacity(8 + data.len());
    payload.extend_from_slice(&(data.len() as u64).to_le_bytes());
    payload.extend_from_slice(data);
    base64_into(x, &payload);
    x.push_str("</DataArray>\n");
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding (RFC 4648), as VTK expects.
fn base64_into(out: &mut String, data: &[u8]) {
    out.reserve(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(B64[(n >> 18) as usize & 63] as char);
        out.push(B64[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            B64[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            B64[n as usize & 63] as char
        } else {
            '='
        });
    }
}

/// Write `bytes` to `path` through a temporary file in the same folder, then
/// rename: readers see the old file or the new one, never a partial one.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut tmp_name = path.file_name().unwrap_or_default().to_owned();
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_data()?;
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io::Error::new(e.kind(), format!("{}: {e}", path.display()))
    })
}

/// One entry of a `.pvd` collection.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    /// Time value shown by ParaView (simulated time, s, or axial strain).
    pub timestep: f64,
    /// Part number, for several datasets at one time (0 when only one).
    pub part: u32,
    /// Data file, relative to the `.pvd`'s folder.
    pub file: String,
}

/// A `.pvd` time series kept valid on disk after every snapshot.
#[derive(Debug)]
pub struct PvdWriter {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl PvdWriter {
    /// Start an empty collection at `path` (written immediately).
    pub fn create(path: &Path) -> io::Result<Self> {
        let w = Self {
            path: path.to_path_buf(),
            entries: Vec::new(),
        };
        w.flush()?;
        Ok(w)
    }

    /// Continue an existing collection written by this type (after a resume);
    /// an absent file starts an empty one.
    pub fn open(path: &Path) -> io::Result<Self> {
        let text = match fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Self::create(path),
            Err(e) => return Err(io::Error::new(e.kind(), format!("{}: {e}", path.display()))),
        };
        let mut entries = Vec::new();
        for line in text.lines().filter(|l| l.contains("<DataSet")) {
            let bad = || {
                io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("{}: unreadable entry `{}`", path.display(), line.trim()),
                )
            };
            let timestep = attribute(line, "timestep")
                .and_then(|v| v.parse().ok())
                .ok_or_else(bad)?;
            let part = attribute(line, "part")
                .map_or(Some(0), |v| v.parse().ok())
                .ok_or_else(bad)?;
            let file = attribute(line, "file").ok_or_else(bad)?;
            entries.push(PvdEntry {
                timestep,
                part,
                file: xml_unescape(&file),
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// Add a snapshot file (relative to the `.pvd`'s folder) and rewrite the collection.
    pub fn add(&mut self, timestep: f64, file: &str) -> io::Result<()> {
        self.add_part(timestep, 0, file)
    }

    /// Add one part of a multi-part snapshot and rewrite the collection.
    pub fn add_part(&mut self, timestep: f64, part: u32, file: &str) -> io::Result<()> {
        self.entries.push(PvdEntry {
            timestep,
            part,
            file: file.to_string(),
        });
        self.flush()
    }

    /// Forget the entries after `timestep` (a resume from an earlier checkpoint
    /// rewrites them) and rewrite the collection.
    pub fn drop_after(&mut self, timestep: f64) -> io::Result<()> {
        self.entries.retain(|e| e.timestep <= timestep);
        self.flush()
    }

    /// The entries, in the order added.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    fn flush(&self) -> io::Result<()> {
        let mut x = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" \
             byte_order=\"LittleEndian\">\n<Collection>\n",
        );
        for e in &self.entries {
            let _ = writeln!(
                x,
                "<DataSet timestep=\"{:e}\" group=\"\" part=\"{}\" file=\"{}\"/>",
                e.timestep,
                e.part,
                xml_escape(&e.file)
            );
        }
        x.push_str("</Collection>\n</VTKFile>\n");
        write_atomically(&self.path, x.as_bytes())
    }
}

fn attribute(line: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = line.find(&key)? + key.len();
    let len = line[start..].find('"')?;
    Some(line[start..start + len].to_string())
}

fn xml_unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&gt;", ">")
        .replace("&lt;", "<")
        .replace("&amp;", "&")
}

/// One array of per-point (or per-cell) values, owned.
#[derive(Debug, Clone, PartialEq)]
pub enum Array {
    /// One float per point.
    Scalar(Vec<f64>),
    /// One unsigned integer per point.
    Id(Vec<u32>),
    /// One 3-vector per point.
    Vector(Vec<[f64; 3]>),
}

impl Array {
    /// The borrowed form the VTK writer takes.
    pub fn as_field(&self) -> Field<'_> {
        match self {
            Array::Scalar(v) => Field::Scalar(v),
            Array::Id(v) => Field::Id(v),
            Array::Vector(v) => Field::Vector(v),
        }
    }

    /// One scalar per point: the value, a vector's magnitude, or (with
    /// `component` 0–2) one of its components.
    pub fn scalars(&self, component: Option<usize>) -> Vec<f64> {
        match (self, component) {
            (Array::Scalar(v), _) => v.clone(),
            (Array::Id(v), _) => v.iter().map(|&i| f64::from(i)).collect(),
            (Array::Vector(v), Some(c)) => v.iter().map(|x| x[c.min(2)]).collect(),
            (Array::Vector(v), None) => v
                .iter()
                .map(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt())
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("triax-vtk-{}-{name}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn base64_decode(s: &str) -> Vec<u8> {
        let val = |c: u8| B64.iter().position(|&b| b == c).unwrap() as u32;
        let bytes: Vec<u8> = s.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
        let mut out = Vec::new();
        for q in bytes.chunks(4) {
            let pad = q.iter().filter(|&&c| c == b'=').count();
            let n = q
                .iter()
                .map(|&c| if c == b'=' { 0 } else { val(c) })
                .fold(0u32, |acc, v| (acc << 6) | v);
            let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            out.extend_from_slice(&b[..3 - pad]);
        }
        out
    }

    /// The decoded payload of the DataArray named `name` (header checked).
    fn array(xml: &str, name: &str) -> Vec<u8> {
        let tag = format!("Name=\"{name}\"");
        let at = xml.find(&tag).unwrap_or_else(|| panic!("no array {name}"));
        let start = at + xml[at..].find('>').unwrap() + 1;
        let end = start + xml[start..].find("</DataArray>").unwrap();
        let raw = base64_decode(&xml[start..end]);
        let len = u64::from_le_bytes(raw[..8].try_into().unwrap()) as usize;
        assert_eq!(len, raw.len() - 8, "header of {name}");
        raw[8..].to_vec()
    }

    fn f64s(bytes: &[u8]) -> Vec<f64> {
        bytes
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut s = String::new();
            base64_into(&mut s, input.as_bytes());
            assert_eq!(s, expected);
            assert_eq!(base64_decode(&s), input.as_bytes());
        }
    }

    #[test]
    fn particles_file_parses_back() {
        let dir = temp_dir("particles");
        let path = dir.join("particles_0001.vtu");
        let pos = [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [-1.5, 0.25, 1e-3]];
        let radius = [0.004, 0.005, 0.006];
        let ids = [7u32, 8, 9];
        let vel = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        write_particles_vtu(
            &path,
            &pos,
            &[
                ("id", Field::Id(&ids)),
                ("radius", Field::Scalar(&radius)),
                ("velocity", Field::Vector(&vel)),
            ],
        )
        .unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(xml.contains("NumberOfPoints=\"3\" NumberOfCells=\"3\""));
        assert_eq!(
            f64s(&array(&xml, "Points")),
            pos.iter().flatten().copied().collect::<Vec<_>>()
        );
        assert_eq!(f64s(&array(&xml, "radius")), radius);
        let id_bytes = array(&xml, "id");
        let back: Vec<u32> = id_bytes
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, ids);
        assert_eq!(f64s(&array(&xml, "velocity")).len(), 9);
        assert_eq!(array(&xml, "types"), vec![VTK_VERTEX; 3]);
        assert!(!dir.join("particles_0001.vtu.tmp").exists());
    }

    #[test]
    fn surface_file_parses_back() {
        let dir = temp_dir("surface");
        let path = dir.join("membrane.vtu");
        let verts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let tris = [[0u32, 1, 2], [1, 3, 2]];
        let pressure = [150.0, 150.0];
        write_surface_vtu(
            &path,
            &verts,
            &tris,
            &[],
            &[("area", Field::Scalar(&pressure))],
        )
        .unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(xml.contains("NumberOfPoints=\"4\" NumberOfCells=\"2\""));
        let conn: Vec<i64> = array(&xml, "connectivity")
            .chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(conn, vec![0, 1, 2, 1, 3, 2]);
        let offsets: Vec<i64> = array(&xml, "offsets")
            .chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(offsets, vec![3, 6]);
        assert_eq!(array(&xml, "types"), vec![VTK_TRIANGLE; 2]);
    }

    #[test]
    fn inconsistent_input_is_rejected() {
        let dir = temp_dir("bad");
        let pos = [[0.0; 3]; 2];
        let short = [1.0];
        assert!(
            write_particles_vtu(&dir.join("a.vtu"), &pos, &[("r", Field::Scalar(&short))]).is_err()
        );
        assert!(write_surface_vtu(&dir.join("b.vtu"), &pos, &[[0, 1, 2]], &[], &[]).is_err());
        assert!(write_particles_vtu(Path::new("/nonexistent-dir/p.vtu"), &pos, &[]).is_err());
    }

    #[test]
    fn pvd_is_valid_after_every_snapshot_and_reopens() {
        let dir = temp_dir("pvd");
        let path = dir.join("particles.pvd");
        let mut pvd = PvdWriter::create(&path).unwrap();
        let count = |p: &Path| fs::read_to_string(p).unwrap().matches("<DataSet ").count();
        assert_eq!(count(&path), 0);
        pvd.add(0.0, "particles_0000.vtu").unwrap();
        pvd.add(1.5e-3, "particles_0001.vtu").unwrap();
        assert_eq!(count(&path), 2);
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.trim_end().ends_with("</VTKFile>"));
        assert!(text.contains("timestep=\"1.5e-3\""));

        let mut again = PvdWriter::open(&path).unwrap();
        assert_eq!(again.entries(), pvd.entries());
        again.add_part(3e-3, 1, "membrane_0002.vtu").unwrap();
        again.drop_after(2e-3).unwrap();
        assert_eq!(again.entries().len(), 2);
        assert_eq!(count(&path), 2);
    }

    /// Reads the files back with Python's meshio (`pip install meshio`), an
    /// independent reader. Runs wherever python3 has meshio; where it has
    /// not, it says it skipped — unless `TRIAX_REQUIRE_MESHIO=1` (set by
    /// `.ci/run`, which installs meshio), where it fails.
    #[test]
    fn meshio_reads_the_files() {
        if !crate::meshio_available() {
            return;
        }
        let dir = temp_dir("meshio");
        let pos = [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [-1.5, 0.25, 1e-3]];
        let radius = [0.004, 0.005, 0.006];
        let ids = [7u32, 8, 9];
        let vel = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        write_particles_vtu(
            &dir.join("particles.vtu"),
            &pos,
            &[
                ("id", Field::Id(&ids)),
                ("radius", Field::Scalar(&radius)),
                ("velocity", Field::Vector(&vel)),
            ],
        )
        .unwrap();
        let verts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        write_surface_vtu(
            &dir.join("membrane.vtu"),
            &verts,
            &[[0, 1, 2], [1, 3, 2]],
            &[("id", Field::Id(&[0, 1, 2, 3]))],
            &[("area", Field::Scalar(&[0.5, 0.5]))],
        )
        .unwrap();
        write_lines_vtu(
            &dir.join("chains.vtu"),
            &pos,
            &[[0, 1], [1, 2]],
            &[],
            &[("force_n", Field::Scalar(&[1.0, 2.0]))],
        )
        .unwrap();
        let script = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tools/check_vtk_meshio.py"
        );
        let out = std::process::Command::new("python3")
            .arg(script)
            .arg(&dir)
            .output()
            .expect("python3");
        let text = String::from_utf8_lossy(&out.stdout).to_string()
            + &String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{text}");
        assert!(text.contains("particles.vtu: 3 points, vertex 3"), "{text}");
        assert!(
            text.contains("membrane.vtu: 4 points, triangle 2"),
            "{text}"
        );
        assert!(text.contains("chains.vtu: 3 points, line 2"), "{text}");
    }
}
