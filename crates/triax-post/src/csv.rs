//! Streaming CSV: a header, then rows, each flushed to the OS as it is written
//! so that a crash loses nothing already computed (SPEC §6). Every I/O error
//! is returned (a full disk is an error, never a silent loss: SPEC §9).

use std::fs::{File, OpenOptions};
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// One CSV field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell<'a> {
    /// An integer (step counts, ids).
    Int(u64),
    /// A float, written so that it reads back to the same value.
    Float(f64),
    /// Text, quoted when it contains a comma, quote or newline.
    Text(&'a str),
}

impl From<u64> for Cell<'_> {
    fn from(v: u64) -> Self {
        Cell::Int(v)
    }
}

impl From<usize> for Cell<'_> {
    fn from(v: usize) -> Self {
        Cell::Int(v as u64)
    }
}

impl From<u32> for Cell<'_> {
    fn from(v: u32) -> Self {
        Cell::Int(u64::from(v))
    }
}

impl From<f64> for Cell<'_> {
    fn from(v: f64) -> Self {
        Cell::Float(v)
    }
}

impl<'a> From<&'a str> for Cell<'a> {
    fn from(v: &'a str) -> Self {
        Cell::Text(v)
    }
}

/// A float as text: shortest representation that parses back exactly;
/// exponent notation for very small or large magnitudes. NaN and ±inf are
/// written `NaN`, `inf`, `-inf` (read by pandas and numpy).
pub fn format_float(v: f64) -> String {
    let a = v.abs();
    if v.is_nan() {
        "NaN".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if a == 0.0 || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn write_cell(out: &mut impl Write, cell: &Cell) -> io::Result<()> {
    match cell {
        Cell::Int(v) => write!(out, "{v}"),
        Cell::Float(v) => out.write_all(format_float(*v).as_bytes()),
        Cell::Text(s) => {
            if s.contains([',', '"', '\n', '\r']) {
                write!(out, "\"{}\"", s.replace('"', "\"\""))
            } else {
                out.write_all(s.as_bytes())
            }
        }
    }
}

/// One CSV line: the cells, comma-separated, and a newline.
fn write_line(out: &mut impl Write, cells: &[Cell]) -> io::Result<()> {
    for (i, cell) in cells.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        write_cell(out, cell)?;
    }
    out.write_all(b"\n")
}

/// A CSV file written row by row.
pub struct CsvWriter {
    out: BufWriter<File>,
    path: PathBuf,
    columns: usize,
}

impl CsvWriter {
    /// Create (or truncate) `path` and write the header line.
    pub fn create(path: &Path, header: &[&str]) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| with_path(e, path))?;
        let mut w = Self {
            out: BufWriter::new(file),
            path: path.to_path_buf(),
            columns: header.len(),
        };
        let cells: Vec<Cell> = header.iter().map(|h| Cell::Text(h)).collect();
        w.write_row(&cells)?;
        Ok(w)
    }

    /// Open an existing file to append rows (after a resume). Its header must
    /// be exactly `header`; an absent or empty file is created with it.
    pub fn append(path: &Path, header: &[&str]) -> io::Result<Self> {
        let existing = match File::open(path) {
            Ok(f) => {
                let mut first = String::new();
                BufReader::new(f)
                    .read_line(&mut first)
                    .map_err(|e| with_path(e, path))?;
                Some(first)
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => return Err(with_path(e, path)),
        };
        match existing {
            None => Self::create(path, header),
            Some(first) if first.is_empty() => Self::create(path, header),
            Some(first) => {
                if first.trim_end_matches(['\n', '\r']) != header.join(",") {
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!(
                            "{}: header `{}` differs from the expected `{}`",
                            path.display(),
                            first.trim_end(),
                            header.join(",")
                        ),
                    ));
                }
                let file = OpenOptions::new()
                    .append(true)
                    .open(path)
                    .map_err(|e| with_path(e, path))?;
                Ok(Self {
                    out: BufWriter::new(file),
                    path: path.to_path_buf(),
                    columns: header.len(),
                })
            }
        }
    }

    /// Write one row and flush it. The row must have one cell per column.
    pub fn write_row(&mut self, cells: &[Cell]) -> io::Result<()> {
        if cells.len() != self.columns {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{}: row of {} fields for {} columns",
                    self.path.display(),
                    cells.len(),
                    self.columns
                ),
            ));
        }
        let path = &self.path;
        let result = write_line(&mut self.out, cells).and_then(|()| self.out.flush());
        result.map_err(|e| with_path(e, path))
    }

    /// Flush and sync the file to disk (call at stage ends and checkpoints).
    pub fn sync(&mut self) -> io::Result<()> {
        self.out.flush().map_err(|e| with_path(e, &self.path))?;
        self.out
            .get_ref()
            .sync_data()
            .map_err(|e| with_path(e, &self.path))
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

fn with_path(e: io::Error, path: &Path) -> io::Error {
    io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

/// The columns of `timeseries.csv`, in the order fixed by SPEC §8.1.
pub const TIMESERIES_COLUMNS: [&str; 14] = [
    "step",
    "time_s",
    "stage",
    "axial_strain",
    "volumetric_strain",
    "sigma1_kpa",
    "sigma3_kpa",
    "q_kpa",
    "p_kpa",
    "platen_stress_kpa",
    "porosity",
    "coordination",
    "unbalanced_ratio",
    "inertial_number",
];

/// One record of `timeseries.csv`. Strains are fractions, compression positive;
/// stresses in kPa.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeseriesRow<'a> {
    /// Step number.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Stage name (`settle`, `consolidate`, `shear`, ...).
    pub stage: &'a str,
    /// ε1 = ln(H0/H).
    pub axial_strain: f64,
    /// εv = ln(V0/V).
    pub volumetric_strain: f64,
    /// σ1 (= σzz of the contact stress tensor), kPa.
    pub sigma1_kpa: f64,
    /// Measured σ3 (mean radial stress), kPa.
    pub sigma3_kpa: f64,
    /// q = σ1 − σ3, kPa.
    pub q_kpa: f64,
    /// p = (σ1 + 2σ3)/3, kPa.
    pub p_kpa: f64,
    /// Platen force / (V/H), kPa.
    pub platen_stress_kpa: f64,
    /// Porosity.
    pub porosity: f64,
    /// Mean coordination number.
    pub coordination: f64,
    /// Unbalanced-force ratio.
    pub unbalanced_ratio: f64,
    /// Inertial number.
    pub inertial_number: f64,
}

/// `timeseries.csv`: the SPEC columns, then any extra columns given at creation.
pub struct TimeseriesWriter {
    csv: CsvWriter,
    extra: usize,
}

impl TimeseriesWriter {
    fn header(extra_columns: &[&str]) -> Vec<String> {
        TIMESERIES_COLUMNS
            .iter()
            .chain(extra_columns)
            .map(|s| s.to_string())
            .collect()
    }

    /// Create the file with the SPEC columns followed by `extra_columns`.
    pub fn create(path: &Path, extra_columns: &[&str]) -> io::Result<Self> {
        let header = Self::header(extra_columns);
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        Ok(Self {
            csv: CsvWriter::create(path, &header)?,
            extra: extra_columns.len(),
        })
    }

    /// Append to an existing file with the same columns (resume).
    pub fn append(path: &Path, extra_columns: &[&str]) -> io::Result<Self> {
        let header = Self::header(extra_columns);
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        Ok(Self {
            csv: CsvWriter::append(path, &header)?,
            extra: extra_columns.len(),
        })
    }

    /// Write one record, flushed. `extra` has one value per extra column.
    pub fn write(&mut self, row: &TimeseriesRow, extra: &[f64]) -> io::Result<()> {
        if extra.len() != self.extra {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} extra values for {} extra columns",
                    extra.len(),
                    self.extra
                ),
            ));
        }
        self.csv.write_row(&timeseries_cells(row, extra))
    }

    /// The bytes of a `timeseries.csv` holding exactly `rows`: what
    /// [`Self::create`] and one [`Self::write`] per row put in the file
    /// (resume rebuilds or checks the file's kept part with it).
    pub fn encode<'r>(
        extra_columns: &[&str],
        rows: impl IntoIterator<Item = (TimeseriesRow<'r>, Vec<f64>)>,
    ) -> Vec<u8> {
        let header = Self::header(extra_columns);
        let header: Vec<Cell> = header.iter().map(|h| Cell::Text(h)).collect();
        let mut out = Vec::new();
        write_line(&mut out, &header).expect("writing to memory");
        for (row, extra) in rows {
            write_line(&mut out, &timeseries_cells(&row, &extra)).expect("writing to memory");
        }
        out
    }

    /// Flush and sync to disk.
    pub fn sync(&mut self) -> io::Result<()> {
        self.csv.sync()
    }
}

