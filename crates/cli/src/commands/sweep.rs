//! `frostdem sweep`: many runs of one scene.
//!
//! A sweep file (TOML, docs/sweeps.md) names a base scene, fixed overrides, parameters (lists,
//! linear or logarithmic ranges) combined as a product or a zip, and packing seeds. Every run is
//! the base scene with its overrides, resolved and checked like a scene file before anything is
//! written. The sweep directory is the only state:
//!
//! - `sweep.json`: the run list (index, id, parameters), rewritten atomically by each invocation;
//! - `runs/<id>/`: one directory per run, `<id>` the first 16 hex digits of the SHA-256 of its
//!   resolved scene (the packing file counted by the hash of its content, not its path), with
//!   `scene.toml` from the start and the run's outputs (`summary.json`, CSVs, ParaView files);
//!   `run.json`, written last and atomically, marks the run finished (`status` ok or failed);
//! - `results.csv` and `plots/`: gathered from the runs' `run.json` (also by `sweep collect`).
//!
//! A run whose `run.json` says ok and whose `summary.json` is complete is never run again, so an
//! interrupted sweep resumes where it stopped, and a sweep extended by new values reuses the runs
//! it shares with the old one.

pub mod args;
mod slurm;

use crate::checkpointing::{self, Start};
use crate::progress::{Verbosity, log};
use crate::setup::{DEFAULT_SEED, PackingChoice, obtain_packing, params_from_generate_table};
use anyhow::{Context, Result, anyhow, bail};
use args::{SweepAction, SweepArgs};
use frostdem_format::PackingFile;
use frostdem_report::plot::{Chart, Series, write_chart};
use frostdem_thermohydro::{
    Override, PackingSource, RunOutcome, RunResult, Scene, Simulation, output,
};
use serde::Deserialize;
use serde_json::{Value as Json, json};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// Key of the packing seed parameter that `seeds = [...]` expands to.
pub const SEED_KEY: &str = "packing.generate.seed";

/// The outputs a run records (columns of `results.csv`, besides one `tf_min_z<h>m` column per
/// sensor: the time [min] the sensor first reaches T_f).
pub const OUTPUTS: [&str; 10] = [
    "front_end_m",
    "front_max_m",
    "max_water_content_pct",
    "max_water_height_m",
    "energy_residual_rel",
    "water_residual_rel",
    "boundary_heat_j",
    "steps",
    "solver_wall_time_s",
    "wall_time_s",
];

/// How parameter lists combine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination (the first parameter varies slowest).
    #[default]
    Product,
    /// The i-th value of every parameter together (all lists of one length).
    Zip,
}

/// A range of values.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeSpec {
    from: f64,
    to: f64,
    count: i64,
}

/// One swept parameter as written in the file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamSpec {
    key: String,
    values: Option<Vec<toml::Value>>,
    linear: Option<RangeSpec>,
    log: Option<RangeSpec>,
}

/// The sweep file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    scene: PathBuf,
    #[serde(default)]
    combine: Combine,
    #[serde(default)]
    seeds: Vec<i64>,
    plot: Option<Vec<String>>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    param: Vec<ParamSpec>,
}

/// One run of a sweep, resolved.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// Position in the run list.
    pub index: usize,
    /// Content hash of the resolved scene (16 hex digits): the run directory's name.
    pub id: String,
    /// The swept parameters' values, in the order of [`Sweep::keys`].
    pub params: Vec<(String, toml::Value)>,
    /// The resolved scene.
    pub scene: Scene,
}

/// A sweep file expanded into runs.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file (absolute).
    pub file: PathBuf,
    /// The base scene (absolute).
    pub base: PathBuf,
    /// How the parameter lists combine.
    pub combine: Combine,
    /// Swept keys, in file order (the seed key last when `seeds` is given).
    pub keys: Vec<String>,
    /// Keys swept over a logarithmic range (plotted on a log axis).
    pub log_keys: Vec<String>,
    /// Outputs to plot against each parameter.
    pub plot: Vec<String>,
    /// The runs.
    pub runs: Vec<PlannedRun>,
}

fn ferr(file: &Path, field: &str, msg: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("{}: field {field}: {msg}", file.display())
}

/// Flattens a table of fixed overrides into dotted keys (`[set] heat.conductivity = 1.5` and
/// `[set.heat] conductivity = 1.5` are the same).
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) if !inner.is_empty() => flatten(&key, inner, out),
            other => out.push((key, other.clone())),
        }
    }
}

