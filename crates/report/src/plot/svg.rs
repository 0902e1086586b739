//! The SVG document of a laid-out chart: grid, frame, ticks, labels, reference lines, series,
//! markers, legend and title.

use super::*;

pub(super) fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => {}
            c => o.push(c),
        }
    }
    o
}

pub(super) fn f(v: f64) -> String {
    // Two decimals are below a hundredth of a pixel: enough, and keeps files small.
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// The font size (at most `size`, at least 60 % of it) at which `text` fits in `room` px.
pub(super) fn fit_size(text: &str, size: f64, room: f64) -> f64 {
    let w = text_width(&plain(text), size);
    if w <= room || w <= 0.0 {
        size
    } else {
        (size * room / w).max(0.6 * size)
    }
}

pub(super) fn marker_path(shape: Shape, x: f64, y: f64, r: f64) -> String {
    match shape {
        Shape::Circle => format!(
            "M{} {}a{r2} {r2} 0 1 0 {d} 0a{r2} {r2} 0 1 0 -{d} 0Z",
            f(x - r),
            f(y),
            r2 = f(r),
            d = f(2.0 * r)
        ),
        Shape::Square => {
            let s = 0.88 * r;
            format!("M{} {}h{d}v{d}h-{d}Z", f(x - s), f(y - s), d = f(2.0 * s))
        }
        Shape::TriangleUp => {
            let s = 1.2 * r;
            format!(
                "M{} {}L{} {}L{} {}Z",
                f(x),
                f(y - s),
                f(x + s * 0.866),
                f(y + s * 0.5),
                f(x - s * 0.866),
                f(y + s * 0.5)
            )
        }
        Shape::TriangleDown => {
            let s = 1.2 * r;
            format!(
                "M{} {}L{} {}L{} {}Z",
                f(x),
                f(y + s),
                f(x + s * 0.866),
                f(y - s * 0.5),
                f(x - s * 0.866),
                f(y - s * 0.5)
            )
        }
        Shape::Diamond => {
            let s = 1.25 * r;
            format!(
                "M{} {}L{} {}L{} {}L{} {}Z",
                f(x),
                f(y - s),
                f(x + s),
                f(y),
                f(x),
                f(y + s),
                f(x - s),
                f(y)
            )
        }
        Shape::Cross => {
            let s = r;
            format!(
                "M{} {}L{} {}M{} {}L{} {}",
                f(x - s),
                f(y - s),
                f(x + s),
                f(y + s),
                f(x - s),
                f(y + s),
                f(x + s),
                f(y - s)
            )
        }
    }
}

/// Renders the chart as a standalone SVG document (UTF-8), `chart.width × chart.height` px.
///
/// Fixed ranges that [`Chart::validate`] would refuse are ignored (the data range is used).
pub fn render_svg(chart: &Chart) -> String {
    let w = if chart.width.is_finite() && chart.width > 0.0 {
        chart.width
    } else {
        800.0
    };
    let h = if chart.height.is_finite() && chart.height > 0.0 {
        chart.height
    } else {
        500.0
    };
    svg_sized(chart, w, h)
}

pub(super) fn svg_sized(chart_in: &Chart, w: f64, h: f64) -> String {
    let chart = &chart_in.unswapped();
    let styles = resolve(chart);
    let entries = legend_entries(chart);
    let want_legend = !entries.is_empty() && chart.legend != LegendPosition::Hidden;
    let lsize = legend_size(chart, &entries);
    let mut l = layout(chart, None, w, h);
    let mut legend = None;
    if want_legend {
        legend = place_legend(chart, &l, lsize, chart.legend);
        if legend.is_none() {
            l = layout(chart, Some(lsize), w, h);
            legend = l.legend;
        }
    }
    let p = l.plot;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"{FONT_FAMILY}\">"
    );
    if !chart.title.is_empty() {
        let _ = writeln!(s, "<title>{}</title>", esc(&plain(&chart.title)));
    }
    let _ = writeln!(s, "<rect width=\"{w}\" height=\"{h}\" fill=\"#ffffff\"/>");
    let _ = writeln!(
        s,
        "<defs><clipPath id=\"plot-area\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath></defs>",
        f(p.x0 - 6.0),
        f(p.y0 - 6.0),
        f(p.x1 - p.x0 + 12.0),
        f(p.y1 - p.y0 + 12.0)
    );
    let mut notes = String::new();
    svg_axes(&mut s, chart, &l);
    svg_ref_lines(&mut s, &mut notes, chart, &l);
    svg_series(&mut s, chart, &l, &styles);
    svg_markers(&mut s, &mut notes, chart, &l);
    let _ = writeln!(s, "<g class=\"notes\">{notes}</g>");
    if let Some(r) = legend {
        svg_legend(&mut s, chart, r, &entries, &styles);
    }
    if !chart.title.is_empty() {
        let size = fit_size(&chart.title, TITLE_SIZE, w - 20.0);
        let _ = writeln!(
            s,
            "<text class=\"title\" x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\">{}</text>",
            f(0.5 * w),
            f(12.0 + TITLE_SIZE),
            f(size),
            rich(&chart.title)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// The SVG attributes `x="…" y="…" width="…" height="…"` of the box `r` [px].
fn rect_attrs(r: &Rect) -> String {
    format!(
        "x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"",
        f(r.x0),
        f(r.y0),
        f(r.x1 - r.x0),
        f(r.y1 - r.y0)
    )
}

/// Grid, frame, ticks, tick labels and axis labels.
fn svg_axes(s: &mut String, chart: &Chart, l: &Layout) {
    let p = l.plot;
    // Grid.
    let _ = write!(
        s,
        "<g class=\"grid\" stroke=\"#e3e3e3\" stroke-width=\"1\" fill=\"none\">"
    );
    for &v in &l.x.ticks.major {
        let x = l.x.px(v);
        let _ = write!(s, "<path d=\"M{} {}V{}\"/>", f(x), f(p.y0), f(p.y1));
    }
    for &v in &l.y.ticks.major {
        let y = l.y.px(v);
        let _ = write!(s, "<path d=\"M{} {}H{}\"/>", f(p.x0), f(y), f(p.x1));
    }
    let _ = writeln!(s, "</g>");
    // Frame and ticks.
    let _ = writeln!(
        s,
        "<rect class=\"frame\" {} fill=\"none\" stroke=\"#000000\" stroke-width=\"1\"/>",
        rect_attrs(&p)
    );
    let _ = write!(
        s,
        "<g class=\"ticks\" stroke=\"#000000\" stroke-width=\"1\" fill=\"none\"><path d=\""
    );
    for &v in &l.x.ticks.major {
        let _ = write!(s, "M{} {}v{}", f(l.x.px(v)), f(p.y1), TICK_LEN);
    }
    for &v in &l.x.ticks.minor {
        let _ = write!(s, "M{} {}v{}", f(l.x.px(v)), f(p.y1), 0.6 * TICK_LEN);
    }
    for &v in &l.y.ticks.major {
        let _ = write!(s, "M{} {}h-{}", f(p.x0), f(l.y.px(v)), TICK_LEN);
    }
    for &v in &l.y.ticks.minor {
        let _ = write!(s, "M{} {}h-{}", f(p.x0), f(l.y.px(v)), 0.6 * TICK_LEN);
    }
    let _ = writeln!(s, "\"/></g>");
    // Tick labels.
    let _ = write!(
        s,
        "<g class=\"tick-labels\" font-size=\"{TICK_SIZE}\" fill=\"#000000\">"
    );
    for (v, lab) in l.x.ticks.major.iter().zip(tick_labels(&l.x.ticks)) {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            f(l.x.px(*v)),
            f(p.y1 + TICK_LEN + 4.0 + TICK_SIZE),
            lab.svg()
        );
    }
    for (v, lab) in l.y.ticks.major.iter().zip(tick_labels(&l.y.ticks)) {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            f(p.x0 - TICK_LEN - 4.0),
            f(l.y.px(*v) + 0.36 * TICK_SIZE),
            lab.svg()
        );
    }
    let _ = writeln!(s, "</g>");
    // Axis labels.
    if !chart.x_label.is_empty() {
        let _ = writeln!(
            s,
            "<text class=\"x-label\" x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\">{}</text>",
            f(0.5 * (p.x0 + p.x1)),
            f(p.y1 + TICK_LEN + 6.0 + TICK_SIZE * 1.25 + 6.0 + LABEL_SIZE),
            f(fit_size(&chart.x_label, LABEL_SIZE, p.x1 - p.x0 + 20.0)),
            rich(&chart.x_label)
        );
    }
    if !chart.y_label.is_empty() {
        let (x, y) = (12.0 + LABEL_SIZE, 0.5 * (p.y0 + p.y1));
        let _ = writeln!(
            s,
            "<text class=\"y-label\" x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 {} {})\">{}</text>",
            f(x),
            f(y),
            f(fit_size(&chart.y_label, LABEL_SIZE, p.y1 - p.y0 + 20.0)),
            f(x),
            f(y),
            rich(&chart.y_label)
        );
    }
}

/// The colour of a reference line that names none.
const REF_LINE_GREY: Color = Color(0x66, 0x66, 0x66);

/// A dashed reference line of colour `c` along the SVG path data `d`.
fn dashed_path(s: &mut String, d: &str, c: &str) {
    let _ = write!(
        s,
        "<path d=\"{d}\" stroke=\"{c}\" stroke-width=\"1.2\" stroke-dasharray=\"6 4\" fill=\"none\"/>"
    );
}

/// The horizontal and vertical reference lines (clipped to the plot area); their labels go to
/// `notes`, drawn above the data.
fn svg_ref_lines(s: &mut String, notes: &mut String, chart: &Chart, l: &Layout) {
    let p = l.plot;
    // Reference lines.
    let _ = write!(s, "<g class=\"ref-lines\" clip-path=\"url(#plot-area)\">");
    for line in &chart.hlines {
        if l.y.ok(line.value) {
            let y = l.y.px(line.value);
            let c = line.color.unwrap_or(REF_LINE_GREY).hex();
            dashed_path(s, &format!("M{} {}H{}", f(p.x0), f(y), f(p.x1)), &c);
            if !line.label.is_empty() {
                let _ = write!(
                    notes,
                    "<text x=\"{}\" y=\"{}\" font-size=\"{NOTE_SIZE}\" text-anchor=\"end\" fill=\"{c}\" stroke=\"#ffffff\" stroke-width=\"3\" paint-order=\"stroke\">{}</text>",
                    f(p.x1 - 4.0),
                    // above the line, or below it where the frame would clip the text
                    f(if y - 4.0 - NOTE_SIZE >= p.y0 {
                        y - 4.0
                    } else {
                        y + 4.0 + NOTE_SIZE
                    }),
                    rich(&line.label)
                );
            }
        }
    }
    for line in &chart.vlines {
        if l.x.ok(line.value) {
            let x = l.x.px(line.value);
            let c = line.color.unwrap_or(REF_LINE_GREY).hex();
            dashed_path(s, &format!("M{} {}V{}", f(x), f(p.y0), f(p.y1)), &c);
            if !line.label.is_empty() {
                // Beside the line: the glyphs lie left of the baseline, a subscript or descender
                // reaches ≈ 3 px right of it, so 7 px keep the text off the dashes.
                let (tx, ty) = (x - 7.0, p.y0 + 6.0);
                let _ = write!(
                    notes,
                    "<text x=\"{}\" y=\"{}\" font-size=\"{NOTE_SIZE}\" text-anchor=\"end\" fill=\"{c}\" stroke=\"#ffffff\" stroke-width=\"3\" paint-order=\"stroke\" transform=\"rotate(-90 {} {})\">{}</text>",
                    f(tx),
                    f(ty),
                    f(tx),
                    f(ty),
                    rich(&line.label)
                );
            }
        }
    }
    let _ = writeln!(s, "</g>");
}

/// The dash attribute of a series' line (none for a solid line).
fn dash_attr(st: &Resolved) -> &'static str {
    if st.dashed {
        " stroke-dasharray=\"8 5\""
    } else {
        ""
    }
}

