//! The quasi-static criterion of a shear stage (SPEC §5.3).
//!
//! A test is quasi-static when the stress the grains carry (the contact
//! stress tensor) is the stress the boundary applies: the tensor's radial
//! stress equals the applied cell pressure and the platens' load equals the
//! tensor's axial stress, record by record through shear. Inertia and a
//! damping that resists the grains' drift both show up as differences
//! between the two; so does a boundary that carries load of its own (the
//! clamped end rings). The unbalanced-force ratio is reported beside them.

use serde::Serialize;

/// Largest relative deviation, through shear, of each stress pair that a
/// quasi-static test keeps within it (SPEC §5.3: 2% for both).
pub const STRESS_TOLERANCE: f64 = 0.02;

/// The shear stage's records, as slices of equal length (the shortest
/// common prefix is used otherwise). Stresses in Pa, compression positive.
#[derive(Debug, Clone, Copy)]
pub struct ShearStresses<'a> {
    /// Axial strain ε1 of each record.
    pub axial_strain: &'a [f64],
    /// The contact tensor's σ_zz.
    pub sigma1: &'a [f64],
    /// The contact tensor's mean radial stress.
    pub sigma3: &'a [f64],
    /// The platens' stress (load over V/H).
    pub platen_stress: &'a [f64],
    /// The unbalanced-force ratio.
    pub unbalanced_ratio: &'a [f64],
}

/// The largest deviation of one quantity over the records: its signed
/// value (the record's value where |value| is largest) and that record's ε1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Extreme {
    /// The signed value at the record of largest magnitude.
    pub value: f64,
    /// Axial strain of that record.
    pub axial_strain: f64,
}

/// The quasi-static figures of one shear stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QuasiStatic {
    /// (σ3,tensor − σ3,applied)/σ3,applied at the record where it is
    /// largest in magnitude.
    pub radial_stress_deviation: Option<Extreme>,
    /// (σ_platen − σ1,tensor)/σ1,tensor at the record where it is largest in
    /// magnitude.
    pub platen_stress_deviation: Option<Extreme>,
    /// The largest unbalanced-force ratio.
    pub max_unbalanced_ratio: Option<Extreme>,
    /// The mean unbalanced-force ratio over the records.
    pub mean_unbalanced_ratio: Option<f64>,
    /// The tolerance both stress deviations are held to.
    pub tolerance: f64,
    /// Both stress deviations within `tolerance` (false when either is
    /// undefined: no record).
    pub met: bool,
}

impl QuasiStatic {
    /// What fails the criterion, in words (empty when it is met).
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let pct = |x: f64| format!("{:+.1}%", 100.0 * x);
        match self.radial_stress_deviation {
            Some(e) if e.value.abs() <= self.tolerance => {}
            Some(e) => out.push(format!(
                "the contact tensor's radial stress deviates {} from the applied σ3 (at ε1 = {:.2}%)",
                pct(e.value),
                100.0 * e.axial_strain
            )),
            None => out.push("no shear record".into()),
        }
        match self.platen_stress_deviation {
            Some(e) if e.value.abs() <= self.tolerance => {}
            Some(e) => out.push(format!(
                "the platen stress deviates {} from the tensor's σ1 (at ε1 = {:.2}%)",
                pct(e.value),
                100.0 * e.axial_strain
            )),
            None => {}
        }
        out
    }
}

/// The signed value of largest magnitude among finite `values` (the first
/// such record), with its strain.
fn extreme(eps: &[f64], values: impl Iterator<Item = f64>) -> Option<Extreme> {
    let mut best: Option<Extreme> = None;
    for (v, &e) in values.zip(eps) {
        if v.is_finite() && !matches!(best, Some(b) if b.value.abs() >= v.abs()) {
            best = Some(Extreme {
                value: v,
                axial_strain: e,
            });
        }
    }
    best
}

