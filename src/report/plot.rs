//! SVG plots (plotters, SVG backend): histograms of κ_max/β_max with the log-normal
//! fit and the requirement line, κ(t)/β(t) traces, the weights-versus-residual front,
//! and the hole map.
//!
//! Every function returns the SVG document as a `String`, so the report can inline it
//! and the CLI can write it to a file.

use crate::dynamics::TraceSample;
use crate::stats::{Level, lognormal_fit, normal_quantile};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use thiserror::Error;

mod hole_map;
pub use hole_map::*;

// NOTE: text sizes in CSS pixels as the reader sees them at 100 % zoom; every one is
// ≥ 11 px, and stays ≥ 11 px when a 720 px plot is scaled to an A4 text width
// (≈ 680 px, factor 0.94). Plot widths are 720 px for that reason.
const TITLE_PX: f64 = 17.0;
const PANEL_TITLE_PX: f64 = 15.0;
const AXIS_PX: f64 = 14.0;
const TICK_PX: f64 = 13.0;
const LEGEND_PX: f64 = 13.0;
const HOLE_LABEL_PX: f64 = 13.0;
const EMPTY_HOLE_LABEL_PX: f64 = 12.0;
const WIDTH_PX: u32 = 720;

/// A plotters font of `px` CSS pixels: plotters-svg writes `font-size` = size / 1.24.
fn font(px: f64) -> FontDesc<'static> {
    ("sans-serif", px * 1.24).into_font()
}

/// Estimated width of `text` at `px` (SVG has no text metrics).
// NOTE: 0.62 em per character over-estimates DejaVu Sans / Helvetica for labels of
// capitals and digits, so layouts that fit here fit on screen.
fn text_width_px(text: &str, px: f64) -> f64 {
    0.62 * px * text.chars().count() as f64
}

/// A plotting failure (plotters' drawing errors carry no more context than this).
#[derive(Debug, Error)]
#[error("cannot draw plot `{title}`: {message}")]
pub struct PlotError {
    title: String,
    message: String,
}

fn err<E: std::fmt::Display>(title: &str) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError {
        title: title.to_string(),
        message: e.to_string(),
    }
}

/// Series colours: unbalanced (grey-red), candidate (blue), extra.
pub const PALETTE: [RGBColor; 4] = [
    RGBColor(200, 80, 60),
    RGBColor(40, 100, 180),
    RGBColor(60, 150, 80),
    RGBColor(140, 90, 170),
];

/// One histogram series.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Values (deg).
    pub values: &'a [f64],
}

/// The log-normal fit (μ, σ) of the finite values (Eqs 5.2–5.3), if they have a
/// positive mean and spread.
fn fit(values: &[f64]) -> Option<(f64, f64)> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.len() < 2 {
        return None;
    }
    let s = crate::stats::Summary::from_values(&finite);
    (s.mean > 0.0 && s.std > 0.0).then(|| lognormal_fit(s.mean, s.std))
}

/// Log-normal probability density at x.
fn lognormal_pdf(x: f64, mu: f64, sig: f64) -> f64 {
    let z = (x.ln() - mu) / sig;
    (-0.5 * z * z).exp() / (x * sig * (2.0 * std::f64::consts::PI).sqrt())
}

/// A legend entry: a filled box (histogram bars) or a line (fits, traces, limits).
enum Swatch {
    Bar(RGBColor),
    Line(RGBColor),
}

struct LegendEntry {
    label: String,
    swatch: Swatch,
}

// NOTE: two columns of 22 px rows fit the longest entry ("recommended log-normal fit
// (99.7 % = 1.92°)", ≈ 300 px at 13 px) in half of 720 px.
const LEGEND_COLUMNS: usize = 2;
const LEGEND_ROW_PX: u32 = 22;
const LEGEND_PAD_PX: u32 = 8;

/// Height of a legend strip below a plot, so the legend is never drawn over data.
fn legend_height(n: usize) -> u32 {
    n.div_ceil(LEGEND_COLUMNS) as u32 * LEGEND_ROW_PX + 2 * LEGEND_PAD_PX
}

