//! Property test: whatever TOML text or `--set` overrides the config loader
//! is fed, it returns a config or errors, and resolving an accepted config
//! returns a resolution or errors: it never panics (SPEC §9: every bad input
//! gets a message).

use proptest::prelude::*;

use crate::config;
use crate::resolve;

/// Keys of the contract (SPEC §8.1) and a few more, with misspellings.
const KEYS: &[&str] = &[
    "specimen.diameter_mm",
    "specimen.height_mm",
    "specimen.porosity",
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
