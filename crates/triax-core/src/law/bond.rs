//! Linear contact bond (PFC "linear contact bond", as used for membranes).
//!
//! Normal: Fn = Kn·(g0 − g) with g the current surface gap and g0 the gap at
//! bonding, so a freshly bonded pair carries no force; Fn is positive in
//! compression and negative in tension. Shear: incremental spring Ks without
//! slip. The bond breaks when the tension exceeds `tensile_strength` or the
//! shear force exceeds `shear_strength` (N); a broken bond becomes an
//! ordinary linear contact (see [`super::linear`]). Units N, m, s.

use super::{ContactForce, ContactKinematics, ShearHistory};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Constants of a bond.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BondParams {
    /// Normal stiffness (N/m).
    pub kn: f64,
    /// Shear stiffness (N/m).
    pub ks: f64,
    /// Tensile strength (N); infinite for an unbreakable bond.
    pub tensile_strength: f64,
    /// Shear strength (N).
    pub shear_strength: f64,
}

/// Why a bond broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BondFailure {
    /// Tension above the tensile strength.
    Tension,
    /// Shear force above the shear strength.
    Shear,
}

/// The stored shear force `shear` of an intact bond carried into the
/// current contact plane of unit normal `n`: turned about `n` by `twist` =
/// ½(ω1 + ω2)·n dt (rad), the spin of the pair about its axis, then
/// projected onto the plane. The projection is the tilt of the plane to
/// first order in the angle θ it turns per step: for f ⊥ n_old and n =
/// n_old + δ, the rotation by n_old × n of [`super::ShearHistory::rotate_into`]
/// gives f − n_old (δ·f), and so does the projection. A bond therefore needs
/// no previous normal, and a pair turned rigidly keeps the magnitude of its
/// force to a factor cos θ per step (1 − 5·10⁻¹³ at the micro-radian per step
/// of a membrane's bonds).
#[inline(always)]
pub fn carry_shear(shear: DVec3, n: DVec3, twist: f64) -> DVec3 {
    let fs = shear - shear.cross(n * twist);
    fs - n * fs.dot(n)
}

/// Evaluates an intact bond. `kin.overlap` is the current overlap (−gap);
/// `ref_overlap` the overlap at bonding. Returns the force on body 1, or the
/// failure mode when a strength is exceeded (the history is then left as is
/// and the caller turns the pair into a linear contact).
#[inline(always)]
pub fn bond_force(
    p: &BondParams,
    kin: &ContactKinematics,
    ref_overlap: f64,
    dt: f64,
    hist: &mut ShearHistory,
) -> Result<ContactForce, BondFailure> {
    let n = kin.normal;
    let vn = kin.rel_vel.dot(n);
    let vt = kin.rel_vel - n * vn;
    let fnorm = p.kn * (kin.overlap - ref_overlap);
    let fs = hist.shear + vt * (p.ks * dt);
    if -fnorm > p.tensile_strength {
        return Err(BondFailure::Tension);
    }
    // Squared norms: no square root per bond and step, and none at all for
    // an unbreakable bond (a membrane's default).
    if p.shear_strength.is_finite() && fs.length_squared() > p.shear_strength * p.shear_strength {
        return Err(BondFailure::Shear);
    }
    hist.shear = fs;
    Ok(ContactForce {
        force: -n * fnorm + fs,
        normal: fnorm,
        sliding: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    #[test]
    fn a_tilting_pair_carries_its_shear_force_with_it() {
        // The pair turns rigidly by 45° about z in N steps: the force stays
        // in the contact plane, turns with the pair and keeps its magnitude
        // to cos(θ)^N, θ = (π/4)/N (the projection's exact factor per step).
        let steps = 1000;
        let theta = FRAC_PI_4 / steps as f64;
        let mut fs = DVec3::new(0.0, 3.0, 0.0);
        let mut n = DVec3::X;
        for k in 1..=steps {
            let a = theta * k as f64;
            n = DVec3::new(a.cos(), a.sin(), 0.0);
            fs = carry_shear(fs, n, 0.0);
        }
        let magnitude = 3.0 * theta.cos().powi(steps);
        assert!((fs.length() / magnitude - 1.0).abs() < 1e-12, "{fs}");
        let turned = DVec3::new(-FRAC_PI_4.sin(), FRAC_PI_4.cos(), 0.0);
        assert!((fs.normalize() - turned).length() < 1e-12, "{fs}");
        assert!(fs.dot(n).abs() < 1e-15);
    }

    #[test]
    fn a_twisting_pair_turns_its_shear_force_about_the_axis() {
        // Spin of the pair about its axis x: 0.3 rad in N steps turns y
        // towards z; first order per step, so the magnitude grows by (1 + τ²)^(N/2).
        let steps = 1000;
        let tau = 0.3 / steps as f64;
        let mut fs = DVec3::new(0.0, 3.0, 0.0);
        for _ in 0..steps {
            fs = carry_shear(fs, DVec3::X, tau);
        }
        let growth = (1.0 + tau * tau).powf(0.5 * steps as f64);
        assert!((fs.length() / (3.0 * growth) - 1.0).abs() < 1e-12);
        let turned = DVec3::new(0.0, 0.3f64.cos(), 0.3f64.sin());
        // Per step the first-order turn is atan τ: short of 0.3 rad by Nτ³/3.
        assert!((fs.normalize() - turned).length() < 1e-7, "{fs}");
        assert_eq!(fs.x, 0.0);
    }
}
