//! Plots, each written as both `STEM.png` and `STEM.svg`.
//!
//! Text is drawn with the vendored DejaVu Sans (assets/, Bitstream Vera
//! licence) registered with plotters' `ab_glyph` backend, so no system font is
//! needed. Three kinds of figure cover what the program draws:
//!
//! - [`line_plot`]: curves (q–ε1, εv–ε1, study overlays, grain-size curves
//!   with a log x axis);
//! - [`mohr_plot`]: Mohr circles at peak and the Mohr–Coulomb envelope, with
//!   equal scales on both axes;
//! - [`scatter_fit_plot`]: points with fitted lines, the equation and R² in
//!   the legend, and optionally error bars (a mean and its interval).

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_fonts() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut failed = false;
    ONCE.call_once(|| {
        failed = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_err();
    });
    if failed {
        return Err(anyhow!(
            "the vendored font DejaVuSans.ttf could not be loaded"
        ));
    }
    Ok(())
}

/// One named set of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (empty: not in the legend).
    pub label: String,
    /// (x, y) in plot units; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub style: SeriesStyle,
}

impl Series {
    /// A curve through the points.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Line,
        }
    }

    /// Markers only (e.g. a measured curve).
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Points,
        }
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// Solid line.
    #[default]
    Line,
    /// Dashed line.
    Dashed,
    /// Markers.
    Points,
    /// Line with markers.
    LinePoints,
    /// Larger hollow markers (the means of error bars).
    OpenPoints,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// The corner with the fewest data points.
    #[default]
    Auto,
    /// Upper left corner.
    UpperLeft,
    /// Upper right corner.
    UpperRight,
    /// Lower left corner.
    LowerLeft,
    /// Lower right corner.
    LowerRight,
}

/// Options common to all plots.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Logarithmic x axis (grain-size curves).
    pub log_x: bool,
    /// Fixed x range; `None` = from the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` = from the data.
    pub y_range: Option<(f64, f64)>,
    /// Image size in pixels (PNG and SVG).
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Legend placement.
    pub legend: LegendPosition,
    /// Colour the series in order along the viridis map (dark = first,
    /// yellow-green = last) instead of the categorical palette: for series
    /// that are one quantity at successive times (membrane profiles).
    pub sequential: bool,
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            log_x: false,
            x_range: None,
            y_range: None,
            width: 1000,
            height: 700,
            legend: LegendPosition::Auto,
            sequential: false,
        }
    }
}

/// A Mohr circle of one test at peak, stresses in kPa (compression positive).
#[derive(Debug, Clone, PartialEq)]
pub struct MohrCircle {
    /// Legend entry, e.g. "σ3 = 100 kPa".
    pub label: String,
    /// Minor principal stress, kPa.
    pub sigma3_kpa: f64,
    /// Major principal stress, kPa.
    pub sigma1_kpa: f64,
}

/// A Mohr–Coulomb envelope τ = c + σ tan φ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MohrEnvelope {
    /// Friction angle φ, degrees.
    pub friction_angle_deg: f64,
    /// Cohesion c, kPa (0 for a cohesionless fit through the origin).
    pub cohesion_kpa: f64,
}

/// A fitted straight line y = slope·x + intercept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Slope, y units per x unit.
    pub slope: f64,
    /// Intercept, y units.
    pub intercept: f64,
    /// Coefficient of determination R².
    pub r_squared: f64,
}

/// A vertical error bar: a mean and the interval around it, at one x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorBar {
    /// Where, in x units.
    pub x: f64,
    /// The mean (a hollow marker).
    pub mean: f64,
    /// Lower end of the bar.
    pub low: f64,
    /// Upper end of the bar.
    pub high: f64,
}

/// Points of one group and, optionally, the line fitted to them and error
/// bars.
#[derive(Debug, Clone, PartialEq)]
pub struct ScatterGroup {
    /// Legend entry of the points.
    pub label: String,
    /// The data points.
    pub points: Vec<(f64, f64)>,
    /// The fit, drawn over the group's x range in the same colour.
    pub fit: Option<LineFit>,
    /// Error bars in the group's colour, with caps, the mean a hollow
    /// marker; one legend entry "mean ± 95% interval" when there are any.
    pub error_bars: Vec<ErrorBar>,
}

