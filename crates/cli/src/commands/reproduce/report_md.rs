//! `report.md` of `frostdem reproduce`: FrostDEM's numbers beside the paper's Table 4 and §5.1,
//! each with its estimated time error (by default this run's own, from its companion run, see
//! [`super::estimate`]; with `--no-error-estimate` the documented one of the scheme as run,
//! [`time_error`]), and one
//! sentence per difference with the paper pointing to `docs/reproduction.md`.
//!
//! Heights in the tables are above the sample's bottom face (the paper's frame) with the
//! absolute z beside them; the figures use absolute z.

use super::REPRODUCE_ATOL_WATER;
use super::paper::{
    PAPER_T_F_C, PAPER_T_F_CROSSING_MIN, Test, TimeError, change_between, first_crossing_min,
    fmt_diff, fmt_opt, last_front, max_change_after,
};
use crate::figures::{minus, num};
use crate::markdown::table_head;
use frostdem_thermohydro::Scheme;
use frostdem_thermohydro::scene::{ImplicitMethod, TimeParams};
use std::fmt::Write as _;

/// The documentation the report links to (relative to the repository).
const DOC: &str = "docs/reproduction.md";

/// The estimated time error of a run with time parameters `t` (see [`TimeError`]): documented
/// estimates for the adaptive scheme at its default tolerances or tighter, backward Euler at
/// 300 s and the explicit scheme at ≤ 2 s (the reference); "not estimated" otherwise.
pub fn time_error(t: &TimeParams) -> TimeError {
    let d = TimeParams::default();
    match t.scheme {
        Scheme::Adaptive
            if t.rtol <= d.rtol
                && t.atol_temperature_k <= d.atol_temperature_k
                && t.atol_water <= d.atol_water =>
        {
            // the main job's water tolerance, or the scene default
            let main_job = t.atol_water <= REPRODUCE_ATOL_WATER;
            let w_ref = if main_job {
                REPRODUCE_ATOL_WATER
            } else {
                d.atol_water
            };
            let tighter = t.rtol < d.rtol
                || t.atol_temperature_k < d.atol_temperature_k
                || t.atol_water < w_ref;
            let le = if tighter { "≤ " } else { "" };
            let (what, water) = if main_job {
                (
                    "the main job's tolerances (rtol 1e-4, atol 1e-3 K, time.atol_water 5e-5)",
                    "±0.09",
                )
            } else {
                (
                    "the adaptive default (rtol 1e-4, atol 1e-3 K and 1e-4)",
                    "±0.13",
                )
            };
            TimeError {
                basis: format!(
                    "{what} against the explicit 2 s runs on the default packing (Table 4 at −5/−7/−10 °C, the −7 °C profiles and sensors; {DOC}, \"Time-step error of this run\"); tighter tolerances err less"
                ),
                water_pct: format!("{le}{water} %-point"),
                height_m: format!("{le}0 (same 1 cm slice)"),
                front_m: format!("{le}±0.0001 m"),
                crossing_010_min: format!("{le}±1 min"),
                crossing_top_min: format!("{le}±1 min"),
                stable_k: format!("{le}±0.01 K"),
                rapid_k: format!("{le}±0.01 K"),
            }
        }
        Scheme::Implicit
            if t.implicit_method == ImplicitMethod::BackwardEuler && t.dt_s == 300.0 =>
        {
            TimeError {
                basis: format!(
                    "backward Euler at 300 s against the explicit 2 s runs on the default packing ({DOC}, Table 4 and front tables)"
                ),
                water_pct: "1.2–2.6 %-points too low (first order)".into(),
                height_m: "not measured".into(),
                front_m: "±0.0003 m".into(),
                crossing_010_min: "±3 min".into(),
                crossing_top_min: "±3 min".into(),
                stable_k: "±0.1 K".into(),
                rapid_k: "±0.1 K".into(),
            }
        }
        Scheme::Explicit if t.dt_s <= 2.0 => TimeError::all(
            format!(
                "the paper's scheme, sub-stepped below its stability limit: the reference the other schemes' errors are measured against ({DOC}, \"Explicit runs\")"
            ),
            "reference",
        ),
        _ => TimeError::all(
            "no documented estimate for this setting; `frostdem reproduce` without `--no-error-estimate` estimates it for the run, `frostdem accuracy --scene SCENE` measures the error of any setting against a converged reference (docs/accuracy.md)",
            "not estimated",
        ),
    }
}

