//! `summary.json` of one test (SPEC §5.4, §8.1): the results of the shear
//! stage, the state at the end of consolidation, and how the run went (stage
//! log, step timers, derived quantities, generation report, warnings).

use anyhow::{Context, Result};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use triax_core::analysis::{
    analyse_test, quasi_static, AnalysisOptions, QuasiStatic, Series, ShearStresses, TestAnalysis,
};
use triax_core::particles::Family;
use triax_core::specimen::interior::VerticalCylinder;
use triax_core::triaxial::{Record, Stage, Triaxial};

/// The headline results of one test, typed: what a study, the calibration
/// and a program driving triax read of a test, by field instead of by
/// string key. `summary.json` keeps all its keys (this is a subset of them,
/// under the same names); [`TestSummary::from_json`] reads them from the
/// summary a run has just built, so a field that the summary stopped
/// writing fails every run, not a study later.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct TestSummary {
    /// Peak deviator stress from the contact tensor, kPa.
    pub q_peak_kpa: Option<f64>,
    /// Axial strain at that peak.
    pub axial_strain_at_peak: Option<f64>,
    /// Mean q over the residual window, kPa.
    pub q_residual_kpa: Option<f64>,
    /// q at the last shear record, kPa.
    pub q_final_kpa: Option<f64>,
    /// Peak friction angle from the contact tensor, degrees.
    pub friction_angle_deg: Option<f64>,
    /// Peak deviator stress in the laboratory's convention (platen stress
    /// minus the cell pressure), kPa.
    pub q_peak_platen_kpa: Option<f64>,
    /// Peak friction angle in that convention, degrees.
    pub friction_angle_platen_deg: Option<f64>,
    /// Dilatancy angle at the largest dilation rate, degrees.
    pub dilatancy_angle_deg: Option<f64>,
    /// Secant dilatancy angle from the largest contraction to the end, degrees.
    pub dilatancy_angle_secant_deg: Option<f64>,
    /// Secant modulus at half the peak, MPa.
    pub e50_mpa: Option<f64>,
    /// Initial tangent modulus, MPa.
    pub initial_modulus_mpa: Option<f64>,
    /// Porosity after consolidation.
    pub porosity: Option<f64>,
    /// Grains.
    pub n_particles: u64,
    /// Membrane balls.
    pub n_membrane_balls: u64,
    /// Median grain diameter, mm.
    pub d50_mm: f64,
    /// Applied cell pressure σ3, kPa.
    pub confining_pressure_kpa: f64,
    /// Steps of the whole test.
    pub steps: u64,
    /// Wall time of the whole test (all sessions), s.
    pub wall_time_s: f64,
    /// How the test ended: "finished" or "failed".
    pub status: String,
    /// What stopped a failed test.
    pub error: Option<String>,
}

impl TestSummary {
    /// The typed fields of a `summary.json` value.
    pub fn from_json(summary: &Value) -> Result<Self> {
        Self::deserialize(summary).context("summary.json lacks a headline result")
    }

    /// The summary of a finished test folder (its `summary.json`).
    pub fn read(dir: &std::path::Path) -> Result<Self> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let v: Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        Self::from_json(&v)
    }
}

/// The shear records, in order.
pub fn shear_records(records: &[Record]) -> Vec<&Record> {
    records.iter().filter(|r| r.stage == Stage::Shear).collect()
}

/// Analyses the shear records (from the first one: the end of consolidation)
/// with σ1 and σ3 of each record taken by `sigmas`.
fn analyse_shear(
    records: &[Record],
    sigmas: impl Fn(&Record) -> (f64, f64),
    opts: &AnalysisOptions,
) -> TestAnalysis {
    let shear = shear_records(records);
    let eps1: Vec<f64> = shear.iter().map(|r| r.axial_strain).collect();
    let epsv: Vec<f64> = shear.iter().map(|r| r.volumetric_strain).collect();
    let (s1, s3): (Vec<f64>, Vec<f64>) = shear.iter().map(|r| sigmas(r)).unzip();
    analyse_test(
        &Series {
            axial_strain: &eps1,
            volumetric_strain: &epsv,
            sigma1: &s1,
            sigma3: &s3,
        },
        opts,
    )
}

/// Analyses the shear records with the contact tensor's σ1 and σ3.
pub fn analyse(records: &[Record], opts: &AnalysisOptions) -> TestAnalysis {
    analyse_shear(records, |r| (r.sigma1, r.sigma3), opts)
}

