//! Collection of a study's test folders (SPEC §5.5, §7): `results.csv` (one
//! row per test in study order: test, group, status, the varied parameters,
//! replicate and seed, then the scalar fields of `summary.json`),
//! `results_by_configuration.csv` (per configuration, the tests that differ
//! only by the seed: n, mean, standard deviation and 95% Student-t interval
//! of [`AGGREGATED`]), `summary.md` (tables and fits), and `plots/`: q–ε1
//! and εv–ε1 overlays per group, grain-size curves, Mohr circles at peak
//! with the fitted envelope for the tests of one specimen at several σ3, and
//! q_peak, φ, ψ against the size parameter with the fitted line, equation
//! and R², the 95% interval of each configuration's mean as an error bar
//! when it has replicates. `summary.md` links each finished test's
//! end-of-shear pictures ([`PICTURES`]); `report.html` inlines them.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde_json::Value;
use triax_core::analysis::{
    fit_mohr_coulomb, linear_fit, mean_interval, slope_interval, MeanInterval, SlopeInterval,
};

use super::definition::{sanitize, value_text, StudyDef, TestDef};
use super::{is_finished, TestOutcome, STATUS_FILE};
use triax_post::csv::format_float;
use triax_post::plot::{
    line_plot, mohr_plot, scatter_fit_plot, ErrorBar, LineFit, MohrCircle, MohrEnvelope,
    PlotOptions, ScatterGroup, Series,
};

/// Confidence level of the intervals (means of replicates, slopes).
pub const CONFIDENCE: f64 = 0.95;

/// The results pooled per configuration in `results_by_configuration.csv`
/// and `summary.md`, with their headings there. `dilatancy_angle_secant_deg`
/// is missing from summaries older than it (no value, not a zero).
pub const AGGREGATED: [(&str, &str); 8] = [
    ("q_peak_kpa", "q_peak (kPa)"),
    ("friction_angle_deg", "φ (°)"),
    ("q_peak_platen_kpa", "q_peak, platens (kPa)"),
    ("friction_angle_platen_deg", "φ, platens (°)"),
    ("dilatancy_angle_deg", "ψ (°)"),
    ("dilatancy_angle_secant_deg", "ψ, secant (°)"),
    ("e50_mpa", "E50 (MPa)"),
    ("porosity", "porosity"),
];

/// The aggregate table's file.
pub const BY_CONFIGURATION_FILE: &str = "results_by_configuration.csv";

/// The first `summary.json` fields of `results.csv`: those of SPEC §8.1,
/// with `q_final_kpa` (q at the last shear record, i.e. at the final axial
/// strain) beside the other two values of q, and the peak in the
/// laboratory's convention (platen stress and cell pressure) beside the
/// contact tensor's.
pub const RESULT_FIELDS: [&str; 18] = [
    "q_peak_kpa",
    "axial_strain_at_peak",
    "q_residual_kpa",
    "q_final_kpa",
    "friction_angle_deg",
    "q_peak_platen_kpa",
    "friction_angle_platen_deg",
    "dilatancy_angle_deg",
    "e50_mpa",
    "initial_modulus_mpa",
    "porosity",
    "coordination",
    "n_particles",
    "n_membrane_balls",
    "d50_mm",
    "confining_pressure_kpa",
    "steps",
    "wall_time_s",
];

/// Summary fields that depend on the machine, not on the test: left out of
/// the repeat comparison (and of any comparison of two studies' results).
pub const MACHINE_FIELDS: [&str; 3] = ["wall_time_s", "threads", "step_timers"];

/// The end-of-shear pictures every `triax run` writes, by name and path in
/// the test's folder: the final shape from outside and the section.
pub const PICTURES: [(&str, &str); 2] = [
    ("outside", "plots/outside.png"),
    ("section", "plots/section.png"),
];

/// One end-of-shear picture of a test.
#[derive(Debug, Clone, PartialEq)]
pub struct TestPicture {
    /// `outside` or `section` ([`PICTURES`]).
    pub name: &'static str,
    /// Path relative to the study folder (`TEST/plots/outside.png`).
    pub path: String,
    /// Whether the file is there.
    pub present: bool,
}

/// What one test folder holds.
#[derive(Debug, Clone)]
pub struct TestResult {
    /// The test.
    pub def: TestDef,
    /// `finished`, `failed`, `running` (stopped midway) or `not run`.
    pub status: String,
    /// The error of a failed test.
    pub error: Option<String>,
    /// `summary.json`.
    pub summary: Option<Value>,
    /// The resolved `config.toml`.
    pub config: Option<toml::Table>,
    /// Shear records: (ε1, εv, q kPa).
    pub curve: Vec<(f64, f64, f64)>,
    /// `grading.csv`: (size mm, percent passing).
    pub grading: Vec<(f64, f64)>,
    /// The end-of-shear pictures ([`PICTURES`], in that order).
    pub pictures: Vec<TestPicture>,
    /// The specimen seed: from the folder's `config.toml`, else from the
    /// study definition.
    pub seed: Option<u64>,
}

impl TestResult {
    /// A number of `summary.json` (a dotted path).
    pub fn number(&self, path: &str) -> Option<f64> {
        let mut v = self.summary.as_ref()?;
        for part in path.split('.') {
            v = v.get(part)?;
        }
        v.as_f64().filter(|x| x.is_finite())
    }

    /// q at the final axial strain (kPa): `summary.json`'s `q_final_kpa`, or
    /// for a finished test whose summary predates that field, the last shear
    /// row of its `timeseries.csv`.
    pub fn q_final_kpa(&self) -> Option<f64> {
        self.number("q_final_kpa").or_else(|| {
            self.curve
                .last()
                .filter(|_| self.finished())
                .map(|p| p.2)
                .filter(|q| q.is_finite())
        })
    }

    /// Whether the test finished.
    pub fn finished(&self) -> bool {
        self.status == "finished"
    }
}

/// A Mohr–Coulomb envelope of the tests of one specimen.
#[derive(Debug, Clone)]
pub struct MohrFitRow {
    /// Which specimen.
    pub label: String,
    /// Its tests.
    pub tests: Vec<String>,
    /// (σ3, σ1) at peak, kPa.
    pub circles: Vec<(f64, f64)>,
    /// φ, degrees.
    pub phi_deg: f64,
    /// c, kPa.
    pub cohesion_kpa: f64,
    /// R² of the fit.
    pub r2: f64,
}

/// A regression of one result against the size parameter.
#[derive(Debug, Clone)]
pub struct RegressionRow {
    /// Block.
    pub block: String,
    /// Subgroup (σ3).
    pub subgroup: String,
    /// Result (`q_peak_kpa`, ...).
    pub quantity: String,
    /// The size parameter.
    pub x_label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Fit.
    pub slope: f64,
    /// Fit.
    pub intercept: f64,
    /// Fit.
    pub r2: f64,
    /// The slope's standard error and 95% interval (three points or more).
    pub slope_interval: Option<SlopeInterval>,
    /// Per configuration with two replicates or more: x and the mean of its
    /// points with the 95% interval (the plots' error bars).
    pub means: Vec<(f64, MeanInterval)>,
}

/// The tests of one configuration (those that differ only by the seed),
/// pooled.
#[derive(Debug, Clone)]
pub struct ConfigurationStats {
    /// The configuration's name ([`TestDef::configuration`]).
    pub configuration: String,
    /// Its overlay group.
    pub group: String,
    /// Its label without the replicate.
    pub label: String,
    /// The varied keys and their values.
    pub params: Vec<(String, toml::Value)>,
    /// Its tests (first runs), in study order.
    pub tests: Vec<String>,
    /// Their seeds, where known.
    pub seeds: Vec<u64>,
    /// How many of them finished.
    pub finished: usize,
    /// Per [`AGGREGATED`] result, in that order: the statistics of the
    /// finished tests' values (`None` when none has a value).
    pub stats: Vec<Option<MeanInterval>>,
}

/// The comparison of the repeats of one test.
#[derive(Debug, Clone)]
pub struct RepeatCheck {
    /// The repeated tests.
    pub tests: Vec<String>,
    /// Whether every result and the whole timeseries are identical.
    pub identical: bool,
    /// What differs.
    pub differences: Vec<String>,
}

