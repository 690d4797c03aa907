//! The specimen: generation (SPEC §3) or a saved packing, and its outputs
//! (`packing.csv`, `specimen.json`, `grading.csv`, `plots/grading.*`).
//! Also the `triax generate` command, which stops there.

use crate::packing_io::{self, PackingFormat};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use serde_json::{json, Value};
use triax_core::specimen::generate::{generate, GenerationReport, Packing, ProbePoint};
use triax_core::specimen::gradation::Gradation;
use triax_core::specimen::interior::{interior_porosity, VerticalCylinder};
use triax_core::specimen::stats::{grading_curve, GradingStats};
use triax_core::DVec3;

use crate::config::{self, Config};
use crate::outdir::{self, FolderKind};
use crate::progress::Reporter;
use crate::resolve::{self, Resolved};
use triax_post::csv::{Cell, CsvWriter};
use triax_post::plot::{line_plot, PlotOptions, Series};

/// Runs the generation, logging its progress lines.
/// The generation's warnings (its report, convergence, the SPEC §3
/// tolerances) are logged and returned.
pub fn run_generation(
    res: &Resolved,
    rep: &mut Reporter,
) -> Result<(Packing, GenerationReport, Vec<String>)> {
    let g = &res.generation;
    let target = match g.porosity_above_jamming {
        Some(dn) => format!(
            "the jamming porosity {} {} (measured first)",
            if dn < 0.0 { "-" } else { "+" },
            dn.abs()
        ),
        None => format!("{}", g.porosity),
    };
    rep.info(&format!(
        "stage generate: {} mould {:.1} mm x {:.1} mm, target porosity {target}, seed {}, generation stress {:.2} kPa, friction {}",
        g.mould.name(),
        g.diameter * 1e3,
        g.height * 1e3,
        g.seed,
        g.target_stress * 1e-3,
        match g.friction {
            triax_core::specimen::generate::GenerationFriction::Auto => "auto (bisection)".to_string(),
            triax_core::specimen::generate::GenerationFriction::Fixed(mu) => format!("{mu}"),
        }
    ))?;
    let mut log_error = None;
    let result = generate(g, &mut |line: &str| {
        if let Err(e) = rep.info(&format!("  generate: {line}")) {
            log_error.get_or_insert(e);
        }
    });
    if let Some(e) = log_error {
        return Err(e);
    }
    let (packing, report) = result.map_err(|e| anyhow!("specimen generation failed: {e}"))?;
    rep.info(&format!(
        "stage generate ended: {} grains, porosity {:.4} (target {:.4}), mean overlap {:.3}% and max {:.3}% of the mean radius, \
         isotropic stress {:.2} kPa, friction {:.3} ({} trial(s)){}, {} steps, {}, {:.1} s",
        report.n_particles,
        report.porosity,
        report.target_porosity,
        100.0 * report.mean_overlap_ratio,
        100.0 * report.max_overlap_ratio,
        report.isotropic_stress * 1e-3,
        report.friction,
        report.trials.len(),
        if report.radius_adjustment != 1.0 {
            format!(", radii x {:.5}", report.radius_adjustment)
        } else {
            String::new()
        },
        report.steps,
        if report.converged { "converged" } else { "NOT converged (step cap)" },
        report.wall_time_s
    ))?;
    for t in &report.trials {
        rep.detail(&format!(
            "  friction trial μ = {:.4}: isotropic stress {:.3} kPa, {} steps, {}",
            t.friction,
            t.stress * 1e-3,
            t.steps,
            if t.converged {
                "converged"
            } else {
                "not converged"
            }
        ))?;
    }
    let mut warnings: Vec<String> = report
        .warnings
        .iter()
        .map(|w| format!("generation: {w}"))
        .collect();
    if !report.converged {
        warnings.push(format!(
            "generation did not converge: step cap {} reached with unbalanced ratio {:.2e} (raise run.max_steps_per_stage)",
            g.max_steps, report.unbalanced_ratio
        ));
    }
    if (report.porosity - report.target_porosity).abs() > 0.002 {
        warnings.push(format!(
            "generated porosity {:.4} is more than 0.002 from the target {:.4} (SPEC §3 tolerance)",
            report.porosity, report.target_porosity
        ));
    }
    if report.mean_overlap_ratio > 0.005 {
        warnings.push(format!(
            "mean overlap after generation {:.3}% of the mean radius is above 0.5% (SPEC §3)",
            100.0 * report.mean_overlap_ratio
        ));
    }
    for w in &warnings {
        rep.warn(w)?;
    }
    Ok((packing, report, warnings))
}

