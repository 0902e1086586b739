//! Scene parsing: errors name the field; the documented TOML round-trips.
use frostdem_thermohydro::scene::*;
use std::path::Path;

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_toml_str(text, Path::new("scene.toml"))
}

const MIN: &str = "[packing]\npath = \"p.json\"\n";

#[test]
fn minimal_scene_uses_model_defaults() {
    let s = parse(MIN).unwrap();
    assert_eq!(s.phase_change.k_ph, 0.0051);
    assert_eq!(s.water.segregation_temperature_c, -1.6);
    assert_eq!(s.time.scheme, Scheme::Adaptive);
    assert!(s.plates.bottom.is_none());
}

#[test]
fn unknown_field_is_named_with_its_table() {
    let e = parse(&format!("{MIN}[heat]\nk_sss = 1.0\n")).unwrap_err();
    assert_eq!(e.field(), Some("heat.k_sss"), "{e}");
    assert!(
        e.to_string().starts_with("scene.toml: field heat.k_sss:"),
        "{e}"
    );
    let e = parse(&format!("bogus = 1\n{MIN}")).unwrap_err();
    assert_eq!(e.field(), Some("bogus"), "{e}");
    let e = parse(&format!("{MIN}extra = 1\n")).unwrap_err();
    assert_eq!(e.field(), Some("packing"), "{e}");
    assert!(e.to_string().contains("packing.generate"), "{e}");
    let e = parse(&format!(
        "{MIN}[plates.top]\nheight_m = 0.16\ntemperature_c = -7\ncolour = 1\n"
    ))
    .unwrap_err();
    assert_eq!(e.field(), Some("plates.top.colour"), "{e}");
}

#[test]
fn wrong_type_is_named() {
    let e = parse(&format!("{MIN}[time]\ndt_s = \"two\"\n")).unwrap_err();
    assert_eq!(e.field(), Some("time.dt_s"), "{e}");
    let e = parse(&format!("{MIN}[time]\nscheme = \"rk4\"\n")).unwrap_err();
    assert_eq!(e.field(), Some("time.scheme"), "{e}");
}

#[test]
fn out_of_range_and_nan_are_named() {
    let e = parse(&format!("{MIN}[phase_change]\nk_ph = -1\n")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scene.toml: field phase_change.k_ph: is -1; must be ≥ 0 (inf = equilibrium)"
    );
    let e = parse(&format!("{MIN}[initial]\ntemperature_c = nan\n")).unwrap_err();
    assert_eq!(e.field(), Some("initial.temperature_c"), "{e}");
    assert!(e.to_string().contains("finite"), "{e}");
    let e = parse(&format!("{MIN}[heat]\nconductivity = -1.0\n")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scene.toml: field heat.conductivity: is -1; must be in (0, 10000]"
    );
    let e = parse(&format!("{MIN}[time]\nduration_h = 1\nduration_min = 3\n")).unwrap_err();
    assert_eq!(e.field(), Some("time.duration_min"), "{e}");
    let e = parse(&format!("{MIN}[plates.bottom]\nheight_m = 0.2\ntemperature_c = 1\n[plates.top]\nheight_m = 0.1\ntemperature_c = -7\n")).unwrap_err();
    assert_eq!(e.field(), Some("plates.top.height_m"), "{e}");
    let e = parse(&format!("{MIN}[output]\nsensor_heights_m = [0.1, inf]\n")).unwrap_err();
    assert_eq!(e.field(), Some("output.sensor_heights_m[1]"), "{e}");
}

#[test]
fn k_ph_inf_is_the_equilibrium_limit() {
    let s = parse(&format!("{MIN}[phase_change]\nk_ph = inf\n")).unwrap();
    assert!(s.phase_change.k_ph.is_infinite());
}

#[test]
fn documented_toml_round_trips_and_documents_units() {
    for mut s in [Scene::paper(-7.0), Scene::paper(-10.0)] {
        let text = s.to_documented_toml();
        assert!(
            text.contains("k_ph = 0.0051") && text.contains("1/s"),
            "{text}"
        );
        assert!(text.contains("W/(m·K)") && text.contains("°C"));
        let back = parse(&text).unwrap();
        assert_eq!(back, s);
        s.packing = PackingSource::Path("/abs/packing.json".into());
        s.time.scheme = Scheme::Implicit;
        s.time.duration_h = None;
        s.time.duration_min = Some(90.0);
        s.heat.frozen_conductivity = Some(2.0);
        s.phase_change.k_ph = f64::INFINITY;
        s.phase_change.curve = CurveKind::Linear;
        s.phase_change.solidus_c = Some(-3.0);
        let back = parse(&s.to_documented_toml()).unwrap();
        assert_eq!(back, s);
    }
}

