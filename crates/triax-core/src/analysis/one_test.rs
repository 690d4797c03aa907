//! Results of one triaxial test from its shear-stage time series (SPEC §5.4).
//!
//! Conventions: stresses in Pa, strains as fractions, compression positive;
//! `q = σ1 − σ3`. The series starts at the end of consolidation, and strains
//! used as lengths (E50, the windows) are measured from its first sample.

use serde::{Deserialize, Serialize};

use super::linear_fit::linear_fit;

/// The shear stage of one test, sample by sample. If the slices differ in
/// length, only the common prefix is used.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Axial strain ε1 (fraction, compression positive).
    pub axial_strain: &'a [f64],
    /// Volumetric strain εv (fraction, contraction positive).
    pub volumetric_strain: &'a [f64],
    /// Axial stress σ1 (Pa, compression positive).
    pub sigma1: &'a [f64],
    /// Radial (confining) stress σ3 (Pa, compression positive).
    pub sigma3: &'a [f64],
}

impl Series<'_> {
    /// Number of usable samples: the shortest of the four slices.
    pub fn len(&self) -> usize {
        self.axial_strain
            .len()
            .min(self.volumetric_strain.len())
            .min(self.sigma1.len())
            .min(self.sigma3.len())
    }

    /// Whether there is no usable sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Deviatoric stress `q = σ1 − σ3` (Pa) of sample `i`.
    fn q(&self, i: usize) -> f64 {
        self.sigma1[i] - self.sigma3[i]
    }
}

/// Windows (in axial strain, fractions) used by [`analyse_test`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnalysisOptions {
    /// Residual q is the mean q of the samples within this strain of the last
    /// sample. Default 0.01 (the last 1 % of strain, SPEC §5.4).
    pub residual_window: f64,
    /// Width of the centred window of the local least-squares fit of εv
    /// against ε1 that gives the dilation rate. Default 0.005 (0.5 %): wide
    /// enough to hold ~5 samples at the default recording interval of 0.1 %
    /// and to smooth the grain-scale noise, narrow against the ~1–3 % over
    /// which the dilation rate of a dense specimen changes.
    pub dilatancy_window: f64,
    /// The initial tangent modulus is the slope of the least-squares line of
    /// q against ε1 over the first `initial_window` of strain (at least the
    /// first three samples). Default 0.002 (0.2 %): the first few recorded
    /// samples, before yielding. For a hyperbolic curve `q = ε/(a + bε)` the
    /// fitted slope is about `(1/a)(1 − w/(a q_ult))`, `q_ult = 1/b`, so a
    /// soft, weak specimen needs a smaller window to approach `1/a`.
    pub initial_window: f64,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            residual_window: 0.01,
            dilatancy_window: 0.005,
            initial_window: 0.002,
        }
    }
}