/// Values of a range, rounded to 12 significant digits (so that 1e-9 · 10 prints as 1e-8).
fn range_values(file: &Path, field: &str, r: &RangeSpec, log: bool) -> Result<Vec<f64>> {
    for (name, x) in [("from", r.from), ("to", r.to)] {
        if !x.is_finite() || (log && x <= 0.0) {
            return Err(ferr(
                file,
                &format!("{field}.{name}"),
                format!(
                    "is {x}; must be a finite number{}",
                    if log { " > 0 (a log range)" } else { "" }
                ),
            ));
        }
    }
    if !(1..=100_000).contains(&r.count) {
        return Err(ferr(
            file,
            &format!("{field}.count"),
            format!("is {}; must be in [1, 100000]", r.count),
        ));
    }
    let n = r.count as usize;
    let round = |x: f64| -> f64 { format!("{x:.11e}").parse().unwrap_or(x) };
    Ok((0..n)
        .map(|i| {
            let s = if n == 1 {
                0.0
            } else {
                i as f64 / (n - 1) as f64
            };
            if log {
                round((r.from.ln() + s * (r.to.ln() - r.from.ln())).exp())
            } else {
                round(r.from + s * (r.to - r.from))
            }
        })
        .collect())
}

/// A JSON value for a TOML value (records and `sweep.json`).
pub fn json_of(v: &toml::Value) -> Json {
    serde_json::to_value(v).unwrap_or(Json::Null)
}

/// A value as a CSV cell or a label: numbers as JSON prints them, strings bare.
fn cell(v: &Json) -> String {
    match v {
        Json::Null => String::new(),
        Json::String(s) => s.clone(),
        Json::Number(n) => n.to_string(),
        other => other.to_string(),
    }
}

/// The content hash naming a run's directory: SHA-256 of the resolved scene's TOML, with a
/// packing file counted by the hash of its bytes (so the same run elsewhere has the same id).
fn run_id(scene: &Scene, packing_hashes: &mut HashMap<PathBuf, String>) -> Result<String> {
    let mut hashed = scene.clone();
    if let PackingSource::Path(p) = &scene.packing {
        let h = match packing_hashes.get(p) {
            Some(h) => h.clone(),
            None => {
                let bytes = std::fs::read(p)
                    .with_context(|| format!("{}: cannot read the packing file", p.display()))?;
                let h = frostdem_format::sha256_hex(&bytes);
                packing_hashes.insert(p.clone(), h.clone());
                h
            }
        };
        hashed.packing = PackingSource::Path(PathBuf::from(format!("sha256:{h}")));
    }
    let text = hashed.to_documented_toml();
    Ok(frostdem_format::sha256_hex(text.as_bytes())[..16].to_string())
}

