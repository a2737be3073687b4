//! PNG plots (line plots, deformed meshes coloured by a cell field, beam shapes).
//!
//! Text needs a TrueType font, which plotters' `ab_glyph` backend does not bundle. One
//! is looked up at run time (`MORPHGEN_FONT`, then common system paths). Without a
//! registered font plotters does not panic but fails every text draw — the caption,
//! tick labels, axis descriptions, the legend, even an empty string — with
//! `FontUnavailable`, which would abort the whole plot. So when no font is found the
//! plots are drawn with no text at all instead of failing.
//!
//! The font is registered under a private family name, not plotters' default
//! "sans-serif": any text drawn without an explicit style then fails loudly in the
//! tests instead of silently depending on the font being present.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::fe::mesh::{HexMesh, Mesh};
use crate::scene::Quantity;

/// A named polyline or data series.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

pub(super) const SIZE: (u32, u32) = (900, 600);
const FONT_FAMILY: &str = "morphgen-sans";
const COLORBAR_WIDTH: u32 = 150;
/// Matplotlib's tab10: distinguishable lines for a handful of series.
pub(super) const PALETTE: [RGBColor; 10] = [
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
/// Viridis sampled at nine equally spaced points; linear interpolation between them is
/// visually indistinguishable from the full table.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (72, 40, 120),
    (62, 73, 137),
    (49, 104, 142),
    (38, 130, 142),
    (31, 158, 137),
    (53, 183, 121),
    (110, 206, 88),
    (253, 231, 37),
];

/// The text of a picture as the plotting code drew it (title, axis descriptions, legend
/// entries, colour bar label, and the same for each panel of a grid), so labels can be
/// checked without reading pixels. `text` is false when no font was found and the
/// picture holds no text at all.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Drawn {
    #[serde(skip_serializing_if = "String::is_empty")]
    pub title: String,
    #[serde(skip_serializing_if = "String::is_empty")]
    pub x_axis: String,
    #[serde(skip_serializing_if = "String::is_empty")]
    pub y_axis: String,
    /// Extent of the data in drawn units (after the axis scale), [min, max].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_range: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_range: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub legend: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub colorbar: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub panels: Vec<Drawn>,
    pub text: bool,
}

impl Drawn {
    fn new<'a>(
        title: &str,
        x: &Quantity,
        y: &Quantity,
        font: Option<&'static str>,
        points: impl Iterator<Item = &'a (f64, f64)>,
    ) -> Self {
        let b = bounds(points);
        Drawn {
            title: title.into(),
            x_axis: x.label(),
            y_axis: y.label(),
            x_range: Some([b[0], b[1]]),
            y_range: Some([b[2], b[3]]),
            text: font.is_some(),
            ..Drawn::default()
        }
    }
}

/// Line plot of several series with axes, labels and a legend (text only when a font
/// is available). Ranges are automatic with a small margin; the points are in stored
/// units and drawn times each axis's scale.
pub fn line_plot(path: &Path, title: &str, x: &Quantity, y: &Quantity, series: &[Series]) -> Result<Drawn, String> {
    check_series("line_plot", series)?;
    let series = scaled(series, x, y);
    let mut drawn = Drawn::new(title, x, y, font(), series.iter().flat_map(|s| s.points.iter()));
    drawn.legend = legend(&series, font());
    render_png(path, |root| draw_line_plot(root, font(), title, &x.label(), &y.label(), &series, false))?;
    Ok(drawn)
}

/// Line plots stacked one above the other, sharing the quantity on x, each panel with its
/// own y quantity and series (text only when a font is available).
pub fn stacked_line_plots(
    path: &Path,
    title: &str,
    x: &Quantity,
    panels: &[(Quantity, Vec<Series>)],
) -> Result<Drawn, String> {
    if panels.is_empty() {
        return Err("stacked_line_plots: no panels".into());
    }
    let f = font();
    let mut drawn = Drawn { title: title.into(), text: f.is_some(), ..Drawn::default() };
    let mut scaled_panels = Vec::with_capacity(panels.len());
    for (y, series) in panels {
        check_series("stacked_line_plots", series)?;
        let series = scaled(series, x, y);
        let mut d = Drawn::new(&y.name, x, y, f, series.iter().flat_map(|s| s.points.iter()));
        d.legend = legend(&series, f);
        drawn.panels.push(d);
        scaled_panels.push((y.label(), series));
    }
    let size = (SIZE.0, 320 * panels.len() as u32 + 50);
    render_png_sized(path, size, |root| {
        root.fill(&WHITE).map_err(draw_err)?;
        let area = titled(root, f, title)?;
        for (cell, ((y_label, series), (y, _))) in
            area.split_evenly((panels.len(), 1)).iter().zip(scaled_panels.iter().zip(panels))
        {
            draw_line_plot(cell, f, &y.name, &x.label(), y_label, series, false)?;
        }
        Ok(())
    })?;
    Ok(drawn)
}

