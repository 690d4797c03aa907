//! `triax resume DIR` (SPEC §6): continues a test stopped by a stop signal (SIGINT, SIGTERM, SIGHUP), a kill
//! or a power cut from its last checkpoint. `timeseries.csv` is cut back to
//! the rows it had at the checkpoint and the `.pvd` series to the snapshots
//! taken by then, so the rows and snapshots written after it are written
//! again, identically: the finished folder is the one an uninterrupted run
//! gives (SPEC "Determinism"), except for the wall-clock values
//! (`wall_time_s`, `step_timers` seconds in `summary.json`, and `log.txt`).

use std::fs::OpenOptions;
use std::path::Path;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};

use crate::check::{self, Prepared};
use crate::checkpoint::{self, Checkpointer};
use crate::outdir::{self, FolderKind};
use crate::progress::Reporter;
use crate::run;
use crate::snapshot::Snapshots;
use crate::summary::TestSummary;
use triax_post::csv::TimeseriesWriter;

/// `triax resume DIR [--threads N]`.
pub fn command(dir: &Path, threads: Option<usize>) -> Result<TestSummary> {
    crate::signals::install()?;
    resume_test(dir, threads, &mut run::NoObserver, true)
}

/// Continues the test in `dir` from its last checkpoint under `obs`, with
/// messages on the console when `progress` (the log gets them always).
pub fn resume_test(
    dir: &Path,
    threads: Option<usize>,
    obs: &mut dyn run::RunObserver,
    progress: bool,
) -> Result<TestSummary> {
    let Opened {
        cfg,
        res,
        mut rep,
        wall,
        started: (t, st, ts, snaps, ckpt),
        lock: _lock,
    } = open(dir, threads, progress)?;
    let result = run::continue_test(&cfg, &res, dir, &mut rep, wall, t, st, ts, snaps, ckpt, obs);
    run::end_of_session(dir, &mut rep, result)
}

/// A stopped test reopened at its last checkpoint, its folder locked.
pub(crate) struct Opened {
    pub cfg: crate::config::Config,
    pub res: crate::resolve::Resolved,
    pub rep: Reporter,
    pub wall: Instant,
    pub started: run::Started,
    pub lock: outdir::FolderLock,
}

/// Reopens the test in `dir` at its last checkpoint: checks the folder and
/// the configuration, locks the folder, cuts (or rebuilds) timeseries.csv
/// and the snapshot series back to the checkpoint, marks it running.
pub(crate) fn open(dir: &Path, threads: Option<usize>, progress: bool) -> Result<Opened> {
    let wall = Instant::now();
    let marker_path = dir.join(outdir::MARKER);
    let marker: serde_json::Value = std::fs::read_to_string(&marker_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            anyhow!(
                "{}: not a triax test folder (no readable {})",
                dir.display(),
                outdir::MARKER
            )
        })?;
    if marker["kind"] != "run" {
        bail!(
            "{}: a triax {} folder, not a test: nothing to resume",
            dir.display(),
            marker["kind"].as_str().unwrap_or("?")
        );
    }
    // Another process may be writing this test (a run, a resume): refuse
    // before reading anything it may be changing.
    let lock = outdir::lock(dir)?;
    let marker: serde_json::Value = std::fs::read_to_string(&marker_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(marker);
    if marker["status"] == "finished" {
        bail!("{}: the test is finished; nothing to resume", dir.display());
    }
    checkpoint::remove_stale_temporary(dir);
    let mut c = checkpoint::read(dir)?;
    let cfg_path = dir.join("config.toml");
    let text = std::fs::read_to_string(&cfg_path)
        .with_context(|| format!("cannot read {}", cfg_path.display()))?;
    if text != c.config_toml {
        bail!(
            "{} differs from the configuration the checkpoint was written with; \
             restore it, or start a new test with `triax run`",
            cfg_path.display()
        );
    }
    // The thread count the test ran with, unless told otherwise (the results
    // do not depend on it; `summary.json` records it).
    let threads = threads.or(Some(c.test.spec.threads));
    let Prepared { cfg, res, .. } = check::prepare_config(Some(&cfg_path), &[], threads)?;
    c.test.world.set_threads(res.triaxial.threads);

    // timeseries.csv back to the checkpoint: its kept part must be the rows
    // of the checkpoint's records, byte for byte; a file changed since
    // (edited, re-saved with other line endings, cut short) is set aside and
    // rebuilt from the records, never continued with a torn row.
    let csv = dir.join("timeseries.csv");
    let expected = run::timeseries_bytes(&c.run.records);
    let (kept_bytes, dropped, rebuilt) = keep_timeseries(&csv, &expected, c.csv_bytes)?;
    let ts = TimeseriesWriter::append(&csv, &run::EXTRA_COLUMNS)?;
    let snaps = if cfg.run.snapshots > 0 {
        Some(Snapshots::reopen(&dir.join("vtk"), c.test.world.time)?)
    } else {
        None
    };

    let mut rep = Reporter::append(&dir.join("log.txt"))?;
    rep.set_console(progress);
    outdir::write_marker(dir, FolderKind::Run, "running")?;
    rep.info(&format!(
        "triax {} resume `{}` in {}: checkpoint at step {} (stage {}), {} records kept, {} bytes of timeseries.csv ({} dropped)",
        env!("CARGO_PKG_VERSION"),
        cfg.run.name,
        dir.display(),
        c.test.world.step,
        c.test.stage.name(),
        c.run.records.len(),
        kept_bytes,
        dropped
    ))?;
    if let Some(note) = rebuilt {
        rep.warn(&note)?;
    }
    let ckpt = Checkpointer::new(dir, cfg.run.checkpoint_every_min, text, wall)?;
    Ok(Opened {
        cfg,
        res,
        rep,
        wall,
        started: (c.test, c.run, ts, snaps, ckpt),
        lock,
    })
}

