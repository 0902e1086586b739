//! Line charts rendered to SVG and PNG, in pure Rust.
//!
//! A [`Chart`] holds series of `(x, y)` points, reference points ([`Marker`]) and horizontal or
//! vertical reference lines ([`RefLine`]); [`render_svg`] lays it out (nice 1-2-5 ticks on linear
//! axes, decades on logarithmic axes, tick labels, axis labels, legend, title) and returns an SVG
//! document; [`render_png`] rasterises that SVG with `resvg` using only the font embedded in
//! this crate (DejaVu Sans), so the output is the same on every machine; [`write_chart`] writes
//! both files atomically.
//!
//! Sizes in the SVG are CSS pixels (1/96 in). Non-finite points (NaN, ±∞), and points ≤ 0 on a
//! logarithmic axis, are not drawn and break a line into separate pieces (gaps).
//!
//! Profiles along the height (water content or temperature against height) are drawn with
//! [`Chart::swap_axes`]: the points stay `(height, value)` and every `x_*` field keeps describing
//! the height, but the height is drawn on the vertical axis.

use crate::font::{FONT_FAMILY, text_width};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    /// The colour as `#rrggbb`.
    pub fn hex(&self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// The colour-blind-safe palette of Okabe & Ito (2008, "Color Universal Design"), ordered for a
/// white background (yellow last); series without a colour take these in turn.
pub const PALETTE: [Color; 8] = [
    Color(0x00, 0x72, 0xB2), // blue
    Color(0xD5, 0x5E, 0x00), // vermillion
    Color(0x00, 0x9E, 0x73), // bluish green
    Color(0xCC, 0x79, 0xA7), // reddish purple
    Color(0xE6, 0x9F, 0x00), // orange
    Color(0x56, 0xB4, 0xE9), // sky blue
    Color(0x00, 0x00, 0x00), // black
    Color(0xF0, 0xE4, 0x42), // yellow
];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Style {
    /// A line through the points (broken at non-finite points).
    #[default]
    Line,
    /// A marker at each point, no line.
    Points,
    /// A line and a marker at each point.
    LineAndPoints,
}

/// The shape of the point markers of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Shape {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle pointing up.
    TriangleUp,
    /// Filled diamond.
    Diamond,
    /// Filled triangle pointing down.
    TriangleDown,
    /// A cross (×).
    Cross,
}

/// Shapes given to series without one, in turn (so curves differ by more than colour).
pub const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::TriangleUp,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Cross,
];

/// One curve of a chart.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Series {
    /// Legend entry; an empty label keeps the series out of the legend.
    pub label: String,
    /// The points `(x, y)` in data units, drawn in this order. Non-finite values make gaps.
    pub points: Vec<(f64, f64)>,
    /// Line, points, or both.
    pub style: Style,
    /// Colour; `None` takes the next colour of [`PALETTE`].
    pub color: Option<Color>,
    /// Marker shape for [`Style::Points`] and [`Style::LineAndPoints`]; `None` takes the next of
    /// [`SHAPES`].
    pub shape: Option<Shape>,
    /// Draw the line dashed.
    pub dashed: bool,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            style: Style::Line,
            ..Series::default()
        }
    }
    /// A series of markers without a line.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            style: Style::Points,
            ..Series::default()
        }
    }
    /// A line with a marker at each point (for example one curve of a work–precision plot).
    pub fn line_points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            style: Style::LineAndPoints,
            ..Series::default()
        }
    }
    /// Sets the colour.
    pub fn with_color(mut self, color: Color) -> Series {
        self.color = Some(color);
        self
    }
    /// Makes the line dashed.
    pub fn dashed(mut self) -> Series {
        self.dashed = true;
        self
    }
}

/// A marked reference point (for example a measured value to compare a profile with), drawn as
/// a ring with a cross and its label beside it. Coordinates in data units, like series points.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Marker {
    /// x in data units.
    pub x: f64,
    /// y in data units.
    pub y: f64,
    /// Text drawn next to the point (may be empty).
    pub label: String,
    /// Colour; `None` is black.
    pub color: Option<Color>,
}

