//! The built-in studies of SPEC §7, after the design of Pham, Zaman & Vu
//! (2021): all on a 70 mm x 140 mm specimen at porosity 0.38; and `boundary`,
//! the membrane against a rigid cylinder on the same specimens (issue 9).

use anyhow::{bail, Result};

use super::definition::{Mode, StudyDef, VaryBlock};

/// Preset names, in `--help` order.
pub const NAMES: [&str; 9] = [
    "sensitivity-stiffness",
    "sensitivity-friction",
    "validation",
    "case1",
    "case2",
    "case3",
    "case4",
    "paper",
    "boundary",
];

/// The presets that `paper` gathers: the reference paper's design.
const PAPER_PARTS: [&str; 7] = [
    "sensitivity-stiffness",
    "sensitivity-friction",
    "validation",
    "case1",
    "case2",
    "case3",
    "case4",
];

/// Effective modulus E* of case1–case4, Pa: the paper's "contact
/// deformability method" (kn = π r² E*/(R1 + R2), r the smaller radius,
/// ks = kn/κ*; SPEC §2), so kn grows with the grain size. 1e9/π gives kn =
/// 1e6 N/m between two 4 mm grains, the calibration point's stiffness
/// (the sensitivity studies' reference value), and 1.5, 2, 2.5, 3e6 N/m
/// between equal 6, 8, 10, 12 mm grains. Override with `--set`.
pub const CASE_EFFECTIVE_MODULUS_PA: f64 = 1.0e9 / std::f64::consts::PI;
/// κ* = kn/ks of case1–case4 (the deformability method): ks = kn, as the
/// paper's direct-stiffness runs and the calibration had.
pub const CASE_STIFFNESS_RATIO: f64 = 1.0;
/// Direct contact stiffness (kn = ks), N/m, of `boundary`: one value for
/// every size, the 4 mm calibration point's. That study compares two lateral
/// boundaries on the same packings, which the stiffness method does not
/// enter; it keeps the direct values its results were measured with
/// (docs/validation.md).
pub const BOUNDARY_KN_N_PER_M: f64 = 1.0e6;
/// Grain friction coefficient of case1–case4. Under the converged shear
/// protocol (issue 18) friction alone cannot reach the paper's calibration
/// point: φ (platens) saturates near 29.5° however large μ is
/// (docs/paper-reproduction.md), because free spheres roll instead of
/// sliding. The cases therefore pair a realistic μ = 0.5 with rolling
/// resistance, [`CASE_ROLLING_FRICTION`].
pub const CASE_FRICTION: f64 = 0.5;
/// Rolling friction coefficient μ_r of case1–case4 (PFC's rrlinear),
/// calibrated on the uniform 4 mm specimen at 150 kPa with μ = 0.5: the
/// μ_r sweep 0–0.3 interpolates to the paper's q_peak 435 kPa at 0.148 and
/// φ 36.3° at 0.151, and a run at 0.15 gave 439.2 kPa and 36.45° from the
/// platens (docs/validation.md, "Rolling resistance in the triaxial
/// test"). The paper's own model (linear contacts, no rolling moment) is
/// `--set contact.rolling_friction=0 --set contact.friction=..`.
pub const CASE_ROLLING_FRICTION: f64 = 0.15;

fn f(v: &[f64]) -> Vec<toml::Value> {
    v.iter().map(|x| toml::Value::Float(*x)).collect()
}

fn arrays(rows: &[[f64; 2]]) -> Vec<toml::Value> {
    rows.iter().map(|r| toml::Value::Array(f(r))).collect()
}

fn strings(v: &[&str]) -> Vec<toml::Value> {
    v.iter()
        .map(|s| toml::Value::String((*s).to_string()))
        .collect()
}

fn block(group: &str, mode: Mode, params: Vec<(&str, Vec<toml::Value>)>) -> VaryBlock {
    VaryBlock {
        group: group.into(),
        mode,
        params: params
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        labels: Vec::new(),
        split_by: Vec::new(),
        size_parameter: None,
        size_label: None,
        replicates: None,
    }
}

fn study(name: &str, description: &str, base: toml::Table, blocks: Vec<VaryBlock>) -> StudyDef {
    StudyDef {
        name: name.into(),
        description: description.into(),
        base,
        sets: Vec::new(),
        mohr_cohesion: false,
        repeat: 1,
        replicates: 1,
        measured_curve: None,
        blocks,
    }
}

