//! Contact geometry: where two bodies touch, by how much they overlap and
//! along which normal. Pure functions, no material and no history.
//!
//! Convention: the unit normal `n` points from body 1 (the particle that
//! receives `+F`) towards body 2; `overlap > 0` means contact.

use glam::DVec3;

/// Geometry of a contact or near-contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGeometry {
    /// Unit normal from body 1 to body 2.
    pub normal: DVec3,
    /// Overlap (m), positive when touching; negative values are gaps.
    pub overlap: f64,
    /// Contact point (m): on the mid-plane of the overlap for two spheres,
    /// on the wall surface for a wall.
    pub point: DVec3,
    /// Lever arm from the centre of body 1 to the contact point.
    pub arm1: DVec3,
    /// Lever arm from the centre of body 2 to the contact point (zero for walls).
    pub arm2: DVec3,
}

/// Sphere–sphere. Coincident centres (a degenerate state that only bad input
/// produces) are given the normal +z so the pair is pushed apart along a
/// definite direction rather than producing NaN.
#[inline(always)]
pub fn contact_sphere_sphere(x1: DVec3, r1: f64, x2: DVec3, r2: f64) -> ContactGeometry {
    let d = x2 - x1;
    let dist2 = d.length_squared();
    let (normal, dist) = if dist2 > 0.0 {
        let dist = dist2.sqrt();
        (d / dist, dist)
    } else {
        (DVec3::Z, 0.0)
    };
    let overlap = r1 + r2 - dist;
    // Contact point halfway through the overlap region.
    let a1 = r1 - 0.5 * overlap;
    let arm1 = normal * a1;
    let point = x1 + arm1;
    ContactGeometry {
        normal,
        overlap,
        point,
        arm1,
        arm2: point - x2,
    }
}

/// Sphere against one side of an infinite plane through `p0` with unit
/// normal `nw` pointing into the region where the sphere lives.
#[inline(always)]
pub fn contact_sphere_plane(x: DVec3, r: f64, p0: DVec3, nw: DVec3) -> ContactGeometry {
    let h = (x - p0).dot(nw);
    let normal = -nw;
    let overlap = r - h;
    let point = x - nw * h;
    ContactGeometry {
        normal,
        overlap,
        point,
        arm1: point - x,
        arm2: DVec3::ZERO,
    }
}

/// Sphere inside a cylinder of radius `rc` whose axis passes through `c` with
/// unit direction `axis`. A sphere exactly on the axis is given the normal +x.
#[inline(always)]
pub fn contact_sphere_cylinder_inside(
    x: DVec3,
    r: f64,
    c: DVec3,
    axis: DVec3,
    rc: f64,
) -> ContactGeometry {
    let d = x - c;
    let radial = d - axis * d.dot(axis);
    let rho2 = radial.length_squared();
    let (normal, rho) = if rho2 > 0.0 {
        let rho = rho2.sqrt();
        (radial / rho, rho)
    } else {
        (DVec3::X, 0.0)
    };
    let overlap = r - (rc - rho);
    let point = x + normal * (rc - rho);
    ContactGeometry {
        normal,
        overlap,
        point,
        arm1: point - x,
        arm2: DVec3::ZERO,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_sphere_overlap_and_point() {
        let g = contact_sphere_sphere(DVec3::ZERO, 1.0, DVec3::new(1.5, 0.0, 0.0), 1.0);
        assert!((g.overlap - 0.5).abs() < 1e-15);
        assert_eq!(g.normal, DVec3::X);
        assert!((g.point.x - 0.75).abs() < 1e-15);
        assert!((g.arm2.x + 0.75).abs() < 1e-15);
    }

    #[test]
    fn coincident_centres_are_finite() {
        let g = contact_sphere_sphere(DVec3::ONE, 1.0, DVec3::ONE, 1.0);
        assert!(g.normal.is_finite() && g.overlap == 2.0);
    }

    #[test]
    fn sphere_plane() {
        let g = contact_sphere_plane(DVec3::new(0.0, 0.0, 0.9), 1.0, DVec3::ZERO, DVec3::Z);
        assert!((g.overlap - 0.1).abs() < 1e-15);
        assert_eq!(g.normal, -DVec3::Z);
        assert!(g.point.z.abs() < 1e-15);
    }

    #[test]
    fn sphere_cylinder_inside() {
        let g = contact_sphere_cylinder_inside(
            DVec3::new(0.0, 4.5, 7.0),
            1.0,
            DVec3::ZERO,
            DVec3::Z,
            5.0,
        );
        assert!((g.overlap - 0.5).abs() < 1e-12);
        assert!((g.normal - DVec3::Y).length() < 1e-15);
        assert!((g.point - DVec3::new(0.0, 5.0, 7.0)).length() < 1e-12);
    }
}
