//! A study on a cluster: `triax study … --emit slurm` writes a Slurm job
//! array (one task per test), the report job that collects the results
//! after it, and the script that submits both; `triax study DIR --task K`
//! is what one task runs; `triax study DIR --status` says where the study
//! stands (docs/cluster.md).
//!
//! Each task runs one test in its own folder, which its run locks: two
//! tasks never write one test, and the study folder itself is written only
//! by the report job. A task stopped by SIGTERM (Slurm sends it before the
//! time limit, `--signal=B:TERM@120`, and on a preemption) leaves a
//! checkpoint; the same task run again (requeued, or the array submitted
//! again) resumes it, and a finished test is skipped.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::definition::{StudyDef, TestDef};
use crate::outdir;

/// What `--emit slurm` is given.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// `#SBATCH --partition`.
    pub partition: Option<String>,
    /// `#SBATCH --time` of each task (HH:MM:SS or D-HH:MM:SS).
    pub time: String,
    /// `#SBATCH --cpus-per-task`, also the test's thread count.
    pub cpus_per_task: usize,
    /// At most this many tasks at once (`--array=…%M`).
    pub max_running: Option<usize>,
    /// `#SBATCH --account`.
    pub account: Option<String>,
}

/// Checks a Slurm time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`,
/// `D-HH:MM` or `D-HH:MM:SS` (sbatch's forms).
pub fn check_time(t: &str) -> Result<()> {
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let numeric = |s: &str| !s.is_empty() && s.len() <= 3 && s.chars().all(|c| c.is_ascii_digit());
    let parts: Vec<&str> = rest.split(':').collect();
    let ok = days.is_none_or(numeric)
        && parts.iter().all(|p| numeric(p))
        && (1..=3).contains(&parts.len());
    if !ok {
        bail!(
            "--time = {t:?}: allowed a Slurm time limit, HH:MM:SS (e.g. 02:00:00) or \
             D-HH:MM:SS (e.g. 1-12:00:00)"
        );
    }
    Ok(())
}

/// A value put into a script: letters, digits and `._-,:/=+@%` only (a
/// partition or account name, a path), so that no quoting is needed.
fn check_word(flag: &str, v: &str) -> Result<()> {
    if v.is_empty()
        || !v
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "._-,:/=+@%".contains(c))
    {
        bail!("{flag} = {v:?}: allowed a name of letters, digits and ._-,:/=+@%");
    }
    Ok(())
}

/// The folder of the scripts, in the study folder.
pub const SLURM_DIR: &str = "slurm";