// ---------------------------------------------------------------------------
// The figure every public function builds, and its renderer
// ---------------------------------------------------------------------------

struct Drawn {
    label: String,
    points: Vec<(f64, f64)>,
    style: SeriesStyle,
    color: RGBColor,
}

struct Figure<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    items: Vec<Drawn>,
    x_range: (f64, f64),
    y_range: (f64, f64),
    log_x: bool,
    /// Overrides the top of `y_range` so that both axes have the same scale.
    equal_aspect: bool,
    legend: LegendPosition,
    width: u32,
    height: u32,
}

const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Colour of series `i` of `n` along viridis, stopping short of its pale
/// yellow end (0.9) so that the last curve stays visible on white.
fn sequential_color(i: usize, n: usize) -> RGBColor {
    let t = if n > 1 {
        0.9 * i as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let [r, g, b] = crate::render::colormap::viridis(t);
    RGBColor(r.round() as u8, g.round() as u8, b.round() as u8)
}

// Layout, in pixels; fixed so that the plotting area is known before drawing
// (needed for the equal aspect of Mohr plots).
const TITLE_FONT: u32 = 26;
const LABEL_FONT: u32 = 20;
const TICK_FONT: u32 = 16;
const MARGIN: u32 = 20;
const X_LABEL_AREA: u32 = 60;
const Y_LABEL_AREA: u32 = 85;

/// Pixel size of the plotting area inside a (titled) drawing area of `area_px`.
fn plotting_area_px(area_px: (u32, u32)) -> (f64, f64) {
    let w = area_px.0 as f64 - 2.0 * MARGIN as f64 - Y_LABEL_AREA as f64;
    let h = area_px.1 as f64 - 2.0 * MARGIN as f64 - X_LABEL_AREA as f64;
    (w.max(1.0), h.max(1.0))
}

fn png_and_svg(stem: &Path) -> (PathBuf, PathBuf) {
    let with = |ext: &str| {
        let mut name = stem.as_os_str().to_owned();
        name.push(".");
        name.push(ext);
        PathBuf::from(name)
    };
    (with("png"), with("svg"))
}

fn write_figure(stem: &Path, fig: &Figure) -> Result<()> {
    register_fonts()?;
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the plot folder {}", dir.display()))?;
    }
    let (png, svg) = png_and_svg(stem);
    {
        let root = BitMapBackend::new(&png, (fig.width, fig.height)).into_drawing_area();
        render(&root, fig).with_context(|| format!("drawing {}", png.display()))?;
        root.present()
            .map_err(|e| anyhow!("{e}"))
            .with_context(|| format!("writing {}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&svg, (fig.width, fig.height)).into_drawing_area();
        render(&root, fig).with_context(|| format!("drawing {}", svg.display()))?;
        root.present()
            .map_err(|e| anyhow!("{e}"))
            .with_context(|| format!("writing {}", svg.display()))?;
    }
    Ok(())
}

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<()> {
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let area = root
        .titled(fig.title, (FONT, TITLE_FONT))
        .map_err(|e| anyhow!("{e}"))?;
    let (x0, x1) = fig.x_range;
    let (y0, mut y1) = fig.y_range;
    if fig.equal_aspect {
        // One unit is as long on y as on x.
        let (pw, ph) = plotting_area_px(area.dim_in_pixel());
        y1 = y0 + (x1 - x0) * ph / pw;
    }
    if fig.log_x {
        let ticks = log_ticks(x0, x1);
        render_chart(
            &area,
            fig,
            (x0..x1).log_scale().with_key_points(ticks),
            y0..y1,
        )
    } else {
        render_chart(&area, fig, x0..x1, y0..y1)
    }
}

fn render_chart<DB, X>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    x_spec: X,
    y_spec: std::ops::Range<f64>,
) -> Result<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x_spec, y_spec)
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc(fig.x_label)
        .y_desc(fig.y_label)
        .axis_desc_style((FONT, LABEL_FONT))
        .label_style((FONT, TICK_FONT))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;

    let mut labelled = 0;
    for item in &fig.items {
        let c = item.color;
        let pts: Vec<(f64, f64)> = item
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!fig.log_x || *x > 0.0))
            .collect();
        let line_style = ShapeStyle::from(&c).stroke_width(2);
        let anno = match item.style {
            SeriesStyle::Line => chart.draw_series(LineSeries::new(pts, line_style)),
            SeriesStyle::Dashed => chart.draw_series(DashedLineSeries::new(pts, 10, 6, line_style)),
            SeriesStyle::Points => chart.draw_series(
                pts.into_iter()
                    .map(move |p| Circle::new(p, 4, ShapeStyle::from(&c).filled())),
            ),
            SeriesStyle::LinePoints => {
                chart.draw_series(LineSeries::new(pts, line_style).point_size(3))
            }
            SeriesStyle::OpenPoints => chart.draw_series(
                pts.into_iter()
                    .map(move |p| Circle::new(p, 7, ShapeStyle::from(&c).stroke_width(2))),
            ),
        }
        .map_err(|e| anyhow!("{e}"))?;
        if !item.label.is_empty() {
            labelled += 1;
            let style = item.style;
            anno.label(item.label.as_str())
                .legend(move |(x, y)| match style {
                    SeriesStyle::Points => {
                        Circle::new((x + 10, y), 4, ShapeStyle::from(&c).filled()).into_dyn()
                    }
                    SeriesStyle::OpenPoints => {
                        Circle::new((x + 10, y), 6, ShapeStyle::from(&c).stroke_width(2)).into_dyn()
                    }
                    _ => PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)).into_dyn(),
                });
        }
    }
    if labelled > 0 {
        chart
            .configure_series_labels()
            .position(label_position(fig.legend))
            .label_font((FONT, TICK_FONT))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

/// Ticks of a log axis: 1-2-5 per decade, or every integer mantissa when the
/// range spans less than a decade or so.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let pick = |mantissas: &[f64]| {
        let mut out = Vec::new();
        let mut decade = 10f64.powf(lo.log10().floor());
        while decade <= hi {
            for m in mantissas {
                let v = m * decade;
                if v >= lo && v <= hi {
                    out.push(v);
                }
            }
            decade *= 10.0;
        }
        out
    };
    let coarse = pick(&[1.0, 2.0, 5.0]);
    if coarse.len() >= 4 {
        coarse
    } else {
        pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

/// Tick label: at most 4 significant decimals, no trailing zeros.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

// ---------------------------------------------------------------------------
// Ranges and legend placement
// ---------------------------------------------------------------------------

fn finite_extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A padded linear range; anchored at 0 when the data lie on one side of it
/// and come close to it.
fn linear_range(extent: Option<(f64, f64)>) -> (f64, f64) {
    let Some((mut lo, mut hi)) = extent else {
        return (0.0, 1.0);
    };
    if hi - lo <= f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    if lo >= 0.0 && lo < 0.3 * hi {
        lo = 0.0;
    } else if hi <= 0.0 && hi > 0.3 * lo {
        hi = 0.0;
    }
    let pad = 0.05 * (hi - lo);
    (
        if lo == 0.0 { 0.0 } else { lo - pad },
        if hi == 0.0 { 0.0 } else { hi + pad },
    )
}

/// A padded positive range for a log axis.
fn log_range(extent: Option<(f64, f64)>) -> (f64, f64) {
    match extent {
        Some((lo, hi)) if lo > 0.0 && hi > lo => (lo / 1.25, hi * 1.25),
        Some((lo, _)) if lo > 0.0 => (lo / 2.0, lo * 2.0),
        _ => (1.0, 10.0),
    }
}

fn data_ranges(items: &[Drawn], opts: &PlotOptions) -> ((f64, f64), (f64, f64)) {
    let pts = || {
        items
            .iter()
            .flat_map(|d| d.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!opts.log_x || *x > 0.0))
    };
    let x = opts.x_range.unwrap_or_else(|| {
        let e = finite_extent(pts().map(|p| p.0));
        if opts.log_x {
            log_range(e)
        } else {
            linear_range(e)
        }
    });
    let y = opts
        .y_range
        .unwrap_or_else(|| linear_range(finite_extent(pts().map(|p| p.1))));
    (x, y)
}

