//! Generation of a specimen in the rigid mould (SPEC §3).
//!
//! The solid volume (1 − n)·V fixes the particle set (sampled from the
//! gradation). The grains are placed without overlap at a reduced size,
//! their radii grown to full size in a fixed mould (a cylinder, or a square
//! box, closed by two platens), and the assembly cycled (local damping) to
//! static equilibrium. Because the mould does not move, the porosity at full
//! size is the target by construction (less the small overlap volume, which
//! is reported).
//!
//! Whether that assembly carries load depends on the friction used while it
//! is built: frictionless spheres jam only near n ≈ 0.36 in bulk, so at
//! n = 0.38 a frictionless packing may float. As PFC users do, the
//! generation friction is the knob; `auto` finds it by bisection so that the
//! isotropic stress at equilibrium lies in a window around a small target
//! stress. The stress is then brought into the window, where needed, by a
//! common factor on the radii (porosity within ±[`RADIUS_ADJUST_POROSITY`] of
//! the target) and by lowering the friction in place.
//!
//! Near a wall the grains cannot pack as densely as in bulk, so in a mould
//! small for its grains even frictionless spheres jam *looser* than the
//! target (the default 8 mm specimen at n ≈ 0.406 in 70 × 140 mm): no
//! friction can help, and the target forces overlaps. The packing is then
//! handed over at the target, the porosity at which the grains jam is
//! measured by unloading probes (`jamming_probe`) and a warning says so
//! with the numbers (see `docs/validation.md`, "Specimen generation", for
//! the densification protocols measured against this default).

use super::gradation::{sample_diameters, Gradation, SampleError};
use super::mould::{Mould, MouldShape};
use super::stats::GradingStats;
use crate::material::{ContactProps, MaterialTable};
use crate::measure::{contact_stats, mean_grain_radius};
use crate::particles::{Family, Particles};
use crate::world::{Settings, StepError, World};
use glam::DVec3;
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Friction used while the specimen is built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum GenerationFriction {
    /// Found by bisection (see the module doc).
    Auto,
    /// Given.
    Fixed(f64),
}

/// What to generate and how.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GenerationSpec {
    /// Mould inner diameter (m); for a square box mould, its side.
    pub diameter: f64,
    /// Shape of the mould (a cylinder unless said otherwise).
    #[serde(default)]
    pub mould: MouldShape,
    /// Mould height (m).
    pub height: f64,
    /// Target porosity. Unused when `porosity_above_jamming` is given.
    pub porosity: f64,
    /// Instead of `porosity`: the target as the gradation's own jamming
    /// porosity in this mould plus this difference Δn (negative: denser
    /// than jamming). The jamming porosity is measured first
    /// ([`jamming_porosity`]), so that specimens of different gradations
    /// can be made at the same state relative to their own packing limit.
    #[serde(default)]
    pub porosity_above_jamming: Option<f64>,
    /// Gradation by volume.
    pub gradation: Gradation,
    /// Grain density (kg/m³).
    pub density: f64,
    /// Seed of the sampling and placement.
    pub seed: u64,
    /// Grain–grain normal and shear stiffness (N/m) (the test's, so overlaps match).
    pub grain_kn: f64,
    /// Grain–grain shear stiffness (N/m).
    pub grain_ks: f64,
    /// Grain–mould and grain–platen normal stiffness (N/m).
    pub wall_kn: f64,
    /// Friction during generation.
    pub friction: GenerationFriction,
    /// Small isotropic stress the packing should carry at the end (Pa).
    pub target_stress: f64,
    /// Unbalanced-force ratio that ends the cycling.
    pub unbalanced_ratio: f64,
    /// Step cap of the whole generation (reported if hit).
    pub max_steps: u64,
    /// Time-step safety factor.
    pub time_step_safety: f64,
    /// Worker threads (0 = all).
    pub threads: usize,
}

/// A generated packing: grain centres and radii (m), in the mould frame
/// (axis through (0, 0), bottom platen at z = 0).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Packing {
    /// Centres (m).
    pub pos: Vec<DVec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
}

/// One friction trial of the bisection.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FrictionTrial {
    /// Friction of the grains at the end of the trial: the growth friction,
    /// or [`HOLD_FRICTION`] where that held creeping frictionless grains.
    pub friction: f64,
    /// Mean isotropic stress at the end of the trial (Pa).
    pub stress: f64,
    /// Steps the trial took.
    pub steps: u64,
    /// Whether it ended in equilibrium (unbalanced ratio below threshold).
    pub converged: bool,
    /// Mean overlap / mean radius at the end of the trial.
    pub mean_overlap_ratio: f64,
}

/// One point of the unloading probe: the grains shrunk by a common factor
/// and cycled to rest in the mould.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProbePoint {
    /// Factor on every radius.
    pub scale: f64,
    /// Porosity of the shrunk set in the mould, 1 − V_solid(scale)/V_mould.
    pub porosity: f64,
    /// Mean isotropic stress on the mould and platens at rest (Pa).
    pub stress: f64,
    /// Whether the packing came to rest (unbalanced ratio below the
    /// threshold); a probe that no longer carries load is stopped early.
    pub at_rest: bool,
    /// Grain–grain friction of the state.
    pub friction: f64,
}

/// The jamming porosity of frictionless grains in the mould, where it lies
/// above the target (measured by unloading probes, see the module doc).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JammingEstimate {
    /// Porosity at which the frictionless packing stops carrying load.
    pub porosity: f64,
    /// The packing at the target and the probes (in the order taken).
    pub points: Vec<ProbePoint>,
    /// Steps the probes took.
    pub steps: u64,
}

