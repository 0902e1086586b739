//! The reproduction report: the paper's figures redrawn from FrostDEM's runs and its Table 4 and
//! §5.1 statements beside FrostDEM's numbers.

use crate::figures::{
    RunCurves, at_time, freezing_line, front_chart, num, sensor_chart, temperature_chart,
    water_chart,
};
use frostdem_report::plot::{Marker, PALETTE, write_chart};
use frostdem_thermohydro::RunResult;
/// The sensor-curve measures shared with the calibration's observations.
pub use frostdem_thermohydro::calibration::observations::{first_crossing_min, max_change_after};
use std::path::Path;

/// What the paper reports for one cold-end temperature (Table 4 and §5.1; MODEL.md §1).
#[derive(Debug, Clone, Copy)]
pub struct PaperRow {
    /// Cold-end temperature [°C].
    pub cold_end_c: f64,
    /// Maximum total mass water content [%].
    pub max_water_pct: f64,
    /// Height of that maximum above the sample's bottom face [m].
    pub max_water_height_m: f64,
    /// Freezing front at 2400 min [m], where the paper states it.
    pub front_end_m: Option<f64>,
    /// Front of the steady linear temperature profile between the plates [m] (MODEL.md §1).
    pub front_linear_m: f64,
    /// The test the paper's Fig. 7, Fig. 8 and §5.1 show (the −7 °C one).
    pub figure_test: bool,
}

impl PaperRow {
    /// The run directory of the test: `cold-end-7c` for −7 °C, `cold-end-7.5c` for −7.5 °C
    /// (the cold end's magnitude as written by `{}`; a positive cold end keeps its sign).
    pub fn dir_name(&self) -> String {
        cold_end_dir(self.cold_end_c)
    }
}

/// The run directory name for a cold end `cold_end_c` [°C] (see [`PaperRow::dir_name`]).
pub fn cold_end_dir(cold_end_c: f64) -> String {
    // + 0.0 turns −0 into 0
    format!("cold-end-{}c", -cold_end_c + 0.0)
}

/// The paper's three tests.
pub const PAPER: [PaperRow; 3] = [
    PaperRow {
        cold_end_c: -5.0,
        max_water_pct: 25.2,
        max_water_height_m: 0.073,
        front_end_m: None,
        front_linear_m: 0.040,
        figure_test: false,
    },
    PaperRow {
        cold_end_c: -7.0,
        max_water_pct: 24.3,
        max_water_height_m: 0.054,
        front_end_m: Some(0.06),
        front_linear_m: 0.030,
        figure_test: true,
    },
    PaperRow {
        cold_end_c: -10.0,
        max_water_pct: 22.7,
        max_water_height_m: 0.036,
        front_end_m: None,
        front_linear_m: 0.022,
        figure_test: false,
    },
];

/// Freezing temperature the paper's §5.1 reads its plateau at [°C].
pub const PAPER_T_F_C: f64 = -0.6;

/// When the paper's 0.10 m sensor reaches T_f at −7 °C (§5.1: "≈ 400 min") [min].
pub const PAPER_T_F_CROSSING_MIN: f64 = 400.0;

/// One finished test.
pub struct Test<'a> {
    /// The paper's row it is compared with.
    pub paper: PaperRow,
    /// FrostDEM's run.
    pub result: &'a RunResult,
    /// Directory of the run's files, relative to the report.
    pub dir: String,
    /// The run's curves for the figures (label: "cold end −7 °C").
    pub curves: RunCurves,
    /// The time error of each of its numbers.
    pub err: TimeError,
    /// `None` if `err` was estimated for this run (its companion run, the default); else why
    /// `err` holds the documented errors of the setting instead (one clause).
    pub documented_why: Option<String>,
}

/// The front at the last record [m above the bottom face], if there is one.
pub fn last_front(result: &RunResult) -> Option<f64> {
    result
        .front_height_m
        .last()
        .copied()
        .filter(|h| h.is_finite())
}

/// `x` with `digits` decimals, "—" for `None`.
pub fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

/// `ours − theirs` signed with `digits` decimals, "—" if either is missing.
pub fn fmt_diff(ours: Option<f64>, theirs: Option<f64>, digits: usize) -> String {
    match (ours, theirs) {
        (Some(a), Some(b)) => format!("{:+.digits$}", a - b),
        _ => "—".into(),
    }
}

