//! The study's CSV, its stdout table and the work–precision charts.

use frostdem_report::plot::{Chart, Series};
use frostdem_thermohydro::scene::Scheme;
use frostdem_thermohydro::verification::{ClosedFormError, Errors, Role, RunRow};
use std::fmt::Write as _;

fn fmt_num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6e}")
    } else {
        String::new()
    }
}

/// The CSV text of the study (one row per run; units in the column names; empty = not
/// applicable).
pub fn csv_text(rows: &[RunRow]) -> String {
    let mut o = String::from(
        "role,scheme,dt_s,rtol,effective_dt_s,wall_time_s,steps,substeps,retries,\
sensor_rms_c,sensor_max_c,sensor_compared,front_rms_m,front_max_m,front_compared,front_mismatches,\
water_rms_pct,water_max_pct,energy_residual_rel,water_residual_rel,\
closed_form_front_rms_m,closed_form_front_max_m,closed_form_front_max_rel,\
order_sensor,order_front,order_water,status\n",
    );
    for r in rows {
        let e = r.errors.clone();
        let g = |f: fn(&Errors) -> f64| e.as_ref().map(f).map(fmt_num).unwrap_or_default();
        let gi = |f: fn(&Errors) -> usize| e.as_ref().map(|x| f(x).to_string()).unwrap_or_default();
        let c = |f: fn(&ClosedFormError) -> f64| {
            r.closed_form
                .as_ref()
                .map(f)
                .map(fmt_num)
                .unwrap_or_default()
        };
        let status = r.status.replace(['"', '\n'], " ");
        let _ = writeln!(
            o,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
            r.role.name(),
            r.scheme.name(),
            r.dt_s,
            fmt_num(r.rtol),
            fmt_num(r.effective_dt_s),
            fmt_num(r.wall_time_s),
            r.steps,
            r.substeps,
            r.retries,
            g(|e| e.sensor_rms_c),
            g(|e| e.sensor_max_c),
            gi(|e| e.sensor_compared),
            g(|e| e.front_rms_m),
            g(|e| e.front_max_m),
            gi(|e| e.front_compared),
            gi(|e| e.front_mismatches),
            g(|e| e.water_rms_pct),
            g(|e| e.water_max_pct),
            fmt_num(r.energy_residual_rel),
            fmt_num(r.water_residual_rel),
            c(|x| x.rms_m),
            c(|x| x.max_m),
            c(|x| x.max_rel),
            fmt_num(r.order[0]),
            fmt_num(r.order[1]),
            fmt_num(r.order[2]),
            status
        );
    }
    o
}

pub fn short(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "-".into()
    }
}

/// The table printed to stdout: one line per run.
pub fn table_text(rows: &[RunRow]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<16} {:<8} {:>10} {:>10} {:>9} {:>9} {:>10} {:>10} {:>10} {:>4} {:>10} {:>9} {:>9} {:>10} {:>6} {:>6} {:>6}",
        "role",
        "scheme",
        "dt_s",
        "dt_eff_s",
        "wall_s",
        "substeps",
        "sens_rms_C",
        "sens_max_C",
        "front_rms_m",
        "mis",
        "water_rms%",
        "energy_r",
        "water_r",
        "exact_rms_m",
        "p_sens",
        "p_frnt",
        "p_wat"
    );
    for r in rows {
        let e = r.errors.clone().unwrap_or(Errors {
            sensor_rms_c: f64::NAN,
            sensor_max_c: f64::NAN,
            front_rms_m: f64::NAN,
            front_max_m: f64::NAN,
            water_rms_pct: f64::NAN,
            water_max_pct: f64::NAN,
            ..Errors::default()
        });
        let p = |x: f64| {
            if x.is_finite() {
                format!("{x:.2}")
            } else {
                "-".into()
            }
        };
        let _ = writeln!(
            o,
            "{:<16} {:<8} {:>10} {:>10} {:>9.3} {:>9} {:>10} {:>10} {:>10} {:>4} {:>10} {:>9} {:>9} {:>10} {:>6} {:>6} {:>6}{}",
            r.role.name(),
            r.scheme.name(),
            if r.rtol.is_finite() {
                format!("tol {:e}", r.rtol)
            } else {
                format!("{}", r.dt_s)
            },
            short(r.effective_dt_s),
            r.wall_time_s,
            r.substeps,
            short(e.sensor_rms_c),
            short(e.sensor_max_c),
            short(e.front_rms_m),
            if r.errors.is_some() {
                e.front_mismatches.to_string()
            } else {
                "-".into()
            },
            short(e.water_rms_pct),
            short(r.energy_residual_rel),
            short(r.water_residual_rel),
            r.closed_form
                .map(|c| short(c.rms_m))
                .unwrap_or_else(|| "-".into()),
            p(r.order[0]),
            p(r.order[1]),
            p(r.order[2]),
            if r.status == "ok" {
                String::new()
            } else {
                format!("  [{}]", r.status)
            }
        );
    }
    o
}

/// Work–precision chart: error (from `err`) against wall time, log–log, one curve per scheme
/// (ladder runs with a positive error only), the two reference runs as separate points (their
/// error is against their own extrapolation, i.e. the step-halving difference); `implicit_label`
/// names the implicit curve.
pub fn work_precision_chart(
    rows: &[RunRow],
    title: &str,
    y_label: &str,
    implicit_label: &str,
    err: fn(&Errors) -> f64,
) -> Chart {
    let mut chart = Chart::new(title, "wall time [s]", y_label);
    chart.x_log = true;
    chart.y_log = true;
    for scheme in [Scheme::Explicit, Scheme::Implicit, Scheme::Adaptive] {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.role == Role::Ladder && r.scheme == scheme)
            .filter_map(|r| r.errors.as_ref().map(|e| (r.wall_time_s.max(1e-4), err(e))))
            .filter(|(_, e)| e.is_finite() && *e > 0.0)
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            chart.series.push(Series::line_points(
                match scheme {
                    Scheme::Explicit => "explicit (forward Euler)",
                    Scheme::Implicit => implicit_label,
                    Scheme::Adaptive => "adaptive (BDF2, error control)",
                },
                pts,
            ));
        }
    }
    let check: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.role != Role::Ladder)
        .filter_map(|r| r.errors.as_ref().map(|e| (r.wall_time_s.max(1e-4), err(e))))
        .filter(|(_, e)| e.is_finite() && *e > 0.0)
        .collect();
    if !check.is_empty() {
        chart.series.push(Series::points(
            "reference runs dt_ref, dt_ref/2 (implicit)",
            check,
        ));
    }
    chart
}

#[cfg(test)]
mod tests {
    use super::*;
    use frostdem_thermohydro::verification::row_of;

    #[test]
    fn every_csv_row_has_the_header_columns() {
        let mut rows = vec![row_of(
            Role::Ladder,
            Scheme::Implicit,
            10.0,
            Err("stopped: \"x\"\nnow"),
        )];
        rows.push(rows[0].clone());
        rows[1].status = "ok".into();
        rows[1].errors = Some(Errors::default());
        let csv = csv_text(&rows);
        assert_eq!(csv.lines().count(), 3, "{csv}");
        let header_cols = csv.lines().next().unwrap().split(',').count();
        assert!(
            csv.lines().all(|l| l.split(',').count() == header_cols),
            "{csv}"
        );
    }
}
