//! `triax report TESTDIR`: a finished test's results written again from its
//! files — `summary.json`, the plots (the grading's from `packing.csv`), the bulging profile and the pictures
//! — by the same code as at the end of the run, on the state of its last
//! checkpoint (written when the shear ended, so it holds the final state
//! and every record). The results are the run's own, byte for byte, except
//! the wall-clock values; `log.txt` is left as the run wrote it.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use triax_core::triaxial::Stage;

use crate::check::{self, Prepared};
use crate::checkpoint;
use crate::outdir;
use crate::progress::Reporter;
use crate::run;

/// `triax report TESTDIR`.
pub fn command(dir: &Path) -> Result<()> {
    let marker: serde_json::Value = std::fs::read_to_string(dir.join(outdir::MARKER))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            anyhow!(
                "{}: neither a test folder (no readable {}) nor a study folder (no study.toml)",
                dir.display(),
                outdir::MARKER
            )
        })?;
    if marker["kind"] != "run" {
        bail!(
            "{}: a triax {} folder; `triax report` rebuilds the outputs of a test or a study",
            dir.display(),
            marker["kind"].as_str().unwrap_or("?")
        );
    }
    let _lock = outdir::lock(dir)?;
    let status = std::fs::read_to_string(dir.join(outdir::MARKER))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|m| m["status"].as_str().map(str::to_string))
        .unwrap_or_default();
    if status != "finished" {
        bail!(
            "{}: the test is {status}, not finished: `triax resume {}` continues it; \
             `triax report` rebuilds the outputs of a finished test",
            dir.display(),
            dir.display()
        );
    }
    let mut c = checkpoint::read(dir).map_err(|e| {
        anyhow!(
            "{e:#}; without its final checkpoint a test's outputs cannot be rebuilt \
             (a study's copy of a test of the same configuration has none: report its original)"
        )
    })?;
    if c.test.stage != Stage::Done {
        bail!(
            "{}: its last checkpoint is at step {} (stage {}), not at the end of the test; \
             its outputs cannot be rebuilt from it",
            dir.display(),
            c.test.world.step,
            c.test.stage.name()
        );
    }
    let cfg_path = dir.join("config.toml");
    let text = std::fs::read_to_string(&cfg_path)
        .with_context(|| format!("cannot read {}", cfg_path.display()))?;
    if text != c.config_toml {
        bail!(
            "{} differs from the configuration the test ran with (its checkpoint's); restore it",
            cfg_path.display()
        );
    }
    let Prepared { cfg, res, .. } =
        check::prepare_config(Some(&cfg_path), &[], Some(c.test.spec.threads))?;
    c.test.world.set_threads(res.triaxial.threads);
    // The run's own wall time, when its summary still says it.
    let wall_time_s = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|s| s["wall_time_s"].as_f64())
        .unwrap_or(c.run.wall_before_s);
    let packing_path = dir.join("packing.csv");
    let packing = crate::resolve::read_packing(&packing_path)
        .map_err(|e| anyhow!("{}: {e}", packing_path.display()))?;
    crate::generate_cmd::write_grading(dir, &packing, Some(&res.gradation))?;
    let mut rep = Reporter::new(None)?;
    run::write_results(
        &cfg,
        &res,
        dir,
        &mut rep,
        &c.test,
        &mut c.run,
        None,
        wall_time_s,
    )?;
    rep.finish();
    eprintln!(
        "report of test `{}`: summary.json, plots/ and the pictures written again from its final \
         checkpoint in {}",
        cfg.run.name,
        dir.display()
    );
    Ok(())
}
