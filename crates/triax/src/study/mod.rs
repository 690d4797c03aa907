//! `triax study`, `triax report` and `triax calibrate` (SPEC §7): sets of
//! tests that differ in a few parameters, run as a batch and collected.
//!
//! - [`definition`]: the study file format and its expansion into tests;
//! - [`presets`]: the built-in studies of the reference paper;
//! - [`collect`]: `results.csv`, `summary.md`, `plots/` from the test folders;
//! - [`report_html`]: the self-contained `report.html`;
//! - [`calibrate`]: kn = ks from a target modulus, then μ from the peak.
//!
//! Each test is a `triax run` into its own subfolder of the study folder,
//! called in-process; with several jobs each test runs on one thread (results
//! do not depend on the thread count). A test folder whose run finished is
//! not run again, so an interrupted study continues where it stopped.

mod board;
pub mod calibrate;
pub mod cluster;
mod collect;
pub mod definition;
pub mod presets;
pub mod report_html;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use serde_json::{json, Value};

use crate::outdir;
use crate::progress::format_duration;
use crate::run;
use definition::{StudyDef, TestDef};

/// The study definition written into the study folder.
pub const STUDY_FILE: &str = "study.toml";
/// Per-test status of the last `triax study` (status, error, wall time).
pub const STATUS_FILE: &str = "status.json";
/// Folder of the resolved per-test configurations.
const CONFIGS: &str = "configs";

/// Arguments of `triax study`.
pub struct StudyArgs {
    /// A preset name or a study file.
    pub what: String,
    /// Study folder (default `studies/<name>`).
    pub out: Option<PathBuf>,
    /// Tests run at once (default: the number of cores).
    pub jobs: Option<usize>,
    /// `--set` overrides of the base.
    pub sets: Vec<String>,
    /// A measured (ε1, q) curve to overlay.
    pub measured: Option<PathBuf>,
    /// Write the scripts of a cluster's scheduler instead of running.
    pub emit_slurm: Option<cluster::SlurmOptions>,
    /// Run only this test (0-based) of the study in its folder.
    pub task: Option<usize>,
    /// Print where each test of the study stands, and stop.
    pub status: bool,
    /// Threads of each test (default: 1 with several jobs, else all cores).
    pub threads: Option<usize>,
}

/// How one test of the study ended.
#[derive(Debug, Clone, PartialEq)]
pub struct TestOutcome {
    /// `finished`, `failed`, or `skipped` (finished by an earlier call).
    pub status: String,
    /// The error of a failed test.
    pub error: Option<String>,
    /// Wall time of this call's run (0 when skipped).
    pub wall_s: f64,
}

impl TestOutcome {
    /// A test finished by an earlier call, kept.
    fn skipped() -> Self {
        TestOutcome {
            status: SKIPPED.into(),
            error: None,
            wall_s: 0.0,
        }
    }

    /// True when this call did not run the test: kept from an earlier call
    /// or copied from a test of the same configuration.
    fn not_run_now(&self) -> bool {
        self.status == SKIPPED || self.status == COPIED
    }
}

/// Status of a test finished by an earlier call and kept.
const SKIPPED: &str = "skipped";

/// Whether a test folder holds a finished run: its marker says so and its
/// summary exists.
pub fn is_finished(dir: &Path) -> bool {
    let marker = std::fs::read_to_string(dir.join(outdir::MARKER))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok());
    matches!(marker, Some(m) if m["status"] == "finished") && dir.join("summary.json").is_file()
}

/// Loads a study: a file when `what` is one, else a preset.
pub fn load_study(what: &str) -> Result<StudyDef> {
    let path = Path::new(what);
    if path.is_file() {
        StudyDef::load(path)
    } else if path.is_dir() && path.join(STUDY_FILE).is_file() {
        StudyDef::load(&path.join(STUDY_FILE))
    } else {
        presets::preset(what)
    }
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |c| c.get())
}

/// Where a study comes from.
#[derive(Debug, Clone)]
pub enum StudySource {
    /// A preset's name, a study file, or a study folder (continued there).
    Named(String),
    /// A study file's text (`origin` names it in messages; its
    /// `measured_curve` and `packing_file` paths are taken from the
    /// working directory).
    Text {
        /// The TOML text.
        text: String,
        /// What to call it in messages.
        origin: String,
    },
}

/// How to run a study from another program ([`run_study`]).
#[derive(Debug, Clone, Default)]
pub struct StudyOptions {
    /// Study folder (default `studies/<name>`, or the folder named as the
    /// study).
    pub out: Option<PathBuf>,
    /// Tests run at once (default: the number of cores).
    pub jobs: Option<usize>,
    /// `--set` overrides of the base.
    pub sets: Vec<String>,
    /// A measured (ε1, q) curve to overlay.
    pub measured: Option<PathBuf>,
    /// Threads of each test (default: 1 with several jobs, else all cores).
    pub threads: Option<usize>,
}