/// The quasi-static figures of a shear stage under the applied cell
/// pressure `applied_sigma3` (Pa).
pub fn quasi_static(s: &ShearStresses, applied_sigma3: f64) -> QuasiStatic {
    let n = s
        .axial_strain
        .len()
        .min(s.sigma1.len())
        .min(s.sigma3.len())
        .min(s.platen_stress.len())
        .min(s.unbalanced_ratio.len());
    let eps = &s.axial_strain[..n];
    let radial = extreme(
        eps,
        s.sigma3[..n]
            .iter()
            .map(|&s3| (s3 - applied_sigma3) / applied_sigma3),
    );
    let platen = extreme(
        eps,
        s.platen_stress[..n]
            .iter()
            .zip(&s.sigma1[..n])
            .map(|(&p, &s1)| (p - s1) / s1),
    );
    let ub = extreme(eps, s.unbalanced_ratio[..n].iter().copied());
    let finite_ub: Vec<f64> = s.unbalanced_ratio[..n]
        .iter()
        .copied()
        .filter(|u| u.is_finite())
        .collect();
    let mean_ub =
        (!finite_ub.is_empty()).then(|| finite_ub.iter().sum::<f64>() / finite_ub.len() as f64);
    let within = |e: Option<Extreme>| e.is_some_and(|e| e.value.abs() <= STRESS_TOLERANCE);
    QuasiStatic {
        radial_stress_deviation: radial,
        platen_stress_deviation: platen,
        max_unbalanced_ratio: ub,
        mean_unbalanced_ratio: mean_ub,
        tolerance: STRESS_TOLERANCE,
        met: within(radial) && within(platen),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic shear stage with known deviations: σ3 drifts up to +3%
    /// at ε1 = 2% and back; the platens run 1.5% below σ1 throughout, 2.5%
    /// above it at ε1 = 4%; the unbalanced ratio peaks at 0.05 at 3%.
    #[test]
    fn deviations_are_the_signed_extremes_of_the_records() {
        let applied = 150e3;
        let eps: Vec<f64> = (0..=60).map(|k| 1e-3 * k as f64).collect();
        let s3: Vec<f64> = eps
            .iter()
            .map(|&e| applied * (1.0 + 0.03 * (-((e - 0.02) / 0.005).powi(2)).exp()))
            .collect();
        let s1: Vec<f64> = eps.iter().map(|&e| 150e3 + 1e7 * e).collect();
        let platen: Vec<f64> = eps
            .iter()
            .zip(&s1)
            .map(|(&e, &x)| {
                if (e - 0.04).abs() < 1e-9 {
                    1.025 * x
                } else {
                    0.985 * x
                }
            })
            .collect();
        let ub: Vec<f64> = eps
            .iter()
            .map(|&e| 0.01 + 0.04 * (-((e - 0.03) / 0.002).powi(2)).exp())
            .collect();
        let q = quasi_static(
            &ShearStresses {
                axial_strain: &eps,
                sigma1: &s1,
                sigma3: &s3,
                platen_stress: &platen,
                unbalanced_ratio: &ub,
            },
            applied,
        );
        let r = q.radial_stress_deviation.unwrap();
        assert!((r.value - 0.03).abs() < 1e-12, "{r:?}");
        assert!((r.axial_strain - 0.02).abs() < 1e-12);
        let p = q.platen_stress_deviation.unwrap();
        assert!((p.value - 0.025).abs() < 1e-12, "{p:?}");
        assert!((p.axial_strain - 0.04).abs() < 1e-12);
        let u = q.max_unbalanced_ratio.unwrap();
        assert!((u.value - 0.05).abs() < 1e-12 && (u.axial_strain - 0.03).abs() < 1e-12);
        let mean = ub.iter().sum::<f64>() / ub.len() as f64;
        assert!((q.mean_unbalanced_ratio.unwrap() - mean).abs() < 1e-15);
        assert!(!q.met);
        assert_eq!(q.failures().len(), 2, "{:?}", q.failures());
        assert!(q.failures()[0].contains("+3.0%"), "{:?}", q.failures());
    }

    #[test]
    fn a_negative_deviation_counts_by_its_magnitude_and_within_tolerance_is_met() {
        let eps = [0.0, 0.01, 0.02];
        let s1 = [150e3, 300e3, 400e3];
        // σ3 at −1.9% at 1%, +1.0% at 2%: the extreme is −1.9%, within 2%.
        let s3 = [150e3, 150e3 * 0.981, 150e3 * 1.01];
        let platen = [150e3, 300e3 * 1.019, 400e3 * 0.99];
        let ub = [1e-3, 2e-3, 3e-3];
        let q = quasi_static(
            &ShearStresses {
                axial_strain: &eps,
                sigma1: &s1,
                sigma3: &s3,
                platen_stress: &platen,
                unbalanced_ratio: &ub,
            },
            150e3,
        );
        let r = q.radial_stress_deviation.unwrap();
        assert!(
            (r.value + 0.019).abs() < 1e-12 && r.axial_strain == 0.01,
            "{r:?}"
        );
        assert!(q.met, "{:?}", q.failures());
        assert!(q.failures().is_empty());
        // Past the tolerance on one side only: not met.
        let s3 = [150e3, 150e3 * 0.979, 150e3];
        let q = quasi_static(
            &ShearStresses {
                axial_strain: &eps,
                sigma1: &s1,
                sigma3: &s3,
                platen_stress: &platen,
                unbalanced_ratio: &ub,
            },
            150e3,
        );
        assert!(!q.met);
        // No record: undefined, not met.
        let q = quasi_static(
            &ShearStresses {
                axial_strain: &[],
                sigma1: &[],
                sigma3: &[],
                platen_stress: &[],
                unbalanced_ratio: &[],
            },
            150e3,
        );
        assert!(q.radial_stress_deviation.is_none() && !q.met);
    }
}
