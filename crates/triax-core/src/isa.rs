//! The instruction set the step's hot loops run in, chosen when the program
//! runs.
//!
//! The release binary is built for baseline x86-64 (SSE2), so that one
//! binary runs on every x86-64 node of a cluster. Its hot loops (the
//! contact kernels, the rolling and bond kernels, the force sums and the
//! integration) are each compiled twice: for the baseline, and for
//! x86-64-v3 (AVX2, FMA, BMI1/2, LZCNT, MOVBE). [`InstructionSet::Widest`]
//! runs the second on a CPU that has those features, through `pulp`'s
//! dispatch (a feature test cached on first use, then a branch per loop);
//! no `unsafe` is written here.
//!
//! The two give the same results **bit for bit**. Rust never contracts a
//! product and a sum into a fused multiply-add unless the source asks
//! (`mul_add`, which rounds once on either set), and every other operation
//! is one IEEE-rounded instruction on both: the wider set changes which
//! instructions carry the arithmetic (three-operand VEX forms, four-wide
//! registers), not its rounding. The test
//! `world::tests::both_instruction_sets_give_the_same_bits` holds it.
//!
//! A loop is written as a type implementing [`pulp::WithSimd`] whose
//! `with_simd` is `#[inline(always)]`, as are the kernels it calls: only
//! code inlined into the dispatched function is compiled for the wider
//! set. A closure cannot be marked so, and LLVM leaves a large one out of
//! line, compiled for the baseline.

/// Which compiled version of the hot loops a world runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum InstructionSet {
    /// The widest this CPU has: x86-64-v3 where AVX2 and FMA are present,
    /// else the baseline.
    #[default]
    Widest,
    /// Baseline x86-64 (SSE2) always: for comparing the two.
    Baseline,
}

impl InstructionSet {
    /// Runs `work` compiled for this set.
    #[inline(always)]
    pub(crate) fn run<W: pulp::WithSimd>(self, work: W) -> W::Output {
        match self {
            InstructionSet::Widest => pulp::Arch::new().dispatch(work),
            InstructionSet::Baseline => pulp::Arch::Scalar.dispatch(work),
        }
    }

    /// What the loops run in on this CPU, in words: `"x86-64-v3 (AVX2,
    /// FMA)"` or `"baseline"`.
    pub fn effective(self) -> &'static str {
        #[cfg(target_arch = "x86_64")]
        if self == InstructionSet::Widest && pulp::x86::V3::is_available() {
            return "x86-64-v3 (AVX2, FMA)";
        }
        "baseline"
    }
}

impl std::str::FromStr for InstructionSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "widest" => Ok(InstructionSet::Widest),
            "baseline" => Ok(InstructionSet::Baseline),
            _ => Err(format!("`{s}`: allowed `widest` or `baseline`")),
        }
    }
}