/// A study that ran to its end: its folder and how each test ended.
#[derive(Debug, Clone)]
pub struct StudyRun {
    /// The study folder.
    pub out: PathBuf,
    /// Each test's name and outcome, in study order.
    pub tests: Vec<(String, TestOutcome)>,
}

impl StudyRun {
    /// How many tests ended with `status`.
    fn count(&self, status: &str) -> usize {
        self.tests
            .iter()
            .filter(|(_, o)| o.status == status)
            .count()
    }

    /// The tests that failed.
    pub fn failed(&self) -> usize {
        self.count("failed")
    }

    /// The error of a study some of whose tests failed, as `triax study`
    /// reports it.
    pub fn failure(&self) -> Option<anyhow::Error> {
        match self.failed() {
            0 => None,
            n => Some(anyhow!(
                "{n} of {} tests failed (see {})",
                self.tests.len(),
                self.out.join(STATUS_FILE).display()
            )),
        }
    }
}

/// The tests of a study and their configurations, every one checked.
struct Checked {
    def: StudyDef,
    tests: Vec<TestDef>,
    configs: Vec<crate::config::Config>,
}

/// Loads a study, adds the overrides and the measured curve, and checks
/// every test's configuration and the study's own inputs, before any work:
/// all the errors at once.
fn checked_study(
    source: &StudySource,
    sets: &[String],
    measured: Option<&Path>,
) -> Result<Checked> {
    let mut def = match source {
        StudySource::Named(what) => load_study(what)?,
        StudySource::Text { text, origin } => StudyDef::from_toml_str(text, origin, None)?,
    };
    def.sets.extend(sets.iter().cloned());
    if let Some(m) = measured {
        def.measured_curve = Some(
            std::path::absolute(m)
                .unwrap_or_else(|_| m.to_path_buf())
                .display()
                .to_string(),
        );
    }
    let tests = def.tests()?;
    let mut errors = Vec::new();
    let mut configs = Vec::new();
    for t in &tests {
        match def.test_config(t) {
            Ok(c) => configs.push(c),
            Err(e) => errors.push(format!("{e:#}")),
        }
    }
    // The study's own inputs too: a mistake there would otherwise surface
    // only once every test has run.
    errors.extend(study_input_errors(&def, &tests, &configs));
    if !errors.is_empty() {
        bail!("study `{}`:\n{}", def.name, errors.join("\n"));
    }
    Ok(Checked {
        def,
        tests,
        configs,
    })
}

/// The study folder named as the study (`triax study DIR`), if `what` is one.
fn study_folder(source: &StudySource) -> Option<&Path> {
    match source {
        StudySource::Named(what) => {
            let p = Path::new(what);
            (p.is_dir() && p.join(STUDY_FILE).is_file()).then_some(p)
        }
        StudySource::Text { .. } => None,
    }
}

/// Where a study writes: `out`, else the folder named as the study, else
/// `studies/<name>`.
fn folder_of(source: &StudySource, out: Option<&Path>, def: &StudyDef) -> PathBuf {
    out.map(Path::to_path_buf)
        .or_else(|| study_folder(source).map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("studies").join(&def.name))
}

/// Runs a study from another program (the Python package), as
/// `triax study` does, into the same folder with the same files: tests
/// already finished are kept, a test stopped earlier resumes from its
/// checkpoint. No signal handler is installed; `stop` set by the caller
/// stops every running test with a checkpoint (the study then returns an
/// error for which [`crate::api::is_interruption`] is true, and the next
/// call continues it). Tests that failed are in the outcome (see
/// [`StudyRun::failure`]).
pub fn run_study(source: &StudySource, opts: &StudyOptions, stop: &AtomicBool) -> Result<StudyRun> {
    let checked = checked_options(source, opts)?;
    let out = folder_of(source, opts.out.as_deref(), &checked.def);
    run_in_folder(checked, &out, opts.jobs, opts.threads, stop, Instant::now())
}

/// Checks a study as [`run_study`] would before any work (every test's
/// configuration, the study's inputs, `jobs` and `threads`): all the errors
/// at once.
pub fn check_study(source: &StudySource, opts: &StudyOptions) -> Result<()> {
    checked_options(source, opts).map(drop)
}

fn checked_options(source: &StudySource, opts: &StudyOptions) -> Result<Checked> {
    check_counts(opts.jobs, opts.threads, "")?;
    checked_study(source, &opts.sets, opts.measured.as_deref())
}