/// Draws the entries row by row in [`LEGEND_COLUMNS`] columns.
fn draw_legend(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    entries: &[LegendEntry],
    title: &str,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    // NOTE: 24 px side margins; each column gets an equal share of the rest.
    let col_w = (w as i32 - 48) / LEGEND_COLUMNS as i32;
    let style = TextStyle::from(font(LEGEND_PX)).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, e) in entries.iter().enumerate() {
        let x = 24 + (k % LEGEND_COLUMNS) as i32 * col_w;
        let y = (LEGEND_PAD_PX + LEGEND_ROW_PX / 2 + (k / LEGEND_COLUMNS) as u32 * LEGEND_ROW_PX) as i32;
        match e.swatch {
            Swatch::Bar(c) => area.draw(&Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.mix(0.5).filled())),
            Swatch::Line(c) => area.draw(&PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))),
        }
        .map_err(err(title))?;
        area.draw(&Text::new(e.label.clone(), (x + 26, y), style.clone()))
            .map_err(err(title))?;
    }
    Ok(())
}

/// Histogram of one or more samples (as probability density) with each sample's
/// log-normal fit (Eqs 5.2–5.3) overlaid, its value at the requirement `level`
/// in the legend, and a vertical requirement line; the legend sits below the plot.
pub fn histogram_svg(
    title: &str,
    x_label: &str,
    series: &[Series<'_>],
    requirement: Option<f64>,
    level: Level,
) -> Result<String, PlotError> {
    let all: Vec<f64> = series
        .iter()
        .flat_map(|s| s.values.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    let max_v = all.iter().copied().fold(0.0f64, f64::max);
    // NOTE: the x range covers the largest sample and the requirement with a 5 % margin.
    let x_max = (max_v.max(requirement.unwrap_or(0.0)) * 1.05).max(1e-6);
    // NOTE: 40 bins: ≥ 25 samples per bin at 1000 runs, and visible shape at 200.
    let bins = 40usize;
    let w = x_max / bins as f64;
    let mut hists: Vec<Vec<f64>> = Vec::new();
    let mut y_max: f64 = 0.0;
    for s in series {
        let mut h = vec![0.0; bins];
        let n = s.values.iter().filter(|v| v.is_finite()).count().max(1) as f64;
        for &v in s.values.iter().filter(|v| v.is_finite()) {
            let k = ((v / w) as usize).min(bins - 1);
            h[k] += 1.0 / (n * w);
        }
        y_max = y_max.max(h.iter().copied().fold(0.0, f64::max));
        hists.push(h);
    }
    // NOTE: the y range covers the fitted densities too, so a narrow fit is never
    // clipped (the log-normal mode density is exp(σ²/2 − μ)/(σ√(2π))).
    for (mu, sig) in series.iter().filter_map(|s| fit(s.values)) {
        y_max = y_max.max(lognormal_pdf((mu - sig * sig).exp(), mu, sig));
    }
    let y_max = (y_max * 1.1).max(1e-9);
    let mut legend = Vec::new();
    for (k, s) in series.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        legend.push(LegendEntry {
            label: s.label.to_string(),
            swatch: Swatch::Bar(c),
        });
        if let Some((mu, sig)) = fit(s.values) {
            let q = level.quantile();
            let at = (mu + sig * normal_quantile(q)).exp();
            legend.push(LegendEntry {
                label: format!("{} log-normal fit ({} % = {at:.2}°)", s.label, 100.0 * q),
                swatch: Swatch::Line(c),
            });
        }
    }
    if let Some(r) = requirement {
        legend.push(LegendEntry {
            label: format!("requirement {r}°"),
            swatch: Swatch::Line(BLACK),
        });
    }
    // NOTE: 330 px of plot (+ legend strip): two histograms and their captions fit one
    // A4 page at print scale.
    let plot_h = 330;
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (WIDTH_PX, plot_h + legend_height(legend.len()))).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let (top, bottom) = root.split_vertically(plot_h);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, font(TITLE_PX))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(err(title))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("probability density (1/deg)")
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_PX))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err(title))?;
        for (k, (s, h)) in series.iter().zip(&hists).enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(h.iter().enumerate().map(|(b, &y)| {
                    Rectangle::new([(b as f64 * w, 0.0), ((b + 1) as f64 * w, y)], c.mix(0.35).filled())
                }))
                .map_err(err(title))?;
            if let Some((mu, sig)) = fit(s.values) {
                let pts: Vec<(f64, f64)> = (1..=300)
                    .map(|i| {
                        let x = x_max * i as f64 / 300.0;
                        (x, lognormal_pdf(x, mu, sig).min(y_max))
                    })
                    .collect();
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                    .map_err(err(title))?;
            }
        }
        if let Some(r) = requirement {
            chart
                .draw_series(LineSeries::new(vec![(r, 0.0), (r, y_max)], BLACK.stroke_width(2)))
                .map_err(err(title))?;
        }
        draw_legend(&bottom, &legend, title)?;
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

