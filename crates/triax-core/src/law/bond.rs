//! Linear contact bond (PFC "linear contact bond", as used for membranes).
//!
//! Normal: Fn = Kn·(g0 − g) with g the current surface gap and g0 the gap at
//! bonding, so a freshly bonded pair carries no force; Fn is positive in
//! compression and negative in tension. Shear: incremental spring Ks without
//! slip. The bond breaks when the tension exceeds `tensile_strength` or the
//! shear force exceeds `shear_strength` (N); a broken bond becomes an
//! ordinary linear contact (see [`super::linear`]). Units N, m, s.

use super::{ContactForce, ContactKinematics, ShearHistory};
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
    // Squared norms: no square root per bond and step.
    if fs.length_squared() > p.shear_strength * p.shear_strength {
        return Err(BondFailure::Shear);
    }
    hist.shear = fs;
    Ok(ContactForce {
        force: -n * fnorm + fs,
        normal: fnorm,
        sliding: false,
    })
}