/// Refuses a number of jobs or of threads per test this machine cannot
/// give, named with `prefix` (`--` on the command line).
fn check_counts(jobs: Option<usize>, threads: Option<usize>, prefix: &str) -> Result<()> {
    if let Some(e) =
        jobs.and_then(|j| crate::check::threads_error(j, &format!("{prefix}jobs"), false))
    {
        bail!("{e}: tests at a time, one thread each");
    }
    if let Some(e) =
        threads.and_then(|n| crate::check::threads_error(n, &format!("{prefix}threads"), true))
    {
        bail!("{e}");
    }
    Ok(())
}

/// `triax study`.
pub fn command(a: StudyArgs) -> Result<()> {
    let wall = Instant::now();
    crate::signals::install()?;
    check_counts(a.jobs, a.threads, "--")?;
    let source = StudySource::Named(a.what.clone());
    let is_folder = study_folder(&source).is_some();
    if (a.task.is_some() || a.status) && !is_folder {
        bail!(
            "{}: not a study folder (no {STUDY_FILE}); --task and --status take the folder \
             of a study prepared by `triax study … --out DIR` (or --emit slurm)",
            a.what
        );
    }
    if (a.task.is_some() || a.status)
        && (!a.sets.is_empty() || a.measured.is_some() || a.out.is_some())
    {
        bail!(
            "--task and --status run the study as its folder defines it: give no --set, \
             --measured or --out"
        );
    }
    let checked = checked_study(&source, &a.sets, a.measured.as_deref())?;
    let out = folder_of(&source, a.out.as_deref(), &checked.def);
    if a.status {
        cluster::print_status(&out, &checked.def, &checked.tests);
        return Ok(());
    }
    if let Some(k) = a.task {
        return run_task(&out, &checked.tests, &checked.configs, k, a.threads);
    }
    if let Some(o) = &a.emit_slurm {
        let Checked {
            def,
            tests,
            configs,
        } = checked;
        let _lock = open_folder(&out, &def, &tests)?;
        for (t, c) in tests.iter().zip(&configs) {
            let p = out.join(CONFIGS).join(format!("{}.toml", t.name));
            std::fs::write(&p, c.to_toml())
                .with_context(|| format!("cannot write {}", p.display()))?;
        }
        let dir = cluster::emit_slurm(&out, &def, &tests, o)?;
        eprintln!(
            "study `{}`: {} tests prepared in {}; Slurm scripts in {}: submit them with\n    \
             bash {}\nand follow them with `triax study {} --status`",
            def.name,
            tests.len(),
            out.display(),
            dir.display(),
            dir.join("submit.sh").display(),
            out.display()
        );
        return Ok(());
    }
    let ran = run_in_folder(
        checked,
        &out,
        a.jobs,
        a.threads,
        crate::signals::flag(),
        wall,
    )?;
    match ran.failure() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Creates the study folder, takes its lock (one process writes a study
/// folder; its tests' folders are locked by their runs as well) and writes
/// the definition into it.
fn open_folder(out: &Path, def: &StudyDef, tests: &[TestDef]) -> Result<outdir::FolderLock> {
    std::fs::create_dir_all(out.join(CONFIGS))
        .with_context(|| format!("study folder {}: cannot be created", out.display()))?;
    let lock = outdir::lock(out)?;
    write_definition(out, def, tests)?;
    Ok(lock)
}

/// Writes the study's definition into its folder, with a note when the
/// folder held another one.
fn write_definition(out: &Path, def: &StudyDef, tests: &[TestDef]) -> Result<()> {
    let previous = out.join(STUDY_FILE);
    if previous.is_file() {
        let old = StudyDef::load(&previous)?;
        if old.tests()? != tests || old.base != def.base || old.sets != def.sets {
            eprintln!(
                "note: {} held a different study definition; finished tests whose folders \
                 match a test name are kept only when their configuration is unchanged",
                out.display()
            );
        }
    }
    std::fs::write(&previous, def.to_toml())
        .with_context(|| format!("cannot write {}", previous.display()))
}

/// Runs a checked study in `out` (locked while it runs): the tests not yet
/// finished, `jobs` at a time, then the status, the collection and the
/// report. A stop (signal or `stop`) ends it with the interruption.
fn run_in_folder(
    checked: Checked,
    out: &Path,
    jobs: Option<usize>,
    threads: Option<usize>,
    stop: &AtomicBool,
    wall: Instant,
) -> Result<StudyRun> {
    let Checked {
        def,
        tests,
        configs,
    } = checked;
    let _lock = open_folder(out, &def, &tests)?;
    let jobs = jobs.unwrap_or_else(default_jobs).min(tests.len()).max(1);
    eprintln!(
        "study `{}`: {} tests into {} ({} at a time{})",
        def.name,
        tests.len(),
        out.display(),
        jobs,
        if jobs > 1 {
            ", one thread each, the longest expected first"
        } else {
            ""
        }
    );
    let mut order = if jobs > 1 {
        longest_first(&configs)
    } else {
        (0..tests.len()).collect()
    };
    // A test whose configuration repeats an earlier one's is not run again:
    // it gets a copy of that test's outputs.
    let same_as = same_configuration_as(&tests, &configs);
    order.retain(|&i| same_as[i].is_none());
    let ran = run_tests(&tests, &configs, &order, out, jobs, threads, stop)?;
    let mut outcomes = Vec::with_capacity(tests.len());
    for (i, outcome) in ran.into_iter().enumerate() {
        outcomes.push(match (outcome, same_as[i]) {
            (Some(o), _) => o,
            (None, Some(j)) => copy_of(&tests[i], &configs[i], &tests[j], &outcomes[j], out)?,
            (None, None) => bail!("study stopped before test {} ran", tests[i].name),
        });
    }
    write_status(out, &tests, &outcomes)?;
    let mut collected = collect::collect(out, &def, &tests, Some(&outcomes))?;
    collect::write_all(out, &def, &mut collected)?;
    report_html::write(out, &def, &collected)?;
    let run = StudyRun {
        out: out.to_path_buf(),
        tests: tests.iter().map(|t| t.name.clone()).zip(outcomes).collect(),
    };
    let (skipped, copied) = (run.count(SKIPPED), run.count(COPIED));
    eprintln!(
        "study `{}` done in {}: {} tests, {} run now, {} already finished, {} copied from \
         a test of the same configuration, {} failed; {}",
        def.name,
        format_duration(wall.elapsed().as_secs_f64()),
        tests.len(),
        tests.len() - skipped - copied,
        skipped,
        copied,
        run.failed(),
        out.join("report.html").display()
    );
    Ok(run)
}

/// Summary fields a regression may take as its x besides config keys: the
/// aliases and the `summary.json` groups that describe the specimen.
const SIZE_ALIASES: [&str; 4] = ["D50", "d50", "d_max", "d_min"];
const SIZE_SUMMARY_GROUPS: [&str; 3] = ["derived.", "generation.", "consolidation."];
const SIZE_SUMMARY_FIELDS: [&str; 6] = [
    "d50_mm",
    "porosity",
    "interior_porosity",
    "jamming_porosity",
    "porosity_minus_jamming",
    "coordination",
];

/// Whether `key` (`a.b.c`, or `a.b[i]` for an element) names a number in
/// the configuration `cfg`.
fn config_number(cfg: &crate::config::Config, key: &str) -> bool {
    let (path, index) = match key.split_once('[') {
        Some((k, rest)) => (k, Some(rest.trim_end_matches(']').parse::<usize>())),
        None => (key, None),
    };
    let Ok(mut v) = cfg.to_toml().parse::<toml::Table>().map(toml::Value::Table) else {
        return false;
    };
    for part in path.split('.') {
        match v.get(part) {
            Some(x) => v = x.clone(),
            None => return false,
        }
    }
    if let Some(i) = index {
        match i.ok().and_then(|i| v.get(i).cloned()) {
            Some(x) => v = x,
            None => return false,
        }
    }
    matches!(v, toml::Value::Float(_) | toml::Value::Integer(_))
}

/// What is wrong with the study's inputs other than its tests'
/// configurations: each block's `size_parameter` and the measured curve.
fn study_input_errors(
    def: &StudyDef,
    tests: &[TestDef],
    configs: &[crate::config::Config],
) -> Vec<String> {
    let mut errors = Vec::new();
    for (bi, b) in def.blocks.iter().enumerate() {
        let Some(size) = &b.size_parameter else {
            continue;
        };
        if SIZE_ALIASES.contains(&size.as_str())
            || SIZE_SUMMARY_FIELDS.contains(&size.as_str())
            || SIZE_SUMMARY_GROUPS.iter().any(|g| size.starts_with(g))
        {
            continue;
        }
        let missing: Vec<&str> = tests
            .iter()
            .zip(configs)
            .filter(|(t, c)| t.block == bi && !config_number(c, size))
            .map(|(t, _)| t.name.as_str())
            .collect();
        if !missing.is_empty() {
            errors.push(format!(
                "block `{}`: size_parameter = \"{size}\" is not a number in the configuration of \
                 {} of its tests ({}{}); allowed: a numeric config key (an element as \
                 `key[i]`), {}, or a summary.json field ({}, or one under {})",
                b.group,
                missing.len(),
                missing[..missing.len().min(3)].join(", "),
                if missing.len() > 3 { ", ..." } else { "" },
                SIZE_ALIASES.join(", "),
                SIZE_SUMMARY_FIELDS.join(", "),
                SIZE_SUMMARY_GROUPS.join(", ")
            ));
        }
    }
    if let Some(m) = &def.measured_curve {
        if let Err(e) = collect::read_measured(Path::new(m)) {
            errors.push(format!("measured_curve: {e:#}"));
        }
    }
    errors
}

/// `triax study DIR --task K`: the K-th test of the study in DIR (one task
/// of a cluster's job array). The study folder itself is not written (the
/// report does that); the test's folder is locked by its run. A test whose
/// configuration an earlier test of the study already has gets that test's
/// outputs copied when it has finished.
fn run_task(
    out: &Path,
    tests: &[TestDef],
    configs: &[crate::config::Config],
    k: usize,
    threads: Option<usize>,
) -> Result<()> {
    if k >= tests.len() {
        bail!(
            "--task = {k}: allowed 0 to {} (the study has {} tests)",
            tests.len() - 1,
            tests.len()
        );
    }
    std::fs::create_dir_all(out.join(CONFIGS))
        .with_context(|| format!("cannot create {}", out.join(CONFIGS).display()))?;
    // A configuration named twice is copied from its first test when that
    // one has finished (as `triax study` does); otherwise it is run, which
    // gives the same results.
    let same_as = same_configuration_as(tests, configs);
    let o = match same_as[k] {
        Some(j) if is_finished(&out.join(&tests[j].name)) => {
            let of = TestOutcome::skipped();
            copy_of(&tests[k], &configs[k], &tests[j], &of, out)?
        }
        _ => {
            let board = board::Board::new(0, tests.len());
            let job = Job {
                board: &board,
                slot: 0,
                stop: crate::signals::flag(),
            };
            run_one(&tests[k], &configs[k], k, tests.len(), out, threads, &job)?
        }
    };
    match o.status.as_str() {
        "failed" => bail!(
            "test {} failed: {}",
            tests[k].name,
            o.error.unwrap_or_default()
        ),
        _ => Ok(()),
    }
}

/// Runs `f`, a panic turned into an error.
fn guarded<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown panic".into());
        Err(anyhow!("the test panicked: {what}"))
    })
}

