//! The hole map: both planes to scale around the holes, weights and labels placed
//! without overlaps, the 0° clock direction and its sense marked.

use super::*;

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

/// An axis-aligned box in pixels: x0, y0, x1, y1.
pub(super) type PxBox = (f64, f64, f64, f64);

pub(super) fn overlaps(a: &PxBox, b: &PxBox) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Where a label of `w × h` px goes beside a marker of radius `r` at pixel `p`: along
/// the unit direction `d` (outward or inward), its near edge `gap + r` from the centre,
/// pushed further along `d` until it overlaps no box in `taken`. Returns its box.
pub(super) fn place_label(p: (f64, f64), d: (f64, f64), r: f64, w: f64, h: f64, taken: &[PxBox]) -> PxBox {
    // NOTE: 4 px between a circle and its label; 3 px steps, at most 12, when crowded.
    let mut dist = r + 4.0;
    let mut b = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..12 {
        let cx = p.0 + d.0 * dist + d.0 * w / 2.0;
        let cy = p.1 + d.1 * dist + d.1 * h / 2.0;
        b = (cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0);
        if !taken.iter().any(|t| overlaps(&b, t)) {
            break;
        }
        dist += 3.0;
    }
    b
}

/// Top view of both correction planes (upper above lower), installed weights drawn
/// by mass and labelled beside their circles with hole and part, outward; empty holes
/// labelled with their id, inward.
pub fn hole_map_svg(title: &str, holes: &[MapHole<'_>]) -> Result<String, PlotError> {
    let scale = MapScale {
        r_max_m: holes
            .iter()
            .map(|h| h.xy_m.0.hypot(h.xy_m.1))
            .fold(0.0f64, f64::max)
            .max(1e-3),
        m_max_kg: holes.iter().map(|h| h.mass_kg).fold(0.0f64, f64::max).max(1e-9),
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, MAP_TITLE_H + 2 * MAP_PANEL_H)).into_drawing_area();
        root.fill(&WHITE).map_err(err(title))?;
        let centred = TextStyle::from(font(TITLE_PX)).pos(Pos::new(HPos::Center, VPos::Center));
        root.draw(&Text::new(
            title.to_string(),
            (WIDTH_PX as i32 / 2, MAP_TITLE_H as i32 / 2),
            centred,
        ))
        .map_err(err(title))?;
        let (_, panels) = root.split_vertically(MAP_TITLE_H);
        let (upper_area, lower_area) = panels.split_vertically(MAP_PANEL_H);
        for (area, upper) in [(upper_area, true), (lower_area, false)] {
            let on_plane: Vec<&MapHole> = holes.iter().filter(|h| h.upper == upper).collect();
            plane_panel(&root, &area, upper, &on_plane, &scale).map_err(err(title))?;
        }
        root.present().map_err(err(title))?;
    }
    Ok(svg)
}

// NOTE: panels stacked, not side by side, so each ring is ~250 px across at 720 px
// width with room for horizontal labels left and right of it.
/// Heights (px) of the map's title and of each plane's panel and panel title.
const MAP_TITLE_H: u32 = 34;
const MAP_PANEL_H: u32 = 400;
const MAP_PANEL_TITLE_H: u32 = 26;
/// The x and y tick-label areas (px) of a panel's plot.
const MAP_X_AREA: u32 = 44;
const MAP_Y_AREA: u32 = 60;

/// What every panel of one map is drawn to: the ring's largest radius (m) and the
/// largest installed mass (kg).
struct MapScale {
    r_max_m: f64,
    m_max_kg: f64,
}

/// A panel's plot, in millimetres of G's x and y.
type MapChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// One plane's panel: its title, the clock convention beside it, the holes to scale
/// with their markers, then the labels (on `root`, whose pixels the boxes are in).
fn plane_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    upper: bool,
    on_plane: &[&MapHole],
    scale: &MapScale,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let name = if upper {
        "upper plane (+z), seen from +z"
    } else {
        "lower plane (−z), seen from +z — from below it is mirrored"
    };
    let (head, body) = area.split_vertically(MAP_PANEL_TITLE_H);
    let panel_style = TextStyle::from(font(PANEL_TITLE_PX)).pos(Pos::new(HPos::Center, VPos::Center));
    head.draw(&Text::new(
        name,
        (WIDTH_PX as i32 / 2, MAP_PANEL_TITLE_H as i32 / 2),
        panel_style,
    ))?;
    // NOTE: to scale around the holes: the ring with a 90 % margin for labels on both
    // axes, in a square plot (its width chosen so x and y pixels match); the convention
    // is written beside it.
    let square = MAP_PANEL_H - MAP_PANEL_TITLE_H - MAP_X_AREA + MAP_Y_AREA;
    let (body, side) = body.split_horizontally(square);
    clock_notes(&side, upper)?;
    let r_mm = scale.r_max_m * 1e3 * 1.9;
    let mut chart = ChartBuilder::on(&body)
        .margin(10)
        .x_label_area_size(MAP_X_AREA)
        .y_label_area_size(MAP_Y_AREA)
        .build_cartesian_2d(-r_mm..r_mm, -r_mm..r_mm)?;
    chart
        .configure_mesh()
        .x_desc("x_G (mm)")
        .y_desc("y_G (mm)")
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_PX))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    clock_marks(&mut chart, scale.r_max_m * 1e3)?;
    // Markers first, then labels, so no label is hidden under a circle.
    let marks = hole_markers(&mut chart, on_plane, scale.m_max_kg)?;
    hole_labels(root, on_plane, &marks)
}

