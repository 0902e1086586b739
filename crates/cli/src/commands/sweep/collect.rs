//! `frostdem sweep collect DIR`: `results.csv` and the plots gathered from the runs' records.

use super::execute::{OUTPUTS, TF_PREFIX, TF_PREFIX_OLD, run_state};
use super::plan::Plan;
use super::values::{as_f64, cell};
use crate::progress::{Verbosity, log};
use anyhow::{Context, Result, anyhow};
use frostdem_report::plot::{Chart, Series, write_chart};
use serde_json::Value as Json;
use std::path::Path;

/// A gathered run: index, id, status (`ok`, `failed`, `pending`), parameters, its `run.json`.
type Row = (usize, String, String, serde_json::Map<String, Json>, Json);

/// Counts of a collected sweep.
#[derive(Debug, Default)]
pub struct Counts {
    /// Runs that finished ok.
    pub ok: usize,
    /// Runs that failed.
    pub failed: usize,
    /// Runs not finished.
    pub pending: usize,
}

/// `frostdem sweep collect DIR`: writes `results.csv` and the plots from the runs' records.
pub fn collect(dir: &Path, v: Verbosity) -> Result<Counts> {
    let plan = Plan::read(dir)?;
    let mut counts = Counts::default();
    let mut rows: Vec<Row> = Vec::new();
    let mut sensor_cols: Vec<String> = Vec::new();
    for (index, id, params) in &plan.runs {
        let rd = dir.join("runs").join(id);
        let state = run_state(&rd);
        let record: Json = std::fs::read_to_string(rd.join("run.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(Json::Null);
        let status = match state {
            Some(true) => {
                counts.ok += 1;
                "ok"
            }
            Some(false) => {
                counts.failed += 1;
                "failed"
            }
            None => {
                counts.pending += 1;
                "pending"
            }
        };
        let record = if state.is_some() { record } else { Json::Null };
        if let Some(o) = record["outputs"].as_object() {
            for k in o.keys() {
                if (k.starts_with(TF_PREFIX) || k.starts_with(TF_PREFIX_OLD))
                    && !sensor_cols.contains(k)
                {
                    sensor_cols.push(k.clone());
                }
            }
        }
        rows.push((
            *index,
            id.clone(),
            status.to_string(),
            params.clone(),
            record,
        ));
    }
    let mut header: Vec<String> = vec!["run".into(), "id".into(), "status".into()];
    header.extend(plan.keys.iter().cloned());
    header.extend(OUTPUTS.iter().map(|s| s.to_string()));
    header.extend(sensor_cols.iter().cloned());
    header.extend(["host".into(), "error".into(), "dir".into()]);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header)?;
    for (index, id, status, params, record) in &rows {
        let mut row = vec![index.to_string(), id.clone(), status.clone()];
        for k in &plan.keys {
            row.push(params.get(k).map(cell).unwrap_or_default());
        }
        for k in OUTPUTS
            .iter()
            .map(|s| s.to_string())
            .chain(sensor_cols.iter().cloned())
        {
            row.push(cell(&record["outputs"][k.as_str()]));
        }
        row.push(cell(&record["host"]));
        row.push(cell(&record["error"]));
        row.push(format!("runs/{id}"));
        w.write_record(&row)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow!("results.csv: {e}"))?;
    let p = dir.join("results.csv");
    frostdem_format::write_atomic(&p, &bytes)
        .with_context(|| format!("{}: cannot write", p.display()))?;
    let plots = write_plots(dir, &plan, &rows)?;
    log(
        v,
        format!(
            "sweep: {} ok, {} failed, {} pending; results in {}{}",
            counts.ok,
            counts.failed,
            counts.pending,
            p.display(),
            if plots > 0 {
                format!(", {plots} plots in {}", dir.join("plots").display())
            } else {
                String::new()
            }
        ),
    );
    Ok(counts)
}

/// A file-name-safe form of a key.
fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// An axis label with its unit: a scene key's declared unit (`water.hydraulic_conductivity
/// [m/s]`), else the unit its name ends in, as results.csv's columns name them
/// (`front_end_m [m]`, `max_water_content_pct [%]`, `tf_min_h0.1m [min]`,
/// `plates.top.temperature_c [°C]`); the bare name where neither gives one (`steps`, a seed).
fn axis_label(name: &str) -> String {
    let unit = frostdem_thermohydro::Scene::key_unit(name)
        .filter(|u| !u.is_empty())
        .or_else(|| {
            if name.starts_with(TF_PREFIX) {
                return Some("min");
            }
            let suffixes = [
                ("_pct", "%"),
                ("_m", "m"),
                ("_c", "°C"),
                ("_s", "s"),
                ("_j", "J"),
                ("_rel", "relative"),
            ];
            suffixes
                .iter()
                .find(|(s, _)| name.ends_with(s))
                .map(|(_, u)| *u)
        });
    match unit {
        Some(u) => format!("{name} [{u}]"),
        None => name.to_string(),
    }
}

/// One chart per (output, numeric parameter): the output against the parameter, one line per
/// combination of the other parameters. Returns the number of charts written.
fn write_plots(dir: &Path, plan: &Plan, rows: &[Row]) -> Result<usize> {
    let ok: Vec<_> = rows.iter().filter(|r| r.2 == "ok").collect();
    if ok.is_empty() {
        return Ok(0);
    }
    let mut written = 0;
    for (pi, p) in plan.keys.iter().enumerate() {
        if !ok.iter().all(|r| r.3.get(p).and_then(as_f64).is_some()) {
            continue;
        }
        let distinct: std::collections::BTreeSet<String> =
            ok.iter().map(|r| cell(&r.3[p])).collect();
        if distinct.len() < 2 {
            continue;
        }
        for o in &plan.plot {
            // One line per combination of the other parameters, in run order.
            let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
            for r in &ok {
                let x = as_f64(&r.3[p]).expect("checked numeric");
                let y = as_f64(&r.4["outputs"][o.as_str()]).unwrap_or(f64::NAN);
                let label = plan
                    .keys
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != pi)
                    .map(|(_, k)| format!("{k} = {}", cell(&r.3[k])))
                    .collect::<Vec<_>>()
                    .join(", ");
                match groups.iter_mut().find(|(l, _)| *l == label) {
                    Some((_, pts)) => pts.push((x, y)),
                    None => groups.push((label, vec![(x, y)])),
                }
            }
            if groups
                .iter()
                .flat_map(|g| &g.1)
                .all(|(_, y)| !y.is_finite())
            {
                continue;
            }
            let mut chart = Chart::new(format!("{o} against {p}"), axis_label(p), axis_label(o));
            chart.x_log = plan.log_keys.contains(p);
            for (label, mut pts) in groups {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                chart.series.push(Series::line_points(label, pts));
            }
            let stem = dir.join("plots").join(format!("{}--{}", slug(o), slug(p)));
            write_chart(&stem, &chart)
                .with_context(|| format!("{}: cannot write the plot", stem.display()))?;
            written += 1;
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::axis_label;

    /// Swept keys take the unit of their declaration, outputs the one their name ends in; a
    /// name with neither stays bare (no "[]").
    #[test]
    fn axis_labels_carry_the_unit() {
        assert_eq!(
            axis_label("water.hydraulic_conductivity"),
            "water.hydraulic_conductivity [m/s]"
        );
        assert_eq!(axis_label("time.dt_s"), "time.dt_s [s]");
        assert_eq!(
            axis_label("plates.top.temperature_c"),
            "plates.top.temperature_c [°C]"
        );
        assert_eq!(
            axis_label("max_water_content_pct"),
            "max_water_content_pct [%]"
        );
        assert_eq!(axis_label("front_end_m"), "front_end_m [m]");
        assert_eq!(axis_label("tf_min_h0.1m"), "tf_min_h0.1m [min]");
        assert_eq!(axis_label("steps"), "steps");
        assert_eq!(axis_label("packing.generate.seed"), "packing.generate.seed");
    }
}
