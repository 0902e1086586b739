//! Overrides of scene parameters by dotted key, as the command line's `--set KEY=VALUE` and the
//! sweeps give them.
//!
//! A key is the dotted path of a parameter as `frostdem scene --default` prints it
//! (`heat.conductivity`, `plates.top.temperature_c`, `packing.generate.seed`). The value is
//! parsed as a TOML value (`1.5`, `true`, `[0.01, 0.02]`, `"bdf2"`, `{ height_m = 0.02,
//! temperature_c = -5.0 }`); a value that is not valid TOML is taken as a string, so
//! `time.scheme=implicit` works unquoted. The overrides are applied to the TOML tree of the scene
//! *before* it is deserialised, so an overridden value is checked exactly like one written in the
//! file: an unknown key, a wrong type or an out-of-range value is a [`SceneError::Field`] naming
//! the key.
//!
//! `packing.path` and `packing.generate[.…]` exclude each other: setting one removes the other
//! from the base scene (a sweep can swap a generated packing for a file and back). So do
//! `time.duration_h` and `time.duration_min`: an override of the duration in either unit
//! replaces the scene's duration, whichever unit the file gave it in.

use crate::scene::{Scene, SceneError};
use std::path::Path;

/// One parsed override: a dotted key and its TOML value.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key, e.g. `water.hydraulic_conductivity`.
    pub key: String,
    /// The value, as TOML.
    pub value: toml::Value,
}

impl Override {
    /// Parses `KEY=VALUE` (the form of `--set`). The error message says what is allowed.
    pub fn parse(arg: &str) -> Result<Override, String> {
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| format!("`{arg}`: must be KEY=VALUE (e.g. heat.conductivity=1.5)"))?;
        let key = key.trim();
        check_key(key)?;
        Ok(Override {
            key: key.to_string(),
            value: parse_value(value.trim()),
        })
    }

    /// An override from a key and an already typed value (sweeps).
    pub fn new(key: &str, value: toml::Value) -> Result<Override, String> {
        check_key(key)?;
        Ok(Override {
            key: key.to_string(),
            value,
        })
    }

    /// `KEY=VALUE` with the value in TOML syntax (for messages and records).
    pub fn display(&self) -> String {
        format!("{}={}", self.key, self.value)
    }
}

fn check_key(key: &str) -> Result<(), String> {
    if key.is_empty()
        || key.split('.').any(|s| {
            s.is_empty()
                || !s
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        })
    {
        return Err(format!(
            "key `{key}`: must be a dotted scene key of letters, digits, `_` and `-` (e.g. plates.top.temperature_c; see `frostdem scene --default`)"
        ));
    }
    Ok(())
}

/// Parses a value as TOML; text that is not a TOML value is a string.
pub fn parse_value(text: &str) -> toml::Value {
    let doc = format!("v = {text}");
    match toml::from_str::<toml::Table>(&doc) {
        Ok(mut t) if t.len() == 1 => t.remove("v").expect("one key"),
        _ => toml::Value::String(text.to_string()),
    }
}

/// Applies overrides to a TOML table (the parsed scene file). Intermediate tables are created;
/// a key that runs through a value that is not a table is an error naming the key.
pub fn apply_to_table(
    root: &mut toml::Table,
    overrides: &[Override],
    path: &Path,
) -> Result<(), SceneError> {
    for o in overrides {
        let parts: Vec<&str> = o.key.split('.').collect();
        remove_alternative(root, &parts);
        let mut table = &mut *root;
        for (k, part) in parts[..parts.len() - 1].iter().enumerate() {
            let entry = table
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match entry {
                toml::Value::Table(t) => t,
                other => {
                    return Err(SceneError::Field {
                        path: path.to_path_buf(),
                        field: o.key.clone(),
                        message: format!(
                            "from --set {}: `{}` is {} ({}), not a table; cannot set a key inside it",
                            o.display(),
                            parts[..=k].join("."),
                            other.type_str(),
                            other
                        ),
                    });
                }
            };
        }
        table.insert(parts[parts.len() - 1].to_string(), o.value.clone());
    }
    Ok(())
}

/// The keys that exclude each other, by table: setting one removes the others.
const ALTERNATIVES: [(&str, [&str; 2]); 2] = [
    ("packing", ["path", "generate"]),
    ("time", ["duration_h", "duration_min"]),
];

/// Removes from `root` the alternative of the key `parts` sets (`packing.path` ↔
/// `packing.generate`, `time.duration_h` ↔ `time.duration_min`), so that the override replaces
/// what the scene gave in the other form.
fn remove_alternative(root: &mut toml::Table, parts: &[&str]) {
    let [table, key, ..] = *parts else {
        return;
    };
    for (name, pair) in ALTERNATIVES {
        if table == name
            && pair.contains(&key)
            && let Some(toml::Value::Table(t)) = root.get_mut(name)
        {
            for other in pair.iter().filter(|k| **k != key) {
                t.remove(*other);
            }
        }
    }
}

