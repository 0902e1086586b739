//! Layout: text sizes, axes and their pixel mapping, the plot area, the resolved series styles
//! and the legend's size and place (away from the drawn data where it can be).

use super::*;

pub(super) const TITLE_SIZE: f64 = 18.0;
pub(super) const LABEL_SIZE: f64 = 15.0;
pub(super) const TICK_SIZE: f64 = 13.0;
pub(super) const LEGEND_SIZE: f64 = 13.0;
pub(super) const NOTE_SIZE: f64 = 12.0;
pub(super) const TICK_LEN: f64 = 5.0;
pub(super) const LEGEND_ROW: f64 = 19.0;
pub(super) const LEGEND_SAMPLE: f64 = 28.0;
pub(super) const LEGEND_PAD: f64 = 8.0;

/// An axis: data range, ticks, and the mapping to pixels.
pub(super) struct Axis {
    pub(super) ticks: Ticks,
    /// Pixel positions of `ticks.min` and `ticks.max`.
    pub(super) p0: f64,
    pub(super) p1: f64,
}

impl Axis {
    pub(super) fn value(&self, v: f64) -> f64 {
        if self.ticks.log { v.log10() } else { v }
    }
    pub(super) fn px(&self, v: f64) -> f64 {
        let (a, b) = (self.value(self.ticks.min), self.value(self.ticks.max));
        self.p0 + (self.value(v) - a) / (b - a) * (self.p1 - self.p0)
    }
    pub(super) fn ok(&self, v: f64) -> bool {
        v.is_finite() && (!self.ticks.log || v > 0.0)
    }
}