/// A horizontal (`Chart::hlines`, at a y value) or vertical (`Chart::vlines`, at an x value)
/// dashed reference line across the plot area, with an optional label at its end.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct RefLine {
    /// Position in data units (y for horizontal lines, x for vertical ones).
    pub value: f64,
    /// Text drawn at the end of the line (may be empty).
    pub label: String,
    /// Colour; `None` is grey.
    pub color: Option<Color>,
}

/// Where the legend goes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LegendPosition {
    /// Inside the plot area, in the corner (or top/bottom centre) that covers the fewest data
    /// points; outside to the right when every such place would cover data.
    #[default]
    Auto,
    /// Inside, top right.
    TopRight,
    /// Inside, top left.
    TopLeft,
    /// Inside, bottom right.
    BottomRight,
    /// Inside, bottom left.
    BottomLeft,
    /// Outside the plot area, to the right.
    Outside,
    /// No legend.
    Hidden,
}

/// A line chart. Build it with [`Chart::new`] and fill the public fields.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Chart {
    /// Title above the plot (may be empty).
    pub title: String,
    /// Label of the x data, with its unit, for example `"time t [h]"`.
    pub x_label: String,
    /// Label of the y data, with its unit, for example `"temperature T [°C]"`.
    pub y_label: String,
    /// Logarithmic x axis (base 10); points with x ≤ 0 are not drawn.
    pub x_log: bool,
    /// Logarithmic y axis (base 10); points with y ≤ 0 are not drawn.
    pub y_log: bool,
    /// The curves.
    pub series: Vec<Series>,
    /// Marked reference points.
    pub markers: Vec<Marker>,
    /// Horizontal reference lines (at y values).
    pub hlines: Vec<RefLine>,
    /// Vertical reference lines (at x values).
    pub vlines: Vec<RefLine>,
    /// Fixed x range `(min, max)` in data units; `None` fits the data and widens it to ticks.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(min, max)` in data units; `None` fits the data and widens it to ticks.
    pub y_range: Option<(f64, f64)>,
    /// Draw x (the first coordinate of each point) on the vertical axis and y on the horizontal
    /// one; every `x_*` field and `vlines` still refer to x. For profiles along the height.
    pub swap_axes: bool,
    /// Where the legend goes.
    pub legend: LegendPosition,
    /// Width of the SVG \[px\]; the PNG may be larger (it is scaled, text included).
    pub width: f64,
    /// Height of the SVG \[px\].
    pub height: f64,
}

impl Default for Chart {
    fn default() -> Chart {
        Chart {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_log: false,
            y_log: false,
            series: Vec::new(),
            markers: Vec::new(),
            hlines: Vec::new(),
            vlines: Vec::new(),
            x_range: None,
            y_range: None,
            swap_axes: false,
            legend: LegendPosition::Auto,
            width: 800.0,
            height: 500.0,
        }
    }
}

impl Chart {
    /// An empty 800 × 500 px chart with a title and axis labels (give units in the labels).
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Chart::default()
        }
    }

    /// Adds a series (builder style).
    pub fn with_series(mut self, series: Series) -> Chart {
        self.series.push(series);
        self
    }

    /// Checks what [`render_svg`] would otherwise silently replace: the size must be positive
    /// and finite, fixed ranges finite with `min < max` (and `min > 0` on a logarithmic axis).
    pub fn validate(&self) -> Result<(), PlotError> {
        if !(self.width.is_finite()
            && self.height.is_finite()
            && self.width > 0.0
            && self.height > 0.0)
        {
            return Err(PlotError::InvalidSize {
                width: self.width,
                height: self.height,
            });
        }
        for (axis, range, log) in [
            ("x", self.x_range, self.x_log),
            ("y", self.y_range, self.y_log),
        ] {
            if let Some((lo, hi)) = range
                && !(lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0))
            {
                return Err(PlotError::InvalidRange {
                    axis,
                    min: lo,
                    max: hi,
                    log,
                });
            }
        }
        Ok(())
    }

    /// The same chart with x and y exchanged everywhere, so that it draws as `self` with
    /// `swap_axes`, without it.
    fn unswapped(&self) -> Chart {
        if !self.swap_axes {
            return self.clone();
        }
        let mut c = self.clone();
        c.swap_axes = false;
        std::mem::swap(&mut c.x_label, &mut c.y_label);
        std::mem::swap(&mut c.x_log, &mut c.y_log);
        std::mem::swap(&mut c.x_range, &mut c.y_range);
        std::mem::swap(&mut c.hlines, &mut c.vlines);
        for s in &mut c.series {
            for p in &mut s.points {
                *p = (p.1, p.0);
            }
        }
        for m in &mut c.markers {
            std::mem::swap(&mut m.x, &mut m.y);
        }
        c
    }
}