/// What a test folder already holds of a run of `cfg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Prior {
    /// That run, finished: keep it.
    Finished,
    /// That run, stopped with a checkpoint: resume it.
    Checkpoint,
    /// Nothing of it (another configuration, or nothing at all): run it.
    Nothing,
}

/// What `dir` holds of a run of `cfg`.
pub(crate) fn prior(dir: &Path, cfg: &crate::config::Config) -> Prior {
    let finished = is_finished(dir);
    let checkpoint = dir
        .join(crate::checkpoint::DIR)
        .join(crate::checkpoint::FILE)
        .is_file();
    match (finished, checkpoint) {
        (false, false) => Prior::Nothing,
        _ if !same_config(dir, cfg) => Prior::Nothing,
        (true, _) => Prior::Finished,
        (false, true) => Prior::Checkpoint,
    }
}

/// Whether a test folder was run with this configuration.
fn same_config(dir: &Path, cfg: &crate::config::Config) -> bool {
    std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|t| crate::config::from_toml_str(&t, "config.toml", None, &[]).ok())
        .is_some_and(|c| c == *cfg)
}

/// The order to start the tests in: by the run time `triax check` expects
/// (confine and shear at the nominal per-step costs), longest first, ties
/// in study order. With two or more jobs the long tests then overlap each
/// other instead of one of them running alone at the end while the other
/// cores idle. A test whose configuration does not resolve goes first (it
/// fails at once). The order changes when each test runs, not what it
/// gives: every test is deterministic and independent of the others.
fn longest_first(configs: &[crate::config::Config]) -> Vec<usize> {
    let cost: Vec<f64> = configs
        .iter()
        .map(|c| match crate::resolve::resolve(c, Some(1), None) {
            Ok(res) => crate::check::Estimate::new(c, &res, None).known_seconds(),
            Err(_) => f64::INFINITY,
        })
        .collect();
    let mut order: Vec<usize> = (0..configs.len()).collect();
    order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]).then(a.cmp(&b)));
    order
}