#[test]
fn relative_packing_path_is_resolved_against_the_scene_file() {
    let s = Scene::from_toml_str(MIN, Path::new("runs/a/scene.toml")).unwrap();
    assert_eq!(s.packing, PackingSource::Path("runs/a/p.json".into()));
    let g = Scene::from_toml_str("[packing.generate]\nseed = 3\n", Path::new("s.toml")).unwrap();
    match g.packing {
        PackingSource::Generate(t) => {
            assert_eq!(t.get("seed").and_then(|v| v.as_integer()), Some(3))
        }
        other => panic!("{other:?}"),
    }
    // nested generator tables stay under [packing.generate] in the documented TOML
    let text = "[packing.generate]\nseed = 3\n[packing.generate.box]\nx = 0.1\n";
    let g = Scene::from_toml_str(text, Path::new("s.toml")).unwrap();
    let back = Scene::from_toml_str(&g.to_documented_toml(), Path::new("s.toml")).unwrap();
    assert_eq!(back, g);
}

const PLATES: &str = "[plates.bottom]\nheight_m = 0.005\ntemperature_c = 1\n[plates.top]\nheight_m = 0.025\ntemperature_c = -7\n";

fn refused(extra: &str, field: &str) -> String {
    let e = parse(&format!("{MIN}{extra}")).unwrap_err();
    assert_eq!(e.field(), Some(field), "{extra}: {e}");
    let msg = e.to_string();
    assert!(msg.len() < 400, "a short message: {msg}");
    msg
}

/// Finite values whose derived quantities would overflow, allocate absurdly or never end are
/// refused naming the field and the limit (they used to panic, abort or hang in `freeze`).
#[test]
fn derived_quantities_are_refused_naming_the_field_and_the_limit() {
    let m = refused(
        &format!("{PLATES}[output]\nfine_slice_m = 1e-300\n"),
        "output.fine_slice_m",
    );
    assert!(m.contains("slices") && m.contains("1000000"), "{m}");
    refused(
        &format!("{PLATES}[output]\nslice_m = 1e-12\n"),
        "output.slice_m",
    );
    let m = refused("[time]\ndt_s = 1e-300\n", "time.dt_s");
    assert!(m.contains("steps") && m.contains("100000000"), "{m}");
    let m = refused("[output]\ninterval_min = 1e-300\n", "output.interval_min");
    assert!(m.contains("records"), "{m}");
    refused("[time]\nduration_h = 1e308\n", "time.duration_h");
    refused("[time]\nduration_min = 1e300\n", "time.duration_min");
    refused(
        "[plates.top]\nheight_m = 1e308\ntemperature_c = -7\n",
        "plates.top.height_m",
    );
    refused(
        "[plates.top]\nheight_m = 4294967296\ntemperature_c = -7\n",
        "plates.top.height_m",
    );
    refused(
        &format!(
            "[output]\nsnapshot_min = [{}]\n",
            vec!["1.0"; 10_001].join(", ")
        ),
        "output.snapshot_min",
    );
}

/// Values that made NaN everywhere with exit 0 are refused by their plausibility ceiling.
#[test]
fn huge_material_constants_are_refused() {
    for (table, key) in [
        ("soil", "ice_specific_heat"),
        ("soil", "water_specific_heat"),
        ("soil", "solid_specific_heat"),
        ("soil", "solid_density"),
        ("phase_change", "latent_heat"),
        ("heat", "conductivity"),
        ("heat", "effective_modulus_pa"),
        ("water", "fx_a_kpa"),
        ("water", "hydraulic_conductivity"),
    ] {
        let m = refused(
            &format!("[{table}]\n{key} = 1e308\n"),
            &format!("{table}.{key}"),
        );
        assert!(m.contains("1e308"), "{m}");
    }
    // The paper's values stay valid.
    parse(&format!("{MIN}[phase_change]\nlatent_heat = 334000.0\n")).unwrap();
}

/// A table written as an array was read positionally (`soil = [5000.0, 0.9]`) or as all
/// defaults (`time = []`).
#[test]
fn tables_written_as_arrays_are_refused_naming_the_table() {
    let top = |extra: &str, field: &str| {
        let e = parse(&format!("{extra}{MIN}")).unwrap_err();
        assert_eq!(e.field(), Some(field), "{extra}: {e}");
        e.to_string()
    };
    let m = top("soil = [5000.0, 0.9]\n", "soil");
    assert!(m.contains("must be a table"), "{m}");
    top("time = []\n", "time");
    top("output = []\n", "output");
    refused("[plates]\nbottom = [0.01, 1.0]\n", "plates.bottom");
}