/// Data extent along one axis, from the values that can be drawn on it.
pub(super) fn extent(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        r = Some(match r {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    r
}

pub(super) fn make_ticks(
    range: Option<(f64, f64)>,
    data: Option<(f64, f64)>,
    log: bool,
    max_ticks: usize,
) -> Ticks {
    let valid =
        |r: (f64, f64)| r.0.is_finite() && r.1.is_finite() && r.0 < r.1 && (!log || r.0 > 0.0);
    match range.filter(|r| valid(*r)) {
        Some((lo, hi)) => {
            if log {
                log_ticks(lo, hi, max_ticks, false)
            } else {
                linear_ticks(lo, hi, max_ticks, false)
            }
        }
        None => {
            let (lo, hi) = data.unwrap_or(if log { (1.0, 10.0) } else { (0.0, 1.0) });
            if log {
                log_ticks(lo, hi, max_ticks, true)
            } else {
                linear_ticks(lo, hi, max_ticks, true)
            }
        }
    }
}

/// Style of one series as drawn.
pub(super) struct Resolved {
    pub(super) color: Color,
    pub(super) shape: Shape,
    pub(super) line: bool,
    pub(super) points: bool,
    pub(super) dashed: bool,
}

pub(super) fn resolve(chart: &Chart) -> Vec<Resolved> {
    chart
        .series
        .iter()
        .enumerate()
        .map(|(k, s)| Resolved {
            color: s.color.unwrap_or(PALETTE[k % PALETTE.len()]),
            shape: s.shape.unwrap_or(SHAPES[k % SHAPES.len()]),
            line: matches!(s.style, Style::Line | Style::LineAndPoints),
            points: matches!(s.style, Style::Points | Style::LineAndPoints),
            dashed: s.dashed,
        })
        .collect()
}

#[derive(Clone, Copy)]
pub(super) struct Rect {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) x1: f64,
    pub(super) y1: f64,
}

impl Rect {
    pub(super) fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

/// Everything positioned: the result of the layout.
pub(super) struct Layout {
    pub(super) plot: Rect,
    pub(super) x: Axis,
    pub(super) y: Axis,
    pub(super) legend: Option<Rect>,
}

pub(super) fn layout(chart: &Chart, legend_size: Option<(f64, f64)>, w: f64, h: f64) -> Layout {
    let all_x = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .chain(chart.markers.iter().map(|m| m.x))
        .chain(chart.vlines.iter().map(|l| l.value));
    let all_y = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(chart.markers.iter().map(|m| m.y))
        .chain(chart.hlines.iter().map(|l| l.value));
    let data_x = extent(all_x, chart.x_log);
    let data_y = extent(all_y, chart.y_log);

    let top = if chart.title.is_empty() {
        16.0
    } else {
        16.0 + TITLE_SIZE * 1.5
    };
    let bottom = TICK_LEN
        + 6.0
        + TICK_SIZE * 1.25
        + if chart.x_label.is_empty() {
            8.0
        } else {
            8.0 + LABEL_SIZE * 1.4
        };
    let mut right = 24.0;
    let outside = legend_size.is_some();
    if let Some((lw, _)) = legend_size {
        right += lw + 12.0;
    }
    // The y tick labels decide the left margin; the plot height decides the y ticks.
    let plot_h = (h - top - bottom).max(40.0);
    let y_ticks = make_ticks(
        chart.y_range,
        data_y,
        chart.y_log,
        ((plot_h / 45.0) as usize).clamp(3, 11),
    );
    let y_label_w = tick_labels(&y_ticks)
        .iter()
        .map(|l| l.width(TICK_SIZE))
        .fold(0.0, f64::max);
    let left =
        12.0 + if chart.y_label.is_empty() {
            0.0
        } else {
            LABEL_SIZE * 1.4
        } + y_label_w
            + TICK_LEN
            + 6.0;
    // x ticks: as many as fit without labels touching.
    let plot_w = (w - left - right).max(40.0);
    let mut max_x = ((plot_w / 70.0) as usize).clamp(3, 12);
    let mut x_ticks;
    loop {
        x_ticks = make_ticks(chart.x_range, data_x, chart.x_log, max_x);
        let labels = tick_labels(&x_ticks);
        let widest = labels
            .iter()
            .map(|l| l.width(TICK_SIZE))
            .fold(0.0, f64::max);
        let n = labels.len().max(1) as f64;
        if n * (widest + 14.0) <= plot_w || max_x <= 2 {
            break;
        }
        max_x -= 1;
    }
    // The last x label may stick out to the right of the plot.
    let plot = Rect {
        x0: left,
        y0: top,
        x1: left + plot_w,
        y1: top + plot_h,
    };
    let legend = legend_size.map(|(lw, lh)| {
        let _ = outside;
        Rect {
            x0: plot.x1 + 12.0,
            y0: plot.y0,
            x1: plot.x1 + 12.0 + lw,
            y1: plot.y0 + lh,
        }
    });
    Layout {
        plot,
        x: Axis {
            ticks: x_ticks,
            p0: plot.x0,
            p1: plot.x1,
        },
        y: Axis {
            ticks: y_ticks,
            p0: plot.y1,
            p1: plot.y0,
        },
        legend,
    }
}

pub(super) fn legend_entries(chart: &Chart) -> Vec<usize> {
    (0..chart.series.len())
        .filter(|&k| !chart.series[k].label.is_empty())
        .collect()
}

pub(super) fn legend_size(chart: &Chart, entries: &[usize]) -> (f64, f64) {
    let text = entries
        .iter()
        .map(|&k| text_width(&plain(&chart.series[k].label), LEGEND_SIZE))
        .fold(0.0, f64::max);
    (
        2.0 * LEGEND_PAD + LEGEND_SAMPLE + 6.0 + text,
        2.0 * LEGEND_PAD + LEGEND_ROW * entries.len() as f64 - 4.0,
    )
}

/// Pixel positions sampled along everything drawn in the plot (points, and segments every few
/// pixels), to count what a legend box would cover.
pub(super) fn drawn_samples(chart: &Chart, l: &Layout) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for s in &chart.series {
        let mut prev: Option<(f64, f64)> = None;
        for &(x, y) in &s.points {
            if !(l.x.ok(x) && l.y.ok(y)) {
                prev = None;
                continue;
            }
            let p = (l.x.px(x), l.y.px(y));
            out.push(p);
            if let (Some(q), Style::Line | Style::LineAndPoints) = (prev, s.style) {
                let d = ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
                let n = ((d / 4.0) as usize).min(2000);
                for i in 1..n {
                    let t = i as f64 / n as f64;
                    out.push((q.0 + t * (p.0 - q.0), q.1 + t * (p.1 - q.1)));
                }
            }
            prev = Some(p);
        }
    }
    for m in &chart.markers {
        if l.x.ok(m.x) && l.y.ok(m.y) {
            let (x, y) = (l.x.px(m.x), l.y.px(m.y));
            out.push((x, y));
            let w = text_width(&plain(&m.label), NOTE_SIZE);
            for i in 0..=((w / 4.0) as usize) {
                out.push((x + 8.0 + 4.0 * i as f64, y - 8.0));
            }
        }
    }
    // Reference-line labels are hard obstacles (their boxes, sampled).
    let mut label_box = |x0: f64, y0: f64, w: f64, h: f64| {
        for i in 0..=((w / 4.0) as usize) {
            for j in 0..=((h / 4.0) as usize) {
                out.push((x0 + 4.0 * i as f64, y0 + 4.0 * j as f64));
            }
        }
    };
    for line in chart
        .hlines
        .iter()
        .filter(|r| !r.label.is_empty() && l.y.ok(r.value))
    {
        let w = text_width(&plain(&line.label), NOTE_SIZE);
        label_box(
            l.plot.x1 - 4.0 - w,
            l.y.px(line.value) - 4.0 - NOTE_SIZE,
            w,
            NOTE_SIZE,
        );
    }
    for line in chart
        .vlines
        .iter()
        .filter(|r| !r.label.is_empty() && l.x.ok(r.value))
    {
        let w = text_width(&plain(&line.label), NOTE_SIZE);
        label_box(
            l.x.px(line.value) - 4.0 - NOTE_SIZE,
            l.plot.y0 + 6.0,
            NOTE_SIZE,
            w,
        );
    }
    out
}

/// Pixel positions sampled along the reference lines (soft obstacles for the legend).
pub(super) fn ref_line_samples(chart: &Chart, l: &Layout) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let p = l.plot;
    for line in chart.hlines.iter().filter(|r| l.y.ok(r.value)) {
        let y = l.y.px(line.value);
        out.extend((0..=((p.x1 - p.x0) / 4.0) as usize).map(|i| (p.x0 + 4.0 * i as f64, y)));
    }
    for line in chart.vlines.iter().filter(|r| l.x.ok(r.value)) {
        let x = l.x.px(line.value);
        out.extend((0..=((p.y1 - p.y0) / 4.0) as usize).map(|i| (x, p.y0 + 4.0 * i as f64)));
    }
    out
}

