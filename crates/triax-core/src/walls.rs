//! Rigid walls: infinite planes and cylinders, velocity-driven or
//! stress-servoed. Each wall has its own contact properties per material.
//!
//! Sign convention: a plane's normal points into the region where the
//! particles are; a cylinder holds its particles inside. The compressive
//! normal force on a wall is positive (compression positive, as everywhere).

use crate::material::ContactProps;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Geometry of a wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal` pointing towards the particles.
    Plane {
        /// A point of the plane (m).
        point: DVec3,
        /// Unit normal towards the particles.
        normal: DVec3,
    },
    /// Cylinder seen from the inside: axis through `centre` along unit `axis`.
    Cylinder {
        /// A point of the axis (m).
        centre: DVec3,
        /// Unit axis direction.
        axis: DVec3,
        /// Radius (m).
        radius: f64,
    },
}

/// How a wall moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WallDrive {
    /// Prescribed velocity: translation (m/s) for a plane; for a cylinder the
    /// x component is the radial velocity (positive = expanding).
    Velocity(DVec3),
    /// Stress servo (PFC's servo): the wall's inward speed is
    /// v = G·(σ_target − σ_measured), G = gain·A/(Σkn·dt), capped at `max_speed`;
    /// σ_measured = compressive normal force / `area`. `area` is set by the
    /// user before each step (it follows the specimen).
    Servo {
        /// Target compressive stress (Pa).
        target_stress: f64,
        /// Area the stress acts on (m²).
        area: f64,
        /// Relaxation factor (dimensionless, 0 < gain ≤ 1; 0.5 is PFC's usual).
        gain: f64,
        /// Maximum speed (m/s).
        max_speed: f64,
    },
}

/// A wall with its drive, properties and accumulated load.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Wall {
    /// A name for logs.
    pub name: String,
    /// Current geometry.
    pub shape: WallShape,
    /// Drive.
    pub drive: WallDrive,
    /// Current velocity (translation; for a cylinder x = radial speed).
    pub velocity: DVec3,
    /// Contact properties against each material (indexed by material id).
    pub props: Vec<ContactProps>,
    /// Total force exerted by the particles on the wall at the last step (N).
    pub force: DVec3,
    /// Moment about the wall's reference point exerted by the particles (N m).
    pub moment: DVec3,
    /// Compressive normal force at the last step (N): the component of the
    /// grains' push along the wall's outward direction (membrane balls are
    /// in `force` and `moment` but not here: see `World::step`).
    pub normal_force: f64,
    /// Sum of the normal stiffnesses of the wall's active grain contacts (N/m).
    pub contact_stiffness: f64,
    /// Number of active grain contacts at the last step.
    pub n_contacts: usize,
    /// Distance moved since the last neighbour rebuild (m).
    pub(crate) moved_since_build: f64,
}

impl Wall {
    /// A fixed plane.
    pub fn plane(name: &str, point: DVec3, normal: DVec3, props: Vec<ContactProps>) -> Self {
        Self::new(
            name,
            WallShape::Plane {
                point,
                normal: normal.normalize(),
            },
            props,
        )
    }

    /// A fixed cylinder (particles inside).
    pub fn cylinder(
        name: &str,
        centre: DVec3,
        axis: DVec3,
        radius: f64,
        props: Vec<ContactProps>,
    ) -> Self {
        Self::new(
            name,
            WallShape::Cylinder {
                centre,
                axis: axis.normalize(),
                radius,
            },
            props,
        )
    }

    fn new(name: &str, shape: WallShape, props: Vec<ContactProps>) -> Self {
        Wall {
            name: name.to_string(),
            shape,
            drive: WallDrive::Velocity(DVec3::ZERO),
            velocity: DVec3::ZERO,
            props,
            force: DVec3::ZERO,
            moment: DVec3::ZERO,
            normal_force: 0.0,
            contact_stiffness: 0.0,
            n_contacts: 0,
            moved_since_build: 0.0,
        }
    }

    /// Compressive stress on the wall for a given area (Pa).
    pub fn stress(&self, area: f64) -> f64 {
        self.normal_force / area
    }

    /// The reference point of the wall (moments are taken about it).
    pub fn reference_point(&self) -> DVec3 {
        match self.shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Cylinder { centre, .. } => centre,
        }
    }

    /// Velocity of the wall's surface at a point `x` whose contact normal
    /// (particle → wall) is `n`.
    #[inline(always)]
    pub fn surface_velocity(&self, n: DVec3) -> DVec3 {
        match self.shape {
            WallShape::Plane { .. } => self.velocity,
            // Radial motion only: the surface moves along the outward radial direction n.
            WallShape::Cylinder { .. } => n * self.velocity.x,
        }
    }

    /// Updates the servo speed from the last step's load, then moves the wall by one step.
    pub(crate) fn advance(&mut self, dt: f64) {
        match self.drive {
            WallDrive::Velocity(v) => self.velocity = v,
            WallDrive::Servo {
                target_stress,
                area,
                gain,
                max_speed,
            } => {
                let measured = self.normal_force / area;
                let g = if self.contact_stiffness > 0.0 {
                    gain * area / (self.contact_stiffness * dt)
                } else {
                    f64::INFINITY
                };
                // Inward speed: positive moves the wall towards the particles.
                let inward = (g * (target_stress - measured)).clamp(-max_speed, max_speed);
                self.velocity = match self.shape {
                    WallShape::Plane { normal, .. } => normal * inward,
                    WallShape::Cylinder { .. } => DVec3::new(-inward, 0.0, 0.0),
                };
            }
        }
        match &mut self.shape {
            WallShape::Plane { point, .. } => {
                *point += self.velocity * dt;
                self.moved_since_build += self.velocity.length() * dt;
            }
            WallShape::Cylinder { radius, .. } => {
                *radius += self.velocity.x * dt;
                self.moved_since_build += self.velocity.x.abs() * dt;
            }
        }
    }
}