/// Runs the tests of `order` (indices into `tests`) not yet finished, `jobs`
/// at a time, in that order; the outcomes are in study order, `None` for a
/// test not in `order`.
fn run_tests(
    tests: &[TestDef],
    configs: &[crate::config::Config],
    order: &[usize],
    out: &Path,
    jobs: usize,
    threads: Option<usize>,
    asked: &AtomicBool,
) -> Result<Vec<Option<TestOutcome>>> {
    let slots: Mutex<Vec<Option<TestOutcome>>> = Mutex::new(vec![None; tests.len()]);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let fatal: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let threads = threads.or(if jobs > 1 { Some(1) } else { None });
    let board = board::Board::new(if jobs > 1 { jobs } else { 0 }, tests.len());
    std::thread::scope(|s| {
        for slot in 0..jobs {
            let (board, slots, next, stop, fatal) = (&board, &slots, &next, &stop, &fatal);
            s.spawn(move || loop {
                if stop.load(Ordering::SeqCst) || asked.load(Ordering::SeqCst) {
                    return;
                }
                let Some(&i) = order.get(next.fetch_add(1, Ordering::SeqCst)) else {
                    return;
                };
                let job = Job {
                    board,
                    slot,
                    stop: asked,
                };
                match run_one(&tests[i], &configs[i], i, tests.len(), out, threads, &job) {
                    Ok(o) => slots.lock().expect("no panic holding the lock")[i] = Some(o),
                    Err(e) => {
                        stop.store(true, Ordering::SeqCst);
                        fatal
                            .lock()
                            .expect("no panic holding the lock")
                            .get_or_insert(e);
                    }
                }
                board.count_done();
                board.set(slot, String::new(), true);
            });
        }
    });
    board.finish();
    if let Some(e) = fatal.into_inner().expect("threads joined") {
        return Err(e);
    }
    Ok(slots.into_inner().expect("threads joined"))
}

