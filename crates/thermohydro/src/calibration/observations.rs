//! Observation files (`fixtures/paper/observations.toml`): what the paper reports, as numbers a
//! run can be compared with, each with a standard uncertainty and its source.

use super::CalibrationError;
use crate::RunResult;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One test of an observation file: the cold-end temperature that distinguishes it.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    /// Cold-end (top plate) temperature [°C]; set as `plates.top.temperature_c`.
    pub cold_end_c: f64,
}

/// What an observation measures on a run (model side in [`Observation::model_value`]).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Maximum of the final total mass water content in 1 cm slices [%].
    MaxWaterPct,
    /// Height of the water maximum above the sample's bottom face [m]: the vertex of the
    /// least-squares parabola through the fine (2 mm) profile's maximum and two slices either
    /// side (continuous in the parameters, unlike the 1 cm slice centre), clamped to those slices.
    MaxWaterHeightM,
    /// Freezing-front height at the end of the run [m].
    FrontEndM,
    /// First time [min] the sensor at `sensor_height_m` falls to `level_c` (linear interpolation
    /// between records).
    SensorTfTimeMin,
    /// Largest change [K] of any sensor from `from_min` to the end.
    SensorChangeAfterK,
}

/// The quantity names a file may use.
pub const QUANTITY_NAMES: &str =
    "max_water_pct, max_water_height_m, front_end_m, sensor_tf_time_min, sensor_change_after_k";

/// One observation.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    /// Unique name.
    pub id: String,
    /// Key of its test in `[tests]`.
    pub test: String,
    /// What is observed.
    pub quantity: Quantity,
    /// Observed value (unit of the quantity).
    pub value: f64,
    /// One standard uncertainty (same unit, > 0); the least-squares weight is 1/sigma².
    pub sigma: f64,
    /// Where the paper gives it (table, figure, section).
    pub source: String,
    /// Why this sigma; free text.
    #[serde(default)]
    pub note: String,
    /// Sensor height [m] (`sensor_tf_time_min` only).
    #[serde(default)]
    pub sensor_height_m: Option<f64>,
    /// Temperature level [°C] (`sensor_tf_time_min` only).
    #[serde(default)]
    pub level_c: Option<f64>,
    /// Start of the window [min] (`sensor_change_after_k` only).
    #[serde(default)]
    pub from_min: Option<f64>,
}

/// A parsed and checked observation file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObservationFile {
    /// Tests by key.
    pub tests: BTreeMap<String, TestSpec>,
    /// The observations, in file order.
    #[serde(rename = "observation")]
    pub observations: Vec<Observation>,
    /// The file it was read from (for messages).
    #[serde(skip)]
    pub path: PathBuf,
}

impl ObservationFile {
    /// Reads and checks a file: TOML syntax and fields (unknown fields are errors), at least one
    /// observation, unique ids, every `test` a key of `[tests]`, finite values, sigma > 0, the
    /// extra fields each quantity needs and no others. Errors name the file, the field and what
    /// is allowed.
    pub fn read(path: &Path) -> Result<ObservationFile, CalibrationError> {
        let text = std::fs::read_to_string(path).map_err(|e| CalibrationError::Observations {
            path: path.to_path_buf(),
            field: "(file)".into(),
            message: format!("cannot be read: {e}"),
        })?;
        Self::parse(&text, path)
    }

