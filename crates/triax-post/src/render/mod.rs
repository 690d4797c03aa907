//! Pictures of a specimen as PNG, with no system libraries and no display: a
//! software rasteriser ([`raster`]), the viridis map ([`colormap`]) and a
//! built-in bitmap font ([`font`]), encoded with the pure-Rust `png` crate.
//!
//! Both views are orthographic and look along +y (x to the right, z up):
//!
//! - [`View::Section`]: a vertical slab through the axis, the spheres whose
//!   centre is within `slab_half_thickness` of the plane y = cy; grains
//!   coloured by the field, membrane balls grey;
//! - [`View::Outside`]: every sphere, i.e. the specimen seen from the side;
//!   membrane balls are coloured by their field value when it is finite
//!   (e.g. radial displacement) and grey when it is NaN.
//!
//! Spheres are Lambert-shaded and depth-buffered (the nearest surface wins
//! per pixel, whatever the drawing order). Grains with a NaN field value are
//! grey. Force chains (segments between grain centres, line width ∝ force)
//! are drawn on top when asked; in the section view only those whose
//! midpoint lies in the slab. A colour bar with its min/max labels stands
//! to the right.

// Part of the CLI's public surface; the lead wires `triax render` to it.
#![allow(dead_code)]

pub mod colormap;
pub mod font;
pub mod raster;

use std::fs::File;
use std::io::{self, BufWriter};
use std::path::Path;

use glam::DVec3;

use raster::{Canvas, Rgb};

/// Which picture to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// A vertical slab through the axis, seen along y.
    Section,
    /// The whole specimen (membrane included), seen from the side along y.
    Outside,
}

impl std::str::FromStr for View {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "section" => Ok(View::Section),
            "outside" => Ok(View::Outside),
            other => Err(format!(
                "unknown view '{other}': expected 'section' or 'outside'"
            )),
        }
    }
}

/// What to draw: spheres with a scalar field, and optional force chains.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// (centre (m), radius (m), field value (NaN: grey), is a membrane ball).
    pub spheres: Vec<(DVec3, f64, f64, bool)>,
    /// Force chains: (centre 1, centre 2, contact force magnitude (N)).
    pub chains: Vec<(DVec3, DVec3, f64)>,
    /// The specimen axis (cx, cy), vertical (m): the section plane is y = cy.
    pub axis_centre: (f64, f64),
    /// Name of the field, written above the colour bar.
    pub field_name: String,
}

impl Scene {
    /// A scene from parallel arrays (the form of a snapshot): centres,
    /// radii, field values and the membrane flag of each sphere. Extra
    /// entries of longer arrays are ignored; no chains.
    pub fn from_arrays(
        pos: &[DVec3],
        radius: &[f64],
        field: &[f64],
        is_membrane: &[bool],
        axis_centre: (f64, f64),
        field_name: &str,
    ) -> Self {
        let n = pos
            .len()
            .min(radius.len())
            .min(field.len())
            .min(is_membrane.len());
        Scene {
            spheres: (0..n)
                .map(|i| (pos[i], radius[i], field[i], is_membrane[i]))
                .collect(),
            chains: Vec::new(),
            axis_centre,
            field_name: field_name.to_string(),
        }
    }
}

/// How to draw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Which view.
    pub view: View,
    /// Total image width in pixels (picture + colour bar), at least 64; the
    /// height follows from the specimen's aspect ratio.
    pub width_px: u32,
    /// Half-thickness of the section slab (m); unused by the outside view.
    pub slab_half_thickness: f64,
    /// Colour-bar range; `None`: the min/max of the coloured spheres' field.
    pub field_range: Option<(f64, f64)>,
    /// Draw the force chains.
    pub show_chains: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            view: View::Section,
            width_px: 900,
            slab_half_thickness: 0.005,
            field_range: None,
            show_chains: false,
        }
    }
}

/// The orthographic mapping from world (x, z) to pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Pixels per metre.
    pub px_per_m: f64,
    /// World x at pixel column 0.
    pub x0: f64,
    /// World z at pixel row 0 (the top edge).
    pub z0: f64,
}

