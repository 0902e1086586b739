//! A plate's temperature over time (`plates.<face>.temperature_c`), an extension beyond the
//! paper (which holds both plates constant):
//!
//! - a number: held for the whole run (°C);
//! - a table of `[time_min, °C]` pairs, times ≥ 0 and strictly increasing: interpolated
//!   linearly, the first value held before the first time and the last after the last;
//! - `{ file = "bath.csv" }`: the same table from a CSV file with the header
//!   `time_min,temperature_c` (a logged bath temperature; a relative path is resolved against
//!   the scene file's directory; `#` lines are comments);
//! - `{ cycle = { low_c, high_c, period_min, hold_low_min, hold_high_min, count } }`: `count`
//!   freeze–thaw cycles of `period_min` each, from t = 0: a linear ramp from `high_c` down to
//!   `low_c`, `hold_low_min` at `low_c`, a ramp back up, `hold_high_min` at `high_c` (both ramps
//!   last (period − hold_low − hold_high)/2), then `high_c` held after the last cycle.
//!
//! Every form becomes one piecewise-linear [`TemperatureProgram`] (times in s inside the solver)
//! whose breakpoints the adaptive scheme steps onto.

use super::{SceneError, ferr, keys::TEMPERATURE_RANGE_C, show};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::{Path, PathBuf};

/// A freeze–thaw cycle program (module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cycle {
    /// Coldest temperature of a cycle [°C].
    pub low_c: f64,
    /// Warmest temperature of a cycle, and the start and end of the program [°C].
    pub high_c: f64,
    /// Length of one cycle [min].
    pub period_min: f64,
    /// Time held at `low_c` in each cycle [min]; default 0.
    #[serde(default)]
    pub hold_low_min: f64,
    /// Time held at `high_c` at the end of each cycle [min]; default 0.
    #[serde(default)]
    pub hold_high_min: f64,
    /// Number of cycles (≥ 1).
    pub count: u32,
}

/// `plates.<face>.temperature_c`: a constant, a table, a logged file or a cycle (module doc).
#[derive(Clone, Debug, PartialEq)]
pub enum PlateTemperature {
    /// Held constant [°C].
    Constant(f64),
    /// `[time_min, °C]` pairs.
    Table(Vec<[f64; 2]>),
    /// A CSV log: its path (resolved against the scene's directory when read from a file) and
    /// the pairs it holds (read when the scene is read; empty before).
    File {
        /// The CSV file.
        file: PathBuf,
        /// Its `[time_min, °C]` rows.
        points: Vec<[f64; 2]>,
    },
    /// Freeze–thaw cycles.
    Cycle(Cycle),
}

impl From<f64> for PlateTemperature {
    fn from(t: f64) -> Self {
        PlateTemperature::Constant(t)
    }
}

impl PlateTemperature {
    /// The constant temperature [°C], if the plate holds one.
    pub fn constant(&self) -> Option<f64> {
        match self {
            PlateTemperature::Constant(t) => Some(*t),
            _ => None,
        }
    }

    /// The temperature at t = 0 [°C].
    pub fn initial_c(&self) -> f64 {
        self.program().value_c(0.0)
    }

    /// The `[time_min, °C]` breakpoints of a non-constant form.
    fn points(&self) -> Vec<[f64; 2]> {
        match self {
            PlateTemperature::Constant(t) => vec![[0.0, *t]],
            PlateTemperature::Table(p) | PlateTemperature::File { points: p, .. } => p.clone(),
            PlateTemperature::Cycle(c) => {
                let ramp = (c.period_min - c.hold_low_min - c.hold_high_min) / 2.0;
                let mut p = vec![[0.0, c.high_c]];
                for k in 0..c.count {
                    let t0 = f64::from(k) * c.period_min;
                    p.push([t0 + ramp, c.low_c]);
                    if c.hold_low_min > 0.0 {
                        p.push([t0 + ramp + c.hold_low_min, c.low_c]);
                    }
                    p.push([t0 + 2.0 * ramp + c.hold_low_min, c.high_c]);
                    if c.hold_high_min > 0.0 {
                        p.push([t0 + c.period_min, c.high_c]);
                    }
                }
                p
            }
        }
    }

    /// The program in SI (times in s).
    pub fn program(&self) -> TemperatureProgram {
        let p = self.points();
        TemperatureProgram {
            times_s: p.iter().map(|q| q[0] * 60.0).collect(),
            temps_c: p.iter().map(|q| q[1]).collect(),
        }
    }