impl Sweep {
    /// Reads a sweep file and resolves every run (each scene checked like a scene file). Errors
    /// name the file and the field; nothing is written.
    pub fn from_file(path: &Path) -> Result<Sweep> {
        let file = std::fs::canonicalize(path)
            .with_context(|| format!("{}: cannot read the sweep file", path.display()))?;
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("{}: cannot read the sweep file", file.display()))?;
        let spec: SweepFile = toml::from_str(&text).map_err(|e| {
            anyhow!(
                "{}: not a valid sweep file: {}",
                file.display(),
                e.to_string().replace('\n', " ")
            )
        })?;
        let dir = file.parent().unwrap_or(Path::new("."));
        let base = std::fs::canonicalize(dir.join(&spec.scene)).map_err(|e| {
            ferr(
                &file,
                "scene",
                format!(
                    "{}: {e}; must name a scene file",
                    dir.join(&spec.scene).display()
                ),
            )
        })?;
        let base_scene = Scene::from_file(&base)?;
        let mut fixed = Vec::new();
        flatten("", &spec.set, &mut fixed);
        let fixed: Vec<Override> = fixed
            .into_iter()
            .map(|(k, v)| Override::new(&k, v).map_err(|m| ferr(&file, &format!("set.{k}"), m)))
            .collect::<Result<_>>()?;
        // Each parameter's values.
        let mut lists: Vec<(String, Vec<toml::Value>)> = Vec::new();
        let mut log_keys = Vec::new();
        for (i, p) in spec.param.iter().enumerate() {
            let field = format!("param[{i}]");
            Override::new(&p.key, toml::Value::Boolean(true))
                .map_err(|m| ferr(&file, &format!("{field}.key"), m))?;
            if lists.iter().any(|(k, _)| *k == p.key)
                || (p.key == SEED_KEY && !spec.seeds.is_empty())
            {
                return Err(ferr(
                    &file,
                    &format!("{field}.key"),
                    format!("`{}` is swept twice; give each key once", p.key),
                ));
            }
            let values = match (&p.values, &p.linear, &p.log) {
                (Some(v), None, None) => {
                    if v.is_empty() {
                        return Err(ferr(
                            &file,
                            &format!("{field}.values"),
                            "is empty; give at least one value",
                        ));
                    }
                    v.clone()
                }
                (None, Some(r), None) => range_values(&file, &format!("{field}.linear"), r, false)?
                    .into_iter()
                    .map(toml::Value::Float)
                    .collect(),
                (None, None, Some(r)) => {
                    log_keys.push(p.key.clone());
                    range_values(&file, &format!("{field}.log"), r, true)?
                        .into_iter()
                        .map(toml::Value::Float)
                        .collect()
                }
                _ => {
                    return Err(ferr(
                        &file,
                        &field,
                        format!(
                            "parameter `{}` must have exactly one of `values = [...]`, `linear = {{ from, to, count }}`, `log = {{ from, to, count }}`",
                            p.key
                        ),
                    ));
                }
            };
            lists.push((p.key.clone(), values));
        }
        let mut combos: Vec<Vec<(String, toml::Value)>> = match spec.combine {
            Combine::Product => {
                let mut combos = vec![Vec::new()];
                for (k, vals) in &lists {
                    combos = combos
                        .into_iter()
                        .flat_map(|c| {
                            vals.iter().map(move |v| {
                                let mut c = c.clone();
                                c.push((k.clone(), v.clone()));
                                c
                            })
                        })
                        .collect();
                }
                combos
            }
            Combine::Zip => {
                let n = lists.first().map(|(_, v)| v.len()).unwrap_or(0);
                if let Some((i, (k, v))) = lists.iter().enumerate().find(|(_, (_, v))| v.len() != n)
                {
                    return Err(ferr(
                        &file,
                        &format!("param[{i}]"),
                        format!(
                            "`{k}` has {} values and `{}` has {n}; `combine = \"zip\"` needs lists of one length",
                            v.len(),
                            lists[0].0
                        ),
                    ));
                }
                if n == 0 {
                    vec![Vec::new()]
                } else {
                    (0..n)
                        .map(|i| {
                            lists
                                .iter()
                                .map(|(k, v)| (k.clone(), v[i].clone()))
                                .collect()
                        })
                        .collect()
                }
            }
        };
        let mut keys: Vec<String> = lists.iter().map(|(k, _)| k.clone()).collect();
        if !spec.seeds.is_empty() {
            if !matches!(base_scene.packing, PackingSource::Generate(_)) {
                return Err(ferr(
                    &file,
                    "seeds",
                    format!(
                        "the base scene {} reads a packing file; packing seeds need a [packing.generate] section in it",
                        base.display()
                    ),
                ));
            }
            if let Some(s) = spec.seeds.iter().find(|s| **s < 0) {
                return Err(ferr(
                    &file,
                    "seeds",
                    format!("holds {s}; seeds must be ≥ 0"),
                ));
            }
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    spec.seeds.iter().map(move |s| {
                        let mut c = c.clone();
                        c.push((SEED_KEY.to_string(), toml::Value::Integer(*s)));
                        c
                    })
                })
                .collect();
            keys.push(SEED_KEY.to_string());
        }
        let plot = match spec.plot {
            Some(p) => p,
            None => vec!["front_end_m".into(), "max_water_content_pct".into()],
        };
        for (i, o) in plot.iter().enumerate() {
            if !OUTPUTS.contains(&o.as_str()) && !o.starts_with("tf_min_z") {
                return Err(ferr(
                    &file,
                    &format!("plot[{i}]"),
                    format!(
                        "`{o}` is not an output; must be one of {} or tf_min_z<height>m",
                        OUTPUTS.join(", ")
                    ),
                ));
            }
        }
        // Resolve and check every run before anything is written.
        let mut runs = Vec::with_capacity(combos.len());
        let mut hashes = HashMap::new();
        let mut seen: HashMap<String, usize> = HashMap::new();
        for (index, params) in combos.into_iter().enumerate() {
            let mut overrides = fixed.clone();
            for (k, v) in &params {
                overrides.push(Override::new(k, v.clone()).map_err(|m| anyhow!(m))?);
            }
            let label = label_of(&params);
            let mut scene = Scene::from_file_with_overrides(&base, &overrides)
                .with_context(|| format!("{}: run {index} ({label})", file.display()))?;
            if let PackingSource::Path(p) = &scene.packing {
                let abs = std::fs::canonicalize(p).map_err(|e| {
                    anyhow!(
                        "{}: run {index} ({label}): packing file {}: {e}",
                        file.display(),
                        p.display()
                    )
                })?;
                scene.packing = PackingSource::Path(abs);
            }
            let id = run_id(&scene, &mut hashes)?;
            if let Some(j) = seen.insert(id.clone(), index) {
                bail!(
                    "{}: runs {j} and {index} ({label}) resolve to the same scene; remove the duplicate value",
                    file.display()
                );
            }
            runs.push(PlannedRun {
                index,
                id,
                params,
                scene,
            });
        }
        Ok(Sweep {
            file,
            base,
            combine: spec.combine,
            keys,
            log_keys,
            plot,
            runs,
        })
    }

    /// The run list as written to `sweep.json`.
    pub fn plan_json(&self) -> Json {
        json!({
            "format": "frostdem-sweep",
            "version": 1,
            "frostdem_version": env!("CARGO_PKG_VERSION"),
            "sweep_file": self.file,
            "base_scene": self.base,
            "combine": self.combine,
            "parameters": self.keys,
            "log_parameters": self.log_keys,
            "plot": self.plot,
            "runs": self.runs.iter().map(|r| json!({
                "index": r.index,
                "id": r.id,
                "dir": format!("runs/{}", r.id),
                "params": params_json(&r.params),
            })).collect::<Vec<_>>(),
        })
    }

    /// Writes `sweep.json` and every run's `scene.toml` (unless already there with the same
    /// text) into `dir`.
    pub fn write_plan(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir.join("runs"))
            .with_context(|| format!("{}: cannot create the sweep directory", dir.display()))?;
        for r in &self.runs {
            let rd = dir.join("runs").join(&r.id);
            std::fs::create_dir_all(&rd)
                .with_context(|| format!("{}: cannot create", rd.display()))?;
            let p = rd.join("scene.toml");
            let text = r.scene.to_documented_toml();
            if std::fs::read_to_string(&p).ok().as_deref() != Some(text.as_str()) {
                frostdem_format::write_atomic(&p, text.as_bytes())
                    .with_context(|| format!("{}: cannot write", p.display()))?;
            }
        }
        let p = dir.join("sweep.json");
        let mut bytes = serde_json::to_vec_pretty(&self.plan_json())?;
        bytes.push(b'\n');
        frostdem_format::write_atomic(&p, &bytes)
            .with_context(|| format!("{}: cannot write", p.display()))
    }
}