/// The `min..max` range of `v` with `digits` decimals and a sign ("+2.1 to +4.6").
fn range(v: &[f64], digits: usize) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if (hi - lo).abs() < 0.5 * 10f64.powi(-(digits as i32)) {
        minus(format!("{lo:+.digits$}"))
    } else {
        minus(format!("{lo:+.digits$} to {hi:+.digits$}"))
    }
}

/// The Markdown report; `header` is the packing/scheme/cost paragraph.
pub fn report_markdown(tests: &[Test], header: &str, plots: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# FrostDEM reproduction of the MatDEM unidirectional freezing tests\n"
    );
    md.push_str(header);
    let c0 = &tests[0].curves;
    let _ = writeln!(
        md,
        "\nHeights: \"height\" is above the sample's bottom face (z = {} m; top face z = {} m), the \
         paper's frame; z is absolute (the packing's, ParaView's and the figures' frame): \
         z = height + {}. Times in minutes. Every comparison with the paper is discussed in \
         [{DOC}]({DOC}).\n",
        num(c0.bottom_z_m, 3),
        num(c0.top_z_m, 3),
        num(c0.bottom_z_m, 3)
    );
    let _ = writeln!(md, "## Scheme and time error\n");
    let _ = writeln!(
        md,
        "Every number below carries its estimated time error: {}.{}\n",
        tests[0].err.basis,
        match &tests[0].documented_why {
            None => String::new(),
            Some(why) => format!(
                " These are documented estimates for the setting, not this run's own: {why} \
                 (a companion run of each test at tolerances or step × 2 estimates every \
                 number's error for the run, [{DOC}]({DOC}#time-error-of-every-number-estimated-for-the-run))"
            ),
        }
    );
    table4(&mut md, tests);
    front_table(&mut md, tests);
    section_5_1(&mut md, tests);
    balances(&mut md, tests);
    let _ = writeln!(md, "\n## Figures\n");
    let _ = writeln!(
        md,
        "Absolute z on the height axes, the sample's faces dashed; the paper's values marked \
         where it gives numbers (Table 4 maxima in Fig. 9, the −7 °C front in Fig. 8, the §5.1 \
         crossing in Fig. 7).\n"
    );
    for stem in plots {
        let _ = writeln!(md, "![{stem}](plots/{stem}.png)\n");
    }
    md
}

/// Table 4: maximum water content and its height, with the time error and one sentence on the
/// differences.
fn table4(md: &mut String, tests: &[Test]) {
    let _ = writeln!(
        md,
        "## Table 4: maximum total water content and its height\n"
    );
    md.push_str(&table_head(&[
        "cold end [°C]",
        "paper max [%]",
        "FrostDEM max [%]",
        "difference [%-points]",
        "time error [%-points]",
        "paper height [m]",
        "FrostDEM height [m]",
        "FrostDEM z [m]",
        "difference [m]",
        "time error [m]",
    ]));
    let (mut dw, mut dh) = (Vec::new(), Vec::new());
    for t in tests {
        let (r, err) = (t.result, &t.err);
        dw.push(r.max_water_content_pct - t.paper.max_water_pct);
        dh.push(r.max_water_height_m - t.paper.max_water_height_m);
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.2} | {} | {} | {:.3} | {:.3} | {:.3} | {} | {} |",
            num(t.paper.cold_end_c, 0),
            t.paper.max_water_pct,
            r.max_water_content_pct,
            minus(format!("{:+.2}", dw.last().unwrap())),
            err.water_pct,
            t.paper.max_water_height_m,
            r.max_water_height_m,
            r.max_water_height_m + t.curves.bottom_z_m,
            minus(format!("{:+.3}", dh.last().unwrap())),
            err.height_m
        );
    }
    let _ = writeln!(
        md,
        "\nThe maxima differ from the paper's by {} %-points and their heights by {} m, \
         far beyond the time error: with the nominal K_s = 1e-9 m/s the unfrozen zone dries \
         within hours and the water collects where the fringe first forms, as MODEL.md §6 \
         predicts ([{DOC}, Table 4]({DOC}#table-4-maximum-total-water-content-and-its-height)).",
        range(&dw, 1),
        range(&dh, 3)
    );
}

