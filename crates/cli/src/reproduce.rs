//! The reproduction report: the paper's figures redrawn from FrostDEM's runs and its Table 4 and
//! §5.1 statements beside FrostDEM's numbers.

use frostdem_report::plot::{Chart, Marker, PALETTE, RefLine, Series, write_chart};
use frostdem_thermohydro::RunResult;
use std::fmt::Write as _;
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
}

/// The paper's three tests.
pub const PAPER: [PaperRow; 3] = [
    PaperRow {
        cold_end_c: -5.0,
        max_water_pct: 25.2,
        max_water_height_m: 0.073,
        front_end_m: None,
        front_linear_m: 0.040,
    },
    PaperRow {
        cold_end_c: -7.0,
        max_water_pct: 24.3,
        max_water_height_m: 0.054,
        front_end_m: Some(0.06),
        front_linear_m: 0.030,
    },
    PaperRow {
        cold_end_c: -10.0,
        max_water_pct: 22.7,
        max_water_height_m: 0.036,
        front_end_m: None,
        front_linear_m: 0.022,
    },
];

/// Freezing temperature the paper's §5.1 reads its plateau at [°C].
const PAPER_T_F_C: f64 = -0.6;

/// One finished test.
pub struct Test<'a> {
    /// The paper's row it is compared with.
    pub paper: PaperRow,
    /// FrostDEM's run.
    pub result: &'a RunResult,
    /// Directory of the run's files, relative to the report.
    pub dir: String,
}

/// First time [min] at which `temps` (°C over `times_s`) falls to `level` or below, linearly
/// interpolated between samples; `None` if it never does.
pub fn first_crossing_min(times_s: &[f64], temps: &[f64], level: f64) -> Option<f64> {
    for k in 1..temps.len().min(times_s.len()) {
        let (a, b) = (temps[k - 1], temps[k]);
        if a > level && b <= level {
            let f = (a - level) / (a - b);
            return Some((times_s[k - 1] + f * (times_s[k] - times_s[k - 1])) / 60.0);
        }
    }
    None
}

/// Largest change [K] of any sensor between `from_min` and the end of the run.
pub fn max_change_after(result: &RunResult, from_min: f64) -> f64 {
    let start = result.times_s.iter().position(|&t| t >= from_min * 60.0);
    let Some(start) = start else { return f64::NAN };
    result
        .sensor_temps_c
        .iter()
        .map(|s| {
            let tail = &s[start..];
            let hi = tail.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let lo = tail.iter().cloned().fold(f64::INFINITY, f64::min);
            hi - lo
        })
        .fold(0.0, f64::max)
}

