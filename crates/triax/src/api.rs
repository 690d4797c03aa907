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
pub use crate::study::calibrate::{
    targets as calibration_targets, CalibrateOptions, Calibrated, ModulusTarget, PeakStress,
    PeakTarget,
};
pub use crate::study::{
    check_study, run_study as study, StudyOptions, StudyRun, StudySource, TestOutcome,
};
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

/// A configuration that passed [`check`], ready to run.
pub struct Checked(crate::check::Prepared);

impl Checked {
    /// What `triax check` derives from it: expected grains, membrane
    /// lattice, time step, shear rate and steps, run-time and memory
    /// estimates, warnings ([`crate::check::derived`]).
    pub fn derived(&self) -> serde_json::Value {
        crate::check::derived(&self.0)
    }
}

/// Checks a configuration as `triax check` does, before any work: every
/// error at once (key, value, what is allowed). [`run`] and
/// [`Test::start`] take what it returns.
pub fn check(source: &Source, opts: &Options) -> Result<Checked> {
    prepare(source, opts).map(Checked)
}

fn prepare(source: &Source, opts: &Options) -> Result<crate::check::Prepared> {
    match source {
        Source::Default => crate::check::prepare_config(None, &opts.sets, opts.threads),
        Source::File(p) => crate::check::prepare_config(Some(p), &opts.sets, opts.threads),
        Source::Text { text, origin } => {
            let cfg = config::from_toml_str(text, origin, None, &opts.sets)
                .map_err(|e| anyhow!("invalid configuration {origin}:\n{e}"))?;
            crate::check::prepare_loaded(cfg, origin, opts.threads)
        }
    }
}

/// The output folder of a checked test: `opts.out`, or `runs/<name>-<time>`.
fn out_of(checked: &Checked, opts: &Options) -> PathBuf {
    opts.out
        .clone()
        .unwrap_or_else(|| outdir::default_folder(&checked.0.cfg.run.name))
}