    /// The value as TOML for `to_documented_toml`.
    pub fn to_toml(&self) -> String {
        let num = super::keys::fmt_f64;
        match self {
            PlateTemperature::Constant(t) => num(*t),
            PlateTemperature::Table(p) => {
                let rows: Vec<String> = p
                    .iter()
                    .map(|q| format!("[{}, {}]", num(q[0]), num(q[1])))
                    .collect();
                format!("[{}]", rows.join(", "))
            }
            PlateTemperature::File { file, .. } => {
                format!(
                    "{{ file = {} }}",
                    toml::Value::String(file.display().to_string())
                )
            }
            PlateTemperature::Cycle(c) => format!(
                "{{ cycle = {{ low_c = {}, high_c = {}, period_min = {}, hold_low_min = {}, hold_high_min = {}, count = {} }} }}",
                num(c.low_c),
                num(c.high_c),
                num(c.period_min),
                num(c.hold_low_min),
                num(c.hold_high_min),
                c.count
            ),
        }
    }

    /// What the documented TOML says after the value.
    pub fn comment(&self) -> &'static str {
        match self {
            PlateTemperature::Constant(_) => "°C; fixed",
            PlateTemperature::Table(_) => {
                "[time_min, °C] pairs, linear between, held after the last"
            }
            PlateTemperature::File { .. } => "CSV time_min,temperature_c, linear between rows",
            PlateTemperature::Cycle(_) => "freeze–thaw cycles from high_c",
        }
    }

    /// Reads a `{ file }` form's CSV, the path resolved against `dir` when relative.
    pub(crate) fn load_file(&mut self, dir: Option<&Path>, field: &str) -> Result<(), SceneError> {
        let PlateTemperature::File { file, points } = self else {
            return Ok(());
        };
        if file.is_relative()
            && let Some(d) = dir
        {
            *file = d.join(&*file);
        }
        let text = std::fs::read_to_string(&*file).map_err(|source| SceneError::Io {
            path: file.clone(),
            source,
        })?;
        *points = parse_csv(&text).map_err(|m| ferr(file, field, m))?;
        Ok(())
    }

    /// Checks the form: temperatures in range; a table with times ≥ 0 strictly increasing; a
    /// cycle with a positive period longer than its holds, low below high, count ≥ 1. `path`
    /// names the scene (or, for a file, the CSV) in the error.
    pub(crate) fn check(&self, path: &Path, field: &str) -> Result<(), SceneError> {
        let (tlo, thi) = TEMPERATURE_RANGE_C;
        let temp = |what: String, t: f64| -> Result<(), SceneError> {
            if t.is_finite() && (tlo..=thi).contains(&t) {
                Ok(())
            } else {
                Err(ferr(
                    path,
                    field,
                    format!(
                        "{what} is {}; must be in [{}, {}] °C",
                        show(t),
                        show(tlo),
                        show(thi)
                    ),
                ))
            }
        };
        match self {
            PlateTemperature::Constant(t) => temp("the temperature".into(), *t),
            PlateTemperature::Table(p) | PlateTemperature::File { points: p, .. } => {
                let path = match self {
                    PlateTemperature::File { file, .. } => file.as_path(),
                    _ => path,
                };
                if p.is_empty() {
                    return Err(ferr(
                        path,
                        field,
                        "has no [time_min, °C] pair; give at least one".into(),
                    ));
                }
                let mut last = f64::NEG_INFINITY;
                for (k, q) in p.iter().enumerate() {
                    let t = q[0];
                    if !(t.is_finite() && t >= 0.0) {
                        return Err(ferr(
                            path,
                            field,
                            format!(
                                "row {}: time {} min; must be a finite number ≥ 0",
                                k + 1,
                                show(t)
                            ),
                        ));
                    }
                    if t <= last {
                        return Err(ferr(
                            path,
                            field,
                            format!(
                                "row {}: time {} min is not after the previous row's {} min; times must increase strictly",
                                k + 1,
                                show(t),
                                show(last)
                            ),
                        ));
                    }
                    last = t;
                    temp(format!("row {}: the temperature", k + 1), q[1])
                        .map_err(|e| relabel(e, path))?;
                }
                Ok(())
            }
            PlateTemperature::Cycle(c) => {
                temp("cycle.low_c".into(), c.low_c)?;
                temp("cycle.high_c".into(), c.high_c)?;
                let bad = |m: String| Err(ferr(path, field, m));
                if !(c.low_c < c.high_c) {
                    return bad(format!(
                        "cycle.low_c = {} must be below cycle.high_c = {}",
                        show(c.low_c),
                        show(c.high_c)
                    ));
                }
                if !(c.period_min.is_finite() && c.period_min > 0.0) {
                    return bad(format!(
                        "cycle.period_min is {}; must be > 0",
                        show(c.period_min)
                    ));
                }
                for (n, v) in [
                    ("hold_low_min", c.hold_low_min),
                    ("hold_high_min", c.hold_high_min),
                ] {
                    if !(v.is_finite() && v >= 0.0) {
                        return bad(format!("cycle.{n} is {}; must be ≥ 0", show(v)));
                    }
                }
                if c.hold_low_min + c.hold_high_min >= c.period_min {
                    return bad(format!(
                        "cycle.hold_low_min + cycle.hold_high_min = {} min must be shorter than cycle.period_min = {} min (the ramps need time)",
                        show(c.hold_low_min + c.hold_high_min),
                        show(c.period_min)
                    ));
                }
                if c.count == 0 {
                    return bad("cycle.count is 0; must be ≥ 1".into());
                }
                Ok(())
            }
        }
    }
}

