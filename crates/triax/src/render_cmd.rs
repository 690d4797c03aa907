//! `triax render DIR`: a picture of one VTK snapshot of a finished (or still
//! running) test, read back from `DIR/vtk/` (SPEC §5.6, §8).

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use triax_post::frame::Frame;
use triax_post::pictures::{self, FieldChoice, Picture};
use triax_post::render::View;

/// Arguments of `triax render`.
#[derive(Debug, Clone)]
pub struct RenderArgs {
    /// The test's output folder.
    pub dir: PathBuf,
    /// Snapshot number (`None`: the last one written).
    pub snapshot: Option<usize>,
    /// Field name (`None`: shear_strain in a section, radial_expansion outside).
    pub field: Option<String>,
    /// Section or outside.
    pub view: View,
    /// Output PNG (`None`: DIR/plots/render-VIEW-FIELD-K.png).
    pub output: Option<PathBuf>,
    /// Turn of the scene about the axis (degrees).
    pub azimuth_deg: f64,
    /// Image width (px).
    pub width_px: u32,
    /// Leave out the force chains.
    pub no_chains: bool,
}

/// The snapshot numbers present in a `vtk/` folder (files `grains_K.vtu`), ascending.
pub fn snapshot_numbers(vtk: &Path) -> Result<Vec<usize>> {
    let mut ks: Vec<usize> = std::fs::read_dir(vtk)?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            name.strip_prefix("grains_")?
                .strip_suffix(".vtu")?
                .parse()
                .ok()
        })
        .collect();
    ks.sort_unstable();
    Ok(ks)
}