fn label_position(p: LegendPosition) -> SeriesLabelPosition {
    match p {
        LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
        LegendPosition::LowerLeft => SeriesLabelPosition::LowerLeft,
        LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
        LegendPosition::UpperRight | LegendPosition::Auto => SeriesLabelPosition::UpperRight,
    }
}

/// The legend corner that hides the fewest points (or the one asked for).
fn legend_corner(
    items: &[Drawn],
    x: (f64, f64),
    y: (f64, f64),
    log_x: bool,
    wanted: LegendPosition,
) -> LegendPosition {
    if wanted != LegendPosition::Auto {
        return wanted;
    }
    let corners = [
        (LegendPosition::UpperRight, true, true),
        (LegendPosition::UpperLeft, false, true),
        (LegendPosition::LowerRight, true, false),
        (LegendPosition::LowerLeft, false, false),
    ];
    let fx = |v: f64| {
        if log_x {
            (v.ln() - x.0.ln()) / (x.1.ln() - x.0.ln())
        } else {
            (v - x.0) / (x.1 - x.0)
        }
    };
    let fy = |v: f64| (v - y.0) / (y.1 - y.0);
    let mut best = (usize::MAX, LegendPosition::UpperRight);
    for (pos, right, upper) in corners {
        let count = items
            .iter()
            .flat_map(|d| d.points.iter())
            .filter(|(px, py)| {
                let (u, v) = (fx(*px), fy(*py));
                let in_x = if right { u > 0.6 } else { u < 0.4 };
                let in_y = if upper { v > 0.65 } else { v < 0.35 };
                in_x && in_y
            })
            .count();
        if count < best.0 {
            best = (count, pos);
        }
    }
    best.1
}

