use super::*;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn sample() -> PackingFile {
    cubic_lattice(3, 2, 2, 0.001)
}

fn err_of(json: &str) -> FormatError {
    PackingFile::from_json_slice(json.as_bytes(), Path::new("p.json")).unwrap_err()
}

fn mutate(f: impl FnOnce(&mut serde_json::Value)) -> FormatError {
    let mut v: serde_json::Value = serde_json::from_slice(&sample().to_json_bytes()).unwrap();
    f(&mut v);
    err_of(&v.to_string())
}

#[test]
fn lattice_has_the_six_neighbour_contacts() {
    let p = cubic_lattice(3, 3, 3, 0.001);
    // 3 directions × 2 bonds per line × 9 lines.
    assert_eq!(p.contacts.len(), 54);
    let z = p.coordination();
    assert_eq!(
        z[13], 6,
        "the centre particle of a 3×3×3 lattice has six neighbours"
    );
    assert_eq!(z[0], 3, "a corner has three");
    for c in &p.contacts {
        assert!(c.overlap.abs() < 1e-15);
    }
}

#[test]
fn round_trip_is_exact_and_byte_stable() {
    let dir = tmp();
    let path = dir.path().join("a.json");
    let p = sample();
    write_packing(&path, &p).unwrap();
    let q = read_packing(&path).unwrap();
    assert_eq!(p, q);
    assert_eq!(std::fs::read(&path).unwrap(), q.to_json_bytes());
}

#[test]
fn truncated_file_is_a_syntax_error_naming_the_file() {
    let bytes = sample().to_json_bytes();
    let e =
        PackingFile::from_json_slice(&bytes[..bytes.len() / 2], Path::new("cut.json")).unwrap_err();
    assert!(matches!(e, FormatError::Syntax { .. }), "{e}");
    assert!(e.to_string().starts_with("cut.json: "), "{e}");
}

#[test]
fn wrong_schema_version_is_named() {
    let e = mutate(|v| v["schema_version"] = 7.into());
    assert_eq!(e.field(), Some("schema_version"));
    assert!(
        e.to_string().contains("supports only schema version 1"),
        "{e}"
    );
    let e = mutate(|v| {
        v.as_object_mut().unwrap().remove("schema_version");
    });
    assert_eq!(e.field(), Some("schema_version"));
}

#[test]
fn unknown_field_is_refused_with_its_path() {
    let e = mutate(|v| v["particles"][1]["colour"] = "red".into());
    assert_eq!(e.field(), Some("particles[1].colour"));
    assert!(e.to_string().contains("unknown field `colour`"), "{e}");
}

#[test]
fn negative_zero_and_null_radius_are_refused() {
    let e = mutate(|v| v["particles"][2]["radius"] = (-0.001).into());
    assert_eq!(e.field(), Some("particles[2].radius"));
    assert!(e.to_string().contains("must be > 0"), "{e}");
    let e = mutate(|v| v["particles"][0]["radius"] = 0.0.into());
    assert_eq!(e.field(), Some("particles[0].radius"));
    // NaN is written by serde_json as null: a type error at the field.
    let e = mutate(|v| v["particles"][3]["radius"] = serde_json::Value::Null);
    assert_eq!(e.field(), Some("particles[3].radius"));
}

#[test]
fn contact_indices_duplicates_and_geometry_are_checked() {
    let e = mutate(|v| v["contacts"][0]["j"] = 1000.into());
    assert_eq!(e.field(), Some("contacts[0].j"));
    assert!(e.to_string().contains("must be < 12"), "{e}");
    let e = mutate(|v| {
        let c = v["contacts"][0].clone();
        v["contacts"].as_array_mut().unwrap().push(c);
    });
    assert!(e.to_string().contains("duplicate contact"), "{e}");
    let e = mutate(|v| v["contacts"][1]["overlap"] = 0.5.into());
    assert_eq!(e.field(), Some("contacts[1].overlap"));
    let e = mutate(|v| v["contacts"][1]["branch"][0] = 0.5.into());
    assert_eq!(e.field(), Some("contacts[1].branch[0]"));
    let e = mutate(|v| v["contacts"][1]["normal_force"] = (-1.0).into());
    assert_eq!(e.field(), Some("contacts[1].normal_force"));
    let e = mutate(|v| {
        let (i, j) = (v["contacts"][0]["i"].clone(), v["contacts"][0]["j"].clone());
        v["contacts"][0]["i"] = j;
        v["contacts"][0]["j"] = i;
    });
    assert_eq!(e.field(), Some("contacts[0].j"));
}

#[test]
fn units_must_be_si() {
    let e = mutate(|v| v["units"]["length"] = "mm".into());
    assert_eq!(e.field(), Some("units.length"));
}

#[test]
fn failed_atomic_write_leaves_no_file() {
    let dir = tmp();
    let path = dir.path().join("x.json");
    let r = write_atomic_with(&path, |w| {
        w.write_all(b"{\"half\":")?;
        Err(std::io::Error::other("interrupted"))
    });
    assert!(r.is_err());
    assert!(!path.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no temporary file left behind"
    );
}

#[test]
fn params_hash_depends_on_content_not_key_order() {
    let a: serde_json::Value = serde_json::from_str(r#"{"a":1,"b":2}"#).unwrap();
    let b: serde_json::Value = serde_json::from_str(r#"{"b":2,"a":1}"#).unwrap();
    let c: serde_json::Value = serde_json::from_str(r#"{"a":1,"b":3}"#).unwrap();
    assert_eq!(params_hash("g", "1", &a), params_hash("g", "1", &b));
    assert_ne!(params_hash("g", "1", &a), params_hash("g", "1", &c));
    assert_ne!(params_hash("g", "1", &a), params_hash("g", "2", &a));
}