/// The series: lines (broken at points that cannot be drawn) and point markers.
fn svg_series(s: &mut String, chart: &Chart, l: &Layout, styles: &[Resolved]) {
    let _ = writeln!(s, "<g class=\"data\" clip-path=\"url(#plot-area)\">");
    for (k, (series, st)) in chart.series.iter().zip(styles).enumerate() {
        let c = st.color.hex();
        if st.line {
            let mut d = String::new();
            let mut pen_down = false;
            for &(x, y) in &series.points {
                if !(l.x.ok(x) && l.y.ok(y)) {
                    pen_down = false;
                    continue;
                }
                let _ = write!(
                    d,
                    "{}{} {}",
                    if pen_down { "L" } else { "M" },
                    f(l.x.px(x)),
                    f(l.y.px(y))
                );
                pen_down = true;
            }
            let dash = dash_attr(st);
            let _ = writeln!(
                s,
                "<path class=\"series\" data-series=\"{k}\" d=\"{d}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"2\" stroke-linejoin=\"round\" stroke-linecap=\"round\"{dash}/>"
            );
        }
        if st.points {
            let mut d = String::new();
            for &(x, y) in &series.points {
                if l.x.ok(x) && l.y.ok(y) {
                    d.push_str(&marker_path(st.shape, l.x.px(x), l.y.px(y), 4.0));
                }
            }
            let paint = if st.shape == Shape::Cross {
                format!("fill=\"none\" stroke=\"{c}\" stroke-width=\"2\"")
            } else {
                format!("fill=\"{c}\" stroke=\"#ffffff\" stroke-width=\"0.8\"")
            };
            let _ = writeln!(
                s,
                "<path class=\"series-points\" data-series=\"{k}\" d=\"{d}\" {paint}/>"
            );
        }
    }
    let _ = writeln!(s, "</g>");
}

