//! The rigid mould a specimen is generated in: a cylinder of diameter D or a
//! square box of side W, both of height H, closed by two platens (bottom at
//! z = 0, top at z = H, axis through x = y = 0).
//!
//! The box is the specimen of `test.boundary = "rigid-box"`: a cuboid whose
//! four side walls the triaxial test then servo-controls independently.

use crate::material::ContactProps;
use crate::walls::{Wall, WallShape};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Shape of the mould's lateral wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MouldShape {
    /// A cylinder; the mould's `width` is its diameter.
    #[default]
    Cylinder,
    /// A square box (four planes x = ±W/2, y = ±W/2); `width` is its side W.
    SquareBox,
}

impl MouldShape {
    /// A name for messages.
    pub fn name(&self) -> &'static str {
        match self {
            MouldShape::Cylinder => "cylinder",
            MouldShape::SquareBox => "square box",
        }
    }
}

/// A mould: shape, width (diameter or side) and height (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mould {
    /// Lateral shape.
    pub shape: MouldShape,
    /// Diameter of a cylinder, side of a box (m).
    pub width: f64,
    /// Height between the platens (m).
    pub height: f64,
}

/// Walls of a mould world: the platens come first.
pub const BOTTOM_PLATEN: usize = 0;
/// See [`BOTTOM_PLATEN`].
pub const TOP_PLATEN: usize = 1;
/// Index of the first lateral wall (the cylinder, or x−, x+, y−, y+).
pub const FIRST_LATERAL: usize = 2;

impl Mould {
    /// Inner volume (m³): π D²/4 · H or W² H.
    pub fn volume(&self) -> f64 {
        self.end_area() * self.height
    }

    /// Area of one platen inside the mould (m²).
    pub fn end_area(&self) -> f64 {
        match self.shape {
            MouldShape::Cylinder => 0.25 * PI * self.width * self.width,
            MouldShape::SquareBox => self.width * self.width,
        }
    }

    /// Area of the whole lateral wall (m²): π D H or 4 W H.
    pub fn lateral_area(&self) -> f64 {
        match self.shape {
            MouldShape::Cylinder => PI * self.width * self.height,
            MouldShape::SquareBox => 4.0 * self.width * self.height,
        }
    }

    /// Platens, then the lateral wall(s), all fixed, with the given contact
    /// properties (per material).
    pub fn walls(&self, props: &[ContactProps]) -> Vec<Wall> {
        let props = props.to_vec();
        let mut walls = vec![
            Wall::plane("bottom platen", DVec3::ZERO, DVec3::Z, props.clone()),
            Wall::plane(
                "top platen",
                DVec3::new(0.0, 0.0, self.height),
                -DVec3::Z,
                props.clone(),
            ),
        ];
        let h = 0.5 * self.width;
        match self.shape {
            MouldShape::Cylinder => {
                walls.push(Wall::cylinder("mould", DVec3::ZERO, DVec3::Z, h, props));
            }
            MouldShape::SquareBox => {
                for (name, point, normal) in [
                    ("mould x-", DVec3::new(-h, 0.0, 0.0), DVec3::X),
                    ("mould x+", DVec3::new(h, 0.0, 0.0), -DVec3::X),
                    ("mould y-", DVec3::new(0.0, -h, 0.0), DVec3::Y),
                    ("mould y+", DVec3::new(0.0, h, 0.0), -DVec3::Y),
                ] {
                    walls.push(Wall::plane(name, point, normal, props.clone()));
                }
            }
        }
        walls
    }

    /// A point where a sphere of radius `r` lies wholly inside the mould,
    /// uniform over that region, from three uniform numbers in [0, 1).
    pub fn point_inside(&self, r: f64, u: [f64; 3]) -> DVec3 {
        let z = r + (self.height - 2.0 * r) * u[2];
        let h = 0.5 * self.width - r;
        match self.shape {
            MouldShape::Cylinder => {
                let rho = h * u[0].sqrt();
                let th = 2.0 * PI * u[1];
                DVec3::new(rho * th.cos(), rho * th.sin(), z)
            }
            MouldShape::SquareBox => DVec3::new(h * (2.0 * u[0] - 1.0), h * (2.0 * u[1] - 1.0), z),
        }
    }

