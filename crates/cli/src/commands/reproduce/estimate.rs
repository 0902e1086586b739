//! The per-run time error of `frostdem reproduce` (the default; `--no-error-estimate` leaves it
//! out): every test is run a second
//! time with a looser time discretisation (the companion run: the adaptive scheme's three
//! tolerances × [`ADAPTIVE_TOL_FACTOR`], a fixed step × [`STEP_FACTOR`]), and the error of each
//! reported number x is estimated from the difference of the two runs as in Richardson
//! extrapolation: with err(s) ≈ C sᵖ for the discretisation parameter s (tolerance or step),
//! err(s) ≈ |x(s) − x(f·s)| / (fᵖ − 1). The order p assumed is [`ADAPTIVE_TOL_ORDER`] for the
//! adaptive scheme (docs/accuracy.md §7: the global error of a second-order method with a
//! controlled local error goes as tol^(2/3); measured 3–10× per decade of tolerance), 1 for
//! backward Euler and the explicit scheme and 2 for BDF2.
//!
//! The maximum's height is a slice centre, not a smooth function of the step: its estimate is
//! the companion's slice shift (0 when both runs put the maximum in the same slice).

use super::paper::{
    PAPER_T_F_C, TimeError, change_between, first_crossing_min, last_front, max_change_after,
};
use frostdem_thermohydro::scene::{ImplicitMethod, TimeParams};
use frostdem_thermohydro::{RunResult, Scheme};

/// Factor on the adaptive scheme's tolerances (`time.rtol`, `time.atol_temperature_k`,
/// `time.atol_water`) in the companion run. Looser is cheaper (steps ∝ tol^(−1/2) or so), but
/// not without end: at × 10 the long steps make every linear solve long, and the companion
/// cost 3.8× the main run on the default packing (docs/reproduction.md, "Time error of every
/// number, estimated for the run"); at × 2 it costs ≈ 0.7–0.9×.
pub const ADAPTIVE_TOL_FACTOR: f64 = 2.0;

/// Order of the adaptive scheme's global error in its tolerance assumed by the estimate
/// (err ∝ tol^p).
pub const ADAPTIVE_TOL_ORDER: f64 = 2.0 / 3.0;

/// Factor on a fixed step (`time.dt_s`) in the companion run.
pub const STEP_FACTOR: f64 = 2.0;

/// How a test's companion run differs from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Companion {
    /// Factor f on the tolerances or the step.
    pub factor: f64,
    /// Order p assumed in that parameter.
    pub order: f64,
    /// What was loosened, for the report ("the three tolerances").
    pub what: &'static str,
}

impl Companion {
    /// The companion of a run with time parameters `t`.
    pub fn of(t: &TimeParams) -> Companion {
        match t.scheme {
            Scheme::Adaptive => Companion {
                factor: ADAPTIVE_TOL_FACTOR,
                order: ADAPTIVE_TOL_ORDER,
                what: "the three tolerances",
            },
            Scheme::Implicit if t.implicit_method == ImplicitMethod::Bdf2 => Companion {
                factor: STEP_FACTOR,
                order: 2.0,
                what: "the time step",
            },
            _ => Companion {
                factor: STEP_FACTOR,
                order: 1.0,
                what: "the time step",
            },
        }
    }

    /// The companion's time parameters.
    pub fn time(&self, t: &TimeParams) -> TimeParams {
        let mut c = t.clone();
        if t.scheme == Scheme::Adaptive {
            c.rtol *= self.factor;
            c.atol_temperature_k *= self.factor;
            c.atol_water *= self.factor;
        } else {
            c.dt_s *= self.factor;
        }
        c
    }

    /// The divisor fᵖ − 1 of the difference.
    pub fn divisor(&self) -> f64 {
        self.factor.powf(self.order) - 1.0
    }

    /// The sentence of the report that says how the errors were estimated.
    pub fn basis(&self) -> String {
        format!(
            "estimated for this run (the default; `--no-error-estimate` leaves it out): each test was run again with {} × {} \
             (its companion run), and each number's error is |x − x_companion| / ({}^p − 1) = \
             |Δx| / {:.3}, Richardson's estimate for an error that goes as the {}^p, with p = {}; \
             the maximum's height is a slice centre, and its error the slice shift between the \
             two runs",
            self.what,
            self.factor,
            self.factor,
            self.divisor(),
            if self.what == "the time step" {
                "step"
            } else {
                "tolerance"
            },
            if self.order == ADAPTIVE_TOL_ORDER {
                "2/3 (docs/accuracy.md §7)".to_string()
            } else {
                format!("{}", self.order)
            }
        )
    }
}

/// The numbers of one test that report.md gives (NaN or `None` where a run has none).
#[derive(Debug, Clone, PartialEq)]
pub struct Numbers {
    /// Table 4 maximum [%].
    pub max_water_pct: f64,
    /// Its height [m].
    pub max_water_height_m: f64,
    /// Front at the end [m].
    pub front_end_m: Option<f64>,
    /// The 0.10 m sensor's T_f crossing [min].
    pub crossing_010_min: Option<f64>,
    /// The highest sensor's T_f crossing [min].
    pub crossing_top_min: Option<f64>,
    /// Largest sensor change 1800 min to the end [K].
    pub stable_k: f64,
    /// Largest sensor changes 0–400 and 400–1800 min [K].
    pub rapid_k: (f64, f64),
}