fn sensitivity_stiffness() -> StudyDef {
    let k: Vec<f64> = [0.1, 0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|x| x * 1.0e6)
        .collect();
    let mut b = block(
        "stiffness",
        Mode::Zip,
        vec![("contact.kn_n_per_m", f(&k)), ("contact.ks_n_per_m", f(&k))],
    );
    b.labels = ["0.1", "0.25", "0.5", "0.75", "1.0"]
        .iter()
        .map(|s| format!("kn=ks={s}e6"))
        .collect();
    b.size_parameter = Some("contact.kn_n_per_m".into());
    b.size_label = Some("kn = ks (N/m)".into());
    let mut base = base(1.0e6, 0.3);
    set(&mut base, "test", "confining_pressure_kpa", 100.0);
    study(
        "sensitivity-stiffness",
        "Sensitivity to the contact stiffness: kn = ks = 1e6 N/m x {0.1, 0.25, 0.5, 0.75, 1.0}, \
         μ = 0.3, σ3 = 100 kPa (Pham, Zaman & Vu 2021).",
        base,
        vec![b],
    )
}

fn sensitivity_friction() -> StudyDef {
    let mu: Vec<f64> = [1.0, 1.33, 2.33, 3.33, 5.0]
        .iter()
        .map(|x| x * 0.3)
        .collect();
    let mut b = block(
        "friction",
        Mode::Product,
        vec![("contact.friction", f(&mu))],
    );
    b.size_parameter = Some("contact.friction".into());
    b.size_label = Some("friction coefficient μ".into());
    let mut base = base(1.0e6, 0.3);
    set(&mut base, "test", "confining_pressure_kpa", 100.0);
    study(
        "sensitivity-friction",
        "Sensitivity to the grain friction: μ = 0.3 x {1, 1.33, 2.33, 3.33, 5}, kn = ks = 1e6 N/m, \
         σ3 = 100 kPa (Pham, Zaman & Vu 2021).",
        base,
        vec![b],
    )
}

fn validation() -> StudyDef {
    let mut base = base(7.0e5, 0.3);
    set(&mut base, "contact", "ks_n_per_m", 3.0e5);
    set(&mut base, "specimen", "density_kg_m3", 7850.0);
    // One membrane for the series, fit for its highest pressure: with the
    // 0.3 mm default, σ3·d50/(E·t) would be 9.5 at 500 kPa (8 mm balls) and
    // the membrane would be pushed into the pores until it ran away; 1 mm
    // of latex keeps it at 2.9 (`triax check` warns above 3).
    set(&mut base, "membrane", "thickness_mm", 1.0);
    let mut b = block(
        "steel",
        Mode::Product,
        vec![("test.confining_pressure_kpa", f(&[100.0, 300.0, 500.0]))],
    );
    b.labels = vec!["s3=100".into(), "s3=300".into(), "s3=500".into()];
    let mut s = study(
        "validation",
        "Validation on steel balls (7850 kg/m³), kn = 7e5 N/m, ks = 3e5 N/m, μ = 0.3, in a 1 mm \
         latex membrane, at σ3 = 100, 300, 500 kPa; each test is run twice and the two runs must be identical. A measured curve \
         (--measured FILE) is overlaid when given.",
        base,
        vec![b],
    );
    s.repeat = 2;
    s
}

/// The geometry and porosity every preset shares, without a contact
/// stiffness: each part gives its own.
fn specimen_base(friction: f64) -> toml::Table {
    let text = format!(
        "[specimen]\ndiameter_mm = 70.0\nheight_mm = 140.0\nporosity = 0.38\n\
         [contact]\nfriction = {friction:?}\n"
    );
    text.parse().expect("preset base is valid TOML")
}

fn base(kn: f64, friction: f64) -> toml::Table {
    let mut b = specimen_base(friction);
    set(&mut b, "contact", "kn_n_per_m", kn);
    set(&mut b, "contact", "ks_n_per_m", kn);
    b
}

/// The micro-parameters of case1–case4: the deformability method,
/// friction and rolling resistance.
fn case_base() -> toml::Table {
    let mut b = specimen_base(CASE_FRICTION);
    set(
        &mut b,
        "contact",
        "effective_modulus_pa",
        CASE_EFFECTIVE_MODULUS_PA,
    );
    set(&mut b, "contact", "stiffness_ratio", CASE_STIFFNESS_RATIO);
    set(&mut b, "contact", "rolling_friction", CASE_ROLLING_FRICTION);
    b
}

