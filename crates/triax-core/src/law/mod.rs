//! Contact laws: small pure kernels that turn geometry, kinematics and
//! history into a force. Sign convention: the returned force acts on body 1;
//! body 2 receives its opposite.

pub mod bond;
pub mod linear;

use glam::DVec3;

/// Shear history of a contact, updated only through `&mut` by a kernel.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShearHistory {
    /// Stored elastic shear force on body 1 (N), in the contact plane.
    pub shear: DVec3,
    /// Contact normal at the previous step (zero before the first step).
    pub normal: DVec3,
}

impl ShearHistory {
    /// Rotates the stored shear force from the previous contact plane into the
    /// current one, to first order per step as YADE's `ScGeom::rotate`: by the
    /// rotation n_old × n_new that takes the old normal onto the new one, then
    /// about the new normal by the mean spin of the two bodies (`twist` =
    /// ½(ω1 + ω2)·n dt, rad), and finally projected onto the new plane. For a
    /// pair rotated rigidly the force turns with the pair and keeps its
    /// magnitude to O(θ²) per step (θ the angle turned in one step).
    #[inline(always)]
    pub fn rotate_into(&mut self, n: DVec3, twist: f64) {
        let mut fs = self.shear;
        if fs != DVec3::ZERO {
            let tilt = self.normal.cross(n);
            fs -= fs.cross(tilt);
            fs -= fs.cross(n * twist);
            fs -= n * fs.dot(n);
        }
        self.shear = fs;
        self.normal = n;
    }
}

/// Relative kinematics at a contact point, as the kernels consume them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// Unit normal from body 1 to body 2.
    pub normal: DVec3,
    /// Overlap (m), positive in contact.
    pub overlap: f64,
    /// Velocity of body 2 relative to body 1 at the contact point (m/s).
    pub rel_vel: DVec3,
}

/// Force on body 1 from a kernel, and whether the contact slid.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// Total force on body 1 (N).
    pub force: DVec3,
    /// Normal force magnitude, positive in compression (N).
    pub normal: f64,
    /// True when the Coulomb limit was reached this step.
    pub sliding: bool,
}
