//! The output folder of a test or a specimen: choosing it, refusing to write
//! into a folder that holds something else, and the marker file that says
//! "triax wrote this" (`triax-run.json`), and the lock that keeps a second
//! process out of a folder while one writes it (`.triax.lock`).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};

/// Marker file of a folder written by triax.
pub const MARKER: &str = "triax-run.json";

/// Lock file of a folder being written by a triax process. It stays in the
/// folder (deleting a lock file races with a process about to take it); the
/// lock is the operating system's advisory lock on it, released when the
/// process ends in any way, a crash or a SIGKILL included.
pub const LOCK: &str = ".triax.lock";

/// An exclusive lock on a test, specimen or study folder, held until dropped.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
}

/// Takes the lock of `dir` (an existing folder) for this process, or refuses
/// with the PID and command of the process that holds it.
pub fn lock(dir: &Path) -> Result<FolderLock> {
    let path = dir.join(LOCK);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .with_context(|| format!("cannot open the lock file {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = holder.trim();
            bail!(
                "{} is in use by another triax process ({}); two processes never write one \
                 folder: wait for it to end, or stop it (`kill -INT <PID>` checkpoints a test, \
                 `triax resume` continues it)",
                dir.display(),
                if holder.is_empty() {
                    "it has not written its PID yet".to_string()
                } else {
                    holder.replace('\n', ", ")
                }
            );
        }
        Err(TryLockError::Error(e)) => {
            return Err(e).with_context(|| format!("cannot lock {}", path.display()));
        }
    }
    let args: Vec<String> = std::env::args().collect();
    let who = format!(
        "PID {}\n`{}`\nsince {}\n",
        std::process::id(),
        args.join(" "),
        timestamp_iso()
    );
    file.set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| file.write_all(who.as_bytes()))
        .and_then(|()| file.sync_data())
        .with_context(|| format!("cannot write the lock file {}", path.display()))?;
    Ok(FolderLock { _file: file })
}

/// The process holding `dir`'s lock (its PID, command and start, one per
/// line), if one does; `None` when the folder is free or has no lock file.
pub fn holder(dir: &Path) -> Option<String> {
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .open(dir.join(LOCK))
        .ok()?;
    match file.try_lock() {
        Ok(()) => None,
        Err(TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = file.read_to_string(&mut text);
            Some(text.trim().replace('\n', ", "))
        }
        Err(TryLockError::Error(_)) => None,
    }
}

/// What a triax output folder holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FolderKind {
    /// One triaxial test (`triax run`).
    Run,
    /// A specimen alone (`triax generate`).
    Specimen,
}

impl FolderKind {
    fn name(self) -> &'static str {
        match self {
            FolderKind::Run => "run",
            FolderKind::Specimen => "specimen",
        }
    }
}

/// The files and folders a previous triax output may have left, removed by `--force`.
const OUTPUTS: &[&str] = &[
    "config.toml",
    "log.txt",
    "timeseries.csv",
    "summary.json",
    "packing.csv",
    "specimen.json",
    "grading.csv",
    "plots",
    "vtk",
    "checkpoint",
    MARKER,
];

/// The default folder `runs/<name>-<YYYYmmdd-HHMMSS>` (UTC).
pub fn default_folder(name: &str) -> PathBuf {
    PathBuf::from("runs").join(format!("{name}-{}", timestamp_compact()))
}

/// Makes `dir` ready to receive outputs: created if absent; an existing
/// non-empty folder is refused unless `force` (then a previous triax output
/// is cleared, and a foreign folder is written into without deleting
/// anything of its own). Checks that the folder is writable by writing the
/// marker file. The folder is locked for this process until the returned
/// lock is dropped (a folder in use by another process is refused).
pub fn prepare(dir: &Path, kind: FolderKind, force: bool) -> Result<FolderLock> {
    if !dir.exists() {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("output folder {}: cannot be created", dir.display()))?;
        let lock = lock(dir)?;
        write_marker(dir, kind, "running")
            .with_context(|| format!("output folder {}: not writable", dir.display()))?;
        return Ok(lock);
    }
    if !dir.is_dir() {
        bail!(
            "output folder {}: exists and is not a folder",
            dir.display()
        );
    }
    let non_empty = std::fs::read_dir(dir)
        .with_context(|| format!("output folder {}: cannot be read", dir.display()))?
        .filter_map(|e| e.ok())
        .any(|e| e.file_name() != LOCK);
    let ours = dir.join(MARKER).is_file();
    if non_empty && !ours && !force {
        bail!(
            "output folder {} exists, is not empty and is not a triax output folder (no {MARKER}); \
             refusing to write into it: choose another folder with --out, or pass --force",
            dir.display()
        );
    }
    // A triax folder may be in use by another process: refuse that before
    // anything else, --force or not.
    let lock = lock(dir)?;
    if non_empty && !force {
        bail!(
            "output folder {} already holds a triax output; pass --force to overwrite it, \
             or choose another folder with --out",
            dir.display()
        );
    }
    if ours {
        for name in OUTPUTS {
            let p = dir.join(name);
            if p.is_dir() {
                std::fs::remove_dir_all(&p)
                    .with_context(|| format!("cannot remove {}", p.display()))?;
            } else if p.exists() {
                std::fs::remove_file(&p)
                    .with_context(|| format!("cannot remove {}", p.display()))?;
            }
        }
    }
    write_marker(dir, kind, "running")
        .with_context(|| format!("output folder {}: not writable", dir.display()))?;
    Ok(lock)
}

/// Writes (or rewrites) the marker with the folder's status.
pub fn write_marker(dir: &Path, kind: FolderKind, status: &str) -> Result<()> {
    let marker = serde_json::json!({
        "program": "triax",
        "version": env!("CARGO_PKG_VERSION"),
        "kind": kind.name(),
        "status": status,
        "updated_utc": timestamp_iso(),
    });
    let path = dir.join(MARKER);
    std::fs::write(&path, serde_json::to_string_pretty(&marker)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

/// UTC civil date and time from the system clock.
fn utc_now() -> (i64, u32, u32, u32, u32, u32) {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (
        y,
        m,
        d,
        (rem / 3600) as u32,
        (rem % 3600 / 60) as u32,
        (rem % 60) as u32,
    )
}

/// `YYYYmmdd-HHMMSS`, UTC.
pub fn timestamp_compact() -> String {
    let (y, mo, d, h, mi, s) = utc_now();
    format!("{y:04}{mo:02}{d:02}-{h:02}{mi:02}{s:02}")
}

/// `YYYY-mm-ddTHH:MM:SSZ`.
pub fn timestamp_iso() -> String {
    let (y, mo, d, h, mi, s) = utc_now();
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}Z")
}
