//! Contact laws: small pure kernels that turn geometry, kinematics and
//! history into a force. Sign convention: the returned force acts on body 1;
//! body 2 receives its opposite.
//!
//! A contact law is a pipeline of sub-models, each with its coefficients
//! (in [`PairConstants`] or [`RollingConstants`]) and its history:
//!
//! | sub-model | linear | Hertz–Mindlin | coefficients | history |
//! |---|---|---|---|---|
//! | normal | kn·δ | (2/3)·kn·sqrt(δ)·δ | kn | none |
//! | damping | cn·δ̇, cs·vt | cn·δ^(1/4)·δ̇, cs·δ^(1/4)·vt | cn, cs | none |
//! | tangential | ks·vt·dt, Coulomb μ | ks·sqrt(δ)·vt·dt, Coulomb μ | ks, μ | [`ShearHistory`] (shear force, normal) |
//! | rolling (`rrlinear`) | kr·ωb·dt, limit μ_r·R̄·Fn | kr·sqrt(δ)·ωb·dt, same limit | kr, μ_r·R̄ | [`ShearHistory`] (moment, normal) |
//!
//! [`Law`] names the law of a contact and evaluates it in one place
//! ([`Law::force`]) for grain pairs, walls and membrane contacts; the rolling
//! sub-model is the world's `stage_rolling`, which asks the law for its
//! stiffness scale and elastic normal force. The time step and the servo
//! read the law's current tangent stiffness ([`Law::tangent_kn`]).

pub mod bond;
pub mod hertz;
pub mod linear;

use crate::material::PairConstants;
#[cfg(doc)]
use crate::material::RollingConstants;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The tangential sub-model's last part, shared by the laws: the trial
/// shear force `fs` (the stored one plus this step's elastic increment)
/// limited to `limit` (Coulomb slip: scaled back onto the limit), and the
/// shear dashpot `dashpot`·v_t added only while not sliding. Returns (the
/// elastic shear force to store, the total shear force, sliding).
#[inline(always)]
pub(crate) fn coulomb(fs: DVec3, limit: f64, vt: DVec3, dashpot: f64) -> (DVec3, DVec3, bool) {
    let mut fs = fs;
    let fs2 = fs.length_squared();
    let sliding = fs2 > limit * limit;
    let fs_total = if sliding {
        fs *= if fs2 > 0.0 { limit / fs2.sqrt() } else { 0.0 };
        fs
    } else {
        fs + vt * dashpot
    };
    (fs, fs_total, sliding)
}

/// The law of a contact.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Law {
    /// The linear model (PFC `linear`): constant stiffnesses.
    #[default]
    Linear,
    /// Hertz–Mindlin (PFC `hertz`, YADE `HertzMindlin`): Hertz's normal
    /// force and Mindlin's no-slip tangential stiffness.
    HertzMindlin,
}

impl Law {
    /// Evaluates the law for one contact in touch (`kin.overlap > 0`);
    /// `hist` must already hold the shear force rotated into the current
    /// plane ([`ShearHistory::rotate_into`]).
    #[inline(always)]
    pub fn force(
        self,
        c: &PairConstants,
        kin: &ContactKinematics,
        dt: f64,
        hist: &mut ShearHistory,
    ) -> ContactForce {
        match self {
            Law::Linear => linear::linear_force(c, kin, dt, hist),
            Law::HertzMindlin => hertz::hertz_mindlin_force(c, kin, dt, hist),
        }
    }

    /// The factor by which the constants' stiffnesses (kn, ks, kr) are
    /// multiplied at overlap δ: 1 (linear), sqrt(δ) (Hertz–Mindlin).
    #[inline(always)]
    pub fn stiffness_scale(self, overlap: f64) -> f64 {
        match self {
            Law::Linear => 1.0,
            Law::HertzMindlin => overlap.max(0.0).sqrt(),
        }
    }

    /// The normal tangent stiffness dFn/dδ at overlap δ (N/m).
    #[inline(always)]
    pub fn tangent_kn(self, c: &PairConstants, overlap: f64) -> f64 {
        match self {
            Law::Linear => c.kn,
            Law::HertzMindlin => c.kn * self.stiffness_scale(overlap),
        }
    }

    /// The shear tangent stiffness at overlap δ (N/m).
    #[inline(always)]
    pub fn tangent_ks(self, c: &PairConstants, overlap: f64) -> f64 {
        match self {
            Law::Linear => c.ks,
            Law::HertzMindlin => c.ks * self.stiffness_scale(overlap),
        }
    }

    /// The elastic normal force at overlap δ (N), on which friction and
    /// rolling resistance are limited.
    #[inline(always)]
    pub fn elastic_normal(self, c: &PairConstants, overlap: f64) -> f64 {
        match self {
            Law::Linear => c.kn * overlap,
            Law::HertzMindlin => {
                let d = overlap.max(0.0);
                (2.0 / 3.0) * c.kn * d.sqrt() * d
            }
        }
    }
}

/// Shear history of a contact, updated only through `&mut` by a kernel.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShearHistory {
    /// Stored elastic shear force on body 1 (N), in the contact plane.
    pub shear: DVec3,
    /// Contact normal at the previous step (zero before the first step).
    pub normal: DVec3,
}

impl ShearHistory {
    /// Rotates the stored shear force from the previous contact plane into the
    /// current one, to first order per step as YADE's `ScGeom::rotate`: by the
    /// rotation n_old × n_new that takes the old normal onto the new one, then
    /// about the new normal by the mean spin of the two bodies (`twist` =
    /// ½(ω1 + ω2)·n dt, rad), and finally projected onto the new plane. For a
    /// pair rotated rigidly the force turns with the pair and keeps its
    /// magnitude to O(θ²) per step (θ the angle turned in one step).
    #[inline(always)]
    pub fn rotate_into(&mut self, n: DVec3, twist: f64) {
        let mut fs = self.shear;
        if fs != DVec3::ZERO {
            let tilt = self.normal.cross(n);
            fs -= fs.cross(tilt);
            fs -= fs.cross(n * twist);
            fs -= n * fs.dot(n);
        }
        self.shear = fs;
        self.normal = n;
    }
}

/// Relative kinematics at a contact point, as the kernels consume them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// Unit normal from body 1 to body 2.
    pub normal: DVec3,
    /// Overlap (m), positive in contact.
    pub overlap: f64,
    /// Velocity of body 2 relative to body 1 at the contact point (m/s).
    pub rel_vel: DVec3,
}

/// Force on body 1 from a kernel, and whether the contact slid.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// Total force on body 1 (N).
    pub force: DVec3,
    /// Normal force magnitude, positive in compression (N).
    pub normal: f64,
    /// True when the Coulomb limit was reached this step.
    pub sliding: bool,
}