/// A plot written into `plots/`.
#[derive(Debug, Clone)]
pub struct PlotRef {
    /// Path stem relative to the study folder (`plots/x`: `.svg` and `.png`).
    pub stem: String,
    /// Caption.
    pub title: String,
    /// Section of the report.
    pub section: &'static str,
}

/// Everything collected from a study folder.
#[derive(Debug, Clone, Default)]
pub struct Collected {
    /// The tests, in study order.
    pub tests: Vec<TestResult>,
    /// `results.csv` header.
    pub columns: Vec<String>,
    /// `results.csv` rows.
    pub rows: Vec<Vec<String>>,
    /// Envelopes.
    pub mohr: Vec<MohrFitRow>,
    /// Regressions.
    pub regressions: Vec<RegressionRow>,
    /// Repeats.
    pub repeats: Vec<RepeatCheck>,
    /// Per configuration, in study order.
    pub configurations: Vec<ConfigurationStats>,
    /// The measured curve, (ε1, q kPa).
    pub measured: Option<Vec<(f64, f64)>>,
    /// Plots written by [`write_all`].
    pub plots: Vec<PlotRef>,
}

/// Reads a CSV of numbers with a header: the columns asked for, rows where
/// `keep(row)` holds.
fn read_table(path: &Path) -> Option<(Vec<String>, Vec<Vec<String>>)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect();
    Some((header, rows))
}

fn shear_curve(dir: &Path) -> Vec<(f64, f64, f64)> {
    let Some((h, rows)) = read_table(&dir.join("timeseries.csv")) else {
        return Vec::new();
    };
    let col = |n: &str| h.iter().position(|c| c == n);
    let (Some(st), Some(e1), Some(ev), Some(q)) = (
        col("stage"),
        col("axial_strain"),
        col("volumetric_strain"),
        col("q_kpa"),
    ) else {
        return Vec::new();
    };
    let num = |r: &Vec<String>, i: usize| r.get(i).and_then(|s| s.parse::<f64>().ok());
    rows.iter()
        .filter(|r| r.get(st).is_some_and(|s| s == "shear"))
        .filter_map(|r| Some((num(r, e1)?, num(r, ev)?, num(r, q)?)))
        .collect()
}

fn grading_curve(dir: &Path) -> Vec<(f64, f64)> {
    let Some((_, rows)) = read_table(&dir.join("grading.csv")) else {
        return Vec::new();
    };
    rows.iter()
        .filter_map(|r| Some((r.first()?.parse().ok()?, r.get(1)?.parse().ok()?)))
        .collect()
}

/// A measured curve: two columns ε1 (fraction; a header naming `%` or
/// `percent` means percent) and q (kPa); non-numeric lines are skipped.
pub fn read_measured(path: &Path) -> Result<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the measured curve {}", path.display()))?;
    let percent = text
        .lines()
        .next()
        .is_some_and(|h| h.contains('%') || h.to_lowercase().contains("percent"));
    let scale = if percent { 0.01 } else { 1.0 };
    let pts: Vec<(f64, f64)> = text
        .lines()
        .filter_map(|l| {
            let mut c = l.split([',', ';', '\t', ' ']).filter(|s| !s.is_empty());
            Some((
                c.next()?.trim().parse::<f64>().ok()? * scale,
                c.next()?.trim().parse().ok()?,
            ))
        })
        .collect();
    anyhow::ensure!(
        pts.len() >= 2,
        "the measured curve {} holds fewer than two (ε1, q) rows",
        path.display()
    );
    Ok(pts)
}

fn status_of(out: &Path, name: &str) -> (Option<String>, Option<String>) {
    let status = std::fs::read_to_string(out.join(STATUS_FILE))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok());
    let Some(tests) = status.as_ref().and_then(|s| s["tests"].as_array()) else {
        return (None, None);
    };
    tests
        .iter()
        .find(|t| t["test"] == name)
        .map_or((None, None), |t| {
            (
                t["status"].as_str().map(str::to_string),
                t["error"].as_str().map(str::to_string),
            )
        })
}

/// Status of a test whose folder or `summary.json` is gone.
pub const MISSING: &str = "missing";

fn read_test(out: &Path, def: &StudyDef, t: &TestDef, outcome: Option<&TestOutcome>) -> TestResult {
    let dir = out.join(&t.name);
    let summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<Value>(&s).ok());
    let config = std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|s| s.parse::<toml::Table>().ok());
    let failed_now = outcome.filter(|o| o.status == "failed");
    let (status, error) = if let Some(o) = failed_now {
        ("failed".to_string(), o.error.clone())
    } else if !dir.is_dir() {
        (
            MISSING.to_string(),
            Some(format!("its folder {} is missing", dir.display())),
        )
    } else if is_finished(&dir) && summary.is_none() {
        (
            MISSING.to_string(),
            Some(format!(
                "{} is missing or unreadable (`triax report {}` writes it again)",
                dir.join("summary.json").display(),
                dir.display()
            )),
        )
    } else if is_finished(&dir) {
        ("finished".to_string(), None)
    } else {
        let (st, err) = status_of(out, &t.name);
        let marker = std::fs::read_to_string(dir.join(crate::outdir::MARKER))
            .ok()
            .and_then(|s| serde_json::from_str::<Value>(&s).ok())
            .and_then(|m| m["status"].as_str().map(str::to_string));
        let err = err.or_else(|| {
            summary
                .as_ref()
                .and_then(|s| s["error"].as_str().map(str::to_string))
        });
        (marker.or(st).unwrap_or_else(|| "not run".into()), err)
    };
    let pictures = PICTURES
        .iter()
        .map(|&(name, rel)| TestPicture {
            name,
            path: format!("{}/{rel}", t.name),
            present: dir.join(rel).is_file(),
        })
        .collect();
    let seed = config
        .as_ref()
        .and_then(|c| c.get("specimen")?.get("seed")?.as_integer())
        .and_then(|s| u64::try_from(s).ok())
        .or_else(|| def.test_config(t).ok().map(|c| c.specimen.seed));
    TestResult {
        def: t.clone(),
        status,
        error,
        summary,
        config,
        curve: shear_curve(&dir),
        grading: grading_curve(&dir),
        pictures,
        seed,
    }
}

fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::Number(n) => n.as_f64().map_or(n.to_string(), format_float),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A varied parameter's value as a `results.csv` cell: a string as itself
/// (`uniform`, not the TOML literal `"uniform"`), anything else as its
/// `--set` text.
fn param_cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => value_text(other),
    }
}

/// A CSV field, quoted when needed.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The x of a test in the regressions: a config key (`a.b`, `a.b[i]`) of its
/// resolved configuration, or a summary field (aliases `D50`, `d_max`, `d_min`).
pub fn size_value(spec: &str, t: &TestResult) -> Option<f64> {
    let alias = match spec {
        "D50" | "d50" => "d50_mm",
        "d_max" => "derived.grading.d_max_mm",
        "d_min" => "derived.grading.d_min_mm",
        other => other,
    };
    if let Some(v) = t.number(alias) {
        return Some(v);
    }
    let (key, index) = match alias.split_once('[') {
        Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
        None => (alias, None),
    };
    let mut v = toml::Value::Table(t.config.clone()?);
    for part in key.split('.') {
        v = v.get(part)?.clone();
    }
    if let Some(i) = index {
        v = v.get(i)?.clone();
    }
    match v {
        toml::Value::Float(f) => Some(f),
        toml::Value::Integer(i) => Some(i as f64),
        _ => None,
    }
}

/// The specimen a test was run on: its configuration without σ3 and name.
fn specimen_key(t: &TestResult) -> Option<String> {
    let mut c = t.config.clone()?;
    if let Some(toml::Value::Table(test)) = c.get_mut("test") {
        test.remove("confining_pressure_kpa");
    }
    if let Some(toml::Value::Table(run)) = c.get_mut("run") {
        run.remove("name");
        run.remove("threads");
    }
    toml::to_string(&c).ok()
}