fn figure<'a>(
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    items: Vec<Drawn>,
    x_range: (f64, f64),
    y_range: (f64, f64),
    opts: &PlotOptions,
) -> Figure<'a> {
    let legend = legend_corner(&items, x_range, y_range, opts.log_x, opts.legend);
    Figure {
        title,
        x_label,
        y_label,
        items,
        x_range,
        y_range,
        log_x: opts.log_x,
        equal_aspect: false,
        legend,
        width: opts.width,
        height: opts.height,
    }
}

// ---------------------------------------------------------------------------
// Public plots
// ---------------------------------------------------------------------------

/// Curves, written to `STEM.png` and `STEM.svg`. Put units in the axis labels
/// ("Axial strain ε1 (%)"). A single series gets no legend unless labelled;
/// several labelled series get one.
pub fn line_plot(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    opts: PlotOptions,
) -> Result<()> {
    let single = series.len() == 1;
    let items: Vec<Drawn> = series
        .iter()
        .enumerate()
        .map(|(i, s)| Drawn {
            label: if single {
                String::new()
            } else {
                s.label.clone()
            },
            points: s.points.clone(),
            style: s.style,
            color: if opts.sequential {
                sequential_color(i, series.len())
            } else {
                color(i)
            },
        })
        .collect();
    let (x, y) = data_ranges(&items, &opts);
    write_figure(
        path_stem,
        &figure(title, x_label, y_label, items, x, y, &opts),
    )
}