    /// [`ObservationFile::read`] on text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<ObservationFile, CalibrationError> {
        let err = |field: String, message: String| CalibrationError::Observations {
            path: path.to_path_buf(),
            field,
            message,
        };
        let table: toml::Table = toml::from_str(text)
            .map_err(|e| err("(syntax)".into(), e.to_string().replace('\n', " ")))?;
        let value = toml::Value::Table(table);
        let mut f: ObservationFile = serde_path_to_error::deserialize(value).map_err(|e| {
            let field = e.path().to_string();
            let msg = e.into_inner().to_string().replace('\n', " ");
            let field = if field == "." || field.is_empty() {
                msg.split('`')
                    .nth(1)
                    .map(str::to_string)
                    .unwrap_or_else(|| "(file)".into())
            } else {
                field
            };
            let msg = if msg.contains("unknown variant") {
                format!("{msg} (quantities: {QUANTITY_NAMES})")
            } else {
                msg
            };
            err(field, msg)
        })?;
        f.path = path.to_path_buf();
        f.check().map_err(|(field, message)| err(field, message))?;
        Ok(f)
    }

    fn check(&self) -> Result<(), (String, String)> {
        if self.observations.is_empty() {
            return Err((
                "observation".into(),
                "at least one [[observation]] is needed".into(),
            ));
        }
        for (k, t) in &self.tests {
            if !t.cold_end_c.is_finite() {
                return Err((
                    format!("tests.{k}.cold_end_c"),
                    "must be a finite temperature [°C]".into(),
                ));
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        for (n, o) in self.observations.iter().enumerate() {
            let at = |f: &str| format!("observation[{n}] (id `{}`).{f}", o.id);
            if o.id.is_empty() || !seen.insert(o.id.clone()) {
                return Err((at("id"), "must be non-empty and unique".into()));
            }
            if !self.tests.contains_key(&o.test) {
                let keys: Vec<&str> = self.tests.keys().map(|s| s.as_str()).collect();
                return Err((
                    at("test"),
                    format!("`{}` is not a key of [tests] ({})", o.test, keys.join(", ")),
                ));
            }
            if !o.value.is_finite() {
                return Err((at("value"), "must be a finite number".into()));
            }
            if !(o.sigma > 0.0 && o.sigma.is_finite()) {
                return Err((
                    at("sigma"),
                    format!("must be a finite number > 0 (got {})", o.sigma),
                ));
            }
            let needs =
                |name: &str, v: Option<f64>, wanted: bool| -> Result<(), (String, String)> {
                    match (v, wanted) {
                        (Some(x), true) if x.is_finite() => Ok(()),
                        (None, true) | (Some(_), true) => Err((
                            at(name),
                            format!("a finite number is needed for quantity {:?}", o.quantity),
                        )),
                        (Some(_), false) => Err((
                            at(name),
                            format!("is not used by quantity {:?}; remove it", o.quantity),
                        )),
                        (None, false) => Ok(()),
                    }
                };
            let sensor = o.quantity == Quantity::SensorTfTimeMin;
            needs("sensor_height_m", o.sensor_height_m, sensor)?;
            needs("level_c", o.level_c, sensor)?;
            needs(
                "from_min",
                o.from_min,
                o.quantity == Quantity::SensorChangeAfterK,
            )?;
        }
        Ok(())
    }

    /// The observations of the tests in `tests` (all tests if empty), in file order.
    pub fn of_tests(&self, tests: &[String]) -> Vec<&Observation> {
        self.observations
            .iter()
            .filter(|o| tests.is_empty() || tests.contains(&o.test))
            .collect()
    }

    /// Checks that `test` is a key of `[tests]`; the error names the option and the keys.
    pub fn test(&self, test: &str, option: &str) -> Result<&TestSpec, CalibrationError> {
        self.tests
            .get(test)
            .ok_or_else(|| CalibrationError::Option {
                option: option.into(),
                message: format!(
                    "test `{test}` is not in {} (its tests: {})",
                    self.path.display(),
                    self.tests.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            })
    }
}

impl Observation {
    /// The model's value of this observation on a run (unit of the quantity); NaN where the run
    /// does not have it (no front, a sensor that never reaches the level).
    pub fn model_value(&self, r: &RunResult) -> f64 {
        match self.quantity {
            Quantity::MaxWaterPct => r.max_water_content_pct,
            Quantity::MaxWaterHeightM => peak_height(&r.water_profile_fine),
            Quantity::FrontEndM => r.front_height_m.last().copied().unwrap_or(f64::NAN),
            Quantity::SensorTfTimeMin => {
                let h = self.sensor_height_m.unwrap_or(f64::NAN);
                let level = self.level_c.unwrap_or(f64::NAN);
                r.sensor_heights_m
                    .iter()
                    .position(|s| (s - h).abs() < 1e-9)
                    .and_then(|k| first_crossing_min(&r.times_s, &r.sensor_temps_c[k], level))
                    .unwrap_or(f64::NAN)
            }
            Quantity::SensorChangeAfterK => max_change_after(r, self.from_min.unwrap_or(0.0)),
        }
    }

    /// Weighted residual (model − observed)/sigma.
    pub fn residual(&self, r: &RunResult) -> f64 {
        (self.model_value(r) - self.value) / self.sigma
    }
}

/// Height [m] of a profile's maximum: vertex of the least-squares parabola through the largest
/// value and up to two slices either side, clamped to the span of those slices (the slice
/// centre itself where fewer than three slices are available or the fit is not concave).
pub fn peak_height(p: &crate::Profile) -> f64 {
    let n = p.values.len();
    if n == 0 {
        return f64::NAN;
    }
    let k = (0..n)
        .max_by(|&a, &b| p.values[a].total_cmp(&p.values[b]))
        .expect("non-empty");
    let (lo, hi) = (k.saturating_sub(2), (k + 2).min(n - 1));
    if hi - lo < 2 {
        return p.heights_m[k];
    }
    // fit v = a + b x + c x², x = h − h_k
    let hk = p.heights_m[k];
    let mut s = [[0.0f64; 3]; 3];
    let mut rhs = [0.0f64; 3];
    for j in lo..=hi {
        let x = p.heights_m[j] - hk;
        let phi = [1.0, x, x * x];
        for a in 0..3 {
            rhs[a] += phi[a] * p.values[j];
            for b in 0..3 {
                s[a][b] += phi[a] * phi[b];
            }
        }
    }
    let sol = super::lm::solve_dense(&s.iter().map(|r| r.to_vec()).collect::<Vec<_>>(), &rhs);
    match sol {
        Some(c) if c[2] < 0.0 => {
            let x = -c[1] / (2.0 * c[2]);
            (hk + x).clamp(p.heights_m[lo], p.heights_m[hi])
        }
        _ => hk,
    }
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

/// Largest change [K] of any sensor between `from_min` and the end of the run (NaN if the run
/// ends before `from_min`).
pub fn max_change_after(result: &RunResult, from_min: f64) -> f64 {
    let Some(start) = result.times_s.iter().position(|&t| t >= from_min * 60.0) else {
        return f64::NAN;
    };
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