fn without_sigma3(label: &str) -> String {
    label
        .split(' ')
        .filter(|w| !w.starts_with("s3=") && !w.starts_with("confining_pressure_kpa="))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Reads every test folder and computes the fits. `outcomes`: this call's
/// runs (none for `triax report`).
pub fn collect(
    out: &Path,
    def: &StudyDef,
    tests: &[TestDef],
    outcomes: Option<&[TestOutcome]>,
) -> Result<Collected> {
    let results: Vec<TestResult> = tests
        .iter()
        .enumerate()
        .map(|(i, t)| read_test(out, def, t, outcomes.map(|o| &o[i])))
        .collect();
    let measured = match &def.measured_curve {
        Some(p) => Some(read_measured(Path::new(p))?),
        None => None,
    };
    let mut c = Collected {
        measured,
        ..Collected::default()
    };
    table(&mut c, &results);
    c.mohr = mohr_fits(def, &results);
    c.regressions = regressions(def, &results);
    c.repeats = repeat_checks(out, def, &results);
    c.configurations = configurations(&results);
    c.tests = results;
    Ok(c)
}

fn table(c: &mut Collected, results: &[TestResult]) {
    let mut varied: Vec<String> = Vec::new();
    for t in results {
        for (k, _) in &t.def.params {
            if !varied.contains(k) {
                varied.push(k.clone());
            }
        }
    }
    let mut extra = BTreeSet::new();
    for s in results.iter().filter_map(|t| t.summary.as_ref()) {
        if let Some(m) = s.as_object() {
            for (k, v) in m {
                let scalar = !v.is_object() && !v.is_array();
                if scalar
                    && !RESULT_FIELDS.contains(&k.as_str())
                    && !["status", "error", "name"].contains(&k.as_str())
                {
                    extra.insert(k.clone());
                }
            }
        }
    }
    let fields: Vec<String> = RESULT_FIELDS
        .iter()
        .map(|s| s.to_string())
        .chain(extra)
        .collect();
    c.columns = ["test", "group", "status"]
        .iter()
        .map(|s| s.to_string())
        .chain(varied.iter().cloned())
        .chain(["replicate".to_string(), "seed".to_string()])
        .chain(fields.iter().cloned())
        .chain(["error".to_string()])
        .collect();
    c.rows = results
        .iter()
        .map(|t| {
            let mut row = vec![t.def.name.clone(), t.def.group.clone(), t.status.clone()];
            for k in &varied {
                row.push(
                    t.def
                        .params
                        .iter()
                        .find(|(p, _)| p == k)
                        .map_or(String::new(), |(_, v)| param_cell(v)),
                );
            }
            row.push(t.def.replicate.to_string());
            row.push(t.seed.map_or(String::new(), |s| s.to_string()));
            for f in &fields {
                row.push(if f == "q_final_kpa" {
                    t.q_final_kpa().map_or(String::new(), format_float)
                } else {
                    t.summary
                        .as_ref()
                        .map_or(String::new(), |s| cell(&s[f.as_str()]))
                });
            }
            row.push(t.error.clone().unwrap_or_default());
            row
        })
        .collect();
}

fn mohr_fits(def: &StudyDef, results: &[TestResult]) -> Vec<MohrFitRow> {
    let mut sets: Vec<(String, Vec<&TestResult>)> = Vec::new();
    for t in results.iter().filter(|t| t.finished()) {
        let Some(key) = specimen_key(t) else { continue };
        match sets.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(t),
            None => sets.push((key, vec![t])),
        }
    }
    let mut fits = Vec::new();
    for (_, set) in sets {
        // Repeats would weigh a circle twice: the first run of each.
        let set: Vec<&TestResult> = set.into_iter().filter(|t| t.def.first_run()).collect();
        let circles: Vec<(f64, f64)> = set
            .iter()
            .filter_map(|t| {
                Some((
                    t.number("sigma3_at_peak_kpa")?,
                    t.number("sigma1_at_peak_kpa")?,
                ))
            })
            .collect();
        let distinct: BTreeSet<u64> = set
            .iter()
            .filter_map(|t| t.number("confining_pressure_kpa"))
            .map(f64::to_bits)
            .collect();
        if distinct.len() < 2 || circles.len() < 2 {
            continue;
        }
        let pa: Vec<(f64, f64)> = circles.iter().map(|(a, b)| (a * 1e3, b * 1e3)).collect();
        if let Some(f) = fit_mohr_coulomb(&pa, def.mohr_cohesion) {
            fits.push(MohrFitRow {
                label: format!(
                    "{} {}",
                    set[0].def.group.split(' ').next().unwrap_or(""),
                    without_sigma3(&set[0].def.label)
                )
                .trim()
                .to_string(),
                tests: set.iter().map(|t| t.def.name.clone()).collect(),
                circles,
                phi_deg: f.phi_deg,
                cohesion_kpa: f.cohesion_pa * 1e-3,
                r2: f.r2,
            });
        }
    }
    fits
}

/// The results regressed on the size parameter, with their axis labels.
pub const REGRESSED: [(&str, &str); 5] = [
    ("q_peak_kpa", "Peak deviatoric stress q_peak (kPa)"),
    ("friction_angle_deg", "Peak friction angle φ (°)"),
    (
        "q_peak_platen_kpa",
        "Peak deviatoric stress from the platens, q_peak (kPa)",
    ),
    (
        "friction_angle_platen_deg",
        "Peak friction angle, platens and cell pressure, φ (°)",
    ),
    ("dilatancy_angle_deg", "Dilatancy angle ψ (°)"),
];

/// Fewest points a trend line is fitted to: a line through two points is
/// exact whatever they are (R² = 1 says nothing), and leaves no degree of
/// freedom for the slope's standard error.
pub const MIN_REGRESSION_POINTS: usize = 3;

/// A test's label without its replicate and repeat (`d=4` for
/// `d=4 (replicate 2) (run 1)`).
fn configuration_label(label: &str) -> &str {
    [" (replicate ", " (run "]
        .iter()
        .filter_map(|m| label.find(m))
        .min()
        .map_or(label, |i| &label[..i])
}

/// The tests pooled per configuration (first runs only: an identical
/// repeat adds no information), in study order.
fn configurations(results: &[TestResult]) -> Vec<ConfigurationStats> {
    let mut out: Vec<ConfigurationStats> = Vec::new();
    let mut members: Vec<Vec<&TestResult>> = Vec::new();
    for t in results.iter().filter(|t| t.def.first_run()) {
        let at = out
            .iter()
            .position(|c| c.configuration == t.def.configuration)
            .unwrap_or_else(|| {
                out.push(ConfigurationStats {
                    configuration: t.def.configuration.clone(),
                    group: t.def.group.clone(),
                    label: configuration_label(&t.def.label).to_string(),
                    params: t.def.params.clone(),
                    tests: Vec::new(),
                    seeds: Vec::new(),
                    finished: 0,
                    stats: Vec::new(),
                });
                members.push(Vec::new());
                out.len() - 1
            });
        out[at].tests.push(t.def.name.clone());
        out[at].seeds.extend(t.seed);
        members[at].push(t);
    }
    for (c, m) in out.iter_mut().zip(members) {
        let done: Vec<&TestResult> = m.into_iter().filter(|t| t.finished()).collect();
        c.finished = done.len();
        c.stats = AGGREGATED
            .iter()
            .map(|(q, _)| {
                let v: Vec<f64> = done.iter().filter_map(|t| t.number(q)).collect();
                mean_interval(&v, CONFIDENCE)
            })
            .collect();
    }
    out
}

