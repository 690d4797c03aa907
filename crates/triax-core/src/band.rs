//! Automatic detection of a shear band from a per-grain strain field.
//!
//! The band is the plane across which the strain profile is sharpest. For a
//! trial unit normal n (dip δ from the vertical axis = inclination of the
//! plane to the horizontal, azimuth α), every grain is projected on the
//! normal, s = n·(x − c), and the strain is binned along s (bins of half a
//! d50, linear "cloud-in-cell" weights so that the score varies smoothly with
//! n). The score is the between-bin sum of squares of the strain, corrected
//! for the number of bins (ω²-type: BSS − (B − 1)·WSS/(N − B)). A
//! misaligned plane mixes band and non-band grains in the same bins and
//! scores lower, whatever the band thickness, so the score peaks at the
//! band's orientation. Orientations are scanned on a 2°×3° grid over dip
//! 0–90° and azimuth 0–360°, then refined twice on finer local grids.
//!
//! Across the chosen plane, the strain profile gives the band: its peak, its
//! background (median strain of the grains farther than one thickness from
//! the band centre), and its thickness, the full width at half maximum
//! between background and peak. The result is [`BandResult::None`] when
//!
//! - the contrast (band mean − background) / background is below
//!   [`BandOptions::min_contrast`]: no localisation (homogeneous or
//!   barrelling deformation);
//! - the half-maximum region is wider than [`BandOptions::max_thickness_fraction`]
//!   of the specimen extent along the normal: diffuse, not a band;
//! - after removing the grains of the first band, the remainder holds a
//!   second band of another orientation whose contrast is at least
//!   [`BandOptions::conjugate_ratio`] of the first: two conjugate bands, no
//!   single band to report.

use glam::DVec3;

/// Tuning of [`detect_band`]; [`Default`] gives the documented values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandOptions {
    /// Minimum (band mean − background) / background for a band (default
    /// 1.0: the band strains at least twice as much as the rest).
    pub min_contrast: f64,
    /// A second band, found after masking the first, whose contrast is at
    /// least this fraction of the first's makes the result "two conjugate
    /// bands" (default 0.6).
    pub conjugate_ratio: f64,
    /// Largest thickness of a band as a fraction of the specimen extent
    /// along the band normal (default 0.4); wider is diffuse deformation.
    pub max_thickness_fraction: f64,
    /// Width of the profile bins, in d50 (default 0.5).
    pub bin_width_d50: f64,
}

impl Default for BandOptions {
    fn default() -> Self {
        BandOptions {
            min_contrast: 1.0,
            conjugate_ratio: 0.6,
            max_thickness_fraction: 0.4,
            bin_width_d50: 0.5,
        }
    }
}

/// What [`detect_band`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum BandResult {
    /// One shear band.
    Band {
        /// Inclination of the band plane to the horizontal (degrees, 0–90),
        /// to compare with the Mohr–Coulomb 45° + φ/2 ([`coulomb_angle_deg`]).
        angle_deg: f64,
        /// Azimuth of the band normal's horizontal projection, from +x
        /// towards +y (degrees, 0–360): the direction the band dips towards
        /// is the opposite one.
        azimuth_deg: f64,
        /// Thickness: full width at half maximum of the strain profile
        /// across the plane (m).
        thickness_m: f64,
        /// The thickness in d50.
        thickness_d50: f64,
        /// A point on the band's mid-plane (m), the one nearest the axis
        /// centre at mid-height.
        point: DVec3,
        /// Unit normal of the band plane, pointing upwards (n_z ≥ 0).
        normal: DVec3,
        /// (band mean − background) / background of the strain.
        contrast: f64,
        /// Mean strain inside the band (within half a thickness of its
        /// mid-plane).
        band_strain: f64,
        /// Background strain: the median outside the band.
        background_strain: f64,
    },
    /// No single band.
    None {
        /// Why: homogeneous, diffuse, conjugate bands, or too few grains.
        reason: String,
    },
}