/// w0 = 0 made θ_l = NaN naming no field; it is refused with the rule unless only heat runs.
#[test]
fn zero_water_content_is_refused_with_the_rule_unless_heat_only() {
    let m = refused(
        "[initial]\nwater_content_pct = 0\n",
        "initial.water_content_pct",
    );
    assert!(
        m.contains("phase_change") && m.contains("heat conduction only"),
        "{m}"
    );
    parse(&format!(
        "{MIN}[initial]\nwater_content_pct = 0\n[processes]\nphase_change = false\nwater_migration = false\n"
    ))
    .unwrap();
}

/// Huge numbers are printed in exponent form (the θ0 error printed 300 digits), and a JSON file
/// read as a scene gives a short syntax error.
#[test]
fn messages_stay_short() {
    let m = refused(
        "[initial]\nwater_content_pct = 1e300\n",
        "initial.water_content_pct",
    );
    assert!(m.contains("1e300"), "{m}");
    let m = refused(
        "[initial]\nwater_content_pct = 900\n",
        "initial.water_content_pct",
    );
    assert!(m.contains("θ0"), "{m}");
    let json = format!("{{\"a\": [{}]}}", vec!["1.0"; 20_000].join(","));
    let e = parse(&json).unwrap_err().to_string();
    assert!(e.len() < 600, "{} characters", e.len());
}

/// Plates must lie inside the packing and sensors inside the sample; the error names the
/// field and gives the packing's extent (a top plate at 25 m typed for 25 mm was an inert
/// run, a sensor outside the sample an empty column).
#[test]
fn plates_and_sensors_outside_the_packing_are_refused() {
    use frostdem_thermohydro::{Simulation, SolverError};
    let packing = frostdem_format::cubic_lattice(3, 3, 10, 1.5e-3); // centres z = 1.5 … 28.5 mm
    let mut scene = Scene::paper(-7.0);
    scene.packing = PackingSource::Path("p.json".into());
    scene.plates.bottom.as_mut().unwrap().height_m = 0.004;
    scene.plates.top.as_mut().unwrap().height_m = 0.026;
    scene.output.sensor_heights_m = vec![0.01, 0.02];
    Simulation::new(&scene, &packing).unwrap();
    let field = |s: &Scene| match Simulation::new(s, &packing) {
        Err(SolverError::Scene(e)) => (e.field().unwrap().to_string(), e.to_string()),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted"),
    };
    let mut s = scene.clone();
    s.plates.top.as_mut().unwrap().height_m = 25.0;
    let (f, m) = field(&s);
    assert_eq!(f, "plates.top.height_m");
    assert!(
        m.contains("0.0015") && m.contains("0.0285"),
        "extent named: {m}"
    );
    let mut s = scene.clone();
    s.plates.bottom.as_mut().unwrap().height_m = -0.01;
    assert_eq!(field(&s).0, "plates.bottom.height_m");
    let mut s = scene.clone();
    s.output.sensor_heights_m = vec![0.01, 0.14];
    let (f, m) = field(&s);
    assert_eq!(f, "output.sensor_heights_m[1]");
    assert!(m.contains("0.0220"), "sample height named: {m}");
    // Without plates, the slices are counted on the packing's own height.
    let mut s = scene.clone();
    s.plates = Plates::default();
    s.output.sensor_heights_m = vec![];
    s.output.fine_slice_m = 1e-300;
    assert_eq!(field(&s).0, "output.fine_slice_m");
}

/// Every table's declared keys, with the table's default as a TOML table.
fn declared_tables() -> Vec<(&'static [keys::Key], toml::Table)> {
    fn t(v: impl serde::Serialize) -> toml::Table {
        toml::Table::try_from(v).unwrap()
    }
    vec![
        (Initial::KEYS, t(Initial::default())),
        (Processes::KEYS, t(Processes::default())),
        (SoilParams::KEYS, t(SoilParams::default())),
        (HeatParams::KEYS, t(HeatParams::default())),
        (PhaseChangeParams::KEYS, t(PhaseChangeParams::default())),
        (WaterParams::KEYS, t(WaterParams::default())),
        (TimeParams::KEYS, t(TimeParams::default())),
        (OutputParams::KEYS, t(OutputParams::default())),
    ]
}