pub(super) fn place_legend(
    chart: &Chart,
    l: &Layout,
    size: (f64, f64),
    pos: LegendPosition,
) -> Option<Rect> {
    let (w, h) = size;
    let p = l.plot;
    let m = 8.0;
    let at = |x0: f64, y0: f64| Rect {
        x0,
        y0,
        x1: x0 + w,
        y1: y0 + h,
    };
    let tr = at(p.x1 - m - w, p.y0 + m);
    let tl = at(p.x0 + m, p.y0 + m);
    let br = at(p.x1 - m - w, p.y1 - m - h);
    let bl = at(p.x0 + m, p.y1 - m - h);
    let tc = at(0.5 * (p.x0 + p.x1 - w), p.y0 + m);
    let bc = at(0.5 * (p.x0 + p.x1 - w), p.y1 - m - h);
    match pos {
        LegendPosition::TopRight => Some(tr),
        LegendPosition::TopLeft => Some(tl),
        LegendPosition::BottomRight => Some(br),
        LegendPosition::BottomLeft => Some(bl),
        LegendPosition::Outside | LegendPosition::Hidden => None,
        LegendPosition::Auto => {
            if w > 0.6 * (p.x1 - p.x0) || h > 0.6 * (p.y1 - p.y0) {
                return None;
            }
            let hard = drawn_samples(chart, l);
            let soft = ref_line_samples(chart, l);
            let count = |r: &Rect, pts: &[(f64, f64)]| {
                let g = Rect {
                    x0: r.x0 - 5.0,
                    y0: r.y0 - 5.0,
                    x1: r.x1 + 5.0,
                    y1: r.y1 + 5.0,
                };
                pts.iter().filter(|(x, y)| g.contains(*x, *y)).count()
            };
            // No data under the legend; among such places, the one crossing the fewest
            // reference lines (the first in this order on ties).
            [tr, tl, br, bl, tc, bc]
                .into_iter()
                .filter(|r| count(r, &hard) == 0)
                .min_by_key(|r| count(r, &soft))
        }
    }
}