/// An error making or writing a chart.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A fixed axis range is unusable.
    #[error("{axis} range ({min}, {max}) is invalid: it must be finite with min < max{}", if *log { " and min > 0 on a logarithmic axis" } else { "" })]
    InvalidRange {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// The given minimum.
        min: f64,
        /// The given maximum.
        max: f64,
        /// Whether the axis is logarithmic.
        log: bool,
    },
    /// The chart or image size is not positive and finite (or too large for a pixmap).
    #[error("invalid image size {width} × {height}")]
    InvalidSize {
        /// Width \[px\].
        width: f64,
        /// Height \[px\].
        height: f64,
    },
    /// The generated SVG could not be parsed for rasterising (a bug in this crate).
    #[error("rendering the SVG failed: {0}")]
    Svg(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
    /// Writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

// ---------------------------------------------------------------------------------------------
// Ticks

/// Ticks of one axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    /// Axis minimum, in data units.
    pub min: f64,
    /// Axis maximum, in data units.
    pub max: f64,
    /// Labelled tick positions in data units, increasing, within `[min, max]`.
    pub major: Vec<f64>,
    /// Unlabelled minor tick positions (on logarithmic axes: 2…9 × 10^k), within `[min, max]`.
    pub minor: Vec<f64>,
    /// Spacing of the major ticks: in data units on a linear axis, in decades on a log axis.
    pub step: f64,
    /// Whether the axis is logarithmic.
    pub log: bool,
}

/// The 1-2-5 step (1, 2 or 5 × 10^k) closest above `raw` (> 0).
pub fn nice_step(raw: f64) -> f64 {
    let exp = raw.log10().floor();
    let mag = 10f64.powf(exp);
    let f = raw / mag;
    let m = if f <= 1.0 + 1e-9 {
        1.0
    } else if f <= 2.0 + 1e-9 {
        2.0
    } else if f <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Ticks for a linear axis showing `[lo, hi]` with at most about `max_ticks` labelled ticks,
/// spaced by a 1-2-5 step. With `expand`, the axis is widened to the enclosing multiples of the
/// step (so the first and last ticks are the axis ends); otherwise the axis is exactly
/// `[lo, hi]` and the ticks are the multiples of the step inside it. A degenerate range
/// (`lo == hi`) is widened around the value.
pub fn linear_ticks(lo: f64, hi: f64, max_ticks: usize, expand: bool) -> Ticks {
    let (mut lo, mut hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        lo -= d;
        hi += d;
    }
    let n = max_ticks.max(2) as f64;
    let mut step = nice_step((hi - lo) / (n - 1.0));
    // The rounding can leave more ticks than asked for; take the next step until it fits.
    loop {
        let count = ((hi / step).ceil() - (lo / step).floor()) as usize + 1;
        if count <= max_ticks.max(2) || !expand {
            break;
        }
        step = nice_step(step * 1.5);
    }
    // Round-off may put an end a hair inside the data; the data end is then the axis end.
    let (min, max) = if expand {
        (
            ((lo / step).floor() * step).min(lo),
            ((hi / step).ceil() * step).max(hi),
        )
    } else {
        (lo, hi)
    };
    let eps = 1e-9 * step;
    let first = (min / step - 1e-9).ceil() as i64;
    let last = (max / step + 1e-9).floor() as i64;
    let major = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < eps { 0.0 } else { v }
        })
        .collect();
    Ticks {
        min,
        max,
        major,
        minor: Vec::new(),
        step,
        log: false,
    }
}