/// Analyses the shear records in the laboratory's convention: σ1 is the
/// platen stress (the mean of the two platens' loads over the current
/// section V/H, i.e. the area-corrected axial stress of a cell) and σ3 the
/// applied cell pressure `confining` (Pa), as a laboratory test and a
/// wall-based PFC analysis report them. The contact tensor's σ1 and σ3
/// ([`analyse`]) differ from these by the load paths the boundary does not
/// see (the local damping's drag on drifting grains, docs/validation.md).
pub fn analyse_platens(records: &[Record], confining: f64, opts: &AnalysisOptions) -> TestAnalysis {
    analyse_shear(records, |r| (r.platen_stress, confining), opts)
}

/// The quasi-static figures of the shear records (SPEC §5.3) under the
/// applied cell pressure `confining` (Pa).
pub fn quasi_static_of(records: &[Record], confining: f64) -> QuasiStatic {
    let shear = shear_records(records);
    let col = |f: fn(&Record) -> f64| shear.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let (eps, s1, s3, platen, ub) = (
        col(|r| r.axial_strain),
        col(|r| r.sigma1),
        col(|r| r.sigma3),
        col(|r| r.platen_stress),
        col(|r| r.unbalanced_ratio),
    );
    let part = |f: fn(&Record) -> [f64; 2]| shear.iter().map(|r| f(r)).collect::<Vec<_>>();
    let (drift, rings, lateral) = (
        part(|r| r.split.drift),
        part(|r| r.split.rings),
        part(|r| r.split.lateral),
    );
    quasi_static(
        &ShearStresses {
            axial_strain: &eps,
            sigma1: &s1,
            sigma3: &s3,
            platen_stress: &platen,
            unbalanced_ratio: &ub,
            drift: &drift,
            rings: &rings,
            lateral: &lateral,
        },
        confining,
    )
}

/// `summary.json`'s `quasi_static` block.
pub fn quasi_static_json(q: &QuasiStatic) -> Value {
    let mut m = json!({
        "met": q.met,
        "dynamic_met": q.dynamic_met,
        "dynamic_criterion": "through shear, the drift terms of the contact tensor (the grains' net contact forces: inertia and damping) within tolerance of σ3 (applied) radially and of σ1 (contact tensor) axially: the grains carry a static stress; what the boundary adds is in the terms below",
        "tolerance": q.tolerance,
        "criterion": "through shear, |σ3 (contact tensor) − σ3 (applied)|/σ3 (applied) and |σ (platens) − σ1 (contact tensor)|/σ1 (contact tensor) both ≤ tolerance at every record",
        "mean_unbalanced_ratio": q.mean_unbalanced_ratio,
        "failures": q.failures(),
        "drift_settled_at_axial_strain": q.drift_settled_at,
    });
    // Each extreme as its value and the axial strain where it occurs.
    for (key, e) in [
        ("radial_drift", q.radial_drift),
        ("axial_drift", q.axial_drift),
        ("radial_rings", q.radial_rings),
        ("axial_lateral", q.axial_lateral),
        ("radial_stress_deviation", q.radial_stress_deviation),
        ("platen_stress_deviation", q.platen_stress_deviation),
        ("max_unbalanced_ratio", q.max_unbalanced_ratio),
    ] {
        m[key] = e.map_or(Value::Null, |e| json!(e.value));
        m[format!("{key}_axial_strain")] = e.map_or(Value::Null, |e| json!(e.axial_strain));
    }
    m
}

/// Where the contact tensor's σ3 and σ1 come from at the shear record of
/// the largest radial deviation (`q`'s, found by [`quasi_static_of`]): the
/// terms of [`triax_core::triaxial::StressSplit`] (kPa) beside the applied
/// pressure, or null without a shear record.
fn split_at_radial_deviation(records: &[Record], q: &QuasiStatic, confining: f64) -> Value {
    let Some(r) = q
        .radial_stress_deviation
        .and_then(|e| shear_records(records).get(e.index).copied())
    else {
        return Value::Null;
    };
    let s = &r.split;
    let kpa = |v: [f64; 2], k: usize| v[k] * 1e-3;
    json!({
        "axial_strain": r.axial_strain,
        "applied_sigma3_kpa": confining * 1e-3,
        "boundary_stress_kpa": r.boundary_stress * 1e-3,
        "sigma3_kpa": r.sigma3 * 1e-3,
        "sigma3_platens_kpa": kpa(s.platens, 0),
        "sigma3_lateral_kpa": kpa(s.lateral, 0),
        "sigma3_rings_kpa": kpa(s.rings, 0),
        "sigma3_drift_kpa": kpa(s.drift, 0),
        "sigma1_kpa": r.sigma1 * 1e-3,
        "platen_stress_kpa": r.platen_stress * 1e-3,
        "sigma1_platens_kpa": kpa(s.platens, 1),
        "sigma1_lateral_kpa": kpa(s.lateral, 1),
        "sigma1_rings_kpa": kpa(s.rings, 1),
        "sigma1_drift_kpa": kpa(s.drift, 1),
    })
}