/// `e` with its path replaced (a table's row error names the CSV it came from).
fn relabel(e: SceneError, path: &Path) -> SceneError {
    match e {
        SceneError::Field { field, message, .. } => SceneError::Field {
            path: path.to_path_buf(),
            field,
            message,
        },
        other => other,
    }
}

/// The rows of a `time_min,temperature_c` CSV (header required; `#` lines and blank lines
/// skipped); the error names the line and the cell.
fn parse_csv(text: &str) -> Result<Vec<[f64; 2]>, String> {
    let mut rows = Vec::new();
    let mut header = false;
    for (k, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if !header {
            if cells != ["time_min", "temperature_c"] {
                return Err(format!(
                    "line {}: header is `{l}`; must be `time_min,temperature_c`",
                    k + 1
                ));
            }
            header = true;
            continue;
        }
        if cells.len() != 2 {
            return Err(format!(
                "line {}: has {} cells; must have 2 (time_min,temperature_c)",
                k + 1,
                cells.len()
            ));
        }
        let mut row = [0.0; 2];
        for (j, (c, name)) in cells.iter().zip(["time_min", "temperature_c"]).enumerate() {
            row[j] = c
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("line {}: {name} `{c}` is not a finite number", k + 1))?;
        }
        rows.push(row);
    }
    if !header {
        return Err("is empty; must start with the header `time_min,temperature_c`".into());
    }
    Ok(rows)
}

impl Serialize for PlateTemperature {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct FileForm<'a> {
            file: &'a Path,
        }
        #[derive(Serialize)]
        struct CycleForm<'a> {
            cycle: &'a Cycle,
        }
        match self {
            PlateTemperature::Constant(t) => s.serialize_f64(*t),
            PlateTemperature::Table(p) => p.serialize(s),
            PlateTemperature::File { file, .. } => FileForm { file }.serialize(s),
            PlateTemperature::Cycle(c) => CycleForm { cycle: c }.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for PlateTemperature {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        const ALLOWED: &str = "must be a number (°C), a table [[time_min, °C], …], { file = \"log.csv\" } or { cycle = { low_c, high_c, period_min, hold_low_min, hold_high_min, count } }";
        let v = toml::Value::deserialize(d)?;
        match v {
            toml::Value::Float(x) => Ok(PlateTemperature::Constant(x)),
            toml::Value::Integer(i) => Ok(PlateTemperature::Constant(i as f64)),
            toml::Value::Array(rows) => {
                let mut p = Vec::with_capacity(rows.len());
                for (k, r) in rows.iter().enumerate() {
                    let pair = r.as_array().filter(|a| a.len() == 2).and_then(|a| {
                        let n = |x: &toml::Value| x.as_float().or(x.as_integer().map(|i| i as f64));
                        Some([n(&a[0])?, n(&a[1])?])
                    });
                    p.push(pair.ok_or_else(|| {
                        D::Error::custom(format!(
                            "row {} is {r}; each row must be a pair [time_min, °C] of numbers",
                            k + 1
                        ))
                    })?);
                }
                Ok(PlateTemperature::Table(p))
            }
            toml::Value::Table(t) => {
                if t.len() == 1
                    && let Some(f) = t.get("file")
                {
                    let file = f
                        .as_str()
                        .ok_or_else(|| D::Error::custom("file must be a string (a CSV path)"))?;
                    return Ok(PlateTemperature::File {
                        file: PathBuf::from(file),
                        points: Vec::new(),
                    });
                }
                if t.len() == 1
                    && let Some(c) = t.get("cycle")
                {
                    let c: Cycle = c.clone().try_into().map_err(|e: toml::de::Error| {
                        D::Error::custom(format!("cycle: {}", e.message()))
                    })?;
                    return Ok(PlateTemperature::Cycle(c));
                }
                Err(D::Error::custom(format!(
                    "is a table with keys {:?}; {ALLOWED}",
                    t.keys().collect::<Vec<_>>()
                )))
            }
            other => Err(D::Error::custom(format!(
                "is {}; {ALLOWED}",
                other.type_str()
            ))),
        }
    }
}

