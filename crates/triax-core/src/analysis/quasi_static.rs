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
    /// The split of the tensor (`triaxial::StressSplit`), `[radial, axial]`
    /// per record: the grains' net contact forces (inertia and damping).
    pub drift: &'a [[f64; 2]],
    /// The clamped end rings' term.
    pub rings: &'a [[f64; 2]],
    /// The lateral boundary's term (membrane between the rings, or walls).
    pub lateral: &'a [[f64; 2]],
}

/// The largest deviation of one quantity over the records: its signed
/// value (the record's value where |value| is largest) and that record's ε1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Extreme {
    /// The signed value at the record of largest magnitude.
    pub value: f64,
    /// Axial strain of that record.
    pub axial_strain: f64,
    /// That record's index among the shear records.
    pub index: usize,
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
    /// The dynamic part of the tensor's σ3: its drift term (inertia and
    /// damping) / σ3,applied, at its largest.
    pub radial_drift: Option<Extreme>,
    /// The dynamic part of σ1: its drift term / σ1, at its largest.
    pub axial_drift: Option<Extreme>,
    /// The end restraint in σ3: the clamped rings' radial term /
    /// σ3,applied, at its largest.
    pub radial_rings: Option<Extreme>,
    /// The lateral boundary's axial term / σ1 at its largest: the load the
    /// membrane's inclined contacts put on the grains along the axis, which
    /// the platens do not carry.
    pub axial_lateral: Option<Extreme>,
    /// The tolerance both stress deviations are held to.
    pub tolerance: f64,
    /// Both stress deviations within `tolerance` (false when either is
    /// undefined: no record).
    pub met: bool,
    /// Both drift terms within `tolerance`: the stress the grains carry is
    /// static, whatever the boundary adds (false when undefined).
    pub dynamic_met: bool,
    /// When the drift terms exceed `tolerance` only in a first stretch of
    /// shear (the platens start at full speed from rest): the axial strain
    /// of the record from which both stay within it to the end. `None` when
    /// they are within it throughout, or still outside it at the last
    /// record.
    pub drift_settled_at: Option<f64>,
}