/// Writes `DIR/slurm/array.sbatch`, `report.sbatch`, `submit.sh` (and
/// `logs/`) for the study in `out`; returns the folder.
pub fn emit_slurm(
    out: &Path,
    def: &StudyDef,
    tests: &[TestDef],
    o: &SlurmOptions,
) -> Result<PathBuf> {
    check_time(&o.time)?;
    if let Some(p) = &o.partition {
        check_word("--partition", p)?;
    }
    if let Some(a) = &o.account {
        check_word("--account", a)?;
    }
    if o.cpus_per_task == 0 {
        bail!("--cpus-per-task = 0: allowed 1 or more");
    }
    if o.max_running == Some(0) {
        bail!("--max-running = 0: allowed 1 or more tasks at once");
    }
    let study = std::path::absolute(out)
        .with_context(|| format!("cannot make {} absolute", out.display()))?;
    let triax = std::env::current_exe().context("cannot find the triax binary's path")?;
    for (what, p) in [("study folder", &study), ("triax binary", &triax)] {
        let s = p.display().to_string();
        if s.contains(['"', '$', '`', '\\', '\n']) {
            bail!("the {what}'s path {s:?} holds a character a shell script cannot quote simply");
        }
    }
    let dir = study.join(SLURM_DIR);
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("cannot create {}", dir.join("logs").display()))?;
    let n = tests.len();
    let name = &def.name;
    let version = env!("CARGO_PKG_VERSION");
    let throttle = o.max_running.map_or(String::new(), |m| format!("%{m}"));
    let mut common = String::new();
    if let Some(p) = &o.partition {
        writeln!(common, "#SBATCH --partition={p}")?;
    }
    if let Some(a) = &o.account {
        writeln!(common, "#SBATCH --account={a}")?;
    }
    let names: String = tests
        .iter()
        .enumerate()
        .map(|(k, t)| format!("#   {k:>3}  {}\n", t.name))
        .collect();
    let array = format!(
        r#"#!/bin/bash
# Study `{name}`: one task of this Slurm job array per test ({n} tests),
# written by triax {version}. Submit it with submit.sh (which also chains
# the report job after it); adapt the #SBATCH lines to your cluster.
#
# Task K runs the K-th test (`triax study DIR --task K`): it resumes the
# test from its checkpoint when one exists and skips it when it is
# finished, so a requeued task, or this array submitted again, continues
# where it stopped. Before the time limit (and on a preemption) Slurm sends
# SIGTERM to the task (--signal=B:TERM@120: 120 s before, to the batch
# shell, which `exec` makes triax itself): the test writes a checkpoint and
# the task ends with exit code 143; submit the array again (or
# `scontrol requeue JOBID_K`) to continue it. A longer --time per task
# means fewer stops.
#
# The tasks:
{names}#
# TRIAX (environment) overrides the binary below, e.g. after a rebuild.
#SBATCH --job-name=triax-{name}
#SBATCH --array=0-{last}{throttle}
#SBATCH --cpus-per-task={cpus}
#SBATCH --ntasks=1
#SBATCH --time={time}
#SBATCH --requeue
#SBATCH --signal=B:TERM@120
#SBATCH --open-mode=append
#SBATCH --output={study}/slurm/logs/task-%a.out
{common}
TRIAX="${{TRIAX:-{triax}}}"
exec "$TRIAX" study "{study}" --task "$SLURM_ARRAY_TASK_ID" --threads "${{SLURM_CPUS_PER_TASK:-1}}"
"#,
        last = n - 1,
        cpus = o.cpus_per_task,
        time = o.time,
        study = study.display(),
        triax = triax.display(),
    );
    let report = format!(
        r#"#!/bin/bash
# Study `{name}`: the collection — results.csv, results_by_configuration.csv,
# summary.md, plots/ and report.html — from the tests' folders, written by
# triax {version}. submit.sh runs it after the array whatever the tasks'
# outcomes (--dependency=afterany); its log names the tests that failed or
# are missing. Run it again any time: `triax report DIR` does the same.
#SBATCH --job-name=triax-{name}-report
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
#SBATCH --time=01:00:00
#SBATCH --output={study}/slurm/logs/report.out
{common}
TRIAX="${{TRIAX:-{triax}}}"
exec "$TRIAX" report "{study}"
"#,
        study = study.display(),
        triax = triax.display(),
    );
    let submit = format!(
        r#"#!/bin/bash
# Study `{name}`: submits the job array (one task per test) and the report
# job after it; prints both job ids. Written by triax {version}. Run it from
# anywhere; run it again to continue a study that stopped (finished tests
# are skipped, stopped ones resume from their checkpoints).
set -euo pipefail
here="{study}/slurm"
array=$(sbatch --parsable "$here/array.sbatch")
array=${{array%%;*}}
report=$(sbatch --parsable --dependency=afterany:"$array" "$here/report.sbatch")
report=${{report%%;*}}
echo "submitted: array job $array ({n} tests), report job $report (after the array)"
echo "watch: squeue -j $array,$report   or   {triax} study {study} --status"
echo "logs:  $here/logs/"
"#,
        study = study.display(),
        triax = triax.display(),
    );
    for (file, text) in [
        ("array.sbatch", array),
        ("report.sbatch", report),
        ("submit.sh", submit),
    ] {
        let p = dir.join(file);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
                .with_context(|| format!("cannot make {} executable", p.display()))?;
        }
    }
    Ok(dir)
}

/// Where one test of a study stands.
pub fn test_status(out: &Path, t: &TestDef) -> (String, Option<String>) {
    let dir = out.join(&t.name);
    if !dir.is_dir() {
        return ("pending".into(), None);
    }
    if let Some(holder) = outdir::holder(&dir) {
        return ("running".into(), Some(holder));
    }
    let marker = std::fs::read_to_string(dir.join(outdir::MARKER))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|m| m["status"].as_str().map(str::to_string));
    match marker.as_deref() {
        Some("finished") => ("finished".into(), None),
        Some("failed") => {
            let error = std::fs::read_to_string(dir.join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .and_then(|s| s["error"].as_str().map(str::to_string));
            ("failed".into(), error)
        }
        Some("interrupted") => ("interrupted".into(), Some("resumable".into())),
        // Marked running, but no process holds it: killed (SIGKILL, a node
        // failure); its last checkpoint resumes it.
        Some("running") => ("stopped".into(), Some("killed; resumable".into())),
        _ => ("pending".into(), None),
    }
}

/// `triax study DIR --status`.
pub fn print_status(out: &Path, def: &StudyDef, tests: &[TestDef]) {
    let mut counts: Vec<(String, usize)> = Vec::new();
    for (k, t) in tests.iter().enumerate() {
        let (status, note) = test_status(out, t);
        println!(
            "{k:>4}  {:<12} {}{}",
            status,
            t.name,
            note.map_or(String::new(), |n| format!("  ({n})"))
        );
        match counts.iter_mut().find(|(s, _)| *s == status) {
            Some((_, c)) => *c += 1,
            None => counts.push((status, 1)),
        }
    }
    let summary: Vec<String> = counts.iter().map(|(s, c)| format!("{c} {s}")).collect();
    println!(
        "study `{}` in {}: {} tests: {}",
        def.name,
        out.display(),
        tests.len(),
        summary.join(", ")
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_time_limits() {
        for ok in ["30", "30:00", "02:00:00", "1-12", "1-12:00", "1-12:00:00"] {
            assert!(check_time(ok).is_ok(), "{ok}");
        }
        for bad in ["", "2h", "1:2:3:4", "-1", "a-02:00", "02:00:00\n"] {
            assert!(check_time(bad).is_err(), "{bad:?}");
        }
    }
}
