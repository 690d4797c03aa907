//! `triax calibrate` (SPEC §7): micro-parameters from a macroscopic target,
//! as the reference paper did by hand.
//!
//! 1. **Stiffness**: kn = ks found by a 1-D search on ln kn so that the
//!    initial tangent modulus (or E50) of a short test, run to a small axial
//!    strain, matches the target. The modulus of a linear-contact packing
//!    grows about in proportion to kn, so the first step assumes a slope of
//!    one in log–log; then secant steps, safeguarded by bisection once the
//!    target is bracketed.
//! 2. **Friction**: μ by the same search on ln μ so that q_peak (or φ) of a
//!    full test matches (μ changes the modulus little, so kn is kept).
//! 3. With a **measured curve** (ε1, q), the targets are its initial slope and
//!    its peak, and μ is then refined by a golden-section search on the RMS
//!    misfit between the curves.
//!
//! Each evaluation is a `triax run` in its own folder under
//! `DIR/evaluations/`. Runs are slow at full size: `--set` makes the
//! evaluation specimen small (the calibrated values then belong to it).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::{anyhow, bail, Context, Result};
use serde_json::{json, Value};

use crate::config::{self, Config};
use crate::run;
use crate::summary::TestSummary;

/// What the modulus search matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModulusTarget {
    /// Initial tangent modulus, MPa.
    Initial(f64),
    /// Secant modulus at q_peak/2, MPa.
    E50(f64),
}

/// What the friction search matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PeakTarget {
    /// Peak deviatoric stress, kPa.
    QPeak(f64),
    /// Peak friction angle, degrees.
    Phi(f64),
}

/// Which measurement of the peak the friction search matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PeakStress {
    /// The contact stress tensor's σ1 and σ3 (`q_peak_kpa`,
    /// `friction_angle_deg`).
    Tensor,
    /// The laboratory's convention: platen stress and the applied cell
    /// pressure (`q_peak_platen_kpa`, `friction_angle_platen_deg`), as a
    /// laboratory test and a wall-based PFC analysis report the peak.
    Platens,
}

impl PeakStress {
    /// The `summary.json` keys of q_peak and φ in this measurement.
    pub fn keys(self) -> (&'static str, &'static str) {
        match self {
            PeakStress::Tensor => ("q_peak_kpa", "friction_angle_deg"),
            PeakStress::Platens => ("q_peak_platen_kpa", "friction_angle_platen_deg"),
        }
    }

    /// q_peak (kPa) and φ (degrees) of a test in this measurement: the
    /// summary's fields under [`PeakStress::keys`].
    pub fn of(self, s: &TestSummary) -> (Option<f64>, Option<f64>) {
        match self {
            PeakStress::Tensor => (s.q_peak_kpa, s.friction_angle_deg),
            PeakStress::Platens => (s.q_peak_platen_kpa, s.friction_angle_platen_deg),
        }
    }
}

/// Results of one evaluation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Evaluation {
    /// Initial tangent modulus, MPa.
    pub initial_modulus_mpa: Option<f64>,
    /// E50, MPa.
    pub e50_mpa: Option<f64>,
    /// q_peak, kPa.
    pub q_peak_kpa: Option<f64>,
    /// φ, degrees.
    pub phi_deg: Option<f64>,
    /// Shear curve (ε1, q kPa).
    pub curve: Vec<(f64, f64)>,
}

/// Which kind of run an evaluation is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// A short run to a small strain (moduli).
    Modulus,
    /// A full run (peak).
    Peak,
}

/// Runs one test at the given micro-parameters.
pub trait Evaluator {
    /// Runs a test with kn = ks = `kn` (N/m) and friction `mu`.
    fn evaluate(&mut self, kn: f64, mu: f64, phase: Phase) -> Result<Evaluation>;
}

/// One step of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchStep {
    /// The searched variable (ln kn or ln μ).
    pub x: f64,
    /// The residual ln(value / target).
    pub residual: f64,
}

/// How a 1-D search is bounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchLimits {
    /// Residual tolerance: stop when |f(x)| ≤ tol.
    pub tol: f64,
    /// Evaluations at most.
    pub max_evaluations: usize,
    /// The search stays in `[lo, hi]`.
    pub bounds: (f64, f64),
    /// Largest step |Δx| (noisy or flat responses would jump far otherwise).
    pub max_step: f64,
}

/// Result of a 1-D search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// The best point evaluated.
    pub x: f64,
    /// Every evaluation.
    pub history: Vec<SearchStep>,
    /// Whether the best point is within the tolerance.
    pub converged: bool,
}