/// κ(t) and β(t) of one run; the legend sits below the plot.
pub fn trace_svg(title: &str, samples: &[TraceSample]) -> Result<String, PlotError> {
    let t_max = samples.last().map(|s| s.t_s).unwrap_or(1.0).max(1e-9);
    let y_max = samples
        .iter()
        .map(|s| s.kappa_deg.max(s.beta_deg))
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 1.1;
    let (ck, cb) = (PALETTE[1], PALETTE[0]);
    let legend = [
        LegendEntry {
            label: "coning angle κ".into(),
            swatch: Swatch::Line(ck),
        },
        LegendEntry {
            label: "B-field angle β".into(),
            swatch: Swatch::Line(cb),
        },
    ];
    // NOTE: 320 px: the trace, its caption and the κ statistics share a printed page.
    let axes = Axes {
        x: 0.0..t_max,
        y: 0.0..y_max,
        x_desc: "time (s)",
        y_desc: "angle (deg)",
        integer_x: false,
    };
    xy_figure(title, 320, &legend, axes, |chart| {
        let k: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s, s.kappa_deg)).collect();
        let b: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s, s.beta_deg)).collect();
        chart
            .draw_series(LineSeries::new(k, ck.stroke_width(2)))
            .map_err(err(title))?;
        chart
            .draw_series(LineSeries::new(b, cb.stroke_width(2)))
            .map_err(err(title))?;
        Ok(())
    })
}

/// The axes of an x–y figure: ranges, descriptions, and whether x ticks are integers.
struct Axes<'d> {
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &'d str,
    y_desc: &'d str,
    integer_x: bool,
}

/// The canvas every x–y figure shares: a titled chart `plot_h` px high on the common
/// width, its mesh in the common fonts, and the legend strip below; `draw` adds the
/// series.
fn xy_figure(
    title: &str,
    plot_h: u32,
    legend: &[LegendEntry],
    axes: Axes<'_>,
    draw: impl FnOnce(
        &mut ChartContext<
            '_,
            SVGBackend<'_>,
            Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
        >,
    ) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (WIDTH_PX, plot_h + legend_height(legend.len()))).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let (top, bottom) = root.split_vertically(plot_h);
        let (x0, x1) = (axes.x.start, axes.x.end);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, font(TITLE_PX))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(56)
            .build_cartesian_2d(axes.x, axes.y)
            .map_err(err(title))?;
        let integer = |x: &f64| {
            if x.fract().abs() < 1e-9 {
                format!("{x:.0}")
            } else {
                String::new()
            }
        };
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(axes.x_desc)
            .y_desc(axes.y_desc)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_PX))
            .light_line_style(WHITE.mix(0.0));
        if axes.integer_x {
            mesh.x_labels((x1 - x0).round() as usize + 1)
                .x_label_formatter(&integer);
        }
        mesh.draw().map_err(err(title))?;
        draw(&mut chart)?;
        draw_legend(&bottom, legend, title)?;
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

/// One point of the weights-versus-residual front for [`front_svg`].
pub struct FrontMark {
    pub weights: usize,
    /// Largest |residual| / tolerance.
    pub ratio: f64,
    /// The proven best at this count (filled), or the best found (open).
    pub proven: bool,
}

