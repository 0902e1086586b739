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
        "scene.toml: field heat.conductivity: is -1; must be > 0"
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