/// Results of one test (SPEC §5.4). `None` where the quantity is undefined
/// for the series (too short, q never rising above 0, …); never NaN.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TestAnalysis {
    /// Peak deviatoric stress `q_peak = max (σ1 − σ3)` (Pa).
    pub q_peak_pa: Option<f64>,
    /// Axial strain at the (first) peak (fraction).
    pub axial_strain_at_peak: Option<f64>,
    /// σ3 at the peak (Pa): with `sigma1_at_peak_pa`, the peak Mohr circle.
    pub sigma3_at_peak_pa: Option<f64>,
    /// σ1 at the peak (Pa).
    pub sigma1_at_peak_pa: Option<f64>,
    /// Residual q: mean q over the last `residual_window` of strain (Pa).
    pub q_residual_pa: Option<f64>,
    /// Peak friction angle φ (degrees), `sin φ = (σ1 − σ3)/(σ1 + σ3)` at the
    /// peak (cohesionless, one test). `None` if `q_peak ≤ 0`.
    pub friction_angle_deg: Option<f64>,
    /// Largest dilation rate `−dεv/dε1` over the series (dimensionless;
    /// negative if the specimen only contracts).
    pub max_dilation_rate: Option<f64>,
    /// Axial strain at the centre of the window of the largest dilation rate.
    pub axial_strain_at_max_dilation: Option<f64>,
    /// Dilatancy angle ψ (degrees) at the largest dilation rate:
    /// `sin ψ = −(dεv/dε1)/(2 − dεv/dε1)`; negative for contraction.
    pub dilatancy_angle_deg: Option<f64>,
    /// Axial strain of the largest contraction (largest εv; the first such
    /// sample), where the secant dilatancy angle starts.
    pub axial_strain_at_max_contraction: Option<f64>,
    /// Secant dilatancy angle ψ_s (degrees): the same relation as
    /// `dilatancy_angle_deg` with the secant rate
    /// `−Δεv/Δε1` from the largest contraction to the last sample; `None`
    /// when the largest contraction is the last sample (no dilation).
    pub secant_dilatancy_angle_deg: Option<f64>,
    /// Secant modulus `E50 = (q_peak/2)/(ε50 − ε1,0)` (Pa), ε50 the strain
    /// where q first reaches `q_peak/2` (linear between samples), ε1,0 the
    /// first sample's strain.
    pub e50_pa: Option<f64>,
    /// ε50: axial strain where q first reaches `q_peak/2` (fraction).
    pub axial_strain_at_half_peak: Option<f64>,
    /// Initial tangent modulus (Pa): least-squares slope of q against ε1 over
    /// the first `initial_window` of strain.
    pub initial_modulus_pa: Option<f64>,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Analyses the shear stage of one test: peak, residual, φ, ψ, E50 and the
/// initial modulus (see [`TestAnalysis`] for each definition and
/// [`AnalysisOptions`] for the windows).
pub fn analyse_test(s: &Series, opts: &AnalysisOptions) -> TestAnalysis {
    let n = s.len();
    let mut out = TestAnalysis::default();
    if n == 0 {
        return out;
    }
    let eps = &s.axial_strain[..n];
    let eps0 = eps[0];

    // Peak: the first sample of largest finite q.
    let mut peak: Option<usize> = None;
    for i in 0..n {
        let q = s.q(i);
        if q.is_finite() && !matches!(peak, Some(p) if s.q(p) >= q) {
            peak = Some(i);
        }
    }
    if let Some(p) = peak {
        let q_peak = s.q(p);
        out.q_peak_pa = Some(q_peak);
        out.axial_strain_at_peak = finite(eps[p]);
        out.sigma1_at_peak_pa = Some(s.sigma1[p]);
        out.sigma3_at_peak_pa = Some(s.sigma3[p]);
        let sum = s.sigma1[p] + s.sigma3[p];
        if q_peak > 0.0 && sum > 0.0 && q_peak <= sum {
            out.friction_angle_deg = finite((q_peak / sum).asin().to_degrees());
        }
        if q_peak > 0.0 {
            if let Some(e50) = strain_at_first_crossing(s, eps, p, 0.5 * q_peak) {
                out.axial_strain_at_half_peak = Some(e50);
                if e50 > eps0 {
                    out.e50_pa = finite(0.5 * q_peak / (e50 - eps0));
                }
            }
        }
    }

    out.q_residual_pa = residual_q(s, eps, opts.residual_window);

    if let Some((rate, at)) = max_dilation_rate(s, eps, opts.dilatancy_window) {
        out.max_dilation_rate = Some(rate);
        out.axial_strain_at_max_dilation = Some(at);
        out.dilatancy_angle_deg = dilatancy_angle(rate);
    }

    if let Some((at, rate)) = secant_dilation_rate(s, eps) {
        out.axial_strain_at_max_contraction = Some(at);
        out.secant_dilatancy_angle_deg = rate.and_then(dilatancy_angle);
    }

    out.initial_modulus_pa = initial_modulus(s, eps, opts.initial_window);
    out
}