fn last_front(result: &RunResult) -> Option<f64> {
    result
        .front_height_m
        .last()
        .copied()
        .filter(|h| h.is_finite())
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

fn fmt_diff(ours: Option<f64>, theirs: Option<f64>, digits: usize) -> String {
    match (ours, theirs) {
        (Some(a), Some(b)) => format!("{:+.digits$}", a - b),
        _ => "—".into(),
    }
}

/// A series over time [min] from values sampled at `times_s` [s].
fn over_time(times_s: &[f64], values: &[f64]) -> Vec<(f64, f64)> {
    times_s
        .iter()
        .zip(values)
        .map(|(t, y)| (t / 60.0, *y))
        .collect()
}

/// A profile as (value, height) points, height on the vertical axis as in the paper's figures.
fn along_height(p: &frostdem_thermohydro::Profile) -> Vec<(f64, f64)> {
    p.heights_m
        .iter()
        .zip(&p.values)
        .map(|(h, v)| (*v, *h))
        .collect()
}

/// Writes the four figures (SVG and PNG) into `plots_dir`; returns their file stems.
pub fn write_plots(plots_dir: &Path, tests: &[Test]) -> anyhow::Result<Vec<String>> {
    let mut stems = Vec::new();
    // Fig. 7: sensor temperatures against time at −7 °C (or the first test).
    let t7 = tests
        .iter()
        .find(|t| t.paper.cold_end_c == -7.0)
        .unwrap_or(&tests[0]);
    let mut chart = Chart::new(
        format!(
            "Sensor temperatures, cold end {} °C (paper Fig. 7)",
            t7.paper.cold_end_c
        ),
        "time [min]",
        "temperature [°C]",
    );
    for (h, temps) in t7
        .result
        .sensor_heights_m
        .iter()
        .zip(&t7.result.sensor_temps_c)
    {
        let pts = over_time(&t7.result.times_s, temps);
        chart.series.push(Series::line(format!("{h:.2} m"), pts));
    }
    chart.hlines.push(RefLine {
        value: PAPER_T_F_C,
        label: "T_f = −0.6 °C".into(),
        color: None,
    });
    write_chart(&plots_dir.join("fig7-sensor-temperatures"), &chart)?;
    stems.push("fig7-sensor-temperatures".to_string());

    // Fig. 8: front height against time for the three tests.
    let mut chart = Chart::new(
        "Freezing front (paper Fig. 8)",
        "time [min]",
        "front height [m]",
    );
    for t in tests {
        let pts = over_time(&t.result.times_s, &t.result.front_height_m);
        chart.series.push(Series::line(
            format!("cold end {} °C", t.paper.cold_end_c),
            pts,
        ));
    }
    if let Some(f) = PAPER[1].front_end_m {
        chart.markers.push(Marker {
            x: 2400.0,
            y: f,
            label: "paper, −7 °C".into(),
            color: None,
        });
    }
    write_chart(&plots_dir.join("fig8-front"), &chart)?;
    stems.push("fig8-front".to_string());

    // Fig. 9: total water content along the height, with the paper's Table 4 maxima.
    let mut chart = Chart::new(
        "Total water content at the end (paper Fig. 9)",
        "water content [%]",
        "height [m]",
    );
    for (k, t) in tests.iter().enumerate() {
        // One colour per test for its fine profile, its 1 cm slices and the paper's maximum.
        let color = PALETTE[k % PALETTE.len()];
        let pts = along_height(&t.result.water_profile_fine);
        chart.series.push(
            Series::line(format!("{} °C, 2 mm slices", t.paper.cold_end_c), pts).with_color(color),
        );
        let pts = along_height(&t.result.water_profile);
        chart.series.push(
            Series::points(
                format!("{} °C, 1 cm slices (lab cut)", t.paper.cold_end_c),
                pts,
            )
            .with_color(color),
        );
        chart.markers.push(Marker {
            x: t.paper.max_water_pct,
            y: t.paper.max_water_height_m,
            label: format!("paper max {} °C", t.paper.cold_end_c),
            color: Some(color),
        });
    }
    write_chart(&plots_dir.join("fig9-water-content"), &chart)?;
    stems.push("fig9-water-content".to_string());

    // Fig. 10: temperature profiles at the end.
    let mut chart = Chart::new(
        "Temperature along the height at the end (paper Fig. 10)",
        "temperature [°C]",
        "height [m]",
    );
    for t in tests {
        let pts = along_height(&t.result.temperature_profile);
        chart.series.push(Series::line(
            format!("cold end {} °C", t.paper.cold_end_c),
            pts,
        ));
    }
    chart.vlines.push(RefLine {
        value: PAPER_T_F_C,
        label: "T_f".into(),
        color: None,
    });
    write_chart(&plots_dir.join("fig10-temperature-profile"), &chart)?;
    stems.push("fig10-temperature-profile".to_string());
    Ok(stems)
}

/// The Markdown report.
pub fn report_markdown(tests: &[Test], header: &str, plots: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# FrostDEM reproduction of the MatDEM unidirectional freezing tests\n"
    );
    md.push_str(header);
    md.push('\n');

    let _ = writeln!(
        md,
        "## Table 4: maximum total water content and its height\n"
    );
    let _ = writeln!(
        md,
        "| cold end [°C] | paper max [%] | FrostDEM max [%] | difference [%] | paper height [m] | FrostDEM height [m] | difference [m] |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for t in tests {
        let r = t.result;
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.2} | {:+.2} | {:.3} | {:.3} | {:+.3} |",
            t.paper.cold_end_c,
            t.paper.max_water_pct,
            r.max_water_content_pct,
            r.max_water_content_pct - t.paper.max_water_pct,
            t.paper.max_water_height_m,
            r.max_water_height_m,
            r.max_water_height_m - t.paper.max_water_height_m
        );
    }

    let _ = writeln!(md, "\n## Freezing front at the end of the run\n");
    let _ = writeln!(
        md,
        "| cold end [°C] | paper [m] | steady linear profile [m] | FrostDEM [m] | FrostDEM − paper [m] |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for t in tests {
        let ours = last_front(t.result);
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {} | {} |",
            t.paper.cold_end_c,
            fmt_opt(t.paper.front_end_m, 3),
            t.paper.front_linear_m,
            fmt_opt(ours, 3),
            fmt_diff(ours, t.paper.front_end_m, 3)
        );
    }
    let _ = writeln!(
        md,
        "\nWith fixed plate temperatures and one conductivity the steady profile is linear, so the front \
         cannot reach the paper's 0.06 m at −7 °C without a lower frozen conductivity or a plate contact \
         resistance (MODEL.md §1); the difference is reported, not tuned away."
    );

    if let Some(t) = tests.iter().find(|t| t.paper.cold_end_c == -7.0) {
        let r = t.result;
        let _ = writeln!(md, "\n## §5.1 at −7 °C\n");
        let _ = writeln!(md, "| statement | paper | FrostDEM |");
        let _ = writeln!(md, "|---|---|---|");
        let idx = r
            .sensor_heights_m
            .iter()
            .position(|h| (h - 0.10).abs() < 1e-9);
        let cross =
            idx.and_then(|k| first_crossing_min(&r.times_s, &r.sensor_temps_c[k], PAPER_T_F_C));
        let _ = writeln!(
            md,
            "| sensor at 0.10 m reaches T_f = −0.6 °C | ≈ 400 min | {} min |",
            fmt_opt(cross, 0)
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
            "| the sensor at {first:.2} m freezes first | yes | reaches T_f at {} min |",
            fmt_opt(cross_top, 0)
        );
        let _ = writeln!(
            md,
            "| stable period 1800–2400 min | \"only minimal changes\" | largest sensor change {:.3} K |",
            max_change_after(r, 1800.0)
        );
        let _ = writeln!(
            md,
            "| rapid cooling to ≈ 400 min | yes | largest sensor change 0–400 min {:.2} K, 400–1800 min {:.2} K |",
            change_between(r, 0.0, 400.0),
            change_between(r, 400.0, 1800.0)
        );
    }

    let _ = writeln!(md, "\n## Balances and cost\n");
    let _ = writeln!(
        md,
        "| cold end [°C] | energy residual (rel.) | water residual (rel.) | wall time [s] | integrator steps | files |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for t in tests {
        let r = t.result;
        let _ = writeln!(
            md,
            "| {} | {:.2e} | {:.2e} | {:.2} | {} | [{}]({}/) |",
            t.paper.cold_end_c,
            r.energy_residual_rel,
            r.water_residual_rel,
            r.wall_time_s,
            r.stats.substeps,
            t.dir,
            t.dir
        );
    }
    let _ = writeln!(md, "\n## Figures\n");
    for stem in plots {
        let _ = writeln!(md, "![{stem}](plots/{stem}.png)\n");
    }
    md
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
}
