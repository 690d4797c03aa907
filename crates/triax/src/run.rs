//! `triax run`: one triaxial test from a configuration to its output folder
//! (SPEC §1, §6, §8.1). Every check that can be made before the work is made
//! first; then the specimen, the stages, and the results stream to disk.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use serde_json::{json, Map, Value};
use triax_core::analysis::AnalysisOptions;
use triax_core::specimen::generate::Packing;
use triax_core::triaxial::{
    DampedVelocity, Progress, Record, Stage, StageRecord, Triaxial, TriaxialError,
};

use crate::bands;
use crate::bulging::Bulging;
use crate::check::{prepare_config, Prepared};
use crate::checkpoint::{Checkpointer, RunState};
use crate::config::Config;
use crate::diagnose;
use crate::generate_cmd;
use crate::outdir::{self, FolderKind};
use crate::progress::{format_duration, Eta, Reporter};
use crate::resolve::Resolved;
use crate::signals::{self, Interrupted};
use crate::snapshot::Snapshots;
use crate::summary::{self, SummaryInputs, TestSummary};
use crate::testhooks;
use triax_post::csv::{TimeseriesRow, TimeseriesWriter};
use triax_post::plot::{line_plot, PlotOptions, Series};

/// Extra columns of `timeseries.csv`, after the SPEC ones.
pub const EXTRA_COLUMNS: [&str; 11] = [
    "height_m",
    "volume_m3",
    "boundary_stress_kpa",
    "sigma3_platens_kpa",
    "sigma3_lateral_kpa",
    "sigma3_rings_kpa",
    "sigma3_drift_kpa",
    "sigma1_platens_kpa",
    "sigma1_lateral_kpa",
    "sigma1_rings_kpa",
    "sigma1_drift_kpa",
];

/// The extra columns of a record, in [`EXTRA_COLUMNS`] order.
fn extra_columns(r: &Record) -> [f64; 11] {
    let s = &r.split;
    [
        r.height,
        r.volume,
        r.boundary_stress * 1e-3,
        s.platens[0] * 1e-3,
        s.lateral[0] * 1e-3,
        s.rings[0] * 1e-3,
        s.drift[0] * 1e-3,
        s.platens[1] * 1e-3,
        s.lateral[1] * 1e-3,
        s.rings[1] * 1e-3,
        s.drift[1] * 1e-3,
    ]
}
/// Steps per call to `Triaxial::advance` (progress granularity).
pub(crate) const CHUNK: u64 = 200;

/// Watches a test as it runs: each record as `timeseries.csv` gets it, and,
/// between batches of steps, whether to stop. A program that drives a run
/// (the Python package) passes one; the command line passes none.
pub trait RunObserver {
    /// A record, as written to `timeseries.csv`: `values[k]` is the value
    /// of column `columns[k]` ([`columns`]); the `stage` column's is NaN,
    /// its text is `stage`.
    fn record(&mut self, columns: &[&str], values: &[f64], stage: &str) {
        let _ = (columns, values, stage);
    }

    /// Asked between batches of steps: true stops the test as a stop signal
    /// does (a checkpoint, the folder marked "interrupted", an
    /// [`Interrupted`] error; `triax resume` continues it).
    fn stop(&mut self) -> bool {
        false
    }
}

/// The observer of the command line: watches nothing.
pub struct NoObserver;

impl RunObserver for NoObserver {}

/// An observer that also stops the run when `stop` is set (a study's or a
/// calibration's caller asks it to).
pub(crate) struct StopWhen<'a> {
    /// The observer that sees the records.
    pub(crate) inner: Box<dyn RunObserver + 'a>,
    /// The caller's stop flag.
    pub(crate) stop: &'a AtomicBool,
}

impl RunObserver for StopWhen<'_> {
    fn record(&mut self, columns: &[&str], values: &[f64], stage: &str) {
        self.inner.record(columns, values, stage);
    }

    fn stop(&mut self) -> bool {
        self.stop.load(Ordering::SeqCst) || self.inner.stop()
    }
}

/// The columns of `timeseries.csv`, in order.
pub fn columns() -> Vec<&'static str> {
    triax_post::csv::TIMESERIES_COLUMNS
        .iter()
        .chain(EXTRA_COLUMNS.iter())
        .copied()
        .collect()
}