/// The front at the end of the run.
fn front_table(md: &mut String, tests: &[Test]) {
    let _ = writeln!(md, "\n## Freezing front at the end of the run\n");
    md.push_str(&table_head(&[
        "cold end [°C]",
        "paper [m]",
        "steady linear profile [m]",
        "FrostDEM height [m]",
        "FrostDEM z [m]",
        "FrostDEM − paper [m]",
        "time error [m]",
    ]));
    for t in tests {
        let ours = last_front(t.result);
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {} | {} | {} | {} |",
            num(t.paper.cold_end_c, 0),
            fmt_opt(t.paper.front_end_m, 3),
            t.paper.front_linear_m,
            fmt_opt(ours, 3),
            fmt_opt(ours.map(|h| h + t.curves.bottom_z_m), 3),
            minus(fmt_diff(ours, t.paper.front_end_m, 3)),
            t.err.front_m
        );
    }
    // The fronts' offsets from the linear steady profile [mm] (positive: above it).
    let offsets: Vec<f64> = tests
        .iter()
        .filter_map(|t| last_front(t.result).map(|h| 1e3 * (h - t.paper.front_linear_m)))
        .collect();
    let (lo, hi) = offsets
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if offsets.is_empty() {
        return;
    }
    // Signed whole millimetres with the minus sign; one number when both ends round alike.
    let mm = |x: f64| format!("{x:+.0}").replace('-', "−");
    let range = if mm(lo) == mm(hi) {
        format!("{} mm", mm(lo))
    } else {
        format!("{} to {} mm", mm(lo), mm(hi))
    };
    let _ = writeln!(
        md,
        "\nThe fronts end {range} from the linear steady profile's (+: above). An \
         offset is the network's conductivity profile: the steady profile through the packing's \
         slab conductivities (`frostdem stats`, `local_conductivity`) puts the front where the \
         runs end, within about 1 mm; the paper's packing is compacted at a uniform stress, so its \
         conductivity is flat and the fronts sit at the linear profile, while the gravity-settled \
         recipe's fell from ≈ 1.8 to ≈ 1.0 W/(m·K) upwards and put them 7–9 mm higher. The \
         paper's 0.06 m at −7 °C is not reached without a lower frozen conductivity or a plate \
         contact resistance (MODEL.md §1): the difference is reported, not tuned away \
         ([{DOC}, front]({DOC}#freezing-front-at-2400-min); calibration: docs/validation.md)."
    );
}

