//! A test run driven from another program (the Python package
//! `crates/triax-py`): the configuration from a file, a TOML text or the
//! built-in default, with `--set` overrides; the run into its output folder
//! exactly as `triax run` writes it (same files, same bytes); each record
//! handed to an observer, which may also stop the run (a checkpoint, the
//! folder marked "interrupted", `resume` continues it). No signal handler
//! is installed: the calling program keeps its own.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};

pub use crate::run::{columns, RunObserver};
use crate::{config, outdir, resume, run, signals};

/// Where a test's configuration comes from.
#[derive(Debug, Clone)]
pub enum Source {
    /// The built-in default test.
    Default,
    /// A TOML file.
    File(PathBuf),
    /// A TOML text (`origin` names it in messages).
    Text {
        /// The TOML text.
        text: String,
        /// What to call it in messages.
        origin: String,
    },
}

/// How to run a test.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// `--set key=value` overrides, applied after the source.
    pub sets: Vec<String>,
    /// Output folder (default `runs/<name>-<time>`).
    pub out: Option<PathBuf>,
    /// Worker threads (default `run.threads`; 0 = all cores).
    pub threads: Option<usize>,
    /// Overwrite a non-empty output folder.
    pub force: bool,
    /// Progress and messages on stderr too (the log gets them always).
    pub progress: bool,
}

/// Checks a configuration as `triax check` does, before any work: every
/// error at once (key, value, what is allowed).
pub fn check(source: &Source, opts: &Options) -> Result<()> {
    prepare(source, opts).map(|_| ())
}

fn prepare(source: &Source, opts: &Options) -> Result<run::Prepared> {
    match source {
        Source::Default => run::prepare_config(None, &opts.sets, opts.threads),
        Source::File(p) => run::prepare_config(Some(p), &opts.sets, opts.threads),
        Source::Text { text, origin } => {
            let cfg = config::from_toml_str(text, origin, None, &opts.sets)
                .map_err(|e| anyhow!("invalid configuration {origin}:\n{e}"))?;
            run::prepare_loaded(cfg, origin, opts.threads)
        }
    }
}

/// Runs one test to its end; returns its output folder. Bad input is
/// refused before anything is written. A run stopped by the observer
/// returns an error for which [`is_interruption`] is true.
pub fn run(source: &Source, opts: &Options, obs: &mut dyn RunObserver) -> Result<PathBuf> {
    let prepared = prepare(source, opts)?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| outdir::default_folder(&prepared.cfg.run.name));
    run::run_prepared(prepared, &out, opts.force, opts.progress, obs)?;
    Ok(out)
}

/// Continues a stopped test from its last checkpoint, as `triax resume`
/// does (its output byte-identical to an uninterrupted run's), under `obs`.
pub fn resume(
    dir: &Path,
    threads: Option<usize>,
    progress: bool,
    obs: &mut dyn RunObserver,
) -> Result<PathBuf> {
    resume::resume_test(dir, threads, obs, progress)?;
    Ok(dir.to_path_buf())
}

/// Whether `e` is a run stopped by a stop signal or by its observer (its
/// folder resumable), rather than a failure.
pub fn is_interruption(e: &anyhow::Error) -> bool {
    signals::is_interruption(e)
}