/// A record's values in [`columns`] order (the stage's is NaN).
fn values(r: &Record) -> Vec<f64> {
    let t = row(r);
    let mut v = vec![
        t.step as f64,
        t.time_s,
        f64::NAN,
        t.axial_strain,
        t.volumetric_strain,
        t.sigma1_kpa,
        t.sigma3_kpa,
        t.q_kpa,
        t.p_kpa,
        t.platen_stress_kpa,
        t.porosity,
        t.coordination,
        t.unbalanced_ratio,
        t.inertial_number,
    ];
    v.extend(extra_columns(r));
    v
}

/// Arguments of `triax run`.
pub struct RunArgs {
    /// Configuration file (none: the built-in default test).
    pub config: Option<PathBuf>,
    /// Output folder.
    pub out: Option<PathBuf>,
    /// `--threads`.
    pub threads: Option<usize>,
    /// `--set` overrides.
    pub sets: Vec<String>,
    /// `--force`.
    pub force: bool,
}

/// `triax run`.
pub fn command(a: RunArgs) -> Result<()> {
    let wall = Instant::now();
    // From here on a stop signal checkpoints the test (during the
    // generation, as soon as the specimen is complete).
    signals::install()?;
    let prepared = prepare_config(a.config.as_deref(), &a.sets, a.threads)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| outdir::default_folder(&prepared.cfg.run.name));
    run_prepared(prepared, &out, a.force, true, wall, &mut NoObserver).map(drop)
}

/// The output folder of a new test, created (or emptied with `force`) and
/// locked, and its reporter (messages on the console too when `progress`).
pub(crate) fn open_run(
    out: &Path,
    force: bool,
    progress: bool,
) -> Result<(outdir::FolderLock, Reporter)> {
    let lock = outdir::prepare(out, FolderKind::Run, force)?;
    let mut rep = Reporter::new(Some(&out.join("log.txt")))?;
    rep.set_console(progress);
    Ok((lock, rep))
}

/// Runs a prepared test into `out` (created, or emptied with `force`)
/// under `obs`, holding the folder's lock, its wall time counted from
/// `wall`: what `triax run` does after its signal handlers are installed (a
/// program that drives the run stops it through [`RunObserver::stop`]),
/// with progress on the terminal only when `progress`.
pub fn run_prepared(
    prepared: Prepared,
    out: &Path,
    force: bool,
    progress: bool,
    wall: Instant,
    obs: &mut dyn RunObserver,
) -> Result<TestSummary> {
    let Prepared { cfg, res, packing } = prepared;
    let (_lock, mut rep) = open_run(out, force, progress)?;
    let result = run_test(&cfg, &res, packing, out, &mut rep, wall, obs);
    end_of_session(out, &mut rep, result)
}

/// Marks the folder with how the run (or resumed run) ended.
pub(crate) fn end_of_session<T>(out: &Path, rep: &mut Reporter, result: Result<T>) -> Result<T> {
    rep.finish();
    match result {
        Ok(v) => {
            outdir::write_marker(out, FolderKind::Run, "finished")?;
            Ok(v)
        }
        Err(e) if signals::is_interruption(&e) => {
            let _ = rep.info(&format!(
                "{e:#}; continue it with `triax resume {}`",
                out.display()
            ));
            let _ = outdir::write_marker(out, FolderKind::Run, "interrupted");
            Err(e)
        }
        Err(e) => {
            let _ = rep.detail(&format!("error: {e:#}"));
            let _ = outdir::write_marker(out, FolderKind::Run, "failed");
            Err(e.context(format!(
                "test stopped; what was computed is in {} (the last checkpoint is in checkpoint/)",
                out.display()
            )))
        }
    }
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn threads_text(n: usize) -> String {
    if n == 0 {
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        format!("all cores ({cores})")
    } else {
        n.to_string()
    }
}

fn row(r: &Record) -> TimeseriesRow<'_> {
    TimeseriesRow {
        step: r.step,
        time_s: r.time,
        stage: r.stage.name(),
        axial_strain: r.axial_strain,
        volumetric_strain: r.volumetric_strain,
        sigma1_kpa: r.sigma1 * 1e-3,
        sigma3_kpa: r.sigma3 * 1e-3,
        q_kpa: r.q * 1e-3,
        p_kpa: r.p * 1e-3,
        platen_stress_kpa: r.platen_stress * 1e-3,
        porosity: r.porosity,
        coordination: r.coordination,
        unbalanced_ratio: r.unbalanced_ratio,
        inertial_number: r.inertial_number,
    }
}

