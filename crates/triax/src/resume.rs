//! `triax resume DIR` (SPEC §6): continues a test stopped by SIGINT, a kill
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

use crate::checkpoint::{self, Checkpointer};
use crate::outdir::{self, FolderKind};
use crate::output::csv::TimeseriesWriter;
use crate::progress::Reporter;
use crate::run::{self, Prepared};
use crate::snapshot::Snapshots;

/// `triax resume DIR [--threads N]`.
pub fn command(dir: &Path, threads: Option<usize>) -> Result<()> {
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
    let Prepared { cfg, res, .. } = run::prepare_config(Some(&cfg_path), &[], threads)?;
    c.test.world.set_threads(res.triaxial.threads);

    // Cut timeseries.csv back to the checkpoint.
    let csv = dir.join("timeseries.csv");
    let f = OpenOptions::new()
        .write(true)
        .open(&csv)
        .with_context(|| format!("cannot open {}", csv.display()))?;
    let len = f.metadata()?.len();
    if len < c.csv_bytes {
        bail!(
            "{} has {len} bytes, fewer than the {} it had at the checkpoint: it was changed; \
             cannot resume",
            csv.display(),
            c.csv_bytes
        );
    }
    f.set_len(c.csv_bytes)
        .and_then(|()| f.sync_all())
        .with_context(|| format!("cannot truncate {}", csv.display()))?;
    drop(f);
    let ts = TimeseriesWriter::append(&csv, &run::EXTRA_COLUMNS)?;
    let snaps = if cfg.run.snapshots > 0 {
        Some(Snapshots::reopen(&dir.join("vtk"), c.test.world.time)?)
    } else {
        None
    };

    let mut rep = Reporter::append(&dir.join("log.txt"))?;
    outdir::write_marker(dir, FolderKind::Run, "running")?;
    rep.info(&format!(
        "triax {} resume `{}` in {}: checkpoint at step {} (stage {}), {} records kept, {} bytes of timeseries.csv ({} dropped)",
        env!("CARGO_PKG_VERSION"),
        cfg.run.name,
        dir.display(),
        c.test.world.step,
        c.test.stage.name(),
        c.run.records.len(),
        c.csv_bytes,
        len - c.csv_bytes
    ))?;
    let ckpt = Checkpointer::new(dir, cfg.run.checkpoint_every_min, text, wall)?;
    let result = run::continue_test(
        &cfg, &res, dir, &mut rep, wall, c.test, c.run, ts, snaps, ckpt,
    );
    run::end_of_session(dir, &mut rep, result)
}