/// Status of a test whose outputs were copied from an identical test.
const COPIED: &str = "copied";

/// For each test, the first earlier test of the same repeat number whose
/// configuration is the same but for its name (`run.name`), or `None`. A
/// study's blocks can name one configuration twice (the `paper` preset
/// does: case 4's d_S = 4 mm is case 3's d_L = 12 mm); deliberate
/// repeats (`repeat = 2`) have other repeat numbers and are all run;
/// replicates (`replicates = 3`) have other seeds, so other configurations.
fn same_configuration_as(
    tests: &[TestDef],
    configs: &[crate::config::Config],
) -> Vec<Option<usize>> {
    let nameless: Vec<crate::config::Config> = configs
        .iter()
        .map(|c| {
            let mut c = c.clone();
            c.run.name.clear();
            c
        })
        .collect();
    (0..tests.len())
        .map(|i| (0..i).find(|&j| tests[j].repeat == tests[i].repeat && nameless[j] == nameless[i]))
        .collect()
}

/// The outcome of test `t` (configuration `cfg`), the same configuration
/// as test `of` whose outcome is `of_outcome`: when `of` finished, its
/// folder is copied into `t`'s (all but the checkpoint), with `t`'s own
/// `config.toml` and name in `summary.json` and a line in `log.txt` that
/// says where the outputs come from. The results are those `t` would give
/// (every run is deterministic); only the wall time is `of`'s.
fn copy_of(
    t: &TestDef,
    cfg: &crate::config::Config,
    of: &TestDef,
    of_outcome: &TestOutcome,
    out: &Path,
) -> Result<TestOutcome> {
    let (dir, source) = (out.join(&t.name), out.join(&of.name));
    if prior(&dir, cfg) == Prior::Finished {
        return Ok(TestOutcome::skipped());
    }
    if !is_finished(&source) {
        let error = format!(
            "the same configuration as test `{}`, which did not finish{}",
            of.name,
            of_outcome
                .error
                .as_ref()
                .map_or(String::new(), |e| format!(": {e}"))
        );
        return Ok(TestOutcome {
            status: "failed".into(),
            error: Some(error),
            wall_s: 0.0,
        });
    }
    // Copied and completed beside, then moved in: a copy stopped halfway
    // leaves no folder that reads as finished.
    let staging = out.join(format!(".{}.copying", t.name));
    for stale in [&staging, &dir] {
        if stale.exists() {
            std::fs::remove_dir_all(stale)
                .with_context(|| format!("cannot clear {}", stale.display()))?;
        }
    }
    copy_tree(&source, &staging)?;
    let write = |path: PathBuf, text: String| {
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    write(staging.join("config.toml"), cfg.to_toml())?;
    let summary = staging.join("summary.json");
    let mut s: Value = serde_json::from_str(&std::fs::read_to_string(&summary)?)
        .with_context(|| format!("{} is not JSON", summary.display()))?;
    s["name"] = json!(t.name);
    s["same_configuration_as"] = json!(of.name);
    write(summary, serde_json::to_string_pretty(&s)? + "\n")?;
    let log = staging.join("log.txt");
    let mut text = std::fs::read_to_string(&log).unwrap_or_default();
    text.push_str(&format!(
        "triax study: the outputs above are those of test `{}`, whose configuration is this \
         test's but for its name; copied instead of run again\n",
        of.name
    ));
    write(log, text)?;
    std::fs::rename(&staging, &dir)
        .with_context(|| format!("cannot move {} to {}", staging.display(), dir.display()))?;
    write(
        out.join(CONFIGS).join(format!("{}.toml", t.name)),
        cfg.to_toml(),
    )?;
    eprintln!(
        "{}: the same configuration as {}, its outputs copied",
        t.name, of.name
    );
    Ok(TestOutcome {
        status: COPIED.into(),
        error: None,
        wall_s: 0.0,
    })
}

/// Copies the folder `from` to `to` (created), but for its checkpoint.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for entry in
        std::fs::read_dir(from).with_context(|| format!("cannot read {}", from.display()))?
    {
        let entry = entry?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        if entry.file_type()?.is_dir() {
            if entry.file_name() != crate::checkpoint::DIR {
                copy_tree(&src, &dst)?;
            }
        } else if entry.file_name() != outdir::LOCK {
            std::fs::copy(&src, &dst)
                .with_context(|| format!("cannot copy {} to {}", src.display(), dst.display()))?;
        }
    }
    Ok(())
}