fn mm(v: f64) -> f64 {
    v * 1e3
}

fn grading_json(g: &GradingStats) -> Value {
    json!({
        "d_min_mm": mm(g.d_min), "d_max_mm": mm(g.d_max),
        "d10_mm": mm(g.d10), "d30_mm": mm(g.d30), "d50_mm": mm(g.d50), "d60_mm": mm(g.d60),
        "cu": g.cu, "cc": g.cc,
    })
}

/// The interior porosity of a packing (the union of its grains, sampled) in
/// the coaxial cylinder d_max and 2·d_max in from the lateral face and both
/// ends of `specimen`; `null` where nothing is left of it.
pub fn interior_porosity_json(pos: &[DVec3], radius: &[f64], specimen: VerticalCylinder) -> Value {
    let d_max = 2.0 * radius.iter().copied().fold(0.0, f64::max);
    let at = |k: f64| {
        interior_porosity(pos, radius, specimen, k * d_max).map_or(Value::Null, |p| {
            json!({
                "porosity": p.porosity,
                "standard_error": p.standard_error,
                "samples": p.samples,
                "radius_mm": p.region.radius * 1e3,
                "z_bottom_mm": p.region.z_bottom * 1e3,
                "z_top_mm": p.region.z_top * 1e3,
            })
        })
    };
    json!({
        "method": "fraction of points, uniform in the cylinder, in no grain (Monte Carlo, fixed seed)",
        "margin_d_max": at(1.0),
        "margin_2_d_max": at(2.0),
    })
}

/// The mould's cylinder (the inscribed one for a square box), platens at
/// z = 0 and H.
fn mould_cylinder(cfg: &Config) -> VerticalCylinder {
    let mould = resolve::mould(cfg);
    VerticalCylinder {
        centre_xy: (0.0, 0.0),
        radius: 0.5 * mould.width,
        z_bottom: 0.0,
        z_top: mould.height,
    }
}

/// `specimen.json` of a generated specimen: the report's fields, sizes in mm.
pub fn specimen_json(cfg: &Config, report: &GenerationReport, packing: &Packing) -> Value {
    let mould = resolve::mould(cfg);
    let mut v = json!({
        "source": "generated",
        "mould": mould.shape.name(),
        "diameter_mm": cfg.specimen.diameter_mm,
        "width_mm": width_mm(cfg),
        "height_mm": cfg.specimen.height_mm,
        "target_porosity": report.target_porosity,
        "porosity_above_jamming": cfg.specimen.porosity_above_jamming,
        "seed": cfg.specimen.seed,
        "porosity": report.porosity,
        "interior_porosity": interior_porosity_json(&packing.pos, &packing.radius, mould_cylinder(cfg)),
        "n_particles": report.n_particles,
        "mean_overlap_ratio": report.mean_overlap_ratio,
        "max_overlap_ratio": report.max_overlap_ratio,
        "max_protrusion_mm": report.max_protrusion * 1e3,
        "isotropic_stress_kpa": report.isotropic_stress * 1e-3,
        "lateral_stress_kpa": report.lateral_stress * 1e-3,
        "axial_stress_kpa": report.axial_stress * 1e-3,
        "coordination": report.coordination,
        "generation_friction": report.friction,
        // Where the target is out of reach, or where it is relative to
        // jamming: the porosity at which frictionless grains jam in this
        // mould, and the unloading probes that found it.
        "jamming_porosity": report.jamming.as_ref().map(|j| j.porosity),
        "jamming_probes": report.jamming.as_ref().map(|j| probes_json(&j.points)),
        // The radius multiplication that brought the stress into its window (1: none).
        "radius_adjustment": report.radius_adjustment,
        "radius_adjustment_states": probes_json(&report.adjustment),
        "friction_trials": report.trials.iter().map(|t| json!({
            "friction": t.friction, "stress_kpa": t.stress * 1e-3, "steps": t.steps, "converged": t.converged,
        })).collect::<Vec<_>>(),
        "scale_factor": report.scale_factor,
        "time_step_s": report.dt,
        "steps": report.steps,
        "converged": report.converged,
        "unbalanced_ratio": report.unbalanced_ratio,
        "warnings": report.warnings,
        "wall_time_s": report.wall_time_s,
    });
    merge(&mut v, grading_json(&report.grading));
    v
}

