//! Bonded pairs (membrane lattice): fixed topology, linear contact bonds that
//! turn into ordinary linear contacts when they break.
//!
//! Layout for the per-step bond stage: the constants live in a small table
//! of distinct kinds (a membrane's bonds are all equal, so it has one), and
//! each bond is one record of its pair, kind, state and shear history
//! (72 bytes), so the stage reads one stream per bond besides the particles.

use crate::law::bond::BondParams;
use crate::law::ShearHistory;
use crate::material::PairConstants;
use serde::{Deserialize, Serialize};

/// Constants shared by bonds of the same kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BondKind {
    /// Bond constants while intact.
    pub params: BondParams,
    /// Linear-contact constants used after breakage.
    pub broken_constants: PairConstants,
}

/// One bond: its pair, its kind, its state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// The bonded pair, storage indices (i < j).
    pub pair: [u32; 2],
    /// Index into [`Bonds::kinds`].
    pub kind: u32,
    /// True once the bond has broken; the pair is then a linear contact.
    pub broken: bool,
    /// Overlap at bonding (m), the reference of the normal spring (−gap).
    pub ref_overlap: f64,
    /// Shear history.
    pub hist: ShearHistory,
}

/// The list of bonds.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Bonds {
    /// The bonds, in the order they were added (their slot order).
    pub list: Vec<Bond>,
    /// The distinct constants, in order of first use.
    pub kinds: Vec<BondKind>,
}

impl Bonds {
    /// Number of bonds (intact or broken).
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// True when there is no bond.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Adds a bond between `i` and `j` whose reference is the current overlap
    /// `ref_overlap` (so it starts with no force).
    pub fn add(
        &mut self,
        i: u32,
        j: u32,
        params: BondParams,
        ref_overlap: f64,
        after_break: PairConstants,
    ) {
        let kind = BondKind {
            params,
            broken_constants: after_break,
        };
        // The last kind is almost always the one (a lattice adds its bonds
        // in a row); a linear search otherwise, the table being tiny.
        let k = match self.kinds.iter().rposition(|x| *x == kind) {
            Some(k) => k,
            None => {
                self.kinds.push(kind);
                self.kinds.len() - 1
            }
        };
        self.list.push(Bond {
            pair: [i.min(j), i.max(j)],
            kind: k as u32,
            broken: false,
            ref_overlap,
            hist: ShearHistory::default(),
        });
    }

    /// The constants of bond `k`.
    pub fn kind_of(&self, k: usize) -> &BondKind {
        &self.kinds[self.list[k].kind as usize]
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.list.iter().filter(|b| !b.broken).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(kn: f64) -> BondParams {
        BondParams {
            kn,
            ks: 0.5 * kn,
            tensile_strength: f64::INFINITY,
            shear_strength: 10.0,
        }
    }

    #[test]
    fn equal_constants_share_one_kind() {
        let mut b = Bonds::default();
        let after = PairConstants::default();
        b.add(3, 1, params(1e3), 1e-6, after);
        b.add(1, 2, params(1e3), 2e-6, after);
        b.add(2, 4, params(2e3), 0.0, after);
        b.add(4, 5, params(1e3), 0.0, after);
        assert_eq!(b.len(), 4);
        assert_eq!(b.kinds.len(), 2);
        assert_eq!(b.list[0].pair, [1, 3]);
        assert_eq!(b.kind_of(2).params.kn, 2e3);
        assert_eq!(b.kind_of(3).params.kn, 1e3);
        assert_eq!(b.list[1].ref_overlap, 2e-6);
        assert_eq!(b.intact(), 4);
    }
}
