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
        Level::P997Lognormal,
    )
    .unwrap();
    assert!(s.starts_with("<svg") && s.contains("requirement 5°") && s.contains("run log-normal fit (99.7 % = "));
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
    assert!(
        s.contains("0° (+x)") && s.contains("seen from +z") && s.contains("mirrored"),
        "clock convention"
    );
}

/// Every `font-size` in `svg`, in px.
fn font_sizes(svg: &str) -> Vec<f64> {
    svg.split("font-size=\"")
        .skip(1)
        .filter_map(|t| t.split('"').next()?.parse().ok())
        .collect()
}

fn front_marks() -> Vec<FrontMark> {
    (5..=12)
        .map(|w| FrontMark {
            weights: w,
            ratio: 0.5 / (w as f64 - 4.0),
            proven: w <= 7,
        })
        .collect()
}

/// One marker per count, filled for the proven counts only.
#[test]
fn front_draws_a_marker_per_count() {
    let svg = front_svg("f", &front_marks(), None).unwrap();
    let circles: Vec<&str> = svg.split("<circle").skip(1).collect();
    assert_eq!(circles.len(), 8, "{svg}");
    let filled = circles
        .iter()
        .filter(|c| !c.split("/>").next().unwrap_or("").contains("fill=\"none\""))
        .count();
    assert_eq!(filled, 3, "{svg}");
}

#[test]
fn every_text_is_at_least_11_px() {
    let v: Vec<f64> = (1..200).map(|k| 1.0 + (k as f64 * 0.37).sin().abs()).collect();
    let hist = histogram_svg(
        "h",
        "deg",
        &[Series { label: "a", values: &v }],
        Some(5.0),
        Level::P95Lognormal,
    )
    .unwrap();
    assert!(
        hist.contains("a log-normal fit (95 % = "),
        "the legend reads the fit at the level"
    );
    let samples: Vec<TraceSample> = (0..50)
        .map(|k| TraceSample {
            t_s: k as f64 * 0.1,
            kappa_deg: 1.0,
            beta_deg: 2.0,
            omega_p_rad_s: [0.0; 3],
        })
        .collect();
    let trace = trace_svg("t", &samples).unwrap();
    let holes: Vec<MapHole> = (0..20)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 20.0;
            MapHole {
                id: "U01",
                xy_m: (0.085 * a.cos(), 0.085 * a.sin()),
                upper: k % 2 == 0,
                mass_kg: if k % 3 == 0 { 0.008 } else { 0.0 },
                part: (k % 3 == 0).then_some("W-M6-16"),
            }
        })
        .collect();
    let map = hole_map_svg("m", &holes).unwrap();
    let front = front_svg("f", &front_marks(), None).unwrap();
    for svg in [&hist, &trace, &map, &front] {
        let sizes = font_sizes(svg);
        assert!(!sizes.is_empty());
        assert!(sizes.iter().all(|&s| s >= 11.0), "{sizes:?}");
    }
}

#[test]
fn labels_are_pushed_clear_of_what_is_drawn() {
    // A label to the right of a 10 px circle at (100, 100), with a box in its way.
    let taken = [(90.0, 90.0, 110.0, 110.0), (112.0, 95.0, 130.0, 105.0)];
    let b = place_label((100.0, 100.0), (1.0, 0.0), 10.0, 40.0, 14.0, &taken);
    assert!(taken.iter().all(|t| !overlaps(&b, t)), "{b:?}");
    assert!(b.0 >= 110.0, "beside, not on, the circle: {b:?}");
}
