//! Membrane ball mass (SPEC §4.3: it may be scaled so that the membrane does
//! not dictate the time step).

/// The physical mass (kg) of one membrane ball: the rubber of one lattice
/// cell, m = ρ t A_cell with A_cell = 2√3 r_m² (the area per node of a
/// hexagonal lattice of spacing 2 r_m).
///
/// `density` ρ in kg/m³ (latex ≈ 930–1000), `thickness` t in m,
/// `ball_radius` r_m in m. For ρ = 1000 kg/m³, t = 0.3 mm, r_m = 1 mm:
/// m ≈ 1.04e-6 kg.
pub fn rubber_ball_mass(density: f64, thickness: f64, ball_radius: f64) -> f64 {
    density * thickness * 2.0 * 3f64.sqrt() * ball_radius * ball_radius
}

/// The mass (kg) that gives a body of total translational stiffness
/// `k_total` (N/m) the critical time step `dt_critical` (s), from
/// dt_c = √(m / k_total): m = k_total · dt_c².
///
/// To keep the membrane from dictating the time step, give each membrane
/// ball max(physical mass, k_total · dt_c²), with dt_c the smallest critical
/// step of the specimen grains and k_total the stiffness a membrane ball can
/// carry (6 Kn of its bonds plus the contacts it can have with grains and
/// platens), and report the ratio to the physical mass as the scaling used.
pub fn mass_for_critical_time_step(k_total: f64, dt_critical: f64) -> f64 {
    k_total * dt_critical * dt_critical
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masses() {
        let m = rubber_ball_mass(1000.0, 0.3e-3, 1e-3);
        assert!((m - 1000.0 * 0.3e-3 * 2.0 * 3f64.sqrt() * 1e-6).abs() < 1e-20);
        let m = mass_for_critical_time_step(2e6, 1e-5);
        assert!(((2e6f64 / m).sqrt().recip() - 1e-5).abs() < 1e-18);
    }
}
