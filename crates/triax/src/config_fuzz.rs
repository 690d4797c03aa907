//! Property test: whatever TOML text or `--set` overrides the config loader
//! is fed, it returns a config or errors, and resolving an accepted config
//! returns a resolution or errors: it never panics (SPEC §9: every bad input
//! gets a message). And whatever number a numeric key is given (finite,
//! non-finite, huge, tiny, negative, of the wrong type), what `check` and
//! `run` both call either refuses it or derives finite quantities within
//! the limits a run holds to: `check` never calls valid what `run` refuses.

use proptest::prelude::*;

use crate::config;
use crate::resolve;

/// Keys of the contract (SPEC §8.1) and a few more, with misspellings.
const KEYS: &[&str] = &[
    "specimen.diameter_mm",
    "specimen.height_mm",
    "specimen.porosity",
    "specimen.porosity_above_jamming",
    "specimen.density_kg_m3",
    "specimen.seed",
    "specimen.gradation.kind",
    "specimen.gradation.diameter_mm",
    "specimen.gradation.min_mm",
    "specimen.gradation.max_mm",
    "specimen.gradation.diameters_mm",
    "specimen.gradation.volume_fractions",
    "specimen.gradation.sieve_mm",
    "specimen.gradation.passing_percent",
    "contact.kn_n_per_m",
    "contact.ks_n_per_m",
    "contact.effective_modulus_pa",
    "contact.stiffness_ratio",
    "contact.friction",
    "contact.damping_normal",
    "contact.model",
    "contact.shear_modulus_mpa",
    "contact.poisson_ratio",
    "platen.kn_n_per_m",
    "platen.friction",
    "membrane.young_modulus_mpa",
    "membrane.thickness_mm",
    "membrane.poisson_ratio",
    "membrane.ball_radius_mm",
    "membrane.kn_n_per_m",
    "test.confining_pressure_kpa",
    "test.final_axial_strain",
    "test.inertial_number",
    "test.platen_speed_mm_s",
    "test.boundary",
    "test.box_width_mm",
    "run.time_step_safety",
    "run.time_step_s",
    "run.record_every_axial_strain",
    "run.snapshots",
    "run.checkpoint_every_min",
    "run.threads",
    "run.max_steps_per_stage",
    "run.name",
    "specimen",
    "specimen.gradation",
    "test.confining_presure_kpa",
    "nonsense.key",
];

/// A TOML value, as text: numbers (incl. inf, nan, huge), strings, arrays, tables.
fn value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("nan".to_string()),
        Just("1e308".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("true".to_string()),
        "[a-z\\-]{0,12}".prop_map(|s| format!("\"{s}\"")),
        Just("\"auto\"".to_string()),
        Just("\"uniform\"".to_string()),
        Just("\"mixture\"".to_string()),
        Just("\"table\"".to_string()),
        Just("\"range\"".to_string()),
        Just("\"rigid-box\"".to_string()),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(inner, 0..3).prop_map(|v| {
                let fields: Vec<String> = v
                    .iter()
                    .enumerate()
                    .map(|(i, x)| format!("k{i} = {x}"))
                    .collect();
                format!("{{ {} }}", fields.join(", "))
            }),
        ]
    })
}

/// A document of `key = value` lines under their tables.
fn document() -> impl Strategy<Value = String> {
    prop::collection::vec((prop::sample::select(KEYS), value()), 0..12).prop_map(|pairs| {
        let mut text = String::new();
        for (key, v) in pairs {
            match key.rsplit_once('.') {
                Some((table, leaf)) => text.push_str(&format!("[{table}]\n{leaf} = {v}\n")),
                None => text.push_str(&format!("{key} = {v}\n")),
            }
        }
        text
    })
}

fn load_and_resolve(text: &str, sets: &[String]) {
    if let Ok(cfg) = config::from_toml_str(text, "fuzz.toml", None, sets) {
        let _ = resolve::resolve(&cfg, None, None);
        let _ = cfg.to_toml();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        load_and_resolve(&text, &[]);
    }

    #[test]
    fn documents_of_known_keys_never_panic(text in document()) {
        load_and_resolve(&text, &[]);
    }

    #[test]
    fn set_overrides_never_panic(
        sets in prop::collection::vec(
            (prop::sample::select(KEYS), value()).prop_map(|(k, v)| format!("{k}={v}")),
            0..6,
        ),
        junk in "\\PC{0,30}",
    ) {
        let mut sets = sets;
        sets.push(junk);
        load_and_resolve("", &sets);
    }
}