/// The bytes of `timeseries.csv` after `records`: the file a run writes,
/// rebuilt (resume checks the file's kept part against it).
pub(crate) fn timeseries_bytes(records: &[Record]) -> Vec<u8> {
    TimeseriesWriter::encode(
        &EXTRA_COLUMNS,
        records.iter().map(|r| (row(r), extra_columns(r).to_vec())),
    )
}

fn run_test(
    cfg: &Config,
    res: &Resolved,
    packing: Option<Packing>,
    out: &Path,
    rep: &mut Reporter,
    wall: Instant,
    obs: &mut dyn RunObserver,
) -> Result<TestSummary> {
    let (t, st, ts, snaps, ckpt) = start_test(cfg, res, packing, out, rep, wall)?;
    continue_test(cfg, res, out, rep, wall, t, st, ts, snaps, ckpt, obs)
}

/// What a test under way holds: its state and its open outputs.
pub(crate) type Started = (
    Triaxial,
    RunState,
    TimeseriesWriter,
    Option<Snapshots>,
    Checkpointer,
);

/// A new test up to the start of its stages: the configuration written,
/// the specimen generated (or loaded), the membrane installed, the outputs
/// opened and a first checkpoint written.
pub(crate) fn start_test(
    cfg: &Config,
    res: &Resolved,
    packing: Option<Packing>,
    out: &Path,
    rep: &mut Reporter,
    wall: Instant,
) -> Result<Started> {
    write_text(&out.join("config.toml"), &cfg.to_toml())?;
    rep.info(&format!(
        "triax {} run `{}` into {}",
        env!("CARGO_PKG_VERSION"),
        cfg.run.name,
        out.display()
    ))?;
    let mut warnings: Vec<String> = Vec::new();
    for w in cfg.warnings().iter().chain(&res.warnings) {
        rep.warn(w)?;
        warnings.push(w.clone());
    }
    if let Some(note) = &res.ball_radius_note {
        rep.info(&format!("membrane: {note}"))?;
    }
    rep.info(&format!("threads: {}", threads_text(res.triaxial.threads)))?;

    // Generate (or load) the specimen.
    let (packing, specimen) = match packing {
        Some(p) => {
            let path = Path::new(&cfg.specimen.packing_file);
            rep.info(&format!(
                "stage generate skipped: {} grains from {}",
                p.radius.len(),
                path.display()
            ))?;
            let json = generate_cmd::packing_file_json(cfg, path, &p);
            (p, json)
        }
        None => {
            let (p, report, gen_warnings) = generate_cmd::run_generation(res, rep)?;
            warnings.extend(gen_warnings);
            let json = generate_cmd::specimen_json(cfg, &report, &p);
            (p, json)
        }
    };
    generate_cmd::write_outputs(out, &packing, &specimen, Some(&res.gradation))?;

    // Freeze, install the membrane, start settling.
    rep.info("stage freeze: grains at rest, mould removed")?;
    let t = Triaxial::new(res.triaxial.clone(), &packing).map_err(|e| match e {
        TriaxialError::TimeStep { .. } => anyhow!(
            "invalid configuration: run.time_step_s: {e}; {}",
            diagnose::config_advice(&e).unwrap_or_default()
        ),
        TriaxialError::Install(_) => anyhow!("invalid configuration: {e}"),
        other => anyhow!("{other}"),
    })?;
    log_derived(&t, rep)?;

    let mut ts = TimeseriesWriter::create(&out.join("timeseries.csv"), &EXTRA_COLUMNS)?;
    let snaps = if cfg.run.snapshots > 0 {
        Some(Snapshots::create(&out.join("vtk"))?)
    } else {
        None
    };
    let mut st = RunState {
        records: Vec::new(),
        consolidated: None,
        last: None,
        warnings,
        specimen,
        wall_before_s: 0.0,
        bulging: Bulging::default(),
        stage_wall: Instant::now(),
        eta: Eta::new(),
    };
    rep.info(&format!(
        "stage settle: grains cycle to equilibrium (unbalanced ratio < {:e}), membrane held fixed",
        res.triaxial.unbalanced_ratio
    ))?;
    // A first checkpoint: a resume never has to generate the specimen again.
    let mut ckpt = Checkpointer::new(out, cfg.run.checkpoint_every_min, cfg.to_toml(), wall)?;
    ts.sync()?;
    ckpt.write(&t, &mut st, rep)?;
    Ok((t, st, ts, snaps, ckpt))
}