fn params_json(params: &[(String, toml::Value)]) -> Json {
    Json::Object(
        params
            .iter()
            .map(|(k, v)| (k.clone(), json_of(v)))
            .collect(),
    )
}

fn label_of(params: &[(String, toml::Value)]) -> String {
    if params.is_empty() {
        return "the base scene".into();
    }
    params
        .iter()
        .map(|(k, v)| format!("{k}={}", cell(&json_of(v))))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A sweep directory's run list, read back from `sweep.json`.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Swept keys.
    pub keys: Vec<String>,
    /// Keys on a log axis.
    pub log_keys: Vec<String>,
    /// Outputs to plot.
    pub plot: Vec<String>,
    /// `(index, id, params)` per run.
    pub runs: Vec<(usize, String, serde_json::Map<String, Json>)>,
}

impl Plan {
    /// Reads `DIR/sweep.json`.
    pub fn read(dir: &Path) -> Result<Plan> {
        let p = dir.join("sweep.json");
        let text = std::fs::read_to_string(&p).with_context(|| {
            format!(
                "{}: cannot read the run list (is {} a sweep directory?)",
                p.display(),
                dir.display()
            )
        })?;
        let j: Json = serde_json::from_str(&text)
            .with_context(|| format!("{}: not valid JSON", p.display()))?;
        if j["format"] != "frostdem-sweep" || j["version"] != 1 {
            bail!(
                "{}: field format/version: must be \"frostdem-sweep\" version 1",
                p.display()
            );
        }
        let strings = |field: &str| -> Result<Vec<String>> {
            j[field]
                .as_array()
                .ok_or_else(|| anyhow!("{}: field {field}: must be a list", p.display()))?
                .iter()
                .map(|s| {
                    s.as_str()
                        .map(str::to_string)
                        .ok_or_else(|| anyhow!("{}: field {field}: must hold strings", p.display()))
                })
                .collect()
        };
        let runs = j["runs"]
            .as_array()
            .ok_or_else(|| anyhow!("{}: field runs: must be a list", p.display()))?
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let id = r["id"]
                    .as_str()
                    .filter(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_hexdigit()));
                match (id, r["params"].as_object()) {
                    (Some(id), Some(params)) => Ok((i, id.to_string(), params.clone())),
                    _ => Err(anyhow!(
                        "{}: field runs[{i}]: must have a hex `id` and a `params` table",
                        p.display()
                    )),
                }
            })
            .collect::<Result<_>>()?;
        Ok(Plan {
            keys: strings("parameters")?,
            log_keys: strings("log_parameters")?,
            plot: strings("plot")?,
            runs,
        })
    }
}