impl Projection {
    /// Pixel coordinates (column, row; fractional) of the world point.
    pub fn to_pixel(self, p: DVec3) -> (f64, f64) {
        (
            (p.x - self.x0) * self.px_per_m,
            (self.z0 - p.z) * self.px_per_m,
        )
    }
}

/// A rendered picture.
#[derive(Debug, Clone)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major RGB pixels.
    pub pixels: Vec<Rgb>,
    /// The colour-bar range used (min, max); `None` when nothing was coloured.
    pub colour_range: Option<(f64, f64)>,
    /// How world coordinates map to pixels.
    pub projection: Projection,
    /// The picture area (x0, y0, x1, y1) in pixels, colour bar and title
    /// excluded.
    pub plot_area: (u32, u32, u32, u32),
}

/// Background colour.
pub const BACKGROUND: Rgb = [255, 255, 255];
/// Colour of membrane balls in the section, and of spheres without a value.
pub const GREY: [f64; 3] = [170.0, 170.0, 170.0];
const INK: Rgb = [20, 20, 20];
const CHAIN: Rgb = [25, 25, 25];

impl Image {
    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        self.pixels[(y * self.width + x) as usize]
    }

    /// The image encoded as an 8-bit RGB PNG.
    pub fn to_png(&self) -> io::Result<Vec<u8>> {
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, self.width, self.height);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().map_err(io::Error::other)?;
            let flat: Vec<u8> = self.pixels.iter().flatten().copied().collect();
            writer.write_image_data(&flat).map_err(io::Error::other)?;
        }
        Ok(bytes)
    }

    /// Writes the image to `path` as PNG.
    pub fn save_png(&self, path: &Path) -> io::Result<()> {
        let bytes = self.to_png()?;
        let mut out = BufWriter::new(File::create(path)?);
        io::Write::write_all(&mut out, &bytes)?;
        io::Write::flush(&mut out)
    }
}

