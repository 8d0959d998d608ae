//! Figures as files: a [`Figure`] (stacked panels of lines, a phase diagram, or a heat map
//! with its colour bar) drawn with `plotters` as SVG and PNG, the text in the built-in
//! DejaVu Sans (`GROAN_FONT` names another .ttf file). Which
//! figures a run or a record gets is in [`run`]; this module only draws.
//!
//! Long series are shortened for drawing to the smallest and largest value of each pixel
//! column (`decimate`), so a 2.25 s run's 11 000 or 110 000 samples keep their peaks.

pub mod run;

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The size of every figure, pixels: readable on a slide.
pub const SIZE: (u32, u32) = (1200, 700);

/// The points of a phase diagram drawn at most (every k-th sample of a longer one).
const PHASE_POINTS: usize = 20_000;

/// One curve of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// The legend's text.
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// An axis: its label with the unit (`time [s]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    /// The drawn range; from the data when none.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    pub fn new(label: impl Into<String>) -> Axis {
        Axis { label: label.into(), range: None }
    }

    pub fn with_range(label: impl Into<String>, lo: f64, hi: f64) -> Axis {
        Axis { label: label.into(), range: Some((lo, hi)) }
    }
}

/// What a panel shows.
#[derive(Debug, Clone, PartialEq)]
pub enum Plot {
    /// Curves over a monotonic x (time, frequency), shortened per pixel column.
    Lines(Vec<Line>),
    /// Trajectories in a plane (a phase diagram), x not monotonic.
    Trajectory(Vec<Line>),
    /// A heat map: `values[i * y.len() + j]` at (`x[i]`, `y[j]`), on a colour bar of
    /// `bar_label` from `bar_range`.
    HeatMap { x: Vec<f64>, y: Vec<f64>, values: Vec<f64>, bar_label: String, bar_range: (f64, f64) },
}

/// One panel: a chart with its own axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The panel's caption ("(a) inner lining"); none for a single panel.
    pub caption: Option<String>,
    pub x: Axis,
    pub y: Axis,
    pub plot: Plot,
    /// Vertical marks (stage bounds), x values.
    pub marks: Vec<f64>,
}

/// A figure: a title above panels stacked vertically.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The file name without extension ("fig13_velocities").
    pub name: String,
    /// The title, naming the paper's figure ("Fig. 13: tangential velocities ...").
    pub title: String,
    pub panels: Vec<Panel>,
}

/// What [`write_all`] wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Written {
    pub svg: Vec<PathBuf>,
    pub png: Vec<PathBuf>,
    /// Why there are no PNGs (the font could not be read), if so.
    pub note: Option<String>,
}

/// A figure that could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("drawing {figure}: {message}")]
    Draw { figure: String, message: String },
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(
        "the figures' font could not be read (GROAN_FONT names a file that is not a TrueType font, \
         and the built-in DejaVu Sans failed too)"
    )]
    NoFont,
}

/// The font family name the figures' text is drawn in.
const FAMILY: &str = "sans-serif";

/// DejaVu Sans (assets/fonts/, its licence beside it), built into the binary so that
/// every machine draws the figures' text the same, with no font installed.
const BUILT_IN_FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Registers the figures' font (once): the .ttf file `GROAN_FONT` names, else the built-in
/// DejaVu Sans; whether one was.
fn font() -> bool {
    static FOUND: OnceLock<bool> = OnceLock::new();
    *FOUND.get_or_init(|| {
        let given = std::env::var_os("GROAN_FONT").map(PathBuf::from).and_then(|p| std::fs::read(p).ok());
        // the font table holds its fonts for the program's life
        let given = given.map(|bytes| &*Box::leak(bytes.into_boxed_slice()));
        given
            .into_iter()
            .chain([BUILT_IN_FONT])
            .any(|bytes| plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).is_ok())
    })
}

/// The figure as an SVG document.
pub fn svg(fig: &Figure) -> Result<String, FigureError> {
    if !font() {
        return Err(FigureError::NoFont);
    }
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        draw(&root, fig).map_err(|message| FigureError::Draw { figure: fig.name.clone(), message })?;
        root.present().map_err(|e| FigureError::Draw { figure: fig.name.clone(), message: e.to_string() })?;
    }
    Ok(out)
}