/// Drives a test (new or resumed) to its end and writes its results.
pub(crate) fn continue_test(
    cfg: &Config,
    res: &Resolved,
    out: &Path,
    rep: &mut Reporter,
    wall: Instant,
    mut t: Triaxial,
    mut st: RunState,
    mut ts: TimeseriesWriter,
    mut snaps: Option<Snapshots>,
    mut ckpt: Checkpointer,
    obs: &mut dyn RunObserver,
) -> Result<TestSummary> {
    let outcome = drive(
        &mut t, &mut st, &mut ts, &mut snaps, &mut ckpt, rep, obs, None,
    )
    .map(|_| ());
    conclude(cfg, res, out, rep, wall, t, st, ts, snaps, outcome)
}

/// The end of a test whose stages ended with `outcome`: on an interruption
/// the timeseries synced and the interruption returned; otherwise the
/// failure's state written for diagnosis, the timers logged and the results
/// written ([`write_results`]).
pub(crate) fn conclude(
    cfg: &Config,
    res: &Resolved,
    out: &Path,
    rep: &mut Reporter,
    wall: Instant,
    t: Triaxial,
    mut st: RunState,
    mut ts: TimeseriesWriter,
    mut snaps: Option<Snapshots>,
    outcome: Result<()>,
) -> Result<TestSummary> {
    let failure = match outcome {
        Err(e) if signals::is_interruption(&e) => {
            ts.sync()?;
            return Err(e);
        }
        other => other.err(),
    };
    let error = failure.as_ref().map(|e| diagnose::describe(&t, e));
    if let Some(e) = &error {
        rep.info(&format!("error: {e}"))?;
        if let Some(s) = snaps.as_mut() {
            // The state at the failure, for diagnosis.
            if let Ok(files) = s.write(&t, 9999) {
                rep.info(&format!(
                    "state at the failure written to vtk/{}",
                    files.join(", vtk/")
                ))?;
            }
        }
    }
    ts.sync()?;
    log_timers(&t, rep)?;

    let wall_time_s = st.wall_before_s + wall.elapsed().as_secs_f64();
    let summary = write_results(cfg, res, out, rep, &t, &mut st, error.clone(), wall_time_s)?;
    log_results(&summary, rep)?;
    match error {
        Some(e) => Err(anyhow!(e)),
        None => {
            rep.info(&format!(
                "done in {}: {}",
                format_duration(wall.elapsed().as_secs_f64()),
                out.display()
            ))?;
            TestSummary::from_json(&summary)
        }
    }
}