fn regressions(def: &StudyDef, results: &[TestResult]) -> Vec<RegressionRow> {
    let mut rows = Vec::new();
    for (bi, b) in def.blocks.iter().enumerate() {
        let Some(size) = &b.size_parameter else {
            continue;
        };
        let x_label = b.size_label.clone().unwrap_or_else(|| size.clone());
        let mut by_s3: Vec<(f64, Vec<&TestResult>)> = Vec::new();
        for t in results
            .iter()
            .filter(|t| t.def.block == bi && t.finished() && t.def.first_run())
        {
            let s3 = t.number("confining_pressure_kpa").unwrap_or(f64::NAN);
            match by_s3.iter_mut().find(|(s, _)| s.to_bits() == s3.to_bits()) {
                Some((_, v)) => v.push(t),
                None => by_s3.push((s3, vec![t])),
            }
        }
        for (s3, set) in by_s3 {
            for (q, _) in REGRESSED {
                // Every replicate is a point of its own (see `REGRESSION_NOTE`).
                let tagged: Vec<(&str, f64, f64)> = set
                    .iter()
                    .filter_map(|t| {
                        Some((
                            t.def.configuration.as_str(),
                            size_value(size, t)?,
                            t.number(q)?,
                        ))
                    })
                    .collect();
                if tagged.len() < MIN_REGRESSION_POINTS {
                    continue;
                }
                let points: Vec<(f64, f64)> = tagged.iter().map(|&(_, x, y)| (x, y)).collect();
                let (x, y): (Vec<f64>, Vec<f64>) = points.iter().copied().unzip();
                let Some(f) = linear_fit(&x, &y) else {
                    continue;
                };
                let mut configs: Vec<&str> = Vec::new();
                for (c, _, _) in &tagged {
                    if !configs.contains(c) {
                        configs.push(c);
                    }
                }
                let means = configs
                    .iter()
                    .filter_map(|c| {
                        let of: Vec<&(&str, f64, f64)> =
                            tagged.iter().filter(|(k, _, _)| k == c).collect();
                        let ys: Vec<f64> = of.iter().map(|p| p.2).collect();
                        let m = mean_interval(&ys, CONFIDENCE).filter(|m| m.n >= 2)?;
                        Some((of[0].1, m))
                    })
                    .collect();
                rows.push(RegressionRow {
                    block: b.group.clone(),
                    subgroup: format!("σ3 = {} kPa", format_float(s3)),
                    quantity: q.to_string(),
                    x_label: x_label.clone(),
                    slope_interval: slope_interval(&x, &y, &f, CONFIDENCE),
                    points,
                    slope: f.slope,
                    intercept: f.intercept,
                    r2: f.r2,
                    means,
                });
            }
        }
    }
    rows
}

fn comparable(s: &Value) -> Value {
    let mut s = s.clone();
    if let Some(m) = s.as_object_mut() {
        for f in MACHINE_FIELDS.iter().chain(&["name", "generation"]) {
            m.remove(*f);
        }
    }
    s
}