/// `specimen.json` of a test that starts from a saved packing: what can be
/// measured on the packing itself, and the saved report when it lies beside it.
pub fn packing_file_json(cfg: &Config, path: &Path, packing: &Packing) -> Value {
    let d: Vec<f64> = packing.radius.iter().map(|r| 2.0 * r).collect();
    let solid: f64 = d
        .iter()
        .map(|d| std::f64::consts::PI * d.powi(3) / 6.0)
        .sum();
    let mould = resolve::mould(cfg);
    let volume = mould.volume();
    let mut v = json!({
        "source": "packing_file",
        "packing_file": path.display().to_string(),
        "mould": mould.shape.name(),
        "diameter_mm": cfg.specimen.diameter_mm,
        "width_mm": width_mm(cfg),
        "height_mm": cfg.specimen.height_mm,
        "porosity": 1.0 - solid / volume,
        "interior_porosity": interior_porosity_json(&packing.pos, &packing.radius, mould_cylinder(cfg)),
        "n_particles": packing.radius.len(),
    });
    if let Some(g) = GradingStats::from_diameters(&d) {
        merge(&mut v, grading_json(&g));
    }
    let saved = path.with_file_name("specimen.json");
    if let Some(saved) = std::fs::read_to_string(saved)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
    {
        v["generation"] = saved;
    }
    v
}

fn probes_json(points: &[ProbePoint]) -> Vec<Value> {
    points
        .iter()
        .map(|p| {
            json!({
                "scale": p.scale, "porosity": p.porosity, "stress_kpa": p.stress * 1e-3,
                "at_rest": p.at_rest,
            })
        })
        .collect()
}

/// The mould's width as the user gave it (mm): the diameter, or the box side.
fn width_mm(cfg: &Config) -> f64 {
    if cfg.test.boundary == config::Boundary::RigidBox {
        cfg.test.box_width_or(cfg.specimen.diameter_mm)
    } else {
        cfg.specimen.diameter_mm
    }
}

fn merge(into: &mut Value, from: Value) {
    if let (Value::Object(a), Value::Object(b)) = (into, from) {
        a.extend(b);
    }
}