/// Mohr–Coulomb inclination of a shear band to the horizontal in triaxial
/// compression (σ1 vertical, acting on the horizontal plane): 45° + φ/2, in
/// degrees, for the friction angle φ in degrees.
pub fn coulomb_angle_deg(friction_angle_deg: f64) -> f64 {
    45.0 + 0.5 * friction_angle_deg
}

/// One bin of a strain profile across a plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileBin {
    /// Signed distance of the bin centre from the plane along its normal (m).
    pub s: f64,
    /// Mean strain of the bin (NaN when empty).
    pub mean: f64,
    /// Number of grains in the bin.
    pub count: u32,
}

/// The mean of `strain` in slabs of width `bin_width` parallel to the plane
/// through `point` with unit `normal`, covering all grains (NaN strains
/// skipped): for plots of the band.
pub fn strain_profile(
    pos: &[DVec3],
    strain: &[f64],
    point: DVec3,
    normal: DVec3,
    bin_width: f64,
) -> Vec<ProfileBin> {
    let n = normal.normalize_or_zero();
    let s: Vec<(f64, f64)> = pos
        .iter()
        .zip(strain)
        .filter(|(p, e)| p.is_finite() && e.is_finite())
        .map(|(&p, &e)| (n.dot(p - point), e))
        .collect();
    if s.is_empty() || bin_width.is_nan() || bin_width <= 0.0 {
        return Vec::new();
    }
    let lo = s.iter().map(|v| v.0).fold(f64::INFINITY, f64::min);
    let hi = s.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max);
    let first = (lo / bin_width).floor() as i64;
    let nb = ((hi / bin_width).floor() as i64 - first + 1) as usize;
    let mut sum = vec![0.0; nb];
    let mut count = vec![0u32; nb];
    for &(si, e) in &s {
        let k = (((si / bin_width).floor() as i64 - first) as usize).min(nb - 1);
        sum[k] += e;
        count[k] += 1;
    }
    (0..nb)
        .map(|k| ProfileBin {
            s: (first + k as i64) as f64 * bin_width + 0.5 * bin_width,
            mean: if count[k] > 0 {
                sum[k] / count[k] as f64
            } else {
                f64::NAN
            },
            count: count[k],
        })
        .collect()
}

/// Detects the shear band in a snapshot: grain centres `pos`, their shear
/// strain since the start of shear (e.g. [`crate::fields::GrainFields::shear_strain`],
/// NaN for grains without a defined strain), the median grain diameter `d50`
/// (m) and the specimen axis, vertical through `axis_centre` = (cx, cy).
/// See the module documentation for the method and when it answers
/// [`BandResult::None`].
pub fn detect_band(
    pos: &[DVec3],
    strain: &[f64],
    d50: f64,
    axis_centre: (f64, f64),
    opts: &BandOptions,
) -> BandResult {
    let grains: Vec<(DVec3, f64)> = pos
        .iter()
        .zip(strain)
        .filter(|(p, e)| p.is_finite() && e.is_finite())
        .map(|(&p, &e)| (p, e))
        .collect();
    if grains.len() < 50 {
        return none(format!(
            "too few grains with a defined strain ({})",
            grains.len()
        ));
    }
    if d50.is_nan() || d50 <= 0.0 {
        return none("d50 must be positive".into());
    }
    let z_mid = grains.iter().map(|g| g.0.z).sum::<f64>() / grains.len() as f64;
    let centre = DVec3::new(axis_centre.0, axis_centre.1, z_mid);
    let h = opts.bin_width_d50 * d50;
    let first = match find_band(&grains, centre, h, opts) {
        Ok(b) => b,
        Err(reason) => return none(reason),
    };
    if let Err(reason) = first.accept(opts) {
        return none(reason);
    }
    // Mask the first band (with half a thickness of margin on each side) and
    // look for a second one elsewhere.
    let rest: Vec<(DVec3, f64)> = grains
        .iter()
        .copied()
        .filter(|&(p, _)| (first.normal.dot(p - centre) - first.s0).abs() > first.thickness)
        .collect();
    if rest.len() >= 50 {
        if let Ok(second) = find_band(&rest, centre, h, opts) {
            let apart = first
                .normal
                .dot(second.normal)
                .abs()
                .min(1.0)
                .acos()
                .to_degrees();
            if second.accept(opts).is_ok()
                && apart > 15.0
                && second.contrast >= opts.conjugate_ratio * first.contrast
            {
                return none(format!(
                    "two conjugate bands of similar strength: {:.1}° (contrast {:.2}) and {:.1}° (contrast {:.2})",
                    first.angle_deg(),
                    first.contrast,
                    second.angle_deg(),
                    second.contrast
                ));
            }
        }
    }
    let azimuth = first.normal.y.atan2(first.normal.x).to_degrees();
    BandResult::Band {
        angle_deg: first.angle_deg(),
        azimuth_deg: if azimuth < 0.0 {
            azimuth + 360.0
        } else {
            azimuth
        },
        thickness_m: first.thickness,
        thickness_d50: first.thickness / d50,
        point: centre + first.normal * first.s0,
        normal: first.normal,
        contrast: first.contrast,
        band_strain: first.band_strain,
        background_strain: first.background,
    }
}