impl Numbers {
    /// The numbers of run `r`.
    pub fn of(r: &RunResult) -> Numbers {
        let crossing = |k: Option<usize>| {
            k.and_then(|k| first_crossing_min(&r.times_s, &r.sensor_temps_c[k], PAPER_T_F_C))
        };
        let k010 = r
            .sensor_heights_m
            .iter()
            .position(|h| (h - 0.10).abs() < 1e-9);
        let top = r
            .sensor_heights_m
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        let k_top = r.sensor_heights_m.iter().position(|h| *h == top);
        Numbers {
            max_water_pct: r.max_water_content_pct,
            max_water_height_m: r.max_water_height_m,
            front_end_m: last_front(r),
            crossing_010_min: crossing(k010),
            crossing_top_min: crossing(k_top),
            stable_k: max_change_after(r, 1800.0),
            rapid_k: (
                change_between(r, 0.0, 400.0),
                change_between(r, 400.0, 1800.0),
            ),
        }
    }
}

/// `x` with two significant digits ("0.031", "0.00012", "1.2", "35"; below 1e-4 in
/// scientific notation, "9.6e-7").
pub fn two_digits(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if x.abs() < 1e-4 {
        return format!("{x:.1e}");
    }
    let digits = (1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// The per-number time errors of a test from its numbers and its companion's.
pub fn time_error(main: &Numbers, comp: &Numbers, c: &Companion) -> TimeError {
    let d = c.divisor();
    let err = |a: f64, b: f64, unit: &str| -> String {
        if a.is_finite() && b.is_finite() {
            let e = (a - b).abs() / d;
            if e == 0.0 {
                format!("0 (the same in both runs) {unit}")
            } else {
                format!("±{} {unit}", two_digits(e))
            }
        } else if !a.is_finite() && !b.is_finite() {
            "— (in neither run)".into()
        } else {
            "not estimated (missing in one run)".into()
        }
    };
    let opt = |a: Option<f64>, b: Option<f64>, unit: &str| match (a, b) {
        (Some(a), Some(b)) => err(a, b, unit),
        (None, None) => "— (in neither run)".into(),
        _ => "not estimated (missing in one run)".into(),
    };
    let shift = main.max_water_height_m - comp.max_water_height_m;
    let height_m = if !shift.is_finite() {
        "not estimated (no water)".into()
    } else if shift.abs() < 1e-9 {
        "0 (the same slice in both runs)".into()
    } else {
        format!(
            "±{:.3} m (the companion's maximum is in another slice)",
            shift.abs()
        )
    };
    TimeError {
        basis: c.basis(),
        water_pct: err(main.max_water_pct, comp.max_water_pct, "%-point"),
        height_m,
        front_m: opt(main.front_end_m, comp.front_end_m, "m"),
        crossing_010_min: opt(main.crossing_010_min, comp.crossing_010_min, "min"),
        crossing_top_min: opt(main.crossing_top_min, comp.crossing_top_min, "min"),
        stable_k: err(main.stable_k, comp.stable_k, "K"),
        rapid_k: format!(
            "{}; {}",
            err(main.rapid_k.0, comp.rapid_k.0, "K"),
            err(main.rapid_k.1, comp.rapid_k.1, "K")
        ),
    }
}

/// The time error of a test whose companion run could not be used: `why`, for every number.
pub fn not_estimated(why: &str) -> TimeError {
    TimeError::all(
        format!("not estimated for this run: {why}"),
        "not estimated",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numbers(w: f64, h: f64, front: Option<f64>) -> Numbers {
        Numbers {
            max_water_pct: w,
            max_water_height_m: h,
            front_end_m: front,
            crossing_010_min: Some(227.0),
            crossing_top_min: None,
            stable_k: 0.001,
            rapid_k: (15.66, 1.67),
        }
    }

    #[test]
    fn errors_are_the_difference_over_f_to_the_p_minus_one() {
        let t = TimeParams::default();
        let c = Companion::of(&t);
        assert_eq!((c.factor, c.order), (2.0, 2.0 / 3.0));
        let ct = c.time(&t);
        assert_eq!(ct.rtol, 2.0 * t.rtol);
        assert_eq!(ct.atol_water, 2.0 * t.atol_water);
        assert_eq!(ct.dt_s, t.dt_s);
        // 2^(2/3) − 1 = 0.5874
        let e = time_error(
            &numbers(29.82, 0.135, Some(0.04)),
            &numbers(29.74, 0.125, Some(0.0401)),
            &c,
        );
        assert_eq!(e.water_pct, "±0.14 %-point", "0.08 / 0.587");
        assert_eq!(e.front_m, "±0.00017 m");
        assert!(e.height_m.starts_with("±0.010 m"), "{}", e.height_m);
        assert_eq!(e.crossing_010_min, "0 (the same in both runs) min");
        assert_eq!(e.crossing_top_min, "— (in neither run)");
        assert!(e.basis.contains("2/3"), "{}", e.basis);
        // backward Euler: the step doubled, first order: the difference itself
        let mut be = TimeParams {
            scheme: Scheme::Implicit,
            dt_s: 300.0,
            ..TimeParams::default()
        };
        let c = Companion::of(&be);
        assert_eq!(c.time(&be).dt_s, 600.0);
        assert_eq!(c.divisor(), 1.0);
        be.implicit_method = ImplicitMethod::Bdf2;
        assert_eq!(Companion::of(&be).divisor(), 3.0);
    }

    #[test]
    fn two_significant_digits() {
        assert_eq!(two_digits(0.0312), "0.031");
        assert_eq!(two_digits(0.000123), "0.00012");
        assert_eq!(two_digits(1.234), "1.2");
        assert_eq!(two_digits(35.4), "35");
        assert_eq!(two_digits(9.6e-7), "9.6e-7");
    }
}
