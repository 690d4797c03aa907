//! Measurements on a system: the average stress tensor (Love–Weber),
//! coordination, overlaps and solid volume. Compression positive.

use crate::particles::{Family, Particles};
use crate::world::{Other, World};
use glam::{DMat3, DVec3};

/// Love–Weber average stress of the grains over a volume `volume` (m³):
/// σ = −(1/V) Σ_p Σ_c (x_c − x_p) ⊗ f_c over every grain p and each of its
/// touching contacts c (grains, membrane balls, walls), f_c the force on p.
/// The minus sign makes compression positive. Pa.
pub fn stress_tensor(w: &World, volume: f64) -> DMat3 {
    stress_tensor_of(w, volume, |_| true)
}

/// The same over the grains for which `include(storage index)` is true, in
/// a volume `volume` that they fill (m³): the stress of a sub-region.
pub fn stress_tensor_of(w: &World, volume: f64, include: impl Fn(usize) -> bool) -> DMat3 {
    let p = &w.particles;
    let mut s = [[0.0f64; 3]; 3];
    let mut add = |arm: DVec3, f: DVec3| {
        let a = arm.to_array();
        let f = f.to_array();
        for r in 0..3 {
            for c in 0..3 {
                s[r][c] += a[r] * f[c];
            }
        }
    };
    for c in w.touching() {
        let i = c.body as usize;
        if p.family[i] == Family::Grain && include(i) {
            add(c.slot.arm1(), c.slot.force);
        }
        if let Other::Particle(j) = c.other {
            if p.family[j as usize] == Family::Grain && include(j as usize) {
                add(c.slot.arm2(), -c.slot.force);
            }
        }
    }
    let k = -1.0 / volume;
    // Symmetrise: the antisymmetric part is the net torque, zero at equilibrium.
    let m = DMat3::from_cols_array_2d(&s).transpose() * k;
    (m + m.transpose()) * 0.5
}

/// Radial (σ_rr averaged over the azimuth) and axial stress from a stress
/// tensor, for a specimen whose axis is z: σ_rr = (σ_xx + σ_yy)/2.
pub fn radial_and_axial(s: &DMat3) -> (f64, f64) {
    (0.5 * (s.x_axis.x + s.y_axis.y), s.z_axis.z)
}

/// Statistics of the grain contacts.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactStats {
    /// Mechanical coordination: 2·(grain–grain contacts) / grains.
    pub coordination: f64,
    /// Grain–grain contacts in touch.
    pub grain_contacts: usize,
    /// Mean overlap of grain–grain and grain–wall contacts / mean grain radius.
    pub mean_overlap_ratio: f64,
    /// Largest overlap / mean grain radius.
    pub max_overlap_ratio: f64,
    /// Volume of the lenses where grains overlap each other and the walls (m³).
    pub overlap_volume: f64,
}

/// Contact statistics of the grains of `w`.
pub fn contact_stats(w: &World) -> ContactStats {
    let p = &w.particles;
    let grains = (0..p.len())
        .filter(|&i| p.family[i] == Family::Grain)
        .count();
    let r_mean = mean_grain_radius(p);
    let mut n = 0usize;
    let mut gg = 0usize;
    let (mut sum, mut max, mut vol) = (0.0f64, 0.0f64, 0.0f64);
    for c in w.touching() {
        let i = c.body as usize;
        if p.family[i] != Family::Grain {
            continue;
        }
        let (overlap, lens) = match c.other {
            Other::Particle(j) => {
                let j = j as usize;
                if p.family[j] != Family::Grain {
                    continue;
                }
                gg += 1;
                let d = (p.pos[j] - p.pos[i]).length();
                let (r1, r2) = (p.radius[i], p.radius[j]);
                (r1 + r2 - d, lens_volume(r1, r2, d))
            }
            Other::Wall(_) => {
                let h = c.slot.l1;
                let delta = p.radius[i] - h;
                (delta, cap_volume(p.radius[i], delta))
            }
        };
        n += 1;
        sum += overlap;
        max = max.max(overlap);
        vol += lens;
    }
    ContactStats {
        coordination: if grains > 0 {
            2.0 * gg as f64 / grains as f64
        } else {
            0.0
        },
        grain_contacts: gg,
        mean_overlap_ratio: if n > 0 { sum / n as f64 / r_mean } else { 0.0 },
        max_overlap_ratio: max / r_mean,
        overlap_volume: vol,
    }
}

/// Mean radius of the grains (m).
pub fn mean_grain_radius(p: &Particles) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for i in 0..p.len() {
        if p.family[i] == Family::Grain {
            s += p.radius[i];
            n += 1;
        }
    }
    if n > 0 {
        s / n as f64
    } else {
        0.0
    }
}

/// Total volume of the grains (m³), spheres counted whole.
pub fn grain_volume(p: &Particles) -> f64 {
    (0..p.len())
        .filter(|&i| p.family[i] == Family::Grain)
        .map(|i| 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3))
        .sum()
}

/// Volume of the lens shared by two spheres of radii r1, r2 at distance d (m³).
pub fn lens_volume(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 || d <= 0.0 {
        return 0.0;
    }
    let h = r1 + r2 - d;
    std::f64::consts::PI * h * h * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2).powi(2))
        / (12.0 * d)
}

/// Volume of the cap of a sphere of radius r cut at depth δ (m³).
pub fn cap_volume(r: f64, delta: f64) -> f64 {
    if delta <= 0.0 {
        return 0.0;
    }
    std::f64::consts::PI * delta * delta * (3.0 * r - delta) / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lens_volume_limits() {
        // Touching: zero; coincident equal spheres at d → 0⁺: the whole sphere.
        assert_eq!(lens_volume(1.0, 1.0, 2.0), 0.0);
        let v = lens_volume(1.0, 1.0, 1e-9);
        assert!((v - 4.0 / 3.0 * std::f64::consts::PI).abs() < 1e-6);
        // Equal spheres: two caps of depth h/2.
        let d = 1.5;
        let caps = 2.0 * cap_volume(1.0, (2.0 - d) / 2.0);
        assert!((lens_volume(1.0, 1.0, d) - caps).abs() < 1e-12);
    }
}