/// What the generation achieved.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GenerationReport {
    /// The porosity aimed at: the spec's, or the measured jamming
    /// porosity plus `porosity_above_jamming`.
    pub target_porosity: f64,
    /// Number of grains.
    pub n_particles: usize,
    /// Grading statistics of the set (by volume).
    pub grading: GradingStats,
    /// Porosity 1 − (V_solid − V_overlaps)/V_mould.
    pub porosity: f64,
    /// Mean overlap / mean radius.
    pub mean_overlap_ratio: f64,
    /// Largest overlap / mean radius.
    pub max_overlap_ratio: f64,
    /// Largest distance a grain sticks out of the mould (m; ≤ 0 when all
    /// lie wholly inside): a grain pressed into a wall or platen by its
    /// overlap with it.
    pub max_protrusion: f64,
    /// Mean isotropic stress on the mould and platens at the end (Pa).
    pub isotropic_stress: f64,
    /// Mould lateral stress (Pa).
    pub lateral_stress: f64,
    /// Platen stress (Pa).
    pub axial_stress: f64,
    /// Coordination number at the end.
    pub coordination: f64,
    /// Friction used for the final packing.
    pub friction: f64,
    /// Where even frictionless grains over-stress the packing at the target
    /// porosity (a mould small for its grains): the porosity at which they
    /// jam in this mould, measured by unloading the packing. With
    /// `porosity_above_jamming`, the measurement that set the target.
    /// `None` when the target is within reach (or friction was given and
    /// is not zero).
    pub jamming: Option<JammingEstimate>,
    /// Every trial of the bisection (one when the friction is fixed).
    pub trials: Vec<FrictionTrial>,
    /// Factor applied to the sampled diameters to make the solid volume exact.
    pub scale_factor: f64,
    /// Common factor on every radius applied after the growth to bring the
    /// stress into its window (1 when none was needed or possible; see
    /// [`RADIUS_ADJUST_POROSITY`]); the diameters reported include it.
    pub radius_adjustment: f64,
    /// The states the radius adjustment went through (empty when none).
    pub adjustment: Vec<ProbePoint>,
    /// Time step (s).
    pub dt: f64,
    /// Total steps over all trials.
    pub steps: u64,
    /// Whether the final packing reached equilibrium before the step cap.
    pub converged: bool,
    /// Unbalanced ratio at the end.
    pub unbalanced_ratio: f64,
    /// Warnings (mould small for the grains, step cap hit, ...).
    pub warnings: Vec<String>,
    /// Wall-clock time (s).
    pub wall_time_s: f64,
}

/// A generation failure.
#[derive(Debug, thiserror::Error)]
pub enum GenerationError {
    /// The gradation or the volume is unusable.
    #[error(transparent)]
    Sample(#[from] SampleError),
    /// A grain larger than the mould.
    #[error("the gradation's d_max = {d_max_mm} mm does not fit the {shape} mould ({width_mm} mm wide, {height_mm} mm high); allowed d_max < {limit_mm} mm")]
    TooLarge {
        /// Largest diameter (mm).
        d_max_mm: f64,
        /// The mould's shape.
        shape: &'static str,
        /// Mould diameter or box side (mm).
        width_mm: f64,
        /// Mould height (mm).
        height_mm: f64,
        /// Largest size allowed (mm).
        limit_mm: f64,
    },
    /// The grains could not be placed without overlap.
    #[error(
        "could not place {n} grains without overlap in the mould even at {factor:.2} of their size"
    )]
    Placement {
        /// Grain count.
        n: usize,
        /// Smallest size factor tried.
        factor: f64,
    },
    /// The target relative to jamming lies outside the porosities spheres
    /// can be packed at.
    #[error("frictionless grains of this gradation jam at porosity {jamming:.4} in this mould, so porosity_above_jamming = {above} asks for n = {target:.4}; allowed {lo} ≤ n ≤ {hi}")]
    RelativeTarget {
        /// The measured jamming porosity.
        jamming: f64,
        /// The difference asked for.
        above: f64,
        /// jamming + above.
        target: f64,
        /// Lowest porosity allowed.
        lo: f64,
        /// Highest porosity allowed.
        hi: f64,
    },
    /// Frictionless grains reached even the densest start of
    /// [`jamming_porosity`] without jamming.
    #[error("frictionless grains of this gradation reach porosity {porosity} in this mould without jamming: their jamming porosity cannot be measured")]
    NoJamming {
        /// The densest porosity tried.
        porosity: f64,
    },
    /// The dynamics failed.
    #[error(transparent)]
    Step(#[from] StepError),
}

/// The words of the warning for a target that frictionless grains cannot
/// reach in the mould.
const OUT_OF_REACH: &str = "is out of reach";

/// The porosities [`generate`] accepts, as a target relative to jamming
/// must also meet (spheres cannot be packed outside them).
pub const POROSITY_RANGE: (f64, f64) = (0.26, 0.60);

const GRAIN: u16 = 0;

impl GenerationSpec {
    /// The mould of this specification.
    pub fn mould(&self) -> Mould {
        Mould {
            shape: self.mould,
            width: self.diameter,
            height: self.height,
        }
    }
}

/// Generates the specimen. `progress` is called now and then with a line of text.
///
/// With `porosity_above_jamming` = Δn, the gradation's jamming porosity in
/// the mould is measured first ([`jamming_porosity`], its own sample of
/// grains), and the specimen is then generated at n_jam + Δn.
pub fn generate(
    spec: &GenerationSpec,
    progress: &mut dyn FnMut(&str),
) -> Result<(Packing, GenerationReport), GenerationError> {
    let Some(above) = spec.porosity_above_jamming else {
        return generate_at(spec, JAMMING_PROBES, progress);
    };
    let t0 = Instant::now();
    let jam = jamming_porosity(spec, progress)?;
    let target = jam.porosity + above;
    let (lo, hi) = POROSITY_RANGE;
    if !(lo..=hi).contains(&target) {
        return Err(GenerationError::RelativeTarget {
            jamming: jam.porosity,
            above,
            target,
            lo,
            hi,
        });
    }
    progress(&format!(
        "target porosity {target:.4} = jamming porosity {:.4} {} {:.4}",
        jam.porosity,
        if above < 0.0 { "-" } else { "+" },
        above.abs()
    ));
    let at = GenerationSpec {
        porosity: target,
        porosity_above_jamming: None,
        ..spec.clone()
    };
    let (packing, mut report) = generate_at(&at, JAMMING_PROBES, progress)?;
    if above < 0.0 {
        // Past jamming by request: the generation's own out-of-reach warning
        // and its advice (a looser target) do not apply. Its second
        // measurement of the jamming porosity is in the log; overlaps above
        // SPEC §3's limit are still said by the caller's checks.
        report.warnings.retain(|w| !w.contains(OUT_OF_REACH));
    }
    report.steps += jam.steps;
    report.jamming = Some(jam);
    report.wall_time_s = t0.elapsed().as_secs_f64();
    Ok((packing, report))
}