/// The reference points inside the plot area; their labels go to `notes`, placed where they fit.
fn svg_markers(s: &mut String, notes: &mut String, chart: &Chart, l: &Layout) {
    let p = l.plot;
    // Reference points.
    let _ = write!(s, "<g class=\"markers\">");
    for m in &chart.markers {
        if !(l.x.ok(m.x) && l.y.ok(m.y)) {
            continue;
        }
        let (x, y) = (l.x.px(m.x), l.y.px(m.y));
        if !p.contains(x, y) {
            continue;
        }
        let c = m.color.unwrap_or(Color(0, 0, 0)).hex();
        let _ = write!(
            s,
            "<circle cx=\"{}\" cy=\"{}\" r=\"5.5\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.6\"/><path d=\"M{} {}h16M{} {}v16\" stroke=\"{c}\" stroke-width=\"1\"/>",
            f(x),
            f(y),
            f(x - 8.0),
            f(y),
            f(x),
            f(y - 8.0)
        );
        if !m.label.is_empty() {
            let tw = text_width(&plain(&m.label), NOTE_SIZE);
            // Right of the point if it fits, else left of it if that fits, else as far right
            // as the plot area allows (never cut at the image's edge).
            let (tx, anchor) = if x + 9.0 + tw <= p.x1 - 2.0 {
                (x + 9.0, "start")
            } else if x - 9.0 - tw >= p.x0 + 2.0 {
                (x - 9.0, "end")
            } else {
                ((p.x1 - 2.0 - tw).max(p.x0 + 2.0), "start")
            };
            let ty = if y - 9.0 - NOTE_SIZE > p.y0 {
                y - 9.0
            } else {
                y + 9.0 + NOTE_SIZE
            };
            let _ = write!(
                notes,
                "<text x=\"{}\" y=\"{}\" font-size=\"{NOTE_SIZE}\" text-anchor=\"{anchor}\" fill=\"{c}\" stroke=\"#ffffff\" stroke-width=\"3\" paint-order=\"stroke\">{}</text>",
                f(tx),
                f(ty),
                rich(&m.label)
            );
        }
    }
    let _ = writeln!(s, "</g>");
}