/// The clock convention in words, beside a panel; the lower plane adds how it looks
/// from below.
fn clock_notes<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    upper: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut lines = vec!["clock angle:", "0° = +x_G (arrow)", "counter-clockwise (arc)"];
    if upper {
        lines.push("as seen from +z");
    } else {
        lines.extend([
            "as seen from +z;",
            "from below (−z) this plane",
            "is mirrored: clockwise",
        ]);
    }
    let style = TextStyle::from(font(AXIS_PX)).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, l) in lines.iter().enumerate() {
        side.draw(&Text::new(l.to_string(), (40, 40 + 22 * k as i32), style.clone()))?;
    }
    Ok(())
}

/// A hole's marker on the map: its centre and radius in pixels.
struct Marker {
    centre_px: (f64, f64),
    r_px: f64,
}

/// Every hole's ring, and a filled disc of area ∝ mass where a weight is installed.
fn hole_markers<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    on_plane: &[&MapHole],
    m_max_kg: f64,
) -> Result<Vec<Marker>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut marks = Vec::with_capacity(on_plane.len());
    for h in on_plane {
        let p = (h.xy_m.0 * 1e3, h.xy_m.1 * 1e3);
        chart.draw_series(std::iter::once(Circle::new(p, 4, BLACK.mix(0.5).stroke_width(1))))?;
        // NOTE: marker area ∝ mass, so the eye reads mass, not radius.
        let r = if h.mass_kg > 0.0 {
            4.0 + 12.0 * (h.mass_kg / m_max_kg).sqrt()
        } else {
            4.0
        };
        if h.mass_kg > 0.0 {
            chart.draw_series(std::iter::once(Circle::new(p, r as i32, PALETTE[1].mix(0.7).filled())))?;
        }
        let (px, py) = chart.backend_coord(&p);
        marks.push(Marker {
            centre_px: (px as f64, py as f64),
            r_px: r,
        });
    }
    Ok(marks)
}

/// Labels beside the markers, none over a marker or an earlier label: a weight's
/// hole and part outward, an empty hole's id inward.
fn hole_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    on_plane: &[&MapHole],
    marks: &[Marker],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut taken: Vec<PxBox> = marks
        .iter()
        .map(|m| {
            let ((x, y), r) = (m.centre_px, m.r_px);
            (x - r, y - r, x + r, y + r)
        })
        .collect();
    for (h, m) in on_plane.iter().zip(marks) {
        let (p, r) = (m.centre_px, m.r_px);
        let len = h.xy_m.0.hypot(h.xy_m.1);
        // Outward in pixel space (y grows downwards); a hole at the centre labels to the right.
        let out = if len > 0.0 {
            (h.xy_m.0 / len, -h.xy_m.1 / len)
        } else {
            (1.0, 0.0)
        };
        let (text, px, dir, color) = match h.part {
            Some(part) if h.mass_kg > 0.0 => (format!("{} {part}", h.id), HOLE_LABEL_PX, out, BLACK),
            _ => (
                h.id.to_string(),
                EMPTY_HOLE_LABEL_PX,
                (-out.0, -out.1),
                RGBColor(90, 90, 90),
            ),
        };
        let b = place_label(p, dir, r, text_width_px(&text, px), px * 1.2, &taken);
        taken.push(b);
        let style = TextStyle::from(font(px))
            .color(&color)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let c = (((b.0 + b.2) / 2.0) as i32, ((b.1 + b.3) / 2.0) as i32);
        root.draw(&Text::new(text, c, style))?;
    }
    Ok(())
}

/// The clock convention drawn inside a hole ring of radius `r_mm`: an arrow along +x
/// labelled 0°, and an arc with an arrowhead for the sense (counter-clockwise seen
/// from +z, [`crate::balance::sheet::CLOCK_CONVENTION`]).
pub(super) fn clock_marks<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    r_mm: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    // NOTE: inside half the ring radius: the empty holes' labels sit just inside the
    // ring, the weights' outside it.
    let (len, arc_r) = (0.35 * r_mm, 0.22 * r_mm);
    let ink = RGBColor(60, 60, 60);
    chart.draw_series(LineSeries::new(vec![(0.0, 0.0), (len, 0.0)], ink.stroke_width(2)))?;
    let head = 0.06 * r_mm;
    chart.draw_series(std::iter::once(Polygon::new(
        vec![(len + head, 0.0), (len - head, head * 0.6), (len - head, -head * 0.6)],
        ink.filled(),
    )))?;
    let deg = |a: f64| a.to_radians();
    let arc: Vec<(f64, f64)> = (15..=75)
        .map(|a| (arc_r * deg(a as f64).cos(), arc_r * deg(a as f64).sin()))
        .collect();
    chart.draw_series(LineSeries::new(arc, ink.stroke_width(2)))?;
    let (ex, ey) = (arc_r * deg(75.0).cos(), arc_r * deg(75.0).sin());
    // The arrowhead points along the arc's tangent at 75° (counter-clockwise).
    let (tx, ty) = (-deg(75.0).sin(), deg(75.0).cos());
    let (nx, ny) = (-ty, tx);
    chart.draw_series(std::iter::once(Polygon::new(
        vec![
            (ex + tx * head, ey + ty * head),
            (ex - tx * head + nx * head * 0.6, ey - ty * head + ny * head * 0.6),
            (ex - tx * head - nx * head * 0.6, ey - ty * head - ny * head * 0.6),
        ],
        ink.filled(),
    )))?;
    let style = TextStyle::from(font(TICK_PX))
        .color(&ink)
        .pos(Pos::new(HPos::Center, VPos::Center));
    chart.draw_series(std::iter::once(Text::new(
        "0° (+x)",
        (0.5 * len, -0.12 * r_mm),
        style.clone(),
    )))?;
    chart.draw_series(std::iter::once(Text::new("90°", (0.0, arc_r * 1.25), style)))?;
    Ok(())
}