/// `boundary`'s micro-parameters: the cases' friction and rolling
/// resistance with the direct stiffness [`BOUNDARY_KN_N_PER_M`].
fn boundary_base() -> toml::Table {
    let mut b = base(BOUNDARY_KN_N_PER_M, CASE_FRICTION);
    set(&mut b, "contact", "rolling_friction", CASE_ROLLING_FRICTION);
    b
}

/// Latex thickness (mm) of cases 2–4. Their grains reach 12 mm at 150 kPa:
/// with the 0.3 mm default σ3·d50/(E·t) is 4.3 for uniform 12 mm grains
/// and the membrane, pushed into the pores, ran away in `case2-05`
/// (bond stretched 4 times its length at step 29 300); 0.5 mm keeps every
/// test of cases 2–4 at 2.6 or less (`triax check` warns above 3). Case 1
/// (d50 ≤ 9 mm, 3.2 at most) keeps the default.
pub const GRAIN_SIZE_CASES_MEMBRANE_MM: f64 = 0.5;

/// The base of cases 2–4: the case micro-parameters at σ3 = 150 kPa in the
/// thicker membrane.
fn grain_size_base() -> toml::Table {
    let mut b = with_sigma3(case_base(), 150.0);
    set(
        &mut b,
        "membrane",
        "thickness_mm",
        GRAIN_SIZE_CASES_MEMBRANE_MM,
    );
    b
}

fn case1() -> (toml::Table, Vec<VaryBlock>) {
    let mut b = block(
        "case1",
        Mode::Product,
        vec![
            ("specimen.gradation.kind", strings(&["range"])),
            ("specimen.gradation.max_mm", f(&[8.0, 10.0, 12.0])),
            ("specimen.gradation.min_mm", f(&[6.0])),
            ("test.confining_pressure_kpa", f(&[35.0, 70.0, 150.0])),
        ],
    );
    b.labels = ["T1", "T2", "T3"]
        .iter()
        .flat_map(|t| [35, 70, 150].map(|s| format!("{t} s3={s}")))
        .collect();
    b.split_by = vec!["test.confining_pressure_kpa".into()];
    b.size_parameter = Some("specimen.gradation.max_mm".into());
    b.size_label = Some("d_max (mm)".into());
    (case_base(), vec![b])
}

/// Specimens (seeds) per grain size in cases 2 and 3, whose regressions on
/// the grain size are the paper's result: the scatter of one specimen
/// (a few percent of q_peak, docs/studies.md) is of the order of the
/// trend between neighbouring sizes, so each size gets three packings and
/// the plots show the 95% interval of their mean.
pub const GRAIN_SIZE_REPLICATES: u32 = 3;

fn uniform_block(group: &str) -> VaryBlock {
    let mut b = block(
        group,
        Mode::Product,
        vec![
            (
                "specimen.gradation.diameter_mm",
                f(&[4.0, 6.0, 8.0, 10.0, 12.0]),
            ),
            ("specimen.gradation.kind", strings(&["uniform"])),
        ],
    );
    b.size_parameter = Some("specimen.gradation.diameter_mm".into());
    b.size_label = Some("d (mm)".into());
    b.replicates = Some(GRAIN_SIZE_REPLICATES);
    b
}

fn mixture_block(group: &str, rows: &[[f64; 2]], size_index: usize, size_label: &str) -> VaryBlock {
    let mut b = block(
        group,
        Mode::Zip,
        vec![
            ("specimen.gradation.diameters_mm", arrays(rows)),
            ("specimen.gradation.kind", strings(&["mixture"; 5])),
            (
                "specimen.gradation.volume_fractions",
                arrays(&[[0.9, 0.1]; 5]),
            ),
        ],
    );
    b.size_parameter = Some(format!("specimen.gradation.diameters_mm[{size_index}]"));
    b.size_label = Some(size_label.into());
    b
}

fn case3_block() -> VaryBlock {
    let rows = [4.0, 6.0, 8.0, 10.0, 12.0].map(|d| [4.0, d]);
    let mut b = mixture_block("case3", &rows, 1, "d_L (mm)");
    b.labels = rows.iter().map(|r| format!("dL={}", r[1])).collect();
    b.replicates = Some(GRAIN_SIZE_REPLICATES);
    b
}

fn case4_block() -> VaryBlock {
    let rows = [12.0, 10.0, 8.0, 6.0, 4.0].map(|d| [d, 12.0]);
    let mut b = mixture_block("case4", &rows, 0, "d_S (mm)");
    b.labels = rows.iter().map(|r| format!("dS={}", r[0])).collect();
    b
}