/// Every numeric key of the configuration.
const NUMERIC_KEYS: &[&str] = &[
    "specimen.diameter_mm",
    "specimen.height_mm",
    "specimen.porosity",
    "specimen.porosity_above_jamming",
    "specimen.density_kg_m3",
    "specimen.seed",
    "specimen.gradation.diameter_mm",
    "contact.kn_n_per_m",
    "contact.ks_n_per_m",
    "contact.friction",
    "contact.damping_normal",
    "contact.damping_shear",
    "contact.rolling_friction",
    "contact.shear_modulus_mpa",
    "contact.poisson_ratio",
    "platen.kn_n_per_m",
    "platen.ks_n_per_m",
    "platen.friction",
    "membrane.young_modulus_mpa",
    "membrane.thickness_mm",
    "membrane.poisson_ratio",
    "membrane.ball_radius_mm",
    "membrane.friction",
    "membrane.kn_n_per_m",
    "membrane.density_kg_m3",
    "membrane.mass_scaling",
    "membrane.bond_normal_strength_n",
    "membrane.bond_shear_strength_n",
    "test.confining_pressure_kpa",
    "test.final_axial_strain",
    "test.inertial_number",
    "test.platen_speed_mm_s",
    "test.local_damping",
    "test.shear_local_damping",
    "run.time_step_safety",
    "run.time_step_s",
    "run.unbalanced_ratio",
    "run.record_every_axial_strain",
    "run.snapshots",
    "run.checkpoint_every_min",
    "run.threads",
    "run.generation_friction",
    "run.max_steps_per_stage",
];

/// A number as TOML text: ordinary, huge, tiny, negative, non-finite, or
/// of another type.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-3.0f64..3.0).prop_map(|e| format!("{:e}", 10f64.powf(e))),
        (-300.0f64..300.0).prop_map(|e| format!("{:e}", 10f64.powf(e))),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        any::<i64>().prop_map(|v| v.to_string()),
        (0u32..64).prop_map(|v| v.to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("nan".to_string()),
        Just("0".to_string()),
        Just("-1.0".to_string()),
        Just("5e-324".to_string()),
        Just("1.7976931348623157e308".to_string()),
        Just("\"auto\"".to_string()),
        Just("true".to_string()),
    ]
}

/// Checks what a configuration that passed derives: finite and within the
/// limits.
fn assert_derived_within_limits(p: &crate::check::Prepared) {
    use crate::check::{Estimate, MAX_BODIES};
    let est = Estimate::new(&p.cfg, &p.res, p.packing.as_ref());
    assert!(
        est.n_grains.is_finite() && est.n_grains <= MAX_BODIES,
        "grains {}",
        est.n_grains
    );
    assert!(
        est.n_balls.is_finite() && est.n_balls <= MAX_BODIES,
        "balls {}",
        est.n_balls
    );
    assert!(p.res.dt.is_finite() && p.res.dt > 0.0, "dt {}", p.res.dt);
    assert!(
        p.res.critical_dt.is_finite(),
        "critical dt {}",
        p.res.critical_dt
    );
    assert!(
        est.speed.is_finite() && est.speed > 0.0,
        "speed {}",
        est.speed
    );
    assert!(
        est.shear_steps_f.is_finite() && est.shear_steps_f <= config::MAX_STEPS as f64,
        "steps {}",
        est.shear_steps_f
    );
    assert!(est.per_step.is_finite() && est.known_seconds().is_finite());
    assert!(est.memory_bytes().is_finite());
    assert!(p.res.triaxial.threads <= crate::check::cores());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn any_number_is_refused_or_derives_finite_bounded_quantities(
        hertz in any::<bool>(),
        sets in prop::collection::vec(
            (prop::sample::select(NUMERIC_KEYS), number()).prop_map(|(k, v)| format!("{k}={v}")),
            1..4,
        ),
    ) {
        // Half the cases under Hertz–Mindlin, whose keys come first so
        // that the numbers drawn can override them.
        let sets: Vec<String> = if hertz {
            [
                "contact.model=\"hertz-mindlin\"",
                "contact.shear_modulus_mpa=2000",
                "contact.poisson_ratio=0.25",
            ]
            .into_iter()
            .map(String::from)
            .chain(sets)
            .collect()
        } else {
            sets
        };
        if let Ok(cfg) = config::from_toml_str("", "fuzz.toml", None, &sets) {
            if let Ok(p) = crate::check::prepare_loaded(cfg, "fuzz.toml", None) {
                assert_derived_within_limits(&p);
            }
        }
    }
}