fn none(reason: String) -> BandResult {
    BandResult::None { reason }
}

/// A candidate band: plane orientation, offset and profile statistics.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    normal: DVec3,
    /// Offset of the band centre from the reference centre along the normal.
    s0: f64,
    thickness: f64,
    /// Extent of the grains along the normal (max s − min s).
    extent: f64,
    band_strain: f64,
    background: f64,
    contrast: f64,
}

impl Candidate {
    fn angle_deg(&self) -> f64 {
        self.normal.z.abs().min(1.0).acos().to_degrees()
    }

    fn accept(&self, opts: &BandOptions) -> Result<(), String> {
        if self.contrast.is_nan() || self.contrast < opts.min_contrast {
            return Err(format!(
                "no localisation: strain contrast {:.2} below {:.2} (homogeneous or barrelling deformation)",
                self.contrast, opts.min_contrast
            ));
        }
        if self.thickness > opts.max_thickness_fraction * self.extent {
            return Err(format!(
                "diffuse deformation: the high-strain zone ({:.3} m) spans more than {:.0}% of the specimen",
                self.thickness,
                100.0 * opts.max_thickness_fraction
            ));
        }
        Ok(())
    }
}

fn unit_normal(dip_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (d, a) = (dip_deg.to_radians(), azimuth_deg.to_radians());
    DVec3::new(d.sin() * a.cos(), d.sin() * a.sin(), d.cos())
}

/// Scans orientations, then measures the profile across the best one.
fn find_band(
    grains: &[(DVec3, f64)],
    centre: DVec3,
    h: f64,
    _opts: &BandOptions,
) -> Result<Candidate, String> {
    let rel: Vec<DVec3> = grains.iter().map(|g| g.0 - centre).collect();
    let e: Vec<f64> = grains.iter().map(|g| g.1).collect();
    let reach = rel.iter().map(|r| r.length()).fold(0.0, f64::max) + 2.0 * h;
    let mut scratch = Scratch::new(reach, h);
    let mut best = (f64::NEG_INFINITY, 0.0, 0.0);
    let consider = |dip: f64, az: f64, best: &mut (f64, f64, f64), scratch: &mut Scratch| {
        let score = scratch.score(&rel, &e, unit_normal(dip, az));
        if score > best.0 {
            *best = (score, dip, az);
        }
    };
    consider(0.0, 0.0, &mut best, &mut scratch);
    for i in 1..=45 {
        for j in 0..120 {
            consider(2.0 * i as f64, 3.0 * j as f64, &mut best, &mut scratch);
        }
    }
    for (span_dip, span_az, steps) in [(2.0, 3.0, 16), (0.25, 0.375, 10)] {
        let (_, d0, a0) = best;
        for i in -steps..=steps {
            for j in -steps..=steps {
                let dip = (d0 + span_dip * i as f64 / steps as f64).clamp(0.0, 90.0);
                let az = a0 + span_az * j as f64 / steps as f64;
                consider(dip, az, &mut best, &mut scratch);
            }
        }
    }
    let (_, dip, az) = best;
    let mut normal = unit_normal(dip, az);
    if normal.z < 0.0 {
        normal = -normal;
    }
    measure_profile(&rel, &e, normal, h)
}

