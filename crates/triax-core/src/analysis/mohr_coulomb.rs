//! The Mohr–Coulomb envelope of several tests' peak Mohr circles (SPEC §5.5).

use serde::Serialize;

use super::linear_fit::{linear_fit, linear_fit_through_origin};

/// A Mohr–Coulomb envelope `τ = c + σ tan φ` fitted to Mohr circles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MohrCoulombFit {
    /// Friction angle φ (degrees).
    pub phi_deg: f64,
    /// Cohesion c (Pa); exactly 0 for a fit through the origin.
    pub cohesion_pa: f64,
    /// R² of the straight-line fit in the `s–t` plane (see
    /// [`fit_mohr_coulomb`]); dimensionless.
    pub r2: f64,
}

/// Fits the Mohr–Coulomb envelope tangent to the circles `(σ3, σ1)` (Pa,
/// compression positive), e.g. the peak states of tests at several σ3.
///
/// A line `τ = c + σ tan φ` is tangent to the circle of centre
/// `s = (σ1 + σ3)/2` and radius `t = (σ1 − σ3)/2` exactly when
/// `t = c cos φ + s sin φ`. So the least-squares line `t = a + m s` over the
/// circles (in `t`) gives `sin φ = m` and `c = a / cos φ`; without cohesion
/// the line is forced through the origin (`a = 0`). `r2` is that line's R².
///
/// `None` when there are no circles (fewer than two distinct `s` with
/// cohesion), a value is not finite, or the slope is not in `(0, 1)` (no
/// friction angle in `(0°, 90°)`).
pub fn fit_mohr_coulomb(circles: &[(f64, f64)], with_cohesion: bool) -> Option<MohrCoulombFit> {
    let s: Vec<f64> = circles.iter().map(|&(s3, s1)| 0.5 * (s1 + s3)).collect();
    let t: Vec<f64> = circles.iter().map(|&(s3, s1)| 0.5 * (s1 - s3)).collect();
    let line = if with_cohesion {
        linear_fit(&s, &t)?
    } else {
        linear_fit_through_origin(&s, &t)?
    };
    let sin_phi = line.slope;
    if !(sin_phi > 0.0 && sin_phi < 1.0) {
        return None;
    }
    let phi = sin_phi.asin();
    Some(MohrCoulombFit {
        phi_deg: phi.to_degrees(),
        cohesion_pa: line.intercept / phi.cos(),
        r2: line.r2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// σ1 at failure on the envelope: `σ1 = σ3 N + 2 c √N`, `N = tan²(45° + φ/2)`.
    fn sigma1(sigma3: f64, phi_deg: f64, c: f64) -> f64 {
        let k = (45f64 + phi_deg / 2.0).to_radians().tan();
        sigma3 * k * k + 2.0 * c * k
    }

    #[test]
    fn cohesionless_circles_give_back_phi() {
        let circles: Vec<(f64, f64)> = [50e3, 100e3, 200e3, 400e3]
            .iter()
            .map(|&s3| (s3, sigma1(s3, 36.0, 0.0)))
            .collect();
        let f = fit_mohr_coulomb(&circles, false).unwrap();
        assert!((f.phi_deg - 36.0).abs() < 0.1);
        assert!((f.phi_deg - 36.0).abs() < 1e-9);
        assert_eq!(f.cohesion_pa, 0.0);
        assert!((f.r2 - 1.0).abs() < 1e-12);
        // A single test gives sin φ = (σ1 − σ3)/(σ1 + σ3).
        let one = fit_mohr_coulomb(&circles[..1], false).unwrap();
        assert!((one.phi_deg - 36.0).abs() < 1e-9);
    }

    #[test]
    fn cohesive_circles_give_back_phi_and_c() {
        let circles: Vec<(f64, f64)> = [50e3, 100e3, 200e3]
            .iter()
            .map(|&s3| (s3, sigma1(s3, 30.0, 20e3)))
            .collect();
        let f = fit_mohr_coulomb(&circles, true).unwrap();
        assert!((f.phi_deg - 30.0).abs() < 0.1);
        assert!((f.cohesion_pa - 20e3).abs() < 1e-6 * 20e3);
        assert!((f.r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn scattered_circles_fit_between() {
        // Two tests at φ = 34° and 38°, same σ3 spacing: the fit lies between.
        let circles = [
            (100e3, sigma1(100e3, 34.0, 0.0)),
            (200e3, sigma1(200e3, 38.0, 0.0)),
        ];
        let f = fit_mohr_coulomb(&circles, false).unwrap();
        assert!(f.phi_deg > 34.0 && f.phi_deg < 38.0);
        assert!(f.r2 < 1.0);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(fit_mohr_coulomb(&[], false).is_none());
        assert!(fit_mohr_coulomb(&[(100e3, 300e3)], true).is_none());
        assert!(fit_mohr_coulomb(&[(100e3, 100e3)], false).is_none());
        assert!(fit_mohr_coulomb(&[(100e3, f64::NAN)], false).is_none());
    }
}