/// The deformed mesh (x + u), each element filled with the colour of its
/// `cell_values` entry on a viridis scale, with a colour bar labelled with `field`.
/// The geometry keeps its aspect ratio (`x` and `y` must share a scale).
#[allow(clippy::too_many_arguments)]
pub fn field_plot(
    path: &Path,
    title: &str,
    mesh: &Mesh,
    displacement: &[f64],
    cell_values: &[f64],
    x: &Quantity,
    y: &Quantity,
    field: &Quantity,
) -> Result<Drawn, String> {
    let mut polygons = deformed_polygons(mesh, displacement)?;
    check_values("field_plot: cell value", cell_values, mesh.n_elements())?;
    for p in polygons.iter_mut().flatten() {
        *p = (p.0 * x.scale, p.1 * y.scale);
    }
    let values: Vec<f64> = cell_values.iter().map(|v| v * field.scale).collect();
    let mut drawn = Drawn::new(title, x, y, font(), polygons.iter().flatten());
    drawn.colorbar = Some(field.label());
    render_png(path, |root| {
        draw_field_plot(root, font(), title, &polygons, &values, [&x.label(), &y.label(), &field.label()])
    })?;
    Ok(drawn)
}

/// The 12 outer edges of a brick mesh's domain, deformed by `u` (ux, uy, uz per node) and
/// projected onto the reference axes `axes` (0 = x, 1 = y, 2 = z), through every node
/// along each edge so curved edges stay curved: the series [`shape_plot`] draws a 3-D
/// body with (a side view x–z shows a plate's bending, x–y its plan).
pub fn hex_outline(mesh: &HexMesh, u: &[f64], axes: (usize, usize)) -> Vec<Series> {
    let [gx, gy, gz] = mesh.grid;
    let last = [gx - 1, gy - 1, gz - 1];
    let mut out = Vec::with_capacity(12);
    for along in 0..3 {
        let (a, b) = ((along + 1) % 3, (along + 2) % 3);
        for (ea, eb) in [(0, 0), (last[a], 0), (last[a], last[b]), (0, last[b])] {
            let points = (0..=last[along])
                .map(|t| {
                    let mut ijk = [0; 3];
                    ijk[along] = t;
                    ijk[a] = ea;
                    ijk[b] = eb;
                    let n = mesh.grid_node(ijk[0], ijk[1], ijk[2]);
                    let x = mesh.nodes[n];
                    (x[axes.0] + u[3 * n + axes.0], x[axes.1] + u[3 * n + axes.1])
                })
                .collect();
            out.push(Series { label: String::new(), points });
        }
    }
    out
}

/// Several polylines (e.g. beam midlines at chosen temperatures) with equal aspect ratio.
pub fn shape_plot(path: &Path, title: &str, x: &Quantity, y: &Quantity, series: &[Series]) -> Result<Drawn, String> {
    check_series("shape_plot", series)?;
    let series = scaled(series, x, y);
    let mut drawn = Drawn::new(title, x, y, font(), series.iter().flat_map(|s| s.points.iter()));
    drawn.legend = legend(&series, font());
    render_png(path, |root| draw_line_plot(root, font(), title, &x.label(), &y.label(), &series, true))?;
    Ok(drawn)
}

fn scaled(series: &[Series], x: &Quantity, y: &Quantity) -> Vec<Series> {
    series
        .iter()
        .map(|s| Series {
            label: s.label.clone(),
            points: s.points.iter().map(|p| (p.0 * x.scale, p.1 * y.scale)).collect(),
        })
        .collect()
}

/// The legend entries [`draw_line_plot`] draws.
fn legend(series: &[Series], font: Option<&'static str>) -> Vec<String> {
    if font.is_none() {
        return Vec::new();
    }
    series.iter().filter(|s| !s.label.is_empty()).map(|s| s.label.clone()).collect()
}

/// The registered font family, if a usable font was found. Loaded once per process
/// because registration leaks the font bytes (plotters wants `&'static [u8]`).
pub(super) fn font() -> Option<&'static str> {
    static FONT: OnceLock<Option<&'static str>> = OnceLock::new();
    *FONT.get_or_init(load_font)
}

fn load_font() -> Option<&'static str> {
    const PATHS: [&str; 12] = [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
        "/usr/share/fonts/truetype/liberation2/LiberationSans-Regular.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
        "/usr/share/fonts/liberation/LiberationSans-Regular.ttf",
        "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
        "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
        "/usr/share/fonts/noto/NotoSans-Regular.ttf",
        "/System/Library/Fonts/Supplemental/Arial.ttf",
        "C:\\Windows\\Fonts\\arial.ttf",
    ];
    let from_env = std::env::var_os("MORPHGEN_FONT").map(PathBuf::from);
    if let Some(p) = &from_env {
        if try_register(p) {
            return Some(FONT_FAMILY);
        }
        eprintln!("morphgen: MORPHGEN_FONT={} is not a usable TrueType font; trying system fonts", p.display());
    }
    if PATHS.iter().any(|p| try_register(Path::new(p))) {
        return Some(FONT_FAMILY);
    }
    eprintln!("morphgen: no TrueType font found (set MORPHGEN_FONT); plots are drawn without text");
    None
}

fn try_register(path: &Path) -> bool {
    // Guards against leaking something huge when the variable points at the wrong file.
    const MAX_FONT_BYTES: u64 = 64 << 20;
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() && m.len() <= MAX_FONT_BYTES => {}
        _ => return false,
    }
    let Ok(bytes) = std::fs::read(path) else {
        return false;
    };
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, bytes).is_ok()
}

