//! Bulging of the membrane during shear: the radial profile along the height
//! (per ring of balls: mean height, mean inner radius, from
//! [`triax_core::membrane::InstalledMembrane::radial_profile`]) recorded at
//! every snapshot, written as `plots/bulging.csv` and plotted as
//! `plots/bulging.png/.svg` (radial expansion r − R against height, one
//! curve per snapshot). Kept in the run state, so a resumed test keeps the
//! profiles recorded before its checkpoint.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};
use triax_core::triaxial::Triaxial;

use triax_post::plot::{line_plot, LegendPosition, PlotOptions, Series};
use triax_post::vtk::write_atomically;

/// One recorded profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Snapshot number (0: start of shear).
    pub snapshot: usize,
    /// Step of the record.
    pub step: u64,
    /// Axial strain ε1 = ln(H0/H) then.
    pub axial_strain: f64,
    /// Per ring, bottom first: (height z (m), mean inner radius (m)).
    pub rings: Vec<(f64, f64)>,
}

/// The profiles of one test.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Bulging {
    /// As-built specimen radius R (m).
    pub radius: f64,
    /// In the order recorded.
    pub profiles: Vec<Profile>,
}

impl Bulging {
    /// Records the current profile as snapshot `k` (replacing an earlier
    /// record of the same snapshot, as after a resume). No-op without a membrane.
    pub fn record(&mut self, t: &Triaxial, k: usize) {
        let Some(m) = &t.membrane else { return };
        let axial_strain = t
            .reference
            .as_ref()
            .map_or(0.0, |r| (r.height / t.height()).ln());
        self.radius = 0.5 * t.spec.diameter;
        self.profiles.retain(|p| p.snapshot != k);
        self.profiles.push(Profile {
            snapshot: k,
            step: t.world.step,
            axial_strain,
            rings: m.radial_profile(&t.world),
        });
    }

    /// The last profile's largest radial expansion (m) and the height (m)
    /// where it is.
    pub fn max_expansion(&self) -> Option<(f64, f64)> {
        let p = self.profiles.last()?;
        p.rings
            .iter()
            .map(|&(z, r)| (r - self.radius, z))
            .filter(|v| v.0.is_finite())
            .max_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// The largest growth of a ring's mean radius from the first profile
    /// (the start of shear) to the last (m): the bulging due to shear alone.
    pub fn max_expansion_since_first(&self) -> Option<f64> {
        let (first, last) = (self.profiles.first()?, self.profiles.last()?);
        if first.rings.len() != last.rings.len() || self.profiles.len() < 2 {
            return None;
        }
        first
            .rings
            .iter()
            .zip(&last.rings)
            .map(|(a, b)| b.1 - a.1)
            .filter(|v| v.is_finite())
            .max_by(f64::total_cmp)
    }

    /// `bulging.csv`: one row per ring and snapshot.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "snapshot,step,axial_strain,ring,height_mm,inner_radius_mm,radial_expansion_mm\n",
        );
        for p in &self.profiles {
            for (i, &(z, r)) in p.rings.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{},{},{:.6e},{i},{:.6},{:.6},{:.6}",
                    p.snapshot,
                    p.step,
                    p.axial_strain,
                    z * 1e3,
                    r * 1e3,
                    (r - self.radius) * 1e3
                );
            }
        }
        s
    }

    /// Writes `dir/bulging.csv` (atomically: it is rewritten at every snapshot).
    pub fn write_csv(&self, dir: &Path) -> Result<()> {
        if self.profiles.is_empty() {
            return Ok(());
        }
        std::fs::create_dir_all(dir)?;
        write_atomically(&dir.join("bulging.csv"), self.csv().as_bytes())?;
        Ok(())
    }

    /// Writes `dir/bulging.png` and `.svg`.
    pub fn write_plot(&self, dir: &Path) -> Result<()> {
        if self.profiles.is_empty() {
            return Ok(());
        }
        let series: Vec<Series> = self
            .profiles
            .iter()
            .map(|p| {
                Series::line(
                    format!("ε1 = {:.2}%", 100.0 * p.axial_strain),
                    p.rings
                        .iter()
                        .map(|&(z, r)| ((r - self.radius) * 1e3, z * 1e3))
                        .collect(),
                )
            })
            .collect();
        line_plot(
            &dir.join("bulging"),
            "Membrane radial profile",
            "Radial expansion r − R (mm)",
            "Height z (mm)",
            &series,
            PlotOptions {
                width: 800,
                height: 900,
                legend: LegendPosition::Auto,
                sequential: true,
                ..PlotOptions::default()
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bulging() -> Bulging {
        Bulging {
            radius: 0.02,
            profiles: vec![
                Profile {
                    snapshot: 0,
                    step: 10,
                    axial_strain: 0.0,
                    rings: vec![(0.0, 0.02), (0.04, 0.02), (0.08, 0.02)],
                },
                Profile {
                    snapshot: 1,
                    step: 20,
                    axial_strain: 0.02,
                    rings: vec![(0.001, 0.02), (0.04, 0.0215), (0.079, 0.0201)],
                },
            ],
        }
    }

    #[test]
    fn max_expansion_is_the_last_profiles_bulge() {
        let (e, z) = bulging().max_expansion().unwrap();
        assert!((e - 0.0015).abs() < 1e-12 && z == 0.04, "{e} {z}");
        assert_eq!(Bulging::default().max_expansion(), None);
        let since = bulging().max_expansion_since_first().unwrap();
        assert!((since - 0.0015).abs() < 1e-12, "{since}");
    }

    #[test]
    fn csv_and_plot() {
        let b = bulging();
        let csv = b.csv();
        assert_eq!(csv.lines().count(), 7);
        assert!(
            csv.lines()
                .nth(5)
                .unwrap()
                .starts_with("1,20,2.000000e-2,1,40.000000,21.500000,1.500000"),
            "{csv}"
        );
        let dir = std::env::temp_dir().join(format!("triax-bulging-{}", std::process::id()));
        b.write_csv(&dir).unwrap();
        b.write_plot(&dir).unwrap();
        for f in ["bulging.csv", "bulging.png", "bulging.svg"] {
            assert!(dir.join(f).exists(), "{f}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