/// The legend box `r` with one row per entry (sample line or marker, label).
fn svg_legend(s: &mut String, chart: &Chart, r: Rect, entries: &[usize], styles: &[Resolved]) {
    let _ = write!(
        s,
        "<g class=\"legend\" font-size=\"{LEGEND_SIZE}\"><rect {} fill=\"#ffffff\" fill-opacity=\"0.9\" stroke=\"#999999\" stroke-width=\"0.8\"/>",
        rect_attrs(&r)
    );
    for (row, &k) in entries.iter().enumerate() {
        let st = &styles[k];
        let c = st.color.hex();
        let cy = r.y0 + LEGEND_PAD + LEGEND_ROW * row as f64 + 0.5 * (LEGEND_ROW - 4.0);
        let x0 = r.x0 + LEGEND_PAD;
        if st.line {
            let dash = dash_attr(st);
            let _ = write!(
                s,
                "<path d=\"M{} {}h{LEGEND_SAMPLE}\" stroke=\"{c}\" stroke-width=\"2\"{dash}/>",
                f(x0),
                f(cy)
            );
        }
        if st.points {
            let paint = if st.shape == Shape::Cross {
                format!("fill=\"none\" stroke=\"{c}\" stroke-width=\"2\"")
            } else {
                format!("fill=\"{c}\"")
            };
            let _ = write!(
                s,
                "<path d=\"{}\" {paint}/>",
                marker_path(st.shape, x0 + 0.5 * LEGEND_SAMPLE, cy, 4.0)
            );
        }
        let _ = write!(
            s,
            "<text class=\"legend-entry\" x=\"{}\" y=\"{}\">{}</text>",
            f(x0 + LEGEND_SAMPLE + 6.0),
            f(cy + 0.36 * LEGEND_SIZE),
            rich(&chart.series[k].label)
        );
    }
    let _ = writeln!(s, "</g>");
}