/// Ticks for a logarithmic axis showing `[lo, hi]` (both > 0): major ticks at decades 10^k
/// (every `step`-th decade when there are more than `max_ticks`), minor ticks at 2…9 × 10^k when
/// every decade is labelled. With `expand`, the axis is widened to whole decades. When fewer
/// than three decades are labelled, 2 × 10^k and 5 × 10^k are labelled too.
pub fn log_ticks(lo: f64, hi: f64, max_ticks: usize, expand: bool) -> Ticks {
    let (mut lo, mut hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0) {
        (lo, hi) = (1.0, 10.0);
    }
    if hi / lo < 1.0 + 1e-9 {
        lo /= 10f64.sqrt();
        hi *= 10f64.sqrt();
    }
    let (mut e_lo, mut e_hi) = (lo.log10(), hi.log10());
    if expand {
        e_lo = (e_lo + 1e-9).floor();
        e_hi = (e_hi - 1e-9).ceil();
        if e_hi <= e_lo {
            e_hi = e_lo + 1.0;
        }
        lo = 10f64.powf(e_lo);
        hi = 10f64.powf(e_hi);
    }
    let d_first = (e_lo - 1e-9).ceil() as i64;
    let d_last = (e_hi + 1e-9).floor() as i64;
    let n_dec = (d_last - d_first + 1).max(0) as usize;
    let step = n_dec.div_ceil(max_ticks.max(2)).max(1) as i64;
    let pow = |k: i64| 10f64.powi(k as i32);
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let mut major: Vec<f64> = (d_first..=d_last)
        .filter(|k| k.rem_euclid(step) == 0)
        .map(pow)
        .collect();
    let mut minor = Vec::new();
    if step == 1 {
        let few = major.len() < 3;
        for k in (d_first - 1)..=d_last {
            for m in 2..=9 {
                let v = m as f64 * pow(k);
                if inside(v) {
                    if few && (m == 2 || m == 5) {
                        major.push(v);
                    } else {
                        minor.push(v);
                    }
                }
            }
        }
        major.sort_by(f64::total_cmp);
    }
    Ticks {
        min: lo,
        max: hi,
        major,
        minor,
        step: step as f64,
        log: true,
    }
}

/// Replaces a leading '-' by the typographic minus sign.
fn minus(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) => format!("\u{2212}{rest}"),
        None => s,
    }
}

/// Tick label text for a linear axis with tick spacing `step`.
fn linear_label(v: f64, step: f64, max_abs: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if (1e-3..1e6).contains(&max_abs) {
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        minus(format!("{v:.decimals$}"))
    } else {
        let exp = max_abs.log10().floor();
        let decimals = ((exp - (step.log10() + 1e-9).floor()).max(0.0) as usize).min(6);
        let mant = v / 10f64.powf(exp);
        minus(format!("{mant:.decimals$}e{}", exp as i64))
    }
}

/// Tick label for a logarithmic axis: plain decimals in 0.001…10000, otherwise `(mantissa, exp)`
/// for a "m×10^k" label with a superscript exponent.
fn log_label(v: f64, plain: bool) -> (String, Option<i64>) {
    let k = v.log10().floor() as i64;
    let m = (v / 10f64.powi(k as i32)).round() as i64;
    if plain {
        let decimals = (-k).max(0) as usize;
        (format!("{v:.decimals$}"), None)
    } else if m == 1 {
        ("10".into(), Some(k))
    } else {
        (format!("{m}×10"), Some(k))
    }
}

/// A tick label: text and an optional superscript exponent.
struct Label {
    text: String,
    sup: Option<String>,
}

impl Label {
    fn width(&self, size: f64) -> f64 {
        text_width(&self.text, size)
            + self
                .sup
                .as_ref()
                .map_or(0.0, |s| text_width(s, 0.7 * size) + 1.0)
    }
    fn svg(&self) -> String {
        match &self.sup {
            None => esc(&self.text),
            Some(s) => format!(
                "{}<tspan dy=\"-0.45em\" font-size=\"70%\">{}</tspan>",
                esc(&self.text),
                esc(s)
            ),
        }
    }
}