/// Finds `x` with |f(x)| ≤ tol for an increasing `f`, from `x0`, with a first
/// step of slope `slope_guess`; then secant steps (a secant slope that is not
/// positive, or below a tenth of the guess, falls back to the guess), each
/// step at most `max_step`, inside the bounds, and bisection once the root is
/// bracketed and a step would leave the bracket.
pub fn solve_increasing(
    mut f: impl FnMut(f64) -> Result<f64>,
    x0: f64,
    slope_guess: f64,
    lim: SearchLimits,
) -> Result<SearchResult> {
    let mut history: Vec<SearchStep> = Vec::new();
    // The nearest points below and above the target: (x, residual).
    let mut lo: Option<(f64, f64)> = None;
    let mut hi: Option<(f64, f64)> = None;
    let mut x = x0.clamp(lim.bounds.0, lim.bounds.1);
    let mut prev: Option<(f64, f64)> = None;
    for _ in 0..lim.max_evaluations.max(1) {
        let r = f(x)?;
        if !r.is_finite() {
            bail!("the evaluation at {x:.4} gave no usable result");
        }
        history.push(SearchStep { x, residual: r });
        if r.abs() <= lim.tol {
            break;
        }
        if r < 0.0 {
            lo = Some(lo.map_or((x, r), |l| if x > l.0 { (x, r) } else { l }));
        } else {
            hi = Some(hi.map_or((x, r), |h| if x < h.0 { (x, r) } else { h }));
        }
        let slope = match prev {
            Some((px, pr)) if (x - px).abs() > 1e-12 => {
                let s = (r - pr) / (x - px);
                if s > 0.1 * slope_guess {
                    s
                } else {
                    slope_guess
                }
            }
            _ => slope_guess,
        };
        let step = (-r / slope).clamp(-lim.max_step, lim.max_step);
        let mut next = (x + step).clamp(lim.bounds.0, lim.bounds.1);
        if let (Some(l), Some(h)) = (lo, hi) {
            if !(next > l.0 && next < h.0) {
                next = 0.5 * (l.0 + h.0);
            }
        }
        if (next - x).abs() < 1e-12 {
            // Pinned at a bound: the target is out of reach.
            break;
        }
        prev = Some((x, r));
        x = next;
    }
    let best = history
        .iter()
        .min_by(|a, b| a.residual.abs().total_cmp(&b.residual.abs()))
        .ok_or_else(|| anyhow!("no evaluation"))?;
    Ok(SearchResult {
        x: best.x,
        converged: best.residual.abs() <= lim.tol,
        history,
    })
}

/// The minimum of `f` on `[a, b]` by golden-section search (`n` evaluations
/// after the first two); returns (x, f(x)) of the best point evaluated.
pub fn golden_section(
    mut f: impl FnMut(f64) -> Result<f64>,
    mut a: f64,
    mut b: f64,
    n: usize,
) -> Result<(f64, f64)> {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    for _ in 0..n {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d)?;
        }
    }
    Ok(if fc < fd { (c, fc) } else { (d, fd) })
}

/// RMS of (q_sim − q_measured) over the measured points inside the simulated
/// strain range, divided by the measured peak. `None` when no point overlaps.
pub fn curve_misfit(sim: &[(f64, f64)], measured: &[(f64, f64)]) -> Option<f64> {
    let peak = measured.iter().map(|p| p.1).fold(f64::NAN, f64::max);
    let mut sum = 0.0;
    let mut n = 0usize;
    for &(e, q) in measured {
        let Some(w) = sim.windows(2).find(|w| w[0].0 <= e && e <= w[1].0) else {
            continue;
        };
        let t = if w[1].0 > w[0].0 {
            (e - w[0].0) / (w[1].0 - w[0].0)
        } else {
            0.0
        };
        let qs = w[0].1 + t * (w[1].1 - w[0].1);
        sum += (qs - q).powi(2);
        n += 1;
    }
    (n > 0 && peak > 0.0).then(|| (sum / n as f64).sqrt() / peak)
}

/// Targets from a measured curve: initial modulus (MPa, least squares through
/// the origin over ε1 ≤ `window`) and q_peak (kPa).
pub fn curve_targets(measured: &[(f64, f64)], window: f64) -> Result<(f64, f64)> {
    let first: Vec<&(f64, f64)> = measured
        .iter()
        .filter(|p| p.0 > 0.0 && p.0 <= window)
        .collect();
    let pts = if first.len() >= 2 {
        first
    } else {
        measured.iter().filter(|p| p.0 > 0.0).take(3).collect()
    };
    let sxx: f64 = pts.iter().map(|p| p.0 * p.0).sum();
    let sxy: f64 = pts.iter().map(|p| p.0 * p.1).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        bail!("the measured curve has no point at ε1 > 0 to take an initial modulus from");
    }
    let modulus_mpa = sxy / sxx * 1e-3;
    let q_peak = measured.iter().map(|p| p.1).fold(f64::NAN, f64::max);
    Ok((modulus_mpa, q_peak))
}

