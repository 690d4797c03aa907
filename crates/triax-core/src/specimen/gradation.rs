//! Grain-size distributions (gradations) and the sampling of particle sets.
//!
//! Every distribution here is **by volume** (equivalently by mass for one
//! grain density), as a sieve analysis reports it: `volume_cdf(d)` is the
//! fraction of the solid volume in grains of diameter ≤ `d`. Sizes are
//! diameters in metres; the config gives them in millimetres and error
//! messages quote them in millimetres under the config's key names.
//!
//! A set of spheres drawn from a volume distribution must be drawn from the
//! corresponding **number** distribution: with the volume density `f_V(d)` and
//! the sphere volume `v(d) = π d³ / 6`, the number density is
//! `f_N(d) ∝ f_V(d) / v(d) ∝ f_V(d) / d³`. [`sample_diameters`] does this
//! with its own inverse-CDF sampling on a `Xoshiro256PlusPlus` stream, so that
//! the same seed gives the same set on every machine and every version of
//! `rand`.

use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// Tolerance on the sum of mixture volume fractions (`|Σ f − 1| ≤ 1e-6`).
pub const FRACTION_SUM_TOLERANCE: f64 = 1e-6;

/// Tolerance, in percent, on a table's first (0 %) and last (100 %) passing value.
pub const TABLE_END_TOLERANCE_PERCENT: f64 = 1e-6;

/// Largest particle set [`sample_diameters`] will build (a guard against a
/// gradation with fines that would need billions of spheres).
pub const MAX_SAMPLED_PARTICLES: usize = 20_000_000;

const FIELD_PREFIX: &str = "gradation ";

/// Metres to millimetres, for messages.
fn mm(x: f64) -> f64 {
    x * 1e3
}

/// Volume of a sphere of diameter `d`: `v = π d³ / 6` (m³ for `d` in m).
pub fn sphere_volume(d: f64) -> f64 {
    PI / 6.0 * d * d * d
}

/// A grain-size distribution by volume. Sizes are diameters in metres.
///
/// Serialized with a `kind` tag (`uniform`, `range`, `mixture`, `table`);
/// the field values are in metres (the CLI config converts from its `*_mm`
/// keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Gradation {
    /// Every grain has the same diameter (m). Config: `diameter_mm`.
    Uniform {
        /// Grain diameter (m).
        diameter: f64,
    },
    /// Diameters uniform **by volume** on `[min, max]` (m):
    /// `F_V(d) = (d − min)/(max − min)`. `min = max` is a uniform gradation.
    /// Config: `min_mm`, `max_mm`.
    Range {
        /// Smallest diameter (m).
        min: f64,
        /// Largest diameter (m).
        max: f64,
    },
    /// Discrete sizes (m) with their volume fractions (summing to 1).
    /// Config: `diameters_mm`, `volume_fractions`.
    Mixture {
        /// Grain diameters (m), in any order.
        diameters: Vec<f64>,
        /// Volume fraction of each diameter (dimensionless, Σ = 1).
        volume_fractions: Vec<f64>,
    },
    /// A grading curve: percent passing (by volume) at sieve sizes (m).
    /// Between sieves the percent passing is linear in `ln d`:
    /// `P(d) = P_i + (P_{i+1} − P_i) · ln(d/s_i) / ln(s_{i+1}/s_i)`.
    /// Sieves strictly increasing, percent non-decreasing, starting at 0 %
    /// and ending at 100 % (a curve that does not is rejected by
    /// [`Gradation::validate`]: add the sieve that retains nothing / passes
    /// everything). Config: `sieve_mm`, `passing_percent`.
    Table {
        /// Sieve sizes (m), strictly increasing.
        sieve: Vec<f64>,
        /// Percent of the solid volume passing each sieve (0–100).
        passing_percent: Vec<f64>,
    },
}