fn tick_labels(t: &Ticks) -> Vec<Label> {
    if t.log {
        let plain = t
            .major
            .iter()
            .all(|&v| (1e-3 * (1.0 - 1e-9)..=1e4 * (1.0 + 1e-9)).contains(&v));
        t.major
            .iter()
            .map(|&v| {
                let (text, exp) = log_label(v, plain);
                Label {
                    text,
                    sup: exp.map(|k| minus(k.to_string())),
                }
            })
            .collect()
    } else {
        let max_abs = t.major.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        t.major
            .iter()
            .map(|&v| Label {
                text: linear_label(v, t.step, max_abs),
                sup: None,
            })
            .collect()
    }
}

// ---------------------------------------------------------------------------------------------
// Layout

const TITLE_SIZE: f64 = 18.0;
const LABEL_SIZE: f64 = 15.0;
const TICK_SIZE: f64 = 13.0;
const LEGEND_SIZE: f64 = 13.0;
const NOTE_SIZE: f64 = 12.0;
const TICK_LEN: f64 = 5.0;
const LEGEND_ROW: f64 = 19.0;
const LEGEND_SAMPLE: f64 = 28.0;
const LEGEND_PAD: f64 = 8.0;

/// An axis: data range, ticks, and the mapping to pixels.
struct Axis {
    ticks: Ticks,
    /// Pixel positions of `ticks.min` and `ticks.max`.
    p0: f64,
    p1: f64,
}

impl Axis {
    fn value(&self, v: f64) -> f64 {
        if self.ticks.log { v.log10() } else { v }
    }
    fn px(&self, v: f64) -> f64 {
        let (a, b) = (self.value(self.ticks.min), self.value(self.ticks.max));
        self.p0 + (self.value(v) - a) / (b - a) * (self.p1 - self.p0)
    }
    fn ok(&self, v: f64) -> bool {
        v.is_finite() && (!self.ticks.log || v > 0.0)
    }
}