/// Settings of a calibration.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Modulus target.
    pub modulus: Option<ModulusTarget>,
    /// Peak target.
    pub peak: Option<PeakTarget>,
    /// Measured curve (ε1, q kPa).
    pub curve: Option<Vec<(f64, f64)>>,
    /// Starting kn = ks, N/m.
    pub kn0: f64,
    /// Starting μ.
    pub mu0: f64,
    /// Relative tolerance on each target.
    pub tolerance: f64,
    /// Evaluations per search.
    pub max_evaluations: usize,
    /// Golden-section steps on the misfit (with a curve).
    pub refine_steps: usize,
}

/// Result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// kn = ks, N/m.
    pub kn: f64,
    /// μ.
    pub mu: f64,
    /// Record of every evaluation.
    pub log: Vec<Value>,
    /// Misfit to the measured curve, when given.
    pub misfit: Option<f64>,
    /// Whether every search met its tolerance.
    pub converged: bool,
}

fn modulus_of(e: &Evaluation, t: ModulusTarget) -> Option<(f64, f64)> {
    match t {
        ModulusTarget::Initial(v) => Some((e.initial_modulus_mpa?, v)),
        ModulusTarget::E50(v) => Some((e.e50_mpa?, v)),
    }
}

fn peak_of(e: &Evaluation, t: PeakTarget) -> Option<(f64, f64)> {
    match t {
        PeakTarget::QPeak(v) => Some((e.q_peak_kpa?, v)),
        // tan φ grows with μ about as q_peak does.
        PeakTarget::Phi(v) => Some((e.phi_deg?.to_radians().tan(), v.to_radians().tan())),
    }
}

/// The search itself, on any evaluator.
pub fn calibrate(ev: &mut dyn Evaluator, s: &Settings) -> Result<Calibration> {
    let mut log = Vec::new();
    let (mut modulus, mut peak) = (s.modulus, s.peak);
    if let Some(curve) = &s.curve {
        let (m, q) = curve_targets(curve, 0.002)?;
        modulus.get_or_insert(ModulusTarget::Initial(m));
        peak.get_or_insert(PeakTarget::QPeak(q));
    }
    if modulus.is_none() && peak.is_none() {
        bail!("nothing to calibrate: give a modulus target, a peak target, or a measured curve");
    }
    let tol = (1.0 + s.tolerance).ln();
    let mut converged = true;
    let mut kn = s.kn0;
    if let Some(t) = modulus {
        let mu = s.mu0;
        let found = solve_increasing(
            |x| {
                let e = ev.evaluate(x.exp(), mu, Phase::Modulus)?;
                let (v, target) = modulus_of(&e, t).ok_or_else(|| {
                    anyhow!("the short run at kn = {:.4e} N/m gave no modulus", x.exp())
                })?;
                log.push(
                    json!({"phase": "modulus", "kn_n_per_m": x.exp(), "friction": mu,
                    "initial_modulus_mpa": e.initial_modulus_mpa, "e50_mpa": e.e50_mpa}),
                );
                positive(v, "modulus (MPa)", x.exp())?;
                Ok((v / target).ln())
            },
            kn.ln(),
            1.0,
            SearchLimits {
                tol,
                max_evaluations: s.max_evaluations,
                bounds: ((kn * 1e-4).ln(), (kn * 1e4).ln()),
                max_step: 10f64.ln(),
            },
        )?;
        converged &= found.converged;
        kn = found.x.exp();
    }
    let mut mu = s.mu0;
    let mut last_curve: Vec<(f64, f64)> = Vec::new();
    if let Some(t) = peak {
        let found = solve_increasing(
            |x| {
                let e = ev.evaluate(kn, x.exp(), Phase::Peak)?;
                let (v, target) = peak_of(&e, t)
                    .ok_or_else(|| anyhow!("the run at μ = {:.4} gave no peak", x.exp()))?;
                log.push(
                    json!({"phase": "peak", "kn_n_per_m": kn, "friction": x.exp(),
                    "q_peak_kpa": e.q_peak_kpa, "friction_angle_deg": e.phi_deg}),
                );
                positive(v, "peak", kn)?;
                last_curve = e.curve;
                Ok((v / target).ln())
            },
            mu.ln(),
            0.5,
            SearchLimits {
                tol,
                max_evaluations: s.max_evaluations,
                bounds: (MU_RANGE.0.ln(), MU_RANGE.1.ln()),
                max_step: 3f64.ln(),
            },
        )?;
        converged &= found.converged;
        mu = found.x.exp();
    }
    let mut misfit = None;
    if let Some(curve) = &s.curve {
        if s.refine_steps > 0 {
            let centre = mu.ln();
            let (x, m) = golden_section(
                |x| {
                    let e = ev.evaluate(kn, x.exp(), Phase::Peak)?;
                    let m = curve_misfit(&e.curve, curve).unwrap_or(f64::INFINITY);
                    log.push(json!({"phase": "misfit", "kn_n_per_m": kn, "friction": x.exp(), "misfit": m}));
                    Ok(m)
                },
                centre - 0.4,
                centre + 0.4,
                s.refine_steps,
            )?;
            mu = x.exp();
            misfit = Some(m);
        } else {
            misfit = curve_misfit(&last_curve, curve);
        }
    }
    Ok(Calibration {
        kn,
        mu,
        log,
        misfit,
        converged,
    })
}