/// Writes the figure as PNG to `path`.
pub fn png(fig: &Figure, path: &Path) -> Result<(), FigureError> {
    if !font() {
        return Err(FigureError::NoFont);
    }
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    draw(&root, fig).map_err(|message| FigureError::Draw { figure: fig.name.clone(), message })?;
    root.present().map_err(|e| FigureError::Draw { figure: fig.name.clone(), message: e.to_string() })
}

/// Writes every figure into `dir` (made if missing) as NAME.svg and NAME.png.
pub fn write_all(figs: &[Figure], dir: &Path) -> Result<Written, FigureError> {
    std::fs::create_dir_all(dir).map_err(|source| FigureError::Io { path: dir.into(), source })?;
    let mut written = Written::default();
    for f in figs {
        let path = dir.join(format!("{}.svg", f.name));
        std::fs::write(&path, svg(f)?).map_err(|source| FigureError::Io { path: path.clone(), source })?;
        written.svg.push(path);
        let path = dir.join(format!("{}.png", f.name));
        png(f, &path)?;
        written.png.push(path);
    }
    Ok(written)
}

fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The colours of a panel's lines, in order (colour-blind safe, Okabe-Ito).
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(text)?;
    let body = root.titled(&fig.title, (FAMILY, 26)).map_err(text)?;
    if fig.panels.is_empty() {
        return Ok(());
    }
    let areas = body.split_evenly((fig.panels.len(), 1));
    let names = |p: &Panel| match &p.plot {
        Plot::Lines(l) | Plot::Trajectory(l) => l.iter().map(|l| l.name.clone()).collect::<Vec<_>>(),
        Plot::HeatMap { .. } => Vec::new(),
    };
    for (k, (panel, area)) in fig.panels.iter().zip(&areas).enumerate() {
        // panels whose lines are named as the first panel's share its legend
        let legend = k == 0 || names(panel) != names(&fig.panels[0]);
        match &panel.plot {
            Plot::Lines(lines) => lines_panel(area, panel, lines, true, legend)?,
            Plot::Trajectory(lines) => lines_panel(area, panel, lines, false, legend)?,
            Plot::HeatMap { x, y, values, bar_label, bar_range } => {
                heat_map(area, panel, x, y, values, bar_label, *bar_range)?
            }
        }
    }
    Ok(())
}

/// The range of finite values, widened when flat and padded by 4%.
fn range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if !(lo <= hi) {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.04 * (hi - lo) } else { 0.5 * lo.abs().max(1e-12) };
    (lo - pad, hi + pad)
}

/// A tick label of `v` on an axis spanning `span`: plain decimals as many as the span
/// needs, or in powers of ten for very small or large values.
pub fn tick(v: f64, span: f64) -> String {
    let big = v.abs().max(span.abs());
    // a tick at zero that rounding left a hair off it
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&big) {
        let digits = ((big / span.max(f64::MIN_POSITIVE)).log10().ceil().max(1.0) as usize).min(4);
        return format!("{v:.digits$e}");
    }
    let decimals = (-(span / 5.0).log10().floor()).clamp(0.0, 8.0) as usize;
    format!("{v:.decimals$}")
}

/// The points of a line to draw over `columns` pixel columns: for x increasing, the
/// smallest and largest y of each column in the order they occur; every point when
/// there are fewer than two a column.
pub fn decimate(x: &[f64], y: &[f64], x_range: (f64, f64), columns: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    let pts = (0..n).filter(|&i| x[i].is_finite() && y[i].is_finite());
    if n <= 2 * columns || columns == 0 {
        return pts.map(|i| (x[i], y[i])).collect();
    }
    let (x0, x1) = x_range;
    let width = (x1 - x0) / columns as f64;
    let mut out = Vec::with_capacity(4 * columns);
    let mut bucket: Option<(i64, usize, usize)> = None; // column, index of min, index of max
    let flush = |b: (i64, usize, usize), out: &mut Vec<(f64, f64)>| {
        let (_, lo, hi) = b;
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((x[a], y[a]));
        if b != a {
            out.push((x[b], y[b]));
        }
    };
    for i in pts {
        let col = ((x[i] - x0) / width).floor() as i64;
        bucket = match bucket {
            Some((c, lo, hi)) if c == col => {
                Some((c, if y[i] < y[lo] { i } else { lo }, if y[i] > y[hi] { i } else { hi }))
            }
            Some(b) => {
                flush(b, &mut out);
                Some((col, i, i))
            }
            None => Some((col, i, i)),
        };
    }
    if let Some(b) = bucket {
        flush(b, &mut out);
    }
    out
}