/// Where a test of the study runs: its job's slot on the progress board.
struct Job<'a> {
    board: &'a board::Board,
    slot: usize,
    /// Set to stop the running tests: the stop signals' flag on the
    /// command line, the caller's in [`run_study`].
    stop: &'a AtomicBool,
}

impl Job<'_> {
    /// Whether the test draws its own status line: with one job, whose
    /// board has no slots.
    fn own_progress(&self) -> bool {
        !self.board.has_slots()
    }

    /// The observer of a test run in this job.
    fn observer(&self, name: &str) -> Box<dyn run::RunObserver + '_> {
        let shown: Box<dyn run::RunObserver + '_> = if self.own_progress() {
            Box::new(run::NoObserver)
        } else {
            Box::new(board::SlotObserver {
                board: self.board,
                slot: self.slot,
                name: name.to_string(),
            })
        };
        Box::new(run::StopWhen {
            inner: shown,
            stop: self.stop,
        })
    }
}

/// One test: skipped when finished with the same configuration, else run
/// from scratch. A failure of the test is an outcome; an error writing the
/// study's own files stops the study.
fn run_one(
    t: &TestDef,
    cfg: &crate::config::Config,
    index: usize,
    total: usize,
    out: &Path,
    threads: Option<usize>,
    job: &Job,
) -> Result<TestOutcome> {
    let dir = out.join(&t.name);
    if let Some(holder) = outdir::holder(&dir) {
        let msg = format!("its folder is in use by another triax process ({holder})");
        job.board
            .say(&format!("[{}/{total}] {}: {msg}", index + 1, t.name));
        return Ok(TestOutcome {
            status: "failed".into(),
            error: Some(msg),
            wall_s: 0.0,
        });
    }
    let prior = prior(&dir, cfg);
    if prior == Prior::Finished {
        job.board.say(&format!(
            "[{}/{total}] {}: finished earlier, kept",
            index + 1,
            t.name
        ));
        return Ok(TestOutcome::skipped());
    }
    let start = Instant::now();
    let mut result = None;
    if prior == Prior::Checkpoint {
        job.board.say(&format!(
            "[{}/{total}] {}: resuming from its checkpoint",
            index + 1,
            t.name
        ));
        let mut obs = job.observer(&t.name);
        match guarded(|| {
            crate::resume::resume_test(&dir, threads, obs.as_mut(), job.own_progress())
        }) {
            Err(e) if !crate::signals::is_interruption(&e) => job.board.say(&format!(
                "[{}/{total}] {}: cannot resume ({e:#}); running it again from the start",
                index + 1,
                t.name
            )),
            other => result = Some(other),
        }
    }
    let result = match result {
        Some(r) => r,
        None => {
            let config_path = out.join(CONFIGS).join(format!("{}.toml", t.name));
            std::fs::write(&config_path, cfg.to_toml())
                .with_context(|| format!("cannot write {}", config_path.display()))?;
            job.board.say(&format!(
                "[{}/{total}] {}: running ({})",
                index + 1,
                t.name,
                t.label
            ));
            let mut obs = job.observer(&t.name);
            guarded(|| {
                let prepared = crate::check::prepare_loaded(
                    cfg.clone(),
                    &config_path.display().to_string(),
                    threads,
                )?;
                run::run_prepared(
                    prepared,
                    &dir,
                    true,
                    job.own_progress(),
                    Instant::now(),
                    obs.as_mut(),
                )
            })
        }
    };
    let result = match result {
        // A stop signal: the test wrote a checkpoint; the study stops here and the
        // next `triax study` resumes it.
        Err(e) if crate::signals::is_interruption(&e) => {
            return Err(e.context(format!("study stopped in test {}", t.name)))
        }
        other => other,
    };
    let wall_s = start.elapsed().as_secs_f64();
    Ok(match result {
        Ok(_) => {
            job.board.say(&format!(
                "[{}/{total}] {}: finished in {}",
                index + 1,
                t.name,
                format_duration(wall_s)
            ));
            TestOutcome {
                status: "finished".into(),
                error: None,
                wall_s,
            }
        }
        Err(e) => {
            let msg = format!("{e:#}");
            job.board.say(&format!(
                "[{}/{total}] {}: FAILED: {msg}",
                index + 1,
                t.name
            ));
            TestOutcome {
                status: "failed".into(),
                error: Some(msg),
                wall_s,
            }
        }
    })
}