/// Draws the scene (see the module documentation for the views).
pub fn render(scene: &Scene, opts: &RenderOptions) -> Image {
    let (cx, cy) = scene.axis_centre;
    let in_slab = |p: DVec3| (p.y - cy).abs() <= opts.slab_half_thickness;
    let drawn: Vec<&(DVec3, f64, f64, bool)> = scene
        .spheres
        .iter()
        .filter(|s| s.0.is_finite() && s.1 > 0.0 && s.1.is_finite())
        .filter(|s| opts.view == View::Outside || in_slab(s.0))
        .collect();
    let coloured =
        |s: &(DVec3, f64, f64, bool)| s.2.is_finite() && !(s.3 && opts.view == View::Section);
    let range = opts.field_range.or_else(|| {
        let vals = drawn.iter().filter(|s| coloured(s)).map(|s| s.2);
        let lo = vals.clone().fold(f64::INFINITY, f64::min);
        let hi = vals.fold(f64::NEG_INFINITY, f64::max);
        (lo <= hi).then_some((lo, hi))
    });

    // Layout: margin, title line, picture, colour bar with labels.
    let width = opts.width_px.max(64) as usize;
    let text_scale = (width / 450).max(1);
    let glyph_h = font::GLYPH_H * text_scale;
    let margin = (width / 40).max(8);
    let bar_w = (width / 36).max(10);
    let labels: Option<(String, String)> =
        range.map(|(lo, hi)| (format_label(hi), format_label(lo)));
    let label_w = labels
        .as_ref()
        .map(|(a, b)| font::text_width(a).max(font::text_width(b)) * text_scale)
        .unwrap_or(0)
        .max(6 * 6 * text_scale);
    let panel_w = bar_w + margin / 2 + label_w + margin;
    let plot_w = width.saturating_sub(2 * margin + panel_w).max(16);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for s in &drawn {
        lo = lo.min(s.0 - DVec3::splat(s.1));
        hi = hi.max(s.0 + DVec3::splat(s.1));
    }
    if !(lo.x < hi.x && lo.z < hi.z) {
        lo = DVec3::new(cx - 0.5, 0.0, 0.0);
        hi = DVec3::new(cx + 0.5, 0.0, 1.0);
    }
    let px_per_m = plot_w as f64 / (hi.x - lo.x);
    let plot_h = ((hi.z - lo.z) * px_per_m).ceil() as usize;
    let top = margin + glyph_h + margin / 2;
    let height = (top + plot_h + margin).max(top + 8 * glyph_h + margin);
    let projection = Projection {
        px_per_m,
        x0: lo.x - margin as f64 / px_per_m,
        z0: hi.z + top as f64 / px_per_m,
    };
    let mut canvas = Canvas::new(width, height, BACKGROUND);

    for s in &drawn {
        let (u, v) = projection.to_pixel(s.0);
        let base = match range {
            Some((a, b)) if coloured(s) => {
                let t = if b > a { (s.2 - a) / (b - a) } else { 0.5 };
                colormap::viridis(t)
            }
            _ => GREY,
        };
        canvas.sphere(u, v, s.1 * px_per_m, s.0.y * px_per_m, base);
    }

    if opts.show_chains {
        let chains: Vec<&(DVec3, DVec3, f64)> = scene
            .chains
            .iter()
            .filter(|c| c.0.is_finite() && c.1.is_finite() && c.2 > 0.0 && c.2.is_finite())
            .filter(|c| opts.view == View::Outside || in_slab(0.5 * (c.0 + c.1)))
            .collect();
        let f_max = chains.iter().map(|c| c.2).fold(0.0, f64::max);
        let mut radii: Vec<f64> = drawn.iter().filter(|s| !s.3).map(|s| s.1).collect();
        radii.sort_unstable_by(f64::total_cmp);
        let r_typ = radii.get(radii.len() / 2).copied().unwrap_or(0.0) * px_per_m;
        let w_max = (0.5 * r_typ).max(2.0);
        for c in chains {
            let w = (w_max * c.2 / f_max).max(1.0);
            canvas.segment(projection.to_pixel(c.0), projection.to_pixel(c.1), w, CHAIN);
        }
    }

    // Title, then the colour bar: max at the top, min at the bottom.
    let view = match opts.view {
        View::Section => "SECTION",
        View::Outside => "OUTSIDE",
    };
    canvas.text(
        margin as i64,
        margin as i64,
        &format!("{} - {view}", scene.field_name),
        text_scale,
        INK,
    );
    let bar_x = (margin + plot_w + margin) as i64;
    let bar_top = top as i64;
    let bar_bottom = (top + plot_h.max(8 * glyph_h)) as i64;
    if let (Some((lo_v, hi_v)), Some((hi_label, lo_label))) = (range, labels) {
        let span = (bar_bottom - bar_top - 1).max(1) as f64;
        for y in bar_top..bar_bottom {
            let t = 1.0 - (y - bar_top) as f64 / span;
            let c = colormap::viridis(if hi_v > lo_v { t } else { 0.5 });
            canvas.rect(
                bar_x,
                y,
                bar_x + bar_w as i64,
                y + 1,
                c.map(|v| v.round() as u8),
            );
        }
        canvas.frame(
            bar_x - 1,
            bar_top - 1,
            bar_x + bar_w as i64 + 1,
            bar_bottom + 1,
            INK,
        );
        let lx = bar_x + (bar_w + margin / 2) as i64;
        canvas.text(lx, bar_top, &hi_label, text_scale, INK);
        canvas.text(lx, bar_bottom - glyph_h as i64, &lo_label, text_scale, INK);
    }

    Image {
        width: width as u32,
        height: height as u32,
        pixels: canvas.rgb,
        colour_range: range,
        projection,
        plot_area: (
            margin as u32,
            top as u32,
            (margin + plot_w) as u32,
            (top + plot_h) as u32,
        ),
    }
}

/// Renders a snapshot given as parallel arrays and writes it to `path` as
/// PNG: what `triax render` calls. `chains` are (centre 1, centre 2, force)
/// and are drawn when `opts.show_chains`. Returns the colour-bar range used.
pub fn render_png(
    pos: &[DVec3],
    radius: &[f64],
    field: &[f64],
    is_membrane: &[bool],
    field_name: &str,
    chains: &[(DVec3, DVec3, f64)],
    axis_centre: (f64, f64),
    opts: &RenderOptions,
    path: &Path,
) -> io::Result<Option<(f64, f64)>> {
    let mut scene = Scene::from_arrays(pos, radius, field, is_membrane, axis_centre, field_name);
    scene.chains = chains.to_vec();
    let image = render(&scene, opts);
    image.save_png(path)?;
    Ok(image.colour_range)
}

