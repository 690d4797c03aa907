//! Pictures of a [`Frame`] (SPEC §5.6): a vertical section through the axis
//! with the grains coloured by a field and the force chains, and the outside
//! of the specimen with the membrane. The drawing itself is the software
//! renderer's ([`crate::render`]); this module chooses what goes in.
//!
//! - The scene can be turned about the axis (`azimuth_deg`) before it is
//!   drawn, so that the section plane contains the normal of a detected
//!   band: the band then shows at its true inclination.
//! - The section keeps the grains cut by the plane (centre within one median
//!   grain radius of it) and the membrane balls there.
//! - The colour bar spans the 1%–99% quantiles of the coloured values, so a
//!   few grains at the specimen's ends do not wash the map out.
//! - Lengths are shown in mm (D²min in mm²).

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use glam::DVec3;

use crate::frame::{Frame, PointSet};
use crate::render::raster::Rgb;
use crate::render::{quantile_range, render, Image, RenderOptions, Scene, View};

/// A field of a frame, chosen by name: an array's name (a vector's
/// magnitude), or `NAME_x`, `NAME_y`, `NAME_z` for a vector's component.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldChoice {
    /// The array's name.
    pub array: String,
    /// Component of a vector array, 0–2; `None`: the value or the magnitude.
    pub component: Option<usize>,
}

impl FieldChoice {
    /// Resolves `name` against the arrays of `sets`; `None` when no set has it.
    pub fn find(name: &str, sets: &[&PointSet]) -> Option<FieldChoice> {
        if sets.iter().any(|s| s.get(name).is_some()) {
            return Some(FieldChoice {
                array: name.to_string(),
                component: None,
            });
        }
        let (base, c) = name.rsplit_once('_')?;
        let component = match c {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return None,
        };
        sets.iter()
            .any(|s| matches!(s.get(base), Some(crate::frame::Array::Vector(_))))
            .then(|| FieldChoice {
                array: base.to_string(),
                component: Some(component),
            })
    }

    /// The values on `set` (NaN everywhere when it lacks the array), in the
    /// units shown in pictures.
    pub fn values(&self, set: &PointSet) -> Vec<f64> {
        let scale = unit_of(&self.array).1;
        match set.get(&self.array) {
            Some(a) => a
                .scalars(self.component)
                .into_iter()
                .map(|v| v * scale)
                .collect(),
            None => vec![f64::NAN; set.points.len()],
        }
    }

    /// The label above the colour bar, with its unit.
    pub fn label(&self) -> String {
        let name = match self.component {
            Some(c) => format!("{}_{}", self.array, ["x", "y", "z"][c]),
            None => self.array.clone(),
        };
        match unit_of(&self.array).0 {
            "" => name,
            u => format!("{name} ({u})"),
        }
    }
}

/// The unit shown for an array and the factor from SI to it.
fn unit_of(array: &str) -> (&'static str, f64) {
    match array {
        "d2min" => ("mm²", 1e6),
        "radius"
        | "displacement"
        | "displacement_magnitude"
        | "radial_displacement"
        | "radial_expansion"
        | "radial_distance" => ("mm", 1e3),
        "rotation" | "rotation_angle" => ("rad", 1.0),
        "velocity" => ("m/s", 1.0),
        "angular_velocity" => ("rad/s", 1.0),
        _ => ("", 1.0),
    }
}

/// A band to mark on the section: its mid-plane and thickness (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandMark {
    /// A point of the mid-plane.
    pub point: DVec3,
    /// Unit normal of the plane.
    pub normal: DVec3,
    /// Thickness (m).
    pub thickness: f64,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Picture {
    /// Section or outside.
    pub view: View,
    /// The field the grains (and membrane balls, outside) are coloured by.
    pub field: FieldChoice,
    /// Turn of the scene about the axis before drawing (degrees): the
    /// direction at this azimuth is drawn to the right.
    pub azimuth_deg: f64,
    /// Draw the grain–grain force chains.
    pub chains: bool,
    /// Image width (px).
    pub width_px: u32,
    /// A band to mark with two red lines (section only).
    pub band: Option<BandMark>,
}