/// `boundary`: each specimen (uniform 8 mm, uniform 4 mm; the same seed, so
/// the same packing for both boundaries) tested at 150 kPa inside the
/// membrane and inside a servoed rigid cylinder. One overlay group per
/// specimen, so that each q–ε1 and εv–ε1 plot puts the two boundaries side
/// by side; the table gives q_peak, q at 6% (`q_final_kpa`), φ and ψ, and the
/// report puts each specimen's end-of-shear pictures side by side.
fn boundary() -> StudyDef {
    let mut b = block(
        "boundary",
        Mode::Product,
        vec![
            ("specimen.gradation.diameter_mm", f(&[8.0, 4.0])),
            ("specimen.gradation.kind", strings(&["uniform"])),
            ("test.boundary", strings(&["membrane", "rigid-cylinder"])),
        ],
    );
    b.labels = [8, 4]
        .iter()
        .flat_map(|d| ["membrane", "rigid-cylinder"].map(|w| format!("d={d} {w}")))
        .collect();
    b.split_by = vec!["specimen.gradation.diameter_mm".into()];
    b.size_parameter = Some("specimen.gradation.diameter_mm".into());
    b.size_label = Some("d (mm)".into());
    study(
        "boundary",
        "Flexible membrane against a rigid lateral wall: uniform 8 mm and uniform 4 mm \
         specimens at σ3 = 150 kPa, each tested inside the membrane and inside a servoed rigid \
         cylinder (same packing, same stages). The rigid wall cannot bulge and lines the \
         grains up along it. Overlays per specimen; post-peak q at 6% is `q_final_kpa` in \
         results.csv; final shapes side by side in the report. Micro-parameters: the cases' \
         μ = 0.5 and rolling friction μ_r = 0.15 with one direct stiffness kn = ks = 1e6 N/m for \
         both sizes.",
        with_sigma3(boundary_base(), 150.0),
        vec![b],
    )
}

fn with_sigma3(mut base: toml::Table, kpa: f64) -> toml::Table {
    set(&mut base, "test", "confining_pressure_kpa", kpa);
    base
}

fn set(table: &mut toml::Table, section: &str, key: &str, v: f64) {
    let t = table
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(t) = t.as_table_mut() {
        t.insert(key.to_string(), toml::Value::Float(v));
    }
}

const CASES_NOTE: &str = "Micro-parameters are one set for all cases: the paper's contact \
deformability method (kn = π r² E*/(R1 + R2), r the smaller radius, ks = kn/κ*) with E* = 1e9/π Pa, \
so that kn = 1e6 N/m between 4 mm grains, and κ* = 1; μ = 0.5 and rolling friction μ_r = 0.15, \
calibrated on the uniform 4 mm specimen at 150 kPa (q_peak ≈ 435 kPa, φ ≈ 36.3°); override them \
with --set contact.effective_modulus_pa=.. --set contact.stiffness_ratio=.. --set \
contact.friction=.. --set contact.rolling_friction=..";

/// The preset called `name`.
pub fn preset(name: &str) -> Result<StudyDef> {
    Ok(match name {
        "sensitivity-stiffness" => sensitivity_stiffness(),
        "sensitivity-friction" => sensitivity_friction(),
        "validation" => validation(),
        "case1" => {
            let (base, blocks) = case1();
            study(
                "case1",
                &format!(
                    "Case 1: `range` gradations T1, T2, T3 (d_min = 6 mm, d_max = 8, 10, 12 mm) at \
                     σ3 = 35, 70, 150 kPa. {CASES_NOTE}"
                ),
                base,
                blocks,
            )
        }
        "case2" => study(
            "case2",
            &format!(
                "Case 2: uniform d = 4, 6, 8, 10, 12 mm at σ3 = 150 kPa, three specimens (seeds) \
                 of each. {CASES_NOTE}"
            ),
            grain_size_base(),
            vec![uniform_block("case2")],
        ),
        "case3" => study(
            "case3",
            &format!(
                "Case 3: 90% (by volume) of 4 mm + 10% of d_L = 4, 6, 8, 10, 12 mm at σ3 = 150 kPa, \
                 three specimens (seeds) of each. {CASES_NOTE}"
            ),
            grain_size_base(),
            vec![case3_block()],
        ),
        "case4" => study(
            "case4",
            &format!(
                "Case 4: 10% of 12 mm + 90% of d_S = 12, 10, 8, 6, 4 mm at σ3 = 150 kPa. {CASES_NOTE}"
            ),
            grain_size_base(),
            vec![case4_block()],
        ),
        "paper" => paper(),
        "boundary" => boundary(),
        other => bail!(
            "`{other}` is neither a study file nor a preset (presets: {})",
            NAMES.join(", ")
        ),
    })
}