/// The results of a test at its end (or at its failure): the end-of-shear
/// band and pictures, the quasi-static line, `summary.json` and the plots.
/// Returns the summary. `triax report DIR` calls it again on the state of
/// the test's last checkpoint.
pub(crate) fn write_results(
    cfg: &Config,
    res: &Resolved,
    out: &Path,
    rep: &mut Reporter,
    t: &Triaxial,
    st: &mut RunState,
    error: Option<String>,
    wall_time_s: f64,
) -> Result<Value> {
    let opts = AnalysisOptions::default();
    let mut extra = Map::new();
    if error.is_none() {
        match bands::end_of_shear(t, &st.records, &opts, &mut st.bulging, out) {
            Ok(e) => {
                rep.info(&e.message)?;
                extra.extend(e.summary);
            }
            Err(e) => {
                let w = format!("end-of-shear band and pictures failed: {e:#}");
                rep.warn(&w)?;
                st.warnings.push(w);
            }
        }
    }
    extra.insert("threads".into(), json!(res.triaxial.threads));
    extra.insert("name".into(), json!(cfg.run.name));
    if let Some(n) = &res.ball_radius_note {
        extra.insert("membrane_ball_radius_note".into(), json!(n));
    }
    if let Some(m) = &t.membrane {
        extra.insert(
            "membrane".into(),
            json!({
                "balls": m.n_balls, "per_ring": m.n_per_ring, "rings": m.n_rings,
                "ball_radius_mm": m.ball_radius * 1e3,
                "bond_kn_n_per_m": m.bond.kn, "bond_ks_n_per_m": m.bond.ks,
                "physical_ball_mass_kg": m.physical_mass, "ball_mass_kg": m.ball_mass,
                "mass_scale_factor": m.mass_scale_factor,
                "critical_time_step_s": m.critical_time_step,
            }),
        );
    }
    let qs = summary::quasi_static_of(&st.records, t.spec.confining_pressure);
    let analysis = summary::analyse(&st.records, &opts);
    if error.is_none() {
        let pct = |e: Option<triax_core::analysis::quasi_static::Extreme>| {
            e.map_or("n/a".to_string(), |e| {
                format!(
                    "{:+.2}% at ε1 = {:.2}%",
                    100.0 * e.value,
                    100.0 * e.axial_strain
                )
            })
        };
        let pct1 = |e: Option<triax_core::analysis::quasi_static::Extreme>| {
            e.map_or("n/a".to_string(), |e| format!("{:+.2}%", 100.0 * e.value))
        };
        rep.info(&format!(
            "quasi-static: tensor σ3 − applied σ3 {} (clamped rings up to {}, drift up to {}), platen stress − tensor σ1 {} (membrane's axial term up to {}, drift up to {}), largest unbalanced ratio {} (mean {}); criterion (both stress deviations within {:.0}%) {}, drift terms within it {}",
            pct(qs.radial_stress_deviation),
            pct1(qs.radial_rings),
            pct1(qs.radial_drift),
            pct(qs.platen_stress_deviation),
            pct1(qs.axial_lateral),
            pct1(qs.axial_drift),
            qs.max_unbalanced_ratio.map_or("n/a".to_string(), |e| format!("{:.3e}", e.value)),
            qs.mean_unbalanced_ratio.map_or("n/a".to_string(), |u| format!("{u:.3e}")),
            100.0 * qs.tolerance,
            if qs.met { "met" } else { "NOT met" },
            if qs.dynamic_met { "yes" } else { "NO" }
        ))?;
        // The peak summary.json reports (the contact tensor's).
        let w = match (qs.dynamic_met, qs.drift_settled_at, analysis.axial_strain_at_peak) {
            (false, Some(settled), Some(peak)) if settled < peak => Some(format!(
                "the test is quasi-static only after the start of shear (SPEC §5.3): the grains' \
                 inertia and damping carry more than {:.0}% of σ3 or σ1 (up to {} and {}) until \
                 ε1 = {:.2}%, while the specimen takes up the platens' speed (they start at \
                 full speed from rest), and stay within it from there through the peak \
                 (ε1 = {:.2}%) to the end; the peak and what follows are quasi-static by this \
                 measure, the initial modulus is what the start-up touches; {}",
                100.0 * qs.tolerance,
                pct1(qs.radial_drift),
                pct1(qs.axial_drift),
                100.0 * settled,
                100.0 * peak,
                qs.failures().join("; ")
            )),
            (false, ..) => Some(format!(
                "the test is not quasi-static (SPEC §5.3): the grains' inertia and damping carry up to {} of σ3 and {} of σ1 (drift terms); {}; its results depend on the loading rate or the damping (a slower test.inertial_number, or the default shear damping: test.shear_local_damping = 0 with contact dashpots; docs/validation.md \"Quasi-static convergence\")",
                pct1(qs.radial_drift),
                pct1(qs.axial_drift),
                qs.failures().join("; ")
            )),
            (true, ..) if !qs.met => Some(format!(
                "the stresses of SPEC §5.3's criterion differ by more than {:.0}%, though the grains carry a static stress (drift terms within it): {}; that is the boundary's load (end restraint of the clamped rings, the membrane's axial load on the grains), not the rate or the damping",
                100.0 * qs.tolerance,
                qs.failures().join("; ")
            )),
            (true, ..) => None,
        };
        if let Some(w) = w {
            rep.warn(&w)?;
            st.warnings.push(w);
        }
    }
    let inputs = SummaryInputs {
        status: if error.is_some() {
            "failed"
        } else {
            "finished"
        },
        error: error.clone(),
        records: &st.records,
        consolidated: st.consolidated.as_ref(),
        analysis_options: opts,
        wall_time_s,
        specimen: st.specimen.clone(),
        warnings: &st.warnings,
        extra,
        quasi_static: &qs,
        analysis: &analysis,
    };
    let summary = summary::build(t, &inputs);
    write_text(
        &out.join("summary.json"),
        &(serde_json::to_string_pretty(&summary)? + "\n"),
    )?;
    write_plots(out, &st.records)?;
    Ok(summary)
}

