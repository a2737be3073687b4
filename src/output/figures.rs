//! Pictures of many samples at once: a pair plot of sampled inputs by class, a grid of
//! histograms and a fan (median, band and a few samples) of a curve. Drawn with the same
//! fonts, palette and tick labels as the run pictures of `plot`, and like them they
//! return what they drew ([`Drawn`]) so labels can be checked without reading pixels.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::plot::{
    Drawn, PALETTE, SIZE, Series, draw_err, font, padded_range, render_png_sized, text, tick_formatter, titled,
};

/// One axis of a pair plot: its description and one value per sample, in drawn units.
pub struct GridAxis {
    pub label: String,
    pub values: Vec<f64>,
    /// The values are log10 of the quantity; tick labels show the quantity itself.
    pub log: bool,
}

/// The class of each sample of a pair plot (`of[i]` indexes `names`). Class 0 is drawn
/// first as dots (grey when `muted_first`), the others as crosses on top of it.
pub struct Classes<'a> {
    pub names: &'a [String],
    pub of: &'a [usize],
    pub muted_first: bool,
}

/// One panel of a histogram grid: finite values in drawn units.
pub struct Histogram {
    pub label: String,
    pub values: Vec<f64>,
}

/// A curve over many samples: at each stored point `x`, the `lo`–`hi` band and the
/// median, plus a few individual samples drawn thin.
pub struct Fan {
    pub x: Vec<f64>,
    pub lo: Vec<f64>,
    pub median: Vec<f64>,
    pub hi: Vec<f64>,
    pub band_label: String,
    pub samples: Vec<Series>,
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

const MUTED: RGBColor = RGBColor(190, 190, 190);
const SAMPLE_GREY: RGBColor = RGBColor(120, 120, 120);
const COUNT_AXIS: &str = "samples (count)";

/// Class 0 blue (or grey), then red, orange, purple, … so "failed" stands out in red.
fn class_color(k: usize, muted_first: bool) -> RGBColor {
    const OTHERS: [usize; 8] = [3, 1, 4, 5, 6, 8, 9, 2];
    match k {
        0 if muted_first => MUTED,
        0 => PALETTE[0],
        _ => PALETTE[OTHERS[(k - 1) % OTHERS.len()]],
    }
}

fn finite_range(values: &[f64]) -> Result<Range<f64>, String> {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return Err("no finite values to plot".into());
    }
    padded_range(lo, hi)
}

/// Counts per bin of `n` equal bins over `r`.
fn bin_of(v: f64, r: &Range<f64>, n: usize) -> usize {
    let t = (v - r.start) / (r.end - r.start);
    ((t * n as f64).floor().max(0.0) as usize).min(n - 1)
}

fn axis_formatter(r: &Range<f64>, log: bool) -> Box<dyn Fn(&f64) -> String> {
    if log { Box::new(|v: &f64| two_digits(10f64.powf(*v))) } else { Box::new(tick_formatter(r)) }
}