/// Reusable bins of the orientation score.
struct Scratch {
    reach: f64,
    h: f64,
    weight: Vec<f64>,
    sum: Vec<f64>,
}

impl Scratch {
    fn new(reach: f64, h: f64) -> Self {
        let nb = (2.0 * reach / h).ceil() as usize + 2;
        Scratch {
            reach,
            h,
            weight: vec![0.0; nb],
            sum: vec![0.0; nb],
        }
    }

    /// Bin-count-corrected between-bin sum of squares of the strain along n.
    fn score(&mut self, rel: &[DVec3], e: &[f64], n: DVec3) -> f64 {
        self.weight.fill(0.0);
        self.sum.fill(0.0);
        let nb = self.weight.len();
        let (mut total, mut total_sq) = (0.0, 0.0);
        for (r, &ei) in rel.iter().zip(e) {
            let t = (n.dot(*r) + self.reach) / self.h;
            let k = (t.floor().max(0.0) as usize).min(nb - 2);
            let w = (t - k as f64).clamp(0.0, 1.0);
            self.weight[k] += 1.0 - w;
            self.sum[k] += (1.0 - w) * ei;
            self.weight[k + 1] += w;
            self.sum[k + 1] += w * ei;
            total += ei;
            total_sq += ei * ei;
        }
        let count = e.len() as f64;
        let mut between = 0.0;
        let mut bins = 0.0;
        for k in 0..nb {
            if self.weight[k] > 1e-9 {
                between += self.sum[k] * self.sum[k] / self.weight[k];
                bins += 1.0;
            }
        }
        let mean_sq = total * total / count;
        let bss = between - mean_sq;
        let wss = (total_sq - between).max(0.0);
        bss - (bins - 1.0) * wss / (count - bins).max(1.0)
    }
}

/// Peak, background and full width at half maximum of the strain profile
/// across the plane of unit normal `n` through the centre.
fn measure_profile(rel: &[DVec3], e: &[f64], n: DVec3, h: f64) -> Result<Candidate, String> {
    let s: Vec<f64> = rel.iter().map(|r| n.dot(*r)).collect();
    let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let nb = ((hi - lo) / h).floor() as usize + 1;
    let mut sum = vec![0.0; nb];
    let mut count = vec![0.0; nb];
    for (&si, &ei) in s.iter().zip(e) {
        let k = (((si - lo) / h) as usize).min(nb - 1);
        sum[k] += ei;
        count[k] += 1.0;
    }
    // Three-bin running mean; bins with under a fifth of the fullest bin's
    // grains (the specimen's ends along n) are left out.
    let full = count.iter().copied().fold(0.0, f64::max);
    let profile: Vec<Option<f64>> = (0..nb)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(nb - 1));
            let c: f64 = count[a..=b].iter().sum();
            (count[k] >= 0.2 * full && c > 0.0).then(|| sum[a..=b].iter().sum::<f64>() / c)
        })
        .collect();
    let centre_of = |k: f64| lo + (k + 0.5) * h;
    let (peak_k, peak) = profile
        .iter()
        .enumerate()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    if !peak.is_finite() {
        return Err("empty strain profile".into());
    }
    let mut sorted: Vec<f64> = e.to_vec();
    let mut background = median(&mut sorted);
    let mut width = (centre_of(peak_k as f64), centre_of(peak_k as f64));
    for _ in 0..4 {
        let half = 0.5 * (peak + background);
        width = half_width(&profile, peak_k, half, centre_of);
        let (t, s0) = (width.1 - width.0, 0.5 * (width.0 + width.1));
        let mut outside: Vec<f64> = s
            .iter()
            .zip(e)
            .filter(|(&si, _)| (si - s0).abs() > t.max(h))
            .map(|(_, &ei)| ei)
            .collect();
        if outside.is_empty() {
            break;
        }
        background = median(&mut outside);
    }
    let (t, s0) = (width.1 - width.0, 0.5 * (width.0 + width.1));
    let inside: Vec<f64> = s
        .iter()
        .zip(e)
        .filter(|(&si, _)| (si - s0).abs() <= 0.5 * t.max(h))
        .map(|(_, &ei)| ei)
        .collect();
    let band_strain = inside.iter().sum::<f64>() / inside.len().max(1) as f64;
    let contrast = if background > 0.0 {
        (band_strain - background) / background
    } else if band_strain > background {
        f64::INFINITY
    } else {
        0.0
    };
    Ok(Candidate {
        normal: n,
        s0,
        thickness: t,
        extent: hi - lo,
        band_strain,
        background,
        contrast,
    })
}