const BAND_INK: Rgb = [220, 30, 30];

fn positions(set: &PointSet, turn: impl Fn(DVec3) -> DVec3) -> Vec<DVec3> {
    set.positions().into_iter().map(turn).collect()
}

fn radii(set: &PointSet) -> Vec<f64> {
    set.get("radius")
        .map_or_else(|| vec![f64::NAN; set.points.len()], |a| a.scalars(None))
}

/// Draws the picture of a frame; returns the image and the colour range.
pub fn draw(frame: &Frame, pic: &Picture) -> Result<Image> {
    let a = -pic.azimuth_deg.to_radians();
    let (s, c) = a.sin_cos();
    let turn = move |p: DVec3| DVec3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
    let g = &frame.grains;
    let g_pos = positions(g, turn);
    let g_rad = radii(g);
    if g_rad.iter().all(|r| r.is_nan()) {
        return Err(anyhow!("the grains have no `radius` array"));
    }
    let g_val = pic.field.values(g);
    let mut scene = Scene {
        spheres: (0..g_pos.len())
            .map(|i| (g_pos[i], g_rad[i], g_val[i], false))
            .collect(),
        chains: Vec::new(),
        axis_centre: (0.0, 0.0),
        field_name: pic.field.label(),
    };
    let mut coloured: Vec<f64> = g_val.clone();
    if let Some(m) = &frame.membrane {
        let v = &m.vertices;
        let pos = positions(v, turn);
        let rad = radii(v);
        let val = pic.field.values(v);
        if pic.view == View::Outside {
            coloured.extend(val.iter().copied());
        }
        scene
            .spheres
            .extend((0..pos.len()).map(|i| (pos[i], rad[i], val[i], true)));
    }
    if pic.chains {
        scene.chains = frame
            .chains
            .iter()
            .filter_map(|&([i, j], f)| Some((*g_pos.get(i as usize)?, *g_pos.get(j as usize)?, f)))
            .collect();
    }
    let mut sorted: Vec<f64> = g_rad.iter().copied().filter(|r| r.is_finite()).collect();
    sorted.sort_unstable_by(f64::total_cmp);
    let r_median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let opts = RenderOptions {
        view: pic.view,
        width_px: pic.width_px,
        slab_half_thickness: r_median,
        field_range: quantile_range(&coloured, 0.01),
        show_chains: pic.chains,
    };
    let mut image = render(&scene, &opts);
    if let (View::Section, Some(b)) = (pic.view, pic.band) {
        let point = turn(b.point);
        let normal = turn(b.normal);
        for side in [-0.5, 0.5] {
            mark_plane_trace(&mut image, point + side * b.thickness * normal, normal);
        }
    }
    Ok(image)
}

/// Draws, dashed, the trace on the y = 0 plane of the plane through `point`
/// with unit `normal` (n_z > 0), inside the picture area.
fn mark_plane_trace(image: &mut Image, point: DVec3, normal: DVec3) {
    if normal.z.abs() < 1e-9 {
        return;
    }
    let (x0, y0, x1, y1) = image.plot_area;
    let pr = image.projection;
    let width = ((image.width / 300).max(1)) as i64;
    for col in x0..x1 {
        // World x of the pixel centre, z on the plane there (y = 0).
        let x = pr.x0 + (f64::from(col) + 0.5) / pr.px_per_m;
        let z = point.z - (normal.x * (x - point.x) + normal.y * (0.0 - point.y)) / normal.z;
        let row = (pr.z0 - z) * pr.px_per_m;
        // Dashes of 12 px.
        if (col / 12) % 2 == 1 || !row.is_finite() {
            continue;
        }
        for d in -width..=width {
            let r = row.round() as i64 + d;
            if r >= i64::from(y0) && r < i64::from(y1) {
                let k = (r as u32 * image.width + col) as usize;
                image.pixels[k] = BAND_INK;
            }
        }
    }
}

/// Draws the picture and writes it as PNG.
pub fn save(frame: &Frame, pic: &Picture, path: &Path) -> Result<Image> {
    let image = draw(frame, pic)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    image
        .save_png(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(image)
}