/// The cells of one `timeseries.csv` row.
fn timeseries_cells<'r>(row: &TimeseriesRow<'r>, extra: &[f64]) -> Vec<Cell<'r>> {
    let mut cells = vec![
        Cell::Int(row.step),
        Cell::Float(row.time_s),
        Cell::Text(row.stage),
        Cell::Float(row.axial_strain),
        Cell::Float(row.volumetric_strain),
        Cell::Float(row.sigma1_kpa),
        Cell::Float(row.sigma3_kpa),
        Cell::Float(row.q_kpa),
        Cell::Float(row.p_kpa),
        Cell::Float(row.platen_stress_kpa),
        Cell::Float(row.porosity),
        Cell::Float(row.coordination),
        Cell::Float(row.unbalanced_ratio),
        Cell::Float(row.inertial_number),
    ];
    cells.extend(extra.iter().map(|v| Cell::Float(*v)));
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("triax-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn row(step: u64) -> TimeseriesRow<'static> {
        TimeseriesRow {
            step,
            time_s: 1.5e-7 * step as f64,
            stage: "shear",
            axial_strain: 0.001,
            volumetric_strain: -2.5e-5,
            sigma1_kpa: 250.0,
            sigma3_kpa: 100.0,
            q_kpa: 150.0,
            p_kpa: 150.0,
            platen_stress_kpa: 249.0,
            porosity: 0.38,
            coordination: 4.5,
            unbalanced_ratio: 1e-4,
            inertial_number: 1e-3,
        }
    }

    #[test]
    fn timeseries_rows_are_on_disk_as_soon_as_written() {
        let path = temp("ts.csv");
        let mut w = TimeseriesWriter::create(&path, &["energy_j"]).unwrap();
        w.write(&row(10), &[0.25]).unwrap();
        // Read while the writer is still open: nothing may be held in a buffer.
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(
            lines[0],
            "step,time_s,stage,axial_strain,volumetric_strain,sigma1_kpa,sigma3_kpa,q_kpa,\
             p_kpa,platen_stress_kpa,porosity,coordination,unbalanced_ratio,inertial_number,energy_j"
        );
        let fields: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(fields.len(), 15);
        assert_eq!(fields[0], "10");
        assert_eq!(fields[2], "shear");
        assert_eq!(fields[4].parse::<f64>().unwrap(), -2.5e-5);
        assert_eq!(fields[1].parse::<f64>().unwrap(), 1.5e-7 * 10.0);
        assert!(w.write(&row(11), &[]).is_err(), "wrong extra count");
        drop(w);

        let mut w = TimeseriesWriter::append(&path, &["energy_j"]).unwrap();
        w.write(&row(20), &[0.5]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert!(
            TimeseriesWriter::append(&path, &[]).is_err(),
            "header mismatch"
        );
    }

    #[test]
    fn text_is_quoted_and_floats_round_trip() {
        let path = temp("q.csv");
        let mut w = CsvWriter::create(&path, &["a", "b"]).unwrap();
        w.write_row(&[Cell::Text("x,\"y\""), Cell::Float(1e-300)])
            .unwrap();
        assert!(w.write_row(&[Cell::Int(1)]).is_err());
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, "a,b\n\"x,\"\"y\"\"\",1e-300\n");
        for v in [0.1, 1.0 / 3.0, 2.5e-9, 6.02e23, -0.0, 123456.0] {
            assert_eq!(format_float(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn unwritable_path_is_an_error() {
        let err = CsvWriter::create(Path::new("/nonexistent-dir/x.csv"), &["a"])
            .err()
            .unwrap();
        assert!(err.to_string().contains("/nonexistent-dir/x.csv"));
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn full_disk_is_an_error() {
        // /dev/full fails every write with ENOSPC: the header write must report it.
        if Path::new("/dev/full").exists() {
            assert!(CsvWriter::create(Path::new("/dev/full"), &["a"]).is_err());
        }
    }
}