/// Porosities at which [`jamming_porosity`] first generates frictionless
/// grains, tried in turn until the grains are over-stressed there: denser
/// than any of the reference gradations jams in its mould (0.385–0.42 at
/// n = 0.38 in 70 × 140 mm), dense enough for polydisperse mixtures.
const JAMMING_STARTS: [f64; 3] = [0.36, 0.32, 0.28];

/// How far below the first estimate [`jamming_porosity`] starts again. The
/// probes extrapolate a stress that is straight in the solid fraction only
/// near jamming: from a start far below it they fall short (on 4 mm grains
/// in a 24 × 48 mm mould, frictionless, jamming near 0.428: 0.413 from a
/// start at 0.34, 0.424 from 0.38, 0.428 from 0.40 and 0.427 from 0.41),
/// so the second start lies 0.01 below an estimate that is itself low, in
/// the range where the estimate no longer depends on the start.
const JAMMING_RESTART_BELOW: f64 = 0.01;

/// Unloading probes of each start of [`jamming_porosity`].
const FAR_JAMMING_PROBES: usize = 5;

/// The porosity at which frictionless grains of the spec's gradation jam in
/// its mould: the grains (sampled for the start porosity, the spec's seed)
/// generated without friction at a porosity they cannot reach, then
/// unloaded by probes until the stress vanishes (see `jamming_probe`); and
/// again from a start just below that first estimate.
pub fn jamming_porosity(
    spec: &GenerationSpec,
    progress: &mut dyn FnMut(&str),
) -> Result<JammingEstimate, GenerationError> {
    let mut steps = 0;
    let mut from = |start: f64, progress: &mut dyn FnMut(&str)| {
        progress(&format!(
            "jamming porosity: frictionless grains generated at porosity {start:.4}"
        ));
        let at = GenerationSpec {
            porosity: start,
            porosity_above_jamming: None,
            friction: GenerationFriction::Fixed(0.0),
            ..spec.clone()
        };
        let (_, report) = generate_at(&at, FAR_JAMMING_PROBES, &mut |line: &str| {
            progress(&format!("  {line}"))
        })?;
        steps += report.steps;
        Ok::<_, GenerationError>(report.jamming)
    };
    let mut first = None;
    for &start in &JAMMING_STARTS {
        if let Some(jam) = from(start, progress)? {
            first = Some(jam);
            break;
        }
    }
    let first = first.ok_or(GenerationError::NoJamming {
        porosity: *JAMMING_STARTS.last().expect("a start"),
    })?;
    progress(&format!("  first estimate {:.4}", first.porosity));
    // Within reach from the second start (the first estimate too low by
    // less than the margin, or another arrangement): the first stands.
    let mut jam = from(first.porosity - JAMMING_RESTART_BELOW, progress)?.unwrap_or(first);
    jam.steps = steps;
    Ok(jam)
}