/// Writes `packing.csv`, `specimen.json`, `grading.csv` and `plots/grading.png/.svg`.
pub fn write_outputs(
    dir: &Path,
    packing: &Packing,
    specimen: &Value,
    target: Option<&Gradation>,
) -> Result<()> {
    packing_io::write(&dir.join("packing.csv"), packing, PackingFormat::Csv)?;
    let path = dir.join("specimen.json");
    std::fs::write(&path, serde_json::to_string_pretty(specimen)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    write_grading(dir, packing, target)
}

/// `grading.csv` and `plots/grading.*`: the packing's grading curve, and
/// the target's when given.
pub fn write_grading(dir: &Path, packing: &Packing, target: Option<&Gradation>) -> Result<()> {
    let d: Vec<f64> = packing.radius.iter().map(|r| 2.0 * r).collect();
    let curve = grading_curve(&d);
    let path = dir.join("grading.csv");
    let mut w = CsvWriter::create(&path, &["size_mm", "percent_passing"])?;
    for (s, p) in &curve {
        w.write_row(&[Cell::Float(s * 1e3), Cell::Float(*p)])?;
    }
    w.sync()?;

    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots)
        .with_context(|| format!("cannot create {}", plots.display()))?;
    let mut series = vec![Series::line(
        "generated specimen",
        curve.iter().map(|(s, p)| (s * 1e3, *p)).collect(),
    )];
    if let Some(g) = target {
        let (lo, hi) = (g.d_min(), g.d_max());
        if hi > lo {
            let n = 60;
            let pts = (0..=n)
                .map(|k| {
                    let s = lo * (hi / lo).powf(k as f64 / n as f64);
                    (s * 1e3, 100.0 * g.volume_cdf(s))
                })
                .collect();
            let mut s = Series::line("target gradation", pts);
            s.style = triax_post::plot::SeriesStyle::Dashed;
            series.push(s);
        }
    }
    let (lo, hi) = curve
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), (s, _)| {
            (a.min(*s), b.max(*s))
        });
    let opts = PlotOptions {
        log_x: true,
        // A single size needs a range around it on the log axis.
        x_range: Some((lo * 1e3 / 1.5, hi * 1e3 * 1.5)),
        y_range: Some((0.0, 100.0)),
        ..PlotOptions::default()
    };
    line_plot(
        &plots.join("grading"),
        "Grain-size distribution (by volume)",
        "Grain diameter (mm)",
        "Percent passing (%)",
        &series,
        opts,
    )?;
    Ok(())
}

/// `triax generate CONFIG --out DIR`.
pub fn command(
    config_path: &Path,
    out: &Path,
    sets: &[String],
    threads: Option<usize>,
    force: bool,
    format: PackingFormat,
) -> Result<()> {
    let cfg = config::load(Some(config_path), sets)
        .map_err(|e| anyhow!("invalid configuration {}:\n{e}", config_path.display()))?;
    let res = resolve::resolve(&cfg, threads, None)
        .map_err(|e| anyhow!("invalid configuration {}:\n{e}", config_path.display()))?;
    let _lock = outdir::prepare(out, FolderKind::Specimen, force)?;
    let mut rep = Reporter::new(Some(&out.join("log.txt")))?;
    for w in cfg.warnings().iter().chain(&res.warnings) {
        rep.warn(w)?;
    }
    if !cfg.specimen.packing_file.is_empty() {
        rep.warn(
            "specimen.packing_file is ignored by `triax generate` (it generates a new specimen)",
        )?;
    }
    let toml_path = out.join("config.toml");
    std::fs::write(&toml_path, cfg.to_toml())
        .with_context(|| format!("cannot write {}", toml_path.display()))?;
    let (packing, report, _) = match run_generation(&res, &mut rep) {
        Ok(v) => v,
        Err(e) => {
            let _ = rep.info(&format!("error: {e:#}"));
            let _ = outdir::write_marker(out, FolderKind::Specimen, "failed");
            return Err(e);
        }
    };
    let specimen = specimen_json(&cfg, &report, &packing);
    write_outputs(out, &packing, &specimen, Some(&res.gradation))?;
    if format != PackingFormat::Csv {
        let path = out.join(format.file_name());
        packing_io::write(&path, &packing, format)?;
        rep.info(&format!(
            "packing also written as {}: {}",
            format.describe(),
            path.display()
        ))?;
    }
    outdir::write_marker(out, FolderKind::Specimen, "finished")?;
    let packing_path: PathBuf = out.join("packing.csv");
    rep.info(&format!(
        "specimen written to {}; reuse it with --set specimen.packing_file={}",
        out.display(),
        packing_path.display()
    ))?;
    Ok(())
}
