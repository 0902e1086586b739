use super::*;

fn is_125(step: f64) -> bool {
    let e = step.log10().floor();
    let m = step / 10f64.powf(e);
    [1.0, 2.0, 5.0, 10.0].iter().any(|c| (m - c).abs() < 1e-9)
}

#[test]
fn nice_step_rounds_up_to_1_2_5() {
    assert_eq!(nice_step(0.9), 1.0);
    assert_eq!(nice_step(1.0), 1.0);
    assert_eq!(nice_step(1.1), 2.0);
    assert_eq!(nice_step(2.5), 5.0);
    assert_eq!(nice_step(7.0), 10.0);
    assert!((nice_step(0.013) - 0.02).abs() < 1e-15);
    assert_eq!(nice_step(3000.0), 5000.0);
}

#[test]
fn linear_ticks_contain_range_and_use_1_2_5_steps() {
    for &(lo, hi) in &[
        (0.0, 1.0),
        (-3.7, 12.2),
        (0.013, 0.0171),
        (273.15, 280.0),
        (-1e5, 3e6),
        (5.0, 5.0),
        (0.0, 86400.0),
    ] {
        for max in [3usize, 5, 8, 11] {
            let t = linear_ticks(lo, hi, max, true);
            assert!(
                t.min <= lo.min(hi) && t.max >= hi.max(lo),
                "{t:?} for {lo}..{hi}"
            );
            assert!(is_125(t.step), "step {} for {lo}..{hi}", t.step);
            assert!(
                t.major.len() >= 2 && t.major.len() <= max,
                "{} ticks, max {max}, {lo}..{hi}",
                t.major.len()
            );
            // Equally spaced by the step, first and last at the (expanded) axis ends.
            for w in t.major.windows(2) {
                assert!(((w[1] - w[0]) - t.step).abs() < 1e-9 * t.step);
            }
            assert!((t.major[0] - t.min).abs() < 1e-9 * t.step);
            assert!((t.major.last().unwrap() - t.max).abs() < 1e-9 * t.step);
        }
    }
    // The textbook case: 0..1 with 6 ticks is 0, 0.2, ..., 1.
    let t = linear_ticks(0.0, 1.0, 6, true);
    assert_eq!(t.step, 0.2);
    assert_eq!(t.major.len(), 6);
    // Fixed ranges keep their ends, ticks inside.
    let t = linear_ticks(0.05, 0.95, 6, false);
    assert_eq!((t.min, t.max), (0.05, 0.95));
    assert!(t.major.iter().all(|&v| (0.05..=0.95).contains(&v)));
    assert!((t.major[0] - 0.2).abs() < 1e-12 && t.step == 0.2);
}

#[test]
fn log_ticks_sit_at_decades() {
    let t = log_ticks(3e-7, 0.02, 12, true);
    assert_eq!(t.min, 1e-7);
    assert!((t.max - 0.1).abs() < 1e-15);
    assert_eq!(t.major.len(), 7);
    for (k, v) in t.major.iter().enumerate() {
        let e = -7 + k as i32;
        assert!((v / 10f64.powi(e) - 1.0).abs() < 1e-12, "{v} is not 1e{e}");
    }
    // Minor ticks 2..9 in each decade: 8 per decade, 6 decades.
    assert_eq!(t.minor.len(), 48);
    // Many decades: every other decade, still decades.
    let t = log_ticks(1e-12, 1e3, 6, true);
    assert!(t.step >= 2.0 && t.major.len() <= 8);
    for v in &t.major {
        let e = v.log10();
        assert!((e - e.round()).abs() < 1e-9 && (e.round() as i64) % t.step as i64 == 0);
    }
    // Narrow range: 2 and 5 are labelled as well.
    let t = log_ticks(1.5, 8.0, 10, true);
    assert_eq!((t.min, t.max), (1.0, 10.0));
    assert_eq!(t.major, vec![1.0, 2.0, 5.0, 10.0]);
}

#[test]
fn tick_labels_are_plain_and_signed() {
    assert_eq!(linear_label(0.2, 0.2, 1.0), "0.2");
    assert_eq!(linear_label(-5.0, 5.0, 10.0), "\u{2212}5");
    assert_eq!(linear_label(3e-5, 1e-5, 5e-5), "3e-5");
    assert_eq!(linear_label(2.5e6, 5e5, 3e6), "2.5e6");
    assert_eq!(log_label(0.01, true).0, "0.01");
    assert_eq!(log_label(1e-5, false), ("10".to_string(), Some(-5)));
}