/// Each field of a table is one declared key (the serialised default holds exactly the declared
/// names, unset options aside), and `to_documented_toml` writes each key.
#[test]
fn every_field_is_a_declared_key_and_is_rendered() {
    let text = Scene::paper(-7.0).to_documented_toml();
    for (keys, table) in declared_tables() {
        for name in table.keys() {
            assert!(
                keys.iter().any(|k| k.name == name),
                "{name} has no declaration"
            );
        }
        for k in keys {
            assert!(!k.doc.trim().is_empty(), "{} has no doc", k.field());
            let written = text.lines().any(|l| {
                l.trim_start_matches("# ")
                    .starts_with(&format!("{} = ", k.name))
            });
            // duration_min is written instead of duration_h only when it alone is given
            assert!(
                written || k.name == "duration_min",
                "{} missing from\n{text}",
                k.field()
            );
        }
    }
}

/// A value just outside each key's declared range is refused naming `table.key` and the range.
#[test]
fn every_declared_range_is_enforced_with_its_message() {
    use keys::Range::*;
    let mut checked = 0;
    for (keys, defaults) in declared_tables() {
        for k in keys {
            let bad: Option<String> = match k.range {
                Gt(lo) => Some(format!("{lo:?}")),
                Ge(lo) => Some(format!("{:?}", lo - 1.0)),
                PosMax(lo, _) | Open(lo, _) => Some(format!("{lo:?}")),
                Closed(lo, hi) => Some(format!("{:?}", hi + 1.0 + hi.abs().max(lo.abs()))),
                ClosedOpen(_, hi) => Some(format!("{hi:?}")),
                Temperature => Some("200.0".into()),
                NonNegativeOrInf => Some("-1.0".into()),
                AtLeastOne => Some("0".into()),
                AtMost(n) => Some((n + 1).to_string()),
                Any | Finite | Rule(_) => None,
            };
            let Some(bad) = bad else { continue };
            let is_list = defaults.get(k.name).is_some_and(|v| v.is_array());
            let value = if is_list {
                format!("[{bad}]")
            } else {
                bad.clone()
            };
            let field = if is_list {
                format!("{}[0]", k.field())
            } else {
                k.field()
            };
            let e = parse(&format!("{MIN}[{}]\n{} = {value}\n", k.table, k.name)).unwrap_err();
            assert_eq!(e.field(), Some(field.as_str()), "{}: {e}", k.field());
            assert!(
                e.to_string().contains(&k.range.describe()),
                "{}: {e} should say {}",
                k.field(),
                k.range.describe()
            );
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked} keys checked");
}

/// docs/scene-keys.md is generated from the declarations (regenerate with
/// `cargo run -p frostdem-thermohydro --example scene_keys > docs/scene-keys.md`).
#[test]
fn key_reference_is_current() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scene-keys.md");
    let doc = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        doc == render::keys_markdown(),
        "{} is stale: regenerate it with `cargo run -p frostdem-thermohydro --example scene_keys > docs/scene-keys.md`",
        path.display()
    );
}

/// Fuzz campaign finding (issue 11): `soil.gravity = 0` (or `-0`) was accepted; the head
/// ψ/(ρ_w g) is then infinite: the implicit scheme failed with "θ_l = NaN" naming no field
/// and the adaptive one panicked (exit 101). g is now refused below 1e-3 m/s², naming the field.
#[test]
fn zero_gravity_is_refused_naming_the_field() {
    for g in ["0", "-0.0", "1e-300", "1e-4"] {
        let m = refused(&format!("[soil]\ngravity = {g}\n"), "soil.gravity");
        assert!(m.contains("0.001"), "{m}");
    }
    parse(&format!("{MIN}[soil]\ngravity = 1e-3\n")).unwrap();
    parse(&format!("{MIN}[soil]\ngravity = 9.81\n")).unwrap();
}

/// Fuzz campaign finding (issue 11): `initial.water_content_pct = 1e-300` passed `check` and
/// `freeze` failed with "θ_l = NaN" naming no field; with water migration on, θ0 must now be
/// at least the water solves' floor 1e-4.
#[test]
fn a_water_content_below_the_solver_floor_is_refused() {
    let m = refused(
        "[initial]\nwater_content_pct = 1e-300\n",
        "initial.water_content_pct",
    );
    assert!(m.contains("0.0001") && m.contains("water_migration"), "{m}");
    // 0.01 % (θ0 = 1.3e-4) is above the floor, but below 1 % a value is refused as a fraction
    // given for a percent; 1 % is allowed; without migration any θ0 > 0 is allowed.
    let m = refused(
        "[initial]\nwater_content_pct = 0.01\n",
        "initial.water_content_pct",
    );
    assert!(m.contains("is 0.01 % — did you mean 1 %?"), "{m}");
    parse(&format!("{MIN}[initial]\nwater_content_pct = 1.0\n")).unwrap();
    parse(&format!(
        "{MIN}[initial]\nwater_content_pct = 1e-300\n[processes]\nwater_migration = false\n"
    ))
    .unwrap();
}