fn lines_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    lines: &[Line],
    monotonic: bool,
    legend: bool,
) -> Result<(), String> {
    let xr = panel.x.range.unwrap_or_else(|| range(lines.iter().flat_map(|l| l.x.iter())));
    let yr = panel.y.range.unwrap_or_else(|| {
        // only the points within the x range drawn
        range(
            lines
                .iter()
                .flat_map(|l| l.x.iter().zip(&l.y).filter(move |(x, _)| (xr.0..=xr.1).contains(*x)).map(|(_, y)| y)),
        )
    });
    let mut builder = ChartBuilder::on(area);
    builder.margin(12).margin_right(45).x_label_area_size(48).y_label_area_size(100);
    if let Some(c) = &panel.caption {
        builder.caption(c, (FAMILY, 20));
    }
    let mut chart = builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(text)?;
    let (xs, ys) = (xr.1 - xr.0, yr.1 - yr.0);
    chart
        .configure_mesh()
        .x_desc(&panel.x.label)
        .y_desc(&panel.y.label)
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .x_labels(10)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v, xs))
        .y_label_formatter(&|v| tick(*v, ys))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(text)?;
    for &m in &panel.marks {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(m, yr.0), (m, yr.1)],
                RGBColor(120, 120, 120).stroke_width(1),
            )))
            .map_err(text)?;
    }
    let columns = area.dim_in_pixel().0 as usize;
    for (k, l) in lines.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let points = if monotonic {
            decimate(&l.x, &l.y, xr, columns)
        } else {
            let step = l.x.len().div_ceil(PHASE_POINTS).max(1);
            l.x.iter()
                .zip(&l.y)
                .step_by(step)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (*x, *y))
                .collect()
        };
        // plotters joins a wide polyline's segments with unlimited mitres: a dense line's
        // sharp turns would spike across the figure, so only short lines are drawn wide
        let width = if lines.len() > 3 || points.len() > 600 { 1 } else { 2 };
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(width)))
            .map_err(text)?
            .label(l.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3)));
    }
    if legend && lines.iter().any(|l| !l.name.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FAMILY, 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(text)?;
    }
    Ok(())
}

