//! Checkpoints of a running test (SPEC §6): `checkpoint/state.bin` holds the
//! whole [`Triaxial`] (world, membrane, stage machine) and what the CLI's run
//! loop needs to continue (records, warnings, the byte length of
//! `timeseries.csv` at that moment), so that `triax resume` produces the same
//! results as an uninterrupted run.
//!
//! Format: the magic `TRIAXCK1`, a little-endian u64 payload length, the
//! payload (postcard, which round-trips every f64 exactly — JSON may not),
//! and a little-endian u64 FNV-1a hash of the payload. The payload's first
//! field is the layout version, read on its own before the rest, so that a
//! checkpoint of another layout (up to version 4 the payload was bincode 1)
//! is refused by its version, not by a decoding error. A file that does not
//! check out is refused, never half-read.
//!
//! Writing is atomic: the bytes go to `state.bin.tmp` in the same folder,
//! which is fsynced, renamed over `state.bin`, and the folder fsynced. A kill
//! (or a power cut) during the write leaves the previous checkpoint intact.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use triax_core::timers::StepTimers;
use triax_core::triaxial::{Record, Triaxial};

use crate::bulging::Bulging;
use crate::progress::{Eta, Reporter};
use crate::testhooks;

/// Folder of the checkpoint, in a test's output folder.
pub const DIR: &str = "checkpoint";
/// The checkpoint file.
pub const FILE: &str = "state.bin";
const TMP: &str = "state.bin.tmp";
const MAGIC: &[u8; 8] = b"TRIAXCK1";
/// Layout version of the payload (bump when [`Checkpoint`] changes); 6: the
/// world no longer carries per-particle lists of its slots (CSR); 7: a
/// grain or wall pair's history is its shear force alone (the last normal
/// is its slot's).
const VERSION: u32 = 7;

/// `serde(with)` adapter: a JSON value as its text (postcard cannot read a
/// self-describing `serde_json::Value` back).
pub mod json_text {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use serde_json::Value;

    /// Writes the value as compact JSON text.
    pub fn serialize<S: Serializer>(v: &Value, s: S) -> Result<S::Ok, S::Error> {
        serde_json::to_string(v)
            .map_err(serde::ser::Error::custom)?
            .serialize(s)
    }

    /// Reads the JSON text back.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Value, D::Error> {
        let text = String::deserialize(d)?;
        serde_json::from_str(&text).map_err(serde::de::Error::custom)
    }
}

/// State of one run kept by the CLI while the core advances (saved in
/// checkpoints, except the wall-clock parts).
#[derive(Serialize, Deserialize)]
pub(crate) struct RunState {
    pub(crate) records: Vec<Record>,
    pub(crate) consolidated: Option<Record>,
    /// The latest record.
    pub(crate) last: Option<Record>,
    pub(crate) warnings: Vec<String>,
    /// `specimen.json`'s content, for the summary.
    #[serde(with = "json_text")]
    pub(crate) specimen: Value,
    /// Wall time of earlier sessions of this test (resumed runs), s.
    pub(crate) wall_before_s: f64,
    /// Membrane profiles recorded at the snapshots (plots/bulging.*).
    #[serde(default)]
    pub(crate) bulging: Bulging,
    #[serde(skip, default = "Instant::now")]
    pub(crate) stage_wall: Instant,
    #[serde(skip, default = "Eta::new")]
    pub(crate) eta: Eta,
}

/// What a checkpoint holds (written from borrows, read back owned).
#[derive(Serialize)]
struct CheckpointRef<'a> {
    version: u32,
    config_toml: &'a str,
    csv_bytes: u64,
    timers: &'a StepTimers,
    run: &'a RunState,
    test: &'a Triaxial,
}

/// A checkpoint read back.
#[derive(Deserialize)]
pub struct Checkpoint {
    version: u32,
    /// The resolved configuration the test ran with (`config.toml`).
    pub config_toml: String,
    /// Length of `timeseries.csv` (bytes) when the checkpoint was written.
    pub csv_bytes: u64,
    /// Step timers (not part of the world's serialised state).
    pub timers: StepTimers,
    /// The run loop's state.
    pub run: RunState,
    /// The test.
    pub test: Triaxial,
}

/// 64-bit FNV-1a.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Encodes a checkpoint (header, payload, hash).
fn encode(config_toml: &str, csv_bytes: u64, run: &RunState, test: &Triaxial) -> Result<Vec<u8>> {
    let payload = postcard::to_stdvec(&CheckpointRef {
        version: VERSION,
        config_toml,
        csv_bytes,
        timers: &test.world.timers,
        run,
        test,
    })
    .context("cannot encode the checkpoint")?;
    let mut bytes = Vec::with_capacity(payload.len() + 24);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&payload);
    bytes.extend_from_slice(&fnv1a(&payload).to_le_bytes());
    Ok(bytes)
}