/// Data extent along one axis, from the values that can be drawn on it.
fn extent(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        r = Some(match r {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    r
}

fn make_ticks(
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

fn esc(s: &str) -> String {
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

fn f(v: f64) -> String {
    // Two decimals are below a hundredth of a pixel: enough, and keeps files small.
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// The font size (at most `size`, at least 60 % of it) at which `text` fits in `room` px.
fn fit_size(text: &str, size: f64, room: f64) -> f64 {
    let w = text_width(&plain(text), size);
    if w <= room || w <= 0.0 {
        size
    } else {
        (size * room / w).max(0.6 * size)
    }
}

fn marker_path(shape: Shape, x: f64, y: f64, r: f64) -> String {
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

/// Style of one series as drawn.
struct Resolved {
    color: Color,
    shape: Shape,
    line: bool,
    points: bool,
    dashed: bool,
}

fn resolve(chart: &Chart) -> Vec<Resolved> {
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
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

/// Everything positioned: the result of the layout.
struct Layout {
    plot: Rect,
    x: Axis,
    y: Axis,
    legend: Option<Rect>,
}

fn layout(chart: &Chart, legend_size: Option<(f64, f64)>, w: f64, h: f64) -> Layout {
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

fn legend_entries(chart: &Chart) -> Vec<usize> {
    (0..chart.series.len())
        .filter(|&k| !chart.series[k].label.is_empty())
        .collect()
}

fn legend_size(chart: &Chart, entries: &[usize]) -> (f64, f64) {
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
fn drawn_samples(chart: &Chart, l: &Layout) -> Vec<(f64, f64)> {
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
fn ref_line_samples(chart: &Chart, l: &Layout) -> Vec<(f64, f64)> {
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

fn place_legend(chart: &Chart, l: &Layout, size: (f64, f64), pos: LegendPosition) -> Option<Rect> {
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

fn svg_sized(chart_in: &Chart, w: f64, h: f64) -> String {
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
        "<rect class=\"frame\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#000000\" stroke-width=\"1\"/>",
        f(p.x0),
        f(p.y0),
        f(p.x1 - p.x0),
        f(p.y1 - p.y0)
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
    // Reference lines.
    let _ = write!(s, "<g class=\"ref-lines\" clip-path=\"url(#plot-area)\">");
    let mut notes = String::new();
    for line in &chart.hlines {
        if l.y.ok(line.value) {
            let y = l.y.px(line.value);
            let c = line.color.unwrap_or(Color(0x66, 0x66, 0x66)).hex();
            let _ = write!(
                s,
                "<path d=\"M{} {}H{}\" stroke=\"{c}\" stroke-width=\"1.2\" stroke-dasharray=\"6 4\" fill=\"none\"/>",
                f(p.x0),
                f(y),
                f(p.x1)
            );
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
            let c = line.color.unwrap_or(Color(0x66, 0x66, 0x66)).hex();
            let _ = write!(
                s,
                "<path d=\"M{} {}V{}\" stroke=\"{c}\" stroke-width=\"1.2\" stroke-dasharray=\"6 4\" fill=\"none\"/>",
                f(x),
                f(p.y0),
                f(p.y1)
            );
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
    // Series.
    let _ = writeln!(s, "<g class=\"data\" clip-path=\"url(#plot-area)\">");
    for (k, (series, st)) in chart.series.iter().zip(&styles).enumerate() {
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
            let dash = if st.dashed {
                " stroke-dasharray=\"8 5\""
            } else {
                ""
            };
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
    let _ = writeln!(s, "<g class=\"notes\">{notes}</g>");
    // Legend.
    if let Some(r) = legend {
        let _ = write!(
            s,
            "<g class=\"legend\" font-size=\"{LEGEND_SIZE}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#ffffff\" fill-opacity=\"0.9\" stroke=\"#999999\" stroke-width=\"0.8\"/>",
            f(r.x0),
            f(r.y0),
            f(r.x1 - r.x0),
            f(r.y1 - r.y0)
        );
        for (row, &k) in entries.iter().enumerate() {
            let st = &styles[k];
            let c = st.color.hex();
            let cy = r.y0 + LEGEND_PAD + LEGEND_ROW * row as f64 + 0.5 * (LEGEND_ROW - 4.0);
            let x0 = r.x0 + LEGEND_PAD;
            if st.line {
                let dash = if st.dashed {
                    " stroke-dasharray=\"8 5\""
                } else {
                    ""
                };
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

/// Renders the chart to a PNG image of exactly `width_px × height_px` pixels, white background.
///
/// The chart is laid out at `chart.width` px wide and the height that gives the requested aspect
/// ratio, then scaled to the requested size (so the text grows with the image). Text uses only
/// the embedded DejaVu Sans.
pub fn render_png(chart: &Chart, width_px: u32, height_px: u32) -> Result<Vec<u8>, PlotError> {
    chart.validate()?;
    if width_px == 0 || height_px == 0 || width_px > 20_000 || height_px > 20_000 {
        return Err(PlotError::InvalidSize {
            width: width_px as f64,
            height: height_px as f64,
        });
    }
    let lw = chart.width;
    let lh = lw * height_px as f64 / width_px as f64;
    let svg = svg_sized(chart, lw, lh);
    let opt = resvg::usvg::Options {
        font_family: FONT_FAMILY.to_string(),
        fontdb: crate::font::fontdb(),
        ..resvg::usvg::Options::default()
    };
    let tree =
        resvg::usvg::Tree::from_str(&svg, &opt).map_err(|e| PlotError::Svg(e.to_string()))?;
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(width_px, height_px).ok_or(PlotError::InvalidSize {
            width: width_px as f64,
            height: height_px as f64,
        })?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    let scale = width_px as f32 / lw as f32;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| PlotError::Png(e.to_string()))
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// Writes `stem.svg` and `stem.png` (the PNG at twice the SVG size), each atomically; the
/// suffixes are appended to `stem` as given (a stem `fig/front.v2` gives `fig/front.v2.svg`).
/// Creates the parent directory if needed.
pub fn write_chart(path_stem: &Path, chart: &Chart) -> Result<(), PlotError> {
    chart.validate()?;
    let svg = render_svg(chart);
    let png = render_png(
        chart,
        (2.0 * chart.width).round() as u32,
        (2.0 * chart.height).round() as u32,
    )?;
    for (suffix, bytes) in [(".svg", svg.as_bytes()), (".png", png.as_slice())] {
        let path = with_suffix(path_stem, suffix);
        frostdem_format::write_atomic(&path, bytes)
            .map_err(|source| PlotError::Io { path, source })?;
    }
    Ok(())
}

#[cfg(test)]
mod gallery;
mod markup;
use markup::{plain, rich};
#[cfg(test)]
mod tests;