/// Advances the test to its end, or by `budget` steps when given (then it
/// returns false if the test is not done), writing records, snapshots and
/// stage ends. Returns whether the test is done.
pub(crate) fn drive(
    t: &mut Triaxial,
    st: &mut RunState,
    ts: &mut TimeseriesWriter,
    snaps: &mut Option<Snapshots>,
    ckpt: &mut Checkpointer,
    rep: &mut Reporter,
    obs: &mut dyn RunObserver,
    budget: Option<u64>,
) -> Result<bool> {
    let columns = columns();
    let mut last: Option<Record> = st.last.take();
    let end = budget.map(|b| t.world.step + b);
    loop {
        let mut chunk = testhooks::chunk(t.world.step, CHUNK);
        if let Some(end) = end {
            chunk = chunk.min(end.saturating_sub(t.world.step));
        }
        let events = t.advance(chunk)?;
        testhooks::apply(t, rep)?;
        let mut done = false;
        let mut stage_ended_now = false;
        for ev in events {
            match ev {
                Progress::Record(r) => {
                    ts.write(&row(&r), &extra_columns(&r))?;
                    obs.record(&columns, &values(&r), r.stage.name());
                    let line = status_line(t, st, &r);
                    rep.status(&line, true);
                    last = Some(r.clone());
                    st.records.push(r);
                }
                Progress::Snapshot(k) => {
                    st.bulging.record(t, k);
                    if let Some(s) = snaps.as_mut() {
                        let files = s.write(t, k)?;
                        rep.detail(&format!(
                            "snapshot {k} at step {} (ε1 = {:.4}): vtk/{}",
                            t.world.step,
                            current_axial_strain(t),
                            files.join(", vtk/")
                        ))?;
                    }
                }
                Progress::StageEnded(rec) => {
                    stage_ended_now = true;
                    if rec.stage == Stage::Consolidate {
                        st.consolidated = last.clone();
                    }
                    stage_ended(t, st, &rec, last.as_ref(), rep)?;
                    if rec.stage == Stage::Consolidate {
                        st.bulging.record(t, 0);
                        if let Some(s) = snaps.as_mut() {
                            let files = s.write(t, 0)?;
                            rep.detail(&format!(
                                "snapshot 0 (start of shear): vtk/{}",
                                files.join(", vtk/")
                            ))?;
                        }
                    }
                }
                Progress::Done => done = true,
            }
        }
        st.last.clone_from(&last);
        let interrupted = signals::interrupted() || obs.stop();
        if stage_ended_now || interrupted || ckpt.due() {
            ts.sync()?;
            ckpt.write(t, st, rep)?;
        }
        if done || t.stage == Stage::Done {
            return Ok(true);
        }
        if interrupted {
            return Err(Interrupted::at(t.world.step).into());
        }
        if end.is_some_and(|end| t.world.step >= end) {
            return Ok(false);
        }
        if let Some(r) = &last {
            let line = status_line(t, st, r);
            rep.status(&line, false);
        }
    }
}

/// ε1 = ln(H0/H) now (0 before shear).
fn current_axial_strain(t: &Triaxial) -> f64 {
    t.reference
        .as_ref()
        .map_or(0.0, |r| (r.height / t.height()).ln())
}

fn status_line(t: &Triaxial, st: &mut RunState, r: &Record) -> String {
    let d = &t.derived;
    let eps_f = t.spec.final_axial_strain;
    let step = t.world.step;
    let (remaining, bound) = if t.stage == Stage::Shear {
        let start = t.reference.as_ref().map_or(step, |r| r.step);
        let done = step.saturating_sub(start);
        let eps = r.axial_strain.max(0.0);
        let rem = if eps > 1e-4 && done > 0 {
            (done as f64 * (eps_f - eps).max(0.0) / eps) as u64
        } else {
            d.shear_steps_estimate.saturating_sub(done)
        };
        (rem, "")
    } else {
        // The equilibrium stages end on their own criterion: only the shear is known.
        (d.shear_steps_estimate, "> ")
    };
    let eta = if t.stage == Stage::Done {
        "0s".to_string()
    } else {
        st.eta
            .remaining(step, remaining)
            .map_or("?".to_string(), |s| {
                format!("{bound}{}", format_duration(s))
            })
    };
    format!(
        "{:<11} | step {:>9} | ε1 {:>6.3}% | q {:>9.2} kPa | σ3 {:>8.2} kPa | unbal {:.1e} | ETA {eta}",
        if t.stage == Stage::Done { r.stage } else { t.stage }.name(),
        step,
        100.0 * r.axial_strain,
        r.q * 1e-3,
        r.sigma3 * 1e-3,
        r.unbalanced_ratio,
    )
}

