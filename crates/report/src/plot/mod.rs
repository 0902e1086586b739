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

mod layout;
mod png;
mod svg;
mod ticks;

use layout::*;
pub use png::{render_png, write_chart};
pub use svg::render_svg;
use svg::*;
use ticks::*;
pub use ticks::{Ticks, linear_ticks, log_ticks, nice_step};

pub mod gallery;
mod markup;
use markup::{plain, rich};
#[cfg(test)]
mod tests;
