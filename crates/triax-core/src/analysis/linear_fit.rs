//! Least-squares straight lines.

use serde::Serialize;

/// A least-squares line `y = slope · x + intercept` and its coefficient of
/// determination `R² = 1 − SS_res / SS_tot` (`SS_tot` about the mean of `y`).
/// When every `y` is equal (`SS_tot = 0`), `R² = 1` if the line passes
/// through every point and `0` otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearFit {
    /// Slope (units of y per unit of x).
    pub slope: f64,
    /// Intercept at `x = 0` (units of y); exactly 0 for a fit through the origin.
    pub intercept: f64,
    /// Coefficient of determination (dimensionless, ≤ 1).
    pub r2: f64,
}

/// Ordinary least squares `y = a + b x`:
/// `b = Σ(x − x̄)(y − ȳ) / Σ(x − x̄)²`, `a = ȳ − b x̄`.
///
/// `None` when the slices differ in length, hold fewer than two points, all
/// `x` are equal, or any value is not finite.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<LinearFit> {
    if x.len() != y.len() || x.len() < 2 || !all_finite(x) || !all_finite(y) {
        return None;
    }
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        sxx += (xi - mx) * (xi - mx);
        sxy += (xi - mx) * (yi - my);
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    finish(x, y, slope, intercept)
}

/// Least squares through the origin `y = b x`: `b = Σ x y / Σ x²`.
/// `R²` is still taken about the mean of `y` (so it can be negative when a
/// line through the origin fits worse than the mean).
///
/// `None` when the slices differ in length, are empty, all `x` are zero, or
/// any value is not finite.
pub fn linear_fit_through_origin(x: &[f64], y: &[f64]) -> Option<LinearFit> {
    if x.len() != y.len() || x.is_empty() || !all_finite(x) || !all_finite(y) {
        return None;
    }
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    finish(x, y, sxy / sxx, 0.0)
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn finish(x: &[f64], y: &[f64], slope: f64, intercept: f64) -> Option<LinearFit> {
    let n = y.len() as f64;
    let my = y.iter().sum::<f64>() / n;
    let (mut ss_res, mut ss_tot, mut ss_y) = (0.0, 0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        let r = yi - (intercept + slope * xi);
        ss_res += r * r;
        ss_tot += (yi - my) * (yi - my);
        ss_y += yi * yi;
    }
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else if ss_res <= f64::EPSILON * ss_y {
        1.0
    } else {
        0.0
    };
    let fit = LinearFit {
        slope,
        intercept,
        r2,
    };
    (slope.is_finite() && intercept.is_finite() && r2.is_finite()).then_some(fit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_has_r2_one() {
        let x: Vec<f64> = (0..10).map(|i| i as f64 * 0.5).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 * x - 2.0).collect();
        let f = linear_fit(&x, &y).unwrap();
        assert!((f.slope - 3.0).abs() < 1e-12);
        assert!((f.intercept + 2.0).abs() < 1e-12);
        assert!((f.r2 - 1.0).abs() < 1e-12);
    }

    /// Symmetric ±e noise on alternating points of y = 2x + 1 (x = 0..9):
    /// with e on even and −e on odd x, Σ(x − x̄)·noise = −5e, Σ(x − x̄)² = 82.5,
    /// so the slope is 2 − 5e/82.5, and R² = 1 − SS_res/SS_tot computed by hand.
    #[test]
    fn noisy_data_by_hand() {
        let e = 0.3;
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, x)| 2.0 * x + 1.0 + if i % 2 == 0 { e } else { -e })
            .collect();
        let f = linear_fit(&x, &y).unwrap();
        let slope = 2.0 - 5.0 * e / 82.5;
        assert!((f.slope - slope).abs() < 1e-12);
        // The mean of the noise is 0, so the line passes through (x̄, ȳ) = (4.5, 10).
        assert!((f.intercept - (10.0 - slope * 4.5)).abs() < 1e-12);
        let ss_res: f64 = x
            .iter()
            .zip(&y)
            .map(|(x, y)| (y - f.intercept - f.slope * x).powi(2))
            .sum();
        let ss_tot: f64 = y.iter().map(|y| (y - 10.0).powi(2)).sum();
        assert!((f.r2 - (1.0 - ss_res / ss_tot)).abs() < 1e-12);
        assert!(f.r2 > 0.99 && f.r2 < 1.0);
    }

    #[test]
    fn through_origin() {
        let x = [1.0, 2.0, 4.0];
        let y = [0.5, 1.0, 2.0];
        let f = linear_fit_through_origin(&x, &y).unwrap();
        assert!((f.slope - 0.5).abs() < 1e-15);
        assert_eq!(f.intercept, 0.0);
        assert!((f.r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(linear_fit(&[], &[]).is_none());
        assert!(linear_fit(&[1.0], &[1.0]).is_none());
        assert!(linear_fit(&[1.0, 1.0], &[1.0, 2.0]).is_none());
        assert!(linear_fit(&[1.0, 2.0], &[1.0]).is_none());
        assert!(linear_fit(&[1.0, f64::NAN], &[1.0, 2.0]).is_none());
        assert!(linear_fit_through_origin(&[0.0, 0.0], &[1.0, 2.0]).is_none());
        let flat = linear_fit(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]).unwrap();
        assert_eq!((flat.slope, flat.r2), (0.0, 1.0));
    }
}