/// Where the profile crosses `half` on either side of the peak bin, by
/// linear interpolation between bin centres: (s_left, s_right).
fn half_width(
    profile: &[Option<f64>],
    peak_k: usize,
    half: f64,
    centre_of: impl Fn(f64) -> f64,
) -> (f64, f64) {
    let peak = profile[peak_k].unwrap_or(half);
    let walk = |step: isize| -> f64 {
        let mut k = peak_k as isize;
        let mut prev = peak;
        loop {
            let next = k + step;
            let v = if next < 0 || next as usize >= profile.len() {
                None
            } else {
                profile[next as usize]
            };
            match v {
                // Past the last populated bin: the edge of the data.
                None => return centre_of(k as f64),
                Some(v) if v < half => {
                    let f = if prev > v {
                        (prev - half) / (prev - v)
                    } else {
                        0.5
                    };
                    return centre_of(k as f64 + step as f64 * f);
                }
                Some(v) => {
                    prev = v;
                    k = next;
                }
            }
        }
    };
    (walk(-1), walk(1))
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_unstable_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::testing::cylinder_packing;
    use crate::fields::{GrainFields, DEFAULT_CUTOFF_FACTOR};
    use glam::DMat3;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    const D50: f64 = 0.004;
    const RADIUS: f64 = 0.035;
    const HEIGHT: f64 = 0.14;

    fn specimen(seed: u64) -> (Vec<DVec3>, Vec<f64>) {
        // Loose random sequential packing (~0.3 solid fraction), 70 x 140 mm.
        let (pos, rad) = cylinder_packing(seed, D50, RADIUS, HEIGHT, 5500);
        assert!(pos.len() > 4000, "only {} grains", pos.len());
        (pos, rad)
    }

    fn noise(rng: &mut Xoshiro256PlusPlus, amplitude: f64) -> DVec3 {
        DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ) * amplitude
    }

    /// Background axial compression (2 %, lateral bulging) plus a simple
    /// shear band of amount `gamma`, then uniform noise of 0.02 d50.
    fn sheared(
        pos: &[DVec3],
        seed: u64,
        dip_deg: f64,
        azimuth_deg: f64,
        thickness: f64,
        gamma: f64,
        through: DVec3,
    ) -> Vec<DVec3> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let n = unit_normal(dip_deg, azimuth_deg);
        let (d, a) = (dip_deg.to_radians(), azimuth_deg.to_radians());
        let along = DVec3::new(d.cos() * a.cos(), d.cos() * a.sin(), -d.sin());
        let bg = DMat3::from_diagonal(DVec3::new(1.006, 1.006, 0.98));
        pos.iter()
            .map(|&p| {
                let s = n.dot(p - through).clamp(-0.5 * thickness, 0.5 * thickness);
                bg * p + along * gamma * s + noise(&mut rng, 0.02 * D50)
            })
            .collect()
    }

    fn strain_of(pos: &[DVec3], rad: &[f64], cur: &[DVec3]) -> Vec<f64> {
        GrainFields::compute(pos, cur, rad, &[], &[], DEFAULT_CUTOFF_FACTOR).shear_strain()
    }

    fn check_band(seed: u64, dip: f64, azimuth: f64, thickness_d50: f64) {
        let (pos, rad) = specimen(seed);
        let through = DVec3::new(0.002, -0.001, 0.5 * HEIGHT + 0.003);
        let t = thickness_d50 * D50;
        let cur = sheared(&pos, seed + 1, dip, azimuth, t, 0.3, through);
        let strain = strain_of(&pos, &rad, &cur);
        let found = detect_band(&pos, &strain, D50, (0.0, 0.0), &BandOptions::default());
        match found {
            BandResult::Band {
                angle_deg,
                thickness_m,
                thickness_d50: td,
                point,
                normal,
                ..
            } => {
                eprintln!(
                    "dip {dip}: found {angle_deg:.2}°, thickness {:.2} d50 (true {thickness_d50})",
                    td
                );
                assert!((angle_deg - dip).abs() < 2.0, "angle {angle_deg} for {dip}");
                assert!(
                    (thickness_m - t).abs() < 0.2 * t,
                    "thickness {thickness_m} for {t}"
                );
                assert!((td - thickness_m / D50).abs() < 1e-12);
                // The reported plane passes through the band's mid-plane.
                let n_true = unit_normal(dip, azimuth);
                assert!(normal.dot(n_true).abs() > 2f64.to_radians().cos());
                assert!(n_true.dot(point - through).abs() < 0.25 * t);
            }
            BandResult::None { reason } => panic!("no band found for {dip}°: {reason}"),
        }
    }

    #[test]
    fn finds_a_50_degree_band() {
        check_band(11, 50.0, 30.0, 5.0);
    }

    #[test]
    fn finds_a_60_degree_band() {
        check_band(12, 60.0, 200.0, 5.0);
    }

    #[test]
    fn finds_a_65_degree_band() {
        check_band(13, 65.0, 310.0, 5.0);
    }

    #[test]
    fn finds_a_thick_band() {
        check_band(14, 58.0, 100.0, 8.0);
    }

    #[test]
    fn homogeneous_deformation_is_no_band() {
        let (pos, rad) = specimen(21);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(22);
        let f = DMat3::from_diagonal(DVec3::new(1.02, 1.02, 0.95));
        let cur: Vec<DVec3> = pos
            .iter()
            .map(|&p| f * p + noise(&mut rng, 0.02 * D50))
            .collect();
        let strain = strain_of(&pos, &rad, &cur);
        match detect_band(&pos, &strain, D50, (0.0, 0.0), &BandOptions::default()) {
            BandResult::None { reason } => eprintln!("homogeneous: {reason}"),
            other => panic!("homogeneous deformation reported as {other:?}"),
        }
    }

    #[test]
    fn conjugate_bands_are_no_single_band() {
        let (pos, rad) = specimen(31);
        let through = DVec3::new(0.0, 0.0, 0.5 * HEIGHT);
        let t = 5.0 * D50;
        let once = sheared(&pos, 32, 60.0, 0.0, t, 0.3, through);
        // The mirror band (azimuth 180°) on top: an X seen along y.
        let n = unit_normal(60.0, 180.0);
        let (d, a) = (60f64.to_radians(), 180f64.to_radians());
        let along = DVec3::new(d.cos() * a.cos(), d.cos() * a.sin(), -d.sin());
        let cur: Vec<DVec3> = pos
            .iter()
            .zip(&once)
            .map(|(&p, &c)| c + along * 0.3 * n.dot(p - through).clamp(-0.5 * t, 0.5 * t))
            .collect();
        let strain = strain_of(&pos, &rad, &cur);
        match detect_band(&pos, &strain, D50, (0.0, 0.0), &BandOptions::default()) {
            BandResult::None { reason } => {
                eprintln!("conjugate: {reason}");
                assert!(reason.contains("conjugate"), "{reason}");
            }
            other => panic!("two conjugate bands reported as {other:?}"),
        }
    }

    #[test]
    fn profile_bins_cover_all_grains() {
        let pos = vec![DVec3::ZERO, DVec3::Z, DVec3::Z * 2.0];
        let p = strain_profile(&pos, &[1.0, 2.0, f64::NAN], DVec3::ZERO, DVec3::Z, 0.5);
        assert_eq!(p.iter().map(|b| b.count).sum::<u32>(), 2);
        assert_eq!(coulomb_angle_deg(30.0), 60.0);
    }
}
