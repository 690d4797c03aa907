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

/// The contact stress tensor of the grains split by where its load comes
/// from. Summed over each grain's contacts, the internal (grain–grain)
/// contacts cancel in pairs and
///
/// ```text
/// σ = −(1/V) Σ_p Σ_c (x_c − x_p) ⊗ f_c
///   = Σ_parts −(1/V) Σ_{c ∈ part} (x_c − o) ⊗ f_c  +  (1/V) Σ_p (x_p − o) ⊗ F_p
/// ```
///
/// for any origin o: one term per boundary part (the contacts of grains
/// with the bodies of that part: platens, membrane, clamped rings, rigid
/// walls), and the drift term of each grain's net contact force F_p (zero
/// in static equilibrium; with local damping on the absolute velocity it is
/// the drag the contacts carry, docs/validation.md). Each term is
/// symmetrised as [`stress_tensor`] is; they add up to it.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundarySplit {
    /// The terms of the boundary parts, in the caller's part order.
    pub parts: Vec<DMat3>,
    /// The drift term.
    pub drift: DMat3,
}

/// [`BoundarySplit`] of the grains of `w` over `volume` (m³) about `origin`;
/// `part_of(other)` names the part (index below `n_parts`) of the body a
/// grain touches, `None` for another grain.
pub fn boundary_split(
    w: &World,
    volume: f64,
    origin: DVec3,
    n_parts: usize,
    part_of: impl Fn(Other) -> Option<usize>,
) -> BoundarySplit {
    let p = &w.particles;
    let k = -1.0 / volume;
    let sym = |m: DMat3| (m + m.transpose()) * 0.5;
    let outer = |a: DVec3, b: DVec3| DMat3::from_cols(a * b.x, a * b.y, a * b.z);
    let mut parts = vec![DMat3::ZERO; n_parts];
    let grain = |i: u32| p.family[i as usize] == Family::Grain;
    // The slots were computed at the positions before the last step's
    // update x ← x + v·dt: there a contact's point is the same for both of
    // its grains, so the internal contacts cancel exactly.
    let at_slots = |i: usize| p.pos[i] - p.vel[i] * w.dt;
    for c in w.touching() {
        let (i, arm, force, other) = match c.other {
            Other::Particle(j) if grain(c.body) && !grain(j) => {
                (c.body, c.slot.arm1(), c.slot.force, c.other)
            }
            Other::Particle(j) if !grain(c.body) && grain(j) => {
                (j, c.slot.arm2(), -c.slot.force, Other::Particle(c.body))
            }
            Other::Wall(_) if grain(c.body) => (c.body, c.slot.arm1(), c.slot.force, c.other),
            _ => continue,
        };
        if let Some(part) = part_of(other) {
            let x_c = at_slots(i as usize) + arm - origin;
            parts[part] += outer(x_c, force);
        }
    }
    let mut drift = DMat3::ZERO;
    for i in 0..p.len() {
        if p.family[i] == Family::Grain {
            drift += outer(at_slots(i) - origin, p.force[i]);
        }
    }
    BoundarySplit {
        parts: parts.into_iter().map(|m| sym(m * k)).collect(),
        drift: sym(drift * -k),
    }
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
    use crate::material::{ContactProps, MaterialTable};
    use crate::walls::Wall;
    use crate::world::Settings;

    /// Grains pressed between two walls and against two membrane balls, out
    /// of equilibrium after one step: the boundary terms and the drift term
    /// add up to the contact tensor, about any origin, and a grain pair's
    /// own contact contributes to no boundary term.
    #[test]
    fn boundary_split_adds_up_to_the_contact_tensor() {
        let mut p = Particles::default();
        let r = 1e-3;
        for (k, x) in [
            DVec3::new(0.0, 0.0, 0.95e-3),
            DVec3::new(1.9e-3, 0.1e-3, 1.0e-3),
            DVec3::new(0.9e-3, 1.6e-3, 2.7e-3),
            DVec3::new(0.2e-3, -0.3e-3, 2.9e-3),
        ]
        .into_iter()
        .enumerate()
        {
            p.add(x, r * (1.0 + 0.1 * k as f64), 2650.0, 0, Family::Grain);
        }
        p.add(
            DVec3::new(3.0e-3, 1.2e-3, 1.1e-3),
            0.5e-3,
            1000.0,
            1,
            Family::Membrane,
        );
        p.add(
            DVec3::new(-1.3e-3, 0.0, 1.2e-3),
            0.5e-3,
            1000.0,
            1,
            Family::Membrane,
        );
        let props = ContactProps::linear(1e5, 5e4, 0.5);
        let settings = Settings {
            skin: 1e-3,
            local_damping: vec![0.0, 0.0],
            ..Settings::default()
        };
        let mut w = World::new(p, MaterialTable::new(2, props), settings, 1e-7);
        let wp = vec![props; 2];
        w.walls
            .push(Wall::plane("bottom", DVec3::ZERO, DVec3::Z, wp.clone()));
        w.walls.push(Wall::plane(
            "top",
            DVec3::new(0.0, 0.0, 3.8e-3),
            -DVec3::Z,
            wp,
        ));
        for _ in 0..3 {
            w.step().unwrap();
        }
        let volume = 2e-8;
        let total = stress_tensor(&w, volume);
        assert!(!total.abs_diff_eq(DMat3::ZERO, 1.0), "contacts carry load");
        for origin in [DVec3::ZERO, DVec3::new(1e-3, -2e-3, 5e-3)] {
            let split = boundary_split(&w, volume, origin, 2, |o| match o {
                Other::Wall(_) => Some(0),
                Other::Particle(_) => Some(1),
            });
            let sum = split.parts[0] + split.parts[1] + split.drift;
            let scale = total
                .to_cols_array()
                .iter()
                .fold(0.0f64, |m, x| m.max(x.abs()));
            for (a, b) in sum.to_cols_array().iter().zip(total.to_cols_array()) {
                assert!((a - b).abs() < 1e-9 * scale, "{sum} vs {total}");
            }
            assert!(split.parts.iter().all(|m| *m != DMat3::ZERO), "{split:?}");
        }
    }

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