fn stage_ended(
    t: &Triaxial,
    st: &mut RunState,
    rec: &StageRecord,
    last: Option<&Record>,
    rep: &mut Reporter,
) -> Result<()> {
    let wall = st.stage_wall.elapsed().as_secs_f64();
    st.stage_wall = Instant::now();
    let verdict = if rec.converged {
        "converged".to_string()
    } else {
        "NOT CONVERGED (step cap reached)".to_string()
    };
    rep.info(&format!(
        "stage {} ended: steps {}–{} ({} steps, t = {:.4e}–{:.4e} s, {:.1} s wall), {verdict}: {}",
        rec.stage.name(),
        rec.start_step,
        rec.end_step,
        rec.end_step - rec.start_step,
        rec.start_time,
        rec.end_time,
        wall,
        rec.reason
    ))?;
    if !rec.converged {
        let w = format!(
            "stage {} did not converge: {} (raise run.max_steps_per_stage)",
            rec.stage.name(),
            rec.reason
        );
        rep.warn(&w)?;
        st.warnings.push(w);
    }
    match rec.stage {
        Stage::Settle => rep.info(
            "stage confine: confining pressure on the membrane and platen servo ramp up to σ3",
        )?,
        Stage::Confine => rep.info(&format!(
            "stage consolidate: cycling at σ3 = {:.2} kPa until static equilibrium (stresses within 1%)",
            t.spec.confining_pressure * 1e-3
        ))?,
        Stage::Consolidate => {
            if let Some(r) = last {
                rep.info(&format!(
                    "end of consolidation (reference H0 = {:.3} mm, V0 = {:.3} cm³): contact stress tensor σ_a = {:.3} kPa, \
                     σ_r = {:.3} kPa (target σ3 = {:.3} kPa), platen stress {:.3} kPa, membrane pressure {:.3} kPa, \
                     porosity {:.4}, coordination {:.3}",
                    r.height * 1e3,
                    r.volume * 1e6,
                    r.sigma1 * 1e-3,
                    r.sigma3 * 1e-3,
                    t.spec.confining_pressure * 1e-3,
                    r.platen_stress * 1e-3,
                    r.boundary_stress * 1e-3,
                    r.porosity,
                    r.coordination
                ))?;
            }
            rep.info(&format!(
                "stage shear: platens approach at {:.4} mm/s each (I = {:.2e}), about {} steps to ε1 = {}",
                t.derived.platen_speed * 1e3,
                t.derived.inertial_number,
                t.derived.shear_steps_estimate,
                t.spec.final_axial_strain
            ))?;
        }
        Stage::Shear | Stage::Done => {}
    }
    Ok(())
}