/// Runs one checked test to its end; returns its output folder. A run
/// stopped by the observer returns an error for which [`is_interruption`]
/// is true.
pub fn run(checked: Checked, opts: &Options, obs: &mut dyn RunObserver) -> Result<PathBuf> {
    let wall = std::time::Instant::now();
    let out = out_of(&checked, opts);
    run::run_prepared(checked.0, &out, opts.force, opts.progress, wall, obs)?;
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

/// Calibrates kn = ks and μ as `triax calibrate` does, on the
/// configuration from `source` with `sets` (see
/// [`crate::study::calibrate::calibrate_config`]): settings named in
/// messages as `name` spells them; `stop` stops the running evaluation with
/// a checkpoint, and the same call again continues.
pub fn calibrate(
    source: &Source,
    sets: &[String],
    opts: &CalibrateOptions,
    name: &dyn Fn(&str) -> String,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Calibrated> {
    crate::study::calibrate::calibrate_config(base_of(source, sets)?, opts, name, stop)
}

/// Checks a calibration as [`calibrate`] would before any work: the base
/// configuration and the settings, all the errors at once.
pub fn check_calibration(
    source: &Source,
    sets: &[String],
    opts: &CalibrateOptions,
    name: &dyn Fn(&str) -> String,
) -> Result<()> {
    crate::study::calibrate::check_calibration(&base_of(source, sets)?, opts, name).map(drop)
}

/// The configuration of `source` with `sets`, checked.
fn base_of(source: &Source, sets: &[String]) -> Result<config::Config> {
    match source {
        Source::Default => config::load(None, sets),
        Source::File(p) => config::load(Some(p), sets),
        Source::Text { text, origin } => config::from_toml_str(text, origin, None, sets),
    }
    .map_err(|e| anyhow!("invalid configuration:\n{e}"))
}

/// Whether `e` is a run stopped by a stop signal or by its observer (its
/// folder resumable), rather than a failure.
pub fn is_interruption(e: &anyhow::Error) -> bool {
    signals::is_interruption(e)
}

/// The bodies of one family, ordered by stable id: positions (m), radii
/// (m), velocities (m/s) and angular velocities (rad/s).
#[derive(Debug, Clone, Default)]
pub struct Bodies {
    /// Stable ids, ascending.
    pub id: Vec<u32>,
    /// Centres (m).
    pub position: Vec<[f64; 3]>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Velocities (m/s).
    pub velocity: Vec<[f64; 3]>,
    /// Angular velocities (rad/s).
    pub angular_velocity: Vec<[f64; 3]>,
}

/// A test under step control: started (specimen generated, membrane
/// installed, first checkpoint written) or reopened at its checkpoint, then
/// advanced by steps or to a stage, and finished, writing the folder a
/// `triax run` of the same configuration writes, byte for byte. Its folder
/// is locked while it lives; dropped unfinished, it writes a checkpoint and
/// marks the folder "interrupted" (`resume` continues it).
pub struct Test {
    cfg: config::Config,
    res: crate::resolve::Resolved,
    out: PathBuf,
    rep: crate::progress::Reporter,
    wall: std::time::Instant,
    state: Option<run::Started>,
    _lock: outdir::FolderLock,
}

/// The stages in order, by name.
const STAGES: [triax_core::triaxial::Stage; 5] = {
    use triax_core::triaxial::Stage::*;
    [Settle, Confine, Consolidate, Shear, Done]
};

fn stage_index(s: triax_core::triaxial::Stage) -> usize {
    STAGES.iter().position(|&x| x == s).unwrap_or(0)
}

impl Test {
    /// Starts a checked test: the specimen, the membrane and the first
    /// checkpoint (the stages not begun).
    pub fn start(checked: Checked, opts: &Options) -> Result<Test> {
        let wall = std::time::Instant::now();
        let out = out_of(&checked, opts);
        let crate::check::Prepared { cfg, res, packing } = checked.0;
        let (lock, mut rep) = run::open_run(&out, opts.force, opts.progress)?;
        let started = match run::start_test(&cfg, &res, packing, &out, &mut rep, wall) {
            Ok(s) => s,
            Err(e) => {
                let r = run::end_of_session::<()>(&out, &mut rep, Err(e));
                return Err(r.expect_err("an error stays an error"));
            }
        };
        Ok(Test {
            cfg,
            res,
            out,
            rep,
            wall,
            state: Some(started),
            _lock: lock,
        })
    }

    /// Reopens a stopped test at its last checkpoint (as `triax resume`).
    pub fn resume(dir: &Path, threads: Option<usize>, progress: bool) -> Result<Test> {
        let o = resume::open(dir, threads, progress)?;
        Ok(Test {
            cfg: o.cfg,
            res: o.res,
            out: dir.to_path_buf(),
            rep: o.rep,
            wall: o.wall,
            state: Some(o.started),
            _lock: o.lock,
        })
    }

    /// The output folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    fn started(&self) -> Result<&run::Started> {
        self.state
            .as_ref()
            .ok_or_else(|| anyhow!("the test is finished"))
    }

    /// The current stage: settle, confine, consolidate, shear or done.
    pub fn stage(&self) -> Result<&'static str> {
        Ok(self.started()?.0.stage.name())
    }

    /// Steps done.
    pub fn step(&self) -> Result<u64> {
        Ok(self.started()?.0.world.step)
    }

    /// Simulated time (s).
    pub fn time(&self) -> Result<f64> {
        Ok(self.started()?.0.world.time)
    }

    /// Advances by `steps` steps (fewer if the test ends); returns whether
    /// the test is done. Records, snapshots and stage ends are written as
    /// they come.
    pub fn advance(&mut self, steps: u64, obs: &mut dyn RunObserver) -> Result<bool> {
        if steps == 0 {
            return Ok(self.stage()? == "done");
        }
        let (t, st, ts, snaps, ckpt) = self
            .state
            .as_mut()
            .ok_or_else(|| anyhow!("the test is finished"))?;
        run::drive(t, st, ts, snaps, ckpt, &mut self.rep, obs, Some(steps))
    }

    /// Advances until the test is in `stage` (or past it); returns whether
    /// the test is done. An unknown stage name is an error naming the stages.
    pub fn run_until(&mut self, stage: &str, obs: &mut dyn RunObserver) -> Result<bool> {
        let target = STAGES
            .iter()
            .position(|s| s.name() == stage)
            .ok_or_else(|| {
                anyhow!(
                    "stage {stage:?}: one of {}",
                    STAGES.map(|s| format!("{:?}", s.name())).join(", ")
                )
            })?;
        loop {
            let now = stage_index(self.started()?.0.stage);
            if now >= target {
                return Ok(now == STAGES.len() - 1);
            }
            if self.advance(run::CHUNK, obs)? {
                return Ok(true);
            }
        }
    }

    fn bodies(&self, family: triax_core::particles::Family) -> Result<Bodies> {
        let p = &self.started()?.0.world.particles;
        let mut idx: Vec<usize> = (0..p.len()).filter(|&i| p.family[i] == family).collect();
        idx.sort_by_key(|&i| p.id[i]);
        Ok(Bodies {
            id: idx.iter().map(|&i| p.id[i]).collect(),
            position: idx.iter().map(|&i| p.pos[i].to_array()).collect(),
            radius: idx.iter().map(|&i| p.radius[i]).collect(),
            velocity: idx.iter().map(|&i| p.vel[i].to_array()).collect(),
            angular_velocity: idx.iter().map(|&i| p.omega[i].to_array()).collect(),
        })
    }

    /// The grains, by stable id.
    pub fn grains(&self) -> Result<Bodies> {
        self.bodies(triax_core::particles::Family::Grain)
    }

    /// The membrane balls, by stable id (empty with a rigid boundary).
    pub fn membrane(&self) -> Result<Bodies> {
        self.bodies(triax_core::particles::Family::Membrane)
    }

    /// Writes a checkpoint now (`resume` continues from it).
    pub fn checkpoint(&mut self) -> Result<()> {
        let (t, st, ts, _, ckpt) = self
            .state
            .as_mut()
            .ok_or_else(|| anyhow!("the test is finished"))?;
        ts.sync()?;
        ckpt.write(t, st, &mut self.rep)
    }

    /// Runs the test to its end and writes its results; returns its folder.
    pub fn finish(&mut self, obs: &mut dyn RunObserver) -> Result<PathBuf> {
        let (mut t, mut st, mut ts, mut snaps, mut ckpt) = self
            .state
            .take()
            .ok_or_else(|| anyhow!("the test is finished"))?;
        let outcome = run::drive(
            &mut t,
            &mut st,
            &mut ts,
            &mut snaps,
            &mut ckpt,
            &mut self.rep,
            obs,
            None,
        )
        .map(|_| ());
        let result = run::conclude(
            &self.cfg,
            &self.res,
            &self.out,
            &mut self.rep,
            self.wall,
            t,
            st,
            ts,
            snaps,
            outcome,
        );
        run::end_of_session(&self.out, &mut self.rep, result)?;
        Ok(self.out.clone())
    }
}

impl Drop for Test {
    /// An unfinished test keeps what it did: a checkpoint, and its folder
    /// marked "interrupted".
    fn drop(&mut self) {
        if self.state.is_some() && self.checkpoint().is_ok() {
            let _ = outdir::write_marker(&self.out, outdir::FolderKind::Run, "interrupted");
        }
    }
}