/// Mohr circles (upper halves) and, optionally, the Mohr–Coulomb envelope, on
/// equal σ and τ scales. Stresses in kPa.
pub fn mohr_plot(
    path_stem: &Path,
    title: &str,
    circles: &[MohrCircle],
    envelope: Option<MohrEnvelope>,
    opts: PlotOptions,
) -> Result<()> {
    let mut items = Vec::new();
    for (i, c) in circles.iter().enumerate() {
        let centre = 0.5 * (c.sigma1_kpa + c.sigma3_kpa);
        let radius = 0.5 * (c.sigma1_kpa - c.sigma3_kpa).abs();
        let points = (0..=180)
            .map(|k| {
                let t = std::f64::consts::PI * k as f64 / 180.0;
                (centre + radius * t.cos(), radius * t.sin())
            })
            .collect();
        items.push(Drawn {
            label: c.label.clone(),
            points,
            style: SeriesStyle::Line,
            color: color(i),
        });
    }
    let sigma_max = circles
        .iter()
        .map(|c| c.sigma1_kpa.max(c.sigma3_kpa))
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max);
    let x_hi = if sigma_max > 0.0 {
        sigma_max * 1.1
    } else {
        1.0
    };
    let x = opts.x_range.unwrap_or((0.0, x_hi));
    // Provisional: with equal aspect the renderer sets the top from the layout.
    let y = opts.y_range.unwrap_or((0.0, 0.5 * (x.1 - x.0)));
    if let Some(env) = envelope {
        let tan = env.friction_angle_deg.to_radians().tan();
        let label = if env.cohesion_kpa == 0.0 {
            format!("envelope: φ = {:.1}°", env.friction_angle_deg)
        } else {
            format!(
                "envelope: φ = {:.1}°, c = {:.1} kPa",
                env.friction_angle_deg, env.cohesion_kpa
            )
        };
        items.push(Drawn {
            label,
            points: vec![
                (x.0, env.cohesion_kpa + tan * x.0),
                (x.1, env.cohesion_kpa + tan * x.1),
            ],
            style: SeriesStyle::Dashed,
            color: RGBColor(0, 0, 0),
        });
    }
    let opts = PlotOptions {
        log_x: false,
        ..opts
    };
    let mut fig = figure(
        title,
        "Normal stress σ (kPa)",
        "Shear stress τ (kPa)",
        items,
        x,
        y,
        &opts,
    );
    fig.equal_aspect = opts.y_range.is_none();
    write_figure(path_stem, &fig)
}