/// A robust colour-bar range: the `q` and `1 − q` quantiles of the finite
/// values (e.g. q = 0.01), so that a few outliers do not wash the map out;
/// pass it as [`RenderOptions::field_range`]. `None` without finite values.
pub fn quantile_range(values: &[f64], q: f64) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f64::total_cmp);
    let q = q.clamp(0.0, 0.5);
    let at = |f: f64| v[((f * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    Some((at(q), at(1.0 - q)))
}

/// A colour-bar label: four significant digits, plain between 1e-3 and
/// 1e5, otherwise in E notation.
pub fn format_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return if v.is_nan() {
            "NAN".into()
        } else if v > 0.0 {
            "INF".into()
        } else {
            "-INF".into()
        };
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i64).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}E{e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn scene() -> Scene {
        // Three separate grains in the plane y = 0, one grain off the slab,
        // and a membrane ball in the slab.
        Scene {
            spheres: vec![
                (DVec3::new(0.0, 0.0, 0.02), 0.004, 1.0, false),
                (DVec3::new(0.012, 0.001, 0.05), 0.006, 2.5, false),
                (DVec3::new(-0.01, -0.001, 0.08), 0.003, 4.0, false),
                (DVec3::new(0.0, 0.03, 0.05), 0.005, 9.0, false),
                (DVec3::new(-0.02, 0.0, 0.05), 0.002, 7.0, true),
            ],
            chains: Vec::new(),
            axis_centre: (0.0, 0.0),
            field_name: "shear_strain".into(),
        }
    }

    fn covered(img: &Image) -> usize {
        let (x0, y0, x1, y1) = img.plot_area;
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                if img.pixel(x, y) != BACKGROUND {
                    n += 1;
                }
            }
        }
        n
    }

    fn opts(view: View) -> RenderOptions {
        RenderOptions {
            view,
            width_px: 800,
            slab_half_thickness: 0.004,
            field_range: None,
            show_chains: false,
        }
    }

    #[test]
    fn section_covers_the_projected_discs_and_bar_spans_the_field() {
        let s = scene();
        let img = render(&s, &opts(View::Section));
        let k = img.projection.px_per_m;
        let expected: f64 = s.spheres[..3]
            .iter()
            .chain(&s.spheres[4..])
            .map(|sp| PI * (sp.1 * k).powi(2))
            .sum();
        let got = covered(&img) as f64;
        eprintln!("section: {got} px covered, {expected:.0} expected");
        assert!((got / expected - 1.0).abs() < 0.02, "{got} vs {expected}");
        // Membrane balls are grey in the section, so the range is the grains'.
        assert_eq!(img.colour_range, Some((1.0, 4.0)));
        // Every pixel lies in a disc of the scene.
        let (x0, y0, x1, y1) = img.plot_area;
        for y in y0..y1 {
            for x in x0..x1 {
                if img.pixel(x, y) != BACKGROUND {
                    let inside = s.spheres.iter().any(|sp| {
                        let (u, v) = img.projection.to_pixel(sp.0);
                        let (dx, dy) = (x as f64 + 0.5 - u, y as f64 + 0.5 - v);
                        dx * dx + dy * dy <= (sp.1 * k).powi(2) + 1e-9
                    });
                    assert!(inside, "stray pixel at ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn colours_follow_the_map() {
        let s = scene();
        let img = render(&s, &opts(View::Section));
        let at = |i: usize| {
            let (u, v) = img.projection.to_pixel(s.spheres[i].0);
            img.pixel(u as u32, v as u32)
        };
        // The lowest value is viridis purple (blue > green), the highest yellow.
        let (low, high, grey) = (at(0), at(2), at(4));
        assert!(low[2] > low[1] && low[0] > low[1], "{low:?}");
        assert!(high[0] > high[2] && high[1] > high[2], "{high:?}");
        assert!(grey[0] == grey[1] && grey[1] == grey[2], "{grey:?}");
    }

    #[test]
    fn outside_shows_everything_and_colours_membrane() {
        let s = scene();
        let img = render(&s, &opts(View::Outside));
        assert_eq!(img.colour_range, Some((1.0, 9.0)));
        let k = img.projection.px_per_m;
        // All five discs, the one off the slab included; none overlaps
        // another in projection.
        let all: f64 = s.spheres.iter().map(|sp| PI * (sp.1 * k).powi(2)).sum();
        let got = covered(&img) as f64;
        eprintln!("outside: {got} px covered, {all:.0} expected");
        assert!((got / all - 1.0).abs() < 0.02, "{got} vs {all}");
    }

    #[test]
    fn explicit_range_is_reported() {
        let mut o = opts(View::Section);
        o.field_range = Some((0.0, 10.0));
        assert_eq!(render(&scene(), &o).colour_range, Some((0.0, 10.0)));
        let empty = Scene::default();
        let img = render(&empty, &opts(View::Section));
        assert_eq!(img.colour_range, None);
        assert!(img.width == 800 && img.height > 0);
    }

    #[test]
    fn chains_are_drawn_with_width_proportional_to_force() {
        let mut s = scene();
        s.chains = vec![
            (s.spheres[0].0, s.spheres[1].0, 10.0),
            (s.spheres[1].0, s.spheres[2].0, 5.0),
            // Off the slab: not in the section.
            (s.spheres[3].0, s.spheres[3].0 + DVec3::X * 0.01, 10.0),
        ];
        let mut o = opts(View::Section);
        let plain = covered(&render(&s, &o));
        o.show_chains = true;
        let img = render(&s, &o);
        assert!(covered(&img) > plain);
        let mid = |a: DVec3, b: DVec3| img.projection.to_pixel(0.5 * (a + b));
        let (u, v) = mid(s.spheres[0].0, s.spheres[1].0);
        assert_eq!(img.pixel(u as u32, v as u32), CHAIN);
        let (u, v) = img.projection.to_pixel(s.spheres[3].0 + DVec3::X * 0.005);
        if u >= 0.0 && (u as u32) < img.width {
            assert_ne!(img.pixel(u as u32, v as u32), CHAIN);
        }
    }

    #[test]
    fn png_round_trip() {
        let img = render(&scene(), &opts(View::Section));
        let dir = std::env::temp_dir().join(format!("triax-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("section.png");
        img.save_png(&path).unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (img.width, img.height));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let k = (img.plot_area.1 * img.width + img.plot_area.0) as usize;
        assert_eq!(buf[3 * k..3 * k + 3], img.pixels[k]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn render_png_writes_a_file() {
        let s = scene();
        let pos: Vec<DVec3> = s.spheres.iter().map(|x| x.0).collect();
        let rad: Vec<f64> = s.spheres.iter().map(|x| x.1).collect();
        let val: Vec<f64> = s.spheres.iter().map(|x| x.2).collect();
        let mem: Vec<bool> = s.spheres.iter().map(|x| x.3).collect();
        let path = std::env::temp_dir().join(format!("triax-render-{}.png", std::process::id()));
        let range = render_png(
            &pos,
            &rad,
            &val,
            &mem,
            "d2min",
            &[],
            (0.0, 0.0),
            &opts(View::Outside),
            &path,
        )
        .unwrap();
        assert_eq!(range, Some((1.0, 9.0)));
        assert!(std::fs::metadata(&path).unwrap().len() > 100);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn quantile_range_ignores_outliers() {
        let mut v: Vec<f64> = (0..=100).map(|i| i as f64).collect();
        v.push(f64::NAN);
        v.push(1e9);
        assert_eq!(quantile_range(&v, 0.0), Some((0.0, 1e9)));
        assert_eq!(quantile_range(&v, 0.05), Some((5.0, 96.0)));
        assert_eq!(quantile_range(&[f64::NAN], 0.05), None);
    }

    #[test]
    fn labels() {
        assert_eq!(format_label(0.0), "0");
        assert_eq!(format_label(0.12345), "0.1235");
        assert_eq!(format_label(2.5), "2.5");
        assert_eq!(format_label(-1234.0), "-1234");
        assert_eq!(format_label(3.2e-5), "3.2E-5");
        assert_eq!(format_label(1.0e6), "1E6");
        assert_eq!("section".parse::<View>(), Ok(View::Section));
        assert!("top".parse::<View>().is_err());
    }
}