/// Whether the run in `rd` is finished: `Some(true)` ok (its `run.json` says ok and its
/// `summary.json` is complete), `Some(false)` failed, `None` not finished.
pub fn run_state(rd: &Path) -> Option<bool> {
    let record: Json =
        serde_json::from_str(&std::fs::read_to_string(rd.join("run.json")).ok()?).ok()?;
    match record["status"].as_str()? {
        "ok" => {
            let summary: Json =
                serde_json::from_str(&std::fs::read_to_string(rd.join("summary.json")).ok()?)
                    .ok()?;
            let complete = [
                "front_height_end_m",
                "energy_residual_rel",
                "wall_time_s",
                "stats",
            ]
            .iter()
            .all(|k| summary.get(k).is_some());
            complete.then_some(true)
        }
        "failed" => Some(false),
        _ => None,
    }
}

/// The first time [min] a sensor's record reaches `tf_c` [°C] (linear between records), or NaN.
pub fn time_to_reach(times_s: &[f64], temps_c: &[f64], tf_c: f64) -> f64 {
    for k in 0..times_s.len().min(temps_c.len()) {
        let t = temps_c[k];
        if t.is_finite() && t <= tf_c {
            if k == 0 || !temps_c[k - 1].is_finite() {
                return times_s[k] / 60.0;
            }
            let (t0, t1) = (temps_c[k - 1], t);
            let s = if t0 == t1 {
                1.0
            } else {
                (t0 - tf_c) / (t0 - t1)
            };
            return (times_s[k - 1] + s * (times_s[k] - times_s[k - 1])) / 60.0;
        }
    }
    f64::NAN
}

fn num(x: f64) -> Json {
    serde_json::Number::from_f64(x)
        .map(Json::Number)
        .unwrap_or(Json::Null)
}

/// A run's headline outputs (the row of `results.csv`).
fn outputs(scene: &Scene, r: &RunResult, wall_s: f64) -> serde_json::Map<String, Json> {
    let mut o = serde_json::Map::new();
    let front_max = r
        .front_height_m
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NAN, f64::max);
    o.insert(
        "front_end_m".into(),
        num(r.front_height_m.last().copied().unwrap_or(f64::NAN)),
    );
    o.insert("front_max_m".into(), num(front_max));
    o.insert("max_water_content_pct".into(), num(r.max_water_content_pct));
    o.insert("max_water_height_m".into(), num(r.max_water_height_m));
    o.insert("energy_residual_rel".into(), num(r.energy_residual_rel));
    o.insert("water_residual_rel".into(), num(r.water_residual_rel));
    o.insert("boundary_heat_j".into(), num(r.boundary_heat_j));
    o.insert("steps".into(), json!(r.stats.steps));
    o.insert("solver_wall_time_s".into(), num(r.wall_time_s));
    o.insert("wall_time_s".into(), num(wall_s));
    let tf = scene.phase_change.freezing_temperature_c;
    for (h, temps) in r.sensor_heights_m.iter().zip(&r.sensor_temps_c) {
        o.insert(
            format!("tf_min_z{h}m"),
            num(time_to_reach(&r.times_s, temps, tf)),
        );
    }
    o
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