fn scaled(v: Option<f64>, factor: f64) -> Value {
    v.map_or(Value::Null, |x| json!(x * factor))
}

/// Everything `summary.json` holds besides the test state itself.
pub struct SummaryInputs<'a> {
    /// `finished`, `failed`, ...
    pub status: &'a str,
    /// The error that stopped the test, if any.
    pub error: Option<String>,
    /// Every record of the test.
    pub records: &'a [Record],
    /// The record at the end of consolidation (porosity, coordination).
    pub consolidated: Option<&'a Record>,
    /// Windows of the analysis.
    pub analysis_options: AnalysisOptions,
    /// Wall time of the whole run (s), generation included.
    pub wall_time_s: f64,
    /// `specimen.json`'s content.
    pub specimen: Value,
    /// Warnings of the run (config, generation, stages).
    pub warnings: &'a [String],
    /// Resolved inputs worth keeping (threads, ball radius note, ...).
    pub extra: Map<String, Value>,
    /// The quasi-static figures of `records` ([`quasi_static_of`]).
    pub quasi_static: &'a QuasiStatic,
    /// The contact tensor's analysis of `records` ([`analyse`] with
    /// `analysis_options`).
    pub analysis: &'a TestAnalysis,
}

/// Builds `summary.json`.
pub fn build(t: &Triaxial, s: &SummaryInputs) -> Value {
    let a = s.analysis;
    let lab = analyse_platens(s.records, t.spec.confining_pressure, &s.analysis_options);
    let d = &t.derived;
    let mut m = Map::new();
    let mut put = |k: &str, v: Value| {
        m.insert(k.to_string(), v);
    };
    put("q_peak_kpa", scaled(a.q_peak_pa, 1e-3));
    put("axial_strain_at_peak", scaled(a.axial_strain_at_peak, 1.0));
    put("q_residual_kpa", scaled(a.q_residual_pa, 1e-3));
    put(
        "q_final_kpa",
        scaled(shear_records(s.records).last().map(|r| r.q), 1e-3),
    );
    put("friction_angle_deg", scaled(a.friction_angle_deg, 1.0));
    put("q_peak_platen_kpa", scaled(lab.q_peak_pa, 1e-3));
    put(
        "friction_angle_platen_deg",
        scaled(lab.friction_angle_deg, 1.0),
    );
    put("dilatancy_angle_deg", scaled(a.dilatancy_angle_deg, 1.0));
    put(
        "dilatancy_angle_secant_deg",
        scaled(a.secant_dilatancy_angle_deg, 1.0),
    );
    put("e50_mpa", scaled(a.e50_pa, 1e-6));
    put("initial_modulus_mpa", scaled(a.initial_modulus_pa, 1e-6));
    put("porosity", scaled(s.consolidated.map(|r| r.porosity), 1.0));
    if let Some(r) = &t.reference {
        // The consolidated specimen's interior, in its equivalent cylinder
        // (radius from V0/H0).
        let p = &t.world.particles;
        let grains: Vec<usize> = (0..p.len())
            .filter(|&i| p.family[i] == Family::Grain)
            .collect();
        let pos: Vec<_> = grains.iter().map(|&i| r.positions[i]).collect();
        let rad: Vec<f64> = grains.iter().map(|&i| p.radius[i]).collect();
        let cylinder = VerticalCylinder {
            centre_xy: (0.0, 0.0),
            radius: (r.volume / (std::f64::consts::PI * r.height)).sqrt(),
            z_bottom: r.z_bottom,
            z_top: r.z_bottom + r.height,
        };
        let interior = crate::generate_cmd::interior_porosity_json(&pos, &rad, cylinder);
        put(
            "interior_porosity",
            interior["margin_d_max"]["porosity"].clone(),
        );
        put("interior_porosity_detail", interior);
    }
    // The state against the gradation's own jamming porosity (frictionless
    // grains jammed in this mould, measured by the generator where the
    // target was out of reach).
    let jamming = s.specimen["jamming_porosity"]
        .as_f64()
        .or_else(|| s.specimen["generation"]["jamming_porosity"].as_f64());
    put(
        "jamming_porosity",
        jamming.map_or(Value::Null, |j| json!(j)),
    );
    put(
        "porosity_minus_jamming",
        match (s.consolidated, jamming) {
            (Some(c), Some(j)) => json!(c.porosity - j),
            _ => Value::Null,
        },
    );
    put(
        "coordination",
        scaled(s.consolidated.map(|r| r.coordination), 1.0),
    );
    put("n_particles", json!(d.n_grains));
    put("n_membrane_balls", json!(d.n_membrane_balls));
    put("d50_mm", json!(d.grading.d50 * 1e3));
    put(
        "confining_pressure_kpa",
        json!(t.spec.confining_pressure * 1e-3),
    );
    put("steps", json!(t.world.step));
    put("wall_time_s", json!(s.wall_time_s));

    put("status", json!(s.status));
    put("error", s.error.as_ref().map_or(Value::Null, |e| json!(e)));
    put("sigma1_at_peak_kpa", scaled(a.sigma1_at_peak_pa, 1e-3));
    put("sigma3_at_peak_kpa", scaled(a.sigma3_at_peak_pa, 1e-3));
    put(
        "axial_strain_at_peak_platen",
        scaled(lab.axial_strain_at_peak, 1.0),
    );
    put("e50_platen_mpa", scaled(lab.e50_pa, 1e-6));
    put("max_dilation_rate", scaled(a.max_dilation_rate, 1.0));
    put(
        "axial_strain_at_max_dilation",
        scaled(a.axial_strain_at_max_dilation, 1.0),
    );
    put(
        "axial_strain_at_max_contraction",
        scaled(a.axial_strain_at_max_contraction, 1.0),
    );
    let mut qs = quasi_static_json(s.quasi_static);
    qs["split_at_radial_deviation"] =
        split_at_radial_deviation(s.records, s.quasi_static, t.spec.confining_pressure);
    put("quasi_static", qs);
    put(
        "axial_strain_at_half_peak",
        scaled(a.axial_strain_at_half_peak, 1.0),
    );
    put(
        "final_axial_strain",
        scaled(shear_records(s.records).last().map(|r| r.axial_strain), 1.0),
    );
    put(
        "analysis",
        json!({
            "dilatancy_smoothing_window_axial_strain": s.analysis_options.dilatancy_window,
            "dilatancy_method": "least-squares slope of εv against ε1 over a centred window of that width",
            "secant_dilatancy_method": "secant slope of εv against ε1 from the largest contraction (largest εv) to the last shear record",
            "residual_window_axial_strain": s.analysis_options.residual_window,
            "initial_modulus_window_axial_strain": s.analysis_options.initial_window,
            "shear_records": shear_records(s.records).len(),
        }),
    );
    if let Some(c) = s.consolidated {
        put(
            "consolidation",
            json!({
                "step": c.step,
                "sigma1_kpa": c.sigma1 * 1e-3,
                "sigma3_kpa": c.sigma3 * 1e-3,
                "platen_stress_kpa": c.platen_stress * 1e-3,
                "boundary_stress_kpa": c.boundary_stress * 1e-3,
                "unbalanced_ratio": c.unbalanced_ratio,
                "height_mm": c.height * 1e3,
                "volume_cm3": c.volume * 1e6,
                "porosity": c.porosity,
                "coordination": c.coordination,
            }),
        );
    }
    put(
        "stages",
        Value::Array(
            t.stage_log
                .iter()
                .map(|r| {
                    json!({
                        "stage": r.stage.name(),
                        "start_step": r.start_step,
                        "end_step": r.end_step,
                        "steps": r.end_step - r.start_step,
                        "start_time_s": r.start_time,
                        "end_time_s": r.end_time,
                        "converged": r.converged,
                        "reason": r.reason,
                    })
                })
                .collect(),
        ),
    );
    let timers = &t.world.timers;
    put(
        "step_timers",
        json!({
            "steps": timers.steps,
            "neighbour_rebuilds": timers.rebuilds,
            "total_s": timers.total(),
            "stages": timers.table().iter().map(|(name, sec, share)| json!({
                "stage": name, "seconds": sec, "share": share,
            })).collect::<Vec<_>>(),
        }),
    );
    put(
        "derived",
        json!({
            "time_step_s": d.dt,
            "critical_time_step_s": d.critical_dt,
            "n_grains": d.n_grains,
            "n_membrane_balls": d.n_membrane_balls,
            "membrane_ball_radius_mm": d.membrane_ball_radius * 1e3,
            "membrane_radius_ratio": if d.membrane_ball_radius > 0.0 { json!(0.5 * t.spec.diameter / d.membrane_ball_radius) } else { Value::Null },
            "membrane_mass_scale_factor": d.membrane_mass_scale_factor,
            "platen_speed_mm_s": d.platen_speed * 1e3,
            "strain_rate_per_s": d.strain_rate,
            "inertial_number": d.inertial_number,
            "shear_steps_estimate": d.shear_steps_estimate,
            "grading": {
                "d_min_mm": d.grading.d_min * 1e3, "d_max_mm": d.grading.d_max * 1e3,
                "d10_mm": d.grading.d10 * 1e3, "d30_mm": d.grading.d30 * 1e3,
                "d50_mm": d.grading.d50 * 1e3, "d60_mm": d.grading.d60 * 1e3,
                "cu": d.grading.cu, "cc": d.grading.cc,
            },
        }),
    );
    put("generation", s.specimen.clone());
    put("warnings", json!(s.warnings));
    for (k, v) in &s.extra {
        put(k, v.clone());
    }
    Value::Object(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(stage: Stage, eps: f64, sigma1: f64, sigma3: f64, platen: f64) -> Record {
        Record {
            step: 0,
            time: 0.0,
            stage,
            axial_strain: eps,
            volumetric_strain: -0.1 * eps,
            sigma1,
            sigma3,
            q: sigma1 - sigma3,
            p: (sigma1 + 2.0 * sigma3) / 3.0,
            platen_stress: platen,
            porosity: 0.38,
            coordination: 4.0,
            unbalanced_ratio: 1e-3,
            inertial_number: 1e-3,
            height: 0.14,
            volume: 5e-4,
            boundary_stress: 150e3,
            split: Default::default(),
        }
    }

    #[test]
    fn the_platen_peak_uses_the_platen_stress_and_the_cell_pressure() {
        // Tensor: σ3 drifting up, σ1 peaking at 2%; platens: peaking at 3%.
        let cell = 150e3;
        // A record before shear with stresses above every shear record's: if
        // it were analysed, it would be the peak of both.
        let mut records = vec![record(Stage::Consolidate, 0.0, 900e3, 150e3, 900e3)];
        for k in 0..=5 {
            let eps = 0.01 * k as f64;
            let s1 = [150e3, 400e3, 560e3, 540e3, 520e3, 500e3][k];
            let platen = [150e3, 420e3, 560e3, 600e3, 580e3, 570e3][k];
            records.push(record(
                Stage::Shear,
                eps,
                s1,
                150e3 + 5e3 * k as f64,
                platen,
            ));
        }
        let opts = AnalysisOptions::default();
        let tensor = analyse(&records, &opts);
        let lab = analyse_platens(&records, cell, &opts);
        // Tensor: q = 560 − 160 kPa at 2%; platens: q = 600 − 150 kPa at 3%.
        assert_eq!(tensor.q_peak_pa, Some(400e3));
        assert_eq!(tensor.axial_strain_at_peak, Some(0.02));
        assert_eq!(lab.q_peak_pa, Some(450e3));
        assert_eq!(lab.axial_strain_at_peak, Some(0.03));
        assert_eq!(lab.sigma3_at_peak_pa, Some(cell));
        let phi = (450.0f64 / 750.0).asin().to_degrees();
        assert!((lab.friction_angle_deg.unwrap() - phi).abs() < 1e-12);
        // q first reaches q_peak/2 = 225 kPa between the shear records at 0
        // (q = 0) and 1% (q = 270 kPa).
        let e50 = lab.axial_strain_at_half_peak.unwrap();
        assert!((e50 - 0.01 * 225.0 / 270.0).abs() < 1e-12, "{e50}");
    }
}