/// The friction coefficients the search may try.
pub const MU_RANGE: (f64, f64) = (0.01, 10.0);

fn positive(v: f64, what: &str, kn: f64) -> Result<()> {
    if v > 0.0 {
        Ok(())
    } else {
        bail!(
            "an evaluation run (kn = {kn:.4e} N/m) gave a {what} of {v:.4}: its specimen is not at \
             equilibrium or too small to calibrate on (raise run.max_steps_per_stage, or use more grains)"
        )
    }
}

/// Evaluations as test runs in `DIR/evaluations/`, each the base
/// configuration with the searched parameters set in it.
struct RunEvaluator<'a> {
    peak_stress: PeakStress,
    base: Config,
    out: PathBuf,
    threads: Option<usize>,
    modulus_strain: f64,
    count: usize,
    stop: &'a AtomicBool,
}

impl Evaluator for RunEvaluator<'_> {
    fn evaluate(&mut self, kn: f64, mu: f64, phase: Phase) -> Result<Evaluation> {
        self.count += 1;
        let name = format!(
            "{:02}-{}-kn{:.4e}-mu{:.4e}",
            self.count,
            if phase == Phase::Modulus {
                "modulus"
            } else {
                "peak"
            },
            kn,
            mu
        );
        let dir = self.out.join("evaluations").join(&name);
        let mut cfg = with_stiffness_and_friction(&self.base, kn, mu);
        if phase == Phase::Modulus {
            cfg.test.final_axial_strain = self.modulus_strain;
            // A record every tenth of the strain, so the initial modulus has points.
            cfg.run.record_every_axial_strain = self.modulus_strain / 10.0;
        }
        cfg.run.snapshots = 0;
        let mut obs = run::StopWhen {
            inner: Box::new(run::NoObserver),
            stop: self.stop,
        };
        // The search is deterministic: a calibration run again in its folder
        // asks for the same evaluations, so those already finished are read
        // back and one stopped earlier resumes from its checkpoint.
        let summary = match super::prior(&dir, &cfg) {
            super::Prior::Finished => {
                eprintln!(
                    "calibrate: evaluation {} ({name}): finished earlier, kept",
                    self.count
                );
                TestSummary::read(&dir)
            }
            super::Prior::Checkpoint => {
                eprintln!(
                    "calibrate: evaluation {} ({name}): resuming from its checkpoint",
                    self.count
                );
                crate::resume::resume_test(&dir, self.threads, &mut obs, true)
            }
            super::Prior::Nothing => {
                eprintln!("calibrate: evaluation {} ({name})", self.count);
                run_config(cfg, &dir, self.threads, &mut obs)
            }
        };
        let summary = summary.map_err(|e| {
            if crate::signals::is_interruption(&e) {
                e.context(format!(
                    "calibration stopped in evaluation {} ({}); the same calibration run \
                     again into {} continues from there",
                    self.count,
                    dir.display(),
                    self.out.display()
                ))
            } else {
                e.context(format!("calibration run {}", dir.display()))
            }
        })?;
        Ok(evaluation_of(&summary, self.peak_stress, shear_curve(&dir)))
    }
}

/// `base` with kn = ks = `kn` (the linear model's direct stiffness) and
/// friction `mu`: the parameters a calibration searches.
fn with_stiffness_and_friction(base: &Config, kn: f64, mu: f64) -> Config {
    let mut cfg = base.clone();
    cfg.contact.kn_n_per_m = Some(kn);
    cfg.contact.ks_n_per_m = Some(kn);
    cfg.contact.effective_modulus_pa = None;
    cfg.contact.stiffness_ratio = None;
    cfg.contact.friction = mu;
    cfg
}