/// Decodes and checks a checkpoint file's bytes.
fn decode(bytes: &[u8], path: &Path) -> Result<Checkpoint> {
    let bad =
        |why: &str| anyhow::anyhow!("{}: not a valid triax checkpoint ({why})", path.display());
    if bytes.len() < 24 || &bytes[..8] != MAGIC {
        return Err(bad("no TRIAXCK1 header"));
    }
    let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    if bytes.len() != len + 24 {
        return Err(bad("truncated or padded"));
    }
    let payload = &bytes[16..16 + len];
    let hash = u64::from_le_bytes(bytes[16 + len..].try_into().expect("8 bytes"));
    if fnv1a(payload) != hash {
        return Err(bad("checksum mismatch: the file is corrupt"));
    }
    let (version, _) =
        postcard::take_from_bytes::<u32>(payload).map_err(|e| bad(&e.to_string()))?;
    if version != VERSION {
        return Err(bad(&format!(
            "layout version {version} where this triax writes {VERSION}"
        )));
    }
    let c: Checkpoint = postcard::from_bytes(payload).map_err(|e| bad(&e.to_string()))?;
    debug_assert_eq!(c.version, VERSION);
    Ok(c)
}

/// Reads `DIR/checkpoint/state.bin` of a test folder. The thread pool is
/// not part of it: call `test.world.set_threads(n)` after loading.
pub fn read(dir: &Path) -> Result<Checkpoint> {
    let path = dir.join(DIR).join(FILE);
    let bytes = fs::read(&path).with_context(|| {
        format!(
            "{}: no checkpoint to resume from (a test writes one as soon as its specimen exists)",
            path.display()
        )
    })?;
    let mut c = decode(&bytes, &path)?;
    c.test.world.timers = c.timers.clone();
    Ok(c)
}

/// Writes `bytes` to `path` atomically: temporary file in the same folder,
/// fsync, rename, fsync of the folder.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().expect("a file in a folder");
    let tmp = dir.join(TMP);
    let result = (|| -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        testhooks::sleep_in_checkpoint_write();
        fs::rename(&tmp, path)?;
        // The rename itself is durable only once the folder is synced.
        File::open(dir)?.sync_all()
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        anyhow::anyhow!("cannot write the checkpoint {}: {e}", path.display())
    })
}

/// Writes checkpoints of one test: at its start, at each stage end, every
/// `run.checkpoint_every_min` minutes of wall time, and on a stop signal.
pub struct Checkpointer {
    path: PathBuf,
    csv: PathBuf,
    config_toml: String,
    every: Option<Duration>,
    last: Instant,
    session: Instant,
}

impl Checkpointer {
    /// For the test in `out` whose `config.toml` holds `config_toml`, every
    /// `every_min` minutes (0: stage ends only); `session` is when this
    /// process started on the test (for the accumulated wall time).
    /// Creates `out/checkpoint/`.
    pub fn new(out: &Path, every_min: f64, config_toml: String, session: Instant) -> Result<Self> {
        let dir = out.join(DIR);
        fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Self {
            path: dir.join(FILE),
            csv: out.join("timeseries.csv"),
            config_toml,
            every: (every_min > 0.0).then(|| Duration::from_secs_f64(60.0 * every_min)),
            last: Instant::now(),
            session,
        })
    }

    /// Whether the periodic interval has passed since the last write.
    pub fn due(&self) -> bool {
        self.every.is_some_and(|d| self.last.elapsed() >= d)
    }

    /// Writes the checkpoint now. `timeseries.csv` must be synced first (its
    /// length is recorded, and a resume truncates it back to that).
    pub fn write(&mut self, t: &Triaxial, st: &mut RunState, rep: &mut Reporter) -> Result<()> {
        let csv_bytes = fs::metadata(&self.csv)
            .with_context(|| format!("cannot read {}", self.csv.display()))?
            .len();
        let started = Instant::now();
        // The saved wall time includes this session's so far.
        let before = st.wall_before_s;
        st.wall_before_s = before + self.session.elapsed().as_secs_f64();
        let bytes = encode(&self.config_toml, csv_bytes, st, t);
        st.wall_before_s = before;
        let bytes = bytes?;
        write_atomically(&self.path, &bytes)?;
        self.last = Instant::now();
        rep.detail(&format!(
            "checkpoint at step {} ({}, {:.1} MB, {:.2} s)",
            t.world.step,
            t.stage.name(),
            bytes.len() as f64 * 1e-6,
            started.elapsed().as_secs_f64()
        ))
    }
}

/// Removes a temporary file left by a write that was killed.
pub fn remove_stale_temporary(dir: &Path) {
    let _ = fs::remove_file(dir.join(DIR).join(TMP));
}

/// Checks that a file decodes.
#[cfg(test)]
fn check_bytes(bytes: &[u8], path: &Path) -> Result<()> {
    decode(bytes, path).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrupt_files_are_refused() {
        let p = Path::new("x/state.bin");
        assert!(check_bytes(b"", p).is_err());
        assert!(check_bytes(b"TRIAXCK1\x00\x00\x00\x00\x00\x00\x00\x00", p).is_err());
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&3u64.to_le_bytes());
        b.extend_from_slice(b"abc");
        b.extend_from_slice(&fnv1a(b"abd").to_le_bytes());
        let e = check_bytes(&b, p).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
    }

    #[test]
    fn json_text_round_trips() {
        #[derive(Serialize, Deserialize)]
        struct W(#[serde(with = "json_text")] serde_json::Value);
        let v = serde_json::json!({"a": [1.5, null, "x"], "b": {"c": 0.1}});
        let back: W = postcard::from_bytes(&postcard::to_stdvec(&W(v.clone())).unwrap()).unwrap();
        assert_eq!(back.0, v);
    }
}