/// Draws into a temporary PNG next to `path` and renames it into place on success.
fn render_png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    render_png_sized(path, SIZE, draw)
}

/// [`render_png`] for a picture of `size` pixels.
pub(super) fn render_png_sized(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    let tmp = crate::atomic::temp_sibling(path, "png").map_err(|e| e.to_string())?;
    crate::atomic::replace(path, &tmp, false, |tmp| {
        // The backend saves itself when dropped, even after a failed draw, so it must
        // be gone (end of this closure) before a failed write's temporary file is removed.
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        draw(&root).map_err(std::io::Error::other)?;
        root.present().map_err(std::io::Error::other)
    })
    .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

pub(super) fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    format!("plot drawing failed: {e}")
}

pub(super) fn text(font: &'static str, size: f64) -> TextStyle<'static> {
    TextStyle::from((font, size).into_font())
}

fn check_series(what: &str, series: &[Series]) -> Result<(), String> {
    for s in series {
        if let Some((i, p)) = s.points.iter().enumerate().find(|(_, p)| !p.0.is_finite() || !p.1.is_finite()) {
            return Err(format!("{what}: series {:?} point {i} is not finite: ({}, {})", s.label, p.0, p.1));
        }
    }
    if series.iter().all(|s| s.points.is_empty()) {
        return Err(format!("{what}: no data points to plot"));
    }
    Ok(())
}

fn check_values(what: &str, values: &[f64], expected: usize) -> Result<(), String> {
    if values.len() != expected {
        return Err(format!("{what}s: {} given, expected {expected}", values.len()));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!("{what} {i} is not finite: {}", values[i]));
    }
    Ok(())
}

/// Element outlines in the deformed configuration, validated so drawing cannot index
/// out of bounds or meet a NaN.
fn deformed_polygons(mesh: &Mesh, displacement: &[f64]) -> Result<Vec<Vec<(f64, f64)>>, String> {
    let npe = mesh.order.nodes_per_element();
    let n = mesh.n_elements();
    if n == 0 {
        return Err("field_plot: the mesh has no elements".into());
    }
    if mesh.connectivity.len() != npe * n {
        return Err(format!(
            "field_plot: connectivity has {} entries, expected {npe} × {n} elements",
            mesh.connectivity.len()
        ));
    }
    check_values("field_plot: displacement value", displacement, 2 * mesh.n_nodes())?;
    // Corner, edge nodes, corner, … so curved (deformed) edges stay curved.
    let boundary = mesh.order.boundary_loop();
    let mut polygons = Vec::with_capacity(n);
    for e in 0..n {
        let nodes = mesh.element(e);
        let mut poly = Vec::with_capacity(boundary.len());
        for &k in boundary {
            let id = nodes[k];
            let p = mesh.nodes.get(id).ok_or_else(|| format!("field_plot: element {e} refers to missing node {id}"))?;
            let q = (p[0] + displacement[2 * id], p[1] + displacement[2 * id + 1]);
            if !q.0.is_finite() || !q.1.is_finite() {
                return Err(format!("field_plot: node {id} has a non-finite deformed position {q:?}"));
            }
            poly.push(q);
        }
        polygons.push(poly);
    }
    Ok(polygons)
}

/// Data range with a 5 % margin; a degenerate (single value) range is widened around
/// the value so plotters gets a non-empty interval.
pub(super) fn padded_range(lo: f64, hi: f64) -> Result<Range<f64>, String> {
    let span = hi - lo;
    if !span.is_finite() {
        return Err(format!("data range [{lo}, {hi}] is too large to plot"));
    }
    let scale = lo.abs().max(hi.abs());
    let pad = if span > 1e-12 * scale {
        0.05 * span
    } else if scale > 0.0 {
        0.05 * scale
    } else {
        1.0
    };
    Ok(lo - pad..hi + pad)
}

fn bounds<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for p in points {
        b[0] = b[0].min(p.0);
        b[1] = b[1].max(p.0);
        b[2] = b[2].min(p.1);
        b[3] = b[3].max(p.1);
    }
    b
}

/// Widens the padded ranges so that one data unit has the same length in pixels on
/// both axes of a plotting area of `pixels`.
fn equal_aspect(b: [f64; 4], pixels: (u32, u32)) -> Result<(Range<f64>, Range<f64>), String> {
    let span = (b[1] - b[0]).max(b[3] - b[2]);
    let (cx, cy) = (0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]));
    // A common span for both axes keeps a flat beam (zero height) from collapsing.
    let x = padded_range(cx - 0.5 * span, cx + 0.5 * span)?;
    let half = 0.5 * (x.end - x.start);
    let (pw, ph) = (pixels.0.saturating_sub(1).max(1) as f64, pixels.1.saturating_sub(1).max(1) as f64);
    let per_px = (2.0 * half / pw).max(2.0 * half / ph);
    if !per_px.is_finite() {
        return Err(format!("geometry extent {b:?} is too large to plot"));
    }
    Ok((cx - 0.5 * per_px * pw..cx + 0.5 * per_px * pw, cy - 0.5 * per_px * ph..cy + 0.5 * per_px * ph))
}

