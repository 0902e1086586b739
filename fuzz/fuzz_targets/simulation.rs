//! Any accepted scene on the tiny fixture packing: `Simulation::new` returns Ok or a
//! `SolverError`, never panics (slices, memory and placement are checked before allocating).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn packing() -> &'static frostdem_format::PackingFile {
    static P: OnceLock<frostdem_format::PackingFile> = OnceLock::new();
    P.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/tiny-column.json");
        frostdem_format::read_packing(&path).expect("fixtures/tiny-column.json")
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(scene) =
            frostdem_thermohydro::Scene::from_toml_str(text, std::path::Path::new("fuzz.toml"))
    {
        let _ = frostdem_thermohydro::Simulation::new(&scene, packing());
    }
});