/// Runs `cfg` into `dir` (emptied first), checked as `triax run` checks a
/// file, with progress on the terminal.
fn run_config(
    cfg: Config,
    dir: &Path,
    threads: Option<usize>,
    obs: &mut dyn run::RunObserver,
) -> Result<TestSummary> {
    let errors = cfg.validate();
    if !errors.is_empty() {
        bail!(
            "invalid configuration {}:\n{}",
            dir.display(),
            config::ConfigErrors(errors)
        );
    }
    let prepared = crate::check::prepare_loaded(cfg, &dir.display().to_string(), threads)?;
    run::run_prepared(prepared, dir, true, true, std::time::Instant::now(), obs)
}

/// An evaluation from a run's summary: the moduli, and the peak in the
/// measurement `peak_stress`.
fn evaluation_of(
    summary: &TestSummary,
    peak_stress: PeakStress,
    curve: Vec<(f64, f64)>,
) -> Evaluation {
    let (q_peak_kpa, phi_deg) = peak_stress.of(summary);
    Evaluation {
        initial_modulus_mpa: summary.initial_modulus_mpa,
        e50_mpa: summary.e50_mpa,
        q_peak_kpa,
        phi_deg,
        curve,
    }
}

fn shear_curve(dir: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap_or_default();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |n: &str| header.iter().position(|c| *c == n);
    let (Some(st), Some(e), Some(q)) = (col("stage"), col("axial_strain"), col("q_kpa")) else {
        return Vec::new();
    };
    lines
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c.get(st)? == &"shear").then_some(())?;
            Some((c.get(e)?.parse().ok()?, c.get(q)?.parse().ok()?))
        })
        .collect()
}

/// Arguments of `triax calibrate`.
pub struct CalibrateArgs {
    /// Base configuration.
    pub config: Option<PathBuf>,
    /// `--set`.
    pub sets: Vec<String>,
    /// The calibration's own settings.
    pub options: CalibrateOptions,
}

/// What a calibration matches and how it searches.
#[derive(Debug, Clone)]
pub struct CalibrateOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Threads of each evaluation.
    pub threads: Option<usize>,
    /// Modulus target.
    pub modulus: Option<ModulusTarget>,
    /// Peak target.
    pub peak: Option<PeakTarget>,
    /// Measured curve file.
    pub curve: Option<PathBuf>,
    /// Relative tolerance.
    pub tolerance: f64,
    /// Evaluations per search.
    pub max_evaluations: usize,
    /// Axial strain of the modulus runs.
    pub modulus_strain: f64,
    /// Golden-section steps on the misfit.
    pub refine_steps: usize,
    /// The measurement of the peak that is matched.
    pub peak_stress: PeakStress,
}

/// The targets from the four settings that name them, at most one of each
/// pair (named as `name` spells them): the initial modulus or E50 (MPa),
/// q_peak (kPa) or φ (degrees).
pub fn targets(
    initial_modulus_mpa: Option<f64>,
    e50_mpa: Option<f64>,
    q_peak_kpa: Option<f64>,
    phi_deg: Option<f64>,
    name: &dyn Fn(&str) -> String,
) -> Result<(Option<ModulusTarget>, Option<PeakTarget>)> {
    for (a, b, ka, kb) in [
        (
            initial_modulus_mpa,
            e50_mpa,
            "target_initial_modulus_mpa",
            "target_e50_mpa",
        ),
        (q_peak_kpa, phi_deg, "target_q_peak_kpa", "target_phi_deg"),
    ] {
        if a.is_some() && b.is_some() {
            bail!(
                "{} and {}: give one of them (the search matches one target)",
                name(ka),
                name(kb)
            );
        }
    }
    Ok((
        initial_modulus_mpa
            .map(ModulusTarget::Initial)
            .or(e50_mpa.map(ModulusTarget::E50)),
        q_peak_kpa
            .map(PeakTarget::QPeak)
            .or(phi_deg.map(PeakTarget::Phi)),
    ))
}

/// A calibration setting as the command line spells it (`--target-q-peak-kpa`).
pub fn flag(key: &str) -> String {
    format!("--{}", key.replace('_', "-"))
}

impl CalibrateOptions {
    /// The settings the command line gives when only the output folder is
    /// named (its flags' defaults).
    pub fn new(out: PathBuf) -> Self {
        CalibrateOptions {
            out,
            threads: None,
            modulus: None,
            peak: None,
            curve: None,
            tolerance: 0.05,
            max_evaluations: 8,
            modulus_strain: 0.005,
            refine_steps: 4,
            peak_stress: PeakStress::Tensor,
        }
    }

