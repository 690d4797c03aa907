//! Bond stiffness from the rubber sheet (SPEC §4.3) and the membrane ball
//! size (SPEC §4.2).

use super::{MembraneError, MembraneQuantity};

/// Normal and shear stiffness of one membrane bond (N/m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondStiffness {
    /// Normal stiffness Kn (N/m), in tension and compression.
    pub kn: f64,
    /// Shear stiffness Ks (N/m); zero only in the limit ν → 1/3.
    pub ks: f64,
}

/// The bond stiffness that makes the hexagonal lattice store the strain
/// energy of the rubber sheet it replaces, under any in-plane strain:
///
/// ```text
/// Kn = E t / (√3 (1 − ν))
/// Ks = E t (1 − 3ν) / (√3 (1 − ν²))
/// ```
///
/// `young_modulus` E in Pa, `thickness` t in m, `poisson` ν dimensionless;
/// Kn and Ks in N/m, independent of the ball size. The shear spring is
/// loaded by the transverse relative displacement of the two ball surfaces
/// (ball rotations included), as the linear contact bond does.
///
/// The config defaults are those of a latex membrane: E = 1.4 MPa,
/// t = 0.3 mm, ν = 0.3 (Kn = 346 N/m, Ks = 26.6 N/m).
///
/// # Errors
///
/// - ν outside the open interval (−1, 1/3): such a lattice of normal and
///   shear springs cannot represent it (ν = 1/3 is rejected too, as in
///   SPEC §9: it would leave the lattice without shear springs);
/// - E or t not positive and finite.
pub fn bond_stiffness(
    young_modulus: f64,
    thickness: f64,
    poisson: f64,
) -> Result<BondStiffness, MembraneError> {
    if !(young_modulus.is_finite() && young_modulus > 0.0) {
        return Err(MembraneError::NotPositive {
            quantity: MembraneQuantity::YoungModulus,
            value: young_modulus * 1e-6,
        });
    }
    if !(thickness.is_finite() && thickness > 0.0) {
        return Err(MembraneError::NotPositive {
            quantity: MembraneQuantity::Thickness,
            value: thickness * 1e3,
        });
    }
    if !(poisson > -1.0 && poisson < 1.0 / 3.0) {
        return Err(MembraneError::PoissonRatio { value: poisson });
    }
    let et = young_modulus * thickness / 3f64.sqrt();
    Ok(BondStiffness {
        kn: et / (1.0 - poisson),
        ks: et * (1.0 - 3.0 * poisson) / (1.0 - poisson * poisson),
    })
}

/// How the membrane ball radius is chosen (the CLI's
/// `membrane.ball_radius_mm`: `"auto"` or a number).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum BallRadius {
    /// Ball diameter = one third of the smallest grain diameter, clamped so
    /// that 35 ≤ R/r_m ≤ 100.
    Auto,
    /// This radius (m); R/r_m must lie in [35, 100].
    Explicit(f64),
}

/// Smallest allowed R/r_m: below it the gaps between balls make the membrane
/// response wrong by more than about 5%.
pub const MIN_RADIUS_RATIO: f64 = 35.0;
/// Largest allowed R/r_m: above it the number of balls (∝ (R/r_m)²) makes the
/// membrane cost explode.
pub const MAX_RADIUS_RATIO: f64 = 100.0;