fn sample_chart() -> Chart {
    let mut c = Chart::new(
        "Front height <three runs>",
        "time t [h]",
        "front height z_f [m]",
    );
    for (k, name) in ["run A", "run B", "run C & D"].iter().enumerate() {
        let pts = (0..50)
            .map(|i| (i as f64, 0.01 * (k as f64 + 1.0) * (i as f64).sqrt()))
            .collect();
        c.series.push(Series::line(*name, pts));
    }
    c
}

#[test]
fn svg_is_well_formed_with_labels_and_legend() {
    let svg = render_svg(&sample_chart());
    let doc = resvg::usvg::roxmltree::Document::parse(&svg).expect("well-formed XML");
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.children().filter_map(|t| t.text()).collect::<String>())
        .collect();
    for needle in [
        "time t [h]",
        "front height z_f [m]",
        "Front height <three runs>",
        "run A",
        "run B",
        "run C & D",
    ] {
        assert!(
            texts.iter().any(|t| t == needle),
            "missing text {needle:?} in {texts:?}"
        );
    }
    let legend: Vec<_> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("legend-entry"))
        .collect();
    assert_eq!(legend.len(), 3);
    assert!(svg.contains("font-family=\"DejaVu Sans\""));
    // Three distinct colours.
    let mut colors: Vec<_> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("series"))
        .map(|n| n.attribute("stroke").unwrap().to_string())
        .collect();
    colors.dedup();
    assert_eq!(colors.len(), 3);
    // Parses for rendering too.
    let opt = resvg::usvg::Options {
        fontdb: crate::font::fontdb(),
        ..Default::default()
    };
    resvg::usvg::Tree::from_str(&svg, &opt).unwrap();
}

fn series_path(svg: &str, k: usize) -> String {
    let doc = resvg::usvg::roxmltree::Document::parse(svg).unwrap();
    let key = k.to_string();
    doc.descendants()
        .find(|n| {
            n.attribute("class") == Some("series")
                && n.attribute("data-series") == Some(key.as_str())
        })
        .and_then(|n| n.attribute("d"))
        .unwrap()
        .to_string()
}

#[test]
fn nan_breaks_lines_into_pieces() {
    let pts = vec![
        (0.0, 1.0),
        (1.0, 2.0),
        (2.0, f64::NAN),
        (3.0, 3.0),
        (4.0, 2.0),
        (f64::INFINITY, 1.0),
        (6.0, 1.0),
        (7.0, 2.0),
    ];
    let svg = render_svg(&Chart::new("", "x", "y").with_series(Series::line("s", pts)));
    let d = series_path(&svg, 0);
    assert_eq!(d.matches('M').count(), 3, "{d}");
    assert_eq!(d.matches('L').count(), 3, "{d}");
    // On a log axis, y <= 0 is a gap as well.
    let mut c = Chart::new("", "x", "y").with_series(Series::line(
        "s",
        vec![(1.0, 1.0), (2.0, 0.0), (3.0, 10.0), (4.0, 100.0)],
    ));
    c.y_log = true;
    let d = series_path(&render_svg(&c), 0);
    assert_eq!(
        (d.matches('M').count(), d.matches('L').count()),
        (2, 1),
        "{d}"
    );
}

#[test]
fn swap_axes_puts_x_on_the_vertical_axis() {
    let mut c = Chart::new("", "height z [m]", "water content [-]")
        .with_series(Series::line("w", vec![(0.0, 0.1), (1.0, 0.3)]));
    c.swap_axes = true;
    let svg = render_svg(&c);
    let d = series_path(&svg, 0);
    let nums: Vec<f64> = d
        .split(['M', 'L', ' '])
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect();
    // From (x=0.1, height 0) to (x=0.3, height 1): right and up (SVG y grows downwards).
    assert!(nums[2] > nums[0] && nums[3] < nums[1], "{d}");
    let doc = resvg::usvg::roxmltree::Document::parse(&svg).unwrap();
    let ylab = doc
        .descendants()
        .find(|n| n.attribute("class") == Some("y-label"))
        .unwrap();
    assert_eq!(ylab.text(), Some("height z [m]"));
}

