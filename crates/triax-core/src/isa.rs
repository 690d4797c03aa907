//! The instruction set the step's hot loops run in, chosen when the program
//! runs.
//!
//! The release binary is built for baseline x86-64 (SSE2), so that one
//! binary runs on every x86-64 node of a cluster. Its hot loops (the
//! contact kernels, the rolling and bond kernels, the force sums and the
//! integration) are each compiled three times: for the baseline, for
//! x86-64-v3 (AVX2, FMA, BMI1/2, LZCNT, MOVBE) and for x86-64-v4 (AVX-512
//! F, BW, CD, DQ, VL). [`InstructionSet::Widest`] runs the widest of them
//! that the CPU has, through `pulp`'s dispatch (a feature test cached on
//! first use, then a branch per loop); no `unsafe` is written here.
//!
//! On x86-64-v4 the loops keep x86-64-v3's four-wide lanes
//! ([`crate::lanes`]), compiled with AVX-512 enabled: the compiler then
//! has 32 vector registers instead of 16, compares into mask registers,
//! and the EVEX forms of the same 256-bit operations. Eight-wide lanes
//! were measured slower (docs/benchmarks.md, session 24): the gathers
//! into them and the longer remainder of each block run one by one cost
//! more than the halved arithmetic saves.
//!
//! The three give the same results **bit for bit**. Rust never contracts a
//! product and a sum into a fused multiply-add unless the source asks
//! (`mul_add`, which rounds once on any set), and every other operation
//! is one IEEE-rounded instruction on each: a wider set changes which
//! instructions carry the arithmetic (three-operand VEX or EVEX forms,
//! four-wide registers), not its rounding. The test
//! `world::tests::every_instruction_set_gives_the_same_bits` holds it.
//!
//! A loop is written as a type implementing [`pulp::WithSimd`] whose
//! `with_simd` is `#[inline(always)]`, as are the kernels it calls: only
//! code inlined into the dispatched function is compiled for the wider
//! set. A closure cannot be marked so, and LLVM leaves a large one out of
//! line, compiled for the baseline.

/// Which compiled version of the hot loops a world runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum InstructionSet {
    /// The widest this CPU has: x86-64-v4 where AVX-512 is present, else
    /// x86-64-v3 where AVX2 and FMA are, else the baseline.
    #[default]
    Widest,
    /// x86-64-v3 where the CPU has it (else the baseline), even where
    /// AVX-512 is present: for comparing the sets.
    X86V3,
    /// Baseline x86-64 (SSE2) always: for comparing the sets.
    Baseline,
}

impl InstructionSet {
    /// Runs `work` compiled for this set.
    #[inline(always)]
    pub(crate) fn run<W: pulp::WithSimd>(self, work: W) -> W::Output {
        #[cfg(target_arch = "x86_64")]
        match self.token() {
            Token::V4(v4) => {
                let v3 = *v4;
                pulp::Simd::vectorize(v4, FourLanes { work, v3 })
            }
            Token::V3(v3) => pulp::Simd::vectorize(v3, work),
            Token::Scalar => pulp::Simd::vectorize(pulp::Scalar::new(), work),
        }
        #[cfg(not(target_arch = "x86_64"))]
        match self {
            InstructionSet::Baseline => pulp::Arch::Scalar.dispatch(work),
            _ => pulp::Arch::new().dispatch(work),
        }
    }

    /// What the loops run in on this CPU, in words: `"x86-64-v4
    /// (AVX-512, lanes four wide)"`, `"x86-64-v3 (AVX2, FMA)"` or
    /// `"baseline"`.
    pub fn effective(self) -> &'static str {
        #[cfg(target_arch = "x86_64")]
        match self.token() {
            Token::V4(_) => "x86-64-v4 (AVX-512, lanes four wide)",
            Token::V3(_) => "x86-64-v3 (AVX2, FMA)",
            Token::Scalar => "baseline",
        }
        #[cfg(not(target_arch = "x86_64"))]
        "baseline"
    }

    /// The set this one takes on this CPU, as `pulp`'s token for it. Each
    /// set has its own token, not `pulp::Arch`'s dispatch, which would
    /// also compile every loop for x86-64-v4's eight-wide types, which the
    /// lanes are not written for.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn token(self) -> Token {
        use pulp::x86::{V3, V4};
        if self == InstructionSet::Widest {
            if let Some(v4) = V4::try_new() {
                return Token::V4(v4);
            }
        }
        match V3::try_new() {
            Some(v3) if self != InstructionSet::Baseline => Token::V3(v3),
            _ => Token::Scalar,
        }
    }
}

/// An instruction set as `pulp`'s token ([`InstructionSet::token`]).
#[cfg(target_arch = "x86_64")]
enum Token {
    V4(pulp::x86::V4),
    V3(pulp::x86::V3),
    Scalar,
}

/// `work` run in x86-64-v3's lanes (`v3`) from inside a function compiled
/// for x86-64-v4 (where `work`, `#[inline(always)]`, is inlined): the
/// four-wide lanes with AVX-512's registers and instructions.
#[cfg(target_arch = "x86_64")]
struct FourLanes<W> {
    work: W,
    v3: pulp::x86::V3,
}

#[cfg(target_arch = "x86_64")]
impl<W: pulp::WithSimd> pulp::WithSimd for FourLanes<W> {
    type Output = W::Output;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> W::Output {
        self.work.with_simd(self.v3)
    }
}

impl std::str::FromStr for InstructionSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "widest" => Ok(InstructionSet::Widest),
            "x86-64-v3" => Ok(InstructionSet::X86V3),
            "baseline" => Ok(InstructionSet::Baseline),
            _ => Err(format!(
                "`{s}`: allowed `widest`, `x86-64-v3` or `baseline`"
            )),
        }
    }
}