/// [`generate`] at `spec.porosity`, with `probes` unloading probes where the
/// target is out of reach.
fn generate_at(
    spec: &GenerationSpec,
    probes: usize,
    progress: &mut dyn FnMut(&str),
) -> Result<(Packing, GenerationReport), GenerationError> {
    let t0 = Instant::now();
    let mould = spec.mould();
    let volume = mould.volume();
    let d_max = spec.gradation.d_max();
    let limit = spec.diameter.min(spec.height) * 0.5;
    if d_max >= limit {
        return Err(GenerationError::TooLarge {
            d_max_mm: d_max * 1e3,
            shape: spec.mould.name(),
            width_mm: spec.diameter * 1e3,
            height_mm: spec.height * 1e3,
            limit_mm: limit * 1e3,
        });
    }
    let mut warnings = Vec::new();
    if spec.diameter / d_max < 6.0 {
        warnings.push(format!(
            "the mould is small for the grains: {}/d_max = {:.2} < 6 (the laboratory rule for triaxial specimens)",
            if spec.mould == MouldShape::Cylinder { "D" } else { "W" },
            spec.diameter / d_max
        ));
    }
    let set = sample_diameters(&spec.gradation, (1.0 - spec.porosity) * volume, spec.seed)?;
    let radii: Vec<f64> = set.diameters.iter().map(|d| 0.5 * d).collect();
    progress(&format!(
        "{} grains sampled (scale factor {:.5})",
        radii.len(),
        set.scale_factor
    ));
    let (start, factor) = place(&radii, &mould, spec.seed)?;
    progress(&format!("placed at {:.2} of full size", factor));

    let mut trials = Vec::new();
    let mut total_steps = 0;
    let (lo, hi) = (0.3 * spec.target_stress, 3.0 * spec.target_stress);
    let result;
    match spec.friction {
        GenerationFriction::Fixed(mu) => {
            let (w, t) = trial(spec, &radii, &start, factor, mu, progress)?;
            total_steps += t.steps;
            trials.push(t);
            result = Some((w, 0));
        }
        GenerationFriction::Auto => {
            // Bisection on μ in [0, 1]: too little friction floats, too much over-stresses.
            let (mut a, mut b) = (0.0f64, 1.0f64);
            let mut mu = 0.0;
            let mut best: Option<(f64, World, usize)> = None;
            for _ in 0..8 {
                let (w, t) = trial(spec, &radii, &start, factor, mu, progress)?;
                total_steps += t.steps;
                let s = t.stress;
                // Over-stressed, but the radius adjustment will unload it
                // within the porosity tolerance: the packing unloads when
                // shrunk by about 0.8 of its mean overlap ratio, a porosity
                // change of about 2.4·m·(1 − n) (with a margin).
                let adjustable = s > hi
                    && 2.4 * t.mean_overlap_ratio * (1.0 - spec.porosity)
                        < 0.7 * RADIUS_ADJUST_POROSITY;
                let score = if s < lo {
                    lo / s.max(1e-9)
                } else if s > hi && !adjustable {
                    s / hi
                } else {
                    1.0
                };
                // A packing not at rest (floating, coming apart) is kept only
                // when no trial came to rest.
                let score = if t.converged { score } else { 1e6 * score };
                let better = best.as_ref().is_none_or(|(sc, _, _)| score < *sc);
                trials.push(t);
                if better {
                    best = Some((score, w, trials.len() - 1));
                }
                // In a mould that is small for its grains even frictionless
                // spheres jam looser than the target (the wall layer is
                // loose): the packing is then over-stressed at μ = 0 and no
                // friction can help. Keep μ = 0 and report it.
                if score == 1.0 || (mu == 0.0 && s > hi) {
                    break;
                }
                if s < lo {
                    a = mu;
                } else {
                    b = mu;
                }
                mu = if trials.len() == 1 {
                    0.2
                } else {
                    0.5 * (a + b)
                };
                b = b.min(if trials.len() == 1 { 0.4 } else { b });
                if b - a < 0.01 {
                    break;
                }
            }
            result = best.map(|(_, w, k)| (w, k));
        }
    }
    let (mut w, kept) = result.expect("at least one trial");
    let last = trials[kept].clone();
    if !last.converged {
        warnings.push(format!(
            "generation hit its step cap ({} steps) before the unbalanced ratio fell below {:e}",
            spec.max_steps, spec.unbalanced_ratio
        ));
    }
    let solid: f64 = radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let at_target = |w: &World| ProbePoint {
        scale: 1.0,
        porosity: 1.0 - solid / volume,
        stress: mould.isotropic_stress(&w.walls),
        at_rest: last.converged,
        friction: last.friction,
    };
    let start = at_target(&w);
    // The state handed over: at the target porosity, unless the radius
    // adjustment brings the stress into its window within the tolerance.
    let mut state = Final::of(&w, &mould, solid, volume, 1.0, last.converged);
    let mut adjustment = Vec::new();
    let mut jamming = None;
    if !(lo..=hi).contains(&start.stress) {
        let (mut points, n) = adjust_radii(
            &mut w,
            spec,
            &radii,
            vec![start.clone()],
            (lo, hi),
            state.cs,
        )?;
        total_steps += n;
        let mut end = points.last().expect("the start point").clone();
        if end.stress > hi && end.friction > 0.0 {
            // Still over-stressed within the tolerance, with friction: the
            // grains jammed a little looser than the target. Lower their
            // friction where they are so that they slide into place.
            let n = relax_friction(&mut w, spec, &mut points, (lo, hi))?;
            total_steps += n;
            end = points.last().unwrap().clone();
            if end.stress < lo {
                // Slid too far: the radii grow back within the tolerance
                // (the states at the earlier friction no longer apply).
                let (more, n) =
                    adjust_radii(&mut w, spec, &radii, vec![end.clone()], (lo, hi), state.cs)?;
                total_steps += n;
                points.extend(more.into_iter().skip(1));
                end = points.last().unwrap().clone();
            }
        }
        if (lo..=hi).contains(&end.stress) {
            state = Final::of(&w, &mould, solid, volume, end.scale, end.at_rest);
            state.friction = end.friction;
            progress(&format!(
                "radii x {:.5}, friction {:.4}: porosity {:.4}, stress {:.2} kPa",
                end.scale,
                end.friction,
                state.porosity,
                end.stress * 1e-3
            ));
        } else if last.friction == 0.0 && end.stress > hi {
            // Out of reach: even frictionless grains are over-stressed
            // within the tolerance. Measure where they jam; hand over the
            // packing at the target.
            let probe = jamming_probe(
                &mut w,
                spec,
                &radii,
                &points,
                state.cs.mean_overlap_ratio,
                probes,
            )?;
            total_steps += probe.steps;
            progress(&format!(
                "frictionless grains jam at porosity {:.4} in this mould (target {})",
                probe.porosity, spec.porosity
            ));
            jamming = Some(probe);
        }
        adjustment = points;
    }
    let in_window = |p: f64| (lo..=hi).contains(&p);
    if jamming.is_none()
        && !state.at_rest
        && state.friction < HOLD_FRICTION
        && in_window((2.0 * state.lateral + state.axial) / 3.0)
    {
        // At the target stress but still creeping (frictionless grains near
        // jamming that never settle, see `trial`): a little friction holds
        // the arrangement where it is.
        set_grain_friction(&mut w, HOLD_FRICTION);
        let (n, at_rest) =
            cycle_to_rest(&mut w, &mould, spec.unbalanced_ratio, PROBE_MAX_STEPS, 0.0)?;
        total_steps += n;
        let held = ProbePoint {
            scale: state.scale,
            porosity: 1.0 - solid * state.scale.powi(3) / volume,
            stress: mould.isotropic_stress(&w.walls),
            at_rest,
            friction: HOLD_FRICTION,
        };
        progress(&format!(
            "held with friction {HOLD_FRICTION}: stress {:.2} kPa, {}",
            held.stress * 1e-3,
            if at_rest { "at rest" } else { "not at rest" }
        ));
        if in_window(held.stress) {
            state = Final::of(&w, &mould, solid, volume, held.scale, at_rest);
        }
        if adjustment.is_empty() {
            adjustment.push(start.clone());
        }
        adjustment.push(held);
    }
    let (lat, ax) = (state.lateral, state.axial);
    let iso = (2.0 * lat + ax) / 3.0;
    let cs = state.cs;
    if let Some(probe) = &jamming {
        let ratio = |x: f64| spec.diameter / x;
        let side = if spec.mould == MouldShape::Cylinder {
            "D"
        } else {
            "W"
        };
        warnings.push(format!(
            "the target porosity {} {OUT_OF_REACH} for {} in this {} mould {:.1} mm x {:.1} mm \
             ({side}/d_max = {:.2}, H/d_max = {:.2}, {side}/d50 = {:.2}): even frictionless grains \
             jam there at porosity {:.4} (measured by unloading the packing; no generation friction \
             can make a packing denser), so the target forces a mean overlap of {:.2}% of the mean \
             radius (max {:.2}%) and an isotropic stress of {:.1} kPa instead of {:.1} kPa; for a \
             packing at rest without these overlaps use specimen.porosity ≥ {:.3}, a wider mould \
             or smaller grains",
            spec.porosity,
            spec.gradation.describe(),
            spec.mould.name(),
            spec.diameter * 1e3,
            spec.height * 1e3,
            ratio(d_max),
            spec.height / d_max,
            ratio(spec.gradation.volume_quantile(0.5)),
            probe.porosity,
            100.0 * cs.mean_overlap_ratio,
            100.0 * cs.max_overlap_ratio,
            iso * 1e-3,
            spec.target_stress * 1e-3,
            (probe.porosity * 1e3).ceil() / 1e3,
        ));
    } else if !(lo..=hi).contains(&iso) {
        warnings.push(format!(
            "the isotropic stress after generation is {:.2} kPa, outside the window {:.2}–{:.2} kPa around the target {:.2} kPa",
            iso * 1e-3,
            lo * 1e-3,
            hi * 1e-3,
            spec.target_stress * 1e-3
        ));
    }
    let packing = state.packing;
    let porosity = state.porosity;
    let max_protrusion = packing
        .pos
        .iter()
        .zip(&packing.radius)
        .map(|(x, r)| mould.protrusion(*x, *r))
        .fold(f64::NEG_INFINITY, f64::max);
    let unbalanced_ratio = state.unbalanced_ratio;
    let dt = w.dt;
    let diameters: Vec<f64> = packing.radius.iter().map(|r| 2.0 * r).collect();
    let report = GenerationReport {
        target_porosity: spec.porosity,
        n_particles: radii.len(),
        grading: GradingStats::from_diameters(&diameters).expect("valid set"),
        porosity,
        mean_overlap_ratio: cs.mean_overlap_ratio,
        max_overlap_ratio: cs.max_overlap_ratio,
        max_protrusion,
        isotropic_stress: iso,
        lateral_stress: lat,
        axial_stress: ax,
        coordination: cs.coordination,
        friction: state.friction,
        jamming,
        trials,
        scale_factor: set.scale_factor,
        radius_adjustment: state.scale,
        adjustment,
        dt,
        steps: total_steps,
        converged: state.at_rest,
        unbalanced_ratio,
        warnings,
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((packing, report))
}

/// The state handed over: the packing and what is measured on it.
struct Final {
    packing: Packing,
    cs: crate::measure::ContactStats,
    porosity: f64,
    lateral: f64,
    axial: f64,
    unbalanced_ratio: f64,
    scale: f64,
    at_rest: bool,
    friction: f64,
}

impl Final {
    fn of(w: &World, mould: &Mould, solid: f64, volume: f64, scale: f64, at_rest: bool) -> Final {
        let cs = contact_stats(w);
        let (lateral, axial) = mould.stresses(&w.walls);
        Final {
            packing: Packing {
                pos: w.particles.pos.clone(),
                radius: w.particles.radius.clone(),
            },
            cs,
            porosity: 1.0 - (solid * scale.powi(3) - cs.overlap_volume) / volume,
            lateral,
            axial,
            unbalanced_ratio: w.unbalanced_ratio(),
            scale,
            at_rest,
            friction: w.materials.get(GRAIN, GRAIN).friction,
        }
    }
}

/// Largest change of the porosity (from the target) that the radius
/// adjustment may make: three quarters of the SPEC §3 tolerance (±0.002),
/// leaving room for the overlap volume.
pub const RADIUS_ADJUST_POROSITY: f64 = 0.0015;

/// Changes of the radii the adjustment may try.
const RADIUS_ADJUST_TRIES: usize = 6;

/// PFC's radius multiplication: brings the mean stress on the mould into
/// `window` by multiplying every radius by a common factor s, the porosity
/// staying within ±[`RADIUS_ADJUST_POROSITY`] of the target. Near jamming
/// the stress is close to linear in the solid fraction φ ∝ s³, so each new
/// s is the secant's (through the two loaded states nearest the window)
/// value for the target stress; from a single loaded state the first step
/// shrinks the radii by 0.4·(1 − σ_target/σ)·(mean overlap ratio) (a
/// frictionless packing unloads when shrunk by about 0.8 of its mean
/// overlap ratio, see [`jamming_probe`]), and none is tried when that rule
/// puts the target stress beyond three times the allowed shrink; a packing
/// that carries no load grows by a quarter of the allowed range at a time. After each change the
/// packing is cycled to rest in the fixed mould. Returns every state (the
/// given ones first — the last of them the current state —, then the new
/// ones) and the steps.
fn adjust_radii(
    w: &mut World,
    spec: &GenerationSpec,
    radii: &[f64],
    start: Vec<ProbePoint>,
    window: (f64, f64),
    cs: crate::measure::ContactStats,
) -> Result<(Vec<ProbePoint>, u64), GenerationError> {
    let mould = spec.mould();
    let solid_fraction = (1.0 - start[0].porosity) / start[0].scale.powi(3);
    let scale_at = |n: f64| ((1.0 - n) / solid_fraction).cbrt();
    let (s_min, s_max) = (
        scale_at(spec.porosity + RADIUS_ADJUST_POROSITY),
        scale_at(spec.porosity - RADIUS_ADJUST_POROSITY),
    );
    let floor = unloaded_stress(spec);
    let target = spec.target_stress;
    let mut points = start;
    let mut steps = 0;
    // A shrink that lets the packing collapse out of load (its grains
    // rearranged, growing them back does not reload it) is undone.
    let mut over = Overloaded(None);
    for _ in 0..RADIUS_ADJUST_TRIES {
        let mut cur = points.last().unwrap().clone();
        if (window.0..=window.1).contains(&cur.stress) {
            break;
        }
        if let Some(at) = over.keep_or_undo(w, &mut points, window.1, |at| at.scale > cur.scale) {
            cur = at;
        }
        let mut loaded: Vec<&ProbePoint> = points.iter().filter(|p| p.stress > floor).collect();
        // The two loaded states nearest the target stress.
        loaded.sort_by(|a, b| {
            (a.stress / target)
                .ln()
                .abs()
                .total_cmp(&(b.stress / target).ln().abs())
        });
        let s = if loaded.len() >= 2 {
            secant_scale(loaded[0], loaded[1], target)
        } else if cur.stress > window.1 {
            // Far out of reach (the target stress needs more than three
            // times the allowed shrink, by the same rule at 0.8): no try.
            let needed = 0.8 * (1.0 - target / cur.stress) * cs.mean_overlap_ratio;
            if needed > 3.0 * (1.0 - s_min) {
                break;
            }
            cur.scale * (1.0 - 0.4 * (1.0 - target / cur.stress) * cs.mean_overlap_ratio)
        } else {
            cur.scale + 0.25 * (s_max - 1.0)
        };
        // Near jamming the stress is far from straight in the scale (a
        // frictional packing that unloads collapses out of load): an
        // estimate outside the scales already found below and above the
        // window is replaced by their midpoint (in solid fraction).
        let below = points
            .iter()
            .filter(|p| p.stress < window.0)
            .map(|p| p.scale)
            .fold(f64::NEG_INFINITY, f64::max);
        let above = points
            .iter()
            .filter(|p| p.stress > window.1)
            .map(|p| p.scale)
            .fold(f64::INFINITY, f64::min);
        let s = if below.is_finite() && above.is_finite() && !(below < s && s < above) {
            (0.5 * (below.powi(3) + above.powi(3))).cbrt()
        } else {
            s
        };
        let s = s.clamp(s_min, s_max);
        if (s - cur.scale).abs() < 1e-12 {
            break; // at the edge of the allowed range
        }
        scale_radii(w, radii, s);
        // A packing that stops carrying load is not waited for.
        let (n, at_rest) = cycle_to_rest(w, &mould, spec.unbalanced_ratio, PROBE_MAX_STEPS, floor)?;
        steps += n;
        points.push(ProbePoint {
            scale: s,
            porosity: 1.0 - solid_fraction * s.powi(3),
            stress: mould.isotropic_stress(&w.walls),
            at_rest,
            friction: cur.friction,
        });
    }
    Ok((points, steps))
}

/// The last state of a packing found above the stress window, kept so that
/// a step that lets the packing collapse out of load can be undone.
struct Overloaded(Option<(World, ProbePoint)>);

impl Overloaded {
    /// With `cur` the last of `points` (the state of `w`): keeps it when
    /// its stress is above `hi`; otherwise, when a state is kept and
    /// `undo(kept)`, takes `w` back to it, appends it to `points` and
    /// returns it.
    fn keep_or_undo(
        &mut self,
        w: &mut World,
        points: &mut Vec<ProbePoint>,
        hi: f64,
        undo: impl Fn(&ProbePoint) -> bool,
    ) -> Option<ProbePoint> {
        let cur = points.last().expect("the current state");
        if cur.stress > hi {
            self.0 = Some((w.clone(), cur.clone()));
            return None;
        }
        let (saved, at) = self.0.as_ref().filter(|(_, at)| undo(at))?;
        *w = saved.clone();
        points.push(at.clone());
        Some(at.clone())
    }
}

/// Friction lowerings [`relax_friction`] may try.
const FRICTION_RELAX_TRIES: usize = 8;

/// Factor on the grain friction at each lowering.
const FRICTION_RELAX_FACTOR: f64 = 0.7;

/// Lowers the grain friction of an over-stressed packing in place (fixed
/// mould, radii unchanged) by [`FRICTION_RELAX_FACTOR`] at a time, cycling
/// to rest after each, until the stress is in `window` (or the tries are
/// spent). Frictional grains that jammed slightly looser than the mould
/// allows slide into a denser arrangement and unload: the porosity stays
/// where it is. A lowering that lets the packing collapse out of load
/// (below the window) is undone: the last over-stressed state is taken
/// back and the next friction is the geometric mean of the two. The states
/// are appended to `points` (whose last one is the current state); returns
/// the steps.
fn relax_friction(
    w: &mut World,
    spec: &GenerationSpec,
    points: &mut Vec<ProbePoint>,
    window: (f64, f64),
) -> Result<u64, GenerationError> {
    let mould = spec.mould();
    let floor = unloaded_stress(spec);
    let mut steps = 0;
    // The last over-stressed state and the highest friction that unloaded.
    let mut over = Overloaded(None);
    let mut unloaded_at: Option<f64> = None;
    for _ in 0..FRICTION_RELAX_TRIES {
        let cur = points.last().unwrap().clone();
        if (window.0..=window.1).contains(&cur.stress) {
            break;
        }
        if cur.stress < window.0 {
            unloaded_at = Some(cur.friction);
        }
        over.keep_or_undo(w, points, window.1, |_| true);
        let Some((_, at)) = &over.0 else {
            break;
        };
        let mu = match unloaded_at {
            Some(lo) => (lo * at.friction).sqrt(),
            None => at.friction * FRICTION_RELAX_FACTOR,
        };
        let cur = at.clone();
        set_grain_friction(w, mu);
        let (n, at_rest) = cycle_to_rest(w, &mould, spec.unbalanced_ratio, PROBE_MAX_STEPS, floor)?;
        steps += n;
        points.push(ProbePoint {
            stress: mould.isotropic_stress(&w.walls),
            at_rest,
            friction: mu,
            ..cur
        });
    }
    Ok(steps)
}

/// Number of unloading probes of `jamming_probe` in a generation whose
/// target is out of reach.
const JAMMING_PROBES: usize = 2;

/// A probe only measures a stress: it counts as at rest at this factor on
/// the generation's unbalanced-ratio threshold (on the 4 mm specimen the
/// probes' stresses then differ by under 2% from full rest, at half the
/// steps).
const PROBE_REST_FACTOR: f64 = 3.0;

/// Steps a probe may take to come to rest.
const PROBE_MAX_STEPS: u64 = 20_000;

/// The porosity at which the frictionless packing `w` (at the target
/// porosity, over-stressed: `at_target` = (nominal porosity, isotropic
/// stress)) stops carrying load in its mould.
///
/// Every radius is multiplied by a common factor s < 1, the packing cycled to
/// rest in the fixed mould (or until it no longer carries load) and its
/// stress measured. A frictionless linear-spring packing near jamming
/// carries a stress roughly proportional to its distance from the jamming
/// solid fraction, so the zero of the straight line through the two loaded
/// points nearest jamming estimates it; the next probe is taken between that
/// estimate and the last loaded point, and a probe that no longer carries
/// load bounds the estimate. The first probe shrinks the radii by 0.4 of the
/// mean overlap ratio (a packing shrunk by about 0.8 of it unloads: the
/// overlaps open and the grains relax). Two probes give the jamming
/// porosity within about 0.001: on the default 8 mm specimen they give
/// 0.4056, a third 0.4059, and a scan in steps of 0.2% of the radius finds
/// the stress down to 10 kPa at 0.4057. `w` is left shrunk.
fn jamming_probe(
    w: &mut World,
    spec: &GenerationSpec,
    radii: &[f64],
    known: &[ProbePoint],
    mean_overlap_ratio: f64,
    probes: usize,
) -> Result<JammingEstimate, GenerationError> {
    let mould = spec.mould();
    let solid_fraction = 1.0 - known[0].porosity;
    let porosity_at = |s: f64| 1.0 - solid_fraction * s.powi(3);
    // "Carries no load": well below the target stress.
    let floor = unloaded_stress(spec);
    let mut points = known.to_vec();
    let mut steps = 0;
    let s_known = known.iter().map(|p| p.scale).fold(1.0, f64::min);
    let mut s = s_known.min(1.0 - 0.4 * mean_overlap_ratio);
    let mut estimate = None;
    for _ in 0..probes {
        scale_radii(w, radii, s);
        let (n, at_rest) = cycle_to_rest(
            w,
            &mould,
            PROBE_REST_FACTOR * spec.unbalanced_ratio,
            PROBE_MAX_STEPS,
            floor,
        )?;
        steps += n;
        points.push(ProbePoint {
            scale: s,
            porosity: porosity_at(s),
            stress: mould.isotropic_stress(&w.walls),
            at_rest,
            friction: w.materials.get(GRAIN, GRAIN).friction,
        });
        // The two loaded points of smallest scale, and the largest unloaded scale below them.
        let mut loaded: Vec<&ProbePoint> = points.iter().filter(|p| p.stress > floor).collect();
        loaded.sort_by(|a, b| a.scale.total_cmp(&b.scale));
        let s_loaded = loaded[0].scale;
        let s_unloaded = points
            .iter()
            .filter(|p| p.stress <= floor && p.scale < s_loaded)
            .map(|p| p.scale)
            .fold(0.0f64, f64::max);
        let s_jam = if loaded.len() >= 2 {
            secant_scale(loaded[0], loaded[1], 0.0).clamp(s_unloaded, s_loaded)
        } else {
            0.5 * (s_unloaded + s_loaded)
        };
        estimate = Some(s_jam);
        s = if s_unloaded > 0.0 && loaded.len() < 2 {
            0.5 * (s_unloaded + s_loaded)
        } else {
            s_jam + 0.25 * (s_loaded - s_jam)
        };
    }
    let s_jam = estimate.expect("at least one probe");
    Ok(JammingEstimate {
        porosity: porosity_at(s_jam),
        points,
        steps,
    })
}

/// Below this mean stress on the mould a packing "carries no load": a
/// tenth of the generation's target stress.
fn unloaded_stress(spec: &GenerationSpec) -> f64 {
    0.1 * spec.target_stress
}

/// The radius factor at which the stress is `target` on the straight line
/// through the states `a` and `b`, stress taken as linear in the solid
/// fraction φ ∝ s³ (as it is near jamming).
fn secant_scale(a: &ProbePoint, b: &ProbePoint, target: f64) -> f64 {
    let (fa, fb) = (a.scale.powi(3), b.scale.powi(3));
    let f = fa + (target - a.stress) * (fb - fa) / (b.stress - a.stress);
    f.max(0.0).cbrt()
}

/// Every radius set to its full size `radii` times `s`.
fn scale_radii(w: &mut World, radii: &[f64], s: f64) {
    for (r, &full) in w.particles.radius.iter_mut().zip(radii) {
        *r = full * s;
    }
    w.invalidate();
}

/// The grains' friction against each other set to `mu`, in place.
fn set_grain_friction(w: &mut World, mu: f64) {
    let props = *w.materials.get(GRAIN, GRAIN);
    w.materials.set(
        GRAIN,
        GRAIN,
        ContactProps {
            friction: mu,
            ..props
        },
    );
    w.invalidate();
}

/// Cycles `w` until its unbalanced ratio falls below `threshold` (checked
/// every 200 steps), at most `max_steps`, or — when `floor` > 0 — until the
/// mean stress on the mould falls below `floor` (the packing no longer
/// carries load and will not come to rest under it). Returns the steps and
/// whether it came to rest.
fn cycle_to_rest(
    w: &mut World,
    mould: &Mould,
    threshold: f64,
    max_steps: u64,
    floor: f64,
) -> Result<(u64, bool), StepError> {
    let check = 200u64;
    let mut steps = 0;
    while steps < max_steps {
        w.run(check)?;
        steps += check;
        if w.unbalanced_ratio() < threshold {
            return Ok((steps, true));
        }
        if floor > 0.0 && mould.isotropic_stress(&w.walls) < floor {
            return Ok((steps, false));
        }
    }
    Ok((steps, false))
}

/// Random sequential placement without overlap at a reduced size factor,
/// largest grains first. Returns the centres (in the order of `radii`) and the factor.
fn place(radii: &[f64], mould: &Mould, seed: u64) -> Result<(Vec<DVec3>, f64), GenerationError> {
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let mut factor = 0.8;
    while factor > 0.3 {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
        let cell = 2.0 * r_max * factor;
        let half = 0.5 * mould.width;
        let dims = [
            (2.0 * half / cell).ceil() as usize + 1,
            (2.0 * half / cell).ceil() as usize + 1,
            (mould.height / cell).ceil() as usize + 1,
        ];
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let cell_of = |x: DVec3| -> [usize; 3] {
            [
                (((x.x + half) / cell) as usize).min(dims[0] - 1),
                (((x.y + half) / cell) as usize).min(dims[1] - 1),
                ((x.z / cell) as usize).min(dims[2] - 1),
            ]
        };
        let mut pos = vec![DVec3::ZERO; radii.len()];
        let mut ok = true;
        'grains: for &g in &order {
            let r = radii[g] * factor;
            for _ in 0..2000 {
                let u = [uniform(&mut rng), uniform(&mut rng), uniform(&mut rng)];
                let x = mould.point_inside(r, u);
                let c = cell_of(x);
                let mut clear = true;
                'search: for cz in c[2].saturating_sub(1)..=(c[2] + 1).min(dims[2] - 1) {
                    for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(dims[1] - 1) {
                        for cx in c[0].saturating_sub(1)..=(c[0] + 1).min(dims[0] - 1) {
                            for &o in &cells[(cz * dims[1] + cy) * dims[0] + cx] {
                                let ro = radii[o as usize] * factor;
                                if (pos[o as usize] - x).length_squared() < (r + ro) * (r + ro) {
                                    clear = false;
                                    break 'search;
                                }
                            }
                        }
                    }
                }
                if clear {
                    pos[g] = x;
                    cells[(c[2] * dims[1] + c[1]) * dims[0] + c[0]].push(g as u32);
                    continue 'grains;
                }
            }
            ok = false;
            break;
        }
        if ok {
            return Ok((pos, factor));
        }
        factor *= 0.9;
    }
    Err(GenerationError::Placement {
        n: radii.len(),
        factor,
    })
}

