//! Grading statistics of a particle set, **by volume** (as a sieve analysis).
//!
//! The grading curve of a set of spheres is the cumulative volume fraction
//! passing against size: with the distinct diameters `d_0 < d_1 < … < d_m`
//! and `P_j = 100 · Σ_{d_i ≤ d_j} v_i / Σ v_i` (`v = π d³/6`), the curve is
//! the polyline `(d_0, 0), (d_0, P_0), (d_1, P_1), …, (d_m, 100)`, linear in
//! `ln d` between points. `Dxx` is where that curve reaches `xx` %: on the
//! first, vertical segment it is `d_0`; otherwise
//! `Dxx = d_{j−1} (d_j/d_{j−1})^t` with `t = (xx − P_{j−1})/(P_j − P_{j−1})`.
//! For a single size every `Dxx` is that size and `Cu = Cc = 1`.

use serde::Serialize;

use super::gradation::sphere_volume;

/// Grading statistics of a particle set, by volume. Sizes in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct GradingStats {
    /// Number of particles.
    pub n: usize,
    /// Smallest diameter (m).
    pub d_min: f64,
    /// Largest diameter (m).
    pub d_max: f64,
    /// Size with 10 % of the solid volume finer (m).
    pub d10: f64,
    /// Size with 30 % of the solid volume finer (m).
    pub d30: f64,
    /// Size with 50 % of the solid volume finer (m).
    pub d50: f64,
    /// Size with 60 % of the solid volume finer (m).
    pub d60: f64,
    /// Coefficient of uniformity `Cu = D60 / D10` (dimensionless).
    pub cu: f64,
    /// Coefficient of curvature `Cc = D30² / (D10 · D60)` (dimensionless).
    pub cc: f64,
}

impl GradingStats {
    /// Statistics of the diameters `diameters` (m), by volume (see the module
    /// doc for the interpolation). `None` when the list is empty or holds a
    /// diameter that is not positive and finite.
    pub fn from_diameters(diameters: &[f64]) -> Option<Self> {
        if diameters.is_empty() || !diameters.iter().all(|&d| d.is_finite() && d > 0.0) {
            return None;
        }
        let curve = grading_curve(diameters);
        let d10 = size_at_percent(&curve, 10.0);
        let d30 = size_at_percent(&curve, 30.0);
        let d50 = size_at_percent(&curve, 50.0);
        let d60 = size_at_percent(&curve, 60.0);
        Some(Self {
            n: diameters.len(),
            d_min: curve[0].0,
            d_max: curve[curve.len() - 1].0,
            d10,
            d30,
            d50,
            d60,
            cu: d60 / d10,
            cc: d30 * d30 / (d10 * d60),
        })
    }
}

/// The grading curve by volume: `(size m, percent passing)` points, sizes
/// non-decreasing, starting with `(d_min, 0)` and then one point per distinct
/// diameter with the percent of the solid volume in grains of that size or
/// finer (the last is `(d_max, 100)`). Plot it with straight segments on a
/// log size axis; write it as a CSV as is. Empty for an empty list; the
/// diameters should be positive and finite.
pub fn grading_curve(diameters: &[f64]) -> Vec<(f64, f64)> {
    if diameters.is_empty() {
        return Vec::new();
    }
    let mut sorted = diameters.to_vec();
    sorted.sort_by(f64::total_cmp);
    let total: f64 = sorted.iter().map(|&d| sphere_volume(d)).sum();
    let mut curve = vec![(sorted[0], 0.0)];
    let mut cum = 0.0;
    for (i, &d) in sorted.iter().enumerate() {
        cum += sphere_volume(d);
        let last_of_size = i + 1 == sorted.len() || sorted[i + 1] != d;
        if last_of_size {
            curve.push((d, 100.0 * cum / total));
        }
    }
    // Rounding in the running sum must not leave the curve short of 100 %.
    let last = curve.len() - 1;
    curve[last].1 = 100.0;
    curve
}

