//! The embedded font (DejaVu Sans) and a minimal reader of its horizontal metrics, used to
//! measure text when laying out charts (advance widths only; kerning is ignored, which changes
//! widths by well under a character).

use std::sync::{Arc, OnceLock};

/// The bytes of DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
pub(crate) const FONT_DATA: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family name used in the SVG output and registered in the font database.
pub const FONT_FAMILY: &str = "DejaVu Sans";

struct Metrics {
    units_per_em: f64,
    /// Advance width \[font units\] of each BMP code point, 0 where the font has no glyph.
    advances: Vec<u16>,
    fallback: u16,
}

fn be16(d: &[u8], o: usize) -> Option<u16> {
    Some(u16::from_be_bytes([*d.get(o)?, *d.get(o + 1)?]))
}
fn be32(d: &[u8], o: usize) -> Option<u32> {
    Some(u32::from_be_bytes([
        *d.get(o)?,
        *d.get(o + 1)?,
        *d.get(o + 2)?,
        *d.get(o + 3)?,
    ]))
}

fn table(d: &[u8], tag: &[u8; 4]) -> Option<usize> {
    let n = be16(d, 4)? as usize;
    (0..n).find_map(|i| {
        let rec = 12 + 16 * i;
        (d.get(rec..rec + 4)? == tag)
            .then(|| be32(d, rec + 8).map(|o| o as usize))
            .flatten()
    })
}

fn parse(d: &[u8]) -> Option<Metrics> {
    let head = table(d, b"head")?;
    let units_per_em = be16(d, head + 18)? as f64;
    let hhea = table(d, b"hhea")?;
    let n_hmetrics = be16(d, hhea + 34)? as usize;
    let hmtx = table(d, b"hmtx")?;
    let advance_of = |gid: usize| be16(d, hmtx + 4 * gid.min(n_hmetrics.saturating_sub(1)));
    let cmap = table(d, b"cmap")?;
    let n_sub = be16(d, cmap + 2)? as usize;
    let sub = (0..n_sub).find_map(|i| {
        let rec = cmap + 4 + 8 * i;
        let (pid, eid) = (be16(d, rec)?, be16(d, rec + 2)?);
        let off = cmap + be32(d, rec + 4)? as usize;
        ((pid == 3 && eid == 1) || (pid == 0 && eid == 3)).then_some(off)
    })?;
    if be16(d, sub)? != 4 {
        return None;
    }
    let seg_count = be16(d, sub + 6)? as usize / 2;
    let ends = sub + 14;
    let starts = ends + 2 * seg_count + 2;
    let deltas = starts + 2 * seg_count;
    let range_offsets = deltas + 2 * seg_count;
    let mut advances = vec![0u16; 0x10000];
    for s in 0..seg_count {
        let end = be16(d, ends + 2 * s)? as u32;
        let start = be16(d, starts + 2 * s)? as u32;
        let delta = be16(d, deltas + 2 * s)? as u32;
        let ro_pos = range_offsets + 2 * s;
        let ro = be16(d, ro_pos)? as usize;
        if start > end {
            continue;
        }
        for c in start..=end.min(0xFFFF) {
            let gid = if ro == 0 {
                (c + delta) & 0xFFFF
            } else {
                let addr = ro_pos + ro + 2 * (c - start) as usize;
                match be16(d, addr)? as u32 {
                    0 => 0,
                    g => (g + delta) & 0xFFFF,
                }
            };
            if gid != 0 {
                advances[c as usize] = advance_of(gid as usize)?;
            }
        }
    }
    let fallback = advances['0' as usize].max(1);
    Some(Metrics {
        units_per_em,
        advances,
        fallback,
    })
}

fn metrics() -> &'static Metrics {
    static M: OnceLock<Metrics> = OnceLock::new();
    M.get_or_init(|| {
        parse(FONT_DATA).unwrap_or(Metrics {
            units_per_em: 1000.0,
            advances: Vec::new(),
            fallback: 600,
        })
    })
}

/// Width \[px\] of `text` set in DejaVu Sans at `size` px (sum of advance widths).
pub fn text_width(text: &str, size: f64) -> f64 {
    let m = metrics();
    let units: f64 = text
        .chars()
        .map(|c| {
            let a = m.advances.get(c as usize).copied().unwrap_or(0);
            f64::from(if a == 0 { m.fallback } else { a })
        })
        .sum();
    units * size / m.units_per_em
}

/// The font database holding only the embedded font, shared by every PNG rendering.
pub(crate) fn fontdb() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(FONT_DATA.to_vec());
        db.set_sans_serif_family(FONT_FAMILY);
        Arc::new(db)
    })
    .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_parse_and_digits_are_monospaced() {
        // DejaVu Sans: 2048 units per em, every digit advances 1303 units (0.636 em).
        let w0 = text_width("0", 2048.0);
        assert_eq!(w0, 1303.0);
        assert_eq!(text_width("123456789", 2048.0), 9.0 * 1303.0);
        // A space is narrower than a digit, and "W" wider.
        assert!(text_width(" ", 10.0) < text_width("0", 10.0));
        assert!(text_width("W", 10.0) > text_width("0", 10.0));
        assert_eq!(fontdb().len(), 1);
    }
}