fn uniform(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The mould world: grains at their reduced size (full mass), a cylinder and two platens.
fn mould_world(
    spec: &GenerationSpec,
    start: &[DVec3],
    radii_full: &[f64],
    factor: f64,
    mu: f64,
) -> World {
    let mut p = Particles::default();
    for (x, &r) in start.iter().zip(radii_full) {
        let k = p.add(*x, r, spec.density, GRAIN, Family::Grain);
        p.radius[k] = r * factor;
    }
    let grain = ContactProps::linear(spec.grain_kn, spec.grain_ks, mu).with_damping(0.2, 0.2);
    let wall = vec![ContactProps::linear(spec.wall_kn, spec.wall_kn, 0.0).with_damping(0.2, 0.2)];
    let r_mean = mean_grain_radius(&p) / factor;
    let settings = Settings {
        skin: 0.1 * r_mean,
        local_damping: vec![0.7],
        ..Settings::default()
    };
    let mut w = World::new(p, MaterialTable::new(1, grain), settings, 1.0);
    w.walls = spec.mould().walls(&wall);
    w.set_threads(spec.threads);
    w
}

/// Time step of the generation: `GENERATION_SAFETY` times the critical step
/// sqrt(m_min / (12·k_max)) of the lightest grain with twelve contacts at
/// the larger stiffness. The generation only has to be stable, not measured,
/// so it uses a larger fraction than a test (still a factor 4 inside the
/// leapfrog limit 2/ω).
fn generation_dt(spec: &GenerationSpec, w: &World) -> f64 {
    let m_min = w
        .particles
        .mass
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let k = spec.grain_kn.max(spec.grain_ks).max(spec.wall_kn);
    GENERATION_SAFETY.min(2.5 * spec.time_step_safety) * (m_min / (12.0 * k)).sqrt()
}

/// Time-step fraction used while generating (see [`generation_dt`]).
pub const GENERATION_SAFETY: f64 = 0.5;

/// Friction that holds frictionless grains that keep creeping at the target
/// stress without coming to rest (in a trial, or in the final state).
pub const HOLD_FRICTION: f64 = 0.1;

/// Grows the radii to full size and cycles to equilibrium with friction `mu`
/// (raised to [`HOLD_FRICTION`] if frictionless grains creep down to the
/// target stress).
fn trial(
    spec: &GenerationSpec,
    radii: &[f64],
    start: &[DVec3],
    factor: f64,
    mu: f64,
    progress: &mut dyn FnMut(&str),
) -> Result<(World, FrictionTrial), GenerationError> {
    // `start` is in sampling order; radii in the same order.
    let mut w = mould_world(spec, start, radii, factor, mu);
    w.dt = generation_dt(spec, &w);
    let mould = spec.mould();
    // Growth: 50 increments; each followed by enough steps for a grain to
    // move through its new overlap (a few contact periods).
    // (Slower growth — 100 × 200 or 200 × 400 steps — was tried on the
    // 8 mm specimen: it does not lower the stress at which frictionless
    // spheres jam in the mould, so the faster schedule is kept.)
    let increments: u64 = 50;
    let steps_per: u64 = 40;
    for k in 1..=increments {
        let s = factor + (1.0 - factor) * k as f64 / increments as f64;
        scale_radii(&mut w, radii, s);
        w.run(steps_per)?;
    }
    let mut steps = increments * steps_per;
    let mut converged = false;
    let check = 200u64;
    let mut friction = mu;
    while steps < spec.max_steps {
        w.run(check)?;
        steps += check;
        let ub = w.unbalanced_ratio();
        let iso = mould.isotropic_stress(&w.walls);
        if ub < spec.unbalanced_ratio && iso > 0.0 {
            converged = true;
            break;
        }
        // A packing that floats never reaches equilibrium under load: stop early.
        let cs = contact_stats(&w);
        if steps > 20 * check && cs.coordination < 1.0 {
            break;
        }
        // Frictionless grains creeping down to the target stress with their
        // contact network intact (see below): a little friction holds them
        // there. (A packing that is coming apart loses its contacts first.)
        if friction == 0.0
            && cs.coordination >= 4.0
            && (0.3 * spec.target_stress..=spec.target_stress).contains(&iso)
        {
            friction = HOLD_FRICTION;
            set_grain_friction(&mut w, friction);
            progress(&format!(
                "friction 0: the grains crept down to {:.2} kPa (coordination {:.2}); held with friction {friction}",
                iso * 1e-3,
                cs.coordination
            ));
        }
        // Nor does one that has unloaded. Frictionless grains of some
        // mixtures (90% 4 mm + 10% 10 mm in 70 × 140 mm) keep creeping into a
        // denser arrangement at fixed volume, their stress falling from MPa
        // through the target window and on, with the unbalanced ratio stuck
        // near 2e-2 (grains near jamming with one or two weak contacts), for
        // tens of thousands of steps: they are held at the target above;
        // frictionless grains below the window count as floating.
        if friction == 0.0 && steps > 20 * check && iso < 0.3 * spec.target_stress {
            break;
        }
    }
    let iso = mould.isotropic_stress(&w.walls);
    progress(&format!(
        "friction {mu:.3}: stress {:.2} kPa after {steps} steps ({})",
        iso * 1e-3,
        if converged {
            "equilibrium"
        } else {
            "not converged"
        }
    ));
    let mean_overlap_ratio = contact_stats(&w).mean_overlap_ratio;
    Ok((
        w,
        FrictionTrial {
            friction,
            stress: iso,
            steps,
            converged,
            mean_overlap_ratio,
        },
    ))
}