    /// What is wrong with the settings, each naming its setting as `name`
    /// spells it (a flag, a keyword argument), its value and what is
    /// allowed; `base` is the configuration of the evaluations.
    pub fn errors(&self, base: &Config, name: &dyn Fn(&str) -> String) -> Vec<String> {
        let mut errors = Vec::new();
        let mut above_zero = |key: &str, v: f64, unit: &str, max: Option<f64>| {
            let ok = v.is_finite() && v > 0.0 && max.is_none_or(|m| v < m);
            if !ok {
                errors.push(format!(
                    "{} = {v}: allowed {}{unit}",
                    name(key),
                    match max {
                        Some(m) => format!("above 0 and below {m}"),
                        None => "a finite value above 0".into(),
                    }
                ));
            }
        };
        match self.modulus {
            Some(ModulusTarget::Initial(v)) => {
                above_zero("target_initial_modulus_mpa", v, " MPa", None)
            }
            Some(ModulusTarget::E50(v)) => above_zero("target_e50_mpa", v, " MPa", None),
            None => {}
        }
        match self.peak {
            Some(PeakTarget::QPeak(v)) => above_zero("target_q_peak_kpa", v, " kPa", None),
            Some(PeakTarget::Phi(v)) => above_zero("target_phi_deg", v, "°", Some(90.0)),
            None => {}
        }
        above_zero("tolerance", self.tolerance, " (relative)", Some(1.0));
        let final_strain = base.test.final_axial_strain;
        let m = self.modulus_strain;
        let short_runs = self.modulus.is_some() || self.curve.is_some();
        if short_runs && !(m.is_finite() && m > 0.0 && m <= final_strain) {
            errors.push(format!(
                "{} = {m}: allowed above 0 and at most the evaluations' test.final_axial_strain \
                 ({final_strain})",
                name("modulus_strain")
            ));
        }
        if self.max_evaluations == 0 {
            errors.push(format!(
                "{} = 0: allowed 1 or more (evaluations per search)",
                name("max_evaluations")
            ));
        }
        if self.modulus.is_none() && self.peak.is_none() && self.curve.is_none() {
            errors.push(format!(
                "nothing to calibrate: give a modulus target ({} or {}), a peak target ({} or \
                 {}), or a measured curve ({})",
                name("target_initial_modulus_mpa"),
                name("target_e50_mpa"),
                name("target_q_peak_kpa"),
                name("target_phi_deg"),
                name("curve")
            ));
        }
        if let Some(e) = self
            .threads
            .and_then(|n| crate::check::threads_error(n, &name("threads"), true))
        {
            errors.push(e);
        }
        match base.contact.stiffness() {
            config::ContactStiffness::Direct { .. } => {}
            config::ContactStiffness::Deformability { .. } => errors.push(
                "calibrate searches kn = ks: give contact.kn_n_per_m, not the deformability \
                 method"
                    .into(),
            ),
            config::ContactStiffness::HertzMindlin { .. } => errors.push(
                "calibrate searches the linear model's kn = ks: contact.model = \
                 \"hertz-mindlin\" has no kn to search (its stiffness is the grains' \
                 shear_modulus_mpa)"
                    .into(),
            ),
        }
        errors
    }
}

/// A calibration's outcome, as written into its folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibrated {
    /// kn = ks found, N/m.
    pub kn: f64,
    /// Friction found.
    pub mu: f64,
    /// Whether every search reached the tolerance.
    pub converged: bool,
    /// RMS misfit to the measured curve, if one was given.
    pub misfit: Option<f64>,
    /// `calibrated.toml`: the base configuration with kn, ks and μ set.
    pub config: PathBuf,
}

/// Checks a calibration's settings and reads its measured curve, before
/// any work: all the errors at once.
pub fn check_calibration(
    base: &Config,
    o: &CalibrateOptions,
    name: &dyn Fn(&str) -> String,
) -> Result<Option<Vec<(f64, f64)>>> {
    let mut errors = o.errors(base, name);
    let curve = match &o.curve {
        Some(p) => match super::collect::read_measured(p) {
            Ok(c) => Some(c),
            Err(e) => {
                errors.push(format!("{} = {}: {e:#}", name("curve"), p.display()));
                None
            }
        },
        None => None,
    };
    if !errors.is_empty() {
        bail!("calibration:\n{}", errors.join("\n"));
    }
    Ok(curve)
}