/// Why a gradation is rejected. Each message names the gradation's field
/// (as in [`Gradation`], with the index for list entries), the offending
/// value (sizes in mm) and what is allowed. The CLI checks its own
/// `[specimen.gradation]` keys before it builds a [`Gradation`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GradationError {
    /// A size is zero, negative, NaN or infinite.
    #[error("{field} = {value_mm} mm is not allowed: sizes must be positive and finite")]
    BadSize {
        /// The field, with the index for list entries.
        field: String,
        /// The offending size (mm).
        value_mm: f64,
    },
    /// `min_mm > max_mm` for a range.
    #[error(
        "gradation min = {min_mm} mm is larger than gradation max = {max_mm} mm: min must be \
         at most max"
    )]
    MinAboveMax {
        /// Requested minimum (mm).
        min_mm: f64,
        /// Requested maximum (mm).
        max_mm: f64,
    },
    /// A list has too few entries.
    #[error("{field} has {len} entries: at least {min_len} are needed")]
    TooShort {
        /// The field.
        field: String,
        /// Number of entries given.
        len: usize,
        /// Number of entries required.
        min_len: usize,
    },
    /// Two paired lists differ in length.
    #[error(
        "{field} has {len} entries but {other_field} has {other_len}: they must have the same \
         length"
    )]
    LengthMismatch {
        /// The first list.
        field: String,
        /// Its length.
        len: usize,
        /// The list it is paired with.
        other_field: String,
        /// Its length.
        other_len: usize,
    },
    /// A volume fraction is negative or not finite.
    #[error("{field} = {value} is not allowed: volume fractions must be finite and non-negative")]
    BadFraction {
        /// The field, with the index.
        field: String,
        /// The offending fraction.
        value: f64,
    },
    /// The volume fractions do not sum to 1.
    #[error("gradation volume_fractions sum to {sum}: they must sum to 1 (within 1e-6)")]
    FractionSum {
        /// The sum found.
        sum: f64,
    },
    /// Sieve sizes not strictly increasing.
    #[error(
        "gradation sieve[{index}] = {value_mm} mm is not larger than sieve[{prev_index}] = \
         {previous_mm} mm: sieve sizes must be strictly increasing"
    )]
    SieveNotIncreasing {
        /// Index of the offending sieve.
        index: usize,
        /// Index of the sieve before it.
        prev_index: usize,
        /// The offending size (mm).
        value_mm: f64,
        /// The size before it (mm).
        previous_mm: f64,
    },
    /// A percent passing is outside [0, 100] or not finite.
    #[error(
        "gradation passing_percent[{index}] = {value} is not allowed: \
         percent passing must be finite and within [0, 100]"
    )]
    PassingOutOfRange {
        /// Index of the offending entry.
        index: usize,
        /// The offending value (%).
        value: f64,
    },
    /// Percent passing decreases with size.
    #[error(
        "gradation passing_percent[{index}] = {value} is smaller than \
         passing_percent[{prev_index}] = {previous}: percent passing must not decrease \
         as the sieve size increases"
    )]
    PassingDecreasing {
        /// Index of the offending entry.
        index: usize,
        /// Index of the entry before it.
        prev_index: usize,
        /// The offending value (%).
        value: f64,
        /// The value before it (%).
        previous: f64,
    },
    /// The table's first percent passing is not 0.
    #[error(
        "gradation passing_percent[0] = {value}: the curve must start at 0 % passing \
         (add a smaller sieve that passes 0 %)"
    )]
    TableStart {
        /// First percent passing given.
        value: f64,
    },
    /// The table's last percent passing is not 100.
    #[error(
        "gradation passing_percent[{index}] = {value}: the curve must end at 100 % \
         passing (add a larger sieve that passes 100 %)"
    )]
    TableEnd {
        /// Index of the last entry.
        index: usize,
        /// Last percent passing given.
        value: f64,
    },
}

/// Why a particle set cannot be sampled.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SampleError {
    /// The gradation itself is invalid.
    #[error(transparent)]
    Gradation(#[from] GradationError),
    /// The requested solid volume is not positive and finite.
    #[error("solid volume {volume_m3} m³ is not allowed: it must be positive and finite")]
    BadSolidVolume {
        /// The requested solid volume (m³).
        volume_m3: f64,
    },
    /// The set would hold more than [`MAX_SAMPLED_PARTICLES`] spheres.
    #[error(
        "the gradation needs about {expected:.3e} particles for this solid volume, more than \
         the limit of {limit}: use a coarser gradation or a smaller specimen"
    )]
    TooManyParticles {
        /// Expected number of particles.
        expected: f64,
        /// The limit.
        limit: usize,
    },
}

fn field(name: &str) -> String {
    format!("{FIELD_PREFIX}{name}")
}

fn field_at(name: &str, index: usize) -> String {
    format!("{FIELD_PREFIX}{name}[{index}]")
}

fn check_size(f: String, d: f64) -> Result<(), GradationError> {
    if d.is_finite() && d > 0.0 {
        Ok(())
    } else {
        Err(GradationError::BadSize {
            field: f,
            value_mm: mm(d),
        })
    }
}

impl Gradation {
    /// A short description for messages, sizes in mm: `uniform 8 mm`,
    /// `range 6–12 mm`, `mixture 90% 4 mm + 10% 12 mm`, `table 2–10 mm (5 sieves)`.
    pub fn describe(&self) -> String {
        // Up to three decimals, trailing zeros dropped; sizes in mm.
        let num = |x: f64| {
            let t = format!("{x:.3}");
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        };
        let f = |d: f64| num(mm(d));
        match self {
            Gradation::Uniform { diameter } => format!("uniform {} mm", f(*diameter)),
            Gradation::Range { min, max } => format!("range {}–{} mm", f(*min), f(*max)),
            Gradation::Mixture {
                diameters,
                volume_fractions,
            } => {
                let parts: Vec<String> = diameters
                    .iter()
                    .zip(volume_fractions)
                    .map(|(d, v)| format!("{}% {} mm", num(100.0 * v), f(*d)))
                    .collect();
                format!("mixture {}", parts.join(" + "))
            }
            Gradation::Table { sieve, .. } => format!(
                "table {}–{} mm ({} sieves)",
                f(self.d_min()),
                f(self.d_max()),
                sieve.len()
            ),
        }
    }

