//! Bonded pairs (membrane lattice): fixed topology, linear contact bonds that
//! turn into ordinary linear contacts when they break.

use crate::law::bond::BondParams;
use crate::law::ShearHistory;
use crate::material::PairConstants;
use serde::{Deserialize, Serialize};

/// The list of bonds (structure of arrays).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Bonds {
    /// The bonded pairs, storage indices (i < j).
    pub pairs: Vec<[u32; 2]>,
    /// Bond constants.
    pub params: Vec<BondParams>,
    /// Overlap at bonding (m), the reference of the normal spring (−gap).
    pub ref_overlap: Vec<f64>,
    /// Shear history.
    pub hist: Vec<ShearHistory>,
    /// True once the bond has broken; the pair is then a linear contact.
    pub broken: Vec<bool>,
    /// Linear-contact constants used after breakage.
    pub broken_constants: Vec<PairConstants>,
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
        self.pairs.push([i.min(j), i.max(j)]);
        self.params.push(params);
        self.ref_overlap.push(ref_overlap);
        self.hist.push(ShearHistory::default());
        self.broken.push(false);
        self.broken_constants.push(after_break);
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.broken.iter().filter(|b| !**b).count()
    }
}