/// Makes `csv` hold exactly `expected` (the rows of the checkpoint's
/// records). Returns the bytes kept, the bytes dropped after them, and a
/// warning when the file did not start with `expected` and was rebuilt
/// (the changed file is kept beside it).
fn keep_timeseries(
    csv: &Path,
    expected: &[u8],
    checkpoint_bytes: u64,
) -> Result<(u64, u64, Option<String>)> {
    let existing = match std::fs::read(csv) {
        Ok(b) => Some(b),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", csv.display())),
    };
    let kept = expected.len() as u64;
    if let Some(bytes) = existing.as_deref().filter(|b| b.starts_with(expected)) {
        let f = OpenOptions::new()
            .write(true)
            .open(csv)
            .with_context(|| format!("cannot open {}", csv.display()))?;
        f.set_len(kept)
            .and_then(|()| f.sync_all())
            .with_context(|| format!("cannot truncate {}", csv.display()))?;
        // The length the checkpoint saw agrees with its records unless the
        // file was written by something else in between.
        let note = (kept != checkpoint_bytes).then(|| {
            format!(
                "{}: the checkpoint saw {checkpoint_bytes} bytes where its records make {kept}; \
                 kept the {kept} bytes of its records",
                csv.display()
            )
        });
        return Ok((kept, bytes.len() as u64 - kept, note));
    }
    let why = match existing.as_deref() {
        None => "it is missing".to_string(),
        Some(bytes) => {
            let line = bytes
                .iter()
                .zip(expected)
                .take_while(|(a, b)| a == b)
                .filter(|(a, _)| **a == b'\n')
                .count()
                + 1;
            let crlf = if bytes.windows(2).any(|w| w == b"\r\n") {
                " (it has CRLF line endings: re-saved by an editor?)"
            } else {
                ""
            };
            format!("it differs from the checkpoint's records from line {line} on{crlf}")
        }
    };
    let mut note = format!(
        "{} was changed after the checkpoint: {why}; rebuilt from the checkpoint's records",
        csv.display()
    );
    if existing.is_some() {
        let aside = csv.with_file_name(format!(
            "timeseries.changed-{}.csv",
            outdir::timestamp_compact()
        ));
        std::fs::rename(csv, &aside)
            .with_context(|| format!("cannot move {} to {}", csv.display(), aside.display()))?;
        note.push_str(&format!(" (the changed file is {})", aside.display()));
    }
    let tmp = csv.with_extension("csv.tmp");
    std::fs::write(&tmp, expected)
        .and_then(|()| std::fs::File::open(&tmp)?.sync_all())
        .and_then(|()| std::fs::rename(&tmp, csv))
        .with_context(|| format!("cannot rebuild {}", csv.display()))?;
    Ok((kept, 0, Some(note)))
}