/// Chooses the membrane ball radius r_m (m) for a specimen of radius
/// `specimen_radius` R (m) whose smallest grain has diameter
/// `smallest_grain_diameter` d_min (m).
///
/// `Auto` applies the rule of thumb ball **diameter** = d_min/3, i.e.
/// r_m = d_min/6, then clamps r_m into [R/100, R/35]; when it clamps, the
/// second value is a note for the log saying what was clamped and why.
/// An explicit radius is used as it is (no note).
///
/// # Errors
///
/// - an explicit radius with R/r_m outside [35, 100] (a relative slack of
///   1e-9 absorbs decimal round-off): the message gives the allowed range
///   in mm for this specimen;
/// - R, d_min or the explicit radius not positive and finite.
pub fn choose_ball_radius(
    spec: BallRadius,
    specimen_radius: f64,
    smallest_grain_diameter: f64,
) -> Result<(f64, Option<String>), MembraneError> {
    if !(specimen_radius.is_finite() && specimen_radius > 0.0) {
        return Err(MembraneError::NotPositive {
            quantity: MembraneQuantity::SpecimenDiameter,
            value: 2e3 * specimen_radius,
        });
    }
    let r_min = specimen_radius / MAX_RADIUS_RATIO;
    let r_max = specimen_radius / MIN_RADIUS_RATIO;
    match spec {
        BallRadius::Explicit(r) => {
            if !(r.is_finite() && r > 0.0) {
                return Err(MembraneError::NotPositive {
                    quantity: MembraneQuantity::BallRadius,
                    value: r * 1e3,
                });
            }
            let slack = 1e-9;
            if r < r_min * (1.0 - slack) || r > r_max * (1.0 + slack) {
                return Err(MembraneError::BallRadius {
                    radius_mm: r * 1e3,
                    ratio: specimen_radius / r,
                    specimen_radius_mm: specimen_radius * 1e3,
                    min_mm: r_min * 1e3,
                    max_mm: r_max * 1e3,
                });
            }
            Ok((r, None))
        }
        BallRadius::Auto => {
            if !(smallest_grain_diameter.is_finite() && smallest_grain_diameter > 0.0) {
                return Err(MembraneError::NotPositive {
                    quantity: MembraneQuantity::SmallestGrainDiameter,
                    value: smallest_grain_diameter * 1e3,
                });
            }
            let rule = smallest_grain_diameter / 6.0;
            let ratio = specimen_radius / rule;
            let describe = |r: f64| {
                format!(
                    "membrane ball radius: the one-third rule (ball diameter = d_min/3 = {:.4} mm, \
                     r_m = {:.4} mm) gives R/r_m = {:.1}",
                    2e3 * rule,
                    1e3 * rule,
                    ratio
                ) + &format!(
                    ", outside [35, 100]; clamped to r_m = {:.4} mm (R/r_m = {:.0})",
                    1e3 * r,
                    specimen_radius / r
                )
            };
            if rule > r_max {
                Ok((
                    r_max,
                    Some(describe(r_max) + ": below 35 the gaps between balls make the membrane response wrong by more than about 5%"),
                ))
            } else if rule < r_min {
                Ok((
                    r_min,
                    Some(
                        describe(r_min)
                            + ": above 100 the number of membrane balls makes the cost explode",
                    ),
                ))
            } else {
                Ok((rule, None))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: f64 = 1.4e6;
    const T: f64 = 0.3e-3;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn stiffness_formulas() {
        // E t / √3 = 420 / √3 = 242.4871130596428 N/m.
        let s = bond_stiffness(E, T, 0.0).unwrap();
        assert!(close(s.kn, 242.4871130596428) && close(s.ks, 242.4871130596428));
        let s = bond_stiffness(E, T, 0.2).unwrap();
        assert!(close(s.kn, 303.1088913245535), "{s:?}");
        assert!(close(s.ks, 101.03629710818448), "{s:?}");
        let s = bond_stiffness(E, T, 0.3).unwrap();
        assert!(close(s.kn, 346.41016151377545), "{s:?}");
        assert!(close(s.ks, 26.646935501059673), "{s:?}");
    }

    #[test]
    fn poisson_outside_the_lattice_range_is_an_error() {
        for nu in [1.0 / 3.0, 0.4, -1.0, -1.5, f64::NAN] {
            let e = bond_stiffness(E, T, nu).unwrap_err();
            assert!(matches!(e, MembraneError::PoissonRatio { .. }), "{nu}");
            let msg = e.to_string();
            assert!(
                msg.contains("Poisson's ratio ν") && msg.contains("1/3"),
                "{msg}"
            );
        }
        assert!(bond_stiffness(E, T, -0.99).is_ok());
        assert!(bond_stiffness(E, T, 0.333).is_ok());
    }

    #[test]
    fn non_positive_modulus_or_thickness_is_an_error() {
        let msg = bond_stiffness(0.0, T, 0.3).unwrap_err().to_string();
        assert!(msg.contains("Young's modulus E = 0 MPa"), "{msg}");
        let msg = bond_stiffness(E, -1e-3, 0.3).unwrap_err().to_string();
        assert!(msg.contains("thickness t = -1 mm"), "{msg}");
    }

    /// The strain energy of the lattice under a homogeneous in-plane strain
    /// equals that of the plane-stress sheet, for any strain: this is what
    /// the formulas are for. Bonds at 0°, 60°, 120° (three per node), node
    /// area (√3/2) L²; normal spring stretched by L ε_nn, shear spring by
    /// L ε_nt (balls turning with the material).
    #[test]
    fn lattice_stores_the_sheet_strain_energy() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        for nu in [-0.5, 0.0, 0.2, 0.3] {
            let s = bond_stiffness(E, T, nu).unwrap();
            for _ in 0..20 {
                let (a, b, c): (f64, f64, f64) = (
                    rng.random_range(-1e-2..1e-2),
                    rng.random_range(-1e-2..1e-2),
                    rng.random_range(-1e-2..1e-2),
                );
                let l = 2e-3;
                let mut lattice = 0.0;
                for k in 0..3 {
                    let th = k as f64 * std::f64::consts::PI / 3.0;
                    let (n, t) = ([th.cos(), th.sin()], [-th.sin(), th.cos()]);
                    let eps = |u: [f64; 2], v: [f64; 2]| {
                        u[0] * (a * v[0] + c * v[1]) + u[1] * (c * v[0] + b * v[1])
                    };
                    lattice +=
                        0.5 * s.kn * (l * eps(n, n)).powi(2) + 0.5 * s.ks * (l * eps(t, n)).powi(2);
                }
                lattice /= 3f64.sqrt() / 2.0 * l * l;
                let sheet = 0.5 * E * T / (1.0 - nu * nu)
                    * (a * a + b * b + 2.0 * nu * a * b + 2.0 * (1.0 - nu) * c * c);
                assert!(
                    (lattice / sheet - 1.0).abs() < 1e-12,
                    "{lattice} vs {sheet}"
                );
            }
        }
    }

    const R: f64 = 0.035;

    #[test]
    fn auto_radius_follows_the_one_third_rule_inside_the_range() {
        // d_min = 4 mm: r_m = 4/6 mm, R/r_m = 52.5.
        let (r, note) = choose_ball_radius(BallRadius::Auto, R, 4e-3).unwrap();
        assert!(close(r, 4e-3 / 6.0) && note.is_none());
    }

    #[test]
    fn auto_radius_is_clamped_with_a_note() {
        // d_min = 12 mm: r_m = 2 mm, R/r_m = 17.5 < 35.
        let (r, note) = choose_ball_radius(BallRadius::Auto, R, 12e-3).unwrap();
        assert!(close(r, R / 35.0));
        let note = note.unwrap();
        assert!(note.contains("17.5") && note.contains("gaps"), "{note}");
        // d_min = 1 mm: R/r_m = 210 > 100.
        let (r, note) = choose_ball_radius(BallRadius::Auto, R, 1e-3).unwrap();
        assert!(close(r, R / 100.0));
        assert!(note.unwrap().contains("cost"));
    }

    #[test]
    fn explicit_radius_outside_the_range_is_an_error_with_the_allowed_range() {
        assert_eq!(
            choose_ball_radius(BallRadius::Explicit(1e-3), R, 4e-3).unwrap(),
            (1e-3, None) // R/r_m = 35 exactly (up to round-off)
        );
        assert!(choose_ball_radius(BallRadius::Explicit(0.35e-3), R, 4e-3).is_ok());
        for r in [1.2e-3, 0.3e-3] {
            let e = choose_ball_radius(BallRadius::Explicit(r), R, 4e-3).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e, MembraneError::BallRadius { .. }));
            assert!(
                msg.contains("membrane ball radius r_m")
                    && msg.contains("0.3500 mm")
                    && msg.contains("1.0000 mm"),
                "{msg}"
            );
        }
        let msg = choose_ball_radius(BallRadius::Explicit(-1e-3), R, 4e-3)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("membrane ball radius r_m = -1 mm"), "{msg}");
    }
}
