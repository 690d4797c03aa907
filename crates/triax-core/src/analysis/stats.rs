//! Statistics of replicated tests: the mean of a sample with its standard
//! deviation and Student-t confidence interval, and the standard error and
//! interval of a least-squares slope.
//!
//! The t quantiles come from the exact distribution function of Student's t
//! for an integer number of degrees of freedom (a finite trigonometric sum,
//! Abramowitz & Stegun 1964, eq. 26.7.3 and 26.7.4), inverted by bisection,
//! so every level and every dof is exact to rounding; no table.

use serde::Serialize;

use super::linear_fit::LinearFit;

/// `P(|T| < t)` for Student's t with `dof` ≥ 1 degrees of freedom, `t` ≥ 0.
///
/// With θ = atan(t / √ν) (A&S 26.7.3, 26.7.4):
/// - ν = 1: `2θ/π`;
/// - ν odd ≥ 3: `(2/π)·(θ + sin θ·[cos θ + (2/3) cos³θ + … + (2·4⋯(ν−3))/(1·3⋯(ν−2)) cos^(ν−2)θ])`;
/// - ν even: `sin θ·[1 + (1/2) cos²θ + (1·3)/(2·4) cos⁴θ + … + (1·3⋯(ν−3))/(2·4⋯(ν−2)) cos^(ν−2)θ]`.
///
/// NaN for `dof = 0` or a NaN `t`; 1 for `t = +∞`.
pub fn student_t_central(t: f64, dof: u32) -> f64 {
    if dof == 0 || t.is_nan() {
        return f64::NAN;
    }
    let t = t.abs();
    if t.is_infinite() {
        return 1.0;
    }
    let theta = (t / f64::from(dof).sqrt()).atan();
    let (s, c2) = (theta.sin(), theta.cos().powi(2));
    if dof == 1 {
        2.0 * theta / std::f64::consts::PI
    } else if dof % 2 == 1 {
        let mut term = theta.cos();
        let mut sum = term;
        for k in 1..(dof - 1) / 2 {
            term *= f64::from(2 * k) / f64::from(2 * k + 1) * c2;
            sum += term;
        }
        (2.0 / std::f64::consts::PI * (theta + s * sum)).min(1.0)
    } else {
        let (mut term, mut sum) = (1.0, 1.0);
        for k in 1..dof / 2 {
            term *= f64::from(2 * k - 1) / f64::from(2 * k) * c2;
            sum += term;
        }
        (s * sum).min(1.0)
    }
}

/// The quantile `t` of Student's t with `dof` degrees of freedom at
/// probability `p`: `P(T ≤ t) = p`. `t(0.975, 2) = 4.3027`,
/// `t(0.975, 4) = 2.7764`, → 1.95996 (the normal's) as `dof` grows.
///
/// NaN for `dof = 0` or `p` outside (0, 1).
pub fn student_t_quantile(p: f64, dof: u32) -> f64 {
    if dof == 0 || p.is_nan() || p <= 0.0 || p >= 1.0 {
        return f64::NAN;
    }
    if p < 0.5 {
        return -student_t_quantile(1.0 - p, dof);
    }
    // P(|T| < t) = 2p − 1, increasing in t: bracket, then bisect.
    let target = 2.0 * p - 1.0;
    if target == 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while student_t_central(hi, dof) < target {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if student_t_central(mid, dof) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The two-sided Student-t factor of a confidence `level` (0.95 for 95%):
/// `t((1 + level)/2, dof)`.
pub fn student_t_two_sided(level: f64, dof: u32) -> f64 {
    student_t_quantile(0.5 * (1.0 + level), dof)
}

/// Mean of a sample with its spread and the confidence interval of the mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanInterval {
    /// Sample size.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation `√(Σ(x − x̄)² / (n − 1))`; `None` for n = 1.
    pub sd: Option<f64>,
    /// Half-width of the interval, `t((1 + level)/2, n − 1) · sd / √n`: the
    /// interval is `mean ± half_width`; `None` for n = 1.
    pub half_width: Option<f64>,
}

impl MeanInterval {
    /// Lower end of the interval.
    pub fn low(&self) -> Option<f64> {
        self.half_width.map(|h| self.mean - h)
    }

    /// Upper end of the interval.
    pub fn high(&self) -> Option<f64> {
        self.half_width.map(|h| self.mean + h)
    }
}

/// The mean of `values`, their standard deviation and the Student-t
/// interval of the mean at confidence `level` (independent values from one
/// normal population; n − 1 degrees of freedom). `None` when `values` is
/// empty or holds a non-finite value.
pub fn mean_interval(values: &[f64], level: f64) -> Option<MeanInterval> {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Some(MeanInterval {
            n,
            mean,
            sd: None,
            half_width: None,
        });
    }
    let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
    let sd = (ss / (n - 1) as f64).sqrt();
    let dof = u32::try_from(n - 1).unwrap_or(u32::MAX);
    let half = student_t_two_sided(level, dof) * sd / (n as f64).sqrt();
    Some(MeanInterval {
        n,
        mean,
        sd: Some(sd),
        half_width: Some(half),
    })
}