/// Tick labels with as many decimals as the tick spacing needs (plotters' default shows
/// float noise such as 0.30000000000000004). Exponent form for tiny or huge values,
/// unless the data sit on a large offset (1e7 + small changes), where only fixed point
/// can show the differences.
pub(super) fn tick_formatter(r: &Range<f64>) -> impl Fn(&f64) -> String + use<> {
    // Plotters' tick steps are 1, 2 or 5 × 10^e with at most ~10 ticks, so a tenth of
    // the span bounds the decimal exponent that the labels need.
    let step = ((r.end - r.start).abs() / 10.0).max(f64::MIN_POSITIVE);
    let mag = r.start.abs().max(r.end.abs()).max(step);
    let step_exp = step.log10().floor();
    let decimals = (-step_exp).clamp(0.0, 17.0) as usize;
    let int_digits = mag.log10().floor().max(0.0) as usize + 1;
    let fixed = mag >= 1e-3 && (mag < 1e5 || decimals > 0) && int_digits + decimals <= 12;
    let mantissa = (mag.log10().floor() - step_exp).clamp(0.0, 12.0) as usize;
    move |&v| {
        if v.abs() <= step * 1e-6 {
            "0".to_string()
        } else if fixed {
            format!("{v:.decimals$}")
        } else {
            format!("{v:.mantissa$e}")
        }
    }
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Puts the title above `root` and returns the area left for the chart.
pub(super) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, String> {
    match font {
        Some(f) if !title.is_empty() => root.titled(title, text(f, 24.0)).map_err(draw_err),
        _ => Ok(root.margin(10, 0, 0, 0)),
    }
}

/// One chart layout for all plots, `left` pixels for the y tick labels. Building without
/// a caption draws nothing, so it can also be called on a throw-away basis to measure
/// the plotting area.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    left: u32,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    let bottom = if font.is_some() { 50 } else { 10 };
    ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(x, y)
        .map_err(draw_err)
}

/// Width of the y label area: long tick labels (1.0000005e7) would otherwise run into
/// the axis description.
fn y_label_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    y: &Range<f64>,
) -> Result<u32, String> {
    let Some(f) = font else { return Ok(10) };
    let fmt = tick_formatter(y);
    let style = text(f, 15.0);
    let mut widest = 0;
    for v in [y.start, 0.5 * (y.start + y.end), y.end] {
        widest = widest.max(area.estimate_text_size(&fmt(&v), &style).map_err(draw_err)?.0);
    }
    Ok((widest + 45).max(60))
}

/// Ranges and y label width for an equal-aspect chart of the box `b`.
fn equal_aspect_layout<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    b: [f64; 4],
) -> Result<(u32, Range<f64>, Range<f64>), String> {
    let ranges = |left: u32| -> Result<(Range<f64>, Range<f64>), String> {
        let probe = build_chart(area, font, left, 0.0..1.0, 0.0..1.0)?;
        equal_aspect(b, probe.plotting_area().dim_in_pixel())
    };
    // The label width depends on the range and the range on the plotting area; the
    // second pass only ever widens the labels, which keeps them from overlapping.
    let guess = y_label_width(area, font, &padded_range(b[2], b[3])?)?;
    let (_, y) = ranges(guess)?;
    let left = guess.max(y_label_width(area, font, &y)?);
    let (x, y) = ranges(left)?;
    Ok((left, x, y))
}

fn draw_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    font: Option<&'static str>,
    x_label: &str,
    y_label: &str,
) -> Result<(), String> {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (xf, yf) = (tick_formatter(&xr), tick_formatter(&yr));
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(RGBColor(235, 235, 235)).bold_line_style(RGBColor(210, 210, 210));
    match font {
        Some(f) => mesh
            .label_style(text(f, 15.0))
            .axis_desc_style(text(f, 17.0))
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf),
        // Grid lines come with tick labels in plotters; with no font there are neither.
        None => mesh.x_labels(0).y_labels(0),
    };
    mesh.draw().map_err(draw_err)
}