    /// Checks the gradation; the error names the config key, value and rule.
    ///
    /// Rules: sizes positive and finite; range `min ≤ max`; mixture lists of
    /// equal, non-zero length, fractions finite, ≥ 0 and summing to 1 within
    /// [`FRACTION_SUM_TOLERANCE`]; table of at least two sieves, sizes
    /// strictly increasing, percent in [0, 100] and non-decreasing, first
    /// 0 % and last 100 % (within [`TABLE_END_TOLERANCE_PERCENT`]).
    pub fn validate(&self) -> Result<(), GradationError> {
        match self {
            Gradation::Uniform { diameter } => check_size(field("diameter"), *diameter),
            Gradation::Range { min, max } => {
                check_size(field("min"), *min)?;
                check_size(field("max"), *max)?;
                if min > max {
                    return Err(GradationError::MinAboveMax {
                        min_mm: mm(*min),
                        max_mm: mm(*max),
                    });
                }
                Ok(())
            }
            Gradation::Mixture {
                diameters,
                volume_fractions,
            } => {
                if diameters.is_empty() {
                    return Err(GradationError::TooShort {
                        field: field("diameters"),
                        len: 0,
                        min_len: 1,
                    });
                }
                if diameters.len() != volume_fractions.len() {
                    return Err(GradationError::LengthMismatch {
                        field: field("volume_fractions"),
                        len: volume_fractions.len(),
                        other_field: field("diameters"),
                        other_len: diameters.len(),
                    });
                }
                for (i, &d) in diameters.iter().enumerate() {
                    check_size(field_at("diameters", i), d)?;
                }
                for (i, &f) in volume_fractions.iter().enumerate() {
                    if !(f.is_finite() && f >= 0.0) {
                        return Err(GradationError::BadFraction {
                            field: field_at("volume_fractions", i),
                            value: f,
                        });
                    }
                }
                let sum: f64 = volume_fractions.iter().sum();
                if (sum - 1.0).abs() > FRACTION_SUM_TOLERANCE {
                    return Err(GradationError::FractionSum { sum });
                }
                Ok(())
            }
            Gradation::Table {
                sieve,
                passing_percent,
            } => {
                if sieve.len() < 2 {
                    return Err(GradationError::TooShort {
                        field: field("sieve"),
                        len: sieve.len(),
                        min_len: 2,
                    });
                }
                if sieve.len() != passing_percent.len() {
                    return Err(GradationError::LengthMismatch {
                        field: field("passing_percent"),
                        len: passing_percent.len(),
                        other_field: field("sieve"),
                        other_len: sieve.len(),
                    });
                }
                for (i, &s) in sieve.iter().enumerate() {
                    check_size(field_at("sieve", i), s)?;
                    if i > 0 && s <= sieve[i - 1] {
                        return Err(GradationError::SieveNotIncreasing {
                            index: i,
                            prev_index: i - 1,
                            value_mm: mm(s),
                            previous_mm: mm(sieve[i - 1]),
                        });
                    }
                }
                for (i, &p) in passing_percent.iter().enumerate() {
                    if !(p.is_finite() && (0.0..=100.0).contains(&p)) {
                        return Err(GradationError::PassingOutOfRange { index: i, value: p });
                    }
                    if i > 0 && p < passing_percent[i - 1] {
                        return Err(GradationError::PassingDecreasing {
                            index: i,
                            prev_index: i - 1,
                            value: p,
                            previous: passing_percent[i - 1],
                        });
                    }
                }
                let first = passing_percent[0];
                if first > TABLE_END_TOLERANCE_PERCENT {
                    return Err(GradationError::TableStart { value: first });
                }
                let last_index = passing_percent.len() - 1;
                let last = passing_percent[last_index];
                if last < 100.0 - TABLE_END_TOLERANCE_PERCENT {
                    return Err(GradationError::TableEnd {
                        index: last_index,
                        value: last,
                    });
                }
                Ok(())
            }
        }
    }

    /// Smallest diameter present (m): the uniform size, `min`, the smallest
    /// mixture size with a non-zero fraction, or the largest sieve that
    /// passes 0 %. Assumes a validated gradation.
    pub fn d_min(&self) -> f64 {
        match self {
            Gradation::Uniform { diameter } => *diameter,
            Gradation::Range { min, .. } => *min,
            Gradation::Mixture { .. } => {
                self.mixture_components().first().map_or(f64::NAN, |c| c.0)
            }
            Gradation::Table {
                sieve,
                passing_percent,
            } => {
                let i = passing_percent
                    .iter()
                    .rposition(|&p| p <= TABLE_END_TOLERANCE_PERCENT)
                    .unwrap_or(0);
                sieve[i]
            }
        }
    }

    /// Largest diameter present (m): the uniform size, `max`, the largest
    /// mixture size with a non-zero fraction, or the smallest sieve that
    /// passes 100 %. Assumes a validated gradation.
    pub fn d_max(&self) -> f64 {
        match self {
            Gradation::Uniform { diameter } => *diameter,
            Gradation::Range { max, .. } => *max,
            Gradation::Mixture { .. } => self.mixture_components().last().map_or(f64::NAN, |c| c.0),
            Gradation::Table {
                sieve,
                passing_percent,
            } => {
                let i = passing_percent
                    .iter()
                    .position(|&p| p >= 100.0 - TABLE_END_TOLERANCE_PERCENT)
                    .unwrap_or(sieve.len() - 1);
                sieve[i]
            }
        }
    }

    /// Mixture components with a non-zero fraction, sorted by size, fractions
    /// normalised to sum exactly to 1: `(diameter m, fraction)`.
    fn mixture_components(&self) -> Vec<(f64, f64)> {
        let Gradation::Mixture {
            diameters,
            volume_fractions,
        } = self
        else {
            return Vec::new();
        };
        let sum: f64 = volume_fractions.iter().sum();
        let mut c: Vec<(f64, f64)> = diameters
            .iter()
            .zip(volume_fractions)
            .filter(|(_, &f)| f > 0.0)
            .map(|(&d, &f)| (d, f / sum))
            .collect();
        c.sort_by(|a, b| a.0.total_cmp(&b.0));
        c
    }