impl QuasiStatic {
    /// What fails the criterion, in words (empty when it is met), each
    /// deviation with its parts: the dynamic (drift) term and the
    /// boundary's.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let pct = |x: f64| format!("{:+.1}%", 100.0 * x);
        let part = |e: Option<Extreme>| e.map_or("n/a".to_string(), |e| pct(e.value));
        match self.radial_stress_deviation {
            Some(e) if e.value.abs() <= self.tolerance => {}
            Some(e) => out.push(format!(
                "the contact tensor's radial stress deviates {} from the applied σ3 (at ε1 = {:.2}%; \
                 through shear the clamped end rings add up to {} of σ3, the grains' inertia and \
                 damping up to {})",
                pct(e.value),
                100.0 * e.axial_strain,
                part(self.radial_rings),
                part(self.radial_drift)
            )),
            None => out.push("no shear record".into()),
        }
        match self.platen_stress_deviation {
            Some(e) if e.value.abs() <= self.tolerance => {}
            Some(e) => out.push(format!(
                "the platen stress deviates {} from the tensor's σ1 (at ε1 = {:.2}%; through shear \
                 the membrane's axial load on the grains is up to {} of σ1, the grains' inertia \
                 and damping up to {})",
                pct(e.value),
                100.0 * e.axial_strain,
                part(self.axial_lateral),
                part(self.axial_drift)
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
    for (index, (v, &e)) in values.zip(eps).enumerate() {
        if v.is_finite() && !matches!(best, Some(b) if b.value.abs() >= v.abs()) {
            best = Some(Extreme {
                value: v,
                axial_strain: e,
                index,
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
    let m = n.min(s.drift.len()).min(s.rings.len()).min(s.lateral.len());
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
    let radial_part =
        |terms: &[[f64; 2]]| extreme(&eps[..m], terms[..m].iter().map(|t| t[0] / applied_sigma3));
    let axial_part = |terms: &[[f64; 2]]| {
        extreme(
            &eps[..m],
            terms[..m]
                .iter()
                .zip(&s.sigma1[..m])
                .map(|(t, &s1)| t[1] / s1),
        )
    };
    let (radial_drift, axial_drift) = (radial_part(s.drift), axial_part(s.drift));
    // The last record whose drift exceeds the tolerance; the next one is
    // where the start-up transient has settled.
    let outside = |k: usize| {
        let [radial, axial] = [s.drift[k][0] / applied_sigma3, s.drift[k][1] / s.sigma1[k]];
        radial.abs() > STRESS_TOLERANCE || axial.abs() > STRESS_TOLERANCE
    };
    let drift_settled_at = (0..m)
        .rev()
        .find(|&k| outside(k))
        .and_then(|last| (last + 1 < m).then(|| eps[last + 1]));
    QuasiStatic {
        drift_settled_at,
        radial_drift,
        axial_drift,
        radial_rings: radial_part(s.rings),
        axial_lateral: axial_part(s.lateral),
        dynamic_met: within(radial_drift) && within(axial_drift),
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
        // The split: drift 0.5% of σ3 and −1% of σ1 (−1.5% at 5%); rings
        // rising linearly to 2.4% of σ3 at 6%; the membrane's axial term 1.2%
        // of σ1.
        let drift: Vec<[f64; 2]> = eps
            .iter()
            .zip(&s1)
            .map(|(&e, &x)| {
                let a = if (e - 0.05).abs() < 1e-9 {
                    -0.015
                } else {
                    -0.01
                };
                [0.005 * applied, a * x]
            })
            .collect();
        let rings: Vec<[f64; 2]> = eps.iter().map(|&e| [0.4 * e * applied, 0.0]).collect();
        let lateral: Vec<[f64; 2]> = s1.iter().map(|&x| [applied, 0.012 * x]).collect();
        let q = quasi_static(
            &ShearStresses {
                axial_strain: &eps,
                sigma1: &s1,
                sigma3: &s3,
                platen_stress: &platen,
                unbalanced_ratio: &ub,
                drift: &drift,
                rings: &rings,
                lateral: &lateral,
            },
            applied,
        );
        let d = q.radial_drift.unwrap();
        assert!(
            (d.value - 0.005).abs() < 1e-12 && d.axial_strain == 0.0,
            "{d:?}"
        );
        let d = q.axial_drift.unwrap();
        assert!((d.value + 0.015).abs() < 1e-12 && (d.axial_strain - 0.05).abs() < 1e-12);
        let g = q.radial_rings.unwrap();
        assert!((g.value - 0.024).abs() < 1e-12 && (g.axial_strain - 0.06).abs() < 1e-12);
        assert!((q.axial_lateral.unwrap().value - 0.012).abs() < 1e-12);
        assert!(q.dynamic_met, "drift within 2%");
        let r = q.radial_stress_deviation.unwrap();
        assert!((r.value - 0.03).abs() < 1e-12, "{r:?}");
        assert!((r.axial_strain - 0.02).abs() < 1e-12 && r.index == 20);
        let p = q.platen_stress_deviation.unwrap();
        assert!((p.value - 0.025).abs() < 1e-12, "{p:?}");
        assert!((p.axial_strain - 0.04).abs() < 1e-12);
        let u = q.max_unbalanced_ratio.unwrap();
        assert!((u.value - 0.05).abs() < 1e-12 && (u.axial_strain - 0.03).abs() < 1e-12);
        let mean = ub.iter().sum::<f64>() / ub.len() as f64;
        assert!((q.mean_unbalanced_ratio.unwrap() - mean).abs() < 1e-15);
        assert!(!q.met);
        assert_eq!(q.failures().len(), 2, "{:?}", q.failures());
        let f = q.failures();
        assert!(f[0].contains("+3.0%") && f[0].contains("+2.4%"), "{f:?}");
        assert!(f[1].contains("+2.5%") && f[1].contains("-1.5%"), "{f:?}");
    }

    /// The criterion of records without a stress split.
    fn unsplit(eps: &[f64], s1: &[f64], s3: &[f64], platen: &[f64], ub: &[f64]) -> QuasiStatic {
        quasi_static(
            &ShearStresses {
                axial_strain: eps,
                sigma1: s1,
                sigma3: s3,
                platen_stress: platen,
                unbalanced_ratio: ub,
                drift: &[],
                rings: &[],
                lateral: &[],
            },
            150e3,
        )
    }

    #[test]
    fn a_negative_deviation_counts_by_its_magnitude_and_within_tolerance_is_met() {
        let eps = [0.0, 0.01, 0.02];
        let s1 = [150e3, 300e3, 400e3];
        // σ3 at −1.9% at 1%, +1.0% at 2%: the extreme is −1.9%, within 2%.
        let s3 = [150e3, 150e3 * 0.981, 150e3 * 1.01];
        let platen = [150e3, 300e3 * 1.019, 400e3 * 0.99];
        let ub = [1e-3, 2e-3, 3e-3];
        let q = unsplit(&eps, &s1, &s3, &platen, &ub);
        let r = q.radial_stress_deviation.unwrap();
        assert!(
            (r.value + 0.019).abs() < 1e-12 && r.axial_strain == 0.01,
            "{r:?}"
        );
        assert!(q.met, "{:?}", q.failures());
        assert!(q.failures().is_empty());
        // Past the tolerance on one side only: not met.
        let s3 = [150e3, 150e3 * 0.979, 150e3];
        assert!(!unsplit(&eps, &s1, &s3, &platen, &ub).met);
        // No record: undefined, not met.
        let q = unsplit(&[], &[], &[], &[], &[]);
        assert!(q.radial_stress_deviation.is_none() && !q.met && !q.dynamic_met);
        assert_eq!(q.drift_settled_at, None);
    }

    /// A start-up transient: the drift exceeds 2% at the first two records
    /// and stays within it after, so it has settled at the third record's
    /// strain; a drift outside at the end has not settled; one within
    /// throughout has nothing to settle.
    #[test]
    fn the_drift_settles_where_it_stays_within_the_tolerance_to_the_end() {
        let eps = [0.001, 0.002, 0.003, 0.004, 0.005];
        let s1 = [200e3, 250e3, 300e3, 320e3, 330e3];
        let s3 = [150e3; 5];
        let ub = [1e-3; 5];
        let with_drift = |drift: &[[f64; 2]]| {
            quasi_static(
                &ShearStresses {
                    axial_strain: &eps,
                    sigma1: &s1,
                    sigma3: &s3,
                    platen_stress: &s1,
                    unbalanced_ratio: &ub,
                    drift,
                    rings: &[[0.0; 2]; 5],
                    lateral: &[[0.0; 2]; 5],
                },
                150e3,
            )
        };
        // Radially −5% then −2.5% of σ3, axially within; then within both.
        let startup = [
            [-7.5e3, 1e3],
            [-3.75e3, 1e3],
            [-2.9e3, 1e3],
            [1e3, -6.0e3],
            [0.0, 0.0],
        ];
        let q = with_drift(&startup);
        assert!(!q.dynamic_met);
        assert_eq!(q.drift_settled_at, Some(0.003));
        // The axial term past 2% of σ1 (330 kPa) at the last record.
        let mut late = startup;
        late[4] = [0.0, -6.7e3];
        assert_eq!(with_drift(&late).drift_settled_at, None);
        let within = [[1e3, -1e3]; 5];
        let q = with_drift(&within);
        assert!(q.dynamic_met);
        assert_eq!(q.drift_settled_at, None);
    }
}