/// `triax calibrate`.
pub fn command(a: CalibrateArgs) -> Result<()> {
    crate::signals::install()?;
    let base = config::load(a.config.as_deref(), &a.sets)
        .map_err(|e| anyhow!("invalid configuration:\n{e}"))?;
    let c = calibrate_config(base, &a.options, &flag, crate::signals::flag())?;
    if !c.converged {
        eprintln!(
            "warning: calibration did not reach the tolerance {} in {} evaluations per search; \
             the best evaluation is kept (see calibration.json)",
            a.options.tolerance, a.options.max_evaluations
        );
    }
    eprintln!(
        "calibrated: kn = ks = {:.4e} N/m, friction = {:.4}: {}",
        c.kn,
        c.mu,
        c.config.display()
    );
    Ok(())
}

/// Calibrates `base` as `triax calibrate` does, into `o.out` (locked while
/// it runs): `calibrated.toml`, `calibration.json` and the evaluations'
/// folders. Bad settings are refused before any work, each named by `name`.
/// Evaluations already finished in the folder with the same configuration
/// are read back, one stopped earlier resumes; `stop` set by the caller
/// stops the running evaluation with a checkpoint (an error for which
/// [`crate::api::is_interruption`] is true; the same call again continues).
pub fn calibrate_config(
    base: Config,
    o: &CalibrateOptions,
    name: &dyn Fn(&str) -> String,
    stop: &AtomicBool,
) -> Result<Calibrated> {
    let curve = check_calibration(&base, o, name)?;
    let config::ContactStiffness::Direct {
        kn_n_per_m: kn0, ..
    } = base.contact.stiffness()
    else {
        unreachable!("refused by CalibrateOptions::errors");
    };
    std::fs::create_dir_all(&o.out)
        .with_context(|| format!("cannot create {}", o.out.display()))?;
    // One process writes a calibration folder (each evaluation's folder is
    // locked by its run as well).
    let _lock = crate::outdir::lock(&o.out)?;
    let settings = Settings {
        modulus: o.modulus,
        peak: o.peak,
        curve,
        kn0,
        mu0: base.contact.friction.max(1e-3),
        tolerance: o.tolerance,
        max_evaluations: o.max_evaluations,
        refine_steps: o.refine_steps,
    };
    let mut ev = RunEvaluator {
        peak_stress: o.peak_stress,
        base: base.clone(),
        out: o.out.clone(),
        threads: o.threads,
        modulus_strain: o.modulus_strain,
        count: 0,
        stop,
    };
    let cal = calibrate(&mut ev, &settings)?;
    let calibrated = with_stiffness_and_friction(&base, cal.kn, cal.mu);
    let path = o.out.join("calibrated.toml");
    let header = format!(
        "# Calibrated by `triax calibrate`{}: kn = ks = {:e} N/m, friction = {} \
         ({} evaluations; targets: modulus {:?}, peak {:?} as `{}`{}).\n",
        if cal.converged {
            ""
        } else {
            " (NOT CONVERGED: the best evaluation is kept)"
        },
        cal.kn,
        cal.mu,
        cal.log.len(),
        settings.modulus,
        settings.peak,
        o.peak_stress.keys().0,
        cal.misfit
            .map_or(String::new(), |m| format!(", curve misfit {m:.4}"))
    );
    std::fs::write(&path, header + &calibrated.to_toml())
        .with_context(|| format!("cannot write {}", path.display()))?;
    let log_path = o.out.join("calibration.json");
    std::fs::write(
        &log_path,
        serde_json::to_string_pretty(&json!({
            "kn_n_per_m": cal.kn, "ks_n_per_m": cal.kn, "friction": cal.mu,
            "misfit": cal.misfit, "tolerance": o.tolerance, "converged": cal.converged,
            "peak_stress": o.peak_stress.keys().0,
            "evaluations": cal.log,
        }))? + "\n",
    )
    .with_context(|| format!("cannot write {}", log_path.display()))?;
    Ok(Calibrated {
        kn: cal.kn,
        mu: cal.mu,
        converged: cal.converged,
        misfit: cal.misfit,
        config: path,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_is_read_in_the_chosen_measurement() {
        let summary = TestSummary {
            initial_modulus_mpa: Some(90.0),
            e50_mpa: Some(80.0),
            q_peak_kpa: Some(350.0),
            friction_angle_deg: Some(28.8),
            q_peak_platen_kpa: Some(437.6),
            friction_angle_platen_deg: Some(36.4),
            ..TestSummary::default()
        };
        let t = evaluation_of(&summary, PeakStress::Tensor, Vec::new());
        assert_eq!((t.q_peak_kpa, t.phi_deg), (Some(350.0), Some(28.8)));
        let p = evaluation_of(&summary, PeakStress::Platens, Vec::new());
        assert_eq!((p.q_peak_kpa, p.phi_deg), (Some(437.6), Some(36.4)));
        assert_eq!((p.initial_modulus_mpa, p.e50_mpa), (Some(90.0), Some(80.0)));
    }

    /// A packing whose modulus is proportional to kn^0.9 and whose q_peak
    /// grows as μ^0.6, curve linear then flat.
    struct Fake {
        calls: usize,
    }

    impl Evaluator for Fake {
        fn evaluate(&mut self, kn: f64, mu: f64, _phase: Phase) -> Result<Evaluation> {
            self.calls += 1;
            let e = 80.0 * (kn / 1e6).powf(0.9);
            let q = 300.0 * (mu / 0.5).powf(0.6);
            let curve: Vec<(f64, f64)> = (0..=60)
                .map(|i| {
                    let eps = i as f64 * 1e-3;
                    (eps, (e * 1e3 * eps).min(q))
                })
                .collect();
            Ok(Evaluation {
                initial_modulus_mpa: Some(e),
                e50_mpa: Some(0.8 * e),
                q_peak_kpa: Some(q),
                phi_deg: Some(((q / (q + 200.0)).asin()).to_degrees()),
                curve,
            })
        }
    }

    fn settings() -> Settings {
        Settings {
            modulus: Some(ModulusTarget::Initial(40.0)),
            peak: Some(PeakTarget::QPeak(435.0)),
            curve: None,
            kn0: 1e6,
            mu0: 0.5,
            tolerance: 0.01,
            max_evaluations: 12,
            refine_steps: 0,
        }
    }

    #[test]
    fn finds_kn_then_mu_of_the_fake_packing() {
        let mut f = Fake { calls: 0 };
        let c = calibrate(&mut f, &settings()).unwrap();
        let e = 80.0 * (c.kn / 1e6).powf(0.9);
        let q = 300.0 * (c.mu / 0.5).powf(0.6);
        assert!((e / 40.0 - 1.0).abs() < 0.01, "E = {e}");
        assert!((q / 435.0 - 1.0).abs() < 0.01, "q = {q}");
        assert!(f.calls < 12, "{} evaluations", f.calls);
    }

    #[test]
    fn a_phi_target_and_e50_work_too() {
        let mut f = Fake { calls: 0 };
        let s = Settings {
            modulus: Some(ModulusTarget::E50(100.0)),
            peak: Some(PeakTarget::Phi(30.0)),
            ..settings()
        };
        let c = calibrate(&mut f, &s).unwrap();
        let ev = f.evaluate(c.kn, c.mu, Phase::Peak).unwrap();
        assert!((ev.e50_mpa.unwrap() / 100.0 - 1.0).abs() < 0.01);
        assert!((ev.phi_deg.unwrap() - 30.0).abs() < 0.3);
    }

    #[test]
    fn a_measured_curve_gives_targets_and_a_small_misfit() {
        let mut f = Fake { calls: 0 };
        let truth = f.evaluate(2.0e6, 0.9, Phase::Peak).unwrap().curve;
        let s = Settings {
            modulus: None,
            peak: None,
            curve: Some(truth),
            refine_steps: 6,
            ..settings()
        };
        let c = calibrate(&mut f, &s).unwrap();
        assert!((c.kn / 2.0e6 - 1.0).abs() < 0.03, "kn = {}", c.kn);
        assert!((c.mu / 0.9 - 1.0).abs() < 0.1, "mu = {}", c.mu);
        assert!(c.misfit.unwrap() < 0.02, "misfit {:?}", c.misfit);
    }

    #[test]
    fn the_search_brackets_and_bisects_a_flat_start() {
        // f(x) = x³ − 8: the secant from a poor slope guess must still converge.
        let lim = SearchLimits {
            tol: 1e-6,
            max_evaluations: 60,
            bounds: (-10.0, 10.0),
            max_step: 5.0,
        };
        let r = solve_increasing(|x| Ok(x * x * x - 8.0), 0.5, 0.01, lim).unwrap();
        assert!(r.converged);
        assert!(
            (r.x - 2.0).abs() < 1e-6,
            "x = {}, {} steps",
            r.x,
            r.history.len()
        );
    }

    #[test]
    fn an_unreachable_target_stops_at_the_bound_not_converged() {
        let lim = SearchLimits {
            tol: 1e-3,
            max_evaluations: 20,
            bounds: (0.0, 1.0),
            max_step: 0.5,
        };
        // Flat response (noise-free but insensitive): never reaches 0.
        let r = solve_increasing(|x| Ok(-1.0 + 0.01 * x), 0.2, 1.0, lim).unwrap();
        assert!(!r.converged);
        assert!(r.history.iter().all(|s| (0.0..=1.0).contains(&s.x)));
        assert!(r.history.len() < 20, "stops once pinned at the bound");
    }
}