/// The uncertainty of a least-squares slope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlopeInterval {
    /// Standard error of the slope, `√(SS_res / (n − 2) / Σ(x − x̄)²)`.
    pub standard_error: f64,
    /// Degrees of freedom, n − 2.
    pub dof: u32,
    /// Half-width of the interval, `t((1 + level)/2, n − 2) · standard_error`:
    /// the slope's interval is `slope ± half_width`.
    pub half_width: f64,
}

/// The standard error of the slope of `fit` (a [`super::linear_fit`] of `y`
/// on `x`) and its Student-t interval at confidence `level` (independent
/// normal residuals of one variance; n − 2 degrees of freedom). `None` for
/// fewer than three points, slices of different lengths, all `x` equal or a
/// non-finite value.
pub fn slope_interval(x: &[f64], y: &[f64], fit: &LinearFit, level: f64) -> Option<SlopeInterval> {
    let n = x.len();
    if n != y.len() || n < 3 || x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - fit.intercept - fit.slope * xi).powi(2))
        .sum();
    let dof = u32::try_from(n - 2).unwrap_or(u32::MAX);
    let standard_error = (ss_res / f64::from(dof) / sxx).sqrt();
    let half_width = student_t_two_sided(level, dof) * standard_error;
    standard_error.is_finite().then_some(SlopeInterval {
        standard_error,
        dof,
        half_width,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::linear_fit;

    /// Printed tables of t(0.975, ν) (four decimals, e.g. NIST/SEMATECH
    /// e-Handbook 1.3.6.7.2), and the two closed forms: ν = 1 is the Cauchy
    /// distribution, t = tan(π (p − 1/2)); ν = 2 has P(|T| < t) = t/√(2 + t²),
    /// so t = a √(2/(1 − a²)) with a = 2p − 1.
    #[test]
    fn t_quantiles_match_the_tables_and_the_closed_forms() {
        let table = [
            (1, 12.7062),
            (2, 4.3027),
            (3, 3.1824),
            (4, 2.7764),
            (5, 2.5706),
            (10, 2.2281),
            (20, 2.0860),
            (30, 2.0423),
            (100, 1.9840),
        ];
        for (dof, t) in table {
            let got = student_t_quantile(0.975, dof);
            assert!((got - t).abs() < 6e-5, "t(0.975, {dof}) = {got}, table {t}");
        }
        let cauchy = (std::f64::consts::PI * 0.475).tan();
        assert!((student_t_quantile(0.975, 1) - cauchy).abs() < 1e-12);
        let a: f64 = 0.95;
        let two = a * (2.0 / (1.0 - a * a)).sqrt();
        assert!((student_t_quantile(0.975, 2) - two).abs() < 1e-12);
        // One-sided 95% of ν = 4 (2.1318), symmetry, the normal limit.
        assert!((student_t_quantile(0.95, 4) - 2.1318).abs() < 6e-5);
        assert!((student_t_quantile(0.025, 4) + student_t_quantile(0.975, 4)).abs() < 1e-12);
        assert!((student_t_quantile(0.975, 100_000) - 1.959_96).abs() < 1e-4);
        assert_eq!(student_t_quantile(0.5, 3), 0.0);
        assert!(student_t_quantile(0.975, 0).is_nan());
        assert!(student_t_quantile(1.0, 3).is_nan());
        // The central probability it inverts, at the quantile.
        assert!((student_t_central(student_t_quantile(0.975, 7), 7) - 0.95).abs() < 1e-12);
    }

    /// 1, 2, 3, 4, 5: mean 3, s² = 10/4, s = 1.581139, s/√5 = 0.707107,
    /// t(0.975, 4) = 2.776445: 3 ± 1.963243 = [1.036757, 4.963243].
    #[test]
    fn the_95_percent_interval_of_a_known_sample() {
        let m = mean_interval(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.95).unwrap();
        assert_eq!(m.n, 5);
        assert!((m.mean - 3.0).abs() < 1e-15);
        assert!((m.sd.unwrap() - 2.5_f64.sqrt()).abs() < 1e-15);
        let half = 2.776_445 * 2.5_f64.sqrt() / 5.0_f64.sqrt();
        assert!((m.half_width.unwrap() - half).abs() < 1e-6, "{m:?}");
        assert!((m.low().unwrap() - 1.036_757).abs() < 1e-5);
        assert!((m.high().unwrap() - 4.963_243).abs() < 1e-5);
        // Three replicates 430, 440, 450: s = 10, half = 4.302653 · 10 / √3.
        let m = mean_interval(&[440.0, 430.0, 450.0], 0.95).unwrap();
        assert!((m.mean - 440.0).abs() < 1e-12);
        assert!((m.sd.unwrap() - 10.0).abs() < 1e-12);
        assert!((m.half_width.unwrap() - 24.841_6).abs() < 1e-3);
        // One value: a mean, no spread; nothing: nothing.
        let one = mean_interval(&[7.0], 0.95).unwrap();
        assert_eq!((one.mean, one.sd, one.half_width), (7.0, None, None));
        assert!(mean_interval(&[], 0.95).is_none());
        assert!(mean_interval(&[1.0, f64::NAN], 0.95).is_none());
    }

    /// x = 0, 1, 2, 3 and y = 0, 2, 2, 4: x̄ = 1.5, ȳ = 2, Sxx = 5, Sxy = 6,
    /// slope 1.2, intercept 0.2, residuals −0.2, 0.6, −0.6, 0.2, SS_res = 0.8,
    /// s² = 0.8/2 = 0.4, SE = √(0.4/5) = √0.08, half-width t(0.975, 2)·SE.
    #[test]
    fn the_slope_interval_of_known_data() {
        let (x, y) = ([0.0, 1.0, 2.0, 3.0], [0.0, 2.0, 2.0, 4.0]);
        let fit = linear_fit(&x, &y).unwrap();
        assert!((fit.slope - 1.2).abs() < 1e-12 && (fit.intercept - 0.2).abs() < 1e-12);
        let s = slope_interval(&x, &y, &fit, 0.95).unwrap();
        assert_eq!(s.dof, 2);
        assert!((s.standard_error - 0.08_f64.sqrt()).abs() < 1e-12);
        assert!((s.half_width - 4.302_653 * 0.08_f64.sqrt()).abs() < 1e-5);
        // An exact line has no spread; two points leave no degree of freedom.
        let exact = [1.0, 3.0, 5.0, 7.0];
        let f = linear_fit(&x, &exact).unwrap();
        let s = slope_interval(&x, &exact, &f, 0.95).unwrap();
        assert!(s.standard_error < 1e-12 && s.half_width < 1e-11);
        let f = linear_fit(&x[..2], &y[..2]).unwrap();
        assert!(slope_interval(&x[..2], &y[..2], &f, 0.95).is_none());
    }
}