/// Points with their fitted lines; each fit's legend entry gives the equation
/// and R².
pub fn scatter_fit_plot(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[ScatterGroup],
    opts: PlotOptions,
) -> Result<()> {
    let mut items = Vec::new();
    for (i, g) in groups.iter().enumerate() {
        items.push(Drawn {
            label: g.label.clone(),
            points: g.points.clone(),
            style: SeriesStyle::Points,
            color: color(i),
        });
    }
    let (x, y_data) = data_ranges(&items, &opts);
    // Error bars: a vertical segment, caps 1.5% of the x range wide, the
    // mean hollow.
    let cap = 0.015 * (x.1 - x.0);
    for (i, g) in groups.iter().enumerate() {
        for b in &g.error_bars {
            for seg in [
                vec![(b.x, b.low), (b.x, b.high)],
                vec![(b.x - cap, b.low), (b.x + cap, b.low)],
                vec![(b.x - cap, b.high), (b.x + cap, b.high)],
            ] {
                items.push(Drawn {
                    label: String::new(),
                    points: seg,
                    style: SeriesStyle::Line,
                    color: color(i),
                });
            }
        }
        if !g.error_bars.is_empty() {
            let what = "mean ± 95% interval";
            items.push(Drawn {
                label: if g.label.is_empty() {
                    what.to_string()
                } else {
                    format!("{}: {what}", g.label)
                },
                points: g.error_bars.iter().map(|b| (b.x, b.mean)).collect(),
                style: SeriesStyle::OpenPoints,
                color: color(i),
            });
        }
    }
    for (i, g) in groups.iter().enumerate() {
        let Some(fit) = g.fit else { continue };
        let (lo, hi) = finite_extent(g.points.iter().map(|p| p.0)).unwrap_or(x);
        let f = |x: f64| fit.slope * x + fit.intercept;
        let sign = if fit.intercept < 0.0 { '−' } else { '+' };
        let equation = format!(
            "y = {} x {sign} {} (R² = {:.3})",
            tick(fit.slope),
            tick(fit.intercept.abs()),
            fit.r_squared
        );
        items.push(Drawn {
            label: if g.label.is_empty() {
                equation
            } else {
                format!("{}: {equation}", g.label)
            },
            points: vec![(lo, f(lo)), (hi, f(hi))],
            style: SeriesStyle::Line,
            color: color(i),
        });
    }
    // Keep the fitted lines inside the y range too.
    let y = opts.y_range.unwrap_or_else(|| {
        let ext = finite_extent(
            items
                .iter()
                .flat_map(|d| d.points.iter().map(|p| p.1))
                .chain([y_data.0, y_data.1]),
        );
        linear_range(ext)
    });
    write_figure(
        path_stem,
        &figure(title, x_label, y_label, items, x, y, &opts),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("triax-plot-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Width and height from the PNG header, after checking the signature.
    fn png_size(path: &Path) -> (u32, u32, usize) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
        assert_eq!(&bytes[12..16], b"IHDR");
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (w, h, bytes.len())
    }

    fn curve(scale: f64) -> Vec<(f64, f64)> {
        (0..=60)
            .map(|i| {
                let e = i as f64 * 0.1;
                (e, scale * 400.0 * (1.0 - (-e).exp()))
            })
            .collect()
    }

    #[test]
    fn line_plot_writes_png_and_svg_with_labels() {
        let dir = temp_dir("line");
        let stem = dir.join("q_axial");
        line_plot(
            &stem,
            "Deviatoric stress",
            "Axial strain ε1 (%)",
            "Deviatoric stress q (kPa)",
            &[
                Series::line("σ3 = 100 kPa", curve(1.0)),
                Series::points("measured", curve(0.9)),
            ],
            PlotOptions::default(),
        )
        .unwrap();
        let (w, h, len) = png_size(&stem.with_extension("png"));
        assert_eq!((w, h), (1000, 700));
        // A blank 1000x700 PNG compresses to well under 10 kB.
        assert!(len > 10_000, "PNG suspiciously small: {len} bytes");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("Axial strain ε1 (%)"));
        assert!(svg.contains("Deviatoric stress q (kPa)"));
        assert!(svg.contains("σ3 = 100 kPa"), "legend missing");
    }

    #[test]
    fn grain_size_curve_on_log_axis() {
        let dir = temp_dir("gsd");
        let stem = dir.join("grain_size");
        let pts = vec![(4.0, 0.0), (6.0, 30.0), (8.0, 60.0), (12.0, 100.0)];
        line_plot(
            &stem,
            "Grain-size distribution",
            "Particle diameter (mm)",
            "Percent passing (%)",
            &[Series::line("specimen", pts)],
            PlotOptions {
                log_x: true,
                y_range: Some((0.0, 100.0)),
                ..PlotOptions::default()
            },
        )
        .unwrap();
        assert!(png_size(&stem.with_extension("png")).2 > 10_000);
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("Percent passing (%)"));
    }

    #[test]
    fn mohr_plot_has_equal_scales() {
        let dir = temp_dir("mohr");
        let stem = dir.join("mohr");
        let circles: Vec<MohrCircle> = [(100.0, 390.0), (300.0, 1150.0), (500.0, 1900.0)]
            .iter()
            .map(|&(s3, s1)| MohrCircle {
                label: format!("σ3 = {s3} kPa"),
                sigma3_kpa: s3,
                sigma1_kpa: s1,
            })
            .collect();
        mohr_plot(
            &stem,
            "Mohr circles at peak",
            &circles,
            Some(MohrEnvelope {
                friction_angle_deg: 35.0,
                cohesion_kpa: 0.0,
            }),
            PlotOptions::default(),
        )
        .unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("Normal stress σ (kPa)"));
        assert!(svg.contains("φ = 35.0°"));
        assert!(png_size(&stem.with_extension("png")).2 > 10_000);
    }

    #[test]
    fn plotting_area_matches_the_layout() {
        // The equal aspect of Mohr plots relies on knowing the plotting area.
        register_fonts().unwrap();
        let (w, h) = (1000, 700);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let area = root.titled("t", (FONT, TITLE_FONT)).unwrap();
        let chart = ChartBuilder::on(&area)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .unwrap();
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let (ew, eh) = plotting_area_px(area.dim_in_pixel());
        assert!((pw as f64 - ew).abs() <= 2.0, "{pw} vs {ew}");
        assert!((ph as f64 - eh).abs() <= 2.0, "{ph} vs {eh}");
    }

    #[test]
    fn scatter_fit_shows_equation_and_r2() {
        let dir = temp_dir("fit");
        let stem = dir.join("qpeak_d50");
        scatter_fit_plot(
            &stem,
            "Peak strength against D50",
            "D50 (mm)",
            "q_peak (kPa)",
            &[ScatterGroup {
                label: "σ3 = 150 kPa".into(),
                points: vec![(4.0, 435.0), (6.0, 420.0), (8.0, 410.0), (12.0, 380.0)],
                fit: Some(LineFit {
                    slope: -6.7,
                    intercept: 461.0,
                    r_squared: 0.987,
                }),
                error_bars: Vec::new(),
            }],
            PlotOptions::default(),
        )
        .unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(
            svg.contains("y = -6.7 x + 461"),
            "{}",
            &svg[..200.min(svg.len())]
        );
        assert!(svg.contains("R² = 0.987"));
    }

    /// Error bars are drawn (two hollow means and their legend marker more
    /// than without) with a legend entry, and the y axis reaches their ends.
    #[test]
    fn error_bars_are_drawn_with_their_legend_entry() {
        let dir = temp_dir("error-bars");
        let stem = dir.join("bars");
        let points = vec![(4.0, 430.0), (4.0, 440.0), (8.0, 400.0), (8.0, 410.0)];
        let group = |error_bars| ScatterGroup {
            label: "σ3 = 150 kPa".into(),
            points: points.clone(),
            fit: None,
            error_bars,
        };
        let bars = vec![
            ErrorBar {
                x: 4.0,
                mean: 435.0,
                low: 371.5,
                high: 498.5,
            },
            ErrorBar {
                x: 8.0,
                mean: 405.0,
                low: 341.5,
                high: 468.5,
            },
        ];
        scatter_fit_plot(&stem, "t", "d", "q", &[group(bars)], PlotOptions::default()).unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("σ3 = 150 kPa: mean ± 95% interval"));
        let ticks = |svg: &str| -> Vec<f64> {
            svg.split("</text>")
                .filter_map(|t| t.rsplit('>').next()?.trim().parse().ok())
                .collect()
        };
        let top = ticks(&svg).into_iter().fold(f64::MIN, f64::max);
        assert!(top >= 480.0, "the y axis reaches the bars: top tick {top}");
        let circles = |svg: &str| svg.matches("<circle").count();
        let plain = dir.join("plain");
        scatter_fit_plot(
            &plain,
            "t",
            "d",
            "q",
            &[group(Vec::new())],
            PlotOptions::default(),
        )
        .unwrap();
        let plain = std::fs::read_to_string(plain.with_extension("svg")).unwrap();
        assert!(!plain.contains("95% interval"));
        assert_eq!(circles(&svg), circles(&plain) + 3);
        assert!(ticks(&plain).into_iter().fold(f64::MIN, f64::max) < 460.0);
    }

    #[test]
    fn empty_and_degenerate_data_still_plot() {
        let dir = temp_dir("degenerate");
        line_plot(
            &dir.join("empty"),
            "nothing",
            "x",
            "y",
            &[],
            PlotOptions::default(),
        )
        .unwrap();
        line_plot(
            &dir.join("flat"),
            "flat",
            "x",
            "y",
            &[Series::line(
                "a",
                vec![(1.0, 5.0), (1.0, 5.0), (f64::NAN, 1.0)],
            )],
            PlotOptions::default(),
        )
        .unwrap();
    }

    #[test]
    fn ranges_are_sensible() {
        assert_eq!(linear_range(Some((0.5, 400.0))).0, 0.0);
        let (lo, hi) = linear_range(Some((100.0, 110.0)));
        assert!(lo > 90.0 && lo < 100.0 && hi > 110.0);
        let (lo, hi) = linear_range(Some((-0.02, 0.01)));
        assert!(lo < -0.02 && hi > 0.01);
        assert_eq!(tick(0.30000000000000004), "0.3");
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(460.0), "460");
        assert_eq!(
            log_ticks(3.2, 15.0),
            vec![4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
        );
        assert_eq!(
            log_ticks(0.1, 20.0),
            vec![0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0]
        );
    }
}