/// §5.1 statements at −7 °C.
fn section_5_1(md: &mut String, tests: &[Test]) {
    let Some(t) = tests.iter().find(|t| t.paper.figure_test) else {
        return;
    };
    let (r, err) = (t.result, &t.err);
    let _ = writeln!(md, "\n## §5.1 at −7 °C\n");
    md.push_str(&table_head(&[
        "statement",
        "paper",
        "FrostDEM",
        "time error",
    ]));
    let idx = r
        .sensor_heights_m
        .iter()
        .position(|h| (h - 0.10).abs() < 1e-9);
    let cross = idx.and_then(|k| first_crossing_min(&r.times_s, &r.sensor_temps_c[k], PAPER_T_F_C));
    let _ = writeln!(
        md,
        "| sensor at 0.10 m reaches T_f = −0.6 °C | ≈ {PAPER_T_F_CROSSING_MIN} min | {} min | {} |",
        fmt_opt(cross, 0),
        err.crossing_010_min
    );
    let first = r
        .sensor_heights_m
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    let k_top = r.sensor_heights_m.iter().position(|h| *h == first);
    let cross_top =
        k_top.and_then(|k| first_crossing_min(&r.times_s, &r.sensor_temps_c[k], PAPER_T_F_C));
    let _ = writeln!(
        md,
        "| the sensor at {first:.2} m freezes first | yes | reaches T_f at {} min | {} |",
        fmt_opt(cross_top, 0),
        err.crossing_top_min
    );
    let _ = writeln!(
        md,
        "| stable period 1800–2400 min | \"only minimal changes\" | largest sensor change {:.3} K | {} |",
        max_change_after(r, 1800.0),
        err.stable_k
    );
    let _ = writeln!(
        md,
        "| rapid cooling to ≈ 400 min | yes | largest sensor change 0–400 min {:.2} K, 400–1800 min {:.2} K | {} |",
        change_between(r, 0.0, 400.0),
        change_between(r, 400.0, 1800.0),
        err.rapid_k
    );
    if let Some(c) = cross {
        let _ = writeln!(
            md,
            "\nFrostDEM's 0.10 m sensor reaches T_f at {c:.0} min instead of ≈ 400 min: it cools \
             faster than the paper, consistent with a network conducting K everywhere while the \
             paper's uncalibrated network conducted less ([{DOC}, §5.1]({DOC}#51-at-7-c))."
        );
    }
}

/// Balances and cost per test.
fn balances(md: &mut String, tests: &[Test]) {
    let _ = writeln!(md, "\n## Balances and cost\n");
    md.push_str(&table_head(&[
        "cold end [°C]",
        "energy residual (rel.)",
        "water residual (rel.)",
        "wall time [s]",
        "integrator steps",
        "files",
    ]));
    for t in tests {
        let r = t.result;
        let _ = writeln!(
            md,
            "| {} | {:.2e} | {:.2e} | {:.2} | {} | [{}]({}/) |",
            num(t.paper.cold_end_c, 0),
            r.energy_residual_rel,
            r.water_residual_rel,
            r.wall_time_s,
            r.stats.substeps,
            t.dir,
            t.dir
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_error_is_documented_only_for_measured_settings() {
        let mut t = TimeParams::default();
        assert_eq!(time_error(&t).water_pct, "±0.13 %-point");
        // the main job's water tolerance has its own measured estimate
        t.atol_water = REPRODUCE_ATOL_WATER;
        assert_eq!(time_error(&t).water_pct, "±0.09 %-point");
        assert!(time_error(&t).basis.contains("main job"));
        t.atol_water = 1e-5;
        assert_eq!(time_error(&t).water_pct, "≤ ±0.09 %-point");
        t.atol_water = TimeParams::default().atol_water;
        t.rtol = 1e-5;
        assert!(time_error(&t).water_pct.starts_with('≤'));
        t.rtol = 1e-3;
        assert_eq!(time_error(&t).water_pct, "not estimated");
        t.scheme = Scheme::Implicit;
        t.dt_s = 300.0;
        assert!(time_error(&t).water_pct.contains("too low"));
        t.dt_s = 600.0;
        assert_eq!(time_error(&t).front_m, "not estimated");
        t.scheme = Scheme::Explicit;
        t.dt_s = 2.0;
        assert_eq!(time_error(&t).crossing_010_min, "reference");
    }

    #[test]
    fn ranges_use_the_minus_sign() {
        assert_eq!(range(&[-1.0, 2.5], 1), "\u{2212}1.0 to +2.5");
        assert_eq!(range(&[0.07, 0.07], 2), "+0.07");
    }
}