fn list(ks: &[usize]) -> String {
    ks.iter()
        .map(|k| k.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The narrowest picture `triax render` draws, pixels.
pub const MIN_WIDTH_PX: u32 = 100;
/// The widest: a picture of the 1:2 specimen this wide is a 4096 x 8192
/// RGB image, about 100 MB in memory.
pub const MAX_WIDTH_PX: u32 = 4096;

/// `triax render`; returns the file written.
pub fn command(a: &RenderArgs) -> Result<PathBuf> {
    if !a.dir.is_dir() {
        bail!("no run folder {}", a.dir.display());
    }
    if !(MIN_WIDTH_PX..=MAX_WIDTH_PX).contains(&a.width_px) {
        bail!(
            "--width = {}: allowed {MIN_WIDTH_PX} to {MAX_WIDTH_PX} pixels",
            a.width_px
        );
    }
    if !a.azimuth_deg.is_finite() {
        bail!(
            "--azimuth = {}: allowed a finite angle in degrees",
            a.azimuth_deg
        );
    }
    let vtk = a.dir.join("vtk");
    if !vtk.is_dir() {
        bail!(
            "{} has no vtk/ folder: it is not a test folder, or the test was run with run.snapshots = 0",
            a.dir.display()
        );
    }
    let ks = snapshot_numbers(&vtk)?;
    let Some(&last) = ks.last() else {
        bail!(
            "no snapshot in {} yet (the first one is written at the start of shear)",
            vtk.display()
        );
    };
    let k = match a.snapshot {
        Some(k) if !ks.contains(&k) => bail!(
            "no snapshot {k} in {}; the snapshots there are {}",
            vtk.display(),
            list(&ks)
        ),
        Some(k) => k,
        None => last,
    };
    let frame = Frame::read(&vtk, k)?;
    let name = a.field.clone().unwrap_or_else(|| {
        match a.view {
            View::Section => "shear_strain",
            View::Outside => "radial_expansion",
        }
        .to_string()
    });
    let mut sets = vec![&frame.grains];
    if a.view == View::Outside {
        if let Some(m) = &frame.membrane {
            sets.push(&m.vertices);
        }
    }
    let Some(field) = FieldChoice::find(&name, &sets) else {
        let mut names: Vec<String> = Vec::new();
        for s in &sets {
            for (n, arr) in &s.arrays {
                if !names.contains(n) {
                    names.push(n.clone());
                }
                if let triax_post::frame::Array::Vector(_) = arr {
                    for c in ["x", "y", "z"] {
                        let nc = format!("{n}_{c}");
                        if !names.contains(&nc) {
                            names.push(nc);
                        }
                    }
                }
            }
        }
        let whose = if a.view == View::Outside {
            "grains or membrane"
        } else {
            "grains"
        };
        bail!(
            "no field `{name}` on the {whose} of snapshot {k}; the fields there are {}",
            names.join(", ")
        );
    };
    let out = a.output.clone().unwrap_or_else(|| {
        let view = match a.view {
            View::Section => "section",
            View::Outside => "outside",
        };
        a.dir
            .join("plots")
            .join(format!("render-{view}-{name}-{k}.png"))
    });
    pictures::save(
        &frame,
        &Picture {
            view: a.view,
            field,
            azimuth_deg: a.azimuth_deg,
            // Chains run through the specimen: only a section shows them.
            chains: !a.no_chains && a.view == View::Section,
            width_px: a.width_px,
            band: None,
        },
        &out,
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::snapshot::write_frame;
    use triax_post::frame::{Array, PointSet, Surface};

    /// A synthetic run folder: a small column of grains in a ring of
    /// membrane balls, snapshots 0 and 3, with a field that grows with z.
    fn synthetic_run(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("triax-render-cmd-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let vtk = dir.join("vtk");
        std::fs::create_dir_all(&vtk).unwrap();
        let mut points = Vec::new();
        for iz in 0..10 {
            for ix in -2..=2 {
                for iy in -2..=2 {
                    points.push([
                        f64::from(ix) * 0.004,
                        f64::from(iy) * 0.004,
                        0.002 + f64::from(iz) * 0.004,
                    ]);
                }
            }
        }
        let n = points.len();
        let strain: Vec<f64> = points.iter().map(|p| p[2]).collect();
        let grains = PointSet {
            arrays: vec![
                ("id".into(), Array::Id((0..n as u32).collect())),
                ("radius".into(), Array::Scalar(vec![0.002; n])),
                ("shear_strain".into(), Array::Scalar(strain)),
                (
                    "displacement".into(),
                    Array::Vector(vec![[0.0, 0.0, -1e-4]; n]),
                ),
            ],
            points,
        };
        let mut verts = Vec::new();
        let per_ring = 24;
        for ring in 0..3 {
            for k in 0..per_ring {
                let a = std::f64::consts::TAU * f64::from(k) / f64::from(per_ring);
                verts.push([0.013 * a.cos(), 0.013 * a.sin(), 0.02 * f64::from(ring)]);
            }
        }
        let nv = verts.len();
        let mut triangles = Vec::new();
        for ring in 0..2u32 {
            for k in 0..per_ring {
                let a = ring * per_ring + k;
                let b = ring * per_ring + (k + 1) % per_ring;
                triangles.push([a, b, a + per_ring]);
                triangles.push([b, b + per_ring, a + per_ring]);
            }
        }
        let membrane = Surface {
            vertices: PointSet {
                arrays: vec![
                    ("radius".into(), Array::Scalar(vec![0.001; nv])),
                    (
                        "radial_expansion".into(),
                        Array::Scalar((0..nv).map(|i| i as f64 * 1e-5).collect()),
                    ),
                ],
                points: verts,
            },
            triangles,
        };
        let frame = Frame {
            grains,
            membrane: Some(membrane),
            chains: vec![([0, 1], 2.0), ([1, 2], 1.0), ([12, 37], 3.0)],
        };
        for k in [0, 3] {
            write_frame(&vtk, k, &frame).unwrap();
        }
        dir
    }

    fn args(dir: &Path) -> RenderArgs {
        RenderArgs {
            dir: dir.to_path_buf(),
            snapshot: None,
            field: None,
            view: View::Section,
            output: None,
            azimuth_deg: 0.0,
            width_px: 500,
            no_chains: false,
        }
    }

    fn png_size(path: &Path) -> (u32, u32) {
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let info = decoder.read_info().unwrap();
        (info.info().width, info.info().height)
    }

    #[test]
    fn frame_round_trips_through_the_vtk_files() {
        let dir = synthetic_run("roundtrip");
        let back = Frame::read(&dir.join("vtk"), 3).unwrap();
        assert_eq!(back.grains.points.len(), 250);
        assert_eq!(
            back.chains,
            vec![([0, 1], 2.0), ([1, 2], 1.0), ([12, 37], 3.0)]
        );
        let m = back.membrane.unwrap();
        assert_eq!(m.triangles.len(), 96);
        assert_eq!(m.vertices.points.len(), 72);
        assert_eq!(snapshot_numbers(&dir.join("vtk")).unwrap(), vec![0, 3]);
    }

    #[test]
    fn renders_the_last_snapshot_by_default() {
        let dir = synthetic_run("default");
        let out = command(&args(&dir)).unwrap();
        assert_eq!(out, dir.join("plots/render-section-shear_strain-3.png"));
        let (w, h) = png_size(&out);
        assert_eq!(w, 500);
        // The column is twice as tall as wide: the picture is taller than wide.
        assert!(h > w, "{w} x {h}");

        let mut a = args(&dir);
        a.view = View::Outside;
        a.snapshot = Some(0);
        a.field = Some("displacement_z".into());
        a.output = Some(dir.join("out.png"));
        assert_eq!(command(&a).unwrap(), dir.join("out.png"));
        assert_eq!(png_size(&dir.join("out.png")).0, 500);
        a.field = None;
        a.output = None;
        let out = command(&a).unwrap();
        assert!(out.ends_with("plots/render-outside-radial_expansion-0.png"));
    }

    #[test]
    fn errors_name_what_exists() {
        let dir = synthetic_run("errors");
        let msg = |a: &RenderArgs| format!("{:#}", command(a).unwrap_err());
        let mut a = args(&dir);
        a.snapshot = Some(7);
        let m = msg(&a);
        assert!(m.contains("no snapshot 7") && m.contains("0, 3"), "{m}");
        let mut a = args(&dir);
        a.field = Some("temperature".into());
        let m = msg(&a);
        assert!(
            m.contains("temperature") && m.contains("shear_strain") && m.contains("displacement_z"),
            "{m}"
        );
        // The membrane's fields are not offered in a section.
        assert!(!m.contains("radial_expansion"), "{m}");
        let a = args(&dir.join("nowhere"));
        assert!(msg(&a).contains("no run folder"));
        let empty = dir.join("empty");
        std::fs::create_dir_all(empty.join("vtk")).unwrap();
        assert!(msg(&args(&empty)).contains("no snapshot in"));
        assert!(msg(&args(&dir.join("vtk"))).contains("no vtk/ folder"));
    }
}