    /// Fraction of the solid volume in grains of diameter ≤ `d` (m), in
    /// [0, 1]. Range: `(d − min)/(max − min)`; mixture: `Σ_{d_k ≤ d} f_k`;
    /// table: `P(d)/100` interpolated linearly in `ln d`. Assumes a validated
    /// gradation.
    pub fn volume_cdf(&self, d: f64) -> f64 {
        match self {
            Gradation::Uniform { diameter } => {
                if d >= *diameter {
                    1.0
                } else {
                    0.0
                }
            }
            Gradation::Range { min, max } => {
                if d >= *max {
                    1.0
                } else if d < *min {
                    0.0
                } else {
                    ((d - min) / (max - min)).clamp(0.0, 1.0)
                }
            }
            Gradation::Mixture { .. } => self
                .mixture_components()
                .iter()
                .filter(|c| c.0 <= d)
                .map(|c| c.1)
                .sum::<f64>()
                .min(1.0),
            Gradation::Table {
                sieve,
                passing_percent,
            } => {
                let n = sieve.len();
                if d <= sieve[0] {
                    return passing_percent[0] / 100.0;
                }
                if d >= sieve[n - 1] {
                    return 1.0;
                }
                let i = sieve.partition_point(|&s| s <= d) - 1;
                let t = (d / sieve[i]).ln() / (sieve[i + 1] / sieve[i]).ln();
                let p = passing_percent[i] + t * (passing_percent[i + 1] - passing_percent[i]);
                (p / 100.0).clamp(0.0, 1.0)
            }
        }
    }

    /// Inverse of [`Gradation::volume_cdf`]: the smallest diameter `d` (m)
    /// with `volume_cdf(d) ≥ p` (for `p = 0`: [`Gradation::d_min`]). `p` is
    /// clamped to [0, 1]. `volume_quantile(0.5)` is D50. Assumes a validated
    /// gradation.
    pub fn volume_quantile(&self, p: f64) -> f64 {
        let p = p.clamp(0.0, 1.0);
        match self {
            Gradation::Uniform { diameter } => *diameter,
            Gradation::Range { min, max } => min + p * (max - min),
            Gradation::Mixture { .. } => {
                let comps = self.mixture_components();
                let mut cum = 0.0;
                for &(d, f) in &comps {
                    cum += f;
                    // The tolerance absorbs rounding in the running sum so that
                    // p = 0.4 on fractions [0.4, 0.6] returns the first size.
                    if cum >= p - 1e-12 {
                        return d;
                    }
                }
                comps.last().map_or(f64::NAN, |c| c.0)
            }
            Gradation::Table {
                sieve,
                passing_percent,
            } => {
                if p <= 0.0 {
                    return self.d_min();
                }
                let target = 100.0 * p;
                let n = sieve.len();
                for i in 1..n {
                    if passing_percent[i] >= target {
                        let (p0, p1) = (passing_percent[i - 1], passing_percent[i]);
                        if p1 <= p0 {
                            return sieve[i - 1];
                        }
                        let t = ((target - p0) / (p1 - p0)).clamp(0.0, 1.0);
                        return sieve[i - 1] * (sieve[i] / sieve[i - 1]).powf(t);
                    }
                }
                sieve[n - 1]
            }
        }
    }

    /// Expected number of spheres in a solid volume `solid_volume` (m³):
    /// `N = V_s ∫ f_V(d) / v(d) dd` with `v(d) = π d³/6`.
    /// Range: `N = V_s · 6/(π (max − min)) · (min⁻² − max⁻²)/2`;
    /// mixture: `N = V_s Σ f_k / v(d_k)`; table: the sum over sieve
    /// intervals of [`table_interval_counts`]. Assumes a validated gradation.
    pub fn expected_count(&self, solid_volume: f64) -> f64 {
        match self {
            Gradation::Uniform { diameter } => solid_volume / sphere_volume(*diameter),
            Gradation::Range { min, max } => {
                if max > min {
                    solid_volume * 6.0 / (PI * (max - min)) * (min.powi(-2) - max.powi(-2)) / 2.0
                } else {
                    solid_volume / sphere_volume(*min)
                }
            }
            Gradation::Mixture { .. } => self
                .mixture_components()
                .iter()
                .map(|&(d, f)| solid_volume * f / sphere_volume(d))
                .sum(),
            Gradation::Table {
                sieve,
                passing_percent,
            } => table_interval_counts(sieve, passing_percent, solid_volume)
                .iter()
                .sum(),
        }
    }
}

/// Expected number of spheres per sieve interval `[s_i, s_{i+1}]` for a solid
/// volume `V_s` (m³). In the interval the volume density per unit `ln d` is
/// the constant `c_i = (ΔP_i/100) / ln(s_{i+1}/s_i)`, so the number density
/// per unit `ln d` is `c_i V_s / v(d) = (6 c_i V_s/π) d⁻³` and
/// `N_i = (6 c_i V_s / π) (s_i⁻³ − s_{i+1}⁻³) / 3`.
pub fn table_interval_counts(
    sieve: &[f64],
    passing_percent: &[f64],
    solid_volume: f64,
) -> Vec<f64> {
    (0..sieve.len().saturating_sub(1))
        .map(|i| {
            let dp = (passing_percent[i + 1] - passing_percent[i]).max(0.0) / 100.0;
            let c = dp / (sieve[i + 1] / sieve[i]).ln();
            6.0 * c * solid_volume / PI * (sieve[i].powi(-3) - sieve[i + 1].powi(-3)) / 3.0
        })
        .collect()
}