/// ψ (degrees) of a dilation rate `r = −dεv/dε1`: `sin ψ = r/(2 + r)`.
fn dilatancy_angle(rate: f64) -> Option<f64> {
    let sin_psi = rate / (2.0 + rate);
    if 2.0 + rate > 0.0 && (-1.0..=1.0).contains(&sin_psi) {
        finite(sin_psi.asin().to_degrees())
    } else {
        None
    }
}

/// The strain of the largest contraction (first sample of largest finite
/// εv) and the secant dilation rate `−(εv,last − εv,c)/(ε1,last − ε1,c)`
/// from it to the last sample (`None` if that sample is the last one).
fn secant_dilation_rate(s: &Series, eps: &[f64]) -> Option<(f64, Option<f64>)> {
    let n = eps.len();
    let ev = &s.volumetric_strain[..n];
    let mut c: Option<usize> = None;
    for i in 0..n {
        if ev[i].is_finite() && !matches!(c, Some(k) if ev[k] >= ev[i]) {
            c = Some(i);
        }
    }
    let c = c?;
    let last = n - 1;
    if c == last || !(ev[last].is_finite() && eps[last].is_finite()) || eps[last] <= eps[c] {
        return Some((eps[c], None));
    }
    let rate = -(ev[last] - ev[c]) / (eps[last] - eps[c]);
    Some((eps[c], finite(rate)))
}

/// Strain where q first reaches `target`, searching samples `0..=peak`,
/// linear between the samples around the crossing. `None` if the first
/// sample is already at or above the target.
fn strain_at_first_crossing(s: &Series, eps: &[f64], peak: usize, target: f64) -> Option<f64> {
    let i = (0..=peak).find(|&i| s.q(i) >= target)?;
    if i == 0 {
        return None;
    }
    let (q0, q1) = (s.q(i - 1), s.q(i));
    let t = if q1 > q0 {
        (target - q0) / (q1 - q0)
    } else {
        1.0
    };
    finite(eps[i - 1] + t.clamp(0.0, 1.0) * (eps[i] - eps[i - 1]))
}

/// Relative slack on window bounds, so that samples recorded at multiples of
/// a strain interval fall inside windows of a multiple of it.
const WINDOW_SLACK: f64 = 1e-9;

/// Mean q of the samples with `ε1 ≥ ε1,last − window`.
fn residual_q(s: &Series, eps: &[f64], window: f64) -> Option<f64> {
    let last = eps[eps.len() - 1];
    let from = last - window * (1.0 + WINDOW_SLACK);
    let (mut sum, mut count) = (0.0, 0usize);
    for i in 0..eps.len() {
        if eps[i] >= from && s.q(i).is_finite() {
            sum += s.q(i);
            count += 1;
        }
    }
    (count > 0).then(|| sum / count as f64).and_then(finite)
}

/// Largest `−dεv/dε1` over the series, with the strain where it occurs.
///
/// At every sample `i` whose centred window `[ε_i − w/2, ε_i + w/2]` lies
/// within the strain range of the series, the slope is that of the
/// least-squares line of εv against ε1 over the contiguous samples around
/// `i` inside the window. A series shorter than one window is fitted as a
/// whole (reported at its middle sample). Cost: samples × samples per window.
fn max_dilation_rate(s: &Series, eps: &[f64], window: f64) -> Option<(f64, f64)> {
    let n = eps.len();
    let ev = &s.volumetric_strain[..n];
    let half = 0.5 * window * (1.0 + WINDOW_SLACK);
    let lo = eps.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = eps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut best: Option<(f64, f64)> = None;
    for i in 0..n {
        let e = eps[i];
        if e - half < lo - WINDOW_SLACK * window || e + half > hi + WINDOW_SLACK * window {
            continue;
        }
        let mut a = i;
        while a > 0 && (eps[a - 1] - e).abs() <= half {
            a -= 1;
        }
        let mut b = i;
        while b + 1 < n && (eps[b + 1] - e).abs() <= half {
            b += 1;
        }
        if let Some(fit) = linear_fit(&eps[a..=b], &ev[a..=b]) {
            let rate = -fit.slope;
            if !matches!(best, Some((r, _)) if r >= rate) {
                best = Some((rate, e));
            }
        }
    }
    if best.is_none() && window > 0.0 && hi - lo < window {
        let fit = linear_fit(eps, ev)?;
        best = Some((-fit.slope, eps[n / 2]));
    }
    best.filter(|(r, e)| r.is_finite() && e.is_finite())
}