fn repeat_checks(out: &Path, def: &StudyDef, results: &[TestResult]) -> Vec<RepeatCheck> {
    if def.repeat < 2 {
        return Vec::new();
    }
    let mut checks = Vec::new();
    for first in results.iter().filter(|t| t.def.first_run()) {
        // The other runs of the same replicate of the same configuration.
        let others: Vec<&TestResult> = results
            .iter()
            .filter(|t| {
                !t.def.first_run()
                    && t.def.configuration == first.def.configuration
                    && t.def.replicate == first.def.replicate
            })
            .collect();
        let mut differences = Vec::new();
        let ts = |t: &TestResult| std::fs::read(out.join(&t.def.name).join("timeseries.csv")).ok();
        for o in &others {
            if !(first.finished() && o.finished()) {
                differences.push(format!(
                    "{} or {} did not finish",
                    first.def.name, o.def.name
                ));
                continue;
            }
            let (a, b) = (
                comparable(first.summary.as_ref().unwrap_or(&Value::Null)),
                comparable(o.summary.as_ref().unwrap_or(&Value::Null)),
            );
            if let (Some(a), Some(b)) = (a.as_object(), b.as_object()) {
                for (k, v) in a {
                    if b.get(k) != Some(v) {
                        differences.push(format!(
                            "{k}: {} vs {}",
                            cell(v),
                            b.get(k).map_or(String::new(), cell)
                        ));
                    }
                }
            }
            if ts(first) != ts(o) {
                differences.push(format!(
                    "timeseries.csv of {} and {} differ",
                    first.def.name, o.def.name
                ));
            }
        }
        checks.push(RepeatCheck {
            tests: std::iter::once(first)
                .chain(others)
                .map(|t| t.def.name.clone())
                .collect(),
            identical: differences.is_empty(),
            differences,
        });
    }
    checks
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// What the two late values of q in [`short_table`] are.
pub const Q_NOTE: &str = "q_residual: the mean q over the last 1% of axial strain \
(summary.json `analysis.residual_window_axial_strain`); q_final: q at the last shear record, \
i.e. at the final axial strain (`test.final_axial_strain`, 6% by default).";

/// The groups of the tests, in study order.
fn groups(c: &Collected) -> Vec<&str> {
    let mut groups: Vec<&str> = Vec::new();
    for t in &c.tests {
        if !groups.contains(&t.def.group.as_str()) {
            groups.push(&t.def.group);
        }
    }
    groups
}

/// The finished tests of each group, in study order (groups with no
/// finished test left out): the end-of-shear pictures of `summary.md` and
/// `report.html`.
pub fn finished_by_group(c: &Collected) -> Vec<(&str, Vec<&TestResult>)> {
    groups(c)
        .into_iter()
        .filter_map(|g| {
            let members: Vec<&TestResult> = c
                .tests
                .iter()
                .filter(|t| t.def.group == g && t.finished())
                .collect();
            (!members.is_empty()).then_some((g, members))
        })
        .collect()
}

/// The short per-test table (Markdown and HTML): header and cells.
pub fn short_table(c: &Collected) -> (Vec<String>, Vec<Vec<String>>) {
    let header = [
        "test",
        "group",
        "status",
        "seed",
        "σ3 (kPa)",
        "q_peak (kPa)",
        "ε1 at peak (%)",
        "q_residual (kPa)",
        "q_final (kPa)",
        "φ (°)",
        "q_peak, platens (kPa)",
        "φ, platens (°)",
        "ψ (°)",
        "E50 (MPa)",
        "E_i (MPa)",
        "porosity",
        "grains",
        "D50 (mm)",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows = c
        .tests
        .iter()
        .map(|t| {
            vec![
                t.def.name.clone(),
                t.def.group.clone(),
                t.status.clone(),
                t.seed.map_or("–".into(), |s| s.to_string()),
                fmt_opt(t.number("confining_pressure_kpa"), 0),
                fmt_opt(t.number("q_peak_kpa"), 1),
                fmt_opt(t.number("axial_strain_at_peak").map(|e| 100.0 * e), 2),
                fmt_opt(t.number("q_residual_kpa"), 1),
                fmt_opt(t.q_final_kpa(), 1),
                fmt_opt(t.number("friction_angle_deg"), 2),
                fmt_opt(t.number("q_peak_platen_kpa"), 1),
                fmt_opt(t.number("friction_angle_platen_deg"), 2),
                fmt_opt(t.number("dilatancy_angle_deg"), 2),
                fmt_opt(t.number("e50_mpa"), 2),
                fmt_opt(t.number("initial_modulus_mpa"), 2),
                fmt_opt(t.number("porosity"), 4),
                fmt_opt(t.number("n_particles"), 0),
                fmt_opt(t.number("d50_mm"), 2),
            ]
        })
        .collect();
    (header, rows)
}

fn md_table(out: &mut String, header: &[String], rows: &[Vec<String>]) {
    let esc = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let _ = writeln!(
        out,
        "| {} |",
        header
            .iter()
            .map(|h| esc(h))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
    for r in rows {
        let _ = writeln!(
            out,
            "| {} |",
            r.iter().map(|h| esc(h)).collect::<Vec<_>>().join(" | ")
        );
    }
    out.push('\n');
}

/// Mohr fits as a table.
pub fn mohr_table(c: &Collected) -> (Vec<String>, Vec<Vec<String>>) {
    let header = [
        "specimen",
        "tests",
        "σ3 at peak (kPa)",
        "φ (°)",
        "c (kPa)",
        "R²",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows = c
        .mohr
        .iter()
        .map(|m| {
            vec![
                m.label.clone(),
                m.tests.join(", "),
                m.circles
                    .iter()
                    .map(|(s3, _)| format!("{s3:.1}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                format!("{:.2}", m.phi_deg),
                format!("{:.2}", m.cohesion_kpa),
                format!("{:.4}", m.r2),
            ]
        })
        .collect();
    (header, rows)
}

/// How the regressions are fitted and what their intervals are.
pub const REGRESSION_NOTE: &str = "Least-squares lines fitted to every finished test's point, \
each replicate (seed) a point of its own, not to the configurations' means: with the same \
number of specimens at each x the line is the same as through the means, but the slope's \
standard error SE = √(SS_res / (n − 2) / Σ(x − x̄)²) then counts every specimen (n − 2 \
degrees of freedom instead of the number of configurations less 2) and the scatter between \
specimens enters it; a configuration with a failed replicate weighs each remaining specimen \
equally. The slope's 95% interval is slope ± t(0.975, n − 2)·SE (Student's t).";

/// What the per-configuration table of `summary.md` shows.
pub const REPLICATES_NOTE: &str = "Each cell: the mean of the configuration's finished \
replicates (specimens that differ only by the seed) ± the half-width of the 95% confidence \
interval of that mean, t(0.975, n − 1)·s/√n (Student's t, s the sample standard deviation); \
a single value when one replicate finished. The standard deviations and the interval ends are \
in results_by_configuration.csv.";

/// `slope ± half` with the slope's magnitude setting the digits.
fn slope_text(slope: f64, s: Option<&SlopeInterval>) -> (String, String) {
    match s {
        Some(s) => (
            format!("{:.3e}", s.standard_error),
            format!(
                "{:.4e} ± {:.3e} [{:.4e}, {:.4e}]",
                slope,
                s.half_width,
                slope - s.half_width,
                slope + s.half_width
            ),
        ),
        None => ("–".into(), "–".into()),
    }
}

/// Regressions as a table.
pub fn regression_table(c: &Collected) -> (Vec<String>, Vec<Vec<String>>) {
    let header = [
        "block",
        "σ3",
        "result",
        "against",
        "equation",
        "R²",
        "slope SE",
        "slope, 95% interval",
        "points",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows = c
        .regressions
        .iter()
        .map(|r| {
            vec![
                r.block.clone(),
                r.subgroup.clone(),
                r.quantity.clone(),
                r.x_label.clone(),
                format!(
                    "y = {:.6e} x {} {:.6e}",
                    r.slope,
                    if r.intercept < 0.0 { '−' } else { '+' },
                    r.intercept.abs()
                ),
                format!("{:.4}", r.r2),
            ]
            .into_iter()
            .chain({
                let (se, ci) = slope_text(r.slope, r.slope_interval.as_ref());
                [se, ci]
            })
            .chain([r.points.len().to_string()])
            .collect()
        })
        .collect();
    (header, rows)
}

/// Decimals of each [`AGGREGATED`] result in the tables.
const AGGREGATED_DIGITS: [usize; 8] = [1, 2, 1, 2, 2, 2, 2, 4];

/// `mean ± half-width`, or the mean alone for one value.
fn mean_text(m: Option<&MeanInterval>, digits: usize) -> String {
    match m {
        None => "–".into(),
        Some(m) => match m.half_width {
            Some(h) => format!("{:.digits$} ± {h:.digits$}", m.mean),
            None => format!("{:.digits$}", m.mean),
        },
    }
}

/// The configurations as a table (Markdown and HTML): mean ± 95%
/// half-interval of each [`AGGREGATED`] result.
pub fn configuration_table(c: &Collected) -> (Vec<String>, Vec<Vec<String>>) {
    let header = ["configuration", "group", "n", "seeds"]
        .iter()
        .map(|s| s.to_string())
        .chain(AGGREGATED.iter().map(|(_, h)| h.to_string()))
        .collect();
    let rows = c
        .configurations
        .iter()
        .map(|k| {
            let seeds: Vec<String> = k.seeds.iter().map(u64::to_string).collect();
            [
                k.configuration.clone(),
                k.group.clone(),
                format!("{} of {}", k.finished, k.tests.len()),
                seeds.join(", "),
            ]
            .into_iter()
            .chain(
                k.stats
                    .iter()
                    .zip(AGGREGATED_DIGITS)
                    .map(|(m, d)| mean_text(m.as_ref(), d)),
            )
            .collect()
        })
        .collect();
    (header, rows)
}

/// `results_by_configuration.csv`: one row per configuration: its name,
/// group, label, varied keys, tests, seeds, finished count, then per
/// [`AGGREGATED`] result `_n`, `_mean`, `_sd`, `_ci95_low`, `_ci95_high`
/// (empty where undefined: no sd and no interval for one value).
fn by_configuration_csv(c: &Collected) -> String {
    let mut varied: Vec<&str> = Vec::new();
    for k in &c.configurations {
        for (p, _) in &k.params {
            if !varied.contains(&p.as_str()) {
                varied.push(p);
            }
        }
    }
    let mut header: Vec<String> = ["configuration", "group", "label"]
        .iter()
        .map(|s| s.to_string())
        .chain(varied.iter().map(|s| s.to_string()))
        .chain(["tests", "seeds", "n"].iter().map(|s| s.to_string()))
        .collect();
    for (q, _) in AGGREGATED {
        for suffix in ["n", "mean", "sd", "ci95_low", "ci95_high"] {
            header.push(format!("{q}_{suffix}"));
        }
    }
    let mut text = String::new();
    let line = |text: &mut String, row: &[String]| {
        let _ = writeln!(
            text,
            "{}",
            row.iter()
                .map(|s| csv_field(s))
                .collect::<Vec<_>>()
                .join(",")
        );
    };
    line(&mut text, &header);
    let num = |v: Option<f64>| v.map_or(String::new(), format_float);
    for k in &c.configurations {
        let mut row = vec![k.configuration.clone(), k.group.clone(), k.label.clone()];
        for p in &varied {
            row.push(
                k.params
                    .iter()
                    .find(|(q, _)| q == p)
                    .map_or(String::new(), |(_, v)| param_cell(v)),
            );
        }
        row.push(k.tests.join(" "));
        row.push(
            k.seeds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(" "),
        );
        row.push(k.finished.to_string());
        for m in &k.stats {
            row.push(m.map_or(0, |m| m.n).to_string());
            row.push(num(m.map(|m| m.mean)));
            row.push(num(m.and_then(|m| m.sd)));
            row.push(num(m.and_then(|m| m.low())));
            row.push(num(m.and_then(|m| m.high())));
        }
        line(&mut text, &row);
    }
    text
}

/// Writes `results.csv`, `plots/` and `summary.md`; records the plots in `c`.
pub fn write_all(out: &Path, def: &StudyDef, c: &mut Collected) -> Result<()> {
    let mut csv = String::new();
    for row in std::iter::once(&c.columns).chain(&c.rows) {
        let _ = writeln!(
            csv,
            "{}",
            row.iter()
                .map(|s| csv_field(s))
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    let path = out.join("results.csv");
    std::fs::write(&path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    let path = out.join(BY_CONFIGURATION_FILE);
    std::fs::write(&path, by_configuration_csv(c))
        .with_context(|| format!("cannot write {}", path.display()))?;
    c.plots = write_plots(out, def, c)?;
    let path = out.join("summary.md");
    std::fs::write(&path, summary_md(def, c))
        .with_context(|| format!("cannot write {}", path.display()))
}

fn summary_md(def: &StudyDef, c: &Collected) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Study `{}`\n", def.name);
    if !def.description.is_empty() {
        let _ = writeln!(md, "{}\n", def.description);
    }
    let finished = c.tests.iter().filter(|t| t.finished()).count();
    let _ = writeln!(
        md,
        "{} tests, {finished} finished. Full results: `results.csv`; per configuration: \
         `{BY_CONFIGURATION_FILE}`.\n",
        c.tests.len()
    );
    if !def.sets.is_empty() {
        let _ = writeln!(md, "Base overrides: `{}`\n", def.sets.join("`, `"));
    }
    let _ = writeln!(md, "## Tests\n");
    let (h, r) = short_table(c);
    md_table(&mut md, &h, &r);
    let _ = writeln!(md, "{Q_NOTE}\n");
    if def.has_replicates() {
        let _ = writeln!(md, "## Replicates: mean ± 95% interval per configuration\n");
        let (h, r) = configuration_table(c);
        md_table(&mut md, &h, &r);
        let _ = writeln!(md, "{REPLICATES_NOTE}\n");
    }
    if !c.mohr.is_empty() {
        let _ = writeln!(
            md,
            "## Mohr–Coulomb envelopes at peak ({})\n",
            if def.mohr_cohesion {
                "with cohesion"
            } else {
                "through the origin"
            }
        );
        let (h, r) = mohr_table(c);
        md_table(&mut md, &h, &r);
    }
    if !c.regressions.is_empty() {
        let _ = writeln!(md, "## Regressions on the size parameter\n");
        let (h, r) = regression_table(c);
        md_table(&mut md, &h, &r);
        let _ = writeln!(md, "{REGRESSION_NOTE}\n");
    }
    if !c.repeats.is_empty() {
        let _ = writeln!(md, "## Repeats\n");
        for r in &c.repeats {
            let _ = writeln!(
                md,
                "- {}: {}",
                r.tests.join(" / "),
                if r.identical {
                    "identical".to_string()
                } else {
                    format!("DIFFER: {}", r.differences.join("; "))
                }
            );
        }
        md.push('\n');
    }
    let failed: Vec<&TestResult> = c.tests.iter().filter(|t| t.status == "failed").collect();
    if !failed.is_empty() {
        let _ = writeln!(md, "## Failed tests\n");
        for t in failed {
            let _ = writeln!(
                md,
                "- `{}`: {}",
                t.def.name,
                t.error.as_deref().unwrap_or("(no message)")
            );
        }
        md.push('\n');
    }
    if !c.plots.is_empty() {
        let _ = writeln!(md, "## Plots\n");
        for p in &c.plots {
            let _ = writeln!(md, "- [{}]({}.svg)", p.title, p.stem);
        }
        md.push('\n');
    }
    pictures_md(&mut md, c);
    md
}

/// The end-of-shear pictures of the finished tests, per group, as links
/// relative to the study folder (a missing one is said to be missing).
fn pictures_md(md: &mut String, c: &Collected) {
    let groups = finished_by_group(c);
    if groups.is_empty() {
        return;
    }
    let _ = writeln!(md, "## Final pictures\n");
    for (g, members) in groups {
        let _ = writeln!(md, "### {g}\n");
        for t in members {
            let links: Vec<String> = t
                .pictures
                .iter()
                .map(|p| {
                    if p.present {
                        format!("[{}]({})", p.name, p.path)
                    } else {
                        format!("{} missing (`{}`)", p.name, p.path)
                    }
                })
                .collect();
            let _ = writeln!(
                md,
                "- `{}` ({}): {}",
                t.def.name,
                t.def.label,
                links.join(", ")
            );
        }
        md.push('\n');
    }
}

fn write_plots(out: &Path, def: &StudyDef, c: &Collected) -> Result<Vec<PlotRef>> {
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut plots = Vec::new();
    let mut add = |stem: String, title: String, section: &'static str| {
        plots.push(PlotRef {
            stem: format!("plots/{stem}"),
            title,
            section,
        });
    };
    // Overlays per group, in study order.
    for g in groups(c) {
        let members: Vec<&TestResult> = c
            .tests
            .iter()
            .filter(|t| t.def.group == g && !t.curve.is_empty())
            .collect();
        if members.is_empty() {
            continue;
        }
        let mut q: Vec<Series> = members
            .iter()
            .map(|t| {
                Series::line(
                    t.def.label.clone(),
                    t.curve.iter().map(|p| (100.0 * p.0, p.2)).collect(),
                )
            })
            .collect();
        if let Some(m) = &c.measured {
            q.push(Series::points(
                "measured",
                m.iter().map(|p| (100.0 * p.0, p.1)).collect(),
            ));
        }
        let stem = sanitize(&format!("q_axial_strain_{g}"));
        line_plot(
            &dir.join(&stem),
            &format!("Deviatoric stress: {g}"),
            "Axial strain ε1 (%)",
            "Deviatoric stress q (kPa)",
            &q,
            PlotOptions::default(),
        )?;
        add(stem, format!("q–ε1, {g}"), "Stress–strain");
        let ev: Vec<Series> = members
            .iter()
            .map(|t| {
                Series::line(
                    t.def.label.clone(),
                    t.curve.iter().map(|p| (100.0 * p.0, 100.0 * p.1)).collect(),
                )
            })
            .collect();
        let stem = sanitize(&format!("volumetric_strain_{g}"));
        line_plot(
            &dir.join(&stem),
            &format!("Volumetric strain (compression positive): {g}"),
            "Axial strain ε1 (%)",
            "Volumetric strain εv (%)",
            &ev,
            PlotOptions::default(),
        )?;
        add(stem, format!("εv–ε1, {g}"), "Stress–strain");
    }
    // Grain-size curves per block, one per distinct gradation.
    for (bi, b) in def.blocks.iter().enumerate() {
        let mut seen: Vec<String> = Vec::new();
        let mut series = Vec::new();
        for t in c
            .tests
            .iter()
            .filter(|t| t.def.block == bi && !t.grading.is_empty())
        {
            let key = t
                .config
                .as_ref()
                .and_then(|c| c.get("specimen")?.get("gradation").map(|g| g.to_string()))
                .unwrap_or_default();
            if seen.contains(&key) {
                continue;
            }
            seen.push(key);
            series.push(Series::line(
                without_sigma3(&t.def.label),
                t.grading.clone(),
            ));
        }
        if series.is_empty() {
            continue;
        }
        let stem = sanitize(&format!("grading_{}", b.group));
        line_plot(
            &dir.join(&stem),
            &format!("Grain-size distribution: {}", b.group),
            "Grain diameter (mm)",
            "Percent passing by volume (%)",
            &series,
            PlotOptions {
                log_x: true,
                y_range: Some((0.0, 100.0)),
                ..PlotOptions::default()
            },
        )?;
        add(stem, format!("grain-size curves, {}", b.group), "Specimens");
    }
    // Mohr circles at peak with the envelope.
    for (i, m) in c.mohr.iter().enumerate() {
        let circles: Vec<MohrCircle> = m
            .circles
            .iter()
            .map(|&(s3, s1)| MohrCircle {
                label: format!("σ3 = {s3:.1} kPa"),
                sigma3_kpa: s3,
                sigma1_kpa: s1,
            })
            .collect();
        let stem = format!("mohr_{:02}", i + 1);
        mohr_plot(
            &dir.join(&stem),
            &format!("Mohr circles at peak: {}", m.label),
            &circles,
            Some(MohrEnvelope {
                friction_angle_deg: m.phi_deg,
                cohesion_kpa: m.cohesion_kpa,
            }),
            PlotOptions::default(),
        )?;
        add(
            stem,
            format!("Mohr circles and envelope, {}", m.label),
            "Strength",
        );
    }
    // q_peak, φ, ψ against the size parameter.
    for b in &def.blocks {
        for (q, y_label) in REGRESSED {
            let groups: Vec<ScatterGroup> = c
                .regressions
                .iter()
                .filter(|r| r.block == b.group && r.quantity == q)
                .map(|r| ScatterGroup {
                    label: r.subgroup.clone(),
                    points: r.points.clone(),
                    fit: Some(LineFit {
                        slope: r.slope,
                        intercept: r.intercept,
                        r_squared: r.r2,
                    }),
                    error_bars: r
                        .means
                        .iter()
                        .filter_map(|(x, m)| {
                            Some(ErrorBar {
                                x: *x,
                                mean: m.mean,
                                low: m.low()?,
                                high: m.high()?,
                            })
                        })
                        .collect(),
                })
                .collect();
            let Some(first) = c
                .regressions
                .iter()
                .find(|r| r.block == b.group && r.quantity == q)
            else {
                continue;
            };
            let stem = sanitize(&format!("{q}_vs_size_{}", b.group));
            scatter_fit_plot(
                &dir.join(&stem),
                &format!("{y_label} against {}: {}", first.x_label, b.group),
                &first.x_label,
                y_label,
                &groups,
                PlotOptions::default(),
            )?;
            add(
                stem,
                format!("{q} against {}, {}", first.x_label, b.group),
                "Regressions",
            );
        }
    }
    Ok(plots)
}

/// A study folder made by hand for the collection and report tests: two
/// finished tests of one group (a string parameter varied), the first with
/// both pictures, a `q_final_kpa` in its summary and a shear curve, the second
/// without `section.png` and with an older summary that lacks `q_final_kpa`.
#[cfg(test)]
pub(crate) mod fixture {
    use std::path::{Path, PathBuf};

    use serde_json::json;

    use super::super::definition::{StudyDef, TestDef};

    /// The study of the fixture.
    pub const STUDY: &str = r#"
[study]
name = "fixture"
[base]
test.confining_pressure_kpa = 100.0
[vary]
group = "wall"
test.boundary = ["membrane", "rigid-cylinder"]
"#;

    /// An RGB PNG of `w` x `h` pixels, pixel (x, y) = (x, y, 7) mod 256.
    pub fn png(w: u32, h: u32) -> Vec<u8> {
        let data: Vec<u8> = (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| [x as u8, y as u8, 7]))
            .collect();
        let mut bytes = Vec::new();
        let mut e = png::Encoder::new(&mut bytes, w, h);
        e.set_color(png::ColorType::Rgb);
        e.set_depth(png::BitDepth::Eight);
        let mut wr = e.write_header().unwrap();
        wr.write_image_data(&data).unwrap();
        wr.finish().unwrap();
        bytes
    }

    fn write(path: &Path, data: impl AsRef<[u8]>) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, data).unwrap();
    }

    /// Writes the study folder under the system's temp folder.
    pub fn study(tag: &str) -> (PathBuf, StudyDef, Vec<TestDef>) {
        let out = std::env::temp_dir().join(format!("triax-collect-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let def = StudyDef::from_toml_str(STUDY, "fixture", None).unwrap();
        let tests = def.tests().unwrap();
        for (i, t) in tests.iter().enumerate() {
            let dir = out.join(&t.name);
            write(
                &dir.join(crate::outdir::MARKER),
                r#"{"program": "triax", "kind": "run", "status": "finished"}"#,
            );
            let mut summary = json!({
                "q_peak_kpa": 120.0 + i as f64,
                "q_residual_kpa": 100.5,
                "confining_pressure_kpa": 100.0,
                "status": "finished",
            });
            if i == 0 {
                summary["q_final_kpa"] = json!(98.26);
            }
            write(&dir.join("summary.json"), summary.to_string());
            write(
                &dir.join("timeseries.csv"),
                "step,stage,axial_strain,volumetric_strain,q_kpa\n\
                 10,consolidate,0,0,0\n\
                 20,shear,0,0,0\n\
                 30,shear,0.03,0.001,121\n\
                 40,shear,0.06,-0.002,97.5\n",
            );
            write(&dir.join("plots/outside.png"), png(40, 20));
            if i == 0 {
                write(&dir.join("plots/section.png"), png(40, 20));
            }
        }
        (out, def, tests)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_string_parameter_is_written_once_and_quoted_only_when_needed() {
        let s = |v: &str| csv_field(&param_cell(&toml::Value::String(v.into())));
        assert_eq!(s("uniform"), "uniform");
        assert_eq!(s("a,b"), "\"a,b\"");
        assert_eq!(s("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field(&param_cell(&toml::Value::Float(0.5))), "0.5");
        let arr = toml::Value::Array(vec![toml::Value::Float(4.0), toml::Value::Float(12.0)]);
        assert_eq!(csv_field(&param_cell(&arr)), "\"[4.0, 12.0]\"");
    }

    #[test]
    fn results_csv_has_clean_strings_and_q_final_beside_the_other_q() {
        let (out, def, tests) = fixture::study("csv");
        let mut c = collect(&out, &def, &tests, None).unwrap();
        write_all(&out, &def, &mut c).unwrap();
        let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
        let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let col = |n: &str| rows[0].iter().position(|c| *c == n).unwrap();
        assert_eq!(col("q_final_kpa"), col("q_residual_kpa") + 1);
        assert_eq!(col("q_residual_kpa"), col("q_peak_kpa") + 2);
        assert_eq!(rows[1][col("test.boundary")], "membrane");
        assert_eq!(rows[2][col("test.boundary")], "rigid-cylinder");
        assert!(!text.contains('"'), "nothing here needs quoting:\n{text}");
        // From summary.json, else the last shear row of timeseries.csv.
        assert_eq!(rows[1][col("q_final_kpa")], "98.26");
        assert_eq!(rows[2][col("q_final_kpa")], "97.5");
        assert_eq!(
            rows[0].iter().filter(|c| **c == "q_final_kpa").count(),
            1,
            "not repeated among the extra fields"
        );
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn trend_lines_need_three_points_and_fit_both_peak_conventions() {
        let text = "[study]\nname = \"mu\"\n[vary]\ngroup = \"mu\"\n\
                    size_parameter = \"contact.friction\"\n\
                    contact.friction = [0.2, 0.4, 0.6]\n\
                    test.confining_pressure_kpa = [100.0, 200.0]\n";
        let def = StudyDef::from_toml_str(text, "mu.toml", None).unwrap();
        let tests = def.tests().unwrap();
        // Exact lines: q = 100 + 50 μ and φ = 20 + 10 μ at 100 kPa, with the
        // platens' values 10% and 2° above; at 200 kPa one test is not run.
        let results: Vec<TestResult> = tests
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let mu = t.params[0].1.as_float().unwrap();
                let s3 = t.params[1].1.as_float().unwrap();
                let summary = serde_json::json!({
                    "confining_pressure_kpa": s3,
                    "q_peak_kpa": 100.0 + 50.0 * mu,
                    "q_peak_platen_kpa": 1.1 * (100.0 + 50.0 * mu),
                    "friction_angle_deg": 20.0 + 10.0 * mu,
                    "friction_angle_platen_deg": 22.0 + 10.0 * mu,
                    "dilatancy_angle_deg": 5.0 + mu * mu,
                });
                TestResult {
                    def: t.clone(),
                    status: if i == 5 { "not run" } else { "finished" }.into(),
                    error: None,
                    summary: Some(summary),
                    config: toml::from_str(&toml::to_string(&def.test_config(t).unwrap()).unwrap())
                        .ok(),
                    curve: Vec::new(),
                    grading: Vec::new(),
                    pictures: Vec::new(),
                    seed: Some(1),
                }
            })
            .collect();
        let rows = regressions(&def, &results);
        // Two finished tests at 200 kPa: no line for them.
        assert!(rows.iter().all(|r| r.subgroup == "σ3 = 100 kPa"));
        let quantities: Vec<&str> = rows.iter().map(|r| r.quantity.as_str()).collect();
        assert_eq!(quantities, REGRESSED.map(|(q, _)| q));
        let get = |q: &str| rows.iter().find(|r| r.quantity == q).unwrap();
        for (q, slope, intercept) in [
            ("q_peak_kpa", 50.0, 100.0),
            ("q_peak_platen_kpa", 55.0, 110.0),
            ("friction_angle_deg", 10.0, 20.0),
            ("friction_angle_platen_deg", 10.0, 22.0),
        ] {
            let r = get(q);
            assert!((r.slope - slope).abs() < 1e-9, "{q}: slope {}", r.slope);
            assert!((r.intercept - intercept).abs() < 1e-9, "{q}");
            assert!((r.r2 - 1.0).abs() < 1e-12, "{q}: R² {}", r.r2);
        }
        // A curved trend is not a perfect line.
        assert!(get("dilatancy_angle_deg").r2 < 0.999);
    }

    /// Three seeds of μ = 0.2, 0.4, 0.6 at 100 kPa, q = 100 + 50 μ + e with
    /// e = −10, 0, +10 for replicates 1, 2, 3 (φ likewise, 20 + 10 μ ± 1),
    /// with `unfinished_last` the μ = 0.6 configuration's third replicate unfinished.
    fn replicated(unfinished_last: bool) -> (StudyDef, Vec<TestResult>) {
        let text = "[study]\nname = \"rep\"\nreplicates = 3\n[vary]\ngroup = \"mu\"\n\
                    size_parameter = \"contact.friction\"\n\
                    contact.friction = [0.2, 0.4, 0.6]\n";
        let def = StudyDef::from_toml_str(text, "rep.toml", None).unwrap();
        let tests = def.tests().unwrap();
        let results = tests
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let mu = t.params[0].1.as_float().unwrap();
                let e = [-10.0, 0.0, 10.0][t.replicate as usize - 1];
                let summary = serde_json::json!({
                    "confining_pressure_kpa": 100.0,
                    "q_peak_kpa": 100.0 + 50.0 * mu + e,
                    "friction_angle_deg": 20.0 + 10.0 * mu + e / 10.0,
                    "porosity": 0.38,
                });
                let cfg = def.test_config(t).unwrap();
                TestResult {
                    def: t.clone(),
                    status: if unfinished_last && i == tests.len() - 1 {
                        "running"
                    } else {
                        "finished"
                    }
                    .into(),
                    error: None,
                    summary: Some(summary),
                    seed: Some(cfg.specimen.seed),
                    config: toml::from_str(&toml::to_string(&cfg).unwrap()).ok(),
                    curve: Vec::new(),
                    grading: Vec::new(),
                    pictures: Vec::new(),
                }
            })
            .collect();
        (def, results)
    }

    #[test]
    fn replicates_are_pooled_per_configuration_with_their_t_interval() {
        let (_, results) = replicated(false);
        let confs = configurations(&results);
        assert_eq!(confs.len(), 3);
        let k = &confs[1];
        assert_eq!(k.configuration, "mu-02-0.4");
        assert_eq!(k.tests, ["mu-02-0.4", "mu-02-0.4-s2", "mu-02-0.4-s3"]);
        assert_eq!(k.seeds, [1, 2, 3]);
        assert_eq!((k.finished, k.label.as_str()), (3, "friction=0.4"));
        // q: 110, 120, 130: mean 120, s = 10, half = t(0.975, 2)·10/√3.
        let q = k.stats[0].unwrap();
        assert_eq!(q.n, 3);
        assert!((q.mean - 120.0).abs() < 1e-9);
        assert!((q.sd.unwrap() - 10.0).abs() < 1e-9);
        let half = 4.302_653 * 10.0 / 3.0_f64.sqrt();
        assert!((q.half_width.unwrap() - half).abs() < 1e-4, "{q:?}");
        // A result no summary has is no statistic; one all equal has s = 0.
        let at = |name: &str| AGGREGATED.iter().position(|(q, _)| *q == name).unwrap();
        assert!(k.stats[at("dilatancy_angle_secant_deg")].is_none());
        assert!(k.stats[at("porosity")].unwrap().sd.unwrap() < 1e-15);
        // The table: one row per configuration, the interval's ends.
        let c = Collected {
            configurations: confs,
            ..Collected::default()
        };
        let csv = by_configuration_csv(&c);
        let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 4);
        let col = |n: &str| rows[0].iter().position(|c| *c == n).unwrap();
        let row = &rows[2];
        assert_eq!(row[col("configuration")], "mu-02-0.4");
        assert_eq!(row[col("contact.friction")], "0.4");
        assert_eq!(row[col("seeds")], "1 2 3");
        assert_eq!(row[col("n")], "3");
        let num = |n: &str| row[col(n)].parse::<f64>().unwrap();
        assert!((num("q_peak_kpa_mean") - 120.0).abs() < 1e-9);
        assert!((num("q_peak_kpa_sd") - 10.0).abs() < 1e-9);
        assert!((num("q_peak_kpa_ci95_low") - (120.0 - half)).abs() < 1e-4);
        assert!((num("q_peak_kpa_ci95_high") - (120.0 + half)).abs() < 1e-4);
        assert_eq!(row[col("dilatancy_angle_secant_deg_n")], "0");
        assert_eq!(row[col("dilatancy_angle_secant_deg_mean")], "");
        let (h, r) = configuration_table(&c);
        let q = h.iter().position(|h| h == "q_peak (kPa)").unwrap();
        assert_eq!(r[1][q], format!("120.0 ± {half:.1}"));
        assert_eq!(r[1][2], "3 of 3");
    }

    /// The line through all nine replicate points is q = 100 + 50 μ (the
    /// noise −10, 0, +10 is the same at each μ, so it sums to zero against
    /// x − x̄); SS_res = 3·(100 + 0 + 100) = 600 on 9 − 2 = 7 degrees of
    /// freedom, Σ(x − x̄)² = 3·(0.04 + 0 + 0.04) = 0.24, so
    /// SE = √(600/7/0.24) = 18.898 and the half-width is t(0.975, 7) = 2.364624
    /// times that.
    #[test]
    fn regressions_fit_every_replicate_with_the_slopes_interval_and_error_bars() {
        let (def, results) = replicated(false);
        let rows = regressions(&def, &results);
        let r = rows.iter().find(|r| r.quantity == "q_peak_kpa").unwrap();
        assert_eq!(r.points.len(), 9);
        assert!((r.slope - 50.0).abs() < 1e-9 && (r.intercept - 100.0).abs() < 1e-9);
        let s = r.slope_interval.unwrap();
        assert_eq!(s.dof, 7);
        let se = (600.0_f64 / 7.0 / 0.24).sqrt();
        assert!((s.standard_error - se).abs() < 1e-9, "{s:?}");
        assert!((s.half_width - 2.364_624 * se).abs() < 1e-4, "{s:?}");
        // An error bar per μ: the mean and its 95% interval.
        assert_eq!(r.means.len(), 3);
        let (x, m) = r.means[2];
        assert_eq!(x, 0.6);
        assert!((m.mean - 130.0).abs() < 1e-9);
        assert!((m.half_width.unwrap() - 4.302_653 * 10.0 / 3.0_f64.sqrt()).abs() < 1e-4);
        let c = Collected {
            regressions: rows.clone(),
            ..Collected::default()
        };
        let (h, t) = regression_table(&c);
        let ci = h.iter().position(|h| h == "slope, 95% interval").unwrap();
        assert!(t[0][ci].starts_with("5.0000e1 ± 4.469e1"), "{}", t[0][ci]);
        // One replicate unfinished: eight points, no bar needs three.
        let (def, results) = replicated(true);
        let rows = regressions(&def, &results);
        let r = rows.iter().find(|r| r.quantity == "q_peak_kpa").unwrap();
        assert_eq!(r.points.len(), 8);
        assert_eq!(r.means.len(), 3);
        assert_eq!(r.means[2].1.n, 2);
        assert_eq!(r.slope_interval.unwrap().dof, 6);
        let confs = configurations(&results);
        assert_eq!((confs[2].finished, confs[2].tests.len()), (2, 3));
    }

    #[test]
    fn an_unfinished_test_has_no_final_q_from_its_partial_curve() {
        let (out, def, tests) = fixture::study("unfinished");
        let second = out.join(&tests[1].name);
        std::fs::write(
            second.join(crate::outdir::MARKER),
            r#"{"program": "triax", "kind": "run", "status": "running"}"#,
        )
        .unwrap();
        let c = collect(&out, &def, &tests, None).unwrap();
        assert_eq!(c.tests[1].status, "running");
        assert_eq!(c.tests[1].q_final_kpa(), None);
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn summary_md_shows_q_final_and_links_the_pictures_of_each_finished_test() {
        let (out, def, tests) = fixture::study("md");
        let mut c = collect(&out, &def, &tests, None).unwrap();
        assert_eq!(c.tests[0].pictures.len(), PICTURES.len());
        assert!(c.tests[0].pictures.iter().all(|p| p.present));
        assert!(!c.tests[1].pictures[1].present);
        let (h, r) = short_table(&c);
        let q = h.iter().position(|h| h == "q_final (kPa)").unwrap();
        assert_eq!(h[q - 1], "q_residual (kPa)");
        assert_eq!((r[0][q].as_str(), r[1][q].as_str()), ("98.3", "97.5"));
        write_all(&out, &def, &mut c).unwrap();
        let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
        let (a, b) = (&tests[0].name, &tests[1].name);
        for link in [
            format!("[outside]({a}/plots/outside.png)"),
            format!("[section]({a}/plots/section.png)"),
            format!("[outside]({b}/plots/outside.png)"),
            format!("section missing (`{b}/plots/section.png`)"),
        ] {
            assert!(md.contains(&link), "{link} in\n{md}");
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}