/// Writes the four figures (SVG and PNG) into `plots_dir`; returns their file stems. The
/// run's own charts (`crate::figures`, absolute z) with the paper's values on top: the §5.1
/// crossing of the 0.10 m sensor (Fig. 7), the −7 °C front at 2400 min (Fig. 8), the Table 4
/// maxima (Fig. 9).
pub fn write_plots(plots_dir: &Path, tests: &[Test]) -> anyhow::Result<Vec<String>> {
    let mut stems = Vec::new();
    // Fig. 7: sensor temperatures against time at −7 °C (or the first test).
    let t7 = tests
        .iter()
        .find(|t| t.paper.figure_test)
        .unwrap_or(&tests[0]);
    let mut chart = sensor_chart(
        &t7.curves,
        &format!(
            "Sensor temperatures, cold end {} °C (paper Fig. 7)",
            num(t7.paper.cold_end_c, 0)
        ),
    );
    if t7.paper.figure_test {
        chart.markers.push(Marker {
            x: PAPER_T_F_CROSSING_MIN,
            y: PAPER_T_F_C,
            label: format!(
                "paper: 0.10 m sensor (z = {} m) at T_{{f}} ≈ 400 min",
                num(0.10 + t7.curves.bottom_z_m, 3)
            ),
            color: None,
        });
    }
    if t7.curves.freezing_c.is_none() {
        chart.hlines.push(freezing_line(PAPER_T_F_C));
    }
    write_chart(&plots_dir.join("fig7-sensor-temperatures"), &chart)?;
    stems.push("fig7-sensor-temperatures".to_string());

    let curves: Vec<&RunCurves> = tests.iter().map(|t| &t.curves).collect();
    let z0 = tests[0].curves.bottom_z_m;
    // Fig. 8: front against time for the three tests.
    let mut chart = front_chart(&curves, "Freezing front (paper Fig. 8)");
    if let Some(f) = PAPER
        .iter()
        .find(|r| r.figure_test)
        .and_then(|r| r.front_end_m)
    {
        chart.markers.push(Marker {
            x: 2400.0,
            y: f + z0,
            label: format!(
                "paper, {} °C: ≈ {f} m above bottom face (z = {} m)",
                num(-7.0, 0),
                num(f + z0, 3)
            ),
            color: Some(PALETTE[1]),
        });
    }
    write_chart(&plots_dir.join("fig8-front"), &chart)?;
    stems.push("fig8-front".to_string());

    let end = at_time(tests[0].curves.end_min());
    // Fig. 9: total water content along z, with the paper's Table 4 maxima.
    let mut chart = water_chart(
        &curves,
        &format!("Total water content at {end} (paper Fig. 9)"),
    );
    for (k, t) in tests.iter().enumerate() {
        chart.markers.push(Marker {
            x: t.paper.max_water_pct,
            y: t.paper.max_water_height_m + t.curves.bottom_z_m,
            label: format!("paper max, {} °C", num(t.paper.cold_end_c, 0)),
            color: Some(PALETTE[k % PALETTE.len()]),
        });
    }
    write_chart(&plots_dir.join("fig9-water-content"), &chart)?;
    stems.push("fig9-water-content".to_string());

    // Fig. 10: temperature profiles at the end.
    let chart = temperature_chart(
        &curves,
        &format!("Temperature along the height at {end} (paper Fig. 10)"),
    );
    write_chart(&plots_dir.join("fig10-temperature-profile"), &chart)?;
    stems.push("fig10-temperature-profile".to_string());
    Ok(stems)
}

/// Largest change [K] of any sensor between two times [min].
pub fn change_between(result: &RunResult, from_min: f64, to_min: f64) -> f64 {
    let value_at = |s: &[f64], t_min: f64| -> f64 {
        let k = result
            .times_s
            .iter()
            .position(|&t| t >= t_min * 60.0)
            .unwrap_or(s.len() - 1);
        s[k]
    };
    result
        .sensor_temps_c
        .iter()
        .map(|s| (value_at(s, from_min) - value_at(s, to_min)).abs())
        .fold(0.0, f64::max)
}

/// The estimated time error of each number of one test's report rows: estimated for the run
/// ([`super::estimate::time_error`], the default) or, without companion runs
/// (`--no-error-estimate`, the explicit scheme), the documented estimate
/// of its scheme setting, as measured against the explicit 2 s run on the default packing
/// ([`super::report_md::time_error`]: `docs/reproduction.md`, "Time-step error of this run" and "Explicit runs",
/// with their commands).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeError {
    /// How the estimate was obtained (one sentence).
    pub basis: String,
    /// Maximum water content [%-points].
    pub water_pct: String,
    /// Height of the maximum [m].
    pub height_m: String,
    /// Front height [m].
    pub front_m: String,
    /// The 0.10 m sensor's T_f crossing time [min].
    pub crossing_010_min: String,
    /// The highest sensor's T_f crossing time [min].
    pub crossing_top_min: String,
    /// The largest sensor change of the stable period [K].
    pub stable_k: String,
    /// The largest sensor changes 0–400 min and 400–1800 min [K].
    pub rapid_k: String,
}

impl TimeError {
    /// The same `text` for every number.
    pub fn all(basis: impl Into<String>, text: &str) -> TimeError {
        TimeError {
            basis: basis.into(),
            water_pct: text.into(),
            height_m: text.into(),
            front_m: text.into(),
            crossing_010_min: text.into(),
            crossing_top_min: text.into(),
            stable_k: text.into(),
            rapid_k: text.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_is_interpolated() {
        let t = [0.0, 60.0, 120.0];
        let y = [1.0, 0.0, -1.0];
        assert!((first_crossing_min(&t, &y, -0.5).unwrap() - 1.5).abs() < 1e-12);
        assert!(first_crossing_min(&t, &y, -2.0).is_none());
    }

    #[test]
    fn run_directories_name_the_cold_end_exactly() {
        assert_eq!(cold_end_dir(-7.0), "cold-end-7c");
        assert_eq!(cold_end_dir(-7.5), "cold-end-7.5c", "not truncated to 7");
        assert_eq!(cold_end_dir(-10.0), "cold-end-10c");
        assert_eq!(cold_end_dir(0.0), "cold-end-0c");
        assert_eq!(cold_end_dir(2.0), "cold-end--2c");
        let dirs: Vec<String> = PAPER.iter().map(PaperRow::dir_name).collect();
        assert_eq!(dirs, ["cold-end-5c", "cold-end-7c", "cold-end-10c"]);
    }

    #[test]
    fn one_paper_row_is_the_figure_test() {
        let figure: Vec<f64> = PAPER
            .iter()
            .filter(|r| r.figure_test)
            .map(|r| r.cold_end_c)
            .collect();
        assert_eq!(figure, [-7.0]);
    }
}