    /// How far a sphere of radius `r` at `x` sticks out of the mould (m):
    /// the largest distance by which its surface crosses a wall or a platen;
    /// zero or negative when it is wholly inside.
    pub fn protrusion(&self, x: DVec3, r: f64) -> f64 {
        let h = 0.5 * self.width;
        let lateral = match self.shape {
            MouldShape::Cylinder => x.x.hypot(x.y) + r - h,
            MouldShape::SquareBox => x.x.abs().max(x.y.abs()) + r - h,
        };
        lateral.max(r - x.z).max(x.z + r - self.height)
    }

    /// Mean compressive stress on the lateral wall(s) and on the two platens
    /// (Pa), from the walls of a mould world (built by [`Mould::walls`]).
    pub fn stresses(&self, walls: &[Wall]) -> (f64, f64) {
        let lateral: f64 = walls[FIRST_LATERAL..].iter().map(|w| w.normal_force).sum();
        let axial = 0.5 * (walls[BOTTOM_PLATEN].normal_force + walls[TOP_PLATEN].normal_force)
            / self.end_area();
        (lateral / self.lateral_area(), axial)
    }

    /// Mean isotropic stress on the mould, (2·lateral + axial)/3 of
    /// [`Mould::stresses`] (Pa).
    pub fn isotropic_stress(&self, walls: &[Wall]) -> f64 {
        let (lateral, axial) = self.stresses(walls);
        (2.0 * lateral + axial) / 3.0
    }

    /// The current mould of a world whose walls were built by
    /// [`Mould::walls`] and may have moved since (servo-controlled walls):
    /// width and height from the wall positions.
    pub fn current(&self, walls: &[Wall]) -> Mould {
        let plane_at = |k: usize| match walls[k].shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Cylinder { .. } => unreachable!("platens and box walls are planes"),
        };
        let height = plane_at(TOP_PLATEN).z - plane_at(BOTTOM_PLATEN).z;
        let width = match self.shape {
            MouldShape::Cylinder => match walls[FIRST_LATERAL].shape {
                WallShape::Cylinder { radius, .. } => 2.0 * radius,
                WallShape::Plane { .. } => unreachable!("a cylinder mould"),
            },
            MouldShape::SquareBox => {
                let wx = plane_at(FIRST_LATERAL + 1).x - plane_at(FIRST_LATERAL).x;
                let wy = plane_at(FIRST_LATERAL + 3).y - plane_at(FIRST_LATERAL + 2).y;
                0.5 * (wx + wy)
            }
        };
        Mould {
            shape: self.shape,
            width,
            height,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volumes_and_areas() {
        let c = Mould {
            shape: MouldShape::Cylinder,
            width: 0.07,
            height: 0.14,
        };
        assert!((c.volume() - PI * 0.035 * 0.035 * 0.14).abs() < 1e-15);
        assert!((c.lateral_area() - 2.0 * PI * 0.035 * 0.14).abs() < 1e-15);
        let b = Mould {
            shape: MouldShape::SquareBox,
            width: 0.05,
            height: 0.1,
        };
        assert!((b.volume() - 0.05 * 0.05 * 0.1).abs() < 1e-15);
        assert!((b.lateral_area() - 4.0 * 0.05 * 0.1).abs() < 1e-15);
    }

    #[test]
    fn sampled_points_keep_the_sphere_inside() {
        for shape in [MouldShape::Cylinder, MouldShape::SquareBox] {
            let m = Mould {
                shape,
                width: 0.03,
                height: 0.06,
            };
            for a in [0.0, 0.3, 0.999_999] {
                for b in [0.0, 0.6, 0.999_999] {
                    for c in [0.0, 0.5, 0.999_999] {
                        let x = m.point_inside(0.004, [a, b, c]);
                        assert!(m.protrusion(x, 0.004) <= 1e-12, "{shape:?} {x:?}");
                    }
                }
            }
            // A sphere touching the lateral wall, and one through the top platen.
            let x = DVec3::new(0.015 - 0.004, 0.0, 0.03);
            assert!(m.protrusion(x, 0.004).abs() < 1e-15);
            let x = DVec3::new(0.0, 0.0, 0.06 - 0.003);
            assert!((m.protrusion(x, 0.004) - 0.001).abs() < 1e-15);
        }
        // The box's corner region is inside the box but outside the inscribed cylinder.
        let b = Mould {
            shape: MouldShape::SquareBox,
            width: 0.03,
            height: 0.06,
        };
        let x = DVec3::new(0.01, 0.01, 0.03);
        assert!(b.protrusion(x, 0.004) < 0.0);
        let c = Mould {
            shape: MouldShape::Cylinder,
            ..b
        };
        assert!(c.protrusion(x, 0.004) > 0.0);
    }
}