fn draw_line_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    equal: bool,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(draw_err)?;
    let area = titled(root, font, title)?;
    let b = bounds(series.iter().flat_map(|s| s.points.iter()));
    let (left, xr, yr) = if equal {
        equal_aspect_layout(&area, font, b)?
    } else {
        let y = padded_range(b[2], b[3])?;
        (y_label_width(&area, font, &y)?, padded_range(b[0], b[1])?, y)
    };
    let mut chart = build_chart(&area, font, left, xr, yr)?;
    draw_mesh(&mut chart, font, x_label, y_label)?;
    let mut labelled = false;
    for (i, s) in series.iter().enumerate() {
        let style = PALETTE[i % PALETTE.len()].stroke_width(2);
        let anno = chart.draw_series(LineSeries::new(s.points.iter().copied(), style)).map_err(draw_err)?;
        if font.is_some() && !s.label.is_empty() {
            labelled = true;
            anno.label(s.label.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
        // Markers make sparse series readable and a single point visible at all.
        if s.points.len() <= 30 {
            let markers = s.points.iter().map(|&p| Circle::new(p, 3, style.filled()));
            chart.draw_series(markers).map_err(draw_err)?;
        }
    }
    if let (Some(f), true) = (font, labelled) {
        chart
            .configure_series_labels()
            .label_font(text(f, 15.0))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

fn viridis(t: f64) -> RGBColor {
    // NaN goes to the bottom of the scale rather than producing garbage.
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Position of `v` on the colour scale; halved terms keep ±1e308 data from overflowing.
fn scale_position(v: f64, lo: f64, hi: f64) -> f64 {
    let span = 0.5 * hi - 0.5 * lo;
    if span > 0.0 { (0.5 * v - 0.5 * lo) / span } else { 0.5 }
}

pub(super) fn format_value(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

fn draw_field_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    title: &str,
    polygons: &[Vec<(f64, f64)>],
    values: &[f64],
    [x_label, y_label, field_label]: [&str; 3],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(draw_err)?;
    let area = titled(root, font, title)?;
    let (w, _) = area.dim_in_pixel();
    let (main, bar) = area.split_horizontally(w.saturating_sub(COLORBAR_WIDTH));

    let (left, xr, yr) = equal_aspect_layout(&main, font, bounds(polygons.iter().flatten()))?;
    let mut chart = build_chart(&main, font, left, xr, yr)?;
    let pixels = chart.plotting_area().dim_in_pixel();
    draw_mesh(&mut chart, font, x_label, y_label)?;

    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // Dark edges only where elements are big enough for them not to hide the colours.
    let px_per_element = (pixels.0 as f64 * pixels.1 as f64 / polygons.len() as f64).sqrt();
    let edges = px_per_element >= 10.0;
    for (poly, &v) in polygons.iter().zip(values) {
        let color = viridis(scale_position(v, lo, hi));
        let mut closed = poly.clone();
        closed.push(poly[0]);
        // Outlining in the fill colour closes the hairline gaps polygon filling leaves
        // between neighbours.
        let outline = if edges { BLACK.mix(0.35).stroke_width(1) } else { color.stroke_width(1) };
        chart.draw_series([Polygon::new(poly.clone(), color.filled())]).map_err(draw_err)?;
        chart.draw_series([PathElement::new(closed, outline)]).map_err(draw_err)?;
    }
    draw_colorbar(&bar, font, lo, hi, field_label)
}

fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    font: Option<&'static str>,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let (x0, x1) = (15, 45);
    let (y0, y1) = (60, h as i32 - 65);
    if y1 <= y0 || (w as i32) < x1 {
        return Ok(());
    }
    for y in y0..y1 {
        let t = (y1 - 1 - y) as f64 / (y1 - 1 - y0).max(1) as f64;
        area.draw(&Rectangle::new([(x0, y), (x1, y + 1)], viridis(t).filled())).map_err(draw_err)?;
    }
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1))).map_err(draw_err)?;
    let Some(f) = font else { return Ok(()) };

    if !label.is_empty() {
        // Shrink a long label until it fits the bar column rather than clipping it.
        let mut size = 16.0;
        let mut style = text(f, size);
        while size > 8.0 && area.estimate_text_size(label, &style).map_err(draw_err)?.0 + 6 > w {
            size -= 1.0;
            style = text(f, size);
        }
        let style = style.pos(Pos::new(HPos::Left, VPos::Bottom));
        area.draw(&Text::new(label.to_string(), (5, y0 - 20), style)).map_err(draw_err)?;
    }
    let ticks = if hi > lo { 5 } else { 1 };
    let style = text(f, 13.0).pos(Pos::new(HPos::Left, VPos::Center));
    for k in 0..ticks {
        let t = if ticks == 1 { 0.5 } else { k as f64 / (ticks - 1) as f64 };
        let y = y1 - 1 - (t * (y1 - 1 - y0) as f64).round() as i32;
        let v = if k == 0 {
            lo
        } else if k == ticks - 1 {
            hi
        } else {
            lo + t * (hi - lo)
        };
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 4, y)], BLACK.stroke_width(1))).map_err(draw_err)?;
        area.draw(&Text::new(format_value(v), (x1 + 7, y), style.clone())).map_err(draw_err)?;
    }
    let small = text(f, 12.0).pos(Pos::new(HPos::Left, VPos::Top));
    area.draw(&Text::new(format!("max {}", format_value(hi)), (5, y1 + 10), small.clone())).map_err(draw_err)?;
    area.draw(&Text::new(format!("min {}", format_value(lo)), (5, y1 + 28), small)).map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::mesh::{Axis, Order};

    struct TestDir(PathBuf);

    impl TestDir {
        fn new(name: &str) -> Self {
            let dir = std::env::temp_dir().join(format!("morphgen-plot-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            TestDir(dir)
        }
    }

    impl Drop for TestDir {
        fn drop(&mut self) {
            // MORPHGEN_KEEP_PLOTS keeps the images for looking at them.
            if std::env::var_os("MORPHGEN_KEEP_PLOTS").is_none() {
                let _ = std::fs::remove_dir_all(&self.0);
            } else {
                eprintln!("plots kept in {}", self.0.display());
            }
        }
    }

    fn check_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
        assert!(bytes.len() > 3000, "{} is suspiciously small ({} bytes)", path.display(), bytes.len());
        let dir = path.parent().unwrap();
        let leftovers: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp."))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    /// Renders into memory so the pixels can be inspected without a PNG decoder.
    fn render(draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>) -> Vec<u8> {
        let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
            draw(&root).unwrap();
            root.present().unwrap();
        }
        buf
    }

    fn pixel(buf: &[u8], x: u32, y: u32) -> (u8, u8, u8) {
        let i = ((y * SIZE.0 + x) * 3) as usize;
        (buf[i], buf[i + 1], buf[i + 2])
    }

    fn count(buf: &[u8], f: impl Fn((u8, u8, u8)) -> bool) -> usize {
        buf.chunks(3).filter(|p| f((p[0], p[1], p[2]))).count()
    }

    fn dark(p: (u8, u8, u8)) -> bool {
        p.0 < 80 && p.1 < 80 && p.2 < 80
    }

    fn q(name: &str, unit: &str) -> Quantity {
        Quantity::new(name, unit)
    }

    fn sample_series() -> Vec<Series> {
        vec![
            Series { label: "heating".into(), points: (0..50).map(|i| (i as f64, (i as f64 * 0.2).sin())).collect() },
            Series { label: "cooling".into(), points: (0..10).map(|i| (5.0 * i as f64, 0.1 * i as f64)).collect() },
        ]
    }

    fn mesh(order: Order) -> Mesh {
        let x = Axis::from_widths(0.0, &[1.0, 1.0], &[6, 6]);
        let y = Axis::uniform(0.0, 0.25, 3);
        Mesh::structured(&x, &y, order, |i, _| i as u32)
    }

    /// Bends the strip into an arc so the plot shows a real deformation.
    fn bend(m: &Mesh) -> Vec<f64> {
        let r = 2.0 / std::f64::consts::PI;
        m.nodes
            .iter()
            .flat_map(|p| {
                let (th, rr) = (p[0] / r, r - p[1]);
                [rr * th.sin() - p[0], r - rr * th.cos() - p[1]]
            })
            .collect()
    }

    #[test]
    fn line_plot_writes_png() {
        let dir = TestDir::new("line");
        let path = dir.0.join("line.png");
        line_plot(&path, "Tip deflection", &q("temperature", "°C"), &q("deflection", "mm"), &sample_series()).unwrap();
        check_png(&path);
        let buf = render(|r| draw_line_plot(r, font(), "t", "x", "y", &sample_series(), false));
        let blue = count(&buf, |p| p == (31, 119, 180));
        let orange = count(&buf, |p| p == (255, 127, 14));
        assert!(blue > 500 && orange > 200, "series not drawn: {blue} {orange}");
    }

    #[test]
    fn pictures_describe_their_labels_and_scaled_extent() {
        let dir = TestDir::new("describe");
        // A 2 mm deflection stored in metres, drawn in mm against °C.
        let series = [
            Series {
                label: "heating".into(),
                points: (0..=10).map(|i| (20.0 + 6.0 * i as f64, 2e-4 * i as f64)).collect(),
            },
            Series { label: "cooling".into(), points: vec![(80.0, 2e-3), (20.0, 1e-3)] },
        ];
        let x = Quantity::new("bottom temperature T_B", "°C");
        let y = Quantity::mm("tip deflection");
        let d = line_plot(&dir.0.join("l.png"), "Tip deflection at T_B/T_NI = 1.25", &x, &y, &series).unwrap();
        check_png(&dir.0.join("l.png"));
        assert_eq!(d.title, "Tip deflection at T_B/T_NI = 1.25");
        assert_eq!((d.x_axis.as_str(), d.y_axis.as_str()), ("bottom temperature T_B (°C)", "tip deflection (mm)"));
        assert_eq!(d.x_range, Some([20.0, 80.0]));
        let [lo, hi] = d.y_range.unwrap();
        assert!(lo == 0.0 && (hi - 2.0).abs() < 1e-12, "deflection drawn in mm: {lo}..{hi}");
        assert_eq!(d.text, font().is_some());
        if d.text {
            assert_eq!(d.legend, ["heating", "cooling"]);
        } else {
            assert!(d.legend.is_empty(), "no legend is drawn without a font");
        }

        let m = mesh(Order::Linear);
        let vals: Vec<f64> = (0..m.n_elements()).map(|e| 1e5 * (1 + e) as f64).collect();
        let g = Quantity::scaled("shear modulus G", "MPa", 1e-6);
        let (mx, my) = (Quantity::mm("x"), Quantity::mm("y"));
        // The 2 × 0.25 test strip read as metres is a 2000 mm × 250 mm body in the picture.
        let d = field_plot(&dir.0.join("f.png"), "G", &m, &vec![0.0; 2 * m.n_nodes()], &vals, &mx, &my, &g).unwrap();
        assert_eq!(d.colorbar.as_deref(), Some("shear modulus G (MPa)"));
        assert_eq!((d.x_axis.as_str(), d.y_axis.as_str()), ("x (mm)", "y (mm)"));
        assert_eq!((d.x_range, d.y_range), (Some([0.0, 2000.0]), Some([0.0, 250.0])));
        assert!(d.legend.is_empty());
        let d = shape_plot(&dir.0.join("s.png"), "Midlines", &mx, &my, &series).unwrap();
        assert_eq!(d.x_range, Some([20_000.0, 80_000.0]));
    }

    #[test]
    fn text_is_drawn_only_with_a_font() {
        let Some(f) = font() else {
            eprintln!("no font on this machine; only the no-text path is tested");
            return;
        };
        let with = render(|r| draw_line_plot(r, Some(f), "Title", "x", "y", &sample_series(), false));
        let without = render(|r| draw_line_plot(r, None, "Title", "x", "y", &sample_series(), false));
        // The title band is white without a font and holds dark glyphs with one.
        let band = |buf: &[u8]| {
            (0..SIZE.0).flat_map(|x| (0..25).map(move |y| (x, y))).filter(|&(x, y)| dark(pixel(buf, x, y))).count()
        };
        assert!(band(&with) > 50, "no title text drawn");
        assert_eq!(band(&without), 0);
        assert!(count(&with, dark) > count(&without, dark) + 1000);
    }

    #[test]
    fn plots_without_font_have_no_text_and_do_not_fail() {
        // "sans-serif" is never registered (see the module docs), so any stray default
        // text in the no-font path would make these calls fail.
        let s = sample_series();
        let buf = render(|r| draw_line_plot(r, None, "Title", "x", "y", &s, false));
        assert!(count(&buf, |p| p != (255, 255, 255)) > 2000);
        render(|r| draw_line_plot(r, None, "Title", "x", "y", &s, true));
        let m = mesh(Order::Quadratic);
        let polys = deformed_polygons(&m, &bend(&m)).unwrap();
        let vals: Vec<f64> = (0..m.n_elements()).map(|e| e as f64).collect();
        render(|r| draw_field_plot(r, None, "Title", &polys, &vals, ["x", "y", "phi"]));
    }

    #[test]
    fn plotters_fails_on_text_without_a_registered_font() {
        // The reason for the no-font path: an unknown family is an error, not a panic.
        let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        let style = TextStyle::from(("morphgen-test-no-such-font", 12.0).into_font());
        assert!(root.draw(&Text::new("hi", (5, 5), style)).is_err());
    }

    #[test]
    fn degenerate_ranges_are_fine() {
        let dir = TestDir::new("degenerate");
        let one = [Series { label: "one".into(), points: vec![(3.0, 4.0)] }];
        line_plot(&dir.0.join("one.png"), "single point", &q("x", "m"), &q("y", "m"), &one).unwrap();
        let flat = [Series { label: "flat".into(), points: (0..5).map(|i| (i as f64, 0.0)).collect() }];
        line_plot(&dir.0.join("flat.png"), "constant", &q("x", "m"), &q("y", "m"), &flat).unwrap();
        let tiny = [Series { label: "".into(), points: (0..5).map(|i| (i as f64 * 1e-9, 1e7 + i as f64)).collect() }];
        line_plot(&dir.0.join("tiny.png"), "", &q("x", "m"), &q("y", "m"), &tiny).unwrap();
        shape_plot(&dir.0.join("shape_one.png"), "point", &q("x", "m"), &q("y", "m"), &one).unwrap();
        shape_plot(&dir.0.join("shape_flat.png"), "flat beam", &q("x", "m"), &q("y", "m"), &flat).unwrap();
        for n in ["one", "flat", "tiny", "shape_one", "shape_flat"] {
            check_png(&dir.0.join(format!("{n}.png")));
        }
        let buf = render(|r| draw_line_plot(r, font(), "", "x", "y", &one, false));
        assert!(count(&buf, |p| p == (31, 119, 180)) > 10, "single point marker missing");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let dir = TestDir::new("bad");
        let path = dir.0.join("bad.png");
        let nan = [Series { label: "broken".into(), points: vec![(0.0, 1.0), (1.0, f64::NAN)] }];
        let err = line_plot(&path, "t", &q("x", "m"), &q("y", "m"), &nan).unwrap_err();
        assert!(err.contains("broken") && err.contains("point 1"), "{err}");
        assert!(shape_plot(&path, "t", &q("x", "m"), &q("y", "m"), &nan).is_err());
        assert!(line_plot(&path, "t", &q("x", "m"), &q("y", "m"), &[]).is_err());
        let huge = [Series { label: "h".into(), points: vec![(-f64::MAX, 0.0), (f64::MAX, 1.0)] }];
        assert!(line_plot(&path, "t", &q("x", "m"), &q("y", "m"), &huge).is_err());

        let m = mesh(Order::Linear);
        let u = vec![0.0; 2 * m.n_nodes()];
        let mut vals = vec![1.0; m.n_elements()];
        assert!(
            field_plot(&path, "t", &m, &u[1..], &vals, &q("x", "m"), &q("y", "m"), &q("f", "1"))
                .unwrap_err()
                .contains("displacement")
        );
        assert!(
            field_plot(&path, "t", &m, &u, &vals[1..], &q("x", "m"), &q("y", "m"), &q("f", "1"))
                .unwrap_err()
                .contains("cell value")
        );
        vals[3] = f64::INFINITY;
        assert!(
            field_plot(&path, "t", &m, &u, &vals, &q("x", "m"), &q("y", "m"), &q("f", "1"))
                .unwrap_err()
                .contains("cell value 3")
        );
        let mut u_nan = u.clone();
        u_nan[7] = f64::NAN;
        assert!(
            field_plot(&path, "t", &m, &u_nan, &vec![1.0; m.n_elements()], &q("x", "m"), &q("y", "m"), &q("f", "1"))
                .unwrap_err()
                .contains("displacement")
        );
        let missing_dir = dir.0.join("no/such/dir/x.png");
        assert!(line_plot(&missing_dir, "t", &q("x", "m"), &q("y", "m"), &sample_series()).is_err());
        assert_eq!(std::fs::read_dir(&dir.0).unwrap().count(), 0, "nothing may be written");
    }

    #[test]
    fn field_plot_q4_and_q9() {
        let dir = TestDir::new("field");
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let m = mesh(order);
            let u = bend(&m);
            let vals: Vec<f64> = (0..m.n_elements()).map(|e| m.nodes[m.element(e)[0]][0]).collect();
            let path = dir.0.join(format!("field_{order:?}.png"));
            field_plot(&path, "Bent strip", &m, &u, &vals, &q("x", "m"), &q("y", "m"), &q("reference x", "m")).unwrap();
            check_png(&path);
            let polys = deformed_polygons(&m, &u).unwrap();
            let buf = render(|r| draw_field_plot(r, font(), "t", &polys, &vals, ["x", "y", "x"]));
            // Both ends of the scale appear in the elements (left part of the image).
            let main_w = SIZE.0 - COLORBAR_WIDTH;
            let near = |a: (u8, u8, u8), b: (u8, u8, u8)| {
                (a.0 as i32 - b.0 as i32).abs() + (a.1 as i32 - b.1 as i32).abs() + (a.2 as i32 - b.2 as i32).abs() < 12
            };
            let in_main = |c: (u8, u8, u8)| {
                (0..main_w)
                    .flat_map(|x| (0..SIZE.1).map(move |y| (x, y)))
                    .filter(|&(x, y)| near(pixel(&buf, x, y), c))
                    .count()
            };
            assert!(in_main((68, 1, 84)) > 100, "minimum colour missing");
            assert!(in_main((253, 231, 37)) > 100, "maximum colour missing");
        }
        let keep = TestDir::new("shape");
        let beams: Vec<Series> = [0.0, 0.5, 1.0]
            .iter()
            .map(|&k| Series {
                label: format!("T = {}", 20.0 + 60.0 * k),
                points: (0..=40)
                    .map(|i| {
                        let s = i as f64 / 40.0 * 2.0;
                        if k == 0.0 {
                            (s, 0.0)
                        } else {
                            let r = 1.0 / (k * 1.5);
                            (r * (s / r).sin(), r - r * (s / r).cos())
                        }
                    })
                    .collect(),
            })
            .collect();
        shape_plot(&keep.0.join("shape.png"), "Midlines", &q("x", "m"), &q("y", "m"), &beams).unwrap();
        check_png(&keep.0.join("shape.png"));
    }

    #[test]
    fn field_plot_keeps_aspect_ratio() {
        // Undeformed 2 × 0.25 strip, one value: its pixel box must be 8 : 1.
        let m = mesh(Order::Linear);
        let u = vec![0.0; 2 * m.n_nodes()];
        let vals = vec![5.0; m.n_elements()];
        let polys = deformed_polygons(&m, &u).unwrap();
        for f in [font(), None] {
            let buf = render(|r| draw_field_plot(r, f, "t", &polys, &vals, ["x", "y", "x"]));
            let mid = viridis(0.5);
            let (mut x0, mut x1, mut y0, mut y1) = (u32::MAX, 0, u32::MAX, 0);
            for y in 0..SIZE.1 {
                for x in 0..SIZE.0 - COLORBAR_WIDTH {
                    if pixel(&buf, x, y) == (mid.0, mid.1, mid.2) {
                        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                    }
                }
            }
            let ratio = (x1 - x0 + 1) as f64 / (y1 - y0 + 1) as f64;
            assert!((ratio - 8.0).abs() < 0.5, "aspect ratio {ratio} ({x0}..{x1} × {y0}..{y1})");
        }
    }

    #[test]
    fn helpers() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
        assert_eq!(scale_position(3.0, 3.0, 3.0), 0.5);
        assert_eq!(scale_position(f64::MAX, -f64::MAX, f64::MAX), 1.0);
        let r = padded_range(2.0, 2.0).unwrap();
        assert!(r.start < 2.0 && r.end > 2.0);
        let r = padded_range(0.0, 0.0).unwrap();
        assert!(r.start < 0.0 && r.end > 0.0);
        let f = tick_formatter(&(0.0..1.0));
        assert_eq!(f(&0.30000000000000004), "0.3");
        let f = tick_formatter(&(0.0..2e-6));
        assert_eq!(f(&1.5e-6), "1.5e-6");
        let f = tick_formatter(&(1e7..1e7 + 4.0));
        assert_eq!(f(&(1e7 + 0.5)), "10000000.5");
        let f = tick_formatter(&(0.0..3e9));
        assert_eq!(f(&1.5e9), "1.5e9");
        assert_eq!(format_value(-0.000123), "-1.230e-4");
        assert_eq!(format_value(12.5), "12.5");
    }
}