/// The weights-versus-residual front: largest |residual|/tolerance against the number
/// of weights (filled: proven best at that count; open: best found), with the tolerance
/// line at 1.
pub fn front_svg(title: &str, points: &[FrontMark], recommended: Option<&FrontMark>) -> Result<String, PlotError> {
    let all = || points.iter().chain(recommended);
    let w0 = all().map(|p| p.weights).min().unwrap_or(0) as f64;
    let w1 = all().map(|p| p.weights).max().unwrap_or(1) as f64;
    // NOTE: 15 % headroom above the larger of the points and the tolerance line.
    let y_max = all().map(|p| p.ratio).fold(1.0f64, f64::max) * 1.15;
    let (cp, ct, cr) = (PALETTE[1], PALETTE[0], RED);
    let mut legend = vec![
        LegendEntry {
            label: "best found (filled: proven best)".into(),
            swatch: Swatch::Bar(cp),
        },
        LegendEntry {
            label: "tolerance (|residual| = 1)".into(),
            swatch: Swatch::Line(ct),
        },
    ];
    if recommended.is_some() {
        legend.push(LegendEntry {
            label: "recommended (rank 1)".into(),
            swatch: Swatch::Bar(cr),
        });
    }
    // NOTE: 300 px: a small figure beside the front table it illustrates.
    let axes = Axes {
        x: (w0 - 0.5)..(w1 + 0.5),
        y: 0.0..y_max,
        x_desc: "number of weights",
        y_desc: "largest |residual| / tolerance",
        integer_x: true,
    };
    xy_figure(title, 300, &legend, axes, |chart| {
        chart
            .draw_series(LineSeries::new(
                vec![(w0 - 0.5, 1.0), (w1 + 0.5, 1.0)],
                ct.stroke_width(2),
            ))
            .map_err(err(title))?;
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.weights as f64, p.ratio)),
                cp.mix(0.6).stroke_width(1),
            ))
            .map_err(err(title))?;
        chart
            .draw_series(points.iter().map(|p| {
                let style = if p.proven { cp.filled() } else { cp.stroke_width(2) };
                Circle::new((p.weights as f64, p.ratio), 6, style)
            }))
            .map_err(err(title))?;
        if let Some(r) = recommended {
            // NOTE: a diamond of 9 px half-width: larger than the 6 px circles, so it
            // reads on top of a front point it coincides with.
            let (x, y) = (r.weights as f64, r.ratio);
            chart
                .draw_series(std::iter::once(plotters::element::Polygon::new(
                    vec![
                        (x - 0.18, y),
                        (x, y + 0.05 * y_max),
                        (x + 0.18, y),
                        (x, y - 0.05 * y_max),
                    ],
                    cr.mix(0.85).filled(),
                )))
                .map_err(err(title))?;
        }
        Ok(())
    })
}

/// One set's readings against their order of entry, with the median and the outlier
/// band median ± 3.5 robust σ (the modified z-score limit of `measure`,
/// docs/measurement.md); readings outside the band are drawn as open circles.
pub fn readings_svg(set: &str, periods_s: &[f64]) -> Result<String, PlotError> {
    use crate::measure::pendulum::{OUTLIER_Z, median, robust_center_scale};
    let title = format!("set {set}: readings in order of entry");
    let n = periods_s.len().max(1);
    let med = median(periods_s);
    let band = robust_center_scale(periods_s).map(|(_, s)| OUTLIER_Z * s);
    let (mut lo, mut hi) = periods_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if let Some(b) = band {
        lo = lo.min(med - b);
        hi = hi.max(med + b);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        lo = 0.0;
        hi = 1.0;
    }
    // NOTE: a margin of 10 % of the span (or 1 ms when all readings agree) keeps the
    // points off the frame.
    let pad = ((hi - lo) * 0.1).max(1e-3);
    let (cp, cm) = (PALETTE[0], PALETTE[1]);
    let legend = [
        LegendEntry {
            label: "reading".into(),
            swatch: Swatch::Line(cp),
        },
        LegendEntry {
            label: format!("median and ±{OUTLIER_Z} robust σ outlier band"),
            swatch: Swatch::Line(cm),
        },
    ];
    // NOTE: 240 px: one small multiple per set, several to a printed page.
    let plot_h = 240;
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (WIDTH_PX, plot_h + legend_height(legend.len()))).into_drawing_area();
        root.fill(&WHITE).map_err(err(&title))?;
        let (top, bottom) = root.split_vertically(plot_h);
        let mut chart = ChartBuilder::on(&top)
            .caption(&title, font(TITLE_PX))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5..(n as f64 + 0.5), (lo - pad)..(hi + pad))
            .map_err(err(&title))?;
        chart
            .configure_mesh()
            .x_desc("reading (order of entry)")
            .y_desc("period (s)")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_labels(n.min(20))
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_PX))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err(&title))?;
        if med.is_finite() {
            let x = [0.5, n as f64 + 0.5];
            chart
                .draw_series(LineSeries::new(x.map(|x| (x, med)), cm.stroke_width(2)))
                .map_err(err(&title))?;
            if let Some(b) = band {
                for y in [med - b, med + b] {
                    chart
                        .draw_series(LineSeries::new(x.map(|x| (x, y)), cm.mix(0.6).stroke_width(1)))
                        .map_err(err(&title))?;
                }
            }
        }
        chart
            .draw_series(periods_s.iter().enumerate().map(|(i, &v)| {
                let outside = band.is_some_and(|b| (v - med).abs() > b);
                let style = if outside { cp.stroke_width(2) } else { cp.filled() };
                Circle::new((i as f64 + 1.0, v), 4, style)
            }))
            .map_err(err(&title))?;
        draw_legend(&bottom, &legend, &title)?;
        root.present().map_err(err(&title))?;
    }
    Ok(svg)
}