fn write_status(out: &Path, tests: &[TestDef], outcomes: &[TestOutcome]) -> Result<()> {
    let rows: Vec<Value> = tests
        .iter()
        .zip(outcomes)
        .map(|(t, o)| {
            json!({
                "test": t.name,
                "status": if o.not_run_now() { "finished" } else { o.status.as_str() },
                "run_now": !o.not_run_now(),
                "copied": o.status == COPIED,
                "error": o.error,
                "wall_s": o.wall_s,
            })
        })
        .collect();
    let path = out.join(STATUS_FILE);
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&json!({ "tests": rows }))? + "\n",
    )
    .with_context(|| format!("cannot write {}", path.display()))
}

/// `triax report DIR`: the study's collection rebuilt from its test folders.
pub fn report_command(dir: &Path) -> Result<()> {
    let file = dir.join(STUDY_FILE);
    if !file.is_file() {
        bail!(
            "{} is not a study folder (no {STUDY_FILE}); `triax report` rebuilds a study's \
             results.csv, summary.md, plots and report.html",
            dir.display()
        );
    }
    let _lock = outdir::lock(dir)?;
    let def = StudyDef::load(&file)?;
    let tests = def.tests()?;
    let mut collected = collect::collect(dir, &def, &tests, None)?;
    collect::write_all(dir, &def, &mut collected)?;
    report_html::write(dir, &def, &collected)?;
    let finished = collected
        .tests
        .iter()
        .filter(|t| t.status == "finished")
        .count();
    eprintln!(
        "report of study `{}`: {finished} of {} tests finished; {}",
        def.name,
        tests.len(),
        dir.join("report.html").display()
    );
    for t in collected.tests.iter().filter(|t| t.status != "finished") {
        eprintln!(
            "  {}: {}{}",
            t.def.name,
            t.status,
            t.error
                .as_deref()
                .map_or(String::new(), |e| format!(" ({e})"))
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The configurations of a preset's tests, in study order.
    fn configs_of(preset: &str) -> Vec<crate::config::Config> {
        let def = presets::preset(preset).unwrap();
        def.tests()
            .unwrap()
            .iter()
            .map(|t| def.test_config(t).unwrap())
            .collect()
    }

    #[test]
    fn the_paper_preset_names_two_configurations_twice() {
        let def = presets::preset("paper").unwrap();
        let tests = def.tests().unwrap();
        let configs: Vec<_> = tests.iter().map(|t| def.test_config(t).unwrap()).collect();
        let same = same_configuration_as(&tests, &configs);
        let pairs: Vec<(&str, &str)> = same
            .iter()
            .enumerate()
            .filter_map(|(i, j)| j.map(|j| (tests[i].name.as_str(), tests[j].name.as_str())))
            .collect();
        assert_eq!(
            pairs,
            [
                ("friction-01-0.3", "stiffness-05-kn_ks_1.0e6"),
                ("case4-05-dS_4", "case3-05-dL_12"),
            ]
        );
        // Case 4's d_S = 12 mm is uniform 12 mm written as a mixture: another
        // configuration (it samples the same grains, but that is the
        // sampler's business), so it runs.
        assert!(same[tests
            .iter()
            .position(|t| t.name == "case4-01-dS_12")
            .unwrap()]
        .is_none());
        // Deliberate repeats are all run.
        let def = presets::preset("validation").unwrap();
        let tests = def.tests().unwrap();
        assert!(tests.iter().any(|t| t.repeat == 2));
        let configs: Vec<_> = tests.iter().map(|t| def.test_config(t).unwrap()).collect();
        assert!(same_configuration_as(&tests, &configs)
            .iter()
            .all(Option::is_none));
    }

    #[test]
    fn the_longest_tests_start_first() {
        // Uniform 4 … 12 mm: the smaller the grains, the more of them, the
        // smaller the time step and the more shear steps (I = 1e-3).
        // Three seeds of each size: same expected time, study order.
        assert_eq!(
            longest_first(&configs_of("case2")),
            (0..15).collect::<Vec<_>>()
        );
        // d_S = 12 … 4 mm: the same, in the other order.
        assert_eq!(longest_first(&configs_of("case4")), vec![4, 3, 2, 1, 0]);
        // Equal tests keep the study order.
        let configs = configs_of("validation");
        let twice = vec![configs[0].clone(), configs[0].clone()];
        assert_eq!(longest_first(&twice), vec![0, 1]);
    }
}