/// Ticks of a log axis sit at round exponents, not round values: two significant digits
/// say enough (0.32, not 0.3162).
fn two_digits(v: f64) -> String {
    if !(1e-3..1e5).contains(&v.abs()) {
        return format!("{v:.1e}");
    }
    let decimals = (1.0 - v.abs().log10().floor()).max(0.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// Pair plot of the sampled inputs: histograms (stacked by class) on the diagonal,
/// every pair as a scatter plot elsewhere; the legend names each class with its count.
pub fn pair_plot(path: &Path, title: &str, axes: &[GridAxis], classes: &Classes) -> Result<Drawn, String> {
    if axes.is_empty() {
        return Err("pair_plot: no axes".into());
    }
    let n_samples = classes.of.len();
    for a in axes {
        if a.values.len() != n_samples {
            return Err(format!("pair_plot: axis {:?} has {} values for {n_samples} samples", a.label, a.values.len()));
        }
        if let Some(v) = a.values.iter().find(|v| !v.is_finite()) {
            return Err(format!("pair_plot: axis {:?} holds a non-finite value {v}", a.label));
        }
    }
    if let Some(k) = classes.of.iter().find(|k| **k >= classes.names.len()) {
        return Err(format!("pair_plot: class {k} has no name"));
    }
    let n = axes.len();
    let cell: u32 = if n == 1 { 600 } else { (1100 / n as u32).clamp(170, 300) };
    let header = 80;
    let size = (n as u32 * cell + 20, n as u32 * cell + header);
    let f = font();
    let mut counts = vec![0usize; classes.names.len()];
    classes.of.iter().for_each(|k| counts[*k] += 1);
    let legend: Vec<String> = classes.names.iter().zip(&counts).map(|(name, c)| format!("{name} ({c})")).collect();
    let mut drawn = Drawn { title: title.into(), text: f.is_some(), ..Drawn::default() };
    if f.is_some() {
        drawn.legend = legend.clone();
    }
    for i in 0..n {
        for j in 0..n {
            let y = if i == j { COUNT_AXIS.to_string() } else { axes[i].label.clone() };
            drawn.panels.push(Drawn {
                x_axis: axes[j].label.clone(),
                y_axis: y,
                text: f.is_some(),
                ..Drawn::default()
            });
        }
    }
    let ranges: Vec<Range<f64>> = axes.iter().map(|a| finite_range(&a.values)).collect::<Result<_, _>>()?;
    render_png_sized(path, size, |root| {
        root.fill(&WHITE).map_err(draw_err)?;
        let area = titled(root, f, title)?;
        let (top, grid) = area.split_vertically(36);
        if let Some(f) = f {
            draw_class_legend(&top, f, &legend, classes.muted_first)?;
        }
        let (grid, _) = grid.split_horizontally(n as u32 * cell);
        let cells = grid.split_evenly((n, n));
        for (k, c) in cells.iter().enumerate() {
            let (i, j) = (k / n, k % n);
            let labels = PanelLabels {
                x: (i == n - 1).then_some(axes[j].label.as_str()),
                y: (j == 0).then_some(if i == j && n == 1 { COUNT_AXIS } else { axes[i].label.as_str() }),
                x_ticks: i == n - 1,
                y_ticks: j == 0 && (i != j || n == 1),
            };
            if i == j {
                draw_stacked_histogram(c, f, &ranges[j], axes[j].log, &axes[j].values, classes, &labels)?;
            } else {
                draw_scatter(c, f, (&ranges[j], &ranges[i]), (&axes[j], &axes[i]), classes, &labels)?;
            }
        }
        Ok(())
    })?;
    Ok(drawn)
}

/// Which texts a panel of a grid shows (only the outer panels carry axis descriptions).
struct PanelLabels<'a> {
    x: Option<&'a str>,
    y: Option<&'a str>,
    x_ticks: bool,
    y_ticks: bool,
}

fn draw_class_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &'static str,
    legend: &[String],
    muted_first: bool,
) -> Result<(), String> {
    let style = text(f, 15.0).pos(Pos::new(HPos::Left, VPos::Center));
    let (mut x, y) = (20i32, 16i32);
    for (k, name) in legend.iter().enumerate() {
        let c = class_color(k, muted_first);
        if k == 0 {
            area.draw(&Circle::new((x + 6, y), 4, c.filled())).map_err(draw_err)?;
        } else {
            area.draw(&Cross::new((x + 6, y), 5, c.stroke_width(2))).map_err(draw_err)?;
        }
        area.draw(&Text::new(name.clone(), (x + 18, y), style.clone())).map_err(draw_err)?;
        x += 18 + area.estimate_text_size(name, &style).map_err(draw_err)?.0 as i32 + 24;
    }
    Ok(())
}

fn panel_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    f: Option<&'static str>,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    let (bottom, left) = if f.is_some() { (44, 62) } else { (6, 6) };
    ChartBuilder::on(area)
        .margin(6)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(x, y)
        .map_err(draw_err)
}

