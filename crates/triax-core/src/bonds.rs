//! Bonded pairs (membrane lattice): fixed topology, linear contact bonds that
//! turn into ordinary linear contacts when they break.
//!
//! The constants live in a small table of distinct kinds (a membrane's bonds
//! are all equal, so it has one) rather than 72 bytes per bond: the bond
//! stage reads 69 bytes per bond (pair, kind, reference overlap, history,
//! state) besides the particles, against 137 before.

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

/// The list of bonds (structure of arrays).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Bonds {
    /// The bonded pairs, storage indices (i < j).
    pub pairs: Vec<[u32; 2]>,
    /// Index of each bond's constants in [`Self::kinds`].
    pub kind: Vec<u32>,
    /// The distinct constants, in order of first use.
    pub kinds: Vec<BondKind>,
    /// Overlap at bonding (m), the reference of the normal spring (−gap).
    pub ref_overlap: Vec<f64>,
    /// Shear history: the stored shear force; its previous normal only once
    /// the bond has broken (an intact bond carries its force without one,
    /// [`crate::law::bond::carry_shear`]).
    pub hist: Vec<ShearHistory>,
    /// True once the bond has broken; the pair is then a linear contact.
    pub broken: Vec<bool>,
}

impl Bonds {
    /// Number of bonds (intact or broken).
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when there is no bond.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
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
        self.pairs.push([i.min(j), i.max(j)]);
        self.kind.push(k as u32);
        self.ref_overlap.push(ref_overlap);
        self.hist.push(ShearHistory::default());
        self.broken.push(false);
    }

    /// The constants of bond `k`.
    pub fn kind_of(&self, k: usize) -> &BondKind {
        &self.kinds[self.kind[k] as usize]
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.broken.iter().filter(|b| !**b).count()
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
        assert_eq!(b.pairs[0], [1, 3]);
        assert_eq!(b.kind_of(2).params.kn, 2e3);
        assert_eq!(b.kind_of(3).params.kn, 1e3);
        assert_eq!(b.ref_overlap[1], 2e-6);
        assert_eq!(b.intact(), 4);
    }
}