/// Size (m) at which a grading curve (from [`grading_curve`]) reaches
/// `percent`, interpolated linearly in `ln d` (the module doc gives the
/// formula). `NaN` for an empty curve.
pub fn size_at_percent(curve: &[(f64, f64)], percent: f64) -> f64 {
    let Some(&(first, _)) = curve.first() else {
        return f64::NAN;
    };
    if percent <= 0.0 {
        return first;
    }
    for k in 1..curve.len() {
        let (d1, p1) = curve[k];
        if p1 >= percent {
            let (d0, p0) = curve[k - 1];
            if d1 == d0 || p1 <= p0 {
                return d1;
            }
            let t = ((percent - p0) / (p1 - p0)).clamp(0.0, 1.0);
            return d0 * (d1 / d0).powf(t);
        }
    }
    curve[curve.len() - 1].0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    #[test]
    fn single_size_convention() {
        let s = GradingStats::from_diameters(&[0.008; 5]).unwrap();
        assert_eq!(s.n, 5);
        for d in [s.d_min, s.d_max, s.d10, s.d30, s.d50, s.d60] {
            assert_eq!(d, 0.008);
        }
        assert_eq!(s.cu, 1.0);
        assert_eq!(s.cc, 1.0);
        assert_eq!(
            grading_curve(&[0.008; 5]),
            vec![(0.008, 0.0), (0.008, 100.0)]
        );
    }

    /// One 1 mm and one 2 mm grain: volumes 1 : 8, so P(1 mm) = 100/9 %.
    /// D10 lies on the vertical first segment: 1 mm. Above, with
    /// t = (xx − 100/9)/(800/9): t30 = 170/800, t50 = 350/800, t60 = 440/800
    /// and Dxx = 1 mm · 2^t.
    #[test]
    fn two_grains_by_hand() {
        let d = [0.002, 0.001];
        let c = grading_curve(&d);
        assert_eq!(c.len(), 3);
        assert!(close(c[1].1, 100.0 / 9.0));
        let s = GradingStats::from_diameters(&d).unwrap();
        assert_eq!(s.d_min, 0.001);
        assert_eq!(s.d_max, 0.002);
        assert!(close(s.d10, 0.001));
        assert!(close(s.d30, 0.001 * 2f64.powf(0.2125)));
        assert!(close(s.d50, 0.001 * 2f64.powf(0.4375)));
        assert!(close(s.d60, 0.001 * 2f64.powf(0.55)));
        assert!(close(s.cu, 2f64.powf(0.55)));
        assert!(close(s.cc, 2f64.powf(2.0 * 0.2125 - 0.55)));
    }

    /// 243 grains of 1 mm and one of 3 mm (27 mm³-units): 90 % / 10 % by
    /// volume, so D10 … D60 are all 1 mm and Cu = Cc = 1.
    #[test]
    fn ninety_ten_mixture_d50_is_the_small_size() {
        let mut d = vec![0.001; 243];
        d.push(0.003);
        let s = GradingStats::from_diameters(&d).unwrap();
        assert_eq!(s.n, 244);
        assert_eq!((s.d10, s.d50, s.d60), (0.001, 0.001, 0.001));
        assert_eq!(s.d_max, 0.003);
        assert_eq!((s.cu, s.cc), (1.0, 1.0));
        let c = grading_curve(&d);
        assert!(close(c[1].1, 90.0));
        assert_eq!(c[2], (0.003, 100.0));
    }

    #[test]
    fn bad_input_gives_none() {
        assert!(GradingStats::from_diameters(&[]).is_none());
        assert!(GradingStats::from_diameters(&[0.001, 0.0]).is_none());
        assert!(GradingStats::from_diameters(&[0.001, f64::NAN]).is_none());
        assert!(grading_curve(&[]).is_empty());
        assert!(size_at_percent(&[], 50.0).is_nan());
    }

    #[test]
    fn serializes_to_json() {
        let s = GradingStats::from_diameters(&[0.001, 0.002]).unwrap();
        let j = serde_json::to_string(&s).unwrap();
        assert!(j.contains("\"d50\"") && j.contains("\"cu\""));
    }
}
