//! Contact properties of materials and of pairs of materials.
//!
//! Material properties are mixed once per pair of materials at set-up
//! ([`MaterialTable`]); the per-contact stiffness and dashpot constants are
//! derived from them and the two bodies' radii and masses at neighbour-list
//! rebuild ([`PairConstants`]).

use serde::{Deserialize, Serialize};

/// How the contact stiffness is obtained, and with it the contact law:
/// the two linear methods give the linear model, `HertzMindlin` the
/// Hertz–Mindlin model ([`crate::law::Law`]).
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
    /// Hertz–Mindlin: two elastic spheres of the grains' shear modulus G
    /// and Poisson's ratio ν (or one against a rigid wall); the stiffnesses
    /// grow with the overlap, kn = 2E*·sqrt(R*δ), ks = 8G*·sqrt(R*δ).
    HertzMindlin {
        /// Shear modulus G of the grains' solid (Pa).
        shear_modulus: f64,
        /// Poisson's ratio ν of the grains' solid.
        poisson_ratio: f64,
    },
}

/// The Hertz–Mindlin moduli of a contact between spheres of radii r1, r2
/// (a wall: r2 infinite and rigid) of shear modulus `g` and Poisson's ratio
/// `nu`: (E*·sqrt(R*), G*·sqrt(R*)), with 1/E* the sum over the deformable
/// bodies of (1 − ν²)/E (E = 2G(1 + ν)), 1/G* the sum of (2 − ν)/G, and
/// R* = r1 r2/(r1 + r2) (r1 against a wall).
fn hertz_moduli(g: f64, nu: f64, r1: f64, r2: f64) -> (f64, f64) {
    // Per deformable body: (1 − ν²)/E = (1 − ν)/(2G) and (2 − ν)/G.
    let bodies = if r2.is_finite() { 2.0 } else { 1.0 };
    let e_star = 2.0 * g / ((1.0 - nu) * bodies);
    let g_star = g / ((2.0 - nu) * bodies);
    let r_star = if r2.is_finite() {
        r1 * r2 / (r1 + r2)
    } else {
        r1
    };
    let root = r_star.sqrt();
    (e_star * root, g_star * root)
}

impl Stiffness {
    /// The contact law these stiffnesses belong to.
    pub fn law(&self) -> crate::law::Law {
        match self {
            Stiffness::Direct { .. } | Stiffness::Deformability { .. } => crate::law::Law::Linear,
            Stiffness::HertzMindlin { .. } => crate::law::Law::HertzMindlin,
        }
    }

    /// (kn, ks) in N/m, the tangent stiffnesses of a contact between bodies
    /// of radii `r1`, `r2` that carries the normal force `force` (N). A wall
    /// is passed with radius `f64::INFINITY` (then L = 2 r and A = π r² of
    /// the ball, as PFC). The linear methods ignore `force`; Hertz–Mindlin
    /// gives the stiffnesses at the overlap where the Hertz force is `force`.
    pub fn kn_ks(&self, r1: f64, r2: f64, force: f64) -> (f64, f64) {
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
            Stiffness::HertzMindlin {
                shear_modulus,
                poisson_ratio,
            } => {
                let (e, g) = hertz_moduli(shear_modulus, poisson_ratio, r1, r2);
                // F = (4/3) E*√R* δ^(3/2): δ^(1/2) = (3F / (4 E*√R*))^(1/3).
                let root = (0.75 * force.max(0.0) / e).cbrt();
                (2.0 * e * root, 8.0 * g * root)
            }
        }
    }
}

/// Contact properties of one pair of materials (or a wall and a material).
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
    /// Under Hertz–Mindlin ks grows as sqrt(δ): `kr` is then ks's
    /// coefficient times R̄², which the kernel multiplies by sqrt(δ), as
    /// it does ks ([`crate::law::Law::stiffness_scale`]).
    /// `None` without rolling resistance.
    pub fn rolling(&self, r1: f64, r2: f64) -> Option<RollingConstants> {
        if self.rolling_friction <= 0.0 {
            return None;
        }
        let ks = match self.stiffness {
            Stiffness::HertzMindlin {
                shear_modulus,
                poisson_ratio,
            } => 8.0 * hertz_moduli(shear_modulus, poisson_ratio, r1, r2).1,
            _ => self.stiffness.kn_ks(r1, r2, 0.0).1,
        };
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
    /// (a wall: radius and mass infinite). Linear: the stiffnesses and the
    /// dashpots 2β·sqrt(m_c k). Hertz–Mindlin: the coefficients of sqrt(δ)
    /// in the tangent stiffnesses, kn = 2E*·sqrt(R*), ks = 8G*·sqrt(R*),
    /// and the dashpots' coefficients of δ^(1/4), 2·sqrt(5/6)·β·sqrt(m_c k)
    /// (the restitution mapping of Tsuji et al. 1992 used by LIGGGHTS and
    /// LAMMPS: the same β gives about the same restitution as the linear
    /// dashpot, whatever the impact speed).
    pub fn constants(&self, r1: f64, r2: f64, m1: f64, m2: f64) -> PairConstants {
        // Reduced mass; a wall (infinite mass) leaves the particle's mass.
        let mc = if m2.is_finite() {
            m1 * m2 / (m1 + m2)
        } else {
            m1
        };
        let (kn, ks, factor) = match self.stiffness {
            Stiffness::HertzMindlin {
                shear_modulus,
                poisson_ratio,
            } => {
                let (e, g) = hertz_moduli(shear_modulus, poisson_ratio, r1, r2);
                (2.0 * e, 8.0 * g, 2.0 * (5.0f64 / 6.0).sqrt())
            }
            _ => {
                let (kn, ks) = self.stiffness.kn_ks(r1, r2, 0.0);
                (kn, ks, 2.0)
            }
        };
        PairConstants {
            kn,
            ks,
            friction: self.friction,
            cn: factor * self.damping_normal * (mc * kn).sqrt(),
            cs: factor * self.damping_shear * (mc * ks).sqrt(),
        }
    }
}

/// The constants a contact kernel needs, fixed for the life of a neighbour
/// pair. Their meaning depends on the pair's law ([`crate::law::Law`]): the
/// linear model's stiffnesses and dashpots, or Hertz–Mindlin's coefficients
/// (see [`ContactProps::constants`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PairConstants {
    /// Normal stiffness (N/m); Hertz–Mindlin: 2E*·sqrt(R*) (N/m^(3/2)).
    pub kn: f64,
    /// Shear stiffness (N/m); Hertz–Mindlin: 8G*·sqrt(R*) (N/m^(3/2)).
    pub ks: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Normal dashpot coefficient 2βn·sqrt(m_c kn) (N s/m); Hertz–Mindlin:
    /// the coefficient of δ^(1/4).
    pub cn: f64,
    /// Shear dashpot coefficient 2βs·sqrt(m_c ks) (N s/m); Hertz–Mindlin:
    /// the coefficient of δ^(1/4).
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

    /// Whether some pair of materials has `pred` (rolling resistance, a law
    /// other than the linear one, ...).
    pub fn any(&self, pred: impl Fn(&ContactProps) -> bool) -> bool {
        self.props.iter().any(pred)
    }
}