/// Least-squares slope of q against ε1 over the samples with
/// `ε1 − ε1,0 ≤ window`, at least the first three samples.
fn initial_modulus(s: &Series, eps: &[f64], window: f64) -> Option<f64> {
    let n = eps.len();
    let eps0 = eps[0];
    let limit = window * (1.0 + WINDOW_SLACK);
    let in_window = eps.iter().take_while(|&&e| e - eps0 <= limit).count();
    let m = in_window.max(3).min(n);
    let q: Vec<f64> = (0..m).map(|i| s.q(i)).collect();
    linear_fit(&eps[..m], &q).map(|f| f.slope)
}

#[cfg(test)]
mod tests {
    use super::*;

    const S3: f64 = 100e3;

    /// Builds a series on a uniform strain grid `ε = k·step`, `k = 0..=n`.
    struct Owned {
        e1: Vec<f64>,
        ev: Vec<f64>,
        s1: Vec<f64>,
        s3: Vec<f64>,
    }

    impl Owned {
        fn new(step: f64, n: usize, q: impl Fn(f64) -> f64, ev: impl Fn(f64) -> f64) -> Self {
            let e1: Vec<f64> = (0..=n).map(|k| k as f64 * step).collect();
            Self {
                ev: e1.iter().map(|&e| ev(e)).collect(),
                s1: e1.iter().map(|&e| S3 + q(e)).collect(),
                s3: vec![S3; n + 1],
                e1,
            }
        }
        fn series(&self) -> Series<'_> {
            Series {
                axial_strain: &self.e1,
                volumetric_strain: &self.ev,
                sigma1: &self.s1,
                sigma3: &self.s3,
            }
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a / b - 1.0).abs()
    }

    /// Hyperbolic (Kondner) curve `q = ε/(a + bε)`: `E_initial = 1/a`; with
    /// `h = q_peak/2`, `ε50 = a h/(1 − b h)` and `E50 = (1 − b h)/a`.
    /// Over a window `w` from 0, `q ≈ E0 ε − E0² ε²/q_ult`, and the
    /// least-squares slope of `ε²` on a uniform grid over `[0, w]` is `w`, so
    /// the fitted initial slope is `E0 (1 − E0 w/q_ult)` to first order.
    #[test]
    fn hyperbolic_curve_moduli() {
        let (e0, q_ult) = (50e6, 400e3);
        let (a, b) = (1.0 / e0, 1.0 / q_ult);
        let t = Owned::new(1e-5, 10_000, |e| e / (a + b * e), |_| 0.0);
        let w = 4e-5;
        let opts = AnalysisOptions {
            initial_window: w,
            ..AnalysisOptions::default()
        };
        let r = analyse_test(&t.series(), &opts);
        let q_peak = 0.1 / (a + b * 0.1);
        assert!(rel(r.q_peak_pa.unwrap(), q_peak) < 1e-12);
        assert!((r.axial_strain_at_peak.unwrap() - 0.1).abs() < 1e-12);
        let h = q_peak / 2.0;
        assert!(rel(r.axial_strain_at_half_peak.unwrap(), a * h / (1.0 - b * h)) < 1e-4);
        assert!(rel(r.e50_pa.unwrap(), (1.0 - b * h) / a) < 1e-4);
        let e_init = r.initial_modulus_pa.unwrap();
        assert!(rel(e_init, e0 * (1.0 - e0 * w / q_ult)) < 1e-4);
        assert!(rel(e_init, e0) < 6e-3);
    }

    /// `q = q_p (ε/ε_p) exp(1 − ε/ε_p)` peaks at `ε_p` with value `q_p`; φ at
    /// the peak is `asin(q_p / (σ1 + σ3))`.
    #[test]
    fn known_peak_and_friction_angle() {
        let (qp, ep) = (250e3, 0.02);
        let t = Owned::new(1e-4, 800, |e| qp * (e / ep) * (1.0 - e / ep).exp(), |_| 0.0);
        let r = analyse_test(&t.series(), &AnalysisOptions::default());
        assert!(rel(r.q_peak_pa.unwrap(), qp) < 1e-12);
        assert!((r.axial_strain_at_peak.unwrap() - ep).abs() < 1e-12);
        let phi = (qp / (S3 + qp + S3)).asin().to_degrees();
        assert!((r.friction_angle_deg.unwrap() - phi).abs() < 1e-9);
        assert_eq!(r.sigma3_at_peak_pa, Some(S3));
        assert!(rel(r.sigma1_at_peak_pa.unwrap(), S3 + qp) < 1e-12);
    }

    /// `q = k ε` on ε = 0 … 0.06 in steps of 1e-3: the last 1 % holds the
    /// samples 0.05 … 0.06, whose mean q is `k · 0.055`.
    #[test]
    fn residual_is_mean_over_last_percent() {
        let k = 1e6;
        let t = Owned::new(1e-3, 60, |e| k * e, |_| 0.0);
        let r = analyse_test(&t.series(), &AnalysisOptions::default());
        assert!(rel(r.q_residual_pa.unwrap(), k * 0.055) < 1e-9);
    }

    /// `εv = c ε1` gives `dεv/dε1 = c` everywhere and
    /// `sin ψ = −c/(2 − c)`, for dilation (c < 0) and contraction (c > 0).
    #[test]
    fn linear_volumetric_strain_gives_exact_psi() {
        for c in [-0.4, 0.2] {
            let t = Owned::new(1e-3, 60, |e| 1e6 * e, |e| c * e);
            let r = analyse_test(&t.series(), &AnalysisOptions::default());
            assert!((r.max_dilation_rate.unwrap() + c).abs() < 1e-9);
            let psi = (-c / (2.0 - c)).asin().to_degrees();
            assert!((r.dilatancy_angle_deg.unwrap() - psi).abs() < 1e-6);
            assert_eq!(r.dilatancy_angle_deg.unwrap() < 0.0, c > 0.0);
        }
    }

    /// `εv = α ε − β ε²`: the rate `−dεv/dε1 = 2βε − α` grows with strain, and
    /// a least-squares line over a symmetric window of a parabola has the
    /// slope of its centre, so the maximum is at the last full window,
    /// centred at `ε_end − w/2`.
    #[test]
    fn secant_psi_from_the_largest_contraction_to_the_end() {
        // εv rises as 0.4·ε1 to ε1 = 1% (largest contraction 0.4%), then
        // falls with slope −0.9 to the end at ε1 = 6%: the secant rate is
        // exactly 0.9 whatever the tangent's noise in between.
        let s = Owned::new(
            1e-3,
            60,
            |e| 1e5 * e,
            |e| {
                if e <= 0.01 + 1e-12 {
                    0.4 * e
                } else {
                    0.004 - 0.9 * (e - 0.01) + 1e-4 * (1e3 * e).sin()
                }
            },
        );
        let mut owned = s;
        // Pin the end point to the noise-free line, so the secant is exact.
        let last = owned.ev.len() - 1;
        owned.ev[last] = 0.004 - 0.9 * 0.05;
        let a = analyse_test(&owned.series(), &AnalysisOptions::default());
        let at = a.axial_strain_at_max_contraction.unwrap();
        assert!((at - 0.01).abs() < 1e-12, "{at}");
        let psi = (0.9f64 / 2.9).asin().to_degrees();
        let got = a.secant_dilatancy_angle_deg.unwrap();
        assert!((got - psi).abs() < 1e-9, "{got} vs {psi}");
        // A specimen that only contracts has no secant ψ.
        let c = Owned::new(1e-3, 30, |e| 1e5 * e, |e| 0.3 * e);
        let a = analyse_test(&c.series(), &AnalysisOptions::default());
        assert_eq!(a.secant_dilatancy_angle_deg, None);
        assert_eq!(a.axial_strain_at_max_contraction, Some(0.03));
    }

    #[test]
    fn dilation_rate_uses_full_centred_windows() {
        let (alpha, beta) = (0.3, 10.0);
        let t = Owned::new(1e-3, 60, |e| 1e6 * e, |e| alpha * e - beta * e * e);
        let r = analyse_test(&t.series(), &AnalysisOptions::default());
        // Full windows need ε − w/2 ≥ 0 and ε + w/2 ≤ 0.06: the last centre on
        // the grid is 0.057 (window 0.0545–0.0595, five samples, symmetric).
        let centre = 0.057;
        assert!((r.axial_strain_at_max_dilation.unwrap() - centre).abs() < 1e-12);
        assert!((r.max_dilation_rate.unwrap() - (2.0 * beta * centre - alpha)).abs() < 1e-9);
    }

    #[test]
    fn degenerate_series() {
        let empty = Series {
            axial_strain: &[],
            volumetric_strain: &[],
            sigma1: &[],
            sigma3: &[],
        };
        assert_eq!(
            analyse_test(&empty, &AnalysisOptions::default()),
            TestAnalysis::default()
        );
        // q falling from 0: peak at the first sample, no φ, no E50.
        let t = Owned::new(1e-3, 20, |e| -1e6 * e, |_| 0.0);
        let r = analyse_test(&t.series(), &AnalysisOptions::default());
        assert_eq!(r.q_peak_pa, Some(0.0));
        assert_eq!(r.friction_angle_deg, None);
        assert_eq!(r.e50_pa, None);
        assert!(r.initial_modulus_pa.unwrap() < 0.0);
        // One sample: a peak, but no slopes.
        let one = Series {
            axial_strain: &[0.0],
            volumetric_strain: &[0.0],
            sigma1: &[150e3],
            sigma3: &[100e3],
        };
        let r = analyse_test(&one, &AnalysisOptions::default());
        assert_eq!(r.q_peak_pa, Some(50e3));
        assert_eq!(r.e50_pa, None);
        assert_eq!(r.initial_modulus_pa, None);
        assert_eq!(r.dilatancy_angle_deg, None);
        // Mismatched lengths use the common prefix; NaN samples are skipped
        // by the peak search.
        let s = Series {
            axial_strain: &[0.0, 0.001, 0.002, 0.003],
            volumetric_strain: &[0.0, 0.0, 0.0],
            sigma1: &[100e3, f64::NAN, 120e3, 130e3],
            sigma3: &[100e3; 4],
        };
        let r = analyse_test(&s, &AnalysisOptions::default());
        assert_eq!(r.q_peak_pa, Some(20e3));
        assert_eq!(r.axial_strain_at_peak, Some(0.002));
    }

    #[test]
    fn short_series_fits_whole_for_dilation() {
        let t = Owned::new(1e-3, 3, |e| 1e6 * e, |e| -0.1 * e);
        let r = analyse_test(&t.series(), &AnalysisOptions::default());
        assert!((r.max_dilation_rate.unwrap() - 0.1).abs() < 1e-9);
    }
}