/// Every preset in one study: each block carries its own base values as
/// varied keys of one value, so that the blocks can share a base.
fn paper() -> StudyDef {
    let mut blocks = Vec::new();
    for name in &PAPER_PARTS {
        let s = preset(name).expect("the presets exist");
        for mut b in s.blocks {
            let mut flat = Vec::new();
            flatten_into("", &s.base, &mut flat);
            for (k, v) in flat {
                if !b.params.iter().any(|(p, _)| *p == k) {
                    let n = if b.mode == Mode::Zip {
                        b.params[0].1.len()
                    } else {
                        1
                    };
                    b.params.push((k, vec![v; n]));
                }
            }
            b.params.sort_by(|a, b| a.0.cmp(&b.0));
            blocks.push(b);
        }
    }
    study(
        "paper",
        "All the studies of Pham, Zaman & Vu (2021): the two sensitivity studies, the validation on \
         steel balls, and cases 1 to 4 (cases 2 and 3 with three specimens, seeds, per grain size).",
        specimen_base(0.3),
        blocks,
    )
}

fn flatten_into(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten_into(&key, t, out),
            other => out.push((key, other.clone())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config;

    #[test]
    fn the_membrane_of_every_150_kpa_grain_size_case_and_of_the_validation_holds() {
        let warns = |c: &config::Config| {
            let res = crate::resolve::resolve(c, None, None).unwrap();
            res.warnings.iter().any(|w| w.contains("σ3·d50/(E·t)"))
        };
        for name in ["validation", "case2", "case3", "case4"] {
            let s = preset(name).unwrap();
            for t in s.tests().unwrap() {
                let c = s.test_config(&t).unwrap();
                assert!(!warns(&c), "{name} {}", t.name);
            }
        }
        // The warning this looks for is the one the default 0.3 mm latex
        // gets around uniform 12 mm grains (the membrane that ran away).
        let s = preset("case2").unwrap();
        let t = s.tests().unwrap().pop().unwrap();
        let mut c = s.test_config(&t).unwrap();
        c.membrane.thickness_mm = 0.3;
        assert!(
            warns(&c),
            "{}: no stability warning in 0.3 mm latex",
            t.name
        );
    }

    #[test]
    fn every_preset_expands_into_valid_test_configurations() {
        for name in NAMES {
            let s = preset(name).unwrap();
            let tests = s.tests().unwrap();
            assert!(!tests.is_empty(), "{name}");
            for t in &tests {
                let c = s.test_config(t).unwrap_or_else(|e| panic!("{name}: {e:#}"));
                assert_eq!(c.specimen.diameter_mm, 70.0);
                assert_eq!(c.specimen.porosity, Some(0.38));
            }
        }
        let count = |n| preset(n).unwrap().tests().unwrap().len();
        assert_eq!(count("sensitivity-stiffness"), 5);
        assert_eq!(count("validation"), 6);
        assert_eq!(count("case1"), 9);
        assert_eq!(count("case4"), 5);
        // Cases 2 and 3: three specimens of each of the five grain sizes.
        assert_eq!(count("case2"), 15);
        assert_eq!(count("case3"), 15);
        let parts: usize = PAPER_PARTS.iter().map(|n| count(n)).sum();
        // `paper` runs the validation tests once (its blocks carry no repeat).
        assert_eq!(count("paper"), parts - 3);
    }

    #[test]
    fn boundary_tests_each_specimen_with_the_membrane_and_the_rigid_cylinder() {
        let s = preset("boundary").unwrap();
        let tests = s.tests().unwrap();
        let got: Vec<(f64, config::Boundary, String)> = tests
            .iter()
            .map(|t| {
                let c = s.test_config(t).unwrap();
                assert_eq!(c.test.confining_pressure_kpa, 150.0);
                assert_eq!(
                    c.specimen.gradation.d_min_mm(),
                    c.specimen.gradation.d_max_mm()
                );
                (
                    c.specimen.gradation.d_max_mm(),
                    c.test.boundary,
                    t.group.clone(),
                )
            })
            .collect();
        use config::Boundary::{Membrane, RigidCylinder};
        let g = |d: &str| format!("boundary diameter_mm={d}");
        assert_eq!(
            got,
            vec![
                (8.0, Membrane, g("8")),
                (8.0, RigidCylinder, g("8")),
                (4.0, Membrane, g("4")),
                (4.0, RigidCylinder, g("4")),
            ]
        );
    }

    /// The paper's cases 2 and 3 run three seeds per grain size, and
    /// nothing else of theirs changes: the seeds 1, 2, 3, the calibrated
    /// micro-parameters, one configuration per grain size.
    #[test]
    fn the_paper_runs_three_seeds_per_grain_size_in_cases_2_and_3() {
        let s = preset("paper").unwrap();
        let tests = s.tests().unwrap();
        for case in ["case2", "case3"] {
            let mine: Vec<_> = tests
                .iter()
                .filter(|t| t.group == case)
                .map(|t| (t, s.test_config(t).unwrap()))
                .collect();
            assert_eq!(mine.len(), 15, "{case}");
            for chunk in mine.chunks(3) {
                let seeds: Vec<u64> = chunk.iter().map(|(_, c)| c.specimen.seed).collect();
                assert_eq!(seeds, [1, 2, 3], "{case}");
                assert!(chunk
                    .iter()
                    .all(|(t, _)| t.configuration == chunk[0].0.configuration));
                assert_eq!(chunk[0].0.name, chunk[0].0.configuration);
                assert_eq!(chunk[2].0.name, format!("{}-s3", chunk[0].0.configuration));
                for (_, c) in chunk {
                    assert_eq!(c.contact.kn_n_per_m, None);
                    assert_eq!(c.contact.ks_n_per_m, None);
                    assert_eq!(
                        c.contact.effective_modulus_pa,
                        Some(CASE_EFFECTIVE_MODULUS_PA)
                    );
                    assert_eq!(c.contact.stiffness_ratio, Some(CASE_STIFFNESS_RATIO));
                    assert_eq!(c.contact.friction, CASE_FRICTION);
                    assert_eq!(c.contact.rolling_friction, CASE_ROLLING_FRICTION);
                }
            }
        }
        // The other parts keep one specimen per configuration.
        assert!(tests
            .iter()
            .filter(|t| t.group != "case2" && t.group != "case3")
            .all(|t| t.replicate == 1 && s.test_config(t).unwrap().specimen.seed == 1));
    }

    /// Cases 1–4 set their stiffness by the paper's deformability method
    /// at the calibration point's stiffness: kn = π r² E*/(R1 + R2) is
    /// 1e6 N/m between two 4 mm grains and three times that between two
    /// 12 mm grains; `boundary` keeps its direct 1e6 N/m.
    #[test]
    fn the_cases_take_the_deformability_method_at_the_calibration_stiffness() {
        let method = triax_core::material::Stiffness::Deformability {
            effective_modulus: CASE_EFFECTIVE_MODULUS_PA,
            stiffness_ratio: CASE_STIFFNESS_RATIO,
        };
        let kn = |r: f64| method.kn_ks(r, r, 0.0).0;
        assert!((kn(2e-3) / 1.0e6 - 1.0).abs() < 1e-12);
        assert!((kn(6e-3) / 3.0e6 - 1.0).abs() < 1e-12);
        for name in ["case1", "case2", "case3", "case4"] {
            let s = preset(name).unwrap();
            for t in s.tests().unwrap() {
                let k = s.test_config(&t).unwrap().contact;
                assert_eq!(
                    (k.kn_n_per_m, k.effective_modulus_pa, k.stiffness_ratio),
                    (None, Some(CASE_EFFECTIVE_MODULUS_PA), Some(1.0)),
                    "{name} {}",
                    t.name
                );
            }
        }
        let s = preset("boundary").unwrap();
        for t in s.tests().unwrap() {
            let k = s.test_config(&t).unwrap().contact;
            assert_eq!((k.kn_n_per_m, k.effective_modulus_pa), (Some(1.0e6), None));
        }
    }

    #[test]
    fn case3_varies_the_large_diameter_of_a_mixture() {
        let s = preset("case3").unwrap();
        let tests = s.tests().unwrap();
        let c = s.test_config(&tests[14]).unwrap();
        assert_eq!(c.specimen.gradation.d_max_mm(), 12.0);
        assert_eq!(c.specimen.gradation.d_min_mm(), 4.0);
        assert_eq!(c.test.confining_pressure_kpa, 150.0);
    }
}