fn log_derived(t: &Triaxial, rep: &mut Reporter) -> Result<()> {
    let d = &t.derived;
    let g = &d.grading;
    rep.info(&format!(
        "specimen: {} grains, d_min {:.3} mm, d50 {:.3} mm, d_max {:.3} mm, Cu {:.3}, Cc {:.3}",
        d.n_grains,
        g.d_min * 1e3,
        g.d50 * 1e3,
        g.d_max * 1e3,
        g.cu,
        g.cc
    ))?;
    if let Some(m) = &t.membrane {
        rep.info(&format!(
            "membrane installed: {} balls ({} rings of {}), r_m = {:.4} mm (R/r_m = {:.1}), bond Kn = {:.4e} N/m, Ks = {:.4e} N/m, \
             ball mass x{:.3} (physical {:.3e} kg, used {:.3e} kg), end rings clamped",
            m.n_balls,
            m.n_rings,
            m.n_per_ring,
            m.ball_radius * 1e3,
            0.5 * t.spec.diameter / m.ball_radius,
            m.bond.kn,
            m.bond.ks,
            m.mass_scale_factor,
            m.physical_mass,
            m.ball_mass
        ))?;
    } else {
        rep.info(&format!("lateral boundary: {:?}", t.spec.boundary))?;
    }
    rep.info(&format!(
        "time step {:.4e} s ({} x critical {:.4e} s{})",
        d.dt,
        if t.spec.time_step.is_some() {
            format!("{:.3}", d.dt / d.critical_dt)
        } else {
            format!("safety {}", t.spec.time_step_safety)
        },
        d.critical_dt,
        if t.spec.time_step.is_some() {
            ", given"
        } else {
            ""
        }
    ))?;
    let sd = &t.spec.shear_damping;
    rep.info(&format!(
        "damping: local α = {} before shear; in shear α = {} on the {}",
        t.spec.local_damping,
        sd.local_damping,
        match sd.velocity {
            DampedVelocity::Absolute => "absolute velocity (PFC)",
            DampedVelocity::Fluctuating =>
                "fluctuating velocity (relative to the specimen's mean deformation field)",
        }
    ))?;
    rep.info(&format!(
        "shear rate: platen speed {:.4} mm/s each, strain rate {:.4e} /s, inertial number {:.2e}, \
         about {} steps of shear. The laboratory rate (~0.05 mm/s) cannot be simulated in real time by any DEM code; \
         the speed follows from the inertial number; whether the test was quasi-static is measured through shear (the quasi-static line at the end)",
        d.platen_speed * 1e3,
        d.strain_rate,
        d.inertial_number,
        d.shear_steps_estimate
    ))?;
    Ok(())
}

fn log_timers(t: &Triaxial, rep: &mut Reporter) -> Result<()> {
    let tm = &t.world.timers;
    rep.detail(&format!(
        "step timers: {} steps, {} neighbour rebuilds, {:.2} s",
        tm.steps,
        tm.rebuilds,
        tm.total()
    ))?;
    for (name, s, share) in tm.table() {
        rep.detail(&format!("  {name:<20} {s:>10.3} s {:>6.1}%", 100.0 * share))?;
    }
    Ok(())
}

fn log_results(summary: &Value, rep: &mut Reporter) -> Result<()> {
    let f = |k: &str, scale: f64, digits: usize| {
        summary[k]
            .as_f64()
            .map_or("n/a".to_string(), |v| format!("{:.*}", digits, v * scale))
    };
    rep.info(&format!(
        "results: q_peak {} kPa at ε1 = {}%, q_residual {} kPa, φ = {}°, ψ = {}°, E50 {} MPa, E_i {} MPa; \
         after consolidation porosity {}, coordination {}",
        f("q_peak_kpa", 1.0, 2),
        f("axial_strain_at_peak", 100.0, 3),
        f("q_residual_kpa", 1.0, 2),
        f("friction_angle_deg", 1.0, 2),
        f("dilatancy_angle_deg", 1.0, 2),
        f("e50_mpa", 1.0, 3),
        f("initial_modulus_mpa", 1.0, 3),
        f("porosity", 1.0, 4),
        f("coordination", 1.0, 3),
    ))
}

fn write_plots(out: &Path, records: &[Record]) -> Result<()> {
    let shear = summary::shear_records(records);
    if shear.is_empty() {
        return Ok(());
    }
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots)
        .with_context(|| format!("cannot create {}", plots.display()))?;
    let q: Vec<(f64, f64)> = shear
        .iter()
        .map(|r| (100.0 * r.axial_strain, r.q * 1e-3))
        .collect();
    line_plot(
        &plots.join("q_axial_strain"),
        "Deviatoric stress",
        "Axial strain ε1 (%)",
        "Deviatoric stress q (kPa)",
        &[Series::line("q", q)],
        PlotOptions::default(),
    )?;
    let ev: Vec<(f64, f64)> = shear
        .iter()
        .map(|r| (100.0 * r.axial_strain, 100.0 * r.volumetric_strain))
        .collect();
    line_plot(
        &plots.join("volumetric_strain_axial_strain"),
        "Volume change (compression positive)",
        "Axial strain ε1 (%)",
        "Volumetric strain εv (%)",
        &[Series::line("εv", ev)],
        PlotOptions::default(),
    )?;
    Ok(())
}
