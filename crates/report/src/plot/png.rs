//! PNG rasterisation of the SVG (resvg, the embedded font only) and the atomic writing of both.

use super::*;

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

pub(super) fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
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
