//! Axis ticks: nice 1-2-5 steps on linear axes, decades on logarithmic ones, and their labels.

use super::*;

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
pub(super) fn minus(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) => format!("\u{2212}{rest}"),
        None => s,
    }
}

/// Tick label text for a linear axis with tick spacing `step`.
pub(super) fn linear_label(v: f64, step: f64, max_abs: f64) -> String {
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
pub(super) fn log_label(v: f64, plain: bool) -> (String, Option<i64>) {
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
pub(super) struct Label {
    pub(super) text: String,
    pub(super) sup: Option<String>,
}

impl Label {
    pub(super) fn width(&self, size: f64) -> f64 {
        text_width(&self.text, size)
            + self
                .sup
                .as_ref()
                .map_or(0.0, |s| text_width(s, 0.7 * size) + 1.0)
    }
    pub(super) fn svg(&self) -> String {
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

pub(super) fn tick_labels(t: &Ticks) -> Vec<Label> {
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