/// Runs one planned run in `rd` on its packing (or records the error that prevented obtaining
/// it) and writes its `run.json` (ok or failed). An unfinished run with a checkpoint in `rd`
/// (and no `run.json`) continues from it; one whose checkpoint cannot be resumed (another
/// frostdem version, a damaged file) starts again, with a warning. The run writes its series and
/// checkpoints into `rd` as it goes (`crate::checkpointing`). Returns whether it succeeded, or
/// `None` if Ctrl-C (or `--stop-after`) stopped it after a checkpoint (no `run.json` then).
#[allow(clippy::too_many_arguments)]
fn execute(
    rd: &Path,
    index: usize,
    id: &str,
    params: Json,
    scene: &Scene,
    packing: std::result::Result<&(PackingFile, PathBuf), &str>,
    a: &SweepArgs,
    v: Verbosity,
) -> Result<Option<bool>> {
    let started = Instant::now();
    let started_unix = unix_now();
    let mut stopped = None;
    let mut attempt = || -> Result<serde_json::Map<String, Json>> {
        let (packing, packing_path) = packing.map_err(|e| anyhow!("{e}"))?;
        let mut sim = Simulation::new(scene, packing)?;
        let saved = output::saved_scene(scene);
        let identity = checkpointing::identity(&saved, packing_path)?;
        let how = "the same `frostdem sweep` command".to_string();
        let ck = rd.join(frostdem_thermohydro::checkpoint::FILE_NAME);
        let mut start = Start::Fresh;
        let mut resumed_at = None;
        if ck.is_file() && !rd.join("run.json").exists() {
            match sim.resume(&ck, &identity) {
                Ok(t) => {
                    start = Start::Resumed;
                    resumed_at = Some(t);
                    log(
                        v,
                        format!(
                            "sweep: run {index} runs/{id} resumed from its checkpoint at t = {} min",
                            t / 60.0
                        ),
                    );
                }
                Err(e) => {
                    log(
                        v,
                        format!(
                            "sweep: run {index} runs/{id}: cannot resume ({e}); running it again from the start"
                        ),
                    );
                    sim = Simulation::new(scene, packing)?;
                }
            }
        }
        // a failed run's record goes when it is run again
        let _ = std::fs::remove_file(rd.join("run.json"));
        checkpointing::begin(rd, &saved, start, resumed_at, &how)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(a.threads_per_run.max(1))
            .build()
            .context("cannot start the run's thread pool")?;
        let _active = checkpointing::ActiveGuard::new();
        let z0 = sim.model.net.z_bottom;
        let mut obs = checkpointing::DirObserver::new(rd, scene, z0, &how, a.stop_after);
        let outcome = match pool.install(|| sim.run_observed(&mut obs, &identity)) {
            Ok(o) => o,
            Err(e) => {
                let e = anyhow::Error::from(e);
                checkpointing::mark_failed(rd, &e);
                return Err(e);
            }
        };
        let result = match outcome {
            RunOutcome::Finished(r) => r,
            RunOutcome::Stopped { time_s } => {
                stopped = Some(time_s);
                return Err(anyhow!("stopped"));
            }
        };
        crate::setup::write_run_and_figures(rd, scene, &result, &sim, !a.no_plots)?;
        Ok(outputs(scene, &result, started.elapsed().as_secs_f64()))
    };
    let outcome = attempt();
    if let Some(t) = stopped {
        log(
            v,
            format!(
                "sweep: run {index} runs/{id} stopped at t = {} min with a checkpoint",
                t / 60.0
            ),
        );
        return Ok(None);
    }
    let ok = outcome.is_ok();
    let (outputs, error) = match outcome {
        Ok(o) => (Json::Object(o), Json::Null),
        Err(e) => (Json::Null, Json::String(format!("{e:#}"))),
    };
    let record = json!({
        "status": if ok { "ok" } else { "failed" },
        "index": index,
        "id": id,
        "params": params,
        "outputs": outputs,
        "error": error,
        "host": host(),
        "started_unix_s": started_unix,
        "finished_unix_s": unix_now(),
        "wall_time_s": started.elapsed().as_secs_f64(),
        "frostdem_version": env!("CARGO_PKG_VERSION"),
    });
    let p = rd.join("run.json");
    let mut bytes = serde_json::to_vec_pretty(&record)?;
    bytes.push(b'\n');
    std::fs::create_dir_all(rd).with_context(|| format!("{}: cannot create", rd.display()))?;
    frostdem_format::write_atomic(&p, &bytes)
        .with_context(|| format!("{}: cannot write", p.display()))?;
    Ok(Some(ok))
}

/// The packing choice of a resolved scene.
fn choice_of(scene: &Scene, path: &Path) -> Result<(String, PackingChoice)> {
    Ok(match &scene.packing {
        PackingSource::Path(p) => (
            format!("file:{}", p.display()),
            PackingChoice::File(p.clone()),
        ),
        PackingSource::Generate(t) => {
            let (params, seed) = params_from_generate_table(t, path)?;
            (
                format!("generate:{t}"),
                PackingChoice::Generate(Box::new(params), seed.unwrap_or(DEFAULT_SEED)),
            )
        }
    })
}

/// The default sweep directory of a sweep file: `<stem>-sweep` in the current directory.
fn default_out(sweep: &Path) -> PathBuf {
    let stem = sweep
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "frostdem".into());
    PathBuf::from(format!("{stem}-sweep"))
}

