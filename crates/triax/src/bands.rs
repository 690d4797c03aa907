//! The end of shear (SPEC §5.6): the shear band found in the grains' shear
//! strain since the start of shear ([`triax_core::band::detect_band`]), the
//! pictures `plots/section.png` and `plots/outside.png`, the bulging plot,
//! and what goes into `summary.json`:
//!
//! - `shear_band_angle_deg` (inclination to the horizontal),
//!   `shear_band_thickness_mm`, `shear_band_thickness_d50`,
//!   `shear_band_azimuth_deg`, `shear_band_contrast`, all null with
//!   `shear_band_reason` saying why when no single band is found;
//! - `mohr_coulomb_angle_deg` = 45° + φ/2 and `roscoe_angle_deg` = 45° + ψ/2,
//!   from the peak friction and dilatancy angles of the same summary;
//! - `max_radial_expansion_mm` (largest mean ring radius − R at the end) and
//!   the height where it is; `max_radial_expansion_since_shear_mm`, the
//!   largest growth of a ring's radius during shear.
//!
//! The section is turned so that its plane contains the band normal (the
//! band at its true inclination) and marks the band's edges in red.

use std::path::Path;

use anyhow::Result;
use serde_json::{json, Map, Value};
use triax_core::analysis::AnalysisOptions;
use triax_core::band::{coulomb_angle_deg, detect_band, BandOptions, BandResult};
use triax_core::triaxial::{Record, Triaxial};

use crate::bulging::Bulging;
use crate::summary;
use triax_post::frame::Frame;
use triax_post::pictures::{self, BandMark, FieldChoice, Picture};
use triax_post::render::View;

/// Width of the end-of-shear pictures (px).
const PICTURE_WIDTH: u32 = 900;

/// What the end of shear found, for the log.
pub struct EndOfShear {
    /// The summary entries (see the module documentation).
    pub summary: Map<String, Value>,
    /// What was found and written, for the log.
    pub message: String,
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

/// Band, pictures and bulging at the end of a test. `bulging` gets the final
/// profile when the last snapshot was not at the end.
pub fn end_of_shear(
    t: &Triaxial,
    records: &[Record],
    opts: &AnalysisOptions,
    bulging: &mut Bulging,
    out: &Path,
) -> Result<EndOfShear> {
    let mut m = Map::new();
    let a = summary::analyse(records, opts);
    m.insert(
        "mohr_coulomb_angle_deg".into(),
        opt(a.friction_angle_deg.map(coulomb_angle_deg)),
    );
    m.insert(
        "roscoe_angle_deg".into(),
        opt(a.dilatancy_angle_deg.map(|psi| 45.0 + 0.5 * psi)),
    );
    let plots = out.join("plots");
    let mut files = Vec::new();

    if t.membrane.is_some() && bulging.profiles.last().map(|p| p.step) != Some(t.world.step) {
        let k = bulging.profiles.last().map_or(0, |p| p.snapshot + 1);
        bulging.record(t, k);
    }
    match bulging.max_expansion() {
        Some((e, z)) => {
            m.insert("max_radial_expansion_mm".into(), json!(e * 1e3));
            m.insert("max_radial_expansion_height_mm".into(), json!(z * 1e3));
            m.insert(
                "max_radial_expansion_since_shear_mm".into(),
                opt(bulging.max_expansion_since_first().map(|e| e * 1e3)),
            );
        }
        None => {
            m.insert("max_radial_expansion_mm".into(), Value::Null);
        }
    }
    if !bulging.profiles.is_empty() {
        bulging.write_csv(&plots)?;
        bulging.write_plot(&plots)?;
        files.extend(["bulging.csv", "bulging.png", "bulging.svg"].map(String::from));
    }

    let band_keys = [
        "shear_band_angle_deg",
        "shear_band_azimuth_deg",
        "shear_band_thickness_mm",
        "shear_band_thickness_d50",
        "shear_band_contrast",
    ];
    if t.reference.is_none() {
        for k in band_keys {
            m.insert(k.into(), Value::Null);
        }
        m.insert(
            "shear_band_reason".into(),
            json!("the shear stage was not reached"),
        );
        return Ok(EndOfShear {
            summary: m,
            message: "no shear: no band, no pictures".into(),
        });
    }

    let frame = Frame::of(t);
    let pos = frame.grains.positions();
    let strain = frame
        .grains
        .get("shear_strain")
        .map(|s| s.scalars(None))
        .unwrap_or_default();
    let d50 = t.derived.grading.d50;
    let band = detect_band(&pos, &strain, d50, (0.0, 0.0), &BandOptions::default());
    let (mark, azimuth, message) = match &band {
        BandResult::Band {
            angle_deg,
            azimuth_deg,
            thickness_m,
            thickness_d50,
            point,
            normal,
            contrast,
            ..
        } => {
            m.insert("shear_band_angle_deg".into(), json!(angle_deg));
            m.insert("shear_band_azimuth_deg".into(), json!(azimuth_deg));
            m.insert("shear_band_thickness_mm".into(), json!(thickness_m * 1e3));
            m.insert("shear_band_thickness_d50".into(), json!(thickness_d50));
            m.insert("shear_band_contrast".into(), json!(contrast));
            m.insert("shear_band_reason".into(), Value::Null);
            let mc = a
                .friction_angle_deg
                .map_or("n/a".into(), |f| format!("{:.1}°", coulomb_angle_deg(f)));
            (
                Some(BandMark {
                    point: *point,
                    normal: *normal,
                    thickness: *thickness_m,
                }),
                *azimuth_deg,
                format!(
                    "shear band: inclination {angle_deg:.1}° (Mohr–Coulomb 45° + φ/2 = {mc}), \
                     thickness {:.2} mm = {thickness_d50:.2} d50, contrast {contrast:.2}",
                    thickness_m * 1e3
                ),
            )
        }
        BandResult::None { reason } => {
            for k in band_keys {
                m.insert(k.into(), Value::Null);
            }
            m.insert("shear_band_reason".into(), json!(reason));
            (None, 0.0, format!("no single shear band: {reason}"))
        }
    };

    let shear = FieldChoice {
        array: "shear_strain".into(),
        component: None,
    };
    pictures::save(
        &frame,
        &Picture {
            view: View::Section,
            field: shear,
            azimuth_deg: azimuth,
            chains: true,
            width_px: PICTURE_WIDTH,
            band: mark,
        },
        &plots.join("section.png"),
    )?;
    files.push("section.png".into());
    let outside = FieldChoice {
        array: if frame.membrane.is_some() {
            "radial_expansion"
        } else {
            "displacement_magnitude"
        }
        .into(),
        component: None,
    };
    pictures::save(
        &frame,
        &Picture {
            view: View::Outside,
            field: outside,
            azimuth_deg: azimuth,
            chains: false,
            width_px: PICTURE_WIDTH,
            band: None,
        },
        &plots.join("outside.png"),
    )?;
    files.push("outside.png".into());
    m.insert(
        "pictures".into(),
        json!({
            "section": "plots/section.png",
            "outside": "plots/outside.png",
            "section_azimuth_deg": azimuth,
            "section_field": "shear_strain",
        }),
    );
    Ok(EndOfShear {
        summary: m,
        message: format!("{message}; written plots/{}", files.join(", plots/")),
    })
}