fn panel_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    f: Option<&'static str>,
    (x_log, y_log): (bool, bool),
    labels: &PanelLabels,
) -> Result<(), String> {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (xf, yf) = (axis_formatter(&xr, x_log), axis_formatter(&yr, y_log));
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(RGBColor(240, 240, 240)).bold_line_style(RGBColor(215, 215, 215));
    match f {
        Some(f) => {
            mesh.label_style(text(f, 12.0))
                .axis_desc_style(text(f, 13.0))
                .x_labels(if labels.x_ticks { 4 } else { 0 })
                .y_labels(if labels.y_ticks { 4 } else { 0 })
                .x_label_formatter(&xf)
                .y_label_formatter(&yf);
            if let Some(x) = labels.x {
                mesh.x_desc(x);
            }
            if let Some(y) = labels.y {
                mesh.y_desc(y);
            }
        }
        None => {
            mesh.x_labels(0).y_labels(0);
        }
    }
    mesh.draw().map_err(draw_err)
}

fn draw_stacked_histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: Option<&'static str>,
    xr: &Range<f64>,
    log: bool,
    values: &[f64],
    classes: &Classes,
    labels: &PanelLabels,
) -> Result<(), String> {
    // Bins span the data, not the padded axis: half-empty end bins would read as thin
    // coverage at the edges of the design.
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (bins, data) = if hi > lo {
        (((values.len() as f64).sqrt().round() as usize).clamp(5, 30), lo..hi)
    } else {
        let w = 0.05 * (xr.end - xr.start);
        (1, lo - w..lo + w)
    };
    let mut counts = vec![vec![0usize; classes.names.len()]; bins];
    for (v, k) in values.iter().zip(classes.of) {
        counts[bin_of(*v, &data, bins)][*k] += 1;
    }
    let top = counts.iter().map(|c| c.iter().sum::<usize>()).max().unwrap_or(0).max(1) as f64;
    let mut chart = panel_chart(area, f, xr.clone(), 0.0..1.1 * top)?;
    panel_mesh(&mut chart, f, (log, false), labels)?;
    let w = (data.end - data.start) / bins as f64;
    for (b, c) in counts.iter().enumerate() {
        let x0 = data.start + b as f64 * w;
        let mut base = 0.0;
        for (k, &m) in c.iter().enumerate().filter(|(_, m)| **m > 0) {
            let color = class_color(k, classes.muted_first);
            let bar = Rectangle::new([(x0, base), (x0 + w, base + m as f64)], color.mix(0.85).filled());
            chart.draw_series([bar]).map_err(draw_err)?;
            base += m as f64;
        }
    }
    Ok(())
}

