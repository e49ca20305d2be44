//! SVG plots (plotters, SVG backend): histograms of κ_max/β_max with the log-normal
//! fit and the requirement line, κ(t)/β(t) traces, and the hole map.
//!
//! Every function returns the SVG document as a `String`, so the report can inline it
//! and the CLI can write it to a file.

use crate::dynamics::TraceSample;
use crate::stats::{lognormal_fit, normal_quantile};
use plotters::prelude::*;
use thiserror::Error;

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

/// Histogram of one or more samples (as probability density) with each sample's
/// log-normal fit (Eqs 5.2–5.3) overlaid and a vertical requirement line.
pub fn histogram_svg(
    title: &str,
    x_label: &str,
    series: &[Series<'_>],
    requirement: Option<f64>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let all: Vec<f64> = series
            .iter()
            .flat_map(|s| s.values.iter().copied())
            .filter(|v| v.is_finite())
            .collect();
        let max_v = all.iter().copied().fold(0.0f64, f64::max);
        // NOTE: the x range covers the largest sample and the requirement with a 5 % margin.
        let x_max = (max_v.max(requirement.unwrap_or(0.0)) * 1.05).max(1e-6);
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
        let root = SVGBackend::with_string(&mut svg, (720, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(err(title))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("probability density (1/deg)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err(title))?;
        for (k, (s, h)) in series.iter().zip(&hists).enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(h.iter().enumerate().map(|(b, &y)| {
                    Rectangle::new([(b as f64 * w, 0.0), ((b + 1) as f64 * w, y)], c.mix(0.35).filled())
                }))
                .map_err(err(title))?
                .label(s.label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.mix(0.5).filled()));
            if let Some((mu, sig)) = fit(s.values) {
                {
                    let pts: Vec<(f64, f64)> = (1..=300)
                        .map(|i| {
                            let x = x_max * i as f64 / 300.0;
                            (x, lognormal_pdf(x, mu, sig).min(y_max))
                        })
                        .collect();
                    let p997 = (mu + sig * normal_quantile(0.997)).exp();
                    chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(err(title))?
                        .label(format!("{} log-normal fit (99.7 % = {:.2}°)", s.label, p997))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], c.stroke_width(2)));
                }
            }
        }
        if let Some(r) = requirement {
            chart
                .draw_series(LineSeries::new(vec![(r, 0.0), (r, y_max)], BLACK.stroke_width(2)))
                .map_err(err(title))?
                .label(format!("requirement {r}°"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err(title))?;
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

/// κ(t) and β(t) of one run.
pub fn trace_svg(title: &str, samples: &[TraceSample]) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let t_max = samples.last().map(|s| s.t_s).unwrap_or(1.0).max(1e-9);
        let y_max = samples
            .iter()
            .map(|s| s.kappa_deg.max(s.beta_deg))
            .fold(0.0f64, f64::max)
            .max(1e-6)
            * 1.1;
        let root = SVGBackend::with_string(&mut svg, (720, 360)).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_max, 0.0..y_max)
            .map_err(err(title))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("angle (deg)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err(title))?;
        let k: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s, s.kappa_deg)).collect();
        let b: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s, s.beta_deg)).collect();
        let (ck, cb) = (PALETTE[1], PALETTE[0]);
        chart
            .draw_series(LineSeries::new(k, ck.stroke_width(2)))
            .map_err(err(title))?
            .label("coning angle κ")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], ck.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(b, cb.stroke_width(2)))
            .map_err(err(title))?
            .label("B-field angle β")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], cb.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(err(title))?;
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

/// A hole on the hole map.
pub struct MapHole<'a> {
    /// Hole id.
    pub id: &'a str,
    /// Position x, y in G (m).
    pub xy_m: (f64, f64),
    /// Correction plane: true = upper (z > 0).
    pub upper: bool,
    /// Installed mass (kg), 0 if empty.
    pub mass_kg: f64,
    /// Label of the installed part.
    pub part: Option<&'a str>,
}

/// Top view of both correction planes, with installed weights drawn by size.
pub fn hole_map_svg(title: &str, holes: &[MapHole<'_>]) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let r_max = holes
            .iter()
            .map(|h| h.xy_m.0.hypot(h.xy_m.1))
            .fold(0.0f64, f64::max)
            .max(1e-3)
            * 1.35;
        let m_max = holes.iter().map(|h| h.mass_kg).fold(0.0f64, f64::max).max(1e-9);
        let root = SVGBackend::with_string(&mut svg, (820, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(err(title))?;
        let (left, right) = root.split_horizontally(410);
        for (area, upper, name) in [(left, true, "upper plane (+z)"), (right, false, "lower plane (−z)")] {
            let mut chart = ChartBuilder::on(&area)
                .caption(name, ("sans-serif", 14))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(-r_max * 1e3..r_max * 1e3, -r_max * 1e3..r_max * 1e3)
                .map_err(err(title))?;
            chart
                .configure_mesh()
                .x_desc("x_G (mm)")
                .y_desc("y_G (mm)")
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(err(title))?;
            for h in holes.iter().filter(|h| h.upper == upper) {
                let p = (h.xy_m.0 * 1e3, h.xy_m.1 * 1e3);
                chart
                    .draw_series(std::iter::once(Circle::new(p, 4, BLACK.mix(0.5).stroke_width(1))))
                    .map_err(err(title))?;
                if h.mass_kg > 0.0 {
                    // NOTE: marker area ∝ mass, so the eye reads mass, not radius.
                    let r = (4.0 + 14.0 * (h.mass_kg / m_max).sqrt()) as i32;
                    chart
                        .draw_series(std::iter::once(Circle::new(p, r, PALETTE[1].mix(0.7).filled())))
                        .map_err(err(title))?;
                    let label = format!("{} {}", h.id, h.part.unwrap_or(""));
                    chart
                        .draw_series(std::iter::once(Text::new(
                            label,
                            (p.0 + 2.0, p.1 + 6.0),
                            ("sans-serif", 11).into_font(),
                        )))
                        .map_err(err(title))?;
                } else {
                    chart
                        .draw_series(std::iter::once(Text::new(
                            h.id.to_string(),
                            (p.0 + 2.0, p.1 + 3.0),
                            ("sans-serif", 9).into_font().color(&BLACK.mix(0.5)),
                        )))
                        .map_err(err(title))?;
                }
            }
        }
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_is_svg_with_requirement_and_fit() {
        let v: Vec<f64> = (1..200).map(|k| 1.0 + (k as f64 * 0.37).sin().abs() * 5.0).collect();
        let s = histogram_svg(
            "κ_max",
            "deg",
            &[Series {
                label: "run",
                values: &v,
            }],
            Some(5.0),
        )
        .unwrap();
        assert!(s.starts_with("<svg") && s.contains("requirement 5°") && s.contains("log-normal"));
    }

    #[test]
    fn hole_map_draws_both_planes() {
        let holes = [
            MapHole {
                id: "U01",
                xy_m: (0.085, 0.0),
                upper: true,
                mass_kg: 0.005,
                part: Some("W-10"),
            },
            MapHole {
                id: "L01",
                xy_m: (0.085, 0.0),
                upper: false,
                mass_kg: 0.0,
                part: None,
            },
        ];
        let s = hole_map_svg("holes", &holes).unwrap();
        assert!(s.contains("upper plane") && s.contains("lower plane") && s.contains("W-10"));
    }
}
