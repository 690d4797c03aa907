//! The Hertz–Mindlin contact model (PFC `hertz`, YADE `HertzMindlin`,
//! LIGGGHTS/LAMMPS `hertz` with `mindlin` tangential), no-slip Mindlin.
//!
//! With the pair's constants kn = 2E*·sqrt(R*) and ks = 8G*·sqrt(R*)
//! ([`crate::material::ContactProps::constants`]) and a = sqrt(R*δ) the
//! contact radius:
//! Normal: Fn = (4/3)·E*·sqrt(R*)·δ^(3/2) = (2/3)·kn·sqrt(δ)·δ, whose
//! tangent stiffness is kn·sqrt(δ) = 2E*·a; the dashpot cn·δ^(1/4)·δ̇
//! (= 2·sqrt(5/6)·β·sqrt(m_c·kn_t)) acts through the whole contact, as the
//! linear model's.
//! Shear: incremental with the current Mindlin stiffness ks·sqrt(δ) = 8G*·a,
//! Fs ← rot(Fs) + ks·sqrt(δ)·vt·dt, limited to μ·Fn (Coulomb slip on the
//! elastic normal force); the shear dashpot cs·δ^(1/4)·vt only while not
//! sliding. Units N, m, s.

use super::{coulomb, ContactForce, ContactKinematics, ShearHistory};
use crate::material::PairConstants;

/// Evaluates Hertz–Mindlin for one contact in touch (`kin.overlap > 0`).
/// `hist` must already hold the shear force rotated into the current plane
/// ([`ShearHistory::rotate_into`]). Returns the force on body 1.
#[inline(always)]
pub fn hertz_mindlin_force(
    p: &PairConstants,
    kin: &ContactKinematics,
    dt: f64,
    hist: &mut ShearHistory,
) -> ContactForce {
    let n = kin.normal;
    let vn = kin.rel_vel.dot(n);
    let vt = kin.rel_vel - n * vn;
    let root = kin.overlap.sqrt();
    let quarter = root.sqrt();
    let fn_spring = (2.0 / 3.0) * p.kn * root * kin.overlap;
    let fn_total = fn_spring - p.cn * quarter * vn;
    let trial = hist.shear + vt * (p.ks * root * dt);
    let (fs, fs_total, sliding) = coulomb(trial, p.friction * fn_spring, vt, p.cs * quarter);
    hist.shear = fs;
    ContactForce {
        force: -n * fn_total + fs_total,
        normal: fn_total,
        sliding,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{ContactProps, Stiffness};
    use glam::DVec3;

    fn props() -> ContactProps {
        ContactProps {
            stiffness: Stiffness::HertzMindlin {
                shear_modulus: 1e8,
                poisson_ratio: 0.25,
            },
            friction: 0.5,
            damping_normal: 0.0,
            damping_shear: 0.0,
            rolling_friction: 0.0,
        }
    }

    #[test]
    fn the_normal_force_is_hertz_and_the_tangent_stiffnesses_match_kn_ks() {
        let (r1, r2) = (1e-3, 2e-3);
        let c = props().constants(r1, r2, 1.0, 1.0);
        let (g, nu) = (1e8, 0.25);
        let e_star = g / (1.0 - nu);
        let r_star = r1 * r2 / (r1 + r2);
        let delta = 2e-6;
        let kin = ContactKinematics {
            normal: DVec3::X,
            overlap: delta,
            rel_vel: DVec3::ZERO,
        };
        let mut h = ShearHistory {
            normal: DVec3::X,
            ..Default::default()
        };
        let f = hertz_mindlin_force(&c, &kin, 1e-7, &mut h);
        let hertz = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
        assert!(
            (f.normal / hertz - 1.0).abs() < 1e-12,
            "{} {hertz}",
            f.normal
        );
        // kn_ks at the force the contact carries: 2E*a and 8G*a.
        let (kn, ks) = props().stiffness.kn_ks(r1, r2, hertz);
        let a = (r_star * delta).sqrt();
        assert!((kn / (2.0 * e_star * a) - 1.0).abs() < 1e-9);
        assert!((ks / (8.0 * g / (2.0 * (2.0 - nu)) * a) - 1.0).abs() < 1e-9);
    }
}