fn draw_scatter<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: Option<&'static str>,
    (xr, yr): (&Range<f64>, &Range<f64>),
    (xa, ya): (&GridAxis, &GridAxis),
    classes: &Classes,
    labels: &PanelLabels,
) -> Result<(), String> {
    let mut chart = panel_chart(area, f, xr.clone(), yr.clone())?;
    panel_mesh(&mut chart, f, (xa.log, ya.log), labels)?;
    let points = || xa.values.iter().zip(&ya.values).zip(classes.of).map(|((x, y), k)| ((*x, *y), *k));
    let first = class_color(0, classes.muted_first);
    chart
        .draw_series(points().filter(|(_, k)| *k == 0).map(|(p, _)| Circle::new(p, 2, first.filled())))
        .map_err(draw_err)?;
    for k in 1..classes.names.len() {
        let c = class_color(k, classes.muted_first);
        chart
            .draw_series(points().filter(|(_, j)| *j == k).map(|(p, _)| Cross::new(p, 4, c.stroke_width(2))))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Histograms of several quantities, three to a row.
pub fn histogram_grid(path: &Path, title: &str, panels: &[Histogram]) -> Result<Drawn, String> {
    if panels.is_empty() {
        return Err("histogram_grid: no panels".into());
    }
    let cols = panels.len().min(3);
    let rows = panels.len().div_ceil(cols);
    let size = (cols as u32 * 420, rows as u32 * 300 + 50);
    let f = font();
    let ranges: Vec<Range<f64>> = panels
        .iter()
        .map(|p| finite_range(&p.values).map_err(|e| format!("histogram of {}: {e}", p.label)))
        .collect::<Result<_, _>>()?;
    let mut drawn = Drawn { title: title.into(), text: f.is_some(), ..Drawn::default() };
    drawn.panels = panels
        .iter()
        .map(|p| Drawn { x_axis: p.label.clone(), y_axis: COUNT_AXIS.into(), text: f.is_some(), ..Drawn::default() })
        .collect();
    let one = [String::new()];
    render_png_sized(path, size, |root| {
        root.fill(&WHITE).map_err(draw_err)?;
        let area = titled(root, f, title)?;
        let cells = area.split_evenly((rows, cols));
        for (p, (c, r)) in panels.iter().zip(cells.iter().zip(&ranges)) {
            let labels = PanelLabels { x: Some(&p.label), y: Some(COUNT_AXIS), x_ticks: true, y_ticks: true };
            let of = vec![0; p.values.len()];
            let classes = Classes { names: &one, of: &of, muted_first: false };
            draw_stacked_histogram(c, f, r, false, &p.values, &classes, &labels)?;
        }
        Ok(())
    })?;
    Ok(drawn)
}

/// A fan: the band filled, the median thick and the samples thin and grey.
pub fn fan_plot(path: &Path, title: &str, x_label: &str, y_label: &str, fan: &Fan) -> Result<Drawn, String> {
    let n = fan.x.len();
    if n == 0 || fan.lo.len() != n || fan.median.len() != n || fan.hi.len() != n {
        return Err(format!(
            "fan_plot: {n} points with {}, {}, {} band values",
            fan.lo.len(),
            fan.median.len(),
            fan.hi.len()
        ));
    }
    let all = || {
        fan.x
            .iter()
            .zip(&fan.lo)
            .chain(fan.x.iter().zip(&fan.hi))
            .map(|(x, y)| (*x, *y))
            .chain(fan.samples.iter().flat_map(|s| s.points.iter().copied()))
    };
    if let Some(p) = all().find(|p| !p.0.is_finite() || !p.1.is_finite()) {
        return Err(format!("fan_plot: non-finite point {p:?}"));
    }
    let (xs, ys): (Vec<f64>, Vec<f64>) = all().unzip();
    let (xr, yr) = (finite_range(&xs)?, finite_range(&ys)?);
    let f = font();
    let mut drawn = Drawn {
        title: title.into(),
        x_axis: x_label.into(),
        y_axis: y_label.into(),
        text: f.is_some(),
        ..Drawn::default()
    };
    let sample_label = fan.samples.first().map(|s| s.label.clone());
    if f.is_some() {
        // In drawing order, which is the legend's.
        drawn.legend = std::iter::once(fan.band_label.clone()).chain(sample_label).chain(["median".into()]).collect();
    }
    render_png_sized(path, SIZE, |root| {
        root.fill(&WHITE).map_err(draw_err)?;
        let area = titled(root, f, title)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(15)
            .x_label_area_size(if f.is_some() { 50 } else { 10 })
            .y_label_area_size(if f.is_some() { 80 } else { 10 })
            .build_cartesian_2d(xr.clone(), yr.clone())
            .map_err(draw_err)?;
        let labels = PanelLabels { x: Some(x_label), y: Some(y_label), x_ticks: true, y_ticks: true };
        panel_mesh(&mut chart, f, (false, false), &labels)?;
        let blue = PALETTE[0];
        let band: Vec<(f64, f64)> =
            fan.x.iter().zip(&fan.lo).chain(fan.x.iter().zip(&fan.hi).rev()).map(|(x, y)| (*x, *y)).collect();
        let anno = chart.draw_series([Polygon::new(band, blue.mix(0.22).filled())]).map_err(draw_err)?;
        if f.is_some() {
            anno.label(fan.band_label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 24, y + 5)], blue.mix(0.22).filled()));
        }
        for (k, s) in fan.samples.iter().enumerate() {
            let anno = chart
                .draw_series(LineSeries::new(s.points.iter().copied(), SAMPLE_GREY.stroke_width(1)))
                .map_err(draw_err)?;
            if k == 0 && f.is_some() {
                anno.label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], SAMPLE_GREY.stroke_width(1)));
            }
        }
        let median = fan.x.iter().copied().zip(fan.median.iter().copied());
        let anno = chart.draw_series(LineSeries::new(median, blue.stroke_width(3))).map_err(draw_err)?;
        if let Some(f) = f {
            anno.label("median")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], blue.stroke_width(3)));
            chart
                .configure_series_labels()
                .label_font(text(f, 15.0))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(draw_err)?;
        }
        Ok(())
    })?;
    Ok(drawn)
}