/// Names the override a field error comes from: the error's field if an override set it or a
/// table above it, or the override's key if the error is about a table the override created.
fn attribute(e: SceneError, overrides: &[Override]) -> SceneError {
    match e {
        SceneError::Field {
            path,
            field,
            message,
        } => {
            let hit = overrides.iter().rev().find(|o| {
                field == o.key
                    || field.starts_with(&format!("{}.", o.key))
                    || field.starts_with(&format!("{}[", o.key))
                    || o.key.starts_with(&format!("{field}."))
            });
            match hit {
                Some(o) => {
                    let field = if o.key.starts_with(&format!("{field}.")) {
                        o.key.clone()
                    } else {
                        field
                    };
                    SceneError::Field {
                        path,
                        field,
                        message: format!("{message} (from --set {})", o.display()),
                    }
                }
                None => SceneError::Field {
                    path,
                    field,
                    message,
                },
            }
        }
        other => other,
    }
}

impl Scene {
    /// Parses scene TOML text, applies `overrides` in order to its TOML tree, then deserialises
    /// and validates it exactly as [`Scene::from_toml_str`] does (`path` names the file in errors
    /// and is the base of a relative packing path). A field error caused by an override names
    /// the override's key and says `(from --set KEY=VALUE)`.
    pub fn from_toml_str_with_overrides(
        text: &str,
        path: &Path,
        overrides: &[Override],
    ) -> Result<Scene, SceneError> {
        if overrides.is_empty() {
            return Scene::from_toml_str(text, path);
        }
        let mut root: toml::Table = toml::from_str(text).map_err(|e| SceneError::Syntax {
            path: path.to_path_buf(),
            message: e.to_string().replace('\n', " "),
        })?;
        apply_to_table(&mut root, overrides, path)?;
        let merged = toml::to_string(&root).map_err(|e| SceneError::Syntax {
            path: path.to_path_buf(),
            message: format!("the scene with its overrides does not serialise: {e}"),
        })?;
        Scene::from_toml_str(&merged, path).map_err(|e| attribute(e, overrides))
    }