/// The colour of `t` in [0, 1] on a perceptually ordered map (viridis, by its key colours).
pub fn colour_map(t: f64) -> RGBColor {
    const KEYS: [(f64, f64, f64); 6] = [
        (68.0, 1.0, 84.0),
        (65.0, 68.0, 135.0),
        (42.0, 120.0, 142.0),
        (34.0, 168.0, 132.0),
        (122.0, 209.0, 81.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let s = t * (KEYS.len() - 1) as f64;
    let k = (s.floor() as usize).min(KEYS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (KEYS[k], KEYS[k + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The cell edges of centres `c`: halfway between neighbours, half a step beyond the ends.
fn edges(c: &[f64]) -> Vec<f64> {
    match c.len() {
        0 => Vec::new(),
        1 => vec![c[0] - 0.5, c[0] + 0.5],
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - 0.5 * (c[1] - c[0]));
            e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
            e
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x: &[f64],
    y: &[f64],
    values: &[f64],
    bar_label: &str,
    (lo, hi): (f64, f64),
) -> Result<(), String> {
    let (xe, ye) = (edges(x), edges(y));
    let xr = panel.x.range.unwrap_or((xe.first().copied().unwrap_or(0.0), xe.last().copied().unwrap_or(1.0)));
    let yr = panel.y.range.unwrap_or((ye.first().copied().unwrap_or(0.0), ye.last().copied().unwrap_or(1.0)));
    let (main, bar) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(150));
    let mut builder = ChartBuilder::on(&main);
    builder.margin(12).x_label_area_size(48).y_label_area_size(100);
    if let Some(c) = &panel.caption {
        builder.caption(c, (FAMILY, 20));
    }
    let mut chart = builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(text)?;
    let (xs, ys) = (xr.1 - xr.0, yr.1 - yr.0);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&panel.x.label)
        .y_desc(&panel.y.label)
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|v| tick(*v, xs))
        .y_label_formatter(&|v| tick(*v, ys))
        .draw()
        .map_err(text)?;
    let ny = y.len();
    let scale = |v: f64| colour_map((v - lo) / (hi - lo).max(f64::MIN_POSITIVE));
    let cells = (0..x.len()).flat_map(|i| {
        let (xe, ye) = (&xe, &ye);
        (0..ny).filter(move |&j| ye[j + 1] > yr.0 && ye[j] < yr.1).map(move |j| {
            let (y0, y1) = (ye[j].max(yr.0), ye[j + 1].min(yr.1));
            Rectangle::new([(xe[i], y0), (xe[i + 1], y1)], scale(values[i * ny + j]).filled())
        })
    });
    chart.draw_series(cells).map_err(text)?;
    for &m in &panel.marks {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(m, yr.0), (m, yr.1)], WHITE.stroke_width(2))))
            .map_err(text)?;
    }
    // the colour bar, its label beside it
    let mut bar_chart = ChartBuilder::on(&bar)
        .margin_top(if panel.caption.is_some() { 40 } else { 12 })
        .margin_bottom(60)
        .margin_left(8)
        .margin_right(8)
        .y_label_area_size(0)
        .right_y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(text)?;
    bar_chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(bar_label)
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .y_labels(8)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(text)?;
    let steps = 100;
    let d = (hi - lo) / steps as f64;
    bar_chart
        .draw_series((0..steps).map(|k| {
            let v = lo + k as f64 * d;
            Rectangle::new([(0.0, v), (1.0, v + d)], scale(v + 0.5 * d).filled())
        }))
        .map_err(text)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_each_columns_extremes_in_order() {
        let x: Vec<f64> = (0..1000).map(|i| i as f64 / 1000.0).collect();
        let mut y = vec![0.0; 1000];
        y[500] = 7.0;
        y[501] = -3.0;
        let p = decimate(&x, &y, (0.0, 1.0), 10);
        assert!(p.len() <= 20, "{}", p.len());
        assert!(p.contains(&(0.5, 7.0)) && p.contains(&(0.501, -3.0)));
        let i = p.iter().position(|q| q.1 == 7.0).unwrap();
        assert_eq!(p[i + 1].1, -3.0);
        assert!(p.windows(2).all(|w| w[0].0 <= w[1].0));
        // short lines are drawn whole
        assert_eq!(decimate(&x[..15], &y[..15], (0.0, 1.0), 10).len(), 15);
    }

    #[test]
    fn ticks_show_as_many_decimals_as_the_axis_needs() {
        assert_eq!(tick(0.4, 2.0), "0.4");
        assert_eq!(tick(1.5, 2.2), "1.5");
        assert_eq!(tick(120.0, 500.0), "120");
        assert_eq!(tick(2e-4, 1e-3), "0.0002");
        assert_eq!(tick(2e-6, 4e-6), "2.0e-6");
        assert_eq!(tick(1.05e-6, 1e-7), "1.05e-6");
        assert_eq!(tick(0.0, 1e-3), "0");
    }

    #[test]
    fn the_colour_map_runs_from_dark_violet_to_yellow() {
        assert_eq!(colour_map(0.0), RGBColor(68, 1, 84));
        assert_eq!(colour_map(1.0), RGBColor(253, 231, 37));
        assert_eq!(colour_map(f64::NAN), colour_map(0.0));
    }
}