/// One design of a mosaic: its voxel codes (row-major, row 0 at the bottom) and the
/// midline it takes, in drawn units (mm).
pub struct MosaicItem {
    pub label: String,
    pub rows: usize,
    pub cols: usize,
    pub codes: Vec<i8>,
    pub shape: Vec<(f64, f64)>,
}

/// A few voxel designs beside the shapes they take: per design, the map coloured by
/// letter (left) and its midline (right, equal scales); the legend names the letters.
pub fn mosaic(
    path: &Path,
    title: &str,
    letters: &[String],
    items: &[MosaicItem],
    shape_label: &str,
) -> Result<Drawn, String> {
    if items.is_empty() {
        return Err("mosaic: no designs".into());
    }
    for it in items {
        if it.codes.len() != it.rows * it.cols || it.codes.iter().any(|c| *c < 0 || *c as usize >= letters.len()) {
            return Err(format!(
                "mosaic: design {:?} has codes outside its {} × {} map or alphabet",
                it.label, it.rows, it.cols
            ));
        }
        if it.shape.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) || it.shape.is_empty() {
            return Err(format!("mosaic: design {:?} has no finite shape", it.label));
        }
    }
    let f = font();
    let row_h = 170u32;
    let size = (1000, 80 + 36 + row_h * items.len() as u32);
    let mut drawn = Drawn { title: title.into(), text: f.is_some(), ..Drawn::default() };
    if f.is_some() {
        drawn.legend = letters.to_vec();
    }
    let (xs, ys): (Vec<f64>, Vec<f64>) = items.iter().flat_map(|it| it.shape.iter().copied()).unzip();
    let (xr, yr) = (finite_range(&xs)?, finite_range(&ys)?);
    for it in items {
        drawn.panels.push(Drawn { title: it.label.clone(), text: f.is_some(), ..Drawn::default() });
        drawn.panels.push(Drawn {
            title: it.label.clone(),
            x_axis: format!("x {shape_label}"),
            y_axis: format!("y {shape_label}"),
            text: f.is_some(),
            ..Drawn::default()
        });
    }
    render_png_sized(path, size, |root| {
        root.fill(&WHITE).map_err(draw_err)?;
        let area = titled(root, f, title)?;
        let (top, grid) = area.split_vertically(36);
        if let Some(f) = f {
            let style = text(f, 15.0).pos(Pos::new(HPos::Left, VPos::Center));
            let mut x = 20i32;
            for (k, name) in letters.iter().enumerate() {
                top.draw(&Rectangle::new([(x, 9), (x + 14, 23)], PALETTE[k % PALETTE.len()].filled()))
                    .map_err(draw_err)?;
                top.draw(&Text::new(name.clone(), (x + 20, 16), style.clone())).map_err(draw_err)?;
                x += 20 + top.estimate_text_size(name, &style).map_err(draw_err)?.0 as i32 + 24;
            }
        }
        for (it, cell) in items.iter().zip(grid.split_evenly((items.len(), 1))) {
            let (map_area, shape_area) = cell.split_horizontally(480);
            let mut chart = ChartBuilder::on(&map_area)
                .margin(12)
                .caption(&it.label, text(f.unwrap_or("sans-serif"), 14.0))
                .build_cartesian_2d(0f64..it.cols as f64, 0f64..it.rows as f64)
                .map_err(draw_err)?;
            chart
                .draw_series(it.codes.iter().enumerate().map(|(k, c)| {
                    let (j, i) = ((k / it.cols) as f64, (k % it.cols) as f64);
                    Rectangle::new([(i, j), (i + 1.0, j + 1.0)], PALETTE[*c as usize % PALETTE.len()].filled())
                }))
                .map_err(draw_err)?;
            let mut chart = ChartBuilder::on(&shape_area)
                .margin(12)
                .x_label_area_size(if f.is_some() { 36 } else { 5 })
                .y_label_area_size(if f.is_some() { 60 } else { 5 })
                .build_cartesian_2d(xr.clone(), yr.clone())
                .map_err(draw_err)?;
            let (fx, fy) = (tick_formatter(&xr), tick_formatter(&yr));
            let (dx, dy) = (format!("x {shape_label}"), format!("y {shape_label}"));
            let mut mesh = chart.configure_mesh();
            mesh.disable_mesh();
            if let Some(f) = f {
                mesh.label_style(text(f, 12.0))
                    .axis_desc_style(text(f, 13.0))
                    .x_desc(dx.as_str())
                    .y_desc(dy.as_str())
                    .x_label_formatter(&fx)
                    .y_label_formatter(&fy);
            }
            mesh.draw().map_err(draw_err)?;
            chart
                .draw_series(LineSeries::new(it.shape.iter().copied(), PALETTE[0].stroke_width(2)))
                .map_err(draw_err)?;
        }
        Ok(())
    })?;
    Ok(drawn)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("morphgen-figures-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Width and height from the PNG header.
    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
        let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        (be(16), be(20))
    }

    fn axes() -> Vec<GridAxis> {
        vec![
            GridAxis { label: "material.t_ni (°C)".into(), values: vec![40.0, 50.0, 60.0, 70.0], log: false },
            GridAxis { label: "material.g (MPa, log scale)".into(), values: vec![-1.0, -0.5, 0.0, 0.3], log: true },
            GridAxis { label: "geometry.hinge_width (mm)".into(), values: vec![0.5, 1.0, 1.5, 2.0], log: false },
        ]
    }

    #[test]
    fn pair_plot_describes_every_panel_and_counts_each_class() {
        let d = scratch("pair");
        let names = ["ok".to_string(), "failed".to_string()];
        let of = [0, 1, 0, 0];
        let classes = Classes { names: &names, of: &of, muted_first: false };
        let drawn = pair_plot(&d.join("p.png"), "Design coverage", &axes(), &classes).unwrap();
        assert_eq!(drawn.panels.len(), 9);
        assert_eq!(drawn.panels[0].y_axis, COUNT_AXIS, "the diagonal holds histograms");
        assert_eq!(drawn.panels[1].x_axis, "material.g (MPa, log scale)");
        assert_eq!(drawn.panels[1].y_axis, "material.t_ni (°C)");
        assert_eq!(drawn.panels[7].x_axis, "material.g (MPa, log scale)");
        assert_eq!(drawn.panels[7].y_axis, "geometry.hinge_width (mm)");
        if drawn.text {
            assert_eq!(drawn.legend, ["ok (3)", "failed (1)"]);
        }
        assert_eq!(png_size(&d.join("p.png")), (3 * 300 + 20, 3 * 300 + 80));
        let one = &axes()[..1];
        let drawn = pair_plot(&d.join("one.png"), "One input", one, &classes).unwrap();
        assert_eq!(drawn.panels.len(), 1);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn bad_figure_inputs_are_errors_and_write_nothing() {
        let d = scratch("bad");
        let names = ["ok".to_string()];
        let classes = Classes { names: &names, of: &[0, 0, 0, 0], muted_first: true };
        let mut a = axes();
        a[1].values.pop();
        assert!(pair_plot(&d.join("a.png"), "t", &a, &classes).unwrap_err().contains("3 values for 4 samples"));
        let mut a = axes();
        a[2].values[1] = f64::NAN;
        assert!(pair_plot(&d.join("b.png"), "t", &a, &classes).unwrap_err().contains("non-finite"));
        let unnamed = Classes { names: &names, of: &[0, 2, 0, 0], muted_first: true };
        assert!(pair_plot(&d.join("c.png"), "t", &axes(), &unnamed).unwrap_err().contains("class 2"));
        assert!(histogram_grid(&d.join("h.png"), "t", &[]).is_err());
        let empty = [Histogram { label: "out.x".into(), values: vec![] }];
        assert!(histogram_grid(&d.join("h.png"), "t", &empty).unwrap_err().contains("out.x"));
        let fan = Fan {
            x: vec![0.0, 1.0],
            lo: vec![0.0],
            median: vec![0.0, 1.0],
            hi: vec![1.0, 2.0],
            band_label: "band".into(),
            samples: vec![],
        };
        assert!(fan_plot(&d.join("f.png"), "t", "x", "y", &fan).is_err());
        let letters = ["x".to_string(), "p".to_string()];
        let item = |codes: Vec<i8>| MosaicItem {
            label: "sample 0".into(),
            rows: 2,
            cols: 2,
            codes,
            shape: vec![(0.0, 0.25), (4.0, 1.0), (8.0, 3.0)],
        };
        assert!(
            mosaic(&d.join("m.png"), "t", &letters, &[item(vec![0, 1, 2, 0])], "(mm)")
                .unwrap_err()
                .contains("alphabet")
        );
        assert!(mosaic(&d.join("m.png"), "t", &letters, &[item(vec![0, 1, 0])], "(mm)").is_err());
        assert!(mosaic(&d.join("m.png"), "t", &letters, &[], "(mm)").is_err());
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "nothing may be written");
        let drawn =
            mosaic(&d.join("m.png"), "Designs", &letters, &[item(vec![0, 1, 1, 0]), item(vec![1; 4])], "(mm)").unwrap();
        assert_eq!(drawn.panels.len(), 4);
        assert_eq!(drawn.panels[1].y_axis, "y (mm)");
        if drawn.text {
            assert_eq!(drawn.legend, letters);
        }
        std::fs::remove_file(d.join("m.png")).unwrap();
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn fan_and_histograms_describe_what_they_drew() {
        let d = scratch("fan");
        let x: Vec<f64> = (0..10).map(|i| 25.0 + 10.0 * i as f64).collect();
        let fan = Fan {
            lo: x.iter().map(|t| 0.5 * (t - 25.0)).collect(),
            median: x.iter().map(|t| t - 25.0).collect(),
            hi: x.iter().map(|t| 2.0 * (t - 25.0)).collect(),
            x: x.clone(),
            band_label: "5–95 % of 40 ok samples".into(),
            samples: vec![
                Series { label: "samples 0, 8".into(), points: x.iter().map(|t| (*t, 0.7 * (t - 25.0))).collect() },
                Series { label: String::new(), points: x.iter().map(|t| (*t, 1.5 * (t - 25.0))).collect() },
            ],
        };
        let drawn = fan_plot(
            &d.join("f.png"),
            "rotation_deg against T_B",
            "curve.rotation.T_B",
            "curve.rotation.rotation_deg",
            &fan,
        )
        .unwrap();
        assert_eq!(
            (drawn.x_axis.as_str(), drawn.y_axis.as_str()),
            ("curve.rotation.T_B", "curve.rotation.rotation_deg")
        );
        if drawn.text {
            assert_eq!(drawn.legend, ["5–95 % of 40 ok samples", "samples 0, 8", "median"]);
        }
        let h = [
            Histogram { label: "out.a".into(), values: vec![1.0, 2.0, 2.5] },
            Histogram { label: "out.b".into(), values: vec![3.0; 4] },
            Histogram { label: "out.c".into(), values: vec![-1.0, 1.0] },
            Histogram { label: "out.d".into(), values: vec![0.0] },
        ];
        let drawn = histogram_grid(&d.join("h.png"), "Scalar outputs", &h).unwrap();
        let labels: Vec<&str> = drawn.panels.iter().map(|p| p.x_axis.as_str()).collect();
        assert_eq!(labels, ["out.a", "out.b", "out.c", "out.d"]);
        assert!(drawn.panels.iter().all(|p| p.y_axis == COUNT_AXIS));
        assert_eq!(png_size(&d.join("h.png")), (3 * 420, 2 * 300 + 50));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn log_ticks_read_as_values() {
        assert_eq!(two_digits(10f64.powf(-0.5)), "0.32");
        assert_eq!(two_digits(1.0), "1");
        assert_eq!(two_digits(10f64.powf(0.5)), "3.2");
        assert_eq!(two_digits(10f64.powf(2.5)), "316");
        assert_eq!(two_digits(2e6), "2.0e6");
    }
}