/// A sampled particle set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledSet {
    /// Diameters (m), in a shuffled order (large and small grains mixed).
    pub diameters: Vec<f64>,
    /// Common factor applied to every drawn diameter so that `Σ π d³/6`
    /// equals the requested solid volume exactly:
    /// `scale_factor = (V_s / V_drawn)^(1/3)`. Within 1 % of 1 for any set of
    /// more than a few dozen grains.
    pub scale_factor: f64,
}

/// A uniform f64 in [0, 1) from the top 53 bits of the generator:
/// `(x >> 11) · 2⁻⁵³`. Our own, so that it never changes with `rand`.
fn uniform01(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform integer in [0, n) by Lemire's multiply-shift (bias ≤ n/2⁶⁴).
fn uniform_below(rng: &mut Xoshiro256PlusPlus, n: usize) -> usize {
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}

/// Draws one diameter (m) from the **number** distribution of a range, by
/// inverting `F_N(d) = (min⁻² − d⁻²)/(min⁻² − max⁻²)` (from `f_N ∝ d⁻³`):
/// `d = (min⁻² − u (min⁻² − max⁻²))^(−1/2)`.
fn draw_range(min: f64, max: f64, u: f64) -> f64 {
    let a = min.powi(-2);
    let b = max.powi(-2);
    (a - u * (a - b)).powf(-0.5).clamp(min, max)
}

/// Draws one diameter (m) from the number distribution of a table: picks the
/// interval `i` from the cumulative expected counts `cum` (`cum[i]` = counts
/// of intervals `< i`, last entry the total), then inverts the within-interval
/// number CDF `F(d) = (s_i⁻³ − d⁻³)/(s_i⁻³ − s_{i+1}⁻³)`.
fn draw_table(sieve: &[f64], counts: &[f64], cum: &[f64], u: f64) -> f64 {
    let total = cum[cum.len() - 1];
    let target = u * total;
    // First interval whose upper cumulative count exceeds the target and that
    // holds material.
    let mut i = cum[1..].partition_point(|&c| c <= target);
    i = i.min(counts.len() - 1);
    while counts[i] <= 0.0 && i > 0 {
        i -= 1;
    }
    let t = if counts[i] > 0.0 {
        ((target - cum[i]) / counts[i]).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let a = sieve[i].powi(-3);
    let b = sieve[i + 1].powi(-3);
    (a - t * (a - b))
        .powf(-1.0 / 3.0)
        .clamp(sieve[i], sieve[i + 1])
}

/// Samples a particle set whose total sphere volume `Σ π d³/6` equals
/// `solid_volume` (m³) and whose grading by volume follows `grad`.
///
/// - Uniform and mixture: deterministic counts `n_k = round(f_k V_s / v_k)`,
///   at least one grain for every non-zero fraction.
/// - Range and table: independent draws from the number distribution
///   (`f_N ∝ f_V / d³`, inverted analytically), until the drawn volume
///   reaches `V_s`; the last grain is kept or not, whichever leaves the total
///   closer to `V_s` (at least one grain is kept).
///
/// Then every diameter is multiplied by `(V_s / V_drawn)^(1/3)` (returned as
/// [`SampledSet::scale_factor`]) and the order is shuffled (Fisher–Yates).
/// All randomness comes from `Xoshiro256PlusPlus::seed_from_u64(seed)`
/// through our own `u64 → f64` map: the same seed gives the same set on
/// every machine.
pub fn sample_diameters(
    grad: &Gradation,
    solid_volume: f64,
    seed: u64,
) -> Result<SampledSet, SampleError> {
    grad.validate()?;
    if !(solid_volume.is_finite() && solid_volume > 0.0) {
        return Err(SampleError::BadSolidVolume {
            volume_m3: solid_volume,
        });
    }
    let expected = grad.expected_count(solid_volume);
    if expected.is_nan() || expected > MAX_SAMPLED_PARTICLES as f64 {
        return Err(SampleError::TooManyParticles {
            expected,
            limit: MAX_SAMPLED_PARTICLES,
        });
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut diameters: Vec<f64> = match grad {
        Gradation::Uniform { diameter } => {
            let n = (solid_volume / sphere_volume(*diameter)).round().max(1.0) as usize;
            vec![*diameter; n]
        }
        Gradation::Mixture { .. } => {
            let mut out = Vec::new();
            for (d, f) in grad.mixture_components() {
                let n = (f * solid_volume / sphere_volume(d)).round().max(1.0) as usize;
                out.resize(out.len() + n, d);
            }
            out
        }
        Gradation::Range { min, max } => {
            let (min, max) = (*min, *max);
            draw_until_volume(solid_volume, expected, || {
                draw_range(min, max, uniform01(&mut rng))
            })
        }
        Gradation::Table {
            sieve,
            passing_percent,
        } => {
            let counts = table_interval_counts(sieve, passing_percent, 1.0);
            let mut cum = Vec::with_capacity(counts.len() + 1);
            cum.push(0.0);
            for c in &counts {
                cum.push(cum[cum.len() - 1] + c);
            }
            draw_until_volume(solid_volume, expected, || {
                draw_table(sieve, &counts, &cum, uniform01(&mut rng))
            })
        }
    };
    let drawn: f64 = diameters.iter().map(|&d| sphere_volume(d)).sum();
    let scale_factor = (solid_volume / drawn).cbrt();
    for d in &mut diameters {
        *d *= scale_factor;
    }
    for i in (1..diameters.len()).rev() {
        let j = uniform_below(&mut rng, i + 1);
        diameters.swap(i, j);
    }
    Ok(SampledSet {
        diameters,
        scale_factor,
    })
}

/// Draws diameters until their volume reaches `solid_volume`, keeping the last
/// one only if that leaves the total closer to the target.
fn draw_until_volume(solid_volume: f64, expected: f64, mut draw: impl FnMut() -> f64) -> Vec<f64> {
    let mut out = Vec::with_capacity((expected * 1.05) as usize + 8);
    let mut total = 0.0;
    loop {
        let d = draw();
        let v = sphere_volume(d);
        if total + v >= solid_volume {
            if out.is_empty() || (total + v - solid_volume) < (solid_volume - total) {
                out.push(d);
            }
            return out;
        }
        total += v;
        out.push(d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptions_name_kind_and_sizes() {
        assert_eq!(
            Gradation::Uniform { diameter: 0.008 }.describe(),
            "uniform 8 mm"
        );
        assert_eq!(
            Gradation::Range {
                min: 0.006,
                max: 0.0125
            }
            .describe(),
            "range 6–12.5 mm"
        );
        let m = Gradation::Mixture {
            diameters: vec![0.004, 0.012],
            volume_fractions: vec![0.9, 0.1],
        };
        assert_eq!(m.describe(), "mixture 90% 4 mm + 10% 12 mm");
        let t = Gradation::Table {
            sieve: vec![0.002, 0.005, 0.01],
            passing_percent: vec![0.0, 40.0, 100.0],
        };
        assert_eq!(t.describe(), "table 2–10 mm (3 sieves)");
    }

    /// Solid volume of a 70 × 140 mm specimen at porosity 0.38 (m³).
    const VS: f64 = std::f64::consts::PI * 0.035 * 0.035 * 0.140 * 0.62;

    fn total_volume(d: &[f64]) -> f64 {
        d.iter().map(|&d| sphere_volume(d)).sum()
    }

    /// Weighted (by volume) empirical CDF's largest distance to `grad`'s CDF,
    /// and the effective number `N_eff = (Σw)²/Σw²` of the volume weights.
    fn weighted_ks(d: &[f64], grad: &Gradation) -> (f64, f64) {
        let mut w: Vec<(f64, f64)> = d.iter().map(|&d| (d, sphere_volume(d))).collect();
        w.sort_by(|a, b| a.0.total_cmp(&b.0));
        let sw: f64 = w.iter().map(|x| x.1).sum();
        let sw2: f64 = w.iter().map(|x| x.1 * x.1).sum();
        let mut cum = 0.0;
        let mut ks: f64 = 0.0;
        for &(d, v) in &w {
            let f = grad.volume_cdf(d);
            ks = ks.max((cum / sw - f).abs());
            cum += v;
            ks = ks.max((cum / sw - f).abs());
        }
        (ks, sw * sw / sw2)
    }

    // The KS bound. Under H0 the weighted empirical CDF is a self-normalised
    // importance-weighted estimate of F_V; Kish's effective sample size
    // N_eff = (Σw)²/Σw² is the number of equally weighted samples with the
    // same variance, so sqrt(N_eff)·D is approximately Kolmogorov-distributed
    // and 1.63 is its 1 % critical value. Kish's N_eff ignores that the heavy
    // weights sit at the large sizes, so the real spread is a little wider:
    // over 200 seeds of the range and table cases below, sqrt(N_eff)·D had a
    // median of 0.9, a 95th percentile of 1.5 and a 99th of 1.8 (Kolmogorov:
    // 0.83, 1.36, 1.63), i.e. 1.63 is about the 3 % level. The seeds are
    // fixed, so the tests are deterministic; the bound says how tight
    // "matches" is, and is ~20 times smaller than the error of the classic
    // mistake of sampling by number instead of by volume (D ≈ 0.32).
    const KS_1PCT: f64 = 1.63;

    #[test]
    fn uniform_set_has_exact_volume_and_one_size() {
        let g = Gradation::Uniform { diameter: 0.008 };
        let s = sample_diameters(&g, VS, 1).unwrap();
        let n = (VS / sphere_volume(0.008)).round() as usize;
        assert_eq!(s.diameters.len(), n);
        assert!((total_volume(&s.diameters) / VS - 1.0).abs() < 1e-12);
        assert!((s.scale_factor - 1.0).abs() < 0.01);
        assert!(s.diameters.iter().all(|&d| d == s.diameters[0]));
    }

    #[test]
    fn mixture_fractions_and_d50_are_as_requested() {
        for (fr, d50) in [([0.9, 0.1], 0.004), ([0.4, 0.6], 0.012)] {
            let g = Gradation::Mixture {
                diameters: vec![0.012, 0.004],
                volume_fractions: vec![fr[1], fr[0]],
            };
            assert_eq!(g.volume_quantile(0.5), d50);
            let s = sample_diameters(&g, VS, 7).unwrap();
            assert!((total_volume(&s.diameters) / VS - 1.0).abs() < 1e-12);
            assert!((s.scale_factor - 1.0).abs() < 0.01);
            let small = s.diameters.iter().filter(|&&d| d < 0.008).count();
            let big = s.diameters.len() - small;
            assert_eq!(small, (fr[0] * VS / sphere_volume(0.004)).round() as usize);
            assert_eq!(big, (fr[1] * VS / sphere_volume(0.012)).round() as usize);
            let v_small: f64 = s
                .diameters
                .iter()
                .filter(|&&d| d < 0.008)
                .map(|&d| sphere_volume(d))
                .sum();
            // One 12 mm grain is 0.6 % of VS: the fractions hold to rounding.
            assert!((v_small / VS - fr[0]).abs() < 0.005);
            // D50 of the sampled set (smallest size whose cumulative volume
            // reaches 50 %) is the requested one, up to the common factor.
            let mut sorted = s.diameters.clone();
            sorted.sort_by(f64::total_cmp);
            let mut cum = 0.0;
            let d50_sample = sorted
                .iter()
                .find(|&&d| {
                    cum += sphere_volume(d);
                    cum >= 0.5 * VS
                })
                .copied()
                .unwrap();
            assert!((d50_sample / s.scale_factor - d50).abs() < 1e-15);
        }
    }

    #[test]
    fn mixture_keeps_one_grain_of_a_tiny_fraction() {
        let g = Gradation::Mixture {
            diameters: vec![0.004, 0.030],
            volume_fractions: vec![0.999, 0.001],
        };
        let s = sample_diameters(&g, VS, 3).unwrap();
        assert_eq!(s.diameters.iter().filter(|&&d| d > 0.01).count(), 1);
    }

    #[test]
    fn range_volume_cdf_matches_within_ks_bound() {
        let g = Gradation::Range {
            min: 0.002,
            max: 0.006,
        };
        let s = sample_diameters(&g, VS, 11).unwrap();
        assert!((total_volume(&s.diameters) / VS - 1.0).abs() < 1e-12);
        assert!((s.scale_factor - 1.0).abs() < 0.01);
        let expected = g.expected_count(VS);
        let n = s.diameters.len() as f64;
        assert!(
            (n / expected - 1.0).abs() < 0.05,
            "n = {n}, expected {expected}"
        );
        let (ks, n_eff) = weighted_ks(&s.diameters, &g);
        assert!(ks < KS_1PCT / n_eff.sqrt(), "ks = {ks}, n_eff = {n_eff}");
        // Sampling by number uniformly (a classic mistake) would fail badly.
        assert!(KS_1PCT / n_eff.sqrt() < 0.02);
    }

    #[test]
    fn table_volume_cdf_matches_within_ks_bound() {
        let g = Gradation::Table {
            sieve: vec![0.002, 0.004, 0.005, 0.008, 0.010],
            passing_percent: vec![0.0, 20.0, 20.0, 70.0, 100.0],
        };
        g.validate().unwrap();
        let s = sample_diameters(&g, VS, 5).unwrap();
        assert!((total_volume(&s.diameters) / VS - 1.0).abs() < 1e-12);
        assert!((s.scale_factor - 1.0).abs() < 0.01);
        let n = s.diameters.len() as f64;
        assert!((n / g.expected_count(VS) - 1.0).abs() < 0.05);
        // Nothing inside the flat interval 4–5 mm (up to the common factor).
        let f = s.scale_factor;
        assert!(!s
            .diameters
            .iter()
            .any(|&d| d > 0.004 * f * 1.0001 && d < 0.005 * f * 0.9999));
        let (ks, n_eff) = weighted_ks(&s.diameters, &g);
        assert!(ks < KS_1PCT / n_eff.sqrt(), "ks = {ks}, n_eff = {n_eff}");
    }

    #[test]
    fn table_interpolates_in_log_size() {
        let g = Gradation::Table {
            sieve: vec![0.001, 0.004],
            passing_percent: vec![0.0, 100.0],
        };
        assert!((g.volume_cdf(0.002) - 0.5).abs() < 1e-12);
        assert!((g.volume_quantile(0.5) - 0.002).abs() < 1e-15);
        assert_eq!(g.d_min(), 0.001);
        assert_eq!(g.d_max(), 0.004);
        let g = Gradation::Table {
            sieve: vec![0.001, 0.002, 0.004, 0.008],
            passing_percent: vec![0.0, 0.0, 100.0, 100.0],
        };
        assert_eq!(g.d_min(), 0.002);
        assert_eq!(g.d_max(), 0.004);
    }

    #[test]
    fn quantile_inverts_cdf() {
        let grads = [
            Gradation::Range {
                min: 0.006,
                max: 0.012,
            },
            Gradation::Table {
                sieve: vec![0.001, 0.003, 0.009],
                passing_percent: vec![0.0, 30.0, 100.0],
            },
        ];
        for g in &grads {
            for i in 1..20 {
                let p = i as f64 / 20.0;
                assert!((g.volume_cdf(g.volume_quantile(p)) - p).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn same_seed_same_set_other_seed_same_statistics() {
        let g = Gradation::Range {
            min: 0.006,
            max: 0.012,
        };
        let a = sample_diameters(&g, VS, 42).unwrap();
        let b = sample_diameters(&g, VS, 42).unwrap();
        let c = sample_diameters(&g, VS, 43).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.diameters, c.diameters);
        let d50 = |d: &[f64]| {
            crate::specimen::stats::GradingStats::from_diameters(d)
                .unwrap()
                .d50
        };
        let (da, dc) = (d50(&a.diameters), d50(&c.diameters));
        assert!((da / dc - 1.0).abs() < 0.03, "{da} vs {dc}");
        assert!((da / g.volume_quantile(0.5) - 1.0).abs() < 0.03);
    }

    #[test]
    fn order_is_mixed() {
        let g = Gradation::Mixture {
            diameters: vec![0.004, 0.012],
            volume_fractions: vec![0.5, 0.5],
        };
        let s = sample_diameters(&g, VS, 9).unwrap();
        let n = s.diameters.len();
        let big_first_half = s.diameters[..n / 2].iter().filter(|&&d| d > 0.008).count();
        let big_total = s.diameters.iter().filter(|&&d| d > 0.008).count();
        // Sorted order would put all (or none) in one half.
        assert!(big_first_half > big_total / 4 && big_first_half < 3 * big_total / 4);
    }

    fn err_text(g: Gradation) -> String {
        g.validate().unwrap_err().to_string()
    }

    #[test]
    fn validation_errors_name_the_field_value_and_rule() {
        let e = err_text(Gradation::Uniform { diameter: -0.001 });
        assert!(e.contains("gradation diameter = -1 mm"), "{e}");
        let e = err_text(Gradation::Uniform { diameter: f64::NAN });
        assert!(
            e.contains("gradation diameter") && e.contains("positive and finite"),
            "{e}"
        );
        let e = err_text(Gradation::Range {
            min: 0.0,
            max: 0.01,
        });
        assert!(e.contains("gradation min = 0 mm"), "{e}");
        let e = err_text(Gradation::Range {
            min: 0.01,
            max: f64::INFINITY,
        });
        assert!(e.contains("gradation max = inf mm"), "{e}");
        let e = err_text(Gradation::Range {
            min: 0.012,
            max: 0.006,
        });
        assert!(e.contains("min = 12 mm") && e.contains("max = 6 mm"), "{e}");
        let e = err_text(Gradation::Mixture {
            diameters: vec![0.004, 0.012],
            volume_fractions: vec![1.0],
        });
        assert!(
            e.contains("gradation volume_fractions") && e.contains("gradation diameters"),
            "{e}"
        );
        let e = err_text(Gradation::Mixture {
            diameters: vec![0.004, 0.012],
            volume_fractions: vec![0.9, 0.2],
        });
        assert!(e.contains("gradation volume_fractions sum to 1.1"), "{e}");
        let e = err_text(Gradation::Mixture {
            diameters: vec![0.004, 0.012],
            volume_fractions: vec![1.1, -0.1],
        });
        assert!(e.contains("volume_fractions[1] = -0.1"), "{e}");
        let e = err_text(Gradation::Mixture {
            diameters: vec![0.004, -0.012],
            volume_fractions: vec![0.5, 0.5],
        });
        assert!(e.contains("gradation diameters[1] = -12 mm"), "{e}");
        let e = err_text(Gradation::Mixture {
            diameters: vec![],
            volume_fractions: vec![],
        });
        assert!(e.contains("gradation diameters has 0 entries"), "{e}");
        let e = err_text(Gradation::Table {
            sieve: vec![0.002, 0.002],
            passing_percent: vec![0.0, 100.0],
        });
        assert!(e.contains("gradation sieve[1] = 2 mm"), "{e}");
        let e = err_text(Gradation::Table {
            sieve: vec![0.002, 0.004, 0.008],
            passing_percent: vec![0.0, 60.0, 50.0],
        });
        assert!(e.contains("gradation passing_percent[2] = 50"), "{e}");
        let e = err_text(Gradation::Table {
            sieve: vec![0.002, 0.004],
            passing_percent: vec![10.0, 100.0],
        });
        assert!(
            e.contains("passing_percent[0] = 10") && e.contains("start at 0 %"),
            "{e}"
        );
        let e = err_text(Gradation::Table {
            sieve: vec![0.002, 0.004],
            passing_percent: vec![0.0, 90.0],
        });
        assert!(
            e.contains("passing_percent[1] = 90") && e.contains("end at 100 %"),
            "{e}"
        );
        let e = err_text(Gradation::Table {
            sieve: vec![0.002, 0.004],
            passing_percent: vec![0.0, 120.0],
        });
        assert!(e.contains("passing_percent[1] = 120"), "{e}");
        let e = err_text(Gradation::Table {
            sieve: vec![0.002, 0.004, 0.006],
            passing_percent: vec![0.0, 100.0],
        });
        assert!(
            e.contains("passing_percent has 2 entries") && e.contains("gradation sieve has 3"),
            "{e}"
        );
        let e = err_text(Gradation::Table {
            sieve: vec![0.002],
            passing_percent: vec![100.0],
        });
        assert!(e.contains("gradation sieve has 1 entries"), "{e}");
    }

    #[test]
    fn bad_solid_volume_and_huge_sets_are_errors() {
        let g = Gradation::Uniform { diameter: 0.008 };
        assert!(matches!(
            sample_diameters(&g, -1.0, 1),
            Err(SampleError::BadSolidVolume { .. })
        ));
        let g = Gradation::Uniform { diameter: 1e-6 };
        assert!(matches!(
            sample_diameters(&g, VS, 1),
            Err(SampleError::TooManyParticles { .. })
        ));
    }

    #[test]
    fn serde_round_trip_uses_kind_tag() {
        let g = Gradation::Range {
            min: 0.006,
            max: 0.012,
        };
        let j = serde_json::to_string(&g).unwrap();
        assert!(j.contains("\"kind\":\"range\""), "{j}");
        let back: Gradation = serde_json::from_str(&j).unwrap();
        assert_eq!(back, g);
    }
}