#[test]
fn png_has_the_requested_size_and_decodes() {
    let mut c = sample_chart();
    c.markers.push(Marker {
        x: 20.0,
        y: 0.05,
        label: "measured".into(),
        color: None,
    });
    c.hlines.push(RefLine {
        value: 0.04,
        label: "target".into(),
        color: None,
    });
    let png = render_png(&c, 640, 400).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 640);
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 400);
    let img = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
    assert_eq!((img.width(), img.height()), (640, 400));
    // Something was drawn: some pixels are neither white nor grey (the series colours).
    let coloured = img
        .pixels()
        .iter()
        .filter(|p| p.red() != p.green() || p.green() != p.blue())
        .count();
    assert!(coloured > 500, "{coloured}");
    // Text was rendered with the embedded font: dark pixels above the plot, in the title band.
    let title_dark = (0..640u32)
        .flat_map(|x| (5..30u32).map(move |y| (x, y)))
        .filter(|&(x, y)| img.pixel(x, y).unwrap().red() < 100)
        .count();
    assert!(title_dark > 100, "title pixels {title_dark}");
}

#[test]
fn invalid_ranges_are_refused() {
    let mut c = sample_chart();
    c.x_range = Some((1.0, 1.0));
    assert!(matches!(
        c.validate(),
        Err(PlotError::InvalidRange { axis: "x", .. })
    ));
    c.x_range = Some((0.0, 1.0));
    c.x_log = true;
    assert!(c.validate().is_err());
    assert!(render_png(&sample_chart(), 0, 10).is_err());
    // render_svg still draws, with the data range.
    assert!(render_svg(&c).contains("</svg>"));
}

#[test]
fn write_chart_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("sub").join("front.v2");
    write_chart(&stem, &sample_chart()).unwrap();
    let svg = std::fs::read_to_string(dir.path().join("sub/front.v2.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    let png = std::fs::read(dir.path().join("sub/front.v2.png")).unwrap();
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 1600);
}

#[test]
fn long_titles_shrink_to_fit() {
    let mut c = sample_chart();
    c.title = "A very long title ".repeat(8);
    let svg = render_svg(&c);
    let doc = resvg::usvg::roxmltree::Document::parse(&svg).unwrap();
    let t = doc
        .descendants()
        .find(|n| n.attribute("class") == Some("title"))
        .unwrap();
    let size: f64 = t.attribute("font-size").unwrap().parse().unwrap();
    assert!(
        (0.6 * TITLE_SIZE - 1e-9..TITLE_SIZE).contains(&size),
        "{size}"
    );
    // Short titles keep the full size.
    let svg = render_svg(&sample_chart());
    assert!(svg.contains(&format!(
        "font-size=\"{TITLE_SIZE}\" text-anchor=\"middle\">Front height"
    )));
}

#[test]
fn chart_json_round_trip_with_defaults() {
    let c: Chart = serde_json::from_str(
        r#"{"title": "t", "series": [{"label": "a", "points": [[0, 1], [1, 2]]}]}"#,
    )
    .unwrap();
    assert_eq!(c.width, 800.0);
    assert_eq!(c.series[0].style, Style::Line);
    assert!(render_svg(&c).contains(">a</text>"));
}

/// A marker label too long for either side of its point stays inside the image, and labels
/// with `_{…}` get a subscript.
#[test]
fn long_marker_labels_stay_in_the_image_and_subscripts_render() {
    let mut chart = Chart::new("t", "x", "y");
    chart
        .series
        .push(Series::line("s", vec![(0.0, 0.0), (100.0, 1.0)]));
    let label = "a label far too long for either side of the point it marks, T_{f}";
    chart.markers.push(Marker {
        x: 12.0,
        y: 0.5,
        label: label.into(),
        color: None,
    });
    let svg = render_svg(&chart);
    let notes = &svg[svg.find("<g class=\"notes\">").unwrap()..];
    let text = &notes[notes.find("<text x=\"").unwrap() + 9..];
    let x: f64 = text[..text.find('"').unwrap()].parse().unwrap();
    assert!(x >= 0.0, "label starts inside the image: x = {x}");
    assert!(notes.contains("text-anchor=\"start\""));
    assert!(notes.contains("<tspan baseline-shift=\"sub\""), "{notes}");
}
