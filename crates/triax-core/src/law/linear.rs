//! The linear contact model (PFC "linear", Cundall–Strack with dashpots).
//!
//! Normal: Fn = kn·δ + cn·δ̇, applied only while δ > 0 (the spring carries no
//! tension; the dashpot acts through the whole contact, as PFC's default
//! "full" dashpot mode, so a binary collision has the restitution
//! e = exp(−πβ/√(1−β²))).
//! Shear: incremental, Fs ← rot(Fs) − ks·vt·dt, limited to μ·kn·δ (Coulomb
//! slip on the elastic normal force); the shear dashpot cs·vt is added only
//! while not sliding (as PFC). Units N, m, s.

use super::{coulomb, ContactForce, ContactKinematics, ShearHistory};
use crate::material::PairConstants;

/// Evaluates the linear model for one contact in touch (`kin.overlap > 0`).
/// `hist` must already hold the shear force rotated into the current plane
/// ([`ShearHistory::rotate_into`]). Returns the force on body 1.
#[inline(always)]
pub fn linear_force(
    p: &PairConstants,
    kin: &ContactKinematics,
    dt: f64,
    hist: &mut ShearHistory,
) -> ContactForce {
    let n = kin.normal;
    let vn = kin.rel_vel.dot(n);
    let vt = kin.rel_vel - n * vn;
    // Approach rate δ̇ = −vn (body 2 moving towards body 1 along +n shortens the gap).
    let fn_spring = p.kn * kin.overlap;
    let fn_total = fn_spring - p.cn * vn;
    // Elastic shear increment: body 2 sliding along +t drags body 1 along +t.
    let trial = hist.shear + vt * (p.ks * dt);
    let (fs, fs_total, sliding) = coulomb(trial, p.friction * fn_spring, vt, p.cs);
    hist.shear = fs;
    // Normal force on body 1 points away from body 2: −n.
    ContactForce {
        force: -n * fn_total + fs_total,
        normal: fn_total,
        sliding,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn consts() -> PairConstants {
        PairConstants {
            kn: 1e6,
            ks: 5e5,
            friction: 0.5,
            cn: 0.0,
            cs: 0.0,
        }
    }

    #[test]
    fn normal_spring_repels() {
        let kin = ContactKinematics {
            normal: DVec3::X,
            overlap: 1e-4,
            rel_vel: DVec3::ZERO,
        };
        let mut h = ShearHistory {
            normal: DVec3::X,
            ..Default::default()
        };
        let f = linear_force(&consts(), &kin, 1e-6, &mut h);
        assert!((f.force.x + 100.0).abs() < 1e-9);
        assert!((f.normal - 100.0).abs() < 1e-9);
    }

    #[test]
    fn shear_spring_then_slip_at_mu_fn() {
        let p = consts();
        let mut h = ShearHistory {
            normal: DVec3::X,
            ..Default::default()
        };
        let kin = ContactKinematics {
            normal: DVec3::X,
            overlap: 1e-4,
            rel_vel: DVec3::new(0.0, 1.0, 0.0),
        };
        // One step of 1e-5 s at 1 m/s: 1e-5 m of shear, 5 N < μFn = 50 N.
        let f = linear_force(&p, &kin, 1e-5, &mut h);
        assert!((f.force.y - 5.0).abs() < 1e-9 && !f.sliding);
        for _ in 0..20 {
            linear_force(&p, &kin, 1e-5, &mut h);
        }
        let f = linear_force(&p, &kin, 1e-5, &mut h);
        assert!(f.sliding);
        assert!((h.shear.length() - 50.0).abs() < 1e-9);
    }

    #[test]
    fn rotation_of_history_keeps_magnitude() {
        // A 45° tilt of the normal and a 0.3 rad twist, in 1000 steps.
        let mut h = ShearHistory {
            shear: DVec3::new(0.0, 3.0, 0.0),
            normal: DVec3::X,
        };
        let steps = 1000;
        let mut n = DVec3::X;
        for k in 1..=steps {
            let a = std::f64::consts::FRAC_PI_4 * k as f64 / steps as f64;
            n = DVec3::new(a.cos(), a.sin(), 0.0);
            h.rotate_into(n, 0.3 / steps as f64);
        }
        // First order per step: the magnitude drifts by O(Σθ²) ≈ 1e-3 relative here.
        assert!(
            (h.shear.length() - 3.0).abs() / 3.0 < 2e-3,
            "{}",
            h.shear.length()
        );
        assert!(h.shear.dot(n).abs() < 1e-12);
    }
}