/// Runs `frostdem sweep`.
pub fn run(a: SweepArgs, v: Verbosity) -> Result<()> {
    if let Some(SweepAction::Collect { dir }) = &a.action {
        return collect(dir, v).map(|_| ());
    }
    let sweep_path = a
        .sweep
        .clone()
        .ok_or_else(|| anyhow!("a sweep file is required (frostdem sweep SWEEP.toml)"))?;
    let out = a.out.clone().unwrap_or_else(|| default_out(&sweep_path));
    if a.threads_per_run == 0 {
        bail!("--threads-per-run: is 0; must be ≥ 1");
    }
    if a.jobs == Some(0) {
        bail!("--jobs: is 0; must be ≥ 1 (runs at the same time)");
    }
    if a.slurm && a.max_running == 0 {
        bail!("--max-running: is 0; must be ≥ 1 (array tasks running at once)");
    }
    if let Some(index) = a.task {
        return task(&out, index, &a, v);
    }
    let sweep = Sweep::from_file(&sweep_path)?;
    sweep.write_plan(&out)?;
    let out = std::fs::canonicalize(&out)
        .with_context(|| format!("{}: cannot resolve", out.display()))?;
    log(
        v,
        format!(
            "sweep: {} runs of {} in {}",
            sweep.runs.len(),
            sweep.base.display(),
            out.display()
        ),
    );
    if a.plan_only {
        for r in &sweep.runs {
            println!("{}\truns/{}\t{}", r.index, r.id, label_of(&r.params));
        }
        return Ok(());
    }
    if a.slurm {
        return slurm::submit(&sweep, &out, &a, v);
    }
    let mut pending = Vec::new();
    let mut skipped = 0usize;
    for r in &sweep.runs {
        match run_state(&out.join("runs").join(&r.id)) {
            Some(true) => skipped += 1,
            Some(false) if !a.retry_failed => skipped += 1,
            _ => pending.push(r),
        }
    }
    log(
        v,
        format!(
            "sweep: {skipped} already finished (skipped), {} to run",
            pending.len()
        ),
    );
    // Packings: each distinct one obtained once, here, before the pool starts.
    // A packing that cannot be obtained (a seed whose deposition does not come to rest) fails
    // the runs on it, not the sweep.
    let mut packings: HashMap<String, std::result::Result<(PackingFile, PathBuf), String>> =
        HashMap::new();
    let mut keys = Vec::with_capacity(pending.len());
    for r in &pending {
        let (key, choice) = choice_of(&r.scene, &sweep.base)?;
        if !packings.contains_key(&key) {
            let p = obtain_packing(&choice, &a.cache, v).map_err(|e| format!("packing: {e:#}"));
            packings.insert(key.clone(), p);
        }
        keys.push(key);
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .min(pending.len().max(1));
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let stopped = AtomicUsize::new(0);
    let total = pending.len();
    let started = Instant::now();
    std::thread::scope(|scope| -> Result<()> {
        let handles: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| -> Result<()> {
                    loop {
                        if checkpointing::INTERRUPTED.load(Ordering::SeqCst) {
                            return Ok(());
                        }
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        let Some(r) = pending.get(k) else {
                            return Ok(());
                        };
                        let rd = out.join("runs").join(&r.id);
                        let t0 = Instant::now();
                        let Some(ok) = execute(
                            &rd,
                            r.index,
                            &r.id,
                            params_json(&r.params),
                            &r.scene,
                            packings[&keys[k]].as_ref().map_err(String::as_str),
                            &a,
                            v,
                        )?
                        else {
                            stopped.fetch_add(1, Ordering::SeqCst);
                            continue;
                        };
                        if !ok {
                            failed.fetch_add(1, Ordering::SeqCst);
                        }
                        let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                        log(
                            v,
                            format!(
                                "sweep: [{n}/{total}] run {} runs/{} {} in {:.2} s ({})",
                                r.index,
                                r.id,
                                if ok { "ok" } else { "FAILED" },
                                t0.elapsed().as_secs_f64(),
                                label_of(&r.params)
                            ),
                        );
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().map_err(|_| anyhow!("a sweep worker panicked"))??;
        }
        Ok(())
    })?;
    let stopped = stopped.load(Ordering::SeqCst);
    if stopped > 0 || checkpointing::INTERRUPTED.load(Ordering::SeqCst) {
        collect(&out, Verbosity::Quiet)?;
        return Err(checkpointing::Interrupted(format!(
            "sweep: stopped; {stopped} unfinished run(s) wrote a checkpoint into their directory; the same `frostdem sweep` command resumes them"
        ))
        .into());
    }
    log(
        v,
        format!(
            "sweep: {total} runs in {:.1} s with {jobs} at a time",
            started.elapsed().as_secs_f64()
        ),
    );
    let counts = collect(&out, v)?;
    if counts.failed > 0 {
        bail!(
            "{} of {} runs failed (their errors are in {}); rerun with --retry-failed after fixing them",
            counts.failed,
            sweep.runs.len(),
            out.join("results.csv").display()
        );
    }
    Ok(())
}

/// One task: run `index` of the sweep directory's run list (a Slurm array task).
fn task(out: &Path, index: usize, a: &SweepArgs, v: Verbosity) -> Result<()> {
    let plan = Plan::read(out)?;
    let (_, id, params) = plan.runs.get(index).ok_or_else(|| {
        anyhow!(
            "--task {index}: the run list {} has {} runs (0 to {})",
            out.join("sweep.json").display(),
            plan.runs.len(),
            plan.runs.len().saturating_sub(1)
        )
    })?;
    let rd = out.join("runs").join(id);
    match run_state(&rd) {
        Some(true) => {
            log(
                v,
                format!("sweep: run {index} runs/{id} is complete; skipped"),
            );
            return Ok(());
        }
        Some(false) if !a.retry_failed => {
            log(
                v,
                format!(
                    "sweep: run {index} runs/{id} failed before; skipped (--retry-failed reruns it)"
                ),
            );
            return Ok(());
        }
        _ => {}
    }
    let scene_path = rd.join("scene.toml");
    let scene = Scene::from_file(&scene_path)?;
    let (_, choice) = choice_of(&scene, &scene_path)?;
    let packing = obtain_packing(&choice, &a.cache, v).map_err(|e| format!("packing: {e:#}"));
    let t0 = Instant::now();
    let Some(ok) = execute(
        &rd,
        index,
        id,
        Json::Object(params.clone()),
        &scene,
        packing.as_ref().map_err(String::as_str),
        a,
        v,
    )?
    else {
        return Err(checkpointing::Interrupted(format!(
            "sweep: run {index} runs/{id} stopped with a checkpoint; the same task resumes it"
        ))
        .into());
    };
    log(
        v,
        format!(
            "sweep: run {index} runs/{id} {} in {:.2} s on {}",
            if ok { "ok" } else { "FAILED" },
            t0.elapsed().as_secs_f64(),
            host()
        ),
    );
    if !ok {
        bail!(
            "run {index} failed; its error is in {}",
            rd.join("run.json").display()
        );
    }
    Ok(())
}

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
                if k.starts_with("tf_min_z") && !sensor_cols.contains(k) {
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

fn as_f64(v: &Json) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite())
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
            let mut chart = Chart::new(format!("{o} against {p}"), p.clone(), o.clone());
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
    use super::*;

    #[test]
    fn time_to_reach_interpolates_between_records() {
        let t = [0.0, 60.0, 120.0, 180.0];
        // 10 → 0 → −1.2: −0.6 is reached halfway between 60 s and 120 s.
        assert!((time_to_reach(&t, &[10.0, 0.0, -1.2, -2.0], -0.6) - 1.5).abs() < 1e-12);
        assert!(time_to_reach(&t, &[10.0, 5.0, 1.0, 0.0], -0.6).is_nan());
        assert_eq!(time_to_reach(&t, &[-1.0, -2.0, -3.0, -4.0], -0.6), 0.0);
    }

    #[test]
    fn ranges_hit_their_ends_and_log_ranges_are_geometric() {
        let f = Path::new("s.toml");
        let lin = range_values(
            f,
            "p",
            &RangeSpec {
                from: -10.0,
                to: -5.0,
                count: 3,
            },
            false,
        )
        .unwrap();
        assert_eq!(lin, vec![-10.0, -7.5, -5.0]);
        let log = range_values(
            f,
            "p",
            &RangeSpec {
                from: 1e-10,
                to: 1e-8,
                count: 3,
            },
            true,
        )
        .unwrap();
        assert_eq!(log, vec![1e-10, 1e-9, 1e-8]);
        let e = range_values(
            f,
            "p",
            &RangeSpec {
                from: 0.0,
                to: 1.0,
                count: 3,
            },
            true,
        )
        .unwrap_err();
        assert!(e.to_string().contains("field p.from"), "{e}");
        let e = range_values(
            f,
            "p",
            &RangeSpec {
                from: 0.0,
                to: 1.0,
                count: 0,
            },
            false,
        )
        .unwrap_err();
        assert!(e.to_string().contains("field p.count"), "{e}");
    }
}