/// A piecewise-linear temperature over time: breakpoints (t_k [s], T_k [°C]), the first value
/// held before t_0 and the last after the last breakpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct TemperatureProgram {
    /// Breakpoint times [s], strictly increasing.
    pub times_s: Vec<f64>,
    /// Temperatures at the breakpoints [°C].
    pub temps_c: Vec<f64>,
}

impl TemperatureProgram {
    /// T(t) [°C]: T_k + (T_{k+1} − T_k)(t − t_k)/(t_{k+1} − t_k) on [t_k, t_{k+1}], held outside.
    pub fn value_c(&self, t: f64) -> f64 {
        let (ts, vs) = (&self.times_s, &self.temps_c);
        if ts.len() == 1 || t <= ts[0] {
            return vs[0];
        }
        let n = ts.len();
        if t >= ts[n - 1] {
            return vs[n - 1];
        }
        // first breakpoint after t
        let k = ts.partition_point(|&x| x <= t);
        let (t0, t1, v0, v1) = (ts[k - 1], ts[k], vs[k - 1], vs[k]);
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }

    /// The first breakpoint later than t (by more than round-off) [s], if any.
    pub fn next_breakpoint_s(&self, t: f64) -> Option<f64> {
        let eps = 1e-9 * t.abs().max(1.0);
        self.times_s.iter().copied().find(|&b| b > t + eps)
    }

    /// Whether the program is one constant value.
    pub fn is_constant(&self) -> bool {
        self.temps_c.iter().all(|&v| v == self.temps_c[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prog(p: &[[f64; 2]]) -> TemperatureProgram {
        PlateTemperature::Table(p.to_vec()).program()
    }

    #[test]
    fn a_table_interpolates_linearly_and_holds_outside() {
        let p = prog(&[[10.0, 1.0], [20.0, -7.0], [30.0, -7.0]]);
        assert_eq!(p.value_c(0.0), 1.0);
        assert_eq!(p.value_c(600.0), 1.0);
        assert!((p.value_c(900.0) - (-3.0)).abs() < 1e-12);
        assert_eq!(p.value_c(1800.0), -7.0);
        assert_eq!(p.value_c(1e9), -7.0);
        assert_eq!(p.next_breakpoint_s(0.0), Some(600.0));
        assert_eq!(p.next_breakpoint_s(600.0), Some(1200.0));
        assert_eq!(p.next_breakpoint_s(1800.0), None);
    }

    #[test]
    fn a_cycle_ramps_holds_and_repeats() {
        let c = PlateTemperature::Cycle(Cycle {
            low_c: -7.0,
            high_c: 5.0,
            period_min: 100.0,
            hold_low_min: 40.0,
            hold_high_min: 20.0,
            count: 2,
        });
        let p = c.program();
        // ramp 20 min down, 40 at −7, 20 up, 20 at +5
        assert_eq!(p.value_c(0.0), 5.0);
        assert!((p.value_c(600.0) - (-1.0)).abs() < 1e-12);
        assert_eq!(p.value_c(30.0 * 60.0), -7.0);
        assert!((p.value_c(70.0 * 60.0) - (-1.0)).abs() < 1e-12);
        assert_eq!(p.value_c(90.0 * 60.0), 5.0);
        assert!((p.value_c(110.0 * 60.0) - (-1.0)).abs() < 1e-12);
        assert_eq!(p.value_c(500.0 * 60.0), 5.0);
        assert!(c.check(Path::new("s.toml"), "f").is_ok());
    }

    #[test]
    fn bad_programs_name_the_row_or_key() {
        let e = |t: PlateTemperature| {
            t.check(Path::new("s.toml"), "plates.top.temperature_c")
                .unwrap_err()
                .to_string()
        };
        let m = e(PlateTemperature::Table(vec![[0.0, 1.0], [0.0, 2.0]]));
        assert!(
            m.contains("row 2") && m.contains("increase strictly"),
            "{m}"
        );
        let m = e(PlateTemperature::Table(vec![[0.0, f64::NAN]]));
        assert!(m.contains("row 1: the temperature"), "{m}");
        let m = e(PlateTemperature::Cycle(Cycle {
            low_c: -7.0,
            high_c: 5.0,
            period_min: 0.0,
            hold_low_min: 0.0,
            hold_high_min: 0.0,
            count: 1,
        }));
        assert!(m.contains("cycle.period_min is 0; must be > 0"), "{m}");
        let m = parse_csv("time_min,temperature_c\n0,1\n5,abc\n").unwrap_err();
        assert!(m.contains("line 3: temperature_c `abc`"), "{m}");
        let m = parse_csv("time_min,temperature_c\n0,1\n5\n").unwrap_err();
        assert!(m.contains("line 3: has 1 cells"), "{m}");
        let m = parse_csv("t,T\n0,1\n").unwrap_err();
        assert!(m.contains("must be `time_min,temperature_c`"), "{m}");
    }
}
