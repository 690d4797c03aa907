//! Contact properties of materials and of pairs of materials.
//!
//! Material properties are mixed once per pair of materials at set-up
//! ([`MaterialTable`]); the per-contact stiffness and dashpot constants are
//! derived from them and the two bodies' radii and masses at neighbour-list
//! rebuild ([`PairConstants`]).

use serde::{Deserialize, Serialize};

/// How the linear contact stiffness is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Stiffness {
    /// kn and ks given directly (N/m).
    Direct {
        /// Normal stiffness (N/m).
        kn: f64,
        /// Shear stiffness (N/m).
        ks: f64,
    },
    /// Deformability method (PFC): kn = π r² E* / (R1 + R2), r the smaller
    /// radius; ks = kn / κ*.
    Deformability {
        /// Effective modulus E* (Pa).
        effective_modulus: f64,
        /// Normal-to-shear stiffness ratio κ*.
        stiffness_ratio: f64,
    },
}

impl Stiffness {
    /// (kn, ks) in N/m for two bodies of radii `r1`, `r2`. A wall is passed
    /// with radius `f64::INFINITY` (then L = 2 r and A = π r² of the ball, as PFC).
    pub fn kn_ks(&self, r1: f64, r2: f64) -> (f64, f64) {
        match *self {
            Stiffness::Direct { kn, ks } => (kn, ks),
            Stiffness::Deformability {
                effective_modulus,
                stiffness_ratio,
            } => {
                let r = r1.min(r2);
                let l = if r2.is_finite() && r1.is_finite() {
                    r1 + r2
                } else {
                    2.0 * r
                };
                let kn = std::f64::consts::PI * r * r * effective_modulus / l;
                (kn, kn / stiffness_ratio)
            }
        }
    }
}

/// Linear-contact properties of one pair of materials (or a wall and a material).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactProps {
    /// Stiffness definition.
    pub stiffness: Stiffness,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Normal dashpot, ratio of critical damping βn.
    pub damping_normal: f64,
    /// Shear dashpot, ratio of critical damping βs.
    pub damping_shear: f64,
    /// Rolling friction coefficient μ_r of PFC's `rrlinear` model (0: no
    /// rolling resistance): the rolling moment is limited to μ_r·R̄·Fn.
    pub rolling_friction: f64,
}

impl ContactProps {
    /// Direct stiffness with no dashpots and no rolling resistance.
    pub fn linear(kn: f64, ks: f64, friction: f64) -> Self {
        ContactProps {
            stiffness: Stiffness::Direct { kn, ks },
            friction,
            damping_normal: 0.0,
            damping_shear: 0.0,
            rolling_friction: 0.0,
        }
    }

    /// Same, with rolling resistance μ_r.
    pub fn with_rolling(mut self, rolling_friction: f64) -> Self {
        self.rolling_friction = rolling_friction;
        self
    }

    /// The rolling-resistance constants of a contact between bodies of
    /// radii r1, r2 (a wall: r2 infinite), PFC's `rrlinear`: rolling
    /// stiffness k_r = ks·R̄² (N·m/rad) and the limit's factor μ_r·R̄ (m),
    /// with R̄ = r1 r2/(r1 + r2) the effective radius (r1 against a wall).
    /// `None` without rolling resistance.
    pub fn rolling(&self, r1: f64, r2: f64) -> Option<RollingConstants> {
        if self.rolling_friction <= 0.0 {
            return None;
        }
        let (_, ks) = self.stiffness.kn_ks(r1, r2);
        let r_eff = if r2.is_finite() {
            r1 * r2 / (r1 + r2)
        } else {
            r1
        };
        Some(RollingConstants {
            kr: ks * r_eff * r_eff,
            limit: self.rolling_friction * r_eff,
        })
    }

    /// Same, with dashpot ratios.
    pub fn with_damping(mut self, normal: f64, shear: f64) -> Self {
        self.damping_normal = normal;
        self.damping_shear = shear;
        self
    }

    /// Per-contact constants for bodies of radii r1, r2 and masses m1, m2
    /// (a wall: radius and mass infinite).
    pub fn constants(&self, r1: f64, r2: f64, m1: f64, m2: f64) -> PairConstants {
        let (kn, ks) = self.stiffness.kn_ks(r1, r2);
        // Reduced mass; a wall (infinite mass) leaves the particle's mass.
        let mc = if m2.is_finite() {
            m1 * m2 / (m1 + m2)
        } else {
            m1
        };
        PairConstants {
            kn,
            ks,
            friction: self.friction,
            cn: 2.0 * self.damping_normal * (mc * kn).sqrt(),
            cs: 2.0 * self.damping_shear * (mc * ks).sqrt(),
        }
    }
}

/// The constants a contact kernel needs, fixed for the life of a neighbour pair.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PairConstants {
    /// Normal stiffness (N/m).
    pub kn: f64,
    /// Shear stiffness (N/m).
    pub ks: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Normal dashpot coefficient 2βn·sqrt(m_c kn) (N s/m).
    pub cn: f64,
    /// Shear dashpot coefficient 2βs·sqrt(m_c ks) (N s/m).
    pub cs: f64,
}

/// The constants of a contact's rolling resistance (see
/// [`ContactProps::rolling`]); all zero: none.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RollingConstants {
    /// Rolling stiffness k_r = ks·R̄² (N·m/rad).
    pub kr: f64,
    /// μ_r·R̄ (m): the rolling moment is at most this times the normal force.
    pub limit: f64,
}

/// Pairwise contact properties between materials, mixed once at set-up.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MaterialTable {
    n: usize,
    props: Vec<ContactProps>,
}

impl MaterialTable {
    /// A table of `n` materials where every pair uses `default`.
    pub fn new(n: usize, default: ContactProps) -> Self {
        MaterialTable {
            n,
            props: vec![default; n * n],
        }
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True when the table is empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Sets the properties of the pair (a, b), symmetrically.
    pub fn set(&mut self, a: u16, b: u16, props: ContactProps) {
        let (a, b) = (a as usize, b as usize);
        self.props[a * self.n + b] = props;
        self.props[b * self.n + a] = props;
    }

    /// The properties of the pair (a, b).
    pub fn get(&self, a: u16, b: u16) -> &ContactProps {
        &self.props[a as usize * self.n + b as usize]
    }

    /// Whether some pair of materials has rolling resistance.
    pub fn any_rolling(&self) -> bool {
        self.props.iter().any(|p| p.rolling_friction > 0.0)
    }
}