    /// [`Scene::from_toml_str_with_overrides`] on a file.
    pub fn from_file_with_overrides(
        path: &Path,
        overrides: &[Override],
    ) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_toml_str_with_overrides(&text, path, overrides)
    }

    /// This scene with `overrides` applied: the scene is rendered as TOML, overridden and read
    /// back with every check of a scene file (errors name the key; `path` names the scene in
    /// them). A relative packing path is kept as it is.
    pub fn with_overrides(&self, overrides: &[Override], path: &Path) -> Result<Scene, SceneError> {
        let text = self.to_documented_toml();
        Scene::from_toml_str_with_overrides(&text, Path::new(""), overrides).map_err(|e| match e {
            SceneError::Field { field, message, .. } => SceneError::Field {
                path: path.to_path_buf(),
                field,
                message,
            },
            SceneError::Syntax { message, .. } => SceneError::Syntax {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scheme;

    fn ov(s: &str) -> Override {
        Override::parse(s).unwrap()
    }

    const BASE: &str =
        "[packing]\npath = \"p.json\"\n\n[plates.top]\nheight_m = 0.07\ntemperature_c = -7.0\n";

    #[test]
    fn values_are_toml_or_strings() {
        assert_eq!(parse_value("1.5"), toml::Value::Float(1.5));
        assert_eq!(parse_value("3"), toml::Value::Integer(3));
        assert_eq!(parse_value("true"), toml::Value::Boolean(true));
        assert_eq!(
            parse_value("implicit"),
            toml::Value::String("implicit".into())
        );
        assert_eq!(parse_value("\"bdf2\""), toml::Value::String("bdf2".into()));
        assert_eq!(
            parse_value("[0.01, 0.02]"),
            toml::Value::Array(vec![toml::Value::Float(0.01), toml::Value::Float(0.02)])
        );
        assert!(Override::parse("heat.conductivity").is_err());
        assert!(Override::parse("heat..conductivity=1").is_err());
        assert!(Override::parse("=1").is_err());
    }

    #[test]
    fn overrides_change_the_named_values_and_nothing_else() {
        let base = Scene::from_toml_str(BASE, Path::new("s.toml")).unwrap();
        let s = Scene::from_toml_str_with_overrides(
            BASE,
            Path::new("s.toml"),
            &[
                ov("plates.top.temperature_c=-5"),
                ov("heat.conductivity=2.0"),
                ov("time.scheme=implicit"),
                ov("output.sensor_heights_m=[0.02, 0.01]"),
            ],
        )
        .unwrap();
        assert_eq!(s.plates.top.as_ref().unwrap().temperature_c, (-5.0).into());
        assert_eq!(s.heat.conductivity, 2.0);
        assert_eq!(s.time.scheme, Scheme::Implicit);
        assert_eq!(s.output.sensor_heights_m, vec![0.02, 0.01]);
        let mut expected = base.clone();
        expected.plates.top.as_mut().unwrap().temperature_c = (-5.0).into();
        expected.heat.conductivity = 2.0;
        expected.time.scheme = Scheme::Implicit;
        expected.output.sensor_heights_m = vec![0.02, 0.01];
        assert_eq!(s, expected);
        // The same through a scene value.
        let t = base
            .with_overrides(
                &[
                    ov("plates.top.temperature_c=-5"),
                    ov("heat.conductivity=2.0"),
                    ov("time.scheme=implicit"),
                    ov("output.sensor_heights_m=[0.02, 0.01]"),
                ],
                Path::new("s.toml"),
            )
            .unwrap();
        assert_eq!(t, expected);
    }

    #[test]
    fn later_overrides_win_and_tables_are_created() {
        let s = Scene::from_toml_str_with_overrides(
            BASE,
            Path::new("s.toml"),
            &[
                ov("water.hydraulic_conductivity=1e-8"),
                ov("water.hydraulic_conductivity=2e-8"),
                ov("plates.bottom={ height_m = 0.01, temperature_c = 1.0 }"),
            ],
        )
        .unwrap();
        assert_eq!(s.water.hydraulic_conductivity, 2e-8);
        assert_eq!(s.plates.bottom.as_ref().unwrap().height_m, 0.01);
    }

    #[test]
    fn packing_path_and_generate_replace_each_other() {
        let s = Scene::from_toml_str_with_overrides(
            BASE,
            Path::new("dir/s.toml"),
            &[ov("packing.generate.seed=3")],
        )
        .unwrap();
        match &s.packing {
            crate::PackingSource::Generate(t) => {
                assert_eq!(t.get("seed"), Some(&toml::Value::Integer(3)))
            }
            other => panic!("expected a generated packing, got {other:?}"),
        }
        let back = Scene::from_toml_str_with_overrides(
            "[packing.generate]\nseed = 2\n",
            Path::new("dir/s.toml"),
            &[ov("packing.path=q.json")],
        )
        .unwrap();
        assert_eq!(
            back.packing,
            crate::PackingSource::Path("dir/q.json".into())
        );
    }

    #[test]
    fn a_duration_in_either_unit_replaces_the_scenes() {
        let p = Path::new("s.toml");
        let hours = format!("{BASE}\n[time]\nduration_h = 40.0\n");
        let s =
            Scene::from_toml_str_with_overrides(&hours, p, &[ov("time.duration_min=120")]).unwrap();
        assert_eq!(
            (s.time.duration_h, s.time.duration_min),
            (None, Some(120.0))
        );
        let minutes = format!("{BASE}\n[time]\nduration_min = 30.0\n");
        let s =
            Scene::from_toml_str_with_overrides(&minutes, p, &[ov("time.duration_h=2")]).unwrap();
        assert_eq!(s.time.duration_s(), 7200.0);
        // the later of two overrides wins
        let s = Scene::from_toml_str_with_overrides(
            &minutes,
            p,
            &[ov("time.duration_h=2"), ov("time.duration_min=5")],
        )
        .unwrap();
        assert_eq!(s.time.duration_s(), 300.0);
        // the file alone may still not give both
        let both = format!("{BASE}\n[time]\nduration_h = 1.0\nduration_min = 30.0\n");
        assert!(Scene::from_toml_str(&both, p).is_err());
    }

    fn field_of(r: Result<Scene, SceneError>) -> (String, String) {
        match r {
            Err(SceneError::Field { field, message, .. }) => (field, message),
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn bad_overrides_name_the_key() {
        let p = Path::new("s.toml");
        let error_of = |o: &str| field_of(Scene::from_toml_str_with_overrides(BASE, p, &[ov(o)]));
        let (f, m) = error_of("heat.conductivty=1.0");
        assert_eq!(f, "heat.conductivty");
        assert!(m.contains("unknown field") && m.contains("--set"), "{m}");
        let (f, m) = error_of("nosuch.key=1.0");
        assert_eq!(f, "nosuch.key", "{m}");
        let (f, m) = error_of("heat.conductivity=fast");
        assert_eq!(f, "heat.conductivity", "{m}");
        let (f, m) = error_of("heat.conductivity=-1.0");
        assert_eq!(f, "heat.conductivity");
        assert!(m.contains("is -1") && m.contains("must be"), "{m}");
        let (f, _) = error_of("heat.conductivity.x=1");
        assert_eq!(f, "heat.conductivity.x");
    }
}