/// One point of a control chart: its value and u, the limits it was judged against
/// (centre, lower, upper; `None` before the chart has enough history) and whether a
/// run rule flagged it.
pub struct ChartPoint {
    pub value: f64,
    pub u: f64,
    pub limits: Option<(f64, f64, f64)>,
    pub flagged: bool,
}

/// An individuals control chart: the points in date order with ±u bars, each point's
/// centre and limits as steps (they come from the points before it), flagged points
/// as large red rings; the x axis numbers the points as the table beside it does.
pub fn control_chart_svg(title: &str, y_label: &str, points: &[ChartPoint]) -> Result<String, PlotError> {
    let n = points.len().max(1);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in points {
        for y in [p.value - p.u, p.value + p.u] {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        if let Some((_, l, u)) = p.limits {
            lo = lo.min(l);
            hi = hi.max(u);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        lo = 0.0;
        hi = 1.0;
    }
    // NOTE: 10 % of the span as margin (or 1e-9 of the value when every point agrees)
    // keeps the points and limits off the frame.
    let pad = ((hi - lo) * 0.1).max(hi.abs() * 1e-9).max(f64::MIN_POSITIVE);
    let (cp, cl, cf) = (PALETTE[1], RGBColor(90, 90, 90), PALETTE[0]);
    let legend = [
        LegendEntry {
            label: "value ± u, in date order".into(),
            swatch: Swatch::Line(cp),
        },
        LegendEntry {
            label: "centre (mean of the earlier points)".into(),
            swatch: Swatch::Line(cl),
        },
        LegendEntry {
            label: "limits: centre ± 2.66 MR̄ of the earlier points".into(),
            swatch: Swatch::Line(cf),
        },
        LegendEntry {
            label: "out of control (ringed)".into(),
            swatch: Swatch::Bar(cf),
        },
    ];
    // NOTE: 300 px: one chart per quantity, two to a printed page with their tables.
    let plot_h = 300;
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (WIDTH_PX, plot_h + legend_height(legend.len()))).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let (top, bottom) = root.split_vertically(plot_h);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, font(TITLE_PX))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(112)
            .build_cartesian_2d(0.5..(n as f64 + 0.5), (lo - pad)..(hi + pad))
            .map_err(err(title))?;
        chart
            .configure_mesh()
            .x_desc("point (date order, as in the table)")
            .y_desc(y_label)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_labels(n.min(20))
            .y_label_formatter(&|y| format!("{y:.4e}"))
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_PX))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err(title))?;
        // Each point's limits as a step from half a point before it to half after.
        for (i, p) in points.iter().enumerate() {
            let Some((c, l, u)) = p.limits else { continue };
            let x = [i as f64 + 0.5, i as f64 + 1.5];
            chart
                .draw_series(LineSeries::new(x.map(|x| (x, c)), cl.stroke_width(2)))
                .map_err(err(title))?;
            for y in [l, u] {
                chart
                    .draw_series(LineSeries::new(x.map(|x| (x, y)), cf.mix(0.7).stroke_width(2)))
                    .map_err(err(title))?;
            }
        }
        chart
            .draw_series(LineSeries::new(
                points.iter().enumerate().map(|(i, p)| (i as f64 + 1.0, p.value)),
                cp.mix(0.5).stroke_width(1),
            ))
            .map_err(err(title))?;
        for (i, p) in points.iter().enumerate() {
            let x = i as f64 + 1.0;
            chart
                .draw_series(LineSeries::new(
                    [(x, p.value - p.u), (x, p.value + p.u)],
                    cp.stroke_width(1),
                ))
                .map_err(err(title))?;
        }
        chart
            .draw_series(points.iter().enumerate().map(|(i, p)| {
                Circle::new(
                    (i as f64 + 1.0, p.value),
                    4,
                    if p.flagged { cf.filled() } else { cp.filled() },
                )
            }))
            .map_err(err(title))?;
        chart
            .draw_series(
                points
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| p.flagged)
                    .map(|(i, p)| Circle::new((i as f64 + 1.0, p.value), 10, cf.stroke_width(3))),
            )
            .map_err(err(title))?;
        draw_legend(&bottom, &legend, title)?;
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests;
